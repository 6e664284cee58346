//! `track`: the main job. A realistic antenna pass with the firmware in the loop.
//!
//! The antenna rises from 10° to 88° elevation and comes back at up to 0.25 deg/s
//! ([`PassProfile::TRACK`]); at the top the SRC selects another feed cone (feed 1 → feed 2, the
//! shortest way). At start-up the SRC downloads the offset table sampled from the plant's
//! deformation model and requests auto mode; from then on the firmware keeps the subreflector
//! at best focus from the 20 Hz elevation alone. The focus error is the true pose of the
//! subreflector (from the simulated jacks) against the true best focus at the true elevation,
//! measured from the start of the rise to the end of the pass, against Table 1's 0.05 mm.

use std::time::Instant;

use firmware::protocol::Mode;

use super::record::Recorder;
use super::{Options, Outcome, PlotSpec, Progress, ScenarioError};
use crate::hil::{table_from_plant, Hil, HilConfig, Target};
use crate::profile::PassProfile;
use crate::report::Check;

/// Table 1 linear position accuracy [m].
pub const LINEAR_ACCURACY_M: f64 = 0.00005;
/// Table 1 rotation accuracy [deg].
pub const ROTATION_ACCURACY_DEG: f64 = 0.0022;

/// Feed cone selected at the start of the pass.
pub const FEED_START: u8 = 1;
/// Feed cone selected at the top of the pass.
pub const FEED_TOP: u8 = 2;

fn feed_angle_deg(opts: &Options, feed: u8) -> f64 {
    let i = usize::from(feed.saturating_sub(1)).min(2);
    opts.settings.rotation.feeds_deg[i].to_num::<f64>()
}

/// Run the track scenario.
pub fn track(opts: &Options, progress: Progress<'_>) -> Result<Outcome, ScenarioError> {
    track_on(opts, progress, None)
}

/// Run the track scenario with the scans on `target` (processor-in-the-loop) instead of this
/// host's controller when one is given; its own figures join the outcome's.
pub fn track_on(
    opts: &Options,
    progress: Progress<'_>,
    target: Option<Box<dyn Target>>,
) -> Result<Outcome, ScenarioError> {
    let profile = match opts.duration_s {
        None => PassProfile::TRACK,
        Some(d) => PassProfile::TRACK.stretched_to(d).ok_or_else(|| {
            ScenarioError::BadOption(
                "duration",
                format!(
                    "{d} s is shorter than the pass at 0.25 deg/s ({:.0} s)",
                    PassProfile::TRACK.duration_s()
                ),
            )
        })?,
    };
    let duration_s = profile.duration_s();
    let feed_change_s = profile.lead_in_s + profile.ramp_s();
    let window_start_s = profile.lead_in_s;

    let mut plant = opts.plant()?;
    plant
        .set_inputs(plant_sim::assembly::AssemblyInputs {
            elevation_deg: profile.elevation_deg(0.0),
            ..Default::default()
        })
        .map_err(ScenarioError::Plant)?;
    plant.place_at_best_focus();
    let start_angle = feed_angle_deg(opts, FEED_START);
    let top_angle = feed_angle_deg(opts, FEED_TOP);
    plant.place_rotation_deg(start_angle);
    let table = table_from_plant(&plant);
    let config = HilConfig {
        src_link: opts.src_link,
        asc_link: opts.asc_link,
        seed: opts.seed,
        ..HilConfig::tracking(opts.settings, Some(table), FEED_START)
    };
    let mut hil = Hil::new(plant, config, Box::new(move |t| profile.elevation_deg(t)))?;
    if let Some(t) = target {
        hil.set_target(t);
    }

    let wall = Instant::now();
    let cpu0 = crate::cputime::thread_cpu_s();
    let mut rec = Recorder::new(5);
    let mut feed_changed = false;
    let mut auto_at_s: Option<f64> = None;
    let mut left_auto = false;
    let mut rot_last_outside_s = feed_change_s;
    let mut next_progress = 0.0;
    while hil.time_s() < duration_s {
        hil.step()?;
        let t = hil.time_s();
        if !feed_changed && t >= feed_change_s {
            feed_changed = true;
            let mut c = hil.src.command();
            c.rotation = Hil::feed_command(FEED_TOP);
            hil.src.set_command(c);
        }
        let mode = Some(hil.mode());
        if mode == Some(Mode::Auto) && auto_at_s.is_none() {
            auto_at_s = Some(t);
        }
        let in_window = t >= window_start_s;
        if in_window && mode != Some(Mode::Auto) {
            left_auto = true;
        }
        if feed_changed && (hil.plant.pose().rotation_deg - top_angle).abs() > ROTATION_ACCURACY_DEG
        {
            rot_last_outside_s = t;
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
    let table_ok =
        status.is_some_and(|s| s.flags & firmware::protocol::flags::TABLE_DOWNLOADED != 0);
    let rot_err = (hil.plant.pose().rotation_deg - top_angle).abs();
    let feed_settle_s = rot_last_outside_s - feed_change_s;
    let checks = vec![
        Check::holds("offset table downloaded and active", table_ok),
        Check::at_most(
            "auto mode reached before the rise [s]",
            auto_at_s.unwrap_or(f64::INFINITY),
            window_start_s,
        ),
        Check::holds("stayed in auto mode through the pass", !left_auto),
        Check::at_most(
            "focus error y max [m] (Table 1: 0.05 mm)",
            rec.focus_y.max_abs,
            LINEAR_ACCURACY_M,
        ),
        Check::at_most(
            "focus error z max [m] (Table 1: 0.05 mm)",
            rec.focus_z.max_abs,
            LINEAR_ACCURACY_M,
        ),
        Check::at_most("interlock events", rec.interlocks.len() as f64, 0.0),
        Check::at_most("axes past a final limit", violations as f64, 0.0),
        Check::at_most(
            "rotation error at the end [deg] (Table 1: 0.0022)",
            rot_err,
            ROTATION_ACCURACY_DEG,
        ),
        Check::at_most(
            "feed change settled [s] (120 deg at 4 deg/s, 1 deg/s^2: 34 s + margin)",
            feed_settle_s,
            60.0,
        ),
        Check::at_most("watchdog trips", hil.watchdog_trips() as f64, 0.0),
    ];
    let max_m = rec.focus_y.max_abs.max(rec.focus_z.max_abs);
    let rms_m = rec.focus_y.rms().max(rec.focus_z.rms());
    let mut out = Outcome::new("track", checks)
        .timed(hil.time_s(), wall_s)
        .cpu(cpu_s)
        .figure("focus_error_max_m", max_m)
        .figure("focus_error_rms_m", rms_m)
        .figure("focus_error_y_max_m", rec.focus_y.max_abs)
        .figure("focus_error_y_rms_m", rec.focus_y.rms())
        .figure("focus_error_z_max_m", rec.focus_z.max_abs)
        .figure("focus_error_z_rms_m", rec.focus_z.rms())
        .figure("final_limit_violations", violations as u64)
        .figure("motor_starts", rec.motor_starts.to_vec())
        .figure("peak_current_a", rec.peak_current_a.to_vec())
        .figure("feed_change_at_s", feed_change_s)
        .figure("feed_settle_s", feed_settle_s)
        .figure("window_start_s", window_start_s)
        .figure("auto_mode_at_s", auto_at_s)
        .figure("scans", hil.scans())
        .figure("src_retries", hil.src.stats().retries)
        .figure("exec_max_us", status.map_or(0, |s| s.exec_max_us))
        .figure("overruns", status.map_or(0, |s| s.overrun_count));
    for (k, v) in target_figures {
        out = out.figure(&k, v);
    }
    out.interlocks = rec.interlocks.clone();
    out.plots = track_plots(&rec.series);
    out.series.push(("track".into(), rec.series));
    Ok(out)
}

fn track_plots(s: &crate::report::TimeSeries) -> Vec<PlotSpec> {
    let mm = |col: &str| -> Vec<(f64, f64)> {
        s.pairs("t_s", col)
            .into_iter()
            .map(|(t, v)| (t, v * 1e3))
            .collect()
    };
    let t_end = s.rows.last().map_or(0.0, |r| r[0]);
    let band = |v: f64| vec![(0.0, v), (t_end, v)];
    vec![
        PlotSpec {
            file: "focus_error".into(),
            title: "Focus error (pose - true best focus)".into(),
            x_label: "time [s]".into(),
            y_label: "error [mm]".into(),
            series: vec![
                ("y".into(), mm("focus_error_y_m")),
                ("z".into(), mm("focus_error_z_m")),
                ("+0.05 mm (Table 1)".into(), band(0.05)),
                ("-0.05 mm".into(), band(-0.05)),
            ],
        },
        PlotSpec {
            file: "elevation".into(),
            title: "Antenna elevation".into(),
            x_label: "time [s]".into(),
            y_label: "elevation [deg]".into(),
            series: vec![("elevation".into(), s.pairs("t_s", "elevation_deg"))],
        },
        PlotSpec {
            file: "jacks".into(),
            title: "Jack positions".into(),
            x_label: "time [s]".into(),
            y_label: "travel [mm]".into(),
            series: ["x", "y1", "y2", "z1", "z2", "z3"]
                .iter()
                .map(|j| ((*j).to_string(), mm(&format!("jack_{j}_m"))))
                .collect(),
        },
        PlotSpec {
            file: "rotation".into(),
            title: "Rotation angle".into(),
            x_label: "time [s]".into(),
            y_label: "angle [deg]".into(),
            series: vec![("rotation".into(), s.pairs("t_s", "rotation_deg"))],
        },
    ]
}
