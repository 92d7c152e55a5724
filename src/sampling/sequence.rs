//! The expansion's sample (`analysis.method: "pce"`): the first points of the study's Sobol
//! sequence in the factors' space, so that more runs extend the same points.

use super::{to_unit, FactorSpace, SamplingError, SobolPoints};

/// The first `runs` points of the `space.dim()`-dimensional Sobol sequence (scrambled with
/// `scramble_seed` when given, its first point dropped with `skip_first`), mapped through the
/// factors' inverse CDFs; row-major.
pub fn sobol_sample(
    space: &FactorSpace,
    runs: usize,
    scramble_seed: Option<u64>,
    skip_first: bool,
) -> Result<Vec<f64>, SamplingError> {
    let d = space.dim();
    if d > SobolPoints::MAX_DIMS {
        return Err(SamplingError::InvalidOption {
            option: "number of factors",
            value: d.to_string(),
            allowed: format!(
                "must be at most {} for the Sobol sampler",
                SobolPoints::MAX_DIMS
            ),
        });
    }
    let mut seq = SobolPoints::new(d, scramble_seed)?;
    if skip_first {
        seq.next_point();
    }
    let mut x = Vec::with_capacity(runs * d);
    for _ in 0..runs {
        let p = seq
            .next_point()
            .ok_or_else(|| SamplingError::InvalidOption {
                option: "base_samples",
                value: runs.to_string(),
                allowed: "exceeds the 2^32 - 1 points of a 32-bit Sobol sequence".into(),
            })?;
        x.extend(
            p.iter()
                .enumerate()
                .map(|(i, u)| space.value(i, to_unit(*u))),
        );
    }
    Ok(x)
}
