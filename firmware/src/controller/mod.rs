//! The scan: one call of [`Controller::step`] is one 20 ms PLC cycle of pure logic.
//!
//! `step` is a deterministic function of (run state, input image): no clock, no hardware, no
//! floats, no heap. [`crate::cabinet::Cabinet`] reads the devices into the image and writes the
//! output image back; the target self-test replays recorded images through `step` and compares
//! every output byte.
//!
//! Order within a scan, one room (file) per step:
//! 1. `inputs`: timing (watchdog gap, a stalled clock, overrun, cycle statistics);
//! 2. `inputs`: transducers and switches → positions; transducer, resolver, following,
//!    limit, drive, e-stop and skew checks;
//! 3. `links`: the elevation link, then the SRC link: every frame validated and answered (an
//!    accepted position command by the status, every other frame by an acknowledgement); a
//!    refused frame changes nothing; the SRC timeout;
//! 4. mode (here): any latched safety interlock forces `Fault` now;
//! 5. `setpoints` by mode (auto: command + offset table(elevation) → kinematics → jack
//!    targets; manual: jogs); `reference`: one reference per axis moves the jacks of the
//!    axis together towards their targets, waiting for the slowest;
//! 6. `jacks`: per jack, deadband → brake → P loop (speed and acceleration limits, directional
//!    inhibits) → DAC;
//! 7. `rotation`: profile, loop, anti-backlash pair;
//! 8. `outputs`: safe state if required, enables and brakes, the watchdog feed (withheld
//!    when the self-check failed);
//!    `status`: status and acknowledgements to the SRC.

mod inputs;
mod jacks;
mod links;
mod outputs;
mod reference;
mod rotation;
mod setpoints;
mod status;

pub use jacks::JackState;
pub use links::MAX_ACKS_PER_SCAN;

use crate::brake::BrakeTiming;
use crate::elevation::{ElevationEstimate, ElevationTracker};
use crate::image::{InputImage, OutputImage, JACKS};
use crate::interlocks::{InterlockState, ResolverLimits};
use crate::kinematics::{Kinematics, Pose};
use crate::mode::{self, Mode};
use crate::position_loop::LoopGains;
use crate::protocol::{
    Ack, AscDecoder, PositionCommand, SrcDecoder, TxSequence, DEFAULT_RESYNC_AFTER_US,
};
use crate::rotation::RotationGains;
use crate::settings::download::SettingsDownload;
use crate::settings::{DacGains, Settings, SettingsError};
use crate::stats::CycleStats;
use crate::table::{OffsetLimits, OffsetTable, Offsets, TableStore};
use crate::units::{Metres, MetresPerSecond, ScanPeriod};
use rotation::RotationAxis;

/// The SRDC controller: settings, derived constants and all run state.
#[derive(Debug)]
pub struct Controller {
    settings: Settings,
    gains: LoopGains,
    brake_timing: BrakeTiming,
    resolver_limits: ResolverLimits,
    kin: Kinematics,
    offset_limits: OffsetLimits,
    period: ScanPeriod,
    settings_download: SettingsDownload,
    /// Seq of a settings commit that passed its checks in an earlier frame and is applied and
    /// acknowledged before the next SRC frame, at the latest in the next scan (PROTOCOL.md §10).
    settings_commit_seq: Option<u16>,
    /// The settings in force came from a download (clear: the built-in defaults).
    settings_downloaded: bool,

    mode: Mode,
    interlocks: InterlockState,
    stats: CycleStats,
    src: SrcDecoder,
    asc: AscDecoder,
    tx_seq: TxSequence,
    tracker: ElevationTracker,
    elevation: Option<ElevationEstimate>,
    table: TableStore,

    first_scan: bool,
    prev_now_us: u32,
    /// This scan's time stamp equals the previous one's: the time base is dead.
    clock_stalled: bool,
    overrun_run: u8,
    jacks: [JackState; JACKS],
    /// The speed of each axis's reference (x, y, z), `reference`.
    axis_speeds_m_per_s: [MetresPerSecond; 3],
    /// Which axis references (x, y, z) take a profiled step this scan (`reference`).
    references_stepped: [bool; 3],
    rotation: RotationAxis,
    drives_all_ready: bool,

    command: Option<PositionCommand>,
    command_pose: Pose,
    /// When the last valid position command or jog arrived (`None`: neither yet).
    last_command_us: Option<u32>,
    offsets: Offsets,
    /// `offsets` were looked up this scan from a live elevation estimate and the table still
    /// active (clear: frozen, or a table message arrived since): only then does auto look
    /// the table up one second ahead for the feed-forward.
    offsets_live: bool,
    /// The table segment of `offsets` (`OffsetTable::offsets_near`'s guess for the next
    /// look-ups; any value is safe).
    table_segment: usize,
    elevation_udeg: i32,
    pose: Pose,
    src_rx_errors: u16,
    asc_rx_errors: u16,
    acks_dropped: u32,
    last_position_seq: Option<u16>,
    acks: heapless::Vec<Ack, MAX_ACKS_PER_SCAN>,
    out: OutputImage,
}

impl Controller {
    /// A controller in `Off`, with a flat (zero) offset table, or the settings' error.
    pub fn new(settings: Settings) -> Result<Self, SettingsError> {
        let Derived {
            gains,
            brake_timing,
            resolver_limits,
            rot_gains,
            kin,
            offset_limits,
            period,
        } = Derived::new(&settings)?;
        Ok(Self {
            gains,
            brake_timing,
            resolver_limits,
            kin,
            offset_limits,
            period,
            settings_download: SettingsDownload::default(),
            settings_commit_seq: None,
            settings_downloaded: false,
            mode: Mode::Off,
            interlocks: InterlockState::default(),
            stats: CycleStats::default(),
            src: SrcDecoder::new(DEFAULT_RESYNC_AFTER_US),
            asc: AscDecoder::new(DEFAULT_RESYNC_AFTER_US),
            tx_seq: TxSequence::starting_at(0),
            tracker: ElevationTracker::new(settings.elevation),
            elevation: None,
            table: TableStore::new(OffsetTable::flat()),
            first_scan: true,
            prev_now_us: 0,
            clock_stalled: false,
            overrun_run: 0,
            jacks: [JackState::default(); JACKS],
            axis_speeds_m_per_s: [MetresPerSecond::ZERO; 3],
            references_stepped: [false; 3],
            rotation: RotationAxis::new(rot_gains),
            drives_all_ready: false,
            command: None,
            command_pose: Pose::default(),
            last_command_us: None,
            offsets: Offsets {
                y: Metres::ZERO,
                z: Metres::ZERO,
            },
            offsets_live: false,
            table_segment: 0,
            elevation_udeg: 0,
            pose: Pose::default(),
            src_rx_errors: 0,
            asc_rx_errors: 0,
            acks_dropped: 0,
            last_position_seq: None,
            acks: heapless::Vec::new(),
            out: OutputImage::safe(),
            settings,
        })
    }

    /// One scan (see the module docs for the order).
    pub fn step(&mut self, input: &InputImage) -> &OutputImage {
        // `out.src_tx` keeps last scan's bytes until `send_status` writes over them.
        self.acks.clear();
        self.interlocks.begin_scan();

        // 1-2. Inputs.
        self.check_timing(input);
        self.read_jacks(input);
        self.read_rotation(input);
        self.check_cabinet(input);
        self.check_skew();

        // 3. Links.
        self.receive_elevation(input);
        self.receive_src(input);
        let timed_out = self.check_src_timeout(input.now_us);

        // 4. Mode.
        if self.interlocks.safe_state_required() {
            self.mode = Mode::Fault;
        }
        let enabled = mode::drives_enabled(self.mode);

        // 5-7. Setpoints, jacks, rotation.
        self.update_setpoints(timed_out);
        self.advance_references();
        self.run_jacks(enabled);
        self.end_references();
        let (rot_a, rot_b) = self.run_rotation(enabled);

        // 8. Outputs and status.
        self.write_outputs(enabled, rot_a, rot_b);
        self.send_status();
        self.first_scan = false;
        &self.out
    }
}

/// The constants a controller derives from its settings once, when they are given.
struct Derived {
    gains: LoopGains,
    brake_timing: BrakeTiming,
    resolver_limits: ResolverLimits,
    rot_gains: RotationGains,
    kin: Kinematics,
    offset_limits: OffsetLimits,
    period: ScanPeriod,
}

impl Derived {
    /// Validates `settings`, then derives.
    fn new(settings: &Settings) -> Result<Self, SettingsError> {
        let dac = settings.validated_gains()?;
        let period = settings
            .position_loop
            .scan_period()
            .ok_or(SettingsError::ScanPeriod)?;
        Self::derive(settings, &dac, period)
    }

    /// The constants of settings already validated, from the DAC gains their validation
    /// computed (a settings download validates them when it is committed,
    /// [`crate::settings::download`]): validation is not repeated. `period` is the settings'
    /// scan period (a download must keep the board's, so it passes the one in force and its
    /// quotients are not taken again).
    fn derive(
        settings: &Settings,
        dac: &DacGains,
        period: ScanPeriod,
    ) -> Result<Self, SettingsError> {
        let gains = LoopGains::new(&settings.position_loop, dac, period)
            .ok_or(SettingsError::AccelLimit)?;
        let rot_gains = RotationGains::new(&settings.rotation, dac, period)
            .ok_or(SettingsError::RotationPreload)?;
        let kin = Kinematics::new(&settings.geometry).ok_or(SettingsError::TorusRadius)?;
        let t = &settings.travel;
        let tol = &settings.tolerances;
        Ok(Self {
            resolver_limits: ResolverLimits::new(
                tol.resolver_window_scans,
                tol.resolver_mismatch_m,
                tol.resolver_mismatch_ratio,
                gains.scans_per_s,
            ),
            gains,
            brake_timing: BrakeTiming::new(&settings.brakes, period),
            rot_gains,
            kin,
            offset_limits: OffsetLimits {
                y_min: t.y.min_m,
                y_max: t.y.max_m,
                z_min: t.z.min_m,
                z_max: t.z.max_m,
            },
            period,
        })
    }
}

#[cfg(test)]
mod tests;
