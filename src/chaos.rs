//! A study run as a sparse polynomial chaos expansion (`analysis.method: "pce"`, settings in
//! [`crate::study::chaos`], the mathematics in [`crate::analysis::pce`]): sample the first
//! `base_samples` points of the study's Sobol sequence, evaluate them, fit every output's
//! expansion, double the runs (the same sequence, extended) until every output's corrected
//! leave-one-out error meets `sampling.target_loo` or `max_base_samples` is reached, evaluate
//! the independent Saltelli check, and report.
//!
//! With a store, every simulation goes to its `designs` table (keyed by the design's values)
//! as it finishes, so a rerun replays them, a larger budget only adds the new points, and a
//! killed run resumes; [`analyze_given`] fits the same expansion to outputs computed elsewhere.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::Instant;

use rayon::prelude::*;
use serde_json::Map;

use crate::analysis::correlation::spearman;
use crate::analysis::pce::{self, PceIndices};
use crate::analysis::{analyze_each, AnalysisError, Estimate, SobolIndices};
use crate::batch::{
    evaluate_from, BatchOutcome, Checkpoint, DesignStatus, Evaluator, FailureKind, Observer,
    Observers, StudyEvaluator,
};
use crate::pipeline::{
    design_sections, model_check_of_batch, on_scale, open_store, with_threads, RunError, RunOptions,
};
use crate::report::chaos::{CheckSection, ExpansionSection};
use crate::report::{
    index_maps, OutputSection, ProvenanceSection, Report, RunSection, SamplingSection, StudySection,
};
use crate::sampling::{FactorSpace, SaltelliDesign};
use crate::store::memo::DesignMemo;
use crate::store::{DesignOutcome, Fingerprint, Store};
use crate::study::chaos::ChaosSpec;
use crate::study::Study;

/// Runs a study whose `analysis.method` is "pce" (as [`crate::pipeline::run_with`] runs a
/// Saltelli one): the same report, its indices from the expansion.
pub fn run(study: &Study, opts: &RunOptions) -> Result<Report, RunError> {
    let spec = study
        .chaos
        .as_ref()
        .expect("chaos::run is called for analysis.method \"pce\"");
    let start = Instant::now();
    let fingerprint = Fingerprint::of(study);
    let (result, threads) = with_threads(opts.threads, || -> Result<Report, RunError> {
        let evaluator = StudyEvaluator::new(study);
        let space = study.factor_space()?;
        let store = opts
            .store
            .as_ref()
            .map(|target| open_store(study, &evaluator, target, opts.study_text))
            .transpose()?;
        let stored_in = store.as_ref().map(|s| s.path().to_string());
        let runs = Runs::new(study.dim(), store)?;
        let interrupted = |completed: usize, total: usize| RunError::Interrupted {
            completed,
            total,
            during_analysis: false,
            stored_in: stored_in.clone(),
        };
        // Seconds of simulation (the batches' own time, not the fits between them).
        let mut simulation_s = 0.0;
        let mut n = study.sampling.base_samples;
        let (points, batch, fits) = loop {
            let points = study.chaos_sample(n)?;
            let batch = runs.evaluate(&evaluator, &points, opts.observer, opts.stop)?;
            simulation_s += batch.wall_s;
            if batch.interrupted {
                return Err(interrupted(batch.completed, n));
            }
            let fits = fit_outputs(study, &space, &points, &batch, &spec.options)?;
            let met = spec
                .target_loo
                .is_none_or(|t| fits.iter().all(|f| f.expansion.loo_error <= t));
            if met || n >= spec.max_runs {
                break (points, batch, fits);
            }
            n = (2 * n).min(spec.max_runs);
        };
        let check = match study.chaos_check_design()? {
            Some(design) => {
                let outcome =
                    runs.evaluate(&evaluator, design.points(), opts.observer, opts.stop)?;
                simulation_s += outcome.wall_s;
                if outcome.interrupted {
                    let total = n + design.layout().evaluations();
                    return Err(interrupted(n + outcome.completed, total));
                }
                Some((design, outcome))
            }
            None => None,
        };
        let mut report = chaos_report(
            study,
            spec,
            &evaluator,
            &points,
            &batch,
            &fits,
            check.as_ref(),
            opts.stop,
        )?;
        report.model_check = model_check_of_batch(study, &points, &evaluator, &batch);
        let total = report.sampling.evaluations;
        let computed = runs.computed.load(Ordering::Relaxed);
        report.run.evaluations_computed = computed;
        report.run.evaluations_reused = total - computed.min(total);
        report.run.simulation_s = simulation_s;
        report.run.store = stored_in.clone();
        Ok(report)
    })?;
    let mut report = result?;
    let wall_s = start.elapsed().as_secs_f64();
    report.run.threads = threads;
    report.run.wall_s = wall_s;
    report.run.evaluations_per_s = Some(report.run.evaluations_computed as f64 / wall_s);
    report.provenance = ProvenanceSection::new(&fingerprint, opts.command_line.clone());
    Ok(report)
}

/// The report of the expansion fitted to outputs computed elsewhere (`flexsa analyze
/// --given`): `points` the designs (row-major, the study's factors), `columns[j]` output
/// `names[j]` at each; NaN marks a failed run. No check runs (there is no model to run it).
pub fn analyze_given(
    study: &Study,
    points: Vec<f64>,
    names: &[String],
    columns: Vec<Vec<f64>>,
    threads: Option<usize>,
    stop: &AtomicBool,
    command_line: Vec<String>,
) -> Result<Report, RunError> {
    let spec = study
        .chaos
        .clone()
        .unwrap_or_else(|| ChaosSpec::defaults(&study.analysis, study.sampling.base_samples));
    let start = Instant::now();
    let (result, threads) = with_threads(threads, || -> Result<Report, RunError> {
        let evaluator = StudyEvaluator::new(study);
        let space = study.factor_space()?;
        let (batch, assessed) =
            crate::pipeline::batch_from_columns(study, &evaluator, &points, names, columns)?;
        let fits = fit_outputs(study, &space, &points, &batch, &spec.options)?;
        let mut report =
            chaos_report(study, &spec, &evaluator, &points, &batch, &fits, None, stop)?;
        assessed.clear_unassessed(&mut report.flags);
        Ok(report)
    })?;
    let mut report = result?;
    report.run.threads = threads;
    report.run.wall_s = start.elapsed().as_secs_f64();
    report.provenance = ProvenanceSection::new(&Fingerprint::of(study), command_line);
    Ok(report)
}

/// The designs of a sample given as columns (`flexsa analyze --given`): `columns[j]` holds
/// factor `names[j]`, SI, one value per run. The columns must be exactly the study's factors
/// (in any order) and every value inside its factor's distribution; the error names the
/// column, or the row and the value. At least D + 2 runs: the smallest expansion with every
/// factor (degree 1) has D + 1 terms, and its leave-one-out error one run more.
pub fn given_points(
    study: &Study,
    names: &[String],
    columns: &[Vec<f64>],
) -> Result<Vec<f64>, String> {
    let factors = study.factor_names();
    let listed = || factors.join(", ");
    if let Some(extra) = names.iter().find(|n| !factors.contains(&n.as_str())) {
        return Err(format!(
            "column \"{extra}\" is not a factor of the study; its factors are {}",
            listed()
        ));
    }
    let mut order = Vec::with_capacity(factors.len());
    for f in &factors {
        let at: Vec<usize> = (0..names.len()).filter(|j| names[*j] == *f).collect();
        match at.as_slice() {
            [j] => order.push(*j),
            [] => {
                return Err(format!(
                    "no column \"{f}\"; give one column per factor of the study ({})",
                    listed()
                ))
            }
            _ => return Err(format!("column \"{f}\" appears {} times", at.len())),
        }
    }
    let runs = columns.first().map_or(0, Vec::len);
    let d = factors.len();
    if runs < d + 2 {
        return Err(format!(
            "{runs} rows; an expansion in {d} factors needs at least {} (its degree-1 basis has {} terms, and the leave-one-out error one run more)",
            d + 2,
            d + 1
        ));
    }
    let space = study.factor_space().map_err(|e| e.to_string())?;
    let mut points = Vec::with_capacity(runs * d);
    for r in 0..runs {
        for (i, &j) in order.iter().enumerate() {
            let x = columns[j][r];
            let inside = match space.factors()[i].distribution.bounds() {
                Some((lo, hi)) => x >= lo && x <= hi,
                None => x.is_finite() && pce::standardize(&space, i, x).is_finite(),
            };
            if !inside {
                let range = match space.factors()[i].distribution.bounds() {
                    Some((lo, hi)) => format!("[{lo}, {hi}] (SI, as `flexsa sample` writes it)"),
                    None => format!("its distribution ({})", space.factors()[i].distribution),
                };
                return Err(format!(
                    "row {}, column \"{}\": {x} lies outside the factor's range {range}",
                    r + 1,
                    factors[i]
                ));
            }
            points.push(x);
        }
    }
    Ok(points)
}

/// Each output's expansion, on the scale of its indices, in output order.
fn fit_outputs(
    study: &Study,
    space: &FactorSpace,
    points: &[f64],
    batch: &BatchOutcome,
    options: &pce::PceOptions,
) -> Result<Vec<PceIndices>, RunError> {
    // In parallel (a fit alone is partly serial), collected in output order.
    let fits: Vec<Result<PceIndices, RunError>> = study
        .outputs
        .par_iter()
        .enumerate()
        .map(|(k, spec)| {
            let raw = batch
                .column(&spec.name)
                .expect("every model output is a column");
            let y = on_scale(raw, spec.scale);
            pce::analyze(space, points, &y, options).map_err(|error| RunError::Analysis {
                output: spec.name.clone(),
                error: match error {
                    AnalysisError::ConstantOutput { value, .. } => {
                        AnalysisError::ConstantOutput { output: k, value }
                    }
                    e => e,
                },
            })
        })
        .collect();
    fits.into_iter().collect()
}

/// Whether two intervals meet.
fn overlap(a: &Estimate, b: &Estimate) -> bool {
    a.ci_low <= b.ci_high && b.ci_low <= a.ci_high
}

#[allow(clippy::too_many_arguments)]
fn chaos_report(
    study: &Study,
    spec: &ChaosSpec,
    evaluator: &StudyEvaluator,
    points: &[f64],
    batch: &BatchOutcome,
    fits: &[PceIndices],
    check: Option<&(SaltelliDesign, BatchOutcome)>,
    stop: &AtomicBool,
) -> Result<Report, RunError> {
    let check_stop = || {
        if stop.load(Ordering::Relaxed) {
            Err(RunError::Interrupted {
                completed: batch.completed,
                total: batch.completed,
                during_analysis: true,
                stored_in: None,
            })
        } else {
            Ok(())
        }
    };
    let names = study.factor_names();
    let dim = study.dim();
    let scaled_columns: Vec<Vec<f64>> = study
        .outputs
        .iter()
        .map(|s| on_scale(batch.column(&s.name).expect("every model output"), s.scale))
        .collect();
    // The check's indices per output (an output the check cannot analyse says why).
    let checked: Option<Vec<Result<SobolIndices, AnalysisError>>> =
        check.map(|(design, outcome)| {
            let columns: Vec<Vec<f64>> = study
                .outputs
                .iter()
                .map(|s| {
                    on_scale(
                        outcome.column(&s.name).expect("every model output"),
                        s.scale,
                    )
                })
                .collect();
            let refs: Vec<&[f64]> = columns.iter().map(Vec::as_slice).collect();
            analyze_each(&design.layout(), &refs, &study.analysis, &names)
                .unwrap_or_else(|e| refs.iter().map(|_| Err(e.clone())).collect())
        });
    let mut outputs = Map::new();
    let mut warnings = Vec::new();
    for (k, out) in study.outputs.iter().enumerate() {
        let fit = &fits[k];
        let mut indices = fit.indices.clone();
        let e = &fit.expansion;
        if let Some(t) = spec.target_loo.filter(|t| e.loo_error > *t) {
            warnings.push(format!(
                "{}: the expansion's leave-one-out error {:.3e} is above sampling.target_loo = {t} at {} runs (max_base_samples); its indices may be off by about that share of the variance",
                out.name, e.loo_error, batch.completed
            ));
        }
        let check_section = match (&checked, check) {
            (Some(results), Some((design, outcome))) => Some(match &results[k] {
                Ok(c) => {
                    let mut disagreements = Vec::new();
                    let orders = [
                        ("S1", &indices.first_order, &c.first_order),
                        ("ST", &indices.total_order, &c.total_order),
                    ];
                    for (what, ours, theirs) in orders {
                        for (i, (a, b)) in ours.iter().zip(theirs.iter()).enumerate() {
                            if !overlap(a, b) {
                                disagreements.push(format!(
                                    "{what} of {}: the expansion gives {:.3} [{:.3}, {:.3}], the check {:.3} [{:.3}, {:.3}]",
                                    names[i], a.value, a.ci_low, a.ci_high, b.value, b.ci_low, b.ci_high
                                ));
                            }
                        }
                    }
                    let (first_order, total_order, _) = index_maps(&names, c);
                    CheckSection {
                        base_samples: design.layout().base_samples,
                        evaluations: outcome.completed,
                        estimator: study.analysis.estimator,
                        first_order,
                        total_order,
                        agrees: disagreements.is_empty(),
                        disagreements,
                    }
                }
                Err(error) => CheckSection {
                    base_samples: design.layout().base_samples,
                    evaluations: outcome.completed,
                    estimator: study.analysis.estimator,
                    first_order: Map::new(),
                    total_order: Map::new(),
                    agrees: false,
                    disagreements: vec![format!("the check could not be analysed: {error}")],
                },
            }),
            _ => None,
        };
        if let Some(c) = check_section.as_ref().filter(|c| !c.agrees) {
            indices.checks.warnings.push(format!(
                "the independent Saltelli check (N = {}) disagrees: {}; more runs (sampling.target_loo) or a Saltelli study settle it",
                c.base_samples,
                c.disagreements.join("; ")
            ));
        }
        let y = &scaled_columns[k];
        let rank: Vec<f64> = (0..dim)
            .map(|i| {
                let (xs, ys): (Vec<f64>, Vec<f64>) = (0..batch.flags.len())
                    .filter(|r| y[*r].is_finite())
                    .map(|r| (points[r * dim + i], y[r]))
                    .unzip();
                spearman(&xs, &ys)
            })
            .collect();
        let mut section = OutputSection::new(study, k, &indices, &rank);
        section.method = "pce";
        section.estimator = None;
        if !study.sampling.second_order {
            section.second_order = None;
        }
        section.expansion = Some(ExpansionSection::new(
            e,
            spec.options.q_norm,
            spec.options.bootstrap,
            spec.target_loo,
        ));
        section.check = check_section;
        outputs.insert(
            out.name.clone(),
            serde_json::to_value(section).expect("output section serialises"),
        );
    }
    check_stop()?;
    let sections = design_sections(
        study,
        points,
        evaluator,
        batch,
        &scaled_columns,
        1,
        &check_stop,
    )?;
    let check_evaluations = check.map_or(0, |(d, _)| d.layout().evaluations());
    let check_failed = check.map_or(0, |(_, o)| o.failures.len());
    Ok(Report {
        study: StudySection {
            name: study.name.clone(),
            definition: study.definition(),
        },
        factors: names.iter().map(|s| s.to_string()).collect(),
        sampling: SamplingSection {
            base_samples: batch.flags.len(),
            second_order: study.sampling.second_order,
            evaluations: batch.flags.len() + check_evaluations,
            failed: batch.failures.len() + check_failed,
            seed: study.sampling.seed,
            sampler: study.sampling.sampler,
            scramble: study.sampling.scramble,
            warnings,
            rounds: None,
            stop: None,
        },
        outputs,
        flags: sections.flags,
        failures: sections.failures,
        ratio: sections.ratio,
        tradeoffs: sections.tradeoffs,
        convergence: None,
        model_check: None,
        optimization: None,
        run: RunSection::default(),
        provenance: ProvenanceSection::default(),
    })
}

/// The simulations of a run, replayed from the store and from earlier rounds, every new one
/// written to the store as it finishes.
struct Runs {
    /// Values per design.
    dim: usize,
    memo: DesignMemo,
    /// Simulations this run computed.
    computed: AtomicUsize,
    write_failed: AtomicBool,
}

/// A failure as the `designs` table keeps it: its kind, then its message.
fn stored_failure(kind: FailureKind, error: &str) -> String {
    format!("{}: {error}", kind.as_str())
}

fn failure_of(stored: &str) -> DesignStatus {
    match stored.split_once(": ") {
        Some((kind, error)) if FailureKind::parse(kind).as_str() == kind => {
            DesignStatus::failed(FailureKind::parse(kind), error.to_string())
        }
        _ => DesignStatus::failed(FailureKind::Other, stored.to_string()),
    }
}

impl Runs {
    fn new(dim: usize, store: Option<Store>) -> Result<Runs, RunError> {
        Ok(Runs {
            dim,
            memo: DesignMemo::new(store)?,
            computed: AtomicUsize::new(0),
            write_failed: AtomicBool::new(false),
        })
    }

    /// Evaluates `points` (row-major), those already known replayed.
    fn evaluate(
        &self,
        evaluator: &StudyEvaluator,
        points: &[f64],
        observer: &dyn Observer,
        stop: &AtomicBool,
    ) -> Result<BatchOutcome, RunError> {
        let width = evaluator.output_names().len();
        let d = self.dim;
        let n = points.len() / d;
        let mut checkpoint = Checkpoint::new(n, width);
        let nan = vec![f64::NAN; width];
        for (k, x) in points.chunks_exact(d).enumerate() {
            match self.memo.get(x) {
                Some(Ok(y)) if y.len() == width => checkpoint.record(
                    k,
                    &y,
                    DesignStatus::Ok {
                        flags: evaluator.flags_from_outputs(x, &y),
                    },
                ),
                Some(Err(e)) => checkpoint.record(k, &nan, failure_of(&e)),
                _ => {}
            }
        }
        let observers = Observers(vec![observer, self]);
        let batch = evaluate_from(
            evaluator,
            points,
            d,
            checkpoint,
            &observers,
            &[stop, &self.write_failed],
        );
        if let Some(e) = self.memo.take_write_error() {
            return Err(RunError::Runtime(format!(
                "{e}; the run stopped with {} of {n} simulations finished; those written before the failure are kept: fix the cause (e.g. free disk space) and rerun to resume",
                batch.completed
            )));
        }
        Ok(batch)
    }
}

impl Observer for Runs {
    fn evaluated(&self, _index: usize, x: &[f64], outputs: &[f64], status: &DesignStatus) {
        self.computed.fetch_add(1, Ordering::Relaxed);
        let outcome: DesignOutcome = match status {
            DesignStatus::Ok { .. } => Ok(outputs.to_vec()),
            DesignStatus::Failed { kind, error } => Err(stored_failure(*kind, error)),
            DesignStatus::Skipped => return,
        };
        if !self.memo.record(x, outcome) {
            self.write_failed.store(true, Ordering::Relaxed);
        }
    }
}
