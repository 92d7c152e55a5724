//! The pipeline end to end: study -> sample -> batch -> analysis -> report (issue 4).

use std::sync::atomic::AtomicBool;

use flexsa::batch::{evaluate_all, DesignFlags, DesignStatus, Evaluator, FailureKind, Silent};
use flexsa::pipeline;
use flexsa::study::Study;
use serde_json::Value;

fn report_json(study: &Study, threads: usize) -> Value {
    let stop = AtomicBool::new(false);
    let report = pipeline::run(study, Some(threads), &Silent, &stop).expect("study runs");
    let mut v: Value = serde_json::from_str(&report.to_json()).unwrap();
    v.as_object_mut().unwrap().remove("run");
    v.as_object_mut().unwrap().remove("provenance");
    v
}

/// Truth: Ishigami and Homma's analytic indices for a = 7, b = 0.1 (Saltelli et al. 2008,
/// Global Sensitivity Analysis: The Primer, section 4.9), reached through the same command a
/// user runs, so the study, batch and report layers are checked with the estimator.
#[test]
fn ishigami_study_recovers_the_analytic_indices() {
    let path = format!("{}/studies/ishigami.json", env!("CARGO_MANIFEST_DIR"));
    let study = Study::load(std::path::Path::new(&path)).unwrap();
    let r = report_json(&study, 2);
    let out = &r["outputs"]["y"];
    let truth_s1 = [("x1", 0.3139), ("x2", 0.4424), ("x3", 0.0)];
    let truth_st = [("x1", 0.5576), ("x2", 0.4424), ("x3", 0.2437)];
    for (kind, truth) in [("first_order", truth_s1), ("total_order", truth_st)] {
        for (f, t) in truth {
            let e = &out[kind][f];
            let v = e["value"].as_f64().unwrap();
            assert!((v - t).abs() < 0.01, "{kind} {f}: {v} vs {t}");
            assert!(e["ci_low"].as_f64().unwrap() <= e["ci_high"].as_f64().unwrap());
        }
    }
    let s13 = out["second_order"]["x1:x3"]["value"].as_f64().unwrap();
    assert!((s13 - 0.2437).abs() < 0.02, "S13 = {s13}");
    assert_eq!(r["sampling"]["evaluations"], 8192 * 8);
    assert_eq!(r["factors"], serde_json::json!(["x1", "x2", "x3"]));
    assert!(r.get("ratio").is_none() && r.get("tradeoffs").is_none());
}

/// An evaluator that fails on a known subset of designs: y = x1 + 2 x2, failing where x1 > 0.97.
struct Flaky;
impl Evaluator for Flaky {
    fn output_names(&self) -> &[&'static str] {
        &["y"]
    }
    fn evaluate(&self, x: &[f64], out: &mut [f64]) -> DesignStatus {
        if x[0] > 0.97 {
            return DesignStatus::failed(FailureKind::Other, format!("x1 = {} is too large", x[0]));
        }
        out[0] = x[0] + 2.0 * x[1];
        DesignStatus::Ok {
            flags: DesignFlags {
                outside_small_deflection: x[1] > 0.5,
                above_yield: false,
            },
        }
    }
}

#[test]
fn failed_designs_are_recorded_in_order_and_never_poison_the_columns() {
    let points: Vec<f64> = (0..200).flat_map(|k| [k as f64 / 200.0, 0.25]).collect();
    let stop = AtomicBool::new(false);
    let out = evaluate_all(&Flaky, &points, 2, &Silent, &stop);
    let failed: Vec<usize> = out.failures.iter().map(|f| f.index).collect();
    let expected: Vec<usize> = (0..200).filter(|k| *k as f64 / 200.0 > 0.97).collect();
    assert_eq!(failed, expected);
    assert!(out.failures[0].error.contains("too large"));
    assert_eq!(
        out.failures[0].design,
        vec![expected[0] as f64 / 200.0, 0.25]
    );
    let y = out.column("y").unwrap();
    for (k, v) in y.iter().enumerate() {
        assert_eq!(v.is_nan(), expected.contains(&k), "row {k}");
    }
    assert_eq!(out.completed, 200);
    assert!(!out.interrupted);
}

#[test]
fn a_stopped_batch_says_how_far_it_got() {
    let points = vec![0.1; 20];
    let stop = AtomicBool::new(true);
    let out = evaluate_all(&Flaky, &points, 2, &Silent, &stop);
    assert!(out.interrupted);
    assert_eq!(out.completed, 0);
}

fn small_arm_study(extra_factor: &str, base_samples: usize) -> Study {
    Study::parse(&small_arm_text(extra_factor, base_samples)).unwrap()
}

fn small_arm_text(extra_factor: &str, base_samples: usize) -> String {
    format!(
        r#"{{ "name": "small", "model": {{ "type": "flexible_arm", "fixed": {{ "settle": "0.5 s" }} }},
        "factors": [
          {{ "name": "L1", "min": 20, "max": 140, "unit": "cm" }},
          {{ "name": "T1", "min": 0.1, "max": 0.4, "unit": "cm" }},
          {{ "name": "W1", "min": 4, "max": 7, "unit": "cm" }},
          {{ "name": "L2", "min": 20, "max": 140, "unit": "cm" }},
          {extra_factor},
          {{ "name": "W2", "min": 4, "max": 7, "unit": "cm" }} ],
        "outputs": [ {{ "name": "ve", "scale": "log10" }}, "md" ],
        "sampling": {{ "base_samples": {base_samples}, "seed": 7 }},
        "analysis": {{ "bootstrap": 200 }},
        "report": {{ "ratio_bins": 5 }} }}"#
    )
}

const T2_UNIFORM: &str = r#"{ "name": "T2", "min": 0.1, "max": 0.4, "unit": "cm" }"#;

/// Reproducibility (brief): the same study and seed give the same report on 1, 2 and 3 threads
/// (the outputs, their ratio analyses and trade-offs are analysed in parallel).
#[test]
fn arm_report_is_identical_on_one_two_and_three_threads() {
    let study = small_arm_study(T2_UNIFORM, 16);
    let one = report_json(&study, 1);
    assert_eq!(one, report_json(&study, 2));
    assert_eq!(one, report_json(&study, 3));
    assert_eq!(one["sampling"]["evaluations"], 16 * 14);
    // The sections the arm model adds are present and refer to every factor.
    assert!(one["ratio"]["outputs"]["ve"].is_object());
    assert!(!one["tradeoffs"]["md"]["pareto_front"]
        .as_array()
        .unwrap()
        .is_empty());
    assert_eq!(one["outputs"]["ve"]["scale"], "log10");
    assert_eq!(
        one["outputs"]["md"]["first_order"]
            .as_object()
            .unwrap()
            .len(),
        6
    );
    assert_eq!(
        one["outputs"]["md"]["second_order"]
            .as_object()
            .unwrap()
            .len(),
        15
    );
}

/// Designs whose simulation fails (here two turns of each joint in 50 ms: the integration of
/// some designs underflows its step) are recorded as failed, listed with their values and
/// counted, and the indices stay finite. Truth: each design's own simulation, run here design
/// by design, fails exactly where the report says.
#[test]
fn failed_designs_are_counted_not_fatal() {
    let study = Study::parse(&small_arm_text(T2_UNIFORM, 64).replace(
        r#""settle": "0.5 s""#,
        r#""settle": "0.5 s", "theta_end": "720,720", "duration": "50 ms""#,
    ))
    .unwrap();
    let design = study.design().unwrap();
    let evaluator = flexsa::batch::StudyEvaluator::new(&study);
    let failing: Vec<usize> = (0..design.layout().evaluations())
        .filter(|k| {
            let params = evaluator.arm_params(design.point(*k)).unwrap().unwrap();
            flexsa::model::simulate(&params).is_err()
        })
        .collect();
    assert!(
        !failing.is_empty(),
        "the manoeuvre must make some designs fail"
    );
    let r = report_json(&study, 2);
    assert_eq!(r["sampling"]["failed"], failing.len());
    assert_eq!(r["failures"]["count"], failing.len());
    let first = &r["failures"]["listed"][0];
    assert!(
        first["error"]
            .as_str()
            .unwrap()
            .contains("integration failed"),
        "{first}"
    );
    for (name, out) in r["outputs"].as_object().unwrap() {
        assert!(out["failed_base_rows"].as_u64().unwrap() > 0, "{name}");
        for (f, e) in out["first_order"].as_object().unwrap() {
            assert!(e["value"].as_f64().unwrap().is_finite(), "{name} {f}");
        }
    }
}

/// Truth: the report's above-yield count is the number of sampled designs whose own simulation
/// gives a peak root stress above the study's `yield_strength` (counted here design by design
/// through `simulate`), beside the small-deflection count (md > 5 % of L1 + L2).
#[test]
fn above_yield_counts_the_designs_whose_root_stress_exceeds_the_yield_strength() {
    let study = Study::parse(
        r#"{ "name": "yield", "model": { "type": "flexible_arm",
               "fixed": { "yield_strength": "60 MPa", "theta_end": "45,45" } },
             "factors": [ { "name": "T1", "min": 1, "max": 4, "unit": "mm" },
                          { "name": "L1", "min": 40, "max": 120, "unit": "cm" } ],
             "outputs": ["md"], "sampling": { "base_samples": 8, "second_order": false },
             "report": { "ratio": false, "tradeoffs": false } }"#,
    )
    .expect("a valid study");
    let r = report_json(&study, 2);
    let design = study.design().unwrap();
    let evaluator = flexsa::batch::StudyEvaluator::new(&study);
    let (mut above, mut outside) = (0, 0);
    for k in 0..design.layout().evaluations() {
        let params = evaluator.arm_params(design.point(k)).unwrap().unwrap();
        let o = flexsa::model::simulate(&params).unwrap();
        above += usize::from(o.peak_stress.iter().any(|s| *s > 60e6));
        outside += usize::from(o.md > 0.05 * (params.length1 + params.length2));
    }
    let n = design.layout().evaluations();
    assert!(above > 0 && above < n, "{above} of {n}");
    assert_eq!(r["flags"]["above_yield"]["count"], above);
    assert_eq!(r["flags"]["outside_small_deflection"], outside);
    let fraction = r["flags"]["above_yield"]["fraction"].as_f64().unwrap();
    assert_eq!(fraction, above as f64 / n as f64);
}

/// The discretisation check (`report.model_check`, issue 25). Truth for its numbers: the
/// design it names as the largest change of each output, simulated again here at the study's
/// setting and at the refined one with `flexsa::model::simulate`, gives that change. The
/// subsample is the seeded one (the same on every run); the section is in the report.
#[test]
fn model_check_reports_the_refined_change_of_a_seeded_subsample() {
    let study = small_arm_study(T2_UNIFORM, 4);
    let r = report_json(&study, 2);
    assert_refined_changes(&study, &r, &["ve", "md", "peak_stress2"]);
    // The same subsample and numbers on another run.
    assert_eq!(r["model_check"], report_json(&study, 1)["model_check"]);
}

/// The same check of the outputs gravity and a wall add (issue 29): the static sag, the
/// vibration about the quasi-static shape and the contact outputs are compared too. In the
/// geometrically exact formulation: one design of this sample (link 1 1.1 m x 1.75 mm standing
/// at the end pose under link 2's 5.9 N, past its Euler load of 3.0 N) has only a bent rest,
/// which the linear model cannot represent (`no_rest` there).
#[test]
fn model_check_compares_the_gravity_and_contact_outputs() {
    let text = small_arm_text(T2_UNIFORM, 4).replace(
        r#""fixed": { "settle": "0.5 s" }"#,
        r#""fixed": { "settle": "0.5 s", "formulation": "geometrically_exact", "gravity": "9.81 m/s^2", "contact_stiffness": "1e4 N/m", "wall_x": -0.3 }"#,
    );
    let study = Study::parse(&text).unwrap();
    let r = report_json(&study, 2);
    let names: Vec<&str> = r["model_check"]["outputs"]
        .as_object()
        .unwrap()
        .keys()
        .map(String::as_str)
        .collect();
    for name in [
        "static_sag",
        "ve_dynamic",
        "peak_contact_force",
        "contact_time",
        "impacts",
    ] {
        assert!(names.contains(&name), "{name} in {names:?}");
    }
    assert!(!names.contains(&"mass") && !names.contains(&"first_frequency"));
    let largest = |name: &str| {
        r["model_check"]["outputs"][name]["max_change"]
            .as_f64()
            .unwrap()
    };
    assert!(
        largest("peak_contact_force") > 0.0 && largest("static_sag") > 0.0,
        "the subsample strikes the wall and sags"
    );
    assert_refined_changes(
        &study,
        &r,
        &["static_sag", "ve_dynamic", "peak_contact_force"],
    );
}

/// Each of `outputs`' largest change in `report`'s model check is that of the design it names.
fn assert_refined_changes(study: &Study, report: &Value, outputs: &[&str]) {
    let check = &report["model_check"];
    assert_eq!(check["settings"]["designs"], 32);
    assert_eq!(check["settings"]["modes"], 4);
    assert_eq!(check["compared"], 32);
    let evaluator = flexsa::batch::StudyEvaluator::new(study);
    let design = study.design().unwrap();
    for &name in outputs {
        let entry = &check["outputs"][name];
        let k = entry["max_design"].as_u64().unwrap() as usize;
        let params = evaluator.arm_params(design.point(k)).unwrap().unwrap();
        let field = flexsa::model::OutputGroups::ALL
            .fields()
            .find(|f| f.name == name)
            .unwrap();
        let value = |p: &flexsa::model::ArmParams| field.read(&flexsa::model::simulate(p).unwrap());
        let mut fine = params.clone();
        fine.set_value("modes", 4.0).unwrap();
        // The refined rtol the report states (the default: a tenth of the study's).
        fine.rtol = check["settings"]["rtol"].as_f64().unwrap();
        assert!((fine.rtol - params.rtol / 10.0).abs() < 1e-12 * params.rtol);
        let (coarse, fine) = (value(&params), value(&fine));
        let change = if coarse == fine {
            0.0
        } else {
            ((coarse - fine) / fine).abs()
        };
        assert_eq!(entry["max_change"].as_f64().unwrap(), change, "{name}");
        assert!(entry["median_change"].as_f64().unwrap() <= change);
    }
}
