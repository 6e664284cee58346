//! Faults of a HIL run, and when they happen.
//!
//! A run can fail in two places: in the plant (a physical [`PlantFault`]: transducer, drive,
//! jackscrew, coupling, limit switch, e-stop; plant-sim simulates them) and in the cabinet
//! around the firmware (a [`CabinetFault`]: a link that carries nothing or corrupts bits, a bad
//! table download by the SRC, a scan that takes too long; only the HIL knows links and scans).
//! [`HilFault`] is either, and one [`FaultSchedule`] switches both on and off at given
//! simulation times. The HIL applies it once per scan, after the firmware's scan and before the
//! plant's step, at the plant's clock ([`plant_sim::assembly::Assembly::time_s`]): a plant fault
//! acts on that step, so the next scan's inputs show it; a cabinet fault acts from the next
//! scan on. Both thus take effect within one scan of their time.

pub use plant_sim::assembly::Fault as PlantFault;

/// A failure of the cabinet around the firmware (the HIL turns it into link states, SRC
/// behaviour and simulated execution time).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CabinetFault {
    /// The SRC link carries nothing.
    SrcLinkLoss,
    /// The elevation (ASC) link carries nothing.
    ElevationLinkLoss,
    /// Received frames on both links are corrupted with this bit-error rate.
    CorruptFrames {
        /// Probability that any one bit is flipped (0..=1).
        bit_error_rate: f64,
    },
    /// The SRC downloads a bad offset table.
    BadTableDownload,
    /// Every scan takes this much longer than nominal (overrun; beyond the watchdog time the
    /// board resets).
    SlowScan {
        /// Extra execution time per scan \[µs\].
        extra_us: u32,
    },
}

/// One fault of a HIL run: in the plant or in the cabinet.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum HilFault {
    /// A physical failure, simulated by the plant.
    Plant(PlantFault),
    /// A failure of the links, the SRC or the scan.
    Cabinet(CabinetFault),
}

impl From<PlantFault> for HilFault {
    fn from(f: PlantFault) -> Self {
        HilFault::Plant(f)
    }
}

impl From<CabinetFault> for HilFault {
    fn from(f: CabinetFault) -> Self {
        HilFault::Cabinet(f)
    }
}

/// Why a fault or schedule was refused. Nothing is changed when one is returned.
#[derive(Clone, Debug, PartialEq)]
pub enum FaultError {
    /// The plant refused the fault (a channel, drive, jack or axis out of range).
    Plant(plant_sim::assembly::FaultError),
    /// A bit-error rate outside 0..=1 or not finite.
    BadBitErrorRate(f64),
    /// A scheduled time negative or not finite.
    BadTime(f64),
}

impl core::fmt::Display for FaultError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            FaultError::Plant(e) => write!(f, "{e}"),
            FaultError::BadBitErrorRate(r) => write!(f, "bit-error rate {r} is not in 0..=1"),
            FaultError::BadTime(t) => write!(f, "fault time {t} s is negative or not finite"),
        }
    }
}

impl std::error::Error for FaultError {}

impl HilFault {
    /// Checks the fault's numbers.
    pub fn validate(&self) -> Result<(), FaultError> {
        match *self {
            HilFault::Plant(f) => f.validate().map_err(FaultError::Plant),
            HilFault::Cabinet(CabinetFault::CorruptFrames { bit_error_rate })
                if !(bit_error_rate.is_finite() && (0.0..=1.0).contains(&bit_error_rate)) =>
            {
                Err(FaultError::BadBitErrorRate(bit_error_rate))
            }
            HilFault::Cabinet(_) => Ok(()),
        }
    }
}

/// The cabinet faults active at one instant.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CabinetFaults {
    /// SRC link carries nothing.
    pub src_link_loss: bool,
    /// Elevation link carries nothing.
    pub elevation_link_loss: bool,
    /// Bit-error rate on received frames, 0 = clean.
    pub bit_error_rate: f64,
    /// The SRC downloads a bad offset table.
    pub bad_table_download: bool,
    /// Extra execution time per scan \[µs\], 0 = none.
    pub slow_scan_extra_us: u32,
}

impl CabinetFaults {
    /// Switches `fault` on or off. Switching off a [`CabinetFault::CorruptFrames`] or
    /// [`CabinetFault::SlowScan`] ignores its number and clears the flag.
    pub fn set(&mut self, fault: CabinetFault, active: bool) {
        match fault {
            CabinetFault::SrcLinkLoss => self.src_link_loss = active,
            CabinetFault::ElevationLinkLoss => self.elevation_link_loss = active,
            CabinetFault::CorruptFrames { bit_error_rate } => {
                self.bit_error_rate = if active { bit_error_rate } else { 0.0 };
            }
            CabinetFault::BadTableDownload => self.bad_table_download = active,
            CabinetFault::SlowScan { extra_us } => {
                self.slow_scan_extra_us = if active { extra_us } else { 0 };
            }
        }
    }

    /// True when any cabinet fault is active.
    pub fn any(&self) -> bool {
        *self != Self::default()
    }
}

/// One scheduled switching of a fault.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FaultEvent {
    /// Simulation time at which it takes effect \[s\].
    pub at_s: f64,
    /// The fault.
    pub fault: HilFault,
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
    pub fn add(
        &mut self,
        at_s: f64,
        fault: impl Into<HilFault>,
        active: bool,
    ) -> Result<(), FaultError> {
        let fault = fault.into();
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
    pub fn with(mut self, at_s: f64, fault: impl Into<HilFault>) -> Result<Self, FaultError> {
        self.add(at_s, fault, true)?;
        Ok(self)
    }

    /// Builder form: `fault` on at `from_s`, off again at `until_s`.
    pub fn with_window(
        mut self,
        from_s: f64,
        until_s: f64,
        fault: impl Into<HilFault>,
    ) -> Result<Self, FaultError> {
        let fault = fault.into();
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

    /// Hands every event not yet applied whose time is at or before `now_s` to `apply`, in
    /// time order, and returns how many there were.
    pub fn apply_due(&mut self, now_s: f64, mut apply: impl FnMut(HilFault, bool)) -> usize {
        let mut applied = 0;
        while let Some(event) = self.events.get(self.next) {
            if event.at_s > now_s {
                break;
            }
            apply(event.fault, event.active);
            self.next += 1;
            applied += 1;
        }
        applied
    }

    /// Time of the next event not yet applied \[s\], if any.
    pub fn next_event_s(&self) -> Option<f64> {
        self.events.get(self.next).map(|e| e.at_s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use plant_sim::assembly::LimitSwitch;

    #[test]
    fn bad_numbers_are_refused_and_change_nothing() {
        let mut sched = FaultSchedule::new();
        assert_eq!(
            sched.add(-1.0, PlantFault::EStop, true),
            Err(FaultError::BadTime(-1.0))
        );
        for rate in [1.5, -0.1, f64::NAN, f64::INFINITY] {
            let corrupt = CabinetFault::CorruptFrames {
                bit_error_rate: rate,
            };
            assert!(matches!(
                sched.add(1.0, corrupt, true),
                Err(FaultError::BadBitErrorRate(_))
            ));
        }
        assert!(matches!(
            sched.add(1.0, PlantFault::Jam { jack: 6 }, true),
            Err(FaultError::Plant(_))
        ));
        assert!(sched.events().is_empty());
    }

    #[test]
    fn schedule_applies_in_time_order_once() {
        let mut sched = FaultSchedule::new()
            .with_window(2.0, 3.0, PlantFault::Jam { jack: 4 })
            .and_then(|s| s.with(1.0, CabinetFault::SrcLinkLoss))
            .and_then(|s| {
                s.with(
                    1.0,
                    PlantFault::LimitSwitchFailedOpen {
                        axis: 6,
                        switch: LimitSwitch::FinalNeg,
                    },
                )
            })
            .unwrap_or_default();
        assert_eq!(sched.events().len(), 4);
        let mut seen = Vec::new();
        let mut log = |f: HilFault, on: bool| seen.push((f, on));
        assert_eq!(sched.apply_due(0.5, &mut log), 0);
        assert_eq!(sched.apply_due(1.0, &mut log), 2);
        assert_eq!(sched.apply_due(2.5, &mut log), 1);
        assert_eq!(sched.next_event_s(), Some(3.0));
        assert_eq!(sched.apply_due(10.0, &mut log), 1);
        assert_eq!(sched.apply_due(10.0, &mut log), 0);
        assert_eq!(
            seen.first(),
            Some(&(HilFault::Cabinet(CabinetFault::SrcLinkLoss), true)),
            "equal times keep their insertion order"
        );
        assert_eq!(
            seen.last(),
            Some(&(HilFault::Plant(PlantFault::Jam { jack: 4 }), false))
        );
    }

    #[test]
    fn cabinet_faults_carry_their_numbers() {
        let mut set = CabinetFaults::default();
        set.set(
            CabinetFault::CorruptFrames {
                bit_error_rate: 1e-3,
            },
            true,
        );
        set.set(CabinetFault::SlowScan { extra_us: 25_000 }, true);
        assert_eq!(set.bit_error_rate, 1e-3);
        assert_eq!(set.slow_scan_extra_us, 25_000);
        set.set(CabinetFault::SlowScan { extra_us: 0 }, false);
        assert_eq!(set.slow_scan_extra_us, 0);
        set.set(
            CabinetFault::CorruptFrames {
                bit_error_rate: 0.5,
            },
            false,
        );
        assert!(!set.any());
    }
}
