//! `flexsa status STORE`: how far a store's study is. Designs done, failed and missing (per
//! shard for a shard store or a store merged from shards), the rows whose checksum does not
//! match (damaged), the throughput from the stored
//! `finished_at` times, and the time left at that throughput.
//!
//! Throughput counts only the time the store was being written: a gap of more than
//! [`IDLE_GAP_S`] between one finished evaluation and the next is a stopped run (a resume
//! days later, a queued array task) and is left out. For a merged store the shards' times
//! interleave, so the figure is the rate of all the machines together.

use std::fmt;
use std::ops::Range;
use std::path::Path;

use super::{block_from_code, block_name, StoreError, StoredShard};
use crate::sampling::{Block, Layout};
use crate::study::Study;

/// Longest gap between consecutive finished evaluations that still counts as work, s.
pub const IDLE_GAP_S: f64 = 60.0;

/// Designs of a range of base rows, by state.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Counts {
    pub designs: usize,
    /// Evaluated successfully.
    pub done: usize,
    pub failed: usize,
    pub missing: usize,
}

/// Evaluations per second over the time the store was written.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Throughput {
    pub evaluations_per_s: f64,
    /// Time counted, s.
    pub active_s: f64,
    /// Evaluations with a stored time.
    pub timed: usize,
}

/// Designs missing from consecutive base rows that miss the same blocks.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct MissingRange {
    pub base_rows: Range<usize>,
    /// Block names (`A`, `AB_1`, ...); empty means every block.
    pub blocks: Vec<String>,
    pub designs: usize,
}

impl fmt::Display for MissingRange {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let rows = if self.base_rows.len() == 1 {
            format!("base row {}", self.base_rows.start)
        } else {
            format!(
                "base rows {} to {}",
                self.base_rows.start,
                self.base_rows.end - 1
            )
        };
        if self.blocks.is_empty() {
            write!(f, "{rows}, every design ({})", self.designs)
        } else {
            write!(f, "{rows}, {} ({})", self.blocks.join(" "), self.designs)
        }
    }
}

/// Which stored evaluation each design of a study has: the state and finish time of each
/// design in canonical order.
pub(crate) struct Coverage {
    pub layout: Layout,
    /// 0 missing, 1 done, 2 failed.
    state: Vec<u8>,
    /// Unix time, s; NaN where unknown.
    finished_at: Vec<f64>,
    /// Stored rows that are not designs of this study (a larger N's, or BA rows of a
    /// first-order study).
    pub outside: usize,
}

impl Coverage {
    /// The coverage of `layout` by the evaluations in `store`.
    pub fn of(store: &super::Store, layout: Layout) -> Result<Coverage, StoreError> {
        let n = layout.evaluations();
        let mut c = Coverage {
            layout,
            state: vec![0; n],
            finished_at: vec![f64::NAN; n],
            outside: 0,
        };
        let time = if store.schema_version()? >= 2 {
            "finished_at"
        } else {
            "NULL"
        };
        let mut stmt = store
            .conn
            .prepare(&format!(
                "SELECT base_row, block, status, {time} FROM evaluations"
            ))
            .map_err(|e| store.err(e))?;
        let mut rows = stmt.query([]).map_err(|e| store.err(e))?;
        while let Some(row) = rows.next().map_err(|e| store.err(e))? {
            let get = |e| store.err(e);
            let base_row: i64 = row.get(0).map_err(get)?;
            let code: i64 = row.get(1).map_err(get)?;
            match c.index(base_row, code) {
                Some(k) => {
                    let status: String = row.get(2).map_err(get)?;
                    c.state[k] = if status == "ok" { 1 } else { 2 };
                    c.finished_at[k] = row
                        .get::<_, Option<f64>>(3)
                        .map_err(get)?
                        .unwrap_or(f64::NAN);
                }
                None => c.outside += 1,
            }
        }
        Ok(c)
    }

    /// The canonical index of the design stored as `(base_row, code)`, if it is one of this
    /// study's.
    pub fn index(&self, base_row: i64, code: i64) -> Option<usize> {
        design_index(&self.layout, base_row, code)
    }

    fn designs(&self, base_rows: &Range<usize>) -> Range<usize> {
        let per = self.layout.rows_per_base();
        base_rows.start * per..base_rows.end * per
    }

    pub fn counts(&self, base_rows: &Range<usize>) -> Counts {
        let mut c = Counts::default();
        for &s in &self.state[self.designs(base_rows)] {
            c.designs += 1;
            match s {
                1 => c.done += 1,
                2 => c.failed += 1,
                _ => c.missing += 1,
            }
        }
        c
    }

    /// The throughput over the designs of `base_rows` with a stored time (`None` with fewer
    /// than two, or no time between them).
    pub fn throughput(&self, base_rows: &Range<usize>) -> Option<Throughput> {
        let mut t: Vec<f64> = self.finished_at[self.designs(base_rows)]
            .iter()
            .copied()
            .filter(|t| t.is_finite())
            .collect();
        if t.len() < 2 {
            return None;
        }
        t.sort_by(f64::total_cmp);
        // Each gap is the time one more evaluation took (the first has no start time).
        let gaps: Vec<f64> = t
            .windows(2)
            .map(|w| w[1] - w[0])
            .filter(|gap| *gap <= IDLE_GAP_S)
            .collect();
        let active_s: f64 = gaps.iter().sum();
        (active_s > 0.0).then(|| Throughput {
            evaluations_per_s: gaps.len() as f64 / active_s,
            active_s,
            timed: t.len(),
        })
    }

    /// The missing designs of `base_rows`, as ranges of base rows missing the same blocks.
    pub fn missing(&self, base_rows: &Range<usize>) -> Vec<MissingRange> {
        let per = self.layout.rows_per_base();
        let blocks = self.layout.blocks();
        let mut out: Vec<MissingRange> = Vec::new();
        for r in base_rows.clone() {
            let lacking: Vec<String> = blocks
                .iter()
                .filter(|b| self.state[r * per + self.layout.offset(**b)] == 0)
                .map(|b| block_name(*b))
                .collect();
            if lacking.is_empty() {
                continue;
            }
            let designs = lacking.len();
            let names = if designs == per { Vec::new() } else { lacking };
            match out.last_mut() {
                Some(last) if last.base_rows.end == r && last.blocks == names => {
                    last.base_rows.end = r + 1;
                    last.designs += designs;
                }
                _ => out.push(MissingRange {
                    base_rows: r..r + 1,
                    blocks: names,
                    designs,
                }),
            }
        }
        out
    }
}

/// The canonical index in a design of `layout` of the evaluation stored as
/// `(base_row, code)`, if it is one of its designs.
pub(crate) fn design_index(l: &Layout, base_row: i64, code: i64) -> Option<usize> {
    let row = usize::try_from(base_row)
        .ok()
        .filter(|r| *r < l.base_samples)?;
    let block = block_from_code(code, l.dim)?;
    if matches!(block, Block::BA(_)) && !l.second_order {
        return None;
    }
    Some(row * l.rows_per_base() + l.offset(block))
}

/// One shard's part of a store.
#[derive(Clone, Debug)]
pub struct ShardPart {
    pub shard: StoredShard,
    pub counts: Counts,
    pub throughput: Option<Throughput>,
}

/// Where a store's study stands.
#[derive(Clone, Debug)]
pub struct StoreStatus {
    pub path: String,
    pub study: String,
    pub layout: Layout,
    /// The shard a shard store holds.
    pub shard: Option<StoredShard>,
    /// The designs the store is for: its shard's, or the whole study's.
    pub counts: Counts,
    pub throughput: Option<Throughput>,
    /// Per shard: the shard store's own, or those a merged store was made from.
    pub parts: Vec<ShardPart>,
    pub missing: Vec<MissingRange>,
    /// Stored rows that are not designs of the study.
    pub outside: usize,
    /// Stored rows whose checksum does not match: counted above as stored, never used; the
    /// next run of the study on this store computes them again.
    pub damaged: Vec<super::DamagedRow>,
    /// The pid of a run writing the store now.
    pub writer: Option<String>,
}

/// Missing ranges [`StoreStatus`]'s text lists before it says how many more.
pub const MISSING_LISTED: usize = 10;

/// The status of the store at `path` (read only: a run may be writing it).
pub fn status(path: &Path) -> Result<StoreStatus, StoreError> {
    let store = super::Store::open_read_only(path)?;
    let name = store.path().to_string();
    let text = store.meta("study")?.ok_or_else(|| StoreError::NotAStore {
        path: name.clone(),
        detail: "it holds no study yet (no run has used it)".into(),
    })?;
    let study = Study::parse(&text).map_err(|e| StoreError::NotAStore {
        path: name.clone(),
        detail: format!("its study is not valid ({e})"),
    })?;
    let layout = Layout {
        base_samples: study.sampling.base_samples,
        dim: study.factors.len(),
        second_order: study.sampling.second_order,
    };
    let coverage = Coverage::of(&store, layout)?;
    let shard = store.shard()?;
    let whole = 0..layout.base_samples;
    let rows = match &shard {
        Some(s) => s.base_rows[0].min(layout.base_samples)..s.base_rows[1].min(layout.base_samples),
        None => whole,
    };
    let mut shards: Vec<StoredShard> = shard.into_iter().collect();
    if let Some(merged) = store.meta("merged_from")? {
        let from: Vec<super::MergedFrom> =
            serde_json::from_str(&merged).map_err(|e| StoreError::NotAStore {
                path: name.clone(),
                detail: format!("its merged_from entry is not valid ({e})"),
            })?;
        for s in from.into_iter().filter_map(|m| m.shard) {
            if !shards.contains(&s) {
                shards.push(s);
            }
        }
        shards.sort_by_key(|s| (s.base_rows, s.shard.count));
    }
    let parts = shards
        .into_iter()
        .map(|s| {
            let r =
                s.base_rows[0].min(layout.base_samples)..s.base_rows[1].min(layout.base_samples);
            ShardPart {
                shard: s,
                counts: coverage.counts(&r),
                throughput: coverage.throughput(&r),
            }
        })
        .collect();
    Ok(StoreStatus {
        path: name,
        study: study.name.clone(),
        layout,
        shard,
        counts: coverage.counts(&rows),
        throughput: coverage.throughput(&rows),
        parts,
        missing: coverage.missing(&rows),
        outside: coverage.outside,
        damaged: store.damaged()?,
        writer: crate::files::FileLock::holder(path),
    })
}

/// A duration for people: `45.2 s`, `12 min 05 s`, `3 h 20 min`.
pub fn human_duration(s: f64) -> String {
    if s < 60.0 {
        format!("{s:.1} s")
    } else if s < 3600.0 {
        format!("{} min {:02} s", (s / 60.0) as u64, (s % 60.0) as u64)
    } else {
        format!(
            "{} h {:02} min",
            (s / 3600.0) as u64,
            ((s % 3600.0) / 60.0) as u64
        )
    }
}

fn rate(t: &Option<Throughput>, missing: usize) -> String {
    match t {
        Some(t) => {
            let left = if missing == 0 {
                "nothing left".to_string()
            } else {
                format!(
                    "about {} left at that rate",
                    human_duration(missing as f64 / t.evaluations_per_s)
                )
            };
            format!(
                "{:.2} evaluations/s over {} of work; {left}",
                t.evaluations_per_s,
                human_duration(t.active_s)
            )
        }
        None if missing == 0 => "nothing left".into(),
        None => {
            "throughput unknown (fewer than two evaluations with a stored time); time left unknown"
                .into()
        }
    }
}

fn counts_line(c: &Counts) -> String {
    format!(
        "{} of {} designs finished: {} done, {} failed, {} missing",
        c.done + c.failed,
        c.designs,
        c.done,
        c.failed,
        c.missing
    )
}

impl fmt::Display for StoreStatus {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let l = &self.layout;
        writeln!(f, "store {}", self.path)?;
        writeln!(
            f,
            "study \"{}\": {} base rows, second order {}, {} designs",
            self.study,
            l.base_samples,
            if l.second_order { "on" } else { "off" },
            l.evaluations()
        )?;
        if let Some(s) = &self.shard {
            writeln!(
                f,
                "shard {} (base rows {} to {})",
                s.shard,
                s.base_rows[0],
                s.base_rows[1].saturating_sub(1)
            )?;
        }
        writeln!(f, "{}", counts_line(&self.counts))?;
        writeln!(
            f,
            "throughput: {}",
            rate(&self.throughput, self.counts.missing)
        )?;
        if self.parts.len() > 1 || (self.shard.is_none() && !self.parts.is_empty()) {
            writeln!(f, "per shard:")?;
            for p in &self.parts {
                writeln!(
                    f,
                    "  shard {:<7} base rows {} to {}: {}; {}",
                    p.shard.shard.to_string(),
                    p.shard.base_rows[0],
                    p.shard.base_rows[1].saturating_sub(1),
                    counts_line(&p.counts),
                    rate(&p.throughput, p.counts.missing)
                )?;
            }
        }
        if !self.missing.is_empty() {
            writeln!(f, "missing:")?;
            for m in self.missing.iter().take(MISSING_LISTED) {
                writeln!(f, "  {m}")?;
            }
            if self.missing.len() > MISSING_LISTED {
                let rest: usize = self.missing[MISSING_LISTED..]
                    .iter()
                    .map(|m| m.designs)
                    .sum();
                writeln!(f, "  and {rest} more designs")?;
            }
        }
        if self.outside > 0 {
            writeln!(
                f,
                "also {} stored evaluations of other designs (a larger base_samples or second order), kept",
                self.outside
            )?;
        }
        if !self.damaged.is_empty() {
            writeln!(
                f,
                "damaged: {} stored evaluations whose checksum does not match their values ({}); never used: the next `flexsa run` of this study on this store computes them again",
                self.damaged.len(),
                super::DamagedRow::list(&self.damaged)
            )?;
        }
        match &self.writer {
            Some(pid) => writeln!(f, "being written now by flexsa (pid {pid})"),
            None => writeln!(f, "no run is writing it now"),
        }
    }
}
