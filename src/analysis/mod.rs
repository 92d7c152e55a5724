//! Analysis of model outputs.

pub mod sobol;

pub use self::sobol::{
    analyze, analyze_many, AnalysisError, Checks, Estimate, SobolIndices, SobolOptions,
};
