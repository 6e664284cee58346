//! `sensitivity`: one-at-a-time variations of the plant's parameters, each by `±v` (default
//! ±20 %), and what each changes: the linear analysis' figures (what `srp paper` reports: the
//! rate loop's −3 dB bandwidth and resonance, the position loop's bandwidth, gain and phase
//! margins and the 2 % settling of Fig. 11's 0.1 mm step) and the default track pass's true
//! focus error.
//!
//! **Which parameters.** Every numeric leaf of the article's parameters (`article.toml`) and of
//! the assembly's (`assembly.toml`), enumerated from the parsed TOML, so that a new key is
//! varied with no list to update ([`parameters`]). Left out, each with its reason in
//! [`Skipped`] (and in the summary's `skipped`):
//!
//! - the controller's own constants (Kp, the 20 ms scan: [`Options`] keeps them in the
//!   firmware's settings, and `--params` refuses an edit of them; the caller names them, with
//!   the settings key that holds them). The sensitivity is of the plant; the controller stays
//!   as given, and does not know of the change;
//! - what is not a property of the plant: the simulation's sub-steps and seed, the article's
//!   identification sample time, the DAC volt's scale (this project's convention; the
//!   amplifier's gain is varied), Table 1's accuracies (the limits the checks compare with),
//!   the travel limits,
//!   switch and end-stop positions, the home switch's window, the value a faulty transducer
//!   reads;
//! - what a relative change cannot vary: booleans (switch positions of the model), strings,
//!   integers, values of zero, lists (attachment points and centres are coordinates, not
//!   magnitudes; a count of universal joints is a count);
//! - on the ideal plant, every `[realistic]` table (the ideal plant ignores them).
//!
//! **How a parameter is varied.** As a `--params` or `--assembly` file would vary it: the
//! parameters as their TOML table, one leaf multiplied by `1 ± v`, the text parsed and
//! validated by [`Params::from_toml_str`] or [`AssemblyParams::from_toml_str`] (and the
//! assembly validated against a varied article). A value they refuse is recorded as invalid,
//! with the reason, and the study goes on.
//!
//! **Each variation** is the linear analysis of the varied article parameters (for the
//! analysis axis, as `srp paper`; the assembly's parameters do not enter it, so an assembly
//! variation has the unvaried analysis, by the analysis' signature) and one default track pass
//! ([`montecarlo::run_one`]) on the same plant and the same seed as the unvaried pass, so that
//! only the parameter changes. The passes run on rayon's pool.
//!
//! **Ranking.** By the larger of `|Δ focus error|` at `−v` and at `+v` (the default pass's
//! largest true focus error, y or z); ties keep the files' order; a parameter with neither
//! side valid ranks last.
//!
//! **Verdict** ([`summarize`]): the unvaried pass passes every track check; no valid
//! variation makes the default pass fail a track check (Table 1's accuracies, no trip, the
//! feed change's time, …); no valid variation makes the linear position loop unstable. The
//! invalid variations are reported, not judged.

use rayon::prelude::*;
use serde::Serialize;
use serde_json::{json, Value};

use super::montecarlo::{self, RunRecord};
use super::short_number;
use crate::report::Check;
use crate::scenario::outcome::{BarRow, Bars, Panel, PlotSpec};
use crate::scenario::{Options, Outcome, ScenarioError};
use plant_sim::analysis::{position_loop_figures, rate_loop_figures, STEP_SIZES_M};
use plant_sim::assembly::{AssemblyParams, PlantProfile};
use plant_sim::position_loop::PositionLoop;
use plant_sim::rate_loop::{rate_loop, RateLoopOptions};
use plant_sim::Params;

/// The relative variation when none is given (±20 %).
pub const DEFAULT_VARIATION: f64 = 0.2;

/// The largest relative variation (a positive value stays positive at `1 − v`).
pub const MAX_VARIATION: f64 = 0.9;

/// The step whose 2 % settling time is reported: Fig. 11's 0.1 mm, without the demand limits.
pub const SETTLING_STEP_M: f64 = STEP_SIZES_M[1];

/// The figures whose change is reported, as keyed in the JSON and the CSV.
pub const FIGURES: [&str; 7] = [
    "rate_bandwidth_hz",
    "rate_resonance_hz",
    "position_bandwidth_hz",
    "gain_margin_db",
    "phase_margin_deg",
    "settling_s",
    "focus_error_true_max_m",
];

/// The figure the ranking is by.
pub const RANKED_BY: &str = "focus_error_true_max_m";

/// Rows of a tornado chart at most.
pub const TORNADO_ROWS: usize = 20;

/// Which file a parameter is in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Source {
    /// `article.toml` (`--params`).
    Article,
    /// `assembly.toml` (`--assembly`).
    Assembly,
}

impl Source {
    /// Its name in the summary and the CSV.
    pub fn name(self) -> &'static str {
        match self {
            Source::Article => "article",
            Source::Assembly => "assembly",
        }
    }
}

/// A parameter that is varied: its file, its dotted key and its unvaried value.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Parameter {
    /// The file it is in.
    pub source: Source,
    /// Its dotted key in that file (`motor.torque_constant_n_m_per_a`).
    pub key: String,
    /// Its unvaried value.
    pub base: f64,
}

/// A parameter that is not varied, and why.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Skipped {
    /// The file it is in.
    pub source: Source,
    /// Its dotted key.
    pub key: String,
    /// Why it is left out.
    pub reason: String,
}

/// Article entries left out by name, with the reason.
pub const SKIP_ARTICLE: [(&str, &str); 4] = [
    (
        "loops.rate_sample_s",
        "the sample time of the article's identification, not of the plant",
    ),
    (
        "positioner.linear_accuracy_m",
        "a Table 1 specification: the limit the checks compare with",
    ),
    (
        "positioner.rotation_accuracy_deg",
        "a Table 1 specification: the limit the checks compare with",
    ),
    (
        "hil.dac_rad_per_s_per_v",
        "this project's convention for what a DAC volt commands (the resolver scale), \
         not a number of the article; amplifier.gain_v_per_v varies the drive's gain",
    ),
];

/// Assembly keys left out by name or by prefix (ending in `.`), with the reason.
pub const SKIP_ASSEMBLY: [(&str, &str); 6] = [
    ("simulation.", "a simulation sub-step or seed"),
    ("limits.", "a switch or end-stop position"),
    ("rotation.soft_min_deg", "a soft travel limit"),
    ("rotation.soft_max_deg", "a soft travel limit"),
    ("rotation.home_window_deg", "the home switch's window"),
    (
        "realistic.compliance.universal_joints_per_jack",
        "a count of parts",
    ),
];

/// Why `key` of `source` is left out by its name (`None`: it is varied if it is a number).
fn skip_reason(
    source: Source,
    key: &str,
    plant: PlantProfile,
    controller_owned: &[(&str, &str)],
) -> Option<String> {
    match source {
        Source::Article => {
            if let Some((_, setting)) = controller_owned.iter().find(|(k, _)| *k == key) {
                return Some(format!(
                    "a setting of the controller in the loop (`{setting}` of a --settings \
                     file), not of the plant"
                ));
            }
            if key.ends_with("_travel_min_m") || key.ends_with("_travel_max_m") {
                return Some("a travel limit (where the soft limits and switches sit)".into());
            }
            SKIP_ARTICLE
                .iter()
                .find(|(k, _)| *k == key)
                .map(|(_, r)| (*r).to_string())
        }
        Source::Assembly => {
            if plant == PlantProfile::Ideal && key.starts_with("realistic.") {
                return Some("the ideal plant ignores every [realistic] table".into());
            }
            if key.ends_with(".out_of_range_value") {
                return Some("the value a faulty transducer reads".into());
            }
            SKIP_ASSEMBLY
                .iter()
                .find(|(k, _)| {
                    if k.ends_with('.') {
                        key.starts_with(k)
                    } else {
                        key == *k
                    }
                })
                .map(|(_, r)| (*r).to_string())
        }
    }
}

/// The parameters as their TOML table (what a `--params` / `--assembly` file holds).
fn table_of<T: Serialize>(source: Source, value: &T) -> Result<toml::Table, String> {
    toml::Table::try_from(value).map_err(|e| format!("{} parameters: {e}", source.name()))
}

/// The parameters of `opts` that are varied, and those left out with the reason, each in its
/// file's order (article first). `controller_owned` names the article entries the controller
/// holds as its settings, with the settings key of each (srp's `--params` refuses them).
pub fn parameters(
    opts: &Options,
    controller_owned: &[(&str, &str)],
) -> Result<(Vec<Parameter>, Vec<Skipped>), String> {
    let mut varied = Vec::new();
    let mut skipped = Vec::new();
    let tables = [
        (Source::Article, table_of(Source::Article, &opts.article)?),
        (
            Source::Assembly,
            table_of(Source::Assembly, &opts.assembly)?,
        ),
    ];
    for (source, table) in &tables {
        for (key, value) in plant_sim::params::toml_leaves(table) {
            let reason = match (
                skip_reason(*source, &key, opts.plant, controller_owned),
                value,
            ) {
                (Some(r), _) => Some(r),
                (None, toml::Value::Float(v)) if *v == 0.0 => {
                    Some("zero: a relative variation leaves it unchanged".into())
                }
                (None, toml::Value::Float(v)) => {
                    varied.push(Parameter {
                        source: *source,
                        key: key.clone(),
                        base: *v,
                    });
                    None
                }
                (None, toml::Value::Integer(_)) => Some("an integer (a count or a seed)".into()),
                (None, toml::Value::Boolean(_)) => {
                    Some("a switch of the model (true or false)".into())
                }
                (None, toml::Value::Array(_)) => Some(
                    "a list (coordinates of points: a relative change of one moves a point, \
                     it is not a tolerance)"
                        .into(),
                ),
                (None, _) => Some("not a number".into()),
            };
            if let Some(reason) = reason {
                skipped.push(Skipped {
                    source: *source,
                    key,
                    reason,
                });
            }
        }
    }
    Ok((varied, skipped))
}

/// Set the leaf `key` of `table` to the float `value` (false if there is no such leaf).
fn set_leaf(table: &mut toml::Table, key: &str, value: f64) -> bool {
    let parts: Vec<&str> = key.split('.').collect();
    let Some((last, path)) = parts.split_last() else {
        return false;
    };
    let mut t = table;
    for p in path {
        match t.get_mut(*p).and_then(toml::Value::as_table_mut) {
            Some(sub) => t = sub,
            None => return false,
        }
    }
    match t.get_mut(*last) {
        Some(v @ toml::Value::Float(_)) => {
            *v = toml::Value::Float(value);
            true
        }
        _ => false,
    }
}

/// `opts` with parameter `p` at `value`, through the parameter files' own parsing and
/// validation (`Err`: the reason the varied value is refused).
pub fn vary(opts: &Options, p: &Parameter, value: f64) -> Result<Options, String> {
    match p.source {
        Source::Article => {
            let mut t = table_of(p.source, &opts.article)?;
            if !set_leaf(&mut t, &p.key, value) {
                return Err(format!("{}: not a number of article.toml", p.key));
            }
            let text = toml::to_string(&t).map_err(|e| e.to_string())?;
            let article = Params::from_toml_str(&text).map_err(|e| e.to_string())?;
            opts.assembly
                .validate(&article)
                .map_err(|e| format!("the assembly with it: {e}"))?;
            Ok(Options {
                article,
                ..opts.clone()
            })
        }
        Source::Assembly => {
            let mut t = table_of(p.source, &opts.assembly)?;
            if !set_leaf(&mut t, &p.key, value) {
                return Err(format!("{}: not a number of assembly.toml", p.key));
            }
            let text = toml::to_string(&t).map_err(|e| e.to_string())?;
            let assembly =
                AssemblyParams::from_toml_str(&text, &opts.article).map_err(|e| e.to_string())?;
            Ok(Options {
                assembly,
                ..opts.clone()
            })
        }
    }
}

/// The linear analysis' figures of a parameter set (the analysis axis, as `srp paper`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Linear {
    /// Rate loop, first fall through −3 dB \[Hz\].
    pub rate_bandwidth_hz: Option<f64>,
    /// Rate loop, largest peak of |H| in 1-100 Hz \[Hz\].
    pub rate_resonance_hz: Option<f64>,
    /// Closed position loop, −3 dB \[Hz\].
    pub position_bandwidth_hz: Option<f64>,
    /// Position loop gain margin \[dB\].
    pub gain_margin_db: Option<f64>,
    /// Position loop phase margin \[deg\].
    pub phase_margin_deg: Option<f64>,
    /// 2 % settling of the [`SETTLING_STEP_M`] step, no demand limits \[s\].
    pub settling_s: Option<f64>,
    /// Largest closed-loop pole modulus of the position loop (< 1: stable).
    pub spectral_radius: f64,
}

/// The linear figures of `article` (rate loop as Fig. 7, position loop as Fig. 10, 11).
pub fn linear(article: &Params) -> Linear {
    let axis = article.hil.analysis_axis;
    let rate = rate_loop_figures(&rate_loop(article, axis, RateLoopOptions::default()));
    let pl = PositionLoop::article(article);
    let pos = position_loop_figures(article, &pl);
    let settling_s = pos
        .steps
        .iter()
        .find(|s| !s.limited && (s.size_m - SETTLING_STEP_M).abs() < 1e-12)
        .and_then(|s| s.settling_s);
    Linear {
        rate_bandwidth_hz: rate.bandwidth_hz,
        rate_resonance_hz: rate.resonance_hz,
        position_bandwidth_hz: pos.bandwidth_hz,
        gain_margin_db: pos.gain_margin_db,
        phase_margin_deg: pos.phase_margin_deg,
        settling_s,
        spectral_radius: pos.spectral_radius,
    }
}

/// The figures of one parameter set: the linear analysis and the default pass.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Figures {
    /// The linear analysis.
    pub linear: Linear,
    /// The default track pass (as a campaign run: run 0 on the study's seed).
    pub pass: RunRecord,
}

impl Figures {
    /// The value of figure `name` (one of [`FIGURES`]); `None` where there is none.
    pub fn get(&self, name: &str) -> Option<f64> {
        let l = &self.linear;
        match name {
            "rate_bandwidth_hz" => l.rate_bandwidth_hz,
            "rate_resonance_hz" => l.rate_resonance_hz,
            "position_bandwidth_hz" => l.position_bandwidth_hz,
            "gain_margin_db" => l.gain_margin_db,
            "phase_margin_deg" => l.phase_margin_deg,
            "settling_s" => l.settling_s,
            "focus_error_true_max_m" => Some(self.pass.focus_error_true_max_m),
            _ => None,
        }
    }
}

/// One side of a parameter's variation.
#[derive(Clone, Debug, PartialEq)]
pub struct Case {
    /// The factor applied, `1 − v` or `1 + v`.
    pub factor: f64,
    /// The varied value.
    pub value: f64,
    /// Its figures, or why the value was refused or the pass could not run.
    pub result: Result<Figures, String>,
}

/// A parameter and its two variations.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    /// The parameter.
    pub parameter: Parameter,
    /// At `1 − v`.
    pub low: Case,
    /// At `1 + v`.
    pub high: Case,
}

impl Row {
    /// The change of figure `name` at `case` from `base` (`None`: the case is invalid or a
    /// figure is missing on either side).
    pub fn delta(case: &Case, base: &Figures, name: &str) -> Option<f64> {
        let f = case.result.as_ref().ok()?;
        Some(f.get(name)? - base.get(name)?)
    }

    /// The larger `|Δ|` of figure `name` over the valid sides (`None`: neither has one).
    pub fn score(&self, base: &Figures, name: &str) -> Option<f64> {
        [&self.low, &self.high]
            .into_iter()
            .filter_map(|c| Self::delta(c, base, name))
            .filter(|d| d.is_finite())
            .map(f64::abs)
            .reduce(f64::max)
    }
}

/// A finished study.
#[derive(Clone, Debug, PartialEq)]
pub struct Study {
    /// The relative variation `v`.
    pub variation: f64,
    /// The seed of every pass.
    pub seed: u64,
    /// The plant.
    pub plant: PlantProfile,
    /// The unvaried figures.
    pub base: Figures,
    /// The varied parameters, ranked ([`rank`]).
    pub rows: Vec<Row>,
    /// What was left out.
    pub skipped: Vec<Skipped>,
    /// CPU time of the passes' threads, summed \[s\] (`None` where the platform does not say).
    pub cpu_s: Option<f64>,
}

/// Sort `rows` by the larger `|Δ|` of [`RANKED_BY`], largest first; ties keep their order, and
/// rows without a valid side go last.
pub fn rank(rows: &mut [Row], base: &Figures) {
    rows.sort_by(|a, b| {
        let (x, y) = (a.score(base, RANKED_BY), b.score(base, RANKED_BY));
        y.unwrap_or(-1.0).total_cmp(&x.unwrap_or(-1.0))
    });
}

/// Why a case has no figures.
enum NoFigures {
    /// The parameter files' validation refused the varied value (a finding: kept).
    Refused(String),
    /// The pass could not complete.
    Failed(ScenarioError),
}

/// The figures of `opts` (`linear`: the analysis when it is already known).
fn figures(
    opts: &Options,
    seed: u64,
    linear_known: Option<&Linear>,
) -> Result<Figures, ScenarioError> {
    let linear = linear_known
        .cloned()
        .unwrap_or_else(|| linear(&opts.article));
    let pass = montecarlo::run_one(opts, seed, 0)?;
    Ok(Figures { linear, pass })
}

/// Vary each of `params` by `±variation` (0 < v ≤ [`MAX_VARIATION`]) around `opts`, every pass
/// on `seed`, in parallel on rayon's pool; `done` is called as each pass ends (`1 + 2 ×
/// params` in all). `Err` only if the unvaried pass cannot run; a varied one that cannot is
/// recorded in its [`Case`].
pub fn run(
    opts: &Options,
    params: &[Parameter],
    skipped: Vec<Skipped>,
    variation: f64,
    done: &(dyn Fn() + Sync),
) -> Result<Study, ScenarioError> {
    if !(variation > 0.0 && variation <= MAX_VARIATION) {
        return Err(ScenarioError::BadOption(
            "variation",
            format!("{variation}: expected a fraction in (0, {MAX_VARIATION}]"),
        ));
    }
    let seed = opts.seed;
    let base_linear = linear(&opts.article);
    // Job 0 is the unvaried pass; job 1 + 2i + s is parameter i at side s (0 low, 1 high).
    let factors = [1.0 - variation, 1.0 + variation];
    let jobs: Vec<Option<(usize, usize)>> = std::iter::once(None)
        .chain((0..params.len()).flat_map(|i| [Some((i, 0)), Some((i, 1))]))
        .collect();
    // A varied value refused by the files' validation is a finding (kept as its reason); a run
    // that cannot complete is kept as the error, which ends the study if it is the unvaried.
    let out: Vec<(Result<Figures, NoFigures>, Option<f64>)> = jobs
        .par_iter()
        .map(|job| {
            let cpu0 = crate::cputime::thread_cpu_s();
            let r = match job {
                None => figures(opts, seed, Some(&base_linear)).map_err(NoFigures::Failed),
                Some((i, s)) => {
                    let p = &params[*i];
                    vary(opts, p, p.base * factors[*s])
                        .map_err(NoFigures::Refused)
                        .and_then(|o| {
                            let known = (p.source == Source::Assembly).then_some(&base_linear);
                            figures(&o, seed, known).map_err(NoFigures::Failed)
                        })
                }
            };
            let cpu = crate::cputime::thread_cpu_s().zip(cpu0).map(|(b, a)| b - a);
            done();
            (r, cpu)
        })
        .collect();
    let cpu_s = out.iter().map(|(_, c)| *c).sum::<Option<f64>>();
    let mut results = out.into_iter().map(|(r, _)| r);
    let base = match results.next() {
        Some(Ok(b)) => b,
        Some(Err(NoFigures::Failed(e))) => return Err(e),
        Some(Err(NoFigures::Refused(why))) => return Err(ScenarioError::BadOption("params", why)),
        None => {
            return Err(ScenarioError::BadOption(
                "params",
                "no unvaried pass".into(),
            ))
        }
    };
    let mut results = results.map(|r| {
        r.map_err(|e| match e {
            NoFigures::Refused(why) => why,
            NoFigures::Failed(e) => format!("the pass could not complete: {e}"),
        })
    });
    let mut rows = Vec::with_capacity(params.len());
    for p in params {
        let (Some(lo), Some(hi)) = (results.next(), results.next()) else {
            break;
        };
        let case = |s: usize, result| Case {
            factor: factors[s],
            value: p.base * factors[s],
            result,
        };
        rows.push(Row {
            parameter: p.clone(),
            low: case(0, lo),
            high: case(1, hi),
        });
    }
    rank(&mut rows, &base);
    Ok(Study {
        variation,
        seed,
        plant: opts.plant,
        base,
        rows,
        skipped,
        cpu_s,
    })
}

/// How a figure is shown: its unit symbol and the factor from SI.
pub fn display(name: &str) -> (&'static str, f64) {
    match name {
        "focus_error_true_max_m" => ("µm", 1e6),
        "gain_margin_db" => ("dB", 1.0),
        "phase_margin_deg" => ("deg", 1.0),
        "settling_s" => ("s", 1.0),
        _ => ("Hz", 1.0),
    }
}

/// What a figure is, in words.
pub fn describe(name: &str) -> &'static str {
    match name {
        "rate_bandwidth_hz" => "rate-loop -3 dB bandwidth",
        "rate_resonance_hz" => "rate-loop resonance",
        "position_bandwidth_hz" => "position-loop -3 dB bandwidth",
        "gain_margin_db" => "position-loop gain margin",
        "phase_margin_deg" => "position-loop phase margin",
        "settling_s" => "2 % settling of the 0.1 mm step",
        _ => "the default pass's true focus error (max of y, z)",
    }
}

/// `±v` as a percentage label (`-20 %`, `+20 %`).
pub fn side_label(variation: f64, high: bool) -> String {
    format!(
        "{}{} %",
        if high { "+" } else { "-" },
        short_number(variation * 100.0)
    )
}

/// One side of a row as JSON: the varied value, valid or the reason, the pass's verdict.
fn case_json(c: &Case) -> Value {
    match &c.result {
        Ok(f) => json!({
            "factor": c.factor,
            "value": c.value,
            "valid": true,
            "pass_passed": f.pass.passed,
            "checks_failed": f.pass.checks_failed,
            "spectral_radius": f.linear.spectral_radius,
        }),
        Err(why) => json!({
            "factor": c.factor,
            "value": c.value,
            "valid": false,
            "error": why,
        }),
    }
}

/// A row as the summary's `parameters` entry: `name`, `source`, `base`, `low` and `high`
/// (the varied values), `rank` (1-based), `deltas` (per figure `{low, high}`, null where
/// invalid), and `low_case` / `high_case` (validity, the pass's verdict).
pub fn row_json(rank: usize, r: &Row, base: &Figures) -> Value {
    let deltas: serde_json::Map<String, Value> = FIGURES
        .iter()
        .map(|f| {
            (
                (*f).to_string(),
                json!({
                    "low": Row::delta(&r.low, base, f),
                    "high": Row::delta(&r.high, base, f),
                }),
            )
        })
        .collect();
    json!({
        "name": r.parameter.key,
        "source": r.parameter.source.name(),
        "rank": rank,
        "base": r.parameter.base,
        "low": r.low.value,
        "high": r.high.value,
        "deltas": deltas,
        "low_case": case_json(&r.low),
        "high_case": case_json(&r.high),
    })
}

/// The unvaried figures as JSON.
fn base_json(b: &Figures) -> Value {
    let m: serde_json::Map<String, Value> = FIGURES
        .iter()
        .map(|f| ((*f).to_string(), b.get(f).into()))
        .collect();
    Value::Object(m)
}

/// A side's pass failed a track check (false where the side is invalid).
fn pass_fails(c: &Case) -> bool {
    c.result.as_ref().is_ok_and(|f| !f.pass.passed)
}

/// A tornado chart of figure `name`: the rows with the largest `|Δ|` of it (at most
/// [`TORNADO_ROWS`], those that change it at all), largest on top, a bar per side. For the
/// pass's focus error, a side whose pass fails a track check (a trip ends the tracking, and
/// its focus error dwarfs every other) is drawn to the end of the axis the passing sides
/// set, and its row's name says so with its value.
pub fn tornado(study: &Study, name: &str) -> PlotSpec {
    let (sym, k) = display(name);
    let mut rows: Vec<(&Row, f64)> = study
        .rows
        .iter()
        .filter_map(|r| r.score(&study.base, name).map(|s| (r, s)))
        .filter(|(_, s)| *s > 0.0)
        .collect();
    rows.sort_by(|a, b| b.1.total_cmp(&a.1));
    rows.truncate(TORNADO_ROWS);
    let clip = name == RANKED_BY;
    let reach = rows
        .iter()
        .flat_map(|(r, _)| [&r.low, &r.high])
        .filter(|c| !(clip && pass_fails(c)))
        .filter_map(|c| Row::delta(c, &study.base, name))
        .fold(0.0_f64, |a, d| a.max(d.abs() * k));
    let reach = if reach > 0.0 { reach * 1.1 } else { 1.0 };
    let bars: Vec<BarRow> = rows
        .iter()
        .map(|(r, _)| {
            let mut notes = Vec::new();
            let mut side = |c: &Case, high: bool| {
                let d = Row::delta(c, &study.base, name).map_or(0.0, |d| d * k);
                if clip && pass_fails(c) {
                    notes.push(format!(
                        "{}: pass fails, {}{}",
                        side_label(study.variation, high),
                        if d > 0.0 { "+" } else { "" },
                        short_number(d)
                    ));
                    d.clamp(-reach, reach)
                } else {
                    d
                }
            };
            let (low, high) = (side(&r.low, false), side(&r.high, true));
            let name = if notes.is_empty() {
                r.parameter.key.clone()
            } else {
                format!("{} ({} {sym})", r.parameter.key, notes.join("; "))
            };
            BarRow { name, low, high }
        })
        .collect();
    let base = study
        .base
        .get(name)
        .map_or("none".to_string(), |b| short_number(b * k));
    let n = bars.len().max(1) as u32;
    PlotSpec {
        file: match name {
            RANKED_BY => "tornado_focus_error".to_string(),
            _ => format!("tornado_{name}"),
        },
        title: format!(
            "{}: {base} {sym} unvaried, change at {} / {}",
            describe(name),
            side_label(study.variation, false),
            side_label(study.variation, true)
        ),
        x_label: format!("change of {} [{sym}]", describe(name)),
        panels: vec![Panel {
            bars: Some(Bars {
                low_label: side_label(study.variation, false),
                high_label: side_label(study.variation, true),
                rows: bars,
            }),
            weight: (n * 28).div_ceil(170).max(2),
            ..Panel::default()
        }],
        markers: Vec::new(),
    }
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

fn csv_number(x: Option<f64>) -> String {
    match x {
        Some(v) if v.is_finite() => format!("{v}"),
        _ => String::new(),
    }
}

/// The ranked table as CSV: `rank,parameter,source,base,low,high`, then per figure
/// `d_<figure>_low,d_<figure>_high` (SI units, empty where invalid), then each side's
/// validity, the pass's verdict and the reason a value was refused.
pub fn csv(study: &Study) -> String {
    let mut head = vec![
        "rank".to_string(),
        "parameter".into(),
        "source".into(),
        "base".into(),
        "low".into(),
        "high".into(),
    ];
    for f in FIGURES {
        head.push(format!("d_{f}_low"));
        head.push(format!("d_{f}_high"));
    }
    for s in ["low", "high"] {
        head.push(format!("valid_{s}"));
        head.push(format!("pass_passed_{s}"));
        head.push(format!("error_{s}"));
    }
    let mut out = head.join(",") + "\n";
    for (i, r) in study.rows.iter().enumerate() {
        let mut cells = vec![
            (i + 1).to_string(),
            csv_field(&r.parameter.key),
            r.parameter.source.name().into(),
            csv_number(Some(r.parameter.base)),
            csv_number(Some(r.low.value)),
            csv_number(Some(r.high.value)),
        ];
        for f in FIGURES {
            cells.push(csv_number(Row::delta(&r.low, &study.base, f)));
            cells.push(csv_number(Row::delta(&r.high, &study.base, f)));
        }
        for c in [&r.low, &r.high] {
            match &c.result {
                Ok(f) => {
                    cells.push("1".into());
                    cells.push(u8::from(f.pass.passed).to_string());
                    cells.push(String::new());
                }
                Err(why) => {
                    cells.push("0".into());
                    cells.push(String::new());
                    cells.push(csv_field(why));
                }
            }
        }
        out += &(cells.join(",") + "\n");
    }
    out
}

/// The study as one [`Outcome`] named `sensitivity`: the verdict's checks (see the module
/// doc), the figures `variation`, `plant`, `seed`, `base`, `parameters` (ranked, see
/// [`row_json`]), `ranking` (the keys in rank order), `top_focus_error` (the first three),
/// `top_focus_error_passing` (the first three whose variations both pass every track check),
/// `skipped`, and one tornado chart each of the focus error, the rate-loop and the
/// position-loop bandwidth. `wall_s` is the study's wall-clock time.
pub fn summarize(study: &Study, wall_s: f64) -> Outcome {
    let base = &study.base;
    let mut failing: Vec<(String, String)> = Vec::new();
    let mut unstable: Vec<(String, String)> = Vec::new();
    let mut invalid = 0u64;
    let mut sim_s = base.pass.sim_s;
    for r in &study.rows {
        for (c, high) in [(&r.low, false), (&r.high, true)] {
            let side = format!("{} {}", r.parameter.key, side_label(study.variation, high));
            match &c.result {
                Ok(f) => {
                    sim_s += f.pass.sim_s;
                    if !f.pass.passed {
                        failing.push((side.clone(), f.pass.checks_failed.join("; ")));
                    }
                    if f.linear.spectral_radius >= 1.0 {
                        unstable.push((
                            side,
                            format!("spectral radius {}", f.linear.spectral_radius),
                        ));
                    }
                }
                Err(_) => invalid += 1,
            }
        }
    }
    let first = |v: &[(String, String)]| match v.first() {
        Some((_, why)) => format!(
            "{}; the first's failed checks: {why}",
            v.iter()
                .map(|(s, _)| s.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        ),
        None => String::new(),
    };
    let checks = vec![
        Check::holds(
            "the unvaried default pass passes every track check",
            base.pass.passed,
        )
        .why(base.pass.checks_failed.join("; ")),
        Check::at_most(
            "variations whose default pass fails a track check",
            failing.len() as f64,
            0.0,
        )
        .why(first(&failing)),
        Check::at_most(
            "variations whose linear position loop is unstable",
            unstable.len() as f64,
            0.0,
        )
        .why(first(&unstable)),
    ];
    let parameters: Vec<Value> = study
        .rows
        .iter()
        .enumerate()
        .map(|(i, r)| row_json(i + 1, r, base))
        .collect();
    let ranking: Vec<&str> = study
        .rows
        .iter()
        .map(|r| r.parameter.key.as_str())
        .collect();
    let top = |rows: &mut dyn Iterator<Item = &Row>| -> Vec<Value> {
        rows.take(3)
            .map(|r| {
                json!({
                    "name": r.parameter.key,
                    "change_low_m": Row::delta(&r.low, base, RANKED_BY),
                    "change_high_m": Row::delta(&r.high, base, RANKED_BY),
                })
            })
            .collect()
    };
    let top_all = top(&mut study.rows.iter());
    let top_passing = top(&mut study
        .rows
        .iter()
        .filter(|r| !pass_fails(&r.low) && !pass_fails(&r.high)));
    let note = match study.plant {
        PlantProfile::Ideal => {
            "the ideal plant: the article's model, no tolerances or noise; the realistic \
             plant's [realistic] parameters are not varied"
        }
        PlantProfile::Realistic => {
            "the realistic plant on one seed: the jack spread, gusts, survey error and noise \
             are those of the seed in every pass, so only the parameter changes"
        }
    };
    let mut out = Outcome::new("sensitivity", checks)
        .timed(sim_s, wall_s)
        .cpu(study.cpu_s)
        .figure("plant", study.plant.name())
        .figure("seed", study.seed)
        .figure("variation", study.variation)
        .figure("parameters_varied", study.rows.len() as u64)
        .figure("parameters_skipped", study.skipped.len() as u64)
        .figure("variations_invalid", invalid)
        .figure("variations_failing", failing.len() as u64)
        .figure("ranked_by", RANKED_BY)
        .figure("base", base_json(base))
        .figure("top_focus_error", top_all)
        .figure("top_focus_error_passing", top_passing)
        .figure("ranking", ranking)
        .figure("parameters", parameters)
        .figure(
            "skipped",
            serde_json::to_value(&study.skipped).unwrap_or(Value::Null),
        )
        .figure("note", note);
    out.plots = [
        "focus_error_true_max_m",
        "rate_bandwidth_hz",
        "position_bandwidth_hz",
    ]
    .iter()
    .map(|f| tornado(study, f))
    .collect();
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn find<'a>(ps: &'a [Parameter], key: &str) -> &'a Parameter {
        ps.iter().find(|p| p.key == key).unwrap()
    }

    #[test]
    fn the_parameters_are_every_number_but_the_skipped_ones() {
        let owned = [(
            "loops.position_gain_per_s",
            "position_loop.position_gain_per_s",
        )];
        let real = Options {
            plant: PlantProfile::Realistic,
            ..Options::default()
        };
        let (ps, sk) = parameters(&real, &owned).unwrap();
        let keys: Vec<&str> = ps.iter().map(|p| p.key.as_str()).collect();
        for k in [
            "motor.torque_constant_n_m_per_a",
            "drivetrain.gear_ratio",
            "realistic.survey.sigma_z_m",
            "load.current_limit_a",
        ] {
            assert!(keys.contains(&k), "{k} not varied");
        }
        let why = |k: &str| sk.iter().find(|s| s.key == k).map(|s| s.reason.clone());
        assert!(why("loops.position_gain_per_s")
            .unwrap()
            .contains("controller"));
        assert!(why("simulation.jack_substep_s").is_some());
        assert!(why("simulation.seed").is_some());
        assert!(why("limits.jack.pre_limit").is_some());
        assert!(why("load.motor_friction").unwrap().contains("switch"));
        assert!(why("realistic.geometry.base_points_m")
            .unwrap()
            .contains("list"));
        assert!(why("deformation.y.at_rigging_m").unwrap().contains("zero"));
        assert!(why("positioner.x_travel_min_m").is_some());
        // every key once, varied or skipped, none in both
        let mut all: Vec<&str> = keys.clone();
        all.extend(sk.iter().map(|s| s.key.as_str()));
        let n = all.len();
        all.sort_unstable();
        all.dedup();
        assert_eq!(all.len(), n);
        // the ideal plant leaves out the [realistic] tables
        let (ideal, _) = parameters(&Options::default(), &owned).unwrap();
        assert!(ideal.iter().all(|p| !p.key.starts_with("realistic.")));
        assert!(ideal.len() < ps.len());
    }

    #[test]
    fn a_variation_goes_through_the_files_validation() {
        let opts = Options::default();
        let (ps, _) = parameters(&opts, &[]).unwrap();
        let kt = find(&ps, "motor.torque_constant_n_m_per_a");
        let o = vary(&opts, kt, kt.base * 1.2).unwrap();
        assert_eq!(o.article.motor.torque_constant_n_m_per_a, 0.85 * 1.2);
        assert_eq!(
            o.article.motor.resistance_ohm,
            opts.article.motor.resistance_ohm
        );
        let cl = find(&ps, "load.current_limit_a");
        let o = vary(&opts, cl, 5.0).unwrap();
        assert_eq!(o.assembly.load.current_limit_a, 5.0);
        // refused as a file with that value would be, naming the key
        let e = vary(&opts, kt, 0.0).unwrap_err();
        assert!(e.contains("torque_constant_n_m_per_a"), "{e}");
        let e = vary(&opts, cl, -1.0).unwrap_err();
        assert!(e.contains("current_limit_a"), "{e}");
    }

    #[test]
    fn the_motor_constant_moves_the_rate_loop_and_a_dead_parameter_ranks_last() {
        let opts = Options::default();
        let (ps, sk) = parameters(&opts, &[]).unwrap();
        let chosen: Vec<Parameter> = [
            "motor.continuous_power_kw",
            "motor.torque_constant_n_m_per_a",
            "drivetrain.gear_ratio",
        ]
        .iter()
        .map(|k| find(&ps, k).clone())
        .collect();
        let study = run(&opts, &chosen, sk.clone(), 0.2, &|| {}).unwrap();
        let keys: Vec<&str> = study
            .rows
            .iter()
            .map(|r| r.parameter.key.as_str())
            .collect();
        // Table 2's continuous power enters no equation: nothing changes, it ranks last.
        assert_eq!(keys.last(), Some(&"motor.continuous_power_kw"), "{keys:?}");
        let dead = study.rows.last().unwrap();
        for f in FIGURES {
            assert_eq!(Row::delta(&dead.low, &study.base, f), Some(0.0), "{f}");
            assert_eq!(Row::delta(&dead.high, &study.base, f), Some(0.0), "{f}");
        }
        // A stronger torque constant: a faster rate loop; a weaker one: slower.
        let kt = study
            .rows
            .iter()
            .find(|r| r.parameter.key == "motor.torque_constant_n_m_per_a")
            .unwrap();
        let up = Row::delta(&kt.high, &study.base, "rate_bandwidth_hz").unwrap();
        let down = Row::delta(&kt.low, &study.base, "rate_bandwidth_hz").unwrap();
        assert!(up > 0.0 && down < 0.0, "{down} {up}");
        // The gear ratio changes the pass (a mismatch with the controller's kinematics).
        let g = study
            .rows
            .iter()
            .find(|r| r.parameter.key == "drivetrain.gear_ratio")
            .unwrap();
        assert!(g.score(&study.base, RANKED_BY).unwrap() > 0.0);
        // Same seed, same study, bit for bit.
        let again = run(&opts, &chosen, sk, 0.2, &|| {}).unwrap();
        assert_eq!(again.rows, study.rows);
        assert_eq!(again.base, study.base);
        let o = summarize(&study, 1.0);
        assert_eq!(o.figures["ranking"].as_array().unwrap().len(), 3);
        assert_eq!(o.figures["parameters"][0]["rank"], 1);
        assert_eq!(o.plots.len(), 3);
        assert_eq!(csv(&study).lines().count(), 4);
        assert!(run(&opts, &chosen, Vec::new(), 0.0, &|| {}).is_err());
    }

    #[test]
    fn an_invalid_value_is_recorded_not_fatal() {
        let opts = Options {
            plant: PlantProfile::Realistic,
            ..Options::default()
        };
        let (ps, _) = parameters(&opts, &[]).unwrap();
        // +20 % of a 0.90 efficiency is 1.08: refused, as a file with it would be.
        let eta = find(&ps, "realistic.drivetrain.ball_screw_efficiency").clone();
        let study = run(&opts, &[eta], Vec::new(), 0.2, &|| {}).unwrap();
        let r = &study.rows[0];
        assert!(r.low.result.is_ok());
        let why = r.high.result.as_ref().unwrap_err();
        assert!(why.contains("ball_screw_efficiency"), "{why}");
        assert_eq!(Row::delta(&r.high, &study.base, RANKED_BY), None);
        let o = summarize(&study, 1.0);
        assert_eq!(o.figures["variations_invalid"], 1);
        assert_eq!(o.figures["parameters"][0]["high_case"]["valid"], false);
    }
}
