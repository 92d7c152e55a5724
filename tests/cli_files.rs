//! The file-safety promises of the command line: a store of another study named, safe names
//! from study names, atomic writes, locks and their files, nothing left behind, a store that
//! must be the report's, quiet broken pipes.

mod common;

use std::io::Read;
use std::path::Path;
use std::process::{Command, Stdio};

use common::cli::{bin, flexsa_in, stderr};
use common::studies::{ishigami, n, s, u, with};
use serde_json::json;

fn scratch(name: &str) -> common::Scratch {
    common::scratch("cli-files", name)
}

#[test]
fn a_store_of_another_study_names_what_changed() {
    let dir = scratch("mismatch");
    std::fs::write(dir.join("s.json"), ishigami(8).to_string()).unwrap();
    let o = flexsa_in(&dir, &["run", "s.json", "-q"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(dir.join("ishi.flexsa.sqlite").exists());
    let changed = with(
        ishigami(8),
        &[("/factors/0/max", n(2.0)), ("/sampling/seed", u(4))],
    );
    std::fs::write(dir.join("s.json"), changed.to_string()).unwrap();
    for cmd in ["run", "validate"] {
        let o = flexsa_in(
            &dir,
            &[cmd, "s.json", "-q"][..if cmd == "run" { 3 } else { 2 }],
        );
        assert_eq!(o.status.code(), Some(2), "{cmd}: {}", stderr(&o));
        let e = stderr(&o);
        assert!(
            e.contains("factors[0].distribution.max: store 3.0, study 2.0"),
            "{e}"
        );
        assert!(e.contains("seed: store 1, study 4"), "{e}");
        assert!(e.contains("--fresh"), "{e}");
    }
    let o = flexsa_in(&dir, &["run", "s.json", "-q", "--fresh"]);
    assert!(o.status.success(), "{}", stderr(&o));
}

/// The study name becomes a file name by the documented rule, never a path.
#[test]
fn study_names_never_escape_the_working_directory() {
    let root = scratch("names");
    let cwd = root.join("work");
    std::fs::create_dir_all(&cwd).unwrap();
    for (name, stem) in [
        ("../escaped", "_._escaped"),
        ("/tmp/abs", "_tmp_abs"),
        ("a b/c", "a_b_c"),
    ] {
        let study = with(ishigami(8), &[("/name", s(name))]);
        std::fs::write(cwd.join("s.json"), study.to_string()).unwrap();
        let o = flexsa_in(&cwd, &["run", "s.json", "-q"]);
        assert!(o.status.success(), "{name}: {}", stderr(&o));
        assert!(cwd.join(format!("{stem}.report.json")).exists(), "{name}");
        assert!(cwd.join(format!("{stem}.flexsa.sqlite")).exists(), "{name}");
    }
    let outside: Vec<_> = std::fs::read_dir(&root)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(outside, vec![std::ffi::OsString::from("work")]);
    assert!(!Path::new("/tmp/abs.report.json").exists());
}

/// A failed write leaves the previous file intact, and leaves no temporary file behind.
#[test]
fn a_failed_write_leaves_the_previous_file_intact() {
    let dir = scratch("atomic");
    let path = dir.join("report.json");
    flexsa::files::write_string_atomic(&path, "old report\n").unwrap();
    let err = flexsa::files::write_atomic(&path, |w| {
        w.write_all(b"half of a new rep")?;
        Err(std::io::Error::other("No space left on device"))
    });
    assert!(err.is_err());
    assert_eq!(std::fs::read_to_string(&path).unwrap(), "old report\n");
    let names: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names, vec![std::ffi::OsString::from("report.json")]);
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let mode = std::fs::metadata(&path).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode, 0o644);
    }
}

/// Two runs on one store (or one report) never interleave: the second exits 1 at once.
#[test]
fn a_second_run_on_a_locked_store_or_report_exits_1() {
    let dir = scratch("lock");
    std::fs::write(dir.join("s.json"), ishigami(8).to_string()).unwrap();
    let store = dir.join("ishi.flexsa.sqlite");
    let held = flexsa::files::FileLock::acquire(&store).unwrap();
    let o = flexsa_in(&dir, &["run", "s.json", "-q"]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("is in use by another flexsa process"),
        "{}",
        stderr(&o)
    );
    assert!(
        stderr(&o).contains(&format!("pid {}", std::process::id())),
        "{}",
        stderr(&o)
    );
    assert!(!dir.join("ishi.report.json").exists());
    drop(held);
    let report = dir.join("ishi.report.json");
    let held = flexsa::files::FileLock::acquire(&report).unwrap();
    let o = flexsa_in(&dir, &["run", "s.json", "-q", "--no-store"]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    drop(held);
    let o = flexsa_in(&dir, &["run", "s.json", "-q"]);
    assert!(o.status.success(), "{}", stderr(&o));
}

/// Issue 32: a finished run leaves the report, its HTML page and the store, nothing else (no
/// lock files, no SQLite `-wal`/`-shm`), and so do the readers after it (`status`, `export`,
/// `html --store`) and a second run that reuses the store.
#[test]
fn a_finished_run_leaves_its_report_page_and_store_and_nothing_else() {
    let dir = scratch("clutter");
    std::fs::write(dir.join("s.json"), ishigami(8).to_string()).unwrap();
    let listing = || {
        let mut names: Vec<String> = std::fs::read_dir(&*dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        names
    };
    let o = flexsa_in(&dir, &["run", "s.json", "-q"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let after_run = [
        "ishi.flexsa.sqlite",
        "ishi.report.html",
        "ishi.report.json",
        "s.json",
    ];
    assert_eq!(listing(), after_run);
    for args in [
        vec!["status", "ishi.flexsa.sqlite"],
        vec!["export", "ishi.flexsa.sqlite", "-o", "-"],
        vec!["html", "ishi.report.json", "--store", "ishi.flexsa.sqlite"],
        vec!["validate", "s.json"],
        vec!["run", "s.json", "-q"],
    ] {
        let o = flexsa_in(&dir, &args);
        assert!(o.status.success(), "{args:?}: {}", stderr(&o));
        assert_eq!(listing(), after_run, "after {args:?}");
    }
}

/// Issue 32: `flexsa html REPORT --store STORE` draws the per-design figures only from the
/// report's own store: another study's store, and one that lacks designs of the report (a
/// smaller N of the same study), exit 2 naming what is wrong and write no page.
#[test]
fn html_refuses_a_store_that_is_not_the_reports() {
    let dir = scratch("htmlstore");
    let mut other = ishigami(8);
    other["sampling"]["seed"] = json!(2);
    other["model"]["fixed"]["a"] = json!(5);
    std::fs::write(dir.join("s.json"), ishigami(8).to_string()).unwrap();
    std::fs::write(dir.join("other.json"), other.to_string()).unwrap();
    std::fs::write(dir.join("big.json"), ishigami(16).to_string()).unwrap();
    for args in [
        vec!["run", "s.json", "-q", "--no-html"],
        vec![
            "run",
            "other.json",
            "-q",
            "--no-html",
            "--store",
            "other.sqlite",
            "-o",
            "other.json.report",
        ],
        vec![
            "run",
            "big.json",
            "-q",
            "--no-html",
            "--no-store",
            "-o",
            "big.report.json",
        ],
    ] {
        let o = flexsa_in(&dir, &args);
        assert!(o.status.success(), "{args:?}: {}", stderr(&o));
    }
    let o = flexsa_in(
        &dir,
        &[
            "html",
            "ishi.report.json",
            "--store",
            "other.sqlite",
            "-o",
            "x.html",
        ],
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("--store other.sqlite") && stderr(&o).contains("different study"),
        "{}",
        stderr(&o)
    );
    let o = flexsa_in(
        &dir,
        &[
            "html",
            "big.report.json",
            "--store",
            "ishi.flexsa.sqlite",
            "-o",
            "x.html",
        ],
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("holds 64 of the report's 128 evaluations"),
        "{}",
        stderr(&o)
    );
    assert!(!dir.join("x.html").exists());
    let o = flexsa_in(
        &dir,
        &[
            "html",
            "ishi.report.json",
            "--store",
            "ishi.flexsa.sqlite",
            "-o",
            "x.html",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    // validate's time estimate counts what the store holds: nothing is left to compute.
    let o = flexsa_in(&dir, &["validate", "s.json"]);
    let out = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(out.contains("for the 0 evaluations to compute"), "{out}");
    let o = flexsa_in(
        &dir,
        &["validate", "big.json", "--store", "ishi.flexsa.sqlite"],
    );
    let out = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(out.contains("for the 64 evaluations to compute"), "{out}");
}

/// The lock file goes with its lock, and a lock file left by a process that was killed (still
/// there, locked by no one) is taken over.
#[test]
fn a_lock_file_is_removed_with_its_lock_and_a_stale_one_is_taken() {
    let dir = scratch("lockfile");
    let target = dir.join("t.sqlite");
    let lock_file = flexsa::files::FileLock::lock_path(&target);
    let held = flexsa::files::FileLock::acquire(&target).unwrap();
    assert!(lock_file.exists());
    assert!(flexsa::files::FileLock::acquire(&target).is_err());
    drop(held);
    assert!(!lock_file.exists());
    std::fs::write(&lock_file, "999999").unwrap();
    let held = flexsa::files::FileLock::acquire(&target).unwrap();
    assert_eq!(
        std::fs::read_to_string(&lock_file).unwrap(),
        std::process::id().to_string()
    );
    drop(held);
    assert!(!lock_file.exists());
}

/// `validate S | head -1` and `simulate | head -1`: the reader goes away, flexsa ends quietly.
#[test]
fn broken_pipes_end_quietly() {
    let dir = scratch("pipe");
    std::fs::write(dir.join("s.json"), ishigami(8).to_string()).unwrap();
    for args in [
        vec!["validate", "s.json"],
        vec!["simulate"],
        vec!["compare", "r.json"],
    ] {
        if args[0] == "compare" {
            let o = flexsa_in(&dir, &["run", "s.json", "-q", "-o", "r.json"]);
            assert!(o.status.success());
        }
        let mut child = Command::new(bin())
            .args(&args)
            .current_dir(&dir)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        // Close the read end at once, as `head` does after its line.
        drop(child.stdout.take());
        let mut err = String::new();
        child
            .stderr
            .take()
            .unwrap()
            .read_to_string(&mut err)
            .unwrap();
        let status = child.wait().unwrap();
        assert_eq!(status.code(), Some(0), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
}
