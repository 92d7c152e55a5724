//! Sparse selection of an expansion's terms: least angle regression (LARS, Efron et al. 2004)
//! orders the candidate terms, and the corrected leave-one-out error of the least-squares fit on
//! each prefix of that order chooses how many to keep (Blatman & Sudret 2011's hybrid LARS).
//!
//! This is OpenTURNS 1.28's `LARS` with `LeastSquaresMetaModelSelection` and
//! `CorrectedLeaveOneOut`, step for step (tests/fixtures/openturns_pce.json gives its entry
//! order, its error at every step and its coefficients, which tests/pce_openturns.rs matches):
//! raw candidate columns, the constant entering first, the entering term the first inactive
//! one of largest correlation, the path stopped once more than 10 terms are active and the
//! error exceeds twice the smallest so far or 0.5, and the model the first of smallest error,
//! refitted by least squares.
//!
//! One modified Gram-Schmidt QR of the active columns, grown a column per step, serves both
//! LARS's equiangular direction and the least-squares fit: a step costs one pass over the
//! candidates (their correlation with the direction) and O(N k) for the fit's residuals, its
//! hat-matrix diagonal and the trace the correction needs, where OpenTURNS decomposes the
//! active matrix anew (SVD) at every step.

use rayon::prelude::*;

/// Relative size below which a candidate's column counts as already in the span of the active
/// ones (it is then never added).
const DEPENDENT: f64 = 1e-9;

/// Error growth that ends the path: OpenTURNS' `LeastSquaresMetaModelSelection-MaximumErrorFactor`.
const MAXIMUM_ERROR_FACTOR: f64 = 2.0;
/// Error beyond which the path ends: `LeastSquaresMetaModelSelection-MaximumError`.
const MAXIMUM_ERROR: f64 = 0.5;
/// Active terms before either stop applies: `LeastSquaresMetaModelSelection-SmallBasisSize`.
const SMALL_BASIS: usize = 10;

/// Steps without a smaller error after which the path also ends, at least (half the best
/// model's size when that is more). OpenTURNS has no such stop and walks on until the error
/// doubles; on its fixture cases the best model comes well before this stop, so the choice is
/// the same; a degree-10 fit in 6 factors at 1,024 runs takes 240 steps instead of 420 for
/// the same model.
const PATIENCE: usize = 20;

/// Candidate columns per parallel job of a step's correlation pass.
const COLUMNS_PER_JOB: usize = 64;

/// The least-squares model on the best prefix of the LARS order.
#[derive(Clone, Debug)]
pub struct Selection {
    /// Candidate columns kept, in the order LARS added them (the constant, column 0, first).
    pub active: Vec<usize>,
    /// One coefficient per kept column.
    pub coefficients: Vec<f64>,
    /// Corrected leave-one-out error relative to the sample variance of `y`.
    pub loo_error: f64,
    /// Every column LARS added, in order, and the error of the fit on each prefix.
    pub entered: Vec<usize>,
    pub errors: Vec<f64>,
}

/// A QR decomposition of a growing set of columns, with what the least-squares fit of `y` on
/// them and its corrected leave-one-out error need.
struct GrowingFit<'a> {
    y: &'a [f64],
    y_var: f64,
    /// Orthonormal columns.
    q: Vec<Vec<f64>>,
    /// R^-1 by columns: column j holds rows 0..=j.
    r_inv: Vec<Vec<f64>>,
    /// Coefficients on q: b_j = q_j . y.
    b: Vec<f64>,
    residual: Vec<f64>,
    /// Diagonal of the hat matrix Q Q^T.
    hat: Vec<f64>,
    /// tr((Psi^T Psi)^-1) = the squared Frobenius norm of R^-1.
    trace_inv: f64,
}

impl<'a> GrowingFit<'a> {
    fn new(y: &'a [f64]) -> Option<GrowingFit<'a>> {
        let nf = y.len() as f64;
        let mean = y.iter().sum::<f64>() / nf;
        let y_var = y.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / (nf - 1.0);
        (y.len() >= 3 && y_var > 0.0 && y_var.is_finite()).then(|| GrowingFit {
            y,
            y_var,
            q: Vec::new(),
            r_inv: Vec::new(),
            b: Vec::new(),
            residual: y.to_vec(),
            hat: vec![0.0; y.len()],
            trace_inv: 0.0,
        })
    }

    /// Adds a column (Gram-Schmidt twice: "twice is enough"); false, and nothing added, when it
    /// lies numerically in the span of those already there.
    fn push(&mut self, x: &[f64]) -> bool {
        let mut v = x.to_vec();
        let mut r_col = vec![0.0; self.q.len()];
        for _ in 0..2 {
            for (qi, ri) in self.q.iter().zip(r_col.iter_mut()) {
                let s = dot(qi, &v);
                *ri += s;
                axpy(-s, qi, &mut v);
            }
        }
        let rho = dot(&v, &v).sqrt();
        if !(rho > DEPENDENT * dot(x, x).sqrt()) {
            return false;
        }
        v.iter_mut().for_each(|e| *e /= rho);
        // New column of R^-1: [-R0^-1 r / rho; 1 / rho].
        let k = self.q.len();
        let mut inv_col = vec![0.0; k + 1];
        for (j, col) in self.r_inv.iter().enumerate() {
            for (i, c) in col.iter().enumerate() {
                inv_col[i] -= c * r_col[j] / rho;
            }
        }
        inv_col[k] = 1.0 / rho;
        self.trace_inv += dot(&inv_col, &inv_col);
        let bk = dot(&v, &self.residual);
        axpy(-bk, &v, &mut self.residual);
        self.hat
            .iter_mut()
            .zip(&v)
            .for_each(|(h, qi)| *h += qi * qi);
        self.b.push(bk);
        self.q.push(v);
        self.r_inv.push(inv_col);
        true
    }

    /// Corrected leave-one-out error of the fit on every column, relative to the variance of y:
    /// mean((e_i / (1 - h_i))^2) T / var(y), with Chapelle, Vapnik & Bengio (2002)'s
    /// T(P, N) = N / (N - P) (1 + tr(C^-1) / N), C = Psi^T Psi / N.
    fn loo_error(&self) -> f64 {
        let (n, p) = (self.y.len(), self.q.len());
        if p >= n {
            return f64::INFINITY;
        }
        let nf = n as f64;
        let press = self
            .residual
            .iter()
            .zip(&self.hat)
            .map(|(e, h)| (e / (1.0 - h)).powi(2))
            .sum::<f64>()
            / nf;
        let t = nf / (nf - p as f64) * (1.0 + self.trace_inv);
        press * t / self.y_var
    }

    /// Least-squares coefficients on the first `k` columns: R_k^-1 b_k.
    fn coefficients(&self, k: usize) -> Vec<f64> {
        let mut beta = vec![0.0; k];
        for (j, col) in self.r_inv.iter().take(k).enumerate() {
            for (i, c) in col.iter().enumerate() {
                beta[i] += c * self.b[j];
            }
        }
        beta
    }
}

/// The least-squares fit of `y` on every column of `psi` (column-major), its coefficients and
/// corrected leave-one-out error; `None` when the columns are dependent or `y` has fewer than
/// 3 values or no variance.
pub fn least_squares(psi: &[f64], y: &[f64]) -> Option<(Vec<f64>, f64)> {
    let n = y.len();
    let mut fit = GrowingFit::new(y)?;
    for col in psi.chunks_exact(n) {
        if !fit.push(col) {
            return None;
        }
    }
    Some((fit.coefficients(fit.q.len()), fit.loo_error()))
}

/// Selects among the columns of `psi` (column-major, the constant term first) those of
/// smallest corrected leave-one-out error along the LARS path; `None` when `y` has fewer than
/// 3 values or no variance.
pub fn select(psi: &[f64], y: &[f64]) -> Option<Selection> {
    let n = y.len();
    let p = psi.len() / n;
    let column = |j: usize| &psi[j * n..(j + 1) * n];
    let mut fit = GrowingFit::new(y)?;
    let max_steps = p.min(n - 1);
    let mut active: Vec<usize> = Vec::new();
    let mut in_model = vec![false; p];
    // Correlations of the candidates with the LARS residual y - mu.
    let mut corr: Vec<f64> = (0..p).map(|j| dot(column(j), y)).collect();
    let mut errors = Vec::new();
    let mut best = (0usize, f64::INFINITY);
    let (mut t, mut u, mut a) = (Vec::new(), vec![0.0; n], vec![0.0; p]);
    let mut next = Some(0);
    while let Some(j) = next {
        if active.len() >= max_steps {
            break;
        }
        in_model[j] = true;
        let c_max = corr[j].abs();
        if fit.push(column(j)) {
            active.push(j);
            let error = fit.loo_error();
            errors.push(error);
            if error < best.1 {
                best = (active.len(), error);
            } else if active.len() > SMALL_BASIS
                && (!(error <= MAXIMUM_ERROR_FACTOR * best.1)
                    || error > MAXIMUM_ERROR
                    || active.len() >= best.0 + (best.0 / 2).max(PATIENCE))
            {
                break;
            }
        }
        if active.is_empty() {
            next = first_largest(&corr, &in_model);
            continue;
        }

        // Equiangular direction: g = (Psi_A^T Psi_A)^-1 s = R^-1 R^-T s, A = (s . g)^-1/2,
        // u = A Psi_A g = A Q R^-T s (Efron et al. 2004, eq. 2.6, through the QR).
        t.clear();
        for col in &fit.r_inv {
            let s: f64 = col
                .iter()
                .zip(&active)
                .map(|(c, k)| if corr[*k] < 0.0 { -c } else { *c })
                .sum();
            t.push(s);
        }
        let a_norm = 1.0 / dot(&t, &t).sqrt();
        u.iter_mut().for_each(|e| *e = 0.0);
        for (qi, ti) in fit.q.iter().zip(&t) {
            axpy(ti * a_norm, qi, &mut u);
        }
        let mut gamma = c_max / a_norm;
        // The candidates' correlations with the direction: the step's one pass over them, in
        // parallel blocks (each value computed alone, so the same on any thread count).
        a.par_chunks_mut(COLUMNS_PER_JOB)
            .enumerate()
            .for_each(|(block, out)| {
                for (i, ak) in out.iter_mut().enumerate() {
                    let k = block * COLUMNS_PER_JOB + i;
                    if !in_model[k] {
                        *ak = dot(column(k), &u);
                    }
                }
            });
        for k in 0..p {
            if in_model[k] {
                continue;
            }
            for g in [
                (c_max - corr[k]) / (a_norm - a[k]),
                (c_max + corr[k]) / (a_norm + a[k]),
            ] {
                if g > 0.0 && g < gamma {
                    gamma = g;
                }
            }
        }
        for k in 0..p {
            if !in_model[k] {
                corr[k] -= gamma * a[k];
            }
        }
        for k in &active {
            let s = if corr[*k] < 0.0 { -1.0 } else { 1.0 };
            corr[*k] = s * (c_max - gamma * a_norm);
        }
        next = first_largest(&corr, &in_model);
    }

    (best.0 > 0).then(|| Selection {
        active: active[..best.0].to_vec(),
        coefficients: fit.coefficients(best.0),
        loo_error: best.1,
        entered: active.clone(),
        errors,
    })
}

/// The first column not in the model of largest absolute correlation (OpenTURNS' strict `>`
/// scan in candidate order).
fn first_largest(corr: &[f64], in_model: &[bool]) -> Option<usize> {
    let mut best: Option<(f64, usize)> = None;
    for (j, c) in corr.iter().enumerate() {
        if !in_model[j] && best.is_none_or(|(b, _)| c.abs() > b) {
            best = Some((c.abs(), j));
        }
    }
    best.map(|(_, j)| j)
}

/// Lanes of [`dot`]'s independent partial sums, so the compiler vectorises it without a
/// fast-math reordering of one serial sum: 1.7x the serial loop on a degree-10 fit in 6
/// factors at 1,024 runs, where the pass over the candidates is bound by memory
/// (both measured while building it).
const LANES: usize = 8;

fn dot(a: &[f64], b: &[f64]) -> f64 {
    let (a_body, a_tail) = a.split_at(a.len() - a.len() % LANES);
    let b_body = &b[..a_body.len()];
    let mut acc = [0.0; LANES];
    for (x, y) in a_body.chunks_exact(LANES).zip(b_body.chunks_exact(LANES)) {
        for l in 0..LANES {
            acc[l] += x[l] * y[l];
        }
    }
    let tail: f64 = a_tail
        .iter()
        .zip(&b[a_body.len()..])
        .map(|(x, y)| x * y)
        .sum();
    acc.iter().sum::<f64>() + tail
}

fn axpy(alpha: f64, x: &[f64], y: &mut [f64]) {
    y.iter_mut().zip(x).for_each(|(yi, xi)| *yi += alpha * xi);
}
