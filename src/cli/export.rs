//! `flexsa export`: a store's evaluations as CSV.

use std::path::{Path, PathBuf};

use flexsa::files::{check_writable, is_stdout, safe_file_stem, write_output};
use flexsa::store::{ExportError, Store};

use super::exit::{invalid, runtime, Failure};
use super::note;

pub fn cmd_export(store_path: &Path, output: Option<PathBuf>) -> Result<(), Failure> {
    let store = Store::open_read_only(store_path).map_err(|e| Failure {
        code: e.exit_code() as u8,
        message: e.to_string(),
    })?;
    let path = output.clone().unwrap_or_else(|| {
        let name = store_path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let stem = name
            .strip_suffix(".sqlite")
            .unwrap_or(&name)
            .trim_end_matches(".flexsa");
        PathBuf::from(format!("{}.evaluations.csv", safe_file_stem(stem)))
    });
    let option = if output.is_some() {
        "-o"
    } else {
        "CSV (default from the store name)"
    };
    if !is_stdout(&path) {
        check_writable(&path, option, false).map_err(|e| invalid(e.to_string()))?;
    }
    let mut summary = None;
    write_output(&path, |w| match store.export_csv(w) {
        Ok(s) => {
            summary = Some(s);
            Ok(())
        }
        Err(ExportError::Io(e)) => Err(e),
        Err(ExportError::Store(e)) => Err(std::io::Error::other(e.to_string())),
    })
    .map_err(|e| runtime(format!("cannot export to {}: {e}", path.display())))?;
    let s = summary.expect("a successful export has a summary");
    note(&format!(
        "{} evaluations ({} failed) written to {}",
        s.rows,
        s.failed,
        path.display()
    ));
    Ok(())
}
