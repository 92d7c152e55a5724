//! The drive systems of the geometrically exact arm, behind the same [`ArmSystem`] interface as
//! the assumed-modes ones (`model::drive`): the prescribed drive (only the elastic rows are
//! integrated, torques from the joint rows) and the full forward dynamics under a [`TorqueLaw`]
//! (PD with rigid inverse-dynamics feed-forward, or open-loop bang-bang). States and their
//! layout are the assumed-modes drives' own, so tolerances, outputs and `integrate_forced` are
//! shared.

use std::cell::Cell;

use nalgebra::{SMatrix, SVector};

use super::super::drive::{prescribed_accel, solve_spd, ArmSystem, Observation, TorqueLaw};
use super::super::integrators::OdeSystem;
use super::super::integrators::StateLayout;
use super::super::profile::{JointMotion, Piece, Profile, Segment};
use super::assembly::ExactArm;

/// Prescribed drive, state y = [q_f (NF), q_f' (NF), ve].
pub struct ExactPrescribed<
    'a,
    const N: usize,
    const NQ: usize,
    const NF: usize,
    const K: usize,
    const S: usize,
> {
    arm: &'a ExactArm<N, NQ, K>,
    profile: Profile,
    piece: Piece,
    /// By-products of the latest step-end stage (`rhs_at_step_end`).
    latest: Cell<StepEnd<S>>,
    /// Largest quadrature tail ([`ExactArm::resolution`]) over the accepted states seen.
    worst_tail: Cell<f64>,
}

/// What the step-end stage leaves for the observer: an accepted step's outputs at its end point
/// need no second evaluation.
#[derive(Clone, Copy)]
struct StepEnd<const S: usize> {
    t: f64,
    y: SVector<f64, S>,
    observation: Observation,
    tail: f64,
}

impl<const S: usize> StepEnd<S> {
    fn none() -> Self {
        StepEnd {
            t: f64::NAN,
            y: SVector::zeros(),
            observation: Observation::default(),
            tail: 0.0,
        }
    }
}

/// Everything one evaluation of the prescribed-drive dynamics yields.
struct Evaluation<const NQ: usize, const NF: usize> {
    motion: JointMotion,
    mass: SMatrix<f64, NQ, NQ>,
    velocity_forces: SVector<f64, NQ>,
    elastic_accel: SVector<f64, NF>,
    deflection_squared: f64,
    /// Quadrature tail; only for the states the outputs come from (`with_tail`), 0 otherwise.
    tail: f64,
}

impl<'a, const N: usize, const NQ: usize, const NF: usize, const K: usize, const S: usize>
    ExactPrescribed<'a, N, NQ, NF, K, S>
{
    pub fn new(arm: &'a ExactArm<N, NQ, K>, profile: Profile) -> Self {
        const { assert!(NQ == 2 + 2 * N && NF == 2 * N && S == 2 * NF + 1) };
        ExactPrescribed {
            arm,
            profile,
            piece: Piece::Accelerate,
            latest: Cell::new(StepEnd::none()),
            worst_tail: Cell::new(0.0),
        }
    }

    /// Largest quadrature tail over the states the outputs were taken from (accepted steps).
    pub fn worst_tail(&self) -> f64 {
        self.worst_tail.get()
    }

    #[inline]
    fn generalised(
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

    /// Solves M_ff q_f'' = -(M_fr theta'' + h_f + K q_f + D q_f') at (t, y); the quadrature
    /// tail `with_tail` (step ends and output samples, not the integrator's inner stages).
    #[inline]
    fn evaluate(&self, t: f64, y: &SVector<f64, S>, with_tail: bool) -> Evaluation<NQ, NF> {
        let motion = self.profile.eval(t, self.piece);
        let (q, qd) = Self::generalised(&motion, y);
        let cfg = self.arm.configuration(&q);
        let (mass, velocity_forces) = self.arm.mass_and_velocity_forces(&cfg, &qd);
        let elastic = self.arm.design.elastic_forces(&q, &qd);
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
            deflection_squared: self.arm.deflection_squared(&cfg),
            tail: if with_tail {
                self.arm.resolution(&cfg)
            } else {
                0.0
            },
            motion,
            mass,
            velocity_forces,
        }
    }

    /// tau = M_rr theta'' + M_rf q_f'' + h_r, the root stresses it implies and |d|^2.
    #[inline]
    fn observation(&self, e: &Evaluation<NQ, NF>) -> Observation {
        let accel: SVector<f64, NQ> = prescribed_accel(e.motion.accel, &e.elastic_accel);
        let torque = std::array::from_fn(|r| {
            e.velocity_forces[r] + (0..NQ).map(|k| e.mass[(r, k)] * accel[k]).sum::<f64>()
        });
        Observation {
            torque,
            root_stress: self.arm.design.root_stress(torque, &accel),
            deflection_squared: e.deflection_squared,
        }
    }

    #[inline]
    fn write(e: &Evaluation<NQ, NF>, y: &SVector<f64, S>, dy: &mut SVector<f64, S>) {
        for j in 0..NF {
            dy[j] = y[NF + j];
            dy[NF + j] = e.elastic_accel[j];
        }
        dy[2 * NF] = e.deflection_squared;
    }
}

impl<const N: usize, const NQ: usize, const NF: usize, const K: usize, const S: usize> OdeSystem<S>
    for ExactPrescribed<'_, N, NQ, NF, K, S>
{
    #[inline]
    fn rhs(&self, t: f64, y: &SVector<f64, S>, dy: &mut SVector<f64, S>) {
        Self::write(&self.evaluate(t, y, false), y, dy);
    }

    #[inline]
    fn rhs_at_step_end(&self, t: f64, y: &SVector<f64, S>, dy: &mut SVector<f64, S>) {
        let e = self.evaluate(t, y, true);
        Self::write(&e, y, dy);
        self.latest.set(StepEnd {
            t,
            y: *y,
            observation: self.observation(&e),
            tail: e.tail,
        });
    }
}

impl<const N: usize, const NQ: usize, const NF: usize, const K: usize, const S: usize> ArmSystem<S>
    for ExactPrescribed<'_, N, NQ, NF, K, S>
{
    const VE: usize = 2 * NF;
    const LAYOUT: &'static StateLayout = &[(0, NF, NF)];

    fn set_segment(&mut self, segment: &Segment) {
        self.piece = segment.piece;
    }

    #[inline]
    fn deflection(&self, t: f64, y: &SVector<f64, S>) -> [f64; 2] {
        let motion = self.profile.eval(t, self.piece);
        self.arm.deflection(&Self::generalised(&motion, y).0)
    }

    #[inline]
    fn deflection_squared(&self, t: f64, y: &SVector<f64, S>) -> f64 {
        let motion = self.profile.eval(t, self.piece);
        let q = Self::generalised(&motion, y).0;
        self.arm.deflection_squared(&self.arm.configuration(&q))
    }

    fn observe_deflection_squared(&self, t: f64, y: &SVector<f64, S>) -> f64 {
        let motion = self.profile.eval(t, self.piece);
        let cfg = self.arm.configuration(&Self::generalised(&motion, y).0);
        self.worst_tail
            .set(self.worst_tail.get().max(self.arm.resolution(&cfg)));
        self.arm.deflection_squared(&cfg)
    }

    fn observe(&self, t: f64, y: &SVector<f64, S>) -> Observation {
        // Called for the states the outputs come from (accepted steps, their interior samples,
        // segment starts): the quadrature tail is tracked here.
        let latest = self.latest.get();
        if latest.t == t && latest.y == *y {
            self.worst_tail.set(self.worst_tail.get().max(latest.tail));
            return latest.observation;
        }
        let e = self.evaluate(t, y, true);
        self.worst_tail.set(self.worst_tail.get().max(e.tail));
        self.observation(&e)
    }

    fn coordinates(&self, t: f64, y: &SVector<f64, S>) -> Vec<f64> {
        let motion = self.profile.eval(t, self.piece);
        Self::generalised(&motion, y).0.as_slice().to_vec()
    }
}

/// Full forward dynamics, state y = [Q (NQ), Q' (NQ), ve, dissipated energy].
pub struct ExactForced<'a, const N: usize, const NQ: usize, const K: usize, const S: usize> {
    arm: &'a ExactArm<N, NQ, K>,
    profile: Profile,
    law: TorqueLaw,
    piece: Piece,
    bang_sign: f64,
    /// Largest quadrature tail ([`ExactArm::resolution`]) over the accepted states seen.
    worst_tail: Cell<f64>,
    /// By-products of the latest step-end stage (`rhs_at_step_end`).
    latest: Cell<StepEnd<S>>,
}

/// Everything one evaluation of the full dynamics yields.
struct ForcedEvaluation<const NQ: usize> {
    accel: SVector<f64, NQ>,
    torque: [f64; 2],
    deflection_squared: f64,
    damping_power: f64,
    /// Quadrature tail; only `with_tail`, 0 otherwise.
    tail: f64,
}

impl<'a, const N: usize, const NQ: usize, const K: usize, const S: usize>
    ExactForced<'a, N, NQ, K, S>
{
    pub fn new(arm: &'a ExactArm<N, NQ, K>, profile: Profile, law: TorqueLaw) -> Self {
        const { assert!(NQ == 2 + 2 * N && S == 2 * NQ + 2) };
        ExactForced {
            arm,
            profile,
            law,
            piece: Piece::Accelerate,
            bang_sign: 1.0,
            worst_tail: Cell::new(0.0),
            latest: Cell::new(StepEnd::none()),
        }
    }

    /// Largest quadrature tail over the states the outputs were taken from (accepted steps).
    pub fn worst_tail(&self) -> f64 {
        self.worst_tail.get()
    }

    #[inline]
    fn split(y: &SVector<f64, S>) -> (SVector<f64, NQ>, SVector<f64, NQ>) {
        (
            y.fixed_rows::<NQ>(0).into_owned(),
            y.fixed_rows::<NQ>(NQ).into_owned(),
        )
    }

    #[inline]
    fn applied_torque(&self, t: f64, q: &SVector<f64, NQ>, qd: &SVector<f64, NQ>) -> [f64; 2] {
        self.law.torque(
            self.bang_sign,
            &self.profile,
            self.piece,
            t,
            [q[0], q[1]],
            [qd[0], qd[1]],
            |reference| {
                self.arm
                    .rigid_torque(reference.angle, reference.rate, reference.accel)
            },
        )
    }
}

impl<const N: usize, const NQ: usize, const K: usize, const S: usize> ExactForced<'_, N, NQ, K, S> {
    /// M(Q) Q'' = tau - h - K Q - D Q' at (t, y); the quadrature tail `with_tail`.
    #[inline]
    fn evaluate(&self, t: f64, y: &SVector<f64, S>, with_tail: bool) -> ForcedEvaluation<NQ> {
        let (q, qd) = Self::split(y);
        let cfg = self.arm.configuration(&q);
        let (m, h) = self.arm.mass_and_velocity_forces(&cfg, &qd);
        let mut force = -(h + self.arm.design.elastic_forces(&q, &qd));
        let torque = self.applied_torque(t, &q, &qd);
        force[0] += torque[0];
        force[1] += torque[1];
        ForcedEvaluation {
            accel: solve_spd(&m, &force),
            torque,
            deflection_squared: self.arm.deflection_squared(&cfg),
            damping_power: self.arm.design.damping_power(&qd),
            tail: if with_tail {
                self.arm.resolution(&cfg)
            } else {
                0.0
            },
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
            root_stress: self.arm.design.root_stress(e.torque, &e.accel),
            deflection_squared: e.deflection_squared,
        }
    }
}

impl<const N: usize, const NQ: usize, const K: usize, const S: usize> OdeSystem<S>
    for ExactForced<'_, N, NQ, K, S>
{
    #[inline]
    fn rhs(&self, t: f64, y: &SVector<f64, S>, dy: &mut SVector<f64, S>) {
        Self::write(&self.evaluate(t, y, false), y, dy);
    }

    #[inline]
    fn rhs_at_step_end(&self, t: f64, y: &SVector<f64, S>, dy: &mut SVector<f64, S>) {
        let e = self.evaluate(t, y, true);
        Self::write(&e, y, dy);
        self.latest.set(StepEnd {
            t,
            y: *y,
            observation: self.observation(&e),
            tail: e.tail,
        });
    }
}

impl<const N: usize, const NQ: usize, const K: usize, const S: usize> ArmSystem<S>
    for ExactForced<'_, N, NQ, K, S>
{
    const VE: usize = 2 * NQ;
    const LAYOUT: &'static StateLayout = &[(0, NQ, NQ)];

    fn set_segment(&mut self, segment: &Segment) {
        self.piece = segment.piece;
        self.bang_sign = self.law.sign_on(segment);
    }

    #[inline]
    fn deflection(&self, _t: f64, y: &SVector<f64, S>) -> [f64; 2] {
        self.arm.deflection(&Self::split(y).0)
    }

    #[inline]
    fn deflection_squared(&self, _t: f64, y: &SVector<f64, S>) -> f64 {
        let q: SVector<f64, NQ> = y.fixed_rows::<NQ>(0).into_owned();
        self.arm.deflection_squared(&self.arm.configuration(&q))
    }

    fn observe_deflection_squared(&self, _t: f64, y: &SVector<f64, S>) -> f64 {
        let cfg = self.arm.configuration(&Self::split(y).0);
        self.worst_tail
            .set(self.worst_tail.get().max(self.arm.resolution(&cfg)));
        self.arm.deflection_squared(&cfg)
    }

    fn observe(&self, t: f64, y: &SVector<f64, S>) -> Observation {
        // Called for the states the outputs come from: the quadrature tail is tracked here.
        let latest = self.latest.get();
        if latest.t == t && latest.y == *y {
            self.worst_tail.set(self.worst_tail.get().max(latest.tail));
            return latest.observation;
        }
        let e = self.evaluate(t, y, true);
        self.worst_tail.set(self.worst_tail.get().max(e.tail));
        self.observation(&e)
    }

    fn coordinates(&self, _t: f64, y: &SVector<f64, S>) -> Vec<f64> {
        Self::split(y).0.as_slice().to_vec()
    }
}
