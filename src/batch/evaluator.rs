//! Turning one sampled design into model outputs.

use crate::model::OutputGroups;
use crate::model::{analytic, simulate, ArmParams, SimError};
use crate::study::{Derivations, ModelSpec, Study};

/// Where an evaluated design stands against the model's stated validity (kept and counted in
/// the report, never dropped).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct DesignFlags {
    /// md > 5% of L1 + L2: outside small-deflection theory.
    pub outside_small_deflection: bool,
    /// A link's peak root stress exceeds the yield strength.
    pub above_yield: bool,
}

/// Why a design could not be evaluated, by kind (stored with each failed evaluation, so a
/// resumed run knows the failure will recur: every kind here is deterministic).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum FailureKind {
    /// The design's values are outside what the model accepts (e.g. a negative thickness).
    InvalidDesign,
    /// The adaptive integrator's step size fell below its floor.
    StepSizeUnderflow,
    /// The integrator reached its step limit.
    StepLimit,
    /// The state became non-finite (the design diverged).
    NonFinite,
    /// The geometrically exact formulation could not resolve the links' curl with its most
    /// quadrature nodes.
    Unresolved,
    /// With gravity: the arm has no stable rest under its weight at the start or end pose.
    NoRest,
    /// Any other failure (evaluators outside the built-in models, outputs files).
    Other,
}

impl FailureKind {
    /// The name stored and reported (snake_case).
    pub fn as_str(self) -> &'static str {
        match self {
            FailureKind::InvalidDesign => "invalid_design",
            FailureKind::StepSizeUnderflow => "step_size_underflow",
            FailureKind::StepLimit => "step_limit",
            FailureKind::NonFinite => "non_finite",
            FailureKind::Unresolved => "unresolved",
            FailureKind::NoRest => "no_rest",
            FailureKind::Other => "other",
        }
    }

    /// The kind named by [`Self::as_str`]; an unknown name (a newer store) is `Other`.
    pub fn parse(name: &str) -> FailureKind {
        match name {
            "invalid_design" => FailureKind::InvalidDesign,
            "step_size_underflow" => FailureKind::StepSizeUnderflow,
            "step_limit" => FailureKind::StepLimit,
            "non_finite" => FailureKind::NonFinite,
            "unresolved" => FailureKind::Unresolved,
            "no_rest" => FailureKind::NoRest,
            _ => FailureKind::Other,
        }
    }
}

/// The result of evaluating one design.
#[derive(Clone, Debug, PartialEq)]
pub enum DesignStatus {
    /// Not run (the batch was stopped first).
    Skipped,
    /// Evaluated, with its validity flags.
    Ok { flags: DesignFlags },
    /// The model failed; the message carries the reason.
    Failed { kind: FailureKind, error: String },
}

impl DesignStatus {
    /// A failure of `kind` with its message.
    pub fn failed(kind: FailureKind, error: impl Into<String>) -> DesignStatus {
        DesignStatus::Failed {
            kind,
            error: error.into(),
        }
    }
}

/// A model as the batch sees it: factor values in, output columns out.
pub trait Evaluator: Sync {
    fn output_names(&self) -> &[&'static str];
    /// Evaluates the design `x` (SI, factor order) into `out` (one slot per output name).
    fn evaluate(&self, x: &[f64], out: &mut [f64]) -> DesignStatus;
}

/// The evaluator of a study's model, with its fixed settings and factor-to-field map.
pub struct StudyEvaluator {
    model: ModelSpec,
    /// For the arm: whether its fixed settings pass `ArmParams::validate` (checked once; a
    /// design then only needs the checks between fields, as `set_value` checks each factor;
    /// fixed settings that fail, possible only in a study built in code, get the full check).
    fixed_valid: bool,
    /// The field each factor sets (`None`: a variable only the derivations read).
    fields: Vec<Option<String>>,
    derived: Derivations,
    /// For analytic models: the position of each factor's x_i.
    positions: Vec<usize>,
}

impl StudyEvaluator {
    pub fn new(study: &Study) -> StudyEvaluator {
        let fields: Vec<Option<String>> = study.factors.iter().map(|f| f.field.clone()).collect();
        let positions = fields
            .iter()
            .map(|f| {
                f.as_deref()
                    .and_then(|f| f.strip_prefix('x'))
                    .and_then(|i| i.parse::<usize>().ok())
                    .map_or(0, |i| i - 1)
            })
            .collect();
        let fixed_valid = match &study.model {
            ModelSpec::FlexibleArm { fixed } => fixed.validate().is_ok(),
            _ => true,
        };
        StudyEvaluator {
            model: study.model.clone(),
            fixed_valid,
            fields,
            derived: study.derived.clone(),
            positions,
        }
    }

    /// The arm parameters of one design: the fixed settings with the factors applied, then the
    /// derived fields.
    pub fn arm_params(&self, x: &[f64]) -> Option<Result<ArmParams, String>> {
        let ModelSpec::FlexibleArm { fixed } = &self.model else {
            return None;
        };
        let mut params = (**fixed).clone();
        for (field, value) in self.fields.iter().zip(x) {
            if let Some(field) = field {
                if let Err(e) = params.set_value(field, *value) {
                    return Some(Err(e.to_string()));
                }
            }
        }
        if let Err(e) = self.derived.apply(&mut params, x) {
            return Some(Err(e));
        }
        let checked = if self.fixed_valid {
            params.validate_relations()
        } else {
            params.validate()
        };
        Some(checked.map(|_| params).map_err(|e| e.to_string()))
    }

    /// The validity flags of design `x` from its outputs `out` (in [`Evaluator::output_names`]
    /// order), as [`Evaluator::evaluate`] sets them: for a replayed simulation, which keeps
    /// its outputs but not its flags.
    pub fn flags_from_outputs(&self, x: &[f64], out: &[f64]) -> DesignFlags {
        let Some(Ok(p)) = self.arm_params(x) else {
            return DesignFlags::default();
        };
        let names = self.model.output_names();
        let value = |name: &str| names.iter().position(|n| *n == name).map(|j| out[j]);
        let (Some(md), Some(s1), Some(s2)) =
            (value("md"), value("peak_stress1"), value("peak_stress2"))
        else {
            return DesignFlags::default();
        };
        DesignFlags {
            outside_small_deflection: crate::model::simulation::outside_small_deflection(&p, md),
            above_yield: crate::model::simulation::above_yield(&p, &[s1, s2]),
        }
    }

    fn analytic(&self, x: &[f64]) -> f64 {
        let mut ordered = vec![0.0; x.len()];
        for (p, v) in self.positions.iter().zip(x) {
            ordered[*p] = *v;
        }
        match &self.model {
            ModelSpec::Ishigami { a, b } => analytic::ishigami(&ordered, *a, *b),
            ModelSpec::GFunction { a } => analytic::g_function(&ordered, a),
            ModelSpec::Linear { coefficients } => analytic::linear(&ordered, coefficients),
            ModelSpec::FlexibleArm { .. } => {
                unreachable!("analytic() is only called for analytic models")
            }
        }
    }
}

impl Evaluator for StudyEvaluator {
    fn output_names(&self) -> &[&'static str] {
        self.model.output_names()
    }

    fn evaluate(&self, x: &[f64], out: &mut [f64]) -> DesignStatus {
        let params = match self.arm_params(x) {
            None => {
                out[0] = self.analytic(x);
                return DesignStatus::Ok {
                    flags: DesignFlags::default(),
                };
            }
            Some(Err(e)) => {
                return DesignStatus::failed(
                    FailureKind::InvalidDesign,
                    format!("invalid design: {e}"),
                )
            }
            Some(Ok(p)) => p,
        };
        match simulate(&params) {
            Ok(o) => {
                // The joints', gravity's and the wall's outputs after the rigid-joint ones, where
                // present (the study's groups: every design has the same columns).
                let groups = self
                    .model
                    .output_groups()
                    .unwrap_or(OutputGroups::of(&params));
                let fields = groups.fields();
                for (slot, field) in out.iter_mut().zip(fields) {
                    *slot = field.read(&o);
                }
                DesignStatus::Ok {
                    flags: DesignFlags {
                        outside_small_deflection: o.small_deflection_exceeded,
                        above_yield: o.above_yield,
                    },
                }
            }
            Err(e) => {
                let kind = match &e {
                    SimError::InvalidParams(_) => FailureKind::InvalidDesign,
                    SimError::StepSizeUnderflow { .. } => FailureKind::StepSizeUnderflow,
                    SimError::StepLimit { .. } => FailureKind::StepLimit,
                    SimError::NonFinite { .. } => FailureKind::NonFinite,
                    SimError::Unresolved { .. } => FailureKind::Unresolved,
                    SimError::NoRest { .. } => FailureKind::NoRest,
                };
                DesignStatus::failed(kind, e.to_string())
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Truth: `ArmParams::validate`, the full check, on the fixed settings with the design's
    /// factors set. `arm_params` checks the fixed settings once and then only the conditions
    /// between fields (`set_value` checks each factor): the same verdicts and messages, for
    /// valid designs, a factor out of its field's range (negative T1, a fractional number of
    /// shapes) and a design that breaks a condition between fields (one shape per link with
    /// the joint-load basis, which needs two), and for fixed settings that are themselves
    /// invalid (a study built in code, never validated), where a factor can mend the field.
    #[test]
    fn arm_params_gives_the_full_validation_verdicts() {
        let study = Study::parse(
            r#"{"name": "t", "model": {"type": "flexible_arm", "fixed": {"basis": "joint_loads"}},
                "factors": [
                  {"name": "L1", "distribution": "uniform", "min": 0.2, "max": 1.4},
                  {"name": "T1", "distribution": "uniform", "min": 0.001, "max": 0.004},
                  {"name": "modes", "distribution": "uniform", "min": 2, "max": 3}],
                "sampling": {"base_samples": 4, "seed": 1},
                "outputs": [{"name": "md"}]}"#,
        )
        .expect("a valid study");
        let designs = [
            [0.5, 0.002, 2.0],
            [1.3, 0.0035, 3.0],
            [0.5, -0.002, 2.0],
            [0.5, 0.002, 2.5],
            [0.5, 0.002, 1.0],
        ];
        let full = |study: &Study, x: &[f64]| {
            let ModelSpec::FlexibleArm { fixed } = &study.model else {
                unreachable!()
            };
            let mut p = (**fixed).clone();
            for (f, v) in study.factors.iter().zip(x) {
                let field = f.field.as_deref().expect("every factor sets a field");
                p.set_value(field, *v).map_err(|e| e.to_string())?;
            }
            p.validate().map(|_| p).map_err(|e| e.to_string())
        };
        let (mut invalid_fixed, mut mended) = (study.clone(), study.clone());
        if let ModelSpec::FlexibleArm { fixed } = &mut invalid_fixed.model {
            fixed.density = -1.0;
        }
        if let ModelSpec::FlexibleArm { fixed } = &mut mended.model {
            fixed.thickness1 = -1.0;
        }
        let mut verdicts = Vec::new();
        for study in [&study, &invalid_fixed, &mended] {
            let evaluator = StudyEvaluator::new(study);
            for x in &designs {
                let got = evaluator.arm_params(x).expect("an arm study");
                let want = full(study, x);
                assert_eq!(got.as_ref().err(), want.as_ref().err(), "design {x:?}");
                assert_eq!(
                    got.map(|p| p.summary()).ok(),
                    want.map(|p| p.summary()).ok()
                );
                verdicts.push(evaluator.arm_params(x).unwrap().is_ok());
            }
        }
        assert_eq!(
            verdicts,
            [
                [true, true, false, false, false],
                [false; 5],
                [true, true, false, false, false]
            ]
            .concat()
        );
    }
}
