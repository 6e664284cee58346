//! The common shape of every scenario's result, so the CLI and the tests treat them alike.

use serde_json::Value;

use crate::report::{Check, InterlockEvent, TimeSeries};

/// One plot a scenario asks for: line series over a common x axis.
#[derive(Clone, Debug, PartialEq)]
pub struct PlotSpec {
    /// File stem (the CLI adds `.png`).
    pub file: String,
    /// Title.
    pub title: String,
    /// X-axis label with unit.
    pub x_label: String,
    /// Y-axis label with unit.
    pub y_label: String,
    /// Named series of `(x, y)` points.
    pub series: Vec<(String, Vec<(f64, f64)>)>,
}

/// A finished scenario run.
#[derive(Clone, Debug)]
pub struct Outcome {
    /// Scenario name as on the command line (`track`, `steps`, `fault-estop`, …).
    pub scenario: String,
    /// All checks passed.
    pub passed: bool,
    /// The checks, in the order they were made.
    pub checks: Vec<Check>,
    /// Interlock events seen during the run.
    pub interlocks: Vec<InterlockEvent>,
    /// Simulated time [s].
    pub sim_duration_s: f64,
    /// Wall-clock time of the run [s].
    pub wall_s: f64,
    /// Simulated time per wall-clock time.
    pub realtime_factor: f64,
    /// CPU time of the run's thread [s] (`None` where the platform does not say).
    pub cpu_s: Option<f64>,
    /// Scenario-specific figures (merged into the JSON summary).
    pub figures: serde_json::Map<String, Value>,
    /// Time series to write as CSV (file stem, data).
    pub series: Vec<(String, TimeSeries)>,
    /// Plots to draw.
    pub plots: Vec<PlotSpec>,
}

impl Outcome {
    /// A new outcome; `passed` is computed from the checks.
    pub fn new(scenario: impl Into<String>, checks: Vec<Check>) -> Self {
        let passed = !checks.is_empty() && checks.iter().all(|c| c.passed);
        Self {
            scenario: scenario.into(),
            passed,
            checks,
            interlocks: Vec::new(),
            sim_duration_s: 0.0,
            wall_s: 0.0,
            realtime_factor: 0.0,
            cpu_s: None,
            figures: serde_json::Map::new(),
            series: Vec::new(),
            plots: Vec::new(),
        }
    }

    /// Record the timing of the run.
    pub fn timed(mut self, sim_duration_s: f64, wall_s: f64) -> Self {
        self.sim_duration_s = sim_duration_s;
        self.wall_s = wall_s;
        self.realtime_factor = if wall_s > 0.0 {
            sim_duration_s / wall_s
        } else {
            0.0
        };
        self
    }

    /// Record the CPU time of the run's thread (simulated time per CPU second is then the
    /// real-time factor on one otherwise idle core).
    pub fn cpu(mut self, cpu_s: Option<f64>) -> Self {
        self.cpu_s = cpu_s;
        self
    }

    /// Simulated time per CPU second of the run's thread.
    pub fn realtime_factor_cpu(&self) -> Option<f64> {
        self.cpu_s
            .filter(|&c| c > 0.0)
            .map(|c| self.sim_duration_s / c)
    }

    /// Add a figure to the summary.
    pub fn figure(mut self, key: &str, value: impl Into<Value>) -> Self {
        self.figures.insert(key.to_string(), value.into());
        self
    }

    /// The JSON summary: scenario, passed, timing, figures, checks and interlock events.
    pub fn summary(&self) -> Value {
        let mut m = serde_json::Map::new();
        m.insert("scenario".into(), self.scenario.clone().into());
        m.insert("passed".into(), self.passed.into());
        m.insert("sim_duration_s".into(), self.sim_duration_s.into());
        m.insert("wall_s".into(), self.wall_s.into());
        m.insert("realtime_factor".into(), self.realtime_factor.into());
        m.insert("cpu_s".into(), self.cpu_s.into());
        m.insert(
            "realtime_factor_cpu".into(),
            self.realtime_factor_cpu().into(),
        );
        for (k, v) in &self.figures {
            m.insert(k.clone(), v.clone());
        }
        m.insert(
            "interlocks".into(),
            serde_json::to_value(&self.interlocks).unwrap_or(Value::Null),
        );
        m.insert(
            "checks".into(),
            serde_json::to_value(&self.checks).unwrap_or(Value::Null),
        );
        Value::Object(m)
    }

    /// The checks that failed.
    pub fn failures(&self) -> Vec<&Check> {
        self.checks.iter().filter(|c| !c.passed).collect()
    }
}
