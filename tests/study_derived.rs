//! Derived fields (`model.constants`, `model.derived`, issue 26): arm fields computed from the
//! factors. Truths: the expressions' own arithmetic (L1 + L2 is the reach, to rounding), the
//! same design written with its fields given directly (the same simulation, bit for bit), and
//! for bad input the rule each message states, before any simulation.

use std::process::Command;

use flexsa::batch::{Evaluator, StudyEvaluator};
use flexsa::model::{simulate, ArmParams};
use flexsa::study::{ModelSpec, Study};

/// A fixed-reach arm: `reach` and the derived lengths as given, factors `L1_share` and T1.
fn reach_study(constants: &str, derived: &str, share: (f64, f64), extra_factor: &str) -> String {
    format!(
        r#"{{ "name": "t",
             "model": {{ "type": "flexible_arm", "fixed": {{ "duration": "0.5 s", "settle": "0.2 s" }},
                         "constants": {{ {constants} }}, "derived": {{ {derived} }} }},
             "factors": [ {{ "name": "L1_share", "min": {}, "max": {} }},
                          {{ "name": "T1", "min": 2, "max": 4, "unit": "mm" }} {extra_factor} ],
             "outputs": ["ve"], "sampling": {{ "base_samples": 8, "seed": 3 }} }}"#,
        share.0, share.1
    )
}

fn fixed_reach() -> String {
    reach_study(
        r#""reach": "1.2 m""#,
        r#""L1": "L1_share * reach", "L2": "reach - L1""#,
        (0.3, 0.7),
        "",
    )
}

fn err(text: &str) -> String {
    Study::parse(text)
        .expect_err("the study must be rejected")
        .to_string()
}

/// Every design of the study's Saltelli sample has L1 = share x reach and L2 = reach - L1, and
/// simulates exactly as the same arm with L1, L2 and T1 given as fixed fields.
#[test]
fn derived_lengths_follow_their_expressions_and_simulate_as_the_same_fields() {
    let study = Study::parse(&fixed_reach()).unwrap();
    let design = study.design().unwrap();
    let evaluator = StudyEvaluator::new(&study);
    let ModelSpec::FlexibleArm { fixed } = &study.model else {
        unreachable!()
    };
    for k in 0..design.layout().evaluations() {
        let x = design.point(k);
        let p = evaluator.arm_params(x).unwrap().unwrap();
        assert_eq!(p.length1, x[0] * 1.2);
        assert_eq!(p.length2, 1.2 - x[0] * 1.2);
        assert!((p.length1 + p.length2 - 1.2).abs() <= 2.0 * f64::EPSILON);
        assert_eq!(p.thickness1, x[1]);
        if k < 3 {
            let mut direct: ArmParams = (**fixed).clone();
            for (f, v) in [("L1", p.length1), ("L2", p.length2), ("T1", x[1])] {
                direct.set_value(f, v).unwrap();
            }
            let mut out = vec![0.0; evaluator.output_names().len()];
            evaluator.evaluate(x, &mut out);
            assert_eq!(out[0], simulate(&direct).unwrap().ve, "design {k}");
        }
    }
}

/// Each bad derivation is refused naming what is wrong and what would fix it.
#[test]
fn bad_derivations_are_refused_before_any_simulation() {
    let cases: [(String, &str); 11] = [
        (
            reach_study(
                r#""reach": 1.2"#,
                r#""L1": "L1_share * reech""#,
                (0.3, 0.7),
                "",
            ),
            "names \"reech\", which is not a constant (model.constants), a factor or a field",
        ),
        (
            reach_study(
                r#""reach": 1.2"#,
                r#""L1": "L2 * 1.5", "L2": "L1 - 0.1 * L1_share""#,
                (0.3, 0.7),
                "",
            ),
            "depend on each other in a cycle",
        ),
        // At share 0.95 the second link is 6 cm... and at 1.05 it is negative.
        (
            reach_study(
                r#""reach": 1.2"#,
                r#""L1": "L1_share * reach", "L2": "reach - L1""#,
                (0.3, 1.05),
                "",
            ),
            "model.derived: at L1_share = 1.05",
        ),
        // Non-monotone: the corners pass (sin 0 = sin pi = 0), the interior does not.
        (
            reach_study(
                r#""reach": 1.2"#,
                r#""L2": "0.5 - sin(L1_share * 3.14159265358979) * 0.8""#,
                (0.0, 1.0),
                "",
            ),
            "L2 = 0.5 - sin(L1_share * 3.14159265358979) * 0.8 gives",
        ),
        (
            reach_study(
                r#""reach": 1.2"#,
                r#""T1": "L1_share * 0.004""#,
                (0.3, 0.7),
                "",
            ),
            "factor \"T1\" already varies T1",
        ),
        (
            reach_study(r#""reach": 1.2"#, r#""drive": "L1_share""#, (0.3, 0.7), ""),
            "\"drive\" is not a numeric field of the arm",
        ),
        (
            reach_study(
                r#""reach": 1.2"#,
                r#""L1": "L1_share * (reach""#,
                (0.3, 0.7),
                "",
            ),
            "is not an expression",
        ),
        (
            reach_study(r#""L2": 1.2"#, r#""L1": "L1_share * L2""#, (0.3, 0.7), ""),
            "\"L2\" is a field of the arm; set it in model.fixed",
        ),
        (
            reach_study(
                r#""reach": "1.2 parsecs""#,
                r#""L1": "L1_share * reach""#,
                (0.3, 0.7),
                "",
            ),
            "is not a number with a unit flexsa knows",
        ),
        (
            reach_study(
                r#""reach": 1.2"#,
                r#""L1": "L1_share * reach * g""#,
                (0.3, 0.7),
                r#", { "name": "g", "distribution": "normal", "mean": 1, "sd": 0.01 }"#,
            ),
            "model.derived reads it, so it needs a bounded distribution",
        ),
        (
            reach_study(r#""reach": 1.2"#, r#""L1": "0.6""#, (0.3, 0.7), ""),
            "\"L1_share\" is not a field of this model, and no model.derived expression names it",
        ),
    ];
    for (text, wanted) in &cases {
        let e = err(text);
        assert!(e.contains(wanted), "{e}\n  wanted: {wanted}");
    }
    // A derived field that model.fixed also sets, in a file (the resolved definition lists
    // every field, so only a written study is checked for it).
    let text = fixed_reach().replace(
        r#""duration": "0.5 s""#,
        r#""duration": "0.5 s", "L2": "60 cm""#,
    );
    let e = Study::parse_written(&text).unwrap_err().to_string();
    assert!(
        e.contains("model.derived.L2: model.fixed.L2 also sets it"),
        "{e}"
    );
    // Analytic models take no derivations.
    let e = err(
        r#"{ "name": "t", "model": { "type": "ishigami", "derived": { "L1": "x1" } },
        "factors": [ { "name": "x1", "min": 0, "max": 1 }, { "name": "x2", "min": 0, "max": 1 },
                     { "name": "x3", "min": 0, "max": 1 } ],
        "outputs": ["y"], "sampling": { "base_samples": 8 } }"#,
    );
    assert!(
        e.contains("constants and derived fields are for the flexible_arm model"),
        "{e}"
    );
}

/// From the command line: exit 2, the message on stderr, and no file written (the store and
/// the report would be created by a run).
#[test]
fn the_command_line_refuses_a_bad_derivation_with_exit_2_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let study = dir.path().join("bad.json");
    std::fs::write(
        &study,
        reach_study(
            r#""reach": 1.2"#,
            r#""L1": "L1_share * reach", "L2": "reach - L1""#,
            (0.3, 1.05),
            "",
        ),
    )
    .unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_flexsa"))
        .current_dir(dir.path())
        .args(["run", "bad.json", "-q"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(
        stderr.contains("model.derived: at L1_share = 1.05"),
        "{stderr}"
    );
    let left: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
    assert_eq!(left.len(), 1, "only the study file: {left:?}");
}

/// The report lists the derived fields of every trade-off design, with the payload's share of
/// its mass; the ratio analysis runs with the lengths derived (R varies with the share and T1).
#[test]
fn reports_list_the_derived_fields_of_their_designs() {
    let text = fixed_reach()
        .replace(
            r#""duration": "0.5 s""#,
            r#""duration": "0.5 s", "payload_mass": "200 g""#,
        )
        .replace(
            r#""sampling": { "base_samples": 8, "seed": 3 }"#,
            r#""sampling": { "base_samples": 32, "seed": 3 }, "report": { "ratio_bins": 4 }"#,
        );
    let study = Study::parse(&text).unwrap();
    assert!(study.report.ratio);
    let report = flexsa::pipeline::run(
        &study,
        Some(2),
        &flexsa::batch::Silent,
        &std::sync::atomic::AtomicBool::new(false),
    )
    .unwrap();
    let json = serde_json::to_value(&report).unwrap();
    let front = json["tradeoffs"]["ve"]["pareto_front"].as_array().unwrap();
    assert!(!front.is_empty());
    for d in front {
        let (l1, l2) = (d["L1"].as_f64().unwrap(), d["L2"].as_f64().unwrap());
        assert_eq!(d["derived"]["L1"].as_f64().unwrap(), l1);
        assert_eq!(d["derived"]["L2"].as_f64().unwrap(), l2);
        assert!((l1 + l2 - 1.2).abs() < 1e-12);
        let share = d["payload_share"].as_f64().unwrap();
        assert!((share - 0.2 / d["mass"].as_f64().unwrap()).abs() < 1e-12);
    }
    assert!(json["ratio"]["outputs"]["ve"].is_object());
    // The definition keeps the derivations, and reads back to the same study.
    let definition = &json["study"]["definition"];
    assert_eq!(definition["model"]["derived"]["L2"], "reach - L1");
    assert_eq!(definition["model"]["constants"]["reach"], 1.2);
    let again = Study::parse(&definition.to_string()).unwrap();
    assert_eq!(again.definition(), study.definition());
}

/// `flexsa simulate --study` applies the study's derivations: a variable from `--set` or at its
/// median, and a derived field given directly wins over its expression (the fields that read it
/// follow it). Truth: the expressions, L1 = share x 1.0 m and L2 = 1.0 m - L1.
#[test]
fn simulate_applies_the_study_derivations() {
    let study = concat!(env!("CARGO_MANIFEST_DIR"), "/studies/fixed-reach.json");
    let lengths = |sets: &[&str]| -> (f64, f64) {
        let mut args = vec![
            "simulate",
            "--study",
            study,
            "--set",
            "duration=0.3s",
            "--set",
            "settle=0.1s",
        ];
        for s in sets {
            args.push("--set");
            args.push(s);
        }
        let o = Command::new(env!("CARGO_BIN_EXE_flexsa"))
            .args(&args)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        (
            v["params"]["L1"].as_f64().unwrap(),
            v["params"]["L2"].as_f64().unwrap(),
        )
    };
    assert_eq!(lengths(&[]), (0.5, 0.5)); // the share's median, 0.5
    let (l1, l2) = lengths(&["L1_share=0.6"]);
    assert_eq!(l1, 0.6 * 1.0);
    assert_eq!(l2, 1.0 - 0.6 * 1.0);
    assert_eq!(lengths(&["L1=0.7"]), (0.7, 1.0 - 0.7));
    let o = Command::new(env!("CARGO_BIN_EXE_flexsa"))
        .args(["simulate", "--study", study, "--set", "L1_share=much"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("L1_share is a variable"));
}
