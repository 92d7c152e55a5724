//! flexsa: Sobol global sensitivity analysis of a planar two-link arm with flexible links.
//!
//! Data flow, one module per stage: [`study`] definition -> [`sampling`] -> [`model`] evaluation
//! ([`batch`]) -> [`analysis`] -> [`report`]; [`pipeline`] runs them in order.

pub mod analysis;
pub mod batch;
pub mod model;
pub mod pipeline;
pub mod report;
pub mod sampling;
pub mod study;
