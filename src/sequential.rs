//! Sampling until the intervals are tight enough (`sampling.target_half_width`).
//!
//! A round runs the study at `N` base rows through the store, then `N` doubles: the design of
//! `N` base rows is the first `N` rows of the design of `2N` (one Sobol sequence, its scramble
//! keyed by the seed alone; the store's fingerprint leaves `base_samples` out for that reason),
//! so each round computes only its new rows and reuses every earlier evaluation. Without
//! `--store` the rounds share a temporary store, deleted at the end.
//!
//! It stops when every requested index (S1, ST and, with a second-order design, S2 of every
//! output; the dummy factor's own indices excepted) has a half-width at most the target or is
//! resolved as negligible (its whole interval below the noise floor, see [`resolution_floor`]), when
//! doubling would pass `max_base_samples`, or when the next round would pass `max_wall_s`
//! (estimated from this round's time per evaluation). The report's `sampling.rounds` lists each
//! round; `sampling.stop` says why it stopped and which indices are still too wide.

use std::time::Instant;

use serde_json::Value;

use crate::pipeline::{run_with, RunError, RunOptions, StoreTarget};
use crate::report::{Report, Round, Stop};
use crate::study::{Study, DUMMY_FACTOR};

/// The resolution floor of one output and order: the target half-width, raised to the dummy
/// factor's upper bound for that order when `analysis.dummy` is set. An index whose whole
/// interval lies below it is known, at the report's confidence, to be smaller than what the
/// study asks to resolve, so its width does not matter.
pub fn resolution_floor(target: f64, dummy_upper: Option<f64>) -> f64 {
    dummy_upper.map_or(target, |d| d.max(target))
}

/// Runs `study` round by round (or once, without `sampling.target_half_width`).
pub fn run(study: &Study, opts: &RunOptions) -> Result<Report, RunError> {
    if study.chaos.is_some() {
        return crate::chaos::run(study, opts);
    }
    let Some(seq) = &study.sequential else {
        return run_with(study, opts);
    };
    let start = Instant::now();
    let temporary = match &opts.store {
        Some(_) => None,
        None => Some(tempfile::tempdir().map_err(|e| {
            RunError::Runtime(format!(
                "cannot create a temporary store for the sequential rounds: {e}; give --store"
            ))
        })?),
    };
    let mut target = match (&opts.store, &temporary) {
        (Some(t), _) => t.clone(),
        (None, Some(dir)) => StoreTarget {
            path: dir.path().join("rounds.flexsa.sqlite"),
            fresh: false,
        },
        (None, None) => unreachable!("a temporary store is made without --store"),
    };
    let mut rounds = Vec::new();
    let mut computed = 0;
    let mut n = study.sampling.base_samples;
    loop {
        let mut round_study = study.clone();
        round_study.sampling.base_samples = n;
        let began = Instant::now();
        let mut report = run_with(
            &round_study,
            &RunOptions {
                threads: opts.threads,
                store: Some(target.clone()),
                study_text: opts.study_text,
                command_line: opts.command_line.clone(),
                observer: opts.observer,
                stop: opts.stop,
            },
        )?;
        // Later rounds extend the store the first one (maybe fresh) started.
        target.fresh = false;
        let wall_s = began.elapsed().as_secs_f64();
        computed += report.run.evaluations_computed;
        let status = assess(&report, seq.target_half_width, study.dummy);
        rounds.push(Round {
            base_samples: n,
            evaluations: report.sampling.evaluations,
            evaluations_computed: report.run.evaluations_computed,
            widest_half_width: status.too_wide.first().map_or(0.0, |w| w.1),
            widest_index: status.too_wide.first().map(|w| w.0.clone()),
            too_wide: status.too_wide.len(),
            wall_s,
            overhead_s: (wall_s - report.run.simulation_s).max(0.0),
        });
        let elapsed = start.elapsed().as_secs_f64();
        // The next round computes as many new rows as this design has; time them at this
        // round's rate (no estimate when nothing was computed: the store had them).
        let per_eval = report.run.simulation_s / report.run.evaluations_computed.max(1) as f64;
        let next_s = per_eval * report.sampling.evaluations as f64
            + 2.0 * (wall_s - report.run.simulation_s).max(0.0);
        let stop = if status.too_wide.is_empty() {
            Some((
                "target_reached",
                format!(
                    "every requested index has a half-width at most {} at N = {n}",
                    seq.target_half_width
                ),
            ))
        } else if 2 * n > seq.max_base_samples {
            Some((
                "max_base_samples",
                format!(
                    "N = {n} is sampling.max_base_samples; {} indices are still wider than +/-{} (widest {}, +/-{:.3}): raise max_base_samples or accept the target is not met",
                    status.too_wide.len(),
                    seq.target_half_width,
                    status.too_wide[0].0,
                    status.too_wide[0].1
                ),
            ))
        } else {
            seq.max_wall_s
                .filter(|max| elapsed + next_s > *max)
                .map(|max| {
                    (
                        "max_wall_s",
                        format!(
                            "after {elapsed:.0} s the round at N = {} would take about {next_s:.0} s more, past sampling.max_wall_s = {max} s; {} indices are still wider than +/-{}",
                            2 * n,
                            status.too_wide.len(),
                            seq.target_half_width
                        ),
                    )
                })
        };
        if let Some((reason, message)) = stop {
            report.sampling.rounds = Some(rounds);
            report.sampling.stop = Some(Stop {
                reason,
                message,
                too_wide: status
                    .too_wide
                    .iter()
                    .map(|(name, h)| format!("{name} (+/-{h:.3})"))
                    .collect(),
                below_noise_floor: status.below_floor,
            });
            report.run.evaluations_computed = computed;
            report.run.evaluations_reused =
                report.sampling.evaluations - computed.min(report.sampling.evaluations);
            report.run.wall_s = start.elapsed().as_secs_f64();
            report.run.evaluations_per_s = Some(computed as f64 / report.run.wall_s);
            if temporary.is_some() {
                report.run.store = None;
            }
            return Ok(report);
        }
        n *= 2;
    }
}

/// The requested indices of a round's report, sorted into too wide (with half-widths, widest
/// first) and below the noise floor.
struct Status {
    too_wide: Vec<(String, f64)>,
    below_floor: Vec<String>,
}

fn assess(report: &Report, target: f64, dummy: bool) -> Status {
    let mut too_wide = Vec::new();
    let mut below_floor = Vec::new();
    let number = |v: &Value, key: &str| v.get(key).and_then(Value::as_f64).unwrap_or(f64::NAN);
    for (output, section) in &report.outputs {
        for (order, label) in [
            ("first_order", "S1"),
            ("total_order", "ST"),
            ("second_order", "S2"),
        ] {
            let Some(Value::Object(indices)) = section.get(order) else {
                continue;
            };
            let involves_dummy = |key: &str| dummy && key.split(':').any(|f| f == DUMMY_FACTOR);
            let dummy_upper = dummy.then(|| {
                indices
                    .iter()
                    .filter(|(k, _)| involves_dummy(k))
                    .map(|(_, e)| number(e, "ci_high"))
                    .fold(0.0f64, f64::max)
            });
            let floor = resolution_floor(target, dummy_upper);
            for (factor, e) in indices.iter().filter(|(k, _)| !involves_dummy(k)) {
                let name = format!("{output}: {label} of {}", factor.replace(':', " and "));
                let h = number(e, "half_width");
                if number(e, "ci_high") < floor {
                    if h > target {
                        below_floor.push(name);
                    }
                } else if !(h <= target) {
                    too_wide.push((name, h));
                }
            }
        }
    }
    too_wide.sort_by(|a, b| b.1.total_cmp(&a.1));
    Status {
        too_wide,
        below_floor,
    }
}
