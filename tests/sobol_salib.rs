//! Agreement with SALib 1.6.0, the peer tool (fixture: tests/fixtures/salib_make_fixture.py,
//! versions recorded in tests/fixtures/salib_sobol.json).

use flexsa::analysis::sobol::{analyze_with_resamples, DrawnRows};
use flexsa::analysis::{analyze, Estimate, Estimator, SobolIndices, SobolOptions};
use flexsa::sampling::{
    read_outputs_csv, saltelli, Factor, FactorSpace, Layout, RowOrder, SaltelliOptions,
};
use serde_json::Value;
use std::f64::consts::PI;

fn fixture(name: &str) -> std::fs::File {
    std::fs::File::open(format!(
        "{}/tests/fixtures/{name}",
        env!("CARGO_MANIFEST_DIR")
    ))
    .expect("fixture")
}

fn cases() -> Vec<Value> {
    let v: Value = serde_json::from_reader(fixture("salib_sobol.json")).unwrap();
    assert_eq!(v["salib"], "1.6.0", "fixture must come from SALib 1.6.0");
    v["cases"].as_array().unwrap().clone()
}

fn case(name: &str) -> Value {
    cases().into_iter().find(|c| c["name"] == name).unwrap()
}

fn layout(c: &Value) -> Layout {
    Layout {
        base_samples: c["base_samples"].as_u64().unwrap() as usize,
        dim: c["dim"].as_u64().unwrap() as usize,
        second_order: c["second_order"].as_bool().unwrap(),
    }
}

fn outputs(c: &Value) -> Vec<f64> {
    let name = c["name"].as_str().unwrap();
    let (names, mut cols) = read_outputs_csv(
        fixture(&format!("salib_{name}_outputs.csv")),
        &layout(c),
        RowOrder::Salib,
    )
    .unwrap();
    assert_eq!(names, ["y"]);
    cols.remove(0)
}

fn vector(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

/// SALib's S2 / S2_conf matrices (upper triangle) in flexsa's pair order (i < j, lexicographic).
fn upper(v: &Value, d: usize) -> Vec<f64> {
    (0..d)
        .flat_map(|i| (i + 1..d).map(move |j| (i, j)))
        .map(|(i, j)| v[i][j].as_f64().unwrap())
        .collect()
}

fn s2(s: &SobolIndices) -> Vec<Estimate> {
    s.second_order
        .as_ref()
        .unwrap()
        .iter()
        .map(|t| t.2)
        .collect()
}

fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// The designs of SALib's sampler (unscrambled Sobol, skip_values = 1) and flexsa's default
/// (unscrambled, skip_first) are the same matrices in the same row order, value for value.
#[test]
fn design_equals_salib_sampler() {
    let ishigami = (1..=3)
        .map(|i| Factor::uniform(&format!("x{i}"), -PI, PI))
        .collect();
    let noisy = vec![
        Factor::uniform("a", 0.0, 1.0),
        Factor::uniform("b", -1.0, 1.0),
        Factor::uniform("c", 0.0, 2.0),
        Factor::uniform("d", 0.0, PI),
    ];
    for (name, factors) in [("small", ishigami), ("noisy_first", noisy)] {
        let c = case(name);
        let l = layout(&c);
        let space = FactorSpace::new(factors).unwrap();
        let opts = SaltelliOptions {
            base_samples: l.base_samples,
            second_order: l.second_order,
            ..Default::default()
        };
        let design = saltelli(&space, &opts).unwrap();
        assert_eq!(design.layout(), l);
        let text = std::io::read_to_string(fixture(&format!("salib_{name}_design.csv"))).unwrap();
        let salib: Vec<f64> = text
            .lines()
            .skip(1)
            .flat_map(|l| {
                l.split(',')
                    .map(|v| v.parse::<f64>().unwrap())
                    .collect::<Vec<_>>()
            })
            .collect();
        assert_eq!(design.points().len(), salib.len());
        let diff = max_diff(design.points(), &salib);
        eprintln!("{name}: max |flexsa - SALib| over the design = {diff:e}");
        assert_eq!(diff, 0.0, "{name}: design differs from SALib's");
    }
}

/// Point estimates S1, ST, S2 equal SALib's to 1e-12 on the same outputs (exact formulas, only
/// rounding differs). SALib's *_conf come from other random resamples, so the half-widths agree only
/// statistically: the sd of a bootstrap sd estimate from R = 1000 replicates is about
/// 1/sqrt(2R) = 2.2% of it, so two independent ones differ by 3.2% (1 sd); 15% is 4.7 sd.
#[test]
fn point_estimates_equal_salib() {
    for name in ["ishigami", "noisy", "noisy_first"] {
        let c = case(name);
        let l = layout(&c);
        let opts = SobolOptions {
            bootstrap: 1000,
            confidence: 0.95,
            seed: 5,
            // SALib's formulas are the `salib` estimator; the default differs on purpose.
            estimator: Estimator::Salib,
        };
        let s = analyze(&l, &outputs(&c), &opts).unwrap();
        let value = |e: &[Estimate]| e.iter().map(|e| e.value).collect::<Vec<_>>();
        let half = |e: &[Estimate]| e.iter().map(|e| e.half_width).collect::<Vec<_>>();
        let mut pairs = vec![
            (
                "S1",
                value(&s.first_order),
                vector(&c["S1"]),
                half(&s.first_order),
                vector(&c["S1_conf"]),
            ),
            (
                "ST",
                value(&s.total_order),
                vector(&c["ST"]),
                half(&s.total_order),
                vector(&c["ST_conf"]),
            ),
        ];
        if l.second_order {
            let e = s2(&s);
            pairs.push((
                "S2",
                value(&e),
                upper(&c["S2"], l.dim),
                half(&e),
                upper(&c["S2_conf"], l.dim),
            ));
        }
        for (what, ours, salib, our_conf, salib_conf) in pairs {
            let diff = max_diff(&ours, &salib);
            eprintln!("{name} {what}: max |flexsa - SALib| = {diff:e}");
            assert!(diff <= 1e-12, "{name} {what}: {ours:?} vs SALib {salib:?}");
            for (a, b) in our_conf.iter().zip(&salib_conf) {
                assert!(
                    (a / b - 1.0).abs() < 0.15,
                    "{name} {what}_conf: {a} vs SALib {b}"
                );
            }
        }
    }
}

/// Fed the very rows SALib resampled, the bootstrap reproduces SALib's *_conf (z sd, ddof = 1)
/// and the NumPy percentiles of SALib's own replicates to 1e-12.
#[test]
fn bootstrap_on_salib_resamples_equals_salib() {
    let c = case("small");
    let l = layout(&c);
    let rows: Vec<Vec<usize>> = c["resample_rows"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| {
            r.as_array()
                .unwrap()
                .iter()
                .map(|i| i.as_u64().unwrap() as usize)
                .collect()
        })
        .collect();
    assert_eq!(rows.len(), c["num_resamples"].as_u64().unwrap() as usize);
    // SALib's `r` matrix: row n, column b is the n-th row resample b draws.
    let positions: Vec<i64> = (0..l.base_samples)
        .flat_map(|n| rows.iter().map(move |r| r[n] as i64))
        .collect();
    let drawn = DrawnRows {
        positions: &positions,
        resamples: rows.len(),
    };
    let s = analyze_with_resamples(&l, &outputs(&c), 0.95, Estimator::Salib, drawn, &[]).unwrap();
    let half = |e: &[Estimate]| e.iter().map(|e| e.half_width).collect::<Vec<_>>();
    let lo = |e: &[Estimate]| e.iter().map(|e| e.ci_low).collect::<Vec<_>>();
    let hi = |e: &[Estimate]| e.iter().map(|e| e.ci_high).collect::<Vec<_>>();
    let checks = [
        ("S1_conf", half(&s.first_order), vector(&c["S1_conf"])),
        ("ST_conf", half(&s.total_order), vector(&c["ST_conf"])),
        ("S2_conf", half(&s2(&s)), upper(&c["S2_conf"], l.dim)),
        (
            "S1 2.5%",
            lo(&s.first_order),
            vector(&c["S1_percentile"][0]),
        ),
        (
            "S1 97.5%",
            hi(&s.first_order),
            vector(&c["S1_percentile"][1]),
        ),
        (
            "ST 2.5%",
            lo(&s.total_order),
            vector(&c["ST_percentile"][0]),
        ),
        (
            "ST 97.5%",
            hi(&s.total_order),
            vector(&c["ST_percentile"][1]),
        ),
    ];
    for (what, ours, salib) in checks {
        let diff = max_diff(&ours, &salib);
        eprintln!("small {what}: max |flexsa - SALib| = {diff:e}");
        assert!(diff <= 1e-12, "{what}: {ours:?} vs SALib {salib:?}");
    }
}
