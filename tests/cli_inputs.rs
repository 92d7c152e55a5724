//! Inputs of unbounded size (issue 32): a study, a report or an outputs CSV is read up to a
//! stated limit (`files::MAX_STUDY_BYTES`, `MAX_REPORT_BYTES`, `MAX_OUTPUTS_CSV_ROW_BYTES` per
//! design row), so an endless input such as /dev/zero ends in exit 2 naming the limit, not in
//! a read without end.

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Runs flexsa, killing it after `deadline` (a guard against a hang, not a speed target).
fn flexsa_within(args: &[&str], deadline: Duration) -> (Option<i32>, String) {
    let dir = tempfile::tempdir().unwrap();
    let mut child = Command::new(env!("CARGO_BIN_EXE_flexsa"))
        .current_dir(dir.path())
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the binary runs");
    let start = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if start.elapsed() > deadline {
            child.kill().unwrap();
            panic!("{args:?} still running after {deadline:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let out = child.wait_with_output().unwrap();
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        0,
        "{args:?} left files"
    );
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Truth: the limits' definitions. Each command that reads a study, a report or an outputs
/// file stops reading /dev/zero at its limit: exit 2, the message names the input and "larger
/// than" the limit in bytes (the study's 16 MiB; the report's 256 MiB; the outputs' 4 KiB per
/// row of the quick study's 896 designs and a header).
#[test]
fn endless_inputs_end_at_their_limit() {
    let quick = format!("{}/studies/quick.json", env!("CARGO_MANIFEST_DIR"));
    let study = format!("larger than {} bytes", 16u64 << 20);
    let report = format!("larger than {} bytes", 256u64 << 20);
    let outputs = format!("larger than {} bytes", 897 * 4096);
    for (args, want) in [
        (vec!["validate", "/dev/zero"], &study),
        (vec!["run", "/dev/zero", "--no-store"], &study),
        (vec!["sample", "/dev/zero", "-o", "d.csv"], &study),
        (vec!["compare", "/dev/zero"], &report),
        (vec!["html", "/dev/zero", "-o", "h.html"], &report),
        (
            vec!["analyze", &quick, "--outputs", "/dev/zero", "-o", "a.json"],
            &outputs,
        ),
    ] {
        let (code, err) = flexsa_within(&args, Duration::from_secs(60));
        assert_eq!(code, Some(2), "{args:?}: {err}");
        assert!(
            err.contains("/dev/zero") && err.contains(want.as_str()),
            "{args:?}: {err}"
        );
    }
}
