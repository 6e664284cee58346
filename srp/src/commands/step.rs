//! `srp step`: the position-loop step response of the article's model (Fig. 6, 11).
//!
//! `srp step --size 0.0001 [--limited] --csv` prints `t_s,x_m`, one row per loop sample
//! (0.02 s, or `--grid`) from 0 to `--duration`; without `--csv` it prints the step metrics,
//! `--json` the same as the one JSON document of every command. The metrics are always taken
//! on `srp paper`'s 1 ms grid, whatever the output grid, so both commands give the same figures.

use std::fmt::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;

use hal_mock::report::{Resolution, Unit};
use plant_sim::analysis::STEP_GRID_S;
use plant_sim::position_loop::{DemandLimits, PositionLoop, PositionLoopOptions, StepResponse};
use plant_sim::Params;
use serde_json::json;

use crate::bounds::{Real, Whole};
use crate::commands::hil::load_params;
use crate::document::{analysis_run, Document, Provenance};
use crate::params_use::{self, Reader};
use crate::printer;
use crate::term::quantity;
use crate::CliError;

/// Most samples a response may have (duration / grid).
pub const MAX_SAMPLES: f64 = 1_000_000.0;

/// Options of `srp step`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Step size in m, within the travel of the analysis axis (z: -0.1143..0.10668 m), at least
    /// 1 nm in size (the article uses 0.0000254, 0.0001, 0.000254 and 0.00254).
    #[arg(long, value_name = "M", allow_hyphen_values = true,
          value_parser = Real::new(-0.1778, 0.127).unit("m").min_magnitude(1e-9))]
    pub size: f64,
    /// Apply the speed (0.00127 m/s) and acceleration (0.025 m/s²) limits to the demand.
    #[arg(long)]
    pub limited: bool,
    /// Apply each command one sample late (computation delay; the article has none).
    #[arg(long)]
    pub delay: bool,
    /// Print the response as CSV `t_s,x_m` instead of the metrics.
    #[arg(long, conflicts_with = "json")]
    pub csv: bool,
    /// Print the metrics as the JSON document.
    #[arg(long)]
    pub json: bool,
    /// Length of the response in s (above 0, at most 600).
    #[arg(long, value_name = "S", default_value_t = 4.0, allow_hyphen_values = true,
          value_parser = Real::above(0.0, 600.0).unit("s"))]
    pub duration: f64,
    /// Output grid in s (0.0001..0.02); must divide the 0.02 s loop sample (default: one row
    /// per sample).
    #[arg(long, value_name = "S", allow_hyphen_values = true,
          value_parser = Real::new(1e-4, 0.02).unit("s"))]
    pub grid: Option<f64>,
    /// Parameter file (default: the built-in article.toml).
    #[arg(long, value_name = "FILE")]
    pub params: Option<PathBuf>,
    /// Also compute the response N times (1..100000) and print the mean time per computation
    /// (discretization + simulation) on stderr as `computed in <µs> us`.
    #[arg(long, value_name = "N", allow_hyphen_values = true,
          value_parser = Whole::new(1, 100_000))]
    pub time: Option<u64>,
}

/// Run `srp step`.
pub fn run(args: Args) -> Result<ExitCode, CliError> {
    printer::out(&render(&args)?);
    Ok(ExitCode::SUCCESS)
}

fn response(
    pl: &PositionLoop,
    size: f64,
    duration: f64,
    grid: f64,
) -> Result<StepResponse, CliError> {
    pl.step_response(size, duration, grid)
        .map_err(|e| CliError::usage(format!("--grid {grid}: {e}")))
}

/// The text `srp step` prints for `args`.
pub fn render(args: &Args) -> Result<String, CliError> {
    let (params, input) = load_params(args.params.as_ref())?;
    let not_used = params_use::not_used(&params, Reader::Analysis);
    printer::err(&params_use::warnings("step", &not_used));
    let axis = params.hil.analysis_axis;
    let (lo, hi) = travel(&params, axis);
    if !(lo..=hi).contains(&args.size) {
        return Err(CliError::usage(format!(
            "--size: {} m is outside the {} travel {lo}..{hi} m (Table 1)",
            args.size,
            axis.name()
        )));
    }
    let grid = args.grid.unwrap_or(params.loops.position_sample_s);
    if args.duration / grid > MAX_SAMPLES {
        return Err(CliError::usage(format!(
            "--duration {} s with --grid {grid} s gives {:.0} samples; at most {MAX_SAMPLES:.0}",
            args.duration,
            args.duration / grid
        )));
    }
    let opts = PositionLoopOptions {
        limits: args.limited.then(|| DemandLimits::article(&params)),
        one_sample_delay: args.delay,
        ..Default::default()
    };
    let pl = PositionLoop::new(&params, axis, opts);
    let r = response(&pl, args.size, args.duration, grid)?;
    if let Some(n) = args.time {
        let t0 = std::time::Instant::now();
        let mut sink = 0.0;
        for _ in 0..n {
            if let Ok(again) = pl.step_response(args.size, args.duration, grid) {
                sink += again.x_m.last().copied().unwrap_or(0.0);
            }
        }
        let us = t0.elapsed().as_secs_f64() * 1e6 / n as f64;
        printer::err(&format!(
            "computed in {us:.2} us (mean of {n}; {} samples; checksum {sink:.3e})\n",
            r.t_s.len()
        ));
    }
    let mut out = String::with_capacity(r.t_s.len() * 24);
    if args.csv {
        let (rt, rx) = (Resolution::of("t_s"), Resolution::of("x_m"));
        out.push_str("t_s,x_m\n");
        for (t, x) in r.t_s.iter().zip(&r.x_m) {
            let _ = writeln!(out, "{},{}", rt.format(*t), rx.format(*x));
        }
        return Ok(out);
    }
    // The metrics on paper's fine grid, whatever the output grid.
    let fine = response(&pl, args.size, args.duration, STEP_GRID_S)?;
    let m = fine.metrics(args.limited);
    if args.json {
        let figures = json!({
            "axis": axis.name(),
            "size_m": args.size,
            "limited": args.limited,
            "one_sample_delay": args.delay,
            "kp_per_s": params.loops.position_gain_per_s,
            "sample_s": params.loops.position_sample_s,
            "metrics_grid_s": STEP_GRID_S,
            "metrics": m,
        });
        let prov = Provenance {
            inputs: vec![input],
            params_not_used: not_used,
            options: json!({"duration_s": args.duration, "grid_s": grid}),
            ..Provenance::default()
        };
        return Ok(Document::new("step", vec![analysis_run("step", figures)], prov).to_text());
    }
    let opt =
        |v: Option<f64>| v.map_or_else(|| "not settled".into(), |x| quantity(x, Unit::Second, 1.0));
    let _ = writeln!(
        out,
        "step {} on {}, Kp {} 1/s, T {} s{}{}",
        quantity(args.size, Unit::Metre, args.size),
        axis.name(),
        params.loops.position_gain_per_s,
        params.loops.position_sample_s,
        if args.limited {
            ", speed and acceleration limited"
        } else {
            ""
        },
        if args.delay { ", one-sample delay" } else { "" },
    );
    let _ = writeln!(out, "  settling (2 %)     {}", opt(m.settling_s));
    let _ = writeln!(out, "  rise (10-90 %)     {}", opt(m.rise_time_s));
    let _ = writeln!(
        out,
        "  overshoot          {}",
        quantity(m.overshoot_pct, Unit::Percent, 1.0)
    );
    let _ = writeln!(
        out,
        "  peak motor speed   {} r/min",
        crate::term::number(m.peak_motor_speed_rpm)
    );
    let _ = writeln!(
        out,
        "  peak armature      {} V, {}",
        crate::term::number(m.peak_armature_v),
        quantity(m.peak_current_a, Unit::Ampere, m.peak_current_a)
    );
    let _ = writeln!(
        out,
        "  final error        {}",
        quantity(m.final_error_m, Unit::Metre, args.size)
    );
    let _ = writeln!(
        out,
        "  (figures on a {} grid, as srp paper; --csv prints the response on the output grid)",
        quantity(STEP_GRID_S, Unit::Second, STEP_GRID_S)
    );
    Ok(out)
}

/// Table 1's travel of `axis` in m.
pub fn travel(p: &Params, axis: plant_sim::Axis) -> (f64, f64) {
    let t = &p.positioner;
    match axis {
        plant_sim::Axis::X => (t.x_travel_min_m, t.x_travel_max_m),
        plant_sim::Axis::Y => (t.y_travel_min_m, t.y_travel_max_m),
        plant_sim::Axis::Z => (t.z_travel_min_m, t.z_travel_max_m),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(size: f64, limited: bool, csv: bool) -> Args {
        Args {
            size,
            limited,
            delay: false,
            csv,
            json: false,
            duration: 4.0,
            grid: None,
            params: None,
            time: None,
        }
    }

    #[test]
    fn csv_has_one_row_per_sample_from_0_to_4_s() {
        let text = render(&args(0.0001, false, true)).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[0], "t_s,x_m");
        assert_eq!(lines.len(), 1 + 201);
        assert_eq!(lines[1], "0.0000,0.00000000");
        let last: Vec<f64> = lines[201].split(',').map(|v| v.parse().unwrap()).collect();
        assert!((last[0] - 4.0).abs() < 1e-9);
        assert!((last[1] - 0.0001).abs() < 1e-7, "{}", last[1]);
        // one sample in: the first ZOH interval moves the jack, far from the step
        let second: Vec<f64> = lines[2].split(',').map(|v| v.parse().unwrap()).collect();
        assert!(second[1] > 0.0 && second[1] < 0.00005, "{}", second[1]);
    }

    #[test]
    fn limited_large_step_is_slower() {
        let free = render(&args(0.00254, false, true)).unwrap();
        let lim = render(&args(0.00254, true, true)).unwrap();
        let x_at_1s = |t: &str| -> f64 {
            t.lines()
                .nth(1 + 50)
                .unwrap()
                .split(',')
                .nth(1)
                .unwrap()
                .parse()
                .unwrap()
        };
        assert!(x_at_1s(&lim) < 0.0014, "{}", x_at_1s(&lim));
        assert!(x_at_1s(&free) > 0.0025);
    }

    #[test]
    fn metrics_do_not_depend_on_the_output_grid() {
        let a = render(&args(0.0001, false, false)).unwrap();
        let mut b = args(0.0001, false, false);
        b.grid = Some(0.01);
        assert_eq!(a, render(&b).unwrap());
        assert!(a.contains("settling (2 %)"), "{a}");
    }

    #[test]
    fn bad_input_is_a_usage_error() {
        let mut a = args(0.0001, false, true);
        a.grid = Some(0.003);
        assert_eq!(render(&a).unwrap_err().exit_code(), 2);
        a.grid = Some(0.0001);
        a.duration = 600.0;
        assert!(render(&a).unwrap_err().to_string().contains("--grid"));
        let a = args(0.12, false, true);
        assert!(render(&a).unwrap_err().to_string().starts_with("--size"));
        let mut a = args(0.0001, false, true);
        a.params = Some("/nonexistent.toml".into());
        assert_eq!(render(&a).unwrap_err().exit_code(), 3);
    }
}
