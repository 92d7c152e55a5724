//! The command line as a user meets it: exit codes (0 ok, 1 runtime, 2 invalid input), messages
//! on stderr, and the sample -> external model -> analyze path agreeing with `run` (issue 4).

mod common;

use std::process::{Command, Output};

fn flexsa(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_flexsa"))
        .args(args)
        .output()
        .expect("the binary runs")
}

fn scratch(name: &str) -> common::Scratch {
    common::scratch("cli", name)
}

fn study_path(name: &str) -> String {
    format!("{}/studies/{name}.json", env!("CARGO_MANIFEST_DIR"))
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn validate_prints_the_plan_of_a_valid_study() {
    let o = flexsa(&["validate", &study_path("quick")]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("896 evaluations"), "{text}");
    assert!(text.contains("estimated time"), "{text}");
}

/// Truth: the tolerance rule's arithmetic (src/study/tolerance.rs): korayem2013 ships velocity
/// Verlet at rtol 2e-3, measured at 2.687e-3 of the half-widths at N = 1024, so the rule holds up
/// to N = floor(1024 (1e-2 / 2.687e-3)^2) = 14182; the same study at N = 16384 predicts
/// 2.687e-3 sqrt(16) = 1.07e-2 and is warned about, before any work.
#[test]
fn validate_applies_the_tolerance_rule() {
    let o = flexsa(&["validate", &study_path("korayem2013")]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("integration tolerance: velocity_verlet at rtol 2e-3")
            && text.contains("holds up to N = 14182")
            && !text.contains("warning: integration tolerance"),
        "{text}"
    );
    let dir = scratch("tolerance");
    let study = dir.join("big.json");
    let definition = std::fs::read_to_string(study_path("korayem2013"))
        .unwrap()
        .replace("\"base_samples\": 1024", "\"base_samples\": 16384");
    std::fs::write(&study, definition).unwrap();
    let o = flexsa(&["validate", study.to_str().unwrap()]);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("warning: integration tolerance: velocity_verlet at rtol 2e-3")
            && text.contains("1.1e-2 of their half-widths at N = 16384"),
        "{text}"
    );
    // vertical-contact: Dormand-Prince at rtol 1e-6, measured at 3.447e-4 without its contact
    // time and impacts (at N = 128: 9.75e-4 at its N = 1024, holding to floor(128 (1e-2 /
    // 3.447e-4)^2) = 107727) and at 0.149 with them: warned of, naming them.
    let o = flexsa(&["validate", &study_path("vertical-contact")]);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("warning: integration tolerance: dopri5 at rtol 1e-6")
            && text.contains("the findings of contact_time, impacts")
            && text.contains("without them 9.7e-4 (holds up to N = 107727)"),
        "{text}"
    );
}

#[test]
fn an_invalid_study_exits_2_and_writes_no_report() {
    let dir = scratch("invalid");
    let study = dir.join("bad.json");
    std::fs::write(
        &study,
        r#"{ "name": "bad", "model": { "type": "ishigami" },
             "factors": [ { "name": "x1", "min": 1, "max": -1 }, { "name": "x2", "min": 0, "max": 1 },
                          { "name": "x3", "min": 0, "max": 1 } ],
             "outputs": ["y"], "sampling": { "base_samples": 8 } }"#,
    )
    .unwrap();
    let report = dir.join("bad.report.json");
    let o = flexsa(&[
        "run",
        study.to_str().unwrap(),
        "-o",
        report.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("x1"), "{}", stderr(&o));
    assert!(!report.exists());
    let o = flexsa(&["validate", dir.join("missing.json").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("cannot read study file"));
}

/// Truth: splitting the pipeline (sample, evaluate elsewhere, analyze) must give exactly the
/// indices `run` gives on the same design, in either row order.
#[test]
fn sample_then_analyze_matches_run() {
    let dir = scratch("split");
    let study = dir.join("ishi.json");
    std::fs::write(
        &study,
        std::fs::read_to_string(study_path("ishigami"))
            .unwrap()
            .replace("\"base_samples\": 8192", "\"base_samples\": 256"),
    )
    .unwrap();
    let run_report = dir.join("run.json");
    let o = flexsa(&[
        "run",
        study.to_str().unwrap(),
        "-o",
        run_report.to_str().unwrap(),
        "-q",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    for order in ["salib", "blocks"] {
        let design = dir.join(format!("design-{order}.csv"));
        let o = flexsa(&[
            "sample",
            study.to_str().unwrap(),
            "-o",
            design.to_str().unwrap(),
            "--order",
            order,
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        // The "external model": Ishigami evaluated here from the CSV.
        let text = std::fs::read_to_string(&design).unwrap();
        let mut lines = text.lines();
        assert_eq!(lines.next().unwrap(), "x1,x2,x3");
        let mut y = String::from("y\n");
        for line in lines {
            let x: Vec<f64> = line.split(',').map(|v| v.parse().unwrap()).collect();
            let v = x[0].sin() + 7.0 * x[1].sin().powi(2) + 0.1 * x[2].powi(4) * x[0].sin();
            y.push_str(&format!("{v:e}\n"));
        }
        let outputs = dir.join(format!("y-{order}.csv"));
        std::fs::write(&outputs, y).unwrap();
        let analyzed = dir.join(format!("analyzed-{order}.json"));
        let o = flexsa(&[
            "analyze",
            study.to_str().unwrap(),
            "--outputs",
            outputs.to_str().unwrap(),
            "-o",
            analyzed.to_str().unwrap(),
            "--order",
            order,
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        let a: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&analyzed).unwrap()).unwrap();
        let r: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&run_report).unwrap()).unwrap();
        for kind in ["first_order", "total_order", "second_order"] {
            let (a, r) = (&a["outputs"]["y"][kind], &r["outputs"]["y"][kind]);
            for (k, v) in r.as_object().unwrap() {
                let (x, y) = (
                    v["value"].as_f64().unwrap(),
                    a[k]["value"].as_f64().unwrap(),
                );
                // The CSV round trip prints shortest-round-trip floats: equal to rounding.
                assert!((x - y).abs() < 1e-9, "{order} {kind} {k}: {x} vs {y}");
            }
        }
    }
}

#[test]
fn analyze_rejects_an_outputs_file_of_the_wrong_length() {
    let dir = scratch("short");
    let outputs = dir.join("y.csv");
    std::fs::write(&outputs, "y\n1.0\n2.0\n").unwrap();
    let o = flexsa(&[
        "analyze",
        &study_path("ishigami"),
        "--outputs",
        outputs.to_str().unwrap(),
        "-o",
        dir.join("r.json").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
}

#[test]
fn simulate_rejects_bad_input_with_exit_2() {
    for (args, needle) in [
        (vec!["simulate", "--set", "L9=1"], "L9"),
        (vec!["simulate", "--set", "T1=-2mm"], "T1"),
        (vec!["simulate", "--set", "modes=7"], "modes"),
        (vec!["simulate", "--set", "W2=wide"], "W2"),
        (vec!["simulate", "--set", "L1"], "NAME=VALUE"),
        (vec!["simulate", "--set", "gravity=inf"], "gravity"),
        (vec!["simulate", "--set", "gravity=NaN"], "gravity"),
        (vec!["simulate", "--set", "gravity=2000"], "gravity"),
        // The wall (issue 29): negative stiffness, damping or friction; a wall the start pose
        // already penetrates (the arm starts straight along +x with its end at x = 1.6 m); the
        // wall's settings without a wall.
        (
            vec!["simulate", "--set", "contact_stiffness=-1"],
            "contact_stiffness",
        ),
        (
            vec![
                "simulate",
                "--set",
                "contact_stiffness=1e4",
                "--set",
                "contact_damping=-2",
            ],
            "contact_damping",
        ),
        (
            vec![
                "simulate",
                "--set",
                "contact_stiffness=1e4",
                "--set",
                "contact_friction=-0.1",
            ],
            "contact_friction",
        ),
        (
            vec![
                "simulate",
                "--set",
                "contact_stiffness=1e4",
                "--set",
                "wall_x=2.0",
            ],
            "inside the wall",
        ),
        (vec!["simulate", "--set", "wall_x=-0.05"], "wall_x"),
    ] {
        let o = flexsa(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(needle), "{args:?}: {}", stderr(&o));
    }
}

#[test]
fn simulate_prints_the_outputs_as_json() {
    let o = flexsa(&["simulate", "--set", "L1=80cm", "--set", "settle=0.5"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    for key in ["ve", "md", "residual", "mass"] {
        assert!(v[key].as_f64().unwrap() > 0.0, "{key}: {v}");
    }
    assert_eq!(v["peak_torque"].as_array().unwrap().len(), 2);
}

/// Issue 32: a design from a report, simulated again with `flexsa simulate` and its factor
/// values, gives the report's numbers: simulate starts from the study's model settings
/// (`--study`), and without one from the embedded korayem2013 study's, which `run` takes.
/// Truth: the store's outputs of the run, bit for bit (both printed as shortest round-trip
/// decimals).
#[test]
fn simulate_gives_a_reports_design_the_reports_numbers() {
    let dir = scratch("resimulate");
    let mut study: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(study_path("korayem2013")).unwrap()).unwrap();
    study["sampling"]["base_samples"] = 2.into();
    study["report"] = serde_json::json!({ "model_check": { "designs": 0 }, "ratio": false });
    let s = dir.join("k.json");
    std::fs::write(&s, study.to_string()).unwrap();
    let store = dir.join("k.sqlite");
    let o = flexsa(&[
        "run",
        s.to_str().unwrap(),
        "-q",
        "--no-html",
        "--store",
        store.to_str().unwrap(),
        "-o",
        dir.join("k.report.json").to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = flexsa(&["export", store.to_str().unwrap(), "-o", "-"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let csv = String::from_utf8(o.stdout).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let column = |name: &str| header.iter().position(|h| *h == name).unwrap();
    for line in lines.step_by(5) {
        let row: Vec<&str> = line.split(',').collect();
        let sets: Vec<String> = ["L1", "T1", "W1", "L2", "T2", "W2"]
            .iter()
            .map(|f| format!("{f}={}", row[column(f)]))
            .collect();
        for with_study in [true, false] {
            let mut args = vec!["simulate"];
            if with_study {
                args.extend(["--study", s.to_str().unwrap()]);
            }
            for set in &sets {
                args.extend(["--set", set.as_str()]);
            }
            let o = flexsa(&args);
            assert!(o.status.success(), "{}", stderr(&o));
            let v = json(&o);
            for output in ["ve", "md"] {
                let stored: f64 = row[column(output)].parse().unwrap();
                assert_eq!(
                    v[output].as_f64().unwrap().to_bits(),
                    stored.to_bits(),
                    "{output} of {sets:?} (--study given: {with_study})"
                );
            }
        }
    }
    // A study of another model is refused, naming the option.
    let o = flexsa(&["simulate", "--study", &study_path("ishigami")]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--study"), "{}", stderr(&o));
}

// `flexsa simulate` (issue 8): root stresses in the JSON, the `--history` CSV, and bad input that
// must exit 2 (before any work) or 1 (a failed design), never panic.

fn json(o: &Output) -> serde_json::Value {
    serde_json::from_slice(&o.stdout).expect("simulate prints JSON")
}

/// Truth: the history samples the same run as the outputs. md and the peak stresses are
/// continuous-time maxima, so the 1 ms samples never exceed them, and on a mid design (lowest
/// period ~0.3 s) they come within 0.5 % of them; the last row is at T + Ts = 3 s.
#[test]
fn history_csv_samples_the_run_the_outputs_come_from() {
    let dir = scratch("history");
    let path = dir.join("h.csv");
    let o = flexsa(&["simulate", "--history", path.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = json(&o);
    let md = out["md"].as_f64().unwrap();
    let stress = [
        out["peak_stress"][0].as_f64().unwrap(),
        out["peak_stress"][1].as_f64().unwrap(),
    ];
    assert!(stress[0] > 0.0 && stress[1] > 0.0, "{out}");
    let text = std::fs::read_to_string(&path).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let modes = out["params"]["modes"].as_u64().unwrap() as usize;
    assert_eq!(header.len(), 6 + 2 * modes + 4, "{header:?}");
    assert_eq!(
        &header[..6],
        ["t_s", "theta1_rad", "theta2_rad", "dx_m", "dy_m", "d_m"]
    );
    assert_eq!(header[header.len() - 1], "stress2_Pa");
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 3001);
    assert!((rows[3000][0] - 3.0).abs() < 1e-12);
    let column_max = |c: usize| rows.iter().map(|r| r[c]).fold(0.0, f64::max);
    let d_max = column_max(5);
    assert!(
        d_max <= md * (1.0 + 1e-9) && d_max > 0.995 * md,
        "{d_max} vs {md}"
    );
    for (r, peak) in stress.iter().enumerate() {
        let sampled = column_max(header.len() - 2 + r);
        assert!(sampled <= peak * (1.0 + 1e-9) && sampled > 0.995 * peak);
    }
    // The joint angles follow the prescribed profile: 90 deg at the end.
    assert!((rows[3000][1] - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    // |d| is the norm of its components on every row.
    assert!(rows
        .iter()
        .all(|r| (r[3].hypot(r[4]) - r[5]).abs() <= 1e-15 + 1e-12 * r[5]));
}

/// A diverging design (two full turns of each joint in 10 ms, the largest angle accepted) is a
/// failed simulation on either formulation: exit 1 with the reason and the design, no panic,
/// nothing on stdout. The geometrically exact one (the default) sees the links curl past what
/// its nodes can follow; assumed modes with Dormand-Prince sees its step underflow.
#[test]
fn a_diverging_design_fails_cleanly() {
    let fast = ["--set", "theta_end=720,720", "--set", "duration=0.01"];
    let assumed = [
        "--set",
        "formulation=assumed_modes",
        "--set",
        "integrator=dopri5",
        "--set",
        "rtol=1e-6",
    ];
    for (extra, reason) in [
        (&[][..], "cannot resolve the links' shape"),
        (&assumed[..], "integration failed"),
    ] {
        let mut args = vec!["simulate"];
        args.extend(fast);
        args.extend(extra);
        let o = flexsa(&args);
        assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
        let e = stderr(&o);
        assert!(e.contains(reason) && e.contains("theta_end1="), "{e}");
        assert!(!e.contains("panicked"), "{e}");
        assert!(o.stdout.is_empty());
    }
}

/// Bad input names the field, the value and what is allowed, with exit 2 before any work.
#[test]
fn bad_settings_exit_2_naming_the_field() {
    let cases: &[(&[&str], &[&str])] = &[
        (
            &["--set", "formulation=exact"],
            &[
                "formulation",
                "exact",
                "assumed_modes or geometrically_exact",
            ],
        ),
        (
            &["--set", "basis=pinned"],
            &["basis", "pinned", "joint_loads or clamped_free"],
        ),
        (
            &["--set", "damping_model=viscous"],
            &["damping_model", "modal or stiffness_proportional"],
        ),
        (
            &["--set", "yield_strength=-5MPa"],
            &["yield_strength", "-5MPa", "positive stress"],
        ),
        (
            &["--set", "yield_strength=0"],
            &["yield_strength", "positive stress"],
        ),
        (
            &["--history", "h.csv", "--history-dt", "0"],
            &["--history-dt", "interval"],
        ),
        (
            &["--history", "h.csv", "--history-dt", "10"],
            &["--history-dt", "simulated span 3"],
        ),
        (
            &["--history", "/nonexistent-dir/h.csv"],
            &["--history", "/nonexistent-dir/h.csv", "does not exist"],
        ),
    ];
    let dir = scratch("bad");
    for (args, words) in cases {
        let mut all = vec!["simulate"];
        all.extend_from_slice(args);
        let o = Command::new(env!("CARGO_BIN_EXE_flexsa"))
            .args(&all)
            .current_dir(&dir)
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(2), "{all:?}: {}", stderr(&o));
        for w in *words {
            assert!(
                stderr(&o).contains(w),
                "{all:?}: `{w}` not in {}",
                stderr(&o)
            );
        }
        assert!(o.stdout.is_empty(), "{all:?}");
    }
    // Nothing was left behind by the refused history writes.
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 0);
}

/// Truth: `run`'s default study. `flexsa validate` without a study validates the embedded
/// korayem2013 study, as `flexsa run` without one runs it, and its plan names the factors'
/// distributions in the study file's words, not as Rust debug text.
#[test]
fn validate_without_a_study_validates_the_embedded_default() {
    let dir = tempfile::tempdir().unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_flexsa"))
        .current_dir(dir.path())
        .arg("validate")
        .output()
        .expect("the binary runs");
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("study \"korayem2013\" is valid"), "{text}");
    assert!(text.contains("14336 evaluations"), "{text}");
    assert!(
        text.contains("L1             -> L1             uniform 0.2 to 1.4"),
        "{text}"
    );
    assert!(!text.contains("{ min:"), "{text}");
}
