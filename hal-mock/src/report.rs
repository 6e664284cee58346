//! What a scenario reports: pass/fail checks, interlock events and time series.
//!
//! A [`Check`] carries its value, limit, comparison and [`Unit`], so that every front end
//! (terminal, JSON, HTML) presents it the same way. The unit is written once, in the check's
//! name, the way a column header carries it: `"focus error y, max [m]"`. The constructor takes
//! it from there (and drops it from the name); a name without a unit is a count.
//!
//! A [`TimeSeries`] writes itself as CSV rounded to the resolution that matters for its
//! column's unit (see [`Resolution`]), with names instead of codes where a column holds codes
//! (mode, interlock masks, drive masks, jacks, booleans).

use std::io::{self, Write};

use serde::{Serialize, Serializer};

/// The unit of a check's value and limit.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Unit {
    /// Metres.
    Metre,
    /// Degrees (angle).
    Degree,
    /// Seconds.
    Second,
    /// Amperes.
    Ampere,
    /// Percent.
    Percent,
    /// A dimensionless ratio.
    Ratio,
    /// A number of things (events, scans, axes).
    Count,
    /// A condition that holds or not.
    Bool,
}

impl Unit {
    /// The symbol used in JSON and CSV headers (`m`, `deg`, `s`, `A`, `%`, `ratio`, `count`,
    /// `bool`).
    pub fn symbol(self) -> &'static str {
        match self {
            Unit::Metre => "m",
            Unit::Degree => "deg",
            Unit::Second => "s",
            Unit::Ampere => "A",
            Unit::Percent => "%",
            Unit::Ratio => "ratio",
            Unit::Count => "count",
            Unit::Bool => "bool",
        }
    }

    /// The unit of a bracketed symbol (`m`, `deg`, `s`, `A`, `%`, `ratio`).
    pub fn from_symbol(s: &str) -> Option<Unit> {
        Some(match s {
            "m" => Unit::Metre,
            "deg" => Unit::Degree,
            "s" => Unit::Second,
            "A" => Unit::Ampere,
            "%" => Unit::Percent,
            "ratio" => Unit::Ratio,
            "count" => Unit::Count,
            _ => return None,
        })
    }
}

impl Serialize for Unit {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.symbol())
    }
}

/// How a check's value is compared with its limit.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Operator {
    /// `value <= limit`.
    AtMost,
    /// `value >= limit`.
    AtLeast,
    /// The condition holds (value 1 = true, limit 1).
    Holds,
}

impl Operator {
    /// The operator as written in JSON (`<=`, `>=`, `==`).
    pub fn symbol(self) -> &'static str {
        match self {
            Operator::AtMost => "<=",
            Operator::AtLeast => ">=",
            Operator::Holds => "==",
        }
    }
}

impl Serialize for Operator {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.symbol())
    }
}

/// One verdict of a scenario: a measured value against its limit.
#[derive(Clone, Debug, PartialEq)]
pub struct Check {
    /// What is checked, without the unit, e.g. "focus error y, max (Table 1)".
    pub name: String,
    /// The verdict.
    pub passed: bool,
    /// The measured value, in SI units of [`Check::unit`] (1/0 for [`Operator::Holds`]).
    pub value: f64,
    /// The limit it was held against.
    pub limit: f64,
    /// How value and limit are compared.
    pub operator: Operator,
    /// The unit of value and limit.
    pub unit: Unit,
    /// Why it failed, in a short sentence the scenario knows (shown only for a failure).
    pub why: Option<String>,
}

/// Splits `"focus error y max [m] (Table 1)"` into `"focus error y max (Table 1)"` and `m`.
fn split_unit(name: &str) -> (String, Option<Unit>) {
    if let (Some(open), Some(close)) = (name.find('['), name.find(']')) {
        if open < close {
            if let Some(unit) = name.get(open + 1..close).and_then(Unit::from_symbol) {
                let before = name.get(..open).unwrap_or("").trim_end();
                let after = name.get(close + 1..).unwrap_or("").trim_start();
                let joined = if after.is_empty() {
                    before.to_string()
                } else {
                    format!("{before} {after}")
                };
                return (joined, Some(unit));
            }
        }
    }
    (name.to_string(), None)
}

impl Check {
    fn compare(name: impl Into<String>, value: f64, limit: f64, operator: Operator) -> Self {
        let (name, unit) = split_unit(&name.into());
        let passed = match operator {
            Operator::AtMost => value <= limit,
            Operator::AtLeast => value >= limit,
            Operator::Holds => value == limit,
        };
        Self {
            name,
            passed,
            value,
            limit,
            operator,
            unit: unit.unwrap_or(Unit::Count),
            why: None,
        }
    }

    /// Passes when `value ≤ limit`; the unit is the bracketed one in `name` (else a count).
    pub fn at_most(name: impl Into<String>, value: f64, limit: f64) -> Self {
        Self::compare(name, value, limit, Operator::AtMost)
    }

    /// Passes when `value ≥ limit`; the unit is the bracketed one in `name` (else a count).
    pub fn at_least(name: impl Into<String>, value: f64, limit: f64) -> Self {
        Self::compare(name, value, limit, Operator::AtLeast)
    }

    /// Passes when `ok`.
    pub fn holds(name: impl Into<String>, ok: bool) -> Self {
        let mut c = Self::compare(name, if ok { 1.0 } else { 0.0 }, 1.0, Operator::Holds);
        c.unit = Unit::Bool;
        c
    }

    /// The reason to show if this check fails (ignored when it passes).
    pub fn why(mut self, why: impl Into<String>) -> Self {
        if !self.passed {
            self.why = Some(why.into());
        }
        self
    }
}

impl Serialize for Check {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let mut m = s.serialize_map(Some(7))?;
        m.serialize_entry("name", &self.name)?;
        m.serialize_entry("passed", &self.passed)?;
        if self.unit == Unit::Bool {
            m.serialize_entry("value", &(self.value == 1.0))?;
            m.serialize_entry("limit", &true)?;
        } else {
            // JSON has no infinity: a value that never happened ("never settled") is null.
            m.serialize_entry("value", &self.value.is_finite().then_some(self.value))?;
            m.serialize_entry("limit", &self.limit.is_finite().then_some(self.limit))?;
        }
        m.serialize_entry("operator", &self.operator)?;
        m.serialize_entry("unit", &self.unit)?;
        m.serialize_entry("why", &self.why)?;
        m.end()
    }
}

/// An interlock appearing or going away, as the controller reported it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct InterlockEvent {
    /// Simulation time \[s\].
    pub t_s: f64,
    /// Interlock name (the controller's).
    pub name: String,
    /// "active", "cleared", "latched" or "acknowledged".
    pub event: &'static str,
}

/// How a CSV column is written, chosen from its name (the unit suffix, or a code column's
/// name). Every rule is listed in the README's "Outputs" section.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Resolution {
    /// Fixed decimals (`_m`: 8, 10 nm; `_deg`: 6, 1 µdeg; `_s`: 4, 0.1 ms; `_a`: 3, 1 mA;
    /// `_pct`: 3).
    Decimals(usize),
    /// The controller's mode by name (`off`, `standby`, `manual`, `auto`, `fault`).
    Mode,
    /// An interlock bit mask as names joined by `|` (empty: none).
    Interlocks,
    /// A drive bit mask (bit 0 = x … bit 5 = z3, bits 6-7 the rotation drives) as names.
    Drives,
    /// A jack channel index as its name (`x`, `y1`, `y2`, `z1`, `z2`, `z3`).
    Jack,
    /// 0/1 as `false`/`true`.
    Bool,
    /// An integer (feed numbers, counts).
    Integer,
    /// Six significant digits (any other column).
    General,
}

/// The names of the six jacks (channel order) and the two rotation drives: the one naming
/// used in every CSV, JSON and plot.
pub const DRIVE_NAMES: [&str; 8] = ["x", "y1", "y2", "z1", "z2", "z3", "rot_a", "rot_b"];

impl Resolution {
    /// The rule for a column called `name`.
    pub fn of(name: &str) -> Resolution {
        match name {
            "mode" => return Resolution::Mode,
            "active_interlocks" | "active" | "latched" => return Resolution::Interlocks,
            "enables" | "brakes_released" => return Resolution::Drives,
            "jack" => return Resolution::Jack,
            "anti_backlash" | "limited" | "passed" => return Resolution::Bool,
            "from" | "to" | "feed" | "run" | "seed" | "interlock_events" | "watchdog_trips"
            | "checks_failed" => return Resolution::Integer,
            _ => {}
        }
        let suffix = |s: &str| name.ends_with(s);
        if suffix("_m") {
            Resolution::Decimals(8)
        } else if suffix("_deg") {
            Resolution::Decimals(6)
        } else if suffix("_s") {
            Resolution::Decimals(4)
        } else if suffix("_a") || suffix("_pct") {
            Resolution::Decimals(3)
        } else {
            Resolution::General
        }
    }

    /// `v` written by this rule.
    pub fn format(self, v: f64) -> String {
        if !v.is_finite() {
            return String::new();
        }
        match self {
            Resolution::Decimals(d) => {
                let s = format!("{v:.d$}");
                // "-0.00000000" reads as a sign where there is none.
                if s.trim_start_matches('-')
                    .bytes()
                    .all(|b| b == b'0' || b == b'.')
                {
                    s.trim_start_matches('-').to_string()
                } else {
                    s
                }
            }
            Resolution::Mode => mode_name(v).to_string(),
            Resolution::Interlocks => crate::scenario::record::interlock_names(
                firmware::interlocks::Interlocks::from_bits_retain(v as u32),
            ),
            Resolution::Drives => {
                let mask = v as u32;
                let names: Vec<&str> = DRIVE_NAMES
                    .iter()
                    .enumerate()
                    .filter(|(i, _)| mask & (1 << i) != 0)
                    .map(|(_, n)| *n)
                    .collect();
                names.join("|")
            }
            Resolution::Jack => DRIVE_NAMES
                .get(v as usize)
                .map_or_else(|| format!("{v}"), |n| (*n).to_string()),
            Resolution::Bool => (v != 0.0).to_string(),
            Resolution::Integer => format!("{}", v.round() as i64),
            Resolution::General => {
                let s = format!("{v:.6e}");
                match s.parse::<f64>() {
                    Ok(x) => format!("{x}"),
                    Err(_) => s,
                }
            }
        }
    }
}

/// The controller mode's name for its wire code (`off`, `standby`, `manual`, `auto`, `fault`).
pub fn mode_name(code: f64) -> &'static str {
    use firmware::protocol::Mode;
    match Mode::from_wire(code as u8) {
        Some(Mode::Off) => "off",
        Some(Mode::Standby) => "standby",
        Some(Mode::Manual) => "manual",
        Some(Mode::Auto) => "auto",
        Some(Mode::Fault) => "fault",
        None => "unknown",
    }
}

/// A table of samples: named columns (with units in the names), one row per sample.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TimeSeries {
    /// Column names, e.g. `t_s`, `focus_error_y_m`.
    pub columns: Vec<String>,
    /// Rows, each as long as `columns`.
    pub rows: Vec<Vec<f64>>,
}

impl TimeSeries {
    /// An empty series with these columns.
    pub fn new(columns: &[&str]) -> Self {
        Self {
            columns: columns.iter().map(|c| (*c).to_string()).collect(),
            rows: Vec::new(),
        }
    }

    /// Append a row (must be as long as the columns; a short or long row is ignored).
    pub fn push(&mut self, row: Vec<f64>) {
        if row.len() == self.columns.len() {
            self.rows.push(row);
        }
    }

    /// Index of column `name`.
    pub fn column_index(&self, name: &str) -> Option<usize> {
        self.columns.iter().position(|c| c == name)
    }

    /// The `(x, y)` pairs of two columns (for plotting).
    pub fn pairs(&self, x: &str, y: &str) -> Vec<(f64, f64)> {
        match (self.column_index(x), self.column_index(y)) {
            (Some(i), Some(j)) => self.rows.iter().map(|r| (r[i], r[j])).collect(),
            _ => Vec::new(),
        }
    }

    /// Write as CSV: header line, then every `every`-th row (1: all), each value rounded by
    /// its column's [`Resolution`]. Returns the number of rows written.
    pub fn write_csv(&self, mut out: impl Write, every: usize) -> io::Result<usize> {
        writeln!(out, "{}", self.columns.join(","))?;
        let rules: Vec<Resolution> = self.columns.iter().map(|c| Resolution::of(c)).collect();
        let mut written = 0;
        let mut line = String::new();
        for row in self.rows.iter().step_by(every.max(1)) {
            line.clear();
            for (i, (v, rule)) in row.iter().zip(&rules).enumerate() {
                if i > 0 {
                    line.push(',');
                }
                line.push_str(&rule.format(*v));
            }
            line.push('\n');
            out.write_all(line.as_bytes())?;
            written += 1;
        }
        Ok(written)
    }
}

/// Why an input CSV file was refused: the line (1-based, `None`: the file as a whole) and the
/// reason.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct CsvError {
    /// The line, counting from 1 (comments and blank lines included).
    pub line: Option<usize>,
    /// What is wrong.
    pub reason: String,
}

impl CsvError {
    /// An error on `line`.
    pub fn at(line: usize, reason: impl Into<String>) -> Self {
        Self {
            line: Some(line),
            reason: reason.into(),
        }
    }

    /// An error of the whole file.
    pub fn file(reason: impl Into<String>) -> Self {
        Self {
            line: None,
            reason: reason.into(),
        }
    }
}

impl std::fmt::Display for CsvError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.line {
            Some(l) => write!(f, "line {l}: {}", self.reason),
            None => f.write_str(&self.reason),
        }
    }
}

impl std::error::Error for CsvError {}

/// A numeric input CSV (a user's profile or offset table): `#` comments and blank lines
/// skipped, a header naming the columns with their units, then one row of finite numbers per
/// line.
#[derive(Clone, Debug, PartialEq)]
pub struct CsvTable {
    /// The header's column names as written.
    pub header: Vec<String>,
    /// `(line, values)` per data row.
    pub rows: Vec<(usize, Vec<f64>)>,
}

impl CsvTable {
    /// Parse `text`; `columns[i]` lists the names accepted for column `i` (e.g. `y_m`, `y_mm`).
    pub fn parse(text: &str, columns: &[&[&str]]) -> Result<Self, CsvError> {
        let mut header: Option<Vec<String>> = None;
        let mut rows = Vec::new();
        for (i, raw) in text.lines().enumerate() {
            let line = i + 1;
            let l = raw.trim();
            if l.is_empty() || l.starts_with('#') {
                continue;
            }
            let fields: Vec<&str> = l.split(',').map(str::trim).collect();
            let Some(_) = &header else {
                let ok = fields.len() == columns.len()
                    && fields
                        .iter()
                        .zip(columns)
                        .all(|(f, names)| names.contains(f));
                if !ok {
                    let want: Vec<String> = columns.iter().map(|n| n.join("|")).collect();
                    return Err(CsvError::at(
                        line,
                        format!("header {l:?}; expected {}", want.join(",")),
                    ));
                }
                header = Some(fields.iter().map(|f| (*f).to_string()).collect());
                continue;
            };
            if fields.len() != columns.len() {
                return Err(CsvError::at(
                    line,
                    format!("{} fields; expected {}", fields.len(), columns.len()),
                ));
            }
            let mut values = Vec::with_capacity(fields.len());
            for f in fields {
                match f.parse::<f64>() {
                    Ok(v) if v.is_finite() => values.push(v),
                    _ => return Err(CsvError::at(line, format!("{f:?} is not a finite number"))),
                }
            }
            rows.push((line, values));
        }
        match header {
            Some(header) => Ok(Self { header, rows }),
            None => Err(CsvError::file("no header line")),
        }
    }
}

/// A finite `x` with three significant digits (whole numbers in full), trailing zeros dropped,
/// never in e-notation: `25.2`, `0.886`, `34950`. The one rounding rule of every figure shown
/// to a person (srp's terminal adds thousands grouping on top).
pub fn three_significant(x: f64) -> String {
    if x.fract() == 0.0 && x.abs() < 1e15 {
        return format!("{x:.0}");
    }
    let mag = x.abs().log10().floor() as i32;
    let decimals = (2 - mag).clamp(0, 6) as usize;
    let t = format!("{x:.decimals$}");
    if t.contains('.') {
        t.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        t
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_is_rounded_and_names_its_codes() {
        let mut s = TimeSeries::new(&["t_s", "x_m", "mode", "jack", "enables", "anti_backlash"]);
        s.push(vec![0.0, 0.09999999999999999, 3.0, 3.0, 3.0, 1.0]);
        s.push(vec![0.02]);
        s.push(vec![0.02, -1e-12, 4.0, 0.0, 0.0, 0.0]);
        let mut buf = Vec::new();
        assert_eq!(s.write_csv(&mut buf, 1).unwrap(), 2);
        assert_eq!(
            String::from_utf8(buf).unwrap(),
            "t_s,x_m,mode,jack,enables,anti_backlash\n\
             0.0000,0.10000000,auto,z1,x|y1,true\n\
             0.0200,0.00000000,fault,x,,false\n"
        );
        assert_eq!(s.pairs("t_s", "x_m")[0], (0.0, 0.09999999999999999));
        let mut buf = Vec::new();
        assert_eq!(s.write_csv(&mut buf, 2).unwrap(), 1);
    }

    #[test]
    fn checks_compare_against_their_limits_in_their_unit() {
        let c = Check::at_most("focus error y max [m] (Table 1)", 1.0, 1.0);
        assert!(c.passed);
        assert_eq!(c.name, "focus error y max (Table 1)");
        assert_eq!(c.unit, Unit::Metre);
        assert!(!Check::at_most("a [s]", 1.1, 1.0).passed);
        assert!(Check::at_least("b", 3.0, 2.0).passed);
        assert_eq!(Check::at_least("b", 3.0, 2.0).unit, Unit::Count);
        let h = Check::holds("c", false).why("because");
        assert!(!h.passed);
        assert_eq!(h.why.as_deref(), Some("because"));
        assert_eq!(Check::holds("d", true).why("unused").why, None);
        let j = serde_json::to_value(&h).unwrap();
        assert_eq!(j["value"], false);
        assert_eq!(j["operator"], "==");
        assert_eq!(j["unit"], "bool");
        let inf = serde_json::to_value(Check::at_most("never [s]", f64::INFINITY, 2.0)).unwrap();
        assert!(inf["value"].is_null());
    }
}
