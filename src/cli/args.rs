//! What the command line takes: the arguments clap parses, before any of them is resolved.

use std::path::PathBuf;

use clap::{Parser, Subcommand, ValueEnum};

use flexsa::sampling::RowOrder;

#[derive(Parser)]
#[command(
    name = "flexsa",
    version,
    about = "Sobol sensitivity analysis of a two-link flexible arm",
    after_help = flexsa::exit::help()
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

/// The options `run` and `validate` share: the files a run writes and its threads.
#[derive(clap::Args)]
pub struct RunFiles {
    /// Report path [default: <study name>.report.json in the working directory].
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Evaluation store [default: <study name>.flexsa.sqlite beside the report].
    #[arg(long, conflicts_with = "no_store")]
    pub store: Option<PathBuf>,
    /// Keep no store: nothing survives a stop, nothing is reused.
    #[arg(long)]
    pub no_store: bool,
    /// Discard the store's evaluations first (also those of another study).
    #[arg(long, conflicts_with = "no_store")]
    pub fresh: bool,
    /// Worker threads, 1 to 4 per core (at least 64) [default: all cores].
    #[arg(long)]
    pub threads: Option<usize>,
}

#[derive(Subcommand)]
pub enum Command {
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
    /// Answer the study's `optimize` question alone (one recommended design per mass budget),
    /// starting from the sampled designs in its store; writes the answer as JSON.
    Optimize {
        /// Study definition (JSON) with an `optimize` section.
        study: PathBuf,
        /// Answer path [default: <study name>.optimize.json in the working directory].
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// Evaluation store [default: <study name>.flexsa.sqlite beside the answer].
        #[arg(long, conflicts_with = "no_store")]
        store: Option<PathBuf>,
        /// Keep no store: start from the box's centre, keep nothing.
        #[arg(long)]
        no_store: bool,
        /// Worker threads (the budgets run in parallel) [default: all cores].
        #[arg(long)]
        threads: Option<usize>,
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
        /// Outputs CSV, rows in the design's order (with --given: in the order of its rows).
        #[arg(long)]
        outputs: PathBuf,
        /// Factor values CSV (a header of the study's factor names, SI values, one row per run):
        /// fit the polynomial chaos expansion to this sample instead of the study's design.
        #[arg(long, value_name = "X.csv")]
        given: Option<PathBuf>,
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
pub enum Order {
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
