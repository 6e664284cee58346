//! The HIL scenario subcommands (placeholder until their implementation lands).

use std::process::ExitCode;

use crate::CliError;

/// Options of `srp track`.
#[derive(clap::Args)]
pub struct TrackArgs {}

/// Options of `srp scenarios`.
#[derive(clap::Args)]
pub struct AllArgs {}

/// Run `srp track`.
pub fn run_track(_args: TrackArgs) -> Result<ExitCode, CliError> {
    Err(CliError::failure("srp track is not built yet"))
}

/// Run `srp scenarios`.
pub fn run_all(_args: AllArgs) -> Result<ExitCode, CliError> {
    Err(CliError::failure("srp scenarios is not built yet"))
}
