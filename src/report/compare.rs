//! Several reports side by side (`flexsa compare`): indices, ratio findings, and the source
//! paper's three claims checked against each report.

use serde_json::Value;

/// A loaded report with the label it is shown under (its study name).
pub struct Labelled {
    pub label: String,
    pub report: Value,
}

/// Checks that `report` is a flexsa report (`run` or `analyze`): an object with `study.name`,
/// `study.definition`, `factors` (names), `sampling.evaluations`, `outputs` (an object) and
/// `run.engine_version`. The error names the first key that is missing or of the wrong kind.
pub fn check_report(report: &Value) -> Result<(), String> {
    /// A key, its value, the test it must pass and what it must be.
    type Check<'a> = (&'static str, &'a Value, fn(&Value) -> bool, &'static str);
    let checks: [Check; 6] = [
        (
            "study.name",
            &report["study"]["name"],
            Value::is_string,
            "a string",
        ),
        (
            "study.definition",
            &report["study"]["definition"],
            Value::is_object,
            "an object",
        ),
        (
            "factors",
            &report["factors"],
            |v| v.as_array().is_some_and(|a| a.iter().all(Value::is_string)),
            "a list of factor names",
        ),
        (
            "sampling.evaluations",
            &report["sampling"]["evaluations"],
            Value::is_u64,
            "a count",
        ),
        (
            "outputs",
            &report["outputs"],
            Value::is_object,
            "an object of outputs",
        ),
        (
            "run.engine_version",
            &report["run"]["engine_version"],
            Value::is_string,
            "a string",
        ),
    ];
    if !report.is_object() {
        return Err("it is not a JSON object".into());
    }
    for (key, value, ok, what) in checks {
        if value.is_null() {
            return Err(format!("it has no {key}"));
        }
        if !ok(value) {
            return Err(format!("{key} is {value}, not {what}"));
        }
    }
    Ok(())
}

/// Why the paper's claims cannot be judged on a report, if they cannot: they are about the
/// flexible arm and its link dimensions.
fn not_arm(report: &Value, factor: &str) -> Option<String> {
    let model = report["study"]["definition"]["model"]["type"]
        .as_str()
        .unwrap_or("unknown");
    if model != "flexible_arm" {
        return Some(format!(
            "not assessable (the model is {model}, not the flexible arm)"
        ));
    }
    let has = report["factors"]
        .as_array()
        .is_some_and(|f| f.iter().any(|n| n == factor));
    (!has).then(|| format!("not assessable (the study does not vary {factor})"))
}

fn fmt_estimate(v: &Value) -> String {
    match (
        v["value"].as_f64(),
        v["ci_low"].as_f64(),
        v["ci_high"].as_f64(),
    ) {
        (Some(x), Some(lo), Some(hi)) => format!("{x:.3} [{lo:.3}, {hi:.3}]"),
        _ => "-".into(),
    }
}

fn output_names(reports: &[Labelled]) -> Vec<String> {
    let mut names: Vec<String> = Vec::new();
    for r in reports {
        if let Some(map) = r.report["outputs"].as_object() {
            for k in map.keys() {
                if !names.contains(k) {
                    names.push(k.clone());
                }
            }
        }
    }
    names
}

fn factor_names(reports: &[Labelled]) -> Vec<String> {
    let mut names: Vec<String> = Vec::new();
    for r in reports {
        for f in r.report["factors"].as_array().into_iter().flatten() {
            if let Some(f) = f.as_str() {
                if !names.iter().any(|n| n == f) {
                    names.push(f.to_string());
                }
            }
        }
    }
    names
}

/// The factor with the largest first-order index, and whether its interval clears every other's.
fn top_first_order(out: &Value) -> Option<(String, bool)> {
    let map = out["first_order"].as_object()?;
    let (name, best) = map.iter().max_by(|a, b| {
        let x = a.1["value"].as_f64().unwrap_or(f64::NEG_INFINITY);
        let y = b.1["value"].as_f64().unwrap_or(f64::NEG_INFINITY);
        x.total_cmp(&y)
    })?;
    let low = best["ci_low"].as_f64()?;
    let clear = map
        .iter()
        .filter(|(n, _)| *n != name)
        .all(|(_, v)| v["ci_high"].as_f64().is_some_and(|h| h < low));
    Some((name.clone(), clear))
}

/// Claim 1: T2 has the largest first-order index for every output.
pub fn claim_t2_most_influential(report: &Value) -> String {
    if let Some(why) = not_arm(report, "T2") {
        return why;
    }
    let Some(outputs) = report["outputs"].as_object() else {
        return "no outputs".into();
    };
    let mut parts = Vec::new();
    let mut all = true;
    for (name, out) in outputs {
        match top_first_order(out) {
            Some((top, clear)) => {
                all &= top == "T2";
                let how = if clear {
                    "clearly"
                } else {
                    "within the intervals of others"
                };
                parts.push(format!("{name}: top is {top} ({how})"));
            }
            None => parts.push(format!("{name}: no first-order indices")),
        }
    }
    format!(
        "{} ({})",
        if all { "holds" } else { "does not hold" },
        parts.join("; ")
    )
}

/// Claim 2: VE falls as L2 grows (negative rank correlation of L2 with ve).
pub fn claim_ve_falls_with_l2(report: &Value) -> String {
    if let Some(why) = not_arm(report, "L2") {
        return why;
    }
    let out = &report["outputs"]["ve"];
    let (Some(rho), Some(n)) = (
        out["rank_correlation"]["L2"].as_f64(),
        report["sampling"]["base_samples"].as_u64(),
    ) else {
        return "not assessable (needs ve and factor L2)".into();
    };
    // Under independence a rank correlation over 2N independent rows has sd about 1/sqrt(2N).
    let threshold = 2.0 / ((2 * n) as f64).sqrt();
    let verdict = if rho < -threshold {
        "holds"
    } else if rho > threshold {
        "does not hold: VE grows with L2"
    } else {
        "not resolved: no clear trend"
    };
    format!("{verdict} (Spearman rho(L2, ve) = {rho:.3}, noise level {threshold:.3})")
}

/// Claim 3: an interior optimal R exists, per output.
pub fn claim_interior_optimum(report: &Value) -> String {
    if let Some(why) = not_arm(report, "T2") {
        return why;
    }
    let Some(outputs) = report["ratio"]["outputs"].as_object() else {
        return "not assessable (no ratio section)".into();
    };
    let parts: Vec<String> = outputs
        .iter()
        .map(|(name, a)| {
            let opt = &a["optimum_median"];
            let r = opt["r_cm2"]["value"].as_f64().unwrap_or(f64::NAN);
            let edge = opt["at_edge"].as_bool().unwrap_or(true);
            let interior = opt["interior"].as_bool().unwrap_or(false);
            // `interior` needs the trend to fall significantly below the optimum and rise
            // significantly above it; an argmin's own bootstrap interval is overconfident.
            let verdict = if edge {
                "no: minimum at the edge of the sampled range"
            } else if interior {
                "yes: significant fall below and rise above the optimum"
            } else {
                "not resolved: no significant rise on both sides of the minimum"
            };
            format!("{name}: {verdict} (median optimum R = {r:.3e} 1/cm^2)")
        })
        .collect();
    parts.join("; ")
}

/// A Markdown comparison of the reports.
pub fn markdown(reports: &[Labelled]) -> String {
    let mut s = String::new();
    let header: Vec<&str> = reports.iter().map(|r| r.label.as_str()).collect();
    s.push_str(&format!("| | {} |\n", header.join(" | ")));
    s.push_str(&format!("|---|{}\n", "---|".repeat(reports.len())));
    let row = |s: &mut String, label: &str, cell: &dyn Fn(&Value) -> String| {
        let cells: Vec<String> = reports.iter().map(|r| cell(&r.report)).collect();
        s.push_str(&format!("| {label} | {} |\n", cells.join(" | ")));
    };
    row(&mut s, "evaluations (failed)", &|r| {
        format!(
            "{} ({})",
            r["sampling"]["evaluations"], r["sampling"]["failed"]
        )
    });
    row(
        &mut s,
        "outside small deflection",
        &|r| match &r["flags"]["outside_small_deflection"] {
            Value::Null => "-".into(),
            v => v.to_string(),
        },
    );
    let factors = factor_names(reports);
    for out in output_names(reports) {
        row(&mut s, &format!("**{out}** scale"), &|r| {
            r["outputs"][&out]["scale"]
                .as_str()
                .unwrap_or("-")
                .to_string()
        });
        // Which method gave the indices below (reports before it was stated: Saltelli).
        row(&mut s, &format!("{out} method"), &|r| {
            let o = &r["outputs"][&out];
            match (o["method"].as_str(), o["estimator"].as_str()) {
                (Some("pce"), _) => format!(
                    "pce (degree {}, {} terms, leave-one-out {})",
                    o["expansion"]["degree"],
                    o["expansion"]["terms"],
                    o["expansion"]["loo_error"]
                        .as_f64()
                        .map_or("-".into(), |x| format!("{x:.2e}"))
                ),
                (_, Some(e)) => format!("saltelli ({e})"),
                _ if o.is_null() => "-".into(),
                _ => "saltelli".into(),
            }
        });
        for kind in ["first_order", "total_order"] {
            let tag = if kind == "first_order" { "S1" } else { "ST" };
            for f in &factors {
                row(&mut s, &format!("{out} {tag} {f}"), &|r| {
                    fmt_estimate(&r["outputs"][&out][kind][f])
                });
            }
        }
        row(&mut s, &format!("{out} sum S1"), &|r| {
            r["outputs"][&out]["checks"]["sum_first_order"]
                .as_f64()
                .map_or("-".into(), |x| format!("{x:.3}"))
        });
        row(&mut s, &format!("{out} sum S2"), &|r| {
            r["outputs"][&out]["checks"]["sum_second_order"]
                .as_f64()
                .map_or("-".into(), |x| format!("{x:.3}"))
        });
        row(&mut s, &format!("{out} median-optimal R (1/cm^2)"), &|r| {
            let o = &r["ratio"]["outputs"][&out]["optimum_median"];
            let r = &o["r_cm2"];
            match (
                r["value"].as_f64(),
                r["ci_low"].as_f64(),
                r["ci_high"].as_f64(),
            ) {
                (Some(x), Some(lo), Some(hi)) => format!(
                    "{x:.3e} [{lo:.3e}, {hi:.3e}]{}",
                    if o["at_edge"].as_bool().unwrap_or(false) {
                        " (edge)"
                    } else {
                        ""
                    }
                ),
                _ => "-".into(),
            }
        });
        row(&mut s, &format!("{out} Spearman(R)"), &|r| {
            fmt_estimate(&r["ratio"]["outputs"][&out]["spearman"])
        });
        row(&mut s, &format!("{out} share explained by R"), &|r| {
            fmt_estimate(&r["ratio"]["outputs"][&out]["explained_share"])
        });
    }
    s.push_str("\nThe source paper's claims:\n\n");
    for r in reports {
        s.push_str(&format!("- {}:\n", r.label));
        s.push_str(&format!(
            "  1. T2 is the most influential first-order factor for both outputs: {}\n",
            claim_t2_most_influential(&r.report)
        ));
        s.push_str(&format!(
            "  2. VE falls as L2 grows: {}\n",
            claim_ve_falls_with_l2(&r.report)
        ));
        s.push_str(&format!(
            "  3. An interior optimal R exists: {}\n",
            claim_interior_optimum(&r.report)
        ));
    }
    s
}
