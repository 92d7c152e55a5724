//! Killing and signalling a real `flexsa run` (issue 9): SIGKILL at several points, SIGTERM,
//! SIGINT and SIGHUP mid-batch, a signal during the analysis, and a second signal; each rerun
//! resumes, and the final report equals an uninterrupted run's bit for bit (apart from `run`
//! and `provenance`).

mod common;

use std::path::Path;
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

use serde_json::{json, Value};

fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_flexsa")
}

fn scratch(name: &str) -> common::Scratch {
    common::scratch("kill", name)
}

/// A small arm study: N = 32, second order, 448 simulations (about a second on one thread);
/// the tests that stop it several times use N = 64.
fn arm_study(settle: &str) -> Value {
    let f = |name: &str, min: f64, max: f64| json!({ "name": name, "min": min, "max": max, "unit": "cm" });
    json!({
        "name": "killed",
        "model": { "type": "flexible_arm", "fixed": { "settle": settle } },
        "factors": [f("L1", 20.0, 140.0), f("T1", 0.1, 0.4), f("W1", 4.0, 7.0),
                    f("L2", 20.0, 140.0), f("T2", 0.1, 0.4), f("W2", 4.0, 7.0)],
        "outputs": [{ "name": "ve", "scale": "log10" }, { "name": "md", "scale": "log10" }],
        "sampling": { "base_samples": 32, "seed": 3 },
        "analysis": { "bootstrap": 200 },
        "report": { "ratio_bins": 4 }
    })
}

fn start(dir: &Path, args: &[&str]) -> Child {
    Command::new(bin())
        .args(args)
        .current_dir(dir)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the binary starts")
}

fn finish(child: Child) -> Output {
    child.wait_with_output().unwrap()
}

/// Committed rows in the store (0 while it does not exist or cannot be read yet).
fn stored(path: &Path) -> usize {
    let Ok(conn) =
        rusqlite::Connection::open_with_flags(path, rusqlite::OpenFlags::SQLITE_OPEN_READ_ONLY)
    else {
        return 0;
    };
    conn.query_row("SELECT count(*) FROM evaluations", [], |r| {
        r.get::<_, i64>(0)
    })
    .map_or(0, |n| n as usize)
}

/// Waits until the store holds at least `rows` rows or the child exits; true if it got there.
fn wait_for_rows(child: &mut Child, store: &Path, rows: usize) -> bool {
    let deadline = Instant::now() + Duration::from_secs(120);
    while Instant::now() < deadline {
        if stored(store) >= rows {
            return true;
        }
        if child.try_wait().unwrap().is_some() {
            return false;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    panic!("no progress in 120 s");
}

fn signal(child: &Child, name: &str) {
    let ok = Command::new("kill")
        .args([&format!("-{name}"), &child.id().to_string()])
        .status()
        .unwrap()
        .success();
    assert!(ok, "kill -{name}");
}

fn comparable(path: &Path) -> Value {
    let mut v: Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let o = v.as_object_mut().unwrap();
    o.remove("run").unwrap();
    o.remove("provenance").unwrap();
    v
}

/// The uninterrupted report of `study` (in its own directory, no store, 2 threads).
fn reference(dir: &Path, study: &Value) -> Value {
    let own = dir.join("reference");
    std::fs::create_dir_all(&own).unwrap();
    std::fs::write(own.join("s.json"), study.to_string()).unwrap();
    let o = Command::new(bin())
        .args([
            "run",
            "s.json",
            "-q",
            "--no-store",
            "--threads",
            "2",
            "-o",
            "r.json",
        ])
        .current_dir(&own)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    comparable(&own.join("r.json"))
}

#[test]
fn sigkill_at_several_points_then_resume_gives_the_uninterrupted_report() {
    let dir = scratch("sigkill");
    // 896 simulations: the commits lag the batch by up to half a second, so each kill must
    // leave plenty for the next.
    let mut study = arm_study("2 s");
    study["sampling"]["base_samples"] = json!(64);
    std::fs::write(dir.join("s.json"), study.to_string()).unwrap();
    let store = dir.join("killed.flexsa.sqlite");
    let args = ["run", "s.json", "-q", "--threads", "1"];
    // At once (before or while the store is created), then three times after 20 rows more.
    let mut child = start(&dir, &args);
    std::thread::sleep(Duration::from_millis(20));
    child.kill().unwrap();
    finish(child);
    let mut before = stored(&store);
    for _ in 0..3 {
        let rows = stored(&store) + 20;
        let mut child = start(&dir, &args);
        let reached = wait_for_rows(&mut child, &store, rows);
        let _ = child.kill();
        let o = finish(child);
        assert!(
            reached,
            "the run ended before {rows} rows: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        let now = stored(&store);
        assert!(
            now >= rows && now >= before,
            "{now} rows after the kill at {rows}"
        );
        before = now;
        assert!(!dir.join("killed.report.json").exists());
    }
    let o = Command::new(bin())
        .args(["run", "s.json", "-q", "--threads", "2"])
        .current_dir(&dir)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let r: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("killed.report.json")).unwrap())
            .unwrap();
    assert_eq!(
        r["run"]["evaluations_reused"].as_u64().unwrap() as usize,
        before
    );
    assert_eq!(
        r["run"]["evaluations_computed"].as_u64().unwrap() as usize,
        896 - before
    );
    assert_eq!(
        comparable(&dir.join("killed.report.json")),
        reference(&dir, &study)
    );
    // No temporary files are left behind by the kills.
    let leftovers: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with(".flexsa-tmp"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
}

/// SIGTERM, SIGINT and SIGHUP stop after the simulations in flight, keep everything finished
/// in the store, say how to resume, and exit with 128 + the signal.
#[test]
fn termination_signals_stop_cleanly_and_say_how_to_resume() {
    let dir = scratch("signals");
    // Twice the designs, each simulated for longer: the store's commits lag the batch by up to
    // half a second, so each stop must leave plenty for the next.
    let mut study = arm_study("2 s");
    study["sampling"]["base_samples"] = json!(64);
    std::fs::write(dir.join("s.json"), study.to_string()).unwrap();
    let store = dir.join("killed.flexsa.sqlite");
    let args = ["run", "s.json", "-q", "--threads", "1"];
    for (name, code) in [("TERM", 143), ("INT", 130), ("HUP", 129)] {
        // Rows committed by this run itself: its handlers are installed by then.
        let rows = stored(&store) + 20;
        let mut child = start(&dir, &args);
        assert!(
            wait_for_rows(&mut child, &store, rows),
            "SIG{name}: finished too early"
        );
        signal(&child, name);
        let o = finish(child);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(code), "SIG{name}: {err}");
        assert!(
            err.contains(&format!(
                "SIG{name}: stopping after the simulations in progress"
            )),
            "{err}"
        );
        assert!(
            err.contains("to resume, run: flexsa run s.json -q --threads 1"),
            "{err}"
        );
        // The message's count is what the store holds: nothing finished was lost.
        let finished: usize = err
            .split("evaluations finished")
            .next()
            .and_then(|s| s.split(": ").last())
            .and_then(|s| s.split(" of ").next())
            .and_then(|s| s.trim().parse().ok())
            .unwrap_or_else(|| panic!("no count in: {err}"));
        assert_eq!(stored(&store), finished, "{err}");
        assert!(
            err.contains("all of them kept in the store killed.flexsa.sqlite"),
            "{err}"
        );
    }
    let o = Command::new(bin())
        .args(["run", "s.json", "-q"])
        .current_dir(&dir)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        comparable(&dir.join("killed.report.json")),
        reference(&dir, &study)
    );
}

/// A second signal does not wait for the simulations in flight (here the first one takes
/// seconds: 5000 s of settling ends at the step limit, 2 million steps, which take about 1.7 s
/// per design in the geometrically exact formulation; with assumed modes, 0.45 s, the
/// simulation in flight at the first signal sometimes ended within the 30 ms before the second,
/// and the run stopped as after one signal).
#[test]
fn a_second_signal_aborts_at_once() {
    let dir = scratch("twice");
    let mut study = arm_study("5000 s");
    study["model"]["fixed"]["formulation"] = json!("geometrically_exact");
    std::fs::write(dir.join("s.json"), study.to_string()).unwrap();
    let store = dir.join("killed.flexsa.sqlite");
    let mut child = start(&dir, &["run", "s.json", "-q", "--threads", "1"]);
    // The store is opened after the handlers are installed.
    let deadline = Instant::now() + Duration::from_secs(60);
    while !store.exists() {
        assert!(child.try_wait().unwrap().is_none(), "the run ended");
        assert!(Instant::now() < deadline, "no store after 60 s");
        std::thread::sleep(Duration::from_millis(5));
    }
    // Well into the first simulation, which takes seconds.
    std::thread::sleep(Duration::from_millis(600));
    signal(&child, "INT");
    std::thread::sleep(Duration::from_millis(30));
    signal(&child, "INT");
    let o = finish(child);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(130), "{err}");
    assert!(err.contains("SIGINT again: aborting"), "{err}");
    assert!(!err.contains("to resume"), "{err}");
}

/// Ctrl-C during the analysis stops it (every evaluation is already stored), and the rerun
/// analyses without computing anything.
#[test]
fn a_signal_during_the_analysis_stops_it() {
    let dir = scratch("analysis");
    // Many cheap evaluations and a long bootstrap: seconds of analysis after milliseconds of
    // evaluation.
    let study = json!({
        "name": "long_analysis",
        "model": { "type": "ishigami" },
        "factors": [
            { "name": "x1", "min": -3.0, "max": 3.0 },
            { "name": "x2", "min": -3.0, "max": 3.0 },
            { "name": "x3", "min": -3.0, "max": 3.0 }
        ],
        "outputs": ["y"],
        "sampling": { "base_samples": 16384, "seed": 1 },
        "analysis": { "bootstrap": 20000 }
    });
    std::fs::write(dir.join("s.json"), study.to_string()).unwrap();
    let store = dir.join("long_analysis.flexsa.sqlite");
    let mut child = start(&dir, &["run", "s.json", "-q"]);
    assert!(
        wait_for_rows(&mut child, &store, 16384 * 8),
        "finished before the analysis"
    );
    std::thread::sleep(Duration::from_millis(300));
    let sent = Instant::now();
    signal(&child, "INT");
    let o = finish(child);
    let waited = sent.elapsed();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(130), "{err}");
    assert!(
        err.contains("stopped during the analysis; all 131072 evaluations are kept in the store"),
        "{err}"
    );
    assert!(!dir.join("long_analysis.report.json").exists());
    // It stopped, rather than finishing the bootstrap (which takes far longer than this).
    assert!(waited < Duration::from_secs(2), "{waited:?}");
}
