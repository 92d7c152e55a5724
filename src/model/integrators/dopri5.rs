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

use super::{
    error_norm, hand_over, retry_non_finite, start, step_guard, Events, IntegrationFailure,
    NoEvents, OdeSystem, SpanEnd, Stats, Step, Tolerances,
};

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
/// Integrates from (t0, y0) to t_end, calling `observer` after every accepted step.
/// Returns y(t_end) and the step counters.
pub fn integrate<const S: usize, F: OdeSystem<S>, O: FnMut(&Step<S>)>(
    system: &F,
    t0: f64,
    t_end: f64,
    y0: SVector<f64, S>,
    tol: &Tolerances<S>,
    observer: O,
) -> Result<(SVector<f64, S>, Stats), IntegrationFailure> {
    let end = integrate_until(system, t0, t_end, y0, tol, observer, NoEvents)?;
    Ok((end.y, end.stats))
}

/// `integrate` up to the first event `events` locates in an accepted step (the step cut there and
/// observed), or to t_end.
pub fn integrate_until<const S: usize, F: OdeSystem<S>, O: FnMut(&Step<S>), E: Events<S>>(
    system: &F,
    t0: f64,
    t_end: f64,
    y0: SVector<f64, S>,
    tol: &Tolerances<S>,
    mut observer: O,
    mut events: E,
) -> Result<SpanEnd<S>, IntegrationFailure> {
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
            let step = Step::new(
                t,
                h,
                y_new,
                y_new,
                [
                    y,
                    ydiff,
                    bspl,
                    ydiff - k7 * h - bspl,
                    (k1 * D1 + k3 * D3 + k4 * D4 + k5 * D5 + k6 * D6 + k7 * D7) * h,
                ],
            );
            if let Some(end) = hand_over(step, &mut observer, &mut events, &stats) {
                return Ok(end);
            }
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
    Ok(SpanEnd::reached(y, t_end, stats))
}
