//! The store's cost on the batch (issue 9: at most 5 %), as a paired benchmark: the same study
//! run alternately without and with a store (a new store file each time, so every evaluation
//! is written), in one process, so both see the same machine state; the figure is the median of
//! the per-pair ratios (with / without), with the medians of each.
//!
//! `cargo bench --bench store` runs the quick study (896 simulations, 10 pairs) and the
//! writer alone on a cheap model (Ishigami, 131,072 rows: the cost per stored row).
//! `FLEXSA_BENCH_FULL=1 cargo bench --bench store` adds korayem2013 (14,336 simulations,
//! 3 pairs). `FLEXSA_BENCH_PAIRS=N` changes the number of pairs.

use std::sync::atomic::AtomicBool;
use std::time::Instant;

use flexsa::batch::Silent;
use flexsa::pipeline::{self, RunOptions, StoreTarget};
use flexsa::study::Study;

fn load(name: &str) -> (Study, String) {
    let path = format!("{}/studies/{name}.json", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).expect("shipped study");
    (Study::parse(&text).expect("valid"), text)
}

fn once(study: &Study, text: &str, store: Option<&std::path::Path>) -> f64 {
    let stop = AtomicBool::new(false);
    let start = Instant::now();
    let report = pipeline::run_with(
        study,
        &RunOptions {
            threads: None,
            store: store.map(|p| StoreTarget {
                path: p.to_path_buf(),
                fresh: false,
            }),
            study_text: text,
            command_line: Vec::new(),
            observer: &Silent,
            stop: &stop,
        },
    )
    .expect("the study runs");
    assert_eq!(report.run.evaluations_reused, 0);
    start.elapsed().as_secs_f64()
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        (v[n / 2 - 1] + v[n / 2]) / 2.0
    }
}

fn paired(label: &str, study: &Study, text: &str, pairs: usize) {
    let dir = tempfile::tempdir().expect("a temporary directory");
    let (mut without, mut with, mut ratios) = (Vec::new(), Vec::new(), Vec::new());
    once(study, text, None); // warm-up
    for i in 0..pairs {
        let store = dir.path().join(format!("s{i}.sqlite"));
        // Alternate which goes first, so drift favours neither.
        let (a, b) = if i % 2 == 0 {
            let a = once(study, text, None);
            (a, once(study, text, Some(&store)))
        } else {
            let b = once(study, text, Some(&store));
            (once(study, text, None), b)
        };
        without.push(a);
        with.push(b);
        ratios.push(b / a);
    }
    let spread = {
        let mut r = ratios.clone();
        r.sort_by(f64::total_cmp);
        (r[0], r[r.len() - 1])
    };
    println!(
        "{label}: {pairs} pairs, {} evaluations; median without store {:.3} s, with store {:.3} s; median ratio {:.4} (range {:.4} to {:.4})",
        study.evaluations(),
        median(without),
        median(with),
        median(ratios),
        spread.0,
        spread.1
    );
}

fn main() {
    // `cargo bench` passes --bench; `cargo test --benches` passes nothing useful: run only
    // under `cargo bench`.
    if !std::env::args().any(|a| a == "--bench") {
        return;
    }
    let pairs = |default: usize| {
        std::env::var("FLEXSA_BENCH_PAIRS")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(default)
    };
    let (ishigami, text) = load("ishigami");
    let mut cheap = ishigami.clone();
    cheap.sampling.base_samples = 16384;
    paired(
        "store/writer (ishigami, cost per row)",
        &cheap,
        &text,
        pairs(10),
    );
    let (quick, text) = load("quick");
    paired("store/quick", &quick, &text, pairs(10));
    if std::env::var_os("FLEXSA_BENCH_FULL").is_some() {
        let (full, text) = load("korayem2013");
        paired("store/korayem2013", &full, &text, pairs(3));
    }
}
