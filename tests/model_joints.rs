//! Elastic joints (Spong's model, `model::joint`), each test against an independent truth:
//! (a) the two-inertia natural frequency sqrt(k (1/J_m + 1/J_l)) of one gear with rigid links
//! and the opposite joint locked, measured from a free oscillation; (b) the conservation laws,
//! which tests/model_physics.rs runs on every formulation and integrator with elastic joints as
//! with rigid ones; (c) k -> infinity recovers the rigid-joint results; (d) the static gear twist
//! under the constant-acceleration phase equals the inertial torque over k.

use flexsa::model::{simulate, simulate_trajectory, simulate_with_stats, ArmOutputs, ArmParams};

fn params(sets: &[(&str, &str)]) -> ArmParams {
    let mut p = ArmParams::default();
    for (name, value) in sets {
        p.set(name, value).unwrap();
    }
    p.validate().unwrap();
    p
}

/// Short, thick links with 100x aluminium's modulus: "rigid" links. First clamped bending
/// frequency (1.875/L)^2 sqrt(EI/m) = 5740 rad/s, so a gear mode near 40 rad/s is shifted by
/// the links' compliance by O((40/5740)^2) = 5e-5.
const RIGID_LINKS: [(&str, &str); 8] = [
    ("L1", "0.3"),
    ("L2", "0.3"),
    ("T1", "1 cm"),
    ("T2", "1 cm"),
    ("W1", "5 cm"),
    ("W2", "5 cm"),
    ("youngs_modulus", "7000 GPa"),
    ("zeta", "0"),
];

/// Link i's mass per length, kg/m.
fn mass_per_length(p: &ArmParams, link: usize) -> f64 {
    let (w, t) = if link == 0 {
        (p.width1, p.thickness1)
    } else {
        (p.width2, p.thickness2)
    };
    p.density * w * t
}

/// Crossing times of the sign changes of samples (t, x), by linear interpolation (exact to
/// O(dt^3) at the zero of a sinusoid, where its curvature vanishes).
fn zero_crossings(samples: &[(f64, f64)]) -> Vec<f64> {
    samples
        .windows(2)
        .filter(|w| w[0].1 * w[1].1 < 0.0)
        .map(|w| w[0].0 - w[0].1 * (w[1].0 - w[0].0) / (w[1].1 - w[0].1))
        .collect()
}

/// Angular frequency from the mean spacing of the zero crossings of the gear twist
/// motor - link angle of `joint` after t_free, rad/s.
fn measured_frequency(p: &ArmParams, joint: usize, t_free: f64) -> f64 {
    let end = p.duration + p.settle;
    let count = 20_000;
    let times: Vec<f64> = (0..=count)
        .map(|k| t_free + (end - t_free) * k as f64 / count as f64)
        .collect();
    let samples = simulate_trajectory(p, &times).unwrap();
    let twist: Vec<(f64, f64)> = samples
        .iter()
        .map(|s| (s.t, s.motor_angle.unwrap()[joint] - s.coordinates[joint]))
        .collect();
    let crossings = zero_crossings(&twist);
    assert!(crossings.len() > 10, "{} crossings", crossings.len());
    let span = crossings[crossings.len() - 1] - crossings[0];
    std::f64::consts::PI * (crossings.len() - 1) as f64 / span
}

/// (a) Truth: a motor rotor J_m and a link J_l coupled by a spring k, no other forces, form the
/// two-inertia oscillator whose twist has w = sqrt(k (1/J_m + 1/J_l)) (textbook; Spong 1987).
/// Joint 2 elastic, joint 1 locked by a hub of 1e4 kg m^2 (its reaction rotates it by ~1e-6 of
/// link 2's motion). The torque drive's bang-bang on motor 2 (+0.2 N m on [0, 0.1 s), -0.2 on
/// [0.1, 0.2 s)) gives zero net angular momentum, after which the twist oscillates freely.
/// J_l = m2 L2^3/3 + m_p L2^2 + J_p + J_h2 (link 2 and its lumps about joint 2).
/// Measured: -3.8e-5 relative; bound 2e-4 (the links' compliance in series with the gear,
/// O((w/w_link)^2), and the crossings; with k2 = 10 it was -1.6e-4).
#[test]
fn gear_frequency_with_a_free_motor_is_the_two_inertia_frequency() {
    let mut sets = RIGID_LINKS.to_vec();
    sets.extend([
        ("drive", "torque"),
        ("hub1_inertia", "1e4"),
        ("payload_mass", "0.1"),
        ("payload_inertia", "1e-4"),
        ("joint2_inertia", "2e-4"),
        ("joint2_stiffness", "2.5"),
        ("motor2_inertia", "0.01"),
        ("torque1", "0"),
        ("torque2", "0.05"),
        ("torque_switch", "0.1"),
        ("duration", "0.5"),
        ("settle", "3.5"),
        ("rtol", "1e-9"),
    ]);
    let mut p = params(&sets);
    if let Ok(e) = std::env::var("JOINT_TEST_E") {
        p.set("youngs_modulus", &e).unwrap();
    }
    let link = mass_per_length(&p, 1) * p.length2.powi(3) / 3.0
        + p.payload_mass * p.length2.powi(2)
        + p.payload_inertia
        + p.joint2_inertia;
    let motor = p.joints.motor_inertia[1].unwrap();
    let k = p.joints.stiffness[1].unwrap();
    let expected = (k * (1.0 / motor + 1.0 / link)).sqrt();
    let measured = measured_frequency(&p, 1, 0.25);
    let rel = (measured - expected) / expected;
    println!("joint 2: J_l = {link} kg m^2, expected {expected} rad/s, measured {measured} (rel {rel:.2e})");
    assert!(rel.abs() < 2e-4, "relative error {rel:e}");
}

/// (a), joint 1: the motor prescribed (an ideal servo: the J_m -> infinity limit of the same
/// formula, w = sqrt(k/J_l)) and joint 2 rigid and prescribed, hence locked at 0 while the
/// manoeuvre turns joint 1 by 30 deg; after the motion ends (T = 0.5 s) the arm swings on the
/// gear. J_l = J_h1 + m1 L1^3/3 + m_h2 L1^2 + J_h2 + m2 ((L1 + L2)^3 - L1^3)/3
/// + m_p (L1 + L2)^2 + J_p, the straight arm about joint 1. Both formulations.
/// Measured: -8.9e-5 in both formulations, the links' compliance in series with the gear
/// (w = 15.7 rad/s against the locked arm's ~1000 rad/s: (w/w_link)^2 = 2.5e-4; at k1 = 400 it
/// was -8.9e-4, scaling with k); bound 2e-4.
#[test]
fn gear_frequency_with_the_motor_held_is_sqrt_k_over_link_inertia() {
    for formulation in ["assumed_modes", "geometrically_exact"] {
        let mut sets = RIGID_LINKS.to_vec();
        sets.extend([
            ("formulation", formulation),
            ("hub1_inertia", "0.01"),
            ("joint2_mass", "0.2"),
            ("joint2_inertia", "1e-3"),
            ("payload_mass", "0.1"),
            ("payload_inertia", "1e-4"),
            ("theta_end", "30,0"),
            ("joint1_stiffness", "40"),
            ("duration", "0.5"),
            ("settle", "4"),
            ("rtol", "1e-9"),
        ]);
        let p = params(&sets);
        let (l1, l2) = (p.length1, p.length2);
        let link = p.hub1_inertia
            + mass_per_length(&p, 0) * l1.powi(3) / 3.0
            + p.joint2_mass * l1 * l1
            + p.joint2_inertia
            + mass_per_length(&p, 1) * ((l1 + l2).powi(3) - l1.powi(3)) / 3.0
            + p.payload_mass * (l1 + l2).powi(2)
            + p.payload_inertia;
        let expected = (p.joints.stiffness[0].unwrap() / link).sqrt();
        let measured = measured_frequency(&p, 0, 0.5);
        let rel = (measured - expected) / expected;
        println!("{formulation}, joint 1: J_l = {link} kg m^2, expected {expected} rad/s, measured {measured} (rel {rel:.2e})");
        assert!(rel.abs() < 2e-4, "{formulation}: relative error {rel:e}");
    }
}

fn relative_differences(a: &ArmOutputs, b: &ArmOutputs) -> Vec<(&'static str, f64)> {
    let rel = |x: f64, y: f64| ((x - y) / y).abs();
    vec![
        ("ve", rel(a.ve, b.ve)),
        ("md", rel(a.md, b.md)),
        ("residual", rel(a.residual, b.residual)),
        ("peak_torque1", rel(a.peak_torque[0], b.peak_torque[0])),
        ("peak_torque2", rel(a.peak_torque[1], b.peak_torque[1])),
        ("peak_stress1", rel(a.peak_stress[0], b.peak_stress[0])),
        ("peak_stress2", rel(a.peak_stress[1], b.peak_stress[1])),
    ]
}

/// (c) Truth: as k -> infinity the gear twist tau/k vanishes and the arm is the rigid-joint arm.
/// Prescribed drive, mid design, both formulations, J_m = 0, gear damping giving the joint mode
/// a damping ratio of about 0.05 (without it the acceleration jumps leave a gear ringing of
/// amplitude ~ tau/k). The outputs' distance from the rigid-joint run falls like 1/k (measured,
/// assumed modes, largest over ve, md, residual, peak torques and stresses: 3.3e-3 at k = 1e4,
/// 3.2e-5 at 1e6, 3.2e-7 at 1e8 N m/rad, peak_stress2): at 1e8 within 2e-6, and 1e4 must be
/// over 1000x farther, so the bound cannot hold by accident; the geometrically exact
/// formulation at 1e6 within 1e-4 and 50x closer than at 1e4 (measured 1.5e-3 and 1.4e-5). k = 1e8 puts the gear mode at
/// ~4e4 rad/s: the explicit stepper takes its stability-bound steps there (see the note).
#[test]
fn stiff_gears_recover_the_rigid_joint_arm() {
    for formulation in ["assumed_modes", "geometrically_exact"] {
        let rigid = simulate(&params(&[("formulation", formulation)])).unwrap();
        let gear = |k: f64| {
            // Joint mode sqrt(k/J_l), J_l ~ 0.5 kg m^2: damping 2 * 0.05 * sqrt(k J_l).
            let c = (0.1 * (k * 0.5f64).sqrt()).to_string();
            let k = k.to_string();
            simulate(&params(&[
                ("formulation", formulation),
                ("joint1_stiffness", &k),
                ("joint2_stiffness", &k),
                ("joint1_damping", &c),
                ("joint2_damping", &c),
            ]))
            .unwrap()
        };
        let worst = |o: &ArmOutputs| {
            relative_differences(o, &rigid)
                .into_iter()
                .fold(("", 0.0f64), |a, b| if b.1 > a.1 { b } else { a })
        };
        let soft = worst(&gear(1e4));
        // The geometrically exact right-hand side costs ~7x more: its check stops at 1e6.
        let (k_stiff, bound, ratio) = if formulation == "assumed_modes" {
            (1e8, 2e-6, 1000.0)
        } else {
            (1e6, 1e-4, 50.0)
        };
        let stiff_outputs = gear(k_stiff);
        let stiff = worst(&stiff_outputs);
        println!(
            "{formulation}: k = 1e4 worst {soft:?}; {k_stiff:e} {stiff:?}; twist there: {:?}",
            stiff_outputs.joint_deflection1
        );
        assert!(stiff.1 < bound, "{formulation}: {stiff:?}");
        assert!(
            soft.1 > ratio * stiff.1,
            "{formulation}: {soft:?} vs {stiff:?}"
        );
    }
}

/// (c) with the implicit integrator, where the explicit ones cannot go: undamped gears of
/// k = 1e7 and 1e9 N m/rad (gear modes near 4.5e3 and 4.5e4 rad/s on the mid design; Dormand-Prince
/// needs 5.5 million right-hand sides at 1e7 and does not finish 1e9 within its step limit).
/// Truth: the rigid-joint arm (Dormand-Prince at rtol 1e-8), which the gears' twist tau/k
/// (< 1e-8 rad at 1e9) cannot move by more than 1e-7. `integrator=generalized_alpha` at rtol
/// 1e-6 must give ve, md and residual within 1e-3 of it on both formulations (measured: at most
/// 4.0e-5 geometrically exact, 2.0e-4 assumed modes, both at 1e9) in at most 2e5 right-hand
/// sides (measured 1.8e4 to 1.4e5).
#[test]
fn stiff_gears_with_the_implicit_integrator_recover_the_rigid_joint_arm() {
    for formulation in ["assumed_modes", "geometrically_exact"] {
        let rigid = simulate(&params(&[
            ("formulation", formulation),
            ("integrator", "dopri5"),
            ("rtol", "1e-8"),
        ]))
        .unwrap();
        for k in ["1e7", "1e9"] {
            let (gear, stats) = simulate_with_stats(&params(&[
                ("formulation", formulation),
                ("integrator", "generalized_alpha"),
                ("rtol", "1e-6"),
                ("joint1_stiffness", k),
                ("joint2_stiffness", k),
            ]))
            .unwrap();
            let differences = relative_differences(&gear, &rigid);
            println!(
                "{formulation} k = {k}: {:?}, {} right-hand sides",
                &differences[..3],
                stats.rhs_evaluations
            );
            for (name, difference) in &differences[..3] {
                assert!(
                    *difference < 1e-3,
                    "{formulation} k = {k}: {name} {difference:e}"
                );
            }
            assert!(stats.rhs_evaluations < 200_000, "{}", stats.rhs_evaluations);
        }
    }
}

/// (c) under the pd drive: the motor's rotor with a rigid gear is a hub inertia (joint 1's
/// rotor turns with theta1), so joint 1 elastic with J_m1 = 0.02 kg m^2 must tend to the
/// rigid-joint arm with hub1_inertia = 0.02. Measured largest relative difference over ve, md,
/// residual and the peak torques: 2.6e-5 at k = 1e6, 5.4e-7 at 1e8 (peak_torque2; 285k steps:
/// the motor mode sqrt(k/J_m) = 7e4 rad/s bounds the explicit step); bound 2e-6 at 1e8, and
/// 1e6 over 20x farther. The root stresses come from the gear's torque k (theta_m - theta)
/// (`ModalArm::root_stress`), a twist of ~1e-8 rad read from two angles each integrated to rtol
/// 1e-6 of ~1.6 rad, so they stop converging with k: measured 2.6e-5 at 1e6 and 1.7e-4 at 1e8
/// (peak_stress1); bound 1e-3 at both.
#[test]
fn stiff_gear_under_pd_recovers_the_rigid_joint_arm_with_the_rotor_as_hub() {
    let rigid = simulate(&params(&[("drive", "pd"), ("hub1_inertia", "0.02")])).unwrap();
    let run = |k: f64| {
        // Gear damping ratio ~0.05 on the motor-link mode sqrt(k/J_m).
        let c = (0.1 * (k * 0.02).sqrt()).to_string();
        let k = k.to_string();
        let (out, stats) = simulate_with_stats(&params(&[
            ("drive", "pd"),
            ("joint1_stiffness", &k),
            ("joint1_damping", &c),
            ("motor1_inertia", "0.02"),
        ]))
        .unwrap();
        let (stresses, states): (Vec<_>, Vec<_>) = relative_differences(&out, &rigid)
            .into_iter()
            .partition(|(name, _)| name.starts_with("peak_stress"));
        let worst = |v: Vec<(&'static str, f64)>| {
            v.into_iter()
                .fold(("", 0.0f64), |a, b| if b.1 > a.1 { b } else { a })
        };
        (worst(states), worst(stresses), stats.accepted_steps)
    };
    let (soft, soft_stress, soft_steps) = run(1e6);
    let (stiff, stiff_stress, stiff_steps) = run(1e8);
    println!(
        "k 1e6: worst {soft:?}, {soft_stress:?} ({soft_steps} steps); k 1e8: worst {stiff:?}, {stiff_stress:?} ({stiff_steps} steps)"
    );
    assert!(stiff.1 < 2e-6, "{stiff:?}");
    assert!(soft.1 > 20.0 * stiff.1, "{soft:?} vs {stiff:?}");
    assert!(
        soft_stress.1 < 1e-3 && stiff_stress.1 < 1e-3,
        "{soft_stress:?}, {stiff_stress:?}"
    );
}

/// (d) Truth: under a constant acceleration alpha of the motor the link, once the gear's
/// transient has decayed, accelerates with it, so the spring carries the inertial torque:
/// theta_m - theta = J_l alpha / k. Joint 1 elastic (prescribed motor), joint 2 locked at 0
/// (so h = 0 and J_l is the straight arm's inertia about joint 1, as in (a)), rigid links;
/// trapezoidal profile alpha = delta / (a (1 - a) T^2); gear damping ratio 0.5 on the gear mode
/// sqrt(k/J_l) = 157 rad/s (its transient is down by e^-27 at t = 0.35 s < aT = 0.4 s) and link
/// damping 0.05 (the links' own ringing, ~1000 rad/s, down by e^-17). Measured -7e-11
/// (assumed modes) and -1.2e-9 (geometrically exact); bound 1e-6.
#[test]
fn static_gear_twist_under_constant_acceleration_is_inertial_torque_over_k() {
    for formulation in ["assumed_modes", "geometrically_exact"] {
        let mut sets = RIGID_LINKS.to_vec();
        sets.extend([
            ("formulation", formulation),
            ("hub1_inertia", "0.01"),
            ("joint2_mass", "0.2"),
            ("payload_mass", "0.1"),
            ("theta_end", "60,0"),
            ("joint1_stiffness", "4000"),
            ("zeta", "0.05"),
        ]);
        let mut p = params(&sets);
        let (l1, l2) = (p.length1, p.length2);
        let link = p.hub1_inertia
            + mass_per_length(&p, 0) * l1.powi(3) / 3.0
            + p.joint2_mass * l1 * l1
            + mass_per_length(&p, 1) * ((l1 + l2).powi(3) - l1.powi(3)) / 3.0
            + p.payload_mass * (l1 + l2).powi(2);
        let k = p.joints.stiffness[0].unwrap();
        // Damping ratio 0.5 of the gear mode sqrt(k/J_l).
        p.set_value("joint1_damping", (k * link).sqrt()).unwrap();
        let a = p.accel_fraction;
        let alpha = (p.theta_end[0] - p.theta_start[0]) / (a * (1.0 - a) * p.duration.powi(2));
        let expected = link * alpha / k;
        let s = &simulate_trajectory(&p, &[0.35]).unwrap()[0];
        let twist = s.motor_angle.unwrap()[0] - s.coordinates[0];
        let rel = (twist - expected) / expected;
        println!("{formulation}: J_l {link} kg m^2, alpha {alpha} rad/s^2, twist {twist} rad, expected {expected} (rel {rel:.2e})");
        assert!(rel.abs() < 1e-6, "{formulation}: {rel:e}");
        let out = simulate(&p).unwrap();
        // The run's maximum twist is at least the static one (the outputs see it).
        assert!(out.joint_deflection1.unwrap() >= twist * (1.0 - 1e-9));
        assert_eq!(out.joint_deflection2, Some(0.0), "joint 2 is rigid");
    }
}

/// Rigid-joint outputs and serialisation are unchanged: no joint fields, no joint outputs.
#[test]
fn rigid_joints_have_no_joint_outputs() {
    let out = simulate(&ArmParams::default()).unwrap();
    assert!(out.joint_deflection1.is_none() && out.joint_residual.is_none());
    let json = serde_json::to_value(out).unwrap();
    assert!(json.get("joint_deflection1").is_none());
    let params = serde_json::to_value(ArmParams::default()).unwrap();
    assert!(params.get("joint1_stiffness").is_none());
    let p = params_of_elastic();
    let v = serde_json::to_value(&p).unwrap();
    assert_eq!(v["joint1_stiffness"].as_f64(), Some(50.0));
    assert!(v.get("joint2_stiffness").is_none());
}

fn params_of_elastic() -> ArmParams {
    params(&[("joint1_stiffness", "50")])
}
