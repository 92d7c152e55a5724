//! The polynomial chaos study (issue 27): `studies/korayem2013-pce.json` whole (1,024 expansion
//! runs and a 32-row Saltelli check, 1,472 simulations, the fits and the report) beside
//! `studies/korayem2013.json` (14,336 simulations) on 2 threads, and the fit and gate alone on
//! the same 1,024 runs' outputs (`chaos::analyze_given`: both outputs' degree-adaptive fits
//! and their 100 bootstrap resamples).
//!
//! `cargo bench --bench pce` (about four minutes).

use std::sync::atomic::AtomicBool;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion};
use flexsa::batch::{evaluate_all, Silent, StudyEvaluator};
use flexsa::pipeline::RunOptions;
use flexsa::study::Study;

fn load(name: &str) -> Study {
    let path = format!("{}/studies/{name}.json", env!("CARGO_MANIFEST_DIR"));
    Study::load(std::path::Path::new(&path)).expect("shipped study")
}

fn bench(c: &mut Criterion) {
    let stop = AtomicBool::new(false);
    let pce = load("korayem2013-pce");
    let saltelli = load("korayem2013");
    let run = |study: &Study| {
        flexsa::sequential::run(
            study,
            &RunOptions {
                threads: Some(2),
                store: None,
                study_text: "",
                command_line: Vec::new(),
                observer: &Silent,
                stop: &stop,
            },
        )
        .expect("runs")
    };
    let mut g = c.benchmark_group("pce");
    g.sample_size(10);
    g.measurement_time(Duration::from_secs(60));
    g.bench_function("korayem2013_pce_whole_study_2_threads", |b| {
        b.iter(|| run(&pce))
    });
    g.measurement_time(Duration::from_secs(150));
    g.bench_function("korayem2013_saltelli_whole_study_2_threads", |b| {
        b.iter(|| run(&saltelli))
    });

    let points = pce.chaos_sample(pce.sampling.base_samples).expect("sample");
    let evaluator = StudyEvaluator::new(&pce);
    let batch = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap()
        .install(|| evaluate_all(&evaluator, &points, pce.dim(), &Silent, &stop));
    let names: Vec<String> = batch.output_names.iter().map(|n| n.to_string()).collect();
    g.measurement_time(Duration::from_secs(20));
    g.bench_function("fit_and_gate_1024_runs_two_outputs_2_threads", |b| {
        b.iter(|| {
            flexsa::chaos::analyze_given(
                &pce,
                points.clone(),
                &names,
                batch.columns.clone(),
                Some(2),
                &stop,
                vec![],
            )
            .expect("fits")
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
