//! The store's cost on the batch (issue 9: at most 5 %), as a paired benchmark: the same study
//! run alternately without and with a store (a new store file each time, so every evaluation
//! is written), in one process, so both see the same machine state; the figure is the median of
//! the per-pair ratios (with / without), with the medians of each.
//!
//! `cargo bench --bench store` times the checksum of one row, then runs the quick study (896
//! simulations, 10 pairs) and the writer alone on a cheap model (Ishigami, 131,072 rows: the
//! cost per stored row).
//! `FLEXSA_BENCH_FULL=1 cargo bench --bench store` adds korayem2013 (14,336 simulations,
//! 3 pairs; `FLEXSA_BENCH_FULL_PAIRS=N` changes that). `FLEXSA_BENCH_PAIRS=N` changes the
//! number of pairs of the others. Besides wall time it reports the ratio of CPU time (user +
//! system, every thread of the process), which other processes on a shared machine disturb
//! less than wall time.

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

/// CPU time of this process so far (user + system, all threads), s; Linux `/proc/self/stat`
/// (clock ticks, usually 100 per second), 0 elsewhere.
fn cpu_s() -> f64 {
    let Ok(stat) = std::fs::read_to_string("/proc/self/stat") else {
        return 0.0;
    };
    // Fields after the command name (which is in parentheses): utime is the 12th, stime the 13th.
    let rest = stat.rsplit_once(')').map_or("", |(_, r)| r);
    let f: Vec<f64> = rest
        .split_whitespace()
        .skip(11)
        .take(2)
        .filter_map(|v| v.parse().ok())
        .collect();
    f.iter().sum::<f64>() / 100.0
}

/// Wall and CPU seconds of one run.
fn once(study: &Study, text: &str, store: Option<&std::path::Path>) -> (f64, f64) {
    let stop = AtomicBool::new(false);
    let cpu = cpu_s();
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
    (start.elapsed().as_secs_f64(), cpu_s() - cpu)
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
    let (mut without, mut with, mut ratios, mut cpu_ratios) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new());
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
        without.push(a.0);
        with.push(b.0);
        ratios.push(b.0 / a.0);
        cpu_ratios.push(b.1 / a.1);
    }
    let range = |r: &[f64]| {
        let mut r = r.to_vec();
        r.sort_by(f64::total_cmp);
        (r[0], r[r.len() - 1])
    };
    let (lo, hi) = range(&ratios);
    let (clo, chi) = range(&cpu_ratios);
    println!(
        "{label}: {pairs} pairs, {} evaluations; median wall without store {:.3} s, with store {:.3} s; median wall ratio {:.4} (range {lo:.4} to {hi:.4}); median CPU-time ratio {:.4} (range {clo:.4} to {chi:.4})",
        study.evaluations(),
        median(without),
        median(with),
        median(ratios),
        median(cpu_ratios),
    );
}

/// The checksum alone (issue 32: at most 2 % of a run), on a row the size of the arm's: 6
/// factor values and every output group's outputs (the most), as the writer hashes each row.
fn checksum_cost() {
    let outputs = flexsa::model::OutputGroups::ALL.names().len();
    let x: Vec<u8> = (0..6 * 8).map(|i| i as u8).collect();
    let y: Vec<u8> = (0..outputs * 8).map(|i| (i * 7) as u8).collect();
    let rows = 200_000;
    let start = Instant::now();
    let mut sink = 0i64;
    for base_row in 0..rows {
        sink ^= flexsa::store::checksum::Columns {
            base_row,
            block: 3,
            x: &x,
            y: &y,
            status: "ok",
            failure_kind: None,
            error: None,
            outside_small_deflection: 0,
            above_yield: 0,
        }
        .checksum();
    }
    let per_row = start.elapsed().as_secs_f64() / rows as f64;
    println!(
        "store/checksum (an arm row: 6 factors, {outputs} outputs): {:.2} us per row ({sink:x})",
        per_row * 1e6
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
    checksum_cost();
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
        let full_pairs = std::env::var("FLEXSA_BENCH_FULL_PAIRS")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(3);
        paired("store/korayem2013", &full, &text, full_pairs);
    }
}
