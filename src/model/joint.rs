//! Elastic joints (Spong 1987, as in Filipovic's elastic links-and-joints models): a gear that
//! twists. Per joint i: the motor rotor (angle theta_m,i, measured like the joint angle theta_i,
//! rad; inertia J_m,i reflected to the link side, kg m^2) drives the link through a torsional
//! spring k_i (N m/rad) and damper c_i (N m s/rad):
//! ```text
//! tau_s,i = k_i (theta_m,i - theta_i) + c_i (theta_m,i' - theta_i')       (acts on the link row)
//! J_m,i theta_m,i'' = tau_m,i - tau_s,i                                  (the motor)
//! M(Q) Q'' + h + K Q + D Q' = [tau_s,1, tau_s,2, 0, ..., 0]
//! ```
//! Spong's simplifying assumption: the rotor's kinetic energy is that of its own spin,
//! 1/2 J_m theta_m'^2 (the gyroscopic coupling with the carrier is neglected, as it is for a
//! high-ratio gear), so the system stays Lagrangian with energy
//! E = 1/2 Q'^T M Q' + 1/2 Q^T K Q + sum_i (1/2 J_m,i theta_m,i'^2 + 1/2 k_i (theta_m,i - theta_i)^2)
//! and dE/dt = -Q'^T D Q' - sum_i c_i (theta_m,i' - theta_i')^2 + sum_i tau_m,i theta_m,i'.
//!
//! Drives: `prescribed` prescribes the motor angle (an ideal servo on the motor side; the link
//! follows through the spring; the motor torque is J_m theta_ref'' + tau_s); `pd` closes the loop
//! on the motor angle and rate, tau_m = tau_rigid(ref) + J_m theta_ref'' + kp (theta_ref -
//! theta_m) + kd (theta_ref' - theta_m'), tau_rigid the rigid-arm inverse dynamics of the
//! formulation (as for rigid joints); `torque` applies the bang-bang motor torque. A joint without
//! a stiffness stays rigid as before: prescribed (its link angle follows the profile), or driven
//! by the torque law directly.
//!
//! End-effector deviation: with elastic joints d = p_ee - p_rigid(theta_m), from the rigid arm
//! at the motor angles (where the servos put the arm), so ve, md and residual carry the gears'
//! twist as well as the links' bending; with rigid joints theta_m = theta, the definition as
//! before.
//!
//! Both formulations take the joints through [`ArmFormulation`], the one interface the joint system
//! [`JointedArm`] needs from an arm (mass matrix, velocity forces, link forces, deflection).
//! State y = [Q (NQ), Q' (NQ), theta_m (2), theta_m' (2), ve, dissipated energy]; entries a drive
//! does not integrate (a prescribed link angle, a prescribed or absent motor) stay constant (zero
//! derivative) and are read from the profile instead.

use nalgebra::SVector;

use super::contact::{Gap, Wall};
use super::drive::{solve_spd, ArmSystem, Deviation, Observation, Observed, TorqueLaw};
use super::formulation::ArmFormulation;
use super::gravity::{rest, straight};
use super::integrators::OdeSystem;
use super::integrators::StateLayout;
use super::params::{ArmParams, DriveKind};
use super::profile::{JointMotion, Piece, Profile, Segment};

/// Index of the first motor angle in the jointed state (after Q and Q').
pub const fn motor_offset(nq: usize) -> usize {
    2 * nq
}

/// Length of the jointed state for NQ coordinates: Q, Q', 2 motor angles, 2 motor rates, ve and
/// the dissipated energy.
pub const fn state_len(nq: usize) -> usize {
    2 * nq + 6
}

/// The per-run gear constants (SI), rigid joints with zeros.
#[derive(Clone, Copy, Debug)]
struct Gears {
    elastic: [bool; 2],
    stiffness: [f64; 2],
    damping: [f64; 2],
    motor_inertia: [f64; 2],
    /// L1, L2, m.
    length: [f64; 2],
}

/// Everything one evaluation yields.
struct Evaluation<const NQ: usize> {
    accel: SVector<f64, NQ>,
    motor_accel: [f64; 2],
    /// Motor torque at an elastic joint, joint torque at a rigid one, N m.
    torque: [f64; 2],
    /// Bending stress at each link's root, Pa (from the torques on the links' side).
    root_stress: [f64; 2],
    deviation: Deviation,
    dissipation: f64,
    tail: f64,
    /// The wall's normal force, N; only `with_tail`.
    contact_force: f64,
}

/// The drive side of one evaluation: what the solve needs besides the arm's matrices.
struct Drive<const NQ: usize> {
    reference: JointMotion,
    q: SVector<f64, NQ>,
    qd: SVector<f64, NQ>,
    motor: [f64; 2],
    motor_rate: [f64; 2],
    /// tau_s per joint, N m (0 at a rigid joint).
    spring: [f64; 2],
    /// The torque law's output, N m (0 under the prescribed drive).
    law_torque: [f64; 2],
}

/// The arm with elastic joints under any drive, for either formulation (`A`).
pub struct JointedArm<'a, A: ArmFormulation<NQ>, const NQ: usize, const S: usize> {
    arm: &'a A,
    profile: Profile,
    law: TorqueLaw,
    prescribed: bool,
    gears: Gears,
    piece: Piece,
    bang_sign: f64,
    /// The latest step end's observation and the largest tail seen.
    observed: Observed<S>,
}

impl<'a, A: ArmFormulation<NQ>, const NQ: usize, const S: usize> JointedArm<'a, A, NQ, S> {
    pub fn new(arm: &'a A, profile: Profile, params: &ArmParams) -> Self {
        const { assert!(S == state_len(NQ)) };
        let j = &params.joints;
        JointedArm {
            arm,
            profile,
            law: TorqueLaw::new(params),
            prescribed: params.drive == DriveKind::Prescribed,
            gears: Gears {
                elastic: [j.stiffness[0].is_some(), j.stiffness[1].is_some()],
                stiffness: j.stiffness.map(|k| k.unwrap_or(0.0)),
                damping: j.damping.map(|c| c.unwrap_or(0.0)),
                motor_inertia: j.motor_inertia.map(|m| m.unwrap_or(0.0)),
                length: [params.length1, params.length2],
            },
            piece: Piece::Accelerate,
            bang_sign: 1.0,
            observed: Observed::new(),
        }
    }

    /// Largest quadrature tail over the states the outputs were taken from.
    pub fn worst_tail(&self) -> f64 {
        self.observed.worst_tail()
    }

    /// Whether joint r's link angle is prescribed (a rigid joint under the prescribed drive).
    #[inline]
    fn link_prescribed(&self, r: usize) -> bool {
        self.prescribed && !self.gears.elastic[r]
    }

    /// Whether joint r's motor is integrated (an elastic joint under pd or torque).
    #[inline]
    fn motor_integrated(&self, r: usize) -> bool {
        !self.prescribed && self.gears.elastic[r]
    }

    /// Q, Q' and the motor angles and rates at (t, y), prescribed entries from the profile.
    #[inline]
    #[allow(clippy::type_complexity)]
    fn states(
        &self,
        reference: &JointMotion,
        y: &SVector<f64, S>,
    ) -> (SVector<f64, NQ>, SVector<f64, NQ>, [f64; 2], [f64; 2]) {
        let mut q: SVector<f64, NQ> = y.fixed_rows::<NQ>(0).into_owned();
        let mut qd: SVector<f64, NQ> = y.fixed_rows::<NQ>(NQ).into_owned();
        let mut motor = [0.0; 2];
        let mut motor_rate = [0.0; 2];
        let m0 = motor_offset(NQ);
        for r in 0..2 {
            if self.link_prescribed(r) {
                q[r] = reference.angle[r];
                qd[r] = reference.rate[r];
            }
            (motor[r], motor_rate[r]) = if !self.gears.elastic[r] {
                (q[r], qd[r])
            } else if self.prescribed {
                (reference.angle[r], reference.rate[r])
            } else {
                (y[m0 + r], y[m0 + 2 + r])
            };
        }
        (q, qd, motor, motor_rate)
    }

    /// The end-effector deviation from the commanded rigid arm, d = p_ee - p_rigid(theta_m), in
    /// link 1's root frame, m: the links' deflection plus the gears' twist carried to the tip,
    /// R(-theta1) (p_rigid(theta) - p_rigid(theta_m)), written without cancellation (half-angle
    /// forms). With rigid joints theta_m = theta and this is the rigid-joint d.
    #[inline]
    fn commanded_deviation(
        &self,
        cfg: &A::Configuration,
        q: &SVector<f64, NQ>,
        motor: [f64; 2],
    ) -> [f64; 2] {
        let d = self.arm.link1_frame_deflection(cfg);
        let [l1, l2] = self.gears.length;
        // Link 1 turned by a = theta_m1 - theta1; link 2's direction from theta2 to b.
        let a = motor[0] - q[0];
        let b = motor[0] + motor[1] - q[0];
        // sin a = 2 sin(a/2) cos(a/2): one call for both terms of the first link.
        let (s_half, c_half) = (0.5 * a).sin_cos();
        let sa = 2.0 * s_half * c_half;
        let mean = 0.5 * (q[1] + b);
        let gap = 0.5 * (q[1] - b);
        let (s_mean, c_mean) = mean.sin_cos();
        let s_gap = gap.sin();
        [
            d[0] + 2.0 * l1 * s_half * s_half - 2.0 * l2 * s_mean * s_gap,
            d[1] - l1 * sa + 2.0 * l2 * c_mean * s_gap,
        ]
    }

    #[inline]
    fn commanded_deviation_squared(
        &self,
        cfg: &A::Configuration,
        q: &SVector<f64, NQ>,
        motor: [f64; 2],
    ) -> f64 {
        let d = self.commanded_deviation(cfg, q, motor);
        d[0] * d[0] + d[1] * d[1]
    }

    /// d from the commanded rigid arm, with its frame and pose.
    #[inline]
    fn deviation(
        &self,
        cfg: &A::Configuration,
        q: &SVector<f64, NQ>,
        motor: [f64; 2],
    ) -> Deviation {
        Deviation {
            link1_frame: self.commanded_deviation(cfg, q, motor),
            link1_angle: q[0],
            pose: motor,
        }
    }

    /// Motor angle - link angle per joint, rad (0 for a rigid joint).
    #[inline]
    fn twist(&self, t: f64, y: &SVector<f64, S>) -> [f64; 2] {
        let reference = self.profile.eval(t, self.piece);
        let (q, _, motor, _) = self.states(&reference, y);
        std::array::from_fn(|r| motor[r] - q[r])
    }

    /// The drive side at (t, y): the states, the gear springs and the torque law.
    #[inline]
    fn drive(&self, t: f64, y: &SVector<f64, S>) -> Drive<NQ> {
        let reference = self.profile.eval(t, self.piece);
        let (q, qd, motor, motor_rate) = self.states(&reference, y);
        let g = &self.gears;
        let spring: [f64; 2] = std::array::from_fn(|r| {
            g.stiffness[r] * (motor[r] - q[r]) + g.damping[r] * (motor_rate[r] - qd[r])
        });
        // The law acts on the motor of an elastic joint and on the link of a rigid one; its
        // feed-forward is the rigid arm's plus the rotor's own inertia.
        let law_torque = if self.prescribed {
            [0.0; 2]
        } else {
            self.law.torque(
                self.bang_sign,
                &self.profile,
                self.piece,
                t,
                motor,
                motor_rate,
                |r| {
                    let rigid = self.arm.rigid_torque(r);
                    std::array::from_fn(|k| rigid[k] + g.motor_inertia[k] * r.accel[k])
                },
            )
        };
        Drive {
            reference,
            q,
            qd,
            motor,
            motor_rate,
            spring,
            law_torque,
        }
    }

    /// Joint r's torque where the drive alone gives it (every joint but a prescribed link,
    /// whose torque follows from the solved accelerations): the motor torque of an elastic
    /// joint, J_m theta_ref'' + tau_s under prescribed motors; the law's torque otherwise.
    #[inline]
    fn drive_torque(&self, d: &Drive<NQ>, r: usize) -> f64 {
        if self.gears.elastic[r] && self.prescribed {
            self.gears.motor_inertia[r] * d.reference.accel[r] + d.spring[r]
        } else {
            d.law_torque[r]
        }
    }

    /// One evaluation at (t, y); the quadrature tail `with_tail` (step ends and output samples,
    /// not the integrator's inner stages).
    fn evaluate(&self, t: f64, y: &SVector<f64, S>, with_tail: bool) -> Evaluation<NQ> {
        let d = self.drive(t, y);
        let (reference, q, qd) = (&d.reference, &d.q, &d.qd);
        let g = &self.gears;
        let cfg = self.arm.configuration(q);
        let (mass, velocity_forces) = self.arm.mass_and_velocity_forces(&cfg, qd);
        let passive = velocity_forces + self.arm.link_forces(&cfg, q, qd);
        let mut force = -passive;
        for r in 0..2 {
            if g.elastic[r] {
                force[r] += d.spring[r];
            } else if !self.link_prescribed(r) {
                force[r] += d.law_torque[r];
            }
        }
        // Prescribed link angles: their accelerations are known; the remaining rows are solved
        // with them moved to the right-hand side (the matrix stays symmetric positive definite).
        let mut matrix = mass;
        for r in 0..2 {
            if self.link_prescribed(r) {
                let a = reference.accel[r];
                for i in 0..NQ {
                    force[i] -= mass[(i, r)] * a;
                }
            }
        }
        for r in 0..2 {
            if self.link_prescribed(r) {
                for i in 0..NQ {
                    matrix[(i, r)] = 0.0;
                    matrix[(r, i)] = 0.0;
                }
                matrix[(r, r)] = 1.0;
                force[r] = reference.accel[r];
            }
        }
        let accel = solve_spd(&matrix, &force);
        let mut motor_accel = [0.0; 2];
        let mut torque = [0.0; 2];
        let mut dissipation = self.arm.dissipated_power(&cfg, q, qd);
        for r in 0..2 {
            if self.link_prescribed(r) {
                let row: f64 = (0..NQ).map(|k| mass[(r, k)] * accel[k]).sum();
                torque[r] = row + passive[r];
            } else {
                torque[r] = self.drive_torque(&d, r);
            }
            if g.elastic[r] {
                let slip = d.motor_rate[r] - qd[r];
                dissipation += g.damping[r] * slip * slip;
                if !self.prescribed {
                    motor_accel[r] = (d.law_torque[r] - d.spring[r]) / g.motor_inertia[r];
                }
            }
        }
        // The link side of each joint: the gear spring at an elastic joint, the joint torque at
        // a rigid one.
        let link_torque =
            std::array::from_fn(|r| if g.elastic[r] { d.spring[r] } else { torque[r] });
        let deviation = self.deviation(&cfg, q, d.motor);
        Evaluation {
            root_stress: self.arm.root_stress(link_torque, &accel),
            accel,
            motor_accel,
            torque,
            deviation,
            dissipation,
            tail: if with_tail { self.arm.tail(&cfg) } else { 0.0 },
            contact_force: if with_tail {
                self.arm.contact(&cfg, q, qd).map_or(0.0, |c| c.normal)
            } else {
                0.0
            },
        }
    }

    fn observation(e: &Evaluation<NQ>) -> Observation {
        Observation {
            torque: e.torque,
            root_stress: e.root_stress,
            deviation: e.deviation,
            contact_force: e.contact_force,
        }
    }

    #[inline]
    fn write(&self, e: &Evaluation<NQ>, y: &SVector<f64, S>, dy: &mut SVector<f64, S>) {
        for j in 0..NQ {
            dy[j] = y[NQ + j];
            dy[NQ + j] = e.accel[j];
        }
        let m0 = motor_offset(NQ);
        for r in 0..2 {
            if self.link_prescribed(r) {
                dy[r] = 0.0;
                dy[NQ + r] = 0.0;
            }
            let integrated = self.motor_integrated(r);
            dy[m0 + r] = if integrated { y[m0 + 2 + r] } else { 0.0 };
            dy[m0 + 2 + r] = if integrated { e.motor_accel[r] } else { 0.0 };
        }
        dy[m0 + 4] = e.deviation.squared();
        dy[m0 + 5] = e.dissipation;
    }
}

impl<A: ArmFormulation<NQ>, const NQ: usize, const S: usize> OdeSystem<S>
    for JointedArm<'_, A, NQ, S>
{
    #[inline]
    fn rhs(&self, t: f64, y: &SVector<f64, S>, dy: &mut SVector<f64, S>) {
        let e = self.evaluate(t, y, false);
        self.write(&e, y, dy);
    }

    #[inline]
    fn rhs_at_step_end(&self, t: f64, y: &SVector<f64, S>, dy: &mut SVector<f64, S>) {
        let e = self.evaluate(t, y, true);
        self.write(&e, y, dy);
        self.observed.remember(t, y, Self::observation(&e), e.tail);
    }
}

impl<A: ArmFormulation<NQ>, const NQ: usize, const S: usize> ArmSystem<S>
    for JointedArm<'_, A, NQ, S>
{
    const VE: usize = motor_offset(NQ) + 4;
    const LAYOUT: &'static StateLayout =
        &[(0, NQ, NQ), (motor_offset(NQ), motor_offset(NQ) + 2, 2)];
    const ELASTIC_JOINTS: bool = true;

    fn set_segment(&mut self, segment: &Segment) {
        self.piece = segment.piece;
        self.bang_sign = self.law.sign_on(segment);
    }

    #[inline]
    fn deflection(&self, t: f64, y: &SVector<f64, S>) -> [f64; 2] {
        let reference = self.profile.eval(t, self.piece);
        let (q, _, motor, _) = self.states(&reference, y);
        let d = self.commanded_deviation(&self.arm.configuration(&q), &q, motor);
        let (s1, c1) = q[0].sin_cos();
        [c1 * d[0] - s1 * d[1], s1 * d[0] + c1 * d[1]]
    }

    #[inline]
    fn deflection_squared(&self, t: f64, y: &SVector<f64, S>) -> f64 {
        let reference = self.profile.eval(t, self.piece);
        let (q, _, motor, _) = self.states(&reference, y);
        self.commanded_deviation_squared(&self.arm.configuration(&q), &q, motor)
    }

    fn observe_deviation(&self, t: f64, y: &SVector<f64, S>) -> Deviation {
        let reference = self.profile.eval(t, self.piece);
        let (q, _, motor, _) = self.states(&reference, y);
        let cfg = self.arm.configuration(&q);
        self.observed.track(self.arm.tail(&cfg));
        self.deviation(&cfg, &q, motor)
    }

    fn observe(&self, t: f64, y: &SVector<f64, S>) -> Observation {
        self.observed.observe(t, y, || {
            let e = self.evaluate(t, y, true);
            (Self::observation(&e), e.tail)
        })
    }

    fn coordinates(&self, t: f64, y: &SVector<f64, S>) -> Vec<f64> {
        let reference = self.profile.eval(t, self.piece);
        self.states(&reference, y).0.as_slice().to_vec()
    }

    #[inline]
    fn joint_deflection(&self, t: f64, y: &SVector<f64, S>) -> [f64; 2] {
        self.twist(t, y)
    }

    fn wall(&self) -> Option<&Wall> {
        self.arm.wall()
    }

    fn set_in_contact(&self, in_contact: bool) {
        self.observed.set_in_contact(self.arm.wall(), in_contact);
    }

    #[inline]
    fn wall_gap(&self, t: f64, y: &SVector<f64, S>) -> Gap {
        let reference = self.profile.eval(t, self.piece);
        let (q, qd, _, _) = self.states(&reference, y);
        self.arm.wall_gap(&self.arm.configuration(&q), &q, &qd)
    }

    fn motor_angles(&self, t: f64, y: &SVector<f64, S>) -> Option<[f64; 2]> {
        let reference = self.profile.eval(t, self.piece);
        Some(self.states(&reference, y).2)
    }

    fn at_rest(&self, y: &SVector<f64, S>) -> Option<SVector<f64, S>> {
        let reference = self.profile.eval(0.0, self.piece);
        let (q, _, motor, _) = self.states(&reference, y);
        let q = rest(self.arm, &q, self.gears.holding(motor))?;
        let mut y = *y;
        y.fixed_rows_mut::<NQ>(0).copy_from(&q);
        Some(y)
    }

    fn rest_deflection(&self, pose: [f64; 2]) -> Option<[f64; 2]> {
        let q = rest(self.arm, &straight(pose), self.gears.holding(pose))?;
        let d = self.commanded_deviation(&self.arm.configuration(&q), &q, pose);
        let (s1, c1) = q[0].sin_cos();
        Some([c1 * d[0] - s1 * d[1], s1 * d[0] + c1 * d[1]])
    }
}

impl Gears {
    /// What holds each link at rest ([`rest`]): an elastic joint's spring (stiffness, motor
    /// angle `motor`), or None where the joint is rigid (the link angle is held).
    fn holding(&self, motor: [f64; 2]) -> [Option<(f64, f64)>; 2] {
        std::array::from_fn(|r| self.elastic[r].then_some((self.stiffness[r], motor[r])))
    }
}
