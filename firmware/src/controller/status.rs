//! Scan step 8, second half, and what the controller reports: the status frame and the
//! acknowledgements sent to the SRC each scan, and the read-only accessors.

use super::{Controller, JackState};
use crate::image::{OutputImage, JACKS};
use crate::interlocks::{InterlockState, Interlocks};
use crate::kinematics::Pose;
use crate::mode::Mode;
use crate::protocol::{Message, SrdcMessage, Status, StatusFlags};
use crate::rotation::Rotation;
use crate::settings::Settings;
use crate::stats::CycleStats;
use crate::table::{Offsets, TableStore};
use crate::units::Degrees;

impl Controller {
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
        let rot = &self.rotation;
        f.set(
            StatusFlags::ROTATION_IN_POSITION,
            rot.profile.in_position(&rot.gains, rot.measured_deg),
        );
        f.set(
            StatusFlags::POSITION_ACCEPTED,
            self.last_position_seq.is_some(),
        );
        f.set(StatusFlags::SETTINGS_DOWNLOADED, self.settings_downloaded);
        f.set(
            StatusFlags::SETTINGS_LOADING,
            self.settings_download.in_progress(),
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
        let rot = &self.rotation;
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
            rotation_udeg: rot.measured_deg.to_udeg(),
            rotation_error_udeg: (rot.profile.target_deg() - rot.measured_deg).to_udeg(),
            feed: rot.profile.feed(),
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

    /// Step 8: the status frame, then this scan's acknowledgements, into the transmit
    /// buffer (the status replaces last scan's bytes).
    pub(super) fn send_status(&mut self) {
        let status = SrdcMessage::Status(self.status());
        let seq = self.tx_seq.next_seq();
        // The buffer holds 256 bytes: the status frame always fits.
        let _ = status.encode_replacing(seq, &mut self.out.src_tx);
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

    /// Rotation profile and loop (target, profile, feed).
    pub fn rotation(&self) -> &Rotation {
        &self.rotation.profile
    }

    /// Measured rotation angle \[deg].
    pub fn rotation_deg(&self) -> Degrees {
        self.rotation.measured_deg
    }

    /// The offset-table store (active table, download progress).
    pub fn table(&self) -> &TableStore {
        &self.table
    }

    /// The table offsets in use \[m].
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
