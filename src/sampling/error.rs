//! Errors of the sampling stage.

/// Why a factor space, a design or an output file was rejected.
#[derive(Debug, thiserror::Error)]
pub enum SamplingError {
    /// A factor's distribution parameters are not allowed.
    #[error("factor `{factor}`: {message}")]
    InvalidFactor { factor: String, message: String },
    /// Two factors share a name.
    #[error("factor name `{0}` is used more than once; factor names must be unique")]
    DuplicateName(String),
    /// The factor list is empty.
    #[error("the factor space has no factors; at least one is needed")]
    NoFactors,
    /// A sampler option is out of range.
    #[error("option `{option}` = {value}: {allowed}")]
    InvalidOption {
        option: &'static str,
        value: String,
        allowed: String,
    },
    /// An output file does not match the design.
    #[error("outputs CSV, line {line}{}: {message}", column.as_ref().map(|c| format!(", column `{c}`")).unwrap_or_default())]
    Csv {
        line: usize,
        column: Option<String>,
        message: String,
    },
    /// Reading or writing failed.
    #[error("I/O error: {0}")]
    Io(#[from] std::io::Error),
}
