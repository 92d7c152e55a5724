//! SALib 1.6's estimators (`SALib.analyze.sobol`), on outputs standardised over all used rows:
//! - first order, Saltelli et al. 2010: `V_i = mean(f_B (f_ABi - f_A))`;
//! - total order, Jansen 1999: `VT_i = mean((f_A - f_ABi)^2) / 2`;
//! - second order (closed), Saltelli 2002: `V_ij = mean(f_BAi f_ABj - f_A f_B)`,
//!   `S_ij = V_ij / V - S_i - S_j`;
//!
//! each divided by `V`, the population variance of the concatenated A and B outputs.

use super::formulas::Formulas;

pub(crate) struct Salib;

impl Formulas for Salib {
    fn term_count(&self, d: usize, second_order: bool) -> usize {
        5 + 2 * d + if second_order { d * (d - 1) / 2 } else { 0 }
    }

    /// `A, B, A^2, B^2, A B, B AB_i (i < D), (A - AB_i)^2 (i < D)` and, with second order,
    /// `BA_j AB_k` for `j < k` in lexicographic order.
    fn terms(&self, z: &[f64], d: usize, second_order: bool, out: &mut [f64]) {
        let (a, b) = (z[0], z[z.len() - 1]);
        let ab = &z[1..1 + d];
        out[0] = a;
        out[1] = b;
        out[2] = a * a;
        out[3] = b * b;
        out[4] = a * b;
        for i in 0..d {
            out[5 + i] = b * ab[i];
            out[5 + d + i] = (a - ab[i]) * (a - ab[i]);
        }
        if second_order {
            let ba = &z[1 + d..1 + 2 * d];
            let mut p = 5 + 2 * d;
            for (j, ba_j) in ba.iter().enumerate() {
                for ab_k in &ab[j + 1..] {
                    out[p] = ba_j * ab_k;
                    p += 1;
                }
            }
        }
    }

    /// Each resample with its own variance of `[A; B]`.
    fn indices(&self, s: &[f64], n: f64, d: usize, second_order: bool, out: &mut [f64]) {
        let mean = (s[0] + s[1]) / (2.0 * n);
        let variance = (s[2] + s[3]) / (2.0 * n) - mean * mean;
        let mean_ab = s[4] / n;
        for i in 0..d {
            out[i] = (s[5 + i] / n - mean_ab) / variance;
            out[d + i] = 0.5 * (s[5 + d + i] / n) / variance;
        }
        if second_order {
            for (p, (j, k)) in super::formulas::pairs(d).enumerate() {
                let v_jk = (s[5 + 2 * d + p] / n - mean_ab) / variance;
                out[2 * d + p] = v_jk - out[j] - out[k];
            }
        }
    }
}
