//! A study's polynomial chaos settings: `analysis.method: "pce"`, `analysis.pce` and
//! `sampling.target_loo`; [`crate::chaos`] runs them.
//!
//! ```json
//! "sampling": { "base_samples": 256, "seed": 1, "target_loo": 0.01, "max_base_samples": 2048 },
//! "analysis": { "method": "pce",
//!               "pce": { "max_degree": 10, "q_norm": 0.75, "bootstrap": 100, "check_base_samples": 32 } }
//! ```
//!
//! With the expansion, `sampling.base_samples` is the number of runs: the first points of the
//! study's Sobol sequence. `target_loo` doubles them (the same sequence, extended) until every
//! output's corrected leave-one-out error is at most the target or `max_base_samples` is
//! reached. The check is an independent Saltelli design of `check_base_samples` base rows,
//! analysed by `analysis.estimator` with `analysis.bootstrap` resamples.

use serde::Serialize;
use serde_json::{Map, Value};

use super::json::Obj;
use super::StudyError;
use crate::analysis::pce::{PceOptions, MAX_DEGREE};
use crate::analysis::SobolOptions;
use crate::sampling::{SaltelliOptions, SamplerKind};

/// Base rows of the independent Saltelli check unless `analysis.pce.check_base_samples` says.
pub const DEFAULT_CHECK_BASE_SAMPLES: usize = 32;

/// Mixed into the study's seed for the check's scrambled sequence, so the check never shares
/// points with the expansion's sample (an unscrambled Saltelli design's A rows would be the
/// same Sobol points).
const CHECK_SEED_MIX: u64 = 0x9e37_79b9_7f4a_7c15;

/// The expansion's settings, checked by [`super`].
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ChaosSpec {
    /// Degree, truncation and bootstrap of the fit (confidence and seed from `analysis`).
    pub options: PceOptions,
    /// Base rows of the independent Saltelli check; 0: no check.
    pub check_base_samples: usize,
    /// Largest corrected leave-one-out error accepted for every output, if any.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub target_loo: Option<f64>,
    /// Largest number of runs: `base_samples` times a power of two (`base_samples` without a
    /// target).
    pub max_runs: usize,
}

impl ChaosSpec {
    /// The default settings (no target, no check) with the confidence and seed of `analysis`:
    /// what `flexsa analyze --given` fits to a study that names no method.
    pub fn defaults(analysis: &SobolOptions, runs: usize) -> ChaosSpec {
        ChaosSpec {
            options: PceOptions {
                confidence: analysis.confidence,
                seed: analysis.seed,
                ..PceOptions::default()
            },
            check_base_samples: 0,
            target_loo: None,
            max_runs: runs,
        }
    }

    /// The check's design options: scrambled, from a seed of its own.
    pub fn check_sampling(&self, sampling: &SaltelliOptions) -> SaltelliOptions {
        SaltelliOptions {
            base_samples: self.check_base_samples,
            second_order: sampling.second_order,
            sampler: SamplerKind::Sobol,
            scramble: true,
            skip_first: false,
            seed: sampling.seed ^ CHECK_SEED_MIX,
        }
    }

    /// Adds the settings to a study file's `sampling` and `analysis` objects.
    pub(crate) fn write_definition(
        &self,
        sampling: &mut Map<String, Value>,
        analysis: &mut Map<String, Value>,
    ) {
        if let Some(t) = self.target_loo {
            sampling.insert("target_loo".into(), t.into());
            sampling.insert("max_base_samples".into(), self.max_runs.into());
        }
        analysis.insert("method".into(), "pce".into());
        analysis.insert(
            "pce".into(),
            serde_json::json!({
                "max_degree": self.options.max_degree,
                "q_norm": self.options.q_norm,
                "bootstrap": self.options.bootstrap,
                "check_base_samples": self.check_base_samples,
            }),
        );
    }
}

/// `analysis.method` and `analysis.pce` (`analysis` given as `obj`), with `target_loo` and its
/// cap from `sampling`; `None` for the Saltelli estimators.
pub(super) fn parse(
    analysis: Option<&Obj>,
    target_loo: Option<(f64, usize)>,
    sampling: &SaltelliOptions,
    sobol: &SobolOptions,
) -> Result<Option<ChaosSpec>, StudyError> {
    let method = match analysis {
        Some(a) => a.str("method")?,
        None => None,
    };
    let pce = analysis.and_then(|a| a.get("pce"));
    match method {
        None | Some("saltelli") => {
            if pce.is_some() {
                return Err(StudyError::new(
                    "analysis.pce: only used with analysis.method \"pce\"; add it or remove analysis.pce",
                ));
            }
            if target_loo.is_some() {
                return Err(StudyError::new(
                    "sampling.target_loo: only used with analysis.method \"pce\"; for the Saltelli estimators use sampling.target_half_width",
                ));
            }
            return Ok(None);
        }
        Some("pce") => {}
        Some(other) => {
            return Err(StudyError::new(format!(
                "analysis.method: \"{other}\" is not a method; allowed: saltelli, pce"
            )))
        }
    }
    if sampling.sampler != SamplerKind::Sobol {
        return Err(StudyError::new(
            "sampling.sampler: analysis.method \"pce\" fits to points of the Sobol sequence; use \"sobol\" or remove it",
        ));
    }
    let defaults = PceOptions::default();
    let (mut options, mut check) = (
        PceOptions {
            confidence: sobol.confidence,
            seed: sobol.seed,
            ..defaults
        },
        DEFAULT_CHECK_BASE_SAMPLES,
    );
    if let Some(value) = pce {
        let obj = Obj::new(
            value,
            "analysis.pce",
            &["max_degree", "q_norm", "bootstrap", "check_base_samples"],
        )?;
        options.max_degree = obj
            .usize_in("max_degree", 1, MAX_DEGREE)?
            .unwrap_or(options.max_degree);
        if let Some(q) = obj.f64("q_norm")? {
            if !(q > 0.0 && q <= 1.0) {
                return Err(StudyError::new(format!(
                    "analysis.pce.q_norm: {q} is not allowed: use a quasi-norm in (0, 1] (0.75 is usual; 1 keeps every term of the total degree)"
                )));
            }
            options.q_norm = q;
        }
        options.bootstrap = obj
            .usize_in("bootstrap", 2, 100_000)?
            .unwrap_or(options.bootstrap);
        if let Some(c) = obj.get("check_base_samples") {
            check = c
                .as_u64()
                .map(|v| v as usize)
                .filter(|v| *v == 0 || (2..=1 << 16).contains(v))
                .ok_or_else(|| {
                    StudyError::new(format!(
                        "analysis.pce.check_base_samples: {c} is not allowed: use 0 (no check) or a whole number of base rows from 2 to 65536 (32 is usual)"
                    ))
                })?;
        }
    }
    let (target_loo, max_runs) = match target_loo {
        Some((t, cap)) => (Some(t), cap),
        None => (None, sampling.base_samples),
    };
    Ok(Some(ChaosSpec {
        options,
        check_base_samples: check,
        target_loo,
        max_runs,
    }))
}
