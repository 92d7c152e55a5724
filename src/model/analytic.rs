//! Analytic test functions with known Sobol indices, so a user can validate the engine on
//! known answers with the same command that runs the arm.

/// Ishigami and Homma (1990): sin x1 + a sin^2 x2 + b x3^4 sin x1, x_i ~ U(-pi, pi).
pub fn ishigami(x: &[f64], a: f64, b: f64) -> f64 {
    x[0].sin() + a * x[1].sin().powi(2) + b * x[2].powi(4) * x[0].sin()
}

/// Sobol's G function: prod (|4 x_i - 2| + a_i) / (1 + a_i), x_i ~ U(0, 1).
pub fn g_function(x: &[f64], a: &[f64]) -> f64 {
    x.iter()
        .zip(a)
        .map(|(xi, ai)| ((4.0 * xi - 2.0).abs() + ai) / (1.0 + ai))
        .product()
}

/// A linear additive model: sum c_i x_i.
pub fn linear(x: &[f64], coefficients: &[f64]) -> f64 {
    x.iter().zip(coefficients).map(|(xi, ci)| xi * ci).sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hand_values() {
        // Hand evaluation: x = (pi/2, pi/2, 1) gives 1 + a + b.
        let h = std::f64::consts::FRAC_PI_2;
        assert!((ishigami(&[h, h, 1.0], 7.0, 0.1) - 8.1).abs() < 1e-12);
        // |4*0.5-2| = 0, so each factor is a/(1+a).
        assert!((g_function(&[0.5, 0.5], &[1.0, 3.0]) - 0.5 * 0.75).abs() < 1e-15);
        assert_eq!(linear(&[1.0, 2.0], &[3.0, -1.0]), 1.0);
    }
}
