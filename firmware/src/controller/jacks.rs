//! Scan step 6: the six jacks, each a deadband and a P loop with the table's feed-forward
//! ([`JackState`]) writing its DAC word.

use super::Controller;
use crate::deadband::Deadband;
use crate::image::LimitSwitches;
use crate::interlocks::{ProgressMonitor, StuckDetector};
use crate::position_loop::{Inhibit, PositionLoop};
use crate::units::{Metres, MetresPerSecond};

/// Run state of one linear jack.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct JackState {
    /// Measured position \[m] (held at the last good value while the transducer is faulty).
    pub measured_m: Metres,
    /// Measured position of the previous scan \[m].
    pub prev_measured_m: Metres,
    /// Target \[m].
    pub target_m: Metres,
    /// Transducer reading valid this scan.
    pub valid: bool,
    /// Directional inhibit this scan.
    pub inhibit: Inhibit,
    /// Jog speed (manual mode) [m/s].
    pub jog_m_per_s: MetresPerSecond,
    /// The table's feed-forward this scan [m/s] (zero unless auto follows a command).
    pub feed_forward_m_per_s: MetresPerSecond,
    /// DAC word written this scan.
    pub dac: i16,
    pub(super) deadband: Deadband,
    pub(super) pos_loop: PositionLoop,
    pub(super) stuck: StuckDetector,
    pub(super) progress: ProgressMonitor,
    pub(super) prev_limits: LimitSwitches,
}

impl JackState {
    /// Target − measured \[m].
    pub fn error_m(&self) -> Metres {
        self.target_m - self.measured_m
    }

    /// The reference the loop follows this scan \[m].
    pub fn reference_m(&self) -> Metres {
        self.target_m
    }

    /// The deadband's state: true while moving to the target.
    pub fn moving(&self) -> bool {
        self.deadband.is_moving()
    }

    /// Speed demand of this scan [m/s].
    pub fn speed_m_per_s(&self) -> MetresPerSecond {
        self.pos_loop.speed_m_per_s()
    }

    /// Drives off or safe state: demand and deadband reset, DAC word 0.
    pub(super) fn stop(&mut self) {
        self.pos_loop.reset();
        self.deadband.reset();
        self.dac = 0;
    }
}

impl Controller {
    /// Step 6, each jack: deadband → P loop (speed and acceleration limits, directional
    /// inhibit) → DAC word; all stopped while the drives are disabled.
    pub(super) fn run_jacks(&mut self, enabled: bool) {
        let db = self.settings.deadband;
        let tracking_speed = self.settings.feed_forward.tracking_speed_m_per_s;
        for j in self.jacks.iter_mut() {
            if !enabled {
                j.stop();
                continue;
            }
            let e = j.error_m();
            let ff = j.feed_forward_m_per_s;
            let drive = j.deadband.update(&db, e, ff.abs() > tracking_speed);
            let v = j.pos_loop.step(&self.gains, e, ff, drive, j.inhibit);
            j.dac = self.gains.dac_word(v);
        }
    }
}
