//! Small studies the command-line tests build on, as JSON values to change before writing.

use serde_json::{json, Value};

pub fn ishigami(n: usize) -> Value {
    json!({
        "name": "ishi",
        "model": { "type": "ishigami", "fixed": { "a": 7, "b": 0.1 } },
        "factors": [
            { "name": "x1", "min": -3.0, "max": 3.0 },
            { "name": "x2", "min": -3.0, "max": 3.0 },
            { "name": "x3", "min": -3.0, "max": 3.0 }
        ],
        "outputs": ["y"],
        "sampling": { "base_samples": n, "seed": 1 },
        "analysis": { "bootstrap": 100 }
    })
}

/// The Ishigami function on its analytic domain [-pi, pi]^3, where its indices are known in
/// closed form (Saltelli et al. 2008, p. 179).
pub fn ishigami_analytic(n: usize) -> Value {
    let pi = std::f64::consts::PI;
    let bounds: Vec<(String, Option<Value>)> = (0..3)
        .flat_map(|i| {
            [
                (format!("/factors/{i}/min"), Some(json!(-pi))),
                (format!("/factors/{i}/max"), Some(json!(pi))),
            ]
        })
        .collect();
    let changes: Vec<(&str, Option<Value>)> = bounds
        .iter()
        .map(|(p, v)| (p.as_str(), v.clone()))
        .collect();
    with(ishigami(n), &changes)
}

pub fn arm(n: usize) -> Value {
    let f = |name: &str, min: f64, max: f64| json!({ "name": name, "min": min, "max": max, "unit": "cm" });
    json!({
        "name": "arm",
        "model": { "type": "flexible_arm", "fixed": { "settle": "0.5 s" } },
        "factors": [f("L1", 20.0, 140.0), f("T1", 0.1, 0.4), f("W1", 4.0, 7.0),
                    f("L2", 20.0, 140.0), f("T2", 0.1, 0.4), f("W2", 4.0, 7.0)],
        "outputs": [{ "name": "ve", "scale": "log10" }, "md"],
        "sampling": { "base_samples": n, "seed": 7 },
        "analysis": { "bootstrap": 200 },
        "report": { "ratio_bins": 4 }
    })
}

/// `base` with the value at each JSON pointer replaced (`Some`) or removed (`None`).
pub fn with(base: Value, changes: &[(&str, Option<Value>)]) -> Value {
    let mut v = base;
    for (pointer, value) in changes {
        let (parent, key) = pointer.rsplit_once('/').unwrap();
        let target = v.pointer_mut(parent).unwrap_or_else(|| panic!("{pointer}"));
        match (target, value) {
            (Value::Object(m), Some(x)) => {
                m.insert(key.to_string(), x.clone());
            }
            (Value::Object(m), None) => {
                m.remove(key);
            }
            (Value::Array(a), Some(x)) => a[key.parse::<usize>().unwrap()] = x.clone(),
            (Value::Array(a), None) => {
                a.remove(key.parse::<usize>().unwrap());
            }
            _ => panic!("{pointer}: not a container"),
        }
    }
    v
}

/// JSON values for [`with`]: a number, an integer, a string.
pub fn n(v: f64) -> Option<Value> {
    Some(json!(v))
}

pub fn u(v: u64) -> Option<Value> {
    Some(json!(v))
}

pub fn s(v: &str) -> Option<Value> {
    Some(json!(v))
}
