//! First-, second- and total-order Sobol indices from a Saltelli design, with bootstrap
//! confidence intervals over base rows (all runs of a base row resampled together).
//!
//! Outputs are in the canonical order of [`crate::sampling`]: for each base row, A, AB_1..AB_D,
//! [BA_1..BA_D], B. [`SobolOptions::estimator`] chooses the formulas ([`Estimator`]): `salib`
//! computes what SALib 1.6 does (`SALib.analyze.sobol.analyze`, to 1e-12); the default,
//! `azzini`, uses all four of A, B, AB_i and BA_i in every index and, at equal N, has 0.16 of
//! SALib's mean squared error on average over the test functions and N, 0.56 at worst
//! ([`Estimator`], docs/estimators.md).

mod azzini;
mod bootstrap;
mod diagnostics;
mod estimator;
mod formulas;
mod jansen;
mod salib;

pub use estimator::Estimator;

use crate::sampling::Layout;
use nalgebra::DMatrix;
use statrs::distribution::{ContinuousCDF, Normal};

/// Options of [`analyze`].
#[derive(Clone, Debug, serde::Serialize)]
pub struct SobolOptions {
    /// Bootstrap resamples of the base rows (default 1000, at least 2).
    pub bootstrap: usize,
    /// Confidence level of the intervals, in (0, 1) (default 0.95).
    pub confidence: f64,
    /// Seed of the bootstrap; resample `r` draws from a generator keyed by `(seed, r)`.
    pub seed: u64,
    /// The formulas of S1, ST and S2 (default [`Estimator::Azzini`], which needs the BA_i rows
    /// of a second-order design; [`Estimator::Salib`] works on any).
    pub estimator: Estimator,
}

impl Default for SobolOptions {
    fn default() -> Self {
        SobolOptions {
            bootstrap: 1000,
            confidence: 0.95,
            seed: 0,
            estimator: Estimator::default(),
        }
    }
}

/// A point estimate with its bootstrap interval.
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct Estimate {
    /// Estimate on all used base rows.
    pub value: f64,
    /// Percentile interval of the bootstrap replicates (linear interpolation, NumPy's default).
    pub ci_low: f64,
    pub ci_high: f64,
    /// SALib's `*_conf`: `z * sd(replicates, ddof = 1)`, `z` the normal quantile of the level.
    pub half_width: f64,
}

/// Sobol indices of one output.
#[derive(Clone, Debug, serde::Serialize)]
pub struct SobolIndices {
    /// Mean and population standard deviation of the raw outputs over all rows of used base rows.
    pub mean: f64,
    pub std: f64,
    /// Base rows dropped because one of their evaluations failed (NaN or infinite).
    pub failed: usize,
    pub used_base_rows: usize,
    pub first_order: Vec<Estimate>,
    pub total_order: Vec<Estimate>,
    /// `(i, j, S_ij)` for `i < j` in factor order; present when the layout has second order.
    pub second_order: Option<Vec<(usize, usize, Estimate)>>,
    pub checks: Checks,
}

/// Consistency diagnostics; warnings name factors by 1-based number.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Checks {
    pub sum_first_order: f64,
    pub sum_second_order: Option<f64>,
    pub warnings: Vec<String>,
}

/// Why outputs could not be analysed.
#[derive(Clone, Debug, thiserror::Error)]
pub enum AnalysisError {
    #[error("invalid layout: {0}")]
    InvalidLayout(String),
    #[error("option `{option}` = {value}: {allowed}")]
    InvalidOption {
        option: &'static str,
        value: String,
        allowed: String,
    },
    #[error("output {output}: {len} values, but the layout has {expected} evaluations (N = {n}, D = {d}, second_order = {second_order})")]
    OutputLength {
        output: usize,
        len: usize,
        expected: usize,
        n: usize,
        d: usize,
        second_order: bool,
    },
    #[error("output {output}: {failed} of {base_samples} base rows have a failed (NaN or infinite) evaluation; at most 10% may fail")]
    TooManyFailed {
        output: usize,
        failed: usize,
        base_samples: usize,
    },
    #[error("{failed} of {runs} runs failed (NaN or infinite); at most 10% may fail")]
    TooManyFailedRuns { failed: usize, runs: usize },
    #[error("{runs} runs with a finite output; the expansion needs at least {needed}")]
    TooFewRuns { runs: usize, needed: usize },
    #[error("output {output}: every used evaluation equals {value}; Sobol indices of a constant output are undefined")]
    ConstantOutput { output: usize, value: f64 },
    #[error("output {output}: its standard deviation overflows f64 (largest magnitude {largest:e}); rescale the output (e.g. another unit) or analyse it on the log10 scale")]
    Overflow { output: usize, largest: f64 },
}

/// One output, ready for estimation.
struct Prepared {
    /// Base rows kept (all evaluations finite).
    used: Vec<usize>,
    mean: f64,
    std: f64,
    /// Per-row terms of the standardised outputs, terms x used rows, column-major.
    terms: Vec<f64>,
}

fn prepare(
    layout: &Layout,
    y: &[f64],
    output: usize,
    formulas: &dyn formulas::Formulas,
) -> Result<Prepared, AnalysisError> {
    let (d, rpb, n) = (layout.dim, layout.rows_per_base(), layout.base_samples);
    if y.len() != layout.evaluations() {
        return Err(AnalysisError::OutputLength {
            output,
            len: y.len(),
            expected: layout.evaluations(),
            n,
            d,
            second_order: layout.second_order,
        });
    }
    let used: Vec<usize> = (0..n)
        .filter(|&r| y[r * rpb..(r + 1) * rpb].iter().all(|v| v.is_finite()))
        .collect();
    let failed = n - used.len();
    if failed * 10 > n || used.len() < 2 {
        return Err(AnalysisError::TooManyFailed {
            output,
            failed,
            base_samples: n,
        });
    }
    let rows = || used.iter().flat_map(|&r| &y[r * rpb..(r + 1) * rpb]);
    let count = (used.len() * rpb) as f64;
    let mut mean = rows().sum::<f64>() / count;
    let mut std = (rows().map(|v| (v - mean) * (v - mean)).sum::<f64>() / count).sqrt();
    // Standardisation works on y / scale: scale 1 (exact) unless the values overflow.
    let (mut scale, mut z_mean, mut z_std) = (1.0, mean, std);
    if !mean.is_finite() || !std.is_finite() {
        // Finite values near f64::MAX overflow the sums and the squares: compute both on the
        // values divided by the largest magnitude (a power of two, so exact), then scale back.
        // Ordinary outputs never take this path, so their numbers do not change.
        let big = rows().fold(0.0f64, |m, v| m.max(v.abs()));
        scale = 2f64.powi(big.log2().ceil() as i32);
        let scaled_mean = rows().map(|v| v / scale).sum::<f64>() / count;
        let scaled_std = (rows()
            .map(|v| (v / scale - scaled_mean) * (v / scale - scaled_mean))
            .sum::<f64>()
            / count)
            .sqrt();
        (z_mean, z_std) = (scaled_mean, scaled_std);
        mean = scaled_mean * scale;
        std = scaled_std * scale;
        if !std.is_finite() {
            return Err(AnalysisError::Overflow {
                output,
                largest: big,
            });
        }
    }
    if z_std == 0.0 {
        return Err(AnalysisError::ConstantOutput {
            output,
            value: y[used[0] * rpb],
        });
    }
    let k = formulas.term_count(d, layout.second_order);
    let mut terms = vec![0.0; k * used.len()];
    let mut z = vec![0.0; rpb];
    for (col, &r) in terms.chunks_exact_mut(k).zip(&used) {
        // Standardised as SALib does, (y - mean) / std over all used rows.
        for (zi, yi) in z.iter_mut().zip(&y[r * rpb..(r + 1) * rpb]) {
            *zi = (yi / scale - z_mean) / z_std;
        }
        formulas.terms(&z, d, layout.second_order, col);
    }
    Ok(Prepared {
        used,
        mean,
        std,
        terms,
    })
}

fn check_options(layout: &Layout, opts: &SobolOptions) -> Result<(), AnalysisError> {
    layout.check().map_err(AnalysisError::InvalidLayout)?;
    if opts.bootstrap < 2 {
        return Err(AnalysisError::InvalidOption {
            option: "bootstrap",
            value: opts.bootstrap.to_string(),
            allowed: "must be at least 2 resamples (1000 is usual)".into(),
        });
    }
    if !(opts.confidence > 0.0 && opts.confidence < 1.0) {
        return Err(AnalysisError::InvalidOption {
            option: "confidence",
            value: opts.confidence.to_string(),
            allowed: "must lie strictly between 0 and 1, e.g. 0.95".into(),
        });
    }
    if opts.estimator.needs_ba_rows() && !layout.second_order {
        return Err(AnalysisError::InvalidOption {
            option: "estimator",
            value: opts.estimator.name().into(),
            allowed: format!(
                "needs the BA_i rows of a second-order design; use second_order = true or the estimator {}",
                Estimator::Salib.name()
            ),
        });
    }
    Ok(())
}

/// Sobol indices of one output. `outputs` are in canonical order (see [`crate::sampling`]);
/// a NaN or infinite value marks a failed evaluation and drops its base row.
pub fn analyze(
    layout: &Layout,
    outputs: &[f64],
    opts: &SobolOptions,
) -> Result<SobolIndices, AnalysisError> {
    Ok(analyze_many(layout, &[outputs], opts)?.remove(0))
}

/// As [`analyze`], with the factors' names for the diagnostics' warnings (instead of their
/// 1-based positions).
pub fn analyze_named(
    layout: &Layout,
    outputs: &[f64],
    opts: &SobolOptions,
    names: &[&str],
) -> Result<SobolIndices, AnalysisError> {
    analyze_each(layout, &[outputs], opts, names)?.remove(0)
}

/// As [`analyze_named`] for several outputs of the same design, each with its own result:
/// outputs with the same failed rows share one bootstrap (same resampled rows, as each would draw
/// alone), so the resamples' counts are drawn once for all of them, and the result of each is the
/// one [`analyze_named`] gives it. The outer error is an invalid option, common to all.
pub fn analyze_each(
    layout: &Layout,
    outputs: &[&[f64]],
    opts: &SobolOptions,
    names: &[&str],
) -> Result<Vec<Result<SobolIndices, AnalysisError>>, AnalysisError> {
    check_options(layout, opts)?;
    let seed = opts.seed;
    let counts = move |r: usize, w: &mut [f64]| bootstrap::seeded_counts(seed, r, w);
    Ok(estimate(
        layout,
        outputs,
        opts.bootstrap,
        opts.confidence,
        opts.estimator,
        &counts,
        names,
    ))
}

/// Sobol indices of several outputs of the same design. Outputs with the same failed rows share
/// one bootstrap (same resampled rows), computed in one matrix product per block of resamples.
/// The first output that cannot be analysed (wrong length, too many failures, constant) makes
/// the whole call fail with an error naming it by position.
pub fn analyze_many(
    layout: &Layout,
    outputs: &[&[f64]],
    opts: &SobolOptions,
) -> Result<Vec<SobolIndices>, AnalysisError> {
    analyze_each(layout, outputs, opts, &[])?
        .into_iter()
        .collect()
}

/// The rows each bootstrap resample draws, given instead of drawn: SALib's `r` matrix, row-major
/// (`used_base_rows` x `resamples`), so `positions[n * resamples + b]` is the `n`-th position
/// (in `0..used_base_rows`) that resample `b` draws. SALib's `sobol.analyze` makes it with
/// `numpy.random.default_rng(seed).integers(N, size=(N, num_resamples))`.
#[derive(Clone, Copy, Debug)]
pub struct DrawnRows<'a> {
    pub positions: &'a [i64],
    pub resamples: usize,
}

/// As [`analyze_named`], but with the bootstrap's resampled rows given ([`DrawnRows`]): what a
/// peer tool that reports its draws (SALib) computes from the same draws. For that peer's
/// users (the Python package) and for checking against it; not the usual entry point.
pub fn analyze_with_resamples(
    layout: &Layout,
    outputs: &[f64],
    confidence: f64,
    estimator: Estimator,
    drawn: DrawnRows<'_>,
    names: &[&str],
) -> Result<SobolIndices, AnalysisError> {
    check_options(
        layout,
        &SobolOptions {
            bootstrap: drawn.resamples,
            confidence,
            seed: 0,
            estimator,
        },
    )?;
    let rpb = layout.rows_per_base();
    let used = (0..layout.base_samples.min(outputs.len() / rpb))
        .filter(|&r| {
            outputs[r * rpb..(r + 1) * rpb]
                .iter()
                .all(|v| v.is_finite())
        })
        .count();
    let (positions, count) = (drawn.positions, drawn.resamples);
    if positions.len() != used * count {
        return Err(AnalysisError::InvalidOption {
            option: "resamples",
            value: format!("{} positions", positions.len()),
            allowed: format!(
                "must be {used} used base rows x {count} resamples = {} positions",
                used * count
            ),
        });
    }
    if let Some(bad) = positions
        .iter()
        .position(|&i| !(0..used as i64).contains(&i))
    {
        return Err(AnalysisError::InvalidOption {
            option: "resamples",
            value: format!("position {} of resample {}", positions[bad], bad % count),
            allowed: format!("each position must lie in 0..{used}"),
        });
    }
    let counts = |b: usize, w: &mut [f64]| {
        for n in 0..used {
            w[positions[n * count + b] as usize] += 1.0;
        }
    };
    Ok(estimate(
        layout,
        &[outputs],
        count,
        confidence,
        estimator,
        &counts,
        names,
    )
    .remove(0)?)
}

fn estimate(
    layout: &Layout,
    outputs: &[&[f64]],
    resamples: usize,
    confidence: f64,
    estimator: Estimator,
    counts: &(dyn Fn(usize, &mut [f64]) + Sync),
    names: &[&str],
) -> Vec<Result<SobolIndices, AnalysisError>> {
    let formulas = estimator.formulas();
    let prepared: Vec<Result<Prepared, AnalysisError>> = outputs
        .iter()
        .enumerate()
        .map(|(o, y)| prepare(layout, y, o, formulas))
        .collect();
    let (d, so) = (layout.dim, layout.second_order);
    let k = formulas.term_count(d, so);
    let m = 2 * d + if so { d * (d - 1) / 2 } else { 0 };
    let z = Normal::new(0.0, 1.0)
        .expect("unit normal")
        .inverse_cdf(0.5 + confidence / 2.0);

    // Replicates of every index, per output: replicates[o][r * m + q].
    let mut replicates: Vec<Vec<f64>> = vec![Vec::new(); prepared.len()];
    // An output that cannot be analysed takes no part.
    let mut grouped: Vec<bool> = prepared.iter().map(Result::is_err).collect();
    let ok = |p: usize| prepared[p].as_ref().expect("not grouped: prepared");
    for o in 0..prepared.len() {
        if grouped[o] {
            continue;
        }
        let group: Vec<usize> = (o..prepared.len())
            .filter(|&p| !grouped[p] && ok(p).used == ok(o).used)
            .collect();
        let rows = ok(o).used.len();
        let mut data = Vec::with_capacity(k * group.len() * rows);
        for r in 0..rows {
            for &p in &group {
                data.extend_from_slice(&ok(p).terms[r * k..(r + 1) * k]);
            }
        }
        for &p in &group {
            grouped[p] = true;
        }
        let q = DMatrix::from_vec(k * group.len(), rows, data);
        let sums = bootstrap::resample_sums(&q, resamples, counts);
        let mut out = vec![0.0; m];
        for (g, &p) in group.iter().enumerate() {
            let mut reps = Vec::with_capacity(resamples * m);
            for s in &sums {
                formulas.indices(&s[g * k..(g + 1) * k], rows as f64, d, so, &mut out);
                reps.extend_from_slice(&out);
            }
            replicates[p] = reps;
        }
    }

    prepared
        .into_iter()
        .zip(&replicates)
        .map(|(p, reps)| {
            let p = p?;
            let rows = p.used.len();
            let mut sums = vec![0.0; k];
            for col in p.terms.chunks_exact(k) {
                for (s, t) in sums.iter_mut().zip(col) {
                    *s += t;
                }
            }
            let mut point = vec![0.0; m];
            formulas.indices(&sums, rows as f64, d, so, &mut point);
            Ok(diagnostics::assemble(
                layout, p.mean, p.std, rows, &point, reps, confidence, z, names,
            ))
        })
        .collect()
}
