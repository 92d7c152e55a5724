//! The prescribed drive, written once for every formulation: the joint angles follow the
//! profile, only the elastic rows are integrated, and the joint torques follow from the joint
//! rows.

use nalgebra::{SMatrix, SVector};

use super::super::contact::{Gap, Wall};
use super::super::formulation::ArmFormulation;
use super::super::gravity::{rest, straight};
use super::super::integrators::{OdeSystem, StateLayout};
use super::super::profile::{JointMotion, Piece, Profile, Segment};
use super::{prescribed_accel, solve_spd, ArmSystem, Deviation, Observation, Observed};

/// Prescribed drive of the formulation `A`, state y = [q_f (NF), q_f' (NF), ve].
pub struct PrescribedArm<
    'a,
    A: ArmFormulation<NQ>,
    const NQ: usize,
    const NF: usize,
    const S: usize,
> {
    arm: &'a A,
    profile: Profile,
    piece: Piece,
    /// The latest step end's observation and the largest tail seen.
    observed: Observed<S>,
}

/// Everything one evaluation of the prescribed-drive dynamics yields.
struct Evaluation<const NQ: usize, const NF: usize> {
    motion: JointMotion,
    mass: SMatrix<f64, NQ, NQ>,
    velocity_forces: SVector<f64, NQ>,
    /// The joint rows of the link forces: the weight's torques (zero in a horizontal plane).
    joint_weight: [f64; 2],
    /// q_f'' from the elastic rows.
    elastic_accel: SVector<f64, NF>,
    /// d, m.
    deviation: Deviation,
    /// Discretisation tail; only for the states the outputs come from (`with_tail`), 0 otherwise.
    tail: f64,
    /// The wall's normal force, N; only `with_tail`.
    contact_force: f64,
}

impl<'a, A: ArmFormulation<NQ>, const NQ: usize, const NF: usize, const S: usize>
    PrescribedArm<'a, A, NQ, NF, S>
{
    pub fn new(arm: &'a A, profile: Profile) -> Self {
        const { assert!(NF + 2 == NQ && S == 2 * NF + 1) };
        PrescribedArm {
            arm,
            profile,
            piece: Piece::Accelerate,
            observed: Observed::new(),
        }
    }

    /// Largest discretisation tail over the states the outputs were taken from (accepted steps).
    pub fn worst_tail(&self) -> f64 {
        self.observed.worst_tail()
    }

    /// Q and Q' at (t, y): the joint rows from the profile's motion, the elastic rows from y.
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

    /// Q at (t, y).
    #[inline]
    fn coordinates_at(&self, t: f64, y: &SVector<f64, S>) -> SVector<f64, NQ> {
        Self::generalised(&self.profile.eval(t, self.piece), y).0
    }

    /// Solves the elastic rows M_ff q_f'' = -(M_fr theta'' + h_f + K q_f + D q_f') at (t, y);
    /// the tail `with_tail` (step ends and output samples, not the integrator's inner stages).
    #[inline]
    fn evaluate(&self, t: f64, y: &SVector<f64, S>, with_tail: bool) -> Evaluation<NQ, NF> {
        let motion = self.profile.eval(t, self.piece);
        let (q, qd) = Self::generalised(&motion, y);
        let cfg = self.arm.configuration(&q);
        let (mass, velocity_forces) = self.arm.mass_and_velocity_forces(&cfg, &qd);
        let elastic = self.arm.link_forces(&cfg, &q, &qd);
        let mut rhs = SVector::<f64, NF>::zeros();
        for j in 0..NF {
            rhs[j] = -(mass[(2 + j, 0)] * motion.accel[0]
                + mass[(2 + j, 1)] * motion.accel[1]
                + velocity_forces[2 + j]
                + elastic[2 + j]);
        }
        let m_ff: SMatrix<f64, NF, NF> = mass.fixed_view::<NF, NF>(2, 2).into_owned();
        let deviation = Self::deviation(self.arm, &cfg, &motion);
        Evaluation {
            elastic_accel: solve_spd(&m_ff, &rhs),
            deviation,
            tail: if with_tail { self.arm.tail(&cfg) } else { 0.0 },
            contact_force: if with_tail {
                self.arm.contact(&cfg, &q, &qd).map_or(0.0, |c| c.normal)
            } else {
                0.0
            },
            joint_weight: [elastic[0], elastic[1]],
            motion,
            mass,
            velocity_forces,
        }
    }

    /// d at a configuration of the profile's `motion`.
    #[inline]
    fn deviation(arm: &A, cfg: &A::Configuration, motion: &JointMotion) -> Deviation {
        Deviation {
            link1_frame: arm.link1_frame_deflection(cfg),
            link1_angle: motion.angle[0],
            pose: motion.angle,
        }
    }

    /// Joint torques from the joint rows, tau = M_rr theta'' + M_rf q_f'' + h_r + dV/dtheta -
    /// (J^T F)_r, the root stresses they imply, |d|^2 and the wall's force.
    #[inline]
    fn observation(&self, e: &Evaluation<NQ, NF>) -> Observation {
        let accel: SVector<f64, NQ> = prescribed_accel(e.motion.accel, &e.elastic_accel);
        let torque = std::array::from_fn(|r| {
            e.velocity_forces[r]
                + e.joint_weight[r]
                + (0..NQ).map(|k| e.mass[(r, k)] * accel[k]).sum::<f64>()
        });
        Observation {
            torque,
            root_stress: self.arm.root_stress(torque, &accel),
            deviation: e.deviation,
            contact_force: e.contact_force,
        }
    }

    #[inline]
    fn write(e: &Evaluation<NQ, NF>, y: &SVector<f64, S>, dy: &mut SVector<f64, S>) {
        for j in 0..NF {
            dy[j] = y[NF + j];
            dy[NF + j] = e.elastic_accel[j];
        }
        dy[2 * NF] = e.deviation.squared();
    }
}

impl<A: ArmFormulation<NQ>, const NQ: usize, const NF: usize, const S: usize> OdeSystem<S>
    for PrescribedArm<'_, A, NQ, NF, S>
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

impl<A: ArmFormulation<NQ>, const NQ: usize, const NF: usize, const S: usize> ArmSystem<S>
    for PrescribedArm<'_, A, NQ, NF, S>
{
    const VE: usize = 2 * NF;
    const LAYOUT: &'static StateLayout = &[(0, NF, NF)];

    fn set_segment(&mut self, segment: &Segment) {
        self.piece = segment.piece;
    }

    #[inline]
    fn deflection(&self, t: f64, y: &SVector<f64, S>) -> [f64; 2] {
        self.arm.deflection(&self.coordinates_at(t, y))
    }

    #[inline]
    fn deflection_squared(&self, t: f64, y: &SVector<f64, S>) -> f64 {
        let cfg = self.arm.configuration(&self.coordinates_at(t, y));
        self.arm.deflection_squared(&cfg)
    }

    fn observe_deviation(&self, t: f64, y: &SVector<f64, S>) -> Deviation {
        let motion = self.profile.eval(t, self.piece);
        let cfg = self.arm.configuration(&Self::generalised(&motion, y).0);
        self.observed.track(self.arm.tail(&cfg));
        Self::deviation(self.arm, &cfg, &motion)
    }

    fn observe(&self, t: f64, y: &SVector<f64, S>) -> Observation {
        // Called for the states the outputs come from (accepted steps, their interior samples,
        // segment starts): the tail is tracked here.
        self.observed.observe(t, y, || {
            let e = self.evaluate(t, y, true);
            (self.observation(&e), e.tail)
        })
    }

    fn coordinates(&self, t: f64, y: &SVector<f64, S>) -> Vec<f64> {
        self.coordinates_at(t, y).as_slice().to_vec()
    }

    fn wall(&self) -> Option<&Wall> {
        self.arm.wall()
    }

    fn set_in_contact(&self, in_contact: bool) {
        self.observed.set_in_contact(self.arm.wall(), in_contact);
    }

    #[inline]
    fn wall_gap(&self, t: f64, y: &SVector<f64, S>) -> Gap {
        let (q, qd) = Self::generalised(&self.profile.eval(t, self.piece), y);
        self.arm.wall_gap(&self.arm.configuration(&q), &q, &qd)
    }

    fn at_rest(&self, y: &SVector<f64, S>) -> Option<SVector<f64, S>> {
        let q = rest(self.arm, &self.coordinates_at(0.0, y), [None; 2])?;
        let mut y = *y;
        y.fixed_rows_mut::<NF>(0).copy_from(&q.fixed_rows::<NF>(2));
        Some(y)
    }

    fn rest_deflection(&self, pose: [f64; 2]) -> Option<[f64; 2]> {
        Some(
            self.arm
                .deflection(&rest(self.arm, &straight(pose), [None; 2])?),
        )
    }
}
