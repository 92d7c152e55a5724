//! The study key of a store: a SHA-256 of everything that determines the designs and the
//! numbers the model gives for them, and nothing else.

use serde_json::Value;
use sha2::{Digest, Sha256};

use crate::study::Study;
use crate::MODEL_VERSION;

/// A study's key, with the parts it hashes (kept in the store so a mismatch can be explained).
#[derive(Clone, Debug, PartialEq)]
pub struct Fingerprint {
    /// SHA-256 of the compact JSON of `parts`, lowercase hex.
    pub hash: String,
    pub parts: Value,
}

impl Fingerprint {
    /// The key of `study`. Parts, in this order:
    /// - `model_version`: [`MODEL_VERSION`], bumped whenever the model's numbers change;
    /// - `model`: the model type and every resolved fixed setting (for the flexible arm the whole
    ///   `ArmParams`: geometry, material, formulation, basis, damping model, yield strength,
    ///   drive, tolerances, ...);
    /// - `factors`: name, field and distribution (SI) of each factor, in order;
    /// - `sampler`, `scramble`, `skip_first`, `seed`;
    /// - `dummy: true`, only when `analysis.dummy` adds the dummy factor.
    ///
    /// `base_samples` and `second_order` are left out on purpose: the design of N base rows is
    /// the first N rows of the design of 2N (the base matrix comes from one sequence whose
    /// scramble depends only on the seed), so a larger or second-order study reuses a smaller
    /// one's evaluations. The outputs, the analysis and the report settings are left out too:
    /// the store keeps every output of the model.
    pub fn of(study: &Study) -> Fingerprint {
        let factors: Vec<Value> = study
            .factors
            .iter()
            .map(|f| {
                serde_json::json!({
                    "name": f.name,
                    "field": f.field,
                    "distribution": f.distribution,
                })
            })
            .collect();
        let s = &study.sampling;
        let parts = serde_json::json!({
            "model_version": MODEL_VERSION,
            "model": study.model,
            "factors": factors,
            "sampler": s.sampler,
            "scramble": s.scramble,
            "skip_first": s.skip_first,
            "seed": s.seed,
        });
        // The dummy factor changes the designs (one more column); left out when off, so the
        // fingerprints of studies without it are what they were.
        let mut parts = parts;
        // Derivations change the designs' fields; left out when absent, as the dummy is.
        if !study.derived.is_empty() {
            parts["derived"] = study.derived.definition();
        }
        if study.dummy {
            parts["dummy"] = Value::from(true);
        }
        Fingerprint {
            hash: hash(&parts),
            parts,
        }
    }

    /// What differs between `stored` parts and these, as `path: store X, study Y` lines (at
    /// most `limit`, then a count of the rest).
    pub fn differences(&self, stored: &Value, limit: usize) -> Vec<String> {
        let mut out = Vec::new();
        diff("", stored, &self.parts, &mut out);
        if out.len() > limit {
            let rest = out.len() - limit;
            out.truncate(limit);
            out.push(format!("and {rest} more"));
        }
        out
    }
}

/// SHA-256 of the compact JSON text of `value` (keys in their insertion order), hex.
pub fn hash(value: &Value) -> String {
    let text = serde_json::to_string(value).expect("JSON values serialise");
    Sha256::digest(text.as_bytes())
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

fn join(path: &str, key: &str) -> String {
    if path.is_empty() {
        key.to_string()
    } else {
        format!("{path}.{key}")
    }
}

fn short(v: &Value) -> String {
    let s = v.to_string();
    if s.chars().count() > 80 {
        format!("{}...", s.chars().take(77).collect::<String>())
    } else {
        s
    }
}

fn diff(path: &str, stored: &Value, now: &Value, out: &mut Vec<String>) {
    match (stored, now) {
        (Value::Object(a), Value::Object(b)) => {
            for (k, va) in a {
                match b.get(k) {
                    Some(vb) => diff(&join(path, k), va, vb, out),
                    None => out.push(format!(
                        "{}: store {}, study has none",
                        join(path, k),
                        short(va)
                    )),
                }
            }
            for (k, vb) in b {
                if !a.contains_key(k) {
                    out.push(format!(
                        "{}: store has none, study {}",
                        join(path, k),
                        short(vb)
                    ));
                }
            }
        }
        (Value::Array(a), Value::Array(b)) if a.len() == b.len() => {
            for (i, (va, vb)) in a.iter().zip(b).enumerate() {
                diff(&format!("{path}[{i}]"), va, vb, out);
            }
        }
        _ if stored != now => out.push(format!(
            "{}: store {}, study {}",
            if path.is_empty() { "study" } else { path },
            short(stored),
            short(now)
        )),
        _ => {}
    }
}
