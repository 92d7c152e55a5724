//! The evaluation store: every finished evaluation of a study, kept in an SQLite file as the
//! batch runs, so that a stopped, killed or crashed run loses at most the last commit and a
//! rerun continues where it stopped (and a larger N reuses a smaller N's evaluations).
//!
//! All SQL of flexsa is in this file; the schema is in `schema.rs`, the study key in
//! [`fingerprint`]. The batch sees the store in two roles (as argmin separates observers from
//! checkpoints): [`Store::load`] fills a [`Checkpoint`] before the batch, and the [`Recorder`]
//! is an [`Observer`] that sends each evaluated design to one writer thread.
//!
//! # Layout
//! - `meta(key, value)`: `fingerprint` (hex SHA-256), `fingerprint_parts` (the JSON it hashes),
//!   `study` (the text of the study file of the latest run), `factor_names` and
//!   `output_names` (JSON arrays), `flexsa_version` and `created_at` of the store.
//! - `designs`: the simulations of the optimisation stage ([`crate::optimization`]), keyed by
//!   their factor values `x` (bit-exact bytes, as below): `y`, `status`, `error`,
//!   `finished_at` and `checksum` as for an evaluation ([`Store::record_design`]).
//! - `evaluations`, one row per finished design, keyed by `(base_row, block)`: the base row
//!   `n` of the Saltelli design and the matrix the row comes from, coded `0` = A, `1` = B,
//!   `2 + i` = AB_(i+1), `2 + D + i` = BA_(i+1) (D factors). This key does not depend on N or
//!   on `second_order` (a canonical index would), so a study with a larger N, or with second
//!   order turned on, finds every row it shares with a smaller one. `x` and `y` are the factor
//!   values and every output of the model (not only the study's), little-endian `f64` bytes,
//!   bit-exact (a REAL column would turn NaN into NULL); `status` is `ok` or `failed`, with
//!   `failure_kind` and `error` for a failure; `outside_small_deflection` and `above_yield`
//!   are the validity flags (0/1); `finished_at` the Unix time it finished; `checksum` the
//!   first 8 bytes of the SHA-256 of the other columns ([`checksum`]), verified on every read:
//!   a damaged row is never used (a run computes it again; readers refuse the store). Failed
//!   designs are stored and never retried: every failure kind of the built-in models is
//!   deterministic, so a rerun would fail the same way.
//!
//! # Locking
//! One writer per store: `flexsa run` takes an exclusive lock on a lock file beside it
//! ([`crate::files::FileLock`], `.<store file name>.lock`) before opening it and holds it until it
//! exits; a second run on the same store exits with code 1 at once, saying which process holds
//! it. Inside the process one thread writes: the rayon workers send finished designs through a
//! channel (`Connection` is `Send`, not `Sync`). Readers (`flexsa export`, `validate`) take no
//! lock: WAL lets them read a consistent snapshot while a run writes.
//!
//! # Compatibility
//! The schema version is `PRAGMA user_version`, raised by migrations that are only appended
//! and only add (`schema.rs`, after cargo's `util/sqlite.rs`); `PRAGMA application_id` marks the
//! file as flexsa's. A store from an older flexsa is migrated on open; one from a newer flexsa
//! (a higher version) is refused with exit 2 rather than misread. Numbers change only through
//! [`crate::MODEL_VERSION`], which is part of the fingerprint: a store made before a change of
//! the model's numbers no longer matches and is refused (exit 2, naming `model_version`) until
//! the run is started `--fresh`.
//!
//! # Performance
//! Workers never touch SQLite: they send a record (two small byte vectors) down an unbounded
//! channel and go on, without waking anyone. The writer thread wakes every [`DRAIN_INTERVAL`]
//! (50 ms), inserts every waiting row into an open transaction, and commits it once it holds
//! [`COMMIT_ROWS`] rows or its first row is [`COMMIT_INTERVAL`] (0.5 s) old. So a kill loses
//! at most about half a second of work, the commit's fsync (`synchronous = FULL`) happens at
//! most 20 times a second (twice a second for the arm), and a cheap model's thousands of rows
//! a second go in large transactions. Measured (`cargo bench --bench store`, 2 shared cores):
//! about 2 us of writer time per row, against about 2.6 ms per arm simulation. Measured on the
//! quick and korayem2013 studies, the store's cost is within run-to-run noise
//! (docs/performance.md, "The store"; `benches/store.rs`).
//!
//! # Filesystems
//! While a run writes it, the store uses WAL (write-ahead logging), which needs the `-wal` and
//! `-shm` files beside it (the writer leaves WAL mode as it closes, and they go with it) and
//! shared memory between processes on the same machine: fine on a local disk, unsafe on a
//! network file system (NFS, SMB), where SQLite's locks and shared memory are unreliable. Put
//! the store on a local disk (`--store PATH`), or run with `--no-store`. If the file system
//! cannot do WAL, SQLite keeps its rollback journal and the store still works, only slower.

pub mod checksum;
pub mod fingerprint;
pub mod memo;
pub mod merge;
mod schema;
pub mod status;

use std::io::Write;
use std::ops::Range;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::thread::{Scope, ScopedJoinHandle};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use rusqlite::{params, Connection, OpenFlags, OptionalExtension};

use crate::batch::{Checkpoint, DesignFlags, DesignStatus, FailureKind, Observer};
use crate::sampling::Shard;
use crate::sampling::{Block, Layout, SaltelliDesign};
use checksum::Columns;
pub use fingerprint::Fingerprint;

/// Rows the writer commits at once at most.
pub const COMMIT_ROWS: usize = 256;
/// Longest time a finished evaluation waits for its commit (plus at most one
/// [`DRAIN_INTERVAL`]).
pub const COMMIT_INTERVAL: Duration = Duration::from_millis(500);
/// How often the writer thread wakes to take the rows waiting in its channel.
pub const DRAIN_INTERVAL: Duration = Duration::from_millis(50);

/// `PRAGMA application_id` of a flexsa store ("FXSA").
const APPLICATION_ID: i64 = 0x4658_5341;

/// Why the store could not be used.
#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    #[error("store {path}: {source}")]
    Sqlite {
        path: String,
        #[source]
        source: rusqlite::Error,
    },
    #[error("{path} is not a flexsa store: {detail}; choose another path with --store PATH")]
    NotAStore { path: String, detail: String },
    #[error("no store at {path}")]
    Missing { path: String },
    #[error("store {path} was written by a newer flexsa (schema version {found}; this build knows versions up to {known}); use that flexsa, or another store with --store PATH")]
    Newer {
        path: String,
        found: i64,
        known: i64,
    },
    #[error("store {path} holds evaluations of a different study: {}; run with --fresh to discard them, or choose another store with --store PATH", differences.join("; "))]
    Mismatch {
        path: String,
        differences: Vec<String>,
    },
    #[error("store {path} is damaged (truncated or corrupted: {detail}); restore it from a copy, or rerun its study with --fresh to compute its evaluations again")]
    Damaged { path: String, detail: String },
    #[error("store {path} holds shard {stored} of its study, not shard {given}; give each shard its own store (leave out --store for the default name), or run with --fresh to discard it")]
    ShardMismatch {
        path: String,
        stored: String,
        given: String,
    },
    #[error("store {path} holds evaluations of a whole run, not of a shard; give the shard its own store (leave out --store for the default name), or run with --fresh to discard them")]
    NotAShard { path: String },
    #[error("store {path}: {count} stored evaluation{} damaged (its checksum does not match its values: {rows}); run its study on this store (flexsa run STUDY --store {path}) to recompute {}, then retry", if *count == 1 { " is" } else { "s are" }, if *count == 1 { "it" } else { "them" })]
    DamagedRows {
        path: String,
        rows: String,
        count: usize,
    },
    #[error("store {path}: the stored evaluation of base row {base_row}, block {block} has factor values other than the study's design ({detail}); run with --fresh to discard the store's evaluations")]
    DesignMismatch {
        path: String,
        base_row: i64,
        block: String,
        detail: String,
    },
}

impl StoreError {
    /// 2 where the store does not fit the study or is not a store (the user chose it),
    /// 1 for a failure while using it (disk full, I/O error, lock).
    pub fn exit_code(&self) -> i32 {
        match self {
            StoreError::Sqlite { .. } => crate::exit::RUN_FAILED,
            _ => crate::exit::BAD_INPUT,
        }
    }
}

/// The code of `block` in the `evaluations.block` column (see the module docs).
pub fn block_code(block: Block, dim: usize) -> i64 {
    (match block {
        Block::A => 0,
        Block::B => 1,
        Block::AB(i) => 2 + i,
        Block::BA(i) => 2 + dim + i,
    }) as i64
}

/// The block a code stands for, for a design of `dim` factors.
pub fn block_from_code(code: i64, dim: usize) -> Option<Block> {
    let c = usize::try_from(code).ok()?;
    match c {
        0 => Some(Block::A),
        1 => Some(Block::B),
        _ if c < 2 + dim => Some(Block::AB(c - 2)),
        _ if c < 2 + 2 * dim => Some(Block::BA(c - 2 - dim)),
        _ => None,
    }
}

/// `A`, `B`, `AB_1`, ..., `BA_1`, ... (1-based, as the sampling docs write them).
pub fn block_name(block: Block) -> String {
    match block {
        Block::A => "A".into(),
        Block::B => "B".into(),
        Block::AB(i) => format!("AB_{}", i + 1),
        Block::BA(i) => format!("BA_{}", i + 1),
    }
}

fn to_bytes(values: &[f64]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}

fn from_bytes(bytes: &[u8]) -> Vec<f64> {
    bytes
        .chunks_exact(8)
        .map(|c| f64::from_le_bytes(c.try_into().expect("chunks of 8 bytes")))
        .collect()
}

/// The columns of an evaluation that a reader uses, in this order; a checksum may follow.
const ROW_COLUMNS: &str = "base_row, block, x, y, status, failure_kind, error,
                           outside_small_deflection, above_yield";

/// One evaluation as read from the store, with the checksum stored beside it and the time it
/// finished (where the query selects them).
struct StoredRow {
    base_row: i64,
    block: i64,
    x: Vec<u8>,
    y: Vec<u8>,
    status: String,
    failure_kind: Option<String>,
    error: Option<String>,
    outside_small_deflection: i64,
    above_yield: i64,
    checksum: Option<i64>,
    finished_at: Option<f64>,
}

impl StoredRow {
    /// Reads [`ROW_COLUMNS`] and, where the query selects a tenth and an eleventh column, the
    /// checksum and the finish time.
    fn read(row: &rusqlite::Row) -> rusqlite::Result<StoredRow> {
        let count = row.as_ref().column_count();
        Ok(StoredRow {
            base_row: row.get(0)?,
            block: row.get(1)?,
            x: row.get(2)?,
            y: row.get(3)?,
            status: row.get(4)?,
            failure_kind: row.get(5)?,
            error: row.get(6)?,
            outside_small_deflection: row.get(7)?,
            above_yield: row.get(8)?,
            checksum: if count > 9 { row.get(9)? } else { None },
            finished_at: if count > 10 { row.get(10)? } else { None },
        })
    }

    fn columns(&self) -> Columns<'_> {
        Columns {
            base_row: self.base_row,
            block: self.block,
            x: &self.x,
            y: &self.y,
            status: &self.status,
            failure_kind: self.failure_kind.as_deref(),
            error: self.error.as_deref(),
            outside_small_deflection: self.outside_small_deflection,
            above_yield: self.above_yield,
        }
    }
}

/// A stored evaluation whose checksum does not match its values.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct DamagedRow {
    pub base_row: i64,
    /// The block's name (`AB_3`), or its code where the code itself is not a block.
    pub block: String,
}

impl DamagedRow {
    fn new(base_row: i64, code: i64, dim: usize) -> DamagedRow {
        DamagedRow {
            base_row,
            block: block_from_code(code, dim)
                .map(block_name)
                .unwrap_or_else(|| format!("code {code}")),
        }
    }

    /// The first few rows, for a message.
    pub fn list(rows: &[DamagedRow]) -> String {
        const SHOWN: usize = 5;
        let mut text: Vec<String> = rows.iter().take(SHOWN).map(|r| r.to_string()).collect();
        if rows.len() > SHOWN {
            text.push(format!("and {} more", rows.len() - SHOWN));
        }
        text.join("; ")
    }
}

impl std::fmt::Display for DamagedRow {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "base row {}, block {}", self.base_row, self.block)
    }
}

/// What [`Store::load`] found for a design.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Loaded {
    /// Evaluations loaded into the checkpoint.
    pub rows: usize,
    /// Rows of the design left out because they are damaged: the batch computes them again.
    pub damaged: Vec<DamagedRow>,
}

/// One input of a merged store, as its `meta.merged_from` lists it.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MergedFrom {
    pub file: String,
    /// `None` for a store of a whole run.
    pub shard: Option<StoredShard>,
    pub evaluations: usize,
}

/// The shard a shard store holds (`meta.shard`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct StoredShard {
    #[serde(flatten)]
    pub shard: Shard,
    /// Its base rows, `[start, end)`, in the study it was run for.
    pub base_rows: [usize; 2],
}

/// The state of a store once bound to a study ([`Store::bind`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Bound {
    /// The store was empty (new) before.
    pub new: bool,
    /// Evaluations discarded because of `fresh`.
    pub discarded: usize,
}

/// What the writer thread did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct WriterStats {
    pub rows: usize,
    pub commits: usize,
}

/// What [`Store::export_csv`] wrote.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ExportSummary {
    pub rows: usize,
    pub failed: usize,
}

/// An open store. All SQL of flexsa goes through this type.
pub struct Store {
    conn: Connection,
    path: String,
    /// Every row carries a checksum (schema version 3 on): a row without one is damaged. A
    /// store of an older flexsa opened read-only has none to check.
    checksummed: bool,
    /// Opened for writing (in WAL mode while open).
    write: bool,
}

impl Drop for Store {
    /// Leaves WAL mode as the writer closes, so that the file alone is the store: no `-wal`
    /// and `-shm` files stay beside it, and readers opened later (`status`, `export`, `html`)
    /// make none. Where another process has the store open it stays in WAL mode (the pragma
    /// needs the only connection and is not waited for).
    fn drop(&mut self) {
        if self.write && self.path != ":memory:" {
            let _ = self.conn.busy_timeout(Duration::ZERO);
            let _ = self
                .conn
                .query_row("PRAGMA journal_mode = DELETE", [], |r| {
                    r.get::<_, String>(0)
                });
        }
    }
}

impl Store {
    /// Opens the store at `path`, creating it if it does not exist, in WAL mode, migrated to
    /// the current schema.
    pub fn open(path: &Path) -> Result<Store, StoreError> {
        let name = path.display().to_string();
        let conn = Connection::open(path).map_err(|e| sql(&name, e))?;
        Store::init(conn, name, true)
    }

    /// Opens an existing store for reading only (`export`, `validate`).
    pub fn open_read_only(path: &Path) -> Result<Store, StoreError> {
        let name = path.display().to_string();
        if !path.exists() {
            return Err(StoreError::Missing { path: name });
        }
        let conn = Connection::open_with_flags(
            path,
            OpenFlags::SQLITE_OPEN_READ_ONLY | OpenFlags::SQLITE_OPEN_NO_MUTEX,
        )
        .map_err(|e| sql(&name, e))?;
        Store::init(conn, name, false)
    }

    /// A store in memory (tests, benchmarks).
    pub fn open_in_memory() -> Result<Store, StoreError> {
        let name = ":memory:".to_string();
        let conn = Connection::open_in_memory().map_err(|e| sql(&name, e))?;
        Store::init(conn, name, true)
    }

    fn init(conn: Connection, path: String, write: bool) -> Result<Store, StoreError> {
        let not_a_store = |e: rusqlite::Error| match e {
            rusqlite::Error::SqliteFailure(f, _) if f.code == rusqlite::ErrorCode::NotADatabase => {
                StoreError::NotAStore {
                    path: path.clone(),
                    detail: "the file is not an SQLite database".into(),
                }
            }
            e => sql(&path, e),
        };
        conn.busy_timeout(Duration::from_secs(5))
            .map_err(|e| sql(&path, e))?;
        let version: i64 = conn
            .query_row("PRAGMA user_version", [], |r| r.get(0))
            .map_err(not_a_store)?;
        let app: i64 = conn
            .query_row("PRAGMA application_id", [], |r| r.get(0))
            .map_err(not_a_store)?;
        let tables: i64 = conn
            .query_row("SELECT count(*) FROM sqlite_master", [], |r| r.get(0))
            .map_err(not_a_store)?;
        if (version > 0 && app != APPLICATION_ID) || (version == 0 && tables > 0) {
            return Err(StoreError::NotAStore {
                path,
                detail: "an SQLite database that flexsa did not create".into(),
            });
        }
        let known = schema::current_version();
        if version > known {
            return Err(StoreError::Newer {
                path,
                found: version,
                known,
            });
        }
        let store = Store {
            conn,
            path,
            checksummed: write || version >= schema::CHECKSUM_VERSION,
            write,
        };
        if write {
            // WAL where the file system can do it (see Filesystems); the journal otherwise.
            let _mode: String = store
                .conn
                .query_row("PRAGMA journal_mode = WAL", [], |r| r.get(0))
                .map_err(|e| store.err(e))?;
            store
                .conn
                .execute_batch("PRAGMA synchronous = FULL")
                .map_err(|e| store.err(e))?;
            store.migrate(version)?;
        } else if version == 0 {
            return Err(StoreError::NotAStore {
                path: store.path.clone(),
                detail: "the file is empty".into(),
            });
        }
        Ok(store)
    }

    fn err(&self, e: rusqlite::Error) -> StoreError {
        sql(&self.path, e)
    }

    /// Applies the migrations after `from`, each in its own exclusive transaction.
    fn migrate(&self, from: i64) -> Result<(), StoreError> {
        for (i, step) in schema::MIGRATIONS.iter().enumerate().skip(from as usize) {
            let version = i as i64 + 1;
            let text = format!(
                "PRAGMA application_id = {APPLICATION_ID};\nPRAGMA user_version = {version};"
            );
            let applied = self
                .conn
                .execute_batch(&format!("BEGIN EXCLUSIVE;\n{step}"))
                .and_then(|_| {
                    if version == schema::CHECKSUM_VERSION {
                        self.add_checksums()
                    } else {
                        Ok(())
                    }
                })
                .and_then(|_| self.conn.execute_batch(&text))
                .and_then(|_| self.conn.execute_batch("COMMIT"));
            if let Err(e) = applied {
                let _ = self.conn.execute_batch("ROLLBACK");
                return Err(self.err(e));
            }
        }
        Ok(())
    }

    /// Gives every row of a store from before checksums its checksum (inside migration 3).
    fn add_checksums(&self) -> rusqlite::Result<()> {
        let mut select = self
            .conn
            .prepare(&format!("SELECT {ROW_COLUMNS} FROM evaluations"))?;
        let mut update = self
            .conn
            .prepare("UPDATE evaluations SET checksum = ?1 WHERE base_row = ?2 AND block = ?3")?;
        let mut rows = select.query([])?;
        while let Some(row) = rows.next()? {
            let r = StoredRow::read(row)?;
            update.execute(params![r.columns().checksum(), r.base_row, r.block])?;
        }
        Ok(())
    }

    /// The SQL that selects the checksum column: NULL in a store from before checksums.
    fn checksum_column(&self) -> &'static str {
        if self.checksummed {
            "checksum"
        } else {
            "NULL"
        }
    }

    /// Whether a row read with its checksum (`stored`) is intact.
    fn intact(&self, row: &StoredRow) -> bool {
        match row.checksum {
            Some(sum) => sum == row.columns().checksum(),
            None => !self.checksummed,
        }
    }

    /// The stored rows whose checksum does not match their columns (or is missing), in key
    /// order: what [`Store::load`] leaves out, `flexsa status` lists and `export` refuses.
    pub fn damaged(&self) -> Result<Vec<DamagedRow>, StoreError> {
        let dim = self.names("factor_names").map_or(0, |n| n.len());
        let mut stmt = self
            .conn
            .prepare(&format!(
                "SELECT {ROW_COLUMNS}, {} FROM evaluations ORDER BY base_row, block",
                self.checksum_column()
            ))
            .map_err(|e| self.err(e))?;
        let mut rows = stmt.query([]).map_err(|e| self.err(e))?;
        let mut damaged = Vec::new();
        while let Some(row) = rows.next().map_err(|e| self.err(e))? {
            let r = StoredRow::read(row).map_err(|e| self.err(e))?;
            if !self.intact(&r) {
                damaged.push(DamagedRow::new(r.base_row, r.block, dim));
            }
        }
        Ok(damaged)
    }

    /// [`StoreError::DamagedRows`] when any row is damaged (readers that cannot recompute).
    pub fn refuse_damaged(&self) -> Result<(), StoreError> {
        let rows = self.damaged()?;
        if rows.is_empty() {
            return Ok(());
        }
        Err(StoreError::DamagedRows {
            path: self.path.clone(),
            rows: DamagedRow::list(&rows),
            count: rows.len(),
        })
    }

    /// The path the store was opened at.
    pub fn path(&self) -> &str {
        &self.path
    }

    /// `PRAGMA user_version`: the schema version.
    pub fn schema_version(&self) -> Result<i64, StoreError> {
        self.conn
            .query_row("PRAGMA user_version", [], |r| r.get(0))
            .map_err(|e| self.err(e))
    }

    /// One `meta` value.
    pub fn meta(&self, key: &str) -> Result<Option<String>, StoreError> {
        self.conn
            .query_row("SELECT value FROM meta WHERE key = ?1", [key], |r| r.get(0))
            .optional()
            .map_err(|e| self.err(e))
    }

    fn set_meta(&self, key: &str, value: &str) -> Result<(), StoreError> {
        self.conn
            .execute(
                "INSERT INTO meta (key, value) VALUES (?1, ?2)
                 ON CONFLICT (key) DO UPDATE SET value = excluded.value",
                [key, value],
            )
            .map(|_| ())
            .map_err(|e| self.err(e))
    }

    /// The fingerprint the store was made for; `None` for a new store.
    pub fn fingerprint(&self) -> Result<Option<Fingerprint>, StoreError> {
        let (Some(hash), Some(parts)) =
            (self.meta("fingerprint")?, self.meta("fingerprint_parts")?)
        else {
            return Ok(None);
        };
        let parts = serde_json::from_str(&parts).map_err(|e| StoreError::NotAStore {
            path: self.path.clone(),
            detail: format!("its fingerprint_parts are not JSON ({e})"),
        })?;
        Ok(Some(Fingerprint { hash, parts }))
    }

    /// The shard the store holds (`meta.shard`), `None` for a store of a whole run.
    pub fn shard(&self) -> Result<Option<StoredShard>, StoreError> {
        self.meta("shard")?
            .map(|text| {
                serde_json::from_str(&text).map_err(|e| StoreError::NotAStore {
                    path: self.path.clone(),
                    detail: format!("its shard entry is not valid ({e})"),
                })
            })
            .transpose()
    }

    /// Records that the store holds `shard` (base rows `base_rows`). A store that holds
    /// another shard, or evaluations of a whole run, is refused unless `fresh` (the caller has
    /// already discarded its evaluations then).
    pub fn bind_shard(
        &self,
        shard: Shard,
        base_rows: Range<usize>,
        fresh: bool,
    ) -> Result<(), StoreError> {
        if !fresh {
            match self.shard()? {
                Some(stored) if stored.shard != shard => {
                    return Err(StoreError::ShardMismatch {
                        path: self.path.clone(),
                        stored: stored.shard.to_string(),
                        given: shard.to_string(),
                    })
                }
                None if !self.is_empty()? => {
                    return Err(StoreError::NotAShard {
                        path: self.path.clone(),
                    })
                }
                _ => {}
            }
        }
        let stored = StoredShard {
            shard,
            base_rows: [base_rows.start, base_rows.end],
        };
        self.set_meta(
            "shard",
            &serde_json::to_string(&stored).expect("a shard serialises"),
        )
    }

    /// Checks that the store belongs to `fp` (a new, empty store does): `Mismatch` names every
    /// part that differs.
    pub fn check(&self, fp: &Fingerprint) -> Result<(), StoreError> {
        match self.fingerprint()? {
            Some(stored) if stored.hash != fp.hash => {
                let mut differences = fp.differences(&stored.parts, 6);
                if differences.is_empty() {
                    differences.push(format!(
                        "fingerprint {} in the store, {} for the study",
                        stored.hash, fp.hash
                    ));
                }
                Err(StoreError::Mismatch {
                    path: self.path.clone(),
                    differences,
                })
            }
            _ => Ok(()),
        }
    }

    /// Binds the store to a study: a new store records `fp`, the study text and the column
    /// names; a store of the same study is kept (its study text updated); a store of another
    /// study is refused unless `fresh`, which discards its evaluations and the optimisation
    /// stage's simulations (also when it matches).
    pub fn bind(
        &mut self,
        fp: &Fingerprint,
        study_text: &str,
        factor_names: &[&str],
        output_names: &[&str],
        fresh: bool,
    ) -> Result<Bound, StoreError> {
        let stored = self.fingerprint()?;
        if !fresh {
            self.check(fp)?;
        }
        let tx = self.conn.transaction().map_err(|e| sql(&self.path, e))?;
        let discarded = if fresh {
            // The optimisation stage's simulations belong to the study the store held too.
            tx.execute("DELETE FROM designs", [])
                .map_err(|e| sql(&self.path, e))?;
            tx.execute("DELETE FROM evaluations", [])
                .map_err(|e| sql(&self.path, e))?
        } else {
            0
        };
        tx.commit().map_err(|e| sql(&self.path, e))?;
        let names = |n: &[&str]| serde_json::to_string(n).expect("names serialise");
        self.set_meta("fingerprint", &fp.hash)?;
        self.set_meta("fingerprint_parts", &fp.parts.to_string())?;
        self.set_meta("study", study_text)?;
        self.set_meta("factor_names", &names(factor_names))?;
        self.set_meta("output_names", &names(output_names))?;
        if stored.is_none() || fresh {
            self.set_meta("flexsa_version", env!("CARGO_PKG_VERSION"))?;
            self.set_meta("created_at", &crate::timestamp::timestamp_utc())?;
        }
        Ok(Bound {
            new: stored.is_none(),
            discarded,
        })
    }

    /// Number of stored evaluations.
    pub fn len(&self) -> Result<usize, StoreError> {
        self.conn
            .query_row("SELECT count(*) FROM evaluations", [], |r| {
                r.get::<_, i64>(0)
            })
            .map(|n| n as usize)
            .map_err(|e| self.err(e))
    }

    pub fn is_empty(&self) -> Result<bool, StoreError> {
        Ok(self.len()? == 0)
    }

    /// The stored column names (`factor_names` or `output_names`).
    fn names(&self, key: &str) -> Result<Vec<String>, StoreError> {
        let text = self.meta(key)?.ok_or_else(|| StoreError::NotAStore {
            path: self.path.clone(),
            detail: format!("it has no {key} (no run has used it)"),
        })?;
        serde_json::from_str(&text).map_err(|e| StoreError::NotAStore {
            path: self.path.clone(),
            detail: format!("its {key} are not a JSON list ({e})"),
        })
    }

    /// Fills `checkpoint` with the stored evaluations of `design` (canonical order). Rows the
    /// design does not have (base rows beyond its N, BA rows of a first-order design) are left
    /// in the store. A damaged row (its checksum does not match) is left out and named, so
    /// the batch computes it again; each intact row's factor values must equal the design's
    /// bit for bit.
    pub fn load(
        &self,
        design: &SaltelliDesign,
        checkpoint: &mut Checkpoint,
    ) -> Result<Loaded, StoreError> {
        self.load_base_rows(design, 0..design.layout().base_samples, checkpoint)
    }

    /// As [`Store::load`], for the designs of base rows `base_rows` only (a shard): the
    /// checkpoint holds those designs alone, its index 0 being base row `base_rows.start`'s A.
    pub fn load_base_rows(
        &self,
        design: &SaltelliDesign,
        base_rows: Range<usize>,
        checkpoint: &mut Checkpoint,
    ) -> Result<Loaded, StoreError> {
        let layout = design.layout();
        let first = base_rows.start * layout.rows_per_base();
        let width = self.names("output_names").map(|n| n.len()).unwrap_or(0);
        let mut stmt = self
            .conn
            .prepare(&format!(
                "SELECT {ROW_COLUMNS}, {} FROM evaluations
                 WHERE base_row >= ?1 AND base_row < ?2 ORDER BY base_row, block",
                self.checksum_column()
            ))
            .map_err(|e| self.err(e))?;
        let mut rows = stmt
            .query([base_rows.start as i64, base_rows.end as i64])
            .map_err(|e| self.err(e))?;
        let mut loaded = Loaded::default();
        while let Some(row) = rows.next().map_err(|e| sql(&self.path, e))? {
            let r = StoredRow::read(row).map_err(|e| sql(&self.path, e))?;
            if !self.intact(&r) {
                loaded
                    .damaged
                    .push(DamagedRow::new(r.base_row, r.block, layout.dim));
                continue;
            }
            let Some(block) = block_from_code(r.block, layout.dim) else {
                continue;
            };
            if matches!(block, Block::BA(_)) && !layout.second_order {
                continue;
            }
            let k = r.base_row as usize * layout.rows_per_base() + layout.offset(block);
            if r.x != to_bytes(design.point(k)) {
                return Err(StoreError::DesignMismatch {
                    path: self.path.clone(),
                    base_row: r.base_row,
                    block: block_name(block),
                    detail: format!("store {:?}, design {:?}", from_bytes(&r.x), design.point(k)),
                });
            }
            let y = from_bytes(&r.y);
            if y.len() != width {
                return Err(StoreError::NotAStore {
                    path: self.path.clone(),
                    detail: format!(
                        "base row {}, block {} holds {} outputs; its output_names list {width}",
                        r.base_row,
                        block_name(block),
                        y.len()
                    ),
                });
            }
            let status = if r.status == "ok" {
                DesignStatus::Ok {
                    flags: DesignFlags {
                        outside_small_deflection: r.outside_small_deflection != 0,
                        above_yield: r.above_yield != 0,
                    },
                }
            } else {
                DesignStatus::Failed {
                    kind: FailureKind::parse(r.failure_kind.as_deref().unwrap_or("")),
                    error: r.error.unwrap_or_default(),
                }
            };
            checkpoint.record(k - first, &y, status);
            loaded.rows += 1;
        }
        Ok(loaded)
    }

    /// Moves the store to a writer thread in `scope`, fed by the returned [`Recorder`] (an
    /// observer of a batch over a design of `layout`). If a write fails, the writer sets
    /// `failed` (which the batch polls, to stop) and ends; [`Recorder::finish`] returns the error.
    pub fn start_writer<'scope, 'env>(
        self,
        scope: &'scope Scope<'scope, 'env>,
        layout: Layout,
        failed: &'env AtomicBool,
    ) -> Recorder<'scope> {
        self.start_writer_from(scope, layout, 0, failed)
    }

    /// As [`Store::start_writer`], for a batch over the designs from canonical index `first`
    /// on (a shard): the batch's design `k` is the study's design `first + k`.
    pub fn start_writer_from<'scope, 'env>(
        self,
        scope: &'scope Scope<'scope, 'env>,
        layout: Layout,
        first: usize,
        failed: &'env AtomicBool,
    ) -> Recorder<'scope> {
        let (tx, rx) = mpsc::channel::<Record>();
        let handle = scope.spawn(move || {
            let result = self.write_all(&rx);
            if result.is_err() {
                failed.store(true, Ordering::SeqCst);
            }
            result
        });
        Recorder {
            tx: Some(tx),
            layout,
            first,
            handle: Some(handle),
        }
    }

    /// The writer loop. It wakes every [`DRAIN_INTERVAL`] (not once per row: on a machine with
    /// as many cores as workers, a wake-up per row would preempt a worker each time), inserts
    /// every waiting row into the open transaction and commits it once it holds
    /// [`COMMIT_ROWS`] rows or its first row is [`COMMIT_INTERVAL`] old; it commits what is
    /// left when the channel closes ([`Recorder::finish`] wakes it at once).
    fn write_all(&self, rx: &mpsc::Receiver<Record>) -> Result<WriterStats, StoreError> {
        let mut stats = WriterStats::default();
        let mut pending = 0usize;
        let mut first = Instant::now();
        loop {
            std::thread::park_timeout(DRAIN_INTERVAL);
            loop {
                match rx.try_recv() {
                    Ok(record) => {
                        if pending == 0 {
                            self.conn
                                .execute_batch("BEGIN IMMEDIATE")
                                .map_err(|e| self.err(e))?;
                            first = Instant::now();
                        }
                        self.insert(&record)?;
                        pending += 1;
                        stats.rows += 1;
                    }
                    Err(mpsc::TryRecvError::Empty) => break,
                    Err(mpsc::TryRecvError::Disconnected) => {
                        if pending > 0 {
                            self.commit()?;
                            stats.commits += 1;
                        }
                        return Ok(stats);
                    }
                }
            }
            if pending > 0 && (pending >= COMMIT_ROWS || first.elapsed() >= COMMIT_INTERVAL) {
                self.commit()?;
                stats.commits += 1;
                pending = 0;
            }
        }
    }

    fn commit(&self) -> Result<(), StoreError> {
        self.conn.execute_batch("COMMIT").map_err(|e| {
            let _ = self.conn.execute_batch("ROLLBACK");
            self.err(e)
        })
    }

    fn insert(&self, r: &Record) -> Result<(), StoreError> {
        let mut stmt = self
            .conn
            .prepare_cached(
                "INSERT OR REPLACE INTO evaluations
                 (base_row, block, x, y, status, failure_kind, error,
                  outside_small_deflection, above_yield, finished_at, checksum)
                 VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11)",
            )
            .map_err(|e| self.err(e))?;
        let columns = Columns {
            base_row: r.base_row,
            block: r.block,
            x: &r.x,
            y: &r.y,
            status: if r.kind.is_none() { "ok" } else { "failed" },
            failure_kind: r.kind,
            error: r.error.as_deref(),
            outside_small_deflection: r.flags.outside_small_deflection as i64,
            above_yield: r.flags.above_yield as i64,
        };
        stmt.execute(params![
            columns.base_row,
            columns.block,
            columns.x,
            columns.y,
            columns.status,
            columns.failure_kind,
            columns.error,
            columns.outside_small_deflection,
            columns.above_yield,
            r.finished_at,
            columns.checksum(),
        ])
        .map(|_| ())
        .map_err(|e| self.err(e))
    }

    /// Writes every stored evaluation as CSV (none if any row is damaged), in canonical order (by base row, then A,
    /// AB_1..AB_D, BA_1..BA_D, B): `base_row`, `block`, the factors, every output, `status`,
    /// `failure_kind`, the two flags (0/1), `error`. Values are shortest round-trip decimals;
    /// a failed design's outputs are empty cells (NaN to pandas).
    pub fn export_csv<W: Write>(&self, w: W) -> Result<ExportSummary, ExportError> {
        self.refuse_damaged()?;
        let factors = self.names("factor_names")?;
        let outputs = self.names("output_names")?;
        let dim = factors.len();
        let mut w = std::io::BufWriter::new(w);
        let mut header: Vec<String> = vec!["base_row".into(), "block".into()];
        header.extend(factors.iter().map(|n| csv_field(n)));
        header.extend(outputs.iter().map(|n| csv_field(n)));
        header.extend(
            [
                "status",
                "failure_kind",
                "outside_small_deflection",
                "above_yield",
                "error",
            ]
            .map(String::from),
        );
        writeln!(w, "{}", header.join(","))?;
        let order = format!(
            "SELECT base_row, block, x, y, status, failure_kind, error,
                    outside_small_deflection, above_yield
             FROM evaluations
             ORDER BY base_row, CASE WHEN block = 0 THEN 0 WHEN block = 1 THEN {} ELSE block - 1 END",
            2 * dim + 1
        );
        let mut stmt = self.conn.prepare(&order).map_err(|e| self.err(e))?;
        let mut rows = stmt.query([]).map_err(|e| self.err(e))?;
        let mut summary = ExportSummary { rows: 0, failed: 0 };
        while let Some(row) = rows.next().map_err(|e| sql(&self.path, e))? {
            let get = |e: rusqlite::Error| sql(&self.path, e);
            let base_row: i64 = row.get(0).map_err(get)?;
            let code: i64 = row.get(1).map_err(get)?;
            let block = block_from_code(code, dim)
                .map(block_name)
                .unwrap_or_else(|| format!("code_{code}"));
            write!(w, "{base_row},{block}")?;
            for v in from_bytes(&row.get::<_, Vec<u8>>(2).map_err(get)?) {
                write!(w, ",{v:?}")?;
            }
            for v in from_bytes(&row.get::<_, Vec<u8>>(3).map_err(get)?) {
                if v.is_nan() {
                    w.write_all(b",")?;
                } else {
                    write!(w, ",{v:?}")?;
                }
            }
            let status: String = row.get(4).map_err(get)?;
            let kind: Option<String> = row.get(5).map_err(get)?;
            let error: Option<String> = row.get(6).map_err(get)?;
            let osd: i64 = row.get(7).map_err(get)?;
            let ay: i64 = row.get(8).map_err(get)?;
            writeln!(
                w,
                ",{status},{},{osd},{ay},{}",
                kind.unwrap_or_default(),
                csv_field(&error.unwrap_or_default())
            )?;
            summary.rows += 1;
            summary.failed += usize::from(status != "ok");
        }
        w.flush()?;
        Ok(summary)
    }
}

/// Why an export failed: the store, or the output.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    #[error("{0}")]
    Store(#[from] StoreError),
    #[error("cannot write the CSV: {0}")]
    Io(#[from] std::io::Error),
}

/// An SQLite error of the store at `path`: `Damaged` where SQLite finds the file corrupt.
fn sql(path: &str, source: rusqlite::Error) -> StoreError {
    match &source {
        rusqlite::Error::SqliteFailure(f, _)
            if matches!(
                f.code,
                rusqlite::ErrorCode::DatabaseCorrupt | rusqlite::ErrorCode::NotADatabase
            ) =>
        {
            StoreError::Damaged {
                path: path.to_string(),
                detail: source.to_string(),
            }
        }
        _ => StoreError::Sqlite {
            path: path.to_string(),
            source,
        },
    }
}

/// A CSV field, quoted when it holds a comma, a quote or a line break.
fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// One finished evaluation on its way to the writer.
struct Record {
    base_row: i64,
    block: i64,
    x: Vec<u8>,
    y: Vec<u8>,
    /// `None` for a success.
    kind: Option<&'static str>,
    error: Option<String>,
    flags: DesignFlags,
    /// Unix time the evaluation finished, s.
    finished_at: f64,
}

/// Now as Unix time, s (the `finished_at` column).
fn unix_now() -> f64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
}

/// The store's observer of a batch: sends each evaluated design to the writer thread.
pub struct Recorder<'scope> {
    tx: Option<mpsc::Sender<Record>>,
    layout: Layout,
    /// Canonical index of the batch's design 0.
    first: usize,
    handle: Option<ScopedJoinHandle<'scope, Result<WriterStats, StoreError>>>,
}

impl Recorder<'_> {
    /// Closes the channel, waits for the last commit and returns what the writer did.
    pub fn finish(mut self) -> Result<WriterStats, StoreError> {
        self.tx.take();
        let handle = self.handle.take().expect("finish is called once");
        handle.thread().unpark();
        handle.join().expect("the store writer does not panic")
    }
}

impl Observer for Recorder<'_> {
    fn evaluated(&self, index: usize, x: &[f64], outputs: &[f64], status: &DesignStatus) {
        let rpb = self.layout.rows_per_base();
        let index = self.first + index;
        let (base_row, pos) = (index / rpb, index % rpb);
        let d = self.layout.dim;
        let block = match pos {
            0 => Block::A,
            _ if pos == rpb - 1 => Block::B,
            _ if pos <= d => Block::AB(pos - 1),
            _ => Block::BA(pos - 1 - d),
        };
        let (kind, error, flags) = match status {
            DesignStatus::Ok { flags } => (None, None, *flags),
            DesignStatus::Failed { kind, error } => (
                Some(kind.as_str()),
                Some(error.clone()),
                DesignFlags::default(),
            ),
            DesignStatus::Skipped => return,
        };
        let record = Record {
            base_row: base_row as i64,
            block: block_code(block, self.layout.dim),
            x: to_bytes(x),
            y: to_bytes(outputs),
            kind,
            error,
            flags,
            finished_at: unix_now(),
        };
        if let Some(tx) = &self.tx {
            // A closed channel means the writer failed; `finish` reports why.
            let _ = tx.send(record);
        }
    }
}

/// One simulation of the optimisation stage, as the `designs` table keeps it: every output,
/// or why the design could not be simulated.
pub type DesignOutcome = Result<Vec<f64>, String>;

impl Store {
    /// Every stored simulation of the optimisation stage (`designs`), keyed by its factor
    /// values; a damaged row (its checksum does not match) is left out, to be simulated again.
    /// Empty for a store from before the table (schema version 3), which gains it when opened
    /// for writing.
    pub fn load_designs(&self) -> Result<Vec<(Vec<f64>, DesignOutcome)>, StoreError> {
        if self.schema_version()? < schema::DESIGNS_VERSION {
            return Ok(Vec::new());
        }
        let mut stmt = self
            .conn
            .prepare("SELECT x, y, status, error, checksum FROM designs")
            .map_err(|e| self.err(e))?;
        let mut rows = stmt.query([]).map_err(|e| self.err(e))?;
        let mut out = Vec::new();
        while let Some(row) = rows.next().map_err(|e| self.err(e))? {
            let read = |row: &rusqlite::Row| -> rusqlite::Result<_> {
                Ok((
                    row.get::<_, Vec<u8>>(0)?,
                    row.get::<_, Vec<u8>>(1)?,
                    row.get::<_, String>(2)?,
                    row.get::<_, Option<String>>(3)?,
                    row.get::<_, i64>(4)?,
                ))
            };
            let (x, y, status, error, checksum) = read(row).map_err(|e| self.err(e))?;
            if design_columns(&x, &y, &status, error.as_deref()).checksum() != checksum {
                continue;
            }
            let outcome = if status == "ok" {
                Ok(from_bytes(&y))
            } else {
                Err(error.unwrap_or_default())
            };
            out.push((from_bytes(&x), outcome));
        }
        Ok(out)
    }

    /// Keeps one simulation of the optimisation stage (one transaction: a kill loses at most
    /// the simulation in progress).
    pub fn record_design(&self, x: &[f64], outcome: &DesignOutcome) -> Result<(), StoreError> {
        let x = to_bytes(x);
        let (y, status, error) = match outcome {
            Ok(y) => (to_bytes(y), "ok", None),
            Err(e) => (Vec::new(), "failed", Some(e.as_str())),
        };
        let checksum = design_columns(&x, &y, status, error).checksum();
        self.conn
            .execute(
                "INSERT OR REPLACE INTO designs (x, y, status, error, finished_at, checksum)
                 VALUES (?1, ?2, ?3, ?4, ?5, ?6)",
                rusqlite::params![x, y, status, error, unix_now(), checksum],
            )
            .map_err(|e| self.err(e))?;
        Ok(())
    }
}

/// A `designs` row as checksum columns: the key of an evaluation row is (-1, -1), which no
/// evaluation has, so the two tables' rows never share an encoding.
fn design_columns<'a>(
    x: &'a [u8],
    y: &'a [u8],
    status: &'a str,
    error: Option<&'a str>,
) -> checksum::Columns<'a> {
    checksum::Columns {
        base_row: -1,
        block: -1,
        x,
        y,
        status,
        failure_kind: None,
        error,
        outside_small_deflection: 0,
        above_yield: 0,
    }
}
