//! `flexsa simulate`: one arm design, its outputs as JSON (and its history as CSV).

use std::path::Path;

use flexsa::files::{check_writable, write_atomic};
use flexsa::model::{simulate_with_stats, SimulationRecord};
use flexsa::report::history::{self, History};
use flexsa::study::{derived, ModelSpec, Study};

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
    let mut params = match &study.model {
        ModelSpec::FlexibleArm { fixed } => fixed.clone(),
        _ => {
            return Err(invalid(format!(
            "--study {name}: its model is not the arm (flexible_arm); simulate runs one arm design"
        )))
        }
    };
    // A study's variables (factors only its derived fields read) take their median unless
    // --set gives them; its derived fields follow, except those --set gives directly.
    let mut variables: Vec<f64> = study.factors.iter().map(derived::median).collect();
    let mut given: Vec<String> = Vec::new();
    for s in sets {
        let (name, value) = s.split_once('=').ok_or_else(|| {
            invalid(format!(
                "--set {s}: expected NAME=VALUE, e.g. --set L1=80cm"
            ))
        })?;
        let name = name.trim();
        if let Some(i) = study
            .factors
            .iter()
            .position(|f| f.field.is_none() && f.name == name)
        {
            variables[i] = value.trim().parse::<f64>().map_err(|_| {
                invalid(format!(
                    "--set {s}: {name} is a variable of the study's derived fields, a plain number"
                ))
            })?;
            continue;
        }
        params
            .set(name, value.trim())
            .map_err(|e| invalid(format!("--set {s}: {e}")))?;
        given.push(name.to_string());
    }
    if !study.derived.is_empty() {
        // A factor that drives a field reads the design's value of it.
        for (v, f) in variables.iter_mut().zip(&study.factors) {
            if let Some(field) = &f.field {
                *v = params.get_value(field).unwrap_or(*v);
            }
        }
        study
            .derived
            .apply_except(&mut params, &variables, &|f| given.iter().any(|g| g == f))
            .map_err(|e| invalid(format!("--study {name}: {e}")))?;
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
    let record = SimulationRecord {
        outputs,
        stats,
        params: &params,
    };
    print(&record.to_json())
}
