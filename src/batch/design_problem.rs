//! A design question as an [`optimize::Problem`](crate::optimize::Problem): minimise one output of
//! the arm over a box of its factors, subject to requirements on other outputs (mass at most a
//! budget, each root stress at most the yield strength over a safety factor, md at most a limit,
//! `first_frequency` at least a minimum). Each evaluation is one simulation of the design; one that
//! fails is a point the solver steps away from.
//!
//! The factors are either fields of the arm ([`DesignProblem::new`]) or a study's factors,
//! derived fields included ([`DesignProblem::of_study`]).

use crate::batch::evaluator::StudyEvaluator;
use crate::model::{simulate, ArmParams, ParamError, RIGID_OUTPUTS};
use crate::optimize::{Evaluation, Problem};
use crate::study::{ModelSpec, Study};

pub use crate::study::optimize::{Limit, Requirement};

/// Why a [`DesignProblem`] cannot be posed.
#[derive(Debug, thiserror::Error)]
pub enum DesignProblemError {
    #[error("{0}")]
    Field(#[from] ParamError),
    #[error("output `{0}` does not exist; allowed: {1}")]
    Output(String, String),
    #[error("requirement on `{output}`: the limit {limit} must be finite and positive")]
    Limit { output: &'static str, limit: f64 },
    #[error("requirement mass <= {budget} kg: below the lightest design in the box, {lightest} kg (every factor at the end of its range that makes the arm lightest); raise the budget or widen the ranges")]
    Budget { budget: f64, lightest: f64 },
    #[error("{0}")]
    Study(String),
}

/// How a point of the box becomes an arm.
enum Designs {
    /// The problem's values set on these fields of `base`.
    Fields {
        base: Box<ArmParams>,
        fields: Vec<String>,
    },
    /// A study's design: its factors set, then its derived fields.
    Study(Box<StudyEvaluator>),
}

/// The arm's design question.
pub struct DesignProblem {
    designs: Designs,
    bounds: Vec<(f64, f64)>,
    objective: usize,
    requirements: Vec<(usize, Requirement)>,
}

fn output_index(name: &str) -> Result<usize, DesignProblemError> {
    RIGID_OUTPUTS
        .iter()
        .position(|o| o.name == name)
        .ok_or_else(|| {
            let names: Vec<&str> = RIGID_OUTPUTS.iter().map(|o| o.name).collect();
            DesignProblemError::Output(name.to_string(), names.join(", "))
        })
}

impl DesignProblem {
    /// Minimise `objective` over `fields` within `bounds` (SI), the other settings `base`'s,
    /// subject to `requirements`. Every field and both ends of every range are checked here,
    /// before any simulation.
    pub fn new(
        base: ArmParams,
        fields: Vec<(String, (f64, f64))>,
        objective: &str,
        requirements: Vec<Requirement>,
    ) -> Result<DesignProblem, DesignProblemError> {
        for (field, (lo, hi)) in &fields {
            for v in [*lo, *hi] {
                base.clone().set_value(field, v)?;
            }
        }
        let (fields, bounds) = fields.into_iter().unzip();
        DesignProblem::pose(
            Designs::Fields {
                base: Box::new(base),
                fields,
            },
            bounds,
            objective,
            requirements,
        )
    }

    /// Minimise `objective` over the box of `study`'s factor ranges (each bounded; the dummy
    /// factor, which the model ignores, is not searched), subject to `requirements`.
    pub fn of_study(
        study: &Study,
        objective: &str,
        requirements: Vec<Requirement>,
    ) -> Result<DesignProblem, DesignProblemError> {
        if !matches!(study.model, ModelSpec::FlexibleArm { .. }) {
            return Err(DesignProblemError::Study(
                "the design question needs the flexible_arm model".into(),
            ));
        }
        let bounds = study
            .factors
            .iter()
            .map(|f| {
                f.distribution.bounds().ok_or_else(|| {
                    DesignProblemError::Study(format!(
                        "factor \"{}\": the optimiser needs a bounded distribution",
                        f.name
                    ))
                })
            })
            .collect::<Result<Vec<_>, _>>()?;
        DesignProblem::pose(
            Designs::Study(Box::new(StudyEvaluator::new(study))),
            bounds,
            objective,
            requirements,
        )
    }

    fn pose(
        designs: Designs,
        bounds: Vec<(f64, f64)>,
        objective: &str,
        requirements: Vec<Requirement>,
    ) -> Result<DesignProblem, DesignProblemError> {
        let objective = output_index(objective)?;
        let requirements = requirements
            .into_iter()
            .map(|r| {
                let l = r.limit.value();
                if !(l.is_finite() && l > 0.0) {
                    return Err(DesignProblemError::Limit {
                        output: r.output,
                        limit: l,
                    });
                }
                Ok((output_index(r.output)?, r))
            })
            .collect::<Result<_, _>>()?;
        let problem = DesignProblem {
            designs,
            bounds,
            objective,
            requirements,
        };
        // The mass is known without a simulation and is multilinear in the fields (sums of
        // rho L W T and lumped masses), so its least value over the box is at a corner (for a
        // study, exactly so where its derived lengths are linear in the factors, as a share of
        // a fixed reach is).
        for (_, r) in &problem.requirements {
            if let (Limit::AtMost(budget), "mass") = (r.limit, r.output) {
                let lightest = problem.lightest();
                if budget < lightest {
                    return Err(DesignProblemError::Budget { budget, lightest });
                }
            }
        }
        Ok(problem)
    }

    /// The least arm mass over the corners of the box (kg); a corner that is not a valid design
    /// is skipped.
    pub fn lightest(&self) -> f64 {
        let d = self.bounds.len();
        (0..1usize << d.min(20))
            .filter_map(|corner| {
                let x: Vec<f64> = self
                    .bounds
                    .iter()
                    .enumerate()
                    .map(|(i, &(lo, hi))| if corner >> i & 1 == 0 { lo } else { hi })
                    .collect();
                self.design(&x).ok().map(|p| p.arm_mass())
            })
            .fold(f64::INFINITY, f64::min)
    }

    /// The design at `x` (the problem's factors in order), or why it is not one.
    pub fn design(&self, x: &[f64]) -> Result<ArmParams, String> {
        match &self.designs {
            Designs::Fields { base, fields } => {
                let mut p = (**base).clone();
                for (field, &v) in fields.iter().zip(x) {
                    p.set_value(field, v).map_err(|e| e.to_string())?;
                }
                p.validate().map_err(|e| e.to_string())?;
                Ok(p)
            }
            Designs::Study(evaluator) => evaluator
                .arm_params(x)
                .expect("an arm study (checked in of_study)"),
        }
    }

    /// Every output of the design at `x` (in [`RIGID_OUTPUTS`] order), or why it has none.
    pub fn simulate(&self, x: &[f64]) -> Result<[f64; RIGID_OUTPUTS.len()], String> {
        let p = self.design(x)?;
        simulate(&p).map(|o| o.columns()).map_err(|e| e.to_string())
    }

    /// Every output of the design at `x`, `None` where it cannot be simulated.
    pub fn outputs(&self, x: &[f64]) -> Option<[f64; RIGID_OUTPUTS.len()]> {
        self.simulate(x).ok()
    }

    /// The objective and the requirements' margins of a design's outputs.
    pub fn judge(&self, outputs: &[f64; RIGID_OUTPUTS.len()]) -> Evaluation {
        Evaluation {
            objective: outputs[self.objective],
            constraints: self
                .requirements
                .iter()
                .map(|(i, r)| r.margin(outputs[*i]))
                .collect(),
        }
    }

    /// The requirements, in constraint order.
    pub fn requirements(&self) -> impl Iterator<Item = &Requirement> {
        self.requirements.iter().map(|(_, r)| r)
    }
}

impl Problem for DesignProblem {
    fn bounds(&self) -> &[(f64, f64)] {
        &self.bounds
    }

    fn constraints(&self) -> usize {
        self.requirements.len()
    }

    fn evaluate(&self, x: &[f64]) -> Option<Evaluation> {
        self.outputs(x).map(|o| self.judge(&o))
    }
}
