//! Records the git revision the binary is built from (`FLEXSA_GIT_REVISION`, read with
//! `option_env!` for the report's provenance); nothing when git or the repository is absent.

use std::path::Path;
use std::process::Command;

fn git(args: &[&str]) -> Option<String> {
    let out = Command::new("git").args(args).output().ok()?;
    if !out.status.success() {
        return None;
    }
    let text = String::from_utf8(out.stdout).ok()?.trim().to_string();
    (!text.is_empty()).then_some(text)
}

fn main() {
    println!("cargo:rerun-if-env-changed=FLEXSA_GIT_REVISION");
    if let Some(rev) = git(&["rev-parse", "HEAD"]) {
        println!("cargo:rustc-env=FLEXSA_GIT_REVISION={rev}");
        // Rebuild when HEAD moves: HEAD itself, and the branch it points to. Only files that
        // exist are watched: cargo takes a missing one as changed and would rebuild every time
        // (many clones have no packed-refs, and a packed branch has no file of its own; then
        // its directory is watched, where the next commit writes it).
        let mut watched: Vec<String> = ["HEAD", "packed-refs"]
            .iter()
            .filter_map(|path| git(&["rev-parse", "--git-path", path]))
            .collect();
        if let Some(branch) = git(&["symbolic-ref", "-q", "HEAD"]) {
            if let Some(p) = git(&["rev-parse", "--git-path", &branch]) {
                let parent = Path::new(&p).parent().map(|d| d.display().to_string());
                watched.push(if Path::new(&p).exists() {
                    p
                } else {
                    parent.unwrap_or(p)
                });
            }
        }
        for p in watched.iter().filter(|p| Path::new(p).exists()) {
            println!("cargo:rerun-if-changed={p}");
        }
    }
}
