//! Output paths that are not regular files (issue 32): flexsa writes only regular files. A
//! directory, FIFO or device given as `-o`, `--html` or `--store` is refused with exit 2 before
//! any work, naming the option and what the path is, and is left as it was; a symbolic link is
//! followed: the file it names is replaced and the link kept.

use std::os::unix::fs::FileTypeExt;
use std::path::Path;
use std::process::{Command, Output};

fn flexsa(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_flexsa"))
        .current_dir(dir)
        .args(args)
        .output()
        .expect("the binary runs")
}

fn study() -> String {
    format!("{}/studies/quick.json", env!("CARGO_MANIFEST_DIR"))
}

/// Makes a FIFO with mkfifo(1) and, where this user may (root), a character device with
/// mknod(1) (the numbers of /dev/null). Returns the names made.
fn special_files(dir: &Path) -> Vec<&'static str> {
    let made = |program: &str, args: &[&str]| {
        Command::new(program)
            .current_dir(dir)
            .args(args)
            .status()
            .is_ok_and(|s| s.success())
    };
    assert!(made("mkfifo", &["fifo"]), "mkfifo works");
    std::fs::create_dir(dir.join("adir")).unwrap();
    let mut names = vec!["fifo", "adir"];
    if made("mknod", &["dev", "c", "1", "3"]) {
        names.push("dev");
    }
    names
}

/// Truth: the file types before and after. Every command that writes refuses each special
/// path with exit 2 and a message naming the option and the kind of file; the path is still of
/// its kind afterwards, and nothing else appears in the directory.
#[test]
fn special_files_are_refused_and_left_as_they_were() {
    let dir = tempfile::tempdir().unwrap();
    let names = special_files(dir.path());
    let study = study();
    for name in &names {
        let kind = if *name == "adir" {
            "a directory"
        } else if *name == "fifo" {
            "a FIFO"
        } else {
            "a device"
        };
        for args in [
            vec!["sample", &study, "-o", name],
            vec!["run", &study, "-q", "--no-store", "-o", name],
            vec![
                "run",
                &study,
                "-q",
                "--no-store",
                "-o",
                "r.json",
                "--html",
                name,
            ],
            vec!["run", &study, "-q", "--store", name],
            vec!["validate", &study, "--store", name],
        ] {
            let o = flexsa(dir.path(), &args);
            let err = String::from_utf8_lossy(&o.stderr);
            assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
            let option = args[args.iter().position(|a| a == name).unwrap() - 1];
            assert!(
                err.contains(&format!("{option} {name}: is {kind}")),
                "{args:?}: {err}"
            );
        }
        let kind_now = std::fs::symlink_metadata(dir.path().join(name))
            .unwrap()
            .file_type();
        match *name {
            "fifo" => assert!(kind_now.is_fifo()),
            "adir" => assert!(kind_now.is_dir()),
            _ => assert!(kind_now.is_char_device()),
        }
    }
    let mut left: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    left.sort();
    let mut want: Vec<String> = names.iter().map(|n| n.to_string()).collect();
    want.sort();
    assert_eq!(left, want, "nothing but the special files");
}

/// Truth: the link and its target after a write. A symbolic link to a file, and one to a file
/// that does not exist yet, are followed: the named file holds the new design, the link is
/// still a link to it. A loop of links is refused with exit 2.
#[test]
fn symbolic_links_are_followed_and_kept() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("real.csv"), "old").unwrap();
    std::os::unix::fs::symlink("real.csv", d.join("link.csv")).unwrap();
    std::os::unix::fs::symlink("new.csv", d.join("dangling.csv")).unwrap();
    std::os::unix::fs::symlink("loop-b", d.join("loop-a")).unwrap();
    std::os::unix::fs::symlink("loop-a", d.join("loop-b")).unwrap();
    let study = study();
    for (link, target) in [("link.csv", "real.csv"), ("dangling.csv", "new.csv")] {
        let o = flexsa(d, &["sample", &study, "-o", link]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let meta = std::fs::symlink_metadata(d.join(link)).unwrap();
        assert!(meta.file_type().is_symlink(), "{link} is still a link");
        let text = std::fs::read_to_string(d.join(target)).unwrap();
        assert!(
            text.starts_with("L1,T1,W1,L2,T2,W2"),
            "{target}: {text:.40}"
        );
    }
    let o = flexsa(d, &["sample", &study, "-o", "loop-a"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("loop of symbolic links"));
}

/// Truth: the design the same command writes to a file. `sample -o -` writes that CSV to
/// standard output and creates no file; `run -o -` (a report, an HTML page and a store are
/// more than one stream) is refused with exit 2.
#[test]
fn a_dash_is_standard_output_where_one_stream_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let study = study();
    let o = flexsa(dir.path(), &["sample", &study, "-o", "design.csv"]);
    assert!(o.status.success());
    let file = std::fs::read_to_string(dir.path().join("design.csv")).unwrap();
    std::fs::remove_file(dir.path().join("design.csv")).unwrap();
    let o = flexsa(dir.path(), &["sample", &study, "-o", "-"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(String::from_utf8_lossy(&o.stdout), file);
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        0,
        "no file made"
    );
    let o = flexsa(dir.path(), &["run", &study, "-q", "--no-store", "-o", "-"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("-o -: standard output takes one stream"));
}
