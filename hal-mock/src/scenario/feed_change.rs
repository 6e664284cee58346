//! `feed-change`: every feed cone from every other, the shortest way, and holding under the
//! disturbance torque with the anti-backlash preload on and off.
//!
//! For each ordered pair of the three feed cones the ring starts at rest at the first feed, the
//! SRC selects the second (manual mode, antenna standing at 45°), and the run records the
//! direction taken (against the shortest route within the controller's rotation limits), the
//! settle time into Table 1's 0.0022 deg, and then the largest error while holding for 20 s
//! under the plant's sinusoidal disturbance torque (which reverses the load on the gear). Each
//! pair runs with the preload of the settings (anti-backlash on) and with preload 0 (off).

use std::time::Instant;

use firmware::interlocks::Interlocks;
use firmware::protocol::Mode;
use firmware::settings::Settings;

use super::manual::standing_hil;
use super::outcome::{Line, LineStyle, Panel};
use super::{Options, Outcome, PlotSpec, Progress, ScenarioError};
use crate::report::{Check, TimeSeries};

/// Time allowed for a feed change \[s\]: the longest route the rotation limits leave between two
/// feeds of the default settings is 240 deg (feed 1 at −120° to feed 3 at +120° cannot pass
/// through ±180° inside ±185°), 60 s at 4 deg/s plus 4 s of 1 deg/s² ramps, plus margin.
pub const SETTLE_LIMIT_S: f64 = 80.0;
/// Holding time after settling \[s\] (two periods of the disturbance).
pub const HOLD_S: f64 = 20.0;

/// The shortest signed route \[deg\] from `from` to `goal` that stays inside `[min, max]`.
pub fn shortest_route_deg(from: f64, goal: f64, min: f64, max: f64) -> Option<f64> {
    let mut d = (goal - from).rem_euclid(360.0);
    if d > 180.0 {
        d -= 360.0;
    }
    let alt = if d > 0.0 { d - 360.0 } else { d + 360.0 };
    [d, alt]
        .into_iter()
        .filter(|r| (min..=max).contains(&(from + r)))
        .min_by(|a, b| a.abs().total_cmp(&b.abs()))
}

/// One feed change.
#[derive(Clone, Debug)]
pub struct FeedRun {
    /// From feed (1..=3).
    pub from: u8,
    /// To feed.
    pub to: u8,
    /// Anti-backlash preload on.
    pub anti_backlash: bool,
    /// Route the ring took: final − start angle \[deg\].
    pub route_deg: f64,
    /// Expected shortest route \[deg\].
    pub expected_route_deg: f64,
    /// Direction of the first motion (+1 / −1 / 0).
    pub first_direction: f64,
    /// Settle time into the accuracy band \[s\] (`None`: never).
    pub settle_s: Option<f64>,
    /// Largest |error| while holding \[deg\].
    pub hold_error_deg: f64,
    /// RMS error while holding \[deg\].
    pub hold_rms_deg: f64,
    /// Interlock bits seen.
    pub interlocks_seen: Interlocks,
    /// Samples (t, angle) for plots.
    pub trace: Vec<(f64, f64)>,
    /// Simulated time \[s\].
    pub sim_s: f64,
}

/// Run one feed change.
pub fn run_feed_change(
    opts: &Options,
    from: u8,
    to: u8,
    anti_backlash: bool,
) -> Result<FeedRun, ScenarioError> {
    let mut settings: Settings = opts.settings;
    if !anti_backlash {
        settings.rotation.preload_counts = 0;
    }
    let feed = |n: u8| settings.rotation.feeds_deg[usize::from(n - 1)].to_f64();
    let (start, goal) = (feed(from), feed(to));
    let min = settings.rotation.min_deg.to_f64();
    let max = settings.rotation.max_deg.to_f64();
    let expected = shortest_route_deg(start, goal, min, max).unwrap_or(f64::NAN);
    let mut hil = standing_hil(opts, settings, false, start, from, Mode::Manual)?;
    hil.run_until(2.0, |_| {})?;
    let t0 = hil.time_s();
    let mut c = hil.src.command();
    c.rotation = crate::hil::Hil::feed_command(to);
    hil.src.set_command(c);
    let mut first_direction = 0.0;
    let mut last_outside = t0;
    let mut interlocks_seen = Interlocks::empty();
    let mut trace = Vec::new();
    let target = start + expected;
    while hil.time_s() < t0 + SETTLE_LIMIT_S {
        hil.step()?;
        let a = hil.plant.pose().rotation_deg;
        if first_direction == 0.0 && (a - start).abs() > 0.01 {
            first_direction = (a - start).signum();
        }
        if (a - target).abs() > opts.article.positioner.rotation_accuracy_deg {
            last_outside = hil.time_s();
        }
        let il = hil.controller.interlocks();
        interlocks_seen |= il.active() | il.latched();
        if hil.scans().is_multiple_of(5) {
            trace.push((hil.time_s() - t0, a));
        }
        // Settled for 2 s: start holding.
        if hil.time_s() - last_outside > 2.0 {
            break;
        }
    }
    let settled = hil.time_s() - last_outside > 2.0;
    let settle_s = settled.then_some(last_outside - t0);
    let route_deg = hil.plant.pose().rotation_deg - start;
    let hold_from = hil.time_s();
    let mut hold_max: f64 = 0.0;
    let mut sum_sq = 0.0;
    let mut n = 0.0;
    while hil.time_s() < hold_from + HOLD_S {
        hil.step()?;
        let e = hil.plant.pose().rotation_deg - target;
        hold_max = hold_max.max(e.abs());
        sum_sq += e * e;
        n += 1.0;
        let il = hil.controller.interlocks();
        interlocks_seen |= il.active() | il.latched();
        if hil.scans().is_multiple_of(5) {
            trace.push((hil.time_s() - t0, hil.plant.pose().rotation_deg));
        }
    }
    Ok(FeedRun {
        from,
        to,
        anti_backlash,
        route_deg,
        expected_route_deg: expected,
        first_direction,
        settle_s,
        hold_error_deg: hold_max,
        hold_rms_deg: if n > 0.0 { (sum_sq / n).sqrt() } else { 0.0 },
        interlocks_seen,
        trace,
        sim_s: hil.time_s(),
    })
}

fn settings_feed(opts: &Options, n: u8) -> f64 {
    opts.settings.rotation.feeds_deg[usize::from(n.clamp(1, 3) - 1)].to_f64()
}

/// Run the feed-change scenario.
pub fn feed_change(opts: &Options, progress: Progress<'_>) -> Result<Outcome, ScenarioError> {
    let wall = Instant::now();
    let pairs: Vec<(u8, u8)> = (1..=3)
        .flat_map(|a| (1..=3).filter(move |&b| b != a).map(move |b| (a, b)))
        .collect();
    let mut checks = Vec::new();
    let mut rows = Vec::new();
    let mut sim_s = 0.0;
    let mut series = TimeSeries::new(&["from", "to", "anti_backlash", "t_s", "angle_deg"]);
    let mut plot = Vec::new();
    let mut plot_err = Vec::new();
    let mut hold_on: f64 = 0.0;
    let mut hold_off: f64 = 0.0;
    let total = (pairs.len() * 2) as f64;
    let mut done = 0.0;
    for (from, to) in pairs {
        for ab in [true, false] {
            let r = run_feed_change(opts, from, to, ab)?;
            sim_s += r.sim_s;
            let tag = format!(
                "{from}->{to} anti-backlash {}",
                if ab { "on" } else { "off" }
            );
            if ab {
                checks.push(Check::at_most(
                    format!("{tag}: route [deg] is the shortest (|route - expected|)"),
                    (r.route_deg - r.expected_route_deg).abs(),
                    opts.article.positioner.rotation_accuracy_deg,
                ));
                checks.push(Check::holds(
                    format!("{tag}: first motion in the shortest direction"),
                    r.first_direction == r.expected_route_deg.signum(),
                ));
                checks.push(Check::at_most(
                    format!("{tag}: settle time into 0.0022 deg [s]"),
                    r.settle_s.unwrap_or(f64::INFINITY),
                    SETTLE_LIMIT_S,
                ));
                checks.push(Check::at_most(
                    format!("{tag}: holding error under disturbance [deg] (Table 1: 0.0022)"),
                    r.hold_error_deg,
                    opts.article.positioner.rotation_accuracy_deg,
                ));
                checks.push(Check::holds(
                    format!("{tag}: no interlock"),
                    r.interlocks_seen.is_empty(),
                ));
                hold_on = hold_on.max(r.hold_error_deg);
            } else {
                hold_off = hold_off.max(r.hold_error_deg);
            }
            rows.push(serde_json::json!({
                "from": from, "to": to, "anti_backlash": ab,
                "route_deg": r.route_deg, "expected_route_deg": r.expected_route_deg,
                "settle_s": r.settle_s, "hold_error_max_deg": r.hold_error_deg,
                "hold_error_rms_deg": r.hold_rms_deg, "interlocks": r.interlocks_seen.bits(),
            }));
            for (t, a) in &r.trace {
                series.push(vec![
                    f64::from(from),
                    f64::from(to),
                    if ab { 1.0 } else { 0.0 },
                    *t,
                    *a,
                ]);
            }
            if from == 1 && to == 2 {
                let target = settings_feed(opts, from) + r.expected_route_deg;
                let err: Vec<(f64, f64)> = r
                    .trace
                    .iter()
                    .map(|(t, a)| (*t, (a - target) * 1e3))
                    .collect();
                let style = if ab {
                    LineStyle::Solid
                } else {
                    LineStyle::Dashed
                };
                plot.push(Line::new(tag.clone(), r.trace.clone()).styled(style));
                plot_err.push(Line::new(tag.clone(), err).styled(style));
            }
            done += 1.0;
            progress(done / total);
        }
    }
    checks.push(Check::at_least(
        "anti-backlash off holds measurably worse (off / on holding error) [ratio]",
        if hold_on > 0.0 {
            hold_off / hold_on
        } else {
            f64::INFINITY
        },
        2.0,
    ));
    let mut out = Outcome::new("feed-change", checks)
        .timed(sim_s, wall.elapsed().as_secs_f64())
        .figure("hold_error_max_on_deg", hold_on)
        .figure("hold_error_max_off_deg", hold_off)
        .figure("changes", serde_json::Value::Array(rows));
    let lim = opts.article.positioner.rotation_accuracy_deg * 1e3;
    out.plots.push(PlotSpec {
        file: "feed_1_to_2".into(),
        title: "Feed 1 → 2, then holding under the disturbance torque".into(),
        x_label: "time after the command [s]".into(),
        panels: vec![
            Panel::lines("ring angle [deg]", plot),
            Panel {
                y_range: Some((-6.0 * lim, 6.0 * lim)),
                ..Panel::lines("error from the feed [mdeg] (clipped)", plot_err)
                    .band(lim, "Table 1")
            },
        ],
        markers: Vec::new(),
    });
    out.series.push(("feed_change".into(), series));
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shortest_route_respects_limits() {
        assert_eq!(shortest_route_deg(-120.0, 0.0, -185.0, 185.0), Some(120.0));
        assert_eq!(shortest_route_deg(0.0, -120.0, -185.0, 185.0), Some(-120.0));
        // -120 -> +120: 120 deg the short way through 180 would reach -240: outside.
        assert_eq!(
            shortest_route_deg(-120.0, 120.0, -185.0, 185.0),
            Some(240.0)
        );
        assert_eq!(
            shortest_route_deg(-120.0, 120.0, -360.0, 360.0),
            Some(-120.0)
        );
    }
}
