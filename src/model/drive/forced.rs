//! The full forward dynamics, written once for every formulation: M(Q) Q'' = tau - h - K Q - D Q'
//! under a [`TorqueLaw`] (PD with the formulation's rigid inverse-dynamics feed-forward, or the
//! open-loop bang-bang torque).

use nalgebra::SVector;

use super::super::contact::{Gap, Wall};
use super::super::formulation::ArmFormulation;
use super::super::gravity::{rest, straight};
use super::super::integrators::{OdeSystem, StateLayout};
use super::super::profile::{Piece, Profile, Segment};
use super::{solve_spd, ArmSystem, Deviation, Observation, Observed, TorqueLaw};

/// Full forward dynamics of the formulation `A`, state y = [Q (NQ), Q' (NQ), ve, dissipated
/// energy].
pub struct ForcedArm<'a, A: ArmFormulation<NQ>, const NQ: usize, const S: usize> {
    arm: &'a A,
    profile: Profile,
    law: TorqueLaw,
    piece: Piece,
    /// Bang-bang sign on the current segment (+1, -1 or 0).
    bang_sign: f64,
    /// The latest step end's observation and the largest tail seen.
    observed: Observed<S>,
}

/// Everything one evaluation of the full dynamics yields.
struct Evaluation<const NQ: usize> {
    accel: SVector<f64, NQ>,
    torque: [f64; 2],
    deviation: Deviation,
    damping_power: f64,
    /// Discretisation tail; only `with_tail`, 0 otherwise.
    tail: f64,
    /// The wall's normal force, N; only `with_tail`.
    contact_force: f64,
}

impl<'a, A: ArmFormulation<NQ>, const NQ: usize, const S: usize> ForcedArm<'a, A, NQ, S> {
    pub fn new(arm: &'a A, profile: Profile, law: TorqueLaw) -> Self {
        const { assert!(S == 2 * NQ + 2) };
        ForcedArm {
            arm,
            profile,
            law,
            piece: Piece::Accelerate,
            bang_sign: 1.0,
            observed: Observed::new(),
        }
    }

    /// Largest discretisation tail over the states the outputs were taken from (accepted steps).
    pub fn worst_tail(&self) -> f64 {
        self.observed.worst_tail()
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
        self.law.torque(
            self.bang_sign,
            &self.profile,
            self.piece,
            t,
            [q[0], q[1]],
            [qd[0], qd[1]],
            |reference| self.arm.rigid_torque(reference),
        )
    }

    /// M(Q) Q'' = tau - h - K Q - D Q' at (t, y); the tail `with_tail`.
    #[inline]
    fn evaluate(&self, t: f64, y: &SVector<f64, S>, with_tail: bool) -> Evaluation<NQ> {
        let (q, qd) = Self::split(y);
        let cfg = self.arm.configuration(&q);
        let (m, h) = self.arm.mass_and_velocity_forces(&cfg, &qd);
        let mut force = -(h + self.arm.link_forces(&cfg, &q, &qd));
        let torque = self.applied_torque(t, &q, &qd);
        force[0] += torque[0];
        force[1] += torque[1];
        let deviation = Self::deviation(self.arm, &cfg, &q);
        Evaluation {
            accel: solve_spd(&m, &force),
            torque,
            deviation,
            damping_power: self.arm.dissipated_power(&cfg, &q, &qd),
            tail: if with_tail { self.arm.tail(&cfg) } else { 0.0 },
            contact_force: if with_tail {
                self.arm.contact(&cfg, &q, &qd).map_or(0.0, |c| c.normal)
            } else {
                0.0
            },
        }
    }

    /// d at a configuration of Q.
    #[inline]
    fn deviation(arm: &A, cfg: &A::Configuration, q: &SVector<f64, NQ>) -> Deviation {
        Deviation {
            link1_frame: arm.link1_frame_deflection(cfg),
            link1_angle: q[0],
            pose: [q[0], q[1]],
        }
    }

    #[inline]
    fn write(e: &Evaluation<NQ>, y: &SVector<f64, S>, dy: &mut SVector<f64, S>) {
        for j in 0..NQ {
            dy[j] = y[NQ + j];
            dy[NQ + j] = e.accel[j];
        }
        dy[2 * NQ] = e.deviation.squared();
        dy[2 * NQ + 1] = e.damping_power;
    }

    #[inline]
    fn observation(&self, e: &Evaluation<NQ>) -> Observation {
        Observation {
            torque: e.torque,
            root_stress: self.arm.root_stress(e.torque, &e.accel),
            deviation: e.deviation,
            contact_force: e.contact_force,
        }
    }
}

impl<A: ArmFormulation<NQ>, const NQ: usize, const S: usize> OdeSystem<S>
    for ForcedArm<'_, A, NQ, S>
{
    #[inline]
    fn rhs(&self, t: f64, y: &SVector<f64, S>, dy: &mut SVector<f64, S>) {
        Self::write(&self.evaluate(t, y, false), y, dy);
    }

    #[inline]
    fn rhs_at_step_end(&self, t: f64, y: &SVector<f64, S>, dy: &mut SVector<f64, S>) {
        let e = self.evaluate(t, y, true);
        Self::write(&e, y, dy);
        self.observed.remember(t, y, self.observation(&e), e.tail);
    }
}

impl<A: ArmFormulation<NQ>, const NQ: usize, const S: usize> ArmSystem<S>
    for ForcedArm<'_, A, NQ, S>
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
        let cfg = self.arm.configuration(&Self::split(y).0);
        self.arm.deflection_squared(&cfg)
    }

    fn observe_deviation(&self, _t: f64, y: &SVector<f64, S>) -> Deviation {
        let q = Self::split(y).0;
        let cfg = self.arm.configuration(&q);
        self.observed.track(self.arm.tail(&cfg));
        Self::deviation(self.arm, &cfg, &q)
    }

    fn observe(&self, t: f64, y: &SVector<f64, S>) -> Observation {
        // Called for the states the outputs come from: the tail is tracked here.
        self.observed.observe(t, y, || {
            let e = self.evaluate(t, y, true);
            (self.observation(&e), e.tail)
        })
    }

    fn coordinates(&self, _t: f64, y: &SVector<f64, S>) -> Vec<f64> {
        Self::split(y).0.as_slice().to_vec()
    }

    fn wall(&self) -> Option<&Wall> {
        self.arm.wall()
    }

    fn set_in_contact(&self, in_contact: bool) {
        self.observed.set_in_contact(self.arm.wall(), in_contact);
    }

    #[inline]
    fn wall_gap(&self, _t: f64, y: &SVector<f64, S>) -> Gap {
        let (q, qd) = Self::split(y);
        self.arm.wall_gap(&self.arm.configuration(&q), &q, &qd)
    }

    fn at_rest(&self, y: &SVector<f64, S>) -> Option<SVector<f64, S>> {
        let q = rest(self.arm, &Self::split(y).0, [None; 2])?;
        let mut y = *y;
        y.fixed_rows_mut::<NQ>(0).copy_from(&q);
        Some(y)
    }

    fn rest_deflection(&self, pose: [f64; 2]) -> Option<[f64; 2]> {
        Some(
            self.arm
                .deflection(&rest(self.arm, &straight(pose), [None; 2])?),
        )
    }
}
