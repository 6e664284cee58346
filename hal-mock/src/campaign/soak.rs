//! The soak: `hours` of simulated operation in one continuous HIL run, as a day at the
//! antenna would go.
//!
//! - **Sidereal passes.** Sources of seeded declination rise at [`ELEVATION_MIN_DEG`], transit
//!   and set as the sky turns at the sidereal rate, seen from Goldstone's latitude
//!   ([`LATITUDE_DEG`]). Between two passes the antenna waits [`GAP_S`] at the horizon
//!   elevation while it moves in azimuth to the next source, and the SRC selects a new feed
//!   cone. Every feed change is seeded.
//! - **Faults.** At seeded times, at least [`FAULT_SPACING_S`] apart, one of the fault
//!   scenarios' faults ([`crate::scenario::faults::cases`]) is switched on. It is repaired after
//!   [`REPAIR_AFTER_S`], and the SRC acknowledges at [`ACK_AFTER_S`] and asks for auto again.
//!   The link faults (SRC or elevation link lost, corruption) are the soak's link impairments,
//!   besides whatever `--frame-loss` and `--bit-error-rate` add for the whole run.
//! - **Verdict.**
//!   - No spurious trip: no interlock and no watchdog reset outside a fault's window
//!     ([`FAULT_WINDOW_S`]).
//!   - Every fault is detected as its scenario expects, and the controller is back in auto
//!     before its window ends.
//!   - Every frame is accounted for ([`crate::audit`]).
//!   - While tracking outside the fault windows, the focus error against the table stays
//!     within Table 1.
//!   - The jacks start at most [`MAX_STARTS_PER_HOUR`] times per hour.
//!
//! The broken-coupling fault is left out: on the realistic plant its jackscrew runs on after the
//! coupling breaks, and the controller has no way back from that without a manual jog
//! (`srp scenarios` reports it).

use std::time::Instant;

use firmware::interlocks::Interlocks;
use firmware::protocol::{FaultAck, Mode};
use plant_sim::assembly::AssemblyInputs;
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;
use serde_json::{json, Value};

use crate::audit::FrameCounts;
use crate::faults::FaultSchedule;
use crate::hil::{table_from_plant, Hil, HilConfig, SCAN_PERIOD_US};
use crate::report::{Check, TimeSeries};
use crate::scenario::faults::{cases, Expect, FaultCase};
use crate::scenario::outcome::{Line, Marker, Panel, PlotSpec};
use crate::scenario::record::{interlock_names, Recorder};
use crate::scenario::{Options, Outcome, ScenarioError};
use crate::serial::{FROM_BOARD, TO_BOARD};
use firmware::table::table_crc;

/// Default length of the soak \[h\].
pub const DEFAULT_HOURS: f64 = 24.0;
/// Longest soak \[h\] (a week).
pub const MAX_HOURS: f64 = 168.0;
/// Goldstone's latitude \[deg\] (DSS-14, the 70-m antenna: 35.426° N).
pub const LATITUDE_DEG: f64 = 35.426;
/// The elevation a pass starts and ends at \[deg\]: the DSN's usual 10° tracking horizon.
pub const ELEVATION_MIN_DEG: f64 = 10.0;
/// The sky's rotation in hour angle \[deg/s\] (360.9856° per solar day).
pub const SIDEREAL_DEG_PER_S: f64 = 360.985_6 / 86_400.0;
/// Wait at the horizon between passes \[s\]: the azimuth move to the next source.
pub const GAP_S: f64 = 900.0;
/// Declination range of the sources \[deg\]: what Goldstone sees above 10° for hours.
pub const DECLINATION_DEG: (f64, f64) = (-25.0, 65.0);
/// Closest a pass may come to the zenith \[deg\]: the table stops at 90°, and an alt-az
/// antenna cannot track through the zenith.
pub const MAX_ELEVATION_DEG: f64 = 88.0;
/// A fault is repaired this long after it began \[s\] (the fault scenarios' 6 s).
pub const REPAIR_AFTER_S: f64 = 6.0;
/// The SRC acknowledges this long after the fault began \[s\] (the scenarios' 8 s).
pub const ACK_AFTER_S: f64 = 8.0;
/// Interlocks within this long of a fault's start are the fault's \[s\]; by its end the
/// controller must be back in auto.
pub const FAULT_WINDOW_S: f64 = 60.0;
/// Least time between two faults' starts \[s\].
pub const FAULT_SPACING_S: f64 = 2.0 * FAULT_WINDOW_S;
/// No fault in the first and last this many seconds of the soak \[s\].
pub const FAULT_MARGIN_S: f64 = 600.0;
/// Faults per soak hour by default (one every four hours).
pub const FAULTS_PER_HOUR: f64 = 0.25;
/// Most motor starts per jack and hour while tracking. *Illustrative* (the article gives no
/// figure): one a minute; brushes and brake linings wear with every start, and sidereal
/// tracking needs a handful an hour.
pub const MAX_STARTS_PER_HOUR: f64 = 60.0;
/// Time between two rows of `soak.csv` \[s\].
const ROW_S: f64 = 60.0;

/// How a soak is set up.
#[derive(Clone, Debug)]
pub struct SoakConfig {
    /// Simulated hours.
    pub hours: f64,
    /// Faults injected (`None`: [`FAULTS_PER_HOUR`] × hours, rounded, at least one).
    pub faults: Option<u32>,
}

/// One source tracked from rise to set.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pass {
    /// Start of the track \[s\].
    pub start_s: f64,
    /// Its end \[s\].
    pub end_s: f64,
    /// The source's declination \[deg\].
    pub declination_deg: f64,
    /// The feed cone selected in the gap before it.
    pub feed: u8,
}

impl Pass {
    /// Half the pass in hour angle, rise (or set) to transit \[deg\].
    fn half_arc_deg(declination_deg: f64) -> f64 {
        let (phi, dec) = (LATITUDE_DEG.to_radians(), declination_deg.to_radians());
        let c = (ELEVATION_MIN_DEG.to_radians().sin() - phi.sin() * dec.sin())
            / (phi.cos() * dec.cos());
        c.clamp(-1.0, 1.0).acos().to_degrees()
    }

    /// The source's elevation at `t_s` inside the pass \[deg\].
    pub fn elevation_deg(&self, t_s: f64) -> f64 {
        let mid = 0.5 * (self.start_s + self.end_s);
        let h = ((t_s - mid) * SIDEREAL_DEG_PER_S).to_radians();
        let (phi, dec) = (LATITUDE_DEG.to_radians(), self.declination_deg.to_radians());
        let s = phi.sin() * dec.sin() + phi.cos() * dec.cos() * h.cos();
        s.clamp(-1.0, 1.0)
            .asin()
            .to_degrees()
            .max(ELEVATION_MIN_DEG)
    }
}

/// The day's plan: passes, faults and the elevation at any time.
#[derive(Clone, Debug)]
pub struct SoakPlan {
    /// Length \[s\].
    pub duration_s: f64,
    /// The passes, in order (the last may be cut by the end).
    pub passes: Vec<Pass>,
    /// The faults: start \[s\] and case, in order.
    pub faults: Vec<(f64, FaultCase)>,
}

impl SoakPlan {
    /// The plan of `cfg` drawn from `seed`.
    pub fn new(cfg: &SoakConfig, seed: u64) -> Self {
        let mut rng = Pcg64Mcg::seed_from_u64(seed ^ 0x50A4_50A4_50A4_50A4);
        let duration_s = cfg.hours * 3600.0;
        let mut passes = Vec::new();
        let mut t = GAP_S;
        let mut feed = 1u8;
        while t < duration_s {
            let mut dec = rng.random_range(DECLINATION_DEG.0..DECLINATION_DEG.1);
            // a transit above MAX_ELEVATION_DEG: the source passes the other side of it
            if 90.0 - (LATITUDE_DEG - dec).abs() > MAX_ELEVATION_DEG {
                dec = LATITUDE_DEG + (90.0 - MAX_ELEVATION_DEG) * (dec - LATITUDE_DEG).signum();
            }
            let arc_s = 2.0 * Pass::half_arc_deg(dec) / SIDEREAL_DEG_PER_S;
            // a different feed cone for every pass
            feed = 1 + (feed + rng.random_range(0..2u8)) % 3;
            passes.push(Pass {
                start_s: t,
                end_s: t + arc_s,
                declination_deg: dec,
                feed,
            });
            t += arc_s + GAP_S;
        }
        let n = cfg
            .faults
            .unwrap_or_else(|| (FAULTS_PER_HOUR * cfg.hours).round().max(1.0) as u32);
        let catalogue: Vec<FaultCase> = cases()
            .into_iter()
            .filter(|c| c.name != "fault-broken-coupling")
            .collect();
        let span = (duration_s - 2.0 * FAULT_MARGIN_S).max(0.0);
        let mut times: Vec<f64> = (0..n)
            .map(|_| FAULT_MARGIN_S + rng.random::<f64>() * span)
            .collect();
        times.sort_by(f64::total_cmp);
        // spread them to the least spacing, in order (the last ones may pass the margin)
        for i in 1..times.len() {
            times[i] = times[i].max(times[i - 1] + FAULT_SPACING_S);
        }
        let faults = times
            .into_iter()
            .filter(|&t| t + FAULT_WINDOW_S < duration_s)
            .map(|t| (t, catalogue[rng.random_range(0..catalogue.len())]))
            .collect();
        Self {
            duration_s,
            passes,
            faults,
        }
    }

    /// The antenna's elevation at `t_s` \[deg\]: the pass's, or the horizon between passes.
    pub fn elevation_deg(&self, t_s: f64) -> f64 {
        let i = self.passes.partition_point(|p| p.start_s <= t_s);
        match i.checked_sub(1).and_then(|k| self.passes.get(k)) {
            Some(p) if t_s <= p.end_s => p.elevation_deg(t_s),
            _ => ELEVATION_MIN_DEG,
        }
    }

    /// The fault whose window holds `t_s`, if any.
    fn fault_at(&self, t_s: f64) -> Option<usize> {
        let i = self.faults.partition_point(|(s, _)| *s <= t_s);
        let k = i.checked_sub(1)?;
        let (s, _) = self.faults.get(k)?;
        (t_s < s + FAULT_WINDOW_S).then_some(k)
    }
}

/// What happened to one injected fault.
#[derive(Clone, Debug, Default)]
struct FaultRecord {
    /// The expected reaction was seen in its window.
    detected: bool,
    /// Back in auto on the downloaded table, nothing latched, at the end of its window.
    recovered: bool,
    /// The interlocks seen in its window.
    seen: Interlocks,
    watchdog_trips: u64,
}

/// The soak's minute rows.
const COLUMNS: [&str; 9] = [
    "t_h",
    "elevation_deg",
    "feed",
    "mode",
    "focus_error_y_max_m",
    "focus_error_z_max_m",
    "focus_error_true_max_m",
    "active_interlocks",
    "in_fault_window",
];

/// Runs the soak `cfg` with `opts`; `progress` gets the fraction done.
pub fn soak(
    opts: &Options,
    cfg: &SoakConfig,
    progress: &mut dyn FnMut(f64),
) -> Result<Outcome, ScenarioError> {
    let plan = SoakPlan::new(cfg, opts.seed);
    let mut plant = opts.plant()?;
    plant
        .set_inputs(AssemblyInputs {
            elevation_deg: ELEVATION_MIN_DEG,
            ..Default::default()
        })
        .map_err(ScenarioError::Plant)?;
    plant.place_at_best_focus();
    plant.place_rotation_deg(opts.settings.rotation.feeds_deg[0].to_f64());
    let table = table_from_plant(&plant, &opts.settings);
    let crc = table_crc(&table);
    let config = HilConfig {
        src_link: opts.src_link,
        asc_link: opts.asc_link,
        seed: opts.seed,
        ..HilConfig::tracking(opts.settings, Some(table), 1)
    };
    let day = plan.clone();
    let mut hil = Hil::new(plant, config, Box::new(move |t| day.elevation_deg(t)))?;
    hil.src_link.borrow_mut().enable_audit();
    hil.asc_link.borrow_mut().enable_audit();
    let mut schedule = FaultSchedule::new();
    for (t, c) in &plan.faults {
        schedule = schedule
            .with_window(*t, t + REPAIR_AFTER_S, c.fault)
            .map_err(ScenarioError::Fault)?;
    }
    hil.set_schedule(schedule);

    let wall = Instant::now();
    let cpu0 = crate::cputime::thread_cpu_s();
    let accuracy_m = opts.article.positioner.linear_accuracy_m;
    let mut rec = Recorder::new(u64::MAX);
    let mut records = vec![FaultRecord::default(); plan.faults.len()];
    // the next fault to acknowledge (the faults are in time order)
    let mut next_ack = 0usize;
    let mut spurious: Vec<(f64, String)> = Vec::new();
    let mut series = TimeSeries::new(&COLUMNS);
    let mut minute = [0.0f64; 3];
    let mut minute_in_window = false;
    let mut next_pass = 0usize;
    let mut feed = 1u8;
    let mut feed_changes = 0u64;
    let mut last_trips = 0u64;
    let mut prev = (Interlocks::empty(), Interlocks::empty());
    let mut clean_s = 0.0;
    let mut next_progress = 0.0;
    let mut next_row_s = ROW_S;
    let dt_s = SCAN_PERIOD_US as f64 * 1e-6;
    while hil.time_s() < plan.duration_s {
        let t_scan = hil.time_s();
        // the SRC's part: the feed cone before each pass, the acknowledge after each fault
        if let Some(p) = plan.passes.get(next_pass) {
            if t_scan >= p.start_s - 0.5 * GAP_S {
                next_pass += 1;
                if p.feed != feed {
                    feed = p.feed;
                    feed_changes += 1;
                    let mut c = hil.src.command();
                    c.rotation = Hil::feed_command(feed);
                    hil.src.set_command(c);
                }
            }
        }
        if let Some((t, _)) = plan.faults.get(next_ack) {
            if t_scan >= t + ACK_AFTER_S {
                next_ack += 1;
                hil.src.acknowledge(FaultAck::ALL.interlock_mask);
            }
        }
        hil.step()?;
        let t = hil.time_s();
        let window = plan.fault_at(t);
        let (active, latched) = hil.interlocks();
        let trips = hil.watchdog_trips();
        let raised = (active & !prev.0) | (latched & !prev.1);
        match window.and_then(|k| records.get_mut(k).zip(plan.faults.get(k))) {
            Some((r, (start, case))) => {
                r.seen |= active | latched;
                r.watchdog_trips += trips - last_trips;
                r.detected |= match case.expect {
                    Expect::Reset { .. } => r.watchdog_trips > 0,
                    Expect::RefuseFrames | Expect::RefuseTable => r.seen.is_empty(),
                    e => e.bits().intersects(active | latched),
                };
                if matches!(case.expect, Expect::RefuseFrames | Expect::RefuseTable)
                    && !raised.is_empty()
                {
                    // a refusal must not trip anything
                    spurious.push((t, interlock_names(raised)));
                }
                if t >= start + ACK_AFTER_S {
                    // tracking again on the surveyed table (a reset loses it until the SRC
                    // downloads it again)
                    r.recovered = hil.mode() == Mode::Auto
                        && latched.is_empty()
                        && hil.src.last_status().is_some_and(|s| s.table_crc == crc);
                }
            }
            None => {
                if !raised.is_empty() {
                    spurious.push((t, interlock_names(raised)));
                }
                if trips > last_trips {
                    spurious.push((t, "watchdog reset".into()));
                }
            }
        }
        last_trips = trips;
        prev = (active, latched);
        let tracking = window.is_none() && hil.mode() == Mode::Auto && t >= GAP_S;
        if tracking {
            clean_s += dt_s;
        }
        rec.record(&hil, tracking);
        if tracking {
            let (ey, ez) = hil.plant.focus_error_vs_table_m();
            let (ty, tz) = hil.plant.focus_error_m();
            minute[0] = minute[0].max(ey.abs());
            minute[1] = minute[1].max(ez.abs());
            minute[2] = minute[2].max(ty.hypot(tz));
        }
        minute_in_window |= window.is_some();
        if t >= next_row_s {
            next_row_s += ROW_S;
            series.push(vec![
                t / 3600.0,
                hil.plant.inputs().elevation_deg,
                f64::from(feed),
                f64::from(hil.mode() as u8),
                minute[0],
                minute[1],
                minute[2],
                f64::from(active.bits()),
                f64::from(u8::from(minute_in_window)),
            ]);
            minute = [0.0; 3];
            minute_in_window = false;
        }
        if t >= next_progress {
            progress(t / plan.duration_s);
            next_progress += plan.duration_s / 200.0;
        }
    }
    progress(1.0);
    let wall_s = wall.elapsed().as_secs_f64();
    let cpu_s = crate::cputime::thread_cpu_s().zip(cpu0).map(|(b, a)| b - a);
    for l in [&hil.src_link, &hil.asc_link] {
        l.borrow_mut().drain_audit();
    }
    let audit = |l: &crate::serial::SharedLink| l.borrow().audit().unwrap_or_default();
    let (src, asc) = (audit(&hil.src_link), audit(&hil.asc_link));
    // the elevation link is one way: the SRDC sends the ASC nothing
    let directions = [
        ("SRC to SRDC", src[TO_BOARD]),
        ("SRDC to SRC", src[FROM_BOARD]),
        ("ASC to SRDC", asc[TO_BOARD]),
    ];
    let total = directions
        .iter()
        .fold(FrameCounts::default(), |a, (_, c)| a.plus(c));
    let hours = plan.duration_s / 3600.0;
    let clean_h = clean_s / 3600.0;
    let starts_per_hour: Vec<f64> = rec.motor_starts[..plant_sim::assembly::JACKS]
        .iter()
        .map(|&n| {
            if clean_h > 0.0 {
                n as f64 / clean_h
            } else {
                0.0
            }
        })
        .collect();
    let starts_max = starts_per_hour.iter().copied().fold(0.0, f64::max);
    let focus_max = rec.focus_y.max_abs.max(rec.focus_z.max_abs);
    let focus_true_max = rec.focus_true_y.max_abs.max(rec.focus_true_z.max_abs);
    let detected = records.iter().filter(|r| r.detected).count();
    let recovered = records.iter().filter(|r| r.recovered).count();
    // the faults whose record fails `ok`, named with their start
    let faults_not = |ok: fn(&FaultRecord) -> bool| -> String {
        plan.faults
            .iter()
            .zip(&records)
            .filter(|(_, r)| !ok(r))
            .map(|((t, c), _)| format!("{} at {t:.0} s", c.name))
            .collect::<Vec<_>>()
            .join("; ")
    };
    let unaccounted: Vec<String> = directions
        .iter()
        .filter(|(_, c)| !c.accounted())
        .map(|(n, c)| {
            format!(
                "{n}: {} sent, {} accepted, {} lost, {} corrupted, {} refused",
                c.sent, c.accepted, c.lost, c.corrupted, c.refused
            )
        })
        .collect();
    let n_faults = plan.faults.len() as f64;
    let checks = vec![
        Check::at_most("spurious trips", spurious.len() as f64, 0.0).why(
            spurious
                .iter()
                .take(3)
                .map(|(t, n)| format!("{n} at {t:.1} s"))
                .collect::<Vec<_>>()
                .join("; "),
        ),
        Check::at_least("faults detected", detected as f64, n_faults)
            .why(faults_not(|r| r.detected)),
        Check::at_least(
            "faults recovered (auto again within their window)",
            recovered as f64,
            n_faults,
        )
        .why(faults_not(|r| r.recovered)),
        Check::holds(
            "every lost or corrupted frame accounted for",
            unaccounted.is_empty(),
        )
        .why(unaccounted.join("; ")),
        Check::at_most(
            "focus error vs table while tracking, max [m] (Table 1)",
            focus_max,
            accuracy_m,
        ),
        Check::at_most(
            "motor starts per hour per jack while tracking, max",
            starts_max,
            MAX_STARTS_PER_HOUR,
        ),
    ];
    let faults_json: Vec<Value> = plan
        .faults
        .iter()
        .zip(&records)
        .map(|((t, c), r)| {
            json!({
                "t_s": t,
                "fault": c.name,
                "detected": r.detected,
                "recovered": r.recovered,
                "interlocks": interlock_names(r.seen),
                "watchdog_trips": r.watchdog_trips,
            })
        })
        .collect();
    let passes_json: Vec<Value> = plan
        .passes
        .iter()
        .map(|p| {
            json!({
                "start_s": p.start_s,
                "end_s": p.end_s.min(plan.duration_s),
                "declination_deg": p.declination_deg,
                "max_elevation_deg": p.elevation_deg(0.5 * (p.start_s + p.end_s)),
                "feed": p.feed,
            })
        })
        .collect();
    let links_json: serde_json::Map<String, Value> = directions
        .iter()
        .map(|(n, c)| ((*n).to_string(), json!(c)))
        .collect();
    let plots = vec![day_plot(&series, &plan, accuracy_m)];
    let mut out = Outcome::new("soak", checks)
        .timed(plan.duration_s, wall_s)
        .cpu(cpu_s)
        .figure("plant", opts.plant.name())
        .figure("seed", opts.seed)
        .figure("hours", hours)
        .figure("tracking_hours", clean_h)
        .figure("spurious_trips", spurious.len() as u64)
        .figure("frames_sent", total.sent)
        .figure("frames_lost", total.lost)
        .figure("frames_corrupted", total.corrupted)
        .figure("frames_refused", total.refused)
        // where every direction is accounted for, the missing frames are the destroyed ones
        .figure("frames_accounted", total.missing().min(total.destroyed()))
        .figure("links", Value::Object(links_json))
        .figure("motor_starts_per_hour", starts_per_hour)
        .figure("focus_error_max_m", focus_max)
        .figure("focus_error_true_max_m", focus_true_max)
        .figure("focus_error_true_x_max_m", rec.focus_true_x.max_abs)
        .figure("servo_error_max_m", rec.servo_error_max_m())
        .figure("linear_accuracy_m", accuracy_m)
        .figure("passes", passes_json)
        .figure("feed_changes", feed_changes)
        .figure("faults", faults_json)
        .figure("watchdog_trips", hil.watchdog_trips());
    out.interlocks = std::mem::take(&mut rec.interlocks);
    out.series.push(("soak".into(), series));
    out.plots = plots;
    Ok(out)
}

/// The day in two panels: elevation, and each minute's worst focus error against the table,
/// with the faults marked.
fn day_plot(series: &TimeSeries, plan: &SoakPlan, accuracy_m: f64) -> PlotSpec {
    let col = |name: &str| series.pairs(COLUMNS[0], name);
    let um = |v: Vec<(f64, f64)>| v.into_iter().map(|(t, e)| (t, e * 1e6)).collect();
    let mut spec = PlotSpec::single(
        "soak",
        "Soak: sidereal passes, feed changes and faults; worst focus error each minute",
        "time [h]",
        Panel::lines(
            "elevation [deg]",
            vec![Line::new("elevation", col("elevation_deg"))],
        ),
    );
    spec.panels.push(
        Panel::lines(
            "focus error vs table [µm]",
            vec![
                Line::new("y", um(col("focus_error_y_max_m"))),
                Line::new("z", um(col("focus_error_z_max_m"))),
            ],
        )
        .limit(accuracy_m * 1e6, "Table 1"),
    );
    spec.marked(
        plan.faults
            .iter()
            .map(|(t, c)| Marker {
                x: t / 3600.0,
                label: c.name.trim_start_matches("fault-").to_string(),
            })
            .collect(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_pass_rises_and_sets_at_the_horizon_and_transits_at_90_minus_the_zenith_distance() {
        let p = Pass {
            start_s: 0.0,
            end_s: 2.0 * Pass::half_arc_deg(20.0) / SIDEREAL_DEG_PER_S,
            declination_deg: 20.0,
            feed: 1,
        };
        assert!((p.elevation_deg(p.start_s) - ELEVATION_MIN_DEG).abs() < 1e-9);
        assert!((p.elevation_deg(p.end_s) - ELEVATION_MIN_DEG).abs() < 1e-9);
        let top = p.elevation_deg(0.5 * p.end_s);
        assert!((top - (90.0 - (LATITUDE_DEG - 20.0))).abs() < 1e-9, "{top}");
    }

    #[test]
    fn the_plan_is_seeded_and_keeps_faults_apart_and_inside_the_day() {
        let cfg = SoakConfig {
            hours: 24.0,
            faults: None,
        };
        let a = SoakPlan::new(&cfg, 3);
        let b = SoakPlan::new(&cfg, 3);
        let c = SoakPlan::new(&cfg, 4);
        assert_eq!(a.passes, b.passes);
        assert_ne!(a.passes, c.passes);
        assert_eq!(a.faults.len(), 6);
        for w in a.faults.windows(2) {
            assert!(w[1].0 - w[0].0 >= FAULT_SPACING_S);
        }
        assert!(a
            .faults
            .iter()
            .all(|(t, _)| *t >= FAULT_MARGIN_S && t + FAULT_WINDOW_S < a.duration_s));
        let top = a
            .passes
            .iter()
            .map(|p| p.elevation_deg(0.5 * (p.start_s + p.end_s)))
            .fold(0.0, f64::max);
        assert!(top <= MAX_ELEVATION_DEG + 1e-9, "{top}");
        // consecutive feed cones differ
        for w in a.passes.windows(2) {
            assert_ne!(w[0].feed, w[1].feed);
        }
    }
}
