//! The report's sections of a polynomial chaos run (`analysis.method: "pce"`): per output, the
//! expansion that gave the indices and the independent Saltelli check they were tried against.

use serde::Serialize;
use serde_json::{Map, Value};

use crate::analysis::pce::Expansion;

/// The fitted expansion of one output.
#[derive(Clone, Debug, Serialize)]
pub struct ExpansionSection {
    /// Total degree chosen by the corrected leave-one-out error.
    pub degree: usize,
    pub q_norm: f64,
    /// Candidate terms at that degree, and the terms LARS kept (the constant included).
    pub candidates: usize,
    pub terms: usize,
    /// Corrected leave-one-out error relative to the output's variance: the share of it the
    /// expansion fails to predict at a run it was not fitted to.
    pub loo_error: f64,
    /// `sampling.target_loo`, when set, and whether this output meets it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub target_loo: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub meets_target: Option<bool>,
    /// Runs fitted (failed ones left out).
    pub runs: usize,
    /// Bootstrap refits behind the intervals.
    pub bootstrap: usize,
}

impl ExpansionSection {
    pub fn new(
        e: &Expansion,
        q_norm: f64,
        bootstrap: usize,
        target_loo: Option<f64>,
    ) -> ExpansionSection {
        ExpansionSection {
            degree: e.degree,
            q_norm,
            candidates: e.candidates,
            terms: e.terms.len(),
            loo_error: e.loo_error,
            target_loo,
            meets_target: target_loo.map(|t| e.loo_error <= t),
            runs: e.runs,
            bootstrap,
        }
    }
}

/// One output's independent Saltelli check: its indices, and whether each interval meets the
/// expansion's.
#[derive(Clone, Debug, Serialize)]
pub struct CheckSection {
    pub base_samples: usize,
    pub evaluations: usize,
    pub estimator: crate::analysis::Estimator,
    pub first_order: Map<String, Value>,
    pub total_order: Map<String, Value>,
    /// Every first- and total-order interval of the expansion overlaps the check's.
    pub agrees: bool,
    /// The indices whose intervals do not overlap, as sentences.
    pub disagreements: Vec<String>,
}
