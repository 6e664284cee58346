//! Speed of the single-jack model: one jack stepped alone, six jacks stepped together, and the
//! article's 4 s position-loop step response on a 1 ms grid (including its discretization).
//! Targets (issue 2): ≥ 10 million jack-steps per second; the step response in under 1 ms.
//!
//! `cargo bench -p plant-sim --bench jack`

use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use plant_sim::drive::{Drive, DriveOptions};
use plant_sim::position_loop::PositionLoop;
use plant_sim::{Axis, Params};

const STEPS: u64 = 10_000;

fn drives(c: &mut Criterion) {
    let p = Params::article();
    let mut g = c.benchmark_group("jack");
    g.measurement_time(Duration::from_secs(3))
        .warm_up_time(Duration::from_secs(1));

    g.throughput(Throughput::Elements(STEPS));
    let mut one = Drive::article(&p, Axis::Z, 1e-3).unwrap_or_else(|e| panic!("{e}"));
    g.bench_function("single_jack_10k_steps", |b| {
        b.iter(|| {
            for k in 0..STEPS {
                one.step(
                    black_box(if k & 512 == 0 { 20.0 } else { -20.0 }),
                    black_box(0.0),
                );
            }
            black_box(one.xo_m())
        })
    });

    let mut fric = Drive::new(
        &p,
        Axis::Z,
        1e-4,
        DriveOptions {
            static_friction: true,
            ..Default::default()
        },
    )
    .unwrap_or_else(|e| panic!("{e}"));
    g.bench_function("single_jack_friction_10k_steps", |b| {
        b.iter(|| {
            for k in 0..STEPS {
                fric.step(
                    black_box(if k & 512 == 0 { 20.0 } else { -20.0 }),
                    black_box(0.0),
                );
            }
            black_box(fric.xo_m())
        })
    });

    g.throughput(Throughput::Elements(6 * STEPS));
    let axes = [Axis::X, Axis::Y, Axis::Y, Axis::Z, Axis::Z, Axis::Z];
    let mut six: Vec<Drive> = axes
        .iter()
        .map(|a| Drive::article(&p, *a, 1e-3).unwrap_or_else(|e| panic!("{e}")))
        .collect();
    g.bench_function("six_jacks_10k_steps", |b| {
        b.iter(|| {
            for k in 0..STEPS {
                let u = if k & 512 == 0 { 20.0 } else { -20.0 };
                for (i, d) in six.iter_mut().enumerate() {
                    d.step(black_box(u + i as f64), black_box(100.0));
                }
            }
            black_box(six[5].xo_m())
        })
    });
    g.finish();

    let mut g = c.benchmark_group("position_loop");
    g.measurement_time(Duration::from_secs(3))
        .warm_up_time(Duration::from_secs(1));
    let pl = PositionLoop::article(&p);
    g.bench_function("step_4s_1ms_grid", |b| {
        b.iter(|| black_box(pl.step_response(black_box(0.0001), 4.0, 0.001)))
    });
    g.bench_function("step_4s_20ms_grid", |b| {
        b.iter(|| black_box(pl.step_response(black_box(0.0001), 4.0, 0.02)))
    });
    g.bench_function("discretize_rate_loop_1ms", |b| {
        b.iter(|| black_box(pl.rate_loop().discretize(black_box(0.001))))
    });
    g.finish();
}

criterion_group!(benches, drives);
criterion_main!(benches);
