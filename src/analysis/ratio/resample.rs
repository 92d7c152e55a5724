//! The bootstrap of the ratio analysis at scale: every resample's statistics from the cluster
//! draws, in parallel over groups of resamples and with the same numbers as the per-design forms
//! of [`super`] (same draws, same order of floating-point operations), whatever the thread count.
//!
//! # Draws
//! One seeded stream, drawn serially in resample order: resample r takes the r-th block of
//! `clusters` draws, exactly as a serial loop would. The draws of a chunk of resamples are made
//! while the previous chunk is evaluated, and a chunk holds at most [`CHUNK_DRAWS`] draws, so
//! memory stays bounded (8 MiB of draws in flight at N = 65536, not 917 504 x 1000 indices).
//!
//! # Lanes
//! [`LANES`] resamples are evaluated together, one per lane: each pass over the designs reads a
//! design's data and its cluster's counts (stored interleaved, one `[u32; LANES]` per cluster)
//! once for all lanes, and updates every lane's accumulators with the operations, in the order,
//! that the resample alone would make; the lane loops are fixed-size array loops in small
//! out-of-line steps ([`add_products`], [`rank_and_count`], [`bin_members`], [`add_counts`]),
//! where the compiler vectorises them (SSE2; inlined into a pass it leaves them scalar). Alone, a resample's pass is one serial chain through memory (a running
//! sum at a data-dependent index per design); the lanes share that chain's latency. A design
//! absent from a lane's resample (count 0) is computed there too, with weight 0: counts add 0, and
//! the Spearman sums add 0·finite = ±0 to sums that start at +0.0 (so are never -0.0), which
//! changes none of them, exactly as skipping the design. Chunks hold whole groups of lanes where
//! they hold one; a short group (the last of a bootstrap that is not a multiple of [`LANES`], or a
//! chunk of fewer resamples) is padded with empty lanes whose results are dropped.
//!
//! # Layout
//! Every pass reads the designs' cluster ids, labels and values in the order it visits them,
//! copied once into that order: the bins' members by output (median, mean), the designs by output
//! (ranks of y), by R (ranks of R, and the Spearman sums; the y pass scatters its ranks to the
//! designs' R positions, prefetched a few designs ahead, so this pass streams them) and by index (correlation ratio, which
//! [`super::weighted_correlation_ratio_lanes`] does in that order). Ranks of y are kept as twice
//! the rank in a u32 (exact: ranks are half-integers); by [`Orders::new`]'s guard, a resample
//! holds fewer than 2^31 designs, so twice a rank fits a u32 and counts fit an i32. When both
//! optima are one bin, the mean's rank sets are the median's and are computed once
//! ([`Orders::share_sides`]).

use std::sync::Mutex;

use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use rayon::prelude::*;

use super::{weighted_correlation_ratio_lanes, Prepared};

/// Most cluster draws (4 bytes each) held per chunk of resamples.
const CHUNK_DRAWS: usize = 1 << 21;

/// Resamples evaluated together, one per lane, by each pass over the designs.
pub(super) const LANES: usize = 8;

/// One value per lane.
type Lanes<T> = [T; LANES];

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

/// The used designs copied into the order of each pass.
pub(super) struct Orders<'a> {
    prep: &'a Prepared,
    /// Bins of the full-sample median and mean optima.
    optima: [usize; 2],
    /// Cluster of each design, by index.
    cluster: Vec<u32>,
    /// By y (the order of `prep.by_y`): cluster, packed side labels, whether the next design has
    /// the same y (a tie), and the design's position in the R order (where its y ranks go).
    y_cluster: Vec<u32>,
    y_label: Vec<u8>,
    y_tie_next: Vec<bool>,
    y_xpos: Vec<u32>,
    /// By R (`prep.by_x`): the same, without the position.
    x_cluster: Vec<u32>,
    x_label: Vec<u8>,
    x_tie_next: Vec<bool>,
    /// By bin, members by y (`prep.bin_members`): cluster and output.
    m_cluster: Vec<u32>,
    m_y: Vec<f64>,
}

/// Buffers of one worker, reused across its groups of resamples.
struct Scratch {
    /// Draw count of each cluster in each lane's resample.
    draws_per_cluster: Vec<Lanes<u32>>,
    /// Twice the average rank of y over all designs, the median optimum's side, the mean's, per
    /// lane, by R position (scattered by the y pass so that the R pass streams them).
    y_ranks: Vec<[Lanes<u32>; 3]>,
    bin_weight: Vec<Lanes<f64>>,
    bin_sum: Vec<Lanes<f64>>,
}

/// Rank sets: all designs (0), then below / in / above the median optimum's bin (1-3) and the
/// mean optimum's bin (4-6).
const SETS: usize = 7;

/// 0, 1, 2 for a bin below, at or above `optimum`.
fn side_label(bin: usize, optimum: usize) -> u8 {
    u8::from(bin >= optimum) + u8::from(bin > optimum)
}

/// The three rank sets a design with packed label `label` belongs to.
fn sets_of(label: u8) -> [usize; 3] {
    [0, 1 + usize::from(label & 3), 4 + usize::from(label >> 2)]
}

/// A count, or twice a rank deviation (as two's complement), as f64 through i32, which SSE2
/// converts two at a time; exact, as both are below 2^31 in magnitude ([`Orders::new`]).
fn real(count: u32) -> f64 {
    f64::from(count as i32)
}

impl<'a> Orders<'a> {
    /// `None` when a resample could hold so many designs that twice a rank overflows u32.
    pub(super) fn new(prep: &'a Prepared, optima: [usize; 2]) -> Option<Self> {
        let n = prep.x.len();
        let largest = (0..prep.clusters())
            .map(|c| prep.cluster_start[c + 1] - prep.cluster_start[c])
            .max()
            .unwrap_or(0);
        if (prep.clusters() as u64 * largest as u64) >= u64::from(u32::MAX / 2) {
            return None;
        }
        let mut cluster = vec![0u32; n];
        for c in 0..prep.clusters() {
            for &i in &prep.cluster_members[prep.cluster_start[c]..prep.cluster_start[c + 1]] {
                cluster[i] = c as u32;
            }
        }
        let label = |i: usize| {
            side_label(prep.bin_of[i], optima[0]) | side_label(prep.bin_of[i], optima[1]) << 2
        };
        let tie_next = |order: &[usize], values: &[f64]| -> Vec<bool> {
            (0..n)
                .map(|k| k + 1 < n && values[order[k]] == values[order[k + 1]])
                .collect()
        };
        let mut xpos = vec![0u32; n];
        for (p, &i) in prep.by_x.iter().enumerate() {
            xpos[i] = p as u32;
        }
        Some(Orders {
            prep,
            optima,
            y_cluster: prep.by_y.iter().map(|&i| cluster[i]).collect(),
            y_label: prep.by_y.iter().map(|&i| label(i)).collect(),
            y_tie_next: tie_next(&prep.by_y, &prep.y),
            y_xpos: prep.by_y.iter().map(|&i| xpos[i]).collect(),
            x_cluster: prep.by_x.iter().map(|&i| cluster[i]).collect(),
            x_label: prep.by_x.iter().map(|&i| label(i)).collect(),
            x_tie_next: tie_next(&prep.by_x, &prep.x),
            m_cluster: prep.bin_members.iter().map(|&i| cluster[i]).collect(),
            m_y: prep.bin_members.iter().map(|&i| prep.y[i]).collect(),
            cluster,
        })
    }

    /// The (slot, rank set) pairs of a design with packed label `label` that the passes
    /// compute: all three, or the first two when both optima are one bin (the mean's sets are
    /// then the median's, [`Orders::share_sides`]).
    fn slots(&self, label: u8) -> impl Iterator<Item = (usize, usize)> {
        let slots = if self.optima[0] == self.optima[1] {
            2
        } else {
            3
        };
        sets_of(label).into_iter().enumerate().take(slots)
    }

    /// When both optima are one bin, the mean optimum's rank sets (4-6) hold the same designs
    /// as the median's (1-3), so their totals and sums are the same numbers, from the same
    /// operations: copied instead of computed again.
    fn share_sides<T: Copy>(&self, per_set: &mut [T; SETS]) {
        if self.optima[0] == self.optima[1] {
            per_set.copy_within(1..4, 4);
        }
    }

    fn scratch(&self) -> Scratch {
        let bins = self.prep.bins();
        Scratch {
            draws_per_cluster: vec![[0; LANES]; self.prep.clusters()],
            y_ranks: vec![[[0; LANES]; 3]; self.prep.x.len()],
            bin_weight: vec![[0.0; LANES]; bins],
            bin_sum: vec![[0.0; LANES]; bins],
        }
    }

    /// The statistics of `bootstrap` resamples drawn from one stream seeded with `seed`, in
    /// resample order; the same on any thread count.
    pub(super) fn replicates(&self, bootstrap: usize, seed: u64) -> Vec<Replicate> {
        self.replicates_in_chunks(bootstrap, seed, CHUNK_DRAWS)
    }

    /// As [`Orders::replicates`], holding at most `chunk_draws` draws (at least one resample's;
    /// whole lane groups where it holds one).
    pub(super) fn replicates_in_chunks(
        &self,
        bootstrap: usize,
        seed: u64,
        chunk_draws: usize,
    ) -> Vec<Replicate> {
        let clusters = self.prep.clusters();
        let per_chunk = (chunk_draws / clusters).clamp(1, bootstrap.max(1));
        let per_chunk = if per_chunk >= LANES {
            per_chunk / LANES * LANES
        } else {
            per_chunk
        };
        let draw = |rng: &mut StdRng, resamples: usize, buf: &mut Vec<u32>| {
            buf.clear();
            buf.extend((0..resamples * clusters).map(|_| rng.random_range(0..clusters) as u32));
        };
        // One scratch per worker of the pool that runs the resamples, taken by thread index.
        let scratch: Vec<Mutex<Option<Scratch>>> = (0..rayon::current_num_threads())
            .map(|_| Mutex::new(None))
            .collect();
        let evaluate = |draws: &[u32]| -> Lanes<Replicate> {
            let slot = rayon::current_thread_index().unwrap_or(0) % scratch.len();
            let mut guard = scratch[slot].lock().unwrap_or_else(|e| e.into_inner());
            self.resample_group(draws, guard.get_or_insert_with(|| self.scratch()))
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
                        .par_chunks(clusters * LANES)
                        .map(evaluate)
                        .collect::<Vec<_>>()
                },
            );
            // The chunk's last group may be short: its padding lanes are dropped.
            out.extend(done.into_iter().flatten().take(resamples));
            std::mem::swap(&mut current, &mut next);
        }
        out
    }

    /// Up to [`LANES`] resamples from their cluster draws (`clusters` draws each, in lane
    /// order); lanes without draws are padding (their replicates are meaningless).
    fn resample_group(&self, draws: &[u32], s: &mut Scratch) -> Lanes<Replicate> {
        let cc = &mut s.draws_per_cluster;
        cc.fill([0; LANES]);
        for (lane, draws) in draws.chunks(self.prep.clusters()).enumerate() {
            for &c in draws {
                cc[c as usize][lane] += 1;
            }
        }
        let cc = &*cc;
        let explained = weighted_correlation_ratio_lanes(
            self.prep,
            |i| cc[self.cluster[i] as usize].map(real),
            &mut s.bin_weight,
            &mut s.bin_sum,
        );
        let win = self.bin_optima(cc, &s.bin_weight);
        let totals = self.y_ranks(cc, &mut s.y_ranks);
        let rho = self.spearman_sums(cc, &s.y_ranks, &totals);
        let last = self.prep.bins() - 1;
        let side = |opt: usize, below: f64, above: f64| {
            [
                if opt == 0 { f64::NAN } else { below },
                if opt == last { f64::NAN } else { above },
            ]
        };
        std::array::from_fn(|l| Replicate {
            win: win[l],
            sides: [
                side(self.optima[0], rho[1][l], rho[3][l]),
                side(self.optima[1], rho[4][l], rho[6][l]),
            ],
            rho: rho[0][l],
            eta2: explained[l].0,
            eps2: explained[l].1,
        })
    }

    /// Each lane's bins of the lowest median and lowest mean, as [`super::bin_argmin`] finds
    /// them, in one pass over the bins' members; `bin_weight` holds each bin's total multiplicity.
    fn bin_optima(
        &self,
        cc: &[Lanes<u32>],
        bin_weight: &[Lanes<f64>],
    ) -> Lanes<[Option<usize>; 2]> {
        let mut best: Lanes<[Option<(usize, f64)>; 2]> = [[None; 2]; LANES];
        for (b, weight) in bin_weight.iter().enumerate() {
            let start = self.prep.bin_start[b];
            let range = start..self.prep.bin_start[b + 1];
            // Counts as i32 (exact, below 2^31), which SSE2 compares.
            let total = weight.map(|w| w as i32);
            // Type-7 median positions, as in super::weighted_quantile.
            let h = total.map(|t| t.saturating_sub(1).max(0) as f64 * 0.5);
            let lo = h.map(|h| h.floor() as i32);
            // weighted_quantile takes its lower (upper) order statistic from the first member
            // after which more than lo draws are seen (more than lo + 1, or all): seen only grows,
            // so that member's offset is the number of members after which the test fails. The
            // test only changes where seen does (a member drawn), as there, except before the
            // first member when the bin is empty, which has no median.
            let (seen, sum, before_lo, before_hi) = bin_members(
                cc,
                &self.m_cluster[range.clone()],
                &self.m_y[range],
                &lo,
                &total,
            );
            for l in 0..LANES {
                let at = |offset: i32| self.m_y[start + offset as usize];
                let median = (total[l] > 0).then(|| {
                    let (a, b) = (at(before_lo[l]), at(before_hi[l]));
                    let frac = h[l] - lo[l] as f64;
                    if frac == 0.0 {
                        a
                    } else {
                        a + frac * (b - a)
                    }
                });
                let mean = (seen[l] > 0).then(|| sum[l] / seen[l] as f64);
                for (k, value) in [median, mean].into_iter().enumerate() {
                    if let Some(v) = value {
                        if best[l][k].is_none_or(|(_, bv)| v < bv) {
                            best[l][k] = Some((b, v));
                        }
                    }
                }
            }
        }
        best.map(|lane| lane.map(|b| b.map(|(bin, _)| bin)))
    }

    /// Twice the average rank of each design's y in each of its three rank sets, per lane, stored
    /// at the design's R position; returns the total multiplicity of every set. A lane where the
    /// design is absent gets a rank that no sum weighs (its weight there is 0).
    fn y_ranks(&self, cc: &[Lanes<u32>], ranks: &mut [[Lanes<u32>; 3]]) -> [Lanes<u32>; SETS] {
        let n = ranks.len();
        let mut before = [[0u32; LANES]; SETS];
        let mut q = 0;
        while q < n {
            if let Some(&ahead) = self.y_xpos.get(q + PREFETCH_AHEAD) {
                prefetch(&ranks[ahead as usize]);
            }
            if !self.y_tie_next[q] {
                // No tie (the common case): the design is its own group.
                let w = &cc[self.y_cluster[q] as usize];
                let rank = &mut ranks[self.y_xpos[q] as usize];
                for (slot, set) in self.slots(self.y_label[q]) {
                    rank_and_count(&mut before[set], w, &mut rank[slot]);
                }
                q += 1;
                continue;
            }
            let end = group_end(&self.y_tie_next, q);
            let group = self.group_totals(&self.y_cluster, &self.y_label, q..end, cc);
            for k in q..end {
                let rank = &mut ranks[self.y_xpos[k] as usize];
                for (slot, set) in self.slots(self.y_label[k]) {
                    // On a copy: the group moves `before` once, below.
                    rank_and_count(&mut before[set].clone(), &group[set], &mut rank[slot]);
                }
            }
            for (b, g) in before.iter_mut().zip(&group) {
                add_counts(b, g);
            }
            q = end;
        }
        self.share_sides(&mut before);
        before
    }

    /// Total multiplicity of each rank set, per lane, over the positions `range` of an order.
    fn group_totals(
        &self,
        cluster: &[u32],
        label: &[u8],
        range: std::ops::Range<usize>,
        cc: &[Lanes<u32>],
    ) -> [Lanes<u32>; SETS] {
        let mut group = [[0u32; LANES]; SETS];
        for k in range {
            let w = &cc[cluster[k] as usize];
            for set in sets_of(label[k]) {
                add_counts(&mut group[set], w);
            }
        }
        group
    }

    /// Spearman's rho in each rank set, per lane, as [`super::weighted_spearman`] computes it
    /// (average ranks of R and y, sums in R order), from the y ranks and the sets' totals.
    ///
    /// The deviations from the mean rank are exact half-integers, so they are computed in
    /// integers, and each sum is twice the one there ([`add_products`]), halved at the end
    /// (exact): the same doubles, from the same roundings in the same order. A lane where the
    /// design is absent adds 0·finite = ±0 to a sum that started at +0.0 (and so is never
    /// -0.0): no change, as when the design is skipped.
    fn spearman_sums(
        &self,
        cc: &[Lanes<u32>],
        y_ranks: &[[Lanes<u32>; 3]],
        totals: &[Lanes<u32>; SETS],
    ) -> [Lanes<f64>; SETS] {
        let n = y_ranks.len();
        let mut sums = [[[0.0f64; LANES]; 3]; SETS];
        let mut before = [[0u32; LANES]; SETS];
        // Adds design k with weights c to its three sets, its R-rank group's totals in `group`
        // (by slot).
        let mut add =
            |k: usize, c: &Lanes<u32>, before: &[Lanes<u32>; SETS], group: [&Lanes<u32>; 3]| {
                let half_w = c.map(|c| real(c) * 0.5);
                for (slot, set) in self.slots(self.x_label[k]) {
                    let ry = &y_ranks[k][slot];
                    add_products(
                        &mut sums[set],
                        &half_w,
                        &before[set],
                        group[slot],
                        &totals[set],
                        ry,
                    );
                }
            };
        let mut p = 0;
        while p < n {
            if !self.x_tie_next[p] {
                let c = &cc[self.x_cluster[p] as usize];
                add(p, c, &before, [c; 3]);
                for (_, set) in self.slots(self.x_label[p]) {
                    add_counts(&mut before[set], c);
                }
                p += 1;
                continue;
            }
            let end = group_end(&self.x_tie_next, p);
            let group = self.group_totals(&self.x_cluster, &self.x_label, p..end, cc);
            for k in p..end {
                let sets = sets_of(self.x_label[k]);
                add(
                    k,
                    &cc[self.x_cluster[k] as usize],
                    &before,
                    sets.map(|set| &group[set]),
                );
            }
            for (b, g) in before.iter_mut().zip(&group) {
                add_counts(b, g);
            }
            p = end;
        }
        self.share_sides(&mut sums);
        // add_products' sums are doubled: halve them (exact).
        sums.map(|[sxy, sxx, syy]| {
            std::array::from_fn(|l| {
                let (sxy, sxx, syy) = (sxy[l] * 0.5, sxx[l] * 0.5, syy[l] * 0.5);
                sxy / (sxx * syy).sqrt()
            })
        })
    }
}

// Lane kernels: one step of a pass for all lanes. They stay out of line: inlined into a pass,
// whose steps update several data-dependent rows of one table per design, LLVM leaves them
// scalar; alone, each is a few SSE2 instructions per two or four lanes.

/// Twice the average rank, `rank` = 2 `before` + `group` + 1, of a design whose tie group has
/// total `group` after `before` draws; then `before` += `group`.
#[inline(never)]
fn rank_and_count(before: &mut Lanes<u32>, group: &Lanes<u32>, rank: &mut Lanes<u32>) {
    let b = *before;
    for l in 0..LANES {
        rank[l] = 2 * b[l] + group[l] + 1;
        before[l] = b[l] + group[l];
    }
}

/// One bin's members by y (clusters and outputs): per lane, the draws seen and the weighted
/// sum of y, and the number of members after which at most `lo` draws are seen (at most
/// `lo` + 1 and not all of `total`); see [`Orders::bin_optima`].
#[inline(never)]
fn bin_members(
    cc: &[Lanes<u32>],
    clusters: &[u32],
    ys: &[f64],
    lo: &Lanes<i32>,
    total: &Lanes<i32>,
) -> (Lanes<i32>, Lanes<f64>, Lanes<i32>, Lanes<i32>) {
    let (mut before_lo, mut before_hi) = ([0i32; LANES], [0i32; LANES]);
    let mut seen = [0i32; LANES];
    let mut sum = [0.0f64; LANES];
    for (&c, &y) in clusters.iter().zip(ys) {
        let c = &cc[c as usize];
        for l in 0..LANES {
            seen[l] += c[l] as i32;
            sum[l] += real(c[l]) * y;
            before_lo[l] += i32::from(seen[l] <= lo[l]);
            before_hi[l] += i32::from(!(lo[l] + 1 < seen[l] || seen[l] == total[l]));
        }
    }
    (seen, sum, before_lo, before_hi)
}

/// How many designs ahead the y pass asks for the cache lines of the ranks it will scatter.
const PREFETCH_AHEAD: usize = 16;

/// Asks the cache for the lines of `record` before it is written: the y pass scatters its ranks
/// to random places of a table larger than the L2 cache, and without the hint every design's
/// stores wait for their lines in turn (x86-64 only; elsewhere nothing).
#[inline(always)]
fn prefetch<T>(record: &T) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
        let p = (record as *const T).cast::<i8>();
        let size = std::mem::size_of::<T>();
        // SAFETY: a prefetch only hints the cache; it reads nothing and cannot fault. The two
        // addresses lie within `record` (the first and last byte).
        unsafe {
            _mm_prefetch::<_MM_HINT_T0>(p);
            _mm_prefetch::<_MM_HINT_T0>(p.wrapping_add(size - 1));
        }
    }
}

/// `to` += `counts`.
#[inline(never)]
fn add_counts(to: &mut Lanes<u32>, counts: &Lanes<u32>) {
    for l in 0..LANES {
        to[l] += counts[l];
    }
}

/// Adds twice weight·dx·dy, weight·dx², weight·dy² to the sums `s` of a rank set with total
/// `total`, for a design of half weight `half_w` after `before` draws in a tie group of total
/// `group` in R, with twice its y rank `ry`.
///
/// 2 dx = 2 before + group + 1 - (total + 1) and 2 dy are exact in integers (wrapping, read as
/// two's complement), and (weight / 2)·(2 dx) is weight·dx rounded once, as in
/// [`super::weighted_spearman`]; multiplying that by 2 dy (2 dx) instead of dy (dx) doubles the
/// product exactly, so each sum is exactly twice the one there, term by term and partial sum by
/// partial sum (scaling by 2 commutes with rounding; no term comes near overflow or underflow).
#[inline(never)]
fn add_products(
    s: &mut [Lanes<f64>; 3],
    half_w: &Lanes<f64>,
    before: &Lanes<u32>,
    group: &Lanes<u32>,
    total: &Lanes<u32>,
    ry: &Lanes<u32>,
) {
    for l in 0..LANES {
        let dx2 = real((2 * before[l] + group[l]).wrapping_sub(total[l]));
        let dy2 = real(ry[l].wrapping_sub(total[l] + 1));
        s[0][l] += half_w[l] * dx2 * dy2;
        s[1][l] += half_w[l] * dx2 * dx2;
        s[2][l] += half_w[l] * dy2 * dy2;
    }
}

/// End of the tie group that starts at `start` (`tie_next[k]`: position k + 1 ties with k).
fn group_end(tie_next: &[bool], start: usize) -> usize {
    let mut end = start + 1;
    while tie_next[end - 1] {
        end += 1;
    }
    end
}
