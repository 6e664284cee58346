//! The rotation axis: feed selection by the shortest route, a trapezoidal profile, a position
//! loop around it, and the dual-drive anti-backlash bias.
//!
//! # Range and route
//! The axis turns between [`RotationSettings::min_deg`] and `max_deg` (default −185° … +185°:
//! just over one turn, so every angle is reachable and some twice). A target angle (a feed
//! position, or a commanded angle 0-360°) is reached the shortest way, CW or CCW: the target is
//! the present position plus the difference to the goal taken modulo 360° into (−180°, 180°];
//! if that lands outside the range, the other way round (± 360°) is taken; if neither fits
//! (a range narrower than a turn) the command is refused.
//!
//! # Profile
//! Each scan the reference speed moves by at most `a·T` towards
//! `min(v_max, √(2·a·|d| + (a·T/2)²) − a·T/2)` in the direction of the remaining distance
//! `d`: the largest speed from which a deceleration of `a·T` per scan lands exactly on the
//! target (discrete trapezoid: `d = a·T²·n(n+1)/2` at speed `n·a·T`). The rate demand is the
//! profile speed plus `Kp·(profile − measured)`, clamped to `v_max`.
//!
//! # Anti-backlash
//! Two drives (A on DAC 6, B on DAC 7, mounted so that a positive word turns the ring the same
//! way) share the rate demand. Below [`RotationSettings::preload_full_below_deg_per_s`] of
//! profile speed A gets `+preload` and B `−preload` on top: they push the ring gear from both
//! sides and the backlash is held closed. Above `preload_zero_above_deg_per_s` both drive the
//! same way without bias; in between the bias fades linearly with speed, so the change is
//! continuous. The defaults keep the full preload at every speed the profile reaches (full up
//! to the 4 deg/s speed limit, zero only above 5 deg/s): A pushes and B holds back through a
//! slew as at rest.
//!
//! # How much preload
//! The bias is a rate-command difference; the drives' rate loops are proportional
//! (`Va = Ka·(r − k_res·ω)`, Table 4), so at the speed the two share it adds `±ΔI = Ka·g·b/Ra`
//! to the armature currents whatever that speed (`b` the bias in volts, `g` = 3600 r/min per
//! 8 V = 47.12 rad/s per volt, the resolver scale). The two pinions carry the ring's load `L`
//! between them, `T_A,B = L/2 ± N·(Kt·ΔI − T_f)` at the ring, and each stays on its own flank
//! while `N·(Kt·ΔI − T_f) > |L|/2` (`T_f` the motor's stiction: a stalled shaft's worst case).
//! The largest ring load of the plant (`plant-sim` `assembly/rotation.rs`, numbers from
//! `assembly.toml` `[rotation]` and the article's tables), all in one direction:
//!
//! | load on the ring | value | source |
//! |---|---|---|
//! | disturbance (wind, cable wrap), `T0 + T1` | 0 + 1500 N m | `assembly.toml` |
//! | ring bearing Coulomb friction | 300 N m | `assembly.toml` |
//! | viscous friction at 4 deg/s | 2000 N m s/rad · 0.0698 rad/s = 140 N m | `assembly.toml`, Table 1 |
//! | inertia at 1 deg/s² | 50,400 kg m² · 0.01745 rad/s² = 880 N m | Table 1 |
//! | `L` | 2819 N m | |
//!
//! With a margin of 1.5 on `L` (the profile's corners excite the ~30 Hz motor-on-mesh mode,
//! the P term adds to the profile's acceleration while the ring lags, and gains scatter
//! between drives) each motor adds `1.5·2819/(2·4000) + 0.1` = 0.629 N m, i.e.
//! ΔI = 0.629/0.85 = 0.740 A (N = 4000, `gear_ratio`; `T_f` 0.1 N m and Kt 0.85 N m/A,
//! Table 2). A stalled rate loop gives `Ka·g/Ra` = 0.45 · 47.12 / 2.48 = 8.55 A per volt
//! (Tables 2 and 4), so `b` = 86.5 mV = 283.4 counts at 10 V / 32768 a count: the default
//! [`crate::settings::ROTATION_PRELOAD_COUNTS`] = 284. The motors' own inertia, damping and
//! friction are common to A and B and never pass through the mesh. The plant's check
//! (`plant-sim`, `sized_preload_keeps_the_backlash_closed_through_a_slew`) finds the pinions
//! part only below about 0.55 of this bias, so the margin is real but not wasteful.
//!
//! Kept at full speed: the fastest command (1.25 · 4 deg/s = 24,272 counts, 7.41 V) plus 284
//! counts is 7.49 V, 8,211 counts inside ±10 V and far from the 11.76 A current limit (each
//! drive carries at most 0.74 A of bias plus 0.59 A of its share of `L`, stiction, damping and
//! inertia). Mean current per drive on the default track pass: 4.09 A with the former 1638
//! counts (0.5 V), 0.8 A with 284.
//!
//! Formats ([`crate::units`]): angles `I16F16` deg (15.3 µdeg), speeds `I16F16` deg/s, the
//! braking curve in deg²/s²; `v·T` uses the Q32 scan period (no division in the scan); the
//! square root is `fixed`'s exact integer square root, taken only where the step's bounds do
//! not decide the speed (`Reach`: the scans that land a move).

use crate::position_loop::Inhibit;
use crate::settings::{DacGains, RotationSettings};
use crate::units::{
    wire::saturate_dac, CountsPerDegreePerSecond, Degrees, DegreesPerSecond,
    DegreesPerSecondSquared, DegreesSquaredPerSecondSquared, Ratio, ScanPeriod, SecondsPerDegree,
};

/// The braking curve's speed at a distance `|d|` from the target,
/// `clamp(⌊√(|d|·2a + (aT/2)²)⌋ − aT/2, 0, v_max)` (the `I16F16` root of `fixed`, truncated),
/// with its bounds testable without the root: in bits, `⌊√N⌋ ≥ y ⟺ N ≥ y²` (`N` the radicand's
/// bits × 2¹⁶). The root costs ~95 instructions and a moving rotation needs it only in the
/// scans that land it; the tests compare every answer with the root's.
struct Reach {
    /// The radicand in bits × 2¹⁶ (0 for a negative one: its root counts as 0).
    n: u64,
    radicand: DegreesSquaredPerSecondSquared,
    half_at: DegreesPerSecond,
    limit: DegreesPerSecond,
}

impl Reach {
    fn new(g: &RotationGains, distance: Degrees) -> Self {
        let radicand = distance * g.two_a + g.half_at_sq;
        Self {
            n: u64::try_from(radicand.to_bits()).unwrap_or(0) << 16,
            radicand,
            half_at: g.half_at,
            limit: g.s.speed_limit_deg_per_s,
        }
    }

    /// The speed itself (takes the root).
    fn speed(&self) -> DegreesPerSecond {
        (self.speed_root() - self.half_at)
            .max(DegreesPerSecond::ZERO)
            .min(self.limit)
    }

    /// `⌊√N⌋ − aT/2 ≥ y` (bits), the speed before its clamp. Exact for `aT/2 ≥ 0` (the
    /// difference cannot saturate), which every valid setting gives; else the root decides.
    fn unclamped_at_least(&self, y: i64) -> bool {
        let h = i64::from(self.half_at.to_bits());
        if h < 0 {
            return i64::from((self.speed_root() - self.half_at).to_bits()) >= y;
        }
        // ⌊√N⌋ ≥ root: always for root ≤ 0; never when root² is beyond N (< 2⁴⁷).
        match u64::try_from(y.saturating_add(h)) {
            Err(_) | Ok(0) => true,
            Ok(r) => r.checked_mul(r).is_some_and(|sq| self.n >= sq),
        }
    }

    fn speed_root(&self) -> DegreesPerSecond {
        self.radicand
            .checked_sqrt()
            .unwrap_or(DegreesPerSecond::ZERO)
    }

    /// `speed() ≥ y` (bits): `min(max(x, 0), v_max) ≥ y` for `x` the unclamped speed.
    fn at_least(&self, y: i64) -> bool {
        i64::from(self.limit.to_bits()) >= y && (y <= 0 || self.unclamped_at_least(y))
    }

    /// `speed() ≤ y` (bits).
    fn at_most(&self, y: i64) -> bool {
        i64::from(self.limit.to_bits()) <= y
            || (y >= 0 && !self.unclamped_at_least(y.saturating_add(1)))
    }
}

/// Scans of a stop summed scan by scan in [`Rotation::stop`] (200 at the 4 deg/s and
/// 1 deg/s² of Table 1); a longer one is finished in closed form.
pub const STOP_SCANS_EXACT: u32 = 1024;

/// Constants of the axis, derived once from the settings.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RotationGains {
    s: RotationSettings,
    period: ScanPeriod,
    /// `a·T`: the largest change of the profile speed in one scan.
    accel_step: DegreesPerSecond,
    /// `2·a` as the profile can make it (from the quantised `a·T`).
    two_a: DegreesPerSecondSquared,
    /// `a·T/2`.
    half_at: DegreesPerSecond,
    /// `(a·T/2)²`.
    half_at_sq: DegreesSquaredPerSecondSquared,
    /// `1 / (preload_zero_above − preload_full_below)`.
    inv_fade_span: SecondsPerDegree,
    counts_per_deg_per_s: CountsPerDegreePerSecond,
}

impl RotationGains {
    /// Derive the constants (the DAC chain's gains as validation computed them,
    /// [`crate::settings::Settings::validated_gains`]); `None` if the fade span is empty.
    pub fn new(s: &RotationSettings, dac: &DacGains, period: ScanPeriod) -> Option<Self> {
        let accel_step = period.speed_step(s.accel_deg_per_s2);
        let half_at = accel_step / 2;
        let span = s
            .preload_zero_above_deg_per_s
            .checked_sub(s.preload_full_below_deg_per_s)?;
        Some(Self {
            s: *s,
            period,
            accel_step,
            // 2·a from the quantised per-scan step, so the braking curve matches the
            // deceleration the profile can actually make.
            two_a: period.rate_of(accel_step)?.checked_mul_int(2)?,
            half_at,
            half_at_sq: half_at.checked_squared()?,
            inv_fade_span: span.checked_recip()?,
            counts_per_deg_per_s: dac.rotation,
        })
    }

    /// The settings these gains came from.
    pub fn settings(&self) -> &RotationSettings {
        &self.s
    }

    /// Anti-backlash bias for a profile speed [DAC counts]: full preload at low speed, none
    /// at high speed, linear in between.
    pub fn preload_counts(&self, profile_speed: DegreesPerSecond) -> i16 {
        let v = profile_speed.abs();
        let f = ((self.s.preload_zero_above_deg_per_s - v) * self.inv_fade_span)
            .max(Ratio::ZERO)
            .min(Ratio::ONE);
        f.of_counts(self.s.preload_counts)
    }
}

/// The shortest-route target for `goal` (any angle; taken modulo 360°) from `from`, within
/// `[min, max]`; `None` if neither direction stays in range.
pub fn route(from: Degrees, goal: Degrees, min: Degrees, max: Degrees) -> Option<Degrees> {
    let full_turn = Degrees::FULL_TURN.to_bits();
    let raw = goal.to_bits().wrapping_sub(from.to_bits());
    let mut d = raw.rem_euclid(full_turn);
    if d > Degrees::HALF_TURN.to_bits() {
        d -= full_turn;
    }
    let other = if d > 0 { d - full_turn } else { d + full_turn };
    [d, other]
        .into_iter()
        .map(|delta| Degrees::from_bits(from.to_bits().saturating_add(delta)))
        .find(|t| *t >= min && *t <= max)
}

/// What the axis writes this scan.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RotationOutput {
    /// DAC word of drive A.
    pub dac_a: i16,
    /// DAC word of drive B.
    pub dac_b: i16,
    /// Rate demand [deg/s] (before the bias).
    pub speed_deg_per_s: DegreesPerSecond,
}

/// Run state of the axis.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Rotation {
    target_deg: Degrees,
    profile_deg: Degrees,
    profile_speed: DegreesPerSecond,
    speed_cmd: DegreesPerSecond,
    feed: u8,
}

impl Rotation {
    /// Aim at `goal` the shortest way from the present profile position; `feed` is the feed
    /// number to report (1..=3) or 0 for a free angle. `false` (and nothing changes) when no
    /// route stays within the limits.
    pub fn command(&mut self, g: &RotationGains, goal: Degrees, feed: u8) -> bool {
        match route(self.profile_deg, goal, g.s.min_deg, g.s.max_deg) {
            Some(t) => {
                self.target_deg = t;
                self.feed = feed;
                true
            }
            None => false,
        }
    }

    /// Move the target by `speed·T` (manual jog), clamped to the limits.
    pub fn jog(&mut self, g: &RotationGains, speed: DegreesPerSecond) {
        self.target_deg = (self.target_deg + g.period.turn(speed))
            .max(g.s.min_deg)
            .min(g.s.max_deg);
        self.feed = 0;
    }

    /// Drives off: follow the measured angle so that enabling starts without a jump.
    pub fn disable(&mut self, measured: Degrees) {
        self.profile_deg = measured;
        self.profile_speed = DegreesPerSecond::ZERO;
        self.speed_cmd = DegreesPerSecond::ZERO;
    }

    /// Hold where the axis is (drives disabled, or a fresh start): target = measured.
    pub fn hold_at(&mut self, measured: Degrees) {
        self.disable(measured);
        self.target_deg = measured;
    }

    /// Stop as soon as the acceleration limit allows (entering manual): the target becomes
    /// the profile's stopping point from its present speed, clamped to the limits, and `feed`
    /// 0 (a free angle). The stopping point is where the profile lands decelerating by `a·T`
    /// per scan (the discrete trapezoid of [`Rotation::step`], the same truncated `v·T` per
    /// scan for the first [`STOP_SCANS_EXACT`] scans, the rest of a longer stop summed in
    /// closed form). At rest it is the profile position itself.
    pub fn stop(&mut self, g: &RotationGains) {
        let step = g.accel_step;
        let mut v = self.profile_speed;
        let mut at = self.profile_deg;
        let mut scans = 0;
        while v != DegreesPerSecond::ZERO && scans < STOP_SCANS_EXACT {
            v = if v > DegreesPerSecond::ZERO {
                (v - step).max(DegreesPerSecond::ZERO)
            } else {
                (v + step).min(DegreesPerSecond::ZERO)
            };
            at = at + g.period.turn(v);
            scans += 1;
        }
        if v != DegreesPerSecond::ZERO {
            // Left at speed |v| = n·s + r (s = a·T): the next n scans run at |v| − k·s,
            // k = 1..=n, then 0: Σ = n·|v| − s·n(n+1)/2. No deceleration at all (s = 0, a
            // profile that could never have started): to the limit it is moving towards.
            let (speed, s) = (i64::from(v.abs().to_bits()), i64::from(step.to_bits()));
            let rest = match speed.checked_div(s) {
                Some(n) if s > 0 => g.period.turn_of_sum(
                    n.saturating_mul(speed)
                        .saturating_sub(s.saturating_mul(n).saturating_mul(n + 1) / 2),
                ),
                _ => Degrees::MAX,
            };
            at = if v > DegreesPerSecond::ZERO {
                at + rest
            } else {
                at - rest
            };
        }
        self.target_deg = at.max(g.s.min_deg).min(g.s.max_deg);
        self.feed = 0;
    }

    /// One scan with the drives enabled.
    pub fn step(
        &mut self,
        g: &RotationGains,
        measured: Degrees,
        inhibit: Inhibit,
    ) -> RotationOutput {
        let s = &g.s;
        let d = self.target_deg - self.profile_deg;
        // The speed wanted is the braking curve's reach towards the target, signed, within
        // one acceleration step of the profile speed.
        let (lo, hi) = (
            self.profile_speed - g.accel_step,
            self.profile_speed + g.accel_step,
        );
        let v = if d == Degrees::ZERO {
            DegreesPerSecond::ZERO.max(lo).min(hi)
        } else {
            let reach = Reach::new(g, d.abs());
            let (lo_b, hi_b) = (i64::from(lo.to_bits()), i64::from(hi.to_bits()));
            // Where the step's bounds decide, the root is not taken (a move's every scan
            // but those that land it).
            let (past_hi, below_lo) = if d > Degrees::ZERO {
                (reach.at_least(hi_b), reach.at_most(lo_b))
            } else {
                (reach.at_most(-hi_b), reach.at_least(-lo_b))
            };
            if past_hi {
                hi
            } else if below_lo {
                lo.min(hi)
            } else {
                let r = reach.speed();
                let wanted = if d < Degrees::ZERO { -r } else { r };
                wanted.max(lo).min(hi)
            }
        };
        self.profile_deg = self.profile_deg + g.period.turn(v);
        self.profile_speed = v;
        // Land exactly: the quantised last step of a move leaves a residue below one
        // acceleration step of travel (≤ a·T² = 0.0004 deg); the speed, already within one
        // step of zero, reaches zero in the next scan.
        let left = (self.target_deg - self.profile_deg).abs();
        if left <= g.period.turn(g.accel_step) && v.abs() <= g.accel_step {
            self.profile_deg = self.target_deg;
        }

        let cmd_max = s.speed_limit_deg_per_s + s.speed_limit_deg_per_s / 4;
        let mut cmd = (self.profile_speed + (self.profile_deg - measured) * s.kp_per_s)
            // Headroom of a quarter above the speed limit: the rate loop's DC gain is about
            // 0.9 (plant-sim, the article's -1 dB), so a command clamped at the limit itself
            // cannot hold a 4 deg/s profile and the lag grows into FOLLOWING_ERR (HIL
            // feed-change). The profile itself never exceeds the limit.
            .max(-cmd_max)
            .min(cmd_max);
        if (cmd > DegreesPerSecond::ZERO && inhibit.positive)
            || (cmd < DegreesPerSecond::ZERO && inhibit.negative)
        {
            cmd = DegreesPerSecond::ZERO;
        }
        self.speed_cmd = cmd;
        let base = g.counts_per_deg_per_s.counts(cmd);
        let bias = i32::from(g.preload_counts(self.profile_speed));
        RotationOutput {
            dac_a: saturate_dac(i64::from(base.saturating_add(bias))),
            dac_b: saturate_dac(i64::from(base.saturating_sub(bias))),
            speed_deg_per_s: cmd,
        }
    }

    /// The target angle \[deg].
    pub fn target_deg(&self) -> Degrees {
        self.target_deg
    }

    /// The profile (reference) angle \[deg].
    pub fn profile_deg(&self) -> Degrees {
        self.profile_deg
    }

    /// The profile speed [deg/s].
    pub fn profile_speed(&self) -> DegreesPerSecond {
        self.profile_speed
    }

    /// The rate demand of the last scan [deg/s].
    pub fn speed_cmd(&self) -> DegreesPerSecond {
        self.speed_cmd
    }

    /// The feed number aimed at (1..=3), 0 for a free angle.
    pub fn feed(&self) -> u8 {
        self.feed
    }

    /// True when the profile has arrived and `measured` is within the accuracy.
    pub fn in_position(&self, g: &RotationGains, measured: Degrees) -> bool {
        self.profile_deg == self.target_deg
            && self.profile_speed == DegreesPerSecond::ZERO
            && (self.target_deg - measured).abs() <= g.s.in_position_deg
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::settings::Settings;

    fn gains() -> RotationGains {
        let s = Settings::default();
        let period = s.position_loop.scan_period().unwrap();
        RotationGains::new(
            &s.rotation,
            &Settings::default().validated_gains().unwrap(),
            period,
        )
        .unwrap()
    }

    fn deg(v: f64) -> Degrees {
        Degrees::from_f64(v)
    }

    /// The speed wanted, as the step took it before [`Reach`]: always by the root.
    fn wanted_by_root(g: &RotationGains, d: Degrees, ps: DegreesPerSecond) -> DegreesPerSecond {
        let reach = if d == Degrees::ZERO {
            DegreesPerSecond::ZERO
        } else {
            ((d.abs() * g.two_a + g.half_at_sq)
                .checked_sqrt()
                .unwrap_or(DegreesPerSecond::ZERO)
                - g.half_at)
                .max(DegreesPerSecond::ZERO)
                .min(g.s.speed_limit_deg_per_s)
        };
        let wanted = if d < Degrees::ZERO { -reach } else { reach };
        wanted.max(ps - g.accel_step).min(ps + g.accel_step)
    }

    proptest::proptest! {
        /// The bounds without the root answer as the root does, for any radicand, `aT/2`
        /// (negative too: the root then decides), limit and bound.
        #[test]
        fn reach_bounds_are_the_roots(
            radicand in proptest::prelude::any::<i32>(),
            half_at in -5000i32..70_000,
            limit in -1000i32..i32::MAX,
            y in proptest::prelude::any::<i32>(),
            near in -3i64..=3,
        ) {
            let reach = Reach {
                n: u64::try_from(radicand).unwrap_or(0) << 16,
                radicand: DegreesSquaredPerSecondSquared::from_bits(radicand),
                half_at: DegreesPerSecond::from_bits(half_at),
                limit: DegreesPerSecond::from_bits(limit),
            };
            let speed = i64::from(reach.speed().to_bits());
            // y anywhere, and y next to the speed itself (where a bound flips).
            for y in [i64::from(y), speed + near] {
                proptest::prop_assert_eq!(reach.at_least(y), speed >= y, "≥ {}", y);
                proptest::prop_assert_eq!(reach.at_most(y), speed <= y, "≤ {}", y);
            }
        }

        /// A step takes the speed the root gives, over moves of every length and direction,
        /// at every profile speed, with the default gains.
        #[test]
        fn step_speed_is_the_roots(
            target in -12_000_000i32..12_000_000,
            profile in -12_000_000i32..12_000_000,
            near in -2000i32..2000,
            speed in -300_000i32..300_000,
        ) {
            let g = gains();
            // Far moves and the last few steps of one.
            for t in [target, profile.saturating_add(near)] {
                let mut r = Rotation {
                    target_deg: Degrees::from_bits(t),
                    profile_deg: Degrees::from_bits(profile),
                    profile_speed: DegreesPerSecond::from_bits(speed),
                    speed_cmd: DegreesPerSecond::ZERO,
                    feed: 0,
                };
                let want = wanted_by_root(&g, r.target_deg - r.profile_deg, r.profile_speed);
                r.step(&g, r.profile_deg, Inhibit::default());
                proptest::prop_assert_eq!(r.profile_speed, want);
            }
        }
    }

    #[test]
    fn test_route_takes_shortest_way_within_limits() {
        let (lo, hi) = (deg(-185.0), deg(185.0));
        assert_eq!(route(deg(0.0), deg(120.0), lo, hi), Some(deg(120.0)), "CW");
        assert_eq!(
            route(deg(0.0), deg(-120.0), lo, hi),
            Some(deg(-120.0)),
            "CCW"
        );
        assert_eq!(
            route(deg(0.0), deg(240.0), lo, hi),
            Some(deg(-120.0)),
            "240° is −120°"
        );
        // −120 → +120: the short way (+120° through 180°) would end at 240°, outside the
        // range, so the long way (−240°) is taken.
        assert_eq!(route(deg(-120.0), deg(120.0), lo, hi), Some(deg(120.0)));
        // 170 → −170: short way is +20° → 190°, outside; goes −340°.
        assert_eq!(route(deg(170.0), deg(-170.0), lo, hi), Some(deg(-170.0)));
        // 180 → 184 (short +4) fits; 180 → −176 (same angle) too.
        assert_eq!(route(deg(180.0), deg(-176.0), lo, hi), Some(deg(184.0)));
        // A range narrower than a turn can refuse.
        assert_eq!(route(deg(0.0), deg(180.0), deg(-10.0), deg(10.0)), None);
    }

    /// An ideal axis (measured = profile) moving 120°: peak speed, acceleration, landing.
    #[test]
    fn test_trapezoid_respects_limits_and_lands_on_target() {
        let g = gains();
        let mut r = Rotation::default();
        assert!(r.command(&g, deg(120.0), 3));
        let mut prev_v = 0.0f64;
        let mut scans = 0;
        let mut max_v = 0.0f64;
        while !r.in_position(&g, r.profile_deg()) {
            let m = r.profile_deg();
            r.step(&g, m, Inhibit::default());
            let v = r.profile_speed().to_f64();
            assert!(v <= 4.0 + 1e-9, "speed {v}");
            assert!(
                (v - prev_v).abs() <= 0.02 + 1e-4,
                "accel step {}",
                v - prev_v
            );
            assert!(
                r.profile_deg() <= deg(120.0) + deg(0.0022),
                "overshoot: {} at {v} deg/s, scan {scans}",
                r.profile_deg()
            );
            max_v = max_v.max(v);
            prev_v = v;
            scans += 1;
            assert!(scans < 5000);
        }
        assert!(max_v > 3.99, "reaches 4 deg/s: {max_v}");
        // 120° at 4 deg/s with 4 s ramps each way: 30 s + 4 s = 34 s ≈ 1700 scans.
        assert!((1690..=1720).contains(&scans), "{scans} scans");
        assert_eq!(r.profile_deg(), deg(120.0));
    }

    #[test]
    fn test_antibacklash_preload_held_at_every_profile_speed() {
        let g = gains();
        let full = crate::settings::ROTATION_PRELOAD_COUNTS;
        // The sized bias (module docs): 86.5 mV = 283.4 counts, rounded up.
        assert_eq!(full, 284);
        // Full at rest and at every speed up to the 4 deg/s limit, either way.
        for v in [0.0, 0.4, 1.2, -3.0, 4.0, -4.0] {
            assert_eq!(
                g.preload_counts(DegreesPerSecond::from_f64(v)),
                full,
                "{v} deg/s"
            );
        }
        // Above the limit (never reached by the default profile) it fades to zero at 5 deg/s.
        assert_eq!(g.preload_counts(DegreesPerSecond::from_f64(4.5)), full / 2);
        assert_eq!(g.preload_counts(DegreesPerSecond::from_f64(5.0)), 0);
        assert_eq!(g.preload_counts(DegreesPerSecond::from_f64(-6.0)), 0);
        // At rest with no error: A pushes +, B pushes −.
        let mut r = Rotation::default();
        let out = r.step(&g, Degrees::ZERO, Inhibit::default());
        assert_eq!((out.dac_a, out.dac_b), (full, -full));
        // Through a whole 120° slew A stays `2·preload` above B: A pushes, B holds back.
        let mut r = Rotation::default();
        r.command(&g, deg(120.0), 3);
        let mut fastest = RotationOutput::default();
        let mut scans = 0;
        while !r.in_position(&g, r.profile_deg()) {
            let m = r.profile_deg();
            let out = r.step(&g, m, Inhibit::default());
            assert_eq!(
                i32::from(out.dac_a) - i32::from(out.dac_b),
                2 * i32::from(full),
                "scan {scans}"
            );
            if out.dac_a > fastest.dac_a {
                fastest = out;
            }
            scans += 1;
            assert!(scans < 5000);
        }
        // 4 deg/s profile plus the P term on the profile's advance in this scan (0.08 deg ×
        // 5 1/s): 4.4 deg/s ≈ 6.52 V (21,360 counts), plus the preload on A, inside the 5 deg/s
        // command clamp and far from full scale.
        assert!(
            (21_340 + 284..=21_380 + 284).contains(&fastest.dac_a),
            "4.4 deg/s ≈ 6.52 V plus 284: {}",
            fastest.dac_a
        );
    }

    /// A set-up that wants the bias gone at speed still gets the continuous fade.
    #[test]
    fn test_antibacklash_fade_is_continuous() {
        let mut s = Settings::default();
        s.rotation.preload_counts = 1638;
        s.rotation.preload_full_below_deg_per_s = DegreesPerSecond::from_f64(0.5);
        s.rotation.preload_zero_above_deg_per_s = DegreesPerSecond::from_f64(1.0);
        let period = s.position_loop.scan_period().unwrap();
        let g = RotationGains::new(
            &s.rotation,
            &Settings::default().validated_gains().unwrap(),
            period,
        )
        .unwrap();
        assert_eq!(g.preload_counts(DegreesPerSecond::from_f64(0.4)), 1638);
        assert_eq!(g.preload_counts(DegreesPerSecond::from_f64(1.2)), 0);
        // No jump larger than the fade slope allows between neighbouring speeds.
        let mut prev = g.preload_counts(DegreesPerSecond::ZERO);
        for i in 1..=2000 {
            let v = DegreesPerSecond::from_f64(f64::from(i) * 0.001);
            let b = g.preload_counts(v);
            assert!((i32::from(b) - i32::from(prev)).abs() <= 4, "jump at {v}");
            assert!(b <= prev);
            prev = b;
        }
    }

    /// Steps an ideal axis (measured = profile) until it is at rest on its target; asserts the
    /// speed changes by at most `a·T` a scan and only falls until the landing, and the profile
    /// passes the target by no more than its landing tolerance.
    /// Returns the scans it took.
    fn run_to_rest(g: &RotationGains, r: &mut Rotation, max_scans: u32) -> u32 {
        let target = r.target_deg();
        let side = r.profile_deg() <= target;
        let mut prev = r.profile_speed();
        let mut scans = 0;
        while !(r.profile_speed() == DegreesPerSecond::ZERO && r.profile_deg() == target) {
            assert!(scans < max_scans, "not at rest after {scans} scans");
            let m = r.profile_deg();
            r.step(g, m, Inhibit::default());
            let v = r.profile_speed();
            assert!((v - prev).abs() <= g.accel_step, "{prev} to {v}");
            if prev.abs() > g.accel_step {
                // Braking (not yet the landing step's correction): the speed only falls.
                assert!(v.abs() <= prev.abs(), "speed rose from {prev} to {v}");
                assert!(
                    (v >= DegreesPerSecond::ZERO) == (prev > DegreesPerSecond::ZERO),
                    "reversed from {prev} to {v}"
                );
            }
            let p = r.profile_deg();
            // The profile's own landing tolerance (as in the trapezoid test): 0.0022 deg.
            let past = if side { p - target } else { target - p };
            assert!(
                past <= deg(0.0022),
                "passed {target}: {p} at {v}, scan {scans}"
            );
            prev = v;
            scans += 1;
        }
        scans
    }

    #[test]
    fn test_stop_targets_the_stopping_point_of_the_profile() {
        let g = gains();
        for goal in [120.0, -120.0] {
            for scans in [0, 1, 37, 150, 400] {
                let mut r = Rotation::default();
                assert!(r.command(&g, deg(goal), 3));
                for _ in 0..scans {
                    let m = r.profile_deg();
                    r.step(&g, m, Inhibit::default());
                }
                let from = r.profile_deg();
                r.stop(&g);
                assert_eq!(r.feed(), 0, "a free angle");
                let target = r.target_deg();
                let v = r.profile_speed().abs().to_f64();
                // Lands on the stop in about |v|/(a·T) scans (a few more for the rounding of the
                // braking curve and its landing).
                let n = (v / g.accel_step.to_f64()).ceil() as u32;
                let took = run_to_rest(&g, &mut r, n + 5);
                assert!(took + 1 >= n, "goal {goal}, {scans} scans: {took} of {n}");
                // Σ (v − k·a·T)·T = v²/2a − v·T/2 for the discrete trapezoid (a from the
                // quantised a·T; each scan's v·T truncated).
                let d = (target - from).abs().to_f64();
                let a = g.accel_step.to_f64() / 0.02;
                let want = v * v / (2.0 * a) - v * 0.01;
                assert!(
                    (d - want).abs() <= 2e-3,
                    "{d} deg from {v} deg/s, not {want}"
                );
                // Landed: nothing moves further.
                let m = r.profile_deg();
                r.step(&g, m, Inhibit::default());
                assert_eq!(r.profile_deg(), target);
            }
        }
    }

    #[test]
    fn test_stop_is_clamped_to_the_limits_and_summed_in_closed_form_when_long() {
        let g = gains();
        let mut r = Rotation::default();
        assert!(r.command(&g, deg(120.0), 1));
        for _ in 0..400 {
            let m = r.profile_deg();
            r.step(&g, m, Inhibit::default());
        }
        // Limits just ahead of the ring: the stop is clamped to them.
        let mut s = Settings::default();
        s.rotation.max_deg = r.profile_deg() + deg(0.5);
        let period = s.position_loop.scan_period().unwrap();
        let narrow = RotationGains::new(
            &s.rotation,
            &Settings::default().validated_gains().unwrap(),
            period,
        )
        .unwrap();
        let mut c = r;
        c.stop(&narrow);
        assert_eq!(c.target_deg(), s.rotation.max_deg);
        let mut c = r;
        c.profile_speed = -c.profile_speed;
        s.rotation.min_deg = r.profile_deg() - deg(0.5);
        let narrow = RotationGains::new(
            &s.rotation,
            &Settings::default().validated_gains().unwrap(),
            period,
        )
        .unwrap();
        c.stop(&narrow);
        assert_eq!(c.target_deg(), s.rotation.min_deg);
        // A small acceleration: a stop longer than STOP_SCANS_EXACT scans, the tail in closed
        // form, within one LSB of travel per scan of the exact sum.
        let mut s = Settings::default();
        s.rotation.accel_deg_per_s2 = DegreesPerSecondSquared::from_f64(0.02);
        let slow = RotationGains::new(
            &s.rotation,
            &Settings::default().validated_gains().unwrap(),
            period,
        )
        .unwrap();
        for v in [0.5, -0.5] {
            let mut r = Rotation {
                profile_speed: DegreesPerSecond::from_f64(v),
                ..Rotation::default()
            };
            r.stop(&slow);
            let target = r.target_deg();
            let n = (0.5 / slow.accel_step.to_f64()).ceil();
            assert!(n > f64::from(STOP_SCANS_EXACT), "{n} scans");
            let mut exact = Rotation {
                profile_speed: DegreesPerSecond::from_f64(v),
                ..Rotation::default()
            };
            let mut at = Degrees::ZERO;
            while exact.profile_speed != DegreesPerSecond::ZERO {
                let p = exact.profile_speed;
                exact.profile_speed = if p > DegreesPerSecond::ZERO {
                    (p - slow.accel_step).max(DegreesPerSecond::ZERO)
                } else {
                    (p + slow.accel_step).min(DegreesPerSecond::ZERO)
                };
                at = at + slow.period.turn(exact.profile_speed);
            }
            let lsb = (target - at).abs().to_bits();
            assert!(
                f64::from(lsb) <= n,
                "closed form off by {lsb} LSB over {n} scans"
            );
            let a = slow.accel_step.to_f64() / 0.02;
            assert!((at.to_f64() - v * v.abs() / (2.0 * a)).abs() < 0.05, "{at}");
        }
    }

    #[test]
    fn test_rotation_inhibit_and_hold() {
        let g = gains();
        let mut r = Rotation::default();
        r.command(&g, deg(10.0), 0);
        let out = r.step(
            &g,
            Degrees::ZERO,
            Inhibit {
                positive: true,
                negative: false,
            },
        );
        assert_eq!(out.speed_deg_per_s, DegreesPerSecond::ZERO);
        r.hold_at(deg(5.0));
        assert_eq!(r.target_deg(), deg(5.0));
        assert!(r.in_position(&g, deg(5.001)));
        assert!(!r.in_position(&g, deg(5.003)));
    }
}
