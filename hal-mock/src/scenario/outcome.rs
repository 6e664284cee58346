//! The common shape of every scenario's result, so the CLI and the tests treat them alike.
//!
//! An [`Outcome`] holds the checks, the figures, the interlock and scenario events, the time
//! series and the plots a scenario asks for ([`PlotSpec`]: panels of lines with limit bands and
//! event markers, or lanes of states over time). The front end draws and prints them; nothing
//! here knows about terminals or files.

use serde::Serialize;
use serde_json::Value;

use crate::report::{Check, InterlockEvent, TimeSeries};

/// How a line is drawn, so that curves lying on top of each other stay visible.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum LineStyle {
    /// Solid, 2 px.
    #[default]
    Solid,
    /// Dashed, drawn over solid lines.
    Dashed,
    /// Dotted, drawn over the others.
    Dotted,
    /// Thin solid limit or reference line (grey unless coloured by its position).
    Reference,
}

/// One named curve.
#[derive(Clone, Debug, PartialEq)]
pub struct Line {
    /// Legend text.
    pub name: String,
    /// `(x, y)` points.
    pub points: Vec<(f64, f64)>,
    /// Drawing style.
    pub style: LineStyle,
}

impl Line {
    /// A solid line.
    pub fn new(name: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self {
            name: name.into(),
            points,
            style: LineStyle::Solid,
        }
    }

    /// The same line in `style`.
    pub fn styled(mut self, style: LineStyle) -> Self {
        self.style = style;
        self
    }
}

/// A horizontal limit drawn across a panel (e.g. Table 1's ±0.05 mm).
#[derive(Clone, Debug, PartialEq)]
pub struct Band {
    /// Its y value.
    pub y: f64,
    /// Its label (drawn at the right end).
    pub label: String,
}

/// A vertical event marker (feed change, dwell, fault, acknowledge) on every panel.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Marker {
    /// Its x value.
    pub x: f64,
    /// Its label.
    pub label: String,
}

/// One lane of a state chart: the intervals during which a state held.
#[derive(Clone, Debug, PartialEq)]
pub struct Lane {
    /// The state's name (an interlock, a mode).
    pub name: String,
    /// `[start, end)` intervals.
    pub spans: Vec<(f64, f64)>,
}

/// One row of a horizontal bar chart (a tornado chart): the change at each of two sides, each
/// drawn as a bar from zero.
#[derive(Clone, Debug, PartialEq)]
pub struct BarRow {
    /// The row's label (drawn left of the axis).
    pub name: String,
    /// The change at the low side (drawn in the upper half of the row).
    pub low: f64,
    /// The change at the high side (drawn in the lower half of the row).
    pub high: f64,
}

/// Horizontal bars, one row per entry, top to bottom, with the legend names of the two sides.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Bars {
    /// Legend name of the low side (e.g. `-20 %`).
    pub low_label: String,
    /// Legend name of the high side (e.g. `+20 %`).
    pub high_label: String,
    /// The rows, top first.
    pub rows: Vec<BarRow>,
}

/// One panel of a plot: lines with bands, lanes, or horizontal bars; all panels share the x
/// axis.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Panel {
    /// Y-axis label with unit (lanes: a caption).
    pub y_label: String,
    /// The curves.
    pub lines: Vec<Line>,
    /// Horizontal limits.
    pub bands: Vec<Band>,
    /// State lanes (a lane panel has no lines).
    pub lanes: Vec<Lane>,
    /// Horizontal bars (a bar panel has no lines or lanes).
    pub bars: Option<Bars>,
    /// Fixed y range (`None`: fit the lines and bands).
    pub y_range: Option<(f64, f64)>,
    /// Logarithmic x axis.
    pub log_x: bool,
    /// Relative height (1 = normal).
    pub weight: u32,
}

impl Panel {
    /// A panel of lines.
    pub fn lines(y_label: impl Into<String>, lines: Vec<Line>) -> Self {
        Self {
            y_label: y_label.into(),
            lines,
            weight: 2,
            ..Self::default()
        }
    }

    /// The same panel with a symmetric limit band `±y` labelled `label`.
    pub fn band(mut self, y: f64, label: &str) -> Self {
        self.bands.push(Band {
            y,
            label: label.to_string(),
        });
        self.bands.push(Band {
            y: -y,
            label: String::new(),
        });
        self
    }

    /// The same panel with a one-sided limit at `y`.
    pub fn limit(mut self, y: f64, label: &str) -> Self {
        self.bands.push(Band {
            y,
            label: label.to_string(),
        });
        self
    }
}

/// One plot a scenario asks for.
#[derive(Clone, Debug, PartialEq)]
pub struct PlotSpec {
    /// File stem (the CLI adds `.png`).
    pub file: String,
    /// Title: what the plot shows.
    pub title: String,
    /// X-axis label with unit.
    pub x_label: String,
    /// Panels, top to bottom.
    pub panels: Vec<Panel>,
    /// Event markers drawn on every panel.
    pub markers: Vec<Marker>,
}

impl PlotSpec {
    /// A plot of one panel.
    pub fn single(file: &str, title: &str, x_label: &str, panel: Panel) -> Self {
        Self {
            file: file.to_string(),
            title: title.to_string(),
            x_label: x_label.to_string(),
            panels: vec![panel],
            markers: Vec::new(),
        }
    }

    /// The same plot with event markers.
    pub fn marked(mut self, markers: Vec<Marker>) -> Self {
        self.markers = markers;
        self
    }
}

/// Something that happened during a run at a known time (the scenario's own timeline: rise,
/// feed change, fault on, acknowledge).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Event {
    /// Simulation time \[s\].
    pub t_s: f64,
    /// What happened.
    pub label: String,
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
    /// The scenario's own events (markers on its plots).
    pub events: Vec<Event>,
    /// Simulated time \[s\].
    pub sim_duration_s: f64,
    /// Wall-clock time of the run \[s\].
    pub wall_s: f64,
    /// Simulated time per wall-clock time.
    pub realtime_factor: f64,
    /// CPU time of the run's thread \[s\] (`None` where the platform does not say).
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
            events: Vec::new(),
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

    /// The JSON summary of this run: scenario, passed, check totals, timing, figures, checks
    /// (value, limit, operator, unit, why), interlock events and scenario events.
    pub fn summary(&self) -> Value {
        let mut m = serde_json::Map::new();
        m.insert("scenario".into(), self.scenario.clone().into());
        m.insert("passed".into(), self.passed.into());
        let failed = self.failures().len();
        m.insert(
            "totals".into(),
            serde_json::json!({ "checks": self.checks.len(), "checks_failed": failed }),
        );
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
            "events".into(),
            serde_json::to_value(&self.events).unwrap_or(Value::Null),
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

    /// The first series that has column `name`, if any.
    pub fn series_with(&self, name: &str) -> Option<&TimeSeries> {
        self.series
            .iter()
            .map(|(_, s)| s)
            .find(|s| s.column_index(name).is_some())
    }

    /// A fault timeline of this run (`None` if it saw no interlock and injected no fault):
    /// focus error against Table 1's band on top, one lane per interlock below (active and
    /// latched spans), with markers where the fault began, where each interlock first tripped
    /// and where it was acknowledged. Built from the recorded events and series alone, so it
    /// works for every scenario that records them.
    pub fn fault_timeline(&self, accuracy_m: f64) -> Option<PlotSpec> {
        let onset = self.figures.get("fault_onset_s").and_then(Value::as_f64);
        if self.interlocks.is_empty() && onset.is_none() {
            return None;
        }
        let end = self.sim_duration_s;
        let mut lanes: Vec<Lane> = Vec::new();
        let mut open: Vec<(String, f64)> = Vec::new();
        for e in &self.interlocks {
            let key = match e.event {
                "active" | "cleared" => format!("{} active", e.name),
                _ => format!("{} latched", e.name),
            };
            match e.event {
                "active" | "latched" => open.push((key, e.t_s)),
                _ => {
                    if let Some(i) = open.iter().position(|(k, _)| *k == key) {
                        let (k, t0) = open.remove(i);
                        push_span(&mut lanes, k, (t0, e.t_s));
                    }
                }
            }
        }
        for (k, t0) in open {
            push_span(&mut lanes, k, (t0, end));
        }
        lanes.sort_by(|a, b| a.name.cmp(&b.name));
        let mut markers = Vec::new();
        if let Some(t) = onset {
            markers.push(Marker {
                x: t,
                label: "fault on".into(),
            });
        }
        if let Some(e) = self
            .interlocks
            .iter()
            .find(|e| e.event == "latched" || e.event == "active")
        {
            markers.push(Marker {
                x: e.t_s,
                label: format!("trip: {}", e.name),
            });
        }
        if let Some(e) = self.interlocks.iter().find(|e| e.event == "acknowledged") {
            markers.push(Marker {
                x: e.t_s,
                label: "acknowledged".into(),
            });
        }
        let mut panels = Vec::new();
        if let Some(s) = self.series_with("focus_error_y_m") {
            let um = |col: &str| -> Vec<(f64, f64)> {
                s.pairs("t_s", col)
                    .into_iter()
                    .map(|(t, v)| (t, v * 1e6))
                    .collect()
            };
            panels.push(
                Panel::lines(
                    "focus error [µm]",
                    vec![
                        Line::new("y", um("focus_error_y_m")),
                        Line::new("z", um("focus_error_z_m")).styled(LineStyle::Dashed),
                    ],
                )
                .band(accuracy_m * 1e6, "Table 1"),
            );
        }
        if let Some(s) = self.series_with("mode") {
            let mut mode_lanes: Vec<Lane> = Vec::new();
            let mut prev: Option<(f64, &str)> = None;
            for (t, code) in s.pairs("t_s", "mode") {
                let name = crate::report::mode_name(code);
                match prev {
                    Some((_, p)) if p == name => {}
                    Some((t0, p)) => {
                        push_span(&mut mode_lanes, format!("mode {p}"), (t0, t));
                        prev = Some((t, name));
                    }
                    None => prev = Some((t, name)),
                }
            }
            if let Some((t0, p)) = prev {
                push_span(&mut mode_lanes, format!("mode {p}"), (t0, end));
            }
            lanes.extend(mode_lanes);
        }
        panels.push(Panel {
            y_label: "interlocks and mode".into(),
            lanes,
            weight: 2,
            ..Panel::default()
        });
        Some(PlotSpec {
            file: "fault_timeline".into(),
            title: format!(
                "{}: focus error, interlocks and mode over time",
                self.scenario
            ),
            x_label: "time [s]".into(),
            panels,
            markers,
        })
    }
}

fn push_span(lanes: &mut Vec<Lane>, name: String, span: (f64, f64)) {
    match lanes.iter_mut().find(|l| l.name == name) {
        Some(l) => l.spans.push(span),
        None => lanes.push(Lane {
            name,
            spans: vec![span],
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fault_timeline_has_one_lane_per_interlock_state() {
        let mut o = Outcome::new("fault-x", vec![Check::holds("ok", true)]).timed(10.0, 1.0);
        o.interlocks = vec![
            InterlockEvent {
                t_s: 2.0,
                name: "ESTOP".into(),
                event: "latched",
            },
            InterlockEvent {
                t_s: 2.0,
                name: "ESTOP".into(),
                event: "active",
            },
            InterlockEvent {
                t_s: 4.0,
                name: "ESTOP".into(),
                event: "cleared",
            },
            InterlockEvent {
                t_s: 6.0,
                name: "ESTOP".into(),
                event: "acknowledged",
            },
        ];
        let p = o.fault_timeline(5e-5).expect("a timeline");
        let lanes = &p.panels.last().unwrap().lanes;
        assert_eq!(lanes.len(), 2);
        assert_eq!(lanes[0].name, "ESTOP active");
        assert_eq!(lanes[0].spans, vec![(2.0, 4.0)]);
        assert_eq!(lanes[1].spans, vec![(2.0, 6.0)]);
        assert_eq!(p.markers.len(), 2);
        let quiet = Outcome::new("track", vec![Check::holds("ok", true)]);
        assert!(quiet.fault_timeline(5e-5).is_none());
    }

    #[test]
    fn summary_has_totals_and_check_units() {
        let o = Outcome::new(
            "s",
            vec![
                Check::at_most("e [m]", 2.0, 1.0).why("too far"),
                Check::holds("ok", true),
            ],
        );
        let v = o.summary();
        assert_eq!(v["passed"], false);
        assert_eq!(v["totals"]["checks"], 2);
        assert_eq!(v["totals"]["checks_failed"], 1);
        assert_eq!(v["checks"][0]["unit"], "m");
        assert_eq!(v["checks"][0]["why"], "too far");
    }
}
