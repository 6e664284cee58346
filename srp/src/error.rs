//! The one error type of the CLI, and the exit codes every command shares.
//!
//! | code | meaning |
//! |---|---|
//! | 0 | every check passed (or, for `paper`, `step`, `report`, `completions`: done) |
//! | 1 | a check failed, or the run could not complete |
//! | 2 | bad input: an option or an input file; the message names the option |
//! | 3 | I/O: a file or folder could not be read or written; the message names the option |

use std::fmt;

/// Every check passed.
pub const EXIT_PASS: u8 = 0;
/// A check failed, or the run could not complete.
pub const EXIT_FAILED: u8 = 1;
/// Bad input: an option or an input file (clap's own errors use 2 too).
pub const EXIT_USAGE: u8 = 2;
/// A file or folder could not be read or written.
pub const EXIT_IO: u8 = 3;

/// The exit codes as `--help` shows them.
pub const EXIT_CODES_HELP: &str = "\
Exit codes:
  0  every check passed
  1  a check failed, or the run could not complete
  2  bad input: an option or input file (the message names it)
  3  I/O error: a file or folder could not be read or written (the message names the option)";

/// An error that ends the program with its exit code.
#[derive(Debug)]
pub struct CliError {
    message: String,
    code: u8,
}

impl CliError {
    /// A bad option, argument or input file (exit code 2). Start `message` with the option.
    pub fn usage(message: impl Into<String>) -> Self {
        Self {
            message: message.into(),
            code: EXIT_USAGE,
        }
    }

    /// A file or folder that could not be read or written (exit code 3). Start `message`
    /// with the option it came from.
    pub fn io(message: impl Into<String>) -> Self {
        Self {
            message: message.into(),
            code: EXIT_IO,
        }
    }

    /// A run that could not complete (exit code 1).
    pub fn failure(message: impl Into<String>) -> Self {
        Self {
            message: message.into(),
            code: EXIT_FAILED,
        }
    }

    /// The process exit code for this error.
    pub fn exit_code(&self) -> u8 {
        self.code
    }
}

impl fmt::Display for CliError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for CliError {}
