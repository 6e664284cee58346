//! The command line: the subcommands, their dispatch, and the exit codes in `--help`.

use std::process::ExitCode;

use clap::{CommandFactory, FromArgMatches, Parser, Subcommand};

use crate::commands::{
    campaign, completions, hil, paper, pil, report, sensitivity, settings, soak, step, sweep,
};
use crate::error::EXIT_CODES_HELP;
use crate::CliError;

/// The 70-m antenna subreflector positioner: the article's analysis and the HIL scenarios.
#[derive(Parser)]
#[command(name = "srp", version, about)]
pub struct Cli {
    /// The subcommand.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Subcommand)]
pub enum Command {
    /// Reproduce the article's rate- and position-loop analysis (table, plots, CSV, JSON).
    Paper(paper::Args),
    /// Position-loop step response of the article's model.
    Step(step::Args),
    /// Hardware-in-the-loop: an antenna pass with the firmware in the loop (main job).
    Track(hil::TrackArgs),
    /// Processor-in-the-loop: the same pass with the release `srdc` image under QEMU.
    Pil(pil::Args),
    /// HIL: the article's four steps per axis, and the single-jack check against plant-sim.
    Steps(hil::ScenarioArgs),
    /// HIL: the article's 1.27 mm deadband against the default on small steps and a ramp.
    Deadband(hil::ScenarioArgs),
    /// HIL: every feed cone from every other, anti-backlash on and off.
    FeedChange(hil::ScenarioArgs),
    /// HIL: one scenario per injected fault (interlocks, safe outputs, acknowledge, resume).
    Faults(hil::ScenarioArgs),
    /// Run every HIL scenario and print a pass/fail table.
    Scenarios(hil::AllArgs),
    /// HIL: a virtual frequency analyser on a DAC line or the position command (Fig. 8, 10).
    Sweep(sweep::Args),
    /// HIL: Monte Carlo over the plant's tolerances, the track pass on N seeds on all cores.
    Campaign(campaign::Args),
    /// HIL: every physical parameter varied by +-20 %, what each changes (loops, focus error).
    Sensitivity(sensitivity::Args),
    /// HIL: a day of operation (sidereal passes, feed changes, link impairments, faults).
    Soak(soak::Args),
    /// One self-contained HTML page (plots, checks, provenance) for a run folder.
    Report(report::Args),
    /// Print the controller settings file (every key, unit and meaning) or check one.
    Settings(settings::Args),
    /// Print a shell completion script (bash, zsh, fish, elvish, powershell).
    Completions(completions::Args),
}

/// The clap command, with the exit codes after every help text.
pub fn command() -> clap::Command {
    Cli::command()
        .after_help(EXIT_CODES_HELP)
        .mut_subcommands(|s| s.after_help(EXIT_CODES_HELP))
}

/// Parse `args` (clap's own errors come back as clap errors, exit code 2).
pub fn parse<I, T>(args: I) -> Result<Cli, clap::Error>
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    let matches = command().try_get_matches_from(args)?;
    Cli::from_arg_matches(&matches)
}

/// Run the parsed command line.
pub fn run(cli: Cli) -> Result<ExitCode, CliError> {
    match cli.command {
        Command::Paper(a) => paper::run(a),
        Command::Step(a) => step::run(a),
        Command::Track(a) => hil::run_track(a),
        Command::Pil(a) => pil::run(a),
        Command::Steps(a) => hil::run_named("steps", a),
        Command::Deadband(a) => hil::run_named("deadband", a),
        Command::FeedChange(a) => hil::run_named("feed-change", a),
        Command::Faults(a) => hil::run_named("faults", a),
        Command::Scenarios(a) => hil::run_all(a),
        Command::Sweep(a) => sweep::run(a),
        Command::Campaign(a) => campaign::run(a),
        Command::Sensitivity(a) => sensitivity::run(a),
        Command::Soak(a) => soak::run(a),
        Command::Report(a) => report::run(a),
        Command::Settings(a) => settings::run(a),
        Command::Completions(a) => completions::run(a),
    }
}
