//! `srp`: the subreflector positioner's command-line front end, as a library so that its
//! tests reach the same parts the binary uses.
//!
//! The folder shows the layout: `cli.rs` is the command line, `commands/` one module per
//! subcommand, and the rest the machinery every command shares, one way each:
//! [`bounds`] (numeric options), [`error`] (exit codes), [`printer`] (stdout that survives a
//! closed pipe), [`term`] (what a person reads), [`document`] (the one JSON shape),
//! [`outdir`] (a run folder holding only its run's files), [`plot`] (PNG plots) and
//! [`params_use`] (which `--params` entries a command ignores).

pub mod bounds;
pub mod cli;
pub mod commands;
pub mod document;
pub mod error;
pub mod outdir;
pub mod params_use;
pub mod plot;
pub mod printer;
pub mod term;

pub use error::CliError;
