//! The optimiser (`flexsa::optimize`, COBYLA) on constrained problems whose optimum and active
//! constraints are known in closed form. Truths: the KKT points of each problem, derived in its
//! doc comment.

use flexsa::optimize::{minimize, Evaluation, Options, Problem};

struct Analytic {
    bounds: Vec<(f64, f64)>,
    constraints: usize,
    f: fn(&[f64]) -> (f64, Vec<f64>),
}

impl Problem for Analytic {
    fn bounds(&self) -> &[(f64, f64)] {
        &self.bounds
    }
    fn constraints(&self) -> usize {
        self.constraints
    }
    fn evaluate(&self, x: &[f64]) -> Option<Evaluation> {
        let (objective, constraints) = (self.f)(x);
        Some(Evaluation {
            objective,
            constraints,
        })
    }
}

/// Asked for a final step of 1e-7 of each range: the solver's precision, which the tests hold
/// the optimum to (x within 1e-5, f within 1e-6); evaluations enough for Rosenbrock's valley.
fn precise() -> Options {
    Options {
        final_step: 1e-7,
        max_evaluations: 2000,
        ..Options::default()
    }
}

fn solve(problem: &Analytic, start: &[f64]) -> flexsa::optimize::Minimum {
    minimize(problem, &[start.to_vec()], &precise()).unwrap()
}

/// [`solve`] from `start`, feasible and within 1e-5 of `optimum` in every factor.
fn solve_to(problem: &Analytic, start: &[f64], optimum: &[f64]) -> flexsa::optimize::Minimum {
    let m = solve(problem, start);
    println!(
        "start {start:?}: {:?} f {:.9} in {} evaluations",
        m.x,
        m.evaluation.objective,
        m.history.len()
    );
    assert!(m.feasible);
    assert!(near(&m.x, optimum, 1e-5), "{:?}", m.x);
    m
}

fn near(x: &[f64], want: &[f64], tol: f64) -> bool {
    x.iter().zip(want).all(|(a, b)| (a - b).abs() <= tol)
}

/// min (x - 2)^2 + (y - 1)^2 subject to x + y <= 2 on [-3, 3]^2.
fn projection() -> Analytic {
    Analytic {
        bounds: vec![(-3.0, 3.0); 2],
        constraints: 1,
        f: |x| {
            (
                (x[0] - 2.0).powi(2) + (x[1] - 1.0).powi(2),
                vec![2.0 - x[0] - x[1]],
            )
        },
    }
}

/// [`projection`]'s optimum: the projection of (2, 1) onto the line, (1.5, 0.5), f = 0.5, the
/// one constraint active (its multiplier 1 > 0).
#[test]
fn one_active_linear_constraint() {
    let p = projection();
    for start in [[-2.0, -2.0], [0.0, 2.5], [2.9, -2.9]] {
        let m = solve_to(&p, &start, &[1.5, 0.5]);
        assert!((m.evaluation.objective - 0.5).abs() < 1e-6);
        assert!(m.evaluation.constraints[0].abs() < 1e-6, "active");
    }
}

/// min (x - 2)^2 + (y - 1)^2 subject to x^2 <= y and x + y <= 2 (Bracken and McCormick's
/// example): the optimum (1, 1), f = 1, with both constraints active (KKT: gradient (-2, 0) =
/// -u1 (2, -1) - u2 (1, 1) with u1 = 2/3, u2 = 2/3, both > 0).
#[test]
fn two_active_nonlinear_constraints() {
    let p = Analytic {
        bounds: vec![(-3.0, 3.0); 2],
        constraints: 2,
        f: |x| {
            (
                (x[0] - 2.0).powi(2) + (x[1] - 1.0).powi(2),
                vec![x[1] - x[0] * x[0], 2.0 - x[0] - x[1]],
            )
        },
    };
    for start in [[0.0, 0.0], [-2.0, 2.5], [0.5, 1.0]] {
        let m = solve_to(&p, &start, &[1.0, 1.0]);
        assert!((m.evaluation.objective - 1.0).abs() < 1e-6);
        assert!(
            m.evaluation.constraints.iter().all(|g| g.abs() < 1e-6),
            "both active"
        );
    }
}

/// Rosenbrock's function constrained by a cubic and a line, (x - 1)^3 - y + 1 <= 0 and
/// x + y <= 2, on [-1.5, 1.5] x [-0.5, 2.5]: the global minimum f(1, 1) = 0 sits where both
/// constraints meet. The problem also has a local minimum on the cubic near the origin: there
/// y >= 1 + (x - 1)^3 ~ 3x, so f ~ 1 - 2x + 900 x^2 along it, lowest near x = 1/900. Starts
/// left of it end there (a local method finds local minima), starts right of it at (1, 1); two
/// starts, one on each side, give the global one. Truth for the local one: f minimised along
/// the cubic by a fine scan.
#[test]
fn rosenbrock_with_a_cubic_and_a_line() {
    let p = Analytic {
        bounds: vec![(-1.5, 1.5), (-0.5, 2.5)],
        constraints: 2,
        f: |x| {
            (
                (1.0 - x[0]).powi(2) + 100.0 * (x[1] - x[0] * x[0]).powi(2),
                vec![x[1] - 1.0 - (x[0] - 1.0).powi(3), 2.0 - x[0] - x[1]],
            )
        },
    };
    for start in [[0.5, 1.5], [1.2, 0.5], [1.4, 1.4]] {
        let m = solve_to(&p, &start, &[1.0, 1.0]);
        assert!(m.evaluation.objective < 1e-9);
    }
    let on_cubic = |x: f64| (1.0 - x).powi(2) + 100.0 * (1.0 + (x - 1.0).powi(3) - x * x).powi(2);
    let local = (0..=100_000)
        .map(|i| on_cubic(i as f64 * 1e-7))
        .fold(f64::INFINITY, f64::min);
    let trapped = solve(&p, &[-1.0, 2.0]);
    println!(
        "start [-1, 2]: {:?} f {:.9} (local minimum {local:.9})",
        trapped.x, trapped.evaluation.objective
    );
    assert!((trapped.evaluation.objective - local).abs() < 1e-6);
    let both = minimize(&p, &[vec![-1.0, 2.0], vec![1.4, 1.4]], &precise()).unwrap();
    assert!(near(&both.x, &[1.0, 1.0], 1e-5) && both.evaluation.objective < 1e-9);
}

/// Constraints that cannot all hold (x >= 2 and x <= 1): no feasible point, and the least
/// infeasible one is returned, flagged: its violation is the smallest possible, 0.5 at x = 1.5.
#[test]
fn an_infeasible_problem_returns_the_least_infeasible_point() {
    let p = Analytic {
        bounds: vec![(0.0, 3.0)],
        constraints: 2,
        f: |x| (x[0], vec![x[0] - 2.0, 1.0 - x[0]]),
    };
    let m = solve(&p, &[0.5]);
    assert!(!m.feasible);
    assert!(
        (m.evaluation.violation() - 0.5).abs() < 1e-3,
        "{:?}",
        m.evaluation
    );
}

/// A region where the problem cannot be evaluated (a simulation that fails) is stepped out of:
/// min x + y on [0, 2]^2 with no evaluation where x + y < 0.5, which is also infeasible by
/// the constraint x + y >= 0.5; the optimum lies on that line.
#[test]
fn points_that_cannot_be_evaluated_are_avoided() {
    struct Holed;
    impl Problem for Holed {
        fn bounds(&self) -> &[(f64, f64)] {
            &[(0.0, 2.0), (0.0, 2.0)]
        }
        fn constraints(&self) -> usize {
            1
        }
        fn evaluate(&self, x: &[f64]) -> Option<Evaluation> {
            let s = x[0] + x[1];
            (s >= 0.5).then(|| Evaluation {
                objective: s,
                constraints: vec![s - 0.5],
            })
        }
    }
    let m = minimize(&Holed, &[vec![1.5, 1.5]], &Options::default()).unwrap();
    assert!(m.feasible);
    assert!(
        (m.evaluation.objective - 0.5).abs() < 1e-4,
        "{:?}",
        m.evaluation
    );
    assert!(m
        .history
        .iter()
        .all(|p| p.evaluation.is_some() || p.x[0] + p.x[1] < 0.5));
}

#[test]
fn bad_bounds_and_starts_are_refused() {
    let p = Analytic {
        bounds: vec![(1.0, 1.0)],
        constraints: 0,
        f: |x| (x[0], vec![]),
    };
    assert!(minimize(&p, &[vec![1.0]], &Options::default()).is_err());
    let p = Analytic {
        bounds: vec![(0.0, 1.0)],
        constraints: 0,
        f: |x| (x[0], vec![]),
    };
    assert!(minimize(&p, &[vec![2.0]], &Options::default()).is_err());
    assert!(minimize(&p, &[], &Options::default()).is_err());
}

/// Truth: the closed form. At [`projection`]'s optimum (1.5, 0.5), f = 0.5: moving x down alone, f = (0.5 + t)^2 + 0.25 reaches 1.05 f = 0.525 at
/// t = sqrt(0.275) - 0.5 = 0.024404; y down the same; x or y up breaks the constraint at once.
/// Found by bisection to 2^-20 of the way to the bound (4.5 and 3.5 away).
#[test]
fn tolerances_of_an_optimum_are_the_closed_form_distances() {
    use flexsa::optimize::{tolerances, Stop};
    let p = projection();
    let t = tolerances(&p, &[1.5, 0.5], 0.05, 1e-9).unwrap();
    let exact = 0.275f64.sqrt() - 0.5;
    println!("{t:?} (exact {exact})");
    for (tol, to_bound) in t.iter().zip([4.5, 3.5]) {
        assert_eq!(tol.down_stop, Stop::Objective);
        assert!((tol.down - exact).abs() <= to_bound / 1048576.0, "{tol:?}");
        assert_eq!(tol.up_stop, Stop::Constraint(0));
        assert!(tol.up <= 1.5 / 1048576.0, "{tol:?}");
    }
    // Where nothing stops a move, the bound does.
    let flat = Analytic {
        bounds: vec![(0.0, 1.0)],
        constraints: 0,
        f: |_| (1.0, vec![]),
    };
    let t = tolerances(&flat, &[0.25], 0.05, 1e-9).unwrap();
    assert_eq!(
        (t[0].down, t[0].down_stop, t[0].up, t[0].up_stop),
        (0.25, Stop::Bound, 0.75, Stop::Bound)
    );
}
