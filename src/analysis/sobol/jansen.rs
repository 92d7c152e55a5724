//! Jansen 1999's difference estimators, made symmetric in A and B so that they use the whole
//! second-order design. Writing `A = (a_i, a_~i)` and `B = (b_i, b_~i)`, `AB_i = (b_i, a_~i)`
//! and `BA_i = (a_i, b_~i)`:
//! - first order: `B, AB_i` share `x_i`, and so do `A, BA_i`, so
//!   `V_i = V - [mean((f_B - f_ABi)^2) + mean((f_A - f_BAi)^2)] / 4`;
//! - total order: `A, AB_i` differ in `x_i` only, and so do `B, BA_i`, so
//!   `VT_i = [mean((f_A - f_ABi)^2) + mean((f_B - f_BAi)^2)] / 4`;
//! - second order (closed): `BA_j, AB_k` share exactly `x_j, x_k`, and so do `AB_j, BA_k`, so
//!   `V^c_jk = V - [mean((f_BAj - f_ABk)^2) + mean((f_ABj - f_BAk)^2)] / 4` and
//!   `S_jk = V^c_jk / V - S_j - S_k`;
//!
//! `V` the population variance of `[A; B]`. Each expectation follows from
//! `E[(f(u) - f(v))^2] = 2 (V - V^c_s)` for points `u, v` that share exactly the coordinates `s`
//! (Jansen 1999; Saltelli et al. 2010, table 2, formulas (f) and (b)).

use super::formulas::{pairs, Formulas};

pub(crate) struct Jansen;

impl Formulas for Jansen {
    fn term_count(&self, d: usize, second_order: bool) -> usize {
        4 + 2 * d + if second_order { d * (d - 1) / 2 } else { 0 }
    }

    /// `A, B, A^2, B^2`, then `(B - AB_i)^2 + (A - BA_i)^2` and `(A - AB_i)^2 + (B - BA_i)^2`
    /// for each `i`, then `(BA_j - AB_k)^2 + (AB_j - BA_k)^2` for each pair `j < k`.
    fn terms(&self, z: &[f64], d: usize, second_order: bool, out: &mut [f64]) {
        debug_assert!(second_order, "jansen needs the BA_i rows");
        let (a, b) = (z[0], z[z.len() - 1]);
        let ab = &z[1..1 + d];
        let ba = &z[1 + d..1 + 2 * d];
        out[0] = a;
        out[1] = b;
        out[2] = a * a;
        out[3] = b * b;
        for i in 0..d {
            let sq = |x: f64| x * x;
            out[4 + i] = sq(b - ab[i]) + sq(a - ba[i]);
            out[4 + d + i] = sq(a - ab[i]) + sq(b - ba[i]);
        }
        for (p, (j, k)) in pairs(d).enumerate() {
            out[4 + 2 * d + p] = (ba[j] - ab[k]).powi(2) + (ab[j] - ba[k]).powi(2);
        }
    }

    fn indices(&self, s: &[f64], n: f64, d: usize, _second_order: bool, out: &mut [f64]) {
        let mean = (s[0] + s[1]) / (2.0 * n);
        let variance = (s[2] + s[3]) / (2.0 * n) - mean * mean;
        for i in 0..d {
            out[i] = 1.0 - s[4 + i] / (4.0 * n * variance);
            out[d + i] = s[4 + d + i] / (4.0 * n * variance);
        }
        for (p, (j, k)) in pairs(d).enumerate() {
            let closed = 1.0 - s[4 + 2 * d + p] / (4.0 * n * variance);
            out[2 * d + p] = closed - out[j] - out[k];
        }
    }
}
