//! The bootstrap of the ratio analysis at scale: every resample's statistics from the cluster
//! draws, in parallel over resamples and with the same numbers as the per-design forms of
//! [`super`] (same draws, same order of floating-point operations), whatever the thread count.
//!
//! # Draws
//! One seeded stream, drawn serially in resample order: resample r takes the r-th block of
//! `clusters` draws, exactly as a serial loop would. The draws of a chunk of resamples are made
//! while the previous chunk is evaluated, and a chunk holds at most [`CHUNK_DRAWS`] draws, so
//! memory stays bounded (8 MiB of draws in flight at N = 65536, not 917 504 x 1000 indices).
//!
//! # Layout
//! A resample's multiplicity of design i is the draw count of its cluster, so a resample is one
//! table of `clusters` counts (256 KiB at 65 536 clusters, cache-resident) and every pass reads
//! the designs' cluster ids, labels and values in the order it visits them, copied once into
//! that order: the bins' members by output (median, mean), the designs by output (ranks of y),
//! by R (ranks of R, and the Spearman sums; the y pass scatters its ranks to the designs' R
//! positions, so this pass streams them) and by index
//! (correlation ratio, which [`super::weighted_correlation_ratio`] does in that order). Ranks of
//! y are kept as twice the rank in a u32 (exact: ranks are half-integers).

use std::sync::Mutex;

use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use rayon::prelude::*;

use super::{weighted_correlation_ratio, Prepared};

/// Most cluster draws (4 bytes each) held per chunk of resamples.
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

/// Buffers of one worker, reused across its resamples.
struct Scratch {
    draws_per_cluster: Vec<u32>,
    /// Twice the average rank of y over all designs, the median optimum's side, the mean's, by
    /// R position (scattered by the y pass so that the R pass streams them).
    y_ranks: Vec<[u32; 3]>,
    bin_weight: Vec<f64>,
    bin_sum: Vec<f64>,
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

    fn scratch(&self) -> Scratch {
        let bins = self.prep.bins();
        Scratch {
            draws_per_cluster: vec![0; self.prep.clusters()],
            y_ranks: vec![[0; 3]; self.prep.x.len()],
            bin_weight: vec![0.0; bins],
            bin_sum: vec![0.0; bins],
        }
    }

    /// The statistics of `bootstrap` resamples drawn from one stream seeded with `seed`, in
    /// resample order; the same on any thread count.
    pub(super) fn replicates(&self, bootstrap: usize, seed: u64) -> Vec<Replicate> {
        self.replicates_in_chunks(bootstrap, seed, CHUNK_DRAWS)
    }

    /// As [`Orders::replicates`], holding at most `chunk_draws` draws (at least one resample's).
    pub(super) fn replicates_in_chunks(
        &self,
        bootstrap: usize,
        seed: u64,
        chunk_draws: usize,
    ) -> Vec<Replicate> {
        let clusters = self.prep.clusters();
        let per_chunk = (chunk_draws / clusters).clamp(1, bootstrap.max(1));
        let draw = |rng: &mut StdRng, resamples: usize, buf: &mut Vec<u32>| {
            buf.clear();
            buf.extend((0..resamples * clusters).map(|_| rng.random_range(0..clusters) as u32));
        };
        // One scratch per worker of the pool that runs the resamples, taken by thread index.
        let scratch: Vec<Mutex<Option<Scratch>>> = (0..rayon::current_num_threads())
            .map(|_| Mutex::new(None))
            .collect();
        let evaluate = |draws: &[u32]| -> Replicate {
            let slot = rayon::current_thread_index().unwrap_or(0) % scratch.len();
            let mut guard = scratch[slot].lock().unwrap_or_else(|e| e.into_inner());
            self.resample(draws, guard.get_or_insert_with(|| self.scratch()))
        };

        let mut rng = StdRng::seed_from_u64(seed);
        let (mut current, mut next) = (Vec::new(), Vec::new());
        draw(&mut rng, per_chunk.min(bootstrap), &mut current);
        let mut out = Vec::with_capacity(bootstrap);
        while !current.is_empty() {
            let after = per_chunk.min(bootstrap - out.len() - current.len() / clusters);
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

    /// One resample from its cluster draws.
    fn resample(&self, draws: &[u32], s: &mut Scratch) -> Replicate {
        let cc = &mut s.draws_per_cluster;
        cc.fill(0);
        for &c in draws {
            cc[c as usize] += 1;
        }
        let cc = &*cc;
        let (eta2, eps2) = weighted_correlation_ratio(
            self.prep,
            |i| cc[self.cluster[i] as usize],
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
        Replicate {
            win,
            sides: [
                side(self.optima[0], rho[1], rho[3]),
                side(self.optima[1], rho[4], rho[6]),
            ],
            rho: rho[0],
            eta2,
            eps2,
        }
    }

    /// The bins of the lowest median and lowest mean, as [`super::bin_argmin`] finds them, in
    /// one pass over the bins' members; `bin_weight` holds each bin's total multiplicity.
    fn bin_optima(&self, cc: &[u32], bin_weight: &[f64]) -> [Option<usize>; 2] {
        let mut best: [Option<(usize, f64)>; 2] = [None, None];
        for (b, &weight) in bin_weight.iter().enumerate() {
            let range = self.prep.bin_start[b]..self.prep.bin_start[b + 1];
            let total = weight as u64;
            // Type-7 median positions, as in super::weighted_quantile.
            let h = total.saturating_sub(1) as f64 * 0.5;
            let lo = h.floor() as u64;
            let frac = h - lo as f64;
            let (mut at_lo, mut at_hi) = (None, None);
            let (mut seen, mut w, mut sum) = (0u64, 0u64, 0.0);
            for (&c, &y) in self.m_cluster[range.clone()].iter().zip(&self.m_y[range]) {
                let c = cc[c as usize];
                w += u64::from(c);
                sum += f64::from(c) * y;
                if c == 0 {
                    continue;
                }
                seen += u64::from(c);
                if at_lo.is_none() && lo < seen {
                    at_lo = Some(y);
                }
                if at_hi.is_none() && (lo + 1 < seen || seen == total) {
                    at_hi = Some(y);
                }
            }
            let median = match (at_lo, at_hi) {
                (Some(a), Some(b)) if total > 0 => {
                    Some(if frac == 0.0 { a } else { a + frac * (b - a) })
                }
                _ => None,
            };
            let mean = (w > 0).then(|| sum / w as f64);
            for (k, value) in [median, mean].into_iter().enumerate() {
                if let Some(v) = value {
                    if best[k].is_none_or(|(_, bv)| v < bv) {
                        best[k] = Some((b, v));
                    }
                }
            }
        }
        best.map(|b| b.map(|(bin, _)| bin))
    }

    /// Twice the average rank of each design's y in each of its three rank sets, stored at the
    /// design's R position (absent designs are skipped: no pass reads their ranks); returns the
    /// total multiplicity of every set.
    fn y_ranks(&self, cc: &[u32], ranks: &mut [[u32; 3]]) -> [u64; SETS] {
        let n = ranks.len();
        let mut before = [0u64; SETS];
        let mut q = 0;
        while q < n {
            if !self.y_tie_next[q] {
                // No tie (the common case): the design is its own group.
                let w = u64::from(cc[self.y_cluster[q] as usize]);
                if w > 0 {
                    let sets = sets_of(self.y_label[q]);
                    ranks[self.y_xpos[q] as usize] = sets.map(|j| (2 * before[j] + w + 1) as u32);
                    for j in sets {
                        before[j] += w;
                    }
                }
                q += 1;
                continue;
            }
            let end = group_end(&self.y_tie_next, q);
            let group = self.group_totals(&self.y_cluster, &self.y_label, q..end, cc);
            for k in q..end {
                let sets = sets_of(self.y_label[k]);
                ranks[self.y_xpos[k] as usize] =
                    sets.map(|j| (2 * before[j] + group[j] + 1) as u32);
            }
            for j in 0..SETS {
                before[j] += group[j];
            }
            q = end;
        }
        before
    }

    /// Total multiplicity of each rank set over the positions `range` of an order.
    fn group_totals(
        &self,
        cluster: &[u32],
        label: &[u8],
        range: std::ops::Range<usize>,
        cc: &[u32],
    ) -> [u64; SETS] {
        let mut group = [0u64; SETS];
        for k in range {
            let w = u64::from(cc[cluster[k] as usize]);
            for set in sets_of(label[k]) {
                group[set] += w;
            }
        }
        group
    }

    /// Spearman's rho in each rank set, as [`super::weighted_spearman`] computes it (average
    /// ranks of R and y, sums in R order), from the y ranks and the sets' totals.
    fn spearman_sums(&self, cc: &[u32], y_ranks: &[[u32; 3]], totals: &[u64; SETS]) -> [f64; SETS] {
        let n = y_ranks.len();
        let mean = totals.map(|t| (t as f64 + 1.0) / 2.0);
        let mut sums = [[0.0f64; 3]; SETS];
        let mut before = [0u64; SETS];
        // Adds one present design with its R-rank group `group` to its three sets.
        let mut add = |k: usize, c: u32, before: &[u64; SETS], group: &dyn Fn(usize) -> u64| {
            let w = f64::from(c);
            let ry = y_ranks[k];
            for (slot, set) in sets_of(self.x_label[k]).into_iter().enumerate() {
                let rx = before[set] as f64 + (group(set) as f64 + 1.0) / 2.0;
                let (dx, dy) = (rx - mean[set], f64::from(ry[slot]) / 2.0 - mean[set]);
                let s = &mut sums[set];
                s[0] += w * dx * dy;
                s[1] += w * dx * dx;
                s[2] += w * dy * dy;
            }
        };
        let mut p = 0;
        while p < n {
            if !self.x_tie_next[p] {
                let c = cc[self.x_cluster[p] as usize];
                if c > 0 {
                    add(p, c, &before, &|_| u64::from(c));
                    for j in sets_of(self.x_label[p]) {
                        before[j] += u64::from(c);
                    }
                }
                p += 1;
                continue;
            }
            let end = group_end(&self.x_tie_next, p);
            let group = self.group_totals(&self.x_cluster, &self.x_label, p..end, cc);
            for k in p..end {
                let c = cc[self.x_cluster[k] as usize];
                if c > 0 {
                    add(k, c, &before, &|j| group[j]);
                }
            }
            for j in 0..SETS {
                before[j] += group[j];
            }
            p = end;
        }
        sums.map(|[sxy, sxx, syy]| sxy / (sxx * syy).sqrt())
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
