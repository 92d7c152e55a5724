//! A small checked walker over `serde_json::Value`, so every study error names its path
//! (`factors[2].min`), the offending value and what is allowed.

use serde_json::{Map, Value};

use super::StudyError;

/// One JSON object being read, with the keys it may hold.
pub(crate) struct Obj<'a> {
    pub path: String,
    map: &'a Map<String, Value>,
}

impl<'a> Obj<'a> {
    /// Reads `value` as an object whose keys must all be in `allowed`.
    pub fn new(value: &'a Value, path: &str, allowed: &[&str]) -> Result<Obj<'a>, StudyError> {
        let map = value
            .as_object()
            .ok_or_else(|| StudyError::at(path, value, "expected a JSON object"))?;
        if let Some(key) = map.keys().find(|k| !allowed.contains(&k.as_str())) {
            return Err(StudyError::new(format!(
                "{}: unknown key \"{key}\"; allowed keys: {}",
                display_path(path),
                allowed.join(", ")
            )));
        }
        Ok(Obj {
            path: path.to_string(),
            map,
        })
    }

    pub fn child_path(&self, key: &str) -> String {
        if self.path.is_empty() {
            key.to_string()
        } else {
            format!("{}.{key}", self.path)
        }
    }

    pub fn get(&self, key: &str) -> Option<&'a Value> {
        self.map.get(key).filter(|v| !v.is_null())
    }

    pub fn require(&self, key: &str) -> Result<&'a Value, StudyError> {
        self.get(key).ok_or_else(|| {
            StudyError::new(format!("{}: missing required key", self.child_path(key)))
        })
    }

    pub fn str(&self, key: &str) -> Result<Option<&'a str>, StudyError> {
        match self.get(key) {
            None => Ok(None),
            Some(Value::String(s)) => Ok(Some(s)),
            Some(v) => Err(StudyError::at(
                &self.child_path(key),
                v,
                "expected a string",
            )),
        }
    }

    pub fn req_str(&self, key: &str) -> Result<&'a str, StudyError> {
        self.require(key)?;
        Ok(self.str(key)?.expect("checked present"))
    }

    pub fn f64(&self, key: &str) -> Result<Option<f64>, StudyError> {
        match self.get(key) {
            None => Ok(None),
            Some(v) => v
                .as_f64()
                .filter(|x| x.is_finite())
                .map(Some)
                .ok_or_else(|| {
                    StudyError::at(&self.child_path(key), v, "expected a finite number")
                }),
        }
    }

    pub fn req_f64(&self, key: &str) -> Result<f64, StudyError> {
        self.require(key)?;
        Ok(self.f64(key)?.expect("checked present"))
    }

    pub fn bool(&self, key: &str) -> Result<Option<bool>, StudyError> {
        match self.get(key) {
            None => Ok(None),
            Some(Value::Bool(b)) => Ok(Some(*b)),
            Some(v) => Err(StudyError::at(
                &self.child_path(key),
                v,
                "expected true or false",
            )),
        }
    }

    /// A non-negative integer in `[min, max]`.
    pub fn usize_in(&self, key: &str, min: usize, max: usize) -> Result<Option<usize>, StudyError> {
        match self.get(key) {
            None => Ok(None),
            Some(v) => match v.as_u64() {
                Some(n) if (min as u64..=max as u64).contains(&n) => Ok(Some(n as usize)),
                _ => Err(StudyError::at(
                    &self.child_path(key),
                    v,
                    &format!("expected an integer from {min} to {max}"),
                )),
            },
        }
    }

    pub fn u64(&self, key: &str) -> Result<Option<u64>, StudyError> {
        match self.get(key) {
            None => Ok(None),
            Some(v) => v.as_u64().map(Some).ok_or_else(|| {
                StudyError::at(&self.child_path(key), v, "expected a non-negative integer")
            }),
        }
    }

    pub fn array(&self, key: &str) -> Result<Option<&'a Vec<Value>>, StudyError> {
        match self.get(key) {
            None => Ok(None),
            Some(Value::Array(a)) => Ok(Some(a)),
            Some(v) => Err(StudyError::at(
                &self.child_path(key),
                v,
                "expected an array",
            )),
        }
    }

    pub fn f64_array(&self, key: &str) -> Result<Option<Vec<f64>>, StudyError> {
        let Some(items) = self.array(key)? else {
            return Ok(None);
        };
        items
            .iter()
            .enumerate()
            .map(|(i, v)| {
                v.as_f64().filter(|x| x.is_finite()).ok_or_else(|| {
                    StudyError::at(
                        &format!("{}[{i}]", self.child_path(key)),
                        v,
                        "expected a finite number",
                    )
                })
            })
            .collect::<Result<Vec<_>, _>>()
            .map(Some)
    }

    pub fn entries(&self) -> impl Iterator<Item = (&'a String, &'a Value)> {
        self.map.iter()
    }
}

pub(crate) fn display_path(path: &str) -> &str {
    if path.is_empty() {
        "study"
    } else {
        path
    }
}
