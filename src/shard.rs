//! Shards: one study's evaluations split across machines (`flexsa run STUDY --shard I/N`).
//!
//! Shard `I` of `N` is the contiguous block of base rows `[I Nb / N, (I + 1) Nb / N)` of a
//! study of `Nb` base rows, with every design of those rows (A, B, AB_i, BA_i): the shards
//! share no design, their sizes differ by at most one base row, and each is a batch of its
//! own, resumable like any run, in its own store (`<name>.shard-I-of-N.flexsa.sqlite`). The
//! store holds the study's fingerprint, as any store, and the shard in its `meta` (`shard`:
//! index, count, base rows), so [`crate::store::merge`] and [`crate::store::status`] can tell
//! which designs belong where. A shard writes no report: `flexsa merge` combines the shard
//! stores and `flexsa run STUDY --store MERGED` analyses them.
//!
//! Under Slurm, `--shard slurm` takes `I` and `N` from the array job's environment
//! ([`Shard::from_slurm`]).

use std::ops::Range;

use crate::batch::StudyEvaluator;
use crate::pipeline::{evaluate_rows, open_store, with_threads, RunError, RunOptions};
use crate::sampling::Shard;
use crate::study::Study;

/// What a shard run did.
#[derive(Clone, Debug)]
pub struct ShardOutcome {
    pub shard: Shard,
    pub base_rows: Range<usize>,
    /// Designs in the shard.
    pub designs: usize,
    pub computed: usize,
    pub reused: usize,
    pub failed: usize,
    /// Stored evaluations found damaged and computed again.
    pub damaged_recomputed: usize,
    pub threads: usize,
    pub wall_s: f64,
    pub store: String,
}

/// Evaluates shard `shard` of `study` into the store of `opts` (required): the store's
/// evaluations of the shard are reused, every new one is committed as the batch runs. No
/// analysis: the shard's designs alone are no Saltelli design.
pub fn run_shard(study: &Study, shard: Shard, opts: &RunOptions) -> Result<ShardOutcome, RunError> {
    if study.chaos.is_some() {
        return Err(RunError::Input(
            "--shard: not available with analysis.method \"pce\" (its runs are few: base_samples); run the study whole".into(),
        ));
    }
    let target = opts
        .store
        .as_ref()
        .ok_or_else(|| RunError::Input("--shard needs a store; leave out --no-store".into()))?;
    shard
        .check_for(study.sampling.base_samples)
        .map_err(|e| RunError::Input(e.to_string()))?;
    let start = std::time::Instant::now();
    let (result, threads) = with_threads(opts.threads, || -> Result<ShardOutcome, RunError> {
        let design = study.design()?;
        let layout = design.layout();
        let rows = shard.base_rows(layout.base_samples);
        let evaluator = StudyEvaluator::new(study);
        let store = open_store(study, &evaluator, target, opts.study_text)?;
        store.bind_shard(shard, rows.clone(), target.fresh)?;
        let path = store.path().to_string();
        let (batch, damaged) = evaluate_rows(
            &evaluator,
            &design,
            rows.clone(),
            Some(store),
            opts.observer,
            opts.stop,
        )?;
        let designs = rows.len() * layout.rows_per_base();
        if batch.interrupted {
            return Err(RunError::Interrupted {
                completed: batch.completed,
                total: designs,
                during_analysis: false,
                stored_in: Some(path),
            });
        }
        Ok(ShardOutcome {
            shard,
            base_rows: rows,
            designs,
            computed: batch.computed(),
            reused: batch.reused,
            failed: batch.failures.len(),
            damaged_recomputed: damaged.len(),
            threads: 0,
            wall_s: 0.0,
            store: path,
        })
    })?;
    let mut outcome = result?;
    outcome.threads = threads;
    outcome.wall_s = start.elapsed().as_secs_f64();
    Ok(outcome)
}
