//! The bootstrap of the ratio analysis at scale: every resample's statistics from the cluster
//! draws, in parallel over groups of resamples and with the same numbers as the per-design forms
//! of [`super`] (same draws, same order of floating-point operations), whatever the thread count.
//!
//! # Draws
//! One seeded stream, drawn serially in resample order: resample r takes the r-th block of
//! `clusters` draws, exactly as a serial loop would. The draws of a chunk of resamples are made
//! while the previous chunk is evaluated, and a chunk holds at most [`CHUNK_DRAWS`] draws, or
//! two groups of lanes per worker where that is more, so memory stays bounded (8 MiB of draws
//! in flight at N = 65536, not 917 504 x 1000 indices) and every worker has groups to take.
//!
//! # Lanes
//! [`LANES`] resamples are evaluated together, one per lane: each pass over the designs reads a
//! design's data and its cluster's counts (stored interleaved, one byte per lane and cluster,
//! [`DrawRow`]) once for all lanes, and updates every lane's accumulators with the operations,
//! in the order, that the resample alone would make; the lane loops are fixed-size array loops
//! in small out-of-line steps ([`add_design()`], [`deviation_run()`], [`bin_members()`],
//! [`add_counts()`], [`single_cubes()`], [`draws_total()`], ...), where the compiler vectorises them
//! (inlined into a pass it leaves them scalar), each built for SSE2, AVX2 and AVX-512F and run
//! as the CPU allows (`lane_kernel!`). Sixteen lanes fill half a cache line with a design's R
//! deviations (u16 offsets, [`Deviations`]) and an AVX-512 register with its u32 lanes: each
//! random read of a table serves sixteen resamples. Alone, a resample's pass is one serial chain
//! through memory (a running sum at a data-dependent index per design); the lanes share that
//! chain's latency. A design absent from a lane's resample (count 0) is computed there too, with
//! weight 0: counts add 0, and the Spearman sums add exact zeros, which changes none of them,
//! exactly as skipping the design.
//! Chunks hold whole groups of lanes where they hold one; a short group (the last of a bootstrap
//! that is not a multiple of [`LANES`], or a chunk of fewer resamples) is padded with empty lanes
//! whose results are dropped.
//!
//! # Spearman's sums, exact
//! Spearman's rho comes from three sums of weight times products of doubled rank deviations, all
//! integers: [`super::weighted_spearman`] sums them in i128, and the y pass here gets the same
//! integers another way ([`Orders::spearman_sums`]): the two sums of squares in closed form from
//! the cubes of the tie groups' multiplicities, the cross sum from one product per design and set
//! in f64, exact because every term is an integer bounded below 2^53 / k, moved into i128 every k
//! designs ([`Orders::flush_interval`]; a group of resamples beyond the bound takes the reference
//! forms). Exact sums do not depend on their order, so the result is the same on any vector unit
//! and in any order of designs.
//!
//! # Layout
//! Every pass reads the designs' cluster ids, labels and values in the order it visits them,
//! copied once into that order: the designs by R (the R pass: each design's deviation from the
//! mean rank of R over all designs, written in R order, and each bin's total, as a bin is a run of
//! R positions), the bins' members by output (medians, means and the correlation ratio, which
//! [`super::weighted_correlation_ratio`] also sums in that order) and the designs by output (the
//! y pass: the ranks of y and the Spearman sums; it reads each design's R deviation at the
//! design's R position, prefetched a few designs ahead). The R deviations are stored as 16-bit
//! offsets from the first of their block of 128 R positions ([`Deviations`]): the y pass' reads
//! at random places come from a table of 32 bytes per design, which stays in a cache at twice the
//! designs that a table of u32 rows would.
//!
//! Deviations from the mean rank are kept doubled in a u32 read as two's complement (exact: ranks
//! are half-integers); by [`Orders::new`]'s guard, a resample holds fewer than 2^31 designs, so
//! they fit, and so do counts as i32. Only the deviations over all designs are stored: a side
//! (the bins below or above an optimum's bin) is a run of consecutive R positions, so within it
//! a design's R rank is its rank over all designs less the draws before the side, and its doubled
//! deviation is the stored one plus a constant of the side and lane ([`side_shift`]), exactly in
//! integers. The one exception is a design whose R-tie group crosses a side's edge (the bins split
//! tied R values by input order): its tie group within the side is smaller, so its deviation there
//! is computed from the group ([`Orders::straddler_deviation`]). When both optima are one bin, the
//! mean's sides are the median's and are computed once ([`Orders::share_sides`]).

use std::sync::Mutex;

use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use rayon::prelude::*;

use super::{correlation_ratio_from_bins, Prepared};

/// Most cluster draws (4 bytes each) held per chunk of resamples, unless two groups of lanes per
/// worker take more ([`Orders::replicates`]).
const CHUNK_DRAWS: usize = 1 << 21;

/// Resamples evaluated together, one per lane, by each pass over the designs.
pub(super) const LANES: usize = 16;

/// One value per lane.
type Lanes<T> = [T; LANES];

/// A block's first R deviation, one per lane, on a cache-line boundary ([`Deviations`]).
#[derive(Clone, Copy)]
#[repr(C, align(64))]
struct LaneRow(Lanes<u32>);

/// A design's R deviations as offsets from its block's first, one per lane, on a half-line
/// boundary: the y pass reads these rows at random places, and a row that straddled two lines
/// would cost two fills.
#[derive(Clone, Copy)]
#[repr(C, align(32))]
struct OffsetRow(Lanes<u16>);

/// R positions per block of [`Deviations`] (as a power of two): 128, so that the deviations of a
/// block of designs alone in their R-tie groups span at most 2 · 128 · 255 = 65280, which 16
/// bits hold whatever the draws.
pub(super) const BLOCK_SHIFT: u32 = 7;

/// Twice each design's R deviation over all designs, per lane, by R position (the R pass writes
/// it, the y pass reads it at random places): as the deviation of the first position of each
/// block of `1 << shift` positions (u32) and every position's offset from its block's (u16),
/// half the bytes of whole u32 rows, so that twice the designs fit a cache. A deviation, 2
/// before + group - total = before the design's tie group + after it - total, never falls
/// along the R order, so the offsets are never negative; a group of resamples in which one does
/// not fit 16 bits (an R-tie group of more than about 32 000 draws across a block's edge) takes
/// the reference forms ([`Orders::by_reference`]).
struct Deviations {
    shift: u32,
    base: Vec<LaneRow>,
    offset: Vec<OffsetRow>,
}

impl Deviations {
    fn new(designs: usize, shift: u32) -> Self {
        let mut table = Deviations {
            shift,
            base: Vec::new(),
            offset: Vec::new(),
        };
        table.resize(designs, shift);
        table
    }

    /// Blocks of `1 << shift` positions that `designs` positions take (one to spare).
    fn blocks(designs: usize, shift: u32) -> usize {
        (designs >> shift) + 1
    }

    /// Resizes the table to `designs` positions in blocks of `1 << shift` (its contents are
    /// written whole by every R pass).
    fn resize(&mut self, designs: usize, shift: u32) {
        self.shift = shift;
        let blocks = Self::blocks(designs, shift);
        self.base.resize(blocks, LaneRow([0; LANES]));
        self.offset.resize(designs, OffsetRow([0; LANES]));
    }

    /// Heap bytes for `designs` designs in blocks of 2^[`BLOCK_SHIFT`].
    fn bytes(designs: usize) -> usize {
        Self::blocks(designs, BLOCK_SHIFT) * std::mem::size_of::<LaneRow>()
            + designs * std::mem::size_of::<OffsetRow>()
    }

    fn len(&self) -> usize {
        self.offset.len()
    }

    /// The doubled deviations at R position `p`.
    #[inline(always)]
    fn get(&self, p: usize) -> Lanes<u32> {
        let (base, offset) = (&self.base[p >> self.shift].0, &self.offset[p].0);
        std::array::from_fn(|l| base[l].wrapping_add(u32::from(offset[l])))
    }

    /// Stores `deviation` at R position `p` (positions are stored in increasing order), where
    /// `block_first` holds its block's first deviation (set here at a block's first position);
    /// `most` keeps the largest offset per lane (one above 65535 is stored truncated, and its
    /// group must not use the table).
    #[inline(always)]
    fn store(
        &mut self,
        p: usize,
        deviation: &Lanes<u32>,
        block_first: &mut Lanes<u32>,
        most: &mut Lanes<u32>,
    ) {
        if p & ((1 << self.shift) - 1) == 0 {
            *block_first = *deviation;
            self.base[p >> self.shift] = LaneRow(*deviation);
        }
        let row = &mut self.offset[p].0;
        for l in 0..LANES {
            let offset = deviation[l].wrapping_sub(block_first[l]);
            most[l] = most[l].max(offset);
            row[l] = offset as u16;
        }
    }
}

/// A cluster's draw count in each lane's resample, a byte each (a resample whose counts do not
/// fit takes the reference forms, [`Orders::by_reference`]): at N = 65536 the table of all
/// clusters is 1 MiB, which stays in the L2 cache that the passes' random reads of it hit.
/// Aligned so that a row never straddles two cache lines.
#[derive(Clone, Copy)]
#[repr(C, align(16))]
struct DrawRow(Lanes<u8>);

impl std::ops::Deref for DrawRow {
    type Target = Lanes<u8>;
    fn deref(&self) -> &Lanes<u8> {
        &self.0
    }
}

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
    /// By y (the order of `prep.by_y`): cluster, packed side labels (with [`STRADDLES`]),
    /// whether the next design has the same y (a tie), and the design's position in the R order
    /// (where its R deviation is).
    y_cluster: Vec<u32>,
    y_label: Vec<u8>,
    y_tie_next: Vec<bool>,
    y_xpos: Vec<u32>,
    /// The y positions of the designs in a y-tie group of more than one or marked
    /// [`STRADDLES`], in order: the y pass takes the designs between them in runs.
    y_breaks: Vec<u32>,
    /// The R-order positions of the R-tie group of each design marked [`STRADDLES`], in y order.
    y_straddler_group: Vec<std::ops::Range<usize>>,
    /// By R (`prep.by_x`): cluster, packed side labels and ties.
    x_cluster: Vec<u32>,
    x_label: Vec<u8>,
    x_tie_next: Vec<bool>,
    /// R positions where a tie group starts, in order.
    x_tie_starts: Vec<u32>,
    /// By bin, members by y (`prep.bin_members`): cluster and output.
    m_cluster: Vec<u32>,
    m_y: Vec<f64>,
    m_centred_square: Vec<f64>,
    /// Used designs in each cluster.
    cluster_size: Vec<u32>,
    /// Per cluster, how many of its designs are alone in their R-tie group (`x_singles`) and in
    /// their y-tie group (`y_singles`), per rank set: their groups' cubes come per cluster
    /// ([`single_cubes()`]).
    x_singles: Vec<[u32; SLOTS]>,
    y_singles: Vec<[u32; SLOTS]>,
    /// Designs in the largest R-tie group and the largest y-tie group.
    largest_tie: usize,
    /// Most designs the y pass adds between moves of its f64 sums into integers (tests lower
    /// it; 0 sends every group to [`Orders::spearman_by_reference`]).
    flush_cap: usize,
    /// Most draws of one cluster a resample may have for the passes' byte counts: 255, or lower
    /// in tests, to send groups to [`Orders::by_reference`].
    count_cap: u8,
    /// Positions per block of [`Deviations`] (a power of two, [`BLOCK_SHIFT`]; lower in tests)
    /// and the largest offset a group may store in it: 65535, or lower in tests, to send groups
    /// to [`Orders::by_reference`].
    block_shift: u32,
    offset_cap: u32,
    /// Groups of resamples sent to the reference forms by `offset_cap`, for tests.
    #[cfg(test)]
    offset_fallbacks: std::sync::atomic::AtomicUsize,
    /// Each optimum's sides for the reference forms, made on first use.
    sides: std::sync::OnceLock<[super::Sides; 2]>,
}

/// Buffers of one worker, reused across its groups of resamples.
struct Scratch {
    /// Draw count of each cluster in each lane's resample.
    draws_per_cluster: Vec<DrawRow>,
    /// Twice the deviation of each design's average rank of R over all designs from their mean
    /// rank, per lane, by R position.
    r_deviation: Deviations,
    /// Each bin's total multiplicity (from the R pass) and weighted output sum.
    bin_weight: Vec<Lanes<u32>>,
    bin_sum: Vec<Lanes<f64>>,
    /// Per-design counts of one lane and the reference's buffers, for
    /// [`Orders::spearman_by_reference`] and [`Orders::by_reference`] (made on first use).
    reference: Option<(Vec<u32>, super::Scratch)>,
}

/// The workers' buffers of one thread pool, shared by every bootstrap that runs on it (the
/// outputs' analyses run at once; [`super::ratio_analyses_clustered`]): one [`Scratch`] per
/// worker, taken by thread index, made on first use and fitted to each bootstrap's designs, so
/// that the pool holds one set however many outputs it analyses at once. A worker holds its
/// buffers only while it evaluates one group of resamples, which starts no other work, so it
/// never waits for its own.
pub(super) struct Workers {
    slots: Vec<Mutex<Option<Scratch>>>,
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

/// Label bit of a design whose R-tie group holds designs of more than one label: its tie group
/// within a side is not its whole group.
const STRADDLES: u8 = 1 << 4;

/// Rank sets: all designs (0), then below / in / above the median optimum's bin (1-3) and the
/// mean optimum's bin (4-6).
const SETS: usize = 7;

/// Rank sets and a sink ([`SINK`]): the y pass adds a design to two or three slots
/// ([`Orders::y_slots`]), the sink standing in for an optimum's own bin (which no statistic
/// uses), so that its step has no branch.
const SLOTS: usize = SETS + 1;
const SINK: usize = SETS;

/// 0, 1, 2 for a bin below, at or above `optimum`.
fn side_label(bin: usize, optimum: usize) -> u8 {
    u8::from(bin >= optimum) + u8::from(bin > optimum)
}

/// The three rank sets a design with packed label `label` belongs to.
fn sets_of(label: u8) -> [usize; 3] {
    [
        0,
        1 + usize::from(label & 3),
        4 + usize::from((label >> 2) & 3),
    ]
}

/// Where rank set `set` lies against its optimum's bin, as [`side_label`] gives it (0 below,
/// 1 the bin itself, 2 above); None for set 0, all designs.
fn side_of(set: usize) -> Option<u8> {
    (set > 0).then(|| ((set - 1) % 3) as u8)
}

/// A count, or twice a rank deviation (as two's complement), as f64 through i32, which SSE2
/// converts two at a time; exact, as both are below 2^31 in magnitude ([`Orders::new`]).
fn real(count: u32) -> f64 {
    f64::from(count as i32)
}

/// The heap bytes of the workers' buffers ([`Workers`]) on `threads` workers, for `designs`
/// designs in `clusters` clusters: each worker's [`Scratch`] (half a cache line of R deviations
/// per design and a line per block of them, a row of draw counts per cluster).
pub(super) fn workers_bytes(designs: usize, clusters: usize, threads: usize) -> usize {
    threads * (Deviations::bytes(designs) + clusters * std::mem::size_of::<DrawRow>())
}

/// The most heap bytes of draws one output's bootstrap holds on `threads` workers, for
/// `clusters` clusters and `bootstrap` resamples: two chunks (the one evaluated and the next,
/// drawn meanwhile; as [`Orders::replicates`] sizes them).
pub(super) fn draws_bytes(clusters: usize, bootstrap: usize, threads: usize) -> usize {
    let per_chunk = chunk_resamples(bootstrap, clusters, chunk_draws(threads, clusters));
    (2 * per_chunk).min(bootstrap) * clusters * std::mem::size_of::<u32>()
}

/// The draws a chunk of [`Orders::replicates`] may hold on `threads` workers: [`CHUNK_DRAWS`],
/// or two groups of lanes per worker where that is more (with one, a worker that also draws
/// the next chunk finishes its group late and the others wait).
fn chunk_draws(threads: usize, clusters: usize) -> usize {
    CHUNK_DRAWS.max(2 * threads * LANES * clusters)
}

/// Resamples per chunk of at most `chunk_draws` draws: at least one, whole lane groups where
/// it holds one, at most `bootstrap`.
fn chunk_resamples(bootstrap: usize, clusters: usize, chunk_draws: usize) -> usize {
    let per_chunk = (chunk_draws / clusters.max(1)).clamp(1, bootstrap.max(1));
    if per_chunk >= LANES {
        per_chunk / LANES * LANES
    } else {
        per_chunk
    }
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
        let x_tie_next = tie_next(&prep.by_x, &prep.x);
        // The R-tie group of each design (by R position), and whether it mixes labels.
        let mut x_group = vec![0..0; n];
        let mut straddles = vec![false; n];
        let mut p = 0;
        while p < n {
            let end = group_end(&x_tie_next, p);
            let first = label(prep.by_x[p]);
            let mixed = prep.by_x[p..end].iter().any(|&i| label(i) != first);
            for k in p..end {
                x_group[k] = p..end;
                straddles[k] = mixed;
            }
            p = end;
        }
        let y_tie_next = tie_next(&prep.by_y, &prep.y);
        // Designs alone in their tie group, per cluster and rank set; the largest group.
        let mut largest_tie = 1;
        let mut singles = |order: &[usize], tie_next: &[bool]| {
            let mut counts = vec![[0u32; SLOTS]; prep.clusters()];
            let mut p = 0;
            while p < n {
                let end = group_end(tie_next, p);
                largest_tie = largest_tie.max(end - p);
                if end == p + 1 {
                    for set in sets_of(label(order[p])) {
                        counts[cluster[order[p]] as usize][set] += 1;
                    }
                }
                p = end;
            }
            counts
        };
        let x_singles = singles(&prep.by_x, &x_tie_next);
        let y_singles = singles(&prep.by_y, &y_tie_next);
        let y_xpos: Vec<u32> = prep.by_y.iter().map(|&i| xpos[i]).collect();
        let y_straddler_group = y_xpos
            .iter()
            .filter(|&&p| straddles[p as usize])
            .map(|&p| x_group[p as usize].clone())
            .collect();
        Some(Orders {
            prep,
            optima,
            y_cluster: prep.by_y.iter().map(|&i| cluster[i]).collect(),
            y_label: y_xpos
                .iter()
                .map(|&p| {
                    label(prep.by_x[p as usize]) | STRADDLES * u8::from(straddles[p as usize])
                })
                .collect(),
            y_breaks: (0..n)
                .filter(|&q| {
                    let tied = y_tie_next[q] || (q > 0 && y_tie_next[q - 1]);
                    tied || straddles[y_xpos[q] as usize]
                })
                .map(|q| q as u32)
                .collect(),
            y_tie_next,
            y_xpos,
            y_straddler_group,
            x_cluster: prep.by_x.iter().map(|&i| cluster[i]).collect(),
            x_label: prep.by_x.iter().map(|&i| label(i)).collect(),
            x_tie_starts: (0..n)
                .filter(|&p| x_tie_next[p] && (p == 0 || !x_tie_next[p - 1]))
                .map(|p| p as u32)
                .collect(),
            x_tie_next,
            m_cluster: prep.bin_members.iter().map(|&i| cluster[i]).collect(),
            m_y: prep.bin_members.iter().map(|&i| prep.y[i]).collect(),
            m_centred_square: prep
                .bin_members
                .iter()
                .map(|&i| prep.centred_square[i])
                .collect(),
            cluster_size: (0..prep.clusters())
                .map(|c| (prep.cluster_start[c + 1] - prep.cluster_start[c]) as u32)
                .collect(),
            cluster,
            x_singles,
            y_singles,
            largest_tie,
            flush_cap: usize::MAX,
            count_cap: u8::MAX,
            block_shift: BLOCK_SHIFT,
            offset_cap: u32::from(u16::MAX),
            #[cfg(test)]
            offset_fallbacks: std::sync::atomic::AtomicUsize::new(0),
            sides: std::sync::OnceLock::new(),
        })
    }

    /// How many of [`y_sets`]' slots the y pass computes: 2 when both optima are one bin
    /// (as in every study of the README), else 3.
    fn y_slots(&self) -> usize {
        if self.optima[0] == self.optima[1] {
            2
        } else {
            3
        }
    }

    /// When both optima are one bin, the mean optimum's rank sets (4-6) hold the same designs
    /// as the median's (1-3), so their totals and sums are the same numbers, from the same
    /// operations: copied instead of computed again.
    fn share_sides<T: Copy>(&self, per_set: &mut [T; SETS]) {
        if self.optima[0] == self.optima[1] {
            per_set.copy_within(1..4, 4);
        }
    }

    /// The rank sets whose rho a replicate reports (all designs and the sides, not an optimum's
    /// own bin), less the mean optimum's when they are the median's ([`Orders::share_sides`]):
    /// the only sets whose tie cubes the passes need per cluster ([`single_cubes()`]).
    fn used_sets(&self) -> &'static [usize] {
        if self.optima[0] == self.optima[1] {
            &[0, 1, 3]
        } else {
            &[0, 1, 3, 4, 6]
        }
    }

    /// How many designs break the y pass' runs ([`Orders::spearman_sums`]).
    #[cfg(test)]
    pub(super) fn breaks(&self) -> usize {
        self.y_breaks.len()
    }

    /// How many designs' R-tie groups cross an edge of one of their sides.
    #[cfg(test)]
    pub(super) fn straddlers(&self) -> usize {
        self.y_straddler_group.len()
    }

    fn scratch(&self) -> Scratch {
        let bins = self.prep.bins();
        Scratch {
            draws_per_cluster: vec![DrawRow([0; LANES]); self.prep.clusters()],
            r_deviation: Deviations::new(self.prep.x.len(), self.block_shift),
            bin_weight: vec![[0; LANES]; bins],
            bin_sum: vec![[0.0; LANES]; bins],
            reference: None,
        }
    }

    /// Fits a worker's buffers, made for another bootstrap of the pool, to this one's designs,
    /// clusters and bins (an output's failed designs are not among its designs). Every pass
    /// writes its buffers whole before it reads them, so only their sizes matter; the
    /// reference forms' buffers, sized by the designs, are made again on first use.
    fn fit(&self, s: &mut Scratch) {
        let (n, bins, clusters) = (self.prep.x.len(), self.prep.bins(), self.prep.clusters());
        let table = &mut s.r_deviation;
        if table.len() == n
            && table.shift == self.block_shift
            && s.bin_weight.len() == bins
            && s.draws_per_cluster.len() == clusters
        {
            return;
        }
        table.resize(n, self.block_shift);
        s.draws_per_cluster.resize(clusters, DrawRow([0; LANES]));
        s.bin_weight.resize(bins, [0; LANES]);
        s.bin_sum.resize(bins, [0.0; LANES]);
        s.reference = None;
    }

    /// Lowers the y pass' flush interval to at most `cap` designs; 0 sends every group of
    /// resamples to the reference forms. For tests of those paths.
    #[cfg(test)]
    pub(super) fn with_flush_cap(mut self, cap: usize) -> Self {
        self.flush_cap = cap;
        self
    }

    /// Sends every group of resamples whose counts pass `cap` (of one cluster) to the reference
    /// forms. For tests of that path.
    #[cfg(test)]
    pub(super) fn with_count_cap(mut self, cap: u8) -> Self {
        self.count_cap = cap;
        self
    }

    /// Stores the R deviations in blocks of `1 << shift` positions and sends every group of
    /// resamples with an offset above `cap` in them to the reference forms. For tests of block
    /// edges and of that path.
    #[cfg(test)]
    pub(super) fn with_blocks(mut self, shift: u32, cap: u32) -> Self {
        self.block_shift = shift;
        self.offset_cap = cap;
        self
    }

    /// How many groups of resamples the offset cap sent to the reference forms so far.
    #[cfg(test)]
    pub(super) fn offset_fallbacks(&self) -> usize {
        self.offset_fallbacks
            .load(std::sync::atomic::Ordering::Relaxed)
    }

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

    /// As [`Orders::replicates`], holding at most `chunk_draws` draws (at least one resample's;
    /// whole lane groups where it holds one).
    pub(super) fn replicates_in_chunks(
        &self,
        bootstrap: usize,
        seed: u64,
        chunk_draws: usize,
        workers: &Workers,
    ) -> Vec<Replicate> {
        let clusters = self.prep.clusters();
        let per_chunk = chunk_resamples(bootstrap, clusters, chunk_draws);
        let draw = |rng: &mut StdRng, resamples: usize, buf: &mut Vec<u32>| {
            buf.clear();
            buf.extend((0..resamples * clusters).map(|_| rng.random_range(0..clusters) as u32));
        };
        let evaluate = |draws: &[u32]| -> Lanes<Replicate> {
            let slots = &workers.slots;
            let slot = rayon::current_thread_index().unwrap_or(0) % slots.len();
            let mut guard = slots[slot].lock().unwrap_or_else(|e| e.into_inner());
            let s = guard.get_or_insert_with(|| {
                #[cfg(test)]
                workers
                    .made
                    .fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                self.scratch()
            });
            self.fit(s);
            self.resample_group(draws, s)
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
        cc.fill(DrawRow([0; LANES]));
        // The most draws of one cluster (for the y pass' exactness bound), and whether a count
        // passed 255.
        let (mut most, mut overflowed) = (0, false);
        for (lane, draws) in draws.chunks(self.prep.clusters()).enumerate() {
            for (k, &c) in draws.iter().enumerate() {
                if let Some(&ahead) = draws.get(k + PREFETCH_AHEAD) {
                    prefetch(&cc[ahead as usize]);
                }
                let count = &mut cc[c as usize].0[lane];
                let (next, over) = count.overflowing_add(1);
                *count = next;
                overflowed |= over;
                most = most.max(next);
            }
        }
        if overflowed || most > self.count_cap {
            return self.by_reference(draws, &mut s.reference);
        }
        let most = u32::from(most);
        let cc = &*cc;
        let mut total = [0; LANES];
        draws_total(cc, &self.cluster_size, &mut total);
        // The R pass also gives the bins' totals (each bin is a run of R positions), which the
        // bins' pass needs first (the medians' positions).
        let (cubes, largest_offset) =
            self.r_deviations(cc, &total, &mut s.r_deviation, &mut s.bin_weight);
        if largest_offset.iter().any(|&o| o > self.offset_cap) {
            #[cfg(test)]
            self.offset_fallbacks
                .fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            return self.by_reference(draws, &mut s.reference);
        }
        let (win, explained) = self.bin_statistics(cc, &s.bin_weight, &mut s.bin_sum);
        let totals = self.set_totals(&s.bin_weight);
        let rho = match self.flush_interval(most, &total) {
            Some(interval) => self.spearman_sums(cc, &s.r_deviation, &totals, &cubes, interval),
            None => self.spearman_by_reference(cc, &mut s.reference),
        };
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
    /// them, and its correlation ratio, as [`super::weighted_correlation_ratio`] computes it, in
    /// one pass over the bins' members; `bin_weight` holds each bin's total multiplicity, and
    /// `bin_sum` is left holding its weighted output sum.
    #[allow(clippy::type_complexity)]
    fn bin_statistics(
        &self,
        cc: &[DrawRow],
        bin_weight: &[Lanes<u32>],
        bin_sum: &mut [Lanes<f64>],
    ) -> (Lanes<[Option<usize>; 2]>, Lanes<(f64, f64)>) {
        let mut best: Lanes<[Option<(usize, f64)>; 2]> = [[None; 2]; LANES];
        let mut squares = [0.0; LANES];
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
                &self.m_y[range.clone()],
                &self.m_centred_square[range],
                &lo,
                &total,
                &mut squares,
            );
            bin_sum[b] = sum;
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
        let win = best.map(|lane| lane.map(|b| b.map(|(bin, _)| bin)));
        let explained = std::array::from_fn(|l| {
            let bins = bin_weight.iter().zip(&*bin_sum);
            let bins = bins.map(|(w, s)| (real(w[l]), s[l]));
            correlation_ratio_from_bins(bins, squares[l], self.prep.y_centre)
        });
        (win, explained)
    }

    /// Total multiplicity of every rank set, per lane, from each bin's total (`bin_weight`): the
    /// sets are runs of bins.
    fn set_totals(&self, bin_weight: &[Lanes<u32>]) -> [Lanes<u32>; SETS] {
        let mut totals = [[0u32; LANES]; SETS];
        for (b, w) in bin_weight.iter().enumerate() {
            let label = side_label(b, self.optima[0]) | side_label(b, self.optima[1]) << 2;
            for set in sets_of(label) {
                add_counts(&mut totals[set], w);
            }
        }
        totals
    }

    /// The R pass: twice each design's deviation from the mean rank of R over all designs
    /// (total multiplicity `total`), per lane, by R position. A lane where the design is absent
    /// gets a deviation that no sum weighs (its weight there is 0). Returns, per rank set and
    /// lane, the sum of the cubes of the multiplicities of its R-tie groups (a group within a set
    /// being its designs in that set): the cubes of single designs' groups from the clusters
    /// ([`single_cubes()`]), the others' here, exact in f64 under [`Orders::flush_interval`]'s
    /// bound; and per lane the largest offset stored in `deviation` (the table is only right
    /// where it is at most 65535). Each bin's total multiplicity goes to `bin_weight`: bin b
    /// holds R positions `bin_start[b]..bin_start[b + 1]`, so its total is the difference of
    /// the draws before its two ends (an end can fall inside a tie group, which the bins split
    /// by input order).
    fn r_deviations(
        &self,
        cc: &[DrawRow],
        total: &Lanes<u32>,
        deviation: &mut Deviations,
        bin_weight: &mut [Lanes<u32>],
    ) -> ([Lanes<f64>; SLOTS], Lanes<u32>) {
        let mut cubes = [[0.0; LANES]; SLOTS];
        single_cubes(cc, &self.x_singles, self.used_sets(), &mut cubes);
        let n = deviation.len();
        let ends = &self.prep.bin_start;
        // The bins recorded so far and the draws before the last end; `bin_end` records the
        // bins that end at `position` and returns the next bin end.
        let (mut end_of, mut at_last_end) = (0, [0u32; LANES]);
        let mut bin_end = |position: usize, draws_before: &Lanes<u32>| {
            while end_of + 1 < ends.len() && ends[end_of + 1] == position {
                bin_weight[end_of] = std::array::from_fn(|l| draws_before[l] - at_last_end[l]);
                at_last_end = *draws_before;
                end_of += 1;
            }
            ends.get(end_of + 1).copied().unwrap_or(n)
        };
        let mut tie_starts = self.x_tie_starts.iter().map(|&p| p as usize).peekable();
        let mut before = [0u32; LANES];
        let mut largest_offset = [0u32; LANES];
        let mut p = 0;
        while p < n {
            let next_end = bin_end(p, &before);
            // Designs alone in their tie group (the common case) up to the next tie or bin end.
            let run_end = next_end.min(tie_starts.peek().copied().unwrap_or(n));
            if run_end > p {
                let clusters = &self.x_cluster[p..run_end];
                deviation_run(
                    cc,
                    clusters,
                    p,
                    &mut before,
                    total,
                    deviation,
                    &mut largest_offset,
                );
                p = run_end;
                continue;
            }
            tie_starts.next();
            let end = group_end(&self.x_tie_next, p);
            // The group's multiplicity within each set (set 0: all of it).
            let mut group = [[0u32; LANES]; SETS];
            for k in p..end {
                if k > p {
                    bin_end(k, &std::array::from_fn(|l| before[l] + group[0][l]));
                }
                let w = &cc[self.x_cluster[k] as usize];
                for set in sets_of(self.x_label[k]) {
                    add_draws(&mut group[set], w);
                }
            }
            // On a copy: the group moves `before` once, below.
            let mut dev = [0; LANES];
            deviation_and_count(&mut before.clone(), &group[0], total, &mut dev);
            store_group(&dev, p, end, deviation, &mut largest_offset);
            add_counts(&mut before, &group[0]);
            for (cube, g) in cubes.iter_mut().zip(&group) {
                add_cubes(cube, g);
            }
            p = end;
        }
        bin_end(n, &before);
        (cubes, largest_offset)
    }

    /// Twice the R deviation within rank set `set` (a side, total multiplicity `totals[set]`) of
    /// a design whose R-tie group (R positions `group`) crosses the side's edge, from its doubled
    /// deviation over all designs `all` (see the module's Layout): twice the side's draws before
    /// the group's part in the side, plus that part's draws, less the side's total.
    fn straddler_deviation(
        &self,
        set: usize,
        group: std::ops::Range<usize>,
        all: &Lanes<u32>,
        cc: &[DrawRow],
        totals: &[Lanes<u32>; SETS],
    ) -> Lanes<u32> {
        let (mut whole, mut in_set) = ([0u32; LANES], [0u32; LANES]);
        let mut starts_in_set = false;
        for k in group.clone() {
            let w = &cc[self.x_cluster[k] as usize];
            add_draws(&mut whole, w);
            if sets_of(self.x_label[k]).contains(&set) {
                add_draws(&mut in_set, w);
                starts_in_set |= k == group.start;
            }
        }
        // Draws before the group over all designs: `all` = 2 before + whole - total.
        let before = std::array::from_fn::<u32, LANES, _>(|l| {
            all[l].wrapping_sub(whole[l]).wrapping_add(totals[0][l]) / 2
        });
        // A side below an optimum starts at R position 0; one above it follows everything else.
        let above = side_of(set) == Some(2);
        std::array::from_fn(|l| {
            let before_side = if above {
                totals[0][l].wrapping_sub(totals[set][l])
            } else {
                0
            };
            let before_in_side = if starts_in_set {
                before[l].wrapping_sub(before_side)
            } else {
                0
            };
            (2 * before_in_side + in_set[l]).wrapping_sub(totals[set][l])
        })
    }

    /// The y pass: Spearman's rho in each rank set, per lane, from the same exact integer sums
    /// as [`super::weighted_spearman`] (so the same rho), given the R deviations over all
    /// designs, the sets' totals and their R-tie cubes (`cubes_x`, [`Orders::r_deviations`]).
    ///
    /// Per set S of total T, with doubled rank deviations dx and dy (integers):
    /// - Σ w dx² = (T³ - Σ G³) / 3 over S's R-tie groups G (multiplicities), since the doubled
    ///   deviations of T ranks square to (T³ - T) / 3 and a tie group of G removes (G³ - G) / 3;
    ///   Σ w dy² likewise over its y-tie groups, whose cubes this pass sums.
    /// - Σ w dx dy: within a side, dx is the deviation over all designs plus the side's
    ///   [`side_shift`] (a design whose R-tie group crosses the side's edge adds the difference
    ///   apart, [`Orders::straddler_deviation`]), and Σ w dy = 0 over S, so the shift drops out:
    ///   the sum is Σ w dx_all dy plus the crossing designs' corrections. Each design adds
    ///   w·dx_all (one product for all its sets) times its dy in each set ([`add_design()`]).
    ///
    /// Every design adds integers of at most 2^52 / `interval` to each set's sum
    /// ([`Orders::flush_interval`]), so f64 sums of up to `interval` designs are exact; they are
    /// moved into i128 sums every `interval` designs. A lane where the design
    /// is absent adds 0.
    fn spearman_sums(
        &self,
        cc: &[DrawRow],
        r_deviation: &Deviations,
        set_totals: &[Lanes<u32>; SETS],
        cubes_x: &[Lanes<f64>; SLOTS],
        interval: usize,
    ) -> [Lanes<f64>; SETS] {
        let n = r_deviation.len();
        let mut totals = [[0u32; LANES]; SLOTS];
        totals[..SETS].copy_from_slice(set_totals);
        let shift: [Lanes<u32>; SETS] = std::array::from_fn(|set| side_shift(set, set_totals));
        let mut cubes_y = [[0.0; LANES]; SLOTS];
        single_cubes(cc, &self.y_singles, self.used_sets(), &mut cubes_y);
        let mut sums = YSums {
            block: [[0.0f64; LANES]; SLOTS],
            exact: [[0i128; LANES]; SETS],
            room: interval,
            interval,
        };
        let mut before = [[0u32; LANES]; SLOTS];
        let slots = self.y_slots();
        let mut straddlers = self.y_straddler_group.iter();
        // Adds the design at y position k, drawn c times, to its slots; `group` holds its y-tie
        // group's multiplicity per slot when it has a tie (then `before` moves after the group).
        let mut add = |k: usize,
                       c: &Lanes<u8>,
                       before: &mut [Lanes<u32>; SLOTS],
                       group: Option<&[Lanes<u32>; SLOTS]>,
                       sums: &mut YSums| {
            sums.take(1);
            let sums = &mut sums.block;
            let label = self.y_label[k];
            let all = &r_deviation.get(self.y_xpos[k] as usize);
            let sets = &y_sets(label)[..slots];
            if label & STRADDLES != 0 {
                let rgroup = straddlers
                    .next()
                    .expect("Orders::new lists a group for every straddler");
                for &set in sets[1..].iter().filter(|&&set| set != SINK) {
                    let dx2 = self.straddler_deviation(set, rgroup.clone(), all, cc, set_totals);
                    for l in 0..LANES {
                        let delta = dx2[l].wrapping_sub(all[l]).wrapping_sub(shift[set][l]);
                        let g = group.map_or(u32::from(c[l]), |g| g[set][l]);
                        let dy2 = (2 * before[set][l] + g).wrapping_sub(totals[set][l]);
                        sums[set][l] += f64::from(c[l]) * real(delta) * real(dy2);
                    }
                }
            }
            match group {
                None => add_design(sums, before, sets, c, all, &totals),
                Some(group) => add_tied_design(sums, before, sets, c, all, &totals, group),
            }
        };
        let mut breaks = self.y_breaks.iter().map(|&q| q as usize).peekable();
        let mut q = 0;
        while q < n {
            // Designs alone in their y-tie group and not straddling (the common case), up to the
            // next that is not or the next flush.
            let run_end = breaks.peek().copied().unwrap_or(n).min(q + sums.room());
            if run_end > q {
                sums.take(run_end - q);
                add_run(
                    &mut sums.block,
                    &mut before,
                    &totals,
                    slots,
                    cc,
                    r_deviation,
                    &self.y_cluster[q..run_end],
                    &self.y_xpos[q..run_end],
                    &self.y_label[q..run_end],
                );
                q = run_end;
                continue;
            }
            let end = group_end(&self.y_tie_next, q);
            breaks.nth(end - q - 1);
            if end == q + 1 {
                // A straddler alone in its y-tie group.
                add(
                    q,
                    &cc[self.y_cluster[q] as usize],
                    &mut before,
                    None,
                    &mut sums,
                );
                q += 1;
                continue;
            }
            let group = self.y_group_totals(q..end, cc);
            for k in q..end {
                let c = &cc[self.y_cluster[k] as usize];
                add(k, c, &mut before, Some(&group), &mut sums);
            }
            for ((b, g), cube) in before.iter_mut().zip(&group).zip(&mut cubes_y) {
                add_counts(b, g);
                add_cubes(cube, g);
            }
            q = end;
        }
        let YSums {
            mut block,
            mut exact,
            ..
        } = sums;
        flush(&mut block, &mut exact);
        let mut rho = [[f64::NAN; LANES]; SETS];
        for &set in self.used_sets() {
            rho[set] = std::array::from_fn(|l| {
                let t = i128::from(totals[set][l]);
                let squares = |cubes: f64| (t * t * t - cubes as i128) / 3;
                let (sxx, syy) = (squares(cubes_x[set][l]), squares(cubes_y[set][l]));
                super::spearman_from_sums(exact[set][l], sxx, syy)
            });
        }
        self.share_sides(&mut rho);
        rho
    }

    /// How many designs the y pass may add to its f64 sums before it moves them into integers:
    /// every term is an integer of magnitude at most w T² per set and design (w the most draws of
    /// one cluster, `most`; T the largest total: |w dx| <= w T, |dy| <= T), 4 w T² where designs
    /// cross a side's edge (their correction is at most 3 w T²), and the tie cubes sum to at most
    /// (w L)² T (L the largest tie group), so below 2^52 (half of f64's exact range, so that the
    /// rounding of this bound cannot matter) every sum is exact. None where not even one design's
    /// terms are bounded so: T above 2^26 / sqrt(w) (1.9e7 designs for w = 12, the most a
    /// cluster is drawn in a resample of a million; about 1.4 million base rows of a D = 6
    /// second-order study; half that with edge-crossing designs). Those groups take the
    /// reference forms: exact, but one lane at a time.
    fn flush_interval(&self, most: u32, total: &Lanes<u32>) -> Option<usize> {
        let t = f64::from(total.iter().copied().max().unwrap_or(0));
        let w = f64::from(most);
        let exact = 2f64.powi(52);
        let per_term = if self.y_straddler_group.is_empty() {
            1.0
        } else {
            4.0
        };
        let term = (per_term * w * t * t).max(1.0);
        let cubes = (w * self.largest_tie as f64).powi(2) * t;
        let interval = (exact / term).floor().min(self.flush_cap as f64);
        (cubes <= exact && interval >= 1.0).then_some(interval as usize)
    }

    /// The reference forms' buffers in `reference` (made on first use) and both optima's sides
    /// (made once).
    fn reference_parts<'s>(
        &'s self,
        reference: &'s mut Option<(Vec<u32>, super::Scratch)>,
    ) -> (
        &'s mut Vec<u32>,
        &'s mut super::Scratch,
        &'s [super::Sides; 2],
    ) {
        let prep = self.prep;
        let (counts, scratch) =
            reference.get_or_insert_with(|| (vec![0; prep.x.len()], super::Scratch::new(prep)));
        let sides = self
            .sides
            .get_or_init(|| self.optima.map(|optimum| super::Sides::new(prep, optimum)));
        (counts, scratch, sides)
    }

    /// Every lane's statistics from the reference forms ([`super::replicate_by_reference`] on
    /// each lane's per-design counts, from its draws `draws`): the same numbers, for groups whose
    /// counts do not fit a byte (a cluster drawn more than 255 times, which takes more than 255
    /// clusters and then has a chance below 1e-500 per resample). Lanes without draws (padding)
    /// repeat the first.
    fn by_reference(
        &self,
        draws: &[u32],
        reference: &mut Option<(Vec<u32>, super::Scratch)>,
    ) -> Lanes<Replicate> {
        let prep = self.prep;
        let (counts, scratch, sides) = self.reference_parts(reference);
        let replicates: Vec<Replicate> = draws
            .chunks(prep.clusters())
            .map(|lane| {
                counts.fill(0);
                for &c in lane {
                    let c = c as usize;
                    for &i in
                        &prep.cluster_members[prep.cluster_start[c]..prep.cluster_start[c + 1]]
                    {
                        counts[i] += 1;
                    }
                }
                super::replicate_by_reference(prep, self.optima, sides, counts, scratch)
            })
            .collect();
        std::array::from_fn(|l| replicates.get(l).copied().unwrap_or(replicates[0]))
    }

    /// Spearman's rho of every lane and rank set from the reference forms
    /// ([`super::weighted_spearman`] on each lane's per-design counts): the same numbers, for
    /// groups of resamples beyond [`Orders::flush_interval`]'s bound. `reference` holds its
    /// buffers.
    fn spearman_by_reference(
        &self,
        cc: &[DrawRow],
        reference: &mut Option<(Vec<u32>, super::Scratch)>,
    ) -> [Lanes<f64>; SETS] {
        let prep = self.prep;
        let (counts, scratch, sides) = self.reference_parts(reference);
        let mut rho = [[f64::NAN; LANES]; SETS];
        for l in 0..LANES {
            for (count, &c) in counts.iter_mut().zip(&self.cluster) {
                *count = u32::from(cc[c as usize][l]);
            }
            rho[0][l] = super::weighted_spearman(prep, &prep.by_x, &prep.by_y, counts, scratch);
            for (k, side) in sides.iter().enumerate() {
                let [below, above] = side.trends(prep, counts, scratch);
                (rho[1 + 3 * k][l], rho[3 + 3 * k][l]) = (below, above);
            }
        }
        rho
    }

    /// Total multiplicity of each rank set, per lane, over the y positions `range`.
    fn y_group_totals(&self, range: std::ops::Range<usize>, cc: &[DrawRow]) -> [Lanes<u32>; SLOTS] {
        let mut group = [[0u32; LANES]; SLOTS];
        for k in range {
            let w = &cc[self.y_cluster[k] as usize];
            for set in sets_of(self.y_label[k]) {
                add_draws(&mut group[set], w);
            }
        }
        group
    }
}

/// The slots of a design with packed label `label` in the y pass: all designs and the median
/// optimum's side, then the mean optimum's unless both optima are one bin (the mean's sets are
/// then the median's, [`Orders::share_sides`], and only the first two slots are used:
/// [`Orders::y_slots`]); an optimum's own bin (which no statistic uses) is the sink.
fn y_sets(label: u8) -> [usize; 3] {
    let [all, median, mean] = sets_of(label);
    let side = |set: usize| if side_of(set) == Some(1) { SINK } else { set };
    [all, side(median), side(mean)]
}

/// The y pass' cross sums: f64 sums of at most `interval` designs' terms (exact integers,
/// [`Orders::flush_interval`]), moved into the i128 sums `exact` before they would hold more.
struct YSums {
    block: [Lanes<f64>; SLOTS],
    exact: [Lanes<i128>; SETS],
    /// Designs the block may still take.
    room: usize,
    interval: usize,
}

impl YSums {
    /// How many designs the block can take, after moving it into `exact` if it is full.
    fn room(&mut self) -> usize {
        if self.room == 0 {
            flush(&mut self.block, &mut self.exact);
            self.room = self.interval;
        }
        self.room
    }

    /// Makes room for `designs` designs' terms (at most [`YSums::room`]).
    fn take(&mut self, designs: usize) {
        let room = self.room();
        assert!(
            designs <= room,
            "{designs} designs in a block with room for {room}"
        );
        self.room = room - designs;
    }
}

/// What a design's doubled R deviation over all designs gains within rank set `set`, per lane,
/// unless its R-tie group crosses the set's edge: 0 for all designs; for the side below an
/// optimum (R positions from 0), its rank is the same and the mean rank (total + 1) / 2 is lower,
/// so total - side total; for the side above (after the other designs, before_side of them), the
/// rank is before_side lower and the mean rank (before_side + side total) / 2 lower, so
/// total - side total - 2 before_side = side total - total.
fn side_shift(set: usize, totals: &[Lanes<u32>; SETS]) -> Lanes<u32> {
    std::array::from_fn(|l| match side_of(set) {
        Some(0) => totals[0][l].wrapping_sub(totals[set][l]),
        Some(2) => totals[set][l].wrapping_sub(totals[0][l]),
        _ => 0,
    })
}

// Lane kernels: one step of a pass for all lanes. They stay out of line: inlined into a pass,
// whose steps update several data-dependent rows of one table per design, LLVM leaves them
// scalar; alone, each is a few vector instructions per two (SSE2), four (AVX2) or eight
// (AVX-512) lanes.

/// The vector unit the lane kernels run on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum VectorUnit {
    /// The target's baseline (SSE2 on x86-64).
    Baseline,
    Avx2,
    Avx512,
}

impl VectorUnit {
    /// The widest unit this CPU has (std's runtime detection, cached after the first call).
    fn detected() -> VectorUnit {
        #[cfg(target_arch = "x86_64")]
        {
            if std::is_x86_feature_detected!("avx512f") {
                return VectorUnit::Avx512;
            }
            if std::is_x86_feature_detected!("avx2") {
                return VectorUnit::Avx2;
            }
        }
        VectorUnit::Baseline
    }

    /// The unit the kernels run on now: the detected one, or in tests one the test forces
    /// (among the detected one and narrower ones).
    #[inline(always)]
    fn current() -> VectorUnit {
        #[cfg(test)]
        if let Some(unit) = tests::FORCED_UNIT.with(|u| u.get()) {
            return unit;
        }
        VectorUnit::detected()
    }
}

/// Defines the lane kernel `$name` from one body, compiled three times, in the module of the
/// same name: `base` for the target's baseline vector unit and, on x86-64, `avx2` and `avx512`
/// for AVX2 and AVX-512F; `$name` runs the build of [`VectorUnit::current`], as
/// `kinematics::unit_tangents` picks its AVX2 build. The operations and their order are the
/// same, and Rust never contracts a * b + c into an FMA, so the results are the same bits
/// (`tests::wide_kernels_are_the_baseline_kernels_bit_for_bit`).
macro_rules! lane_kernel {
    ($(#[$doc:meta])* fn $name:ident($($arg:ident: $ty:ty),* $(,)?) $(-> $ret:ty)? $body:block) => {
        $(#[$doc])*
        #[inline(always)]
        fn $name($($arg: $ty),*) $(-> $ret)? {
            #[cfg(target_arch = "x86_64")]
            match VectorUnit::current() {
                // SAFETY: the CPU has AVX-512F (VectorUnit::current never names a unit it lacks).
                VectorUnit::Avx512 => return unsafe { $name::avx512($($arg),*) },
                // SAFETY: likewise, AVX2.
                VectorUnit::Avx2 => return unsafe { $name::avx2($($arg),*) },
                VectorUnit::Baseline => {}
            }
            $name::base($($arg),*)
        }

        mod $name {
            #[allow(unused_imports)]
            use super::*;

            #[inline(never)]
            pub(super) fn base($($arg: $ty),*) $(-> $ret)? $body

            #[cfg(target_arch = "x86_64")]
            #[target_feature(enable = "avx2")]
            #[inline(never)]
            pub(super) fn avx2($($arg: $ty),*) $(-> $ret)? $body

            #[cfg(target_arch = "x86_64")]
            #[target_feature(enable = "avx512f")]
            #[inline(never)]
            pub(super) fn avx512($($arg: $ty),*) $(-> $ret)? $body
        }
    };
}

lane_kernel! {
    /// Twice the deviation from the mean rank, `deviation` = 2 `before` + `group` - `total`
    /// (two's complement), of a design whose tie group has total `group` after `before` draws of
    /// a set of total `total`; then `before` += `group`.
    fn deviation_and_count(
        before: &mut Lanes<u32>,
        group: &Lanes<u32>,
        total: &Lanes<u32>,
        deviation: &mut Lanes<u32>,
    ) {
        let b = *before;
        for l in 0..LANES {
            deviation[l] = (2 * b[l] + group[l]).wrapping_sub(total[l]);
            before[l] = b[l] + group[l];
        }
    }
}

lane_kernel! {
    /// [`deviation_and_count()`] for a run of designs, in R order from position `start`, each
    /// alone in its tie group: their clusters `clusters` (draw counts `cc`), deviations into
    /// `deviation` ([`Deviations::store`], the largest offsets into `most`); `before` moves past
    /// the run, held in registers within it.
    fn deviation_run(
        cc: &[DrawRow],
        clusters: &[u32],
        start: usize,
        before: &mut Lanes<u32>,
        total: &Lanes<u32>,
        deviation: &mut Deviations,
        most: &mut Lanes<u32>,
    ) {
        let (mut b, mut largest) = (*before, *most);
        let mut block_first = deviation.base[start >> deviation.shift].0;
        for (k, &c) in clusters.iter().enumerate() {
            if let Some(&ahead) = clusters.get(k + PREFETCH_AHEAD) {
                prefetch(&cc[ahead as usize]);
            }
            let w = &cc[c as usize];
            let dev: Lanes<u32> = std::array::from_fn(|l| {
                let w = u32::from(w[l]);
                let d = (2 * b[l] + w).wrapping_sub(total[l]);
                b[l] += w;
                d
            });
            deviation.store(start + k, &dev, &mut block_first, &mut largest);
        }
        (*before, *most) = (b, largest);
    }
}

lane_kernel! {
    /// Stores the deviation `dev` of an R-tie group (the same for each of its designs) at R
    /// positions `start..end` ([`Deviations::store`], the largest offsets into `most`).
    fn store_group(
        dev: &Lanes<u32>,
        start: usize,
        end: usize,
        deviation: &mut Deviations,
        most: &mut Lanes<u32>,
    ) {
        let mut block_first = deviation.base[start >> deviation.shift].0;
        for p in start..end {
            deviation.store(p, dev, &mut block_first, most);
        }
    }
}

lane_kernel! {
    /// One bin's members by y (clusters, outputs and squared deviations from the centre): per
    /// lane, the draws seen and the weighted sum of y, and the number of members after which at
    /// most `lo` draws are seen (at most `lo` + 1 and not all of `total`); see
    /// [`Orders::bin_statistics`]. Adds the weighted squared deviations to `squares`.
    fn bin_members(
        cc: &[DrawRow],
        clusters: &[u32],
        ys: &[f64],
        centred_squares: &[f64],
        lo: &Lanes<i32>,
        total: &Lanes<i32>,
        squares: &mut Lanes<f64>,
    ) -> (Lanes<i32>, Lanes<f64>, Lanes<i32>, Lanes<i32>) {
        let (mut before_lo, mut before_hi) = ([0i32; LANES], [0i32; LANES]);
        let mut seen = [0i32; LANES];
        let mut sum = [0.0f64; LANES];
        for (k, ((&c, &y), &d2)) in clusters.iter().zip(ys).zip(centred_squares).enumerate() {
            if let Some(&ahead) = clusters.get(k + PREFETCH_AHEAD) {
                prefetch(&cc[ahead as usize]);
            }
            let c = &cc[c as usize];
            for l in 0..LANES {
                seen[l] += i32::from(c[l]);
                sum[l] += f64::from(c[l]) * y;
                squares[l] += f64::from(c[l]) * d2;
                before_lo[l] += i32::from(seen[l] <= lo[l]);
                before_hi[l] += i32::from(!(lo[l] + 1 < seen[l] || seen[l] == total[l]));
            }
        }
        (seen, sum, before_lo, before_hi)
    }
}

/// How many designs ahead a pass asks for the cache lines it will read at random places.
const PREFETCH_AHEAD: usize = 16;

/// Asks the cache for the lines of `row` before they are read: the passes read each design's
/// cluster counts, and the y pass its R deviation, at random places of tables that can be larger
/// than the L2 cache, and without the hint every design waits for its lines in turn (x86-64 only;
/// elsewhere nothing). Rows ([`LaneRow`], [`OffsetRow`], [`DrawRow`]) are aligned so that none
/// straddles a cache line it does not fill, so one hint per 64 bytes covers one.
#[inline(always)]
fn prefetch<T>(row: &T) {
    const {
        let (size, align) = (std::mem::size_of::<T>(), std::mem::align_of::<T>());
        assert!(align >= 64 || (size <= align && 64 % align == 0));
    }
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
        let p = (row as *const T).cast::<i8>();
        for offset in (0..std::mem::size_of::<T>()).step_by(64) {
            // SAFETY: a prefetch only hints the cache; it reads nothing and cannot fault. The
            // address lies within `row`.
            unsafe { _mm_prefetch::<_MM_HINT_T0>(p.wrapping_add(offset)) };
        }
    }
}

lane_kernel! {
    /// Each lane's total multiplicity, `total` += Σ over clusters of draws · used designs.
    fn draws_total(
        cc: &[DrawRow],
        cluster_size: &[u32],
        total: &mut Lanes<u32>,
    ) {
        for (w, &size) in cc.iter().zip(cluster_size) {
            for l in 0..LANES {
                total[l] += u32::from(w[l]) * size;
            }
        }
    }
}

lane_kernel! {
    /// `to` += `counts`.
    fn add_counts(to: &mut Lanes<u32>, counts: &Lanes<u32>) {
        for l in 0..LANES {
            to[l] += counts[l];
        }
    }
}

lane_kernel! {
    /// `to` += `draws` (one cluster's draw counts).
    fn add_draws(to: &mut Lanes<u32>, draws: &Lanes<u8>) {
        for l in 0..LANES {
            to[l] += u32::from(draws[l]);
        }
    }
}

lane_kernel! {
    /// Adds weight·dx·dy to the sums of the slots `sets` of a design drawn `weight` times and
    /// alone in its y-tie group, dx being twice its R deviation over all designs `dx2` and dy
    /// twice its y deviation in each set, 2 before + weight - total; then each set's `before`
    /// += weight. Every product is an exact integer ([`Orders::flush_interval`]), so the sums are
    /// the same whatever the vector unit.
    fn add_design(
        sums: &mut [Lanes<f64>; SLOTS],
        before: &mut [Lanes<u32>; SLOTS],
        sets: &[usize],
        weight: &Lanes<u8>,
        dx2: &Lanes<u32>,
        totals: &[Lanes<u32>; SLOTS],
    ) {
        let wx: Lanes<f64> = std::array::from_fn(|l| f64::from(weight[l]) * real(dx2[l]));
        for &set in sets {
            add_to_set(&mut sums[set], &mut before[set], &totals[set], weight, &wx);
        }
    }
}

/// One design's step in one rank set, in every lane: its dy (twice its average rank's deviation
/// in the set: 2 `before` + `weight` - `total`) times `wx` (its weight times its dx) added to
/// `sum`, then `before` += `weight`. Inlined into each build of the kernels that call it.
#[inline(always)]
fn add_to_set(
    sum: &mut Lanes<f64>,
    before: &mut Lanes<u32>,
    total: &Lanes<u32>,
    weight: &Lanes<u8>,
    wx: &Lanes<f64>,
) {
    // Wrapping: the sink's `before` (never read) can pass 2^31; the sets' stay below it.
    for l in 0..LANES {
        let w = u32::from(weight[l]);
        let dy2 = before[l]
            .wrapping_mul(2)
            .wrapping_add(w)
            .wrapping_sub(total[l]);
        before[l] = before[l].wrapping_add(w);
        sum[l] += wx[l] * real(dy2);
    }
}

lane_kernel! {
    /// [`add_design()`] for a run of designs in y order, each alone in its y-tie group and none
    /// marked [`STRADDLES`]: their clusters (draw counts `cc`), R positions (R deviations
    /// `r_deviation`, [`Deviations::get`]) and labels; `slots` of each design's [`y_sets`]. The
    /// all-designs set, which every design adds to, is held in registers within the run.
    fn add_run(
        sums: &mut [Lanes<f64>; SLOTS],
        before: &mut [Lanes<u32>; SLOTS],
        totals: &[Lanes<u32>; SLOTS],
        slots: usize,
        cc: &[DrawRow],
        r_deviation: &Deviations,
        clusters: &[u32],
        xpos: &[u32],
        labels: &[u8],
    ) {
        let (mut sum_all, mut before_all, total_all) = (sums[0], before[0], totals[0]);
        for (k, ((&c, &x), &label)) in clusters.iter().zip(xpos).zip(labels).enumerate() {
            if let (Some(&c_ahead), Some(&x_ahead)) =
                (clusters.get(k + PREFETCH_AHEAD), xpos.get(k + PREFETCH_AHEAD))
            {
                prefetch(&r_deviation.offset[x_ahead as usize]);
                prefetch(&r_deviation.base[x_ahead as usize >> r_deviation.shift]);
                prefetch(&cc[c_ahead as usize]);
            }
            let (weight, dx2) = (&cc[c as usize], &r_deviation.get(x as usize));
            let wx: Lanes<f64> = std::array::from_fn(|l| f64::from(weight[l]) * real(dx2[l]));
            add_to_set(&mut sum_all, &mut before_all, &total_all, weight, &wx);
            for &set in &y_sets(label)[1..slots] {
                add_to_set(&mut sums[set], &mut before[set], &totals[set], weight, &wx);
            }
        }
        (sums[0], before[0]) = (sum_all, before_all);
    }
}

lane_kernel! {
    /// As [`add_design()`] for a design of a y-tie group whose multiplicity in each slot is `group`
    /// (its dy is then 2 before + group - total); `before` moves after the group, not here.
    fn add_tied_design(
        sums: &mut [Lanes<f64>; SLOTS],
        before: &[Lanes<u32>; SLOTS],
        sets: &[usize],
        weight: &Lanes<u8>,
        dx2: &Lanes<u32>,
        totals: &[Lanes<u32>; SLOTS],
        group: &[Lanes<u32>; SLOTS],
    ) {
        let wx: Lanes<f64> = std::array::from_fn(|l| f64::from(weight[l]) * real(dx2[l]));
        for &set in sets {
            let (b, g, t, s) = (&before[set], &group[set], &totals[set], &mut sums[set]);
            for l in 0..LANES {
                let dy2 = b[l].wrapping_mul(2).wrapping_add(g[l]).wrapping_sub(t[l]);
                s[l] += wx[l] * real(dy2);
            }
        }
    }
}

lane_kernel! {
    /// `cubes` += `group`³, in f64 (exact under [`Orders::flush_interval`]'s bound).
    fn add_cubes(cubes: &mut Lanes<f64>, group: &Lanes<u32>) {
        for l in 0..LANES {
            let g = real(group[l]);
            cubes[l] += g * g * g;
        }
    }
}

lane_kernel! {
    /// Adds to the `cubes` of each rank set in `sets` the cubes of the multiplicities of the
    /// designs alone in their tie group, from each cluster's draws `cc` and its count of such
    /// designs per set (`singles`): Σ over clusters of draws³ · count.
    fn single_cubes(
        cc: &[DrawRow],
        singles: &[[u32; SLOTS]],
        sets: &[usize],
        cubes: &mut [Lanes<f64>; SLOTS],
    ) {
        for (w, n) in cc.iter().zip(singles) {
            let w3: Lanes<f64> = std::array::from_fn(|l| {
                let w = f64::from(w[l]);
                w * w * w
            });
            for &set in sets {
                let n = f64::from(n[set]);
                for l in 0..LANES {
                    cubes[set][l] += w3[l] * n;
                }
            }
        }
    }
}

/// Moves the y pass' f64 sums (exact integers) into the i128 sums and zeroes them; the sink's
/// are dropped. Through i64, which holds them exactly (they stay below 2^52,
/// [`Orders::flush_interval`]) and converts in one instruction, where f64 to i128 is a call.
fn flush(sums: &mut [Lanes<f64>; SLOTS], exact: &mut [Lanes<i128>; SETS]) {
    for (sum, exact) in sums.iter_mut().zip(exact) {
        for (s, e) in sum.iter_mut().zip(exact) {
            *e += i128::from(*s as i64);
            *s = 0.0;
        }
    }
    sums[SINK] = [0.0; LANES];
}

/// End of the tie group that starts at `start` (`tie_next[k]`: position k + 1 ties with k).
fn group_end(tie_next: &[bool], start: usize) -> usize {
    let mut end = start + 1;
    while tie_next[end - 1] {
        end += 1;
    }
    end
}

#[cfg(test)]
mod tests {
    use std::cell::Cell;

    use super::*;

    thread_local! {
        /// The vector unit [`VectorUnit::current`] names in this test thread, when set; only
        /// ever one the CPU has (the test below checks before it sets one).
        pub(super) static FORCED_UNIT: Cell<Option<VectorUnit>> = const { Cell::new(None) };
    }

    /// Every lane kernel, through its dispatch, on seeded random inputs (counts up to 5,
    /// deviations of either sign, outputs spread over six decades): the bits of every result.
    fn kernel_results() -> Vec<u64> {
        let mut out = Vec::new();
        let mut rng = StdRng::seed_from_u64(3);
        let lanes_u32 = |rng: &mut StdRng, hi: u32| -> Lanes<u32> {
            std::array::from_fn(|_| rng.random_range(0..hi))
        };
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        let ints = |v: &[u32]| v.iter().map(|&x| u64::from(x)).collect::<Vec<_>>();
        let slots_u32 = |rng: &mut StdRng, hi: u32| -> [Lanes<u32>; SLOTS] {
            std::array::from_fn(|_| lanes_u32(rng, hi))
        };
        let lanes_u8 = |rng: &mut StdRng, hi: u8| -> Lanes<u8> {
            std::array::from_fn(|_| rng.random_range(0..hi))
        };
        for _ in 0..200 {
            let (before, group) = (lanes_u32(&mut rng, 1000), lanes_u32(&mut rng, 6));
            let (total, weight) = (lanes_u32(&mut rng, 3000), lanes_u8(&mut rng, 6));
            let dx2 = lanes_u32(&mut rng, u32::MAX).map(|d| (d as i32 / 2000) as u32);
            let sets = [0, rng.random_range(1..SLOTS), rng.random_range(1..SLOTS)];
            let (mut befores, totals) = (slots_u32(&mut rng, 1000), slots_u32(&mut rng, 3000));
            let groups = slots_u32(&mut rng, 6);
            let mut sums = [[0.5f64; LANES]; SLOTS];
            add_design(&mut sums, &mut befores, &sets, &weight, &dx2, &totals);
            out.extend(bits(sums.as_flattened()));
            out.extend(ints(befores.as_flattened()));
            add_tied_design(&mut sums, &befores, &sets, &weight, &dx2, &totals, &groups);
            out.extend(bits(sums.as_flattened()));
            let mut cubes = [0.5f64; LANES];
            add_cubes(&mut cubes, &group);
            out.extend(bits(&cubes));

            let (mut before, mut deviation) = (before, [0; LANES]);
            deviation_and_count(&mut before, &group, &total, &mut deviation);
            out.extend(ints(&before));
            out.extend(ints(&deviation));
            add_counts(&mut before, &group);
            out.extend(ints(&before));
            add_draws(&mut before, &weight);
            out.extend(ints(&before));
        }
        // bin_members, single_cubes and draws_total over 300 designs in 40 clusters and 6 bins.
        let n = 300;
        let r: Vec<f64> = (0..n)
            .map(|_| 10f64.powf(rng.random_range(4.0..9.0)))
            .collect();
        let y: Vec<f64> = (0..n)
            .map(|_| 10f64.powf(rng.random_range(-3.0..3.0)))
            .collect();
        let labels: Vec<usize> = (0..n).map(|i| i % 40).collect();
        let used: Vec<usize> = (0..n).collect();
        let prep = super::super::prepare(&r, &y, &used, Some(&labels), 6);
        let orders = Orders::new(&prep, [2, 4]).expect("small");
        for _ in 0..20 {
            let cc: Vec<DrawRow> = (0..prep.clusters())
                .map(|_| DrawRow(lanes_u8(&mut rng, 4)))
                .collect();
            let mut cubes = [[0.25; LANES]; SLOTS];
            single_cubes(&cc, &orders.x_singles, &[0, 2, 3, 6], &mut cubes);
            out.extend(bits(cubes.as_flattened()));
            let (members, ys) = (&orders.m_cluster[..], &orders.m_y[..]);
            let total: Lanes<i32> =
                std::array::from_fn(|l| members.iter().map(|&c| cc[c as usize][l] as i32).sum());
            let lo = total.map(|t| t / 2);
            let d2 = &orders.m_centred_square[..];
            let mut squares = [0.125; LANES];
            let (seen, sum, before_lo, before_hi) =
                bin_members(&cc, members, ys, d2, &lo, &total, &mut squares);
            for counts in [seen, before_lo, before_hi] {
                out.extend(counts.map(|c| c as u64));
            }
            out.extend(bits(&sum));
            out.extend(bits(&squares));
            let mut total = [3; LANES];
            draws_total(&cc, &orders.cluster_size, &mut total);
            out.extend(ints(&total));
            let clusters: Vec<u32> = (0..n as u32).map(|i| i % 40).collect();
            // Blocks of 8 positions: runs and a tie group that start and end inside blocks.
            let mut deviation = Deviations::new(n, 3);
            let (mut before, mut most) = (lanes_u32(&mut rng, 1000), [0; LANES]);
            let (a, b) = (37, 45);
            deviation_run(
                &cc,
                &clusters[..a],
                0,
                &mut before,
                &total,
                &mut deviation,
                &mut most,
            );
            let group = lanes_u32(&mut rng, 1000);
            store_group(&group, a, b, &mut deviation, &mut most);
            deviation_run(
                &cc,
                &clusters[b..],
                b,
                &mut before,
                &total,
                &mut deviation,
                &mut most,
            );
            out.extend(ints(&before));
            out.extend(ints(&most));
            (0..n).for_each(|p| out.extend(ints(&deviation.get(p))));
            // The y pass' runs: random R positions and labels (never STRADDLES), 2 and 3 slots.
            let xpos: Vec<u32> = (0..n).map(|_| rng.random_range(0..n as u32)).collect();
            let labels: Vec<u8> = (0..n)
                .map(|_| rng.random_range(0..3) | rng.random_range(0..3) << 2)
                .collect();
            for slots in [2, 3] {
                let mut sums = [[0.5f64; LANES]; SLOTS];
                let mut befores = slots_u32(&mut rng, 1000);
                let totals = slots_u32(&mut rng, 3000);
                add_run(
                    &mut sums,
                    &mut befores,
                    &totals,
                    slots,
                    &cc,
                    &deviation,
                    &clusters,
                    &xpos,
                    &labels,
                );
                out.extend(bits(sums.as_flattened()));
                out.extend(ints(befores.as_flattened()));
            }
        }
        out
    }

    /// Truth: the deviations themselves. Non-decreasing doubled deviations (from negative to
    /// positive, as the R pass makes them) stored in blocks of 8 positions read back exactly;
    /// the largest offset reported per lane is the largest rise within a block, so it passes
    /// 65535 in the lane with a rise of 70 000 inside a block, and not in the lane with that rise
    /// from one block to the next (whose offsets start again from its new first deviation).
    #[test]
    fn deviations_read_back_and_report_offsets_beyond_16_bits() {
        let n = 100;
        let mut rng = StdRng::seed_from_u64(5);
        let mut deviation: Lanes<u32> = std::array::from_fn(|_| 0u32.wrapping_sub(20_000));
        let mut want = Vec::new();
        let mut rise = [0u32; LANES];
        for p in 0..n {
            for (l, d) in deviation.iter_mut().enumerate() {
                let step = match (l, p) {
                    (3, 43) | (5, 48) => 70_000,
                    _ => rng.random_range(0..600),
                };
                *d = d.wrapping_add(step);
                if p % 8 != 0 {
                    rise[l] += step;
                } else {
                    rise[l] = 0;
                }
            }
            want.push((deviation, rise));
        }
        let mut table = Deviations::new(n, 3);
        let (mut first, mut most) = ([0; LANES], [0; LANES]);
        for (p, (d, _)) in want.iter().enumerate() {
            table.store(p, d, &mut first, &mut most);
        }
        // Every deviation but lane 3's after its rise, in that block (stored truncated).
        for (p, (d, _)) in want.iter().enumerate() {
            let got = table.get(p);
            for l in (0..LANES).filter(|&l| l != 3 || !(43..48).contains(&p)) {
                assert_eq!(got[l], d[l], "position {p}, lane {l}");
            }
        }
        let largest: Lanes<u32> =
            std::array::from_fn(|l| want.iter().map(|(_, r)| r[l]).max().unwrap());
        assert_eq!(most, largest);
        assert!(most[3] > 65_535 && most[5] <= 65_535, "{most:?}");
        assert!(most.iter().filter(|&&m| m > 65_535).count() == 1);
    }

    /// Truth: the baseline build of each lane kernel. The AVX2 and AVX-512 builds run the same
    /// operations in the same order, so every result must be the same bits
    /// ([`kernel_results`], each build forced in turn where the CPU has it).
    #[test]
    fn wide_kernels_are_the_baseline_kernels_bit_for_bit() {
        let mut wider = Vec::new();
        #[cfg(target_arch = "x86_64")]
        {
            if std::is_x86_feature_detected!("avx2") {
                wider.push(VectorUnit::Avx2);
            }
            if std::is_x86_feature_detected!("avx512f") {
                wider.push(VectorUnit::Avx512);
            }
        }
        let run = |unit: VectorUnit| {
            FORCED_UNIT.with(|u| u.set(Some(unit)));
            let results = kernel_results();
            FORCED_UNIT.with(|u| u.set(None));
            results
        };
        let want = run(VectorUnit::Baseline);
        assert!(
            want.len() > 10_000,
            "every kernel ran ({} results)",
            want.len()
        );
        if wider.is_empty() {
            eprintln!("only the baseline kernels exist on this CPU: nothing to compare");
        }
        for unit in wider {
            assert_eq!(run(unit), want, "{unit:?} against the baseline");
        }
    }
}
