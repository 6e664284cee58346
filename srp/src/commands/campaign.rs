//! `srp campaign`: Monte Carlo over the plant's tolerances (`hal_mock::campaign::montecarlo`),
//! the default track pass `--runs` times on all cores, run `i` on seed `--seed + i`.
//!
//! The output folder (default `out/campaign/`) gets `runs.csv` (one row per run), one
//! histogram PNG per figure and `summary.json`, whose one run `campaign` holds the verdict's
//! checks and the figures `runs`, `runs_passed`, `seed`, `percentiles` (nearest rank: p50, p90,
//! p99, max) and `spurious_trips`. The verdict: no trip in any run, and the 99th percentile of
//! the runs' true focus error within Table 1's linear accuracy.
//!
//! `--shard K/N` runs the runs `i` with `i % N == K - 1` and writes only the part file
//! `part-K-of-N.json` into the folder (exit 0 once written: the verdict is the merge's);
//! `srp campaign merge PARTS...` checks that the parts belong together and writes what the
//! unsharded campaign would.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use hal_mock::campaign::montecarlo::{self, Part, Shard, SummaryConfig, DEFAULT_RUNS, PART_FORMAT};
use hal_mock::profile::PassPlan;
use serde_json::{json, Value};

use crate::bounds::Whole;
use crate::commands::hil::{
    duration_range, finish, options, out_dir, read_input, scenario_error, Bar, CommonArgs,
};
use crate::document::{Input, Provenance};
use crate::{printer, CliError};

/// The output folder when `--out` is not given.
pub const DEFAULT_OUT: &str = "out/campaign";

/// Largest seed a campaign's run may have: every seed stays exact in `runs.csv` (2^53).
pub const MAX_RUN_SEED: u64 = 1 << 53;

/// Options of `srp campaign`: a campaign, or `merge`.
#[derive(clap::Args, Clone, Debug)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct Args {
    /// `merge`, or none to run a campaign.
    #[command(subcommand)]
    pub action: Option<Action>,
    /// The campaign's options.
    #[command(flatten)]
    pub run: RunArgs,
}

/// The subcommands of `srp campaign`.
#[derive(clap::Subcommand, Clone, Debug)]
pub enum Action {
    /// Merge the part files of `srp campaign --shard K/N` into the whole campaign's CSV,
    /// histograms and summary (the same as the campaign run unsharded).
    Merge(MergeArgs),
}

/// Options of a campaign run.
#[derive(clap::Args, Clone, Debug)]
pub struct RunArgs {
    /// Shared options (`--plant realistic`, the default, is the point here: the tolerances;
    /// `--seed` is the base seed, run i uses seed + i).
    #[command(flatten)]
    pub common: CommonArgs,
    /// Passes to run (1..1,000,000), in parallel on all cores.
    #[arg(long, value_name = "N", default_value_t = DEFAULT_RUNS, allow_hyphen_values = true,
          value_parser = Whole::new(1, 1_000_000))]
    pub runs: u64,
    /// Duration of each pass in s (see `srp track --duration`).
    #[arg(long, value_name = "S", allow_hyphen_values = true, value_parser = duration_range())]
    pub duration: Option<f64>,
    /// Run share K of N (runs i with i % N == K-1) and write only the part file
    /// `part-K-of-N.json` into the output folder, for `srp campaign merge`.
    #[arg(long, value_name = "K/N", allow_hyphen_values = true, value_parser = Shard::parse)]
    pub shard: Option<Shard>,
}

/// Options of `srp campaign merge`.
#[derive(clap::Args, Clone, Debug)]
pub struct MergeArgs {
    /// The part files (`part-K-of-N.json`), every share of one campaign exactly once.
    #[arg(value_name = "PARTS", required = true)]
    pub parts: Vec<PathBuf>,
    /// Output folder (default `out/campaign/`); it is left holding this run's files only
    /// (part files in it are kept).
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
}

/// The part file of shard `s`.
pub fn part_name(s: Shard) -> String {
    format!("part-{}-of-{}.json", s.k, s.n)
}

/// Run `srp campaign` or `srp campaign merge`.
pub fn run(args: Args) -> Result<ExitCode, CliError> {
    match args.action {
        Some(Action::Merge(m)) => run_merge(m),
        None => run_campaign(args.run),
    }
}

/// What a part file keeps of the provenance, and merge compares.
fn part_options(prov: &Provenance) -> Value {
    json!({
        "inputs": prov.inputs,
        "impairments": prov.impairments,
        "params_not_used": prov.params_not_used,
        "options": prov.options,
    })
}

fn run_campaign(args: RunArgs) -> Result<ExitCode, CliError> {
    let common = &args.common;
    let plan = PassPlan::default_pass(args.duration)
        .ok_or_else(|| CliError::usage(format!("--duration: {}", duration_range().describe())))?;
    if common.seed > MAX_RUN_SEED - (args.runs - 1) {
        return Err(CliError::usage(format!(
            "--seed: {} + {} runs passes {MAX_RUN_SEED} (2^53, the largest seed runs.csv \
             holds exactly); give at most {}",
            common.seed,
            args.runs,
            MAX_RUN_SEED - (args.runs - 1)
        )));
    }
    let (opts, mut prov) = options("campaign", common, args.duration)?;
    let accuracy_m = opts.article.positioner.linear_accuracy_m;
    if let Value::Object(m) = &mut prov.options {
        m.insert("duration_s".into(), plan.duration_s().into());
        m.insert(
            "campaign".into(),
            json!({
                "runs": args.runs,
                "seed_rule": "run i (0-based) uses seed + i",
                "percentile_method": "nearest rank",
                "linear_accuracy_m": accuracy_m,
            }),
        );
    }
    let shard = args.shard.unwrap_or(Shard::WHOLE);
    let runs = shard.runs(args.runs);
    // The output is made ready before the runs (a bad folder is refused before hours of
    // runs, not after them): a shard's part file, or the campaign's folder.
    let dest = match args.shard {
        Some(s) => {
            let dir = common
                .out
                .clone()
                .unwrap_or_else(|| PathBuf::from(DEFAULT_OUT));
            prepare_part_dir(&dir)?;
            Dest::Part(s, dir.join(part_name(s)))
        }
        None => Dest::Folder(out_dir(common, DEFAULT_OUT)?),
    };

    let quiet = common.json || common.quiet;
    let label = match args.shard {
        Some(s) => format!("campaign {s}"),
        None => "campaign".into(),
    };
    let (batch, wall_s) = Bar::counting(&label, quiet, runs.len(), |done| {
        montecarlo::run_many(&opts, common.seed, &runs, done)
    });
    let batch = batch.map_err(scenario_error)?;

    match dest {
        Dest::Part(s, path) => {
            let part = Part {
                format: PART_FORMAT.into(),
                seed: common.seed,
                runs: args.runs,
                shard: s,
                options: part_options(&prov),
                wall_s,
                cpu_s: batch.cpu_s,
                records: batch.records,
            };
            let text = serde_json::to_string_pretty(&part).unwrap_or_default() + "\n";
            std::fs::write(&path, &text).map_err(|e| {
                CliError::io(format!("--out {}: cannot write: {e}", path.display()))
            })?;
            if common.json {
                printer::out(&text);
            } else if !common.quiet {
                printer::err(&format!(
                    "shard {s}: {} of {} runs in {:.1} s; part file {} (merge the parts with \
                     `srp campaign merge`)\n",
                    part.records.len(),
                    args.runs,
                    wall_s,
                    path.display()
                ));
            }
            Ok(ExitCode::SUCCESS)
        }
        Dest::Folder(out) => {
            let cfg = SummaryConfig {
                plant: opts.plant.name().to_string(),
                seed: common.seed,
                accuracy_m,
                wall_s,
                cpu_s: batch.cpu_s,
            };
            let outcome = montecarlo::summarize(&batch.records, &cfg);
            finish(
                "campaign",
                &every_run(common),
                out,
                vec![outcome],
                prov,
                false,
            )
        }
    }
}

/// Where a campaign's result goes.
enum Dest {
    /// A shard's part file.
    Part(Shard, PathBuf),
    /// The whole campaign's folder.
    Folder(crate::outdir::OutDir),
}

/// The options with `runs.csv` holding every run (no automatic decimation of long CSVs; an
/// explicit `--decimate` still applies).
fn every_run(common: &CommonArgs) -> CommonArgs {
    CommonArgs {
        decimate: Some(common.decimate.unwrap_or(1)),
        ..common.clone()
    }
}

fn prepare_part_dir(dir: &Path) -> Result<(), CliError> {
    if dir.exists() && !dir.is_dir() {
        return Err(CliError::usage(format!(
            "--out {}: is a file, not a folder",
            dir.display()
        )));
    }
    std::fs::create_dir_all(dir).map_err(|e| {
        CliError::io(format!(
            "--out {}: cannot create the folder: {e}",
            dir.display()
        ))
    })
}

/// A field of a part's options, or bad input naming the file.
fn part_field<'a>(part: &'a Part, file: &str, pointer: &str) -> Result<&'a Value, CliError> {
    part.options
        .pointer(pointer)
        .ok_or_else(|| CliError::usage(format!("PARTS {file}: no {pointer} in its options")))
}

fn run_merge(args: MergeArgs) -> Result<ExitCode, CliError> {
    let mut parts = Vec::new();
    for p in &args.parts {
        let text = read_input("PARTS", p)?;
        let part: Part = serde_json::from_str(&text).map_err(|e| {
            CliError::usage(format!(
                "PARTS {}: not a campaign part file ({PART_FORMAT}): {e}",
                p.display()
            ))
        })?;
        parts.push((p.display().to_string(), part));
    }
    let (first, records) =
        montecarlo::merge(&parts).map_err(|e| CliError::usage(format!("PARTS {e}")))?;
    let file = parts.first().map_or("", |(f, _)| f.as_str());
    let bad = |what: &str| CliError::usage(format!("PARTS {file}: {what}"));
    let inputs: Vec<Input> = serde_json::from_value(part_field(&first, file, "/inputs")?.clone())
        .map_err(|e| bad(&format!("its inputs: {e}")))?;
    let plant = part_field(&first, file, "/options/plant")?
        .as_str()
        .ok_or_else(|| bad("options.plant is not a name"))?
        .to_string();
    let accuracy_m = part_field(&first, file, "/options/campaign/linear_accuracy_m")?
        .as_f64()
        .ok_or_else(|| bad("options.campaign.linear_accuracy_m is not a number"))?;
    let prov = Provenance {
        seed: Some(first.seed),
        inputs,
        impairments: first.options.get("impairments").cloned(),
        params_not_used: first
            .options
            .get("params_not_used")
            .and_then(Value::as_array)
            .cloned()
            .unwrap_or_default(),
        options: first.options.get("options").cloned().unwrap_or(Value::Null),
    };
    let common = CommonArgs {
        params: None,
        assembly: None,
        settings: None,
        plant: plant.clone(),
        seed: first.seed,
        out: args.out,
        json: args.json,
        quiet: args.quiet,
        no_plots: args.no_plots,
        decimate: Some(1),
        bit_error_rate: 0.0,
        latency_ms: 0.0,
        frame_loss: 0.0,
    };
    let out = out_dir(&common, DEFAULT_OUT)?;
    let cpu_s = parts.iter().map(|(_, p)| p.cpu_s).sum::<Option<f64>>();
    let cfg = SummaryConfig {
        plant,
        seed: first.seed,
        accuracy_m,
        wall_s: parts.iter().map(|(_, p)| p.wall_s).sum(),
        cpu_s,
    };
    if !args.json && !args.quiet {
        printer::err(&format!(
            "merged {} part files: {} runs of seed {}\n",
            parts.len(),
            records.len(),
            first.seed
        ));
    }
    let outcome = montecarlo::summarize(&records, &cfg);
    finish("campaign", &common, out, vec![outcome], prov, false)
}
