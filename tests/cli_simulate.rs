//! `flexsa simulate` as a user meets it (issue 8): root stresses in the JSON, the `--history`
//! CSV, and the bad input that must exit 2 (before any work) or 1 (a failed design), never panic.

use std::path::PathBuf;
use std::process::{Command, Output};

fn flexsa(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_flexsa"))
        .args(args)
        .output()
        .expect("the binary runs")
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("flexsa-sim-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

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

/// A diverging design (ten full turns of each joint in 2 s) is a failed simulation: exit 1 with
/// the reason and the design, no panic, nothing on stdout.
#[test]
fn a_diverging_design_fails_cleanly() {
    let o = flexsa(&["simulate", "--set", "theta_end=3600,3600"]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("integration failed") && e.contains("theta_end1="),
        "{e}"
    );
    assert!(!e.contains("panicked"), "{e}");
    assert!(o.stdout.is_empty());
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
