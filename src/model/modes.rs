//! Clamped-free (cantilever) Euler-Bernoulli mode shapes, unnormalised as in the issue:
//! phi_j(x) = cosh(b x/L) - cos(b x/L) - s_j (sinh(b x/L) - sin(b x/L)), so phi_j(L) = 2 (-1)^(j+1).

/// Most modes per link the model supports.
pub const MAX_MODES: usize = 6;

/// The j-th (1-based) root of 1 + cos b cosh b = 0, found by bisection on the well-scaled form
/// cos b + 1/cosh b = 0 in a bracket around (j - 1/2) pi, then polished by Newton.
pub fn cantilever_root(j: usize) -> f64 {
    assert!(j >= 1, "mode numbers start at 1");
    let f = |b: f64| b.cos() + 1.0 / b.cosh();
    let centre = (j as f64 - 0.5) * std::f64::consts::PI;
    let lo = centre - 1.0;
    let mut b = bisect(&f, lo, centre + 1.0, f(lo));
    for _ in 0..3 {
        let derivative = -b.sin() - b.tanh() / b.cosh();
        let step = f(b) / derivative;
        if step.is_finite() && step.abs() < 1e-6 {
            b -= step;
        }
    }
    b
}

/// One cantilever mode shape on a link of length L, evaluated in a cancellation-free form:
/// cosh - s sinh = e^(-b xi) + (1 - s) sinh, with 1 - s computed directly (s -> 1 fast with j).
#[derive(Clone, Copy, Debug)]
pub struct ModeShape {
    /// Root b_j (dimensionless).
    pub beta: f64,
    /// s_j = (cosh b + cos b) / (sinh b + sin b).
    pub s: f64,
    /// 1 - s_j, computed without cancellation.
    pub one_minus_s: f64,
    /// Link length, m.
    pub length: f64,
}

impl ModeShape {
    pub fn new(j: usize, length: f64) -> ModeShape {
        let beta = cantilever_root(j);
        let denominator = beta.sinh() + beta.sin();
        // 1 - s = (sinh b - cosh b + sin b - cos b) / (sinh b + sin b), sinh - cosh = -e^(-b).
        let one_minus_s = (-(-beta).exp() + beta.sin() - beta.cos()) / denominator;
        ModeShape {
            beta,
            s: 1.0 - one_minus_s,
            one_minus_s,
            length,
        }
    }

    /// Deflection shape phi(x), dimensionless; x in m.
    pub fn value(&self, x: f64) -> f64 {
        let z = self.beta * x / self.length;
        (-z).exp() - z.cos() + self.s * z.sin() + self.one_minus_s * z.sinh()
    }

    /// Slope phi'(x), 1/m.
    pub fn slope(&self, x: f64) -> f64 {
        let k = self.beta / self.length;
        let z = k * x;
        k * (-(-z).exp() + z.sin() + self.s * z.cos() + self.one_minus_s * z.cosh())
    }

    /// Curvature phi''(x), 1/m^2.
    pub fn curvature(&self, x: f64) -> f64 {
        let k = self.beta / self.length;
        let z = k * x;
        k * k * ((-z).exp() + z.cos() - self.s * z.sin() + self.one_minus_s * z.sinh())
    }
}

/// Bisection of a sign change of `f` in [lo, hi] (`f_lo` = f(lo)) down to round-off.
pub(crate) fn bisect(f: &impl Fn(f64) -> f64, mut lo: f64, mut hi: f64, f_lo: f64) -> f64 {
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if (f(mid) > 0.0) == (f_lo > 0.0) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}
