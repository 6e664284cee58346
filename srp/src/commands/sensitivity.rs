//! `srp sensitivity`: one-at-a-time variations (`hal_mock::campaign::sensitivity`) of every
//! physical parameter of the article's and the assembly's files by `±--variation` % (default
//! 20), each with the linear analysis (rate-loop bandwidth and resonance, position-loop
//! bandwidth and margins, settling) and one default track pass on the same seed.
//!
//! The output folder (default `out/sensitivity/`) gets `sensitivity.csv` (the ranked table,
//! SI units), a tornado chart PNG each of the focus error and the rate- and position-loop
//! bandwidths, and `summary.json`, whose one run `sensitivity` has the verdict's checks and the
//! figures `variation` (a fraction), `parameters` (ranked: `name`, `low`, `high`, `deltas`, …),
//! `ranking`, `top_focus_error` and `skipped` (every key not varied, with the reason). The
//! verdict: the unvaried pass passes every track check, and no valid variation makes it fail
//! one or makes the linear position loop unstable (exit 1 otherwise); a variation the
//! parameter files refuse is reported as invalid, not judged.
//!
//! `--plant` defaults to `realistic`, as for every HIL command; `--seed` fixes the plant's
//! draw (spread, gusts, survey error, noise) for every pass, so only the parameter changes.

use std::fmt::Write as _;
use std::process::ExitCode;

use hal_mock::campaign::sensitivity::{self, FIGURES, MAX_VARIATION};
use hal_mock::scenario::Outcome;
use serde_json::{json, Value};

use crate::bounds::Real;
use crate::commands::hil::{
    duration_range, finish_printed, options, out_dir, scenario_error, Bar, CommonArgs,
};
use crate::params_use::CONTROLLER_OWNED;
use crate::term::{self, number, Style, WIDTH};
use crate::CliError;
use hal_mock::report::Unit;

/// The output folder when `--out` is not given.
pub const DEFAULT_OUT: &str = "out/sensitivity";

/// The ranked table's file.
pub const CSV_FILE: &str = "sensitivity.csv";

/// Options of `srp sensitivity`.
#[derive(clap::Args, Clone, Debug)]
pub struct Args {
    /// Shared options (`--seed` is every pass's seed;
    /// `--params`, `--assembly` and `--settings` give the point the variations are around).
    #[command(flatten)]
    pub common: CommonArgs,
    /// Variation of each parameter, down and up, in % of its value (0 < PCT <= 90).
    #[arg(long, value_name = "PCT", default_value_t = 100.0 * sensitivity::DEFAULT_VARIATION,
          allow_hyphen_values = true,
          value_parser = Real::above(0.0, 100.0 * MAX_VARIATION).unit("%"))]
    pub variation: f64,
    /// Vary only these parameters: their dotted keys in article.toml or assembly.toml
    /// (e.g. motor.torque_constant_n_m_per_a,load.current_limit_a).
    #[arg(
        long,
        value_name = "KEY,...",
        value_delimiter = ',',
        allow_hyphen_values = true
    )]
    pub only: Vec<String>,
    /// Duration of each pass in s (see `srp track --duration`).
    #[arg(long, value_name = "S", allow_hyphen_values = true, value_parser = duration_range())]
    pub duration: Option<f64>,
}

/// Run `srp sensitivity`.
pub fn run(args: Args) -> Result<ExitCode, CliError> {
    let common = &args.common;
    let variation = args.variation / 100.0;
    let (opts, mut prov) = options("sensitivity", common, args.duration)?;
    let (mut params, skipped) = sensitivity::parameters(&opts, &CONTROLLER_OWNED)
        .map_err(|e| CliError::failure(format!("the parameters cannot be listed: {e}")))?;
    if !args.only.is_empty() {
        for k in &args.only {
            if params.iter().any(|p| p.key == *k) {
                continue;
            }
            let why = match skipped.iter().find(|s| s.key == *k) {
                Some(s) => format!("not varied: {}", s.reason),
                None => "no such number in article.toml or assembly.toml".to_string(),
            };
            return Err(CliError::usage(format!("--only {k}: {why}")));
        }
        params.retain(|p| args.only.contains(&p.key));
    }
    if let Value::Object(m) = &mut prov.options {
        m.insert(
            "sensitivity".into(),
            json!({
                "variation": variation,
                "only": args.only,
                "parameters_varied": params.len(),
                "ranked_by": sensitivity::RANKED_BY,
            }),
        );
    }
    let out = out_dir(common, DEFAULT_OUT)?;

    let quiet = common.json || common.quiet;
    let (study, wall_s) = Bar::counting("sensitivity", quiet, 1 + 2 * params.len(), |done| {
        sensitivity::run(&opts, &params, skipped, variation, done)
    });
    let study = study.map_err(scenario_error)?;
    let outcome = sensitivity::summarize(&study, wall_s);
    let mut out = out;
    out.write(CSV_FILE, sensitivity::csv(&study).as_bytes())?;
    finish_printed(
        "sensitivity",
        common,
        out,
        vec![outcome],
        prov,
        &|outcomes, style| {
            outcomes
                .iter()
                .map(|o| text(o, style))
                .collect::<Vec<_>>()
                .join("\n")
        },
    )
}

/// Figures left out of the terminal's block (they are the tables below it, or too long).
const NOT_IN_BLOCK: [&str; 6] = [
    "parameters",
    "ranking",
    "skipped",
    "base",
    "top_focus_error",
    "top_focus_error_passing",
];

/// The run as a person reads it: the verdict's block, the ranking by the focus error, and the
/// linear analysis' normalized sensitivities.
pub fn text(o: &Outcome, style: Style) -> String {
    let mut shown = o.clone();
    shown
        .figures
        .retain(|k, _| !NOT_IN_BLOCK.contains(&k.as_str()));
    let mut s = term::outcome_block(&shown, style);
    let rows = o
        .figures
        .get("parameters")
        .and_then(Value::as_array)
        .cloned()
        .unwrap_or_default();
    let v = o
        .figures
        .get("variation")
        .and_then(Value::as_f64)
        .unwrap_or(f64::NAN);
    let base = o.figures.get("base").cloned().unwrap_or(Value::Null);
    s += &focus_table(&rows, v, &base, style);
    s += &linear_table(&rows, v, &base, style);
    s += &most(o, v, style);
    s
}

/// The three parameters that matter most for the focus error, and (where they differ) the
/// three among those whose variations both keep the pass within its checks.
fn most(o: &Outcome, v: f64, style: Style) -> String {
    let list = |key: &str| -> String {
        let top = o
            .figures
            .get(key)
            .and_then(Value::as_array)
            .cloned()
            .unwrap_or_default();
        let one = |t: &Value| {
            let side = |k: &str, high: bool| {
                let d = t[k].as_f64().map_or("invalid".into(), |d| {
                    signed(term::quantity(d, Unit::Metre, d), d)
                });
                format!("{}: {d}", sensitivity::side_label(v, high))
            };
            format!(
                "{} ({}, {})",
                t["name"].as_str().unwrap_or(""),
                side("change_low_m", false),
                side("change_high_m", true)
            )
        };
        let names: Vec<String> = top.iter().map(one).collect();
        if names.is_empty() {
            "none".into()
        } else {
            names.join("; ")
        }
    };
    let mut s = String::new();
    for (head, key) in [
        ("matter most for the focus error:", "top_focus_error"),
        (
            "of those whose pass passes both ways:",
            "top_focus_error_passing",
        ),
    ] {
        // The second list only where a failing pass made the first differ.
        if key != "top_focus_error" && o.figures.get(key) == o.figures.get("top_focus_error") {
            continue;
        }
        let _ = writeln!(s, "  {}", style.bold(head));
        for l in term::wrap(&list(key), WIDTH - 6) {
            let _ = writeln!(s, "    {l}");
        }
    }
    s
}

/// `text` (a number of sign `d`) with a `+` in front when `d` is positive.
fn signed(text: String, d: f64) -> String {
    if d > 0.0 {
        format!("+{text}")
    } else {
        text
    }
}

/// A Δ as text in the figure's display unit (`–` where there is none).
fn delta_text(x: Option<f64>, k: f64) -> String {
    match x {
        Some(0.0) => "0".into(),
        Some(d) if d.is_finite() => {
            let t = number(d * k);
            if t.trim_start_matches('-') == "0" {
                // Changed, but by less than the last digit shown.
                "~0".into()
            } else if d > 0.0 {
                format!("+{t}")
            } else {
                t
            }
        }
        _ => "–".into(),
    }
}

/// One side's verdict: `pass`, `FAIL` or `invalid`.
fn side_verdict(case: &Value) -> &'static str {
    if case["valid"] != true {
        "invalid"
    } else if case["pass_passed"] == true {
        "pass"
    } else {
        "FAIL"
    }
}

/// Every varied parameter ranked by the change of the pass's focus error at each side, with
/// the pass's verdict at each, `low/high` (a name too long for its column on a line of its
/// own).
fn focus_table(rows: &[Value], v: f64, base: &Value, style: Style) -> String {
    let (sym, k) = sensitivity::display(sensitivity::RANKED_BY);
    // rank, two changes, the verdicts and the gaps take 50 columns
    let name_w = rows
        .iter()
        .filter_map(|r| r["name"].as_str())
        .map(|n| n.chars().count())
        .max()
        .unwrap_or(9)
        .clamp(9, WIDTH - 50);
    let lo = sensitivity::side_label(v, false);
    let hi = sensitivity::side_label(v, true);
    let mut s = String::new();
    let _ = writeln!(
        s,
        "  {}",
        style.bold(&format!(
            "ranked by the change of the pass's true focus error (unvaried {} {sym})",
            base[sensitivity::RANKED_BY]
                .as_f64()
                .map_or("–".into(), |b| number(b * k))
        ))
    );
    let _ = writeln!(
        s,
        "    {:>3}  {:name_w$}  {:>10}  {:>10}  checks",
        "#",
        "parameter",
        format!("{lo} [{sym}]"),
        format!("{hi} [{sym}]"),
    );
    for r in rows {
        let d = &r["deltas"][sensitivity::RANKED_BY];
        let paint = |t: &'static str| {
            if t == "pass" {
                t.to_string()
            } else {
                style.fail(t)
            }
        };
        let rank = r["rank"].as_u64().unwrap_or(0);
        let name = r["name"].as_str().unwrap_or("");
        let shown = if name.chars().count() > name_w {
            let _ = writeln!(s, "    {rank:>3}  {name}");
            ""
        } else {
            name
        };
        let rank = if shown.is_empty() {
            String::new()
        } else {
            rank.to_string()
        };
        let _ = writeln!(
            s,
            "    {rank:>3}  {shown:name_w$}  {:>10}  {:>10}  {}/{}",
            delta_text(d["low"].as_f64(), k),
            delta_text(d["high"].as_f64(), k),
            paint(side_verdict(&r["low_case"])),
            paint(side_verdict(&r["high_case"])),
        );
    }
    s
}

/// The linear figures (all but the pass's focus error).
fn linear_figures() -> impl Iterator<Item = &'static str> {
    FIGURES
        .iter()
        .copied()
        .filter(|f| *f != sensitivity::RANKED_BY)
}

/// The normalized sensitivity of figure `f` in row `r`: `(f₊ − f₋) / (2 v f₀)`, the figure's
/// relative change per relative change of the parameter (central difference).
fn normalized(r: &Value, f: &str, v: f64, base: &Value) -> Option<f64> {
    let d = &r["deltas"][f];
    let (lo, hi, b) = (d["low"].as_f64()?, d["high"].as_f64()?, base[f].as_f64()?);
    (b != 0.0 && v > 0.0).then(|| (hi - lo) / (2.0 * v * b))
}

/// The parameters that change the linear analysis, with the normalized sensitivity of each
/// figure, ordered by that of the rate-loop bandwidth (the assembly's parameters do not
/// enter the analysis and are left out; a name too long for its column on a line of its own).
fn linear_table(rows: &[Value], v: f64, base: &Value, style: Style) -> String {
    let mut moving: Vec<&Value> = rows
        .iter()
        .filter(|r| {
            linear_figures().any(|f| {
                let d = &r["deltas"][f];
                [&d["low"], &d["high"]]
                    .iter()
                    .any(|x| x.as_f64().is_some_and(|x| x != 0.0))
            })
        })
        .collect();
    if moving.is_empty() {
        return String::new();
    }
    let key = |r: &Value| normalized(r, "rate_bandwidth_hz", v, base).map_or(-1.0, f64::abs);
    moving.sort_by(|a, b| key(b).total_cmp(&key(a)));
    let heads = ["rate bw", "rate res", "pos bw", "GM", "PM", "settle"];
    let name_w = moving
        .iter()
        .filter_map(|r| r["name"].as_str())
        .map(|n| n.chars().count())
        .max()
        .unwrap_or(9)
        .clamp(9, WIDTH - 4 - 9 * heads.len());
    let mut s = String::new();
    let _ = writeln!(
        s,
        "  {}",
        style.bold(
            "linear analysis: % change of a figure per % change of the parameter (~0: < 0.005)"
        )
    );
    let units: Vec<String> = linear_figures()
        .map(|f| {
            let (sym, _) = sensitivity::display(f);
            let b = base[f].as_f64().map_or("–".into(), number);
            format!("{b} {sym}")
        })
        .collect();
    let mut head = format!("    {:name_w$}", "parameter");
    let mut unit_line = format!("    {:name_w$}", "unvaried");
    for (h, u) in heads.iter().zip(&units) {
        let _ = write!(head, " {h:>8}");
        let _ = write!(unit_line, " {u:>8}");
    }
    let _ = writeln!(s, "{}", head.trim_end());
    let _ = writeln!(s, "{}", unit_line.trim_end());
    for r in moving {
        let name = r["name"].as_str().unwrap_or("");
        let name = if name.chars().count() > name_w {
            let _ = writeln!(s, "    {name}");
            ""
        } else {
            name
        };
        let mut line = format!("    {name:name_w$}");
        for f in linear_figures() {
            let cell = match normalized(r, f, v, base) {
                Some(0.0) => "0".to_string(),
                Some(x) if x.abs() < 0.005 => "~0".to_string(),
                Some(x) => format!("{x:+.2}"),
                None => "–".into(),
            };
            let _ = write!(line, " {cell:>8}");
        }
        let _ = writeln!(s, "{}", line.trim_end());
    }
    s
}
