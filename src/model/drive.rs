//! The two right-hand sides: the prescribed drive (joint angles follow the profile, only the
//! elastic rows are integrated, torques follow from the joint rows) and the full forward dynamics
//! under a PD-plus-feed-forward or an open-loop bang-bang torque.

use std::cell::Cell;

use nalgebra::{SMatrix, SVector};

use super::integrals::ModalArm;
use super::integrators::OdeSystem;
use super::integrators::StateLayout;
use super::params::{ArmParams, DriveKind};
use super::profile::{JointMotion, Piece, Profile, Segment};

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
    /// Joint angles and elastic coordinates Q at (t, y).
    fn coordinates(&self, t: f64, y: &SVector<f64, S>) -> Vec<f64>;
    /// Whether the system has elastic joints ([`super::joint`]): the segment loop then tracks
    /// `joint_deflection` (a constant, so rigid-joint systems compile without it).
    const ELASTIC_JOINTS: bool = false;
    /// Motor angle - link angle per joint at (t, y), rad (zero for rigid joints).
    fn joint_deflection(&self, _t: f64, _y: &SVector<f64, S>) -> [f64; 2] {
        [0.0; 2]
    }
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
    /// ([`ModalArm::root_stress`]).
    pub root_stress: [f64; 2],
    /// |d|^2, m^2.
    pub deflection_squared: f64,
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

/// Prescribed drive, state y = [q_f (NF), q_f' (NF), ve].
pub struct PrescribedArm<'a, const N: usize, const NQ: usize, const NF: usize, const S: usize> {
    design: &'a ModalArm<N>,
    profile: Profile,
    piece: Piece,
    /// What the latest step-end stage (`rhs_at_step_end`) observed: an accepted step's outputs
    /// at its end point need no second evaluation.
    latest: Cell<(f64, SVector<f64, S>, Observation)>,
}

impl<'a, const N: usize, const NQ: usize, const NF: usize, const S: usize>
    PrescribedArm<'a, N, NQ, NF, S>
{
    pub fn new(design: &'a ModalArm<N>, profile: Profile) -> Self {
        const { assert!(NQ == 2 + 2 * N && NF == 2 * N && S == 2 * NF + 1) };
        PrescribedArm {
            design,
            profile,
            piece: Piece::Accelerate,
            latest: Cell::new((f64::NAN, SVector::zeros(), Observation::default())),
        }
    }

    #[inline]
    fn generalised(
        &self,
        motion: &JointMotion,
        y: &SVector<f64, S>,
    ) -> (SVector<f64, NQ>, SVector<f64, NQ>) {
        let mut q = SVector::<f64, NQ>::zeros();
        let mut qd = SVector::<f64, NQ>::zeros();
        for r in 0..2 {
            q[r] = motion.angle[r];
            qd[r] = motion.rate[r];
        }
        for j in 0..NF {
            q[2 + j] = y[j];
            qd[2 + j] = y[NF + j];
        }
        (q, qd)
    }
}

/// Everything one evaluation of the prescribed-drive dynamics yields.
struct Evaluation<const NQ: usize, const NF: usize> {
    motion: JointMotion,
    mass: SMatrix<f64, NQ, NQ>,
    velocity_forces: SVector<f64, NQ>,
    /// q_f'' from the elastic rows.
    elastic_accel: SVector<f64, NF>,
    /// |d|^2, m^2.
    deflection_squared: f64,
}

impl<const N: usize, const NQ: usize, const NF: usize, const S: usize>
    PrescribedArm<'_, N, NQ, NF, S>
{
    /// Solves the elastic rows M_ff q_f'' = -(M_fr theta'' + h_f + K q_f + D q_f') at (t, y).
    #[inline]
    fn evaluate(&self, t: f64, y: &SVector<f64, S>) -> Evaluation<NQ, NF> {
        let motion = self.profile.eval(t, self.piece);
        let (q, qd) = self.generalised(&motion, y);
        let cfg = self.design.configuration(&q);
        let mass: SMatrix<f64, NQ, NQ> = self.design.mass_matrix_at(&cfg);
        let velocity_forces = self.design.velocity_forces_at(&cfg, &qd);
        let elastic = self.design.elastic_forces(&q, &qd);
        let mut rhs = SVector::<f64, NF>::zeros();
        for j in 0..NF {
            rhs[j] = -(mass[(2 + j, 0)] * motion.accel[0]
                + mass[(2 + j, 1)] * motion.accel[1]
                + velocity_forces[2 + j]
                + elastic[2 + j]);
        }
        let m_ff: SMatrix<f64, NF, NF> = mass.fixed_view::<NF, NF>(2, 2).into_owned();
        Evaluation {
            elastic_accel: solve_spd(&m_ff, &rhs),
            deflection_squared: self.design.deflection_squared(&cfg),
            motion,
            mass,
            velocity_forces,
        }
    }

    /// Joint torques from the joint rows, tau = M_rr theta'' + M_rf q_f'' + h_r, the root
    /// stresses they imply and |d|^2.
    #[inline]
    fn observation(&self, e: &Evaluation<NQ, NF>) -> Observation {
        let accel: SVector<f64, NQ> = prescribed_accel(e.motion.accel, &e.elastic_accel);
        let torque = std::array::from_fn(|r| {
            e.velocity_forces[r] + (0..NQ).map(|k| e.mass[(r, k)] * accel[k]).sum::<f64>()
        });
        Observation {
            torque,
            root_stress: self.design.root_stress(torque, &accel),
            deflection_squared: e.deflection_squared,
        }
    }
}

impl<const N: usize, const NQ: usize, const NF: usize, const S: usize> OdeSystem<S>
    for PrescribedArm<'_, N, NQ, NF, S>
{
    #[inline]
    fn rhs(&self, t: f64, y: &SVector<f64, S>, dy: &mut SVector<f64, S>) {
        let e = self.evaluate(t, y);
        for j in 0..NF {
            dy[j] = y[NF + j];
            dy[NF + j] = e.elastic_accel[j];
        }
        dy[2 * NF] = e.deflection_squared;
    }

    #[inline]
    fn rhs_at_step_end(&self, t: f64, y: &SVector<f64, S>, dy: &mut SVector<f64, S>) {
        let e = self.evaluate(t, y);
        for j in 0..NF {
            dy[j] = y[NF + j];
            dy[NF + j] = e.elastic_accel[j];
        }
        dy[2 * NF] = e.deflection_squared;
        self.latest.set((t, *y, self.observation(&e)));
    }
}

impl<const N: usize, const NQ: usize, const NF: usize, const S: usize> ArmSystem<S>
    for PrescribedArm<'_, N, NQ, NF, S>
{
    const VE: usize = 2 * NF;
    const LAYOUT: &'static StateLayout = &[(0, NF, NF)];

    fn set_segment(&mut self, segment: &Segment) {
        self.piece = segment.piece;
    }

    #[inline]
    fn deflection(&self, t: f64, y: &SVector<f64, S>) -> [f64; 2] {
        let motion = self.profile.eval(t, self.piece);
        let (q, _) = self.generalised(&motion, y);
        self.design.deflection(&q)
    }

    #[inline]
    fn deflection_squared(&self, t: f64, y: &SVector<f64, S>) -> f64 {
        let motion = self.profile.eval(t, self.piece);
        let (q, _) = self.generalised(&motion, y);
        self.design
            .deflection_squared(&self.design.configuration(&q))
    }

    fn observe(&self, t: f64, y: &SVector<f64, S>) -> Observation {
        let (latest_t, latest_y, observation) = self.latest.get();
        if latest_t == t && latest_y == *y {
            return observation;
        }
        self.observation(&self.evaluate(t, y))
    }

    fn coordinates(&self, t: f64, y: &SVector<f64, S>) -> Vec<f64> {
        let motion = self.profile.eval(t, self.piece);
        self.generalised(&motion, y).0.as_slice().to_vec()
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

/// Full forward dynamics, state y = [Q (NQ), Q' (NQ), ve, dissipated energy].
pub struct ForcedArm<'a, const N: usize, const NQ: usize, const S: usize> {
    design: &'a ModalArm<N>,
    profile: Profile,
    law: TorqueLaw,
    piece: Piece,
    /// Bang-bang sign on the current segment (+1, -1 or 0).
    bang_sign: f64,
    /// What the latest step-end stage observed (`rhs_at_step_end`).
    latest: Cell<(f64, SVector<f64, S>, Observation)>,
}

/// Everything one evaluation of the full dynamics yields.
struct ForcedEvaluation<const NQ: usize> {
    accel: SVector<f64, NQ>,
    torque: [f64; 2],
    deflection_squared: f64,
    damping_power: f64,
}

impl<'a, const N: usize, const NQ: usize, const S: usize> ForcedArm<'a, N, NQ, S> {
    pub fn new(design: &'a ModalArm<N>, profile: Profile, law: TorqueLaw) -> Self {
        const { assert!(NQ == 2 + 2 * N && S == 2 * NQ + 2) };
        ForcedArm {
            design,
            profile,
            law,
            piece: Piece::Accelerate,
            bang_sign: 1.0,
            latest: Cell::new((f64::NAN, SVector::zeros(), Observation::default())),
        }
    }

    #[inline]
    fn split(y: &SVector<f64, S>) -> (SVector<f64, NQ>, SVector<f64, NQ>) {
        (
            y.fixed_rows::<NQ>(0).into_owned(),
            y.fixed_rows::<NQ>(NQ).into_owned(),
        )
    }

    /// Joint torques of the law at time t and joint state (angles, rates).
    #[inline]
    fn applied_torque(&self, t: f64, q: &SVector<f64, NQ>, qd: &SVector<f64, NQ>) -> [f64; 2] {
        let rigid = |reference: &JointMotion| self.design.rigid_torque::<NQ>(reference);
        self.law.torque(
            self.bang_sign,
            &self.profile,
            self.piece,
            t,
            [q[0], q[1]],
            [qd[0], qd[1]],
            rigid,
        )
    }
}

impl<const N: usize, const NQ: usize, const S: usize> ForcedArm<'_, N, NQ, S> {
    /// M(Q) Q'' = tau - h - K Q - D Q' at (t, y).
    #[inline]
    fn evaluate(&self, t: f64, y: &SVector<f64, S>) -> ForcedEvaluation<NQ> {
        let (q, qd) = Self::split(y);
        let cfg = self.design.configuration(&q);
        let m: SMatrix<f64, NQ, NQ> = self.design.mass_matrix_at(&cfg);
        let mut force =
            -(self.design.velocity_forces_at(&cfg, &qd) + self.design.elastic_forces(&q, &qd));
        let torque = self.applied_torque(t, &q, &qd);
        force[0] += torque[0];
        force[1] += torque[1];
        ForcedEvaluation {
            accel: solve_spd(&m, &force),
            torque,
            deflection_squared: self.design.deflection_squared(&cfg),
            damping_power: self.design.damping_power(&qd),
        }
    }

    #[inline]
    fn write(e: &ForcedEvaluation<NQ>, y: &SVector<f64, S>, dy: &mut SVector<f64, S>) {
        for j in 0..NQ {
            dy[j] = y[NQ + j];
            dy[NQ + j] = e.accel[j];
        }
        dy[2 * NQ] = e.deflection_squared;
        dy[2 * NQ + 1] = e.damping_power;
    }

    #[inline]
    fn observation(&self, e: &ForcedEvaluation<NQ>) -> Observation {
        Observation {
            torque: e.torque,
            root_stress: self.design.root_stress(e.torque, &e.accel),
            deflection_squared: e.deflection_squared,
        }
    }
}

impl<const N: usize, const NQ: usize, const S: usize> OdeSystem<S> for ForcedArm<'_, N, NQ, S> {
    #[inline]
    fn rhs(&self, t: f64, y: &SVector<f64, S>, dy: &mut SVector<f64, S>) {
        Self::write(&self.evaluate(t, y), y, dy);
    }

    #[inline]
    fn rhs_at_step_end(&self, t: f64, y: &SVector<f64, S>, dy: &mut SVector<f64, S>) {
        let e = self.evaluate(t, y);
        Self::write(&e, y, dy);
        self.latest.set((t, *y, self.observation(&e)));
    }
}

impl<const N: usize, const NQ: usize, const S: usize> ArmSystem<S> for ForcedArm<'_, N, NQ, S> {
    const VE: usize = 2 * NQ;
    const LAYOUT: &'static StateLayout = &[(0, NQ, NQ)];

    fn set_segment(&mut self, segment: &Segment) {
        self.piece = segment.piece;
        self.bang_sign = self.law.sign_on(segment);
    }

    #[inline]
    fn deflection(&self, _t: f64, y: &SVector<f64, S>) -> [f64; 2] {
        self.design.deflection(&Self::split(y).0)
    }

    #[inline]
    fn deflection_squared(&self, _t: f64, y: &SVector<f64, S>) -> f64 {
        let q: SVector<f64, NQ> = y.fixed_rows::<NQ>(0).into_owned();
        self.design
            .deflection_squared(&self.design.configuration(&q))
    }

    fn observe(&self, t: f64, y: &SVector<f64, S>) -> Observation {
        let (latest_t, latest_y, observation) = self.latest.get();
        if latest_t == t && latest_y == *y {
            return observation;
        }
        self.observation(&self.evaluate(t, y))
    }

    fn coordinates(&self, _t: f64, y: &SVector<f64, S>) -> Vec<f64> {
        Self::split(y).0.as_slice().to_vec()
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
