//! The geometrically exact formulation (`formulation=geometrically_exact`). Docs: see below.

pub mod assembly;
pub mod kinematics;
pub mod system;

pub use assembly::{Configuration, ExactArm};
pub use kinematics::LinkRule;
pub use system::{ExactForced, ExactPrescribed};

use super::modes::ModeShape;
use super::params::ArmParams;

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

/// THE shape functions of link `link` (0 or 1): the one place the geometrically exact
/// formulation takes its phi_ij from. Today the assumed-modes model's clamped-free modes
/// (`ModeShape::new(j + 1, L_i)`), so both formulations share one basis; when the basis is
/// selectable (`Design<N>.shapes`) this adapter returns those objects instead (same
/// `value/slope/curvature` methods).
pub fn shape_functions<const N: usize>(params: &ArmParams, link: usize) -> [ModeShape; N] {
    let length = if link == 0 {
        params.length1
    } else {
        params.length2
    };
    std::array::from_fn(|j| ModeShape::new(j + 1, length))
}
