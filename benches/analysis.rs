//! The analysis alone (issue 14): everything a run does after the evaluations, for the
//! korayem2013 study's shape (D = 6, second order, 1000 resamples, two outputs ve and md on the
//! log10 scale): Sobol indices with their bootstrap and their convergence, the ratio analysis
//! with its clustered bootstrap, the trade-offs against mass and the report sections, through
//! `pipeline::analyze_external` (the `flexsa analyze` path) on 2 threads.
//! Targets: N = 8192 (114 688 designs) under 1 s, N = 65536 (917 504 designs) under 10 s.
//!
//! The outputs come from a cheap stand-in for the arm: a cantilever's static tip deflection
//! under its own weight scales as L^4 / T^2 (uniform load rho·g·T·W over the flexural rigidity
//! E·W·T³/12), so md is the two links' sum of L^4/T^2 with a width term, and ve grows as md²
//! times the links' mass per length with an interaction; they are smooth, positive and skewed
//! like the real outputs, and the analysis' cost does not depend on their values.
//!
//! `cargo bench --bench analysis` runs both sizes; `cargo bench --bench analysis -- n8192` one.

use std::sync::atomic::AtomicBool;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion};
use flexsa::pipeline;
use flexsa::study::Study;

fn study(base_samples: usize) -> Study {
    let path = format!("{}/studies/korayem2013.json", env!("CARGO_MANIFEST_DIR"));
    let mut study = Study::load(std::path::Path::new(&path)).expect("shipped study");
    study.sampling.base_samples = base_samples;
    study
}

/// ve and md of the stand-in for every design of the study, in canonical order.
fn stand_in(study: &Study) -> Vec<Vec<f64>> {
    let design = pipeline::design(study).expect("design");
    let (mut ve, mut md) = (Vec::new(), Vec::new());
    for k in 0..design.layout().evaluations() {
        // L, T, W in cm as the study gives them.
        let [l1, t1, w1, l2, t2, w2] = <[f64; 6]>::try_from(design.point(k)).expect("D = 6");
        let deflection =
            1e-7 * (l1.powi(4) / (t1 * t1) + l2.powi(4) / (t2 * t2)) / (w1 * w2).sqrt();
        md.push(deflection);
        ve.push(deflection * deflection * (t1 * w1 + t2 * w2) * (1.0 + 0.3 * (l1 / l2).sin()));
    }
    vec![ve, md]
}

fn bench(c: &mut Criterion) {
    let stop = AtomicBool::new(false);
    let names = vec!["ve".to_string(), "md".to_string()];
    let mut g = c.benchmark_group("analysis");
    g.sample_size(10);
    g.warm_up_time(Duration::from_secs(1));
    for n in [8192, 65536] {
        let study = study(n);
        let columns = stand_in(&study);
        g.measurement_time(Duration::from_secs(if n > 8192 { 100 } else { 10 }));
        g.bench_function(
            format!("korayem2013_shape_n{n}_two_outputs_2_threads"),
            |b| {
                b.iter(|| {
                    pipeline::analyze_external(
                        &study,
                        &names,
                        columns.clone(),
                        Some(2),
                        &stop,
                        vec![],
                    )
                    .expect("analyses")
                })
            },
        );
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
