//! The HTML report (issue 11) and the convergence section it draws (issue 12, part 3), on
//! cheap studies: a 16-base-sample arm study (224 simulations) and Ishigami.

use std::path::Path;
use std::sync::atomic::AtomicBool;

use flexsa::analysis::analyze_named;
use flexsa::analysis::convergence::{prefix, prefix_layout};
use flexsa::batch::Silent;
use flexsa::pipeline::{self, RunOptions, StoreTarget};
use flexsa::report::html::{self, FIGURE_IDS};
use flexsa::study::Study;
use serde_json::Value;

/// The quick study at `n` base samples, with 4 ratio bins (fewer designs than quick's 10 need).
fn arm_study(n: usize) -> Study {
    let path = format!("{}/studies/quick.json", env!("CARGO_MANIFEST_DIR"));
    let mut v: Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    v["name"] = Value::from(format!("quick-{n}"));
    v["sampling"]["base_samples"] = Value::from(n);
    v["report"]["ratio_bins"] = Value::from(4);
    Study::parse(&v.to_string()).unwrap()
}

fn ishigami(n: usize) -> Study {
    let path = format!("{}/studies/ishigami.json", env!("CARGO_MANIFEST_DIR"));
    let mut v: Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    v["sampling"]["base_samples"] = Value::from(n);
    Study::parse(&v.to_string()).unwrap()
}

/// Runs `study` with a store at `store` and returns the report as JSON.
fn run(study: &Study, store: Option<&Path>) -> Value {
    let stop = AtomicBool::new(false);
    let report = pipeline::run_with(
        study,
        &RunOptions {
            threads: Some(2),
            store: store.map(|p| StoreTarget {
                path: p.to_path_buf(),
                fresh: false,
            }),
            study_text: "",
            command_line: vec!["test".into()],
            observer: &Silent,
            stop: &stop,
        },
    )
    .expect("study runs");
    // As `flexsa html` sees it: the JSON text, parsed.
    serde_json::from_str(&report.to_json()).unwrap()
}

/// The text of element `id` up to the next `</figure>`.
fn figure<'a>(page: &'a str, id: &str) -> &'a str {
    let start = page
        .find(&format!("<figure id=\"{id}\""))
        .unwrap_or_else(|| panic!("no figure {id}"));
    let end = page[start..].find("</figure>").expect("closed figure") + start;
    &page[start..end]
}

/// Every src/href/url() value of the page.
fn references(page: &str) -> Vec<String> {
    let mut refs = Vec::new();
    for key in ["src=\"", "href=\"", "url("] {
        let mut rest = page;
        while let Some(i) = rest.find(key) {
            rest = &rest[i + key.len()..];
            let end = rest.find(['"', ')']).unwrap_or(rest.len());
            refs.push(rest[..end].to_string());
        }
    }
    refs
}

/// Truth: the list of figures and its "one file, no network" rule. With the store,
/// every figure of the arm study is drawn (an inline SVG, not a note); nothing is fetched
/// (no script, no link element, no src/href/url() to another place; the only "http" is SVG's
/// xmlns declaration); two renders of the same report, and a render from a re-serialised
/// report, are byte-identical.
#[test]
fn arm_page_has_every_figure_offline_and_deterministic() {
    let dir = tempfile::tempdir().unwrap();
    let store = dir.path().join("s.flexsa.sqlite");
    let report = run(&arm_study(16), Some(&store));
    let page = html::render_with_store(&report, Some(&store));
    for id in FIGURE_IDS {
        let f = figure(&page, id);
        assert!(
            f.contains("<svg"),
            "{id} has no SVG: {}",
            &f[..f.len().min(400)]
        );
        assert!(
            !f.contains("class=\"note\""),
            "{id} is a note: {}",
            &f[..f.len().min(400)]
        );
    }
    for o in ["ve", "md"] {
        for fig in 1..=6 {
            assert!(
                page.contains(&format!("id=\"fig-{fig}-{o}\"")),
                "fig-{fig}-{o}"
            );
        }
    }
    assert!(page.contains("id=\"findings\"") && page.contains("id=\"warnings\""));
    // The discretisation check: one row per output of the report's section, its values shown.
    let start = page
        .find("<section id=\"model-check\">")
        .expect("a model check section");
    let section = &page[start..start + page[start..].find("</section>").unwrap()];
    let outputs = report["model_check"]["outputs"].as_object().unwrap();
    assert_eq!(section.matches("<tr><td>").count(), outputs.len());
    let ve = 100.0 * outputs["ve"]["max_change"].as_f64().unwrap();
    assert!(
        section.contains(&format!("<tr><td>ve</td><td>{ve:.2} %</td>")),
        "{section}"
    );
    assert!(!page.contains("<script") && !page.contains("<link") && !page.contains("@import"));
    let refs = references(&page);
    assert!(
        refs.iter().all(|r| !r.contains("//") && !r.contains(':')),
        "external references: {refs:?}"
    );
    let without_xmlns = page.replace("xmlns=\"http://www.w3.org/2000/svg\"", "");
    assert!(!without_xmlns.contains("http://") && !without_xmlns.contains("https://"));
    // Figure 8 re-simulated three designs and names them.
    let f8 = figure(&page, "fig-8");
    for label in ["best (design", "median (design", "worst (design"] {
        assert!(f8.contains(label), "figure 8 lacks {label}");
    }
    // Figure 8's legend sits beside the traces, not over them (issue 31): each label's x lies
    // right of every point of every trace.
    let number_after = |text: &str, key: &str| -> Vec<f64> {
        text.match_indices(key)
            .filter_map(|(i, _)| {
                let rest = &text[i + key.len()..];
                rest[..rest.find('"')?].parse().ok()
            })
            .collect()
    };
    let trace_right = f8
        .match_indices("points=\"")
        .flat_map(|(i, _)| {
            let rest = &f8[i + 8..];
            rest[..rest.find('"').unwrap()]
                .split_whitespace()
                .filter_map(|p| p.split(',').next()?.parse::<f64>().ok())
                .collect::<Vec<_>>()
        })
        .fold(0.0, f64::max);
    assert!(trace_right > 0.0, "figure 8 has traces");
    let mut tick_font = 0.0;
    for label in ["best", "median", "worst"] {
        let at = f8
            .find(&format!(">\n{label}\n</text>"))
            .expect("a legend label");
        let tag = &f8[f8[..at].rfind("<text").unwrap()..at];
        let x = number_after(tag, " x=\"")[0];
        tick_font = number_after(tag, "font-size=\"")[0];
        assert!(
            x > trace_right,
            "{label} at x {x}, a trace reaches {trace_right}"
        );
    }
    // At a phone's width (the page's narrow-screen rule) the figures keep their drawn size and
    // scroll sideways, so the tick text (the legend's size) is drawn at its own size, at least
    // 10 px high, not scaled down to a 390 px screen's 43 % (about 4.5 px).
    let narrow = page
        .split("@media (max-width:600px){")
        .nth(1)
        .and_then(|r| r.split("}}").next())
        .expect("a narrow-screen rule");
    assert!(
        narrow.contains("figure svg{max-width:none") && narrow.contains(".panel{overflow-x:auto"),
        "{narrow}"
    );
    assert!(tick_font >= 10.0, "tick text {tick_font} px");
    // Deterministic: same report, same bytes; also from the report re-read from its text.
    assert_eq!(page, html::render_with_store(&report, Some(&store)));
    let reread: Value =
        serde_json::from_str(&serde_json::to_string_pretty(&report).unwrap()).unwrap();
    assert_eq!(page, html::render_with_store(&reread, Some(&store)));
}

/// Truth: without the store the per-design figures cannot be drawn; the page says so in their
/// place and still draws the report-only ones.
#[test]
fn page_without_store_replaces_per_design_figures_by_notes() {
    let report = run(&ishigami(64), None);
    let page = html::render_with_store(&report, None);
    for id in ["fig-4", "fig-7", "fig-8"] {
        let f = figure(&page, id);
        assert!(f.contains("class=\"note\"") && !f.contains("<svg"), "{id}");
    }
    assert!(figure(&page, "fig-4").contains("store"));
    for id in ["fig-1", "fig-2", "fig-3"] {
        assert!(figure(&page, id).contains("<svg"), "{id}");
    }
    // Ratio and trade-offs are the arm's: notes for Ishigami.
    assert!(figure(&page, "fig-5").contains("flexible-arm"));
    assert!(figure(&page, "fig-6").contains("flexible-arm"));
}

/// Truth: the Sobol design of N/2 base rows is the first half of the design of N (the
/// sequence's prefix), so the convergence entry at N/2 of a study must equal, bit for bit,
/// the main indices of the same study run at N/2; and every entry equals the study's own
/// analysis applied to the prefix of the outputs.
#[test]
fn convergence_entries_are_the_analysis_of_the_prefixes() {
    let full = run(&ishigami(256), None);
    let half = run(&ishigami(128), None);
    let levels = full["convergence"]["y"].as_array().unwrap();
    let sizes: Vec<u64> = levels
        .iter()
        .map(|l| l["base_samples"].as_u64().unwrap())
        .collect();
    assert_eq!(sizes, [32, 64, 128, 256]);
    let at_half = &levels[2];
    // (The last level is the full design's own indices, copied in by the pipeline: it is
    // checked below against an independent analysis, not against itself.)
    for key in ["first_order", "total_order", "second_order"] {
        assert_eq!(at_half[key], half["outputs"]["y"][key], "{key} at N/2");
    }
    assert_eq!(at_half["evaluations"], half["sampling"]["evaluations"]);

    // Direct analysis of each prefix with the study's options.
    let study = ishigami(256);
    let design = study.design().unwrap();
    let layout = design.layout();
    let y: Vec<f64> = (0..layout.evaluations())
        .map(|k| {
            let x = design.point(k);
            x[0].sin() + 7.0 * x[1].sin().powi(2) + 0.1 * x[2].powi(4) * x[0].sin()
        })
        .collect();
    let names = study.factor_names();
    for level in levels {
        let n = level["base_samples"].as_u64().unwrap() as usize;
        let ix = analyze_named(
            &prefix_layout(&layout, n),
            prefix(&layout, &y, n),
            &study.analysis,
            &names,
        )
        .unwrap();
        for (i, name) in names.iter().enumerate() {
            let got = level["total_order"][name]["value"].as_f64().unwrap();
            // The Ishigami formula here and the model's may round differently in the last bit.
            assert!(
                (got - ix.total_order[i].value).abs() < 1e-9,
                "ST {name} at {n}: {got} vs {}",
                ix.total_order[i].value
            );
            let got = level["first_order"][name]["value"].as_f64().unwrap();
            assert!(
                (got - ix.first_order[i].value).abs() < 1e-9,
                "S1 {name} at {n}"
            );
        }
        let widest = level["widest_half_width"].as_f64().unwrap();
        assert!(widest > 0.0);
    }
    // The intervals shrink with N (about 1/sqrt(2) per doubling; at least by 20 % over 8x).
    let w = |l: &Value| l["widest_half_width"].as_f64().unwrap();
    assert!(
        w(&levels[3]) < 0.8 * w(&levels[0]),
        "{} vs {}",
        w(&levels[3]),
        w(&levels[0])
    );
}

/// A study with an `optimize` section: the page leads its key findings with one sentence per
/// budget (the report's own `finding`), tabulates the answer, and draws the optimised designs on
/// the objective's trade-off panel (and only there). Truth: the report's `optimization` section.
#[test]
fn the_design_answer_is_in_the_findings_the_table_and_the_tradeoff_figure() {
    let path = format!("{}/studies/fixed-reach.json", env!("CARGO_MANIFEST_DIR"));
    let mut v: Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    v["sampling"]["base_samples"] = Value::from(16);
    v["report"]["ratio_bins"] = Value::from(4);
    v["optimize"]["mass_budgets"] = serde_json::json!(["0.6 kg", "0.75 kg"]);
    v["optimize"]["starts"] = Value::from(1);
    v["optimize"]["max_evaluations"] = Value::from(60);
    v["model"]["fixed"]["duration"] = Value::from("1 s");
    v["model"]["fixed"]["settle"] = Value::from("0.3 s");
    let report = run(&Study::parse(&v.to_string()).unwrap(), None);
    let page = html::render(&report, Err("no store".into()));
    let budgets = report["optimization"]["budgets"].as_array().unwrap();
    let findings =
        &page[page.find("id=\"findings\"").unwrap()..page.find("id=\"answer\"").unwrap()];
    let first_items: Vec<&str> = findings.split("<li>").skip(1).take(budgets.len()).collect();
    for (item, b) in first_items.iter().zip(budgets) {
        let finding = html::escape(b["finding"].as_str().unwrap());
        assert!(item.starts_with(&finding), "{item}");
    }
    let answer = &page[page.find("id=\"answer\"").unwrap()..];
    let answer = &answer[..answer.find("</section>").unwrap()];
    assert_eq!(answer.matches("<tr><td>&le; ").count(), budgets.len());
    let feasible = budgets.iter().filter(|b| b["feasible"] == true).count();
    let tradeoffs = figure(&page, "fig-6");
    let ve_panel = &tradeoffs[tradeoffs.find("id=\"fig-6-ve\"").unwrap()..];
    let ve_panel = &ve_panel[..ve_panel.find("</div>").unwrap()];
    let md_panel = &tradeoffs[tradeoffs.find("id=\"fig-6-md\"").unwrap()..];
    let legend = "optimised: one design per budget of optimize";
    assert_eq!(ve_panel.contains(legend), feasible > 0);
    assert!(!md_panel.contains(legend), "md is not the objective");
}
