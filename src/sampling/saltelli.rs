//! Saltelli's design: matrices A and B from one 2D-dimensional sequence, and the cross matrices
//! AB_i (A with column i from B) and BA_i (B with column i from A).

use super::sobol_seq::{to_unit, SobolPoints};
use super::{monte_carlo, FactorSpace, SamplingError};

/// Source of the base matrix `[A | B]`.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SamplerKind {
    /// Sobol sequence of dimension 2D (Joe-Kuo D6), optionally scrambled.
    Sobol,
    /// Independent uniforms (seeded `StdRng`), same matrix layout.
    MonteCarlo,
}

/// Options of [`saltelli`].
#[derive(Clone, Debug, serde::Serialize)]
pub struct SaltelliOptions {
    /// `N`, the number of base rows; at least 2, a power of two for Sobol.
    pub base_samples: usize,
    /// Also build the `BA_i` rows, needed for second-order indices.
    pub second_order: bool,
    pub sampler: SamplerKind,
    /// Sobol only: random linear matrix scramble plus digital shift, seeded by `seed`.
    pub scramble: bool,
    /// Sobol only: start the sequence at its second point, skipping the first (all zeros when
    /// unscrambled), as SALib's `skip_values = 1`. Default true; with `scramble` use false (the
    /// scrambled first point is not at the origin, and skipping it costs balance; a warning says so).
    pub skip_first: bool,
    /// Seed of the scramble (Sobol) or of the uniforms (Monte Carlo).
    pub seed: u64,
}

impl Default for SaltelliOptions {
    /// N = 1024, second order, unscrambled Sobol skipping the first point, seed 0.
    fn default() -> Self {
        SaltelliOptions {
            base_samples: 1024,
            second_order: true,
            sampler: SamplerKind::Sobol,
            scramble: false,
            skip_first: true,
            seed: 0,
        }
    }
}

/// Shape of a Saltelli design; everything the estimators need to split the outputs.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Layout {
    /// `N`, base rows.
    pub base_samples: usize,
    /// `D`, factors.
    pub dim: usize,
    pub second_order: bool,
}

/// One of the matrices of the design.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Block {
    A,
    B,
    /// A with column `i` taken from B.
    AB(usize),
    /// B with column `i` taken from A (second order only).
    BA(usize),
}

impl Layout {
    /// Model evaluations: `N (D + 2)`, or `N (2D + 2)` with second order.
    pub fn evaluations(&self) -> usize {
        self.base_samples * self.rows_per_base()
    }

    /// Rows per base sample: `D + 2`, or `2D + 2` with second order.
    pub fn rows_per_base(&self) -> usize {
        if self.second_order {
            2 * self.dim + 2
        } else {
            self.dim + 2
        }
    }

    /// Position of the row `block` of base row `n` within a base sample's rows in canonical
    /// order: A, AB_1..AB_D, [BA_1..BA_D], B.
    pub fn offset(&self, block: Block) -> usize {
        match block {
            Block::A => 0,
            Block::AB(i) => 1 + i,
            Block::BA(i) => 1 + self.dim + i,
            Block::B => self.rows_per_base() - 1,
        }
    }

    /// Blocks of one base sample in canonical order.
    pub fn blocks(&self) -> Vec<Block> {
        let mut b = vec![Block::A];
        b.extend((0..self.dim).map(Block::AB));
        if self.second_order {
            b.extend((0..self.dim).map(Block::BA));
        }
        b.push(Block::B);
        b
    }

    /// Canonical index of each evaluation in `order`: element `r` is the canonical index of the
    /// `r`-th row written in `order`.
    pub fn canonical_indices(&self, order: RowOrder) -> Vec<usize> {
        let (n, rpb) = (self.base_samples, self.rows_per_base());
        match order {
            RowOrder::Salib => (0..n * rpb).collect(),
            RowOrder::Blocks => {
                let mut blocks = vec![Block::A, Block::B];
                blocks.extend((0..self.dim).map(Block::AB));
                if self.second_order {
                    blocks.extend((0..self.dim).map(Block::BA));
                }
                blocks
                    .into_iter()
                    .flat_map(|b| (0..n).map(move |row| row * rpb + self.offset(b)))
                    .collect()
            }
        }
    }

    pub(crate) fn check(&self) -> Result<(), String> {
        if self.dim == 0 {
            return Err("layout.dim = 0; at least one factor is needed".into());
        }
        if self.base_samples < 2 {
            return Err(format!(
                "layout.base_samples = {}; at least 2 are needed",
                self.base_samples
            ));
        }
        Ok(())
    }
}

/// Row order of an exported design or an imported output file.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RowOrder {
    /// SALib's (and flexsa's canonical) order: per base row A, AB_1..AB_D, [BA_1..BA_D], B.
    Salib,
    /// All A rows, then B, then AB_1..AB_D, then BA_1..BA_D.
    Blocks,
}

/// A Saltelli design in physical units, canonical order.
#[derive(Clone, Debug)]
pub struct SaltelliDesign {
    layout: Layout,
    points: Vec<f64>,
    warnings: Vec<String>,
}

impl SaltelliDesign {
    pub fn layout(&self) -> Layout {
        self.layout
    }

    /// Rows holding independent samples (the A and B matrices), for rank correlations and the
    /// HTML report's scatter plots.
    pub fn independent_rows(&self) -> Vec<usize> {
        let layout = self.layout;
        let per = layout.rows_per_base();
        let (a, b) = (layout.offset(Block::A), layout.offset(Block::B));
        (0..layout.base_samples)
            .flat_map(|n| [n * per + a, n * per + b])
            .collect()
    }

    /// Physical factor values of evaluation `k` (canonical order); panics if `k >= evaluations()`,
    /// like slice indexing.
    pub fn point(&self, k: usize) -> &[f64] {
        let d = self.layout.dim;
        &self.points[k * d..(k + 1) * d]
    }

    /// All evaluations, row-major, `evaluations() x dim`, canonical order.
    pub fn points(&self) -> &[f64] {
        &self.points
    }

    /// Plain-language warnings about the design (for example N not a power of two).
    pub fn warnings(&self) -> &[String] {
        &self.warnings
    }

    /// Writes the design as CSV: a header of `names`, then one row per evaluation in `order`.
    /// Values are written in Rust's shortest round-trip form, so reading them back (Rust, NumPy)
    /// gives the same `f64` bits.
    pub fn write_csv<W: std::io::Write>(
        &self,
        w: W,
        names: &[&str],
        order: RowOrder,
    ) -> std::io::Result<()> {
        if names.len() != self.layout.dim {
            return Err(std::io::Error::new(
                std::io::ErrorKind::InvalidInput,
                format!(
                    "write_csv: {} names given for a design with {} factors",
                    names.len(),
                    self.layout.dim
                ),
            ));
        }
        let order = self.layout.canonical_indices(order);
        super::csv::write_rows_csv(w, names, order.into_iter().map(|k| self.point(k)))
    }
}

fn option_err(option: &'static str, value: impl ToString, allowed: impl ToString) -> SamplingError {
    SamplingError::InvalidOption {
        option,
        value: value.to_string(),
        allowed: allowed.to_string(),
    }
}

/// Builds the Saltelli design of `space`: the base matrix `[A | B]` (N x 2D) from the chosen
/// sampler, mapped to physical values by each factor's inverse CDF, expanded to the canonical
/// row order described in [`crate::sampling`].
pub fn saltelli(
    space: &FactorSpace,
    opts: &SaltelliOptions,
) -> Result<SaltelliDesign, SamplingError> {
    let d = space.dim();
    let n = opts.base_samples;
    if n < 2 {
        return Err(option_err(
            "base_samples",
            n,
            "must be at least 2 (a power of two for Sobol)",
        ));
    }
    let layout = Layout {
        base_samples: n,
        dim: d,
        second_order: opts.second_order,
    };
    let values = layout
        .evaluations()
        .checked_mul(d)
        .filter(|v| *v <= isize::MAX as usize / 8)
        .ok_or_else(|| {
            option_err(
                "base_samples",
                n,
                "is too large: the design does not fit in memory",
            )
        })?;

    let mut warnings = Vec::new();
    let unit = match opts.sampler {
        SamplerKind::Sobol => {
            let skip = usize::from(opts.skip_first);
            if n + skip > u32::MAX as usize {
                return Err(option_err(
                    "base_samples",
                    n,
                    "exceeds the 2^32 - 1 points of a 32-bit Sobol sequence",
                ));
            }
            if 2 * d > SobolPoints::MAX_DIMS {
                return Err(option_err(
                    "number of factors",
                    d,
                    format!(
                        "must be at most {} for the Sobol sampler",
                        SobolPoints::MAX_DIMS / 2
                    ),
                ));
            }
            if !n.is_power_of_two() {
                warnings.push(format!(
                    "base_samples = {n} is not a power of two, so the Sobol points lose their balance \
                     properties and the estimates converge more slowly; use {} or {}.",
                    n.next_power_of_two() / 2,
                    n.next_power_of_two()
                ));
            }
            if opts.skip_first && opts.scramble {
                warnings.push(
                    "skip_first = true with scramble = true drops a scrambled first point that is not at the origin, \
                     and the remaining points lose the balance of the sequence (Owen 2020); set skip_first = false \
                     for scrambled designs."
                        .into(),
                );
            }
            if !opts.skip_first && !opts.scramble {
                if let Some(f) = space.factors().iter().find(|f| {
                    matches!(
                        f.distribution,
                        super::Distribution::Normal { .. } | super::Distribution::LogNormal { .. }
                    )
                }) {
                    warnings.push(format!(
                        "skip_first = false keeps the all-zero first Sobol point; the unbounded factor `{}` \
                         takes its 2^-33 quantile there, an extreme value; set skip_first = true or scramble = true.",
                        f.name
                    ));
                }
            }
            let mut seq = SobolPoints::new(2 * d, opts.scramble.then_some(opts.seed))?;
            if opts.skip_first {
                seq.next_point();
            }
            let mut unit = Vec::with_capacity(n * 2 * d);
            for _ in 0..n {
                let x = seq.next_point().expect("length checked above");
                unit.extend(x.into_iter().map(to_unit));
            }
            unit
        }
        SamplerKind::MonteCarlo => {
            if opts.scramble {
                warnings.push("scramble = true applies to the Sobol sampler only; it was ignored for Monte Carlo.".into());
            }
            monte_carlo::unit_matrix(n, 2 * d, opts.seed)
        }
    };

    let blocks = layout.blocks();
    let mut points = Vec::with_capacity(values);
    let mut a = vec![0.0; d];
    let mut b = vec![0.0; d];
    for base in unit.chunks_exact(2 * d) {
        for j in 0..d {
            a[j] = space.value(j, base[j]);
            b[j] = space.value(j, base[d + j]);
        }
        for block in &blocks {
            match *block {
                Block::A => points.extend_from_slice(&a),
                Block::B => points.extend_from_slice(&b),
                Block::AB(i) => points.extend((0..d).map(|j| if j == i { b[j] } else { a[j] })),
                Block::BA(i) => points.extend((0..d).map(|j| if j == i { a[j] } else { b[j] })),
            }
        }
    }
    Ok(SaltelliDesign {
        layout,
        points,
        warnings,
    })
}
