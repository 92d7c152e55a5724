//! `flexsa optimize`: the study's design question (its `optimize` section) answered alone,
//! starting from the sampled designs its store holds (none: from the box's centre); every
//! simulation is kept in the store, so a stopped optimisation resumes.

use std::path::{Path, PathBuf};
use std::sync::atomic::Ordering;
use std::time::Instant;

use super::plan::RunPlan;
use flexsa::files::{write_string_atomic, FileLock};
use flexsa::interrupt;
use flexsa::optimization::{self, Simulations};
use flexsa::pipeline::{self, open_store, RunError, StoreTarget, Target};

use super::exit::{invalid, runtime, Failure};
use super::{load_study, note, print};

/// The plan of `flexsa optimize`: `run`'s, with the answer at `<study name>.optimize.json`
/// unless `-o` gives it.
pub fn plan(
    study: &Path,
    output: Option<PathBuf>,
    store: Option<PathBuf>,
    no_store: bool,
    threads: Option<usize>,
) -> Result<RunPlan, Failure> {
    let named = output.is_some();
    let default = PathBuf::from(format!(
        "{}.optimize.json",
        flexsa::files::safe_file_stem(&load_study(study)?.name)
    ));
    let mut plan = super::plan(
        Some(study),
        super::args::RunFiles {
            output: Some(output.unwrap_or(default)),
            store,
            no_store,
            fresh: false,
            threads,
        },
        true,
        None,
    )?;
    if !named {
        plan.report_option = "answer (default from the study name)";
    }
    Ok(plan)
}

pub fn cmd_optimize(plan: &RunPlan) -> Result<(), Failure> {
    let study = &plan.study;
    let spec = study.optimize.as_ref().ok_or_else(|| {
        invalid(format!(
            "study \"{}\" has no optimize section: add one (the output to minimise, mass budgets, constraints; README \"The design answer\")",
            study.name
        ))
    })?;
    let mut targets = vec![Target {
        path: &plan.report,
        option: plan.report_option,
        in_place: false,
    }];
    if let Some(store) = &plan.store {
        targets.push(Target {
            path: store,
            option: plan.store_option,
            in_place: true,
        });
    }
    pipeline::preflight(study, plan.threads, &targets, None, false)?;
    let problems = optimization::pose(study, spec).map_err(|e| invalid(e.to_string()))?;
    let _store_lock = plan.store.as_deref().map(FileLock::acquire).transpose()?;
    let _report_lock = FileLock::acquire(&plan.report)?;
    interrupt::install(
        "stopping after the simulations in progress; every finished simulation is kept in the store",
    );
    let start = Instant::now();
    let evaluator = flexsa::batch::StudyEvaluator::new(study);
    let (outcome, threads) = pipeline::with_threads(plan.threads, || -> Result<_, RunError> {
        let store = plan
            .store
            .as_ref()
            .map(|path| {
                open_store(
                    study,
                    &evaluator,
                    &StoreTarget {
                        path: path.clone(),
                        fresh: plan.fresh,
                    },
                    &plan.study_text,
                )
            })
            .transpose()?;
        let sampled = match &store {
            Some(s) => optimization::stored_samples(study, s)?,
            None => Vec::new(),
        };
        let simulations = Simulations::new(store)?;
        let section = optimization::answer(
            study,
            spec,
            &problems,
            &sampled,
            &simulations,
            &interrupt::STOP,
        );
        Ok((
            section,
            simulations.computed.load(Ordering::Relaxed),
            simulations.replayed.load(Ordering::Relaxed),
        ))
    })?;
    let (section, computed, replayed) = outcome?;
    let section = section.map_err(|e| {
        let code = e.exit_code() as u8;
        let message = match &e {
            optimization::StageError::Interrupted { stored: true, .. } => {
                format!("{e} (to resume, run: {})", plan.resume_command())
            }
            _ => e.to_string(),
        };
        Failure { code, message }
    })?;
    let answer = serde_json::json!({
        "study": { "name": study.name, "definition": study.definition() },
        "optimization": section,
        "run": {
            "simulations_computed": computed,
            "simulations_replayed": replayed,
            "threads": threads,
            "wall_s": start.elapsed().as_secs_f64(),
            "store": plan.store.as_ref().map(|p| p.display().to_string()),
        },
    });
    let text = serde_json::to_string_pretty(&answer).expect("an answer serialises") + "\n";
    write_string_atomic(&plan.report, &text).map_err(|e| {
        runtime(format!(
            "cannot write {}: {e}; any previous file there is unchanged",
            plan.report.display()
        ))
    })?;
    note(&format!(
        "{computed} simulations computed, {replayed} replayed (stored, or a point visited again), in {:.1} s on {threads} threads; answer written to {}",
        start.elapsed().as_secs_f64(),
        plan.report.display()
    ));
    let lines: Vec<String> = section.budgets.iter().map(|b| b.finding.clone()).collect();
    print(&(lines.join("\n") + "\n"))
}
