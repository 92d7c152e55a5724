//! Modal integrals, computed once per design (they do not change in time).
//!
//! Lumped masses are folded into the link integrals exactly: motor-2 mass m_h2 sits at link 1's
//! x = L1 and the payload m_p at link 2's x = L2, so every integral of m(x) f(x) dx gains m f(L).

use std::sync::OnceLock;

use nalgebra::{SMatrix, SVector};

use super::modes::ModeShape;
use super::params::ArmParams;

/// Gauss-Legendre panels per link and nodes per panel: exact to round-off for b_6 = 17.3.
const PANELS: usize = 24;
const NODES: usize = 12;

/// Gauss-Legendre nodes and weights on [-1, 1] (Newton on the Legendre recurrence).
fn gauss_legendre() -> &'static [(f64, f64); NODES] {
    static RULE: OnceLock<[(f64, f64); NODES]> = OnceLock::new();
    RULE.get_or_init(|| {
        let n = NODES;
        let mut rule = [(0.0, 0.0); NODES];
        for (i, slot) in rule.iter_mut().enumerate() {
            let mut x = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
            let mut derivative = 0.0;
            for _ in 0..100 {
                let (mut p0, mut p1) = (1.0, x);
                for k in 2..=n {
                    let p2 = ((2 * k - 1) as f64 * x * p1 - (k - 1) as f64 * p0) / k as f64;
                    p0 = p1;
                    p1 = p2;
                }
                derivative = n as f64 * (x * p1 - p0) / (x * x - 1.0);
                let step = p1 / derivative;
                x -= step;
                if step.abs() < 1e-16 {
                    break;
                }
            }
            *slot = (x, 2.0 / ((1.0 - x * x) * derivative * derivative));
        }
        rule
    })
}

/// Integral of `f` over [0, length] by composite Gauss-Legendre.
pub fn integrate_over(length: f64, mut f: impl FnMut(f64) -> f64) -> f64 {
    let panel = length / PANELS as f64;
    let mut total = 0.0;
    for p in 0..PANELS {
        let centre = (p as f64 + 0.5) * panel;
        for &(x, w) in gauss_legendre() {
            total += w * f(centre + 0.5 * panel * x);
        }
    }
    0.5 * panel * total
}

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

/// Everything per design that the equations of motion need, for N modes per link.
#[derive(Clone, Debug)]
pub struct Design<const N: usize> {
    pub length: [f64; 2],
    /// Link inertia integrals; link 0 includes m_h2 at its tip, link 1 the payload mass.
    pub link: [LinkInertia<N>; 2],
    /// phi_ij(L_i), dimensionless.
    pub tip_value: [SVector<f64, N>; 2],
    /// phi_ij'(L_i), 1/m.
    pub tip_slope: [SVector<f64, N>; 2],
    pub hub1_inertia: f64,
    pub joint2_inertia: f64,
    pub payload_inertia: f64,
    /// EI_i int phi_j'' phi_k'' dx, N/m.
    pub stiffness: [SMatrix<f64, N, N>; 2],
    /// Modal damping 2 zeta w_ij m_ij, N s/m (m_ij from the bare link).
    pub damping: [SVector<f64, N>; 2],
    /// Cantilever frequencies w_ij = (b_j/L_i)^2 sqrt(EI_i/m_i), rad/s.
    pub frequency: [SVector<f64, N>; 2],
    /// Roots b_j of 1 + cos b cosh b = 0.
    pub beta: SVector<f64, N>,
}

impl<const N: usize> Design<N> {
    /// Precomputes the modal integrals of a design (params assumed validated, params.modes == N).
    pub fn new(params: &ArmParams) -> Design<N> {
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
        let mut damping = [SVector::<f64, N>::zeros(); 2];
        let mut frequency = [SVector::<f64, N>::zeros(); 2];
        let mut beta = SVector::<f64, N>::zeros();
        for (i, &(length, thickness, width)) in geometry.iter().enumerate() {
            let mass_per_length = params.density * width * thickness;
            let flexural_rigidity = params.youngs_modulus * width * thickness.powi(3) / 12.0;
            let shapes: [ModeShape; N] = std::array::from_fn(|j| ModeShape::new(j + 1, length));
            let tip_mass = lumped_tip_mass[i];
            let l = &mut link[i];
            l.mass = mass_per_length * length + tip_mass;
            l.first_moment = mass_per_length * length * length / 2.0 + tip_mass * length;
            l.second_moment = mass_per_length * length.powi(3) / 3.0 + tip_mass * length * length;
            for j in 0..N {
                beta[j] = shapes[j].beta;
                let tip = shapes[j].value(length);
                tip_value[i][j] = tip;
                tip_slope[i][j] = shapes[j].slope(length);
                l.phi_mass[j] = mass_per_length * integrate_over(length, |x| shapes[j].value(x))
                    + tip_mass * tip;
                l.x_phi_mass[j] = mass_per_length
                    * integrate_over(length, |x| x * shapes[j].value(x))
                    + tip_mass * length * tip;
                for k in 0..N {
                    let phi_phi =
                        integrate_over(length, |x| shapes[j].value(x) * shapes[k].value(x));
                    l.phi_phi_mass[(j, k)] =
                        mass_per_length * phi_phi + tip_mass * tip * shapes[k].value(length);
                    stiffness[i][(j, k)] = flexural_rigidity
                        * integrate_over(length, |x| {
                            shapes[j].curvature(x) * shapes[k].curvature(x)
                        });
                    if j == k {
                        let modal_mass = mass_per_length * phi_phi;
                        let w = (shapes[j].beta / length).powi(2)
                            * (flexural_rigidity / mass_per_length).sqrt();
                        frequency[i][j] = w;
                        damping[i][j] = 2.0 * params.zeta * w * modal_mass;
                    }
                }
            }
        }
        Design {
            length: [params.length1, params.length2],
            link,
            tip_value,
            tip_slope,
            hub1_inertia: params.hub1_inertia,
            joint2_inertia: params.joint2_inertia,
            payload_inertia: params.payload_inertia,
            stiffness,
            damping,
            frequency,
            beta,
        }
    }
}
