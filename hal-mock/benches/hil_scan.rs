//! One HIL scan (the firmware's `Cabinet::scan` over the virtual devices, the SRC and ASC
//! simulators) plus 20 ms of plant, in the middle of a tracking pass, on the ideal and on the
//! realistic plant (the default of `srp track`).
//!
//! `cargo bench -p hal-mock --bench hil_scan`. Criterion (the standard Rust statistics-driven
//! benchmark harness) reports the time per iteration; 20 ms divided by it is the real-time
//! factor of the HIL on one core. Issue 13 asks for 10,000x on the realistic plant (2 µs per
//! scan); a regression shows here as a change of the time per iteration, which criterion
//! reports against the last run. (`cargo run --release -p hal-mock --example hil_breakdown`
//! splits a whole pass's scan time into its parts.)

use criterion::{criterion_group, criterion_main, Criterion};
use firmware::protocol::{Mode, PositionCommand};
use hal_mock::hil::{table_from_plant, Hil, HilConfig};
use hal_mock::profile::PassProfile;
use hal_mock::scenario::Options;
use plant_sim::assembly::{AssemblyInputs, PlantProfile};

fn tracking_hil(plant: PlantProfile) -> Hil {
    let opts = Options::on_plant(plant);
    let profile = PassProfile::TRACK;
    let mut plant = opts.plant().expect("plant");
    plant
        .set_inputs(AssemblyInputs {
            elevation_deg: profile.elevation_deg(0.0),
            ..Default::default()
        })
        .expect("inputs");
    plant.place_at_best_focus();
    plant.place_rotation_deg(-120.0);
    let config = HilConfig {
        settings: opts.settings,
        src_link: opts.src_link,
        asc_link: opts.asc_link,
        seed: 1,
        table: Some(table_from_plant(&plant, &opts.settings)),
        command: PositionCommand {
            x_nm: 0,
            y_nm: 0,
            z_nm: 0,
            rotation: Hil::feed_command(1),
        },
        mode: Mode::Auto,
    };
    let mut hil =
        Hil::new(plant, config, Box::new(move |t| profile.elevation_deg(t))).expect("hil");
    // Into the rise: table loaded, auto mode, jacks tracking.
    hil.run_until(60.0, |_| {}).expect("runs");
    hil
}

fn bench(c: &mut Criterion) {
    let mut hil = tracking_hil(PlantProfile::Ideal);
    c.bench_function("hil scan + 20 ms plant (tracking)", |b| {
        b.iter(|| hil.step().expect("step"));
    });
    let mut hil = tracking_hil(PlantProfile::Realistic);
    c.bench_function("hil scan + 20 ms realistic plant (tracking)", |b| {
        b.iter(|| hil.step().expect("step"));
    });
}

// The macro generates an undocumented public function.
#[allow(missing_docs)]
mod group {
    use super::*;
    criterion_group!(benches, bench);
}
use group::benches;
criterion_main!(benches);
