//! The holding brake of one jack: released before a move, set after it.
//!
//! The brakes are spring-applied and electrically released (output bit set = coil on =
//! released), so a jack at rest is held by its brake, not by a zero rate command: on a
//! back-drivable train a zero command holds only while the amplifier fights the load, and
//! not at all once the drives are off. One [`Brake`] per jack, run each scan:
//!
//! | phase | coil | the loop may drive | leaves when |
//! |---|---|---|---|
//! | `Set` | off | no | a move is asked for → `Releasing` |
//! | `Releasing` | on | no (rate 0) | `release_scans` have passed → `Released` |
//! | `Released` | on | yes | the jack has rested `settle_scans` → `Set` |
//!
//! A move asked for while the brake is released (also during the settle time) starts at once;
//! one asked for while it is set waits the release delay, so the motor never drives against
//! a brake that may still hold. Drives disabled or the safe state: `Set` at once
//! ([`Brake::set_now`]).

use crate::settings::BrakeSettings;
use crate::units::ScanPeriod;

/// The brake timing in scans, derived once from [`BrakeSettings`] and the scan period.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BrakeTiming {
    /// Scans from coil on to the first driven scan.
    pub release_scans: u16,
    /// Scans at rest before the coil goes off.
    pub settle_scans: u16,
}

impl BrakeTiming {
    /// Each time rounded up to whole scans (a delay is never cut short); saturates at
    /// 65 535 scans.
    pub fn new(s: &BrakeSettings, period: ScanPeriod) -> Self {
        let us = period.us().max(1);
        let scans = |t_us: u32| u16::try_from(t_us.div_ceil(us)).unwrap_or(u16::MAX);
        Self {
            release_scans: scans(s.release_delay_us),
            settle_scans: scans(s.settle_us),
        }
    }
}

/// Where a brake is in its cycle (see the module docs).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum BrakePhase {
    /// Coil off: the brake holds.
    #[default]
    Set,
    /// Coil on for this many scans, the brake not yet known free.
    Releasing(u16),
    /// Free; the jack has been at rest for this many scans.
    Released(u16),
}

/// The brake of one jack.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Brake {
    phase: BrakePhase,
}

impl Brake {
    /// This scan's step: `moving` is whether the jack is asked to move or is still moving
    /// (deadband driving, or a speed demand not yet ramped to 0). Returns whether the loop may
    /// drive the jack this scan.
    pub fn update(&mut self, t: &BrakeTiming, moving: bool) -> bool {
        self.phase = match self.phase {
            BrakePhase::Set if moving => Self::releasing(t, 0),
            BrakePhase::Set => BrakePhase::Set,
            BrakePhase::Releasing(n) => Self::releasing(t, n),
            BrakePhase::Released(_) if moving => BrakePhase::Released(0),
            BrakePhase::Released(rest) => {
                let rest = rest.saturating_add(1);
                if rest >= t.settle_scans {
                    BrakePhase::Set
                } else {
                    BrakePhase::Released(rest)
                }
            }
        };
        self.may_drive()
    }

    /// `n` scans of coil on so far: one more, and free once `release_scans` have passed.
    fn releasing(t: &BrakeTiming, n: u16) -> BrakePhase {
        if n >= t.release_scans {
            BrakePhase::Released(0)
        } else {
            BrakePhase::Releasing(n.saturating_add(1))
        }
    }

    /// True when the brake is known free: the only state in which its motor may be driven.
    pub fn may_drive(&self) -> bool {
        matches!(self.phase, BrakePhase::Released(_))
    }

    /// True while the brake will still hold the jack in this scan's drive: set, or releasing
    /// with more than this scan to go (the axis reference waits for it).
    pub fn holds_this_scan(&self, t: &BrakeTiming) -> bool {
        match self.phase {
            BrakePhase::Set => true,
            BrakePhase::Releasing(n) => n < t.release_scans,
            BrakePhase::Released(_) => false,
        }
    }

    /// True while the coil is on (releasing or released): the brake output.
    pub fn coil_on(&self) -> bool {
        self.phase != BrakePhase::Set
    }

    /// The phase (for status and tests).
    pub fn phase(&self) -> BrakePhase {
        self.phase
    }

    /// Coil off at once (drives disabled, safe state).
    pub fn set_now(&mut self) {
        self.phase = BrakePhase::Set;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const T: BrakeTiming = BrakeTiming {
        release_scans: 5,
        settle_scans: 25,
    };

    /// A brake taken through its release delay by a move (5 scans releasing, then free).
    fn released() -> Brake {
        let mut b = Brake::default();
        for _ in 0..6 {
            b.update(&T, true);
        }
        assert!(b.may_drive());
        b
    }

    #[test]
    fn timing_rounds_up_to_whole_scans() {
        let p = ScanPeriod::from_us(20_000).unwrap();
        let t = BrakeTiming::new(
            &BrakeSettings {
                release_delay_us: 100_000,
                settle_us: 500_001,
            },
            p,
        );
        assert_eq!(t.release_scans, 5);
        assert_eq!(t.settle_scans, 26, "a delay is never cut short");
    }

    #[test]
    fn a_move_waits_the_release_delay_with_the_coil_on() {
        let mut b = Brake::default();
        assert!(!b.coil_on() && !b.may_drive());
        for scan in 0..5 {
            assert!(!b.update(&T, true), "scan {scan}: still releasing");
            assert!(b.coil_on(), "scan {scan}: coil on");
        }
        assert!(b.update(&T, true), "free after 5 scans = 100 ms");
    }

    #[test]
    fn the_brake_sets_after_the_settle_time_and_not_before() {
        let mut b = released();
        for scan in 0..24 {
            assert!(b.update(&T, false), "scan {scan}: settling, still free");
        }
        assert!(!b.update(&T, false), "set after 25 scans at rest");
        assert!(!b.coil_on());
    }

    #[test]
    fn a_move_inside_the_settle_time_starts_at_once() {
        let mut b = released();
        for _ in 0..20 {
            b.update(&T, false);
        }
        assert!(b.update(&T, true), "no new release delay");
        for _ in 0..24 {
            assert!(b.update(&T, false), "the settle time restarts");
        }
    }

    #[test]
    fn set_now_holds_at_once_and_a_new_move_waits_again() {
        let mut b = released();
        b.set_now();
        assert!(!b.coil_on() && !b.may_drive());
        assert!(!b.update(&T, true), "released again: the delay again");
    }

    #[test]
    fn zero_delays_release_and_set_in_one_scan() {
        let t = BrakeTiming {
            release_scans: 0,
            settle_scans: 0,
        };
        let mut b = Brake::default();
        assert!(b.update(&t, true));
        assert!(!b.update(&t, false));
    }
}
