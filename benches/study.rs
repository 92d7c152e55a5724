//! End-to-end study benchmarks (issue 4): sample, evaluate in parallel, analyse, report.
//!
//! `cargo bench --bench study` times the quick study (896 simulations) on 1 and 2 threads.
//! `FLEXSA_BENCH_FULL=1 cargo bench --bench study` adds the full korayem2013 study
//! (14,336 simulations; ten runs per thread count, so several minutes).

use std::sync::atomic::AtomicBool;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion};
use flexsa::batch::Silent;
use flexsa::pipeline;
use flexsa::study::Study;

fn load(name: &str) -> Study {
    let path = format!("{}/studies/{name}.json", env!("CARGO_MANIFEST_DIR"));
    Study::load(std::path::Path::new(&path)).expect("shipped study")
}

fn bench_study(c: &mut Criterion, name: &str, samples: usize, time_s: u64) {
    let study = load(name);
    let stop = AtomicBool::new(false);
    let mut group = c.benchmark_group(format!("study/{name}"));
    group.sample_size(samples);
    group.measurement_time(Duration::from_secs(time_s));
    for threads in [1, 2] {
        group.bench_function(format!("{threads}_threads"), |b| {
            b.iter(|| pipeline::run(&study, Some(threads), &Silent, &stop).expect("runs"))
        });
    }
    group.finish();
}

fn studies(c: &mut Criterion) {
    bench_study(c, "quick", 10, 20);
    if std::env::var_os("FLEXSA_BENCH_FULL").is_some() {
        bench_study(c, "korayem2013", 10, 300);
    }
}

criterion_group!(benches, studies);
criterion_main!(benches);
