//! The HIL scenario subcommands: `srp track`, `srp steps`, `srp deadband`, `srp feed-change`,
//! `srp faults` and `srp scenarios` (all of them, as one table).
//!
//! Each runs library scenarios of `hal_mock::scenario` (the firmware in the loop against the
//! simulated plant) and writes into its output folder (default `out/<command>/`): the CSV time
//! series, PNG plots and `summary.json` (the [`Document`]); a command of several runs gives
//! each its own subfolder. `--json` prints the document, `--quiet` only what failed. Runs
//! longer than a second show a progress bar (indicatif) on stderr.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use hal_mock::profile::{FeedChange, PassPlan, PassProfile, SampledProfile, MAX_PASS_S};
use hal_mock::scenario::{self, Options, Outcome, ScenarioError};
use hal_mock::serial::LinkConfig;
use hal_mock::settings_file;
use indicatif::{ProgressBar, ProgressStyle};
use plant_sim::assembly::{AssemblyParams, PlantProfile, ASSEMBLY_TOML};
use plant_sim::params::ARTICLE_TOML;
use plant_sim::Params;
use serde_json::json;

use crate::bounds::{Real, Whole};
use crate::document::{Document, Input, Provenance};
use crate::outdir::{OutDir, SUMMARY};
use crate::params_use::{self, Reader};
use crate::printer;
use crate::term::{self, Style};
use crate::CliError;

/// Most rows a CSV gets by default; longer runs are decimated to stay below (`--decimate`
/// chooses otherwise).
pub const AUTO_ROWS: usize = 50_000;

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
    /// Controller settings file (TOML, the format `srp settings` prints); the SRC downloads
    /// it to the firmware through the protocol. Default: the firmware's built-in settings.
    #[arg(long, value_name = "FILE")]
    pub settings: Option<PathBuf>,
    /// Plant: `realistic` (drivetrain losses and brakes, spread between the jacks, exact strut
    /// geometry and statics, compliance, wind, sensor errors, survey error; the default since
    /// the controller passes on it) or `ideal` (the article's model exactly: identical lossless
    /// jacks, no wind, the table is the truth).
    #[arg(long, value_name = "PLANT", default_value = "realistic", allow_hyphen_values = true,
          value_parser = ["ideal", "realistic"])]
    pub plant: String,
    /// Seed of the link impairments and of the plant (noise; realistic: spread, gusts,
    /// survey).
    #[arg(long, default_value_t = 1, allow_hyphen_values = true,
          value_parser = Whole::new(0, u64::MAX))]
    pub seed: u64,
    /// Output folder (default `out/<command>/`); it is left holding this run's files only.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Print the JSON summary to stdout instead of the text (files are still written).
    #[arg(long)]
    pub json: bool,
    /// Print only failed checks (nothing when everything passes).
    #[arg(long, short)]
    pub quiet: bool,
    /// Do not draw PNG plots.
    #[arg(long)]
    pub no_plots: bool,
    /// Write every N-th row of each CSV (default: all, or as few as keep a CSV under
    /// 50,000 rows).
    #[arg(long, value_name = "N", allow_hyphen_values = true,
          value_parser = Whole::new(1, 100_000))]
    pub decimate: Option<u64>,
    /// Bit-error rate on both links (0..1).
    #[arg(long, value_name = "P", default_value_t = 0.0, allow_hyphen_values = true,
          value_parser = Real::new(0.0, 1.0))]
    pub bit_error_rate: f64,
    /// Transport latency on both links in ms (0..1000).
    #[arg(long, value_name = "MS", default_value_t = 0.0, allow_hyphen_values = true,
          value_parser = Real::new(0.0, 1000.0).unit("ms"))]
    pub latency_ms: f64,
    /// Probability that a frame is lost on either link (0..1).
    #[arg(long, value_name = "P", default_value_t = 0.0, allow_hyphen_values = true,
          value_parser = Real::new(0.0, 1.0))]
    pub frame_loss: f64,
}

/// The range of `--duration`: the default pass at its own speed .. one day.
pub(crate) fn duration_range() -> Real {
    Real::new(PassProfile::TRACK.duration_s(), MAX_PASS_S).unit("s")
}

/// Options of `srp track`.
#[derive(clap::Args, Clone, Debug)]
pub struct TrackArgs {
    /// Shared options.
    #[command(flatten)]
    pub common: CommonArgs,
    /// Duration of the default pass in s (699..86400): a longer one runs the same pass at a
    /// lower elevation rate.
    #[arg(long, value_name = "S", allow_hyphen_values = true, value_parser = duration_range(),
          conflicts_with = "profile")]
    pub duration: Option<f64>,
    /// Your own pass: elevation against time, CSV `t_s,elevation_deg` (see
    /// examples/elevation_profile.csv).
    #[arg(long, value_name = "FILE")]
    pub profile: Option<PathBuf>,
    /// The offset table the SRC downloads, CSV `elevation_deg,y_mm,z_mm` (units m, mm, um or
    /// in; see examples/offset_table.csv); default: sampled from the plant's deformation.
    #[arg(long, value_name = "FILE")]
    pub table: Option<PathBuf>,
    /// When the SRC selects the new feed cone in s (default: at the highest elevation).
    #[arg(long, value_name = "S", allow_hyphen_values = true,
          value_parser = Real::new(0.0, MAX_PASS_S).unit("s"))]
    pub feed_change_at: Option<f64>,
    /// The feed cone selected (1..3; 1, the one at the start, makes no change).
    #[arg(long, value_name = "FEED", allow_hyphen_values = true,
          value_parser = Whole::new(1, 3))]
    pub feed_target: Option<u64>,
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
    /// Duration of the track pass in s (see `srp track --duration`).
    #[arg(long, value_name = "S", allow_hyphen_values = true, value_parser = duration_range())]
    pub duration: Option<f64>,
}

/// Read the file `path` given for `option` (exit 3 if it cannot be read).
pub fn read_input(option: &str, path: &Path) -> Result<String, CliError> {
    std::fs::read_to_string(path)
        .map_err(|e| CliError::io(format!("{option} {}: cannot read: {e}", path.display())))
}

/// The article parameters of `--params` (or the built-in ones) with their provenance.
pub fn load_params(path: Option<&PathBuf>) -> Result<(Params, Input), CliError> {
    match path {
        None => Ok((
            Params::article(),
            Input::builtin("--params", "plant-sim/params/article.toml", ARTICLE_TOML),
        )),
        Some(p) => {
            let text = read_input("--params", p)?;
            let params = Params::from_toml_str(&text)
                .map_err(|e| CliError::usage(format!("--params {}: {e}", p.display())))?;
            Ok((params, Input::file("--params", p, text.as_bytes())))
        }
    }
}

/// Scenario options and provenance from the command line (files read and validated here).
pub(crate) fn options(
    command: &str,
    common: &CommonArgs,
    duration: Option<f64>,
) -> Result<(Options, Provenance), CliError> {
    let (article, params_input) = load_params(common.params.as_ref())?;
    let (assembly, assembly_input) = match &common.assembly {
        None => (
            AssemblyParams::builtin(),
            Input::builtin(
                "--assembly",
                "plant-sim/params/assembly.toml",
                ASSEMBLY_TOML,
            ),
        ),
        Some(p) => {
            let text = read_input("--assembly", p)?;
            let a = AssemblyParams::from_toml_str(&text, &article)
                .map_err(|e| CliError::usage(format!("--assembly {}: {e}", p.display())))?;
            (a, Input::file("--assembly", p, text.as_bytes()))
        }
    };
    params_use::refuse_controller_owned(&article)
        .map_err(|why| CliError::usage(format!("--params: {why}")))?;
    let plant: PlantProfile = common
        .plant
        .parse()
        .map_err(|e: String| CliError::usage(format!("--plant: {e}")))?;
    let base = settings_file::for_plant(&assembly, plant);
    let (settings, settings_input) = match &common.settings {
        None => (
            base,
            Input::builtin(
                "--settings",
                "the firmware's built-in settings with the plant's strut lengths",
                &settings_file::to_toml(&base),
            ),
        ),
        Some(p) => {
            let text = read_input("--settings", p)?;
            let s = settings_file::from_toml_str_over(&base, &text)
                .map_err(|e| CliError::usage(format!("--settings {}: {e}", p.display())))?;
            (s, Input::file("--settings", p, text.as_bytes()))
        }
    };
    let not_used = params_use::not_used(&article, Reader::Hil);
    printer::err(&params_use::warnings(command, &not_used));
    let link = LinkConfig {
        latency_us: (common.latency_ms * 1e3).round() as u64,
        bit_error_rate: common.bit_error_rate,
        frame_loss: common.frame_loss,
        ..LinkConfig::CLEAN
    };
    let provenance = Provenance {
        seed: Some(common.seed),
        inputs: vec![params_input, assembly_input, settings_input],
        impairments: Some(json!({
            "links": "SRC and elevation links alike",
            "latency_ms": common.latency_ms,
            "bit_error_rate": common.bit_error_rate,
            "frame_loss": common.frame_loss,
        })),
        params_not_used: not_used,
        options: json!({ "duration_s": duration, "plant": common.plant }),
    };
    let opts = Options {
        article,
        assembly,
        plant,
        seed: common.seed,
        duration_s: duration,
        src_link: link,
        asc_link: link,
        settings,
    };
    Ok((opts, provenance))
}

pub(crate) fn scenario_error(e: ScenarioError) -> CliError {
    match e {
        ScenarioError::BadOption(key, why) => CliError::usage(format!("--{key}: {why}")),
        other => CliError::failure(format!("the run could not complete: {other}")),
    }
}

/// A progress bar that appears only once a run has lasted a second.
pub(crate) struct Bar {
    bar: Option<ProgressBar>,
    start: Instant,
    label: String,
    quiet: bool,
}

impl Bar {
    pub(crate) fn new(label: &str, quiet: bool) -> Self {
        Self {
            bar: None,
            start: Instant::now(),
            label: label.to_string(),
            quiet,
        }
    }

    pub(crate) fn update(&mut self, fraction: f64) {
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

    pub(crate) fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }

    /// Runs `work`, which calls its argument once per finished item of `total` (from any
    /// thread), behind a bar labelled `label`; returns the result and the wall time \[s\].
    pub(crate) fn counting<T>(
        label: &str,
        quiet: bool,
        total: usize,
        work: impl FnOnce(&(dyn Fn() + Sync)) -> T,
    ) -> (T, f64) {
        let bar = Mutex::new(Self::new(label, quiet));
        let done = AtomicU64::new(0);
        let total = total.max(1) as f64;
        let wall = Instant::now();
        let result = work(&|| {
            let d = done.fetch_add(1, Ordering::Relaxed) + 1;
            if let Ok(mut b) = bar.lock() {
                b.update(d as f64 / total);
            }
        });
        let wall_s = wall.elapsed().as_secs_f64();
        if let Ok(b) = bar.lock() {
            b.finish();
        }
        (result, wall_s)
    }
}

/// Rows kept per CSV: `--decimate`, or the fewest that keep every CSV under [`AUTO_ROWS`].
fn csv_every(outcomes: &[Outcome], decimate: Option<u64>) -> usize {
    if let Some(n) = decimate {
        return n as usize;
    }
    let rows = outcomes
        .iter()
        .flat_map(|o| o.series.iter().map(|(_, s)| s.rows.len()))
        .max()
        .unwrap_or(0);
    rows.div_ceil(AUTO_ROWS).max(1)
}

/// Write one run's CSVs, plots and `summary.json` under `prefix` of `out`; returns the
/// run's files relative to its folder.
fn write_run(
    out: &mut OutDir,
    prefix: &str,
    o: &Outcome,
    plots: bool,
    every: usize,
    doc: &Document,
) -> Result<(), CliError> {
    let first = out.files().len();
    for (stem, series) in &o.series {
        out.write_with(&format!("{prefix}{stem}.csv"), |w| {
            series.write_csv(w, every).map(|_| ())
        })?;
    }
    if plots {
        let accuracy = o
            .figures
            .get("linear_accuracy_m")
            .and_then(serde_json::Value::as_f64)
            .unwrap_or(hal_mock::scenario::track::LINEAR_ACCURACY_M);
        for p in o.plots.iter().cloned().chain(o.fault_timeline(accuracy)) {
            let path = out.reserve(&format!("{prefix}{}.png", p.file))?;
            crate::plot::draw(&path, &p)
                .map_err(|e| CliError::io(format!("{} {}: {e}", out.option(), path.display())))?;
        }
    }
    if !prefix.is_empty() {
        // A run folder of its own: its own summary (the same document, this run only).
        let mut own = Document::new(&doc.command, vec![o.summary()], doc.provenance.clone());
        own.files = out.files()[first..]
            .iter()
            .filter_map(|f| f.strip_prefix(prefix).map(str::to_string))
            .collect();
        own.files.push(SUMMARY.into());
        out.write(&format!("{prefix}{SUMMARY}"), own.to_text().as_bytes())?;
    }
    Ok(())
}

/// Write every output, print the results (`table`: one table of the runs, else each run's
/// block), and give the exit code.
pub(crate) fn finish(
    command: &str,
    common: &CommonArgs,
    out_dir: OutDir,
    outcomes: Vec<Outcome>,
    provenance: Provenance,
    table: bool,
) -> Result<ExitCode, CliError> {
    let body = |outcomes: &[Outcome], style: Style| {
        if table {
            term::runs_table(outcomes, style)
        } else {
            outcomes
                .iter()
                .map(|o| term::outcome_block(o, style))
                .collect::<Vec<_>>()
                .join("\n")
        }
    };
    finish_printed(command, common, out_dir, outcomes, provenance, &body)
}

/// [`finish`] with the command's own text for the terminal (`body`; `--json` and `--quiet`
/// print as every command does).
pub(crate) fn finish_printed(
    command: &str,
    common: &CommonArgs,
    out_dir: OutDir,
    outcomes: Vec<Outcome>,
    provenance: Provenance,
    body: &dyn Fn(&[Outcome], Style) -> String,
) -> Result<ExitCode, CliError> {
    let mut out = out_dir;
    let every = csv_every(&outcomes, common.decimate);
    let mut provenance = provenance;
    if let serde_json::Value::Object(m) = &mut provenance.options {
        m.insert("csv_every".into(), every.into());
    }
    let mut doc = Document::new(
        command,
        outcomes.iter().map(Outcome::summary).collect(),
        provenance,
    );
    let many = outcomes.len() > 1;
    for o in &outcomes {
        let prefix = if many {
            group_prefix(command, &o.scenario)
        } else {
            String::new()
        };
        write_run(&mut out, &prefix, o, !common.no_plots, every, &doc)?;
    }
    doc.files = out.files().to_vec();
    doc.files.push(SUMMARY.into());
    let text = doc.to_text();
    out.write(SUMMARY, text.as_bytes())?;

    let style = Style::detect();
    if common.json {
        printer::out(&text);
    } else if common.quiet {
        printer::out(&term::failures_only(&outcomes, style));
    } else {
        printer::out(&body(&outcomes, style));
        let rows = if every > 1 {
            format!(", CSVs every {every}th row")
        } else {
            String::new()
        };
        printer::err(&format!(
            "outputs in {} ({} files{rows})\n",
            out.root().display(),
            doc.files.len()
        ));
    }
    Ok(if doc.passed() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(crate::error::EXIT_FAILED)
    })
}

/// The subfolder of run `scenario` in a command of several runs.
fn group_prefix(command: &str, scenario: &str) -> String {
    if command == "scenarios" {
        if scenario.starts_with("fault-") {
            format!("faults/{scenario}/")
        } else {
            format!("{scenario}/")
        }
    } else {
        format!("{scenario}/")
    }
}

pub(crate) fn out_dir(common: &CommonArgs, default: &str) -> Result<OutDir, CliError> {
    let path = common.out.clone().unwrap_or_else(|| PathBuf::from(default));
    OutDir::prepare(&path, "--out")
}

/// The pass of `srp track` from its options.
fn plan(args: &TrackArgs, prov: &mut Provenance) -> Result<PassPlan, CliError> {
    let mut plan = match &args.profile {
        None => PassPlan::default_pass(args.duration).ok_or_else(|| {
            CliError::usage(format!("--duration: {}", duration_range().describe()))
        })?,
        Some(p) => {
            let text = read_input("--profile", p)?;
            let samples = SampledProfile::from_csv(&text)
                .map_err(|e| CliError::usage(format!("--profile {}: {e}", p.display())))?;
            prov.inputs
                .push(Input::file("--profile", p, text.as_bytes()));
            PassPlan::from_samples(samples)
        }
    };
    let at = args
        .feed_change_at
        .or(plan.feed_change.map(|f| f.at_s))
        .unwrap_or(0.0);
    if at > plan.duration_s() {
        return Err(CliError::usage(format!(
            "--feed-change-at: {at} s is after the end of the pass ({} s)",
            plan.duration_s()
        )));
    }
    let to = args.feed_target.map_or(2, |t| t as u8);
    plan.feed_change = (to != plan.feed_start).then_some(FeedChange { at_s: at, to });
    if let serde_json::Value::Object(m) = &mut prov.options {
        m.insert("duration_s".into(), plan.duration_s().into());
        m.insert(
            "feed_change".into(),
            plan.feed_change
                .map_or(json!(null), |f| json!({"at_s": f.at_s, "to": f.to})),
        );
    }
    Ok(plan)
}

/// Run `srp track`.
pub fn run_track(args: TrackArgs) -> Result<ExitCode, CliError> {
    run_track_on(args, "track", None)
}

/// Run the track pass with the scans on `target` (`srp pil`) or on this host's controller,
/// reported under `name` (output folder `out/<name>/` by default).
pub fn run_track_on(
    args: TrackArgs,
    name: &str,
    target: Option<Box<dyn hal_mock::hil::Target>>,
) -> Result<ExitCode, CliError> {
    let (opts, mut prov) = options(name, &args.common, args.duration)?;
    let plan = plan(&args, &mut prov)?;
    let table = match &args.table {
        None => None,
        Some(p) => {
            let text = read_input("--table", p)?;
            let t = hal_mock::src_sim::table_from_csv(&text)
                .map_err(|e| CliError::usage(format!("--table {}: {e}", p.display())))?;
            prov.inputs.push(Input::file("--table", p, text.as_bytes()));
            Some(t)
        }
    };
    let out = out_dir(&args.common, &format!("out/{name}"))?;
    let quiet = args.common.json || args.common.quiet;
    let mut bar = Bar::new(name, quiet);
    let o = scenario::track::track_pass(&opts, &plan, table, target, &mut |f| bar.update(f))
        .map_err(scenario_error)?;
    bar.finish();
    finish(name, &args.common, out, vec![o], prov, false)
}

/// Run one scenario group.
fn run_group(name: &str, opts: &Options, bar: &mut Bar) -> Result<Vec<Outcome>, CliError> {
    let mut p = |f: f64| bar.update(f);
    scenario::run_group(name, opts, &mut p).map_err(scenario_error)
}

/// Run `srp steps|deadband|feed-change|faults`.
pub fn run_named(name: &str, args: ScenarioArgs) -> Result<ExitCode, CliError> {
    let (opts, prov) = options(name, &args.common, None)?;
    let out = out_dir(&args.common, &format!("out/{name}"))?;
    let quiet = args.common.json || args.common.quiet;
    let mut bar = Bar::new(name, quiet);
    let outcomes = run_group(name, &opts, &mut bar)?;
    bar.finish();
    finish(name, &args.common, out, outcomes, prov, false)
}

/// Run `srp scenarios`.
pub fn run_all(args: AllArgs) -> Result<ExitCode, CliError> {
    let (opts, prov) = options("scenarios", &args.common, args.duration)?;
    let out = out_dir(&args.common, "out")?;
    let quiet = args.common.json || args.common.quiet;
    let mut all = Vec::new();
    for g in scenario::GROUPS {
        let mut bar = Bar::new(g, quiet);
        all.extend(run_group(g, &opts, &mut bar)?);
        bar.finish();
    }
    finish("scenarios", &args.common, out, all, prov, true)
}
