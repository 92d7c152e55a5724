//! The arm's first joint-locked natural frequency, the `first_frequency` output (Hz): the
//! lowest frequency at which the links bend with both joint angles held, the straight arm
//! (theta2 = 0) with motor 2 and the payload as lumped masses and inertias. A controller whose
//! bandwidth approaches it excites the links; a designer keeps it above a minimum.
//!
//! It is a property of the design, like its mass, not of a run: computed once per design on the
//! joint-loads basis with [`FREQUENCY_FUNCTIONS`] functions per link, whatever the study's drive,
//! basis, number of functions and gears (rigid gears: "joint-locked"). Against the exact
//! frequency of the two clamped Euler-Bernoulli segments joined rigidly (the 8 x 8 frequency
//! determinant of tests/model_basis.rs) it is within 0.0003 % on the designs there, stiff to
//! floppy, stepped, with and without lumped masses: the clamped-mass shapes are nearly the
//! locked arm's own first mode (3 functions: 0.00004 %, 4: 0.00001 %, for 1.5x and 2.3x the
//! 40 us per design that 2 take, about 1 % of a korayem2013 simulation).

use nalgebra::{SMatrix, SVector};

use super::integrals::ModalArm;
use super::params::{ArmParams, Basis, DriveKind, JointParams, ParamError};

/// Joint-loads functions per link for [`first_frequency`].
pub const FREQUENCY_FUNCTIONS: usize = 2;
const ELASTIC: usize = 2 * FREQUENCY_FUNCTIONS;
const COORDS: usize = 2 + ELASTIC;

/// The first joint-locked natural frequency of `params`' arm, Hz: the lowest root of the
/// generalised eigenproblem of the elastic blocks of M(Q = 0) and K (fixed-size, on the stack:
/// it runs inside every simulation).
pub fn first_frequency(params: &ArmParams) -> Result<f64, ParamError> {
    let mut locked = params.clone();
    locked.drive = DriveKind::Prescribed;
    locked.joints = JointParams::default();
    locked.basis = Basis::JointLoads;
    locked.modes = FREQUENCY_FUNCTIONS;
    locked.validate()?;
    let arm = ModalArm::<FREQUENCY_FUNCTIONS>::new(&locked);
    let m: SMatrix<f64, ELASTIC, ELASTIC> = arm
        .mass_matrix(&SVector::<f64, COORDS>::zeros())
        .fixed_view::<ELASTIC, ELASTIC>(2, 2)
        .into_owned();
    let mut k = SMatrix::<f64, ELASTIC, ELASTIC>::zeros();
    for (i, block) in arm.stiffness.iter().enumerate() {
        let at = i * FREQUENCY_FUNCTIONS;
        k.fixed_view_mut::<FREQUENCY_FUNCTIONS, FREQUENCY_FUNCTIONS>(at, at)
            .copy_from(block);
    }
    // K x = w^2 M x with M = L L^T: the symmetric L^-1 K L^-T has the same eigenvalues.
    let l = m
        .cholesky()
        .expect("the elastic mass block is positive definite")
        .l();
    let l_inv = l.try_inverse().expect("a Cholesky factor is invertible");
    let lowest = (l_inv * k * l_inv.transpose())
        .symmetric_eigen()
        .eigenvalues
        .iter()
        .fold(f64::INFINITY, |a, &b| a.min(b));
    Ok(lowest.max(0.0).sqrt() / std::f64::consts::TAU)
}
