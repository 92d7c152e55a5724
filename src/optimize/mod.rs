//! Constrained minimisation over a box of factors: the problem ([`Problem`]: an objective and
//! constraints g_i(x) >= 0, evaluated together, as one simulation gives every output) apart from
//! the solver ([`minimize`]: COBYLA, Powell's derivative-free method with linear models of each
//! constraint, from the `cobyla` crate) and what it records ([`Minimum::history`]: every
//! evaluation, in order, for a store).
//!
//! The solver works in the unit cube (each factor scaled to [0, 1] by its bounds, so a step means
//! the same share of every range) from one or more starting points, and returns the best
//! feasible point over all starts (or, with none feasible, the least infeasible one). An
//! evaluation that fails (a simulation that does not finish) counts as infeasible by a whole
//! unit on every constraint with the worst objective seen, so COBYLA steps away from it.

use std::cell::RefCell;

use rayon::prelude::*;

/// A minimisation problem over a box.
pub trait Problem {
    /// The box: `(lower, upper)` per factor, lower < upper.
    fn bounds(&self) -> &[(f64, f64)];
    /// How many constraints [`Problem::evaluate`] returns.
    fn constraints(&self) -> usize;
    /// The objective and the constraints' values at `x` (factor units; each constraint met
    /// where its value is >= 0, ideally scaled so that 1 is a large violation), or `None` where
    /// `x` cannot be evaluated.
    fn evaluate(&self, x: &[f64]) -> Option<Evaluation>;
}

/// What one point gives.
#[derive(Clone, Debug, PartialEq)]
pub struct Evaluation {
    pub objective: f64,
    /// g_i(x), met where >= 0.
    pub constraints: Vec<f64>,
}

impl Evaluation {
    /// The largest violation, 0 where every constraint is met.
    pub fn violation(&self) -> f64 {
        self.constraints.iter().fold(0.0, |v, &g| v.max(-g))
    }
}

/// Settings of [`minimize`].
#[derive(Clone, Debug)]
pub struct Options {
    /// Evaluations allowed per start.
    pub max_evaluations: usize,
    /// The first step, as a share of each factor's range.
    pub initial_step: f64,
    /// The final step (COBYLA's trust radius), as a share of each factor's range.
    pub final_step: f64,
    /// A point counts as feasible where its largest violation is at most this.
    pub feasibility: f64,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            max_evaluations: 400,
            initial_step: 0.2,
            final_step: 1e-4,
            feasibility: 1e-6,
        }
    }
}

/// One evaluated point.
#[derive(Clone, Debug, PartialEq)]
pub struct Point {
    pub x: Vec<f64>,
    /// `None`: the point could not be evaluated.
    pub evaluation: Option<Evaluation>,
}

/// The result of [`minimize`].
#[derive(Clone, Debug)]
pub struct Minimum {
    /// The best point: the lowest objective among the feasible ones, or the least infeasible.
    pub x: Vec<f64>,
    pub evaluation: Evaluation,
    pub feasible: bool,
    /// Every point evaluated, in order, over all starts.
    pub history: Vec<Point>,
}

/// Why [`minimize`] could not run.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum OptimizeError {
    #[error(
        "bounds of factor {factor}: [{lower}, {upper}] is not a finite range with lower < upper"
    )]
    Bounds {
        factor: usize,
        lower: f64,
        upper: f64,
    },
    #[error("start {start}: {len} values for {dim} factors, or a value outside the bounds")]
    Start {
        start: usize,
        len: usize,
        dim: usize,
    },
    #[error("no start given")]
    NoStart,
    #[error("no point could be evaluated")]
    NothingEvaluated,
}

struct Record<'p, P: Problem + ?Sized> {
    problem: &'p P,
    history: Vec<Point>,
    /// The last point's unit coordinates and evaluation: COBYLA asks for the objective and then
    /// each constraint at the same point, which is one evaluation of the problem.
    last: Option<(Vec<f64>, Option<Evaluation>)>,
    worst: f64,
}

impl<P: Problem + ?Sized> Record<'_, P> {
    fn at(&mut self, unit: &[f64]) -> Option<Evaluation> {
        if let Some((u, e)) = &self.last {
            if u.as_slice() == unit {
                return e.clone();
            }
        }
        let x = to_factors(self.problem.bounds(), unit);
        let e = self
            .problem
            .evaluate(&x)
            .filter(|e| e.objective.is_finite() && e.constraints.iter().all(|g| g.is_finite()));
        if let Some(e) = &e {
            self.worst = self.worst.max(e.objective);
        }
        self.history.push(Point {
            x,
            evaluation: e.clone(),
        });
        self.last = Some((unit.to_vec(), e.clone()));
        e
    }
}

fn to_factors(bounds: &[(f64, f64)], unit: &[f64]) -> Vec<f64> {
    bounds
        .iter()
        .zip(unit)
        .map(|(&(lo, hi), &u)| (lo + u.clamp(0.0, 1.0) * (hi - lo)).clamp(lo, hi))
        .collect()
}

/// Minimises `problem` from each of `starts` (factor units) with COBYLA, within its bounds, the
/// starts in parallel on the current rayon pool; the best point over all starts and every
/// evaluation. Deterministic: the same problem and starts give the same points in the same
/// order (start by start) on any thread count.
pub fn minimize<P: Problem + Sync + ?Sized>(
    problem: &P,
    starts: &[Vec<f64>],
    options: &Options,
) -> Result<Minimum, OptimizeError> {
    let bounds = problem.bounds();
    for (factor, &(lower, upper)) in bounds.iter().enumerate() {
        if !(lower.is_finite() && upper.is_finite() && lower < upper) {
            return Err(OptimizeError::Bounds {
                factor,
                lower,
                upper,
            });
        }
    }
    if starts.is_empty() {
        return Err(OptimizeError::NoStart);
    }
    let dim = bounds.len();
    let mut unit_starts = Vec::with_capacity(starts.len());
    for (start, x) in starts.iter().enumerate() {
        let inside = x.len() == dim
            && x.iter()
                .zip(bounds)
                .all(|(&v, &(lo, hi))| (lo..=hi).contains(&v));
        if !inside {
            return Err(OptimizeError::Start {
                start,
                len: x.len(),
                dim,
            });
        }
        unit_starts.push(
            x.iter()
                .zip(bounds)
                .map(|(&v, &(lo, hi))| (v - lo) / (hi - lo))
                .collect::<Vec<_>>(),
        );
    }
    // The starts are independent searches: run in parallel, their histories joined in start
    // order, so the result does not depend on the threads.
    let unit_box = vec![(0.0, 1.0); dim];
    let histories: Vec<Vec<Point>> = unit_starts
        .par_iter()
        .map(|u| search(problem, u, &unit_box, options))
        .collect();
    let history: Vec<Point> = histories.into_iter().flatten().collect();
    let best = best_point(&history, options.feasibility).ok_or(OptimizeError::NothingEvaluated)?;
    let (x, evaluation) = (
        history[best].x.clone(),
        history[best].evaluation.clone().unwrap(),
    );
    let feasible = evaluation.violation() <= options.feasibility;
    Ok(Minimum {
        x,
        evaluation,
        feasible,
        history,
    })
}

/// One COBYLA search from `start` (unit coordinates): every point it evaluated, in order.
fn search<P: Problem + Sync + ?Sized>(
    problem: &P,
    start: &[f64],
    unit_box: &[(f64, f64)],
    options: &Options,
) -> Vec<Point> {
    let dim = start.len();
    let record = RefCell::new(Record {
        problem,
        history: Vec::new(),
        last: None,
        worst: f64::NEG_INFINITY,
    });
    let objective = |u: &[f64], _: &mut ()| {
        let mut r = record.borrow_mut();
        match r.at(u) {
            Some(e) => e.objective,
            None if r.worst.is_finite() => r.worst,
            None => 0.0,
        }
    };
    let constraints: Vec<Box<dyn Fn(&[f64], &mut ()) -> f64 + '_>> = (0..problem.constraints())
        .map(|i| {
            let record = &record;
            Box::new(
                move |u: &[f64], _: &mut ()| match record.borrow_mut().at(u) {
                    Some(e) => e.constraints[i],
                    None => -1.0,
                },
            ) as Box<dyn Fn(&[f64], &mut ()) -> f64 + '_>
        })
        .collect();
    // The status is not needed: every point is in the record, and the best is chosen there.
    let _ = cobyla::minimize(
        objective,
        start,
        unit_box,
        &constraints,
        (),
        options.max_evaluations,
        cobyla::RhoBeg::All(options.initial_step),
        Some(cobyla::StopTols {
            xtol_abs: vec![options.final_step; dim],
            ..cobyla::StopTols::default()
        }),
    );
    drop(constraints);
    record.into_inner().history
}

/// The index of the best evaluated point: the lowest objective among the feasible ones, or
/// with none feasible the least violation (the first of equals).
pub fn best_point(history: &[Point], feasibility: f64) -> Option<usize> {
    let evaluated = || {
        history
            .iter()
            .enumerate()
            .filter_map(|(i, p)| p.evaluation.as_ref().map(|e| (i, e)))
    };
    let feasible = evaluated()
        .filter(|(_, e)| e.violation() <= feasibility)
        .min_by(|a, b| a.1.objective.total_cmp(&b.1.objective));
    feasible
        .or_else(|| evaluated().min_by(|a, b| a.1.violation().total_cmp(&b.1.violation())))
        .map(|(i, _)| i)
}

/// What stops a factor's move in [`tolerances`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Stop {
    /// The objective rose by the share asked.
    Objective,
    /// The constraint with this index broke.
    Constraint(usize),
    /// The point could not be evaluated.
    Failed,
    /// The factor reached its bound first.
    Bound,
}

/// How far one factor may move from a point, alone, in each direction (factor units).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Tolerance {
    pub down: f64,
    pub down_stop: Stop,
    pub up: f64,
    pub up_stop: Stop,
}

/// Bisection steps per direction in [`tolerances`]: the distance is found to 2^-20 (1e-6) of
/// the way to the bound.
const TOLERANCE_STEPS: usize = 20;

/// How sensitive the point `x` (an optimum) is: for each factor, how far it may move alone,
/// down and up, before the objective rises by `rise` (a share of |f(x)|, e.g. 0.05), a
/// constraint breaks or the point cannot be evaluated, up to its bound. Each distance is the
/// first crossing found by bisection between `x` and the bound (so it assumes the objective
/// rises steadily away from `x`), 1 + 2 D (1 + TOLERANCE_STEPS) evaluations at most.
pub fn tolerances<P: Problem + ?Sized>(
    problem: &P,
    x: &[f64],
    rise: f64,
    feasibility: f64,
) -> Option<Vec<Tolerance>> {
    let at_x = problem.evaluate(x)?;
    let ceiling = at_x.objective + rise * at_x.objective.abs();
    // Why a point is not acceptable, if it is not.
    let verdict = |p: &[f64]| -> Option<Stop> {
        match problem.evaluate(p) {
            None => Some(Stop::Failed),
            Some(e) => {
                if let Some(i) = e
                    .constraints
                    .iter()
                    .position(|&g| g < -feasibility)
                    .filter(|&i| at_x.constraints[i] >= -feasibility)
                {
                    Some(Stop::Constraint(i))
                } else if e.objective > ceiling {
                    Some(Stop::Objective)
                } else {
                    None
                }
            }
        }
    };
    let along = |i: usize, to: f64| -> (f64, Stop) {
        let moved = |t: f64| {
            let mut p = x.to_vec();
            p[i] = x[i] + t * (to - x[i]);
            p
        };
        if x[i] == to {
            return (0.0, Stop::Bound);
        }
        let Some(stop) = verdict(&moved(1.0)) else {
            return ((to - x[i]).abs(), Stop::Bound);
        };
        // Acceptable at `lo`, not at `hi` (for the reason `stop`).
        let (mut lo, mut hi, mut stop) = (0.0, 1.0, stop);
        for _ in 0..TOLERANCE_STEPS {
            let mid = 0.5 * (lo + hi);
            match verdict(&moved(mid)) {
                None => lo = mid,
                Some(s) => (hi, stop) = (mid, s),
            }
        }
        (lo * (to - x[i]).abs(), stop)
    };
    Some(
        problem
            .bounds()
            .iter()
            .enumerate()
            .map(|(i, &(lower, upper))| {
                let (down, down_stop) = along(i, lower);
                let (up, up_stop) = along(i, upper);
                Tolerance {
                    down,
                    down_stop,
                    up,
                    up_stop,
                }
            })
            .collect(),
    )
}
