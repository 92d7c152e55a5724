//! Composite Gauss-Legendre quadrature over a link, for the modal integrals and the shape
//! functions' norms.

use std::sync::OnceLock;

/// Gauss-Legendre panels per link and nodes per panel. The integrands are entire functions
/// (products of exp, sin, cos of b x/L with b <= 17.3); 4 x 12 nodes reproduce the closed forms
/// to ~1e-14 (tests/model_modes.rs) and the reference to round-off (tests/model_reference.rs).
const PANELS: usize = 4;
const NODES: usize = 12;

/// Quadrature nodes (m) and weights on [0, length].
pub(super) fn nodes_on(length: f64) -> impl Iterator<Item = (f64, f64)> {
    let panel = length / PANELS as f64;
    (0..PANELS).flat_map(move |p| {
        let centre = (p as f64 + 0.5) * panel;
        gauss_legendre()
            .iter()
            .map(move |&(x, w)| (centre + 0.5 * panel * x, 0.5 * panel * w))
    })
}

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
    nodes_on(length).map(|(x, w)| w * f(x)).sum()
}
