//! `flexsa status`: how far a store's study is.

use std::path::Path;

use flexsa::store::status::status;

use super::exit::Failure;
use super::print;

pub fn cmd_status(store: &Path) -> Result<(), Failure> {
    let s = status(store).map_err(|e| Failure {
        code: e.exit_code() as u8,
        message: e.to_string(),
    })?;
    print(&s.to_string())
}
