//! End-to-end simulations against analytic limits, plus the integrator's convergence.

use flexsa::model::{simulate, simulate_trajectory, ArmDynamics, ArmParams, Basis};

/// Truth: a cantilever under the distributed load m alpha x has the static tip deflection
/// 11 m alpha L^5 / (120 EI) (beam tables). Here link 1 is accelerated by the prescribed drive at
/// constant alpha for 2 s with heavy (critical) modal damping, so the transient has died
/// (e^(-w1 t) (1 + w1 t) ~ 1e-15) and centrifugal stiffening (theta'/w1)^2 ~ 2e-5 is negligible;
/// link 2 is negligible (1 mm long, 1 nm wide). 3 functions, within 0.5%, both bases.
#[test]
fn quasi_static_tip_deflection_through_the_integrator() {
    for basis in [Basis::ClampedFree, Basis::JointLoads] {
        quasi_static_tip_deflection_for(basis);
    }
}

fn quasi_static_tip_deflection_for(basis: Basis) {
    let mut p = ArmParams {
        basis,
        ..ArmParams::default()
    };
    for (name, value) in [
        ("modes", 3.0),
        ("zeta", 1.0),
        ("L2", 1e-3),
        ("W2", 1e-9),
        ("T2", 1e-8),
        ("duration", 10.0),
        ("accel_fraction", 0.2),
        ("settle", 0.0),
        ("theta_end1", 0.8),
        ("theta_end2", 0.0),
    ] {
        p.set_value(name, value).unwrap();
    }
    let alpha = 0.8 / (10.0f64.powi(2) * 0.2 * 0.8);
    let samples = simulate_trajectory(&p, &[1.9]).unwrap();
    let q = &samples[0].coordinates;
    let shapes = ArmDynamics::new(&p).unwrap().shapes(0);
    let tip: f64 = (0..3).map(|j| shapes[j].value(p.length1) * q[2 + j]).sum();
    let mass_per_length = p.density * p.width1 * p.thickness1;
    let ei = p.youngs_modulus * p.width1 * p.thickness1.powi(3) / 12.0;
    let exact = 11.0 * mass_per_length * alpha * p.length1.powi(5) / (120.0 * ei);
    let rel = (-tip - exact).abs() / exact;
    println!("{basis:?}: tip deflection {tip} m, beam table {exact} m, rel {rel:e}");
    assert!(rel < 0.005);
}

/// Closed-form rigid two-link inverse dynamics (uniform rods, point masses, rotors), written
/// independently of the flexible model: link bodies 1 (rod + motor-2 mass at L1 + hub rotor) and
/// 2 (rod + payload at L2 + both rotors that turn with it).
fn rigid_torque(p: &ArmParams, th: [f64; 2], rate: [f64; 2], acc: [f64; 2]) -> [f64; 2] {
    let m1 = p.density * p.width1 * p.thickness1 * p.length1;
    let m2 = p.density * p.width2 * p.thickness2 * p.length2;
    let (l1, l2) = (p.length1, p.length2);
    let i1 = m1 * l1 * l1 / 3.0 + p.joint2_mass * l1 * l1 + p.hub1_inertia;
    let mass2 = m2 + p.payload_mass;
    let s2 = m2 * l2 / 2.0 + p.payload_mass * l2;
    let i2 = m2 * l2 * l2 / 3.0 + p.payload_mass * l2 * l2 + p.joint2_inertia + p.payload_inertia;
    let (c2, sn2) = (th[1].cos(), th[1].sin());
    let m11 = i1 + i2 + mass2 * l1 * l1 + 2.0 * s2 * l1 * c2;
    let m12 = i2 + s2 * l1 * c2;
    let h1 = -s2 * l1 * sn2 * (2.0 * rate[0] * rate[1] + rate[1] * rate[1]);
    let h2 = s2 * l1 * sn2 * rate[0] * rate[0];
    [
        m11 * acc[0] + m12 * acc[1] + h1,
        m12 * acc[0] + i2 * acc[1] + h2,
    ]
}

/// Truth: as E grows the arm becomes rigid, so |d| scales like 1/E and the joint torques tend to
/// the closed-form rigid inverse dynamics. E x 1e6: torques within 1e-5 relative at times inside
/// each phase of the trapezoid, 0.2 s after the last acceleration jump. A jump excites a torque
/// vibration whose amplitude does not fall with E (only its frequency rises), so zeta = 0.5 lets
/// it die out before the samples; the rigid limit itself does not depend on zeta. At a jump the
/// torque of a flexible arm differs from the rigid one for any E (see the report).
#[test]
fn rigid_limit_matches_closed_form_inverse_dynamics() {
    let mut p = ArmParams::default();
    for (name, value) in [
        ("joint2_mass", 0.2),
        ("payload_mass", 0.1),
        ("joint2_inertia", 2e-4),
        ("payload_inertia", 1e-4),
        ("hub1_inertia", 1e-3),
        ("zeta", 0.5),
    ] {
        p.set_value(name, value).unwrap();
    }
    let flexible = simulate(&p).unwrap();
    p.set_value("youngs_modulus", 70e9 * 1e6).unwrap();
    // The torque needs q'' = M_ff^-1 (-K q ...), K ~ E: at the default rtol its error on this
    // 1e6-times-stiffer arm is ~1e-4 relative, so the limit is checked at rtol 1e-10.
    p.set_value("rtol", 1e-10).unwrap();
    p.set_value("atol", 1e-16).unwrap();
    let stiff = simulate(&p).unwrap();
    let ratio = stiff.md / flexible.md;
    println!(
        "md flexible {} m, E x 1e6: {} m (ratio {ratio:e})",
        flexible.md, stiff.md
    );
    assert!(ratio < 2e-6 && ratio > 1e-7, "|d| must fall like 1/E");

    let (t_motion, a) = (p.duration, p.accel_fraction);
    let delta = [
        p.theta_end[0] - p.theta_start[0],
        p.theta_end[1] - p.theta_start[1],
    ];
    let times = [0.2, 1.0, 1.8];
    let samples = simulate_trajectory(&p, &times).unwrap();
    for s in &samples {
        // Trapezoid written from its definition: peak rate delta/(T(1-a)), acceleration
        // delta/(T^2 a (1-a)) (0.98175 rad/s, 2.4544 rad/s^2 for the default).
        let (acc, peak) = (
            1.0 / (t_motion * t_motion * a * (1.0 - a)),
            1.0 / (t_motion * (1.0 - a)),
        );
        let (s_norm, rate_norm, acc_norm) = if s.t < a * t_motion {
            (0.5 * acc * s.t * s.t, acc * s.t, acc)
        } else if s.t < (1.0 - a) * t_motion {
            (
                0.5 * peak * a * t_motion + peak * (s.t - a * t_motion),
                peak,
                0.0,
            )
        } else {
            let r = t_motion - s.t;
            (1.0 - 0.5 * acc * r * r, acc * r, -acc)
        };
        let th = [delta[0] * s_norm, delta[1] * s_norm];
        assert!((th[0] - s.coordinates[0]).abs() < 1e-12);
        let rigid = rigid_torque(
            &p,
            th,
            [delta[0] * rate_norm, delta[1] * rate_norm],
            [delta[0] * acc_norm, delta[1] * acc_norm],
        );
        for (r, (flexible, rigid)) in s.torque.iter().zip(rigid).enumerate() {
            let rel = (flexible - rigid).abs() / rigid.abs();
            println!(
                "t {} joint {}: flexible {flexible} rigid {rigid} rel {rel:e}",
                s.t,
                r + 1
            );
            assert!(rel < 1e-5);
        }
    }
}

/// Truth: a converged solution does not move when the tolerance tightens. Default design,
/// default tolerances versus rtol / 100: ve and md agree to 1e-6 relative (issue requirement).
#[test]
fn outputs_converge_when_rtol_tightens() {
    let p = ArmParams::default();
    let base = simulate(&p).unwrap();
    let mut tight = p.clone();
    tight.set_value("rtol", p.rtol / 100.0).unwrap();
    let fine = simulate(&tight).unwrap();
    for (name, a, b) in [
        ("ve", base.ve, fine.ve),
        ("md", base.md, fine.md),
        ("residual", base.residual, fine.residual),
        ("peak_torque1", base.peak_torque[0], fine.peak_torque[0]),
        ("peak_torque2", base.peak_torque[1], fine.peak_torque[1]),
    ] {
        println!("{name}: {a} vs {b} (rel {:e})", (a - b).abs() / b.abs());
    }
    assert!((base.ve - fine.ve).abs() < 1e-6 * fine.ve);
    assert!((base.md - fine.md).abs() < 1e-6 * fine.md);
}

/// Truth: md and residual are the maxima of the continuous |d(t)| of the dense output. Checked
/// against a brute-force search of the same trajectory: a 20 us grid over the whole run, then a
/// 2 ns grid around the grid's best point. Stiffest corner of the study (modes up to ~5000 rad/s,
/// where a 1 ms grid reads md 8e-4 low) and the mid design.
#[test]
fn md_and_residual_are_continuous_time_maxima() {
    for (length, thickness, width) in [(0.2, 0.004, 0.07), (0.8, 0.0025, 0.055)] {
        let mut p = ArmParams::default();
        for link in ["1", "2"] {
            p.set_value(&format!("L{link}"), length).unwrap();
            p.set_value(&format!("T{link}"), thickness).unwrap();
            p.set_value(&format!("W{link}"), width).unwrap();
        }
        let out = simulate(&p).unwrap();
        let end = p.duration + p.settle;
        let brute = |from: f64, to: f64| -> f64 {
            let norm = |d: [f64; 2]| (d[0] * d[0] + d[1] * d[1]).sqrt();
            let n = ((to - from) / 2e-5) as usize;
            let grid: Vec<f64> = (0..=n)
                .map(|i| from + (to - from) * i as f64 / n as f64)
                .collect();
            let coarse = simulate_trajectory(&p, &grid).unwrap();
            let best = coarse
                .iter()
                .max_by(|a, b| norm(a.deflection).total_cmp(&norm(b.deflection)))
                .unwrap();
            let fine: Vec<f64> = (0..=20000)
                .map(|i| (best.t - 2e-5 + 2e-9 * i as f64).clamp(from, to))
                .collect();
            let fine = simulate_trajectory(&p, &fine).unwrap();
            let top = fine
                .iter()
                .max_by(|a, b| norm(a.deflection).total_cmp(&norm(b.deflection)))
                .unwrap();
            println!("brute-force maximum at t = {} s", top.t);
            norm(top.deflection)
        };
        let (md, residual) = (brute(0.0, end), brute(p.duration, end));
        let millisecond: Vec<f64> = (0..=3000).map(|i| i as f64 * 1e-3).collect();
        let coarse = simulate_trajectory(&p, &millisecond).unwrap();
        let coarse_md = coarse
            .iter()
            .map(|s| (s.deflection[0].powi(2) + s.deflection[1].powi(2)).sqrt())
            .fold(0.0, f64::max);
        println!(
            "a 1 ms grid gives md {coarse_md} ({:.2e} low)",
            1.0 - coarse_md / md
        );
        println!(
            "L {length}: md {} vs brute force {md} (rel {:e}); residual {} vs {residual}",
            out.md,
            (out.md - md) / md,
            out.residual
        );
        assert!((out.md - md).abs() < 1e-9 * md);
        assert!((out.residual - residual).abs() < 1e-9 * residual);
    }
}

/// Truth: peak_torque and peak_stress are the maxima of the continuous |tau_r(t)| and
/// sigma_r(t) of the dense output (the search evaluates a step's midpoint dynamics only where
/// the step could hold a new peak). Checked against a brute-force search of the same trajectory,
/// as md above: a 20 us grid over the whole run, then a 2 ns grid around the grid's best point.
/// The stiff corner (stability-bound steps) and the mid design, with the shipped korayem2013
/// integrator (velocity Verlet, rtol 2e-3, geometrically exact) and the default Dormand-Prince.
#[test]
fn peak_torques_and_stresses_are_continuous_time_maxima() {
    for (length, thickness, width) in [(0.2, 0.004, 0.07), (0.8, 0.0025, 0.055)] {
        for shipped in [true, false] {
            let mut p = ArmParams::default();
            for link in ["1", "2"] {
                p.set_value(&format!("L{link}"), length).unwrap();
                p.set_value(&format!("T{link}"), thickness).unwrap();
                p.set_value(&format!("W{link}"), width).unwrap();
            }
            if shipped {
                for (name, value) in [
                    ("formulation", "geometrically_exact"),
                    ("integrator", "velocity_verlet"),
                    ("rtol", "2e-3"),
                ] {
                    p.set(name, value).unwrap();
                }
            }
            let out = simulate(&p).unwrap();
            let end = p.duration + p.settle;
            let signals: [(&str, f64, fn(&flexsa::model::TrajectorySample) -> f64); 4] = [
                ("peak_torque1", out.peak_torque[0], |s| s.torque[0].abs()),
                ("peak_torque2", out.peak_torque[1], |s| s.torque[1].abs()),
                ("peak_stress1", out.peak_stress[0], |s| s.root_stress[0]),
                ("peak_stress2", out.peak_stress[1], |s| s.root_stress[1]),
            ];
            let n = (end / 2e-5) as usize;
            let grid: Vec<f64> = (0..=n).map(|i| end * i as f64 / n as f64).collect();
            let coarse = simulate_trajectory(&p, &grid).unwrap();
            for (name, peak, signal) in signals {
                let best = coarse
                    .iter()
                    .max_by(|a, b| signal(a).total_cmp(&signal(b)))
                    .unwrap();
                let fine: Vec<f64> = (0..=20000)
                    .map(|i| (best.t - 2e-5 + 2e-9 * i as f64).clamp(0.0, end))
                    .collect();
                let brute = simulate_trajectory(&p, &fine)
                    .unwrap()
                    .iter()
                    .map(signal)
                    .fold(0.0, f64::max);
                println!(
                    "L {length} shipped {shipped}: {name} {peak} vs brute force {brute} at {} s (rel {:e})",
                    best.t,
                    (peak - brute) / brute
                );
                assert!((peak - brute).abs() < 1e-9 * brute, "{name}");
            }
        }
    }
}

/// Truth: with no settle time the residual interval [T, T] is the single instant T, so residual
/// = |d(T)|; trajectory times outside the run are rejected by name.
#[test]
fn zero_settle_residual_is_the_end_deflection() {
    let mut p = ArmParams::default();
    p.set_value("settle", 0.0).unwrap();
    let out = simulate(&p).unwrap();
    let end = simulate_trajectory(&p, &[p.duration]).unwrap();
    let d = end[0].deflection;
    let at_end = (d[0] * d[0] + d[1] * d[1]).sqrt();
    assert!(
        (out.residual - at_end).abs() < 1e-12 * at_end,
        "{} vs {at_end}",
        out.residual
    );
    let err = simulate_trajectory(&p, &[0.5, 7.0])
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("`times`") && err.contains("ascending times within [0, 2] s"),
        "{err}"
    );
}

/// A design whose integration diverges (two turns of each joint in 10 ms, the largest angle
/// the parameters accept) is an error value the batch records as a failed design, never a
/// panic and never a non-finite output (issue 8).
#[test]
fn a_diverging_design_is_an_error_not_a_panic() {
    let mut p = ArmParams::default();
    p.set("theta_end", "720,720").unwrap();
    p.set_value("duration", 0.01).unwrap();
    let result = std::panic::catch_unwind(|| simulate(&p));
    let outcome = result.expect("no panic");
    assert!(outcome.is_err(), "{outcome:?}");
    let study = flexsa::study::Study::parse(
        r#"{ "name": "diverging", "model": { "type": "flexible_arm", "fixed": { "theta_end": "720,720", "duration": "10 ms" } },
             "factors": [ { "name": "L1", "min": 70, "max": 90, "unit": "cm" } ],
             "outputs": ["md"], "sampling": { "base_samples": 4 } }"#,
    )
    .expect("a valid study");
    use flexsa::batch::{DesignStatus, Evaluator, StudyEvaluator};
    let evaluator = StudyEvaluator::new(&study);
    let mut out = vec![0.0; evaluator.output_names().len()];
    let status = evaluator.evaluate(&[0.8], &mut out);
    assert!(
        matches!(status, DesignStatus::Failed { ref error, .. } if error.contains("integration failed")),
        "{status:?}"
    );
}
