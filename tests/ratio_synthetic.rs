//! Ratio analysis on synthetic outputs over the paper's six factors with a known truth:
//! L1, L2 ~ U(0.2, 1.4) m, T1, T2 ~ U(1, 4) mm, W1, W2 ~ U(4, 7) cm, sampled with a seeded RNG.
//! Seeds and noise levels are fixed before the first run, not tuned to pass.

use flexsa::analysis::ratio::{
    design_ratio, ratio_analysis, ratio_analysis_clustered, RatioAnalysis, RatioOptimum,
    RatioOptions, PER_M2_TO_PER_CM2,
};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use rand_distr::{Distribution, Normal};

const L: (f64, f64) = (0.2, 1.4);
const T: (f64, f64) = (0.001, 0.004);
const W: (f64, f64) = (0.04, 0.07);

/// R (1/m²) of `n` uniform designs, and x = log10 R in 1/cm².
fn designs(n: usize, rng: &mut StdRng) -> (Vec<f64>, Vec<f64>) {
    let mut u = |(a, b): (f64, f64)| rng.random_range(a..b);
    let r: Vec<f64> = (0..n)
        .map(|_| design_ratio(u(L), u(T), u(W), u(L), u(T), u(W)))
        .collect();
    let x = r.iter().map(|&r| (r * PER_M2_TO_PER_CM2).log10()).collect();
    (r, x)
}

fn noise(sd: f64, n: usize, rng: &mut StdRng) -> Vec<f64> {
    let normal = Normal::new(0.0, sd).unwrap();
    (0..n).map(|_| normal.sample(rng)).collect()
}

fn opts(seed: u64) -> RatioOptions {
    RatioOptions {
        seed,
        ..RatioOptions::default()
    }
}

/// Width in log10 R of the optimum's bin.
fn bin_width(a: &RatioAnalysis, opt: &RatioOptimum) -> f64 {
    let b = &a.bins[opt.bin];
    (b.r_max_cm2 / b.r_min_cm2).log10()
}

fn parabola(c: f64, sd: f64, seed: u64) -> RatioAnalysis {
    let mut rng = StdRng::seed_from_u64(seed);
    let (r, x) = designs(4000, &mut rng);
    let e = noise(sd, r.len(), &mut rng);
    let y: Vec<f64> = x.iter().zip(&e).map(|(x, e)| (x - c).powi(2) + e).collect();
    ratio_analysis("synthetic", &r, &y, &opts(seed)).unwrap()
}

/// Truth: y = (log10 R_cm2 - c)² + N(0, 0.2²) has its minimum at log10 R = c. For c at about the
/// 16 %, 50 % and 84 % points of log10 R (interior bins), the median and the mean optimum are
/// interior, their interval contains c and does not reach the edge bins.
/// At this noise the median of ~200 designs per bin has a standard error ~0.018, larger than the
/// rise of the parabola across a central bin (~0.01), so the argmin wanders over neighbouring bins
/// (the interval spans several); closeness to within one bin is checked in the low-noise test below.
#[test]
fn interior_optimum_is_recovered() {
    for (k, c) in [3.0, 3.5, 4.0].into_iter().enumerate() {
        let a = parabola(c, 0.2, 100 + k as u64);
        for opt in [&a.optimum_median, &a.optimum_mean] {
            let ctx = format!("c = {c}, {} optimum {opt:?}", opt.statistic);
            assert!(!opt.at_edge, "{ctx}");
            assert!(!opt.interval_reaches_edge, "{ctx}");
            assert!(opt.interior, "{ctx}");
            assert!(opt.log10_r_cm2.contains(c), "{ctx}");
            assert!(opt.log10_r_cm2.contains(opt.log10_r_cm2.value), "{ctx}");
            // The same location in the three units.
            assert!((opt.r_cm2.value.log10() - opt.log10_r_cm2.value).abs() < 1e-12);
            assert!((opt.r_m2.value * PER_M2_TO_PER_CM2 / opt.r_cm2.value - 1.0).abs() < 1e-12);
        }
        assert!(a.summary.contains("interior"), "{}", a.summary);
    }
}

/// Truth: with noise N(0, 0.02²), ten times below the parabola's rise across a central bin, the
/// binned argmin is the bin holding c or its neighbour, so the reported point lies within one bin
/// width of c, and the interval still contains c.
#[test]
fn interior_optimum_within_a_bin_at_low_noise() {
    for (k, c) in [3.0, 3.5, 4.0].into_iter().enumerate() {
        let a = parabola(c, 0.02, 150 + k as u64);
        for opt in [&a.optimum_median, &a.optimum_mean] {
            let ctx = format!("c = {c}, {} optimum {opt:?}", opt.statistic);
            assert!(
                (opt.log10_r_cm2.value - c).abs() <= bin_width(&a, opt),
                "{ctx}"
            );
            assert!(opt.log10_r_cm2.contains(c), "{ctx}");
            assert!(!opt.at_edge && !opt.interval_reaches_edge, "{ctx}");
        }
    }
}

/// Truth: c = 3.5 is the minimum of every replicate; over 40 independent replicates (2000 designs
/// each) the 95 % interval of the median optimum should contain it about 95 % of the time or more
/// (the interval is widened to whole bins). Fewer than 34 of 40 would have probability ~1 % if the
/// coverage were 95 %. The two-sided trend test should detect the interior optimum (power) in
/// nearly all replicates: the parabola falls and rises over ~1000 designs on each side.
#[test]
fn interior_optimum_interval_covers() {
    let c = 3.5;
    let (mut covered, mut detected) = (0, 0);
    for rep in 0..40u64 {
        let mut rng = StdRng::seed_from_u64(1000 + rep);
        let (r, x) = designs(2000, &mut rng);
        let e = noise(0.2, r.len(), &mut rng);
        let y: Vec<f64> = x.iter().zip(&e).map(|(x, e)| (x - c).powi(2) + e).collect();
        let a = ratio_analysis("synthetic", &r, &y, &opts(rep)).unwrap();
        covered += usize::from(a.optimum_median.log10_r_cm2.contains(c));
        detected += usize::from(a.optimum_median.interior);
    }
    assert!(covered >= 34, "covered {covered} of 40");
    assert!(
        detected >= 36,
        "interior optimum detected in {detected} of 40"
    );
}

/// Truth: y = log10 R + N(0, 0.05²) rises strictly with R, so the minimum is in the first bin
/// (at_edge, at the lower edge), its interval reaches the edge, and Spearman is near 1: for
/// near-normal x with Pearson rho = sd_x / sqrt(sd_x² + 0.05²) ~ 0.995, Spearman
/// (6/pi)·asin(rho/2) ~ 0.99. The falling mirror image y = -log10 R has its minimum at the upper edge.
#[test]
fn monotone_trend_raises_the_edge_flag() {
    let mut rng = StdRng::seed_from_u64(200);
    let (r, x) = designs(3000, &mut rng);
    let e = noise(0.05, r.len(), &mut rng);
    let y: Vec<f64> = x.iter().zip(&e).map(|(x, e)| x + e).collect();
    let a = ratio_analysis("rising", &r, &y, &opts(1)).unwrap();
    for opt in [&a.optimum_median, &a.optimum_mean] {
        assert!(opt.at_edge && opt.bin == 0, "{opt:?}");
        assert!(opt.interval_reaches_edge && !opt.interior);
    }
    assert!(a.spearman.value > 0.98, "{:?}", a.spearman);
    assert!(a.spearman.ci_low > 0.9, "{:?}", a.spearman);
    assert!(a.summary.contains("rises with R"), "{}", a.summary);
    assert!(a.summary.contains("lower edge"), "{}", a.summary);

    let y_falling: Vec<f64> = y.iter().map(|v| -v).collect();
    let a = ratio_analysis("falling", &r, &y_falling, &opts(1)).unwrap();
    assert!(a.optimum_median.at_edge && a.optimum_median.bin == a.bins.len() - 1);
    assert!(a.spearman.ci_high < -0.9);
    assert!(a.summary.contains("upper edge"), "{}", a.summary);
}

/// Truth: y ~ N(0, 1) independent of R. Spearman's interval contains 0; the correlation ratio
/// passes the one-way ANOVA F-test of "no bin effect" (F = (eta²/(k-1)) / ((1-eta²)/(n-k)) below
/// the 99.9 % point of F(k-1, n-k), statrs); the bias-corrected share is below 1 % and its
/// interval contains 0.
#[test]
fn independent_output_shows_no_effect() {
    use statrs::distribution::{ContinuousCDF, FisherSnedecor};
    let mut rng = StdRng::seed_from_u64(300);
    let (r, _) = designs(4000, &mut rng);
    let y = noise(1.0, r.len(), &mut rng);
    let a = ratio_analysis("null", &r, &y, &opts(2)).unwrap();
    assert!(a.spearman.contains(0.0), "{:?}", a.spearman);
    let (n, k) = (a.used as f64, a.bins.len() as f64);
    let eta2 = a.explained_share.value;
    let f = (eta2 / (k - 1.0)) / ((1.0 - eta2) / (n - k));
    let f999 = FisherSnedecor::new(k - 1.0, n - k)
        .unwrap()
        .inverse_cdf(0.999);
    assert!(f < f999, "F = {f}, 99.9 % point {f999}");
    assert!(a.explained_share_adjusted.value.abs() < 0.01);
    assert!(
        a.explained_share_adjusted.contains(0.0),
        "{:?}",
        a.explained_share_adjusted
    );
    assert!(
        a.summary.contains("no overall monotone trend"),
        "{}",
        a.summary
    );
    // With no effect the argmin bin is noise, so no interior optimum may be claimed.
    assert!(!a.optimum_median.interior && !a.optimum_mean.interior);
    assert!(!a.summary.contains("is interior"), "{}", a.summary);
}

/// Truth: y independent of R, so Spearman's rho and the explained share are 0 and there is no
/// optimum. Over 40 replicates (500 designs each) the 95 % intervals should contain 0 about 38
/// times; fewer than 34 has probability ~1 % at 95 % coverage. An interior optimum needs two
/// one-sided 2.5 % tests to pass, so it should be claimed in at most a few percent of replicates;
/// more than 2 of 40 is unlikely (P ~ 0.3 even at a 5 % rate, ~1e-5 at the ~1/3 rate seen when
/// "location interval clear of the edge bins" was the criterion: 13 of these 40).
#[test]
fn null_intervals_cover_zero() {
    let (mut rho_cov, mut share_cov, mut false_interior) = (0, 0, 0);
    for rep in 0..40u64 {
        let mut rng = StdRng::seed_from_u64(2000 + rep);
        let (r, _) = designs(500, &mut rng);
        let y = noise(1.0, r.len(), &mut rng);
        let a = ratio_analysis("null", &r, &y, &opts(rep)).unwrap();
        rho_cov += usize::from(a.spearman.contains(0.0));
        share_cov += usize::from(a.explained_share_adjusted.contains(0.0));
        false_interior += usize::from(a.optimum_median.interior);
    }
    assert!(
        false_interior <= 2,
        "interior optimum claimed in {false_interior} of 40"
    );
    assert!(rho_cov >= 34, "Spearman covered 0 in {rho_cov} of 40");
    assert!(
        share_cov >= 34,
        "explained share covered 0 in {share_cov} of 40"
    );
}

/// Variance of log10 U for U ~ U(a, b), from E[ln U] = [u ln u - u]/(b-a) and
/// E[(ln U)²] = [u (ln u)² - 2u ln u + 2u]/(b-a) over [a, b].
fn var_log10_uniform((a, b): (f64, f64)) -> f64 {
    let m1 = |u: f64| u * u.ln() - u;
    let m2 = |u: f64| u * u.ln().powi(2) - 2.0 * u * u.ln() + 2.0 * u;
    let e1 = (m1(b) - m1(a)) / (b - a);
    let e2 = (m2(b) - m2(a)) / (b - a);
    (e2 - e1 * e1) / std::f64::consts::LN_10.powi(2)
}

/// Truth: y = log10 R + e with e independent and Var(e) = Var(log10 R), so R explains exactly half
/// the variance; Var(log10 R) = 2·(Var log10 L + Var log10 T + Var log10 W) analytically
/// (independent uniform factors), checked against the sample. Binning keeps only the between-bin
/// part of log10 R, so the share the bins can explain is 0.5·eta²(log10 R on the same bins): that
/// is what the bias-corrected share estimates and what its interval must contain (the ~1.5 % of
/// Var(log10 R) inside 20 bins is the documented downward binning bias).
#[test]
fn explained_share_recovers_a_known_half() {
    let var_x = 2.0 * (var_log10_uniform(L) + var_log10_uniform(T) + var_log10_uniform(W));
    let mut rng = StdRng::seed_from_u64(400);
    let (r, x) = designs(4000, &mut rng);
    let mean_x = x.iter().sum::<f64>() / x.len() as f64;
    let sample_var_x = x.iter().map(|v| (v - mean_x).powi(2)).sum::<f64>() / (x.len() - 1) as f64;
    assert!(
        (sample_var_x / var_x - 1.0).abs() < 0.05,
        "{sample_var_x} vs {var_x}"
    );
    let e = noise(var_x.sqrt(), r.len(), &mut rng);
    let y: Vec<f64> = x.iter().zip(&e).map(|(x, e)| x + e).collect();
    let a = ratio_analysis("half", &r, &y, &opts(3)).unwrap();
    let binned_x = ratio_analysis("x", &r, &x, &opts(3))
        .unwrap()
        .explained_share
        .value;
    assert!(binned_x > 0.95 && binned_x < 1.0, "{binned_x}");
    let truth = 0.5 * binned_x;
    assert!(
        a.explained_share_adjusted.contains(truth),
        "{:?} vs {truth}",
        a.explained_share_adjusted
    );
    assert!(
        a.summary.contains("explains 4") || a.summary.contains("explains 5"),
        "{}",
        a.summary
    );
}

/// Truth: the result depends only on inputs and seed: identical JSON on repeated calls and inside
/// rayon pools of 1 and 2 threads; another seed moves the intervals but not the point values.
#[test]
fn deterministic_for_a_seed_on_any_thread_count() {
    let mut rng = StdRng::seed_from_u64(500);
    let (r, x) = designs(1000, &mut rng);
    let e = noise(0.2, r.len(), &mut rng);
    let y: Vec<f64> = x
        .iter()
        .zip(&e)
        .map(|(x, e)| (x - 3.5).powi(2) + e)
        .collect();
    let run = |threads: usize, seed: u64| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| serde_json::to_string(&ratio_analysis("ve", &r, &y, &opts(seed)).unwrap()))
            .unwrap()
    };
    let one = run(1, 9);
    assert_eq!(one, run(2, 9));
    assert_eq!(one, run(1, 9));
    let a9 = ratio_analysis("ve", &r, &y, &opts(9)).unwrap();
    let a10 = ratio_analysis("ve", &r, &y, &opts(10)).unwrap();
    assert_eq!(a9.spearman.value, a10.spearman.value);
    assert_ne!(a9.spearman.ci_low, a10.spearman.ci_low);
}

/// Truth: duplicating every design 5 times and resampling the copies together as one cluster is
/// the same bootstrap as resampling the originals (average ranks of the copies are an affine map
/// of the originals' ranks, and the RNG draws the same cluster indices), so Spearman and its
/// interval are equal. Resampling the copies independently treats 5000 designs as independent
/// and narrows the interval by about sqrt(5) ~ 2.2.
#[test]
fn clusters_are_resampled_together() {
    let mut rng = StdRng::seed_from_u64(600);
    let (r, x) = designs(1000, &mut rng);
    let e = noise(0.5, r.len(), &mut rng);
    let y: Vec<f64> = x.iter().zip(&e).map(|(x, e)| x + e).collect();
    let base = ratio_analysis("ve", &r, &y, &opts(4)).unwrap();

    let rep = |v: &[f64]| -> Vec<f64> { v.iter().flat_map(|&a| [a; 5]).collect() };
    let (r5, y5) = (rep(&r), rep(&y));
    let ids: Vec<usize> = (0..r.len()).flat_map(|i| [i; 5]).collect();
    let clustered = ratio_analysis_clustered("ve", &r5, &y5, &ids, &opts(4)).unwrap();
    for (p, q) in [
        (base.spearman.value, clustered.spearman.value),
        (base.spearman.ci_low, clustered.spearman.ci_low),
        (base.spearman.ci_high, clustered.spearman.ci_high),
    ] {
        assert!((p - q).abs() < 1e-12, "{p} vs {q}");
    }
    let naive = ratio_analysis("ve", &r5, &y5, &opts(4)).unwrap();
    let width = |a: &RatioAnalysis| a.spearman.ci_high - a.spearman.ci_low;
    assert!(
        width(&clustered) > 1.8 * width(&naive),
        "{} vs {}",
        width(&clustered),
        width(&naive)
    );
    assert!(ratio_analysis_clustered("ve", &r, &y, &ids, &opts(4)).is_err());
}

/// Truth: in a Saltelli design over seven factors (the six dimensions and a seventh, z), row j
/// yields A_j, B_j and the seven AB_i,j (A_j with column i from B_j); an output y = z + small noise
/// is independent of R, so Spearman's rho is 0, but the nine designs of a row share z in eight of
/// them, so they are far from independent. Resampling whole rows (clusters) should keep the
/// 95 % interval's coverage of 0 near nominal (>= 34 of 40), where resampling designs as if
/// independent gives intervals too narrow (coverage clearly below nominal: <= 33 of 40, which at a
/// true 95 % would have probability ~1 %).
#[test]
fn clustered_bootstrap_keeps_coverage_on_saltelli_rows() {
    let bounds = [L, L, T, T, W, W, (0.0, 1.0)];
    let (mut clustered_cov, mut naive_cov, mut width_ratio) = (0, 0, 0.0);
    for rep in 0..40u64 {
        let mut rng = StdRng::seed_from_u64(3000 + rep);
        let (mut r, mut y, mut ids) = (Vec::new(), Vec::new(), Vec::new());
        let row = |rng: &mut StdRng| bounds.map(|(a, b)| rng.random_range(a..b));
        for j in 0..64 {
            let (a, b) = (row(&mut rng), row(&mut rng));
            let mut designs = vec![a, b];
            for i in 0..7 {
                let mut ab = a;
                ab[i] = b[i];
                designs.push(ab);
            }
            for d in designs {
                r.push(design_ratio(d[0], d[2], d[4], d[1], d[3], d[5]));
                y.push(d[6] + 0.01 * rng.random_range(-1.0..1.0));
                ids.push(j);
            }
        }
        let o = RatioOptions {
            bins: 10,
            ..opts(rep)
        };
        let c = ratio_analysis_clustered("z", &r, &y, &ids, &o).unwrap();
        let n = ratio_analysis("z", &r, &y, &o).unwrap();
        clustered_cov += usize::from(c.spearman.contains(0.0));
        naive_cov += usize::from(n.spearman.contains(0.0));
        width_ratio += (c.spearman.ci_high - c.spearman.ci_low)
            / (n.spearman.ci_high - n.spearman.ci_low)
            / 40.0;
    }
    assert!(
        clustered_cov >= 34,
        "clustered covered 0 in {clustered_cov} of 40"
    );
    // Observed when written: naive 28 of 40, clustered intervals ~2.0 times wider.
    assert!(naive_cov <= 33, "naive covered 0 in {naive_cov} of 40");
    assert!(width_ratio > 1.5, "clustered / naive width {width_ratio}");
}
