//! Honest accounting in the commands that read data and reports: `analyze` with missing rows,
//! huge outputs, `compare`, the report's provenance, `export`'s order, joint settings.

mod common;

use common::cli::{bin, flexsa_in, stderr};
use common::studies::{arm, ishigami};
use serde_json::{json, Value};

fn scratch(name: &str) -> common::Scratch {
    common::scratch("cli-reports", name)
}

/// `analyze` counts the designs whose outputs are missing as failed, computes the flags from
/// the outputs it is given, and writes to its own default name, not the run report's.
#[test]
fn analyze_accounts_for_missing_rows_and_computes_the_flags() {
    let dir = scratch("analyze");
    let study = arm(16);
    std::fs::write(dir.join("s.json"), study.to_string()).unwrap();
    let o = flexsa_in(&dir, &["run", "s.json", "-q"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = flexsa_in(&dir, &["export", "arm.flexsa.sqlite", "-o", "all.csv"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let run: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("arm.report.json")).unwrap())
            .unwrap();
    // The exported ve and md columns, two rows blanked.
    let text = std::fs::read_to_string(dir.join("all.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (ve, md) = (col("ve"), col("md"));
    let mut csv = String::from("ve,md\n");
    for (k, line) in lines.enumerate() {
        let f: Vec<&str> = line.split(',').collect();
        if k == 3 || k == 10 {
            csv.push_str(&format!("{},nan\n", f[ve]));
        } else {
            csv.push_str(&format!("{},{}\n", f[ve], f[md]));
        }
    }
    std::fs::write(dir.join("y.csv"), csv).unwrap();
    let o = flexsa_in(&dir, &["analyze", "s.json", "--outputs", "y.csv"]);
    assert!(o.status.success(), "{}", stderr(&o));
    // Not the run report: its own default name.
    let a: Value = serde_json::from_str(
        &std::fs::read_to_string(dir.join("arm.analyze.report.json")).unwrap(),
    )
    .unwrap();
    let unchanged: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("arm.report.json")).unwrap())
            .unwrap();
    assert_eq!(unchanged, run);
    assert_eq!(a["sampling"]["failed"], 2);
    assert_eq!(a["failures"]["count"], 2);
    assert_eq!(a["failures"]["listed"][0]["index"], 3);
    assert!(a["failures"]["listed"][0]["error"]
        .as_str()
        .unwrap()
        .contains("md"));
    let flagged_run = run["flags"]["outside_small_deflection"].as_u64().unwrap();
    let flagged = a["flags"]["outside_small_deflection"].as_u64().unwrap();
    assert!(flagged_run > 0);
    // The two blanked rows can only remove flags.
    assert!(
        flagged <= flagged_run && flagged + 2 >= flagged_run,
        "{flagged} vs {flagged_run}"
    );
    // Without the stresses, above_yield is not assessed.
    assert!(a["flags"]["above_yield"].is_null());
}

/// The audit's 1e308 case: a huge but finite output is analysed (scale invariance: the same
/// indices as the output divided by 1e308), not reported as constant.
#[test]
fn huge_outputs_do_not_overflow_the_variance() {
    let dir = scratch("huge");
    let study = ishigami(64);
    std::fs::write(dir.join("s.json"), study.to_string()).unwrap();
    assert!(flexsa_in(&dir, &["sample", "s.json", "-o", "d.csv"])
        .status
        .success());
    let text = std::fs::read_to_string(dir.join("d.csv")).unwrap();
    let (mut small, mut huge) = (String::from("y\n"), String::from("y\n"));
    for line in text.lines().skip(1) {
        let x: Vec<f64> = line.split(',').map(|v| v.parse().unwrap()).collect();
        let y = x[0].sin() + 7.0 * x[1].sin().powi(2) + 0.1 * x[2].powi(4) * x[0].sin();
        // Values in about [-11, 18] times 2^1019 (~5.6e306): their squares overflow.
        small.push_str(&format!("{y:?}\n"));
        huge.push_str(&format!("{:?}\n", y * 2f64.powi(1019)));
    }
    std::fs::write(dir.join("small.csv"), small).unwrap();
    std::fs::write(dir.join("huge.csv"), huge).unwrap();
    for name in ["small", "huge"] {
        let o = flexsa_in(
            &dir,
            &[
                "analyze",
                "s.json",
                "--outputs",
                &format!("{name}.csv"),
                "-o",
                &format!("{name}.json"),
            ],
        );
        assert!(o.status.success(), "{name}: {}", stderr(&o));
    }
    let read = |n: &str| -> Value {
        serde_json::from_str(&std::fs::read_to_string(dir.join(n)).unwrap()).unwrap()
    };
    let (s, h) = (read("small.json"), read("huge.json"));
    for kind in ["first_order", "total_order"] {
        for f in ["x1", "x2", "x3"] {
            let (a, b) = (
                s["outputs"]["y"][kind][f]["value"].as_f64().unwrap(),
                h["outputs"]["y"][kind][f]["value"].as_f64().unwrap(),
            );
            assert!((a - b).abs() < 1e-12, "{kind} {f}: {a} vs {b}");
        }
    }
    assert!(h["outputs"]["y"]["std"].as_f64().unwrap() > 1e306);
}

/// `compare` refuses what is not a report, and does not judge the arm paper's claims on a
/// model without the arm's factors.
#[test]
fn compare_refuses_non_reports_and_marks_claims_not_assessable() {
    let dir = scratch("compare");
    std::fs::write(dir.join("s.json"), ishigami(8).to_string()).unwrap();
    std::fs::write(dir.join("empty.json"), "{}").unwrap();
    let o = flexsa_in(&dir, &["compare", "empty.json"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("empty.json is not a flexsa report: it has no study.name"),
        "{}",
        stderr(&o)
    );
    assert!(flexsa_in(&dir, &["run", "s.json", "-q", "-o", "r.json"])
        .status
        .success());
    let o = flexsa_in(&dir, &["compare", "r.json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let md = String::from_utf8_lossy(&o.stdout);
    assert_eq!(
        md.matches("not assessable (the model is ishigami, not the flexible arm)")
            .count(),
        3,
        "{md}"
    );
    assert!(!md.contains("does not hold"), "{md}");
}

/// The report's provenance section, and its embedded definition passing `validate`.
#[test]
fn the_report_says_where_it_comes_from_and_embeds_a_valid_study() {
    let dir = scratch("provenance");
    std::fs::write(dir.join("s.json"), ishigami(8).to_string()).unwrap();
    let o = flexsa_in(&dir, &["run", "s.json", "-q", "--threads", "1"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let r: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("ishi.report.json")).unwrap())
            .unwrap();
    let p = &r["provenance"];
    assert_eq!(p["fingerprint"].as_str().unwrap().len(), 64);
    assert_eq!(
        p["command_line"],
        json!([bin(), "run", "s.json", "-q", "--threads", "1"])
    );
    assert_eq!(p["engine_version"], env!("CARGO_PKG_VERSION"));
    assert_eq!(p["model_version"], flexsa::MODEL_VERSION);
    let ts = p["timestamp"].as_str().unwrap();
    assert!(
        ts.len() == 20 && ts.ends_with('Z') && ts.as_bytes()[10] == b'T',
        "{ts}"
    );
    assert_eq!(r["run"]["evaluations_computed"], 64);
    assert_eq!(r["run"]["evaluations_reused"], 0);
    std::fs::write(
        dir.join("embedded.json"),
        r["study"]["definition"].to_string(),
    )
    .unwrap();
    let o = flexsa_in(&dir, &["validate", "embedded.json", "--no-store"]);
    assert!(o.status.success(), "{}", stderr(&o));
    // The same store key: a run of the embedded study reuses every evaluation.
    let o = flexsa_in(
        &dir,
        &[
            "run",
            "embedded.json",
            "-q",
            "-o",
            "again.json",
            "--store",
            "ishi.flexsa.sqlite",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let again: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("again.json")).unwrap()).unwrap();
    assert_eq!(again["run"]["evaluations_reused"], 64);
    assert_eq!(flexsa::timestamp::format_utc(0), "1970-01-01T00:00:00Z");
    assert_eq!(
        flexsa::timestamp::format_utc(951_827_696),
        "2000-02-29T12:34:56Z"
    );
}

#[test]
fn export_writes_every_stored_evaluation_in_canonical_order() {
    let dir = scratch("export");
    std::fs::write(dir.join("s.json"), ishigami(8).to_string()).unwrap();
    assert!(flexsa_in(&dir, &["run", "s.json", "-q"]).status.success());
    let o = flexsa_in(&dir, &["export", "ishi.flexsa.sqlite"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let csv = std::fs::read_to_string(dir.join("ishi.evaluations.csv")).unwrap();
    assert!(flexsa_in(&dir, &["sample", "s.json", "-o", "d.csv"])
        .status
        .success());
    let design = std::fs::read_to_string(dir.join("d.csv")).unwrap();
    let rows: Vec<&str> = csv.lines().skip(1).collect();
    let points: Vec<&str> = design.lines().skip(1).collect();
    assert_eq!(rows.len(), 64);
    let blocks = ["A", "AB_1", "AB_2", "AB_3", "BA_1", "BA_2", "BA_3", "B"];
    for (k, (row, point)) in rows.iter().zip(&points).enumerate() {
        let f: Vec<&str> = row.split(',').collect();
        assert_eq!(f[0], (k / 8).to_string());
        assert_eq!(f[1], blocks[k % 8]);
        // The factor values are the design's, to the last digit.
        assert_eq!(f[2..5].join(","), *point, "row {k}");
        assert!(f[5].parse::<f64>().is_ok());
        assert_eq!(&f[6..], &["ok", "", "0", "0", ""]);
    }
}

/// Elastic joints in a study file (issue 13): a stiffness for a joint the arm does not have, a
/// negative gear stiffness, a zero motor inertia under the torque drive and a factor on a gear
/// that model.fixed declares rigid are refused with exit 2, the field named, and no report.
#[test]
fn bad_joint_settings_in_a_study_exit_2_naming_the_field() {
    let root = scratch("joints");
    let cases = [
        (
            "/model/fixed/joint3_stiffness",
            json!(10),
            "joint3_stiffness",
        ),
        (
            "/model/fixed/joint1_stiffness",
            json!(-10),
            "joint1_stiffness",
        ),
        ("/model/fixed/joint2_damping", json!(-1), "joint2_damping"),
    ];
    for (k, (pointer, value, needle)) in cases.iter().enumerate() {
        let mut study = arm(8);
        let key = pointer.rsplit('/').next().unwrap();
        study["model"]["fixed"][key] = value.clone();
        if key == "joint2_damping" {
            study["model"]["fixed"]["joint2_stiffness"] = json!(5);
        }
        let dir = root.join(format!("{k}"));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("s.json"), study.to_string()).unwrap();
        let o = flexsa_in(&dir, &["run", "s.json", "-q"]);
        assert_eq!(o.status.code(), Some(2), "{pointer}: {}", stderr(&o));
        assert!(stderr(&o).contains(needle), "{pointer}: {}", stderr(&o));
        assert!(!dir.join("arm.report.json").exists());
    }
    // Torque drive, elastic joint 1 without a motor inertia.
    let mut study = arm(8);
    study["model"]["fixed"]["drive"] = json!("torque");
    study["model"]["fixed"]["joint1_stiffness"] = json!(10);
    let dir = root.join("torque");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("s.json"), study.to_string()).unwrap();
    let o = flexsa_in(&dir, &["run", "s.json", "-q"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("motor1_inertia"), "{}", stderr(&o));
    // A factor on the damping of a gear that nothing gives a stiffness: refused.
    let factor = |study: &mut serde_json::Value, name: &str| {
        study["factors"]
            .as_array_mut()
            .unwrap()
            .push(json!({ "name": name, "min": 1.0, "max": 5.0 }));
    };
    let mut study = arm(8);
    factor(&mut study, "joint2_damping");
    let dir = root.join("factor");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("s.json"), study.to_string()).unwrap();
    let o = flexsa_in(&dir, &["validate", "s.json"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("model.fixed.joint2_stiffness, or a factor on it"),
        "{}",
        stderr(&o)
    );
    // With a factor on that gear's stiffness too, the joint is elastic (its damping may then be
    // fixed or varied) and the study has the joint outputs.
    factor(&mut study, "joint2_stiffness");
    std::fs::write(dir.join("s.json"), study.to_string()).unwrap();
    let o = flexsa_in(&dir, &["validate", "s.json"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let mut study = arm(8);
    study["model"]["fixed"]["joint2_damping"] = json!(0.01);
    factor(&mut study, "joint2_stiffness");
    study["outputs"] = json!(["ve", "joint_deflection2"]);
    std::fs::write(dir.join("s.json"), study.to_string()).unwrap();
    let o = flexsa_in(&dir, &["validate", "s.json"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
}
