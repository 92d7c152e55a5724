//! Root bending stress (issue 8, part 4): sigma_i = E (T_i/2) |curvature at link i's root|.

use flexsa::model::{simulate, simulate_trajectory, ArmParams};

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
    p.set_value("modes", modes as f64).unwrap();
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

/// Root stresses come from each link's equilibrium (the joint torque less the hub rotor's
/// inertia, `ModalArm::root_stress`), which converges with the dynamics, not with the curvature of
/// a truncated series: with 2 functions per link they are as right as with 6, and even the
/// clamped-free shapes, whose curvature cannot carry link 2's moment at link 1's tip, give the
/// static moment. Measured +7.4e-4 / +8.2e-4 (links 1 / 2) with 2 and 6 joint-load functions,
/// +5.5e-4 / +6.0e-4 with 2 clamped-free ones, both formulations: the quasi-static
/// approximation's own error at a 40 s turn (0.07 %, see above); bound 2e-3. (The curvature E (T/2) |phi''(0) q| gave -1.9 %
/// on link 2 with 2 joint-load functions and -12 % on link 1 with 2 clamped-free ones.)
#[test]
fn root_stress_of_a_slowly_swung_locked_arm_matches_statics() {
    for formulation in ["assumed_modes", "geometrically_exact"] {
        let two = quasi_static_case(formulation, "joint_loads", 2);
        let six = quasi_static_case(formulation, "joint_loads", 6);
        let clamped_free = quasi_static_case(formulation, "clamped_free", 2);
        println!(
            "{formulation}: errors with 2 joint-load functions {two:?}, with 6 {six:?}, with 2 clamped-free {clamped_free:?}"
        );
        for errors in [two, six, clamped_free] {
            assert!(
                errors.iter().all(|e| e.abs() < 2e-3),
                "{formulation}: {errors:?}"
            );
        }
    }
}

/// Truth: with a massless hub (hub1_inertia = 0) the applied torque has nothing to turn but the
/// link, so link 1's root bending moment equals tau1 at every instant and its root stress is
/// exactly 6 |tau1| / (W1 T1^2) (issue 25). The korayem2013-torque drive (bang-bang 0.95 / 0.25 N
/// m, switching at 1 s) on three designs, both formulations, sampled every 10 ms over the run
/// and at the peak. The curvature of 2 clamped-mass functions gave 1.6-4.9x this on random
/// korayem2013 designs; measured now: equal to rounding (relative 1e-15); bound 1e-12.
#[test]
fn free_hub_root_stress_is_the_applied_torque_over_the_section_modulus() {
    for formulation in ["assumed_modes", "geometrically_exact"] {
        for (l, t, w) in [
            ("0.8", "2.5mm", "5.5cm"),
            ("0.3", "1.5mm", "4cm"),
            ("1.2", "1.5mm", "5cm"),
        ] {
            let mut p = ArmParams::default();
            for (name, value) in [
                ("drive", "torque"),
                ("torque1", "0.95"),
                ("torque2", "0.25"),
                ("torque_switch", "1"),
                ("formulation", formulation),
                ("L1", l),
                ("T1", t),
                ("W1", w),
                ("L2", l),
                ("T2", t),
                ("W2", w),
            ] {
                p.set(name, value).unwrap();
            }
            let section_modulus = p.width1 * p.thickness1 * p.thickness1 / 6.0;
            let times: Vec<f64> = (0..=300).map(|k| k as f64 * 0.01).collect();
            let samples = simulate_trajectory(&p, &times).unwrap();
            for s in &samples {
                let exact = s.torque[0].abs() / section_modulus;
                assert!(
                    (s.root_stress[0] - exact).abs() <= 1e-12 * exact.max(1.0),
                    "{formulation} L {l}: t {} stress {} against {exact}",
                    s.t,
                    s.root_stress[0]
                );
            }
            let peak = simulate(&p).unwrap().peak_stress[0];
            let exact = 0.95 / section_modulus;
            assert!(
                (peak / exact - 1.0).abs() < 1e-12,
                "{formulation} L {l}: peak {peak} against {exact}"
            );
        }
    }
}

/// The curl refinement (`ArmParams::curl_refinement`): a prescribed-drive design whose links
/// curl past `CURL_REFINEMENT_REACH` of the reach is simulated with one more function per link,
/// and its outputs are then those of that count exactly; a design below it, a drive the rule
/// does not cover, and a `modes` the user set keep their count. Truth for the stresses: the
/// Exudyn peer on the curled 1.4 m x 1 mm design (tests/model_peer.rs, within 0.5 % now, -14.7 %
/// on link 2 with 2 functions); here, that the refined link-2 stress is within 2 % of 5
/// functions at rtol 1e-8, where 2 functions are 15 % off (the series converges: 3 -> 4
/// functions moved every root stress by at most 1.7 % on about 1,100 korayem2013 designs).
#[test]
fn links_that_curl_get_one_more_function_per_link() {
    use flexsa::model::{
        simulate_with_stats, CURL_REFINEMENT_REACH, CURL_REFINEMENT_REACH_ELASTIC_JOINTS,
    };
    let arm = |settings: &[(&str, &str)]| {
        let mut p = ArmParams::default();
        p.set("formulation", "geometrically_exact").unwrap();
        for (name, value) in settings {
            p.set(name, value).unwrap();
        }
        p
    };
    let curled = [("L1", "1.4"), ("T1", "1mm"), ("L2", "1.4"), ("T2", "1mm")];
    let (out, stats) = simulate_with_stats(&arm(&curled)).unwrap();
    assert!(out.md > CURL_REFINEMENT_REACH * 2.8, "md {}", out.md);
    assert_eq!(stats.functions_per_link, 3);
    let three = simulate(&arm(&[&curled[..], &[("modes", "3")]].concat())).unwrap();
    assert_eq!(out.peak_stress, three.peak_stress);
    assert_eq!((out.ve, out.md), (three.ve, three.md));
    let (given, given_stats) =
        simulate_with_stats(&arm(&[&curled[..], &[("modes", "2")]].concat())).unwrap();
    assert_eq!(given_stats.functions_per_link, 2);
    let converged = simulate(&arm(
        &[&curled[..], &[("modes", "5"), ("rtol", "1e-8")]].concat()
    ))
    .unwrap()
    .peak_stress[1];
    let error = |stress: f64| (stress / converged - 1.0).abs();
    assert!(
        error(out.peak_stress[1]) < 0.02,
        "{}",
        error(out.peak_stress[1])
    );
    assert!(
        error(given.peak_stress[1]) > 0.1,
        "{}",
        error(given.peak_stress[1])
    );
    // Below the reach fraction, and under pd (where one more function does not help): unchanged.
    let (_, mid) = simulate_with_stats(&arm(&[])).unwrap();
    assert_eq!(mid.functions_per_link, 2);
    let pd = [&curled[..], &[("drive", "pd"), ("rtol", "1e-6")]].concat();
    let (pd_out, pd_stats) = simulate_with_stats(&arm(&pd)).unwrap();
    assert!(pd_out.md > CURL_REFINEMENT_REACH * 2.8);
    assert_eq!(pd_stats.functions_per_link, 2);
    // Elastic joints have their own threshold (md also carries the gears' twist): a 0.9 m x 2 mm
    // arm between the two keeps 2 functions, the curled one gets 3.
    let gears = [
        ("joint1_stiffness", "13"),
        ("joint2_stiffness", "1.6"),
        ("rtol", "1e-4"),
    ];
    let between = [("L1", "0.9"), ("T1", "2mm"), ("L2", "0.9"), ("T2", "2mm")];
    let (out, stats) = simulate_with_stats(&arm(&[&between[..], &gears[..]].concat())).unwrap();
    let reach_fraction = out.md / 1.8;
    assert!(
        reach_fraction > CURL_REFINEMENT_REACH
            && reach_fraction < CURL_REFINEMENT_REACH_ELASTIC_JOINTS,
        "{reach_fraction}"
    );
    assert_eq!(stats.functions_per_link, 2);
    let (_, stats) = simulate_with_stats(&arm(&[&curled[..], &gears[..]].concat())).unwrap();
    assert_eq!(stats.functions_per_link, 3);
}
