//! flexsa: Sobol global sensitivity analysis of a planar two-link arm with flexible links.
//!
//! Data flow, one module per stage: [`study`] definition -> [`sampling`] -> [`model`] evaluation
//! ([`batch`]) -> [`analysis`] -> [`report`]; [`pipeline`] runs them in order, and [`units`]
//! converts what users write to SI.

pub mod analysis;
pub mod batch;
pub mod model;
pub mod pipeline;
pub mod report;
pub mod sampling;
pub mod study;
pub mod units;
