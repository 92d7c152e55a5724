//! Speed of the optimiser on the arm (issue 26's target: an optimisation of the fixed-reach
//! question per budget in at most 2,000 simulations and 10 s on 2 threads).
//!
//! Run: cargo bench --bench optimize
//!
//! The question: L1 = L2 = 0.6 m (a 1.2 m reach), a 0.5 kg payload, the korayem2013 manoeuvre
//! and fidelity; T1, T2 over 1-4 mm and W1, W2 over 4-7 cm; minimise ve with the mass at most
//! a budget (25, 50 and 75 % of the way from the lightest to the heaviest design), each root
//! stress at most half the yield strength and the first joint-locked frequency at least 1 Hz;
//! from the middle of the box. The three budgets run side by side, one per thread.
//!
//! And the shipped study's stage (`studies/fixed-reach.json`, its `optimize` section: three
//! budgets, 3 starts each from its best sampled designs, tolerances included), as `flexsa run`
//! runs it after the sampling: the sample is evaluated once before timing, and every iteration
//! starts with no stored simulation.

use criterion::{criterion_group, criterion_main, Criterion};
use flexsa::batch::design_problem::{DesignProblem, Limit, Requirement};
use flexsa::batch::{evaluate_all, Silent, StudyEvaluator};
use flexsa::model::ArmParams;
use flexsa::optimization::{answer, pose, sampled_designs, Simulations};
use flexsa::optimize::{minimize, Minimum, Options};
use flexsa::study::{ModelSpec, Study};
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, Ordering};

fn question(budget: f64) -> DesignProblem {
    let ModelSpec::FlexibleArm { fixed } = Study::embedded().unwrap().model else {
        unreachable!("korayem2013 is an arm study")
    };
    let mut base: ArmParams = *fixed;
    for (field, value) in [("L1", 0.6), ("L2", 0.6), ("payload_mass", 0.5)] {
        base.set_value(field, value).unwrap();
    }
    let stress = 0.5 * base.yield_strength;
    DesignProblem::new(
        base,
        vec![
            ("T1".into(), (1e-3, 4e-3)),
            ("T2".into(), (1e-3, 4e-3)),
            ("W1".into(), (0.04, 0.07)),
            ("W2".into(), (0.04, 0.07)),
        ],
        "ve",
        vec![
            Requirement {
                output: "mass",
                limit: Limit::AtMost(budget),
            },
            Requirement {
                output: "peak_stress1",
                limit: Limit::AtMost(stress),
            },
            Requirement {
                output: "peak_stress2",
                limit: Limit::AtMost(stress),
            },
            Requirement {
                output: "first_frequency",
                limit: Limit::AtLeast(1.0),
            },
        ],
    )
    .unwrap()
}

fn budgets() -> Vec<f64> {
    let probe = question(1.0);
    let mass = |x: [f64; 4]| probe.design(&x).unwrap().arm_mass();
    let (light, heavy) = (
        mass([1e-3, 1e-3, 0.04, 0.04]),
        mass([4e-3, 4e-3, 0.07, 0.07]),
    );
    [0.25, 0.5, 0.75]
        .map(|s| light + s * (heavy - light))
        .to_vec()
}

fn optimise_all(budgets: &[f64]) -> Vec<Minimum> {
    budgets
        .par_iter()
        .map(|&b| {
            minimize(
                &question(b),
                &[vec![2.5e-3, 2.5e-3, 0.055, 0.055]],
                &Options::default(),
            )
            .unwrap()
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let budgets = budgets();
    for (b, m) in budgets.iter().zip(optimise_all(&budgets)) {
        println!(
            "budget {b:.4} kg: T {:.3?} mm, W {:.2?} cm, ve {:.5e}, margins {:.3?}, feasible {}, {} simulations",
            [m.x[0] * 1e3, m.x[1] * 1e3],
            [m.x[2] * 1e2, m.x[3] * 1e2],
            m.evaluation.objective,
            m.evaluation.constraints,
            m.feasible,
            m.history.len()
        );
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    let mut group = c.benchmark_group("optimize");
    group.sample_size(10);
    group.bench_function("fixed_reach_three_budgets_2_threads", |b| {
        b.iter(|| pool.install(|| optimise_all(&budgets)))
    });
    let study = Study::load(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/studies/fixed-reach.json"
    )))
    .unwrap();
    let spec = study.optimize.clone().unwrap();
    let design = study.design().unwrap();
    let stop = AtomicBool::new(false);
    let batch = pool.install(|| {
        evaluate_all(
            &StudyEvaluator::new(&study),
            design.points(),
            design.layout().dim,
            &Silent,
            &stop,
        )
    });
    let sampled = sampled_designs(
        &batch.columns,
        design.layout().evaluations(),
        |k| design.point(k),
        study.factors.len(),
    );
    let problems = pose(&study, &spec).unwrap();
    let stage = || {
        let simulations = Simulations::new(None).unwrap();
        let section = answer(&study, &spec, &problems, &sampled, &simulations, &stop).unwrap();
        (section, simulations.computed.load(Ordering::Relaxed))
    };
    let (section, computed) = pool.install(stage);
    for b in &section.budgets {
        println!("{} ({} evaluations)", b.finding, b.evaluations);
    }
    println!("{computed} simulations in all");
    group.bench_function("fixed_reach_study_stage_2_threads", |b| {
        b.iter(|| pool.install(stage))
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
