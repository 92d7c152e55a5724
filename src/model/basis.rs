//! The shape functions spanning each link's deflection v_i(x) = sum_j phi_ij(x) q_ij.
//!
//! Every function is clamped at the link's root (phi(0) = phi'(0) = 0); x in m from the root.
//!
//! # `basis=clamped_free`
//! The clamped-free (cantilever) modes of [`super::modes`] on both links: the source paper's
//! model. Their shear and moment vanish at the tip, so link 1 cannot carry the force and moment
//! that link 2 applies at joint 2.
//!
//! # `basis=joint_loads` (default): clamped-mass modes
//! Each link's functions are the exact modes of that link clamped at its root and carrying, at
//! its tip, the rigid body of everything outboard: for link 1, link 2 as a straight rigid rod
//! with its lumped masses (mass M = m2 L2 + m_h2 + m_p, first moment S = m2 L2^2/2 + m_p L2 and
//! second moment J = m2 L2^3/3 + m_p L2^2 + J_h2 + J_p about joint 2); for link 2, the payload
//! (M = m_p, S = 0, J = J_p; without a payload these are the clamped-free modes). The tip
//! conditions EI phi''(L) = w^2 (S phi(L) + J phi'(L)), EI phi'''(L) = -w^2 (M phi(L) + S
//! phi'(L)) give, with b = k L, k^4 = m w^2/EI, mu = M/(m L), s = S/(m L^2), i = J/(m L^3) and
//! D = i mu - s^2, the frequency equation
//! ```text
//! (1 + b^4 D) + (1 - b^4 D) cos b cosh b - b (b^2 i + mu) sin b cosh b
//!     - b (b^2 i - mu) cos b sinh b - 2 b^2 s sin b sinh b = 0,
//! ```
//! solved here by a scan and bisection (divided by cosh b, so it is well scaled at any b). The
//! shapes are phi = cosh - cos - s_j (sinh - sin) of k x, written cancellation-free as in
//! [`ModeShape`], scaled so that int phi^2 dx = L like the clamped-free modes. They carry shear
//! and moment at the tip, so each link can take its joint loads; they are not orthogonal in the
//! bare link's mass (the model does not need that: damping is built from the link's own
//! eigenproblem, see `ModalArm`), and the mass matrix stays well conditioned.
//!
//! ## Why this basis: measured
//! Joint-locked straight arm (both joint angles held, Q = 0): the first two natural frequencies
//! against the exact stepped-beam solution and the quasi-static tip deflection under a joint-1
//! acceleration against the exact beam solution (11 q0 L^4/(120 EI) for a uniform arm), with 2
//! functions per link: worst |error| over seven designs of the study range (uniform mid, stiff and
//! floppy corners; links of different lengths and sections, among them a stiff 1.4 m link 1
//! carrying a thin 0.2 m link 2 and the reverse) and, for the last three rows, 60 random designs
//! of the range (15 with lumped masses), from a numpy prototype of the same Ritz assembly; tests/model_basis.rs
//! reproduces its figures on eight designs. Last columns: the mass matrix's condition number and
//! the highest joint-locked frequency of the stiff corner (explicit-stepper stability).
//!
//! | 2 functions per link                               | w1      | w2     | tip    | cond M | w_max     |
//! |----------------------------------------------------|---------|--------|--------|--------|-----------|
//! | clamped-free modes (the earlier model)             | 9.4 %   | 20 %   | 17 %   | 1e6    | 5400 /s   |
//! | (a) link 1: clamped-free 1 + static tip-force shape | 3.4 %   | 8.4 %  | 6.7 %  | 2.5e6  | 5790 /s   |
//! | (a) link 1: static tip-force and tip-moment shapes | 0.39 %  | 37 %   | 0.15 % | 3e5    | 6720 /s   |
//! | (b) clamped-mass modes (this basis)                | 0.003 % | 0.34 % | 0.05 % | 2.5e3  | 6330 /s   |
//! | (c) joint-locked arm's modes, cut at joint 2       | exact   | exact  | 0.03 % | 2e10   | 6980 /s   |
//!
//! Link 2 keeps clamped-free modes in (a). (a) with static shapes only fails when link 2 is short
//! and light (link 1's own second mode is not a cubic); with 3 functions ([tip force, tip moment,
//! first clamped-clamped mode], Craig-Bampton) it reaches 0.14 % on w2, (b) 0.03 %. (c) is exact
//! by construction but only at the straight configuration, its per-link pieces are nearly
//! dependent (condition number 2e10) and its highest frequency is the highest. (b) meets the 0.5 %
//! targets with 2 functions per link at 1.17x the clamped-free highest frequency, and keeps M well
//! conditioned (Cholesky in the stepper). Bent arm (theta2 = 90 and 143 deg), against 6 functions:
//! w1 within 0.11 %, w2 within 1.5 % with 2 functions (0.5 % with 3; clamped-free 2: 4-33 %).
//! Default manoeuvre, linear model, 2 against 6 functions: mid design ve +0.02 %, md +0.36 %
//! (clamped-free 2: -6.5 %, -0.5 %); stiff corner ve -0.11 %, md -0.01 % (clamped-free 2: +12 %,
//! -7.3 %); at 0.9 deg joint angles within 0.05 % on mid and stepped designs (clamped-free 2: up
//! to -19 % ve, -8.7 % md with a 0.5 m link 1 carrying a 1.1 m link 2).
//!
//! At least 2 functions per link: a tip force and a tip moment are two independent loads.

use super::modes::{bisect, cantilever_root, ModeShape};
use super::params::{ArmParams, Basis, TipBody};
use super::quadrature::integrate_over;

/// One shape function of a link: dimensionless value, slope (1/m) and curvature (1/m^2) at x (m).
#[derive(Clone, Copy, Debug)]
pub enum ShapeFunction {
    /// Clamped-free (cantilever) mode, unnormalised: phi(L) = 2 (-1)^(j+1), int phi^2 dx = L.
    ClampedFree(ModeShape),
    /// Mode of the link clamped at its root with a rigid body at its tip; `scale` makes
    /// int phi^2 dx = L.
    ClampedMass {
        mode: ModeShape,
        scale: f64,
        tip: TipBody,
    },
}

impl ShapeFunction {
    /// phi(x), dimensionless.
    #[inline]
    pub fn value(&self, x: f64) -> f64 {
        match self {
            ShapeFunction::ClampedFree(mode) => mode.value(x),
            ShapeFunction::ClampedMass { mode, scale, .. } => scale * mode.value(x),
        }
    }

    /// phi'(x), 1/m.
    #[inline]
    pub fn slope(&self, x: f64) -> f64 {
        match self {
            ShapeFunction::ClampedFree(mode) => mode.slope(x),
            ShapeFunction::ClampedMass { mode, scale, .. } => scale * mode.slope(x),
        }
    }

    /// phi''(x), 1/m^2.
    #[inline]
    pub fn curvature(&self, x: f64) -> f64 {
        match self {
            ShapeFunction::ClampedFree(mode) => mode.curvature(x),
            ShapeFunction::ClampedMass { mode, scale, .. } => scale * mode.curvature(x),
        }
    }

    /// The link's length L, m.
    pub fn length(&self) -> f64 {
        match self {
            ShapeFunction::ClampedFree(mode) | ShapeFunction::ClampedMass { mode, .. } => {
                mode.length
            }
        }
    }

    /// The root b = k L of the shape's frequency equation (dimensionless).
    pub fn root(&self) -> f64 {
        match self {
            ShapeFunction::ClampedFree(mode) | ShapeFunction::ClampedMass { mode, .. } => mode.beta,
        }
    }
}

/// The N shape functions of link `link` (0 or 1) in the params' basis (params assumed valid).
pub fn shape_functions<const N: usize>(params: &ArmParams, link: usize) -> [ShapeFunction; N] {
    let (length, mass_per_length) = params.link_length_and_mass_per_length(link);
    let tip = TipBody::of_link(params, link);
    if params.basis == Basis::ClampedFree || tip.is_empty() {
        return std::array::from_fn(|j| ShapeFunction::ClampedFree(ModeShape::new(j + 1, length)));
    }
    let roots = clamped_mass_roots::<N>(&tip, mass_per_length, length);
    std::array::from_fn(|j| clamped_mass_mode(roots[j], &tip, mass_per_length, length))
}

/// The frequency equation of the clamped link with a tip body (module docs), divided by 2 cosh b.
pub fn clamped_mass_equation(b: f64, mu: f64, sigma: f64, iota: f64) -> f64 {
    let b2 = b * b;
    let d = b2 * b2 * (iota * mu - sigma * sigma);
    let (sin, cos) = b.sin_cos();
    let t = b.tanh();
    (1.0 + d) / b.cosh() + (1.0 - d) * cos
        - b * (b2 * iota + mu) * sin
        - b * (b2 * iota - mu) * t * cos
        - 2.0 * b2 * sigma * t * sin
}

/// The N lowest roots b_j of the clamped-mass frequency equation. Adding a tip body lowers every
/// frequency (Rayleigh), so b_j <= the clamped-free root b_j^cf and [0, b_N^cf] holds at least N
/// roots; the equation is 2 at b = 0. Scanned in steps of 0.02 (refined 10x if two roots share a
/// step), each bracket closed by bisection to round-off.
fn clamped_mass_roots<const N: usize>(
    tip: &TipBody,
    mass_per_length: f64,
    length: f64,
) -> [f64; N] {
    let (mu, sigma, iota) = tip.dimensionless(mass_per_length, length);
    let f = |b: f64| clamped_mass_equation(b, mu, sigma, iota);
    let end = cantilever_root(N) + 0.05;
    let mut roots = [0.0; N];
    let mut step = 0.02;
    for _ in 0..4 {
        let mut found = 0;
        let (mut lo, mut f_lo) = (0.0, f(0.0));
        while found < N && lo < end {
            let hi = lo + step;
            let f_hi = f(hi);
            if (f_hi > 0.0) != (f_lo > 0.0) {
                roots[found] = bisect(&f, lo, hi, f_lo);
                found += 1;
            }
            (lo, f_lo) = (hi, f_hi);
        }
        if found == N {
            return roots;
        }
        step /= 10.0;
    }
    panic!("clamped-mass roots: fewer than {N} roots found below {end} (mu {mu}, sigma {sigma}, iota {iota})");
}

/// The clamped-mass mode of root b: phi = cosh z - cos z - s (sinh z - sin z), z = b x/L, with
/// s from whichever tip condition is better conditioned and 1 - s computed without cancellation
/// (all terms divided by cosh b; 1 - tanh b = 2/(e^(2b) + 1)).
fn clamped_mass_mode(b: f64, tip: &TipBody, mass_per_length: f64, length: f64) -> ShapeFunction {
    let (mu, sigma, iota) = tip.dimensionless(mass_per_length, length);
    let (b2, b3) = (b * b, b * b * b);
    let (sin, cos) = b.sin_cos();
    let cosh = b.cosh();
    let (c, s) = (cos / cosh, sin / cosh);
    let u = 2.0 / ((2.0 * b).exp() + 1.0);
    let t = 1.0 - u;
    // Moment condition: num1 A + den1 B = 0 with A = 1, B = -s.
    let num1 = (1.0 + c) - b2 * sigma * (1.0 - c) - b3 * iota * (t + s);
    let den1 = (t + s) - b2 * sigma * (t - s) - b3 * iota * (1.0 - c);
    let diff1 = (-u + s - c) - b2 * sigma * (-u - s + c) - b3 * iota * (u - c - s);
    // Shear condition.
    let num2 = (t - s) + b * mu * (1.0 - c) + b2 * sigma * (t + s);
    let den2 = (1.0 + c) + b * mu * (t - s) + b2 * sigma * (1.0 - c);
    let diff2 = (u + c + s) + b * mu * (-u - s + c) + b2 * sigma * (u - c - s);
    let (ratio, one_minus) = if den1.abs() >= den2.abs() {
        (num1 / den1, diff1 / den1)
    } else {
        (num2 / den2, diff2 / den2)
    };
    let mode = ModeShape {
        beta: b,
        s: ratio,
        one_minus_s: one_minus,
        length,
    };
    let norm = integrate_over(length, |x| mode.value(x).powi(2));
    ShapeFunction::ClampedMass {
        mode,
        scale: (length / norm).sqrt(),
        tip: *tip,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Truth: the frequency equation's sign changes (a root lies where it changes sign). Up to
    /// the largest tip body validation accepts (`params::MAX_TIP_RATIO` in mass and rotary
    /// inertia, with the first moment at its largest, sigma^2 = mu iota), the scan finds the six
    /// lowest roots, increasing, each a sign change of the equation.
    #[test]
    fn clamped_mass_roots_are_found_up_to_the_largest_tip_body_accepted() {
        use super::super::params::MAX_TIP_RATIO;
        let (m, length) = (0.4, 0.8);
        for mu in [1e-6, 1.0, 1e4, MAX_TIP_RATIO] {
            for iota in [0.0, 1e-6, 1.0, 1e4, MAX_TIP_RATIO] {
                let tip = TipBody {
                    mass: mu * m * length,
                    first_moment: (mu * iota).sqrt() * m * length * length * 0.999,
                    second_moment: iota * m * length.powi(3),
                };
                let roots = clamped_mass_roots::<6>(&tip, m, length);
                let (mu, sigma, iota) = tip.dimensionless(m, length);
                for (k, &b) in roots.iter().enumerate() {
                    assert!(
                        b > 0.0 && (k == 0 || b > roots[k - 1]),
                        "{mu} {iota}: {roots:?}"
                    );
                    let f = |x: f64| clamped_mass_equation(x, mu, sigma, iota);
                    let h = 1e-9 * b.max(1e-3);
                    assert!(
                        (f(b - h) > 0.0) != (f(b + h) > 0.0) || f(b) == 0.0,
                        "{mu} {iota}: {b}"
                    );
                }
            }
        }
    }

    /// Truth: with a tip point mass only the equation is the textbook
    /// 1 + cos b cosh b + mu b (cos b sinh b - sin b cosh b) = 0 (Blevins, Table 8-8), and with no
    /// body at all the clamped-free one.
    #[test]
    fn equation_reduces_to_textbook_forms() {
        for b in [0.3f64, 1.2, 2.7, 5.5, 9.1] {
            let mu = 0.7;
            let textbook =
                1.0 + b.cos() * b.cosh() + mu * b * (b.cos() * b.sinh() - b.sin() * b.cosh());
            let mine = clamped_mass_equation(b, mu, 0.0, 0.0) * b.cosh();
            assert!((mine - textbook).abs() < 1e-12 * textbook.abs().max(b.cosh()));
            let cf = clamped_mass_equation(b, 0.0, 0.0, 0.0) * b.cosh();
            assert!((cf - 1.0 - b.cos() * b.cosh()).abs() < 1e-12 * b.cosh());
        }
    }
}
