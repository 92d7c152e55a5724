//! Sobol points as 32-bit integers (the `sobol` crate, Joe-Kuo D6 direction numbers), with
//! optional random linear matrix scrambling plus digital shift (Matousek 1998; the scheme of
//! SciPy's `qmc.Sobol(scramble=True)`).

use super::SamplingError;
use rand::{Rng, SeedableRng};
use sobol::params::JoeKuoD6;
use sobol::Sobol;

/// Bits of each coordinate; a point `x` stands for `x / 2^32` in `[0, 1)`.
pub const BITS: usize = 32;

/// `x / 2^32`, exact in f64.
#[inline]
pub fn to_unit(x: u32) -> f64 {
    x as f64 * (1.0 / 4_294_967_296.0)
}

/// Linear matrix scramble and digital shift of one coordinate.
#[derive(Clone, Debug)]
struct Scramble {
    /// Row `k` of the lower-triangular GF(2) matrix, acting on digit `k` (bit `31 - k`, the
    /// most significant digit first): it has the diagonal bit set and random bits only on coarser
    /// digits, so each output digit depends on the same and coarser input digits. This keeps the
    /// (t, m, s)-net structure of the sequence.
    rows: [u32; BITS],
    shift: u32,
}

impl Scramble {
    fn random(rng: &mut impl Rng) -> Scramble {
        let shift: u32 = rng.random();
        let mut rows = [0u32; BITS];
        for (k, row) in rows.iter_mut().enumerate() {
            let diagonal = 1u32 << (BITS - 1 - k);
            // Bits strictly above the diagonal bit (coarser digits).
            let coarser = !(diagonal | (diagonal - 1));
            *row = diagonal | (rng.random::<u32>() & coarser);
        }
        Scramble { rows, shift }
    }

    #[inline]
    fn apply(&self, x: u32) -> u32 {
        let mut y = 0u32;
        for (k, row) in self.rows.iter().enumerate() {
            y |= ((row & x).count_ones() & 1) << (BITS - 1 - k);
        }
        y ^ self.shift
    }
}

/// Sobol points of a fixed dimension, in sequence order, as 32-bit integers: coordinate `x`
/// stands for `x / 2^32` in `[0, 1)`.
pub struct SobolPoints {
    sequence: Sobol<u32>,
    scramble: Option<Vec<Scramble>>,
}

impl SobolPoints {
    /// Largest dimension the bundled Joe-Kuo table supports.
    pub const MAX_DIMS: usize = 1000;

    /// A sequence of dimension `dims`; `scramble_seed = Some(seed)` draws one scramble matrix and
    /// shift per coordinate from `StdRng::seed_from_u64(seed)` (shift first, then matrix rows).
    pub fn new(dims: usize, scramble_seed: Option<u64>) -> Result<SobolPoints, SamplingError> {
        if dims == 0 || dims > Self::MAX_DIMS {
            return Err(SamplingError::InvalidOption {
                option: "dimension of the Sobol sequence",
                value: dims.to_string(),
                allowed: format!(
                    "must be in 1..={} (the Joe-Kuo table bundled with the sobol crate)",
                    Self::MAX_DIMS
                ),
            });
        }
        let sequence = Sobol::<u32>::new(dims, &JoeKuoD6::standard());
        let scramble = scramble_seed.map(|seed| {
            let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
            (0..dims).map(|_| Scramble::random(&mut rng)).collect()
        });
        Ok(SobolPoints { sequence, scramble })
    }

    /// The next point, or `None` after 2^32 - 1 points.
    pub fn next_point(&mut self) -> Option<Vec<u32>> {
        let mut x = self.sequence.next()?;
        if let Some(s) = &self.scramble {
            for (xi, si) in x.iter_mut().zip(s) {
                *xi = si.apply(*xi);
            }
        }
        Some(x)
    }
}
