//! Mean squared error and interval coverage of the Sobol estimators against analytic indices,
//! over independently scrambled Sobol designs (issue 12).
//!
//! `cargo run --release --example estimator_mse [replicates] [bootstrap]` (defaults 200 and
//! 200; a few minutes on two cores). For each test function, N and estimator it prints the
//! MSE averaged over the function's indices (S1, ST and S2 together, then each order alone as
//! a ratio to SALib's) and the share of 95% percentile intervals that hold the analytic value.
//! The truths are closed forms: Ishigami (Ishigami & Homma 1990; Sobol' & Levitan 1999),
//! Sobol's G (Saltelli & Sobol' 1995: `V_i = 1 / (3 (1 + a_i)^2)`,
//! `V = prod (1 + V_i) - 1`, `S_ij = V_i V_j / V`), and a linear model of uniform factors
//! (`S_i = ST_i = c_i^2 / sum c^2`, `S_ij = 0`).

use flexsa::analysis::{analyze, Estimator, SobolIndices, SobolOptions};
use flexsa::sampling::{saltelli, Factor, FactorSpace, SaltelliOptions};
use rayon::prelude::*;
use std::f64::consts::PI;

/// A test function with its analytic indices.
struct TestFunction {
    name: String,
    factors: Vec<Factor>,
    model: Box<dyn Fn(&[f64]) -> f64 + Sync>,
    s1: Vec<f64>,
    st: Vec<f64>,
    /// S_jk for j < k in lexicographic order.
    s2: Vec<f64>,
}

fn pairs(d: usize) -> Vec<(usize, usize)> {
    (0..d)
        .flat_map(|j| (j + 1..d).map(move |k| (j, k)))
        .collect()
}

fn ishigami() -> TestFunction {
    let (a, b) = (7.0f64, 0.1f64);
    let v1 = 0.5 * (1.0 + b * PI.powi(4) / 5.0).powi(2);
    let v2 = a * a / 8.0;
    let v13 = 8.0 * b * b * PI.powi(8) / 225.0;
    let v = v1 + v2 + v13;
    TestFunction {
        name: "Ishigami".into(),
        factors: (1..=3)
            .map(|i| Factor::uniform(&format!("x{i}"), -PI, PI))
            .collect(),
        model: Box::new(move |x| {
            x[0].sin() + a * x[1].sin().powi(2) + b * x[2].powi(4) * x[0].sin()
        }),
        s1: vec![v1 / v, v2 / v, 0.0],
        st: vec![(v1 + v13) / v, v2 / v, v13 / v],
        s2: vec![0.0, v13 / v, 0.0],
    }
}

fn g_function(a: Vec<f64>) -> TestFunction {
    let d = a.len();
    let vi: Vec<f64> = a
        .iter()
        .map(|ai| 1.0 / (3.0 * (1.0 + ai).powi(2)))
        .collect();
    let v = vi.iter().map(|x| 1.0 + x).product::<f64>() - 1.0;
    let st = (0..d)
        .map(|i| {
            vi[i]
                * (0..d)
                    .filter(|&j| j != i)
                    .map(|j| 1.0 + vi[j])
                    .product::<f64>()
                / v
        })
        .collect();
    let label = a
        .iter()
        .map(|x| format!("{x}"))
        .collect::<Vec<_>>()
        .join(",");
    let coef = a.clone();
    TestFunction {
        name: format!("G a=[{label}]"),
        factors: (1..=d)
            .map(|i| Factor::uniform(&format!("x{i}"), 0.0, 1.0))
            .collect(),
        model: Box::new(move |x| {
            x.iter()
                .zip(&coef)
                .map(|(xi, ai)| ((4.0 * xi - 2.0).abs() + ai) / (1.0 + ai))
                .product()
        }),
        s1: vi.iter().map(|x| x / v).collect(),
        st,
        s2: pairs(d).iter().map(|&(j, k)| vi[j] * vi[k] / v).collect(),
    }
}

fn linear(c: Vec<f64>) -> TestFunction {
    let d = c.len();
    let total: f64 = c.iter().map(|x| x * x).sum();
    let s: Vec<f64> = c.iter().map(|x| x * x / total).collect();
    let label = c
        .iter()
        .map(|x| format!("{x}"))
        .collect::<Vec<_>>()
        .join(",");
    let coef = c.clone();
    TestFunction {
        name: format!("linear c=[{label}]"),
        factors: (1..=d)
            .map(|i| Factor::uniform(&format!("x{i}"), 0.0, 1.0))
            .collect(),
        model: Box::new(move |x| x.iter().zip(&coef).map(|(xi, ci)| xi * ci).sum()),
        s1: s.clone(),
        st: s,
        s2: vec![0.0; d * (d - 1) / 2],
    }
}

/// Squared errors and coverage flags of one analysis, per index, `[S1.., ST.., S2..]`.
fn errors(f: &TestFunction, s: &SobolIndices) -> Vec<(f64, bool)> {
    let second = s.second_order.as_ref().expect("second-order design");
    let est = s
        .first_order
        .iter()
        .chain(&s.total_order)
        .chain(second.iter().map(|(_, _, e)| e));
    let truth = f.s1.iter().chain(&f.st).chain(&f.s2);
    est.zip(truth)
        .map(|(e, t)| ((e.value - t).powi(2), e.ci_low <= *t && *t <= e.ci_high))
        .collect()
}

fn main() {
    let mut args = std::env::args().skip(1);
    let replicates: u64 = args.next().map_or(200, |a| a.parse().expect("replicates"));
    let bootstrap: usize = args.next().map_or(200, |a| a.parse().expect("bootstrap"));
    let functions = vec![
        ishigami(),
        g_function(vec![0.0, 1.0, 4.5, 9.0, 99.0, 99.0, 99.0, 99.0]),
        g_function(vec![0.0, 0.0, 0.0, 0.0]),
        g_function(vec![
            0.0, 0.1, 0.2, 0.5, 1.0, 2.0, 3.0, 5.0, 9.0, 20.0, 50.0, 99.0,
        ]),
        linear(vec![1.0, 1.5, 2.0, 3.0, 5.0, 0.5]),
    ];
    let estimators = Estimator::ALL;
    println!(
        "{replicates} scrambled replicates per cell, {bootstrap} bootstrap resamples, 95% percentile intervals"
    );
    println!(
        "| function | D | N | MSE salib | {} | coverage {} |",
        estimators[1..]
            .iter()
            .map(|e| format!("{0}/salib (all; S1, ST, S2)", e.name()))
            .collect::<Vec<_>>()
            .join(" | "),
        estimators.map(|e| e.name()).join(" / ")
    );
    println!(
        "|---|---|---|---|{}---|",
        "---|".repeat(estimators.len() - 1)
    );
    let mut worst = vec![0.0f64; estimators.len()];
    let mut ratio_sum = vec![0.0f64; estimators.len()];
    let mut cells = 0usize;
    let mut cover_all = vec![(0usize, 0usize); estimators.len()];
    for f in &functions {
        let d = f.factors.len();
        let space = FactorSpace::new(f.factors.clone()).unwrap();
        for n in [64usize, 256, 1024, 4096] {
            // results[r][e] = per-index (squared error, covered).
            let results: Vec<Vec<Vec<(f64, bool)>>> = (0..replicates)
                .into_par_iter()
                .map(|r| {
                    let design = saltelli(
                        &space,
                        &SaltelliOptions {
                            base_samples: n,
                            second_order: true,
                            scramble: true,
                            skip_first: false,
                            seed: 1000 + r,
                            ..Default::default()
                        },
                    )
                    .unwrap();
                    let y: Vec<f64> = (0..design.layout().evaluations())
                        .map(|k| (f.model)(design.point(k)))
                        .collect();
                    estimators
                        .iter()
                        .map(|&estimator| {
                            let opts = SobolOptions {
                                bootstrap,
                                confidence: 0.95,
                                seed: r,
                                estimator,
                            };
                            errors(f, &analyze(&design.layout(), &y, &opts).unwrap())
                        })
                        .collect()
                })
                .collect();
            let m = 2 * d + d * (d - 1) / 2;
            // Mean squared error over replicates and the indices in `range`, per estimator.
            let mse = |e: usize, range: std::ops::Range<usize>| -> f64 {
                let len = range.len() as f64;
                results
                    .iter()
                    .map(|rep| range.clone().map(|q| rep[e][q].0).sum::<f64>() / len)
                    .sum::<f64>()
                    / replicates as f64
            };
            let coverage = |e: usize| -> (usize, usize) {
                let hit = results
                    .iter()
                    .map(|rep| rep[e].iter().filter(|x| x.1).count())
                    .sum();
                (hit, results.len() * m)
            };
            let base = mse(0, 0..m);
            let mut cols = Vec::new();
            for e in 1..estimators.len() {
                let ratio = mse(e, 0..m) / base;
                worst[e] = worst[e].max(ratio);
                ratio_sum[e] += ratio;
                let by_order = [0..d, d..2 * d, 2 * d..m]
                    .map(|r| format!("{:.2}", mse(e, r.clone()) / mse(0, r)))
                    .join(", ");
                cols.push(format!("{ratio:.2} ({by_order})"));
            }
            let cov: Vec<String> = (0..estimators.len())
                .map(|e| {
                    let (hit, all) = coverage(e);
                    cover_all[e].0 += hit;
                    cover_all[e].1 += all;
                    format!("{:.3}", hit as f64 / all as f64)
                })
                .collect();
            cells += 1;
            println!(
                "| {} | {d} | {n} | {base:.2e} | {} | {} |",
                f.name,
                cols.join(" | "),
                cov.join(" / ")
            );
        }
    }
    for e in 1..estimators.len() {
        println!(
            "{}: MSE / salib's, mean over the {cells} cells {:.2}, worst cell {:.2}",
            estimators[e].name(),
            ratio_sum[e] / cells as f64,
            worst[e]
        );
    }
    for (e, est) in estimators.iter().enumerate() {
        println!(
            "{}: coverage of the 95% intervals over all cells and indices {:.3}",
            est.name(),
            cover_all[e].0 as f64 / cover_all[e].1 as f64
        );
    }
}
