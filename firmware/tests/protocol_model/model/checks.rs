//! The checks of one scan: acknowledgements, the status frame field by field, and the output
//! image (safe state, enables, speed limits, directional inhibits, slew limit).

use firmware::image::{Drives, InputImage, LimitSwitches};
use firmware::protocol::Mode;

use crate::wire;

use super::spec::*;
use super::{
    ack_code, expect_eq, Allowed, Ctx, FeedRule, Model, Observed, PredictedAck, Table, Violations,
};

impl Model {
    pub(super) fn check_acks(&mut self, ctx: &Ctx, v: &mut Violations) {
        let sent = ctx.acks.len().min(11);
        self.stats.acks_dropped += (ctx.acks.len() - sent) as u64;
        let want = &ctx.acks[..sent];
        let got: Vec<PredictedAck> = ctx
            .obs
            .acks
            .iter()
            .map(|a| PredictedAck {
                seq: a.acked_seq,
                msg_type: a.acked_type,
                code: ack_code(a),
            })
            .collect();
        if got != want {
            // Name the rule of a fault acknowledge that went the other way (§3).
            let ack_rule = want.iter().zip(&got).any(|(w, g)| {
                w.msg_type == wire::ty::FAULT_ACK && g.msg_type == w.msg_type && w.code != g.code
            });
            let rule = if ack_rule {
                format!(
                    " (§3 fault acknowledge: refused with 34 only if a named latched bit is \
                     present or tripped this scan, FINAL_LIMIT only in its edge scan; now latched \
                     {}, present {}, tripped {})",
                    bit::names(self.latched),
                    bit::names(ctx.present),
                    bit::names(ctx.tripped)
                )
            } else {
                String::new()
            };
            v.push(format!("acks: expected {want:?}, got {got:?}{rule}"));
        }
    }

    pub(super) fn check_status(
        &mut self,
        img: &InputImage,
        obs: &Observed,
        prev_mode: Mode,
        physics_may: u32,
        v: &mut Violations,
    ) {
        let s = obs.status;
        let now = img.now_us;
        // The spec's bit numbers (§5) against the wire values of the typed sets.
        let (flags, active) = (s.flags.bits(), s.active_interlocks.bits());
        expect_eq(v, "mode", self.mode, s.mode);
        let latched = s.latched_interlocks.bits();
        if latched != self.latched {
            v.push(format!(
                "status.latched_interlocks: expected {:#x} ({}), got {latched:#x} ({}): §5 \
                 latches missing {}, latched beyond §5 {}",
                self.latched,
                bit::names(self.latched),
                bit::names(latched),
                bit::names(self.latched & !latched),
                bit::names(latched & !self.latched)
            ));
        }
        let table = self.table.as_ref().unwrap_or_else(|| unreachable!());
        expect_eq(v, "table_points", table.points(), s.table_points);
        expect_eq(v, "table_crc", table.crc(), s.table_crc);
        if let Some(q) = self.last_src_seq {
            expect_eq(v, "last_src_seq", q, s.last_src_seq);
        }
        if let Some(q) = self.last_position_seq {
            expect_eq(v, "last_position_seq", q, s.last_position_seq);
        }
        expect_eq(
            v,
            "src_rx_errors (§5: every refused SRC frame, by the codec or the controller)",
            self.src_rx_errors,
            s.src_rx_errors,
        );
        expect_eq(
            v,
            "asc_rx_errors (§5: every refused elevation frame)",
            self.asc_rx_errors,
            s.asc_rx_errors,
        );
        expect_eq(v, "overrun_count", self.overrun_count, s.overrun_count);
        // Execution times: whether the first image's `last_exec_us` (no predecessor) counts
        // is not said; either is accepted.
        // Before any scan time is counted both read 0.
        let ex = (s.exec_min_us, s.exec_max_us);
        if Some(ex) != self.exec_all && ex != self.exec_later.unwrap_or((0, 0)) {
            v.push(format!(
                "status.exec_min/max {ex:?}: expected {:?} or {:?}",
                self.exec_all, self.exec_later
            ));
        }
        if s.exec_mean_us != 0 && (s.exec_mean_us < ex.0 || s.exec_mean_us > ex.1) {
            v.push(format!(
                "status.exec_mean_us {} outside {ex:?}",
                s.exec_mean_us
            ));
        }

        // Timers: SRC timeout and elevation staleness; exactly at the limit either is allowed;
        // before the first command the timeout may or may not run from the first scan.
        let first = self.first_now.unwrap_or(now);
        let timed = |since: Option<u32>, limit: u32| -> (bool, bool) {
            match since {
                Some(t) => {
                    let age = now.wrapping_sub(t);
                    (age > limit, age >= limit)
                }
                None => (now.wrapping_sub(first) > limit, true),
            }
        };
        // Before the first accepted command PROTOCOL.md's "no valid position command within
        // the SRC timeout" holds, and the controller reports no timeout: an ambiguity of the
        // text (is there a timeout of a link that never carried a command?), either allowed.
        let (tmo_must, tmo_may) = match self.last_command_us {
            None => {
                if now.wrapping_sub(first) > SRC_TIMEOUT_US {
                    let shown = flags & flag::SRC_TIMEOUT != 0;
                    self.stats.choice(&format!(
                        "SRC_TIMEOUT over 100 ms before the first command: {}",
                        if shown { "shown" } else { "not shown" }
                    ));
                }
                (false, true)
            }
            since => timed(since, SRC_TIMEOUT_US),
        };
        if tmo_must {
            // §3: a missing command for the SRC timeout holds position: a jog stops.
            self.rotation_jog = false;
        }
        let valid = self.newest_elevation.is_some();
        let (stale_must, stale_may) = self.stale(now);

        // Flags.
        let mut f = Allowed::<u16>::default();
        f.set(flag::ELEVATION_VALID, valid, false);
        f.set(flag::ELEVATION_EXTRAPOLATED, false, valid);
        f.set(flag::ELEVATION_STALE, stale_must, stale_may);
        f.set(
            flag::TABLE_DOWNLOADED,
            matches!(table, Table::Downloaded { .. }),
            false,
        );
        f.set(flag::TABLE_LOADING, self.download.is_some(), false);
        f.set(flag::SETTINGS_DOWNLOADED, false, false);
        f.set(
            flag::SETTINGS_LOADING,
            self.settings_download.is_some(),
            false,
        );
        f.set(flag::SRC_TIMEOUT, tmo_must, tmo_may);
        f.set(flag::DRIVES_ENABLED, !obs.out.enables.is_empty(), false);
        f.set(
            flag::BRAKES_RELEASED,
            !obs.out.brakes_released.is_empty(),
            false,
        );
        f.set(flag::IN_POSITION, false, true);
        f.set(flag::ROTATION_IN_POSITION, false, true);
        f.set(
            flag::POSITION_ACCEPTED,
            self.last_position_seq.is_some(),
            false,
        );
        if flags & f.must != f.must || flags & !f.may != 0 {
            v.push(format!(
                "status.flags {flags:#06x}: must {:#06x}, may {:#06x}",
                f.must, f.may
            ));
        }

        // Inhibits and warnings (bits 16-21): never latched.
        let mut a = Allowed::<u32>::default();
        a.set(
            bit::PRE_LIMIT,
            img.limits.iter().any(|l| l.intersects(LimitSwitches::PRE)),
            false,
        );
        let (soft_must, soft_may) = self.soft_limit(img);
        a.set(bit::SOFT_LIMIT, soft_must, soft_may);
        a.set(bit::SRC_TIMEOUT, tmo_must, tmo_may);
        a.set(bit::ELEV_STALE, stale_must, stale_may);
        a.set(bit::OVERRUN, img.last_exec_us > PERIOD_US, false);
        let tracking = |m: Mode| matches!(m, Mode::Manual | Mode::Auto);
        a.set(
            bit::TARGET_CLAMPED,
            false,
            tracking(self.mode) || tracking(prev_mode),
        );
        let seen = active & !bit::SAFETY;
        if seen & a.must != a.must || seen & !a.may != 0 {
            v.push(format!(
                "active inhibit bits {seen:#010x}: must {:#010x}, may {:#010x}",
                a.must, a.may
            ));
        }

        // Measured positions (§1: rounded once each way; held while the reading is invalid).
        for j in 0..6 {
            if let Some(w) = self.held_words[j] {
                let (p, q) = bits_nm(jack_bits(w));
                let got = i64::from(s.jack_position_nm[j]);
                if got != p && got != q {
                    v.push(format!(
                        "status.jack_position_nm[{j}] {got}: expected {p} (word {w})"
                    ));
                }
            }
        }
        if let Some(w) = self.held_words[6] {
            let (p, q) = bits_udeg(rot_bits(w));
            let got = i64::from(s.rotation_udeg);
            if got != p && got != q {
                v.push(format!(
                    "status.rotation_udeg {got}: expected {p} (word {w})"
                ));
            }
        }
        // Pose (kinematics module docs: x = x jack, y = mean of y1 y2, z = mean of z1..z3).
        let pos = s.jack_position_nm.map(i64::from);
        let pose = [
            (s.pose_x_nm, pos[0], 1),
            (s.pose_y_nm, (pos[1] + pos[2]) / 2, 61),
            (s.pose_z_nm, (pos[3] + pos[4] + pos[5]) / 3, 61),
        ];
        for (i, (got, want, tol)) in pose.into_iter().enumerate() {
            if (i64::from(got) - want).abs() > tol {
                v.push(format!("status.pose[{i}] {got}: expected {want} ± {tol}"));
            }
        }
        if matches!(self.mode, Mode::Off | Mode::Fault) && s.jack_error_nm != [0; 6] {
            v.push(format!(
                "status.jack_error_nm {:?} in {:?}: targets follow the measured positions",
                s.jack_error_nm, self.mode
            ));
        }
        // §3: entering manual holds every axis where it is: a held jack's target stays within
        // its stopping distance of where it was (while the plant runs as commanded).
        if self.mode == Mode::Manual && physics_may == 0 {
            for (j, &e) in s.jack_error_nm.iter().enumerate() {
                if self.held_jacks[j] && i64::from(e).abs() > HELD_ERROR_NM {
                    v.push(format!(
                        "status.jack_error_nm[{j}] {e} while held where it was on entering \
                         manual from {:?} (at most {HELD_ERROR_NM})",
                        self.manual_from
                    ));
                }
            }
        }
        match self.feed {
            FeedRule::Unfixed => {}
            FeedRule::Commanded { feed } => {
                if feed != s.feed {
                    v.push(format!("status.feed: expected {feed}, got {}", s.feed));
                }
            }
            FeedRule::HeldOnEntry => {
                // Held where it was: a free angle (0), unless it is at a cone, which the
                // controller may also name ("the feed cone the rotation is at").
                let at = self.cone_at();
                if s.feed != 0 && Some(s.feed) != at {
                    v.push(format!(
                        "status.feed {} while held where it was on entering manual from {:?} \
                         (at {:?} µdeg): expected 0{}",
                        s.feed,
                        self.manual_from,
                        self.held_words[6].map(|w| bits_udeg(rot_bits(w)).0),
                        at.map_or(String::new(), |c| format!(" or {c}"))
                    ));
                } else if at.is_some() {
                    let shown = if s.feed == 0 { "0" } else { "the cone" };
                    self.stats.choice(&format!(
                        "held at a feed cone on entering manual: feed {shown}"
                    ));
                }
            }
        }
        // Elevation estimate: within 0.05° (+ rounding) of the newest good sample, and the
        // sample itself when the last four agree (zero rate: nothing to extrapolate).
        if let Some((el, _)) = self.newest_elevation {
            let d = (i64::from(s.elevation_udeg) - i64::from(el)).abs();
            if d > ELEV_EXTRAP_UDEG + 16 {
                v.push(format!(
                    "status.elevation_udeg {}: newest sample {el}",
                    s.elevation_udeg
                ));
            }
            if self.recent_elevations.iter().all(|&e| e == el) && d > 8 {
                v.push(format!(
                    "status.elevation_udeg {}: the last samples are all {el}",
                    s.elevation_udeg
                ));
            }
        }
    }
    pub(super) fn check_outputs(&mut self, img: &InputImage, obs: &Observed, v: &mut Violations) {
        let out = obs.out;
        let driving = matches!(self.mode, Mode::Standby | Mode::Manual | Mode::Auto);
        match self.mode {
            Mode::Fault => {
                if out.dac_words != [0; 8]
                    || !out.enables.is_empty()
                    || !out.brakes_released.is_empty()
                {
                    v.push(format!(
                        "fault: outputs not safe (dac {:?}, enables {:?}, brakes {:?})",
                        out.dac_words, out.enables, out.brakes_released
                    ));
                }
            }
            Mode::Off => {
                if !out.enables.is_empty() || !out.brakes_released.is_empty() {
                    v.push(format!(
                        "off: enables {:?}, brakes {:?} (disabled, brakes set)",
                        out.enables, out.brakes_released
                    ));
                }
            }
            _ => {
                if out.enables != Drives::all() || !out.brakes_released.contains(Drives::ROTATION) {
                    v.push(format!(
                        "{:?}: enables {:?}, brakes {:?} (enabled, rotation brakes released)",
                        self.mode, out.enables, out.brakes_released
                    ));
                }
            }
        }
        // A jack is driven only after its brake output has been on for the release delay.
        for (j, run) in self.brake_run.iter_mut().enumerate() {
            let on = out.brakes_released.bits() & (1 << j) != 0;
            *run = if on { run.saturating_add(1) } else { 0 };
            if out.dac_words[j] != 0 && *run <= BRAKE_RELEASE_SCANS {
                v.push(format!(
                    "dac[{j}] {} with its brake on for {} scans (needs > {BRAKE_RELEASE_SCANS})",
                    out.dac_words[j], *run
                ));
            }
        }
        let dac = out.dac_words.map(i32::from);
        let mut inhibited = [false; 6];
        for j in 0..6 {
            if dac[j].abs() > JACK_FULL_COUNTS {
                v.push(format!("dac[{j}] {} beyond full speed", dac[j]));
            }
            let l = img.limits[j];
            let (soft_hi, soft_lo, soft_near) = self.soft_side(j);
            let no_plus = l.intersects(LimitSwitches::POSITIVE) || soft_hi;
            let no_minus = l.intersects(LimitSwitches::NEGATIVE) || soft_lo;
            inhibited[j] = !l.is_empty() || soft_near;
            if (no_plus && dac[j] > 0) || (no_minus && dac[j] < 0) {
                v.push(format!(
                    "dac[{j}] {} against an inhibit (limits {l:?}, soft +{soft_hi} −{soft_lo})",
                    dac[j]
                ));
            }
            if let Some(p) = self.prev_dac {
                let p = i32::from(p[j]);
                if driving
                    && self.prev_driving
                    && !self.stopped
                    && !inhibited[j]
                    && !self.prev_inhibited[j]
                    && (dac[j] - p).abs() > JACK_SLEW_COUNTS
                {
                    v.push(format!(
                        "dac[{j}] {p} → {}: faster than the acceleration limit",
                        dac[j]
                    ));
                }
            }
        }
        let (rate2, bias2) = (dac[6] + dac[7], dac[6] - dac[7]);
        if rate2.abs() > 2 * ROT_FULL_COUNTS {
            v.push(format!(
                "[F2] rotation drives {} {}: rate demand {} counts beyond 4 deg/s",
                dac[6],
                dac[7],
                rate2 / 2
            ));
        }
        if bias2.abs() > 2 * ROT_PRELOAD_COUNTS {
            v.push(format!(
                "rotation drives {} {}: bias {} counts beyond the preload",
                dac[6],
                dac[7],
                bias2 / 2
            ));
        }
        let l = img.limits[6];
        let net = dac[6] + dac[7];
        if (l.intersects(LimitSwitches::POSITIVE) && net > 0)
            || (l.intersects(LimitSwitches::NEGATIVE) && net < 0)
        {
            v.push(format!(
                "rotation drive sum {net} against a limit switch ({l:?})"
            ));
        }
        for j in 0..6 {
            let d = out.dac_words[j];
            self.since_reversal[j] = self.since_reversal[j].saturating_add(1);
            if d != 0 {
                if i32::from(d) * i32::from(self.last_nonzero_dac[j]) < 0 {
                    self.since_reversal[j] = 0;
                }
                self.last_nonzero_dac[j] = d;
            }
        }
        self.prev_dac = Some(out.dac_words);
        self.prev_driving = driving;
        self.prev_inhibited = inhibited;
    }
}
