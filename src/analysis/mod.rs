//! Analysis of evaluated designs: Sobol indices ([`sobol`]), and what the outputs say about the
//! design ([`ratio`], [`tradeoffs`]).

pub mod convergence;
pub mod correlation;
pub mod noise_floor;
pub mod pce;
pub mod ratio;
pub mod sobol;
pub mod tradeoffs;

pub use self::sobol::{
    analyze, analyze_each, analyze_many, analyze_named, AnalysisError, Checks, Estimate, Estimator,
    SobolIndices, SobolOptions,
};

/// An integer that orders as `f64::total_cmp` orders the values (its own definition): sorting
/// (key, index) pairs, contiguous in memory, orders as a stable sort by `total_cmp` does, without
/// the comparisons' reads at random places.
pub(crate) fn total_order_key(v: f64) -> i64 {
    let bits = v.to_bits() as i64;
    bits ^ (((bits >> 63) as u64) >> 1) as i64
}

#[cfg(test)]
mod tests {
    /// Truth: `f64::total_cmp`. Every pair of a spread of values (both zeros, subnormals, the
    /// extremes, infinities, NaNs of both signs) orders the same by key.
    #[test]
    fn total_order_key_orders_as_total_cmp() {
        let values = [
            f64::NEG_INFINITY,
            -f64::MAX,
            -1.5,
            -f64::MIN_POSITIVE,
            -1e-310,
            -0.0,
            0.0,
            1e-310,
            f64::MIN_POSITIVE,
            1.0,
            1.0 + f64::EPSILON,
            f64::MAX,
            f64::INFINITY,
            f64::NAN,
            -f64::NAN,
        ];
        for a in values {
            for b in values {
                let by_key = super::total_order_key(a).cmp(&super::total_order_key(b));
                assert_eq!(by_key, a.total_cmp(&b), "{a} against {b}");
            }
        }
    }
}
