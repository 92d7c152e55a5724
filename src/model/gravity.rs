//! The arm in a vertical plane (`gravity`, m/s^2, along -y of the base frame; 0, the default, is
//! the horizontal plane of the source paper).
//!
//! # Model
//! Every mass of the arm (the links' m dx, motor 2 at joint 2, the payload at the tip) has the
//! potential g m y, y its height in the base frame; the rotors sit on their joints' axes and
//! carry no moment of their weight. Its gradient dV/dQ joins the links' restoring forces in
//! [`ArmFormulation::link_forces`], so every drive, the elastic joints and both formulations
//! take it through the one interface: `assumed_modes` with its linear kinematics
//! ([`super::assumed_modes::gravity`]), `geometrically_exact` exactly, V = g sum_l gamma_l
//! sin psi_l over its nodes (gamma_l the first moment of the masses beyond node l,
//! [`super::geometrically_exact::ExactArm`]). The root stresses need nothing more: the moment a
//! joint passes into its link is still the torque less the rotor's inertia (the rotor's weight
//! acts on the axis), and the torques of the prescribed drive come from the joint rows, which
//! now hold the weight. The PD feed-forward is the rigid arm's inverse dynamics with its weight
//! ([`rigid_weight_torque`]).
//!
//! # The start at rest
//! A run starts from the static equilibrium of the start pose ([`rest`]): the elastic coordinates
//! (and, at an elastic joint, the link angle behind its gear) at rest under the weight, the joint
//! angles (the motor angles at elastic joints) held at `theta_start`. So an arm held still stays
//! still under the prescribed drive. Under the pd drive the feed-forward is the rigid arm's
//! weight, which differs from the bent arm's by the links' sag: the arm settles by that
//! difference over the PD's time constant. Under the torque drive the joints are free from
//! t = 0, so the arm falls unless its torques hold it.
//!
//! # Outputs with gravity
//! - `ve` and `md` keep their definition: d is the deviation from the rigid arm at the same joint
//!   angles, so they include the static sag. They answer "how far from the rigid arm's path is
//!   the tool", the tolerance of a task.
//! - `static_sag` (m): |d| of the arm at rest at the end pose ([`rest`]): the offset a
//!   calibration or a feed-forward would take out, and what stiffness buys against the weight.
//! - `ve_dynamic` (m^2 s): the integral of |d - d_static(theta(t))|^2, the vibration about the
//!   quasi-static shape along the path: what a settling time or a smoother profile buys. For it
//!   the quasi-static shape is the first-order static response ([`StaticResponse`]), linear in
//!   the weight; it differs from the exact rest shape by the sag's second order, a relative
//!   error of about sag/reach, so an arm held still at a sag of 2.4 % of its reach keeps a
//!   `ve_dynamic` of 3e-4 to 7e-4 of its `ve` (`tests/model_gravity.rs`). Integrated by
//!   Simpson's rule on every accepted step (the step end points and midpoint the outputs already
//!   sample): at a vanishing weight it equals `ve` to 1e-10.
//!
//! # Validity
//! - `geometrically_exact`: exact for the weight at any rotation and curl. An arm standing up
//!   straight is Greenhill's column (1881): flexsa's critical weight is 1.00080 x q L^3 / (E I)
//!   = 7.8373 with 2 functions per link, 1.00006 x with 3 and 1.00002 x with 4.
//! - `assumed_modes`: its weight carries the links' foreshortening, the second-order term its
//!   linear kinematics drop ([`super::assumed_modes::gravity`]), so a link's weight along it
//!   softens it (standing) or stiffens it (hanging) as it should: the standing arm buckles at
//!   the same weight as in the exact formulation, and the static sag of the stiff and stepped
//!   designs at +-60 deg meets Exudyn's within 2.7e-4 (1.2 % without the term). Like the rest
//!   of the linear model it holds while the deflection is small (md up to 5 % of the reach).
//!
//! # Checked by
//! `tests/model_gravity.rs`: the sag of the straight arm with locked joints against the uniform
//! cantilever q L^4 / (8 E I), and its joint torques and root stresses against the cantilever's
//! root moments; Greenhill's self-weight buckling of the standing arm; an arm held
//! still stays at rest (both formulations, prescribed and pd drives, rigid and elastic joints);
//! the PD's end-pose error against the weight torque it would leave without the feed-forward;
//! `ve_dynamic` against `ve` at a vanishing weight; `static_sag` against Exudyn's static solution
//! (within 0.05 % with 2 functions per link on stiff to mid designs, 1.2 % on the floppy
//! corner's hanging curls, 0.13 % with 3), and ve and md of the default manoeuvre against
//! Exudyn's (within 0.082 % and 0.026 %);
//! `tests/model_physics.rs`: energy conservation with the weight's potential, every formulation,
//! integrator and joint model.

use nalgebra::{SMatrix, SVector};

use super::drive::solve_spd;
use super::formulation::ArmFormulation;
use super::integrals::ModalArm;
use super::params::ArmParams;

/// The straight rigid arm's weight torques [dV/dtheta1, dV/dtheta2] at joint angles `angle`
/// (rad), N m: g (c1 (F1 + M2 L1) + c12 F2) and g c12 F2, F_i the links' first moments (lumped
/// masses included), M2 the mass of link 2 and the payload.
pub fn rigid_weight_torque<const N: usize>(design: &ModalArm<N>, angle: [f64; 2]) -> [f64; 2] {
    let [link1, link2] = &design.link;
    let g = design.gravity;
    let c1 = angle[0].cos();
    let c12 = (angle[0] + angle[1]).cos();
    let outer = g * c12 * link2.first_moment;
    [
        g * c1 * (link1.first_moment + link2.mass * design.length[0]) + outer,
        outer,
    ]
}

/// Q of the straight arm at joint angles `pose` (rad): where [`rest`] starts from at a pose.
pub fn straight<const NQ: usize>(pose: [f64; 2]) -> SVector<f64, NQ> {
    SVector::from_fn(|k, _| if k < 2 { pose[k] } else { 0.0 })
}

/// Newton iterations allowed for one load step of the rest shape, the halvings of one Newton
/// step, and the smallest share of the weight one load step may add.
const REST_ITERATIONS: usize = 60;
const REST_HALVINGS: usize = 30;
const SMALLEST_LOAD_STEP: f64 = 1.0 / 1024.0;

/// The static equilibrium of `arm` near `q` (rad, m): the elastic rows of dV/dQ + K Q vanish,
/// and at an elastic joint r (`gear[r]` = (stiffness N m/rad, motor angle rad)) the link angle
/// is where the gear spring k (theta_m - theta) holds the link's weight; the other joint angles
/// are held as in `q`. The whole weight at once, else by load continuation (a growing share of
/// it, each step from the last rest: the way to a link that hangs curled far from its straight
/// start); None where no stable equilibrium is reached (a link that buckles under its own
/// weight standing up, a gear too soft to hold its link).
pub fn rest<A: ArmFormulation<NQ>, const NQ: usize>(
    arm: &A,
    q: &SVector<f64, NQ>,
    gear: [Option<(f64, f64)>; 2],
) -> Option<SVector<f64, NQ>> {
    let mut q = *q;
    let (mut share, mut step) = (0.0f64, 1.0f64);
    while share < 1.0 {
        let next = (share + step).min(1.0);
        match rest_under_share(arm, &q, gear, next) {
            Some(found) => {
                (q, share) = (found, next);
                step *= 2.0;
            }
            None if step > SMALLEST_LOAD_STEP => step *= 0.5,
            None => return None,
        }
    }
    Some(q)
}

/// [`rest`] under `share` of the weight, by Newton's method from `q` with a central-difference
/// Jacobian and step halving.
fn rest_under_share<A: ArmFormulation<NQ>, const NQ: usize>(
    arm: &A,
    q: &SVector<f64, NQ>,
    gear: [Option<(f64, f64)>; 2],
    share: f64,
) -> Option<SVector<f64, NQ>> {
    let free = |k: usize| k >= 2 || gear[k].is_some();
    let residual = |q: &SVector<f64, NQ>| -> SVector<f64, NQ> {
        let cfg = arm.configuration(q);
        let mut r = arm.link_forces(&cfg, q, &SVector::zeros());
        if share < 1.0 {
            r -= arm.weight_forces(&cfg, q) * (1.0 - share);
        }
        for (k, g) in gear.iter().enumerate() {
            r[k] = match g {
                Some((stiffness, motor)) => r[k] - stiffness * (motor - q[k]),
                None => 0.0,
            };
        }
        r
    };
    let mut q = *q;
    let mut r = residual(&q);
    // Converged when the unbalanced force is a 1e-12 part of the one at the start (rounding's
    // floor is about 1e-15 of it); a step that can no longer lower it, below 1e-9 of it, has
    // reached that floor too. A start already at rest (zero force) is checked for stability.
    let initial = r.amax();
    for _ in 0..REST_ITERATIONS {
        let mut jacobian = SMatrix::<f64, NQ, NQ>::identity();
        for k in (0..NQ).filter(|&k| free(k)) {
            let h = 1e-7 + 1e-6 * q[k].abs();
            let (mut up, mut down) = (q, q);
            up[k] += h;
            down[k] -= h;
            jacobian.set_column(k, &((residual(&up) - residual(&down)) / (2.0 * h)));
        }
        // The Jacobian is the stiffness plus the weight's Hessian, symmetric; positive definite
        // where the rest is stable (solve_spd's NaN otherwise: an upright link past buckling
        // is in equilibrium straight, but not stably).
        let step = solve_spd(&(0.5 * (jacobian + jacobian.transpose())), &(-r));
        if step.iter().any(|v| !v.is_finite()) {
            return None;
        }
        let norm = r.amax();
        // A correction below the coordinates' rounding: at rest already (a start at rest whose
        // force is rounding noise, as a straight standing arm's, need not lower it further).
        if norm <= 1e-12 * initial || step.amax() <= f64::EPSILON * (1.0 + q.amax()) {
            return Some(q);
        }
        let mut scale = 1.0;
        let mut accepted = None;
        for _ in 0..REST_HALVINGS {
            let trial = q + step * scale;
            let trial_r = residual(&trial);
            if trial_r.iter().all(|v| v.is_finite()) && trial_r.amax() < norm {
                accepted = Some((trial, trial_r));
                break;
            }
            scale *= 0.5;
        }
        match accepted {
            Some((trial, trial_r)) => (q, r) = (trial, trial_r),
            None if norm <= 1e-9 * initial => return Some(q),
            None => return None,
        }
    }
    None
}

/// The first-order static response of the arm to its weight, the quasi-static shape of
/// `ve_dynamic`: the straight arm's weight dV/dQ at Q = (theta, 0) is c1 a + c12 b for two
/// constant load vectors a, b (c1 = cos theta1, c12 = cos(theta1 + theta2)), so the response
/// K x = -(c1 a + c12 b) (K: the links' stiffness, the gear stiffness at an elastic joint, a
/// rigid joint held) is c1 x_a + c12 x_b. Carried to the end effector to first order, in link 1's
/// frame at the pose: d = [0, e1] + (-sin th2, cos th2) e2 with e1 = L1 dtheta1 + v1(L1) (link
/// 1's tip, across it) and e2 = L2 (dtheta1 + dtheta2 + v1'(L1)) + v2(L2) (link 2's tip, across
/// it, against its joint). One definition for both formulations (they share K, and their
/// straight arms' weights are the same).
#[derive(Clone, Copy, Debug)]
pub struct StaticResponse {
    /// [e1, e2] per unit c1 (from a) and per unit c12 (from b), m.
    per_c1: [f64; 2],
    per_c12: [f64; 2],
}

impl StaticResponse {
    pub fn new<const N: usize>(design: &ModalArm<N>, params: &ArmParams) -> StaticResponse {
        let [link1, link2] = &design.link;
        let g = design.gravity;
        let (f1, f2, m2, l1) = (
            link1.first_moment,
            link2.first_moment,
            link2.mass,
            design.length[0],
        );
        // The loads' link rows: a on link 1 (its weight and link 2's at its tip), b on link 1
        // through its tip slope and on link 2.
        let a1 = (link1.phi_mass + design.tip_value[0] * m2) * g;
        let b1 = design.tip_slope[0] * (g * f2);
        let b2 = link2.phi_mass * g;
        let solve = |k: &SMatrix<f64, N, N>, load: SVector<f64, N>| solve_spd(k, &(-load));
        let [k1, k2] = &design.stiffness;
        let (x1a, x1b, x2b) = (solve(k1, a1), solve(k1, b1), solve(k2, b2));
        // Joint rows: a = [g (F1 + M2 L1), 0], b = [g F2, g F2]; an elastic joint turns by
        // -load / k, a rigid one is held.
        let turn = |r: usize, load: f64| match params.joints.stiffness[r] {
            Some(k) => -load / k,
            None => 0.0,
        };
        let (a_turn, b_turn) = (
            [turn(0, g * (f1 + m2 * l1)), 0.0],
            [turn(0, g * f2), turn(1, g * f2)],
        );
        let tip = |turn: [f64; 2], x1: &SVector<f64, N>, x2: &SVector<f64, N>| {
            [
                l1 * turn[0] + design.tip_value[0].dot(x1),
                design.length[1] * (turn[0] + turn[1] + design.tip_slope[0].dot(x1))
                    + design.tip_value[1].dot(x2),
            ]
        };
        StaticResponse {
            per_c1: tip(a_turn, &x1a, &SVector::zeros()),
            per_c12: tip(b_turn, &x1b, &x2b),
        }
    }

    /// The quasi-static end-effector deviation at joint angles `pose` (rad; the motor angles at
    /// elastic joints), m, in the frame of link 1 at the pose (turned by `pose[0]` against the base
    /// frame).
    #[inline]
    pub fn deflection(&self, pose: [f64; 2]) -> [f64; 2] {
        let (s1, c1) = pose[0].sin_cos();
        let (s2, c2) = pose[1].sin_cos();
        let c12 = c1 * c2 - s1 * s2;
        let e1 = c1 * self.per_c1[0] + c12 * self.per_c12[0];
        let e2 = c1 * self.per_c1[1] + c12 * self.per_c12[1];
        [-s2 * e2, e1 + c2 * e2]
    }
}
