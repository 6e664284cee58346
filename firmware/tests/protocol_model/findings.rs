//! Minimal reproducers of the disagreements the model found between the controller and
//! PROTOCOL.md / the module docs (`model::FINDINGS`), scan by scan, with the bytes on the SRC
//! link. One that fails today is `#[ignore]`d with its finding; run those with
//! `cargo test -p firmware --test protocol_model findings -- --ignored`. When one passes, drop
//! its `#[ignore]` and its tag from `tolerated()` in `main.rs`; it stays as a regression test.
//! F1, F3 and F4 were decided in PROTOCOL.md (§3 manual, §3/§5 FINAL_LIMIT, §3 manual part by
//! part) and F5 fixed in the controller (entering manual holds); they pass as it reads now, and
//! the model tolerates no disagreement with them. F2 is open.
//!
//! Image of every scan unless said otherwise (the healthy image of issue 8): ADC words 0,
//! limits 0, drive_ready 0xFF, e-stop closed, home switch actuated, `now_us` = 5 000 +
//! 20 000·k in scan k, `last_exec_us` 400.

use firmware::controller::Controller;
use firmware::image::{Drives, InputImage, LimitSwitches, OutputImage, ADC_CHANNELS, LIMIT_AXES};
use firmware::interlocks::Interlocks;
use firmware::protocol::{Ack, Mode, SrdcDecoder, SrdcMessage, Status, DEFAULT_RESYNC_AFTER_US};
use firmware::settings::Settings;

use crate::wire::{self, body, ty};

fn hex(s: &str) -> Vec<u8> {
    s.split_whitespace()
        .map(|b| u8::from_str_radix(b, 16).expect("hex"))
        .collect()
}

/// Runs scans on one controller: `scan(k, src, asc, edit)`.
struct Bench(Controller);

impl Bench {
    fn new() -> Self {
        Bench(Controller::new(Settings::default()).expect("default settings"))
    }

    fn scan(
        &mut self,
        k: u32,
        src: &[u8],
        asc: &[u8],
        edit: impl FnOnce(&mut InputImage),
    ) -> (Status, Vec<Ack>, OutputImage) {
        let mut img = InputImage::failsafe(5_000 + 20_000 * k);
        img.last_exec_us = 400;
        img.adc_raw = [0; ADC_CHANNELS];
        img.limits = [LimitSwitches::empty(); LIMIT_AXES];
        img.drive_ready = Drives::all();
        img.estop_ok = true;
        img.rotation_home = true;
        img.src_rx.extend_from_slice(src).expect("fits");
        img.asc_rx.extend_from_slice(asc).expect("fits");
        edit(&mut img);
        let out = self.0.step(&img).clone();
        let mut d = SrdcDecoder::new(DEFAULT_RESYNC_AFTER_US);
        let (mut status, mut acks) = (None, Vec::new());
        for &b in out.src_tx.iter() {
            if let Some(Ok(rx)) = d.push(b, 0) {
                match rx.message {
                    SrdcMessage::Status(s) => status = Some(s),
                    SrdcMessage::Ack(a) => acks.push(a),
                }
            }
        }
        (status.expect("a status every scan"), acks, out)
    }
}

/// Elevation 45° on the ASC link, seq 7 and 8.
const ELEVATION_45_SEQ7: &str = "00 03 20 07 07 40 A5 AE 02 BA 71 00";
const ELEVATION_45_SEQ8: &str = "00 03 20 08 07 40 A5 AE 02 B9 B4 00";

/// F1, decided. §3: "in `manual` mode a command is the absolute target of the jacks and the
/// rotation when it differs from the command before it: entering manual holds every axis where
/// it is, and the SRC repeating its last command … moves nothing"; §5 `feed`: 0 "while held
/// where it was on entering manual". With the ring at 30° and the command of `off` (feed cone
/// 2, 0°) repeated in manual, nothing moves; a changed command is the absolute target.
///
/// | scan | image | SRC link | expected |
/// |---|---|---|---|
/// | 1 | rotation word 300 000 (30°), home off | position 0, 0, 0, feed 2 (seq 100) | off: stored |
/// | 2 | same | mode standby (101) | |
/// | 3 | same | mode manual (102) | held |
/// | 4 | same | position 0, 0, 0, feed 2 (103) | accepted, feed 0, errors 0 |
/// | 5 | same | the same command (104) | feed 0, errors 0 |
/// | 6 | same | position 1 mm, 0, 0, feed 1 (105) | feed 1, x error 1 mm |
/// | 7 | same | the same command (106) | x error unchanged |
#[test]
fn findings_f1_manual_applies_a_command_when_it_changes() {
    let mut b = Bench::new();
    let ring_at_30 = |img: &mut InputImage| {
        img.adc_raw[6] = 300_000;
        img.rotation_home = false;
    };
    let frames = [
        "00 03 01 64 01 01 01 01 01 01 01 01 01 01 01 01 02 02 01 01 01 03 59 6E 00",
        "00 03 02 65 04 01 12 09 00",
        "00 03 02 66 04 02 21 60 00",
        "00 03 01 67 01 01 01 01 01 01 01 01 01 01 01 01 02 02 01 01 01 03 59 1C 00",
        "00 03 01 68 01 01 01 01 01 01 01 01 01 01 01 01 02 02 01 01 01 03 78 B6 00",
    ];
    for (k, f) in frames.iter().enumerate() {
        let (s, acks, _) = b.scan(k as u32 + 1, &hex(f), &[], ring_at_30);
        assert!(
            acks.iter().all(|a| a.result.is_ok()),
            "scan {}: {acks:?}",
            k + 1
        );
        if k >= 3 {
            assert_eq!(s.mode, Mode::Manual);
            assert_eq!(s.last_position_seq, 100 + k as u16, "accepted");
            assert_eq!(s.feed, 0, "scan {}: held where it was, a free angle", k + 1);
            assert_eq!(s.rotation_error_udeg, 0, "scan {}: the ring held", k + 1);
            assert_eq!(s.jack_error_nm, [0; 6], "scan {}: the jacks held", k + 1);
        }
    }
    let changed = wire::frame(ty::POSITION, 105, &body::position(1_000_000, 0, 0, 1, 0));
    let (s, _, _) = b.scan(6, &changed, &[], ring_at_30);
    assert_eq!(s.feed, 1, "the changed command's feed cone");
    let moved = s.jack_error_nm[0];
    assert!((moved - 1_000_000).abs() <= 60, "x to 1 mm: error {moved}");
    let again = wire::frame(ty::POSITION, 106, &body::position(1_000_000, 0, 0, 1, 0));
    let (s, _, _) = b.scan(7, &again, &[], ring_at_30);
    assert_eq!(s.feed, 1);
    assert_eq!(
        s.jack_error_nm[0], moved,
        "the repeated command moves nothing further"
    );
}

/// F2. `rotation.rs` docs: "the rate demand is the profile speed plus Kp·(profile − measured),
/// clamped to v_max" (Table 1: 4 deg/s = 19 418 counts per drive above the preload fade).
/// Auto with feed 3 (120°) and an ideal ring (the encoder follows the mean of the two drives,
/// 4 854.5 counts per deg/s); once the profile cruises at 4 deg/s the encoder stops (a jammed
/// ring or a frozen encoder). In the 25 scans until the stuck-reading interlock trips
/// (XDCR_FAULT, 0.5 s) the drives are commanded beyond 4 deg/s: 4 + Kp·(profile − angle)
/// grows by 0.4 deg/s per scan.
///
/// Scan 1: mode standby (seq 100) + elevation 45° (seq 7); scan 2: mode auto (101) + elevation
/// (8); scans 3-300: position 0, 0, 0, feed 3 (seq 102, 103, …; scan 3's frame
/// `00 03 01 66 01 01 01 01 01 01 01 01 01 01 01 01 02 03 01 01 01 03 17 68 00`), an elevation
/// sample every scan, the rotation word integrated from the DAC words, the home switch actuated
/// within 0.4° of 0°; from scan 300 on the rotation word stays where it is.
#[test]
#[ignore = "finding F2: the rotation rate demand is not clamped to 4 deg/s"]
fn findings_f2_rotation_rate_demand_is_clamped() {
    let mut b = Bench::new();
    b.scan(
        1,
        &hex("00 03 02 64 04 01 22 3E 00"),
        &hex(ELEVATION_45_SEQ7),
        |_| {},
    );
    b.scan(
        2,
        &hex("00 03 02 65 04 03 50 29 00"),
        &hex(ELEVATION_45_SEQ8),
        |_| {},
    );
    let mut angle_deg = 0.0f64;
    let mut worst = 0i16;
    let mut cruising = 0i16;
    for k in 3..330u32 {
        let seq = 99 + k as u16;
        let src = wire::frame(ty::POSITION, seq, &body::position(0, 0, 0, 3, 0));
        let asc = wire::frame(ty::ELEVATION, 6 + k as u16, &45_000_000i32.to_le_bytes());
        if k == 3 {
            assert_eq!(
                src,
                hex("00 03 01 66 01 01 01 01 01 01 01 01 01 01 01 01 02 03 01 01 01 03 17 68 00")
            );
        }
        let word = (angle_deg / 1e-4).round() as i32;
        let (s, _, out) = b.scan(k, &src, &asc, |img| {
            img.adc_raw[6] = word;
            img.rotation_home = angle_deg.abs() <= 0.4;
        });
        if s.mode == Mode::Fault {
            assert!(k > 300, "a trip before the encoder stopped (scan {k})");
            break;
        }
        assert_eq!(s.mode, Mode::Auto, "scan {k}");
        if k < 300 {
            let rate = (f64::from(out.dac_words[6]) + f64::from(out.dac_words[7])) / 2.0 / 4854.5;
            angle_deg += rate * 0.02;
            cruising = out.dac_words[6];
        } else {
            worst = worst
                .max(out.dac_words[6].abs())
                .max(out.dac_words[7].abs());
        }
    }
    assert!(
        cruising > 19_000,
        "cruising at 4 deg/s before the stop: {cruising}"
    );
    assert!(
        worst <= 19_419,
        "rotation drive word {worst} beyond 4 deg/s"
    );
}

/// F3, decided. §5: FINAL_LIMIT "latched on its rising edge, active while it is held …
/// acknowledgeable from the scan after the edge even while held"; §3: the acknowledge that
/// clears what can be cleared is `latched & !active` plus FINAL_LIMIT if latched.
///
/// | scan | image | SRC link | expected |
/// |---|---|---|---|
/// | 1 | healthy | — | |
/// | 2 | `limits[0] = FINAL_POS` | — | latched and active 0x8, fault |
/// | 3 | same | — | active 0x8 (held) |
/// | 4 | same | fault acknowledge 0x8 (seq 100) `00 03 03 64 02 08 01 01 03 36 F5 00` | accepted, off |
/// | 5 | healthy | — | |
/// | 6 | `limits[0] = FINAL_POS` (a new edge) | fault acknowledge 0x8 (seq 101) | refused, code 4 |
#[test]
fn findings_f3_final_limit_active_while_held_acknowledgeable_after_its_edge() {
    let mut b = Bench::new();
    let on_switch = |img: &mut InputImage| img.limits[0] = LimitSwitches::FINAL_POS;
    b.scan(1, &[], &[], |_| {});
    let (s, _, _) = b.scan(2, &[], &[], on_switch);
    assert_eq!(s.mode, Mode::Fault);
    assert!(s.latched_interlocks.contains(Interlocks::FINAL_LIMIT));
    assert!(s.active_interlocks.contains(Interlocks::FINAL_LIMIT));
    let (held, _, _) = b.scan(3, &[], &[], on_switch);
    assert!(
        held.active_interlocks.contains(Interlocks::FINAL_LIMIT),
        "active while held (§5)"
    );
    let (s, acks, _) = b.scan(
        4,
        &hex("00 03 03 64 02 08 01 01 03 36 F5 00"),
        &[],
        on_switch,
    );
    assert_eq!(acks[0].result, Ok(()), "acknowledgeable while held (§5)");
    assert!(s.latched_interlocks.is_empty());
    assert_eq!(s.mode, Mode::Off);
    b.scan(5, &[], &[], |_| {});
    let ack = wire::frame(ty::FAULT_ACK, 101, &body::fault_ack(0x8));
    let (s, acks, _) = b.scan(6, &ack, &[], on_switch);
    assert_eq!(
        acks[0].result,
        Err(firmware::protocol::ErrorCode::InterlockActive),
        "not in the scan of the edge"
    );
    assert!(s.latched_interlocks.contains(Interlocks::FINAL_LIMIT));
}

/// F4, decided. The controller re-aimed the rotation only when the command's rotation part
/// changed, but re-targeted the jacks when any part changed. §3 now reads: in manual "the pose
/// part (`x_nm`, `y_nm`, `z_nm`) is the absolute target of the jacks when it differs from the
/// previous command's pose part; the rotation part (`feed`, `angle_udeg`) is the absolute
/// target of the rotation when it differs from the previous command's rotation part". A
/// command that changes x only, after a rotation jog, moves x and leaves the ring where the jog
/// put it (`feed` 0); one that changes the feed only, after a jack jog, turns the ring and
/// leaves the jogged jack where it is.
///
/// | scan | image | SRC link | expected |
/// |---|---|---|---|
/// | 1 | healthy (ring at 0°, feed cone 2) | position 0, 0, 0, feed 2 (seq 100) | off: stored |
/// | 2 | same | mode standby (101) | |
/// | 3 | same | mode manual (102) | |
/// | 4-8 | same | jog rotation +100 ‰ (103-107) | the target turns, feed 0 |
/// | 9 | same | jog rotation 0 (108) | stops |
/// | 10 | same | position 1 mm, 0, 0, feed 2 (109) | x error 1 mm, rotation error unchanged, feed 0 |
/// | 11-15 | same | jog y1 +500 ‰ (110-114) | the y1 target moves |
/// | 16 | same | jog y1 0 (115) | stops |
/// | 17 | same | position 1 mm, 0, 0, feed 1 (116) | feed 1, x and y1 errors unchanged |
#[test]
fn findings_f4_manual_applies_each_part_of_a_command_when_that_part_changes() {
    let mut b = Bench::new();
    let scan = |b: &mut Bench, k: u32, msg_type: u8, body: &[u8]| {
        let f = wire::frame(msg_type, 99 + k as u16, body);
        let (s, acks, _) = b.scan(k, &f, &[], |_| {});
        assert!(acks.iter().all(|a| a.result.is_ok()), "scan {k}: {acks:?}");
        s
    };
    scan(&mut b, 1, ty::POSITION, &body::position(0, 0, 0, 2, 0));
    scan(&mut b, 2, ty::MODE, &[1]);
    scan(&mut b, 3, ty::MODE, &[2]);
    for k in 4..=8 {
        scan(&mut b, k, ty::JOG, &body::jog(6, 100));
    }
    let s = scan(&mut b, 9, ty::JOG, &body::jog(6, 0));
    assert_eq!(s.mode, Mode::Manual);
    assert_eq!(s.feed, 0, "after a jog");
    let jogged = s.rotation_error_udeg;
    assert!(jogged > 0, "jogged: {jogged}");
    let s = scan(
        &mut b,
        10,
        ty::POSITION,
        &body::position(1_000_000, 0, 0, 2, 0),
    );
    assert_eq!(s.mode, Mode::Manual);
    let x = s.jack_error_nm[0];
    assert!((x - 1_000_000).abs() <= 60, "x applied: {x}");
    assert_eq!(
        s.feed, 0,
        "the rotation part unchanged: still the jogged free angle"
    );
    assert_eq!(
        s.rotation_error_udeg, jogged,
        "the rotation jog is not undone"
    );
    for k in 11..=15 {
        scan(&mut b, k, ty::JOG, &body::jog(1, 500));
    }
    let s = scan(&mut b, 16, ty::JOG, &body::jog(1, 0));
    let y1 = s.jack_error_nm[1];
    assert!(y1 > 0, "y1 jogged: {y1}");
    let s = scan(
        &mut b,
        17,
        ty::POSITION,
        &body::position(1_000_000, 0, 0, 1, 0),
    );
    assert_eq!(s.feed, 1, "the changed rotation part applied");
    assert_eq!(s.jack_error_nm[1], y1, "the y1 jog is not undone");
    assert_eq!(s.jack_error_nm[0], x, "the pose part unchanged");
}

/// F5, fixed. §3: "entering manual from another mode holds every axis where it is" (§5
/// `feed`: 0 "while held where it was on entering manual"). Entering manual from auto kept the
/// targets auto set: the jacks went on to the commanded pose and the ring to the commanded
/// cone. Now the jack targets are the measured positions, the ring stops within its
/// acceleration limit and `feed` is 0.
///
/// | scan | image | SRC link | expected |
/// |---|---|---|---|
/// | 1 | rotation word 300 000 (30°), home off | mode standby (100) + elevation 45° (seq 7) | |
/// | 2 | same | mode auto (101) + elevation (8) | |
/// | 3 | same | position 1 mm, 0, 0, feed 2 (102) + elevation (9) | auto: x to 1 mm, ring to 0° |
/// | 4 | same | mode manual (103) + elevation (10) | held: feed 0, errors within stopping distance |
#[test]
fn findings_f5_entering_manual_from_auto_holds() {
    let mut b = Bench::new();
    let ring_at_30 = |img: &mut InputImage| {
        img.adc_raw[6] = 300_000;
        img.rotation_home = false;
    };
    let mut scan = |k: u32, msg_type: u8, body: &[u8]| {
        let f = wire::frame(msg_type, 99 + k as u16, body);
        let asc = wire::frame(ty::ELEVATION, 6 + k as u16, &45_000_000i32.to_le_bytes());
        let (s, acks, _) = b.scan(k, &f, &asc, ring_at_30);
        assert!(acks.iter().all(|a| a.result.is_ok()), "scan {k}: {acks:?}");
        s
    };
    scan(1, ty::MODE, &[1]);
    scan(2, ty::MODE, &[3]);
    let s = scan(3, ty::POSITION, &body::position(1_000_000, 0, 0, 2, 0));
    assert_eq!(s.mode, Mode::Auto);
    assert_eq!(s.feed, 2, "auto aims at the command's cone");
    let s = scan(4, ty::MODE, &[2]);
    assert_eq!(s.mode, Mode::Manual);
    assert_eq!(s.feed, 0, "held where it was (30°), a free angle");
    assert!(
        s.rotation_error_udeg.abs() <= 100_000,
        "the ring held at 30°: error {}",
        s.rotation_error_udeg
    );
    assert!(
        s.jack_error_nm.iter().all(|e| e.abs() <= 150_000),
        "the jacks held: errors {:?}",
        s.jack_error_nm
    );
}
