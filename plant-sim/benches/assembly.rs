//! Cost of 20 ms of the whole plant: six jacks and the rotation axis, as the HIL cabinet steps
//! it once per scan. Target: at most 1 µs per 20 ms step (so that `srp track` can run the
//! firmware in the loop at ≥ 10,000× real time).
//!
//! `cargo bench -p plant-sim --bench assembly`. Criterion times wall clock: on a shared machine
//! the CPU time of a long run (`/usr/bin/time` on 10⁶ steps) is the steadier figure.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use plant_sim::assembly::{Assembly, AssemblyInputs, DRIVES, ROTATION_A, ROTATION_B};

const DT: f64 = 0.02;

fn warmed(command_v: [f64; DRIVES], elevation_deg: f64) -> Assembly {
    let mut a = Assembly::builtin().unwrap_or_else(|e| panic!("{e}"));
    let inputs = AssemblyInputs {
        command_v,
        enables: 0xFF,
        brakes_released: 0xFF,
        elevation_deg,
    };
    a.set_inputs(inputs).unwrap_or_else(|e| panic!("{e}"));
    for _ in 0..100 {
        a.step(DT).unwrap_or_else(|e| panic!("{e}"));
    }
    a
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("assembly_20ms");
    // every jack running steadily (tracking the focus curve), rotation preloaded and holding
    let mut moving = [1.2; DRIVES];
    moving[ROTATION_A] = 0.1;
    moving[ROTATION_B] = -0.1;
    // (the jacks reverse every 2000 steps, 40 s, so that none runs into a stop however long
    // criterion measures; the reversal itself is a handful of refined steps)
    let mut a = warmed(moving, 45.0);
    let mut k = 0usize;
    g.bench_function("jacks_moving_rotation_preloaded", |b| {
        b.iter(|| {
            k += 1;
            if k.is_multiple_of(2000) {
                let mut inputs = *a.inputs();
                for v in inputs.command_v.iter_mut().take(6) {
                    *v = -*v;
                }
                a.set_inputs(inputs).unwrap_or_else(|e| panic!("{e}"));
            }
            a.step(black_box(DT))
        })
    });
    // every drive enabled at zero command: the y jacks creep under their load (above the
    // motor's static friction), the z and x jacks are held by it, the ring is held
    let mut a = warmed([0.0; DRIVES], 45.0);
    g.bench_function("all_enabled_at_rest", |b| b.iter(|| a.step(black_box(DT))));
    // brakes set, drives off: the controller's safe state
    let mut a = Assembly::builtin().unwrap_or_else(|e| panic!("{e}"));
    g.bench_function("safe_state", |b| b.iter(|| a.step(black_box(DT))));
    // the cabinet's read of the sensors once per scan
    let mut a = warmed(moving, 45.0);
    g.bench_function("sample_sensors", |b| {
        b.iter(|| black_box(a.sample_sensors()))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
