//! `flexsa html`: the HTML page of an existing JSON report.

use std::path::{Path, PathBuf};

use flexsa::files::{check_writable, read_limited, MAX_REPORT_BYTES};
use flexsa::report::{compare, html};

use super::exit::{invalid, Failure};
use super::run::{write_html, write_page};

pub fn cmd_html(
    report: &Path,
    output: Option<PathBuf>,
    store: Option<PathBuf>,
) -> Result<(), Failure> {
    let text = read_limited(report, MAX_REPORT_BYTES)
        .map_err(|e| invalid(format!("cannot read the report {}: {e}", report.display())))?;
    let json: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| invalid(format!("{}: not a JSON report: {e}", report.display())))?;
    compare::check_report(&json).map_err(|why| {
        invalid(format!(
            "{} is not a flexsa report: {why} (reports come from flexsa run or analyze)",
            report.display()
        ))
    })?;
    let path = output.clone().unwrap_or_else(|| html::default_path(report));
    check_writable(
        &path,
        if output.is_some() {
            "-o"
        } else {
            "HTML (default beside the report)"
        },
        false,
    )
    .map_err(|e| invalid(e.to_string()))?;
    if let Some(s) = &store {
        if !s.exists() {
            return Err(invalid(format!(
                "--store {}: no such file; give the study's store (<study>.flexsa.sqlite), or leave --store out for a page without the per-design figures",
                s.display()
            )));
        }
        // A store given by hand must be this report's: its study, complete and undamaged.
        let designs = html::Designs::load(&json, s).map_err(|why| {
            invalid(format!(
                "--store {}: {why}; or leave --store out for a page without the per-design figures",
                s.display()
            ))
        })?;
        let start = std::time::Instant::now();
        return write_page(&path, &html::render(&json, Ok(&designs)), start);
    }
    // Without --store: the store the run recorded, relative to the report or the working directory.
    let store = store.or_else(|| {
        let recorded = PathBuf::from(json.pointer("/run/store")?.as_str()?);
        let beside = report
            .parent()
            .zip(recorded.file_name())
            .map(|(d, f)| d.join(f));
        [beside, Some(recorded)]
            .into_iter()
            .flatten()
            .find(|p| p.exists())
    });
    write_html(&json, &path, store.as_deref())
}
