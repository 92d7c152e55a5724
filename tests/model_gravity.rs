//! The arm in a vertical plane (`gravity`, `model::gravity`) against independent truths: the
//! uniform cantilever's sag under its own weight, Greenhill's self-weight buckling of a column,
//! rest (an arm held still under its weight stays still), the PD loop's static error, and the
//! vibration measure at a vanishing weight. Energy conservation with the weight's potential, on
//! every formulation, integrator and joint model, is in tests/model_physics.rs.

use flexsa::model::{simulate, simulate_trajectory, ArmParams, SimError};

const FORMULATIONS: [&str; 2] = ["assumed_modes", "geometrically_exact"];

fn arm(formulation: &str, settings: &[(&str, f64)]) -> ArmParams {
    let mut p = ArmParams::default();
    p.set("formulation", formulation).unwrap();
    for (name, value) in settings {
        p.set_value(name, *value).unwrap();
    }
    p
}

/// The links' mass per length (kg/m) and flexural rigidity (N m^2) of a design whose two links
/// have the same section.
fn section(p: &ArmParams) -> (f64, f64) {
    let m = p.density * p.width1 * p.thickness1;
    let ei = p.youngs_modulus * p.width1 * p.thickness1.powi(3) / 12.0;
    (m, ei)
}

/// Truth: Euler-Bernoulli's uniform cantilever under its own weight q = m g sags at its tip by
/// q L^4 / (8 E I). The straight arm held at theta = (0, 0) by the prescribed drive is such a
/// cantilever of length L1 + L2 when both links have the same section and there are no lumped
/// masses. At small deflection (sag 0.37 % of the reach, E x 100; and at 2 and 0.5 m/s^2) the
/// default basis, 2 functions per link, gives it within 0.02 % in both formulations (measured
/// -0.018 % to -0.019 %); the target is 0.5 %, asserted 0.1 %.
#[test]
fn sag_of_the_straight_arm_is_the_uniform_cantilevers() {
    for formulation in FORMULATIONS {
        for gravity in [9.81, 2.0, 0.5] {
            let p = arm(
                formulation,
                &[
                    ("youngs_modulus", 70e11),
                    ("gravity", gravity),
                    ("theta_end1", 0.0),
                    ("theta_end2", 0.0),
                ],
            );
            let (m, ei) = section(&p);
            let reach = p.length1 + p.length2;
            let analytic = m * gravity * reach.powi(4) / (8.0 * ei);
            let sag = simulate(&p).unwrap().static_sag.unwrap();
            let error = sag / analytic - 1.0;
            println!("{formulation} g {gravity}: sag {sag:.6e} m, analytic {analytic:.6e} m ({error:+.2e})");
            assert!(
                error.abs() < 1e-3,
                "{formulation} at g {gravity}: {error:e}"
            );
        }
    }
}

/// Truth: Greenhill (1881): a uniform column clamped at its foot and free at its top buckles
/// under its own weight when q L^3 / (E I) exceeds 7.8373. The arm standing up straight,
/// theta = (90 deg, 0), both links of one section, is such a column of length L1 + L2: below the
/// critical weight it has a stable rest (straight, no sag), above it none, and the run is a
/// failed design (`NoRest`), never a number. Both formulations, the assumed-modes one through
/// its weight's foreshortening terms (`model::assumed_modes::gravity`); their critical weights,
/// found by bisection with `flexsa simulate`, are the same: 1.00080 x Greenhill's with the
/// default 2 functions per link, 1.00006 x with 3, 1.00002 x with 4 (Ritz: from above). Asserted
/// at 0.5 % above, and at a spread of loads below, where the straight column must stand at every
/// one (a start at rest whose force is rounding noise once failed at some of them).
#[test]
fn an_arm_standing_up_buckles_under_its_weight_at_greenhills_load() {
    for formulation in FORMULATIONS {
        for (ratio, stands) in [
            (0.5, true),
            (0.9, true),
            (0.921, true),
            (0.96, true),
            (0.995, true),
            (1.005, false),
        ] {
            let mut p = arm(
                formulation,
                &[
                    ("theta_start1", std::f64::consts::FRAC_PI_2),
                    ("theta_end1", std::f64::consts::FRAC_PI_2),
                    ("theta_end2", 0.0),
                    ("duration", 0.2),
                    ("settle", 0.1),
                ],
            );
            let (m, ei) = section(&p);
            let reach = p.length1 + p.length2;
            let critical = 7.8373 * ei / (m * reach.powi(3));
            p.set_value("gravity", ratio * critical).unwrap();
            match (stands, simulate(&p)) {
                (true, Ok(o)) => assert!(o.static_sag.unwrap() < 1e-9 * reach, "{o:?}"),
                (false, Err(SimError::NoRest { .. })) => {}
                (_, other) => panic!("{formulation} at {ratio} x the critical weight: {other:?}"),
            }
        }
    }
}

/// Truth: rest. A run starts at the static equilibrium of its start pose, so an arm that is
/// told to hold its pose (theta_end = theta_start) under its weight does not move: its deviation
/// stays the static sag, md and residual equal `static_sag` (prescribed drive: measured 1e-13 to
/// 4e-11 relative, asserted 1e-9). The pd drive settles by the difference between the rigid
/// arm's weight in its feed-forward and the bent arm's (measured 1.1e-4 to 7.4e-4, asserted
/// 2e-3). What `ve_dynamic` keeps of such a run is the first-order shape's own error, of the
/// order of sag/reach relative, so of (sag/reach)^2 of `ve` (measured 0.41 to 0.86 of it, asserted
/// 2). Every formulation, rigid and elastic joints, a pose of links at 40 and -30 deg.
#[test]
fn an_arm_held_still_stays_at_rest() {
    let pose = [40f64.to_radians(), -70f64.to_radians()];
    for formulation in FORMULATIONS {
        for drive in ["prescribed", "pd"] {
            for elastic in [false, true] {
                let mut p = arm(
                    formulation,
                    &[
                        ("L1", 0.5),
                        ("L2", 0.4),
                        ("T1", 0.004),
                        ("T2", 0.003),
                        ("payload_mass", 0.1),
                        ("gravity", 9.81),
                        ("theta_start1", pose[0]),
                        ("theta_start2", pose[1]),
                        ("theta_end1", pose[0]),
                        ("theta_end2", pose[1]),
                    ],
                );
                p.set("drive", drive).unwrap();
                if elastic {
                    for (name, value) in [
                        ("joint1_stiffness", 200.0),
                        ("joint2_stiffness", 80.0),
                        ("motor1_inertia", 0.02),
                        ("motor2_inertia", 0.005),
                    ] {
                        p.set_value(name, value).unwrap();
                    }
                }
                let o = simulate(&p).unwrap();
                let sag = o.static_sag.unwrap();
                let moved = (o.md / sag - 1.0).abs().max((o.residual / sag - 1.0).abs());
                let dynamic = o.ve_dynamic.unwrap() / o.ve;
                println!(
                    "{formulation} {drive} elastic {elastic}: sag {sag:.4e} m, md/sag - 1 {:.2e}, residual/sag - 1 {:.2e}, ve_dynamic/ve {dynamic:.2e}",
                    o.md / sag - 1.0,
                    o.residual / sag - 1.0
                );
                let bound = if drive == "prescribed" { 1e-9 } else { 2e-3 };
                assert!(
                    moved < bound,
                    "{formulation} {drive} {elastic}: moved {moved:e}"
                );
                let sag_share = sag / (p.length1 + p.length2);
                println!(
                    "    ve_dynamic/ve over (sag/reach)^2: {:.2}",
                    dynamic / sag_share.powi(2)
                );
                assert!(
                    dynamic < 2.0 * sag_share.powi(2),
                    "{formulation} {drive} {elastic}: ve_dynamic/ve {dynamic:e}"
                );
            }
        }
    }
}

/// Truth: a PD loop with feed-forward tau_ff holds its set point with the error e = (tau_needed -
/// tau_ff) / kp. With the rigid arm's weight in the feed-forward only the bent arm's difference
/// is left; without it the whole weight torque G1 would be (e = G1 / kp). The end angle of a
/// stiff arm (E x 100) after the move and a settle of 3 s: measured 6.6e-5 rad in both
/// formulations against G1 / kp = 3.6e-2 rad; asserted below 1 % of G1 / kp.
#[test]
fn the_pd_feed_forward_carries_the_weight() {
    for formulation in FORMULATIONS {
        let p = arm(
            formulation,
            &[
                ("youngs_modulus", 70e11),
                ("gravity", 9.81),
                ("theta_end1", 30f64.to_radians()),
                ("theta_end2", 30f64.to_radians()),
                ("settle", 3.0),
            ],
        );
        let mut p = p;
        p.set("drive", "pd").unwrap();
        let end = p.duration + p.settle;
        let sample = simulate_trajectory(&p, &[end]).unwrap();
        let error = (sample[0].coordinates[0] - p.theta_end[0]).abs();
        // The weight torque at joint 1 in the end pose, N m.
        let m = p.density * p.width1 * p.thickness1;
        let (l1, l2) = (p.length1, p.length2);
        let (c1, c12) = (
            p.theta_end[0].cos(),
            (p.theta_end[0] + p.theta_end[1]).cos(),
        );
        let g1 = 9.81 * (m * l1 * l1 / 2.0 * c1 + m * l2 * (l1 * c1 + l2 / 2.0 * c12));
        let without = g1 / p.kp[0];
        println!("{formulation}: end error {error:.3e} rad, without the weight's feed-forward {without:.3e} rad");
        assert!(error < 0.01 * without, "{formulation}: {error:e}");
    }
}

/// Truth: at a vanishing weight the quasi-static shape vanishes, so `ve_dynamic` is the
/// integral of |d|^2, which `ve` integrates independently (as a state of the integrator, where
/// `ve_dynamic` is Simpson's rule over the accepted steps). Default design and manoeuvre, both
/// formulations, g = 1e-9 m/s^2 against the horizontal run's ve: measured -8.8e-11 and
/// -9.6e-12 relative, asserted 1e-8.
#[test]
fn ve_dynamic_is_ve_at_a_vanishing_weight() {
    for formulation in FORMULATIONS {
        let horizontal = simulate(&arm(formulation, &[])).unwrap();
        let faint = simulate(&arm(formulation, &[("gravity", 1e-9)])).unwrap();
        let rel = faint.ve_dynamic.unwrap() / horizontal.ve - 1.0;
        println!("{formulation}: ve_dynamic/ve - 1 = {rel:.2e}");
        assert!(rel.abs() < 1e-8, "{formulation}: {rel:e}");
    }
}

/// Truth: statics. The straight arm held level at theta = (0, 0) under its weight is a cantilever
/// whose root carries the moment of everything beyond it: link 1's root q (L1 + L2)^2 / 2 with
/// q = m g, link 2's root q L2^2 / 2, so the joint torques are those moments and the root
/// stresses are them over W T^2 / 6. A still run's peaks are its static values. At a sag of 0.37 %
/// of the reach (E x 100) the lever arms shorten by the sag's second order: measured 2.7e-6 to
/// 1.1e-5 in both formulations, asserted 1e-4.
#[test]
fn the_level_arm_holds_its_weight_with_the_cantilevers_root_moments() {
    for formulation in FORMULATIONS {
        let p = arm(
            formulation,
            &[
                ("youngs_modulus", 70e11),
                ("gravity", 9.81),
                ("theta_end1", 0.0),
                ("theta_end2", 0.0),
            ],
        );
        let (m, _) = section(&p);
        let q = m * 9.81;
        let moment = [
            q * (p.length1 + p.length2).powi(2) / 2.0,
            q * p.length2.powi(2) / 2.0,
        ];
        let modulus = [
            p.width1 * p.thickness1.powi(2) / 6.0,
            p.width2 * p.thickness2.powi(2) / 6.0,
        ];
        let o = simulate(&p).unwrap();
        for i in 0..2 {
            let torque = o.peak_torque[i] / moment[i] - 1.0;
            let stress = o.peak_stress[i] / (moment[i] / modulus[i]) - 1.0;
            println!(
                "{formulation} joint {}: torque {torque:+.2e}, root stress {stress:+.2e}",
                i + 1
            );
            assert!(
                torque.abs() < 1e-4 && stress.abs() < 1e-4,
                "{formulation} {i}"
            );
        }
    }
}

/// The peer's cases under `key` of `tests/fixtures/exudyn_gravity_reference.json`.
fn peer_cases(key: &str) -> Vec<serde_json::Value> {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/exudyn_gravity_reference.json"
    );
    let fixture: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    fixture[key].as_array().unwrap().clone()
}

/// A peer case's design and gravity as settings.
fn peer_design(case: &serde_json::Value) -> Vec<(&'static str, f64)> {
    let mut settings: Vec<(&str, f64)> = ["L1", "T1", "W1", "L2", "T2", "W2"]
        .iter()
        .map(|k| (*k, case["design"][k].as_f64().unwrap()))
        .collect();
    settings.push(("gravity", case["gravity"].as_f64().unwrap()));
    settings
}

/// Truth: an independent geometrically exact code. Exudyn 1.13's static solution of the arm
/// under its weight (64 Simo-Reissner elements per link, within 1.2e-4 of 32; the weight lumped
/// on the nodes; `tests/fixtures/make_exudyn_gravity_reference.py` writes
/// `exudyn_gravity_reference.json`), both joints locked at theta = (theta1, 0) with theta1 = 0,
/// +60 and -60 deg, on four designs from the stiff corner (sag 0.9 mm) to the floppy corner
/// (sags of 1.3 to 4.8 m on a 2.8 m arm, hanging curled). flexsa's `static_sag`, geometrically
/// exact: with the default 2 functions per link within 0.05 % on every design but the floppy one
/// (-1.1 % to -1.2 %), asserted 1.5 %; with 3 functions within 0.13 % everywhere, asserted 0.2 %.
/// Assumed modes, on the designs inside its validity (sag at most 5 % of the reach: the stiff
/// corner and the stepped design): within 2.7e-4 with 2 functions and 1.8e-4 with 3, asserted
/// 1e-3 (without the foreshortening in its weight, -1.2 % at +60 deg and +1.1 % at -60 deg on
/// the stepped design). (The target against the peer: 3 % on md.)
#[test]
fn static_sag_matches_the_exudyn_peer() {
    let cases = peer_cases("cases");
    assert_eq!(cases.len(), 12);
    let mut within_validity = 0;
    for case in &cases {
        let theta1 = case["theta1_deg"].as_f64().unwrap().to_radians();
        let peer = case["static_sag"].as_f64().unwrap();
        let reach = case["design"]["L1"].as_f64().unwrap() + case["design"]["L2"].as_f64().unwrap();
        for formulation in FORMULATIONS {
            let bounds = match formulation {
                "geometrically_exact" => [(2.0, 1.5e-2), (3.0, 2e-3)],
                _ if peer <= 0.05 * reach => [(2.0, 1e-3), (3.0, 1e-3)],
                _ => continue,
            };
            within_validity += usize::from(formulation == "assumed_modes");
            for (modes, bound) in bounds {
                let mut settings = peer_design(case);
                settings.extend([
                    ("modes", modes),
                    ("theta_start1", theta1),
                    ("theta_end1", theta1),
                    ("theta_end2", 0.0),
                    ("duration", 0.2),
                    ("settle", 0.1),
                ]);
                let sag = simulate(&arm(formulation, &settings))
                    .unwrap()
                    .static_sag
                    .unwrap();
                let error = sag / peer - 1.0;
                println!(
                    "{formulation}, {} at {:+.0} deg, {modes} functions: {sag:.6e} m against {peer:.6e} m ({error:+.2e})",
                    case["name"].as_str().unwrap(),
                    theta1.to_degrees()
                );
                assert!(error.abs() < bound, "{formulation} {case}: {error:e}");
            }
        }
    }
    assert_eq!(
        within_validity, 6,
        "the stiff and stepped designs at three angles"
    );
}

/// Truth: the same peer in motion. Exudyn's prescribed manoeuvre (0 -> 90 deg on both joints,
/// `make_exudyn_reference.py`'s profile and generalized-alpha settings, 32 elements per link,
/// within 2.5e-4 of 16), undamped, from its static rest under the weight, on the stiff corner,
/// the stepped design, the mid design (md 0.93 m: past small deflection) and a floppy arm that
/// still stands (`curling`: 1.0 m links of 3 and 1.5 mm, md 1.20 m, 0.6 of its reach). flexsa
/// geometrically exact at the default settings (the curl refinement takes the mid and curling
/// designs to 3 functions per link): ve -8.2e-4 to +2.7e-5, md -2.6e-4 to +4.0e-5, asserted
/// 0.2 % (the targets: 5 % and 3 %); with 3 functions on every design, both within
/// 5.3e-5, asserted 5e-4 (the peer's own discretisation error is about 1e-4). Assumed modes on
/// the designs inside its validity (md at most 5 % of the reach: the stiff corner, 0.27 %, and
/// the stepped design, 3.5 %): ve within 3.2e-3 and md within 3.3e-4, asserted 5e-3 (on the mid
/// and curling designs, past it, ve +14 % and +28 %).
#[test]
fn a_manoeuvre_under_gravity_matches_the_exudyn_peer() {
    let cases = peer_cases("dynamic");
    assert_eq!(cases.len(), 4);
    let mut within_validity = 0;
    for case in &cases {
        let reach = case["design"]["L1"].as_f64().unwrap() + case["design"]["L2"].as_f64().unwrap();
        for formulation in FORMULATIONS {
            let bounds = match formulation {
                "geometrically_exact" => [(None, 2e-3), (Some(3.0), 5e-4)],
                _ if case["md"].as_f64().unwrap() <= 0.05 * reach => {
                    [(None, 5e-3), (Some(3.0), 5e-3)]
                }
                _ => continue,
            };
            within_validity += usize::from(formulation == "assumed_modes");
            for (modes, bound) in bounds {
                let mut settings = peer_design(case);
                settings.extend([
                    ("gravity", case["gravity"].as_f64().unwrap()),
                    ("zeta", 0.0),
                ]);
                if let Some(modes) = modes {
                    settings.push(("modes", modes));
                }
                let o = simulate(&arm(formulation, &settings)).unwrap();
                let ve = o.ve / case["ve"].as_f64().unwrap() - 1.0;
                let md = o.md / case["md"].as_f64().unwrap() - 1.0;
                println!(
                    "{formulation}, {} with {modes:?} functions: ve {ve:+.2e}, md {md:+.2e}",
                    case["name"].as_str().unwrap()
                );
                assert!(
                    ve.abs() < bound && md.abs() < bound,
                    "{formulation} {case}: {ve:e} {md:e}"
                );
            }
        }
    }
    assert_eq!(
        within_validity, 2,
        "the stiff corner and the stepped design"
    );
}
