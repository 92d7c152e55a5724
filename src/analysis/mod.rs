//! Analysis of evaluated designs: what the outputs say about the design.

pub mod ratio;
pub mod tradeoffs;
