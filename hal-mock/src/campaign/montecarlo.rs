//! `campaign`: Monte Carlo over the plant's tolerances, the default track pass run many
//! times, each run on its own seed.
//!
//! The realistic plant draws its tolerances from its seed (the spread between the jacks,
//! `plant_sim::assembly::spread`; the wind's gusts; the survey's error; the transducer noise),
//! so a run is fully named by its seed. **Seed rule:** run `i` (0-based, `0..runs`) uses seed
//! `seed + i`, where `seed` is the campaign's base seed; a run is therefore reproduced bit for
//! bit by `srp track --plant realistic --seed <seed + i>`, alone or inside any campaign or
//! shard. The ideal plant has no tolerances and no noise: on clean links its runs are all the
//! same pass (only link impairments, when given, draw from the seed).
//!
//! The runs go to all cores ([`rayon`]); each is independent and deterministic, so the order
//! in which they finish changes nothing. Per run a [`RunRecord`] keeps the figures the
//! campaign reports; [`summarize`] turns the records into an [`Outcome`]: the percentiles
//! (**nearest rank**: the p-th percentile of `n` sorted values is the value of rank
//! `⌈p·n/100⌉`, so it is always one of the runs, and p100 is the maximum), the verdict's two
//! checks (no spurious trip in any run; the 99th percentile of the true focus error within
//! Table 1's linear accuracy, the limit the track check uses), the runs as a CSV series and a
//! histogram plot per figure.
//!
//! **Sharding.** [`Shard`] `K/N` takes the runs `i` with `i % N == K - 1` (round robin, so the
//! shards' shares differ by one run at most whatever `runs` is). A shard's records go into a
//! [`Part`]; [`merge`] checks that parts belong together (same options and seed, no run twice,
//! none missing) and gives back the records of the whole campaign, in run order, so the merged
//! summary is the unsharded one.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use serde_json::{json, Value};

use super::short_number;
use crate::report::{Check, TimeSeries};
use crate::scenario::outcome::{Line, LineStyle, Marker, Panel, PlotSpec};
use crate::scenario::track::{self, WATCHDOG_CHECK};
use crate::scenario::{Options, Outcome, ScenarioError};

/// Runs of a campaign when none is given.
pub const DEFAULT_RUNS: u64 = 200;

/// The percentiles reported, in percent (nearest rank; 100 is the maximum).
pub const PERCENTILES: [(&str, u32); 4] = [("p50", 50), ("p90", 90), ("p99", 99), ("max", 100)];

/// The figures whose spread the campaign reports, as keyed in the JSON (`percentiles`), the CSV
/// and the histograms.
pub const METRICS: [&str; 6] = [
    "focus_error_true_max_m",
    "servo_error_max_m",
    "motor_starts_per_hour",
    "peak_current_a",
    "feed_settle_s",
    "trips",
];

/// The format tag of a part file.
pub const PART_FORMAT: &str = "srp-campaign-part/1";

/// The figures of one run, as the campaign keeps them (every field deterministic from the
/// options and the run's seed: no timing).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunRecord {
    /// Run index, 0-based.
    pub run: u64,
    /// Its seed: the campaign's base seed plus `run`.
    pub seed: u64,
    /// Every check of the track pass passed.
    pub passed: bool,
    /// Largest true focus error, y or z, over the measured pass \[m\] (the track figure
    /// `focus_error_true_max_m`).
    pub focus_error_true_max_m: f64,
    /// Largest servo error of any jack over the measured pass \[m\].
    pub servo_error_max_m: Option<f64>,
    /// Motor starts per hour of the worst jack.
    pub motor_starts_per_hour: f64,
    /// Peak armature current of the worst drive, jacks and rotation drives \[A\].
    pub peak_current_a: f64,
    /// Time the feed change took to settle within Table 1's rotation accuracy \[s\] (`None`:
    /// the pass had no feed change).
    pub feed_settle_s: Option<f64>,
    /// Interlock events of the run (every one spurious: the campaign injects no fault).
    pub interlock_events: u64,
    /// Watchdog trips of the run.
    pub watchdog_trips: u64,
    /// The names of the track checks that failed.
    pub checks_failed: Vec<String>,
    /// Simulated time of the run \[s\].
    pub sim_s: f64,
}

impl RunRecord {
    /// Trips of the run: interlock events plus watchdog trips.
    pub fn trips(&self) -> u64 {
        self.interlock_events + self.watchdog_trips
    }

    /// The value of metric `name` (one of [`METRICS`]); `None` where the run has none.
    pub fn metric(&self, name: &str) -> Option<f64> {
        match name {
            "focus_error_true_max_m" => Some(self.focus_error_true_max_m),
            "servo_error_max_m" => self.servo_error_max_m,
            "motor_starts_per_hour" => Some(self.motor_starts_per_hour),
            "peak_current_a" => Some(self.peak_current_a),
            "feed_settle_s" => self.feed_settle_s,
            "trips" => Some(self.trips() as f64),
            _ => None,
        }
    }

    /// The record of a finished track pass `o`, run `run` of seed `seed`.
    pub fn from_outcome(run: u64, seed: u64, o: &Outcome) -> Self {
        let f = |k: &str| o.figures.get(k);
        let num = |k: &str| f(k).and_then(Value::as_f64);
        let worst = |k: &str| -> f64 {
            match f(k) {
                Some(Value::Array(a)) => a.iter().filter_map(Value::as_f64).fold(0.0, f64::max),
                Some(Value::Object(m)) => m.values().filter_map(Value::as_f64).fold(0.0, f64::max),
                Some(v) => v.as_f64().unwrap_or(f64::NAN),
                None => f64::NAN,
            }
        };
        let check = |name: &str| {
            o.checks
                .iter()
                .find(|c| c.name == name)
                .map_or(0, |c| c.value.max(0.0) as u64)
        };
        Self {
            run,
            seed,
            passed: o.passed,
            focus_error_true_max_m: num("focus_error_true_max_m").unwrap_or(f64::NAN),
            servo_error_max_m: num("servo_error_max_m"),
            motor_starts_per_hour: worst("motor_starts_per_hour"),
            peak_current_a: worst("peak_current_a"),
            feed_settle_s: num("feed_settle_s"),
            interlock_events: o.interlocks.len() as u64,
            watchdog_trips: check(WATCHDOG_CHECK),
            checks_failed: o.failures().iter().map(|c| c.name.clone()).collect(),
            sim_s: o.sim_duration_s,
        }
    }
}

/// The seed of run `run` of a campaign of base seed `seed` (`None` past `u64::MAX`).
pub fn run_seed(seed: u64, run: u64) -> Option<u64> {
    seed.checked_add(run)
}

/// Run `run` of the campaign: the default track pass of `opts` (its duration included) on
/// seed `seed + run`.
pub fn run_one(opts: &Options, seed: u64, run: u64) -> Result<RunRecord, ScenarioError> {
    let s = run_seed(seed, run).ok_or_else(|| {
        ScenarioError::BadOption("seed", format!("{seed} + run {run} is past 2^64 - 1"))
    })?;
    let o = Options {
        seed: s,
        ..opts.clone()
    };
    let outcome = track::track(&o, &mut |_| {})?;
    Ok(RunRecord::from_outcome(run, s, &outcome))
}

/// Records of a batch of runs, and what they cost.
#[derive(Clone, Debug)]
pub struct Batch {
    /// One record per run, in the order the runs were asked for.
    pub records: Vec<RunRecord>,
    /// CPU time of the runs' threads, summed \[s\] (`None` where the platform does not say).
    pub cpu_s: Option<f64>,
}

/// Run the runs `runs` of the campaign of base seed `seed` in parallel on rayon's pool (all
/// cores); `done` is called once as each run ends (from the worker's thread).
pub fn run_many(
    opts: &Options,
    seed: u64,
    runs: &[u64],
    done: &(dyn Fn() + Sync),
) -> Result<Batch, ScenarioError> {
    let out: Vec<(RunRecord, Option<f64>)> = runs
        .par_iter()
        .map(|&i| {
            let cpu0 = crate::cputime::thread_cpu_s();
            let r = run_one(opts, seed, i);
            let cpu = crate::cputime::thread_cpu_s().zip(cpu0).map(|(b, a)| b - a);
            done();
            r.map(|r| (r, cpu))
        })
        .collect::<Result<_, _>>()?;
    let cpu_s = out.iter().map(|(_, c)| *c).sum::<Option<f64>>();
    Ok(Batch {
        records: out.into_iter().map(|(r, _)| r).collect(),
        cpu_s,
    })
}

/// The nearest-rank `p`-th percentile (0 < p ≤ 100) of `sorted` (ascending): the value of
/// rank `⌈p·n/100⌉`; `None` for no values.
pub fn nearest_rank(sorted: &[f64], p: u32) -> Option<f64> {
    let n = sorted.len() as u64;
    if n == 0 {
        return None;
    }
    let rank = (u64::from(p.clamp(1, 100)) * n).div_ceil(100).max(1);
    sorted.get(usize::try_from(rank - 1).ok()?).copied()
}

/// The values of `metric` over `records`, sorted ascending (runs without one left out).
pub fn sorted_values(records: &[RunRecord], metric: &str) -> Vec<f64> {
    let mut v: Vec<f64> = records.iter().filter_map(|r| r.metric(metric)).collect();
    v.sort_by(f64::total_cmp);
    v
}

/// `{"p50", "p90", "p99", "max"}` of `metric` over `records` (null where no run has it).
pub fn percentiles(records: &[RunRecord], metric: &str) -> Value {
    let v = sorted_values(records, metric);
    let m: serde_json::Map<String, Value> = PERCENTILES
        .iter()
        .map(|(k, p)| ((*k).to_string(), nearest_rank(&v, *p).into()))
        .collect();
    Value::Object(m)
}

/// One share of a campaign: `k` of `n` (1-based), the runs `i` with `i % n == k - 1`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// This shard, 1..=n.
    pub k: u64,
    /// Shards in all.
    pub n: u64,
}

impl Shard {
    /// The whole campaign as one shard.
    pub const WHOLE: Shard = Shard { k: 1, n: 1 };

    /// `K/N` as the command line gives it (1 ≤ K ≤ N).
    pub fn parse(text: &str) -> Result<Shard, String> {
        let bad = || format!("{text:?}: expected K/N, whole numbers with 1 <= K <= N (e.g. 2/4)");
        let (k, n) = text.split_once('/').ok_or_else(bad)?;
        let k: u64 = k.trim().parse().map_err(|_| bad())?;
        let n: u64 = n.trim().parse().map_err(|_| bad())?;
        if k == 0 || n == 0 || k > n {
            return Err(bad());
        }
        Ok(Shard { k, n })
    }

    /// Run `i` belongs to this shard.
    pub fn holds(self, i: u64) -> bool {
        self.n > 0 && i % self.n == self.k - 1
    }

    /// The runs of this shard among `0..runs`, ascending.
    pub fn runs(self, runs: u64) -> Vec<u64> {
        (0..runs).filter(|&i| self.holds(i)).collect()
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.k, self.n)
    }
}

/// A shard's result, as a part file holds it (JSON).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Part {
    /// [`PART_FORMAT`].
    pub format: String,
    /// The campaign's base seed.
    pub seed: u64,
    /// Runs of the whole campaign.
    pub runs: u64,
    /// Which share this is.
    pub shard: Shard,
    /// Everything else that shaped the runs (the front end's: plant, pass, input files with
    /// their digests, link impairments, the accuracy limit); parts merge only if equal.
    pub options: Value,
    /// Wall-clock time of the shard \[s\] (not compared).
    pub wall_s: f64,
    /// CPU time of the shard's runs \[s\] (not compared).
    pub cpu_s: Option<f64>,
    /// The shard's runs, in run order.
    pub records: Vec<RunRecord>,
}

/// Why parts do not merge: the file at fault and the reason.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct MergeError {
    /// The file (as the caller named it).
    pub file: String,
    /// What is wrong with it.
    pub reason: String,
}

impl std::fmt::Display for MergeError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.file, self.reason)
    }
}

/// The first key where `a` and `b` differ, as a dotted path (`""`: the values themselves).
fn first_difference(a: &Value, b: &Value, path: &str) -> Option<String> {
    match (a, b) {
        (Value::Object(x), Value::Object(y)) => {
            for k in x.keys().chain(y.keys()) {
                let sub = if path.is_empty() {
                    k.clone()
                } else {
                    format!("{path}.{k}")
                };
                match (x.get(k), y.get(k)) {
                    (Some(p), Some(q)) => {
                        if let Some(d) = first_difference(p, q, &sub) {
                            return Some(d);
                        }
                    }
                    _ => return Some(sub),
                }
            }
            None
        }
        _ if a == b => None,
        _ => Some(path.to_string()),
    }
}

/// The whole campaign's records from `parts` (each with the file it came from), in run order:
/// every part of the same format, options, seed and runs, every record where its shard puts
/// it and of the seed its run gives, no run in two parts and none missing.
pub fn merge(parts: &[(String, Part)]) -> Result<(Part, Vec<RunRecord>), MergeError> {
    let Some((first_file, first)) = parts.first() else {
        return Err(MergeError {
            file: "PARTS".into(),
            reason: "no part file given".into(),
        });
    };
    let err = |file: &str, reason: String| MergeError {
        file: file.to_string(),
        reason,
    };
    let runs = usize::try_from(first.runs)
        .map_err(|_| err(first_file, format!("{} runs is too many", first.runs)))?;
    let mut owner: Vec<Option<usize>> = vec![None; runs];
    let mut records: Vec<Option<RunRecord>> = vec![None; runs];
    for (n, (file, p)) in parts.iter().enumerate() {
        if p.format != PART_FORMAT {
            return Err(err(
                file,
                format!("format {:?}, expected {PART_FORMAT:?}", p.format),
            ));
        }
        if p.seed != first.seed {
            return Err(err(
                file,
                format!("seed {} differs from {first_file}'s {}", p.seed, first.seed),
            ));
        }
        if p.runs != first.runs {
            return Err(err(
                file,
                format!("{} runs differs from {first_file}'s {}", p.runs, first.runs),
            ));
        }
        if let Some(key) = first_difference(&p.options, &first.options, "") {
            return Err(err(
                file,
                format!(
                    "option {key} differs from {first_file}'s ({} against {})",
                    p.options.pointer(&pointer(&key)).unwrap_or(&Value::Null),
                    first
                        .options
                        .pointer(&pointer(&key))
                        .unwrap_or(&Value::Null)
                ),
            ));
        }
        for r in &p.records {
            let slot = usize::try_from(r.run).ok().filter(|&i| i < runs);
            let Some(i) = slot else {
                return Err(err(
                    file,
                    format!("run {} is outside the campaign's 0..{}", r.run, p.runs),
                ));
            };
            if !p.shard.holds(r.run) {
                return Err(err(
                    file,
                    format!("run {} does not belong to shard {}", r.run, p.shard),
                ));
            }
            if run_seed(p.seed, r.run) != Some(r.seed) {
                return Err(err(
                    file,
                    format!(
                        "run {} has seed {}, not {} + {}",
                        r.run, r.seed, p.seed, r.run
                    ),
                ));
            }
            if let Some(other) = owner[i] {
                let also = &parts[other].0;
                let reason = if other == n {
                    format!("run {} is in it twice", r.run)
                } else {
                    format!("run {} is also in {also} (overlapping shards)", r.run)
                };
                return Err(err(file, reason));
            }
            owner[i] = Some(n);
            records[i] = Some(r.clone());
        }
    }
    let missing: Vec<usize> = (0..runs).filter(|&i| records[i].is_none()).collect();
    if let Some(&m) = missing.first() {
        let shown: Vec<String> = missing.iter().take(8).map(usize::to_string).collect();
        let more = if missing.len() > 8 { ", …" } else { "" };
        let have: Vec<String> = parts.iter().map(|(_, p)| p.shard.to_string()).collect();
        return Err(err(
            "PARTS",
            format!(
                "{} of {runs} runs missing (run {}{more}; shard {} of {} lacks run {m}): the \
                 parts given are shards {}",
                missing.len(),
                shown.join(", "),
                m as u64 % first.shard.n + 1,
                first.shard.n,
                have.join(", ")
            ),
        ));
    }
    Ok((first.clone(), records.into_iter().flatten().collect()))
}

fn pointer(dotted: &str) -> String {
    dotted.split('.').map(|k| format!("/{k}")).collect()
}

/// Display unit of a metric: symbol and factor from SI.
fn display(metric: &str) -> (&'static str, f64) {
    match metric {
        m if m.ends_with("_m") => ("µm", 1e6),
        m if m.ends_with("_a") => ("A", 1.0),
        m if m.ends_with("_s") => ("s", 1.0),
        "motor_starts_per_hour" => ("starts/h", 1.0),
        _ => ("", 1.0),
    }
}

/// A metric's name without its unit suffix (`_m`, `_a`, `_s`).
fn stem(metric: &str) -> &str {
    ["_m", "_a", "_s"]
        .iter()
        .find_map(|u| metric.strip_suffix(u))
        .unwrap_or(metric)
}

/// ` µm` after a number (nothing for a bare count).
fn unit_suffix(sym: &str) -> String {
    if sym.is_empty() {
        String::new()
    } else {
        format!(" {sym}")
    }
}

/// What a metric is, for plot titles.
fn describe(metric: &str) -> &'static str {
    match metric {
        "focus_error_true_max_m" => "true focus error (y, z), each run's max",
        "servo_error_max_m" => "servo error of the worst jack, each run's max",
        "motor_starts_per_hour" => "motor starts per hour, worst jack",
        "peak_current_a" => "peak armature current, worst drive",
        "feed_settle_s" => "time the feed change (feed 1 to 2) took to settle",
        _ => "trips (interlock events and watchdog trips)",
    }
}

/// The histogram of `metric` over `records`: a step line of the counts in equal bins over the
/// runs' range (`⌈√n⌉` bins, 5..40), markers at p50 and p99, and `limit` (SI) as a vertical
/// reference line where one applies.
pub fn histogram(records: &[RunRecord], metric: &str, limit: Option<(f64, &str)>) -> PlotSpec {
    let v = sorted_values(records, metric);
    let (sym, k) = display(metric);
    let x: Vec<f64> = v.iter().map(|a| a * k).collect();
    let (lo, hi) = match (x.first(), x.last()) {
        (Some(&a), Some(&b)) => (a, b),
        _ => (0.0, 1.0),
    };
    let integer = metric == "trips";
    let max_bins = ((x.len() as f64).sqrt().ceil() as usize).clamp(5, 40);
    // Whole-number metrics get bins of whole numbers; a range of zero width (every run
    // alike) still gets a visible bar, between empty ones.
    let (lo, width, bins) = if hi > lo {
        if integer {
            let w = ((hi - lo + 1.0) / max_bins as f64).ceil().max(1.0);
            (lo - 0.5, w, ((hi - lo + 1.0) / w).ceil() as usize)
        } else {
            (lo, (hi - lo) / max_bins as f64, max_bins)
        }
    } else if integer {
        (lo - 0.5, 1.0, 5)
    } else {
        let w = (lo.abs() * 0.02).max(1e-9);
        (lo - 2.5 * w, w, 5)
    };
    let mut counts = vec![0u64; bins];
    for a in &x {
        let i = (((a - lo) / width).floor().max(0.0) as usize).min(bins - 1);
        counts[i] += 1;
    }
    // The steps, with an empty bin's width of axis either side (and out to the limit), so
    // that neither the first bar nor the limit sits on the frame.
    let end = lo + width * bins as f64;
    let (from, to) = match limit {
        Some((l, _)) => ((l * k).min(lo) - width, (l * k).max(end) + width),
        // counts start at zero: no negative axis
        None if integer => (lo.max(-0.5), end + width),
        None => (lo - width, end + width),
    };
    let mut steps = vec![(from, 0.0), (lo, 0.0)];
    for (i, c) in counts.iter().enumerate() {
        let a = lo + width * i as f64;
        steps.push((a, *c as f64));
        steps.push((a + width, *c as f64));
    }
    steps.push((end, 0.0));
    steps.push((to, 0.0));
    let top = counts.iter().copied().max().unwrap_or(1) as f64;
    let mut lines = vec![Line::new(format!("{} runs", x.len()), steps)];
    if let Some((l, label)) = limit {
        lines.push(
            Line::new(
                format!("{label} ({} {sym})", short_number(l * k)),
                vec![(l * k, 0.0), (l * k, top * 1.05)],
            )
            .styled(LineStyle::Dashed),
        );
    }
    let markers = [("p50", 50), ("p99", 99)]
        .iter()
        .filter_map(|(name, p)| {
            nearest_rank(&x, *p).map(|q| Marker {
                x: q,
                label: format!("{name} = {}{}", short_number(q), unit_suffix(sym)),
            })
        })
        .collect();
    let unit = if sym.is_empty() {
        String::new()
    } else {
        format!(" [{sym}]")
    };
    PlotSpec {
        file: format!("histogram_{}", stem(metric)),
        title: format!("Campaign of {} runs: {}", x.len(), describe(metric)),
        x_label: format!("{}{unit}", stem(metric).replace('_', " ")),
        panels: vec![Panel {
            y_range: Some((0.0, top * 1.12 + 0.5)),
            ..Panel::lines("runs", lines)
        }],
        markers,
    }
}

/// Columns of the campaign's CSV (one row per run).
pub const CSV_COLUMNS: [&str; 11] = [
    "run",
    "seed",
    "passed",
    "focus_error_true_max_m",
    "servo_error_max_m",
    "motor_starts_per_hour",
    "peak_current_a",
    "feed_settle_s",
    "interlock_events",
    "watchdog_trips",
    "checks_failed",
];

/// The runs as a series, one row per run (missing figures as NaN, written empty).
pub fn runs_series(records: &[RunRecord]) -> TimeSeries {
    let mut s = TimeSeries::new(&CSV_COLUMNS);
    for r in records {
        s.push(vec![
            r.run as f64,
            r.seed as f64,
            f64::from(u8::from(r.passed)),
            r.focus_error_true_max_m,
            r.servo_error_max_m.unwrap_or(f64::NAN),
            r.motor_starts_per_hour,
            r.peak_current_a,
            r.feed_settle_s.unwrap_or(f64::NAN),
            r.interlock_events as f64,
            r.watchdog_trips as f64,
            r.checks_failed.len() as f64,
        ]);
    }
    s
}

/// What [`summarize`] needs besides the records.
#[derive(Clone, Debug)]
pub struct SummaryConfig {
    /// The plant's name (`ideal`, `realistic`).
    pub plant: String,
    /// The campaign's base seed.
    pub seed: u64,
    /// Table 1's linear accuracy as the parameters give it \[m\] (the track check's limit).
    pub accuracy_m: f64,
    /// Wall-clock time of the campaign (or of its parts, summed) \[s\].
    pub wall_s: f64,
    /// CPU time of its runs \[s\].
    pub cpu_s: Option<f64>,
}

/// The campaign as one [`Outcome`] named `campaign`: the verdict's checks, the figures
/// (`runs`, `runs_passed`, `seed`, `percentiles` of every [`METRICS`] entry, `spurious_trips`,
/// …), the runs as the series `runs` and one histogram per metric.
pub fn summarize(records: &[RunRecord], cfg: &SummaryConfig) -> Outcome {
    let n = records.len();
    let passed = records.iter().filter(|r| r.passed).count();
    let spurious: u64 = records.iter().map(RunRecord::trips).sum();
    let tripped: Vec<&RunRecord> = records.iter().filter(|r| r.trips() > 0).collect();
    let focus = sorted_values(records, "focus_error_true_max_m");
    let p99 = nearest_rank(&focus, 99).unwrap_or(f64::INFINITY);
    let within = focus.iter().filter(|&&f| f <= cfg.accuracy_m).count();
    let worst = records.iter().max_by(|a, b| {
        a.focus_error_true_max_m
            .total_cmp(&b.focus_error_true_max_m)
    });
    let trips_why = match tripped.first() {
        None => String::new(),
        Some(r) => format!(
            "{} of {n} runs tripped; first: run {} (seed {}), {} interlock events, {} watchdog \
             trips (srp track --plant {} --seed {} shows it)",
            tripped.len(),
            r.run,
            r.seed,
            r.interlock_events,
            r.watchdog_trips,
            cfg.plant,
            r.seed
        ),
    };
    let focus_why = match worst {
        Some(w) => format!(
            "{within} of {n} runs within Table 1; the worst: run {} (seed {}) at {} µm",
            w.run,
            w.seed,
            short_number(w.focus_error_true_max_m * 1e6)
        ),
        None => "no runs".into(),
    };
    let checks = vec![
        Check::at_most(
            "spurious trips over all runs (interlock events, watchdog trips)",
            spurious as f64,
            0.0,
        )
        .why(trips_why),
        Check::at_most(
            "true focus error, 99th percentile of the runs' max [m] (Table 1)",
            p99,
            cfg.accuracy_m,
        )
        .why(focus_why),
    ];
    let mut failed_checks: Vec<(String, u64)> = Vec::new();
    for r in records {
        for c in &r.checks_failed {
            match failed_checks.iter_mut().find(|(k, _)| k == c) {
                Some((_, m)) => *m += 1,
                None => failed_checks.push((c.clone(), 1)),
            }
        }
    }
    let pct: serde_json::Map<String, Value> = METRICS
        .iter()
        .map(|m| ((*m).to_string(), percentiles(records, m)))
        .collect();
    let sim: f64 = records.iter().map(|r| r.sim_s).sum();
    let note = if cfg.plant == "ideal" {
        "the ideal plant has no tolerances and no noise: on clean links every run is the same \
         pass; use --plant realistic for the spread between the jacks, wind and survey error"
    } else {
        "each run draws its own jack spread, gusts, survey error and transducer noise"
    };
    let mut out = Outcome::new("campaign", checks)
        .timed(sim, cfg.wall_s)
        .cpu(cfg.cpu_s)
        .figure("plant", cfg.plant.as_str())
        .figure("seed", cfg.seed)
        .figure("seed_rule", "run i (0-based) uses seed + i")
        .figure("runs", n as u64)
        .figure("runs_passed", passed as u64)
        .figure("runs_failed", (n - passed) as u64)
        .figure("spurious_trips", spurious)
        .figure("runs_with_trips", tripped.len() as u64)
        .figure("runs_within_table1", within as u64)
        .figure("linear_accuracy_m", cfg.accuracy_m)
        .figure("percentile_method", "nearest rank")
        .figure("percentiles", Value::Object(pct))
        .figure(
            "track_checks_failed",
            failed_checks
                .iter()
                .map(|(k, m)| json!({"check": k, "runs": m}))
                .collect::<Vec<_>>(),
        )
        .figure("note", note);
    out.series.push(("runs".into(), runs_series(records)));
    out.plots = METRICS
        .iter()
        .map(|m| {
            let limit = (*m == "focus_error_true_max_m").then_some((cfg.accuracy_m, "Table 1"));
            histogram(records, m, limit)
        })
        .collect();
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use plant_sim::assembly::PlantProfile;

    fn record(run: u64, focus: f64) -> RunRecord {
        RunRecord {
            run,
            seed: 10 + run,
            passed: true,
            focus_error_true_max_m: focus,
            servo_error_max_m: Some(1e-6),
            motor_starts_per_hour: 30.0,
            peak_current_a: 2.0,
            feed_settle_s: Some(40.0),
            interlock_events: 0,
            watchdog_trips: 0,
            checks_failed: Vec::new(),
            sim_s: 699.0,
        }
    }

    #[test]
    fn nearest_rank_is_one_of_the_values() {
        let v: Vec<f64> = (1..=200).map(f64::from).collect();
        assert_eq!(nearest_rank(&v, 50), Some(100.0));
        assert_eq!(nearest_rank(&v, 90), Some(180.0));
        assert_eq!(nearest_rank(&v, 99), Some(198.0));
        assert_eq!(nearest_rank(&v, 100), Some(200.0));
        // Few runs: p99 of 6 is the 6th (the maximum), p50 the 3rd.
        let w = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0];
        assert_eq!(nearest_rank(&w, 99), Some(6.0));
        assert_eq!(nearest_rank(&w, 50), Some(3.0));
        assert_eq!(nearest_rank(&[], 50), None);
    }

    #[test]
    fn shards_split_the_runs_round_robin() {
        let s = Shard::parse("2/3").unwrap();
        assert_eq!(s.runs(8), vec![1, 4, 7]);
        let all: Vec<u64> = (1..=3).flat_map(|k| Shard { k, n: 3 }.runs(8)).collect();
        assert_eq!(all.len(), 8);
        for bad in ["0/3", "4/3", "3", "a/b", "1/0", "-1/2", ""] {
            assert!(Shard::parse(bad).is_err(), "{bad}");
        }
    }

    fn part(shard: Shard, records: &[RunRecord]) -> Part {
        Part {
            format: PART_FORMAT.into(),
            seed: 10,
            runs: 5,
            shard,
            options: json!({"plant": "realistic", "duration_s": null}),
            wall_s: 1.0,
            cpu_s: None,
            records: records
                .iter()
                .filter(|r| shard.holds(r.run))
                .cloned()
                .collect(),
        }
    }

    #[test]
    fn merge_refuses_parts_that_do_not_belong_together() {
        let all: Vec<RunRecord> = (0..5).map(|i| record(i, 1e-5 * (i + 1) as f64)).collect();
        let a = part(Shard { k: 1, n: 2 }, &all);
        let b = part(Shard { k: 2, n: 2 }, &all);
        let (_, merged) = merge(&[("b".into(), b.clone()), ("a".into(), a.clone())]).unwrap();
        assert_eq!(merged, all);
        // missing
        let e = merge(&[("a".into(), a.clone())]).unwrap_err();
        assert!(e.reason.contains("2 of 5 runs missing"), "{e}");
        // overlapping
        let e = merge(&[
            ("a".into(), a.clone()),
            ("b".into(), b.clone()),
            ("a2".into(), a.clone()),
        ])
        .unwrap_err();
        assert_eq!(e.file, "a2");
        assert!(e.reason.contains("also in a"), "{e}");
        // different options and seeds
        let mut c = b.clone();
        c.options["plant"] = "ideal".into();
        let e = merge(&[("a".into(), a.clone()), ("c".into(), c)]).unwrap_err();
        assert_eq!(e.file, "c");
        assert!(e.reason.contains("option plant differs"), "{e}");
        let mut d = b.clone();
        d.seed = 11;
        let e = merge(&[("a".into(), a.clone()), ("d".into(), d)]).unwrap_err();
        assert!(e.reason.contains("seed 11"), "{e}");
        // a record in the wrong shard
        let mut w = b;
        w.records.push(all[0].clone());
        let e = merge(&[("w".into(), w)]).unwrap_err();
        assert!(e.reason.contains("does not belong"), "{e}");
    }

    #[test]
    fn the_verdict_is_the_p99_of_the_focus_error_and_no_trip() {
        let mut rs: Vec<RunRecord> = (0..100).map(|i| record(i, 1e-6 * i as f64)).collect();
        let cfg = SummaryConfig {
            plant: "realistic".into(),
            seed: 10,
            accuracy_m: 98.5e-6,
            wall_s: 1.0,
            cpu_s: None,
        };
        // p99 of 0..99 µm is the 99th value, 98 µm: within 98.5 µm.
        let o = summarize(&rs, &cfg);
        assert!(o.passed, "{:?}", o.failures());
        assert_eq!(
            o.figures["percentiles"]["focus_error_true_max_m"]["p99"],
            98e-6
        );
        rs[3].interlock_events = 2;
        let o = summarize(&rs, &cfg);
        assert!(!o.passed);
        assert_eq!(o.figures["spurious_trips"], 2);
        assert_eq!(o.plots.len(), METRICS.len());
        assert_eq!(o.series[0].1.rows.len(), 100);
    }

    #[test]
    fn a_run_is_reproduced_by_its_seed_alone_and_other_seeds_differ() {
        let opts = Options {
            plant: PlantProfile::Realistic,
            ..Options::default()
        };
        // Runs 0 and 1 of base seed 7 in parallel; run 1 again alone, as shard 2/2 would.
        let batch = run_many(&opts, 7, &[0, 1], &|| {}).unwrap();
        let again = run_one(&opts, 7, 1).unwrap();
        assert_eq!(batch.records[1], again);
        assert_eq!(again.seed, 8);
        assert_ne!(
            batch.records[0].focus_error_true_max_m.to_bits(),
            batch.records[1].focus_error_true_max_m.to_bits()
        );
        assert!(batch.records[0].feed_settle_s.is_some());
        assert!(batch.records[0].servo_error_max_m.is_some());
        // the realistic pass fails its Table 1 checks today (lateral x from the kinematics)
        assert!(!batch.records[0].passed);
        assert!(!batch.records[0].checks_failed.is_empty());
    }
}
