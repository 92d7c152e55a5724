//! How a command ends: a [`Failure`] carries its exit code, taken from the library's one table
//! ([`flexsa::exit`]), and the message printed on stderr.

use super::plan::PlanError;
use flexsa::files::LockError;
use flexsa::pipeline::RunError;

/// An error with the exit code it maps to; code 0 ends quietly (a closed stdout).
pub struct Failure {
    pub code: u8,
    pub message: String,
}

impl From<RunError> for Failure {
    fn from(e: RunError) -> Failure {
        Failure {
            code: e.exit_code() as u8,
            message: e.to_string(),
        }
    }
}

impl From<PlanError> for Failure {
    fn from(e: PlanError) -> Failure {
        invalid(e.0)
    }
}

impl From<LockError> for Failure {
    fn from(e: LockError) -> Failure {
        runtime(e.to_string())
    }
}

pub fn invalid(message: impl Into<String>) -> Failure {
    Failure {
        code: flexsa::exit::BAD_INPUT as u8,
        message: message.into(),
    }
}

pub fn runtime(message: impl Into<String>) -> Failure {
    Failure {
        code: flexsa::exit::RUN_FAILED as u8,
        message: message.into(),
    }
}
