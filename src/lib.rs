//! flexsa: Sobol global sensitivity analysis of a planar two-link arm with flexible links.
//!
//! Data flow, one module per stage: [`study`] definition -> [`sampling`] -> [`model`] evaluation
//! ([`batch`]) -> [`analysis`] -> [`report`]; [`pipeline`] runs them in order (then
//! [`optimization`], where the study asks for a design), [`store`] keeps
//! every finished evaluation so that runs resume and extend, [`shard`] splits a study's
//! evaluations across machines, [`files`] writes outputs safely, [`interrupt`] turns signals
//! into a clean stop, [`units`] converts what users write to SI, and [`exit`] is the table of
//! exit codes every error maps to.
//!
//! # Layers
//! Each layer imports only from the layers below it (and a module from the modules of its own
//! layer that it names here after itself); no two files import each other, directly or round
//! a cycle:
//! 1. the command line (`src/main.rs`, `src/cli/`);
//! 2. orchestration: [`sequential`] and [`shard`] over [`pipeline`], over [`optimization`] (the
//!    study's design question answered per mass budget, after the sampling or alone);
//!    [`sequential`] also over [`chaos`] (a study whose indices come from a polynomial chaos
//!    expansion), itself over [`pipeline`];
//! 3. [`report`] (which reads a [`store`] for the HTML report's figures) and [`store`];
//! 4. [`batch`] (a study's designs evaluated in parallel, the discretisation check);
//! 5. [`study`] (the definition and its design);
//! 6. [`model`], [`sampling`], [`analysis`] (which reads the sampling's layout) and [`optimize`]
//!    (constrained minimisation over a box, the problem apart from the solver);
//! 7. [`units`], [`files`], [`interrupt`], [`timestamp`], [`exit`].
//!
//! A value type lives in the lowest layer that uses it: the sequential settings in
//! [`study::Sequential`], a sequential run's rounds in [`report::Round`], a shard in
//! [`sampling::Shard`].

pub mod analysis;
pub mod batch;
pub mod chaos;
pub mod exit;
pub mod files;
pub mod interrupt;
pub mod model;
pub mod optimization;
pub mod optimize;
pub mod pipeline;
pub mod report;
pub mod sampling;
pub mod sequential;
pub mod shard;
pub mod store;
pub mod study;
pub mod timestamp;
pub mod units;

/// Version of the model's numbers. **Bump it whenever a change to `src/model/` (or to how the
/// batch turns a design into outputs) changes any output for any design**: it is part of the
/// store's fingerprint ([`store::Fingerprint`]), so stores made by an older model are refused
/// instead of mixing old and new numbers in one report.
///
/// 2: issue 14 (one LDL^T solver for every drive, the node tangents' own sin/cos kernels:
/// rounding-level changes; the `integrator` setting).
/// 3: issue 14 (velocity Verlet's PI step-size controller: new steps, so new outputs, for every
/// `integrator=velocity_verlet` run).
/// 4: issue 25 (root stresses from the links' equilibrium, `ModalArm::root_stress`).
/// 5: issue 25 (prescribed-drive links that curl past `CURL_REFINEMENT_REACH` run again with one
/// more function per link, `ArmParams::curl_refinement`).
/// 6: issue 26 (the `first_frequency` output: every arm store gains its column).
/// 7: issue 29 (the assumed-modes weight with the links' foreshortening; a rest whose Newton
/// correction is below rounding is at rest: new outputs for assumed-modes runs under gravity).
pub const MODEL_VERSION: u32 = 7;
