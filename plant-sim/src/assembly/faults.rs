//! Fault injection: what can go wrong, and when.
//!
//! A [`Fault`] names one failure. The physical ones act inside [`super::Assembly`] (a stuck or
//! out-of-range transducer, a drive fault, a seized jackscrew, a broken coupling, a failed limit
//! switch, the e-stop); the link and scan ones are only flags in the [`FaultSet`] that the HIL
//! cabinet reads (SRC link loss, elevation link loss, corrupted frames, a bad table download, a
//! slow scan). A [`FaultSchedule`] switches faults on and off at given simulation times; the
//! assembly applies it at the start of every [`super::Assembly::step`], so with 20 ms steps a
//! fault takes effect within one scan of its time.

use crate::assembly::{DRIVES, JACKS, LIMIT_AXES, SENSOR_CHANNELS};

/// Which switch of an axis (the four limit switches each axis carries).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LimitSwitch {
    /// Pre-limit in the positive direction.
    PrePos,
    /// Pre-limit in the negative direction.
    PreNeg,
    /// Final limit in the positive direction.
    FinalPos,
    /// Final limit in the negative direction.
    FinalNeg,
}

impl LimitSwitch {
    /// The switch's bit in a limit byte (`firmware::image::LIMIT_*` order: pre +, pre −,
    /// final +, final −).
    pub const fn bit(self) -> u8 {
        match self {
            LimitSwitch::PrePos => 1 << 0,
            LimitSwitch::PreNeg => 1 << 1,
            LimitSwitch::FinalPos => 1 << 2,
            LimitSwitch::FinalNeg => 1 << 3,
        }
    }
}

/// One injectable failure. Channel and drive numbers follow `firmware::image`: jacks
/// `x, y1, y2, z1, z2, z3` are 0..6, the rotation encoder is sensor channel 6, rotation drives
/// A and B are drives 6 and 7, the rotation axis is limit axis 6.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Fault {
    /// The transducer (or the rotation encoder, channel 6) keeps reporting the value it had when
    /// the fault began, whatever the axis does.
    TransducerStuck {
        /// Sensor channel 0..7.
        channel: usize,
    },
    /// The transducer reports a value far outside the physical travel
    /// ([`super::TransducerParams::out_of_range_m`], or `..._deg` for the encoder).
    TransducerOutOfRange {
        /// Sensor channel 0..7.
        channel: usize,
    },
    /// The transducer reports no valid reading at all (broken wire, converter fault): the ADC
    /// shows its fault code.
    TransducerDead {
        /// Sensor channel 0..7.
        channel: usize,
    },
    /// The amplifier trips: it produces no armature voltage (the motor coasts, current decays)
    /// and its drive-ready signal drops.
    DriveFault {
        /// Drive 0..8.
        drive: usize,
    },
    /// The jackscrew seizes: the jack's output no longer moves; the motor stalls against it.
    Jam {
        /// Jack 0..6.
        jack: usize,
    },
    /// The coupling between gearbox and jackscrew breaks: the motor spins free (its resolver
    /// shows speed), the jackscrew is left to itself and held by its self-locking worm gear.
    BrokenCoupling {
        /// Jack 0..6.
        jack: usize,
    },
    /// A limit switch fails open in the sense of the brief: it no longer reports when actuated
    /// (its contact reads "not tripped" whatever the position).
    LimitSwitchFailedOpen {
        /// Limit axis 0..7.
        axis: usize,
        /// Which switch.
        switch: LimitSwitch,
    },
    /// The wire to a limit switch breaks: with normally-closed wiring it reads "tripped" for
    /// ever (the fail-safe failure, the counterpart of [`Fault::LimitSwitchFailedOpen`]).
    LimitSwitchWireBroken {
        /// Limit axis 0..7.
        axis: usize,
        /// Which switch.
        switch: LimitSwitch,
    },
    /// The e-stop is pressed: its loop opens and (if
    /// [`super::AssemblyParams::estop_cuts_power`]) the hard-wired chain disables every
    /// amplifier and sets every brake, whatever the controller writes.
    EStop,
    /// Flag for the cabinet: the SRC link carries nothing.
    SrcLinkLoss,
    /// Flag for the cabinet: the elevation (ASC) link carries nothing.
    ElevationLinkLoss,
    /// Flag for the cabinet: received frames are corrupted with this bit-error rate.
    CorruptFrames {
        /// Probability that any one bit is flipped (0..=1).
        bit_error_rate: f64,
    },
    /// Flag for the cabinet: the SRC downloads a bad offset table.
    BadTableDownload,
    /// Flag for the cabinet: every scan takes this much longer than measured (overrun).
    SlowScan {
        /// Extra execution time per scan [µs].
        extra_us: u32,
    },
}

/// Why a fault or schedule was refused. Nothing is changed when one is returned.
#[derive(Clone, Debug, PartialEq)]
pub enum FaultError {
    /// A channel, drive, jack or axis number out of range: the name of the field and its value.
    IndexOutOfRange {
        /// The field (`"channel"`, `"drive"`, `"jack"`, `"axis"`).
        field: &'static str,
        /// The value given.
        value: usize,
    },
    /// A bit-error rate outside 0..=1 or not finite.
    BadBitErrorRate(f64),
    /// A scheduled time negative or not finite.
    BadTime(f64),
}

impl core::fmt::Display for FaultError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            FaultError::IndexOutOfRange { field, value } => {
                write!(f, "fault {field} {value} is out of range")
            }
            FaultError::BadBitErrorRate(r) => write!(f, "bit-error rate {r} is not in 0..=1"),
            FaultError::BadTime(t) => write!(f, "fault time {t} s is negative or not finite"),
        }
    }
}

impl std::error::Error for FaultError {}

impl Fault {
    /// Checks the fault's numbers.
    pub fn validate(&self) -> Result<(), FaultError> {
        let check = |field: &'static str, value: usize, n: usize| {
            if value < n {
                Ok(())
            } else {
                Err(FaultError::IndexOutOfRange { field, value })
            }
        };
        match *self {
            Fault::TransducerStuck { channel }
            | Fault::TransducerOutOfRange { channel }
            | Fault::TransducerDead { channel } => check("channel", channel, SENSOR_CHANNELS),
            Fault::DriveFault { drive } => check("drive", drive, DRIVES),
            Fault::Jam { jack } | Fault::BrokenCoupling { jack } => check("jack", jack, JACKS),
            Fault::LimitSwitchFailedOpen { axis, .. }
            | Fault::LimitSwitchWireBroken { axis, .. } => check("axis", axis, LIMIT_AXES),
            Fault::CorruptFrames { bit_error_rate } => {
                if bit_error_rate.is_finite() && (0.0..=1.0).contains(&bit_error_rate) {
                    Ok(())
                } else {
                    Err(FaultError::BadBitErrorRate(bit_error_rate))
                }
            }
            Fault::EStop
            | Fault::SrcLinkLoss
            | Fault::ElevationLinkLoss
            | Fault::BadTableDownload
            | Fault::SlowScan { .. } => Ok(()),
        }
    }
}

/// The faults active at one instant.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FaultSet {
    /// Per sensor channel: reading frozen.
    pub transducer_stuck: [bool; SENSOR_CHANNELS],
    /// Per sensor channel: reading out of range.
    pub transducer_out_of_range: [bool; SENSOR_CHANNELS],
    /// Per sensor channel: no valid reading.
    pub transducer_dead: [bool; SENSOR_CHANNELS],
    /// Per drive: amplifier tripped.
    pub drive_fault: [bool; DRIVES],
    /// Per jack: jackscrew seized.
    pub jam: [bool; JACKS],
    /// Per jack: coupling broken.
    pub broken_coupling: [bool; JACKS],
    /// Per limit axis: switches that no longer report (`LIMIT_*` bits).
    pub limit_failed_open: [u8; LIMIT_AXES],
    /// Per limit axis: switches whose wire is broken, reading tripped (`LIMIT_*` bits).
    pub limit_wire_broken: [u8; LIMIT_AXES],
    /// E-stop pressed.
    pub estop: bool,
    /// SRC link carries nothing (cabinet flag).
    pub src_link_loss: bool,
    /// Elevation link carries nothing (cabinet flag).
    pub elevation_link_loss: bool,
    /// Bit-error rate on received frames, 0 = clean (cabinet flag).
    pub bit_error_rate: f64,
    /// The SRC downloads a bad offset table (cabinet flag).
    pub bad_table_download: bool,
    /// Extra execution time per scan [µs], 0 = none (cabinet flag).
    pub slow_scan_extra_us: u32,
}

impl FaultSet {
    /// No fault active.
    pub fn none() -> Self {
        Self::default()
    }

    /// Switches `fault` on (`active = true`) or off. Out-of-range numbers are refused and change
    /// nothing. Switching off a [`Fault::CorruptFrames`] or [`Fault::SlowScan`] ignores its
    /// number and clears the flag.
    pub fn set(&mut self, fault: Fault, active: bool) -> Result<(), FaultError> {
        fault.validate()?;
        let flag = |slot: Option<&mut bool>| {
            if let Some(s) = slot {
                *s = active;
            }
        };
        let bits = |slot: Option<&mut u8>, bit: u8| {
            if let Some(s) = slot {
                if active {
                    *s |= bit;
                } else {
                    *s &= !bit;
                }
            }
        };
        match fault {
            Fault::TransducerStuck { channel } => flag(self.transducer_stuck.get_mut(channel)),
            Fault::TransducerOutOfRange { channel } => {
                flag(self.transducer_out_of_range.get_mut(channel))
            }
            Fault::TransducerDead { channel } => flag(self.transducer_dead.get_mut(channel)),
            Fault::DriveFault { drive } => flag(self.drive_fault.get_mut(drive)),
            Fault::Jam { jack } => flag(self.jam.get_mut(jack)),
            Fault::BrokenCoupling { jack } => flag(self.broken_coupling.get_mut(jack)),
            Fault::LimitSwitchFailedOpen { axis, switch } => {
                bits(self.limit_failed_open.get_mut(axis), switch.bit())
            }
            Fault::LimitSwitchWireBroken { axis, switch } => {
                bits(self.limit_wire_broken.get_mut(axis), switch.bit())
            }
            Fault::EStop => self.estop = active,
            Fault::SrcLinkLoss => self.src_link_loss = active,
            Fault::ElevationLinkLoss => self.elevation_link_loss = active,
            Fault::CorruptFrames { bit_error_rate } => {
                self.bit_error_rate = if active { bit_error_rate } else { 0.0 };
            }
            Fault::BadTableDownload => self.bad_table_download = active,
            Fault::SlowScan { extra_us } => {
                self.slow_scan_extra_us = if active { extra_us } else { 0 };
            }
        }
        Ok(())
    }

    /// True when any fault at all is active.
    pub fn any(&self) -> bool {
        *self != Self::none()
    }
}

/// One scheduled switching of a fault.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FaultEvent {
    /// Simulation time at which it takes effect [s].
    pub at_s: f64,
    /// The fault.
    pub fault: Fault,
    /// On (`true`) or off.
    pub active: bool,
}

/// Faults switched on and off at given simulation times, applied in time order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FaultSchedule {
    /// Events sorted by time (stable: equal times keep their insertion order).
    events: Vec<FaultEvent>,
    /// Index of the first event not yet applied.
    next: usize,
}

impl FaultSchedule {
    /// An empty schedule.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds an event switching `fault` on (`active`) or off at `at_s`. Refused (nothing changed)
    /// for a bad time or bad fault numbers.
    pub fn add(&mut self, at_s: f64, fault: Fault, active: bool) -> Result<(), FaultError> {
        if !at_s.is_finite() || at_s < 0.0 {
            return Err(FaultError::BadTime(at_s));
        }
        fault.validate()?;
        let event = FaultEvent {
            at_s,
            fault,
            active,
        };
        // Insert after every event at or before the same time, so order is stable.
        let pos = self.events.partition_point(|e| e.at_s <= at_s);
        self.events.insert(pos, event);
        if pos < self.next {
            self.next += 1;
        }
        Ok(())
    }

    /// Builder form of [`FaultSchedule::add`] with `active = true`.
    pub fn with(mut self, at_s: f64, fault: Fault) -> Result<Self, FaultError> {
        self.add(at_s, fault, true)?;
        Ok(self)
    }

    /// Builder form: `fault` on at `from_s`, off again at `until_s`.
    pub fn with_window(
        mut self,
        from_s: f64,
        until_s: f64,
        fault: Fault,
    ) -> Result<Self, FaultError> {
        if !until_s.is_finite() || until_s < from_s {
            return Err(FaultError::BadTime(until_s));
        }
        self.add(from_s, fault, true)?;
        self.add(until_s, fault, false)?;
        Ok(self)
    }

    /// All events, in time order.
    pub fn events(&self) -> &[FaultEvent] {
        &self.events
    }

    /// Applies to `set` every event not yet applied whose time is at or before `now_s`, and
    /// returns how many were applied.
    pub fn apply_due(&mut self, now_s: f64, set: &mut FaultSet) -> usize {
        let mut applied = 0;
        while let Some(event) = self.events.get(self.next) {
            if event.at_s > now_s {
                break;
            }
            // Every stored event was validated on insertion.
            let _ = set.set(event.fault, event.active);
            self.next += 1;
            applied += 1;
        }
        applied
    }

    /// Time of the next event not yet applied [s], if any.
    pub fn next_event_s(&self) -> Option<f64> {
        self.events.get(self.next).map(|e| e.at_s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_numbers_are_refused_and_change_nothing() {
        let mut set = FaultSet::none();
        assert_eq!(
            set.set(Fault::Jam { jack: 6 }, true),
            Err(FaultError::IndexOutOfRange {
                field: "jack",
                value: 6
            })
        );
        assert!(set
            .set(
                Fault::CorruptFrames {
                    bit_error_rate: 1.5
                },
                true
            )
            .is_err());
        assert!(set
            .set(
                Fault::CorruptFrames {
                    bit_error_rate: f64::NAN
                },
                true
            )
            .is_err());
        assert!(!set.any());
        let mut sched = FaultSchedule::new();
        assert_eq!(
            sched.add(-1.0, Fault::EStop, true),
            Err(FaultError::BadTime(-1.0))
        );
        assert!(sched.events().is_empty());
    }

    #[test]
    fn schedule_applies_in_time_order_once() {
        let mut sched = FaultSchedule::new()
            .with_window(2.0, 3.0, Fault::Jam { jack: 4 })
            .and_then(|s| s.with(1.0, Fault::SrcLinkLoss))
            .and_then(|s| {
                s.with(
                    1.0,
                    Fault::LimitSwitchFailedOpen {
                        axis: 6,
                        switch: LimitSwitch::FinalNeg,
                    },
                )
            })
            .unwrap_or_default();
        assert_eq!(sched.events().len(), 4);
        let mut set = FaultSet::none();
        assert_eq!(sched.apply_due(0.5, &mut set), 0);
        assert_eq!(sched.apply_due(1.0, &mut set), 2);
        assert!(set.src_link_loss);
        assert_eq!(set.limit_failed_open[6], LimitSwitch::FinalNeg.bit());
        assert_eq!(sched.apply_due(2.5, &mut set), 1);
        assert!(set.jam[4]);
        assert_eq!(sched.next_event_s(), Some(3.0));
        assert_eq!(sched.apply_due(10.0, &mut set), 1);
        assert!(!set.jam[4]);
        assert_eq!(sched.apply_due(10.0, &mut set), 0);
    }

    #[test]
    fn flag_faults_carry_their_numbers() {
        let mut set = FaultSet::none();
        assert!(set
            .set(
                Fault::CorruptFrames {
                    bit_error_rate: 1e-3
                },
                true
            )
            .is_ok());
        assert!(set.set(Fault::SlowScan { extra_us: 25_000 }, true).is_ok());
        assert_eq!(set.bit_error_rate, 1e-3);
        assert_eq!(set.slow_scan_extra_us, 25_000);
        assert!(set.set(Fault::SlowScan { extra_us: 0 }, false).is_ok());
        assert_eq!(set.slow_scan_extra_us, 0);
    }
}
