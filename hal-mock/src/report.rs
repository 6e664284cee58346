//! What a scenario reports: pass/fail checks, interlock events and time series.

use std::io::{self, Write};

use serde::Serialize;

/// One verdict of a scenario: a measured value against its limit.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Check {
    /// What is checked, e.g. "focus error y max ≤ 0.05 mm".
    pub name: String,
    /// The verdict.
    pub passed: bool,
    /// The measured value (SI units, named in `name`).
    pub value: f64,
    /// The limit it was held against.
    pub limit: f64,
}

impl Check {
    /// Passes when `value ≤ limit`.
    pub fn at_most(name: impl Into<String>, value: f64, limit: f64) -> Self {
        Self {
            name: name.into(),
            passed: value <= limit,
            value,
            limit,
        }
    }

    /// Passes when `value ≥ limit`.
    pub fn at_least(name: impl Into<String>, value: f64, limit: f64) -> Self {
        Self {
            name: name.into(),
            passed: value >= limit,
            value,
            limit,
        }
    }

    /// Passes when `ok`; value 1/0, limit 1.
    pub fn holds(name: impl Into<String>, ok: bool) -> Self {
        Self {
            name: name.into(),
            passed: ok,
            value: if ok { 1.0 } else { 0.0 },
            limit: 1.0,
        }
    }
}

/// An interlock appearing or going away, as the controller reported it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct InterlockEvent {
    /// Simulation time [s].
    pub t_s: f64,
    /// Interlock name (the controller's).
    pub name: String,
    /// "active", "cleared", "latched" or "acknowledged".
    pub event: &'static str,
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

    /// Write as CSV (header line, then one line per row).
    pub fn write_csv(&self, mut out: impl Write) -> io::Result<()> {
        writeln!(out, "{}", self.columns.join(","))?;
        for row in &self.rows {
            let mut first = true;
            for v in row {
                if !first {
                    out.write_all(b",")?;
                }
                first = false;
                write!(out, "{v}")?;
            }
            out.write_all(b"\n")?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_has_header_and_rows() {
        let mut s = TimeSeries::new(&["t_s", "x_m"]);
        s.push(vec![0.0, 1.5e-5]);
        s.push(vec![0.02]);
        s.push(vec![0.02, -2.0]);
        let mut buf = Vec::new();
        s.write_csv(&mut buf).unwrap();
        assert_eq!(
            String::from_utf8(buf).unwrap(),
            "t_s,x_m\n0,0.000015\n0.02,-2\n"
        );
        assert_eq!(s.pairs("t_s", "x_m"), vec![(0.0, 1.5e-5), (0.02, -2.0)]);
    }

    #[test]
    fn checks_compare_against_their_limits() {
        assert!(Check::at_most("a", 1.0, 1.0).passed);
        assert!(!Check::at_most("a", 1.1, 1.0).passed);
        assert!(Check::at_least("b", 3.0, 2.0).passed);
        assert!(!Check::holds("c", false).passed);
    }
}
