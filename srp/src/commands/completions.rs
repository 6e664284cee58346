//! `srp completions bash|zsh|fish|elvish|powershell`: a shell completion script on stdout
//! (clap_complete, generated from the same command definition the binary parses).

use std::process::ExitCode;

use clap_complete::Shell;

use crate::{printer, CliError};

/// Options of `srp completions`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The shell.
    #[arg(value_enum)]
    pub shell: Shell,
}

/// Run `srp completions`.
pub fn run(args: Args) -> Result<ExitCode, CliError> {
    let mut cmd = crate::cli::command();
    let mut buf = Vec::new();
    clap_complete::generate(args.shell, &mut cmd, "srp", &mut buf);
    printer::out(&String::from_utf8_lossy(&buf));
    Ok(ExitCode::SUCCESS)
}
