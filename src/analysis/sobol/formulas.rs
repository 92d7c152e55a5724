//! What every estimator provides: its indices as ratios of sums of per-row terms.

/// One estimator as ratios of sums of per-row terms.
pub(crate) trait Formulas: Sync {
    /// Number of per-row terms for `d` factors.
    fn term_count(&self, d: usize, second_order: bool) -> usize;
    /// Terms of one base row from its standardised outputs `z` in canonical order
    /// (A, AB_1..AB_D, [BA_1..BA_D], B).
    fn terms(&self, z: &[f64], d: usize, second_order: bool, out: &mut [f64]);
    /// Indices from the sums `s` of the terms over `n` rows (or weights summing to `n`):
    /// `[S_1..S_D, ST_1..ST_D, S_jk (j < k)]`.
    fn indices(&self, s: &[f64], n: f64, d: usize, second_order: bool, out: &mut [f64]);
}

/// Pairs `(j, k)`, `j < k`, in lexicographic order, the order of the S2 terms and indices.
pub(crate) fn pairs(d: usize) -> impl Iterator<Item = (usize, usize)> {
    (0..d).flat_map(move |j| (j + 1..d).map(move |k| (j, k)))
}
