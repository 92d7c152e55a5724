//! `flexsa merge -o STORE SHARD...`: the shard stores of one study combined into one store,
//! which `flexsa run STUDY --store STORE` analyses without computing anything.
//!
//! Every input is checked before anything is written: it is a flexsa store, undamaged
//! (`PRAGMA quick_check`, and every row's checksum), not being written (its lock is free), of the same study as the
//! first (fingerprint, `base_samples`, `second_order`, made by the same flexsa version), and
//! each stored design's factor values are the study's. A design stored in two inputs must
//! agree bit for bit (outputs, status, failure, flags; not the time it finished), else the
//! merge stops (exit 1) naming the design and both files. The result is written to a
//! temporary file beside `-o` and renamed into place only when complete: an existing file is
//! never changed, a failed merge leaves nothing. Designs no input holds are listed.

use std::fs::File;
use std::path::{Path, PathBuf};

use rusqlite::params;

use super::status::{design_index, Coverage, MissingRange};
use super::{
    block_from_code, block_name, to_bytes, Fingerprint, MergedFrom, Store, StoreError, StoredRow,
    ROW_COLUMNS,
};
use crate::files::{check_writable, parent_dir, FileLock, LockError};
use crate::sampling::{saltelli, Layout};
use crate::study::Study;

/// What a merge did.
#[derive(Clone, Debug)]
pub struct MergeSummary {
    pub output: String,
    pub study: String,
    pub inputs: Vec<MergedFrom>,
    /// Evaluations in the merged store.
    pub evaluations: usize,
    /// Designs found in more than one input (all agreeing).
    pub duplicates: usize,
    /// Designs of the study.
    pub designs: usize,
    pub missing: Vec<MissingRange>,
}

impl MergeSummary {
    pub fn missing_designs(&self) -> usize {
        self.missing.iter().map(|m| m.designs).sum()
    }
}

/// Why a merge could not be done.
#[derive(Debug, thiserror::Error)]
pub enum MergeError {
    #[error("{0}")]
    Store(#[from] StoreError),
    #[error("{0}")]
    Lock(#[from] LockError),
    /// An input that cannot be merged with the others (exit 2).
    #[error("{path}: {reason}")]
    Input { path: String, reason: String },
    /// The output path cannot be used (exit 2).
    #[error("-o {path}: {reason}")]
    Output { path: String, reason: String },
    #[error("base row {base_row}, block {block}: {first} and {second} hold different evaluations of this design ({what} differ); shards of one study computed by one flexsa agree bit for bit, so one file is not what it seems: rerun that shard with --fresh and merge again")]
    Disagree {
        base_row: i64,
        block: String,
        first: String,
        second: String,
        what: String,
    },
    #[error(
        "{path} is being written by flexsa (pid {pid}); wait for its run to finish, then merge"
    )]
    Busy { path: String, pid: String },
    #[error("cannot write the merged store {path}: {source}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },
}

impl MergeError {
    /// 2 for inputs or an output that cannot be merged, 1 for a failure while merging
    /// (disagreeing designs, a store being written, I/O).
    pub fn exit_code(&self) -> i32 {
        match self {
            MergeError::Store(e) => e.exit_code(),
            MergeError::Input { .. } | MergeError::Output { .. } => crate::exit::BAD_INPUT,
            _ => crate::exit::RUN_FAILED,
        }
    }
}

impl StoredRow {
    /// The columns in which two evaluations of one design differ (not the time it finished).
    fn differences(&self, other: &StoredRow) -> Vec<&'static str> {
        let mut d = Vec::new();
        if self.x != other.x {
            d.push("factor values");
        }
        if self.y != other.y {
            d.push("outputs");
        }
        if (&self.status, &self.failure_kind, &self.error)
            != (&other.status, &other.failure_kind, &other.error)
        {
            d.push("status");
        }
        if (self.outside_small_deflection, self.above_yield)
            != (other.outside_small_deflection, other.above_yield)
        {
            d.push("validity flags");
        }
        d
    }
}

/// An input, opened and checked on its own.
struct Input {
    path: PathBuf,
    store: Store,
    fingerprint: Fingerprint,
    study_text: String,
    study: Study,
    version: Option<String>,
}

impl Input {
    fn open(path: &Path) -> Result<Input, MergeError> {
        let name = path.display().to_string();
        let bad = |reason: String| MergeError::Input {
            path: name.clone(),
            reason,
        };
        if let Some(store) = ["-wal", "-shm"].iter().find_map(|s| name.strip_suffix(s)) {
            return Err(bad(format!(
                "is a file SQLite keeps beside the store {store}; give {store} itself"
            )));
        }
        if !path.is_file() {
            return Err(bad(if path.exists() {
                "is not a file; give the shard stores' paths".into()
            } else {
                "does not exist; give the shard stores' paths".into()
            }));
        }
        if let Some(pid) = FileLock::holder(path) {
            return Err(MergeError::Busy {
                path: name.clone(),
                pid,
            });
        }
        let store = Store::open_read_only(path)?;
        let check: String = store
            .conn
            .query_row("PRAGMA quick_check", [], |r| r.get(0))
            .map_err(|e| store.err(e))?;
        if check != "ok" {
            return Err(StoreError::Damaged {
                path: name,
                detail: check,
            }
            .into());
        }
        store.refuse_damaged()?;
        let fingerprint = store.fingerprint()?.ok_or_else(|| {
            bad("holds no study yet (no run has used it): nothing to merge".into())
        })?;
        let study_text = store
            .meta("study")?
            .ok_or_else(|| bad("holds no study text".into()))?;
        let study = Study::parse(&study_text)
            .map_err(|e| bad(format!("its study is not a valid study ({e})")))?;
        let version = store.meta("flexsa_version")?;
        Ok(Input {
            path: path.to_path_buf(),
            store,
            fingerprint,
            study_text,
            study,
            version,
        })
    }

    fn name(&self) -> String {
        self.path.display().to_string()
    }

    /// Refuses an input of another study than `first`'s, naming what differs.
    fn same_study_as(&self, first: &Input) -> Result<(), MergeError> {
        let bad = |reason: String| MergeError::Input {
            path: self.name(),
            reason,
        };
        if self.fingerprint.hash != first.fingerprint.hash {
            let differences = first
                .fingerprint
                .differences(&self.fingerprint.parts, 8)
                .join("; ");
            return Err(bad(format!(
                "holds another study than {} ({differences}; \"store\" is this file, \"study\" is {}); merge only the shards of one study",
                first.name(),
                first.name()
            )));
        }
        let (a, b) = (&self.study.sampling, &first.study.sampling);
        for (what, mine, theirs) in [
            (
                "sampling.base_samples",
                a.base_samples.to_string(),
                b.base_samples.to_string(),
            ),
            (
                "sampling.second_order",
                a.second_order.to_string(),
                b.second_order.to_string(),
            ),
        ] {
            if mine != theirs {
                return Err(bad(format!(
                    "{what} is {mine} here and {theirs} in {}; merge only the shards of one study",
                    first.name()
                )));
            }
        }
        if self.version != first.version {
            return Err(bad(format!(
                "was made by flexsa {} and {} by flexsa {}; rerun the shards with one flexsa",
                self.version.as_deref().unwrap_or("(unknown)"),
                first.name(),
                first.version.as_deref().unwrap_or("(unknown)")
            )));
        }
        Ok(())
    }
}

/// Merges the stores `inputs` into a new store at `output`.
pub fn merge(inputs: &[PathBuf], output: &Path) -> Result<MergeSummary, MergeError> {
    let out_name = output.display().to_string();
    let out_err = |reason: String| MergeError::Output {
        path: out_name.clone(),
        reason,
    };
    if inputs.is_empty() {
        return Err(out_err(
            "no stores to merge; give the shard stores after -o".into(),
        ));
    }
    if output.exists() {
        return Err(out_err(
            "exists; merge into a new path (flexsa merge never changes an existing file)".into(),
        ));
    }
    check_writable(output, "-o", false).map_err(|e| out_err(e.reason))?;
    let mut seen: Vec<PathBuf> = Vec::new();
    for p in inputs {
        let canonical = p.canonicalize().unwrap_or_else(|_| p.clone());
        if seen.contains(&canonical) {
            return Err(MergeError::Input {
                path: p.display().to_string(),
                reason: "is given twice".into(),
            });
        }
        seen.push(canonical);
    }
    let _out_lock = FileLock::acquire(output)?;
    let opened = inputs
        .iter()
        .map(|p| Input::open(p))
        .collect::<Result<Vec<_>, _>>()?;
    let first = &opened[0];
    for i in &opened[1..] {
        i.same_study_as(first)?;
    }
    let study = &first.study;
    let design = saltelli(
        &study.factor_space().map_err(|e| MergeError::Input {
            path: first.name(),
            reason: format!("its study cannot be sampled ({e})"),
        })?,
        &study.sampling,
    )
    .map_err(|e| MergeError::Input {
        path: first.name(),
        reason: format!("its study cannot be sampled ({e})"),
    })?;
    let layout: Layout = design.layout();

    let io = |source| MergeError::Io {
        path: out_name.clone(),
        source,
    };
    let tmp = tempfile::Builder::new()
        .prefix(".flexsa-tmp-")
        .suffix(".sqlite")
        .tempfile_in(parent_dir(output))
        .map_err(io)?;
    let mut merged = Store::open(tmp.path())?;
    let factor_names = study.factor_names();
    let output_names: Vec<String> = first.store.names("output_names")?;
    let output_refs: Vec<&str> = output_names.iter().map(String::as_str).collect();
    merged.bind(
        &first.fingerprint,
        &first.study_text,
        &factor_names,
        &output_refs,
        false,
    )?;
    let mut from = Vec::new();
    let mut duplicates = 0;
    {
        let tx = merged
            .conn
            .transaction()
            .map_err(|e| merged_err(tmp.path(), e))?;
        for input in &opened {
            let time = if input.store.schema_version()? >= 2 {
                "finished_at"
            } else {
                "NULL"
            };
            let theirs = input.store.names("output_names")?;
            if theirs != output_names {
                return Err(MergeError::Input {
                    path: input.name(),
                    reason: format!(
                        "its outputs are {} but {} in {}",
                        theirs.join(", "),
                        output_names.join(", "),
                        first.name()
                    ),
                });
            }
            let mut stmt = input
                .store
                .conn
                .prepare(&format!(
                    "SELECT {ROW_COLUMNS}, NULL, {time} FROM evaluations"
                ))
                .map_err(|e| input.store.err(e))?;
            let mut rows = stmt.query([]).map_err(|e| input.store.err(e))?;
            let mut count = 0;
            while let Some(r) = rows.next().map_err(|e| input.store.err(e))? {
                let row = StoredRow::read(r).map_err(|e| input.store.err(e))?;
                count += 1;
                if let Some(k) = design_index(&layout, row.base_row, row.block) {
                    if row.x != to_bytes(design.point(k)) {
                        return Err(MergeError::Input {
                            path: input.name(),
                            reason: format!(
                                "base row {}, block {} has factor values other than its study's design: the file was altered; rerun that shard with --fresh",
                                row.base_row,
                                block_label(row.block, layout.dim)
                            ),
                        });
                    }
                }
                let inserted = tx
                    .execute(
                        &format!(
                            "INSERT INTO evaluations ({ROW_COLUMNS}, finished_at, checksum)
                             VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11)
                             ON CONFLICT (base_row, block) DO NOTHING"
                        ),
                        params![
                            row.base_row,
                            row.block,
                            row.x,
                            row.y,
                            row.status,
                            row.failure_kind,
                            row.error,
                            row.outside_small_deflection,
                            row.above_yield,
                            row.finished_at,
                            row.columns().checksum()
                        ],
                    )
                    .map_err(|e| merged_err(tmp.path(), e))?;
                if inserted == 0 {
                    let stored = tx
                        .query_row(
                            &format!(
                                "SELECT {ROW_COLUMNS}, checksum, finished_at FROM evaluations
                                 WHERE base_row = ?1 AND block = ?2"
                            ),
                            [row.base_row, row.block],
                            StoredRow::read,
                        )
                        .map_err(|e| merged_err(tmp.path(), e))?;
                    let what = stored.differences(&row);
                    if !what.is_empty() {
                        let holder =
                            from_with(&opened, &row).unwrap_or_else(|| "an earlier input".into());
                        return Err(MergeError::Disagree {
                            base_row: row.base_row,
                            block: block_label(row.block, layout.dim),
                            first: holder,
                            second: input.name(),
                            what: what.join(", "),
                        });
                    }
                    duplicates += 1;
                }
            }
            from.push(MergedFrom {
                file: input.name(),
                shard: input.store.shard()?,
                evaluations: count,
            });
        }
        tx.commit().map_err(|e| merged_err(tmp.path(), e))?;
    }
    merged.set_meta(
        "merged_from",
        &serde_json::to_string(&from).expect("the inputs serialise"),
    )?;
    let coverage = Coverage::of(&merged, layout)?;
    let missing = coverage.missing(&(0..layout.base_samples));
    let evaluations = merged.len()?;
    drop(merged);
    // The merged file is complete (the store closed, its WAL folded in): make it durable and
    // put it in place.
    tmp.as_file().sync_all().map_err(io)?;
    tmp.persist_noclobber(output).map_err(|e| io(e.error))?;
    if let Ok(d) = File::open(parent_dir(output)) {
        let _ = d.sync_all();
    }
    Ok(MergeSummary {
        output: out_name,
        study: study.name.clone(),
        inputs: from,
        evaluations,
        duplicates,
        designs: layout.evaluations(),
        missing,
    })
}

/// The first input (in order) that holds `row`'s design, for a disagreement's message.
fn from_with(inputs: &[Input], row: &StoredRow) -> Option<String> {
    inputs.iter().find_map(|i| {
        i.store
            .conn
            .query_row(
                "SELECT 1 FROM evaluations WHERE base_row = ?1 AND block = ?2",
                [row.base_row, row.block],
                |_| Ok(()),
            )
            .ok()
            .map(|_| i.name())
    })
}

fn block_label(code: i64, dim: usize) -> String {
    block_from_code(code, dim)
        .map(block_name)
        .unwrap_or_else(|| format!("code {code}"))
}

fn merged_err(path: &Path, e: rusqlite::Error) -> MergeError {
    MergeError::Store(super::sql(&path.display().to_string(), e))
}
