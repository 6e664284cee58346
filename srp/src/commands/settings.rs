//! `srp settings`: the controller's settings file, to start from (every key with its unit,
//! meaning and range, at the firmware's built-in values), or the check of one.

use std::path::PathBuf;
use std::process::ExitCode;

use hal_mock::settings_file::{default_file, from_toml_str, to_toml};

use super::hil::read_input;
use crate::{printer, CliError};

/// Options of `srp settings`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Check this settings file as the firmware would and print it in full (every key, the
    /// values as the firmware will hold them) instead of the defaults.
    #[arg(long, value_name = "FILE")]
    pub check: Option<PathBuf>,
}

/// Run `srp settings`.
pub fn run(args: Args) -> Result<ExitCode, CliError> {
    let text = match &args.check {
        None => default_file(),
        Some(p) => {
            let s = from_toml_str(&read_input("--check", p)?)
                .map_err(|e| CliError::usage(format!("--check {}: {e}", p.display())))?;
            to_toml(&s)
        }
    };
    printer::out(&text);
    Ok(ExitCode::SUCCESS)
}
