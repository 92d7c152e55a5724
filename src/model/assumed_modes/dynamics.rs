//! Equations of motion M(Q) Q'' + h(Q, Q') + K Q + D Q' = [tau1, tau2, 0, ...].
//!
//! Derived from Lagrange in the form d/dt dT/dQ'_k - dT/dQ_k = int m (dp/dQ_k) . p'' dx: the point
//! Jacobians dp/dQ_k and accelerations p'' are written in each link's own frame, so M and h reduce
//! to the per-design modal integrals (see `integrals`) and a handful of state-dependent products.

use nalgebra::{DMatrix, DVector, SMatrix, SVector};

use super::super::basis::ShapeFunction;
use super::super::integrals::{ModalArm, MAX_COORDS};
use super::super::params::{ArmParams, ParamError};
use super::super::profile::JointMotion;

/// Rotates a planar vector by the angle with cosine `c` and sine `s`.
#[inline]
fn rotate(c: f64, s: f64, v: [f64; 2]) -> [f64; 2] {
    [c * v[0] - s * v[1], s * v[0] + c * v[1]]
}

#[inline]
fn dot2(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

/// Configuration quantities shared by M, h and the deflection (two sin/cos pairs per state).
pub struct Configuration<const N: usize> {
    q1: SVector<f64, N>,
    q2: SVector<f64, N>,
    /// Link-1 tip deflection v1(L1), m.
    tip_deflection1: f64,
    /// Link-2 tip deflection v2(L2), m.
    tip_deflection2: f64,
    /// theta2, rad (cosine, sine).
    cos_theta2: f64,
    sin_theta2: f64,
    /// Link-1 tip slope v1'(L1), rad (cosine, sine).
    cos_slope1: f64,
    sin_slope1: f64,
    /// Link-2 base angle relative to link 1: beta = theta2 + v1'(L1), rad (cosine, sine).
    cos_beta: f64,
    sin_beta: f64,
}

impl<const N: usize> ModalArm<N> {
    /// The configuration-dependent quantities of Q.
    #[inline]
    pub fn configuration<const NQ: usize>(&self, q: &SVector<f64, NQ>) -> Configuration<N> {
        const { assert!(NQ == 2 + 2 * N) };
        let q1: SVector<f64, N> = q.fixed_rows::<N>(2).into_owned();
        let q2: SVector<f64, N> = q.fixed_rows::<N>(2 + N).into_owned();
        let (sin_theta2, cos_theta2) = q[1].sin_cos();
        let (sin_slope1, cos_slope1) = self.tip_slope[0].dot(&q1).sin_cos();
        Configuration {
            tip_deflection1: self.tip_value[0].dot(&q1),
            tip_deflection2: self.tip_value[1].dot(&q2),
            q1,
            q2,
            cos_theta2,
            sin_theta2,
            cos_slope1,
            sin_slope1,
            cos_beta: cos_theta2 * cos_slope1 - sin_theta2 * sin_slope1,
            sin_beta: sin_theta2 * cos_slope1 + cos_theta2 * sin_slope1,
        }
    }

    /// |d|^2 = |p_ee - p_rigid|^2, m^2, from the configuration alone (rotation-invariant form:
    /// R(-theta1) d = [0, v1(L1)] + R(theta2) (R(v1'(L1)) [L2, v2(L2)] - [L2, 0])).
    #[inline]
    pub fn deflection_squared(&self, cfg: &Configuration<N>) -> f64 {
        let d = self.deflection_in_link1_frame(cfg);
        d[0] * d[0] + d[1] * d[1]
    }

    /// d in link 1's root frame (turned by -theta1), m.
    #[inline]
    pub fn deflection_in_link1_frame(&self, cfg: &Configuration<N>) -> [f64; 2] {
        let l2 = self.length[1];
        let tip = rotate(cfg.cos_slope1, cfg.sin_slope1, [l2, cfg.tip_deflection2]);
        let rel = rotate(cfg.cos_theta2, cfg.sin_theta2, [tip[0] - l2, tip[1]]);
        [rel[0], cfg.tip_deflection1 + rel[1]]
    }

    /// Link 2's tip relative to joint 2 in link 1's frame, R(beta) [L2, v2(L2)], m.
    #[inline]
    fn outer(&self, cfg: &Configuration<N>) -> [f64; 2] {
        rotate(
            cfg.cos_beta,
            cfg.sin_beta,
            [self.length[1], cfg.tip_deflection2],
        )
    }

    /// End-effector position p_ee = R(theta1) ([L1, v1(L1)] + R(beta) [L2, v2(L2)]) at a
    /// configuration whose link-1 angle is `theta1` (rad), inertial frame, m.
    #[inline]
    pub fn end_effector_at(&self, cfg: &Configuration<N>, theta1: f64) -> [f64; 2] {
        let outer = self.outer(cfg);
        let (s1, c1) = theta1.sin_cos();
        rotate(
            c1,
            s1,
            [self.length[0] + outer[0], cfg.tip_deflection1 + outer[1]],
        )
    }

    /// dp_ee/dQ of [`Self::end_effector_at`], inertial frame (x row, y row): in link 1's frame
    /// theta1 turns the whole tip, theta2 the outer part, q_1j lifts joint 2 by phi_1j(L1) and
    /// turns the outer part by phi_1j'(L1), q_2j lifts the tip by phi_2j(L2) across link 2.
    #[inline]
    pub fn tip_jacobian<const NQ: usize>(
        &self,
        cfg: &Configuration<N>,
        theta1: f64,
    ) -> [SVector<f64, NQ>; 2] {
        const { assert!(NQ == 2 + 2 * N) };
        let outer = self.outer(cfg);
        let perp_outer = [-outer[1], outer[0]];
        let mut columns = [[0.0; 2]; NQ];
        columns[0] = [-(cfg.tip_deflection1 + outer[1]), self.length[0] + outer[0]];
        columns[1] = perp_outer;
        for j in 0..N {
            let slope = self.tip_slope[0][j];
            columns[2 + j] = [
                slope * perp_outer[0],
                self.tip_value[0][j] + slope * perp_outer[1],
            ];
            let lift = self.tip_value[1][j];
            columns[2 + N + j] = [-lift * cfg.sin_beta, lift * cfg.cos_beta];
        }
        let (s1, c1) = theta1.sin_cos();
        [
            SVector::from_fn(|r, _| c1 * columns[r][0] - s1 * columns[r][1]),
            SVector::from_fn(|r, _| s1 * columns[r][0] + c1 * columns[r][1]),
        ]
    }

    /// Mass matrix M(Q), kg-based (rows/columns: theta1, theta2, q_1j, q_2j).
    pub fn mass_matrix<const NQ: usize>(&self, q: &SVector<f64, NQ>) -> SMatrix<f64, NQ, NQ> {
        self.mass_matrix_at(&self.configuration(q))
    }

    /// Mass matrix at a precomputed configuration: the per-design constant part plus the terms
    /// that depend on Q. Link 2's kinetic energy is 1/2 int m |E Q' + (c.Q') [-v2, x] +
    /// [0, v2']|^2 (link-2 frame), with the joint-2 velocity sum_k E_k Q'_k, E_k = R(-beta) e_k,
    /// e_theta1 = [-v1(L1), L1], e_q1j = [0, phi_1j(L1)]; c the base-rate coefficients.
    #[inline]
    pub fn mass_matrix_at<const NQ: usize>(&self, cfg: &Configuration<N>) -> SMatrix<f64, NQ, NQ> {
        const { assert!(NQ == 2 + 2 * N) };
        let [link1, link2] = &self.link;
        let c = &self.base_rate;
        let moving = 2 + N;
        let mut m = SMatrix::<f64, NQ, NQ>::from_fn(|r, k| self.mass_constant[r][k]);
        let v1 = cfg.tip_deflection1;
        let tip1 = &self.tip_value[0];
        m[(0, 0)] += cfg.q1.dot(&(link1.phi_phi_mass * cfg.q1)) + link2.mass * v1 * v1;
        // int m [-v2, x] dx of link 2, rotated to link 1's frame: g1 = R(beta) g.
        let g1 = rotate(
            cfg.cos_beta,
            cfg.sin_beta,
            [-link2.phi_mass.dot(&cfg.q2), link2.first_moment],
        );
        let rotation_inertia = cfg.q2.dot(&(link2.phi_phi_mass * cfg.q2));
        // e_k . g1 and the frame-2 y component of E_k.
        let mut e_dot_g = [0.0; MAX_COORDS];
        let mut e_y2 = [0.0; MAX_COORDS];
        e_dot_g[0] = -v1 * g1[0] + self.length[0] * g1[1];
        e_y2[0] = cfg.sin_beta * v1 + cfg.cos_beta * self.length[0];
        for j in 0..N {
            e_dot_g[2 + j] = tip1[j] * g1[1];
            e_y2[2 + j] = cfg.cos_beta * tip1[j];
        }
        for k in 0..moving {
            for l in k..moving {
                m[(k, l)] += c[l] * e_dot_g[k] + c[k] * e_dot_g[l] + c[k] * c[l] * rotation_inertia;
            }
            for j in 0..N {
                m[(k, moving + j)] += link2.phi_mass[j] * e_y2[k];
            }
        }
        for k in 0..NQ {
            for l in 0..k {
                m[(k, l)] = m[(l, k)];
            }
        }
        m
    }

    /// Velocity (Coriolis and centrifugal) forces h(Q, Q'), N m and N.
    pub fn velocity_forces<const NQ: usize>(
        &self,
        q: &SVector<f64, NQ>,
        qd: &SVector<f64, NQ>,
    ) -> SVector<f64, NQ> {
        self.velocity_forces_at(&self.configuration(q), qd)
    }

    /// Velocity forces at a precomputed configuration.
    #[inline]
    pub fn velocity_forces_at<const NQ: usize>(
        &self,
        cfg: &Configuration<N>,
        qd: &SVector<f64, NQ>,
    ) -> SVector<f64, NQ> {
        const { assert!(NQ == 2 + 2 * N) };
        let [link1, link2] = &self.link;
        let qd1: SVector<f64, N> = qd.fixed_rows::<N>(2).into_owned();
        let qd2: SVector<f64, N> = qd.fixed_rows::<N>(2 + N).into_owned();
        let theta1_rate = qd[0];
        let base_rate = qd[0] + qd[1] + self.tip_slope[0].dot(&qd1);
        let tip_rate1 = self.tip_value[0].dot(&qd1);
        let phi_q1 = link1.phi_phi_mass * cfg.q1;
        let phi_q2 = link2.phi_phi_mass * cfg.q2;
        let nu_q2 = link2.phi_mass.dot(&cfg.q2);
        let nu_qd2 = link2.phi_mass.dot(&qd2);

        // Velocity part of the joint-2 acceleration, frame 1 and frame 2.
        let joint_accel1 = [
            -2.0 * theta1_rate * tip_rate1 - theta1_rate * theta1_rate * self.length[0],
            -theta1_rate * theta1_rate * cfg.tip_deflection1,
        ];
        let joint_accel2 = rotate(cfg.cos_beta, -cfg.sin_beta, joint_accel1);
        // int m (relative acceleration) dx over link 2, velocity part, frame 2.
        let relative_force2 = [
            -2.0 * base_rate * nu_qd2 - base_rate * base_rate * link2.first_moment,
            -base_rate * base_rate * nu_q2,
        ];
        let relative_force1 = rotate(cfg.cos_beta, cfg.sin_beta, relative_force2);
        let force1 = [
            link2.mass * joint_accel1[0] + relative_force1[0],
            link2.mass * joint_accel1[1] + relative_force1[1],
        ];
        // Moment about joint 2 of link 2's inertia forces, velocity part.
        let moment = -nu_q2 * joint_accel2[0]
            + link2.first_moment * joint_accel2[1]
            + 2.0 * base_rate * cfg.q2.dot(&(link2.phi_phi_mass * qd2));

        let mut h = SVector::<f64, NQ>::zeros();
        h[0] = 2.0 * theta1_rate * cfg.q1.dot(&(link1.phi_phi_mass * qd1))
            + dot2([-cfg.tip_deflection1, self.length[0]], force1)
            + moment;
        h[1] = moment;
        for j in 0..N {
            h[2 + j] = -theta1_rate * theta1_rate * phi_q1[j]
                + self.tip_value[0][j] * force1[1]
                + self.tip_slope[0][j] * moment;
            h[2 + N + j] = link2.phi_mass[j] * joint_accel2[1] - base_rate * base_rate * phi_q2[j];
        }
        h
    }

    /// Rigid-arm inverse dynamics along a joint motion (straight links, Q' = 0 in the elastic
    /// rows): M_rr theta'' + h_r, N m; the PD drive's feed-forward.
    pub fn rigid_torque<const NQ: usize>(&self, reference: &JointMotion) -> [f64; 2] {
        let mut q_ref = SVector::<f64, NQ>::zeros();
        let mut qd_ref = SVector::<f64, NQ>::zeros();
        for r in 0..2 {
            q_ref[r] = reference.angle[r];
            qd_ref[r] = reference.rate[r];
        }
        let m = self.mass_matrix(&q_ref);
        let h = self.velocity_forces(&q_ref, &qd_ref);
        std::array::from_fn(|r| {
            m[(r, 0)] * reference.accel[0] + m[(r, 1)] * reference.accel[1] + h[r]
        })
    }

    /// Strain energy 1/2 sum_i q_i^T K_i q_i, J.
    pub fn strain_energy<const NQ: usize>(&self, q: &SVector<f64, NQ>) -> f64 {
        let cfg = self.configuration(q);
        0.5 * (cfg.q1.dot(&(self.stiffness[0] * cfg.q1))
            + cfg.q2.dot(&(self.stiffness[1] * cfg.q2)))
    }

    /// Elastic restoring and damping forces K Q + D Q' (zero in the joint rows).
    pub fn elastic_forces<const NQ: usize>(
        &self,
        q: &SVector<f64, NQ>,
        qd: &SVector<f64, NQ>,
    ) -> SVector<f64, NQ> {
        let mut f = SVector::<f64, NQ>::zeros();
        for i in 0..2 {
            let offset = 2 + i * N;
            let qi: SVector<f64, N> = q.fixed_rows::<N>(offset).into_owned();
            let qdi: SVector<f64, N> = qd.fixed_rows::<N>(offset).into_owned();
            let stiff = self.stiffness[i] * qi;
            let damp = self.damping[i] * qdi;
            for j in 0..N {
                f[offset + j] = stiff[j] + damp[j];
            }
        }
        f
    }

    /// Damping power Q'^T D Q', W.
    pub fn damping_power<const NQ: usize>(&self, qd: &SVector<f64, NQ>) -> f64 {
        (0..2)
            .map(|i| {
                let qdi: SVector<f64, N> = qd.fixed_rows::<N>(2 + i * N).into_owned();
                qdi.dot(&(self.damping[i] * qdi))
            })
            .sum()
    }

    /// End-effector position p2(L2), m.
    pub fn end_effector<const NQ: usize>(&self, q: &SVector<f64, NQ>) -> [f64; 2] {
        self.end_effector_at(&self.configuration(q), q[0])
    }

    /// End-effector deviation d = p_ee - p_rigid(theta), m (inertial frame).
    pub fn deflection<const NQ: usize>(&self, q: &SVector<f64, NQ>) -> [f64; 2] {
        let d = self.deflection_in_link1_frame(&self.configuration(q));
        let (s1, c1) = q[0].sin_cos();
        rotate(c1, s1, d)
    }
}

/// Runs `$body` with const generics bound for `$modes` modes per link: `$n` = modes, `$nq` = 2 + 2n
/// coordinates, `$nf` = 2n elastic coordinates, `$sp` = 4n + 1 prescribed-drive states,
/// `$sf` = 4n + 6 full-dynamics states.
macro_rules! with_modes {
    ($modes:expr, |$n:ident, $nq:ident, $nf:ident, $sp:ident, $sf:ident| $body:expr) => {
        match $modes {
            1 => {
                const $n: usize = 1;
                const $nq: usize = 4;
                const $nf: usize = 2;
                const $sp: usize = 5;
                const $sf: usize = 10;
                $body
            }
            2 => {
                const $n: usize = 2;
                const $nq: usize = 6;
                const $nf: usize = 4;
                const $sp: usize = 9;
                const $sf: usize = 14;
                $body
            }
            3 => {
                const $n: usize = 3;
                const $nq: usize = 8;
                const $nf: usize = 6;
                const $sp: usize = 13;
                const $sf: usize = 18;
                $body
            }
            4 => {
                const $n: usize = 4;
                const $nq: usize = 10;
                const $nf: usize = 8;
                const $sp: usize = 17;
                const $sf: usize = 22;
                $body
            }
            5 => {
                const $n: usize = 5;
                const $nq: usize = 12;
                const $nf: usize = 10;
                const $sp: usize = 21;
                const $sf: usize = 26;
                $body
            }
            _ => {
                const $n: usize = 6;
                const $nq: usize = 14;
                const $nf: usize = 12;
                const $sp: usize = 25;
                const $sf: usize = 30;
                $body
            }
        }
    };
}
pub(crate) use with_modes;

#[derive(Clone, Debug)]
enum AnyModalArm {
    M1(Box<ModalArm<1>>),
    M2(Box<ModalArm<2>>),
    M3(Box<ModalArm<3>>),
    M4(Box<ModalArm<4>>),
    M5(Box<ModalArm<5>>),
    M6(Box<ModalArm<6>>),
}

/// Runtime-sized view of the equations of motion, for tests against independent references.
/// Allocates (DMatrix/DVector); the simulation's hot path uses the fixed-size `ModalArm<N>`.
#[derive(Clone, Debug)]
pub struct ArmDynamics {
    design: AnyModalArm,
    modes: usize,
}

macro_rules! dispatch {
    ($self:expr, |$d:ident, $nq:ident| $body:expr) => {
        match &$self.design {
            AnyModalArm::M1($d) => {
                const $nq: usize = 4;
                $body
            }
            AnyModalArm::M2($d) => {
                const $nq: usize = 6;
                $body
            }
            AnyModalArm::M3($d) => {
                const $nq: usize = 8;
                $body
            }
            AnyModalArm::M4($d) => {
                const $nq: usize = 10;
                $body
            }
            AnyModalArm::M5($d) => {
                const $nq: usize = 12;
                $body
            }
            AnyModalArm::M6($d) => {
                const $nq: usize = 14;
                $body
            }
        }
    };
}

fn fixed<const NQ: usize>(v: &[f64]) -> SVector<f64, NQ> {
    assert_eq!(v.len(), NQ, "state length must be n_coords() = {NQ}");
    SVector::<f64, NQ>::from_column_slice(v)
}

impl ArmDynamics {
    pub fn new(params: &ArmParams) -> Result<ArmDynamics, ParamError> {
        params.validate()?;
        let design = match params.modes {
            1 => AnyModalArm::M1(Box::new(ModalArm::new(params))),
            2 => AnyModalArm::M2(Box::new(ModalArm::new(params))),
            3 => AnyModalArm::M3(Box::new(ModalArm::new(params))),
            4 => AnyModalArm::M4(Box::new(ModalArm::new(params))),
            5 => AnyModalArm::M5(Box::new(ModalArm::new(params))),
            _ => AnyModalArm::M6(Box::new(ModalArm::new(params))),
        };
        Ok(ArmDynamics {
            design,
            modes: params.modes,
        })
    }

    /// Number of generalised coordinates, 2 + 2 * modes.
    pub fn n_coords(&self) -> usize {
        2 + 2 * self.modes
    }

    /// Mass matrix M(Q).
    pub fn mass_matrix(&self, q: &[f64]) -> DMatrix<f64> {
        dispatch!(self, |d, NQ| {
            let m = d.mass_matrix(&fixed::<NQ>(q));
            DMatrix::from_column_slice(NQ, NQ, m.as_slice())
        })
    }

    /// Coriolis and centrifugal forces h(Q, Q').
    pub fn velocity_forces(&self, q: &[f64], qd: &[f64]) -> DVector<f64> {
        dispatch!(self, |d, NQ| {
            let h = d.velocity_forces(&fixed::<NQ>(q), &fixed::<NQ>(qd));
            DVector::from_column_slice(h.as_slice())
        })
    }

    /// Stiffness matrix K (block-diagonal over the links, zero joint rows), N/m.
    pub fn stiffness_matrix(&self) -> DMatrix<f64> {
        let n = self.modes;
        dispatch!(self, |d, NQ| {
            let mut k = DMatrix::zeros(NQ, NQ);
            for i in 0..2 {
                for a in 0..n {
                    for b in 0..n {
                        k[(2 + i * n + a, 2 + i * n + b)] = d.stiffness[i][(a, b)];
                    }
                }
            }
            k
        })
    }

    /// Damping matrix D (block-diagonal over the links, zero joint rows), N s/m.
    pub fn damping_matrix(&self) -> DMatrix<f64> {
        let n = self.modes;
        dispatch!(self, |d, NQ| {
            let mut c = DMatrix::zeros(NQ, NQ);
            for i in 0..2 {
                for a in 0..n {
                    for b in 0..n {
                        c[(2 + i * n + a, 2 + i * n + b)] = d.damping[i][(a, b)];
                    }
                }
            }
            c
        })
    }

    /// Kinetic energy 1/2 Q'^T M(Q) Q', J.
    pub fn kinetic_energy(&self, q: &[f64], qd: &[f64]) -> f64 {
        dispatch!(self, |d, NQ| {
            let v = fixed::<NQ>(qd);
            0.5 * v.dot(&(d.mass_matrix(&fixed::<NQ>(q)) * v))
        })
    }

    /// Strain energy 1/2 Q^T K Q, J.
    pub fn strain_energy(&self, q: &[f64]) -> f64 {
        dispatch!(self, |d, NQ| d.strain_energy(&fixed::<NQ>(q)))
    }

    /// Potential energy of the weight, J ([`super::gravity`]; zero at gravity 0).
    pub fn gravity_energy(&self, q: &[f64]) -> f64 {
        dispatch!(self, |d, NQ| d.gravity_energy(&fixed::<NQ>(q)))
    }

    /// End-effector position p2(L2), m.
    pub fn end_effector(&self, q: &[f64]) -> [f64; 2] {
        dispatch!(self, |d, NQ| d.end_effector(&fixed::<NQ>(q)))
    }

    /// Roots b_j of link 1's shape functions (with clamped-free modes, those of
    /// 1 + cos b cosh b = 0, the same on both links).
    pub fn betas(&self) -> Vec<f64> {
        self.shapes(0).iter().map(ShapeFunction::root).collect()
    }

    /// The shape functions of link `link` (0 or 1).
    pub fn shapes(&self, link: usize) -> Vec<ShapeFunction> {
        dispatch!(self, |d, NQ| {
            let _ = NQ;
            d.shapes[link].to_vec()
        })
    }

    /// The clamped natural frequencies of link `link` (0 or 1) in its basis, rad/s (clamped-free
    /// modes: the exact w_ij = (b_j/L_i)^2 sqrt(EI_i/m_i); see `ModalArm::frequency`).
    pub fn cantilever_frequencies(&self, link: usize) -> Vec<f64> {
        dispatch!(self, |d, NQ| {
            let _ = NQ;
            d.frequency[link].as_slice().to_vec()
        })
    }
}
