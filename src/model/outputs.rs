//! The simulation's outputs and the continuous-time maximum search over the dense output.

use serde::Serialize;

/// Outputs of one simulation, SI units.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct ArmOutputs {
    /// Vibration energy: integral over [0, T + Ts] of |d|^2 dt, m^2 s.
    pub ve: f64,
    /// Maximum deflection: max |d| over [0, T + Ts], m.
    pub md: f64,
    /// Residual vibration: max |d| over [T, T + Ts], m.
    pub residual: f64,
    /// [max |tau1|, max |tau2|], N m (both one-sided values at acceleration jumps).
    pub peak_torque: [f64; 2],
    /// Arm mass (links + lumped masses), kg.
    pub mass: f64,
    /// md > 5% of (L1 + L2): outside small-deflection theory (information, not an error).
    pub small_deflection_exceeded: bool,
}

/// Fraction of the running maximum above which a step's samples trigger a refined search.
/// With the step sizes the error control gives, |d|^2 varies by far less than 2% between
/// samples a quarter step apart, so a maximum above the running one cannot hide below it.
const REFINE_THRESHOLD: f64 = 0.98;
/// Golden-section iterations: bracket 0.5 shrinks to ~1e-7 of a step.
const GOLDEN_ITERATIONS: usize = 32;

/// Running continuous-time maximum of g(theta) = |d|^2 over accepted steps.
#[derive(Clone, Copy, Debug, Default)]
pub struct PeakSearch {
    /// Running maximum of |d|^2, m^2.
    pub max_squared: f64,
}

impl PeakSearch {
    /// Updates the maximum with one step: g at theta = 0, 1/4, 1/2, 3/4, 1 (g0 and g1 given), then
    /// golden-section refinement around the best sample when it comes near the running maximum.
    pub fn observe(&mut self, g0: f64, g1: f64, g: impl Fn(f64) -> f64) {
        let mut best = (0.0, g0);
        if g1 > best.1 {
            best = (1.0, g1);
        }
        for theta in [0.25, 0.5, 0.75] {
            let value = g(theta);
            if value > best.1 {
                best = (theta, value);
            }
        }
        if best.1 >= REFINE_THRESHOLD * self.max_squared && best.1 > 0.0 {
            let (mut a, mut b) = ((best.0 - 0.25).max(0.0), (best.0 + 0.25).min(1.0));
            let ratio = 0.5 * (5f64.sqrt() - 1.0);
            let mut c = b - ratio * (b - a);
            let mut d = a + ratio * (b - a);
            let (mut gc, mut gd) = (g(c), g(d));
            for _ in 0..GOLDEN_ITERATIONS {
                if gc > gd {
                    b = d;
                    d = c;
                    gd = gc;
                    c = b - ratio * (b - a);
                    gc = g(c);
                } else {
                    a = c;
                    c = d;
                    gc = gd;
                    d = a + ratio * (b - a);
                    gd = g(d);
                }
            }
            best.1 = best.1.max(gc).max(gd);
        }
        self.max_squared = self.max_squared.max(best.1);
    }

    /// The maximum of |d|, m.
    pub fn max(&self) -> f64 {
        self.max_squared.sqrt()
    }
}
