//! Estimates against analytic Sobol indices (Ishigami, Sobol's G-function, a linear model).

use flexsa::analysis::{analyze, Estimate, Estimator, SobolIndices, SobolOptions};
use flexsa::sampling::{saltelli, Distribution, Factor, FactorSpace, SaltelliOptions, SamplerKind};
use std::f64::consts::PI;

const N: usize = 1 << 14;

fn run(factors: Vec<Factor>, opts: SaltelliOptions, model: impl Fn(&[f64]) -> f64) -> SobolIndices {
    let space = FactorSpace::new(factors).unwrap();
    let design = saltelli(&space, &opts).unwrap();
    assert!(design.warnings().is_empty(), "{:?}", design.warnings());
    let l = design.layout();
    let y: Vec<f64> = (0..l.evaluations())
        .map(|k| model(design.point(k)))
        .collect();
    analyze(
        &l,
        &y,
        &SobolOptions {
            bootstrap: 1000,
            confidence: 0.95,
            seed: 3,
            // The default for the design: azzini with the BA_i rows, salib without.
            estimator: Estimator::default_for(l.second_order),
        },
    )
    .unwrap()
}

/// Every estimate within `tol` of the truth and its 95% percentile interval covering it.
fn assert_close(what: &str, e: &Estimate, truth: f64, tol: f64) {
    assert!(
        (e.value - truth).abs() <= tol && e.ci_low <= truth && truth <= e.ci_high,
        "{what}: estimate {} [{}, {}], truth {truth}",
        e.value,
        e.ci_low,
        e.ci_high
    );
}

fn assert_all(
    name: &str,
    s: &SobolIndices,
    s1: &[f64],
    st: &[f64],
    s2: &dyn Fn(usize, usize) -> f64,
) {
    let mut worst: f64 = 0.0;
    for (i, (e, t)) in s.first_order.iter().zip(s1).enumerate() {
        assert_close(&format!("{name} S1[{i}]"), e, *t, 0.01);
        worst = worst.max((e.value - t).abs());
    }
    for (i, (e, t)) in s.total_order.iter().zip(st).enumerate() {
        assert_close(&format!("{name} ST[{i}]"), e, *t, 0.01);
        worst = worst.max((e.value - t).abs());
    }
    for (i, j, e) in s.second_order.as_ref().unwrap() {
        assert_close(&format!("{name} S2[{i},{j}]"), e, s2(*i, *j), 0.01);
        worst = worst.max((e.value - s2(*i, *j)).abs());
    }
    eprintln!("{name}: max |estimate - analytic| = {worst:.2e}");
}

/// Ishigami (a = 7, b = 0.1), closed-form variances (Ishigami & Homma 1990; Sobol' & Levitan 1999):
/// V1 = (1 + b pi^4 / 5)^2 / 2, V2 = a^2 / 8, V13 = 8 b^2 pi^8 / 225, V = V1 + V2 + V13
/// (S1 = 0.3139, 0.4424, 0; ST = 0.5576, 0.4424, 0.2437; S13 = 0.2437).
fn ishigami_truth() -> ([f64; 3], [f64; 3], f64) {
    let (a, b) = (7.0f64, 0.1f64);
    let v1 = 0.5 * (1.0 + b * PI.powi(4) / 5.0).powi(2);
    let v2 = a * a / 8.0;
    let v13 = 8.0 * b * b * PI.powi(8) / 225.0;
    let v = v1 + v2 + v13;
    (
        [v1 / v, v2 / v, 0.0],
        [(v1 + v13) / v, v2 / v, v13 / v],
        v13 / v,
    )
}

fn ishigami(x: &[f64]) -> f64 {
    x[0].sin() + 7.0 * x[1].sin().powi(2) + 0.1 * x[2].powi(4) * x[0].sin()
}

#[test]
fn ishigami_matches_analytic_unscrambled_and_scrambled() {
    let (s1, st, s13) = ishigami_truth();
    // The rounded values, as a check of the closed form itself.
    for (got, want) in s1
        .iter()
        .chain(&st)
        .zip([0.3139, 0.4424, 0.0, 0.5576, 0.4424, 0.2437])
    {
        assert!((got - want).abs() < 5e-5);
    }
    let s2 = |i: usize, j: usize| if (i, j) == (0, 2) { s13 } else { 0.0 };
    for scramble in [false, true] {
        let factors = (1..=3)
            .map(|i| Factor::uniform(&format!("x{i}"), -PI, PI))
            .collect();
        let opts = SaltelliOptions {
            base_samples: N,
            second_order: true,
            scramble,
            skip_first: !scramble,
            seed: 9,
            ..Default::default()
        };
        let s = run(factors, opts, ishigami);
        assert_all(&format!("Ishigami scramble={scramble}"), &s, &s1, &st, &s2);
    }
}

/// Sobol's G-function, prod (|4 x_i - 2| + a_i) / (1 + a_i) on [0, 1]^8: V_i = 1 / (3 (1 + a_i)^2),
/// V = prod (1 + V_i) - 1, S_i = V_i / V, ST_i = V_i prod_{j != i} (1 + V_j) / V, S_ij = V_i V_j / V
/// (Saltelli & Sobol' 1995).
#[test]
fn g_function_matches_analytic() {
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
    let s2 = |i: usize, j: usize| vi[i] * vi[j] / v;
    let factors = (0..8)
        .map(|i| Factor::uniform(&format!("x{i}"), 0.0, 1.0))
        .collect();
    let opts = SaltelliOptions {
        base_samples: N,
        second_order: true,
        scramble: true,
        skip_first: false,
        seed: 21,
        ..Default::default()
    };
    let s = run(factors, opts, |x| {
        x.iter()
            .zip(&a)
            .map(|(xi, ai)| ((4.0 * xi - 2.0).abs() + ai) / (1.0 + ai))
            .product()
    });
    assert_all("G-function", &s, &s1, &st, &s2);
}

/// Linear additive model Y = sum a_i X_i with independent factors of every distribution:
/// S_i = ST_i = a_i^2 Var X_i / sum_j a_j^2 Var X_j and S_ij = 0. Variances are the textbook
/// closed forms (uniform (b-a)^2/12; normal sd^2; triangular (a^2+b^2+c^2-ab-ac-bc)/18; lognormal
/// (e^{s^2}-1) e^{2m+s^2}; truncated normal sd^2 [1 + (al phi(al) - be phi(be))/Z - ((phi(al)-phi(be))/Z)^2];
/// log-uniform on [e^a, e^b): E X = (e^b - e^a)/(b - a), E X^2 = (e^{2b} - e^{2a})/(2 (b - a))).
#[test]
fn linear_model_matches_analytic() {
    let phi = |x: f64| (-0.5 * x * x).exp() / (2.0 * PI).sqrt();
    // Standard normal CDF on [-1, 2] from the published table: Phi(2) - Phi(-1) = 0.97725 - 0.15866 (4 digits).
    let (al, be) = (-1.0f64, 2.0f64);
    let z = statrs::function::erf::erf(be / 2f64.sqrt()) / 2.0
        - statrs::function::erf::erf(al / 2f64.sqrt()) / 2.0;
    assert!((z - (0.977250 - 0.158655)).abs() < 1e-5);
    let tn_var = 1.0 + (al * phi(al) - be * phi(be)) / z - ((phi(al) - phi(be)) / z).powi(2);
    let factors = vec![
        (
            1.0,
            Distribution::Uniform { min: 0.0, max: 2.0 },
            4.0 / 12.0,
        ),
        (2.0, Distribution::Normal { mean: 1.0, sd: 0.5 }, 0.25),
        (
            1.0,
            Distribution::Triangular {
                min: 0.0,
                mode: 1.0,
                max: 4.0,
            },
            (0.0 + 16.0 + 1.0 - 0.0 - 0.0 - 4.0) / 18.0,
        ),
        (
            3.0,
            Distribution::LogNormal {
                mu: 0.0,
                sigma: 0.25,
            },
            (0.0625f64.exp() - 1.0) * 0.0625f64.exp(),
        ),
        (
            1.5,
            Distribution::TruncatedNormal {
                mean: 0.0,
                sd: 1.0,
                min: -1.0,
                max: 2.0,
            },
            tn_var,
        ),
        (
            0.5,
            Distribution::LogUniform {
                min: 1.0,
                max: 2f64.exp(),
            },
            (4f64.exp() - 1.0) / 4.0 - ((2f64.exp() - 1.0) / 2.0).powi(2),
        ),
    ];
    let coef: Vec<f64> = factors.iter().map(|f| f.0).collect();
    let parts: Vec<f64> = factors.iter().map(|f| f.0 * f.0 * f.2).collect();
    let total: f64 = parts.iter().sum();
    let s1: Vec<f64> = parts.iter().map(|p| p / total).collect();
    let space: Vec<Factor> = factors
        .into_iter()
        .enumerate()
        .map(|(i, f)| Factor {
            name: format!("x{i}"),
            distribution: f.1,
        })
        .collect();
    let opts = SaltelliOptions {
        base_samples: N,
        second_order: true,
        ..Default::default()
    };
    let s = run(space, opts, |x| {
        x.iter().zip(&coef).map(|(xi, ai)| ai * xi).sum()
    });
    assert_all("linear", &s, &s1, &s1, &|_, _| 0.0);
    // The raw output's mean and sd are reported: the truth is sum a_i E X_i and sqrt(total).
    let tn_mean = (phi(al) - phi(be)) / z;
    let mean = 1.0
        + 2.0
        + 5.0 / 3.0
        + 3.0 * 0.03125f64.exp()
        + 1.5 * tn_mean
        + 0.5 * (2f64.exp() - 1.0) / 2.0;
    assert!(
        (s.mean - mean).abs() < 1e-3 * mean,
        "mean {} vs {mean}",
        s.mean
    );
    assert!(
        (s.std - total.sqrt()).abs() < 1e-2 * total.sqrt(),
        "std {} vs {}",
        s.std,
        total.sqrt()
    );
}

/// Plain Monte Carlo at the same N is a valid but noisier design: errors of order 1/sqrt(N); the
/// bootstrap half-widths here are about 0.02 (standard error about 0.01), so 0.05 is 5 standard errors.
#[test]
fn monte_carlo_sampler_is_consistent_on_ishigami() {
    let (s1, st, _) = ishigami_truth();
    let factors = (1..=3)
        .map(|i| Factor::uniform(&format!("x{i}"), -PI, PI))
        .collect();
    let opts = SaltelliOptions {
        base_samples: N,
        second_order: false,
        sampler: SamplerKind::MonteCarlo,
        seed: 4,
        ..Default::default()
    };
    let s = run(factors, opts, ishigami);
    for (e, t) in s
        .first_order
        .iter()
        .chain(&s.total_order)
        .zip(s1.iter().chain(&st))
    {
        assert!((e.value - t).abs() < 0.05, "{e:?} vs {t}");
        assert!(e.half_width > 0.0 && e.half_width < 0.05);
    }
}

/// Scrambling makes independent replicates: each scrambled design is a uniformly random
/// digital net, so replicate estimates scatter around the truth. Truth: the Ishigami closed
/// form; the mean of 16 replicates must lie within 4 standard errors (from the replicates'
/// own spread) of it, and the spread must be smaller than the i.i.d. bootstrap standard error
/// of one replicate (randomised QMC beats Monte Carlo on this smooth function).
#[test]
fn scrambled_replicates_scatter_around_the_truth() {
    let (s1, st, _) = ishigami_truth();
    let truth: Vec<f64> = s1.iter().chain(&st).copied().collect();
    let reps: Vec<SobolIndices> = (0..16)
        .map(|seed| {
            let factors = (1..=3)
                .map(|i| Factor::uniform(&format!("x{i}"), -PI, PI))
                .collect();
            let opts = SaltelliOptions {
                base_samples: 1 << 10,
                second_order: false,
                scramble: true,
                skip_first: false,
                seed,
                ..Default::default()
            };
            run(factors, opts, ishigami)
        })
        .collect();
    for (q, t) in truth.iter().enumerate() {
        let v: Vec<f64> = reps
            .iter()
            .map(|s| {
                s.first_order
                    .iter()
                    .chain(&s.total_order)
                    .nth(q)
                    .unwrap()
                    .value
            })
            .collect();
        let n = v.len() as f64;
        let mean = v.iter().sum::<f64>() / n;
        let sd = (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
        let boot_sd = reps[0]
            .first_order
            .iter()
            .chain(&reps[0].total_order)
            .nth(q)
            .unwrap()
            .half_width
            / 1.959963984540054;
        eprintln!(
            "index {q}: mean {mean:.5} truth {t:.5} replicate sd {sd:.5} bootstrap sd {boot_sd:.5}"
        );
        assert!(sd > 0.0);
        assert!(
            (mean - t).abs() <= 4.0 * sd / n.sqrt(),
            "index {q}: mean {mean} vs {t}, sd {sd}"
        );
        assert!(
            sd < boot_sd,
            "index {q}: replicate sd {sd} vs bootstrap sd {boot_sd}"
        );
    }
}
