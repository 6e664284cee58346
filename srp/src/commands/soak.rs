//! `srp soak`: `--hours` (default 24) of simulated operation in one HIL run
//! (`hal_mock::campaign::soak`): sidereal passes from rise to set with a feed change before
//! each, link impairments, and faults at seeded times, each repaired and acknowledged.
//!
//! The output folder (default `out/soak/`) gets `soak.csv` (one row a minute: elevation, feed,
//! mode, the minute's worst focus error, interlocks), `soak.png` (the day) and `summary.json`,
//! whose one run `soak` has the verdict's checks and the figures `hours`, `spurious_trips`,
//! `frames_lost`, `frames_corrupted`, `frames_accounted`, `links` (each direction's counts),
//! `motor_starts_per_hour` (per jack), the worst focus errors, `faults` and `passes`; the
//! run's `wall_s` is its wall time. The verdict: no spurious trip, every fault detected and
//! recovered from, every lost or corrupted frame accounted for, the focus error within
//! Table 1 while tracking and at most 60 motor starts per jack and hour (exit 1 otherwise).
//!
//! `--plant` defaults to `realistic`, as for every HIL command.

use std::process::ExitCode;

use hal_mock::campaign::soak::{self, SoakConfig, DEFAULT_HOURS, MAX_HOURS};
use serde_json::Value;

use crate::bounds::{Real, Whole};
use crate::commands::hil::{finish, options, out_dir, scenario_error, Bar, CommonArgs};
use crate::CliError;

/// The output folder when `--out` is not given.
pub const DEFAULT_OUT: &str = "out/soak";

/// Options of `srp soak`.
#[derive(clap::Args, Clone, Debug)]
pub struct Args {
    /// Shared options (`--seed` draws the passes, the
    /// faults and the plant; `--frame-loss` and `--bit-error-rate` act for the whole soak).
    #[command(flatten)]
    pub common: CommonArgs,
    /// Simulated hours (0 < H <= 168).
    #[arg(long, value_name = "H", default_value_t = DEFAULT_HOURS, allow_hyphen_values = true,
          value_parser = Real::above(0.0, MAX_HOURS).unit("h"))]
    pub hours: f64,
    /// Faults injected (0..1000; default one every four hours, at least one).
    #[arg(long, value_name = "N", allow_hyphen_values = true, value_parser = Whole::new(0, 1000))]
    pub faults: Option<u64>,
}

/// Run `srp soak`.
pub fn run(args: Args) -> Result<ExitCode, CliError> {
    let common = &args.common;
    let (opts, mut prov) = options("soak", common, None)?;
    let cfg = SoakConfig {
        hours: args.hours,
        faults: args.faults.map(|n| n as u32),
    };
    if let Value::Object(m) = &mut prov.options {
        m.insert("hours".into(), args.hours.into());
        m.insert("faults".into(), args.faults.into());
    }
    let out = out_dir(common, DEFAULT_OUT)?;
    let mut bar = Bar::new("soak", common.json || common.quiet);
    let outcome = soak::soak(&opts, &cfg, &mut |f| bar.update(f)).map_err(scenario_error)?;
    bar.finish();
    finish("soak", common, out, vec![outcome], prov, false)
}
