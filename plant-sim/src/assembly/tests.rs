//! Assembly-level tests: loads and currents versus elevation, every fault's effect, end stops,
//! switches, sensors, and sign sanity. Each runs seconds of simulated time in milliseconds.

use super::*;

const DT: f64 = 0.02;
const ALL: u8 = 0xFF;

/// A plain proportional position loop on the true travels (Kp = 10 1/s, as the article's),
/// standing in for the controller: DAC volts for each jack towards `targets_m`.
fn p_loop_v(a: &Assembly, targets_m: &[f64; JACKS]) -> [f64; DRIVES] {
    let k = a.article().motor_rad_per_m() / a.article().hil.dac_rad_per_s_per_v;
    let mut v = [0.0; DRIVES];
    for ((v, x), t) in v.iter_mut().zip(a.jack_positions_m()).zip(targets_m) {
        let speed = (10.0 * (t - x)).clamp(-0.00127, 0.00127);
        *v = speed * k;
    }
    v
}

fn run_loop(a: &mut Assembly, targets_m: &[f64; JACKS], el_deg: f64, seconds: f64) {
    let steps = (seconds / DT).round() as usize;
    for _ in 0..steps {
        let inputs = AssemblyInputs {
            command_v: p_loop_v(a, targets_m),
            enables: ALL,
            brakes_released: ALL,
            elevation_deg: el_deg,
        };
        assert!(a.set_inputs(inputs).is_ok());
        assert!(a.step(DT).is_ok());
    }
}

fn assembly(friction: bool) -> Assembly {
    let mut p = AssemblyParams::builtin();
    p.load.motor_friction = friction;
    Assembly::new(&Params::article(), &p).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn holding_currents_follow_the_gravity_load() {
    // Without friction a held jack's steady current is its load torque over Kt:
    // I = F / (Ng·Nj·Kt). The article's model has almost no damping on its load-side torsional
    // modes (306 and 613 Hz), so the start-up transient rings on for seconds and the current
    // approaches its value slowly: 0.3 % short after 3 s.
    let p = Params::article();
    let per_n = 1.0 / (p.motor_rad_per_m() * p.motor.torque_constant_n_m_per_a);
    for el in [10.0, 45.0, 88.0] {
        let mut a = assembly(false);
        assert!(a
            .set_inputs(AssemblyInputs {
                elevation_deg: el,
                ..Default::default()
            })
            .is_ok());
        a.place_jacks_m([0.0; JACKS]);
        run_loop(&mut a, &[0.0; JACKS], el, 3.0);
        let loads = a.jack_loads_n();
        let currents = a.motor_currents_a();
        for i in 0..JACKS {
            let expect = -loads[i] * per_n;
            assert!(
                (currents[i] - expect).abs() < 5e-3 * expect.abs().max(1e-3),
                "el {el} jack {i}: {} A, load {} N wants {expect} A",
                currents[i],
                loads[i]
            );
        }
        let z: f64 = loads[3..6].iter().sum();
        let y: f64 = loads[1..3].iter().sum();
        assert!((z + 106_000.0 * el.to_radians().sin()).abs() < 1e-6);
        assert!((y + 106_000.0 * el.to_radians().cos()).abs() < 1e-6);
    }
    // z currents grow with elevation, y currents fall
    let at = |el: f64| {
        let mut a = assembly(false);
        assert!(a
            .set_inputs(AssemblyInputs {
                elevation_deg: el,
                ..Default::default()
            })
            .is_ok());
        a.place_jacks_m([0.0; JACKS]);
        run_loop(&mut a, &[0.0; JACKS], el, 2.0);
        a.motor_currents_a()
    };
    let (low, high) = (at(10.0), at(88.0));
    assert!(high[4] > 5.0 * low[4], "z2 {} -> {}", low[4], high[4]);
    assert!(low[1] > 5.0 * high[1], "y1 {} -> {}", low[1], high[1]);
    assert!(
        low[0].abs() < 1e-6 && high[0].abs() < 1e-6,
        "x carries no gravity"
    );
}

#[test]
fn builtin_focus_curve_is_trackable() {
    let a = assembly(true);
    let f = a.best_focus();
    let ((ylo, yhi), (zlo, zhi)) = f.extremes_m();
    let pos = &a.article().positioner;
    // inside Table 1 travel with at least 50 mm to spare
    assert!(ylo > pos.y_travel_min_m + 0.05 && yhi < pos.y_travel_max_m - 0.05);
    assert!(zlo > pos.z_travel_min_m + 0.05 && zhi < pos.z_travel_max_m - 0.05);
    // at the 70-m's 0.25 deg/s the focus moves well below the 1.27 mm/s jack speed
    let worst = (0..=900)
        .map(|k| {
            let (dy, dz) = f.rate_m_per_deg(f64::from(k) * 0.1);
            dy.abs().max(dz.abs()) * 0.25
        })
        .fold(0.0, f64::max);
    assert!(worst < 0.3 * pos.linear_speed_m_per_s, "{worst} m/s");
    let table = a.offset_table(10.0, 90.0, 81).unwrap_or_default();
    assert_eq!(table.len(), 81);
}

#[test]
fn nothing_moves_with_brakes_set_and_gravity_pulls_when_released_unpowered() {
    let mut a = assembly(true);
    assert!(a
        .set_inputs(AssemblyInputs {
            elevation_deg: 88.0,
            ..Default::default()
        })
        .is_ok());
    a.place_jacks_m([0.0; JACKS]);
    for _ in 0..500 {
        assert!(a.step(DT).is_ok());
    }
    assert!(
        a.jack_positions_m().iter().all(|x| x.abs() < 1e-8),
        "{:?}",
        a.jack_positions_m()
    );
    // brakes released, amplifiers off: the z jacks sink (−z is down at high elevation)
    let released = AssemblyInputs {
        brakes_released: ALL,
        elevation_deg: 88.0,
        ..Default::default()
    };
    assert!(a.set_inputs(released).is_ok());
    for _ in 0..50 {
        assert!(a.step(DT).is_ok());
    }
    let x = a.jack_positions_m();
    assert!(x[3] < -1e-5 && x[4] < -1e-5 && x[5] < -1e-5, "{x:?}");
    assert!(x[0].abs() < 1e-9, "x has no load and stays: {}", x[0]);
}

#[test]
fn tracking_the_focus_holds_the_accuracy() {
    // the stand-in loop follows the focus curve over a 0.25 deg/s pass within 0.05 mm
    let mut a = assembly(true);
    assert!(a
        .set_inputs(AssemblyInputs {
            elevation_deg: 20.0,
            ..Default::default()
        })
        .is_ok());
    a.place_at_best_focus();
    let mut worst: f64 = 0.0;
    let mut el = 20.0;
    while el < 80.0 {
        let (y, z) = a.best_focus().at(el);
        run_loop(&mut a, &[0.0, y, y, z, z, z], el, DT);
        let (ey, ez) = a.focus_error_m();
        worst = worst.max(ey.abs()).max(ez.abs());
        el += 0.25 * DT;
    }
    assert!(worst < 0.05e-3, "focus error {worst} m");
    // steady tracking is whole exact steps: the plant's speed rests on it
    let k = a.step_kind_counts();
    let total = k.held + k.exact + k.fine + k.broken;
    assert!(k.fine * 100 < total, "{k:?}");
    assert!(k.exact * 2 > total, "{k:?}");
}

fn sample_after(a: &mut Assembly, seconds: f64, targets: &[f64; JACKS]) -> SensorSample {
    run_loop(a, targets, 45.0, seconds);
    a.sample_sensors()
}

#[test]
fn transducer_faults_show_in_the_readings() {
    let mut a = assembly(true);
    let target = [0.002; JACKS];
    assert!(a
        .set_fault(Fault::TransducerStuck { channel: 2 }, true)
        .is_ok());
    let first = a.sample_sensors().jack_m[2];
    let s = sample_after(&mut a, 2.0, &target);
    assert_eq!(s.jack_m[2], first, "stuck");
    assert!(
        (a.jack_positions_m()[2] - 0.002).abs() < 1e-4,
        "while the jack moved"
    );
    assert!(a
        .set_fault(Fault::TransducerOutOfRange { channel: 0 }, true)
        .is_ok());
    assert!(a
        .set_fault(
            Fault::TransducerDead {
                channel: ROTATION_AXIS
            },
            true
        )
        .is_ok());
    let s = a.sample_sensors();
    assert_eq!(s.jack_m[0], Some(0.6));
    assert_eq!(s.rotation_deg, None);
    assert!(s.jack_m[1].is_some_and(|x| (x - 0.002).abs() < 1e-4));
}

#[test]
fn drive_fault_and_estop_cut_the_drives() {
    let mut a = assembly(true);
    assert!(a.set_fault(Fault::DriveFault { drive: 3 }, true).is_ok());
    let s = sample_after(&mut a, 2.0, &[0.002; JACKS]);
    assert_eq!(s.drive_ready, ALL & !(1 << 3));
    let x = a.jack_positions_m();
    assert!(x[3] < 1e-4 && x[4] > 0.0019, "z1 not driven: {x:?}");
    assert_eq!(a.motor_currents_a()[3], 0.0);
    assert!(a.set_fault(Fault::EStop, true).is_ok());
    let before = a.jack_positions_m();
    let s = sample_after(&mut a, 1.0, &[0.004; JACKS]);
    assert!(!s.estop_ok);
    assert_eq!(s.drive_ready, 0);
    // the brakes hold every motor shaft; the trains relax to their static strain (nm)
    for (x, b) in a.jack_positions_m().iter().zip(before) {
        assert!(
            (x - b).abs() < 1e-7,
            "the hard-wired chain holds every jack: {x} vs {b}"
        );
    }
    assert!(a.motor_currents_a().iter().all(|i| *i == 0.0));
}

#[test]
fn jam_and_broken_coupling_stop_the_travel_not_the_motor() {
    let mut a = assembly(true);
    run_loop(&mut a, &[0.003; JACKS], 45.0, 1.0);
    let x0 = a.jack_positions_m();
    assert!(a.set_fault(Fault::Jam { jack: 1 }, true).is_ok());
    assert!(a.set_fault(Fault::BrokenCoupling { jack: 5 }, true).is_ok());
    run_loop(&mut a, &[0.010; JACKS], 45.0, 1.0);
    let x1 = a.jack_positions_m();
    assert_eq!(x1[1], x0[1], "jammed");
    assert_eq!(x1[5], x0[5], "decoupled");
    assert!(x1[2] > x0[2] + 1e-3, "a healthy jack moves");
    assert!(
        a.motor_currents_a()[1] > 10.0,
        "jammed motor stalls at the current limit"
    );
    assert!(
        a.motor_speeds_rad_per_s()[5] > 200.0,
        "decoupled motor runs free"
    );
}

#[test]
fn limit_switches_trip_fail_and_end_stops_hold() {
    let mut a = assembly(true);
    let lim = *a.axis_limits(3).unwrap_or_else(|| panic!("z1 limits"));
    let mut x = [0.0; JACKS];
    x[3] = 0.5 * (lim.final_max + lim.stop_max);
    x[4] = 0.5 * (lim.pre_max + lim.final_max);
    a.place_jacks_m(x);
    let s = a.sample_sensors();
    let none = LimitSwitches::NONE;
    assert_eq!(
        s.limits[3],
        none.with(LimitSwitch::PrePos).with(LimitSwitch::FinalPos)
    );
    assert_eq!(s.limits[4], none.with(LimitSwitch::PrePos));
    assert_eq!(s.limits[5], none);
    let fail = Fault::LimitSwitchFailedOpen {
        axis: 3,
        switch: LimitSwitch::FinalPos,
    };
    assert!(a.set_fault(fail, true).is_ok());
    let wire = Fault::LimitSwitchWireBroken {
        axis: 0,
        switch: LimitSwitch::PreNeg,
    };
    assert!(a.set_fault(wire, true).is_ok());
    let s = a.sample_sensors();
    assert_eq!(
        s.limits[3],
        none.with(LimitSwitch::PrePos),
        "failed switch no longer reports"
    );
    assert_eq!(
        s.limits[0],
        none.with(LimitSwitch::PreNeg),
        "broken wire reads tripped"
    );
    // drive z1 on into its hard stop: it holds there
    let mut target = x;
    target[3] = 1.0;
    run_loop(&mut a, &target, 45.0, 6.0);
    let z1 = a.jack_positions_m()[3];
    assert!(
        z1 <= lim.stop_max + 1e-12 && z1 > lim.stop_max - 1e-5,
        "{z1}"
    );
    assert!(a.final_limit_violations()[3]);
    assert!(!a.final_limit_violations()[5]);
}

#[test]
fn bad_inputs_are_refused_and_change_nothing() {
    let mut a = assembly(true);
    let good = *a.inputs();
    let mut bad = good;
    bad.command_v[2] = f64::NAN;
    assert_eq!(a.set_inputs(bad), Err(AssemblyError::BadInput("command_v")));
    bad = good;
    bad.elevation_deg = 95.0;
    assert_eq!(
        a.set_inputs(bad),
        Err(AssemblyError::BadInput("elevation_deg"))
    );
    assert_eq!(*a.inputs(), good);
    assert_eq!(a.step(0.0), Err(AssemblyError::BadInput("dt_s")));
    assert_eq!(a.time_s(), 0.0);
    assert!(a.set_fault(Fault::Jam { jack: 9 }, true).is_err());
    assert!(!a.faults().any());
}

#[test]
fn sensors_are_reproducible_from_the_seed() {
    let mut p = AssemblyParams::builtin();
    p.transducers.jack.noise_sigma = 2e-6;
    let run = |p: &AssemblyParams| {
        let mut a = Assembly::new(&Params::article(), p).unwrap_or_else(|e| panic!("{e}"));
        (0..10)
            .map(|_| a.sample_sensors().jack_m[3])
            .collect::<Vec<_>>()
    };
    let first = run(&p);
    assert_eq!(first, run(&p));
    assert!(
        first.windows(2).any(|w| w[0] != w[1]),
        "noise is on: {first:?}"
    );
    p.simulation.seed = 2;
    assert_ne!(first, run(&p));
}

#[test]
fn rotation_drives_turn_the_ring_and_home_switch_reads() {
    let mut a = assembly(true);
    assert!(a.sample_sensors().rotation_home);
    let mut cmd = [0.0; DRIVES];
    cmd[ROTATION_A] = 7.0;
    cmd[ROTATION_B] = 7.0;
    let inputs = AssemblyInputs {
        command_v: cmd,
        enables: ALL,
        brakes_released: ALL,
        elevation_deg: 45.0,
    };
    assert!(a.set_inputs(inputs).is_ok());
    for _ in 0..250 {
        assert!(a.step(DT).is_ok());
    }
    let s = a.sample_sensors();
    assert!(!s.rotation_home);
    assert!(
        a.rotation().speed_deg_per_s() > 4.0,
        "{}",
        a.rotation().speed_deg_per_s()
    );
    let reading = s.rotation_deg.unwrap_or(0.0);
    assert!((reading - a.pose().rotation_deg).abs() <= 0.5e-4 + 1e-12);
}
