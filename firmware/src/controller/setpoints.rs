//! Scan step 5, and the mode changes that reset them: where each jack should be. Off and
//! fault follow the measured positions, standby holds, manual applies absolute commands and
//! jogs, auto tracks command + offset table; the measured pose is computed here too.

use super::Controller;
use crate::elevation::ElevationEstimate;
use crate::image::{Jack, JACKS};
use crate::interlocks::{Axes, Interlocks};
use crate::kinematics::{JackPositions, Pose};
use crate::mode::{self, Mode};
use crate::protocol::ELEVATION_MAX_UDEG;
use crate::table::Offsets;
use crate::units::{Degrees, DegreesPerSecond, Metres, MetresPerSecond};

impl Controller {
    /// Enter `next` (already allowed by [`mode::request`] or an acknowledge): targets and
    /// loops restart from where the axes are when the drives are enabled, jogs stop, a
    /// rotation command waits for auto. Entering manual from another mode holds every axis
    /// where it is (PROTOCOL.md §3): the jack targets become the measured positions (the
    /// position loop's acceleration limit brings a moving jack to rest), the rotation stops as
    /// soon as its acceleration limit allows, and `feed` is 0.
    pub(super) fn enter_mode(&mut self, next: Mode) {
        let was = mode::drives_enabled(self.mode);
        if mode::drives_enabled(next) && !was {
            for j in self.jacks.iter_mut() {
                j.hold_at_measured();
                j.stop();
            }
            self.rotation.profile.hold_at(self.rotation.measured_deg);
        }
        if next == Mode::Standby && was {
            for j in self.jacks.iter_mut() {
                j.hold_at_measured();
            }
        }
        match next {
            Mode::Auto => {
                self.rotation.pending = self.command.map(|c| self.rotation.goal(&c.rotation));
            }
            Mode::Manual => {
                self.rotation.pending = None;
                if self.mode != Mode::Manual {
                    for j in self.jacks.iter_mut() {
                        j.hold_at_measured();
                    }
                    self.rotation.profile.stop(&self.rotation.gains);
                }
            }
            _ => {}
        }
        for j in self.jacks.iter_mut() {
            j.jog_m_per_s = MetresPerSecond::ZERO;
        }
        self.rotation.jog_deg_per_s = DegreesPerSecond::ZERO;
        self.mode = next;
    }

    /// The jack targets of a pose, each clamped to its travel (`TARGET_CLAMPED` if one was),
    /// and their feed-forward towards `ahead`, where the pose will be in one second: the
    /// jacks' own speeds, the struts' lean included (none for a clamped target).
    pub(super) fn set_pose_targets(&mut self, p: Pose, ahead: Option<Pose>) {
        let targets = self.kin.jacks_from_pose(&p);
        let later = ahead.map_or(targets, |a| self.kin.jacks_from_pose(&a));
        let gain = self.settings.feed_forward.gain;
        let travel = self.settings.travel;
        let mut clamped = false;
        for (((j, t), a), jack) in self
            .jacks
            .iter_mut()
            .zip(targets.iter())
            .zip(later.iter())
            .zip(Jack::ALL)
        {
            let l = travel.for_jack(jack);
            let c = (*t).max(l.min_m).min(l.max_m);
            clamped |= c != *t;
            j.target_m = c;
            j.feed_forward_m_per_s = if c == *t {
                (*a - *t).per_second() * gain
            } else {
                MetresPerSecond::ZERO
            };
        }
        if clamped {
            self.interlocks
                .raise(Interlocks::TARGET_CLAMPED, Axes::empty());
        }
    }

    /// The table one second ahead along the pass at the measured rate (clamped to the
    /// table's 0-90°, ends held): the feed-forward's secant over `rate × 1 s` ≤ 0.5°, so that
    /// the change over that second is a speed without a division.
    fn table_ahead(&self, est: &ElevationEstimate) -> Option<Offsets> {
        let ahead_udeg = est
            .elevation_udeg
            .saturating_add(est.rate_udeg_per_s)
            .clamp(0, ELEVATION_MAX_UDEG);
        self.table
            .active()
            .offsets_near(Degrees::from_udeg(ahead_udeg), self.table_segment)
            .ok()
            .map(|(o, _)| o)
    }

    /// Step 5: this scan's targets by mode and their feed-forward, then the measured pose.
    pub(super) fn update_setpoints(&mut self, timed_out: bool) {
        for j in self.jacks.iter_mut() {
            j.feed_forward_m_per_s = MetresPerSecond::ZERO;
        }
        match self.mode {
            Mode::Off | Mode::Fault => {
                for j in self.jacks.iter_mut() {
                    j.hold_at_measured();
                }
            }
            Mode::Standby => {}
            Mode::Manual => {
                if timed_out {
                    for j in self.jacks.iter_mut() {
                        j.jog_m_per_s = MetresPerSecond::ZERO;
                    }
                    self.rotation.jog_deg_per_s = DegreesPerSecond::ZERO;
                }
                self.jog_targets();
            }
            Mode::Auto => {
                if self.command.is_some() && !timed_out {
                    let c = self.command_pose;
                    let o = self.offsets;
                    // the table one second ahead, looked up only here: auto alone uses it
                    let a = match (&self.elevation, self.offsets_live) {
                        (Some(est), true) => self.table_ahead(est).unwrap_or(o),
                        _ => o,
                    };
                    let at = |y: Metres, z: Metres| Pose {
                        y_m: c.y_m + y,
                        z_m: c.z_m + z,
                        ..c
                    };
                    self.set_pose_targets(at(o.y, o.z), Some(at(a.y, a.z)));
                }
                // Timed out: targets held where they are.
            }
        }
        let mut measured: JackPositions = [Metres::ZERO; JACKS];
        for (m, j) in measured.iter_mut().zip(self.jacks.iter()) {
            *m = j.measured_m;
        }
        self.pose = self.kin.pose_from_jacks(&measured);
    }

    /// Manual jogs move the targets by `v·T`, within travel, and never so that the commanded
    /// skew of an axis exceeds the skew tolerance: against every other jack of its axis the
    /// new target must be within the tolerance or no further than before. An axis already
    /// skewed further (a jack that ran on with its coupling broken) can so be jogged back, not
    /// further apart. Nor may a target run away from its jack: once the lead would exceed
    /// twice the P loop's saturation (`Kp·lead > 2·v_max`, 0.25 mm by default) it waits. A jog
    /// at the speed limit gives the loop no headroom, so a jack a little slower than nominal
    /// would otherwise fall behind without bound, into the skew trip.
    fn jog_targets(&mut self) {
        let travel = self.settings.travel;
        let tol = self.settings.tolerances.skew_m;
        let (kp, v_max) = (self.gains.kp_per_s, self.gains.speed_limit_m_per_s);
        for jack in Jack::ALL {
            let i = jack.index();
            let Some(j) = self.jacks.get(i) else { continue };
            if j.jog_m_per_s == MetresPerSecond::ZERO {
                continue;
            }
            let l = travel.for_jack(jack);
            let was = j.target_m;
            let t = (was + self.period.travel(j.jog_m_per_s))
                .max(l.min_m)
                .min(l.max_m);
            let lead = (t - j.measured_m).abs();
            let followed = lead * kp <= v_max + v_max || lead <= (was - j.measured_m).abs();
            let allowed = jack.axis_jacks().filter(|&k| k != i).all(|k| {
                self.jacks.get(k).is_none_or(|o| {
                    let d = (o.target_m - t).abs();
                    d <= tol || d <= (o.target_m - was).abs()
                })
            });
            if allowed && followed {
                if let Some(j) = self.jacks.get_mut(i) {
                    j.target_m = t;
                }
            }
        }
    }
}
