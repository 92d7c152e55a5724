//! The optimiser on the arm (`flexsa::batch::design_problem`): on a two-factor slice of a
//! fixed-reach arm (L1 = L2 = 0.6 m, W 5 cm, a 0.5 kg payload; T1 and T2 free over 1-4 mm),
//! minimise `ve` with the mass at most a budget. Truth: an exhaustive 31 x 31 grid search of the
//! same simulator (0.1 mm spacing); the optimum must be at least as good as the grid's best
//! feasible point, feasible, and within the grid's resolution of it; its tolerances (how far
//! each thickness may move before ve rises 5 %) hold when simulated.

use flexsa::batch::design_problem::{DesignProblem, Limit, Requirement};
use flexsa::model::{simulate, ArmParams, RIGID_OUTPUTS};
use flexsa::optimize::{minimize, tolerances, Options, Problem, Stop};
use rayon::prelude::*;

fn slice(budget: f64) -> DesignProblem {
    let mut base = ArmParams::default();
    for (field, value) in [
        ("L1", 0.6),
        ("L2", 0.6),
        ("W1", 0.05),
        ("W2", 0.05),
        ("payload_mass", 0.5),
    ] {
        base.set_value(field, value).unwrap();
    }
    DesignProblem::new(
        base,
        vec![("T1".into(), (1e-3, 4e-3)), ("T2".into(), (1e-3, 4e-3))],
        "ve",
        vec![Requirement {
            output: "mass",
            limit: Limit::AtMost(budget),
        }],
    )
    .unwrap()
}

#[test]
fn the_optimum_of_a_slice_matches_a_grid_search() {
    let light = slice(1.0);
    let mass = RIGID_OUTPUTS.iter().position(|o| o.name == "mass").unwrap();
    let links_at = |t: f64| light.outputs(&[t, t]).unwrap()[mass];
    // The budget: the arm with both links 2.5 mm thick, so that it binds inside the box.
    let budget = links_at(2.5e-3);
    let problem = slice(budget);
    let spacing = 0.1e-3;
    let grid: Vec<[f64; 2]> = (0..31)
        .flat_map(|i| (0..31).map(move |j| [1e-3 + i as f64 * spacing, 1e-3 + j as f64 * spacing]))
        .collect();
    let judged: Vec<_> = grid
        .par_iter()
        .map(|x| problem.evaluate(x).map(|e| (*x, e)))
        .collect();
    let (grid_x, grid_best) = judged
        .iter()
        .flatten()
        .filter(|(_, e)| e.violation() == 0.0)
        .min_by(|a, b| a.1.objective.total_cmp(&b.1.objective))
        .cloned()
        .unwrap();
    let m = minimize(&problem, &[vec![2e-3, 2e-3]], &Options::default()).unwrap();
    println!(
        "grid best T {:.2?} mm ve {:.6e}; optimum T {:.3?} mm ve {:.6e}, mass margin {:.2e}, {} simulations",
        grid_x.map(|t| t * 1e3),
        grid_best.objective,
        m.x.iter().map(|t| t * 1e3).collect::<Vec<_>>(),
        m.evaluation.objective,
        m.evaluation.constraints[0],
        m.history.len()
    );
    assert!(m.feasible);
    assert!(m.evaluation.objective <= grid_best.objective);
    for (a, b) in m.x.iter().zip(grid_x) {
        assert!(
            (a - b).abs() <= spacing,
            "{:?} against the grid's {grid_x:?}",
            m.x
        );
    }
    // The mass budget binds: thicker links vibrate less.
    assert!(m.evaluation.constraints[0] < 1e-3);
    // How sensitive it is: thickening either link breaks the budget at once (within 1 um);
    // thinning one raises ve by 5 % within a distance the simulator confirms on both sides.
    let t = tolerances(&problem, &m.x, 0.05, 1e-6).unwrap();
    println!("tolerances {t:?}");
    for (i, tol) in t.iter().enumerate() {
        assert_eq!(tol.up_stop, Stop::Constraint(0));
        assert!(tol.up < 1e-6, "{tol:?}");
        assert_eq!(tol.down_stop, Stop::Objective);
        let ve_at = |d: f64| {
            let mut x = m.x.clone();
            x[i] -= d;
            problem.evaluate(&x).unwrap().objective / m.evaluation.objective
        };
        let precision = (m.x[i] - 1e-3) / 1048576.0;
        assert!(ve_at(tol.down) <= 1.05 && ve_at(tol.down + 2.0 * precision) > 1.05);
    }
    // An independent rerun of the recommended design gives the same outputs, within the budget.
    let rerun = simulate(&problem.design(&m.x).unwrap()).unwrap();
    assert_eq!(rerun.ve, m.evaluation.objective);
    assert!(rerun.mass <= budget * (1.0 + 1e-6));
}

#[test]
fn bad_questions_are_refused_before_any_simulation() {
    let base = ArmParams::default();
    let fields = || vec![("T1".to_string(), (1e-3, 4e-3))];
    let e = DesignProblem::new(
        base.clone(),
        vec![("T1".into(), (-1e-3, 4e-3))],
        "ve",
        vec![],
    );
    assert!(e.err().unwrap().to_string().contains("T1"));
    let e = DesignProblem::new(base.clone(), fields(), "vibration", vec![]);
    assert!(e
        .err()
        .unwrap()
        .to_string()
        .contains("`vibration` does not exist"));
    let e = DesignProblem::new(
        base.clone(),
        fields(),
        "ve",
        vec![Requirement {
            output: "mass",
            limit: Limit::AtMost(-1.0),
        }],
    );
    assert!(e.err().unwrap().to_string().contains("finite and positive"));
    let e = DesignProblem::new(
        base,
        fields(),
        "ve",
        vec![Requirement {
            output: "stiffness",
            limit: Limit::AtLeast(1.0),
        }],
    );
    assert!(e.err().unwrap().to_string().contains("`stiffness`"));
    // A budget below the lightest design: known before any simulation (the mass of the box's
    // lightest corner, 1 mm links, computed here from its definition, rho W T L per link plus
    // the lumped masses).
    let p = ArmParams::default();
    let lightest = p.density * 1e-3 * (p.width1 * p.length1 + p.width2 * p.length2)
        + p.joint2_mass
        + p.payload_mass;
    let question = |budget: f64| {
        DesignProblem::new(
            ArmParams::default(),
            vec![("T1".into(), (1e-3, 4e-3)), ("T2".into(), (1e-3, 4e-3))],
            "ve",
            vec![Requirement {
                output: "mass",
                limit: Limit::AtMost(budget),
            }],
        )
    };
    let e = question(0.99 * lightest).err().unwrap().to_string();
    assert!(e.contains("below the lightest design"), "{e}");
    assert!(question(1.01 * lightest).is_ok());
}
