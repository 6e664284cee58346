//! The proportional position loop of one jack, in fixed point.
//!
//! Per scan: `v = Kp·e + v_ff` (`I8F24` × `I8F24`, saturating, truncated to 2⁻²⁴ m/s; `v_ff`
//! the table's feed-forward, [`crate::settings::FeedForwardSettings`]), clamped to the
//! speed limit, its change slew-limited to `accel·T` (Table 1: 0.025 m/s² × 0.02 s = 0.5 mm/s
//! per scan), then converted to a DAC word with the exact integer gain of
//! [`crate::settings::DacScaling::counts_per_m_per_s`] (18 643 681 counts per m/s; one count = 0.0536 µm/s;
//! [`CountsPerMetrePerSecond::dac_word`]).
//!
//! Formats: error and position `I8F24` m (±128 m, 0.0596 µm), speed `I8F24` m/s (±128 m/s,
//! 0.0596 µm/s = 1.11 DAC counts), gain `I8F24` 1/s. The DAC product `v_bits·G` is an `i64`
//! (|v_bits| ≤ 2³¹, G < 2²⁵: no overflow), rounded half up and saturated to ±32767.
//!
//! Quantisation bound (checked against an f64 reference over the whole travel range in the
//! tests): the DAC word differs from `round(v_f64·G_exact)` by at most 1 count (0.3 mV,
//! 0.054 µm/s): the speed is within 2 LSB (2·0.0596 µm/s ≈ 0.13 count), the rounding adds ½.

use crate::settings::{DacGains, LoopSettings};
use crate::units::{
    CountsPerMetrePerSecond, Metres, MetresPerSecond, PerSecond, ResolverScale, ScanPeriod,
};

/// Directions in which motion is forbidden this scan (limit switches, soft limits).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Inhibit {
    /// No motion towards +.
    pub positive: bool,
    /// No motion towards −.
    pub negative: bool,
}

/// The loop constants, derived once from the settings.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LoopGains {
    /// Proportional gain [1/s].
    pub kp_per_s: PerSecond,
    /// Speed limit [m/s].
    pub speed_limit_m_per_s: MetresPerSecond,
    /// Largest change of the speed demand in one scan [m/s].
    pub speed_step_m_per_s: MetresPerSecond,
    /// DAC counts per m/s.
    pub counts_per_m_per_s: CountsPerMetrePerSecond,
    /// `1/T` [1/s]: a step per scan times this is its speed (50 1/s at 20 ms; `I8F24`,
    /// truncated).
    pub scans_per_s: PerSecond,
    /// The DAC chain read backwards: a resolver speed word into m/s.
    pub resolver: ResolverScale,
}

impl LoopGains {
    /// Derive the constants from the loop settings and the DAC chain's gains (as validation
    /// computed them, [`crate::settings::Settings::validated_gains`]); `None` if the
    /// acceleration step does not fit.
    pub fn new(l: &LoopSettings, dac: &DacGains, period: ScanPeriod) -> Option<Self> {
        Some(Self {
            kp_per_s: l.kp_per_s,
            speed_limit_m_per_s: l.speed_limit_m_per_s,
            // accel × T, rounded from the exact µs count (see `ScanPeriod`).
            speed_step_m_per_s: period.speed_step_exact(l.accel_limit_m_per_s2)?,
            counts_per_m_per_s: dac.jack,
            scans_per_s: period.rate(),
            resolver: dac.resolver,
        })
    }

    /// DAC word for a speed demand (rounded half up, saturated to ±32767).
    pub fn dac_word(&self, v: MetresPerSecond) -> i16 {
        self.counts_per_m_per_s.dac_word(v)
    }
}

/// Run state of one jack's loop: the speed demand of the previous scan.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PositionLoop {
    speed_m_per_s: MetresPerSecond,
}

impl PositionLoop {
    /// One scan. `drive` false (inside the deadband, or not in a motion mode) asks for zero
    /// speed, reached within the acceleration limit. A demand into an inhibited direction is
    /// cut to zero at once (a limit is a stop, not a ramp).
    pub fn step(
        &mut self,
        g: &LoopGains,
        error_m: Metres,
        feed_forward_m_per_s: MetresPerSecond,
        drive: bool,
        inhibit: Inhibit,
    ) -> MetresPerSecond {
        let wanted = if drive {
            (error_m * g.kp_per_s + feed_forward_m_per_s)
                .max(-g.speed_limit_m_per_s)
                .min(g.speed_limit_m_per_s)
        } else {
            MetresPerSecond::ZERO
        };
        let dv = (wanted - self.speed_m_per_s)
            .max(-g.speed_step_m_per_s)
            .min(g.speed_step_m_per_s);
        let mut v = self.speed_m_per_s + dv;
        if (v > MetresPerSecond::ZERO && inhibit.positive)
            || (v < MetresPerSecond::ZERO && inhibit.negative)
        {
            v = MetresPerSecond::ZERO;
        }
        self.speed_m_per_s = v;
        v
    }

    /// The speed demand of the last scan [m/s].
    pub fn speed_m_per_s(&self) -> MetresPerSecond {
        self.speed_m_per_s
    }

    /// Drop the demand to zero at once (safe state).
    pub fn reset(&mut self) {
        self.speed_m_per_s = MetresPerSecond::ZERO;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::settings::Settings;

    fn gains() -> LoopGains {
        let s = Settings::default();
        let period = s.position_loop.scan_period().unwrap();
        LoopGains::new(&s.position_loop, &s.validated_gains().unwrap(), period).unwrap()
    }

    /// The same loop in f64 with the exact (unquantised) constants.
    struct Reference {
        v: f64,
    }
    impl Reference {
        fn step(&mut self, e: f64) -> f64 {
            let wanted = (10.0 * e).clamp(-0.00127, 0.00127);
            let dv = (wanted - self.v).clamp(-0.0005, 0.0005);
            self.v += dv;
            self.v
        }
    }
    fn exact_counts(v: f64) -> f64 {
        let g = 16.0 * 2.0 * core::f64::consts::PI * 2667.0
            / (3600.0 * 2.0 * core::f64::consts::PI / 60.0 / 8.0)
            * 3276.8;
        (v * g).round().clamp(-32767.0, 32767.0)
    }

    #[test]
    fn test_loop_matches_f64_reference_over_whole_travel() {
        let g = gains();
        // Errors from −0.3048 m (y travel span, both signs) to +0.3048 m, through zero and the
        // unsaturated band |e| < 0.127 mm, each followed for 6 scans (ramp-up included).
        let mut worst = 0.0f64;
        let n = 4001;
        for i in 0..n {
            let t = i as f64 / (n - 1) as f64;
            // Dense near zero: e = ±0.3048·t³.
            let e_f = 0.3048 * (2.0 * t - 1.0).powi(3);
            let e = Metres::from_f64(e_f);
            let e_q = e.to_f64();
            let mut lp = PositionLoop::default();
            let mut rf = Reference { v: 0.0 };
            for _ in 0..6 {
                let v = lp.step(&g, e, MetresPerSecond::ZERO, true, Inhibit::default());
                let vr = rf.step(e_q);
                let d = (f64::from(g.dac_word(v)) - exact_counts(vr)).abs();
                worst = worst.max(d);
                let dv = (v.to_f64() - vr).abs();
                assert!(dv <= 2.0 * 2f64.powi(-24), "speed {v} vs {vr} at e={e_f}");
            }
        }
        assert!(worst <= 1.0, "DAC quantisation error {worst} counts > 1");
        extern crate std;
        std::println!(
            "P loop vs f64: worst DAC difference {worst} counts over 4001 errors × 6 scans"
        );
    }

    #[test]
    fn test_full_speed_is_about_7_2_volts() {
        let g = gains();
        let w = g.dac_word(g.speed_limit_m_per_s);
        let volts = f64::from(w) * 10.0 / 32768.0;
        assert!((volts - 7.226).abs() < 0.002, "{volts} V");
    }

    #[test]
    fn test_speed_demand_ramps_at_accel_limit() {
        let g = gains();
        let mut lp = PositionLoop::default();
        let e = Metres::from_f64(0.05);
        let v1 = lp.step(&g, e, MetresPerSecond::ZERO, true, Inhibit::default());
        let v2 = lp.step(&g, e, MetresPerSecond::ZERO, true, Inhibit::default());
        let v3 = lp.step(&g, e, MetresPerSecond::ZERO, true, Inhibit::default());
        assert!((v1.to_f64() - 0.0005).abs() < 1e-7);
        assert!((v2.to_f64() - 0.001).abs() < 1e-7);
        assert_eq!(v3, g.speed_limit_m_per_s);
        // Stopping (deadband) also ramps.
        let v4 = lp.step(&g, e, MetresPerSecond::ZERO, false, Inhibit::default());
        assert!((v4.to_f64() - 0.00077).abs() < 1e-7);
    }

    #[test]
    fn test_inhibited_direction_stops_at_once_other_direction_allowed() {
        let g = gains();
        let mut lp = PositionLoop::default();
        let up = Inhibit {
            positive: true,
            negative: false,
        };
        for _ in 0..5 {
            lp.step(
                &g,
                Metres::from_f64(0.01),
                MetresPerSecond::ZERO,
                true,
                Inhibit::default(),
            );
        }
        assert_eq!(
            lp.step(&g, Metres::from_f64(0.01), MetresPerSecond::ZERO, true, up),
            MetresPerSecond::ZERO
        );
        assert!(
            lp.step(&g, Metres::from_f64(-0.01), MetresPerSecond::ZERO, true, up)
                < MetresPerSecond::ZERO
        );
    }

    #[test]
    fn test_feed_forward_adds_to_the_demand_inside_the_limits() {
        let g = gains();
        let mut lp = PositionLoop::default();
        let ff = MetresPerSecond::from_f64(0.0001);
        let e = Metres::from_f64(0.00001);
        let v = lp.step(&g, e, ff, true, Inhibit::default());
        let want = 10.0 * e.to_f64() + ff.to_f64();
        assert!(
            (v.to_f64() - want).abs() < 2e-7 * 1e-3,
            "Kp·e + v_ff: {v} vs {want}"
        );
        let big = MetresPerSecond::from_f64(0.01);
        for _ in 0..5 {
            lp.step(&g, Metres::ZERO, big, true, Inhibit::default());
        }
        assert_eq!(
            lp.speed_m_per_s(),
            g.speed_limit_m_per_s,
            "clamped to the speed limit"
        );
        let held = lp.step(&g, Metres::ZERO, big, false, Inhibit::default());
        assert!(
            held < g.speed_limit_m_per_s,
            "no drive: the feed-forward is not applied"
        );
    }

    #[test]
    fn test_saturates_instead_of_overflowing() {
        let g = gains();
        let mut lp = PositionLoop::default();
        for e in [Metres::MAX, Metres::MIN] {
            for _ in 0..5 {
                let v = lp.step(&g, e, MetresPerSecond::ZERO, true, Inhibit::default());
                assert!(v.abs() <= g.speed_limit_m_per_s);
            }
        }
        assert_eq!(g.dac_word(MetresPerSecond::MAX), 32_767);
        assert_eq!(g.dac_word(MetresPerSecond::MIN), -32_767);
    }
}
