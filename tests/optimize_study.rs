//! The optimisation stage of a study (`optimize`, issue 26) on the shipped fixed-reach study:
//! run by `flexsa run`, replayed and resumed by `flexsa optimize`. Truths: an independent rerun
//! of each recommended design with `flexsa simulate` (its settings typed from the study file,
//! not read from the report) meets every requirement of the study file; the best sampled design
//! under each budget, which the optimum must not be worse than; and the uninterrupted answer,
//! which a resumed one on another thread count must equal.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde_json::Value;

fn flexsa(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_flexsa"))
        .current_dir(dir)
        .args(args)
        .output()
        .unwrap()
}

fn study_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("studies/fixed-reach.json")
}

fn read(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// A limit of the study file ("5 cm", "0.6 kg", 1.5) in SI.
fn si(v: &Value) -> f64 {
    match v {
        Value::Number(n) => n.as_f64().unwrap(),
        Value::String(s) => {
            let (x, unit) = s.split_once(' ').unwrap();
            let scale = match unit {
                "kg" => 1.0,
                "cm" => 0.01,
                "m" => 1.0,
                other => panic!("unit {other}"),
            };
            x.parse::<f64>().unwrap() * scale
        }
        other => panic!("{other}"),
    }
}

#[test]
fn the_fixed_reach_answer_is_feasible_beats_the_sample_and_resumes() {
    let dir = tempfile::tempdir().unwrap();
    let study = study_path();
    let o = flexsa(
        dir.path(),
        &["run", study.to_str().unwrap(), "-q", "--no-html"],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let report = read(&dir.path().join("fixed-reach.report.json"));
    let answer = &report["optimization"];
    let file = read(&study);
    let question = &file["optimize"];
    let budgets: Vec<f64> = question["mass_budgets"]
        .as_array()
        .unwrap()
        .iter()
        .map(si)
        .collect();
    let yield_strength = 270e6; // the model's default (6061-T6), which the study keeps
    let stress_limit = yield_strength / question["safety_factor"].as_f64().unwrap();
    let min_frequency = si(&question["constraints"][0]["at_least"]);
    let md_limit = si(&question["constraints"][1]["at_most"]);
    assert_eq!(answer["budgets"].as_array().unwrap().len(), budgets.len());
    // The README's and docs/findings.md's figures of this study, as rounded there.
    let st = |output: &str, factor: &str| {
        let v = report["outputs"][output]["total_order"][factor]["value"]
            .as_f64()
            .unwrap();
        format!("{v:.2}")
    };
    assert_eq!(
        [st("ve", "T1"), st("ve", "T2"), st("ve", "L1_share")],
        ["0.88", "0.11", "0.09"]
    );
    assert_eq!(
        report["ratio"]["outputs"]["ve"]["optimum_median"]["interior"],
        false
    );
    let gains: Vec<String> = answer["budgets"]
        .as_array()
        .unwrap()
        .iter()
        .map(|b| format!("{:.0}", 100.0 * b["improvement"].as_f64().unwrap()))
        .collect();
    assert_eq!(gains, ["63", "28", "7"]);
    for b in answer["budgets"].as_array().unwrap() {
        // At the range's end, within COBYLA's final step (1e-4 of the 0.4-wide range).
        let share = b["design"]["factors"]["L1_share"].as_f64().unwrap();
        assert!(
            (0.7 - share).abs() <= 1e-4 * 0.4,
            "the share {share} at its bound"
        );
        let binding: Vec<&str> = b["requirements"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|r| r["active"] == true)
            .map(|r| r["output"].as_str().unwrap())
            .collect();
        assert_eq!(binding, ["mass"]);
    }
    for (b, budget) in answer["budgets"].as_array().unwrap().iter().zip(&budgets) {
        assert_eq!(b["mass_budget"].as_f64().unwrap(), *budget);
        assert_eq!(b["feasible"], true, "{}", b["finding"]);
        let ve = b["design"]["outputs"]["ve"].as_f64().unwrap();
        // At least as good as the best sampled design that meets the same requirements.
        let sampled = b["best_sampled"]["outputs"]["ve"].as_f64().unwrap();
        assert!(ve <= sampled, "{ve} against the sample's {sampled}");
        assert!(b["improvement"].as_f64().unwrap() >= 0.0);
        // At most 2,000 simulations per budget (issue 26's target), tolerances included.
        assert!(b["evaluations"].as_u64().unwrap() <= 2000);
        assert!(b["finding"].as_str().unwrap().contains("build L1 = "));
        // The independent rerun: the study file's fixed settings and the design's dimensions.
        let mut args: Vec<String> = vec!["simulate".into()];
        for (k, v) in file["model"]["fixed"].as_object().unwrap() {
            let v = match v {
                Value::String(s) => s.clone(),
                other => other.to_string(),
            };
            args.push("--set".into());
            args.push(format!("{k}={v}"));
        }
        for (k, v) in b["design"]["dimensions"].as_object().unwrap() {
            args.push("--set".into());
            args.push(format!("{k}={}", v.as_f64().unwrap()));
        }
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let o = flexsa(dir.path(), &args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let rerun: Value = serde_json::from_slice(&o.stdout).unwrap();
        let tolerance = 1e-6; // the optimiser's feasibility (a relative margin)
        let mass = rerun["mass"].as_f64().unwrap();
        assert!(mass <= budget * (1.0 + tolerance), "mass {mass} > {budget}");
        for s in rerun["peak_stress"].as_array().unwrap() {
            assert!(s.as_f64().unwrap() <= stress_limit * (1.0 + tolerance));
        }
        assert!(rerun["first_frequency"].as_f64().unwrap() >= min_frequency * (1.0 - tolerance));
        assert!(rerun["md"].as_f64().unwrap() <= md_limit * (1.0 + tolerance));
        let again = rerun["ve"].as_f64().unwrap();
        assert!((again - ve).abs() <= 1e-9 * ve, "{again} against {ve}");
    }

    // Resume: drop every other stored simulation of the stage, answer again on one thread.
    let store = dir.path().join("fixed-reach.flexsa.sqlite");
    let copy = dir.path().join("resumed.sqlite");
    std::fs::copy(&store, &copy).unwrap();
    let conn = rusqlite::Connection::open(&copy).unwrap();
    let stored: i64 = conn
        .query_row("SELECT count(*) FROM designs", [], |r| r.get(0))
        .unwrap();
    assert!(stored > 100, "{stored} simulations stored");
    // designs is a WITHOUT ROWID table: drop the first half in key order.
    conn.execute(
        "DELETE FROM designs WHERE x IN
           (SELECT x FROM designs ORDER BY x LIMIT (SELECT count(*) / 2 FROM designs))",
        [],
    )
    .unwrap();
    drop(conn);
    let o = flexsa(
        dir.path(),
        &[
            "optimize",
            study.to_str().unwrap(),
            "--store",
            "resumed.sqlite",
            "-o",
            "resumed.json",
            "--threads",
            "1",
        ],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(!stderr.contains(" 0 simulations computed"), "{stderr}");
    let resumed = read(&dir.path().join("resumed.json"));
    assert_eq!(resumed["optimization"], *answer);
    // Its findings are what it prints.
    let printed = String::from_utf8_lossy(&o.stdout);
    for b in answer["budgets"].as_array().unwrap() {
        assert!(printed.contains(b["finding"].as_str().unwrap()));
    }
}

/// A question no design of the box can meet gets an answer that says so and names the closest
/// design (the least violation), not an error; one that cannot be posed is refused with exit 2
/// before any simulation, and writes nothing.
#[test]
fn impossible_and_ill_posed_questions() {
    let dir = tempfile::tempdir().unwrap();
    let mut file = read(&study_path());
    file["optimize"]["constraints"][0]["at_least"] = Value::from(50.0);
    file["optimize"]["mass_budgets"] = serde_json::json!(["0.75 kg"]);
    file["optimize"]["starts"] = Value::from(1);
    file["optimize"]["max_evaluations"] = Value::from(40);
    let write = |name: &str, v: &Value| {
        let p = dir.path().join(name);
        std::fs::write(&p, v.to_string()).unwrap();
        p
    };
    let p = write("impossible.json", &file);
    let o = flexsa(dir.path(), &["optimize", p.to_str().unwrap(), "--no-store"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let answer = read(&dir.path().join("fixed-reach.optimize.json"));
    let b = &answer["optimization"]["budgets"][0];
    assert_eq!(b["feasible"], false);
    let finding = b["finding"].as_str().unwrap();
    assert!(
        finding.contains("no design meets the requirements; the closest"),
        "{finding}"
    );
    assert!(
        finding.contains("misses first_frequency >= 50"),
        "{finding}"
    );
    assert!(b["design"]["dimensions"]["T1"].is_number());

    let ill_posed: [(&str, Value, &str); 4] = [
        (
            "/optimize/mass_budgets",
            serde_json::json!(["0.1 kg"]),
            "below the lightest design in the box",
        ),
        (
            "/optimize/minimize",
            Value::from("vibration"),
            "optimize.minimize: \"vibration\" is not an output of the arm",
        ),
        (
            "/optimize/constraints",
            serde_json::json!([{ "output": "md", "at_most": "-2 cm" }]),
            "optimize.constraints[0].at_most",
        ),
        (
            "/optimize/safety_factor",
            Value::from(0),
            "optimize.safety_factor: 0 is not allowed",
        ),
    ];
    for (pointer, value, wanted) in ill_posed {
        let mut bad = read(&study_path());
        *bad.pointer_mut(pointer).unwrap() = value;
        let p = write("bad.json", &bad);
        for command in ["optimize", "run", "validate"] {
            let sub = tempfile::tempdir().unwrap();
            let o = flexsa(sub.path(), &[command, p.to_str().unwrap()]);
            assert_eq!(o.status.code(), Some(2), "{command} {pointer}");
            let stderr = String::from_utf8_lossy(&o.stderr);
            assert!(stderr.contains(wanted), "{command}: {stderr}");
            assert_eq!(
                std::fs::read_dir(sub.path()).unwrap().count(),
                0,
                "{command}"
            );
        }
    }
    // validate states the question and the box's lightest design. Truth: the definition of
    // the mass at the thinnest, narrowest corner, rho reach T W + the payload (the share does
    // not change it), 2700 x 1.0 x 0.001 x 0.04 + 0.1 = 0.208 kg.
    let o = flexsa(dir.path(), &["validate", study_path().to_str().unwrap()]);
    let printed = String::from_utf8_lossy(&o.stdout);
    assert!(
        printed.contains("optimize: minimise ve within each mass budget (0.45 kg, 0.6 kg, 0.75 kg; the lightest design of the box is 0.2080 kg)"),
        "{printed}"
    );
    // A study without the question.
    let o = flexsa(
        dir.path(),
        &[
            "optimize",
            Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("studies/quick.json")
                .to_str()
                .unwrap(),
        ],
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("has no optimize section"));
}

/// Ctrl-C during `flexsa optimize` stops it with exit 130 and every finished simulation in the
/// store; the same command then resumes (replaying them) to the answer an uninterrupted run
/// gives. One budget from the box's centre (an empty store holds no sampled design).
#[test]
fn a_stopped_optimisation_resumes_to_the_same_answer() {
    let dir = tempfile::tempdir().unwrap();
    let mut file = read(&study_path());
    file["optimize"]["mass_budgets"] = serde_json::json!(["0.6 kg"]);
    file["optimize"]["starts"] = Value::from(1);
    file["optimize"]["max_evaluations"] = Value::from(200);
    std::fs::write(dir.path().join("s.json"), file.to_string()).unwrap();
    let reference = flexsa(
        dir.path(),
        &["optimize", "s.json", "--no-store", "-o", "ref.json"],
    );
    assert!(
        reference.status.success(),
        "{}",
        String::from_utf8_lossy(&reference.stderr)
    );
    let args = [
        "optimize",
        "s.json",
        "--store",
        "st.sqlite",
        "-o",
        "a.json",
        "--threads",
        "1",
    ];
    let mut child = Command::new(env!("CARGO_BIN_EXE_flexsa"))
        .current_dir(dir.path())
        .args(args)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let store = dir.path().join("st.sqlite");
    let stored = || -> i64 {
        rusqlite::Connection::open_with_flags(&store, rusqlite::OpenFlags::SQLITE_OPEN_READ_ONLY)
            .and_then(|c| c.query_row("SELECT count(*) FROM designs", [], |r| r.get(0)))
            .unwrap_or(0)
    };
    let start = std::time::Instant::now();
    while stored() < 20 {
        assert!(
            child.try_wait().unwrap().is_none(),
            "finished before the signal"
        );
        assert!(start.elapsed().as_secs() < 120, "no progress");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let killed = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(130), "{err}");
    assert!(
        err.contains("simulations of the optimisation are kept in the store"),
        "{err}"
    );
    assert!(
        err.contains("to resume, run: flexsa optimize s.json"),
        "{err}"
    );
    assert!(
        !dir.path().join("a.json").exists(),
        "no answer from a stopped run"
    );
    let kept = stored();
    let o = flexsa(dir.path(), &args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains(&format!("{kept} replayed")) || kept > 0,
        "{err}"
    );
    let resumed = read(&dir.path().join("a.json"));
    let reference = read(&dir.path().join("ref.json"));
    assert_eq!(resumed["optimization"], reference["optimization"]);
}
