//! Stage 2 of §2: what the controller checks for each frame the codec passed (table download,
//! mode, travel, interlocks), what it changes, and its answer.

use firmware::image::Drives;
use firmware::protocol::Mode;

use crate::wire::{self, ty, Point};

use super::codec::{lowest, Command, Link, Msg, Stage1, CODEC_REFUSAL};
use super::spec::*;
use super::{ack_code, Ctx, FeedRule, FrameFate, Model, PredictedAck};

/// The active offset table.
#[derive(Clone, Debug)]
pub(super) enum Table {
    /// The built-in flat table (`Controller::new`: "a flat (zero) offset table"); its point
    /// count and CRC are learnt from the first status.
    Builtin { points: u8, crc: u32 },
    /// A downloaded table.
    Downloaded { points: Vec<Point>, crc: u32 },
}

impl Table {
    /// Smallest and largest (y, z) offset over elevations in `[lo, hi]` µdeg: the table is
    /// linear between points and held beyond its ends (§3).
    pub(super) fn hull(&self, lo: i64, hi: i64) -> [(i64, i64); 2] {
        let pts = match self {
            Table::Builtin { .. } => return [(0, 0), (0, 0)],
            Table::Downloaded { points, .. } => points,
        };
        let at = |e: i64| -> (f64, f64) {
            let first = pts[0];
            let last = pts[pts.len() - 1];
            if e <= i64::from(first.el_udeg) {
                return (f64::from(first.y_nm), f64::from(first.z_nm));
            }
            if e >= i64::from(last.el_udeg) {
                return (f64::from(last.y_nm), f64::from(last.z_nm));
            }
            for w in pts.windows(2) {
                let (a, b) = (i64::from(w[0].el_udeg), i64::from(w[1].el_udeg));
                if e >= a && e <= b {
                    let t = (e - a) as f64 / (b - a) as f64;
                    let y = f64::from(w[0].y_nm) + t * f64::from(w[1].y_nm - w[0].y_nm);
                    let z = f64::from(w[0].z_nm) + t * f64::from(w[1].z_nm - w[0].z_nm);
                    return (y, z);
                }
            }
            (f64::from(last.y_nm), f64::from(last.z_nm))
        };
        let mut ys = vec![at(lo).0, at(hi).0];
        let mut zs = vec![at(lo).1, at(hi).1];
        for p in pts {
            let e = i64::from(p.el_udeg);
            if e > lo && e < hi {
                ys.push(f64::from(p.y_nm));
                zs.push(f64::from(p.z_nm));
            }
        }
        let mm = |v: &[f64]| {
            let lo = v.iter().cloned().fold(f64::INFINITY, f64::min);
            let hi = v.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
            (lo.floor() as i64, hi.ceil() as i64)
        };
        [mm(&ys), mm(&zs)]
    }

    pub(super) fn points(&self) -> u8 {
        match self {
            Table::Builtin { points, .. } => *points,
            Table::Downloaded { points, .. } => points.len() as u8,
        }
    }

    pub(super) fn crc(&self) -> u32 {
        match self {
            Table::Builtin { crc, .. } | Table::Downloaded { crc, .. } => *crc,
        }
    }
}

#[derive(Clone, Debug)]
pub(super) struct Download {
    count: u16,
    crc: u32,
    points: Vec<Point>,
}

/// §10: a settings download: the announced CRC and the words so far.
pub(super) struct SettingsDownload {
    crc: u32,
    words: Vec<i32>,
}

impl Model {
    pub(super) fn src_frame(&mut self, x: Vec<u8>, ctx: &mut Ctx) {
        let stage1 = self.codec(&x, Link::Src, ctx.img.now_us);
        let (seq, msg_type, c, substitute) = match stage1 {
            Stage1::Refused {
                seq,
                msg_type,
                codes,
            } => {
                let c = pick_code(ctx, seq, msg_type, codes);
                if codes.count_ones() > 1 {
                    self.stats
                        .choice(&format!("SRC frame too long and broken: code {c}"));
                }
                (seq, msg_type, c, Some(CODEC_REFUSAL.to_vec()))
            }
            Stage1::Passed { seq, msg_type, msg } => {
                self.last_src_seq = Some(seq);
                let c = self.apply(msg, seq, ctx);
                let sub = (c != 0).then(|| self.controller_refusal(seq));
                (seq, msg_type, c, sub)
            }
        };
        let counted_type = if seq == 0 && msg_type == 0 {
            0
        } else {
            msg_type
        };
        *self.stats.src_codes.entry((counted_type, c)).or_default() += 1;
        if c != 0 {
            self.src_rx_errors = self.src_rx_errors.wrapping_add(1);
        }
        let acked = !(c == 0 && msg_type == ty::POSITION);
        if acked {
            ctx.acks.push(PredictedAck {
                seq,
                msg_type,
                code: c,
            });
        }
        ctx.fates.push(FrameFate {
            bytes: x,
            substitute,
            acked,
        });
    }

    /// A frame the controller, in the model's present state, refuses in stage 2 without any
    /// effect but the spent sequence number `seq` and the count (for the twin controller).
    pub(super) fn controller_refusal(&self, seq: u16) -> Vec<u8> {
        let f = match &self.download {
            None => wire::frame(ty::COMMIT, seq, &[]),
            Some(d) if d.points.len() < usize::from(d.count) => wire::frame(ty::COMMIT, seq, &[]),
            _ if self.mode != Mode::Manual => wire::frame(ty::JOG, seq, &wire::body::jog(0, 0)),
            _ => wire::frame(
                ty::POSITION,
                seq,
                &wire::body::position(i32::MAX, 0, 0, 1, 0),
            ),
        };
        f[1..f.len() - 1].to_vec()
    }

    pub(super) fn set_mode(&mut self, m: Mode) {
        if m != self.mode {
            // §3: entering manual holds every axis where it is (§5 `feed`: 0 while so held);
            // a mode change stops a jog (§3: jogs are manual only).
            self.feed = if m == Mode::Manual {
                FeedRule::HeldOnEntry
            } else {
                FeedRule::Unfixed
            };
            self.held_jacks = [m == Mode::Manual; 6];
            if m == Mode::Manual {
                self.manual_from = self.mode;
            }
            self.rotation_jog = false;
        }
        self.stopped |= matches!(m, Mode::Off | Mode::Fault);
        self.mode = m;
    }

    /// Stage 2: the controller's checks and, if they pass, the change (§3, §5, mode docs).
    pub(super) fn apply(&mut self, msg: Msg, seq: u16, ctx: &mut Ctx) -> u8 {
        let img = ctx.img;
        let now = img.now_us;
        let drives_ready = img.drive_ready == Drives::all() && img.estop_ok;
        match msg {
            Msg::Position(cmd) => {
                let accepted = match self.travel_verdict(cmd.x, cmd.y, cmd.z, ctx) {
                    Verdict::Accept => true,
                    Verdict::Refuse => false,
                    Verdict::Either(class) => {
                        let accepted = position_oracle(ctx, seq);
                        let what = if accepted { "accepted" } else { "refused" };
                        self.stats.choice(&format!("{class}: {what}"));
                        accepted
                    }
                };
                if !accepted {
                    return code::COMMAND_OUTSIDE_TRAVEL;
                }
                self.last_position_seq = Some(seq);
                self.last_command_us = Some(now);
                let before = self.last_command.replace(cmd);
                match self.mode {
                    Mode::Auto => self.feed = FeedRule::Commanded { feed: cmd.feed },
                    // §3: in manual the pose part (x, y, z) of a command is the absolute
                    // target of the jacks when it differs from the previous command's pose
                    // part, the rotation part the target of the rotation when it differs from
                    // the previous rotation part (the previous command accepted in whatever
                    // mode); a part repeated moves nothing (a jog of it is not undone).
                    Mode::Manual => {
                        let pose = |c: Command| (c.x, c.y, c.z);
                        let rotation = |c: Command| (c.feed, c.angle);
                        if before.map(pose) != Some(pose(cmd)) {
                            self.held_jacks = [false; 6];
                        }
                        if before.map(rotation) != Some(rotation(cmd)) {
                            self.feed = self.manual_change(cmd);
                        }
                    }
                    _ => {}
                }
                0
            }
            Msg::Mode(m) => {
                if self.mode == Mode::Fault {
                    return code::NOT_ALLOWED_IN_MODE;
                }
                let wanted = Mode::from_wire(m).unwrap_or(Mode::Off);
                if wanted != Mode::Off {
                    if !drives_ready {
                        return code::INTERLOCK_ACTIVE;
                    }
                    if wanted == Mode::Auto && self.newest_elevation.is_none() {
                        return code::INTERLOCK_ACTIVE;
                    }
                    // A failed HAL write (`output_fault`) is a drive fault: read as "a drive
                    // not ready" (InputImage docs: "treats it as a drive fault").
                    if img.output_fault {
                        return code::INTERLOCK_ACTIVE;
                    }
                }
                if wanted == Mode::Manual && self.mode == Mode::Manual {
                    // §3 does not say whether a request for the present mode enters it again
                    // (stopping jogs, dropping a rotation goal, holding): either reading, so
                    // the feed is not fixed until the next changed command or jog, and a jog
                    // may still be turning the target.
                    self.stats
                        .choice("manual requested in manual: feed not fixed after it");
                    self.feed = FeedRule::Unfixed;
                    self.held_jacks = [false; 6];
                    self.rotation_jog = true;
                }
                self.set_mode(wanted);
                0
            }
            Msg::FaultAck(mask) => {
                let named = self.latched & mask;
                if named & (ctx.present | ctx.tripped) != 0 {
                    return code::INTERLOCK_ACTIVE;
                }
                self.latched &= !mask;
                if self.mode == Mode::Fault && self.latched & bit::SAFETY == 0 {
                    self.set_mode(Mode::Off);
                }
                0
            }
            Msg::Jog { axis, speed } => {
                if self.mode != Mode::Manual {
                    return code::NOT_ALLOWED_IN_MODE;
                }
                self.last_command_us = Some(now);
                // §3: axis 6 is the rotation, speed 0 stops; §5 `feed`: 0 after a jog (of the
                // rotation: a jack's jog leaves the angle alone).
                if axis == JOG_AXIS_ROTATION {
                    if speed != 0 {
                        self.rotation_jog_new |= !self.rotation_jog;
                        self.feed = FeedRule::Commanded { feed: 0 };
                    } else if self.rotation_jog_new {
                        // Started and stopped inside one scan: whether that was "a jog" for
                        // §5 `feed` (it may never have moved the target) is not fixed.
                        self.stats
                            .choice("rotation jog started and stopped in one scan");
                        self.feed = FeedRule::Unfixed;
                        self.rotation_jog_new = false;
                    }
                    self.rotation_jog = speed != 0;
                } else if speed != 0 {
                    self.held_jacks[usize::from(axis)] = false;
                }
                0
            }
            Msg::Begin { count, crc } => {
                self.download = Some(Download {
                    count,
                    crc,
                    points: Vec::new(),
                });
                0
            }
            Msg::Chunk { first, points } => {
                let Some(d) = self.download.as_mut() else {
                    return code::TABLE_NOT_BEGUN;
                };
                if usize::from(first) != d.points.len() {
                    return code::CHUNK_OUT_OF_ORDER;
                }
                if usize::from(first) + points.len() > usize::from(d.count) {
                    return code::TABLE_CHUNK_BEYOND_COUNT;
                }
                d.points.extend_from_slice(&points);
                0
            }
            Msg::Commit => {
                let Some(d) = self.download.take() else {
                    return code::TABLE_NOT_BEGUN;
                };
                if d.points.len() < usize::from(d.count) {
                    self.download = Some(d);
                    return code::TABLE_INCOMPLETE;
                }
                if wire::table_crc(&d.points) != d.crc {
                    return code::TABLE_CRC_MISMATCH;
                }
                for (i, p) in d.points.iter().enumerate() {
                    if !(0..=90_000_000).contains(&p.el_udeg) {
                        return code::TABLE_ELEVATION_OUT_OF_RANGE;
                    }
                    if i > 0 && udeg_bits(p.el_udeg) <= udeg_bits(d.points[i - 1].el_udeg) {
                        return code::TABLE_NOT_INCREASING;
                    }
                    if !within_travel(1, i64::from(p.y_nm)) || !within_travel(2, i64::from(p.z_nm))
                    {
                        return code::TABLE_OFFSET_OUTSIDE_TRAVEL;
                    }
                }
                if ctx.table_before_commit.is_none() {
                    ctx.table_before_commit = self.table.clone();
                }
                self.table = Some(Table::Downloaded {
                    points: d.points,
                    crc: d.crc,
                });
                self.stats.tables_activated += 1;
                0
            }
            Msg::SettingsBegin { crc } => {
                self.settings_download = Some(SettingsDownload {
                    crc,
                    words: Vec::new(),
                });
                0
            }
            Msg::SettingsChunk { first, words } => {
                let Some(d) = self.settings_download.as_mut() else {
                    return code::SETTINGS_NOT_BEGUN;
                };
                if usize::from(first) != d.words.len() {
                    return code::SETTINGS_CHUNK_OUT_OF_ORDER;
                }
                if d.words.len() + words.len() > SETTINGS_WORDS {
                    return code::SETTINGS_CHUNK_BEYOND_COUNT;
                }
                d.words.extend_from_slice(&words);
                0
            }
            Msg::SettingsCommit => {
                // §10: only in off, and a refused commit keeps the download
                if self.mode != Mode::Off {
                    return code::NOT_ALLOWED_IN_MODE;
                }
                let Some(d) = self.settings_download.take() else {
                    return code::SETTINGS_NOT_BEGUN;
                };
                if d.words.len() < SETTINGS_WORDS {
                    self.settings_download = Some(d);
                    return code::SETTINGS_INCOMPLETE;
                }
                let bytes: Vec<u8> = d.words.iter().flat_map(|w| w.to_le_bytes()).collect();
                if wire::CRC32.checksum(&bytes) != d.crc {
                    return code::SETTINGS_CRC_MISMATCH;
                }
                // Applying a set would need the model to follow the new settings: the traffic
                // never completes a download with a matching CRC (7 chunks in order and a
                // CRC over them), so reaching this is a defect of the traffic, not a finding.
                panic!("the protocol model does not follow a committed settings download");
            }
            Msg::Elevation(_) => unreachable!("not on the SRC link"),
        }
    }

    /// The status `feed` after a manual command `cmd` whose rotation part differs from the
    /// previous command's: the command's (its rotation is the absolute target), unknown while a
    /// rotation jog may still be turning the target on (§3 does not say whether a command stops
    /// a jog).
    fn manual_change(&self, cmd: Command) -> FeedRule {
        if self.rotation_jog {
            return FeedRule::Unfixed;
        }
        FeedRule::Commanded { feed: cmd.feed }
    }

    /// §3 position command: x, y, z within the travel; in auto the y and z *sums* with the
    /// table offsets at the present elevation estimate. The estimate lies within 0.05° of the
    /// newest good sample (§4), so the offset is bounded by the table over that interval;
    /// where the bound straddles a limit either answer is allowed.
    pub(super) fn travel_verdict(&self, x: i32, y: i32, z: i32, ctx: &Ctx) -> Verdict {
        // §3: "the controller refuses positions outside the x travel" (y, z: "as x"), in
        // every mode; in auto the sums with the offsets must stay inside too.
        let raw = [x, y, z].map(i64::from);
        let raw_in: [bool; 3] = std::array::from_fn(|a| within_travel(a, raw[a]));
        if !raw_in.iter().all(|&b| b) {
            return Verdict::Refuse;
        }
        if self.mode != Mode::Auto {
            return if raw_in.iter().all(|&b| b) {
                Verdict::Accept
            } else {
                Verdict::Refuse
            };
        }
        let mut env = self.envelope();
        if let Some(t) = &ctx.table_before_commit {
            env = widen(env, self.hull_now(t));
        }
        if let Some(p) = self.prev_envelope {
            env = widen(env, p);
        }
        let hulls = [env];
        let mut ambiguous_band = false;
        for a in 1..3 {
            let (tlo, thi) = TRAVEL_NM[a];
            let (olo, ohi) = hulls.iter().fold((i64::MAX, i64::MIN), |(l, h), hull| {
                (l.min(hull[a - 1].0), h.max(hull[a - 1].1))
            });
            // Interpolation and rounding of the offset: 200 nm each side.
            let (slo, shi) = (raw[a] + olo - 200, raw[a] + ohi + 200);
            let sum_in = slo >= tlo + 60 && shi <= thi - 60;
            let sum_out = shi < tlo - 60 || slo > thi + 60;
            if sum_out {
                return Verdict::Refuse;
            }
            if !sum_in {
                ambiguous_band = true;
            }
        }
        if ambiguous_band {
            Verdict::Either("auto position: sum within the offset band of a limit")
        } else {
            Verdict::Accept
        }
    }
    /// Elevation staleness as (must, may): no good sample for 250 ms; exactly at it either.
    pub(super) fn stale(&self, now: u32) -> (bool, bool) {
        match self.newest_elevation {
            Some((_, t)) => {
                let age = now.wrapping_sub(t);
                (age > STALE_US, age >= STALE_US)
            }
            None => (false, true),
        }
    }

    /// The table `t`'s (y, z) offsets over the elevations the estimate may hold now: within
    /// 0.05° (the extrapolation bound, §4) of the newest good sample, plus rounding.
    pub(super) fn hull_now(&self, t: &Table) -> [(i64, i64); 2] {
        let (el, _) = self.newest_elevation.unwrap_or((0, 0));
        let lo = (i64::from(el) - ELEV_EXTRAP_UDEG - 100).max(0);
        let hi = (i64::from(el) + ELEV_EXTRAP_UDEG + 100).min(90_000_000);
        t.hull(lo, hi)
    }

    /// The offsets the controller may be applying now: the active table's, and while the
    /// elevation is stale also the frozen ones.
    pub(super) fn envelope(&self) -> [(i64, i64); 2] {
        let mut env = self
            .table
            .as_ref()
            .map_or([(0, 0); 2], |t| self.hull_now(t));
        for t in &self.frozen_tables {
            env = widen(env, self.hull_now(t));
        }
        env
    }
}

pub(super) enum Verdict {
    Accept,
    Refuse,
    Either(&'static str),
}

pub(super) fn widen(a: [(i64, i64); 2], b: [(i64, i64); 2]) -> [(i64, i64); 2] {
    [
        (a[0].0.min(b[0].0), a[0].1.max(b[0].1)),
        (a[1].0.min(b[1].0), a[1].1.max(b[1].1)),
    ]
}

/// For a frame refused with one of several allowed codes: the one the controller sent, if
/// its ack is where the model expects it.
pub(super) fn pick_code(ctx: &Ctx, seq: u16, msg_type: u8, codes: u64) -> u8 {
    if let Some(a) = ctx.obs.acks.get(ctx.acks.len()) {
        let c = ack_code(a);
        if a.acked_seq == seq && a.acked_type == msg_type && c < 64 && codes & (1 << c) != 0 {
            return c;
        }
    }
    lowest(codes)
}

/// For a position command the spec lets go either way: refused iff its ack is where the model
/// expects the next one; past the 11 acks of a scan, accepted iff it is the status'
/// `last_position_seq`.
pub(super) fn position_oracle(ctx: &Ctx, seq: u16) -> bool {
    let i = ctx.acks.len();
    if i < 11 {
        !ctx.obs.acks.get(i).is_some_and(|a| {
            a.acked_seq == seq
                && a.acked_type == ty::POSITION
                && ack_code(a) == code::COMMAND_OUTSIDE_TRAVEL
        })
    } else {
        ctx.obs.status.last_position_seq == seq
    }
}
