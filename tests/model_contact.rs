//! The wall (issue 29, `model::contact`) against independent truths: the tip Jacobian against
//! finite differences of each formulation's end-effector position; a rigid-link impact against
//! the linear spring-damper's closed form (contact time and restitution); and that a wall the
//! arm never reaches changes nothing. The energy balance with the wall is in
//! `tests/model_physics.rs` (every formulation x integrator x joint model); bad input in
//! `tests/cli.rs`.

use flexsa::model::geometrically_exact::ExactArm;
use flexsa::model::integrals::ModalArm;
use flexsa::model::{integrate_forced, simulate, ArmParams};
use nalgebra::SVector;

mod common;
use common::arms::loaded_arm;

/// A bent, turned configuration (both links curled, joint 2 folded).
const Q: [f64; 6] = [0.4, -0.9, 0.05, -0.01, -0.04, 0.008];

/// Truth: J = dp_ee/dQ, the derivative of the formulation's own end-effector position, by
/// central differences (step 1e-6: truncation ~1e-12 m, round-off ~1e-10), on the loaded arm
/// with every lumped body, in both formulations.
#[test]
fn tip_jacobian_is_the_derivative_of_the_end_effector() {
    let p = loaded_arm(2);
    let q = SVector::<f64, 6>::from_column_slice(&Q);
    let modal = ModalArm::<2>::new(&p);
    let exact = ExactArm::<2, 6, 8>::new(&p);
    type Position<'a> = dyn Fn(&SVector<f64, 6>) -> [f64; 2] + 'a;
    let formulations: [(&str, [SVector<f64, 6>; 2], Box<Position>); 2] = [
        (
            "assumed_modes",
            modal.tip_jacobian(&modal.configuration(&q), q[0]),
            Box::new(|q| modal.end_effector(q)),
        ),
        (
            "geometrically_exact",
            exact.tip_jacobian(&exact.configuration(&q), q[0]),
            Box::new(|q| exact.end_effector(q)),
        ),
    ];
    for (name, jacobian, position) in formulations {
        for k in 0..6 {
            let step = 1e-6;
            let mut plus = q;
            let mut minus = q;
            plus[k] += step;
            minus[k] -= step;
            let (a, b) = (position(&plus), position(&minus));
            for row in 0..2 {
                let numeric = (a[row] - b[row]) / (2.0 * step);
                let error = (jacobian[row][k] - numeric).abs();
                assert!(
                    error < 1e-8 * (1.0 + numeric.abs()),
                    "{name}: J[{row}][{k}] = {} against {numeric}",
                    jacobian[row][k]
                );
            }
        }
    }
}

/// The straight arm of two stiff links (0.2 m x 20 mm x 20 mm each: the first bending frequency
/// about 16,000 rad/s, far above the contact's), free joints (torque drive with zero torques),
/// spinning at `RATE` towards a wall across its path at y = `GAP`.
fn impact_arm(formulation: &str, damping: f64) -> ArmParams {
    let mut p = ArmParams::default();
    for (name, value) in [
        ("formulation", formulation),
        ("drive", "torque"),
        ("integrator", "dopri5"),
    ] {
        p.set(name, value).unwrap();
    }
    for (name, value) in [
        ("modes", 2.0),
        ("L1", 0.2),
        ("L2", 0.2),
        ("T1", 0.02),
        ("T2", 0.02),
        ("W1", 0.02),
        ("W2", 0.02),
        ("torque1", 0.0),
        ("torque2", 0.0),
        ("rtol", 1e-9),
        ("contact_stiffness", STIFFNESS),
        ("contact_damping", damping),
        ("wall_y", GAP),
        ("wall_normal", -std::f64::consts::FRAC_PI_2),
    ] {
        p.set_value(name, value).unwrap();
    }
    p
}

const STIFFNESS: f64 = 1e3;
const GAP: f64 = 2e-3;
const RATE: f64 = 0.5;

/// The rigid straight arm's effective mass at its tip across it: 1 / (J M^-1 J^T) with J = [L1 +
/// L2, L2] and the two uniform links' rigid mass matrix; for equal links of mass m, 7 m / 24.
fn effective_mass(p: &ArmParams) -> f64 {
    let m = p.density * p.width1 * p.thickness1 * p.length1;
    assert_eq!(p.length1, p.length2);
    7.0 * m / 24.0
}

/// The linear spring-damper's contact under the no-pull law (the force k delta + c delta' falls
/// to 0 before delta does when c > 0): with w = sqrt(k/m), zeta = c / (2 sqrt(k m)) and w_d = w
/// sqrt(1 - zeta^2), release at tan(w_d t) = -2 zeta sqrt(1 - zeta^2) / (1 - 2 zeta^2), so
/// t_c = (pi - atan2(2 zeta sqrt(1 - zeta^2), 1 - 2 zeta^2)) / w_d (pi / w_d at c = 0: the
/// issue's pi / sqrt(k/m - (c/2m)^2)); restitution -delta'(t_c) / delta'(0) = exp(-zeta w t_c)
/// |cos w_d t_c - zeta / sqrt(1 - zeta^2) sin w_d t_c|.
fn spring_damper(mass: f64, damping: f64) -> (f64, f64) {
    let w = (STIFFNESS / mass).sqrt();
    let zeta = damping / (2.0 * (STIFFNESS * mass).sqrt());
    let root = (1.0 - zeta * zeta).sqrt();
    let wd = w * root;
    let t = (std::f64::consts::PI - (2.0 * zeta * root).atan2(1.0 - 2.0 * zeta * zeta)) / wd;
    let restitution = (-zeta * w * t).exp() * ((wd * t).cos() - zeta / root * (wd * t).sin()).abs();
    (t, restitution)
}

/// Truth: a rigid body on a linear spring-damper (the closed form above), with the arm's
/// effective mass. The tip meets the wall at t_on = asin(GAP / R) / RATE moving at R RATE
/// cos(asin(GAP / R)); the run ends 2 ms after the analytic release, and the restitution is the
/// tip's normal velocity then (J Q') over that at the onset. Target (issue 29): contact time
/// within 1 %, undamped and damped (zeta = 0.2), both formulations; restitution within 1 %.
#[test]
fn rigid_link_impact_matches_the_spring_damper() {
    for formulation in ["assumed_modes", "geometrically_exact"] {
        for zeta in [0.0, 0.2] {
            let p0 = impact_arm(formulation, 0.0);
            let mass = effective_mass(&p0);
            let damping = 2.0 * zeta * (STIFFNESS * mass).sqrt();
            let p = impact_arm(formulation, damping);
            let (t_contact, restitution) = spring_damper(mass, damping);
            let reach = p.length1 + p.length2;
            let onset_angle = (GAP / reach).asin();
            let t_end = onset_angle / RATE + t_contact + 2e-3;
            let q0 = [0.0; 6];
            let mut qd0 = [0.0; 6];
            qd0[0] = RATE;
            let end = integrate_forced(&p, &q0, &qd0, t_end).unwrap();
            let time_error = end.contact_time / t_contact - 1.0;
            let q = SVector::<f64, 6>::from_column_slice(&end.q);
            let qd = SVector::<f64, 6>::from_column_slice(&end.qd);
            let jacobian = if formulation == "assumed_modes" {
                let arm = ModalArm::<2>::new(&p);
                arm.tip_jacobian(&arm.configuration(&q), q[0])
            } else {
                assert_eq!(end.nodes_per_link, Some(8));
                let arm = ExactArm::<2, 6, 8>::new(&p);
                arm.tip_jacobian(&arm.configuration(&q), q[0])
            };
            // Out of the wall: along -y, the wall's normal.
            let outward = -(jacobian[1].dot(&qd));
            let inward = reach * RATE * onset_angle.cos();
            let restitution_error = outward / inward / restitution - 1.0;
            println!(
                "{formulation} zeta {zeta}: contact {:.6e} s against {t_contact:.6e} \
                 ({time_error:+.2e}), restitution {:.5} against {restitution:.5} \
                 ({restitution_error:+.2e}), peak force {:.4} N",
                end.contact_time,
                outward / inward,
                end.peak_contact_force
            );
            assert_eq!(end.impacts, 1, "{formulation} zeta {zeta}");
            assert!(time_error.abs() < 0.01, "{formulation} zeta {zeta}");
            assert!(restitution_error.abs() < 0.01, "{formulation} zeta {zeta}");
        }
    }
}

/// Truth: the outputs of a run are its own without a wall where the wall is never reached (here
/// 5 m beyond the arm's reach): every output bit for bit, under the three drives and with
/// elastic joints, in both formulations; the contact outputs are zero.
#[test]
fn a_wall_never_reached_changes_nothing() {
    for formulation in ["assumed_modes", "geometrically_exact"] {
        for drive in ["prescribed", "pd", "torque"] {
            for elastic in [false, true] {
                let mut p = ArmParams::default();
                p.set("formulation", formulation).unwrap();
                p.set("drive", drive).unwrap();
                if elastic {
                    for (name, value) in [
                        ("joint1_stiffness", 50.0),
                        ("joint2_stiffness", 20.0),
                        ("motor1_inertia", 0.01),
                        ("motor2_inertia", 0.005),
                    ] {
                        p.set_value(name, value).unwrap();
                    }
                }
                let alone = simulate(&p).unwrap();
                p.set_value("contact_stiffness", 1e5).unwrap();
                p.set_value("wall_x", -5.0).unwrap();
                let walled = simulate(&p).unwrap();
                let case = format!("{formulation} {drive} elastic {elastic}");
                assert_eq!(walled.ve.to_bits(), alone.ve.to_bits(), "{case}");
                assert_eq!(walled.md.to_bits(), alone.md.to_bits(), "{case}");
                assert_eq!(
                    walled.residual.to_bits(),
                    alone.residual.to_bits(),
                    "{case}"
                );
                assert_eq!(walled.peak_torque, alone.peak_torque, "{case}");
                assert_eq!(walled.peak_stress, alone.peak_stress, "{case}");
                assert_eq!(walled.peak_contact_force, Some(0.0), "{case}");
                assert_eq!(walled.contact_time, Some(0.0), "{case}");
                assert_eq!(walled.impacts, Some(0), "{case}");
                assert_eq!(alone.impacts, None, "{case}");
            }
        }
    }
}

/// Truth: a located switch does not depend on where the steps fall. The prescribed manoeuvre of
/// the default arm into a wall at x = -5 cm (its tip swings past the rigid end pose and strikes
/// it several times): contact time, impacts and peak force at rtol 1e-6 and 1e-9 agree to the
/// integration error (measured below), where a switch found only at step ends would move by a
/// step (~1e-3 s at rtol 1e-6).
#[test]
fn contact_outputs_converge_with_the_tolerance() {
    let run = |rtol: f64| {
        let mut p = ArmParams::default();
        p.set("formulation", "geometrically_exact").unwrap();
        p.set("integrator", "dopri5").unwrap();
        for (name, value) in [
            ("theta_end1", std::f64::consts::FRAC_PI_2),
            ("theta_end2", 0.0),
            ("contact_stiffness", 1e4),
            ("contact_damping", 20.0),
            ("wall_x", -0.05),
            ("rtol", rtol),
        ] {
            p.set_value(name, value).unwrap();
        }
        simulate(&p).unwrap()
    };
    let (coarse, fine) = (run(1e-6), run(1e-9));
    let time = (coarse.contact_time.unwrap() / fine.contact_time.unwrap() - 1.0).abs();
    let force = (coarse.peak_contact_force.unwrap() / fine.peak_contact_force.unwrap() - 1.0).abs();
    println!(
        "contact {:?} s, {:?} impacts, peak {:?} N; rtol 1e-6 against 1e-9: {time:.2e}, {force:.2e}",
        fine.contact_time, fine.impacts, fine.peak_contact_force
    );
    assert!(fine.impacts.unwrap() >= 2, "{:?}", fine.impacts);
    assert_eq!(coarse.impacts, fine.impacts);
    assert!(time < 1e-4 && force < 1e-4, "{time:e} {force:e}");
}

/// Truth: an independent geometrically exact code with its own contact. Exudyn 1.13 (32
/// Simo-Reissner elements per link, generalized-alpha at fixed steps; the wall a load whose user
/// function reads the tip node's position and velocity, onsets found to within a step;
/// `tests/fixtures/make_exudyn_contact_reference.py` writes `exudyn_contact_reference.json`) on
/// the vertical-contact study's task: the prescribed 0 -> 90 deg manoeuvre under gravity from
/// rest into a wall 5 mm inside the rigid end pose, k = 1e4 N/m, c = 2 N s/m, no friction,
/// undamped links; the stiff corner (one impact, then pushing), the stepped design (13 impacts)
/// and the mid design (15, curling to md 0.93 m). flexsa at the study's settings (geometrically
/// exact, Dormand-Prince at rtol 1e-6), measured: ve within 0.63 %, md within 0.34 %, the peak
/// contact force within 1.4 %; the targets (3 % md, 5 % ve and peak force) asserted.
/// The assumed-modes formulation meets them on the stiff corner (ve 1.2 %, md 0.56 %, peak 0.3 %)
/// but not beyond: on the stepped design its peak force is 11 % high (its bounces differ), and
/// on the mid design's curls it is outside its validity (peak force 2x).
#[test]
fn vertical_contact_matches_the_exudyn_peer() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/exudyn_contact_reference.json"
    );
    let fixture: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let study = concat!(env!("CARGO_MANIFEST_DIR"), "/studies/vertical-contact.json");
    let study = flexsa::study::Study::load(std::path::Path::new(study)).unwrap();
    let flexsa::study::ModelSpec::FlexibleArm { fixed } = &study.model else {
        unreachable!("vertical-contact is an arm study")
    };
    let cases = fixture["cases"].as_array().unwrap();
    assert_eq!(cases.len(), 3);
    for case in cases {
        let name = case["name"].as_str().unwrap();
        for formulation in ["geometrically_exact", "assumed_modes"] {
            if formulation == "assumed_modes" && name != "stiff_corner" {
                continue;
            }
            let mut p = (**fixed).clone();
            p.set("formulation", formulation).unwrap();
            for key in ["L1", "T1", "W1", "L2", "T2", "W2"] {
                p.set_value(key, case["design"][key].as_f64().unwrap())
                    .unwrap();
            }
            for key in ["wall_x", "contact_stiffness", "contact_damping", "gravity"] {
                p.set_value(key, case[key].as_f64().unwrap()).unwrap();
            }
            p.set_value("contact_friction", 0.0).unwrap();
            p.set_value("zeta", 0.0).unwrap();
            let o = simulate(&p).unwrap();
            let error = |ours: f64, key: &str| ours / case[key].as_f64().unwrap() - 1.0;
            let (ve, md) = (error(o.ve, "ve"), error(o.md, "md"));
            let force = error(o.peak_contact_force.unwrap(), "peak_contact_force");
            println!(
                "{name} {formulation}: ve {ve:+.2e}, md {md:+.2e}, peak force {force:+.2e}; \
                 contact {:.4} s against {:.4} s, {:?} impacts against {}",
                o.contact_time.unwrap(),
                case["contact_time"].as_f64().unwrap(),
                o.impacts,
                case["impacts"]
            );
            assert!(ve.abs() < 0.05, "{name} {formulation}: ve {ve:e}");
            assert!(md.abs() < 0.03, "{name} {formulation}: md {md:e}");
            assert!(force.abs() < 0.05, "{name} {formulation}: force {force:e}");
        }
    }
}
