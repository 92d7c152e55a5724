//! The parallel batch: every design of a sample evaluated once, in parallel, with results
//! kept in design order so the thread count never changes a number.

mod evaluator;
mod progress;

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use rayon::prelude::*;
use serde::Serialize;

pub use evaluator::{DesignFlags, DesignStatus, Evaluator, StudyEvaluator};
pub use progress::{Observer, ProgressBarObserver, Silent};

/// One design that could not be evaluated.
#[derive(Clone, Debug, Serialize)]
pub struct Failure {
    /// Row of the design in canonical (SALib) order.
    pub index: usize,
    /// Factor values, SI, factor order.
    pub design: Vec<f64>,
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
    pub failures: Vec<Failure>,
    /// Designs evaluated (successfully or not) before the batch ended.
    pub completed: usize,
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
    let start = Instant::now();
    let n = points.len() / dim;
    let output_names = evaluator.output_names().to_vec();
    let width = output_names.len();
    let mut values = vec![f64::NAN; n * width];
    let mut status: Vec<DesignStatus> = vec![DesignStatus::Skipped; n];
    observer.started(n);
    values
        .par_chunks_mut(width)
        .zip(status.par_iter_mut())
        .enumerate()
        .for_each(|(k, (out, st))| {
            if stop.load(Ordering::Relaxed) {
                return;
            }
            *st = evaluator.evaluate(&points[k * dim..(k + 1) * dim], out);
            if !matches!(st, DesignStatus::Ok { .. }) {
                out.fill(f64::NAN);
            }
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
            DesignStatus::Failed(error) => {
                completed += 1;
                failures.push(Failure {
                    index: k,
                    design: points[k * dim..(k + 1) * dim].to_vec(),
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
        interrupted: completed < n,
        wall_s: start.elapsed().as_secs_f64(),
    }
}
