//! The source paper's single design parameter R = L1·L2 / (T1·T2·W1·W2) and what the evaluated
//! designs say about it: the output binned against log10 R, the R that minimises it, Spearman's
//! rank correlation and the share of the output's variance that R alone explains, each with a
//! seeded bootstrap interval.
//!
//! # Units
//! R has units of 1/length². The library takes R in 1/m² (SI, [`design_ratio`]) and reports it
//! in both 1/m² and 1/cm² (the paper's unit). Since 1 cm = 0.01 m, 1 1/cm² = 1e4 1/m², so a value
//! in 1/cm² is 1e-4 times the same R in 1/m² ([`PER_M2_TO_PER_CM2`]). All log10 R values are of
//! R in 1/cm².
//!
//! # How to read the optimum
//! The optimum is the equal-count bin of log10 R whose median (or mean) output is lowest. It is a
//! statement about bins, so it cannot locate a minimum more finely than one bin, and its interval
//! is widened to the edges of the bins it spans. Two biases to keep in mind:
//! - The bin statistic mixes the effect of R with the spread that the other factors cause at that
//!   R. For a non-negative, skewed output (vibration energy) a bin where the other factors spread
//!   the output less gets a lower median and mean even if R itself acts no better there, so the
//!   argmin drifts toward where the within-bin spread is lowest. Read `p10`/`p90` of the bins next
//!   to the optimum; the bootstrap does not remove this bias.
//! - The argmin of noisy estimates favours the bins whose estimate is noisiest, and where the
//!   binned curve is flat the argmin is decided by noise. A wide location interval says so (the
//!   bins it spans are indistinguishable), but a narrow one does not prove the contrary (below).
//!
//! An interior optimum is supported (`interior`) only when the output significantly falls with R
//! in the bins below the optimum and rises in the bins above it (Spearman on each side, the
//! optimum's bin left out; a "two-lines" test of a U shape). The location interval alone cannot
//! say this: the bootstrap of an argmin is overconfident, because every resample favours the bin
//! the sample already favours; with an output independent of R about a third of location
//! intervals miss both edge bins. A minimum in the first or last bin means a monotone trend over
//! the sampled range, not an optimum. When `explained_share_adjusted` is small, R is not a sound
//! design rule whatever its optimum.
//!
//! # Bootstrap
//! Designs (or clusters of designs, [`ratio_analysis_clustered`]) are resampled with replacement
//! from one seeded RNG stream, drawn serially in resample order; the resamples are then evaluated in
//! parallel (`resample`), each exactly as a serial loop would, so the result depends only on the
//! inputs and the seed, never on the thread count. Bin membership is fixed from the full sample (each design keeps its bin in
//! every resample) so that the interval is a statement about the reported bins and the location is
//! comparable across resamples; recomputing edges per resample would move the bins under the
//! reader and mix partition noise into the location. Each resample is evaluated from per-design
//! multiplicities in O(n) time (no sort per resample), which is why the quantiles here are
//! hand-written: statrs has no quantile with multiplicities.
//!
//! Resampling single designs assumes they are independent. The designs of a Saltelli scheme are
//! not (row j of A, B and every AB_i share coordinates); pass the base-row index as the cluster of
//! each design to [`ratio_analysis_clustered`], or the intervals come out too narrow.

mod resample;

use rayon::prelude::*;
use serde::Serialize;

/// Multiply R in 1/m² by this to get R in 1/cm² (1 1/cm² = 1e4 1/m²).
pub const PER_M2_TO_PER_CM2: f64 = 1e-4;

/// Fewest designs per bin that [`ratio_analysis`] accepts: below it a bin's median, 10th and 90th
/// percentiles are little more than single values, and bootstrap resamples leave bins empty.
pub const MIN_DESIGNS_PER_BIN: usize = 5;

/// Fewest bootstrap resamples accepted: with fewer, a 95 % percentile interval rests on one or two
/// resamples in each tail.
pub const MIN_BOOTSTRAP: usize = 100;

/// R = L1·L2 / (T1·T2·W1·W2) in 1/m², from link lengths L, thicknesses T and widths W in m.
///
/// Multiply by [`PER_M2_TO_PER_CM2`] (1e-4) for the paper's 1/cm².
/// Example: L = 20 cm, T = 0.4 cm, W = 7 cm on both links gives 5.102e5 1/m² = 51.02 1/cm².
pub fn design_ratio(l1: f64, t1: f64, w1: f64, l2: f64, t2: f64, w2: f64) -> f64 {
    (l1 * l2) / (t1 * t2 * w1 * w2)
}

/// Smallest and largest R (1/m²) reachable in a box of positive bounds (lo, hi) on each dimension
/// (m). R grows with L and falls with T and W, so its extremes lie at corners of the box.
pub fn design_ratio_range(
    l1: (f64, f64),
    t1: (f64, f64),
    w1: (f64, f64),
    l2: (f64, f64),
    t2: (f64, f64),
    w2: (f64, f64),
) -> (f64, f64) {
    (
        design_ratio(l1.0, t1.1, w1.1, l2.0, t2.1, w2.1),
        design_ratio(l1.1, t1.0, w1.0, l2.1, t2.0, w2.0),
    )
}

/// Settings of [`ratio_analysis`].
#[derive(Clone, Debug)]
pub struct RatioOptions {
    /// Number of equal-count bins over log10 R (default 20, at least 2).
    pub bins: usize,
    /// Bootstrap resamples (default 1000, at least [`MIN_BOOTSTRAP`]).
    pub bootstrap: usize,
    /// Confidence level of the percentile intervals, strictly between 0 and 1 (default 0.95).
    pub confidence: f64,
    /// Seed of the bootstrap RNG.
    pub seed: u64,
}

impl Default for RatioOptions {
    fn default() -> Self {
        RatioOptions {
            bins: 20,
            bootstrap: 1000,
            confidence: 0.95,
            seed: 0,
        }
    }
}

/// A point estimate with its bootstrap percentile interval.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Interval {
    pub value: f64,
    pub ci_low: f64,
    pub ci_high: f64,
}

impl Interval {
    /// Whether `x` lies in [ci_low, ci_high].
    pub fn contains(&self, x: f64) -> bool {
        self.ci_low <= x && x <= self.ci_high
    }
}

/// One equal-count bin of log10 R and the output's distribution in it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RatioBin {
    /// Lower and upper edge of the bin in 1/cm². The bins tile the sampled range: the outer edges
    /// are the smallest and largest sampled R, an inner edge is the geometric mean of the two
    /// neighbouring designs' R (the midpoint in log10 R).
    pub r_min_cm2: f64,
    pub r_max_cm2: f64,
    /// The same edges in 1/m².
    pub r_min_m2: f64,
    pub r_max_m2: f64,
    /// Median log10 R (R in 1/cm²) of the bin's designs: where the bin is reported to sit.
    pub log10_r_cm2: f64,
    /// Designs in the bin.
    pub count: usize,
    /// Mean, median, 10th and 90th percentile of the output in the bin (percentiles by linear
    /// interpolation between order statistics, R's type 7).
    pub mean: f64,
    pub median: f64,
    pub p10: f64,
    pub p90: f64,
}

/// The bin whose median (or mean) output is lowest, and how sure its location is.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RatioOptimum {
    /// "median" or "mean": the bin statistic minimised.
    pub statistic: String,
    /// Index into [`RatioAnalysis::bins`] of the minimising bin (lowest index on a tie).
    pub bin: usize,
    /// The minimised statistic's value in that bin (output units).
    pub output_value: f64,
    /// log10 of R (1/cm²): value = the bin's median log10 R. The interval runs from the lower edge
    /// of the lowest to the upper edge of the highest bin in the bootstrap percentile interval of
    /// the minimising bin's index (rounded outward to whole bins, and widened to include `bin`
    /// itself), so it carries the one-bin resolution of the estimate.
    pub log10_r_cm2: Interval,
    /// The same location as R in 1/cm².
    pub r_cm2: Interval,
    /// The same location as R in 1/m².
    pub r_m2: Interval,
    /// The minimum is in the first or last bin: a monotone trend over the sampled range, not an
    /// interior optimum.
    pub at_edge: bool,
    /// The location interval includes the first or last bin. Descriptive only: the bootstrap of an
    /// argmin is overconfident (resamples favour the bin the sample already favours), so an
    /// interval clear of the edges is not evidence of an interior optimum; see `interior`.
    pub interval_reaches_edge: bool,
    /// An interior optimum is supported: the output falls with R below the optimum's bin
    /// (`spearman_below`'s interval below 0) and rises with R above it (`spearman_above`'s
    /// interval above 0). False at an edge.
    pub interior: bool,
    /// Spearman's rho of R and the output over the designs in the bins below the optimum's bin
    /// (the bin itself left out so that its selection as the lowest does not tilt the trend), with
    /// its bootstrap interval; None when the optimum is in the first bin.
    pub spearman_below: Option<Interval>,
    /// The same over the bins above; None when the optimum is in the last bin.
    pub spearman_above: Option<Interval>,
    /// Lowest and highest bin index inside the interval.
    pub ci_bins: [usize; 2],
    /// Share of bootstrap resamples whose minimising bin is `bin`.
    pub bootstrap_share: f64,
}

/// What the evaluated designs say about R for one output.
#[derive(Clone, Debug, Serialize)]
pub struct RatioAnalysis {
    pub output: String,
    /// Designs with a finite output, all used.
    pub used: usize,
    /// Designs skipped because their output was NaN or infinite.
    pub skipped_nonfinite: usize,
    /// Smallest and largest R of the used designs, 1/cm².
    pub sampled_r_cm2: [f64; 2],
    /// Equal-count bins over log10 R, in increasing R.
    pub bins: Vec<RatioBin>,
    pub optimum_median: RatioOptimum,
    pub optimum_mean: RatioOptimum,
    /// Spearman's rank correlation of R and the output (average ranks for ties).
    pub spearman: Interval,
    /// Share of the output's variance explained by R alone, estimated by the correlation ratio
    /// eta² = Var(E[y | bin]) / Var(y) over the same bins (the first-order index of R, estimated
    /// by binning). Biased upward with few designs per bin: when y does not depend on R at all its
    /// expectation is (bins - 1)/(used - 1), not 0. Biased downward when E[y | R] varies within a
    /// bin. Prefer `explained_share_adjusted` for the value.
    pub explained_share: Interval,
    /// Bias-corrected correlation ratio epsilon² = 1 - (1 - eta²)(n - 1)/(n - bins), which is about
    /// 0 when y does not depend on R; it can be slightly negative. Its interval is the bootstrap
    /// percentile interval shifted by the bootstrap's estimate of bias (see the module docs). The
    /// summary quotes this value.
    pub explained_share_adjusted: Interval,
    /// Bootstrap resamples and confidence level behind the intervals.
    pub bootstrap: usize,
    pub confidence: f64,
    /// One sentence on what the evidence supports.
    pub summary: String,
}

/// Why a ratio analysis could not be done.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum RatioError {
    #[error("ratio analysis of '{output}': r_per_m2 has {r_len} values but y has {y_len}; both need one value per design")]
    LengthMismatch {
        output: String,
        r_len: usize,
        y_len: usize,
    },
    #[error("ratio analysis of '{output}': clusters has {clusters_len} values but r_per_m2 has {r_len}; both need one value per design")]
    ClusterLengthMismatch {
        output: String,
        r_len: usize,
        clusters_len: usize,
    },
    #[error("ratio analysis of '{output}': r_per_m2[{index}] = {value}; the design ratio must be finite and > 0 (1/m^2)")]
    InvalidRatio {
        output: String,
        index: usize,
        value: f64,
    },
    #[error("ratio analysis: bins = {bins}; at least 2 bins are required")]
    TooFewBins { bins: usize },
    #[error("ratio analysis of '{output}': {used} designs with a finite output ({skipped} non-finite skipped) are too few for {bins} bins; at least {needed} ({MIN_DESIGNS_PER_BIN} per bin) are required: lower `bins` or evaluate more designs")]
    TooFewPoints {
        output: String,
        used: usize,
        skipped: usize,
        bins: usize,
        needed: usize,
    },
    #[error(
        "ratio analysis: bootstrap = {bootstrap}; at least {MIN_BOOTSTRAP} resamples are required"
    )]
    TooFewResamples { bootstrap: usize },
    #[error("ratio analysis: confidence = {confidence}; it must lie strictly between 0 and 1")]
    InvalidConfidence { confidence: f64 },
    #[error("ratio analysis of '{output}': r_per_m2 is {value} for every used design; there is no range of R to analyse")]
    ConstantRatio { output: String, value: f64 },
    #[error("ratio analysis of '{output}': the output is {value} for every used design; rank correlation and explained share are undefined")]
    ConstantOutput { output: String, value: f64 },
    #[error("ratio analysis of '{output}': {clusters} clusters; at most {max} are allowed")]
    TooManyClusters {
        output: String,
        clusters: usize,
        max: usize,
    },
}

/// Ratio analysis of one output `y` against the design ratio `r_per_m2` (1/m², one value per
/// design), resampling designs independently. Designs with a non-finite output are skipped and
/// counted; an R that is not finite and positive is an error.
pub fn ratio_analysis(
    output: &str,
    r_per_m2: &[f64],
    y: &[f64],
    opts: &RatioOptions,
) -> Result<RatioAnalysis, RatioError> {
    analyze_one(output, r_per_m2, y, None, opts, &resample::Workers::new())
}

/// Heap bytes per design of one output's ratio analysis apart from its bootstrap's workers:
/// the prepared designs (eight vectors of 8 bytes per design), both optima's sides (32), the
/// full-sample statistics' buffers (20) and the bootstrap's copies in each pass' order
/// ([`resample::ORDERS_BYTES_PER_DESIGN`]). The peak a counting allocator measures is held to
/// the estimate this gives in `tests/memory_estimate.rs`.
const BYTES_PER_DESIGN: usize = 64 + 32 + 20 + resample::ORDERS_BYTES_PER_DESIGN;

/// The most heap bytes [`ratio_analyses_clustered`] holds for `outputs` outputs of `designs`
/// designs in `clusters` clusters with `bootstrap` resamples on `threads` workers (before any
/// analysis runs: for the memory estimate of a run): each output analysed at once (one per
/// worker, at most one per output) with its chunks of draws, and one set of the workers'
/// buffers, which their bootstraps share.
pub fn analyses_bytes(
    designs: usize,
    clusters: usize,
    bootstrap: usize,
    threads: usize,
    outputs: usize,
) -> usize {
    let threads = threads.max(1);
    let at_once = outputs.min(threads).max(1);
    let one = designs * BYTES_PER_DESIGN + resample::draws_bytes(clusters, bootstrap, threads);
    at_once * one + resample::workers_bytes(designs, clusters, threads)
}

/// As [`ratio_analysis`], but the bootstrap resamples whole clusters: designs with the same
/// `clusters` value are drawn together (ids are arbitrary labels). Use the base-row index of a
/// Saltelli design so that its correlated designs are not treated as independent.
pub fn ratio_analysis_clustered(
    output: &str,
    r_per_m2: &[f64],
    y: &[f64],
    clusters: &[usize],
    opts: &RatioOptions,
) -> Result<RatioAnalysis, RatioError> {
    let mut one = ratio_analyses_clustered(&[(output, y)], r_per_m2, clusters, opts);
    one.pop().expect("one analysis per output")
}

/// [`ratio_analysis_clustered`] of each of `outputs` (name and values, one per design) over the
/// same designs: analysed in parallel, in output order, their bootstraps sharing one set of
/// the workers' buffers (so that a pool of T workers holds T of them, not T per output).
pub fn ratio_analyses_clustered(
    outputs: &[(&str, &[f64])],
    r_per_m2: &[f64],
    clusters: &[usize],
    opts: &RatioOptions,
) -> Vec<Result<RatioAnalysis, RatioError>> {
    analyses_on(outputs, r_per_m2, clusters, opts, &resample::Workers::new())
}

/// [`ratio_analyses_clustered`] on the workers whose buffers `workers` holds.
fn analyses_on(
    outputs: &[(&str, &[f64])],
    r_per_m2: &[f64],
    clusters: &[usize],
    opts: &RatioOptions,
    workers: &resample::Workers,
) -> Vec<Result<RatioAnalysis, RatioError>> {
    outputs
        .par_iter()
        .map(|&(output, y)| {
            if clusters.len() != r_per_m2.len() {
                return Err(RatioError::ClusterLengthMismatch {
                    output: output.to_string(),
                    r_len: r_per_m2.len(),
                    clusters_len: clusters.len(),
                });
            }
            analyze_one(output, r_per_m2, y, Some(clusters), opts, workers)
        })
        .collect()
}

/// Bin statistic minimised by an optimum.
#[derive(Clone, Copy, PartialEq)]
enum Statistic {
    Median,
    Mean,
}

impl Statistic {
    fn name(self) -> &'static str {
        match self {
            Statistic::Median => "median",
            Statistic::Mean => "mean",
        }
    }
}

/// The used designs arranged once so that every resample is evaluated in O(n) from multiplicities.
struct Prepared {
    /// log10 R (1/cm²) and output of each used design.
    x: Vec<f64>,
    y: Vec<f64>,
    /// Bin of each used design.
    bin_of: Vec<usize>,
    /// Used designs sorted by x (ties by input order), and by y.
    by_x: Vec<usize>,
    by_y: Vec<usize>,
    /// Members of each bin sorted by y: `bin_members[bin_start[b]..bin_start[b + 1]]`.
    bin_members: Vec<usize>,
    bin_start: Vec<usize>,
    /// Members of each cluster: `cluster_members[cluster_start[c]..cluster_start[c + 1]]`.
    cluster_members: Vec<usize>,
    cluster_start: Vec<usize>,
    /// log10 R edges of the bins (bins + 1 values).
    edges: Vec<f64>,
    /// Mean output over the used designs, and each design's squared deviation from it.
    y_centre: f64,
    centred_square: Vec<f64>,
}

impl Prepared {
    fn bins(&self) -> usize {
        self.bin_start.len() - 1
    }

    fn clusters(&self) -> usize {
        self.cluster_start.len() - 1
    }

    fn members(&self, bin: usize) -> &[usize] {
        &self.bin_members[self.bin_start[bin]..self.bin_start[bin + 1]]
    }
}

fn analyze_one(
    output: &str,
    r_per_m2: &[f64],
    y: &[f64],
    clusters: Option<&[usize]>,
    opts: &RatioOptions,
    workers: &resample::Workers,
) -> Result<RatioAnalysis, RatioError> {
    validate(output, r_per_m2, y, opts)?;
    let used: Vec<usize> = (0..y.len()).filter(|&i| y[i].is_finite()).collect();
    let skipped = y.len() - used.len();
    let needed = opts.bins * MIN_DESIGNS_PER_BIN;
    if used.len() < needed {
        return Err(RatioError::TooFewPoints {
            output: output.to_string(),
            used: used.len(),
            skipped,
            bins: opts.bins,
            needed,
        });
    }
    let first_r = r_per_m2[used[0]];
    if used.iter().all(|&i| r_per_m2[i] == first_r) {
        return Err(RatioError::ConstantRatio {
            output: output.to_string(),
            value: first_r,
        });
    }
    let first = y[used[0]];
    if used.iter().all(|&i| y[i] == first) {
        return Err(RatioError::ConstantOutput {
            output: output.to_string(),
            value: first,
        });
    }
    let prep = prepare(r_per_m2, y, &used, clusters, opts.bins);
    if prep.clusters() > resample::MAX_CLUSTERS {
        return Err(RatioError::TooManyClusters {
            output: output.to_string(),
            clusters: prep.clusters(),
            max: resample::MAX_CLUSTERS,
        });
    }
    let n = prep.x.len();
    let ones = vec![1u32; n];

    let bins: Vec<RatioBin> = (0..prep.bins()).map(|b| bin_summary(&prep, b)).collect();
    // Every bin holds designs in the full sample, so the full-sample argmin exists.
    let (bm, vm) = bin_argmin(&prep, &ones, Statistic::Median).unwrap_or((0, f64::NAN));
    let (bn, vn) = bin_argmin(&prep, &ones, Statistic::Mean).unwrap_or((0, f64::NAN));
    let mut scratch = Scratch::new(&prep);
    let full_rho = weighted_spearman(&prep, &prep.by_x, &prep.by_y, &ones, &mut scratch);
    let sides = [Sides::new(&prep, bm), Sides::new(&prep, bn)];
    let full_sides_median = sides[0].trends(&prep, &ones, &mut scratch);
    let full_sides_mean = sides[1].trends(&prep, &ones, &mut scratch);
    let (full_eta2, full_eps2) = weighted_correlation_ratio(
        &prep,
        |i| ones[i],
        &mut scratch.bin_weight,
        &mut scratch.bin_sum,
    );

    let replicates =
        resample::Orders::new(&prep, [bm, bn]).replicates(opts.bootstrap, opts.seed, workers);
    let win_median = replicates.iter().filter_map(|r| r.win[0]);
    let win_mean = replicates.iter().filter_map(|r| r.win[1]);
    let sides_median: Vec<[f64; 2]> = replicates.iter().map(|r| r.sides[0]).collect();
    let sides_mean: Vec<[f64; 2]> = replicates.iter().map(|r| r.sides[1]).collect();
    let rho = replicates.iter().map(|r| r.rho).filter(|v| v.is_finite());
    let explained = replicates.iter().filter(|r| r.eta2.is_finite());
    let eta2 = explained.clone().map(|r| r.eta2).collect();
    let eps2 = explained.map(|r| r.eps2).collect();

    let alpha = 1.0 - opts.confidence;
    let optimum_median = optimum(
        &prep,
        &bins,
        (Statistic::Median, bm, vm),
        win_median.map(|b| b as f64).collect(),
        side_intervals(full_sides_median, &sides_median, alpha),
        alpha,
    );
    let optimum_mean = optimum(
        &prep,
        &bins,
        (Statistic::Mean, bn, vn),
        win_mean.map(|b| b as f64).collect(),
        side_intervals(full_sides_mean, &sides_mean, alpha),
        alpha,
    );
    let spearman = interval(full_rho, rho.collect(), alpha);
    let explained_share = interval(full_eta2, eta2, alpha);
    let explained_share_adjusted = bias_shifted_interval(full_eps2, eps2, alpha);
    let sampled_r_cm2 = [
        10f64.powf(prep.edges[0]),
        10f64.powf(prep.edges[prep.bins()]),
    ];
    let summary = summarise(
        output,
        &optimum_median,
        &spearman,
        &explained_share_adjusted,
        opts.confidence,
    );
    Ok(RatioAnalysis {
        output: output.to_string(),
        used: n,
        skipped_nonfinite: skipped,
        sampled_r_cm2,
        bins,
        optimum_median,
        optimum_mean,
        spearman,
        explained_share,
        explained_share_adjusted,
        bootstrap: opts.bootstrap,
        confidence: opts.confidence,
        summary,
    })
}

fn validate(
    output: &str,
    r_per_m2: &[f64],
    y: &[f64],
    opts: &RatioOptions,
) -> Result<(), RatioError> {
    if r_per_m2.len() != y.len() {
        return Err(RatioError::LengthMismatch {
            output: output.to_string(),
            r_len: r_per_m2.len(),
            y_len: y.len(),
        });
    }
    if let Some((index, &value)) = r_per_m2
        .iter()
        .enumerate()
        .find(|(_, r)| !(r.is_finite() && **r > 0.0))
    {
        return Err(RatioError::InvalidRatio {
            output: output.to_string(),
            index,
            value,
        });
    }
    if opts.bins < 2 {
        return Err(RatioError::TooFewBins { bins: opts.bins });
    }
    if opts.bootstrap < MIN_BOOTSTRAP {
        return Err(RatioError::TooFewResamples {
            bootstrap: opts.bootstrap,
        });
    }
    if !(opts.confidence > 0.0 && opts.confidence < 1.0) {
        return Err(RatioError::InvalidConfidence {
            confidence: opts.confidence,
        });
    }
    Ok(())
}

fn prepare(
    r_per_m2: &[f64],
    y_all: &[f64],
    used: &[usize],
    clusters: Option<&[usize]>,
    bins: usize,
) -> Prepared {
    let n = used.len();
    let x: Vec<f64> = used
        .iter()
        .map(|&i| (r_per_m2[i] * PER_M2_TO_PER_CM2).log10())
        .collect();
    let y: Vec<f64> = used.iter().map(|&i| y_all[i]).collect();
    // Values are finite here, so total_cmp orders them as numbers; ties keep input order.
    let sorted = |v: &[f64]| {
        let mut keyed: Vec<(i64, usize)> = v
            .iter()
            .map(|&v| super::total_order_key(v))
            .zip(0..)
            .collect();
        keyed.sort_unstable();
        keyed.into_iter().map(|(_, i)| i).collect::<Vec<usize>>()
    };
    let (by_x, by_y) = (sorted(&x), sorted(&y));

    // Equal-count bins: bin b holds sorted positions [b·n/bins, (b+1)·n/bins); sizes differ by at
    // most one. Tied R values at a boundary are split by input order.
    let bound = |b: usize| b * n / bins;
    let mut bin_of = vec![0usize; n];
    for b in 0..bins {
        for &i in &by_x[bound(b)..bound(b + 1)] {
            bin_of[i] = b;
        }
    }
    let mut edges = Vec::with_capacity(bins + 1);
    edges.push(x[by_x[0]]);
    for b in 1..bins {
        edges.push(0.5 * (x[by_x[bound(b) - 1]] + x[by_x[bound(b)]]));
    }
    edges.push(x[by_x[n - 1]]);

    let mut bin_start = vec![0usize; bins + 1];
    for b in 0..bins {
        bin_start[b + 1] = bound(b + 1);
    }
    let mut fill = bin_start.clone();
    let mut bin_members = vec![0usize; n];
    for &i in &by_y {
        let b = bin_of[i];
        bin_members[fill[b]] = i;
        fill[b] += 1;
    }

    let (cluster_members, cluster_start) = match clusters {
        None => ((0..n).collect(), (0..=n).collect()),
        Some(ids) => group_clusters(used.iter().map(|&i| ids[i])),
    };
    let y_centre = y.iter().sum::<f64>() / n as f64;
    let centred_square = y.iter().map(|v| (v - y_centre) * (v - y_centre)).collect();
    Prepared {
        x,
        y,
        y_centre,
        centred_square,
        bin_of,
        by_x,
        by_y,
        bin_members,
        bin_start,
        cluster_members,
        cluster_start,
        edges,
    }
}

/// Groups used designs (by position) by cluster label, clusters in order of first appearance.
fn group_clusters(labels: impl Iterator<Item = usize>) -> (Vec<usize>, Vec<usize>) {
    let mut dense = std::collections::HashMap::new();
    let mut groups: Vec<Vec<usize>> = Vec::new();
    for (pos, label) in labels.enumerate() {
        let next = groups.len();
        let c = *dense.entry(label).or_insert(next);
        if c == next {
            groups.push(Vec::new());
        }
        groups[c].push(pos);
    }
    let mut members = Vec::new();
    let mut start = vec![0];
    for g in groups {
        members.extend(g);
        start.push(members.len());
    }
    (members, start)
}

fn bin_summary(prep: &Prepared, b: usize) -> RatioBin {
    let members = prep.members(b);
    let ones = vec![1u32; prep.x.len()];
    let q = |p| weighted_quantile(members, &prep.y, &ones, p).unwrap_or(f64::NAN);
    // The bin's members by R: its run of R positions.
    let xs = &prep.by_x[prep.bin_start[b]..prep.bin_start[b + 1]];
    let centre = weighted_quantile(xs, &prep.x, &ones, 0.5).unwrap_or(f64::NAN);
    let mean = members.iter().map(|&i| prep.y[i]).sum::<f64>() / members.len() as f64;
    let (lo, hi) = (prep.edges[b], prep.edges[b + 1]);
    RatioBin {
        r_min_cm2: 10f64.powf(lo),
        r_max_cm2: 10f64.powf(hi),
        r_min_m2: 10f64.powf(lo) / PER_M2_TO_PER_CM2,
        r_max_m2: 10f64.powf(hi) / PER_M2_TO_PER_CM2,
        log10_r_cm2: centre,
        count: members.len(),
        mean,
        median: q(0.5),
        p10: q(0.1),
        p90: q(0.9),
    }
}

/// Type-7 quantile (linear interpolation between order statistics) of `values[sorted[..]]`, each
/// design counted `counts[i]` times; `sorted` must be in increasing value. None if all counts are 0.
fn weighted_quantile(sorted: &[usize], values: &[f64], counts: &[u32], p: f64) -> Option<f64> {
    let total: u64 = sorted.iter().map(|&i| u64::from(counts[i])).sum();
    if total == 0 {
        return None;
    }
    let h = (total - 1) as f64 * p;
    let lo = h.floor() as u64;
    let frac = h - lo as f64;
    let (mut at_lo, mut at_hi) = (None, None);
    let mut seen = 0u64;
    for &i in sorted {
        let c = u64::from(counts[i]);
        if c == 0 {
            continue;
        }
        seen += c;
        if at_lo.is_none() && lo < seen {
            at_lo = Some(values[i]);
        }
        if lo + 1 < seen || seen == total {
            at_hi = Some(values[i]);
            break;
        }
    }
    let (a, b) = (at_lo?, at_hi?);
    Some(if frac == 0.0 { a } else { a + frac * (b - a) })
}

/// Type-7 quantile of an increasing slice.
fn quantile_sorted(sorted: &[f64], p: f64) -> f64 {
    let idx: Vec<usize> = (0..sorted.len()).collect();
    let ones = vec![1u32; sorted.len()];
    weighted_quantile(&idx, sorted, &ones, p).unwrap_or(f64::NAN)
}

/// The bin with the lowest median (mean) output under multiplicities `counts`, and that value;
/// bins without designs are left out, ties go to the lowest bin.
fn bin_argmin(prep: &Prepared, counts: &[u32], stat: Statistic) -> Option<(usize, f64)> {
    let mut best: Option<(usize, f64)> = None;
    for b in 0..prep.bins() {
        let members = prep.members(b);
        let value = match stat {
            Statistic::Median => weighted_quantile(members, &prep.y, counts, 0.5),
            Statistic::Mean => {
                let (mut w, mut s) = (0u64, 0.0);
                for &i in members {
                    w += u64::from(counts[i]);
                    s += f64::from(counts[i]) * prep.y[i];
                }
                (w > 0).then(|| s / w as f64)
            }
        };
        if let Some(v) = value {
            if best.is_none_or(|(_, bv)| v < bv) {
                best = Some((b, v));
            }
        }
    }
    best
}

/// Buffers reused across resamples, so the bootstrap loop does not allocate.
struct Scratch {
    /// Twice each design's rank deviation in R and in y ([`doubled_rank_deviations`]).
    deviation_x: Vec<i64>,
    deviation_y: Vec<i64>,
    bin_weight: Vec<f64>,
    bin_sum: Vec<f64>,
}

impl Scratch {
    fn new(prep: &Prepared) -> Self {
        let (n, bins) = (prep.x.len(), prep.bins());
        Scratch {
            deviation_x: vec![0; n],
            deviation_y: vec![0; n],
            bin_weight: vec![0.0; bins],
            bin_sum: vec![0.0; bins],
        }
    }
}

/// Twice the deviation of each present design's average rank (1-based, ties sharing their mean
/// rank) from the mean rank (total + 1) / 2, in the order `sorted`, under `counts` of total
/// `total`: 2 before + group - total, where `before` designs precede its tie group of `group`;
/// exact in integers (ranks are half-integers). Absent designs get 0.
fn doubled_rank_deviations(
    sorted: &[usize],
    values: &[f64],
    counts: &[u32],
    total: i64,
    deviations: &mut [i64],
) {
    let mut before = 0i64;
    let mut k = 0;
    while k < sorted.len() {
        let v = values[sorted[k]];
        let mut end = k;
        let mut group = 0i64;
        while end < sorted.len() && values[sorted[end]] == v {
            group += i64::from(counts[sorted[end]]);
            end += 1;
        }
        for &i in &sorted[k..end] {
            deviations[i] = if counts[i] > 0 {
                2 * before + group - total
            } else {
                0
            };
        }
        before += group;
        k = end;
    }
}

/// Spearman's rho (Pearson correlation of average ranks) of x and y under multiplicities, over
/// the designs listed in `by_x` (sorted by x) and `by_y` (the same designs sorted by y); NaN when
/// either has no spread. The three sums of products of the doubled rank deviations are exact
/// integers (i128), so they do not depend on the order of summation; [`spearman_from_sums`]
/// rounds them.
fn weighted_spearman(
    prep: &Prepared,
    by_x: &[usize],
    by_y: &[usize],
    counts: &[u32],
    scratch: &mut Scratch,
) -> f64 {
    let (dx, dy) = (&mut scratch.deviation_x, &mut scratch.deviation_y);
    let total: i64 = by_x.iter().map(|&i| i64::from(counts[i])).sum();
    doubled_rank_deviations(by_x, &prep.x, counts, total, dx);
    doubled_rank_deviations(by_y, &prep.y, counts, total, dy);
    let (mut sxy, mut sxx, mut syy) = (0i128, 0i128, 0i128);
    for &i in by_y {
        let (w, dx, dy) = (i128::from(counts[i]), i128::from(dx[i]), i128::from(dy[i]));
        sxy += w * dx * dy;
        sxx += w * dx * dx;
        syy += w * dy * dy;
    }
    spearman_from_sums(sxy, sxx, syy)
}

/// Spearman's rho from the exact sums of weight times products of doubled rank deviations, each
/// rounded once to f64. Where the sums are below 2^53 this is the value that the same sums in
/// f64 of the plain (halved) deviations give: those are exact there, and the halvings are
/// powers of two that cancel exactly.
fn spearman_from_sums(sxy: i128, sxx: i128, syy: i128) -> f64 {
    sxy as f64 / (sxx as f64 * syy as f64).sqrt()
}

/// Correlation ratio eta² = SS_between / SS_total over the bins, and its bias-corrected form
/// epsilon² = 1 - (SS_within / (n - k)) / (SS_total / (n - 1)), k the number of occupied bins,
/// under the multiplicity `count(i)` of each design i, in one pass over the bins' members in
/// order (the order of the bootstrap's pass, [`resample`]); `w` and `s` (one per bin) are left
/// holding each bin's total multiplicity and weighted output sum. NaN when the output has no
/// spread.
fn weighted_correlation_ratio(
    prep: &Prepared,
    count: impl Fn(usize) -> u32,
    w: &mut [f64],
    s: &mut [f64],
) -> (f64, f64) {
    // From +0.0: the terms are never -0.0 (c >= 0 times a square).
    let mut squares = 0.0;
    for b in 0..prep.bins() {
        let (mut wb, mut sb) = (0.0, 0.0);
        for &i in prep.members(b) {
            let c = f64::from(count(i));
            wb += c;
            sb += c * prep.y[i];
            squares += c * prep.centred_square[i];
        }
        (w[b], s[b]) = (wb, sb);
    }
    correlation_ratio_from_bins(
        w.iter().copied().zip(s.iter().copied()),
        squares,
        prep.y_centre,
    )
}

/// eta² and epsilon² from each bin's total multiplicity and weighted output sum (in bin order)
/// and the weighted sum of squared deviations of the output from `centre`, `squares`:
/// SS_total = squares - total·(grand mean - centre)², the sum of squares about the grand mean
/// exactly in real arithmetic; with `centre` the full sample's mean, the correction is of the
/// order of one design's share, so nothing cancels.
fn correlation_ratio_from_bins(
    bins: impl Iterator<Item = (f64, f64)> + Clone,
    squares: f64,
    centre: f64,
) -> (f64, f64) {
    let total: f64 = bins.clone().map(|(w, _)| w).sum();
    let grand = bins.clone().map(|(_, s)| s).sum::<f64>() / total;
    let ss_total = squares - total * (grand - centre) * (grand - centre);
    let mut ss_between = 0.0;
    let mut occupied = 0.0;
    for (w, s) in bins {
        if w > 0.0 {
            ss_between += w * (s / w - grand).powi(2);
            occupied += 1.0;
        }
    }
    if ss_total <= 0.0 {
        return (f64::NAN, f64::NAN);
    }
    let eta2 = ss_between / ss_total;
    let eps2 = 1.0 - (1.0 - eta2) * (total - 1.0) / (total - occupied);
    (eta2, eps2)
}

/// Percentile interval of the bootstrap replicates around the full-sample value.
fn interval(value: f64, mut replicates: Vec<f64>, alpha: f64) -> Interval {
    replicates.sort_by(f64::total_cmp);
    Interval {
        value,
        ci_low: quantile_sorted(&replicates, alpha / 2.0),
        ci_high: quantile_sorted(&replicates, 1.0 - alpha / 2.0),
    }
}

/// Percentile interval moved by the bootstrap's bias (mean replicate minus full-sample value).
/// For epsilon²: a resample's own correlation ratio carries the small-sample bias that epsilon²
/// removes, so its replicates centre on eta² of the sample rather than on epsilon², and a plain
/// percentile interval would sit too high by about (bins - 1)/n.
fn bias_shifted_interval(value: f64, replicates: Vec<f64>, alpha: f64) -> Interval {
    let bias = replicates.iter().sum::<f64>() / replicates.len() as f64 - value;
    let plain = interval(value, replicates, alpha);
    Interval {
        value,
        ci_low: plain.ci_low - bias,
        ci_high: plain.ci_high - bias,
    }
}

/// The designs in the bins below and above an optimum's bin (the bin itself left out, so that its
/// selection as the lowest does not tilt either side), each sorted by x and by y; None for a side
/// without bins.
struct Sides([Option<(Vec<usize>, Vec<usize>)>; 2]);

impl Sides {
    fn new(prep: &Prepared, bin: usize) -> Self {
        let side = |range: std::ops::Range<usize>| {
            (!range.is_empty()).then(|| {
                let (lo, hi) = (prep.bin_start[range.start], prep.bin_start[range.end]);
                let by_y = prep.by_y.iter().copied();
                let by_y = by_y.filter(|&i| range.contains(&prep.bin_of[i])).collect();
                (prep.by_x[lo..hi].to_vec(), by_y)
            })
        };
        Sides([side(0..bin), side(bin + 1..prep.bins())])
    }

    /// Spearman's rho of R and the output on each side; NaN for a side without bins.
    fn trends(&self, prep: &Prepared, counts: &[u32], scratch: &mut Scratch) -> [f64; 2] {
        self.0.each_ref().map(|side| match side {
            Some((by_x, by_y)) => weighted_spearman(prep, by_x, by_y, counts, scratch),
            None => f64::NAN,
        })
    }
}

/// One bootstrap resample's statistics from its per-design multiplicities `counts`, by the
/// per-design forms (the truth [`resample`]'s passes are held to, bit for bit); `sides` are the sides of
/// the full-sample median and mean optima (bins `optima`).
#[cfg(test)]
fn replicate_by_reference(
    prep: &Prepared,
    optima: [usize; 2],
    sides: &[Sides; 2],
    counts: &[u32],
    scratch: &mut Scratch,
) -> resample::Replicate {
    let of_median = sides[0].trends(prep, counts, scratch);
    let of_mean = if optima[1] == optima[0] {
        of_median
    } else {
        sides[1].trends(prep, counts, scratch)
    };
    let (eta2, eps2) = weighted_correlation_ratio(
        prep,
        |i| counts[i],
        &mut scratch.bin_weight,
        &mut scratch.bin_sum,
    );
    resample::Replicate {
        win: [Statistic::Median, Statistic::Mean]
            .map(|s| bin_argmin(prep, counts, s).map(|(b, _)| b)),
        sides: [of_median, of_mean],
        rho: weighted_spearman(prep, &prep.by_x, &prep.by_y, counts, scratch),
        eta2,
        eps2,
    }
}

/// Percentile intervals of the two side trends; None for a side without bins.
fn side_intervals(full: [f64; 2], replicates: &[[f64; 2]], alpha: f64) -> [Option<Interval>; 2] {
    [0, 1].map(|k| {
        full[k].is_finite().then(|| {
            let reps = replicates.iter().map(|r| r[k]).filter(|v| v.is_finite());
            interval(full[k], reps.collect(), alpha)
        })
    })
}

fn optimum(
    prep: &Prepared,
    bins: &[RatioBin],
    (stat, bin, output_value): (Statistic, usize, f64),
    mut winners: Vec<f64>,
    [below, above]: [Option<Interval>; 2],
    alpha: f64,
) -> RatioOptimum {
    let last = bins.len() - 1;
    let share =
        winners.iter().filter(|&&b| b as usize == bin).count() as f64 / winners.len().max(1) as f64;
    winners.sort_by(f64::total_cmp);
    // Conservative rounding of the interpolated percentiles to whole bins.
    let lo = (quantile_sorted(&winners, alpha / 2.0).floor() as usize).min(bin);
    let hi = (quantile_sorted(&winners, 1.0 - alpha / 2.0).ceil() as usize).max(bin);
    let log10 = Interval {
        value: bins[bin].log10_r_cm2,
        ci_low: prep.edges[lo],
        ci_high: prep.edges[hi + 1],
    };
    let pow = |v: f64, scale: f64| 10f64.powf(v) * scale;
    let in_units = |scale: f64| Interval {
        value: pow(log10.value, scale),
        ci_low: pow(log10.ci_low, scale),
        ci_high: pow(log10.ci_high, scale),
    };
    RatioOptimum {
        statistic: stat.name().to_string(),
        bin,
        output_value,
        log10_r_cm2: log10,
        r_cm2: in_units(1.0),
        r_m2: in_units(1.0 / PER_M2_TO_PER_CM2),
        at_edge: bin == 0 || bin == last,
        interval_reaches_edge: lo == 0 || hi == last,
        interior: matches!((below, above), (Some(b), Some(a)) if b.ci_high < 0.0 && a.ci_low > 0.0),
        spearman_below: below,
        spearman_above: above,
        ci_bins: [lo, hi],
        bootstrap_share: share,
    }
}

/// Three significant figures (2188 -> "2190"), in scientific notation outside [0.01, 1e5).
fn sig3(x: f64) -> String {
    let a = x.abs();
    if a == 0.0 || !a.is_finite() {
        return format!("{x}");
    }
    if !(0.01..1e5).contains(&a) {
        return format!("{x:.2e}");
    }
    let magnitude = a.log10().floor() as i32;
    let step = 10f64.powi(magnitude - 2);
    let rounded = (x / step).round() * step;
    let decimals = (2 - magnitude).max(0) as usize;
    format!("{rounded:.decimals$}")
}

fn summarise(
    output: &str,
    opt: &RatioOptimum,
    rho: &Interval,
    explained: &Interval,
    confidence: f64,
) -> String {
    let rho_text = format!(
        "Spearman {:.2} [{:.2}, {:.2}]",
        rho.value, rho.ci_low, rho.ci_high
    );
    let trend = if rho.ci_low > 0.0 {
        format!("{output} rises with R across the sampled range ({rho_text})")
    } else if rho.ci_high < 0.0 {
        format!("{output} falls as R rises across the sampled range ({rho_text})")
    } else {
        format!("{output} shows no overall monotone trend in R ({rho_text})")
    };
    let r = sig3(opt.r_cm2.value);
    let range = format!(
        "{}% interval {}-{} 1/cm^2",
        (confidence * 1000.0).round() / 10.0,
        sig3(opt.r_cm2.ci_low),
        sig3(opt.r_cm2.ci_high)
    );
    let where_min = if opt.at_edge {
        let side = if opt.bin == 0 { "lower" } else { "upper" };
        format!(
            "the minimum {} is at the {side} edge (R ~ {r} 1/cm^2), not an interior optimum",
            opt.statistic
        )
    } else if opt.interior {
        format!(
            "the minimum {} is interior, at R ~ {r} 1/cm^2 ({range}): the output falls with R up to it and rises beyond it",
            opt.statistic
        )
    } else {
        format!(
            "the lowest {} is at R ~ {r} 1/cm^2 ({range}) but the output does not clearly fall below it and rise above it, so an interior optimum is not established",
            opt.statistic
        )
    };
    let share = (explained.value.max(0.0) * 100.0).round();
    format!("{trend}; {where_min}; R alone explains {share:.0}% of the variance.")
}

#[cfg(test)]
mod tests {
    //! The O(n) multiplicity forms used by the bootstrap against the textbook definitions applied
    //! to the explicitly expanded resample (each design repeated `count` times).
    use super::*;
    use rand::rngs::StdRng;
    use rand::{Rng, SeedableRng};

    /// Type-7 quantile by its definition on an explicit sorted list (Hyndman & Fan 1996, def. 7).
    fn textbook_quantile(mut v: Vec<f64>, p: f64) -> f64 {
        v.sort_by(f64::total_cmp);
        let h = (v.len() - 1) as f64 * p;
        let (lo, hi) = (h.floor() as usize, h.ceil() as usize);
        v[lo] + (h - lo as f64) * (v[hi] - v[lo])
    }

    /// Average rank by counting: rank = #smaller + (#equal + 1) / 2.
    fn textbook_spearman(x: &[f64], y: &[f64]) -> f64 {
        let rank = |v: &[f64], a: f64| {
            let less = v.iter().filter(|&&b| b < a).count() as f64;
            let equal = v.iter().filter(|&&b| b == a).count() as f64;
            less + (equal + 1.0) / 2.0
        };
        let rx: Vec<f64> = x.iter().map(|&a| rank(x, a)).collect();
        let ry: Vec<f64> = y.iter().map(|&a| rank(y, a)).collect();
        let n = x.len() as f64;
        let (mx, my) = (rx.iter().sum::<f64>() / n, ry.iter().sum::<f64>() / n);
        let sxy: f64 = rx.iter().zip(&ry).map(|(a, b)| (a - mx) * (b - my)).sum();
        let sxx: f64 = rx.iter().map(|a| (a - mx).powi(2)).sum();
        let syy: f64 = ry.iter().map(|b| (b - my).powi(2)).sum();
        sxy / (sxx * syy).sqrt()
    }

    fn sample(n: usize, seed: u64) -> (Vec<f64>, Vec<f64>) {
        let mut rng = StdRng::seed_from_u64(seed);
        // Values on a coarse grid so that ties occur in both R and y.
        let r: Vec<f64> = (0..n)
            .map(|_| 10f64.powi(rng.random_range(5..9)) * rng.random_range(1..4) as f64)
            .collect();
        let y: Vec<f64> = r
            .iter()
            .map(|&r| (r.log10() * 0.5).round() + rng.random_range(0..3) as f64)
            .collect();
        (r, y)
    }

    /// Truth: each output analysed alone ([`ratio_analysis_clustered`], with buffers of its
    /// own). Outputs analysed at once share the workers' buffers: the same analyses to the last
    /// bit, for outputs whose used designs differ (one has failed designs, so the buffers are
    /// fitted to each bootstrap in turn), and on a pool of 3 workers no more than 3 buffers for
    /// 4 outputs (each output's own would make up to 12).
    #[test]
    fn outputs_analysed_at_once_share_the_workers_buffers() {
        let (r, y) = sample(900, 11);
        let clusters: Vec<usize> = (0..r.len()).map(|i| i / 3).collect();
        let mut failed = y.clone();
        for i in (0..failed.len()).step_by(7) {
            failed[i] = f64::NAN;
        }
        let untied: Vec<f64> = (0..y.len()).map(|i| y[i] + 1e-4 * i as f64).collect();
        let squared: Vec<f64> = untied.iter().map(|v| v * v).collect();
        let outputs: Vec<(&str, &[f64])> = vec![
            ("y", &y),
            ("failed", &failed),
            ("untied", &untied),
            ("squared", &squared),
        ];
        let opts = RatioOptions {
            bins: 6,
            bootstrap: 200,
            ..RatioOptions::default()
        };
        let json = |a: &RatioAnalysis| serde_json::to_string(a).expect("serialises");
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(3)
            .build()
            .unwrap();
        let (together, made) = pool.install(|| {
            let workers = resample::Workers::new();
            let together = analyses_on(&outputs, &r, &clusters, &opts, &workers);
            (together, workers.made())
        });
        assert!(
            0 < made && made <= 3,
            "{made} workers' buffers for a pool of 3"
        );
        for ((name, y), together) in outputs.iter().zip(together) {
            let alone = pool.install(|| ratio_analysis_clustered(name, &r, y, &clusters, &opts));
            let (alone, together) = (alone.expect("analyses"), together.expect("analyses"));
            assert_eq!(json(&together), json(&alone), "{name}");
        }
    }

    #[test]
    fn type7_quantile_matches_r_values() {
        // R: quantile(c(1, 2, 3, 4), c(0.1, 0.5, 0.9), type = 7) gives 1.3, 2.5, 3.7.
        let v = [1.0, 2.0, 3.0, 4.0];
        for (p, want) in [(0.1, 1.3), (0.5, 2.5), (0.9, 3.7), (0.0, 1.0), (1.0, 4.0)] {
            assert!((quantile_sorted(&v, p) - want).abs() < 1e-12, "p = {p}");
        }
    }

    #[test]
    fn multiplicity_forms_equal_expanded_resample() {
        let (r, y) = sample(60, 7);
        let used: Vec<usize> = (0..r.len()).collect();
        let prep = prepare(&r, &y, &used, None, 4);
        let mut rng = StdRng::seed_from_u64(11);
        for _ in 0..50 {
            let counts: Vec<u32> = (0..r.len()).map(|_| rng.random_range(0..4)).collect();
            let expand = |v: &[f64]| -> Vec<f64> {
                v.iter()
                    .zip(&counts)
                    .flat_map(|(&a, &c)| std::iter::repeat_n(a, c as usize))
                    .collect()
            };
            let (ex, ey) = (expand(&prep.x), expand(&prep.y));
            let mut scratch = Scratch::new(&prep);
            let rho = weighted_spearman(&prep, &prep.by_x, &prep.by_y, &counts, &mut scratch);
            assert!((rho - textbook_spearman(&ex, &ey)).abs() < 1e-12);

            // Side trends of bin 2: the designs of bins 0-1 and of bin 3.
            let sides = Sides::new(&prep, 2).trends(&prep, &counts, &mut scratch);
            for (k, keep) in [|b: usize| b < 2, |b: usize| b > 2].iter().enumerate() {
                let pick = |v: &[f64]| -> Vec<f64> {
                    (0..v.len())
                        .filter(|&i| keep(prep.bin_of[i]))
                        .flat_map(|i| std::iter::repeat_n(v[i], counts[i] as usize))
                        .collect()
                };
                let want = textbook_spearman(&pick(&prep.x), &pick(&prep.y));
                assert!((sides[k] - want).abs() < 1e-12, "side {k}");
            }

            // Correlation ratio: between-bin sum of squares over total, bins from bin_of.
            let bins_e: Vec<usize> = prep
                .bin_of
                .iter()
                .zip(&counts)
                .flat_map(|(&b, &c)| std::iter::repeat_n(b, c as usize))
                .collect();
            let n = ey.len() as f64;
            let grand = ey.iter().sum::<f64>() / n;
            let sst: f64 = ey.iter().map(|v| (v - grand).powi(2)).sum();
            let mut ssw = 0.0;
            let mut occupied = 0.0;
            for b in 0..prep.bins() {
                let vals: Vec<f64> = ey
                    .iter()
                    .zip(&bins_e)
                    .filter(|(_, &bb)| bb == b)
                    .map(|(&v, _)| v)
                    .collect();
                if vals.is_empty() {
                    continue;
                }
                occupied += 1.0;
                let m = vals.iter().sum::<f64>() / vals.len() as f64;
                ssw += vals.iter().map(|v| (v - m).powi(2)).sum::<f64>();
                let q = weighted_quantile(prep.members(b), &prep.y, &counts, 0.3).unwrap();
                assert!((q - textbook_quantile(vals.clone(), 0.3)).abs() < 1e-12);
            }
            let (eta2, eps2) = weighted_correlation_ratio(
                &prep,
                |i| counts[i],
                &mut scratch.bin_weight,
                &mut scratch.bin_sum,
            );
            assert!((eta2 - (1.0 - ssw / sst)).abs() < 1e-12);
            let want_eps2 = 1.0 - (ssw / (n - occupied)) / (sst / (n - 1.0));
            assert!((eps2 - want_eps2).abs() < 1e-12);
        }
    }

    /// The bootstrap as a serial loop: one stream, each resample's cluster draws made in turn
    /// and turned into per-design counts, the statistics from the per-design multiplicity forms
    /// above.
    fn serial_replicates(
        prep: &Prepared,
        [bm, bn]: [usize; 2],
        bootstrap: usize,
        seed: u64,
    ) -> Vec<resample::Replicate> {
        let mut rng = StdRng::seed_from_u64(seed);
        let mut scratch = Scratch::new(prep);
        let sides = [Sides::new(prep, bm), Sides::new(prep, bn)];
        let mut counts = vec![0u32; prep.x.len()];
        let k = prep.clusters();
        (0..bootstrap)
            .map(|_| {
                counts.fill(0);
                for _ in 0..k {
                    let c = rng.random_range(0..k);
                    for &i in
                        &prep.cluster_members[prep.cluster_start[c]..prep.cluster_start[c + 1]]
                    {
                        counts[i] += 1;
                    }
                }
                replicate_by_reference(prep, [bm, bn], &sides, &counts, &mut scratch)
            })
            .collect()
    }

    /// Truth: the serial loop above. The parallel bootstrap makes the same draws in the same
    /// order and evaluates each resample alone in a worker's buffers (reused across resamples
    /// and outputs), so every replicate is equal to the last bit, on 1, 2 and 3 threads, in one
    /// chunk or many (several resamples, one resample per chunk); with and without clusters,
    /// with clusters that leave whole bins empty, ties in R and y, and optima at an edge and
    /// inside.
    #[test]
    fn parallel_replicates_equal_the_serial_loop_bit_for_bit() {
        let bits = |v: &[resample::Replicate]| -> Vec<String> {
            let f = |x: f64| if x.is_nan() { u64::MAX } else { x.to_bits() };
            v.iter()
                .map(|r| {
                    format!(
                        "{:?} {:x} {:x} {:x} {:x} {:x} {:x} {:x}",
                        r.win,
                        f(r.sides[0][0]),
                        f(r.sides[0][1]),
                        f(r.sides[1][0]),
                        f(r.sides[1][1]),
                        f(r.rho),
                        f(r.eta2),
                        f(r.eps2)
                    )
                })
                .collect()
        };
        let (r, y) = sample(240, 5);
        // Off the grid, so that sums round (ties stay ties).
        let y: Vec<f64> = y.iter().map(|v| 0.1 * v + 0.0137 * v * v).collect();
        let used: Vec<usize> = (0..r.len()).collect();
        let labels: Vec<usize> = (0..r.len()).map(|i| (i * 7) % 50).collect();
        // One cluster per bin: a resample of 6 draws from 6 clusters misses at least one (all
        // but 6!/6^6 = 1.5 % of resamples), which leaves its bin empty.
        let by_bin = prepare(&r, &y, &used, None, 6).bin_of;
        for clusters in [None, Some(&labels[..]), Some(&by_bin[..])] {
            let prep = prepare(&r, &y, &used, clusters, 6);
            for optima in [[0, 5], [2, 2], [3, 1], [5, 0]] {
                let bootstrap = 37;
                let want = bits(&serial_replicates(&prep, optima, bootstrap, 17));
                for threads in 1..=3 {
                    let pool = rayon::ThreadPoolBuilder::new()
                        .num_threads(threads)
                        .build()
                        .unwrap();
                    for resamples in [usize::MAX, 5, 1] {
                        let chunk = resamples.saturating_mul(prep.clusters());
                        let got = pool.install(|| {
                            resample::tests::in_chunks(&prep, optima, bootstrap, 17, chunk)
                        });
                        assert_eq!(
                            bits(&got),
                            want,
                            "optima {optima:?}, {threads} threads, chunks of {resamples}"
                        );
                    }
                }
            }
        }
        // The bin-per-cluster case did leave bins empty.
        let mut rng = StdRng::seed_from_u64(17);
        let full = (0..150)
            .filter(|_| {
                let mut drawn = [false; 6];
                (0..6).for_each(|_| drawn[rng.random_range(0..6)] = true);
                drawn.iter().all(|&d| d)
            })
            .count();
        assert!(full < 10, "{full} of 150 resamples fill every bin");
    }

    #[test]
    fn bins_are_equal_count_and_tile_the_range() {
        let (r, y) = sample(103, 3);
        let used: Vec<usize> = (0..r.len()).collect();
        let prep = prepare(&r, &y, &used, None, 10);
        for b in 0..10 {
            let size = prep.members(b).len();
            assert!(size == 10 || size == 11, "bin {b} has {size}");
            assert!(prep.edges[b] <= prep.edges[b + 1]);
            // Every member lies within its bin's edges.
            for &i in prep.members(b) {
                assert!(prep.edges[b] <= prep.x[i] && prep.x[i] <= prep.edges[b + 1]);
            }
        }
    }

    #[test]
    fn clusters_group_by_label() {
        let (members, start) = group_clusters([5, 2, 5, 9, 2].into_iter());
        assert_eq!(start, vec![0, 2, 4, 5]);
        assert_eq!(members, vec![0, 2, 1, 4, 3]);
    }
}
