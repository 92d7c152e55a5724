//! Convergence of the indices with N, at no extra simulation: the Saltelli design of N base
//! rows begins with the design of every smaller N of the same sequence (its first n base rows,
//! `n * rows_per_base` evaluations in canonical order), so the indices at N/8, N/4, N/2 and N
//! are the analysis of those prefixes.
//!
//! The analysis is passed in (the same closure the main indices use), so the convergence
//! follows whichever estimator and options the study configures.

use crate::analysis::{AnalysisError, SobolIndices};
use crate::sampling::Layout;

/// The fractions of N analysed: N/8, N/4, N/2, N.
pub const DIVISORS: [usize; 4] = [8, 4, 2, 1];

/// Fewest base rows a prefix must have to be analysed.
pub const MIN_BASE_SAMPLES: usize = 4;

/// The indices of one prefix of the design.
#[derive(Debug)]
pub struct Level {
    /// Base rows of the prefix (N / divisor).
    pub base_samples: usize,
    /// Evaluations of the prefix.
    pub evaluations: usize,
    /// The prefix's indices, or why it could not be analysed (e.g. too many failures).
    pub indices: Result<SobolIndices, AnalysisError>,
}

/// The prefix layout of `n` base rows of `layout` (same dimension and order).
pub fn prefix_layout(layout: &Layout, n: usize) -> Layout {
    Layout {
        base_samples: n,
        ..*layout
    }
}

/// The first `n` base rows of `y` (canonical order of `layout`).
pub fn prefix<'a>(layout: &Layout, y: &'a [f64], n: usize) -> &'a [f64] {
    &y[..n * layout.rows_per_base()]
}

/// The analysis of every output of a prefix: one result per output, in order.
pub type AnalyzeEach<'a> =
    dyn Fn(&Layout, &[&[f64]]) -> Vec<Result<SobolIndices, AnalysisError>> + 'a;

/// Analyses the prefixes of N/8, N/4, N/2 and N base rows of every output in `ys` with
/// `analyze`, smallest first, all outputs of a prefix in one call (so that they can share its
/// bootstrap); prefixes of fewer than [`MIN_BASE_SAMPLES`] rows (and repeats, for a small N) are
/// left out. Returns each output's levels.
pub fn prefixes(layout: &Layout, ys: &[&[f64]], analyze: &AnalyzeEach) -> Vec<Vec<Level>> {
    let mut sizes: Vec<usize> = DIVISORS
        .iter()
        .map(|d| layout.base_samples / d)
        .filter(|n| *n >= MIN_BASE_SAMPLES.min(layout.base_samples))
        .collect();
    sizes.dedup();
    let mut levels: Vec<Vec<Level>> = ys.iter().map(|_| Vec::new()).collect();
    for n in sizes {
        let l = prefix_layout(layout, n);
        let columns: Vec<&[f64]> = ys.iter().map(|y| prefix(layout, y, n)).collect();
        for (output, indices) in levels.iter_mut().zip(analyze(&l, &columns)) {
            output.push(Level {
                base_samples: n,
                evaluations: l.evaluations(),
                indices,
            });
        }
    }
    levels
}
