//! `flexsa._flexsa`: the Rust side of the Python package. Each function here is one call into
//! the flexsa library with its arguments checked; the Python layer (`flexsa/__init__.py`) gives
//! them SALib's shapes (problem dicts, NumPy arrays, pandas frames) and turns a [`Failure`] into
//! `flexsa.StudyError` (exit class 2, bad input) or `flexsa.RunError` (exit class 1).
//!
//! Arrays cross as buffers: NumPy's float64 and int64 arrays are read in place (the Python layer
//! makes them C-contiguous first, without a copy when they already are), and arrays come back as
//! little-endian bytes for `numpy.frombuffer`. Long work runs with the GIL released.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use pyo3::buffer::{Element, PyBuffer};
use pyo3::create_exception;
use pyo3::exceptions::PyException;
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict};
use rayon::prelude::*;

use flexsa::analysis::sobol::{analyze_with_resamples, DrawnRows};
use flexsa::analysis::{Estimate, Estimator, SobolIndices};
use flexsa::batch::Silent;
use flexsa::exit::{BAD_INPUT, RUN_FAILED};
use flexsa::files::FileLock;
use flexsa::model::{simulate, simulate_with_stats, ArmParams, SimulationRecord};
use flexsa::model::{OutputGroups, JOINT_OUTPUTS, RIGID_OUTPUTS};
use flexsa::pipeline::{self, RunError, RunOptions, StoreTarget, Target};
use flexsa::sampling::{saltelli, Factor, FactorSpace, Layout, SaltelliOptions, SamplerKind};
use flexsa::store::{ExportError, Store};
use flexsa::study::{ModelSpec, Study};

create_exception!(
    _flexsa,
    Failure,
    PyException,
    "A flexsa error: args are (exit code, message), the code from flexsa's exit table."
);

fn failure(code: i32, message: impl Into<String>) -> PyErr {
    Failure::new_err((code, message.into()))
}

fn bad_input(message: impl Into<String>) -> PyErr {
    failure(BAD_INPUT, message)
}

/// A C-contiguous buffer of `T` read in place, with its shape. The caller keeps `buffer` alive
/// for as long as it uses the slice.
fn contiguous<'a, T: Element>(
    buffer: &'a PyBuffer<T>,
    what: &str,
) -> PyResult<(&'a [T], Vec<usize>)> {
    if !buffer.is_c_contiguous() {
        return Err(bad_input(format!("{what}: must be a C-contiguous array")));
    }
    // SAFETY: the buffer is C-contiguous, of `item_count` elements of `T` (checked by
    // `PyBuffer::get`), and outlives the slice (borrowed from it). Python code could write
    // to the array meanwhile, as it could to any NumPy array a C routine reads.
    let slice =
        unsafe { std::slice::from_raw_parts(buffer.buf_ptr() as *const T, buffer.item_count()) };
    Ok((slice, buffer.shape().to_vec()))
}

fn bytes_of(py: Python<'_>, values: &[f64]) -> Py<PyBytes> {
    let raw: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
    PyBytes::new(py, &raw).unbind()
}

/// Sobol indices of one output `y` in SALib's row order, as a dict of flat lists: `S1`, `ST`
/// (length D), `S2` (D x D row-major, NaN off the upper triangle), each with `_conf` (SALib's
/// z sd), `_low` and `_high` (the percentile interval); `failed`, `used_base_rows`, `mean`,
/// `std`, `warnings`. `drawn` is SALib's resample matrix (used base rows x resamples, int64):
/// the Python layer draws it as SALib does, so that the intervals are SALib's.
#[pyfunction]
#[allow(clippy::too_many_arguments)]
fn sobol_indices<'py>(
    py: Python<'py>,
    y: &Bound<'py, PyAny>,
    base_samples: usize,
    dim: usize,
    second_order: bool,
    confidence: f64,
    estimator: &str,
    names: Vec<String>,
    drawn: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyDict>> {
    let estimator = Estimator::from_name(estimator).ok_or_else(|| {
        bad_input(format!(
            "estimator = {estimator:?}: not an estimator; allowed: {}",
            Estimator::allowed()
        ))
    })?;
    let layout = Layout {
        base_samples,
        dim,
        second_order,
    };
    let y_buffer = PyBuffer::<f64>::get(y)?;
    let (y, _) = contiguous(&y_buffer, "Y")?;
    let drawn_buffer = PyBuffer::<i64>::get(drawn)?;
    let (positions, shape) = contiguous(&drawn_buffer, "resamples")?;
    let resamples = shape.get(1).copied().unwrap_or(0);
    let names: Vec<&str> = names.iter().map(String::as_str).collect();
    let s = py
        .allow_threads(|| {
            analyze_with_resamples(
                &layout,
                y,
                confidence,
                estimator,
                DrawnRows {
                    positions,
                    resamples,
                },
                &names,
            )
        })
        .map_err(|e| bad_input(e.to_string()))?;
    indices_dict(py, &s, dim)
}

fn indices_dict<'py>(
    py: Python<'py>,
    s: &SobolIndices,
    dim: usize,
) -> PyResult<Bound<'py, PyDict>> {
    let out = PyDict::new(py);
    let parts = |e: &[Estimate]| -> [Vec<f64>; 4] {
        [
            e.iter().map(|e| e.value).collect(),
            e.iter().map(|e| e.half_width).collect(),
            e.iter().map(|e| e.ci_low).collect(),
            e.iter().map(|e| e.ci_high).collect(),
        ]
    };
    let suffixes = ["", "_conf", "_low", "_high"];
    for (key, estimates) in [("S1", &s.first_order), ("ST", &s.total_order)] {
        for (suffix, values) in suffixes.iter().zip(parts(estimates)) {
            out.set_item(format!("{key}{suffix}"), values)?;
        }
    }
    if let Some(pairs) = &s.second_order {
        let mut matrices = [(); 4].map(|_| vec![f64::NAN; dim * dim]);
        for (i, j, e) in pairs {
            let at = i * dim + j;
            matrices[0][at] = e.value;
            matrices[1][at] = e.half_width;
            matrices[2][at] = e.ci_low;
            matrices[3][at] = e.ci_high;
        }
        for (suffix, values) in suffixes.iter().zip(matrices) {
            out.set_item(format!("S2{suffix}"), values)?;
        }
    }
    out.set_item("failed", s.failed)?;
    out.set_item("used_base_rows", s.used_base_rows)?;
    out.set_item("mean", s.mean)?;
    out.set_item("std", s.std)?;
    out.set_item("warnings", s.checks.warnings.clone())?;
    Ok(out)
}

/// Saltelli's design of uniform factors (`bounds`, one `(min, max)` each), in SALib's row order,
/// as (bytes of the rows x D float64 matrix, rows, warnings). `skip` Sobol points are skipped
/// first, as SALib's `skip_values`.
#[pyfunction]
#[allow(clippy::too_many_arguments)]
fn saltelli_design(
    py: Python<'_>,
    names: Vec<String>,
    bounds: Vec<(f64, f64)>,
    base_samples: usize,
    second_order: bool,
    scramble: bool,
    skip: usize,
    seed: u64,
) -> PyResult<(Py<PyBytes>, usize, Vec<String>)> {
    let factors = names
        .iter()
        .zip(&bounds)
        .map(|(name, &(min, max))| Factor::uniform(name, min, max))
        .collect();
    let space = FactorSpace::new(factors).map_err(|e| bad_input(e.to_string()))?;
    // The design's own skip covers none or one point; more are drawn and dropped here, whole
    // base rows at a time (the rows of one base sample are contiguous).
    let extra = skip.saturating_sub(1);
    let opts = SaltelliOptions {
        base_samples: base_samples
            .checked_add(extra)
            .ok_or_else(|| bad_input(format!("skip_values = {skip}: too large")))?,
        second_order,
        sampler: SamplerKind::Sobol,
        scramble,
        skip_first: skip >= 1,
        seed,
    };
    let design = py
        .allow_threads(|| saltelli(&space, &opts))
        .map_err(|e| bad_input(e.to_string()))?;
    let layout = design.layout();
    let width = layout.rows_per_base() * space.dim();
    let points = &design.points()[extra * width..];
    let rows = points.len() / space.dim();
    // The sequence's own warnings speak of the drawn length; with points dropped, the caller
    // warns about N itself.
    let warnings = if extra == 0 {
        design.warnings().to_vec()
    } else {
        Vec::new()
    };
    Ok((bytes_of(py, points), rows, warnings))
}

/// The arm settings of a study's text (as a user writes it), or of the embedded korayem2013
/// study.
fn arm_settings(study: Option<&str>) -> PyResult<ArmParams> {
    let study = match study {
        Some(text) => Study::parse_written(text).map_err(|e| bad_input(e.to_string()))?,
        None => Study::embedded().map_err(|e| failure(RUN_FAILED, e.to_string()))?,
    };
    match study.model {
        ModelSpec::FlexibleArm { fixed } => Ok(*fixed),
        _ => Err(bad_input(
            "study: its model is not the arm (flexible_arm); simulate runs arm designs",
        )),
    }
}

/// One design, as `flexsa simulate --study STUDY --set NAME=VALUE...` prints it (JSON text).
#[pyfunction]
#[pyo3(signature = (study, sets))]
fn simulate_json(
    py: Python<'_>,
    study: Option<&str>,
    sets: Vec<(String, String)>,
) -> PyResult<String> {
    let study = match study {
        Some(text) => Study::parse_written(text).map_err(|e| bad_input(e.to_string()))?,
        None => Study::embedded().map_err(|e| failure(RUN_FAILED, e.to_string()))?,
    };
    let typed: Vec<(&str, &str)> = sets.iter().map(|(n, v)| (n.as_str(), v.as_str())).collect();
    let params = study
        .typed_design(&typed)
        .map_err(|e| bad_input(e.to_string()))?;
    let (outputs, stats) = py
        .allow_threads(|| simulate_with_stats(&params))
        .map_err(|e| failure(RUN_FAILED, e.to_string()))?;
    Ok(SimulationRecord {
        outputs,
        stats,
        params: &params,
    }
    .to_json())
}

/// Designs in parallel: each row of `rows` (designs x fields, float64, SI) sets `fields` on the
/// study's arm settings. Every row is checked before any simulation. Returns (bytes of the
/// designs x outputs float64 matrix, the output names, (row, error) of each failed design, whose
/// outputs are NaN).
#[pyfunction]
#[pyo3(signature = (study, fields, rows, threads=None))]
fn simulate_rows(
    py: Python<'_>,
    study: Option<&str>,
    fields: Vec<String>,
    rows: &Bound<'_, PyAny>,
    threads: Option<usize>,
) -> PyResult<(Py<PyBytes>, Vec<&'static str>, Vec<(usize, String)>)> {
    let base = arm_settings(study)?;
    let buffer = PyBuffer::<f64>::get(rows)?;
    let (values, shape) = contiguous(&buffer, "rows")?;
    let width = fields.len();
    if shape.len() != 2 || shape[1] != width {
        return Err(bad_input(format!(
            "rows: shape {shape:?}, but {width} fields are named: give a (designs, {width}) array"
        )));
    }
    let designs: Vec<ArmParams> = values
        .chunks_exact(width.max(1))
        .take(shape[0])
        .enumerate()
        .map(|(r, row)| {
            let mut params = base.clone();
            for (field, &value) in fields.iter().zip(row) {
                params
                    .set_value(field, value)
                    .map_err(|e| bad_input(format!("row {r}: {e}")))?;
            }
            params
                .validate()
                .map_err(|e| bad_input(format!("row {r}: {e}")))?;
            Ok(params)
        })
        .collect::<PyResult<_>>()?;
    // The base's output groups (elastic joints, gravity, a wall add theirs).
    let groups = OutputGroups::of(&base);
    let columns: Vec<&'static str> = groups.names().to_vec();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.unwrap_or(0))
        .build()
        .map_err(|e| failure(RUN_FAILED, format!("threads: {e}")))?;
    let k = columns.len();
    let results: Vec<Result<Vec<f64>, String>> = py.allow_threads(|| {
        pool.install(|| {
            designs
                .par_iter()
                .map(|p| {
                    simulate(p)
                        .map(|o| groups.fields().map(|f| f.read(&o)).collect())
                        .map_err(|e| e.to_string())
                })
                .collect()
        })
    });
    let mut outputs = Vec::with_capacity(results.len() * k);
    let mut failed = Vec::new();
    for (r, result) in results.into_iter().enumerate() {
        match result {
            Ok(row) => outputs.extend(row),
            Err(e) => {
                outputs.extend(std::iter::repeat_n(f64::NAN, k));
                failed.push((r, e));
            }
        }
    }
    Ok((bytes_of(py, &outputs), columns, failed))
}

/// A study run as `flexsa run` runs it (without the report file and the HTML page), its report
/// as JSON text. `store` keeps every finished evaluation, as the command line's store does.
/// Ctrl-C (SIGINT, seen by Python) stops it after the simulations in progress; it then raises
/// KeyboardInterrupt, with everything finished in the store.
#[pyfunction]
#[pyo3(signature = (study, store=None, fresh=false, threads=None))]
fn run_study(
    py: Python<'_>,
    study: &str,
    store: Option<PathBuf>,
    fresh: bool,
    threads: Option<usize>,
) -> PyResult<String> {
    let parsed = Study::parse_written(study).map_err(|e| bad_input(e.to_string()))?;
    let targets: Vec<Target> = store
        .iter()
        .map(|path| Target {
            path,
            option: "store",
            in_place: true,
        })
        .collect();
    let run_error = |e: RunError| failure(e.exit_code(), e.to_string());
    pipeline::preflight(&parsed, threads, &targets, None, true).map_err(run_error)?;
    let _lock = store
        .as_deref()
        .map(FileLock::acquire)
        .transpose()
        .map_err(|e| failure(RUN_FAILED, e.to_string()))?;
    let stop = AtomicBool::new(false);
    let mut interrupt: Option<PyErr> = None;
    let result = std::thread::scope(|scope| {
        let worker = scope.spawn(|| {
            let opts = RunOptions {
                threads,
                store: store.clone().map(|path| StoreTarget { path, fresh }),
                study_text: study,
                command_line: vec!["flexsa.run".into()],
                observer: &Silent,
                stop: &stop,
            };
            flexsa::sequential::run(&parsed, &opts)
        });
        // Python runs its signal handlers only on its main thread, holding the GIL: poll them.
        while !worker.is_finished() {
            py.allow_threads(|| std::thread::sleep(Duration::from_millis(20)));
            if interrupt.is_none() {
                if let Err(e) = py.check_signals() {
                    stop.store(true, Ordering::SeqCst);
                    interrupt = Some(e);
                }
            }
        }
        worker.join()
    });
    let result = result.map_err(|_| failure(RUN_FAILED, "the run panicked"))?;
    match (result, interrupt) {
        (Ok(report), _) => Ok(report.to_json()),
        (Err(RunError::Interrupted { .. }), Some(signal)) => Err(signal),
        (Err(e), _) => Err(run_error(e)),
    }
}

/// A store's evaluations as `flexsa export` writes them (CSV text).
#[pyfunction]
fn export_store(py: Python<'_>, path: PathBuf) -> PyResult<String> {
    let csv = py.allow_threads(|| {
        let store =
            Store::open_read_only(Path::new(&path)).map_err(|e| (e.exit_code(), e.to_string()))?;
        let mut csv = Vec::new();
        store.export_csv(&mut csv).map_err(|e| match e {
            ExportError::Io(e) => (RUN_FAILED, e.to_string()),
            ExportError::Store(e) => (e.exit_code(), e.to_string()),
        })?;
        Ok(csv)
    });
    let csv = csv.map_err(|(code, message): (i32, String)| failure(code, message))?;
    String::from_utf8(csv).map_err(|e| failure(RUN_FAILED, e.to_string()))
}

/// The names of the arm's outputs, rigid joints first, then the elastic joints' additions.
#[pyfunction]
fn output_names() -> (Vec<&'static str>, Vec<&'static str>) {
    (
        RIGID_OUTPUTS.iter().map(|f| f.name).collect(),
        JOINT_OUTPUTS.iter().map(|f| f.name).collect(),
    )
}

#[pymodule]
fn _flexsa(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("Failure", m.py().get_type::<Failure>())?;
    m.add("BAD_INPUT", BAD_INPUT)?;
    m.add("RUN_FAILED", RUN_FAILED)?;
    m.add("VERSION", env!("CARGO_PKG_VERSION"))?;
    m.add_function(wrap_pyfunction!(sobol_indices, m)?)?;
    m.add_function(wrap_pyfunction!(saltelli_design, m)?)?;
    m.add_function(wrap_pyfunction!(simulate_json, m)?)?;
    m.add_function(wrap_pyfunction!(simulate_rows, m)?)?;
    m.add_function(wrap_pyfunction!(run_study, m)?)?;
    m.add_function(wrap_pyfunction!(export_store, m)?)?;
    m.add_function(wrap_pyfunction!(output_names, m)?)?;
    Ok(())
}
