//! Scan step 6: the six jacks, each a deadband, a holding brake and a P loop with the table's
//! feed-forward ([`JackState`]) writing its DAC word.

use super::Controller;
use crate::brake::{Brake, BrakePhase};
use crate::deadband::Deadband;
use crate::image::LimitSwitches;
use crate::interlocks::{ProgressMonitor, ResolverCheck, StuckDetector};
use crate::position_loop::{Inhibit, PositionLoop};
use crate::units::{Metres, MetresPerSecond};

/// Run state of one linear jack.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct JackState {
    /// Measured position \[m] (held at the last good value while the transducer is faulty).
    pub measured_m: Metres,
    /// Measured position of the previous scan \[m].
    pub prev_measured_m: Metres,
    /// Target \[m]: where the mode's logic wants the jack (`controller::setpoints`).
    pub target_m: Metres,
    /// The axis reference \[m]: the point on the way to the target that the loop follows
    /// this scan ([`super::reference`]).
    pub(super) reference_m: Metres,
    /// The reference's step this scan \[m], taken after the loop in a profiled move; after a
    /// target taken at once, the jump the reference made (already taken). Either way its sign
    /// is the direction the next scan's reversal test judges ([`super::reference`]).
    pub(super) reference_step_m: Metres,
    /// Transducer reading valid this scan.
    pub valid: bool,
    /// Directional inhibit this scan.
    pub inhibit: Inhibit,
    /// Jog speed (manual mode) [m/s].
    pub jog_m_per_s: MetresPerSecond,
    /// The table's feed-forward this scan [m/s] (zero unless auto follows a command): the
    /// target's speed, which the deadband's tracking rule judges.
    pub feed_forward_m_per_s: MetresPerSecond,
    /// The feed-forward the loop adds this scan [m/s]: the reference's speed while the axis
    /// reference is on its way, else the table's ([`super::reference`]).
    pub(super) loop_feed_forward_m_per_s: MetresPerSecond,
    /// DAC word written this scan.
    pub dac: i16,
    pub(super) deadband: Deadband,
    pub(super) brake: Brake,
    pub(super) pos_loop: PositionLoop,
    pub(super) stuck: StuckDetector,
    pub(super) progress: ProgressMonitor,
    pub(super) resolver: ResolverCheck,
    pub(super) prev_limits: LimitSwitches,
}

impl JackState {
    /// Target − measured \[m]: the way still to go (the deadband's decision, the status's
    /// error, `IN_POSITION`).
    pub fn error_m(&self) -> Metres {
        self.target_m - self.measured_m
    }

    /// The reference the loop follows this scan \[m].
    pub fn reference_m(&self) -> Metres {
        self.reference_m
    }

    /// Reference − measured \[m]: the following error the P loop and the relative skew
    /// check judge.
    pub fn following_m(&self) -> Metres {
        self.reference_m - self.measured_m
    }

    /// Target and reference where the jack is: a hold that asks no motion.
    pub(super) fn hold_at_measured(&mut self) {
        self.target_m = self.measured_m;
        self.reference_m = self.measured_m;
    }

    /// The deadband's state: true while moving to the target.
    pub fn moving(&self) -> bool {
        self.deadband.is_moving()
    }

    /// The brake's phase (set, releasing, released).
    pub fn brake(&self) -> BrakePhase {
        self.brake.phase()
    }

    /// Speed demand of this scan [m/s].
    pub fn speed_m_per_s(&self) -> MetresPerSecond {
        self.pos_loop.speed_m_per_s()
    }

    /// Drives off or safe state: demand and deadband reset, brake set, DAC word 0.
    pub(super) fn stop(&mut self) {
        self.pos_loop.reset();
        self.deadband.reset();
        self.brake.set_now();
        self.dac = 0;
    }
}

impl Controller {
    /// Step 6, each jack: deadband → brake (released before the loop may drive, set once
    /// the jack has rested) → P loop (speed and acceleration limits, directional inhibit) →
    /// DAC word; all stopped, brakes set, while the drives are disabled.
    pub(super) fn run_jacks(&mut self, enabled: bool) {
        let (db, ff_settings) = (self.settings.deadband, self.settings.feed_forward);
        for j in self.jacks.iter_mut() {
            if !enabled {
                j.stop();
                continue;
            }
            // The deadband judges the way to the target, the loop follows the reference.
            let ff = j.feed_forward_m_per_s;
            let wanted = j.deadband.update(&db, &ff_settings, j.error_m(), ff);
            let still = j.pos_loop.speed_m_per_s() == MetresPerSecond::ZERO;
            let free = j.brake.update(&self.brake_timing, wanted || !still);
            let v = j.pos_loop.step(
                &self.gains,
                j.following_m(),
                j.loop_feed_forward_m_per_s,
                wanted && free,
                j.inhibit,
            );
            j.dac = if free { self.gains.dac_word(v) } else { 0 };
        }
    }
}
