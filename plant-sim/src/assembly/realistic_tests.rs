//! Assembly-level tests of the realistic profile: statics through the assembly, compliance
//! the transducers cannot see, the kinematics error, seeds, and the share of exact steps.

use nalgebra::Vector3;

use super::*;

const DT: f64 = 0.02;
const ALL: u8 = 0xFF;

fn realistic(edit: impl FnOnce(&mut AssemblyParams)) -> Assembly {
    let mut p = AssemblyParams::builtin();
    edit(&mut p);
    Assembly::with_profile(&Params::article(), &p, PlantProfile::Realistic)
        .unwrap_or_else(|e| panic!("{e}"))
}

fn at_elevation(a: &mut Assembly, el: f64) {
    let inputs = AssemblyInputs {
        elevation_deg: el,
        ..*a.inputs()
    };
    assert!(a.set_inputs(inputs).is_ok());
}

/// The stand-in P loop of `tests.rs` on the transducer readings (what a controller sees).
fn run_loop(a: &mut Assembly, targets_m: &[f64; JACKS], el_deg: f64, seconds: f64) {
    let k = a.article().motor_rad_per_m() / a.article().hil.dac_rad_per_s_per_v;
    for _ in 0..(seconds / DT).round() as usize {
        let s = a.sample_sensors();
        let mut v = [0.0; DRIVES];
        for ((v, x), t) in v.iter_mut().zip(s.jack_m).zip(targets_m) {
            let speed = (10.0 * (t - x.unwrap_or(*t))).clamp(-0.00127, 0.00127);
            *v = speed * k;
        }
        let inputs = AssemblyInputs {
            command_v: v,
            enables: ALL,
            brakes_released: ALL,
            elevation_deg: el_deg,
        };
        assert!(a.set_inputs(inputs).is_ok());
        assert!(a.step(DT).is_ok());
    }
}

#[test]
fn the_jacks_loads_sum_to_the_weight_at_0_45_and_90_degrees() {
    let mut a = realistic(|p| p.realistic.wind.mean_speed_m_per_s = 0.0);
    for el in [0.0, 45.0, 90.0] {
        at_elevation(&mut a, el);
        a.place_at_best_focus();
        let m = a.mount().unwrap_or_else(|| panic!("realistic has a mount"));
        let j = m.struts().jacobian(m.pose());
        let mut sum = Vector3::zeros();
        for (i, f) in m.forces_n().iter().enumerate() {
            sum += Vector3::new(j[(i, 0)], j[(i, 1)], j[(i, 2)]) * *f;
        }
        let g = gravity::components(106_000.0, el);
        let weight = Vector3::new(g.x_n, g.y_n, g.z_n);
        assert!((sum + weight).norm() < 1e-6, "el {el}: {sum} vs {weight}");
        // each jack's drive carries minus its strut's force along its travel
        for (load, f) in a.jack_loads_n().iter().zip(m.forces_n()) {
            assert_eq!(*load, -f);
        }
    }
    // z2 carries weight at zenith and is pulled at the horizon (the centre of gravity is
    // below the jack plane): its load changes sign with elevation
    at_elevation(&mut a, 0.0);
    let horizon = a.jack_loads_n()[4];
    at_elevation(&mut a, 90.0);
    let zenith = a.jack_loads_n()[4];
    assert!(horizon > 0.0 && zenith < 0.0, "{horizon} {zenith}");
    assert!(a.jack_loads_n()[0] != 0.0 || horizon != 0.0);
}

#[test]
fn the_transducers_cannot_see_the_compliance() {
    // the same jack travels at the horizon and at zenith: the jacks read the same, the
    // subreflector is lower at zenith by the z jacks' load over their stiffness
    let mut a = realistic(|p| {
        p.realistic.wind.mean_speed_m_per_s = 0.0;
        p.realistic.sensors.jack.noise_sigma = 0.0;
    });
    let travel = [0.0, 0.0, 0.0, 0.01, 0.01, 0.01];
    at_elevation(&mut a, 0.0);
    a.place_jacks_m(travel);
    let (z0, r0) = (a.pose().z_m, a.sample_sensors().jack_m);
    at_elevation(&mut a, 90.0);
    a.place_jacks_m(travel);
    let (z90, r90) = (a.pose().z_m, a.sample_sensors().jack_m);
    assert_eq!(r0, r90, "the readings do not change");
    let c = a.params().realistic.compliance.m_per_n();
    let sag = 106_000.0 / 3.0 * c;
    assert!(
        (z0 - z90 - sag).abs() < 0.05 * sag,
        "sag {} m, expected about {sag} m",
        z0 - z90
    );
}

#[test]
fn the_small_angle_kinematics_error_shows_off_centre() {
    let mut a = realistic(|p| p.realistic.wind.mean_speed_m_per_s = 0.0);
    at_elevation(&mut a, 45.0);
    a.place_jacks_m([0.0; JACKS]);
    let (_, _, z_centre) = a.kinematics_error_m();
    assert!(z_centre.abs() < 1e-7, "{z_centre}");
    // 38 mm lateral: the z struts lean, the subreflector drops y²/2L below the firmware's z
    a.place_jacks_m([0.0, 0.038, 0.038, 0.0, 0.0, 0.0]);
    let (_, _, ez) = a.kinematics_error_m();
    let expect = 0.038f64.powi(2) / (2.0 * 1.5);
    assert!((ez - expect).abs() < 0.05 * expect, "{ez} vs {expect}");
}

#[test]
fn the_same_seed_gives_bit_identical_runs_and_another_seed_another_spread() {
    let run = |seed: u64| {
        let mut a = realistic(|p| p.simulation.seed = seed);
        at_elevation(&mut a, 60.0);
        a.place_at_best_focus();
        let (y, z) = a.best_focus_m();
        run_loop(&mut a, &[0.0, y, y, z, z, z], 60.0, 10.0);
        (
            a.jack_positions_m(),
            a.sample_sensors().jack_m,
            a.pose(),
            *a.spreads(),
        )
    };
    let first = run(1);
    assert_eq!(first, run(1), "bit-identical");
    let other = run(2);
    assert_ne!(first.3, other.3, "another spread");
    assert_ne!(first.0, other.0);
    // and the six jacks of one plant differ from each other
    assert_ne!(first.3[3], first.3[4]);
}

#[test]
fn steady_tracking_is_mostly_exact_or_held_steps() {
    // without noise: the stand-in loop has no deadband, so noise would reverse it every scan
    // (the firmware's hysteresis stops a jack instead; the HIL figures show that case)
    let mut a = realistic(|p| p.realistic.sensors.jack.noise_sigma = 0.0);
    at_elevation(&mut a, 20.0);
    a.place_at_best_focus();
    let mut el = 20.0;
    while el < 60.0 {
        let (y, z) = a.best_focus().at(el);
        run_loop(&mut a, &[0.0, y, y, z, z, z], el, DT);
        el += 0.25 * DT;
    }
    let k = a.step_kind_counts();
    let total = k.held + k.exact + k.fine + k.broken;
    assert!(k.fine * 20 < total, "{k:?}");
}
