//! Interlocks: trip conditions, latching, acknowledge, and the per-axis detectors.
//!
//! The status frame carries two [`Interlocks`] masks: *active* (the condition is
//! present this scan) and *latched* (tripped, awaiting a fault acknowledge). Bits 0-15 are
//! **safety** interlocks: they latch, and the scan that sees one puts every output in the safe
//! state (rate 0, enables off, brakes set) before it writes the output image. Bits 16 and up
//! are **inhibits and warnings**: they never latch; they stop motion in one direction or hold
//! a setpoint, and clear themselves.
//!
//! | bit | name | trips when | action |
//! |---|---|---|---|
//! | 0 | `ESTOP` | e-stop loop open | safe state, latched |
//! | 1 | `DRIVE_FAULT` | drive-ready lost (any mode but off), or a HAL write failed | safe, latched |
//! | 2 | `XDCR_FAULT` | ADC fault code (also on a resolver speed channel); reading beyond travel ± margin; reading frozen for `stuck_scans` while driven (jack: speed demand ≥ `driven_speed_m_per_s`; rotation: ≥ 1/40 of its speed limit, 0.1 deg/s); rotation encoder off its home window while the home switch is actuated | safe, latched |
//! | 3 | `FINAL_LIMIT` | a final-limit switch trips: latched on its rising edge, active while it is held | safe, latched; acknowledgeable from the scan after the edge even while held; then motion away from the switch only |
//! | 4 | `FOLLOWING_ERR` | jack: over a window of driven scans the travel is below a fraction of the commanded travel; rotation: \|profile − angle\| above tolerance | safe, latched |
//! | 5 | `SKEW_Y` | \|(y1 − y2) − commanded (y1 − y2)\| above tolerance; in standby and auto also \|y1 − y2\| measured above `skew_abs_m` | safe, latched |
//! | 6 | `SKEW_Z` | spread of z1..z3 errors above tolerance; in standby and auto also the measured spread above `skew_abs_m` | safe, latched |
//! | 7 | `WATCHDOG` | gap between two scans longer than the watchdog time | safe, latched |
//! | 8 | `SCAN_OVERRUN` | that many consecutive scans overran the period | safe, latched |
//! | 9 | `RESOLVER_MISMATCH` | jack: while its drive is enabled, the transducer's travel over a window of `resolver_window_scans` disagrees with the travel its motor's resolver speed integrates to by more than `resolver_mismatch_m` + `resolver_mismatch_ratio` of the latter (broken coupling, slipping or detached transducer, a runaway the P loop cannot see) | safe, latched |
//! | 16 | `PRE_LIMIT` | a pre-limit switch is tripped | no motion further in |
//! | 17 | `SOFT_LIMIT` | a reading is at or beyond its soft travel limit | no motion further out |
//! | 18 | `SRC_TIMEOUT` | no valid SRC position command (or jog) for the SRC timeout | hold position: jack targets frozen, jogs stopped; a rotation move already commanded completes |
//! | 19 | `ELEV_STALE` | elevation estimate stale | offsets frozen |
//! | 20 | `OVERRUN` | this scan's predecessor overran the period | counted |
//! | 21 | `TARGET_CLAMPED` | command + offset beyond travel | target clamped to travel |
//!
//! A fault acknowledge is all or nothing: it clears the latched bits it names only if none of
//! them is still present and none tripped in the scan the acknowledge arrives in; otherwise it is
//! refused and nothing changes. A trip and an acknowledge in the same scan therefore always
//! leave the trip latched, whatever their order inside the scan. `FINAL_LIMIT` is edge-latched:
//! from the scan after its edge it can be acknowledged while the switch is still tripped, since
//! the only way off a final limit is to drive away from it, which the directional inhibit
//! allows and the latch would not.

use crate::image::{Drives, Jack, LimitSwitches};
use crate::position_loop::Inhibit;
use crate::units::{Metres, MetresPerSecond, Ratio};

bitflags::bitflags! {
    /// Interlock bits (see the module table), as the status frame carries them in
    /// `active_interlocks` and `latched_interlocks`. Bits not named here are reserved.
    #[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
    pub struct Interlocks: u32 {
        /// E-stop loop open.
        const ESTOP = 1 << 0;
        /// Drive not ready, or an output could not be written.
        const DRIVE_FAULT = 1 << 1;
        /// Transducer (or rotation encoder) fault.
        const XDCR_FAULT = 1 << 2;
        /// Final-limit switch tripped.
        const FINAL_LIMIT = 1 << 3;
        /// Following error.
        const FOLLOWING_ERR = 1 << 4;
        /// y1/y2 skew.
        const SKEW_Y = 1 << 5;
        /// z1/z2/z3 skew.
        const SKEW_Z = 1 << 6;
        /// Scan gap longer than the watchdog time.
        const WATCHDOG = 1 << 7;
        /// Consecutive scan overruns.
        const SCAN_OVERRUN = 1 << 8;
        /// A jack's transducer and its motor's resolver disagree.
        const RESOLVER_MISMATCH = 1 << 9;
        /// Pre-limit switch tripped (directional inhibit).
        const PRE_LIMIT = 1 << 16;
        /// At or beyond a soft travel limit (directional inhibit).
        const SOFT_LIMIT = 1 << 17;
        /// SRC command timeout (holding position).
        const SRC_TIMEOUT = 1 << 18;
        /// Elevation stale (offsets frozen).
        const ELEV_STALE = 1 << 19;
        /// The previous scan overran its period.
        const OVERRUN = 1 << 20;
        /// A target was clamped to the travel limits.
        const TARGET_CLAMPED = 1 << 21;
    }
}

impl Interlocks {
    /// The safety (latching) interlocks: bits 0-15, the named ones and the reserved ones
    /// beside them (a safety interlock added later is one by its position).
    pub const SAFETY: Self = Self::from_bits_retain(0x0000_FFFF);
    /// Safety bits that latch on the rising edge of their condition only, and can be
    /// acknowledged while the condition persists.
    pub const EDGE_LATCHED: Self = Self::FINAL_LIMIT;
}

#[cfg(feature = "defmt")]
impl defmt::Format for Interlocks {
    fn format(&self, f: defmt::Formatter<'_>) {
        defmt::write!(f, "Interlocks({=u32:#x})", self.bits());
    }
}

bitflags::bitflags! {
    /// The axes a latched fault came from ([`InterlockState::tripped_axes`]): the six jacks
    /// (bit = ADC channel, [`Jack`] order), the rotation axis and the cabinet as a whole.
    #[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
    pub struct Axes: u8 {
        /// The x jack.
        const X = 1 << 0;
        /// First y jack.
        const Y1 = 1 << 1;
        /// Second y jack.
        const Y2 = 1 << 2;
        /// First z jack.
        const Z1 = 1 << 3;
        /// Second z jack.
        const Z2 = 1 << 4;
        /// Third z jack.
        const Z3 = 1 << 5;
        /// The rotation axis (encoder, switches, either of its two drives).
        const ROTATION = 1 << 6;
        /// Cabinet-wide: e-stop, watchdog, scan overrun, a failed output write.
        const CABINET = 1 << 7;
    }
}

impl Axes {
    /// The y pair (y1, y2).
    pub const Y: Self = Self::Y1.union(Self::Y2);
    /// The z triple (z1, z2, z3).
    pub const Z: Self = Self::Z1.union(Self::Z2).union(Self::Z3);
    /// The six jacks.
    pub const JACKS: Self = Self::X.union(Self::Y).union(Self::Z);

    /// The axis of one jack.
    pub const fn jack(jack: Jack) -> Self {
        Self::from_bits_retain(1 << jack.index())
    }

    /// The axes whose drives are in `drives`: a jack drive is its jack, either rotation drive
    /// the rotation axis.
    pub const fn of_drives(drives: Drives) -> Self {
        let jacks = Self::from_bits_retain(drives.intersection(Drives::JACKS).bits());
        if drives.intersects(Drives::ROTATION) {
            jacks.union(Self::ROTATION)
        } else {
            jacks
        }
    }
}

/// Latched and active interlock bits, and which axes tripped.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct InterlockState {
    latched: Interlocks,
    active: Interlocks,
    /// Safety bits that tripped (latched) in this scan: not acknowledgeable before the next.
    tripped_now: Interlocks,
    tripped_axes: Axes,
}

/// A refused fault acknowledge: the named latched bits that persist (present, or tripped in
/// this scan). Nothing was cleared.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct StillPresent(pub Interlocks);

impl InterlockState {
    /// Start a scan: forget last scan's active bits and this-scan trips (latches stay).
    pub fn begin_scan(&mut self) {
        self.active = Interlocks::empty();
        self.tripped_now = Interlocks::empty();
    }

    /// Report a condition present this scan. Safety bits (other than the edge-latched ones)
    /// latch and record the `axes` they came from.
    pub fn raise(&mut self, bit: Interlocks, axes: Axes) {
        self.active |= bit;
        let latching = bit
            .intersection(Interlocks::SAFETY)
            .difference(Interlocks::EDGE_LATCHED);
        if !latching.is_empty() {
            self.latched |= latching;
            self.tripped_now |= latching;
            self.tripped_axes |= axes;
        }
    }

    /// Latch a safety bit without it being active afterwards (edge-triggered trips).
    pub fn latch_edge(&mut self, bit: Interlocks, axes: Axes) {
        let latching = bit.intersection(Interlocks::SAFETY);
        self.latched |= latching;
        self.tripped_now |= latching;
        self.tripped_axes |= axes;
    }

    /// Clears the latched bits of `mask`, all or nothing (see the module docs): refused, with
    /// nothing changed, when a named latched bit is still present or tripped in this scan.
    /// On success returns what is still latched (bits the mask did not name).
    pub fn acknowledge(&mut self, mask: Interlocks) -> Result<Interlocks, StillPresent> {
        let persisting = self
            .active
            .difference(Interlocks::EDGE_LATCHED)
            .union(self.tripped_now);
        let blocked = mask.intersection(self.latched).intersection(persisting);
        if !blocked.is_empty() {
            return Err(StillPresent(blocked));
        }
        self.latched.remove(mask);
        if self.latched.is_empty() {
            self.tripped_axes = Axes::empty();
        }
        Ok(self.latched)
    }

    /// Bits latched and awaiting acknowledge.
    pub fn latched(&self) -> Interlocks {
        self.latched
    }

    /// Bits whose condition is present this scan.
    pub fn active(&self) -> Interlocks {
        self.active
    }

    /// Axes that contributed to the latched faults.
    pub fn tripped_axes(&self) -> Axes {
        self.tripped_axes
    }

    /// True while any safety interlock is latched or active: outputs must be safe.
    pub fn safe_state_required(&self) -> bool {
        !self.latched.is_empty()
            || self
                .active
                .intersects(Interlocks::SAFETY.difference(Interlocks::EDGE_LATCHED))
    }
}

/// Directional inhibit from the limit switches of one axis (set = tripped): a tripped
/// positive-side switch forbids motion towards +, motion towards − stays allowed.
pub fn switch_inhibit(limits: LimitSwitches) -> Inhibit {
    Inhibit {
        positive: limits.intersects(LimitSwitches::POSITIVE),
        negative: limits.intersects(LimitSwitches::NEGATIVE),
    }
}

/// Combine two inhibits (either forbids).
pub fn either(a: Inhibit, b: Inhibit) -> Inhibit {
    Inhibit {
        positive: a.positive || b.positive,
        negative: a.negative || b.negative,
    }
}

/// Final-limit switches that went from clear to tripped this scan.
pub fn final_limit_edges(prev: LimitSwitches, now: LimitSwitches) -> LimitSwitches {
    now.difference(prev).intersection(LimitSwitches::FINAL)
}

/// Detects a transducer whose raw reading does not change while its axis is driven.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct StuckDetector {
    prev_raw: i32,
    count: u16,
}

impl StuckDetector {
    /// Feed this scan's raw word and whether the axis was driven in the previous scan; true
    /// when the word has been frozen for `limit` consecutive driven scans.
    pub fn update(&mut self, raw: i32, driven: bool, limit: u16) -> bool {
        self.count = if driven && raw == self.prev_raw {
            self.count.saturating_add(1)
        } else {
            0
        };
        self.prev_raw = raw;
        self.count >= limit
    }
}

/// Detects a jack that does not make the travel it is commanded to (jam, broken coupling,
/// drive not following). Over each window of consecutive driven scans it compares the measured
/// travel with the commanded travel `Σ v·T`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ProgressMonitor {
    count: u16,
    start_m: Metres,
    commanded_m: Metres,
}

impl ProgressMonitor {
    /// Feed one scan: the position before (`prev_m`) and now (`pos_m`), the speed demand that
    /// acted in between, whether it counts as driven, and the travel it commanded
    /// (`step_m` = v·T). True when a window ends short of `min_progress` of the command.
    pub fn update(
        &mut self,
        prev_m: Metres,
        pos_m: Metres,
        driven: bool,
        step_m: Metres,
        window: u16,
        min_progress: Ratio,
    ) -> bool {
        if !driven {
            self.count = 0;
            return false;
        }
        if self.count == 0 {
            self.start_m = prev_m;
            self.commanded_m = Metres::ZERO;
        }
        self.count = self.count.saturating_add(1);
        self.commanded_m = self.commanded_m + step_m;
        if self.count < window {
            return false;
        }
        self.count = 0;
        let made = pos_m - self.start_m;
        let wanted = self.commanded_m * min_progress;
        if wanted >= Metres::ZERO {
            made < wanted
        } else {
            made > wanted
        }
    }
}

/// The limits of a [`ResolverCheck`], derived once from the settings
/// ([`crate::settings::Tolerances`]) in its own units: twice the resolver's travel, as a sum
/// of per-scan speeds (`I8F24` m/s bits), so that no scan divides.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ResolverLimits {
    /// Window length \[scans] (`tolerances.resolver_window_scans`, 1..=3000).
    pub window: u16,
    /// `2·resolver_mismatch_m / T` as a sum of speed bits.
    pub abs_sum: i64,
    /// `tolerances.resolver_mismatch_ratio` (`I8F24` bits, in (0, 1]).
    pub ratio_bits: i32,
    /// `1/T` (`I8F24` bits of 1/s): measured metres into speed·scan units.
    pub rate_bits: i32,
}

impl ResolverLimits {
    /// The limits for a window, an absolute and a relative tolerance, and the scan rate.
    pub fn new(window: u16, abs_m: Metres, ratio: Ratio, rate: crate::units::PerSecond) -> Self {
        Self {
            window,
            abs_sum: (i64::from(abs_m.to_bits()) * i64::from(rate.to_bits())) >> 23,
            ratio_bits: ratio.to_bits(),
            rate_bits: rate.to_bits(),
        }
    }
}

/// Cross-checks a jack's transducer against its motor's resolver (the tach feedback of the
/// rate loop): the two see the same motion through the rigid gearing, so over each window of
/// consecutive judged scans the measured travel must match the resolver's speed integrated by
/// the trapezoid rule (both are sampled at the scan's instant). The tolerance is an absolute
/// part (noise, quantisation, the screw's compliance under a changing load) and a part
/// proportional to the resolver's travel (scale errors of resolver and transducer). A window
/// restarts when it ends, so a mismatch slower than `abs / window` goes unseen (default:
/// 0.1 mm in 5 s, 20 µm/s); the absolute skew limit bounds such a creep on the y and z axes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ResolverCheck {
    count: u16,
    start_m: Metres,
    /// `Σ (v_prev + v_now)` over the window \[`I8F24` m/s bits]: twice the resolver travel / T.
    sum: i64,
    /// `Σ |v_prev + v_now|` over the window.
    abs_sum: i64,
    /// Last scan's resolver speed, `None` after a fault code.
    prev_v: Option<MetresPerSecond>,
}

impl ResolverCheck {
    /// Feed one scan: the positions before (`prev_m`) and now (`pos_m`), the resolver's speed
    /// now (`None`: fault code), and whether the interval counts (drive enabled, both readings
    /// valid). True when the travels disagree beyond the tolerance. Not inlined: LTO copied
    /// it into each of the six unrolled jacks of `read_jacks` (out of line: −284 B of flash,
    /// ~170 fewer instructions in the mean scan, measured with `scripts/budgets.sh`).
    #[inline(never)]
    pub fn update(
        &mut self,
        prev_m: Metres,
        pos_m: Metres,
        speed: Option<MetresPerSecond>,
        judged: bool,
        lim: &ResolverLimits,
    ) -> bool {
        let prev = core::mem::replace(&mut self.prev_v, speed);
        let (Some(v0), Some(v1), true) = (prev, speed, judged) else {
            self.count = 0;
            return false;
        };
        if self.count == 0 {
            self.start_m = prev_m;
            self.sum = 0;
            self.abs_sum = 0;
        }
        self.count = self.count.saturating_add(1);
        let step = i64::from(v0.to_bits()) + i64::from(v1.to_bits());
        self.sum += step;
        self.abs_sum += step.abs();
        let made = i64::from((pos_m - self.start_m).to_bits());
        let made_sum = (made * i64::from(lim.rate_bits)) >> 23;
        // A reading is below 2²¹ bits (`ResolverScale`) and a window at most 3000 scans, so
        // abs_sum < 2³⁴ and its product with a ratio ≤ 1 (2²⁴) < 2⁵⁸: exact.
        let allowed = lim.abs_sum + ((self.abs_sum * i64::from(lim.ratio_bits)) >> 24);
        if self.count >= lim.window {
            self.count = 0;
        }
        (made_sum - self.sum).abs() > allowed
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn test_latched_fault_needs_acknowledge_and_stays_while_present() {
        let mut s = InterlockState::default();
        s.begin_scan();
        s.raise(Interlocks::ESTOP, Axes::CABINET);
        assert!(s.safe_state_required());
        // Acknowledge while the e-stop is still open: refused, nothing cleared.
        assert_eq!(
            s.acknowledge(Interlocks::all()),
            Err(StillPresent(Interlocks::ESTOP))
        );
        s.begin_scan();
        // Closed again, but still latched until acknowledged.
        assert!(s.safe_state_required());
        assert_eq!(
            s.acknowledge(Interlocks::DRIVE_FAULT),
            Ok(Interlocks::ESTOP),
            "other bits do not clear it"
        );
        assert_eq!(s.acknowledge(Interlocks::ESTOP), Ok(Interlocks::empty()));
        assert!(!s.safe_state_required());
        assert_eq!(s.tripped_axes(), Axes::empty());
    }

    #[test]
    fn test_acknowledge_is_all_or_nothing() {
        let mut s = InterlockState::default();
        s.begin_scan();
        s.raise(Interlocks::ESTOP | Interlocks::DRIVE_FAULT, Axes::CABINET);
        s.begin_scan();
        s.raise(Interlocks::ESTOP, Axes::CABINET);
        // DRIVE_FAULT is gone, ESTOP is not: an acknowledge naming both clears neither.
        assert_eq!(
            s.acknowledge(Interlocks::ESTOP | Interlocks::DRIVE_FAULT),
            Err(StillPresent(Interlocks::ESTOP))
        );
        assert_eq!(s.latched(), Interlocks::ESTOP | Interlocks::DRIVE_FAULT);
        assert_eq!(
            s.acknowledge(Interlocks::DRIVE_FAULT),
            Ok(Interlocks::ESTOP)
        );
    }

    #[test]
    fn test_trip_in_the_scan_of_an_acknowledge_stays_latched() {
        // Every safety bit, raised (level) or edge-latched, in the same scan as an acknowledge
        // of everything: the acknowledge is refused and the bit stays latched.
        for bit in (0..16).map(|b| Interlocks::from_bits_retain(1 << b)) {
            // Edge-latched bits latch on their edge only; a level raise of them never latches.
            let ways: &[bool] = if bit.intersects(Interlocks::EDGE_LATCHED) {
                &[true]
            } else {
                &[false, true]
            };
            for &edge in ways {
                let mut s = InterlockState::default();
                s.begin_scan();
                if edge {
                    s.latch_edge(bit, Axes::X);
                } else {
                    s.raise(bit, Axes::X);
                }
                // The wire's "acknowledge all" (0xFFFFFFFF) names the reserved bits too.
                let all = Interlocks::from_bits_retain(u32::MAX);
                assert_eq!(s.acknowledge(all), Err(StillPresent(bit)), "{bit:?}");
                assert_eq!(s.latched(), bit);
                assert!(s.safe_state_required());
            }
        }
    }

    #[test]
    fn test_resolver_check_trips_beyond_its_allowance_not_at_it() {
        // Raw limits, so that the sums are plain integers: the measured travel counts one speed
        // bit per metre bit (rate 2²³ bits = 0.5 1/s, so 2·made·rate >> 24 = made), no ratio.
        let lim = ResolverLimits {
            window: 100,
            abs_sum: 1000,
            ratio_bits: 0,
            rate_bits: 1 << 23,
        };
        let v = Some(MetresPerSecond::from_bits(500));
        let (zero, mut c) = (Metres::ZERO, ResolverCheck::default());
        // The first scan only primes the previous speed (none yet): not judged.
        assert!(!c.update(zero, zero, v, true, &lim));
        // The jack stands, the resolver says 500 + 500: a mismatch of exactly the allowance.
        assert!(!c.update(zero, zero, v, true, &lim), "at the allowance");
        assert!(c.update(zero, zero, v, true, &lim), "beyond it");
        // The measured travel counts the other way: a jack that made the resolver's travel
        // (2000 bits over the two scans) agrees.
        let mut c = ResolverCheck::default();
        c.update(zero, zero, v, true, &lim);
        c.update(zero, Metres::from_bits(1000), v, true, &lim);
        assert!(!c.update(
            Metres::from_bits(1000),
            Metres::from_bits(2000),
            v,
            true,
            &lim
        ));
        // The ratio part: 1/2 of the resolver's |travel| (2000) widens the allowance to 2000.
        let half = ResolverLimits {
            ratio_bits: 1 << 23,
            ..lim
        };
        let mut c = ResolverCheck::default();
        c.update(zero, zero, v, true, &half);
        c.update(zero, zero, v, true, &half);
        assert!(
            !c.update(zero, zero, v, true, &half),
            "2000 within 1000 + 1000"
        );
        assert!(
            c.update(zero, zero, v, true, &half),
            "3000 beyond 1000 + 1500"
        );
    }

    #[test]
    fn test_safety_is_every_named_bit_below_16_and_nothing_above() {
        for (name, bit) in Interlocks::all().iter_names() {
            let safety = bit.bits() < 1 << 16;
            assert_eq!(Interlocks::SAFETY.contains(bit), safety, "{name}");
        }
        assert!(Interlocks::SAFETY.contains(Interlocks::EDGE_LATCHED));
    }

    #[test]
    fn test_axes_of_drives_and_jacks() {
        assert_eq!(Axes::of_drives(Drives::all()), Axes::JACKS | Axes::ROTATION);
        assert_eq!(Axes::of_drives(Drives::ROTATION_B), Axes::ROTATION);
        assert_eq!(
            Axes::of_drives(Drives::Y2 | Drives::Z3),
            Axes::Y2 | Axes::Z3
        );
        assert_eq!(Axes::of_drives(Drives::empty()), Axes::empty());
        for (jack, drive) in Jack::ALL.iter().zip(Drives::JACKS.iter()) {
            assert_eq!(Axes::jack(*jack).bits(), drive.bits());
        }
        assert_eq!(Axes::Y, Axes::jack(Jack::Y1) | Axes::jack(Jack::Y2));
    }

    #[test]
    fn test_inhibits_never_latch() {
        let mut s = InterlockState::default();
        s.begin_scan();
        s.raise(Interlocks::PRE_LIMIT | Interlocks::SRC_TIMEOUT, Axes::X);
        assert_eq!(s.latched(), Interlocks::empty());
        assert!(!s.safe_state_required());
        s.begin_scan();
        assert_eq!(s.active(), Interlocks::empty());
    }

    #[test]
    fn test_final_limit_allows_motion_away() {
        let inh = switch_inhibit(LimitSwitches::FINAL_POS | LimitSwitches::PRE_POS);
        assert!(inh.positive && !inh.negative);
        let inh = switch_inhibit(LimitSwitches::PRE_NEG);
        assert!(!inh.positive && inh.negative);
        // Edge: only a newly tripped final limit latches.
        let none = LimitSwitches::empty();
        assert_eq!(
            final_limit_edges(none, LimitSwitches::FINAL_POS),
            LimitSwitches::FINAL_POS
        );
        assert_eq!(
            final_limit_edges(LimitSwitches::FINAL_POS, LimitSwitches::FINAL_POS),
            none
        );
        assert_eq!(final_limit_edges(none, LimitSwitches::PRE_POS), none);
        // Latched on the edge, acknowledgeable while the switch is still tripped, and then
        // no longer forcing the safe state.
        let mut s = InterlockState::default();
        s.begin_scan();
        s.latch_edge(Interlocks::FINAL_LIMIT, Axes::X);
        s.raise(Interlocks::FINAL_LIMIT, Axes::X);
        assert!(s.safe_state_required());
        assert!(
            s.acknowledge(Interlocks::FINAL_LIMIT).is_err(),
            "not in the scan of the edge"
        );
        s.begin_scan();
        s.raise(Interlocks::FINAL_LIMIT, Axes::X);
        assert!(s.safe_state_required(), "still latched from the edge");
        assert_eq!(
            s.acknowledge(Interlocks::FINAL_LIMIT),
            Ok(Interlocks::empty())
        );
        s.begin_scan();
        s.raise(Interlocks::FINAL_LIMIT, Axes::X);
        assert!(!s.safe_state_required());
        assert_eq!(s.latched(), Interlocks::empty());
    }

    #[test]
    fn test_stuck_transducer_detected_only_while_driven() {
        let mut d = StuckDetector::default();
        for _ in 0..100 {
            assert!(!d.update(42, false, 25), "an idle jack may read constant");
        }
        for i in 0..24 {
            assert!(!d.update(42, true, 25), "scan {i}");
        }
        assert!(d.update(42, true, 25));
        assert!(!d.update(43, true, 25), "a change resets the count");
    }

    #[test]
    fn test_jam_trips_following_error_and_healthy_jack_does_not() {
        let t = crate::units::ScanPeriod::from_us(20_000).unwrap();
        let step = t.travel(crate::units::MetresPerSecond::lit("0.00127"));
        let ratio = Ratio::lit("0.25");
        // Healthy at −7 dB (45 % of the command): no trip over many windows.
        let mut m = ProgressMonitor::default();
        let mut pos = Metres::ZERO;
        for _ in 0..200 {
            let next = pos + step * Ratio::lit("0.45");
            assert!(!m.update(pos, next, true, step, 25, ratio));
            pos = next;
        }
        // Jammed: trips at the end of the first window.
        let mut m = ProgressMonitor::default();
        let mut trips = [false; 25];
        for t in trips.iter_mut() {
            *t = m.update(pos, pos, true, step, 25, ratio);
        }
        assert!(trips[..24].iter().all(|t| !t) && trips[24]);
        // Moving the wrong way trips too (negative command).
        let mut m = ProgressMonitor::default();
        let mut p = Metres::ZERO;
        let mut tripped = false;
        for _ in 0..25 {
            let next = p + step;
            tripped |= m.update(p, next, true, -step, 25, ratio);
            p = next;
        }
        assert!(tripped);
    }
}
