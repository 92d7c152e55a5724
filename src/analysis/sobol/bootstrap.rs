//! Bootstrap over base rows, as one matrix product.
//!
//! Every estimator is a ratio of sums over base rows of per-row terms (see [`terms`]). A bootstrap
//! resample that draws `n` rows with replacement is a vector of row multiplicities `w`, and its
//! sums are `Q w`, with `Q` the (terms x rows) matrix. A block of resamples is therefore one
//! dense product `Q W`, which runs at GEMM speed instead of gathering rows at random.

use nalgebra::DMatrix;
use rand::{Rng, SeedableRng};
use rayon::prelude::*;

/// Resamples per matrix product; fixed, so results do not depend on the thread count.
const RESAMPLES_PER_BLOCK: usize = 16;

/// Number of per-row terms for `d` factors.
pub(crate) fn term_count(d: usize, second_order: bool) -> usize {
    5 + 2 * d + if second_order { d * (d - 1) / 2 } else { 0 }
}

/// Per-row terms of one base row, from its standardised outputs `z` in canonical order
/// (A, AB_1..AB_D, [BA_1..BA_D], B): `A, B, A^2, B^2, A B, B AB_i (i < D), (A - AB_i)^2 (i < D)`
/// and, with second order, `BA_j AB_k` for `j < k` in lexicographic order.
pub(crate) fn terms(z: &[f64], d: usize, second_order: bool, out: &mut [f64]) {
    let (a, b) = (z[0], z[z.len() - 1]);
    let ab = &z[1..1 + d];
    out[0] = a;
    out[1] = b;
    out[2] = a * a;
    out[3] = b * b;
    out[4] = a * b;
    for i in 0..d {
        out[5 + i] = b * ab[i];
        out[5 + d + i] = (a - ab[i]) * (a - ab[i]);
    }
    if second_order {
        let ba = &z[1 + d..1 + 2 * d];
        let mut p = 5 + 2 * d;
        for (j, ba_j) in ba.iter().enumerate() {
            for ab_k in &ab[j + 1..] {
                out[p] = ba_j * ab_k;
                p += 1;
            }
        }
    }
}

/// Indices from the sums `s` of the terms over `n` rows (or weights summing to `n`):
/// `[S_1..S_D, ST_1..ST_D, S_jk (j < k)]`, each resample with its own variance of `[A; B]`.
pub(crate) fn indices_from_sums(s: &[f64], n: f64, d: usize, second_order: bool, out: &mut [f64]) {
    let mean = (s[0] + s[1]) / (2.0 * n);
    let variance = (s[2] + s[3]) / (2.0 * n) - mean * mean;
    let mean_ab = s[4] / n;
    for i in 0..d {
        // Saltelli 2010: V_i = mean(f_B (f_ABi - f_A)).
        out[i] = (s[5 + i] / n - mean_ab) / variance;
        // Jansen 1999: VT_i = mean((f_A - f_ABi)^2) / 2.
        out[d + i] = 0.5 * (s[5 + d + i] / n) / variance;
    }
    if second_order {
        let mut p = 0;
        for j in 0..d {
            for k in j + 1..d {
                // Saltelli 2002 (closed): V_jk = mean(f_BAj f_ABk - f_A f_B); S_jk = V_jk/V - S_j - S_k.
                let v_jk = (s[5 + 2 * d + p] / n - mean_ab) / variance;
                out[2 * d + p] = v_jk - out[j] - out[k];
                p += 1;
            }
        }
    }
}

/// Row multiplicities of resample `index` of `n` rows: `n` draws with replacement from a
/// `StdRng` keyed by `(seed, index)`, so each resample is the same whichever thread draws it.
pub(crate) fn seeded_counts(seed: u64, index: usize, w: &mut [f64]) {
    let mut key = [0u8; 32];
    key[..8].copy_from_slice(&seed.to_le_bytes());
    key[8..16].copy_from_slice(&(index as u64).to_le_bytes());
    key[16..].copy_from_slice(b"flexsa bootstrap");
    let mut rng = rand::rngs::StdRng::from_seed(key);
    let n = w.len();
    for _ in 0..n {
        w[rng.random_range(0..n)] += 1.0;
    }
}

/// Sums of every term for each resample: element `r` holds the `q.nrows()` sums of resample `r`.
/// `counts(r, w)` adds the multiplicities of resample `r` to the zeroed `w` (length = rows).
pub(crate) fn resample_sums(
    q: &DMatrix<f64>,
    resamples: usize,
    counts: &(dyn Fn(usize, &mut [f64]) + Sync),
) -> Vec<Vec<f64>> {
    let rows = q.ncols();
    let blocks: Vec<usize> = (0..resamples).step_by(RESAMPLES_PER_BLOCK).collect();
    let sums: Vec<Vec<Vec<f64>>> = blocks
        .into_par_iter()
        .map(|first| {
            let len = RESAMPLES_PER_BLOCK.min(resamples - first);
            let mut w = DMatrix::<f64>::zeros(rows, len);
            for (c, column) in w.as_mut_slice().chunks_exact_mut(rows).enumerate() {
                counts(first + c, column);
            }
            let s = q * w;
            (0..len)
                .map(|c| s.column(c).iter().copied().collect())
                .collect()
        })
        .collect();
    sums.into_iter().flatten().collect()
}
