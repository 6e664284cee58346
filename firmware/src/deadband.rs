//! Deadband with hysteresis on a jack's position error.
//!
//! The article (§II) says the SRDC drives a jack only when its error exceeds 0.00127 m, yet
//! Table 1 asks for 0.00005 m accuracy and §V.C settles 0.0000254 m steps: taken literally the
//! two contradict each other (a 25.4 µm step is 50 times smaller than the threshold and would
//! never move). The deadband is therefore a hysteresis pair ([`DeadbandSettings`]): a stopped
//! jack starts when `|error| > start`, a moving one stops when `|error| < stop`. The named
//! settings are [`DeadbandSettings::ARTICLE`] (1.27 mm, literal) and
//! [`DeadbandSettings::DEFAULT`] (20 µm / 5 µm), which meets the accuracy.
//!
//! The deadband holds a jack whose target stands still. While the target moves (the
//! feed-forward asks more than its tracking speed, [`crate::settings::FeedForwardSettings`])
//! the jack is driven whatever its error: stopping it would only restart it a little later,
//! once per `start/v` seconds, and leave up to `start` of error standing.

use crate::settings::DeadbandSettings;
use crate::units::Metres;

/// Run state of one jack's deadband.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Deadband {
    moving: bool,
}

impl Deadband {
    /// Feed this scan's error and whether the target is moving (`tracking`); returns true
    /// when the loop may drive the jack.
    pub fn update(&mut self, s: &DeadbandSettings, error_m: Metres, tracking: bool) -> bool {
        let e = error_m.abs();
        self.moving = if tracking {
            true
        } else if self.moving {
            // The literal article setting (start = stop) stops as soon as |e| ≤ 1.27 mm.
            e >= s.stop_m && !(s.stop_m == s.start_m && e <= s.start_m)
        } else {
            e > s.start_m
        };
        self.moving
    }

    /// True while the jack is inside its move (between start and stop).
    pub fn is_moving(&self) -> bool {
        self.moving
    }

    /// Forget the move (e.g. when the drives are disabled).
    pub fn reset(&mut self) {
        self.moving = false;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn um(v: i32) -> Metres {
        Metres::from_nm(v * 1_000)
    }

    #[test]
    fn test_stop_inside_deadband() {
        let s = DeadbandSettings::DEFAULT;
        let mut d = Deadband::default();
        assert!(
            !d.update(&s, um(19), false),
            "19 µm is inside the 20 µm start"
        );
        assert!(d.update(&s, um(-21), false), "21 µm starts, either sign");
        assert!(
            d.update(&s, um(10), false),
            "keeps moving above the 5 µm stop"
        );
        assert!(d.update(&s, um(6), false));
        assert!(!d.update(&s, um(4), false), "stops inside 5 µm");
        assert!(!d.update(&s, um(15), false), "does not restart below 20 µm");
    }

    #[test]
    fn test_default_moves_smallest_article_step() {
        // §V.C: 0.0000254 m steps settle in < 2 s; the default starts on them.
        let mut d = Deadband::default();
        assert!(d.update(
            &DeadbandSettings::DEFAULT,
            Metres::from_f64(0.0000254),
            false
        ));
    }

    #[test]
    fn test_a_moving_target_is_followed_inside_the_deadband() {
        let s = DeadbandSettings::DEFAULT;
        let mut d = Deadband::default();
        assert!(
            d.update(&s, um(1), true),
            "a tracking jack starts at any error"
        );
        assert!(
            d.update(&s, um(0), true),
            "and does not stop inside the stop threshold"
        );
        assert!(
            !d.update(&s, um(4), false),
            "the target stopped: the deadband holds it"
        );
        assert!(!d.update(&s, um(19), false));
    }

    #[test]
    fn test_article_deadband_ignores_small_steps() {
        let s = DeadbandSettings::ARTICLE;
        let mut d = Deadband::default();
        for step_m in [0.0000254, 0.000254, 0.001] {
            assert!(
                !d.update(&s, Metres::from_f64(step_m), false),
                "{step_m} m never moves"
            );
        }
        // The 2.54 mm step moves, and stops as soon as the error is back within 1.27 mm.
        assert!(d.update(&s, Metres::from_f64(0.00254), false));
        assert!(d.update(&s, Metres::from_f64(0.0013), false));
        assert!(!d.update(&s, Metres::from_f64(0.00127), false));
    }
}
