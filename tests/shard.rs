//! Shards, merge and status (issue 10), through the command line on cheap models: the
//! Ishigami function and a small arm study with failing designs. The truth throughout is the
//! single-machine run: shards merged and analysed must give its report, bit for bit apart
//! from `run` and `provenance`. Bad input (shard specs, Slurm variables, stores of other
//! studies or versions, damaged files) is refused with exit 2 (1 for a run-time condition)
//! and a message naming the file or option, and leaves no merged store behind.

mod common;

use std::path::Path;
use std::process::{Command, Output, Stdio};

use serde_json::{json, Value};

const SLURM_VARS: [&str; 5] = [
    "SLURM_ARRAY_TASK_ID",
    "SLURM_ARRAY_TASK_MIN",
    "SLURM_ARRAY_TASK_MAX",
    "SLURM_ARRAY_TASK_COUNT",
    "SLURM_ARRAY_TASK_STEP",
];

fn scratch(name: &str) -> common::Scratch {
    common::scratch("shard", name)
}

/// Runs flexsa in `dir` with `env` set and no Slurm variables otherwise.
fn flexsa_env(dir: &Path, args: &[&str], env: &[(&str, &str)]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_flexsa"));
    c.args(args).current_dir(dir).stdin(Stdio::null());
    for v in SLURM_VARS {
        c.env_remove(v);
    }
    for (k, v) in env {
        c.env(k, v);
    }
    c.output().expect("the binary runs")
}

fn flexsa(dir: &Path, args: &[&str]) -> Output {
    flexsa_env(dir, args, &[])
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// Runs and expects success.
fn ok(dir: &Path, args: &[&str]) -> Output {
    let o = flexsa(dir, args);
    assert!(o.status.success(), "flexsa {args:?}: {}", stderr(&o));
    o
}

/// Runs and expects exit `code` with `needle` in the message.
fn refused(dir: &Path, args: &[&str], env: &[(&str, &str)], code: i32, needle: &str) -> String {
    let o = flexsa_env(dir, args, env);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(code), "flexsa {args:?}: {e}");
    assert!(
        e.contains(needle),
        "flexsa {args:?}: {e:?} lacks {needle:?}"
    );
    assert!(!e.contains("panicked"), "{e}");
    e
}

/// The shared small Ishigami study with seed `seed`.
fn ishigami(n: usize, seed: u64) -> Value {
    let mut v = common::studies::ishigami(n);
    v["sampling"]["seed"] = json!(seed);
    v
}

/// A small arm study on a violent manoeuvre (two turns of each joint in 50 ms): the integration
/// of some designs fails (about 4 % of base rows), and they must be counted the same way.
fn small_arm() -> Value {
    let f = |name: &str, min: f64, max: f64| json!({ "name": name, "min": min, "max": max, "unit": "cm" });
    json!({
        "name": "arm",
        "model": { "type": "flexible_arm", "fixed": { "settle": "0.5 s", "theta_end": "720,720", "duration": "50 ms" } },
        "factors": [f("L1", 20.0, 140.0), f("T1", 0.1, 0.4), f("W1", 4.0, 7.0), f("L2", 20.0, 140.0),
                    f("T2", 0.1, 0.4),
                    f("W2", 4.0, 7.0)],
        "outputs": [{ "name": "ve", "scale": "log10" }, "md"],
        "sampling": { "base_samples": 32, "seed": 7 },
        "analysis": { "bootstrap": 200 },
        "report": { "ratio_bins": 4 }
    })
}

fn write_study(dir: &Path, file: &str, study: &Value) {
    std::fs::write(dir.join(file), study.to_string()).unwrap();
}

/// A report without the two sections that say how and when it was made.
fn comparable(path: &Path) -> Value {
    let mut v: Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let o = v.as_object_mut().unwrap();
    o.remove("run").expect("a run section");
    o.remove("provenance").expect("a provenance section");
    v
}

fn shard_store(name: &str, i: usize, n: usize) -> String {
    format!("{name}.shard-{i}-of-{n}.flexsa.sqlite")
}

/// Shards `0..n` of `study.json` in `dir`, on alternating thread counts.
fn run_shards(dir: &Path, name: &str, n: usize) -> Vec<String> {
    (0..n)
        .map(|i| {
            let spec = format!("{i}/{n}");
            let threads = if i % 2 == 0 { "1" } else { "2" };
            let o = ok(
                dir,
                &[
                    "run",
                    "study.json",
                    "--shard",
                    &spec,
                    "--threads",
                    threads,
                    "-q",
                ],
            );
            assert!(
                stderr(&o).contains(&format!("shard {spec}")),
                "{}",
                stderr(&o)
            );
            shard_store(name, i, n)
        })
        .collect()
}

fn sql(path: &Path, statement: &str) {
    let conn = rusqlite::Connection::open(path).unwrap();
    conn.execute_batch(statement).unwrap();
}

/// Truth: the single-machine run. Shards on 1 and 2 threads, merged, analysed with nothing
/// computed, give its report; a shard rerun reuses everything; `status` says complete.
#[test]
fn merged_shards_analyse_to_the_single_machine_report() {
    for (label, study, name, shards) in [
        ("ishigami", ishigami(256, 1), "ishi", 3),
        ("arm", small_arm(), "arm", 4),
    ] {
        let dir = scratch(&format!("same-{label}"));
        write_study(&dir, "study.json", &study);
        ok(
            &dir,
            &[
                "run",
                "study.json",
                "--no-store",
                "-o",
                "single.json",
                "--threads",
                "2",
                "-q",
            ],
        );
        let stores = run_shards(&dir, name, shards);
        // No report from a shard.
        assert!(!dir.join(format!("{name}.report.json")).exists());
        let again = ok(
            &dir,
            &["run", "study.json", "--shard", &format!("1/{shards}"), "-q"],
        );
        assert!(
            stderr(&again).contains("(0 computed, "),
            "{}",
            stderr(&again)
        );
        let mut args = vec!["merge", "-o", "merged.sqlite"];
        args.extend(stores.iter().map(String::as_str));
        let m = ok(&dir, &args);
        assert!(
            stderr(&m).contains("every design is there"),
            "{}",
            stderr(&m)
        );
        let designs = comparable(&dir.join("single.json"))["sampling"]["evaluations"]
            .as_u64()
            .unwrap();
        let st = stdout(&ok(&dir, &["status", "merged.sqlite"]));
        assert!(
            st.contains(&format!("{designs} of {designs} designs finished")),
            "{st}"
        );
        assert!(st.contains(" 0 missing"), "{st}");
        assert_eq!(st.matches("  shard ").count(), shards, "{st}");
        let a = ok(
            &dir,
            &[
                "run",
                "study.json",
                "--store",
                "merged.sqlite",
                "-o",
                "merged.json",
                "-q",
            ],
        );
        assert!(
            stderr(&a).contains(&format!("(0 computed, {designs} reused from the store")),
            "{}",
            stderr(&a)
        );
        assert_eq!(
            comparable(&dir.join("merged.json")),
            comparable(&dir.join("single.json")),
            "{label}"
        );
        if label == "arm" {
            let failed = comparable(&dir.join("single.json"))["sampling"]["failed"]
                .as_u64()
                .unwrap();
            assert!(failed > 0, "the arm study is meant to have failed designs");
            assert!(st.contains(&format!(", {failed} failed,")), "{st}");
        }
    }
}

/// Truth: a copy of a shard is the same evaluations (kept once); one output changed by hand
/// is damage (its checksum), refused with exit 2; one changed with a matching checksum is a
/// disagreement, named by design and files (exit 1); no merged store is left.
#[test]
fn duplicates_must_agree_bit_for_bit() {
    let dir = scratch("duplicates");
    write_study(&dir, "study.json", &ishigami(64, 1));
    let stores = run_shards(&dir, "ishi", 2);
    std::fs::copy(dir.join(&stores[0]), dir.join("copy.sqlite")).unwrap();
    let m = ok(
        &dir,
        &[
            "merge",
            "-o",
            "m.sqlite",
            &stores[0],
            "copy.sqlite",
            &stores[1],
        ],
    );
    assert!(
        stderr(&m).contains("512 evaluations (256 found in two stores, identical)"),
        "{}",
        stderr(&m)
    );
    // One output of base row 5, block AB_2 (code 3) changed in the copy: its checksum no
    // longer matches, and the copy is refused as damaged (exit 2) before anything is merged.
    sql(
        &dir.join("copy.sqlite"),
        "UPDATE evaluations SET y = zeroblob(8) WHERE base_row = 5 AND block = 3;",
    );
    let merge_copy = [
        "merge",
        "-o",
        "m2.sqlite",
        &stores[0],
        "copy.sqlite",
        &stores[1],
    ];
    refused(
        &dir,
        &merge_copy,
        &[],
        2,
        "store copy.sqlite: 1 stored evaluation is damaged (its checksum does not match its values: base row 5, block AB_2)",
    );
    // The same change with a checksum that matches it (a row that is intact but other than
    // the first input's): a disagreement.
    let conn = rusqlite::Connection::open(dir.join("copy.sqlite")).unwrap();
    let row = conn
        .query_row(
            "SELECT x, y, status, outside_small_deflection, above_yield FROM evaluations
             WHERE base_row = 5 AND block = 3",
            [],
            |r| {
                Ok((
                    r.get::<_, Vec<u8>>(0)?,
                    r.get::<_, Vec<u8>>(1)?,
                    r.get::<_, String>(2)?,
                    r.get::<_, i64>(3)?,
                    r.get::<_, i64>(4)?,
                ))
            },
        )
        .unwrap();
    let forged = flexsa::store::checksum::Columns {
        base_row: 5,
        block: 3,
        x: &row.0,
        y: &row.1,
        status: &row.2,
        failure_kind: None,
        error: None,
        outside_small_deflection: row.3,
        above_yield: row.4,
    }
    .checksum();
    conn.execute(
        "UPDATE evaluations SET checksum = ?1 WHERE base_row = 5 AND block = 3",
        [forged],
    )
    .unwrap();
    drop(conn);
    let e = refused(&dir, &merge_copy, &[], 1, "base row 5, block AB_2:");
    assert!(
        e.contains(&stores[0]) && e.contains("copy.sqlite") && e.contains("outputs differ"),
        "{e}"
    );
    assert!(!dir.join("m2.sqlite").exists());
}

/// Truth: the shard definition (contiguous base rows): without shard 1 of 3 its base rows
/// are missing, and one deleted design is named by base row and block.
#[test]
fn missing_designs_are_listed() {
    let dir = scratch("missing");
    write_study(&dir, "study.json", &ishigami(64, 1));
    let stores = run_shards(&dir, "ishi", 3);
    // Shard 1/3 is base rows 21..42; base row 3 loses its B (code 1).
    sql(
        &dir.join(&stores[0]),
        "DELETE FROM evaluations WHERE base_row = 3 AND block = 1;",
    );
    let e = refused(
        &dir,
        &["merge", "-o", "m.sqlite", &stores[0], &stores[2]],
        &[],
        1,
        "lacks 169 of the study's 512 designs",
    );
    assert!(
        e.contains("base row 3, B (1); base rows 21 to 41, every design (168)"),
        "{e}"
    );
    // The merged store is written, and says the same.
    let st = stdout(&ok(&dir, &["status", "m.sqlite"]));
    assert!(
        st.contains("343 of 512 designs finished: 343 done, 0 failed, 169 missing"),
        "{st}"
    );
    assert!(
        st.contains("base rows 0 to 20: 167 of 168 designs finished"),
        "{st}"
    );
    assert!(
        st.contains("base rows 21 to 41, every design (168)"),
        "{st}"
    );
    // The analysis computes exactly what is missing.
    let a = ok(&dir, &["run", "study.json", "--store", "m.sqlite", "-q"]);
    assert!(
        stderr(&a).contains("(169 computed, 343 reused"),
        "{}",
        stderr(&a)
    );
}

/// Stores that cannot be merged: exit 2 naming the file and what is wrong, nothing written.
#[test]
fn merge_refuses_what_is_not_the_same_study_or_not_a_store() {
    let dir = scratch("refuse");
    write_study(&dir, "study.json", &ishigami(256, 1));
    let stores = run_shards(&dir, "ishi", 2);
    let s0 = stores[0].as_str();
    let other = dir.join("other");
    std::fs::create_dir(&other).unwrap();
    write_study(&other, "study.json", &ishigami(256, 2));
    ok(&other, &["run", "study.json", "--shard", "1/2", "-q"]);
    std::fs::copy(other.join(&stores[1]), dir.join("seed2.sqlite")).unwrap();
    write_study(&other, "study.json", &ishigami(128, 1));
    ok(
        &other,
        &["run", "study.json", "--shard", "1/2", "--fresh", "-q"],
    );
    std::fs::copy(other.join(&stores[1]), dir.join("n128.sqlite")).unwrap();
    let copy = |to: &str| {
        std::fs::copy(dir.join(s0), dir.join(to)).unwrap();
        dir.join(to)
    };
    // A store of the model version before this one.
    let this_version = format!("\"model_version\":{}", flexsa::MODEL_VERSION);
    let older_version = format!("\"model_version\":{}", flexsa::MODEL_VERSION - 1);
    sql(
        &copy("model0.sqlite"),
        &format!(
            "UPDATE meta SET value = replace(value, '{this_version}', '{older_version}') WHERE key = 'fingerprint_parts';
         UPDATE meta SET value = 'older' WHERE key = 'fingerprint';"
        ),
    );
    sql(
        &copy("version.sqlite"),
        "UPDATE meta SET value = '0.0.1' WHERE key = 'flexsa_version';",
    );
    std::fs::write(dir.join("notes.txt"), "not a store\n").unwrap();
    sql(
        &dir.join("plain.sqlite"),
        "CREATE TABLE t (x); INSERT INTO t VALUES (1);",
    );
    let truncated = copy("truncated.sqlite");
    let len = std::fs::metadata(&truncated).unwrap().len();
    assert!(
        len > 3 * 4096,
        "the store must span several pages ({len} bytes)"
    );
    std::fs::OpenOptions::new()
        .write(true)
        .open(&truncated)
        .unwrap()
        .set_len(len / 2)
        .unwrap();
    let corrupted = copy("corrupted.sqlite");
    let mut bytes = std::fs::read(&corrupted).unwrap();
    for b in &mut bytes[2 * 4096..3 * 4096] {
        *b = 0xA5;
    }
    std::fs::write(&corrupted, bytes).unwrap();
    std::fs::write(dir.join("exists.sqlite"), "").unwrap();
    let cases: [(&[&str], i32, &str); 13] = [
        (
            &[s0, "seed2.sqlite"],
            2,
            "seed2.sqlite: holds another study than",
        ),
        (&[s0, "seed2.sqlite"], 2, "seed: store 2, study 1"),
        (&[s0, "model0.sqlite"], 2, "model_version"),
        (
            &[s0, "version.sqlite"],
            2,
            "version.sqlite: was made by flexsa 0.0.1",
        ),
        (
            &[s0, "n128.sqlite"],
            2,
            "n128.sqlite: sampling.base_samples is 128 here and 256",
        ),
        (&[s0, "notes.txt"], 2, "notes.txt is not a flexsa store"),
        (
            &[s0, "plain.sqlite"],
            2,
            "plain.sqlite is not a flexsa store",
        ),
        (
            &[s0, "truncated.sqlite"],
            2,
            "store truncated.sqlite is damaged",
        ),
        (
            &[s0, "corrupted.sqlite"],
            2,
            "store corrupted.sqlite is damaged",
        ),
        (&[s0, "absent.sqlite"], 2, "absent.sqlite: does not exist"),
        (&[s0, s0], 2, "is given twice"),
        (
            &[s0, "x.flexsa.sqlite-wal"],
            2,
            "give x.flexsa.sqlite itself",
        ),
        (&[s0], 2, "-o exists.sqlite: exists"),
    ];
    for (inputs, code, needle) in cases {
        let out = if needle.starts_with("-o exists") {
            "exists.sqlite"
        } else {
            "m.sqlite"
        };
        let mut args = vec!["merge", "-o", out];
        args.extend(inputs);
        refused(&dir, &args, &[], code, needle);
        assert!(
            !dir.join("m.sqlite").exists(),
            "{needle}: a merged store was left"
        );
    }
    // status names a damaged or foreign file the same way.
    refused(
        &dir,
        &["status", "truncated.sqlite"],
        &[],
        2,
        "truncated.sqlite",
    );
    refused(
        &dir,
        &["status", "notes.txt"],
        &[],
        2,
        "notes.txt is not a flexsa store",
    );
}

/// `--shard` values and stores that cannot be a shard: exit 2 before any work, no store made.
#[test]
fn shard_specs_and_slurm_variables_are_checked_up_front() {
    let dir = scratch("specs");
    write_study(&dir, "study.json", &ishigami(64, 1));
    let run = |spec: &'static str| vec!["run", "study.json", "--shard", spec];
    let contiguous = [
        ("SLURM_ARRAY_TASK_ID", "5"),
        ("SLURM_ARRAY_TASK_MIN", "4"),
        ("SLURM_ARRAY_TASK_MAX", "7"),
        ("SLURM_ARRAY_TASK_COUNT", "4"),
    ];
    let gap = [
        ("SLURM_ARRAY_TASK_ID", "2"),
        ("SLURM_ARRAY_TASK_MIN", "0"),
        ("SLURM_ARRAY_TASK_MAX", "2"),
        ("SLURM_ARRAY_TASK_COUNT", "2"),
    ];
    let cases: [(Vec<&str>, &[(&str, &str)], &str); 8] = [
        (
            run("4/4"),
            &[],
            "--shard 4/4: shard index 4 is out of range: with 4 shards it is 0 to 3",
        ),
        (
            run("0/0"),
            &[],
            "--shard 0/0: the number of shards is 0; it must be at least 1",
        ),
        (run("first"), &[], "--shard first: expected I/N"),
        (
            run("0/65"),
            &[],
            "--shard 0/65: 65 shards but the study has 64 base rows",
        ),
        (
            run("slurm"),
            &[],
            "--shard slurm: SLURM_ARRAY_TASK_ID is not set",
        ),
        (
            run("slurm"),
            &gap,
            "the array is not contiguous: tasks 0 to 2 but 2 of them",
        ),
        (
            vec!["run", "study.json", "--shard", "0/2", "-o", "r.json"],
            &[],
            "cannot be used with",
        ),
        (
            vec!["run", "study.json", "--shard", "0/2", "--no-store"],
            &[],
            "cannot be used with",
        ),
    ];
    for (args, env, needle) in cases {
        refused(&dir, &args, env, 2, needle);
    }
    let names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names, ["study.json"], "a refused shard left files");
    // A contiguous array from 4: task 5 is shard 1/4.
    let o = flexsa_env(&dir, &run("slurm"), &contiguous);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(dir.join(shard_store("ishi", 1, 4)).exists());
    // A shard's store is its own.
    let s1 = shard_store("ishi", 1, 4);
    refused(
        &dir,
        &["run", "study.json", "--shard", "2/4", "--store", &s1],
        &[],
        2,
        "holds shard 1/4 of its study, not shard 2/4",
    );
    ok(
        &dir,
        &["run", "study.json", "--store", "whole.sqlite", "-q"],
    );
    refused(
        &dir,
        &[
            "run",
            "study.json",
            "--shard",
            "2/4",
            "--store",
            "whole.sqlite",
        ],
        &[],
        2,
        "holds evaluations of a whole run, not of a shard",
    );
}

/// Truth: the throughput's definition. Designs finished every 0.5 s (2 per second) with an
/// idle hour in between: 2.00 evaluations/s, the hour left out, and the designs left at that
/// rate. A store of schema version 1 (no times) opens, migrates, and says the rate is unknown.
#[test]
fn status_reports_throughput_from_stored_times() {
    let dir = scratch("status");
    write_study(&dir, "study.json", &ishigami(64, 1));
    ok(&dir, &["run", "study.json", "--shard", "0/2", "-q"]);
    let store = dir.join(shard_store("ishi", 0, 2));
    // 256 designs; 40 deleted (missing), the rest finished 0.5 s apart, an hour's gap midway.
    sql(
        &store,
        "DELETE FROM evaluations WHERE base_row >= 27;
         UPDATE evaluations SET finished_at =
           (SELECT 0.5 * count(*) FROM evaluations e
             WHERE e.base_row * 8 + e.block < evaluations.base_row * 8 + evaluations.block)
           + CASE WHEN base_row >= 10 THEN 3600 ELSE 0 END;",
    );
    let st = stdout(&ok(&dir, &["status", store.to_str().unwrap()]));
    assert!(st.contains("shard 0/2 (base rows 0 to 31)"), "{st}");
    assert!(
        st.contains("216 of 256 designs finished: 216 done, 0 failed, 40 missing"),
        "{st}"
    );
    // 215 gaps of 0.5 s counted (107.5 s), the 3600.5 s one left out; 40 left / 2 per s = 20 s.
    assert!(st.contains("throughput: 2.00 evaluations/s over 1 min 47 s of work; about 20.0 s left at that rate"), "{st}");
    assert!(st.contains("base rows 27 to 31, every design (40)"), "{st}");
    assert!(st.contains("no run is writing it now"), "{st}");
    // Back to schema version 1: no finished_at column (nor the later tables).
    sql(
        &store,
        "ALTER TABLE evaluations DROP COLUMN checksum; DROP TABLE designs;
         ALTER TABLE evaluations DROP COLUMN finished_at; PRAGMA user_version = 1;",
    );
    let st = stdout(&ok(&dir, &["status", store.to_str().unwrap()]));
    assert!(st.contains("throughput unknown"), "{st}");
    // A run migrates it (additively) and resumes.
    let o = ok(&dir, &["run", "study.json", "--shard", "0/2", "-q"]);
    assert!(
        stderr(&o).contains("40 computed, 216 reused"),
        "{}",
        stderr(&o)
    );
    let conn = rusqlite::Connection::open(&store).unwrap();
    let (version, timed): (i64, i64) = (
        conn.query_row("PRAGMA user_version", [], |r| r.get(0))
            .unwrap(),
        conn.query_row("SELECT count(finished_at) FROM evaluations", [], |r| {
            r.get(0)
        })
        .unwrap(),
    );
    // Migrated to the current schema (4: the optimisation stage's designs table).
    assert_eq!((version, timed), (4, 40));
}
