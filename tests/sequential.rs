//! Sequential sampling, the estimator in the report and the dummy factor, through the study
//! layer (issue 12). Truths: the store's counts of computed and reused evaluations (each round
//! computes only its new base rows), a plain run at the final N (the sequential report's indices
//! must be the same numbers), and the Ishigami function's analytic zeros (S1 of x3, S2 of
//! x1 and x2, S2 of x2 and x3) for the dummy's noise floor.

mod common;

use std::path::PathBuf;
use std::sync::atomic::AtomicBool;

use flexsa::batch::Silent;
use flexsa::pipeline::{run_with, RunOptions, StoreTarget};
use flexsa::report::Report;
use flexsa::sequential;
use flexsa::store::Fingerprint;
use flexsa::study::Study;
use serde_json::{json, Value};

fn ishigami(sampling: Value, analysis: Value) -> Study {
    let study = common::studies::with(
        common::studies::ishigami_analytic(0),
        &[("/sampling", Some(sampling)), ("/analysis", Some(analysis))],
    );
    Study::parse(&study.to_string()).unwrap()
}

/// A store in a scratch directory (removed when the directory is dropped).
fn store_path(name: &str) -> (common::Scratch, PathBuf) {
    let dir = common::scratch("sequential", name);
    let path = dir.join("s.flexsa.sqlite");
    (dir, path)
}

fn run(study: &Study, store: Option<&PathBuf>) -> Report {
    let stop = AtomicBool::new(false);
    sequential::run(
        study,
        &RunOptions {
            threads: Some(2),
            store: store.map(|p| StoreTarget {
                path: p.clone(),
                fresh: false,
            }),
            study_text: "",
            command_line: Vec::new(),
            observer: &Silent,
            stop: &stop,
        },
    )
    .unwrap()
}

fn json_of(r: &Report) -> Value {
    serde_json::from_str(&r.to_json()).unwrap()
}

/// Every half-width of the report's outputs (S1, ST, S2).
fn half_widths(r: &Value) -> Vec<f64> {
    let mut out = Vec::new();
    for order in ["first_order", "total_order", "second_order"] {
        for e in r["outputs"]["y"][order].as_object().unwrap().values() {
            out.push(e["half_width"].as_f64().unwrap());
        }
    }
    out
}

#[test]
fn rounds_double_n_reuse_every_evaluation_and_stop_at_the_target() {
    let study = ishigami(
        json!({ "base_samples": 64, "seed": 1, "target_half_width": 0.05, "max_base_samples": 8192 }),
        json!({ "bootstrap": 200 }),
    );
    let (_dir, path) = store_path("target");
    let report = run(&study, Some(&path));
    let rounds = report.sampling.rounds.as_ref().unwrap();
    let stop = report.sampling.stop.as_ref().unwrap();
    assert_eq!(stop.reason, "target_reached", "{}", stop.message);
    assert!(rounds.len() >= 2, "{rounds:?}");
    // D = 3: 8 evaluations per base row; round k computes only the rows N_{k-1}..N_k.
    let mut previous = 0;
    for (k, r) in rounds.iter().enumerate() {
        assert_eq!(r.base_samples, 64 << k);
        assert_eq!(r.evaluations, 8 * r.base_samples);
        assert_eq!(r.evaluations_computed, r.evaluations - previous, "{r:?}");
        previous = r.evaluations;
        assert!(r.wall_s >= r.overhead_s);
    }
    // It stopped at the first round whose widest half-width met the target.
    for r in &rounds[..rounds.len() - 1] {
        assert!(r.widest_half_width > 0.05, "{r:?}");
    }
    let last = rounds.last().unwrap();
    assert!(last.widest_half_width <= 0.05 && last.too_wide == 0);
    let v = json_of(&report);
    assert!(half_widths(&v).iter().all(|h| *h <= 0.05));
    assert_eq!(report.run.evaluations_computed, last.evaluations);
    assert_eq!(v["sampling"]["base_samples"], json!(last.base_samples));

    // A plain run at the final N on the same store computes nothing and gives the same indices.
    let mut plain = study.clone();
    plain.sequential = None;
    plain.sampling.base_samples = last.base_samples;
    let stop_flag = AtomicBool::new(false);
    let again = run_with(
        &plain,
        &RunOptions {
            threads: Some(1),
            store: Some(StoreTarget {
                path: path.clone(),
                fresh: false,
            }),
            study_text: "",
            command_line: Vec::new(),
            observer: &Silent,
            stop: &stop_flag,
        },
    )
    .unwrap();
    assert_eq!(again.run.evaluations_computed, 0);
    assert_eq!(json_of(&again)["outputs"], v["outputs"]);
}

#[test]
fn the_cap_stops_the_rounds_and_names_the_indices_still_too_wide() {
    let study = ishigami(
        json!({ "base_samples": 64, "seed": 1, "target_half_width": 0.001, "max_base_samples": 256 }),
        json!({ "bootstrap": 100 }),
    );
    // Without --store the rounds share a temporary store, and still reuse every evaluation.
    let report = run(&study, None);
    let rounds = report.sampling.rounds.as_ref().unwrap();
    let stop = report.sampling.stop.as_ref().unwrap();
    assert_eq!(stop.reason, "max_base_samples");
    assert_eq!(
        rounds.iter().map(|r| r.base_samples).collect::<Vec<_>>(),
        [64, 128, 256]
    );
    assert_eq!(report.run.evaluations_computed, 8 * 256);
    assert!(report.run.store.is_none());
    assert_eq!(stop.too_wide.len(), rounds[2].too_wide);
    assert!(
        stop.too_wide.iter().any(|n| n.starts_with("y: ST of x1")),
        "{:?}",
        stop.too_wide
    );
    assert!(
        stop.message.contains("max_base_samples"),
        "{}",
        stop.message
    );

    // A wall-time budget already spent after the first round stops there.
    let mut tight = study.clone();
    tight.sequential.as_mut().unwrap().max_wall_s = Some(1e-9);
    let report = run(&tight, None);
    assert_eq!(report.sampling.stop.as_ref().unwrap().reason, "max_wall_s");
    assert_eq!(report.sampling.rounds.as_ref().unwrap().len(), 1);
}

#[test]
fn the_report_names_the_estimator_and_salib_can_be_pinned() {
    let sampling = json!({ "base_samples": 256, "seed": 2 });
    let default = json_of(&run(
        &ishigami(sampling.clone(), json!({ "bootstrap": 50 })),
        None,
    ));
    assert_eq!(default["outputs"]["y"]["estimator"], "azzini");
    assert_eq!(
        default["study"]["definition"]["analysis"]["estimator"],
        "azzini"
    );
    let salib = json_of(&run(
        &ishigami(sampling, json!({ "bootstrap": 50, "estimator": "salib" })),
        None,
    ));
    assert_eq!(salib["outputs"]["y"]["estimator"], "salib");
    assert_ne!(
        salib["outputs"]["y"]["first_order"],
        default["outputs"]["y"]["first_order"]
    );
    // A first-order design falls back to salib, the one estimator that works without BA_i.
    let first = ishigami(
        json!({ "base_samples": 64, "seed": 2, "second_order": false }),
        json!({ "bootstrap": 50 }),
    );
    assert_eq!(
        json_of(&run(&first, None))["outputs"]["y"]["estimator"],
        "salib"
    );
}

#[test]
fn the_dummy_factor_sets_a_noise_floor_and_keys_the_store_only_when_on() {
    let sampling = json!({ "base_samples": 1024, "seed": 3 });
    let without = ishigami(sampling.clone(), json!({ "bootstrap": 200 }));
    let off = ishigami(
        sampling.clone(),
        json!({ "bootstrap": 200, "dummy": false }),
    );
    let on = ishigami(sampling, json!({ "bootstrap": 200, "dummy": true }));
    assert_eq!(Fingerprint::of(&off), Fingerprint::of(&without));
    assert_ne!(Fingerprint::of(&on).hash, Fingerprint::of(&without).hash);
    assert_eq!(on.evaluations(), 1024 * 10);

    let v = json_of(&run(&on, None));
    assert_eq!(v["factors"], json!(["x1", "x2", "x3", "dummy"]));
    let y = &v["outputs"]["y"];
    // The model ignores the dummy: azzini estimates its indices exactly, as 0.
    assert_eq!(
        y["first_order"]["dummy"]["value"].as_f64().unwrap().abs(),
        0.0
    );
    assert_eq!(
        y["total_order"]["dummy"]["ci_high"].as_f64().unwrap().abs(),
        0.0
    );
    let floor = &y["noise_floor"];
    assert_eq!(floor["factor"], "dummy");
    assert_eq!(floor["first_order"], json!(0.0));
    let under: Vec<&str> = floor["indistinguishable_from_zero"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s.as_str().unwrap())
        .collect();
    // Ishigami's analytic zeros are under the floor; its non-zero indices are not.
    for zero in ["S1 of x3", "S2 of x1 and x2", "S2 of x2 and x3"] {
        assert!(under.contains(&zero), "{zero} missing from {under:?}");
    }
    for nonzero in [
        "S1 of x1",
        "S1 of x2",
        "ST of x1",
        "ST of x2",
        "ST of x3",
        "S2 of x1 and x3",
    ] {
        assert!(!under.contains(&nonzero), "{nonzero} in {under:?}");
    }
    assert!(under.iter().all(|n| !n.contains("dummy")));
    // Without the dummy there is no noise-floor section.
    assert!(json_of(&run(&without, None))["outputs"]["y"]
        .get("noise_floor")
        .is_none());
}
