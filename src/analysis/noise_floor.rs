//! The noise floor of the indices from a dummy factor (`analysis.dummy`; the approach of R's
//! sensobol, Puy et al. 2022, after Khorashadi Zadeh et al. 2017): the model ignores the dummy,
//! so its true indices are 0 and their estimates show what sampling error alone produces. An
//! index is indistinguishable from zero when the lower end of its interval does not exceed the
//! upper end of the dummy's interval of the same order (floored at 0).
//!
//! What the dummy measures depends on the estimator. The dummy's runs AB_d and BA_d differ
//! from A and B only in a coordinate the model ignores, so their outputs equal those of A and
//! B. The `azzini` estimator (the default) is exact for such a factor: its S1, ST and S2 of the
//! dummy are 0 in every resample, the floor is 0 and the test reduces to each index's own
//! lower bound being above 0. So are SALib's S1 and ST; SALib's S2 of a pair with the dummy
//! is `V_i` by two different estimators subtracted, and `jansen`'s S1 of the dummy is
//! `1 - mean((f_A - f_B)^2) / 2V`: there the dummy shows a real, non-zero noise.

use super::SobolIndices;

/// The floor per order and the indices under it, named `S1 of L1`, `S2 of L1 and T1`.
#[derive(Clone, Debug, serde::Serialize)]
pub struct NoiseFloor {
    pub factor: String,
    /// Upper ends of the dummy's intervals (at least 0): first order, total order and, with
    /// a second-order design, the largest over the pairs that involve the dummy.
    pub first_order: f64,
    pub total_order: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub second_order: Option<f64>,
    /// Indices (the dummy's own left out) whose lower bound is at most the floor.
    pub indistinguishable_from_zero: Vec<String>,
}

/// The noise floor of `indices`, whose factor `dummy` (a position in `names`) is the dummy.
pub fn noise_floor(indices: &SobolIndices, names: &[&str], dummy: usize) -> NoiseFloor {
    let first_order = indices.first_order[dummy].ci_high.max(0.0);
    let total_order = indices.total_order[dummy].ci_high.max(0.0);
    let second_order = indices.second_order.as_ref().map(|pairs| {
        pairs
            .iter()
            .filter(|(i, j, _)| *i == dummy || *j == dummy)
            .map(|(_, _, e)| e.ci_high)
            .fold(0.0f64, f64::max)
    });
    let mut under = Vec::new();
    for (label, estimates, floor) in [
        ("S1", &indices.first_order, first_order),
        ("ST", &indices.total_order, total_order),
    ] {
        for (i, e) in estimates.iter().enumerate() {
            // NaN bounds (degenerate resamples) are not evidence of anything: listed.
            if i != dummy && !(e.ci_low > floor) {
                under.push(format!("{label} of {}", names[i]));
            }
        }
    }
    if let (Some(pairs), Some(floor)) = (&indices.second_order, second_order) {
        for (i, j, e) in pairs {
            if *i != dummy && *j != dummy && !(e.ci_low > floor) {
                under.push(format!("S2 of {} and {}", names[*i], names[*j]));
            }
        }
    }
    NoiseFloor {
        factor: names[dummy].to_string(),
        first_order,
        total_order,
        second_order,
        indistinguishable_from_zero: under,
    }
}
