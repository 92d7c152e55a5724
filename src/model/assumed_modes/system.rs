//! The assumed-modes formulation's drives: the prescribed drive (joint angles follow the
//! profile, only the elastic rows are integrated, torques follow from the joint rows) and the
//! full forward dynamics under a PD-plus-feed-forward or an open-loop bang-bang torque.

use std::cell::Cell;

use nalgebra::{SMatrix, SVector};

use super::super::drive::{prescribed_accel, solve_spd, ArmSystem, Observation, TorqueLaw};
use super::super::integrals::ModalArm;
use super::super::integrators::OdeSystem;
use super::super::integrators::StateLayout;
use super::super::profile::{JointMotion, Piece, Profile, Segment};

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
