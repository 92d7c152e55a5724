//! The conservation laws of the arm's equations of motion, each written once and run on every
//! way flexsa solves them (as diffsol runs one test harness against all its methods): every
//! formulation x integrator x joint model, plus both bases and both damping models under the
//! default integrator. Each [`Method`] is one such way; each `#[test]` is one law over all of
//! them. The truths: with zero torque and no damping the system is conservative (Lagrangian; with
//! elastic joints Spong's rotor energy 1/2 J_m theta_m'^2 and the gear springs included), with
//! damping dE/dt = -Q'^T D Q' - sum c (theta_m' - theta')^2, and under a constant torque its work
//! is the energy gained plus the energy dissipated. What is left is integrator error, bounded by
//! the tolerance each method runs at.

use flexsa::model::geometrically_exact::ExactArm;
use flexsa::model::{integrate_forced_with_motors, ArmDynamics, ArmParams, ForcedMotion};
use nalgebra::SVector;

mod common;
use common::arms::loaded_arm;

/// One way of solving the equations.
#[derive(Clone, Copy, Debug)]
struct Method {
    formulation: &'static str,
    integrator: &'static str,
    elastic_joints: bool,
    basis: &'static str,
    damping_model: &'static str,
}

impl Method {
    /// Whether the integrator is one of the second-order methods, whose error control holds the
    /// positions only (velocity Verlet, generalized-alpha): they run at `SECOND_ORDER_RTOL`, the
    /// Dormand-Prince method at `DOPRI5_RTOL`.
    fn second_order(&self) -> bool {
        self.integrator != "dopri5"
    }

    fn rtol(&self) -> f64 {
        if self.second_order() {
            SECOND_ORDER_RTOL
        } else {
            DOPRI5_RTOL
        }
    }
}

const DOPRI5_RTOL: f64 = 1e-11;
const SECOND_ORDER_RTOL: f64 = 1e-9;

/// Every formulation x integrator x rigid/elastic joints in the default basis and damping
/// model; the other basis and damping model under Dormand-Prince with rigid joints.
fn methods() -> Vec<Method> {
    let mut all = Vec::new();
    for formulation in ["assumed_modes", "geometrically_exact"] {
        for integrator in ["dopri5", "velocity_verlet", "generalized_alpha"] {
            for elastic_joints in [false, true] {
                all.push(Method {
                    formulation,
                    integrator,
                    elastic_joints,
                    basis: "joint_loads",
                    damping_model: "modal",
                });
            }
        }
        for (basis, damping_model) in [
            ("clamped_free", "modal"),
            ("clamped_free", "stiffness_proportional"),
            ("joint_loads", "stiffness_proportional"),
        ] {
            all.push(Method {
                formulation,
                integrator: "dopri5",
                elastic_joints: false,
                basis,
                damping_model,
            });
        }
    }
    all
}

/// The shared loaded arm (`common::arms::loaded_arm`: unequal links, every lumped mass and
/// rotor), 2 functions per link, under a constant torque (the bang-bang drive before its switch; zero: free motion),
/// at the method's tolerance.
fn arm(method: &Method, rtol: f64, zeta: f64, joint_damping: f64, torque: [f64; 2]) -> ArmParams {
    let mut p = loaded_arm(2);
    for (name, value) in [
        ("formulation", method.formulation),
        ("integrator", method.integrator),
        ("basis", method.basis),
        ("damping_model", method.damping_model),
        ("drive", "torque"),
    ] {
        p.set(name, value).unwrap();
    }
    for (name, value) in [
        ("torque1", torque[0]),
        ("torque2", torque[1]),
        ("torque_switch", 10.0),
        ("zeta", zeta),
        ("rtol", rtol),
        ("atol", 1e-14),
    ] {
        p.set_value(name, value).unwrap();
    }
    if method.elastic_joints {
        for (name, value) in [
            ("joint1_stiffness", 30.0),
            ("joint2_stiffness", 8.0),
            ("joint1_damping", joint_damping),
            ("joint2_damping", joint_damping),
            ("motor1_inertia", 0.02),
            ("motor2_inertia", 0.005),
        ] {
            p.set_value(name, value).unwrap();
        }
    }
    p
}

/// A curled, spinning state (link 1's tip turned by about 1.2 rad and link 2's by -1 rad: far
/// outside linear kinematics, which the geometrically exact arm meets with 16 nodes per link)
/// with the motors ahead of the links (the gears twisted).
fn initial_state() -> (Vec<f64>, Vec<f64>, ([f64; 2], [f64; 2])) {
    let q = vec![0.3, 0.7, 0.3, -0.02, -0.3, 0.015];
    let qd = vec![1.5, -2.0, 0.5, -0.1, 0.4, 0.05];
    (q, qd, ([0.45, 0.5], [-1.0, 2.0]))
}

/// Kinetic + strain energy, J: the formulation's own M and K (for the geometrically exact arm,
/// the discretisation the run used: the discrete system is itself Lagrangian), plus the rotors'
/// spin and the gear springs, sum 1/2 J_m theta_m'^2 + 1/2 k (theta_m - theta)^2.
fn energy(
    p: &ArmParams,
    run_nodes: Option<usize>,
    q: &[f64],
    qd: &[f64],
    motor: ([f64; 2], [f64; 2]),
) -> f64 {
    fn exact<const K: usize>(p: &ArmParams, q: &[f64], qd: &[f64]) -> f64 {
        let arm = ExactArm::<2, 6, K>::new(p);
        let (q, qd) = (
            SVector::<f64, 6>::from_column_slice(q),
            SVector::<f64, 6>::from_column_slice(qd),
        );
        arm.kinetic_energy(&q, &qd) + arm.strain_energy(&q) + arm.gravity_energy(&q)
    }
    let links = match run_nodes {
        None => {
            let d = ArmDynamics::new(p).unwrap();
            d.kinetic_energy(q, qd) + d.strain_energy(q) + d.gravity_energy(q)
        }
        Some(8) => exact::<8>(p, q, qd),
        Some(16) => exact::<16>(p, q, qd),
        Some(32) => exact::<32>(p, q, qd),
        Some(other) => panic!("no energy for {other} nodes per link"),
    };
    let gears: f64 = (0..2)
        .filter_map(|r| {
            let k = p.joints.stiffness[r]?;
            let twist = motor.0[r] - q[r];
            Some(
                0.5 * p.joints.motor_inertia[r].unwrap() * motor.1[r].powi(2)
                    + 0.5 * k * twist * twist,
            )
        })
        .sum();
    links + gears
}

/// The motion from `initial_state` over 2 s: the end state, the energy at start and at end, and
/// the motor angles at start and at end (the link angles at a rigid joint).
struct Motion {
    end: ForcedMotion,
    energy: [f64; 2],
    motor_angle: [[f64; 2]; 2],
}

fn run(p: &ArmParams) -> Motion {
    let (q0, qd0, motor0) = initial_state();
    let end = integrate_forced_with_motors(p, &q0, &qd0, motor0, 2.0).unwrap();
    let motor1 = end
        .motor
        .unwrap_or(([end.q[0], end.q[1]], [end.qd[0], end.qd[1]]));
    let motor_start = if p.joints.is_elastic() {
        motor0.0
    } else {
        [q0[0], q0[1]]
    };
    Motion {
        energy: [
            energy(p, end.nodes_per_link, &q0, &qd0, motor0),
            energy(p, end.nodes_per_link, &end.q, &end.qd, motor1),
        ],
        motor_angle: [motor_start, motor1.0],
        end,
    }
}

/// Truth: without torque and damping the energy is constant. Dormand-Prince at rtol 1e-11: drift
/// measured 1.9e-10 to 3.5e-10 relative over 2 s, bound 1e-8. The second-order methods at rtol
/// 1e-9: measured 1.1e-6 to 5.9e-6, bound 2e-5, and since the drift must be integrator error it
/// must also shrink with the tolerance: at rtol 1e-7 it was 9.7x to 93x larger (measured), at
/// least 5x asserted. With elastic joints the gears must have twisted further (springs at work).
#[test]
fn free_motion_conserves_energy() {
    let drift = |m: &Method, rtol: f64| {
        let motion = run(&arm(m, rtol, 0.0, 0.0, [0.0; 2]));
        if m.elastic_joints {
            let (q0, _, motor0) = initial_state();
            let twist0 = motor0.0[0] - q0[0];
            let twist1 = motion.motor_angle[1][0] - motion.end.q[0];
            assert!(
                (twist1 - twist0).abs() > 1e-3,
                "{m:?}: the gear did no work"
            );
        }
        let [e0, e1] = motion.energy;
        (e1 - e0).abs() / e0
    };
    for m in methods() {
        let at_rtol = drift(&m, m.rtol());
        println!("{m:?}: relative drift {at_rtol:.2e} at rtol {:e}", m.rtol());
        if m.second_order() {
            let looser = drift(&m, 100.0 * m.rtol());
            println!("    at rtol {:.0e}: {looser:.2e}", 100.0 * m.rtol());
            assert!(at_rtol < 2e-5, "{m:?}: energy drift {at_rtol:e}");
            assert!(
                looser > 5.0 * at_rtol,
                "{m:?}: drift {looser:e} at 100x the tolerance against {at_rtol:e}"
            );
        } else {
            assert!(at_rtol < 1e-8, "{m:?}: energy drift {at_rtol:e}");
        }
    }
}

/// Truth: with damping (links zeta 0.05, gears 0.05 N m s/rad) the energy lost equals the
/// integrated damping power (the dissipated-energy state). Measured: Dormand-Prince 1.5e-12 to
/// 9.6e-12 relative, bound 1e-10; the second-order methods 2.2e-8 to 9.5e-7, bound 1e-5. The
/// damping must take a visible share (measured 81 % to 96 % of the energy over 2 s).
#[test]
fn damped_energy_loss_equals_dissipation() {
    for m in methods() {
        let motion = run(&arm(&m, m.rtol(), 0.05, 0.05, [0.0; 2]));
        let [e0, e1] = motion.energy;
        let lost = e0 - e1;
        let dissipated = motion.end.dissipated;
        let rel = ((lost - dissipated) / dissipated).abs();
        println!("{m:?}: lost {lost:.4e} J of {e0:.4e}, dissipated {dissipated:.4e} ({rel:.2e})");
        assert!(lost > 0.5 * e0, "{m:?}: damping must take a visible share");
        let bound = if m.second_order() { 1e-5 } else { 1e-10 };
        assert!(rel < bound, "{m:?}: {rel:e}");
    }
}

/// Truth: the work-energy theorem. Under constant torques (0.8 and -0.3 N m on the motors, on
/// the joints where they are rigid) with damping, the torques' work tau . (theta_m(t) -
/// theta_m(0)) equals the energy gained plus the energy dissipated (here the damping takes more
/// than the torques put in: all three terms are of the same order). Measured: Dormand-Prince
/// 7.9e-12 to 3.7e-11 of the work, bound 5e-10; the second-order methods 1.4e-7 to 4.5e-6,
/// bound 2e-5 (as for their free drift).
#[test]
fn torque_work_equals_energy_gained_plus_dissipated() {
    let torque = [0.8, -0.3];
    for m in methods() {
        let motion = run(&arm(&m, m.rtol(), 0.03, 0.05, torque));
        let [e0, e1] = motion.energy;
        let [start, end] = motion.motor_angle;
        let work: f64 = (0..2).map(|r| torque[r] * (end[r] - start[r])).sum();
        let balance = (work - (e1 - e0) - motion.end.dissipated).abs() / work.abs();
        println!(
            "{m:?}: work {work:.4e} J, gained {:.4e} J, dissipated {:.4e} J ({balance:.2e})",
            e1 - e0,
            motion.end.dissipated
        );
        assert!(work > 0.1 * e0, "{m:?}: the torque must do visible work");
        let bound = if m.second_order() { 2e-5 } else { 5e-10 };
        assert!(balance < bound, "{m:?}: {balance:e}");
    }
}

/// Truth: the weight is conservative, so without torque and damping the energy with the weight's
/// potential V = g sum m y (each formulation's own: the linear kinematics' and the geometrically
/// exact nodes') is constant, on every method. Bounds as for free motion without gravity,
/// relative to the kinetic and strain energy at the start (V's zero is arbitrary; measured
/// drifts as without gravity). The weight must have acted: link 1 ends more than 0.05 rad away
/// from where the same motion without it ends.
#[test]
fn free_motion_under_gravity_conserves_energy() {
    for m in methods() {
        let horizontal = arm(&m, m.rtol(), 0.0, 0.0, [0.0; 2]);
        let mut p = horizontal.clone();
        p.set_value("gravity", 9.81).unwrap();
        let motion = run(&p);
        let (q0, qd0, motor0) = initial_state();
        let moving = energy(&horizontal, motion.end.nodes_per_link, &q0, &qd0, motor0);
        let [e0, e1] = motion.energy;
        let drift = (e1 - e0).abs() / moving;
        let fell = (motion.end.q[0] - run(&horizontal).end.q[0]).abs();
        println!("{m:?}: drift {drift:.2e} of {moving:.4e} J; link 1 {fell:.3} rad off");
        assert!(fell > 0.05, "{m:?}: the weight did not act ({fell:e} rad)");
        let bound = if m.second_order() { 2e-5 } else { 1e-8 };
        assert!(drift < bound, "{m:?}: energy drift {drift:e}");
    }
}

/// Truth: the energy balance with the wall (issue 29). From the curled, spinning start under
/// gravity, with link and gear damping, the end effector strikes a wall at x = -0.5 m (k = 2e3
/// N/m, c = 5 N s/m, Coulomb 0.3): the energy at the end, with the wall's spring energy 1/2 k
/// delta^2 while in contact, plus everything dissipated (the links', gears', the wall's damping
/// and friction, and the spring energy its releases keep: `ForcedMotion::dissipated`) equals
/// the energy at the start. So the contact force does the work J^T F . Q' of each formulation's
/// own kinematics, and the switches are located without losing or making energy. Bounds as for
/// damping alone.
#[test]
fn contact_energy_balance() {
    for m in methods() {
        let mut p = arm(&m, m.rtol(), 0.02, 0.05, [0.0; 2]);
        for (name, value) in [
            ("gravity", 9.81),
            ("contact_stiffness", 2e3),
            ("contact_damping", 5.0),
            ("contact_friction", 0.3),
            ("wall_x", -0.5),
        ] {
            p.set_value(name, value).unwrap();
        }
        let motion = run(&p);
        let end = &motion.end;
        // The wall's spring energy at the end, where the end effector is in contact (inside,
        // and pressed: k delta + c delta' > 0); delta' by central differences along Q'.
        let tip = |q: &[f64]| -> [f64; 2] {
            match end.nodes_per_link {
                None => ArmDynamics::new(&p).unwrap().end_effector(q),
                Some(8) => ExactArm::<2, 6, 8>::new(&p)
                    .end_effector(&SVector::<f64, 6>::from_column_slice(q)),
                Some(16) => ExactArm::<2, 6, 16>::new(&p)
                    .end_effector(&SVector::<f64, 6>::from_column_slice(q)),
                Some(other) => panic!("no end effector for {other} nodes per link"),
            }
        };
        let step = 1e-7;
        let shifted = |sign: f64| -> Vec<f64> {
            end.q
                .iter()
                .zip(&end.qd)
                .map(|(q, qd)| q + sign * step * qd)
                .collect()
        };
        let penetration = |q: &[f64]| -0.5 - tip(q)[0];
        let delta = penetration(&end.q);
        let rate = (penetration(&shifted(1.0)) - penetration(&shifted(-1.0))) / (2.0 * step);
        let pressed = delta > 0.0 && 2e3 * delta + 5.0 * rate > 0.0;
        let wall = if pressed {
            0.5 * 2e3 * delta * delta
        } else {
            0.0
        };
        let [e0, e1] = motion.energy;
        let balance = (e0 - e1 - wall - end.dissipated).abs() / end.dissipated;
        println!(
            "{m:?}: {} impacts, {:.4} s in contact, peak {:.3} N; lost {:.4e} J, dissipated \
             {:.4e} J, wall {wall:.2e} J ({balance:.2e})",
            end.impacts,
            end.contact_time,
            end.peak_contact_force,
            e0 - e1,
            end.dissipated
        );
        assert!(end.impacts >= 1, "{m:?}: the wall must be struck");
        let bound = if m.second_order() { 1e-5 } else { 1e-10 };
        assert!(balance < bound, "{m:?}: {balance:e}");
    }
}
