//! flexsa command line: a thin layer over the library.

use clap::{Parser, Subcommand};
use flexsa::model::{simulate_with_stats, ArmOutputs, ArmParams, ParamError, SimStats};
use serde::Serialize;

/// What `simulate` prints: the outputs, the validity flag, the integration counters, the design.
#[derive(Serialize)]
struct SimulateReport<'a> {
    #[serde(flatten)]
    outputs: ArmOutputs,
    stats: SimStats,
    params: &'a ArmParams,
}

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
    /// Simulate one design and print its outputs as one JSON object.
    Simulate {
        /// NAME=VALUE, repeatable; SI values, lengths may carry m/cm/mm, theta_end in degrees "90,90".
        #[arg(long = "set", value_name = "NAME=VALUE")]
        set: Vec<String>,
    },
}

fn parse_design(assignments: &[String]) -> Result<ArmParams, ParamError> {
    let mut params = ArmParams::default();
    for assignment in assignments {
        let (name, value) = assignment
            .split_once('=')
            .ok_or_else(|| ParamError::OutOfRange {
                field: assignment.clone(),
                value: String::new(),
                allowed: "NAME=VALUE".to_string(),
            })?;
        params.set(name.trim(), value)?;
    }
    params.validate()?;
    Ok(params)
}

fn main() {
    let cli = Cli::parse();
    match cli.command {
        Command::Simulate { set } => {
            let params = parse_design(&set).unwrap_or_else(|e| {
                eprintln!("flexsa simulate: {e}");
                std::process::exit(2);
            });
            match simulate_with_stats(&params) {
                Ok((outputs, stats)) => {
                    let report = SimulateReport {
                        outputs,
                        stats,
                        params: &params,
                    };
                    println!("{}", serde_json::to_string(&report).expect("serialisable"));
                }
                Err(e) => {
                    eprintln!("flexsa simulate: {e}");
                    std::process::exit(1);
                }
            }
        }
    }
}
