//! The ratio analysis' bootstrap runs in parallel over resamples (issue 14); its draws come from
//! one seeded stream in resample order, so the analysis must not depend on the thread count.
//! (That each resample equals the former serial loop's to the last bit is checked in the
//! library's unit tests, `parallel_replicates_equal_the_serial_loop_bit_for_bit`, which see the
//! per-resample statistics.)

use flexsa::analysis::ratio::{ratio_analysis, ratio_analysis_clustered, RatioOptions};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

/// Designs with R over four decades and a U-shaped output with noise; ties in R and y from a
/// coarse grid on a share of the designs.
fn sample(n: usize, seed: u64) -> (Vec<f64>, Vec<f64>) {
    let mut rng = StdRng::seed_from_u64(seed);
    let r: Vec<f64> = (0..n)
        .map(|i| {
            let e = rng.random_range(5.0..9.0);
            10f64.powf(if i % 5 == 0 {
                (e * 4.0f64).round() / 4.0
            } else {
                e
            })
        })
        .collect();
    let y: Vec<f64> = r
        .iter()
        .enumerate()
        .map(|(i, r)| {
            let v = (r.log10() - 7.2).powi(2) + rng.random_range(0.0..1.5);
            if i % 7 == 0 {
                v.round()
            } else {
                v
            }
        })
        .collect();
    (r, y)
}

fn on_threads<T: Send>(threads: usize, job: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(job)
}

/// Truth: the brief's reproducibility rule. The JSON of the analysis (every bin, optimum,
/// interval and the summary) is the same string on 1, 2 and 3 threads, with single designs and
/// with clusters of 14 designs (a Saltelli base row of D = 6); 30 000 designs and 100 resamples
/// make 3e6 draws, more than one chunk of draws, so the chunked drawing is covered too.
#[test]
fn ratio_analysis_is_identical_on_one_two_and_three_threads() {
    let (r, y) = sample(30_000, 14);
    let clusters: Vec<usize> = (0..r.len()).map(|k| k / 14).collect();
    let opts = RatioOptions {
        bins: 20,
        bootstrap: 100,
        confidence: 0.95,
        seed: 2013,
    };
    let single = |t| {
        on_threads(t, || {
            serde_json::to_string(&ratio_analysis("ve", &r, &y, &opts).unwrap()).unwrap()
        })
    };
    let clustered = |t| {
        on_threads(t, || {
            let a = ratio_analysis_clustered("ve", &r, &y, &clusters, &opts).unwrap();
            serde_json::to_string(&a).unwrap()
        })
    };
    let (s1, c1) = (single(1), clustered(1));
    for t in [2, 3] {
        assert_eq!(single(t), s1, "single designs, {t} threads");
        assert_eq!(clustered(t), c1, "clusters, {t} threads");
    }
    // The two bootstraps differ (clusters move 14 designs at once), so neither check is vacuous.
    assert_ne!(s1, c1);
}
