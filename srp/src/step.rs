//! `srp step`: the position-loop step response of the article's model (Fig. 6, 11).
//!
//! `srp step --size 0.0001 [--limited] --csv` prints `t_s,x_m`, one row per loop sample
//! (0.02 s) from 0 to 4 s; without `--csv` it prints the step metrics.

use std::path::PathBuf;
use std::process::ExitCode;

use plant_sim::position_loop::{DemandLimits, PositionLoop, PositionLoopOptions};
use plant_sim::Params;

use crate::CliError;

/// Options of `srp step`.
#[derive(clap::Args)]
pub struct Args {
    /// Step size [m] (the article uses 0.0000254, 0.0001, 0.000254 and 0.00254).
    #[arg(long, allow_negative_numbers = true)]
    pub size: f64,
    /// Apply the speed (0.00127 m/s) and acceleration (0.025 m/s²) limits to the demand.
    #[arg(long)]
    pub limited: bool,
    /// Apply each command one sample late (computation delay; the article has none).
    #[arg(long)]
    pub delay: bool,
    /// Print the response as CSV `t_s,x_m` instead of the metrics.
    #[arg(long)]
    pub csv: bool,
    /// Length of the response [s].
    #[arg(long, default_value_t = 4.0)]
    pub duration: f64,
    /// Output grid [s]; must divide the 0.02 s loop sample (default: one row per sample).
    #[arg(long)]
    pub grid: Option<f64>,
    /// Parameter file (default: the built-in article.toml).
    #[arg(long)]
    pub params: Option<PathBuf>,
    /// Also compute the response N times and print the mean time per computation
    /// (discretization + simulation) on stderr as `computed in <µs> us`.
    #[arg(long, value_name = "N")]
    pub time: Option<u32>,
}

/// Load the parameter set named on the command line, or the article's.
pub fn load_params(path: Option<&PathBuf>) -> Result<Params, CliError> {
    match path {
        Some(p) => Params::from_file(p).map_err(|e| CliError::usage(e.to_string())),
        None => Ok(Params::article()),
    }
}

/// Run `srp step`.
pub fn run(args: Args) -> Result<ExitCode, CliError> {
    print!("{}", render(&args)?);
    Ok(ExitCode::SUCCESS)
}

/// The text `srp step` prints for `args`.
pub fn render(args: &Args) -> Result<String, CliError> {
    let params = load_params(args.params.as_ref())?;
    let opts = PositionLoopOptions {
        limits: args.limited.then(|| DemandLimits::article(&params)),
        one_sample_delay: args.delay,
        ..Default::default()
    };
    let pl = PositionLoop::new(&params, params.hil.analysis_axis, opts);
    let grid = args.grid.unwrap_or(params.loops.position_sample_s);
    let r = pl
        .step_response(args.size, args.duration, grid)
        .map_err(|e| CliError::usage(e.to_string()))?;
    if let Some(n) = args.time.filter(|n| *n > 0) {
        let t0 = std::time::Instant::now();
        let mut sink = 0.0;
        for _ in 0..n {
            if let Ok(again) = pl.step_response(args.size, args.duration, grid) {
                sink += again.x_m.last().copied().unwrap_or(0.0);
            }
        }
        let us = t0.elapsed().as_secs_f64() * 1e6 / f64::from(n);
        eprintln!(
            "computed in {us:.2} us (mean of {n}; {} samples; checksum {sink:.3e})",
            r.t_s.len()
        );
    }
    let mut out = String::with_capacity(r.t_s.len() * 32);
    if args.csv {
        out.push_str("t_s,x_m\n");
        for (t, x) in r.t_s.iter().zip(&r.x_m) {
            out.push_str(&format!("{t:.6},{x:.12e}\n"));
        }
    } else {
        let m = r.metrics(args.limited);
        let opt = |v: Option<f64>| {
            v.map(|x| format!("{x:.4} s"))
                .unwrap_or_else(|| "none".into())
        };
        out.push_str(&format!(
            "step {} m, {} axis, Kp {} 1/s, T {} s{}{}\n",
            args.size,
            params.hil.analysis_axis.name(),
            params.loops.position_gain_per_s,
            params.loops.position_sample_s,
            if args.limited {
                ", speed/accel limited"
            } else {
                ""
            },
            if args.delay { ", one-sample delay" } else { "" },
        ));
        out.push_str(&format!("settling (2 %)    {}\n", opt(m.settling_s)));
        out.push_str(&format!("rise (10-90 %)    {}\n", opt(m.rise_time_s)));
        out.push_str(&format!("overshoot         {:.3} %\n", m.overshoot_pct));
        out.push_str(&format!(
            "peak motor speed  {:.1} r/min\n",
            m.peak_motor_speed_rpm
        ));
        out.push_str(&format!(
            "peak armature     {:.2} V, {:.3} A\n",
            m.peak_armature_v, m.peak_current_a
        ));
        out.push_str(&format!("final error       {:.3e} m\n", m.final_error_m));
    }
    Ok(out)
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
        assert!(lines[1].starts_with("0.000000,0.0"));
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
    fn bad_input_is_a_usage_error() {
        let e = render(&args(0.0, false, true)).unwrap_err();
        assert_eq!(e.exit_code(), 2);
        let mut a = args(0.0001, false, true);
        a.grid = Some(0.003);
        assert_eq!(render(&a).unwrap_err().exit_code(), 2);
        a.grid = None;
        a.params = Some("/nonexistent.toml".into());
        assert_eq!(render(&a).unwrap_err().exit_code(), 2);
    }
}
