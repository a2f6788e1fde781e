//! The kinds of failure the command line tells apart, and their exit codes.
//!
//! | exit | meaning |
//! |---|---|
//! | 0 | success |
//! | 1 | runtime error: I/O, no GPU adapter, a GPU error |
//! | 2 | usage error: a bad command line or bad input (scenario, state, particle or points file) |
//! | 3 | the run went unstable (NaN, a grain out of the domain, an overlap or a list over its bound) and was stopped |
//! | 4 | `vibrodem selftest`: a check failed on this adapter |

use std::fmt;

pub const EXIT_RUNTIME: u8 = 1;
pub const EXIT_USAGE: u8 = 2;
pub const EXIT_UNSTABLE: u8 = 3;
pub const EXIT_SELFTEST: u8 = 4;

/// A selftest whose checks did not all pass.
#[derive(Debug)]
pub struct SelftestFailed(pub String);

impl fmt::Display for SelftestFailed {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}
impl std::error::Error for SelftestFailed {}

/// Bad input: the message names the file, the key and the valid range.
#[derive(Debug)]
pub struct BadInput(pub String);

/// A run that went unstable: the message names the cause, the grain and the step.
#[derive(Debug)]
pub struct Unstable(pub String);

impl fmt::Display for BadInput {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}
impl fmt::Display for Unstable {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}
impl std::error::Error for BadInput {}
impl std::error::Error for Unstable {}

/// Marks an error as bad input (keeps its whole message).
pub fn bad_input(e: anyhow::Error) -> anyhow::Error {
    if e.chain().any(|c| c.is::<BadInput>()) {
        return e;
    }
    anyhow::Error::new(BadInput(format!("{e:#}")))
}

/// The exit code for an error.
pub fn exit_code(e: &anyhow::Error) -> u8 {
    if e.chain().any(|c| c.is::<SelftestFailed>()) {
        EXIT_SELFTEST
    } else if e.chain().any(|c| c.is::<Unstable>()) {
        EXIT_UNSTABLE
    } else if e.chain().any(|c| c.is::<BadInput>()) {
        EXIT_USAGE
    } else {
        EXIT_RUNTIME
    }
}
