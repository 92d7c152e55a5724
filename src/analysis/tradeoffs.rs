//! Trade-offs between an output to minimise (vibration energy, deflection) and total arm mass:
//! less vibration is trivially bought with heavier links, so a design answer has to say what it
//! costs in mass.
//!
//! Conventions shared by every function here:
//! - Both quantities are minimised. Design j dominates design i when `mass[j] <= mass[i]` and
//!   `y[j] <= y[i]` with at least one strict.
//! - A design whose mass or output is NaN or infinite (a failed or degenerate simulation) takes no
//!   part: it is never returned and never dominates.
//! - Exact duplicates (same mass, same output) do not dominate each other, so all of them are on
//!   the front; orders and ties are broken by mass, then output, then index, so results are
//!   deterministic.

use super::total_order_key;

/// Why a trade-off could not be computed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum TradeoffError {
    #[error(
        "trade-offs: mass has {mass_len} values but y has {y_len}; both need one value per design"
    )]
    LengthMismatch { mass_len: usize, y_len: usize },
}

fn check(mass: &[f64], y: &[f64]) -> Result<(), TradeoffError> {
    if mass.len() == y.len() {
        Ok(())
    } else {
        Err(TradeoffError::LengthMismatch {
            mass_len: mass.len(),
            y_len: y.len(),
        })
    }
}

/// Indices of the usable designs (finite mass and output) sorted by mass, then output, then index.
fn sorted_usable(mass: &[f64], y: &[f64]) -> Vec<usize> {
    // Finite values, ordered as numbers with -0.0 equal to 0.0 (as dominance treats them: adding
    // 0.0 turns -0.0 into 0.0), as keys contiguous in memory.
    let key = |v: f64| total_order_key(v + 0.0);
    let mut keyed: Vec<(i64, i64, usize)> = (0..mass.len())
        .filter(|&i| mass[i].is_finite() && y[i].is_finite())
        .map(|i| (key(mass[i]), key(y[i]), i))
        .collect();
    keyed.sort_unstable();
    keyed.into_iter().map(|(_, _, i)| i).collect()
}

/// The non-dominated designs minimising both `mass` (kg) and `y`, as indices sorted by mass
/// ascending (ties by output, then index). Along the front mass rises and the output falls.
///
/// A design is on the front when its output is the lowest among designs of equal mass and lower
/// than every output at strictly smaller mass. O(n log n).
pub fn pareto_front(mass: &[f64], y: &[f64]) -> Result<Vec<usize>, TradeoffError> {
    check(mass, y)?;
    let order = sorted_usable(mass, y);
    let mut front = Vec::new();
    // Lowest output over all designs of strictly smaller mass than the current group.
    let mut best_lighter = f64::INFINITY;
    let mut k = 0;
    while k < order.len() {
        let m = mass[order[k]];
        let mut end = k;
        while end < order.len() && mass[order[end]] == m {
            end += 1;
        }
        // The group is sorted by output, so its first design has the group's lowest output.
        let lowest = y[order[k]];
        if lowest < best_lighter {
            front.extend(order[k..end].iter().copied().filter(|&i| y[i] == lowest));
            best_lighter = lowest;
        }
        k = end;
    }
    Ok(front)
}

/// For each mass budget (kg), the design with the lowest output among those with
/// `mass <= budget`, or None when no usable design fits (or the budget is NaN). Ties in output go
/// to the lighter design, then the lower index, so the answer is always on the [`pareto_front`].
pub fn best_under_budgets(
    mass: &[f64],
    y: &[f64],
    budgets: &[f64],
) -> Result<Vec<Option<usize>>, TradeoffError> {
    check(mass, y)?;
    let order = sorted_usable(mass, y);
    // best[k]: the best design among the k + 1 lightest.
    let mut best = Vec::with_capacity(order.len());
    for &i in &order {
        let keep = match best.last() {
            Some(&b) if y[b] <= y[i] => b,
            _ => i,
        };
        best.push(keep);
    }
    Ok(budgets
        .iter()
        .map(|&budget| {
            let fits = order.partition_point(|&i| mass[i] <= budget);
            (fits > 0).then(|| best[fits - 1])
        })
        .collect())
}

/// Four mass budgets (kg) at 25, 50, 75 and 100 % of the sampled mass range:
/// `min + k/4 · (max - min)` for k = 1..4, the last exactly the heaviest mass so that every design
/// fits it. Non-finite masses are ignored; no finite mass gives no budgets.
///
/// Quarters of the range, not mass quantiles: a budget is a statement in kilograms ("up to 3 kg"),
/// and a designer reads "a quarter of the way from the lightest to the heaviest arm" directly.
/// Quantiles would depend on how the study happened to sample the dimensions (a uniform box gives
/// a bell-shaped mass distribution, so they crowd the middle) and would move when the sampling
/// changes with the same bounds. The price: the lightest budget can hold few designs, because the
/// light tail is sparse; report how many fit next to the best design.
pub fn mass_budgets(mass: &[f64]) -> Vec<f64> {
    let finite = mass.iter().copied().filter(|m| m.is_finite());
    let (lo, hi) = finite.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), m| {
        (lo.min(m), hi.max(m))
    });
    if lo > hi {
        return Vec::new();
    }
    let span = hi - lo;
    vec![lo + 0.25 * span, lo + 0.5 * span, lo + 0.75 * span, hi]
}
