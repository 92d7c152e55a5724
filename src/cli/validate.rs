//! `flexsa validate`: every up-front check of `run`, and the plan it would follow.

use super::plan::RunPlan;
use flexsa::pipeline::{self, RunError, StoreState};

use super::exit::Failure;
use super::print;
use super::run::targets;

pub fn cmd_validate(plan: &RunPlan) -> Result<(), Failure> {
    let study = &plan.study;
    pipeline::preflight(study, plan.threads, &targets(plan), None, true)?;
    let design = study.design().map_err(RunError::from)?;
    let mut s = String::new();
    let mut line = |text: String| {
        s.push_str(&text);
        s.push('\n');
    };
    line(format!("study \"{}\" is valid", study.name));
    line(format!("factors ({}):", study.factors.len()));
    for f in &study.factors {
        line(format!(
            "  {:<14} -> {:<14} {} ({})",
            f.name,
            f.field.as_deref().unwrap_or("(variable)"),
            f.distribution,
            f.unit
        ));
    }
    for (name, value) in &study.derived.constants {
        line(format!("  constant {name} = {value}"));
    }
    for f in &study.derived.fields {
        line(format!("  derived {} = {}", f.field, f.expression));
    }
    let outputs: Vec<String> = study
        .outputs
        .iter()
        .map(|o| format!("{} ({:?})", o.name, o.scale).to_lowercase())
        .collect();
    line(format!("outputs: {}", outputs.join(", ")));
    if let Some(spec) = &study.optimize {
        let problems = flexsa::optimization::pose(study, spec).map_err(RunError::from)?;
        let budgets: Vec<String> = spec
            .mass_budgets
            .iter()
            .map(|b| format!("{b} kg"))
            .collect();
        let requirements: Vec<String> = problems[0]
            .requirements()
            .filter(|r| r.output != "mass")
            .map(|r| r.describe())
            .collect();
        line(format!(
            "optimize: minimise {} {}; requirements: {}; {} starts, at most {} simulations per budget",
            spec.minimize,
            if budgets.is_empty() {
                "with the mass free".to_string()
            } else {
                format!(
                    "within each mass budget ({}; the lightest design of the box is {:.4} kg)",
                    budgets.join(", "),
                    problems[0].lightest()
                )
            },
            if requirements.is_empty() { "none".into() } else { requirements.join(", ") },
            spec.starts,
            spec.max_evaluations
        ));
    }
    let layout = design.layout();
    line(format!(
        "sampling: {} base samples, second order {}, {} evaluations",
        layout.base_samples,
        if layout.second_order { "on" } else { "off" },
        layout.evaluations()
    ));
    let workers = pipeline::workers(plan.threads);
    let memory = pipeline::memory_estimate(study, Some(workers));
    line(format!(
        "memory: about {:.1} MB on {workers} thread{} ({} bytes per evaluation)",
        memory.bytes / 1e6,
        if workers == 1 { "" } else { "s" },
        memory.per_evaluation
    ));
    line(format!("report: {}", plan.report.display()));
    let mut reused = 0;
    match &plan.store {
        None => line("store: none (--no-store)".into()),
        Some(path) => {
            let state = pipeline::inspect_store(study, &design, path, plan.fresh)?;
            if let StoreState::Matching {
                usable, damaged, ..
            } = &state
            {
                reused = *usable;
                if !damaged.is_empty() {
                    line(format!(
                        "warning: {} of the store's evaluations are damaged (checksum mismatch: {}); a run computes them again",
                        damaged.len(),
                        flexsa::store::DamagedRow::list(damaged)
                    ));
                }
            }
            line(match state {
                StoreState::New if path.exists() => format!(
                    "store: {} (--fresh: its evaluations will be discarded)",
                    path.display()
                ),
                StoreState::New => format!("store: {} (new)", path.display()),
                StoreState::Matching { stored, usable, .. } => format!(
                    "store: {} ({stored} evaluations stored; a run reuses {usable} and computes {})",
                    path.display(),
                    layout.evaluations() - usable
                ),
            });
        }
    }
    for w in design.warnings() {
        line(format!("warning: {w}"));
    }
    if let Some(check) = flexsa::study::tolerance::check(study) {
        let warning = if check.holds() { "" } else { "warning: " };
        line(format!("{warning}{}", check.describe()));
    }
    if let Some(check) = pipeline::model_check_before_run(study, plan.threads)? {
        for l in check.describe() {
            line(l);
        }
    }
    let t = pipeline::estimate_time(study, &design, reused, plan.threads)?;
    line(format!(
        "estimated time: {:.1} s on {} threads for the {} evaluations to compute ({:.3} ms per evaluation over {} trials)",
        t.total_s,
        t.workers,
        t.to_compute,
        t.per_evaluation_s * 1e3,
        t.trials
    ));
    print(&s)
}
