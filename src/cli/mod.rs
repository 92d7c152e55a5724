//! The command line's own parts (kept out of the library, as ripgrep keeps `flags/`): the
//! arguments ([`args`]), `run`'s and `validate`'s resolved into a plan ([`plan`]), how a command
//! ends ([`exit`]), and one file per command.

pub mod analyze;
pub mod args;
pub mod compare;
pub mod exit;
pub mod export;
pub mod html;
pub mod merge;
pub mod optimize;
pub mod plan;
pub mod run;
pub mod sample;
pub mod simulate;
pub mod status;
pub mod validate;

use std::io::Write;
use std::path::Path;

use flexsa::study::Study;
use plan::{RunArgs, RunPlan};

use args::RunFiles;
use exit::{invalid, runtime, Failure};

/// Writes to stdout; a closed pipe (`| head`) ends the command quietly.
pub fn print(text: &str) -> Result<(), Failure> {
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|_| out.flush()) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Err(Failure {
            code: flexsa::exit::DONE as u8,
            message: String::new(),
        }),
        Err(e) => Err(runtime(format!("cannot write to standard output: {e}"))),
    }
}

/// A message on stderr (never fails: a closed stderr loses it).
pub fn note(message: &str) {
    let _ = writeln!(std::io::stderr(), "flexsa: {message}");
}

/// `run`'s and `validate`'s arguments resolved into a [`RunPlan`] (paths, store, threads).
pub fn plan(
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

/// A study file, loaded and validated; a refusal is bad input (exit 2).
pub fn load_study(path: &Path) -> Result<Study, Failure> {
    Study::load(path).map_err(|e| invalid(e.to_string()))
}
