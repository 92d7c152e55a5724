//! A study's sequential settings (`sampling.target_half_width`, `max_base_samples`,
//! `max_wall_s`); [`crate::sequential`] runs the rounds.

use serde::Serialize;
use serde_json::{Map, Value};

/// The sequential settings of a study, checked by [`super`].
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Sequential {
    /// Largest half-width (the report's `half_width`) accepted for every index, in (0, 0.5].
    pub target_half_width: f64,
    /// Largest N: `base_samples` times a power of two.
    pub max_base_samples: usize,
    /// Wall-time budget in seconds, if any.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_wall_s: Option<f64>,
}

impl Sequential {
    /// Adds the settings to a study file's `sampling` object.
    pub(crate) fn write_definition(&self, sampling: &mut Map<String, Value>) {
        sampling.insert("target_half_width".into(), self.target_half_width.into());
        sampling.insert("max_base_samples".into(), self.max_base_samples.into());
        if let Some(w) = self.max_wall_s {
            sampling.insert("max_wall_s".into(), w.into());
        }
    }
}
