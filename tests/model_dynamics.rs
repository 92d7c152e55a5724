//! The assembled matrices against independent truths: kinetic energy by direct quadrature of the
//! issue's kinematics, Lagrange's velocity terms from finite differences of M, cantilever theory.

use flexsa::model::basis::ShapeFunction;
use flexsa::model::modes::cantilever_root;
use flexsa::model::{ArmDynamics, ArmParams, Basis};
use nalgebra::DMatrix;

mod common;
use common::arms::loaded_arm;

fn loaded_params(basis: Basis, modes: usize) -> ArmParams {
    ArmParams {
        basis,
        ..loaded_arm(modes)
    }
}

fn sample_state(modes: usize, seed: u64) -> (Vec<f64>, Vec<f64>) {
    // Small deterministic pseudo-random state (splitmix64), elastic coordinates of cm order.
    let mut s = seed;
    let mut next = || {
        s = s.wrapping_add(0x9E3779B97F4A7C15);
        let mut z = s;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58476D1CE4E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D049BB133111EB);
        ((z ^ (z >> 31)) as f64 / u64::MAX as f64) * 2.0 - 1.0
    };
    let n = 2 + 2 * modes;
    let q: Vec<f64> = (0..n)
        .map(|k| if k < 2 { 2.0 * next() } else { 0.03 * next() })
        .collect();
    let qd: Vec<f64> = (0..n)
        .map(|k| if k < 2 { 3.0 * next() } else { 0.5 * next() })
        .collect();
    (q, qd)
}

/// Positions straight from the kinematics (independent of the implementation; the
/// shape functions are the model's, checked on their own in tests/model_basis.rs and
/// tests/model_modes.rs):
/// p1(x) = R(th1)[x, v1], p2(x) = p1(L1) + R(th1 + v1'(L1) + th2)[x, v2]. Returns the point of
/// link `link` at x, plus the absolute angle of link 2's tip frame when asked for its tip.
struct Kinematics {
    l: [f64; 2],
    shapes: [Vec<ShapeFunction>; 2],
}

impl Kinematics {
    fn new(p: &ArmParams) -> Kinematics {
        let l = [p.length1, p.length2];
        let arm = ArmDynamics::new(p).unwrap();
        let shapes = [arm.shapes(0), arm.shapes(1)];
        Kinematics { l, shapes }
    }
    fn v(&self, i: usize, q: &[f64], x: f64) -> (f64, f64) {
        let n = self.shapes[0].len();
        let qi = &q[2 + i * n..2 + (i + 1) * n];
        let v = self.shapes[i]
            .iter()
            .zip(qi)
            .map(|(s, c)| s.value(x) * c)
            .sum();
        let slope = self.shapes[i]
            .iter()
            .zip(qi)
            .map(|(s, c)| s.slope(x) * c)
            .sum();
        (v, slope)
    }
    fn point(&self, link: usize, q: &[f64], x: f64) -> [f64; 2] {
        let rot = |a: f64, v: [f64; 2]| {
            [
                a.cos() * v[0] - a.sin() * v[1],
                a.sin() * v[0] + a.cos() * v[1],
            ]
        };
        if link == 0 {
            return rot(q[0], [x, self.v(0, q, x).0]);
        }
        let (v1l, s1l) = self.v(0, q, self.l[0]);
        let joint = rot(q[0], [self.l[0], v1l]);
        let r = rot(q[0] + s1l + q[1], [x, self.v(1, q, x).0]);
        [joint[0] + r[0], joint[1] + r[1]]
    }
    /// Absolute angles of the rotors: hub 1, motor 2 (a2), payload (a2 + v2'(L2)).
    fn angles(&self, q: &[f64]) -> [f64; 3] {
        let a2 = q[0] + q[1] + self.v(0, q, self.l[0]).1;
        [q[0], a2, a2 + self.v(1, q, self.l[1]).1]
    }
}

/// Jacobian columns d p / d Q_k by central differences (step 1e-6), for position function f.
fn jacobian<const D: usize>(f: &dyn Fn(&[f64]) -> [f64; D], q: &[f64]) -> Vec<[f64; D]> {
    (0..q.len())
        .map(|k| {
            let h = 1e-6;
            let mut a = q.to_vec();
            let mut b = q.to_vec();
            a[k] += h;
            b[k] -= h;
            let (fa, fb) = (f(&a), f(&b));
            std::array::from_fn(|c| (fa[c] - fb[c]) / (2.0 * h))
        })
        .collect()
}

/// Truth: T = 1/2 int m |p'|^2 dx + lumped terms with p' = (dp/dQ) Q', i.e.
/// M = int m J^T J dx + sum of lumped J^T m J, J by finite differences of the positions
/// and the integral by composite Simpson (4000 panels). Agreement to 1e-7 of max |M|.
#[test]
fn mass_matrix_equals_direct_quadrature_of_kinetic_energy() {
    for (basis, modes) in [
        (Basis::ClampedFree, 1),
        (Basis::ClampedFree, 2),
        (Basis::JointLoads, 2),
        (Basis::JointLoads, 4),
    ] {
        let p = loaded_params(basis, modes);
        let arm = ArmDynamics::new(&p).unwrap();
        let kin = Kinematics::new(&p);
        let (q, _) = sample_state(modes, 7 + modes as u64);
        let n = q.len();
        let mut m = DMatrix::<f64>::zeros(n, n);
        let masses = [
            p.density * p.width1 * p.thickness1,
            p.density * p.width2 * p.thickness2,
        ];
        let add = |m: &mut DMatrix<f64>, weight: f64, jac: &[[f64; 2]]| {
            for a in 0..n {
                for b in 0..n {
                    m[(a, b)] += weight * (jac[a][0] * jac[b][0] + jac[a][1] * jac[b][1]);
                }
            }
        };
        for (link, mass_per_length) in masses.iter().enumerate() {
            let panels = 4000;
            let dx = kin.l[link] / panels as f64;
            for i in 0..=panels {
                let x = i as f64 * dx;
                let w = if i == 0 || i == panels {
                    1.0
                } else if i % 2 == 1 {
                    4.0
                } else {
                    2.0
                };
                let jac = jacobian(&|qq: &[f64]| kin.point(link, qq, x), &q);
                add(&mut m, mass_per_length * w * dx / 3.0, &jac);
            }
        }
        add(
            &mut m,
            p.joint2_mass,
            &jacobian(&|qq: &[f64]| kin.point(0, qq, kin.l[0]), &q),
        );
        add(
            &mut m,
            p.payload_mass,
            &jacobian(&|qq: &[f64]| kin.point(1, qq, kin.l[1]), &q),
        );
        let rot = jacobian(&|qq: &[f64]| kin.angles(qq), &q);
        for a in 0..n {
            for b in 0..n {
                m[(a, b)] += p.hub1_inertia * rot[a][0] * rot[b][0]
                    + p.joint2_inertia * rot[a][1] * rot[b][1]
                    + p.payload_inertia * rot[a][2] * rot[b][2];
            }
        }
        let mine = arm.mass_matrix(&q);
        let scale = m.amax();
        let diff = (&mine - &m).amax() / scale;
        println!("{basis:?} x{modes}: max |M - M_quadrature| / max|M| = {diff:e}");
        assert!(
            diff < 1e-7,
            "mass matrix differs from direct quadrature by {diff:e}"
        );
        assert!((arm.end_effector(&q)[0] - kin.point(1, &q, kin.l[1])[0]).abs() < 1e-14);
        assert!((arm.end_effector(&q)[1] - kin.point(1, &q, kin.l[1])[1]).abs() < 1e-14);
    }
}

/// Truth: Lagrange's velocity terms are h_i = sum_jk (dM_ij/dQ_k - 1/2 dM_jk/dQ_i) Q'_j Q'_k
/// (the Christoffel form), here with dM/dQ by central differences of the mass matrix.
#[test]
fn velocity_forces_equal_christoffel_terms_of_mass_matrix() {
    for (basis, modes) in [(Basis::ClampedFree, 1), (Basis::JointLoads, 3)] {
        let p = loaded_params(basis, modes);
        let arm = ArmDynamics::new(&p).unwrap();
        let (q, qd) = sample_state(modes, 99);
        let n = q.len();
        let dm: Vec<DMatrix<f64>> = (0..n)
            .map(|k| {
                let h = 1e-6;
                let mut a = q.clone();
                let mut b = q.clone();
                a[k] += h;
                b[k] -= h;
                (arm.mass_matrix(&a) - arm.mass_matrix(&b)) / (2.0 * h)
            })
            .collect();
        let h = arm.velocity_forces(&q, &qd);
        let mut scale: f64 = 0.0;
        let mut worst: f64 = 0.0;
        for i in 0..n {
            let mut hi = 0.0;
            for j in 0..n {
                for k in 0..n {
                    hi += (dm[k][(i, j)] - 0.5 * dm[i][(j, k)]) * qd[j] * qd[k];
                }
            }
            scale = scale.max(hi.abs());
            worst = worst.max((hi - h[i]).abs());
        }
        println!("{basis:?} x{modes}: max |h - christoffel| = {worst:e} (scale {scale:e})");
        assert!(worst < 1e-7 * scale);
    }
}

/// Generalised eigenfrequencies sqrt(eig(K_b, M_b)) of a diagonal block.
fn block_frequencies(m: &DMatrix<f64>, k: &DMatrix<f64>, start: usize, n: usize) -> Vec<f64> {
    let mb = m.view((start, start), (n, n)).into_owned();
    let kb = k.view((start, start), (n, n)).into_owned();
    let l = mb.cholesky().unwrap().l();
    let l_inv = l.clone().try_inverse().unwrap();
    let a = &l_inv * kb * l_inv.transpose();
    let mut w: Vec<f64> = a
        .symmetric_eigen()
        .eigenvalues
        .iter()
        .map(|x| x.sqrt())
        .collect();
    w.sort_by(f64::total_cmp);
    w
}

/// Truth: a clamped-free Euler-Bernoulli beam has w_j = b_j^2 sqrt(EI/(m L^4)); the ratios
/// w2/w1 = 6.2669, w3/w1 = 17.5475 are those tabulated in the seed thesis's structural appendix.
/// Joints locked: link 2's block on its own; link 1's block with a negligible link 2
/// (L2 = 1 mm, W2 = 1 nm: its 7e-12 kg at link 1's tip moves link 1's frequencies by ~1e-10).
/// Both bases (with the joint-loads basis link 1's shapes carry that 7e-12 kg tip body).
#[test]
fn locked_joint_frequencies_are_cantilever_frequencies() {
    for basis in [Basis::ClampedFree, Basis::JointLoads] {
        locked_joint_frequencies_for(basis);
    }
}

fn locked_joint_frequencies_for(basis: Basis) {
    let mut p = ArmParams {
        basis,
        ..ArmParams::default()
    };
    p.set_value("modes", 6.0).unwrap();
    p.set("L1", "0.7").unwrap();
    p.set("T1", "3mm").unwrap();
    p.set("L2", "1mm").unwrap();
    p.set_value("W2", 1e-9).unwrap();
    let arm = ArmDynamics::new(&p).unwrap();
    let q = vec![0.0; arm.n_coords()];
    let (m, k) = (arm.mass_matrix(&q), arm.stiffness_matrix());
    for (link, (length, thickness, width)) in [
        (p.length1, p.thickness1, p.width1),
        (p.length2, p.thickness2, p.width2),
    ]
    .into_iter()
    .enumerate()
    {
        let ei = p.youngs_modulus * width * thickness.powi(3) / 12.0;
        let mass_per_length = p.density * width * thickness;
        let w = block_frequencies(&m, &k, 2 + 6 * link, 6);
        for (j, wj) in w.iter().enumerate() {
            let exact =
                cantilever_root(j + 1).powi(2) * (ei / (mass_per_length * length.powi(4))).sqrt();
            let rel = (wj - exact).abs() / exact;
            println!(
                "{basis:?} link {} mode {}: {wj} rad/s vs {exact} (rel {rel:e})",
                link + 1,
                j + 1
            );
            assert!(rel < 1e-6);
        }
        assert!(
            (w[1] / w[0] - 6.2669).abs() < 5e-5,
            "w2/w1 = {}",
            w[1] / w[0]
        );
        assert!(
            (w[2] / w[0] - 17.5475).abs() < 5e-5,
            "w3/w1 = {}",
            w[2] / w[0]
        );
        let reported = arm.cantilever_frequencies(link);
        assert!((reported[0] - w[0]).abs() < 1e-6 * w[0]);
    }
}

/// Truth: a cantilever under the distributed load q(x) = m alpha x (a hub turning with angular
/// acceleration alpha, seen in the link frame) has the static tip deflection
/// w_tip = 11 q0 L^4 / (120 EI), q0 = m alpha L (beam tables, linearly varying load). From the
/// assembled matrices at zero velocity: K_ff q = -M_f,theta1 alpha; 3 functions within 0.5%, both
/// bases (link 2 negligible: the joint-locked arm with real link 2 is tests/model_basis.rs).
#[test]
fn quasi_static_tip_deflection_from_matrices() {
    for basis in [Basis::ClampedFree, Basis::JointLoads] {
        quasi_static_tip_deflection_for(basis);
    }
}

fn quasi_static_tip_deflection_for(basis: Basis) {
    let mut p = ArmParams {
        basis,
        ..ArmParams::default()
    };
    p.set_value("modes", 3.0).unwrap();
    p.set("L2", "1mm").unwrap();
    p.set_value("W2", 1e-9).unwrap();
    let arm = ArmDynamics::new(&p).unwrap();
    let n = arm.n_coords();
    let alpha = 0.05;
    let m = arm.mass_matrix(&vec![0.0; n]);
    let k = arm.stiffness_matrix();
    let kf = k.view((2, 2), (3, 3)).into_owned();
    let load = -m.view((2, 0), (3, 1)).into_owned() * alpha;
    let q1 = kf.lu().solve(&load).unwrap();
    let shapes = arm.shapes(0);
    let tip: f64 = (0..3).map(|j| shapes[j].value(p.length1) * q1[j]).sum();
    let mass_per_length = p.density * p.width1 * p.thickness1;
    let ei = p.youngs_modulus * p.width1 * p.thickness1.powi(3) / 12.0;
    let exact = 11.0 * mass_per_length * alpha * p.length1.powi(5) / (120.0 * ei);
    let rel = (tip.abs() - exact).abs() / exact;
    println!("{basis:?}: static tip {tip} m vs beam table {exact} m: rel {rel:e}");
    assert!(tip < 0.0, "the tip lags behind a positive hub acceleration");
    assert!(rel < 0.005);
}
