//! Estimating S1, ST and S2 for D = 6, N = 2^16, two outputs, 1000 bootstrap resamples
//! (issue 3 target: under 2 s on the 2-core machine; issue 12: under 1 s with the default
//! estimator). SALib's time for the same job:
//! tests/fixtures/salib_bench.py.

use criterion::{criterion_group, criterion_main, Criterion};
use flexsa::analysis::{analyze_many, Estimator, SobolOptions};
use flexsa::sampling::{saltelli, Factor, FactorSpace, SaltelliOptions};

fn outputs() -> (flexsa::sampling::Layout, Vec<f64>, Vec<f64>) {
    let d = 6;
    let space = FactorSpace::new(
        (0..d)
            .map(|i| Factor::uniform(&format!("x{i}"), 0.0, 1.0))
            .collect(),
    )
    .unwrap();
    let opts = SaltelliOptions {
        base_samples: 1 << 16,
        second_order: true,
        ..Default::default()
    };
    let design = saltelli(&space, &opts).unwrap();
    let l = design.layout();
    // Two smooth outputs with interactions; the estimator's cost does not depend on the values.
    let (mut y1, mut y2) = (Vec::new(), Vec::new());
    for k in 0..l.evaluations() {
        let x = design.point(k);
        y1.push(
            x.iter()
                .enumerate()
                .map(|(i, v)| (i + 1) as f64 * v)
                .sum::<f64>()
                + x[0] * x[1],
        );
        y2.push((x[0] * 6.0).sin() + x[2] * x[3] * x[4] + x[5] * x[5]);
    }
    (l, y1, y2)
}

fn bench(c: &mut Criterion) {
    let (layout, y1, y2) = outputs();
    let mut g = c.benchmark_group("sobol");
    g.sample_size(10);
    // The default estimator, and SALib's (today's before issue 12), side by side.
    for estimator in [Estimator::default(), Estimator::Salib] {
        let opts = SobolOptions {
            bootstrap: 1000,
            confidence: 0.95,
            seed: 1,
            estimator,
        };
        let name = format!(
            "analyze_many_d6_n65536_two_outputs_1000_resamples_{}",
            estimator.name()
        );
        g.bench_function(name, |b| {
            b.iter(|| analyze_many(&layout, &[&y1, &y2], &opts).unwrap())
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
