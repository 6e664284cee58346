//! Scan step 5b: one reference per axis, so that the jacks of an axis move together.
//!
//! The mode's logic sets each jack's target ([`super::setpoints`]); the loop follows its
//! *reference*, which this step moves towards the target along a speed profile of the axis.
//! Per axis (x; y1, y2; z1, z2, z3), once a scan:
//!
//! - the axis's distance `D` is the largest `|target − reference|` of its jacks;
//! - its speed `v` rises by Table 1's acceleration step `a·T` per scan, to the speed limit,
//!   while the braking curve (`v² ≤ 2·a·(D − v·T)`) allows the faster speed, and else falls
//!   by `a·T` (near the curve it so alternates, within the acceleration limit either way),
//!   so that a jack following with the feed-forward stops on its target without an
//!   overshoot; a moving reference keeps at least `a·T` (0.5 mm/s by default), so it arrives;
//! - a reversal (a target now behind its reference's last move, a profiled step or a target
//!   taken at once) restarts `v` from zero; a jack inhibited
//!   in the direction it should go (a pre-limit, a soft limit), or one that is to move but
//!   whose brake is still releasing, holds the whole axis's reference: the axis starts and
//!   stops together;
//! - `v` is cut while a jack of the axis lags: with `lag` the largest `|reference − measured|`
//!   of the axis (valid transducers only), `v ≤ 2·v_max − Kp·lag`. So `v` is not cut while
//!   every jack is within the P loop's saturation lag `v_max/Kp` (0.127 mm by default), and is
//!   zero once one lags by twice it: the reference waits for its slowest jack, as the jog's
//!   lead cap does (a jack held by its brake until the release delay has passed, or one
//!   slower than its fellows);
//! - if `Kp·D ≤ v_max` (0.127 mm by default) every reference takes its target at once, and
//!   `v` becomes the speed it took, `D/T` (at most `v'`, one acceleration step up): the P loop
//!   does not saturate, so the jacks of the axis close their errors in proportion by
//!   themselves (and its directional inhibits act on their own). That is the article's step response of §V.C, the last 0.127 mm of every
//!   move, and tracking: a target moving at up to 6.35 mm/s is followed scan by scan, as
//!   without the reference (the loop's feed-forward is then the table's). Only if that P
//!   demand can stop within `D` (`(Kp·D)² ≤ 2·a·D`; by default always, `2·a/Kp² = 0.5 mm`),
//!   so that under a low acceleration limit the reference brakes first;
//! - otherwise every jack's reference moves by `v·T·d/D` (`d` its own `target − reference`;
//!   a quotient only for a jack whose `|d|` is not `D`) at the end of the scan (the loop
//!   compares the measurement with the reference of the scan's start), and the loop's
//!   feed-forward is that speed, `v·d/D`, times the feed-forward gain (0: the article's pure P loop; the deadband still judges the target's
//!   own speed, the table's).
//!   All jacks of the axis arrive in the same scan (the step that would pass the target takes
//!   it), and on the way their commanded skew is a blend of the skews at the start and at the
//!   end: never more than the larger of the two.

use super::{Controller, JackState};
use crate::brake::BrakeTiming;
use crate::image::{JACKS, X_JACKS, Y_JACKS, Z_JACKS};
use crate::position_loop::LoopGains;
use crate::units::{Metres, MetresPerSecond, MetresPerSecondSquared, Ratio, ScanPeriod};

// `advance_references` splits the jacks as 1 + 2 + 3: the axes' channel ranges.
const _: () = assert!(
    X_JACKS.start == 0
        && X_JACKS.end == Y_JACKS.start
        && Y_JACKS.end - Y_JACKS.start == 2
        && Y_JACKS.end == Z_JACKS.start
        && Z_JACKS.end == JACKS
        && JACKS - Z_JACKS.start == 3
);

impl Controller {
    /// Step 5b: every axis's reference one scan nearer its targets (see the module docs).
    pub(super) fn advance_references(&mut self) {
        let profile = AxisProfile {
            gains: &self.gains,
            accel: self.settings.position_loop.accel_limit_m_per_s2,
            period: self.period,
            gain: self.settings.feed_forward.gain,
            brakes: &self.brake_timing,
        };
        // The axes as arrays (x; y1, y2; z1, z2, z3): the loops of `axis`, run every scan,
        // have a fixed length the compiler unrolls (over slices: ~200 more instructions in
        // the mean scan, measured). The profiled step, `advance`, stays one copy over a
        // slice: three unrolled copies cost 1.6 KB more flash for ~15 instructions.
        let [vx, vy, vz] = &mut self.axis_speeds_m_per_s;
        let [sx, sy, sz] = &mut self.references_stepped;
        if let Some((x, y, z)) = axes(&mut self.jacks) {
            *sx = profile.axis(x, vx);
            *sy = profile.axis(y, vy);
            *sz = profile.axis(z, vz);
        }
    }

    /// After the loops: the references of the axes that stepped take this scan's step (kept
    /// until the next scan, to see a reversal), so that the loop compared the measurement
    /// with the reference of the same instant, the start of the scan, and its feed-forward
    /// carries the jack along the step. An axis whose targets were taken at once already
    /// stands on them (its `reference_step_m` is that jump, for the reversal test alone).
    pub(super) fn end_references(&mut self) {
        let take = |jacks: &mut [JackState], stepped: bool| {
            if stepped {
                for j in jacks.iter_mut() {
                    j.reference_m = j.reference_m + j.reference_step_m;
                }
            }
        };
        let [sx, sy, sz] = self.references_stepped;
        if let Some((x, y, z)) = axes(&mut self.jacks) {
            take(x, sx);
            take(y, sy);
            take(z, sz);
        }
    }
}

/// The jacks as their axes, x; y1, y2; z1, z2, z3 (always `Some`: the split is asserted
/// above).
fn axes(
    jacks: &mut [JackState; JACKS],
) -> Option<(
    &mut [JackState; 1],
    &mut [JackState; 2],
    &mut [JackState; 3],
)> {
    let (x, rest) = jacks.split_first_chunk_mut::<1>()?;
    let (y, rest) = rest.split_first_chunk_mut::<2>()?;
    Some((x, y, rest.first_chunk_mut::<3>()?))
}

/// What one axis's profiled move needs of the settings.
struct AxisProfile<'a> {
    gains: &'a LoopGains,
    accel: MetresPerSecondSquared,
    period: ScanPeriod,
    gain: Ratio,
    brakes: &'a BrakeTiming,
}

impl AxisProfile<'_> {
    /// One scan of one axis (see the module docs); true when its reference steps (a
    /// profiled move), false when its targets are taken at once.
    fn axis<const N: usize>(
        &self,
        jacks: &mut [JackState; N],
        speed: &mut MetresPerSecond,
    ) -> bool {
        let g = self.gains;
        let mut distance = Metres::ZERO;
        for j in jacks.iter_mut() {
            j.loop_feed_forward_m_per_s = j.feed_forward_m_per_s;
            distance = distance.max((j.target_m - j.reference_m).abs());
        }
        // So near that the P loop alone neither saturates (`Kp·D ≤ v_max`: the jacks of
        // the axis then close their errors in proportion) nor asks more than it can stop
        // from within `D`: taken, at the speed it took (a tracking target, scan by scan).
        let p_demand = distance * g.kp_per_s;
        if p_demand <= g.speed_limit_m_per_s && p_demand.stops_within(self.accel, distance) {
            for j in jacks.iter_mut() {
                // its sign, for the next scan's reversal test (already taken: this axis
                // did not step, so `end_references` leaves it)
                j.reference_step_m = j.target_m - j.reference_m;
                j.reference_m = j.target_m;
            }
            *speed = (distance * g.scans_per_s).min(g.speed_limit_m_per_s);
            return false;
        }
        self.advance(jacks, speed, distance);
        true
    }

    /// One scan of a move `distance` (beyond the P loop's own range) long: the axis's speed,
    /// and every jack's step and feed-forward (see the module docs).
    fn advance(&self, jacks: &mut [JackState], speed: &mut MetresPerSecond, distance: Metres) {
        let g = self.gains;
        let (mut lag, mut reversed, mut blocked) = (Metres::ZERO, false, false);
        let zero = Metres::ZERO;
        for j in jacks.iter() {
            let (d, last) = (j.target_m - j.reference_m, j.reference_step_m);
            reversed |= (d > zero && last < zero) || (d < zero && last > zero);
            blocked |= (d > zero && j.inhibit.positive)
                || (d < zero && j.inhibit.negative)
                || (j.deadband.is_moving() && j.brake.holds_this_scan(self.brakes));
            if j.valid {
                lag = lag.max(j.following_m().abs());
            }
        }
        if reversed {
            *speed = MetresPerSecond::ZERO;
        }
        let braking =
            |v: MetresPerSecond| v.stops_within(self.accel, distance - self.period.travel(v));
        let v_max = g.speed_limit_m_per_s;
        let cap = (v_max + v_max - lag * g.kp_per_s)
            .max(MetresPerSecond::ZERO)
            .min(v_max);
        let up = (*speed + g.speed_step_m_per_s).min(cap);
        let v = if blocked {
            MetresPerSecond::ZERO
        } else if braking(up) {
            up
        } else {
            (*speed - g.speed_step_m_per_s)
                .max(g.speed_step_m_per_s)
                .min(cap)
        };
        let step = self.period.travel(v);
        if step >= distance {
            for j in jacks.iter_mut() {
                j.reference_m = j.target_m;
                j.reference_step_m = zero;
            }
            *speed = MetresPerSecond::ZERO;
            return;
        }
        *speed = v;
        for j in jacks.iter_mut() {
            let d = j.target_m - j.reference_m;
            // Jacks that go the whole way (all of them when the axis moves as one, the usual
            // case) need no quotient and no product: a share of ±1 gives ±step and ±v bit
            // for bit.
            let (step_j, v_j) = if d == distance {
                (step, v)
            } else if d == -distance {
                (-step, -v)
            } else {
                let share = d.ratio_to(distance).unwrap_or(Ratio::ZERO);
                (step * share, v * share)
            };
            j.reference_step_m = step_j;
            j.loop_feed_forward_m_per_s = v_j * self.gain;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::settings::Settings;

    /// A controller whose z axis is on a profiled move downwards at 0.5 mm/s (Table 1's
    /// speed limit is 1.27): every z reference at 0 and measured there (no lag), last scan's
    /// step −10 µm, z2 and z3 aimed 5 mm below; z1's target is `z1_target_m` and its last
    /// step `z1_last_m`.
    fn z_axis_moving_down(z1_target_m: f64, z1_last_m: f64) -> Controller {
        let mut c = Controller::new(Settings::default()).unwrap();
        c.axis_speeds_m_per_s[2] = MetresPerSecond::from_f64(0.5e-3);
        for (k, j) in c.jacks.iter_mut().enumerate().skip(Z_JACKS.start) {
            let (target, last) = if k == Z_JACKS.start {
                (z1_target_m, z1_last_m)
            } else {
                (-5e-3, -10e-6)
            };
            j.target_m = Metres::from_f64(target);
            j.reference_step_m = Metres::from_f64(last);
        }
        c
    }

    /// The reversal rule of the module docs, at its edges: a jack whose target is exactly its
    /// reference has arrived, it does not go back; one that stood still (a share of 0) and is
    /// now sent either way had no direction to reverse. Either way its fellows' move goes on
    /// one acceleration step faster. (Counting either as a reversal restarts the whole axis
    /// from zero whenever one jack of it arrives first or joins late.)
    #[test]
    fn a_jack_arriving_on_its_target_or_joining_the_move_is_no_reversal_of_its_axis() {
        for (target, last) in [(0.0, -10e-6), (0.0, 10e-6), (1e-3, 0.0), (-1e-3, 0.0)] {
            let mut c = z_axis_moving_down(target, last);
            let up = c.axis_speeds_m_per_s[2] + c.gains.speed_step_m_per_s;
            c.advance_references();
            assert_eq!(
                c.axis_speeds_m_per_s[2], up,
                "z1 aimed {target} m after a step of {last} m"
            );
        }
    }

    /// And a jack whose target is now behind its last step, by however little, is one: the
    /// axis restarts from zero (one acceleration step this scan).
    #[test]
    fn a_jack_whose_target_is_behind_its_last_step_restarts_its_axis() {
        for (target, last) in [(1e-6, -10e-6), (-1e-6, 10e-6)] {
            let mut c = z_axis_moving_down(target, last);
            c.advance_references();
            assert_eq!(
                c.axis_speeds_m_per_s[2], c.gains.speed_step_m_per_s,
                "z1 aimed {target} m after a step of {last} m"
            );
        }
    }

    /// A controller whose z axis, standing at +20 mm, followed a target `first_m` (±10 µm)
    /// away in the last scan (taken at once: the P loop's own range, the axis at the speed
    /// it took, ~0.5 mm/s), every z jack then aimed `then_m` from where that left its
    /// reference: one more scan. The controller, and the axis's speed after the hand-over.
    fn z_axis_after_a_hand_over(first_m: f64, then_m: f64) -> (Controller, MetresPerSecond) {
        let mut c = Controller::new(Settings::default()).unwrap();
        let at = Metres::from_f64(20e-3);
        for j in c.jacks.iter_mut().skip(Z_JACKS.start) {
            (j.reference_m, j.measured_m) = (at, at);
            j.target_m = at + Metres::from_f64(first_m);
        }
        c.advance_references();
        let took = c.axis_speeds_m_per_s[2];
        assert!((took.to_f64() - 0.5e-3).abs() < 1e-6, "{took:?}");
        for j in c.jacks.iter_mut().skip(Z_JACKS.start) {
            j.target_m = j.reference_m + Metres::from_f64(then_m);
        }
        c.advance_references();
        (c, took)
    }

    /// A target that runs on beyond the P loop's range (a step command while tracking) is
    /// a profiled move that starts at the speed the axis had: one acceleration step faster,
    /// not from rest.
    #[test]
    fn a_move_on_from_a_hand_over_keeps_the_speed_the_axis_had() {
        for (first, then) in [(10e-6, 5e-3), (-10e-6, -5e-3)] {
            let (c, took) = z_axis_after_a_hand_over(first, then);
            assert_eq!(
                c.axis_speeds_m_per_s[2],
                took + c.gains.speed_step_m_per_s,
                "{first} m, then {then} m"
            );
        }
    }

    /// A target that turns back after a hand-over is a reversal like any other: the axis
    /// restarts from rest.
    #[test]
    fn a_move_back_from_a_hand_over_restarts_from_rest() {
        for (first, then) in [(10e-6, -5e-3), (-10e-6, 5e-3)] {
            let (c, _) = z_axis_after_a_hand_over(first, then);
            assert_eq!(
                c.axis_speeds_m_per_s[2], c.gains.speed_step_m_per_s,
                "{first} m, then {then} m"
            );
        }
    }
}
