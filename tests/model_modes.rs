//! Mode shapes, modal integrals, profiles and thread safety against closed forms.

use flexsa::model::modes::{cantilever_root, ModeShape};
use flexsa::model::params::ProfileKind;
use flexsa::model::profile::Profile;
use flexsa::model::quadrature::integrate_over;
use flexsa::model::{simulate, ArmParams};
use rayon::prelude::*;

/// Truth: roots of 1 + cos b cosh b = 0 as tabulated (Blevins, Formulas for Natural Frequency
/// and Mode Shape, Table 8-1), and the asymptote (2j - 1) pi / 2.
#[test]
fn cantilever_roots_match_tables() {
    let table = [
        1.87510407,
        4.69409113,
        7.85475744,
        10.99554073,
        14.13716839,
        17.27875953,
    ];
    for (j, &b) in table.iter().enumerate() {
        let root = cantilever_root(j + 1);
        assert!((root - b).abs() < 1e-8, "b_{} = {root}", j + 1);
        assert!((1.0 + root.cos() * root.cosh()).abs() < 1e-12 * root.cosh());
    }
    let b10 = cantilever_root(10);
    assert!((b10 - 19.0 * std::f64::consts::PI / 2.0).abs() < 1e-7);
}

/// Truth: with the unnormalised shapes, phi(0) = phi'(0) = 0 (clamped),
/// phi''(L) = phi'''(L) = 0 (free; phi''' checked by differences), phi(L) = 2 (-1)^(j+1),
/// int phi_j phi_k = L delta_jk, int phi''^2 = b^4 / L^3, int x phi = 2 L^2 / b^2.
#[test]
fn mode_shapes_satisfy_clamped_free_conditions_and_closed_form_integrals() {
    let length = 0.8;
    for j in 1..=6 {
        let s = ModeShape::new(j, length);
        let b = s.beta;
        assert!(s.value(0.0).abs() < 1e-12 && s.slope(0.0).abs() < 1e-10);
        assert!(s.curvature(length).abs() < 1e-9 * (b / length).powi(2));
        let h = 1e-5;
        let third = (s.curvature(length) - s.curvature(length - h)) / h;
        assert!(
            third.abs() < 1e-3 * (b / length).powi(3),
            "phi''' at tip {third}"
        );
        let sign = if j % 2 == 1 { 2.0 } else { -2.0 };
        assert!(
            (s.value(length) - sign).abs() < 1e-10,
            "phi_{j}(L) = {}",
            s.value(length)
        );
        for k in 1..=6 {
            let t = ModeShape::new(k, length);
            let integral = integrate_over(length, |x| s.value(x) * t.value(x));
            let expected = if j == k { length } else { 0.0 };
            assert!(
                (integral - expected).abs() < 1e-12,
                "int phi_{j} phi_{k} = {integral}"
            );
        }
        let bending = integrate_over(length, |x| s.curvature(x).powi(2));
        assert!((bending - b.powi(4) / length.powi(3)).abs() < 1e-11 * bending);
        let moment = integrate_over(length, |x| x * s.value(x));
        assert!((moment - 2.0 * length * length / (b * b)).abs() < 1e-12);
    }
}

/// Truth: the default trapezoid, peak 0.98175 rad/s and 2.4544 rad/s^2; rest to rest,
/// continuous angle and rate at every breakpoint; cycloidal/quintic end at rest with zero
/// acceleration.
#[test]
fn profiles_match_their_definitions() {
    let p = ArmParams::default();
    let profile = Profile::new(&p);
    let (segments, count) = profile.segments();
    assert_eq!(count, 4);
    let accel = profile.eval(0.1, segments[0].piece);
    let cruise = profile.eval(1.0, segments[1].piece);
    assert!((accel.accel[0] - 2.4544).abs() < 1e-4);
    assert!((cruise.rate[0] - 0.98175).abs() < 1e-5);
    for w in segments[..count].windows(2) {
        let left = profile.eval(w[0].end, w[0].piece);
        let right = profile.eval(w[1].start, w[1].piece);
        assert!((left.angle[0] - right.angle[0]).abs() < 1e-14);
        assert!((left.rate[0] - right.rate[0]).abs() < 1e-14);
    }
    let end = profile.eval(2.0, segments[2].piece);
    assert!(
        (end.angle[1] - std::f64::consts::FRAC_PI_2).abs() < 1e-14 && end.rate[1].abs() < 1e-14
    );
    for kind in [ProfileKind::Cycloidal, ProfileKind::Quintic] {
        let mut q = p.clone();
        q.profile = kind;
        let profile = Profile::new(&q);
        let (segments, count) = profile.segments();
        assert_eq!(count, 2);
        let end = profile.eval(2.0, segments[0].piece);
        assert!((end.angle[0] - std::f64::consts::FRAC_PI_2).abs() < 1e-14);
        assert!(end.rate[0].abs() < 1e-14 && end.accel[0].abs() < 1e-12);
        let mid = profile.eval(1.0, segments[0].piece);
        assert!((mid.angle[0] - std::f64::consts::FRAC_PI_4).abs() < 1e-14);
    }
}

/// Truth: results are a pure function of the design: the same on any thread, in any order.
#[test]
fn simulate_is_reproducible_across_threads() {
    let designs: Vec<ArmParams> = (0..8)
        .map(|i| {
            let mut p = ArmParams::default();
            p.set_value("L1", 0.3 + 0.1 * i as f64).unwrap();
            p.set_value("T2", 0.002 + 0.0002 * i as f64).unwrap();
            p.set_value("rtol", 1e-6).unwrap();
            p
        })
        .collect();
    let serial: Vec<_> = designs.iter().map(|p| simulate(p).unwrap()).collect();
    let parallel: Vec<_> = designs
        .par_iter()
        .rev()
        .map(|p| simulate(p).unwrap())
        .collect();
    for (a, b) in serial.iter().zip(parallel.iter().rev()) {
        assert_eq!(a.ve.to_bits(), b.ve.to_bits());
        assert_eq!(a.md.to_bits(), b.md.to_bits());
        assert_eq!(a.peak_torque[0].to_bits(), b.peak_torque[0].to_bits());
    }
}
