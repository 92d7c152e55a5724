//! The integrators of the arm's equations of motion, one file each behind one interface: a
//! system ([`OdeSystem`]) on a fixed-size stack state, the tolerances, and each accepted step
//! handed to an observer with its dense output ([`Step`]), so that continuous-time maxima are
//! searched inside steps. [`dopri5`]: Dormand-Prince 5(4) (`integrator=dopri5`); [`verlet`]:
//! velocity Verlet for second-order systems (`integrator=velocity_verlet`); [`generalized_alpha`]:
//! an implicit method for the same systems whose step is not bound by the stiffest mode
//! (`integrator=generalized_alpha`).

pub mod dopri5;
pub mod generalized_alpha;
pub mod verlet;

pub use verlet::StateLayout;

use nalgebra::SVector;

/// A system y' = f(t, y) of S first-order equations.
pub trait OdeSystem<const S: usize> {
    fn rhs(&self, t: f64, y: &SVector<f64, S>, dy: &mut SVector<f64, S>);

    /// The last stage of a step, at its end point (the FSAL evaluation; it becomes the step's
    /// derivative if accepted). A system may keep by-products of it for the observer.
    fn rhs_at_step_end(&self, t: f64, y: &SVector<f64, S>, dy: &mut SVector<f64, S>) {
        self.rhs(t, y, dy);
    }
}

/// Error-control settings. Component i is accepted when its error estimate is below
/// `atol[i] + rtol * |y_i|`; `atol[i]` = infinity excludes a component from the control.
#[derive(Clone, Copy, Debug)]
pub struct Tolerances<const S: usize> {
    pub rtol: f64,
    pub atol: SVector<f64, S>,
    /// Accepted + rejected steps allowed per segment.
    pub max_steps: usize,
}

/// Why an integration stopped.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum IntegrationFailure {
    /// The step size fell below round-off of t.
    StepSizeUnderflow { t: f64, h: f64 },
    /// More than `max_steps` steps were needed.
    StepLimit { t: f64, steps: usize },
    /// The right-hand side stayed non-finite however small the step.
    NonFinite { t: f64 },
}

/// One accepted step with its dense output y(t_old + theta h), theta in [0, 1].
pub struct Step<const S: usize> {
    pub t_old: f64,
    pub h: f64,
    /// y at the step end.
    pub y: SVector<f64, S>,
    /// The state the method's last stage was evaluated at, whose by-products (torques) a
    /// system keeps (`OdeSystem::rhs_at_step_end`): `y` for Dormand-Prince; for velocity Verlet
    /// `y` with the predicted velocities, O(h^2) from `y` like the method's own error.
    pub end_stage: SVector<f64, S>,
    coefficients: [SVector<f64, S>; 5],
    /// The share of the method's step this one spans: 1, or less for a step cut at an event
    /// ([`Step::cut`]); the dense output's own theta is `share` times the step's.
    share: f64,
}

impl<const S: usize> Step<S> {
    /// Dense output at theta in [0, 1] (4th order, Hairer's contd5).
    #[inline]
    pub fn interpolate(&self, theta: f64) -> SVector<f64, S> {
        let [r1, r2, r3, r4, r5] = &self.coefficients;
        let theta = theta * self.share;
        let theta1 = 1.0 - theta;
        r1 + (r2 + (r3 + (r4 + r5 * theta1) * theta) * theta1) * theta
    }

    /// Dense output of component i only.
    #[inline]
    pub fn interpolate_component(&self, i: usize, theta: f64) -> f64 {
        let c = &self.coefficients;
        let theta = theta * self.share;
        let theta1 = 1.0 - theta;
        c[0][i] + (c[1][i] + (c[2][i] + (c[3][i] + c[4][i] * theta1) * theta) * theta1) * theta
    }

    /// The cubic Hermite interpolant of y between (y0, d0) at theta = 0 and (y1, d1) at 1,
    /// d the derivatives dy/dt, in the same nested form as Dormand-Prince's (r5 = 0).
    pub(crate) fn hermite(
        t_old: f64,
        h: f64,
        y0: SVector<f64, S>,
        d0: &SVector<f64, S>,
        y1: SVector<f64, S>,
        d1: SVector<f64, S>,
        end_stage: SVector<f64, S>,
    ) -> Step<S> {
        let ydiff = y1 - y0;
        let bspl = d0 * h - ydiff;
        Step {
            t_old,
            h,
            y: y1,
            end_stage,
            coefficients: [y0, ydiff, bspl, ydiff - d1 * h - bspl, SVector::zeros()],
            share: 1.0,
        }
    }

    /// A step of the method with its dense output (`coefficients`, Hairer's nested form).
    pub(crate) fn new(
        t_old: f64,
        h: f64,
        y: SVector<f64, S>,
        end_stage: SVector<f64, S>,
        coefficients: [SVector<f64, S>; 5],
    ) -> Step<S> {
        Step {
            t_old,
            h,
            y,
            end_stage,
            coefficients,
            share: 1.0,
        }
    }

    /// The part [0, theta] of this step (an event at theta): the same dense output, its end
    /// the interpolated state there.
    pub fn cut(&self, theta: f64) -> Step<S> {
        let y = self.interpolate(theta);
        Step {
            t_old: self.t_old,
            h: theta * self.h,
            y,
            end_stage: y,
            coefficients: self.coefficients,
            share: theta * self.share,
        }
    }

    /// Time at theta.
    #[inline]
    pub fn time(&self, theta: f64) -> f64 {
        self.t_old + theta * self.h
    }
}

/// Where an accepted step crosses a switch of the system's right-hand side (a contact's onset or
/// release, [`super::contact`]), as the fraction of the step at which the state is on the new
/// side; None where it crosses none. The integrators end their span there, the step cut to it
/// ([`Step::cut`]), and the caller restarts in the new mode, as at a breakpoint.
pub trait Events<const S: usize> {
    fn locate(&mut self, step: &Step<S>) -> Option<f64>;
}

/// No switches: a span runs to its end.
pub struct NoEvents;

impl<const S: usize> Events<S> for NoEvents {
    #[inline]
    fn locate(&mut self, _step: &Step<S>) -> Option<f64> {
        None
    }
}

impl<const S: usize, F: FnMut(&Step<S>) -> Option<f64>> Events<S> for F {
    #[inline]
    fn locate(&mut self, step: &Step<S>) -> Option<f64> {
        self(step)
    }
}

/// How a span ended: at its end time, or at an event.
#[derive(Clone, Copy, Debug)]
pub struct SpanEnd<const S: usize> {
    pub y: SVector<f64, S>,
    pub t: f64,
    pub stats: Stats,
    /// Whether it ended at an event (before the span's end time).
    pub at_event: bool,
}

impl<const S: usize> SpanEnd<S> {
    /// A span that ran to its end time.
    pub(crate) fn reached(y: SVector<f64, S>, t: f64, stats: Stats) -> SpanEnd<S> {
        SpanEnd {
            y,
            t,
            stats,
            at_event: false,
        }
    }
}

/// Hands an accepted step to the observer, shared by the integrators: cut at the event `events`
/// locates in it (the span then ends there: returned), whole otherwise (None).
pub(crate) fn hand_over<const S: usize>(
    step: Step<S>,
    observer: &mut impl FnMut(&Step<S>),
    events: &mut impl Events<S>,
    stats: &Stats,
) -> Option<SpanEnd<S>> {
    let Some(theta) = events.locate(&step) else {
        observer(&step);
        return None;
    };
    let cut = step.cut(theta);
    observer(&cut);
    Some(SpanEnd {
        y: cut.y,
        t: cut.time(1.0),
        stats: *stats,
        at_event: true,
    })
}

/// Counters of one integration.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Stats {
    pub accepted: usize,
    pub rejected: usize,
    pub evaluations: usize,
}

// Step control shared by the integrators.

pub(crate) fn error_norm<const S: usize>(
    error: &SVector<f64, S>,
    y0: &SVector<f64, S>,
    y1: &SVector<f64, S>,
    tol: &Tolerances<S>,
) -> f64 {
    let mut sum = 0.0;
    for i in 0..S {
        let scale = tol.atol[i] + tol.rtol * y0[i].abs().max(y1[i].abs());
        let r = error[i] / scale;
        sum += r * r;
    }
    (sum / S as f64).sqrt()
}

/// Tolerances that see the positions of `layout` only (every other component's atol infinite):
/// the second-order integrators control the positions' error; velocities and quadratures follow.
pub(crate) fn position_tolerances<const S: usize>(
    tol: &Tolerances<S>,
    layout: &StateLayout,
) -> Tolerances<S> {
    let mut position_tol = *tol;
    let mut is_position = [false; S];
    for &(p, _, n) in layout {
        is_position[p..p + n].iter_mut().for_each(|x| *x = true);
    }
    for (i, position) in is_position.iter().enumerate() {
        if !position {
            position_tol.atol[i] = f64::INFINITY;
        }
    }
    position_tol
}

/// Gustafsson's PI step-size controller for a local error of order 3, shared by the second-order
/// integrators (why: `verlet`'s docs): h 0.9 err^(-0.7/3) err_prev^(0.4/3) within [0.2, 5] h, no
/// growth right after a rejection, err_prev the last accepted step's error (floored at 1e-4, as
/// Hairer's DOPRI5, so that a vanishing error does not throttle the next step).
pub(crate) struct PiController {
    /// err_prev^(0.4/3) of the last accepted step (1 before the first).
    last_term: f64,
    rejected_last: bool,
}

impl PiController {
    const SAFETY: f64 = 0.9;
    const PI_THIS: f64 = 0.7 / 3.0;
    const PI_LAST: f64 = 0.4 / 3.0;
    const ERR_LAST_MIN: f64 = 1e-4;
    const FAC_MIN: f64 = 0.2;
    const FAC_MAX: f64 = 5.0;

    pub(crate) fn new() -> PiController {
        PiController {
            last_term: 1.0,
            rejected_last: false,
        }
    }

    fn factor(&self, err: f64) -> f64 {
        (Self::SAFETY * err.max(1e-12).powf(-Self::PI_THIS) * self.last_term)
            .clamp(Self::FAC_MIN, Self::FAC_MAX)
    }

    /// The next step after an accepted step h of error `err` (<= 1), before the span's cap.
    pub(crate) fn accepted(&mut self, h: f64, err: f64) -> f64 {
        let fac = self.factor(err);
        self.last_term = err.max(Self::ERR_LAST_MIN).powf(Self::PI_LAST);
        let fac = if self.rejected_last {
            fac.min(1.0)
        } else {
            fac
        };
        self.rejected_last = false;
        h * fac
    }

    /// The step to retry after step h was rejected for its error `err` (> 1).
    pub(crate) fn rejected(&mut self, h: f64, err: f64) -> f64 {
        self.rejected_last = true;
        h * self.factor(err).min(1.0)
    }

    /// A step rejected for another reason (a non-finite state, Newton's method): the next
    /// accepted step may not grow.
    pub(crate) fn rejected_otherwise(&mut self) {
        self.rejected_last = true;
    }
}

/// Non-finite steps in a row (each shrinking h tenfold) before a run is failed.
const NON_FINITE_LIMIT: usize = 30;

/// A step whose error or state is not finite (too large a step can overflow), shared by the
/// integrators: counts it as rejected and returns the step to retry, a tenth of `h`; fails the
/// run when it is the `NON_FINITE_LIMIT`-th in a row (`in_a_row`, reset by the caller after a
/// finite step).
pub(crate) fn retry_non_finite(
    in_a_row: &mut usize,
    t: f64,
    h: f64,
    stats: &mut Stats,
) -> Result<f64, IntegrationFailure> {
    *in_a_row += 1;
    if *in_a_row >= NON_FINITE_LIMIT {
        return Err(IntegrationFailure::NonFinite { t });
    }
    stats.rejected += 1;
    Ok(h * 0.1)
}

/// The checks before every attempted step, shared by the integrators: the step budget, and a
/// step size shrunk to round-off of t (towards a point past which the right-hand side is not
/// finite, when the last rejection was for a non-finite state).
pub(crate) fn step_guard<const S: usize>(
    stats: &Stats,
    tol: &Tolerances<S>,
    t: f64,
    h: f64,
    span: f64,
    after_non_finite: bool,
) -> Result<(), IntegrationFailure> {
    let steps = stats.accepted + stats.rejected;
    if steps >= tol.max_steps {
        return Err(IntegrationFailure::StepLimit { t, steps });
    }
    if 0.1 * h.abs() <= f64::EPSILON * t.abs().max(span) {
        if after_non_finite {
            return Err(IntegrationFailure::NonFinite { t });
        }
        return Err(IntegrationFailure::StepSizeUnderflow { t, h });
    }
    Ok(())
}

/// The derivative at the start and the first step size (two evaluations), shared by the
/// integrators; a non-finite start fails at once.
pub(crate) fn start<const S: usize, F: OdeSystem<S>>(
    system: &F,
    t: f64,
    y: &SVector<f64, S>,
    span: f64,
    tol: &Tolerances<S>,
    stats: &mut Stats,
) -> Result<(SVector<f64, S>, f64), IntegrationFailure> {
    let mut f = SVector::<f64, S>::zeros();
    system.rhs(t, y, &mut f);
    if !f.iter().all(|v| v.is_finite()) {
        return Err(IntegrationFailure::NonFinite { t });
    }
    let h = initial_step(system, t, y, &f, span, tol);
    stats.evaluations += 2;
    Ok((f, h))
}

/// Hairer's starting step guess.
fn initial_step<const S: usize, F: OdeSystem<S>>(
    system: &F,
    t0: f64,
    y0: &SVector<f64, S>,
    f0: &SVector<f64, S>,
    h_max: f64,
    tol: &Tolerances<S>,
) -> f64 {
    let mut dnf = 0.0;
    let mut dny = 0.0;
    for i in 0..S {
        let sk = tol.atol[i] + tol.rtol * y0[i].abs();
        dnf += (f0[i] / sk).powi(2);
        dny += (y0[i] / sk).powi(2);
    }
    let mut h = if dnf <= 1e-10 || dny <= 1e-10 {
        1e-6
    } else {
        (dny / dnf).sqrt() * 0.01
    };
    h = h.min(h_max);
    let y1 = y0 + f0 * h;
    let mut f1 = SVector::<f64, S>::zeros();
    system.rhs(t0 + h, &y1, &mut f1);
    let mut der2: f64 = 0.0;
    for i in 0..S {
        let sk = tol.atol[i] + tol.rtol * y0[i].abs();
        der2 += ((f1[i] - f0[i]) / sk).powi(2);
    }
    let der2 = der2.sqrt() / h;
    let der12 = der2.abs().max(dnf.sqrt());
    let h1 = if der12 <= 1e-15 || !der12.is_finite() {
        (h * 1e-3).max(1e-6)
    } else {
        (0.01 / der12).powf(0.2)
    };
    (100.0 * h).min(h1).min(h_max)
}
