//! Contact with a compliant environment: a wall the end effector can push against
//! (`contact_stiffness` > 0; 0, the default, is no wall).
//!
//! # Model
//! The wall is the line through (`wall_x`, `wall_y`) whose unit normal n points at the angle
//! `wall_normal` into the free side. At the end effector p (velocity v) the penetration is
//! delta = n . (p_wall - p), m, and, while the end effector is in contact, the wall pushes with
//! ```text
//! lambda = k delta + c delta'               normal force, N (k = contact_stiffness, c = contact_damping)
//! F = lambda n - mu lambda v_t / sqrt(v_t^2 + v_s^2) t      t = (-n_y, n_x), v_t = t . v
//! ```
//! a linear spring-damper (Kelvin-Voigt) with regularised Coulomb friction (mu =
//! `contact_friction`; slip speed v_s = [`FRICTION_SLIP_SPEED`], so a sticking tip creeps at
//! speeds of order v_s instead of the force jumping at v_t = 0). The force acts on the end
//! effector only, as the generalised force J^T F with J = dp/dQ the tip's Jacobian in each
//! formulation's own kinematics
//! ([`ArmFormulation::tip_jacobian`](super::formulation::ArmFormulation::tip_jacobian)): every
//! drive, the elastic joints and both formulations take it in
//! [`ArmFormulation::link_forces`](super::formulation::ArmFormulation::link_forces), and the root
//! stresses and joint torques carry it through the joint rows as they carry the weight.
//!
//! # Unilateral, with located switches
//! The wall never pulls: the end effector is in contact while delta > 0 and k delta + c delta' >
//! 0, i.e. while the switching function s = min(delta, delta + (c/k) delta') (m) is positive.
//! Inside each mode the force is smooth; the switches are events: every accepted step samples s
//! on its dense output ([`SWITCH_SAMPLES`]), a sign change is located by the Illinois method to [`EVENT_TOLERANCE`]
//! of the step, the step is cut there and the integration restarts in the other mode, as at the
//! profile's breakpoints ([`super::integrators::Events`]). So onsets and releases are neither
//! found late by a step's end point nor smeared by the integrator's error control, and
//! `contact_time` is the sum of located spans. A release happens where the force reaches 0,
//! before the end effector leaves the wall when c > 0 (the tip outruns the relaxing spring).
//!
//! # Outputs with a wall
//! - `peak_contact_force` (N): the largest normal force lambda (continuous-time maximum).
//! - `contact_time` (s): the time in contact over the run.
//! - `impacts`: the number of onsets (a run that starts in contact counts its start as one).
//!
//! # Validity
//! The wall's compliance is the environment's (k of 1e2 to 1e6 N/m: foam to a stiff fixture);
//! the links are not given a local contact stiffness of their own. An explicit integrator's step
//! is bounded by the contact's frequency sqrt(k / m_eff) while in contact, and with friction by
//! mu lambda / (m_eff v_s) while sticking.
//!
//! # Checked by
//! `tests/model_contact.rs`: the tip Jacobian against finite differences of the end effector
//! (both formulations); a rigid-link impact's contact time and restitution against the linear
//! spring-damper's closed form; the energy balance with the wall, link damping and gravity; no
//! wall and a wall never reached give the horizontal run's outputs; bad input.

use std::cell::Cell;

/// Slip speed of the regularised Coulomb friction, m/s: below it the friction force grows
/// linearly with the sliding speed. Small against the end effector's speeds in a manoeuvre
/// (0.1 to a few m/s), large enough that a sticking tip does not make the equations stiffer than
/// the contact spring itself for the study's loads.
pub const FRICTION_SLIP_SPEED: f64 = 1e-2;

/// The located switch's width, as a fraction of the step it lies in.
pub const EVENT_TOLERANCE: f64 = 1e-10;

/// The wall and its contact law ([`Self::force`]), with the mode the integration is in.
#[derive(Clone, Debug)]
pub struct Wall {
    /// A point of the wall, base frame, m.
    pub point: [f64; 2],
    /// Unit normal into the free side.
    pub normal: [f64; 2],
    /// N/m.
    pub stiffness: f64,
    /// N s/m.
    pub damping: f64,
    /// Coulomb coefficient, dimensionless.
    pub friction: f64,
    /// Whether the integration is in the contact mode: set by the simulation loop at the located
    /// switches, read by the right-hand side (which stays smooth within a mode).
    in_contact: Cell<bool>,
}

/// Where the end effector is against the wall.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gap {
    /// delta, m (positive inside the wall).
    pub penetration: f64,
    /// s = min(delta, delta + (c/k) delta'), m: in contact where s > 0.
    pub switch: f64,
}

impl Gap {
    /// No wall: never in contact.
    pub const NONE: Gap = Gap {
        penetration: f64::NEG_INFINITY,
        switch: f64::NEG_INFINITY,
    };
}

/// The wall's action on the end effector at one state of the contact mode.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactForce {
    /// F, base frame, N.
    pub force: [f64; 2],
    /// lambda, N (positive up to the release).
    pub normal: f64,
    /// Power the contact's damping and friction dissipate, c delta'^2 + mu lambda v_t^2 /
    /// sqrt(v_t^2 + v_s^2), W (the rest of -F . v is the spring's energy rate).
    pub dissipation: f64,
}

impl Wall {
    /// The wall through `point` (m) whose normal into the free side points at `normal_angle`
    /// (rad), with its law (N/m, N s/m, the Coulomb coefficient); out of contact.
    pub fn new(
        point: [f64; 2],
        normal_angle: f64,
        stiffness: f64,
        damping: f64,
        friction: f64,
    ) -> Wall {
        let (sin, cos) = normal_angle.sin_cos();
        Wall {
            point,
            normal: [cos, sin],
            stiffness,
            damping,
            friction,
            in_contact: Cell::new(false),
        }
    }

    /// delta = n . (p_wall - p), m: positive inside the wall.
    #[inline]
    pub fn penetration(&self, p: [f64; 2]) -> f64 {
        self.normal[0] * (self.point[0] - p[0]) + self.normal[1] * (self.point[1] - p[1])
    }

    /// The penetration and the switching function s = min(delta, delta + (c/k) delta') at p, v.
    #[inline]
    pub fn gap(&self, p: [f64; 2], v: [f64; 2]) -> Gap {
        let delta = self.penetration(p);
        let rate = -(self.normal[0] * v[0] + self.normal[1] * v[1]);
        Gap {
            penetration: delta,
            switch: delta.min(delta + self.damping / self.stiffness * rate),
        }
    }

    /// The wall's spring energy at a switch, 1/2 k delta^2 (delta > 0), J: with c > 0 a release
    /// happens where the force reaches 0 while the end effector is still delta inside, and the
    /// relaxing wall keeps that energy (dissipated by the contact); an onset inside the wall
    /// (the end effector turned back before it was out) gives it back.
    #[inline]
    pub fn spring_energy(&self, gap: &Gap) -> f64 {
        0.5 * self.stiffness * gap.penetration.max(0.0).powi(2)
    }

    /// The force on the end effector at p, v in the current mode: None out of contact. Within
    /// the contact mode the law stays k delta + c delta' even where a trial state of the
    /// integrator lies past the release (the force negative there), so that the right-hand side
    /// is smooth in each mode and the located switch, not a clamp inside a step, ends the
    /// contact: the part of a step past the switch is discarded.
    #[inline]
    pub fn force(&self, p: [f64; 2], v: [f64; 2]) -> Option<ContactForce> {
        if !self.in_contact.get() {
            return None;
        }
        let [nx, ny] = self.normal;
        let delta = self.penetration(p);
        let rate = -(nx * v[0] + ny * v[1]);
        let normal = self.stiffness * delta + self.damping * rate;
        let slide = -ny * v[0] + nx * v[1];
        let slip = slide / slide.hypot(FRICTION_SLIP_SPEED);
        let tangential = -self.friction * normal * slip;
        Some(ContactForce {
            force: [normal * nx - tangential * ny, normal * ny + tangential * nx],
            normal,
            dissipation: self.damping * rate * rate - tangential * slide,
        })
    }

    pub fn in_contact(&self) -> bool {
        self.in_contact.get()
    }

    /// Enters or leaves the contact mode (at a located switch, or at the start of a run).
    pub fn set_in_contact(&self, in_contact: bool) {
        self.in_contact.set(in_contact);
    }
}

/// Where in a step the switching function `s(theta)` (theta in [0, 1] over the step) first
/// leaves the side of the current mode (`in_contact`: s > 0): sampled at the step's midpoint and
/// end ([`SWITCH_SAMPLES`]), the first sign change located by the Illinois method to
/// [`EVENT_TOLERANCE`]; the fraction of the step returned is the bracket's end on the new side, so
/// the state there is in the new mode. The step starts on the mode's side (the previous step's
/// end, or the span's start in the new mode).
pub fn locate_switch(in_contact: bool, s: impl Fn(f64) -> f64) -> Option<f64> {
    let outside = |value: f64| (value > 0.0) != in_contact;
    let mut a = 0.0;
    let mut sa = f64::NAN;
    for (k, b) in SWITCH_SAMPLES.into_iter().enumerate() {
        let sb = s(b);
        if outside(sb) {
            if k == 0 {
                sa = s(0.0);
            }
            return Some(illinois(a, sa, b, sb, &s, outside));
        }
        (a, sa) = (b, sb);
    }
    None
}

/// Where each accepted step samples the switching function, as fractions of it. A contact that
/// begins and ends between two samples is missed (a graze shorter than half a step); the
/// samples cost a configuration each, so their number is the price of a wall the arm never
/// reaches (benches/model.rs, `contact/`; docs/performance.md).
pub const SWITCH_SAMPLES: [f64; 2] = [0.5, 1.0];

/// Regula falsi with the Illinois modification on a bracket [a, b], a inside the mode and b
/// outside it; returns the end of the final bracket outside it.
fn illinois(
    mut a: f64,
    mut sa: f64,
    mut b: f64,
    mut sb: f64,
    s: impl Fn(f64) -> f64,
    outside: impl Fn(f64) -> bool,
) -> f64 {
    let mut side = 0;
    while b - a > EVENT_TOLERANCE {
        let mut c = (a * sb - b * sa) / (sb - sa);
        // Keep the trial strictly inside the bracket, and fall back to bisection should the
        // secant stall at an end.
        if !(c > a && c < b) {
            c = 0.5 * (a + b);
        }
        let sc = s(c);
        if outside(sc) {
            (b, sb) = (c, sc);
            if side == 1 {
                sa *= 0.5;
            }
            side = 1;
        } else {
            (a, sa) = (c, sc);
            if side == -1 {
                sb *= 0.5;
            }
            side = -1;
        }
    }
    b
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The located switch of a known function: s = 0.3 - theta^2 leaves s > 0 at sqrt(0.3); a
    /// function that stays on its side has none; the returned point is on the new side.
    #[test]
    fn switch_is_located_on_the_new_side() {
        let s = |theta: f64| 0.3 - theta * theta;
        let theta = locate_switch(true, s).unwrap();
        assert!(
            (theta - 0.3f64.sqrt()).abs() < 2.0 * EVENT_TOLERANCE,
            "{theta}"
        );
        assert!(s(theta) <= 0.0);
        let onset = locate_switch(false, |t| -s(t)).unwrap();
        assert!(-s(onset) > 0.0 && (onset - 0.3f64.sqrt()).abs() < 2.0 * EVENT_TOLERANCE);
        assert_eq!(locate_switch(true, |t| 1.0 + t), None);
    }

    /// The law: no pull, the normal force k delta + c delta', friction against the slide and
    /// bounded by mu lambda, and the dissipation c delta'^2 - F_t v_t.
    #[test]
    fn force_law() {
        let wall = Wall::new([1.0, 0.0], std::f64::consts::PI, 1e4, 20.0, 0.5);
        wall.set_in_contact(true);
        // 1 mm in, moving in at 0.1 m/s and sliding along +y at 1 m/s.
        let f = wall.force([1.001, 0.0], [0.1, 1.0]).unwrap();
        // (1.001 - 1 and cos pi round to a few ulps: agreement to 1e-9.)
        let close = |a: f64, b: f64| (a - b).abs() < 1e-9 * b.abs().max(1.0);
        assert!(close(f.normal, 10.0 + 2.0), "{f:?}");
        assert!(close(f.force[0], -12.0), "{f:?}");
        let friction = -0.5 * 12.0 * 1.0 / 1.0f64.hypot(FRICTION_SLIP_SPEED);
        assert!(close(f.force[1], friction), "{f:?}");
        assert!(close(f.dissipation, 20.0 * 0.01 - friction * 1.0), "{f:?}");
        // Leaving fast: the damper would pull, so this state is past the release (s < 0).
        let gap = wall.gap([1.001, 0.0], [-1.0, 0.0]);
        assert!(gap.switch < 0.0 && close(gap.penetration, 1e-3), "{gap:?}");
        assert!(close(wall.spring_energy(&gap), 0.5 * 1e4 * 1e-6));
        wall.set_in_contact(false);
        assert_eq!(wall.force([1.001, 0.0], [0.1, 0.0]), None);
    }
}
