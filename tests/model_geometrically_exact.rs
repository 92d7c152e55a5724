//! The geometrically exact formulation (src/model/geometrically_exact/) against independent
//! truths: circular arcs, the kinetic energy by direct quadrature of the definition, Lagrange's
//! velocity terms from finite differences of M, rotation invariance, the
//! assumed-modes formulation as a peer in the small-amplitude limit, inextensibility at large
//! deflection, quadrature convergence, and failure (not panic) on bad states.

use flexsa::model::basis::{shape_functions, ShapeFunction};
use flexsa::model::drive::{ArmSystem, ForcedArm, PrescribedArm, TorqueLaw};
use flexsa::model::geometrically_exact::{nodes_per_link, ExactArm, LinkRule};
use flexsa::model::integrals::ModalArm;
use flexsa::model::integrators::dopri5::integrate;
use flexsa::model::integrators::{Step, Tolerances};
use flexsa::model::outputs::step_maximum;
use flexsa::model::profile::{Piece, Profile, Segment};
use flexsa::model::{integrate_forced, simulate, simulate_trajectory, ArmParams, SimError};
use nalgebra::{SMatrix, SVector};

mod common;
use common::arms::loaded_arm;

/// Nodes per link at the default 2 shape functions.
const K2: usize = nodes_per_link(2);

/// The shared loaded arm (`common::arms::loaded_arm`), geometrically exact.
fn loaded_params(modes: usize) -> ArmParams {
    let mut p = loaded_arm(modes);
    p.set("formulation", "geometrically_exact").unwrap();
    p
}

fn equal_links(length: f64, thickness: f64, width: f64) -> ArmParams {
    let mut p = ArmParams::default();
    for link in ["1", "2"] {
        p.set_value(&format!("L{link}"), length).unwrap();
        p.set_value(&format!("T{link}"), thickness).unwrap();
        p.set_value(&format!("W{link}"), width).unwrap();
    }
    p.set("formulation", "geometrically_exact").unwrap();
    p
}

/// Deterministic uniform numbers in [-1, 1] (splitmix64).
fn uniform(seed: u64) -> impl FnMut() -> f64 {
    let mut s = seed;
    move || {
        s = s.wrapping_add(0x9E3779B97F4A7C15);
        let mut z = s;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58476D1CE4E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D049BB133111EB);
        ((z ^ (z >> 31)) as f64 / u64::MAX as f64) * 2.0 - 1.0
    }
}

/// A strongly curled state: link i's elastic coordinates up to 0.5 L_i / j^4 (the first turns
/// a link's tip by up to ~1.4 rad against its root; the profile of the higher ones is the most
/// the floppiest study design reaches, 0.6 L and 0.03 L for j = 1, 2 at L = 1.4 m), rates up to
/// 1 m/s / j^2, joint angles and rates up to 3 rad, 3 rad/s.
fn curled_state<const NQ: usize>(p: &ArmParams, seed: u64) -> (SVector<f64, NQ>, SVector<f64, NQ>) {
    let modes = p.modes;
    let mut next = uniform(seed);
    let mut q = SVector::<f64, NQ>::zeros();
    let mut qd = SVector::<f64, NQ>::zeros();
    for k in 0..NQ {
        if k < 2 {
            q[k] = 3.0 * next();
            qd[k] = 3.0 * next();
        } else {
            let (link, j) = ((k - 2) / modes, (k - 2) % modes + 1);
            let length = if link == 0 { p.length1 } else { p.length2 };
            q[k] = 0.5 * length * next() / (j as f64).powi(4);
            qd[k] = next() / (j * j) as f64;
        }
    }
    (q, qd)
}

/// The study basis's shape functions of both links (the only thing the definitions below share
/// with the implementation).
fn basis_shapes(p: &ArmParams) -> [Vec<ShapeFunction>; 2] {
    std::array::from_fn(|link| match p.modes {
        2 => shape_functions::<2>(p, link).to_vec(),
        3 => shape_functions::<3>(p, link).to_vec(),
        6 => shape_functions::<6>(p, link).to_vec(),
        n => panic!("no test shapes for {n} functions"),
    })
}

/// Link tip angles relative to the link roots, rad (phi_ij'(L_i) q_ij summed), for reporting.
fn tip_turns<const NQ: usize>(p: &ArmParams, q: &SVector<f64, NQ>) -> [f64; 2] {
    let n = p.modes;
    let lengths = [p.length1, p.length2];
    let shapes = basis_shapes(p);
    std::array::from_fn(|i| {
        (0..n)
            .map(|j| shapes[i][j].slope(lengths[i]) * q[2 + i * n + j])
            .sum()
    })
}

fn max_abs<const R: usize, const C: usize>(m: &SMatrix<f64, R, C>) -> f64 {
    m.iter().fold(0.0, |a, x| a.max(x.abs()))
}

/// Truth: a uniform curvature kappa bends a link into a circular arc, tip at
/// (sin(kappa L)/kappa, (1 - cos(kappa L))/kappa); the curve has length L however it curls
/// (inextensible). (1) The kinematics module with psi(s) = kappa s up to kappa L = 2 pi: tip
/// error < 1e-9 L at the production 8 nodes (measured 9e-11 L at 2 pi, 2e-16 at pi/2), < 1e-13 L
/// at 16; the polyline through the interpolated curve r(s) at 2000 chords has the circle's
/// polyline length 2000 * 2 sin(kappa h/2)/kappa to 1e-9 L. (2) The whole arm with the shape
/// phi(s) = s^2 (phi' = 2s, constant curvature 2 q) on both links, q = kappa/2: one arc of
/// length L1 + L2 through joint 2 (link 1's tip slope continues into link 2).
#[test]
fn uniform_curvature_is_a_circular_arc() {
    fn check<const K: usize>(tolerance: f64, length_tolerance: f64) -> f64 {
        let length = 0.9;
        let rule = LinkRule::<K>::new(length);
        let mut worst: f64 = 0.0;
        for turn in [
            0.5,
            std::f64::consts::FRAC_PI_2,
            std::f64::consts::PI,
            4.0,
            std::f64::consts::TAU,
        ] {
            let kappa = turn / length;
            let angle: [f64; K] = std::array::from_fn(|k| kappa * rule.nodes[k]);
            let (_, tip) = rule.positions(&angle);
            let exact = [turn.sin() / kappa, (1.0 - turn.cos()) / kappa];
            let error = ((tip[0] - exact[0]).powi(2) + (tip[1] - exact[1]).powi(2)).sqrt();
            // Polyline length of the interpolated curve, against the circle's own polyline.
            let chords = 2000;
            let h = length / chords as f64;
            let points: Vec<[f64; 2]> = (0..=chords)
                .map(|i| rule.point(i as f64 * h, &angle))
                .collect();
            let polyline: f64 = points
                .windows(2)
                .map(|w| ((w[1][0] - w[0][0]).powi(2) + (w[1][1] - w[0][1]).powi(2)).sqrt())
                .sum();
            let circle = chords as f64 * 2.0 * (0.5 * kappa * h).sin() / kappa;
            println!(
                "{K} nodes, kappa L = {turn:.4}: tip error {:.2e} L, polyline {polyline:.15} vs circle {circle:.15} ({:.2e} L)",
                error / length,
                (polyline - circle).abs() / length
            );
            assert!(error < tolerance * length, "tip error {error:e}");
            assert!((polyline - circle).abs() < length_tolerance * length);
            worst = worst.max(error / length);
        }
        worst
    }
    check::<K2>(1e-9, 3e-7);
    check::<{ 2 * K2 }>(1e-13, 1e-12);

    // The whole arm: phi = s^2 on both links (1 function each).
    let mut p = loaded_params(1);
    p.set_value("L2", 0.6).unwrap();
    let arm = ExactArm::<1, 4, K2>::with_slopes(&p, ModalArm::<1>::new(&p), |_, _, s| 2.0 * s);
    let total = p.length1 + p.length2;
    for turn in [0.3, 2.0, std::f64::consts::PI, 5.0, std::f64::consts::TAU] {
        let kappa = turn / total;
        let theta1 = 0.7;
        let q = SVector::<f64, 4>::new(theta1, 0.0, kappa / 2.0, kappa / 2.0);
        let arc = |s: f64| {
            let local = [(kappa * s).sin() / kappa, (1.0 - (kappa * s).cos()) / kappa];
            let (sn, c) = theta1.sin_cos();
            [c * local[0] - sn * local[1], sn * local[0] + c * local[1]]
        };
        let (tip, joint) = (arc(total), arc(p.length1));
        let (mine_tip, mine_joint) = (arm.end_effector(&q), arm.joint_position(&q));
        let error = (mine_tip[0] - tip[0])
            .abs()
            .max((mine_tip[1] - tip[1]).abs())
            .max((mine_joint[0] - joint[0]).abs())
            .max((mine_joint[1] - joint[1]).abs());
        println!("arm arc kappa (L1 + L2) = {turn:.4}: tip and joint error {error:.2e} m");
        assert!(error < 1e-9 * total);
    }
}

/// Independent positions from the definition: psi1(s) = theta1 + sum phi_1j'(s) q_1j,
/// psi2(s) = psi1(L1) + theta2 + sum phi_2j'(s) q_2j, r by cumulative composite Simpson on
/// 2 * panels intervals per link (nothing shared with the implementation but the shapes).
struct Definition {
    length: [f64; 2],
    modes: usize,
    panels: usize,
    shapes: [Vec<ShapeFunction>; 2],
}

impl Definition {
    fn angle(&self, q: &[f64], link: usize, s: f64) -> f64 {
        let n = self.modes;
        let slope = |i: usize, s: f64| -> f64 {
            self.shapes[i]
                .iter()
                .zip(&q[2 + i * n..2 + (i + 1) * n])
                .map(|(f, c)| f.slope(s) * c)
                .sum()
        };
        if link == 0 {
            q[0] + slope(0, s)
        } else {
            q[0] + slope(0, self.length[0]) + q[1] + slope(1, s)
        }
    }

    /// Points at s = 0, 2h, ..., L of both links (link 2 starting at joint 2), h = L/(2 panels).
    fn points(&self, q: &[f64]) -> [Vec<[f64; 2]>; 2] {
        let mut out = [Vec::new(), Vec::new()];
        let mut start = [0.0, 0.0];
        for (link, points) in out.iter_mut().enumerate() {
            let h = self.length[link] / (2 * self.panels) as f64;
            let e = |s: f64| {
                let a = self.angle(q, link, s);
                [a.cos(), a.sin()]
            };
            let mut r = start;
            points.push(r);
            for m in 0..self.panels {
                let s0 = 2.0 * m as f64 * h;
                let (e0, e1, e2) = (e(s0), e(s0 + h), e(s0 + 2.0 * h));
                for c in 0..2 {
                    r[c] += h / 3.0 * (e0[c] + 4.0 * e1[c] + e2[c]);
                }
                points.push(r);
            }
            start = r;
        }
        out
    }
}

/// Truth: T = 1/2 sum_i int m_i |r_i'|^2 ds + 1/2 m_h2 |r1(L1)'|^2 + 1/2 m_p |r2(L2)'|^2 + the
/// rotors (J_h1 with theta1, J_h2 with psi2(0), J_p with psi2(L2)), with r from the definition
/// (cumulative Simpson, 2000 intervals per link), J = dr/dQ by central differences (step 1e-6),
/// the outer integral by Simpson on the same grid (together ~1e-10 of max |M|). At strongly
/// curled states (link tips turned by up to 1.2 rad), the difference is the production
/// quadrature's and converges with the nodes: < 1e-6 of max |M| at the production nodes
/// (measured, default `joint_loads` basis: up to 2.5e-8 with 8 nodes, 2 functions, 1.7e-9 with
/// 12 nodes, 3 functions; `clamped_free` 2e-7 and 3e-9) and < 1e-9 at twice as many (measured
/// <= 2.8e-10, the reference's own floor); the end effector likewise.
#[test]
fn mass_matrix_equals_direct_quadrature_of_kinetic_energy() {
    fn check<const N: usize, const NQ: usize, const K: usize>(seed: u64, tolerance: f64) {
        let p = loaded_params(N);
        let arm = ExactArm::<N, NQ, K>::new(&p);
        let (q, _) = curled_state::<NQ>(&p, seed);
        let def = Definition {
            length: [p.length1, p.length2],
            modes: N,
            panels: 1000,
            shapes: basis_shapes(&p),
        };
        let step = 1e-6;
        let perturbed = |k: usize, sign: f64| {
            let mut x: Vec<f64> = q.iter().copied().collect();
            x[k] += sign * step;
            x
        };
        // Jacobians of every grid point and of the three rotor angles.
        let plus: Vec<_> = (0..NQ).map(|k| def.points(&perturbed(k, 1.0))).collect();
        let minus: Vec<_> = (0..NQ).map(|k| def.points(&perturbed(k, -1.0))).collect();
        let rotor_angles = |x: &[f64]| [x[0], def.angle(x, 1, 0.0), def.angle(x, 1, def.length[1])];
        let rotor_jac: Vec<[f64; 3]> = (0..NQ)
            .map(|k| {
                let (a, b) = (
                    rotor_angles(&perturbed(k, 1.0)),
                    rotor_angles(&perturbed(k, -1.0)),
                );
                std::array::from_fn(|r| (a[r] - b[r]) / (2.0 * step))
            })
            .collect();
        let mass_per_length = [
            p.density * p.width1 * p.thickness1,
            p.density * p.width2 * p.thickness2,
        ];
        let mut m = SMatrix::<f64, NQ, NQ>::zeros();
        for link in 0..2 {
            let count = def.panels + 1;
            let spacing = def.length[link] / def.panels as f64;
            for point in 0..count {
                let simpson = if point == 0 || point == count - 1 {
                    1.0
                } else if point % 2 == 1 {
                    4.0
                } else {
                    2.0
                };
                let mut weight = mass_per_length[link] * simpson * spacing / 3.0;
                // Lumped masses at joint 2 (end of link 1) and at the tip.
                let lumped = if link == 0 {
                    p.joint2_mass
                } else {
                    p.payload_mass
                };
                let jac: Vec<[f64; 2]> = (0..NQ)
                    .map(|k| {
                        let (a, b) = (plus[k][link][point], minus[k][link][point]);
                        [(a[0] - b[0]) / (2.0 * step), (a[1] - b[1]) / (2.0 * step)]
                    })
                    .collect();
                let mut add = |w: f64| {
                    for a in 0..NQ {
                        for b in 0..NQ {
                            m[(a, b)] += w * (jac[a][0] * jac[b][0] + jac[a][1] * jac[b][1]);
                        }
                    }
                };
                add(weight);
                if point == count - 1 {
                    weight = lumped;
                    add(weight);
                }
            }
        }
        let inertia = [p.hub1_inertia, p.joint2_inertia, p.payload_inertia];
        for a in 0..NQ {
            for b in 0..NQ {
                for r in 0..3 {
                    m[(a, b)] += inertia[r] * rotor_jac[a][r] * rotor_jac[b][r];
                }
            }
        }
        let mine = arm.mass_matrix(&q);
        let diff = max_abs(&(mine - m)) / max_abs(&m);
        let turns = tip_turns(&p, &q);
        println!(
            "{N} functions, {K} nodes, tips turned {:.2} and {:.2} rad: max |M - M_definition| / max |M| = {diff:.2e}",
            turns[0], turns[1]
        );
        assert!(
            diff < tolerance,
            "mass matrix differs from the definition by {diff:e}"
        );
        // The end effector from the same definition.
        let points = def.points(q.as_slice());
        let tip = points[1].last().unwrap();
        let mine_tip = arm.end_effector(&q);
        let tip_error = (tip[0] - mine_tip[0])
            .abs()
            .max((tip[1] - mine_tip[1]).abs());
        println!("    end effector differs by {tip_error:.2e} m");
        assert!(tip_error < tolerance * (p.length1 + p.length2));
    }
    for seed in [11, 12] {
        check::<2, 6, K2>(seed, 1e-6);
        check::<2, 6, { 2 * K2 }>(seed, 1e-9);
        check::<3, 8, { nodes_per_link(3) }>(seed, 1e-6);
        check::<3, 8, { 2 * nodes_per_link(3) }>(seed, 1e-9);
    }
}

/// Truth: a mass matrix is symmetric positive definite (T > 0 for any motion), and Lagrange's
/// velocity terms are h_i = sum_jk (dM_ij/dQ_k - 1/2 dM_jk/dQ_i) Q'_j Q'_k (the Christoffel form),
/// here with dM/dQ by central differences (step 1e-6) of the implementation's own M: an
/// independent check of the velocity part a_v of the point accelerations. Random strongly
/// curled states, 1, 2 and 4 functions: to 1e-7 of max |h|.
#[test]
fn mass_matrix_is_spd_and_velocity_forces_are_christoffel_terms() {
    fn check<const N: usize, const NQ: usize, const K: usize>(seed: u64) {
        let p = loaded_params(N);
        let arm = ExactArm::<N, NQ, K>::new(&p);
        for trial in 0..3 {
            let (q, qd) = curled_state::<NQ>(&p, seed + trial);
            let m = arm.mass_matrix(&q);
            assert_eq!(m, m.transpose(), "M symmetric");
            let dynamic = nalgebra::DMatrix::from_column_slice(NQ, NQ, m.as_slice());
            let eigen = dynamic.symmetric_eigen().eigenvalues;
            let smallest = eigen.iter().fold(f64::INFINITY, |a, &x| a.min(x));
            assert!(
                smallest > 0.0,
                "M must be positive definite: smallest eigenvalue {smallest}"
            );
            let step = 1e-6;
            let dm: Vec<SMatrix<f64, NQ, NQ>> = (0..NQ)
                .map(|k| {
                    let (mut a, mut b) = (q, q);
                    a[k] += step;
                    b[k] -= step;
                    (arm.mass_matrix(&a) - arm.mass_matrix(&b)) / (2.0 * step)
                })
                .collect();
            let h = arm.velocity_forces(&q, &qd);
            let mut worst: f64 = 0.0;
            let mut scale: f64 = 0.0;
            for i in 0..NQ {
                let mut christoffel = 0.0;
                for j in 0..NQ {
                    for k in 0..NQ {
                        christoffel += (dm[k][(i, j)] - 0.5 * dm[i][(j, k)]) * qd[j] * qd[k];
                    }
                }
                scale = scale.max(christoffel.abs());
                worst = worst.max((christoffel - h[i]).abs());
            }
            println!(
                "{N} functions: smallest eigenvalue of M {smallest:.3e}, max |h - christoffel| = {worst:.2e} (scale {scale:.2e})"
            );
            assert!(worst < 1e-7 * scale);
        }
    }
    check::<1, 4, { nodes_per_link(1) }>(21);
    check::<2, 6, K2>(22);
    check::<4, 10, { nodes_per_link(4) }>(23);
}

/// Truth: the arm's kinetic energy does not depend on where it points, so M and h are invariant
/// under theta1 -> theta1 + c (the assembly works in link 1's root frame: to round-off).
#[test]
fn mass_matrix_and_velocity_forces_are_rotation_invariant() {
    let p = loaded_params(2);
    let arm = ExactArm::<2, 6, K2>::new(&p);
    for seed in 31..35 {
        let (q, qd) = curled_state::<6>(&p, seed);
        let (m, h) = (arm.mass_matrix(&q), arm.velocity_forces(&q, &qd));
        for shift in [1.234, -2.9, 100.0] {
            let mut turned = q;
            turned[0] += shift;
            let dm = max_abs(&(arm.mass_matrix(&turned) - m)) / max_abs(&m);
            let dh = max_abs(&(arm.velocity_forces(&turned, &qd) - h)) / max_abs(&h);
            assert!(
                dm < 1e-14 && dh < 1e-14,
                "shift {shift}: dM {dm:e}, dh {dh:e}"
            );
        }
    }
}

/// Truth: at the undeformed configuration both formulations describe the same rigid arm and
/// their kinematics agree to first order in q, so M(theta, q = 0) and, for rigid motion
/// (q' = 0), h are the same: the assumed-modes formulation as a peer (its modal integrals on
/// 48 nodes per link). To 1e-8 of max |M| (the 8-node interpolation of the shapes: measured
/// 1e-10 with `joint_loads`, 1.3e-9 with `clamped_free`) at random joint angles; the PD feed-forward (`rigid_torque`) equals the joint rows of
/// M theta'' + h there.
#[test]
fn undeformed_arm_matches_the_assumed_modes_formulation() {
    let p = loaded_params(2);
    let arm = ExactArm::<2, 6, K2>::new(&p);
    let peer = ModalArm::<2>::new(&p);
    let mut next = uniform(41);
    for _ in 0..5 {
        let mut q = SVector::<f64, 6>::zeros();
        let mut qd = SVector::<f64, 6>::zeros();
        q[0] = 3.0 * next();
        q[1] = 3.0 * next();
        qd[0] = 2.0 * next();
        qd[1] = 2.0 * next();
        let (m, mp) = (arm.mass_matrix(&q), peer.mass_matrix(&q));
        let (h, hp) = (arm.velocity_forces(&q, &qd), peer.velocity_forces(&q, &qd));
        let dm = max_abs(&(m - mp)) / max_abs(&mp);
        let dh = max_abs(&(h - hp)) / max_abs(&hp);
        println!(
            "theta {:.3} {:.3}: M differs by {dm:.2e}, h by {dh:.2e}",
            q[0], q[1]
        );
        assert!(dm < 1e-8 && dh < 1e-8);
        let accel = [next(), next()];
        let tau = arm.rigid_torque([q[0], q[1]], [qd[0], qd[1]], accel);
        for r in 0..2 {
            let rows = m[(r, 0)] * accel[0] + m[(r, 1)] * accel[1] + h[r];
            assert!(
                (tau[r] - rows).abs() < 1e-12 * (1.0 + rows.abs()),
                "{tau:?} vs {rows}"
            );
        }
    }
}

/// A free-motion design: torque drive with zero amplitudes (conservation laws:
/// tests/model_physics.rs).
fn free_params(zeta: f64) -> ArmParams {
    let mut p = loaded_params(2);
    p.set("drive", "torque").unwrap();
    for (name, value) in [
        ("torque1", 0.0),
        ("torque2", 0.0),
        ("zeta", zeta),
        ("rtol", 1e-11),
        ("atol", 1e-14),
    ] {
        p.set_value(name, value).unwrap();
    }
    p
}

/// Link 1 curled by ~1.2 rad at its tip and link 2 by ~-1 rad, spinning: far outside linear
/// kinematics.
fn curled_initial_state() -> (Vec<f64>, Vec<f64>) {
    let q = vec![0.3, 0.7, 0.3, -0.02, -0.3, 0.015];
    let qd = vec![1.5, -2.0, 0.5, -0.1, 0.4, 0.05];
    (q, qd)
}

/// Relative differences (geometrically exact - assumed modes) / assumed modes of ve and md.
fn small_amplitude_differences(drive: &str, degrees: f64) -> (f64, f64) {
    let run = |formulation: &str| {
        let mut p = ArmParams::default();
        p.set("formulation", formulation).unwrap();
        p.set("drive", drive).unwrap();
        p.set("theta_end", &format!("{degrees},{degrees}")).unwrap();
        // Bang-bang amplitudes scaled like the angles (default 1.0 and 0.3 N m for 90 deg).
        let scale = degrees / 90.0;
        p.set_value("torque1", scale).unwrap();
        p.set_value("torque2", 0.3 * scale).unwrap();
        p.set_value("atol", 1e-15).unwrap();
        simulate(&p).unwrap()
    };
    let (exact, linear) = (run("geometrically_exact"), run("assumed_modes"));
    (
        (exact.ve - linear.ve) / linear.ve,
        (exact.md - linear.md) / linear.md,
    )
}

/// Peer: the assumed-modes formulation with the same shapes is the geometrically exact one
/// linearised in q (foreshortening and the axial-tension (centrifugal stiffening) terms are
/// second order). Leading-order argument: mirroring the manoeuvre (theta -> -theta) mirrors the
/// arm, d -> -d, so |d| and ve are even in the amplitude A; the relative differences are
/// c A^2 (1 + O(A^2)), not O(A): from 0.9 deg to 0.09 deg they must shrink by 100 (measured,
/// mid design, 2 functions, `joint_loads`: prescribed ve 99.984, md 99.995; pd 99.990, 99.990;
/// `clamped_free`: 100.002, 99.991; 100.001, 100.068). The O(A^2) correction, measured between
/// 9 and 0.9 deg as 1.6% at most, is 1.6e-4 at 0.9 deg; the integrator's errors nearly cancel
/// (both formulations take the same steps); so |ratio/100 - 1| < 1%.
/// The torque drive's differences at 0.09 deg (4.8e-8 in ve) are within reach of the 8-node
/// quadrature floor (7e-10 with `joint_loads`, 3e-9 with `clamped_free`; gone at 12 nodes), so
/// there the check is the floor-aware one: |d(0.09) - d(0.9)/100| below the 1e-8 the quadrature
/// convergence test guarantees (measured ratios 101.4 and 101.6).
#[test]
fn small_amplitude_limit_agrees_with_assumed_modes() {
    for drive in ["prescribed", "pd", "torque"] {
        let (ve_big, md_big) = small_amplitude_differences(drive, 0.9);
        let (ve_small, md_small) = small_amplitude_differences(drive, 0.09);
        let (ratio_ve, ratio_md) = (ve_big / ve_small, md_big / md_small);
        println!(
            "{drive}: relative differences at 0.9 deg ve {ve_big:.4e} md {md_big:.4e}; at 0.09 deg ve {ve_small:.4e} md {md_small:.4e}; ratios {ratio_ve:.3} {ratio_md:.3}"
        );
        assert!(
            ve_big.abs() < 1e-4 && md_big.abs() < 1e-4,
            "agree at small amplitude"
        );
        if drive == "torque" {
            assert!((ve_small - ve_big / 100.0).abs() < 1e-8);
            assert!((md_small - md_big / 100.0).abs() < 1e-8);
        } else {
            assert!((ratio_ve / 100.0 - 1.0).abs() < 0.01, "ve ratio {ratio_ve}");
            assert!((ratio_md / 100.0 - 1.0).abs() < 0.01, "md ratio {ratio_md}");
        }
    }
}

/// Truth: an inextensible arm cannot reach farther than its length, |r2(L2) - r1(0)| <= L1 + L2
/// and |r1(L1)| <= L1 at all times (a conservation-like bound on the history, 1 ms samples of the
/// dense output). On the floppy design (L 1.4 m, T 1 mm, W 4 cm) the linear kinematics stretch the
/// arm past its length, so there the formulations must part: the assumed-modes md exceeds the
/// geometrically exact one (measured with `joint_loads`: 5.39 m against 3.64 m on a 2.8 m arm;
/// `clamped_free` 5.46 m against 3.53 m).
#[test]
fn floppy_arm_stays_within_its_length() {
    let exact = equal_links(1.4, 0.001, 0.04);
    let mut linear = exact.clone();
    linear.set("formulation", "assumed_modes").unwrap();
    let times: Vec<f64> = (0..=3000).map(|i| i as f64 * 1e-3).collect();
    let reach = |p: &ArmParams| -> (f64, f64) {
        let samples = simulate_trajectory(p, &times).unwrap();
        let mut longest: f64 = 0.0;
        let mut joint: f64 = 0.0;
        let arm = ExactArm::<2, 6, K2>::new(p);
        for s in &samples {
            let (th1, th2) = (s.coordinates[0], s.coordinates[1]);
            let rigid = [
                p.length1 * th1.cos() + p.length2 * (th1 + th2).cos(),
                p.length1 * th1.sin() + p.length2 * (th1 + th2).sin(),
            ];
            let tip = [rigid[0] + s.deflection[0], rigid[1] + s.deflection[1]];
            longest = longest.max((tip[0] * tip[0] + tip[1] * tip[1]).sqrt());
            let r1 = arm.joint_position(&SVector::<f64, 6>::from_column_slice(&s.coordinates));
            joint = joint.max((r1[0] * r1[0] + r1[1] * r1[1]).sqrt());
        }
        (longest, joint)
    };
    let total = exact.length1 + exact.length2;
    let (exact_reach, exact_joint) = reach(&exact);
    let (linear_reach, _) = reach(&linear);
    let (md_exact, md_linear) = (simulate(&exact).unwrap().md, simulate(&linear).unwrap().md);
    println!(
        "floppy: md exact {md_exact:.4} m, linear {md_linear:.4} m; longest reach exact {exact_reach:.6} m, linear {linear_reach:.4} m of {total} m; joint 2 within {exact_joint:.6} m of {} m",
        exact.length1
    );
    assert!(exact_reach <= total * (1.0 + 1e-12));
    assert!(exact_joint <= exact.length1 * (1.0 + 1e-12));
    assert!(
        linear_reach > total,
        "the linear kinematics stretch this arm"
    );
    assert!(md_linear > md_exact);
}

/// Quadrature convergence, the node count's justification: outputs with the production nodes K
/// against 2K agree to 1e-8 relative (100x below the default rtol, so the quadrature never
/// competes with the integrator). Prescribed default manoeuvre on the floppy design (the most
/// curled of the study's range: md 1.26 (L1 + L2)) and the mid design, the same integration as
/// `simulate` (continuous-time maxima for md), in both bases. Measured, 2 functions, K = 8 vs 16:
/// `clamped_free` (the binding basis) floppy ve 8e-10, md 6e-9, mid 2e-10, 3e-10 (6 nodes: 1e-6,
/// too coarse); `joint_loads` floppy 2e-11, 8e-12, mid 1e-12, 3e-12. 3 functions at 12, 6 at
/// 16 nodes.
#[test]
fn outputs_converge_in_the_nodes() {
    fn outputs<const N: usize, const NQ: usize, const NF: usize, const K: usize, const S: usize>(
        p: &ArmParams,
    ) -> (f64, f64) {
        let arm = ExactArm::<N, NQ, K>::new(p);
        let profile = Profile::new(p);
        let mut system = PrescribedArm::<ExactArm<N, NQ, K>, NQ, NF, S>::new(&arm, profile);
        let mut atol = SVector::<f64, S>::zeros();
        for i in 0..2 {
            for j in 0..N {
                atol[i * N + j] = p.atol;
                atol[NF + i * N + j] = p.atol * arm.design.frequency[i][j];
            }
        }
        atol[2 * NF] = p.atol * (p.length1 + p.length2) * (p.duration + p.settle);
        let tol = Tolerances {
            rtol: p.rtol,
            atol,
            max_steps: 10_000_000,
        };
        let (segments, count) = profile.segments();
        let mut y = SVector::<f64, S>::zeros();
        let mut md_squared: f64 = 0.0;
        for segment in &segments[..count] {
            system.set_segment(segment);
            let mut g_old = system.deflection_squared(segment.start, &y);
            // Continuous-time maxima as `simulate` searches them: step-end samples alone move
            // by ~(w h)^2 ~ 1e-6 when round-off shifts the step sequence.
            let observer = |step: &flexsa::model::integrators::Step<S>| {
                let g = |theta: f64| {
                    system.deflection_squared(step.time(theta), &step.interpolate(theta))
                };
                let g_new = g(1.0);
                let peak =
                    flexsa::model::outputs::step_maximum(g_old, g(0.5), g_new, md_squared, g);
                md_squared = md_squared.max(peak);
                g_old = g_new;
            };
            y = integrate(&system, segment.start, segment.end, y, &tol, observer)
                .unwrap()
                .0;
        }
        (y[2 * NF], md_squared.sqrt())
    }
    fn check<const N: usize, const NQ: usize, const NF: usize, const K: usize, const S: usize>(
        p: &ArmParams,
        coarse: (f64, f64),
        name: &str,
    ) {
        let fine = outputs::<N, NQ, NF, K, S>(p);
        let (dve, dmd) = (
            ((coarse.0 - fine.0) / fine.0).abs(),
            ((coarse.1 - fine.1) / fine.1).abs(),
        );
        println!(
            "{name} ({}), {N} functions, {} vs {K} nodes: ve {dve:.1e}, md {dmd:.1e}",
            flexsa::model::params::text_name(&p.basis),
            K / 2
        );
        assert!(dve < 1e-8 && dmd < 1e-8);
    }
    for (name, length, thickness, width, basis) in [
        ("floppy", 1.4, 0.001, 0.04, "joint_loads"),
        ("mid", 0.8, 0.0025, 0.055, "joint_loads"),
        ("floppy", 1.4, 0.001, 0.04, "clamped_free"),
        ("mid", 0.8, 0.0025, 0.055, "clamped_free"),
    ] {
        let mut p = equal_links(length, thickness, width);
        p.set("basis", basis).unwrap();
        check::<2, 6, 4, { 2 * K2 }, 9>(&p, outputs::<2, 6, 4, K2, 9>(&p), name);
        p.set_value("modes", 3.0).unwrap();
        const K3: usize = nodes_per_link(3);
        check::<3, 8, 6, { 2 * K3 }, 13>(&p, outputs::<3, 8, 6, K3, 13>(&p), name);
        p.set_value("modes", 6.0).unwrap();
        const K6: usize = nodes_per_link(6);
        check::<6, 14, 12, { 2 * K6 }, 25>(&p, outputs::<6, 14, 12, K6, 25>(&p), name);
    }
}

/// Bad input: a non-finite state is a failed design with its error (SimError), never a panic;
/// a manoeuvre of 720 deg on both joints in 1 s (which makes the assumed-modes model deflect
/// beyond the arm's reach, its centrifugal softening unbounded) stays finite in the geometrically exact one, whose links
/// cannot stretch.
#[test]
fn bad_states_fail_with_an_error() {
    let p = free_params(0.01);
    let (mut q0, qd0) = curled_initial_state();
    q0[3] = f64::NAN;
    match integrate_forced(&p, &q0, &qd0, 0.5) {
        Err(SimError::NonFinite { .. }) => {}
        other => panic!("expected a non-finite failure, got {other:?}"),
    }
    let mut spin = ArmParams::default();
    spin.set("formulation", "geometrically_exact").unwrap();
    spin.set("theta_end", "720,720").unwrap();
    spin.set_value("duration", 1.0).unwrap();
    let out = simulate(&spin).unwrap();
    println!("720 deg in 1 s: md {} m, ve {} m^2 s", out.md, out.ve);
    let reach = 2.0 * (spin.length1 + spin.length2);
    assert!(out.md.is_finite() && out.md <= reach);
    let mut linear = spin.clone();
    linear.set("formulation", "assumed_modes").unwrap();
    // Unbounded softening: a deflection beyond anything the arm can reach, or no result.
    match simulate(&linear) {
        Ok(o) => assert!(o.md > reach, "assumed modes md {} m", o.md),
        Err(e) => assert!(matches!(e, SimError::NonFinite { .. }), "{e:?}"),
    }
}

/// The shape functions come from one adapter, and they are the assumed-modes model's: the
/// strain energy 1/2 EI int psi'^2 = 1/2 q^T K q uses the shared stiffness (checked here against
/// a direct quadrature of EI int (sum phi_j'' q_j)^2 over the adapter's shapes).
#[test]
fn strain_energy_is_the_shared_stiffness_of_the_basis_shapes() {
    let p = loaded_params(3);
    let arm = ExactArm::<3, 8, { nodes_per_link(3) }>::new(&p);
    let (q, _) = curled_state::<8>(&p, 51);
    let mut direct = 0.0;
    for (link, (length, thickness, width)) in [
        (p.length1, p.thickness1, p.width1),
        (p.length2, p.thickness2, p.width2),
    ]
    .into_iter()
    .enumerate()
    {
        let shapes = shape_functions::<3>(&p, link);
        let ei = p.youngs_modulus * width * thickness.powi(3) / 12.0;
        let panels = 20000;
        let h = length / panels as f64;
        for i in 0..panels {
            let s = (i as f64 + 0.5) * h;
            let curvature: f64 = (0..3)
                .map(|j| shapes[j].curvature(s) * q[2 + link * 3 + j])
                .sum();
            direct += 0.5 * ei * curvature * curvature * h;
        }
    }
    let mine = arm.strain_energy(&q);
    println!("strain energy {mine} J, direct {direct} J");
    assert!((mine - direct).abs() < 1e-7 * direct);
}

/// ve and md (continuous maxima, the same search as `simulate`) of the bang-bang drive with a
/// fixed K nodes per link: a reference outside the production node ladder.
fn bang_bang_reference<const K: usize>(p: &ArmParams) -> (f64, f64) {
    let arm = ExactArm::<2, 6, K>::new(p);
    let mut system =
        ForcedArm::<ExactArm<2, 6, K>, 6, 14>::new(&arm, Profile::new(p), TorqueLaw::new(p));
    let (f, total) = (arm.design.frequency, p.length1 + p.length2);
    let mut atol = SVector::<f64, 14>::zeros();
    for r in 0..2 {
        atol[r] = p.atol / total;
        atol[6 + r] = p.atol / total * f[0][0];
    }
    for i in 0..2 {
        for j in 0..2 {
            atol[2 + 2 * i + j] = p.atol;
            atol[8 + 2 * i + j] = p.atol * f[i][j];
        }
    }
    atol[12] = p.atol * total * (p.duration + p.settle);
    atol[13] = f64::INFINITY;
    let tol = Tolerances {
        rtol: p.rtol,
        atol,
        max_steps: 10_000_000,
    };
    let ts = p.torque_switch;
    let mut y = SVector::<f64, 14>::zeros();
    let mut md_squared: f64 = 0.0;
    for (start, end) in [(0.0, ts), (ts, 2.0 * ts), (2.0 * ts, p.duration + p.settle)] {
        let segment = Segment {
            start,
            end,
            piece: Piece::Hold,
        };
        system.set_segment(&segment);
        let mut g_old = system.deflection_squared(start, &y);
        md_squared = md_squared.max(g_old);
        let observer = |step: &Step<14>| {
            let g =
                |theta: f64| system.deflection_squared(step.time(theta), &step.interpolate(theta));
            let (g_mid, g_new) = (g(0.5), g(1.0));
            md_squared = md_squared.max(step_maximum(g_old, g_mid, g_new, md_squared, g));
            g_old = g_new;
        };
        y = integrate(&system, start, end, y, &tol, observer).unwrap().0;
    }
    (y[12], md_squared.sqrt())
}

/// Truth: a converged reference. Bang-bang torques of the torque study (0.95, 0.25 N m) whip a
/// floppy link 2 (1.4 m, 1 mm) on a stiff link 1 (0.2 m, 4 mm) into S-shapes (root stress
/// 551 MPa): with `joint_loads` 8 nodes miss ve by 10% (tail 0.74), 16 by 1.2e-5 (tail 0.024),
/// so `simulate` repeats the run with 32 (tail 1e-4). It must agree with a fixed 48-node
/// integration to 1e-6 (measured: ve 1.4e-8, md 2.5e-12).
#[test]
fn whipping_links_are_rerun_with_more_nodes() {
    let mut p = loaded_params(2);
    for (name, value) in [
        ("L1", 0.2),
        ("T1", 0.004),
        ("W1", 0.07),
        ("L2", 1.4),
        ("T2", 0.001),
        ("W2", 0.04),
        ("hub1_inertia", 0.0),
        ("joint2_mass", 0.0),
        ("joint2_inertia", 0.0),
        ("payload_mass", 0.0),
        ("payload_inertia", 0.0),
        ("torque1", 0.95),
        ("torque2", 0.25),
    ] {
        p.set_value(name, value).unwrap();
    }
    p.set("drive", "torque").unwrap();
    let out = simulate(&p).unwrap();
    let (ve, md) = bang_bang_reference::<48>(&p);
    let coarse = bang_bang_reference::<K2>(&p);
    let (dve, dmd) = (((out.ve - ve) / ve).abs(), ((out.md - md) / md).abs());
    println!(
        "whipping link: simulate ve {} md {}; 48 nodes ve {ve} md {md} (rel {dve:.1e}, {dmd:.1e}); 8 nodes alone ve {} ({:.1e})",
        out.ve,
        out.md,
        coarse.0,
        ((coarse.0 - ve) / ve).abs()
    );
    assert!(dve < 1e-6 && dmd < 1e-6);
    assert!(
        ((coarse.0 - ve) / ve).abs() > 1e-2,
        "8 nodes alone are far off here"
    );
}

/// Bad input: a curl no node count of the ladder resolves (10 N m bang-bang on the floppy arm,
/// links wound around themselves: GPa strains) is a failed design with its error, naming the
/// formulation, the nodes and the tail.
#[test]
fn unresolvable_curl_is_a_failed_design() {
    let mut p = equal_links(1.4, 0.001, 0.04);
    p.set("drive", "torque").unwrap();
    p.set_value("torque1", 10.0).unwrap();
    p.set_value("torque2", 2.5).unwrap();
    // 2 functions per link (the torque drive's default is 3, with which this curl is resolved).
    p.set_value("modes", 2.0).unwrap();
    match simulate(&p) {
        Err(e @ SimError::Unresolved { nodes: 32, .. }) => {
            let text = e.to_string();
            println!("{text}");
            assert!(text.contains("geometrically exact") && text.contains("32 quadrature nodes"));
            assert!(text.contains("L1=1.4"));
        }
        other => panic!("expected an unresolved design, got {other:?}"),
    }
}
