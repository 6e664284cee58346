//! `srp paper` (placeholder until its implementation lands).

use std::process::ExitCode;

use crate::CliError;

/// Options of `srp paper`.
#[derive(clap::Args)]
pub struct Args {}

/// Run `srp paper`.
pub fn run(_args: Args) -> Result<ExitCode, CliError> {
    Err(CliError::failure("srp paper is not built yet"))
}
