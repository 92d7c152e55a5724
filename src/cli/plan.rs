//! One resolve step from what was typed to what will run: the study, the files it reads and
//! writes, the store and its mode, the thread count. `run` and `validate` share it, so
//! `validate` checks and prints exactly what `run` would do.

use std::path::{Path, PathBuf};

use flexsa::files::safe_file_stem;
use flexsa::sampling::{Shard, ShardSpec};
use flexsa::study::{Study, DEFAULT_STUDY};

/// What `run` (or `validate`) will do, resolved from the command line.
pub struct RunPlan {
    pub study: Study,
    /// The study file's text (the embedded default's for `run` without a file).
    pub study_text: String,
    /// The report path: `-o`, or `<safe name>.report.json` in the working directory.
    pub report: PathBuf,
    /// The store path: `--store`, or `<safe name>.flexsa.sqlite` beside the report; `None`
    /// with `--no-store`.
    pub store: Option<PathBuf>,
    /// How the report and store paths were chosen, for messages (`-o`, `--store`, or the
    /// default from the study name).
    pub report_option: &'static str,
    pub store_option: &'static str,
    pub fresh: bool,
    pub threads: Option<usize>,
    pub quiet: bool,
    /// `--shard`: evaluate this shard only, into its own store, and write no report.
    pub shard: Option<Shard>,
    /// The command as typed, for the report's provenance.
    pub command_line: Vec<String>,
}

/// The command line's words for a run, before resolution.
pub struct RunArgs<'a> {
    pub study: Option<&'a Path>,
    pub output: Option<PathBuf>,
    pub store: Option<PathBuf>,
    pub no_store: bool,
    pub fresh: bool,
    pub threads: Option<usize>,
    pub quiet: bool,
    /// `--shard I/N` or `--shard slurm`, as typed.
    pub shard: Option<&'a str>,
}

/// An input error: the message names the argument (exit code 2).
pub struct PlanError(pub String);

impl RunPlan {
    pub fn resolve(args: RunArgs) -> Result<RunPlan, PlanError> {
        let (study, study_text) = match args.study {
            Some(p) => {
                let study = Study::load(p).map_err(|e| PlanError(e.to_string()))?;
                let text = flexsa::files::read_limited(p, flexsa::files::MAX_STUDY_BYTES)
                    .unwrap_or_default();
                (study, text)
            }
            None => (
                Study::embedded().map_err(|e| PlanError(e.to_string()))?,
                DEFAULT_STUDY.to_string(),
            ),
        };
        let shard = args
            .shard
            .map(|spec| -> Result<Shard, PlanError> {
                if study.chaos.is_some() {
                    return Err(PlanError(format!(
                        "--shard {spec}: not available with analysis.method \"pce\" (its runs are few: base_samples); run the study whole"
                    )));
                }
                let shard = ShardSpec::parse(spec)
                    .and_then(|s| s.resolve(|name| std::env::var(name).ok()))
                    .map_err(|e| PlanError(e.to_string()))?;
                shard
                    .check_for(study.sampling.base_samples)
                    .map_err(|e| PlanError(e.to_string()))?;
                Ok(shard)
            })
            .transpose()?;
        let stem = match &shard {
            Some(s) => s.store_stem(&safe_file_stem(&study.name)),
            None => safe_file_stem(&study.name),
        };
        let report_option = if args.output.is_some() {
            "-o"
        } else {
            "report (default from the study name)"
        };
        let store_option = if args.store.is_some() {
            "--store"
        } else {
            "store (default from the study name)"
        };
        let report = args
            .output
            .unwrap_or_else(|| PathBuf::from(format!("{stem}.report.json")));
        let store = if args.no_store {
            None
        } else {
            Some(args.store.unwrap_or_else(|| {
                let name = format!("{stem}.flexsa.sqlite");
                match report.parent() {
                    Some(dir) if !dir.as_os_str().is_empty() => dir.join(name),
                    _ => PathBuf::from(name),
                }
            }))
        };
        if store.as_deref() == Some(report.as_path()) {
            return Err(PlanError(format!(
                "--store {}: the store and the report (-o) must be different files",
                report.display()
            )));
        }
        Ok(RunPlan {
            study,
            study_text,
            report,
            store,
            report_option,
            store_option,
            fresh: args.fresh,
            threads: args.threads,
            quiet: args.quiet,
            shard,
            command_line: std::env::args().collect(),
        })
    }

    /// The command that resumes this run: the same one, without `--fresh`.
    pub fn resume_command(&self) -> String {
        let words: Vec<String> = self
            .command_line
            .iter()
            .enumerate()
            .filter(|(i, w)| *i > 0 && w.as_str() != "--fresh")
            .map(|(_, w)| shell_quote(w))
            .collect();
        format!("flexsa {}", words.join(" "))
    }
}

/// `word` quoted for a POSIX shell when it needs it.
pub fn shell_quote(word: &str) -> String {
    if !word.is_empty()
        && word
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || "-_./=:,+@%".contains(c))
    {
        word.to_string()
    } else {
        format!("'{}'", word.replace('\'', "'\\''"))
    }
}
