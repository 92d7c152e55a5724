//! `flexsa analyze`: the indices of an outside model's outputs.

use std::path::{Path, PathBuf};

use flexsa::files::{open_limited, safe_file_stem, write_string_atomic, MAX_OUTPUTS_CSV_ROW_BYTES};
use flexsa::interrupt;
use flexsa::pipeline::{self, RunError, Target};
use flexsa::sampling::{read_outputs_csv, RowOrder};

use super::exit::{invalid, runtime, Failure};
use super::{load_study, note};

pub fn cmd_analyze(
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
