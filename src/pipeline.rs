//! The whole study, stage by stage: check -> sample -> evaluate (batch, with the store) ->
//! analyse -> report.
//!
//! [`preflight`] checks everything that could fail after the first simulation (paths, thread
//! count, memory, settings the analysis would refuse) so that a run fails in a second, not
//! after hours; `flexsa validate` runs the same checks. [`run_with`] evaluates the study,
//! resuming from and recording into the store when one is given.

use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use rayon::prelude::*;
use serde_json::{Map, Value};

use crate::analysis::convergence::prefixes;
use crate::analysis::correlation::spearman;
use crate::analysis::ratio::{
    analyses_bytes, design_ratio, ratio_analyses_clustered, RatioOptions, MIN_BOOTSTRAP,
    MIN_DESIGNS_PER_BIN,
};
use crate::analysis::tradeoffs::{best_under_budgets, mass_budgets, pareto_front, TradeoffError};
use crate::analysis::{analyze_each, AnalysisError, SobolIndices};
use crate::batch::{
    evaluate_from, model_check, BatchOutcome, Checkpoint, DesignFlags, DesignStatus, Evaluator,
    FailedDesign, FailureKind, Observer, Observers, StudyEvaluator,
};
use crate::exit;
use crate::files::{check_writable, PathError};
use crate::model::simulation::{above_yield, outside_small_deflection};
use crate::report::{
    self, CountSection, FailuresSection, FlagsSection, OutputSection, ProvenanceSection,
    RatioSection, Report, RunSection, SamplingSection, StudySection,
};
use crate::sampling::{Layout, SaltelliDesign, SamplingError};
use crate::store::{DamagedRow, Fingerprint, Store, StoreError};
use crate::study::{ModelCheckSpec, ModelSpec, Scale, Study, StudyError, RATIO_FIELDS};

/// Why a study could not produce a report.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error("{0}")]
    Study(#[from] StudyError),
    #[error("sampling: {0}")]
    Sampling(#[from] SamplingError),
    /// Input that is well-formed but cannot work (the message names the setting).
    #[error("{0}")]
    Input(String),
    #[error("{0}")]
    Path(#[from] PathError),
    #[error("{0}")]
    Store(#[from] StoreError),
    #[error("analysis of output \"{output}\": {error}")]
    Analysis {
        output: String,
        error: AnalysisError,
    },
    /// A log10 output with values that have no logarithm: the study's scale, not the run, is
    /// wrong for it.
    #[error("output \"{output}\" is on the log10 scale, but {count} of its evaluations are zero or negative (the first: design {first}, {value}), which have no logarithm; give it \"scale\": \"linear\" in the study's outputs")]
    NotPositive {
        output: String,
        count: usize,
        first: usize,
        value: f64,
    },
    #[error("ratio analysis of output \"{output}\": {error}")]
    Ratio { output: String, error: String },
    #[error("interrupted{}: {completed} of {total} evaluations finished{}", if *.during_analysis { " during the analysis" } else { "" }, match stored_in { Some(p) => format!(", all of them kept in the store {p}"), None => ", nothing kept (no store)".into() })]
    Interrupted {
        completed: usize,
        total: usize,
        during_analysis: bool,
        stored_in: Option<String>,
    },
    #[error("{0}")]
    Stage(#[from] crate::optimization::StageError),
    #[error("{0}")]
    Runtime(String),
}

impl RunError {
    /// 2 for invalid input, 1 for a failure at run time, 128 + the signal for a stopped run.
    pub fn exit_code(&self) -> i32 {
        match self {
            RunError::Study(_)
            | RunError::Sampling(_)
            | RunError::Input(_)
            | RunError::Path(_)
            | RunError::NotPositive { .. } => exit::BAD_INPUT,
            RunError::Store(e) => e.exit_code(),
            RunError::Interrupted { .. } => crate::interrupt::exit_code(),
            RunError::Stage(e) => e.exit_code(),
            _ => exit::RUN_FAILED,
        }
    }
}

/// Most worker threads accepted: 4 per core, and at least 64.
pub fn max_threads() -> usize {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    (4 * cores).max(64)
}

/// Checks a `--threads` value: 1 to [`max_threads`].
pub fn check_threads(threads: Option<usize>) -> Result<(), RunError> {
    match threads {
        Some(t) if t == 0 || t > max_threads() => Err(RunError::Input(format!(
            "--threads {t}: use 1 to {} worker threads (4 per core here, at least 64); leave it out to use every core ({})",
            max_threads(),
            std::thread::available_parallelism().map_or(1, |n| n.get())
        ))),
        _ => Ok(()),
    }
}

/// Runs `job` on a pool of `threads` workers (all cores when `None`); returns the pool size too.
pub fn with_threads<T: Send>(
    threads: Option<usize>,
    job: impl FnOnce() -> T + Send,
) -> Result<(T, usize), RunError> {
    check_threads(threads)?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.unwrap_or(0))
        .build()
        .map_err(|e| RunError::Runtime(format!("cannot start worker threads: {e}")))?;
    let n = pool.current_num_threads();
    Ok((pool.install(job), n))
}

/// The memory a run of a study needs, estimated before anything is allocated.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MemoryEstimate {
    pub evaluations: usize,
    /// Bytes per evaluation: [`MemoryEstimate::bytes`] over the evaluations.
    pub per_evaluation: usize,
    pub bytes: f64,
}

/// The worker threads a run on `threads` starts: that many, or rayon's default (the
/// `RAYON_NUM_THREADS` variable, else one per core) as [`with_threads`] builds its pool.
pub fn workers(threads: Option<usize>) -> usize {
    threads.unwrap_or_else(rayon::current_num_threads)
}

/// The memory estimate of `study`, analysed on `analysis_threads` workers (None for a command
/// that only evaluates, a shard): per evaluation, the design row, the batch's outputs (twice:
/// rows and columns), each design's status, the analysed columns and, for the arm, its
/// dimensions, R and mass; for the ratio analysis, the outputs' analyses that run at once (one
/// per worker, at most one per output), each with its bootstrap's draws, and the workers'
/// buffers that their bootstraps share ([`analyses_bytes`]). `tests/memory_estimate.rs` holds
/// it to the heap a run and an analysis really take.
pub fn memory_estimate(study: &Study, analysis_threads: Option<usize>) -> MemoryEstimate {
    let d = study.dim();
    let w = study.model.output_names().len();
    let o = study.outputs.len();
    let arm = matches!(study.model, ModelSpec::FlexibleArm { .. });
    let mut per = 8 * d + 16 * w + std::mem::size_of::<DesignStatus>() + 2 + 24 * o;
    if arm {
        // Six dimensions, R and mass per design; the ratio analysis's copies.
        per += 64 + 24 + 8 * o;
    }
    let evaluations = study.evaluations();
    let mut bytes = per as f64 * evaluations as f64;
    if let Some(threads) = analysis_threads.filter(|_| arm && study.report.ratio) {
        bytes += analyses_bytes(
            evaluations,
            study.sampling.base_samples,
            study.analysis.bootstrap,
            threads,
            o,
        ) as f64;
    }
    MemoryEstimate {
        evaluations,
        per_evaluation: (bytes / evaluations.max(1) as f64).ceil() as usize,
        bytes,
    }
}

/// Memory available to a new process (Linux `MemAvailable`), bytes; `None` where unknown.
pub fn available_memory() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024.0)
}

fn gb(bytes: f64) -> String {
    format!("{:.1} GB", bytes / 1e9)
}

/// A file a command will write, for [`preflight`].
#[derive(Clone, Debug)]
pub struct Target<'a> {
    pub path: &'a Path,
    /// The option that chose it, for messages (`-o`, `--store`).
    pub option: &'a str,
    /// Opened in place (the store) rather than replaced.
    pub in_place: bool,
}

/// Everything that can be checked before the first simulation, in the order a user would fix
/// it: the thread count, the files to write, settings the analysis would refuse for this
/// design, and the memory the run needs against what the machine has (`memory` overrides the
/// machine's, for tests; `analyses`: whether the command analyses, false for a shard, which only
/// evaluates). Every failure names the setting and what is allowed (exit code 2).
pub fn preflight(
    study: &Study,
    threads: Option<usize>,
    targets: &[Target],
    memory: Option<f64>,
    analyses: bool,
) -> Result<(), RunError> {
    check_threads(threads)?;
    for t in targets {
        check_writable(t.path, t.option, t.in_place)?;
    }
    if let Some(spec) = &study.optimize {
        crate::optimization::pose(study, spec)?;
    }
    let n = study.sampling.base_samples;
    let evaluations = study.evaluations();
    if study.report.ratio {
        let bins = study.report.ratio_bins;
        let needed = bins * MIN_DESIGNS_PER_BIN;
        if evaluations < needed {
            return Err(RunError::Input(format!(
                "report.ratio_bins = {bins}: the ratio analysis needs at least {MIN_DESIGNS_PER_BIN} designs per bin, {needed} designs, but the study has {evaluations} (sampling.base_samples = {n}); use ratio_bins = {} or less, raise base_samples, or set report.ratio to false",
                (evaluations / MIN_DESIGNS_PER_BIN).max(2)
            )));
        }
        if study.analysis.bootstrap < MIN_BOOTSTRAP {
            return Err(RunError::Input(format!(
                "analysis.bootstrap = {}: the ratio analysis needs at least {MIN_BOOTSTRAP} resamples; raise analysis.bootstrap or set report.ratio to false",
                study.analysis.bootstrap
            )));
        }
    }
    let analysis_threads = analyses.then(|| workers(threads));
    let run_estimate = |s: &Study| memory_estimate(s, analysis_threads);
    let threads_matter = analysis_threads.is_some_and(|t| t > 1);
    check_memory(study, &run_estimate, memory, "base_samples", threads_matter)?;
    // Sequential rounds grow to max_base_samples: the largest round must fit too.
    if let Some(q) = &study.sequential {
        let mut largest = study.clone();
        largest.sampling.base_samples = q.max_base_samples;
        check_memory(
            &largest,
            &run_estimate,
            memory,
            "max_base_samples",
            threads_matter,
        )?;
    }
    Ok(())
}

/// The up-front checks of a command that only writes the design (`sample`): the files, and
/// the memory of the design itself.
pub fn preflight_files(study: &Study, targets: &[Target]) -> Result<(), RunError> {
    for t in targets {
        check_writable(t.path, t.option, t.in_place)?;
    }
    let design_only = |s: &Study| {
        let per = 8 * s.dim();
        MemoryEstimate {
            evaluations: s.evaluations(),
            per_evaluation: per,
            bytes: per as f64 * s.evaluations() as f64,
        }
    };
    check_memory(study, &design_only, None, "base_samples", false)
}

/// Refuses a study whose `estimate` exceeds the memory available (`memory`, or the machine's);
/// the message names `sampling.<field>`, the setting that sized the run, and the largest power
/// of two below it whose estimate fits (and fewer threads, where `threads_matter`: the analysis
/// holds buffers per worker).
fn check_memory(
    study: &Study,
    estimate: &dyn Fn(&Study) -> MemoryEstimate,
    memory: Option<f64>,
    field: &str,
    threads_matter: bool,
) -> Result<(), RunError> {
    let n = study.sampling.base_samples;
    let needed = estimate(study);
    if let Some(available) = memory.or_else(available_memory) {
        if needed.bytes > available {
            // The largest power of two below n (at least 2) whose estimate fits.
            let mut smaller = study.clone();
            let mut fits_at = |base_samples| {
                smaller.sampling.base_samples = base_samples;
                estimate(&smaller).bytes <= available
            };
            let mut fits = (n / 2).max(1).next_power_of_two().max(2);
            while fits > 2 && !fits_at(fits) {
                fits /= 2;
            }
            return Err(RunError::Input(format!(
                "sampling.{field} = {n}: the run needs about {} of memory ({} evaluations at about {} bytes each) but {} is available; use {field} = {fits} or less{}",
                gb(needed.bytes),
                needed.evaluations,
                needed.per_evaluation,
                gb(available),
                if threads_matter {
                    ", or fewer --threads (the ratio analysis holds buffers per thread)"
                } else {
                    ""
                }
            )));
        }
    }
    Ok(())
}

/// A time estimate from a few trial evaluations spread over the design, one at a time.
#[derive(Clone, Copy, Debug)]
pub struct TimeEstimate {
    pub trials: usize,
    pub per_evaluation_s: f64,
    /// The evaluations still to compute (the design's, less those the store holds) on
    /// `workers` threads, assuming perfect scaling.
    pub total_s: f64,
    pub workers: usize,
    /// Evaluations the run will compute.
    pub to_compute: usize,
}

/// Times up to 8 evaluations of `design` and scales to the `design`'s evaluations less the
/// `reused` ones a store already holds, on `threads` workers.
pub fn estimate_time(
    study: &Study,
    design: &SaltelliDesign,
    reused: usize,
    threads: Option<usize>,
) -> Result<TimeEstimate, RunError> {
    let evaluator = StudyEvaluator::new(study);
    let n = design.layout().evaluations();
    let trials = 8.min(n);
    let mut out = vec![0.0; evaluator.output_names().len()];
    let start = Instant::now();
    for t in 0..trials {
        evaluator.evaluate(design.point(t * n / trials), &mut out);
    }
    let per = start.elapsed().as_secs_f64() / trials as f64;
    let (_, workers) = with_threads(threads, || ())?;
    let to_compute = n.saturating_sub(reused);
    Ok(TimeEstimate {
        trials,
        per_evaluation_s: per,
        total_s: per * to_compute as f64 / workers as f64,
        workers,
        to_compute,
    })
}

/// Where a run keeps its evaluations.
#[derive(Clone, Debug)]
pub struct StoreTarget {
    pub path: PathBuf,
    /// Discard the store's evaluations (and a mismatching fingerprint) first.
    pub fresh: bool,
}

/// How [`run_with`] runs a study.
pub struct RunOptions<'a> {
    pub threads: Option<usize>,
    pub store: Option<StoreTarget>,
    /// The text of the study file (kept in the store).
    pub study_text: &'a str,
    /// The command line, for the report's provenance.
    pub command_line: Vec<String>,
    pub observer: &'a dyn Observer,
    /// Polled before each design and between analysis stages.
    pub stop: &'a AtomicBool,
}

/// Samples, evaluates and analyses a study on `threads` workers, without a store.
pub fn run(
    study: &Study,
    threads: Option<usize>,
    observer: &dyn Observer,
    stop: &AtomicBool,
) -> Result<Report, RunError> {
    run_with(
        study,
        &RunOptions {
            threads,
            store: None,
            study_text: "",
            command_line: Vec::new(),
            observer,
            stop,
        },
    )
}

/// What the store says about a study before a run: how many of its evaluations it holds.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum StoreState {
    /// No store file yet.
    New,
    /// A store of this study: `stored` evaluations in all, `usable` of them in this design,
    /// and the design's `damaged` ones, which a run computes again.
    Matching {
        stored: usize,
        usable: usize,
        damaged: Vec<DamagedRow>,
    },
}

/// Inspects the store at `path` for `study` without changing it (`validate`): a store of
/// another study is the same error a run would give.
pub fn inspect_store(
    study: &Study,
    design: &SaltelliDesign,
    path: &Path,
    fresh: bool,
) -> Result<StoreState, RunError> {
    if !path.exists() {
        return Ok(StoreState::New);
    }
    let store = Store::open_read_only(path)?;
    let fp = Fingerprint::of(study);
    if fresh {
        return Ok(StoreState::New);
    }
    store.check(&fp)?;
    let mut checkpoint = Checkpoint::new(
        design.layout().evaluations(),
        study.model.output_names().len(),
    );
    let loaded = store.load(design, &mut checkpoint)?;
    Ok(StoreState::Matching {
        stored: store.len()?,
        usable: loaded.rows,
        damaged: loaded.damaged,
    })
}

/// Opens the store of `target` and binds it to `study` ([`Store::bind`]).
pub fn open_store(
    study: &Study,
    evaluator: &StudyEvaluator,
    target: &StoreTarget,
    study_text: &str,
) -> Result<Store, RunError> {
    let mut s = Store::open(&target.path)?;
    s.bind(
        &Fingerprint::of(study),
        study_text,
        &study.factor_names(),
        evaluator.output_names(),
        target.fresh,
    )?;
    Ok(s)
}

/// Evaluates the designs of base rows `base_rows` of `design` (all of them for a run, one
/// shard's for `--shard`). With a store (opened and bound to the study), its evaluations of
/// those designs are reused and every new one is committed as the batch runs. The outcome
/// holds those designs alone, in canonical order from base row `base_rows.start`'s A, with the
/// stored rows that were damaged and so computed again.
pub fn evaluate_rows(
    evaluator: &StudyEvaluator,
    design: &SaltelliDesign,
    base_rows: Range<usize>,
    store: Option<Store>,
    observer: &dyn Observer,
    stop: &AtomicBool,
) -> Result<(BatchOutcome, Vec<DamagedRow>), RunError> {
    let layout = design.layout();
    let per = layout.rows_per_base();
    let (first, end) = (base_rows.start * per, base_rows.end * per);
    let mut checkpoint = Checkpoint::new(end - first, evaluator.output_names().len());
    let damaged = match &store {
        Some(s) => {
            s.load_base_rows(design, base_rows, &mut checkpoint)?
                .damaged
        }
        None => Vec::new(),
    };
    let write_failed = AtomicBool::new(false);
    let (batch, written) = std::thread::scope(|scope| {
        let recorder = store.map(|s| s.start_writer_from(scope, layout, first, &write_failed));
        let batch = {
            let mut list: Vec<&dyn Observer> = vec![observer];
            if let Some(r) = &recorder {
                list.push(r);
            }
            let observers = Observers(list);
            evaluate_from(
                evaluator,
                &design.points()[first * layout.dim..end * layout.dim],
                layout.dim,
                checkpoint,
                &observers,
                &[stop, &write_failed],
            )
        };
        (batch, recorder.map(|r| r.finish()))
    });
    if let Some(Err(e)) = written {
        return Err(RunError::Runtime(format!(
            "{e}; the batch stopped with {} of {} evaluations finished; those committed before the failure are kept: fix the cause (e.g. free disk space) and rerun to resume",
            batch.completed,
            end - first
        )));
    }
    Ok((batch, damaged))
}

/// Samples, evaluates and analyses a study. With a store, its finished evaluations of this
/// design are reused (never recomputed) and every new one is committed as the batch runs; the
/// report is the same, bit for bit apart from `run` and `provenance`, however the work was
/// split between runs and threads.
pub fn run_with(study: &Study, opts: &RunOptions) -> Result<Report, RunError> {
    if study.chaos.is_some() {
        return Err(RunError::Input(
            "analysis.method \"pce\": this runs the Saltelli design; run the study with flexsa::sequential::run (flexsa run), which fits the expansion".into(),
        ));
    }
    let start = Instant::now();
    let fingerprint = Fingerprint::of(study);
    let (result, threads) = with_threads(opts.threads, || -> Result<Report, RunError> {
        let design = study.design()?;
        let layout = design.layout();
        let evaluator = StudyEvaluator::new(study);
        let store = opts
            .store
            .as_ref()
            .map(|target| open_store(study, &evaluator, target, opts.study_text))
            .transpose()?;
        let stored_in = store.as_ref().map(|s| s.path().to_string());
        let (batch, damaged) = evaluate_rows(
            &evaluator,
            &design,
            0..layout.base_samples,
            store,
            opts.observer,
            opts.stop,
        )?;
        if batch.interrupted {
            return Err(RunError::Interrupted {
                completed: batch.completed,
                total: layout.evaluations(),
                during_analysis: false,
                stored_in,
            });
        }
        let interrupted = || RunError::Interrupted {
            completed: batch.completed,
            total: layout.evaluations(),
            during_analysis: true,
            stored_in: stored_in.clone(),
        };
        // Nothing is lost by stopping the analysis: a signal now ends the run at once.
        let _at_once = crate::interrupt::exit_at_once(match &stored_in {
            Some(p) => format!("stopped during the analysis; all {} evaluations are kept in the store {p}: rerun the same command to analyse them without recomputing", batch.completed),
            None => "stopped during the analysis (no store: nothing is kept)".into(),
        });
        let mut report =
            analyze_batch(study, &design, &evaluator, &batch, opts.stop, &interrupted)?;
        report.model_check = model_check_of_batch(study, design.points(), &evaluator, &batch);
        drop(_at_once);
        if let Some(spec) = &study.optimize {
            report.optimization = Some(optimize_after_batch(
                study,
                spec,
                &design,
                &batch,
                opts.store.as_ref(),
                opts.stop,
            )?);
        }
        report.run.evaluations_computed = batch.computed();
        report.run.evaluations_reused = batch.reused;
        report.run.damaged_recomputed = damaged.iter().map(|d| d.to_string()).collect();
        report.run.simulation_s = batch.wall_s;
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

/// The optimisation stage of a run, after its batch: started from the batch's designs, its
/// simulations kept in the run's store (reopened: the batch's writer has closed it).
fn optimize_after_batch(
    study: &Study,
    spec: &crate::study::optimize::OptimizeSpec,
    design: &SaltelliDesign,
    batch: &BatchOutcome,
    store: Option<&StoreTarget>,
    stop: &AtomicBool,
) -> Result<crate::report::optimization::OptimizationSection, RunError> {
    use crate::optimization::{self, Simulations};
    let problems = optimization::pose(study, spec)?;
    let sampled = optimization::sampled_designs(
        &batch.columns,
        design.layout().evaluations(),
        |k| design.point(k),
        study.factors.len(),
    );
    let store = store.map(|t| Store::open(&t.path)).transpose()?;
    let simulations = Simulations::new(store)?;
    Ok(optimization::answer(
        study,
        spec,
        &problems,
        &sampled,
        &simulations,
        stop,
    )?)
}

/// The discretisation check of a run's report: the subsample's outputs from the batch against a
/// refined rerun; None where the study has none (a model other than the arm, `designs` 0).
pub fn model_check_of_batch(
    study: &Study,
    points: &[f64],
    evaluator: &StudyEvaluator,
    batch: &BatchOutcome,
) -> Option<model_check::ModelCheck> {
    let spec = study.report.model_check.filter(|s| s.designs > 0)?;
    let columns: Vec<&[f64]> = model_check::checked_outputs(study)
        .iter()
        .map(|field| batch.column(field.name).expect("arm outputs are columns"))
        .collect();
    let designs = model_check_designs(study, points, &spec);
    let study_values = |k: usize, _: &[f64]| {
        let v: Vec<f64> = columns.iter().map(|column| column[k]).collect();
        v.iter().all(|x| x.is_finite()).then_some(v)
    };
    Some(model_check::check(
        study,
        &spec,
        evaluator,
        &designs,
        &study_values,
    ))
}

/// The check's designs among `points` (row-major): their indices with their points.
fn model_check_designs(
    study: &Study,
    points: &[f64],
    spec: &ModelCheckSpec,
) -> Vec<(usize, Vec<f64>)> {
    let dim = study.dim();
    let n = points.len() / dim;
    model_check::subsample(study, n, spec.designs)
        .into_iter()
        .map(|k| (k, points[k * dim..(k + 1) * dim].to_vec()))
        .collect()
}

/// The same check before a run (`flexsa validate`): the subsample simulated at the study's
/// setting and at the refined one.
pub fn model_check_before_run(
    study: &Study,
    threads: Option<usize>,
) -> Result<Option<model_check::ModelCheck>, RunError> {
    let Some(spec) = study.report.model_check.filter(|s| s.designs > 0) else {
        return Ok(None);
    };
    let (check, _) = with_threads(threads, || -> Result<_, RunError> {
        let design = study.design()?;
        let evaluator = StudyEvaluator::new(study);
        let designs = model_check_designs(study, design.points(), &spec);
        let study_values =
            |_: usize, point: &[f64]| model_check::simulated(study, &evaluator, point);
        Ok(model_check::check(
            study,
            &spec,
            &evaluator,
            &designs,
            &study_values,
        ))
    })?;
    check.map(Some)
}

/// Analyses outputs computed elsewhere (`flexsa analyze`): `columns[j]` holds output
/// `names[j]` in canonical order; NaN (or an infinite value) marks a failed evaluation. A
/// design with no value for one of the study's outputs is counted and listed as failed. For
/// the flexible arm the validity flags are computed from the outputs the file gives: md
/// against 5 % of L1 + L2 (the design's lengths), the peak stresses against the yield
/// strength; a flag whose outputs are missing is reported as `null` (not assessed).
pub fn analyze_external(
    study: &Study,
    names: &[String],
    columns: Vec<Vec<f64>>,
    threads: Option<usize>,
    stop: &AtomicBool,
    command_line: Vec<String>,
) -> Result<Report, RunError> {
    let start = Instant::now();
    let (result, threads) = with_threads(threads, || -> Result<Report, RunError> {
        let design = study.design()?;
        let evaluator = StudyEvaluator::new(study);
        let n = design.layout().evaluations();
        let (batch, assessed) =
            batch_from_columns(study, &evaluator, design.points(), names, columns)?;
        let interrupted = || RunError::Interrupted {
            completed: n,
            total: n,
            during_analysis: true,
            stored_in: None,
        };
        let at_once = crate::interrupt::exit_at_once("stopped during the analysis".into());
        let mut report = analyze_batch(study, &design, &evaluator, &batch, stop, &interrupted)?;
        drop(at_once);
        assessed.clear_unassessed(&mut report.flags);
        Ok(report)
    })?;
    let mut report = result?;
    report.run.threads = threads;
    report.run.wall_s = start.elapsed().as_secs_f64();
    report.provenance = ProvenanceSection::new(&Fingerprint::of(study), command_line);
    Ok(report)
}

/// Outputs computed elsewhere as a batch of the designs `points` (row-major): `columns[j]`
/// holds output `names[j]` per design. Flags come from the outputs given (and whether each
/// could be assessed: md for the small-deflection flag, both peak stresses for yield); a
/// design missing one of the study's outputs is a failure.
pub(crate) fn batch_from_columns(
    study: &Study,
    evaluator: &StudyEvaluator,
    points: &[f64],
    names: &[String],
    columns: Vec<Vec<f64>>,
) -> Result<(BatchOutcome, Assessed), RunError> {
    let dim = study.dim();
    let n = points.len() / dim;
    let column = |name: &str| names.iter().position(|n| n == name).map(|j| &columns[j]);
    let mut output_names: Vec<&'static str> = Vec::new();
    let mut kept = Vec::new();
    for spec in &study.outputs {
        let values = column(&spec.name).ok_or_else(|| {
            RunError::Input(format!(
                "the outputs file has no column \"{}\" (its columns: {}); the study's outputs are {}",
                spec.name,
                names.join(", "),
                study
                    .outputs
                    .iter()
                    .map(|o| o.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            ))
        })?;
        let name = study
            .model
            .output_names()
            .iter()
            .find(|n| **n == spec.name)
            .expect("study outputs are model outputs");
        output_names.push(name);
        kept.push(values.clone());
    }
    // Flags from the outputs given, where the model defines them.
    let mut flags = vec![DesignFlags::default(); n];
    let mut small_deflection_assessed = false;
    let mut yield_assessed = false;
    if let ModelSpec::FlexibleArm { .. } = &study.model {
        let md = column("md");
        let stress = (column("peak_stress1"), column("peak_stress2"));
        small_deflection_assessed = md.is_some();
        yield_assessed = stress.0.is_some() && stress.1.is_some();
        flags.par_iter_mut().enumerate().for_each(|(k, f)| {
            let Some(Ok(p)) = evaluator.arm_params(&points[k * dim..(k + 1) * dim]) else {
                return;
            };
            if let Some(md) = md {
                f.outside_small_deflection = outside_small_deflection(&p, md[k]);
            }
            if let (Some(s1), Some(s2)) = stress {
                f.above_yield = above_yield(&p, &[s1[k], s2[k]]);
            }
        });
    }
    // A design with a missing (NaN or infinite) study output failed somewhere else.
    let failures: Vec<FailedDesign> = (0..n)
        .filter_map(|k| {
            let missing: Vec<&str> = study
                .outputs
                .iter()
                .zip(&kept)
                .filter(|(_, c)| !c[k].is_finite())
                .map(|(s, _)| s.name.as_str())
                .collect();
            (!missing.is_empty()).then(|| FailedDesign {
                index: k,
                design: points[k * dim..(k + 1) * dim].to_vec(),
                kind: FailureKind::Other,
                error: format!(
                    "the outputs file gives no finite value for {}",
                    missing.join(", ")
                ),
            })
        })
        .collect();
    for f in &failures {
        flags[f.index] = DesignFlags::default();
    }
    let batch = BatchOutcome {
        output_names,
        columns: kept,
        flags,
        failures,
        completed: n,
        reused: 0,
        interrupted: false,
        wall_s: 0.0,
    };
    Ok((
        batch,
        Assessed {
            small_deflection: small_deflection_assessed,
            yield_strength: yield_assessed,
        },
    ))
}

/// Which validity flags outputs computed elsewhere could assess ([`batch_from_columns`]).
pub(crate) struct Assessed {
    /// md was given.
    pub small_deflection: bool,
    /// Both peak stresses were given.
    pub yield_strength: bool,
}

impl Assessed {
    /// A flag that could not be assessed is `null` in the report, not a count of 0.
    pub fn clear_unassessed(&self, flags: &mut FlagsSection) {
        if !self.small_deflection {
            flags.outside_small_deflection = None;
            flags.fraction = None;
        }
        if !self.yield_strength {
            flags.above_yield = None;
        }
    }
}

/// An output column on the scale its indices are computed on; a non-positive value has no
/// log10 and counts as failed.
pub(crate) fn on_scale(raw: &[f64], scale: Scale) -> Vec<f64> {
    match scale {
        Scale::Linear => raw.to_vec(),
        Scale::Log10 => raw
            .iter()
            .map(|v| if *v > 0.0 { v.log10() } else { f64::NAN })
            .collect(),
    }
}

fn analyze_batch(
    study: &Study,
    design: &SaltelliDesign,
    evaluator: &StudyEvaluator,
    batch: &BatchOutcome,
    stop: &AtomicBool,
    interrupted: &(dyn Fn() -> RunError + Sync),
) -> Result<Report, RunError> {
    let check_stop = || {
        if stop.load(Ordering::Relaxed) {
            Err(interrupted())
        } else {
            Ok(())
        }
    };
    let layout = design.layout();
    let n = layout.evaluations();
    let names = study.factor_names();
    let dim = layout.dim;
    let rows = design.independent_rows();

    check_stop()?;
    // Every output's Sobol indices and their convergence in one analysis per prefix (outputs with
    // the same failed rows share its bootstrap), the first error in output order.
    let scaled_columns: Vec<Vec<f64>> = study
        .outputs
        .iter()
        .map(|spec| {
            let raw = batch
                .column(&spec.name)
                .expect("the batch evaluates every model output");
            on_scale(raw, spec.scale)
        })
        .collect();
    let columns: Vec<&[f64]> = scaled_columns.iter().map(Vec::as_slice).collect();
    let analyze = |l: &Layout, ys: &[&[f64]]| {
        analyze_each(l, ys, &study.analysis, &names)
            .unwrap_or_else(|error| ys.iter().map(|_| Err(error.clone())).collect())
    };
    let indices: Vec<SobolIndices> = study
        .outputs
        .iter()
        .zip(analyze(&layout, &columns))
        .map(|(spec, indices)| {
            indices.map_err(|error| {
                let raw = batch.column(&spec.name).expect("every model output");
                let not_positive: Vec<usize> = (0..raw.len())
                    .filter(|k| raw[*k].is_finite() && raw[*k] <= 0.0)
                    .collect();
                match (spec.scale, not_positive.first()) {
                    (Scale::Log10, Some(&first)) => RunError::NotPositive {
                        output: spec.name.clone(),
                        count: not_positive.len(),
                        first,
                        value: raw[first],
                    },
                    _ => RunError::Analysis {
                        output: spec.name.clone(),
                        error,
                    },
                }
            })
        })
        .collect::<Result<_, _>>()?;
    check_stop()?;
    // The convergence's last level is the full design: the indices just computed.
    let levels = prefixes(&layout, &columns, &|l: &Layout, ys: &[&[f64]]| {
        if l.base_samples == layout.base_samples {
            indices.iter().map(|i| Ok(i.clone())).collect()
        } else {
            analyze(l, ys)
        }
    });
    // The rest of each output's section in parallel, assembled in output order, so the report
    // is the same on any thread count.
    let analysed: Vec<_> = study
        .outputs
        .par_iter()
        .enumerate()
        .zip(levels)
        .map(|((k, spec), levels)| {
            let y = &scaled_columns[k];
            let levels = report::convergence::output_levels(&levels, &names);
            let rank: Vec<f64> = (0..dim)
                .map(|i| {
                    let (xs, ys): (Vec<f64>, Vec<f64>) = rows
                        .iter()
                        .filter(|r| y[**r].is_finite())
                        .map(|r| (design.point(*r)[i], y[*r]))
                        .unzip();
                    spearman(&xs, &ys)
                })
                .collect();
            let section = serde_json::to_value(OutputSection::new(study, k, &indices[k], &rank))
                .expect("output section serialises");
            (spec, section, levels)
        })
        .collect();
    let mut outputs = Map::new();
    let mut convergence = Map::new();
    for (spec, section, levels) in analysed {
        outputs.insert(spec.name.clone(), section);
        convergence.insert(spec.name.clone(), levels);
    }
    let sections = design_sections(
        study,
        design.points(),
        evaluator,
        batch,
        &scaled_columns,
        layout.rows_per_base(),
        &check_stop,
    )?;

    Ok(Report {
        study: StudySection {
            name: study.name.clone(),
            definition: study.definition(),
        },
        factors: names.iter().map(|s| s.to_string()).collect(),
        sampling: SamplingSection {
            base_samples: layout.base_samples,
            second_order: layout.second_order,
            evaluations: n,
            failed: batch.failures.len(),
            seed: study.sampling.seed,
            sampler: study.sampling.sampler,
            scramble: study.sampling.scramble,
            warnings: design.warnings().to_vec(),
            rounds: None,
            stop: None,
        },
        outputs,
        flags: sections.flags,
        failures: sections.failures,
        ratio: sections.ratio,
        tradeoffs: sections.tradeoffs,
        convergence: Some(convergence),
        model_check: None,
        optimization: None,
        run: RunSection::default(),
        provenance: ProvenanceSection::default(),
    })
}

/// The sections of a report about the designs themselves, whatever estimated the indices.
pub(crate) struct DesignSections {
    pub flags: FlagsSection,
    pub failures: FailuresSection,
    pub ratio: Option<RatioSection>,
    pub tradeoffs: Option<Map<String, Value>>,
}

/// The validity flags, the failures, the ratio analysis and the trade-offs of the evaluated
/// designs `points` (row-major, in the batch's order), `scaled_columns` each output on the
/// scale of its indices; designs in consecutive groups of `per_cluster` share columns (a
/// Saltelli base row's) and are resampled together.
pub(crate) fn design_sections(
    study: &Study,
    points: &[f64],
    evaluator: &StudyEvaluator,
    batch: &BatchOutcome,
    scaled_columns: &[Vec<f64>],
    per_cluster: usize,
    check_stop: &dyn Fn() -> Result<(), RunError>,
) -> Result<DesignSections, RunError> {
    let names = study.factor_names();
    let n = batch.flags.len();
    let mut flags_by_output = Map::new();
    for (spec, y) in study.outputs.iter().zip(scaled_columns) {
        let flagged = (0..n)
            .filter(|r| batch.flags[*r].outside_small_deflection && y[*r].is_finite())
            .count();
        flags_by_output.insert(spec.name.clone(), Value::from(flagged));
    }

    let flagged_total = batch
        .flags
        .iter()
        .filter(|f| f.outside_small_deflection)
        .count();
    let above_yield = batch.flags.iter().filter(|f| f.above_yield).count();
    let per_design = match &study.model {
        ModelSpec::FlexibleArm { .. } => Some(design_dimensions(study, points, evaluator)),
        _ => None,
    };
    check_stop()?;
    let ratio = if study.report.ratio {
        let dims = per_design.as_ref().expect("ratio needs the arm model");
        // Invalid designs (e.g. a sampled negative thickness) have no R and no outputs.
        let valid: Vec<usize> = (0..n)
            .filter(|k| dims[*k].ratio_per_m2 > 0.0 && dims[*k].ratio_per_m2.is_finite())
            .collect();
        let r: Vec<f64> = valid.iter().map(|k| dims[*k].ratio_per_m2).collect();
        // Designs of one base row share columns: resample them together.
        let clusters: Vec<usize> = valid.iter().map(|k| k / per_cluster).collect();
        let opts = RatioOptions {
            bins: study.report.ratio_bins,
            bootstrap: study.analysis.bootstrap,
            confidence: study.analysis.confidence,
            seed: study.analysis.seed,
        };
        let columns: Vec<Vec<f64>> = scaled_columns
            .iter()
            .map(|y| valid.iter().map(|k| y[*k]).collect())
            .collect();
        let outputs: Vec<(&str, &[f64])> = study
            .outputs
            .iter()
            .zip(&columns)
            .map(|(spec, y)| (spec.name.as_str(), y.as_slice()))
            .collect();
        let analyses = ratio_analyses_clustered(&outputs, &r, &clusters, &opts)
            .into_iter()
            .zip(&study.outputs)
            .map(|(analysis, spec)| {
                analysis.map_err(|e| RunError::Ratio {
                    output: spec.name.clone(),
                    error: e.to_string(),
                })
            })
            .collect::<Result<Vec<_>, _>>()?;
        Some(RatioSection::new(&r, analyses))
    } else {
        None
    };
    check_stop()?;
    let tradeoffs = if study.report.tradeoffs {
        let dims = per_design.as_ref().expect("trade-offs need the arm model");
        Some(tradeoffs_section(study, batch, dims)?)
    } else {
        None
    };

    Ok(DesignSections {
        flags: FlagsSection {
            outside_small_deflection: Some(flagged_total),
            fraction: Some(flagged_total as f64 / n as f64),
            by_output: flags_by_output,
            above_yield: Some(CountSection {
                count: above_yield,
                fraction: above_yield as f64 / n as f64,
            }),
        },
        failures: FailuresSection {
            count: batch.failures.len(),
            listed: batch
                .failures
                .iter()
                .take(study.report.failures_listed)
                .map(|f| failure_value(f, &names))
                .collect(),
        },
        ratio,
        tradeoffs,
    })
}

fn failure_value(f: &FailedDesign, names: &[&str]) -> Value {
    let design: Map<String, Value> = names
        .iter()
        .zip(&f.design)
        .map(|(n, v)| (n.to_string(), Value::from(*v)))
        .collect();
    serde_json::json!({ "index": f.index, "design": design, "kind": f.kind, "error": f.error })
}

/// The link dimensions, R and mass of one design.
struct DesignDimensions {
    /// L1, T1, W1, L2, T2, W2 in m.
    dims: [f64; 6],
    ratio_per_m2: f64,
    mass: f64,
    payload_mass: f64,
    /// The study's derived fields (SI), in evaluation order.
    derived: Vec<(String, f64)>,
}

fn design_dimensions(
    study: &Study,
    points: &[f64],
    evaluator: &StudyEvaluator,
) -> Vec<DesignDimensions> {
    let (dim, derived) = (study.dim(), &study.derived);
    points
        .par_chunks_exact(dim)
        .map(|x| match evaluator.arm_params(x) {
            Some(Ok(p)) => {
                let mut dims = [f64::NAN; 6];
                for (d, f) in dims.iter_mut().zip(RATIO_FIELDS) {
                    *d = p.get_value(f).unwrap_or(f64::NAN);
                }
                DesignDimensions {
                    dims,
                    ratio_per_m2: design_ratio(
                        dims[0], dims[1], dims[2], dims[3], dims[4], dims[5],
                    ),
                    mass: p.arm_mass(),
                    payload_mass: p.payload_mass,
                    derived: derived
                        .values(&p)
                        .map(|(f, v)| (f.to_string(), v))
                        .collect(),
                }
            }
            _ => DesignDimensions {
                dims: [f64::NAN; 6],
                ratio_per_m2: f64::NAN,
                mass: f64::NAN,
                payload_mass: f64::NAN,
                derived: Vec::new(),
            },
        })
        .collect()
}

fn tradeoffs_section(
    study: &Study,
    batch: &BatchOutcome,
    dims: &[DesignDimensions],
) -> Result<Map<String, Value>, RunError> {
    let mass: Vec<f64> = dims.iter().map(|d| d.mass).collect();
    let budgets = mass_budgets(&mass);
    let design_record = |k: usize, y: f64| -> Value {
        let d = &dims[k];
        let mut m = Map::new();
        m.insert("index".into(), Value::from(k));
        for (f, v) in RATIO_FIELDS.iter().zip(d.dims) {
            m.insert(f.to_string(), Value::from(v));
        }
        m.insert("R_per_cm2".into(), Value::from(d.ratio_per_m2 * 1e-4));
        m.insert("mass".into(), Value::from(d.mass));
        // The payload is part of the mass: its share says how much of the budget the links get.
        m.insert("payload_share".into(), Value::from(d.payload_mass / d.mass));
        if !d.derived.is_empty() {
            let derived: Map<String, Value> = d
                .derived
                .iter()
                .map(|(f, v)| (f.clone(), Value::from(*v)))
                .collect();
            m.insert("derived".into(), Value::Object(derived));
        }
        m.insert("value".into(), Value::from(y));
        Value::Object(m)
    };
    let sections = study
        .outputs
        .par_iter()
        .map(|spec| {
            let y = batch.column(&spec.name).expect("evaluated output");
            let fail = |e: TradeoffError| RunError::Runtime(format!("{}: {e}", spec.name));
            let front: Vec<Value> = pareto_front(&mass, y)
                .map_err(fail)?
                .into_iter()
                .map(|k| design_record(k, y[k]))
                .collect();
            let best: Vec<Value> = budgets
                .iter()
                .zip(best_under_budgets(&mass, y, &budgets).map_err(fail)?)
                .map(|(b, k)| {
                    serde_json::json!({
                        "mass_budget": b,
                        "best": k.map(|k| design_record(k, y[k])),
                    })
                })
                .collect();
            Ok((
                spec.name.clone(),
                serde_json::json!({ "unit": spec.unit, "pareto_front": front, "mass_budgets": best }),
            ))
        })
        .collect::<Vec<Result<_, RunError>>>();
    // In output order (the first error too), so the report does not depend on the threads.
    sections.into_iter().collect()
}
