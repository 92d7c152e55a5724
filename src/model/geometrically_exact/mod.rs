//! The geometrically exact formulation (`formulation=geometrically_exact`): inextensible
//! Euler-Bernoulli links with exact planar kinematics at any rotation and any curl, behind the
//! same [`ArmSystem`](super::drive::ArmSystem) interface, entry points (`simulate`,
//! `simulate_trajectory`, `integrate_forced`), drives, outputs and study fields as the
//! assumed-modes formulation.
//!
//! # Model
//! The field is each link's cross-section angle, expanded in the slopes of the same shape
//! functions phi_ij as the assumed-modes model (a strain-parametrised, "geometric variable
//! strain" reduced model):
//! ```text
//! psi1(s) = theta1 + sum_j phi_1j'(s) q_1j                     s in [0, L1]
//! psi2(s) = psi1(L1) + theta2 + sum_j phi_2j'(s) q_2j          s in [0, L2]
//! r1(s) = int_0^s (cos psi1, sin psi1) ds',  r2(s) = r1(L1) + int_0^s (cos psi2, sin psi2) ds'
//! ```
//! so |r_i'| = 1 (inextensible) and the curvature is psi_i' = sum_j phi_ij'' q_ij exactly. The
//! strain energy 1/2 sum_i EI_i int psi_i'^2 ds is therefore exactly 1/2 q^T K q with the
//! assumed-modes stiffness K_i = EI_i int phi_j'' phi_k'' (constant); K, the damping D, the
//! frequencies (error control) and the root stress per coordinate come from
//! [`ModalArm::new`](super::integrals::ModalArm::new), one definition for both formulations.
//! Kinetic energy: 1/2 sum_i int m_i |r_i'|^2 ds (m_i = rho W_i T_i) + 1/2 J_h1 theta1'^2 + the
//! motor-2 mass at r1(L1) and its inertia J_h2 turning with psi2(0) + the payload mass at
//! r2(L2) and J_p turning with psi2(L2). Rotary inertia of the cross-sections is neglected, as in
//! the assumed-modes model: it is O((T/L)^2) of the translational inertia (< 4e-4 over the
//! study's range, T/L <= 0.02). Equations (d'Alembert/Kane, exact for this scleronomic system):
//! ```text
//! M(Q) Q'' + h(Q, Q') + K Q + D Q' = [tau1, tau2, 0, ..., 0],
//! M = sum_i int m J^T J ds + lumped,  h = sum_i int m J^T a_v ds + lumped,  J = dr/dQ,
//! a_v(s) = -int_0^s (cos psi, sin psi) psi'^2 ds'  (plus, on link 2, the joint's a_v),
//! ```
//! a_v being the velocity part of the point acceleration (psi is linear in Q, so psi'' has no
//! velocity part). Discretisation and assembly: [`assembly`] (each link a K-node Gauss-Legendre
//! panel with its cumulative-integration matrix, [`kinematics`]); the discrete system is itself
//! an exact Lagrangian system of point masses, so energy is conserved to integrator accuracy at
//! any node count. Cost per right-hand side: one sine and cosine per node
//! ([`kinematics::unit_tangents`]) and O(K^2 (N + 2)) multiply-adds
//! per link for the two diagonal link blocks (factored, W_ii = L L^T), O(K N) for the rank-one
//! link-1/link-2 coupling.
//!
//! Drives: the prescribed, pd and torque drives and the elastic joints are written once for both
//! formulations ([`drive`](super::drive), [`joint`](super::joint)) over [`ArmFormulation`],
//! which [`ExactArm`] implements below; the PD feed-forward is the straight arm's rigid inverse
//! dynamics (`ExactArm::rigid_torque`).
//!
//! # Coordinates
//! Q = [theta1, theta2, q_11..q_1n, q_21..q_2n] (rad, rad, m...), as in the assumed-modes model;
//! q_ij multiplies the slope phi_ij' (1/m), so to first order it is the same modal amplitude.
//! The end-effector deviation is d = r2(L2) - p_rigid(theta), p_rigid = [L1 cos th1 +
//! L2 cos(th1 + th2), L1 sin th1 + L2 sin(th1 + th2)], computed without cancellation
//! (sum_k w_k (cos chi_k - 1, sin chi_k) per link, chi the angle against the link's rigid
//! direction).
//!
//! # Settings
//! - `modes` (1..=6, the shared field): shape functions per link; the functions themselves are
//!   the study's `basis` (`ModalArm<N>.shapes`: `joint_loads`, the default, or `clamped_free`),
//!   the assumed-modes formulation's own, so both formulations share one basis.
//! - Nodes per link: [`nodes_per_link`] by modes, 8 (1-2), 12 (3-4), 14 (5), 16 (6), the fewest
//!   for which ve and md agree with twice the nodes to 1e-8 relative (100x below the default
//!   rtol) over the prescribed korayem2013 range in both bases (floppy and mid designs). The
//!   binding basis is `clamped_free` (2 modes, floppy corner, 8 against 16 nodes: ve 8e-10, md
//!   6e-9; 6 nodes leave 1e-6); `joint_loads` is smoother (8 nodes: 2e-11). A run whose links
//!   curl beyond its nodes is repeated with 2x, then 4x the nodes ([`RESOLUTION_TOLERANCE`] on
//!   the tangent field's Legendre tail, checked on every state the outputs come from; calibrated
//!   in both bases: below 1e-2 every measured output was within 1e-7 of the converged value).
//!   Over the korayem2013 ranges (300 random designs, 2 modes), with `joint_loads` no prescribed
//!   run and 12% of the torque study's runs are repeated (its bang-bang torques whip floppy
//!   links into S-shapes needing 16-32 nodes); with `clamped_free` 12% and 21%.
//! - `rtol`, `atol` and the per-component tolerance structure: shared with the assumed-modes
//!   formulation.
//!
//! # Validity
//! - Any rotation and any curl of the links that the shape functions span: a full circle of
//!   uniform curvature is represented to 1e-10 L with 8 nodes (tests). The shapes limit the
//!   deflected form, as in the assumed-modes model.
//! - Inextensible, shear-rigid, no rotary inertia of the sections: errors O(strain) and
//!   O((T/L)^2), below 0.2% and 4e-4 over the study's range at stresses below yield.
//! - Linear elastic material: a design above `yield_strength` is still simulated, and flagged
//!   (`above_yield`). Curls that 4x the production nodes cannot resolve (links wound around
//!   themselves, strains of GPa) are failed designs (`SimError::Unresolved`).
//! - Against the assumed-modes formulation with the same shapes (2 modes, `joint_loads`; tests
//!   and benches): in the small-amplitude limit the relative differences are c A^2 (4.8e-6 in
//!   ve, 9.0e-6 in md at 0.9 deg on the mid design); at the default manoeuvre the assumed-modes
//!   md is the same to 6 digits on the stiff corner (ve 0.1% lower), 7% higher on the mid design
//!   (0.529 m against 0.495 m; ve 1%) and 48% higher on the floppy corner (5.39 m against
//!   3.64 m on a 2.8 m arm, whose linear kinematics stretch it to 4.30 m; ve 121%).
//!
//! # Outputs
//! The shared [`ArmOutputs`](super::ArmOutputs): ve, md, residual, peak torques (continuous-time
//! maxima), peak root stresses E (T_i/2) |psi_i'(0)| (the exact curvature here), mass and the
//! flags; `simulate_trajectory` samples Q, d, torques and root stresses; `integrate_forced` the
//! final Q, Q', ve and the dissipated energy.
//!
//! # References
//! - J. C. Simo, L. Vu-Quoc, On the dynamics of flexible beams under large overall motions - the
//!   plane case, J. Appl. Mech. 53 (1986): the geometrically exact planar beam.
//! - F. Renda, F. Boyer, J. Dias, L. Seneviratne, Discrete Cosserat approach for multisection
//!   soft manipulator dynamics, IEEE Trans. Robotics 34 (2018): strain-parametrised reduced
//!   models (the angle field expanded in a few functions).
//! - T. R. Kane, D. A. Levinson, Dynamics: Theory and Applications (1985): the equations as
//!   sum int m J^T (J Q'' + a_v).
//! - The peer to come: Exudyn `ObjectBeamGeometricallyExact2D` (issue 8, part 3).
//!
//! # Checked by
//! - `tests/model_geometrically_exact.rs`: circular arcs (kinematics and the whole arm); M
//!   against a direct quadrature of the kinetic energy of the definition; M symmetric positive
//!   definite and h equal to the Christoffel form of finite differences of M; rotation
//!   invariance; the undeformed arm equal to the assumed-modes one; energy conservation from a
//!   strongly curled state and damped loss = dissipation; the small-amplitude limit against the
//!   assumed-modes formulation (all drives); the floppy arm within its length (and the
//!   formulations parting there); output convergence in the nodes; the node ladder against a
//!   48-node reference; unresolvable curls and non-finite states as failed designs; the strain
//!   energy of the basis shapes.
//! - `tests/model_alloc.rs`: no heap allocation in `simulate` for all three drives.
//! - `benches/model.rs`: `rhs_prescribed_2modes/*` and `rhs_pd_2modes/*` (one right-hand side,
//!   mid and stiff designs, both formulations) and `simulate/*` (mid, stiff, floppy designs, both
//!   formulations).

use nalgebra::{SMatrix, SVector};

use super::contact::Wall;
use super::formulation::ArmFormulation;
use super::gravity::rigid_weight_torque;
use super::profile::JointMotion;

pub mod assembly;
pub mod kinematics;

pub use assembly::{Configuration, ExactArm};
pub use kinematics::LinkRule;

/// Gauss-Legendre nodes per link for `modes` shape functions per link (see the module docs,
/// Settings: the convergence measurements behind these counts).
pub const fn nodes_per_link(modes: usize) -> usize {
    match modes {
        0..=2 => 8,
        3 | 4 => 12,
        5 => 14,
        _ => 16,
    }
}

/// Largest quadrature tail ([`ExactArm::resolution`]: the two highest Legendre coefficients of
/// a link's unit tangent field at its nodes, dimensionless) a run may reach before it is repeated
/// with twice the nodes per link (up to 4x the production count, then `SimError::Unresolved`).
/// Calibrated on 8 designs across the study range x 3 drives x both bases at 8-24 nodes against
/// 32: every run below it had ve and md within 1e-7 of the converged values (apart from the
/// stiff corner under bang-bang torque in `clamped_free`, whose runs scatter by up to 4e-7 at
/// every node count: integrator error at rtol 1e-6, not quadrature); above it the errors ranged
/// from 4e-9 to 1.8e-1.
pub const RESOLUTION_TOLERANCE: f64 = 1e-2;

impl<const N: usize, const NQ: usize, const K: usize> ArmFormulation<NQ> for ExactArm<N, NQ, K> {
    type Configuration = Configuration<K>;
    #[inline]
    fn configuration(&self, q: &SVector<f64, NQ>) -> Configuration<K> {
        ExactArm::configuration(self, q)
    }
    #[inline]
    fn mass_and_velocity_forces(
        &self,
        cfg: &Configuration<K>,
        qd: &SVector<f64, NQ>,
    ) -> (SMatrix<f64, NQ, NQ>, SVector<f64, NQ>) {
        ExactArm::mass_and_velocity_forces(self, cfg, qd)
    }
    #[inline]
    fn restoring_forces(&self, q: &SVector<f64, NQ>, qd: &SVector<f64, NQ>) -> SVector<f64, NQ> {
        self.design.elastic_forces(q, qd)
    }
    #[inline]
    fn weight_forces(&self, cfg: &Configuration<K>, q: &SVector<f64, NQ>) -> SVector<f64, NQ> {
        if self.design.gravity == 0.0 {
            SVector::zeros()
        } else {
            self.gravity_forces(cfg, q[0])
        }
    }
    #[inline]
    fn end_effector(&self, cfg: &Configuration<K>, q: &SVector<f64, NQ>) -> [f64; 2] {
        ExactArm::end_effector_at(self, cfg, q[0])
    }
    #[inline]
    fn tip_jacobian(&self, cfg: &Configuration<K>, q: &SVector<f64, NQ>) -> [SVector<f64, NQ>; 2] {
        ExactArm::tip_jacobian(self, cfg, q[0])
    }
    #[inline]
    fn wall(&self) -> Option<&Wall> {
        self.design.wall.as_ref()
    }
    #[inline]
    fn link_damping_power(&self, qd: &SVector<f64, NQ>) -> f64 {
        self.design.damping_power(qd)
    }
    #[inline]
    fn link1_frame_deflection(&self, cfg: &Configuration<K>) -> [f64; 2] {
        self.deflection_in_link1_frame(cfg)
    }
    #[inline]
    fn root_stress(&self, link_torque: [f64; 2], accel: &SVector<f64, NQ>) -> [f64; 2] {
        self.design.root_stress(link_torque, accel)
    }
    #[inline]
    fn rigid_torque(&self, reference: &JointMotion) -> [f64; 2] {
        let inertial =
            ExactArm::rigid_torque(self, reference.angle, reference.rate, reference.accel);
        if self.design.gravity == 0.0 {
            return inertial;
        }
        let weight = rigid_weight_torque(&self.design, reference.angle);
        [inertial[0] + weight[0], inertial[1] + weight[1]]
    }
    #[inline]
    fn tail(&self, cfg: &Configuration<K>) -> f64 {
        self.resolution(cfg)
    }
}
