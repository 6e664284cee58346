//! `track`: the main job. A realistic antenna pass with the firmware in the loop.
//!
//! The antenna follows a [`PassPlan`]: by default it rises from 10° to 88° elevation and comes
//! back at up to 0.25 deg/s ([`PassProfile::TRACK`](crate::profile::PassProfile::TRACK)), and
//! at the top the SRC selects another feed cone (feed 1 → feed 2, the shortest way); a user's
//! plan brings its own elevation samples, offset table and feed change. At start-up the SRC
//! downloads the offset table (sampled from the plant's deformation model, or the user's) and
//! requests auto mode; from then on the firmware keeps the subreflector at best focus from the
//! 20 Hz elevation alone. The focus error is the true pose of the subreflector (from the
//! simulated jacks) against the true best focus at the true elevation, measured from the
//! start of the window to the end of the pass, against Table 1's linear accuracy as given in
//! the article parameters (`positioner.linear_accuracy_m`).

use std::time::Instant;

use firmware::protocol::Mode;
use firmware::table::TablePoint;

use super::feed_change::shortest_route_deg;
use super::outcome::{Event, Line, LineStyle, Marker, Panel};
use super::record::Recorder;
use super::{Options, Outcome, PlotSpec, Progress, ScenarioError};
use crate::hil::{table_from_plant, Hil, HilConfig, Target};
use crate::profile::{PassPlan, PassProfile};
use crate::report::{Check, TimeSeries, DRIVE_NAMES};
use plant_sim::assembly::JACKS;

/// Table 1 linear position accuracy \[m\] (the article's value; the checks use the one in the
/// parameters they are given).
pub const LINEAR_ACCURACY_M: f64 = 0.00005;
/// Table 1 rotation accuracy \[deg\] (the article's value; see [`LINEAR_ACCURACY_M`]).
pub const ROTATION_ACCURACY_DEG: f64 = 0.0022;

/// The name of the pass's watchdog check, whose value is the run's watchdog trips (the
/// campaign reads it by this name).
pub const WATCHDOG_CHECK: &str = "watchdog trips";

/// Feed cone selected at the start of the default pass.
pub const FEED_START: u8 = 1;
/// Feed cone selected at the top of the default pass.
pub const FEED_TOP: u8 = 2;

/// Time allowed for a feed change beyond the least time of its route at the controller's
/// speed and acceleration limits \[s\]: the default pass's 120° change takes 34 s at least and
/// is allowed 60 s.
pub const FEED_SETTLE_MARGIN_S: f64 = 26.0;

fn feed_angle_deg(opts: &Options, feed: u8) -> f64 {
    let i = usize::from(feed.saturating_sub(1)).min(2);
    opts.settings.rotation.feeds_deg[i].to_f64()
}

/// Run the default track scenario (the built-in pass, stretched to `opts.duration_s` if set).
pub fn track(opts: &Options, progress: Progress<'_>) -> Result<Outcome, ScenarioError> {
    let plan = PassPlan::default_pass(opts.duration_s).ok_or_else(|| {
        ScenarioError::BadOption(
            "duration",
            format!(
                "{} s is outside {:.0}..{:.0} s (the pass at 0.25 deg/s .. one day)",
                opts.duration_s.unwrap_or(0.0),
                PassProfile::TRACK.duration_s(),
                crate::profile::MAX_PASS_S
            ),
        )
    })?;
    track_pass(opts, &plan, None, None, progress)
}

/// Run a pass: `plan` gives elevation and feeds, `table` the offset table the SRC downloads
/// (`None`: the one sampled from the plant's deformation model), `target` the scans' processor
/// (`None`: this host's controller; `Some`: processor-in-the-loop, whose own figures join the
/// outcome's).
pub fn track_pass(
    opts: &Options,
    plan: &PassPlan,
    table: Option<Vec<TablePoint>>,
    target: Option<Box<dyn Target>>,
    progress: Progress<'_>,
) -> Result<Outcome, ScenarioError> {
    let duration_s = plan.duration_s();
    let window_start_s = plan.window_start_s;
    let accuracy_m = opts.article.positioner.linear_accuracy_m;
    let rot_accuracy_deg = opts.article.positioner.rotation_accuracy_deg;

    let mut plant = opts.plant()?;
    plant
        .set_inputs(plant_sim::assembly::AssemblyInputs {
            elevation_deg: plan.elevation.elevation_deg(0.0),
            ..Default::default()
        })
        .map_err(ScenarioError::Plant)?;
    plant.place_at_best_focus();
    let start_angle = feed_angle_deg(opts, plan.feed_start);
    let final_feed = plan.feed_change.map_or(plan.feed_start, |f| f.to);
    let top_angle = feed_angle_deg(opts, final_feed);
    plant.place_rotation_deg(start_angle);
    let user_table = table.is_some();
    let table = table.unwrap_or_else(|| table_from_plant(&plant, &opts.settings));
    let config = HilConfig {
        src_link: opts.src_link,
        asc_link: opts.asc_link,
        seed: opts.seed,
        ..HilConfig::tracking(opts.settings, Some(table), plan.feed_start)
    };
    let elevation = plan.elevation.clone();
    let mut hil = Hil::new(plant, config, Box::new(move |t| elevation.elevation_deg(t)))?;
    if let Some(t) = target {
        hil.set_target(t);
    }
    let feed_change_s = plan.feed_change.map_or(duration_s, |f| f.at_s);

    let wall = Instant::now();
    let cpu0 = crate::cputime::thread_cpu_s();
    let mut rec = Recorder::new(5);
    let mut feed_changed = false;
    let mut auto_at_s: Option<f64> = None;
    let mut left_auto_at_s: Option<f64> = None;
    let mut rot_last_outside_s = feed_change_s;
    // Holding error of the ring: before the feed change against the start feed, after it from
    // the first scan within the accuracy against the new one.
    let mut rot_hold_max_deg: f64 = 0.0;
    let mut rot_settled = false;
    let mut next_progress = 0.0;
    while hil.time_s() < duration_s {
        hil.step()?;
        let t = hil.time_s();
        if let (false, Some(f)) = (feed_changed, plan.feed_change) {
            if t >= f.at_s {
                feed_changed = true;
                let mut c = hil.src.command();
                c.rotation = Hil::feed_command(f.to);
                hil.src.set_command(c);
            }
        }
        let mode = Some(hil.mode());
        if mode == Some(Mode::Auto) && auto_at_s.is_none() {
            auto_at_s = Some(t);
        }
        let in_window = t >= window_start_s;
        if in_window && mode != Some(Mode::Auto) && left_auto_at_s.is_none() {
            left_auto_at_s = Some(t);
        }
        let ring = hil.plant.pose().rotation_deg;
        if feed_changed && (ring - top_angle).abs() > rot_accuracy_deg {
            rot_last_outside_s = t;
        }
        if in_window {
            if !feed_changed {
                rot_hold_max_deg = rot_hold_max_deg.max((ring - start_angle).abs());
            } else {
                rot_settled |= (ring - top_angle).abs() <= rot_accuracy_deg;
                if rot_settled {
                    rot_hold_max_deg = rot_hold_max_deg.max((ring - top_angle).abs());
                }
            }
        }
        rec.record(&hil, in_window);
        if t >= next_progress {
            progress(t / duration_s);
            next_progress += duration_s / 100.0;
        }
    }
    progress(1.0);
    let wall_s = wall.elapsed().as_secs_f64();
    let cpu_s = crate::cputime::thread_cpu_s().zip(cpu0).map(|(b, a)| b - a);
    let target_figures = hil.finish_target()?;

    let violations = hil
        .plant
        .final_limit_violations()
        .iter()
        .filter(|&&v| v)
        .count();
    let status = hil.src.last_status().copied();
    let table_ok = status.is_some_and(|s| {
        s.flags
            .contains(firmware::protocol::StatusFlags::TABLE_DOWNLOADED)
    });
    let settings_ok = status.is_some_and(|s| {
        s.flags
            .contains(firmware::protocol::StatusFlags::SETTINGS_DOWNLOADED)
    });
    let rot_err = (hil.plant.pose().rotation_deg - top_angle).abs();
    let feed_settle_s = rot_last_outside_s - feed_change_s;
    let route_deg = shortest_route_deg(
        start_angle,
        top_angle,
        opts.settings.rotation.min_deg.to_f64(),
        opts.settings.rotation.max_deg.to_f64(),
    )
    .unwrap_or(0.0)
    .abs();
    let v = opts.settings.rotation.speed_limit_deg_per_s.to_f64();
    let a = opts.settings.rotation.accel_deg_per_s2.to_f64();
    let least_s = if route_deg > 0.0 {
        route_deg / v + v / a
    } else {
        0.0
    };

    // Why a check failed: facts of this run a servo engineer would look at first.
    let src = hil.src.stats();
    let links = link_note(opts, &src);
    let auto_note = match auto_at_s {
        None => format!("the controller never reached auto mode{links}"),
        Some(t) if t > window_start_s => format!(
            "auto mode only at {t:.1} s, {:.1} s into the measured pass{links}",
            t - window_start_s
        ),
        Some(_) => match left_auto_at_s {
            Some(t) => format!("the controller left auto mode at {t:.1} s{links}"),
            None => format!("in auto mode throughout{links}"),
        },
    };
    let worst = |col: &str| worst_at(&rec.series, col, window_start_s);
    let focus_why = |col: &str| match worst(col) {
        Some((t, _)) => format!("largest near {t:.1} s; {auto_note}"),
        None => auto_note.clone(),
    };
    let table_why = format!(
        "{} table commits, {} restarts, {} control messages given up{links}",
        src.tables_committed, src.table_restarts, src.given_up
    );
    let interlock_why = rec
        .interlocks
        .first()
        .map(|e| format!("first: {} {} at {:.2} s", e.name, e.event, e.t_s))
        .unwrap_or_default();
    let mut checks = vec![
        Check::holds("controller settings downloaded and in force", settings_ok).why(format!(
            "{} settings commits, {} restarts{links}",
            src.settings_committed, src.settings_restarts
        )),
        Check::holds("offset table downloaded and active", table_ok).why(table_why),
        Check::at_most(
            "auto mode reached before the measured pass [s]",
            auto_at_s.unwrap_or(f64::INFINITY),
            window_start_s,
        )
        .why(auto_note.clone()),
        Check::holds(
            "stayed in auto mode through the pass",
            left_auto_at_s.is_none(),
        )
        .why(auto_note.clone()),
        Check::at_most(
            "focus error y, max [m] (Table 1)",
            rec.focus_y.max_abs,
            accuracy_m,
        )
        .why(focus_why("focus_error_y_m")),
        Check::at_most(
            "focus error z, max [m] (Table 1)",
            rec.focus_z.max_abs,
            accuracy_m,
        )
        .why(focus_why("focus_error_z_m")),
        Check::at_most(
            "lateral x error, max [m] (Table 1)",
            rec.focus_true_x.max_abs,
            accuracy_m,
        ),
        Check::at_most("interlock events", rec.interlocks.len() as f64, 0.0).why(interlock_why),
        Check::at_most("axes past a final limit", violations as f64, 0.0),
        Check::at_most(
            "rotation error at the end [deg] (Table 1)",
            rot_err,
            rot_accuracy_deg,
        )
        .why(format!(
            "ring at {:.4}°, feed {final_feed} at {top_angle:.4}°",
            hil.plant.pose().rotation_deg
        )),
    ];
    if plan.feed_change.is_some() && route_deg > 0.0 {
        checks.push(
            Check::at_most(
                format!(
                    "feed change {}→{final_feed} settled [s] ({route_deg:.0}° takes {least_s:.0} s)",
                    plan.feed_start
                ),
                feed_settle_s,
                least_s + FEED_SETTLE_MARGIN_S,
            )
            .why(format!(
                "still {:.4}° from the feed at the end",
                rot_err.max(rot_accuracy_deg)
            )),
        );
    }
    checks.push(Check::at_most(
        WATCHDOG_CHECK,
        hil.watchdog_trips() as f64,
        0.0,
    ));
    let max_m = rec.focus_y.max_abs.max(rec.focus_z.max_abs);
    let rms_m = rec.focus_y.rms().max(rec.focus_z.rms());
    let named = |v: &[f64]| -> serde_json::Map<String, serde_json::Value> {
        DRIVE_NAMES
            .iter()
            .zip(v)
            .map(|(n, x)| ((*n).to_string(), serde_json::Value::from(*x)))
            .collect()
    };
    // Starts are counted inside the window, so the rate is per hour of measured pass.
    let window_h = (duration_s - window_start_s).max(1e-9) / 3600.0;
    let per_h = |n: &u64| (*n as f64 / window_h * 10.0).round() / 10.0;
    let (jack_starts, rot_starts) = rec.motor_starts.split_at(JACKS);
    let servo: Vec<f64> = rec.servo_error.iter().map(|s| s.max_abs).collect();
    let [gain_x_db, gain_ka_db] = rec.gain_loss_db;
    let survey = &hil.plant.params().realistic.survey;
    let survey_sigma_m = match opts.plant {
        plant_sim::assembly::PlantProfile::Ideal => [0.0, 0.0],
        plant_sim::assembly::PlantProfile::Realistic => [survey.sigma_y_m, survey.sigma_z_m],
    };
    let mut out = Outcome::new("track", checks)
        .timed(hil.time_s(), wall_s)
        .cpu(cpu_s)
        .figure("plant", opts.plant.name())
        .figure("seed", opts.seed)
        .figure("focus_error_max_m", max_m)
        .figure("focus_error_rms_m", rms_m)
        .figure(
            "focus_error_true_max_m",
            rec.focus_true_y.max_abs.max(rec.focus_true_z.max_abs),
        )
        .figure(
            "focus_error_true_rms_m",
            rec.focus_true_y.rms().max(rec.focus_true_z.rms()),
        )
        .figure("focus_error_true_x_max_m", rec.focus_true_x.max_abs)
        .figure(
            "gain_loss_db",
            serde_json::json!({ "x_band": gain_x_db, "ka_band": gain_ka_db }),
        )
        .figure("kinematics_error_max_m", rec.kinematics_error_m.to_vec())
        .figure("survey_error_sigma_m", survey_sigma_m.to_vec())
        .figure("focus_error_y_max_m", rec.focus_y.max_abs)
        .figure("focus_error_y_rms_m", rec.focus_y.rms())
        .figure("focus_error_z_max_m", rec.focus_z.max_abs)
        .figure("focus_error_z_rms_m", rec.focus_z.rms())
        .figure("linear_accuracy_m", accuracy_m)
        .figure("final_limit_violations", violations as u64)
        // the order of every per-jack array below
        .figure(
            "jacks",
            DRIVE_NAMES.get(..JACKS).unwrap_or_default().to_vec(),
        )
        .figure("motor_starts", jack_starts.to_vec())
        .figure(
            "motor_starts_per_hour",
            jack_starts.iter().map(per_h).collect::<Vec<_>>(),
        )
        .figure("rotation_motor_starts", rot_starts.to_vec())
        .figure(
            "rotation_motor_starts_per_hour",
            rot_starts.iter().map(per_h).collect::<Vec<_>>(),
        )
        // Under PIL the reference is the target's own: no servo error from here.
        .figure(
            "servo_error_max_m",
            (!hil.has_target()).then(|| rec.servo_error_max_m()),
        )
        .figure("servo_error_m", (!hil.has_target()).then(|| named(&servo)))
        .figure("peak_current_a", named(&rec.peak_current_a))
        .figure("mean_current_a", named(&rec.mean_current_a()))
        .figure("rotation_hold_max_deg", rot_hold_max_deg)
        .figure("rotation_backlash_open_scans", rec.backlash_open_scans)
        .figure("feed_start", plan.feed_start)
        .figure("feed_target", final_feed)
        .figure("feed_change_at_s", plan.feed_change.map(|f| f.at_s))
        .figure(
            "feed_settle_s",
            plan.feed_change
                .map(|_| (feed_settle_s * 1e3).round() / 1e3),
        )
        .figure("window_start_s", window_start_s)
        .figure("auto_mode_at_s", auto_at_s)
        .figure("user_table", user_table)
        .figure("scans", hil.scans())
        .figure("src_retries", src.retries)
        .figure("exec_max_us", status.map_or(0, |s| s.exec_max_us))
        .figure("overruns", status.map_or(0, |s| s.overrun_count));
    for (k, v) in target_figures {
        out = out.figure(&k, v);
    }
    out.interlocks = rec.interlocks.clone();
    out.events = plan
        .milestones
        .iter()
        .map(|(t, l)| Event {
            t_s: *t,
            label: (*l).to_string(),
        })
        .collect();
    if let Some(f) = plan.feed_change {
        out.events.push(Event {
            t_s: f.at_s,
            label: format!("feed {}→{}", plan.feed_start, f.to),
        });
    }
    if let Some(t) = auto_at_s {
        out.events.push(Event {
            t_s: t,
            label: "auto".into(),
        });
    }
    out.events.sort_by(|a, b| a.t_s.total_cmp(&b.t_s));
    let limits: Vec<(f64, f64)> = (0..6)
        .map(|j| {
            hil.plant
                .axis_limits(j)
                .map_or((f64::NAN, f64::NAN), |l| (l.soft_min, l.soft_max))
        })
        .collect();
    let ctx = PlotContext {
        accuracy_m,
        rot_accuracy_deg,
        start_angle,
        target_angle: top_angle,
        feed_change_s,
        soft_limits_m: limits,
    };
    out.plots = track_plots(&rec.series, &out.events, &ctx);
    out.series.push(("track".into(), rec.series));
    Ok(out)
}

/// Link impairments and SRC statistics, as a clause (empty on clean links without retries).
fn link_note(opts: &Options, src: &crate::src_sim::SrcStats) -> String {
    let l = opts.src_link;
    let mut parts = Vec::new();
    if l.latency_us > 0 {
        parts.push(format!("{} ms link latency", l.latency_us / 1000));
    }
    if l.bit_error_rate > 0.0 {
        parts.push(format!("bit-error rate {:e}", l.bit_error_rate));
    }
    if l.frame_loss > 0.0 {
        parts.push(format!("{:.1} % frame loss", l.frame_loss * 100.0));
    }
    if src.retries > 0 {
        parts.push(format!(
            "{} SRC retries (acknowledgement timeout {} ms)",
            src.retries,
            crate::src_sim::SrcConfig::default().ack_timeout_us / 1000
        ));
    }
    if parts.is_empty() {
        String::new()
    } else {
        format!(" ({})", parts.join(", "))
    }
}

/// Time and value of the largest |`col`| in the series from `from_s` on.
fn worst_at(s: &TimeSeries, col: &str, from_s: f64) -> Option<(f64, f64)> {
    s.pairs("t_s", col)
        .into_iter()
        .filter(|(t, _)| *t >= from_s)
        .max_by(|a, b| a.1.abs().total_cmp(&b.1.abs()))
}

/// What the track plots need besides the series.
struct PlotContext {
    accuracy_m: f64,
    rot_accuracy_deg: f64,
    start_angle: f64,
    target_angle: f64,
    feed_change_s: f64,
    soft_limits_m: Vec<(f64, f64)>,
}

fn track_plots(s: &TimeSeries, events: &[Event], ctx: &PlotContext) -> Vec<PlotSpec> {
    let scaled = |col: &str, k: f64| -> Vec<(f64, f64)> {
        s.pairs("t_s", col)
            .into_iter()
            .map(|(t, v)| (t, v * k))
            .collect()
    };
    let markers: Vec<Marker> = events
        .iter()
        .map(|e| Marker {
            x: e.t_s,
            label: e.label.clone(),
        })
        .collect();
    let acc_um = ctx.accuracy_m * 1e6;
    let focus = PlotSpec {
        file: "focus_error".into(),
        title: format!("Focus error (pose − the table's focus) against Table 1's ±{acc_um:.0} µm"),
        x_label: "time [s]".into(),
        panels: vec![
            Panel::lines(
                "y error [µm]",
                vec![Line::new("y", scaled("focus_error_y_m", 1e6))],
            )
            .band(acc_um, "Table 1"),
            Panel::lines(
                "z error [µm]",
                vec![Line::new("z", scaled("focus_error_z_m", 1e6))],
            )
            .band(acc_um, "Table 1"),
        ],
        markers: markers.clone(),
    };
    let true_focus = PlotSpec {
        file: "focus_error_true".into(),
        title: "True focus error (pose − true best focus; x: pose − 0)".into(),
        x_label: "time [s]".into(),
        panels: vec![Panel::lines(
            "error [µm]",
            vec![
                Line::new("y", scaled("focus_error_true_y_m", 1e6)),
                Line::new("z", scaled("focus_error_true_z_m", 1e6)),
                Line::new("x", scaled("pose_x_m", 1e6)),
            ],
        )
        .band(acc_um, "Table 1")],
        markers: markers.clone(),
    };
    let elevation = PlotSpec::single(
        "elevation",
        "Antenna elevation (the ASC's 20 Hz samples follow it)",
        "time [s]",
        Panel::lines(
            "elevation [deg]",
            vec![Line::new("elevation", s.pairs("t_s", "elevation_deg"))],
        ),
    )
    .marked(markers.clone());
    // One panel per axis, with its soft travel limits: jacks of one axis move together, so
    // the second and third are drawn dashed and dotted over the first, and the legend gives
    // how far apart they ever were.
    let jack = |j: usize| scaled(&format!("jack_{}_m", DRIVE_NAMES[j]), 1e3);
    let spread = |a: usize, b: usize| -> f64 {
        jack(a)
            .iter()
            .zip(jack(b))
            .map(|(p, q)| (p.1 - q.1).abs())
            .fold(0.0, f64::max)
            * 1e3
    };
    let axis_panel = |label: &str, js: &[usize]| -> Panel {
        let styles = [LineStyle::Solid, LineStyle::Dashed, LineStyle::Dotted];
        let lines = js
            .iter()
            .zip(styles)
            .enumerate()
            .map(|(k, (&j, st))| {
                let name = if k == 0 {
                    DRIVE_NAMES[j].to_string()
                } else {
                    format!(
                        "{} (≤ {:.1} µm from {})",
                        DRIVE_NAMES[j],
                        spread(js[0], j),
                        DRIVE_NAMES[js[0]]
                    )
                };
                Line::new(name, jack(j)).styled(st)
            })
            .collect();
        let (lo, hi) = ctx.soft_limits_m.get(js[0]).copied().unwrap_or((0.0, 0.0));
        Panel::lines(label, lines)
            .limit(hi * 1e3, "soft limit (Table 1)")
            .limit(lo * 1e3, "")
    };
    let jacks = PlotSpec {
        file: "jacks".into(),
        title: "Jack travel against the Table 1 travel limits".into(),
        x_label: "time [s]".into(),
        panels: vec![
            axis_panel("x [mm]", &[0]),
            axis_panel("y [mm]", &[1, 2]),
            axis_panel("z [mm]", &[3, 4, 5]),
        ],
        markers: markers.clone(),
    };
    // The ring angle, and its error from the selected feed on a scale where Table 1's
    // accuracy and the anti-backlash hold are visible.
    let target = |t: f64| {
        if t < ctx.feed_change_s {
            ctx.start_angle
        } else {
            ctx.target_angle
        }
    };
    let rot_err: Vec<(f64, f64)> = s
        .pairs("t_s", "rotation_deg")
        .into_iter()
        .map(|(t, a)| (t, (a - target(t)) * 1e3))
        .collect();
    let lim = ctx.rot_accuracy_deg * 1e3;
    let rotation = PlotSpec {
        file: "rotation".into(),
        title: "Rotation: ring angle, and its error from the selected feed".into(),
        x_label: "time [s]".into(),
        panels: vec![
            Panel::lines(
                "ring angle [deg]",
                vec![Line::new("angle", s.pairs("t_s", "rotation_deg"))],
            ),
            Panel {
                y_range: Some((-3.0 * lim, 3.0 * lim)),
                ..Panel::lines(
                    "error [mdeg] (clipped)",
                    vec![Line::new("angle − feed", rot_err)],
                )
                .band(lim, "Table 1")
            },
        ],
        markers,
    };
    vec![focus, true_focus, elevation, jacks, rotation]
}
