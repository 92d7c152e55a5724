//! The bootstrap of the ratio analysis: every resample's statistics from its cluster draws, in
//! parallel over resamples and the same whatever the thread count.
//!
//! # Draws
//! One seeded stream, drawn serially in resample order: resample r takes the r-th block of
//! `clusters` draws, exactly as a serial loop would. The draws of a chunk of resamples are made
//! while the previous chunk is evaluated, and a chunk holds at most [`CHUNK_DRAWS`] draws (or one
//! resample per worker where that is more), so memory stays bounded (8 MiB of draws in flight at
//! N = 65536, not 917 504 x 1000 indices) and every worker has resamples to take.
//!
//! # Evaluation
//! A resample is its draw count per cluster (every design of a cluster has its cluster's
//! count). The designs are copied once into the order of each pass ([`Orders`]): by R and by
//! output for Spearman's rho over all designs and over each side of the two optima, and the
//! bins' members by output for the medians, means and the correlation ratio. Each pass reads
//! its designs' clusters in order and their counts from the per-cluster table (small enough to
//! stay in a cache), with the operations, in the order, of the per-design forms of [`super`]
//! ([`super::replicate_by_reference`], the truth a test holds every replicate to, bit for bit).
//! Spearman's sums are exact integers: the sums of squares per tie group, the cross sum per
//! design.
//! Plain loops, no architecture-specific code: `cargo bench --bench analysis` gives the cost.

use std::sync::Mutex;

use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use rayon::prelude::*;

use super::{correlation_ratio_from_bins, spearman_from_sums, Prepared};

/// Most cluster draws (4 bytes each) held per chunk of resamples, unless one resample per
/// worker takes more.
const CHUNK_DRAWS: usize = 1 << 21;

/// What one bootstrap resample gives.
#[derive(Clone, Copy, Debug)]
pub(super) struct Replicate {
    /// Bin of the lowest median and of the lowest mean (None when every bin is empty).
    pub(super) win: [Option<usize>; 2],
    /// Spearman's rho below and above the bin of the full-sample median optimum, then of the mean
    /// optimum (NaN for a side without bins).
    pub(super) sides: [[f64; 2]; 2],
    pub(super) rho: f64,
    pub(super) eta2: f64,
    pub(super) eps2: f64,
}

/// One worker's buffers: the resample's draw count per cluster, the doubled R rank deviations
/// of a rank set (by R position), and each bin's total count and weighted output sum.
#[derive(Default)]
struct Buffers {
    per_cluster: Vec<u32>,
    work: Work,
}

/// The buffers a resample's passes write (each before it reads them).
#[derive(Default)]
struct Work {
    deviation_narrow: Vec<i32>,
    deviation_wide: Vec<i64>,
    bin_count: Vec<u64>,
    bin_weight: Vec<f64>,
    bin_sum: Vec<f64>,
}

impl Buffers {
    /// Fits buffers made for another bootstrap of the pool to this one's designs, clusters and
    /// bins (an output's failed designs are not among its designs); every resample writes them
    /// before it reads them, so only their sizes matter.
    fn fit(&mut self, prep: &Prepared) {
        self.per_cluster.resize(prep.clusters(), 0);
        self.work.bin_count.resize(prep.bins(), 0);
        self.work.bin_weight.resize(prep.bins(), 0.0);
        self.work.bin_sum.resize(prep.bins(), 0.0);
    }
}

/// The workers' buffers of one thread pool, shared by every bootstrap that runs on it (the
/// outputs' analyses run at once; [`super::ratio_analyses_clustered`]): one set per worker,
/// taken by thread index and made on first use, so that the pool holds one set however many
/// outputs it analyses at once. A worker holds its set only while it evaluates one resample,
/// which starts no other work, so it never waits for its own.
pub(super) struct Workers {
    slots: Vec<Mutex<Option<Buffers>>>,
    /// Buffers made so far, for tests.
    #[cfg(test)]
    made: std::sync::atomic::AtomicUsize,
}

impl Workers {
    /// One slot per worker of the current thread pool.
    pub(super) fn new() -> Self {
        Workers {
            slots: (0..rayon::current_num_threads())
                .map(|_| Mutex::new(None))
                .collect(),
            #[cfg(test)]
            made: std::sync::atomic::AtomicUsize::new(0),
        }
    }

    /// How many workers' buffers were made.
    #[cfg(test)]
    pub(super) fn made(&self) -> usize {
        self.made.load(std::sync::atomic::Ordering::Relaxed)
    }
}

/// The heap bytes of the workers' buffers ([`Workers`]) on `threads` workers, for `designs`
/// designs in `clusters` clusters: a doubled rank deviation (i64) per design and a count (u32)
/// per cluster.
pub(super) fn workers_bytes(designs: usize, clusters: usize, threads: usize) -> usize {
    threads * (designs * 8 + clusters * 4)
}

/// Heap bytes per design of [`Orders`]: the rank sets' copies (clusters, R positions and tie
/// groups, five vectors of 4 bytes per design for all designs and for each optimum's sides:
/// 60) and the bins' members by output (cluster, output, squared deviation: 20).
pub(super) const ORDERS_BYTES_PER_DESIGN: usize = 60 + 20;

/// The most heap bytes of draws one output's bootstrap holds on `threads` workers, for
/// `clusters` clusters and `bootstrap` resamples: two chunks (the one evaluated and the next,
/// drawn meanwhile; as [`replicates_in_chunks`] sizes them).
pub(super) fn draws_bytes(clusters: usize, bootstrap: usize, threads: usize) -> usize {
    let per_chunk = chunk_resamples(bootstrap, clusters, chunk_draws(threads, clusters));
    (2 * per_chunk).min(bootstrap) * clusters * std::mem::size_of::<u32>()
}

/// The draws a chunk may hold on `threads` workers: [`CHUNK_DRAWS`], or one resample per worker
/// where that is more.
fn chunk_draws(threads: usize, clusters: usize) -> usize {
    CHUNK_DRAWS.max(threads * clusters)
}

/// Resamples per chunk of at most `chunk_draws` draws: at least one, at most `bootstrap`.
fn chunk_resamples(bootstrap: usize, clusters: usize, chunk_draws: usize) -> usize {
    (chunk_draws / clusters.max(1)).clamp(1, bootstrap.max(1))
}

/// A rank set's designs (all designs, or the bins on one side of an optimum) in the two orders
/// a Spearman pass reads them: by R each design's cluster, by output each design's cluster and
/// R position. A cluster id carries [`TIED`] where the next design in that order has the same
/// value (a tie group continues).
struct RankSet {
    /// The bins it holds.
    bins: std::ops::Range<usize>,
    x_cluster: Vec<u32>,
    y_cluster: Vec<u32>,
    y_xpos: Vec<u32>,
}

/// Bit of a cluster id in a [`RankSet`] order: the next design ties with this one.
const TIED: u32 = 1 << 31;

/// Most clusters: ids leave [`TIED`] free.
pub(super) const MAX_CLUSTERS: usize = TIED as usize;

/// Below this total count a resample's doubled rank deviations fit i32 and every sum of
/// Spearman's products fits i64 exactly: |deviation| <= total, and every partial sum of
/// weight times two deviations is at most (sum of squares) <= total^3 / 3 < 2^63.
const NARROW_TOTAL: i64 = 1 << 21;

/// The integer widths of one Spearman pass: i32 deviations and i64 sums below
/// [`NARROW_TOTAL`] (half the bytes for the pass' random reads), i64 and i128 above.
trait Width {
    type Deviation: Copy + Default;
    type Sum: Copy
        + Default
        + std::ops::Add<Output = Self::Sum>
        + std::ops::Mul<Output = Self::Sum>
        + Into<i128>;
    fn deviation(d: i64) -> Self::Deviation;
    fn of_deviation(d: Self::Deviation) -> Self::Sum;
    fn of(v: i64) -> Self::Sum;
    fn buffer(w: &mut Work) -> &mut Vec<Self::Deviation>;
}

struct Narrow;
struct Wide;

impl Width for Narrow {
    type Deviation = i32;
    type Sum = i64;
    fn deviation(d: i64) -> i32 {
        d as i32
    }
    fn of_deviation(d: i32) -> i64 {
        i64::from(d)
    }
    fn of(v: i64) -> i64 {
        v
    }
    fn buffer(w: &mut Work) -> &mut Vec<i32> {
        &mut w.deviation_narrow
    }
}

impl Width for Wide {
    type Deviation = i64;
    type Sum = i128;
    fn deviation(d: i64) -> i64 {
        d
    }
    fn of_deviation(d: i64) -> i128 {
        i128::from(d)
    }
    fn of(v: i64) -> i128 {
        i128::from(v)
    }
    fn buffer(w: &mut Work) -> &mut Vec<i64> {
        &mut w.deviation_wide
    }
}

impl RankSet {
    /// The designs of `bins`, listed in `by_x` (sorted by R) and `by_y` (sorted by output).
    fn new(
        prep: &Prepared,
        cluster: &[u32],
        bins: std::ops::Range<usize>,
        by_x: &[usize],
        by_y: &[usize],
    ) -> Self {
        let mut xpos = vec![0u32; prep.x.len()];
        for (p, &i) in by_x.iter().enumerate() {
            xpos[i] = p as u32;
        }
        let marked = |order: &[usize], values: &[f64]| -> Vec<u32> {
            (0..order.len())
                .map(|k| {
                    let tied = order
                        .get(k + 1)
                        .is_some_and(|&j| values[j] == values[order[k]]);
                    cluster[order[k]] | if tied { TIED } else { 0 }
                })
                .collect()
        };
        RankSet {
            bins,
            x_cluster: marked(by_x, &prep.x),
            y_cluster: marked(by_y, &prep.y),
            y_xpos: by_y.iter().map(|&i| xpos[i]).collect(),
        }
    }

    /// Spearman's rho of R and the output over this set under the draw counts `per_cluster`,
    /// as [`super::weighted_spearman`] computes it: the same exact integer sums of weight times
    /// products of doubled rank deviations, rounded once.
    /// `work.bin_count` holds each bin's total count (the bins' pass).
    fn spearman(&self, per_cluster: &[u32], work: &mut Work) -> f64 {
        let total = work.bin_count[self.bins.clone()].iter().sum::<u64>() as i64;
        let (sxy, sxx, syy) = if total < NARROW_TOTAL {
            self.sums::<Narrow>(per_cluster, total, work)
        } else {
            self.sums::<Wide>(per_cluster, total, work)
        };
        spearman_from_sums(sxy, sxx, syy)
    }

    /// The three sums (cross, R, output) in the integer width `W`: one pass by R (each tie
    /// group's doubled deviation 2 before + group - total, written per R position), one by output
    /// (its deviations, and the cross products with the R deviations read at each design's R
    /// position).
    fn sums<W: Width>(
        &self,
        per_cluster: &[u32],
        total: i64,
        work: &mut Work,
    ) -> (i128, i128, i128) {
        let weight = |c: u32| i64::from(per_cluster[(c & !TIED) as usize]);
        let deviation_x = W::buffer(work);
        deviation_x.resize(self.x_cluster.len(), W::Deviation::default());
        // A tie group from `start`: its end and total count (a design alone in its group, most
        // of them, takes the first branch).
        let group = |order: &[u32], start: usize| {
            let c = order[start];
            if c & TIED == 0 {
                return (start + 1, weight(c));
            }
            let (mut end, mut size) = (start, 0);
            loop {
                let c = order[end];
                size += weight(c);
                end += 1;
                if c & TIED == 0 {
                    return (end, size);
                }
            }
        };
        let (mut sxx, mut before, mut k) = (W::Sum::default(), 0i64, 0);
        while k < self.x_cluster.len() {
            let (end, size) = group(&self.x_cluster, k);
            let d = 2 * before + size - total;
            deviation_x[k..end].fill(W::deviation(d));
            sxx = sxx + W::of(size) * W::of(d) * W::of(d);
            (before, k) = (before + size, end);
        }
        let (mut sxy, mut syy) = (W::Sum::default(), W::Sum::default());
        (before, k) = (0, 0);
        while k < self.y_cluster.len() {
            let (end, size) = group(&self.y_cluster, k);
            let d = 2 * before + size - total;
            syy = syy + W::of(size) * W::of(d) * W::of(d);
            // The group's weighted R deviations (alone in its group, its weight is the size).
            let cross = if end == k + 1 {
                W::of(size) * W::of_deviation(deviation_x[self.y_xpos[k] as usize])
            } else {
                let members = self.y_cluster[k..end].iter().zip(&self.y_xpos[k..end]);
                members.fold(W::Sum::default(), |sum, (&c, &p)| {
                    sum + W::of(weight(c)) * W::of_deviation(deviation_x[p as usize])
                })
            };
            sxy = sxy + cross * W::of(d);
            (before, k) = (before + size, end);
        }
        (sxy.into(), sxx.into(), syy.into())
    }
}

/// The used designs copied into the order of each pass, once per analysis.
pub(super) struct Orders<'a> {
    prep: &'a Prepared,
    /// Bins of the full-sample median and mean optima.
    optima: [usize; 2],
    all: RankSet,
    /// Below and above each optimum's bin (None for a side without bins; the mean's are the
    /// median's when both optima are one bin).
    sides: [[Option<RankSet>; 2]; 2],
    /// By bin, members by output (`prep.bin_members`): cluster, output and squared deviation
    /// from the mean output.
    m_cluster: Vec<u32>,
    m_y: Vec<f64>,
    m_centred_square: Vec<f64>,
}

impl<'a> Orders<'a> {
    pub(super) fn new(prep: &'a Prepared, optima: [usize; 2]) -> Self {
        let mut cluster = vec![0u32; prep.x.len()];
        for c in 0..prep.clusters() {
            for &i in &prep.cluster_members[prep.cluster_start[c]..prep.cluster_start[c + 1]] {
                cluster[i] = c as u32;
            }
        }
        let side = |bins: std::ops::Range<usize>| {
            (!bins.is_empty()).then(|| {
                let (lo, hi) = (prep.bin_start[bins.start], prep.bin_start[bins.end]);
                let by_y: Vec<usize> = prep
                    .by_y
                    .iter()
                    .copied()
                    .filter(|&i| bins.contains(&prep.bin_of[i]))
                    .collect();
                RankSet::new(prep, &cluster, bins, &prep.by_x[lo..hi], &by_y)
            })
        };
        let sides_of = |bin: usize| [side(0..bin), side(bin + 1..prep.bins())];
        let median = sides_of(optima[0]);
        let mean = if optima[1] == optima[0] {
            [None, None]
        } else {
            sides_of(optima[1])
        };
        let members = &prep.bin_members;
        Orders {
            prep,
            optima,
            all: RankSet::new(prep, &cluster, 0..prep.bins(), &prep.by_x, &prep.by_y),
            sides: [median, mean],
            m_cluster: members.iter().map(|&i| cluster[i]).collect(),
            m_y: members.iter().map(|&i| prep.y[i]).collect(),
            m_centred_square: members.iter().map(|&i| prep.centred_square[i]).collect(),
        }
    }

    /// One resample's statistics from its draw count per cluster.
    fn replicate(&self, per_cluster: &[u32], b: &mut Work) -> Replicate {
        let prep = self.prep;
        // The bins' pass, as super::weighted_correlation_ratio and super::bin_argmin make it.
        let mut squares = 0.0;
        let mut win: [Option<(usize, f64)>; 2] = [None; 2];
        for bin in 0..prep.bins() {
            let range = prep.bin_start[bin]..prep.bin_start[bin + 1];
            let clusters = &self.m_cluster[range.clone()];
            let ys = &self.m_y[range.clone()];
            let (mut wb, mut sb, mut total) = (0.0, 0.0, 0u64);
            for ((&c, &y), &sq) in clusters.iter().zip(ys).zip(&self.m_centred_square[range]) {
                let count = per_cluster[c as usize];
                let c = f64::from(count);
                wb += c;
                sb += c * y;
                squares += c * sq;
                total += u64::from(count);
            }
            (b.bin_count[bin], b.bin_weight[bin], b.bin_sum[bin]) = (total, wb, sb);
            if total == 0 {
                continue;
            }
            let median = weighted_median(clusters, ys, per_cluster, total);
            let mean = sb / total as f64;
            for (best, value) in win.iter_mut().zip([median, mean]) {
                if best.is_none_or(|(_, v)| value < v) {
                    *best = Some((bin, value));
                }
            }
        }
        let (eta2, eps2) = correlation_ratio_from_bins(
            b.bin_weight.iter().copied().zip(b.bin_sum.iter().copied()),
            squares,
            prep.y_centre,
        );
        let mut trend = |set: &Option<RankSet>| match set {
            Some(set) => set.spearman(per_cluster, b),
            None => f64::NAN,
        };
        let of_median = [trend(&self.sides[0][0]), trend(&self.sides[0][1])];
        let of_mean = if self.optima[1] == self.optima[0] {
            of_median
        } else {
            [trend(&self.sides[1][0]), trend(&self.sides[1][1])]
        };
        Replicate {
            win: win.map(|w| w.map(|(bin, _)| bin)),
            sides: [of_median, of_mean],
            rho: self.all.spearman(per_cluster, b),
            eta2,
            eps2,
        }
    }
}

/// Type-7 median of a bin's outputs `ys` (increasing) whose designs are in `clusters`, each
/// counted its cluster's draws, `total` of them (at least one): as [`super::weighted_quantile`]
/// at p = 0.5.
fn weighted_median(clusters: &[u32], ys: &[f64], per_cluster: &[u32], total: u64) -> f64 {
    let h = (total - 1) as f64 * 0.5;
    let lo = h.floor() as u64;
    let frac = h - lo as f64;
    let (mut at_lo, mut at_hi) = (None, None);
    let mut seen = 0u64;
    for (&c, &y) in clusters.iter().zip(ys) {
        let count = u64::from(per_cluster[c as usize]);
        if count == 0 {
            continue;
        }
        seen += count;
        if at_lo.is_none() && lo < seen {
            at_lo = Some(y);
        }
        if lo + 1 < seen || seen == total {
            at_hi = Some(y);
            break;
        }
    }
    let (a, b) = (at_lo.unwrap_or(f64::NAN), at_hi.unwrap_or(f64::NAN));
    if frac == 0.0 {
        a
    } else {
        a + frac * (b - a)
    }
}

impl Orders<'_> {
    /// The statistics of `bootstrap` resamples drawn from one stream seeded with `seed`, in
    /// resample order, on the workers whose buffers `workers` holds; the same on any thread
    /// count.
    pub(super) fn replicates(
        &self,
        bootstrap: usize,
        seed: u64,
        workers: &Workers,
    ) -> Vec<Replicate> {
        let chunk = chunk_draws(rayon::current_num_threads(), self.prep.clusters());
        self.replicates_in_chunks(bootstrap, seed, chunk, workers)
    }

    /// As [`Orders::replicates`], holding at most `chunk_draws` draws (at least one resample's).
    pub(super) fn replicates_in_chunks(
        &self,
        bootstrap: usize,
        seed: u64,
        chunk_draws: usize,
        workers: &Workers,
    ) -> Vec<Replicate> {
        let prep = self.prep;
        let clusters = prep.clusters();
        let per_chunk = chunk_resamples(bootstrap, clusters, chunk_draws);
        let draw = |rng: &mut StdRng, resamples: usize, buf: &mut Vec<u32>| {
            buf.clear();
            buf.extend((0..resamples * clusters).map(|_| rng.random_range(0..clusters) as u32));
        };
        let evaluate = |draws: &[u32]| -> Replicate {
            let slots = &workers.slots;
            let slot = rayon::current_thread_index().unwrap_or(0) % slots.len();
            let mut guard = slots[slot].lock().unwrap_or_else(|e| e.into_inner());
            let buffers = guard.get_or_insert_with(|| {
                #[cfg(test)]
                workers
                    .made
                    .fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                Buffers::default()
            });
            buffers.fit(prep);
            buffers.per_cluster.fill(0);
            for &c in draws {
                buffers.per_cluster[c as usize] += 1;
            }
            self.replicate(&buffers.per_cluster, &mut buffers.work)
        };

        let mut rng = StdRng::seed_from_u64(seed);
        let (mut current, mut next) = (Vec::new(), Vec::new());
        draw(&mut rng, per_chunk.min(bootstrap), &mut current);
        let mut out = Vec::with_capacity(bootstrap);
        while !current.is_empty() {
            let resamples = current.len() / clusters;
            let after = per_chunk.min(bootstrap - out.len() - resamples);
            let (_, done) = rayon::join(
                || draw(&mut rng, after, &mut next),
                || {
                    current
                        .par_chunks(clusters)
                        .map(evaluate)
                        .collect::<Vec<_>>()
                },
            );
            out.extend(done);
            std::mem::swap(&mut current, &mut next);
        }
        out
    }
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;

    /// Truth: chunk sizes follow their definition (whole resamples, at least one, at most the
    /// bootstrap, at most the draws given unless one resample needs more).
    #[test]
    fn chunks_hold_whole_resamples_within_the_draws_given() {
        assert_eq!(chunk_resamples(1000, 8192, CHUNK_DRAWS), 256);
        assert_eq!(chunk_resamples(100, 10, CHUNK_DRAWS), 100);
        assert_eq!(chunk_resamples(1000, 1 << 22, CHUNK_DRAWS), 1);
        assert_eq!(chunk_draws(2, 1 << 22), 2 << 22);
        assert_eq!(draws_bytes(8192, 1000, 2), 512 * 8192 * 4);
    }

    /// Truth: the same exact integers in two widths. Spearman's sums in i64 with i32
    /// deviations (the width below [`NARROW_TOTAL`]) and in i128 with i64 deviations, on designs
    /// with ties in R and y, in clusters, under random counts: equal.
    #[test]
    fn narrow_and_wide_sums_are_the_same_integers() {
        use rand::rngs::StdRng;
        use rand::{Rng, SeedableRng};
        let mut rng = StdRng::seed_from_u64(3);
        let n = 500;
        let r: Vec<f64> = (0..n).map(|_| 10f64.powi(rng.random_range(5..9))).collect();
        let y: Vec<f64> = (0..n).map(|_| rng.random_range(0..40) as f64).collect();
        let clusters: Vec<usize> = (0..n).map(|i| i / 4).collect();
        let used: Vec<usize> = (0..n).collect();
        let prep = super::super::prepare(&r, &y, &used, Some(&clusters), 5);
        let orders = Orders::new(&prep, [2, 0]);
        let mut work = Work::default();
        for _ in 0..20 {
            let per_cluster: Vec<u32> = (0..prep.clusters())
                .map(|_| rng.random_range(0..4))
                .collect();
            let total = (0..n)
                .map(|i| i64::from(per_cluster[clusters[i]]))
                .sum::<i64>();
            let narrow = orders.all.sums::<Narrow>(&per_cluster, total, &mut work);
            let wide = orders.all.sums::<Wide>(&per_cluster, total, &mut work);
            assert_eq!(narrow, wide);
            assert!(narrow.1 > 0 && narrow.2 > 0);
        }
    }

    /// The parallel loop against the serial one is in `super::tests`
    /// (`parallel_replicates_equal_the_serial_loop_bit_for_bit`), which reaches the chunked
    /// form through this.
    pub(in crate::analysis::ratio) fn in_chunks(
        prep: &Prepared,
        optima: [usize; 2],
        bootstrap: usize,
        seed: u64,
        chunk_draws: usize,
    ) -> Vec<Replicate> {
        Orders::new(prep, optima).replicates_in_chunks(
            bootstrap,
            seed,
            chunk_draws,
            &Workers::new(),
        )
    }
}
