//! A design question as an [`optimize::Problem`]: minimise one output of the arm over a box of
//! its fields, subject to requirements on other outputs (mass at most a budget, each root
//! stress at most the yield strength over a safety factor, md at most a limit,
//! `first_frequency` at least a minimum). Each evaluation is one simulation of the design;
//! one that fails is a point the solver steps away from.

use crate::model::{simulate, ArmParams, ParamError, RIGID_OUTPUTS};
use crate::optimize::{Evaluation, Problem};

/// Which side of its limit an output must stay.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Limit {
    AtMost(f64),
    AtLeast(f64),
}

/// One requirement: an output (a [`RIGID_OUTPUTS`] name) and its limit.
#[derive(Clone, Debug, PartialEq)]
pub struct Requirement {
    pub output: &'static str,
    pub limit: Limit,
}

impl Requirement {
    /// The constraint value for `value`: the relative margin, >= 0 where met (1 - v/limit for
    /// an upper limit, v/limit - 1 for a lower one), so that every requirement weighs alike.
    fn margin(&self, value: f64) -> f64 {
        match self.limit {
            Limit::AtMost(l) => 1.0 - value / l,
            Limit::AtLeast(l) => value / l - 1.0,
        }
    }
}

/// Why a [`DesignProblem`] cannot be posed.
#[derive(Debug, thiserror::Error)]
pub enum DesignProblemError {
    #[error("{0}")]
    Field(#[from] ParamError),
    #[error("output `{0}` does not exist; allowed: {1}")]
    Output(String, String),
    #[error("requirement on `{output}`: the limit {limit} must be finite and positive")]
    Limit { output: &'static str, limit: f64 },
    #[error("requirement mass <= {budget} kg: below the lightest design in the box, {lightest} kg (every field at the end of its range that makes the arm lightest); raise the budget or widen the ranges")]
    Budget { budget: f64, lightest: f64 },
}

/// The arm's design question.
pub struct DesignProblem {
    base: ArmParams,
    fields: Vec<String>,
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
        let objective = output_index(objective)?;
        let requirements = requirements
            .into_iter()
            .map(|r| {
                let l = match r.limit {
                    Limit::AtMost(l) | Limit::AtLeast(l) => l,
                };
                if !(l.is_finite() && l > 0.0) {
                    return Err(DesignProblemError::Limit {
                        output: r.output,
                        limit: l,
                    });
                }
                Ok((output_index(r.output)?, r))
            })
            .collect::<Result<_, _>>()?;
        let (fields, bounds) = fields.into_iter().unzip();
        let problem = DesignProblem {
            base,
            fields,
            bounds,
            objective,
            requirements,
        };
        // The mass is known without a simulation and is multilinear in the fields (sums of
        // rho L W T and lumped masses), so its least value over the box is at a corner.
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
    fn lightest(&self) -> f64 {
        let d = self.bounds.len();
        (0..1usize << d)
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

    /// The design at `x` (the problem's fields in order), or why it is not one.
    pub fn design(&self, x: &[f64]) -> Result<ArmParams, ParamError> {
        let mut p = self.base.clone();
        for (field, &v) in self.fields.iter().zip(x) {
            p.set_value(field, v)?;
        }
        p.validate()?;
        Ok(p)
    }

    /// Every output of the design at `x` (in [`RIGID_OUTPUTS`] order), `None` where it cannot
    /// be simulated.
    pub fn outputs(&self, x: &[f64]) -> Option<[f64; RIGID_OUTPUTS.len()]> {
        let p = self.design(x).ok()?;
        simulate(&p).ok().map(|o| o.columns())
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
