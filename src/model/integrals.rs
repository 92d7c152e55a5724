//! Modal integrals, computed once per design (they do not change in time).
//!
//! Lumped masses are folded into the link integrals exactly: motor-2 mass m_h2 sits at link 1's
//! x = L1 and the payload m_p at link 2's x = L2, so every integral of m(x) f(x) dx gains m f(L).

use nalgebra::{SMatrix, SVector};

use super::basis::{shape_functions, ShapeFunction};
use super::modes::MAX_MODES;
use super::params::{ArmParams, Basis, DampingModel};
use super::quadrature::nodes_on;

/// Inertia integrals of one link (lumped masses included, see the module docs); kg-based.
#[derive(Clone, Copy, Debug)]
pub struct LinkInertia<const N: usize> {
    /// int m dx, kg.
    pub mass: f64,
    /// int m x dx, kg m.
    pub first_moment: f64,
    /// int m x^2 dx, kg m^2.
    pub second_moment: f64,
    /// int m phi_j dx, kg.
    pub phi_mass: SVector<f64, N>,
    /// int m x phi_j dx, kg m.
    pub x_phi_mass: SVector<f64, N>,
    /// int m phi_j phi_k dx, kg.
    pub phi_phi_mass: SMatrix<f64, N, N>,
}

/// A modal arm: everything per design that the equations of motion need, for N shape
/// functions per link (the links' lengths, rigidities, shapes and their mass integrals).
#[derive(Clone, Debug)]
pub struct ModalArm<const N: usize> {
    pub length: [f64; 2],
    /// Each link's shape functions phi_ij (see [`super::basis`]).
    pub shapes: [[ShapeFunction; N]; 2],
    /// Link inertia integrals; link 0 includes m_h2 at its tip, link 1 the payload mass.
    pub link: [LinkInertia<N>; 2],
    /// phi_ij(L_i), dimensionless.
    pub tip_value: [SVector<f64, N>; 2],
    /// phi_ij'(L_i), 1/m.
    pub tip_slope: [SVector<f64, N>; 2],
    pub hub1_inertia: f64,
    pub joint2_inertia: f64,
    pub payload_inertia: f64,
    /// Gravitational acceleration along -y of the base frame, m/s^2 (0: a horizontal plane;
    /// [`super::gravity`]).
    pub gravity: f64,
    /// The wall the end effector can touch ([`super::contact`]), None without one.
    pub wall: Option<super::contact::Wall>,
    /// Section modulus of each link, Z_i = W_i T_i^2 / 6, m^3 (root stress = root moment / Z).
    pub section_modulus: [f64; 2],
    /// EI_i int phi_j'' phi_k'' dx, N/m.
    pub stiffness: [SMatrix<f64, N, N>; 2],
    /// int phi_j'(s) phi_k'(s) A_i(s) ds, kg/m: A_i(s) the mass beyond s along link i (its own,
    /// its tip body, and for link 1 all of link 2 with the payload). Times g sin(link angle) it is
    /// the softening of the link's weight along it, the geometric stiffness of the assumed-modes
    /// foreshortening ([`super::assumed_modes::gravity`]).
    pub axial_weight: [SMatrix<f64, N, N>; 2],
    /// Damping matrix D_i of each link's coordinates, N s/m: `modal` (every clamped mode of the
    /// bare link in its basis gets zeta) or `stiffness_proportional` (see the model docs).
    pub damping: [SMatrix<f64, N, N>; 2],
    /// The link's own clamped natural frequencies in its basis (the bare link, lumped masses
    /// excluded), ascending, rad/s: for clamped-free modes the exact w_ij = (b_j/L_i)^2
    /// sqrt(EI_i/m_i); otherwise the Ritz values sqrt(eig(K_i, M_i)), M_i = m_i int phi phi dx.
    pub frequency: [SVector<f64, N>; 2],
    /// Coefficients c_k of Q'_k in link 2's base rate a2' = theta1' + theta2' + v1'(L1)'.
    pub base_rate: [f64; MAX_COORDS],
    /// The configuration-independent part of M (see `dynamics`), upper-left (2+2N)^2 used.
    pub mass_constant: [[f64; MAX_COORDS]; MAX_COORDS],
}

/// One link's damping matrix (N s/m) and clamped frequencies (rad/s, ascending), from its shapes,
/// int phi phi dx (`phi_phi`, m), mass per length m (kg/m), stiffness K (N/m) and EI/m (m^4/s^2).
///
/// Modal: every clamped mode of the bare link in its basis, the generalised eigenproblem
/// (K, M) with M = m int phi phi dx, gets the ratio zeta: D = M Phi diag(2 zeta w_k) Phi^T M, Phi
/// M-orthonormal (computed as L V diag V^T L^T from M = L L^T, L^-1 K L^-T = V diag(w^2) V^T).
/// Clamped-free modes are M-orthogonal, so there D = diag(2 zeta w_j m int phi_j^2) with the
/// exact w_j, evaluated as such (bit for bit the earlier model).
/// Stiffness-proportional: D = (2 zeta / w_1) K, w_1 = (1.8751040687119611/L)^2 sqrt(EI/m) the
/// bare link's clamped-free first frequency, in either basis (Exudyn's definition).
fn link_damping<const N: usize>(
    params: &ArmParams,
    shapes: &[ShapeFunction; N],
    phi_phi: &SMatrix<f64, N, N>,
    mass_per_length: f64,
    stiffness: &SMatrix<f64, N, N>,
    ei_per_m: f64,
) -> (SMatrix<f64, N, N>, SVector<f64, N>) {
    let length = shapes[0].length();
    let mut frequency = SVector::<f64, N>::zeros();
    let mut modal = SMatrix::<f64, N, N>::zeros();
    if params.basis == Basis::ClampedFree {
        for j in 0..N {
            let w = (shapes[j].root() / length).powi(2) * ei_per_m.sqrt();
            frequency[j] = w;
            modal[(j, j)] = 2.0 * params.zeta * w * mass_per_length * phi_phi[(j, j)];
        }
    } else {
        let mass = phi_phi * mass_per_length;
        let l = mass
            .cholesky()
            .expect("a link's mass matrix in its basis is positive definite")
            .l();
        let l_inv = l
            .try_inverse()
            .expect("a Cholesky factor with a positive diagonal is invertible");
        let reduced = l_inv * stiffness * l_inv.transpose();
        let (eigenvalues, eigenvectors) = symmetric_eigen(0.5 * (reduced + reduced.transpose()));
        let mut order: [usize; N] = std::array::from_fn(|j| j);
        order.sort_by(|&a, &b| eigenvalues[a].total_cmp(&eigenvalues[b]));
        let mut scaled = SMatrix::<f64, N, N>::zeros();
        for (rank, &k) in order.iter().enumerate() {
            let w = eigenvalues[k].max(0.0).sqrt();
            frequency[rank] = w;
            let column = l * eigenvectors.column(k);
            scaled += column * column.transpose() * (2.0 * params.zeta * w);
        }
        modal = scaled;
    }
    let damping = match params.damping_model {
        DampingModel::Modal => modal,
        DampingModel::StiffnessProportional => {
            let first = (1.8751040687119611 / length).powi(2) * ei_per_m.sqrt();
            stiffness * (2.0 * params.zeta / first)
        }
    };
    (damping, frequency)
}

/// Eigenvalues and orthonormal eigenvectors (columns) of a symmetric matrix by cyclic Jacobi
/// rotations, on the stack (nalgebra's `SymmetricEigen` needs a concrete size); sweeps until the
/// off-diagonal part is below 1e-15 of the matrix's norm.
#[allow(clippy::needless_range_loop)] // index form mirrors the rotation formulas
pub fn symmetric_eigen<const N: usize>(
    mut a: SMatrix<f64, N, N>,
) -> (SVector<f64, N>, SMatrix<f64, N, N>) {
    let mut v = SMatrix::<f64, N, N>::identity();
    let scale = a.norm();
    for _ in 0..100 {
        let mut off = 0.0;
        for p in 0..N {
            for q in p + 1..N {
                off += a[(p, q)] * a[(p, q)];
            }
        }
        if off.sqrt() <= 1e-15 * scale {
            break;
        }
        for p in 0..N {
            for q in p + 1..N {
                if a[(p, q)] == 0.0 {
                    continue;
                }
                let theta = (a[(q, q)] - a[(p, p)]) / (2.0 * a[(p, q)]);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let t = if theta == 0.0 { 1.0 } else { t };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for k in 0..N {
                    let (akp, akq) = (a[(k, p)], a[(k, q)]);
                    a[(k, p)] = c * akp - s * akq;
                    a[(k, q)] = s * akp + c * akq;
                }
                for k in 0..N {
                    let (apk, aqk) = (a[(p, k)], a[(q, k)]);
                    a[(p, k)] = c * apk - s * aqk;
                    a[(q, k)] = s * apk + c * aqk;
                }
                for k in 0..N {
                    let (vkp, vkq) = (v[(k, p)], v[(k, q)]);
                    v[(k, p)] = c * vkp - s * vkq;
                    v[(k, q)] = s * vkp + c * vkq;
                }
            }
        }
    }
    (SVector::from_fn(|j, _| a[(j, j)]), v)
}

/// Most generalised coordinates: 2 + 2 * MAX_MODES.
pub const MAX_COORDS: usize = 2 + 2 * MAX_MODES;

impl<const N: usize> ModalArm<N> {
    /// Precomputes the modal integrals of a design (params assumed validated, params.modes == N).
    pub fn new(params: &ArmParams) -> ModalArm<N> {
        debug_assert_eq!(params.modes, N);
        let geometry = [
            (params.length1, params.thickness1, params.width1),
            (params.length2, params.thickness2, params.width2),
        ];
        let lumped_tip_mass = [params.joint2_mass, params.payload_mass];
        let mut link = [LinkInertia::<N> {
            mass: 0.0,
            first_moment: 0.0,
            second_moment: 0.0,
            phi_mass: SVector::zeros(),
            x_phi_mass: SVector::zeros(),
            phi_phi_mass: SMatrix::zeros(),
        }; 2];
        let mut tip_value = [SVector::<f64, N>::zeros(); 2];
        let mut tip_slope = [SVector::<f64, N>::zeros(); 2];
        let mut stiffness = [SMatrix::<f64, N, N>::zeros(); 2];
        let mut axial_weight = [SMatrix::<f64, N, N>::zeros(); 2];
        let mut damping = [SMatrix::<f64, N, N>::zeros(); 2];
        let mut frequency = [SVector::<f64, N>::zeros(); 2];
        let all_shapes: [[ShapeFunction; N]; 2] =
            [shape_functions(params, 0), shape_functions(params, 1)];
        // Link 2 first: link 1 carries its mass.
        for (i, &(length, thickness, width)) in geometry.iter().enumerate().rev() {
            let mass_per_length = params.density * width * thickness;
            let flexural_rigidity = params.youngs_modulus * width * thickness.powi(3) / 12.0;
            let shapes = &all_shapes[i];
            let tip_mass = lumped_tip_mass[i];
            // The mass beyond a link's tip: its tip body, and on link 1 all of link 2.
            let carried_at_tip = tip_mass + if i == 0 { link[1].mass } else { 0.0 };
            let l = &mut link[i];
            l.mass = mass_per_length * length + tip_mass;
            l.first_moment = mass_per_length * length * length / 2.0 + tip_mass * length;
            l.second_moment = mass_per_length * length.powi(3) / 3.0 + tip_mass * length * length;
            // Shapes tabulated once at the nodes; every integral is a weighted sum over them.
            let mut phi_phi = SMatrix::<f64, N, N>::zeros();
            for (x, w) in nodes_on(length) {
                let value: [f64; N] = std::array::from_fn(|j| shapes[j].value(x));
                let curvature: [f64; N] = std::array::from_fn(|j| shapes[j].curvature(x));
                let slope: [f64; N] = std::array::from_fn(|j| shapes[j].slope(x));
                let beyond = mass_per_length * (length - x) + carried_at_tip;
                for j in 0..N {
                    l.phi_mass[j] += w * mass_per_length * value[j];
                    l.x_phi_mass[j] += w * mass_per_length * x * value[j];
                    for k in 0..N {
                        phi_phi[(j, k)] += w * value[j] * value[k];
                        stiffness[i][(j, k)] += w * flexural_rigidity * curvature[j] * curvature[k];
                        axial_weight[i][(j, k)] += w * beyond * slope[j] * slope[k];
                    }
                }
            }
            for j in 0..N {
                let tip = shapes[j].value(length);
                tip_value[i][j] = tip;
                tip_slope[i][j] = shapes[j].slope(length);
                l.phi_mass[j] += tip_mass * tip;
                l.x_phi_mass[j] += tip_mass * length * tip;
            }
            for j in 0..N {
                for k in 0..N {
                    l.phi_phi_mass[(j, k)] = mass_per_length * phi_phi[(j, k)]
                        + tip_mass * tip_value[i][j] * tip_value[i][k];
                }
            }
            (damping[i], frequency[i]) = link_damping(
                params,
                shapes,
                &phi_phi,
                mass_per_length,
                &stiffness[i],
                flexural_rigidity / mass_per_length,
            );
        }
        let mut design = ModalArm {
            length: [params.length1, params.length2],
            shapes: all_shapes,
            link,
            tip_value,
            tip_slope,
            hub1_inertia: params.hub1_inertia,
            joint2_inertia: params.joint2_inertia,
            payload_inertia: params.payload_inertia,
            gravity: params.gravity,
            wall: params.wall(),
            section_modulus: geometry
                .map(|(_, thickness, width)| width * thickness * thickness / 6.0),
            stiffness,
            axial_weight,
            damping,
            frequency,
            base_rate: [0.0; MAX_COORDS],
            mass_constant: [[0.0; MAX_COORDS]; MAX_COORDS],
        };
        design.precompute_mass();
        design
    }

    /// Root bending stresses [sigma_1, sigma_2], Pa, from each link's equilibrium ("force
    /// summation"): the moment hub i passes into its link is the torque on the link side of joint
    /// i, `link_torque` (N m), less what turns the hub's own rotor, M_1 = tau_1 - J_h1 theta1''
    /// and M_2 = tau_2 - J_h2 a2'' (a2'' = sum_k c_k Q''_k, `base_rate`; `accel` = Q'', rad/s^2
    /// and m/s^2), and sigma_i = |M_i| / Z_i. The joint rows are the arm's angular-momentum
    /// balances about the joints, so this moment converges as fast as the dynamics do; the
    /// curvature E (T/2) |sum_j phi_j''(0) q_j| converges as a second derivative of a truncated
    /// series, slowly where the root is not clamped (tests/model_stress.rs, tests/model_peer.rs:
    /// under a free hub's torque the curvature gave 1.6-4.9x the exact 6 |tau_1| / (W_1 T_1^2)).
    #[inline]
    pub fn root_stress<const NQ: usize>(
        &self,
        link_torque: [f64; 2],
        accel: &SVector<f64, NQ>,
    ) -> [f64; 2] {
        let base_accel: f64 = (0..2 + N).map(|k| self.base_rate[k] * accel[k]).sum();
        let moment = [
            link_torque[0] - self.hub1_inertia * accel[0],
            link_torque[1] - self.joint2_inertia * base_accel,
        ];
        std::array::from_fn(|i| moment[i].abs() / self.section_modulus[i])
    }

    /// Fills `base_rate` and `mass_constant`: every term of M that does not depend on Q.
    #[allow(clippy::needless_range_loop)] // matrix indices, as in the equations
    fn precompute_mass(&mut self) {
        let n = 2 + 2 * N;
        let moving = 2 + N;
        let [link1, link2] = self.link;
        let (l1, tip1) = (self.length[0], self.tip_value[0]);
        let mut c = [0.0; MAX_COORDS];
        c[0] = 1.0;
        c[1] = 1.0;
        for j in 0..N {
            c[2 + j] = self.tip_slope[0][j];
        }
        // Rate of the payload's angle a2 + v2'(L2).
        let mut payload_rate = c;
        for j in 0..N {
            payload_rate[moving + j] = self.tip_slope[1][j];
        }
        let mut m = [[0.0; MAX_COORDS]; MAX_COORDS];
        // Link 1 (with motor-2 mass) and the hub rotor.
        m[0][0] = link1.second_moment + self.hub1_inertia;
        for j in 0..N {
            m[0][2 + j] = link1.x_phi_mass[j];
            for k in 0..N {
                m[2 + j][2 + k] = link1.phi_phi_mass[(j, k)];
            }
        }
        // Link 2 (with payload): joint-2 translation mu2 e_k.e_l (constant parts) and the
        // rotation c_k c_l int m x^2; coupling of its modes with the base rate.
        m[0][0] += link2.mass * l1 * l1;
        for j in 0..N {
            m[0][2 + j] += link2.mass * l1 * tip1[j];
            for k in 0..N {
                m[2 + j][2 + k] += link2.mass * tip1[j] * tip1[k];
            }
        }
        for k in 0..moving {
            for l in 0..moving {
                m[k][l] += c[k] * c[l] * link2.second_moment;
            }
            for j in 0..N {
                m[k][moving + j] += c[k] * link2.x_phi_mass[j];
            }
        }
        for j in 0..N {
            for k in 0..N {
                m[moving + j][moving + k] = link2.phi_phi_mass[(j, k)];
            }
        }
        // Rotors with constant Jacobians: J_h2 turns with a2, J_p with a2 + v2'(L2).
        for k in 0..n {
            for l in 0..n {
                m[k][l] += self.joint2_inertia * c[k] * c[l]
                    + self.payload_inertia * payload_rate[k] * payload_rate[l];
            }
        }
        for k in 0..n {
            for l in 0..k {
                m[k][l] = m[l][k];
            }
        }
        self.base_rate = c;
        self.mass_constant = m;
    }
}
