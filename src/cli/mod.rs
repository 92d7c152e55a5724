//! The command line's own parts (kept out of the library, as ripgrep keeps `flags/`).

pub mod plan;
