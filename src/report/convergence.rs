//! The report's `convergence` section: the indices of each output at N/8, N/4, N/2 and N base
//! rows, the prefixes of the Saltelli design (no new simulation; see
//! [`crate::analysis::convergence`]), so a reader sees whether N was enough.
//!
//! # JSON shape
//! ```json
//! "convergence": {
//!   "<output>": [
//!     {
//!       "base_samples": 8,            // n = N/8, N/4, N/2, N (smallest first; at least 4)
//!       "evaluations": 112,           // n (2D + 2), or n (D + 2) without second order
//!       "used_base_rows": 8,
//!       "widest_half_width": 0.41,    // the largest half-width of any index at this n
//!       "first_order":  { "<factor>": {"value", "ci_low", "ci_high", "half_width"} },
//!       "total_order":  { "<factor>": { ... } },
//!       "second_order": { "<factor>:<factor>": { ... } }   // when the study has second order
//!     },
//!     { "base_samples": 8, "evaluations": 112, "error": "..." }  // a prefix that cannot be analysed
//!   ]
//! }
//! ```
//! The last entry (n = N) repeats the output's main indices exactly: the same analysis, with the
//! same estimator, bootstrap and seed, runs on every prefix.

use serde_json::{Map, Value};

use crate::analysis::convergence::Level;
use crate::report::index_maps;

/// The convergence entries of one output, from [`crate::analysis::convergence::prefixes`].
pub fn output_levels(levels: &[Level], names: &[&str]) -> Value {
    Value::Array(
        levels
            .iter()
            .map(|level| {
                let mut m = Map::new();
                m.insert("base_samples".into(), Value::from(level.base_samples));
                m.insert("evaluations".into(), Value::from(level.evaluations));
                match &level.indices {
                    Ok(ix) => {
                        let widest = ix
                            .first_order
                            .iter()
                            .chain(&ix.total_order)
                            .chain(ix.second_order.iter().flatten().map(|(_, _, e)| e))
                            .map(|e| e.half_width)
                            .fold(0.0f64, f64::max);
                        m.insert("used_base_rows".into(), Value::from(ix.used_base_rows));
                        m.insert("widest_half_width".into(), Value::from(widest));
                        let (first, total, second) = index_maps(names, ix);
                        m.insert("first_order".into(), Value::Object(first));
                        m.insert("total_order".into(), Value::Object(total));
                        if let Some(s) = second {
                            m.insert("second_order".into(), Value::Object(s));
                        }
                    }
                    Err(e) => {
                        m.insert("error".into(), Value::from(e.to_string()));
                    }
                }
                Value::Object(m)
            })
            .collect(),
    )
}
