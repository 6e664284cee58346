//! Antenna elevation profiles for the scenarios.
//!
//! A pass of a 70-m antenna: the elevation rises from the horizon limit to near zenith and
//! comes back down, at up to 0.25 deg/s (the elevation rate budget the brief gives for the 70-m
//! antenna). The rate follows a trapezoid: constant acceleration to the cruise rate, cruise,
//! constant deceleration; so elevation and its rate are continuous, as an antenna's are.

/// A rise-dwell-fall elevation pass.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PassProfile {
    /// Elevation at the start and end of the pass [deg].
    pub low_deg: f64,
    /// Highest elevation [deg].
    pub high_deg: f64,
    /// Cruise rate of the rise and the fall [deg/s].
    pub rate_deg_per_s: f64,
    /// Acceleration into and out of the cruise [deg/s²].
    pub accel_deg_per_s2: f64,
    /// Time at the low elevation before the rise starts [s].
    pub lead_in_s: f64,
    /// Time at the top between rise and fall [s].
    pub dwell_s: f64,
}

impl PassProfile {
    /// The default pass of `srp track`: 10° → 88° → 10° at 0.25 deg/s, 0.05 deg/s², 5 s
    /// lead-in, 60 s at the top (where the feed change happens).
    pub const TRACK: PassProfile = PassProfile {
        low_deg: 10.0,
        high_deg: 88.0,
        rate_deg_per_s: 0.25,
        accel_deg_per_s2: 0.05,
        lead_in_s: 5.0,
        dwell_s: 60.0,
    };

    /// Duration of one ramp (rise or fall) [s].
    pub fn ramp_s(&self) -> f64 {
        let d = (self.high_deg - self.low_deg).abs();
        let (v, a) = (self.rate_deg_per_s, self.accel_deg_per_s2);
        if v * v / a >= d {
            // Triangle: never reaches the cruise rate.
            2.0 * (d / a).sqrt()
        } else {
            d / v + v / a
        }
    }

    /// Duration of the whole pass [s].
    pub fn duration_s(&self) -> f64 {
        self.lead_in_s + 2.0 * self.ramp_s() + self.dwell_s
    }

    /// The same pass with the cruise rate chosen so that it lasts `duration_s` (never above
    /// this profile's rate; `None` if `duration_s` is too short even at that rate or the rate
    /// would be unreasonably small).
    pub fn stretched_to(&self, duration_s: f64) -> Option<PassProfile> {
        if !duration_s.is_finite() || duration_s < self.duration_s() - 1e-9 {
            return None;
        }
        // Bisection on the rate: the duration falls monotonically as the rate rises.
        let (mut lo, mut hi) = (1e-6, self.rate_deg_per_s);
        for _ in 0..100 {
            let mid = 0.5 * (lo + hi);
            let p = PassProfile {
                rate_deg_per_s: mid,
                ..*self
            };
            if p.duration_s() > duration_s {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        Some(PassProfile {
            rate_deg_per_s: hi,
            ..*self
        })
    }

    /// Distance covered `t` seconds into a ramp [deg] (0 ≤ t ≤ ramp_s).
    fn ramp_distance(&self, t: f64) -> f64 {
        let d = (self.high_deg - self.low_deg).abs();
        let a = self.accel_deg_per_s2;
        let total = self.ramp_s();
        let t = t.clamp(0.0, total);
        let v_peak = (self.rate_deg_per_s).min((a * d).sqrt());
        let t_acc = v_peak / a;
        if t <= t_acc {
            0.5 * a * t * t
        } else if t <= total - t_acc {
            0.5 * a * t_acc * t_acc + v_peak * (t - t_acc)
        } else {
            let tr = total - t;
            d - 0.5 * a * tr * tr
        }
    }

    /// Elevation at time `t_s` from the start of the pass [deg].
    pub fn elevation_deg(&self, t_s: f64) -> f64 {
        let ramp = self.ramp_s();
        let rise_start = self.lead_in_s;
        let fall_start = rise_start + ramp + self.dwell_s;
        let span = self.high_deg - self.low_deg;
        if t_s <= rise_start {
            self.low_deg
        } else if t_s <= rise_start + ramp {
            self.low_deg + span.signum() * self.ramp_distance(t_s - rise_start)
        } else if t_s <= fall_start {
            self.high_deg
        } else {
            self.high_deg - span.signum() * self.ramp_distance(t_s - fall_start)
        }
    }

    /// Time at the middle of the dwell at the top [s].
    pub fn top_middle_s(&self) -> f64 {
        self.lead_in_s + self.ramp_s() + 0.5 * self.dwell_s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn track_pass_is_continuous_and_within_rate() {
        let p = PassProfile::TRACK;
        let dt = 0.02;
        let n = (p.duration_s() / dt) as usize + 10;
        let mut prev = p.elevation_deg(0.0);
        let mut prev_rate = 0.0;
        let mut max_el: f64 = 0.0;
        for i in 1..n {
            let e = p.elevation_deg(i as f64 * dt);
            let rate = (e - prev) / dt;
            assert!(rate.abs() <= 0.25 + 1e-9, "rate {rate} at {i}");
            assert!((rate - prev_rate).abs() <= 0.05 * dt + 1e-9, "accel at {i}");
            max_el = max_el.max(e);
            prev = e;
            prev_rate = rate;
        }
        assert!((max_el - 88.0).abs() < 1e-9);
        assert!((p.elevation_deg(p.duration_s()) - 10.0).abs() < 1e-9);
        // 78° at 0.25 deg/s plus 5 s of ramps, twice, plus lead-in and dwell.
        assert!((p.duration_s() - (5.0 + 2.0 * (312.0 + 5.0) + 60.0)).abs() < 1e-9);
    }

    #[test]
    fn stretched_pass_lasts_what_was_asked() {
        let p = PassProfile::TRACK.stretched_to(2000.0).unwrap();
        assert!((p.duration_s() - 2000.0).abs() < 1e-6);
        assert!(p.rate_deg_per_s < 0.25);
        assert!(PassProfile::TRACK.stretched_to(100.0).is_none());
    }
}
