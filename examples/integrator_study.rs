//! Integrator cost and accuracy over a study's own designs (issue 14, part 2): every `stride`-th
//! design of the study's Saltelli sample is simulated at each tolerance given, serially, and the
//! right-hand-side evaluations, steps and wall time are summed; each output (ve, md) is compared
//! with the same design at the first (tightest) tolerance.
//!
//! Run: cargo run --release --example integrator_study -- studies/korayem2013.json 16 1e-8 1e-6 1e-3
//! Optional `--integrator NAME` (a study `integrator` value) applies to every tolerance after it.

use std::time::Instant;

use flexsa::batch::StudyEvaluator;
use flexsa::model::simulate_with_stats;
use flexsa::study::Study;

struct Row {
    rhs: usize,
    accepted: usize,
    rejected: usize,
    outputs: Vec<(f64, f64)>,
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let study = Study::load(std::path::Path::new(&args[0])).expect("study");
    let stride: usize = args[1].parse().expect("stride");
    let mut runs: Vec<(Option<String>, f64)> = Vec::new();
    let mut integrator: Option<String> = None;
    let mut i = 2;
    while i < args.len() {
        if args[i] == "--integrator" {
            integrator = Some(args[i + 1].clone());
            i += 2;
            continue;
        }
        runs.push((integrator.clone(), args[i].parse().expect("rtol")));
        i += 1;
    }
    let design = study.design().expect("design");
    let evaluator = StudyEvaluator::new(&study);
    let picks: Vec<usize> = (0..design.layout().evaluations()).step_by(stride).collect();
    println!(
        "{}: {} of {} designs (every {stride}th)",
        study.name,
        picks.len(),
        design.layout().evaluations()
    );
    let mut reference: Vec<Option<(f64, f64)>> = Vec::new();
    for (run, (integrator, rtol)) in runs.iter().enumerate() {
        let start = Instant::now();
        let mut total = Row {
            rhs: 0,
            accepted: 0,
            rejected: 0,
            outputs: Vec::new(),
        };
        let mut failed = 0;
        for &k in &picks {
            let mut params = evaluator
                .arm_params(design.point(k))
                .expect("arm")
                .expect("valid");
            params.set_value("rtol", *rtol).expect("rtol");
            if let Some(name) = integrator {
                params.set("integrator", name).expect("integrator");
            }
            match simulate_with_stats(&params) {
                Ok((o, s)) => {
                    total.rhs += s.rhs_evaluations;
                    total.accepted += s.accepted_steps;
                    total.rejected += s.rejected_steps;
                    total.outputs.push((o.ve, o.md));
                }
                Err(_) => {
                    failed += 1;
                    total.outputs.push((f64::NAN, f64::NAN));
                }
            }
        }
        let wall = start.elapsed().as_secs_f64();
        if run == 0 {
            reference = total.outputs.iter().map(|o| Some(*o)).collect();
        }
        let mut worst = (0.0f64, 0.0f64);
        let mut worst_design = (0, 0);
        let mut mean = (0.0f64, 0.0f64);
        for (j, (o, r)) in total.outputs.iter().zip(&reference).enumerate() {
            if let Some(r) = r {
                let e = ((o.0 / r.0 - 1.0).abs(), (o.1 / r.1 - 1.0).abs());
                if e.0.is_finite() && e.1.is_finite() {
                    if e.0 > worst.0 {
                        worst_design.0 = picks[j];
                    }
                    if e.1 > worst.1 {
                        worst_design.1 = picks[j];
                    }
                    worst = (worst.0.max(e.0), worst.1.max(e.1));
                    mean = (mean.0 + e.0, mean.1 + e.1);
                }
            }
        }
        let n = picks.len() as f64;
        println!(
            "integrator {:<10} rtol {rtol:e}: {:.2} s, rhs {} ({:.0}/design), accepted {}, rejected {}, failed {failed}; |rel. error| vs first run: ve mean {:.2e} max {:.2e}, md mean {:.2e} max {:.2e}",
            integrator.as_deref().unwrap_or("default"),
            wall,
            total.rhs,
            total.rhs as f64 / n,
            total.accepted,
            total.rejected,
            mean.0 / n,
            worst.0,
            mean.1 / n,
            worst.1
        );
        if run > 0 {
            for (what, k) in [("ve", worst_design.0), ("md", worst_design.1)] {
                let p = evaluator
                    .arm_params(design.point(k))
                    .expect("arm")
                    .expect("valid");
                println!("  worst {what}: design {k}: {}", p.summary());
            }
        }
    }
}
