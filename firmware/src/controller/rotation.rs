//! Scan step 7: the rotation axis ([`RotationAxis`]): a commanded goal taken up in a tracking
//! mode, manual jogs, the profile and loop of [`crate::rotation`] and its two DAC words.

use super::Controller;
use crate::image::LimitSwitches;
use crate::interlocks::StuckDetector;
use crate::mode::Mode;
use crate::position_loop::Inhibit;
use crate::protocol::RotationCommand;
use crate::rotation::{route, Rotation, RotationGains};
use crate::units::{Degrees, DegreesPerSecond};

/// The axis counts as driven (for the stuck-encoder check) from this fraction of its speed
/// limit: 1/40, 0.1 deg/s at the 4 deg/s of Table 1 (20 encoder LSBs per scan).
const DRIVEN_FRACTION_OF_SPEED_LIMIT: i32 = 40;

/// Run state of the rotation axis, the counterpart of [`super::JackState`]: its gains, the
/// profile and loop, the encoder reading and its checks, the directional inhibit, a manual jog
/// and a commanded goal waiting for a tracking mode (the controller's accessors show the
/// profile and the measured angle).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) struct RotationAxis {
    pub(super) gains: RotationGains,
    /// Speed demand from which the axis counts as driven [deg/s].
    pub(super) driven_deg_per_s: DegreesPerSecond,
    /// Profile, loop and anti-backlash pair.
    pub(super) profile: Rotation,
    /// Measured angle \[deg] (held at the last good value while the encoder is faulty).
    pub(super) measured_deg: Degrees,
    /// Encoder reading valid this scan.
    pub(super) valid: bool,
    pub(super) stuck: StuckDetector,
    pub(super) prev_limits: LimitSwitches,
    /// Directional inhibit this scan.
    pub(super) inhibit: Inhibit,
    /// Jog speed (manual mode) [deg/s].
    pub(super) jog_deg_per_s: DegreesPerSecond,
    /// A commanded goal and its feed number (0 for a free angle), taken up by the next scan
    /// in a tracking mode.
    pub(super) pending: Option<(Degrees, u8)>,
}

impl RotationAxis {
    /// The axis at rest at 0°, nothing commanded.
    /// The profile speed above which the axis counts as driven.
    fn driven_deg_per_s(gains: &RotationGains) -> DegreesPerSecond {
        gains.settings().speed_limit_deg_per_s / DRIVEN_FRACTION_OF_SPEED_LIMIT
    }

    /// New gains (new settings), the run state kept.
    pub(super) fn set_gains(&mut self, gains: RotationGains) {
        self.driven_deg_per_s = Self::driven_deg_per_s(&gains);
        self.gains = gains;
    }

    pub(super) fn new(gains: RotationGains) -> Self {
        Self {
            driven_deg_per_s: Self::driven_deg_per_s(&gains),
            gains,
            profile: Rotation::default(),
            measured_deg: Degrees::ZERO,
            valid: false,
            stuck: StuckDetector::default(),
            prev_limits: LimitSwitches::empty(),
            inhibit: Inhibit::default(),
            jog_deg_per_s: DegreesPerSecond::ZERO,
            pending: None,
        }
    }

    /// The goal angle and feed number (1..=3, 0 for a free angle) of a rotation command.
    pub(super) fn goal(&self, r: &RotationCommand) -> (Degrees, u8) {
        match r {
            RotationCommand::Feed(cone) => (
                self.gains
                    .settings()
                    .feeds_deg
                    .get(cone.index())
                    .copied()
                    .unwrap_or(Degrees::ZERO),
                cone.number(),
            ),
            RotationCommand::AngleUdeg(u) => (Degrees::from_udeg(*u), 0),
        }
    }

    /// True when `goal` can be reached from the present profile position within the limits.
    pub(super) fn reachable(&self, goal: Degrees) -> bool {
        let s = self.gains.settings();
        route(self.profile.profile_deg(), goal, s.min_deg, s.max_deg).is_some()
    }
}

impl Controller {
    /// Step 7: a pending goal (auto, manual), a jog (manual), one profile and loop
    /// step; returns the DAC words of drives A and B (0, 0 while disabled).
    pub(super) fn run_rotation(&mut self, enabled: bool) -> (i16, i16) {
        let axis = &mut self.rotation;
        if !enabled {
            axis.profile.hold_at(axis.measured_deg);
            return (0, 0);
        }
        // Standby holds: a new rotation command waits for auto (manual ignores the stored one).
        let tracking = matches!(self.mode, Mode::Auto | Mode::Manual);
        if let Some((goal, feed)) = axis.pending.take_if(|_| tracking) {
            // Routed from where the profile is now (checked when the command was accepted).
            let _ = axis.profile.command(&axis.gains, goal, feed);
        }
        if self.mode == Mode::Manual && axis.jog_deg_per_s != DegreesPerSecond::ZERO {
            axis.profile.jog(&axis.gains, axis.jog_deg_per_s);
        }
        let out = axis
            .profile
            .step(&axis.gains, axis.measured_deg, axis.inhibit);
        (out.dac_a, out.dac_b)
    }
}
