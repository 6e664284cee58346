//! The HIL scenario subcommands: `srp track`, `srp steps`, `srp deadband`, `srp feed-change`,
//! `srp faults` and `srp scenarios` (all of them, with a pass/fail table).
//!
//! Each runs a library scenario of `hal_mock::scenario` (the firmware in the loop against the
//! simulated plant) and writes into its output folder (default `out/<scenario>/`): the CSV
//! time series, PNG plots (through [`crate::plot`]) and `summary.json`. `--json` prints the
//! summary to stdout instead of the human-readable table. Runs longer than a second show a
//! progress bar (indicatif) on stderr.

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::{Duration, Instant};

use hal_mock::scenario::{self, Options, Outcome, ScenarioError};
use hal_mock::serial::LinkConfig;
use indicatif::{ProgressBar, ProgressStyle};
use plant_sim::assembly::AssemblyParams;
use plant_sim::Params;

use crate::CliError;

/// Options shared by every scenario subcommand.
#[derive(clap::Args, Clone, Debug)]
pub struct CommonArgs {
    /// Article parameter file (TOML, the format of plant-sim/params/article.toml); default:
    /// the built-in article values.
    #[arg(long, value_name = "FILE")]
    pub params: Option<PathBuf>,
    /// Assembly parameter file (TOML, the format of plant-sim/params/assembly.toml); default:
    /// the built-in one.
    #[arg(long, value_name = "FILE")]
    pub assembly: Option<PathBuf>,
    /// Seed of the link impairments and transducer noise.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Output folder (default `out/<scenario>/`).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Print the JSON summary to stdout (files are still written).
    #[arg(long)]
    pub json: bool,
    /// Do not draw PNG plots.
    #[arg(long)]
    pub no_plots: bool,
    /// Bit-error rate on both links (0..1).
    #[arg(long, default_value_t = 0.0)]
    pub bit_error_rate: f64,
    /// Transport latency on both links [ms].
    #[arg(long, default_value_t = 0.0)]
    pub latency_ms: f64,
    /// Probability that a frame is lost on either link (0..1).
    #[arg(long, default_value_t = 0.0)]
    pub frame_loss: f64,
}

/// Options of `srp track`.
#[derive(clap::Args, Clone, Debug)]
pub struct TrackArgs {
    /// Shared options.
    #[command(flatten)]
    pub common: CommonArgs,
    /// Duration of the pass [s]; at least the default pass at 0.25 deg/s (699 s); a longer one
    /// runs the same pass at a lower elevation rate.
    #[arg(long)]
    pub duration: Option<f64>,
}

/// Options of `srp steps`, `srp deadband`, `srp feed-change`, `srp faults`.
#[derive(clap::Args, Clone, Debug)]
pub struct ScenarioArgs {
    /// Shared options.
    #[command(flatten)]
    pub common: CommonArgs,
}

/// Options of `srp scenarios`.
#[derive(clap::Args, Clone, Debug)]
pub struct AllArgs {
    /// Shared options (`--out` is the parent folder of the scenario folders).
    #[command(flatten)]
    pub common: CommonArgs,
    /// Duration of the track pass [s] (see `srp track --duration`).
    #[arg(long)]
    pub duration: Option<f64>,
}

fn probability(key: &str, v: f64) -> Result<f64, CliError> {
    if v.is_finite() && (0.0..=1.0).contains(&v) {
        Ok(v)
    } else {
        Err(CliError::usage(format!(
            "--{key}: {v} is not a probability in 0..1"
        )))
    }
}

/// Build scenario options from the command line (files read and validated here).
fn options(common: &CommonArgs, duration: Option<f64>) -> Result<Options, CliError> {
    let article = match &common.params {
        None => Params::article(),
        Some(p) => Params::from_file(p)
            .map_err(|e| CliError::usage(format!("--params {}: {e}", p.display())))?,
    };
    let assembly = match &common.assembly {
        None => AssemblyParams::builtin(),
        Some(p) => AssemblyParams::from_file(p, &article)
            .map_err(|e| CliError::usage(format!("--assembly {}: {e}", p.display())))?,
    };
    if let Some(d) = duration {
        if !(d.is_finite() && d > 0.0) {
            return Err(CliError::usage(format!(
                "--duration: {d} must be a positive number of seconds"
            )));
        }
    }
    if !(common.latency_ms.is_finite() && (0.0..=10_000.0).contains(&common.latency_ms)) {
        return Err(CliError::usage(format!(
            "--latency-ms: {} must be in 0..10000",
            common.latency_ms
        )));
    }
    let link = LinkConfig {
        latency_us: (common.latency_ms * 1e3).round() as u64,
        bit_error_rate: probability("bit-error-rate", common.bit_error_rate)?,
        frame_loss: probability("frame-loss", common.frame_loss)?,
        ..LinkConfig::CLEAN
    };
    Ok(Options {
        article,
        assembly,
        seed: common.seed,
        duration_s: duration,
        src_link: link,
        asc_link: link,
        ..Options::default()
    })
}

fn scenario_error(e: ScenarioError) -> CliError {
    match e {
        ScenarioError::BadOption(key, why) => CliError::usage(format!("--{key}: {why}")),
        other => CliError::failure(other.to_string()),
    }
}

/// A progress bar that appears only once a run has lasted a second.
struct Bar {
    bar: Option<ProgressBar>,
    start: Instant,
    label: String,
    quiet: bool,
}

impl Bar {
    fn new(label: &str, quiet: bool) -> Self {
        Self {
            bar: None,
            start: Instant::now(),
            label: label.to_string(),
            quiet,
        }
    }

    fn update(&mut self, fraction: f64) {
        if self.quiet {
            return;
        }
        if self.bar.is_none() && self.start.elapsed() >= Duration::from_secs(1) {
            let b = ProgressBar::new(1000);
            if let Ok(style) = ProgressStyle::with_template(
                "{prefix:>14} [{bar:40}] {percent:>3}% {elapsed}/{eta}",
            ) {
                b.set_style(style.progress_chars("=> "));
            }
            b.set_prefix(self.label.clone());
            self.bar = Some(b);
        }
        if let Some(b) = &self.bar {
            b.set_position((fraction.clamp(0.0, 1.0) * 1000.0) as u64);
        }
    }

    fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}

fn io_err(path: &Path, e: std::io::Error) -> CliError {
    CliError::failure(format!("{}: {e}", path.display()))
}

/// Write CSV series, plots and summary.json of `o` into `dir`.
fn write_outputs(o: &Outcome, dir: &Path, plots: bool) -> Result<(), CliError> {
    fs::create_dir_all(dir).map_err(|e| io_err(dir, e))?;
    for (stem, series) in &o.series {
        let path = dir.join(format!("{stem}.csv"));
        let file = fs::File::create(&path).map_err(|e| io_err(&path, e))?;
        series
            .write_csv(std::io::BufWriter::new(file))
            .map_err(|e| io_err(&path, e))?;
    }
    if plots {
        for p in &o.plots {
            let path = dir.join(format!("{}.png", p.file));
            let series: Vec<(&str, &[(f64, f64)])> = p
                .series
                .iter()
                .map(|(n, pts)| (n.as_str(), pts.as_slice()))
                .collect();
            crate::plot::line_chart(&path, &p.title, &p.x_label, &p.y_label, &series)?;
        }
    }
    let path = dir.join("summary.json");
    let text = serde_json::to_string_pretty(&o.summary())
        .map_err(|e| CliError::failure(format!("summary: {e}")))?;
    fs::write(&path, text + "\n").map_err(|e| io_err(&path, e))?;
    Ok(())
}

fn print_outcome(o: &Outcome) {
    let verdict = if o.passed { "PASS" } else { "FAIL" };
    let cpu = match (o.cpu_s, o.realtime_factor_cpu()) {
        (Some(c), Some(f)) => format!("; {c:.3} s CPU, {f:.0}x real time per CPU second"),
        _ => String::new(),
    };
    println!(
        "{}: {verdict}  ({:.1} s simulated in {:.3} s wall, {:.0}x real time{cpu})",
        o.scenario, o.sim_duration_s, o.wall_s, o.realtime_factor
    );
    for c in &o.checks {
        let mark = if c.passed { "ok  " } else { "FAIL" };
        println!(
            "  {mark} {:<64} {:>12.6e} (limit {:.6e})",
            c.name, c.value, c.limit
        );
    }
    for (k, v) in &o.figures {
        println!("  {k:<28} {v}");
    }
    if o.interlocks.is_empty() {
        println!("  interlock events: none");
    } else {
        println!("  interlock events:");
        for e in &o.interlocks {
            println!("    {:>9.2} s  {:<14} {}", e.t_s, e.name, e.event);
        }
    }
}

/// Run one scenario function, write its outputs, print it; exit 0 on pass, 1 on fail.
fn run_outcomes(
    name: &str,
    common: &CommonArgs,
    outcomes: Vec<Outcome>,
) -> Result<ExitCode, CliError> {
    let base = common
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(name));
    let many = outcomes.len() > 1;
    for o in &outcomes {
        let dir = if many {
            base.join(&o.scenario)
        } else {
            base.clone()
        };
        write_outputs(o, &dir, !common.no_plots)?;
    }
    if common.json {
        let v = if many {
            serde_json::Value::Array(outcomes.iter().map(Outcome::summary).collect())
        } else {
            outcomes
                .first()
                .map(Outcome::summary)
                .unwrap_or(serde_json::Value::Null)
        };
        let text = serde_json::to_string_pretty(&v)
            .map_err(|e| CliError::failure(format!("summary: {e}")))?;
        let mut out = std::io::stdout().lock();
        let _ = writeln!(out, "{text}");
    } else {
        for o in &outcomes {
            print_outcome(o);
        }
        eprintln!("outputs in {}", base.display());
    }
    let ok = outcomes.iter().all(|o| o.passed);
    Ok(if ok {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}

/// Run `srp track`.
pub fn run_track(args: TrackArgs) -> Result<ExitCode, CliError> {
    run_track_on(args, "track", None)
}

/// Run the track pass with the scans on `target` (`srp pil`) or on this host's controller,
/// reported under `name` (output folder `out/<name>/` by default).
pub(crate) fn run_track_on(
    args: TrackArgs,
    name: &str,
    target: Option<Box<dyn hal_mock::hil::Target>>,
) -> Result<ExitCode, CliError> {
    let opts = options(&args.common, args.duration)?;
    let mut bar = Bar::new(name, args.common.json);
    let o =
        scenario::track::track_on(&opts, &mut |f| bar.update(f), target).map_err(scenario_error)?;
    bar.finish();
    run_outcomes(name, &args.common, vec![o])
}

/// The scenario groups `srp scenarios` runs, in order.
const GROUPS: [&str; 5] = ["track", "steps", "deadband", "feed-change", "faults"];

fn run_group(name: &str, opts: &Options, bar: &mut Bar) -> Result<Vec<Outcome>, CliError> {
    let mut p = |f: f64| bar.update(f);
    let r = match name {
        "track" => scenario::track::track(opts, &mut p).map(|o| vec![o]),
        other => scenario::run_group(other, opts, &mut p),
    };
    r.map_err(scenario_error)
}

/// Run `srp steps|deadband|feed-change|faults`.
pub fn run_named(name: &str, args: ScenarioArgs) -> Result<ExitCode, CliError> {
    let opts = options(&args.common, None)?;
    let mut bar = Bar::new(name, args.common.json);
    let outcomes = run_group(name, &opts, &mut bar)?;
    bar.finish();
    run_outcomes(name, &args.common, outcomes)
}

/// Run `srp scenarios`.
pub fn run_all(args: AllArgs) -> Result<ExitCode, CliError> {
    let opts = options(&args.common, args.duration)?;
    let base = args
        .common
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out"));
    let mut all = Vec::new();
    for g in GROUPS {
        let mut bar = Bar::new(g, args.common.json);
        let outcomes = run_group(g, &opts, &mut bar)?;
        bar.finish();
        let dir = base.join(g);
        let many = outcomes.len() > 1;
        for o in &outcomes {
            let d = if many {
                dir.join(&o.scenario)
            } else {
                dir.clone()
            };
            write_outputs(o, &d, !args.common.no_plots)?;
        }
        all.extend(outcomes);
    }
    if args.common.json {
        let v = serde_json::Value::Array(all.iter().map(Outcome::summary).collect());
        let text = serde_json::to_string_pretty(&v)
            .map_err(|e| CliError::failure(format!("summary: {e}")))?;
        println!("{text}");
    } else {
        println!("| scenario | result | checks | sim time [s] | wall [s] | x real time | first failure |");
        println!("|---|---|---|---|---|---|---|");
        for o in &all {
            let failed = o.failures();
            println!(
                "| {} | {} | {}/{} | {:.1} | {:.3} | {:.0} | {} |",
                o.scenario,
                if o.passed { "PASS" } else { "FAIL" },
                o.checks.len() - failed.len(),
                o.checks.len(),
                o.sim_duration_s,
                o.wall_s,
                o.realtime_factor,
                failed.first().map_or(String::new(), |c| c.name.clone()),
            );
        }
        let passed = all.iter().filter(|o| o.passed).count();
        println!("{passed} passed, {} failed", all.len() - passed);
        eprintln!("outputs in {}", base.display());
    }
    Ok(if all.iter().all(|o| o.passed) {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}
