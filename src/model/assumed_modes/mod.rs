//! The assumed-modes formulation (`formulation=assumed_modes`): the source paper's linear
//! kinematics, each link's lateral deflection a sum of shape functions in its own frame.
//! [`dynamics`]: its equations of motion (the fixed-size hot path on [`ModalArm`] and the
//! allocating [`ArmDynamics`] the tests read); here: [`ModalArm`] behind the formulation
//! interface the drives are written over ([`ArmFormulation`]).

use nalgebra::{SMatrix, SVector};

use super::contact::Wall;
use super::formulation::ArmFormulation;
use super::gravity::rigid_weight_torque;
use super::integrals::ModalArm;
use super::profile::JointMotion;

pub mod dynamics;
pub mod gravity;

pub use dynamics::{ArmDynamics, Configuration};

impl<const N: usize, const NQ: usize> ArmFormulation<NQ> for ModalArm<N> {
    type Configuration = Configuration<N>;
    #[inline]
    fn configuration(&self, q: &SVector<f64, NQ>) -> Configuration<N> {
        ModalArm::configuration(self, q)
    }
    #[inline]
    fn mass_and_velocity_forces(
        &self,
        cfg: &Configuration<N>,
        qd: &SVector<f64, NQ>,
    ) -> (SMatrix<f64, NQ, NQ>, SVector<f64, NQ>) {
        (self.mass_matrix_at(cfg), self.velocity_forces_at(cfg, qd))
    }
    #[inline]
    fn restoring_forces(&self, q: &SVector<f64, NQ>, qd: &SVector<f64, NQ>) -> SVector<f64, NQ> {
        self.elastic_forces(q, qd)
    }
    #[inline]
    fn weight_forces(&self, _cfg: &Configuration<N>, q: &SVector<f64, NQ>) -> SVector<f64, NQ> {
        if self.gravity == 0.0 {
            SVector::zeros()
        } else {
            self.gravity_forces(q)
        }
    }
    #[inline]
    fn end_effector(&self, cfg: &Configuration<N>, q: &SVector<f64, NQ>) -> [f64; 2] {
        ModalArm::end_effector_at(self, cfg, q[0])
    }
    #[inline]
    fn tip_jacobian(&self, cfg: &Configuration<N>, q: &SVector<f64, NQ>) -> [SVector<f64, NQ>; 2] {
        ModalArm::tip_jacobian(self, cfg, q[0])
    }
    #[inline]
    fn wall(&self) -> Option<&Wall> {
        self.wall.as_ref()
    }
    #[inline]
    fn link_damping_power(&self, qd: &SVector<f64, NQ>) -> f64 {
        self.damping_power(qd)
    }
    #[inline]
    fn link1_frame_deflection(&self, cfg: &Configuration<N>) -> [f64; 2] {
        self.deflection_in_link1_frame(cfg)
    }
    #[inline]
    fn root_stress(&self, link_torque: [f64; 2], accel: &SVector<f64, NQ>) -> [f64; 2] {
        ModalArm::root_stress(self, link_torque, accel)
    }
    #[inline]
    fn rigid_torque(&self, reference: &JointMotion) -> [f64; 2] {
        let inertial = ModalArm::rigid_torque::<NQ>(self, reference);
        if self.gravity == 0.0 {
            return inertial;
        }
        let weight = rigid_weight_torque(self, reference.angle);
        [inertial[0] + weight[0], inertial[1] + weight[1]]
    }
}
