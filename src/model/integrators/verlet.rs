//! Velocity Verlet (Stormer) for the arm's second-order systems (`integrator=velocity_verlet`),
//! with Zienkiewicz and Xie's local error estimate of the positions, step-size control and cubic
//! Hermite dense output; the same interface and observer as Dormand-Prince ([`super::dopri5`]).
//!
//! # Why
//! On the arm the explicit stepper's cost is set by stability at the highest elastic frequency,
//! not by the accuracy the answer needs (issue 14): Dormand-Prince is stable for h w <= 3.3 with
//! six right-hand sides per step (0.55 per evaluation), velocity Verlet for h w < 2 with one (2
//! per evaluation). It is second order, so where accuracy binds it needs more steps than a
//! fifth-order method; measured figures in docs/performance.md.
//!
//! # Step (from y = [q, v, quadratures], a = a(t, q, v))
//! ```text
//! q1 = q + h v + h^2/2 a                 positions, O(h^3) locally
//! v* = v + h a                           predicted velocity for the velocity-dependent forces
//! a1 = a(t + h, q1, v*)                  the step's one evaluation (`rhs_at_step_end`)
//! v1 = v + h/2 (a + a1)                  trapezoidal velocities and quadratures (ve)
//! ```
//! The accelerations depend on the velocities (damping, Coriolis) only through v*, whose error
//! O(h^2) enters v1 times h/2: the method stays second order. a1 is the next step's a (first
//! same as last): one evaluation per step.
//!
//! # Error control
//! The local position error is h^3/6 q''' ~ h^2/6 (a1 - a) (O. C. Zienkiewicz, Y. M. Xie, A
//! simple error estimator and adaptive time stepping procedure for dynamic analysis, Earthquake
//! Eng. Struct. Dyn. 20 (1991) 871-887), measured per position component against atol + rtol |q|
//! as in Dormand-Prince; a step is accepted when the RMS norm is <= 1. Velocities and quadratures
//! are not in the norm: they follow from the controlled positions.
//!
//! The next step is Gustafsson's PI controller for an error of order h^3 (K. Gustafsson, Control
//! theoretic techniques for stepsize selection in explicit Runge-Kutta methods, ACM TOMS 17 (1991)
//! 533-554; Hairer and Wanner, Solving ODEs II, IV.2): h 0.9 err^(-0.7/3) err_prev^(0.4/3), within
//! [0.2, 5] h (no growth right after a rejection), err_prev the last accepted step's error. Where
//! the step is bound by stability (the stiff corner), the plain controller h (0.9 / err)^(1/3)
//! oscillates about the stability limit and rejects every few steps; the PI term damps that
//! oscillation. Measured over every 32nd korayem2013 design at rtol 1e-3 (docs/model.md,
//! "Integrators and the tolerance rule"): rejections 185k -> 46k, right-hand sides per design
//! 1723 -> 1677, and a smaller error against Dormand-Prince at rtol 1e-8 (ve mean 2.0e-4 ->
//! 1.45e-4).
//!
//! An unstable step cannot pass silently: a mode with h w > 2 grows by a factor > 1 per step, and
//! its a1 - a is then of the order of w^2 |q|, so the estimate is (h w)^2/6 |q| > 0.67 |q|: above
//! any accepted rtol (at most 0.1) as soon as the mode's amplitude exceeds atol. The step is
//! rejected and h shrinks (tests/model_integrator.rs provokes it with a stiffness that jumps
//! 1000-fold under a long step). A mode below atol may grow until it reaches atol, which is the
//! tolerance's own promise.

use nalgebra::SVector;

use super::{
    error_norm, hand_over, position_tolerances, retry_non_finite, start, step_guard, Events,
    IntegrationFailure, NoEvents, OdeSystem, PiController, SpanEnd, Stats, Step, Tolerances,
};

/// Which state components are positions and where their velocities are: blocks of (position
/// start, velocity start, length). All other components are quadratures (integrals of the state,
/// trapezoidal rule, outside the error control).
pub type StateLayout = [(usize, usize, usize)];

/// Integrates from (t0, y0) to t_end, calling `observer` after every accepted step. Returns
/// y(t_end) and the step counters.
pub fn integrate<const S: usize, F: OdeSystem<S>, O: FnMut(&Step<S>)>(
    system: &F,
    t0: f64,
    t_end: f64,
    y0: SVector<f64, S>,
    tol: &Tolerances<S>,
    layout: &StateLayout,
    observer: O,
) -> Result<(SVector<f64, S>, Stats), IntegrationFailure> {
    let end = integrate_until(system, t0, t_end, y0, tol, layout, observer, NoEvents)?;
    Ok((end.y, end.stats))
}

/// `integrate` up to the first event `events` locates in an accepted step (the step cut there and
/// observed), or to t_end.
#[allow(clippy::too_many_arguments)]
pub fn integrate_until<const S: usize, F: OdeSystem<S>, O: FnMut(&Step<S>), E: Events<S>>(
    system: &F,
    t0: f64,
    t_end: f64,
    y0: SVector<f64, S>,
    tol: &Tolerances<S>,
    layout: &StateLayout,
    mut observer: O,
    mut events: E,
) -> Result<SpanEnd<S>, IntegrationFailure> {
    let span = t_end - t0;
    let mut stats = Stats::default();
    let position_tol = position_tolerances(tol, layout);
    let mut y = y0;
    let mut t = t0;
    let (mut f, mut h) = start(system, t, &y, span, tol, &mut stats)?;
    // dy/dt at the step start for the dense output: f, with the corrected velocities as the
    // positions' derivatives (f holds the predicted ones).
    let mut d = f;
    let mut f_new = SVector::<f64, S>::zeros();
    let mut error = SVector::<f64, S>::zeros();
    let mut non_finite_in_a_row = 0;
    let mut controller = PiController::new();
    let mut last = false;
    while !last {
        step_guard(&stats, tol, t, h, span, non_finite_in_a_row > 0)?;
        if t + 1.01 * h >= t_end {
            h = t_end - t;
            last = true;
        }
        let t_new = if last { t_end } else { t + h };
        // Predictor: positions to O(h^3), velocities v + h a, quadratures Euler.
        let mut y_stage = y + f * h;
        for &(p, v, n) in layout {
            for k in 0..n {
                y_stage[p + k] = y[p + k] + h * y[v + k] + 0.5 * h * h * f[v + k];
            }
        }
        system.rhs_at_step_end(t_new, &y_stage, &mut f_new);
        stats.evaluations += 1;
        // Corrector: trapezoidal velocities and quadratures; the positions stay.
        let mut y_new = y + (f + f_new) * (0.5 * h);
        let mut d_new = f_new;
        for &(p, v, n) in layout {
            for k in 0..n {
                y_new[p + k] = y_stage[p + k];
                d_new[p + k] = y_new[v + k];
                error[p + k] = h * h / 6.0 * (f_new[v + k] - f[v + k]);
            }
        }
        let err = error_norm(&error, &y, &y_new, &position_tol);
        if !err.is_finite() || !y_new.iter().all(|v| v.is_finite()) {
            h = retry_non_finite(&mut non_finite_in_a_row, t, h, &mut stats)?;
            last = false;
            controller.rejected_otherwise();
            continue;
        }
        non_finite_in_a_row = 0;
        if err <= 1.0 {
            stats.accepted += 1;
            let step = Step::hermite(t, h, y, &d, y_new, d_new, y_stage);
            if let Some(end) = hand_over(step, &mut observer, &mut events, &stats) {
                return Ok(end);
            }
            y = y_new;
            f = f_new;
            d = d_new;
            t = t_new;
            h = controller.accepted(h, err).min(span);
        } else {
            last = false;
            stats.rejected += 1;
            h = controller.rejected(h, err);
        }
    }
    Ok(SpanEnd::reached(y, t_end, stats))
}
