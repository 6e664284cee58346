//! Bounded numeric options: every number on the command line goes through one of these clap
//! value parsers, so a value out of range, negative where it cannot be, zero where it must be
//! positive, huge, NaN, infinite or not a number is refused while the command line is parsed:
//! exit 2, nothing run, nothing written, and the message names the option and its range.
//!
//! ```ignore
//! #[arg(long, allow_hyphen_values = true, value_parser = Real::new(0.0, 1.0))]
//! frame_loss: f64,
//! ```
//!
//! Options with these parsers take `allow_hyphen_values`, so `--frame-loss -0.1` reaches the
//! parser (and is refused for its range) instead of reading as an unknown flag `-0`.

use std::ffi::OsStr;

use clap::builder::TypedValueParser;
use clap::error::{Error, ErrorKind};

fn refuse(cmd: &clap::Command, arg: Option<&clap::Arg>, value: &OsStr, why: String) -> Error {
    let name = arg
        .and_then(clap::Arg::get_long)
        .map_or_else(|| "value".to_string(), |l| format!("--{l}"));
    let shown = value.to_string_lossy();
    let mut e = Error::raw(
        ErrorKind::ValueValidation,
        format!("invalid value {shown:?} for {name}: {why}\n"),
    );
    e = e.with_cmd(cmd);
    e
}

/// A real number within `[min, max]` (or `(min, max]` when `min` is excluded), in `unit`.
#[derive(Clone, Debug)]
pub struct Real {
    min: f64,
    max: f64,
    min_excluded: bool,
    unit: &'static str,
    nonzero: bool,
    min_magnitude: f64,
}

impl Real {
    /// A number in `min..=max`.
    pub fn new(min: f64, max: f64) -> Self {
        Self {
            min,
            max,
            min_excluded: false,
            unit: "",
            nonzero: false,
            min_magnitude: 0.0,
        }
    }

    /// A number in `min < x ≤ max`.
    pub fn above(min: f64, max: f64) -> Self {
        Self {
            min_excluded: true,
            ..Self::new(min, max)
        }
    }

    /// The same range, in `unit` (shown in the message).
    pub fn unit(mut self, unit: &'static str) -> Self {
        self.unit = unit;
        self
    }

    /// The same range without 0 (a step of zero, say).
    pub fn nonzero(mut self) -> Self {
        self.nonzero = true;
        self
    }

    /// The same range without the values closer to 0 than `m` (a step of 1e-300 m, say).
    pub fn min_magnitude(mut self, m: f64) -> Self {
        self.min_magnitude = m;
        self.nonzero = true;
        self
    }

    /// The range as the message and `--help` say it.
    pub fn describe(&self) -> String {
        let u = if self.unit.is_empty() {
            String::new()
        } else {
            format!(" {}", self.unit)
        };
        let lo = if self.min_excluded { "above " } else { "" };
        let nz = if self.min_magnitude > 0.0 {
            format!(", at least {} in size", self.min_magnitude)
        } else if self.nonzero {
            ", not 0".to_string()
        } else {
            String::new()
        };
        format!("must be {lo}{}..{}{u}{nz}", self.min, self.max)
    }

    /// Check `v` against the range (for values computed from other options).
    pub fn check(&self, v: f64) -> Result<f64, String> {
        let low_ok = if self.min_excluded {
            v > self.min
        } else {
            v >= self.min
        };
        if !v.is_finite() {
            Err(format!("{v} is not a finite number; {}", self.describe()))
        } else if !low_ok
            || v > self.max
            || (self.nonzero && v == 0.0)
            || v.abs() < self.min_magnitude
        {
            Err(self.describe())
        } else {
            Ok(v)
        }
    }
}

impl TypedValueParser for Real {
    type Value = f64;

    fn parse_ref(
        &self,
        cmd: &clap::Command,
        arg: Option<&clap::Arg>,
        value: &OsStr,
    ) -> Result<f64, Error> {
        let text = value.to_string_lossy();
        let v: f64 = text.trim().parse().map_err(|_| {
            refuse(
                cmd,
                arg,
                value,
                format!("not a number; {}", self.describe()),
            )
        })?;
        self.check(v).map_err(|why| refuse(cmd, arg, value, why))
    }
}

/// A whole number within `min..=max`.
#[derive(Clone, Debug)]
pub struct Whole {
    min: u64,
    max: u64,
}

impl Whole {
    /// A whole number in `min..=max`.
    pub fn new(min: u64, max: u64) -> Self {
        Self { min, max }
    }
}

impl TypedValueParser for Whole {
    type Value = u64;

    fn parse_ref(
        &self,
        cmd: &clap::Command,
        arg: Option<&clap::Arg>,
        value: &OsStr,
    ) -> Result<u64, Error> {
        let range = format!("must be a whole number in {}..={}", self.min, self.max);
        let text = value.to_string_lossy();
        let v: u64 = text
            .trim()
            .parse()
            .map_err(|_| refuse(cmd, arg, value, range.clone()))?;
        if (self.min..=self.max).contains(&v) {
            Ok(v)
        } else {
            Err(refuse(cmd, arg, value, range))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_refuse_what_they_should() {
        let p = Real::above(0.0, 10.0).unit("s");
        assert!(p.check(0.0).is_err());
        assert!(p.check(f64::NAN).is_err());
        assert!(p.check(10.0).is_ok());
        assert!(p.check(1e300).unwrap_err().contains("0..10 s"));
        let z = Real::new(-1.0, 1.0).nonzero();
        assert!(z.check(0.0).is_err());
        assert!(z.check(-0.5).is_ok());
    }
}
