//! flexsa: Sobol global sensitivity analysis of a planar two-link arm with flexible links.
//!
//! Data flow, one module per stage: [`study`] definition -> [`sampling`] -> [`model`] evaluation
//! ([`batch`]) -> [`analysis`] -> [`report`].

pub mod analysis;
