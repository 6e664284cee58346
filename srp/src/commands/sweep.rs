//! `srp sweep`: the virtual frequency analyser (`hal_mock::campaign::sweep`), the article's
//! Fig. 8 measured through the firmware and the drive.
//!
//! One run per loop and elevation (default: the rate loop of z1 at 45° and 88°, stepped sine
//! by correlation, 0.5 V peak to peak on its DAC line, 0.1-100 Hz), each in its own folder
//! with `response.csv`, `bode.png` (measurement, `srp paper`'s model, the article's stated
//! Fig. 8 figures) and `summary.json`; the checks compare the measurement with the model over
//! 1-50 Hz (rate) or 0.1-2 Hz (position) where the coherence is at least `--min-coherence`.

use std::process::ExitCode;

use hal_mock::campaign::sweep::{self, Injection, LoopKind, Method, SweepConfig, Target};
use serde_json::json;

use crate::bounds::{Real, Whole};
use crate::commands::hil::{finish, options, out_dir, scenario_error, Bar, CommonArgs};
use crate::CliError;

/// Which loops to measure.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Loops {
    /// DAC line → resolver (Fig. 8).
    Rate,
    /// SRC position command → transducers (Fig. 10).
    Position,
    /// Both.
    Both,
}

/// The estimator.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum MethodArg {
    /// Stepped sine, one frequency at a time, by correlation (the HP 3562A's swept sine).
    Correlation,
    /// A periodic logarithmic chirp, by FFT (rustfft), H1 per bin.
    Fft,
}

/// How the signal meets the DAC line.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum InjectionArg {
    /// In place of the SRDC's command (the article's set-up).
    Replace,
    /// Summed into the SRDC's command, the position loop closed.
    Add,
}

/// Options of `srp sweep`. Unlike the other HIL commands its `--plant` defaults to `ideal`:
/// the sweep's verdict compares the measured loop with the article's linear model (Fig. 8's
/// set-up), which only the ideal plant is; on `realistic` the same measurement shows what
/// friction, spread and compliance do to it (a commissioning record, expected to differ).
#[derive(clap::Args, Clone, Debug)]
#[command(mut_arg("plant", |a| a.default_value("ideal")))]
pub struct Args {
    /// Shared options (`--out` is the parent folder of the runs' folders; `--plant` defaults
    /// to `ideal` here, the model the verdict compares with).
    #[command(flatten)]
    pub common: CommonArgs,
    /// The loop measured.
    #[arg(
        long = "loop",
        value_enum,
        default_value = "rate",
        allow_hyphen_values = true
    )]
    pub loops: Loops,
    /// The drive: a jack (x, y1, y2, z1, z2, z3) or the rotation axis (its drive A).
    #[arg(long, default_value = "z1", allow_hyphen_values = true,
          value_parser = clap::builder::PossibleValuesParser::new(Target::NAMES))]
    pub target: String,
    /// The estimator.
    #[arg(
        long,
        value_enum,
        default_value = "correlation",
        allow_hyphen_values = true
    )]
    pub method: MethodArg,
    /// How the rate loop's signal meets the DAC line.
    #[arg(
        long,
        value_enum,
        default_value = "replace",
        allow_hyphen_values = true
    )]
    pub injection: InjectionArg,
    /// Rate-loop excitation, peak to peak on the DAC line in V (0.01..10).
    #[arg(long, value_name = "V", default_value_t = 0.5, allow_hyphen_values = true,
          value_parser = Real::new(0.01, 10.0).unit("V"))]
    pub amplitude_vpp: f64,
    /// Position-loop excitation, peak to peak of position command in mm (0.001..10).
    #[arg(long, value_name = "MM", default_value_t = 0.2, allow_hyphen_values = true,
          value_parser = Real::new(0.001, 10.0).unit("mm"))]
    pub amplitude_mm: f64,
    /// Antenna elevation held during a measurement in deg (0..90); repeat for several.
    #[arg(long, value_name = "DEG", default_values_t = [45.0, 88.0], allow_hyphen_values = true,
          value_parser = Real::new(0.0, 90.0).unit("deg"))]
    pub elevation: Vec<f64>,
    /// Lowest frequency in Hz (above 0, at most 10).
    #[arg(long, value_name = "HZ", default_value_t = 0.1, allow_hyphen_values = true,
          value_parser = Real::above(0.0, 10.0).unit("Hz"))]
    pub f_min: f64,
    /// Highest frequency in Hz (default: 100 for the rate loop, 10 for the position loop;
    /// below 500 and 25 Hz, the loops' sampling).
    #[arg(long, value_name = "HZ", allow_hyphen_values = true,
          value_parser = Real::above(0.0, 499.0).unit("Hz"))]
    pub f_max: Option<f64>,
    /// Stepped-sine frequencies per decade (2..100).
    #[arg(long, value_name = "N", default_value_t = 10, allow_hyphen_values = true,
          value_parser = Whole::new(2, 100))]
    pub points_per_decade: u64,
    /// Averages: blocks per frequency, or chirp periods (2..64).
    #[arg(long, value_name = "N", default_value_t = 4, allow_hyphen_values = true,
          value_parser = Whole::new(2, 64))]
    pub averages: u64,
    /// Chirp period in s (1..600); it must hold 2 periods of the lowest frequency.
    #[arg(long, value_name = "S", default_value_t = 40.0, allow_hyphen_values = true,
          value_parser = Real::new(1.0, 600.0).unit("s"))]
    pub chirp_period: f64,
    /// Points below this coherence are not compared with the model (above 0, at most 1).
    #[arg(long, value_name = "G", default_value_t = 0.95, allow_hyphen_values = true,
          value_parser = Real::above(0.0, 1.0))]
    pub min_coherence: f64,
    /// Largest gain difference from the model accepted in dB (above 0, at most 40).
    #[arg(long, value_name = "DB", default_value_t = 0.5, allow_hyphen_values = true,
          value_parser = Real::above(0.0, 40.0).unit("dB"))]
    pub tolerance_db: f64,
    /// Table 2's motor Coulomb friction (0.1 N m) in the plant: `on`, `off` (the article's
    /// linear model, which has no Coulomb term); default: as the assembly file says (on).
    #[arg(long, value_name = "ON_OFF", allow_hyphen_values = true,
          value_parser = ["on", "off"])]
    pub friction: Option<String>,
    /// Largest phase difference from the model accepted in deg (above 0, at most 180).
    #[arg(long, value_name = "DEG", default_value_t = 3.0, allow_hyphen_values = true,
          value_parser = Real::above(0.0, 180.0).unit("deg"))]
    pub tolerance_deg: f64,
}

/// The measurements the options ask for, one per loop and elevation.
pub fn configs(args: &Args) -> Result<Vec<SweepConfig>, CliError> {
    let target = Target::parse(&args.target)
        .ok_or_else(|| CliError::usage(format!("--target: unknown {:?}", args.target)))?;
    let kinds: &[LoopKind] = match args.loops {
        Loops::Rate => &[LoopKind::Rate],
        Loops::Position => &[LoopKind::Position],
        Loops::Both => &[LoopKind::Rate, LoopKind::Position],
    };
    let mut out = Vec::new();
    for &kind in kinds {
        for &el in &args.elevation {
            let base = match kind {
                LoopKind::Rate => SweepConfig::article_rate(el),
                LoopKind::Position => SweepConfig::article_position(el),
            };
            out.push(SweepConfig {
                target,
                method: match args.method {
                    MethodArg::Correlation => Method::Correlation,
                    MethodArg::Fft => Method::Fft,
                },
                injection: match args.injection {
                    InjectionArg::Replace => Injection::Replace,
                    InjectionArg::Add => Injection::Add,
                },
                amplitude_pp: match kind {
                    LoopKind::Rate => args.amplitude_vpp,
                    LoopKind::Position => args.amplitude_mm * 1e-3,
                },
                f_min_hz: args.f_min,
                f_max_hz: args.f_max.unwrap_or(base.f_max_hz),
                points_per_decade: args.points_per_decade as u32,
                averages: args.averages as u32,
                chirp_period_s: args.chirp_period,
                min_coherence: args.min_coherence,
                tolerance_db: args.tolerance_db,
                tolerance_deg: args.tolerance_deg,
                ..base
            });
        }
    }
    Ok(out)
}

/// Run `srp sweep`.
pub fn run(args: Args) -> Result<ExitCode, CliError> {
    let cfgs = configs(&args)?;
    for c in &cfgs {
        // Before the output folder is touched: bad input writes nothing.
        c.validate().map_err(scenario_error)?;
    }
    let (mut opts, mut prov) = options("sweep", &args.common, None)?;
    if let Some(f) = &args.friction {
        opts.assembly.load.motor_friction = f == "on";
    }
    if let serde_json::Value::Object(m) = &mut prov.options {
        m.insert(
            "sweep".into(),
            json!({
                "loop": format!("{:?}", args.loops).to_lowercase(),
                "target": args.target, "method": cfgs.first().map(|c| c.method.name()),
                "injection": cfgs.first().map(|c| c.injection.name()),
                "amplitude_vpp": args.amplitude_vpp, "amplitude_mm": args.amplitude_mm,
                "elevations_deg": args.elevation, "f_min_hz": args.f_min, "f_max_hz": args.f_max,
                "points_per_decade": args.points_per_decade, "averages": args.averages,
                "chirp_period_s": args.chirp_period, "min_coherence": args.min_coherence,
                "tolerance_db": args.tolerance_db, "tolerance_deg": args.tolerance_deg,
                "motor_friction": opts.assembly.load.motor_friction,
            }),
        );
    }
    let out = out_dir(&args.common, "out/sweep")?;
    let quiet = args.common.json || args.common.quiet;
    let mut outcomes = Vec::new();
    for cfg in &cfgs {
        let mut bar = Bar::new(&cfg.name(), quiet);
        let o = sweep::sweep(&opts, cfg, &mut |f| bar.update(f)).map_err(scenario_error)?;
        bar.finish();
        outcomes.push(o);
    }
    finish("sweep", &args.common, out, outcomes, prov, false)
}
