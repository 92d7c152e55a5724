//! The shipped korayem2013-pd study (PD drive with motor inertias, the implicit integrator at the
//! tolerance rule's rtol), run by `flexsa run`: the README's and docs/findings.md's figures of it
//! are what its report holds. Truth: the report of the study as shipped (the drive against the
//! Exudyn peer: tests/model_peer.rs; the integrator's tolerance: src/study/tolerance.rs).

mod common;

use common::cli::{flexsa_in, stderr};
use serde_json::Value;

#[test]
fn pd_drive_answers_as_the_prescribed_drive() {
    let dir = common::scratch("pd_study", "run");
    let study = concat!(env!("CARGO_MANIFEST_DIR"), "/studies/korayem2013-pd.json");
    let o = flexsa_in(&dir, &["run", study, "-q", "--no-html", "--no-store"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(dir.join("korayem2013-pd.report.json")).unwrap();
    let report: Value = serde_json::from_str(&text).unwrap();
    let index = |output: &str, kind: &str, factor: &str| {
        let v = &report["outputs"][output][kind][factor];
        format!(
            "{:.3} [{:.3}, {:.3}]",
            v["value"].as_f64().unwrap(),
            v["ci_low"].as_f64().unwrap(),
            v["ci_high"].as_f64().unwrap()
        )
    };
    let value = |output: &str, kind: &str, factor: &str| {
        report["outputs"][output][kind][factor]["value"]
            .as_f64()
            .unwrap()
    };
    // docs/findings.md: S1 of log10 ve L2 0.438 [0.406, 0.469], L1 0.240 [0.214, 0.267], T1
    // 0.217 [0.196, 0.242], T2 0.001 [-0.000, 0.003]; ST of L2 0.522 [0.488, 0.556]; the
    // largest S2 L1 with L2, 0.057 [0.032, 0.079]; md: L2 0.457, L1 0.245, T1 0.203, T2 0.001.
    assert_eq!(index("ve", "first_order", "L2"), "0.438 [0.406, 0.469]");
    assert_eq!(index("ve", "first_order", "L1"), "0.240 [0.214, 0.267]");
    assert_eq!(index("ve", "first_order", "T1"), "0.217 [0.196, 0.242]");
    assert_eq!(index("ve", "first_order", "T2"), "0.001 [-0.000, 0.003]");
    assert_eq!(index("ve", "total_order", "L2"), "0.522 [0.488, 0.556]");
    assert_eq!(index("ve", "second_order", "L1:L2"), "0.057 [0.032, 0.079]");
    let md: Vec<String> = ["L2", "L1", "T1", "T2"]
        .iter()
        .map(|f| format!("{:.3}", value("md", "first_order", f)))
        .collect();
    assert_eq!(md, ["0.457", "0.245", "0.203", "0.001"]);
    // README: L2, then L1 and T1, T2 the smallest, for both outputs: none of the paper's
    // claims (T2 most influential) holds.
    for output in ["ve", "md"] {
        let mut order: Vec<(&str, f64)> = ["L1", "T1", "W1", "L2", "T2", "W2"]
            .iter()
            .map(|&f| (f, value(output, "first_order", f)))
            .collect();
        order.sort_by(|a, b| b.1.total_cmp(&a.1));
        let names: Vec<&str> = order.iter().map(|(f, _)| *f).collect();
        assert_eq!(&names[..3], ["L2", "L1", "T1"], "{output}");
        assert_eq!(names[5], "T2", "{output}");
        assert_eq!(
            report["ratio"]["outputs"][output]["optimum_median"]["interior"],
            false
        );
    }
    // 0 failed; 59 designs above the yield strength; the discretisation check's largest root
    // stress changes 14.1 % and 19.3 %.
    assert_eq!(report["sampling"]["failed"], 0);
    assert_eq!(report["flags"]["above_yield"]["count"], 59);
    let change = |output: &str| {
        let largest = &report["model_check"]["outputs"][output]["max_change"];
        format!("{:.1}", 100.0 * largest.as_f64().unwrap())
    };
    assert_eq!(
        [change("peak_stress1"), change("peak_stress2")],
        ["14.1", "19.3"]
    );
}
