//! Orthonormal univariate polynomials and the isoprobabilistic transform of each factor to the
//! germ they are orthonormal under.
//!
//! A uniform factor maps affinely to U(-1, 1) (Legendre), a normal one to N(0, 1) (Hermite); a
//! log-uniform or log-normal factor maps exactly through its logarithm; a triangular or
//! truncated normal factor maps through its CDF, `z = 2 F(x) - 1`, to U(-1, 1). These are the
//! standardisations OpenTURNS' `FunctionalChaosAlgorithm` uses for the same marginals
//! (tests/fixtures/openturns_pce.json, `basis_check`).

use crate::sampling::{Distribution, FactorSpace};

/// The measure a factor's polynomials are orthonormal under.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Germ {
    /// U(-1, 1): `psi_n = sqrt(2 n + 1) P_n`, `P_n` Legendre.
    Legendre,
    /// N(0, 1): `psi_n = He_n / sqrt(n!)`, `He_n` probabilists' Hermite.
    Hermite,
}

impl Germ {
    /// The germ of a factor distribution.
    pub fn of(distribution: &Distribution) -> Germ {
        match distribution {
            Distribution::Normal { .. } | Distribution::LogNormal { .. } => Germ::Hermite,
            _ => Germ::Legendre,
        }
    }

    /// `psi_0(z) ..= psi_degree(z)` into `out` (length `degree + 1`), by the three-term
    /// recurrence of the orthonormal family (no factorials, so no overflow at high degree).
    pub fn values(self, z: f64, out: &mut [f64]) {
        out[0] = 1.0;
        if out.len() == 1 {
            return;
        }
        match self {
            Germ::Legendre => {
                // Orthonormal recurrence: psi_{n+1} = a_n z psi_n - a_n / a_{n-1} psi_{n-1},
                // a_n = sqrt((2n+1)(2n+3)) / (n+1).
                out[1] = 3f64.sqrt() * z;
                for n in 1..out.len() - 1 {
                    let nf = n as f64;
                    let a = ((2.0 * nf + 1.0) * (2.0 * nf + 3.0)).sqrt() / (nf + 1.0);
                    let a_prev = ((2.0 * nf - 1.0) * (2.0 * nf + 1.0)).sqrt() / nf;
                    out[n + 1] = a * z * out[n] - a / a_prev * out[n - 1];
                }
            }
            Germ::Hermite => {
                // psi_{n+1} = (z psi_n - sqrt(n) psi_{n-1}) / sqrt(n + 1).
                out[1] = z;
                for n in 1..out.len() - 1 {
                    let nf = n as f64;
                    out[n + 1] = (z * out[n] - nf.sqrt() * out[n - 1]) / (nf + 1.0).sqrt();
                }
            }
        }
    }
}

/// The germ coordinate of value `x` of factor `i` of `space`.
pub fn standardize(space: &FactorSpace, i: usize, x: f64) -> f64 {
    match space.factors()[i].distribution {
        Distribution::Uniform { min, max } => 2.0 * (x - min) / (max - min) - 1.0,
        Distribution::Normal { mean, sd } => (x - mean) / sd,
        Distribution::LogNormal { mu, sigma } => (x.ln() - mu) / sigma,
        Distribution::LogUniform { min, max } => 2.0 * (x / min).ln() / (max / min).ln() - 1.0,
        Distribution::Triangular { .. } | Distribution::TruncatedNormal { .. } => {
            2.0 * space.probability(i, x) - 1.0
        }
    }
}

#[cfg(test)]
mod tests {
    use super::Germ;

    /// Truth: orthonormality under each germ's measure, by a fine midpoint rule (U(-1, 1):
    /// 200,000 cells, error O(h^2) ~ 1e-8 at degree 8; N(0, 1): [-12, 12], the tails beyond
    /// carrying under 1e-30).
    #[test]
    fn families_are_orthonormal() {
        let deg = 8;
        let mut v = vec![0.0; deg + 1];
        // Legendre: midpoint rule on [-1, 1] with density 1/2.
        let n = 200_000;
        let mut gram = vec![0.0; (deg + 1) * (deg + 1)];
        for k in 0..n {
            let z = -1.0 + (k as f64 + 0.5) * 2.0 / n as f64;
            Germ::Legendre.values(z, &mut v);
            for a in 0..=deg {
                for b in 0..=deg {
                    gram[a * (deg + 1) + b] += v[a] * v[b] / n as f64;
                }
            }
        }
        for a in 0..=deg {
            for b in 0..=deg {
                let want = if a == b { 1.0 } else { 0.0 };
                assert!(
                    (gram[a * (deg + 1) + b] - want).abs() < 1e-6,
                    "Legendre {a},{b}"
                );
            }
        }
        // Hermite: midpoint rule on [-12, 12] against the normal density.
        let mut gram = vec![0.0; (deg + 1) * (deg + 1)];
        let h = 24.0 / n as f64;
        for k in 0..n {
            let z = -12.0 + (k as f64 + 0.5) * h;
            let w = h * (-0.5 * z * z).exp() / (2.0 * std::f64::consts::PI).sqrt();
            Germ::Hermite.values(z, &mut v);
            for a in 0..=deg {
                for b in 0..=deg {
                    gram[a * (deg + 1) + b] += v[a] * v[b] * w;
                }
            }
        }
        for a in 0..=deg {
            for b in 0..=deg {
                let want = if a == b { 1.0 } else { 0.0 };
                assert!(
                    (gram[a * (deg + 1) + b] - want).abs() < 1e-9,
                    "Hermite {a},{b}"
                );
            }
        }
    }
}
