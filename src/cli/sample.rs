//! `flexsa sample`: the design as CSV, for a model run elsewhere.

use std::path::Path;

use flexsa::files::{is_stdout, write_output};
use flexsa::pipeline::{self, RunError, Target};
use flexsa::sampling::{write_points_csv, RowOrder};

use super::exit::{runtime, Failure};
use super::{load_study, note};

pub fn cmd_sample(study: &Path, output: &Path, order: RowOrder) -> Result<(), Failure> {
    let study = load_study(study)?;
    let target = Target {
        path: output,
        option: "-o",
        in_place: false,
    };
    let targets = if is_stdout(output) {
        &[][..]
    } else {
        &[target][..]
    };
    pipeline::preflight_files(&study, targets)?;
    if study.chaos.is_some() {
        // The expansion's runs: analyse their outputs with `flexsa analyze --given`.
        let points = study
            .chaos_sample(study.sampling.base_samples)
            .map_err(RunError::from)?;
        write_output(output, |w| {
            write_points_csv(w, &study.factor_names(), &points)
        })
        .map_err(|e| runtime(format!("cannot write {}: {e}", output.display())))?;
        note(&format!(
            "{} runs of the expansion written to {}; analyse their outputs with: flexsa analyze --given {} --outputs OUTPUTS.csv STUDY",
            study.sampling.base_samples,
            output.display(),
            output.display()
        ));
        return Ok(());
    }
    let design = study.design().map_err(RunError::from)?;
    for w in design.warnings() {
        note(&format!("warning: {w}"));
    }
    write_output(output, |w| {
        design.write_csv(w, &study.factor_names(), order)
    })
    .map_err(|e| runtime(format!("cannot write {}: {e}", output.display())))?;
    note(&format!(
        "{} designs written to {}",
        design.layout().evaluations(),
        output.display()
    ));
    Ok(())
}
