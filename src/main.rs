//! `flexsa`: the command line over the library. Each command is a file of [`cli`] that
//! resolves its arguments (for `run` and `validate`, into a [`cli::plan::RunPlan`]) and calls
//! the library; every error ends with its exit code from [`flexsa::exit`] (`flexsa --help` lists
//! them) and its message on stderr.

mod cli;

use std::process::ExitCode;

use clap::Parser;

use cli::args::{Cli, Command};
use flexsa::report::html;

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
        } => cli::plan(study.as_deref(), files, quiet, shard.as_deref()).and_then(|p| {
            let html = (p.shard.is_none() && !no_html)
                .then(|| html.unwrap_or_else(|| html::default_path(&p.report)));
            cli::run::cmd_run(&p, html.as_deref())
        }),
        Command::Optimize {
            study,
            output,
            store,
            no_store,
            threads,
        } => cli::optimize::plan(&study, output, store, no_store, threads)
            .and_then(|p| cli::optimize::cmd_optimize(&p)),
        Command::Html {
            report,
            output,
            store,
        } => cli::html::cmd_html(&report, output, store),
        Command::Sample {
            study,
            output,
            order,
        } => cli::sample::cmd_sample(&study, &output, order.into()),
        Command::Analyze {
            study,
            outputs,
            given,
            output,
            order,
            threads,
        } => match given {
            Some(given) => {
                cli::analyze::cmd_analyze_given(&study, &given, &outputs, output, threads)
            }
            None => cli::analyze::cmd_analyze(&study, &outputs, output, order.into(), threads),
        },
        Command::Validate { study, files } => cli::plan(study.as_deref(), files, true, None)
            .and_then(|p| cli::validate::cmd_validate(&p)),
        Command::Simulate {
            study,
            set,
            history,
            history_dt,
        } => cli::simulate::cmd_simulate(study.as_deref(), &set, history.as_deref(), history_dt),
        Command::Compare { reports } => cli::compare::cmd_compare(&reports),
        Command::Export { store, output } => cli::export::cmd_export(&store, output),
        Command::Merge { output, shards } => cli::merge::cmd_merge(&output, &shards),
        Command::Status { store } => cli::status::cmd_status(&store),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            if !f.message.is_empty() {
                cli::note(&f.message);
            }
            ExitCode::from(f.code)
        }
    }
}
