//! The geometrically exact formulation (`formulation=geometrically_exact`). Docs: see below.

pub mod assembly;
pub mod kinematics;
pub mod system;

pub use assembly::{Configuration, ExactArm};
pub use kinematics::LinkRule;
pub use system::{ExactForced, ExactPrescribed};

/// Gauss-Legendre nodes per link for N shape functions per link.
pub const fn nodes_per_link(modes: usize) -> usize {
    match modes {
        1 | 2 => 8,
        3 | 4 => 12,
        _ => 16,
    }
}

/// Largest quadrature tail ([`ExactArm::resolution`]: the two highest Legendre coefficients of
/// a link's unit tangent field at its nodes) a run may reach before it is repeated with twice
/// the nodes per link (up to 4x the production count, then `SimError::Unresolved`).
pub const RESOLUTION_TOLERANCE: f64 = 1e-2;
