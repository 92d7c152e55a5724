//! Studies with `analysis.method: "pce"` end to end: korayem2013's indices from 1,472
//! simulations against a Saltelli reference of 114,688 (tests/fixtures/korayem2013_saltelli_8192.json,
//! made by `flexsa run` on studies/korayem2013.json at base_samples 8192), the store's replay
//! and extension, `sampling.target_loo`, `flexsa sample` and `flexsa analyze --given`, and the
//! bad inputs each refuses.

mod common;

use common::cli::{flexsa_in, stderr};
use common::scratch;
use common::studies::{ishigami_analytic, with};
use serde_json::{json, Value};
use std::f64::consts::PI;

fn read(path: &std::path::Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// Ishigami's closed-form indices on [-pi, pi]^3 (S1, ST).
fn ishigami_truth() -> ([f64; 3], [f64; 3]) {
    let v1 = 0.5 * (1.0 + 0.1 * PI.powi(4) / 5.0f64).powi(2);
    let v2 = 49.0 / 8.0;
    let v13 = 8.0 * 0.01 * PI.powi(8) / 225.0;
    let v = v1 + v2 + v13;
    ([v1 / v, v2 / v, 0.0], [(v1 + v13) / v, v2 / v, v13 / v])
}

fn pce_ishigami(runs: usize) -> Value {
    with(
        ishigami_analytic(runs),
        &[
            ("/sampling/scramble", Some(json!(true))),
            ("/sampling/skip_first", Some(json!(false))),
            ("/analysis/method", Some(json!("pce"))),
            ("/analysis/pce", Some(json!({ "check_base_samples": 64 }))),
        ],
    )
}

fn max_error(report: &Value, output: &str, s1: &[f64], st: &[f64]) -> f64 {
    let o = &report["outputs"][output];
    let mut worst: f64 = 0.0;
    for (order, truth) in [("first_order", s1), ("total_order", st)] {
        for (i, t) in truth.iter().enumerate() {
            let v = o[order][format!("x{}", i + 1)]["value"].as_f64().unwrap();
            worst = worst.max((v - t).abs());
        }
    }
    worst
}

/// Truth: the analytic Ishigami indices. A run fits the expansion (method "pce", its
/// leave-one-out error reported), agrees with its Saltelli check, and a rerun on its store
/// computes nothing; a target the first runs miss doubles them, computing only the new ones.
#[test]
fn ishigami_study_fits_replays_and_extends() {
    let dir = scratch("pce_study", "ishigami");
    std::fs::write(dir.join("s.json"), pce_ishigami(128).to_string()).unwrap();
    let run = |args: &[&str]| {
        let o = flexsa_in(&dir, args);
        assert!(o.status.success(), "{}", stderr(&o));
        read(&dir.join("r.json"))
    };
    let first = run(&["run", "s.json", "-o", "r.json", "--no-html", "-q"]);
    let y = &first["outputs"]["y"];
    assert_eq!(y["method"], "pce");
    assert!(y.get("estimator").is_none());
    let (s1, st) = ishigami_truth();
    let worst = max_error(&first, "y", &s1, &st);
    assert!(worst < 0.01, "{worst}");
    assert!(y["expansion"]["loo_error"].as_f64().unwrap() < 0.01);
    assert_eq!(y["check"]["agrees"], true, "{}", y["check"]);
    assert_eq!(first["sampling"]["evaluations"], 128 + 64 * 8);
    assert_eq!(first["run"]["evaluations_computed"], 128 + 64 * 8);

    // The HTML report and compare say which method gave the indices.
    let o = flexsa_in(&dir, &["html", "r.json", "-o", "r.html"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let html = std::fs::read_to_string(dir.join("r.html")).unwrap();
    assert!(
        html.contains("polynomial chaos expansion") && html.contains("its Saltelli check agrees")
    );
    let o = flexsa_in(&dir, &["compare", "r.json"]);
    assert!(String::from_utf8_lossy(&o.stdout).contains("| y method | pce (degree "));

    let again = run(&["run", "s.json", "-o", "r.json", "--no-html", "-q"]);
    assert_eq!(again["run"]["evaluations_computed"], 0);
    assert_eq!(again["outputs"], first["outputs"]);

    // 128 runs leave a leave-one-out error of about 1e-4: a target of 1e-6 doubles them to the cap.
    let target = with(
        pce_ishigami(128),
        &[
            ("/sampling/target_loo", Some(json!(1e-6))),
            ("/sampling/max_base_samples", Some(json!(512))),
        ],
    );
    std::fs::write(dir.join("s.json"), target.to_string()).unwrap();
    let extended = run(&["run", "s.json", "-o", "r.json", "--no-html", "-q"]);
    let e = &extended["outputs"]["y"]["expansion"];
    assert_eq!(e["runs"], 512);
    assert_eq!(e["meets_target"], false);
    assert_eq!(extended["run"]["evaluations_computed"], 512 - 128);
    assert!(extended["sampling"]["warnings"][0]
        .as_str()
        .unwrap()
        .contains("target_loo"));
}

/// Truth: the analytic Ishigami indices, from a sample the user evaluated elsewhere:
/// `flexsa sample` writes the expansion's runs, the test evaluates them, `analyze --given`
/// fits them; a failed row (empty output) is dropped and counted.
#[test]
fn given_sample_is_analysed() {
    let dir = scratch("pce_study", "given");
    std::fs::write(dir.join("s.json"), pce_ishigami(150).to_string()).unwrap();
    let o = flexsa_in(&dir, &["sample", "s.json", "-o", "x.csv"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let x = std::fs::read_to_string(dir.join("x.csv")).unwrap();
    let mut y = String::from("y\n");
    for (r, line) in x.lines().skip(1).enumerate() {
        let v: Vec<f64> = line.split(',').map(|f| f.parse().unwrap()).collect();
        if r == 7 {
            y.push_str("NaN\n");
            continue;
        }
        let f = v[0].sin() + 7.0 * v[1].sin().powi(2) + 0.1 * v[2].powi(4) * v[0].sin();
        y.push_str(&format!("{f:?}\n"));
    }
    std::fs::write(dir.join("y.csv"), y).unwrap();
    let o = flexsa_in(
        &dir,
        &[
            "analyze",
            "s.json",
            "--given",
            "x.csv",
            "--outputs",
            "y.csv",
            "-o",
            "r.json",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let r = read(&dir.join("r.json"));
    assert_eq!(r["sampling"]["failed"], 1);
    assert_eq!(r["outputs"]["y"]["expansion"]["runs"], 149);
    let (s1, st) = ishigami_truth();
    let worst = max_error(&r, "y", &s1, &st);
    assert!(worst < 0.01, "{worst}");
    assert!(r["outputs"]["y"].get("check").is_none());
}

/// Bad input: each refused with exit 2 before any work, the message naming the field or the
/// row and what is allowed.
#[test]
fn bad_settings_and_given_files_are_refused() {
    let dir = scratch("pce_study", "bad");
    let cases: Vec<(Value, &str)> = vec![
        (
            with(
                pce_ishigami(64),
                &[("/analysis/method", Some(json!("kriging")))],
            ),
            "analysis.method: \"kriging\" is not a method; allowed: saltelli, pce",
        ),
        (
            with(
                pce_ishigami(64),
                &[("/analysis/pce/max_degree", Some(json!(0)))],
            ),
            "analysis.pce.max_degree",
        ),
        (
            with(
                pce_ishigami(64),
                &[("/analysis/pce/max_degree", Some(json!(21)))],
            ),
            "analysis.pce.max_degree",
        ),
        (
            with(
                pce_ishigami(64),
                &[("/analysis/pce/q_norm", Some(json!(1.5)))],
            ),
            "analysis.pce.q_norm: 1.5 is not allowed",
        ),
        (
            with(
                pce_ishigami(64),
                &[("/analysis/pce/check_base_samples", Some(json!(1)))],
            ),
            "analysis.pce.check_base_samples: 1 is not allowed",
        ),
        (
            with(
                pce_ishigami(64),
                &[("/analysis/pce/sparsity", Some(json!(3)))],
            ),
            "analysis.pce",
        ),
        (
            with(
                pce_ishigami(64),
                &[("/sampling/target_loo", Some(json!(0.01)))],
            ),
            "sampling.max_base_samples: missing",
        ),
        (
            with(
                pce_ishigami(64),
                &[
                    ("/sampling/target_loo", Some(json!(2.0))),
                    ("/sampling/max_base_samples", Some(json!(256))),
                ],
            ),
            "sampling.target_loo: 2 is not allowed",
        ),
        (
            with(ishigami_analytic(64), &[("/analysis/pce", Some(json!({})))]),
            "analysis.pce: only used with analysis.method \"pce\"",
        ),
    ];
    for (study, message) in cases {
        std::fs::write(dir.join("s.json"), study.to_string()).unwrap();
        let o = flexsa_in(&dir, &["validate", "s.json"]);
        assert_eq!(o.status.code(), Some(2), "{message}: {}", stderr(&o));
        assert!(
            stderr(&o).contains(message),
            "wanted {message:?} in {}",
            stderr(&o)
        );
    }
    std::fs::write(dir.join("s.json"), pce_ishigami(64).to_string()).unwrap();
    let rows = |n: usize, x3: f64| {
        let mut t = String::from("x1,x2,x3\n");
        for r in 0..n {
            t.push_str(&format!("{},0.5,{x3}\n", -3.0 + 0.5 * r as f64 / n as f64));
        }
        t
    };
    let outputs = |n: usize| format!("y\n{}", "1.0\n".repeat(n));
    let given: Vec<(String, String, &str)> = vec![
        ("x1,x2\n0,0\n".into(), outputs(1), "no column \"x3\""),
        (
            "x1,x2,x3,x4\n0,0,0,0\n".into(),
            outputs(1),
            "column \"x4\" is not a factor of the study",
        ),
        (
            rows(10, 3.5),
            outputs(10),
            "row 1, column \"x3\": 3.5 lies outside the factor's range",
        ),
        (
            rows(4, 0.0),
            outputs(4),
            "4 rows; an expansion in 3 factors needs at least 5",
        ),
        (
            rows(10, 0.0),
            outputs(9),
            "9 rows, but --given x.csv has 10",
        ),
        (
            "x1,x2,x3\n0,zero,0\n".into(),
            outputs(1),
            "`zero` is not a number",
        ),
    ];
    for (x, y, message) in given {
        std::fs::write(dir.join("x.csv"), x).unwrap();
        std::fs::write(dir.join("y.csv"), y).unwrap();
        let o = flexsa_in(
            &dir,
            &[
                "analyze",
                "s.json",
                "--given",
                "x.csv",
                "--outputs",
                "y.csv",
                "-o",
                "r.json",
            ],
        );
        assert_eq!(o.status.code(), Some(2), "{message}: {}", stderr(&o));
        assert!(
            stderr(&o).contains(message),
            "wanted {message:?} in {}",
            stderr(&o)
        );
        assert!(!dir.join("r.json").exists());
    }
}

/// Truth: Saltelli at N = 8192 (114,688 simulations; the fixture). The shipped
/// studies/korayem2013-pce.json, 1,024 expansion runs and a 32-row check (1,472 simulations),
/// gives every S1 and ST of log10 ve and log10 md within 0.013 of it (issue 27's target: 0.02),
/// each interval containing it, and its check agrees.
#[test]
fn korayem2013_pce_matches_the_saltelli_reference() {
    let dir = scratch("pce_study", "korayem");
    let study = concat!(env!("CARGO_MANIFEST_DIR"), "/studies/korayem2013-pce.json");
    let o = flexsa_in(
        &dir,
        &[
            "run",
            study,
            "-o",
            "r.json",
            "--no-store",
            "--no-html",
            "-q",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let r = read(&dir.join("r.json"));
    let reference = read(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/korayem2013_saltelli_8192.json"
    )));
    // README: 1,472 simulations (issue 27: at most 1,500).
    assert_eq!(r["sampling"]["evaluations"], 1472);
    for output in ["ve", "md"] {
        let ours = &r["outputs"][output];
        assert_eq!(ours["check"]["agrees"], true, "{output}: {}", ours["check"]);
        let mut worst: f64 = 0.0;
        for order in ["first_order", "total_order"] {
            for (factor, truth) in reference["outputs"][output][order].as_object().unwrap() {
                let t = truth["value"].as_f64().unwrap();
                let e = &ours[order][factor];
                let v = e["value"].as_f64().unwrap();
                worst = worst.max((v - t).abs());
                assert!(
                    (v - t).abs() <= 0.02,
                    "{output} {order} {factor}: {v} against {t}"
                );
                assert!(
                    e["ci_low"].as_f64().unwrap() <= t && t <= e["ci_high"].as_f64().unwrap(),
                    "{output} {order} {factor}: {e} against {t}"
                );
            }
        }
        // README and docs/findings.md: "within 0.013".
        assert!(worst < 0.013, "{output}: {worst}");
        eprintln!(
            "korayem2013-pce {output}: largest |index - reference| {worst:.4}, loo {}",
            ours["expansion"]["loo_error"]
        );
    }
}
