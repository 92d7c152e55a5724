//! Analysis of evaluated designs: Sobol indices ([`sobol`]), and what the outputs say about the
//! design ([`ratio`], [`tradeoffs`]).

pub mod convergence;
pub mod correlation;
pub mod noise_floor;
pub mod ratio;
pub mod sobol;
pub mod tradeoffs;

pub use self::sobol::{
    analyze, analyze_each, analyze_many, analyze_named, AnalysisError, Checks, Estimate, Estimator,
    SobolIndices, SobolOptions,
};
