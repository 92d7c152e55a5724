//! `flexsa simulate`: one arm design, its outputs as JSON (and its history as CSV).

use std::path::Path;

use flexsa::files::{check_writable, write_atomic};
use flexsa::model::{simulate_with_stats, SimulationRecord};
use flexsa::report::history::{self, History};
use flexsa::study::{ModelSpec, Study};

use super::exit::{invalid, runtime, Failure};
use super::{load_study, print};

pub fn cmd_simulate(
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
            Study::embedded().map_err(|e| runtime(e.to_string()))?,
            "the embedded korayem2013 study".into(),
        ),
    };
    if !matches!(study.model, ModelSpec::FlexibleArm { .. }) {
        return Err(invalid(format!(
            "--study {name}: its model is not the arm (flexible_arm); simulate runs one arm design"
        )));
    }
    let mut typed = Vec::with_capacity(sets.len());
    for s in sets {
        let (name, value) = s.split_once('=').ok_or_else(|| {
            invalid(format!(
                "--set {s}: expected NAME=VALUE, e.g. --set L1=80cm"
            ))
        })?;
        typed.push((name.trim(), value.trim()));
    }
    let params = study.typed_design(&typed).map_err(|e| {
        let e = e.to_string();
        // A setting's error names it; the others are the study's.
        match typed
            .iter()
            .any(|(n, v)| e.starts_with(&format!("{n}={v}:")))
        {
            true => invalid(format!("--set {e}")),
            false => invalid(e),
        }
    })?;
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
    let record = SimulationRecord {
        outputs,
        stats,
        params: &params,
    };
    print(&record.to_json())
}
