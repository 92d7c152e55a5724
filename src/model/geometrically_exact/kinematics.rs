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

/// Unit tangents (cos psi_k, sin psi_k) of the node angles, rad, and cos psi_k - 1 without
/// cancellation near psi_k = 0 (for the deviation from the straight link): the right-hand side's one
/// transcendental. libm's `sin_cos` per node was a sixth of the geometrically exact prescribed
/// drive (perf, issue 14): a call per node that the compiler can neither inline nor vectorise.
/// Here the node loop is branch-free, so the K nodes go through the vector units together:
/// reduction by pi/2 (Cody-Waite, two-part pi/2, exact n from the 1.5 2^52 shift) and FreeBSD
/// msun's minimax kernels __kernel_sin / __kernel_cos on |y| <= pi/4 (error < 1 ulp, the
/// coefficients of the `libm` crate's `k_sin` / `k_cos`), the quadrant applied by bit selects.
/// Absolute error below 1 ulp of 1 plus 2e-21 |psi| / (pi/2) (the dropped third part of pi/2),
/// so the tangents agree with `sin_cos` to rounding at any curl; angles beyond 1e3 rad (links
/// wound 150 times) and non-finite ones take `sin_cos` itself. cos psi - 1 is the kernel's own
/// -y^2/2 + y^4 r(y^2) for n = 0 mod 4 (no division, unlike -sin^2 / (1 + cos); relative accuracy
/// of a few ulp on |psi| <= pi/4); elsewhere |cos psi - 1| > 0.29 and the subtraction is exact
/// to rounding.
///
/// The kernel's 64-bit integer selects have no SSE2 vector form, so on x86-64 CPUs with AVX2
/// the same kernel runs compiled for AVX2 (std's runtime detection; the operations and their
/// order are the same, and Rust never contracts a * b + c into an FMA, so the results are
/// identical bit for bit, `avx2_kernel_is_the_portable_kernel_bit_for_bit`). Measured: a
/// geometrically exact right-hand side 13 % faster (mid design, 509 -> 437 ns), and the whole
/// shipped korayem2013 study 7-9 % faster with the same report (docs/performance.md), which is
/// why this one architecture-specific path is kept.
#[inline]
pub fn unit_tangents<const K: usize>(angle: &[f64; K]) -> ([f64; K], [f64; K], [f64; K]) {
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2 (detected just above).
        return unsafe { unit_tangents_avx2(angle) };
    }
    unit_tangents_portable(angle)
}

/// [`unit_tangents`] compiled for AVX2; call only where the CPU has it.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn unit_tangents_avx2<const K: usize>(angle: &[f64; K]) -> ([f64; K], [f64; K], [f64; K]) {
    unit_tangents_portable(angle)
}

/// [`unit_tangents`] for the target's baseline vector units (SSE2 on x86-64).
#[inline(always)]
fn unit_tangents_portable<const K: usize>(angle: &[f64; K]) -> ([f64; K], [f64; K], [f64; K]) {
    // 2/pi, the shift 1.5 2^52 that rounds to an integer, and pi/2 = PIO2_1 + PIO2_1T with
    // PIO2_1 of 33 bits (n PIO2_1 exact for |n| < 2^20).
    const INV_PIO2: f64 = 6.366_197_723_675_813_824_33e-1;
    const TO_INT: f64 = 1.5 / f64::EPSILON;
    const PIO2_1: f64 = 1.570_796_326_734_125_614_17;
    const PIO2_1T: f64 = 6.077_100_506_506_192_249_32e-11;
    const S1: f64 = -1.666_666_666_666_663_243_48e-1;
    const S2: f64 = 8.333_333_333_322_489_461_24e-3;
    const S3: f64 = -1.984_126_982_985_794_931_34e-4;
    const S4: f64 = 2.755_731_370_707_006_767_89e-6;
    const S5: f64 = -2.505_076_025_340_686_341_95e-8;
    const S6: f64 = 1.589_690_995_211_550_102_21e-10;
    const C1: f64 = 4.166_666_666_666_660_190_37e-2;
    const C2: f64 = -1.388_888_888_887_410_957_49e-3;
    const C3: f64 = 2.480_158_728_947_672_941_78e-5;
    const C4: f64 = -2.755_731_435_139_066_330_35e-7;
    const C5: f64 = 2.087_572_321_298_174_827_90e-9;
    const C6: f64 = -1.135_964_755_778_819_482_65e-11;
    const LIMIT: f64 = 1e3;
    let mut cos = [0.0; K];
    let mut sin = [0.0; K];
    let mut cos_minus_one = [0.0; K];
    let mut wide = false;
    for k in 0..K {
        let x = angle[k];
        let shifted = x * INV_PIO2 + TO_INT;
        // The low bits of the shifted mantissa are n mod 4 (two's complement for n < 0).
        let quadrant = shifted.to_bits();
        let n = shifted - TO_INT;
        let y = (x - n * PIO2_1) - n * PIO2_1T;
        let z = y * y;
        let w = z * z;
        let r = S2 + z * (S3 + z * S4) + z * w * (S5 + z * S6);
        let s = y + z * y * (S1 + z * r);
        let rc = z * (C1 + z * (C2 + z * C3)) + w * w * (C4 + z * (C5 + z * C6));
        let half = 0.5 * z;
        let one_minus_half = 1.0 - half;
        let c = one_minus_half + (((1.0 - one_minus_half) - half) + z * rc);
        // Quadrant n: (sin, cos) = (s, c), (c, -s), (-s, -c), (-c, s).
        let swap = 0u64.wrapping_sub(quadrant & 1);
        let (sb, cb) = (s.to_bits(), c.to_bits());
        sin[k] = f64::from_bits(((sb & !swap) | (cb & swap)) ^ ((quadrant & 2) << 62));
        cos[k] =
            f64::from_bits(((cb & !swap) | (sb & swap)) ^ ((quadrant.wrapping_add(1) & 2) << 62));
        cos_minus_one[k] = if quadrant & 3 == 0 {
            -half + z * rc
        } else {
            cos[k] - 1.0
        };
        wide |= !(x.abs() <= LIMIT);
    }
    if wide {
        for k in 0..K {
            if !(angle[k].abs() <= LIMIT) {
                (sin[k], cos[k]) = angle[k].sin_cos();
                cos_minus_one[k] = if cos[k] > 0.0 {
                    -sin[k] * sin[k] / (1.0 + cos[k])
                } else {
                    cos[k] - 1.0
                };
            }
        }
    }
    (cos, sin, cos_minus_one)
}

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
    /// `cumulative[i][k]`, m: int_0^(s_i) f ds ~ sum_k `cumulative[i][k]` f(s_k), exact for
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The AVX2 build of the kernel against the portable one (the truth: the same operations
    /// compiled for SSE2): equal bit for bit, signs of zero and NaN payloads included, over
    /// several turns of curl, the quadrant boundaries, tiny, huge and non-finite angles, so that
    /// a report does not depend on the CPU it was computed on. Skipped (says so) without AVX2.
    #[test]
    fn avx2_kernel_is_the_portable_kernel_bit_for_bit() {
        #[cfg(target_arch = "x86_64")]
        {
            if !std::is_x86_feature_detected!("avx2") {
                eprintln!("no AVX2 on this CPU: only the portable kernel runs, nothing to compare");
                return;
            }
            let mut angles: Vec<f64> = (-50_000..=50_000).map(|i| i as f64 * 7.77e-4).collect();
            for k in -64..=64 {
                let x = k as f64 * std::f64::consts::FRAC_PI_4;
                angles.extend([x, x.next_up(), x.next_down()]);
            }
            angles.extend([0.0, -0.0, 1e-300, -3e-9, 999.9, 1e3 + 1.0, -5e7, 1e300]);
            angles.extend([f64::INFINITY, f64::NEG_INFINITY, f64::NAN]);
            let bits =
                |t: ([f64; 8], [f64; 8], [f64; 8])| [t.0, t.1, t.2].map(|v| v.map(f64::to_bits));
            let mut compared = 0;
            for chunk in angles.chunks(8) {
                let mut a = [0.0; 8];
                a[..chunk.len()].copy_from_slice(chunk);
                // SAFETY: AVX2 was detected above.
                let wide = unsafe { unit_tangents_avx2(&a) };
                assert_eq!(bits(wide), bits(unit_tangents_portable(&a)), "angles {a:?}");
                compared += chunk.len();
            }
            assert_eq!(compared, angles.len());
        }
    }

    /// `unit_tangents` against libm's `sin_cos` (an independent implementation): both are within
    /// 1 ulp of the true values (< 1 ulp of 1 = 2.2e-16 in absolute terms), so they differ by at
    /// most 2 ulp of 1 over several turns of curl, both signs, the quadrant boundaries k pi/4
    /// and tiny angles; beyond the reduction's range and for non-finite angles they are equal.
    #[test]
    fn unit_tangents_match_sin_cos_to_rounding() {
        let mut angles = Vec::new();
        for i in -40_000..=40_000 {
            angles.push(i as f64 * 1.2345e-3);
        }
        for k in -64..=64 {
            let x = k as f64 * std::f64::consts::FRAC_PI_4;
            angles.extend([x, x.next_up(), x.next_down()]);
        }
        angles.extend([0.0, -0.0, 1e-300, -3e-9, 999.9, -999.9]);
        let mut worst: f64 = 0.0;
        let mut worst_relative: f64 = 0.0;
        let mut worst_cos_minus_one: f64 = 0.0;
        for chunk in angles.chunks(8) {
            let mut a = [0.0; 8];
            a[..chunk.len()].copy_from_slice(chunk);
            let (c, s, cm1) = unit_tangents(&a);
            for k in 0..8 {
                let (sr, cr) = a[k].sin_cos();
                worst = worst.max((s[k] - sr).abs()).max((c[k] - cr).abs());
                // cos - 1 on |psi| <= pi/4 (a nearly straight link, where it is O(psi^2)):
                // relative to its size, against -2 sin^2(psi/2) (libm; free of cancellation).
                // Elsewhere in absolute terms against libm's cos - 1: both cosines within 1 ulp
                // of 1 and one rounding of a difference of size <= 2 on each side, <= 4 eps
                // (near psi = 2 pi k, k != 0, the relative error is that of the reduced
                // argument: an absolute 1e-30).
                if a[k].abs() <= std::f64::consts::FRAC_PI_4 {
                    let half = (0.5 * a[k]).sin();
                    let reference = -2.0 * half * half;
                    if reference != 0.0 {
                        worst_relative =
                            worst_relative.max((cm1[k] - reference).abs() / reference.abs());
                    }
                } else {
                    worst_cos_minus_one = worst_cos_minus_one.max((cm1[k] - (cr - 1.0)).abs());
                }
            }
        }
        assert!(worst <= 2.0 * f64::EPSILON, "largest difference {worst:e}");
        assert!(
            worst_cos_minus_one <= 4.0 * f64::EPSILON,
            "largest difference of cos - 1 {worst_cos_minus_one:e}"
        );
        // A few roundings on each side (the kernel's polynomial; sin, the square and the
        // product of the reference).
        assert!(
            worst_relative <= 8.0 * f64::EPSILON,
            "largest relative difference of cos - 1 {worst_relative:e}"
        );
        let special = [
            1e3 + 1.0,
            -5e7,
            f64::INFINITY,
            f64::NAN,
            3.0,
            0.5,
            -0.5,
            2.0,
        ];
        let (c, s, _) = unit_tangents(&special);
        for k in 0..3 {
            let (sr, cr) = special[k].sin_cos();
            assert!(s[k] == sr || (s[k].is_nan() && sr.is_nan()));
            assert!(c[k] == cr || (c[k].is_nan() && cr.is_nan()));
        }
        assert!(s[3].is_nan() && c[3].is_nan());
    }
}
