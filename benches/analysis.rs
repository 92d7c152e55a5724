//! The analysis alone (issue 14): everything a run does after the evaluations, for the
//! korayem2013 study's shape (D = 6, second order, 1000 resamples, two outputs ve and md on the
//! log10 scale): Sobol indices with their bootstrap and their convergence, the ratio analysis
//! with its clustered bootstrap, the trade-offs against mass and the report sections, through
//! `pipeline::analyze_external` (the `flexsa analyze` path) on 2 threads.
//! Targets (issue 31): N = 8192 (114 688 designs) at most 2 s, N = 65536 (917 504 designs) at
//! most 20 s.
//!
//! The outputs come from a cheap stand-in for the arm (`common/stand_in.rs`).
//!
//! `cargo bench --bench analysis` runs both sizes; `cargo bench --bench analysis -- n8192` one.

use std::sync::atomic::AtomicBool;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion};
use flexsa::pipeline;

#[path = "common/stand_in.rs"]
mod stand_in;
use stand_in::{stand_in, study};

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
