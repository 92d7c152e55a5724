//! Every estimator (salib, jansen, azzini) converges to the analytic indices, and its bootstrap
//! interval is not narrower than its scatter over designs (issue 12). Truths: Ishigami's closed-form variances
//! (Ishigami & Homma 1990; Sobol' & Levitan 1999) and Sobol's G (Saltelli & Sobol' 1995,
//! `V_i = 1 / (3 (1 + a_i)^2)`, `V = prod (1 + V_i) - 1`, `S_ij = V_i V_j / V`). The tolerance
//! of each index is derived from the estimator's own standard error, measured as the scatter
//! of the estimate over independently scrambled designs: the mean over R replicates must lie
//! within 5 standard errors of the mean (sd / sqrt R) of the truth, plus 1e-3 for the O(1/N)
//! bias of ratio estimators and for indices estimated almost exactly (scatter near 0). A
//! wrong formula (a missing factor 2, a swapped block) misses by far more than that.

use flexsa::analysis::{analyze, Estimator, SobolIndices, SobolOptions};
use flexsa::sampling::{saltelli, Factor, FactorSpace, SaltelliOptions};
use std::f64::consts::PI;

const N: usize = 1 << 11;
const REPLICATES: u64 = 24;

/// `[S1.., ST.., S2..]` of one analysis, values and half-widths.
fn flat(s: &SobolIndices) -> (Vec<f64>, Vec<f64>) {
    let all: Vec<_> = s
        .first_order
        .iter()
        .chain(&s.total_order)
        .chain(s.second_order.as_ref().unwrap().iter().map(|(_, _, e)| e))
        .collect();
    (
        all.iter().map(|e| e.value).collect(),
        all.iter().map(|e| e.half_width).collect(),
    )
}

fn check(name: &str, factors: Vec<Factor>, model: &dyn Fn(&[f64]) -> f64, truth: &[f64]) {
    let space = FactorSpace::new(factors).unwrap();
    for estimator in Estimator::ALL {
        let mut values = Vec::new();
        let mut widths = Vec::new();
        for r in 0..REPLICATES {
            let design = saltelli(
                &space,
                &SaltelliOptions {
                    base_samples: N,
                    scramble: true,
                    skip_first: false,
                    seed: 500 + r,
                    ..Default::default()
                },
            )
            .unwrap();
            let y: Vec<f64> = (0..design.layout().evaluations())
                .map(|k| model(design.point(k)))
                .collect();
            let opts = SobolOptions {
                bootstrap: 200,
                seed: r,
                estimator,
                ..Default::default()
            };
            let (v, h) = flat(&analyze(&design.layout(), &y, &opts).unwrap());
            values.push(v);
            widths.push(h);
        }
        let rf = REPLICATES as f64;
        for (q, t) in truth.iter().enumerate() {
            let mean = values.iter().map(|v| v[q]).sum::<f64>() / rf;
            let sd =
                (values.iter().map(|v| (v[q] - mean).powi(2)).sum::<f64>() / (rf - 1.0)).sqrt();
            let se = sd / rf.sqrt();
            assert!(
                (mean - t).abs() <= 5.0 * se + 1e-3,
                "{name} {} index {q}: mean {mean:.5} over {REPLICATES} replicates, truth {t:.5}, standard error {se:.2e}",
                estimator.name()
            );
            // The bootstrap half-width (1.96 sd of the resamples) is never much narrower than
            // 1.96 times the scatter over designs, where that scatter is not negligible. (It
            // is often wider: the bootstrap treats the base rows as independent, while a
            // scrambled Sobol design converges faster, so its intervals are conservative.)
            let half = widths.iter().map(|h| h[q]).sum::<f64>() / rf;
            if sd > 1e-3 {
                assert!(
                    half >= 0.5 * 1.96 * sd,
                    "{name} {} index {q}: mean half-width {half:.4} but 1.96 sd over designs {:.4}",
                    estimator.name(),
                    1.96 * sd
                );
            }
        }
    }
}

#[test]
fn every_estimator_converges_on_ishigami() {
    let (a, b) = (7.0f64, 0.1f64);
    let v1 = 0.5 * (1.0 + b * PI.powi(4) / 5.0).powi(2);
    let v2 = a * a / 8.0;
    let v13 = 8.0 * b * b * PI.powi(8) / 225.0;
    let v = v1 + v2 + v13;
    let truth = [
        v1 / v,
        v2 / v,
        0.0,
        (v1 + v13) / v,
        v2 / v,
        v13 / v,
        0.0,
        v13 / v,
        0.0,
    ];
    check(
        "Ishigami",
        (1..=3)
            .map(|i| Factor::uniform(&format!("x{i}"), -PI, PI))
            .collect(),
        &|x| x[0].sin() + a * x[1].sin().powi(2) + b * x[2].powi(4) * x[0].sin(),
        &truth,
    );
}

#[test]
fn every_estimator_converges_on_the_g_function() {
    let a = [0.0, 1.0, 4.5, 9.0, 99.0];
    let d = a.len();
    let vi: Vec<f64> = a
        .iter()
        .map(|ai| 1.0 / (3.0 * (1.0 + ai) * (1.0 + ai)))
        .collect();
    let v = vi.iter().map(|x| 1.0 + x).product::<f64>() - 1.0;
    let mut truth: Vec<f64> = vi.iter().map(|x| x / v).collect();
    truth.extend((0..d).map(|i| {
        vi[i]
            * (0..d)
                .filter(|&j| j != i)
                .map(|j| 1.0 + vi[j])
                .product::<f64>()
            / v
    }));
    for j in 0..d {
        for k in j + 1..d {
            truth.push(vi[j] * vi[k] / v);
        }
    }
    check(
        "G",
        (1..=d)
            .map(|i| Factor::uniform(&format!("x{i}"), 0.0, 1.0))
            .collect(),
        &|x| {
            x.iter()
                .zip(&a)
                .map(|(xi, ai)| ((4.0 * xi - 2.0).abs() + ai) / (1.0 + ai))
                .product()
        },
        &truth,
    );
}

/// The azzini and jansen estimators need the BA_i rows: a first-order design is refused with
/// a message naming the option and what to use instead.
#[test]
fn whole_design_estimators_refuse_a_first_order_design() {
    let space = FactorSpace::new(vec![Factor::uniform("x", 0.0, 1.0)]).unwrap();
    let design = saltelli(
        &space,
        &SaltelliOptions {
            base_samples: 64,
            second_order: false,
            ..Default::default()
        },
    )
    .unwrap();
    let y: Vec<f64> = design.points().iter().map(|x| x * x).collect();
    for estimator in [Estimator::Jansen, Estimator::Azzini] {
        let opts = SobolOptions {
            estimator,
            ..Default::default()
        };
        let e = analyze(&design.layout(), &y, &opts)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("estimator") && e.contains("second_order") && e.contains("salib"),
            "{e}"
        );
    }
    let salib = SobolOptions {
        estimator: Estimator::Salib,
        ..Default::default()
    };
    assert!(analyze(&design.layout(), &y, &salib).is_ok());
}
