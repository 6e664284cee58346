//! One test per safety check (issue 14): each provokes exactly one condition through the public
//! API (`Controller::step` on an input image; SRC and ASC frames on the links), asserts exactly
//! the bit, flag or refusal code PROTOCOL.md gives it and its effect (safe state, mode fault,
//! inhibit, hold) in the scan the spec names, and that it does not act just inside its
//! threshold. Thresholds are read from `Settings`; where the comparison is exact (`>` against
//! `>=`), the setting is first snapped to the transducer/encoder grid so that the boundary
//! value itself can be fed in.

mod common;

use common::{
    immediate_start, is_safe, jack_word, open_resolver_check, raw_deadband, rot_word, Bench, T_US,
};
use firmware::brake::BrakePhase;
use firmware::image::{
    Drives, Jack, LimitSwitches, ADC_CHANNELS, ADC_FAULT_CODE, ADC_RESOLVER, ADC_ROTATION,
    DAC_ROTATION_A, DAC_ROTATION_B, JACKS, LIMIT_ROTATION,
};
use firmware::interlocks::{Axes, Interlocks};
use firmware::mode::Mode;
use firmware::position_loop::LoopGains;
use firmware::protocol::{
    ErrorCode, Jog, JogAxis, PositionCommand, RotationCommand, SrcMessage, StatusFlags,
    TYPE_POSITION,
};
use firmware::settings::{AxisLimits, Settings};
use firmware::table::TablePoint;
use firmware::units::{Degrees, Metres, MetresPerSecond, PerSecond};

/// The axis bit of each ADC channel, spelled out (not through `Axes::jack`, which is under
/// test too).
const CHANNEL_AXES: [Axes; ADC_CHANNELS] = [
    Axes::X,
    Axes::Y1,
    Axes::Y2,
    Axes::Z1,
    Axes::Z2,
    Axes::Z3,
    Axes::ROTATION,
    // The six resolver speed channels, in jack order.
    Axes::X,
    Axes::Y1,
    Axes::Y2,
    Axes::Z1,
    Axes::Z2,
    Axes::Z3,
];

fn axis_of_channel(ch: usize) -> Axes {
    CHANNEL_AXES[ch]
}

fn axis_of(jack: Jack) -> Axes {
    CHANNEL_AXES[jack.index()]
}

fn set_axis_limits(s: &mut Settings, jack: Jack, l: AxisLimits) {
    match jack {
        Jack::X => s.travel.x = l,
        Jack::Y1 | Jack::Y2 => s.travel.y = l,
        Jack::Z1 | Jack::Z2 | Jack::Z3 => s.travel.z = l,
    }
}

fn jog(b: &mut Bench, axis: JogAxis, speed_permille: i16) {
    b.send(SrcMessage::Jog(Jog {
        axis,
        speed_permille,
    }));
}

// ---- ESTOP ----------------------------------------------------------------------------------

#[test]
fn estop_trips_in_the_scan_the_loop_opens() {
    let mut b = Bench::new(Settings::default());
    b.go_auto();
    let out = b.track(10, 30.0, 0.01, 0.0, 0.0, 2);
    assert!(!is_safe(&out), "driving before the trip");
    b.assert_no_trip("before");
    b.img.estop_ok = false;
    b.track(1, 30.0, 0.01, 0.0, 0.0, 2);
    b.assert_tripped(Interlocks::ESTOP, Axes::CABINET);
    // Acknowledged while open: refused, nothing cleared.
    assert_eq!(
        b.acknowledge(Interlocks::ESTOP),
        Err(ErrorCode::InterlockActive)
    );
    assert_eq!(b.c.interlocks().latched(), Interlocks::ESTOP);
    b.img.estop_ok = true;
    let out = b.track(3, 30.0, 0.01, 0.0, 0.0, 2);
    assert!(is_safe(&out), "latched until acknowledged");
    assert!(!b.c.interlocks().active().contains(Interlocks::ESTOP));
    assert_eq!(b.acknowledge(Interlocks::ESTOP), Ok(()));
    assert_eq!(b.c.mode(), Mode::Off);
    b.assert_no_trip("acknowledged");
}

#[test]
fn estop_refuses_a_mode_request_in_the_scan_the_loop_opens() {
    let mut b = Bench::new(Settings::default());
    b.scans(2);
    b.img.estop_ok = false;
    assert_eq!(b.try_mode(Mode::Standby), Err(ErrorCode::InterlockActive));
    b.assert_tripped(Interlocks::ESTOP, Axes::CABINET);
}

// ---- DRIVE_FAULT ----------------------------------------------------------------------------

#[test]
fn drive_fault_trips_when_a_drive_ready_drops_outside_off() {
    for (drive, axes) in [
        (Drives::X, Axes::X),
        (Drives::Y2, Axes::Y2),
        (Drives::Z3, Axes::Z3),
        (Drives::ROTATION_A, Axes::ROTATION),
        (Drives::ROTATION_B, Axes::ROTATION),
    ] {
        for mode in [Mode::Standby, Mode::Manual, Mode::Auto] {
            let mut b = Bench::new(Settings::default());
            b.track(3, 30.0, 0.0, 0.0, 0.0, 2);
            b.request_mode(Mode::Standby);
            if mode != Mode::Standby {
                b.request_mode(mode);
            }
            let out = b.scans(2);
            assert!(!is_safe(&out));
            b.assert_no_trip("ready");
            b.img.drive_ready = Drives::all() - drive;
            b.scan();
            b.assert_tripped(Interlocks::DRIVE_FAULT, axes);
        }
    }
}

#[test]
fn drive_fault_is_not_watched_in_off_and_a_not_ready_drive_refuses_driving_modes() {
    let mut b = Bench::new(Settings::default());
    b.track(3, 30.0, 0.0, 0.0, 0.0, 2);
    b.img.drive_ready = Drives::all() - Drives::Y1;
    b.scans(5);
    b.assert_no_trip("drive not ready in off");
    assert_eq!(b.c.mode(), Mode::Off);
    for m in [Mode::Standby, Mode::Manual, Mode::Auto] {
        assert_eq!(b.try_mode(m), Err(ErrorCode::InterlockActive), "{m:?}");
        assert_eq!(b.c.mode(), Mode::Off);
    }
    assert_eq!(b.try_mode(Mode::Off), Ok(()));
    b.img.drive_ready = Drives::all();
    b.scan();
    assert_eq!(b.try_mode(Mode::Standby), Ok(()));
}

#[test]
fn drive_fault_trips_on_a_failed_output_write() {
    // In a driving mode ...
    let mut b = Bench::new(Settings::default());
    b.request_mode(Mode::Standby);
    b.scans(2);
    b.assert_no_trip("before");
    b.img.output_fault = true;
    b.scan();
    b.assert_tripped(Interlocks::DRIVE_FAULT, Axes::CABINET);
    // ... and in off.
    let mut b = Bench::new(Settings::default());
    b.scans(2);
    b.img.output_fault = true;
    b.scan();
    b.assert_tripped(Interlocks::DRIVE_FAULT, Axes::CABINET);
}

// ---- XDCR_FAULT -----------------------------------------------------------------------------

#[test]
fn xdcr_fault_trips_on_the_adc_fault_code_of_each_channel() {
    for ch in 0..ADC_CHANNELS {
        let mut b = Bench::new(Settings::default());
        b.request_mode(Mode::Standby);
        b.scans(2);
        b.assert_no_trip("before");
        b.frozen[ch] = true;
        b.img.adc_raw[ch] = ADC_FAULT_CODE;
        b.scan();
        b.assert_tripped(Interlocks::XDCR_FAULT, axis_of_channel(ch));
    }
}

#[test]
fn xdcr_fault_trips_on_a_jack_reading_beyond_travel_plus_margin() {
    let s0 = Settings::default();
    let margin = s0.tolerances.transducer_margin_m;
    for jack in Jack::ALL {
        for upper in [true, false] {
            // Snap the limit so that limit ± margin is a transducer word.
            let l = s0.travel.for_jack(jack);
            let edge = if upper {
                l.max_m + margin
            } else {
                l.min_m - margin
            };
            let (raw, read) = jack_word(edge);
            let mut s = s0;
            let snapped = if upper {
                AxisLimits {
                    max_m: read - margin,
                    ..l
                }
            } else {
                AxisLimits {
                    min_m: read + margin,
                    ..l
                }
            };
            set_axis_limits(&mut s, jack, snapped);
            let mut b = Bench::new(s);
            // The whole axis at the edge (no skew) before the drives are enabled (a jump
            // there with the drives on would be a resolver mismatch), the plant stands still.
            b.frozen = [true; ADC_CHANNELS];
            for k in jack.axis_jacks() {
                b.img.adc_raw[k] = raw;
            }
            b.request_mode(Mode::Standby);
            b.scans(2);
            b.assert_no_trip(&format!("{jack:?} at travel ± margin"));
            assert!(b.c.interlocks().active().contains(Interlocks::SOFT_LIMIT));
            b.img.adc_raw[jack.index()] = if upper { raw + 1 } else { raw - 1 };
            b.scan();
            b.assert_tripped(Interlocks::XDCR_FAULT, axis_of(jack));
        }
    }
}

#[test]
fn xdcr_fault_trips_on_a_rotation_reading_beyond_its_limits_plus_margin() {
    let s0 = Settings::default();
    let r = s0.rotation;
    for upper in [true, false] {
        let edge = if upper {
            r.max_deg + r.transducer_margin_deg
        } else {
            r.min_deg - r.transducer_margin_deg
        };
        let (raw, read) = rot_word(edge);
        let mut s = s0;
        if upper {
            s.rotation.max_deg = read - r.transducer_margin_deg;
        } else {
            s.rotation.min_deg = read + r.transducer_margin_deg;
        }
        // In off: the following check (drives enabled only) stays out of the way.
        let mut b = Bench::new(s);
        b.scans(2);
        b.frozen[ADC_ROTATION] = true;
        b.img.adc_raw[ADC_ROTATION] = raw;
        b.scan();
        b.assert_no_trip("rotation at limit ± margin");
        b.img.adc_raw[ADC_ROTATION] = if upper { raw + 1 } else { raw - 1 };
        b.scan();
        b.assert_tripped(Interlocks::XDCR_FAULT, Axes::ROTATION);
    }
}

#[test]
fn xdcr_fault_trips_on_a_jack_transducer_stuck_for_stuck_scans_driven_scans() {
    let mut s = Settings::default();
    // The following-error window made longer, so that only the stuck detector can trip.
    s.tolerances.following_window_scans = s.tolerances.stuck_scans * 4;
    // The resolver cross-check opened: it sees a frozen reading of a turning motor first.
    open_resolver_check(&mut s);
    let n = s.tolerances.stuck_scans;
    let mut b = Bench::new(s);
    b.go_manual();
    b.position(0.01, 0.0, 0.0, 2);
    b.scans(10);
    // Frozen: the first scan still sees the word of the last move, then n − 1 driven scans
    // with the same word; then moving again: the count restarts.
    b.frozen[0] = true;
    b.scan();
    for k in 1..n {
        b.scan();
        b.assert_no_trip(&format!("frozen {k} scans"));
    }
    b.frozen[0] = false;
    b.fill_adc();
    b.scan();
    b.frozen[0] = true;
    b.scan();
    b.assert_trips_on_scan(n.into(), Interlocks::XDCR_FAULT, Axes::X, "frozen again");
}

#[test]
fn xdcr_fault_stuck_detector_ignores_a_constant_reading_while_not_driven() {
    let s = Settings::default();
    let n = usize::from(s.tolerances.stuck_scans);
    let mut b = Bench::new(s);
    b.request_mode(Mode::Standby);
    b.frozen = [true; ADC_CHANNELS];
    let out = b.scans(4 * n);
    assert!(!is_safe(&out));
    b.assert_no_trip("held in standby with constant readings");
}

#[test]
fn xdcr_fault_trips_on_a_rotation_encoder_stuck_while_driven() {
    let s = Settings::default();
    let n = s.tolerances.stuck_scans;
    let mut b = Bench::new(s);
    b.go_auto();
    // Feed 3: a long move, driven well above the stuck threshold after 1 s.
    b.track(50, 30.0, 0.0, 0.0, 0.0, 3);
    b.assert_no_trip("moving");
    b.frozen[ADC_ROTATION] = true;
    b.track(1, 30.0, 0.0, 0.0, 0.0, 3);
    for k in 1..n {
        b.track(1, 30.0, 0.0, 0.0, 0.0, 3);
        b.assert_no_trip(&format!("encoder frozen {k} scans"));
    }
    b.track(1, 30.0, 0.0, 0.0, 0.0, 3);
    b.assert_tripped(Interlocks::XDCR_FAULT, Axes::ROTATION);
}

#[test]
fn rotation_home_window_trips_xdcr_fault_when_the_home_switch_reads_off_home() {
    let s = Settings::default();
    let r = s.rotation;
    for side in [1, -1] {
        let edge = if side > 0 {
            r.home_deg + r.home_window_deg
        } else {
            r.home_deg - r.home_window_deg
        };
        let (raw, read) = rot_word(edge);
        assert_eq!(read, edge, "the default window is on the encoder grid");
        let mut b = Bench::new(s);
        b.request_mode(Mode::Standby);
        b.scans(2);
        b.rot_gain = 0.0;
        b.frozen[ADC_ROTATION] = true;
        b.img.rotation_home = true;
        b.img.adc_raw[ADC_ROTATION] = raw;
        b.scan();
        b.assert_no_trip("home switch at the edge of its window");
        b.img.adc_raw[ADC_ROTATION] = raw + side;
        b.scan();
        b.assert_tripped(Interlocks::XDCR_FAULT, Axes::ROTATION);
    }
    // The same angle with the home switch off is no fault.
    let mut b = Bench::new(s);
    b.request_mode(Mode::Standby);
    b.rot_gain = 0.0;
    b.frozen[ADC_ROTATION] = true;
    b.img.adc_raw[ADC_ROTATION] = rot_word(r.home_deg + r.home_window_deg).0 + 1;
    b.scans(3);
    b.assert_no_trip("off home, home switch off");
}

#[test]
fn rotation_home_window_zero_disables_the_check() {
    let mut s = Settings::default();
    s.rotation.home_window_deg = Degrees::ZERO;
    let mut b = Bench::new(s);
    b.request_mode(Mode::Standby);
    b.rot_gain = 0.0;
    b.frozen[ADC_ROTATION] = true;
    b.img.rotation_home = true;
    b.img.adc_raw[ADC_ROTATION] = 1;
    b.scans(3);
    b.assert_no_trip("window 0: no home check");
}

// ---- FINAL_LIMIT ----------------------------------------------------------------------------

#[test]
fn final_limit_latches_on_its_rising_edge_and_then_allows_motion_away_only() {
    for (sw, dir) in [
        (LimitSwitches::FINAL_POS, 1.0),
        (LimitSwitches::FINAL_NEG, -1.0),
    ] {
        let mut b = Bench::new(Settings::default());
        b.go_manual();
        b.position(dir * 0.01, 0.0, 0.0, 2);
        let out = b.scans(10);
        assert!(!is_safe(&out));
        b.img.limits[0] = sw;
        // An acknowledge in the scan of the edge is refused.
        b.send(SrcMessage::FaultAck(firmware::protocol::FaultAck::ALL));
        b.scan();
        assert_eq!(b.ack(), Err(ErrorCode::InterlockActive));
        b.assert_tripped(Interlocks::FINAL_LIMIT, Axes::X);
        // From the next scan on, acknowledgeable while still held.
        assert_eq!(b.acknowledge(Interlocks::FINAL_LIMIT), Ok(()));
        assert_eq!(b.c.mode(), Mode::Off);
        assert!(b.c.interlocks().latched().is_empty());
        assert!(b.c.interlocks().active().contains(Interlocks::FINAL_LIMIT));
        b.go_manual();
        // Held switch, no new edge: no trip; motion further in stays at zero.
        b.position(dir * 0.02, 0.0, 0.0, 2);
        for _ in 0..5 {
            let out = b.scan();
            assert_eq!(out.dac_words[0], 0, "no motion further in");
            assert!(!is_safe(&out));
        }
        assert!(b.c.interlocks().latched().is_empty());
        b.position(-dir * 0.01, 0.0, 0.0, 2);
        let out = b.scans(3);
        assert_eq!(
            f64::from(out.dac_words[0]).signum(),
            -dir,
            "motion away allowed"
        );
        // Released and tripped again: a new edge latches again.
        b.img.limits[0] = LimitSwitches::empty();
        b.scan();
        b.img.limits[0] = sw;
        b.scan();
        b.assert_tripped(Interlocks::FINAL_LIMIT, Axes::X);
    }
}

#[test]
fn final_limit_of_the_rotation_latches_on_its_edge() {
    let mut b = Bench::new(Settings::default());
    b.request_mode(Mode::Standby);
    b.scans(2);
    b.img.limits[LIMIT_ROTATION] = LimitSwitches::FINAL_NEG;
    b.scan();
    b.assert_tripped(Interlocks::FINAL_LIMIT, Axes::ROTATION);
}

// ---- FOLLOWING_ERR --------------------------------------------------------------------------

#[test]
fn following_error_trips_when_a_jack_makes_less_than_min_progress_in_a_window() {
    let s = immediate_start(Settings::default());
    let min = s.tolerances.following_min_progress.to_f64();
    let window = usize::from(s.tolerances.following_window_scans);
    for dir in [1.0, -1.0] {
        let mut b = Bench::new(s);
        b.go_manual();
        b.gain[0] = min * 0.9;
        b.position(dir * 0.02, 0.0, 0.0, 2);
        // The command's scan, then one full window of driven scans.
        b.scan();
        b.assert_trips_on_scan(window, Interlocks::FOLLOWING_ERR, Axes::X, "the window");
    }
}

#[test]
fn following_error_holds_when_a_jack_makes_more_than_min_progress() {
    let s = Settings::default();
    let min = s.tolerances.following_min_progress.to_f64();
    let window = usize::from(s.tolerances.following_window_scans);
    // Both ways, from a position away from 0 (the window measures travel, not position).
    for dir in [1.0, -1.0] {
        let mut b = Bench::new(s);
        b.set_jack(0, Metres::lit("0.01"));
        b.go_manual();
        b.gain[0] = min * 1.1;
        b.position(0.01 + dir * 0.02, 0.0, 0.0, 2);
        let out = b.scans(10 * window);
        assert!(!is_safe(&out));
        b.assert_no_trip("slow but above the least progress");
    }
}

#[test]
fn following_error_trips_when_a_jack_moves_the_wrong_way() {
    let s = immediate_start(Settings::default());
    let window = usize::from(s.tolerances.following_window_scans);
    for dir in [1.0, -1.0] {
        let mut b = Bench::new(s);
        b.go_manual();
        b.gain[0] = -1.0;
        b.position(dir * 0.02, 0.0, 0.0, 2);
        b.scans(window);
        b.assert_no_trip("within the first window");
        b.scan();
        b.assert_tripped(Interlocks::FOLLOWING_ERR, Axes::X);
    }
}

#[test]
fn rotation_following_error_trips_beyond_the_following_tolerance() {
    let s = Settings::default();
    let tol = s.rotation.following_tolerance_deg;
    for side in [1, -1] {
        // Held at 30° (the check compares the profile with the angle, not with 0).
        let at = Degrees::lit("30");
        let edge = if side > 0 { at + tol } else { at - tol };
        let (raw, read) = rot_word(edge);
        assert_eq!(read, edge, "the default tolerance is on the encoder grid");
        let mut b = Bench::new(s);
        b.set_rotation(at);
        b.request_mode(Mode::Standby);
        b.scans(2);
        b.rot_gain = 0.0;
        b.frozen[ADC_ROTATION] = true;
        b.img.adc_raw[ADC_ROTATION] = raw;
        b.scan();
        b.assert_no_trip("lag exactly the tolerance");
        b.img.adc_raw[ADC_ROTATION] = raw + side;
        b.scan();
        b.assert_tripped(Interlocks::FOLLOWING_ERR, Axes::ROTATION);
    }
}

#[test]
fn rotation_following_error_is_checked_only_with_the_drives_enabled() {
    let s = Settings::default();
    let tol = s.rotation.following_tolerance_deg;
    let mut b = Bench::new(s);
    b.scans(2);
    b.frozen[ADC_ROTATION] = true;
    b.img.adc_raw[ADC_ROTATION] = rot_word(tol + tol).0;
    b.scans(3);
    b.assert_no_trip("off: the profile follows the encoder");
}

// ---- SKEW_Y, SKEW_Z -------------------------------------------------------------------------

#[test]
fn skew_y_trips_when_the_y1_y2_errors_differ_by_more_than_the_skew_tolerance() {
    let mut s = Settings::default();
    let (raw, snapped) = jack_word(s.tolerances.skew_m);
    s.tolerances.skew_m = snapped;
    open_resolver_check(&mut s);
    for (jack, sign) in [(Jack::Y1, 1), (Jack::Y2, 1), (Jack::Y1, -1), (Jack::Y2, -1)] {
        let mut b = Bench::new(s);
        b.request_mode(Mode::Standby);
        b.scans(2);
        b.frozen = [true; ADC_CHANNELS];
        b.img.adc_raw[jack.index()] = sign * raw;
        b.scan();
        b.assert_no_trip("skew exactly the tolerance");
        b.img.adc_raw[jack.index()] = sign * (raw + 1);
        b.scan();
        b.assert_tripped(Interlocks::SKEW_Y, Axes::Y);
    }
}

#[test]
fn skew_y_ignores_an_equal_error_of_both_y_jacks() {
    let mut s = Settings::default();
    open_resolver_check(&mut s);
    let (raw, _) = jack_word(s.tolerances.skew_m);
    let mut b = Bench::new(s);
    b.request_mode(Mode::Standby);
    b.scans(2);
    b.frozen = [true; ADC_CHANNELS];
    b.img.adc_raw[Jack::Y1.index()] = 3 * raw;
    b.img.adc_raw[Jack::Y2.index()] = 3 * raw;
    b.scan();
    b.assert_no_trip("both y jacks off by the same");
}

#[test]
fn skew_z_trips_when_the_spread_of_the_z_errors_exceeds_the_skew_tolerance() {
    let mut s = Settings::default();
    // The tolerance as the spread of two words ±half of it.
    let (half_raw, half) = jack_word(s.tolerances.skew_m / 2);
    s.tolerances.skew_m = half + half;
    open_resolver_check(&mut s);
    for (hi, lo) in [
        (Jack::Z1, Jack::Z3),
        (Jack::Z2, Jack::Z1),
        (Jack::Z3, Jack::Z2),
    ] {
        let mut b = Bench::new(s);
        b.request_mode(Mode::Standby);
        b.scans(2);
        b.frozen = [true; ADC_CHANNELS];
        b.img.adc_raw[hi.index()] = half_raw;
        b.img.adc_raw[lo.index()] = -half_raw;
        b.scan();
        b.assert_no_trip("spread exactly the tolerance");
        b.img.adc_raw[lo.index()] = -half_raw - 1;
        b.scan();
        b.assert_tripped(Interlocks::SKEW_Z, Axes::Z);
    }
}

#[test]
fn skew_z_ignores_an_equal_error_of_all_z_jacks() {
    let mut s = Settings::default();
    open_resolver_check(&mut s);
    let (raw, _) = jack_word(s.tolerances.skew_m);
    let mut b = Bench::new(s);
    b.request_mode(Mode::Standby);
    b.scans(2);
    b.frozen = [true; ADC_CHANNELS];
    for j in [Jack::Z1, Jack::Z2, Jack::Z3] {
        b.img.adc_raw[j.index()] = -3 * raw;
    }
    b.scan();
    b.assert_no_trip("all z jacks off by the same");
}

/// Settings whose absolute skew limit (snapped to the transducer grid) lies between the
/// relative tolerance and twice it, so that a measured skew can pass it while the errors of
/// the axis still agree; its word.
fn absolute_skew_settings() -> (Settings, i32) {
    let mut s = Settings::default();
    let (raw, snapped) = jack_word(s.tolerances.skew_m * 3 / 2);
    s.tolerances.skew_abs_m = snapped;
    (s, raw)
}

#[test]
fn skew_y_trips_in_standby_on_a_measured_skew_beyond_the_absolute_limit() {
    // Standby holds the targets where the jacks were: a skew standing at entry is commanded,
    // so the errors agree and only the absolute limit can see the axis rack further. (In auto
    // the targets of an axis are equal, so there the relative check always trips first.)
    let (s, raw) = absolute_skew_settings();
    for (jack, sign) in [(Jack::Y1, 1), (Jack::Y2, 1), (Jack::Y1, -1)] {
        let mut b = Bench::new(s);
        b.frozen = [true; ADC_CHANNELS];
        b.img.adc_raw[jack.index()] = sign * raw;
        b.scan();
        b.request_mode(Mode::Standby);
        b.scans(2);
        b.assert_no_trip("measured skew exactly the absolute limit");
        // one LSB further: the errors differ by one LSB only, the measured skew is past it
        b.img.adc_raw[jack.index()] = sign * (raw + 1);
        b.scan();
        b.assert_tripped(Interlocks::SKEW_Y, Axes::Y);
    }
}

#[test]
fn skew_z_trips_in_standby_on_a_measured_spread_beyond_the_absolute_limit() {
    let (s, raw) = absolute_skew_settings();
    for (hi, lo) in [
        (Jack::Z1, Jack::Z3),
        (Jack::Z2, Jack::Z1),
        (Jack::Z3, Jack::Z2),
    ] {
        let mut b = Bench::new(s);
        b.frozen = [true; ADC_CHANNELS];
        b.img.adc_raw[hi.index()] = raw;
        b.scan();
        b.request_mode(Mode::Standby);
        b.scans(2);
        b.assert_no_trip("measured spread exactly the absolute limit");
        b.img.adc_raw[lo.index()] = -1;
        b.scan();
        b.assert_tripped(Interlocks::SKEW_Z, Axes::Z);
    }
}

#[test]
fn a_measured_skew_beyond_the_absolute_limit_does_not_trip_in_manual() {
    // Manual is where such a skew is jogged back: entered from off with y1 and z2 racked past
    // the limit, it holds them there without a trip.
    let (s, raw) = absolute_skew_settings();
    let mut b = Bench::new(s);
    b.frozen = [true; ADC_CHANNELS];
    b.img.adc_raw[Jack::Y1.index()] = raw + 1;
    b.img.adc_raw[Jack::Z2.index()] = -(raw + 1);
    b.scan();
    b.request_mode(Mode::Manual);
    b.scans(5);
    b.assert_no_trip("skew beyond the absolute limit, in manual");
    assert_eq!(b.c.mode(), Mode::Manual);
}

#[test]
fn standby_and_auto_are_refused_while_an_axis_is_skewed_beyond_the_absolute_limit() {
    let s = Settings::default();
    let (raw, snapped) = jack_word(s.tolerances.skew_abs_m);
    let mut s = s;
    s.tolerances.skew_abs_m = snapped;
    for (jack, other) in [(Jack::Y2, Jack::Y1), (Jack::Z3, Jack::Z1)] {
        let mut b = Bench::new(s);
        b.frozen = [true; ADC_CHANNELS];
        b.img.adc_raw[jack.index()] = raw + 1;
        b.img.adc_raw[other.index()] = 0;
        // in off the targets follow the readings; an elevation for auto
        b.track(3, 30.0, 0.0, 0.0, 0.0, 2);
        for m in [Mode::Standby, Mode::Auto] {
            assert_eq!(
                b.try_mode(m),
                Err(ErrorCode::InterlockActive),
                "{m:?} with {jack:?} beyond the absolute skew limit"
            );
            assert_eq!(
                b.c.mode(),
                Mode::Off,
                "a refused request changes nothing: {:?}",
                b.c.interlocks()
            );
        }
        b.request_mode(Mode::Manual);
        b.request_mode(Mode::Off);
        // exactly at the limit: allowed
        b.img.adc_raw[jack.index()] = raw;
        b.scan();
        b.request_mode(Mode::Standby);
        b.assert_no_trip("standby at the absolute skew limit");
    }
}

#[test]
fn a_jog_may_take_back_a_skew_beyond_the_tolerance_but_never_widen_it() {
    let s = immediate_start(Settings::default());
    for (jack, other, sign) in [
        (Jack::Y1, Jack::Y2, 1),
        (Jack::Y2, Jack::Y1, -1),
        (Jack::Z2, Jack::Z1, 1),
    ] {
        let mut b = Bench::new(s);
        // the jack ran on 5 mm (a broken coupling): manual holds it there
        b.set_jack(jack.index(), Metres::from_f64(f64::from(sign) * 5e-3));
        b.scan();
        b.request_mode(Mode::Manual);
        let t0 = b.c.jacks()[jack.index()].target_m;
        let o0 = b.c.jacks()[other.index()].target_m;
        // away from the others: refused target by target (the target does not move)
        // (a jog is sent again every scan, as the SRC does: it stops after the SRC timeout)
        for _ in 0..25 {
            jog(&mut b, JogAxis::Jack(jack), sign as i16 * 500);
            b.scan();
        }
        assert_eq!(
            b.c.jacks()[jack.index()].target_m,
            t0,
            "{jack:?} jogged further apart"
        );
        // back towards them: allowed, down into the tolerance
        for _ in 0..250 {
            jog(&mut b, JogAxis::Jack(jack), -(sign as i16) * 1000);
            b.scan();
        }
        let t = b.c.jacks()[jack.index()].target_m;
        let spread = (t - o0).abs();
        assert!(
            spread <= s.tolerances.skew_m,
            "{jack:?}: jogged back to {spread:?} from the others"
        );
        // ... and not past the tolerance on the other side
        for _ in 0..250 {
            jog(&mut b, JogAxis::Jack(jack), -(sign as i16) * 1000);
            b.scan();
        }
        let t = b.c.jacks()[jack.index()].target_m;
        assert!(
            (t - o0).abs() <= s.tolerances.skew_m,
            "{jack:?} past the others"
        );
        b.assert_no_trip("jogging a skew back");
    }
}

// ---- RESOLVER_MISMATCH ----------------------------------------------------------------------

/// A bench with x moving towards +20 mm at full speed in manual.
fn x_at_full_speed(s: Settings) -> Bench {
    let v_max = s.position_loop.speed_limit_m_per_s.to_f64();
    let mut b = Bench::new(s);
    b.go_manual();
    b.keep_sending(0.02, 0.0, 0.0, 2);
    b.scans(20);
    assert!((b.motor_m_per_s[0] - v_max).abs() < 1e-6, "x at full speed");
    b.assert_no_trip("a healthy move");
    b
}

/// The resolver word of a motor making `m_per_s` of jack travel (256 LSB per DAC count).
fn resolver_word(s: &Settings, m_per_s: f64) -> i32 {
    let g = f64::from(s.dac.counts_per_m_per_s().unwrap().get());
    (m_per_s * g * 256.0).round() as i32
}

#[test]
fn resolver_mismatch_trips_on_a_broken_coupling_before_the_following_error() {
    let s = Settings::default();
    let t = s.tolerances;
    let mut b = x_at_full_speed(s);
    // The coupling breaks: the jackscrew stands, the motor spins on at the command.
    b.gain[0] = 0.0;
    b.motor_gain[0] = Some(1.0);
    // Within the following-error window (its check would trip at its end).
    let scans = b.scans_until_a_trip(usize::from(t.following_window_scans) - 1);
    b.assert_tripped(Interlocks::RESOLVER_MISMATCH, Axes::X);
    // 25.4 µm a scan against 0.1 mm + 5 % of the ~0.5 mm the window had seen: the 7th scan.
    assert!(scans <= 7, "tripped after {scans} scans");
}

#[test]
fn resolver_mismatch_trips_on_a_transducer_reading_short_beyond_the_ratio_only() {
    // The transducer sees 97 % (inside the 5 %) or 90 % (beyond it) of the motion the motor
    // makes over a 20 mm move: the loop closes on the reading, so the following check, which
    // compares the reading with the command, never notices.
    for (seen, trips) in [(0.97, false), (0.90, true)] {
        let mut b = x_at_full_speed(Settings::default());
        b.gain[0] = seen;
        b.motor_gain[0] = Some(1.0);
        let mut tripped = false;
        for _ in 0..600 {
            b.scan();
            if !b.c.interlocks().latched().is_empty() {
                tripped = true;
                break;
            }
        }
        assert_eq!(tripped, trips, "reading {seen} of the motion");
        if trips {
            b.assert_tripped(Interlocks::RESOLVER_MISMATCH, Axes::X);
        } else {
            b.assert_no_trip("within the ratio");
        }
    }
}

#[test]
fn resolver_mismatch_trips_at_the_scan_its_tolerance_predicts() {
    // A standing jack (standby, drive enabled) whose motor reports a constant speed: the
    // mismatch grows v·T a scan (the first scan by the trapezoid's half), the allowance by
    // ratio·v·T. The speed is chosen so that no scan is near the threshold and the trapezoid's
    // half first scan decides the scan (without it the trip would come one scan earlier).
    let s = Settings::default();
    let t = s.tolerances;
    let v = 0.38e-3;
    let (abs, ratio) = (
        t.resolver_mismatch_m.to_f64(),
        t.resolver_mismatch_ratio.to_f64(),
    );
    let step = v * f64::from(T_US) * 1e-6;
    // After n scans: made 0, resolver (n − ½)·step, allowed abs + ratio·(n − ½)·step.
    let x = abs / (step * (1.0 - ratio));
    let n = (x + 0.5).ceil() as usize;
    assert!(n > 2 && (0.6..0.9).contains(&x.fract()), "{x}");
    let mut b = Bench::new(s);
    b.request_mode(Mode::Standby);
    b.scans(3);
    b.frozen[ADC_RESOLVER.start] = true;
    b.img.adc_raw[ADC_RESOLVER.start] = resolver_word(&s, v);
    b.assert_trips_on_scan(n, Interlocks::RESOLVER_MISMATCH, Axes::X, "resolver short");
}

#[test]
fn resolver_mismatch_forgives_a_creep_too_slow_for_one_window() {
    // A mismatch that stays below the tolerance over one window is forgiven when the window
    // restarts: over three windows, nothing trips (with the restart deleted it would).
    let mut s = Settings::default();
    s.tolerances.resolver_window_scans = 50;
    let t = s.tolerances;
    let step = t.resolver_mismatch_m.to_f64() * 0.8 / f64::from(t.resolver_window_scans);
    let v = step / (f64::from(T_US) * 1e-6);
    let mut b = Bench::new(s);
    b.request_mode(Mode::Standby);
    b.scans(3);
    b.frozen[ADC_RESOLVER.start] = true;
    b.img.adc_raw[ADC_RESOLVER.start] = resolver_word(&s, v);
    for k in 0..3 * usize::from(t.resolver_window_scans) {
        b.scan();
        b.assert_no_trip(&format!("{k} scans"));
    }
}

#[test]
fn resolver_mismatch_is_judged_only_while_the_drive_is_enabled() {
    // Off: the drives are disabled, a motor turned by hand moves nothing the loop asked.
    let s = Settings::default();
    let mut b = Bench::new(s);
    b.frozen[ADC_RESOLVER.start + 2] = true;
    b.img.adc_raw[ADC_RESOLVER.start + 2] = resolver_word(&s, 1.0e-3);
    b.scans(300);
    b.assert_no_trip("off");
    // Enabled: the same reading trips on the y2 jack.
    b.request_mode(Mode::Standby);
    b.scans_until_a_trip(49);
    b.assert_tripped(Interlocks::RESOLVER_MISMATCH, Axes::Y2);
}

// ---- WATCHDOG, SCAN_OVERRUN, OVERRUN --------------------------------------------------------

#[test]
fn watchdog_trips_on_a_scan_gap_longer_than_the_watchdog_time() {
    let s = Settings::default();
    let w = s.timeouts.watchdog_us;
    let mut b = Bench::new(s);
    b.request_mode(Mode::Standby);
    b.scans(2);
    // `scan` has advanced the clock by one period already.
    b.img.now_us = b.img.now_us.wrapping_add(w - T_US);
    let out = b.scan();
    assert!(!is_safe(&out));
    b.assert_no_trip("gap exactly the watchdog time");
    b.img.now_us = b.img.now_us.wrapping_add(w + 1 - T_US);
    b.scan();
    b.assert_tripped(Interlocks::WATCHDOG, Axes::CABINET);
}

#[test]
fn watchdog_measures_the_gap_across_the_clock_wrap() {
    let mut b = Bench::new(Settings::default());
    b.img.now_us = u32::MAX - 2 * T_US;
    b.request_mode(Mode::Standby);
    b.scans(10);
    b.assert_no_trip("regular scans across the wrap");
}

#[test]
fn scan_overrun_trips_after_overrun_trip_scans_consecutive_overruns() {
    let s = Settings::default();
    let n = s.timeouts.overrun_trip_scans;
    let p = s.position_loop.scan_period_us;
    let mut b = Bench::new(s);
    b.request_mode(Mode::Standby);
    b.scans(2);
    // Twice n − 1 overruns with one good scan between them: no trip.
    for _ in 0..2 {
        for _ in 1..n {
            b.img.last_exec_us = p + 1;
            b.scan();
            b.assert_no_trip("fewer consecutive overruns");
        }
        b.img.last_exec_us = p;
        b.scan();
        b.assert_no_trip("a scan of exactly the period");
    }
    for _ in 1..n {
        b.img.last_exec_us = p + 1;
        b.scan();
    }
    b.assert_no_trip("n − 1 consecutive overruns");
    b.img.last_exec_us = p + 1;
    b.scan();
    b.assert_tripped(Interlocks::SCAN_OVERRUN, Axes::CABINET);
}

#[test]
fn overrun_flags_each_scan_after_an_overrun_without_latching() {
    let s = Settings::default();
    let p = s.position_loop.scan_period_us;
    let mut b = Bench::new(s);
    b.request_mode(Mode::Standby);
    b.scans(2);
    b.img.last_exec_us = p;
    b.scan();
    assert!(!b.c.interlocks().active().contains(Interlocks::OVERRUN));
    b.img.last_exec_us = p + 1;
    let out = b.scan();
    assert_eq!(b.c.interlocks().active(), Interlocks::OVERRUN);
    assert!(b.c.interlocks().latched().is_empty());
    assert!(!is_safe(&out));
    assert_eq!(b.c.stats().overruns(), 1);
    b.img.last_exec_us = p;
    b.scan();
    assert!(b.c.interlocks().active().is_empty(), "clears itself");
}

// ---- PRE_LIMIT ------------------------------------------------------------------------------

#[test]
fn pre_limit_inhibits_jack_motion_further_in_without_latching() {
    for (sw, dir) in [
        (LimitSwitches::PRE_POS, 1.0),
        (LimitSwitches::PRE_NEG, -1.0),
    ] {
        let mut b = Bench::new(Settings::default());
        b.go_manual();
        b.keep_sending(dir * 0.01, 0.0, 0.0, 2);
        let out = b.scans(10);
        assert_eq!(f64::from(out.dac_words[0]).signum(), dir);
        b.img.limits[0] = sw;
        for _ in 0..3 {
            let out = b.scan();
            assert_eq!(out.dac_words[0], 0, "stopped at once");
            assert_eq!(out.enables, Drives::all(), "an inhibit, not a fault");
            assert_eq!(b.c.interlocks().active(), Interlocks::PRE_LIMIT);
            assert!(b.c.interlocks().latched().is_empty());
            assert_eq!(b.c.mode(), Mode::Manual);
        }
        b.keep_sending(-dir * 0.01, 0.0, 0.0, 2);
        let out = b.scans(2);
        assert_eq!(f64::from(out.dac_words[0]).signum(), -dir, "away allowed");
        b.img.limits[0] = LimitSwitches::empty();
        b.scan();
        assert!(!b.c.interlocks().active().contains(Interlocks::PRE_LIMIT));
    }
}

#[test]
fn pre_limit_inhibits_rotation_motion_further_in() {
    let mut b = Bench::new(Settings::default());
    b.go_auto();
    let out = b.track(50, 30.0, 0.0, 0.0, 0.0, 3);
    let sum = |o: &firmware::image::OutputImage| {
        i32::from(o.dac_words[DAC_ROTATION_A]) + i32::from(o.dac_words[DAC_ROTATION_B])
    };
    assert!(sum(&out) > 0, "turning +");
    b.img.limits[LIMIT_ROTATION] = LimitSwitches::PRE_POS;
    let out = b.track(1, 30.0, 0.0, 0.0, 0.0, 3);
    assert_eq!(sum(&out), 0, "no rate demand further in");
    assert_eq!(b.c.interlocks().active(), Interlocks::PRE_LIMIT);
    assert_eq!(b.c.mode(), Mode::Auto);
}

// ---- SOFT_LIMIT -----------------------------------------------------------------------------

#[test]
fn soft_limit_flags_a_reading_at_its_limit_and_cuts_motion_further_out() {
    let mut s0 = Settings::default();
    open_resolver_check(&mut s0);
    for upper in [true, false] {
        let l = s0.travel.x;
        let (raw, read) = jack_word(if upper { l.max_m } else { l.min_m });
        let mut s = s0;
        if upper {
            s.travel.x.max_m = read;
        } else {
            s.travel.x.min_m = read;
        }
        let dir = if upper { 1 } else { -1 };
        for at_limit in [false, true] {
            let mut b = Bench::new(s);
            // From 3 mm short of the limit towards 1 mm short of it, at full speed.
            b.set_jack(0, read - Metres::lit("0.003") * dir);
            b.go_manual();
            let goal = read.to_f64() - f64::from(dir) * 0.001;
            b.keep_sending(goal, 0.0, 0.0, 2);
            let out = b.scans(10);
            assert_eq!(i32::from(out.dac_words[0]).signum(), dir);
            // The reading jumps to the limit (or one word inside it) while the demand is
            // still ramping down from full speed in the old direction.
            b.frozen[0] = true;
            b.img.adc_raw[0] = if at_limit { raw } else { raw - dir };
            let out = b.scan();
            assert!(b.c.interlocks().latched().is_empty());
            assert_eq!(b.c.mode(), Mode::Manual);
            if at_limit {
                assert_eq!(b.c.interlocks().active(), Interlocks::SOFT_LIMIT);
                assert_eq!(out.dac_words[0], 0, "no motion further out");
            } else {
                assert!(b.c.interlocks().active().is_empty());
                assert_eq!(i32::from(out.dac_words[0]).signum(), dir, "still ramping");
            }
        }
    }
}

#[test]
fn soft_limit_of_the_rotation_cuts_motion_further_out() {
    let s0 = Settings::default();
    for upper in [true, false] {
        let mut s = s0;
        // A weak loop, so that the rate demand is the profile speed.
        s.rotation.kp_per_s = PerSecond::lit("0.01");
        let limit = if upper {
            s.rotation.max_deg
        } else {
            s.rotation.min_deg
        };
        let (raw, read) = rot_word(limit);
        assert_eq!(read, limit);
        let dir: i32 = if upper { 1 } else { -1 };
        for at_limit in [false, true] {
            let mut b = Bench::new(s);
            // Start 0.1° inside the limit, jog towards it.
            b.set_rotation(limit - Degrees::lit("0.1") * dir);
            // The SRC's command, from off on (entering manual drops its rotation goal).
            b.keep_sending(0.0, 0.0, 0.0, 2);
            b.go_manual();
            b.rot_gain = 0.0;
            for _ in 0..10 {
                jog(&mut b, JogAxis::Rotation, 1000 * dir as i16);
                b.scan();
            }
            b.frozen[ADC_ROTATION] = true;
            b.img.adc_raw[ADC_ROTATION] = if at_limit { raw } else { raw - dir };
            jog(&mut b, JogAxis::Rotation, 1000 * dir as i16);
            let out = b.scan();
            let sum =
                i32::from(out.dac_words[DAC_ROTATION_A]) + i32::from(out.dac_words[DAC_ROTATION_B]);
            assert!(b.c.interlocks().latched().is_empty());
            if at_limit {
                assert_eq!(b.c.interlocks().active(), Interlocks::SOFT_LIMIT);
                assert_eq!(sum, 0, "no motion further out");
            } else {
                assert!(b.c.interlocks().active().is_empty());
                assert_eq!(sum.signum(), dir, "moving towards the limit");
            }
        }
    }
}

// ---- SRC_TIMEOUT ----------------------------------------------------------------------------

#[test]
fn src_timeout_holds_the_auto_targets_after_the_src_timeout() {
    let s = Settings::default();
    let to = s.timeouts.src_command_us;
    assert_eq!(to % T_US, 0, "the boundary falls on a scan");
    let k_to = (to / T_US) as usize;
    let mut b = Bench::new(s);
    // A table whose y offset moves with elevation: y = 0.1 mm per degree.
    b.download(&[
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
    ]);
    b.go_auto();
    b.track(20, 30.0, 0.0, 0.0, 0.0, 2);
    b.assert_no_trip("tracking");
    // No more commands; the elevation keeps changing (a step, then held).
    let mut el = 30.0;
    for k in 1..=k_to {
        el += 1.0;
        b.elevation(el);
        b.scan();
        assert!(
            !b.c.interlocks().active().contains(Interlocks::SRC_TIMEOUT),
            "age {k} periods"
        );
    }
    let held = b.c.jacks()[Jack::Y1.index()].target_m;
    el += 1.0;
    b.elevation(el);
    b.scan();
    assert_eq!(b.c.interlocks().active(), Interlocks::SRC_TIMEOUT);
    assert!(b.st().flags.contains(StatusFlags::SRC_TIMEOUT));
    assert!(b.c.interlocks().latched().is_empty());
    assert_eq!(b.c.mode(), Mode::Auto);
    for _ in 0..5 {
        el += 1.0;
        b.elevation(el);
        b.scan();
        assert_eq!(b.c.jacks()[Jack::Y1.index()].target_m, held, "held");
    }
    // The offsets did move: the targets are held, not merely unchanged.
    assert!(b.c.offsets().y > held);
    b.track(1, el, 0.0, 0.0, 0.0, 2);
    assert!(!b.c.interlocks().active().contains(Interlocks::SRC_TIMEOUT));
    assert!(b.c.jacks()[Jack::Y1.index()].target_m > held);
}

#[test]
fn src_timeout_stops_a_jog_in_manual() {
    let s = Settings::default();
    let k_to = (s.timeouts.src_command_us / T_US) as usize;
    let mut b = Bench::new(s);
    b.go_manual();
    jog(&mut b, JogAxis::Jack(Jack::X), 500);
    b.scan();
    for k in 1..=k_to {
        let before = b.c.jacks()[0].target_m;
        b.scan();
        assert!(b.c.jacks()[0].target_m > before, "jogging, age {k}");
    }
    let before = b.c.jacks()[0].target_m;
    b.scan();
    assert_eq!(b.c.interlocks().active(), Interlocks::SRC_TIMEOUT);
    assert_eq!(b.c.jacks()[0].target_m, before, "jog stopped");
    b.scan();
    assert_eq!(b.c.jacks()[0].target_m, before);
    assert_eq!(b.c.mode(), Mode::Manual);
}

#[test]
fn src_timeout_is_flagged_only_while_a_command_is_held_or_the_src_drives() {
    // Off and standby, never commanded: nothing to time out.
    let mut b = Bench::new(Settings::default());
    b.scans(10);
    assert!(b.c.interlocks().active().is_empty());
    b.request_mode(Mode::Standby);
    b.scans(10);
    assert!(b.c.interlocks().active().is_empty());
    // Manual, never commanded: flagged.
    b.request_mode(Mode::Manual);
    b.scan();
    assert_eq!(b.c.interlocks().active(), Interlocks::SRC_TIMEOUT);
    // Off with a command once received: flagged when it times out.
    let mut b = Bench::new(Settings::default());
    b.position(0.0, 0.0, 0.0, 2);
    b.scan();
    assert!(b.c.interlocks().active().is_empty());
    b.scans(10);
    assert_eq!(b.c.interlocks().active(), Interlocks::SRC_TIMEOUT);
}

// ---- ELEV_STALE -----------------------------------------------------------------------------

#[test]
fn elev_stale_flags_the_elevation_after_the_stale_time_and_freezes_the_offsets() {
    let mut s = Settings::default();
    // The stale time on a scan boundary, so that the boundary itself is fed in.
    s.elevation.stale_after_us = s.elevation.stale_after_us / T_US * T_US;
    let k_stale = (s.elevation.stale_after_us / T_US) as usize;
    let mut b = Bench::new(s);
    b.download(&[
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
    ]);
    b.go_auto();
    b.track(50, 20.0, 0.0, 0.0, 0.0, 2);
    // The last sample in this scan; then commands only.
    b.elevation(20.0);
    b.position(0.0, 0.0, 0.0, 2);
    b.scan();
    let y = b.c.offsets().y;
    for k in 1..=k_stale {
        b.position(0.0, 0.0, 0.0, 2);
        b.scan();
        assert!(
            !b.c.interlocks().active().contains(Interlocks::ELEV_STALE),
            "age {k} periods"
        );
        assert!(!b.st().flags.contains(StatusFlags::ELEVATION_STALE));
    }
    b.position(0.0, 0.0, 0.0, 2);
    b.scan();
    assert_eq!(b.c.interlocks().active(), Interlocks::ELEV_STALE);
    assert!(b.st().flags.contains(StatusFlags::ELEVATION_STALE));
    assert!(b.c.interlocks().latched().is_empty());
    assert_eq!(b.c.mode(), Mode::Auto);
    assert_eq!(b.c.offsets().y, y, "frozen");
    b.track(5, 40.0, 0.0, 0.0, 0.0, 2);
    assert!(!b.c.interlocks().active().contains(Interlocks::ELEV_STALE));
    assert!(b.c.offsets().y > y);
}

// ---- TARGET_CLAMPED -------------------------------------------------------------------------

#[test]
fn target_clamped_flags_command_plus_offset_beyond_travel_and_clamps_to_it() {
    let s = Settings::default();
    let y_max = s.travel.y.max_m;
    let cmd_y = y_max.to_f64() - 0.005;
    for (el, clamped) in [(80.0, true), (40.0, false)] {
        let mut b = Bench::new(s);
        // y offset 0 at 10°, +10 mm at 80°.
        b.download(&[
            TablePoint {
                elevation_udeg: 10_000_000,
                y_nm: 0,
                z_nm: 0,
            },
            TablePoint {
                elevation_udeg: 80_000_000,
                y_nm: 10_000_000,
                z_nm: 0,
            },
        ]);
        b.track(3, 10.0, 0.0, 0.0, 0.0, 2);
        b.request_mode(Mode::Standby);
        b.request_mode(Mode::Auto);
        b.track(5, 10.0, 0.0, cmd_y, 0.0, 2);
        b.assert_no_trip("command within travel");
        assert!(b.c.interlocks().active().is_empty());
        // The elevation moves (no new command within the SRC timeout).
        b.elevation(el);
        b.scan();
        b.scan();
        let offset = b.c.offsets().y;
        let y1 = b.c.jacks()[Jack::Y1.index()].target_m;
        let y2 = b.c.jacks()[Jack::Y2.index()].target_m;
        assert!(b.c.interlocks().latched().is_empty());
        assert_eq!(b.c.mode(), Mode::Auto);
        if clamped {
            assert_eq!(b.c.interlocks().active(), Interlocks::TARGET_CLAMPED);
            assert_eq!((y1, y2), (y_max, y_max), "clamped to the travel");
        } else {
            assert!(b.c.interlocks().active().is_empty());
            assert!(y1 < y_max && y1 == y2);
            let want = Metres::from_nm((cmd_y * 1e9).round() as i32) + offset;
            assert!(
                (y1 - want).abs() < Metres::lit("0.0000002"),
                "{y1:?} {want:?}"
            );
        }
    }
}

// ---- Rate and acceleration clamps of the jack loop ------------------------------------------

#[test]
fn rate_clamp_ramps_the_jack_demand_at_the_accel_limit_up_to_the_speed_limit() {
    let s = immediate_start(Settings::default());
    let period = s.position_loop.scan_period().unwrap();
    let g = LoopGains::new(&s.position_loop, &s.validated_gains().unwrap(), period).unwrap();
    let mut b = Bench::new(s);
    b.go_manual();
    // A jack at half speed lags its axis reference, so the loop asks more than the ramp (the
    // reference's speed plus Kp·lag) and the clamp, not the reference, sets the demand.
    b.gain[0] = 0.5;
    b.position(0.05, 0.0, 0.0, 2);
    let mut v = firmware::units::MetresPerSecond::ZERO;
    for k in 0..10 {
        let out = b.scan();
        v = (v + g.speed_step_m_per_s).min(g.speed_limit_m_per_s);
        assert_eq!(out.dac_words[0], g.dac_word(v), "scan {k}");
        assert_eq!(b.c.jacks()[0].speed_m_per_s(), v, "scan {k}");
    }
    assert_eq!(v, g.speed_limit_m_per_s, "reached the speed limit");
}

// ---- Jog limits -----------------------------------------------------------------------------

#[test]
fn jog_never_commands_a_skew_beyond_the_skew_tolerance_nor_leaves_the_travel() {
    let s = Settings::default();
    let tol = s.tolerances.skew_m;
    let mut b = Bench::new(s);
    b.go_manual();
    // Both y targets at −5 mm first (the tolerance is on the difference of the targets).
    b.position(0.0, -0.005, 0.0, 2);
    b.scan();
    let step = period_travel(&s, 1000);
    for _ in 0..(tol.to_f64() / step.to_f64()) as usize + 20 {
        jog(&mut b, JogAxis::Jack(Jack::Y1), 1000);
        b.scan();
    }
    let t = |j: Jack| b.c.jacks()[j.index()].target_m;
    let skew = t(Jack::Y1) - t(Jack::Y2);
    assert!(skew <= tol, "{skew:?}");
    assert!(
        skew > tol - step - step,
        "jogged up to the tolerance: {skew:?}"
    );
    // The x jack jogs to its travel limit and no further.
    let x_max = s.travel.x.max_m;
    for _ in 0..(x_max.to_f64() / step.to_f64()) as usize + 20 {
        jog(&mut b, JogAxis::Jack(Jack::X), 1000);
        b.scan();
    }
    assert_eq!(b.c.jacks()[0].target_m, x_max);
}

fn period_travel(s: &Settings, permille: i32) -> Metres {
    s.position_loop
        .scan_period()
        .unwrap()
        .travel(s.position_loop.speed_limit_m_per_s * permille / 1000)
}

// ---- Refusals (PROTOCOL.md §3, §7: codes 32-34) ---------------------------------------------

#[test]
fn mode_request_into_auto_refused_interlock_active_before_the_first_elevation_sample() {
    let mut b = Bench::new(Settings::default());
    b.request_mode(Mode::Standby);
    assert_eq!(b.try_mode(Mode::Auto), Err(ErrorCode::InterlockActive));
    assert_eq!(b.c.mode(), Mode::Standby);
    b.request_mode(Mode::Manual);
    b.elevation(30.0);
    b.scan();
    b.request_mode(Mode::Auto);
}

#[test]
fn mode_request_from_fault_refused_not_allowed_in_mode() {
    let mut b = Bench::new(Settings::default());
    b.img.estop_ok = false;
    b.scan();
    b.img.estop_ok = true;
    assert_eq!(b.c.mode(), Mode::Fault);
    for m in [Mode::Off, Mode::Standby, Mode::Manual, Mode::Auto] {
        assert_eq!(b.try_mode(m), Err(ErrorCode::NotAllowedInMode), "{m:?}");
        assert_eq!(b.c.mode(), Mode::Fault);
    }
}

#[test]
fn jog_refused_not_allowed_in_mode_outside_manual() {
    let mut b = Bench::new(Settings::default());
    b.track(3, 30.0, 0.0, 0.0, 0.0, 2);
    for m in [Mode::Off, Mode::Standby, Mode::Auto] {
        if m != Mode::Off {
            b.request_mode(m);
        }
        jog(&mut b, JogAxis::Jack(Jack::Z1), 500);
        b.scan();
        assert_eq!(b.ack(), Err(ErrorCode::NotAllowedInMode), "{m:?}");
        assert_eq!(b.c.jacks()[Jack::Z1.index()].jog_m_per_s.to_f64(), 0.0);
    }
}

#[test]
fn position_command_outside_travel_refused_at_each_limit() {
    let s = Settings::default();
    let t = s.travel;
    let mut b = Bench::new(s);
    b.scan();
    // One bit of the controller's position format is 59.6 nm.
    let over = 60;
    for axis in 0..3 {
        let l = [t.x, t.y, t.z][axis];
        for (limit, outward) in [(l.max_m.to_nm(), over), (l.min_m.to_nm(), -over)] {
            let mut v = [0i32; 3];
            v[axis] = limit;
            let seq = b.position_nm(v[0], v[1], v[2], 2);
            b.scan();
            assert!(b.acks.is_empty(), "at the limit: accepted");
            assert_eq!(b.st().last_position_seq, seq);
            v[axis] = limit + outward;
            let refused = b.position_nm(v[0], v[1], v[2], 2);
            b.scan();
            assert_eq!(b.acks.len(), 1);
            assert_eq!(b.acks[0].acked_seq, refused);
            assert_eq!(b.acks[0].acked_type, TYPE_POSITION);
            assert_eq!(b.acks[0].result, Err(ErrorCode::CommandOutsideTravel));
            assert_eq!(b.st().last_position_seq, seq, "nothing changed");
        }
    }
}

#[test]
fn position_command_plus_offset_outside_travel_refused_in_auto() {
    let s = Settings::default();
    let y_max = s.travel.y.max_m.to_f64();
    let mut b = Bench::new(s);
    b.download(&[TablePoint {
        elevation_udeg: 0,
        y_nm: 2_000_000,
        z_nm: 0,
    }]);
    b.go_auto();
    // Within travel on its own, beyond it with the 2 mm offset.
    b.track(1, 30.0, 0.0, y_max - 0.003, 0.0, 2);
    assert!(b.acks.is_empty());
    let before = b.c.jacks()[Jack::Y1.index()].target_m;
    let seq = b.st().last_position_seq;
    b.position(0.0, y_max - 0.001, 0.0, 2);
    b.scan();
    assert_eq!(b.ack(), Err(ErrorCode::CommandOutsideTravel));
    assert_eq!(b.st().last_position_seq, seq);
    assert_eq!(b.c.jacks()[Jack::Y1.index()].target_m, before);
    // The same command in manual (no table) is accepted.
    b.request_mode(Mode::Manual);
    b.position(0.0, y_max - 0.001, 0.0, 2);
    b.scan();
    assert!(b.acks.is_empty());
}

#[test]
fn position_command_plus_z_offset_outside_travel_refused_in_auto() {
    let s = Settings::default();
    let z_min = s.travel.z.min_m.to_f64();
    let mut b = Bench::new(s);
    b.download(&[TablePoint {
        elevation_udeg: 0,
        y_nm: 0,
        z_nm: -2_000_000,
    }]);
    b.go_auto();
    b.track(1, 30.0, 0.0, 0.0, z_min + 0.003, 2);
    assert!(b.acks.is_empty());
    // The z targets are the command plus the offset.
    let want = Metres::from_nm(((z_min + 0.003) * 1e9).round() as i32) + b.c.offsets().z;
    for j in [Jack::Z1, Jack::Z2, Jack::Z3] {
        let t = b.c.jacks()[j.index()].target_m;
        assert!((t - want).abs() < Metres::lit("0.0000002"), "{j:?} {t:?}");
    }
    b.position(0.0, 0.0, z_min + 0.001, 2);
    b.scan();
    assert_eq!(b.ack(), Err(ErrorCode::CommandOutsideTravel));
}

#[test]
fn rotation_goal_outside_the_rotation_limits_refused() {
    let mut s = Settings::default();
    s.rotation.min_deg = Degrees::lit("-10");
    s.rotation.max_deg = Degrees::lit("130");
    s.rotation.feeds_deg = [Degrees::ZERO, Degrees::lit("60"), Degrees::lit("120")];
    let mut b = Bench::new(s);
    b.scan();
    let angle = |b: &mut Bench, udeg: i32| {
        b.send(SrcMessage::Position(PositionCommand {
            x_nm: 0,
            y_nm: 0,
            z_nm: 0,
            rotation: RotationCommand::AngleUdeg(udeg),
        }));
        b.scan();
        b.acks.first().map_or(Ok(()), |a| a.result)
    };
    // 130° (the max) and 350° (= −10°, the min) are reachable; one bit (15.3 µdeg) further,
    // and 200° (−160° or +200°), are not.
    assert_eq!(angle(&mut b, 130_000_000), Ok(()));
    assert_eq!(angle(&mut b, 0), Ok(()));
    assert_eq!(
        angle(&mut b, 130_000_016),
        Err(ErrorCode::CommandOutsideTravel)
    );
    assert_eq!(angle(&mut b, 350_000_000), Ok(()));
    assert_eq!(angle(&mut b, 0), Ok(()));
    assert_eq!(
        angle(&mut b, 349_999_984),
        Err(ErrorCode::CommandOutsideTravel)
    );
    assert_eq!(
        angle(&mut b, 200_000_000),
        Err(ErrorCode::CommandOutsideTravel)
    );
}

#[test]
fn fault_acknowledge_refused_interlock_active_while_a_named_condition_persists() {
    let mut b = Bench::new(Settings::default());
    b.request_mode(Mode::Standby);
    b.scan();
    b.img.estop_ok = false;
    b.img.output_fault = true;
    b.scan();
    assert_eq!(
        b.c.interlocks().latched(),
        Interlocks::ESTOP | Interlocks::DRIVE_FAULT
    );
    b.img.output_fault = false;
    b.scan();
    // All or nothing: the e-stop persists, so naming both clears neither.
    assert_eq!(
        b.acknowledge(Interlocks::ESTOP | Interlocks::DRIVE_FAULT),
        Err(ErrorCode::InterlockActive)
    );
    assert_eq!(
        b.c.interlocks().latched(),
        Interlocks::ESTOP | Interlocks::DRIVE_FAULT
    );
    // The one that is gone clears; fault stays while the other is latched.
    assert_eq!(b.acknowledge(Interlocks::DRIVE_FAULT), Ok(()));
    assert_eq!(b.c.interlocks().latched(), Interlocks::ESTOP);
    assert_eq!(b.c.mode(), Mode::Fault);
    assert!(is_safe(&b.out));
    b.img.estop_ok = true;
    b.scan();
    assert_eq!(b.acknowledge(Interlocks::ESTOP), Ok(()));
    assert_eq!(b.c.mode(), Mode::Off);
}

// ---- Deadband -------------------------------------------------------------------------------

/// Settles a stopped jack x at error `e0`, then feeds the errors `es` (as x readings −e with
/// the target held at 0 in standby); the deadband's state after each.
fn deadband_run(s: Settings, e0: i32, es: &[i32]) -> Vec<bool> {
    let mut s = s;
    open_resolver_check(&mut s);
    let mut b = Bench::new(s);
    b.request_mode(Mode::Standby);
    b.scans(2);
    b.frozen = [true; ADC_CHANNELS];
    b.img.adc_raw[0] = -e0;
    b.scan();
    es.iter()
        .map(|e| {
            b.img.adc_raw[0] = -e;
            b.scan();
            b.c.jacks()[0].moving()
        })
        .collect()
}

#[test]
fn deadband_starts_a_jack_beyond_start_only_and_stops_it_inside_stop() {
    let mut s = raw_deadband(Settings::default());
    let (start, start_m) = jack_word(s.deadband.start_m);
    let (stop, stop_m) = jack_word(s.deadband.stop_m);
    s.deadband.start_m = start_m;
    s.deadband.stop_m = stop_m;
    // At start: stays stopped; one word beyond: starts; down to stop: keeps moving; one word
    // inside stop: stops; back up to start: stays stopped.
    assert_eq!(
        deadband_run(s, 0, &[start, start + 1, stop, stop - 1, start]),
        [false, true, true, false, false]
    );
    // Either sign.
    assert_eq!(
        deadband_run(s, 0, &[-start, -start - 1, -stop, -stop + 1]),
        [false, true, true, false]
    );
}

#[test]
fn deadband_start_must_persist_through_the_controller() {
    // Judged raw (no filter), three scans beyond start in a row start the jack; two, broken
    // by one scan inside, do not.
    let mut s = Settings::default();
    s.deadband.filter_shift = 0;
    let (start, start_m) = jack_word(s.deadband.start_m);
    s.deadband.start_m = start_m;
    let e = start + 1;
    assert_eq!(
        deadband_run(s, 0, &[e, e, 0, e, e, e]),
        [false, false, false, false, false, true]
    );
}

#[test]
fn deadband_filter_ignores_a_one_scan_spike_of_three_times_the_start() {
    let s = Settings::default();
    let (start, _) = jack_word(s.deadband.start_m);
    let run = deadband_run(s, 0, &[3 * start, 0, 0, 0, 0, 0]);
    assert!(run.iter().all(|m| !m), "{run:?}");
    // held there, the same error starts the jack once the filter and persistence agree
    let run = deadband_run(s, 0, &[3 * start; 6]);
    assert_eq!(run, [false, false, false, true, true, true]);
}

// ---- Brakes ---------------------------------------------------------------------------------

#[test]
fn a_jack_is_driven_only_after_its_brake_is_released_for_the_release_delay() {
    let s = Settings::default();
    let release = s.brakes.release_delay_us / s.position_loop.scan_period_us;
    let mut b = Bench::new(s);
    b.go_manual();
    let out = b.scan();
    assert!(
        out.brakes_released.contains(Drives::ROTATION)
            && !out.brakes_released.intersects(Drives::JACKS),
        "manual at rest: rotation pair released, jacks held: {:?}",
        out.brakes_released
    );
    b.position(0.001, 0.0, 0.0, 2);
    // the deadband's filter and persistence first, then the coil
    let asked = (0..10).find(|_| {
        let out = b.scan();
        assert_eq!(out.dac_words[0], 0, "not before the move is asked for");
        out.brakes_released.contains(Drives::X)
    });
    assert!(asked.is_some(), "the move releases the brake");
    assert_eq!(b.c.jacks()[0].brake(), BrakePhase::Releasing(1));
    for k in 1..release {
        let out = b.scan();
        assert!(out.brakes_released.contains(Drives::X), "scan {k}: coil on");
        assert_eq!(out.dac_words[0], 0, "scan {k}: not against the brake");
        assert_eq!(b.c.jacks()[0].brake(), BrakePhase::Releasing(k as u16 + 1));
    }
    let out = b.scan();
    assert_ne!(out.dac_words[0], 0, "free after {release} scans: driven");
    assert!(
        !out.brakes_released.intersects(Drives::JACKS - Drives::X),
        "the others held"
    );
    assert!(b.st().flags.contains(StatusFlags::BRAKES_RELEASED));
}

#[test]
fn a_jack_at_rest_has_its_brake_set_after_the_settle_time_and_not_before() {
    let s = Settings::default();
    let settle = (s.brakes.settle_us / s.position_loop.scan_period_us) as usize;
    let mut b = Bench::new(s);
    b.go_manual();
    b.keep_sending(0.00003, 0.0, 0.0, 2);
    // 30 µm at the loop's pace, then the deadband stops it and the demand ramps to 0
    let rested = (0..500).find(|_| {
        b.scan();
        let j = &b.c.jacks()[0];
        !j.moving() && j.speed_m_per_s() == MetresPerSecond::ZERO && j.brake() != BrakePhase::Set
    });
    assert!(rested.is_some(), "the move ends");
    for k in 1..settle {
        let out = b.scan();
        assert!(
            out.brakes_released.contains(Drives::X),
            "scan {k} of the settle time"
        );
    }
    let out = b.scan();
    assert!(
        !out.brakes_released.contains(Drives::X),
        "set after {settle} scans at rest"
    );
    assert_eq!(b.c.jacks()[0].brake(), BrakePhase::Set);
}

#[test]
fn the_safe_state_sets_every_brake_in_its_scan() {
    let s = Settings::default();
    let mut b = Bench::new(s);
    b.go_manual();
    b.keep_sending(0.02, 0.0, 0.0, 2);
    let out = b.scans(20);
    assert!(out.brakes_released.contains(Drives::X) && out.dac_words[0] != 0);
    b.img.estop_ok = false;
    let out = b.scan();
    assert!(
        out.brakes_released.is_empty(),
        "every brake set: {:?}",
        out.brakes_released
    );
    assert_eq!(b.c.jacks()[0].brake(), BrakePhase::Set);
}

#[test]
fn deadband_of_the_article_stops_at_its_threshold() {
    let mut s = raw_deadband(Settings::article_deadband());
    let (db, db_m) = jack_word(s.deadband.start_m);
    s.deadband.start_m = db_m;
    s.deadband.stop_m = db_m;
    assert_eq!(
        deadband_run(s, 0, &[db, db + 1, db + 1, db]),
        [false, true, true, false]
    );
}

// ---- More of the detectors' edges -----------------------------------------------------------

#[test]
fn following_error_window_boundary_made_equal_to_the_least_progress_holds() {
    use firmware::interlocks::ProgressMonitor;
    let s = Settings::default();
    let ratio = s.tolerances.following_min_progress;
    let window = 4u16;
    let step = Metres::from_bits(1 << 12);
    // Commanded 4 steps; the least progress is that times the ratio.
    let least = (step * 4) * ratio;
    for sign in [1, -1] {
        for (made, trips) in [
            (least, false),
            (least - Metres::from_bits(1), true),
            (least + Metres::from_bits(1), false),
        ] {
            let mut m = ProgressMonitor::default();
            let start = Metres::lit("0.01");
            let mut r = false;
            for k in 1..=window {
                let now = if k == window {
                    start + made * sign
                } else {
                    start
                };
                r = m.update(start, now, true, step * sign, window, ratio);
                if k < window {
                    assert!(!r);
                }
            }
            assert_eq!(r, trips, "sign {sign}, made {made:?} of {least:?}");
        }
    }
}

#[test]
fn following_error_counts_only_driven_scans() {
    let mut s = Settings::default();
    // Driven only from half the speed limit: a small step stays below it.
    s.tolerances.driven_speed_m_per_s = s.position_loop.speed_limit_m_per_s / 2;
    let window = usize::from(s.tolerances.following_window_scans);
    let mut b = Bench::new(s);
    b.go_manual();
    b.gain[0] = 0.0;
    // 30 µm: beyond the deadband start, Kp·e = 0.3 mm/s below the driven speed.
    b.keep_sending(0.00003, 0.0, 0.0, 2);
    let out = b.scans(4 * window);
    assert!(out.dac_words[0] > 0, "demanding motion");
    b.assert_no_trip("a jammed jack below the driven speed");
}

#[test]
fn rotation_home_window_is_centred_on_the_home_angle() {
    let mut s = Settings::default();
    s.rotation.home_deg = Degrees::lit("10");
    let r = s.rotation;
    let (raw, _) = rot_word(r.home_deg + r.home_window_deg);
    let mut b = Bench::new(s);
    b.set_rotation(r.home_deg);
    b.request_mode(Mode::Standby);
    b.rot_gain = 0.0;
    b.frozen[ADC_ROTATION] = true;
    b.img.rotation_home = true;
    b.scans(2);
    b.assert_no_trip("home switch at the home angle");
    b.img.adc_raw[ADC_ROTATION] = raw;
    b.scan();
    b.assert_no_trip("at the edge of the window");
    b.img.adc_raw[ADC_ROTATION] = raw + 1;
    b.scan();
    b.assert_tripped(Interlocks::XDCR_FAULT, Axes::ROTATION);
}

#[test]
fn skew_is_not_judged_on_a_faulty_transducer() {
    let mut s = Settings::default();
    open_resolver_check(&mut s);
    let (raw, _) = jack_word(s.tolerances.skew_m);
    for (bad, moved) in [
        (Jack::Y2, Jack::Y1),
        (Jack::Y1, Jack::Y2),
        (Jack::Z1, Jack::Z2),
        (Jack::Z2, Jack::Z3),
        (Jack::Z3, Jack::Z1),
    ] {
        let mut b = Bench::new(s);
        b.request_mode(Mode::Standby);
        b.scans(2);
        b.frozen = [true; ADC_CHANNELS];
        b.img.adc_raw[bad.index()] = ADC_FAULT_CODE;
        b.img.adc_raw[moved.index()] = 2 * raw;
        b.scan();
        // The root cause only: the transducer fault, not a skew computed from it.
        b.assert_tripped(Interlocks::XDCR_FAULT, axis_of(bad));
    }
}

#[test]
fn watchdog_feed_withheld_when_the_scan_clock_stands_still() {
    let mut b = Bench::new(Settings::default());
    b.request_mode(Mode::Standby);
    let out = b.scan();
    assert!(out.feed_watchdog);
    b.img.now_us = b.img.now_us.wrapping_sub(T_US);
    let out = b.scan();
    assert!(!out.feed_watchdog, "the same time stamp twice");
    let out = b.scan();
    assert!(out.feed_watchdog, "fed again once the clock moves");
}

#[test]
fn safe_state_in_off_without_any_interlock() {
    let mut b = Bench::new(Settings::default());
    for _ in 0..3 {
        let out = b.track(1, 30.0, 0.01, 0.0, 0.0, 3);
        assert!(is_safe(&out), "off: drives disabled, brakes set");
        assert!(out.feed_watchdog);
    }
    b.assert_no_trip("off");
}

#[test]
fn safe_state_resets_the_jack_loops_so_that_a_restart_ramps_from_zero() {
    let s = immediate_start(Settings::default());
    let period = s.position_loop.scan_period().unwrap();
    let g = LoopGains::new(&s.position_loop, &s.validated_gains().unwrap(), period).unwrap();
    let mut b = Bench::new(s);
    b.go_manual();
    // At half speed the jack lags its reference: the loop is held at the speed limit.
    b.gain[0] = 0.5;
    b.keep_sending(0.02, 0.0, 0.0, 2);
    let out = b.scans(10);
    assert_eq!(out.dac_words[0], g.dac_word(g.speed_limit_m_per_s));
    b.gain[0] = 1.0;
    b.img.estop_ok = false;
    b.scan();
    b.assert_tripped(Interlocks::ESTOP, Axes::CABINET);
    assert_eq!(
        b.c.jacks()[0].speed_m_per_s(),
        firmware::units::MetresPerSecond::ZERO
    );
    assert!(!b.c.jacks()[0].moving());
    b.img.estop_ok = true;
    b.scan();
    assert_eq!(b.acknowledge(Interlocks::ESTOP), Ok(()));
    b.request_mode(Mode::Standby);
    assert_eq!(b.out.dac_words[0], 0, "standby holds where it is");
    b.request_mode(Mode::Manual);
    // The command repeated moves nothing (manual holds); a new one starts from rest.
    b.keep_sending(0.03, 0.0, 0.0, 2);
    let out = b.scan();
    assert_eq!(out.dac_words[0], g.dac_word(g.speed_step_m_per_s));
}

#[test]
fn mode_request_refused_interlock_active_in_the_scan_of_an_output_fault() {
    let mut b = Bench::new(Settings::default());
    b.scans(2);
    b.img.output_fault = true;
    assert_eq!(b.try_mode(Mode::Standby), Err(ErrorCode::InterlockActive));
    b.assert_tripped(Interlocks::DRIVE_FAULT, Axes::CABINET);
}

#[test]
fn fault_acknowledge_outside_fault_changes_no_mode() {
    let mut b = Bench::new(Settings::default());
    b.go_manual();
    assert_eq!(b.acknowledge(Interlocks::all()), Ok(()));
    assert_eq!(b.c.mode(), Mode::Manual);
}

#[test]
fn standby_stores_a_command_without_moving() {
    let mut b = Bench::new(Settings::default());
    b.request_mode(Mode::Standby);
    b.keep_sending(0.01, 0.002, -0.003, 3);
    let out = b.scans(20);
    assert!(!is_safe(&out));
    assert_eq!(out.dac_words[..JACKS], [0; JACKS]);
    for j in b.c.jacks() {
        assert_eq!(j.target_m, Metres::ZERO);
    }
    assert_eq!(b.c.rotation().target_deg(), Degrees::ZERO);
}

#[test]
fn jog_moves_the_target_at_its_permille_of_the_speed_limit() {
    let s = Settings::default();
    let period = s.position_loop.scan_period().unwrap();
    let mut b = Bench::new(s);
    b.go_manual();
    let before = b.c.jacks()[0].target_m;
    jog(&mut b, JogAxis::Jack(Jack::X), 250);
    b.scan();
    assert_eq!(b.ack(), Ok(()));
    assert_eq!(b.c.jacks()[0].target_m - before, period_travel(&s, 250));
    let before = b.c.rotation().target_deg();
    jog(&mut b, JogAxis::Rotation, -500);
    b.scan();
    assert_eq!(b.ack(), Ok(()));
    assert_eq!(
        b.c.rotation().target_deg() - before,
        period.turn(s.rotation.speed_limit_deg_per_s * -500 / 1000)
    );
    assert_eq!(b.st().feed, 0, "a jog leaves the feed");
}

#[test]
fn a_full_speed_jog_waits_for_a_slow_jack_instead_of_running_into_the_skew_trip() {
    // y1 stands 7 mm off y2 (a jack that ran on) and makes 80 % of the speed it is asked for:
    // jogged back at 1000 ‰, the target would gain 0.25 mm a second on it and pass the 1 mm
    // skew tolerance against y2 in 4 s. The target waits once its lead passes 2·v_max/Kp.
    let s = Settings::default();
    let v_max = s.position_loop.speed_limit_m_per_s;
    let cap = (v_max * 2).to_f64() / s.position_loop.kp_per_s.to_f64();
    let mut b = Bench::new(s);
    b.gain[Jack::Y1.index()] = 0.8;
    b.set_jack(Jack::Y1.index(), Metres::from_f64(7e-3));
    b.scan();
    b.request_mode(Mode::Manual);
    let mut lead: f64 = 0.0;
    for _ in 0..600 {
        jog(&mut b, JogAxis::Jack(Jack::Y1), -1000);
        b.scan();
        let j = &b.c.jacks()[Jack::Y1.index()];
        lead = lead.max((j.target_m - j.measured_m).to_f64().abs());
    }
    b.assert_no_trip("a slow jack jogged back 12 s at full speed");
    assert!(
        lead <= cap + 2.0 * v_max.to_f64() * 0.02,
        "lead {lead} m, cap {cap} m"
    );
    let skew = b.pos_m[Jack::Y1.index()] - b.pos_m[Jack::Y2.index()];
    assert!(
        skew.abs() <= s.tolerances.skew_m.to_f64(),
        "jogged back to {skew} m"
    );
    // a jack that keeps up is not held back: x at full speed for 10 s
    let mut b = Bench::new(s);
    b.go_manual();
    for _ in 0..500 {
        jog(&mut b, JogAxis::Jack(Jack::X), 1000);
        b.scan();
    }
    let moved = b.pos_m[Jack::X.index()];
    assert!(moved > v_max.to_f64() * 10.0 - cap, "x moved {moved} m");
}

#[test]
fn entering_manual_holds_the_rotation_and_auto_takes_up_the_stored_goal() {
    let mut b = Bench::new(Settings::default());
    b.track(3, 30.0, 0.0, 0.0, 0.0, 3);
    b.request_mode(Mode::Standby);
    b.request_mode(Mode::Manual);
    b.track(10, 30.0, 0.0, 0.0, 0.0, 3);
    assert_eq!(b.c.rotation().target_deg(), Degrees::ZERO, "manual holds");
    assert_eq!(b.st().feed, 0);
    b.request_mode(Mode::Auto);
    b.track(2, 30.0, 0.0, 0.0, 0.0, 3);
    assert_eq!(
        b.c.rotation().target_deg(),
        b.settings().rotation.feeds_deg[2]
    );
    assert_eq!(b.st().feed, 3);
    // A changed command in manual is taken up, and its feed reported.
    b.request_mode(Mode::Manual);
    b.track(2, 30.0, 0.0, 0.0, 0.0, 1);
    assert_eq!(
        b.c.rotation().target_deg(),
        b.settings().rotation.feeds_deg[0]
    );
    b.track(2, 30.0, 0.0, 0.0, 0.0, 1);
    assert_eq!(b.st().feed, 1);
}

#[test]
fn standby_entered_from_a_move_holds_where_the_jacks_are_within_the_accel_limit() {
    let s = Settings::default();
    let period = s.position_loop.scan_period().unwrap();
    let g = LoopGains::new(&s.position_loop, &s.validated_gains().unwrap(), period).unwrap();
    let mut b = Bench::new(s);
    b.go_auto();
    let out = b.track(10, 30.0, 0.01, 0.0, 0.0, 2);
    assert_eq!(out.dac_words[0], g.dac_word(g.speed_limit_m_per_s));
    b.elevation(30.0);
    b.send(SrcMessage::ModeRequest(Mode::Standby));
    let out = b.scan();
    assert_eq!(b.ack(), Ok(()));
    // Held where the jack was on entry, and slowing at the acceleration limit, not at once.
    let x = b.c.jacks()[0];
    assert_eq!(x.target_m, x.measured_m, "held, not the 10 mm goal");
    assert_eq!(
        out.dac_words[0],
        g.dac_word(g.speed_limit_m_per_s - g.speed_step_m_per_s)
    );
}
