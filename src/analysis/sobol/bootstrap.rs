//! Bootstrap over base rows, as one matrix product.
//!
//! Every estimator is a ratio of sums over base rows of per-row terms (see
//! [`super::formulas::Formulas`]). A bootstrap
//! resample that draws `n` rows with replacement is a vector of row multiplicities `w`, and its
//! sums are `Q w`, with `Q` the (terms x rows) matrix. A block of resamples is therefore one
//! dense product `Q W`, which runs at GEMM speed instead of gathering rows at random.

use nalgebra::DMatrix;
use rand::{Rng, SeedableRng};
use rayon::prelude::*;

/// Resamples per matrix product; fixed, so results do not depend on the thread count.
const RESAMPLES_PER_BLOCK: usize = 16;

/// Row multiplicities of resample `index` of `n` rows: `n` draws with replacement from a
/// `StdRng` keyed by `(seed, index)`, so each resample is the same whichever thread draws it.
pub(crate) fn seeded_counts(seed: u64, index: usize, w: &mut [f64]) {
    let mut key = [0u8; 32];
    key[..8].copy_from_slice(&seed.to_le_bytes());
    key[8..16].copy_from_slice(&(index as u64).to_le_bytes());
    key[16..].copy_from_slice(b"flexsa bootstrap");
    let mut rng = rand::rngs::StdRng::from_seed(key);
    let n = w.len();
    // Counted in u32 (half the bytes of f64, so more of the table stays in cache) from batches
    // of draws (so the increments do not wait on the generator), then added: the same whole
    // numbers as adding 1.0 per draw.
    let mut counts = vec![0u32; n];
    let mut batch = [0usize; 64];
    let mut left = n;
    while left > 0 {
        let batch = &mut batch[..left.min(64)];
        for b in batch.iter_mut() {
            *b = rng.random_range(0..n);
        }
        for &i in batch.iter() {
            counts[i] += 1;
        }
        left -= batch.len();
    }
    for (w, c) in w.iter_mut().zip(counts) {
        *w += f64::from(c);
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
