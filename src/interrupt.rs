//! Stopping from outside: SIGINT (Ctrl-C), SIGTERM and SIGHUP.
//!
//! The first signal sets [`STOP`], which the batch polls before each design and the analysis
//! between its stages: the simulations in flight finish (and are stored), nothing new starts,
//! and the command ends with exit code 128 + the signal's number (130 for SIGINT, 143 for
//! SIGTERM, 129 for SIGHUP), saying how to resume. A second signal ends the process at once
//! with the same code; what the store had committed stays committed (SQLite is crash-safe).

use std::sync::atomic::{AtomicBool, AtomicI32, Ordering};

/// Set by the first signal.
pub static STOP: AtomicBool = AtomicBool::new(false);

/// The number of the first signal received; 0 before any.
static SIGNAL: AtomicI32 = AtomicI32::new(0);

/// While set, the first signal ends the process at once with this message: for stages that
/// lose nothing when cut short (the analysis, once every evaluation is stored).
static AT_ONCE: std::sync::Mutex<Option<String>> = std::sync::Mutex::new(None);

/// Until the guard is dropped, a signal ends the process at once (exit 128 + signal) after
/// printing `message`, instead of waiting for the current stage to end. Only has an effect
/// where [`install`] was called (the command line).
pub fn exit_at_once(message: String) -> AtOnceGuard {
    *AT_ONCE.lock().unwrap_or_else(|e| e.into_inner()) = Some(message);
    if STOP.load(Ordering::SeqCst) && INSTALLED.load(Ordering::SeqCst) {
        // A signal came just before: honour it now.
        imp::exit_now(signal().unwrap_or(2));
    }
    AtOnceGuard(())
}

/// Restores the ordinary handling of signals when dropped.
pub struct AtOnceGuard(());

impl Drop for AtOnceGuard {
    fn drop(&mut self) {
        *AT_ONCE.lock().unwrap_or_else(|e| e.into_inner()) = None;
    }
}

static INSTALLED: AtomicBool = AtomicBool::new(false);

/// Installs the handlers (once per process; later calls do nothing): a thread waits for
/// the signals and sets [`STOP`], printing `message` to stderr on the first one.
pub fn install(message: &'static str) {
    if INSTALLED.swap(true, Ordering::SeqCst) {
        return;
    }
    imp::install(message);
}

/// The first signal received, if any.
pub fn signal() -> Option<i32> {
    match SIGNAL.load(Ordering::SeqCst) {
        0 => None,
        s => Some(s),
    }
}

/// The exit code of a run stopped by a signal: 128 + its number (130 when none was received,
/// as for SIGINT).
pub fn exit_code() -> i32 {
    crate::exit::SIGNAL_BASE + signal().unwrap_or(2)
}

/// A signal's conventional name.
pub fn signal_name(signal: i32) -> &'static str {
    match signal {
        1 => "SIGHUP",
        2 => "SIGINT",
        15 => "SIGTERM",
        _ => "a signal",
    }
}

#[cfg(unix)]
mod imp {
    use std::io::Write;
    use std::sync::atomic::Ordering;

    use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
    use signal_hook::iterator::Signals;

    /// Ends the process for `sig` with the at-once message, if one is set.
    pub fn exit_now(sig: i32) {
        let message = super::AT_ONCE
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .clone();
        if let Some(m) = message {
            let _ = writeln!(
                std::io::stderr(),
                "\nflexsa: {}: {m}",
                super::signal_name(sig)
            );
            std::process::exit(128 + sig);
        }
    }

    pub fn install(message: &'static str) {
        let Ok(mut signals) = Signals::new([SIGINT, SIGTERM, SIGHUP]) else {
            let _ = writeln!(
                std::io::stderr(),
                "flexsa: warning: cannot install signal handlers; a signal ends the run at once"
            );
            return;
        };
        std::thread::spawn(move || {
            for sig in signals.forever() {
                // The signal number is stored before STOP is set, so whoever sees STOP
                // also sees which signal it was (and exits with its code).
                if super::SIGNAL.load(Ordering::SeqCst) != 0 {
                    let _ = writeln!(
                        std::io::stderr(),
                        "\nflexsa: {} again: aborting",
                        super::signal_name(sig)
                    );
                    std::process::exit(128 + sig);
                }
                super::SIGNAL.store(sig, Ordering::SeqCst);
                super::STOP.store(true, Ordering::SeqCst);
                exit_now(sig);
                let _ = writeln!(
                    std::io::stderr(),
                    "\nflexsa: {}: {message} (a second signal aborts)",
                    super::signal_name(sig)
                );
            }
        });
    }
}

#[cfg(not(unix))]
mod imp {
    pub fn install(_message: &'static str) {}
    pub fn exit_now(_sig: i32) {}
}
