//! Scan step 3: the two serial links. The elevation (ASC) link feeds the elevation tracker
//! and, through the offset table, the offsets; every SRC frame is validated, applied or
//! refused (a refused frame changes nothing) and answered; then the SRC timeout.

use super::{Controller, Derived};
use crate::elevation::ElevationTracker;
use crate::image::InputImage;
use crate::interlocks::{Axes, Interlocks};
use crate::kinematics::Pose;
use crate::mode::{self, Mode, Readiness};
use crate::protocol::{
    Ack, AscMessage, ErrorCode, Jog, JogAxis, Message, PositionCommand, SettingsMessage,
    SrcMessage, TableMessage, TYPE_POSITION, TYPE_SETTINGS_COMMIT,
};
use crate::settings::{DacGains, Settings, SettingsError};
use crate::units::Metres;

/// Acknowledgements sent in one scan: the 256-byte transmit buffer holds the status frame
/// (121 bytes) and 11 acknowledgements (12 bytes each, PROTOCOL.md). An accepted position
/// command has none (the status acknowledges it); more acknowledged SRC frames than this in one
/// scan are still processed; their acknowledgements are dropped and counted
/// ([`Controller::acks_dropped`]).
pub const MAX_ACKS_PER_SCAN: usize = 11;

/// A jog's speed is a signed fraction of the axis' speed limit in thousandths.
const PERMILLE: i32 = 1000;

impl Controller {
    /// Elevation samples → tracker → this scan's estimate → table offsets (frozen while the
    /// estimate is stale).
    pub(super) fn receive_elevation(&mut self, input: &InputImage) {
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
            } else if let Ok((o, segment)) = self
                .table
                .active()
                .offsets_near(est.elevation, self.table_segment)
            {
                self.offsets = o;
                self.table_segment = segment;
                self.elevation_udeg = est.elevation_udeg;
                self.offsets_live = true;
                return;
            }
        }
        // No fresh estimate: the offsets stand still.
        self.offsets_live = false;
    }

    /// Every SRC frame of the scan, in order: applied or refused, and acknowledged (an
    /// accepted position command by the status instead).
    pub(super) fn receive_src(&mut self, input: &InputImage) {
        let now = input.now_us;
        // A commit validated in the previous scan: applied before this scan's frames.
        self.complete_settings_commit();
        let mut rest: &[u8] = &input.src_rx;
        while !rest.is_empty() {
            let (used, r) = self.src.push_bytes(rest, now);
            rest = rest.get(used..).unwrap_or(&[]);
            if let Some(r) = r {
                // ... or one validated by an earlier frame of this scan: before this one.
                self.complete_settings_commit();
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
                        if result.is_ok() && t == TYPE_SETTINGS_COMMIT {
                            // Validated: applied and acknowledged when it completes.
                            self.settings_commit_seq = Some(rx.seq);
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
    }

    /// Completes a validated settings commit, if one waits: derives its constants, checks
    /// what needs the controller (still `Off`, the scan period, the table within the new
    /// travel) and applies the set in one step, or refuses it and changes nothing; either way
    /// the commit is acknowledged now, with its own seq (PROTOCOL.md §10). A validated commit
    /// costs two scans' share of work instead of one scan's whole.
    fn complete_settings_commit(&mut self) {
        let Some(seq) = self.settings_commit_seq.take() else {
            return;
        };
        let result = match self.settings_download.take_validated() {
            Some(_) if self.mode != Mode::Off => Err(ErrorCode::NotAllowedInMode),
            Some((s, dac)) => self.apply_settings(&s, &dac),
            // Validated words decode again; never reached.
            None => Err(ErrorCode::SettingsNotBegun),
        };
        if result.is_err() {
            self.src_rx_errors = self.src_rx_errors.wrapping_add(1);
        }
        let ack = Ack {
            acked_seq: seq,
            acked_type: TYPE_SETTINGS_COMMIT,
            result,
        };
        if self.acks.push(ack).is_err() {
            self.acks_dropped = self.acks_dropped.saturating_add(1);
        }
    }

    /// True when no valid position command (or jog) arrived within the SRC timeout; raises
    /// `SRC_TIMEOUT` while a command is held or the axes are driven by the SRC.
    pub(super) fn check_src_timeout(&mut self, now: u32) -> bool {
        // A jog counts as much as a position command (PROTOCOL.md §3 jog, the interlock
        // table): manual jogging needs no position command first.
        let timed_out = match self.last_command_us {
            None => true,
            Some(t) => now.wrapping_sub(t) > self.settings.timeouts.src_command_us,
        };
        if timed_out && (self.command.is_some() || matches!(self.mode, Mode::Manual | Mode::Auto)) {
            self.interlocks
                .raise(Interlocks::SRC_TIMEOUT, Axes::empty());
        }
        timed_out
    }

    fn readiness(&self) -> Readiness {
        let a = self.interlocks.active();
        Readiness {
            drives_ready: !a.intersects(Interlocks::DRIVE_FAULT | Interlocks::ESTOP)
                && self.drives_all_ready,
            elevation_valid: self.elevation.is_some(),
            skew_within_limit: self.skew_within_limit(),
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
            SrcMessage::Table(t) => {
                let r = self.table.apply(t, &self.offset_limits);
                if r.is_ok() && matches!(t, TableMessage::Commit) {
                    // this scan's offsets are the old table's: the new one ahead of them
                    // would be neither's speed
                    self.offsets_live = false;
                }
                r
            }
            SrcMessage::Settings(m) => self.accept_settings(m),
        }
    }

    /// A settings download message. A commit is checked here up to the settings' own
    /// validation, only in `Off` (drives disabled, brakes set: no loop is running on the old
    /// gains); `Ok` for a commit means validated: [`Self::complete_settings_commit`] applies it
    /// and answers it, before the next frame.
    fn accept_settings(&mut self, msg: &SettingsMessage) -> Result<(), ErrorCode> {
        if matches!(msg, SettingsMessage::Commit) && self.mode != Mode::Off {
            return Err(ErrorCode::NotAllowedInMode);
        }
        self.settings_download.apply(msg).map(|_| ())
    }

    /// Not inlined: its frame (a whole `Settings` and the constants derived from it) is then
    /// on the stack only in the scan that completes a commit, not in every scan.
    #[inline(never)]
    fn apply_settings(&mut self, s: &Settings, dac: &DacGains) -> Result<(), ErrorCode> {
        // The scan period is the board's timer, fixed when it is built: a download must agree.
        if s.position_loop.scan_period_us != self.settings.position_loop.scan_period_us {
            return Err(ErrorCode::InvalidSetting(SettingsError::ScanPeriod));
        }
        // `s` passed validation in the download's commit, which computed `dac`. Used in
        // place: `?` and `map_err` would move the ~250-byte result (measured: ~300
        // instructions of byte-wise copies in the scan that applies a download).
        let derived = Derived::derive(s, dac, self.period);
        let d = match &derived {
            Ok(d) => d,
            Err(e) => return Err(ErrorCode::InvalidSetting(*e)),
        };
        // The active table lies within the limits in force (a table commit checks its points
        // against them, and so does every settings commit): new limits that contain those
        // hold it too, without a look at its up to 91 points.
        if !d.offset_limits.encloses(&self.offset_limits)
            && !self.table.active().fits(&d.offset_limits)
        {
            return Err(ErrorCode::TableOffsetOutsideTravel);
        }
        if s.elevation != self.settings.elevation {
            self.tracker = ElevationTracker::new(s.elevation);
            self.elevation = None;
        }
        self.gains = d.gains;
        self.brake_timing = d.brake_timing;
        self.resolver_limits = d.resolver_limits;
        self.kin = d.kin;
        self.offset_limits = d.offset_limits;
        self.period = d.period;
        self.rotation.set_gains(d.rot_gains);
        self.settings = *s;
        self.settings_downloaded = true;
        crate::log_info!("settings downloaded");
        Ok(())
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
        let pose_changed =
            self.command.map(|c| (c.x_nm, c.y_nm, c.z_nm)) != Some((cmd.x_nm, cmd.y_nm, cmd.z_nm));
        let mut pending = None;
        if rot_changed {
            let goal = self.rotation.goal(&cmd.rotation);
            if !self.rotation.reachable(goal.0) {
                return Err(ErrorCode::CommandOutsideTravel);
            }
            pending = Some(goal);
        }
        self.command = Some(*cmd);
        self.command_pose = Pose {
            x_m: x,
            y_m: y,
            z_m: z,
            ..Pose::default()
        };
        self.last_command_us = Some(now);
        if pending.is_some() {
            self.rotation.pending = pending;
        }
        if self.mode == Mode::Manual && pose_changed {
            // Manual, part by part (PROTOCOL.md §3): the pose is applied when it differs from
            // the previous command's pose, the rotation (`pending`, above) when it differs from
            // the previous rotation; jogs move the targets in between, and the SRC repeating
            // a part does not undo them.
            self.set_pose_targets(self.command_pose, None);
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
                let v = self.gains.speed_limit_m_per_s * permille / PERMILLE;
                if let Some(s) = self.jacks.get_mut(jack.index()) {
                    s.jog_m_per_s = v;
                }
            }
            JogAxis::Rotation => {
                self.rotation.jog_deg_per_s =
                    self.settings.rotation.speed_limit_deg_per_s * permille / PERMILLE;
            }
        }
        self.last_command_us = Some(now);
        Ok(())
    }
}
