//! The design answer: the report's `optimization` section as a table, one row per mass budget
//! (the recommended design, its mass with the payload's share, the objective and its gain over
//! the best sampled design, the requirements that bind, and each factor's tolerance).

use serde_json::Value;

use super::escape;
use super::plot;

/// A length in cm, a thickness in mm (the labels of the trade-off figure).
fn dimension(name: &str, v: f64) -> String {
    if name.starts_with('T') {
        format!("{name} {} mm", plot::num(v * 1e3, 3))
    } else {
        format!("{name} {} cm", plot::num(v * 1e2, 3))
    }
}

/// The section, or nothing when the report has no optimisation.
pub fn section(report: &Value) -> String {
    let Some(o) = report.get("optimization") else {
        return String::new();
    };
    let minimize = o["minimize"].as_str().unwrap_or("");
    let unit = o["unit"].as_str().unwrap_or("");
    let mut rows = String::new();
    for b in o["budgets"].as_array().into_iter().flatten() {
        let budget = b["mass_budget"]
            .as_f64()
            .map_or("free".into(), |m| format!("&le; {} kg", plot::num(m, 3)));
        let d = &b["design"];
        let dims: Vec<String> = d["dimensions"]
            .as_object()
            .into_iter()
            .flatten()
            .map(|(k, v)| dimension(k, v.as_f64().unwrap_or(f64::NAN)))
            .collect();
        let mass = d["mass"].as_f64().unwrap_or(f64::NAN);
        let share = d["payload_share"].as_f64().unwrap_or(f64::NAN);
        let value = d["outputs"][minimize].as_f64().unwrap_or(f64::NAN);
        let gain = b["improvement"]
            .as_f64()
            .map_or("&ndash;".into(), |g| format!("{:.0} %", 100.0 * g));
        let active: Vec<String> = b["requirements"]
            .as_array()
            .into_iter()
            .flatten()
            .filter(|r| r["active"] == true)
            .map(|r| escape(r["requirement"].as_str().unwrap_or("")))
            .collect();
        // As shares of each factor's value: 0 below 0.01 % (the bisection ends at 2^-20 of the
        // range, so a binding requirement shows as a few 1e-9).
        let moved = |t: &Value, key: &str| {
            let move_ = t[key].as_f64().unwrap_or(f64::NAN);
            let of = t["value"].as_f64().unwrap_or(f64::NAN).abs();
            let pct = 100.0 * move_ / of;
            if pct < 0.01 {
                "0".to_string()
            } else {
                format!("{} %", plot::num(pct, 2))
            }
        };
        let tolerances: Vec<String> = b["tolerances"]
            .as_array()
            .into_iter()
            .flatten()
            .map(|t| {
                format!(
                    "{} &minus;{} / +{}",
                    escape(t["factor"].as_str().unwrap_or("")),
                    moved(t, "down"),
                    moved(t, "up")
                )
            })
            .collect();
        rows.push_str(&format!(
            "<tr><td>{budget}</td><td>{}</td><td>{}</td><td>{} kg ({:.0} % payload)</td><td>{} {}</td><td>{gain}</td><td>{}</td><td>{}</td></tr>\n",
            if b["feasible"] == true { "yes" } else { "<strong>no</strong>: the closest" },
            escape(&dims.join(", ")),
            plot::num(mass, 3),
            100.0 * share,
            plot::num(value, 3),
            escape(unit),
            if active.is_empty() { "none".into() } else { active.join("; ") },
            tolerances.join("; "),
        ));
    }
    format!(
        "<section id=\"answer\">\n<h2>The design answer: least {m} per mass budget</h2>\n<table>\n<tr><th>mass budget</th><th>feasible</th><th>design</th><th>mass</th><th>{m}</th><th>below the best sampled</th><th>binding requirements</th><th>tolerance: how far each factor may move alone, as a share of its value, before {m} rises by the study's tolerance_rise, a requirement breaks or its range ends</th></tr>\n{rows}</table>\n</section>\n",
        m = escape(minimize)
    )
}
