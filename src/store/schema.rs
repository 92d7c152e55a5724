//! The store's schema, as an ordered list of migrations tracked by `PRAGMA user_version`
//! (the scheme of cargo's `util/sqlite.rs`). Migrations are only ever appended: never edited,
//! reordered or removed, and each one is additive, so an older store opens in a newer flexsa.

/// Migration `i` brings a store from `user_version = i` to `i + 1`.
pub(crate) const MIGRATIONS: &[&str] = &[
    // 1: the study the store belongs to (key/value) and one row per finished evaluation.
    "CREATE TABLE meta (
        key   TEXT PRIMARY KEY NOT NULL,
        value TEXT NOT NULL
    );
    CREATE TABLE evaluations (
        base_row INTEGER NOT NULL,
        block    INTEGER NOT NULL,
        x        BLOB NOT NULL,
        y        BLOB NOT NULL,
        status   TEXT NOT NULL CHECK (status IN ('ok', 'failed')),
        failure_kind TEXT,
        error    TEXT,
        outside_small_deflection INTEGER NOT NULL,
        above_yield INTEGER NOT NULL,
        PRIMARY KEY (base_row, block)
    ) WITHOUT ROWID;",
    // 2: when each evaluation finished (Unix time, s; NULL in rows written before), for the
    // throughput `flexsa status` reports.
    "ALTER TABLE evaluations ADD COLUMN finished_at REAL;",
    // 3: the checksum of each evaluation (`checksum.rs`); the rows of an older store get
    // theirs in the same transaction (`Store::migrate`), so from here on every row has one.
    "ALTER TABLE evaluations ADD COLUMN checksum INTEGER;",
    // 4: the simulations of the optimisation stage, keyed by their factor values (a search
    // visits points of no Saltelli design), so that a stopped optimisation resumes.
    "CREATE TABLE designs (
        x        BLOB PRIMARY KEY NOT NULL,
        y        BLOB NOT NULL,
        status   TEXT NOT NULL CHECK (status IN ('ok', 'failed')),
        error    TEXT,
        finished_at REAL NOT NULL,
        checksum INTEGER NOT NULL
    ) WITHOUT ROWID;",
];

/// The first version with the optimisation stage's `designs` table.
pub(crate) const DESIGNS_VERSION: i64 = 4;

/// The first version whose rows all carry a checksum.
pub(crate) const CHECKSUM_VERSION: i64 = 3;

/// The schema version this build writes.
pub(crate) fn current_version() -> i64 {
    MIGRATIONS.len() as i64
}
