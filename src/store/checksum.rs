//! The checksum of one stored evaluation (issue 32): SQLite checks its pages, not the values
//! inside them, so a byte changed inside a stored output would otherwise be reused as if it
//! had been computed. Every row carries the first 8 bytes of the SHA-256 of its columns; a row
//! whose columns no longer hash to it is damaged, never loaded: a run recomputes it, and
//! `export`, `html` and `merge` refuse the store naming it.
//!
//! The hash covers every column a reader uses, in a fixed encoding (integers little-endian,
//! byte strings and texts length-prefixed, an absent text coded apart from an empty one), so
//! no two different rows share an encoding. Cost, measured with `cargo bench --bench store`
//! (`store/checksum`): 0.24 us per arm row on the writer thread, against 1.65 ms for the
//! cheapest shipped simulation.

use sha2::{Digest, Sha256};

/// The columns of one evaluation, as stored.
#[derive(Clone, Copy, Debug)]
pub struct Columns<'a> {
    pub base_row: i64,
    pub block: i64,
    pub x: &'a [u8],
    pub y: &'a [u8],
    pub status: &'a str,
    pub failure_kind: Option<&'a str>,
    pub error: Option<&'a str>,
    pub outside_small_deflection: i64,
    pub above_yield: i64,
}

impl Columns<'_> {
    /// The `checksum` column of these columns.
    pub fn checksum(&self) -> i64 {
        let mut h = Sha256::new();
        h.update(self.base_row.to_le_bytes());
        h.update(self.block.to_le_bytes());
        for bytes in [self.x, self.y, self.status.as_bytes()] {
            h.update((bytes.len() as u64).to_le_bytes());
            h.update(bytes);
        }
        for text in [self.failure_kind, self.error] {
            match text {
                None => h.update(u64::MAX.to_le_bytes()),
                Some(t) => {
                    h.update((t.len() as u64).to_le_bytes());
                    h.update(t.as_bytes());
                }
            }
        }
        h.update(self.outside_small_deflection.to_le_bytes());
        h.update(self.above_yield.to_le_bytes());
        let digest = h.finalize();
        i64::from_le_bytes(digest[..8].try_into().expect("a digest has 32 bytes"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row<'a>(y: &'a [u8], error: Option<&'a str>) -> Columns<'a> {
        Columns {
            base_row: 3,
            block: 2,
            x: &[1, 2, 3],
            y,
            status: "ok",
            failure_kind: None,
            error,
            outside_small_deflection: 0,
            above_yield: 1,
        }
    }

    /// Truth: a hash that sees every column changes when any one of them changes, one bit of
    /// an output included, and an absent error is not an empty one.
    #[test]
    fn every_column_and_every_bit_counts() {
        let base = row(&[0u8; 16], None).checksum();
        assert_eq!(base, row(&[0u8; 16], None).checksum());
        for byte in 0..16 {
            for bit in 0..8 {
                let mut y = [0u8; 16];
                y[byte] ^= 1 << bit;
                assert_ne!(row(&y, None).checksum(), base, "byte {byte} bit {bit}");
            }
        }
        assert_ne!(row(&[0u8; 16], Some("")).checksum(), base);
        let mut other = row(&[0u8; 16], None);
        other.base_row = 4;
        assert_ne!(other.checksum(), base);
        let mut other = row(&[0u8; 16], None);
        other.above_yield = 0;
        assert_ne!(other.checksum(), base);
        // Bytes moved from one column to the next are a different row.
        let mut shifted = row(&[0u8; 15], None);
        shifted.x = &[1, 2, 3, 0];
        assert_ne!(shifted.checksum(), base);
    }
}
