//! Reproducibility, failed evaluations, errors and consistency diagnostics of the estimator.

use flexsa::analysis::{
    analyze, analyze_many, AnalysisError, Estimator, SobolIndices, SobolOptions,
};
use flexsa::sampling::{saltelli, Factor, FactorSpace, Layout, SaltelliOptions};
use rand::{Rng, SeedableRng};
use std::f64::consts::PI;

fn ishigami_outputs(n: usize) -> (Layout, Vec<f64>) {
    let space = FactorSpace::new(
        (1..=3)
            .map(|i| Factor::uniform(&format!("x{i}"), -PI, PI))
            .collect(),
    )
    .unwrap();
    let design = saltelli(
        &space,
        &SaltelliOptions {
            base_samples: n,
            ..Default::default()
        },
    )
    .unwrap();
    let l = design.layout();
    let y = (0..l.evaluations())
        .map(|k| {
            let x = design.point(k);
            x[0].sin() + 7.0 * x[1].sin().powi(2) + 0.1 * x[2].powi(4) * x[0].sin()
        })
        .collect();
    (l, y)
}

fn opts() -> SobolOptions {
    SobolOptions {
        bootstrap: 300,
        confidence: 0.95,
        seed: 17,
        // The synthetic truths of the diagnostics below are derived for SALib's formulas.
        estimator: Estimator::Salib,
    }
}

/// Every number of the result, as text (shortest round-trip form: equal text = equal bits).
fn fingerprint(s: &[SobolIndices]) -> String {
    serde_json::to_string(s).unwrap()
}

/// Truth: the bootstrap draws resample r from a generator keyed by (seed, r), so the thread count
/// cannot change any number.
#[test]
fn bit_identical_on_one_and_two_threads() {
    let (l, y) = ishigami_outputs(1 << 10);
    let y2: Vec<f64> = y.iter().map(|v| v * v).collect();
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| analyze_many(&l, &[&y, &y2], &opts()).unwrap())
    };
    let one = fingerprint(&run(1));
    assert_eq!(one, fingerprint(&run(2)));
    assert_eq!(one, fingerprint(&run(3)));
    // An output analysed alone or together with others (one shared bootstrap) gives the same bits.
    assert_eq!(
        fingerprint(&[analyze(&l, &y2, &opts()).unwrap()]),
        fingerprint(&run(2)[1..])
    );
    // The seed matters: another seed gives other intervals, same point estimates.
    let other = analyze(&l, &y, &SobolOptions { seed: 18, ..opts() }).unwrap();
    let first = &run(1)[0];
    assert_ne!(first.first_order[0].ci_low, other.first_order[0].ci_low);
    assert_eq!(first.first_order[0].value, other.first_order[0].value);
}

/// Truth: dropping the base rows with a NaN must give exactly the analysis of the design without
/// those rows (same standardisation, same estimators, same resampled positions).
#[test]
fn failed_rows_are_dropped_consistently() {
    let (l, y) = ishigami_outputs(512);
    let rpb = l.rows_per_base();
    let mut rng = rand::rngs::StdRng::seed_from_u64(1);
    let failed_rows: Vec<usize> = (0..l.base_samples)
        .filter(|_| rng.random::<f64>() < 0.05)
        .collect();
    assert!(!failed_rows.is_empty());
    let mut with_nan = y.clone();
    for (i, &r) in failed_rows.iter().enumerate() {
        // A different failing evaluation in each row (A, an AB, a BA or B).
        with_nan[r * rpb + i % rpb] = f64::NAN;
    }
    let reduced: Vec<f64> = (0..l.base_samples)
        .filter(|r| !failed_rows.contains(r))
        .flat_map(|r| y[r * rpb..(r + 1) * rpb].to_vec())
        .collect();
    let l_reduced = Layout {
        base_samples: l.base_samples - failed_rows.len(),
        ..l
    };
    let a = analyze(&l, &with_nan, &opts()).unwrap();
    let b = analyze(&l_reduced, &reduced, &opts()).unwrap();
    assert_eq!(a.failed, failed_rows.len());
    assert_eq!(a.used_base_rows, l_reduced.base_samples);
    assert_eq!(
        serde_json::to_string(&a.first_order).unwrap(),
        serde_json::to_string(&b.first_order).unwrap()
    );
    assert_eq!(
        serde_json::to_string(&a.total_order).unwrap(),
        serde_json::to_string(&b.total_order).unwrap()
    );
    assert_eq!(
        serde_json::to_string(&a.second_order).unwrap(),
        serde_json::to_string(&b.second_order).unwrap()
    );
    assert_eq!((a.mean, a.std), (b.mean, b.std));
}

#[test]
fn more_than_ten_percent_failed_is_an_error() {
    let (l, mut y) = ishigami_outputs(100);
    let rpb = l.rows_per_base();
    for r in 0..10 {
        y[r * rpb] = f64::NAN;
    }
    assert!(analyze(&l, &y, &opts()).is_ok(), "exactly 10% is allowed");
    y[10 * rpb + 1] = f64::INFINITY;
    match analyze(&l, &y, &opts()) {
        Err(
            e @ AnalysisError::TooManyFailed {
                failed: 11,
                base_samples: 100,
                ..
            },
        ) => {
            assert!(e.to_string().contains("11 of 100"), "{e}")
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn bad_input_gets_clear_errors() {
    let (l, y) = ishigami_outputs(64);
    let e = analyze(&l, &y[1..], &opts()).unwrap_err();
    assert!(
        e.to_string().contains(&format!("{} values", y.len() - 1)),
        "{e}"
    );
    let e = analyze(&l, &vec![2.5; y.len()], &opts()).unwrap_err();
    assert!(
        matches!(e, AnalysisError::ConstantOutput { .. }) && e.to_string().contains("2.5"),
        "{e}"
    );
    let e = analyze(
        &l,
        &y,
        &SobolOptions {
            confidence: 1.0,
            ..opts()
        },
    )
    .unwrap_err();
    assert!(e.to_string().contains("confidence"), "{e}");
    let e = analyze(
        &l,
        &y,
        &SobolOptions {
            bootstrap: 1,
            ..opts()
        },
    )
    .unwrap_err();
    assert!(e.to_string().contains("bootstrap"), "{e}");
    let e = analyze(
        &Layout {
            base_samples: 1,
            dim: 3,
            second_order: true,
        },
        &y[..8],
        &opts(),
    )
    .unwrap_err();
    assert!(e.to_string().contains("base_samples"), "{e}");
}

/// Synthetic outputs with known (impossible) index values make each diagnostic fire:
/// D = 1, A and B independent N(0, 1), AB = A + 0.5 B, so S1 -> 0.5 while ST -> 0.125 < S1;
/// with AB = 3 B instead, S1 -> 3, above 1.
#[test]
fn diagnostics_report_inconsistencies() {
    let n = 4096;
    let l = Layout {
        base_samples: n,
        dim: 1,
        second_order: false,
    };
    let mut rng = rand::rngs::StdRng::seed_from_u64(2);
    let mut normal = || rand_distr::Distribution::sample(&rand_distr::StandardNormal, &mut rng);
    let base: Vec<(f64, f64)> = (0..n).map(|_| (normal(), normal())).collect();
    let make = |ab: &dyn Fn(f64, f64) -> f64| {
        base.iter()
            .flat_map(|&(a, b)| [a, ab(a, b), b])
            .collect::<Vec<f64>>()
    };

    let s = analyze(&l, &make(&|a, b| a + 0.5 * b), &opts()).unwrap();
    assert!(
        (s.first_order[0].value - 0.5).abs() < 0.1 && (s.total_order[0].value - 0.125).abs() < 0.05
    );
    assert!(
        s.checks
            .warnings
            .iter()
            .any(|w| w.contains("below its first-order index")),
        "{:?}",
        s.checks.warnings
    );

    let s = analyze(&l, &make(&|_, b| 3.0 * b), &opts()).unwrap();
    let w = &s.checks.warnings;
    assert!(
        w.iter()
            .any(|w| w.contains("sum to") && w.contains("above 1")),
        "{w:?}"
    );
    assert!(
        w.iter()
            .any(|w| w.contains("S1 of factor 1") && w.contains("outside [0, 1]")),
        "{w:?}"
    );
    assert_eq!(s.checks.sum_first_order, s.first_order[0].value);

    // D = 2 with second order, AB_1 = AB_2 = A (so S1 = ST = 0) and BA_1 = 2 A: V_12 -> 2, so
    // S12 -> 2, more than the total-order index can hold.
    let l2 = Layout {
        base_samples: n,
        dim: 2,
        second_order: true,
    };
    let y: Vec<f64> = base
        .iter()
        .flat_map(|&(a, b)| [a, a, a, 2.0 * a, b, b])
        .collect();
    let s = analyze(&l2, &y, &opts()).unwrap();
    let w = &s.checks.warnings;
    assert!(
        (s.second_order.as_ref().unwrap()[0].2.value - 2.0).abs() < 0.2,
        "{:?}",
        s.second_order
    );
    assert!(
        w.iter()
            .any(|w| w.contains("Factor 1: S1 plus its second-order indices exceeds")),
        "{w:?}"
    );
    assert!(
        w.iter()
            .any(|w| w.contains("First- plus second-order indices sum to")),
        "{w:?}"
    );

    // A consistent, well-resolved case (Ishigami, N = 2^14) raises no warning at all. (At N = 2^12
    // the S13 interval is +/-0.053 and the width hint rightly fires, asking for N = 8192.)
    let (l, y) = ishigami_outputs(1 << 14);
    let s = analyze(&l, &y, &opts()).unwrap();
    assert!(s.checks.warnings.is_empty(), "{:?}", s.checks.warnings);
    let sum_s2 = s
        .second_order
        .as_ref()
        .unwrap()
        .iter()
        .map(|t| t.2.value)
        .sum::<f64>();
    assert_eq!(s.checks.sum_second_order, Some(sum_s2));

    // Too small a design: the interval-width hint names a larger N.
    let (l, y) = ishigami_outputs(64);
    let s = analyze(&l, &y, &opts()).unwrap();
    assert!(
        s.checks
            .warnings
            .iter()
            .any(|w| w.contains("increase base_samples to about")),
        "{:?}",
        s.checks.warnings
    );
}
