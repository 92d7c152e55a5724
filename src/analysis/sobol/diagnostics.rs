//! Intervals from bootstrap replicates, and the consistency checks reported with the indices.

use super::{Checks, Estimate, SobolIndices};
use crate::sampling::Layout;

/// Half-width above which an interval is too wide to rank factors: a hint that N is too small.
const WIDE_HALF_WIDTH: f64 = 0.05;

/// Quantile `p` of sorted `x`, linear interpolation between order statistics (NumPy's default).
fn percentile(x: &[f64], p: f64) -> f64 {
    let h = (x.len() - 1) as f64 * p;
    let lo = h.floor() as usize;
    let hi = (lo + 1).min(x.len() - 1);
    x[lo] + (h - lo as f64) * (x[hi] - x[lo])
}

/// Percentile interval and SALib half-width of the finite values of `reps`.
fn interval(value: f64, mut reps: Vec<f64>, confidence: f64, z: f64) -> Estimate {
    reps.retain(|v| v.is_finite());
    if reps.len() < 2 {
        return Estimate {
            value,
            ci_low: f64::NAN,
            ci_high: f64::NAN,
            half_width: f64::NAN,
        };
    }
    let n = reps.len() as f64;
    let mean = reps.iter().sum::<f64>() / n;
    let sd = (reps.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / (n - 1.0)).sqrt();
    reps.sort_by(f64::total_cmp);
    let tail = (1.0 - confidence) / 2.0;
    Estimate {
        value,
        ci_low: percentile(&reps, tail),
        ci_high: percentile(&reps, 1.0 - tail),
        half_width: z * sd,
    }
}

/// Builds the result of one output from its point estimates `point` and replicates `reps`
/// (resample-major, `point.len()` values each), both ordered `[S_i.., ST_i.., S_jk..]`.
#[allow(clippy::too_many_arguments)]
pub(super) fn assemble(
    layout: &Layout,
    mean: f64,
    std: f64,
    rows: usize,
    point: &[f64],
    reps: &[f64],
    confidence: f64,
    z: f64,
    names: &[&str],
) -> SobolIndices {
    let (d, m) = (layout.dim, point.len());
    // Warnings name factors by their names when known, else by 1-based position.
    let label = |i: usize| -> String {
        names
            .get(i)
            .map_or_else(|| format!("factor {}", i + 1), |n| n.to_string())
    };
    let start_label = |i: usize| -> String {
        names
            .get(i)
            .map_or_else(|| format!("Factor {}", i + 1), |n| n.to_string())
    };
    let resamples = reps.len() / m;
    let column = |f: &dyn Fn(&[f64]) -> f64| -> Vec<f64> { reps.chunks_exact(m).map(f).collect() };
    let est = |q: usize| interval(point[q], column(&|r| r[q]), confidence, z);
    let first_order: Vec<Estimate> = (0..d).map(est).collect();
    let total_order: Vec<Estimate> = (0..d).map(|i| est(d + i)).collect();
    let pairs: Vec<(usize, usize)> = (0..d)
        .flat_map(|i| (i + 1..d).map(move |j| (i, j)))
        .collect();
    let second_order = layout.second_order.then(|| {
        pairs
            .iter()
            .enumerate()
            .map(|(p, &(i, j))| (i, j, est(2 * d + p)))
            .collect::<Vec<_>>()
    });

    let mut warnings = Vec::new();
    let level = format!("{:.0}%", confidence * 100.0);
    let bad = reps
        .chunks_exact(m)
        .filter(|r| r.iter().any(|v| !v.is_finite()))
        .count();
    if bad > 0 {
        warnings.push(format!(
            "{bad} of {resamples} bootstrap resamples had zero output variance and were left out of the intervals; \
             increase base_samples."
        ));
    }
    let sum_s1 = |r: &[f64]| r[..d].iter().sum::<f64>();
    let sum_s2 = |r: &[f64]| r[2 * d..].iter().sum::<f64>();
    let sum_first_order = sum_s1(point);
    let sum_first = interval(sum_first_order, column(&|r| sum_s1(r)), confidence, z);
    if sum_first.ci_low > 1.0 {
        warnings.push(format!(
            "The first-order indices sum to {sum_first_order:.3} ({level} interval {:.3} to {:.3}), above 1 beyond \
             sampling error; a variance decomposition cannot do that: check the outputs or increase base_samples.",
            sum_first.ci_low, sum_first.ci_high
        ));
    }
    let sum_second_order = layout.second_order.then(|| sum_s2(point));
    if let Some(s2) = sum_second_order {
        let both = interval(
            sum_first_order + s2,
            column(&|r| sum_s1(r) + sum_s2(r)),
            confidence,
            z,
        );
        if both.ci_low > 1.0 {
            warnings.push(format!(
                "First- plus second-order indices sum to {:.3} ({level} interval {:.3} to {:.3}), above 1 beyond \
                 sampling error; check the outputs or increase base_samples.",
                both.value, both.ci_low, both.ci_high
            ));
        }
    }
    for i in 0..d {
        let gap = interval(
            point[d + i] - point[i],
            column(&|r| r[d + i] - r[i]),
            confidence,
            z,
        );
        if gap.ci_high < 0.0 {
            warnings.push(format!(
                "{}: total-order index {:.3} is below its first-order index {:.3} beyond sampling error \
                 (ST - S1 {level} interval {:.3} to {:.3}); increase base_samples.",
                start_label(i),
                point[d + i],
                point[i],
                gap.ci_low,
                gap.ci_high
            ));
        }
    }
    if layout.second_order {
        // S_i plus the closed second-order indices involving i is part of ST_i.
        let pair_of = |i: usize| -> Vec<usize> {
            pairs
                .iter()
                .enumerate()
                .filter(|(_, &(a, b))| a == i || b == i)
                .map(|(p, _)| 2 * d + p)
                .collect()
        };
        for i in 0..d {
            let involving = pair_of(i);
            let slack = |r: &[f64]| r[d + i] - r[i] - involving.iter().map(|&q| r[q]).sum::<f64>();
            let gap = interval(slack(point), column(&|r| slack(r)), confidence, z);
            if gap.ci_high < 0.0 {
                warnings.push(format!(
                    "{}: S1 plus its second-order indices exceeds its total-order index {:.3} beyond sampling \
                     error (ST - S1 - sum S2 {level} interval {:.3} to {:.3}); increase base_samples or check the outputs.",
                    start_label(i),
                    point[d + i],
                    gap.ci_low,
                    gap.ci_high
                ));
            }
        }
    }
    let mut named: Vec<(String, &Estimate)> = Vec::new();
    named.extend(
        first_order
            .iter()
            .enumerate()
            .map(|(i, e)| (format!("S1 of {}", label(i)), e)),
    );
    named.extend(
        total_order
            .iter()
            .enumerate()
            .map(|(i, e)| (format!("ST of {}", label(i)), e)),
    );
    if let Some(s2) = &second_order {
        named.extend(
            s2.iter()
                .map(|(i, j, e)| (format!("S2 of {} and {}", label(*i), label(*j)), e)),
        );
    }
    for (name, e) in &named {
        if e.ci_high < 0.0 || e.ci_low > 1.0 {
            warnings.push(format!(
                "{name} = {:.3} lies outside [0, 1] beyond its {level} interval ({:.3} to {:.3}); the estimator is \
                 unreliable here: increase base_samples or check the outputs.",
                e.value, e.ci_low, e.ci_high
            ));
        }
    }
    let widest = named
        .iter()
        .map(|(n, e)| (n, (e.ci_high - e.ci_low) / 2.0))
        .filter(|(_, h)| *h > WIDE_HALF_WIDTH)
        .max_by(|a, b| a.1.total_cmp(&b.1));
    if let Some((name, h)) = widest {
        let wide = named
            .iter()
            .filter(|(_, e)| (e.ci_high - e.ci_low) / 2.0 > WIDE_HALF_WIDTH)
            .count();
        // Interval widths shrink as 1 / sqrt(N).
        let needed = (layout.base_samples as f64 * (h / WIDE_HALF_WIDTH).powi(2)).ceil() as usize;
        warnings.push(format!(
            "{wide} indices have {level} intervals wider than +/-{WIDE_HALF_WIDTH} (widest: {name}, +/-{h:.3}), too \
             wide to rank factors; increase base_samples to about {} or more.",
            needed.next_power_of_two()
        ));
    }

    SobolIndices {
        mean,
        std,
        failed: layout.base_samples - rows,
        used_base_rows: rows,
        first_order,
        total_order,
        second_order,
        checks: Checks {
            sum_first_order,
            sum_second_order,
            warnings,
        },
    }
}
