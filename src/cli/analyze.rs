//! `flexsa analyze`: the indices of an outside model's outputs.

use std::path::{Path, PathBuf};

use flexsa::files::{open_limited, safe_file_stem, write_string_atomic, MAX_OUTPUTS_CSV_ROW_BYTES};
use flexsa::interrupt;
use flexsa::pipeline::{self, RunError, Target};
use flexsa::sampling::{read_columns_csv, read_outputs_csv, RowOrder};

use super::exit::{invalid, runtime, Failure};
use super::{load_study, note};

/// The report's path: `-o`, else `<name>.analyze.report.json` in the working directory (so it
/// never replaces a `run` report).
fn report_path(study: &flexsa::study::Study, output: Option<&Path>) -> PathBuf {
    output.map(Path::to_path_buf).unwrap_or_else(|| {
        PathBuf::from(format!(
            "{}.analyze.report.json",
            safe_file_stem(&study.name)
        ))
    })
}

/// Writes the report atomically: on failure any previous file there is unchanged.
fn write_report(path: &Path, report: &flexsa::report::Report) -> Result<(), Failure> {
    write_string_atomic(path, &report.to_json()).map_err(|e| {
        runtime(format!(
            "cannot write the report {}: {e}; any previous file there is unchanged",
            path.display()
        ))
    })
}

fn report_target(path: &Path, given: bool) -> Target<'_> {
    Target {
        path,
        option: if given {
            "-o"
        } else {
            "report (default from the study name)"
        },
        in_place: false,
    }
}

/// Rows `flexsa analyze --given` reads at most.
const MAX_GIVEN_ROWS: usize = 1 << 20;

/// `flexsa analyze --given X.csv --outputs Y.csv`: the polynomial chaos expansion fitted to any
/// sample of the study's factors.
pub fn cmd_analyze_given(
    study: &Path,
    given: &Path,
    outputs: &Path,
    output: Option<PathBuf>,
    threads: Option<usize>,
) -> Result<(), Failure> {
    let study = load_study(study)?;
    let path = report_path(&study, output.as_deref());
    let target = report_target(&path, output.is_some());
    pipeline::preflight(&study, threads, &[target], None, false)?;
    let read = |file: &Path, option: &str, column: &str| {
        let limit = (MAX_GIVEN_ROWS as u64 + 1) * MAX_OUTPUTS_CSV_ROW_BYTES;
        let f = open_limited(file, limit)
            .map_err(|e| invalid(format!("{option} {}: cannot read it: {e}", file.display())))?;
        read_columns_csv(
            f,
            column,
            MAX_GIVEN_ROWS,
            &format!("the {MAX_GIVEN_ROWS} rows flexsa reads"),
        )
        .map_err(|e| invalid(format!("{option} {}: {e}", file.display())))
    };
    let (factor_names, factor_columns) = read(given, "--given", "factor")?;
    let (names, columns) = read(outputs, "--outputs", "output")?;
    let points = flexsa::chaos::given_points(&study, &factor_names, &factor_columns)
        .map_err(|e| invalid(format!("--given {}: {e}", given.display())))?;
    let runs = factor_columns.first().map_or(0, Vec::len);
    let rows = columns.first().map_or(0, Vec::len);
    if rows != runs {
        return Err(invalid(format!(
            "--outputs {}: {rows} rows, but --given {} has {runs}; give one row of outputs per row of factor values, in the same order",
            outputs.display(),
            given.display()
        )));
    }
    interrupt::install("stopping the analysis");
    let report = flexsa::chaos::analyze_given(
        &study,
        points,
        &names,
        columns,
        threads,
        &interrupt::STOP,
        std::env::args().collect(),
    )?;
    write_report(&path, &report)?;
    note(&format!(
        "{} runs ({} failed or missing), indices from a polynomial chaos expansion; report written to {}",
        report.sampling.evaluations,
        report.sampling.failed,
        path.display()
    ));
    Ok(())
}

pub fn cmd_analyze(
    study: &Path,
    outputs: &Path,
    output: Option<PathBuf>,
    order: RowOrder,
    threads: Option<usize>,
) -> Result<(), Failure> {
    let study = load_study(study)?;
    let path = report_path(&study, output.as_deref());
    let target = report_target(&path, output.is_some());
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
    write_report(&path, &report)?;
    note(&format!(
        "{} evaluations ({} failed or missing); report written to {}",
        report.sampling.evaluations,
        report.sampling.failed,
        path.display()
    ));
    Ok(())
}
