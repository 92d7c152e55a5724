//! Azzini, Mara and Rosati's estimators (Azzini, I., Mara, T. A., Rosati, R. (2021), "Comparison
//! of two sets of Monte Carlo estimators of Sobol' indices", Environmental Modelling & Software
//! 144, 105167; the `azzini` estimator of R's sensobol, Puy et al. 2022), which use all four
//! runs A, B, AB_i, BA_i of a base row in every index and give each index its own estimate of
//! the variance from the same runs. With `A = (a_i, a_~i)`, `B = (b_i, b_~i)`,
//! `AB_i = (b_i, a_~i)`, `BA_i = (a_i, b_~i)`:
//!
//! - first order: `S_i = 2 sum (f_B - f_BAi)(f_ABi - f_A) / sum [(f_A - f_B)^2 + (f_BAi - f_ABi)^2]`
//!   (the numerator has expectation `4 N V_i` with no `f_0^2` to subtract, which is why it
//!   stays accurate for small indices; the denominator pairs the same four runs into two
//!   independent pairs, `4 N V`);
//! - total order: `ST_i = sum [(f_B - f_BAi)^2 + (f_A - f_ABi)^2] / sum [(f_A - f_B)^2 + (f_BAi - f_ABi)^2]`;
//! - second order (closed), by the same construction (derived here; the paper stops at first
//!   and total order): `AB_k, BA_j` share exactly `(a_j, b_k)` and `AB_j, BA_k` share exactly
//!   `(b_j, a_k)`, while `AB_k, BA_k` and `AB_j, BA_j` are independent, so
//!   `E[(f_ABk - f_ABj)(f_BAj - f_BAk)] = 2 V^c_jk` and
//!   `S^c_jk = 2 sum (f_ABk - f_ABj)(f_BAj - f_BAk) / sum [(f_ABj - f_BAj)^2 + (f_ABk - f_BAk)^2]`,
//!   `S_jk = S^c_jk - S_j - S_k`.

use super::formulas::{pairs, Formulas};

pub(crate) struct Azzini;

impl Formulas for Azzini {
    fn term_count(&self, d: usize, second_order: bool) -> usize {
        1 + 3 * d + if second_order { d * (d - 1) / 2 } else { 0 }
    }

    /// `(A - B)^2`, then `(AB_i - BA_i)^2`, `(B - BA_i)(AB_i - A)` and
    /// `(B - BA_i)^2 + (A - AB_i)^2` for each `i`, then `(AB_k - AB_j)(BA_j - BA_k)` for each
    /// pair `j < k`.
    fn terms(&self, z: &[f64], d: usize, second_order: bool, out: &mut [f64]) {
        debug_assert!(second_order, "azzini needs the BA_i rows");
        let (a, b) = (z[0], z[z.len() - 1]);
        let ab = &z[1..1 + d];
        let ba = &z[1 + d..1 + 2 * d];
        out[0] = (a - b) * (a - b);
        for i in 0..d {
            out[1 + i] = (ab[i] - ba[i]) * (ab[i] - ba[i]);
            out[1 + d + i] = (b - ba[i]) * (ab[i] - a);
            out[1 + 2 * d + i] = (b - ba[i]) * (b - ba[i]) + (a - ab[i]) * (a - ab[i]);
        }
        for (p, (j, k)) in pairs(d).enumerate() {
            out[1 + 3 * d + p] = (ab[k] - ab[j]) * (ba[j] - ba[k]);
        }
    }

    fn indices(&self, s: &[f64], _n: f64, d: usize, _second_order: bool, out: &mut [f64]) {
        for i in 0..d {
            let four_v = s[0] + s[1 + i];
            out[i] = 2.0 * s[1 + d + i] / four_v;
            out[d + i] = s[1 + 2 * d + i] / four_v;
        }
        for (p, (j, k)) in pairs(d).enumerate() {
            let closed = 2.0 * s[1 + 3 * d + p] / (s[1 + j] + s[1 + k]);
            out[2 * d + p] = closed - out[j] - out[k];
        }
    }
}
