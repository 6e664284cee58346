//! The axis reference (issue 14 item 4, `controller/reference.rs`): the jacks of one axis follow
//! one profiled reference. One test per rule, each failing when its rule is deleted: the
//! speed cut that waits for a slow jack, the shares that bring an axis's jacks to their targets
//! in the same scan, the hold at an inhibit and during a brake's release, the restart on a
//! reversal, the acceleration and braking curve, the unsaturated step taken at once, and the
//! step that would pass the target.

mod common;

use common::{immediate_start, Bench};
use firmware::brake::BrakePhase;
use firmware::image::{Jack, LimitSwitches, Z_JACKS};
use firmware::mode::Mode;
use firmware::protocol::{Jog, JogAxis, SrcMessage};
use firmware::settings::Settings;
use firmware::units::Metres;

/// The jog's lead cap and the reference's zero-speed lag, `2·v_max/Kp` \[m].
fn cap_m(s: &Settings) -> f64 {
    (s.position_loop.speed_limit_m_per_s * 2).to_f64() / s.position_loop.kp_per_s.to_f64()
}

/// `v_max·T` \[m]: the reference's largest step in one scan.
fn full_step_m(s: &Settings) -> f64 {
    s.position_loop.speed_limit_m_per_s.to_f64() * f64::from(s.position_loop.scan_period_us) * 1e-6
}

fn reference(b: &Bench, j: Jack) -> f64 {
    b.c.jacks()[j.index()].reference_m().to_f64()
}

#[test]
fn the_axis_reference_slows_to_a_slow_jack_so_its_pair_keeps_with_it() {
    // y1 makes 70 % of its demand. Without the axis reference y2 would run ahead at the speed
    // limit and the pair would part by 0.3 mm per mm of travel, into the skew trip.
    let s = Settings::default();
    let mut b = Bench::new(s);
    b.go_auto();
    b.gain[Jack::Y1.index()] = 0.7;
    let mut skew: f64 = 0.0;
    for _ in 0..900 {
        b.track(1, 30.0, 0.0, 0.01, 0.0, 2);
        skew = skew.max((b.pos_m[Jack::Y1.index()] - b.pos_m[Jack::Y2.index()]).abs());
    }
    b.assert_no_trip("a slow y jack in a 10 mm move");
    assert!(skew <= cap_m(&s), "skew {skew} m, cap {} m", cap_m(&s));
    for j in [Jack::Y1, Jack::Y2] {
        let p = b.pos_m[j.index()];
        assert!((p - 0.01).abs() < 5e-6, "{j:?} at {p} m");
    }
}

#[test]
fn the_z_jacks_close_a_standing_spread_together_without_a_skew_trip() {
    // Standby with the z jacks 1.5 mm apart (beyond the 1 mm relative tolerance, within the
    // 2 mm absolute limit): auto asks all three to the same target. Each reference takes its
    // share of the way, so the following errors agree and all three arrive in the same scan.
    let s = Settings::default();
    let spread = s.tolerances.skew_m.to_f64() * 1.5;
    assert!(spread < s.tolerances.skew_abs_m.to_f64());
    let mut b = Bench::new(s);
    b.set_jack(Jack::Z1.index(), Metres::from_f64(spread * 2.0 / 3.0));
    b.set_jack(Jack::Z2.index(), Metres::from_f64(spread / 6.0));
    b.set_jack(Jack::Z3.index(), Metres::from_f64(-spread / 3.0));
    b.go_auto();
    assert_eq!(b.c.mode(), Mode::Auto);
    let mut arrived = [None; 3];
    let mut reference_spread: f64 = 0.0;
    for k in 0..400 {
        b.track(1, 30.0, 0.0, 0.0, 0.0, 2);
        let r: Vec<f64> = Z_JACKS.map(|i| reference(&b, Jack::ALL[i])).collect();
        let hi = r.iter().cloned().fold(f64::MIN, f64::max);
        let lo = r.iter().cloned().fold(f64::MAX, f64::min);
        reference_spread = reference_spread.max(hi - lo);
        for (a, i) in arrived.iter_mut().zip(Z_JACKS) {
            if a.is_none() && r[i - Z_JACKS.start] == 0.0 {
                *a = Some(k);
            }
        }
    }
    b.assert_no_trip("a standing z spread closed in auto");
    assert!(reference_spread <= spread + 1e-7, "{reference_spread} m");
    assert!(
        arrived.iter().all(|a| a.is_some() && *a == arrived[0]),
        "the z references arrive in the same scan: {arrived:?}"
    );
    for i in Z_JACKS {
        assert!(b.pos_m[i].abs() < 5e-6, "z jack {i} at {} m", b.pos_m[i]);
    }
}

#[test]
fn a_jack_stopped_at_its_pre_limit_holds_the_other_jacks_of_its_axis() {
    for (switch, dir) in [
        (LimitSwitches::PRE_POS, 1.0),
        (LimitSwitches::PRE_NEG, -1.0),
    ] {
        let s = immediate_start(Settings::default());
        let mut b = Bench::new(s);
        b.go_auto();
        for _ in 0..100 {
            b.track(1, 30.0, 0.0, dir * 0.01, 0.0, 2);
        }
        let y2_at_limit = b.pos_m[Jack::Y2.index()];
        assert!(dir * y2_at_limit > 1e-3, "moving: {y2_at_limit} m");
        b.img.limits[Jack::Y1.index()] = switch;
        for _ in 0..200 {
            b.track(1, 30.0, 0.0, dir * 0.01, 0.0, 2);
        }
        let ran_on = dir * (b.pos_m[Jack::Y2.index()] - y2_at_limit);
        // y2 comes to rest within its acceleration limit: (v_max)²/(2·a) = 32 µm, plus a scan.
        assert!(
            ran_on < 2.0 * full_step_m(&s) + 32.3e-6,
            "y2 ran on {ran_on} m while y1 stood at its pre-limit ({switch:?})"
        );
        assert_eq!(b.c.mode(), Mode::Auto, "an inhibit, not a fault");
    }
}

/// In manual, y1 standing on `switch` with its target where it is, y2 jogged for 40 scans at
/// `permille` of full speed (within the skew tolerance).
fn jog_y2_beside_y1_on(switch: LimitSwitches, permille: i16) -> Bench {
    let mut b = Bench::new(immediate_start(Settings::default()));
    b.img.limits[Jack::Y1.index()] = switch;
    b.go_manual();
    for _ in 0..40 {
        b.send(SrcMessage::Jog(Jog {
            axis: JogAxis::Jack(Jack::Y2),
            speed_permille: permille,
        }));
        b.scan();
    }
    b
}

#[test]
fn a_jack_at_its_pre_limit_with_nowhere_to_go_holds_nothing() {
    // y1 stands on a pre-limit with its target where it is; a jog of y2 (within the skew
    // tolerance) is y2's alone: only a jack inhibited the way it should go holds its axis.
    for (switch, permille) in [
        (LimitSwitches::PRE_POS, 500),
        (LimitSwitches::PRE_NEG, -500),
    ] {
        let b = jog_y2_beside_y1_on(switch, permille);
        let moved = b.pos_m[Jack::Y2.index()] * f64::from(permille.signum());
        assert!(
            moved > 0.2e-3,
            "y2 jogged {moved} m beside a y1 at {switch:?}"
        );
        assert_eq!(b.pos_m[Jack::Y1.index()], 0.0, "y1 stays");
    }
}

#[test]
fn a_jack_at_its_pre_limit_and_its_target_holds_nothing_in_a_profiled_move() {
    // The same rule where it matters for a profiled move: y1 stands on its positive
    // pre-limit at 0; y2, jogged 0.5 mm out in manual, is sent back to 0 in auto, a move
    // beyond the P loop's range that `advance` profiles. y1's target is where it is, so its
    // inhibit holds nothing, and y2 comes back (`cargo mutants`: `d > 0` → `>= 0` in the
    // hold test survived the jog test above, whose moves are all taken at once).
    // And the mirror: y1 on its negative pre-limit, y2 jogged out the other way.
    for (switch, permille) in [
        (LimitSwitches::PRE_POS, 500),
        (LimitSwitches::PRE_NEG, -500),
    ] {
        let mut b = jog_y2_beside_y1_on(switch, permille);
        let out = b.pos_m[Jack::Y2.index()];
        assert!(out.abs() > 0.3e-3, "y2 jogged out to {out} m");
        b.go_auto();
        b.track(150, 30.0, 0.0, 0.0, 0.0, 2);
        let back = b.pos_m[Jack::Y2.index()];
        assert!(
            back.abs() < 0.05e-3,
            "y2 came back from {out} m to {back} m beside a y1 at {switch:?}"
        );
        assert_eq!(b.pos_m[Jack::Y1.index()], 0.0, "y1 stays");
    }
}

#[test]
fn the_axis_reference_waits_while_a_brake_releases() {
    // Default brakes: 100 ms (5 scans) from the deadband's start to the first drive. Until the
    // brake is free the reference may lead only by what it made before the jack asked for it.
    let s = Settings::default();
    let mut b = Bench::new(s);
    b.go_auto();
    let (mut lead, mut released_at, mut furthest) = (0.0f64, None, 0.0f64);
    for k in 0..300 {
        b.track(1, 30.0, 0.005, 0.0, 0.0, 2);
        let x = &b.c.jacks()[Jack::X.index()];
        furthest = furthest.max(b.pos_m[Jack::X.index()]);
        if matches!(x.brake(), BrakePhase::Released(_)) {
            released_at.get_or_insert(k);
        } else if released_at.is_none() {
            lead = lead.max(reference(&b, Jack::X) - b.pos_m[Jack::X.index()]);
        }
    }
    b.assert_no_trip("a 5 mm x move");
    assert!(
        released_at.is_some_and(|k| k > 5),
        "released at scan {released_at:?}"
    );
    let overshoot = furthest - 0.005;
    assert!(
        overshoot < 1e-6,
        "overshoot {overshoot} m at Table 1's acceleration"
    );
    let before_the_brake = f64::from(s.deadband.start_scans) + 1.0;
    assert!(
        lead <= before_the_brake * full_step_m(&s),
        "the reference led the jack by {lead} m"
    );
}

#[test]
fn a_reversal_restarts_the_axis_reference_from_rest() {
    let s = immediate_start(Settings::default());
    let g = firmware::position_loop::LoopGains::new(
        &s.position_loop,
        &s.validated_gains().unwrap(),
        s.position_loop.scan_period().unwrap(),
    )
    .unwrap();
    let first_step_m = g.speed_step_m_per_s.to_f64() * 0.02;
    for dir in [1.0, -1.0] {
        let mut b = Bench::new(s);
        b.go_auto();
        for _ in 0..50 {
            b.track(1, 30.0, dir * 0.01, 0.0, 0.0, 2);
        }
        let before = reference(&b, Jack::X);
        b.track(1, 30.0, -dir * 0.01, 0.0, 0.0, 2);
        let step = (reference(&b, Jack::X) - before) * dir;
        assert!(
            step < 0.0 && -step <= first_step_m + 1e-9,
            "first step back {step} m, at most {first_step_m} m (direction {dir})"
        );
    }
}

#[test]
fn the_axis_reference_speeds_up_and_brakes_within_the_acceleration_limit() {
    // At a tenth of Table 1's acceleration the braking distance from the speed limit,
    // v²/(2a) = 0.32 mm, is beyond the P loop's unsaturated range v/Kp = 0.127 mm, so the
    // reference itself must brake. Its step changes by at most `a·T·T` (and an LSB) from scan
    // to scan, from rest to the speed limit and down again, until it is within v/Kp of the
    // target and takes it (the P loop closes that last part).
    // (No brake delay: its hold is the test above.)
    let mut s = immediate_start(Settings::default());
    s.position_loop.accel_limit_m_per_s2 = s.position_loop.accel_limit_m_per_s2 / 10;
    let g = firmware::position_loop::LoopGains::new(
        &s.position_loop,
        &s.validated_gains().unwrap(),
        s.position_loop.scan_period().unwrap(),
    )
    .unwrap();
    // one LSB for the truncation of `v·T` to the position format
    let change_m = g.speed_step_m_per_s.to_f64() * 0.02 + Metres::DELTA.to_f64();
    let near_m = s.position_loop.speed_limit_m_per_s.to_f64() / s.position_loop.kp_per_s.to_f64();
    let mut b = Bench::new(s);
    b.go_auto();
    let (mut last_ref, mut last_step, mut fastest) = (0.0, 0.0, 0.0f64);
    let mut furthest: f64 = 0.0;
    let target = 0.005;
    for k in 0..600 {
        b.track(1, 30.0, target, 0.0, 0.0, 2);
        let r = reference(&b, Jack::X);
        let step = r - last_ref;
        if target - last_ref > near_m {
            assert!(
                (step - last_step).abs() <= change_m,
                "scan {k}: step {step} m after {last_step} m"
            );
        }
        fastest = fastest.max(step);
        (last_ref, last_step) = (r, step);
        furthest = furthest.max(b.pos_m[Jack::X.index()]);
    }
    assert_eq!(last_ref, b.c.jacks()[0].target_m.to_f64(), "arrived");
    let reached = full_step_m(&s) - Metres::DELTA.to_f64() * 2.0;
    assert!(fastest >= reached, "reached the speed limit: {fastest} m");
    // The P loop's own last approach is slew-limited at this acceleration (3.2 µm measured):
    // less than the deadband's start, so the jack does not start back.
    let overshoot = furthest - target;
    assert!(
        overshoot < s.deadband.start_m.to_f64(),
        "overshoot {overshoot} m"
    );
}

#[test]
fn a_step_the_p_loop_takes_unsaturated_goes_to_the_loop_at_once() {
    // §V.C's 0.0254 mm step: Kp·D = 0.25 mm/s is below the speed limit, so the reference is
    // the target from the scan the command arrives in and the response is the article's.
    let s = Settings::default();
    let mut b = Bench::new(s);
    b.go_auto();
    b.track(1, 30.0, 0.0000254, 0.0, 0.0, 2);
    let x = &b.c.jacks()[Jack::X.index()];
    assert_eq!(x.reference_m(), x.target_m, "the step at once");
    assert!(x.target_m > Metres::ZERO);
}

#[test]
fn the_axis_reference_never_passes_its_target() {
    // At the largest gain the settings allow (100 1/s) the P loop's unsaturated range,
    // v_max/Kp = 12.7 µm, is shorter than one scan's travel at the speed limit (25.4 µm): the
    // step that would pass the target takes it instead.
    let mut s = immediate_start(Settings::default());
    s.position_loop.kp_per_s = firmware::units::PerSecond::lit("100");
    let mut b = Bench::new(s);
    b.go_auto();
    let mut furthest = Metres::ZERO;
    for _ in 0..300 {
        b.track(1, 30.0, 0.003, 0.0, 0.0, 2);
        let x = &b.c.jacks()[Jack::X.index()];
        furthest = furthest.max(x.reference_m());
        assert!(furthest <= x.target_m, "{furthest} beyond {}", x.target_m);
    }
    assert_eq!(furthest, b.c.jacks()[Jack::X.index()].target_m, "arrived");
}
