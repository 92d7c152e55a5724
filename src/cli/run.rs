//! `flexsa run`: a whole study (or one shard), its report and its HTML page.

use std::path::Path;
use std::sync::atomic::Ordering;

use super::plan::RunPlan;
use flexsa::batch::{Observer, ProgressBarObserver, Silent};
use flexsa::files::{check_writable, write_string_atomic, FileLock};
use flexsa::interrupt;
use flexsa::pipeline::{self, RunError, RunOptions, StoreTarget, Target};
use flexsa::report::html;
use flexsa::shard::run_shard;

use super::exit::{invalid, runtime, Failure};
use super::note;

/// The files a run writes, for the up-front checks.
pub fn targets(plan: &RunPlan) -> Vec<Target<'_>> {
    let mut t = Vec::new();
    if plan.shard.is_none() {
        t.push(Target {
            path: &plan.report,
            option: plan.report_option,
            in_place: false,
        });
    }
    if let Some(store) = &plan.store {
        t.push(Target {
            path: store,
            option: plan.store_option,
            in_place: true,
        });
    }
    t
}

pub fn cmd_run(plan: &RunPlan, html_path: Option<&Path>) -> Result<(), Failure> {
    let study = &plan.study;
    let analyses = plan.shard.is_none();
    pipeline::preflight(study, plan.threads, &targets(plan), None, analyses)?;
    if let Some(p) = html_path {
        check_writable(p, "--html", false).map_err(|e| invalid(e.to_string()))?;
    }
    // One run per store and per report at a time (held until the process ends).
    let _store_lock = plan.store.as_deref().map(FileLock::acquire).transpose()?;
    let _report_lock = match plan.shard {
        None => Some(FileLock::acquire(&plan.report)?),
        Some(_) => None,
    };
    interrupt::install(
        "stopping after the simulations in progress; every finished evaluation is kept in the store",
    );
    let bar;
    let observer: &dyn Observer = if plan.quiet {
        &Silent
    } else {
        bar = ProgressBarObserver::new(&study.name);
        &bar
    };
    let part = match plan.shard {
        Some(s) => format!(
            "shard {s}, {} of its ",
            s.base_rows(study.sampling.base_samples).len() * study.evaluations()
                / study.sampling.base_samples
        ),
        None => String::new(),
    };
    note(&format!(
        "study \"{}\": {} factors, {part}{} evaluations; store: {}",
        study.name,
        study.factors.len(),
        study.evaluations(),
        plan.store
            .as_ref()
            .map_or("none (--no-store)".into(), |p| p.display().to_string())
    ));
    let opts = RunOptions {
        threads: plan.threads,
        store: plan.store.as_ref().map(|path| StoreTarget {
            path: path.clone(),
            fresh: plan.fresh,
        }),
        study_text: &plan.study_text,
        command_line: plan.command_line.clone(),
        observer,
        stop: &interrupt::STOP,
    };
    let interrupted = |e: RunError| -> Failure {
        match e {
            RunError::Interrupted { .. } if plan.store.is_some() => Failure {
                code: e.exit_code() as u8,
                message: format!("{e}; to resume, run: {}", plan.resume_command()),
            },
            e => e.into(),
        }
    };
    if let Some(shard) = plan.shard {
        let o = run_shard(study, shard, &opts).map_err(interrupted)?;
        if o.damaged_recomputed > 0 {
            note(&format!(
                "warning: {} stored evaluations were damaged (checksum mismatch) and were computed again",
                o.damaged_recomputed
            ));
        }
        note(&format!(
            "shard {} (base rows {} to {}): {} evaluations ({} computed, {} reused from the store, {} failed) in {:.1} s on {} threads; store: {}; when every shard is done, merge them with: flexsa merge -o MERGED.sqlite SHARD.sqlite...",
            o.shard,
            o.base_rows.start,
            o.base_rows.end - 1,
            o.designs,
            o.computed,
            o.reused,
            o.failed,
            o.wall_s,
            o.threads,
            o.store
        ));
        return Ok(());
    }
    let report = flexsa::sequential::run(study, &opts).map_err(interrupted)?;
    if interrupt::STOP.load(Ordering::SeqCst) {
        // A signal after the analysis: the report is complete, write it and say so.
        note("the signal came after the analysis; writing the report");
    }
    write_string_atomic(&plan.report, &report.to_json()).map_err(|e| {
        runtime(format!(
            "cannot write the report {}: {e}; any previous file there is unchanged{}",
            plan.report.display(),
            if plan.store.is_some() {
                "; every evaluation is in the store: rerun to write the report without recomputing"
            } else {
                ""
            }
        ))
    })?;
    if !report.run.damaged_recomputed.is_empty() {
        note(&format!(
            "warning: {} stored evaluations were damaged (checksum mismatch: {}{}) and were computed again",
            report.run.damaged_recomputed.len(),
            report.run.damaged_recomputed[..report.run.damaged_recomputed.len().min(5)].join("; "),
            if report.run.damaged_recomputed.len() > 5 { "; ..." } else { "" }
        ));
    }
    note(&format!(
        "{} evaluations ({} computed, {} reused from the store, {} failed) in {:.1} s on {} threads; report written to {}",
        report.sampling.evaluations,
        report.run.evaluations_computed,
        report.run.evaluations_reused,
        report.sampling.failed,
        report.run.wall_s,
        report.run.threads,
        plan.report.display()
    ));
    if let Some(check) = &report.model_check {
        for line in check.describe() {
            note(&line);
        }
    }
    if let Some(path) = html_path {
        let json: serde_json::Value =
            serde_json::to_value(&report).expect("a report always serialises");
        write_html(&json, path, plan.store.as_deref())?;
    }
    Ok(())
}

/// Renders and writes the HTML page of `report`; says where and how long it took.
pub fn write_html(
    report: &serde_json::Value,
    path: &Path,
    store: Option<&Path>,
) -> Result<(), Failure> {
    let start = std::time::Instant::now();
    let page = html::render_with_store(report, store);
    write_page(path, &page, start)
}

/// Writes an HTML page made since `start`, and says so.
pub fn write_page(path: &Path, page: &str, start: std::time::Instant) -> Result<(), Failure> {
    write_string_atomic(path, page).map_err(|e| {
        runtime(format!(
            "cannot write the HTML report {}: {e}; rerun flexsa html REPORT.json to make it",
            path.display()
        ))
    })?;
    note(&format!(
        "HTML report written to {} ({} kB in {:.1} s)",
        path.display(),
        page.len() / 1000,
        start.elapsed().as_secs_f64()
    ));
    Ok(())
}
