//! The parallel batch: every design of a sample evaluated once, in parallel, with results
//! kept in design order so the thread count never changes a number.
//!
//! A batch can start from a [`Checkpoint`] (designs already finished, e.g. loaded from the
//! store): those are never evaluated again, and the outcome is the same as if they had been.
//! Observers see every evaluated design ([`Observer::evaluated`]); the store's writer is one.

pub mod design_problem;
mod evaluator;
pub mod model_check;
mod progress;

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use rayon::prelude::*;
use serde::Serialize;

pub use evaluator::{DesignFlags, DesignStatus, Evaluator, FailureKind, StudyEvaluator};
pub use progress::{LogLines, Observer, Observers, ProgressBarObserver, Silent, LOG_INTERVAL};

/// One design that could not be evaluated.
#[derive(Clone, Debug, Serialize)]
pub struct FailedDesign {
    /// Row of the design in canonical (SALib) order.
    pub index: usize,
    /// Factor values, SI, factor order.
    pub design: Vec<f64>,
    pub kind: FailureKind,
    pub error: String,
}

/// What a batch produced.
#[derive(Clone, Debug)]
pub struct BatchOutcome {
    /// Output names, one per column.
    pub output_names: Vec<&'static str>,
    /// `columns[j][k]`: output j of design k; NaN where design k failed or was not run.
    pub columns: Vec<Vec<f64>>,
    /// Per design: where it stands against the model's stated validity.
    pub flags: Vec<DesignFlags>,
    pub failures: Vec<FailedDesign>,
    /// Designs finished (successfully or not) when the batch ended, reused ones included.
    pub completed: usize,
    /// Designs taken from the checkpoint, not evaluated by this batch.
    pub reused: usize,
    pub interrupted: bool,
    pub wall_s: f64,
}

impl BatchOutcome {
    pub fn column(&self, name: &str) -> Option<&[f64]> {
        self.output_names
            .iter()
            .position(|n| *n == name)
            .map(|j| self.columns[j].as_slice())
    }

    /// Designs this batch evaluated itself.
    pub fn computed(&self) -> usize {
        self.completed - self.reused
    }
}

/// Designs already finished before a batch starts: their outputs and status, canonical order.
#[derive(Clone, Debug)]
pub struct Checkpoint {
    width: usize,
    /// `values[k * width + j]`: output j of design k (NaN where not finished or failed).
    values: Vec<f64>,
    status: Vec<DesignStatus>,
}

impl Checkpoint {
    /// No design finished, for `evaluations` designs of `width` outputs each.
    pub fn new(evaluations: usize, width: usize) -> Checkpoint {
        Checkpoint {
            width,
            values: vec![f64::NAN; evaluations * width],
            status: vec![DesignStatus::Skipped; evaluations],
        }
    }

    /// Records design `k` as finished with `outputs` (one per output; ignored unless `Ok`).
    pub fn record(&mut self, k: usize, outputs: &[f64], status: DesignStatus) {
        let row = &mut self.values[k * self.width..(k + 1) * self.width];
        if matches!(status, DesignStatus::Ok { .. }) {
            row.copy_from_slice(outputs);
        } else {
            row.fill(f64::NAN);
        }
        self.status[k] = status;
    }

    /// The outputs of design `k` (NaN unless it finished successfully).
    pub fn outputs(&self, k: usize) -> &[f64] {
        &self.values[k * self.width..(k + 1) * self.width]
    }

    /// The status of design `k` (`Skipped` when not finished).
    pub fn status(&self, k: usize) -> &DesignStatus {
        &self.status[k]
    }

    pub fn is_finished(&self, k: usize) -> bool {
        !matches!(self.status[k], DesignStatus::Skipped)
    }

    /// Number of finished designs.
    pub fn finished(&self) -> usize {
        self.status
            .iter()
            .filter(|s| !matches!(s, DesignStatus::Skipped))
            .count()
    }

    pub fn evaluations(&self) -> usize {
        self.status.len()
    }
}

/// Evaluates every row of `points` (row-major, `dim` values each) on the current rayon pool.
///
/// `stop` is polled before each design: once set, the remaining designs are skipped and the
/// outcome says how far it got.
pub fn evaluate_all(
    evaluator: &dyn Evaluator,
    points: &[f64],
    dim: usize,
    observer: &dyn Observer,
    stop: &AtomicBool,
) -> BatchOutcome {
    let n = points.len() / dim;
    let checkpoint = Checkpoint::new(n, evaluator.output_names().len());
    evaluate_from(evaluator, points, dim, checkpoint, observer, &[stop])
}

/// As [`evaluate_all`], starting from `checkpoint`: its finished designs are kept as they are
/// and only the others are evaluated. The batch stops early once any flag in `stop` is set.
pub fn evaluate_from(
    evaluator: &dyn Evaluator,
    points: &[f64],
    dim: usize,
    checkpoint: Checkpoint,
    observer: &dyn Observer,
    stop: &[&AtomicBool],
) -> BatchOutcome {
    let start = Instant::now();
    let n = points.len() / dim;
    let output_names = evaluator.output_names().to_vec();
    let width = output_names.len();
    assert_eq!(
        (checkpoint.evaluations(), checkpoint.width),
        (n, width),
        "the checkpoint must match the design and the evaluator"
    );
    let reused = checkpoint.finished();
    let Checkpoint {
        mut values,
        mut status,
        ..
    } = checkpoint;
    let stopped = || stop.iter().any(|s| s.load(Ordering::Relaxed));
    observer.started(n);
    if reused > 0 {
        observer.advanced(reused);
    }
    // One design per rayon job: rayon's default split leaves runs of thousands of designs
    // that no idle worker can steal from, so the last run kept one core busy alone for about
    // 4 % of a study (a job costs well under a microsecond against about 1.5 ms per design).
    values
        .par_chunks_mut(width)
        .zip(status.par_iter_mut())
        .enumerate()
        .with_max_len(1)
        .for_each(|(k, (out, st))| {
            if !matches!(st, DesignStatus::Skipped) || stopped() {
                return;
            }
            let x = &points[k * dim..(k + 1) * dim];
            *st = evaluator.evaluate(x, out);
            if !matches!(st, DesignStatus::Ok { .. }) {
                out.fill(f64::NAN);
            }
            observer.evaluated(k, x, out, st);
            observer.advanced(1);
        });
    observer.finished();

    let mut columns = vec![Vec::with_capacity(n); width];
    for row in values.chunks(width) {
        for (col, v) in columns.iter_mut().zip(row) {
            col.push(*v);
        }
    }
    let mut failures = Vec::new();
    let mut flags = vec![DesignFlags::default(); n];
    let mut completed = 0;
    for (k, st) in status.into_iter().enumerate() {
        match st {
            DesignStatus::Ok { flags: f } => {
                completed += 1;
                flags[k] = f;
            }
            DesignStatus::Failed { kind, error } => {
                completed += 1;
                failures.push(FailedDesign {
                    index: k,
                    design: points[k * dim..(k + 1) * dim].to_vec(),
                    kind,
                    error,
                });
            }
            DesignStatus::Skipped => {}
        }
    }
    BatchOutcome {
        output_names,
        columns,
        flags,
        failures,
        completed,
        reused,
        interrupted: completed < n,
        wall_s: start.elapsed().as_secs_f64(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::AtomicUsize;
    use std::time::Duration;

    /// Design 0 is slow: it waits (up to a deadline) until every other design is finished.
    struct SlowFirst {
        finished: AtomicUsize,
        others: usize,
        others_done_before_it: AtomicBool,
    }

    impl Evaluator for SlowFirst {
        fn output_names(&self) -> &[&'static str] {
            &["y"]
        }
        fn evaluate(&self, x: &[f64], out: &mut [f64]) -> DesignStatus {
            if x[0] == 0.0 {
                let deadline = Instant::now() + Duration::from_secs(20);
                while self.finished.load(Ordering::SeqCst) < self.others {
                    if Instant::now() > deadline {
                        return DesignStatus::Ok {
                            flags: DesignFlags::default(),
                        };
                    }
                    std::thread::sleep(Duration::from_millis(1));
                }
                self.others_done_before_it.store(true, Ordering::SeqCst);
            } else {
                self.finished.fetch_add(1, Ordering::SeqCst);
            }
            out[0] = x[0];
            DesignStatus::Ok {
                flags: DesignFlags::default(),
            }
        }
    }

    /// Load balance, checked by construction rather than by timing: while one worker is held
    /// by a slow design, the other worker must be able to take every other design of the
    /// batch. Under rayon's default split the slow design's worker owns a run of about a
    /// quarter of the batch that nobody can steal, so the others never all finish and the
    /// slow design gives up at its deadline (this test then fails).
    #[test]
    fn a_slow_design_holds_up_no_other_design() {
        let n = 256;
        let points: Vec<f64> = (0..n).map(|k| k as f64).collect();
        let evaluator = SlowFirst {
            finished: AtomicUsize::new(0),
            others: n - 1,
            others_done_before_it: AtomicBool::new(false),
        };
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .expect("a pool");
        let stop = AtomicBool::new(false);
        let out = pool.install(|| evaluate_all(&evaluator, &points, 1, &Silent, &stop));
        assert_eq!(out.completed, n);
        assert_eq!(out.columns[0], points, "outputs in design order");
        assert!(
            evaluator.others_done_before_it.load(Ordering::SeqCst),
            "the other worker could not take the designs queued behind the slow one"
        );
    }
}
