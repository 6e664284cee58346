//! `deadband`: the article's literal 1.27 mm deadband against the product default.
//!
//! The article (§II) drives a jack only when its error exceeds 0.00127 m, yet asks for
//! 0.00005 m accuracy (Table 1) and settles 0.0000254 m steps (§V.C): taken literally these
//! contradict each other. This scenario shows it with the firmware in the loop: z steps of the
//! article's four sizes and a slow z ramp (0.03 mm/s for 60 s: 1.8 mm), once with
//! `DeadbandSettings::ARTICLE` and once with the default (start 8 µm, stop 3 µm), on the
//! assembly's drive (motor friction, current limit).
//!
//! Checks: the default meets 0.05 mm on every step and along the ramp; the article setting
//! leaves every step below 1.27 mm unmoved (residual = step) and lets the ramp error grow to
//! about 1.27 mm, i.e. it cannot meet Table 1 (that is the finding, so it is what is checked).

use std::time::Instant;

use firmware::settings::{DeadbandSettings, Settings};

use super::manual::{run_move, MoveRun, PoseAxis};
use super::outcome::{Line, LineStyle, Panel};
use super::steps::ARTICLE_STEPS_M;
use super::{Options, Outcome, PlotSpec, Progress, ScenarioError};
use crate::report::{Check, TimeSeries};

/// Ramp rate of the slow-ramp case [m/s] (0.03 mm/s).
pub const RAMP_M_PER_S: f64 = 3.0e-5;
/// Ramp duration \[s\].
pub const RAMP_S: f64 = 60.0;
/// The article's deadband \[m\].
pub const ARTICLE_DEADBAND_M: f64 = 0.00127;

fn ramp(t: f64) -> f64 {
    RAMP_M_PER_S * t.clamp(0.0, RAMP_S)
}

/// Run the deadband scenario.
pub fn deadband(opts: &Options, progress: Progress<'_>) -> Result<Outcome, ScenarioError> {
    let wall = Instant::now();
    let j = PoseAxis::Z.first_jack();
    // The article setting needs a wider skew tolerance (jacks of one axis may stop 2.54 mm
    // apart): the firmware's own `Settings::article_deadband` widens it to 3 mm (and the
    // absolute limit with it).
    let mut article = opts.settings;
    article.deadband = DeadbandSettings::ARTICLE;
    let wide = Settings::article_deadband().tolerances;
    article.tolerances.skew_m = wide.skew_m;
    article.tolerances.skew_abs_m = wide.skew_abs_m;
    let variants = [
        ("article", article),
        (
            "default",
            Settings {
                deadband: DeadbandSettings::DEFAULT,
                ..opts.settings
            },
        ),
    ];
    let mut checks = Vec::new();
    let mut figures = Vec::new();
    let mut sim_s = 0.0;
    let mut series = TimeSeries::new(&["t_s", "target_m", "article_m", "default_m"]);
    let mut ramps: Vec<MoveRun> = Vec::new();
    let total = (variants.len() * (ARTICLE_STEPS_M.len() + 1)) as f64;
    let mut done = 0.0;
    for (name, settings) in variants {
        for size in ARTICLE_STEPS_M {
            let run = run_move(
                opts,
                settings,
                true,
                PoseAxis::Z,
                Box::new(move |_| size),
                4.0,
            )?;
            sim_s += run.sim_s;
            let residual = (size - run.final_travel_m(j)).abs();
            let starts = run.motor_starts[j];
            if name == "default" {
                checks.push(Check::at_most(
                    format!("default: z {size} m step residual [m] (Table 1: 0.05 mm)"),
                    residual,
                    opts.article.positioner.linear_accuracy_m,
                ));
            } else if size < ARTICLE_DEADBAND_M {
                checks.push(Check::at_least(
                    format!("article: z {size} m step never moves (residual [m] = step)"),
                    residual,
                    0.99 * size,
                ));
            } else {
                checks.push(Check::at_most(
                    format!("article: z {size} m step residual [m] <= 1.27 mm"),
                    residual,
                    ARTICLE_DEADBAND_M,
                ));
            }
            figures.push(serde_json::json!({
                "deadband": name, "case": "step", "size_m": size,
                "residual_m": residual, "motor_starts": starts,
            }));
            done += 1.0;
            progress(done / total);
        }
        let run = run_move(
            opts,
            settings,
            true,
            PoseAxis::Z,
            Box::new(ramp),
            RAMP_S + 4.0,
        )?;
        sim_s += run.sim_s;
        let max_err = run.max_error_m(j, 0.0);
        let residual = (ramp(RAMP_S) - run.final_travel_m(j)).abs();
        let starts = run.motor_starts[j];
        if name == "default" {
            checks.push(Check::at_most(
                "default: ramp 0.03 mm/s, largest error [m] (Table 1: 0.05 mm)",
                max_err,
                opts.article.positioner.linear_accuracy_m,
            ));
        } else {
            checks.push(Check::at_least(
                "article: ramp 0.03 mm/s, error grows to the deadband [m] (>= 1.2 mm)",
                max_err,
                0.0012,
            ));
        }
        figures.push(serde_json::json!({
            "deadband": name, "case": "ramp", "rate_m_per_s": RAMP_M_PER_S,
            "max_error_m": max_err, "residual_m": residual, "motor_starts": starts,
        }));
        ramps.push(run);
        done += 1.0;
        progress(done / total);
    }
    if let [a, d] = ramps.as_slice() {
        let n = a.t_s.len().min(d.t_s.len());
        for k in 0..n {
            series.push(vec![
                a.t_s[k],
                a.target_m[k],
                a.travel_m[k][j],
                d.travel_m[k][j],
            ]);
        }
    }
    let scaled = |col: &str, k: f64| -> Vec<(f64, f64)> {
        series
            .pairs("t_s", col)
            .into_iter()
            .map(|(t, v)| (t, v * k))
            .collect()
    };
    let error = |col: &str, k: f64| -> Vec<(f64, f64)> {
        let (tgt, got) = (scaled("target_m", k), scaled(col, k));
        tgt.iter().zip(got).map(|(a, b)| (a.0, a.1 - b.1)).collect()
    };
    let acc_um = opts.article.positioner.linear_accuracy_m * 1e6;
    let mut out = Outcome::new("deadband", checks)
        .timed(sim_s, wall.elapsed().as_secs_f64())
        .figure("cases", serde_json::Value::Array(figures));
    out.plots.push(PlotSpec {
        file: "ramp".into(),
        title: "Slow z ramp (0.03 mm/s): the article's 1.27 mm deadband vs the default".into(),
        x_label: "time [s]".into(),
        panels: vec![
            Panel::lines(
                "z1 travel [mm]",
                vec![
                    Line::new("command", scaled("target_m", 1e3)).styled(LineStyle::Reference),
                    Line::new("article deadband", scaled("article_m", 1e3)),
                    Line::new("default deadband", scaled("default_m", 1e3))
                        .styled(LineStyle::Dashed),
                ],
            ),
            Panel::lines(
                "article: error [mm]",
                vec![Line::new("command − travel", error("article_m", 1e3))],
            )
            .limit(ARTICLE_DEADBAND_M * 1e3, "1.27 mm deadband"),
            Panel::lines(
                "default: error [µm]",
                vec![Line::new("command − travel", error("default_m", 1e6))],
            )
            .band(acc_um, "Table 1"),
        ],
        markers: Vec::new(),
    });
    out.series.push(("ramp".into(), series));
    Ok(out)
}
