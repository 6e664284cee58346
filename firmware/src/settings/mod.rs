//! Controller settings: immutable, validated once, kept apart from run state (as in quartiq's
//! `idsp`, where a filter's configuration and its state are separate values).
//!
//! [`Settings::default()`] is the product default. Every number that comes from the JPL article
//! cites its table; numbers the article does not give are marked *illustrative* with the reason
//! for the value. All quantities are fixed point ([`crate::units`]); the constants below are
//! evaluated at compile time (`lit`), so building the defaults cannot panic.
//!
//! # DAC scaling (shared convention with the plant model)
//! A jack speed demand `v` [m/s] becomes a motor-rate demand `ω = v·Ng·Nj` [rad/s]
//! (`Ng` = 16, Table 3 gearbox; `Nj` = 2π·2667 rad/m, Table 3 jackscrew), the rate-loop input
//! in volts is `ω` over the resolver scale (3600 r/min per 8 V, §IV.E: 47.124 rad/s per V), and
//! the DAC word is `volts·32768/10` (±10 V full scale, [`crate::image`]). The 2π cancels, so the
//! whole chain is an exact rational number that [`DacScaling::counts_per_m_per_s`] evaluates in
//! integer arithmetic: 18 643 681 counts per m/s, i.e. full speed 0.00127 m/s ≈ 23 678 counts
//! ≈ 7.23 V.

pub mod download;
pub mod wire;

use crate::elevation::ElevationConfig;
use crate::image::Jack;
use crate::units::divide::div_rem_u64_u32;
use crate::units::{
    CountsPerDegreePerSecond, CountsPerMetrePerSecond, Degrees, DegreesPerSecond,
    DegreesPerSecondSquared, Metres, MetresPerSecond, MetresPerSecondSquared, PerSecond, Ratio,
    ResolverScale, ScanPeriod,
};

// ---- Table 1 of the article -------------------------------------------------------------
/// x-axis travel, Table 1: ±0.0762 m (±3 in.).
pub const X_TRAVEL_M: (Metres, Metres) = (Metres::lit("-0.0762"), Metres::lit("0.0762"));
/// y-axis travel, Table 1: +0.127 m (+5 in.) to −0.1778 m (−7 in.).
pub const Y_TRAVEL_M: (Metres, Metres) = (Metres::lit("-0.1778"), Metres::lit("0.127"));
/// z-axis travel, Table 1: +0.10668 m (+4.2 in.) to −0.1143 m (−4.5 in.).
pub const Z_TRAVEL_M: (Metres, Metres) = (Metres::lit("-0.1143"), Metres::lit("0.10668"));
/// Subreflector linear travel speed, Table 1: 0.00127 m/s (3 in./min).
pub const SPEED_LIMIT_M_PER_S: MetresPerSecond = MetresPerSecond::lit("0.00127");
/// Axis travel acceleration, Table 1: 0.025 m/s².
pub const ACCEL_LIMIT_M_PER_S2: MetresPerSecondSquared = MetresPerSecondSquared::lit("0.025");
/// Torus radius: half the torus diameter of Table 1 (2.04 m).
pub const TORUS_RADIUS_M: Metres = Metres::lit("1.02");
/// Position-loop gain, §V.C: Kp = 10 (1/s).
pub const KP_PER_S: PerSecond = PerSecond::lit("10");
/// Rotational speed, Table 1: 0 to 4 deg/s.
pub const ROTATION_SPEED_LIMIT_DEG_PER_S: DegreesPerSecond = DegreesPerSecond::lit("4");
/// Rotational acceleration (minimum), Table 1: 1 deg/s².
pub const ROTATION_ACCEL_DEG_PER_S2: DegreesPerSecondSquared = DegreesPerSecondSquared::lit("1");
/// Rotation accuracy, Table 1: 0.0022 deg.
pub const ROTATION_ACCURACY_DEG: Degrees = Degrees::lit("0.0022");
/// Anti-backlash preload of the rotation pair [DAC counts]: the bias that keeps both pinions
/// on opposite flanks against the plant's largest ring load with a margin of 1.5 (Table 1's
/// inertia, speed and acceleration, Table 2's motor, `assembly.toml` `[rotation]`; derivation
/// in [`crate::rotation`], and in [`RotationSettings::preload_counts`]). 86.5 mV = 283.4
/// counts, rounded up. `hal-mock`'s tests recompute it from the plant's parameter files.
pub const ROTATION_PRELOAD_COUNTS: i16 = 284;
/// Linear position accuracy, Table 1: 0.00005 m (0.002 in.).
pub const LINEAR_ACCURACY_M: Metres = Metres::lit("0.00005");
/// The article's deadband (§II): the SRDC drives only when the error exceeds 0.00127 m.
pub const ARTICLE_DEADBAND_M: Metres = Metres::lit("0.00127");

/// Travel range of one axis \[m].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct AxisLimits {
    /// Lowest allowed position \[m].
    pub min_m: Metres,
    /// Highest allowed position \[m].
    pub max_m: Metres,
}

impl AxisLimits {
    /// Limits from a `(min, max)` pair.
    pub const fn new(range: (Metres, Metres)) -> Self {
        Self {
            min_m: range.0,
            max_m: range.1,
        }
    }

    /// True when `pos_m` lies within `[min_m, max_m]`.
    pub fn contains(&self, pos_m: Metres) -> bool {
        pos_m >= self.min_m && pos_m <= self.max_m
    }
}

/// Soft travel limits per axis (Table 1); every jack of an axis has its axis' limits.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TravelLimits {
    /// x axis.
    pub x: AxisLimits,
    /// y axis (jacks y1, y2).
    pub y: AxisLimits,
    /// z axis (jacks z1, z2, z3).
    pub z: AxisLimits,
}

impl TravelLimits {
    /// Limits of a jack: those of its axis.
    pub fn for_jack(&self, jack: Jack) -> AxisLimits {
        match jack {
            Jack::X => self.x,
            Jack::Y1 | Jack::Y2 => self.y,
            Jack::Z1 | Jack::Z2 | Jack::Z3 => self.z,
        }
    }
}

/// Where the six jacks act on the subreflector (small-angle rigid-body model, see
/// [`crate::kinematics`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Geometry {
    /// Radius of the circle of the three z jacks \[m]: half the 2.04 m torus diameter (Table 1).
    /// The z jacks sit at azimuths 90°, 210° and 330° (120° apart, z1 on the +y axis).
    pub torus_radius_m: Metres,
    /// Half the distance between the two y jacks, which act along y at x = ±this \[m].
    /// *Illustrative* (the article gives no figure): the torus radius.
    pub y_jack_half_baseline_m: Metres,
    /// Pin-to-pin length of the x, y and z struts at zero travel \[m], for the lean
    /// correction of [`crate::kinematics`]: a strut moved across its axis leans and must be
    /// longer by about `d⊥²/2L`. Zero: struts taken as infinitely long, the article's plain
    /// small-angle map (the default: the article gives no lengths; the HIL downloads the
    /// plant's).
    pub strut_lengths_m: [Metres; 3],
}

/// Proportional position loop, per jack.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LoopSettings {
    /// Proportional gain [1/s] (§V.C: 10).
    pub kp_per_s: PerSecond,
    /// Speed demand limit [m/s] (Table 1: 0.00127).
    pub speed_limit_m_per_s: MetresPerSecond,
    /// Limit on the change of the speed demand [m/s²] (Table 1: 0.025); per scan the demand
    /// changes by at most this times the scan period.
    pub accel_limit_m_per_s2: MetresPerSecondSquared,
    /// Scan period \[µs] (§V.C: 0.02 s).
    pub scan_period_us: u32,
}

impl LoopSettings {
    /// The scan period; `None` unless it is below a second (validation asks 1-100 ms).
    pub fn scan_period(&self) -> Option<ScanPeriod> {
        ScanPeriod::from_us(self.scan_period_us)
    }
}

/// Velocity feed-forward from the offset table (issue 14): the table's slope at the current
/// elevation times the elevation rate of the ASC samples, added to each y and z jack's P
/// demand, inside the speed and acceleration limits ([`crate::position_loop`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FeedForwardSettings {
    /// Gain on the table's rate, 0 to 1.5 (0: the article's pure P loop; 1, the default:
    /// the target's own speed, so the P loop only corrects, and does not lag by `v/Kp`).
    pub gain: Ratio,
    /// While the feed-forward asks more than this \[m/s], a moving jack keeps moving inside
    /// its deadband: its target is moving, so stopping would only start it again a little
    /// later. Default 0.1 µm/s (≈ 2 DAC counts, 0.26 motor r/min): the sidereal-rate tracking
    /// of a table slope of 20 µm/deg and up.
    pub tracking_speed_m_per_s: MetresPerSecond,
    /// The tracking decision judges the feed-forward low-passed by `2^-shift` per scan
    /// (0..=10; default 6: ~1.3 s), and with hysteresis (it starts tracking above the tracking
    /// speed and stops below half of it). The feed-forward is a 1 s secant of Q8.24 offsets,
    /// so it moves in steps of 0.06 µm/s: unfiltered, a target creeping near the tracking
    /// speed would flip the decision scan by scan.
    pub tracking_filter_shift: u8,
}

/// Hysteresis deadband on the position error of each jack: a stopped jack starts when its
/// filtered `|error|` has exceeded `start_m` for `start_scans` scans in a row; a moving jack
/// stops when the filtered `|error| < stop_m` ([`crate::deadband`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct DeadbandSettings {
    /// Start threshold \[m].
    pub start_m: Metres,
    /// Stop threshold \[m] (≤ `start_m`; at least three filtered noise σ above zero, and that
    /// far below `start_m`, see `noise_sigma_m`).
    pub stop_m: Metres,
    /// The error the deadband judges is low-passed: `e_f += (e − e_f)/2^filter_shift`, a
    /// first-order filter of time constant ≈ `2^filter_shift` scans (0: unfiltered; 0..=8).
    /// It divides the noise σ by `√(2^(k+1) − 1)` (k = 2: by 2.65), for 60 ms of lag at 50 Hz.
    pub filter_shift: u8,
    /// Scans the filtered error must stay beyond `start_m` before the jack starts (1..=50):
    /// a single noisy reading never starts a motor.
    pub start_scans: u8,
    /// The transducer's noise σ \[m] as commissioning measured it (a machine value; 0:
    /// unknown, not checked). Validation asks `stop_m ≥ 3σ_f` and `start_m − stop_m ≥ 3σ_f`,
    /// σ_f the filtered σ: a stop inside the noise would never be reached, a narrow
    /// hysteresis would chatter.
    pub noise_sigma_m: Metres,
}

impl DeadbandSettings {
    /// The article taken literally (§II): drive only while the error exceeds 0.00127 m; no
    /// hysteresis (start = stop = 1.27 mm), no filter, no persistence. It leaves up to
    /// 1.27 mm of error standing, 25 times the 0.05 mm accuracy of Table 1, and never moves the
    /// 0.0000254 m steps of §V.C.
    pub const ARTICLE: Self = Self {
        start_m: ARTICLE_DEADBAND_M,
        stop_m: ARTICLE_DEADBAND_M,
        filter_shift: 0,
        start_scans: 1,
        noise_sigma_m: Metres::ZERO,
    };
    /// The product default: start above 8 µm, stop inside 3 µm. A jack held in the deadband
    /// drifts from its target by up to the start threshold before it restarts, so the start
    /// bounds the servo error: 8 µm keeps it inside 10 µm (issue 14's target) across the
    /// realistic plant's spread (1,000-run campaign) and at sidereal rate, where the x jack's
    /// target creeps with the struts' lean (before, 20 µm left up to 20 µm). It is below the
    /// 25.4 µm smallest step of §V.C, so that step moves. The 5 µm between the two is 50
    /// transducer LSBs. The error is filtered over ~4 scans and must persist 3 scans (60 ms,
    /// 0.6 % of the 10 s a 25.4 µm step may take): together they allow a noise σ up to 2.6 µm
    /// at this stop threshold (the realistic transducers: 1.5 µm; a noisier one needs a longer
    /// filter, `filter_shift`).
    pub const DEFAULT: Self = Self {
        start_m: const { Metres::lit("0.000008") },
        stop_m: const { Metres::lit("0.000003") },
        filter_shift: 2,
        start_scans: 3,
        noise_sigma_m: Metres::ZERO,
    };

    /// True when the thresholds stand clear of the noise: `stop ≥ 3σ_f` and
    /// `start − stop ≥ 3σ_f`, with `σ_f² = σ²/(2^(k+1) − 1)` the variance of the filtered
    /// error (first-order filter of gain `2^-k` on white noise). Compared squared, in i128 on
    /// the Q8.24 bits: no root, no overflow.
    pub fn clear_of_noise(&self) -> bool {
        let sigma = i128::from(self.noise_sigma_m.to_bits());
        let gain = (1i128 << (u32::from(self.filter_shift.min(8)) + 1)) - 1;
        let clear = |margin: Metres| {
            let m = i128::from(margin.to_bits());
            margin >= Metres::ZERO && m * m * gain >= 9 * sigma * sigma
        };
        clear(self.stop_m) && clear(self.start_m - self.stop_m)
    }
}

/// The holding brakes of the six jacks (spring-applied, electrically released,
/// [`crate::brake`]). The rotation pair's brakes are released while its drives are enabled:
/// the anti-backlash preload holds the ring.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BrakeSettings {
    /// From energising a brake's coil to driving its motor \[µs] (0..=1 s): the brake's
    /// release (armature pull-in) time plus a margin. *Illustrative* default 100 ms, twice a
    /// catalogue 50 ms for a brake of the motor's 4.5 N m.
    pub release_delay_us: u32,
    /// A jack at rest this long after a move has its brake set \[µs] (0..=60 s). A target that
    /// moves again sooner finds the brake still released. *Illustrative* default 0.5 s: longer
    /// than the position loop's 0.1 s time constant, short against the minutes between
    /// moves of a held jack.
    pub settle_us: u32,
}

/// The DAC scaling chain of the jack drives (see the module docs). Integer factors, so the
/// derived gain is exact.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct DacScaling {
    /// Gearbox ratio `Ng` (Table 3: 16).
    pub gear_ratio: u32,
    /// Jackscrew ratio `Nj` [rev/m] (Table 3: 2667).
    pub jackscrew_rev_per_m: u32,
    /// Resolver scale: this motor speed [r/min] ... (§IV.E: 3600)
    pub resolver_rpm: u32,
    /// ... gives this feedback voltage \[mV] (§IV.E: 8000).
    pub resolver_mv: u32,
    /// DAC full scale \[mV] at word ±32768 (±10 V).
    pub dac_full_scale_mv: u32,
}

impl DacScaling {
    /// DAC counts per deg/s of a rotation drive with `gear_ratio` motor rad per ring rad
    /// (`I16F16`, rounded down): `N·60·resolver_mV·32768 / (360·resolver_rpm·dac_mV)`.
    /// `None` when a factor is zero or it does not fit.
    pub fn counts_per_deg_per_s(&self, gear_ratio: u32) -> Option<CountsPerDegreePerSecond> {
        // In u64 when the numerator fits it (the defaults: 4.1e18), as two quotients on the
        // 32-bit divider (`⌊⌊n/a⌋/b⌋ = ⌊n/(a·b)⌋`; the function measured ~325 target
        // instructions, where a 128-bit division cost ~3,000); the u128 form otherwise. All
        // give the same quotient.
        let num = u64::from(gear_ratio)
            .checked_mul(60)
            .and_then(|n| n.checked_mul(u64::from(self.resolver_mv)))
            .and_then(|n| n.checked_mul(32768 << 16));
        let bits = match (num, self.resolver_rpm.checked_mul(360)) {
            (Some(num), Some(rpm_360)) => {
                let (per_rpm, _) = div_rem_u64_u32(num, rpm_360)?;
                let (q, _) = div_rem_u64_u32(per_rpm, self.dac_full_scale_mv)?;
                u128::from(q)
            }
            _ => self.counts_per_deg_per_s_wide(gear_ratio)?,
        };
        i32::try_from(bits)
            .ok()
            .filter(|&b| b > 0)
            .map(CountsPerDegreePerSecond::from_bits)
    }

    /// The quotient of [`Self::counts_per_deg_per_s`] in u128 (`None`: a zero factor).
    fn counts_per_deg_per_s_wide(&self, gear_ratio: u32) -> Option<u128> {
        let num = u128::from(gear_ratio)
            .checked_mul(60)?
            .checked_mul(u128::from(self.resolver_mv))?
            .checked_mul(32768)?
            .checked_mul(1 << 16)?;
        let den = u128::from(self.resolver_rpm)
            .checked_mul(360)?
            .checked_mul(u128::from(self.dac_full_scale_mv))?;
        num.checked_div(den)
    }

    /// DAC counts per m/s of jack speed demand (rounded to the nearest count per m/s):
    /// `Ng·Nj·60·resolver_mV·32768 / (resolver_rpm·dac_mV)`. `None` when a factor is zero or the
    /// result overflows.
    pub fn counts_per_m_per_s(&self) -> Option<CountsPerMetrePerSecond> {
        let num = u64::from(self.gear_ratio)
            .checked_mul(u64::from(self.jackscrew_rev_per_m))?
            .checked_mul(60)?
            .checked_mul(u64::from(self.resolver_mv))?
            .checked_mul(32768)?;
        let den = u64::from(self.resolver_rpm).checked_mul(u64::from(self.dac_full_scale_mv))?;
        if den == 0 {
            return None;
        }
        let num = num.checked_add(den / 2)?;
        // ⌊⌊n/a⌋/b⌋ = ⌊n/(a·b)⌋: two quotients on the 32-bit divider, exact for any divisor
        // (a `u64 / u64` would link compiler-builtins' 64-bit division, ~900 B of flash).
        let (by_rpm, _) = div_rem_u64_u32(num, self.resolver_rpm)?;
        let (q, _) = div_rem_u64_u32(by_rpm, self.dac_full_scale_mv)?;
        u32::try_from(q)
            .ok()
            .filter(|&q| q > 0)
            .map(CountsPerMetrePerSecond::new)
    }
}

/// Tolerances of the jack interlocks.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Tolerances {
    /// Largest allowed skew between the jacks of one axis beyond the commanded skew \[m]
    /// (y1 − y2; max − min of z1..z3). *Illustrative*: 1 mm, 20× the accuracy, far inside what
    /// the universal joints would have to absorb.
    pub skew_m: Metres,
    /// Largest measured skew of an axis (|y1 − y2|; max − min of z1..z3) \[m] whatever was
    /// commanded: the subreflector racked this far is not driven as an axis. In standby and
    /// auto it trips `SKEW_Y`/`SKEW_Z`; a request into those modes is refused while it stands,
    /// and in manual a jog may only reduce it. *Illustrative*: 2 mm, twice `skew_m`, the most
    /// a jogged skew (≤ `skew_m`) plus an error spread just inside `skew_m` can reach; a jack
    /// that ran on with its coupling broken (7 mm on the realistic plant) is beyond it.
    pub skew_abs_m: Metres,
    /// A transducer reading further than this outside the soft travel limits is out of range
    /// (a broken or shorted transducer) \[m]. *Illustrative*: 20 mm, beyond the final limits.
    pub transducer_margin_m: Metres,
    /// A jack counts as driven when its speed demand is at least this [m/s]. *Illustrative*:
    /// 0.1 mm/s, 2 µm = 20 transducer LSBs per scan.
    pub driven_speed_m_per_s: MetresPerSecond,
    /// A reading that does not change for this many consecutive driven scans is a stuck
    /// transducer (0.5 s at 20 ms).
    pub stuck_scans: u16,
    /// Following-error window \[scans]: over this many consecutive driven scans the measured
    /// travel must reach `following_min_progress` of the commanded travel (0.5 s at 20 ms).
    pub following_window_scans: u16,
    /// Least fraction of the commanded travel a driven jack must make over one window.
    /// *Illustrative*: 0.25 (the measured rate loop of §V.B has −7 dB gain: 0.45).
    pub following_min_progress: Ratio,
    /// Resolver cross-check window \[scans] (1..=3000): while a jack's drive is enabled, its
    /// transducer's travel over this many scans must match the travel its motor's resolver
    /// speed integrates to (`RESOLVER_MISMATCH`). *Illustrative*: 250 (5 s at 20 ms): long
    /// enough to see a creep of 20 µm/s, the window restarts when it ends.
    pub resolver_window_scans: u16,
    /// Absolute part of the resolver cross-check's tolerance \[m] (0 < it ≤ 10 mm).
    /// *Illustrative*: 0.1 mm: 60 σ of the realistic plant's 1.5 µm transducer noise, room for
    /// a screw's compression under a changing load (~5 µm per kN at ~200 N/µm), and 4 scans of
    /// a coupling broken at full speed (25.4 µm a scan).
    pub resolver_mismatch_m: Metres,
    /// Relative part of the resolver cross-check's tolerance, a fraction of the resolver's
    /// travel over the window (0 < it ≤ 1). *Illustrative*: 0.05, 2.5 times a drive's
    /// speed-monitor scale tolerance of ±2 % (an assumption: the article gives none) plus the
    /// transducer's ±0.05 %; a transducer reading 5 % short or long is beyond it.
    pub resolver_mismatch_ratio: Ratio,
}

/// Time limits.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Timeouts {
    /// No valid SRC command for this long \[µs] raises `SRC_TIMEOUT` and holds position
    /// (five missed 50 Hz commands: 100 ms).
    pub src_command_us: u32,
    /// A gap between two scans longer than this \[µs] trips `WATCHDOG` (three periods: 60 ms).
    pub watchdog_us: u32,
    /// This many consecutive overrunning scans trip the latched `SCAN_OVERRUN` fault.
    pub overrun_trip_scans: u8,
}

/// The rotation axis and its dual-drive anti-backlash pair.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RotationSettings {
    /// The three feed-cone positions \[deg]. *Illustrative*: −120°, 0°, +120°.
    pub feeds_deg: [Degrees; 3],
    /// Lowest allowed angle \[deg]. *Illustrative*: −185° (cable wrap of just over a turn).
    pub min_deg: Degrees,
    /// Highest allowed angle \[deg]. *Illustrative*: +185°.
    pub max_deg: Degrees,
    /// Speed limit [deg/s] (Table 1: 4).
    pub speed_limit_deg_per_s: DegreesPerSecond,
    /// Acceleration of the trapezoidal profile [deg/s²] (Table 1: 1).
    pub accel_deg_per_s2: DegreesPerSecondSquared,
    /// In position when the error is within this \[deg] (Table 1 accuracy: 0.0022).
    pub in_position_deg: Degrees,
    /// Position-loop gain around the profile [1/s]. *Illustrative*: 5.
    pub kp_per_s: PerSecond,
    /// Motor radians per ring radian of each rotation drive (gearbox × pinion/ring).
    /// *Illustrative* (the article gives no figure): 4000 (16:1 × 250:1), the value of the
    /// plant's `assembly.toml`. With the resolver scale of [`DacScaling`] the DAC chain is
    /// `N·60·resolver_mV·32768 / (360·resolver_rpm·dac_mV)` = 4854.5 counts per deg/s
    /// (1.48 V per deg/s): 4 deg/s is 5.93 V, inside ±10 V.
    pub gear_ratio: u32,
    /// Anti-backlash preload: drive A is biased by +this, drive B by −this [DAC counts].
    /// Default 284 counts (86.7 mV), sized from the plant (derivation in
    /// [`crate::rotation`], "How much preload"): both pinions stay on opposite flanks while
    /// each drive's bias torque exceeds half the ring's largest load,
    /// `N·(Kt·ΔI − T_f) > L/2`. `L` = 1500 N m disturbance + 300 N m Coulomb + 140 N m viscous
    /// at 4 deg/s + 880 N m of inertia (Table 1: 50,400 kg m² at 1 deg/s²) = 2819 N m; with a
    /// margin of 1.5, N = 4000, `T_f` = 0.1 N m and Kt = 0.85 N m/A (Table 2): ΔI = 0.740 A;
    /// a stalled rate loop gives `Ka·g/Ra` = 0.45 · 47.12 / 2.48 = 8.55 A per volt (Tables 2
    /// and 4, the resolver's 3600 r/min per 8 V): 86.5 mV = 283.4 → 284 counts
    /// (10 V / 32768 a count). Was 1638 (0.5 V, 4.27 A a drive, 78 % of the continuous rating).
    pub preload_counts: i16,
    /// Full preload at and below this profile speed [deg/s]. Default 4 = the speed limit, so
    /// the preload is kept through every slew (the profile never runs faster): the fastest
    /// command, 5 deg/s (24,272 counts), plus 284 counts leaves 8,211 counts to ±10 V.
    pub preload_full_below_deg_per_s: DegreesPerSecond,
    /// No preload above this profile speed [deg/s] (linear, continuous fade in between).
    /// Default 5, above anything the default profile reaches (the fade is there for a
    /// set-up that wants it).
    pub preload_zero_above_deg_per_s: DegreesPerSecond,
    /// Largest allowed |profile − measured| \[deg]. *Illustrative*: 2°.
    pub following_tolerance_deg: Degrees,
    /// An encoder reading further than this outside the axis limits is out of range \[deg].
    pub transducer_margin_deg: Degrees,
    /// Angle at which the home switch is actuated \[deg].
    pub home_deg: Degrees,
    /// With the home switch actuated the encoder must read within this of `home_deg` \[deg];
    /// zero disables the check.
    pub home_window_deg: Degrees,
}

/// Everything the controller needs to know that does not change while it runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Settings {
    /// Jack geometry.
    pub geometry: Geometry,
    /// Soft travel limits (Table 1).
    pub travel: TravelLimits,
    /// Position loop.
    pub position_loop: LoopSettings,
    /// Deadband (hysteresis pair).
    pub deadband: DeadbandSettings,
    /// DAC scaling of the jack drives.
    pub dac: DacScaling,
    /// Interlock tolerances.
    pub tolerances: Tolerances,
    /// Timeouts.
    pub timeouts: Timeouts,
    /// Rotation axis.
    pub rotation: RotationSettings,
    /// Bounds of the elevation tracker: extrapolation rate and horizon, staleness
    /// ([`crate::elevation`]; default [`ElevationConfig::DEFAULT`]: stale after 250 ms).
    pub elevation: ElevationConfig,
    /// Velocity feed-forward from the offset table.
    pub feed_forward: FeedForwardSettings,
    /// The jacks' holding brakes.
    pub brakes: BrakeSettings,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            geometry: Geometry {
                torus_radius_m: TORUS_RADIUS_M,
                y_jack_half_baseline_m: TORUS_RADIUS_M,
                strut_lengths_m: [Metres::ZERO; 3],
            },
            travel: TravelLimits {
                x: AxisLimits::new(X_TRAVEL_M),
                y: AxisLimits::new(Y_TRAVEL_M),
                z: AxisLimits::new(Z_TRAVEL_M),
            },
            position_loop: LoopSettings {
                kp_per_s: KP_PER_S,
                speed_limit_m_per_s: SPEED_LIMIT_M_PER_S,
                accel_limit_m_per_s2: ACCEL_LIMIT_M_PER_S2,
                scan_period_us: 20_000,
            },
            deadband: DeadbandSettings::DEFAULT,
            dac: DacScaling {
                gear_ratio: 16,
                jackscrew_rev_per_m: 2667,
                resolver_rpm: 3600,
                resolver_mv: 8000,
                dac_full_scale_mv: 10_000,
            },
            tolerances: Tolerances {
                skew_m: const { Metres::lit("0.001") },
                skew_abs_m: const { Metres::lit("0.002") },
                transducer_margin_m: const { Metres::lit("0.02") },
                driven_speed_m_per_s: const { MetresPerSecond::lit("0.0001") },
                stuck_scans: 25,
                following_window_scans: 25,
                following_min_progress: const { Ratio::lit("0.25") },
                resolver_window_scans: 250,
                resolver_mismatch_m: const { Metres::lit("0.0001") },
                resolver_mismatch_ratio: const { Ratio::lit("0.05") },
            },
            timeouts: Timeouts {
                src_command_us: 100_000,
                watchdog_us: 60_000,
                overrun_trip_scans: 3,
            },
            rotation: RotationSettings {
                feeds_deg: [
                    const { Degrees::lit("-120") },
                    Degrees::ZERO,
                    const { Degrees::lit("120") },
                ],
                min_deg: const { Degrees::lit("-185") },
                max_deg: const { Degrees::lit("185") },
                speed_limit_deg_per_s: ROTATION_SPEED_LIMIT_DEG_PER_S,
                accel_deg_per_s2: ROTATION_ACCEL_DEG_PER_S2,
                in_position_deg: ROTATION_ACCURACY_DEG,
                kp_per_s: const { PerSecond::lit("5") },
                gear_ratio: 4000,
                preload_counts: ROTATION_PRELOAD_COUNTS,
                preload_full_below_deg_per_s: ROTATION_SPEED_LIMIT_DEG_PER_S,
                preload_zero_above_deg_per_s: const { DegreesPerSecond::lit("5") },
                following_tolerance_deg: const { Degrees::lit("2") },
                transducer_margin_deg: const { Degrees::lit("5") },
                home_deg: Degrees::ZERO,
                home_window_deg: const { Degrees::lit("1") },
            },
            elevation: ElevationConfig::DEFAULT,
            feed_forward: FeedForwardSettings {
                gain: Ratio::ONE,
                tracking_speed_m_per_s: const { MetresPerSecond::lit("0.0000001") },
                tracking_filter_shift: 6,
            },
            brakes: BrakeSettings {
                release_delay_us: 100_000,
                settle_us: 500_000,
            },
        }
    }
}

/// Why a [`Settings`] value was refused: one code per field (the discriminant is stable and is
/// what a status or log reports).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[repr(u8)]
pub enum SettingsError {
    /// `geometry.torus_radius_m` not in (0.1 m, 10 m].
    TorusRadius = 1,
    /// `geometry.y_jack_half_baseline_m` not in (0.1 m, 10 m].
    YJackBaseline = 2,
    /// `travel.x` empty, inverted or not containing 0.
    TravelX = 3,
    /// `travel.y` empty, inverted or not containing 0.
    TravelY = 4,
    /// `travel.z` empty, inverted or not containing 0.
    TravelZ = 5,
    /// `position_loop.kp_per_s` not in (0, 100] 1/s.
    Kp = 6,
    /// `position_loop.speed_limit_m_per_s` not in (0, 0.01] m/s.
    SpeedLimit = 7,
    /// `position_loop.accel_limit_m_per_s2` not in (0, 1] m/s².
    AccelLimit = 8,
    /// `position_loop.scan_period_us` not in [1 ms, 100 ms].
    ScanPeriod = 9,
    /// `deadband`: negative, stop above start, or start above 10 mm.
    Deadband = 10,
    /// `dac`: a zero factor, full speed does not fit ±32767 counts, or fewer than 2¹⁸ counts
    /// per m/s.
    DacScaling = 11,
    /// `tolerances.skew_m` not in (0, 50 mm], or not above twice the deadband start (jacks
    /// of one axis stopping at opposite edges of the deadband would trip it); or
    /// `tolerances.skew_abs_m` not in [`skew_m`, 50 mm].
    SkewTolerance = 12,
    /// `tolerances.transducer_margin_m` not in (0, 0.1 m].
    TransducerMargin = 13,
    /// `tolerances.driven_speed_m_per_s` not in (0, speed limit).
    DrivenSpeed = 14,
    /// `tolerances.stuck_scans` zero.
    StuckScans = 15,
    /// `tolerances.following_window_scans` zero, or `following_min_progress` not in (0, 1).
    Following = 16,
    /// `timeouts.src_command_us` shorter than two scans.
    SrcTimeout = 17,
    /// `timeouts.watchdog_us` shorter than 1.5 scans.
    WatchdogTimeout = 18,
    /// `timeouts.overrun_trip_scans` zero.
    OverrunTrip = 19,
    /// `rotation.min_deg`/`max_deg` inverted or wider than ±400°.
    RotationLimits = 20,
    /// A feed position outside the rotation limits.
    RotationFeed = 21,
    /// `rotation.speed_limit_deg_per_s` not in (0, 10] deg/s.
    RotationSpeed = 22,
    /// `rotation.accel_deg_per_s2` not in (0, 10] deg/s².
    RotationAccel = 23,
    /// `rotation.in_position_deg` not in (0, 1°].
    RotationInPosition = 24,
    /// `rotation.kp_per_s` not in (0, 20] 1/s.
    RotationKp = 25,
    /// `rotation.gear_ratio`: zero, or the speed limit does not fit the DAC.
    RotationDac = 26,
    /// `rotation.preload_*`: negative, fade thresholds inverted, or preload + full speed
    /// does not fit the DAC.
    RotationPreload = 27,
    /// `rotation.following_tolerance_deg` or `transducer_margin_deg` not positive.
    RotationTolerance = 28,
    /// `rotation.home_window_deg` negative, or `home_deg` outside the limits.
    RotationHome = 29,
    /// `elevation`: negative rate bound, horizon zero or beyond the stale time, stale time
    /// shorter than a scan, or rate baselines inverted.
    Elevation = 30,
    /// `geometry.strut_lengths_m`: a length neither 0 nor in (0.3 m, 20 m].
    StrutLength = 31,
    /// `feed_forward`: gain not in [0, 1.5], the tracking speed not in [0, speed limit), or
    /// the tracking filter shift above 10.
    FeedForward = 32,
    /// `brakes`: release delay above 1 s or settle time above 60 s.
    Brakes = 33,
    /// `tolerances.resolver_window_scans` not in 1..=3000, `resolver_mismatch_m` not in
    /// (0, 10 mm] or `resolver_mismatch_ratio` not in (0, 1].
    ResolverCheck = 34,
}

impl SettingsError {
    /// Every code, in order (for tests and the wire's code table).
    pub const ALL: [SettingsError; 34] = [
        Self::TorusRadius,
        Self::YJackBaseline,
        Self::TravelX,
        Self::TravelY,
        Self::TravelZ,
        Self::Kp,
        Self::SpeedLimit,
        Self::AccelLimit,
        Self::ScanPeriod,
        Self::Deadband,
        Self::DacScaling,
        Self::SkewTolerance,
        Self::TransducerMargin,
        Self::DrivenSpeed,
        Self::StuckScans,
        Self::Following,
        Self::SrcTimeout,
        Self::WatchdogTimeout,
        Self::OverrunTrip,
        Self::RotationLimits,
        Self::RotationFeed,
        Self::RotationSpeed,
        Self::RotationAccel,
        Self::RotationInPosition,
        Self::RotationKp,
        Self::RotationDac,
        Self::RotationPreload,
        Self::RotationTolerance,
        Self::RotationHome,
        Self::Elevation,
        Self::StrutLength,
        Self::FeedForward,
        Self::Brakes,
        Self::ResolverCheck,
    ];

    /// The code (1..=34).
    pub const fn code(self) -> u8 {
        self as u8
    }

    /// The error with code `code`; `None` for an unassigned one.
    pub fn from_code(code: u8) -> Option<Self> {
        Self::ALL.iter().copied().find(|e| e.code() == code)
    }
}

fn in_range<T: PartialOrd>(v: T, lo_exclusive: T, hi_inclusive: T) -> bool {
    v > lo_exclusive && v <= hi_inclusive
}

fn travel_ok(l: &AxisLimits) -> bool {
    l.min_m < Metres::ZERO && l.max_m > Metres::ZERO
}

impl Settings {
    /// The product default with the article's literal deadband ([`DeadbandSettings::ARTICLE`]).
    /// Jacks of one axis may then stop anywhere within ±1.27 mm of a common target, so the
    /// skew tolerance is widened to 3 mm (it must exceed twice the start threshold), and the
    /// absolute skew limit with it to 6 mm.
    pub fn article_deadband() -> Self {
        let mut s = Self {
            deadband: DeadbandSettings::ARTICLE,
            ..Self::default()
        };
        s.tolerances.skew_m = const { Metres::lit("0.003") };
        s.tolerances.skew_abs_m = const { Metres::lit("0.006") };
        s
    }

    /// Check every field; the first bad one is reported.
    pub fn validate(&self) -> Result<(), SettingsError> {
        self.validated_gains().map(|_| ())
    }

    /// [`Self::validate`], returning the DAC chain's gains it computed on the way: a
    /// controller derives its loop constants from them without computing them again.
    pub fn validated_gains(&self) -> Result<DacGains, SettingsError> {
        use SettingsError as E;
        let g = &self.geometry;
        let (lo_m, hi_m) = (const { Metres::lit("0.1") }, const { Metres::lit("10") });
        check(in_range(g.torus_radius_m, lo_m, hi_m), E::TorusRadius)?;
        check(
            in_range(g.y_jack_half_baseline_m, lo_m, hi_m),
            E::YJackBaseline,
        )?;
        let strut_ok = |l: Metres| {
            l == Metres::ZERO
                || in_range(l, const { Metres::lit("0.3") }, const { Metres::lit("20") })
        };
        check(
            g.strut_lengths_m.iter().all(|&l| strut_ok(l)),
            E::StrutLength,
        )?;
        check(travel_ok(&self.travel.x), E::TravelX)?;
        check(travel_ok(&self.travel.y), E::TravelY)?;
        check(travel_ok(&self.travel.z), E::TravelZ)?;

        let p = &self.position_loop;
        check(
            in_range(p.kp_per_s, PerSecond::ZERO, const { PerSecond::lit("100") }),
            E::Kp,
        )?;
        check(
            in_range(
                p.speed_limit_m_per_s,
                MetresPerSecond::ZERO,
                const { MetresPerSecond::lit("0.01") },
            ),
            E::SpeedLimit,
        )?;
        check(
            in_range(
                p.accel_limit_m_per_s2,
                MetresPerSecondSquared::ZERO,
                const { MetresPerSecondSquared::lit("1") },
            ),
            E::AccelLimit,
        )?;
        check((1_000..=100_000).contains(&p.scan_period_us), E::ScanPeriod)?;

        let d = &self.deadband;
        check(
            d.stop_m >= Metres::ZERO
                && d.stop_m <= d.start_m
                && d.start_m <= const { Metres::lit("0.01") }
                && d.filter_shift <= 8
                && (1..=50).contains(&d.start_scans)
                && d.noise_sigma_m >= Metres::ZERO
                && d.clear_of_noise(),
            E::Deadband,
        )?;

        // The speed limit is positive here: its count is the largest the loop can write. A
        // chain coarser than 2¹⁸ counts per m/s (3.8 µm/s a count, 333 counts at Table 1's
        // speed) is refused: it cannot command 1 % of full speed, and the resolver reading's
        // fixed-point form (`ResolverScale`) needs it.
        let gain = self.dac.counts_per_m_per_s();
        let full_counts = gain.map(|g| g.counts(p.speed_limit_m_per_s));
        let resolver = gain.and_then(ResolverScale::new);
        let (Some(jack), Some(resolver), Some(c)) = (gain, resolver, full_counts) else {
            return Err(E::DacScaling);
        };
        check(c <= 32_767, E::DacScaling)?;

        let t = &self.tolerances;
        check(
            in_range(t.skew_m, Metres::ZERO, const { Metres::lit("0.05") })
                && t.skew_m > d.start_m * 2
                && t.skew_abs_m >= t.skew_m
                && t.skew_abs_m <= const { Metres::lit("0.05") },
            E::SkewTolerance,
        )?;
        check(
            in_range(
                t.transducer_margin_m,
                Metres::ZERO,
                const { Metres::lit("0.1") },
            ),
            E::TransducerMargin,
        )?;
        check(
            t.driven_speed_m_per_s > MetresPerSecond::ZERO
                && t.driven_speed_m_per_s < p.speed_limit_m_per_s,
            E::DrivenSpeed,
        )?;
        check(t.stuck_scans > 0, E::StuckScans)?;
        check(
            t.following_window_scans > 0
                && t.following_min_progress > Ratio::ZERO
                && t.following_min_progress < Ratio::ONE,
            E::Following,
        )?;
        check(
            (1..=3000).contains(&t.resolver_window_scans)
                && t.resolver_mismatch_m > Metres::ZERO
                && t.resolver_mismatch_m <= const { Metres::lit("0.01") }
                && t.resolver_mismatch_ratio > Ratio::ZERO
                && t.resolver_mismatch_ratio <= Ratio::ONE,
            E::ResolverCheck,
        )?;

        let o = &self.timeouts;
        check(
            o.src_command_us >= p.scan_period_us.saturating_mul(2),
            E::SrcTimeout,
        )?;
        check(
            o.watchdog_us >= p.scan_period_us.saturating_add(p.scan_period_us / 2),
            E::WatchdogTimeout,
        )?;
        check(o.overrun_trip_scans > 0, E::OverrunTrip)?;

        let r = &self.rotation;
        let lim = const { Degrees::lit("400") };
        check(
            r.min_deg < r.max_deg && r.min_deg >= -lim && r.max_deg <= lim,
            E::RotationLimits,
        )?;
        check(
            r.feeds_deg
                .iter()
                .all(|f| *f >= r.min_deg && *f <= r.max_deg),
            E::RotationFeed,
        )?;
        check(
            in_range(
                r.speed_limit_deg_per_s,
                DegreesPerSecond::ZERO,
                const { DegreesPerSecond::lit("10") },
            ),
            E::RotationSpeed,
        )?;
        check(
            in_range(
                r.accel_deg_per_s2,
                DegreesPerSecondSquared::ZERO,
                const { DegreesPerSecondSquared::lit("10") },
            ),
            E::RotationAccel,
        )?;
        check(
            in_range(
                r.in_position_deg,
                Degrees::ZERO,
                const { Degrees::lit("1") },
            ),
            E::RotationInPosition,
        )?;
        check(
            in_range(r.kp_per_s, PerSecond::ZERO, const { PerSecond::lit("20") }),
            E::RotationKp,
        )?;
        let rotation = self.dac.counts_per_deg_per_s(r.gear_ratio);
        let full_rot = rotation.and_then(|g| g.checked_counts_floor(r.speed_limit_deg_per_s));
        check(matches!(full_rot, Some(c) if c <= 32_767), E::RotationDac)?;
        let Some(rotation) = rotation else {
            return Err(E::RotationDac);
        };
        check(
            r.preload_counts >= 0
                && r.preload_full_below_deg_per_s >= DegreesPerSecond::ZERO
                && r.preload_zero_above_deg_per_s > r.preload_full_below_deg_per_s
                && matches!(full_rot, Some(c) if c.saturating_add(i32::from(r.preload_counts)) <= 32_767),
            E::RotationPreload,
        )?;
        check(
            r.following_tolerance_deg > Degrees::ZERO && r.transducer_margin_deg > Degrees::ZERO,
            E::RotationTolerance,
        )?;
        check(
            r.home_window_deg >= Degrees::ZERO
                && r.home_deg >= r.min_deg
                && r.home_deg <= r.max_deg,
            E::RotationHome,
        )?;
        let e = &self.elevation;
        check(
            e.max_rate_udeg_per_s >= 0
                && e.horizon_us > 0
                && e.horizon_us <= e.stale_after_us
                && e.stale_after_us >= p.scan_period_us
                && e.rate_baseline_min_us <= e.rate_baseline_max_us,
            E::Elevation,
        )?;
        let f = &self.feed_forward;
        check(
            f.gain >= Ratio::ZERO
                && f.gain <= const { Ratio::lit("1.5") }
                && f.tracking_speed_m_per_s >= MetresPerSecond::ZERO
                && f.tracking_speed_m_per_s < p.speed_limit_m_per_s
                && f.tracking_filter_shift <= 10,
            E::FeedForward,
        )?;
        let b = &self.brakes;
        check(
            b.release_delay_us <= 1_000_000 && b.settle_us <= 60_000_000,
            E::Brakes,
        )?;
        Ok(DacGains {
            jack,
            resolver,
            rotation,
        })
    }
}

/// The gains of the DAC chain ([`DacScaling`]) for a validated set: what validation computes
/// to check that full speed fits a DAC word, kept for the loops (each is a 64-bit quotient on
/// the target, and a settings commit would otherwise compute them twice).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct DacGains {
    /// DAC counts per m/s of a jack drive.
    pub jack: CountsPerMetrePerSecond,
    /// The jack drive's resolver speed word read back through that gain.
    pub resolver: ResolverScale,
    /// DAC counts per deg/s of a rotation drive.
    pub rotation: CountsPerDegreePerSecond,
}

fn check(ok: bool, err: SettingsError) -> Result<(), SettingsError> {
    if ok {
        Ok(())
    } else {
        Err(err)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn test_default_settings_are_valid() {
        assert_eq!(Settings::default().validate(), Ok(()));
        assert_eq!(Settings::article_deadband().validate(), Ok(()));
    }

    #[test]
    fn test_dac_chain_matches_resolver_convention() {
        let gain = Settings::default().dac.counts_per_m_per_s().unwrap();
        let c = gain.get();
        // v·Ng·Nj [rad/s] / (3600 r/min per 8 V) · 32768/10, in f64.
        let ng = 16.0;
        let nj = 2.0 * core::f64::consts::PI * 2667.0;
        let rad_per_s_per_v = 3600.0 * 2.0 * core::f64::consts::PI / 60.0 / 8.0;
        let reference = ng * nj / rad_per_s_per_v * 32768.0 / 10.0;
        assert!(
            (f64::from(c) - reference).abs() <= 0.5,
            "{c} vs {reference}"
        );
        assert_eq!(c, 18_643_681);
        // Full speed ≈ 7.23 V.
        let full = gain.counts(SPEED_LIMIT_M_PER_S);
        let volts = full as f64 * 10.0 / 32768.0;
        assert!((volts - 7.226).abs() < 0.01, "{volts}");
        // Rotation: 4000 motor rad per ring rad, resolver 47.124 rad/s per V.
        let g = Settings::default()
            .dac
            .counts_per_deg_per_s(4000)
            .unwrap()
            .to_f64();
        let reference = 4000.0 * core::f64::consts::PI / 180.0 / rad_per_s_per_v * 3276.8;
        assert!((g - reference).abs() < 1e-4, "{g} vs {reference}");
        assert!((4.0 * g * 10.0 / 32768.0 - 5.926).abs() < 0.001);
    }

    /// The u64 path of `counts_per_deg_per_s` gives the u128 quotient, across the factors'
    /// range (defaults, the u64 boundary, zeros, the largest).
    #[test]
    fn test_rotation_gain_u64_path_matches_u128() {
        extern crate std;
        let d = Settings::default().dac;
        let mut cases = std::vec![(d, 4000u32), (d, 1), (d, 0), (d, u32::MAX)];
        for g in [
            1u32,
            7,
            4000,
            65_536,
            1 << 20,
            71_582_788,
            71_582_789,
            u32::MAX,
        ] {
            for mv in [0u32, 1, 8000, 1 << 16, u32::MAX] {
                for rpm in [0u32, 1, 3600, u32::MAX] {
                    let dac = DacScaling {
                        resolver_mv: mv,
                        resolver_rpm: rpm,
                        ..d
                    };
                    cases.push((dac, g));
                }
            }
        }
        for (dac, g) in cases {
            let wide = dac.counts_per_deg_per_s_wide(g).and_then(|b| {
                i32::try_from(b)
                    .ok()
                    .filter(|&b| b > 0)
                    .map(CountsPerDegreePerSecond::from_bits)
            });
            assert_eq!(dac.counts_per_deg_per_s(g), wide, "{dac:?} gear {g}");
        }
        assert!(d.counts_per_deg_per_s(4000).is_some());
    }

    /// The jack's DAC gain is the exact rounded quotient in `u128`, for divisors of both
    /// words (`resolver_rpm · dac_mV` beyond 2³², where the two-step quotient is taken).
    #[test]
    fn test_counts_per_m_per_s_is_exact_for_any_factors() {
        let d = Settings::default().dac;
        let vals = [
            0u32,
            1,
            2,
            3600,
            8000,
            65_535,
            65_536,
            1 << 20,
            71_582_789,
            u32::MAX,
        ];
        for rpm in vals {
            for dmv in vals {
                for mv in [1u32, 8000, u32::MAX] {
                    let dac = DacScaling {
                        resolver_rpm: rpm,
                        dac_full_scale_mv: dmv,
                        resolver_mv: mv,
                        ..d
                    };
                    let num = u128::from(dac.gear_ratio)
                        * u128::from(dac.jackscrew_rev_per_m)
                        * 60
                        * u128::from(mv)
                        * 32768;
                    let den = u128::from(rpm) * u128::from(dmv);
                    let want = (den != 0 && num + den / 2 <= u128::from(u64::MAX))
                        .then(|| (num + den / 2) / den)
                        .and_then(|q| u32::try_from(q).ok())
                        .filter(|&q| q > 0)
                        .map(CountsPerMetrePerSecond::new);
                    assert_eq!(dac.counts_per_m_per_s(), want, "{dac:?}");
                }
            }
        }
    }

    #[test]
    fn test_each_bad_field_has_its_code() {
        let mut s = Settings::default();
        s.geometry.torus_radius_m = Metres::ZERO;
        assert_eq!(s.validate(), Err(SettingsError::TorusRadius));

        let mut s = Settings::default();
        s.travel.y.min_m = Metres::lit("0.2");
        assert_eq!(s.validate(), Err(SettingsError::TravelY));

        let mut s = Settings::default();
        s.position_loop.kp_per_s = PerSecond::ZERO;
        assert_eq!(s.validate(), Err(SettingsError::Kp));

        let mut s = Settings::default();
        s.position_loop.speed_limit_m_per_s = MetresPerSecond::lit("0.0017");
        assert_eq!(
            s.validate(),
            Ok(()),
            "1.7 mm/s still fits the DAC (full scale 1.758 mm/s)"
        );
        s.position_loop.speed_limit_m_per_s = MetresPerSecond::lit("0.0018");
        assert_eq!(s.validate(), Err(SettingsError::DacScaling));

        let mut s = Settings::default();
        s.deadband.stop_m = Metres::lit("0.001");
        assert_eq!(s.validate(), Err(SettingsError::Deadband));

        let s = Settings {
            deadband: DeadbandSettings::ARTICLE,
            ..Settings::default()
        };
        assert_eq!(s.validate(), Err(SettingsError::SkewTolerance));

        // the absolute skew limit: at least the relative tolerance, at most 50 mm
        let mut s = Settings::default();
        s.tolerances.skew_abs_m = s.tolerances.skew_m;
        assert_eq!(s.validate(), Ok(()));
        s.tolerances.skew_abs_m = s.tolerances.skew_m - Metres::from_bits(1);
        assert_eq!(s.validate(), Err(SettingsError::SkewTolerance));
        s.tolerances.skew_abs_m = Metres::lit("0.05");
        assert_eq!(s.validate(), Ok(()));
        s.tolerances.skew_abs_m = Metres::lit("0.05") + Metres::from_bits(1);
        assert_eq!(s.validate(), Err(SettingsError::SkewTolerance));

        // a DAC chain coarser than 2¹⁸ counts per m/s (Nj 37: 258 650; 38: 265 640)
        let mut s = Settings::default();
        s.dac.jackscrew_rev_per_m = 38;
        assert_eq!(s.validate(), Ok(()));
        s.dac.jackscrew_rev_per_m = 37;
        assert_eq!(s.validate(), Err(SettingsError::DacScaling));

        // the resolver cross-check: each bound, inside and just outside
        let ok = Settings::default();
        type Edit = fn(&mut Tolerances);
        let cases: [(Edit, bool); 8] = [
            (|t| t.resolver_window_scans = 1, true),
            (|t| t.resolver_window_scans = 0, false),
            (|t| t.resolver_window_scans = 3000, true),
            (|t| t.resolver_window_scans = 3001, false),
            (|t| t.resolver_mismatch_m = Metres::ZERO, false),
            (
                |t| t.resolver_mismatch_m = Metres::lit("0.01") + Metres::from_bits(1),
                false,
            ),
            (|t| t.resolver_mismatch_ratio = Ratio::ZERO, false),
            (
                |t| t.resolver_mismatch_ratio = Ratio::ONE + Ratio::from_bits(1),
                false,
            ),
        ];
        for (i, (edit, valid)) in cases.iter().enumerate() {
            let mut s = ok;
            edit(&mut s.tolerances);
            let want = if *valid {
                Ok(())
            } else {
                Err(SettingsError::ResolverCheck)
            };
            assert_eq!(s.validate(), want, "case {i}");
        }

        let mut s = Settings::default();
        s.timeouts.src_command_us = 10_000;
        assert_eq!(s.validate(), Err(SettingsError::SrcTimeout));

        let mut s = Settings::default();
        s.rotation.feeds_deg[2] = Degrees::lit("190");
        assert_eq!(s.validate(), Err(SettingsError::RotationFeed));

        let mut s = Settings::default();
        s.rotation.preload_zero_above_deg_per_s = DegreesPerSecond::lit("0.1");
        assert_eq!(s.validate(), Err(SettingsError::RotationPreload));

        let mut s = Settings::default();
        s.elevation.horizon_us = 300_000;
        assert_eq!(s.validate(), Err(SettingsError::Elevation));

        let mut s = Settings::default();
        s.dac.resolver_rpm = 0;
        assert_eq!(s.validate(), Err(SettingsError::DacScaling));
    }
}
