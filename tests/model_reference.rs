//! The model against an independent reference: tests/fixtures/arm_reference.json, written by
//! another engineer's Python implementation (sympy derivation + numeric quadrature) of exactly the
//! issue's definitions; generator tests/fixtures/make_arm_reference.py.

use flexsa::model::{simulate, simulate_trajectory, ArmDynamics, ArmParams, Basis};
use serde_json::Value;

fn fixture() -> Value {
    let text = include_str!("fixtures/arm_reference.json");
    serde_json::from_str(text).expect("fixture parses")
}

fn numbers(v: &Value) -> Vec<f64> {
    match v {
        Value::Array(items) => items.iter().flat_map(numbers).collect(),
        Value::Number(n) => vec![n.as_f64().unwrap()],
        other => panic!("expected numbers, got {other}"),
    }
}

/// The fixture was made with clamped-free shapes on both links (the earlier model), so it is
/// checked against `basis=clamped_free`.
fn design(params: &Value) -> ArmParams {
    let mut p = ArmParams {
        basis: Basis::ClampedFree,
        ..ArmParams::default()
    };
    for (name, value) in params.as_object().unwrap() {
        p.set_value(name, value.as_f64().unwrap())
            .unwrap_or_else(|e| panic!("fixture parameter {name}: {e}"));
    }
    p
}

/// Largest |mine - reference| relative to the largest |reference| entry.
fn max_rel(mine: &[f64], reference: &[f64]) -> f64 {
    assert_eq!(mine.len(), reference.len());
    let scale = reference.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let diff = mine
        .iter()
        .zip(reference)
        .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    if scale == 0.0 {
        diff
    } else {
        diff / scale
    }
}

fn row_major(m: &nalgebra::DMatrix<f64>) -> Vec<f64> {
    m.transpose().as_slice().to_vec()
}

/// Truth: the reference's M, h, K, D, energies, end effector, betas, cantilever frequencies and
/// modal masses at random states, for 8 designs (1 to 6 modes, lumped masses); all to 1e-10
/// relative (the reference's quadrature changes by ~1e-14 when its nodes double).
#[test]
fn matrices_match_independent_reference() {
    let fixture = fixture();
    let cases = fixture["cases"].as_array().unwrap();
    assert!(cases.len() >= 5);
    for case in cases {
        let name = case["name"].as_str().unwrap();
        let p = design(&case["params"]);
        let arm = ArmDynamics::new(&p).unwrap();
        let q = numbers(&case["q"]);
        let qd = numbers(&case["qd"]);
        let figures = [
            ("betas", max_rel(&arm.betas(), &numbers(&case["betas"]))),
            (
                "mass_matrix",
                max_rel(
                    &row_major(&arm.mass_matrix(&q)),
                    &numbers(&case["mass_matrix"]),
                ),
            ),
            (
                "velocity_forces",
                max_rel(
                    arm.velocity_forces(&q, &qd).as_slice(),
                    &numbers(&case["velocity_forces"]),
                ),
            ),
            (
                "stiffness_matrix",
                max_rel(
                    &row_major(&arm.stiffness_matrix()),
                    &numbers(&case["stiffness_matrix"]),
                ),
            ),
            (
                "damping_matrix",
                max_rel(
                    &row_major(&arm.damping_matrix()),
                    &numbers(&case["damping_matrix"]),
                ),
            ),
            (
                "kinetic_energy",
                max_rel(
                    &[arm.kinetic_energy(&q, &qd)],
                    &numbers(&case["kinetic_energy"]),
                ),
            ),
            (
                "strain_energy",
                max_rel(&[arm.strain_energy(&q)], &numbers(&case["strain_energy"])),
            ),
            (
                "end_effector",
                max_rel(&arm.end_effector(&q), &numbers(&case["end_effector"])),
            ),
            (
                "omega",
                max_rel(
                    &[arm.cantilever_frequencies(0), arm.cantilever_frequencies(1)].concat(),
                    &numbers(&case["omega"]),
                ),
            ),
        ];
        for (what, rel) in figures {
            println!("{name:32} {what:18} max rel diff {rel:.2e}");
            assert!(
                rel < 1e-10,
                "{name}: {what} differs from the reference by {rel:e}"
            );
        }
    }
}

/// Truth: the reference's end-to-end outputs (its own DOP853 integration at rtol 1e-11, accuracy
/// estimate |out(1e-11) - out(1e-9)| ~ 1e-12), prescribed drive, 6 designs, run here at the
/// default rtol 1e-6: ve, md, residual and peak torques within 1e-6 (observed <= 8e-8), states,
/// deflections and torques at the sample times within 1e-5 (observed <= 1e-6).
#[test]
fn simulations_match_independent_reference() {
    let fixture = fixture();
    let sims = fixture["simulations"].as_array().unwrap();
    assert!(
        !sims.is_empty(),
        "the fixture carries end-to-end simulations"
    );
    for sim in sims {
        let name = sim["name"].as_str().unwrap();
        let mut p = design(&sim["params"]);
        let man = &sim["manoeuvre"];
        p.set("profile", man["profile"].as_str().unwrap()).unwrap();
        p.set("drive", man["drive"].as_str().unwrap()).unwrap();
        let deg = |v: &Value| {
            numbers(v)
                .iter()
                .map(|x| x.to_string())
                .collect::<Vec<_>>()
                .join(",")
        };
        p.set("theta_start", &deg(&man["theta_start_deg"])).unwrap();
        p.set("theta_end", &deg(&man["theta_end_deg"])).unwrap();
        for key in ["duration", "accel_fraction", "settle"] {
            p.set_value(key, man[key].as_f64().unwrap()).unwrap();
        }
        let out = simulate(&p).unwrap();
        let reference = &sim["outputs"];
        let accuracy = &sim["accuracy"];
        for (key, mine) in [
            ("ve", out.ve),
            ("md", out.md),
            ("residual", out.residual),
            ("mass", out.mass),
        ] {
            let want = reference[key].as_f64().unwrap();
            let rel = (mine - want).abs() / want.abs();
            let their = accuracy.get(key).and_then(Value::as_f64).unwrap_or(0.0) / want.abs();
            println!("{name:28} {key:10} mine {mine:.12e} ref {want:.12e} rel {rel:.2e} (ref accuracy {their:.1e})");
            assert!(rel < 1e-6, "{name}: {key} differs by {rel:e}");
        }
        let want = numbers(&reference["peak_torque"]);
        for (r, want_r) in want.iter().enumerate() {
            let rel = (out.peak_torque[r] - want_r).abs() / want_r.abs();
            println!(
                "{name:28} peak_torque{} mine {:.12e} ref {:.12e} rel {rel:.2e}",
                r + 1,
                out.peak_torque[r],
                want_r
            );
            assert!(
                rel < 1e-6,
                "{name}: peak torque {} differs by {rel:e}",
                r + 1
            );
        }
        let flag = sim["validity_flag"].as_bool().unwrap();
        assert_eq!(out.small_deflection_exceeded, flag, "{name}: validity flag");
        let samples = sim["samples"].as_array().unwrap();
        let times: Vec<f64> = samples.iter().map(|s| s["t"].as_f64().unwrap()).collect();
        let mine = simulate_trajectory(&p, &times).unwrap();
        for (s, m) in samples.iter().zip(&mine) {
            let rel_q = max_rel(&m.coordinates[2..], &numbers(&s["q"]));
            let rel_d = max_rel(&m.deflection, &numbers(&s["deflection"]));
            let rel_tau = max_rel(&m.torque, &numbers(&s["tau"]));
            println!(
                "{name:28} t {:.3}: q rel {rel_q:.2e}, d rel {rel_d:.2e}, tau rel {rel_tau:.2e}",
                m.t
            );
            assert!(rel_q < 1e-5 && rel_d < 1e-5 && rel_tau < 1e-5);
        }
    }
}
