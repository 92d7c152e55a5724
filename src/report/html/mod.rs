//! The HTML report: one self-contained file (inline SVG drawn with plotters' SVG backend,
//! inline CSS, no script, no external URL) with the study's header, its key findings in
//! sentences, its warnings and eight figures, each with a caption that says how to read it.
//!
//! The page is a function of the JSON report (and, for the per-design figures, of the store
//! that holds its evaluations): the same report gives the same bytes. Figures 1-3, 5 and 6
//! come from the report alone; 4 (each output against each factor), 7 (where the model holds)
//! and 8 (time histories, simulated again for the page) need every design, so they come from
//! the store ([`Designs`]); without one, each is replaced by a note saying so.
//!
//! Figure ids: `fig-1` to `fig-8` (one `<figure>` each, always present, a note where the
//! figure does not apply), with one panel per output inside (`fig-1-ve`, ...).

mod answer;
mod convergence;
mod designs;
mod history;
mod indices;
mod plot;
mod ratio;
mod scatter;
mod tradeoffs;
mod validity;

pub use designs::Designs;

use serde_json::Value;

/// Ids of the figures every page has, in order.
pub const FIGURE_IDS: [&str; 8] = [
    "fig-1", "fig-2", "fig-3", "fig-4", "fig-5", "fig-6", "fig-7", "fig-8",
];

/// One figure: its title, its panels (SVG or notes) and its caption (HTML, escaped).
pub(crate) struct Figure {
    pub title: String,
    pub body: String,
    pub caption: String,
}

impl Figure {
    /// A figure replaced by a note (it does not apply, or needs what is missing).
    pub fn note(title: &str, why: &str) -> Figure {
        Figure {
            title: title.into(),
            body: format!("<p class=\"note\">{}</p>", escape(why)),
            caption: String::new(),
        }
    }
}

/// A report's outputs and their scales, as the figures use them.
pub(crate) struct Output<'a> {
    pub name: &'a str,
    pub unit: &'a str,
    pub scale: &'a str,
    pub section: &'a Value,
}

impl Output<'_> {
    /// The axis label of the output on its scale.
    pub fn axis(&self) -> String {
        plot::output_axis(self.name, self.unit, self.scale)
    }
}

pub(crate) fn outputs(report: &Value) -> Vec<Output<'_>> {
    report["outputs"]
        .as_object()
        .map(|m| {
            m.iter()
                .map(|(name, section)| Output {
                    name,
                    unit: section["unit"].as_str().unwrap_or(""),
                    scale: section["scale"].as_str().unwrap_or("linear"),
                    section,
                })
                .collect()
        })
        .unwrap_or_default()
}

pub(crate) fn factor_names(report: &Value) -> Vec<String> {
    report["factors"]
        .as_array()
        .map(|a| {
            a.iter()
                .filter_map(|v| v.as_str().map(str::to_string))
                .collect()
        })
        .unwrap_or_default()
}

/// Escapes text for HTML content and attribute values.
pub fn escape(text: &str) -> String {
    let mut s = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => s.push_str("&amp;"),
            '<' => s.push_str("&lt;"),
            '>' => s.push_str("&gt;"),
            '"' => s.push_str("&quot;"),
            '\'' => s.push_str("&#39;"),
            _ => s.push(c),
        }
    }
    s
}

/// Makes the HTML page of `report`. `designs` is the store's data, or why there is none (the
/// per-design figures then say so).
pub fn render(report: &Value, designs: Result<&Designs, String>) -> String {
    let name = report
        .pointer("/study/name")
        .and_then(Value::as_str)
        .unwrap_or("study");
    let figures = [
        indices::first_total(report),
        indices::second_order(report),
        convergence::figure(report),
        scatter::figure(report, designs.clone()),
        ratio::figure(report),
        tradeoffs::figure(report, designs.clone().ok()),
        validity::figure(designs.clone()),
        history::figure(report, designs),
    ];
    let mut page = String::with_capacity(1 << 20);
    page.push_str("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n");
    page.push_str("<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n");
    page.push_str(&format!(
        "<title>flexsa report: {}</title>\n<style>\n{CSS}</style>\n</head>\n<body>\n<main>\n",
        escape(name)
    ));
    page.push_str(&header(report));
    page.push_str(&findings(report));
    page.push_str(&answer::section(report));
    page.push_str(&warnings(report));
    page.push_str(&model_check(report));
    for (i, (id, f)) in FIGURE_IDS.iter().zip(&figures).enumerate() {
        page.push_str(&format!(
            "<figure id=\"{id}\">\n<h2>Figure {}. {}</h2>\n{}\n",
            i + 1,
            escape(&f.title),
            f.body
        ));
        if !f.caption.is_empty() {
            page.push_str(&format!("<figcaption>{}</figcaption>\n", f.caption));
        }
        page.push_str("</figure>\n");
    }
    page.push_str(&footer(report));
    page.push_str("</main>\n</body>\n</html>\n");
    page
}

const CSS: &str = "body{margin:0;font-family:system-ui,-apple-system,'Segoe UI',Roboto,sans-serif;color:#222;background:#fff;line-height:1.45}
main{max-width:960px;margin:0 auto;padding:16px}
h1{font-size:1.6em;margin:0.2em 0}
h2{font-size:1.15em;margin:0.3em 0}
header p,footer p{margin:0.3em 0}
dl.facts{display:grid;grid-template-columns:max-content 1fr;gap:2px 12px;margin:0.5em 0}
dl.facts dt{font-weight:600}
dl.facts dd{margin:0}
section{margin:1em 0}
ul{padding-left:1.3em}
.warnings{background:#fff6e0;border-left:4px solid #e0a000;padding:6px 12px 6px 30px}
figure{margin:1.5em 0;padding:0;break-inside:avoid;page-break-inside:avoid}
figure svg{display:block;max-width:100%;height:auto}
.panel{margin:0.4em 0}
.panel h3{font-size:1em;margin:0.4em 0 0.1em}
figcaption{font-size:0.92em;color:#444;margin-top:0.3em}
.note{background:#f2f2f2;border-left:4px solid #999;padding:6px 12px}
table{border-collapse:collapse;font-size:0.9em}
td,th{border:1px solid #ccc;padding:2px 6px;text-align:right}
th:first-child,td:first-child{text-align:left}
footer{font-size:0.85em;color:#555;border-top:1px solid #ddd;margin-top:2em;padding-top:0.5em}
@media (max-width:600px){main{padding:8px}h1{font-size:1.3em}dl.facts{grid-template-columns:1fr}.panel{overflow-x:auto}figure svg{max-width:none}}
@media print{main{max-width:none}a{color:inherit;text-decoration:none}}
";

fn header(report: &Value) -> String {
    let s = |p: &str| report.pointer(p).cloned().unwrap_or(Value::Null);
    let text = |v: Value| match v {
        Value::String(s) => s,
        Value::Null => "n/a".into(),
        v => v.to_string(),
    };
    let def = &report["study"]["definition"];
    let model = def
        .pointer("/model/type")
        .and_then(Value::as_str)
        .unwrap_or("model");
    let mut h = format!(
        "<header>\n<h1>Sensitivity of {} (study \"{}\")</h1>\n",
        escape(&model.replace('_', " ")),
        escape(&text(s("/study/name")))
    );
    if let Some(d) = def["description"].as_str() {
        h.push_str(&format!("<p>{}</p>\n", escape(d)));
    }
    let factors: Vec<String> = def["factors"]
        .as_array()
        .map(|fs| {
            fs.iter()
                .map(|f| {
                    let unit = f["unit"].as_str().unwrap_or("");
                    match (f["min"].as_f64(), f["max"].as_f64()) {
                        (Some(lo), Some(hi)) => format!(
                            "{} {} to {} {}",
                            f["name"].as_str().unwrap_or("?"),
                            plot::num(lo, 3),
                            plot::num(hi, 3),
                            unit
                        ),
                        _ => format!(
                            "{} ({})",
                            f["name"].as_str().unwrap_or("?"),
                            f["distribution"].as_str().unwrap_or("?")
                        ),
                    }
                })
                .collect()
        })
        .unwrap_or_default();
    let outputs: Vec<String> = outputs(report)
        .iter()
        .map(|o| format!("{} ({}, {} scale)", o.name, o.unit, o.scale))
        .collect();
    let analysis = def["analysis"]
        .as_object()
        .map(|m| {
            m.iter()
                .map(|(k, v)| format!("{k} {}", text(v.clone())))
                .collect::<Vec<_>>()
                .join(", ")
        })
        .unwrap_or_default();
    let scrambled = if s("/sampling/scramble") == Value::Bool(true) {
        " (scrambled)"
    } else {
        ""
    };
    // The method that gave the indices, as each output section states it.
    let expansions: Vec<String> = self::outputs(report)
        .iter()
        .filter_map(|o| {
            let e = report["outputs"][o.name].get("expansion")?;
            let check = match report["outputs"][o.name].pointer("/check/agrees") {
                Some(Value::Bool(true)) => "; its Saltelli check agrees",
                Some(_) => "; its Saltelli check DISAGREES (see the warnings)",
                None => "",
            };
            Some(format!(
                "{}: degree {}, {} of {} terms, leave-one-out error {}{check}",
                o.name,
                text(e["degree"].clone()),
                text(e["terms"].clone()),
                text(e["candidates"].clone()),
                plot::num(e["loo_error"].as_f64().unwrap_or(f64::NAN), 2)
            ))
        })
        .collect();
    let (design, analysis) = if expansions.is_empty() {
        (
            format!(
                "Saltelli, N = {} base samples, {} evaluations ({} failed), {} sampler{scrambled}, seed {}, second order {}",
                text(s("/sampling/base_samples")),
                text(s("/sampling/evaluations")),
                text(s("/sampling/failed")),
                text(s("/sampling/sampler")),
                text(s("/sampling/seed")),
                if s("/sampling/second_order") == Value::Bool(true) { "on" } else { "off" },
            ),
            analysis,
        )
    } else {
        (
            format!(
                "{} runs of the Sobol sequence{scrambled}, seed {}, {} evaluations in all with the check ({} failed)",
                text(s("/sampling/base_samples")),
                text(s("/sampling/seed")),
                text(s("/sampling/evaluations")),
                text(s("/sampling/failed")),
            ),
            format!(
                "polynomial chaos expansion (LARS, corrected leave-one-out; max degree {}, q-norm {}, {} bootstrap resamples, confidence {}; the check: {} base rows, estimator {}, {} resamples): {}",
                text(s("/study/definition/analysis/pce/max_degree")),
                text(s("/study/definition/analysis/pce/q_norm")),
                text(s("/study/definition/analysis/pce/bootstrap")),
                text(s("/study/definition/analysis/confidence")),
                text(s("/study/definition/analysis/pce/check_base_samples")),
                text(s("/study/definition/analysis/estimator")),
                text(s("/study/definition/analysis/bootstrap")),
                expansions.join("; ")
            ),
        )
    };
    let rows = [
        ("Factors", factors.join("; ")),
        ("Outputs", outputs.join("; ")),
        ("Design", design),
        ("Analysis", analysis),
        (
            "Made",
            format!(
                "{} by flexsa {} (model version {}), study fingerprint {}",
                text(s("/provenance/timestamp")),
                text(s("/provenance/engine_version")),
                text(s("/provenance/model_version")),
                text(s("/provenance/fingerprint"))
                    .chars()
                    .take(12)
                    .collect::<String>()
            ),
        ),
    ];
    h.push_str("<dl class=\"facts\">\n");
    for (k, v) in rows {
        h.push_str(&format!("<dt>{k}</dt><dd>{}</dd>\n", escape(&v)));
    }
    h.push_str("</dl>\n</header>\n");
    h
}

/// Total-order index below which a resolved effect is reported as too small to matter (1 % of
/// the output's variance).
const SMALL_EFFECT: f64 = 0.01;

/// Key findings in sentences, from the report's indices and summaries.
fn findings(report: &Value) -> String {
    let names = factor_names(report);
    // The design to build first: one sentence per mass budget of the optimize section.
    let mut items: Vec<String> = report
        .pointer("/optimization/budgets")
        .and_then(Value::as_array)
        .into_iter()
        .flatten()
        .filter_map(|b| b["finding"].as_str())
        .map(escape)
        .collect();
    for o in outputs(report) {
        let st = plot::estimates(o.section.get("total_order"), &names);
        let s1 = plot::estimates(o.section.get("first_order"), &names);
        let mut order: Vec<usize> = (0..names.len()).filter(|i| st[*i].is_some()).collect();
        order.sort_by(|a, b| {
            st[*b]
                .map(|e| e.value)
                .unwrap_or(0.0)
                .total_cmp(&st[*a].map(|e| e.value).unwrap_or(0.0))
        });
        let ranked: Vec<String> = order
            .iter()
            .take(3)
            .map(|&i| {
                let e = st[i].expect("filtered");
                format!(
                    "{} (ST {} [{}, {}])",
                    names[i],
                    plot::num(e.value, 2),
                    plot::num(e.low, 2),
                    plot::num(e.high, 2)
                )
            })
            .collect();
        // Two different statements: an interval that reaches 0 cannot tell the effect from none
        // at this N; an interval above 0 with ST below 1 % is a resolved effect too small to
        // matter for design.
        let pick = |test: fn(&plot::Est) -> bool| -> Vec<&str> {
            order
                .iter()
                .filter(|&&i| st[i].as_ref().is_some_and(test))
                .map(|&i| names[i].as_str())
                .collect()
        };
        let unresolved = pick(|e| e.low <= 0.0);
        let small = pick(|e| e.low > 0.0 && e.value < SMALL_EFFECT);
        let sum_s1: f64 = s1.iter().flatten().map(|e| e.value).sum();
        let mut text = format!(
            "{} ({} scale): the largest total effects are {}; first-order effects add up to {:.0} % of the variance, so interactions carry about {:.0} %.",
            o.name,
            o.scale,
            ranked.join(", "),
            100.0 * sum_s1,
            (100.0 * (1.0 - sum_s1)).max(0.0)
        );
        if !unresolved.is_empty() {
            text.push_str(&format!(
                " Not distinguishable from no effect at this N (the ST interval reaches 0): {}.",
                unresolved.join(", ")
            ));
        }
        if !small.is_empty() {
            text.push_str(&format!(
                " Resolved but below {:.0} % of the variance (ST < {SMALL_EFFECT}, interval above 0): {}.",
                100.0 * SMALL_EFFECT,
                small.join(", ")
            ));
        }
        items.push(escape(&text));
        if let Some(summary) = report
            .pointer(&format!("/ratio/outputs/{}/summary", o.name))
            .and_then(Value::as_str)
        {
            items.push(escape(summary));
        }
        if let Some(c) = convergence::sentence(report, o.name) {
            items.push(escape(&c));
        }
    }
    if let (Some(count), Some(frac)) = (
        report
            .pointer("/flags/outside_small_deflection")
            .and_then(Value::as_u64),
        report.pointer("/flags/fraction").and_then(Value::as_f64),
    ) {
        items.push(escape(&format!(
            "{count} of the designs ({:.0} %) deflect more than 5 % of L1 + L2, outside small-deflection theory (figure 7).",
            100.0 * frac
        )));
    }
    if let Some(count) = report
        .pointer("/flags/above_yield/count")
        .and_then(Value::as_u64)
    {
        items.push(escape(&format!(
            "{count} design{} exceed{} the yield strength at a link root (figure 7).",
            if count == 1 { "" } else { "s" },
            if count == 1 { "s" } else { "" }
        )));
    }
    let mut s = String::from("<section id=\"findings\">\n<h2>Key findings</h2>\n<ul>\n");
    for i in items {
        s.push_str(&format!("<li>{i}</li>\n"));
    }
    s.push_str("</ul>\n</section>\n");
    s
}

fn warnings(report: &Value) -> String {
    let mut list: Vec<String> = Vec::new();
    let strings = |v: Option<&Value>| -> Vec<String> {
        v.and_then(Value::as_array)
            .map(|a| {
                a.iter()
                    .filter_map(|w| w.as_str().map(str::to_string))
                    .collect()
            })
            .unwrap_or_default()
    };
    list.extend(strings(report.pointer("/sampling/warnings")));
    list.extend(strings(report.pointer("/model_check/warnings")));
    for o in outputs(report) {
        list.extend(
            strings(o.section.pointer("/checks/warnings"))
                .into_iter()
                .map(|w| format!("{}: {w}", o.name)),
        );
    }
    if let Some(n) = report.pointer("/failures/count").and_then(Value::as_u64) {
        if n > 0 {
            list.push(format!(
                "{n} designs failed to simulate; their base rows are left out of the indices (see the JSON report's failures)."
            ));
        }
    }
    let mut s = String::from("<section id=\"warnings\">\n<h2>Warnings</h2>\n");
    if list.is_empty() {
        s.push_str("<p>None.</p>\n");
    } else {
        s.push_str("<ul class=\"warnings\">\n");
        for w in list {
            s.push_str(&format!("<li>{}</li>\n", escape(&w)));
        }
        s.push_str("</ul>\n");
    }
    s.push_str("</section>\n");
    s
}

/// The discretisation check (`model_check`): one row per output; nothing without the section.
fn model_check(report: &Value) -> String {
    let Some(check) = report.get("model_check") else {
        return String::new();
    };
    let setting = |key: &str| {
        check
            .pointer(&format!("/settings/{key}"))
            .cloned()
            .unwrap_or(Value::Null)
    };
    let mut s = format!(
        "<section id=\"model-check\">\n<h2>Discretisation check</h2>\n<p>{} of the study's designs (a fixed seeded subsample; {} compared) were simulated again with {} shape functions per link at rtol {}. Relative change of each output against the study's own run (the study warns above {} %):</p>\n<table>\n<tr><th>output</th><th>largest change</th><th>median change</th></tr>\n",
        setting("designs"),
        check.get("compared").cloned().unwrap_or(Value::Null),
        setting("modes"),
        setting("rtol"),
        setting("threshold").as_f64().map_or(f64::NAN, |t| 100.0 * t)
    );
    if let Some(outputs) = check.get("outputs").and_then(Value::as_object) {
        for (name, v) in outputs {
            let percent = |key: &str| {
                v.get(key)
                    .and_then(Value::as_f64)
                    .map_or(f64::NAN, |x| 100.0 * x)
            };
            s.push_str(&format!(
                "<tr><td>{}</td><td>{:.2} %</td><td>{:.2} %</td></tr>\n",
                escape(name),
                percent("max_change"),
                percent("median_change")
            ));
        }
    }
    s.push_str("</table>\n</section>\n");
    s
}

fn footer(report: &Value) -> String {
    let cmd = report
        .pointer("/provenance/command_line")
        .and_then(Value::as_array)
        .map(|a| {
            a.iter()
                .filter_map(Value::as_str)
                .collect::<Vec<_>>()
                .join(" ")
        })
        .unwrap_or_default();
    format!(
        "<footer>\n<p>Made by <code>{}</code>. The JSON report beside this page holds every number drawn here.</p>\n</footer>\n",
        escape(&cmd)
    )
}

/// The page of `report` with the per-design figures from the store at `store` (or, without
/// one, notes saying what is missing).
pub fn render_with_store(report: &Value, store: Option<&std::path::Path>) -> String {
    match store {
        Some(path) => match Designs::load(report, path) {
            Ok(d) => render(report, Ok(&d)),
            Err(why) => render(
                report,
                Err(format!(
                    "the store {} cannot be used ({why})",
                    path.display()
                )),
            ),
        },
        None => render(
            report,
            Err(
                "no store was given (the run kept none, or flexsa html was called without --store)"
                    .into(),
            ),
        ),
    }
}

/// The default HTML path of a report: `x.report.json` -> `x.report.html` (beside it).
pub fn default_path(report: &std::path::Path) -> std::path::PathBuf {
    report.with_extension("html")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Truth: the intervals themselves. A factor whose ST interval reaches 0 is called not
    /// distinguishable from no effect; one whose interval lies above 0 with ST below 1 % is
    /// called resolved but small, never "no effect"; a large one is neither.
    #[test]
    fn findings_tell_unresolved_effects_from_small_ones() {
        let est = |value: f64, low: f64, high: f64| serde_json::json!({"value": value, "ci_low": low, "ci_high": high, "half_width": (high - low) / 2.0});
        let report = serde_json::json!({
            "factors": ["big", "small", "unresolved"],
            "outputs": {"y": {
                "scale": "linear",
                "first_order": {"big": est(0.9, 0.85, 0.95), "small": est(0.004, 0.002, 0.006), "unresolved": est(0.001, -0.002, 0.004)},
                "total_order": {"big": est(0.95, 0.9, 1.0), "small": est(0.005, 0.003, 0.007), "unresolved": est(0.002, -0.001, 0.005)},
            }},
        });
        let text = findings(&report);
        let sentence = |start: &str| {
            let i = text
                .find(start)
                .unwrap_or_else(|| panic!("no {start:?} in {text}"));
            let rest = &text[i..];
            rest[..rest.find(". ").or_else(|| rest.find(".<")).unwrap()].to_string()
        };
        let unresolved = sentence("Not distinguishable from no effect");
        let small = sentence("Resolved but below 1 %");
        assert!(
            unresolved.contains("unresolved") && !unresolved.contains("small"),
            "{text}"
        );
        assert!(
            small.contains("small") && !small.contains("unresolved"),
            "{text}"
        );
        assert!(
            !unresolved.contains("big") && !small.contains("big"),
            "{text}"
        );
    }
}
