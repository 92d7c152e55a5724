//! `flexsa`: the command line over the library. Exit codes: 0 success, 1 runtime failure,
//! 2 invalid input; messages go to stderr.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use clap::{Parser, Subcommand, ValueEnum};

use flexsa::batch::{Evaluator, Observer, ProgressBarObserver, Silent, StudyEvaluator};
use flexsa::model::{simulate_with_stats, ArmOutputs, ArmParams, SimStats};
use flexsa::pipeline::{self, RunError};
use flexsa::report::compare;
use flexsa::report::history::{self, History};
use flexsa::sampling::{read_outputs_csv, RowOrder};
use flexsa::study::{Study, DEFAULT_STUDY};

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

#[derive(Subcommand)]
enum Command {
    /// Sample, evaluate in parallel, analyse and write the report (default study: korayem2013).
    Run {
        /// Study definition (JSON); without it the embedded korayem2013 study runs.
        study: Option<PathBuf>,
        /// Report path [default: <study name>.report.json in the working directory].
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// Worker threads [default: all cores].
        #[arg(long)]
        threads: Option<usize>,
        /// No progress bar.
        #[arg(short, long)]
        quiet: bool,
    },
    /// Write the study's design (factor values, SI) as CSV with a header row.
    Sample {
        study: PathBuf,
        #[arg(short, long)]
        output: PathBuf,
        /// Row order: salib (per base row: A, AB_1..AB_D, [BA_1..BA_D], B) or blocks.
        #[arg(long, value_enum, default_value_t = Order::Salib)]
        order: Order,
    },
    /// Analyse outputs computed elsewhere for the study's design (CSV, header row of output names).
    Analyze {
        study: PathBuf,
        /// Outputs CSV, rows in the design's order.
        #[arg(long)]
        outputs: PathBuf,
        #[arg(short, long)]
        output: Option<PathBuf>,
        #[arg(long, value_enum, default_value_t = Order::Salib)]
        order: Order,
        #[arg(long)]
        threads: Option<usize>,
    },
    /// Check a study and print what it would run, with a time estimate from trial simulations.
    Validate {
        study: PathBuf,
        #[arg(long)]
        threads: Option<usize>,
    },
    /// Simulate one arm design with the defaults, changed by --set NAME=VALUE; prints JSON.
    Simulate {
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
        #[arg(required = true)]
        reports: Vec<PathBuf>,
    },
}

#[derive(Clone, Copy, ValueEnum)]
enum Order {
    Salib,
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

/// An error with the exit code it maps to.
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

/// What `simulate` prints: the outputs, the validity flag, the integration counters, the design.
#[derive(serde::Serialize)]
struct SimulateReport<'a> {
    #[serde(flatten)]
    outputs: ArmOutputs,
    stats: SimStats,
    params: &'a ArmParams,
}

static STOP: AtomicBool = AtomicBool::new(false);

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Run {
            study,
            output,
            threads,
            quiet,
        } => cmd_run(study.as_deref(), output, threads, quiet),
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
        Command::Validate { study, threads } => cmd_validate(&study, threads),
        Command::Simulate {
            set,
            history,
            history_dt,
        } => cmd_simulate(&set, history.as_deref(), history_dt),
        Command::Compare { reports } => cmd_compare(&reports),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            eprintln!("flexsa: {}", f.message);
            ExitCode::from(f.code)
        }
    }
}

fn load_study(path: &Path) -> Result<Study, Failure> {
    Study::load(path).map_err(|e| invalid(e.to_string()))
}

fn write_file(path: &Path, text: &str) -> Result<(), Failure> {
    std::fs::write(path, text).map_err(|e| runtime(format!("cannot write {}: {e}", path.display())))
}

fn report_path(output: Option<PathBuf>, study: &Study) -> PathBuf {
    output.unwrap_or_else(|| PathBuf::from(format!("{}.report.json", study.name)))
}

fn cmd_run(
    study: Option<&Path>,
    output: Option<PathBuf>,
    threads: Option<usize>,
    quiet: bool,
) -> Result<(), Failure> {
    let study = match study {
        Some(p) => load_study(p)?,
        None => Study::parse(DEFAULT_STUDY).map_err(|e| invalid(format!("embedded study: {e}")))?,
    };
    let path = report_path(output, &study);
    // The first Ctrl-C stops the batch cleanly; a second one ends the process at once.
    let _ = ctrlc::set_handler(|| {
        if STOP.swap(true, Ordering::SeqCst) {
            std::process::exit(130);
        }
        eprintln!("\nflexsa: stopping after the simulations in progress (Ctrl-C again to abort)");
    });
    let bar;
    let observer: &dyn Observer = if quiet {
        &Silent
    } else {
        bar = ProgressBarObserver::new(&study.name);
        &bar
    };
    eprintln!(
        "flexsa: study \"{}\": {} factors, {} evaluations",
        study.name,
        study.factors.len(),
        study.evaluations()
    );
    let report = pipeline::run(&study, threads, observer, &STOP)?;
    write_file(&path, &report.to_json())?;
    eprintln!(
        "flexsa: {} evaluations ({} failed) in {:.1} s on {} threads; report written to {}",
        report.sampling.evaluations,
        report.sampling.failed,
        report.run.wall_s,
        report.run.threads,
        path.display()
    );
    Ok(())
}

fn cmd_sample(study: &Path, output: &Path, order: RowOrder) -> Result<(), Failure> {
    let study = load_study(study)?;
    let design = pipeline::design(&study)?;
    for w in design.warnings() {
        eprintln!("flexsa: warning: {w}");
    }
    let file = std::fs::File::create(output)
        .map_err(|e| runtime(format!("cannot write {}: {e}", output.display())))?;
    let mut w = std::io::BufWriter::new(file);
    design
        .write_csv(&mut w, &study.factor_names(), order)
        .and_then(|_| w.flush())
        .map_err(|e| runtime(format!("cannot write {}: {e}", output.display())))?;
    eprintln!(
        "flexsa: {} designs written to {}",
        design.layout().evaluations(),
        output.display()
    );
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
    let layout = pipeline::design(&study)?.layout();
    let file = std::fs::File::open(outputs)
        .map_err(|e| invalid(format!("cannot read {}: {e}", outputs.display())))?;
    let (names, columns) = read_outputs_csv(file, &layout, order)
        .map_err(|e| invalid(format!("{}: {e}", outputs.display())))?;
    let report = pipeline::analyze_external(&study, &names, columns, threads)?;
    let path = report_path(output, &study);
    write_file(&path, &report.to_json())?;
    eprintln!("flexsa: report written to {}", path.display());
    Ok(())
}

fn cmd_validate(path: &Path, threads: Option<usize>) -> Result<(), Failure> {
    let study = load_study(path)?;
    let design = pipeline::design(&study)?;
    println!("study \"{}\" is valid", study.name);
    println!("factors ({}):", study.factors.len());
    for f in &study.factors {
        println!(
            "  {:<14} -> {:<14} {:?} ({})",
            f.name, f.field, f.distribution, f.unit
        );
    }
    let outputs: Vec<String> = study
        .outputs
        .iter()
        .map(|o| format!("{} ({:?})", o.name, o.scale).to_lowercase())
        .collect();
    println!("outputs: {}", outputs.join(", "));
    let layout = design.layout();
    println!(
        "sampling: {} base samples, second order {}, {} evaluations",
        layout.base_samples,
        if layout.second_order { "on" } else { "off" },
        layout.evaluations()
    );
    for w in design.warnings() {
        println!("warning: {w}");
    }
    // Time a handful of designs spread over the sample, one at a time.
    let evaluator = StudyEvaluator::new(&study);
    let trials = 8.min(layout.evaluations());
    let mut out = vec![0.0; evaluator.output_names().len()];
    let start = Instant::now();
    for t in 0..trials {
        let k = t * layout.evaluations() / trials;
        evaluator.evaluate(design.point(k), &mut out);
    }
    let per = start.elapsed().as_secs_f64() / trials as f64;
    let (_, workers) = pipeline::with_threads(threads, || ())?;
    println!(
        "estimated time: {:.1} s on {workers} threads ({:.3} ms per evaluation over {trials} trials)",
        per * layout.evaluations() as f64 / workers as f64,
        per * 1e3
    );
    Ok(())
}

fn cmd_simulate(sets: &[String], history: Option<&Path>, history_dt: f64) -> Result<(), Failure> {
    let mut params = ArmParams::default();
    for s in sets {
        let (name, value) = s.split_once('=').ok_or_else(|| {
            invalid(format!(
                "--set {s}: expected NAME=VALUE, e.g. --set L1=80cm"
            ))
        })?;
        params
            .set(name.trim(), value.trim())
            .map_err(|e| invalid(e.to_string()))?;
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
            Some(PendingFile::create(path).map_err(|e| invalid(e.to_string()))?)
        }
        None => None,
    };
    let (outputs, stats) = simulate_with_stats(&params).map_err(|e| runtime(e.to_string()))?;
    if let Some(file) = history_file {
        let sampled = History::sample(&params, history_dt).map_err(|e| runtime(e.to_string()))?;
        file.write_with(|out| sampled.write_csv(out))
            .map_err(|e| runtime(e.to_string()))?;
    }
    let report = SimulateReport {
        outputs,
        stats,
        params: &params,
    };
    println!(
        "{}",
        serde_json::to_string_pretty(&report).expect("outputs serialise")
    );
    Ok(())
}

fn cmd_compare(paths: &[PathBuf]) -> Result<(), Failure> {
    let mut reports = Vec::new();
    for p in paths {
        let text = std::fs::read_to_string(p)
            .map_err(|e| invalid(format!("cannot read {}: {e}", p.display())))?;
        let report: serde_json::Value = serde_json::from_str(&text)
            .map_err(|e| invalid(format!("{}: not a JSON report: {e}", p.display())))?;
        let label = report["study"]["name"]
            .as_str()
            .map(str::to_string)
            .unwrap_or_else(|| p.display().to_string());
        reports.push(compare::Labelled { label, report });
    }
    print!("{}", compare::markdown(&reports));
    Ok(())
}

/// A file written whole or not at all: a temporary file beside the target, created up front (so
/// an unwritable place fails before any work), filled, synced and renamed over the target.
struct PendingFile {
    target: PathBuf,
    temporary: PathBuf,
    file: std::fs::File,
}

impl PendingFile {
    fn create(target: &Path) -> Result<PendingFile, String> {
        let name = target
            .file_name()
            .ok_or_else(|| format!("{}: not a file path", target.display()))?;
        let directory = match target.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        if target.is_dir() {
            return Err(format!(
                "{}: is a directory; give a file path",
                target.display()
            ));
        }
        let temporary = directory.join(format!(
            ".{}.{}.tmp",
            name.to_string_lossy(),
            std::process::id()
        ));
        let file = std::fs::File::create(&temporary)
            .map_err(|e| format!("cannot write {}: {e}", target.display()))?;
        Ok(PendingFile {
            target: target.to_path_buf(),
            temporary,
            file,
        })
    }

    fn write_with(
        self,
        fill: impl FnOnce(&mut std::io::BufWriter<&std::fs::File>) -> std::io::Result<()>,
    ) -> Result<(), String> {
        let result = (|| {
            let mut out = std::io::BufWriter::new(&self.file);
            fill(&mut out)?;
            out.flush()?;
            drop(out);
            self.file.sync_all()?;
            std::fs::rename(&self.temporary, &self.target)
        })();
        result.map_err(|e| {
            let _ = std::fs::remove_file(&self.temporary);
            format!("cannot write {}: {e}", self.target.display())
        })
    }
}

impl Drop for PendingFile {
    fn drop(&mut self) {
        // Gone after a successful rename; removed when the work failed before writing.
        let _ = std::fs::remove_file(&self.temporary);
    }
}
