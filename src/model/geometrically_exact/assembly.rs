//! The geometrically exact arm's per-design tables and the state-dependent assembly of M(Q),
//! h(Q, Q') and the end-effector deviation d (see the module docs for the derivation).
//!
//! # Discrete form
//! Both links' nodes (K per link) carry point masses mu_k = m_i w_k; their positions are
//! r_k = sum_l C_kl e(psi_l) with the global cumulative matrix C (link 1's rule on link 1; on
//! link 2, link 1's full-length weights for the joint plus link 2's rule), and the motor-2 mass
//! and the payload sit at the joint and the tip rows of C. The node angle psi_k is linear in Q,
//! psi_k = p_k . Q + const, with constant gradients p_k. Then, exactly for this discrete system,
//! ```text
//! T = 1/2 sum_kl W_kl cos(psi_k - psi_l) psi_k' psi_l',   W = C^T diag(mu) C + lumped rows,
//! M = sum_kl W_kl cos(psi_k - psi_l) p_k p_l^T + rotors,
//! h = sum_k p_k sigma_k,  sigma_k = sum_l W_kl sin(psi_k - psi_l) psi_l'^2,
//! ```
//! which is Kane's sum_i mu_i J_i^T J_i and sum_i mu_i J_i^T a_v,i with J_i = sum_l C_il
//! e_perp(psi_l) p_l^T and a_v,i = -sum_l C_il e(psi_l) psi_l'^2 (collected by node pairs: every
//! product of two cumulative sums becomes one W). W is constant per design, so a right-hand side
//! costs one sine and cosine per node ([`unit_tangents`], the nodes vectorised) plus the sums below.
//!
//! # Factored sums
//! With cos(psi_k - psi_l) = c_k c_l + s_k s_l and sin(psi_k - psi_l) = s_k c_l - c_k s_l every
//! sum is a pair of quadratic or bilinear forms in W. Each diagonal block is factored once,
//! W_ii = L L^T (Cholesky), so (c o f_a)^T W_ii (c o f_b) = (L^T (c o f_a)) . (L^T (c o f_b)):
//! one triangular product of the N + 2 columns [c o f_0..f_N, c o psi'^2] (and their sin
//! twins) per link, K (K + 1)/2 (N + 2) multiply-adds each. The coupling block is rank one,
//! W_12 = w1 column^T (all of link 2 and the payload see joint 2 at sum_k w1_k e_k): its sums
//! separate into O(K (N + 1)) products. This is the structure of the Jacobians: every column of
//! link 2 except its own q_2j is the joint's Jacobian plus a multiple of the perpendicular of
//! r2(s) - r2(0). Measured before issue 14 (2 modes, 8 nodes, prescribed drive): about 4.3k
//! instructions for M and h, 2.4k for the configuration (16 libm sin_cos), 6.9k for the whole
//! prescribed right-hand side against 1.0k for the assumed-modes one; since issue 14 M and h are
//! about 60% of the prescribed simulation's profile, the tangents 12%, the 4x4 solve 4%.
//!
//! # Reduced gradients
//! In the coordinates u = [theta1, beta2, q_1j, q_2j] with beta2 = theta1 + theta2 +
//! sum_j phi_1j'(L1) q_1j (the angle of link 2's root), every node gradient is sparse:
//! link 1 node k: [1, 0, phi_1j'(s_k), 0]; link 2 node k: [0, 1, 0, phi_2j'(s_k)]. The sums are
//! accumulated in u and mapped back once: Q' -> u' = E^T Q', M = E X E^T, h = E y, with
//! E = I + c e_1^T, c = [1, 0, phi_1j'(L1), 0].

// Node, link and coordinate indices as in the equations (and fixed-size loops the compiler
// unrolls and vectorises).
#![allow(clippy::needless_range_loop)]

use nalgebra::{SMatrix, SVector};

use super::super::integrals::ModalArm;
use super::super::params::ArmParams;
use super::kinematics::{unit_tangents, LinkRule};

/// Rigid-arm inertia sums (kg m^2) for the feed-forward of the PD drive: the W blocks summed
/// over their nodes, which are int m x^2 type moments of the straight links.
#[derive(Clone, Copy, Debug)]
struct RigidInertia {
    /// sum W_11: int m1 s^2 ds + (m2 L2 + m_h2 + m_p) L1^2.
    s11: f64,
    /// sum W_12: L1 (int m2 s ds + m_p L2).
    s12: f64,
    /// sum W_22: int m2 s^2 ds + m_p L2^2.
    s22: f64,
    /// Rotor inertias J_h1 (turns with theta1) and J_h2 + J_p (turn with theta1 + theta2).
    hub: f64,
    outer: f64,
}

/// Per-design tables of the geometrically exact arm with N shape functions and K quadrature
/// nodes per link (NQ = 2 + 2N coordinates).
#[derive(Clone, Debug)]
pub struct ExactArm<const N: usize, const NQ: usize, const K: usize> {
    /// The assumed-modes per-design precomputation: stiffness K_i (exact here: the strain energy
    /// 1/2 EI int psi'^2 is 1/2 q^T K q), damping D_i, frequencies (error control) and root
    /// stress per coordinate; one definition for both formulations.
    pub design: ModalArm<N>,
    /// Each link's quadrature rule and cumulative matrix.
    pub rule: [LinkRule<K>; 2],
    /// f[i][a][k]: the node-angle gradient of link i's node k in its reduced coordinate a
    /// (a = 0: the link's root angle, 1; a = 1 + j: the shape slope phi_ij'(s_k), 1/m).
    /// Rows 0..=N used.
    f: [[[f64; K]; NQ]; 2],
    /// phi_1j'(L1), 1/m: link 1's tip slope, which turns link 2's root.
    joint_slope: [f64; N],
    /// Transposed lower Cholesky factors L_i^T of the diagonal blocks, W_ii = L_i L_i^T,
    /// sqrt(kg) m (upper triangular, row n holds L_i[j][n] for j >= n).
    factor_t: [[[f64; K]; K]; 2],
    /// The off-diagonal block is rank one, W_12[k][l] = w1_k column_l (every mass on link 2 and
    /// the payload sees joint 2 at sum_k w1_k e_k): link 1's weights (m) and the column (kg m).
    joint_weight: [f64; K],
    joint_column: [f64; K],
    /// gamma[i][l] = sum_k mu_k C_kl over the point masses k (lumped ones included): the first
    /// moment about node l of the masses beyond it, kg m; the weight's potential is
    /// g sum_l gamma_l sin psi_l (link 2's gamma is `joint_column`).
    weight_moment: [[f64; K]; 2],
    /// Rotor terms of M (constant: each rotor angle is linear in Q).
    rotor: SMatrix<f64, NQ, NQ>,
    rigid: RigidInertia,
}

/// The configuration-dependent quantities of Q (one sine and cosine per node).
#[derive(Clone, Copy, Debug)]
pub struct Configuration<const K: usize> {
    /// Unit tangents (cos, sin) at link i's nodes in link 1's root frame (the inertial frame
    /// turned by -theta1).
    cos: [[f64; K]; 2],
    sin: [[f64; K]; 2],
    /// End-effector deviation d = r2(L2) - p_rigid, link 1's root frame, m.
    deflection: [f64; 2],
    /// Joint 2 position r1(L1), link 1's root frame, m.
    joint: [f64; 2],
    /// Tip position relative to joint 2, link 1's root frame, m.
    outer: [f64; 2],
}

#[inline]
fn rotate(c: f64, s: f64, v: [f64; 2]) -> [f64; 2] {
    [c * v[0] - s * v[1], s * v[0] + c * v[1]]
}

/// Lower Cholesky factor of a symmetric positive semi-definite matrix (a non-positive pivot, a
/// massless link, gives a zero column).
fn cholesky<const K: usize>(a: &[[f64; K]; K]) -> [[f64; K]; K] {
    let mut l = [[0.0; K]; K];
    for j in 0..K {
        let mut diagonal = a[j][j];
        for k in 0..j {
            diagonal -= l[j][k] * l[j][k];
        }
        if diagonal.is_nan() || diagonal <= 0.0 {
            continue;
        }
        let pivot = diagonal.sqrt();
        l[j][j] = pivot;
        for i in j + 1..K {
            let mut sum = a[i][j];
            for k in 0..j {
                sum -= l[i][k] * l[j][k];
            }
            l[i][j] = sum / pivot;
        }
    }
    l
}

fn transpose<const K: usize>(a: &[[f64; K]; K]) -> [[f64; K]; K] {
    std::array::from_fn(|i| std::array::from_fn(|j| a[j][i]))
}

impl<const N: usize, const NQ: usize, const K: usize> ExactArm<N, NQ, K> {
    /// The tables of a design (params validated, params.modes == N), with the assumed-modes
    /// design's shape functions (`ModalArm<N>.shapes`, the study's `basis`): both formulations
    /// share one basis, one stiffness and one damping.
    pub fn new(params: &ArmParams) -> ExactArm<N, NQ, K> {
        let design = ModalArm::new(params);
        let shapes = design.shapes;
        Self::with_slopes(params, design, |link, j, s| shapes[link][j].slope(s))
    }

    /// The tables with shape slopes phi_ij'(s) (1/m) given by `slope(link, j, s)` (link 0 or 1,
    /// j < N). The design supplies K, D, frequencies and root stresses; for tests of the
    /// kinematics with other shapes.
    pub fn with_slopes(
        params: &ArmParams,
        design: ModalArm<N>,
        slope: impl Fn(usize, usize, f64) -> f64,
    ) -> ExactArm<N, NQ, K> {
        const { assert!(NQ == 2 + 2 * N && K >= 2) };
        let length = [params.length1, params.length2];
        let rule = [LinkRule::<K>::new(length[0]), LinkRule::<K>::new(length[1])];
        let mass_per_length = [
            params.density * params.width1 * params.thickness1,
            params.density * params.width2 * params.thickness2,
        ];
        let mut f = [[[0.0; K]; NQ]; 2];
        for (i, rule_i) in rule.iter().enumerate() {
            f[i][0] = [1.0; K];
            for j in 0..N {
                f[i][1 + j] = std::array::from_fn(|k| slope(i, j, rule_i.nodes[k]));
            }
        }
        let joint_slope: [f64; N] = std::array::from_fn(|j| slope(0, j, length[0]));
        let (c1, c2) = (&rule[0].cumulative, &rule[1].cumulative);
        let (w1, w2) = (&rule[0].weights, &rule[1].weights);
        // Mass beyond link 1 (all of it sees the joint position sum_k w1_k e_k).
        let beyond = mass_per_length[1] * length[1] + params.joint2_mass + params.payload_mass;
        let mut w11 = [[0.0; K]; K];
        let mut w22 = [[0.0; K]; K];
        for k in 0..K {
            for l in 0..K {
                w11[k][l] = beyond * w1[k] * w1[l];
                w22[k][l] = params.payload_mass * w2[k] * w2[l];
                for i in 0..K {
                    w11[k][l] += mass_per_length[0] * w1[i] * c1[i][k] * c1[i][l];
                    w22[k][l] += mass_per_length[1] * w2[i] * c2[i][k] * c2[i][l];
                }
            }
        }
        let joint_column: [f64; K] = std::array::from_fn(|l| {
            let mut column = params.payload_mass * w2[l];
            for i in 0..K {
                column += mass_per_length[1] * w2[i] * c2[i][l];
            }
            column
        });
        let link1_moment: [f64; K] = std::array::from_fn(|l| {
            let mut moment = beyond * w1[l];
            for i in 0..K {
                moment += mass_per_length[0] * w1[i] * c1[i][l];
            }
            moment
        });
        // Rotor angles: hub theta1; motor 2 psi2(0); payload psi2(L2).
        let mut root2 = SVector::<f64, NQ>::zeros();
        let mut tip2 = SVector::<f64, NQ>::zeros();
        for v in [&mut root2, &mut tip2] {
            v[0] = 1.0;
            v[1] = 1.0;
            for j in 0..N {
                v[2 + j] = joint_slope[j];
            }
        }
        for j in 0..N {
            root2[2 + N + j] = slope(1, j, 0.0);
            tip2[2 + N + j] = slope(1, j, length[1]);
        }
        let mut rotor = root2 * root2.transpose() * params.joint2_inertia
            + tip2 * tip2.transpose() * params.payload_inertia;
        rotor[(0, 0)] += params.hub1_inertia;
        let sum = |b: &[[f64; K]; K]| b.iter().flatten().sum::<f64>();
        let rigid = RigidInertia {
            s11: sum(&w11),
            s12: w1.iter().sum::<f64>() * joint_column.iter().sum::<f64>(),
            s22: sum(&w22),
            hub: params.hub1_inertia,
            outer: params.joint2_inertia + params.payload_inertia,
        };
        ExactArm {
            design,
            rule,
            f,
            joint_slope,
            factor_t: [transpose(&cholesky(&w11)), transpose(&cholesky(&w22))],
            joint_weight: *w1,
            joint_column,
            weight_moment: [link1_moment, joint_column],
            rotor,
            rigid,
        }
    }

    /// Relative node angles: link 1's psi1 - theta1 and link 2's psi2 - theta1 - theta2, rad.
    #[inline]
    fn relative_angles(&self, q: &SVector<f64, NQ>) -> [[f64; K]; 2] {
        let mut angle = [[0.0; K]; 2];
        let mut base = 0.0;
        for j in 0..N {
            base += self.joint_slope[j] * q[2 + j];
        }
        angle[1] = [base; K];
        for i in 0..2 {
            for j in 0..N {
                let qij = q[2 + i * N + j];
                let fj = &self.f[i][1 + j];
                for k in 0..K {
                    angle[i][k] += fj[k] * qij;
                }
            }
        }
        angle
    }

    /// The configuration of Q: unit tangents at every node and the deviation d.
    #[inline]
    pub fn configuration(&self, q: &SVector<f64, NQ>) -> Configuration<K> {
        let angle = self.relative_angles(q);
        let (sin2, cos2) = q[1].sin_cos();
        let mut cos = [[0.0; K]; 2];
        let mut sin = [[0.0; K]; 2];
        // d in each link's rigid frame: sum_k w_k (cos chi_k - 1, sin chi_k) (sum_k w_k = L).
        let mut local = [[0.0; 2]; 2];
        for i in 0..2 {
            let weights = &self.rule[i].weights;
            let cos_minus_one;
            (cos[i], sin[i], cos_minus_one) = unit_tangents(&angle[i]);
            for k in 0..K {
                local[i][0] += weights[k] * cos_minus_one[k];
                local[i][1] += weights[k] * sin[i][k];
            }
        }
        // Link 2's tangents turned by theta2 into link 1's root frame.
        for k in 0..K {
            let (c, s) = (cos[1][k], sin[1][k]);
            cos[1][k] = cos2 * c - sin2 * s;
            sin[1][k] = sin2 * c + cos2 * s;
        }
        let outer_deviation = rotate(cos2, sin2, local[1]);
        let (l1, l2) = (self.rule[0].length, self.rule[1].length);
        Configuration {
            cos,
            sin,
            deflection: [
                local[0][0] + outer_deviation[0],
                local[0][1] + outer_deviation[1],
            ],
            joint: [l1 + local[0][0], local[0][1]],
            outer: [
                l2 * cos2 + outer_deviation[0],
                l2 * sin2 + outer_deviation[1],
            ],
        }
    }

    /// The quadrature's resolution of a configuration: the larger of the two links' tangent-field
    /// tails ([`LinkRule::tail`]), dimensionless.
    #[inline]
    pub fn resolution(&self, cfg: &Configuration<K>) -> f64 {
        self.rule[0]
            .tail(&cfg.cos[0], &cfg.sin[0])
            .max(self.rule[1].tail(&cfg.cos[1], &cfg.sin[1]))
    }

    /// |d|^2 at a configuration, m^2.
    #[inline]
    pub fn deflection_squared(&self, cfg: &Configuration<K>) -> f64 {
        cfg.deflection[0] * cfg.deflection[0] + cfg.deflection[1] * cfg.deflection[1]
    }

    /// d at a configuration in link 1's root frame (turned by -theta1), m.
    #[inline]
    pub fn deflection_in_link1_frame(&self, cfg: &Configuration<K>) -> [f64; 2] {
        cfg.deflection
    }

    /// End-effector deviation d = r2(L2) - p_rigid(theta), inertial frame, m.
    pub fn deflection(&self, q: &SVector<f64, NQ>) -> [f64; 2] {
        let (s1, c1) = q[0].sin_cos();
        rotate(c1, s1, self.configuration(q).deflection)
    }

    /// End-effector position r2(L2), inertial frame, m (link 1's root at the origin).
    pub fn end_effector(&self, q: &SVector<f64, NQ>) -> [f64; 2] {
        self.end_effector_at(&self.configuration(q), q[0])
    }

    /// r2(L2) at a configuration whose link-1 angle is `theta1` (rad), inertial frame, m.
    #[inline]
    pub fn end_effector_at(&self, cfg: &Configuration<K>, theta1: f64) -> [f64; 2] {
        let (s1, c1) = theta1.sin_cos();
        rotate(
            c1,
            s1,
            [cfg.joint[0] + cfg.outer[0], cfg.joint[1] + cfg.outer[1]],
        )
    }

    /// dr2(L2)/dQ at a configuration whose link-1 angle is `theta1`, inertial frame (x row, y
    /// row): with r2(L2) = sum_l w_l e(psi_l) over both links' nodes, dr/du_a = sum_l w_l
    /// e_perp(psi_l) f_a(l) in the reduced coordinates, mapped back by E^T (u' = E^T Q', as h).
    #[inline]
    pub fn tip_jacobian(&self, cfg: &Configuration<K>, theta1: f64) -> [SVector<f64, NQ>; 2] {
        let mut jx = [0.0; NQ];
        let mut jy = [0.0; NQ];
        for i in 0..2 {
            let weights = &self.rule[i].weights;
            for alpha in 0..N + 1 {
                let f = &self.f[i][alpha];
                let (mut x, mut y) = (0.0, 0.0);
                for k in 0..K {
                    let a = weights[k] * f[k];
                    x -= a * cfg.sin[i][k];
                    y += a * cfg.cos[i][k];
                }
                jx[Self::slot(i, alpha)] += x;
                jy[Self::slot(i, alpha)] += y;
            }
        }
        let (bx, by) = (jx[1], jy[1]);
        jx[0] += bx;
        jy[0] += by;
        for j in 0..N {
            jx[2 + j] += self.joint_slope[j] * bx;
            jy[2 + j] += self.joint_slope[j] * by;
        }
        let (s1, c1) = theta1.sin_cos();
        [
            SVector::from_fn(|r, _| c1 * jx[r] - s1 * jy[r]),
            SVector::from_fn(|r, _| s1 * jx[r] + c1 * jy[r]),
        ]
    }

    /// Joint 2 position r1(L1), inertial frame, m.
    pub fn joint_position(&self, q: &SVector<f64, NQ>) -> [f64; 2] {
        let (s1, c1) = q[0].sin_cos();
        rotate(c1, s1, self.configuration(q).joint)
    }

    /// Coordinates u' = E^T Q' (link 2's root rate in slot 1).
    #[inline]
    fn reduced_rates(&self, qd: &SVector<f64, NQ>) -> [f64; NQ] {
        let mut u = [0.0; NQ];
        for r in 0..NQ {
            u[r] = qd[r];
        }
        let mut base = qd[0] + qd[1];
        for j in 0..N {
            base += self.joint_slope[j] * qd[2 + j];
        }
        u[1] = base;
        u
    }

    /// Slot of link i's reduced coordinate a in u.
    #[inline(always)]
    fn slot(i: usize, a: usize) -> usize {
        if a == 0 {
            i
        } else {
            2 + i * N + (a - 1)
        }
    }

    /// Mass matrix M(Q) and velocity forces h(Q, Q') at a configuration, one pass over the W
    /// blocks. kg-based (rows/columns theta1, theta2, q_1j, q_2j); h in N m and N.
    #[inline]
    pub fn mass_and_velocity_forces(
        &self,
        cfg: &Configuration<K>,
        qd: &SVector<f64, NQ>,
    ) -> (SMatrix<f64, NQ, NQ>, SVector<f64, NQ>) {
        let u = self.reduced_rates(qd);
        // Node angular rates squared.
        let mut rate2 = [[0.0; K]; 2];
        for i in 0..2 {
            let mut rate = [u[i]; K];
            for j in 0..N {
                let uj = u[Self::slot(i, 1 + j)];
                let fj = &self.f[i][1 + j];
                for k in 0..K {
                    rate[k] += fj[k] * uj;
                }
            }
            for k in 0..K {
                rate2[i][k] = rate[k] * rate[k];
            }
        }
        let mut x = SMatrix::<f64, NQ, NQ>::zeros();
        let mut y = [0.0; NQ];
        // Diagonal pairs: with W_ii = L L^T, a quadratic form (c o f_a)^T W (c o f_b) is
        // (L^T (c o f_a)) . (L^T (c o f_b)). Row n of V = L^T [c o f_0..f_N, c o rate^2] (and the
        // sin part) is accumulated in registers, then its products are added to X and y at once.
        for i in 0..2 {
            let (c, s) = (&cfg.cos[i], &cfg.sin[i]);
            let (f, upper, rate2) = (&self.f[i], &self.factor_t[i], &rate2[i]);
            // Columns 0..=N: c o f_alpha; column N + 1: c o rate^2 (NQ >= N + 2 wide).
            let mut xc = [[0.0; NQ]; K];
            let mut xs = [[0.0; NQ]; K];
            for j in 0..K {
                for alpha in 0..N + 1 {
                    xc[j][alpha] = c[j] * f[alpha][j];
                    xs[j][alpha] = s[j] * f[alpha][j];
                }
                xc[j][N + 1] = c[j] * rate2[j];
                xs[j][N + 1] = s[j] * rate2[j];
            }
            let mut gram = [[0.0; NQ]; NQ];
            let mut moment = [0.0; NQ];
            for n in 0..K {
                let mut vc = [0.0; NQ];
                let mut vs = [0.0; NQ];
                let row = &upper[n];
                for j in n..K {
                    let l = row[j];
                    for m in 0..N + 2 {
                        vc[m] += l * xc[j][m];
                        vs[m] += l * xs[j][m];
                    }
                }
                for alpha in 0..N + 1 {
                    for beta in alpha..N + 1 {
                        gram[alpha][beta] += vc[alpha] * vc[beta] + vs[alpha] * vs[beta];
                    }
                    // sum_kl f_alpha(k) W_kl sin(psi_k - psi_l) rate_l^2.
                    moment[alpha] += vs[alpha] * vc[N + 1] - vc[alpha] * vs[N + 1];
                }
            }
            for alpha in 0..N + 1 {
                let ra = Self::slot(i, alpha);
                for beta in alpha..N + 1 {
                    let rb = Self::slot(i, beta);
                    x[(ra, rb)] = gram[alpha][beta];
                    x[(rb, ra)] = gram[alpha][beta];
                }
                y[ra] += moment[alpha];
            }
        }
        // The rank-one pair (link 1, link 2): W_12 = w1 column^T separates every sum.
        let (w1, column) = (&self.joint_weight, &self.joint_column);
        let (c1, s1, c2, s2) = (&cfg.cos[0], &cfg.sin[0], &cfg.cos[1], &cfg.sin[1]);
        let mut a = [[0.0; 2]; NQ];
        let mut b = [[0.0; 2]; NQ];
        for alpha in 0..N + 1 {
            let (f1, f2) = (&self.f[0][alpha], &self.f[1][alpha]);
            for k in 0..K {
                let (p, q) = (w1[k] * f1[k], column[k] * f2[k]);
                a[alpha][0] += p * c1[k];
                a[alpha][1] += p * s1[k];
                b[alpha][0] += q * c2[k];
                b[alpha][1] += q * s2[k];
            }
        }
        let (mut d, mut e) = ([0.0; 2], [0.0; 2]);
        for k in 0..K {
            let (p, q) = (w1[k] * rate2[0][k], column[k] * rate2[1][k]);
            e[0] += p * c1[k];
            e[1] += p * s1[k];
            d[0] += q * c2[k];
            d[1] += q * s2[k];
        }
        for alpha in 0..N + 1 {
            let ra = Self::slot(0, alpha);
            for beta in 0..N + 1 {
                let rb = Self::slot(1, beta);
                let value = a[alpha][0] * b[beta][0] + a[alpha][1] * b[beta][1];
                x[(ra, rb)] = value;
                x[(rb, ra)] = value;
            }
            y[ra] += a[alpha][1] * d[0] - a[alpha][0] * d[1];
            y[Self::slot(1, alpha)] += b[alpha][1] * e[0] - b[alpha][0] * e[1];
        }
        // Back to Q: M = E X E^T, h = E y, E = I + c e_1^T.
        let mut c = [0.0; NQ];
        c[0] = 1.0;
        c[2..2 + N].copy_from_slice(&self.joint_slope);
        let mut m = self.rotor;
        let x11 = x[(1, 1)];
        for r in 0..NQ {
            for s in r..NQ {
                m[(r, s)] += x[(r, s)] + c[r] * x[(1, s)] + x[(r, 1)] * c[s] + c[r] * c[s] * x11;
                m[(s, r)] = m[(r, s)];
            }
        }
        let mut h = SVector::<f64, NQ>::zeros();
        for r in 0..NQ {
            h[r] = y[r] + c[r] * y[1];
        }
        (m, h)
    }

    /// The generalised weight dV/dQ at a configuration whose link-1 angle is `theta1` (rad),
    /// N m and N: with V = g sum_l gamma_l sin psi_l, dV/du_a = g sum_l gamma_l cos psi_l f_a(l)
    /// in the reduced coordinates, mapped back by E (as h). psi_l is the node's angle in the base
    /// frame; the configuration's tangents are in link 1's root frame, turned here by theta1.
    #[inline]
    pub fn gravity_forces(&self, cfg: &Configuration<K>, theta1: f64) -> SVector<f64, NQ> {
        let g = self.design.gravity;
        let (s1, c1) = theta1.sin_cos();
        let mut y = [0.0; NQ];
        for i in 0..2 {
            let (c, s) = (&cfg.cos[i], &cfg.sin[i]);
            let load: [f64; K] =
                std::array::from_fn(|k| g * self.weight_moment[i][k] * (c1 * c[k] - s1 * s[k]));
            for alpha in 0..N + 1 {
                let f = &self.f[i][alpha];
                y[Self::slot(i, alpha)] += (0..K).map(|k| load[k] * f[k]).sum::<f64>();
            }
        }
        let mut forces = SVector::<f64, NQ>::from(y);
        forces[0] += y[1];
        for j in 0..N {
            forces[2 + j] += self.joint_slope[j] * y[1];
        }
        forces
    }

    /// Potential energy of the weight, g sum_l gamma_l sin psi_l, J (zero at the hub's height).
    pub fn gravity_energy(&self, q: &SVector<f64, NQ>) -> f64 {
        let cfg = self.configuration(q);
        let (s1, c1) = q[0].sin_cos();
        let mut energy = 0.0;
        for i in 0..2 {
            for k in 0..K {
                energy += self.weight_moment[i][k] * (s1 * cfg.cos[i][k] + c1 * cfg.sin[i][k]);
            }
        }
        self.design.gravity * energy
    }

    /// Mass matrix M(Q).
    pub fn mass_matrix(&self, q: &SVector<f64, NQ>) -> SMatrix<f64, NQ, NQ> {
        self.mass_and_velocity_forces(&self.configuration(q), &SVector::zeros())
            .0
    }

    /// Velocity forces h(Q, Q'), N m and N.
    pub fn velocity_forces(&self, q: &SVector<f64, NQ>, qd: &SVector<f64, NQ>) -> SVector<f64, NQ> {
        self.mass_and_velocity_forces(&self.configuration(q), qd).1
    }

    /// Kinetic energy 1/2 Q'^T M(Q) Q', J.
    pub fn kinetic_energy(&self, q: &SVector<f64, NQ>, qd: &SVector<f64, NQ>) -> f64 {
        0.5 * qd.dot(&(self.mass_matrix(q) * qd))
    }

    /// Strain energy 1/2 sum_i EI_i int psi_i'^2 ds = 1/2 q^T K q, J (exact: psi' is linear in q).
    pub fn strain_energy(&self, q: &SVector<f64, NQ>) -> f64 {
        self.design.strain_energy(q)
    }

    /// Rigid-arm inverse dynamics (straight links) along a joint motion: the PD drive's
    /// feed-forward, N m. The straight arm's M_rr(theta2) and h_r from the W sums:
    /// M11 = s11 + s22 + 2 s12 cos th2 + rotors, M12 = s22 + s12 cos th2 + J_h2 + J_p,
    /// M22 = s22 + J_h2 + J_p; h1 = s12 sin th2 (w1^2 - w2^2), h2 = s12 sin th2 w1^2 with
    /// w1 = th1', w2 = th1' + th2' (the link angular rates).
    pub fn rigid_torque(&self, angle: [f64; 2], rate: [f64; 2], accel: [f64; 2]) -> [f64; 2] {
        let g = &self.rigid;
        let (s2, c2) = angle[1].sin_cos();
        let m22 = g.s22 + g.outer;
        let m12 = m22 + g.s12 * c2;
        let m11 = g.s11 + g.hub + m22 + 2.0 * g.s12 * c2;
        let w1 = rate[0] * rate[0];
        let w2 = (rate[0] + rate[1]) * (rate[0] + rate[1]);
        [
            m11 * accel[0] + m12 * accel[1] + g.s12 * s2 * (w1 - w2),
            m12 * accel[0] + m22 * accel[1] + g.s12 * s2 * w1,
        ]
    }

    /// Positions of every node (link 1 then link 2) and of the tip, inertial frame, m.
    pub fn node_positions(&self, q: &SVector<f64, NQ>) -> ([[[f64; 2]; K]; 2], [f64; 2]) {
        let cfg = self.configuration(q);
        let (s1, c1) = q[0].sin_cos();
        let mut out = [[[0.0; 2]; K]; 2];
        for i in 0..2 {
            let start = if i == 0 { [0.0; 2] } else { cfg.joint };
            let cumulative = &self.rule[i].cumulative;
            for (n, point) in out[i].iter_mut().enumerate() {
                let mut p = start;
                for k in 0..K {
                    p[0] += cumulative[n][k] * cfg.cos[i][k];
                    p[1] += cumulative[n][k] * cfg.sin[i][k];
                }
                *point = rotate(c1, s1, p);
            }
        }
        (out, self.end_effector(q))
    }
}
