//! The scan: one call of [`Controller::step`] is one 20 ms PLC cycle of pure logic.
//!
//! `step` is a deterministic function of (run state, input image): no clock, no hardware, no
//! floats, no heap. [`crate::cabinet::Cabinet`] reads the devices into the image and writes the
//! output image back; the target self-test replays recorded images through `step` and compares
//! every output byte.
//!
//! Order within a scan (DESIGN.md):
//! 1. timing (watchdog gap, overrun, cycle statistics);
//! 2. transducers and switches → positions, transducer/following/limit/drive/e-stop checks;
//! 3. the elevation link, then the SRC link: every frame validated and answered (an accepted
//!    position command by the status, every other frame by an acknowledgement); a refused
//!    frame changes nothing;
//! 4. mode: any latched safety interlock forces `Fault` now;
//! 5. setpoints by mode (auto: command + offset table(elevation) → kinematics → jack targets);
//! 6. per jack: deadband → P loop (speed and acceleration limits, directional inhibits) → DAC;
//! 7. rotation: profile, loop, anti-backlash pair;
//! 8. safe state if required, enables and brakes; status and acknowledgements to the SRC.

use crate::deadband::Deadband;
use crate::elevation::{ElevationEstimate, ElevationTracker};
use crate::image::{
    Drives, InputImage, Jack, LimitSwitches, OutputImage, DAC_CHANNELS, JACKS, LIMIT_AXES,
};
use crate::interlocks::{
    either, final_limit_edges, switch_inhibit, Axes, InterlockState, Interlocks, ProgressMonitor,
    StuckDetector,
};
use crate::kinematics::{JackPositions, Kinematics, Pose};
use crate::mode::{self, Mode, Readiness};
use crate::position_loop::{Inhibit, LoopGains, PositionLoop};
use crate::protocol::{
    Ack, AscDecoder, AscMessage, ErrorCode, Jog, JogAxis, Message, PositionCommand,
    RotationCommand, SrcDecoder, SrcMessage, SrdcMessage, Status, StatusFlags, TxSequence,
    DEFAULT_RESYNC_AFTER_US, TYPE_POSITION,
};
use crate::rotation::{Rotation, RotationGains};
use crate::settings::{AxisLimits, Settings, SettingsError};
use crate::stats::CycleStats;
use crate::table::{OffsetLimits, OffsetTable, Offsets, TableStore};
use crate::units::{Degrees, DegreesPerSecond, Metres, MetresPerSecond, ScanPeriod};

/// Acknowledgements sent in one scan: the 256-byte transmit buffer holds the status frame
/// (121 bytes) and 11 acknowledgements (12 bytes each, PROTOCOL.md). An accepted position
/// command has none (the status acknowledges it); more acknowledged SRC frames than this in one
/// scan are still processed; their acknowledgements are dropped and counted
/// ([`Controller::acks_dropped`]).
pub const MAX_ACKS_PER_SCAN: usize = 11;

/// Run state of one linear jack.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct JackState {
    /// Measured position [m] (held at the last good value while the transducer is faulty).
    pub measured_m: Metres,
    /// Measured position of the previous scan [m].
    pub prev_measured_m: Metres,
    /// Target [m].
    pub target_m: Metres,
    /// Transducer reading valid this scan.
    pub valid: bool,
    /// Directional inhibit this scan.
    pub inhibit: Inhibit,
    /// Jog speed (manual mode) [m/s].
    pub jog_m_per_s: MetresPerSecond,
    /// DAC word written this scan.
    pub dac: i16,
    deadband: Deadband,
    pos_loop: PositionLoop,
    stuck: StuckDetector,
    progress: ProgressMonitor,
    prev_limits: LimitSwitches,
}

impl JackState {
    /// Target − measured [m].
    pub fn error_m(&self) -> Metres {
        self.target_m - self.measured_m
    }

    /// The deadband's state: true while moving to the target.
    pub fn moving(&self) -> bool {
        self.deadband.is_moving()
    }

    /// Speed demand of this scan [m/s].
    pub fn speed_m_per_s(&self) -> MetresPerSecond {
        self.pos_loop.speed_m_per_s()
    }

    fn stop(&mut self) {
        self.pos_loop.reset();
        self.deadband.reset();
        self.dac = 0;
    }
}

/// The SRDC controller: settings, derived constants and all run state.
#[derive(Debug)]
pub struct Controller {
    settings: Settings,
    gains: LoopGains,
    rot_gains: RotationGains,
    kin: Kinematics,
    offset_limits: OffsetLimits,
    period: ScanPeriod,
    rot_driven_deg_per_s: DegreesPerSecond,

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
    overrun_run: u8,
    jacks: [JackState; JACKS],
    rotation: Rotation,
    rot_measured_deg: Degrees,
    rot_valid: bool,
    rot_stuck: StuckDetector,
    rot_prev_limits: LimitSwitches,
    rot_inhibit: Inhibit,
    drives_all_ready: bool,
    rot_jog: DegreesPerSecond,
    rot_pending: Option<(Degrees, u8)>,

    command: Option<PositionCommand>,
    command_pose: Pose,
    last_command_us: u32,
    offsets: Offsets,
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
        settings.validate()?;
        let period = settings
            .position_loop
            .scan_period()
            .ok_or(SettingsError::ScanPeriod)?;
        let gains = LoopGains::new(&settings.position_loop, &settings.dac, period)
            .ok_or(SettingsError::DacScaling)?;
        let rot_gains = RotationGains::new(&settings.rotation, &settings.dac, period)
            .ok_or(SettingsError::RotationPreload)?;
        let kin = Kinematics::new(&settings.geometry).ok_or(SettingsError::TorusRadius)?;
        let t = &settings.travel;
        Ok(Self {
            gains,
            rot_gains,
            kin,
            offset_limits: OffsetLimits {
                y_min: t.y.min_m,
                y_max: t.y.max_m,
                z_min: t.z.min_m,
                z_max: t.z.max_m,
            },
            period,
            rot_driven_deg_per_s: settings.rotation.speed_limit_deg_per_s / 40,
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
            overrun_run: 0,
            jacks: [JackState::default(); JACKS],
            rotation: Rotation::default(),
            rot_measured_deg: Degrees::ZERO,
            rot_valid: false,
            rot_stuck: StuckDetector::default(),
            rot_prev_limits: LimitSwitches::empty(),
            rot_inhibit: Inhibit::default(),
            drives_all_ready: false,
            rot_jog: DegreesPerSecond::ZERO,
            rot_pending: None,
            command: None,
            command_pose: Pose::default(),
            last_command_us: 0,
            offsets: Offsets {
                y: Metres::ZERO,
                z: Metres::ZERO,
            },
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

    /// One scan (see the module docs).
    pub fn step(&mut self, input: &InputImage) -> &OutputImage {
        let now = input.now_us;
        self.out.src_tx.clear();
        self.acks.clear();
        self.interlocks.begin_scan();

        self.check_timing(input);
        self.read_jacks(input);
        self.read_rotation(input);
        self.check_cabinet(input);
        self.check_skew();

        self.receive_elevation(input);
        let mut rest: &[u8] = &input.src_rx;
        while !rest.is_empty() {
            let (used, r) = self.src.push_bytes(rest, now);
            rest = rest.get(used..).unwrap_or(&[]);
            if let Some(r) = r {
                let ack = match r {
                    Ok(rx) => {
                        let t = rx.message.msg_type();
                        let result = self.handle(&rx.message, now);
                        if result.is_err() {
                            self.src_rx_errors = self.src_rx_errors.wrapping_add(1);
                        }
                        if result.is_ok() && t == TYPE_POSITION {
                            // Acknowledged implicitly by this scan's status
                            // (`last_position_seq`, PROTOCOL.md §3): no ack frame.
                            self.last_position_seq = Some(rx.seq);
                            continue;
                        }
                        Ack {
                            acked_seq: rx.seq,
                            acked_type: t,
                            result,
                        }
                    }
                    Err(rej) => {
                        self.src_rx_errors = self.src_rx_errors.wrapping_add(1);
                        Ack::rejected(&rej)
                    }
                };
                if self.acks.push(ack).is_err() {
                    self.acks_dropped = self.acks_dropped.saturating_add(1);
                }
            }
        }

        let timed_out = self.src_timed_out(now);
        if timed_out && (self.command.is_some() || matches!(self.mode, Mode::Manual | Mode::Auto)) {
            self.interlocks
                .raise(Interlocks::SRC_TIMEOUT, Axes::empty());
        }
        if self.interlocks.safe_state_required() {
            self.mode = Mode::Fault;
        }

        let enabled = mode::drives_enabled(self.mode);
        self.update_setpoints(timed_out);
        self.run_jacks(enabled);
        let (rot_a, rot_b) = self.run_rotation(enabled);
        self.write_outputs(enabled, rot_a, rot_b);
        self.send_status();
        self.first_scan = false;
        &self.out
    }

    // ---- 1. timing ------------------------------------------------------------------------

    fn check_timing(&mut self, input: &InputImage) {
        let period = self.settings.position_loop.scan_period_us;
        if !self.first_scan {
            let gap = input.now_us.wrapping_sub(self.prev_now_us);
            if gap > self.settings.timeouts.watchdog_us {
                self.interlocks.raise(Interlocks::WATCHDOG, Axes::CABINET);
            }
            if self.stats.record(input.last_exec_us, period) {
                self.interlocks.raise(Interlocks::OVERRUN, Axes::empty());
                self.overrun_run = self.overrun_run.saturating_add(1);
                if self.overrun_run >= self.settings.timeouts.overrun_trip_scans {
                    self.interlocks
                        .raise(Interlocks::SCAN_OVERRUN, Axes::CABINET);
                }
            } else {
                self.overrun_run = 0;
            }
        }
        self.prev_now_us = input.now_us;
    }

    // ---- 2. transducers, switches, drives -------------------------------------------------

    fn read_jacks(&mut self, input: &InputImage) {
        let tol = self.settings.tolerances;
        let travel = self.settings.travel;
        for (((j, &raw), &lim), &jack) in self
            .jacks
            .iter_mut()
            .zip(input.adc_raw.iter())
            .zip(input.limits.iter())
            .zip(Jack::ALL.iter())
        {
            let axis = Axes::jack(jack);
            let limits = travel.for_jack(jack.index());
            j.prev_measured_m = j.measured_m;
            let reading = Metres::from_transducer_word(raw).filter(|p| {
                *p >= limits.min_m - tol.transducer_margin_m
                    && *p <= limits.max_m + tol.transducer_margin_m
            });
            j.valid = reading.is_some();
            match reading {
                Some(p) => j.measured_m = p,
                None => self.interlocks.raise(Interlocks::XDCR_FAULT, axis),
            }
            if self.first_scan {
                j.prev_measured_m = j.measured_m;
                j.target_m = j.measured_m;
            }
            let v = j.pos_loop.speed_m_per_s();
            let driven = v.abs() >= tol.driven_speed_m_per_s;
            if j.stuck.update(raw, driven, tol.stuck_scans) {
                self.interlocks.raise(Interlocks::XDCR_FAULT, axis);
            }
            let step = self.period.travel(v);
            if j.progress.update(
                j.prev_measured_m,
                j.measured_m,
                driven && j.valid,
                step,
                tol.following_window_scans,
                tol.following_min_progress,
            ) {
                self.interlocks.raise(Interlocks::FOLLOWING_ERR, axis);
            }
            j.inhibit = limit_checks(&mut self.interlocks, lim, &mut j.prev_limits, axis);
            let soft = soft_inhibit(j.measured_m, &limits);
            if soft.positive || soft.negative {
                self.interlocks.raise(Interlocks::SOFT_LIMIT, axis);
            }
            j.inhibit = either(j.inhibit, soft);
        }
    }

    fn read_rotation(&mut self, input: &InputImage) {
        let r = self.settings.rotation;
        let raw = input
            .adc_raw
            .get(crate::image::ADC_ROTATION)
            .copied()
            .unwrap_or(crate::image::ADC_FAULT_CODE);
        let reading = Degrees::from_encoder_word(raw).filter(|a| {
            *a >= r.min_deg - r.transducer_margin_deg && *a <= r.max_deg + r.transducer_margin_deg
        });
        self.rot_valid = reading.is_some();
        match reading {
            Some(a) => self.rot_measured_deg = a,
            None => self
                .interlocks
                .raise(Interlocks::XDCR_FAULT, Axes::ROTATION),
        }
        if self.first_scan {
            self.rotation.hold_at(self.rot_measured_deg);
        }
        if input.rotation_home
            && r.home_window_deg > Degrees::ZERO
            && (self.rot_measured_deg - r.home_deg).abs() > r.home_window_deg
        {
            self.interlocks
                .raise(Interlocks::XDCR_FAULT, Axes::ROTATION);
        }
        let driven = self.rotation.speed_cmd().abs() >= self.rot_driven_deg_per_s;
        if self
            .rot_stuck
            .update(raw, driven, self.settings.tolerances.stuck_scans)
        {
            self.interlocks
                .raise(Interlocks::XDCR_FAULT, Axes::ROTATION);
        }
        if mode::drives_enabled(self.mode)
            && (self.rotation.profile_deg() - self.rot_measured_deg).abs()
                > r.following_tolerance_deg
        {
            self.interlocks
                .raise(Interlocks::FOLLOWING_ERR, Axes::ROTATION);
        }
        let lim = input
            .limits
            .get(LIMIT_AXES - 1)
            .copied()
            .unwrap_or(LimitSwitches::all());
        let sw = limit_checks(
            &mut self.interlocks,
            lim,
            &mut self.rot_prev_limits,
            Axes::ROTATION,
        );
        let soft = Inhibit {
            positive: self.rot_measured_deg >= r.max_deg,
            negative: self.rot_measured_deg <= r.min_deg,
        };
        if soft.positive || soft.negative {
            self.interlocks
                .raise(Interlocks::SOFT_LIMIT, Axes::ROTATION);
        }
        self.rot_inhibit = either(sw, soft);
    }

    fn check_cabinet(&mut self, input: &InputImage) {
        if !input.estop_ok {
            self.interlocks.raise(Interlocks::ESTOP, Axes::CABINET);
        }
        self.drives_all_ready = input.drive_ready.is_all() && input.estop_ok;
        if input.output_fault {
            self.interlocks
                .raise(Interlocks::DRIVE_FAULT, Axes::CABINET);
        }
        if self.mode != Mode::Off {
            let missing = !input.drive_ready;
            if !missing.is_empty() {
                self.interlocks
                    .raise(Interlocks::DRIVE_FAULT, Axes::of_drives(missing));
            }
        }
    }

    fn check_skew(&mut self) {
        let tol = self.settings.tolerances.skew_m;
        let [_, y1, y2, z1, z2, z3] = &self.jacks;
        if y1.valid && y2.valid && (y1.error_m() - y2.error_m()).abs() > tol {
            self.interlocks.raise(Interlocks::SKEW_Y, Axes::Y);
        }
        if z1.valid && z2.valid && z3.valid {
            let (a, b, c) = (z1.error_m(), z2.error_m(), z3.error_m());
            if a.max(b).max(c) - a.min(b).min(c) > tol {
                self.interlocks.raise(Interlocks::SKEW_Z, Axes::Z);
            }
        }
    }

    // ---- 3. links -------------------------------------------------------------------------

    fn receive_elevation(&mut self, input: &InputImage) {
        let now = input.now_us;
        let mut rest: &[u8] = &input.asc_rx;
        while !rest.is_empty() {
            let (used, r) = self.asc.push_bytes(rest, now);
            rest = rest.get(used..).unwrap_or(&[]);
            match r {
                Some(Ok(rx)) => {
                    let AscMessage::Elevation { elevation_udeg } = rx.message;
                    if self.tracker.accept(elevation_udeg, now).is_err() {
                        self.asc_rx_errors = self.asc_rx_errors.wrapping_add(1);
                    }
                }
                Some(Err(_)) => self.asc_rx_errors = self.asc_rx_errors.wrapping_add(1),
                None => {}
            }
        }
        // Once per scan (it latches staleness; the estimate costs a 64-bit division on the
        // target, so the status and mode checks reuse it).
        self.elevation = self.tracker.update(now);
        if let Some(est) = &self.elevation {
            if est.is_stale() {
                // Offsets stay as they were (frozen), flagged.
                self.interlocks.raise(Interlocks::ELEV_STALE, Axes::empty());
            } else if let Ok(o) = self.table.active().offsets_at(est.elevation) {
                self.offsets = o;
                self.elevation_udeg = est.elevation_udeg;
            }
        }
    }

    fn src_timed_out(&self, now: u32) -> bool {
        match self.command {
            None => true,
            Some(_) => {
                now.wrapping_sub(self.last_command_us) > self.settings.timeouts.src_command_us
            }
        }
    }

    fn readiness(&self) -> Readiness {
        let a = self.interlocks.active();
        Readiness {
            drives_ready: !a.intersects(Interlocks::DRIVE_FAULT | Interlocks::ESTOP)
                && self.drives_all_ready,
            elevation_valid: self.elevation.is_some(),
        }
    }

    /// Apply one accepted SRC message; `Err` leaves everything as it was.
    fn handle(&mut self, msg: &SrcMessage, now: u32) -> Result<(), ErrorCode> {
        match msg {
            SrcMessage::Position(cmd) => self.accept_position(cmd, now),
            SrcMessage::ModeRequest(m) => {
                let next = mode::request(self.mode, *m, self.readiness())?;
                self.enter_mode(next);
                Ok(())
            }
            SrcMessage::FaultAck(a) => {
                // All or nothing: a named bit still present, or tripped in this very scan
                // (whatever the order of the edge and this frame), refuses the whole acknowledge.
                let still = self
                    .interlocks
                    .acknowledge(a.interlock_mask)
                    .map_err(|_| ErrorCode::InterlockActive)?;
                if self.mode == Mode::Fault && still.is_empty() {
                    self.enter_mode(Mode::Off);
                }
                Ok(())
            }
            SrcMessage::Jog(j) => self.accept_jog(j, now),
            SrcMessage::Table(t) => self.table.apply(t, &self.offset_limits),
        }
    }

    fn rotation_goal(&self, r: &RotationCommand) -> (Degrees, u8) {
        match r {
            RotationCommand::Feed(cone) => (
                self.settings
                    .rotation
                    .feeds_deg
                    .get(cone.index())
                    .copied()
                    .unwrap_or(Degrees::ZERO),
                cone.number(),
            ),
            RotationCommand::AngleUdeg(u) => (Degrees::from_udeg(*u), 0),
        }
    }

    fn accept_position(&mut self, cmd: &PositionCommand, now: u32) -> Result<(), ErrorCode> {
        let t = self.settings.travel;
        // The SRC repeats its command at 50 Hz: reuse the conversions of an unchanged one
        // (nm → m costs a 64-bit division each on the target).
        let same = self.command.as_ref() == Some(cmd);
        let (x, y, z) = if same {
            (
                self.command_pose.x_m,
                self.command_pose.y_m,
                self.command_pose.z_m,
            )
        } else {
            (
                Metres::from_nm(cmd.x_nm),
                Metres::from_nm(cmd.y_nm),
                Metres::from_nm(cmd.z_nm),
            )
        };
        if !(t.x.contains(x) && t.y.contains(y) && t.z.contains(z)) {
            return Err(ErrorCode::CommandOutsideTravel);
        }
        if self.mode == Mode::Auto
            && !(t.y.contains(y + self.offsets.y) && t.z.contains(z + self.offsets.z))
        {
            return Err(ErrorCode::CommandOutsideTravel);
        }
        let rot_changed = self.command.map(|c| c.rotation) != Some(cmd.rotation);
        let mut pending = None;
        if rot_changed {
            let (goal, feed) = self.rotation_goal(&cmd.rotation);
            let r = &self.settings.rotation;
            if crate::rotation::route(self.rotation.profile_deg(), goal, r.min_deg, r.max_deg)
                .is_none()
            {
                return Err(ErrorCode::CommandOutsideTravel);
            }
            pending = Some((goal, feed));
        }
        self.command = Some(*cmd);
        self.command_pose = Pose {
            x_m: x,
            y_m: y,
            z_m: z,
            ..Pose::default()
        };
        self.last_command_us = now;
        if pending.is_some() {
            self.rot_pending = pending;
        }
        if self.mode == Mode::Manual && !same {
            // Manual: an absolute command is applied when it changes (jogs move the targets
            // in between; the SRC repeating the same command does not undo them).
            self.set_pose_targets(self.command_pose);
        }
        Ok(())
    }

    fn accept_jog(&mut self, j: &Jog, now: u32) -> Result<(), ErrorCode> {
        if self.mode != Mode::Manual {
            return Err(ErrorCode::NotAllowedInMode);
        }
        let permille = i32::from(j.speed_permille);
        match j.axis {
            JogAxis::Jack(jack) => {
                let v = self.gains.speed_limit_m_per_s * permille / 1000;
                if let Some(s) = self.jacks.get_mut(jack.index()) {
                    s.jog_m_per_s = v;
                }
            }
            JogAxis::Rotation => {
                self.rot_jog = self.settings.rotation.speed_limit_deg_per_s * permille / 1000;
            }
        }
        self.last_command_us = now;
        Ok(())
    }

    fn enter_mode(&mut self, next: Mode) {
        let was = mode::drives_enabled(self.mode);
        if mode::drives_enabled(next) && !was {
            for j in self.jacks.iter_mut() {
                j.target_m = j.measured_m;
                j.stop();
            }
            self.rotation.hold_at(self.rot_measured_deg);
        }
        if next == Mode::Standby && was {
            for j in self.jacks.iter_mut() {
                j.target_m = j.measured_m;
            }
        }
        match next {
            Mode::Auto => {
                self.rot_pending = self.command.map(|c| self.rotation_goal(&c.rotation));
            }
            Mode::Manual => self.rot_pending = None,
            _ => {}
        }
        for j in self.jacks.iter_mut() {
            j.jog_m_per_s = MetresPerSecond::ZERO;
        }
        self.rot_jog = DegreesPerSecond::ZERO;
        self.mode = next;
    }

    // ---- 5. setpoints ---------------------------------------------------------------------

    fn set_pose_targets(&mut self, p: Pose) {
        let targets = self.kin.jacks_from_pose(&p);
        let travel = self.settings.travel;
        let mut clamped = false;
        for (i, (j, t)) in self.jacks.iter_mut().zip(targets.iter()).enumerate() {
            let l = travel.for_jack(i);
            let c = (*t).max(l.min_m).min(l.max_m);
            clamped |= c != *t;
            j.target_m = c;
        }
        if clamped {
            self.interlocks
                .raise(Interlocks::TARGET_CLAMPED, Axes::empty());
        }
    }

    fn update_setpoints(&mut self, timed_out: bool) {
        match self.mode {
            Mode::Off | Mode::Fault => {
                for j in self.jacks.iter_mut() {
                    j.target_m = j.measured_m;
                }
            }
            Mode::Standby => {}
            Mode::Manual => {
                if timed_out {
                    for j in self.jacks.iter_mut() {
                        j.jog_m_per_s = MetresPerSecond::ZERO;
                    }
                    self.rot_jog = DegreesPerSecond::ZERO;
                }
                self.jog_targets();
            }
            Mode::Auto => {
                if self.command.is_some() && !timed_out {
                    let c = self.command_pose;
                    self.set_pose_targets(Pose {
                        y_m: c.y_m + self.offsets.y,
                        z_m: c.z_m + self.offsets.z,
                        ..c
                    });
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

    /// Manual jogs move the targets by `v·T`, within travel, and never so far that the
    /// commanded skew of an axis exceeds the skew tolerance.
    fn jog_targets(&mut self) {
        let travel = self.settings.travel;
        let tol = self.settings.tolerances.skew_m;
        for i in 0..JACKS {
            let Some(j) = self.jacks.get(i) else { continue };
            if j.jog_m_per_s == MetresPerSecond::ZERO {
                continue;
            }
            let l = travel.for_jack(i);
            let t = (j.target_m + self.period.travel(j.jog_m_per_s))
                .max(l.min_m)
                .min(l.max_m);
            let group = match i {
                1 | 2 => 1..3,
                3..=5 => 3..6,
                _ => 0..1,
            };
            let within = group.filter(|&k| k != i).all(|k| {
                self.jacks
                    .get(k)
                    .is_none_or(|o| (o.target_m - t).abs() <= tol)
            });
            if within {
                if let Some(j) = self.jacks.get_mut(i) {
                    j.target_m = t;
                }
            }
        }
    }

    // ---- 6. jacks -------------------------------------------------------------------------

    fn run_jacks(&mut self, enabled: bool) {
        let db = self.settings.deadband;
        for j in self.jacks.iter_mut() {
            if !enabled {
                j.stop();
                continue;
            }
            let e = j.error_m();
            let drive = j.deadband.update(&db, e);
            let v = j.pos_loop.step(&self.gains, e, drive, j.inhibit);
            j.dac = self.gains.dac_word(v);
        }
    }

    // ---- 7. rotation ----------------------------------------------------------------------

    fn run_rotation(&mut self, enabled: bool) -> (i16, i16) {
        if !enabled {
            self.rotation.hold_at(self.rot_measured_deg);
            return (0, 0);
        }
        // Standby holds: a new rotation command waits for auto (manual ignores the stored one).
        let tracking = matches!(self.mode, Mode::Auto | Mode::Manual);
        if let Some((goal, feed)) = self.rot_pending.take_if(|_| tracking) {
            // Routed from where the profile is now (checked when the command was accepted).
            let _ = self.rotation.command(&self.rot_gains, goal, feed);
        }
        if self.mode == Mode::Manual && self.rot_jog != DegreesPerSecond::ZERO {
            self.rotation.jog(&self.rot_gains, self.rot_jog);
        }
        let out = self
            .rotation
            .step(&self.rot_gains, self.rot_measured_deg, self.rot_inhibit);
        (out.dac_a, out.dac_b)
    }

    // ---- 8. outputs and status ------------------------------------------------------------

    fn write_outputs(&mut self, enabled: bool, rot_a: i16, rot_b: i16) {
        let safe = !enabled || self.interlocks.safe_state_required();
        if safe {
            self.out.dac_words = [0; DAC_CHANNELS];
            self.out.enables = Drives::empty();
            self.out.brakes_released = Drives::empty();
            for j in self.jacks.iter_mut() {
                j.stop();
            }
        } else {
            for (w, j) in self.out.dac_words.iter_mut().zip(self.jacks.iter()) {
                *w = j.dac;
            }
            if let Some(w) = self.out.dac_words.get_mut(crate::image::DAC_ROTATION_A) {
                *w = rot_a;
            }
            if let Some(w) = self.out.dac_words.get_mut(crate::image::DAC_ROTATION_B) {
                *w = rot_b;
            }
            self.out.enables = Drives::all();
            self.out.brakes_released = Drives::all();
        }
        self.out.feed_watchdog = true;
    }

    fn status_flags(&self) -> StatusFlags {
        let mut f = StatusFlags::empty();
        let a = self.interlocks.active();
        if let Some(est) = &self.elevation {
            f |= StatusFlags::ELEVATION_VALID;
            f.set(StatusFlags::ELEVATION_EXTRAPOLATED, est.extrapolated());
        }
        f.set(
            StatusFlags::ELEVATION_STALE,
            a.contains(Interlocks::ELEV_STALE),
        );
        f.set(StatusFlags::TABLE_DOWNLOADED, self.table.is_downloaded());
        f.set(StatusFlags::TABLE_LOADING, self.table.loading().is_some());
        f.set(
            StatusFlags::SRC_TIMEOUT,
            a.contains(Interlocks::SRC_TIMEOUT),
        );
        f.set(StatusFlags::DRIVES_ENABLED, !self.out.enables.is_empty());
        f.set(
            StatusFlags::BRAKES_RELEASED,
            !self.out.brakes_released.is_empty(),
        );
        let start = self.settings.deadband.start_m;
        f.set(
            StatusFlags::IN_POSITION,
            self.jacks.iter().all(|j| j.error_m().abs() <= start),
        );
        f.set(
            StatusFlags::ROTATION_IN_POSITION,
            self.rotation
                .in_position(&self.rot_gains, self.rot_measured_deg),
        );
        f.set(
            StatusFlags::POSITION_ACCEPTED,
            self.last_position_seq.is_some(),
        );
        f
    }

    /// The status this scan reports.
    pub fn status(&self) -> Status {
        let mut pos = [0i32; JACKS];
        let mut err = [0i32; JACKS];
        for ((p, e), j) in pos.iter_mut().zip(err.iter_mut()).zip(self.jacks.iter()) {
            *p = j.measured_m.to_nm();
            *e = j.error_m().to_nm();
        }
        Status {
            mode: self.mode,
            flags: self.status_flags(),
            active_interlocks: self.interlocks.active(),
            latched_interlocks: self.interlocks.latched(),
            jack_position_nm: pos,
            jack_error_nm: err,
            pose_x_nm: self.pose.x_m.to_nm(),
            pose_y_nm: self.pose.y_m.to_nm(),
            pose_z_nm: self.pose.z_m.to_nm(),
            rotation_udeg: self.rot_measured_deg.to_udeg(),
            rotation_error_udeg: (self.rotation.target_deg() - self.rot_measured_deg).to_udeg(),
            feed: self.rotation.feed(),
            elevation_udeg: self.elevation_udeg,
            table_points: u8::try_from(self.table.active().len()).unwrap_or(u8::MAX),
            table_crc: self.table.active().crc(),
            exec_min_us: self.stats.min_us(),
            exec_max_us: self.stats.max_us(),
            exec_mean_us: self.stats.mean_us(),
            overrun_count: self.stats.overruns(),
            last_src_seq: self.src.sequence().last().unwrap_or(0),
            last_position_seq: self.last_position_seq.unwrap_or(0),
            src_rx_errors: self.src_rx_errors,
            asc_rx_errors: self.asc_rx_errors,
        }
    }

    fn send_status(&mut self) {
        let status = SrdcMessage::Status(self.status());
        let seq = self.tx_seq.next_seq();
        // The buffer is empty here and holds 256 bytes: the status frame always fits.
        let _ = status.encode_into(seq, &mut self.out.src_tx);
        for ack in self.acks.iter() {
            let seq = self.tx_seq.next_seq();
            if SrdcMessage::Ack(*ack)
                .encode_into(seq, &mut self.out.src_tx)
                .is_err()
            {
                self.acks_dropped = self.acks_dropped.saturating_add(1);
            }
        }
    }

    // ---- accessors ------------------------------------------------------------------------

    /// The settings in use.
    pub fn settings(&self) -> &Settings {
        &self.settings
    }

    /// The operating mode.
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// Interlocks (active and latched bits, tripped axes).
    pub fn interlocks(&self) -> &InterlockState {
        &self.interlocks
    }

    /// Per-jack state (measured, target, deadband, speed, DAC), [`crate::image::Jack`] order.
    pub fn jacks(&self) -> &[JackState; JACKS] {
        &self.jacks
    }

    /// Overall pose computed from the measured jacks.
    pub fn pose(&self) -> &Pose {
        &self.pose
    }

    /// Rotation run state (target, profile, feed).
    pub fn rotation(&self) -> &Rotation {
        &self.rotation
    }

    /// Measured rotation angle [deg].
    pub fn rotation_deg(&self) -> Degrees {
        self.rot_measured_deg
    }

    /// The offset-table store (active table, download progress).
    pub fn table(&self) -> &TableStore {
        &self.table
    }

    /// The table offsets in use [m].
    pub fn offsets(&self) -> Offsets {
        self.offsets
    }

    /// Cycle statistics.
    pub fn stats(&self) -> &CycleStats {
        &self.stats
    }

    /// Acknowledgements that did not fit the scan's transmit buffer since start.
    pub fn acks_dropped(&self) -> u32 {
        self.acks_dropped
    }

    /// The output image of the last scan.
    pub fn output(&self) -> &OutputImage {
        &self.out
    }
}

/// Limit-switch checks of one axis: pre-limits inhibit, final limits latch on their rising
/// edge; returns the directional inhibit.
fn limit_checks(
    il: &mut InterlockState,
    lim: LimitSwitches,
    prev: &mut LimitSwitches,
    axis: Axes,
) -> Inhibit {
    if !final_limit_edges(*prev, lim).is_empty() {
        il.latch_edge(Interlocks::FINAL_LIMIT, axis);
    }
    if lim.intersects(LimitSwitches::FINAL) {
        il.raise(Interlocks::FINAL_LIMIT, axis);
    }
    if lim.intersects(LimitSwitches::PRE) {
        il.raise(Interlocks::PRE_LIMIT, axis);
    }
    *prev = lim;
    switch_inhibit(lim)
}

fn soft_inhibit(pos: Metres, l: &AxisLimits) -> Inhibit {
    Inhibit {
        positive: pos >= l.max_m,
        negative: pos <= l.min_m,
    }
}

#[cfg(test)]
#[path = "controller_tests.rs"]
mod tests;
