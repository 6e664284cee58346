//! What a person reads: results in engineering units, at most [`WIDTH`] columns, colour on a
//! terminal (none when `NO_COLOR` is set or the output is not a terminal).
//!
//! Every command prints through these functions: [`check_lines`] for a verdict with its
//! comparison (`25.2 µm ≤ 50 µm`) and, for a failure, one "why" line; [`outcome_block`] for a
//! whole run (verdict, checks, figures, interlock events); [`runs_table`] for many runs;
//! [`quantity`] and [`number`] for a single value.

use std::fmt::Write as _;

use hal_mock::report::{Check, Operator, Unit};
use hal_mock::scenario::Outcome;
use serde_json::Value;

/// The widest line srp prints (columns).
pub const WIDTH: usize = 100;

/// Colour on or off.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Style {
    /// Emit ANSI colour.
    pub color: bool,
}

impl Style {
    /// Colour if standard output is a terminal and `NO_COLOR` is not set (`CLICOLOR_FORCE`
    /// forces it), as `anstream` decides for every clap program.
    pub fn detect() -> Self {
        let choice = anstream::AutoStream::choice(&std::io::stdout());
        Self {
            color: choice != anstream::ColorChoice::Never,
        }
    }

    /// No colour (files, tests).
    pub const PLAIN: Style = Style { color: false };

    fn paint(self, text: &str, style: anstyle::Style) -> String {
        if self.color {
            format!("{}{text}{}", style.render(), style.render_reset())
        } else {
            text.to_string()
        }
    }

    /// A passing verdict.
    pub fn pass(self, text: &str) -> String {
        let s = anstyle::Style::new().fg_color(Some(anstyle::AnsiColor::Green.into()));
        self.paint(text, s)
    }

    /// A failing verdict.
    pub fn fail(self, text: &str) -> String {
        let s = anstyle::Style::new()
            .bold()
            .fg_color(Some(anstyle::AnsiColor::Red.into()));
        self.paint(text, s)
    }

    /// A heading.
    pub fn bold(self, text: &str) -> String {
        self.paint(text, anstyle::Style::new().bold())
    }

    /// A remark.
    pub fn dim(self, text: &str) -> String {
        let s = anstyle::Style::new().fg_color(Some(anstyle::AnsiColor::Yellow.into()));
        self.paint(text, s)
    }
}

fn group_thousands(int_part: &str) -> String {
    let (sign, digits) = match int_part.strip_prefix('-') {
        Some(d) => ("-", d),
        None => ("", int_part),
    };
    let mut out = String::new();
    for (i, c) in digits.chars().enumerate() {
        if i > 0 && (digits.len() - i) % 3 == 0 {
            out.push(',');
        }
        out.push(c);
    }
    format!("{sign}{out}")
}

/// `x` with three significant digits (whole numbers in full), thousands grouped, never in
/// e-notation: `25.2`, `0.886`, `4,114`, `34,950`.
pub fn number(x: f64) -> String {
    if !x.is_finite() {
        return if x.is_nan() {
            "–".into()
        } else {
            "∞".into()
        };
    }
    if x == 0.0 {
        return "0".into();
    }
    let text = hal_mock::report::three_significant(x);
    match text.split_once('.') {
        Some((i, f)) => format!("{}.{f}", group_thousands(i)),
        None => group_thousands(&text),
    }
}

/// The display unit and factor for a value of `unit` whose scale is `reference`.
fn display_unit(unit: Unit, reference: f64) -> (&'static str, f64) {
    let r = reference.abs();
    match unit {
        Unit::Metre if r < 1e-3 => ("µm", 1e6),
        Unit::Metre if r < 1.0 => ("mm", 1e3),
        Unit::Metre => ("m", 1.0),
        Unit::Degree if r < 0.1 => ("mdeg", 1e3),
        Unit::Degree => ("°", 1.0),
        Unit::Second if r < 1e-3 && r > 0.0 => ("µs", 1e6),
        Unit::Second if r < 1.0 && r > 0.0 => ("ms", 1e3),
        Unit::Second => ("s", 1.0),
        Unit::Ampere if r < 1.0 && r > 0.0 => ("mA", 1e3),
        Unit::Ampere => ("A", 1.0),
        Unit::Percent => ("%", 1.0),
        Unit::Ratio => ("×", 1.0),
        Unit::Count | Unit::Bool => ("", 1.0),
    }
}

/// `value` of `unit` in engineering units chosen by the size of `reference` (the limit it is
/// compared with, so both read in the same unit): `25.2 µm`, `0.886 mdeg`, `38.3 s`.
pub fn quantity(value: f64, unit: Unit, reference: f64) -> String {
    if unit == Unit::Bool {
        return if value == 1.0 { "yes" } else { "no" }.into();
    }
    if value.is_infinite() {
        return "never".into();
    }
    let reference = if reference.is_finite() && reference != 0.0 {
        reference
    } else {
        value
    };
    let (sym, k) = display_unit(unit, reference);
    let n = number(value * k);
    match sym {
        "" => n,
        "×" | "%" | "°" => format!("{n}{sym}"),
        s => format!("{n} {s}"),
    }
}

/// `text` broken at spaces into lines of at most `width` characters.
pub fn wrap(text: &str, width: usize) -> Vec<String> {
    let mut lines = Vec::new();
    let mut line = String::new();
    for word in text.split_whitespace() {
        let need = line.chars().count() + usize::from(!line.is_empty()) + word.chars().count();
        if need > width && !line.is_empty() {
            lines.push(std::mem::take(&mut line));
        }
        if !line.is_empty() {
            line.push(' ');
        }
        line.push_str(word);
    }
    if !line.is_empty() || lines.is_empty() {
        lines.push(line);
    }
    lines
}

const LABEL: usize = 67;

/// A check as lines: verdict, name, value and the comparison with its limit; a failure adds
/// one "why" line (the scenario's reason, else how far off the value is).
pub fn check_lines(c: &Check, style: Style) -> Vec<String> {
    let mark = if c.passed {
        style.pass("ok  ")
    } else {
        style.fail("FAIL")
    };
    let value = quantity(c.value, c.unit, c.limit);
    let right = match c.operator {
        Operator::Holds => format!("{value:>11}"),
        op => {
            let sym = if op == Operator::AtMost { "≤" } else { "≥" };
            let limit = quantity(c.limit, c.unit, c.limit);
            format!("{value:>11} {sym} {limit}")
        }
    };
    let mut label = wrap(&c.name, LABEL);
    let last = label.pop().unwrap_or_default();
    let mut out: Vec<String> = label.into_iter().map(|l| format!("        {l}")).collect();
    let first_mark = if out.is_empty() {
        mark.clone()
    } else {
        "    ".into()
    };
    if let Some(first) = out.first_mut() {
        *first = format!("  {mark}  {}", first.trim_start());
    }
    out.push(format!("  {first_mark}  {last:<LABEL$} {right}"));
    if !c.passed {
        let why = c.why.clone().unwrap_or_else(|| off_by(c));
        for (i, l) in wrap(&why, WIDTH - 13).into_iter().enumerate() {
            let lead = if i == 0 {
                "        why: "
            } else {
                "             "
            };
            out.push(format!("{lead}{}", style.dim(&l)));
        }
    }
    out
}

/// How far a failed check is from its limit, when the scenario gave no reason.
fn off_by(c: &Check) -> String {
    match c.operator {
        Operator::Holds => "the condition did not hold".into(),
        _ if !c.value.is_finite() => "it never happened within the run".into(),
        op => {
            let gap = (c.value - c.limit).abs();
            let side = if op == Operator::AtMost {
                "above"
            } else {
                "below"
            };
            format!(
                "{} {side} the limit",
                quantity(gap, c.unit, c.limit.abs().max(gap))
            )
        }
    }
}

/// The unit a figure's key ends in, and the key without it.
fn key_unit(key: &str) -> (String, Option<Unit>, &'static str) {
    for (suffix, unit, extra) in [
        ("_m", Some(Unit::Metre), ""),
        ("_deg", Some(Unit::Degree), ""),
        ("_s", Some(Unit::Second), ""),
        ("_a", Some(Unit::Ampere), ""),
        ("_pct", Some(Unit::Percent), ""),
        ("_us", None, "µs"),
        ("_hz", None, "Hz"),
        ("_db", None, "dB"),
        ("_rpm", None, "r/min"),
        ("_v", None, "V"),
    ] {
        if let Some(stem) = key.strip_suffix(suffix) {
            return (stem.replace('_', " "), unit, extra);
        }
    }
    (key.replace('_', " "), None, "")
}

/// A figure's value as text, in the unit its key names.
fn figure_value(v: &Value, unit: Option<Unit>, extra: &str, reference: Option<f64>) -> String {
    match v {
        Value::Null => "–".into(),
        Value::Bool(b) => if *b { "yes" } else { "no" }.into(),
        Value::Number(n) => {
            let x = n.as_f64().unwrap_or(f64::NAN);
            match unit {
                Some(u) => quantity(x, u, reference.unwrap_or(x)),
                None if extra.is_empty() => number(x),
                None => format!("{} {extra}", number(x)),
            }
        }
        Value::String(s) => s.clone(),
        Value::Object(m) => {
            let reference = m
                .values()
                .filter_map(Value::as_f64)
                .fold(0.0_f64, |a, b| a.max(b.abs()));
            m.iter()
                .map(|(k, x)| format!("{k} {}", figure_value(x, unit, extra, Some(reference))))
                .collect::<Vec<_>>()
                .join(" · ")
        }
        Value::Array(a) if a.is_empty() => "none".into(),
        Value::Array(a) => a
            .iter()
            .map(|x| figure_value(x, unit, extra, reference))
            .collect::<Vec<_>>()
            .join(", "),
    }
}

/// A figure as label and text (`focus error y max`, `25.2 µm`), in the unit its key names.
pub fn figure_text(key: &str, v: &Value) -> (String, String) {
    let (label, unit, extra) = key_unit(key);
    (label, figure_value(v, unit, extra, None))
}

/// Rows of objects (per-step, per-case results) as an aligned table within [`WIDTH`].
pub fn table(rows: &[Value]) -> Vec<String> {
    let Some(Value::Object(first)) = rows.first() else {
        return Vec::new();
    };
    let keys: Vec<&String> = first.keys().collect();
    let mut cols: Vec<(Vec<String>, Vec<String>)> = Vec::new();
    for key in &keys {
        let (label, unit, extra) = key_unit(key);
        let values: Vec<&Value> = rows.iter().map(|r| &r[key.as_str()]).collect();
        let reference = values
            .iter()
            .filter_map(|v| v.as_f64())
            .filter(|x| x.is_finite())
            .fold(0.0_f64, |a, b| a.max(b.abs()));
        let (sym, k) = unit.map_or((extra, 1.0), |u| display_unit(u, reference));
        let cells: Vec<String> = values
            .iter()
            .map(|v| match (v, unit) {
                (Value::Number(n), Some(_)) => number(n.as_f64().unwrap_or(f64::NAN) * k),
                (v, _) => figure_value(v, None, "", None),
            })
            .collect();
        let head = if sym.is_empty() {
            label
        } else {
            format!("{label} [{sym}]")
        };
        let cell_w = cells.iter().map(|c| c.chars().count()).max().unwrap_or(0);
        let width = cell_w.max(head.chars().count().div_ceil(2)).max(3);
        cols.push((wrap(&head, width), cells));
    }
    let widths: Vec<usize> = cols
        .iter()
        .map(|(h, c)| {
            h.iter()
                .chain(c)
                .map(|s| s.chars().count())
                .max()
                .unwrap_or(0)
        })
        .collect();
    let total: usize = widths.iter().sum::<usize>() + 2 * widths.len() + 2;
    let mut out = Vec::new();
    if total > WIDTH {
        // Too wide for a table: one wrapped record per row.
        for r in 0..rows.len() {
            let rec: Vec<String> = cols
                .iter()
                .map(|(h, c)| format!("{} {}", h.join(" "), c[r]))
                .collect();
            for (i, l) in wrap(&rec.join(" · "), WIDTH - 6).into_iter().enumerate() {
                out.push(format!("{}{l}", if i == 0 { "    " } else { "      " }));
            }
        }
        return out;
    }
    let head_lines = cols.iter().map(|(h, _)| h.len()).max().unwrap_or(1);
    for i in 0..head_lines {
        let mut line = String::from("   ");
        for ((h, _), w) in cols.iter().zip(&widths) {
            // Headers sit on the bottom line, as in a spreadsheet.
            let pad = head_lines - h.len();
            let text = if i >= pad { h[i - pad].as_str() } else { "" };
            let _ = write!(line, " {text:>w$} ");
        }
        out.push(line.trim_end().to_string());
    }
    for r in 0..rows.len() {
        let mut line = String::from("   ");
        for ((_, c), w) in cols.iter().zip(&widths) {
            let _ = write!(line, " {:>w$} ", c[r]);
        }
        out.push(line.trim_end().to_string());
    }
    out
}

/// A map of maps (`{"focus_error_m": {"p50": …, "max": …}, "peak_current_a": {…}}`) as table
/// rows: one row per inner key (first column, headed `key`), one column per outer key (whose
/// unit its name gives); `None` for any other value.
fn map_of_maps_rows(key: &str, v: &Value) -> Option<Vec<Value>> {
    let Value::Object(outer) = v else {
        return None;
    };
    let Some(Value::Object(first)) = outer.values().next() else {
        return None;
    };
    if !outer.values().all(Value::is_object) {
        return None;
    }
    let rows = first
        .keys()
        .map(|inner| {
            let mut row = serde_json::Map::new();
            row.insert(key.to_string(), Value::String(inner.clone()));
            for (name, m) in outer {
                row.insert(name.clone(), m[inner.as_str()].clone());
            }
            Value::Object(row)
        })
        .collect();
    Some(rows)
}

/// The figures of a run: short ones two to a line, lists and tables on their own (a map of
/// maps, such as a campaign's percentiles, as a table with a column per entry).
pub fn figure_lines(figures: &serde_json::Map<String, Value>) -> Vec<String> {
    let mut out = Vec::new();
    let mut pending: Option<String> = None;
    let half = WIDTH / 2 - 2;
    for (k, v) in figures {
        if let Value::Array(a) = v {
            if a.first().is_some_and(Value::is_object) {
                if let Some(p) = pending.take() {
                    out.push(p);
                }
                out.push(format!("  {}:", k.replace('_', " ")));
                out.extend(table(a));
                continue;
            }
        }
        if let Some(rows) = map_of_maps_rows(k, v) {
            if let Some(p) = pending.take() {
                out.push(p);
            }
            out.push(format!("  {}:", k.replace('_', " ")));
            out.extend(table(&rows));
            continue;
        }
        let (label, unit, extra) = key_unit(k);
        let text = format!("{label}: {}", figure_value(v, unit, extra, None));
        if text.chars().count() <= half - 2 {
            match pending.take() {
                Some(p) => out.push(format!("{p:<half$}{text}")),
                None => pending = Some(format!("  {text}")),
            }
        } else {
            if let Some(p) = pending.take() {
                out.push(p);
            }
            for (i, l) in wrap(&text, WIDTH - 6).into_iter().enumerate() {
                out.push(format!("{}{l}", if i == 0 { "  " } else { "      " }));
            }
        }
    }
    if let Some(p) = pending {
        out.push(p);
    }
    out
}

/// The timing of a run: simulated time, wall time, real-time factors.
pub fn timing(o: &Outcome) -> String {
    let cpu = match (o.cpu_s, o.realtime_factor_cpu()) {
        (Some(c), Some(f)) => format!(", {}× per CPU second ({} s CPU)", number(f), number(c)),
        _ => String::new(),
    };
    format!(
        "{} s simulated in {} s ({}× real time{cpu})",
        number(o.sim_duration_s),
        number(o.wall_s),
        number(o.realtime_factor)
    )
}

/// Most interlock events listed in the terminal (the rest are in `summary.json`).
const MAX_EVENTS: usize = 12;

/// A whole run: verdict line, checks, figures, interlock events.
pub fn outcome_block(o: &Outcome, style: Style) -> String {
    let mut s = String::new();
    let failed = o.failures().len();
    let verdict = if o.passed {
        style.pass("PASS")
    } else {
        style.fail("FAIL")
    };
    let _ = writeln!(
        s,
        "{}  {verdict}  {} of {} checks passed",
        style.bold(&o.scenario),
        o.checks.len() - failed,
        o.checks.len()
    );
    for l in wrap(&timing(o), WIDTH - 2) {
        let _ = writeln!(s, "  {l}");
    }
    for c in &o.checks {
        for l in check_lines(c, style) {
            let _ = writeln!(s, "{l}");
        }
    }
    let figs = figure_lines(&o.figures);
    if !figs.is_empty() {
        let _ = writeln!(s, "  {}", style.bold("figures"));
        for l in figs {
            let _ = writeln!(s, "  {l}");
        }
    }
    if o.interlocks.is_empty() {
        let _ = writeln!(s, "  interlock events: none");
    } else {
        let _ = writeln!(s, "  interlock events ({}):", o.interlocks.len());
        for e in o.interlocks.iter().take(MAX_EVENTS) {
            let _ = writeln!(s, "    {:>9} s  {:<16} {}", number(e.t_s), e.name, e.event);
        }
        if o.interlocks.len() > MAX_EVENTS {
            let _ = writeln!(
                s,
                "    … {} more in summary.json",
                o.interlocks.len() - MAX_EVENTS
            );
        }
    }
    s
}

/// Only what failed: each failed run's failed checks with their why lines (`--quiet`).
pub fn failures_only(outcomes: &[Outcome], style: Style) -> String {
    let mut s = String::new();
    for o in outcomes.iter().filter(|o| !o.passed) {
        let _ = writeln!(s, "{}  {}", style.bold(&o.scenario), style.fail("FAIL"));
        for c in o.failures() {
            for l in check_lines(c, style) {
                let _ = writeln!(s, "{l}");
            }
        }
    }
    s
}

/// Many runs as one table: scenario, verdict, checks, simulated time, first failure and why.
pub fn runs_table(outcomes: &[Outcome], style: Style) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{:<32} {:<6} {:>7} {:>11}  first failure",
        "scenario", "result", "checks", "simulated"
    );
    for o in outcomes {
        let failed = o.failures();
        let verdict = if o.passed {
            style.pass("PASS  ")
        } else {
            style.fail("FAIL  ")
        };
        let first = failed.first().map_or(String::new(), |c| c.name.clone());
        let first = wrap(&first, WIDTH - 62);
        let row = format!(
            "{:<32} {verdict} {:>7} {:>11}  {}",
            o.scenario,
            format!("{}/{}", o.checks.len() - failed.len(), o.checks.len()),
            format!("{} s", number(o.sim_duration_s)),
            first.first().cloned().unwrap_or_default()
        );
        let _ = writeln!(s, "{}", row.trim_end());
        for l in first.iter().skip(1) {
            let _ = writeln!(s, "{:61}{l}", "");
        }
        if let Some(c) = failed.first() {
            let why = c.why.clone().unwrap_or_else(|| off_by(c));
            for l in wrap(&format!("why: {why}"), WIDTH - 4) {
                let _ = writeln!(s, "    {}", style.dim(&l));
            }
        }
    }
    let passed = outcomes.iter().filter(|o| o.passed).count();
    let sim: f64 = outcomes.iter().map(|o| o.sim_duration_s).sum();
    let wall: f64 = outcomes.iter().map(|o| o.wall_s).sum();
    let line = format!("{passed} passed, {} failed", outcomes.len() - passed);
    let verdict = if passed == outcomes.len() {
        style.pass(&line)
    } else {
        style.fail(&line)
    };
    let _ = writeln!(s, "{verdict}");
    let factor = if wall > 0.0 { sim / wall } else { 0.0 };
    let _ = writeln!(
        s,
        "{} s simulated in {} s ({}× real time)",
        number(sim),
        number(wall),
        number(factor)
    );
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_read_as_an_engineer_writes_them() {
        assert_eq!(number(25.188), "25.2");
        assert_eq!(number(0.8856), "0.886");
        assert_eq!(number(4113.8), "4,114");
        assert_eq!(number(34950.0), "34,950");
        assert_eq!(number(38.30000000000001), "38.3");
        assert_eq!(number(-0.0000301), "-0.00003");
        assert_eq!(number(2.2), "2.2");
        assert_eq!(quantity(2.518809e-5, Unit::Metre, 5e-5), "25.2 µm");
        assert_eq!(quantity(4.11e-3, Unit::Metre, 5e-5), "4,110 µm");
        assert_eq!(quantity(8.856e-4, Unit::Degree, 0.0022), "0.886 mdeg");
        assert_eq!(quantity(f64::INFINITY, Unit::Second, 2.0), "never");
        assert_eq!(quantity(1.0, Unit::Bool, 1.0), "yes");
    }

    #[test]
    fn check_lines_fit_and_say_why() {
        let long = "a check with a very long name that goes on and on about what it checks \
                    and why it matters to the servo engineer [m]";
        let c = Check::at_most(long, 3.36e-5, 2.51e-5);
        let lines = check_lines(&c, Style::PLAIN);
        assert!(
            lines.iter().all(|l| l.chars().count() <= WIDTH),
            "{lines:#?}"
        );
        assert!(lines[0].contains("FAIL"));
        assert!(lines.iter().any(|l| l.contains("33.6 µm ≤ 25.1 µm")));
        assert!(lines
            .last()
            .unwrap()
            .contains("why: 8.5 µm above the limit"));
        let ok = check_lines(&Check::holds("table", true), Style::PLAIN);
        assert_eq!(ok.len(), 1);
        assert!(ok[0].trim_end().ends_with("yes"));
    }

    #[test]
    fn tables_of_cases_stay_within_the_width() {
        let rows: Vec<Value> = (0..3)
            .map(|i| {
                serde_json::json!({"axis": "z", "size_m": 2.54e-5 * f64::from(i + 1),
                    "hil_settling_s": 0.52, "max_diff_m": 1.2e-7, "motor_starts": 3})
            })
            .collect();
        let t = table(&rows);
        assert!(t.iter().all(|l| l.chars().count() <= WIDTH), "{t:#?}");
        assert!(t.iter().any(|l| l.contains("[µm]")), "{t:#?}");
    }
}
