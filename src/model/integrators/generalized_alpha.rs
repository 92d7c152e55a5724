//! The generalized-alpha method for the arm's second-order systems (`integrator=generalized_alpha`):
//! implicit, second order, with numerical dissipation of the modes a step does not resolve, so
//! that its step is set by the accuracy of the motion that carries the outputs, not by the
//! stability of the stiffest mode (issue 30). Same interface, layout and observer as velocity
//! Verlet ([`super::verlet`]).
//!
//! # Step (Chung and Hulbert's method in Arnold and Bruls' form for M(q) q'' = f(q, q', t))
//! q'' = a(t, q, v) are the true accelerations, `acc` the method's acceleration-like variable:
//! ```text
//! (1 - alpha_m) acc1 + alpha_m acc0 = (1 - alpha_f) a1 + alpha_f a0
//! q1 = q0 + h v0 + h^2 ((1/2 - beta) acc0 + beta acc1)
//! v1 = v0 + h ((1 - gamma) acc0 + gamma acc1)
//! a1 = a(t + h, q1, v1)                    solved for a1 by Newton's method
//! ```
//! (M. Arnold, O. Bruls, Convergence of the generalized-alpha scheme for constrained mechanical
//! systems, Multibody Syst. Dyn. 18 (2007) 185-202; J. Chung, G. M. Hulbert, J. Appl. Mech. 60
//! (1993) 371-375.) With the spectral radius at infinity rho: alpha_m = (2 rho - 1)/(rho + 1),
//! alpha_f = rho/(rho + 1), gamma = 1/2 + alpha_f - alpha_m, beta = (gamma + 1/2)^2 / 4: second
//! order, unconditionally stable on the linear part, and a mode with h w >> 1 is multiplied by
//! rho per step. Quadratures (ve) use the trapezoidal rule on the end points.
//!
//! # Newton's method
//! The unknown is a1 (the position components' accelerations). The iteration matrix
//! I - beta' J_q - gamma' J_v (beta' = h^2 beta (1 - alpha_f)/(1 - alpha_m), gamma' likewise with
//! h gamma) comes from the Jacobians J_q = da/dq, J_v = da/dv, by forward differences (2 P + 1
//! right-hand sides for P positions), kept across steps and refreshed after a step that
//! contracted by less than `SLOW_CONTRACTION` per iteration or failed to converge: the stiff part
//! of the arm (bending stiffness, gear springs, damping) is linear, so an old Jacobian still
//! solves it in one or two iterations. The matrix (P x P, LU with partial pivoting) is
//! refactored when the step shrinks or grows by more than `REFACTOR_RATIO`; a step the controller
//! would grow by less keeps the factored size. The iteration stops when Hairer and Wanner's
//! estimate of the corrected iterate's distance from the solution, in positions, is below
//! `NEWTON_TOL` of the error tolerance. The step ends at that iterate, whose accelerations are the
//! step's (not those of the last right-hand side, which differ by the residual that the stiff
//! modes amplify); the torques and stresses the observer reads come from the last right-hand
//! side, at a state within that distance.
//!
//! # Error control
//! The local position error of the Newmark family, (beta - 1/6) h^2 (acc1 - acc0)
//! (Zienkiewicz and Xie's estimate, as in velocity Verlet), against atol + rtol |q|, with the same
//! PI step controller as velocity Verlet. A mode the step does not resolve enters acc with the
//! amplitude it has left after the dissipation, so while a stiff mode still carries more than
//! the tolerance the step resolves it.
//!
//! # Measured (docs/model.md, "Stiff gears")
//! Mid design, prescribed drive, geometrically exact, rtol 1e-6: gears of 1e7 and 1e9 N m/rad in
//! 18,269 and 19,218 right-hand sides, where Dormand-Prince needs 5.46 million and does not
//! finish; the rigid arm in about as many as Dormand-Prince. The harmonic-drive study at N = 64
//! takes 18.6 s at rtol 1e-6 against 774 s for Dormand-Prince at rtol 1e-8 (stability-bound at
//! any rtol), but its dissipation needs rtol 1e-6 there.

use nalgebra::{SMatrix, SVector};

use super::{
    error_norm, hand_over, position_tolerances, retry_non_finite, start, step_guard, Events,
    IntegrationFailure, NoEvents, OdeSystem, PiController, SpanEnd, StateLayout, Stats, Step,
    Tolerances,
};

/// Spectral radius at infinite step of the method: a mode far above 1/h is multiplied by this
/// per step. Chosen, not tuned: enough dissipation to clear a stiff gear's ringing in a few
/// steps, little enough that the resolved modes keep their amplitude (the oscillator test).
pub const RHO_INFINITY: f64 = 0.8;

/// Newton iterations per attempt before the Jacobian is refreshed (or, when it is fresh, the
/// step shrunk).
const NEWTON_MAX: usize = 6;
/// Accepted distance of the Newton iterate from the solution, in units of the error tolerance.
const NEWTON_TOL: f64 = 0.01;
/// Contraction per iteration above which the Jacobian is refreshed after the step.
const SLOW_CONTRACTION: f64 = 0.3;
/// Growth of the step up to which the factored size is kept; a smaller step, or a larger growth,
/// refactors the matrix.
const REFACTOR_RATIO: f64 = 1.25;

/// The method's coefficients at spectral radius `rho`.
#[derive(Clone, Copy, Debug)]
struct Coefficients {
    alpha_m: f64,
    alpha_f: f64,
    beta: f64,
    gamma: f64,
}

impl Coefficients {
    fn new(rho: f64) -> Coefficients {
        let alpha_m = (2.0 * rho - 1.0) / (rho + 1.0);
        let alpha_f = rho / (rho + 1.0);
        let gamma = 0.5 + alpha_f - alpha_m;
        Coefficients {
            alpha_m,
            alpha_f,
            beta: 0.25 * (gamma + 0.5).powi(2),
            gamma,
        }
    }
}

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
    let c = Coefficients::new(RHO_INFINITY);
    let span = t_end - t0;
    let mut stats = Stats::default();
    let position_tol = position_tolerances(tol, layout);
    let mut is_velocity = [false; S];
    for &(_, v, n) in layout {
        is_velocity[v..v + n].iter_mut().for_each(|x| *x = true);
    }
    let mut y = y0;
    let mut t = t0;
    let (mut f, mut h) = start(system, t, &y, span, tol, &mut stats)?;
    // The method's acceleration variable, in the velocity components (the true accelerations at
    // a restart).
    let mut acc = f;
    // The accelerations of the step before, for the predictor.
    let mut f_prev = f;
    let mut h_prev = 0.0;
    // da/dy of the position and velocity columns, rows at the velocity components.
    let mut jacobian = SMatrix::<f64, S, S>::zeros();
    let mut jacobian_fresh = false;
    let mut have_jacobian = false;
    // The iteration matrix's LU factors on the P velocity components (compacted to the top-left
    // P x P of a stack matrix), and whether it was regular.
    let mut matrix = SMatrix::<f64, S, S>::zeros();
    let mut pivots = [0usize; S];
    let mut inverse: Option<bool> = None;
    let mut unknowns = [0usize; S];
    let mut position_of = [0usize; S];
    let mut count = 0;
    for &(p, v, n) in layout {
        for k in 0..n {
            unknowns[count] = v + k;
            position_of[v + k] = p + k;
            count += 1;
        }
    }
    let mut h_factored = 0.0;
    let mut f_new = SVector::<f64, S>::zeros();
    let mut probe = SVector::<f64, S>::zeros();
    let mut error = SVector::<f64, S>::zeros();
    let mut non_finite_in_a_row = 0;
    let mut controller = PiController::new();
    // eta of the last converged step (Hairer's start value for the first).
    let mut eta_last = 1.0f64;
    let mut last = false;
    let blend = (1.0 - c.alpha_f) / (1.0 - c.alpha_m);
    while !last {
        step_guard(&stats, tol, t, h, span, non_finite_in_a_row > 0)?;
        if t + 1.01 * h >= t_end {
            h = t_end - t;
            last = true;
        }
        if !have_jacobian {
            jacobian_at(system, t, &y, layout, &mut jacobian, &mut probe, &mut stats);
            have_jacobian = true;
            jacobian_fresh = true;
            inverse = None;
        }
        // Keep h at the factored size while the controller asks for a little more.
        if inverse.is_some() {
            let ratio = h / h_factored;
            if !last && (1.0..=REFACTOR_RATIO).contains(&ratio) {
                h = h_factored;
            } else if ratio != 1.0 {
                inverse = None;
            }
        }
        let t_new = if last { t_end } else { t + h };
        let beta_h = h * h * c.beta * blend;
        let gamma_h = h * c.gamma * blend;
        if inverse.is_none() {
            // G = I - beta' J_q - gamma' J_v on the velocity components, compacted to P x P.
            for (r, &row) in unknowns[..count].iter().enumerate() {
                for (k, &column) in unknowns[..count].iter().enumerate() {
                    let position = position_of[column];
                    matrix[(r, k)] = f64::from(u8::from(r == k))
                        - beta_h * jacobian[(row, position)]
                        - gamma_h * jacobian[(row, column)];
                }
            }
            inverse = Some(lu_in_place(&mut matrix, &mut pivots, count));
            h_factored = h;
        }
        let factored = inverse.expect("factored above");
        // The part of q1, v1 that does not depend on a1.
        let mut base = y;
        for &(p, v, n) in layout {
            for k in 0..n {
                let acc_part = (c.alpha_f * f[v + k] - c.alpha_m * acc[v + k]) / (1.0 - c.alpha_m);
                base[p + k] = y[p + k]
                    + h * y[v + k]
                    + h * h * ((0.5 - c.beta) * acc[v + k] + c.beta * acc_part);
                base[v + k] = y[v + k] + h * ((1.0 - c.gamma) * acc[v + k] + c.gamma * acc_part);
            }
        }
        // Predictor: the accelerations extrapolated linearly.
        let mut a1 = f;
        if h_prev > 0.0 {
            for &(_, v, n) in layout {
                for k in 0..n {
                    a1[v + k] = f[v + k] + (f[v + k] - f_prev[v + k]) * (h / h_prev);
                }
            }
        }
        let mut state = base;
        let mut converged = false;
        let mut size_prev = f64::INFINITY;
        let mut diverged = false;
        let mut eta = eta_last.max(f64::EPSILON).powf(0.8);
        let mut contraction = 0.0;
        for iteration in 0..NEWTON_MAX {
            for &(p, v, n) in layout {
                for k in 0..n {
                    state[p + k] = base[p + k] + beta_h * a1[v + k];
                    state[v + k] = base[v + k] + gamma_h * a1[v + k];
                }
            }
            system.rhs_at_step_end(t_new, &state, &mut f_new);
            stats.evaluations += 1;
            let mut residual = SVector::<f64, S>::zeros();
            for i in 0..S {
                if is_velocity[i] {
                    residual[i] = f_new[i] - a1[i];
                }
            }
            if !residual.iter().all(|r| r.is_finite()) {
                diverged = true;
                break;
            }
            let mut delta = SVector::<f64, S>::zeros();
            if factored {
                let mut rhs = [0.0; S];
                for (r, &row) in unknowns[..count].iter().enumerate() {
                    rhs[r] = residual[row];
                }
                lu_solve(&matrix, &pivots, count, &mut rhs);
                for (r, &row) in unknowns[..count].iter().enumerate() {
                    delta[row] = rhs[r];
                }
            } else {
                // A singular matrix (no such arm seen) leaves fixed-point iteration, whose
                // failure to converge shrinks the step.
                delta = residual;
            }
            // The correction's size in positions, in tolerance units.
            let mut shift = SVector::<f64, S>::zeros();
            for &(p, v, n) in layout {
                for k in 0..n {
                    shift[p + k] = beta_h * delta[v + k];
                }
            }
            let size = error_norm(&shift, &y, &state, &position_tol);
            // Hairer and Wanner's stopping rule (Solving ODEs II, IV.8): the distance of the
            // corrected iterate from the solution is about eta |delta|, eta = theta / (1 - theta)
            // with theta the contraction, from the step before at the first iteration.
            if iteration > 0 {
                contraction = size / size_prev;
                if contraction >= 1.0 {
                    diverged = true;
                    break;
                }
                eta = contraction / (1.0 - contraction);
            }
            a1 += delta;
            if eta * size <= NEWTON_TOL {
                converged = true;
                break;
            }
            size_prev = size;
        }
        if !converged {
            controller.rejected_otherwise();
            last = false;
            eta_last = 1.0;
            if diverged && !f_new.iter().all(|v| v.is_finite()) {
                h = retry_non_finite(&mut non_finite_in_a_row, t, h, &mut stats)?;
                inverse = None;
                continue;
            }
            stats.rejected += 1;
            if jacobian_fresh {
                h *= 0.5;
                inverse = None;
            } else {
                have_jacobian = false;
            }
            continue;
        }
        non_finite_in_a_row = 0;
        eta_last = eta;
        if contraction > SLOW_CONTRACTION {
            // Converged, but slowly: a new Jacobian at the next step's start.
            have_jacobian = false;
        }
        // The step ends at the corrected iterate: positions and velocities from it (a shift
        // below NEWTON_TOL of the tolerance from the state last evaluated, whose torques the
        // system keeps), and its accelerations, not f_new's, which differ by the residual that
        // the stiff modes amplify.
        for &(p, v, n) in layout {
            for k in 0..n {
                state[p + k] = base[p + k] + beta_h * a1[v + k];
                state[v + k] = base[v + k] + gamma_h * a1[v + k];
                f_new[p + k] = state[v + k];
                f_new[v + k] = a1[v + k];
            }
        }
        let mut acc_new = acc;
        let mut y_new = y + (f + f_new) * (0.5 * h);
        for &(p, v, n) in layout {
            for k in 0..n {
                acc_new[v + k] = ((1.0 - c.alpha_f) * f_new[v + k] + c.alpha_f * f[v + k]
                    - c.alpha_m * acc[v + k])
                    / (1.0 - c.alpha_m);
                y_new[p + k] = state[p + k];
                y_new[v + k] = state[v + k];
                error[p + k] = (c.beta - 1.0 / 6.0) * h * h * (acc_new[v + k] - acc[v + k]);
            }
        }
        let err = error_norm(&error, &y, &y_new, &position_tol);
        if !err.is_finite() {
            h = retry_non_finite(&mut non_finite_in_a_row, t, h, &mut stats)?;
            last = false;
            controller.rejected_otherwise();
            inverse = None;
            continue;
        }
        if err <= 1.0 {
            stats.accepted += 1;
            let step = Step::hermite(t, h, y, &f, y_new, f_new, y_new);
            if let Some(end) = hand_over(step, &mut observer, &mut events, &stats) {
                return Ok(end);
            }
            f_prev = f;
            h_prev = h;
            y = y_new;
            f = f_new;
            acc = acc_new;
            t = t_new;
            jacobian_fresh = false;
            h = controller.accepted(h, err).min(span);
        } else {
            last = false;
            stats.rejected += 1;
            h = controller.rejected(h, err);
        }
    }
    Ok(SpanEnd::reached(y, t_end, stats))
}

/// LU factorisation with partial pivoting of the leading n x n block of `a`, in place (Golub and
/// Van Loan, Algorithm 3.4.1); false if singular. Hand-written because nalgebra's LU needs a
/// dimension known to its type system, and the padded S x S inverse it would leave costs
/// (S / P)^3 = 8x more per factorisation than the P x P block that holds the unknowns.
fn lu_in_place<const S: usize>(
    a: &mut SMatrix<f64, S, S>,
    pivots: &mut [usize; S],
    n: usize,
) -> bool {
    for k in 0..n {
        let (mut p, mut largest) = (k, a[(k, k)].abs());
        for i in k + 1..n {
            if a[(i, k)].abs() > largest {
                (p, largest) = (i, a[(i, k)].abs());
            }
        }
        if largest == 0.0 || !largest.is_finite() {
            return false;
        }
        pivots[k] = p;
        if p != k {
            a.swap_rows(p, k);
        }
        let pivot = a[(k, k)];
        for i in k + 1..n {
            let factor = a[(i, k)] / pivot;
            a[(i, k)] = factor;
            for j in k + 1..n {
                a[(i, j)] -= factor * a[(k, j)];
            }
        }
    }
    true
}

/// Solves with the factors of `lu_in_place`, overwriting b (its first n entries).
fn lu_solve<const S: usize>(
    a: &SMatrix<f64, S, S>,
    pivots: &[usize; S],
    n: usize,
    b: &mut [f64; S],
) {
    for (k, &pivot) in pivots[..n].iter().enumerate() {
        b.swap(k, pivot);
    }
    for i in 0..n {
        for j in 0..i {
            b[i] -= a[(i, j)] * b[j];
        }
    }
    for i in (0..n).rev() {
        for j in i + 1..n {
            b[i] -= a[(i, j)] * b[j];
        }
        b[i] /= a[(i, i)];
    }
}

/// da/dq and da/dv at (t, y) by forward differences, into the velocity rows of `jacobian`: 2 P + 1
/// right-hand sides (the base point evaluated anew: the step's own accelerations are the Newton
/// iterate's, which differ from a(t, y) by the residual).
fn jacobian_at<const S: usize, F: OdeSystem<S>>(
    system: &F,
    t: f64,
    y: &SVector<f64, S>,
    layout: &StateLayout,
    jacobian: &mut SMatrix<f64, S, S>,
    probe: &mut SVector<f64, S>,
    stats: &mut Stats,
) {
    let mut f = SVector::<f64, S>::zeros();
    system.rhs(t, y, &mut f);
    stats.evaluations += 1;
    let mut perturbed = *y;
    for &(p, v, n) in layout {
        for column in (p..p + n).chain(v..v + n) {
            let step = f64::EPSILON.sqrt() * y[column].abs().max(1e-6);
            perturbed[column] = y[column] + step;
            system.rhs(t, &perturbed, probe);
            stats.evaluations += 1;
            perturbed[column] = y[column];
            for &(_, rows, m) in layout {
                for row in rows..rows + m {
                    jacobian[(row, column)] = (probe[row] - f[row]) / step;
                }
            }
        }
    }
}
