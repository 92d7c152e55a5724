//! The drives, each written once over the formulation interface
//! ([`ArmFormulation`](super::formulation::ArmFormulation)): [`prescribed`] (the joint angles
//! follow the profile) and [`forced`] (the full dynamics under a [`TorqueLaw`]); the arm with
//! elastic joints under any drive is [`super::joint`]. Here is what they share: the interface the
//! simulation loop needs from a drive's system ([`ArmSystem`]), what it observes, the prescribed
//! joint accelerations, the torque laws and the SPD solve.

use std::cell::Cell;

use nalgebra::{SMatrix, SVector};

use super::contact::{Gap, Wall};
use super::integrators::OdeSystem;
use super::integrators::StateLayout;
use super::params::{ArmParams, DriveKind};
use super::profile::{JointMotion, Piece, Profile, Segment};

pub mod forced;
pub mod prescribed;

pub use forced::ForcedArm;
pub use prescribed::PrescribedArm;

/// What the simulation loop needs from a drive's system besides its right-hand side.
pub trait ArmSystem<const S: usize>: OdeSystem<S> {
    /// Index of the accumulated vibration energy ve in the state.
    const VE: usize;
    /// Where the positions and their velocities are in the state ([`super::integrators::StateLayout`]);
    /// the other entries (ve, the dissipated energy) are integrals of the state.
    const LAYOUT: &'static StateLayout;
    /// Selects the formulas valid on a segment (the one-sided side at breakpoints).
    fn set_segment(&mut self, segment: &Segment);
    /// End-effector deviation d = p_ee - p_rigid(theta) at (t, y), m.
    fn deflection(&self, t: f64, y: &SVector<f64, S>) -> [f64; 2];
    /// |d|^2 at (t, y), m^2 (cheaper than `deflection`).
    fn deflection_squared(&self, t: f64, y: &SVector<f64, S>) -> f64;
    /// Joint torques, root stresses and |d|^2 at (t, y): what the outputs take their maxima of.
    fn observe(&self, t: f64, y: &SVector<f64, S>) -> Observation;
    /// `observe(t, y).deviation` without the dynamics (no mass matrix, no solve), for a state
    /// the outputs come from: what the quadrature tracks at `observe` it tracks here too.
    fn observe_deviation(&self, t: f64, y: &SVector<f64, S>) -> Deviation {
        self.observe(t, y).deviation
    }
    /// Joint angles and elastic coordinates Q at (t, y).
    fn coordinates(&self, t: f64, y: &SVector<f64, S>) -> Vec<f64>;
    /// The state `y` at t = 0 with the arm at rest under its weight ([`super::gravity::rest`]):
    /// the elastic coordinates, and the link angles behind elastic gears, in static
    /// equilibrium; None where there is none.
    fn at_rest(&self, y: &SVector<f64, S>) -> Option<SVector<f64, S>>;
    /// d (base frame, m) of the arm at rest at joint angles `pose` (rad; the motor angles at
    /// elastic joints); None where there is no equilibrium.
    fn rest_deflection(&self, pose: [f64; 2]) -> Option<[f64; 2]>;
    /// Whether the system has elastic joints ([`super::joint`]): the segment loop then tracks
    /// `joint_deflection` (a constant, so rigid-joint systems compile without it).
    const ELASTIC_JOINTS: bool = false;
    /// Motor angle - link angle per joint at (t, y), rad (zero for rigid joints).
    fn joint_deflection(&self, _t: f64, _y: &SVector<f64, S>) -> [f64; 2] {
        [0.0; 2]
    }
    /// The wall the end effector can touch, None without one ([`super::contact`]).
    fn wall(&self) -> Option<&Wall>;
    /// Puts the integration into or out of the wall's contact mode: the wall's mode, and no
    /// observation remembered from the other mode (the same state observes differently in it).
    fn set_in_contact(&self, in_contact: bool);
    /// The end effector against the wall at (t, y)
    /// ([`ArmFormulation::wall_gap`](super::formulation::ArmFormulation::wall_gap)).
    fn wall_gap(&self, t: f64, y: &SVector<f64, S>) -> Gap;
    /// Motor angles at (t, y), rad; None for an arm with rigid joints.
    fn motor_angles(&self, _t: f64, _y: &SVector<f64, S>) -> Option<[f64; 2]> {
        None
    }
}

/// What the outputs read at one state of a drive's system.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Observation {
    /// Joint torques, N m (the motor's at an elastic joint).
    pub torque: [f64; 2],
    /// Bending stress at each link's root, Pa, from the links' equilibrium
    /// ([`ModalArm::root_stress`](super::integrals::ModalArm::root_stress)).
    pub root_stress: [f64; 2],
    /// d and the angles it is measured from (|d|^2: [`Deviation::squared`]).
    pub deviation: Deviation,
    /// The wall's normal force on the end effector, N (0 out of contact).
    pub contact_force: f64,
}

/// The end effector's deviation d from the rigid arm at one state, with what it is measured from.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Deviation {
    /// d in link 1's root frame, m.
    pub link1_frame: [f64; 2],
    /// Link 1's angle, rad (the frame's turn against the base frame).
    pub link1_angle: f64,
    /// The joint angles of the rigid arm d is measured from, rad: the link angles, the motor
    /// angles at elastic joints.
    pub pose: [f64; 2],
}

impl Deviation {
    /// |d|^2, m^2.
    #[inline]
    pub fn squared(&self) -> f64 {
        let d = self.link1_frame;
        d[0] * d[0] + d[1] * d[1]
    }
}

/// What a drive remembers between its evaluations: the latest step end's observation (an
/// accepted step's outputs at its end point need no second evaluation) and the largest
/// discretisation tail ([`ArmFormulation::tail`](super::formulation::ArmFormulation::tail)) of
/// the states the outputs came from.
pub(crate) struct Observed<const S: usize> {
    latest: Cell<(f64, SVector<f64, S>, Observation, f64)>,
    worst_tail: Cell<f64>,
}

impl<const S: usize> Observed<S> {
    pub fn new() -> Self {
        Observed {
            latest: Cell::new((f64::NAN, SVector::zeros(), Observation::default(), 0.0)),
            worst_tail: Cell::new(0.0),
        }
    }

    /// Keeps the step-end stage's observation and tail at (t, y).
    #[inline]
    pub fn remember(&self, t: f64, y: &SVector<f64, S>, observation: Observation, tail: f64) {
        self.latest.set((t, *y, observation, tail));
    }

    /// The observation at (t, y), a state the outputs come from: the remembered one if (t, y) is
    /// the latest step end, else `evaluate`'s (observation, tail); the tail is tracked either way.
    #[inline]
    pub fn observe(
        &self,
        t: f64,
        y: &SVector<f64, S>,
        evaluate: impl FnOnce() -> (Observation, f64),
    ) -> Observation {
        let (latest_t, latest_y, observation, tail) = self.latest.get();
        let (observation, tail) = if latest_t == t && latest_y == *y {
            (observation, tail)
        } else {
            evaluate()
        };
        self.track(tail);
        observation
    }

    /// Puts `wall` (where there is one) into or out of its contact mode and drops the
    /// remembered observation, which the same state gives differently in the other mode: the
    /// body of every [`ArmSystem::set_in_contact`].
    #[inline]
    pub fn set_in_contact(&self, wall: Option<&Wall>, in_contact: bool) {
        if let Some(wall) = wall {
            wall.set_in_contact(in_contact);
        }
        let (_, y, observation, tail) = self.latest.get();
        self.latest.set((f64::NAN, y, observation, tail));
    }

    /// Folds the tail of a state the outputs come from into the largest.
    #[inline]
    pub fn track(&self, tail: f64) {
        self.worst_tail.set(self.worst_tail.get().max(tail));
    }

    /// Largest tail over the states the outputs were taken from.
    pub fn worst_tail(&self) -> f64 {
        self.worst_tail.get()
    }
}

/// Q'' of the prescribed drives: the profile's joint accelerations and the solved elastic ones.
#[inline]
pub fn prescribed_accel<const NQ: usize, const NF: usize>(
    joint_accel: [f64; 2],
    elastic_accel: &SVector<f64, NF>,
) -> SVector<f64, NQ> {
    SVector::from_fn(|k, _| {
        if k < 2 {
            joint_accel[k]
        } else {
            elastic_accel[k - 2]
        }
    })
}

/// Solves the symmetric positive-definite system a x = b by a = L D L^T (L unit lower) on the
/// stack; NaN if a is not positive definite. The one SPD solver of the model (every drive, both
/// formulations, elastic joints). Hand-written because nalgebra's generic Cholesky + solve took a
/// quarter of the right-hand side at these sizes (benches/model.rs: `cholesky_solve_4x4`); LDL^T
/// rather than Cholesky because the latter's chain of square roots and divisions was a tenth of
/// the geometrically exact prescribed drive (perf, issue 14) and half the jointed 6x6 solve: no
/// square roots and one reciprocal per pivot, the substitutions multiply by 1/D.
#[inline]
#[allow(clippy::needless_range_loop)] // index form mirrors the textbook recurrences
pub fn solve_spd<const D: usize>(a: &SMatrix<f64, D, D>, b: &SVector<f64, D>) -> SVector<f64, D> {
    // l[i][k] (k < i) holds L_ik D_k until column k is done, then L_ik.
    let mut l = [[0.0f64; D]; D];
    let mut inverse_pivot = [0.0f64; D];
    for j in 0..D {
        let mut pivot = a[(j, j)];
        for k in 0..j {
            pivot -= l[j][k] * l[j][k] * inverse_pivot[k];
        }
        if pivot.is_nan() || pivot <= 0.0 {
            return SVector::from_element(f64::NAN);
        }
        inverse_pivot[j] = 1.0 / pivot;
        for i in j + 1..D {
            let mut sum = a[(i, j)];
            for k in 0..j {
                sum -= l[i][k] * l[j][k] * inverse_pivot[k];
            }
            l[i][j] = sum;
        }
    }
    for i in 0..D {
        for k in 0..i {
            l[i][k] *= inverse_pivot[k];
        }
    }
    let mut x = [0.0f64; D];
    for i in 0..D {
        let mut sum = b[i];
        for k in 0..i {
            sum -= l[i][k] * x[k];
        }
        x[i] = sum;
    }
    for i in (0..D).rev() {
        let mut sum = x[i] * inverse_pivot[i];
        for k in i + 1..D {
            sum -= l[k][i] * x[k];
        }
        x[i] = sum;
    }
    SVector::from(x)
}

/// nalgebra's Cholesky solve, kept for the benchmark that justifies `solve_spd` (and its test).
pub fn solve_spd_nalgebra<const D: usize>(
    a: &SMatrix<f64, D, D>,
    b: &SVector<f64, D>,
) -> SVector<f64, D> {
    match a.cholesky() {
        Some(chol) => chol.solve(b),
        None => SVector::from_element(f64::NAN),
    }
}

/// The joint torque law of the full-dynamics drives.
#[derive(Clone, Copy, Debug)]
pub enum TorqueLaw {
    /// tau = rigid inverse dynamics along the reference + kp (theta_ref - theta) + kd (rate_ref - rate).
    Pd { kp: [f64; 2], kd: [f64; 2] },
    /// Bang-bang: +amplitude on [0, ts), -amplitude on [ts, 2 ts), zero afterwards.
    BangBang { amplitude: [f64; 2], switch: f64 },
}

impl TorqueLaw {
    pub fn new(params: &ArmParams) -> TorqueLaw {
        match params.drive {
            DriveKind::Torque => TorqueLaw::BangBang {
                amplitude: params.torque,
                switch: params.torque_switch,
            },
            _ => TorqueLaw::Pd {
                kp: params.kp,
                kd: params.kd,
            },
        }
    }

    /// The bang-bang sign on a segment (+1, -1 or 0, from the segment's midpoint; 1 for PD):
    /// the switching times are segment breakpoints, so the sign is constant on each.
    pub fn sign_on(&self, segment: &Segment) -> f64 {
        match *self {
            TorqueLaw::BangBang { switch, .. } => {
                let mid = 0.5 * (segment.start + segment.end);
                if mid < switch {
                    1.0
                } else if mid < 2.0 * switch {
                    -1.0
                } else {
                    0.0
                }
            }
            TorqueLaw::Pd { .. } => 1.0,
        }
    }

    /// Joint torques (N m) at time t and joint state (angles, rates), with `bang_sign` from
    /// [`Self::sign_on`]; `rigid` returns the rigid-arm inverse dynamics along the reference
    /// motion (the PD feed-forward), supplied by each formulation.
    #[inline]
    #[allow(clippy::too_many_arguments)]
    pub fn torque(
        &self,
        bang_sign: f64,
        profile: &Profile,
        piece: Piece,
        t: f64,
        angle: [f64; 2],
        rate: [f64; 2],
        rigid: impl FnOnce(&JointMotion) -> [f64; 2],
    ) -> [f64; 2] {
        match *self {
            TorqueLaw::BangBang { amplitude, .. } => {
                [bang_sign * amplitude[0], bang_sign * amplitude[1]]
            }
            TorqueLaw::Pd { kp, kd } => {
                let reference = profile.eval(t, piece);
                let feed_forward = rigid(&reference);
                std::array::from_fn(|r| {
                    feed_forward[r]
                        + kp[r] * (reference.angle[r] - angle[r])
                        + kd[r] * (reference.rate[r] - rate[r])
                })
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The LDL^T solve against nalgebra's Cholesky (an independent implementation) on an SPD
    /// 6x6 with a spread of scales like the jointed mass matrix (B B^T + diag, entries fixed),
    /// and NaN for a matrix that is not positive definite.
    #[test]
    fn spd_solve_matches_nalgebra_cholesky() {
        let b_factor = SMatrix::<f64, 6, 6>::from_fn(|i, j| {
            ((i * 7 + j * 3) % 11) as f64 / 11.0 - 0.4 + if i == j { 1.5 } else { 0.0 }
        });
        let scale = SMatrix::<f64, 6, 6>::from_diagonal(&SVector::<f64, 6>::from_column_slice(&[
            1.0, 0.3, 1e-2, 1e-3, 5e-3, 1e-4,
        ]));
        let a = scale * b_factor * b_factor.transpose() * scale
            + SMatrix::<f64, 6, 6>::identity() * 1e-9;
        let b = SVector::<f64, 6>::from_column_slice(&[0.1, -0.2, 0.3, 0.05, -1e-3, 2e-4]);
        let reference = solve_spd_nalgebra(&a, &b);
        let x = solve_spd(&a, &b);
        // Both are backward stable: agreement to a few ulps of the condition number.
        let residual = (a * x - b).amax();
        assert!(residual < 1e-13 * b.amax(), "residual {residual}");
        assert!(
            (x - reference).amax() < 1e-9 * reference.amax(),
            "{x} vs {reference}"
        );
        let mut indefinite = a;
        indefinite[(3, 3)] = -1.0;
        assert!(solve_spd(&indefinite, &b).iter().all(|v| v.is_nan()));
    }
}
