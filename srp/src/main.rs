//! `srp`: the subreflector positioner's command-line front end.
//!
//! One subcommand per job; each lives in a module of its own that defines its clap arguments and
//! a `run` function. Errors in options or files print the key and the reason and exit with 2.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod cli_error;
mod paper;
mod pil;
mod plot;
mod scenarios;
mod step;

pub use cli_error::CliError;

/// The 70-m antenna subreflector positioner: the article's analysis and the HIL scenarios.
#[derive(Parser)]
#[command(name = "srp", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Reproduce the article's rate- and position-loop analysis (table, plots, CSV, JSON).
    Paper(paper::Args),
    /// Position-loop step response of the article's model.
    Step(step::Args),
    /// Hardware-in-the-loop: a realistic antenna pass with the firmware in the loop (main job).
    Track(scenarios::TrackArgs),
    /// Processor-in-the-loop: the same pass with the release `srdc` image under QEMU.
    Pil(pil::Args),
    /// HIL: the article's four steps per axis, and the single-jack check against plant-sim.
    Steps(scenarios::ScenarioArgs),
    /// HIL: the article's 1.27 mm deadband against the default on small steps and a ramp.
    Deadband(scenarios::ScenarioArgs),
    /// HIL: every feed cone from every other, anti-backlash on and off.
    FeedChange(scenarios::ScenarioArgs),
    /// HIL: one scenario per injected fault (interlocks, safe outputs, acknowledge, resume).
    Faults(scenarios::ScenarioArgs),
    /// Run every HIL scenario and print a pass/fail table.
    Scenarios(scenarios::AllArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Paper(args) => paper::run(args),
        Command::Step(args) => step::run(args),
        Command::Track(args) => scenarios::run_track(args),
        Command::Pil(args) => pil::run(args),
        Command::Steps(args) => scenarios::run_named("steps", args),
        Command::Deadband(args) => scenarios::run_named("deadband", args),
        Command::FeedChange(args) => scenarios::run_named("feed-change", args),
        Command::Faults(args) => scenarios::run_named("faults", args),
        Command::Scenarios(args) => scenarios::run_all(args),
    };
    match result {
        Ok(code) => code,
        Err(err) => {
            eprintln!("srp: {err}");
            ExitCode::from(err.exit_code())
        }
    }
}
