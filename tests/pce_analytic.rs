//! The sparse polynomial chaos expansion (flexsa::analysis::pce) against analytic Sobol indices
//! (Ishigami, Sobol's G function, a linear model) and a converged Saltelli reference (the
//! borehole function), at the run counts of issue 27's targets.

use flexsa::analysis::pce::{analyze, PceOptions};
use flexsa::analysis::{analyze as saltelli_analyze, Estimator, SobolOptions};
use flexsa::model::analytic::g_function;
use flexsa::sampling::{
    saltelli, to_unit, Distribution, Factor, FactorSpace, SaltelliOptions, SobolPoints,
};
use std::f64::consts::PI;

/// `runs` points of the scrambled Sobol sequence (scramble seed `seed`), mapped to the factors.
fn sample(space: &FactorSpace, runs: usize, seed: u64) -> Vec<f64> {
    let d = space.dim();
    let mut seq = SobolPoints::new(d, Some(seed)).unwrap();
    let mut x = Vec::with_capacity(runs * d);
    for _ in 0..runs {
        let p = seq.next_point().unwrap();
        for (i, u) in p.iter().enumerate() {
            x.push(space.value(i, to_unit(*u)));
        }
    }
    x
}

/// Largest |estimate - truth| over every S1 and ST, for each of `seeds` scrambles; the median.
fn median_worst(
    space: &FactorSpace,
    model: &dyn Fn(&[f64]) -> f64,
    runs: usize,
    s1: &[f64],
    st: &[f64],
    seeds: u64,
) -> f64 {
    let d = space.dim();
    let opts = PceOptions {
        bootstrap: 2,
        ..Default::default()
    };
    let mut worst: Vec<f64> = (0..seeds)
        .map(|seed| {
            let x = sample(space, runs, 100 + seed);
            let y: Vec<f64> = x.chunks(d).map(model).collect();
            let fit = analyze(space, &x, &y, &opts).unwrap();
            let e = &fit.indices;
            let w = e
                .first_order
                .iter()
                .zip(s1)
                .chain(e.total_order.iter().zip(st))
                .map(|(e, t)| (e.value - t).abs())
                .fold(0.0, f64::max);
            eprintln!(
                "  seed {seed}: degree {} terms {} of {} loo {:.2e} worst {w:.4}",
                fit.expansion.degree,
                fit.expansion.terms.len(),
                fit.expansion.candidates,
                fit.expansion.loo_error
            );
            w
        })
        .collect();
    worst.sort_by(f64::total_cmp);
    let m = worst.len();
    0.5 * (worst[(m - 1) / 2] + worst[m / 2])
}

fn ishigami(x: &[f64]) -> f64 {
    x[0].sin() + 7.0 * x[1].sin().powi(2) + 0.1 * x[2].powi(4) * x[0].sin()
}

#[test]
fn ishigami_at_150_runs() {
    let (a, b) = (7.0f64, 0.1f64);
    let v1 = 0.5 * (1.0 + b * PI.powi(4) / 5.0).powi(2);
    let v2 = a * a / 8.0;
    let v13 = 8.0 * b * b * PI.powi(8) / 225.0;
    let v = v1 + v2 + v13;
    let space = FactorSpace::new(
        (1..=3)
            .map(|i| Factor::uniform(&format!("x{i}"), -PI, PI))
            .collect(),
    )
    .unwrap();
    let m = median_worst(
        &space,
        &ishigami,
        150,
        &[v1 / v, v2 / v, 0.0],
        &[(v1 + v13) / v, v2 / v, v13 / v],
        10,
    );
    eprintln!("Ishigami 150 runs: median worst {m:.4}");
    assert!(m <= 0.01, "{m}");
}

#[test]
fn g_function_at_600_runs() {
    let a = [0.0, 1.0, 4.5, 9.0, 99.0, 99.0, 99.0, 99.0];
    let vi: Vec<f64> = a
        .iter()
        .map(|ai| 1.0 / (3.0 * (1.0f64 + ai).powi(2)))
        .collect();
    let v = vi.iter().map(|v| 1.0 + v).product::<f64>() - 1.0;
    let s1: Vec<f64> = vi.iter().map(|x| x / v).collect();
    let st: Vec<f64> = (0..8)
        .map(|i| {
            vi[i]
                * (0..8)
                    .filter(|&j| j != i)
                    .map(|j| 1.0 + vi[j])
                    .product::<f64>()
                / v
        })
        .collect();
    let space = FactorSpace::new(
        (0..8)
            .map(|i| Factor::uniform(&format!("x{i}"), 0.0, 1.0))
            .collect(),
    )
    .unwrap();
    let model = move |x: &[f64]| g_function(x, &a);
    let m = median_worst(&space, &model, 600, &s1, &st, 10);
    eprintln!("G 600 runs: median worst {m:.4}");
    assert!(m <= 0.01, "{m}");
}

fn borehole(x: &[f64]) -> f64 {
    let (rw, r, tu, hu, tl, hl, l, kw) = (x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7]);
    let lr = (r / rw).ln();
    2.0 * PI * tu * (hu - hl) / (lr * (1.0 + 2.0 * l * tu / (lr * rw * rw * kw) + tu / tl))
}

fn borehole_space() -> FactorSpace {
    FactorSpace::new(vec![
        Factor {
            name: "rw".into(),
            distribution: Distribution::Normal {
                mean: 0.10,
                sd: 0.0161812,
            },
        },
        Factor {
            name: "r".into(),
            distribution: Distribution::LogNormal {
                mu: 7.71,
                sigma: 1.0056,
            },
        },
        Factor::uniform("Tu", 63070.0, 115600.0),
        Factor::uniform("Hu", 990.0, 1110.0),
        Factor::uniform("Tl", 63.1, 116.0),
        Factor::uniform("Hl", 700.0, 820.0),
        Factor::uniform("L", 1120.0, 1680.0),
        Factor::uniform("Kw", 9855.0, 12045.0),
    ])
    .unwrap()
}

#[test]
fn borehole_at_75_runs() {
    let space = borehole_space();
    // Truth: Saltelli with 2^17 base rows (Azzini's estimator, error about 1e-3).
    let design = saltelli(
        &space,
        &SaltelliOptions {
            base_samples: 1 << 17,
            second_order: false,
            scramble: true,
            seed: 5,
            ..Default::default()
        },
    )
    .unwrap();
    let l = design.layout();
    let y: Vec<f64> = (0..l.evaluations())
        .map(|k| borehole(design.point(k)))
        .collect();
    let truth = saltelli_analyze(
        &l,
        &y,
        &SobolOptions {
            bootstrap: 2,
            confidence: 0.95,
            seed: 0,
            estimator: Estimator::Salib,
        },
    )
    .unwrap();
    let s1: Vec<f64> = truth.first_order.iter().map(|e| e.value).collect();
    let st: Vec<f64> = truth.total_order.iter().map(|e| e.value).collect();
    eprintln!("borehole truth S1 {s1:.4?} ST {st:.4?}");
    let m = median_worst(&space, &borehole, 75, &s1, &st, 10);
    eprintln!("borehole 75 runs: median worst {m:.4}");
    assert!(m <= 0.01, "{m}");
}

/// Truth: a linear model's indices, S_i = ST_i = c_i^2 Var(x_i) / sum_j c_j^2 Var(x_j), with
/// one factor per kind of transform: uniform (affine onto Legendre), normal (onto Hermite) and
/// triangular (through its CDF onto Legendre, where x is not a polynomial in the germ).
/// Var U(0, 1) = 1/12, Var N(0, 2^2) = 4, Var Tri(0, 1, 3) = (0 + 9 + 1 - 0 - 0 - 3) / 18.
#[test]
fn linear_model_with_three_transforms_at_100_runs() {
    let c = [1.0, 0.5, 2.0];
    let v = [1.0 / 12.0, 4.0, 7.0 / 18.0];
    let total: f64 = c.iter().zip(&v).map(|(c, v)| c * c * v).sum();
    let s: Vec<f64> = c.iter().zip(&v).map(|(c, v)| c * c * v / total).collect();
    let space = FactorSpace::new(vec![
        Factor::uniform("x1", 0.0, 1.0),
        Factor {
            name: "x2".into(),
            distribution: Distribution::Normal { mean: 0.0, sd: 2.0 },
        },
        Factor {
            name: "x3".into(),
            distribution: Distribution::Triangular {
                min: 0.0,
                mode: 1.0,
                max: 3.0,
            },
        },
    ])
    .unwrap();
    let model = move |x: &[f64]| c.iter().zip(x).map(|(c, x)| c * x).sum::<f64>();
    let m = median_worst(&space, &model, 100, &s, &s, 10);
    eprintln!("linear 100 runs: median worst {m:.4}");
    assert!(m <= 0.01, "{m}");
}
