//! The discretisation check of an arm study (`report.model_check`): a fixed, seeded subsample of
//! the study's designs is simulated again at a refined setting (more shape functions per link, a
//! tighter tolerance) and each output's relative change is summarised. A study set up on another
//! drive, manoeuvre or range learns from it whether its discretisation is fine enough there: the
//! shipped settings are checked against a peer code only where tests/model_peer.rs says.

use rand::rngs::StdRng;
use rand::SeedableRng;
use rayon::prelude::*;
use serde::Serialize;

use crate::model::{simulate, ArmOutputs, ArmParams, OutputField};
use crate::study::{ModelCheckSpec, Study};

use super::evaluator::StudyEvaluator;

/// The outputs compared, in column order: every output of the study's groups (the rigid
/// arm's, and those elastic joints, gravity and a wall add) but the design's properties (mass,
/// first frequency), which no discretisation of the run changes. Empty for analytic models.
pub fn checked_outputs(study: &Study) -> Vec<&'static OutputField> {
    study
        .model
        .output_groups()
        .map(|groups| groups.fields().filter(|f| !f.of_design).collect())
        .unwrap_or_default()
}

/// A simulation's `fields`.
fn values(o: &ArmOutputs, fields: &[&OutputField]) -> Vec<f64> {
    fields.iter().map(|f| f.read(o)).collect()
}

/// The report's `model_check` section.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct ModelCheck {
    /// The check's settings (designs rerun, threshold, refined modes and rtol).
    pub settings: ModelCheckSpec,
    /// Designs compared (of the subsample, those whose study run and refined run both finished).
    pub compared: usize,
    /// Designs of the subsample whose refined run failed (each named in `warnings`).
    pub refined_failed: usize,
    /// Per output: the largest and median relative change |refined - study| / |refined| and the
    /// design index (canonical order) of the largest.
    pub outputs: serde_json::Map<String, serde_json::Value>,
    pub warnings: Vec<String>,
}

/// The subsample: `count` distinct design indices of `0..evaluations`, drawn with a generator
/// seeded by the study's seed (the same designs on every run, thread count and shard split),
/// in ascending order.
pub fn subsample(study: &Study, evaluations: usize, count: usize) -> Vec<usize> {
    // A fixed offset keeps the subsample's stream apart from the sampler's.
    let mut rng = StdRng::seed_from_u64(study.sampling.seed ^ 0x6d6f_6465_6c5f_6368);
    let mut picked =
        rand::seq::index::sample(&mut rng, evaluations, count.min(evaluations)).into_vec();
    picked.sort_unstable();
    picked
}

/// The refined parameters of a design: the check's modes and rtol, or the design's own where
/// a factor made those finer. The modes are fixed, so every refined run has the count the report
/// states (no `ArmParams::curl_refinement` on top).
pub fn refined(params: &ArmParams, spec: &ModelCheckSpec) -> ArmParams {
    let mut p = params.clone();
    p.modes = spec.modes.max(params.modes);
    p.modes_given = true;
    p.rtol = spec.rtol.min(params.rtol);
    p
}

/// Runs the check on `designs` (canonical indices with their points). `study_values(k, point)`
/// gives design k's outputs at the study's own setting ([`checked_outputs`] order; None where
/// that run failed): the batch's columns after a run, a fresh simulation in `validate`.
pub fn check(
    study: &Study,
    spec: &ModelCheckSpec,
    evaluator: &StudyEvaluator,
    designs: &[(usize, Vec<f64>)],
    study_values: &(dyn Fn(usize, &[f64]) -> Option<Vec<f64>> + Sync),
) -> ModelCheck {
    let fields = checked_outputs(study);
    // Per design: Ok(changes) or Err(message of a failed refined run); None if skipped.
    let runs: Vec<Option<Result<Vec<f64>, String>>> = designs
        .par_iter()
        .with_max_len(1)
        .map(|(k, point)| {
            let base = study_values(*k, point)?;
            let params = match evaluator.arm_params(point)? {
                Ok(p) => p,
                Err(_) => return None,
            };
            Some(match simulate(&refined(&params, spec)) {
                Ok(o) => {
                    let fine = values(&o, &fields);
                    Ok(base
                        .iter()
                        .zip(&fine)
                        .map(|(&coarse, &fine)| relative_change(coarse, fine))
                        .collect())
                }
                Err(e) => Err(format!("design {k}: the refined run failed: {e}")),
            })
        })
        .collect();
    let mut changes: Vec<Vec<(f64, usize)>> = vec![Vec::new(); fields.len()];
    let mut warnings = Vec::new();
    let mut refined_failed = 0;
    for ((k, _), run) in designs.iter().zip(&runs) {
        match run {
            Some(Ok(c)) => {
                for (j, change) in c.iter().enumerate() {
                    changes[j].push((*change, *k));
                }
            }
            Some(Err(message)) => {
                refined_failed += 1;
                warnings.push(format!("model_check: {message}"));
            }
            None => {}
        }
    }
    let compared = changes.first().map_or(0, Vec::len);
    let mut outputs = serde_json::Map::new();
    for (name, mut c) in fields.iter().map(|f| f.name).zip(changes) {
        if c.is_empty() {
            continue;
        }
        c.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let (largest, worst) = *c.last().unwrap();
        let median = if c.len() % 2 == 1 {
            c[c.len() / 2].0
        } else {
            0.5 * (c[c.len() / 2 - 1].0 + c[c.len() / 2].0)
        };
        let is_study_output = study.outputs.iter().any(|o| o.name == name);
        if largest > spec.threshold && (is_study_output || name.starts_with("peak_stress")) {
            warnings.push(format!(
                "model_check: {name} changes by up to {:.2} % (median {:.2} %, design {worst}) when {compared} designs are rerun with {} functions per link at rtol {:e}: above the {} % threshold, so the study's discretisation (modes, rtol) is too coarse for {name} on these designs; raise `modes` or lower `rtol`",
                100.0 * largest,
                100.0 * median,
                spec.modes,
                spec.rtol,
                100.0 * spec.threshold
            ));
        }
        outputs.insert(
            name.to_string(),
            serde_json::json!({
                "max_change": largest,
                "median_change": median,
                "max_design": worst,
            }),
        );
    }
    ModelCheck {
        settings: *spec,
        compared,
        refined_failed,
        outputs,
        warnings,
    }
}

impl ModelCheck {
    /// One line for the check and one per output and warning, for the terminal.
    pub fn describe(&self) -> Vec<String> {
        let s = &self.settings;
        let mut lines = vec![format!(
            "model check: {} designs rerun with {} functions per link at rtol {:e} ({} compared, {} refined runs failed; warning above {} %):",
            s.designs,
            s.modes,
            s.rtol,
            self.compared,
            self.refined_failed,
            100.0 * s.threshold
        )];
        for (name, v) in &self.outputs {
            lines.push(format!(
                "  {name:<18} largest change {:.3} %, median {:.3} %",
                100.0 * v["max_change"].as_f64().unwrap_or(f64::NAN),
                100.0 * v["median_change"].as_f64().unwrap_or(f64::NAN)
            ));
        }
        lines.extend(self.warnings.iter().map(|w| format!("warning: {w}")));
        lines
    }
}

/// |fine - coarse| / |fine|; 0 when both are 0 (a joint that never moves), 1 when only the
/// refined value is 0.
fn relative_change(coarse: f64, fine: f64) -> f64 {
    if coarse == fine {
        0.0
    } else if fine == 0.0 {
        1.0
    } else {
        ((coarse - fine) / fine).abs()
    }
}

/// A design's study-setting outputs from a fresh simulation (`validate`, before a run), in
/// [`checked_outputs`] order.
pub fn simulated(study: &Study, evaluator: &StudyEvaluator, point: &[f64]) -> Option<Vec<f64>> {
    let params = evaluator.arm_params(point)?.ok()?;
    let fields = checked_outputs(study);
    simulate(&params).ok().map(|o| values(&o, &fields))
}
