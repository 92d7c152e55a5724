//! The per-design data the HTML report's scatter, validity and history figures need: every
//! design's factor values (regenerated from the report's study definition) and outputs (read
//! from the evaluation store, checked bit for bit against the design by [`Store::load`]).

use std::path::Path;

use serde_json::Value;

use crate::analysis::ratio::design_ratio;
use crate::batch::{Checkpoint, DesignFlags, DesignStatus, StudyEvaluator};
use crate::model::ArmParams;
use crate::sampling::{Layout, SaltelliDesign};
use crate::store::{Fingerprint, Store};
use crate::study::{ModelSpec, Study, RATIO_FIELDS};

/// Every design of a report's study with its stored outputs.
pub struct Designs {
    pub study: Study,
    pub design: SaltelliDesign,
    evaluator: StudyEvaluator,
    /// The model's output names, the columns of [`Designs::output`].
    pub output_names: &'static [&'static str],
    checkpoint: Checkpoint,
    /// Designs found in the store.
    pub stored: usize,
}

impl Designs {
    /// Loads the designs of `report` (a flexsa report as JSON) from the store at `store`.
    /// The error says why the store cannot serve this report.
    pub fn load(report: &Value, store: &Path) -> Result<Designs, String> {
        let definition = report
            .pointer("/study/definition")
            .ok_or("the report has no study.definition")?;
        let study = Study::parse(&definition.to_string())
            .map_err(|e| format!("the report's study definition does not load: {e}"))?;
        let design = study.design().map_err(|e| e.to_string())?;
        let store = Store::open_read_only(store).map_err(|e| e.to_string())?;
        store
            .check(&Fingerprint::of(&study))
            .map_err(|e| e.to_string())?;
        let output_names = study.model.output_names();
        let mut checkpoint = Checkpoint::new(design.layout().evaluations(), output_names.len());
        let loaded = store
            .load(&design, &mut checkpoint)
            .map_err(|e| e.to_string())?;
        if !loaded.damaged.is_empty() {
            return Err(crate::store::StoreError::DamagedRows {
                path: store.path().to_string(),
                rows: crate::store::DamagedRow::list(&loaded.damaged),
                count: loaded.damaged.len(),
            }
            .to_string());
        }
        let stored = loaded.rows;
        let designs = design.layout().evaluations();
        if stored < designs {
            return Err(format!(
                "the store {} holds {stored} of the report's {designs} evaluations, so it is not the store of this report's finished run (flexsa status {} says what it lacks); give the store the report was made with",
                store.path(),
                store.path()
            ));
        }
        Ok(Designs {
            evaluator: StudyEvaluator::new(&study),
            study,
            design,
            output_names,
            checkpoint,
            stored,
        })
    }

    pub fn layout(&self) -> Layout {
        self.design.layout()
    }

    pub fn len(&self) -> usize {
        self.layout().evaluations()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Model output `name` of design `k`; NaN where it failed or is not stored.
    pub fn output(&self, k: usize, name: &str) -> f64 {
        self.output_names
            .iter()
            .position(|n| *n == name)
            .map_or(f64::NAN, |j| self.checkpoint.outputs(k)[j])
    }

    /// The validity flags of design `k`; `None` where it failed or is not stored.
    pub fn flags(&self, k: usize) -> Option<DesignFlags> {
        match self.checkpoint.status(k) {
            DesignStatus::Ok { flags } => Some(*flags),
            _ => None,
        }
    }

    /// The rows of the A and B matrices (independent samples), canonical order.
    pub fn independent_rows(&self) -> Vec<usize> {
        self.design.independent_rows()
    }

    /// Whether the study's model is the flexible arm (not an analytic test function).
    pub fn is_arm(&self) -> bool {
        matches!(self.study.model, ModelSpec::FlexibleArm { .. })
    }

    /// The arm parameters of design `k` (`None` for an analytic model or an invalid design).
    pub fn arm_params(&self, k: usize) -> Option<ArmParams> {
        self.evaluator.arm_params(self.design.point(k))?.ok()
    }

    /// R = L1 L2 / (T1 T2 W1 W2) of design `k`, 1/cm^2; NaN where it has none.
    pub fn ratio_per_cm2(&self, k: usize) -> f64 {
        let Some(p) = self.arm_params(k) else {
            return f64::NAN;
        };
        let d: Vec<f64> = RATIO_FIELDS
            .iter()
            .map(|f| p.get_value(f).unwrap_or(f64::NAN))
            .collect();
        design_ratio(d[0], d[1], d[2], d[3], d[4], d[5]) * 1e-4
    }
}
