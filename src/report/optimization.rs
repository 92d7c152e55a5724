//! The report's `optimization` section: the answer to the study's design question, one entry
//! per mass budget (built by [`crate::optimization`]).

use serde::Serialize;
use serde_json::{Map, Value};

/// The answer for one budget.
#[derive(Clone, Debug, Serialize)]
pub struct BudgetAnswer {
    /// kg; `None`: mass free.
    pub mass_budget: Option<f64>,
    /// Whether the recommended design meets every requirement.
    pub feasible: bool,
    /// The recommended design (with none feasible, the closest: the least violation).
    pub design: Map<String, Value>,
    /// Every requirement at the design: value, limit, margin and whether it binds.
    pub requirements: Vec<RequirementAt>,
    /// The best sampled design under the same requirements (`None`: none met them, or
    /// nothing was sampled), and the share by which the optimum improves on its objective.
    pub best_sampled: Option<Map<String, Value>>,
    pub improvement: Option<f64>,
    /// How far each factor may move alone before the objective rises by `tolerance_rise`, a
    /// requirement breaks or its bound is reached (factor units).
    pub tolerances: Vec<FactorTolerance>,
    /// Simulations of the search and of the tolerances (replayed ones included).
    pub evaluations: usize,
    /// The answer in one sentence.
    pub finding: String,
}

#[derive(Clone, Debug, Serialize)]
pub struct RequirementAt {
    pub requirement: String,
    pub output: &'static str,
    pub value: f64,
    pub limit: f64,
    /// Relative margin, >= 0 where met.
    pub margin: f64,
    pub active: bool,
}

#[derive(Clone, Debug, Serialize)]
pub struct FactorTolerance {
    pub factor: String,
    pub value: f64,
    pub down: f64,
    pub down_stop: String,
    pub up: f64,
    pub up_stop: String,
}

/// The stage's report section.
#[derive(Clone, Debug, Serialize)]
pub struct OptimizationSection {
    pub minimize: &'static str,
    pub unit: &'static str,
    pub budgets: Vec<BudgetAnswer>,
}
