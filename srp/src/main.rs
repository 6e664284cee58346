//! `srp`: the subreflector positioner's command-line front end (see the library, `srp::cli`).

use std::process::ExitCode;

use srp::error::EXIT_IO;
use srp::printer;

fn main() -> ExitCode {
    let cli = match srp::cli::parse(std::env::args_os()) {
        Ok(cli) => cli,
        Err(e) => {
            // Help and version go to stdout (exit 0), usage errors to stderr (exit 2); a
            // closed pipe is no reason to panic.
            let _ = e.print();
            return ExitCode::from(u8::try_from(e.exit_code()).unwrap_or(2));
        }
    };
    let code = match srp::cli::run(cli) {
        Ok(code) => code,
        Err(err) => {
            printer::err(&format!("srp: {err}\n"));
            ExitCode::from(err.exit_code())
        }
    };
    if printer::stdout_failed() {
        printer::err("srp: cannot write to standard output\n");
        return ExitCode::from(EXIT_IO);
    }
    code
}
