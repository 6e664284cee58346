//! Scenario tests of [`Controller::step`] over synthetic input images, with a minimal ideal
//! plant (each jack moves at the speed its DAC word commands; the rotation at the mean of its
//! two drives) so that closed-loop behaviour can be checked without the full simulator.

use super::*;
use crate::image::{Drives, LimitSwitches, ADC_FAULT_CODE, DAC_CHANNELS, LIMIT_AXES};
use crate::interlocks::{Axes, Interlocks};
use crate::protocol::{
    AscMessage, ErrorCode, FaultAck, FeedCone, Jog, JogAxis, Message, PositionCommand,
    RotationCommand, SrcMessage, SrdcDecoder, SrdcMessage, Status, StatusFlags, TableChunk,
    TableMessage, CHUNK_POINTS,
};
use crate::table::{table_crc, TablePoint};

const T_US: u32 = 20_000;

/// The test bench: a controller, an ideal plant, and the SRC/ASC senders.
struct Bench {
    c: Controller,
    img: InputImage,
    pos_m: [f64; JACKS],
    rot_deg: f64,
    /// Multiplies the speed each jack actually makes (1 = healthy, 0 = jammed).
    gain: [f64; JACKS],
    src_seq: u16,
    asc_seq: u16,
    status_rx: SrdcDecoder,
    acks: std::vec::Vec<Ack>,
    last_status: Option<Status>,
}

extern crate std;

impl Bench {
    fn new(settings: Settings) -> Self {
        let mut img = InputImage::failsafe(1_000);
        img.limits = [LimitSwitches::empty(); LIMIT_AXES];
        img.drive_ready = Drives::all();
        img.estop_ok = true;
        let mut b = Self {
            c: Controller::new(settings).unwrap(),
            img,
            pos_m: [0.0; JACKS],
            rot_deg: 0.0,
            gain: [1.0; JACKS],
            src_seq: 1,
            asc_seq: 1,
            status_rx: SrdcDecoder::new(DEFAULT_RESYNC_AFTER_US),
            acks: std::vec::Vec::new(),
            last_status: None,
        };
        b.fill_adc();
        for i in 0..JACKS {
            b.set_resolver(i, 0.0);
        }
        b
    }

    fn fill_adc(&mut self) {
        for (w, p) in self.img.adc_raw.iter_mut().zip(self.pos_m.iter()) {
            *w = (p * 1e7).round() as i32;
        }
        self.img.adc_raw[6] = (self.rot_deg * 1e4).round() as i32;
    }

    /// Jack `i`'s resolver word for a motor making `m_per_s` of jack travel (256 LSB per DAC
    /// count).
    fn set_resolver(&mut self, i: usize, m_per_s: f64) {
        let g = f64::from(self.c.gains.counts_per_m_per_s.get());
        if let Some(w) = self
            .img
            .adc_raw
            .get_mut(crate::image::ADC_RESOLVER.start + i)
        {
            *w = (m_per_s * g * 256.0).round() as i32;
        }
    }

    fn send(&mut self, m: SrcMessage) {
        let seq = self.src_seq;
        self.src_seq = self.src_seq.wrapping_add(1);
        m.encode_into(seq, &mut self.img.src_rx).unwrap();
    }

    fn elevation(&mut self, deg: f64) {
        let seq = self.asc_seq;
        self.asc_seq += 1;
        AscMessage::Elevation {
            elevation_udeg: (deg * 1e6) as i32,
        }
        .encode_into(seq, &mut self.img.asc_rx)
        .unwrap();
    }

    fn position(&mut self, x: f64, y: f64, z: f64, feed: u8) {
        self.send(SrcMessage::Position(PositionCommand {
            x_nm: (x * 1e9) as i32,
            y_nm: (y * 1e9) as i32,
            z_nm: (z * 1e9) as i32,
            rotation: RotationCommand::Feed(FeedCone::new(feed).unwrap()),
        }));
    }

    /// One scan, then the plant moves for 20 ms.
    fn scan(&mut self) -> OutputImage {
        let out = self.c.step(&self.img).clone();
        self.img.src_rx.clear();
        self.img.asc_rx.clear();
        self.img.now_us = self.img.now_us.wrapping_add(T_US);
        self.img.last_exec_us = 150;
        let g = f64::from(self.c.gains.counts_per_m_per_s.get());
        for i in 0..JACKS {
            let mut v = 0.0;
            if out.enables.contains(Drives::from_bits_retain(1 << i)) {
                v = f64::from(out.dac_words[i]) / g * self.gain[i];
            }
            self.pos_m[i] += v * 0.02;
            // The motor turns with its jack (a jam stalls both).
            self.set_resolver(i, v);
        }
        if out.enables.contains(Drives::ROTATION) {
            let w = (f64::from(out.dac_words[6]) + f64::from(out.dac_words[7])) / 2.0;
            self.rot_deg += w / 4854.5 * 0.02;
        }
        self.fill_adc();
        for &b in out.src_tx.iter() {
            if let Some(Ok(rx)) = self.status_rx.push(b, 0) {
                match rx.message {
                    SrdcMessage::Status(s) => self.last_status = Some(s),
                    SrdcMessage::Ack(a) => self.acks.push(a),
                }
            }
        }
        out
    }

    fn scans(&mut self, n: usize) -> OutputImage {
        let mut out = OutputImage::safe();
        for _ in 0..n {
            out = self.scan();
        }
        out
    }

    fn last_ack(&self) -> Ack {
        *self.acks.last().unwrap()
    }

    /// Elevation and position commands at their rates for `n` scans.
    fn track(&mut self, n: usize, el: f64, x: f64, y: f64, z: f64, feed: u8) -> OutputImage {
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

    fn request_mode(&mut self, m: Mode) {
        self.send(SrcMessage::ModeRequest(m));
        self.scan();
        assert_eq!(self.last_ack().result, Ok(()), "mode request {m:?}");
        assert_eq!(self.c.mode(), m);
    }

    fn download(&mut self, points: &[TablePoint]) {
        self.send(SrcMessage::Table(TableMessage::Begin {
            point_count: points.len() as u16,
            table_crc: table_crc(points),
        }));
        self.scan();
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
            assert_eq!(self.last_ack().result, Ok(()));
        }
        self.send(SrcMessage::Table(TableMessage::Commit));
        self.scan();
        assert_eq!(self.last_ack().result, Ok(()));
    }
}

fn is_safe(out: &OutputImage) -> bool {
    out.enables.is_empty() && out.brakes_released.is_empty() && out.dac_words == [0; DAC_CHANNELS]
}

#[test]
fn test_power_up_is_off_safe_and_reports_status_every_scan() {
    let mut b = Bench::new(Settings::default());
    for k in 0..3 {
        let out = b.scan();
        assert!(is_safe(&out));
        assert!(out.feed_watchdog);
        let st = b.last_status.take().expect("a status frame every scan");
        assert_eq!(st.mode, Mode::Off, "scan {k}");
        assert!(st.latched_interlocks.is_empty());
    }
}

#[test]
fn test_auto_tracks_command_plus_table_offset() {
    let mut b = Bench::new(Settings::default());
    // Table: y from 0 to +2 mm, z from 0 to −3 mm over 0-90 deg.
    let pts: std::vec::Vec<TablePoint> = (0..=9)
        .map(|k| TablePoint {
            elevation_udeg: k * 10_000_000,
            y_nm: k * 222_222,
            z_nm: -k * 333_333,
        })
        .collect();
    b.download(&pts);
    b.track(3, 45.0, 0.0, 0.0, 0.0, 2);
    b.request_mode(Mode::Standby);
    b.request_mode(Mode::Auto);
    // 1.5 mm at 1.27 mm/s with the ramps: well inside 4 s.
    b.track(200, 45.0, 0.001, 0.0005, -0.0002, 2);
    let y_off = 4.5 * 222_222e-9;
    let z_off = -4.5 * 333_333e-9;
    let want = [
        0.001,
        0.0005 + y_off,
        0.0005 + y_off,
        -0.0002 + z_off,
        -0.0002 + z_off,
        -0.0002 + z_off,
    ];
    for (i, w) in want.iter().enumerate() {
        assert!(
            (b.pos_m[i] - w).abs() < 5e-6,
            "jack {i}: {} vs {w}",
            b.pos_m[i]
        );
    }
    let st = b.last_status.unwrap();
    assert_eq!(st.mode, Mode::Auto);
    assert!(st.flags.contains(StatusFlags::IN_POSITION));
    assert!(st.flags.contains(StatusFlags::TABLE_DOWNLOADED));
    assert!(st.latched_interlocks.is_empty());
    assert!((f64::from(st.pose_y_nm) * 1e-9 - (0.0005 + y_off)).abs() < 5e-6);
    assert_eq!(st.table_points, 10);
}

#[test]
fn test_speed_and_accel_limits_in_closed_loop() {
    let mut b = Bench::new(Settings::default());
    b.track(3, 30.0, 0.0, 0.0, 0.0, 2);
    b.request_mode(Mode::Standby);
    b.request_mode(Mode::Auto);
    let mut prev_v = 0.0;
    let mut max_v: f64 = 0.0;
    for _ in 0..100 {
        let x0 = b.pos_m[0];
        b.track(1, 30.0, 0.05, 0.0, 0.0, 2);
        let v = (b.pos_m[0] - x0) / 0.02;
        assert!(v <= 0.00127 + 1e-7, "speed {v}");
        assert!((v - prev_v).abs() <= 0.025 * 0.02 + 1e-7, "accel");
        max_v = max_v.max(v);
        prev_v = v;
    }
    assert!(max_v > 0.00126);
}

#[test]
fn test_small_steps_default_moves_article_does_not() {
    for (settings, moves) in [
        (Settings::default(), true),
        (Settings::article_deadband(), false),
    ] {
        let mut b = Bench::new(settings);
        b.track(3, 30.0, 0.0, 0.0, 0.0, 2);
        b.request_mode(Mode::Standby);
        b.request_mode(Mode::Auto);
        b.track(50, 30.0, 0.0, 0.0, 0.0, 2);
        // §V.C: 0.0000254 m step on x.
        b.track(150, 30.0, 0.0000254, 0.0, 0.0, 2);
        let err = (b.pos_m[0] - 0.0000254).abs();
        if moves {
            assert!(err < 5e-6, "default settles within 5 µm: {err}");
        } else {
            assert_eq!(b.pos_m[0], 0.0, "article deadband ignores it");
        }
        // A 2.54 mm step: the article setting stops once within 1.27 mm.
        b.track(250, 30.0, 0.00254, 0.0, 0.0, 2);
        let err = (b.pos_m[0] - 0.00254).abs();
        if moves {
            assert!(err < 5e-6, "{err}");
        } else {
            assert!(err > 1e-3 && err < 1.27e-3, "article leaves {err} m");
        }
    }
}

#[test]
fn test_estop_safe_state_in_same_scan_and_acknowledge() {
    let mut b = Bench::new(Settings::default());
    b.track(3, 30.0, 0.0, 0.0, 0.0, 2);
    b.request_mode(Mode::Standby);
    b.request_mode(Mode::Auto);
    let out = b.track(20, 30.0, 0.01, 0.0, 0.0, 2);
    assert!(!is_safe(&out), "moving");
    b.img.estop_ok = false;
    let out = b.track(1, 30.0, 0.01, 0.0, 0.0, 2);
    assert!(is_safe(&out), "safe in the scan that saw the e-stop");
    assert_eq!(b.c.mode(), Mode::Fault);
    assert!(b.c.interlocks().latched().contains(Interlocks::ESTOP));
    // Acknowledge while still open: refused, still latched.
    b.send(SrcMessage::FaultAck(FaultAck::ALL));
    b.scan();
    assert_eq!(b.last_ack().result, Err(ErrorCode::InterlockActive));
    b.img.estop_ok = true;
    let out = b.track(5, 30.0, 0.01, 0.0, 0.0, 2);
    assert!(is_safe(&out), "nothing moves until acknowledged");
    b.send(SrcMessage::ModeRequest(Mode::Auto));
    b.scan();
    assert_eq!(b.last_ack().result, Err(ErrorCode::NotAllowedInMode));
    b.send(SrcMessage::FaultAck(FaultAck::ALL));
    b.scan();
    assert_eq!(b.last_ack().result, Ok(()));
    assert_eq!(b.c.mode(), Mode::Off);
    b.request_mode(Mode::Standby);
    b.request_mode(Mode::Auto);
    let out = b.track(5, 30.0, 0.01, 0.0, 0.0, 2);
    assert!(!is_safe(&out), "normal work resumes");
}

#[test]
fn test_bad_command_is_refused_and_changes_nothing() {
    let mut b = Bench::new(Settings::default());
    b.track(3, 30.0, 0.0, 0.0, 0.0, 2);
    b.request_mode(Mode::Standby);
    b.request_mode(Mode::Auto);
    b.track(10, 30.0, 0.001, 0.0, 0.0, 2);
    let before: std::vec::Vec<_> = b.c.jacks().iter().map(|j| j.target_m).collect();
    // x beyond +0.0762 m.
    b.position(0.08, 0.0, 0.0, 2);
    b.scan();
    assert_eq!(b.last_ack().result, Err(ErrorCode::CommandOutsideTravel));
    let after: std::vec::Vec<_> = b.c.jacks().iter().map(|j| j.target_m).collect();
    assert_eq!(before, after);
    // Jog outside manual mode.
    b.send(SrcMessage::Jog(Jog {
        axis: JogAxis::Rotation,
        speed_permille: 100,
    }));
    b.scan();
    assert_eq!(b.last_ack().result, Err(ErrorCode::NotAllowedInMode));
    // A corrupted frame: refused with a CRC error, nothing else changes.
    let mut frame = heapless::Vec::<u8, 64>::new();
    SrcMessage::ModeRequest(Mode::Off)
        .encode_into(b.src_seq, &mut frame)
        .unwrap();
    frame[3] ^= 0x40;
    b.img.src_rx.extend_from_slice(&frame).unwrap();
    b.scan();
    assert!(b.last_ack().result.is_err());
    assert_eq!(b.c.mode(), Mode::Auto);
}

#[test]
fn test_src_timeout_holds_position() {
    let mut b = Bench::new(Settings::default());
    b.track(3, 30.0, 0.0, 0.0, 0.0, 2);
    b.request_mode(Mode::Standby);
    b.request_mode(Mode::Auto);
    b.track(20, 30.0, 0.01, 0.0, 0.0, 2);
    let held = b.c.jacks()[0].target_m;
    // Commands stop; elevation keeps coming.
    for _ in 0..10 {
        b.elevation(30.0);
        b.scan();
    }
    assert!(b.c.interlocks().active().contains(Interlocks::SRC_TIMEOUT));
    assert_eq!(b.c.jacks()[0].target_m, held, "target held");
    assert_eq!(b.c.mode(), Mode::Auto, "a timeout is not a fault");
    b.track(1, 30.0, 0.01, 0.0, 0.0, 2);
    assert!(!b.c.interlocks().active().contains(Interlocks::SRC_TIMEOUT));
}

#[test]
fn test_final_limit_allows_motion_away_in_controller() {
    let mut b = Bench::new(Settings::default());
    b.track(3, 30.0, 0.0, 0.0, 0.0, 2);
    b.request_mode(Mode::Standby);
    b.request_mode(Mode::Manual);
    b.position(0.01, 0.0, 0.0, 2);
    b.scans(10);
    b.img.limits[0] = LimitSwitches::FINAL_POS | LimitSwitches::PRE_POS;
    let out = b.scan();
    assert!(is_safe(&out));
    assert_eq!(b.c.mode(), Mode::Fault);
    b.send(SrcMessage::FaultAck(FaultAck {
        interlock_mask: Interlocks::FINAL_LIMIT,
    }));
    b.scan();
    assert_eq!(b.c.mode(), Mode::Off, "acknowledged while on the switch");
    b.request_mode(Mode::Standby);
    b.request_mode(Mode::Manual);
    b.position(0.02, 0.0, 0.0, 2);
    let out = b.scans(5);
    assert_eq!(out.dac_words[0], 0, "no motion further in");
    assert!(!out.enables.is_empty());
    b.position(0.0, 0.0, 0.0, 2);
    let out = b.scans(5);
    assert!(out.dac_words[0] < 0, "motion away allowed");
}

#[test]
fn test_transducer_fault_code_trips_at_once() {
    let mut b = Bench::new(Settings::default());
    b.track(3, 30.0, 0.0, 0.0, 0.0, 2);
    b.request_mode(Mode::Standby);
    b.request_mode(Mode::Auto);
    b.track(5, 30.0, 0.01, 0.0, 0.0, 2);
    b.img.adc_raw[4] = ADC_FAULT_CODE;
    let out = b.c.step(&b.img).clone();
    assert!(is_safe(&out));
    assert!(b.c.interlocks().latched().contains(Interlocks::XDCR_FAULT));
    assert!(b.c.interlocks().tripped_axes().contains(Axes::Z2));
}

#[test]
fn test_jam_trips_following_or_stuck_and_a_slow_jack_keeps_its_pair() {
    let mut b = Bench::new(Settings::default());
    b.track(3, 30.0, 0.0, 0.0, 0.0, 2);
    b.request_mode(Mode::Standby);
    b.request_mode(Mode::Auto);
    b.gain[0] = 0.0;
    b.track(40, 30.0, 0.01, 0.0, 0.0, 2);
    let l = b.c.interlocks().latched();
    assert!(
        l.intersects(Interlocks::XDCR_FAULT | Interlocks::FOLLOWING_ERR),
        "{l:?}"
    );
    assert_eq!(b.c.mode(), Mode::Fault);

    // A y jack at 60 % speed: the axis reference waits for it, so y2 keeps with it instead of
    // running ahead into the skew trip, and the pair moves at the slow jack's pace.
    let s = Settings::default();
    let cap =
        (s.position_loop.speed_limit_m_per_s * 2).to_f64() / s.position_loop.kp_per_s.to_f64();
    let mut b = Bench::new(s);
    b.track(3, 30.0, 0.0, 0.0, 0.0, 2);
    b.request_mode(Mode::Standby);
    b.request_mode(Mode::Auto);
    b.gain[1] = 0.6;
    let mut skew: f64 = 0.0;
    for _ in 0..1000 {
        b.track(1, 30.0, 0.0, 0.01, 0.0, 2);
        skew = skew.max((b.pos_m[1] - b.pos_m[2]).abs());
    }
    assert!(
        b.c.interlocks().latched().is_empty(),
        "a slow y jack: {:?}",
        b.c.interlocks().latched()
    );
    assert!(skew <= cap, "skew {skew} m, cap {cap} m");
    for j in [1, 2] {
        assert!((b.pos_m[j] - 0.01).abs() < 5e-6, "y{j} at {} m", b.pos_m[j]);
    }
}

#[test]
fn test_drive_fault_and_output_fault() {
    let mut b = Bench::new(Settings::default());
    b.track(3, 30.0, 0.0, 0.0, 0.0, 2);
    b.img.drive_ready = Drives::all() - Drives::ROTATION_B;
    b.send(SrcMessage::ModeRequest(Mode::Standby));
    b.scan();
    assert_eq!(b.last_ack().result, Err(ErrorCode::InterlockActive));
    b.img.drive_ready = Drives::all();
    b.request_mode(Mode::Standby);
    b.img.output_fault = true;
    let out = b.scan();
    assert!(is_safe(&out));
    assert!(b.c.interlocks().latched().contains(Interlocks::DRIVE_FAULT));
}

#[test]
fn test_watchdog_gap_and_overruns() {
    let mut b = Bench::new(Settings::default());
    b.scans(3);
    b.img.now_us = b.img.now_us.wrapping_add(100_000);
    b.scan();
    assert!(b.c.interlocks().latched().contains(Interlocks::WATCHDOG));
    let mut b = Bench::new(Settings::default());
    b.scans(2);
    for k in 0..3 {
        b.img.last_exec_us = 25_000;
        b.c.step(&b.img);
        b.img.now_us = b.img.now_us.wrapping_add(T_US);
        let latched =
            b.c.interlocks()
                .latched()
                .contains(Interlocks::SCAN_OVERRUN);
        assert_eq!(latched, k == 2, "third consecutive overrun trips");
    }
    assert_eq!(b.c.stats().overruns(), 3);
    assert_eq!(b.c.stats().max_us(), 25_000);
}

#[test]
fn test_watchdog_feed_withheld_exactly_when_the_scan_clock_stands_still() {
    let mut b = Bench::new(Settings::default());
    // The first scan has no predecessor to compare with: fed.
    assert!(b.c.step(&b.img).feed_watchdog);
    // Gaps between consecutive time stamps, a dead clock (0) among them; a gap of 2³² − 1
    // wraps to just before the previous stamp, and is an advance all the same.
    let gaps = [T_US, 0, 0, 0, T_US, 1, 0, T_US, 100_000, 0, u32::MAX, T_US];
    for (k, gap) in gaps.into_iter().enumerate() {
        b.img.now_us = b.img.now_us.wrapping_add(gap);
        let out = b.c.step(&b.img).clone();
        assert_eq!(out.feed_watchdog, gap != 0, "scan {k}, gap {gap} µs");
    }
    // In auto, with the drives enabled: the same, and the outputs are not touched by it.
    let mut b = Bench::new(Settings::default());
    b.track(3, 30.0, 0.0, 0.0, 0.0, 2);
    b.request_mode(Mode::Standby);
    b.request_mode(Mode::Auto);
    let out = b.track(5, 30.0, 0.01, 0.0, 0.0, 2);
    assert!(out.feed_watchdog && !out.enables.is_empty());
    b.img.now_us = b.img.now_us.wrapping_sub(T_US);
    let stalled = b.c.step(&b.img).clone();
    assert!(!stalled.feed_watchdog);
    assert_eq!(stalled.enables, Drives::all());
}

#[test]
fn test_rotation_feed_change_takes_shortest_way_and_lands() {
    let mut b = Bench::new(Settings::default());
    b.track(3, 30.0, 0.0, 0.0, 0.0, 2);
    b.request_mode(Mode::Standby);
    b.request_mode(Mode::Auto);
    // Feed 2 (0°) → feed 3 (+120°): CW; 120° takes 34 s.
    b.track(1800, 30.0, 0.0, 0.0, 0.0, 3);
    assert!((b.rot_deg - 120.0).abs() < 0.0022, "{}", b.rot_deg);
    let st = b.last_status.unwrap();
    assert!(st.flags.contains(StatusFlags::ROTATION_IN_POSITION));
    assert_eq!(st.feed, 3);
    // Feed 3 (+120°) → feed 1 (−120°): the short way through 180° leaves the range, so the
    // axis goes back through 0°.
    let mut min_seen = f64::MAX;
    let mut max_seen = f64::MIN;
    for _ in 0..3500 {
        b.track(1, 30.0, 0.0, 0.0, 0.0, 1);
        min_seen = min_seen.min(b.rot_deg);
        max_seen = max_seen.max(b.rot_deg);
    }
    assert!((b.rot_deg + 120.0).abs() < 0.0022, "{}", b.rot_deg);
    assert!(max_seen < 120.01 && min_seen > -120.01);
}

#[test]
fn test_step_is_deterministic() {
    let run = || {
        let mut b = Bench::new(Settings::default());
        b.track(3, 30.0, 0.0, 0.0, 0.0, 2);
        b.request_mode(Mode::Standby);
        b.request_mode(Mode::Auto);
        let mut outs = std::vec::Vec::new();
        for _ in 0..50 {
            outs.push(b.track(1, 30.0, 0.002, 0.001, 0.0, 3));
        }
        outs
    };
    assert_eq!(run(), run());
}

#[test]
fn test_elevation_stale_freezes_offsets() {
    let mut b = Bench::new(Settings::default());
    let pts = [
        TablePoint {
            elevation_udeg: 0,
            y_nm: 0,
            z_nm: 0,
        },
        TablePoint {
            elevation_udeg: 90_000_000,
            y_nm: 9_000_000,
            z_nm: 0,
        },
    ];
    b.download(&pts);
    b.track(3, 20.0, 0.0, 0.0, 0.0, 2);
    b.request_mode(Mode::Standby);
    b.request_mode(Mode::Auto);
    b.track(100, 20.0, 0.0, 0.0, 0.0, 2);
    let y_at_20 = b.c.offsets().y;
    assert!((y_at_20.to_f64() - 0.002).abs() < 1e-6);
    // Elevation link lost: commands continue, the offsets stay and the flag is raised.
    for _ in 0..30 {
        b.position(0.0, 0.0, 0.0, 2);
        b.scan();
    }
    assert!(b.c.interlocks().active().contains(Interlocks::ELEV_STALE));
    assert!(b
        .last_status
        .unwrap()
        .flags
        .contains(StatusFlags::ELEVATION_STALE));
    assert_eq!(b.c.offsets().y, y_at_20);
    assert_eq!(
        b.c.mode(),
        Mode::Auto,
        "tracking continues on frozen offsets"
    );
    // A fresh sample at 40°: the offsets follow again.
    b.track(20, 40.0, 0.0, 0.0, 0.0, 2);
    assert!(!b.c.interlocks().active().contains(Interlocks::ELEV_STALE));
    assert!((b.c.offsets().y.to_f64() - 0.004).abs() < 1e-6);
}

#[test]
fn test_manual_jog_moves_one_jack_within_skew_tolerance() {
    let mut b = Bench::new(Settings::default());
    b.track(3, 20.0, 0.0, 0.0, 0.0, 2);
    b.request_mode(Mode::Standby);
    b.request_mode(Mode::Manual);
    // Jog z1 up at 50 % speed for 3 s: it stops 1 mm (the skew tolerance) above z2/z3.
    for _ in 0..150 {
        b.send(SrcMessage::Jog(Jog {
            axis: JogAxis::Jack(crate::image::Jack::Z1),
            speed_permille: 500,
        }));
        b.scan();
        assert_eq!(b.last_ack().result, Ok(()));
    }
    let t = b.c.jacks()[3].target_m.to_f64();
    assert!((t - 0.001).abs() < 3e-5, "z1 target {t}");
    assert_eq!(b.c.jacks()[4].target_m, Metres::ZERO);
    b.scans(100);
    assert!((b.pos_m[3] - t).abs() < 5e-6);
    assert!(
        b.c.interlocks().latched().is_empty(),
        "a commanded skew is no fault"
    );
    // The rotation jogs too, and stops when the SRC goes quiet.
    for _ in 0..50 {
        b.send(SrcMessage::Jog(Jog {
            axis: JogAxis::Rotation,
            speed_permille: -250,
        }));
        b.scan();
    }
    let target = b.c.rotation().target_deg().to_f64();
    assert!((target + 1.0).abs() < 0.05, "1 deg/s for 1 s: {target}");
    // The jog goes on until the SRC timeout (100 ms = 0.1 deg at 1 deg/s), then holds.
    b.scans(10);
    let held = b.c.rotation().target_deg().to_f64();
    assert!(held < target && held > target - 0.1 - 0.021, "{held}");
    assert!(b.c.interlocks().active().contains(Interlocks::SRC_TIMEOUT));
    b.scans(10);
    assert_eq!(b.c.rotation().target_deg().to_f64(), held);
}

#[test]
fn test_auto_command_plus_offset_beyond_travel_is_refused() {
    let mut b = Bench::new(Settings::default());
    let pts = [TablePoint {
        elevation_udeg: 45_000_000,
        y_nm: 100_000_000,
        z_nm: 0,
    }];
    b.download(&pts);
    b.track(3, 45.0, 0.0, 0.0, 0.0, 2);
    b.request_mode(Mode::Standby);
    b.request_mode(Mode::Auto);
    let acks = b.acks.len();
    b.track(3, 45.0, 0.0, 0.02, 0.0, 2);
    // Accepted position commands are acknowledged by the status alone (PROTOCOL.md §3).
    assert_eq!(b.acks.len(), acks, "no ack frame for an accepted command");
    let st = b.last_status.unwrap();
    assert!(st.flags.contains(StatusFlags::POSITION_ACCEPTED));
    assert_eq!(
        st.last_position_seq,
        b.src_seq - 1,
        "0.12 m is inside +0.127 m"
    );
    let refused_seq = b.src_seq;
    b.position(0.0, 0.03, 0.0, 2);
    b.scan();
    assert_eq!(b.last_ack().result, Err(ErrorCode::CommandOutsideTravel));
    assert_eq!(b.last_ack().acked_seq, refused_seq);
    assert_eq!(b.last_ack().acked_type, crate::protocol::TYPE_POSITION);
    assert_eq!(
        b.last_status.unwrap().last_position_seq,
        refused_seq - 1,
        "refused: unchanged"
    );
    assert_eq!(
        b.c.jacks()[1].target_m.to_f64(),
        (0.12f64 * 16_777_216.0).round() / 16_777_216.0
    );
}

#[test]
fn test_standby_holds_rotation_until_auto() {
    let mut b = Bench::new(Settings::default());
    b.track(3, 20.0, 0.0, 0.0, 0.0, 2);
    b.request_mode(Mode::Standby);
    // Feed 3 commanded while in standby: nothing moves.
    b.track(50, 20.0, 0.002, 0.0, 0.0, 3);
    assert_eq!(b.rot_deg, 0.0);
    assert!(b.pos_m[0].abs() < 1e-9);
    // In auto the stored command is taken up.
    b.request_mode(Mode::Auto);
    b.track(50, 20.0, 0.002, 0.0, 0.0, 3);
    assert!(b.rot_deg > 0.5 && b.pos_m[0] > 0.001);
}

#[test]
fn test_status_and_eleven_acks_fit_one_scan() {
    let mut b = Bench::new(Settings::default());
    for _ in 0..13 {
        b.send(SrcMessage::FaultAck(FaultAck {
            interlock_mask: Interlocks::empty(),
        }));
    }
    let out = b.scan();
    assert!(out.src_tx.len() <= crate::image::LINK_BYTES);
    assert_eq!(b.acks.len(), MAX_ACKS_PER_SCAN);
    assert_eq!(b.c.acks_dropped(), 2);
    assert!(b.last_status.is_some());
}

/// The whole run state must leave room in the 8 KiB static-RAM budget of the target for the
/// cabinet's input image (576 B) and the stack: at most 6 KiB on the host (usize is wider
/// here than on the Cortex-M4, so the target's figure is no larger). Of today's 5664 B the
/// offset-table store (active table + download buffer) takes 4056 B.
#[test]
fn test_controller_fits_ram_budget() {
    assert!(core::mem::size_of::<Controller>() <= 6 * 1024);
}
