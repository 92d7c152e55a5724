//! The second-order integrators (`model::integrators::verlet`, `model::integrators::generalized_alpha`)
//! against exact solutions, and their error control against a provoked instability (with
//! Dormand-Prince).

use flexsa::model::integrators::{
    dopri5, generalized_alpha, verlet, IntegrationFailure, OdeSystem, StateLayout, Stats, Step,
    Tolerances,
};
use flexsa::model::{simulate_with_stats, ArmParams};
use nalgebra::SVector;

/// y = [q, v, e]: q'' = -w^2 q - 2 zeta w q' with w = `frequency(t)`, and e' = q^2.
struct Oscillator<F: Fn(f64) -> f64> {
    frequency: F,
    zeta: f64,
}

impl<F: Fn(f64) -> f64> OdeSystem<3> for Oscillator<F> {
    fn rhs(&self, t: f64, y: &SVector<f64, 3>, dy: &mut SVector<f64, 3>) {
        let w = (self.frequency)(t);
        dy[0] = y[1];
        dy[1] = -w * w * y[0] - 2.0 * self.zeta * w * y[1];
        dy[2] = y[0] * y[0];
    }
}

const LAYOUT: &StateLayout = &[(0, 1, 1)];

fn tolerances(rtol: f64) -> Tolerances<3> {
    Tolerances {
        rtol,
        atol: SVector::from_element(1e-12),
        max_steps: 10_000_000,
    }
}

/// One of the integrators by its `integrator=` name.
fn integrate<O: FnMut(&Step<3>)>(
    method: &str,
    system: &impl OdeSystem<3>,
    t_end: f64,
    y0: SVector<f64, 3>,
    tol: &Tolerances<3>,
    observer: O,
) -> Result<(SVector<f64, 3>, Stats), IntegrationFailure> {
    match method {
        "velocity_verlet" => verlet::integrate(system, 0.0, t_end, y0, tol, LAYOUT, observer),
        "generalized_alpha" => {
            generalized_alpha::integrate(system, 0.0, t_end, y0, tol, LAYOUT, observer)
        }
        "dopri5" => dopri5::integrate(system, 0.0, t_end, y0, tol, observer),
        _ => unreachable!("{method}"),
    }
}

/// The damped oscillator's exact solution from q(0) = 1, q'(0) = 0.
fn damped(w: f64, zeta: f64, t: f64) -> f64 {
    let wd = w * (1.0 - zeta * zeta).sqrt();
    (-zeta * w * t).exp() * ((wd * t).cos() + zeta * w / wd * (wd * t).sin())
}

/// Truth: the damped oscillator's closed form, for both second-order methods. The end point and
/// the dense output (cubic Hermite) converge at second order: 100x tighter rtol cuts the error by
/// 100^(2/3) = 21.5 (more than 10 asserted), and the error is below 50 rtol^(2/3) (the 2/3 power:
/// local error h^3 ~ rtol, global h^2). Velocity Verlet takes one right-hand side per step.
#[test]
fn damped_oscillator_converges_at_second_order() {
    let (w, zeta, t_end) = (7.0, 0.02, 10.0);
    let system = Oscillator {
        frequency: |_| w,
        zeta,
    };
    for method in ["velocity_verlet", "generalized_alpha"] {
        let mut errors = Vec::new();
        for rtol in [1e-4, 1e-6] {
            let mut worst_dense: f64 = 0.0;
            let (y, stats) = integrate(
                method,
                &system,
                t_end,
                SVector::from([1.0, 0.0, 0.0]),
                &tolerances(rtol),
                |step| {
                    for theta in [0.25, 0.5, 0.75] {
                        let exact = damped(w, zeta, step.time(theta));
                        let error = (step.interpolate_component(0, theta) - exact).abs();
                        worst_dense = worst_dense.max(error);
                    }
                },
            )
            .unwrap();
            let end = (y[0] - damped(w, zeta, t_end)).abs();
            println!(
                "{method} rtol {rtol:e}: {} steps, {} evaluations, end error {end:e}, dense {worst_dense:e}",
                stats.accepted, stats.evaluations
            );
            if method == "velocity_verlet" {
                assert_eq!(stats.evaluations, stats.accepted + stats.rejected + 2);
            }
            let bound = 50.0 * rtol.powf(2.0 / 3.0);
            assert!(
                end < bound && worst_dense < bound,
                "{method}: {end:e} {worst_dense:e}"
            );
            errors.push(end.max(worst_dense));
        }
        assert!(errors[0] / errors[1] > 10.0, "{method}: {errors:?}");
    }
}

/// Truth: stability. The stiffness jumps a million-fold (w 10 -> 10^4 rad/s) at t = 0.5 s, when
/// the controller runs steps of about 2e-3 s, i.e. h w = 20 after the jump, ten times Verlet's
/// stability limit h w < 2. Every such step must be rejected: the solution stays within the
/// oscillator's energy bound, |q| <= A = sqrt(q^2 + (q'/w)^2) at the jump (1 % allowed), and
/// the run ends with an amplitude between 0.8 A and 1.01 A: not blown up, and not damped away
/// either (a method that killed the fast mode would also stay bounded). At rtol 1e-3 over the
/// 1200 variable steps after the jump Verlet's amplitude drifts by 9 %, the tolerance's order.
/// Dormand-Prince gets the same test, and so does the implicit generalized-alpha method, which is
/// stable at any h w but would damp the fast mode away (by 0.8 per step at h w >> 1): its error
/// estimate must see a fast mode above the tolerance and resolve it.
#[test]
fn a_provoked_instability_is_rejected_not_integrated() {
    let jump = 0.5;
    let (w1, w2) = (10.0, 1e4);
    let system = Oscillator {
        frequency: |t: f64| if t < jump { w1 } else { w2 },
        zeta: 0.0,
    };
    // Exact: cos(w1 t) up to the jump, then the w2 oscillation through (q, q') there.
    let (qj, vj) = ((w1 * jump).cos(), -w1 * (w1 * jump).sin());
    let bound = (qj * qj + (vj / w2).powi(2)).sqrt();
    let exact_end = |t: f64| qj * (w2 * (t - jump)).cos() + vj / w2 * (w2 * (t - jump)).sin();
    let t_end = 0.52;
    for method in ["velocity_verlet", "dopri5", "generalized_alpha"] {
        let mut largest_after: f64 = 0.0;
        let mut step_before = 0.0;
        let observer = |step: &Step<3>| {
            if step.t_old >= jump {
                largest_after = largest_after.max(step.y[0].abs());
            } else if step.t_old > 0.3 {
                step_before = f64::max(step_before, step.h);
            }
        };
        let tol = tolerances(1e-3);
        let y0 = SVector::from([1.0, 0.0, 0.0]);
        // The jump is not a breakpoint: the integrators meet it inside a step.
        let (y, stats) = integrate(method, &system, t_end, y0, &tol, observer).unwrap();
        println!(
            "{method}: largest step over [0.3, 0.5) s {step_before:e} s (h w2 = {:.1}), {} accepted, {} rejected, largest |q| after {largest_after:e} (bound {bound:e}), end {:e} vs exact {:e}",
            step_before * w2,
            stats.accepted,
            stats.rejected,
            y[0],
            exact_end(t_end)
        );
        assert!(step_before * w2 > 10.0, "the test must provoke h w >> 2");
        assert!(stats.rejected > 0);
        assert!(
            largest_after <= 1.01 * bound,
            "{largest_after:e} > {bound:e}"
        );
        let amplitude = (y[0] * y[0] + (y[1] / w2).powi(2)).sqrt();
        assert!(
            (0.8..=1.01).contains(&(amplitude / bound)),
            "{amplitude:e} {bound:e}"
        );
    }
}

/// Truth: Dormand-Prince at rtol 1e-10 on the same arm designs. Velocity Verlet at the shipped
/// rtol (1e-3) gives ve and md within 1 % on the stiff corner, the mid design and the floppy
/// corner of the korayem2013 range (the geometrically exact formulation, prescribed drive), with
/// fewer right-hand sides on each.
#[test]
fn arm_outputs_agree_with_dopri5() {
    for (length, thickness, width) in [(0.2, 0.004, 0.07), (0.8, 0.0025, 0.055), (1.4, 0.001, 0.04)]
    {
        let mut p = ArmParams::default();
        p.set("formulation", "geometrically_exact").unwrap();
        for link in ["1", "2"] {
            p.set_value(&format!("L{link}"), length).unwrap();
            p.set_value(&format!("T{link}"), thickness).unwrap();
            p.set_value(&format!("W{link}"), width).unwrap();
        }
        p.set_value("rtol", 1e-10).unwrap();
        let (reference, dp) = simulate_with_stats(&p).unwrap();
        p.set("integrator", "velocity_verlet").unwrap();
        p.set_value("rtol", 1e-3).unwrap();
        let (o, vv) = simulate_with_stats(&p).unwrap();
        let (ve, md) = (o.ve / reference.ve - 1.0, o.md / reference.md - 1.0);
        println!(
            "L {length}: ve {ve:e}, md {md:e}; evaluations {} (dopri5 at 1e-10: {})",
            vv.rhs_evaluations, dp.rhs_evaluations
        );
        assert!(ve.abs() < 1e-2 && md.abs() < 1e-2);
        assert!(vv.rhs_evaluations < dp.rhs_evaluations);
    }
}
