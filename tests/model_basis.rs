//! The link basis against exact beam theory of the joint-locked arm (both joint angles held):
//! natural frequencies from the transcendental equation of two Euler-Bernoulli segments joined
//! rigidly, quasi-static tip deflection from the bending moment of the inertial load, and the
//! damping models against the damped eigenvalues of the assembled matrices.

use flexsa::model::basis::ShapeFunction;
use flexsa::model::{ArmDynamics, ArmParams, Basis, DampingModel};
use nalgebra::{DMatrix, DVector};

/// A design: (L, T, W) of both links (m) and the lumped masses
/// (joint2_mass kg, joint2_inertia kg m^2, payload_mass kg, payload_inertia kg m^2).
struct Case {
    name: &'static str,
    links: [(f64, f64, f64); 2],
    lumped: [f64; 4],
}

/// Designs of the study range (L 0.2-1.4 m, T 1-4 mm, W 4-7 cm): the uniform mid design, both
/// corners, links of different sizes (stepped beams, both ways round), one with lumped masses.
const CASES: [Case; 8] = [
    Case {
        name: "mid",
        links: [(0.8, 0.0025, 0.055), (0.8, 0.0025, 0.055)],
        lumped: [0.0; 4],
    },
    Case {
        name: "stiff corner",
        links: [(0.2, 0.004, 0.07), (0.2, 0.004, 0.07)],
        lumped: [0.0; 4],
    },
    Case {
        name: "floppy corner",
        links: [(1.4, 0.001, 0.04), (1.4, 0.001, 0.04)],
        lumped: [0.0; 4],
    },
    Case {
        name: "long stiff link 1",
        links: [(1.4, 0.004, 0.07), (0.2, 0.001, 0.04)],
        lumped: [0.0; 4],
    },
    Case {
        name: "long stiff link 2",
        links: [(0.2, 0.001, 0.04), (1.4, 0.004, 0.07)],
        lumped: [0.0; 4],
    },
    Case {
        name: "stepped 0.5/1.1",
        links: [(0.5, 0.0015, 0.05), (1.1, 0.003, 0.065)],
        lumped: [0.0; 4],
    },
    Case {
        name: "stepped 1.2/0.4",
        links: [(1.2, 0.0035, 0.045), (0.4, 0.0012, 0.06)],
        lumped: [0.0; 4],
    },
    Case {
        name: "lumped masses",
        links: [(0.7, 0.003, 0.05), (0.5, 0.002, 0.06)],
        lumped: [0.2, 3e-4, 0.1, 5e-5],
    },
];

fn params(case: &Case, basis: Basis, modes: usize) -> ArmParams {
    let mut p = ArmParams::default();
    for (link, (l, t, w)) in ["1", "2"].iter().zip(case.links) {
        p.set_value(&format!("L{link}"), l).unwrap();
        p.set_value(&format!("T{link}"), t).unwrap();
        p.set_value(&format!("W{link}"), w).unwrap();
    }
    for (name, value) in [
        "joint2_mass",
        "joint2_inertia",
        "payload_mass",
        "payload_inertia",
    ]
    .iter()
    .zip(case.lumped)
    {
        p.set_value(name, value).unwrap();
    }
    p.basis = basis;
    p.set_value("modes", modes as f64).unwrap();
    p
}

/// Mass per length (kg/m) and EI (N m^2) of each link.
fn sections(p: &ArmParams) -> [(f64, f64); 2] {
    [(p.thickness1, p.width1), (p.thickness2, p.width2)]
        .map(|(t, w)| (p.density * w * t, p.youngs_modulus * w * t.powi(3) / 12.0))
}

/// Rows [w, w', EI w'', EI w'''] at x of w = A cos kx + B sin kx + C cosh kx + D sinh kx.
fn segment_rows(k: f64, x: f64, ei: f64) -> [[f64; 4]; 4] {
    let (s, c) = (k * x).sin_cos();
    let (sh, ch) = ((k * x).sinh(), (k * x).cosh());
    let (k2, k3) = (k * k, k * k * k);
    [
        [c, s, ch, sh],
        [-k * s, k * c, k * sh, k * ch],
        [-ei * k2 * c, -ei * k2 * s, ei * k2 * ch, ei * k2 * sh],
        [ei * k3 * s, -ei * k3 * c, ei * k3 * sh, ei * k3 * ch],
    ]
}

/// The exact frequency determinant of the joint-locked arm at w (rad/s). Each link is an
/// Euler-Bernoulli segment, m w^2 w = EI w'''' so k^4 = m w^2/EI; link 1 clamped at x = 0
/// (w = w' = 0); at the joint w and w' continuous, and the moment and shear jump by the joint
/// rotor and motor mass (EI1 w1'' - EI2 w2'' = w^2 J_h2 w', EI2 w2''' - EI1 w1''' = w^2 m_h2 w);
/// at the free end the payload's (EI2 w2'' = w^2 J_p w', EI2 w2''' = -w^2 m_p w).
fn locked_determinant(p: &ArmParams, w: f64) -> f64 {
    let [(m1, ei1), (m2, ei2)] = sections(p);
    let k1 = (m1 * w * w / ei1).powf(0.25);
    let k2 = (m2 * w * w / ei2).powf(0.25);
    let w2 = w * w;
    let root = segment_rows(k1, 0.0, ei1);
    let joint1 = segment_rows(k1, p.length1, ei1);
    let joint2 = segment_rows(k2, 0.0, ei2);
    let end = segment_rows(k2, p.length2, ei2);
    let mut a = DMatrix::<f64>::zeros(8, 8);
    for j in 0..4 {
        a[(0, j)] = root[0][j];
        a[(1, j)] = root[1][j];
        a[(2, j)] = joint1[0][j];
        a[(2, 4 + j)] = -joint2[0][j];
        a[(3, j)] = joint1[1][j];
        a[(3, 4 + j)] = -joint2[1][j];
        a[(4, j)] = joint1[2][j] - w2 * p.joint2_inertia * joint1[1][j];
        a[(4, 4 + j)] = -joint2[2][j];
        a[(5, j)] = -joint1[3][j] - w2 * p.joint2_mass * joint1[0][j];
        a[(5, 4 + j)] = joint2[3][j];
        a[(6, 4 + j)] = end[2][j] - w2 * p.payload_inertia * end[1][j];
        a[(7, 4 + j)] = end[3][j] + w2 * p.payload_mass * end[0][j];
    }
    a.determinant()
}

/// The lowest `count` roots of the determinant: a geometric scan (ratio 1.002) over
/// [bottom, top], each sign change closed by bisection to round-off.
fn exact_locked_frequencies(p: &ArmParams, count: usize, bottom: f64, top: f64) -> Vec<f64> {
    let mut roots = Vec::new();
    let mut lo = bottom;
    let mut f_lo = locked_determinant(p, lo);
    while roots.len() < count && lo < top {
        let hi = lo * 1.002;
        let f_hi = locked_determinant(p, hi);
        if (f_hi > 0.0) != (f_lo > 0.0) {
            let (mut a, mut b, fa) = (lo, hi, f_lo);
            for _ in 0..200 {
                let mid = 0.5 * (a + b);
                if mid <= a || mid >= b {
                    break;
                }
                if (locked_determinant(p, mid) > 0.0) == (fa > 0.0) {
                    a = mid;
                } else {
                    b = mid;
                }
            }
            roots.push(0.5 * (a + b));
        }
        lo = hi;
        f_lo = f_hi;
    }
    assert_eq!(roots.len(), count, "roots below {top} rad/s");
    roots
}

/// The lowest `count` exact joint-locked frequencies of a case, rad/s, scanned between bounds
/// from the links' own cantilever frequencies: the locked arm's first lies below link 2's
/// (Rayleigh: holding link 1 rigid raises it to link 2's), far above 1e-4 of the lower one.
fn exact_case_frequencies(case: &Case, count: usize) -> Vec<f64> {
    let reference = params(case, Basis::ClampedFree, 6);
    let cantilever = [
        (reference.length1, sections(&reference)[0]),
        (reference.length2, sections(&reference)[1]),
    ]
    .map(|(l, (m, ei))| (1.875f64 / l).powi(2) * (ei / m).sqrt());
    exact_locked_frequencies(
        &reference,
        count,
        1e-4 * cantilever[0].min(cantilever[1]),
        40.0 * cantilever[0].max(cantilever[1]),
    )
}

/// Elastic block of M(Q = 0) and K: the joint-locked (joint angles held) straight arm.
fn locked_blocks(arm: &ArmDynamics) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
    let n = arm.n_coords();
    let m = arm.mass_matrix(&vec![0.0; n]);
    let k = arm.stiffness_matrix();
    let nf = n - 2;
    (
        m.view((2, 2), (nf, nf)).into_owned(),
        k.view((2, 2), (nf, nf)).into_owned(),
        m.view((2, 0), (nf, 1)).into_owned(),
    )
}

/// sqrt(eig(K, M)) ascending, via Cholesky of M (which must be positive definite).
fn generalised_frequencies(m: &DMatrix<f64>, k: &DMatrix<f64>) -> Vec<f64> {
    let l = m.clone().cholesky().expect("M positive definite").l();
    let l_inv = l.try_inverse().unwrap();
    let a = &l_inv * k * l_inv.transpose();
    let mut w: Vec<f64> = a
        .symmetric_eigen()
        .eigenvalues
        .iter()
        .map(|x| x.max(0.0).sqrt())
        .collect();
    w.sort_by(f64::total_cmp);
    w
}

/// Truth: the exact natural frequencies of the joint-locked arm, two clamped Euler-Bernoulli
/// segments joined rigidly (8x8 frequency determinant above, with different EI and m per
/// segment and the lumped masses in the joint and end conditions). The model's joint-locked
/// frequencies (elastic block of M(Q = 0), K) with the joint-loads basis: the first two within
/// 0.5 % (issue 8's target) with 2 and with 3 functions per link, on every design. The
/// clamped-free basis is shown beside it; on the uniform mid design its first frequency is
/// more than 2 % high (the issue measured a 3.2 % short period), so the exact reference tells the
/// bases apart.
#[test]
fn joint_locked_frequencies_match_the_exact_stepped_beam() {
    for case in &CASES {
        let exact = exact_case_frequencies(case, 2);
        for (basis, modes) in [
            (Basis::JointLoads, 2),
            (Basis::JointLoads, 3),
            (Basis::ClampedFree, 2),
        ] {
            let arm = ArmDynamics::new(&params(case, basis, modes)).unwrap();
            let (m, k, _) = locked_blocks(&arm);
            let w = generalised_frequencies(&m, &k);
            let errors = [w[0] / exact[0] - 1.0, w[1] / exact[1] - 1.0];
            println!(
                "{:18} {basis:?} x{modes}: w1 {:.4} rad/s (exact {:.4}, {:+.4} %), w2 {:.4} ({:.4}, {:+.4} %), highest {:.0} rad/s",
                case.name,
                w[0],
                exact[0],
                100.0 * errors[0],
                w[1],
                exact[1],
                100.0 * errors[1],
                w[w.len() - 1],
            );
            if basis == Basis::JointLoads {
                assert!(
                    errors.iter().all(|e| e.abs() < 0.005),
                    "{}: {errors:?}",
                    case.name
                );
            } else if case.name == "mid" {
                assert!(errors[0] > 0.02, "clamped-free w1 error {}", errors[0]);
            }
        }
    }
}

/// Truth: the same exact joint-locked frequency (the 8x8 determinant). The `first_frequency`
/// output (Hz, `flexsa::model::frequency`: joint-loads basis, `FREQUENCY_FUNCTIONS` per link)
/// within 0.001 % of it on every design (measured: 0.00026 % at most), whatever the study's own
/// basis and number of functions, and under the pd drive with elastic gears too (joint-locked:
/// joint angles held, gears rigid). The error with 2, 3 and 4 functions is printed.
#[test]
fn first_frequency_output_matches_the_exact_stepped_beam() {
    use flexsa::model::frequency::{first_frequency, FREQUENCY_FUNCTIONS};
    use flexsa::model::DriveKind;
    for case in &CASES {
        let exact = exact_case_frequencies(case, 1)[0] / std::f64::consts::TAU;
        let errors: Vec<String> = (2..=4)
            .map(|n| {
                let (m, k, _) =
                    locked_blocks(&ArmDynamics::new(&params(case, Basis::JointLoads, n)).unwrap());
                let w = generalised_frequencies(&m, &k)[0];
                format!(
                    "{n}: {:+.5} %",
                    100.0 * (w / std::f64::consts::TAU / exact - 1.0)
                )
            })
            .collect();
        println!(
            "{:18} exact {exact:.5} Hz; joint-loads functions {}",
            case.name,
            errors.join(", ")
        );
        let mut geared = params(case, Basis::ClampedFree, 1);
        geared.drive = DriveKind::Pd;
        geared.joints.stiffness = [Some(300.0), Some(80.0)];
        geared.joints.motor_inertia = [Some(0.01), Some(0.005)];
        for p in [params(case, Basis::ClampedFree, 2), geared] {
            let f = first_frequency(&p).unwrap();
            assert!(
                (f / exact - 1.0).abs() < 1e-5,
                "{}: {f} Hz against {exact} Hz ({FREQUENCY_FUNCTIONS} functions)",
                case.name
            );
        }
    }
}

/// Tip deflection of the end effector, linear in q: v1(L1) + L2 v1'(L1) + v2(L2), m.
fn linear_tip_deflection(arm: &ArmDynamics, p: &ArmParams, q: &DVector<f64>) -> f64 {
    let n = p.modes;
    let [link1, link2] = [arm.shapes(0), arm.shapes(1)];
    (0..n)
        .map(|j| {
            let s1: &ShapeFunction = &link1[j];
            (s1.value(p.length1) + p.length2 * s1.slope(p.length1)) * q[j]
                + link2[j].value(p.length2) * q[n + j]
        })
        .sum()
}

/// The exact quasi-static tip deflection of the joint-locked straight arm under joint-1
/// angular acceleration alpha: the inertial load q(X) = m(X) alpha X (m(X) per segment, X from
/// joint 1), point loads m_h2 alpha L1 and m_p alpha L, rotor torques J_h2 alpha (carried by
/// link 1 only) and J_p alpha. Bending moment M(X) = int_X^L q(s) (s - X) ds + point loads; curvature M/EI
/// integrated twice from the clamp: w(L) = int_0^L (L - X) M(X)/EI(X) dX. Per segment M is a
/// cubic in X, so 5-point Gauss-Legendre on each segment is exact.
fn exact_static_tip(p: &ArmParams, alpha: f64) -> f64 {
    let [(m1, ei1), (m2, ei2)] = sections(p);
    let (l1, l) = (p.length1, p.length1 + p.length2);
    // int_a^b m alpha s (s - X) ds = m alpha [s^3/3 - X s^2/2]_a^b
    let distributed = |m: f64, a: f64, b: f64, x: f64| {
        let f = |s: f64| s.powi(3) / 3.0 - x * s * s / 2.0;
        m * alpha * (f(b) - f(a))
    };
    let moment = |x: f64| -> f64 {
        let mut total = p.payload_mass * alpha * l * (l - x) + p.payload_inertia * alpha;
        if x < l1 {
            total += distributed(m1, x, l1, x)
                + distributed(m2, l1, l, x)
                + p.joint2_mass * alpha * l1 * (l1 - x)
                + p.joint2_inertia * alpha;
        } else {
            total += distributed(m2, x, l, x);
        }
        total
    };
    let gauss = [
        (-0.906_179_845_938_664, 0.236_926_885_056_189_1),
        (-0.538_469_310_105_683, 0.478_628_670_499_366_5),
        (0.0, 0.568_888_888_888_888_9),
        (0.538_469_310_105_683, 0.478_628_670_499_366_5),
        (0.906_179_845_938_664, 0.236_926_885_056_189_1),
    ];
    let mut tip = 0.0;
    for (a, b, ei) in [(0.0, l1, ei1), (l1, l, ei2)] {
        for (xi, wi) in gauss {
            let x = 0.5 * (a + b) + 0.5 * (b - a) * xi;
            tip += 0.5 * (b - a) * wi * (l - x) * moment(x) / ei;
        }
    }
    tip
}

/// The model's quasi-static tip deflection: K q = -M_f,theta1 alpha at Q = 0, Q' = 0.
fn model_static_tip(p: &ArmParams, alpha: f64) -> f64 {
    let arm = ArmDynamics::new(p).unwrap();
    let (_, k, coupling) = locked_blocks(&arm);
    let q = k.lu().solve(&(-coupling * alpha)).unwrap();
    linear_tip_deflection(&arm, p, &q.column(0).into_owned())
}

/// Truth: a uniform cantilever of length L = L1 + L2 under the triangular load m alpha X has the
/// tip deflection 11 q0 L^4/(120 EI), q0 = m alpha L (beam tables, linearly varying load); the
/// joint-locked uniform arm is that cantilever. The joint-loads basis within 0.5 % (issue 8's
/// target) with 2 and 3 functions per link; clamped-free shapes are 6.9 % low with 2 (issue 8).
/// The closed form also checks the exact moment integration used for the stepped designs.
#[test]
fn uniform_arm_quasi_static_tip_deflection_is_the_beam_table_value() {
    let alpha = 2.4544; // the default trapezoid's acceleration, rad/s^2
    for case in &CASES[..3] {
        let p = params(case, Basis::JointLoads, 2);
        let [(m, ei), _] = sections(&p);
        let l = p.length1 + p.length2;
        let table = 11.0 * m * alpha * l * l.powi(4) / (120.0 * ei);
        let integrated = exact_static_tip(&p, alpha);
        assert!((integrated - table).abs() < 1e-12 * table);
        for (basis, modes) in [
            (Basis::JointLoads, 2),
            (Basis::JointLoads, 3),
            (Basis::ClampedFree, 2),
        ] {
            let tip = model_static_tip(&params(case, basis, modes), alpha);
            let rel = -tip / table - 1.0;
            println!(
                "{:14} {basis:?} x{modes}: tip {tip:.6e} m, 11 q0 L^4/(120 EI) = {table:.6e} m ({:+.4} %)",
                case.name,
                100.0 * rel
            );
            assert!(tip < 0.0, "the tip lags behind a positive acceleration");
            if basis == Basis::JointLoads {
                assert!(rel.abs() < 0.005, "{}: {rel}", case.name);
            } else {
                assert!(rel < -0.06, "clamped-free: {rel}");
            }
        }
    }
}

/// Truth: the exact quasi-static tip deflection of the stepped (and lumped-mass) joint-locked
/// arms, from the bending moment integrated twice (`exact_static_tip`). Joint-loads basis, 2 and
/// 3 functions per link, within 0.5 %.
#[test]
fn stepped_arm_quasi_static_tip_deflection_matches_the_moment_integral() {
    let alpha = 2.4544;
    for case in &CASES[3..] {
        let exact = exact_static_tip(&params(case, Basis::JointLoads, 2), alpha);
        for modes in [2, 3] {
            let tip = model_static_tip(&params(case, Basis::JointLoads, modes), alpha);
            let rel = -tip / exact - 1.0;
            println!(
                "{:18} x{modes}: tip {tip:.6e} m, exact {exact:.6e} m ({:+.4} %)",
                case.name,
                100.0 * rel
            );
            assert!(rel.abs() < 0.005, "{}: {rel}", case.name);
        }
    }
}

/// A link's bare mass matrix m int phi_j phi_k dx by composite Simpson (2000 panels) of its
/// shape functions, kg.
fn bare_mass(shapes: &[ShapeFunction], mass_per_length: f64, length: f64) -> DMatrix<f64> {
    let n = shapes.len();
    let panels = 2000;
    let dx = length / panels as f64;
    let mut m = DMatrix::zeros(n, n);
    for i in 0..=panels {
        let x = i as f64 * dx;
        let w = match i {
            0 => 1.0,
            _ if i == panels => 1.0,
            _ if i % 2 == 1 => 4.0,
            _ => 2.0,
        } * dx
            / 3.0;
        for a in 0..n {
            for b in 0..n {
                m[(a, b)] += w * mass_per_length * shapes[a].value(x) * shapes[b].value(x);
            }
        }
    }
    m
}

/// Damping ratios -Re(l)/|l| and frequencies |l| (rad/s) of M x'' + D x' + K x = 0, one per
/// mode (the eigenvalues l of the first-order form [[0, I], [-M^-1 K, -M^-1 D]] with Im l > 0),
/// ascending in frequency.
fn damped_modes(m: &DMatrix<f64>, d: &DMatrix<f64>, k: &DMatrix<f64>) -> Vec<(f64, f64)> {
    let n = m.nrows();
    let m_inv = m.clone().try_inverse().unwrap();
    let mut a = DMatrix::zeros(2 * n, 2 * n);
    for i in 0..n {
        a[(i, n + i)] = 1.0;
    }
    a.view_mut((n, 0), (n, n)).copy_from(&(-&m_inv * k));
    a.view_mut((n, n), (n, n)).copy_from(&(-&m_inv * d));
    let mut modes: Vec<(f64, f64)> = a
        .complex_eigenvalues()
        .iter()
        .filter(|l| l.im > 0.0)
        .map(|l| (-l.re / l.norm(), l.norm()))
        .collect();
    modes.sort_by(|x, y| x.1.total_cmp(&y.1));
    assert_eq!(modes.len(), n, "every mode underdamped");
    modes
}

/// Truth: the damping ratio of each mode of a linear system M x'' + D x' + K x = 0 is
/// -Re(l)/|l| of its eigenvalues l (first-order form), computed here without the model's
/// construction. Each link clamped on its own (bare mass by quadrature of its shape functions,
/// the model's blocks of K and D): `modal` gives every mode the ratio zeta (1e-9); with the
/// joint-loads basis the shapes are not orthogonal in that mass, so this checks the full
/// matrices. `stiffness_proportional` gives mode j the ratio zeta w_j / w_1 with w_1 =
/// (1.8751040687119611/L)^2 sqrt(EI/m) (Exudyn's definition: the bare link's first clamped-free
/// frequency), both bases. Design with lumped masses (clamped-mass shapes on both links), 3
/// functions per link, zeta 0.03.
#[test]
fn damping_models_give_the_defined_modal_ratios() {
    let zeta = 0.03;
    for basis in [Basis::JointLoads, Basis::ClampedFree] {
        for model in [DampingModel::Modal, DampingModel::StiffnessProportional] {
            let mut p = params(&CASES[7], basis, 3);
            p.set_value("zeta", zeta).unwrap();
            p.damping_model = model;
            let arm = ArmDynamics::new(&p).unwrap();
            let (k, d) = (arm.stiffness_matrix(), arm.damping_matrix());
            for (link, (length, (m, ei))) in [p.length1, p.length2]
                .into_iter()
                .zip(sections(&p))
                .enumerate()
            {
                let start = 2 + 3 * link;
                let kb = k.view((start, start), (3, 3)).into_owned();
                let db = d.view((start, start), (3, 3)).into_owned();
                let mb = bare_mass(&arm.shapes(link), m, length);
                let first = (1.8751040687119611 / length).powi(2) * (ei / m).sqrt();
                for (j, (ratio, w)) in damped_modes(&mb, &db, &kb).into_iter().enumerate() {
                    let expected = match model {
                        DampingModel::Modal => zeta,
                        DampingModel::StiffnessProportional => zeta * w / first,
                    };
                    println!(
                        "{basis:?} {model:?} link {} mode {}: w {w:.3} rad/s, ratio {ratio:.9} (expected {expected:.9})",
                        link + 1,
                        j + 1
                    );
                    assert!((ratio - expected).abs() < 1e-9, "{ratio} vs {expected}");
                }
            }
        }
    }
}

/// Truth: convergence in the number of functions. The same linear model with 6 joint-loads
/// functions per link is the converged reference (from 4 to 6 functions the mid design's
/// default-manoeuvre ve and md move by < 0.01 %); 2 functions per link (the default) within 0.5 % on ve and md on the default
/// manoeuvre of the mid design and at small amplitude (0.9 deg on both joints, where linear
/// kinematics is exact) on the mid design and on a 0.5 m link 1 carrying a 1.1 m link 2. Two
/// clamped-free modes are shown beside: on the mid design's default manoeuvre ve is more than
/// 3 % low (measured -6.5 %).
#[test]
fn two_functions_per_link_match_the_converged_basis_in_simulation() {
    let runs: [(&str, &Case, &str); 3] = [
        ("mid, default manoeuvre", &CASES[0], "90,90"),
        ("mid, 0.9 deg", &CASES[0], "0.9,0.9"),
        ("stepped 0.5/1.1, 0.9 deg", &CASES[5], "0.9,0.9"),
    ];
    for (name, case, theta_end) in runs {
        let run = |basis: Basis, modes: usize| {
            let mut p = params(case, basis, modes);
            p.set("theta_end", theta_end).unwrap();
            flexsa::model::simulate(&p).unwrap()
        };
        let converged = run(Basis::JointLoads, 6);
        for (basis, modes) in [(Basis::JointLoads, 2), (Basis::ClampedFree, 2)] {
            let out = run(basis, modes);
            let ve = out.ve / converged.ve - 1.0;
            let md = out.md / converged.md - 1.0;
            println!(
                "{name:26} {basis:?} x{modes}: ve {:.6e} ({:+.3} %), md {:.6e} ({:+.3} %) against 6 joint-loads functions",
                out.ve,
                100.0 * ve,
                out.md,
                100.0 * md
            );
            if basis == Basis::JointLoads {
                assert!(ve.abs() < 0.005 && md.abs() < 0.005, "{name}: {ve} {md}");
            } else if name.starts_with("mid, default") {
                assert!(ve < -0.03, "clamped-free ve {ve}");
            }
        }
    }
}
