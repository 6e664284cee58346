//! Antenna elevation profiles for the scenarios, and the plan of a pass.
//!
//! A pass of a 70-m antenna: the elevation rises from the horizon limit to near zenith and
//! comes back down, at up to 0.25 deg/s (the elevation rate budget the brief gives for the 70-m
//! antenna). The built-in [`PassProfile`] follows a trapezoid: constant acceleration to the
//! cruise rate, cruise, constant deceleration; so elevation and its rate are continuous, as an
//! antenna's are. A user's own pass is a [`SampledProfile`]: elevation against time from a CSV
//! file (`t_s,elevation_deg`), linear between the samples. A [`PassPlan`] adds what the SRC
//! does during the pass: the feed cone at the start and the feed change (time and target).

use crate::report::{CsvError, CsvTable};

/// A rise-dwell-fall elevation pass.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PassProfile {
    /// Elevation at the start and end of the pass \[deg\].
    pub low_deg: f64,
    /// Highest elevation \[deg\].
    pub high_deg: f64,
    /// Cruise rate of the rise and the fall [deg/s].
    pub rate_deg_per_s: f64,
    /// Acceleration into and out of the cruise [deg/s²].
    pub accel_deg_per_s2: f64,
    /// Time at the low elevation before the rise starts \[s\].
    pub lead_in_s: f64,
    /// Time at the top between rise and fall \[s\].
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

    /// Duration of one ramp (rise or fall) \[s\].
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

    /// Duration of the whole pass \[s\].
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

    /// Elevation at time `t_s` from the start of the pass \[deg\].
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

    /// Time at the middle of the dwell at the top \[s\].
    pub fn top_middle_s(&self) -> f64 {
        self.lead_in_s + self.ramp_s() + 0.5 * self.dwell_s
    }
}

/// Fastest elevation rate a user profile may ask for [deg/s]: the 70-m antenna's elevation
/// rate budget, the cruise rate of [`PassProfile::TRACK`].
pub const MAX_ELEVATION_RATE_DEG_PER_S: f64 = 0.25;

/// Longest pass \[s\]: one day. Longer runs add nothing a day does not show and their CSV grows
/// without bound.
pub const MAX_PASS_S: f64 = 86_400.0;

/// Most samples in a profile file.
pub const MAX_PROFILE_POINTS: usize = 100_000;

/// Time before the focus error counts \[s\]: start-up, table download and the auto-mode request
/// take about 2 s; the default pass holds still for its 5 s lead-in.
pub const WINDOW_START_S: f64 = 5.0;

/// Elevation against time from samples, linear in between, held before the first and after
/// the last.
#[derive(Clone, Debug, PartialEq)]
pub struct SampledProfile {
    t_s: Vec<f64>,
    elevation_deg: Vec<f64>,
}

impl SampledProfile {
    /// Parse a profile CSV: header `t_s,elevation_deg`, `#` comments, times from 0 and
    /// strictly increasing, the last at most [`MAX_PASS_S`] and after [`WINDOW_START_S`],
    /// elevations in 0-90°, no segment faster than [`MAX_ELEVATION_RATE_DEG_PER_S`]. The error
    /// names the line.
    pub fn from_csv(text: &str) -> Result<Self, CsvError> {
        let t = CsvTable::parse(text, &[&["t_s"], &["elevation_deg"]])?;
        if t.rows.len() < 2 || t.rows.len() > MAX_PROFILE_POINTS {
            return Err(CsvError::file(format!(
                "{} samples; a profile needs 2 to {MAX_PROFILE_POINTS}",
                t.rows.len()
            )));
        }
        let mut out = SampledProfile {
            t_s: Vec::with_capacity(t.rows.len()),
            elevation_deg: Vec::with_capacity(t.rows.len()),
        };
        for (k, (line, row)) in t.rows.iter().enumerate() {
            let (time, el) = (row[0], row[1]);
            if k == 0 && time != 0.0 {
                return Err(CsvError::at(
                    *line,
                    format!("the first time is {time} s; start at 0"),
                ));
            }
            if !(0.0..=90.0).contains(&el) {
                return Err(CsvError::at(
                    *line,
                    format!("elevation {el} deg is outside 0-90 deg"),
                ));
            }
            if let (Some(&t0), Some(&e0)) = (out.t_s.last(), out.elevation_deg.last()) {
                if time <= t0 {
                    return Err(CsvError::at(
                        *line,
                        format!("time {time} s is not after the previous {t0} s"),
                    ));
                }
                let rate = (el - e0).abs() / (time - t0);
                if rate > MAX_ELEVATION_RATE_DEG_PER_S + 1e-9 {
                    return Err(CsvError::at(
                        *line,
                        format!(
                            "{rate:.3} deg/s from the previous sample is faster than the \
                             antenna's {MAX_ELEVATION_RATE_DEG_PER_S} deg/s"
                        ),
                    ));
                }
            }
            if time > MAX_PASS_S {
                return Err(CsvError::at(
                    *line,
                    format!("time {time} s is past {MAX_PASS_S} s (a day)"),
                ));
            }
            out.t_s.push(time);
            out.elevation_deg.push(el);
        }
        if out.duration_s() <= WINDOW_START_S {
            return Err(CsvError::file(format!(
                "the profile ends at {} s; it must last longer than the {WINDOW_START_S} s start-up",
                out.duration_s()
            )));
        }
        Ok(out)
    }

    /// Time of the last sample \[s\].
    pub fn duration_s(&self) -> f64 {
        self.t_s.last().copied().unwrap_or(0.0)
    }

    /// Elevation at `t_s` \[deg\].
    pub fn elevation_deg(&self, t_s: f64) -> f64 {
        let i = self.t_s.partition_point(|&t| t <= t_s);
        match (i.checked_sub(1), self.t_s.get(i)) {
            (None, _) => self.elevation_deg.first().copied().unwrap_or(0.0),
            (Some(k), None) => self.elevation_deg.get(k).copied().unwrap_or(0.0),
            (Some(k), Some(&t1)) => {
                let (t0, e0, e1) = (self.t_s[k], self.elevation_deg[k], self.elevation_deg[i]);
                e0 + (e1 - e0) * (t_s - t0) / (t1 - t0)
            }
        }
    }

    /// Time of the highest elevation (the first, if it is held) \[s\].
    pub fn top_s(&self) -> f64 {
        let mut best = (0.0, f64::NEG_INFINITY);
        for (&t, &e) in self.t_s.iter().zip(&self.elevation_deg) {
            if e > best.1 {
                best = (t, e);
            }
        }
        best.0
    }
}

/// The elevation the antenna follows during a pass.
#[derive(Clone, Debug, PartialEq)]
pub enum Elevation {
    /// The built-in rise-dwell-fall pass.
    Pass(PassProfile),
    /// A user's samples.
    Samples(SampledProfile),
}

impl Elevation {
    /// Elevation at `t_s` \[deg\].
    pub fn elevation_deg(&self, t_s: f64) -> f64 {
        match self {
            Elevation::Pass(p) => p.elevation_deg(t_s),
            Elevation::Samples(s) => s.elevation_deg(t_s),
        }
    }

    /// Duration \[s\].
    pub fn duration_s(&self) -> f64 {
        match self {
            Elevation::Pass(p) => p.duration_s(),
            Elevation::Samples(s) => s.duration_s(),
        }
    }
}

/// A feed change during the pass.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FeedChange {
    /// When the SRC selects the new feed \[s\].
    pub at_s: f64,
    /// The feed cone selected (1..=3).
    pub to: u8,
}

/// What happens during a pass: elevation, the feed cone at the start and the feed change.
#[derive(Clone, Debug, PartialEq)]
pub struct PassPlan {
    /// The elevation profile.
    pub elevation: Elevation,
    /// Feed cone at the start (1..=3).
    pub feed_start: u8,
    /// The feed change, if any.
    pub feed_change: Option<FeedChange>,
    /// Start of the focus-error measurement \[s\].
    pub window_start_s: f64,
    /// Named times of the pass (rise, top, fall), for plot markers.
    pub milestones: Vec<(f64, &'static str)>,
}

impl PassPlan {
    /// The default pass ([`PassProfile::TRACK`], stretched to `duration_s` if given): feed 1
    /// at the start, feed 2 selected at the top. `None` if `duration_s` is shorter than the
    /// pass at 0.25 deg/s or longer than [`MAX_PASS_S`].
    pub fn default_pass(duration_s: Option<f64>) -> Option<Self> {
        let profile = match duration_s {
            None => PassProfile::TRACK,
            Some(d) if d <= MAX_PASS_S => PassProfile::TRACK.stretched_to(d)?,
            Some(_) => return None,
        };
        let top = profile.lead_in_s + profile.ramp_s();
        Some(Self {
            elevation: Elevation::Pass(profile),
            feed_start: 1,
            feed_change: Some(FeedChange { at_s: top, to: 2 }),
            window_start_s: profile.lead_in_s,
            milestones: vec![
                (profile.lead_in_s, "rise"),
                (top, "top"),
                (top + profile.dwell_s, "fall"),
            ],
        })
    }

    /// A user's profile: feed 1 at the start, feed 2 selected at the highest elevation.
    pub fn from_samples(samples: SampledProfile) -> Self {
        let top = samples.top_s();
        Self {
            elevation: Elevation::Samples(samples),
            feed_start: 1,
            feed_change: Some(FeedChange { at_s: top, to: 2 }),
            window_start_s: WINDOW_START_S,
            milestones: vec![(top, "highest elevation")],
        }
    }

    /// Duration \[s\].
    pub fn duration_s(&self) -> f64 {
        self.elevation.duration_s()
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

#[cfg(test)]
mod sampled_tests {
    use super::*;

    #[test]
    fn sampled_profile_interpolates_and_refuses_bad_lines() {
        let p =
            SampledProfile::from_csv("# pass\nt_s,elevation_deg\n0,10\n10,10\n50,20\n").unwrap();
        assert_eq!(p.elevation_deg(30.0), 15.0);
        assert_eq!(p.elevation_deg(-1.0), 10.0);
        assert_eq!(p.elevation_deg(99.0), 20.0);
        assert_eq!(p.top_s(), 50.0);
        let e = SampledProfile::from_csv("t_s,elevation_deg\n0,10\n10,15\n").unwrap_err();
        assert_eq!(e.line, Some(3), "{e}");
        assert!(e.to_string().contains("0.25 deg/s"), "{e}");
        let e = SampledProfile::from_csv("t_s,elevation_deg\n0,10\n0,10\n").unwrap_err();
        assert_eq!(e.line, Some(3));
        let e = SampledProfile::from_csv("t_s,elevation_deg\n0,95\n10,95\n").unwrap_err();
        assert!(e.to_string().contains("0-90"), "{e}");
        let e = SampledProfile::from_csv("time,el\n0,10\n").unwrap_err();
        assert_eq!(e.line, Some(1));
    }

    #[test]
    fn default_plan_changes_feed_at_the_top() {
        let p = PassPlan::default_pass(None).unwrap();
        assert_eq!(p.feed_change.map(|f| f.at_s), Some(322.0));
        assert!(PassPlan::default_pass(Some(1e9)).is_none());
        assert!(PassPlan::default_pass(Some(10.0)).is_none());
    }
}
