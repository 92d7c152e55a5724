//! Pareto front and budget choices against brute force by their definitions.

use flexsa::analysis::tradeoffs::{best_under_budgets, mass_budgets, pareto_front, TradeoffError};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

/// Small sets on a coarse grid (so ties in mass, in output and exact duplicates are common), with
/// an occasional NaN or infinity.
fn random_set(rng: &mut StdRng) -> (Vec<f64>, Vec<f64>) {
    let n = rng.random_range(0..25);
    let value = |rng: &mut StdRng| match rng.random_range(0..40) {
        0 => f64::NAN,
        1 => f64::INFINITY,
        2 => f64::NEG_INFINITY,
        _ => rng.random_range(0..8) as f64 * 0.5,
    };
    let mass = (0..n).map(|_| value(rng)).collect();
    let y = (0..n).map(|_| value(rng)).collect();
    (mass, y)
}

fn usable(m: f64, y: f64) -> bool {
    m.is_finite() && y.is_finite()
}

/// Definition: i is on the front when usable and no usable j has m_j <= m_i, y_j <= y_i with one
/// strict. Returned sorted by (mass, output, index). O(n²).
fn brute_front(mass: &[f64], y: &[f64]) -> Vec<usize> {
    let n = mass.len();
    let mut front: Vec<usize> = (0..n)
        .filter(|&i| usable(mass[i], y[i]))
        .filter(|&i| {
            !(0..n).any(|j| {
                usable(mass[j], y[j])
                    && mass[j] <= mass[i]
                    && y[j] <= y[i]
                    && (mass[j] < mass[i] || y[j] < y[i])
            })
        })
        .collect();
    front.sort_by(|&a, &b| {
        mass[a]
            .partial_cmp(&mass[b])
            .unwrap()
            .then(y[a].partial_cmp(&y[b]).unwrap())
            .then(a.cmp(&b))
    });
    front
}

/// Definition: among usable designs with mass <= budget, the lowest output, then the lightest,
/// then the lowest index.
fn brute_best(mass: &[f64], y: &[f64], budget: f64) -> Option<usize> {
    (0..mass.len())
        .filter(|&i| usable(mass[i], y[i]) && mass[i] <= budget)
        .min_by(|&a, &b| {
            y[a].partial_cmp(&y[b])
                .unwrap()
                .then(mass[a].partial_cmp(&mass[b]).unwrap())
                .then(a.cmp(&b))
        })
}

#[test]
fn pareto_front_equals_brute_force() {
    let mut rng = StdRng::seed_from_u64(1);
    for _ in 0..3000 {
        let (mass, y) = random_set(&mut rng);
        assert_eq!(
            pareto_front(&mass, &y).unwrap(),
            brute_front(&mass, &y),
            "{mass:?} {y:?}"
        );
    }
}

/// Hand example with ties: duplicates (1, 5) are both kept; (1, 6) is dominated by (1, 5) at equal
/// mass; (2, 5) by (1, 5) at equal output; NaN and infinite designs never appear.
#[test]
fn pareto_front_hand_example() {
    let mass = [1.0, 1.0, 1.0, 2.0, 3.0, f64::NAN, 0.5, 4.0];
    let y = [5.0, 5.0, 6.0, 5.0, 2.0, 0.0, f64::INFINITY, 2.0];
    assert_eq!(pareto_front(&mass, &y).unwrap(), vec![0, 1, 4]);
}

#[test]
fn best_under_budgets_equals_brute_force() {
    let mut rng = StdRng::seed_from_u64(2);
    for _ in 0..3000 {
        let (mass, y) = random_set(&mut rng);
        let mut budgets: Vec<f64> = (0..6)
            .map(|_| rng.random_range(-1..10) as f64 * 0.5)
            .collect();
        budgets.push(f64::NAN);
        budgets.extend(mass_budgets(&mass));
        let got = best_under_budgets(&mass, &y, &budgets).unwrap();
        let front = pareto_front(&mass, &y).unwrap();
        for (k, &b) in budgets.iter().enumerate() {
            assert_eq!(
                got[k],
                brute_best(&mass, &y, b),
                "budget {b}: {mass:?} {y:?}"
            );
            // Property: the best design under a budget is never dominated.
            if let Some(i) = got[k] {
                assert!(front.contains(&i));
            }
        }
    }
}

/// Hand values: masses 2, 10, 4 kg span 8 kg, so the quarters are 4, 6, 8 and 10 kg; non-finite
/// masses are ignored; no finite mass gives no budgets.
#[test]
fn mass_budgets_are_quarters_of_the_range() {
    assert_eq!(
        mass_budgets(&[2.0, 10.0, f64::NAN, 4.0]),
        vec![4.0, 6.0, 8.0, 10.0]
    );
    assert_eq!(mass_budgets(&[3.0]), vec![3.0; 4]);
    assert!(mass_budgets(&[]).is_empty());
    assert!(mass_budgets(&[f64::NAN, f64::INFINITY]).is_empty());
}

/// Truth: the 100 % budget admits every usable design, so it returns the global best, even where
/// min + 1·(max - min) rounds below max in floating point.
#[test]
fn full_budget_admits_the_heaviest_design() {
    let mut rng = StdRng::seed_from_u64(3);
    let mut rounding_seen = false;
    for _ in 0..2000 {
        let mass: Vec<f64> = (0..5).map(|_| rng.random_range(0.1..30.0)).collect();
        let y: Vec<f64> = (0..5).map(|_| rng.random_range(0.0..1.0)).collect();
        let budgets = mass_budgets(&mass);
        let hi = mass.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        let lo = mass.iter().cloned().fold(f64::INFINITY, f64::min);
        rounding_seen |= lo + (hi - lo) < hi;
        assert_eq!(budgets[3], hi);
        let best = best_under_budgets(&mass, &y, &budgets[3..]).unwrap()[0];
        assert_eq!(best, brute_best(&mass, &y, f64::INFINITY));
    }
    assert!(rounding_seen, "no case exercised the rounding");
}

#[test]
fn length_mismatch_is_an_error() {
    let want = TradeoffError::LengthMismatch {
        mass_len: 3,
        y_len: 2,
    };
    assert_eq!(
        pareto_front(&[1.0, 2.0, 3.0], &[1.0, 2.0]),
        Err(want.clone())
    );
    assert_eq!(
        best_under_budgets(&[1.0, 2.0, 3.0], &[1.0, 2.0], &[1.0]),
        Err(want.clone())
    );
    assert!(want.to_string().contains("mass has 3 values but y has 2"));
}
