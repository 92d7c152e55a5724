//! The optimisation stage: the study's design question (`optimize`) answered for each mass
//! budget. Each budget is a [`DesignProblem`] over the box of the study's factors, minimised
//! with COBYLA ([`crate::optimize::minimize`]) from the best sampled designs that meet its
//! requirements (or the least infeasible, or the box's centre when nothing was sampled), then
//! its optimum's tolerances. Every simulation goes through the store's `designs` table when
//! there is a store: a rerun replays the stored ones, so a stopped stage resumes where it
//! stopped and gives the same answer, on any thread count (each budget's sequence of points
//! depends on its own evaluations only).

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use rayon::prelude::*;
use serde_json::{Map, Value};

use crate::batch::design_problem::{DesignProblem, DesignProblemError};
use crate::model::RIGID_OUTPUTS;
use crate::optimize::{self, Evaluation, Options, Point, Problem, Stop};
use crate::report::optimization::{
    BudgetAnswer, FactorTolerance, OptimizationSection, RequirementAt,
};
use crate::store::memo::DesignMemo;
use crate::store::{DesignOutcome, Store};
use crate::study::optimize::{OptimizeSpec, Requirement};
use crate::study::{ModelSpec, Study, RATIO_FIELDS};

/// A requirement's margin below which it counts as active (binding) at an optimum: COBYLA
/// ends within about 1e-4 of each factor's range of the boundary.
pub const ACTIVE_MARGIN: f64 = 1e-3;

/// One evaluated design of the study's sample: its factor values and every arm output.
#[derive(Clone, Debug)]
pub struct Sampled {
    pub index: usize,
    pub x: Vec<f64>,
    pub outputs: [f64; RIGID_OUTPUTS.len()],
}

/// The sampled designs of a batch (`columns` in [`RIGID_OUTPUTS`] order first, as every arm
/// batch has them), failed ones left out; `point(k)` is design k's factor values.
pub fn sampled_designs<'a>(
    columns: &[Vec<f64>],
    designs: usize,
    point: impl Fn(usize) -> &'a [f64],
    factors: usize,
) -> Vec<Sampled> {
    (0..designs)
        .filter_map(|k| {
            let outputs: [f64; RIGID_OUTPUTS.len()] = std::array::from_fn(|j| columns[j][k]);
            outputs.iter().all(|v| v.is_finite()).then(|| Sampled {
                index: k,
                x: point(k)[..factors].to_vec(),
                outputs,
            })
        })
        .collect()
}

/// The simulations of the stage, kept (with a store) and replayed.
pub struct Simulations {
    memo: DesignMemo,
    /// Simulations run (not replayed) by this stage.
    pub computed: AtomicUsize,
    /// Simulations replayed from the store.
    pub replayed: AtomicUsize,
}

impl Simulations {
    /// With `store`: its stored simulations, replayed, and every new one written to it.
    pub fn new(store: Option<Store>) -> Result<Simulations, crate::store::StoreError> {
        Ok(Simulations {
            memo: DesignMemo::new(store)?,
            computed: AtomicUsize::new(0),
            replayed: AtomicUsize::new(0),
        })
    }

    fn outputs(&self, problem: &DesignProblem, x: &[f64]) -> DesignOutcome {
        if let Some(o) = self.memo.get(x) {
            self.replayed.fetch_add(1, Ordering::Relaxed);
            return o;
        }
        let outcome = problem.simulate(x).map(|o| o.to_vec());
        self.computed.fetch_add(1, Ordering::Relaxed);
        self.memo.record(x, outcome.clone());
        outcome
    }
}

/// A budget's problem as the solver sees it: simulations through [`Simulations`], none once
/// `stop` is set (the solver then runs out at once and the stage reports the interruption).
struct Tracked<'a> {
    problem: &'a DesignProblem,
    simulations: &'a Simulations,
    stop: &'a AtomicBool,
    /// Points evaluated (simulated or replayed).
    calls: AtomicUsize,
}

impl Problem for Tracked<'_> {
    fn bounds(&self) -> &[(f64, f64)] {
        self.problem.bounds()
    }

    fn constraints(&self) -> usize {
        self.problem.constraints()
    }

    fn evaluate(&self, x: &[f64]) -> Option<Evaluation> {
        if self.stop.load(Ordering::Relaxed) {
            return None;
        }
        self.calls.fetch_add(1, Ordering::Relaxed);
        let outputs = self.simulations.outputs(self.problem, x).ok()?;
        let outputs: [f64; RIGID_OUTPUTS.len()] = outputs.try_into().ok()?;
        Some(self.problem.judge(&outputs))
    }
}

impl StageError {
    /// 2 for a question that cannot be posed, 1 for a store that fails, 128 + the signal for
    /// a stopped stage.
    pub fn exit_code(&self) -> i32 {
        match self {
            StageError::Question(_) => crate::exit::BAD_INPUT,
            StageError::Store(_) => crate::exit::RUN_FAILED,
            StageError::Interrupted { .. } => crate::interrupt::exit_code(),
        }
    }
}

/// Why the stage could not answer.
#[derive(Debug, thiserror::Error)]
pub enum StageError {
    /// The question cannot be posed (exit 2, before any simulation).
    #[error("optimize: {0}")]
    Question(String),
    #[error("optimize: the store: {0}")]
    Store(String),
    #[error("optimize: stopped; {computed} simulations of the optimisation are kept{}", if *.stored { " in the store: rerun to resume" } else { " nowhere (no store)" })]
    Interrupted { computed: usize, stored: bool },
}

/// The budgets' problems, posed before any simulation: every check that can fail without one
/// (fields, outputs, limits, a budget below the lightest design in the box).
pub fn pose(study: &Study, spec: &OptimizeSpec) -> Result<Vec<DesignProblem>, StageError> {
    let ModelSpec::FlexibleArm { fixed } = &study.model else {
        return Err(StageError::Question(
            "the design question needs the flexible_arm model".into(),
        ));
    };
    spec.budgets()
        .into_iter()
        .map(|b| {
            DesignProblem::of_study(
                study,
                spec.minimize,
                spec.requirements(b, fixed.yield_strength),
            )
            .map_err(|e| {
                StageError::Question(match (&e, b) {
                    (DesignProblemError::Budget { .. }, _) => format!("mass_budgets: {e}"),
                    _ => e.to_string(),
                })
            })
        })
        .collect()
}

/// Answers `spec` for `study`: one [`BudgetAnswer`] per budget, in the order given, the
/// budgets in parallel. `sampled`: the study's evaluated designs (starts and the comparison).
pub fn answer(
    study: &Study,
    spec: &OptimizeSpec,
    problems: &[DesignProblem],
    sampled: &[Sampled],
    simulations: &Simulations,
    stop: &AtomicBool,
) -> Result<OptimizationSection, StageError> {
    let budgets = spec.budgets();
    let answers: Vec<BudgetAnswer> = budgets
        .par_iter()
        .zip(problems)
        .map(|(budget, problem)| {
            let tracked = Tracked {
                problem,
                simulations,
                stop,
                calls: AtomicUsize::new(0),
            };
            answer_budget(study, spec, *budget, problem, &tracked, sampled)
        })
        .collect();
    if let Some(e) = simulations.memo.take_write_error() {
        return Err(StageError::Store(e));
    }
    if stop.load(Ordering::Relaxed) {
        return Err(StageError::Interrupted {
            computed: simulations.computed.load(Ordering::Relaxed),
            stored: simulations.memo.stored(),
        });
    }
    Ok(OptimizationSection {
        minimize: spec.minimize,
        unit: unit_of(spec.minimize),
        budgets: answers,
    })
}

fn unit_of(output: &str) -> &'static str {
    crate::model::output_unit(output).unwrap_or("1")
}

fn answer_budget(
    study: &Study,
    spec: &OptimizeSpec,
    budget: Option<f64>,
    problem: &DesignProblem,
    tracked: &Tracked,
    sampled: &[Sampled],
) -> BudgetAnswer {
    let options = Options {
        max_evaluations: spec.max_evaluations / spec.starts,
        ..Options::default()
    };
    let judged: Vec<Point> = sampled
        .iter()
        .map(|s| Point {
            x: s.x.clone(),
            evaluation: Some(problem.judge(&s.outputs)),
        })
        .collect();
    let best_sampled = optimize::best_point(&judged, options.feasibility)
        .filter(|&i| judged[i].evaluation.as_ref().unwrap().violation() <= options.feasibility);
    let starts = starting_points(&judged, spec.starts, options.feasibility, problem.bounds());
    let minimum = optimize::minimize(tracked, &starts, &options);
    let requirements: Vec<&Requirement> = problem.requirements().collect();
    let Ok(minimum) = minimum else {
        return BudgetAnswer {
            mass_budget: budget,
            feasible: false,
            design: Map::new(),
            requirements: Vec::new(),
            best_sampled: None,
            improvement: None,
            tolerances: Vec::new(),
            evaluations: 0,
            finding: format!(
                "{}: no design of the box could be simulated.",
                budget_words(budget)
            ),
        };
    };
    let outputs: [f64; RIGID_OUTPUTS.len()] = tracked
        .simulations
        .outputs(problem, &minimum.x)
        .ok()
        .and_then(|o| o.try_into().ok())
        .expect("the optimum was evaluated");
    let at: Vec<RequirementAt> = requirements
        .iter()
        .zip(&minimum.evaluation.constraints)
        .map(|(r, &margin)| RequirementAt {
            requirement: r.describe(),
            output: r.output,
            value: outputs[output_index(r.output)],
            limit: r.limit.value(),
            margin,
            active: margin < ACTIVE_MARGIN,
        })
        .collect();
    let tolerances = if minimum.feasible {
        optimize::tolerances(
            tracked,
            &minimum.x,
            spec.tolerance_rise,
            options.feasibility,
        )
        .unwrap_or_default()
    } else {
        Vec::new()
    };
    let design = design_record(study, problem, &minimum.x, &outputs);
    let best = best_sampled.map(|i| {
        let s = &sampled[i];
        let mut m = design_record(study, problem, &s.x, &s.outputs);
        m.insert("index".into(), Value::from(s.index));
        m
    });
    let improvement = best_sampled.filter(|_| minimum.feasible).map(|i| {
        1.0 - minimum.evaluation.objective / judged[i].evaluation.as_ref().unwrap().objective
    });
    let names: Vec<&str> = study.factors.iter().map(|f| f.name.as_str()).collect();
    let tolerances: Vec<FactorTolerance> = tolerances
        .iter()
        .zip(&names)
        .zip(&minimum.x)
        .map(|((t, name), &value)| FactorTolerance {
            factor: name.to_string(),
            value,
            down: t.down,
            down_stop: stop_name(t.down_stop, &requirements),
            up: t.up,
            up_stop: stop_name(t.up_stop, &requirements),
        })
        .collect();
    let finding = finding(
        spec,
        budget,
        minimum.feasible,
        &design,
        &outputs,
        &at,
        improvement,
        !sampled.is_empty(),
    );
    BudgetAnswer {
        mass_budget: budget,
        feasible: minimum.feasible,
        design,
        requirements: at,
        best_sampled: best,
        improvement,
        tolerances,
        evaluations: tracked.calls.load(Ordering::Relaxed),
        finding,
    }
}

/// Up to `count` starts: the best sampled designs that meet every requirement (lowest
/// objective first), then the least infeasible; the box's centre when nothing was sampled.
fn starting_points(
    judged: &[Point],
    count: usize,
    feasibility: f64,
    bounds: &[(f64, f64)],
) -> Vec<Vec<f64>> {
    let mut order: Vec<(usize, &Evaluation)> = judged
        .iter()
        .enumerate()
        .filter_map(|(i, p)| p.evaluation.as_ref().map(|e| (i, e)))
        .collect();
    order.sort_by(|a, b| {
        let (fa, fb) = (
            a.1.violation() <= feasibility,
            b.1.violation() <= feasibility,
        );
        fb.cmp(&fa)
            .then_with(|| {
                if fa && fb {
                    a.1.objective.total_cmp(&b.1.objective)
                } else {
                    a.1.violation().total_cmp(&b.1.violation())
                }
            })
            .then(a.0.cmp(&b.0))
    });
    let mut starts: Vec<Vec<f64>> = Vec::new();
    for (i, _) in order {
        if starts.len() == count {
            break;
        }
        if !starts.contains(&judged[i].x) {
            starts.push(judged[i].x.clone());
        }
    }
    if starts.is_empty() {
        starts.push(bounds.iter().map(|(lo, hi)| 0.5 * (lo + hi)).collect());
    }
    starts
}

fn stop_name(stop: Stop, requirements: &[&Requirement]) -> String {
    match stop {
        Stop::Objective => "objective".into(),
        Stop::Constraint(i) => requirements[i].describe(),
        Stop::Failed => "failed".into(),
        Stop::Bound => "bound".into(),
    }
}

fn output_index(name: &str) -> usize {
    RIGID_OUTPUTS
        .iter()
        .position(|o| o.name == name)
        .expect("a checked output")
}

/// A design as the report lists it: factor values, the six dimensions, derived fields, mass
/// with the payload's share, and every output.
fn design_record(
    study: &Study,
    problem: &DesignProblem,
    x: &[f64],
    outputs: &[f64; RIGID_OUTPUTS.len()],
) -> Map<String, Value> {
    let mut m = Map::new();
    let factors: Map<String, Value> = study
        .factors
        .iter()
        .zip(x)
        .map(|(f, v)| (f.name.clone(), Value::from(*v)))
        .collect();
    m.insert("factors".into(), Value::Object(factors));
    if let Ok(p) = problem.design(x) {
        let dims: Map<String, Value> = RATIO_FIELDS
            .iter()
            .map(|f| {
                (
                    f.to_string(),
                    Value::from(p.get_value(f).unwrap_or(f64::NAN)),
                )
            })
            .collect();
        m.insert("dimensions".into(), Value::Object(dims));
        if !study.derived.is_empty() {
            let derived: Map<String, Value> = study
                .derived
                .values(&p)
                .map(|(f, v)| (f.to_string(), Value::from(v)))
                .collect();
            m.insert("derived".into(), Value::Object(derived));
        }
        let mass = p.arm_mass();
        m.insert("mass".into(), Value::from(mass));
        m.insert("payload_mass".into(), Value::from(p.payload_mass));
        m.insert("payload_share".into(), Value::from(p.payload_mass / mass));
    }
    let out: Map<String, Value> = RIGID_OUTPUTS
        .iter()
        .zip(outputs)
        .map(|(o, v)| (o.name.to_string(), Value::from(*v)))
        .collect();
    m.insert("outputs".into(), Value::Object(out));
    m
}

fn budget_words(budget: Option<f64>) -> String {
    match budget {
        Some(b) => format!("Within {b:.3} kg"),
        None => "With the mass free".into(),
    }
}

/// "Within 1.300 kg: build L1 = 68.2 cm, ...; ve 1.2e-5 m^2 s, 31 % below the best sampled
/// design; mass and peak_stress1 bind."
fn finding(
    spec: &OptimizeSpec,
    budget: Option<f64>,
    feasible: bool,
    design: &Map<String, Value>,
    outputs: &[f64; RIGID_OUTPUTS.len()],
    at: &[RequirementAt],
    improvement: Option<f64>,
    sampled_any: bool,
) -> String {
    let dims = design
        .get("dimensions")
        .and_then(Value::as_object)
        .map(|d| {
            d.iter()
                .map(|(k, v)| {
                    let v = v.as_f64().unwrap_or(f64::NAN);
                    if k.starts_with('T') {
                        format!("{k} = {:.2} mm", v * 1e3)
                    } else {
                        format!("{k} = {:.1} cm", v * 1e2)
                    }
                })
                .collect::<Vec<_>>()
                .join(", ")
        })
        .unwrap_or_default();
    let mass = design
        .get("mass")
        .and_then(Value::as_f64)
        .unwrap_or(f64::NAN);
    let share = design
        .get("payload_share")
        .and_then(Value::as_f64)
        .unwrap_or(f64::NAN);
    let objective = outputs[output_index(spec.minimize)];
    if !feasible {
        let worst = at
            .iter()
            .min_by(|a, b| a.margin.total_cmp(&b.margin))
            .map(|r| format!("misses {} by {:.1} %", r.requirement, -100.0 * r.margin))
            .unwrap_or_default();
        return format!(
            "{}: no design meets the requirements; the closest ({dims}, {mass:.3} kg) {worst}.",
            budget_words(budget)
        );
    }
    let active: Vec<&str> = at.iter().filter(|r| r.active).map(|r| r.output).collect();
    let binds = match active.len() {
        0 => "no requirement binds".to_string(),
        1 => format!("{} binds", active[0]),
        _ => format!("{} bind", active.join(" and ")),
    };
    let better = match improvement {
        Some(i) => format!(", {:.0} % below the best sampled design", 100.0 * i),
        None if sampled_any => ", where no sampled design meets the requirements".into(),
        None => ", with no sampled design to compare (none in the store)".into(),
    };
    format!(
        "{}: build {dims} ({mass:.3} kg, the payload {:.0} % of it); {} {:.3e} {}{better}; {binds}.",
        budget_words(budget),
        100.0 * share,
        spec.minimize,
        objective,
        unit_of(spec.minimize)
    )
}

/// The sampled designs a store holds for `study` (its Saltelli design's finished ones), for
/// `flexsa optimize` on a study already run; empty for a new store.
pub fn stored_samples(study: &Study, store: &Store) -> Result<Vec<Sampled>, StageError> {
    let design = study
        .design()
        .map_err(|e| StageError::Question(e.to_string()))?;
    let layout = design.layout();
    let width = study.model.output_names().len();
    let mut checkpoint = crate::batch::Checkpoint::new(layout.evaluations(), width);
    store
        .load(&design, &mut checkpoint)
        .map_err(|e| StageError::Store(e.to_string()))?;
    let columns: Vec<Vec<f64>> = (0..RIGID_OUTPUTS.len())
        .map(|j| {
            (0..layout.evaluations())
                .map(|k| checkpoint.outputs(k)[j])
                .collect()
        })
        .collect();
    Ok(sampled_designs(
        &columns,
        layout.evaluations(),
        |k| design.point(k),
        study.factors.len(),
    ))
}
