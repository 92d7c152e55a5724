//! The one interface a formulation gives the drives ([`ArmFormulation`]): the link side of
//! M(Q) Q'' + h(Q, Q') + K Q + D Q' = tau at a configuration of Q. Every drive (prescribed,
//! forced, jointed: [`super::drive`], [`super::joint`]) is written once over it; the
//! implementations are each formulation's (`assumed_modes`, `geometrically_exact`).

use nalgebra::{SMatrix, SVector};

use super::contact::{ContactForce, Gap, Wall};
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
    /// The links' restoring and damping forces K Q + D Q'.
    fn restoring_forces(&self, q: &SVector<f64, NQ>, qd: &SVector<f64, NQ>) -> SVector<f64, NQ>;
    /// The weight's part of [`Self::link_forces`], dV/dQ (zero where `gravity` is 0).
    fn weight_forces(&self, cfg: &Self::Configuration, q: &SVector<f64, NQ>) -> SVector<f64, NQ>;
    /// The end effector's position p_ee(Q), base frame, m.
    fn end_effector(&self, cfg: &Self::Configuration, q: &SVector<f64, NQ>) -> [f64; 2];
    /// Its Jacobian dp_ee/dQ in this formulation's kinematics, base frame (the x row, the y
    /// row): the velocity J Q' and the generalised force J^T F of a force F on the end effector.
    fn tip_jacobian(
        &self,
        cfg: &Self::Configuration,
        q: &SVector<f64, NQ>,
    ) -> [SVector<f64, NQ>; 2];
    /// The wall the end effector can touch ([`super::contact`]), None without one.
    fn wall(&self) -> Option<&Wall>;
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

    /// Everything that acts on the links besides the drive and inertia, on the left of
    /// M Q'' + h + (this) = tau: K Q + D Q' + dV/dQ - J^T F, the weight where `gravity` is not 0
    /// ([`super::gravity`]) and the wall's force F in contact ([`super::contact`]).
    #[inline]
    fn link_forces(
        &self,
        cfg: &Self::Configuration,
        q: &SVector<f64, NQ>,
        qd: &SVector<f64, NQ>,
    ) -> SVector<f64, NQ> {
        let mut forces = self.restoring_forces(q, qd) + self.weight_forces(cfg, q);
        if let Some((jacobian, contact)) = self.contact_with_jacobian(cfg, q, qd) {
            forces -= jacobian[0] * contact.force[0] + jacobian[1] * contact.force[1];
        }
        forces
    }

    /// The wall's force on the end effector at (Q, Q') in the contact mode, with the tip's
    /// Jacobian; None without a wall or out of contact.
    #[inline]
    fn contact_with_jacobian(
        &self,
        cfg: &Self::Configuration,
        q: &SVector<f64, NQ>,
        qd: &SVector<f64, NQ>,
    ) -> Option<([SVector<f64, NQ>; 2], ContactForce)> {
        let wall = self.wall().filter(|w| w.in_contact())?;
        let jacobian = self.tip_jacobian(cfg, q);
        let velocity = [jacobian[0].dot(qd), jacobian[1].dot(qd)];
        let contact = wall.force(self.end_effector(cfg, q), velocity)?;
        Some((jacobian, contact))
    }

    /// The wall's force at (Q, Q') ([`Self::contact_with_jacobian`] without the Jacobian).
    #[inline]
    fn contact(
        &self,
        cfg: &Self::Configuration,
        q: &SVector<f64, NQ>,
        qd: &SVector<f64, NQ>,
    ) -> Option<ContactForce> {
        self.contact_with_jacobian(cfg, q, qd).map(|(_, c)| c)
    }

    /// The end effector against the wall at (Q, Q') ([`Wall::gap`]; [`Gap::NONE`] without a
    /// wall).
    #[inline]
    fn wall_gap(
        &self,
        cfg: &Self::Configuration,
        q: &SVector<f64, NQ>,
        qd: &SVector<f64, NQ>,
    ) -> Gap {
        let Some(wall) = self.wall() else {
            return Gap::NONE;
        };
        let p = self.end_effector(cfg, q);
        if wall.damping == 0.0 {
            return wall.gap(p, [0.0; 2]);
        }
        let jacobian = self.tip_jacobian(cfg, q);
        wall.gap(p, [jacobian[0].dot(qd), jacobian[1].dot(qd)])
    }

    /// Power dissipated by the links' damping and the wall's damping and friction, W.
    #[inline]
    fn dissipated_power(
        &self,
        cfg: &Self::Configuration,
        q: &SVector<f64, NQ>,
        qd: &SVector<f64, NQ>,
    ) -> f64 {
        self.link_damping_power(qd) + self.contact(cfg, q, qd).map_or(0.0, |c| c.dissipation)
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
