//! Shared bench for the integration tests that drive [`Controller::step`] through its public
//! API: the input image, a minimal ideal plant (each jack moves at the speed its DAC word
//! commands, times a per-jack gain; the rotation at the mean of its two drives), the SRC and
//! ASC senders, and what the SRC reads back (status, acknowledgements).
//!
//! Every threshold a test needs comes from the controller's [`Settings`]; the helpers here
//! only convert between the wire units (transducer words, nm, µdeg) and the controller's.

#![allow(dead_code)]

use firmware::controller::Controller;
use firmware::image::{
    Drives, InputImage, LimitSwitches, OutputImage, ADC_CHANNELS, ADC_RESOLVER, ADC_ROTATION,
    DAC_CHANNELS, DAC_ROTATION_A, DAC_ROTATION_B, JACKS, LIMIT_AXES,
};
use firmware::interlocks::Interlocks;
use firmware::mode::Mode;
use firmware::protocol::{
    Ack, AscMessage, ErrorCode, FaultAck, FeedCone, Message, PositionCommand, RotationCommand,
    SettingsMessage, SrcMessage, SrdcDecoder, SrdcMessage, Status, StatusFlags, TableChunk,
    TableMessage, CHUNK_POINTS, DEFAULT_RESYNC_AFTER_US, TYPE_SETTINGS_COMMIT,
};
use firmware::settings::Settings;
use firmware::table::{table_crc, TablePoint};
use firmware::units::{Degrees, Metres};

/// The scan period of the default settings \[µs].
pub const T_US: u32 = 20_000;
/// One transducer LSB \[m] (0.1 µm).
pub const JACK_LSB_M: f64 = 1.0e-7;
/// One encoder LSB \[deg] (0.0001°).
pub const ROT_LSB_DEG: f64 = 1.0e-4;

/// What the SRC reads from one scan's transmission: the status and the acknowledgements (a
/// frame the SRC cannot decode fails the test: the controller must only send good ones).
pub fn decode_tx(out: &OutputImage) -> (Status, Vec<Ack>) {
    let mut d = SrdcDecoder::new(DEFAULT_RESYNC_AFTER_US);
    let (mut status, mut acks) = (None, Vec::new());
    for &b in out.src_tx.iter() {
        match d.push(b, 0) {
            Some(Ok(rx)) => match rx.message {
                SrdcMessage::Status(s) => status = Some(s),
                SrdcMessage::Ack(a) => acks.push(a),
            },
            Some(Err(e)) => panic!("the controller sent a bad frame: {e:?}"),
            None => {}
        }
    }
    (status.expect("a status frame every scan"), acks)
}

/// The transducer word nearest to `m`, and the position the controller reads from it.
pub fn jack_word(m: Metres) -> (i32, Metres) {
    let raw = (m.to_f64() / JACK_LSB_M).round() as i32;
    (raw, Metres::from_transducer_word(raw).unwrap())
}

/// The encoder word nearest to `a`, and the angle the controller reads from it.
pub fn rot_word(a: Degrees) -> (i32, Degrees) {
    let raw = (a.to_f64() / ROT_LSB_DEG).round() as i32;
    (raw, Degrees::from_encoder_word(raw).unwrap())
}

/// The resolver cross-check opened as wide as the settings allow (a window of one scan, 10 mm
/// plus the whole resolver travel), for the tests of other checks that make a reading jump
/// in one scan with the drives on: a jump the motor did not make, which the cross-check would
/// rightly call a mismatch (`RESOLVER_MISMATCH`, tested on its own in `safety_checks`).
pub fn open_resolver_check(s: &mut Settings) {
    s.tolerances.resolver_window_scans = 1;
    s.tolerances.resolver_mismatch_m = Metres::lit("0.01");
    s.tolerances.resolver_mismatch_ratio = firmware::units::Ratio::ONE;
}

/// True when every output is in the safe state: rate 0, every drive disabled, every brake set.
pub fn is_safe(out: &OutputImage) -> bool {
    out.enables.is_empty() && out.brakes_released.is_empty() && out.dac_words == [0; DAC_CHANNELS]
}

/// The test bench.
pub struct Bench {
    pub c: Controller,
    pub img: InputImage,
    /// Plant jack positions \[m].
    pub pos_m: [f64; JACKS],
    /// Plant rotation angle \[deg].
    pub rot_deg: f64,
    /// Multiplies the speed each jack makes (1 healthy, 0 jammed).
    pub gain: [f64; JACKS],
    /// Multiplies the speed the rotation makes.
    pub rot_gain: f64,
    /// ADC channels whose word the plant no longer updates (a stuck transducer).
    pub frozen: [bool; ADC_CHANNELS],
    /// The speed each jack's motor makes per commanded speed when it is not the jack's own
    /// (`None`: the motor turns with the jack, as through a healthy coupling; `Some(g)`: a
    /// broken coupling or a slipping transducer, the resolver shows `g` × the command).
    pub motor_gain: [Option<f64>; JACKS],
    /// Each jack motor's speed over the last period \[m/s of jack travel], which its resolver
    /// word reads.
    pub motor_m_per_s: [f64; JACKS],
    pub src_seq: u16,
    pub asc_seq: u16,
    status_rx: SrdcDecoder,
    /// Acknowledgements of the last scan.
    pub acks: Vec<Ack>,
    /// Status of the last scan.
    pub status: Option<Status>,
    /// Output image of the last scan.
    pub out: OutputImage,
    /// A position command (nm, feed) sent again in every scan, as the SRC does at 50 Hz.
    pub repeat: Option<(i32, i32, i32, u8)>,
    jack_counts_per_m_per_s: f64,
    rot_counts_per_deg_per_s: f64,
}

impl Bench {
    /// A healthy cabinet in off: readings at the plant positions (all 0), no switch tripped,
    /// drives ready, e-stop closed, home switch off.
    pub fn new(settings: Settings) -> Self {
        let mut img = InputImage::failsafe(1_000);
        img.limits = [LimitSwitches::empty(); LIMIT_AXES];
        img.drive_ready = Drives::all();
        img.estop_ok = true;
        img.last_exec_us = 150;
        let jack = f64::from(settings.dac.counts_per_m_per_s().unwrap().get());
        let rot = settings
            .dac
            .counts_per_deg_per_s(settings.rotation.gear_ratio)
            .unwrap()
            .to_f64();
        let mut b = Self {
            c: Controller::new(settings).unwrap(),
            img,
            pos_m: [0.0; JACKS],
            rot_deg: 0.0,
            gain: [1.0; JACKS],
            rot_gain: 1.0,
            frozen: [false; ADC_CHANNELS],
            motor_gain: [None; JACKS],
            motor_m_per_s: [0.0; JACKS],
            src_seq: 1,
            asc_seq: 1,
            status_rx: SrdcDecoder::new(DEFAULT_RESYNC_AFTER_US),
            acks: Vec::new(),
            status: None,
            out: OutputImage::safe(),
            repeat: None,
            jack_counts_per_m_per_s: jack,
            rot_counts_per_deg_per_s: rot,
        };
        b.fill_adc();
        b
    }

    pub fn settings(&self) -> Settings {
        *self.c.settings()
    }

    /// The plant positions into the ADC words (frozen channels keep theirs).
    pub fn fill_adc(&mut self) {
        for i in 0..JACKS {
            if !self.frozen[i] {
                self.img.adc_raw[i] = (self.pos_m[i] / JACK_LSB_M).round() as i32;
            }
        }
        if !self.frozen[ADC_ROTATION] {
            self.img.adc_raw[ADC_ROTATION] = (self.rot_deg / ROT_LSB_DEG).round() as i32;
        }
        for (i, ch) in ADC_RESOLVER.enumerate() {
            if !self.frozen[ch] {
                // 256 resolver LSB per DAC count (firmware::image).
                self.img.adc_raw[ch] =
                    (self.motor_m_per_s[i] * self.jack_counts_per_m_per_s * 256.0).round() as i32;
            }
        }
    }

    /// Put jack `i` of the plant at `m` (its word is exactly `jack_word(m).0`).
    pub fn set_jack(&mut self, i: usize, m: Metres) {
        let (raw, _) = jack_word(m);
        self.pos_m[i] = f64::from(raw) * JACK_LSB_M;
        self.fill_adc();
    }

    /// Put the rotation of the plant at `a` (its word is exactly `rot_word(a).0`).
    pub fn set_rotation(&mut self, a: Degrees) {
        let (raw, _) = rot_word(a);
        self.rot_deg = f64::from(raw) * ROT_LSB_DEG;
        self.fill_adc();
    }

    pub fn send(&mut self, m: SrcMessage) -> u16 {
        let seq = self.src_seq;
        self.src_seq = self.src_seq.wrapping_add(1);
        m.encode_into(seq, &mut self.img.src_rx).unwrap();
        seq
    }

    pub fn elevation(&mut self, deg: f64) {
        let seq = self.asc_seq;
        self.asc_seq = self.asc_seq.wrapping_add(1);
        AscMessage::Elevation {
            elevation_udeg: (deg * 1e6).round() as i32,
        }
        .encode_into(seq, &mut self.img.asc_rx)
        .unwrap();
    }

    /// A position command in nm, feed cone `feed`.
    pub fn position_nm(&mut self, x: i32, y: i32, z: i32, feed: u8) -> u16 {
        self.send(SrcMessage::Position(PositionCommand {
            x_nm: x,
            y_nm: y,
            z_nm: z,
            rotation: RotationCommand::Feed(FeedCone::new(feed).unwrap()),
        }))
    }

    /// A position command in m, feed cone `feed`.
    pub fn position(&mut self, x: f64, y: f64, z: f64, feed: u8) -> u16 {
        self.position_nm(
            (x * 1e9).round() as i32,
            (y * 1e9).round() as i32,
            (z * 1e9).round() as i32,
            feed,
        )
    }

    /// From now on, the position command (m) in every scan.
    pub fn keep_sending(&mut self, x: f64, y: f64, z: f64, feed: u8) {
        let nm = |m: f64| (m * 1e9).round() as i32;
        self.repeat = Some((nm(x), nm(y), nm(z), feed));
    }

    /// One scan, then the plant moves for one period and the clock advances by it.
    pub fn scan(&mut self) -> OutputImage {
        if let Some((x, y, z, feed)) = self.repeat {
            self.position_nm(x, y, z, feed);
        }
        let out = self.c.step(&self.img).clone();
        self.img.src_rx.clear();
        self.img.asc_rx.clear();
        self.img.now_us = self.img.now_us.wrapping_add(T_US);
        let dt = f64::from(T_US) * 1e-6;
        for i in 0..JACKS {
            let (mut jack, mut motor) = (0.0, 0.0);
            if out.enables.contains(Drives::from_bits_retain(1 << i)) {
                let command = f64::from(out.dac_words[i]) / self.jack_counts_per_m_per_s;
                jack = command * self.gain[i];
                motor = self.motor_gain[i].map_or(jack, |g| command * g);
            }
            self.pos_m[i] += jack * dt;
            self.motor_m_per_s[i] = motor;
        }
        if out.enables.contains(Drives::ROTATION) {
            let w = (f64::from(out.dac_words[DAC_ROTATION_A])
                + f64::from(out.dac_words[DAC_ROTATION_B]))
                / 2.0;
            self.rot_deg += w / self.rot_counts_per_deg_per_s * dt * self.rot_gain;
        }
        self.fill_adc();
        self.acks.clear();
        for &b in out.src_tx.iter() {
            match self.status_rx.push(b, 0) {
                Some(Ok(rx)) => match rx.message {
                    SrdcMessage::Status(s) => self.status = Some(s),
                    SrdcMessage::Ack(a) => self.acks.push(a),
                },
                Some(Err(e)) => panic!("the controller sent a bad frame: {e:?}"),
                None => {}
            }
        }
        self.out = out.clone();
        out
    }

    /// Scans until a safety interlock latches; panics after `limit` scans. Returns how many
    /// it took.
    pub fn scans_until_a_trip(&mut self, limit: usize) -> usize {
        let mut n = 0;
        while self.c.interlocks().latched().is_empty() {
            assert!(n < limit, "no trip in {limit} scans");
            self.scan();
            n += 1;
        }
        n
    }

    pub fn scans(&mut self, n: usize) -> OutputImage {
        let mut out = OutputImage::safe();
        for _ in 0..n {
            out = self.scan();
        }
        out
    }

    /// The status of the last scan.
    pub fn st(&self) -> Status {
        self.status.expect("a status every scan")
    }

    /// The single acknowledgement of the last scan.
    pub fn ack(&self) -> Result<(), ErrorCode> {
        assert_eq!(self.acks.len(), 1, "one ack expected: {:?}", self.acks);
        self.acks[0].result
    }

    /// Elevation (20 Hz) and position commands (50 Hz) for `n` scans.
    pub fn track(&mut self, n: usize, el: f64, x: f64, y: f64, z: f64, feed: u8) -> OutputImage {
        let mut out = OutputImage::safe();
        for k in 0..n {
            if k % 5 == 0 || k % 5 == 2 {
                self.elevation(el);
            }
            self.position(x, y, z, feed);
            out = self.scan();
        }
        out
    }

    /// A mode request, one scan; its acknowledgement.
    pub fn try_mode(&mut self, m: Mode) -> Result<(), ErrorCode> {
        self.send(SrcMessage::ModeRequest(m));
        self.scan();
        self.ack()
    }

    pub fn request_mode(&mut self, m: Mode) {
        assert_eq!(self.try_mode(m), Ok(()), "mode request {m:?}");
        assert_eq!(self.c.mode(), m);
    }

    /// A fault acknowledge of `mask`, one scan; its acknowledgement.
    pub fn acknowledge(&mut self, mask: Interlocks) -> Result<(), ErrorCode> {
        self.send(SrcMessage::FaultAck(FaultAck {
            interlock_mask: mask,
        }));
        self.scan();
        self.ack()
    }

    /// Elevation and a zero command for a few scans, then standby and auto.
    pub fn go_auto(&mut self) {
        self.track(3, 30.0, 0.0, 0.0, 0.0, 2);
        self.request_mode(Mode::Standby);
        self.request_mode(Mode::Auto);
    }

    /// Standby, then manual (no elevation needed).
    pub fn go_manual(&mut self) {
        self.request_mode(Mode::Standby);
        self.request_mode(Mode::Manual);
    }

    /// Asserts the scan just run tripped exactly `bit` (latched, active unless `edge`), from
    /// exactly `axes`, in the safe state with mode fault, also as the status reports it.
    pub fn assert_tripped(&self, bit: Interlocks, axes: firmware::interlocks::Axes) {
        let il = self.c.interlocks();
        assert_eq!(il.latched(), bit, "latched: exactly {bit:?}");
        assert!(il.active().contains(bit), "active: {:?}", il.active());
        assert_eq!(
            il.active() & Interlocks::SAFETY,
            bit,
            "no other safety bit active"
        );
        assert_eq!(il.tripped_axes(), axes, "tripped axes");
        assert!(is_safe(&self.out), "safe state in the scan: {:?}", self.out);
        assert_eq!(self.c.mode(), Mode::Fault);
        let st = self.st();
        assert_eq!(st.mode, Mode::Fault);
        assert_eq!(st.latched_interlocks, bit);
        assert!(st.active_interlocks.contains(bit));
    }

    /// Runs `n` scans: the first `n − 1` trip nothing (`what` names them in a failure), the
    /// `n`-th trips exactly `bit` from `axes` ([`Self::assert_tripped`]).
    pub fn assert_trips_on_scan(
        &mut self,
        n: usize,
        bit: Interlocks,
        axes: firmware::interlocks::Axes,
        what: &str,
    ) {
        for k in 1..n {
            self.scan();
            self.assert_no_trip(&format!("{what}: {k} scans"));
        }
        self.scan();
        self.assert_tripped(bit, axes);
    }

    /// Asserts no safety interlock is latched or active after the scan just run.
    pub fn assert_no_trip(&self, what: &str) {
        let il = self.c.interlocks();
        assert!(
            il.latched().is_empty(),
            "{what}: latched {:?}",
            il.latched()
        );
        assert!(
            (il.active() & Interlocks::SAFETY).is_empty(),
            "{what}: active {:?}",
            il.active()
        );
        assert_ne!(self.c.mode(), Mode::Fault, "{what}");
    }

    /// Downloads and commits controller settings (each step acknowledged with 0).
    pub fn download_settings(&mut self, s: &Settings) {
        for m in firmware::settings::download::download_messages(s) {
            assert_eq!(self.settings_message(m), Ok(()));
        }
    }

    /// Sends one settings message and returns its acknowledgement: in the same scan, or for
    /// a commit that passed its checks in the next one (PROTOCOL.md §10: nothing answers it
    /// in its own scan, and the answer carries its seq).
    pub fn settings_message(&mut self, m: SettingsMessage) -> Result<(), ErrorCode> {
        let commit = matches!(m, SettingsMessage::Commit);
        let seq = self.send(SrcMessage::Settings(m));
        self.scan();
        if commit && self.acks.is_empty() {
            assert!(
                self.st().flags.contains(StatusFlags::SETTINGS_LOADING),
                "a commit waiting to complete is still loading"
            );
            self.scan();
            assert_eq!(self.acks.len(), 1, "the commit's ack: {:?}", self.acks);
            assert_eq!(self.acks[0].acked_seq, seq);
            assert_eq!(self.acks[0].acked_type, TYPE_SETTINGS_COMMIT);
        }
        self.ack()
    }

    /// Downloads and commits an offset table (each step acknowledged with 0).
    pub fn download(&mut self, points: &[TablePoint]) {
        self.send(SrcMessage::Table(TableMessage::Begin {
            point_count: points.len() as u16,
            table_crc: table_crc(points),
        }));
        self.scan();
        assert_eq!(self.ack(), Ok(()));
        for (k, chunk) in points.chunks(CHUNK_POINTS).enumerate() {
            let mut v = heapless::Vec::new();
            for p in chunk {
                v.push(*p).unwrap();
            }
            self.send(SrcMessage::Table(TableMessage::Chunk(TableChunk {
                first_index: (k * CHUNK_POINTS) as u16,
                points: v,
            })));
            self.scan();
            assert_eq!(self.ack(), Ok(()));
        }
        self.send(SrcMessage::Table(TableMessage::Commit));
        self.scan();
        assert_eq!(self.ack(), Ok(()));
    }
}

/// `s` with no brake release delay and the deadband judged raw: a jack is driven from the
/// scan its move is asked for, for the tests of detectors that count driven scans (the brake
/// sequence and the deadband's filter have their own tests).
pub fn immediate_start(mut s: Settings) -> Settings {
    s.brakes.release_delay_us = 0;
    raw_deadband(s)
}

/// `s` with the deadband judged raw, scan by scan (no filter, no persistence): the tests of
/// its thresholds' edges (the filter and persistence have their own tests).
pub fn raw_deadband(mut s: Settings) -> Settings {
    s.deadband.filter_shift = 0;
    s.deadband.start_scans = 1;
    s
}
