//! The assumed-modes formulation (`formulation=assumed_modes`): the source paper's linear
//! kinematics, each link's lateral deflection a sum of shape functions in its own frame.
//! [`dynamics`]: its equations of motion (the fixed-size hot path on [`ModalArm`] and the
//! allocating [`ArmDynamics`] the tests read); [`system`]: its drives.
//!
//! [`ModalArm`]: super::integrals::ModalArm

pub mod dynamics;
pub mod system;

pub use dynamics::ArmDynamics;
