//! The evaluation store (issue 9): schema and migrations, the study key, bit-exact round trips,
//! and the two promises it exists for: a stopped run resumes to the same report, and a larger
//! N reuses a smaller N's evaluations to the same report, bit for bit (apart from `run` and
//! `provenance`), on any thread count.

mod common;

use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use flexsa::batch::{Checkpoint, DesignFlags, DesignStatus, FailureKind, Observer, Silent};
use flexsa::pipeline::{self, RunError, RunOptions, StoreTarget};
use flexsa::sampling::{saltelli, Factor, FactorSpace, SaltelliOptions, SamplerKind};
use flexsa::store::{block_code, block_from_code, Fingerprint, Store, StoreError};
use flexsa::study::Study;
use serde_json::Value;

fn ishigami(base_samples: usize, extra: &str) -> (Study, String) {
    let text = std::fs::read_to_string(format!(
        "{}/studies/ishigami.json",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap()
    .replace(
        "\"base_samples\": 8192",
        &format!("\"base_samples\": {base_samples}{extra}"),
    );
    (Study::parse(&text).unwrap(), text)
}

fn small_arm(base_samples: usize) -> (Study, String) {
    let text = format!(
        r#"{{ "name": "small", "model": {{ "type": "flexible_arm", "fixed": {{ "settle": "0.5 s", "theta_end": "720,720", "duration": "50 ms" }} }},
        "factors": [
          {{ "name": "L1", "min": 20, "max": 140, "unit": "cm" }},
          {{ "name": "T1", "min": 0.1, "max": 0.4, "unit": "cm" }},
          {{ "name": "W1", "min": 4, "max": 7, "unit": "cm" }},
          {{ "name": "L2", "min": 20, "max": 140, "unit": "cm" }},
          {{ "name": "T2", "distribution": "triangular", "min": 0.1, "mode": 0.2, "max": 0.4, "unit": "cm" }},
          {{ "name": "W2", "min": 4, "max": 7, "unit": "cm" }} ],
        "outputs": [ {{ "name": "ve", "scale": "log10" }}, "md" ],
        "sampling": {{ "base_samples": {base_samples}, "seed": 7 }},
        "analysis": {{ "bootstrap": 200 }},
        "report": {{ "ratio_bins": 4 }} }}"#
    );
    (Study::parse(&text).unwrap(), text)
}

fn scratch(name: &str) -> common::Scratch {
    common::scratch("store", name)
}

/// Stops the batch (through `stop`) once `after` designs have been evaluated.
struct StopAfter<'a> {
    after: usize,
    seen: AtomicUsize,
    stop: &'a AtomicBool,
}

impl Observer for StopAfter<'_> {
    fn evaluated(&self, _: usize, _: &[f64], _: &[f64], _: &DesignStatus) {
        if self.seen.fetch_add(1, Ordering::SeqCst) + 1 >= self.after {
            self.stop.store(true, Ordering::SeqCst);
        }
    }
}

fn run(
    study: &Study,
    text: &str,
    store: Option<&Path>,
    threads: usize,
    observer: &dyn Observer,
    stop: &AtomicBool,
) -> Result<flexsa::report::Report, RunError> {
    pipeline::run_with(
        study,
        &RunOptions {
            threads: Some(threads),
            store: store.map(|p| StoreTarget {
                path: p.to_path_buf(),
                fresh: false,
            }),
            study_text: text,
            command_line: vec!["test".into()],
            observer,
            stop,
        },
    )
}

/// The report without the two sections that say how and when it was made.
fn comparable(report: &flexsa::report::Report) -> Value {
    let mut v: Value = serde_json::from_str(&report.to_json()).unwrap();
    let o = v.as_object_mut().unwrap();
    o.remove("run").expect("a run section");
    o.remove("provenance").expect("a provenance section");
    v
}

fn uninterrupted(study: &Study) -> Value {
    let stop = AtomicBool::new(false);
    comparable(&pipeline::run(study, Some(2), &Silent, &stop).unwrap())
}

#[test]
fn a_new_store_is_at_the_current_schema_version_in_wal_mode() {
    let mem = Store::open_in_memory().unwrap();
    assert_eq!(mem.schema_version().unwrap(), 4);
    assert!(mem.is_empty().unwrap());
    let dir = scratch("schema");
    let path = dir.join("s.sqlite");
    let store = Store::open(&path).unwrap();
    drop(store);
    // Reopening an existing store migrates nothing and keeps it a store.
    let again = Store::open(&path).unwrap();
    assert_eq!(again.schema_version().unwrap(), 4);
    let conn = rusqlite::Connection::open(&path).unwrap();
    let mode: String = conn
        .query_row("PRAGMA journal_mode", [], |r| r.get(0))
        .unwrap();
    assert_eq!(mode, "wal");
}

#[test]
fn files_that_are_not_stores_are_refused_not_overwritten() {
    let dir = scratch("notastore");
    let text = dir.join("notes.txt");
    std::fs::write(
        &text,
        "hello, this is not a database at all, just text.\n".repeat(20),
    )
    .unwrap();
    let err = Store::open(&text).err().expect("refused");
    assert!(matches!(err, StoreError::NotAStore { .. }), "{err}");
    assert_eq!(err.exit_code(), 2);
    assert!(std::fs::read_to_string(&text).unwrap().starts_with("hello"));
    // Another program's SQLite database.
    let other = dir.join("other.sqlite");
    rusqlite::Connection::open(&other)
        .unwrap()
        .execute_batch("CREATE TABLE t (a INTEGER);")
        .unwrap();
    let err = Store::open(&other).err().expect("refused");
    assert!(err.to_string().contains("did not create"), "{err}");
    // A store from a newer flexsa.
    let newer = dir.join("newer.sqlite");
    drop(Store::open(&newer).unwrap());
    rusqlite::Connection::open(&newer)
        .unwrap()
        .execute_batch("PRAGMA user_version = 99;")
        .unwrap();
    let err = Store::open(&newer).err().expect("refused");
    assert!(matches!(err, StoreError::Newer { found: 99, .. }), "{err}");
}

#[test]
fn block_codes_do_not_depend_on_n_or_second_order() {
    use flexsa::sampling::Block;
    for dim in [1, 3, 6] {
        let mut blocks = vec![Block::A, Block::B];
        blocks.extend((0..dim).map(Block::AB));
        blocks.extend((0..dim).map(Block::BA));
        let codes: Vec<i64> = blocks.iter().map(|b| block_code(*b, dim)).collect();
        assert_eq!(codes, (0..(2 + 2 * dim) as i64).collect::<Vec<_>>());
        for (b, c) in blocks.iter().zip(&codes) {
            assert_eq!(block_from_code(*c, dim), Some(*b));
        }
        assert_eq!(block_from_code((2 + 2 * dim) as i64, dim), None);
    }
}

/// Truth: the store's premise. The Saltelli design of N base rows is the first N base rows of
/// the design of 4N for every sampler (unscrambled and scrambled Sobol, with and without the
/// skip, and Monte Carlo), because the base matrix comes from one sequence whose scramble (or
/// stream) depends only on the seed.
#[test]
fn the_design_of_n_is_a_prefix_of_the_design_of_4n() {
    let space = FactorSpace::new(vec![
        Factor::uniform("a", 0.0, 1.0),
        Factor::uniform("b", -2.0, 5.0),
        Factor::uniform("c", 1.0, 2.0),
    ])
    .unwrap();
    for (sampler, scramble, skip_first) in [
        (SamplerKind::Sobol, false, true),
        (SamplerKind::Sobol, false, false),
        (SamplerKind::Sobol, true, false),
        (SamplerKind::Sobol, true, true),
        (SamplerKind::MonteCarlo, false, true),
    ] {
        for second_order in [false, true] {
            let opts = |n| SaltelliOptions {
                base_samples: n,
                second_order,
                sampler,
                scramble,
                skip_first,
                seed: 11,
            };
            let small = saltelli(&space, &opts(64)).unwrap();
            let large = saltelli(&space, &opts(256)).unwrap();
            let len = small.points().len();
            assert_eq!(
                small.points(),
                &large.points()[..len],
                "{sampler:?} scramble {scramble} skip {skip_first} second order {second_order}"
            );
        }
    }
}

#[test]
fn the_fingerprint_ignores_n_second_order_outputs_and_analysis_and_names_what_changed() {
    let (a, _) = ishigami(256, "");
    let (b, _) = ishigami(1024, ", \"second_order\": false");
    assert_eq!(Fingerprint::of(&a), Fingerprint::of(&b));
    assert_eq!(Fingerprint::of(&a).hash.len(), 64);
    let (c, _) = ishigami(256, "");
    let mut c = c;
    c.sampling.seed = 2;
    c.analysis.bootstrap = 17;
    let fc = Fingerprint::of(&c);
    assert_ne!(fc.hash, Fingerprint::of(&a).hash);
    let diff = fc.differences(&Fingerprint::of(&a).parts, 6);
    assert_eq!(diff, vec!["seed: store 1, study 2".to_string()]);
    // The arm's fixed settings are in it, field by field.
    let (arm, _) = small_arm(8);
    let mut stiffer = arm.clone();
    if let flexsa::study::ModelSpec::FlexibleArm { fixed } = &mut stiffer.model {
        fixed.youngs_modulus = 71e9;
    }
    let diff = Fingerprint::of(&stiffer).differences(&Fingerprint::of(&arm).parts, 6);
    assert_eq!(diff.len(), 1, "{diff:?}");
    assert!(
        diff[0].starts_with("model.fixed.youngs_modulus"),
        "{diff:?}"
    );
    let parts = Fingerprint::of(&arm).parts;
    for key in ["formulation", "basis", "damping_model", "yield_strength"] {
        assert!(parts["model"]["fixed"].get(key).is_some(), "{key}");
    }
    assert_eq!(parts["model_version"], flexsa::MODEL_VERSION);
}

/// Truth: the report's embedded definition is a study file: it passes validation and resolves
/// to the same study (same fingerprint, same definition, same design).
#[test]
fn the_embedded_definition_is_a_valid_study_of_the_same_designs() {
    for text in [
        flexsa::study::DEFAULT_STUDY.to_string(),
        // Derived fields, a variable factor and an optimize section.
        include_str!("../studies/fixed-reach.json").to_string(),
        small_arm(8).1,
        ishigami(64, ", \"scramble\": true, \"skip_first\": false").1,
    ] {
        let study = Study::parse(&text).unwrap();
        let definition = study.definition();
        let again = Study::parse(&definition.to_string()).expect("the definition is valid");
        assert_eq!(again.definition(), definition);
        assert_eq!(Fingerprint::of(&again), Fingerprint::of(&study));
        let (d1, d2) = (study.design().unwrap(), again.design().unwrap());
        assert_eq!(d1.points(), d2.points());
    }
}

#[test]
fn stored_rows_round_trip_bit_for_bit_with_failures_and_flags() {
    let (study, text) = ishigami(4, "");
    let design = study.design().unwrap();
    let dir = scratch("roundtrip");
    let path = dir.join("s.sqlite");
    let mut store = Store::open(&path).unwrap();
    let fp = Fingerprint::of(&study);
    store
        .bind(&fp, &text, &study.factor_names(), &["y"], false)
        .unwrap();
    let layout = design.layout();
    let failed = AtomicBool::new(false);
    let values = [f64::MIN_POSITIVE, -0.0, 1e308, 3.5];
    std::thread::scope(|s| {
        let rec = store.start_writer(s, layout, &failed);
        for (k, value) in values.iter().enumerate() {
            let status = match k {
                1 => DesignStatus::failed(FailureKind::StepLimit, "too many steps, \"quoted\""),
                2 => DesignStatus::Ok {
                    flags: DesignFlags {
                        outside_small_deflection: true,
                        above_yield: true,
                    },
                },
                _ => DesignStatus::Ok {
                    flags: DesignFlags::default(),
                },
            };
            let y = if k == 1 { f64::NAN } else { *value };
            rec.evaluated(k, design.point(k), &[y], &status);
        }
        let stats = rec.finish().unwrap();
        assert_eq!(stats.rows, 4);
        assert_eq!(stats.commits, 1);
    });
    let store = Store::open_read_only(&path).unwrap();
    assert_eq!(store.len().unwrap(), 4);
    let mut cp = Checkpoint::new(layout.evaluations(), 1);
    let loaded = store.load(&design, &mut cp).unwrap();
    assert_eq!((loaded.rows, loaded.damaged.len()), (4, 0));
    assert_eq!(cp.finished(), 4);
    assert!(cp.is_finished(3) && !cp.is_finished(4));
    // Through a batch: the stored ones are kept, the rest computed.
    let batch = flexsa::batch::evaluate_from(
        &flexsa::batch::StudyEvaluator::new(&study),
        design.points(),
        layout.dim,
        cp,
        &Silent,
        &[&AtomicBool::new(false)],
    );
    assert_eq!(
        (batch.reused, batch.computed()),
        (4, layout.evaluations() - 4)
    );
    let y = batch.column("y").unwrap();
    for k in [0, 2, 3] {
        assert_eq!(y[k].to_bits(), values[k].to_bits(), "row {k}");
    }
    assert!(y[1].is_nan());
    assert_eq!(batch.failures.len(), 1);
    assert_eq!(batch.failures[0].kind, FailureKind::StepLimit);
    assert_eq!(batch.failures[0].error, "too many steps, \"quoted\"");
    assert!(batch.flags[2].outside_small_deflection && batch.flags[2].above_yield);
    // The export lists them in canonical order, failures with empty outputs.
    let mut csv = Vec::new();
    let summary = store.export_csv(&mut csv).unwrap();
    assert_eq!((summary.rows, summary.failed), (4, 1));
    let csv = String::from_utf8(csv).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(
        lines[0],
        "base_row,block,x1,x2,x3,y,status,failure_kind,outside_small_deflection,above_yield,error"
    );
    assert!(lines[1].starts_with("0,A,"), "{}", lines[1]);
    assert!(lines[2].starts_with("0,AB_1,"), "{}", lines[2]);
    assert!(
        lines[2].ends_with(",,failed,step_limit,0,0,\"too many steps, \"\"quoted\"\"\""),
        "{}",
        lines[2]
    );
    assert!(lines[3].contains(",1e308,ok,,1,1,"), "{}", lines[3]);
}

#[test]
fn a_store_of_another_study_is_refused_naming_the_change_unless_fresh() {
    let dir = scratch("mismatch");
    let path = dir.join("s.sqlite");
    let stop = AtomicBool::new(false);
    let (a, text) = ishigami(16, "");
    run(&a, &text, Some(&path), 2, &Silent, &stop).unwrap();
    let (mut b, text_b) = ishigami(16, "");
    b.sampling.seed = 5;
    let err = run(&b, &text_b, Some(&path), 2, &Silent, &stop)
        .err()
        .unwrap();
    assert_eq!(err.exit_code(), 2);
    assert!(err.to_string().contains("seed: store 1, study 5"), "{err}");
    assert!(err.to_string().contains("--fresh"), "{err}");
    let fresh = pipeline::run_with(
        &b,
        &RunOptions {
            threads: Some(2),
            store: Some(StoreTarget {
                path: path.clone(),
                fresh: true,
            }),
            study_text: &text_b,
            command_line: vec![],
            observer: &Silent,
            stop: &stop,
        },
    )
    .unwrap();
    assert_eq!(fresh.run.evaluations_reused, 0);
    assert_eq!(comparable(&fresh), uninterrupted(&b));
    let store = Store::open_read_only(&path).unwrap();
    assert_eq!(store.fingerprint().unwrap().unwrap(), Fingerprint::of(&b));
    assert_eq!(store.meta("study").unwrap().unwrap(), text_b);
}

/// The issue's test: N = 256 then N = 1024 from one store equals a fresh N = 1024 run bit for
/// bit, and the second run reuses every evaluation of the first.
#[test]
fn extending_256_to_1024_reuses_everything_and_equals_a_fresh_run() {
    let dir = scratch("extend");
    let path = dir.join("s.sqlite");
    let stop = AtomicBool::new(false);
    let (small, text) = ishigami(256, "");
    let first = run(&small, &text, Some(&path), 1, &Silent, &stop).unwrap();
    assert_eq!(first.run.evaluations_computed, 256 * 8);
    let (large, text) = ishigami(1024, "");
    let second = run(&large, &text, Some(&path), 2, &Silent, &stop).unwrap();
    assert_eq!(second.run.evaluations_reused, 256 * 8);
    assert_eq!(second.run.evaluations_computed, 1024 * 8 - 256 * 8);
    assert_eq!(comparable(&second), uninterrupted(&large));
    // A rerun computes nothing and still gives the same report.
    let third = run(&large, &text, Some(&path), 3, &Silent, &stop).unwrap();
    assert_eq!(third.run.evaluations_computed, 0);
    assert_eq!(comparable(&third), comparable(&second));
    // Turning second order off reuses the A, B and AB rows.
    let (first_order, text) = ishigami(1024, ", \"second_order\": false");
    let fo = run(&first_order, &text, Some(&path), 2, &Silent, &stop).unwrap();
    assert_eq!(fo.run.evaluations_computed, 0);
    assert_eq!(comparable(&fo), uninterrupted(&first_order));
}

#[test]
fn extending_a_scrambled_design_reuses_it_too() {
    let dir = scratch("scrambled");
    let path = dir.join("s.sqlite");
    let stop = AtomicBool::new(false);
    let extra = ", \"scramble\": true, \"skip_first\": false";
    let (small, text) = ishigami(64, extra);
    run(&small, &text, Some(&path), 2, &Silent, &stop).unwrap();
    let (large, text) = ishigami(256, extra);
    let r = run(&large, &text, Some(&path), 1, &Silent, &stop).unwrap();
    assert_eq!(r.run.evaluations_reused, 64 * 8);
    assert_eq!(comparable(&r), uninterrupted(&large));
}

/// A stopped run resumes where it stopped: nothing finished is recomputed and the report is
/// the uninterrupted one, whatever the thread counts of the pieces.
#[test]
fn interrupted_runs_resume_to_the_uninterrupted_report() {
    let dir = scratch("resume");
    let path = dir.join("s.sqlite");
    let (study, text) = ishigami(512, "");
    let total = study.evaluations();
    let mut done_before = 0;
    for (i, (after, threads)) in [(700, 2), (1200, 1), (1000, 3)].into_iter().enumerate() {
        let stop = AtomicBool::new(false);
        let observer = StopAfter {
            after,
            seen: AtomicUsize::new(0),
            stop: &stop,
        };
        let err = run(&study, &text, Some(&path), threads, &observer, &stop)
            .err()
            .unwrap_or_else(|| panic!("piece {i} finished"));
        let RunError::Interrupted {
            completed,
            total: t,
            stored_in,
            ..
        } = err
        else {
            panic!("piece {i}: {err}")
        };
        assert_eq!(t, total);
        assert!(stored_in.is_some());
        assert!(completed >= done_before + after, "piece {i}: {completed}");
        // Everything finished is in the store.
        assert_eq!(
            Store::open_read_only(&path).unwrap().len().unwrap(),
            completed
        );
        done_before = completed;
    }
    let stop = AtomicBool::new(false);
    let last = run(&study, &text, Some(&path), 2, &Silent, &stop).unwrap();
    assert_eq!(last.run.evaluations_reused, done_before);
    assert_eq!(last.run.evaluations_computed, total - done_before);
    assert_eq!(comparable(&last), uninterrupted(&study));
}

/// The same on the arm, with failed designs among the stored rows (two turns of each joint in
/// 50 ms: the integration of some designs fails, about 4 % of base rows): they are stored as
/// failures and not retried.
#[test]
fn a_small_arm_study_extends_and_resumes_to_the_same_report() {
    let dir = scratch("arm");
    let path = dir.join("s.sqlite");
    let stop = AtomicBool::new(false);
    let (small, text) = small_arm(32);
    let first = run(&small, &text, Some(&path), 2, &Silent, &stop).unwrap();
    let (large, text) = small_arm(64);
    let stop_mid = AtomicBool::new(false);
    let observer = StopAfter {
        after: 40,
        seen: AtomicUsize::new(0),
        stop: &stop_mid,
    };
    assert!(run(&large, &text, Some(&path), 1, &observer, &stop_mid).is_err());
    let r = run(&large, &text, Some(&path), 2, &Silent, &stop).unwrap();
    assert!(r.run.evaluations_reused >= first.run.evaluations_computed + 40);
    let fresh = uninterrupted(&large);
    assert_eq!(comparable(&r), fresh);
    assert!(fresh["sampling"]["failed"].as_u64().unwrap() > 0);
}

/// Truth: the uninterrupted run. A stored row changed behind flexsa's back (here its factor
/// values, through SQL, which keeps the file a valid database) no longer matches its checksum:
/// the next run names it, computes it again and gives the report of a run that never had it.
#[test]
fn a_stored_row_changed_by_hand_is_named_and_recomputed() {
    let dir = scratch("tampered");
    let path = dir.join("s.sqlite");
    let stop = AtomicBool::new(false);
    let (study, text) = ishigami(8, "");
    run(&study, &text, Some(&path), 2, &Silent, &stop).unwrap();
    rusqlite::Connection::open(&path)
        .unwrap()
        .execute(
            "UPDATE evaluations SET x = zeroblob(24) WHERE base_row = 3 AND block = 2",
            [],
        )
        .unwrap();
    let r = run(&study, &text, Some(&path), 2, &Silent, &stop).unwrap();
    assert_eq!(r.run.damaged_recomputed, ["base row 3, block AB_1"]);
    assert_eq!(r.run.evaluations_computed, 1);
    assert_eq!(comparable(&r), uninterrupted(&study));
    let store = Store::open_read_only(&path).unwrap();
    assert!(store.damaged().unwrap().is_empty());
}

/// The offsets of every occurrence of `needle` in `haystack`.
fn occurrences(haystack: &[u8], needle: &[u8]) -> Vec<usize> {
    haystack
        .windows(needle.len())
        .enumerate()
        .filter(|(_, w)| *w == needle)
        .map(|(i, _)| i)
        .collect()
}

/// Issue 32: bytes overwritten inside a stored output, in the file itself (SQLite's own
/// checks do not look inside a value, so the file stays a valid database). Truth: the row's
/// checksum. `status` names the row, `export` and `html` refuse the store naming it and the
/// command that recovers, and the next run computes it again to the uninterrupted report.
#[test]
fn bytes_corrupted_inside_a_stored_evaluation_are_never_reused() {
    let dir = scratch("corrupt");
    let path = dir.join("s.sqlite");
    let stop = AtomicBool::new(false);
    let (study, text) = ishigami(8, "");
    let first = run(&study, &text, Some(&path), 2, &Silent, &stop).unwrap();
    std::fs::write(dir.join("r.json"), first.to_json()).unwrap();
    // A record stores its columns one after the other: the factor values, then the outputs.
    let (x, y): (Vec<u8>, Vec<u8>) = {
        let conn = rusqlite::Connection::open(&path).unwrap();
        // Out of WAL mode, so that the file alone holds every page (this needs the only
        // connection: the run has closed its store).
        let mode: String = conn
            .query_row("PRAGMA journal_mode = DELETE", [], |r| r.get(0))
            .unwrap();
        assert_eq!(mode, "delete");
        conn.query_row(
            "SELECT x, y FROM evaluations WHERE base_row = 5 AND block = 0",
            [],
            |r| Ok((r.get(0)?, r.get(1)?)),
        )
        .unwrap()
    };
    // Early Sobol points repeat coordinates, so other blocks of the row can hold the same
    // record: each of them is damaged by the same bytes.
    let same: Vec<String> = {
        let conn = rusqlite::Connection::open(&path).unwrap();
        let mut stmt = conn
            .prepare("SELECT base_row, block FROM evaluations WHERE x = ?1 AND y = ?2 ORDER BY base_row, block")
            .unwrap();
        let rows = stmt
            .query_map([&x, &y], |r| Ok((r.get::<_, i64>(0)?, r.get::<_, i64>(1)?)))
            .unwrap();
        rows.map(|r| {
            let (row, code) = r.unwrap();
            let block = block_from_code(code, 3).unwrap();
            format!("base row {row}, block {}", flexsa::store::block_name(block))
        })
        .collect()
    };
    assert_eq!(same[0], "base row 5, block A");
    let mut bytes = std::fs::read(&path).unwrap();
    // Every copy of the record in the file (free pages may hold stale ones): one bit of the
    // output's mantissa flipped.
    let at = occurrences(&bytes, &[x.as_slice(), y.as_slice()].concat());
    assert!(!at.is_empty(), "the record is in the file");
    for a in at {
        bytes[a + x.len() + 3] ^= 0x10;
    }
    std::fs::write(&path, &bytes).unwrap();
    let check: String = rusqlite::Connection::open(&path)
        .unwrap()
        .query_row("PRAGMA quick_check", [], |r| r.get(0))
        .unwrap();
    assert_eq!(check, "ok", "SQLite does not see damage inside a value");

    let status = flexsa::store::status::status(&path).unwrap().to_string();
    assert!(
        status.contains(&format!("damaged: {} stored evaluations", same.len()))
            && status.contains(&same.join("; ")),
        "{status}"
    );
    let store = Store::open_read_only(&path).unwrap();
    let mut csv = Vec::new();
    let err = store.export_csv(&mut csv).unwrap_err().to_string();
    assert!(
        err.contains(&format!("{} stored evaluation", same.len()))
            && err.contains("base row 5, block A")
            && err.contains("flexsa run STUDY --store"),
        "{err}"
    );
    assert!(csv.is_empty(), "nothing is exported from a damaged store");
    let report: Value = serde_json::from_str(&first.to_json()).unwrap();
    let err = flexsa::report::html::Designs::load(&report, &path)
        .err()
        .expect("html refuses a damaged store");
    assert!(err.contains("base row 5, block A"), "{err}");
    drop(store);

    let r = run(&study, &text, Some(&path), 1, &Silent, &stop).unwrap();
    assert_eq!(r.run.damaged_recomputed, same);
    assert_eq!(r.run.evaluations_computed, same.len());
    assert_eq!(comparable(&r), comparable(&first));
    assert!(Store::open_read_only(&path)
        .unwrap()
        .damaged()
        .unwrap()
        .is_empty());
}

/// A store written before checksums (schema version 2: the column dropped again here) is
/// migrated on the next run: every row gets its checksum in the migration, is reused, and
/// verifies from then on.
#[test]
fn a_store_from_before_checksums_is_migrated_and_reused() {
    let dir = scratch("v2");
    let path = dir.join("s.sqlite");
    let stop = AtomicBool::new(false);
    let (study, text) = ishigami(8, "");
    let first = run(&study, &text, Some(&path), 2, &Silent, &stop).unwrap();
    rusqlite::Connection::open(&path)
        .unwrap()
        .execute_batch(
            "ALTER TABLE evaluations DROP COLUMN checksum; DROP TABLE designs;
             PRAGMA user_version = 2;",
        )
        .unwrap();
    let old = Store::open_read_only(&path).unwrap();
    assert_eq!(old.schema_version().unwrap(), 2);
    assert!(old.damaged().unwrap().is_empty(), "nothing to check yet");
    drop(old);
    let r = run(&study, &text, Some(&path), 2, &Silent, &stop).unwrap();
    assert_eq!(r.run.evaluations_computed, 0);
    assert!(r.run.damaged_recomputed.is_empty());
    assert_eq!(comparable(&r), comparable(&first));
    let store = Store::open_read_only(&path).unwrap();
    // The current schema (4: the optimisation stage's designs table).
    assert_eq!(store.schema_version().unwrap(), 4);
    assert!(store.damaged().unwrap().is_empty());
    let unsummed: i64 = rusqlite::Connection::open(&path)
        .unwrap()
        .query_row(
            "SELECT count(*) FROM evaluations WHERE checksum IS NULL",
            [],
            |r| r.get(0),
        )
        .unwrap();
    assert_eq!(unsummed, 0);
}

#[test]
fn the_store_is_committed_while_the_batch_runs() {
    // A slow evaluator: rows must reach the file before the batch ends.
    struct Slow;
    impl flexsa::batch::Evaluator for Slow {
        fn output_names(&self) -> &[&'static str] {
            &["y"]
        }
        fn evaluate(&self, x: &[f64], out: &mut [f64]) -> DesignStatus {
            std::thread::sleep(std::time::Duration::from_millis(2));
            out[0] = x[0];
            DesignStatus::Ok {
                flags: DesignFlags::default(),
            }
        }
    }
    let (study, text) = ishigami(64, "");
    let design = study.design().unwrap();
    let dir = scratch("live");
    let path = dir.join("s.sqlite");
    let mut store = Store::open(&path).unwrap();
    store
        .bind(
            &Fingerprint::of(&study),
            &text,
            &study.factor_names(),
            &["y"],
            false,
        )
        .unwrap();
    let failed = AtomicBool::new(false);
    let seen_midway = std::thread::scope(|s| {
        let rec = store.start_writer(s, design.layout(), &failed);
        let watcher = s.spawn(|| {
            std::thread::sleep(std::time::Duration::from_millis(700));
            Store::open_read_only(&path).unwrap().len().unwrap()
        });
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        pool.install(|| {
            flexsa::batch::evaluate_from(
                &Slow,
                design.points(),
                3,
                Checkpoint::new(design.layout().evaluations(), 1),
                &rec,
                &[&AtomicBool::new(false)],
            )
        });
        rec.finish().unwrap();
        watcher.join().unwrap()
    });
    // 512 designs at 2 ms take about 1 s; after 0.7 s the first commits are visible.
    assert!(seen_midway > 0, "nothing committed after 0.7 s");
    assert_eq!(Store::open_read_only(&path).unwrap().len().unwrap(), 512);
}

/// The optimisation stage's simulations (`designs`) round-trip bit for bit, failures with their
/// message; a damaged one is left out (simulated again); `--fresh` discards them with the
/// evaluations, so a store rebound to another study never replays the old study's.
#[test]
fn stage_simulations_round_trip_and_go_with_fresh() {
    let dir = scratch("designs");
    let path = dir.join("s.sqlite");
    let (study, text) = ishigami(8, "");
    let mut store = Store::open(&path).unwrap();
    let fp = Fingerprint::of(&study);
    store
        .bind(&fp, &text, &["x1", "x2", "x3"], &["y"], false)
        .unwrap();
    let ok = (
        vec![0.1, f64::MIN_POSITIVE, -0.0],
        Ok(vec![1.0 / 3.0, f64::NAN]),
    );
    let failed = (vec![0.2, 0.3, 0.4], Err("step size underflow".to_string()));
    for (x, outcome) in [&ok, &failed] {
        store.record_design(x, outcome).unwrap();
    }
    let loaded = store.load_designs().unwrap();
    assert_eq!(loaded.len(), 2);
    let (x, y) = loaded.iter().find(|(x, _)| x[0] == 0.1).unwrap();
    assert_eq!(
        x.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
        ok.0.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
    );
    let y = y.as_ref().unwrap();
    assert_eq!(y[0].to_bits(), (1.0f64 / 3.0).to_bits());
    assert!(y[1].is_nan());
    assert!(loaded
        .iter()
        .any(|(_, o)| o.as_ref().err().map(String::as_str) == Some("step size underflow")));
    drop(store);
    // A changed byte in a stored output: that row is no longer loaded.
    rusqlite::Connection::open(&path)
        .unwrap()
        .execute(
            "UPDATE designs SET y = zeroblob(16) WHERE status = 'ok'",
            [],
        )
        .unwrap();
    let mut store = Store::open(&path).unwrap();
    assert_eq!(store.load_designs().unwrap().len(), 1);
    store
        .bind(&fp, &text, &["x1", "x2", "x3"], &["y"], true)
        .unwrap();
    assert!(store.load_designs().unwrap().is_empty());
}
