//! Exact planar kinematics of one inextensible link: a Gauss-Legendre rule on [0, L] with its
//! cumulative-integration matrix, so that positions r(s) = int_0^s (cos psi, sin psi) ds' at the
//! nodes follow from the cross-section angles psi at the nodes alone.
//!
//! The rule is one spectral panel of K Gauss-Legendre nodes. The cumulative matrix integrates the
//! degree K - 1 interpolant of the nodal values from 0 to each node, so positions and Jacobians at
//! the nodes are exact whenever the integrand (cos psi, sin psi) (times a shape slope, for a
//! Jacobian) is a polynomial of degree < K; the full-length row is the Gauss rule itself (exact to
//! degree 2K - 1). Everything here runs once per design, on the stack (no heap).

// Node, link and coordinate indices as in the equations (and fixed-size loops the compiler
// unrolls and vectorises).
#![allow(clippy::needless_range_loop)]

/// Gauss-Legendre nodes (ascending) and weights on [-1, 1], by Newton on the Legendre recurrence.
pub fn gauss_legendre<const K: usize>() -> ([f64; K], [f64; K]) {
    let mut nodes = [0.0; K];
    let mut weights = [0.0; K];
    let n = K as f64;
    for i in 0..K {
        // Ascending initial guesses -cos(pi (i + 3/4) / (K + 1/2)).
        let mut x = -(std::f64::consts::PI * (i as f64 + 0.75) / (n + 0.5)).cos();
        let mut derivative = 1.0;
        for _ in 0..100 {
            let (p, dp) = legendre_and_derivative(K, x);
            derivative = dp;
            let step = p / dp;
            x -= step;
            if step.abs() < 1e-16 {
                break;
            }
        }
        let (_, dp) = legendre_and_derivative(K, x);
        if dp.is_finite() {
            derivative = dp;
        }
        nodes[i] = x;
        weights[i] = 2.0 / ((1.0 - x * x) * derivative * derivative);
    }
    (nodes, weights)
}

/// P_n(x) and P_n'(x) (|x| < 1).
fn legendre_and_derivative(n: usize, x: f64) -> (f64, f64) {
    let (mut p0, mut p1) = (1.0, x);
    if n == 0 {
        return (1.0, 0.0);
    }
    for k in 2..=n {
        let p2 = ((2 * k - 1) as f64 * x * p1 - (k - 1) as f64 * p0) / k as f64;
        p0 = p1;
        p1 = p2;
    }
    (p1, n as f64 * (x * p1 - p0) / (x * x - 1.0))
}

/// A K-node Gauss-Legendre rule on one link [0, L] and its cumulative-integration matrix.
#[derive(Clone, Copy, Debug)]
pub struct LinkRule<const K: usize> {
    /// Link length L, m.
    pub length: f64,
    /// Nodes s_k in (0, L), ascending, m.
    pub nodes: [f64; K],
    /// Weights w_k (sum L), m: int_0^L f ds ~ sum_k w_k f(s_k).
    pub weights: [f64; K],
    /// cumulative[i][k], m: int_0^(s_i) f ds ~ sum_k cumulative[i][k] f(s_k), exact for
    /// polynomials f of degree < K.
    pub cumulative: [[f64; K]; K],
    /// Weights on [-1, 1].
    unit_weights: [f64; K],
    /// Nodes on [-1, 1].
    unit_nodes: [f64; K],
    /// Rows of the discrete Legendre transform for the two highest degrees K - 2 and K - 1:
    /// a_m = sum_k tail[.][k] f(s_k), dimensionless.
    tail: [[f64; K]; 2],
}

impl<const K: usize> LinkRule<K> {
    /// The rule on [0, length], m.
    pub fn new(length: f64) -> LinkRule<K> {
        const { assert!(K >= 2) };
        let (unit_nodes, unit_weights) = gauss_legendre::<K>();
        let mut rule = LinkRule {
            length,
            nodes: std::array::from_fn(|k| 0.5 * length * (unit_nodes[k] + 1.0)),
            weights: std::array::from_fn(|k| 0.5 * length * unit_weights[k]),
            cumulative: [[0.0; K]; K],
            unit_weights,
            unit_nodes,
            tail: [[0.0; K]; 2],
        };
        for i in 0..K {
            rule.cumulative[i] = rule.cumulative_row(rule.nodes[i]);
        }
        for k in 0..K {
            let x = unit_nodes[k];
            let (mut p_prev, mut p) = (1.0, x);
            for m in 1..K - 1 {
                let p_next = ((2 * m + 1) as f64 * x * p - m as f64 * p_prev) / (m + 1) as f64;
                p_prev = p;
                p = p_next;
            }
            // p_prev = P_(K-2)(x), p = P_(K-1)(x).
            for (row, (degree, value)) in [(K - 2, p_prev), (K - 1, p)].into_iter().enumerate() {
                rule.tail[row][k] = 0.5 * (2 * degree + 1) as f64 * unit_weights[k] * value;
            }
        }
        rule
    }

    /// Resolution of a unit tangent field (cos psi, sin psi) sampled at the nodes: the size of its
    /// two highest Legendre coefficients, sqrt(|a_(K-2)|^2 + |a_(K-1)|^2) (dimensionless; the
    /// field itself has size 1). Spectral coefficients of a smooth field decay geometrically, so
    /// this tail bounds what the degree K - 1 interpolant misses: the relative error of the
    /// positions and Jacobians.
    pub fn tail(&self, cos: &[f64; K], sin: &[f64; K]) -> f64 {
        let mut sum = 0.0;
        for row in &self.tail {
            let (mut a, mut b) = (0.0, 0.0);
            for k in 0..K {
                a += row[k] * cos[k];
                b += row[k] * sin[k];
            }
            sum += a * a + b * b;
        }
        sum.sqrt()
    }

    /// The row r(s), m, with int_0^s f ds' ~ sum_k r_k f(s_k) for s in [0, L]: the integral of the
    /// degree K - 1 interpolant of the nodal values. The interpolant is expanded in Legendre
    /// polynomials, f = sum_m a_m P_m with a_m = (2m + 1)/2 sum_k w_k P_m(x_k) f_k (exact for
    /// degree < K), and int_(-1)^x P_0 = x + 1, int_(-1)^x P_m = (P_(m+1) - P_(m-1))/(2m + 1).
    pub fn cumulative_row(&self, s: f64) -> [f64; K] {
        let x = 2.0 * s / self.length - 1.0;
        // I_m(x) for m < K, by the Legendre recurrence up to degree K.
        let mut integral = [0.0; K];
        integral[0] = x + 1.0;
        let (mut p_prev, mut p) = (1.0, x);
        for m in 1..K {
            let p_next = ((2 * m + 1) as f64 * x * p - m as f64 * p_prev) / (m + 1) as f64;
            integral[m] = (p_next - p_prev) / (2 * m + 1) as f64;
            p_prev = p;
            p = p_next;
        }
        let mut row = [0.0; K];
        for (k, slot) in row.iter_mut().enumerate() {
            let xk = self.unit_nodes[k];
            let (mut q_prev, mut q) = (1.0, xk);
            let mut sum = 0.5 * integral[0];
            for (m, value) in integral.iter().enumerate().skip(1) {
                sum += 0.5 * (2 * m + 1) as f64 * q * value;
                let q_next = ((2 * m + 1) as f64 * xk * q - m as f64 * q_prev) / (m + 1) as f64;
                q_prev = q;
                q = q_next;
            }
            *slot = 0.5 * self.length * self.unit_weights[k] * sum;
        }
        row
    }

    /// Positions r(s_k) at the nodes and the tip r(L), m, of a link whose root is at the origin,
    /// from the cross-section angles psi(s_k), rad.
    pub fn positions(&self, angle: &[f64; K]) -> ([[f64; 2]; K], [f64; 2]) {
        let tangent: [[f64; 2]; K] = std::array::from_fn(|k| {
            let (s, c) = angle[k].sin_cos();
            [c, s]
        });
        let mut nodes = [[0.0; 2]; K];
        for (i, point) in nodes.iter_mut().enumerate() {
            for k in 0..K {
                point[0] += self.cumulative[i][k] * tangent[k][0];
                point[1] += self.cumulative[i][k] * tangent[k][1];
            }
        }
        let mut tip = [0.0; 2];
        for k in 0..K {
            tip[0] += self.weights[k] * tangent[k][0];
            tip[1] += self.weights[k] * tangent[k][1];
        }
        (nodes, tip)
    }

    /// Position r(s), m, at any s in [0, L] (the integrated interpolant; for plots and tests).
    pub fn point(&self, s: f64, angle: &[f64; K]) -> [f64; 2] {
        let row = self.cumulative_row(s);
        let mut r = [0.0; 2];
        for k in 0..K {
            let (sn, c) = angle[k].sin_cos();
            r[0] += row[k] * c;
            r[1] += row[k] * sn;
        }
        r
    }
}
