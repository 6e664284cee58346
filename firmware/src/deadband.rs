//! Deadband with hysteresis on a jack's position error, judged on a filtered error.
//!
//! The article (§II) says the SRDC drives a jack only when its error exceeds 0.00127 m, yet
//! Table 1 asks for 0.00005 m accuracy and §V.C settles 0.0000254 m steps: taken literally the
//! two contradict each other (a 25.4 µm step is 50 times smaller than the threshold and would
//! never move). The deadband is therefore a hysteresis pair ([`DeadbandSettings`]): a stopped
//! jack starts when `|error| > start`, a moving one stops when `|error| < stop`. The named
//! settings are [`DeadbandSettings::ARTICLE`] (1.27 mm, literal) and
//! [`DeadbandSettings::DEFAULT`] (8 µm / 3 µm), which meets the accuracy.
//!
//! Under transducer noise a raw error would cross the thresholds at random: the deadband
//! judges the error low-passed by `2^-filter_shift` per scan, a start must persist
//! `start_scans` scans, and validation keeps both thresholds three filtered σ clear of the
//! noise ([`DeadbandSettings::clear_of_noise`]). The position loop itself gets the raw error.
//!
//! The deadband holds a jack whose target stands still. While the target moves (the
//! feed-forward, filtered over ~1.3 s, asks more than the tracking speed; it stops counting
//! as moving below half that, [`FeedForwardSettings`]) the jack is driven whatever its error:
//! stopping it would only restart it a little later, once per `start/v` seconds, and leave up
//! to `start` of error standing.

use crate::settings::{DeadbandSettings, FeedForwardSettings};
use crate::units::{Metres, MetresPerSecond};

/// A first-order low-pass on Q8.24 bits, `y += (x − y)/2^shift`, kept with 8 guard bits so
/// that a long time constant never stalls short of its input (a plain shift on the bits would
/// stop up to `2^shift − 1` LSB away; with the guard bits it is below 4 LSB at the largest
/// shift, 10, and none up to 8). Inputs are clamped to ±2²² LSB (±0.25 m or m/s), far beyond
/// every threshold it is compared with (≤ 10 mm, ≤ 10 mm/s), so the state and the step from
/// one extreme to the other fit an i32. It starts (and restarts)
/// from zero, so a first reading counts as one of `2^shift`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
struct LowPass {
    acc: i32,
}

impl LowPass {
    const GUARD: u32 = 8;
    const LIMIT: i32 = 1 << 22;

    fn step(&mut self, bits: i32, shift: u8) -> i32 {
        let x = bits.clamp(-Self::LIMIT, Self::LIMIT - 1) << Self::GUARD;
        self.acc += (x - self.acc) >> shift.min(16);
        (self.acc + (1 << (Self::GUARD - 1))) >> Self::GUARD
    }

    fn reset(&mut self) {
        self.acc = 0;
    }
}

/// Run state of one jack's deadband.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Deadband {
    moving: bool,
    tracking: bool,
    /// Scans in a row the filtered error has been beyond the start threshold.
    beyond_scans: u8,
    error: LowPass,
    feed_forward: LowPass,
}

impl Deadband {
    /// Feed this scan's error and feed-forward; returns true when the loop may drive the jack.
    pub fn update(
        &mut self,
        s: &DeadbandSettings,
        f: &FeedForwardSettings,
        error_m: Metres,
        feed_forward_m_per_s: MetresPerSecond,
    ) -> bool {
        let e = Metres::from_bits(self.error.step(error_m.to_bits(), s.filter_shift)).abs();
        self.tracking = if feed_forward_m_per_s == MetresPerSecond::ZERO {
            // no feed-forward at all (not in auto, target clamped, gain 0): nothing to track
            self.feed_forward.reset();
            false
        } else {
            let v = MetresPerSecond::from_bits(
                self.feed_forward
                    .step(feed_forward_m_per_s.to_bits(), f.tracking_filter_shift),
            )
            .abs();
            let threshold = if self.tracking {
                f.tracking_speed_m_per_s / 2
            } else {
                f.tracking_speed_m_per_s
            };
            v > threshold
        };
        self.beyond_scans = if !self.moving && e > s.start_m {
            self.beyond_scans.saturating_add(1)
        } else {
            0
        };
        self.moving = if self.tracking {
            true
        } else if self.moving {
            // The literal article setting (start = stop) stops as soon as |e| ≤ 1.27 mm.
            e >= s.stop_m && !(s.stop_m == s.start_m && e <= s.start_m)
        } else {
            self.beyond_scans >= s.start_scans
        };
        self.moving
    }

    /// True while the jack is inside its move (between start and stop).
    pub fn is_moving(&self) -> bool {
        self.moving
    }

    /// True while the jack follows a moving target (the feed-forward's decision).
    pub fn is_tracking(&self) -> bool {
        self.tracking
    }

    /// Forget the move and the filters (e.g. when the drives are disabled).
    pub fn reset(&mut self) {
        *self = Self::default();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::settings::Settings;

    fn um(v: i32) -> Metres {
        Metres::from_nm(v * 1_000)
    }

    /// The default thresholds judged scan by scan: no filter, no persistence.
    fn raw() -> DeadbandSettings {
        DeadbandSettings {
            filter_shift: 0,
            start_scans: 1,
            ..DeadbandSettings::DEFAULT
        }
    }

    fn ff() -> FeedForwardSettings {
        Settings::default().feed_forward
    }

    /// One scan without feed-forward.
    fn held(d: &mut Deadband, s: &DeadbandSettings, e: Metres) -> bool {
        d.update(s, &ff(), e, MetresPerSecond::ZERO)
    }

    #[test]
    fn test_stop_inside_deadband() {
        let s = raw();
        let mut d = Deadband::default();
        assert!(!held(&mut d, &s, um(7)), "7 µm is inside the 8 µm start");
        assert!(held(&mut d, &s, um(-9)), "9 µm starts, either sign");
        assert!(held(&mut d, &s, um(5)), "keeps moving above the 3 µm stop");
        assert!(held(&mut d, &s, um(4)));
        assert!(!held(&mut d, &s, um(2)), "stops inside 3 µm");
        assert!(!held(&mut d, &s, um(6)), "does not restart below 8 µm");
    }

    #[test]
    fn test_default_moves_smallest_article_step() {
        // §V.C: 0.0000254 m steps settle in < 2 s; the default starts on them, after the
        // filter has risen past 8 µm (25.4 · (1 − 0.75²) = 11.1 µm) and three scans of
        // persistence.
        let s = DeadbandSettings::DEFAULT;
        let mut d = Deadband::default();
        held(&mut d, &s, Metres::ZERO);
        let started = (1..=20).find(|_| held(&mut d, &s, Metres::from_f64(0.0000254)));
        assert_eq!(
            started,
            Some(4),
            "beyond 8 µm from the 2nd scan, on for the 3rd"
        );
    }

    #[test]
    fn test_a_start_must_persist() {
        let s = DeadbandSettings {
            filter_shift: 0,
            ..DeadbandSettings::DEFAULT
        };
        let mut d = Deadband::default();
        assert!(!held(&mut d, &s, um(30)));
        assert!(!held(&mut d, &s, um(30)));
        assert!(
            !held(&mut d, &s, um(5)),
            "one scan back inside: the count restarts"
        );
        assert!(!held(&mut d, &s, um(30)));
        assert!(!held(&mut d, &s, um(30)));
        assert!(held(&mut d, &s, um(30)), "the third scan in a row starts");
    }

    #[test]
    fn test_a_noise_spike_does_not_start_the_jack() {
        // A single 40 µm reading (16 σ of the 2.5 µm noise the default allows) is a quarter
        // of that through the k = 2 filter, 10 µm: past the start for one scan, and back
        // inside (7.5 µm) before it could persist three.
        let s = DeadbandSettings::DEFAULT;
        let mut d = Deadband::default();
        held(&mut d, &s, Metres::ZERO);
        assert!(!held(&mut d, &s, um(40)));
        for _ in 0..10 {
            assert!(!held(&mut d, &s, Metres::ZERO));
        }
    }

    #[test]
    fn test_the_filter_reaches_its_input_exactly() {
        let mut f = LowPass::default();
        f.step(0, 6);
        let y = (0..2_000).map(|_| f.step(3, 6)).last();
        assert_eq!(y, Some(3), "no stall a few LSB short");
        assert_eq!(f.step(-5, 0), -5, "shift 0 is the input");
        assert_eq!(f.step(i32::MIN, 0), -(1 << 22), "clamped to ±0.25 m");
        assert_eq!(
            f.step(i32::MAX, 0),
            (1 << 22) - 1,
            "one extreme to the other: no overflow"
        );
        assert_eq!(f.step(i32::MIN, 0), -(1 << 22));
    }

    #[test]
    fn test_thresholds_are_checked_against_the_noise() {
        let mut s = DeadbandSettings::DEFAULT;
        s.noise_sigma_m = Metres::from_f64(2.6e-6);
        assert!(
            s.clear_of_noise(),
            "k = 2: σ_f = 0.98 µm, 3σ_f = 2.95 µm ≤ 3 µm"
        );
        s.noise_sigma_m = Metres::from_f64(2.7e-6);
        assert!(!s.clear_of_noise(), "3σ_f = 3.06 µm > the 3 µm stop");
        s.filter_shift = 4;
        assert!(s.clear_of_noise(), "a longer filter makes room");
        let narrow = DeadbandSettings {
            start_m: um(4),
            noise_sigma_m: Metres::from_f64(1.5e-6),
            ..DeadbandSettings::DEFAULT
        };
        assert!(
            !narrow.clear_of_noise(),
            "1 µm of hysteresis < 3σ_f = 1.7 µm"
        );
        let wider = DeadbandSettings {
            start_m: um(5),
            ..narrow
        };
        assert!(wider.clear_of_noise(), "2 µm ≥ 1.7 µm");
    }

    #[test]
    fn test_a_moving_target_is_followed_inside_the_deadband() {
        let s = DeadbandSettings::DEFAULT;
        let f = ff();
        let mut d = Deadband::default();
        let fast = MetresPerSecond::from_f64(25e-6);
        assert!(
            d.update(&s, &f, um(1), fast),
            "a tracking jack starts at any error"
        );
        assert!(
            d.update(&s, &f, um(0), fast),
            "and does not stop inside the stop"
        );
        assert!(
            !d.update(&s, &f, um(4), MetresPerSecond::ZERO),
            "the target stopped: the deadband holds it"
        );
        assert!(!held(&mut d, &s, um(19)));
    }

    #[test]
    fn test_tracking_has_hysteresis_on_the_filtered_speed() {
        let s = DeadbandSettings::DEFAULT;
        let f = ff(); // 0.1 µm/s = 2 LSB of 0.0596 µm/s, filter shift 6
        assert_eq!(f.tracking_speed_m_per_s.to_bits(), 2);
        let lsb = |n: i32| MetresPerSecond::DELTA * n;
        let mut d = Deadband::default();
        // a target creeping at 0.1 µm/s whose 1 s secant reads 1 or 3 LSB (0.06 / 0.18
        // µm/s) scan by scan is not tracked: 1.67 LSB on average
        for i in 0..500 {
            let q = if i % 3 == 0 { lsb(3) } else { lsb(1) };
            assert!(!d.update(&s, &f, um(1), q), "scan {i}");
        }
        // above the tracking speed it is, and stays tracked down to half of it
        let on = (0..500).find(|_| d.update(&s, &f, um(1), lsb(3)));
        assert!(on.is_some_and(|n| n > 10), "after the filter rose: {on:?}");
        for i in 0..500 {
            assert!(d.update(&s, &f, um(1), lsb(2)), "scan {i}: above 1 LSB");
        }
        let off = (0..1000).find(|_| !d.update(&s, &f, um(1), lsb(1)));
        assert!(
            off.is_some(),
            "at half the tracking speed it stops tracking"
        );
        assert!(!d.is_tracking());
        // no feed-forward at all forgets the filtered speed: a fast target, then none, then a
        // creeping one is not tracked on the fast one's memory
        for _ in 0..200 {
            d.update(&s, &f, um(1), lsb(1000));
        }
        assert!(d.is_tracking());
        assert!(!d.update(&s, &f, um(1), MetresPerSecond::ZERO));
        assert!(
            !d.update(&s, &f, um(1), lsb(1)),
            "the filter restarted from 0"
        );
    }

    #[test]
    fn test_article_deadband_ignores_small_steps() {
        let s = DeadbandSettings::ARTICLE;
        let mut d = Deadband::default();
        for step_m in [0.0000254, 0.000254, 0.001] {
            assert!(
                !held(&mut d, &s, Metres::from_f64(step_m)),
                "{step_m} m never moves"
            );
        }
        // The 2.54 mm step moves, and stops as soon as the error is back within 1.27 mm.
        assert!(held(&mut d, &s, Metres::from_f64(0.00254)));
        assert!(held(&mut d, &s, Metres::from_f64(0.0013)));
        assert!(!held(&mut d, &s, Metres::from_f64(0.00127)));
    }
}
