//! The Dormand-Prince integrator and the full-dynamics drives against exact solutions.

use flexsa::model::integrators::dopri5::integrate;
use flexsa::model::integrators::{IntegrationFailure, OdeSystem, Tolerances};
use flexsa::model::{simulate_trajectory, ArmParams};
use nalgebra::SVector;

struct Oscillator(f64);

impl OdeSystem<2> for Oscillator {
    fn rhs(&self, _t: f64, y: &SVector<f64, 2>, dy: &mut SVector<f64, 2>) {
        dy[0] = y[1];
        dy[1] = -self.0 * self.0 * y[0];
    }
}

fn tolerances(rtol: f64, atol: f64, max_steps: usize) -> Tolerances<2> {
    Tolerances {
        rtol,
        atol: SVector::from_element(atol),
        max_steps,
    }
}

/// Truth: y'' = -w^2 y, y(0) = 1, y'(0) = 0 has y = cos(w t). The end point and the dense output
/// inside every step (4th-order interpolant) follow it.
#[test]
fn oscillator_end_point_and_dense_output_are_exact() {
    let w = 7.0;
    let mut worst_dense: f64 = 0.0;
    let (y, stats) = integrate(
        &Oscillator(w),
        0.0,
        10.0,
        SVector::from([1.0, 0.0]),
        &tolerances(1e-11, 1e-13, 100_000),
        |step| {
            for theta in [0.1, 0.37, 0.5, 0.81] {
                let exact = (w * step.time(theta)).cos();
                worst_dense = worst_dense.max((step.interpolate_component(0, theta) - exact).abs());
            }
        },
    )
    .unwrap();
    let end_error = (y[0] - (w * 10.0).cos()).abs();
    println!(
        "{} steps, end error {end_error:e}, worst dense error {worst_dense:e}",
        stats.accepted
    );
    assert!(end_error < 1e-8);
    assert!(worst_dense < 1e-8);
}

struct Blowup;

impl OdeSystem<2> for Blowup {
    fn rhs(&self, t: f64, y: &SVector<f64, 2>, dy: &mut SVector<f64, 2>) {
        dy[0] = if t > 0.5 { f64::NAN } else { y[1] };
        dy[1] = 0.0;
    }
}

/// Truth: each failure comes back as its typed error, never a panic.
#[test]
fn failures_are_typed() {
    let limit = integrate(
        &Oscillator(50.0),
        0.0,
        100.0,
        SVector::from([1.0, 0.0]),
        &tolerances(1e-10, 1e-12, 50),
        |_| (),
    );
    assert!(
        matches!(limit, Err(IntegrationFailure::StepLimit { steps: 50, .. })),
        "{limit:?}"
    );
    let nan = integrate(
        &Blowup,
        0.0,
        1.0,
        SVector::from([1.0, 1.0]),
        &tolerances(1e-8, 1e-10, 10_000),
        |_| (),
    );
    match nan {
        Err(IntegrationFailure::NonFinite { t }) => assert!(t <= 0.5, "t = {t}"),
        other => panic!("expected NonFinite, got {other:?}"),
    }
}

/// Truth: with the rigid inverse-dynamics feed-forward, a rigid arm follows the reference exactly
/// and the PD terms have nothing to correct; the tracking error of a flexible arm comes from its
/// deflection, so it falls like 1/E. Checked at E x 1e2 and x 1e4 (zeta 0.5, hub inertia
/// 0.01 kg m^2): the worst joint error over four times inside the phases falls ~100x.
#[test]
fn pd_drive_tracking_error_vanishes_in_the_rigid_limit() {
    let tracking_error = |stiffening: f64| -> f64 {
        let mut p = ArmParams::default();
        p.set("drive", "pd").unwrap();
        for (name, value) in [
            ("youngs_modulus", 70e9 * stiffening),
            ("zeta", 0.5),
            ("hub1_inertia", 0.01),
            ("rtol", 1e-9),
        ] {
            p.set_value(name, value).unwrap();
        }
        let samples = simulate_trajectory(&p, &[0.2, 1.0, 1.8, 2.5]).unwrap();
        let (a, delta) = (p.accel_fraction, std::f64::consts::FRAC_PI_2);
        let mut worst: f64 = 0.0;
        for s in &samples {
            let tau = s.t / p.duration;
            let (acc, peak) = (1.0 / (a * (1.0 - a)), 1.0 / (1.0 - a));
            let norm = if tau < a {
                0.5 * acc * tau * tau
            } else if tau < 1.0 - a {
                0.5 * peak * a + peak * (tau - a)
            } else if tau < 1.0 {
                1.0 - 0.5 * acc * (1.0 - tau).powi(2)
            } else {
                1.0
            };
            for r in 0..2 {
                worst = worst.max((s.coordinates[r] - delta * norm).abs());
            }
        }
        worst
    };
    let (soft, stiff) = (tracking_error(1e2), tracking_error(1e4));
    println!("worst tracking error: E x 1e2 {soft:e} rad, E x 1e4 {stiff:e} rad");
    assert!(stiff < 1e-4, "rigid-limit tracking error {stiff:e}");
    assert!(stiff < 0.03 * soft, "tracking error must fall like 1/E");
}

struct Singular;

impl OdeSystem<2> for Singular {
    fn rhs(&self, t: f64, _y: &SVector<f64, 2>, dy: &mut SVector<f64, 2>) {
        dy[0] = 1.0 / (1.0 - t).powi(2);
        dy[1] = 0.0;
    }
}

/// Truth: y' = 1/(1 - t)^2 is singular at t = 1, so the step size must collapse there.
#[test]
fn singularity_gives_step_size_underflow() {
    let result = integrate(
        &Singular,
        0.0,
        2.0,
        SVector::from([1.0, 0.0]),
        &tolerances(1e-8, 1e-10, 1_000_000),
        |_| (),
    );
    match result {
        Err(IntegrationFailure::StepSizeUnderflow { t, .. }) => {
            assert!((t - 1.0).abs() < 1e-6, "t = {t}")
        }
        other => panic!("expected step-size underflow at t = 1, got {other:?}"),
    }
}

/// Truth: the per-step maximum search on functions with known maxima: an interior peak of
/// 1 + cos(w (theta - 0.37)) is found to round-off, a monotone step returns its end point, and a
/// step far below the running maximum is only screened.
#[test]
fn step_maximum_finds_known_peaks() {
    use flexsa::model::outputs::step_maximum;
    for (w, peak_at) in [(1.0, 0.37), (2.5, 0.9), (0.3, 0.02)] {
        let g = |theta: f64| 1.0 + (w * (theta - peak_at)).cos();
        let found = step_maximum(g(0.0), g(0.5), g(1.0), 1.5, g);
        assert!((found - 2.0).abs() < 1e-12, "w {w} peak {peak_at}: {found}");
    }
    let rising = |theta: f64| theta * theta;
    assert_eq!(step_maximum(0.0, 0.25, 1.0, 0.5, rising), 1.0);
    let below = |theta: f64| 0.1 + (theta - 0.5).powi(2) * -0.01;
    assert_eq!(
        step_maximum(below(0.0), below(0.5), below(1.0), 10.0, below),
        0.1
    );
}
