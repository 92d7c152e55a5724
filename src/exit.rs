//! flexsa's exit codes: the one table. Every error type of the library says which of these
//! it ends a command with (`exit_code()`), the command line exits with it, and `flexsa --help`
//! prints this table (README's table is checked against that output).

/// The command did what it was asked.
pub const DONE: i32 = 0;
/// The run failed: a failed write, a store or report locked by another run, a simulation that
/// failed in `simulate`, designs that disagree in a merge.
pub const RUN_FAILED: i32 = 1;
/// Bad input, found before any work: a study, an argument, a path, a store of another study or
/// a damaged one given to a reader.
pub const BAD_INPUT: i32 = 2;
/// Added to the signal's number for a run stopped by SIGINT, SIGTERM or SIGHUP.
pub const SIGNAL_BASE: i32 = 128;

/// Each exit code with its meaning, as `flexsa --help` and the README list them.
pub const TABLE: &[(&str, &str)] = &[
    ("0", "done"),
    (
        "1",
        "the run failed: a failed write, a store or report locked by another run, a simulation that failed in `simulate`",
    ),
    (
        "2",
        "bad input, found before any work: a study, an argument, a path, a store of another study or a damaged one given to a reader",
    ),
    (
        "128 + signal",
        "stopped by a signal (130 for Ctrl-C); what finished is in the store",
    ),
];

/// The table as help text.
pub fn help() -> String {
    let mut text = String::from("Exit codes:\n");
    for (code, meaning) in TABLE {
        text.push_str(&format!("  {code:<13} {meaning}\n"));
    }
    text
}
