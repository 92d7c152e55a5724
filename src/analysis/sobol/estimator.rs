//! The estimators of S1, ST and S2 from one Saltelli design, behind one interface.
//!
//! Every estimator here is a function of sums over base rows of per-row terms (so the bootstrap
//! of [`super::bootstrap`] is one matrix product whatever the estimator): [`Formulas::terms`]
//! computes the terms of one base row from its standardised outputs, [`Formulas::indices`]
//! turns their sums into `[S_1..S_D, ST_1..ST_D, S_jk (j < k)]`.
//!
//! Mean squared error against the analytic indices over 200 independently scrambled Sobol
//! designs per row, averaged over the function's S1, ST and S2 (in brackets: each order alone),
//! as a ratio to SALib's; coverage: the share of 95% percentile intervals (200 resamples) that
//! hold the analytic value. `azzini` is 0.16 of SALib's MSE on average over the rows and 0.56
//! at worst, with coverage 0.961 overall (salib 0.962, jansen 0.956), hence the default.
//! Command: `cargo run --release --example estimator_mse` (also in docs/estimators.md).
//!
//! | function | D | N | MSE, salib | azzini / salib: all (S1, ST, S2) | jansen / salib: all | 95 % coverage: salib / jansen / azzini |
//! |---|---|---|---|---|---|---|
//! | Ishigami | 3 | 64 | 1.27e-2 | 0.16 (0.19, 0.43, 0.09) | 0.66 | 0.953 / 0.968 / 0.976 |
//! | Ishigami | 3 | 256 | 1.51e-3 | 0.29 (0.31, 0.52, 0.13) | 1.07 | 0.983 / 0.976 / 0.984 |
//! | Ishigami | 3 | 1024 | 6.91e-5 | 0.30 (0.29, 0.49, 0.25) | 0.71 | 1.000 / 1.000 / 0.999 |
//! | Ishigami | 3 | 4096 | 1.19e-5 | 0.56 (0.59, 0.82, 0.47) | 0.74 | 1.000 / 1.000 / 0.991 |
//! | G a=[0,1,4.5,9,99,99,99,99] | 8 | 64 | 9.77e-3 | 0.01 (0.05, 0.21, 0.00) | 2.29 | 0.915 / 0.821 / 0.930 |
//! | G a=[0,1,4.5,9,99,99,99,99] | 8 | 256 | 7.12e-4 | 0.03 (0.13, 0.09, 0.01) | 1.48 | 0.938 / 0.989 / 0.969 |
//! | G a=[0,1,4.5,9,99,99,99,99] | 8 | 1024 | 3.00e-5 | 0.03 (0.14, 0.19, 0.01) | 1.22 | 0.987 / 0.998 / 0.991 |
//! | G a=[0,1,4.5,9,99,99,99,99] | 8 | 4096 | 2.15e-6 | 0.08 (0.22, 0.78, 0.04) | 1.39 | 0.999 / 1.000 / 0.996 |
//! | G a=[0,0,0,0] | 4 | 64 | 2.32e-2 | 0.18 (0.37, 0.33, 0.09) | 0.81 | 0.927 / 0.941 / 0.934 |
//! | G a=[0,0,0,0] | 4 | 256 | 5.87e-3 | 0.19 (0.31, 0.42, 0.09) | 0.74 | 0.940 / 0.949 / 0.941 |
//! | G a=[0,0,0,0] | 4 | 1024 | 5.95e-4 | 0.25 (0.34, 0.55, 0.12) | 0.74 | 0.988 / 0.992 / 0.984 |
//! | G a=[0,0,0,0] | 4 | 4096 | 1.09e-4 | 0.28 (0.35, 1.00, 0.12) | 0.77 | 0.993 / 0.989 / 0.987 |
//! | G a=[0,0.1,0.2,0.5,1,2,3,5,9,20,50,99] | 12 | 64 | 1.42e-2 | 0.07 (0.31, 0.41, 0.03) | 1.37 | 0.908 / 0.826 / 0.900 |
//! | G a=[0,0.1,0.2,0.5,1,2,3,5,9,20,50,99] | 12 | 256 | 2.28e-3 | 0.08 (0.38, 0.42, 0.03) | 1.03 | 0.954 / 0.972 / 0.944 |
//! | G a=[0,0.1,0.2,0.5,1,2,3,5,9,20,50,99] | 12 | 1024 | 5.40e-4 | 0.06 (0.28, 0.38, 0.03) | 0.96 | 0.963 / 0.979 / 0.962 |
//! | G a=[0,0.1,0.2,0.5,1,2,3,5,9,20,50,99] | 12 | 4096 | 1.08e-4 | 0.07 (0.29, 0.55, 0.03) | 0.90 | 0.980 / 0.986 / 0.967 |
//! | linear c=[1,1.5,2,3,5,0.5] | 6 | 64 | 5.56e-4 | 0.12 (0.26, 0.73, 0.05) | 2.11 | 0.984 / 0.984 / 0.981 |
//! | linear c=[1,1.5,2,3,5,0.5] | 6 | 256 | 8.33e-5 | 0.06 (0.11, 0.34, 0.04) | 1.44 | 1.000 / 1.000 / 1.000 |
//! | linear c=[1,1.5,2,3,5,0.5] | 6 | 1024 | 4.94e-7 | 0.24 (0.28, 0.28, 0.08) | 8.18 | 1.000 / 1.000 / 1.000 |
//! | linear c=[1,1.5,2,3,5,0.5] | 6 | 4096 | 7.92e-9 | 0.07 (0.11, 0.34, 0.04) | 1.08 | 1.000 / 1.000 / 1.000 |

use super::formulas::Formulas;
use serde::Serialize;

/// Which estimator an analysis uses (`analysis.estimator` in a study).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Estimator {
    /// SALib 1.6's: Saltelli 2010 (S1), Jansen 1999 (ST), Saltelli 2002 (S2), on A, B and AB_i
    /// (BA_i for S2 only). Identical to SALib to 1e-12.
    Salib,
    /// Jansen 1999's difference estimators for S1, ST and closed S2, each the mean of the
    /// A-based and the B-based estimate (A with AB_i, B with BA_i): see `sobol::jansen`.
    Jansen,
    /// Azzini, Mara and Rosati 2021 for S1 and ST, each index with its own variance estimate
    /// from the same four runs; S2 from the same construction (see `sobol::azzini`). The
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
