//! Root bending stress (issue 8, part 4): sigma_i = E (T_i/2) |curvature at link i's root|.

use flexsa::model::{simulate, ArmParams};

/// A joint-locked arm (theta2 held at 0) swung slowly: a cycloidal 9 deg turn of joint 1 in
/// 40 s, so the loading (2 pi/40 = 0.16 rad/s) is far below the first natural frequency
/// (20 rad/s) and the response is quasi-static: the start-up transient (the cycloid's jerk jumps
/// at t = 0) is ~0.16/20 of the static response and decays with 5 % damping; measured, the
/// deviation of link 1's stress falls 1.7 %, 0.47 %, 0.07 % for turns of 10, 20, 40 s. Truth: statics of the cantilever under the inertial load
/// q(x) = m alpha x of the peak angular acceleration alpha = 2 pi Delta / T^2 (centrifugal loads
/// are axial: at the peak rate 8e-3 rad/s their stiffening is ~1e-7 of the bending stiffness): the root moment of link 1 is
/// int_0^L m alpha x^2 dx = m alpha L^3/3 (L = L1 + L2), that of link 2 is
/// int_L1^L m alpha x (x - L1) dx, and sigma = M (T/2) / I.
fn quasi_static_case(formulation: &str, basis: &str, modes: usize) -> [f64; 2] {
    let mut p = ArmParams::default();
    for (name, value) in [
        ("L1", "0.4"),
        ("L2", "0.4"),
        ("theta_end", "9,0"),
        // The static root stress is ~200 Pa: the default atol (1e-12 m) would let ~0.1 Pa of
        // error-control noise into the stiff high modes, whose curvature weight grows as b^2.
        ("atol", "1e-15"),
        ("profile", "cycloidal"),
        ("duration", "40"),
        ("settle", "0"),
        ("zeta", "0.05"),
        ("formulation", formulation),
        ("basis", basis),
    ] {
        p.set(name, value).unwrap();
    }
    p.modes = modes;
    let out = simulate(&p).unwrap();
    let (l1, l) = (0.4, 0.8);
    let mass_per_length = p.density * p.width1 * p.thickness1;
    let inertia = p.width1 * p.thickness1.powi(3) / 12.0;
    let alpha = 2.0 * std::f64::consts::PI * 9f64.to_radians() / 40.0f64.powi(2);
    let moment1 = mass_per_length * alpha * l * l * l / 3.0;
    let moment2 =
        mass_per_length * alpha * ((l * l * l - l1 * l1 * l1) / 3.0 - l1 * (l * l - l1 * l1) / 2.0);
    let exact = [moment1, moment2].map(|m| m * 0.5 * p.thickness1 / inertia);
    [
        out.peak_stress[0] / exact[0] - 1.0,
        out.peak_stress[1] / exact[1] - 1.0,
    ]
}

/// The joint-load basis carries link 2's shear and moment into link 1, so link 1's root stress
/// is right with 2 functions (measured -0.14 %); link 2 (no payload: clamped-free modes) converges
/// as curvature does, more slowly than deflection (measured -1.9 %, -0.81 %, -0.42 %, -0.14 % with
/// 2, 3, 4, 6 functions, both formulations alike to 1e-7). Clamped-free shapes cannot converge on
/// link 1 (-12 %, +7.7 %, -5.5 % with 2, 3, 4: their curvature vanishes at link 1's tip, where
/// link 2's moment acts).
#[test]
fn root_stress_of_a_slowly_swung_locked_arm_matches_statics() {
    for formulation in ["assumed_modes", "geometrically_exact"] {
        let two = quasi_static_case(formulation, "joint_loads", 2);
        let six = quasi_static_case(formulation, "joint_loads", 6);
        println!("{formulation} joint_loads: errors with 2 functions {two:?}, with 6 {six:?}");
        assert!(
            two[0].abs() < 0.005 && two[1].abs() < 0.025,
            "{formulation}: {two:?}"
        );
        assert!(
            six.iter().all(|e| e.abs() < 0.003),
            "{formulation}: {six:?}"
        );
        assert!(
            six[1].abs() < two[1].abs() / 4.0,
            "{formulation}: {two:?} {six:?}"
        );
    }
    for modes in [2, 3, 4] {
        let clamped = quasi_static_case("assumed_modes", "clamped_free", modes);
        println!("assumed_modes clamped_free {modes}: errors {clamped:?}");
        assert!(clamped[0].abs() > 0.05, "{clamped:?}");
    }
}
