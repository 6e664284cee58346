//! `steps`: the article's four position steps on each axis with the firmware in the loop.
//!
//! The article (§V.C) commands 0.0000254, 0.0001, 0.000254 and 0.00254 m steps. Each is run on
//! x, y and z twice:
//!
//! 1. **the article's chain**: deadband off, the article's linear drive (no motor friction, no
//!    amplifier current limit), and every sample of the first jack of the axis compared with plant-sim's own simulation of
//!    the same loop (`plant_sim::position_loop` with the controller's settings: by default
//!    Kp = 10 1/s, T = 0.02 s and the speed and acceleration limits of Table 1). They must agree
//!    within 2 % of the step at every sample: this checks the firmware's fixed-point loop, the
//!    ADC and DAC word formats and the DAC scaling against the float model;
//! 2. **the product**: default deadband and the assembly's drive (motor static friction, the
//!    11.76 A amplifier current limit): the final error must be within the 0.05 mm accuracy of
//!    Table 1 and every step must move.
//!
//! Why the chain has no current limit: the firmware's first demand after a step of 0.1 mm or
//! more is the acceleration-limited 0.5 mm/s (0.025 m/s² × 20 ms); the rate loop answers that
//! with about 24 A for a few milliseconds (0.45 × 134 rad/s as volts across 2.48 Ω), so with the
//! 11.76 A limit the jack lags the linear model by 2.2 µm at the first sample (2.2 % of a
//! 0.1 mm step). That is the plant's non-linearity, not the firmware's arithmetic, which is
//! what the 2 % comparison is there to check.

use std::time::Instant;

use firmware::settings::{BrakeSettings, DeadbandSettings, Settings};
use firmware::units::Metres;
use plant_sim::position_loop::{DemandLimits, PositionLoop, PositionLoopOptions};

use super::manual::{run_move, PoseAxis};
use super::outcome::{Line, LineStyle, Panel};
use super::{Options, Outcome, PlotSpec, Progress, ScenarioError};
use crate::report::{Check, TimeSeries};

/// The article's step sizes \[m\] (§V.C: 0.0000254, 0.0001, 0.000254, 0.00254).
pub const ARTICLE_STEPS_M: [f64; 4] = [0.0000254, 0.0001, 0.000254, 0.00254];

/// Simulated time after each step \[s\].
pub const STEP_DURATION_S: f64 = 4.0;

/// Largest allowed HIL − model difference, as a fraction of the step.
pub const AGREEMENT_FRACTION: f64 = 0.02;

/// The HIL step of one jack against plant-sim's analysis of the same chain.
#[derive(Clone, Debug)]
pub struct Comparison {
    /// Axis.
    pub axis: PoseAxis,
    /// Step size \[m\].
    pub size_m: f64,
    /// Sample times \[s\].
    pub t_s: Vec<f64>,
    /// HIL travel of the axis' first jack \[m\].
    pub hil_m: Vec<f64>,
    /// plant-sim's position-loop step response \[m\].
    pub model_m: Vec<f64>,
    /// Largest |HIL − model| \[m\].
    pub max_diff_m: f64,
    /// Time of the largest difference \[s\].
    pub max_diff_at_s: f64,
}

/// The settings of the article's chain: deadband off (no thresholds, filter or persistence)
/// and no brake delay, so the loop is the linear P loop of the model from the first scan.
pub fn chain_settings(base: &Settings) -> Settings {
    Settings {
        deadband: DeadbandSettings {
            start_m: Metres::ZERO,
            stop_m: Metres::ZERO,
            filter_shift: 0,
            start_scans: 1,
            noise_sigma_m: Metres::ZERO,
        },
        brakes: BrakeSettings {
            release_delay_us: 0,
            ..base.brakes
        },
        ..*base
    }
}

/// Run one step of the article's chain and compare it with plant-sim.
pub fn compare_step(
    opts: &Options,
    axis: PoseAxis,
    size_m: f64,
) -> Result<Comparison, ScenarioError> {
    let run = run_move(
        opts,
        chain_settings(&opts.settings),
        true,
        axis,
        Box::new(move |_| size_m),
        STEP_DURATION_S,
    )?;
    // The float reference runs the loop of the controller's settings (the `--settings` file),
    // not the article's constants: only then does the comparison check the arithmetic.
    let pl = &opts.settings.position_loop;
    let mut reference = opts.article.clone();
    reference.loops.position_gain_per_s = pl.kp_per_s.to_f64();
    reference.loops.position_sample_s = f64::from(pl.scan_period_us) * 1e-6;
    let model = PositionLoop::new(
        &reference,
        axis.plant_axis(),
        PositionLoopOptions {
            limits: Some(DemandLimits {
                speed_m_per_s: pl.speed_limit_m_per_s.to_f64(),
                accel_m_per_s2: pl.accel_limit_m_per_s2.to_f64(),
            }),
            ..PositionLoopOptions::default()
        },
    )
    .step_response(size_m, STEP_DURATION_S, 0.02)
    .map_err(|e| ScenarioError::BadOption("step", e.to_string()))?;
    let hil = run.jack(axis.first_jack());
    let n = hil.len().min(model.x_m.len());
    let mut max_diff_m = 0.0;
    let mut max_diff_at_s = 0.0;
    for ((h, m), t) in hil.iter().zip(&model.x_m).zip(&model.t_s) {
        let d = (h - m).abs();
        if d > max_diff_m {
            max_diff_m = d;
            max_diff_at_s = *t;
        }
    }
    if n < model.x_m.len() {
        // A HIL run that stopped early cannot agree.
        max_diff_m = f64::INFINITY;
    }
    Ok(Comparison {
        axis,
        size_m,
        t_s: model.t_s[..n].to_vec(),
        hil_m: hil[..n].to_vec(),
        model_m: model.x_m[..n].to_vec(),
        max_diff_m,
        max_diff_at_s,
    })
}

/// 2 % settling time of a response to a step of `size_m` \[s\] (`None`: not settled).
pub fn settling_s(t_s: &[f64], x_m: &[f64], size_m: f64) -> Option<f64> {
    let band = AGREEMENT_FRACTION * size_m.abs();
    let mut settled = Some(0.0);
    for (i, x) in x_m.iter().enumerate() {
        if (x - size_m).abs() > band {
            settled = t_s.get(i + 1).copied();
        }
    }
    settled
}

/// Run the steps scenario.
pub fn steps(opts: &Options, progress: Progress<'_>) -> Result<Outcome, ScenarioError> {
    let wall = Instant::now();
    let mut checks = Vec::new();
    let mut sim_s = 0.0;
    let mut table = Vec::new();
    let mut series = TimeSeries::new(&["jack", "size_m", "t_s", "hil_m", "model_m"]);
    let mut plots_z = Vec::new();
    let mut diffs_z = Vec::new();
    let total = (PoseAxis::ALL.len() * ARTICLE_STEPS_M.len()) as f64;
    let mut done = 0.0;
    for axis in PoseAxis::ALL {
        for size in ARTICLE_STEPS_M {
            let c = compare_step(opts, axis, size)?;
            sim_s += 2.5 + STEP_DURATION_S;
            checks.push(Check::at_most(
                format!(
                    "{} {size} m, article chain: |HIL - plant-sim| max [m] <= 2 % of step",
                    axis.name()
                ),
                c.max_diff_m,
                AGREEMENT_FRACTION * size,
            ));
            let hil_settle = settling_s(&c.t_s, &c.hil_m, size);
            let model_settle = settling_s(&c.t_s, &c.model_m, size);
            checks.push(Check::at_most(
                format!("{} {size} m, article chain: 2 % settling [s]", axis.name()),
                hil_settle.unwrap_or(f64::INFINITY),
                STEP_DURATION_S,
            ));
            let product = run_move(
                opts,
                opts.settings,
                true,
                axis,
                Box::new(move |_| size),
                STEP_DURATION_S,
            )?;
            sim_s += product.sim_s;
            let j = axis.first_jack();
            let final_err = (product.final_travel_m(j) - size).abs();
            checks.push(Check::at_most(
                format!(
                    "{} {size} m, product (default deadband, friction): final error [m]",
                    axis.name()
                ),
                final_err,
                opts.article.positioner.linear_accuracy_m,
            ));
            checks.push(Check::holds(
                format!("{} {size} m, product: no interlock", axis.name()),
                product.interlocks_seen.is_empty() && product.manual_reached,
            ));
            table.push(serde_json::json!({
                "axis": axis.name(),
                "size_m": size,
                "hil_settling_s": hil_settle,
                "model_settling_s": model_settle,
                "max_diff_m": c.max_diff_m,
                "max_diff_at_s": c.max_diff_at_s,
                "product_final_error_m": final_err,
                "product_motor_starts": product.motor_starts[j],
            }));
            for k in 0..c.t_s.len() {
                series.push(vec![j as f64, size, c.t_s[k], c.hil_m[k], c.model_m[k]]);
            }
            if axis == PoseAxis::Z {
                let pct = |v: &[f64]| -> Vec<(f64, f64)> {
                    c.t_s
                        .iter()
                        .zip(v)
                        .map(|(t, x)| (*t, 100.0 * x / size))
                        .collect()
                };
                let diff: Vec<f64> = c.hil_m.iter().zip(&c.model_m).map(|(h, m)| h - m).collect();
                // 0.0254 mm, not 0.025400000000000002 mm.
                let mm = (size * 1e7).round() / 1e4;
                plots_z.push(Line::new(format!("HIL {mm} mm"), pct(&c.hil_m)));
                plots_z.push(
                    Line::new(format!("plant-sim {mm} mm"), pct(&c.model_m))
                        .styled(LineStyle::Dashed),
                );
                diffs_z.push(Line::new(format!("{mm} mm"), pct(&diff)));
            }
            done += 1.0;
            progress(done / total);
        }
    }
    let mut out = Outcome::new("steps", checks)
        .timed(sim_s, wall.elapsed().as_secs_f64())
        .figure("steps", serde_json::Value::Array(table));
    out.plots.push(PlotSpec {
        file: "z_steps".into(),
        title: "z steps, firmware in the loop (solid) vs plant-sim (dashed), Table 1 limits".into(),
        x_label: "time after the step [s]".into(),
        panels: vec![
            Panel::lines("travel [% of step]", plots_z),
            Panel {
                weight: 1,
                ..Panel::lines("HIL − plant-sim [% of step]", diffs_z)
                    .band(100.0 * AGREEMENT_FRACTION, "check")
            },
        ],
        markers: Vec::new(),
    });
    out.series.push(("steps".into(), series));
    Ok(out)
}
