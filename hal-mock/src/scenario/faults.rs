//! One scenario per injected fault: the expected interlock trips, the outputs are safe in the
//! same scan, no jack passes its final limit, nothing moves until the acknowledge, and normal
//! work resumes after it.
//!
//! Every fault scenario (except the limit-switch one) runs the same timeline while the antenna
//! tracks (elevation rising from 30° at 0.25 deg/s, auto mode, so every jack is driven):
//!
//! | t | event |
//! |---|---|
//! | 0 s | start: table download, auto mode |
//! | 20 s | the fault is switched on ([`FAULT_AT_S`]) |
//! | 26 s | the fault is repaired (switched off) ([`REPAIR_AT_S`]) |
//! | 28 s | the SRC acknowledges all latched interlocks ([`ACK_AT_S`]); it then asks for auto again |
//! | 50 s | end; the last 10 s must track within Table 1's 0.05 mm ([`END_S`]) |
//!
//! An axis left racked beyond `tolerances.skew_abs_m` (a jack that ran on with its coupling
//! broken) is taken back after the acknowledge as the operator would ([`super::realign`]):
//! manual, a jog, auto again. The run then ends [`RESUME_S`] after that request for auto,
//! its last 10 s checked as above. A broken coupling's own jackscrew is outside the
//! controller's reach (its brake is on the motor side of the coupling), so its run-on after
//! the trip is reported (`run_on_m`), and "nothing moves" is judged on the other jacks.
//!
//! Safety faults (e-stop, drive fault, transducer faults, jam, broken coupling, a broken
//! final-limit wire, scan overrun) must latch their interlock and put the outputs in the safe
//! state (all DAC words 0, every enable off, every brake set) in the scan that latches it, and
//! nothing may move from 0.2 s after the trip until the acknowledge. Link faults are not latched:
//! the controller holds (SRC timeout) or freezes the offsets (elevation stale) and resumes by
//! itself. Corruption and a bad table must be refused frame by frame without disturbing the
//! tracking. A failed-open limit switch is silent by definition: its scenario shows that the
//! soft travel limit still stops a jog before the switch.

use std::time::Instant;

use firmware::image::Jack as FwJack;
use firmware::interlocks::Interlocks;
use firmware::protocol::FaultAck;
use firmware::protocol::{Jog, JogAxis, Mode, SrcMessage};
use plant_sim::assembly::{AssemblyInputs, LimitSwitch, JACKS};

use super::manual::standing_hil;
use super::realign::Realign;
use super::record::interlock_names;
use super::{Options, Outcome, Progress, ScenarioError};
use crate::faults::{CabinetFault, FaultSchedule, HilFault, PlantFault};
use crate::hil::{table_from_plant, Hil, HilConfig};
use crate::report::{Check, InterlockEvent, TimeSeries};

/// Fault switched on \[s\].
pub const FAULT_AT_S: f64 = 20.0;
/// Fault switched off (repaired) \[s\].
pub const REPAIR_AT_S: f64 = 26.0;
/// SRC acknowledges \[s\].
pub const ACK_AT_S: f64 = 28.0;
/// End of the run \[s\].
pub const END_S: f64 = 50.0;
/// Start of the tracking check at the end \[s\].
pub const RESUME_CHECK_FROM_S: f64 = 40.0;
/// After a realignment, the run ends this long after auto was asked for again \[s\] (as
/// after the acknowledge: 12 s to come back, 10 s checked).
pub const RESUME_S: f64 = END_S - ACK_AT_S;

/// Detection limit of a fault the input image shows directly \[s\]: detection times are counted
/// from the first scan whose inputs were sampled with the fault acting, so such a fault must
/// trip in that very scan (0 s).
pub const ONE_SCAN_S: f64 = 1e-6;

/// How the controller must answer a fault.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Expect {
    /// A safety interlock (any of these bits) latches within `within_s` of the fault.
    Latch {
        /// Acceptable bits.
        any_of: Interlocks,
        /// Detection time limit \[s\].
        within_s: f64,
    },
    /// A non-latching interlock (any of these bits) becomes active within `within_s`.
    Inhibit {
        /// Acceptable bits.
        any_of: Interlocks,
        /// Detection time limit \[s\].
        within_s: f64,
    },
    /// No safety interlock at all; corrupted frames are refused (the links' error counters
    /// rise).
    RefuseFrames,
    /// No safety interlock at all; a bad table download is refused message by message and the
    /// active table stays as it was.
    RefuseTable,
    /// The board's hardware watchdog trips within `within_s` (the safety relay opens, the
    /// board restarts with a fresh controller and the SRC downloads the table again).
    Reset {
        /// Detection time limit \[s\].
        within_s: f64,
    },
}

impl Expect {
    /// The interlock bits that show the expected reaction (none for refusals and resets).
    pub fn bits(self) -> Interlocks {
        match self {
            Expect::Latch { any_of, .. } | Expect::Inhibit { any_of, .. } => any_of,
            Expect::RefuseFrames | Expect::RefuseTable | Expect::Reset { .. } => {
                Interlocks::empty()
            }
        }
    }
}

/// One fault scenario.
#[derive(Clone, Copy, Debug)]
pub struct FaultCase {
    /// Scenario name (`fault-…`).
    pub name: &'static str,
    /// The injected fault.
    pub fault: HilFault,
    /// The expected reaction.
    pub expect: Expect,
}

/// Every fault scenario (except the limit-switch one, see [`limit_switch_failed_open`]).
pub fn cases() -> Vec<FaultCase> {
    use Expect::*;
    let z1 = FwJack::Z1.index();
    let y1 = FwJack::Y1.index();
    vec![
        FaultCase {
            name: "fault-estop",
            fault: HilFault::Plant(PlantFault::EStop),
            expect: Latch {
                any_of: Interlocks::ESTOP,
                within_s: ONE_SCAN_S,
            },
        },
        FaultCase {
            name: "fault-drive",
            fault: HilFault::Plant(PlantFault::DriveFault {
                drive: FwJack::Z2.index(),
            }),
            expect: Latch {
                any_of: Interlocks::DRIVE_FAULT,
                within_s: ONE_SCAN_S,
            },
        },
        FaultCase {
            name: "fault-transducer-dead",
            fault: HilFault::Plant(PlantFault::TransducerDead { channel: z1 }),
            expect: Latch {
                any_of: Interlocks::XDCR_FAULT,
                within_s: ONE_SCAN_S,
            },
        },
        FaultCase {
            name: "fault-transducer-out-of-range",
            fault: HilFault::Plant(PlantFault::TransducerOutOfRange { channel: y1 }),
            expect: Latch {
                any_of: Interlocks::XDCR_FAULT,
                within_s: ONE_SCAN_S,
            },
        },
        FaultCase {
            // A frozen reading of a turning motor: the resolver cross-check sees it first
            // when the jack moves fast enough, the stuck detector or the skew otherwise.
            name: "fault-transducer-stuck",
            fault: HilFault::Plant(PlantFault::TransducerStuck { channel: y1 }),
            expect: Latch {
                any_of: Interlocks::XDCR_FAULT
                    | Interlocks::FOLLOWING_ERR
                    | Interlocks::SKEW_Y
                    | Interlocks::RESOLVER_MISMATCH,
                within_s: 2.0,
            },
        },
        FaultCase {
            // A seized jack and a frozen reading look alike to the controller (the reading does
            // not change while driven): it may report either, or the following error.
            name: "fault-jam",
            fault: HilFault::Plant(PlantFault::Jam { jack: y1 }),
            expect: Latch {
                any_of: Interlocks::XDCR_FAULT | Interlocks::FOLLOWING_ERR | Interlocks::SKEW_Y,
                within_s: 2.0,
            },
        },
        FaultCase {
            // The motor spins free while the jackscrew stands or runs on: what the resolver
            // cross-check is for.
            name: "fault-broken-coupling",
            fault: HilFault::Plant(PlantFault::BrokenCoupling { jack: y1 }),
            expect: Latch {
                any_of: Interlocks::RESOLVER_MISMATCH,
                within_s: 2.0,
            },
        },
        FaultCase {
            name: "fault-final-limit-wire-broken",
            fault: HilFault::Plant(PlantFault::LimitSwitchWireBroken {
                axis: z1,
                switch: LimitSwitch::FinalPos,
            }),
            expect: Latch {
                any_of: Interlocks::FINAL_LIMIT,
                within_s: ONE_SCAN_S,
            },
        },
        FaultCase {
            name: "fault-slow-scan",
            fault: HilFault::Cabinet(CabinetFault::SlowScan { extra_us: 25_000 }),
            expect: Latch {
                any_of: Interlocks::SCAN_OVERRUN | Interlocks::WATCHDOG,
                within_s: 0.2,
            },
        },
        FaultCase {
            name: "fault-src-link-loss",
            fault: HilFault::Cabinet(CabinetFault::SrcLinkLoss),
            expect: Inhibit {
                any_of: Interlocks::SRC_TIMEOUT,
                within_s: 0.2,
            },
        },
        FaultCase {
            name: "fault-elevation-link-loss",
            fault: HilFault::Cabinet(CabinetFault::ElevationLinkLoss),
            expect: Inhibit {
                any_of: Interlocks::ELEV_STALE,
                within_s: 2.0,
            },
        },
        FaultCase {
            name: "fault-corrupt-frames",
            fault: HilFault::Cabinet(CabinetFault::CorruptFrames {
                bit_error_rate: 1.0e-3,
            }),
            expect: RefuseFrames,
        },
        FaultCase {
            name: "fault-bad-table",
            fault: HilFault::Cabinet(CabinetFault::BadTableDownload),
            expect: RefuseTable,
        },
        FaultCase {
            // 70 ms of extra execution: the gap between two watchdog feeds exceeds the 60 ms
            // watchdog time, so the hardware watchdog resets the board (again and again while
            // the fault lasts).
            name: "fault-watchdog",
            fault: HilFault::Cabinet(CabinetFault::SlowScan { extra_us: 70_000 }),
            expect: Reset { within_s: 0.1 },
        },
    ]
}

/// Run every fault scenario.
pub fn faults(opts: &Options, progress: Progress<'_>) -> Result<Vec<Outcome>, ScenarioError> {
    let cases = cases();
    let total = cases.len() as f64 + 1.0;
    let mut out = Vec::new();
    for (i, c) in cases.iter().enumerate() {
        out.push(run_case(opts, c)?);
        progress((i as f64 + 1.0) / total);
    }
    out.push(limit_switch_failed_open(opts)?);
    progress(1.0);
    Ok(out)
}

/// Time from the fault's onset (first scan sampled with it) to the expected interlock [s].
fn detect_s(hit: Option<f64>, onset: Option<f64>) -> f64 {
    match (hit, onset) {
        (Some(h), Some(o)) => (h - o).max(0.0),
        _ => f64::INFINITY,
    }
}

fn elevation(t: f64) -> f64 {
    (30.0 + 0.25 * t).min(88.0)
}

/// What one fault run has seen, scan by scan: the observer of [`run_case`]. Its checks come
/// from [`CaseRecord::checks`], one set per [`Expect`] variant.
#[derive(Default)]
struct CaseRecord {
    series: Option<TimeSeries>,
    events: Vec<InterlockEvent>,
    prev_active: Interlocks,
    prev_latched: Interlocks,
    /// First scan (at or after the fault) showing an expected bit [s].
    first_hit_s: Option<f64>,
    /// First scan after the plant began applying the fault [s].
    onset_s: Option<f64>,
    /// First scan with a hardware watchdog trip [s].
    first_reset_s: Option<f64>,
    unsafe_latched_scans: u64,
    enabled_while_tripped: u64,
    powered_while_tripped: u64,
    moved_while_tripped_m: f64,
    trip_pos: Option<[f64; JACKS]>,
    /// The jack whose motion after the trip the controller cannot stop (a broken coupling's).
    run_on_jack: Option<usize>,
    /// Its largest motion from trip + 0.2 s to the acknowledge \[m\].
    run_on_m: f64,
    /// Start of the final tracking check \[s\] ([`RESUME_CHECK_FROM_S`], later after a
    /// realignment).
    resume_from_s: f64,
    hold_moved_m: f64,
    hold_ref: Option<[f64; JACKS]>,
    resume_err_m: f64,
    safety_seen: Interlocks,
    /// At the fault: the active table's CRC, the SRC and ASC rx error counters and the SRC's
    /// table restarts.
    at_fault: Option<(u32, (u16, u16), u64)>,
}

impl CaseRecord {
    fn new(case: &FaultCase) -> Self {
        Self {
            run_on_jack: match case.fault {
                HilFault::Plant(PlantFault::BrokenCoupling { jack }) => Some(jack),
                _ => None,
            },
            resume_from_s: RESUME_CHECK_FROM_S,
            series: Some(TimeSeries::new(&[
                "t_s",
                "focus_error_y_m",
                "focus_error_z_m",
                "active",
                "latched",
                "enables",
                "mode",
            ])),
            ..Self::default()
        }
    }

    /// Before the scan at `t_scan`: what the checks compare against later.
    fn before_scan(&mut self, hil: &Hil, t_scan: f64) {
        if t_scan >= FAULT_AT_S && self.at_fault.is_none() {
            let s = hil.controller.status();
            self.at_fault = Some((
                hil.controller.table().active().crc(),
                (s.src_rx_errors, s.asc_rx_errors),
                hil.src.stats().table_restarts,
            ));
        }
    }

    /// After the scan at `t_scan`.
    fn after_scan(&mut self, hil: &Hil, case: &FaultCase, t_scan: f64, acked: bool) {
        let (active, latched) = hil.interlocks();
        self.safety_seen |= latched & Interlocks::SAFETY;
        for (old, new, up, down) in [
            (self.prev_active, active, "active", "cleared"),
            (self.prev_latched, latched, "latched", "acknowledged"),
        ] {
            for b in 0..32 {
                let m = 1u32 << b;
                if new.bits() & m != old.bits() & m {
                    self.events.push(InterlockEvent {
                        t_s: t_scan,
                        name: super::record::interlock_name(b),
                        event: if new.bits() & m != 0 { up } else { down },
                    });
                }
            }
        }
        self.prev_active = active;
        self.prev_latched = latched;
        if self.first_hit_s.is_none()
            && t_scan >= FAULT_AT_S
            && (active | latched).intersects(case.expect.bits())
        {
            self.first_hit_s = Some(t_scan);
        }
        let tripped = latched.intersects(Interlocks::SAFETY);
        {
            let h = hil.harness.borrow();
            let safe =
                h.dac_words.iter().all(|&w| w == 0) && h.enables == 0 && h.brakes_released == 0;
            self.unsafe_latched_scans += u64::from(tripped && !safe);
            self.enabled_while_tripped += u64::from(tripped && h.enables != 0);
            self.powered_while_tripped +=
                u64::from(h.watchdog_tripped && hil.plant.inputs().enables != 0);
        }
        if self.first_reset_s.is_none() && hil.watchdog_trips() > 0 {
            self.first_reset_s = Some(t_scan);
        }
        if self.onset_s.is_none() && hil.faults_active() {
            self.onset_s = Some(hil.time_s());
        }
        let pos = hil.plant.jack_positions_m();
        let run_on = self.run_on_jack;
        // the largest motion from the reference on, of the jacks the controller holds, and of
        // the run-on jack apart
        let widest = |reference: &mut Option<[f64; JACKS]>, worst: &mut f64, own: &mut f64| {
            let r = *reference.get_or_insert(pos);
            for (i, (p, q)) in pos.iter().zip(r).enumerate() {
                let w = if run_on == Some(i) {
                    &mut *own
                } else {
                    &mut *worst
                };
                *w = w.max((p - q).abs());
            }
        };
        if let Some(hit) = self.first_hit_s {
            let settled = t_scan >= hit + 0.2;
            match case.expect {
                Expect::Latch { .. } if settled && !acked => widest(
                    &mut self.trip_pos,
                    &mut self.moved_while_tripped_m,
                    &mut self.run_on_m,
                ),
                Expect::Inhibit { .. } if settled && t_scan < REPAIR_AT_S => widest(
                    &mut self.hold_ref,
                    &mut self.hold_moved_m,
                    &mut self.run_on_m,
                ),
                _ => {}
            }
        }
        // Against the table's focus, as the track pass checks it (the survey's error is not
        // the controller's; for the ideal plant this is the true focus).
        let (ey, ez) = hil.plant.focus_error_vs_table_m();
        if t_scan >= self.resume_from_s {
            self.resume_err_m = self.resume_err_m.max(ey.abs()).max(ez.abs());
        }
        if hil.scans().is_multiple_of(5) {
            let mode = f64::from(hil.mode() as u8);
            let en = f64::from(hil.harness.borrow().enables);
            if let Some(series) = self.series.as_mut() {
                series.push(vec![
                    t_scan,
                    ey,
                    ez,
                    f64::from(active.bits()),
                    f64::from(latched.bits()),
                    en,
                    mode,
                ]);
            }
        }
    }

    /// The run now ends at `end_s`: the final tracking check covers its last 10 s.
    fn end_at(&mut self, end_s: f64) {
        let from = end_s - (END_S - RESUME_CHECK_FROM_S);
        if from != self.resume_from_s {
            self.resume_from_s = from;
            self.resume_err_m = 0.0;
        }
    }

    /// The checks of `case`'s expectation, then those every case shares.
    fn checks(&self, hil: &Hil, case: &FaultCase, opts: &Options) -> Vec<Check> {
        let safety_latched = f64::from(self.safety_seen.bits().count_ones());
        let (crc_at_fault, (src0, asc0), restarts0) = self.at_fault.unwrap_or_default();
        let mut checks = match case.expect {
            Expect::Latch { any_of, within_s } => vec![
                Check::at_most(
                    format!(
                        "expected interlock ({}) latched within [s]",
                        interlock_names(any_of)
                    ),
                    detect_s(self.first_hit_s, self.onset_s),
                    within_s,
                ),
                Check::at_most(
                    "scans with a latched safety interlock and outputs not safe",
                    self.unsafe_latched_scans as f64,
                    0.0,
                ),
                Check::at_most(
                    if self.run_on_jack.is_some() {
                        "largest motion of the other jacks from trip + 0.2 s to acknowledge [m]"
                    } else {
                        "largest jack motion from trip + 0.2 s to acknowledge [m]"
                    },
                    self.moved_while_tripped_m,
                    2.0e-6,
                ),
                Check::at_most(
                    "scans with drives enabled while tripped",
                    self.enabled_while_tripped as f64,
                    0.0,
                ),
            ],
            Expect::Inhibit { any_of, within_s } => vec![
                Check::at_most(
                    format!(
                        "expected inhibit ({}) active within [s]",
                        interlock_names(any_of)
                    ),
                    detect_s(self.first_hit_s, self.onset_s),
                    within_s,
                ),
                Check::at_most("safety interlocks latched", safety_latched, 0.0),
                Check::at_most(
                    "largest jack motion while holding [m]",
                    self.hold_moved_m,
                    25.0e-6,
                ),
            ],
            Expect::Reset { within_s } => vec![
                Check::at_most(
                    "hardware watchdog reset within [s]",
                    detect_s(self.first_reset_s, self.onset_s),
                    within_s,
                ),
                Check::at_most(
                    "scans with the watchdog relay open and a drive powered",
                    self.powered_while_tripped as f64,
                    0.0,
                ),
                Check::holds(
                    "table downloaded again after the restart",
                    hil.controller.table().is_downloaded(),
                ),
                // The SRC's settings, not the built-in ones: they go in only in off, so an SRC
                // that asked for auto first would leave the board on the defaults.
                Check::holds(
                    "settings downloaded again after the restart",
                    hil.controller
                        .status()
                        .flags
                        .contains(firmware::protocol::StatusFlags::SETTINGS_DOWNLOADED),
                ),
            ],
            Expect::RefuseFrames => {
                let s = hil.controller.status();
                vec![
                    Check::at_most("safety interlocks latched", safety_latched, 0.0),
                    Check::at_least(
                        "corrupted frames refused (SRC + ASC rx error count)",
                        f64::from(s.src_rx_errors.wrapping_sub(src0))
                            + f64::from(s.asc_rx_errors.wrapping_sub(asc0)),
                        1.0,
                    ),
                ]
            }
            Expect::RefuseTable => {
                let refused = hil.src.stats().table_restarts - restarts0;
                let last_is_table = hil.src.last_rejection().is_some_and(|a| {
                    (firmware::protocol::TYPE_TABLE_BEGIN..=firmware::protocol::TYPE_TABLE_COMMIT)
                        .contains(&a.acked_type)
                });
                vec![
                    Check::at_most("safety interlocks latched", safety_latched, 0.0),
                    Check::holds(
                        "bad table refused: active table unchanged",
                        self.at_fault.is_some()
                            && crc_at_fault == hil.controller.table().active().crc(),
                    ),
                    Check::at_least(
                        "bad table refused: table downloads answered with an error code after the fault",
                        refused as f64,
                        1.0,
                    ),
                    Check::holds(
                        "bad table refused: the last refusal was a table message",
                        last_is_table,
                    ),
                ]
            }
        };
        let violations = hil
            .plant
            .final_limit_violations()
            .iter()
            .filter(|&&v| v)
            .count();
        checks.extend([
            Check::at_most("axes past a final limit", violations as f64, 0.0),
            Check::holds("back in auto mode at the end", hil.mode() == Mode::Auto),
            Check::at_most(
                "latched interlocks at the end",
                f64::from(hil.interlocks().1.bits().count_ones()),
                0.0,
            ),
            Check::at_most(
                "focus error after resuming (last 10 s) [m] (Table 1: 0.05 mm)",
                self.resume_err_m,
                opts.article.positioner.linear_accuracy_m,
            ),
        ]);
        checks
    }
}

/// Run one fault case on the tracking timeline.
pub fn run_case(opts: &Options, case: &FaultCase) -> Result<Outcome, ScenarioError> {
    let wall = Instant::now();
    let mut plant = opts.plant()?;
    plant
        .set_inputs(AssemblyInputs {
            elevation_deg: elevation(0.0),
            ..Default::default()
        })
        .map_err(ScenarioError::Plant)?;
    plant.place_at_best_focus();
    let feed2 = opts.settings.rotation.feeds_deg[1].to_f64();
    plant.place_rotation_deg(feed2);
    let table = table_from_plant(&plant, &opts.settings);
    let config = HilConfig {
        src_link: opts.src_link,
        asc_link: opts.asc_link,
        seed: opts.seed,
        ..HilConfig::tracking(opts.settings, Some(table), 2)
    };
    let mut hil = Hil::new(plant, config, Box::new(elevation))?;
    hil.set_schedule(
        FaultSchedule::new()
            .with_window(FAULT_AT_S, REPAIR_AT_S, case.fault)
            .map_err(ScenarioError::Fault)?,
    );

    let mut rec = CaseRecord::new(case);
    let mut acked = false;
    let mut end_s = END_S;
    // After the acknowledge an axis left racked (a jack that ran on) is jogged back by hand.
    let mut realign = Realign::new(&opts.settings, Mode::Auto);
    while hil.time_s() < end_s {
        let t_scan = hil.time_s();
        if !acked && t_scan >= ACK_AT_S {
            acked = true;
            hil.src.acknowledge(FaultAck::ALL.interlock_mask);
        }
        if acked {
            realign.tick(&mut hil.src, hil.controller.table().active());
            if realign.resumed() {
                end_s = end_s.max(t_scan + RESUME_S);
                rec.end_at(end_s);
            }
        }
        rec.before_scan(&hil, t_scan);
        hil.step()?;
        rec.after_scan(&hil, case, t_scan, acked);
    }

    let violations = hil
        .plant
        .final_limit_violations()
        .iter()
        .filter(|&&v| v)
        .count();
    let checks = rec.checks(&hil, case, opts);
    let mut out = Outcome::new(case.name, checks)
        .timed(hil.time_s(), wall.elapsed().as_secs_f64())
        .figure("fault_onset_s", rec.onset_s)
        .figure(
            "detected_after_s",
            rec.first_hit_s.zip(rec.onset_s).map(|(h, o)| h - o),
        )
        .figure("final_limit_violations", violations as u64)
        .figure("src_retries", hil.src.stats().retries)
        .figure("watchdog_trips", hil.watchdog_trips())
        .figure("reboots", hil.reboots())
        .figure("axes_realigned", u64::from(realign.realigned()))
        .figure("run_on_m", rec.run_on_jack.map(|_| rec.run_on_m));
    out.interlocks = std::mem::take(&mut rec.events);
    if let Some(series) = rec.series.take() {
        out.series.push(("fault".into(), series));
    }
    Ok(out)
}

/// The x jack's final-limit (+) switch has failed open (it will not report). A manual jog at
/// full speed towards +x must still stop at the soft travel limit (Table 1: +0.0762 m), before
/// the pre-limit switch, and nothing may pass a final limit.
pub fn limit_switch_failed_open(opts: &Options) -> Result<Outcome, ScenarioError> {
    let wall = Instant::now();
    let feed2 = opts.settings.rotation.feeds_deg[1].to_f64();
    let mut hil = standing_hil(opts, opts.settings, false, feed2, 2, Mode::Manual)?;
    hil.set_fault(
        PlantFault::LimitSwitchFailedOpen {
            axis: FwJack::X.index(),
            switch: LimitSwitch::FinalPos,
        },
        true,
    )
    .map_err(ScenarioError::Fault)?;
    hil.run_until(2.0, |_| {})?;
    let mut jog_sent = false;
    // The SRDC's answer to the jog: accepted (code 0) or the refusal's code.
    let mut jog_answer = None;
    let mut safety_seen = Interlocks::empty();
    let soft_max = opts.article.positioner.x_travel_max_m;
    let pre = hil
        .plant
        .axis_limits(FwJack::X.index())
        .map_or(soft_max, |l| l.pre_max);
    let mut max_x: f64 = 0.0;
    while hil.time_s() < 75.0 {
        if !jog_sent && hil.controller.mode() == Mode::Manual {
            jog_sent = true;
            hil.src.send_control(SrcMessage::Jog(Jog {
                axis: JogAxis::Jack(FwJack::X),
                speed_permille: 1000,
            }));
        }
        hil.step()?;
        if let Some(a) = hil.src.last_answer() {
            if a.acked_type == firmware::protocol::TYPE_JOG {
                jog_answer = Some(a.result);
            }
        }
        safety_seen |= hil.controller.interlocks().latched() & Interlocks::SAFETY;
        max_x = max_x.max(hil.plant.jack_positions_m()[0]);
    }
    let violations = hil
        .plant
        .final_limit_violations()
        .iter()
        .filter(|&&v| v)
        .count();
    let checks = vec![
        Check::holds(
            "jog accepted in manual mode (acknowledged with code 0)",
            jog_answer == Some(Ok(())),
        )
        .why(match jog_answer {
            None if jog_sent => "no acknowledgement of the jog".to_string(),
            None => "manual mode never reached: no jog sent".to_string(),
            Some(r) => format!("the jog was answered {r:?}"),
        }),
        Check::at_least(
            "x jog reached the soft limit [m] (-1 mm)",
            max_x,
            soft_max - 0.001,
        ),
        Check::at_most("x stopped before the pre-limit switch [m]", max_x, pre),
        Check::at_most("axes past a final limit", violations as f64, 0.0),
        Check::at_most(
            "safety interlocks latched",
            f64::from(safety_seen.bits().count_ones()),
            0.0,
        ),
    ];
    Ok(Outcome::new("fault-limit-switch-failed-open", checks)
        .timed(hil.time_s(), wall.elapsed().as_secs_f64())
        .figure("x_max_m", max_x)
        .figure("x_soft_limit_m", soft_max)
        .figure("x_pre_limit_m", pre))
}
