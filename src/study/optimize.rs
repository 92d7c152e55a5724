//! The study's `optimize` section: the design question posed beside the sampling.
//!
//! ```json
//! "optimize": {
//!   "minimize": "ve",
//!   "mass_budgets": ["1.1 kg", "1.3 kg", "1.6 kg"],
//!   "safety_factor": 2,
//!   "constraints": [ { "output": "first_frequency", "at_least": 2.5 },
//!                    { "output": "md", "at_most": "2 cm" } ],
//!   "starts": 3, "max_evaluations": 600, "tolerance_rise": 0.05
//! }
//! ```
//!
//! One optimum per mass budget (mass at most it; with no budget, one optimum and mass free),
//! each link's peak root stress at most `yield_strength / safety_factor`, and every further
//! constraint on an output, over the box of the study's factors.

use serde::Serialize;
use serde_json::Value;

use super::json::Obj;
use super::{FactorSpec, ModelSpec, StudyError};
use crate::model::RIGID_OUTPUTS;
use crate::units::Quantity;

/// Which side of its limit an output must stay.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Limit {
    AtMost(f64),
    AtLeast(f64),
}

impl Limit {
    pub fn value(self) -> f64 {
        match self {
            Limit::AtMost(l) | Limit::AtLeast(l) => l,
        }
    }
}

/// One requirement: an output (a [`RIGID_OUTPUTS`] name) and its limit (the output's SI unit).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Requirement {
    pub output: &'static str,
    pub limit: Limit,
}

impl Requirement {
    /// The constraint value for `value`: the relative margin, >= 0 where met (1 - v/limit for
    /// an upper limit, v/limit - 1 for a lower one), so that every requirement weighs alike.
    pub fn margin(&self, value: f64) -> f64 {
        match self.limit {
            Limit::AtMost(l) => 1.0 - value / l,
            Limit::AtLeast(l) => value / l - 1.0,
        }
    }

    /// `mass <= 1.2 kg`, the limit to 4 significant digits.
    pub fn describe(&self) -> String {
        let unit = output_unit(self.output);
        let (op, l) = match self.limit {
            Limit::AtMost(l) => ("<=", l),
            Limit::AtLeast(l) => (">=", l),
        };
        let l: f64 = format!("{l:.3e}")
            .parse()
            .expect("a formatted number parses");
        format!("{} {op} {l} {unit}", self.output)
    }
}

/// The resolved `optimize` section (SI).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct OptimizeSpec {
    /// The output minimised.
    pub minimize: &'static str,
    /// One optimum per budget (kg), mass at most it; empty: one optimum with the mass free.
    pub mass_budgets: Vec<f64>,
    /// Each peak root stress at most `yield_strength / safety_factor`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub safety_factor: Option<f64>,
    /// Requirements on other outputs.
    pub constraints: Vec<Requirement>,
    /// Optimiser starts per budget: the best sampled designs (or the box's centre).
    pub starts: usize,
    /// Simulations allowed per budget, over all its starts.
    pub max_evaluations: usize,
    /// The objective's rise (a share) that bounds each factor's tolerance.
    pub tolerance_rise: f64,
}

impl OptimizeSpec {
    /// The requirements of one budget (`None`: mass free): mass, stresses, then the constraints.
    pub fn requirements(&self, budget: Option<f64>, yield_strength: f64) -> Vec<Requirement> {
        let mut out = Vec::new();
        if let Some(b) = budget {
            out.push(Requirement {
                output: "mass",
                limit: Limit::AtMost(b),
            });
        }
        if let Some(sf) = self.safety_factor {
            for output in ["peak_stress1", "peak_stress2"] {
                out.push(Requirement {
                    output,
                    limit: Limit::AtMost(yield_strength / sf),
                });
            }
        }
        out.extend(self.constraints.iter().cloned());
        out
    }

    /// The section as a study file writes it (SI).
    pub fn definition(&self) -> Value {
        let constraints: Vec<Value> = self
            .constraints
            .iter()
            .map(|r| match r.limit {
                Limit::AtMost(l) => serde_json::json!({ "output": r.output, "at_most": l }),
                Limit::AtLeast(l) => serde_json::json!({ "output": r.output, "at_least": l }),
            })
            .collect();
        let mut m = serde_json::json!({
            "minimize": self.minimize,
            "mass_budgets": self.mass_budgets,
            "constraints": constraints,
            "starts": self.starts,
            "max_evaluations": self.max_evaluations,
            "tolerance_rise": self.tolerance_rise,
        });
        if let Some(sf) = self.safety_factor {
            m["safety_factor"] = Value::from(sf);
        }
        m
    }

    /// The budgets to optimise for: each one, or one run with the mass free.
    pub fn budgets(&self) -> Vec<Option<f64>> {
        if self.mass_budgets.is_empty() {
            vec![None]
        } else {
            self.mass_budgets.iter().copied().map(Some).collect()
        }
    }
}

const KEYS: &[&str] = &[
    "minimize",
    "mass_budgets",
    "safety_factor",
    "constraints",
    "starts",
    "max_evaluations",
    "tolerance_rise",
];

fn output_name(name: &str, at: &str) -> Result<&'static str, StudyError> {
    RIGID_OUTPUTS
        .iter()
        .map(|o| o.name)
        .find(|n| *n == name)
        .ok_or_else(|| {
            let names: Vec<&str> = RIGID_OUTPUTS.iter().map(|o| o.name).collect();
            StudyError::new(format!(
                "{at}: \"{name}\" is not an output of the arm; allowed: {}",
                names.join(", ")
            ))
        })
}

fn output_unit(output: &str) -> &'static str {
    crate::model::output_unit(output).unwrap_or("1")
}

/// A limit on `output`: a positive number in its SI unit, or a string with a unit of its
/// quantity ("2 cm" for md, "135 MPa" for a stress, "900 g" for the mass).
fn limit_value(v: &Value, output: &str, at: &str) -> Result<f64, StudyError> {
    let unit = output_unit(output);
    let quantity = match unit {
        "m" => Some(Quantity::Length),
        "Pa" => Some(Quantity::Pressure),
        "kg" => Some(Quantity::Mass),
        "N m" => Some(Quantity::Torque),
        _ => None,
    };
    let value = match (v, quantity) {
        (Value::Number(n), _) => n.as_f64(),
        (Value::String(s), Some(q)) => crate::units::parse_quantity(s, q).ok(),
        (Value::String(s), None) => s
            .trim()
            .strip_suffix(unit)
            .unwrap_or(s)
            .trim()
            .parse::<f64>()
            .ok(),
        _ => None,
    };
    value.filter(|x| x.is_finite() && *x > 0.0).ok_or_else(|| {
        StudyError::at(
            at,
            v,
            &format!("expected a positive limit in {unit} (a number, or a string with a unit)"),
        )
    })
}

/// Parses `optimize` for a study of `model` with `factors` (each needs a bounded distribution:
/// the optimiser searches the box of their ranges).
pub(super) fn parse(
    value: &Value,
    model: &ModelSpec,
    factors: &[FactorSpec],
) -> Result<OptimizeSpec, StudyError> {
    let obj = Obj::new(value, "optimize", KEYS)?;
    let ModelSpec::FlexibleArm { .. } = model else {
        return Err(StudyError::new(
            "optimize: the design question needs the flexible_arm model",
        ));
    };
    for f in factors {
        if f.distribution.bounds().is_none() {
            return Err(StudyError::new(format!(
                "optimize: factor \"{}\" has an unbounded distribution; the optimiser searches the box of the factors' ranges, so give it a bounded one (uniform, log_uniform, triangular, truncated_normal)",
                f.name
            )));
        }
        if f.field.as_deref() == Some("modes") {
            return Err(StudyError::new(
                "optimize: factor \"modes\" is a whole number of shape functions, not a dimension to optimise; fix it in model.fixed",
            ));
        }
    }
    let minimize = output_name(obj.req_str("minimize")?, "optimize.minimize")?;
    let mut mass_budgets = Vec::new();
    for (i, v) in obj.array("mass_budgets")?.into_iter().flatten().enumerate() {
        let b = limit_value(v, "mass", &format!("optimize.mass_budgets[{i}]"))?;
        if mass_budgets.contains(&b) {
            return Err(StudyError::new(format!(
                "optimize.mass_budgets[{i}]: {b} kg is listed twice"
            )));
        }
        mass_budgets.push(b);
    }
    let safety_factor = obj.f64("safety_factor")?;
    if let Some(sf) = safety_factor {
        if sf <= 0.0 {
            return Err(StudyError::new(format!(
                "optimize.safety_factor: {sf} is not allowed; give a positive factor (peak root stress at most yield_strength / safety_factor), e.g. 2"
            )));
        }
        if factors
            .iter()
            .any(|f| f.field.as_deref() == Some("yield_strength"))
        {
            return Err(StudyError::new(
                "optimize.safety_factor: yield_strength is a factor, so the stress limit would vary by design; fix yield_strength in model.fixed",
            ));
        }
    }
    let mut constraints = Vec::new();
    for (i, c) in obj.array("constraints")?.into_iter().flatten().enumerate() {
        let at = format!("optimize.constraints[{i}]");
        let o = Obj::new(c, &at, &["output", "at_most", "at_least"])?;
        let output = output_name(o.req_str("output")?, &format!("{at}.output"))?;
        let limit = match (o.get("at_most"), o.get("at_least")) {
            (Some(v), None) => Limit::AtMost(limit_value(v, output, &format!("{at}.at_most"))?),
            (None, Some(v)) => Limit::AtLeast(limit_value(v, output, &format!("{at}.at_least"))?),
            _ => {
                return Err(StudyError::new(format!(
                    "{at}: give exactly one of at_most and at_least"
                )))
            }
        };
        if output == "mass" {
            return Err(StudyError::new(format!(
                "{at}: a limit on the mass is optimize.mass_budgets"
            )));
        }
        constraints.push(Requirement { output, limit });
    }
    let starts = obj.usize_in("starts", 1, 32)?.unwrap_or(3);
    let max_evaluations = obj.usize_in("max_evaluations", 10, 100_000)?.unwrap_or(600);
    if max_evaluations < 2 * starts {
        return Err(StudyError::new(format!(
            "optimize.max_evaluations: {max_evaluations} is fewer than 2 per start ({starts} starts); raise it or lower optimize.starts"
        )));
    }
    let tolerance_rise = obj.f64("tolerance_rise")?.unwrap_or(0.05);
    if !(tolerance_rise > 0.0 && tolerance_rise < 1.0) {
        return Err(StudyError::new(format!(
            "optimize.tolerance_rise: {tolerance_rise} is not allowed; give a share in (0, 1), e.g. 0.05"
        )));
    }
    Ok(OptimizeSpec {
        minimize,
        mass_budgets,
        safety_factor,
        constraints,
        starts,
        max_evaluations,
        tolerance_rise,
    })
}
