//! The links' weight in the assumed-modes kinematics ([`super::super::gravity`] states the model).
//!
//! With the linear kinematics p1(x) = R(theta1) [x, v1(x)] and p2(x) = p1(L1) + R(a2) [x, v2(x)],
//! a2 = theta1 + theta2 + v1'(L1), and in the weight's potential also the foreshortening the
//! linear kinematics drop (a point of link i at x sits u_i(x) = 1/2 int_0^x v_i'^2 ds nearer its
//! root along the link, and everything beyond link 1 moves with its tip), the potential to the
//! second order in q is
//! ```text
//! V / g = s1 F1 + c1 P1.q1 + M2 (L1 s1 + c1 T1.q1) + sin a2 F2 + cos a2 P2.q2
//!         - (s1 q1.G1 q1 + sin a2 q2.G2 q2) / 2
//! ```
//! with F_i = int m x dx, P_ij = int m phi_ij dx (lumped masses included: motor 2 at link 1's
//! tip, the payload at link 2's), M2 the mass of link 2 and the payload, T1 = phi_1(L1),
//! (s1, c1) = (sin, cos) theta1, and G_i = int phi_i' phi_i'^T A_i ds (`axial_weight`, A_i the
//! mass beyond s). The G terms are the geometric stiffness of a link's weight along it: a link
//! standing up is softened (Greenhill's column buckles at its load), a hanging one stiffened,
//! a level one untouched. Its gradient is the generalised weight dV/dQ.

use nalgebra::SVector;

use super::super::integrals::ModalArm;

impl<const N: usize> ModalArm<N> {
    /// The pieces of V/g: (c1, s1), a2's (cos, sin), F-terms and the q-dot products.
    #[inline]
    fn weight_terms<const NQ: usize>(&self, q: &SVector<f64, NQ>) -> WeightTerms<N> {
        let q1 = q.fixed_rows::<N>(2);
        let q2 = q.fixed_rows::<N>(2 + N);
        let [link1, link2] = &self.link;
        let (s1, c1) = q[0].sin_cos();
        let (sa, ca) = (q[0] + q[1] + self.tip_slope[0].dot(&q1)).sin_cos();
        let axial_load = [self.axial_weight[0] * q1, self.axial_weight[1] * q2];
        WeightTerms {
            s1,
            c1,
            sa,
            ca,
            phi1: link1.phi_mass.dot(&q1),
            tip1: self.tip_value[0].dot(&q1),
            phi2: link2.phi_mass.dot(&q2),
            axial1: q1.dot(&axial_load[0]),
            axial2: q2.dot(&axial_load[1]),
            axial_load,
        }
    }

    /// Potential energy of the weight, V = g sum m y (J; zero at y = 0, the hub's height).
    pub fn gravity_energy<const NQ: usize>(&self, q: &SVector<f64, NQ>) -> f64 {
        let w = self.weight_terms(q);
        let [link1, link2] = &self.link;
        self.gravity
            * (w.s1 * link1.first_moment
                + w.c1 * w.phi1
                + link2.mass * (self.length[0] * w.s1 + w.c1 * w.tip1)
                + w.sa * link2.first_moment
                + w.ca * w.phi2
                - 0.5 * (w.s1 * w.axial1 + w.sa * w.axial2))
    }

    /// The generalised weight dV/dQ, N m in the joint rows and N in the elastic rows (on the
    /// left of M Q'' + h + K Q + D Q' + dV/dQ = tau).
    pub fn gravity_forces<const NQ: usize>(&self, q: &SVector<f64, NQ>) -> SVector<f64, NQ> {
        let w = self.weight_terms(q);
        let g = self.gravity;
        let [link1, link2] = &self.link;
        let m2 = link2.mass;
        // d/da2 of the link-2 terms: every coordinate that turns link 2 gets it.
        let outer = w.ca * link2.first_moment - w.sa * w.phi2 - 0.5 * w.ca * w.axial2;
        let [g1q1, g2q2] = &w.axial_load;
        let mut f = SVector::<f64, NQ>::zeros();
        f[0] = g
            * (w.c1 * link1.first_moment - w.s1 * w.phi1
                + m2 * (self.length[0] * w.c1 - w.s1 * w.tip1)
                - 0.5 * w.c1 * w.axial1
                + outer);
        f[1] = g * outer;
        for j in 0..N {
            f[2 + j] = g
                * (w.c1 * (link1.phi_mass[j] + m2 * self.tip_value[0][j])
                    + self.tip_slope[0][j] * outer
                    - w.s1 * g1q1[j]);
            f[2 + N + j] = g * (w.ca * link2.phi_mass[j] - w.sa * g2q2[j]);
        }
        f
    }
}

struct WeightTerms<const N: usize> {
    s1: f64,
    c1: f64,
    sa: f64,
    ca: f64,
    phi1: f64,
    tip1: f64,
    phi2: f64,
    /// q_i.G_i q_i, the links' foreshortening moments (kg m).
    axial1: f64,
    axial2: f64,
    /// G_i q_i (kg).
    axial_load: [SVector<f64, N>; 2],
}
