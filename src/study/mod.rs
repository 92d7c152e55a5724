//! Study definitions: the JSON file a user writes, checked completely before anything runs.
//!
//! ```json
//! {
//!   "name": "quick",
//!   "model": { "type": "flexible_arm", "fixed": { "youngs_modulus": "70 GPa", "theta_end": "90,90" } },
//!   "factors": [ { "name": "L1", "distribution": "uniform", "min": 20, "max": 140, "unit": "cm" } ],
//!   "outputs": [ { "name": "ve", "scale": "log10" }, "md" ],
//!   "sampling": { "base_samples": 64, "second_order": true, "sampler": "sobol", "seed": 1,
//!                 "target_half_width": 0.02, "max_base_samples": 4096, "max_wall_s": 3600 },
//!   "analysis": { "bootstrap": 1000, "confidence": 0.95, "estimator": "azzini", "dummy": true },
//!   "report": { "ratio_bins": 20 }
//! }
//! ```
//!
//! Every number is converted to SI on reading ([`crate::units`]); the resolved study (SI) is what
//! the report records.

pub mod chaos;
pub mod derived;
mod json;
pub mod optimize;
mod sequential;
pub mod tolerance;

pub use derived::Derivations;
pub use sequential::Sequential;

use std::path::Path;

use serde::Serialize;
use serde_json::{Map, Value};

use crate::analysis::{Estimator, SobolOptions};
use crate::model::outputs::output_names;
use crate::model::params::NUMERIC;
use crate::model::{ArmParams, JointParams, OutputGroups, RIGID_OUTPUTS};
use crate::sampling::{Distribution, Factor, FactorSpace, SaltelliOptions, SamplerKind};
use crate::units::Quantity;
use json::{display_path, Obj};

/// An invalid study: the message names the field, the value and what is allowed.
#[derive(Debug, Clone, thiserror::Error)]
#[error("{message}")]
pub struct StudyError {
    message: String,
}

impl StudyError {
    pub fn new(message: impl Into<String>) -> StudyError {
        StudyError {
            message: message.into(),
        }
    }

    fn at(path: &str, value: &Value, allowed: &str) -> StudyError {
        StudyError::new(format!(
            "{}: {value} is not valid: {allowed}",
            display_path(path)
        ))
    }
}

/// The study shipped as the default (`flexsa run`, `validate` and `simulate` with no file).
pub const DEFAULT_STUDY: &str = include_str!("../../studies/korayem2013.json");

impl Study {
    /// [`DEFAULT_STUDY`], parsed (an error only if the shipped file were broken, which
    /// `tests/study_validation.rs` rules out).
    pub fn embedded() -> Result<Study, StudyError> {
        Study::parse(DEFAULT_STUDY)
            .map_err(|e| StudyError::new(format!("the embedded korayem2013 study: {e}")))
    }
}

/// A validated study, all values in SI.
#[derive(Clone, Debug, Serialize)]
pub struct Study {
    pub name: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub description: Option<String>,
    pub model: ModelSpec,
    /// `model.constants` and `model.derived`: arm fields computed from the factors.
    #[serde(skip_serializing_if = "Derivations::is_empty")]
    pub derived: Derivations,
    pub factors: Vec<FactorSpec>,
    pub outputs: Vec<OutputSpec>,
    pub sampling: SaltelliOptions,
    /// Sampling until the intervals are tight enough (`sampling.target_half_width`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sequential: Option<Sequential>,
    /// The Saltelli estimators' options; with [`Study::chaos`], those of its check.
    pub analysis: SobolOptions,
    /// `analysis.method: "pce"`: indices from a sparse polynomial chaos expansion.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub chaos: Option<chaos::ChaosSpec>,
    /// `analysis.dummy`: a factor [`DUMMY_FACTOR`] that the model ignores, sampled and
    /// estimated like the others, whose intervals are the noise floor of the indices.
    pub dummy: bool,
    pub report: ReportSpec,
    /// The design question (`optimize`): minimise an output under requirements, per budget.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub optimize: Option<optimize::OptimizeSpec>,
}

/// Name of the dummy factor of `analysis.dummy` (uniform on [0, 1], unit 1, last factor).
pub const DUMMY_FACTOR: &str = "dummy";

/// The model a study evaluates, with its fixed settings.
#[derive(Clone, Debug, Serialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum ModelSpec {
    /// The flexible two-link arm; `fixed` holds every setting, factors overwrite theirs per design.
    FlexibleArm { fixed: Box<ArmParams> },
    /// sin x1 + a sin^2 x2 + b x3^4 sin x1, factors x1..x3.
    Ishigami { a: f64, b: f64 },
    /// Sobol's G function, prod (|4 x_i - 2| + a_i) / (1 + a_i), factors x1..xD.
    GFunction { a: Vec<f64> },
    /// sum c_i x_i, factors x1..xD.
    Linear { coefficients: Vec<f64> },
}

impl ModelSpec {
    /// Output names the model produces, in the order evaluators write them.
    pub fn output_names(&self) -> &'static [&'static str] {
        match self.output_groups() {
            Some(groups) => groups.names(),
            None => &["y"],
        }
    }

    /// The arm's output groups: elastic joints, gravity and a wall add theirs; other studies
    /// keep the rigid-joint ones (stores hold one value per output). None for analytic models.
    pub fn output_groups(&self) -> Option<OutputGroups> {
        match self {
            ModelSpec::FlexibleArm { fixed } => Some(OutputGroups::of(fixed)),
            _ => None,
        }
    }

    /// Field names factors may vary.
    pub fn field_names(&self) -> Vec<String> {
        match self {
            ModelSpec::FlexibleArm { .. } => ArmParams::NUMERIC_FIELDS
                .iter()
                .chain(JointParams::FIELDS)
                .map(|s| s.to_string())
                .collect(),
            ModelSpec::Ishigami { .. } => analytic_fields(3),
            ModelSpec::GFunction { a } => analytic_fields(a.len()),
            ModelSpec::Linear { coefficients } => analytic_fields(coefficients.len()),
        }
    }

    fn output_unit(&self, output: &str) -> &'static str {
        crate::model::output_unit(output).unwrap_or("1")
    }
}

/// The flexible arm's outputs, as columns ([`RIGID_OUTPUTS`]' names).
pub const ARM_OUTPUTS: [&str; RIGID_OUTPUTS.len()] = output_names(&[&RIGID_OUTPUTS]);

fn analytic_fields(dim: usize) -> Vec<String> {
    (1..=dim).map(|i| format!("x{i}")).collect()
}

/// One uncertain factor: which model field it drives and its distribution in SI.
#[derive(Clone, Debug, Serialize)]
pub struct FactorSpec {
    pub name: String,
    /// The model field it sets; `None` for a variable that only `model.derived` reads.
    pub field: Option<String>,
    pub distribution: Distribution,
    /// SI unit of the distribution's parameters and of sampled values.
    pub unit: &'static str,
}

/// The scale an output is analysed on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Scale {
    Linear,
    /// log10 of the value: a non-positive value counts as a failed evaluation of that output.
    Log10,
}

#[derive(Clone, Debug, Serialize)]
pub struct OutputSpec {
    pub name: String,
    pub scale: Scale,
    /// SI unit of the raw output.
    pub unit: &'static str,
}

#[derive(Clone, Debug, Serialize)]
pub struct ReportSpec {
    /// Ratio analysis of R = L1 L2 / (T1 T2 W1 W2); on by default when the six factors are present.
    pub ratio: bool,
    pub ratio_bins: usize,
    /// Pareto fronts of output versus arm mass.
    pub tradeoffs: bool,
    /// How many failed designs the report lists in full (all are counted).
    pub failures_listed: usize,
    /// The discretisation check of an arm report; None for other models.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub model_check: Option<ModelCheckSpec>,
}

/// `report.model_check`: after the batch, a fixed seeded subsample of the designs is rerun at a
/// refined setting and the report gives each output's largest and median relative change
/// (`batch::model_check`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ModelCheckSpec {
    /// Designs rerun; 0 turns the check off. Default 32 (or every evaluation of a smaller
    /// study).
    pub designs: usize,
    /// Largest relative change of an output above which the report warns, in (0, 1). Default
    /// 0.05.
    pub threshold: f64,
    /// Shape functions per link of the refined run. Default the study's + 2, at most
    /// [`MAX_MODES`].
    pub modes: usize,
    /// Relative tolerance of the refined run. Default a tenth of the study's.
    pub rtol: f64,
}

/// Most shape functions per link the model takes (`modes`).
pub const MAX_MODES: usize = 6;

const MODEL_CHECK_KEYS: &[&str] = &["designs", "threshold", "modes", "rtol"];

/// Parses `report.model_check` for an arm study with fixed settings `fixed` whose design has
/// `evaluations` evaluations; `varied(field)` says whether a factor samples that field (then the
/// refined run takes the finer of the check's setting and the design's, and the "finer" rule is
/// not checked against the fixed value).
fn parse_model_check(
    value: Option<&Value>,
    fixed: &ArmParams,
    evaluations: usize,
    varied: &dyn Fn(&str) -> bool,
) -> Result<ModelCheckSpec, StudyError> {
    let obj = value
        .map(|v| Obj::new(v, "report.model_check", MODEL_CHECK_KEYS))
        .transpose()?;
    let designs = match &obj {
        Some(o) => o.usize_in("designs", 0, evaluations)?,
        None => None,
    }
    .unwrap_or(32.min(evaluations));
    let threshold = match &obj {
        Some(o) => o.f64("threshold")?,
        None => None,
    }
    .unwrap_or(0.05);
    if !(threshold > 0.0 && threshold < 1.0) {
        return Err(StudyError::new(format!(
            "report.model_check.threshold: {threshold} is not allowed; give a relative change in (0, 1), e.g. 0.05"
        )));
    }
    let modes = match &obj {
        Some(o) => o.usize_in("modes", 1, MAX_MODES)?,
        None => None,
    }
    .unwrap_or((fixed.modes + 2).min(MAX_MODES));
    let rtol = match &obj {
        Some(o) => o.f64("rtol")?,
        None => None,
    }
    // A tenth of the study's, to 12 significant digits (1e-5 / 10 is 1.0000000000000002e-6 in
    // binary, which the report and its warnings would otherwise print), and no finer than the
    // integrator meets.
    .unwrap_or_else(|| {
        let tenth: f64 = format!("{:.11e}", fixed.rtol / 10.0)
            .parse()
            .expect("a formatted number parses");
        tenth.max(fixed.integrator.lowest_rtol())
    });
    if !(rtol.is_finite() && rtol > 0.0) {
        return Err(StudyError::new(format!(
            "report.model_check.rtol: {rtol} is not allowed; give a positive relative tolerance below the study's rtol {}",
            fixed.rtol
        )));
    }
    let floor = fixed.integrator.lowest_rtol();
    if rtol < floor {
        return Err(StudyError::new(format!(
            "report.model_check.rtol: {rtol:e} is not allowed; integrator={} meets rtol down to {floor:e} (below that its results no longer follow rtol)",
            fixed.integrator.name()
        )));
    }
    let coarser_modes = !varied("modes") && modes < fixed.modes;
    let coarser_rtol = !varied("rtol") && rtol > fixed.rtol;
    let same = !varied("modes") && !varied("rtol") && modes == fixed.modes && rtol == fixed.rtol;
    if coarser_modes || coarser_rtol || same {
        return Err(StudyError::new(format!(
            "report.model_check: modes {modes} and rtol {rtol} are not finer than the study's own (modes {}, rtol {}); the refined run needs at least as many modes and at most the rtol, and one of them finer",
            fixed.modes, fixed.rtol
        )));
    }
    Ok(ModelCheckSpec {
        designs,
        threshold,
        modes,
        rtol,
    })
}

/// The six dimensions that make up the paper's design ratio, in the order of R's formula.
pub const RATIO_FIELDS: [&str; 6] = ["L1", "T1", "W1", "L2", "T2", "W2"];

const TOP_KEYS: &[&str] = &[
    "name",
    "description",
    "model",
    "factors",
    "outputs",
    "sampling",
    "analysis",
    "report",
    "optimize",
];

impl Study {
    /// Reads and validates a study file.
    pub fn load(path: &Path) -> Result<Study, StudyError> {
        let text =
            crate::files::read_limited(path, crate::files::MAX_STUDY_BYTES).map_err(|e| {
                StudyError::new(format!("cannot read study file {}: {e}", path.display()))
            })?;
        Study::parse_written(&text).map_err(|e| StudyError::new(format!("{}: {e}", path.display())))
    }

    /// A study as a user writes it (a file's text, or the Python package's dict as JSON):
    /// [`Study::parse`] plus the rule that a fixed setting may not also be a factor (a report's
    /// resolved definition lists every field, factors included, and is parsed without it).
    pub fn parse_written(text: &str) -> Result<Study, StudyError> {
        let study = Study::parse(text)?;
        let value: Value = serde_json::from_str(text).expect("parsed above");
        check_fixed_collisions(&value, &study.factors)?;
        if let Some(fixed) = value.pointer("/model/fixed").and_then(Value::as_object) {
            if let Some(f) = study
                .derived
                .fields
                .iter()
                .find(|f| fixed.contains_key(&f.field))
            {
                return Err(StudyError::new(format!(
                    "model.derived.{}: model.fixed.{} also sets it; remove one of the two (a field is fixed, a factor or derived)",
                    f.field, f.field
                )));
            }
        }
        Ok(study)
    }

    /// Parses and validates a study from JSON text.
    pub fn parse(text: &str) -> Result<Study, StudyError> {
        let value: Value = serde_json::from_str(text)
            .map_err(|e| StudyError::new(format!("not valid JSON: {e}")))?;
        let top = Obj::new(&value, "", TOP_KEYS)?;
        let name = top.req_str("name")?.to_string();
        if name.trim().is_empty() {
            return Err(StudyError::new("name: must not be empty"));
        }
        let description = top.str("description")?.map(str::to_string);
        let factors_value = top.require("factors")?;
        let varied = stiffness_factors(factors_value);
        let placeholder: [bool; 3] = std::array::from_fn(|i| {
            let field = JointParams::FIELDS[..2]
                .get(i)
                .copied()
                .unwrap_or("contact_stiffness");
            varied[i] && value.pointer(&format!("/model/fixed/{field}")).is_none()
        });
        let model_value = top.require("model")?;
        let written = derived::Written::parse(&Obj::new(model_value, "model", MODEL_KEYS)?)?;
        let mut model = parse_model(model_value, &placeholder, written.is_empty())?;
        let factors = parse_factors(factors_value, &model, &written)?;
        settle_varied_stiffness(&mut model, &factors, &placeholder)?;
        let derived = match &model {
            ModelSpec::FlexibleArm { fixed } => written.resolve(&factors, fixed)?,
            _ => Derivations::default(),
        };
        let outputs = parse_outputs(top.require("outputs")?, &model)?;
        let (sampling, sequential, target_loo) = parse_sampling(top.require("sampling")?)?;
        let (analysis, dummy, chaos) = parse_analysis(top.get("analysis"), &sampling, target_loo)?;
        if dummy && factors.iter().any(|f| f.name == DUMMY_FACTOR) {
            return Err(StudyError::new(format!(
                "analysis.dummy: a factor is already called \"{DUMMY_FACTOR}\"; rename it or remove analysis.dummy"
            )));
        }
        let per_base =
            if sampling.second_order { 2 } else { 1 } * (factors.len() + usize::from(dummy)) + 2;

        let report = parse_report(
            top.get("report"),
            &model,
            &|field| {
                factors.iter().any(|f| f.field.as_deref() == Some(field)) || derived.derives(field)
            },
            // The ratio analysis reads the Saltelli design's evaluations, or the expansion's runs.
            match &chaos {
                Some(_) => sampling.base_samples,
                None => sampling.base_samples * per_base,
            },
        )?;
        let optimize = top
            .get("optimize")
            .map(|v| optimize::parse(v, &model, &factors))
            .transpose()?;
        if optimize.is_some() && sequential.is_some() {
            return Err(StudyError::new(
                "optimize: not available with sequential sampling (sampling.target_half_width) yet; remove one of the two",
            ));
        }
        if optimize.is_some() && chaos.is_some() {
            return Err(StudyError::new(
                "optimize: not available with analysis.method \"pce\" yet; remove one of the two",
            ));
        }
        let study = Study {
            name,
            description,
            model,
            derived,
            factors,
            outputs,
            sampling,
            sequential,
            analysis,
            chaos,
            dummy,
            report,
            optimize,
        };
        // The sampler's own checks (duplicate names, bad ranges) run now, not mid-study.
        study.factor_space()?;
        Ok(study)
    }

    /// One arm design typed as `NAME=VALUE` settings (`flexsa simulate --set`, the Python
    /// package's keywords) on the study's fixed settings: a field with its unit ("80 cm"), or a
    /// variable of the derived fields (a plain number; one not given takes its factor's median);
    /// then the derived fields, except those given directly (the fields that read them follow
    /// them); validated. An error names the setting.
    pub fn typed_design(&self, sets: &[(&str, &str)]) -> Result<ArmParams, StudyError> {
        let ModelSpec::FlexibleArm { fixed } = &self.model else {
            return Err(StudyError::new(
                "its model is not the arm (flexible_arm); a design is an arm's",
            ));
        };
        let mut params = (**fixed).clone();
        let mut variables = self
            .factors
            .iter()
            .map(FactorSpec::median)
            .collect::<Result<Vec<f64>, _>>()?;
        let mut given: Vec<&str> = Vec::new();
        for &(name, value) in sets {
            let variable = self
                .factors
                .iter()
                .position(|f| f.field.is_none() && f.name == name);
            if let Some(i) = variable {
                variables[i] = value.trim().parse::<f64>().map_err(|_| {
                    StudyError::new(format!(
                        "{name}={value}: {name} is a variable of the study's derived fields, a plain number"
                    ))
                })?;
                continue;
            }
            params
                .set(name, value.trim())
                .map_err(|e| StudyError::new(format!("{name}={value}: {e}")))?;
            given.push(name);
        }
        if !self.derived.is_empty() {
            // A factor that drives a field reads the design's value of it.
            for (v, f) in variables.iter_mut().zip(&self.factors) {
                if let Some(field) = &f.field {
                    *v = params.get_value(field).unwrap_or(*v);
                }
            }
            self.derived
                .apply_except(&mut params, &variables, &|f| given.contains(&f))
                .map_err(StudyError::new)?;
        }
        params
            .validate()
            .map_err(|e| StudyError::new(e.to_string()))?;
        Ok(params)
    }

    /// The study's Saltelli design (its sample matrix, rows in the store's order).
    pub fn design(&self) -> Result<crate::sampling::SaltelliDesign, StudyError> {
        crate::sampling::saltelli(&self.factor_space()?, &self.sampling)
            .map_err(|e| StudyError::new(format!("sampling: {e}")))
    }

    /// The first `runs` designs of the expansion (`analysis.method: "pce"`): the study's Sobol
    /// sequence (scrambled with `sampling.seed` when `sampling.scramble`), row-major.
    pub fn chaos_sample(&self, runs: usize) -> Result<Vec<f64>, StudyError> {
        let s = &self.sampling;
        crate::sampling::sobol_sample(
            &self.factor_space()?,
            runs,
            s.scramble.then_some(s.seed),
            s.skip_first,
        )
        .map_err(|e| StudyError::new(format!("sampling: {e}")))
    }

    /// The expansion's independent Saltelli check (`analysis.pce.check_base_samples`); `None`
    /// without the expansion or with a check of 0 base rows.
    pub fn chaos_check_design(
        &self,
    ) -> Result<Option<crate::sampling::SaltelliDesign>, StudyError> {
        let Some(c) = self.chaos.as_ref().filter(|c| c.check_base_samples > 0) else {
            return Ok(None);
        };
        crate::sampling::saltelli(&self.factor_space()?, &c.check_sampling(&self.sampling))
            .map(Some)
            .map_err(|e| StudyError::new(format!("analysis.pce.check_base_samples: {e}")))
    }

    /// The factor space the sampler draws from: the study's factors, then the dummy factor
    /// when `analysis.dummy` is set.
    pub fn factor_space(&self) -> Result<FactorSpace, StudyError> {
        let mut factors: Vec<Factor> = self
            .factors
            .iter()
            .map(|f| Factor {
                name: f.name.clone(),
                distribution: f.distribution.clone(),
            })
            .collect();
        if self.dummy {
            factors.push(Factor::uniform(DUMMY_FACTOR, 0.0, 1.0));
        }
        FactorSpace::new(factors).map_err(|e| StudyError::new(format!("factors: {e}")))
    }

    /// Number of sampled factors: the study's, plus the dummy.
    pub fn dim(&self) -> usize {
        self.factors.len() + usize::from(self.dummy)
    }

    /// Number of model evaluations the study needs.
    pub fn evaluations(&self) -> usize {
        let d = self.dim();
        let per_base = if self.sampling.second_order {
            2 * d + 2
        } else {
            d + 2
        };
        match &self.chaos {
            // The expansion's first runs and its check.
            Some(c) => self.sampling.base_samples + c.check_base_samples * per_base,
            None => self.sampling.base_samples * per_base,
        }
    }

    /// Names of the sampled factors, in design order (the dummy last, when set).
    pub fn factor_names(&self) -> Vec<&str> {
        let mut names: Vec<&str> = self.factors.iter().map(|f| f.name.as_str()).collect();
        if self.dummy {
            names.push(DUMMY_FACTOR);
        }
        names
    }

    /// The resolved definition as a study file: SI throughout (every unit is the SI one, so
    /// reading it back gives the same values bit for bit), every model setting and default
    /// spelled out. It is what reports record, and it passes [`Study::parse`] itself.
    pub fn definition(&self) -> Value {
        let mut top = Map::new();
        top.insert("name".into(), Value::from(self.name.clone()));
        if let Some(d) = &self.description {
            top.insert("description".into(), Value::from(d.clone()));
        }
        let mut model = self.model.definition();
        if !self.derived.is_empty() {
            for (k, v) in self.derived.definition().as_object().expect("an object") {
                model[k] = v.clone();
            }
        }
        top.insert("model".into(), model);
        let factors: Vec<Value> = self.factors.iter().map(FactorSpec::definition).collect();
        top.insert("factors".into(), Value::from(factors));
        let outputs: Vec<Value> = self
            .outputs
            .iter()
            .map(|o| serde_json::json!({ "name": o.name, "scale": o.scale }))
            .collect();
        top.insert("outputs".into(), Value::from(outputs));
        let s = &self.sampling;
        let mut sampling = serde_json::json!({
            "base_samples": s.base_samples,
            "second_order": s.second_order,
            "sampler": s.sampler,
            "scramble": s.scramble,
            "skip_first": s.skip_first,
            "seed": s.seed,
        });
        if let Some(q) = &self.sequential {
            q.write_definition(sampling.as_object_mut().expect("an object"));
        }
        let mut analysis =
            serde_json::to_value(&self.analysis).expect("analysis options serialise");
        if self.dummy {
            analysis["dummy"] = Value::from(true);
        }
        if let Some(c) = &self.chaos {
            c.write_definition(
                sampling.as_object_mut().expect("an object"),
                analysis.as_object_mut().expect("an object"),
            );
        }
        top.insert("sampling".into(), sampling);
        top.insert("analysis".into(), analysis);
        top.insert(
            "report".into(),
            serde_json::to_value(&self.report).expect("report options serialise"),
        );
        if let Some(o) = &self.optimize {
            top.insert("optimize".into(), o.definition());
        }
        Value::Object(top)
    }
}

impl ModelSpec {
    /// The model as a study file's `model` object: `type` and every fixed setting (SI).
    pub fn definition(&self) -> Value {
        let fixed = match self {
            ModelSpec::FlexibleArm { fixed } => {
                let serialised = serde_json::to_value(fixed).expect("parameters serialise");
                let mut m = Map::new();
                for field in NUMERIC.iter().filter(|f| f.is_given(fixed)) {
                    let value = if field.name == "modes" {
                        Value::from(fixed.modes)
                    } else {
                        Value::from(field.value(fixed))
                    };
                    m.insert(field.name.to_string(), value);
                }
                // Joint settings only where given: rigid-joint definitions stay as they were.
                for (name, value) in fixed.joints.present() {
                    m.insert(name.to_string(), Value::from(value));
                }
                // Named settings (profile, drive, formulation, ...); the angle pairs are
                // already there as theta_end1/2 and theta_start1/2 (rad).
                for name in ArmParams::TEXT_FIELDS {
                    if let Some(Value::String(text)) = serialised.get(*name) {
                        m.insert(name.to_string(), Value::from(text.clone()));
                    }
                }
                Value::Object(m)
            }
            ModelSpec::Ishigami { a, b } => serde_json::json!({ "a": a, "b": b }),
            ModelSpec::GFunction { a } => serde_json::json!({ "a": a }),
            ModelSpec::Linear { coefficients } => {
                serde_json::json!({ "coefficients": coefficients })
            }
        };
        let kind = serde_json::to_value(self).expect("a model serialises")["type"].clone();
        serde_json::json!({ "type": kind, "fixed": fixed })
    }
}

impl FactorSpec {
    /// The factor's median (its value at probability 1/2), or why its distribution has none.
    pub fn median(&self) -> Result<f64, StudyError> {
        crate::sampling::FactorSpace::new(vec![crate::sampling::Factor {
            name: self.name.clone(),
            distribution: self.distribution.clone(),
        }])
        .map(|s| s.value(0, 0.5))
        .map_err(|e| StudyError::new(e.to_string()))
    }

    /// The factor as a study file's entry: distribution parameters in SI, with the SI unit.
    pub fn definition(&self) -> Value {
        let mut m = Map::new();
        m.insert("name".into(), Value::from(self.name.clone()));
        if let Some(field) = &self.field {
            m.insert("field".into(), Value::from(field.clone()));
        }
        let dist = serde_json::to_value(&self.distribution).expect("a distribution serialises");
        for (k, v) in dist
            .as_object()
            .expect("distributions serialise as objects")
        {
            let key = if k == "type" {
                "distribution"
            } else {
                k.as_str()
            };
            m.insert(key.to_string(), v.clone());
        }
        m.insert("unit".into(), Value::from(self.unit));
        Value::Object(m)
    }
}

/// The joints whose stiffness a factor of the study file varies, then whether one varies the
/// wall's stiffness (read before the factors are parsed: a varied stiffness makes the joint
/// elastic, and puts the wall there, when the fixed set is validated).
fn stiffness_factors(factors: &Value) -> [bool; 3] {
    let fields: Vec<&str> = factors
        .as_array()
        .into_iter()
        .flatten()
        .filter_map(|f| f.get("field").or_else(|| f.get("name"))?.as_str())
        .collect();
    let varied = |name: &str| fields.contains(&name);
    [
        varied(JointParams::FIELDS[0]),
        varied(JointParams::FIELDS[1]),
        varied("contact_stiffness"),
    ]
}

/// A joint whose stiffness only a factor gives (`placeholder`) is elastic in the study's fixed
/// set at the factor's median: the value the resolved definition lists (every design takes its
/// own); likewise a factor on `gravity`.
fn settle_varied_stiffness(
    model: &mut ModelSpec,
    factors: &[FactorSpec],
    placeholder: &[bool; 3],
) -> Result<(), StudyError> {
    let ModelSpec::FlexibleArm { fixed } = model else {
        return Ok(());
    };
    for f in factors {
        let joint = JointParams::FIELDS[..2]
            .iter()
            .position(|n| Some(*n) == f.field.as_deref());
        if let Some(joint) = joint.filter(|&j| j < 2 && placeholder[j]) {
            fixed.joints.stiffness[joint] = Some(f.median()?);
        }
        // A factor on the weight puts the arm in a vertical plane: the fixed set holds its median
        // (what the resolved definition lists), so the study has the gravity outputs.
        if f.field.as_deref() == Some("gravity") {
            let median = f.median()?;
            if median == 0.0 {
                return Err(StudyError::new(format!(
                    "factors: \"{}\" varies `gravity` about a median of 0 m/s^2; allowed: a range \
                     whose median is not 0 (the study's outputs with gravity, `static_sag` and \
                     `ve_dynamic`, are chosen from it), or `gravity` fixed",
                    f.name
                )));
            }
            fixed.gravity = median;
        }
        // Likewise a factor on the wall's stiffness: the study has the contact outputs.
        if f.field.as_deref() == Some("contact_stiffness") {
            let median = f.median()?;
            if median <= 0.0 {
                return Err(StudyError::new(format!(
                    "factors: \"{}\" varies `contact_stiffness` about a median of {median} N/m; \
                     allowed: a range of positive stiffnesses (the study's contact outputs are \
                     chosen from it), or `contact_stiffness` fixed",
                    f.name
                )));
            }
            fixed.contact_stiffness = median;
        }
    }
    Ok(())
}

/// Placeholder stiffness (N m/rad; N/m for the wall) of a joint that a factor makes elastic, or
/// of a wall a factor gives, while the fixed set is validated; replaced by the factor's median
/// once the factors are parsed.
const VARIED_STIFFNESS_PLACEHOLDER: f64 = 1.0;

/// Keys of a study's `model` object (`constants` and `derived` only for the arm).
const MODEL_KEYS: &[&str] = &["type", "fixed", "constants", "derived"];

fn parse_model(
    value: &Value,
    placeholder: &[bool; 3],
    no_derivations: bool,
) -> Result<ModelSpec, StudyError> {
    let obj = Obj::new(value, "model", MODEL_KEYS)?;
    let kind = obj.req_str("type")?;
    if kind != "flexible_arm" && !no_derivations {
        return Err(StudyError::new(format!(
            "model: constants and derived fields are for the flexible_arm model, not \"{kind}\""
        )));
    }
    let fixed_path = obj.child_path("fixed");
    let fixed = obj.get("fixed");
    match kind {
        "flexible_arm" => {
            let mut params = ArmParams::default();
            if let Some(fixed) = fixed {
                let allowed = ArmParams::field_names();
                let fixed = Obj::new(fixed, &fixed_path, &allowed)?;
                for (field, v) in fixed.entries() {
                    apply_fixed(&mut params, field, v, &fixed.child_path(field))?;
                }
            }
            for (joint, &varied) in placeholder[..2].iter().enumerate() {
                if varied {
                    params.joints.stiffness[joint] = Some(VARIED_STIFFNESS_PLACEHOLDER);
                }
            }
            if placeholder[2] && params.contact_stiffness == 0.0 {
                params.contact_stiffness = VARIED_STIFFNESS_PLACEHOLDER;
            }
            params
                .validate()
                .map_err(|e| StudyError::new(format!("{fixed_path}: {e}")))?;
            Ok(ModelSpec::FlexibleArm {
                fixed: Box::new(params),
            })
        }
        "ishigami" => {
            let (a, b) = match fixed {
                None => (7.0, 0.1),
                Some(v) => {
                    let f = Obj::new(v, &fixed_path, &["a", "b"])?;
                    (f.f64("a")?.unwrap_or(7.0), f.f64("b")?.unwrap_or(0.1))
                }
            };
            Ok(ModelSpec::Ishigami { a, b })
        }
        "g_function" => {
            let a = required_numbers(fixed, &fixed_path, "a", "one a_i >= 0 per factor")?;
            if let Some((i, x)) = a.iter().enumerate().find(|(_, x)| **x < 0.0) {
                return Err(StudyError::new(format!(
                    "{fixed_path}.a[{i}]: {x} is not allowed: a_i must be >= 0"
                )));
            }
            Ok(ModelSpec::GFunction { a })
        }
        "linear" => {
            let coefficients =
                required_numbers(fixed, &fixed_path, "coefficients", "one number per factor")?;
            Ok(ModelSpec::Linear { coefficients })
        }
        other => Err(StudyError::new(format!(
            "model.type: \"{other}\" is not a model; allowed: flexible_arm, ishigami, g_function, linear"
        ))),
    }
}

/// The non-empty number array `fixed.<key>` of an analytic model.
fn required_numbers(
    fixed: Option<&Value>,
    fixed_path: &str,
    key: &str,
    what: &str,
) -> Result<Vec<f64>, StudyError> {
    let missing = || StudyError::new(format!("{fixed_path}.{key}: missing; give {what}"));
    let obj = Obj::new(fixed.ok_or_else(missing)?, fixed_path, &[key])?;
    let values = obj.f64_array(key)?.ok_or_else(missing)?;
    if values.is_empty() {
        return Err(StudyError::new(format!(
            "{fixed_path}.{key}: must hold at least one value ({what})"
        )));
    }
    Ok(values)
}

fn apply_fixed(
    params: &mut ArmParams,
    field: &str,
    value: &Value,
    path: &str,
) -> Result<(), StudyError> {
    let text = match value {
        Value::Number(n) => n.to_string(),
        Value::String(s) => s.clone(),
        other => {
            return Err(StudyError::at(
                path,
                other,
                "expected a number (SI) or a string such as \"80 cm\"",
            ))
        }
    };
    let result = params.set(field, &text);
    result.map_err(|e| StudyError::new(format!("{path}: {e}")))
}

const FACTOR_KEYS: &[&str] = &[
    "name",
    "field",
    "distribution",
    "min",
    "max",
    "mean",
    "sd",
    "mu",
    "sigma",
    "mode",
    "unit",
];

/// Refuses a factor whose field a study file's `model.fixed` also sets (directly, or as one
/// angle of a `theta_end` / `theta_start` pair): the fixed setting would be silently unused.
fn check_fixed_collisions(study: &Value, factors: &[FactorSpec]) -> Result<(), StudyError> {
    let Some(fixed) = study.pointer("/model/fixed").and_then(Value::as_object) else {
        return Ok(());
    };
    for (i, f) in factors.iter().enumerate() {
        let Some(field) = f.field.as_deref() else {
            continue;
        };
        let pair = field
            .strip_suffix(['1', '2'])
            .filter(|p| p.starts_with("theta_"));
        let key = [Some(field), pair]
            .into_iter()
            .flatten()
            .find(|k| fixed.contains_key(*k));
        if let Some(key) = key {
            return Err(StudyError::new(format!(
                "factors[{i}] (\"{}\") varies `{field}`, which model.fixed.{key} also sets: remove one of the two (a field is either fixed or a factor)",
                f.name
            )));
        }
    }
    Ok(())
}

fn parse_factors(
    value: &Value,
    model: &ModelSpec,
    written: &derived::Written,
) -> Result<Vec<FactorSpec>, StudyError> {
    let items = value
        .as_array()
        .ok_or_else(|| StudyError::at("factors", value, "expected an array of factors"))?;
    if items.is_empty() {
        return Err(StudyError::new("factors: at least one factor is needed"));
    }
    let fields = model.field_names();
    let mut out: Vec<FactorSpec> = Vec::with_capacity(items.len());
    for (i, item) in items.iter().enumerate() {
        let path = format!("factors[{i}]");
        let obj = Obj::new(item, &path, FACTOR_KEYS)?;
        let name = obj.req_str("name")?.to_string();
        let path = format!("factors[{i}] ({name})");
        let given = obj.str("field")?;
        let field = given.unwrap_or(&name).to_string();
        if !fields.contains(&field) {
            // A factor named only by model.derived is a variable: it sets no field itself.
            if given.is_none() && written.reads(&name) {
                let distribution = parse_distribution(&obj, &path, 1.0)?;
                if obj.str("unit")?.is_some_and(|u| u.trim() != "1") {
                    return Err(StudyError::new(format!(
                        "{path}.unit: a variable of model.derived is a plain number (SI); remove the unit, or write the range in SI"
                    )));
                }
                out.push(FactorSpec {
                    name,
                    field: None,
                    distribution,
                    unit: Quantity::Dimensionless.si_unit(),
                });
                continue;
            }
            return Err(StudyError::new(format!(
                "{path}.field: \"{field}\" is not a field of this model, and no model.derived expression names it; allowed: {}",
                fields.join(", ")
            )));
        }
        if let Some(prev) = out.iter().find(|f| f.field.as_deref() == Some(&field)) {
            return Err(StudyError::new(format!(
                "{path}.field: \"{field}\" is already varied by factor \"{}\"",
                prev.name
            )));
        }
        if let ModelSpec::FlexibleArm { fixed } = model {
            if let Some(joint) = JointParams::joint_of(&field) {
                if fixed.joints.stiffness[joint].is_none() {
                    return Err(StudyError::new(format!(
                        "{path}.field: \"{field}\" varies joint {} which the study declares \
                         rigid; give joint {} a stiffness (model.fixed.joint{}_stiffness, or a \
                         factor on it) so the study has the joint outputs",
                        joint + 1,
                        joint + 1,
                        joint + 1
                    )));
                }
            }
        }
        let quantity = match model {
            ModelSpec::FlexibleArm { .. } => ArmParams::quantity(&field),
            _ => Quantity::Dimensionless,
        };
        let scale = match obj.str("unit")? {
            None => 1.0,
            Some(u) => quantity
                .factor(u)
                .map_err(|e| StudyError::new(format!("{path}.unit: {e}")))?,
        };
        let distribution = parse_distribution(&obj, &path, scale)?;
        if let ModelSpec::FlexibleArm { fixed } = model {
            check_factor_support(fixed, &field, &distribution, &path)?;
        }
        out.push(FactorSpec {
            name,
            field: Some(field),
            distribution,
            unit: quantity.si_unit(),
        });
    }
    if let ModelSpec::Ishigami { .. } | ModelSpec::GFunction { .. } | ModelSpec::Linear { .. } =
        model
    {
        if out.len() != fields.len() {
            return Err(StudyError::new(format!(
                "factors: this model needs exactly one factor for each of {}; got {}",
                fields.join(", "),
                out.len()
            )));
        }
    }
    Ok(out)
}

fn parse_distribution(obj: &Obj, path: &str, scale: f64) -> Result<Distribution, StudyError> {
    let kind = obj.str("distribution")?.unwrap_or("uniform");
    let (needed, dist): (&[&str], _) = match kind {
        "uniform" => (&["min", "max"], 0),
        "normal" => (&["mean", "sd"], 1),
        "lognormal" => (&["mu", "sigma"], 2),
        "triangular" => (&["min", "mode", "max"], 3),
        "truncated_normal" => (&["mean", "sd", "min", "max"], 4),
        "log_uniform" => (&["min", "max"], 5),
        other => {
            return Err(StudyError::new(format!(
                "{path}.distribution: \"{other}\" is not a distribution; allowed: uniform, normal, lognormal, triangular, truncated_normal, log_uniform"
            )))
        }
    };
    for key in ["min", "max", "mean", "sd", "mu", "sigma", "mode"] {
        let present = obj.get(key).is_some();
        if present && !needed.contains(&key) {
            return Err(StudyError::new(format!(
                "{path}.{key}: not a parameter of a {kind} distribution, which takes {}",
                needed.join(", ")
            )));
        }
        if !present && needed.contains(&key) {
            return Err(StudyError::new(format!(
                "{path}.{key}: missing; a {kind} distribution takes {}",
                needed.join(", ")
            )));
        }
    }
    let g = |k: &str| obj.req_f64(k);
    Ok(match dist {
        0 => Distribution::Uniform {
            min: g("min")? * scale,
            max: g("max")? * scale,
        },
        1 => Distribution::Normal {
            mean: g("mean")? * scale,
            sd: g("sd")? * scale,
        },
        // ln(k x) = ln x + ln k: the unit shifts mu and leaves sigma.
        2 => Distribution::LogNormal {
            mu: g("mu")? + scale.ln(),
            sigma: g("sigma")?,
        },
        3 => Distribution::Triangular {
            min: g("min")? * scale,
            mode: g("mode")? * scale,
            max: g("max")? * scale,
        },
        5 => Distribution::LogUniform {
            min: g("min")? * scale,
            max: g("max")? * scale,
        },
        _ => Distribution::TruncatedNormal {
            mean: g("mean")? * scale,
            sd: g("sd")? * scale,
            min: g("min")? * scale,
            max: g("max")? * scale,
        },
    })
}

/// Checks the model accepts every value a factor's distribution can take: the ends of its
/// range, so that e.g. a zero minimum thickness is caught before any simulation, and for an
/// unbounded distribution the ends of its support (issue 32: a normal length is refused, not
/// sampled negative and failed at the end of the run).
fn check_factor_support(
    fixed: &ArmParams,
    field: &str,
    distribution: &Distribution,
    path: &str,
) -> Result<(), StudyError> {
    // An unbounded distribution is probed at the ends of its support: a normal reaches every
    // value and a log-normal every positive one, so they fit only a field without those
    // bounds (a joint's stiffness takes any positive value; a thickness does not).
    let support = match *distribution {
        Distribution::Normal { .. } => Some(("normal", "every value", [-f64::MAX, f64::MAX])),
        Distribution::LogNormal { .. } => Some((
            "lognormal",
            "every positive value",
            [f64::MIN_POSITIVE, f64::MAX],
        )),
        _ => None,
    };
    if let Some((kind, reach, ends)) = support {
        for x in ends {
            let mut p = fixed.clone();
            if let Err(e) = p.set_value(field, x).and_then(|_| p.validate()) {
                return Err(StudyError::new(format!(
                    "{path}: a {kind} distribution reaches {reach}, beyond what {field} allows \
                     ({e}); use truncated_normal with min and max inside that range, or \
                     uniform or triangular"
                )));
            }
        }
    }
    let probes: Vec<f64> = match (distribution.bounds(), distribution) {
        (Some((min, max)), _) => vec![min, max],
        (None, Distribution::LogNormal { mu, .. }) => vec![mu.exp()],
        (None, Distribution::Normal { mean, .. }) => vec![*mean],
        (None, other) => unreachable!("{other:?} is bounded"),
    };
    for x in probes {
        let mut p = fixed.clone();
        p.set_value(field, x)
            .and_then(|_| p.validate())
            .map_err(|e| {
                StudyError::new(format!("{path}: the model rejects {field} = {x}: {e}"))
            })?;
    }
    Ok(())
}

fn parse_outputs(value: &Value, model: &ModelSpec) -> Result<Vec<OutputSpec>, StudyError> {
    let items = value
        .as_array()
        .ok_or_else(|| StudyError::at("outputs", value, "expected an array of output names"))?;
    if items.is_empty() {
        return Err(StudyError::new("outputs: at least one output is needed"));
    }
    let names = model.output_names();
    let mut out: Vec<OutputSpec> = Vec::new();
    for (i, item) in items.iter().enumerate() {
        let path = format!("outputs[{i}]");
        let (name, scale) = match item {
            Value::String(s) => (s.as_str(), "linear"),
            other => {
                let obj = Obj::new(other, &path, &["name", "scale"])?;
                (obj.req_str("name")?, obj.str("scale")?.unwrap_or("linear"))
            }
        };
        if !names.contains(&name) {
            return Err(StudyError::new(format!(
                "{path}: \"{name}\" is not an output of this model; allowed: {}",
                names.join(", ")
            )));
        }
        if out.iter().any(|o| o.name == name) {
            return Err(StudyError::new(format!(
                "{path}: \"{name}\" is listed twice"
            )));
        }
        let scale = match scale {
            "linear" => Scale::Linear,
            "log10" => Scale::Log10,
            other => {
                return Err(StudyError::new(format!(
                    "{path}.scale: \"{other}\" is not a scale; allowed: linear, log10"
                )))
            }
        };
        out.push(OutputSpec {
            name: name.to_string(),
            scale,
            unit: model.output_unit(name),
        });
    }
    Ok(out)
}

/// `sampling`: the design's options, its sequential settings and `target_loo` with its cap.
type SamplingParts = (SaltelliOptions, Option<Sequential>, Option<(f64, usize)>);

fn parse_sampling(value: &Value) -> Result<SamplingParts, StudyError> {
    let obj = Obj::new(
        value,
        "sampling",
        &[
            "base_samples",
            "second_order",
            "sampler",
            "scramble",
            "skip_first",
            "seed",
            "target_half_width",
            "max_base_samples",
            "max_wall_s",
            "target_loo",
        ],
    )?;
    obj.require("base_samples")?;
    let base_samples = obj
        .usize_in("base_samples", 2, 1 << 24)?
        .expect("checked present");
    let sampler = match obj.str("sampler")?.unwrap_or("sobol") {
        "sobol" => SamplerKind::Sobol,
        "monte_carlo" => SamplerKind::MonteCarlo,
        other => {
            return Err(StudyError::new(format!(
                "sampling.sampler: \"{other}\" is not a sampler; allowed: sobol, monte_carlo"
            )))
        }
    };
    let scramble = obj.bool("scramble")?.unwrap_or(false);
    if scramble && sampler != SamplerKind::Sobol {
        return Err(StudyError::new(
            "sampling.scramble: only the sobol sampler can be scrambled; remove it or use \"sampler\": \"sobol\"",
        ));
    }
    let target_loo = match obj.f64("target_loo")? {
        None => None,
        Some(t) => {
            if !(t > 0.0 && t < 1.0) {
                return Err(StudyError::new(format!(
                    "sampling.target_loo: {t} is not allowed: use a leave-one-out error in (0, 1), e.g. 0.01"
                )));
            }
            for key in ["target_half_width", "max_wall_s"] {
                if obj.get(key).is_some() {
                    return Err(StudyError::new(format!(
                        "sampling.{key}: not used with sampling.target_loo (the expansion's runs double until its leave-one-out error meets the target); remove it"
                    )));
                }
            }
            Some((t, parse_max_base_samples(&obj, base_samples, "target_loo")?))
        }
    };
    let sequential = match target_loo {
        Some(_) => None,
        None => parse_sequential(&obj, base_samples)?,
    };
    let sampling = SaltelliOptions {
        base_samples,
        second_order: obj.bool("second_order")?.unwrap_or(true),
        sampler,
        scramble,
        skip_first: obj.bool("skip_first")?.unwrap_or(true),
        seed: obj.u64("seed")?.unwrap_or(0),
    };
    Ok((sampling, sequential, target_loo))
}

/// `sampling.target_half_width`, `max_base_samples` and `max_wall_s`: all three absent, or
/// a target in (0, 0.5] and a cap `base_samples * 2^k` (N doubles from `base_samples`).
fn parse_sequential(obj: &Obj, base_samples: usize) -> Result<Option<Sequential>, StudyError> {
    let target = obj.f64("target_half_width")?;
    let cap = obj.get("max_base_samples");
    let wall = obj.f64("max_wall_s")?;
    let Some(target) = target else {
        if cap.is_some() || wall.is_some() {
            let key = if cap.is_some() {
                "max_base_samples"
            } else {
                "max_wall_s"
            };
            return Err(StudyError::new(format!(
                "sampling.{key}: only used with sampling.target_half_width; add a target half-width in (0, 0.5] (e.g. 0.02) or remove it"
            )));
        }
        return Ok(None);
    };
    if !(target > 0.0 && target <= 0.5) {
        return Err(StudyError::new(format!(
            "sampling.target_half_width: {target} is not allowed: use a half-width in (0, 0.5], e.g. 0.02"
        )));
    }
    let max_base_samples = parse_max_base_samples(obj, base_samples, "target_half_width")?;
    if let Some(w) = wall {
        if !(w > 0.0 && w.is_finite()) {
            return Err(StudyError::new(format!(
                "sampling.max_wall_s: {w} is not allowed: use a positive number of seconds"
            )));
        }
    }
    Ok(Some(Sequential {
        target_half_width: target,
        max_base_samples,
        max_wall_s: wall,
    }))
}

/// `sampling.max_base_samples`, the cap that `sampling.{target}` needs: `base_samples` times a
/// power of two (N doubles from `base_samples`), at most 2^24.
fn parse_max_base_samples(
    obj: &Obj,
    base_samples: usize,
    target: &str,
) -> Result<usize, StudyError> {
    let Some(cap) = obj.get("max_base_samples") else {
        return Err(StudyError::new(format!(
            "sampling.max_base_samples: missing; sampling.{target} needs a cap on N, a power-of-two multiple of base_samples (e.g. 16 times base_samples)"
        )));
    };
    let doubled = |k: u32| base_samples.checked_shl(k).filter(|n| *n <= 1 << 24);
    let allowed: Vec<String> = (0..)
        .map_while(doubled)
        .take(6)
        .map(|n| n.to_string())
        .collect();
    cap.as_u64()
        .map(|v| v as usize)
        .filter(|v| {
            *v >= base_samples
                && (*v / base_samples).is_power_of_two()
                && v % base_samples == 0
                && *v <= 1 << 24
        })
        .ok_or_else(|| {
            StudyError::new(format!(
                "sampling.max_base_samples: {cap} is not allowed: N doubles from base_samples = {base_samples}, so use base_samples times a power of two, at most 2^24 ({}, ...)",
                allowed.join(", ")
            ))
        })
}

/// `analysis`: the Saltelli options, `dummy`, and the expansion's settings when
/// `analysis.method` is "pce".
fn parse_analysis(
    value: Option<&Value>,
    sampling: &SaltelliOptions,
    target_loo: Option<(f64, usize)>,
) -> Result<(SobolOptions, bool, Option<chaos::ChaosSpec>), StudyError> {
    let default = SobolOptions {
        bootstrap: 1000,
        confidence: 0.95,
        seed: sampling.seed,
        estimator: Estimator::default_for(sampling.second_order),
    };
    let Some(value) = value else {
        let chaos = chaos::parse(None, target_loo, sampling, &default)?;
        return Ok((default, false, chaos));
    };
    let obj = Obj::new(
        value,
        "analysis",
        &[
            "bootstrap",
            "confidence",
            "seed",
            "estimator",
            "dummy",
            "method",
            "pce",
        ],
    )?;
    let estimator = match obj.str("estimator")? {
        None => default.estimator,
        Some(name) => Estimator::from_name(name).ok_or_else(|| {
            StudyError::new(format!(
                "analysis.estimator: \"{name}\" is not an estimator; allowed: {}",
                Estimator::allowed()
            ))
        })?,
    };
    if estimator.needs_ba_rows() && !sampling.second_order {
        return Err(StudyError::new(format!(
            "analysis.estimator: \"{}\" needs the BA_i rows of a second-order design; set sampling.second_order to true or use \"salib\"",
            estimator.name()
        )));
    }
    let confidence = obj.f64("confidence")?.unwrap_or(default.confidence);
    if !(confidence > 0.0 && confidence < 1.0) {
        return Err(StudyError::new(format!(
            "analysis.confidence: {confidence} is not allowed: use a level strictly between 0 and 1, e.g. 0.95"
        )));
    }
    let options = SobolOptions {
        bootstrap: obj
            .usize_in("bootstrap", 10, 1_000_000)?
            .unwrap_or(default.bootstrap),
        confidence,
        seed: obj.u64("seed")?.unwrap_or(default.seed),
        estimator,
    };
    let chaos = chaos::parse(Some(&obj), target_loo, sampling, &options)?;
    Ok((options, obj.bool("dummy")?.unwrap_or(false), chaos))
}

/// `varied(field)`: whether a factor or a derivation sets the field per design.
fn parse_report(
    value: Option<&Value>,
    model: &ModelSpec,
    varied: &dyn Fn(&str) -> bool,
    evaluations: usize,
) -> Result<ReportSpec, StudyError> {
    let is_arm = matches!(model, ModelSpec::FlexibleArm { .. });
    // R varies where any of its six dimensions does; the fixed ones are constant factors of it.
    let has_ratio_factors = RATIO_FIELDS.iter().any(|f| varied(f));
    let obj = match value {
        Some(v) => Some(Obj::new(
            v,
            "report",
            &[
                "ratio",
                "ratio_bins",
                "tradeoffs",
                "failures_listed",
                "model_check",
            ],
        )?),
        None => None,
    };
    let get_bool = |k: &str| -> Result<Option<bool>, StudyError> {
        match &obj {
            Some(o) => o.bool(k),
            None => Ok(None),
        }
    };
    let ratio = get_bool("ratio")?.unwrap_or(is_arm && has_ratio_factors);
    if ratio && !(is_arm && has_ratio_factors) {
        return Err(StudyError::new(format!(
            "report.ratio: the ratio analysis needs the flexible_arm model with at least one of {} varied (a factor or a derived field)",
            RATIO_FIELDS.join(", ")
        )));
    }
    let tradeoffs = get_bool("tradeoffs")?.unwrap_or(is_arm);
    if tradeoffs && !is_arm {
        return Err(StudyError::new(
            "report.tradeoffs: mass trade-offs need the flexible_arm model",
        ));
    }
    let (ratio_bins, failures_listed) = match &obj {
        Some(o) => (
            o.usize_in("ratio_bins", 2, 1000)?.unwrap_or(20),
            o.usize_in("failures_listed", 0, 1_000_000)?.unwrap_or(20),
        ),
        None => (20, 20),
    };
    let check_value = obj.as_ref().and_then(|o| o.get("model_check"));
    let model_check = match model {
        ModelSpec::FlexibleArm { fixed } => {
            Some(parse_model_check(check_value, fixed, evaluations, varied)?)
        }
        _ if check_value.is_some() => {
            return Err(StudyError::new(
                "report.model_check: the discretisation check needs the flexible_arm model",
            ))
        }
        _ => None,
    };
    Ok(ReportSpec {
        ratio,
        ratio_bins,
        tradeoffs,
        failures_listed,
        model_check,
    })
}
