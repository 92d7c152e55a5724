//! Sampling: factor spaces, the Saltelli design from a (scrambled) Sobol sequence or plain Monte
//! Carlo, and CSV exchange of designs and outputs in SALib's row order.
//!
//! # Canonical evaluation order
//! A design with `N` base samples and `D` factors is stored, evaluated and analysed in SALib's
//! order: for each base row `n` in `0..N`, the rows `A`, `AB_1`, ..., `AB_D`, then (second order
//! only) `BA_1`, ..., `BA_D`, then `B`. The rows of one base sample are therefore contiguous and
//! evaluation `k` belongs to base row `k / rows_per_base`. [`RowOrder::Blocks`] is the alternative
//! export: all `A` rows, then all `B`, then `AB_1`, ..., `AB_D`, then `BA_1`, ..., `BA_D`.

mod csv;
mod error;
mod factors;
mod monte_carlo;
mod saltelli;
mod sequence;
mod shard;
mod sobol_seq;

pub use self::csv::{read_columns_csv, read_outputs_csv, write_points_csv};
pub use self::error::SamplingError;
pub use self::factors::{Distribution, Factor, FactorSpace};
pub use self::saltelli::{
    saltelli, Block, Layout, RowOrder, SaltelliDesign, SaltelliOptions, SamplerKind,
};
pub use self::sequence::sobol_sample;
pub use self::shard::{Shard, ShardError, ShardSpec};
pub use self::sobol_seq::{to_unit, SobolPoints};
