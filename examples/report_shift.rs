//! How far a report's findings moved against a reference report of the same study (issue 14,
//! part 1: the integration tolerance rule). Every interval estimate (an object with `value` and
//! `half_width`, or `value`/`estimate` with `ci_low`/`ci_high`) is compared as
//! |value - reference value| / reference half-width; every other number as a relative change;
//! every list of design indices (the trade-offs' Pareto fronts, the ratio's bins) must match.
//!
//! Run: cargo run --release --example report_shift -- REFERENCE.report.json OTHER.report.json
//! [--without OUTPUT,...]
//! Prints the largest shifts per section and exits 1 if an interval estimate moved by more than
//! 1 % of its half-width or a design list differs. `--without` leaves the findings of the named
//! outputs out (every path with the output's name as a component): the rule's measurements
//! without the outputs most sensitive to the tolerance (`src/study/tolerance.rs`).

use serde_json::Value;

#[derive(Default)]
struct Shifts {
    /// (|shift| / half-width, path) of every interval estimate.
    intervals: Vec<(f64, String)>,
    /// (relative change, path) of every other number.
    numbers: Vec<(f64, String)>,
    /// Paths where the design lists or structure differ.
    mismatches: Vec<String>,
}

fn half_width(obj: &serde_json::Map<String, Value>) -> Option<(f64, f64)> {
    let value = obj.get("value").or_else(|| obj.get("estimate"))?.as_f64()?;
    if let Some(h) = obj.get("half_width").and_then(Value::as_f64) {
        return Some((value, h));
    }
    let low = obj.get("ci_low")?.as_f64()?;
    let high = obj.get("ci_high")?.as_f64()?;
    Some((value, 0.5 * (high - low)))
}

fn walk(reference: &Value, other: &Value, path: &str, out: &mut Shifts) {
    match (reference, other) {
        (Value::Object(r), Value::Object(o)) => {
            if let (Some((rv, rh)), Some((ov, _))) = (half_width(r), half_width(o)) {
                if rh > 0.0 {
                    out.intervals.push(((ov - rv).abs() / rh, path.to_string()));
                } else if ov != rv {
                    out.mismatches
                        .push(format!("{path}: zero-width interval moved"));
                }
            }
            for (k, rv) in r {
                if matches!(k.as_str(), "run" | "provenance" | "definition" | "study") {
                    continue;
                }
                match o.get(k) {
                    Some(ov) => walk(rv, ov, &format!("{path}.{k}"), out),
                    None => out.mismatches.push(format!("{path}.{k}: missing")),
                }
            }
        }
        (Value::Array(r), Value::Array(o)) => {
            if r.len() != o.len() {
                out.mismatches
                    .push(format!("{path}: {} against {} entries", r.len(), o.len()));
                return;
            }
            for (i, (rv, ov)) in r.iter().zip(o).enumerate() {
                walk(rv, ov, &format!("{path}[{i}]"), out);
            }
        }
        (Value::Number(r), Value::Number(o)) => {
            let (r, o) = (r.as_f64().unwrap_or(0.0), o.as_f64().unwrap_or(0.0));
            if path.ends_with(".index") || path.ends_with(".count") || path.ends_with(".used") {
                if r != o {
                    out.mismatches.push(format!("{path}: {r} against {o}"));
                }
            } else if r != o {
                let scale = r.abs().max(o.abs());
                out.numbers.push(((r - o).abs() / scale, path.to_string()));
            }
        }
        (r, o) => {
            if r != o {
                out.mismatches.push(format!("{path}: {r} against {o}"));
            }
        }
    }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let load = |p: &str| -> Value {
        serde_json::from_str(&std::fs::read_to_string(p).expect("readable report"))
            .expect("JSON report")
    };
    let (reference, other) = (load(&args[0]), load(&args[1]));
    let without: Vec<&str> = match (args.get(2).map(String::as_str), args.get(3)) {
        (Some("--without"), Some(names)) => names.split(',').collect(),
        (None, _) => Vec::new(),
        _ => panic!("usage: report_shift REFERENCE OTHER [--without OUTPUT,...]"),
    };
    let mut out = Shifts::default();
    walk(&reference, &other, "", &mut out);
    // A path's components: `.outputs.impacts.first_order.T2`, `.convergence.impacts[0]...`.
    let kept = |path: &String| !path.split(['.', '[']).any(|part| without.contains(&part));
    out.intervals.retain(|(_, p)| kept(p));
    out.numbers.retain(|(_, p)| kept(p));
    out.mismatches.retain(|p| kept(p));
    for section in [".outputs", ".ratio", ".tradeoffs", ".convergence"] {
        let mut intervals: Vec<_> = out
            .intervals
            .iter()
            .filter(|(_, p)| p.starts_with(section))
            .collect();
        intervals.sort_by(|a, b| b.0.total_cmp(&a.0));
        let mut numbers: Vec<_> = out
            .numbers
            .iter()
            .filter(|(_, p)| p.starts_with(section))
            .collect();
        numbers.sort_by(|a, b| b.0.total_cmp(&a.0));
        println!(
            "{section}: {} interval estimates, largest shift {:.3e} of the half-width ({}); {} other numbers changed, largest relative change {:.3e} ({})",
            intervals.len(),
            intervals.first().map_or(0.0, |x| x.0),
            intervals.first().map_or("-", |x| x.1.as_str()),
            numbers.len(),
            numbers.first().map_or(0.0, |x| x.0),
            numbers.first().map_or("-", |x| x.1.as_str()),
        );
    }
    for m in &out.mismatches {
        println!("differs: {m}");
    }
    let worst = out.intervals.iter().map(|x| x.0).fold(0.0, f64::max);
    println!("largest interval shift: {worst:.3e} of the half-width (rule: at most 1e-2)");
    if worst > 0.01 || !out.mismatches.is_empty() {
        std::process::exit(1);
    }
}
