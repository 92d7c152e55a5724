//! The JSON report: stable keys, SI units, deterministic for a given study and seed (apart
//! from `run` and `provenance`, which say how and when it was made). docs/report.md
//! documents every key.

pub mod chaos;
pub mod compare;
pub mod convergence;
pub mod history;
pub mod html;
pub mod optimization;
mod rounds;

pub use rounds::{Round, Stop};

use serde::Serialize;
use serde_json::{Map, Value};

use crate::analysis::noise_floor::{noise_floor, NoiseFloor};
use crate::analysis::ratio::RatioAnalysis;
use crate::analysis::{Estimate, Estimator, SobolIndices};
use crate::sampling::SamplerKind;
use crate::study::{Scale, Study};

#[derive(Clone, Debug, Serialize)]
pub struct Report {
    pub study: StudySection,
    pub factors: Vec<String>,
    pub sampling: SamplingSection,
    pub outputs: Map<String, Value>,
    pub flags: FlagsSection,
    pub failures: FailuresSection,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ratio: Option<RatioSection>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tradeoffs: Option<Map<String, Value>>,
    /// Per output, the indices at N/8, N/4, N/2 and N ([`convergence`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub convergence: Option<Map<String, Value>>,
    /// The discretisation check (`report.model_check`, [`crate::batch::model_check`]); arm
    /// studies run by `flexsa run` only.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub model_check: Option<crate::batch::model_check::ModelCheck>,
    /// The answer to the study's `optimize` question ([`crate::optimization`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub optimization: Option<optimization::OptimizationSection>,
    pub run: RunSection,
    pub provenance: ProvenanceSection,
}

#[derive(Clone, Debug, Serialize)]
pub struct StudySection {
    pub name: String,
    /// The resolved study as a study file, SI throughout; it passes `flexsa validate` and
    /// runs the same designs.
    pub definition: Value,
}

#[derive(Clone, Debug, Serialize)]
pub struct SamplingSection {
    pub base_samples: usize,
    pub second_order: bool,
    pub evaluations: usize,
    /// Designs whose evaluation failed (listed under `failures`).
    pub failed: usize,
    pub seed: u64,
    pub sampler: SamplerKind,
    pub scramble: bool,
    pub warnings: Vec<String>,
    /// Sequential sampling only: each round's N, widest half-width and time.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rounds: Option<Vec<Round>>,
    /// Sequential sampling only: why the rounds stopped.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stop: Option<Stop>,
}

/// One output's indices and statistics.
#[derive(Clone, Debug, Serialize)]
pub struct OutputSection {
    /// SI unit of the raw output.
    pub unit: String,
    /// Scale the indices, mean and std refer to: "linear" or "log10".
    pub scale: Scale,
    /// What gave the indices: "saltelli" (`analysis.estimator`) or "pce" (`expansion`).
    pub method: &'static str,
    /// The Saltelli estimator of the indices (`analysis.estimator`); absent for "pce".
    #[serde(skip_serializing_if = "Option::is_none")]
    pub estimator: Option<Estimator>,
    /// With "pce": the expansion behind the indices.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub expansion: Option<chaos::ExpansionSection>,
    /// With "pce": the independent Saltelli check (`analysis.pce.check_base_samples`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub check: Option<chaos::CheckSection>,
    pub mean: f64,
    pub std: f64,
    /// Base rows dropped because one of their evaluations failed (or was non-positive on a log
    /// scale); with "pce", runs.
    pub failed_base_rows: usize,
    pub used_base_rows: usize,
    pub first_order: Map<String, Value>,
    pub total_order: Map<String, Value>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub second_order: Option<Map<String, Value>>,
    /// Spearman rank correlation of each factor with the output over the A and B rows: the
    /// sign says in which direction the factor moves the output.
    pub rank_correlation: Map<String, Value>,
    pub checks: Value,
    /// With `analysis.dummy`: the dummy factor's noise floor and the indices under it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub noise_floor: Option<NoiseFloor>,
}

#[derive(Clone, Debug, Serialize)]
pub struct FlagsSection {
    /// Designs whose md exceeds 5% of L1 + L2, outside small-deflection theory; `null` when
    /// not assessed (`analyze` of a file without md).
    pub outside_small_deflection: Option<usize>,
    /// Same, as a fraction of the evaluated designs.
    pub fraction: Option<f64>,
    /// Per output: flagged designs among those the output's analysis used.
    pub by_output: Map<String, Value>,
    /// Designs whose peak root stress exceeds the yield strength (`yield_strength`); `null`
    /// when not assessed.
    pub above_yield: Option<CountSection>,
}

/// A count of designs and its fraction of the evaluated ones.
#[derive(Clone, Debug, Serialize)]
pub struct CountSection {
    pub count: usize,
    pub fraction: f64,
}

#[derive(Clone, Debug, Serialize)]
pub struct FailuresSection {
    pub count: usize,
    /// The first failures in design order, each with its design and error.
    pub listed: Vec<Value>,
}

#[derive(Clone, Debug, Serialize)]
pub struct RatioSection {
    pub definition: &'static str,
    /// Sampled range of R in 1/cm^2 and 1/m^2.
    pub range_per_cm2: [f64; 2],
    pub range_per_m2: [f64; 2],
    pub outputs: Map<String, Value>,
}

/// How this report was made: changes from run to run of the same study and seed.
#[derive(Clone, Debug, Serialize)]
pub struct RunSection {
    pub engine_version: &'static str,
    pub threads: usize,
    pub wall_s: f64,
    /// Of `wall_s`, the time the batch of simulations took (the rest: store, analysis, report).
    pub simulation_s: f64,
    /// Evaluations computed by this run, per second of its wall time.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub evaluations_per_s: Option<f64>,
    /// Evaluations this run computed.
    pub evaluations_computed: usize,
    /// Evaluations taken from the store (computed by earlier runs).
    pub evaluations_reused: usize,
    /// Stored evaluations found damaged (checksum mismatch) and computed again: their base
    /// row and block. Absent when there were none.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub damaged_recomputed: Vec<String>,
    /// The store used, if any.
    pub store: Option<String>,
}

impl Default for RunSection {
    fn default() -> Self {
        RunSection {
            engine_version: env!("CARGO_PKG_VERSION"),
            threads: 0,
            wall_s: 0.0,
            simulation_s: 0.0,
            evaluations_per_s: None,
            evaluations_computed: 0,
            evaluations_reused: 0,
            damaged_recomputed: Vec::new(),
            store: None,
        }
    }
}

/// Where the report comes from: enough to reproduce it. Like `run`, left out of
/// determinism comparisons.
#[derive(Clone, Debug, Default, Serialize)]
pub struct ProvenanceSection {
    /// The study's store key ([`crate::store::Fingerprint`]).
    pub fingerprint: String,
    /// The full command line, one argument per element.
    pub command_line: Vec<String>,
    pub engine_version: &'static str,
    /// [`crate::MODEL_VERSION`].
    pub model_version: u32,
    /// The git commit the binary was built from, when the build knew it.
    pub git_revision: Option<&'static str>,
    /// When the report was made, UTC, RFC 3339.
    pub timestamp: String,
}

impl ProvenanceSection {
    pub fn new(fingerprint: &crate::store::Fingerprint, command_line: Vec<String>) -> Self {
        ProvenanceSection {
            fingerprint: fingerprint.hash.clone(),
            command_line,
            engine_version: env!("CARGO_PKG_VERSION"),
            model_version: crate::MODEL_VERSION,
            git_revision: option_env!("FLEXSA_GIT_REVISION").filter(|r| !r.is_empty()),
            timestamp: crate::timestamp::timestamp_utc(),
        }
    }
}

/// The {value, ci_low, ci_high, half_width} record of one index.
pub fn estimate_value(e: &Estimate) -> Value {
    serde_json::json!({
        "value": e.value,
        "ci_low": e.ci_low,
        "ci_high": e.ci_high,
        "half_width": e.half_width,
    })
}

/// The first-, total- and (when present) second-order indices as JSON maps keyed by factor
/// name (`"A:B"` for a pair).
pub fn index_maps(
    names: &[&str],
    indices: &SobolIndices,
) -> (
    Map<String, Value>,
    Map<String, Value>,
    Option<Map<String, Value>>,
) {
    let by_factor = |est: &[Estimate]| -> Map<String, Value> {
        names
            .iter()
            .zip(est)
            .map(|(n, e)| (n.to_string(), estimate_value(e)))
            .collect()
    };
    let second_order = indices.second_order.as_ref().map(|pairs| {
        pairs
            .iter()
            .map(|(i, j, e)| (format!("{}:{}", names[*i], names[*j]), estimate_value(e)))
            .collect()
    });
    (
        by_factor(&indices.first_order),
        by_factor(&indices.total_order),
        second_order,
    )
}

impl OutputSection {
    pub fn new(
        study: &Study,
        output: usize,
        indices: &SobolIndices,
        rank_correlation: &[f64],
    ) -> OutputSection {
        let spec = &study.outputs[output];
        let names = study.factor_names();
        let (first_order, total_order, second_order) = index_maps(&names, indices);
        OutputSection {
            unit: spec.unit.to_string(),
            scale: spec.scale,
            method: "saltelli",
            estimator: Some(study.analysis.estimator),
            expansion: None,
            check: None,
            mean: indices.mean,
            std: indices.std,
            failed_base_rows: indices.failed,
            used_base_rows: indices.used_base_rows,
            first_order,
            total_order,
            second_order,
            rank_correlation: names
                .iter()
                .zip(rank_correlation)
                .map(|(n, r)| (n.to_string(), Value::from(*r)))
                .collect(),
            checks: serde_json::to_value(&indices.checks).expect("checks serialise"),
            noise_floor: study
                .dummy
                .then(|| noise_floor(indices, &names, names.len() - 1)),
        }
    }
}

impl RatioSection {
    pub fn new(r_per_m2: &[f64], analyses: Vec<RatioAnalysis>) -> RatioSection {
        let (lo, hi) = r_per_m2
            .iter()
            .filter(|r| r.is_finite())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), r| {
                (lo.min(*r), hi.max(*r))
            });
        RatioSection {
            definition: "R = L1 L2 / (T1 T2 W1 W2); 1/cm^2 = 1e-4 1/m^2",
            range_per_cm2: [lo * 1e-4, hi * 1e-4],
            range_per_m2: [lo, hi],
            outputs: analyses
                .into_iter()
                .map(|a| {
                    (
                        a.output.clone(),
                        serde_json::to_value(&a).expect("ratio analysis serialises"),
                    )
                })
                .collect(),
        }
    }
}

impl Report {
    /// Serialises the report as pretty JSON with a trailing newline.
    pub fn to_json(&self) -> String {
        let mut s = serde_json::to_string_pretty(self).expect("a report always serialises");
        s.push('\n');
        s
    }
}
