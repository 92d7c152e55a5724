//! Rank correlation, for the direction in which a factor moves an output.

use statrs::statistics::{Data, OrderStatistics, RankTieBreaker, Statistics};

/// Spearman's rank correlation of `x` and `y` (ties take their average rank); NaN for fewer
/// than two pairs or a constant input.
pub fn spearman(x: &[f64], y: &[f64]) -> f64 {
    assert_eq!(x.len(), y.len(), "spearman: one y per x");
    if x.len() < 2 {
        return f64::NAN;
    }
    let rx = Data::new(x.to_vec()).ranks(RankTieBreaker::Average);
    let ry = Data::new(y.to_vec()).ranks(RankTieBreaker::Average);
    let cov = rx.iter().covariance(ry.iter());
    cov / (rx.iter().std_dev() * ry.iter().std_dev())
}

#[cfg(test)]
mod tests {
    use super::spearman;

    #[test]
    fn monotone_and_hand_values() {
        // Any strictly increasing map has rank correlation 1; decreasing -1.
        let x = [0.1, 0.5, 0.2, 0.9, 0.3];
        let up: Vec<f64> = x.iter().map(|v: &f64| v.exp()).collect();
        let down: Vec<f64> = x.iter().map(|v| -v.powi(3)).collect();
        assert!((spearman(&x, &up) - 1.0).abs() < 1e-12);
        assert!((spearman(&x, &down) + 1.0).abs() < 1e-12);
        // Hand value: ranks x = 1..4, y ranks 2,1,4,3: d^2 sum = 4, rho = 1 - 6*4/(4*15) = 0.6.
        assert!((spearman(&[1.0, 2.0, 3.0, 4.0], &[2.0, 1.0, 4.0, 3.0]) - 0.6).abs() < 1e-12);
    }
}
