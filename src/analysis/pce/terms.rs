//! Candidate terms of an expansion: multi-indices `alpha` (one degree per factor) of total
//! degree at most `p` whose q-quasi-norm `(sum alpha_i^q)^(1/q)` is at most `p` (hyperbolic
//! truncation, Blatman & Sudret 2011: `q = 1` is the full total-degree set, a smaller `q` keeps
//! fewer high-order interactions).

/// One term's degree in each factor.
pub type MultiIndex = Vec<u8>;

/// Slack on the quasi-norm comparison so that terms on the boundary (`q = 1`, or `alpha` with
/// one non-zero degree) are kept whatever the rounding of the powers.
const NORM_SLACK: f64 = 1e-9;

/// The candidate terms in graded order (by total degree, then lexicographically with the
/// first factor's degree largest), the constant term first.
pub fn candidates(dim: usize, degree: usize, q: f64) -> Vec<MultiIndex> {
    let mut out = Vec::new();
    for total in 0..=degree {
        let mut alpha = vec![0u8; dim];
        fill(&mut alpha, 0, total, degree, q, &mut out);
    }
    out
}

fn fill(alpha: &mut [u8], i: usize, left: usize, degree: usize, q: f64, out: &mut Vec<MultiIndex>) {
    if i + 1 == alpha.len() {
        alpha[i] = left as u8;
        if quasi_norm(alpha, q) <= degree as f64 * (1.0 + NORM_SLACK) {
            out.push(alpha.to_vec());
        }
        alpha[i] = 0;
        return;
    }
    for a in (0..=left).rev() {
        alpha[i] = a as u8;
        // Degrees only add to the quasi-norm: prune a prefix already outside it.
        if quasi_norm(&alpha[..=i], q) <= degree as f64 * (1.0 + NORM_SLACK) {
            fill(alpha, i + 1, left - a, degree, q, out);
        }
    }
    alpha[i] = 0;
}

fn quasi_norm(alpha: &[u8], q: f64) -> f64 {
    alpha
        .iter()
        .filter(|&&a| a > 0)
        .map(|&a| (a as f64).powf(q))
        .sum::<f64>()
        .powf(1.0 / q)
}

#[cfg(test)]
mod tests {
    use super::candidates;

    /// Truth: the full total-degree set has C(d + p, p) terms; for q < 1, the count of a brute
    /// enumeration of every alpha in {0..p}^d by the definition.
    #[test]
    fn counts_match_brute_force() {
        let pow = |b: usize, e: usize| b.pow(e as u32);
        fn binomial(n: usize, k: usize) -> usize {
            (1..=k).fold(1, |acc, i| acc * (n + 1 - i) / i)
        }
        for (d, p) in [(1, 7), (3, 5), (6, 4), (8, 3)] {
            assert_eq!(
                candidates(d, p, 1.0).len(),
                binomial(d + p, p),
                "d {d} p {p}"
            );
        }
        for (d, p, q) in [(3, 5, 0.5), (4, 6, 0.75), (6, 8, 0.6)] {
            let brute = (0..pow(p + 1, d))
                .filter(|code| {
                    let alpha: Vec<usize> =
                        (0..d).map(|i| code / pow(p + 1, i) % (p + 1)).collect();
                    let norm: f64 = alpha
                        .iter()
                        .map(|&a| (a as f64).powf(q))
                        .sum::<f64>()
                        .powf(1.0 / q);
                    alpha.iter().sum::<usize>() <= p && norm <= p as f64 * (1.0 + 1e-9)
                })
                .count();
            assert_eq!(candidates(d, p, q).len(), brute, "d {d} p {p} q {q}");
        }
        let c = candidates(3, 2, 1.0);
        assert_eq!(c[0], vec![0, 0, 0]);
        assert_eq!(c[1], vec![1, 0, 0]);
        assert_eq!(c[4], vec![2, 0, 0]);
    }
}
