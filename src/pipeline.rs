//! The whole study, stage by stage: sample -> evaluate (batch) -> analyse -> report.

use std::sync::atomic::AtomicBool;
use std::time::Instant;

use serde_json::{Map, Value};

use crate::analysis::correlation::spearman;
use crate::analysis::ratio::{design_ratio, ratio_analysis_clustered, RatioOptions};
use crate::analysis::tradeoffs::{best_under_budgets, mass_budgets, pareto_front, TradeoffError};
use crate::analysis::{analyze_named, AnalysisError, SobolIndices};
use crate::batch::{evaluate_all, BatchOutcome, DesignFlags, Failure, Observer, StudyEvaluator};
use crate::report::{
    CountSection, FailuresSection, FlagsSection, OutputSection, RatioSection, Report, RunSection,
    SamplingSection, StudySection,
};
use crate::sampling::{saltelli, Block, SaltelliDesign, SamplingError};
use crate::study::{ModelSpec, Scale, Study, StudyError, RATIO_FIELDS};

/// Why a study could not produce a report.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error("{0}")]
    Study(#[from] StudyError),
    #[error("sampling: {0}")]
    Sampling(#[from] SamplingError),
    #[error("analysis of output \"{output}\": {error}")]
    Analysis {
        output: String,
        error: AnalysisError,
    },
    #[error("ratio analysis of output \"{output}\": {error}")]
    Ratio { output: String, error: String },
    #[error("interrupted: {completed} of {total} evaluations done; no report written")]
    Interrupted { completed: usize, total: usize },
    #[error("{0}")]
    Runtime(String),
}

impl RunError {
    /// 2 for invalid input, 1 for a failure at run time.
    pub fn exit_code(&self) -> i32 {
        match self {
            RunError::Study(_) | RunError::Sampling(_) => 2,
            _ => 1,
        }
    }
}

/// Runs `job` on a pool of `threads` workers (all cores when `None`); returns the pool size too.
pub fn with_threads<T: Send>(
    threads: Option<usize>,
    job: impl FnOnce() -> T + Send,
) -> Result<(T, usize), RunError> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.unwrap_or(0))
        .build()
        .map_err(|e| RunError::Runtime(format!("cannot start worker threads: {e}")))?;
    let n = pool.current_num_threads();
    Ok((pool.install(job), n))
}

/// The study's Saltelli design.
pub fn design(study: &Study) -> Result<SaltelliDesign, RunError> {
    Ok(saltelli(&study.factor_space()?, &study.sampling)?)
}

/// Samples, evaluates and analyses a study on `threads` workers.
pub fn run(
    study: &Study,
    threads: Option<usize>,
    observer: &dyn Observer,
    stop: &AtomicBool,
) -> Result<Report, RunError> {
    let start = Instant::now();
    let (result, threads) = with_threads(threads, || -> Result<Report, RunError> {
        let design = design(study)?;
        let evaluator = StudyEvaluator::new(study);
        let dim = design.layout().dim;
        let batch = evaluate_all(&evaluator, design.points(), dim, observer, stop);
        if batch.interrupted {
            return Err(RunError::Interrupted {
                completed: batch.completed,
                total: design.layout().evaluations(),
            });
        }
        analyse(study, &design, &evaluator, &batch)
    })?;
    let mut report = result?;
    let wall_s = start.elapsed().as_secs_f64();
    report.run = RunSection {
        engine_version: env!("CARGO_PKG_VERSION"),
        threads,
        wall_s,
        evaluations_per_s: Some(report.sampling.evaluations as f64 / wall_s),
    };
    Ok(report)
}

/// Analyses outputs computed elsewhere (`flexsa analyze`): `columns` hold every output the
/// study names, in canonical order; NaN marks a failed evaluation.
pub fn analyze_external(
    study: &Study,
    names: &[String],
    columns: Vec<Vec<f64>>,
    threads: Option<usize>,
) -> Result<Report, RunError> {
    let start = Instant::now();
    let (result, threads) = with_threads(threads, || -> Result<Report, RunError> {
        let design = design(study)?;
        let evaluator = StudyEvaluator::new(study);
        let n = design.layout().evaluations();
        let mut output_names: Vec<&'static str> = Vec::new();
        let mut kept = Vec::new();
        for spec in &study.outputs {
            let j = names.iter().position(|n| *n == spec.name).ok_or_else(|| {
                RunError::Runtime(format!(
                    "the outputs file has no column \"{}\" (columns: {})",
                    spec.name,
                    names.join(", ")
                ))
            })?;
            let name = study
                .model
                .output_names()
                .iter()
                .find(|n| **n == spec.name)
                .expect("study outputs are model outputs");
            output_names.push(name);
            kept.push(columns[j].clone());
        }
        let batch = BatchOutcome {
            output_names,
            columns: kept,
            flags: vec![DesignFlags::default(); n],
            failures: Vec::new(),
            completed: n,
            interrupted: false,
            wall_s: 0.0,
        };
        analyse(study, &design, &evaluator, &batch)
    })?;
    let mut report = result?;
    report.run = RunSection {
        engine_version: env!("CARGO_PKG_VERSION"),
        threads,
        wall_s: start.elapsed().as_secs_f64(),
        evaluations_per_s: None,
    };
    Ok(report)
}

/// An output column on the scale its indices are computed on; a non-positive value has no
/// log10 and counts as failed.
fn on_scale(raw: &[f64], scale: Scale) -> Vec<f64> {
    match scale {
        Scale::Linear => raw.to_vec(),
        Scale::Log10 => raw
            .iter()
            .map(|v| if *v > 0.0 { v.log10() } else { f64::NAN })
            .collect(),
    }
}

/// Rows holding independent samples (the A and B matrices), for rank correlations.
fn independent_rows(design: &SaltelliDesign) -> Vec<usize> {
    let layout = design.layout();
    let per = layout.rows_per_base();
    let (a, b) = (layout.offset(Block::A), layout.offset(Block::B));
    (0..layout.base_samples)
        .flat_map(|n| [n * per + a, n * per + b])
        .collect()
}

fn analyse(
    study: &Study,
    design: &SaltelliDesign,
    evaluator: &StudyEvaluator,
    batch: &BatchOutcome,
) -> Result<Report, RunError> {
    let layout = design.layout();
    let n = layout.evaluations();
    let names = study.factor_names();
    let dim = layout.dim;
    let rows = independent_rows(design);

    let mut outputs = Map::new();
    let mut scaled_columns = Vec::new();
    let mut flags_by_output = Map::new();
    for (k, spec) in study.outputs.iter().enumerate() {
        let raw = batch
            .column(&spec.name)
            .expect("the batch evaluates every model output");
        let y = on_scale(raw, spec.scale);
        let indices: SobolIndices =
            analyze_named(&layout, &y, &study.analysis, &names).map_err(|error| {
                RunError::Analysis {
                    output: spec.name.clone(),
                    error,
                }
            })?;
        let rank: Vec<f64> = (0..dim)
            .map(|i| {
                let (xs, ys): (Vec<f64>, Vec<f64>) = rows
                    .iter()
                    .filter(|r| y[**r].is_finite())
                    .map(|r| (design.point(*r)[i], y[*r]))
                    .unzip();
                spearman(&xs, &ys)
            })
            .collect();
        outputs.insert(
            spec.name.clone(),
            serde_json::to_value(OutputSection::new(study, k, &indices, &rank))
                .expect("output section serialises"),
        );
        let flagged = (0..n)
            .filter(|r| batch.flags[*r].outside_small_deflection && y[*r].is_finite())
            .count();
        flags_by_output.insert(spec.name.clone(), Value::from(flagged));
        scaled_columns.push(y);
    }

    let flagged_total = batch
        .flags
        .iter()
        .filter(|f| f.outside_small_deflection)
        .count();
    let above_yield = batch.flags.iter().filter(|f| f.above_yield).count();
    let per_design = match &study.model {
        ModelSpec::FlexibleArm { .. } => Some(design_dimensions(design, evaluator)),
        _ => None,
    };
    let ratio = if study.report.ratio {
        let dims = per_design.as_ref().expect("ratio needs the arm model");
        // Invalid designs (e.g. a sampled negative thickness) have no R and no outputs.
        let valid: Vec<usize> = (0..n)
            .filter(|k| dims[*k].ratio_per_m2 > 0.0 && dims[*k].ratio_per_m2.is_finite())
            .collect();
        let r: Vec<f64> = valid.iter().map(|k| dims[*k].ratio_per_m2).collect();
        // Designs of one base row share columns: resample them together.
        let per = layout.rows_per_base();
        let clusters: Vec<usize> = valid.iter().map(|k| k / per).collect();
        let opts = RatioOptions {
            bins: study.report.ratio_bins,
            bootstrap: study.analysis.bootstrap,
            confidence: study.analysis.confidence,
            seed: study.analysis.seed,
        };
        let analyses = study
            .outputs
            .iter()
            .zip(&scaled_columns)
            .map(|(spec, y)| {
                let y: Vec<f64> = valid.iter().map(|k| y[*k]).collect();
                ratio_analysis_clustered(&spec.name, &r, &y, &clusters, &opts).map_err(|e| {
                    RunError::Ratio {
                        output: spec.name.clone(),
                        error: e.to_string(),
                    }
                })
            })
            .collect::<Result<Vec<_>, _>>()?;
        Some(RatioSection::new(&r, analyses))
    } else {
        None
    };
    let tradeoffs = if study.report.tradeoffs {
        let dims = per_design.as_ref().expect("trade-offs need the arm model");
        Some(tradeoffs_section(study, batch, dims)?)
    } else {
        None
    };

    Ok(Report {
        study: StudySection {
            name: study.name.clone(),
            definition: study.definition(),
        },
        factors: names.iter().map(|s| s.to_string()).collect(),
        sampling: SamplingSection {
            base_samples: layout.base_samples,
            second_order: layout.second_order,
            evaluations: n,
            failed: batch.failures.len(),
            seed: study.sampling.seed,
            sampler: study.sampling.sampler,
            scramble: study.sampling.scramble,
            warnings: design.warnings().to_vec(),
        },
        outputs,
        flags: FlagsSection {
            outside_small_deflection: flagged_total,
            fraction: flagged_total as f64 / n as f64,
            by_output: flags_by_output,
            above_yield: CountSection {
                count: above_yield,
                fraction: above_yield as f64 / n as f64,
            },
        },
        failures: FailuresSection {
            count: batch.failures.len(),
            listed: batch
                .failures
                .iter()
                .take(study.report.failures_listed)
                .map(|f| failure_value(f, &names))
                .collect(),
        },
        ratio,
        tradeoffs,
        run: RunSection {
            engine_version: env!("CARGO_PKG_VERSION"),
            threads: 0,
            wall_s: 0.0,
            evaluations_per_s: None,
        },
    })
}

fn failure_value(f: &Failure, names: &[&str]) -> Value {
    let design: Map<String, Value> = names
        .iter()
        .zip(&f.design)
        .map(|(n, v)| (n.to_string(), Value::from(*v)))
        .collect();
    serde_json::json!({ "index": f.index, "design": design, "error": f.error })
}

/// The link dimensions, R and mass of one design.
struct DesignDimensions {
    /// L1, T1, W1, L2, T2, W2 in m.
    dims: [f64; 6],
    ratio_per_m2: f64,
    mass: f64,
}

fn design_dimensions(design: &SaltelliDesign, evaluator: &StudyEvaluator) -> Vec<DesignDimensions> {
    (0..design.layout().evaluations())
        .map(|k| match evaluator.arm_params(design.point(k)) {
            Some(Ok(p)) => {
                let mut dims = [f64::NAN; 6];
                for (d, f) in dims.iter_mut().zip(RATIO_FIELDS) {
                    *d = p.get_value(f).unwrap_or(f64::NAN);
                }
                DesignDimensions {
                    dims,
                    ratio_per_m2: design_ratio(
                        dims[0], dims[1], dims[2], dims[3], dims[4], dims[5],
                    ),
                    mass: p.arm_mass(),
                }
            }
            _ => DesignDimensions {
                dims: [f64::NAN; 6],
                ratio_per_m2: f64::NAN,
                mass: f64::NAN,
            },
        })
        .collect()
}

fn tradeoffs_section(
    study: &Study,
    batch: &BatchOutcome,
    dims: &[DesignDimensions],
) -> Result<Map<String, Value>, RunError> {
    let mass: Vec<f64> = dims.iter().map(|d| d.mass).collect();
    let budgets = mass_budgets(&mass);
    let design_record = |k: usize, y: f64| -> Value {
        let d = &dims[k];
        let mut m = Map::new();
        m.insert("index".into(), Value::from(k));
        for (f, v) in RATIO_FIELDS.iter().zip(d.dims) {
            m.insert(f.to_string(), Value::from(v));
        }
        m.insert("R_per_cm2".into(), Value::from(d.ratio_per_m2 * 1e-4));
        m.insert("mass".into(), Value::from(d.mass));
        m.insert("value".into(), Value::from(y));
        Value::Object(m)
    };
    study
        .outputs
        .iter()
        .map(|spec| {
            let y = batch.column(&spec.name).expect("evaluated output");
            let fail = |e: TradeoffError| RunError::Runtime(format!("{}: {e}", spec.name));
            let front: Vec<Value> = pareto_front(&mass, y)
                .map_err(fail)?
                .into_iter()
                .map(|k| design_record(k, y[k]))
                .collect();
            let best: Vec<Value> = budgets
                .iter()
                .zip(best_under_budgets(&mass, y, &budgets).map_err(fail)?)
                .map(|(b, k)| {
                    serde_json::json!({
                        "mass_budget": b,
                        "best": k.map(|k| design_record(k, y[k])),
                    })
                })
                .collect();
            Ok((
                spec.name.clone(),
                serde_json::json!({ "unit": spec.unit, "pareto_front": front, "mass_budgets": best }),
            ))
        })
        .collect()
}
