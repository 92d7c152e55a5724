//! `flexsa merge`: shard stores into one store.

use std::path::{Path, PathBuf};

use flexsa::store::merge::merge;

use super::exit::{runtime, Failure};
use super::note;

pub fn cmd_merge(output: &Path, shards: &[PathBuf]) -> Result<(), Failure> {
    let m = merge(shards, output).map_err(|e| Failure {
        code: e.exit_code() as u8,
        message: e.to_string(),
    })?;
    note(&format!(
        "merged {} stores of study \"{}\" into {}: {} evaluations ({} found in two stores, identical)",
        m.inputs.len(),
        m.study,
        m.output,
        m.evaluations,
        m.duplicates
    ));
    let missing = m.missing_designs();
    if missing > 0 {
        let listed: Vec<String> = m.missing.iter().take(10).map(|r| r.to_string()).collect();
        let more = if m.missing.len() > 10 { "; ..." } else { "" };
        return Err(runtime(format!(
            "{} lacks {missing} of the study's {} designs: {}{more}; run the shards that hold them (flexsa status SHARD says what each lacks) and merge again, or let `flexsa run STUDY --store {}` compute them here",
            m.output,
            m.designs,
            listed.join("; "),
            m.output
        )));
    }
    note(&format!(
        "every design is there; analyse with: flexsa run STUDY --store {}",
        m.output
    ));
    Ok(())
}
