//! Factors, their distributions, and the map from the unit interval to physical values.

use super::SamplingError;
use statrs::distribution::{ContinuousCDF, LogNormal, Normal, Triangular};

/// Probability distribution of one factor. Values are drawn by the inverse CDF of a point of the
/// unit cube, so a Sobol point keeps its low-discrepancy structure in physical space.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum Distribution {
    /// Uniform on `[min, max)`; mapped exactly as SALib does, `u * (max - min) + min`.
    Uniform { min: f64, max: f64 },
    /// Normal with mean `mean` and standard deviation `sd`.
    Normal { mean: f64, sd: f64 },
    /// Log-normal: `ln X` is normal with mean `mu` and standard deviation `sigma`.
    LogNormal { mu: f64, sigma: f64 },
    /// Triangular on `[min, max]` with its peak at `mode`.
    Triangular { min: f64, mode: f64, max: f64 },
    /// Log-uniform on `[min, max)`, 0 < min: ln X uniform, `min (max / min)^u` (a quantity known
    /// to its order of magnitude, such as a gear's stiffness).
    LogUniform { min: f64, max: f64 },
    /// Normal(`mean`, `sd`) restricted to `[min, max]`.
    TruncatedNormal {
        mean: f64,
        sd: f64,
        min: f64,
        max: f64,
    },
}

/// A named factor of the study.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Factor {
    pub name: String,
    pub distribution: Distribution,
}

impl Factor {
    /// A factor uniform on `[min, max)`, the default distribution.
    pub fn uniform(name: &str, min: f64, max: f64) -> Factor {
        Factor {
            name: name.to_string(),
            distribution: Distribution::Uniform { min, max },
        }
    }
}

/// Smallest probability handed to an unbounded inverse CDF: half the cell width of a 32-bit
/// Sobol point, so that the all-zero point (when not skipped) maps to a finite value.
const UNBOUNDED_P_MIN: f64 = 1.0 / 8_589_934_592.0; // 2^-33

/// Inverse CDF of one validated factor, with the statrs objects built once.
#[derive(Clone, Debug)]
pub(crate) enum Quantile {
    Uniform {
        min: f64,
        width: f64,
    },
    Normal(Normal),
    LogNormal(LogNormal),
    Triangular(Triangular),
    LogUniform {
        ln_min: f64,
        ln_width: f64,
    },
    /// Truncated standard normal on `[lo, hi]` (standardised bounds), mirrored into the lower
    /// tail when `lo > 0` so that `Phi(lo)` keeps its precision.
    TruncatedNormal {
        mean: f64,
        sd: f64,
        mirrored: bool,
        cdf_lo: f64,
        cdf_span: f64,
    },
}

fn std_normal() -> Normal {
    Normal::new(0.0, 1.0).expect("unit normal is valid")
}

impl Quantile {
    /// Physical value at probability `u` in `[0, 1)`.
    pub(crate) fn value(&self, u: f64) -> f64 {
        let open = u.clamp(UNBOUNDED_P_MIN, 1.0 - UNBOUNDED_P_MIN);
        match self {
            Quantile::Uniform { min, width } => u * width + min,
            Quantile::Normal(d) => d.inverse_cdf(open),
            Quantile::LogNormal(d) => d.inverse_cdf(open),
            Quantile::Triangular(d) => d.inverse_cdf(u),
            Quantile::LogUniform { ln_min, ln_width } => (ln_min + u * ln_width).exp(),
            Quantile::TruncatedNormal {
                mean,
                sd,
                mirrored,
                cdf_lo,
                cdf_span,
            } => {
                let p = if *mirrored { 1.0 - u } else { u };
                let z =
                    std_normal().inverse_cdf((cdf_lo + p * cdf_span).clamp(f64::MIN_POSITIVE, 1.0));
                let z = if *mirrored { -z } else { z };
                mean + sd * z
            }
        }
    }
}

impl Quantile {
    /// Probability of a value at most `x` (the CDF; the inverse of [`Quantile::value`]).
    pub(crate) fn probability(&self, x: f64) -> f64 {
        match self {
            Quantile::Uniform { min, width } => ((x - min) / width).clamp(0.0, 1.0),
            Quantile::Normal(d) => d.cdf(x),
            Quantile::LogNormal(d) => d.cdf(x),
            Quantile::Triangular(d) => d.cdf(x),
            Quantile::LogUniform { ln_min, ln_width } => {
                ((x.ln() - ln_min) / ln_width).clamp(0.0, 1.0)
            }
            Quantile::TruncatedNormal {
                mean,
                sd,
                mirrored,
                cdf_lo,
                cdf_span,
            } => {
                let z = (x - mean) / sd;
                let z = if *mirrored { -z } else { z };
                let p = ((std_normal().cdf(z) - cdf_lo) / cdf_span).clamp(0.0, 1.0);
                if *mirrored {
                    1.0 - p
                } else {
                    p
                }
            }
        }
    }
}

fn invalid(name: &str, message: String) -> SamplingError {
    SamplingError::InvalidFactor {
        factor: name.to_string(),
        message,
    }
}

fn finite(name: &str, pairs: &[(&str, f64)]) -> Result<(), SamplingError> {
    for (field, v) in pairs {
        if !v.is_finite() {
            return Err(invalid(
                name,
                format!("{field} = {v}; it must be a finite number"),
            ));
        }
    }
    Ok(())
}

fn ordered(name: &str, min: f64, max: f64) -> Result<(), SamplingError> {
    if min >= max {
        return Err(invalid(
            name,
            format!("min = {min} must be less than max = {max}"),
        ));
    }
    Ok(())
}

fn positive(name: &str, field: &str, v: f64) -> Result<(), SamplingError> {
    if v <= 0.0 {
        return Err(invalid(
            name,
            format!("{field} = {v} must be greater than 0"),
        ));
    }
    Ok(())
}

/// A distribution as a study file names it, values in SI: `uniform 0.2 to 1.4`.
impl std::fmt::Display for Distribution {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match *self {
            Distribution::Uniform { min, max } => write!(f, "uniform {min} to {max}"),
            Distribution::Normal { mean, sd } => write!(f, "normal, mean {mean}, sd {sd}"),
            Distribution::LogNormal { mu, sigma } => {
                write!(f, "lognormal, ln-mean {mu}, ln-sd {sigma}")
            }
            Distribution::Triangular { min, mode, max } => {
                write!(f, "triangular {min} to {max}, mode {mode}")
            }
            Distribution::LogUniform { min, max } => write!(f, "log-uniform {min} to {max}"),
            Distribution::TruncatedNormal { mean, sd, min, max } => {
                write!(
                    f,
                    "truncated normal, mean {mean}, sd {sd}, on {min} to {max}"
                )
            }
        }
    }
}

impl Distribution {
    /// `(min, max)` of a bounded distribution; `None` for the normal and log-normal, which
    /// reach every (positive) value.
    pub fn bounds(&self) -> Option<(f64, f64)> {
        match *self {
            Distribution::Uniform { min, max }
            | Distribution::Triangular { min, max, .. }
            | Distribution::LogUniform { min, max }
            | Distribution::TruncatedNormal { min, max, .. } => Some((min, max)),
            Distribution::Normal { .. } | Distribution::LogNormal { .. } => None,
        }
    }

    fn quantile(&self, name: &str) -> Result<Quantile, SamplingError> {
        let err = |e: &dyn std::fmt::Display| invalid(name, format!("rejected by statrs: {e}"));
        match *self {
            Distribution::Uniform { min, max } => {
                finite(name, &[("min", min), ("max", max)])?;
                ordered(name, min, max)?;
                Ok(Quantile::Uniform {
                    min,
                    width: max - min,
                })
            }
            Distribution::Normal { mean, sd } => {
                finite(name, &[("mean", mean), ("sd", sd)])?;
                positive(name, "sd", sd)?;
                Ok(Quantile::Normal(
                    Normal::new(mean, sd).map_err(|e| err(&e))?,
                ))
            }
            Distribution::LogNormal { mu, sigma } => {
                finite(name, &[("mu", mu), ("sigma", sigma)])?;
                positive(name, "sigma", sigma)?;
                Ok(Quantile::LogNormal(
                    LogNormal::new(mu, sigma).map_err(|e| err(&e))?,
                ))
            }
            Distribution::Triangular { min, mode, max } => {
                finite(name, &[("min", min), ("mode", mode), ("max", max)])?;
                ordered(name, min, max)?;
                if !(min..=max).contains(&mode) {
                    return Err(invalid(
                        name,
                        format!("mode = {mode} must lie in [min, max] = [{min}, {max}]"),
                    ));
                }
                Ok(Quantile::Triangular(
                    Triangular::new(min, max, mode).map_err(|e| err(&e))?,
                ))
            }
            Distribution::LogUniform { min, max } => {
                finite(name, &[("min", min), ("max", max)])?;
                positive(name, "min", min)?;
                ordered(name, min, max)?;
                Ok(Quantile::LogUniform {
                    ln_min: min.ln(),
                    ln_width: (max / min).ln(),
                })
            }
            Distribution::TruncatedNormal { mean, sd, min, max } => {
                finite(
                    name,
                    &[("mean", mean), ("sd", sd), ("min", min), ("max", max)],
                )?;
                positive(name, "sd", sd)?;
                ordered(name, min, max)?;
                let (lo, hi) = ((min - mean) / sd, (max - mean) / sd);
                let mirrored = lo > 0.0;
                let (lo, hi) = if mirrored { (-hi, -lo) } else { (lo, hi) };
                let phi = std_normal();
                let (cdf_lo, cdf_hi) = (phi.cdf(lo), phi.cdf(hi));
                if cdf_hi - cdf_lo <= 0.0 {
                    return Err(invalid(
                        name,
                        format!("[min, max] = [{min}, {max}] lies too far in the tail of Normal({mean}, {sd}) to carry probability"),
                    ));
                }
                Ok(Quantile::TruncatedNormal {
                    mean,
                    sd,
                    mirrored,
                    cdf_lo,
                    cdf_span: cdf_hi - cdf_lo,
                })
            }
        }
    }
}

/// A validated list of factors: names unique and non-empty, parameters finite and in range.
#[derive(Clone, Debug)]
pub struct FactorSpace {
    factors: Vec<Factor>,
    quantiles: Vec<Quantile>,
}

impl FactorSpace {
    /// Validates the factors; the error names the first offending factor and field.
    pub fn new(factors: Vec<Factor>) -> Result<FactorSpace, SamplingError> {
        if factors.is_empty() {
            return Err(SamplingError::NoFactors);
        }
        let mut quantiles = Vec::with_capacity(factors.len());
        for (i, f) in factors.iter().enumerate() {
            if f.name.trim().is_empty() {
                return Err(invalid(
                    &format!("#{}", i + 1),
                    "the name is empty".to_string(),
                ));
            }
            if factors[..i].iter().any(|g| g.name == f.name) {
                return Err(SamplingError::DuplicateName(f.name.clone()));
            }
            quantiles.push(f.distribution.quantile(&f.name)?);
        }
        Ok(FactorSpace { factors, quantiles })
    }

    /// Number of factors `D`.
    pub fn dim(&self) -> usize {
        self.factors.len()
    }

    /// Factor names in factor order.
    pub fn names(&self) -> Vec<&str> {
        self.factors.iter().map(|f| f.name.as_str()).collect()
    }

    pub fn factors(&self) -> &[Factor] {
        &self.factors
    }

    /// Physical value of factor `i` at probability `u` in `[0, 1)` (inverse CDF). Unbounded
    /// distributions see `u` clamped to `[2^-33, 1 - 2^-33]` so values stay finite. Panics if
    /// `i >= dim()`, like slice indexing.
    pub fn value(&self, i: usize, u: f64) -> f64 {
        self.quantiles[i].value(u)
    }

    /// Probability that factor `i` is at most `x` (its CDF, the inverse of [`Self::value`]).
    pub fn probability(&self, i: usize, x: f64) -> f64 {
        self.quantiles[i].probability(x)
    }
}
