//! The simulated subreflector controller computer (SRC) at the far end of the SRC link.
//!
//! It behaves like the real host: every 20 ms it sends one frame, the position command (50 Hz)
//! or, in its place, a control message that is due (PROTOCOL.md §3); at start-up it downloads the
//! offset table in chunks (begin, chunks, commit) and then requests the operating mode; it sends
//! fault acknowledges and mode requests when the scenario asks. Each
//! such control message waits for its acknowledgement and is sent again (with a new sequence
//! number) when the acknowledgement does not come in time; a refused table message restarts the
//! download from its beginning. It decodes every status frame the SRDC sends back with the
//! firmware's own codec, so what it reports is what an operator would see.
//!
//! All frames are encoded with `firmware::protocol`: the SRC speaks the real wire format.
//!
//! The table it downloads is the plant's own (`hil::table_from_plant`) or a user's file,
//! read by [`table_from_csv`].

use std::collections::VecDeque;

use firmware::interlocks::Interlocks;
use firmware::protocol::{
    Ack, FaultAck, Message, Mode, PositionCommand, SettingsMessage, SrcMessage, SrdcDecoder,
    SrdcMessage, Status, StatusFlags, TableChunk, TableMessage, TxSequence, CHUNK_POINTS,
    DEFAULT_RESYNC_AFTER_US, MAX_FRAME,
};
use firmware::settings::download::download_messages;
use firmware::settings::Settings;
use firmware::table::TablePoint;

use crate::report::{CsvError, CsvTable};
use crate::serial::SharedLink;

/// Units an offset-table file may give its offsets in (header suffix, metres per unit).
pub const TABLE_UNITS: [(&str, f64); 4] = [("m", 1.0), ("mm", 1e-3), ("um", 1e-6), ("in", 0.0254)];

/// Read an offset-table CSV, the table the SRC downloads: header `elevation_deg,y_<u>,z_<u>`
/// with `<u>` one of [`TABLE_UNITS`] (`m`, `mm`, `um`, `in`), `#` comments, one point per
/// line. The points must satisfy the firmware's own table rules (1..=91 points, elevations
/// 0-90° strictly increasing, offsets within Table 1's travel); the error names the line.
pub fn table_from_csv(text: &str) -> Result<Vec<TablePoint>, CsvError> {
    use firmware::table::{OffsetLimits, OffsetTable, TABLE_MAX_POINTS};
    let names = |axis: &str| -> Vec<String> {
        TABLE_UNITS
            .iter()
            .map(|(u, _)| format!("{axis}_{u}"))
            .collect()
    };
    let (y, z) = (names("y"), names("z"));
    let y: Vec<&str> = y.iter().map(String::as_str).collect();
    let z: Vec<&str> = z.iter().map(String::as_str).collect();
    let t = CsvTable::parse(text, &[&["elevation_deg"], &y, &z])?;
    let scale = |h: &str| {
        TABLE_UNITS
            .iter()
            .find(|(u, _)| h.ends_with(&format!("_{u}")))
            .map_or(1.0, |(_, s)| *s)
    };
    let (sy, sz) = (scale(&t.header[1]), scale(&t.header[2]));
    if t.rows.is_empty() || t.rows.len() > TABLE_MAX_POINTS {
        return Err(CsvError::file(format!(
            "{} points; the SRDC holds 1 to {TABLE_MAX_POINTS}",
            t.rows.len()
        )));
    }
    let l = OffsetLimits::TABLE_1;
    let (ymin, ymax) = (l.y_min.to_f64(), l.y_max.to_f64());
    let (zmin, zmax) = (l.z_min.to_f64(), l.z_max.to_f64());
    let mut points: Vec<TablePoint> = Vec::with_capacity(t.rows.len());
    for (line, row) in &t.rows {
        let (el, y_m, z_m) = (row[0], row[1] * sy, row[2] * sz);
        if !(0.0..=90.0).contains(&el) {
            return Err(CsvError::at(
                *line,
                format!("elevation {el} deg is outside 0-90 deg"),
            ));
        }
        if !(ymin..=ymax).contains(&y_m) || !(zmin..=zmax).contains(&z_m) {
            return Err(CsvError::at(
                *line,
                format!(
                    "offset y {y_m} m, z {z_m} m is outside Table 1's travel \
                     (y {ymin}..{ymax} m, z {zmin}..{zmax} m)"
                ),
            ));
        }
        let p = TablePoint {
            elevation_udeg: (el * 1e6).round() as i32,
            y_nm: (y_m * 1e9).round() as i32,
            z_nm: (z_m * 1e9).round() as i32,
        };
        if points
            .last()
            .is_some_and(|q| q.elevation_udeg >= p.elevation_udeg)
        {
            return Err(CsvError::at(
                *line,
                format!("elevation {el} deg is not above the previous point's"),
            ));
        }
        points.push(p);
    }
    // The firmware's verdict on the whole table (the same rules, at its resolution).
    OffsetTable::new(&points, &l)
        .map_err(|e| CsvError::file(format!("the SRDC refuses this table: {e:?}")))?;
    Ok(points)
}

/// How the SRC behaves.
#[derive(Clone, Debug, PartialEq)]
pub struct SrcConfig {
    /// Period of the position command \[µs\] (50 Hz).
    pub period_us: u64,
    /// Time to wait for an acknowledgement before sending a control message again \[µs\].
    pub ack_timeout_us: u64,
    /// Sends of one control message before the SRC gives up on it.
    pub max_attempts: u32,
    /// First sequence number (any: the SRDC's guard accepts the first frame it sees).
    pub first_seq: u16,
    /// Least time between two mode requests \[µs\].
    pub mode_retry_us: u64,
    /// While nothing waits for an acknowledgement, decode the SRDC's frames only every this
    /// many ticks (the status display of an SRC refreshes at a few hertz; the skipped frames
    /// are dropped whole at their delimiters). 1 decodes every frame.
    pub status_every_ticks: u32,
}

impl Default for SrcConfig {
    fn default() -> Self {
        Self {
            period_us: 20_000,
            ack_timeout_us: 100_000,
            max_attempts: 10,
            first_seq: 1,
            mode_retry_us: 500_000,
            status_every_ticks: 10,
        }
    }
}

/// A control message in flight.
#[derive(Clone, Debug)]
struct Outstanding {
    message: SrcMessage,
    seq: u16,
    sent_us: u64,
    attempts: u32,
}

/// What the SRC has seen and done.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SrcStats {
    /// Frames sent (all types).
    pub frames_sent: u64,
    /// Status frames received and decoded.
    pub status_received: u64,
    /// Acknowledgements received.
    pub acks_received: u64,
    /// Acknowledgements carrying an error code.
    pub acks_rejected: u64,
    /// Frames from the SRDC the SRC's decoder refused (corruption on the return path).
    pub rx_rejected: u64,
    /// Control messages sent again after a timeout.
    pub retries: u64,
    /// Control messages given up after `max_attempts`.
    pub given_up: u64,
    /// Table downloads completed (commit acknowledged).
    pub tables_committed: u64,
    /// Table downloads restarted after a refused table message.
    pub table_restarts: u64,
    /// Settings downloads completed (commit acknowledged).
    pub settings_committed: u64,
    /// Settings downloads restarted after a refused settings message.
    pub settings_restarts: u64,
    /// Times the SRDC was seen restarted on its built-in settings and configured again.
    pub reconfigurations: u64,
}

/// The simulated SRC.
pub struct SrcSim {
    link: SharedLink,
    config: SrcConfig,
    seq: TxSequence,
    decoder: SrdcDecoder,
    rx: Vec<u8>,
    next_tick_us: u64,
    ticks: u64,
    command: PositionCommand,
    sending_commands: bool,
    queue: VecDeque<SrcMessage>,
    outstanding: Option<Outstanding>,
    table: Vec<TablePoint>,
    table_crc: u32,
    settings: Option<Settings>,
    last_status: Option<Status>,
    wanted_mode: Option<Mode>,
    last_mode_request_us: Option<u64>,
    last_rejection: Option<Ack>,
    last_answer: Option<Ack>,
    stats: SrcStats,
    /// A status has shown the downloaded settings in force.
    settings_seen_in: bool,
    /// The table the SRDC last reported as its active one (points and CRC).
    committed_table: Option<(Vec<TablePoint>, u32)>,
    /// The SRDC restarted: downloading again, no mode request until its status shows the
    /// settings and the table back.
    reconfiguring: bool,
}

impl SrcSim {
    /// An SRC on `link` that will command `command` once started.
    pub fn new(link: SharedLink, config: SrcConfig, command: PositionCommand) -> Self {
        let seq = TxSequence::starting_at(config.first_seq);
        Self {
            link,
            config,
            seq,
            decoder: SrdcDecoder::new(DEFAULT_RESYNC_AFTER_US),
            rx: Vec::with_capacity(512),
            next_tick_us: 0,
            ticks: 0,
            command,
            sending_commands: true,
            queue: VecDeque::new(),
            outstanding: None,
            table: Vec::new(),
            table_crc: 0,
            settings: None,
            last_status: None,
            wanted_mode: None,
            last_mode_request_us: None,
            last_rejection: None,
            last_answer: None,
            stats: SrcStats::default(),
            settings_seen_in: false,
            committed_table: None,
            reconfiguring: false,
        }
    }

    /// Queue a whole settings download (begin, chunks, commit: PROTOCOL.md §10), as the SRC
    /// does before anything else after the SRDC starts. The SRDC takes it only in off.
    pub fn download_settings(&mut self, settings: &Settings) {
        self.settings = Some(*settings);
        self.queue_settings();
    }

    fn queue_settings(&mut self) {
        if let Some(s) = &self.settings {
            self.queue
                .extend(download_messages(s).map(SrcMessage::Settings));
        }
    }

    /// Queue a whole offset-table download (begin, chunks of [`CHUNK_POINTS`], commit). The
    /// `table_crc` of the begin message is `crc`; pass [`TablePoint`]s as they should arrive.
    pub fn download_table(&mut self, points: &[TablePoint], crc: u32) {
        self.table = points.to_vec();
        self.table_crc = crc;
        self.queue_table(crc);
    }

    fn queue_table(&mut self, crc: u32) {
        let point_count = u16::try_from(self.table.len()).unwrap_or(u16::MAX);
        self.queue.push_back(SrcMessage::Table(TableMessage::Begin {
            point_count,
            table_crc: crc,
        }));
        for (i, chunk) in self.table.chunks(CHUNK_POINTS).enumerate() {
            let mut points = heapless::Vec::new();
            for p in chunk {
                // A chunk holds CHUNK_POINTS points, and chunks() yields no more.
                let _ = points.push(*p);
            }
            let first_index = u16::try_from(i * CHUNK_POINTS).unwrap_or(u16::MAX);
            self.queue
                .push_back(SrcMessage::Table(TableMessage::Chunk(TableChunk {
                    first_index,
                    points,
                })));
        }
        self.queue
            .push_back(SrcMessage::Table(TableMessage::Commit));
    }

    /// Ask for `mode` and keep asking: whenever nothing else is in flight and the reported
    /// mode differs (and is not `Fault`, which only an acknowledge leaves), the SRC sends a
    /// mode request, at most every [`SrcConfig::mode_retry_us`]. A refused request (e.g. auto
    /// before the first elevation sample) is thus tried again, as an operator would.
    pub fn request_mode(&mut self, mode: Mode) {
        self.wanted_mode = Some(mode);
        self.last_mode_request_us = None;
    }

    /// Stop asking for a mode.
    pub fn clear_mode_request(&mut self) {
        self.wanted_mode = None;
    }

    /// Queue a fault acknowledge of the interlocks in `mask` (`FaultAck::ALL.interlock_mask`:
    /// all).
    pub fn acknowledge(&mut self, mask: Interlocks) {
        self.queue.push_back(SrcMessage::FaultAck(FaultAck {
            interlock_mask: mask,
        }));
    }

    /// Queue any other message (e.g. a jog, or a deliberately bad frame's content).
    pub fn send_control(&mut self, message: SrcMessage) {
        self.queue.push_back(message);
    }

    /// Change the 50 Hz position command.
    pub fn set_command(&mut self, command: PositionCommand) {
        self.command = command;
    }

    /// The position command being sent.
    pub fn command(&self) -> PositionCommand {
        self.command
    }

    /// Stop or resume the 50 Hz position commands (the SRC application halted).
    pub fn set_sending_commands(&mut self, on: bool) {
        self.sending_commands = on;
    }

    /// No control message queued or waiting for its acknowledgement, and the reported mode is
    /// the one asked for (if any).
    pub fn idle(&self) -> bool {
        self.queue.is_empty()
            && self.outstanding.is_none()
            && self
                .wanted_mode
                .is_none_or(|m| self.last_status.is_some_and(|s| s.mode == m))
    }

    /// The newest status the SRDC reported.
    pub fn last_status(&self) -> Option<&Status> {
        self.last_status.as_ref()
    }

    /// The newest acknowledgement that carried an error code.
    pub fn last_rejection(&self) -> Option<Ack> {
        self.last_rejection
    }

    /// The acknowledgement that answered the SRC's last control message (matched by sequence
    /// number and type), accepted or refused.
    pub fn last_answer(&self) -> Option<Ack> {
        self.last_answer
    }

    /// Counters.
    pub fn stats(&self) -> SrcStats {
        self.stats
    }

    fn send(&mut self, now_us: u64, message: &SrcMessage) -> u16 {
        let seq = self.seq.next_seq();
        let mut buf = [0u8; MAX_FRAME];
        if let Ok(len) = message.encode(seq, &mut buf) {
            self.link.borrow_mut().send_to_board(now_us, &buf[..len]);
            self.stats.frames_sent += 1;
        }
        seq
    }

    fn on_ack(&mut self, ack: Ack) {
        self.stats.acks_received += 1;
        if ack.result.is_err() {
            self.stats.acks_rejected += 1;
            self.last_rejection = Some(ack);
        }
        let Some(out) = &self.outstanding else {
            return;
        };
        if ack.acked_seq != out.seq || ack.acked_type != out.message.msg_type() {
            return;
        }
        self.last_answer = Some(ack);
        let out = self.outstanding.take();
        let is_table = matches!(out.as_ref().map(|o| &o.message), Some(SrcMessage::Table(_)));
        let is_settings = matches!(
            out.as_ref().map(|o| &o.message),
            Some(SrcMessage::Settings(_))
        );
        if let (Err(_), true) = (ack.result, is_settings) {
            // As for the table: drop the rest of this download and start it again, first.
            self.queue.retain(|m| !matches!(m, SrcMessage::Settings(_)));
            self.stats.settings_restarts += 1;
            if self.stats.settings_restarts <= u64::from(self.config.max_attempts) {
                let rest: Vec<SrcMessage> = self.queue.drain(..).collect();
                self.queue_settings();
                self.queue.extend(rest);
            }
        } else if let (Err(_), true) = (ack.result, is_table) {
            // A refused table message: drop the rest of this download and start it again.
            self.queue.retain(|m| !matches!(m, SrcMessage::Table(_)));
            self.stats.table_restarts += 1;
            if self.stats.table_restarts <= u64::from(self.config.max_attempts) {
                let crc = self.table_crc;
                let rest: Vec<SrcMessage> = self.queue.drain(..).collect();
                self.queue_table(crc);
                self.queue.extend(rest);
            }
        } else if ack.result.is_ok() {
            match out.map(|o| o.message) {
                Some(SrcMessage::Table(TableMessage::Commit)) => self.stats.tables_committed += 1,
                Some(SrcMessage::Settings(SettingsMessage::Commit)) => {
                    self.stats.settings_committed += 1
                }
                _ => {}
            }
        }
    }

    /// Run the SRC up to simulation time `now_us`: read what the SRDC sent, and send what is
    /// due. Call it once per scan (or more often); it sends at most one tick's frames per
    /// 20 ms period.
    pub fn poll(&mut self, now_us: u64) {
        let mut rx = std::mem::take(&mut self.rx);
        self.link.borrow_mut().receive_from_board(now_us, &mut rx);
        let busy = self.outstanding.is_some() || !self.queue.is_empty();
        let every = u64::from(self.config.status_every_ticks.max(1));
        let mut from = 0;
        if !busy && !self.ticks.is_multiple_of(every) {
            // Drop the complete frames of this batch: keep only what follows the last
            // delimiter (the start of a frame still arriving), after ending the partial one.
            if let Some(last) = rx.iter().rposition(|&b| b == 0) {
                let _ = self.decoder.push(0, now_us as u32);
                from = last + 1;
            }
        }
        // The decoder's sequence guard uses a wrapping µs clock.
        let now32 = now_us as u32;
        // A run of bytes per call (the decoder's fast path), one frame at a time: the same
        // results as pushing them one by one.
        let mut rest = rx.get(from..).unwrap_or(&[]);
        while !rest.is_empty() {
            let (used, got) = self.decoder.push_bytes(rest, now32);
            rest = rest.get(used.max(1)..).unwrap_or(&[]);
            match got {
                Some(Ok(r)) => match r.message {
                    SrdcMessage::Status(s) => {
                        self.stats.status_received += 1;
                        self.on_status(&s);
                        self.last_status = Some(s);
                    }
                    SrdcMessage::Ack(a) => self.on_ack(a),
                },
                Some(Err(_)) => self.stats.rx_rejected += 1,
                None => {}
            }
        }
        rx.clear();
        self.rx = rx;

        if now_us < self.next_tick_us {
            return;
        }
        self.next_tick_us += self.config.period_us;
        if self.next_tick_us <= now_us {
            self.next_tick_us = now_us + self.config.period_us;
        }
        self.ticks += 1;
        // One frame per period (PROTOCOL.md §3): a control message due now takes the position
        // command's slot; the SRDC keeps the last command (its SRC timeout spans 5 periods).
        if !self.control_tick(now_us) && self.sending_commands {
            let cmd = SrcMessage::Position(self.command);
            self.send(now_us, &cmd);
        }
    }

    /// A status decoded: notice an SRDC that restarted on its built-in settings (its status
    /// lost the settings flag, and no settings download is under way) and configure it again
    /// as after power-up: off, the settings, the table it had, and only then the mode.
    fn on_status(&mut self, s: &Status) {
        let settings_in = s.flags.contains(StatusFlags::SETTINGS_DOWNLOADED);
        self.settings_seen_in |= settings_in;
        let known = self.committed_table.as_ref().map(|(_, c)| *c);
        if !self.table.is_empty() && s.table_crc == self.table_crc && known != Some(s.table_crc) {
            self.committed_table = Some((self.table.clone(), self.table_crc));
        }
        let table_in = known.is_none_or(|c| c == s.table_crc);
        if self.reconfiguring && settings_in && table_in {
            self.reconfiguring = false;
        }
        let is_download = |m: &SrcMessage| matches!(m, SrcMessage::Settings(_));
        let downloading = self.queue.iter().any(is_download)
            || self
                .outstanding
                .as_ref()
                .is_some_and(|o| is_download(&o.message));
        if !(self.settings_seen_in && !settings_in && !downloading) {
            return;
        }
        let Some(settings) = self.settings else {
            return;
        };
        // A mode request in flight was meant for the board before the restart.
        if self
            .outstanding
            .as_ref()
            .is_some_and(|o| matches!(o.message, SrcMessage::ModeRequest(_)))
        {
            self.outstanding = None;
        }
        self.queue
            .retain(|m| !matches!(m, SrcMessage::Settings(_) | SrcMessage::Table(_)));
        let rest: Vec<SrcMessage> = self.queue.drain(..).collect();
        if s.mode != Mode::Off {
            // the SRDC takes settings only in off
            self.queue.push_back(SrcMessage::ModeRequest(Mode::Off));
        }
        self.queue
            .extend(download_messages(&settings).map(SrcMessage::Settings));
        if let Some((points, crc)) = self.committed_table.clone() {
            self.table = points;
            self.table_crc = crc;
            self.queue_table(crc);
        }
        self.queue.extend(rest);
        self.reconfiguring = true;
        self.stats.reconfigurations += 1;
    }

    /// Sends the control message due at `now_us`, if any (one in flight at a time: a retry,
    /// the next queued one, or a mode request); true if it sent one.
    fn control_tick(&mut self, now_us: u64) -> bool {
        if let Some(mut out) = self.outstanding.take() {
            if now_us.saturating_sub(out.sent_us) < self.config.ack_timeout_us {
                self.outstanding = Some(out);
                return false;
            } else if out.attempts >= self.config.max_attempts {
                self.stats.given_up += 1;
                return false;
            }
            self.stats.retries += 1;
            out.attempts += 1;
            out.seq = self.send(now_us, &out.message);
            out.sent_us = now_us;
            self.outstanding = Some(out);
            return true;
        }
        let mut next = self.queue.pop_front();
        if next.is_none() {
            if let (Some(want), Some(st)) = (self.wanted_mode, self.last_status) {
                let due = self
                    .last_mode_request_us
                    .is_none_or(|t| now_us.saturating_sub(t) >= self.config.mode_retry_us);
                if st.mode != want && st.mode != Mode::Fault && due && !self.reconfiguring {
                    self.last_mode_request_us = Some(now_us);
                    next = Some(SrcMessage::ModeRequest(want));
                }
            }
        }
        let Some(message) = next else {
            return false;
        };
        let seq = self.send(now_us, &message);
        self.outstanding = Some(Outstanding {
            message,
            seq,
            sent_us: now_us,
            attempts: 1,
        });
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::serial::{Link, LinkConfig};
    use firmware::protocol::{Ack, FeedCone, RotationCommand, SrcDecoder, StatusFlags};
    use firmware::table::{table_crc, OffsetLimits, OffsetTable, TableStore};

    /// A minimal board end: decodes with the firmware's decoder, applies table messages to the
    /// firmware's TableStore, acknowledges every frame.
    struct Board {
        decoder: SrcDecoder,
        store: TableStore,
        positions: u32,
        modes: Vec<Mode>,
        mode: Mode,
        seq: TxSequence,
    }

    fn status(mode: Mode) -> Status {
        Status {
            mode,
            flags: StatusFlags::empty(),
            active_interlocks: Interlocks::empty(),
            latched_interlocks: Interlocks::empty(),
            jack_position_nm: [0; 6],
            jack_error_nm: [0; 6],
            pose_x_nm: 0,
            pose_y_nm: 0,
            pose_z_nm: 0,
            rotation_udeg: 0,
            rotation_error_udeg: 0,
            feed: 1,
            elevation_udeg: 0,
            table_points: 0,
            table_crc: 0,
            exec_min_us: 0,
            exec_max_us: 0,
            exec_mean_us: 0,
            overrun_count: 0,
            last_src_seq: 0,
            last_position_seq: 0,
            src_rx_errors: 0,
            asc_rx_errors: 0,
        }
    }

    impl Board {
        fn poll(&mut self, link: &SharedLink, now_us: u64, drop_acks: bool) {
            let mut bytes = Vec::new();
            {
                let mut l = link.borrow_mut();
                while let Some(b) = l.board_read(now_us) {
                    bytes.push(b);
                }
            }
            for b in bytes {
                let Some(r) = self.decoder.push(b, now_us as u32) else {
                    continue;
                };
                let ack = match r {
                    Ok(rx) => {
                        let result = match &rx.message {
                            SrcMessage::Table(t) => self.store.apply(t, &OffsetLimits::TABLE_1),
                            SrcMessage::Position(_) => {
                                self.positions += 1;
                                Ok(())
                            }
                            SrcMessage::ModeRequest(m) => {
                                self.modes.push(*m);
                                self.mode = *m;
                                Ok(())
                            }
                            _ => Ok(()),
                        };
                        Ack {
                            acked_seq: rx.seq,
                            acked_type: rx.message.msg_type(),
                            result,
                        }
                    }
                    Err(rej) => Ack::rejected(&rej),
                };
                if drop_acks {
                    continue;
                }
                self.send(link, now_us, SrdcMessage::Ack(ack));
            }
            self.send(link, now_us, SrdcMessage::Status(status(self.mode)));
        }

        fn send(&mut self, link: &SharedLink, now_us: u64, m: SrdcMessage) {
            let mut buf = [0u8; MAX_FRAME];
            let n = m.encode(self.seq.next_seq(), &mut buf).unwrap();
            let mut l = link.borrow_mut();
            for &b in &buf[..n] {
                l.board_write(now_us, b);
            }
        }
    }

    fn table() -> Vec<TablePoint> {
        (0..=90)
            .map(|i| TablePoint {
                elevation_udeg: i * 1_000_000,
                y_nm: -20_000 + i * 300,
                z_nm: 5_000 - i * 100,
            })
            .collect()
    }

    fn run(link_cfg: LinkConfig, seconds: f64, drop_acks_until_us: u64) -> (SrcSim, Board) {
        let link = Link::new(link_cfg, 3).shared();
        let cmd = PositionCommand {
            x_nm: 0,
            y_nm: 0,
            z_nm: 0,
            rotation: RotationCommand::Feed(FeedCone::new(1).unwrap()),
        };
        let mut src = SrcSim::new(link.clone(), SrcConfig::default(), cmd);
        let t = table();
        src.download_table(&t, table_crc(&t));
        src.request_mode(Mode::Auto);
        let mut board = Board {
            decoder: SrcDecoder::new(DEFAULT_RESYNC_AFTER_US),
            store: TableStore::new(OffsetTable::flat()),
            positions: 0,
            modes: Vec::new(),
            mode: Mode::Off,
            seq: TxSequence::starting_at(100),
        };
        let mut now = 0u64;
        while (now as f64) < seconds * 1e6 {
            board.poll(&link, now, now < drop_acks_until_us);
            src.poll(now);
            now += 20_000;
        }
        (src, board)
    }

    #[test]
    fn table_files_carry_their_units() {
        let mm = table_from_csv("# t\nelevation_deg,y_mm,z_mm\n0,-20,5\n90,7,-4\n").unwrap();
        let m = table_from_csv("elevation_deg,y_m,z_m\n0,-0.020,0.005\n90,0.007,-0.004\n").unwrap();
        assert_eq!(mm, m);
        assert_eq!(mm[0].y_nm, -20_000_000);
        let e = table_from_csv("elevation_deg,y_mm,z_mm\n10,0,0\n5,0,0\n").unwrap_err();
        assert_eq!(e.line, Some(3));
        let e = table_from_csv("elevation_deg,y_mm,z_mm\n10,500,0\n").unwrap_err();
        assert!(e.to_string().contains("travel"), "{e}");
        let e = table_from_csv("elevation_deg,y,z\n10,0,0\n").unwrap_err();
        assert_eq!(e.line, Some(1));
    }

    #[test]
    fn downloads_the_table_then_requests_the_mode() {
        let (src, board) = run(LinkConfig::CLEAN, 3.0, 0);
        assert!(board.store.is_downloaded());
        assert_eq!(board.store.active().crc(), table_crc(&table()));
        assert_eq!(board.modes, vec![Mode::Auto], "{:?}", src.stats());
        assert!(src.idle());
        assert_eq!(src.stats().tables_committed, 1);
        // One frame per 20 ms period (150 in 3 s): a control message (begin, 46 chunks of
        // 2 points, commit, mode request: 49) takes the position command's slot. The board
        // reads a frame 20 ms after it was sent.
        assert_eq!(src.stats().frames_sent, 150, "{:?}", src.stats());
        let control = (1 + 91usize.div_ceil(CHUNK_POINTS) + 1 + 1) as u32;
        assert!(
            (150 - control - 1..=150 - control).contains(&board.positions),
            "{} positions, {control} control messages",
            board.positions
        );
    }

    #[test]
    fn lost_acknowledgements_are_retried_and_the_download_still_completes() {
        // No acks for the first 300 ms: the SRC times out, resends the begin with a new
        // sequence number, the loader restarts cleanly.
        let (src, board) = run(LinkConfig::CLEAN, 3.0, 300_000);
        assert!(src.stats().retries >= 1);
        assert!(board.store.is_downloaded());
        assert_eq!(board.store.active().crc(), table_crc(&table()));
        assert!(src.idle());
    }

    #[test]
    fn a_corrupting_link_still_gets_the_table_through() {
        let cfg = LinkConfig {
            bit_error_rate: 2e-4,
            ..LinkConfig::CLEAN
        };
        let (src, board) = run(cfg, 20.0, 0);
        assert!(board.store.is_downloaded(), "{:?}", src.stats());
        assert_eq!(board.store.active().crc(), table_crc(&table()));
    }
}
