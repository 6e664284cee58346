//! Where a HIL scan's time goes: the default track pass, scan by scan, with each part of
//! `Hil::step` (firmware scan, SRC/ASC simulators, plant step, sensor sampling) and the
//! pass recorder timed on its own, in µs per scan. The firmware's `Controller::step` is timed
//! by replaying the pass's input images into a fresh controller (it is deterministic), and the
//! cabinet I/O through the mock HAL is the scan minus that.
//!
//! `cargo run --release -p hal-mock --example hil_breakdown [ideal|realistic]`
//!
//! The loop is `Hil::step` spelled out for a run without faults or target; the timers cost
//! about 20 ns each, so the parts add up to a little more than `srp track` measures.

use std::time::Instant;

use firmware::controller::Controller;
use firmware::image::InputImage;
use hal_mock::hil::{harness_to_inputs, sample_to_harness, table_from_plant, Hil, HilConfig};
use hal_mock::hil::{NOMINAL_EXEC_US, SCAN_PERIOD_US};
use hal_mock::profile::PassPlan;
use hal_mock::scenario::record::Recorder;
use hal_mock::scenario::Options;
use plant_sim::assembly::{AssemblyInputs, PlantProfile};

// One function per part, never inlined, so that `valgrind --tool=callgrind` counts each
// part's instructions on its own (a figure the load on the machine does not change).

#[inline(never)]
fn part_scan(hil: &mut Hil) -> u64 {
    hil.harness.borrow_mut().clock_calls_in_scan = 0;
    let now_us = hil.harness.borrow().time_us;
    hil.cabinet.scan(&mut hil.controller);
    now_us
}

#[inline(never)]
fn part_sims(hil: &mut Hil, now_us: u64) -> f64 {
    let el = hil.elevation_deg();
    hil.asc.poll(now_us, el);
    hil.src.poll(now_us);
    el
}

#[inline(never)]
fn part_inputs(hil: &mut Hil, el: f64) -> AssemblyInputs {
    let mut h = hil.harness.borrow_mut();
    h.time_us += SCAN_PERIOD_US;
    assert!(!h.check_watchdog(), "watchdog");
    harness_to_inputs(&h, el)
}

#[inline(never)]
fn part_plant(hil: &mut Hil, inputs: AssemblyInputs) {
    hil.plant
        .step_with_inputs(inputs, SCAN_PERIOD_US as f64 * 1e-6)
        .expect("step");
}

#[inline(never)]
fn part_sample(hil: &mut Hil) {
    let sample = hil.plant.sample_sensors();
    sample_to_harness(&sample, &mut hil.harness.borrow_mut());
}

#[inline(never)]
fn part_record(rec: &mut Recorder, hil: &Hil, window_start_s: f64) {
    rec.record(hil, hil.time_s() >= window_start_s);
}

#[inline(never)]
fn part_replay(ctl: &mut Controller, images: &[InputImage]) {
    for img in images {
        std::hint::black_box(ctl.step(img));
    }
}

fn main() {
    let profile = match std::env::args().nth(1).as_deref() {
        Some("ideal") => PlantProfile::Ideal,
        _ => PlantProfile::Realistic,
    };
    let opts = Options::on_plant(profile);
    let plan = PassPlan::default_pass(None).expect("plan");
    let mut plant = opts.plant().expect("plant");
    plant
        .set_inputs(AssemblyInputs {
            elevation_deg: plan.elevation.elevation_deg(0.0),
            ..Default::default()
        })
        .expect("inputs");
    plant.place_at_best_focus();
    plant.place_rotation_deg(opts.settings.rotation.feeds_deg[0].to_f64());
    let config = HilConfig {
        seed: opts.seed,
        ..HilConfig::tracking(
            opts.settings,
            Some(table_from_plant(&plant, &opts.settings)),
            1,
        )
    };
    let elevation = plan.elevation.clone();
    let mut hil =
        Hil::new(plant, config, Box::new(move |t| elevation.elevation_deg(t))).expect("hil");
    let mut images: Vec<InputImage> = Vec::with_capacity(36_000);
    hil.harness.borrow_mut().scan_exec_us = NOMINAL_EXEC_US;

    let mut rec = Recorder::new(5);
    // scan, sims, plant inputs, plant step, sampling, recorder [s]
    let mut t = [0.0f64; 6];
    let mut feed_changed = false;
    let duration_s = plan.duration_s();
    let cpu0 = hal_mock::cputime::thread_cpu_s();
    let wall0 = Instant::now();
    while hil.time_s() < duration_s {
        let a = Instant::now();
        let now_us = part_scan(&mut hil);
        let b = Instant::now();
        images.push(hil.cabinet.input_image().clone());
        let b2 = Instant::now();
        let el = part_sims(&mut hil, now_us);
        let c = Instant::now();
        let inputs = part_inputs(&mut hil, el);
        let d = Instant::now();
        part_plant(&mut hil, inputs);
        let e = Instant::now();
        part_sample(&mut hil);
        let f = Instant::now();
        if let (false, Some(fc)) = (feed_changed, plan.feed_change) {
            if hil.time_s() >= fc.at_s {
                feed_changed = true;
                let mut cmd = hil.src.command();
                cmd.rotation = Hil::feed_command(fc.to);
                hil.src.set_command(cmd);
            }
        }
        part_record(&mut rec, &hil, plan.window_start_s);
        let g = Instant::now();
        for (acc, (x, y)) in t
            .iter_mut()
            .zip([(a, b), (b2, c), (c, d), (d, e), (e, f), (f, g)])
        {
            *acc += (y - x).as_secs_f64();
        }
    }
    let wall = wall0.elapsed().as_secs_f64();
    let cpu = hal_mock::cputime::thread_cpu_s()
        .zip(cpu0)
        .map_or(wall, |(b, a)| b - a);

    let n = images.len() as f64;
    let mut ctl = Controller::new(opts.settings).expect("controller");
    let r0 = Instant::now();
    part_replay(&mut ctl, &images);
    let step_s = r0.elapsed().as_secs_f64();
    assert_eq!(ctl.mode(), hil.controller.mode(), "replay diverged");

    let us = |s: f64| s / n * 1e6;
    println!(
        "{profile:?}: {n} scans, {:.0}x real time per CPU s",
        duration_s / cpu
    );
    println!("  firmware Controller::step   {:6.2} us/scan", us(step_s));
    println!("  cabinet I/O (mock HAL)      {:6.2}", us(t[0] - step_s));
    println!("  SRC + ASC simulators        {:6.2}", us(t[1]));
    println!("  harness to plant inputs     {:6.2}", us(t[2]));
    println!("  plant inputs + step         {:6.2}", us(t[3]));
    println!("  sensor sampling             {:6.2}", us(t[4]));
    println!("  recorder                    {:6.2}", us(t[5]));
    println!("  total (timed)               {:6.2}", us(t.iter().sum()));
    println!("  CPU                         {:6.2}", us(cpu));
}
