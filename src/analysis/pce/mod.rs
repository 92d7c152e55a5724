//! Sobol indices from a sparse polynomial chaos expansion (PCE) fitted to any sample of the
//! factors: the `analysis.method: "pce"` of a study and `flexsa analyze --given`.
//!
//! The output is expanded on polynomials orthonormal under the factors' joint distribution
//! (`basis`: Legendre for uniform factors, Hermite for normal ones, the others through an
//! exact isoprobabilistic transform). Candidate terms are those of total degree at most `p`
//! under hyperbolic truncation (`terms`); LARS orders them and the corrected leave-one-out
//! error chooses how many to keep (`lars`); the degree is the one of smallest corrected
//! leave-one-out error over `1..=max_degree`, the search stopping after two degrees that do not
//! improve it (the degree-adaptive scheme of Blatman & Sudret 2011 and of UQLab). With an
//! orthonormal basis the variance is the sum of the squared non-constant coefficients, and
//! each Sobol index is the share of the terms it names (Sudret 2008): S_i the terms in factor
//! `i` alone, S_ij those in exactly `i` and `j`, ST_i every term in which `i` appears.
//!
//! The intervals carry two errors. The coefficients': a bootstrap over the runs that refits the
//! chosen terms by least squares. The truncation's: the variance the expansion misses, whose
//! share of the output's variance [`Expansion::loo_error`] estimates, could belong to any index
//! and moves an index by at most that share (S_i = (V_i + m_i) / (V + M) with 0 <= m_i <= M
//! lies within M / (V + M) of V_i / V), so each interval is widened by it on both sides, within
//! [0, 1]. That is why a poorly fitting expansion gives wide intervals instead of confident
//! wrong ones (OpenTURNS' bootstrap misses it: openturns issue 2380). Refitting the selection
//! in every resample as well costs a full LARS path each, about a hundred fits (51 s against
//! 2.3 s for a smooth function of 6 factors at 1,024 runs, measured while building it), for
//! the selection's share of the error that the widening already bounds.

mod basis;
mod lars;
mod terms;

pub use self::basis::{standardize, Germ};
pub use self::terms::{candidates, MultiIndex};

use super::{AnalysisError, Checks, Estimate, SobolIndices};
use crate::sampling::FactorSpace;
use rand::{Rng, SeedableRng};
use rayon::prelude::*;
use statrs::distribution::{ContinuousCDF, Normal};

/// Options of [`analyze`].
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct PceOptions {
    /// Largest total degree tried (default 10, at most [`MAX_DEGREE`]).
    pub max_degree: usize,
    /// Quasi-norm of the hyperbolic truncation, in (0, 1] (default 0.75; 1 keeps every term of
    /// total degree at most `p`).
    pub q_norm: f64,
    /// Bootstrap resamples of the runs behind the intervals (default 100, at least 2).
    pub bootstrap: usize,
    /// Confidence level of the intervals, in (0, 1).
    pub confidence: f64,
    /// Seed of the bootstrap's resamples.
    pub seed: u64,
}

/// Largest degree [`PceOptions::max_degree`] may ask for.
pub const MAX_DEGREE: usize = 20;

/// Largest candidate set one degree may have; a degree with more is not tried (at the default
/// `q_norm` this allows degree 10 in 12 factors).
pub const MAX_CANDIDATES: usize = 20_000;

impl Default for PceOptions {
    fn default() -> Self {
        PceOptions {
            max_degree: 10,
            q_norm: 0.75,
            bootstrap: 100,
            confidence: 0.95,
            seed: 0,
        }
    }
}

impl PceOptions {
    /// The first option out of range, as the error a study or a command reports.
    pub fn check(&self) -> Result<(), AnalysisError> {
        let bad = |option, value: String, allowed: &str| {
            Err(AnalysisError::InvalidOption {
                option,
                value,
                allowed: allowed.into(),
            })
        };
        if !(1..=MAX_DEGREE).contains(&self.max_degree) {
            return bad(
                "max_degree",
                self.max_degree.to_string(),
                "must be a whole number from 1 to 20 (10 is usual)",
            );
        }
        if !(self.q_norm > 0.0 && self.q_norm <= 1.0) {
            return bad(
                "q_norm",
                self.q_norm.to_string(),
                "must lie in (0, 1] (0.75 is usual; 1 keeps every term of the total degree)",
            );
        }
        if self.bootstrap < 2 {
            return bad(
                "bootstrap",
                self.bootstrap.to_string(),
                "must be at least 2 refits (100 is usual)",
            );
        }
        if !(self.confidence > 0.0 && self.confidence < 1.0) {
            return bad(
                "confidence",
                self.confidence.to_string(),
                "must lie strictly between 0 and 1, e.g. 0.95",
            );
        }
        Ok(())
    }
}

/// A fitted expansion on the germ coordinates of the factors.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Expansion {
    pub germs: Vec<Germ>,
    /// Total degree chosen.
    pub degree: usize,
    /// Candidate terms at that degree (the constant included).
    pub candidates: usize,
    /// Terms kept, the constant first.
    pub terms: Vec<MultiIndex>,
    pub coefficients: Vec<f64>,
    /// Corrected leave-one-out error relative to the output's sample variance: the share of
    /// its variance the expansion fails to predict at a run it was not fitted to.
    pub loo_error: f64,
    /// Runs fitted.
    pub runs: usize,
}

impl Expansion {
    /// Mean of the output under the factors' distribution: the constant's coefficient.
    pub fn mean(&self) -> f64 {
        self.coefficients[0]
    }

    /// Variance: the sum of the squared non-constant coefficients.
    pub fn variance(&self) -> f64 {
        self.coefficients[1..].iter().map(|c| c * c).sum()
    }

    fn share(&self, keep: impl Fn(&[u8]) -> bool) -> f64 {
        let part: f64 = self.terms[1..]
            .iter()
            .zip(&self.coefficients[1..])
            .filter(|(t, _)| keep(t))
            .map(|(_, c)| c * c)
            .sum();
        part / self.variance()
    }

    /// First-order index of each factor: the terms in it alone.
    pub fn first_order(&self) -> Vec<f64> {
        (0..self.germs.len())
            .map(|i| self.share(|t| t[i] > 0 && t.iter().filter(|&&a| a > 0).count() == 1))
            .collect()
    }

    /// Total-order index of each factor: every term in which it appears.
    pub fn total_order(&self) -> Vec<f64> {
        (0..self.germs.len())
            .map(|i| self.share(|t| t[i] > 0))
            .collect()
    }

    /// Second-order index `S_ij` (the interaction alone, Saltelli's S2) of every pair `i < j`:
    /// the terms in exactly `i` and `j`.
    pub fn second_order(&self) -> Vec<(usize, usize, f64)> {
        let d = self.germs.len();
        let mut out = Vec::new();
        for i in 0..d {
            for j in i + 1..d {
                let s = self
                    .share(|t| t[i] > 0 && t[j] > 0 && t.iter().filter(|&&a| a > 0).count() == 2);
                out.push((i, j, s));
            }
        }
        out
    }

    /// The expansion's value at germ coordinates `z`.
    pub fn predict(&self, z: &[f64]) -> f64 {
        let mut values = vec![0.0; self.degree + 1];
        let table: Vec<Vec<f64>> = z
            .iter()
            .zip(&self.germs)
            .map(|(zi, g)| {
                g.values(*zi, &mut values);
                values.clone()
            })
            .collect();
        self.terms
            .iter()
            .zip(&self.coefficients)
            .map(|(t, c)| {
                c * t
                    .iter()
                    .enumerate()
                    .map(|(i, &a)| table[i][a as usize])
                    .product::<f64>()
            })
            .sum()
    }
}

/// The columns of `terms` at the runs of `z` (row-major, one row of germ coordinates per
/// run), column-major.
fn design_matrix(germs: &[Germ], z: &[f64], terms: &[MultiIndex]) -> Vec<f64> {
    let d = germs.len();
    let n = z.len() / d;
    let w = 1 + terms
        .iter()
        .flat_map(|t| t.iter())
        .copied()
        .max()
        .unwrap_or(0) as usize;
    let mut table = vec![0.0; n * d * w];
    for r in 0..n {
        for i in 0..d {
            let at = (r * d + i) * w;
            germs[i].values(z[r * d + i], &mut table[at..at + w]);
        }
    }
    let mut psi = vec![0.0; terms.len() * n];
    for (col, t) in psi.chunks_exact_mut(n).zip(terms) {
        for (r, v) in col.iter_mut().enumerate() {
            *v = t
                .iter()
                .enumerate()
                .filter(|(_, &a)| a > 0)
                .map(|(i, &a)| table[(r * d + i) * w + a as usize])
                .product();
        }
    }
    psi
}

/// What LARS did on one candidate set: the order terms entered (positions in the candidate
/// list) and the corrected leave-one-out error of the fit on each prefix.
#[derive(Clone, Debug)]
pub struct Path {
    pub entered: Vec<usize>,
    pub errors: Vec<f64>,
}

/// The sparse expansion among `candidates` (the constant first) fitted to `y` at germ
/// coordinates `z` (row-major), with its LARS path; `None` when the sample is too small for
/// any model.
pub fn fit_candidates(
    germs: &[Germ],
    z: &[f64],
    y: &[f64],
    candidates: &[MultiIndex],
) -> Option<(Expansion, Path)> {
    let psi = design_matrix(germs, z, candidates);
    let selection = lars::select(&psi, y)?;
    let expansion = Expansion {
        germs: germs.to_vec(),
        degree: candidates
            .iter()
            .map(|t| t.iter().map(|&a| a as usize).sum::<usize>())
            .max()
            .unwrap_or(0),
        candidates: candidates.len(),
        terms: selection
            .active
            .iter()
            .map(|&j| candidates[j].clone())
            .collect(),
        coefficients: selection.coefficients,
        loo_error: selection.loo_error,
        runs: y.len(),
    };
    let path = Path {
        entered: selection.entered,
        errors: selection.errors,
    };
    Some((expansion, path))
}

/// The least-squares expansion on every one of `terms` (the constant first), without
/// selection; `None` when their columns are dependent at these runs.
pub fn least_squares(
    germs: &[Germ],
    z: &[f64],
    y: &[f64],
    terms: &[MultiIndex],
) -> Option<Expansion> {
    let psi = design_matrix(germs, z, terms);
    let (coefficients, loo_error) = lars::least_squares(&psi, y)?;
    Some(Expansion {
        germs: germs.to_vec(),
        degree: terms
            .iter()
            .map(|t| t.iter().map(|&a| a as usize).sum::<usize>())
            .max()
            .unwrap_or(0),
        candidates: terms.len(),
        terms: terms.to_vec(),
        coefficients,
        loo_error,
        runs: y.len(),
    })
}

/// The sparse expansion of one degree and truncation fitted to `y` at germ coordinates `z`
/// (row-major); `None` when the sample is too small for any model.
pub fn fit_degree(
    germs: &[Germ],
    z: &[f64],
    y: &[f64],
    degree: usize,
    q_norm: f64,
) -> Option<Expansion> {
    let all = candidates(germs.len(), degree, q_norm);
    fit_candidates(germs, z, y, &all).map(|(e, _)| e)
}

/// The degree-adaptive expansion: the degree of smallest corrected leave-one-out error in
/// `1..=max_degree`, the search stopping after two degrees in a row that do not improve on it,
/// or at a degree whose candidate set exceeds [`MAX_CANDIDATES`].
pub fn fit(germs: &[Germ], z: &[f64], y: &[f64], opts: &PceOptions) -> Option<Expansion> {
    let mut best: Option<Expansion> = None;
    let mut worse = 0;
    for degree in 1..=opts.max_degree {
        if degree > 1 && candidate_count(germs.len(), degree, opts.q_norm) > MAX_CANDIDATES {
            break;
        }
        let Some(e) = fit_degree(germs, z, y, degree, opts.q_norm) else {
            break;
        };
        if best.as_ref().is_none_or(|b| e.loo_error < b.loo_error) {
            best = Some(e);
            worse = 0;
        } else {
            worse += 1;
            if worse == 2 {
                break;
            }
        }
    }
    best
}

fn candidate_count(dim: usize, degree: usize, q_norm: f64) -> usize {
    candidates(dim, degree, q_norm).len()
}

/// An expansion's indices with their bootstrap intervals.
#[derive(Clone, Debug, serde::Serialize)]
pub struct PceIndices {
    /// In the same shape as the Saltelli estimators' (`used_base_rows` is the runs fitted).
    pub indices: SobolIndices,
    pub expansion: Expansion,
}

/// Sobol indices of one output from its sparse expansion fitted to `outputs` at the designs
/// `points` (row-major, one value of each factor of `space` per run). A NaN or infinite output
/// marks a failed run and is left out (at most 10 % may fail).
pub fn analyze(
    space: &FactorSpace,
    points: &[f64],
    outputs: &[f64],
    opts: &PceOptions,
) -> Result<PceIndices, AnalysisError> {
    opts.check()?;
    let d = space.dim();
    let runs = outputs.len();
    if points.len() != runs * d {
        return Err(AnalysisError::InvalidLayout(format!(
            "{} values of the factors for {runs} runs of {d} factors",
            points.len()
        )));
    }
    let germs: Vec<Germ> = space
        .factors()
        .iter()
        .map(|f| Germ::of(&f.distribution))
        .collect();
    let used: Vec<usize> = (0..runs).filter(|&r| outputs[r].is_finite()).collect();
    let failed = runs - used.len();
    if failed * 10 > runs {
        return Err(AnalysisError::TooManyFailedRuns { failed, runs });
    }
    let y: Vec<f64> = used.iter().map(|&r| outputs[r]).collect();
    let mut z = Vec::with_capacity(used.len() * d);
    for &r in &used {
        for i in 0..d {
            let zi = standardize(space, i, points[r * d + i]);
            let inside = match germs[i] {
                Germ::Legendre => zi.abs() <= 1.0 + 1e-12,
                Germ::Hermite => zi.is_finite(),
            };
            if !inside {
                return Err(AnalysisError::InvalidLayout(format!(
                    "run {}: {} = {} lies outside its distribution's support",
                    r + 1,
                    space.factors()[i].name,
                    points[r * d + i]
                )));
            }
            z.push(zi);
        }
    }
    let count = y.len() as f64;
    let mean = y.iter().sum::<f64>() / count;
    let std = (y.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / count).sqrt();
    if std == 0.0 {
        return Err(AnalysisError::ConstantOutput {
            output: 0,
            value: y[0],
        });
    }
    let expansion = fit(&germs, &z, &y, opts).ok_or(AnalysisError::TooFewRuns {
        runs: y.len(),
        needed: 3,
    })?;

    // Bootstrap refits of the chosen terms' coefficients by least squares on resampled runs,
    // each resample keyed by (seed, index) so the intervals do not depend on the thread count.
    let n = y.len();
    let k = expansion.terms.len();
    let psi = design_matrix(&germs, &z, &expansion.terms);
    let replicates: Vec<Option<Vec<f64>>> = (0..opts.bootstrap)
        .into_par_iter()
        .map(|b| {
            // A resample as multiplicities: least squares weighted by them is least squares on
            // the resampled rows, solved by the normal equations (the basis is orthonormal, so
            // their matrix is near N times the identity and well conditioned) in one product.
            let mut rng = resample_rng(opts.seed, b);
            let mut counts = vec![0.0f64; n];
            for _ in 0..n {
                counts[rng.random_range(0..n)] += 1.0;
            }
            let root: Vec<f64> = counts.iter().map(|c| c.sqrt()).collect();
            let mut x = nalgebra::DMatrix::from_column_slice(n, k, &psi);
            for mut col in x.column_iter_mut() {
                col.iter_mut().zip(&root).for_each(|(v, r)| *v *= r);
            }
            let yw = nalgebra::DVector::from_iterator(n, y.iter().zip(&root).map(|(v, r)| v * r));
            let coefficients = x.tr_mul(&x).cholesky()?.solve(&x.tr_mul(&yw));
            let e = Expansion {
                coefficients: coefficients.iter().copied().collect(),
                ..expansion.clone()
            };
            if !(e.variance() > 0.0) {
                return None;
            }
            let mut v = e.first_order();
            v.extend(e.total_order());
            v.extend(e.second_order().into_iter().map(|(_, _, s)| s));
            Some(v)
        })
        .collect();
    let replicates: Vec<Vec<f64>> = replicates.into_iter().flatten().collect();
    // The variance the expansion misses can belong to any index: it moves an index by at most
    // its share of the output's variance, which the leave-one-out error estimates.
    let truncation = expansion.loo_error.min(1.0);
    let z_level = Normal::new(0.0, 1.0)
        .expect("unit normal")
        .inverse_cdf(0.5 + opts.confidence / 2.0);
    let estimate = |value: f64, q: usize| -> Estimate {
        let mut reps: Vec<f64> = replicates.iter().map(|r| r[q]).collect();
        reps.sort_by(f64::total_cmp);
        let alpha = (1.0 - opts.confidence) / 2.0;
        let m = reps.len() as f64;
        let rep_mean = reps.iter().sum::<f64>() / m;
        let sd = (reps.iter().map(|r| (r - rep_mean).powi(2)).sum::<f64>() / (m - 1.0)).sqrt();
        Estimate {
            value,
            ci_low: (percentile(&reps, alpha) - truncation).max(0.0),
            ci_high: (percentile(&reps, 1.0 - alpha) + truncation).min(1.0),
            half_width: z_level * sd + truncation,
        }
    };
    let s1 = expansion.first_order();
    let st = expansion.total_order();
    let s2 = expansion.second_order();
    let first_order: Vec<Estimate> = s1
        .iter()
        .enumerate()
        .map(|(i, v)| estimate(*v, i))
        .collect();
    let total_order: Vec<Estimate> = st
        .iter()
        .enumerate()
        .map(|(i, v)| estimate(*v, d + i))
        .collect();
    let second_order: Vec<(usize, usize, Estimate)> = s2
        .iter()
        .enumerate()
        .map(|(q, (i, j, v))| (*i, *j, estimate(*v, 2 * d + q)))
        .collect();
    let mut warnings = Vec::new();
    if replicates.len() < opts.bootstrap {
        warnings.push(format!(
            "{} of {} bootstrap refits had dependent terms (a resample without enough distinct runs); the intervals use the others",
            opts.bootstrap - replicates.len(),
            opts.bootstrap
        ));
    }
    let indices = SobolIndices {
        mean,
        std,
        failed,
        used_base_rows: n,
        checks: Checks {
            sum_first_order: s1.iter().sum(),
            sum_second_order: Some(s2.iter().map(|(_, _, s)| s).sum()),
            warnings,
        },
        first_order,
        total_order,
        second_order: Some(second_order),
    };
    Ok(PceIndices { indices, expansion })
}

/// Linear-interpolation percentile of sorted values (NumPy's default).
fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let h = p * (sorted.len() - 1) as f64;
    let (lo, hi) = (h.floor() as usize, h.ceil() as usize);
    sorted[lo] + (h - lo as f64) * (sorted[hi] - sorted[lo])
}

fn resample_rng(seed: u64, index: usize) -> rand::rngs::StdRng {
    let mut key = [0u8; 32];
    key[..8].copy_from_slice(&seed.to_le_bytes());
    key[8..16].copy_from_slice(&(index as u64).to_le_bytes());
    key[16..].copy_from_slice(b"flexsa pce refit");
    rand::rngs::StdRng::from_seed(key)
}
