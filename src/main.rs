//! `flexsa`: the command line over the library. Exit codes: 0 success, 1 runtime failure,
//! 2 invalid input, 128 + the signal's number for a run stopped by SIGINT, SIGTERM or SIGHUP;
//! messages go to stderr. Each `cmd_*` resolves its arguments (for `run` and `validate`, into a
//! [`cli::plan::RunPlan`]) and calls the library.

mod cli;

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::Ordering;

use clap::{Parser, Subcommand, ValueEnum};

use cli::plan::{PlanError, RunArgs, RunPlan};
use flexsa::batch::{Observer, ProgressBarObserver, Silent};
use flexsa::files::{
    check_writable, is_stdout, open_limited, read_limited, safe_file_stem, write_atomic,
    write_output, write_string_atomic, FileLock, LockError, MAX_OUTPUTS_CSV_ROW_BYTES,
    MAX_REPORT_BYTES,
};
use flexsa::interrupt;
use flexsa::model::{simulate_with_stats, ArmOutputs, ArmParams, SimStats};
use flexsa::pipeline::{self, RunError, RunOptions, StoreState, StoreTarget, Target};
use flexsa::report::history::{self, History};
use flexsa::report::{compare, html};
use flexsa::sampling::{read_outputs_csv, RowOrder};
use flexsa::shard::run_shard;
use flexsa::store::merge::merge;
use flexsa::store::status::status;
use flexsa::store::{ExportError, Store};
use flexsa::study::{ModelSpec, Study};

#[derive(Parser)]
#[command(
    name = "flexsa",
    version,
    about = "Sobol sensitivity analysis of a two-link flexible arm"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// The options `run` and `validate` share: the files a run writes and its threads.
#[derive(clap::Args)]
struct RunFiles {
    /// Report path [default: <study name>.report.json in the working directory].
    #[arg(short, long)]
    output: Option<PathBuf>,
    /// Evaluation store [default: <study name>.flexsa.sqlite beside the report].
    #[arg(long, conflicts_with = "no_store")]
    store: Option<PathBuf>,
    /// Keep no store: nothing survives a stop, nothing is reused.
    #[arg(long)]
    no_store: bool,
    /// Discard the store's evaluations first (also those of another study).
    #[arg(long, conflicts_with = "no_store")]
    fresh: bool,
    /// Worker threads, 1 to 4 per core (at least 64) [default: all cores].
    #[arg(long)]
    threads: Option<usize>,
}

#[derive(Subcommand)]
enum Command {
    /// Sample, evaluate in parallel, analyse and write the report (default study: korayem2013);
    /// resumes from the study's store.
    Run {
        /// Study definition (JSON); without it the embedded korayem2013 study runs.
        study: Option<PathBuf>,
        #[command(flatten)]
        files: RunFiles,
        /// No progress bar.
        #[arg(short, long)]
        quiet: bool,
        /// Evaluate only shard I of N (I from 0) into its own store
        /// [<study name>.shard-I-of-N.flexsa.sqlite], no report; `slurm`: I and N from the
        /// Slurm array task. Merge the shards with `flexsa merge`.
        #[arg(long, value_name = "I/N|slurm", conflicts_with_all = ["output", "no_store", "html"])]
        shard: Option<String>,
        /// HTML report path [default: the report's path with .html, e.g. quick.report.html].
        #[arg(long, value_name = "PATH", conflicts_with = "no_html")]
        html: Option<PathBuf>,
        /// Write no HTML report.
        #[arg(long)]
        no_html: bool,
    },
    /// Make the HTML report (figures, findings, warnings; one offline file) of a JSON report;
    /// the per-design figures read the study's store.
    Html {
        /// The JSON report (from flexsa run).
        report: PathBuf,
        /// HTML path [default: the report's path with .html].
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// The study's evaluation store [default: the report's run.store, if it exists].
        #[arg(long)]
        store: Option<PathBuf>,
    },
    /// Write the study's design (factor values, SI) as CSV with a header row.
    Sample {
        /// Study definition (JSON).
        study: PathBuf,
        /// CSV path for the design (`-`: standard output).
        #[arg(short, long)]
        output: PathBuf,
        /// Row order: salib (per base row: A, AB_1..AB_D, [BA_1..BA_D], B) or blocks.
        #[arg(long, value_enum, default_value_t = Order::Salib)]
        order: Order,
    },
    /// Analyse outputs computed elsewhere for the study's design (CSV, header row of output names).
    Analyze {
        /// Study definition (JSON) whose design the outputs belong to.
        study: PathBuf,
        /// Outputs CSV, rows in the design's order.
        #[arg(long)]
        outputs: PathBuf,
        /// Report path [default: <study name>.analyze.report.json in the working directory].
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// Row order of the outputs CSV: salib (per base row: A, AB_1..AB_D, [BA_1..BA_D], B) or blocks.
        #[arg(long, value_enum, default_value_t = Order::Salib)]
        order: Order,
        /// Worker threads for the bootstrap [default: all cores].
        #[arg(long)]
        threads: Option<usize>,
    },
    /// Check a study and the files a run would write; print the plan and a time estimate.
    Validate {
        /// Study definition (JSON); without it the embedded korayem2013 study, as `run` takes it.
        study: Option<PathBuf>,
        #[command(flatten)]
        files: RunFiles,
    },
    /// Simulate one arm design with the defaults, changed by --set NAME=VALUE; prints JSON.
    #[command(after_help = flexsa::model::params::parameter_help())]
    Simulate {
        /// The study whose model settings (`model.fixed`) the design starts from
        /// [default: the embedded korayem2013 study, as `run` takes it].
        #[arg(long, value_name = "STUDY")]
        study: Option<PathBuf>,
        /// NAME=VALUE: SI, or with a unit (80cm, 2.5mm, 70GPa, 45deg); theta_end in degrees ("90,90").
        #[arg(long = "set", value_name = "NAME=VALUE")]
        set: Vec<String>,
        /// Also write the time history as CSV (t, joint angles, end-effector deviation and |d|,
        /// elastic coordinates, joint torques, root stresses; SI, units in the header).
        #[arg(long, value_name = "PATH")]
        history: Option<PathBuf>,
        /// Sampling interval of the history, s (dense output: any interval, not only step ends).
        #[arg(long, value_name = "SECONDS", default_value_t = 1e-3)]
        history_dt: f64,
    },
    /// Put several reports side by side (Markdown), with the source paper's claims checked.
    Compare {
        /// JSON reports (from flexsa run or analyze), one column each.
        #[arg(required = true)]
        reports: Vec<PathBuf>,
    },
    /// Combine the shard stores of one study into a new store (then `flexsa run STUDY --store`).
    Merge {
        /// The merged store to create (must not exist).
        #[arg(short, long, value_name = "STORE")]
        output: PathBuf,
        /// Shard stores of one study.
        #[arg(required = true, value_name = "SHARD")]
        shards: Vec<PathBuf>,
    },
    /// How far a store's study is: designs done, failed, missing (per shard), throughput,
    /// time left.
    Status { store: PathBuf },
    /// Write every evaluation of a store as CSV (factors and all outputs, canonical order).
    Export {
        /// The evaluation store (<study>.flexsa.sqlite).
        store: PathBuf,
        /// CSV path (`-`: standard output) [default: <store name>.evaluations.csv in the working directory].
        #[arg(short, long)]
        output: Option<PathBuf>,
    },
}

#[derive(Clone, Copy, ValueEnum)]
enum Order {
    /// Per base row: A, AB_1..AB_D, [BA_1..BA_D], B (SALib's order).
    Salib,
    /// Whole matrices one after the other: A, B, AB_1..AB_D, [BA_1..BA_D].
    Blocks,
}

impl From<Order> for RowOrder {
    fn from(o: Order) -> RowOrder {
        match o {
            Order::Salib => RowOrder::Salib,
            Order::Blocks => RowOrder::Blocks,
        }
    }
}

/// An error with the exit code it maps to; code 0 ends quietly (a closed stdout).
struct Failure {
    code: u8,
    message: String,
}

impl From<RunError> for Failure {
    fn from(e: RunError) -> Failure {
        Failure {
            code: e.exit_code() as u8,
            message: e.to_string(),
        }
    }
}

impl From<PlanError> for Failure {
    fn from(e: PlanError) -> Failure {
        invalid(e.0)
    }
}

impl From<LockError> for Failure {
    fn from(e: LockError) -> Failure {
        runtime(e.to_string())
    }
}

fn invalid(message: impl Into<String>) -> Failure {
    Failure {
        code: 2,
        message: message.into(),
    }
}

fn runtime(message: impl Into<String>) -> Failure {
    Failure {
        code: 1,
        message: message.into(),
    }
}

/// Writes to stdout; a closed pipe (`| head`) ends the command quietly.
fn print(text: &str) -> Result<(), Failure> {
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|_| out.flush()) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Err(Failure {
            code: 0,
            message: String::new(),
        }),
        Err(e) => Err(runtime(format!("cannot write to standard output: {e}"))),
    }
}

/// A message on stderr (never fails: a closed stderr loses it).
fn note(message: &str) {
    let _ = writeln!(std::io::stderr(), "flexsa: {message}");
}

/// What `simulate` prints: the outputs, the validity flag, the integration counters, the design.
#[derive(serde::Serialize)]
struct SimulateReport<'a> {
    #[serde(flatten)]
    outputs: ArmOutputs,
    stats: SimStats,
    params: &'a ArmParams,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Run {
            study,
            files,
            quiet,
            shard,
            html,
            no_html,
        } => plan(study.as_deref(), files, quiet, shard.as_deref()).and_then(|p| {
            let html = (p.shard.is_none() && !no_html)
                .then(|| html.unwrap_or_else(|| html::default_path(&p.report)));
            cmd_run(&p, html.as_deref())
        }),
        Command::Html {
            report,
            output,
            store,
        } => cmd_html(&report, output, store),
        Command::Sample {
            study,
            output,
            order,
        } => cmd_sample(&study, &output, order.into()),
        Command::Analyze {
            study,
            outputs,
            output,
            order,
            threads,
        } => cmd_analyze(&study, &outputs, output, order.into(), threads),
        Command::Validate { study, files } => {
            plan(study.as_deref(), files, true, None).and_then(|p| cmd_validate(&p))
        }
        Command::Simulate {
            study,
            set,
            history,
            history_dt,
        } => cmd_simulate(study.as_deref(), &set, history.as_deref(), history_dt),
        Command::Compare { reports } => cmd_compare(&reports),
        Command::Export { store, output } => cmd_export(&store, output),
        Command::Merge { output, shards } => cmd_merge(&output, &shards),
        Command::Status { store } => cmd_status(&store),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            if !f.message.is_empty() {
                note(&f.message);
            }
            ExitCode::from(f.code)
        }
    }
}

fn plan(
    study: Option<&Path>,
    files: RunFiles,
    quiet: bool,
    shard: Option<&str>,
) -> Result<RunPlan, Failure> {
    Ok(RunPlan::resolve(RunArgs {
        study,
        output: files.output,
        store: files.store,
        no_store: files.no_store,
        fresh: files.fresh,
        threads: files.threads,
        quiet,
        shard,
    })?)
}

fn load_study(path: &Path) -> Result<Study, Failure> {
    Study::load(path).map_err(|e| invalid(e.to_string()))
}

/// The files a run writes, for the up-front checks.
fn targets(plan: &RunPlan) -> Vec<Target<'_>> {
    let mut t = Vec::new();
    if plan.shard.is_none() {
        t.push(Target {
            path: &plan.report,
            option: plan.report_option,
            in_place: false,
        });
    }
    if let Some(store) = &plan.store {
        t.push(Target {
            path: store,
            option: plan.store_option,
            in_place: true,
        });
    }
    t
}

fn cmd_run(plan: &RunPlan, html_path: Option<&Path>) -> Result<(), Failure> {
    let study = &plan.study;
    let analyses = plan.shard.is_none();
    pipeline::preflight(study, plan.threads, &targets(plan), None, analyses)?;
    if let Some(p) = html_path {
        check_writable(p, "--html", false).map_err(|e| invalid(e.to_string()))?;
    }
    // One run per store and per report at a time (held until the process ends).
    let _store_lock = plan.store.as_deref().map(FileLock::acquire).transpose()?;
    let _report_lock = match plan.shard {
        None => Some(FileLock::acquire(&plan.report)?),
        Some(_) => None,
    };
    interrupt::install(
        "stopping after the simulations in progress; every finished evaluation is kept in the store",
    );
    let bar;
    let observer: &dyn Observer = if plan.quiet {
        &Silent
    } else {
        bar = ProgressBarObserver::new(&study.name);
        &bar
    };
    let part = match plan.shard {
        Some(s) => format!(
            "shard {s}, {} of its ",
            s.base_rows(study.sampling.base_samples).len() * study.evaluations()
                / study.sampling.base_samples
        ),
        None => String::new(),
    };
    note(&format!(
        "study \"{}\": {} factors, {part}{} evaluations; store: {}",
        study.name,
        study.factors.len(),
        study.evaluations(),
        plan.store
            .as_ref()
            .map_or("none (--no-store)".into(), |p| p.display().to_string())
    ));
    let opts = RunOptions {
        threads: plan.threads,
        store: plan.store.as_ref().map(|path| StoreTarget {
            path: path.clone(),
            fresh: plan.fresh,
        }),
        study_text: &plan.study_text,
        command_line: plan.command_line.clone(),
        observer,
        stop: &interrupt::STOP,
    };
    let interrupted = |e: RunError| -> Failure {
        match e {
            RunError::Interrupted { .. } if plan.store.is_some() => Failure {
                code: e.exit_code() as u8,
                message: format!("{e}; to resume, run: {}", plan.resume_command()),
            },
            e => e.into(),
        }
    };
    if let Some(shard) = plan.shard {
        let o = run_shard(study, shard, &opts).map_err(interrupted)?;
        if o.damaged_recomputed > 0 {
            note(&format!(
                "warning: {} stored evaluations were damaged (checksum mismatch) and were computed again",
                o.damaged_recomputed
            ));
        }
        note(&format!(
            "shard {} (base rows {} to {}): {} evaluations ({} computed, {} reused from the store, {} failed) in {:.1} s on {} threads; store: {}; when every shard is done, merge them with: flexsa merge -o MERGED.sqlite SHARD.sqlite...",
            o.shard,
            o.base_rows.start,
            o.base_rows.end - 1,
            o.designs,
            o.computed,
            o.reused,
            o.failed,
            o.wall_s,
            o.threads,
            o.store
        ));
        return Ok(());
    }
    let report = flexsa::sequential::run(study, &opts).map_err(interrupted)?;
    if interrupt::STOP.load(Ordering::SeqCst) {
        // A signal after the analysis: the report is complete, write it and say so.
        note("the signal came after the analysis; writing the report");
    }
    write_string_atomic(&plan.report, &report.to_json()).map_err(|e| {
        runtime(format!(
            "cannot write the report {}: {e}; any previous file there is unchanged{}",
            plan.report.display(),
            if plan.store.is_some() {
                "; every evaluation is in the store: rerun to write the report without recomputing"
            } else {
                ""
            }
        ))
    })?;
    if !report.run.damaged_recomputed.is_empty() {
        note(&format!(
            "warning: {} stored evaluations were damaged (checksum mismatch: {}{}) and were computed again",
            report.run.damaged_recomputed.len(),
            report.run.damaged_recomputed[..report.run.damaged_recomputed.len().min(5)].join("; "),
            if report.run.damaged_recomputed.len() > 5 { "; ..." } else { "" }
        ));
    }
    note(&format!(
        "{} evaluations ({} computed, {} reused from the store, {} failed) in {:.1} s on {} threads; report written to {}",
        report.sampling.evaluations,
        report.run.evaluations_computed,
        report.run.evaluations_reused,
        report.sampling.failed,
        report.run.wall_s,
        report.run.threads,
        plan.report.display()
    ));
    if let Some(check) = &report.model_check {
        for line in check.describe() {
            note(&line);
        }
    }
    if let Some(path) = html_path {
        let json: serde_json::Value =
            serde_json::to_value(&report).expect("a report always serialises");
        write_html(&json, path, plan.store.as_deref())?;
    }
    Ok(())
}

/// Renders and writes the HTML page of `report`; says where and how long it took.
fn write_html(
    report: &serde_json::Value,
    path: &Path,
    store: Option<&Path>,
) -> Result<(), Failure> {
    let start = std::time::Instant::now();
    let page = html::render_with_store(report, store);
    write_page(path, &page, start)
}

/// Writes an HTML page made since `start`, and says so.
fn write_page(path: &Path, page: &str, start: std::time::Instant) -> Result<(), Failure> {
    write_string_atomic(path, page).map_err(|e| {
        runtime(format!(
            "cannot write the HTML report {}: {e}; rerun flexsa html REPORT.json to make it",
            path.display()
        ))
    })?;
    note(&format!(
        "HTML report written to {} ({} kB in {:.1} s)",
        path.display(),
        page.len() / 1000,
        start.elapsed().as_secs_f64()
    ));
    Ok(())
}

fn cmd_html(report: &Path, output: Option<PathBuf>, store: Option<PathBuf>) -> Result<(), Failure> {
    let text = read_limited(report, MAX_REPORT_BYTES)
        .map_err(|e| invalid(format!("cannot read the report {}: {e}", report.display())))?;
    let json: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| invalid(format!("{}: not a JSON report: {e}", report.display())))?;
    compare::check_report(&json).map_err(|why| {
        invalid(format!(
            "{} is not a flexsa report: {why} (reports come from flexsa run or analyze)",
            report.display()
        ))
    })?;
    let path = output.clone().unwrap_or_else(|| html::default_path(report));
    check_writable(
        &path,
        if output.is_some() {
            "-o"
        } else {
            "HTML (default beside the report)"
        },
        false,
    )
    .map_err(|e| invalid(e.to_string()))?;
    if let Some(s) = &store {
        if !s.exists() {
            return Err(invalid(format!(
                "--store {}: no such file; give the study's store (<study>.flexsa.sqlite), or leave --store out for a page without the per-design figures",
                s.display()
            )));
        }
        // A store given by hand must be this report's: its study, complete and undamaged.
        let designs = html::Designs::load(&json, s).map_err(|why| {
            invalid(format!(
                "--store {}: {why}; or leave --store out for a page without the per-design figures",
                s.display()
            ))
        })?;
        let start = std::time::Instant::now();
        return write_page(&path, &html::render(&json, Ok(&designs)), start);
    }
    // Without --store: the store the run recorded, relative to the report or the working directory.
    let store = store.or_else(|| {
        let recorded = PathBuf::from(json.pointer("/run/store")?.as_str()?);
        let beside = report
            .parent()
            .zip(recorded.file_name())
            .map(|(d, f)| d.join(f));
        [beside, Some(recorded)]
            .into_iter()
            .flatten()
            .find(|p| p.exists())
    });
    write_html(&json, &path, store.as_deref())
}

fn cmd_sample(study: &Path, output: &Path, order: RowOrder) -> Result<(), Failure> {
    let study = load_study(study)?;
    let target = Target {
        path: output,
        option: "-o",
        in_place: false,
    };
    let targets = if is_stdout(output) {
        &[][..]
    } else {
        &[target][..]
    };
    pipeline::preflight_files(&study, targets)?;
    let design = study.design().map_err(RunError::from)?;
    for w in design.warnings() {
        note(&format!("warning: {w}"));
    }
    write_output(output, |w| {
        design.write_csv(w, &study.factor_names(), order)
    })
    .map_err(|e| runtime(format!("cannot write {}: {e}", output.display())))?;
    note(&format!(
        "{} designs written to {}",
        design.layout().evaluations(),
        output.display()
    ));
    Ok(())
}

fn cmd_analyze(
    study: &Path,
    outputs: &Path,
    output: Option<PathBuf>,
    order: RowOrder,
    threads: Option<usize>,
) -> Result<(), Failure> {
    let study = load_study(study)?;
    let path = output.clone().unwrap_or_else(|| {
        PathBuf::from(format!(
            "{}.analyze.report.json",
            safe_file_stem(&study.name)
        ))
    });
    let target = Target {
        path: &path,
        option: if output.is_some() {
            "-o"
        } else {
            "report (default from the study name)"
        },
        in_place: false,
    };
    pipeline::preflight(&study, threads, &[target], None, true)?;
    let layout = study.design().map_err(RunError::from)?.layout();
    let rows = layout.evaluations() as u64 + 1;
    let file = open_limited(outputs, rows * MAX_OUTPUTS_CSV_ROW_BYTES).map_err(|e| {
        invalid(format!(
            "--outputs {}: cannot read it: {e}",
            outputs.display()
        ))
    })?;
    let (names, columns) = read_outputs_csv(file, &layout, order)
        .map_err(|e| invalid(format!("--outputs {}: {e}", outputs.display())))?;
    interrupt::install("stopping the analysis");
    let report = pipeline::analyze_external(
        &study,
        &names,
        columns,
        threads,
        &interrupt::STOP,
        std::env::args().collect(),
    )?;
    write_string_atomic(&path, &report.to_json()).map_err(|e| {
        runtime(format!(
            "cannot write the report {}: {e}; any previous file there is unchanged",
            path.display()
        ))
    })?;
    note(&format!(
        "{} evaluations ({} failed or missing); report written to {}",
        report.sampling.evaluations,
        report.sampling.failed,
        path.display()
    ));
    Ok(())
}

fn cmd_validate(plan: &RunPlan) -> Result<(), Failure> {
    let study = &plan.study;
    pipeline::preflight(study, plan.threads, &targets(plan), None, true)?;
    let design = study.design().map_err(RunError::from)?;
    let mut s = String::new();
    let mut line = |text: String| {
        s.push_str(&text);
        s.push('\n');
    };
    line(format!("study \"{}\" is valid", study.name));
    line(format!("factors ({}):", study.factors.len()));
    for f in &study.factors {
        line(format!(
            "  {:<14} -> {:<14} {} ({})",
            f.name, f.field, f.distribution, f.unit
        ));
    }
    let outputs: Vec<String> = study
        .outputs
        .iter()
        .map(|o| format!("{} ({:?})", o.name, o.scale).to_lowercase())
        .collect();
    line(format!("outputs: {}", outputs.join(", ")));
    let layout = design.layout();
    line(format!(
        "sampling: {} base samples, second order {}, {} evaluations",
        layout.base_samples,
        if layout.second_order { "on" } else { "off" },
        layout.evaluations()
    ));
    let workers = pipeline::workers(plan.threads);
    let memory = pipeline::memory_estimate(study, Some(workers));
    line(format!(
        "memory: about {:.1} MB on {workers} thread{} ({} bytes per evaluation)",
        memory.bytes / 1e6,
        if workers == 1 { "" } else { "s" },
        memory.per_evaluation
    ));
    line(format!("report: {}", plan.report.display()));
    let mut reused = 0;
    match &plan.store {
        None => line("store: none (--no-store)".into()),
        Some(path) => {
            let state = pipeline::inspect_store(study, &design, path, plan.fresh)?;
            if let StoreState::Matching {
                usable, damaged, ..
            } = &state
            {
                reused = *usable;
                if !damaged.is_empty() {
                    line(format!(
                        "warning: {} of the store's evaluations are damaged (checksum mismatch: {}); a run computes them again",
                        damaged.len(),
                        flexsa::store::DamagedRow::list(damaged)
                    ));
                }
            }
            line(match state {
                StoreState::New if path.exists() => format!(
                    "store: {} (--fresh: its evaluations will be discarded)",
                    path.display()
                ),
                StoreState::New => format!("store: {} (new)", path.display()),
                StoreState::Matching { stored, usable, .. } => format!(
                    "store: {} ({stored} evaluations stored; a run reuses {usable} and computes {})",
                    path.display(),
                    layout.evaluations() - usable
                ),
            });
        }
    }
    for w in design.warnings() {
        line(format!("warning: {w}"));
    }
    if let Some(check) = flexsa::study::tolerance::check(study) {
        let warning = if check.holds() { "" } else { "warning: " };
        line(format!("{warning}{}", check.describe()));
    }
    if let Some(check) = pipeline::model_check_before_run(study, plan.threads)? {
        for l in check.describe() {
            line(l);
        }
    }
    let t = pipeline::estimate_time(study, &design, reused, plan.threads)?;
    line(format!(
        "estimated time: {:.1} s on {} threads for the {} evaluations to compute ({:.3} ms per evaluation over {} trials)",
        t.total_s,
        t.workers,
        t.to_compute,
        t.per_evaluation_s * 1e3,
        t.trials
    ));
    print(&s)
}

fn cmd_simulate(
    study: Option<&Path>,
    sets: &[String],
    history: Option<&Path>,
    history_dt: f64,
) -> Result<(), Failure> {
    // The study's model settings, so that a design from its report, simulated again with its
    // factor values set, gives the report's numbers.
    let (study, name) = match study {
        Some(p) => (load_study(p)?, p.display().to_string()),
        None => (
            Study::parse(flexsa::study::DEFAULT_STUDY)
                .map_err(|e| runtime(format!("embedded study: {e}")))?,
            "the embedded korayem2013 study".into(),
        ),
    };
    let mut params = match study.model {
        ModelSpec::FlexibleArm { fixed } => fixed,
        _ => {
            return Err(invalid(format!(
            "--study {name}: its model is not the arm (flexible_arm); simulate runs one arm design"
        )))
        }
    };
    for s in sets {
        let (name, value) = s.split_once('=').ok_or_else(|| {
            invalid(format!(
                "--set {s}: expected NAME=VALUE, e.g. --set L1=80cm"
            ))
        })?;
        params
            .set(name.trim(), value.trim())
            .map_err(|e| invalid(format!("--set {s}: {e}")))?;
    }
    params.validate().map_err(|e| invalid(e.to_string()))?;
    // Everything that can fail is checked before the simulation: the interval and the file.
    let history_file = match history {
        Some(path) => {
            let end = params.duration + params.settle;
            if !(history_dt.is_finite() && history_dt >= history::MIN_INTERVAL && history_dt <= end)
            {
                return Err(invalid(format!(
                    "--history-dt: {history_dt} is not allowed; give an interval in s from {} to the simulated span {end}",
                    history::MIN_INTERVAL
                )));
            }
            check_writable(path, "--history", false).map_err(|e| invalid(e.to_string()))?;
            Some(path)
        }
        None => None,
    };
    let (outputs, stats) = simulate_with_stats(&params).map_err(|e| runtime(e.to_string()))?;
    if let Some(path) = history_file {
        let sampled = History::sample(&params, history_dt).map_err(|e| runtime(e.to_string()))?;
        write_atomic(path, |out| sampled.write_csv(out))
            .map_err(|e| runtime(format!("cannot write {}: {e}", path.display())))?;
    }
    let report = SimulateReport {
        outputs,
        stats,
        params: &params,
    };
    let mut text = serde_json::to_string_pretty(&report).expect("outputs serialise");
    text.push('\n');
    print(&text)
}

fn cmd_compare(paths: &[PathBuf]) -> Result<(), Failure> {
    let mut reports = Vec::new();
    for p in paths {
        let text = read_limited(p, MAX_REPORT_BYTES)
            .map_err(|e| invalid(format!("cannot read {}: {e}", p.display())))?;
        let report: serde_json::Value = serde_json::from_str(&text)
            .map_err(|e| invalid(format!("{}: not a JSON report: {e}", p.display())))?;
        compare::check_report(&report).map_err(|why| {
            invalid(format!(
                "{} is not a flexsa report: {why} (reports come from flexsa run or analyze)",
                p.display()
            ))
        })?;
        let label = report["study"]["name"]
            .as_str()
            .map(str::to_string)
            .unwrap_or_else(|| p.display().to_string());
        reports.push(compare::Labelled { label, report });
    }
    print(&compare::markdown(&reports))
}

fn cmd_export(store_path: &Path, output: Option<PathBuf>) -> Result<(), Failure> {
    let store = Store::open_read_only(store_path).map_err(|e| Failure {
        code: e.exit_code() as u8,
        message: e.to_string(),
    })?;
    let path = output.clone().unwrap_or_else(|| {
        let name = store_path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let stem = name
            .strip_suffix(".sqlite")
            .unwrap_or(&name)
            .trim_end_matches(".flexsa");
        PathBuf::from(format!("{}.evaluations.csv", safe_file_stem(stem)))
    });
    let option = if output.is_some() {
        "-o"
    } else {
        "CSV (default from the store name)"
    };
    if !is_stdout(&path) {
        check_writable(&path, option, false).map_err(|e| invalid(e.to_string()))?;
    }
    let mut summary = None;
    write_output(&path, |w| match store.export_csv(w) {
        Ok(s) => {
            summary = Some(s);
            Ok(())
        }
        Err(ExportError::Io(e)) => Err(e),
        Err(ExportError::Store(e)) => Err(std::io::Error::other(e.to_string())),
    })
    .map_err(|e| runtime(format!("cannot export to {}: {e}", path.display())))?;
    let s = summary.expect("a successful export has a summary");
    note(&format!(
        "{} evaluations ({} failed) written to {}",
        s.rows,
        s.failed,
        path.display()
    ));
    Ok(())
}

fn cmd_merge(output: &Path, shards: &[PathBuf]) -> Result<(), Failure> {
    let m = merge(shards, output).map_err(|e| Failure {
        code: e.exit_code() as u8,
        message: e.to_string(),
    })?;
    note(&format!(
        "merged {} stores of study \"{}\" into {}: {} evaluations ({} found in two stores, identical)",
        m.inputs.len(),
        m.study,
        m.output,
        m.evaluations,
        m.duplicates
    ));
    let missing = m.missing_designs();
    if missing > 0 {
        let listed: Vec<String> = m.missing.iter().take(10).map(|r| r.to_string()).collect();
        let more = if m.missing.len() > 10 { "; ..." } else { "" };
        return Err(runtime(format!(
            "{} lacks {missing} of the study's {} designs: {}{more}; run the shards that hold them (flexsa status SHARD says what each lacks) and merge again, or let `flexsa run STUDY --store {}` compute them here",
            m.output,
            m.designs,
            listed.join("; "),
            m.output
        )));
    }
    note(&format!(
        "every design is there; analyse with: flexsa run STUDY --store {}",
        m.output
    ));
    Ok(())
}

fn cmd_status(store: &Path) -> Result<(), Failure> {
    let s = status(store).map_err(|e| Failure {
        code: e.exit_code() as u8,
        message: e.to_string(),
    })?;
    print(&s.to_string())
}
