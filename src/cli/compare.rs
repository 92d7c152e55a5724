//! `flexsa compare`: reports side by side.

use std::path::PathBuf;

use flexsa::files::{read_limited, MAX_REPORT_BYTES};
use flexsa::report::compare;

use super::exit::{invalid, Failure};
use super::print;

pub fn cmd_compare(paths: &[PathBuf]) -> Result<(), Failure> {
    let mut reports = Vec::new();
    for p in paths {
        let text = read_limited(p, MAX_REPORT_BYTES)
            .map_err(|e| invalid(format!("cannot read {}: {e}", p.display())))?;
        let report: serde_json::Value = serde_json::from_str(&text)
            .map_err(|e| invalid(format!("{}: not a JSON report: {e}", p.display())))?;
        compare::check_report(&report).map_err(|why| {
            invalid(format!(
                "{} is not a flexsa report: {why} (reports come from flexsa run or analyze)",
                p.display()
            ))
        })?;
        let label = report["study"]["name"]
            .as_str()
            .map(str::to_string)
            .unwrap_or_else(|| p.display().to_string());
        reports.push(compare::Labelled { label, report });
    }
    print(&compare::markdown(&reports))
}
