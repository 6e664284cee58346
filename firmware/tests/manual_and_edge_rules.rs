//! Rules PROTOCOL.md states that a reference model of the protocol found ambiguous or the
//! controller broke (issue 8's model-based test, findings F1, F3, F4 and F5), pinned through
//! the public API:
//!
//! - §3: in manual a position command sets the absolute targets of the jacks and the rotation
//!   when it differs from the command before it; entering manual holds every axis, and the
//!   SRC repeating its last command moves nothing.
//! - §3 (F5): entering manual from auto holds every axis where it is: the jack targets are the
//!   measured positions, the rotation stops as soon as its acceleration limit allows, `feed` 0.
//! - §3 (F4): in manual the pose part (x, y, z) and the rotation part of a command are each
//!   applied when that part differs from the previous command's: a jog of the other part is
//!   not undone.
//! - §3/§5: `FINAL_LIMIT` is active while its switch is held, and from the scan after its edge
//!   an acknowledge that names it is accepted.

mod common;

use firmware::controller::Controller;
use firmware::image::{InputImage, LimitSwitches, ADC_CHANNELS, ADC_RESOLVER, LIMIT_AXES};
use firmware::interlocks::Interlocks;
use firmware::mode::Mode;
use firmware::protocol::{
    Ack, AscMessage, ErrorCode, FaultAck, FeedCone, Jog, JogAxis, Message, PositionCommand,
    RotationCommand, SrcMessage, Status,
};
use firmware::settings::Settings;
use firmware::units::DegreesPerSecond;

struct Bench {
    c: Controller,
    k: u32,
    seq: u16,
    rotation_word: i32,
    /// Send an elevation sample (45°) with every scan.
    elevation: bool,
    /// An ideal plant: after each scan the ring is where the profile is and each jack has
    /// moved by its speed demand (else the readings stay where they are).
    follow: bool,
    jack_m: [f64; 6],
    /// Each jack's speed over the last period [m/s], which its resolver reads.
    jack_v: [f64; 6],
}

impl Bench {
    fn new(rotation_deg: f64) -> Self {
        Self {
            c: Controller::new(Settings::default()).unwrap(),
            k: 0,
            seq: 100,
            rotation_word: (rotation_deg * 1e4).round() as i32,
            elevation: false,
            follow: false,
            jack_m: [0.0; 6],
            jack_v: [0.0; 6],
        }
    }

    fn scan(
        &mut self,
        msgs: &[SrcMessage],
        edit: impl FnOnce(&mut InputImage),
    ) -> (Status, Vec<Ack>) {
        self.k += 1;
        let mut img = InputImage::failsafe(5_000 + 20_000 * self.k);
        img.adc_raw = [0; ADC_CHANNELS];
        img.adc_raw[6] = self.rotation_word;
        for (w, m) in img.adc_raw.iter_mut().zip(self.jack_m) {
            *w = (m * 1e7).round() as i32;
        }
        // The resolvers read the speed each motor made over the last period.
        let g = f64::from(self.c.settings().dac.counts_per_m_per_s().unwrap().get());
        for (w, v) in img.adc_raw[ADC_RESOLVER].iter_mut().zip(self.jack_v) {
            *w = (v * g * 256.0).round() as i32;
        }
        img.limits = [LimitSwitches::empty(); LIMIT_AXES];
        img.drive_ready = firmware::image::Drives::all();
        img.estop_ok = true;
        img.rotation_home = self.rotation_word.abs() < 10;
        for m in msgs {
            m.encode_into(self.seq, &mut img.src_rx).unwrap();
            self.seq += 1;
        }
        if self.elevation {
            AscMessage::Elevation {
                elevation_udeg: 45_000_000,
            }
            .encode_into(self.k as u16, &mut img.asc_rx)
            .unwrap();
        }
        edit(&mut img);
        let out = self.c.step(&img).clone();
        if self.follow {
            self.rotation_word = (self.c.rotation().profile_deg().to_f64() * 1e4).round() as i32;
            for ((m, v), j) in self
                .jack_m
                .iter_mut()
                .zip(self.jack_v.iter_mut())
                .zip(self.c.jacks())
            {
                *v = j.speed_m_per_s().to_f64();
                *m += *v * 0.02;
            }
        }
        common::decode_tx(&out)
    }
}

fn position(x_nm: i32, feed: u8) -> SrcMessage {
    SrcMessage::Position(PositionCommand {
        x_nm,
        y_nm: 0,
        z_nm: 0,
        rotation: RotationCommand::Feed(FeedCone::new(feed).unwrap()),
    })
}

#[test]
fn test_manual_applies_a_command_when_it_changes_and_holds_on_entry() {
    // The ring at 30°, every command selecting feed 2 (0°), x 0.
    let mut b = Bench::new(30.0);
    b.scan(&[position(0, 2)], |_| {});
    b.scan(&[SrcMessage::ModeRequest(Mode::Standby)], |_| {});
    b.scan(&[SrcMessage::ModeRequest(Mode::Manual)], |_| {});
    assert_eq!(b.c.mode(), Mode::Manual);
    // The same command again, twice: nothing moves (entering manual held every axis).
    for _ in 0..2 {
        let (status, acks) = b.scan(&[position(0, 2)], |_| {});
        assert!(acks.is_empty(), "accepted: {acks:?}");
        assert_eq!(status.jack_error_nm, [0; 6]);
        assert_eq!(status.rotation_error_udeg, 0, "held where it was");
    }
    // A changed command is the absolute target: x moves to 1 mm, the ring turns to feed 1.
    let (status, _) = b.scan(&[position(1_000_000, 1)], |_| {});
    let moved = status.jack_error_nm[0];
    assert!(
        (moved - 1_000_000).abs() <= 60,
        "1 mm to the 2⁻²⁴ m grid: {moved}"
    );
    assert_eq!(b.c.rotation().feed(), 1);
    assert!((b.c.rotation().target_deg().to_f64() - -120.0).abs() < 1e-3);
    // Repeating it changes nothing further (jogs in between would not be undone).
    let (status, _) = b.scan(&[position(1_000_000, 1)], |_| {});
    assert_eq!(status.jack_error_nm[0], moved);
}

#[test]
fn test_entering_manual_from_auto_holds_every_axis_where_it_is() {
    // Auto moving on an ideal plant: x towards 1 mm, the ring from 30° towards feed 2 (0°).
    let mut b = Bench::new(30.0);
    b.elevation = true;
    b.follow = true;
    b.scan(&[SrcMessage::ModeRequest(Mode::Standby)], |_| {});
    b.scan(&[SrcMessage::ModeRequest(Mode::Auto)], |_| {});
    for _ in 0..30 {
        let (status, acks) = b.scan(&[position(1_000_000, 2)], |_| {});
        assert!(acks.is_empty(), "accepted: {acks:?}");
        assert_eq!(status.mode, Mode::Auto);
    }
    let r = *b.c.rotation();
    assert_eq!(r.feed(), 2, "auto aims at the command's cone");
    let v0 = r.profile_speed();
    assert!(v0.to_f64() < -0.5, "the ring turning towards 0°: {v0}");
    let x0 = b.c.jacks()[0];
    assert!(x0.speed_m_per_s().to_f64() > 0.0, "x moving");
    assert!(x0.target_m.to_f64() > 0.000_99, "x aimed at 1 mm");

    // Manual: the jack targets are where the jacks are, the rotation target is where its
    // profile comes to rest decelerating at the limit, the feed a free angle.
    let measured: Vec<_> = b.c.jacks().iter().map(|j| j.measured_m).collect();
    let (status, acks) = b.scan(&[SrcMessage::ModeRequest(Mode::Manual)], |_| {});
    assert_eq!(acks[0].result, Ok(()));
    assert_eq!(status.mode, Mode::Manual);
    assert_eq!(status.feed, 0, "held where it was: a free angle");
    for (i, j) in b.c.jacks().iter().enumerate() {
        // The scan's reading (the plant moved on by one scan's travel since `measured`).
        assert_eq!(
            j.target_m, j.measured_m,
            "jack {i}: target = measured position"
        );
        assert!(
            (j.target_m - measured[i]).abs().to_f64() < 30e-6,
            "jack {i}"
        );
    }
    let held: Vec<_> = b.c.jacks().iter().map(|j| j.target_m).collect();
    assert!(
        held[0].to_f64() < 0.000_99,
        "x stopped short of 1 mm: {}",
        held[0]
    );
    let s = b.c.settings().rotation;
    let step =
        b.c.settings()
            .position_loop
            .scan_period()
            .unwrap()
            .speed_step(s.accel_deg_per_s2);
    let target = b.c.rotation().target_deg();
    // The stop: |v|²/(2a) on the discrete trapezoid, far short of the command's 0°.
    let v = v0.to_f64();
    let braking = v * v / (2.0 * s.accel_deg_per_s2.to_f64());
    let d = b.c.rotation().profile_deg().to_f64() - target.to_f64();
    assert!(
        d >= 0.0 && d <= braking + 1e-3,
        "stopping distance {d} deg (v {v} deg/s, at most {braking})"
    );
    assert!(
        target.to_f64() > 29.0,
        "not on to the commanded 0°: {target}"
    );
    // From there the profile decelerates within the limit and lands on that target as soon as
    // the limit allows;
    // the jacks come to rest near where they were: within the loop's stopping distance from
    // 1.27 mm/s at 0.025 m/s² (v²/2a = 32 µm) plus a scan's travel (25 µm).
    let mut prev = b.c.rotation().profile_speed();
    let mut stopped = None;
    for k in 0..200 {
        let (status, _) = b.scan(&[position(1_000_000, 2)], |_| {});
        assert_eq!(
            status.feed, 0,
            "scan {k}: the repeated command moves nothing"
        );
        assert!(
            status.jack_error_nm.iter().all(|e| e.abs() <= 60_000),
            "scan {k}: jacks held {:?}",
            status.jack_error_nm
        );
        let r = b.c.rotation();
        assert_eq!(r.target_deg(), target, "scan {k}: the stop's target holds");
        let v = r.profile_speed();
        assert!(
            v <= DegreesPerSecond::ZERO && v >= prev && v <= prev + step,
            "scan {k}: decelerating within the limit, {prev} to {v}"
        );
        if v == DegreesPerSecond::ZERO && r.profile_deg() == target && stopped.is_none() {
            stopped = Some(k + 1);
        }
        prev = v;
    }
    // As soon as the acceleration limit allows: |v0|/(a·T) scans (a few more for the rounding
    // of the braking curve and its landing).
    let n = (v0.abs().to_f64() / step.to_f64()).ceil() as usize;
    let stopped = stopped.expect("at rest on the stop");
    assert!(stopped <= n + 5, "at rest after {stopped} scans, not {n}");
    let r = b.c.rotation();
    assert_eq!(r.profile_speed(), DegreesPerSecond::ZERO);
    assert_eq!(r.profile_deg(), target, "landed on the stopping point");
    assert_eq!(b.c.mode(), Mode::Manual, "no trip");
    for (i, j) in b.c.jacks().iter().enumerate() {
        assert_eq!(j.speed_m_per_s().to_bits(), 0, "jack {i} at rest");
        assert_eq!(j.target_m, held[i], "jack {i}: held, not on to 1 mm");
    }
}

fn jog(axis: JogAxis, speed_permille: i16) -> SrcMessage {
    SrcMessage::Jog(Jog {
        axis,
        speed_permille,
    })
}

#[test]
fn test_manual_applies_the_pose_and_the_rotation_part_each_when_that_part_changes() {
    let mut b = Bench::new(0.0);
    b.scan(&[position(0, 2)], |_| {});
    b.scan(&[SrcMessage::ModeRequest(Mode::Standby)], |_| {});
    b.scan(&[SrcMessage::ModeRequest(Mode::Manual)], |_| {});
    // Jog the rotation, then change x only: x is applied, the ring stays where the jog put it.
    for _ in 0..5 {
        b.scan(&[jog(JogAxis::Rotation, 100)], |_| {});
    }
    b.scan(&[jog(JogAxis::Rotation, 0)], |_| {});
    let jogged = b.c.rotation().target_deg();
    assert!(jogged.to_f64() > 0.0, "jogged: {jogged}");
    let (status, acks) = b.scan(&[position(1_000_000, 2)], |_| {});
    assert!(acks.is_empty(), "accepted: {acks:?}");
    assert!(
        (status.jack_error_nm[0] - 1_000_000).abs() <= 60,
        "the changed pose applied: {}",
        status.jack_error_nm[0]
    );
    assert_eq!(
        b.c.rotation().target_deg(),
        jogged,
        "the rotation part is unchanged"
    );
    assert_eq!(status.feed, 0, "still a free angle after the jog");

    // Jog jack y1, then change the rotation only: the ring turns to feed 1, y1 stays jogged.
    for _ in 0..5 {
        b.scan(
            &[jog(JogAxis::Jack(firmware::image::Jack::Y1), 500)],
            |_| {},
        );
    }
    b.scan(&[jog(JogAxis::Jack(firmware::image::Jack::Y1), 0)], |_| {});
    let y1 = b.c.jacks()[1].target_m;
    assert!(y1.to_f64() > 0.0, "y1 jogged: {y1}");
    let x = b.c.jacks()[0].target_m;
    let (status, acks) = b.scan(&[position(1_000_000, 1)], |_| {});
    assert!(acks.is_empty(), "accepted: {acks:?}");
    assert_eq!(status.feed, 1, "the changed rotation part applied");
    assert!((b.c.rotation().target_deg().to_f64() - -120.0).abs() < 1e-3);
    assert_eq!(b.c.jacks()[1].target_m, y1, "the y1 jog is not undone");
    assert_eq!(b.c.jacks()[0].target_m, x, "the pose part is unchanged");

    // Both parts changed: both applied (y1 back to the command's 0).
    let (status, _) = b.scan(&[position(2_000_000, 3)], |_| {});
    assert_eq!(status.feed, 3);
    assert!((status.jack_error_nm[0] - 2_000_000).abs() <= 60);
    assert_eq!(
        b.c.jacks()[1].target_m.to_bits(),
        0,
        "y1 to the commanded pose"
    );
}

#[test]
fn test_final_limit_is_active_while_held_and_acknowledgeable_after_its_edge() {
    let mut b = Bench::new(0.0);
    b.scan(&[], |_| {});
    let held = |img: &mut InputImage| img.limits[0] = LimitSwitches::FINAL_POS;
    let (status, _) = b.scan(&[], held);
    assert_eq!(status.mode, Mode::Fault);
    assert!(status.latched_interlocks.contains(Interlocks::FINAL_LIMIT));
    assert!(status.active_interlocks.contains(Interlocks::FINAL_LIMIT));
    // Still held, no new edge: active shows the switch.
    let (status, _) = b.scan(&[], held);
    assert!(status.active_interlocks.contains(Interlocks::FINAL_LIMIT));
    // The acknowledge §3 recommends: latched & !active, plus FINAL_LIMIT if latched.
    let mask = (status.latched_interlocks & !status.active_interlocks)
        | (status.latched_interlocks & Interlocks::FINAL_LIMIT);
    let (status, acks) = b.scan(
        &[SrcMessage::FaultAck(FaultAck {
            interlock_mask: mask,
        })],
        held,
    );
    assert_eq!(acks[0].result, Ok(()));
    assert_eq!(status.mode, Mode::Off);
    assert!(status.latched_interlocks.is_empty());
    // Acknowledging it in the scan of a new edge is refused (issue 8).
    b.scan(&[], |_| {});
    let (_, acks) = b.scan(
        &[SrcMessage::FaultAck(FaultAck {
            interlock_mask: Interlocks::FINAL_LIMIT,
        })],
        held,
    );
    assert_eq!(acks[0].result, Err(ErrorCode::InterlockActive));
}
