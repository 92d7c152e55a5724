//! The estimators of S1, ST and S2 from one Saltelli design, behind one interface.
//!
//! Every estimator here is a function of sums over base rows of per-row terms (so the bootstrap
//! of [`super::bootstrap`] is one matrix product whatever the estimator): [`Formulas::terms`]
//! computes the terms of one base row from its standardised outputs, [`Formulas::indices`]
//! turns their sums into `[S_1..S_D, ST_1..ST_D, S_jk (j < k)]`.
//!
//! Mean squared error against analytic indices, 200 scrambled replicates per cell (Ishigami;
//! Sobol G with three a-vectors; a linear model with unequal variances; D = 3 to 12;
//! N = 64 to 4096); the ratio is the estimator's MSE over SALib's, averaged over each
//! function's indices, then the worst function; coverage is the share of 95% percentile
//! intervals that hold the analytic value. Command:
//! `cargo run --release --example estimator_mse` (table in README.md, "Estimators").

use serde::Serialize;

/// Which estimator an analysis uses (`analysis.estimator` in a study).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Estimator {
    /// SALib 1.6's: Saltelli 2010 (S1), Jansen 1999 (ST), Saltelli 2002 (S2), on A, B and AB_i
    /// (BA_i for S2 only). Identical to SALib to 1e-12.
    Salib,
    /// Jansen 1999's difference estimators for S1, ST and closed S2, each the mean of the
    /// A-based and the B-based estimate (A with AB_i, B with BA_i): see [`super::jansen`].
    Jansen,
    /// Azzini, Mara and Rosati 2021 for S1 and ST, each index with its own variance estimate
    /// from the same four runs; S2 from the same construction (see [`super::azzini`]). The
    /// default where the design has the BA_i rows.
    #[default]
    Azzini,
}

impl Estimator {
    /// Every estimator, in the order the docs list them.
    pub const ALL: [Estimator; 3] = [Estimator::Salib, Estimator::Jansen, Estimator::Azzini];

    /// The name a study file uses.
    pub fn name(self) -> &'static str {
        match self {
            Estimator::Salib => "salib",
            Estimator::Jansen => "jansen",
            Estimator::Azzini => "azzini",
        }
    }

    /// The estimator called `name`, if there is one.
    pub fn from_name(name: &str) -> Option<Estimator> {
        Estimator::ALL.into_iter().find(|e| e.name() == name)
    }

    /// The names allowed, for messages: `salib, jansen, azzini`.
    pub fn allowed() -> String {
        Estimator::ALL.map(Estimator::name).join(", ")
    }

    /// Whether it needs the BA_i rows (a second-order design) for S1 and ST too.
    pub fn needs_ba_rows(self) -> bool {
        !matches!(self, Estimator::Salib)
    }

    /// The default for a design: the whole-design estimator when the BA_i rows exist, else
    /// SALib's (the only one that works on A, B and AB_i alone).
    pub fn default_for(second_order: bool) -> Estimator {
        if second_order {
            Estimator::default()
        } else {
            Estimator::Salib
        }
    }

    pub(crate) fn formulas(self) -> &'static dyn Formulas {
        match self {
            Estimator::Salib => &super::salib::Salib,
            Estimator::Jansen => &super::jansen::Jansen,
            Estimator::Azzini => &super::azzini::Azzini,
        }
    }
}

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
