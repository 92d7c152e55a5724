//! Dormand-Prince 5(4) with Hairer's PI step-size control and 4th-order dense output, on a
//! fixed-size stack state (no heap). Each accepted step is handed to an observer together with
//! its dense-output coefficients, so continuous-time maxima can be searched inside the step.
//!
//! Hand-written rather than ode_solvers 0.6. That crate does take a fixed-size `SVector` state
//! and can be restarted per segment, but its `solout` callback sees only the step's end point (no
//! dense coefficients), so a maximum inside a step cannot be searched while integrating; its
//! continuous-output model allocates a Vec per step and hides the step boundaries; `integrate`
//! allocates its stage vectors and (sparse output) pushes every step into a Vec; it raises
//! stiffness as an error (switchable off); a non-finite right-hand side comes back as a plain
//! step-size underflow. Measured on the same problem (benches/model.rs, group
//! stepper_mid_rtol1e-6: mid design, default manoeuvre, rtol 1e-6, atol 1e-12, both 1500 steps,
//! same ve to 1e-9): this stepper 1.64 ms, ode_solvers 1.74 ms (criterion medians), and only this
//! one gives the observer each step's dense coefficients.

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
pub enum Failure {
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
    /// The derivative at the step end: f(t_old + h, y) for Dormand-Prince; for velocity Verlet
    /// the step's velocities and the accelerations of its one evaluation (at the predicted
    /// velocities, `end_stage`).
    pub dy: SVector<f64, S>,
    /// The state the method's last stage was evaluated at, whose by-products (torques) a
    /// system keeps (`OdeSystem::rhs_at_step_end`): `y` for Dormand-Prince; for velocity Verlet
    /// `y` with the predicted velocities, O(h^2) from `y` like the method's own error.
    pub end_stage: SVector<f64, S>,
    coefficients: [SVector<f64, S>; 5],
}

impl<const S: usize> Step<S> {
    /// Dense output at theta in [0, 1] (4th order, Hairer's contd5).
    #[inline]
    pub fn interpolate(&self, theta: f64) -> SVector<f64, S> {
        let [r1, r2, r3, r4, r5] = &self.coefficients;
        let theta1 = 1.0 - theta;
        r1 + (r2 + (r3 + (r4 + r5 * theta1) * theta) * theta1) * theta
    }

    /// Dense output of component i only.
    #[inline]
    pub fn interpolate_component(&self, i: usize, theta: f64) -> f64 {
        let c = &self.coefficients;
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
            dy: d1,
        }
    }

    /// Time at theta.
    #[inline]
    pub fn time(&self, theta: f64) -> f64 {
        self.t_old + theta * self.h
    }
}

/// Counters of one integration.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Stats {
    pub accepted: usize,
    pub rejected: usize,
    pub evaluations: usize,
}

// Dormand-Prince 5(4) tableau.
const C2: f64 = 1.0 / 5.0;
const C3: f64 = 3.0 / 10.0;
const C4: f64 = 4.0 / 5.0;
const C5: f64 = 8.0 / 9.0;
const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
const A71: f64 = 35.0 / 384.0;
const A73: f64 = 500.0 / 1113.0;
const A74: f64 = 125.0 / 192.0;
const A75: f64 = -2187.0 / 6784.0;
const A76: f64 = 11.0 / 84.0;
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;
const D1: f64 = -12715105075.0 / 11282082432.0;
const D3: f64 = 87487479700.0 / 32700410799.0;
const D4: f64 = -10690763975.0 / 1880347072.0;
const D5: f64 = 701980252875.0 / 199316789632.0;
const D6: f64 = -1453857185.0 / 822651844.0;
const D7: f64 = 69997945.0 / 29380423.0;

// Hairer's PI controller constants.
const BETA: f64 = 0.04;
const EXPO1: f64 = 0.2 - BETA * 0.75;
const SAFETY: f64 = 0.9;
const FAC_MIN: f64 = 0.2;
const FAC_MAX: f64 = 10.0;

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
) -> Result<f64, Failure> {
    *in_a_row += 1;
    if *in_a_row >= NON_FINITE_LIMIT {
        return Err(Failure::NonFinite { t });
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
) -> Result<(), Failure> {
    let steps = stats.accepted + stats.rejected;
    if steps >= tol.max_steps {
        return Err(Failure::StepLimit { t, steps });
    }
    if 0.1 * h.abs() <= f64::EPSILON * t.abs().max(span) {
        if after_non_finite {
            return Err(Failure::NonFinite { t });
        }
        return Err(Failure::StepSizeUnderflow { t, h });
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
) -> Result<(SVector<f64, S>, f64), Failure> {
    let mut f = SVector::<f64, S>::zeros();
    system.rhs(t, y, &mut f);
    if !f.iter().all(|v| v.is_finite()) {
        return Err(Failure::NonFinite { t });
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

/// Integrates from (t0, y0) to t_end, calling `observer` after every accepted step.
/// Returns y(t_end) and the step counters.
pub fn integrate<const S: usize, F: OdeSystem<S>, O: FnMut(&Step<S>)>(
    system: &F,
    t0: f64,
    t_end: f64,
    y0: SVector<f64, S>,
    tol: &Tolerances<S>,
    mut observer: O,
) -> Result<(SVector<f64, S>, Stats), Failure> {
    let span = t_end - t0;
    let mut stats = Stats::default();
    let mut y = y0;
    let mut t = t0;
    let (mut k1, mut h) = start(system, t, &y, span, tol, &mut stats)?;
    let (mut k2, mut k3, mut k4, mut k5, mut k6, mut k7) = (
        SVector::<f64, S>::zeros(),
        SVector::<f64, S>::zeros(),
        SVector::<f64, S>::zeros(),
        SVector::<f64, S>::zeros(),
        SVector::<f64, S>::zeros(),
        SVector::<f64, S>::zeros(),
    );
    let mut fac_old: f64 = 1e-4;
    let mut rejected_last = false;
    let mut non_finite_in_a_row = 0;
    let mut last_rejection_non_finite = false;
    let mut last = false;
    while !last {
        step_guard(&stats, tol, t, h, span, last_rejection_non_finite)?;
        if t + 1.01 * h >= t_end {
            h = t_end - t;
            last = true;
        }
        let y2 = y + (k1 * A21) * h;
        system.rhs(t + C2 * h, &y2, &mut k2);
        let y3 = y + (k1 * A31 + k2 * A32) * h;
        system.rhs(t + C3 * h, &y3, &mut k3);
        let y4 = y + (k1 * A41 + k2 * A42 + k3 * A43) * h;
        system.rhs(t + C4 * h, &y4, &mut k4);
        let y5 = y + (k1 * A51 + k2 * A52 + k3 * A53 + k4 * A54) * h;
        system.rhs(t + C5 * h, &y5, &mut k5);
        let y6 = y + (k1 * A61 + k2 * A62 + k3 * A63 + k4 * A64 + k5 * A65) * h;
        let t_new = if last { t_end } else { t + h };
        system.rhs(t_new, &y6, &mut k6);
        let y_new = y + (k1 * A71 + k3 * A73 + k4 * A74 + k5 * A75 + k6 * A76) * h;
        system.rhs_at_step_end(t_new, &y_new, &mut k7);
        stats.evaluations += 6;
        let error = (k1 * E1 + k3 * E3 + k4 * E4 + k5 * E5 + k6 * E6 + k7 * E7) * h;
        let err = error_norm(&error, &y, &y_new, tol);
        if !err.is_finite() {
            last_rejection_non_finite = true;
            h = retry_non_finite(&mut non_finite_in_a_row, t, h, &mut stats)?;
            last = false;
            rejected_last = true;
            continue;
        }
        non_finite_in_a_row = 0;
        let fac11 = err.powf(EXPO1);
        let fac = (fac11 / fac_old.powf(BETA) / SAFETY).clamp(1.0 / FAC_MAX, 1.0 / FAC_MIN);
        let mut h_new = h / fac;
        if err <= 1.0 {
            fac_old = err.max(1e-4);
            stats.accepted += 1;
            if rejected_last {
                h_new = h_new.min(h);
            }
            rejected_last = false;
            let ydiff = y_new - y;
            let bspl = k1 * h - ydiff;
            let step = Step {
                t_old: t,
                h,
                y: y_new,
                end_stage: y_new,
                dy: k7,
                coefficients: [
                    y,
                    ydiff,
                    bspl,
                    ydiff - k7 * h - bspl,
                    (k1 * D1 + k3 * D3 + k4 * D4 + k5 * D5 + k6 * D6 + k7 * D7) * h,
                ],
            };
            observer(&step);
            y = y_new;
            k1 = k7;
            t = t_new;
        } else {
            last_rejection_non_finite = false;
            h_new = h / (1.0 / FAC_MIN).min(fac11 / SAFETY);
            rejected_last = true;
            last = false;
            stats.rejected += 1;
        }
        h = h_new.min(span);
    }
    Ok((y, stats))
}
