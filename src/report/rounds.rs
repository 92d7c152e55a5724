//! What a sequential run did, round by round, and why it stopped (the report's
//! `sampling.rounds` and `sampling.stop`; [`crate::sequential`] runs the rounds).

use serde::Serialize;

/// One round of a sequential run.
#[derive(Clone, Debug, Serialize)]
pub struct Round {
    pub base_samples: usize,
    pub evaluations: usize,
    /// Evaluations this round computed (the rest came from the store).
    pub evaluations_computed: usize,
    /// Widest half-width among the indices not yet resolved (0 when all are).
    pub widest_half_width: f64,
    /// Which index that is, e.g. `ve: ST of W1`.
    pub widest_index: Option<String>,
    /// Indices still wider than the target after this round.
    pub too_wide: usize,
    pub wall_s: f64,
    /// Of `wall_s`, the time outside the simulations (store, analysis, report): the cost of a
    /// round beyond its new evaluations.
    pub overhead_s: f64,
}

/// Why a sequential run stopped.
#[derive(Clone, Debug, Serialize)]
pub struct Stop {
    /// `target_reached`, `max_base_samples` or `max_wall_s`.
    pub reason: &'static str,
    pub message: String,
    /// Indices whose half-width is still above the target, widest first.
    pub too_wide: Vec<String>,
    /// Indices left unresolved on purpose: their whole interval lies below the noise floor.
    pub below_noise_floor: Vec<String>,
}
