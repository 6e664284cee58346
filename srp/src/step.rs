//! `srp step` (placeholder until its implementation lands).

use std::process::ExitCode;

use crate::CliError;

/// Options of `srp step`.
#[derive(clap::Args)]
pub struct Args {}

/// Run `srp step`.
pub fn run(_args: Args) -> Result<ExitCode, CliError> {
    Err(CliError::failure("srp step is not built yet"))
}
