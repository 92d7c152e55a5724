//! The shipped korayem2013-vertical study (issue 29), run by `flexsa run` next to the horizontal
//! korayem2013 it changes: the README's and docs/findings.md's figures of it are what the two
//! reports hold. Truth: the reports of the studies as shipped (the physics behind them is checked
//! in tests/model_gravity.rs).

use std::path::Path;
use std::process::Command;

use serde_json::Value;

fn run(study: &str, dir: &Path) -> Value {
    run_with(study, dir, &["--no-store"])
}

/// `flexsa run` of a shipped study with `store` (the store's flags) and its report.
fn run_with(study: &str, dir: &Path, store: &[&str]) -> Value {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("studies/{study}.json"));
    let o = Command::new(env!("CARGO_BIN_EXE_flexsa"))
        .current_dir(dir)
        .args(["run", path.to_str().unwrap(), "-q", "--no-html"])
        .args(store)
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

/// The shipped vertical-contact study (issue 29, item 4): the README's and docs/findings.md's
/// figures of it are what its report holds.
#[test]
fn vertical_contact_findings() {
    let dir = tempfile::tempdir().unwrap();
    let store = dir.path().join("contact.sqlite");
    let report = run_with(
        "vertical-contact",
        dir.path(),
        &["--store", store.to_str().unwrap()],
    );
    let index = |output: &str, kind: &str, factor: &str| {
        report["outputs"][output][kind][factor]["value"]
            .as_f64()
            .unwrap()
    };
    let rounded = |value: f64, digits: usize| format!("{value:.digits$}");
    let factors = ["L1", "T1", "W1", "L2", "T2", "W2", "contact_stiffness"];
    // The peak contact force: S1 sum 0.40, the wall's stiffness 0.18 then L1 0.09; ST 0.25 to
    // 0.55 for every factor but the widths; L1 x T1 the largest pair, 0.10.
    let force = "peak_contact_force";
    let s1_sum: f64 = factors.iter().map(|f| index(force, "first_order", f)).sum();
    assert_eq!(rounded(s1_sum, 2), "0.40");
    assert_eq!(
        [
            rounded(index(force, "first_order", "contact_stiffness"), 2),
            rounded(index(force, "first_order", "L1"), 2)
        ],
        ["0.18", "0.09"]
    );
    for f in ["L1", "T1", "L2", "T2", "contact_stiffness"] {
        let st = index(force, "total_order", f);
        assert!((0.245..0.555).contains(&st), "{f}: ST {st}");
    }
    let pairs = report["outputs"][force]["second_order"]
        .as_object()
        .unwrap();
    let (top, value) = pairs
        .iter()
        .map(|(k, v)| (k.clone(), v["value"].as_f64().unwrap()))
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .unwrap();
    assert_eq!(
        (top.as_str(), rounded(value, 2).as_str()),
        ("L1:T1", "0.10")
    );
    // The residual vibration: L2 0.47, then T1 and L1; the wall's stiffness ST 0.010.
    assert_eq!(rounded(index("residual", "first_order", "L2"), 2), "0.47");
    assert_eq!(
        rounded(index("residual", "total_order", "contact_stiffness"), 3),
        "0.010"
    );
    // ve as in korayem2013-vertical: T1 0.224, L2 0.430, the wall 0.000.
    assert_eq!(
        [
            rounded(index("ve", "first_order", "T1"), 3),
            rounded(index("ve", "first_order", "L2"), 3),
            rounded(index("ve", "first_order", "contact_stiffness").abs(), 3)
        ],
        ["0.224", "0.430", "0.000"]
    );
    // Per design (the store's export): 14 % never touch the wall, 12 % are in contact for at
    // least 1 s, the median design strikes 4 times; mean force 84 N.
    let o = Command::new(env!("CARGO_BIN_EXE_flexsa"))
        .args(["export", store.to_str().unwrap(), "-o", "-"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let csv = String::from_utf8(o.stdout).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let column = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (f, t, n) = (column(force), column("contact_time"), column("impacts"));
    let rows: Vec<Vec<f64>> = lines
        .map(|l| {
            let cells: Vec<&str> = l.split(',').collect();
            [f, t, n]
                .iter()
                .map(|&j| cells[j].parse().unwrap())
                .collect()
        })
        .collect();
    let share = |test: &dyn Fn(&Vec<f64>) -> bool| {
        100.0 * rows.iter().filter(|r| test(r)).count() as f64 / rows.len() as f64
    };
    assert_eq!(rows.len(), 16384);
    assert_eq!(rounded(share(&|r| r[0] == 0.0), 0), "14");
    assert_eq!(rounded(share(&|r| r[1] >= 1.0), 0), "12");
    let mut impacts: Vec<f64> = rows.iter().map(|r| r[2]).collect();
    impacts.sort_by(f64::total_cmp);
    assert_eq!(impacts[impacts.len() / 2], 4.0);
    let mean = report["outputs"][force]["mean"].as_f64().unwrap();
    assert_eq!(rounded(mean, 0), "84");
    // The model check (docs/findings.md): per design the peak force moves by a median 2.4 %,
    // the contact time 6.4 %, impacts 12 %, and each is warned of.
    let median = |output: &str, digits: usize| {
        let change = &report["model_check"]["outputs"][output]["median_change"];
        rounded(100.0 * change.as_f64().unwrap(), digits)
    };
    assert_eq!(
        [
            median(force, 1),
            median("contact_time", 1),
            median("impacts", 0)
        ],
        ["2.4", "6.4", "12"]
    );
    let warnings = report["model_check"]["warnings"].as_array().unwrap();
    for output in [force, "contact_time", "impacts"] {
        let named = format!("model_check: {output} changes by up to");
        assert!(
            warnings
                .iter()
                .any(|w| w.as_str().unwrap().starts_with(&named)),
            "{output}"
        );
    }
    // 0 failed; 16.0 % above yield; ve still rises with R.
    assert_eq!(report["sampling"]["failed"], 0);
    let above = report["flags"]["above_yield"]["fraction"].as_f64().unwrap();
    assert_eq!(rounded(100.0 * above, 1), "16.0");
    assert_eq!(
        report["ratio"]["outputs"]["ve"]["optimum_median"]["interior"],
        false
    );
}
