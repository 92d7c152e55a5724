//! What several test files share. Each file includes it with `mod common;` and uses what it
//! needs.
#![allow(dead_code)]

pub mod arms;
pub mod cli;
pub mod studies;

use std::ops::Deref;
use std::path::Path;

/// A directory of its own for one test, removed with everything in it when the test ends
/// (passed or failed), so that a test run leaves nothing in the temporary directory.
pub struct Scratch(tempfile::TempDir);

impl Deref for Scratch {
    type Target = Path;
    fn deref(&self) -> &Path {
        self.0.path()
    }
}

impl AsRef<Path> for Scratch {
    fn as_ref(&self) -> &Path {
        self.0.path()
    }
}

/// A new scratch directory named after the test file and `name`.
pub fn scratch(file: &str, name: &str) -> Scratch {
    Scratch(
        tempfile::Builder::new()
            .prefix(&format!("flexsa-{file}-{name}-"))
            .tempdir()
            .expect("a temporary directory"),
    )
}
