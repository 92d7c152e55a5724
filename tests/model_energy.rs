//! Conservation laws of the equations of motion, integrated by the production integrator.

use flexsa::model::{integrate_forced, ArmDynamics, ArmParams, Basis, DampingModel};

/// A free-motion design: torque drive with zero amplitudes, lumped masses (so the joint-loads
/// basis uses clamped-mass shapes on both links).
fn free_params(basis: Basis, zeta: f64, modes: usize) -> ArmParams {
    let mut p = ArmParams {
        basis,
        ..ArmParams::default()
    };
    p.set("drive", "torque").unwrap();
    p.set_value("torque1", 0.0).unwrap();
    p.set_value("torque2", 0.0).unwrap();
    p.set_value("zeta", zeta).unwrap();
    p.set_value("modes", modes as f64).unwrap();
    p.set_value("payload_mass", 0.05).unwrap();
    p.set_value("joint2_mass", 0.1).unwrap();
    p.set_value("joint2_inertia", 1e-4).unwrap();
    p.set_value("payload_inertia", 2e-5).unwrap();
    p.set_value("hub1_inertia", 1e-3).unwrap();
    p.set_value("rtol", 1e-11).unwrap();
    p.set_value("atol", 1e-14).unwrap();
    p
}

fn initial_state(modes: usize) -> (Vec<f64>, Vec<f64>) {
    let n = 2 + 2 * modes;
    let mut q = vec![0.0; n];
    let mut qd = vec![0.0; n];
    q[0] = 0.3;
    q[1] = 0.7;
    qd[0] = 1.5;
    qd[1] = -2.0;
    for j in 0..modes {
        q[2 + j] = 0.01 / (j + 1) as f64;
        q[2 + modes + j] = -0.008 / (j + 1) as f64;
        qd[2 + j] = 0.05;
    }
    (q, qd)
}

/// Truth: with zero torque and zero damping the Lagrangian system conserves T + V exactly;
/// the issue requires 1e-8 relative over 2 s. Both bases.
#[test]
fn free_motion_conserves_energy() {
    for (basis, modes) in [
        (Basis::ClampedFree, 2),
        (Basis::ClampedFree, 3),
        (Basis::JointLoads, 2),
        (Basis::JointLoads, 3),
    ] {
        let p = free_params(basis, 0.0, modes);
        let arm = ArmDynamics::new(&p).unwrap();
        let (q0, qd0) = initial_state(modes);
        let e0 = arm.kinetic_energy(&q0, &qd0) + arm.strain_energy(&q0);
        let end = integrate_forced(&p, &q0, &qd0, 2.0).unwrap();
        let e1 = arm.kinetic_energy(&end.q, &end.qd) + arm.strain_energy(&end.q);
        let drift = (e1 - e0).abs() / e0;
        println!("{basis:?} x{modes}: E0 = {e0}, E(2 s) = {e1}, relative drift {drift:e}");
        assert!(drift < 1e-8, "energy drift {drift:e}");
    }
}

/// Truth: with a symmetric damping matrix, d/dt (T + V) = -Q'^T D Q' exactly, so the energy lost
/// over the run equals the integrated damping power. Both bases, both damping models (with the
/// joint-loads basis D is a full matrix per link).
#[test]
fn damped_energy_loss_equals_dissipation() {
    for basis in [Basis::ClampedFree, Basis::JointLoads] {
        for model in [DampingModel::Modal, DampingModel::StiffnessProportional] {
            let mut p = free_params(basis, 0.05, 2);
            p.damping_model = model;
            let arm = ArmDynamics::new(&p).unwrap();
            let (q0, qd0) = initial_state(2);
            let e0 = arm.kinetic_energy(&q0, &qd0) + arm.strain_energy(&q0);
            let end = integrate_forced(&p, &q0, &qd0, 2.0).unwrap();
            let e1 = arm.kinetic_energy(&end.q, &end.qd) + arm.strain_energy(&end.q);
            let lost = e0 - e1;
            let rel = (lost - end.dissipated) / end.dissipated;
            println!(
                "{basis:?} {model:?}: E0 {e0}, lost {lost}, dissipated {} (rel {rel:e})",
                end.dissipated
            );
            assert!(
                lost > 0.05 * e0,
                "damping must remove a visible share of the energy"
            );
            assert!(rel.abs() < 1e-7);
        }
    }
}
