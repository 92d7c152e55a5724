//! Plain Monte Carlo base matrix, for comparison with the Sobol design.

use rand::distr::Open01;
use rand::{Rng, SeedableRng};

/// `rows x cols` independent uniforms on the open interval (0, 1), row-major, from
/// `StdRng::seed_from_u64(seed)` in row order.
pub(crate) fn unit_matrix(rows: usize, cols: usize, seed: u64) -> Vec<f64> {
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    (0..rows * cols)
        .map(|_| rng.sample::<f64, _>(Open01))
        .collect()
}
