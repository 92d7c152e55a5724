//! The shipped korayem2013-vertical study (issue 29), run by `flexsa run` next to the horizontal
//! korayem2013 it changes: the README's and docs/findings.md's figures of it are what the two
//! reports hold. Truth: the reports of the studies as shipped (the physics behind them is checked
//! in tests/model_gravity.rs).

use std::path::Path;
use std::process::Command;

use serde_json::Value;

fn run(study: &str, dir: &Path) -> Value {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("studies/{study}.json"));
    let o = Command::new(env!("CARGO_BIN_EXE_flexsa"))
        .current_dir(dir)
        .args([
            "run",
            path.to_str().unwrap(),
            "-q",
            "--no-html",
            "--no-store",
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let report = dir.join(format!("{study}.report.json"));
    serde_json::from_str(&std::fs::read_to_string(report).unwrap()).unwrap()
}

#[test]
fn gravity_moves_influence_to_link_1s_thickness() {
    let dir = tempfile::tempdir().unwrap();
    let vertical = run("korayem2013-vertical", dir.path());
    let horizontal = run("korayem2013", dir.path());
    let index = |report: &Value, output: &str, kind: &str, factor: &str, key: &str| {
        report["outputs"][output][kind][factor][key]
            .as_f64()
            .unwrap()
    };
    let s1 = |report: &Value, output: &str, factor: &str| {
        format!(
            "{:.3}",
            index(report, output, "first_order", factor, "value")
        )
    };
    // README: S1 of log10 ve, T1 0.220 [0.199, 0.244] against 0.157 [0.140, 0.177]; L2 0.427
    // against 0.476; the static sag L2's (0.58), then T1's (0.24).
    assert_eq!(s1(&vertical, "ve", "T1"), "0.220");
    assert_eq!(s1(&horizontal, "ve", "T1"), "0.157");
    assert!(
        index(&vertical, "ve", "first_order", "T1", "ci_low")
            > index(&horizontal, "ve", "first_order", "T1", "ci_high"),
        "the intervals apart"
    );
    assert_eq!(
        [s1(&vertical, "ve", "L2"), s1(&horizontal, "ve", "L2")],
        ["0.427", "0.476"]
    );
    assert_eq!(
        [
            s1(&vertical, "static_sag", "L2"),
            s1(&vertical, "static_sag", "T1")
        ],
        ["0.582", "0.242"]
    );
    // ve 5.4x larger on the geometric mean; 18.6 % above yield (0.10 % horizontal); no failed
    // design; ve still rises with R.
    let mean = |report: &Value| report["outputs"]["ve"]["mean"].as_f64().unwrap();
    assert_eq!(
        format!("{:.1}", 10f64.powf(mean(&vertical) - mean(&horizontal))),
        "5.4"
    );
    let above = |report: &Value| report["flags"]["above_yield"]["count"].as_u64().unwrap();
    assert_eq!([above(&vertical), above(&horizontal)], [2660, 15]);
    assert_eq!(vertical["sampling"]["failed"], 0);
    assert_eq!(
        vertical["ratio"]["outputs"]["ve"]["optimum_median"]["interior"],
        false
    );
    assert!(vertical["model_check"]["warnings"]
        .as_array()
        .unwrap()
        .is_empty());
}
