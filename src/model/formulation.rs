//! The one interface a formulation gives the drives ([`ArmFormulation`]): the link side of
//! M(Q) Q'' + h(Q, Q') + K Q + D Q' = tau at a configuration of Q. Every drive (prescribed,
//! forced, jointed: [`super::drive`], [`super::joint`]) is written once over it; the
//! implementations are each formulation's (`assumed_modes`, `geometrically_exact`).

use nalgebra::{SMatrix, SVector};

use super::profile::JointMotion;

/// What a drive needs from an arm formulation with NQ coordinates Q = [theta1, theta2, q_f].
pub trait ArmFormulation<const NQ: usize> {
    /// The configuration-dependent quantities of Q, computed once per evaluation.
    type Configuration;
    fn configuration(&self, q: &SVector<f64, NQ>) -> Self::Configuration;
    /// M(Q) and h(Q, Q').
    fn mass_and_velocity_forces(
        &self,
        cfg: &Self::Configuration,
        qd: &SVector<f64, NQ>,
    ) -> (SMatrix<f64, NQ, NQ>, SVector<f64, NQ>);
    /// The links' restoring, damping and weight forces K Q + D Q' + dV/dQ at Q (`cfg` its
    /// configuration); the weight only where `gravity` is not 0 ([`super::gravity`]).
    fn link_forces(
        &self,
        cfg: &Self::Configuration,
        q: &SVector<f64, NQ>,
        qd: &SVector<f64, NQ>,
    ) -> SVector<f64, NQ>;
    /// The weight's part of [`Self::link_forces`], dV/dQ (zero where `gravity` is 0).
    fn weight_forces(&self, cfg: &Self::Configuration, q: &SVector<f64, NQ>) -> SVector<f64, NQ>;
    /// Q'^T D Q', W.
    fn link_damping_power(&self, qd: &SVector<f64, NQ>) -> f64;
    /// p_ee - p_rigid(theta) in link 1's root frame, m.
    fn link1_frame_deflection(&self, cfg: &Self::Configuration) -> [f64; 2];
    /// Root stresses from the torques on the links' side of the joints and Q'', Pa
    /// ([`ModalArm::root_stress`](super::integrals::ModalArm::root_stress)).
    fn root_stress(&self, link_torque: [f64; 2], accel: &SVector<f64, NQ>) -> [f64; 2];
    /// Rigid-arm inverse dynamics along a joint motion, its weight included, N m (the PD
    /// feed-forward).
    fn rigid_torque(&self, reference: &JointMotion) -> [f64; 2];
    /// The discretisation's resolution measure (the geometrically exact quadrature tail).
    fn tail(&self, _cfg: &Self::Configuration) -> f64 {
        0.0
    }

    /// |d|^2 = |p_ee - p_rigid(theta)|^2 at a configuration, m^2 (rotation-invariant).
    #[inline]
    fn deflection_squared(&self, cfg: &Self::Configuration) -> f64 {
        let d = self.link1_frame_deflection(cfg);
        d[0] * d[0] + d[1] * d[1]
    }

    /// d = p_ee - p_rigid(theta) in the inertial frame, m.
    #[inline]
    fn deflection(&self, q: &SVector<f64, NQ>) -> [f64; 2] {
        let d = self.link1_frame_deflection(&self.configuration(q));
        let (s1, c1) = q[0].sin_cos();
        [c1 * d[0] - s1 * d[1], s1 * d[0] + c1 * d[1]]
    }
}
