//! The article's analysis (Sec. V), figure by figure, as data: rate-loop frequency response
//! (Fig. 7), position-loop frequency response (Fig. 10), step responses (Fig. 9, 11), the
//! sensitivity variants, and the comparison with the article's printed numbers.

use std::f64::consts::PI;

use serde::Serialize;

use crate::freq::{
    continuous_modes, db, discrete_modes, first_fall_through, local_maxima, log_grid, margins,
    refine_grid, unwrapped_phase_deg, Margins,
};
use crate::lti::{Lti, C64};
use crate::params::Params;
use crate::position_loop::{
    DemandLimits, PositionLoop, PositionLoopOptions, StepMetrics, StepResponse,
};
use crate::rate_loop::{dc_gain_rad_per_s_per_v, input, output, rate_loop, RateLoopOptions};

/// The four step sizes of the article \[m\]: Fig. 11 (0.0001) and the measurements of Sec. V.C.
pub const STEP_SIZES_M: [f64; 4] = [0.0000254, 0.0001, 0.000254, 0.00254];
/// Length of the simulated step responses \[s\].
pub const STEP_DURATION_S: f64 = 4.0;
/// Output grid of the simulated step responses \[s\].
pub const STEP_GRID_S: f64 = 0.001;

/// Rate-loop figures (Fig. 7), command \[V\] to motor speed [rad/s].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RateLoopFigures {
    /// |H| at DC \[dB\].
    pub dc_gain_db: f64,
    /// First frequency where |H| falls through −3 dB absolute \[Hz\].
    pub bandwidth_hz: Option<f64>,
    /// Phase at that frequency \[deg\] (unwrapped from 0 at DC).
    pub phase_at_bandwidth_deg: Option<f64>,
    /// Frequency of the largest local maximum of |H| between 1 and 100 Hz \[Hz\].
    pub resonance_hz: Option<f64>,
    /// Its height relative to the DC gain \[dB\].
    pub resonance_rel_dc_db: Option<f64>,
}

/// Position-loop figures (Fig. 10, 11), position command to transducer position.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PositionLoopFigures {
    /// |T| at DC \[dB\].
    pub dc_gain_db: f64,
    /// First frequency where |T| falls through −3 dB \[Hz\].
    pub bandwidth_hz: Option<f64>,
    /// Smallest gain margin over all phase crossovers \[dB\].
    pub gain_margin_db: Option<f64>,
    /// Phase margin at the main (first) gain crossover \[deg\].
    pub phase_margin_deg: Option<f64>,
    /// Main gain crossover \[Hz\].
    pub gain_crossover_hz: Option<f64>,
    /// Phase crossover with the smallest gain margin \[Hz\].
    pub phase_crossover_hz: Option<f64>,
    /// All crossings of the loop transfer (to show that aliased modes add none).
    pub crossings: Margins,
    /// Largest local maximum of |T| between 1 Hz and Nyquist \[Hz\].
    pub resonance_hz: Option<f64>,
    /// Its height relative to DC \[dB\].
    pub resonance_rel_dc_db: Option<f64>,
    /// Largest closed-loop pole modulus (< 1: stable).
    pub spectral_radius: f64,
    /// The plant's modes as seen through the 50 Hz sampler (aliased frequency, Hz).
    pub aliased_modes_hz: Vec<f64>,
    /// Step metrics for [`STEP_SIZES_M`], unlimited and limited.
    pub steps: Vec<StepMetrics>,
}

/// A Bode series: frequency \[Hz\], magnitude \[dB\], unwrapped phase \[deg\].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Bode {
    /// Name of the variant.
    pub name: String,
    /// Frequencies \[Hz\].
    pub f_hz: Vec<f64>,
    /// Magnitude \[dB\].
    pub mag_db: Vec<f64>,
    /// Phase \[deg\], unwrapped.
    pub phase_deg: Vec<f64>,
}

/// A named variant's figures (the sensitivity study).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Variant<T> {
    /// Name.
    pub name: String,
    /// Figures.
    pub figures: T,
}

/// A fitted parameter set: the article's parameters with Kp chosen so the discrete position
/// loop's −3 dB bandwidth is the article's 0.5 Hz. Not the default anywhere; reported so the
/// reader sees what the article's figure would require.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FittedGain {
    /// Name of the set.
    pub name: String,
    /// The fitted Kp [1/s].
    pub position_gain_per_s: f64,
    /// Its figures.
    pub figures: PositionLoopFigures,
}

/// Everything `srp paper` reports.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PaperReport {
    /// Rate loop, article model.
    pub rate_loop: RateLoopFigures,
    /// Position loop, article model.
    pub position_loop: PositionLoopFigures,
    /// Rate-loop sensitivity variants (2× inertia, La → 0, both, 30 Hz amplifier lag).
    pub rate_loop_variants: Vec<Variant<RateLoopFigures>>,
    /// Position-loop variants (2× inertia, one-sample delay).
    pub position_loop_variants: Vec<Variant<PositionLoopFigures>>,
    /// Fitted Kp for the article's 0.5 Hz bandwidth.
    pub fitted: Option<FittedGain>,
    /// Open-loop natural frequencies of the jack \[Hz\] with damping ratios.
    pub natural_frequencies: Vec<(f64, f64)>,
    /// Rate-loop DC gain in closed form [rad/s per V].
    pub rate_loop_dc_rad_per_s_per_v: f64,
}

/// Series for plots and CSV.
#[derive(Debug, Clone, PartialEq)]
pub struct PaperSeries {
    /// Rate-loop Bode, one per variant (nominal first).
    pub rate_bode: Vec<Bode>,
    /// Position-loop (closed, discrete) Bode, nominal and 2× inertia.
    pub position_bode: Vec<Bode>,
    /// Step responses, unlimited then limited, per size.
    pub steps: Vec<(StepResponse, bool)>,
}

fn rate_grid(sys: &Lti) -> Vec<f64> {
    refine_grid(
        &log_grid(0.01, 1000.0, 3000),
        &continuous_modes(&sys.eigenvalues()),
    )
}

fn rate_h(sys: &Lti, f_hz: f64) -> C64 {
    sys.freq_response(output::OMEGA_M, input::COMMAND_V, 2.0 * PI * f_hz)
}

/// Phase of `h` [deg] on the branch nearest `reference_deg`.
fn phase_near(h: C64, reference_deg: f64) -> f64 {
    let p = h.arg().to_degrees();
    p + 360.0 * ((reference_deg - p) / 360.0).round()
}

/// Phase [deg] at `f` on the unwrapped branch of the grid's nearest lower point.
fn phase_at(grid: &[f64], phases: &[f64], f: f64, h: C64) -> f64 {
    let i = grid.partition_point(|g| *g <= f).saturating_sub(1);
    phase_near(h, phases.get(i).copied().unwrap_or(0.0))
}

/// Rate-loop figures of a rate-loop system.
pub fn rate_loop_figures(sys: &Lti) -> RateLoopFigures {
    let grid = rate_grid(sys);
    let mag = |f: f64| db(rate_h(sys, f));
    let dc_gain_db = db(rate_h(sys, 1e-7));
    let bw = first_fall_through(&grid, -3.0, mag);
    let hs: Vec<C64> = grid.iter().map(|f| rate_h(sys, *f)).collect();
    let ph = unwrapped_phase_deg(&hs);
    let phase_bw = bw.map(|f| phase_at(&grid, &ph, f, rate_h(sys, f)));
    let peak = local_maxima(&grid, 1.0, 100.0, mag).into_iter().next();
    RateLoopFigures {
        dc_gain_db,
        bandwidth_hz: bw,
        phase_at_bandwidth_deg: phase_bw,
        resonance_hz: peak.map(|p| p.0),
        resonance_rel_dc_db: peak.map(|p| p.1 - dc_gain_db),
    }
}

/// Bode series of a rate-loop system on its refined grid.
pub fn rate_loop_bode(name: &str, sys: &Lti) -> Bode {
    let grid: Vec<f64> = rate_grid(sys).into_iter().filter(|f| *f >= 0.1).collect();
    let hs: Vec<C64> = grid.iter().map(|f| rate_h(sys, *f)).collect();
    Bode {
        name: name.to_string(),
        mag_db: hs.iter().map(|h| db(*h)).collect(),
        phase_deg: unwrapped_phase_deg(&hs),
        f_hz: grid,
    }
}

/// The frequency grid of the discrete position loop: 1 mHz to just below Nyquist, refined at
/// the open- and closed-loop discrete modes (the aliased torsional spikes sit there).
fn position_grid(pl: &PositionLoop) -> Vec<f64> {
    let plant = pl.plant_discrete();
    let nyq = 0.5 / plant.dt_s;
    let mut modes = discrete_modes(&plant.eigenvalues(), plant.dt_s);
    let k = pl.loop_gain();
    let g = plant.gamma.column(input::COMMAND_V).into_owned();
    let cx = plant.c.row(output::X_O).into_owned();
    let cl = &plant.phi - &g * cx * k;
    let cl_poles: Vec<C64> = cl.complex_eigenvalues().iter().copied().collect();
    modes.extend(discrete_modes(&cl_poles, plant.dt_s));
    refine_grid(&log_grid(1e-3, nyq * (1.0 - 1e-9), 4000), &modes)
}

/// Position-loop figures, including the step metrics.
pub fn position_loop_figures(params: &Params, pl: &PositionLoop) -> PositionLoopFigures {
    let plant = pl.plant_discrete();
    let grid = position_grid(pl);
    let t = |f: f64| pl.closed_loop_response(&plant, f);
    let dc_gain_db = db(t(1e-7));
    let bw = first_fall_through(&grid, -3.0, |f| db(t(f)));
    let mut m = margins(&grid, |f| pl.loop_response(&plant, f));
    let nyq = 0.5 / plant.dt_s;
    // At Nyquist z = −1 and L is real: a negative value there is a phase crossover that a
    // sign-change search inside (0, Nyquist) cannot see (for a sampled integrator it is the
    // classic 2/(K·T) gain margin).
    let l_nyq = pl.loop_response(&plant, nyq);
    if l_nyq.re < 0.0 && l_nyq.im.abs() <= 1e-9 * l_nyq.norm() {
        m.phase_crossovers.push(crate::freq::Crossing {
            f_hz: nyq,
            margin: -db(l_nyq),
        });
    }
    let peak = local_maxima(&grid, 1.0, nyq, |f| db(t(f)))
        .into_iter()
        .next();
    let mut aliased: Vec<f64> = discrete_modes(&plant.eigenvalues(), plant.dt_s)
        .iter()
        .map(|m| m.f_hz)
        .collect();
    aliased.sort_by(f64::total_cmp);
    let mut steps = Vec::new();
    for limited in [false, true] {
        for size in STEP_SIZES_M {
            let p = step_loop(params, pl, limited);
            if let Ok(r) = p.step_response(size, STEP_DURATION_S, STEP_GRID_S) {
                steps.push(r.metrics(limited));
            }
        }
    }
    PositionLoopFigures {
        dc_gain_db,
        bandwidth_hz: bw,
        gain_margin_db: m.gain_margin_db(),
        phase_margin_deg: m.phase_margin_deg(),
        gain_crossover_hz: m.gain_crossovers.first().map(|c| c.f_hz),
        phase_crossover_hz: m.phase_crossover_hz(),
        crossings: m,
        resonance_hz: peak.map(|p| p.0),
        resonance_rel_dc_db: peak.map(|p| p.1 - dc_gain_db),
        spectral_radius: pl.closed_loop_spectral_radius(),
        aliased_modes_hz: aliased,
        steps,
    }
}

fn step_loop(params: &Params, pl: &PositionLoop, limited: bool) -> PositionLoop {
    let mut opts = pl.options();
    opts.limits = limited.then(|| DemandLimits::article(params));
    PositionLoop::new(pl.params(), pl.axis(), opts)
}

/// Bode series of the closed discrete position loop.
pub fn position_loop_bode(name: &str, pl: &PositionLoop) -> Bode {
    let plant = pl.plant_discrete();
    let grid: Vec<f64> = position_grid(pl)
        .into_iter()
        .filter(|f| *f >= 0.01)
        .collect();
    let hs: Vec<C64> = grid
        .iter()
        .map(|f| pl.closed_loop_response(&plant, *f))
        .collect();
    Bode {
        name: name.to_string(),
        mag_db: hs.iter().map(|h| db(*h)).collect(),
        phase_deg: unwrapped_phase_deg(&hs),
        f_hz: grid,
    }
}

/// Kp [1/s] that gives the discrete position loop a −3 dB bandwidth of `target_hz`
/// (bisection on Kp between 0.1 and the article's value).
pub fn fit_position_gain(params: &Params, target_hz: f64) -> Option<f64> {
    let bw = |kp: f64| {
        let mut p = params.clone();
        p.loops.position_gain_per_s = kp;
        let pl = PositionLoop::article(&p);
        let plant = pl.plant_discrete();
        first_fall_through(&log_grid(1e-3, 20.0, 800), -3.0, |f| {
            db(pl.closed_loop_response(&plant, f))
        })
    };
    let (mut lo, mut hi) = (0.1, params.loops.position_gain_per_s.max(0.2));
    if bw(lo)? > target_hz || bw(hi)? < target_hz {
        return None;
    }
    for _ in 0..50 {
        let mid = 0.5 * (lo + hi);
        if bw(mid)? < target_hz {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Some(0.5 * (lo + hi))
}

/// Run the whole analysis for the analysis axis of `params`.
pub fn paper(params: &Params) -> (PaperReport, PaperSeries) {
    let axis = params.hil.analysis_axis;
    let nominal = RateLoopOptions::default();
    let zero_l = RateLoopOptions {
        zero_inductance: true,
        ..nominal
    };
    let lag = RateLoopOptions {
        amplifier: crate::rate_loop::AmplifierModel::FirstOrderLag,
        ..nominal
    };
    let double = params.with_inertia_scaled(2.0);
    let rate_cases: [(&str, &Params, RateLoopOptions); 5] = [
        ("nominal", params, nominal),
        ("2x motor+gearbox inertia", &double, nominal),
        ("La -> 0", params, zero_l),
        ("2x inertia and La -> 0", &double, zero_l),
        ("30 Hz amplifier lag", params, lag),
    ];
    let mut rate_variants = Vec::new();
    let mut rate_bode = Vec::new();
    for (name, p, o) in rate_cases {
        let sys = rate_loop(p, axis, o);
        rate_variants.push(Variant {
            name: name.to_string(),
            figures: rate_loop_figures(&sys),
        });
        rate_bode.push(rate_loop_bode(name, &sys));
    }
    let rate_nominal = rate_variants.remove(0).figures;

    let pl = PositionLoop::article(params);
    let position = position_loop_figures(params, &pl);
    let pl2 = PositionLoop::article(&double);
    let pld = PositionLoop::new(
        params,
        axis,
        PositionLoopOptions {
            one_sample_delay: true,
            ..Default::default()
        },
    );
    let position_variants = vec![
        Variant {
            name: "2x motor+gearbox inertia".into(),
            figures: position_loop_figures(&double, &pl2),
        },
        Variant {
            name: "one-sample computation delay".into(),
            figures: position_loop_figures(params, &pld),
        },
    ];
    let position_bode = vec![
        position_loop_bode("nominal", &pl),
        position_loop_bode("2x motor+gearbox inertia", &pl2),
    ];

    let fitted = fit_position_gain(params, 0.5).map(|kp| {
        let mut p = params.clone();
        p.loops.position_gain_per_s = kp;
        FittedGain {
            name: "fit-kp-0.5hz".into(),
            position_gain_per_s: kp,
            figures: position_loop_figures(&p, &PositionLoop::article(&p)),
        }
    });

    let mut steps = Vec::new();
    for limited in [false, true] {
        for size in STEP_SIZES_M {
            if let Ok(r) =
                step_loop(params, &pl, limited).step_response(size, STEP_DURATION_S, STEP_GRID_S)
            {
                steps.push((r, limited));
            }
        }
    }

    let jack = crate::model::JackModel::new(params, axis).lti();
    let mut nat: Vec<(f64, f64)> = jack
        .eigenvalues()
        .iter()
        .filter(|l| l.im >= 0.0)
        .map(|l| {
            let wn = l.norm();
            (wn / (2.0 * PI), if wn > 0.0 { -l.re / wn } else { 0.0 })
        })
        .collect();
    nat.sort_by(|a, b| a.0.total_cmp(&b.0));

    (
        PaperReport {
            rate_loop: rate_nominal,
            position_loop: position,
            rate_loop_variants: rate_variants,
            position_loop_variants: position_variants,
            fitted,
            natural_frequencies: nat,
            rate_loop_dc_rad_per_s_per_v: dc_gain_rad_per_s_per_v(params),
        },
        PaperSeries {
            rate_bode,
            position_bode,
            steps,
        },
    )
}

/// One row of the comparison table.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Row {
    /// What is compared.
    pub quantity: String,
    /// The article's value as printed.
    pub article: String,
    /// This model's value.
    pub model: String,
    /// Why they agree or differ, in one line.
    pub note: String,
}

fn opt(v: Option<f64>, prec: usize, unit: &str) -> String {
    match v {
        Some(x) => format!("{x:.prec$} {unit}"),
        None => "none".to_string(),
    }
}

/// The table "quantity | article | this model | note".
pub fn comparison(params: &Params, r: &PaperReport) -> Vec<Row> {
    let mut rows = Vec::new();
    let mut row = |q: &str, a: &str, m: String, n: String| {
        rows.push(Row {
            quantity: q.into(),
            article: a.into(),
            model: m,
            note: n,
        })
    };
    let rl = &r.rate_loop;
    let g = r.rate_loop_dc_rad_per_s_per_v;
    row(
        "rate loop DC gain (cmd V -> wm rad/s)",
        "about -1 dB",
        format!("{:.2} dB", rl.dc_gain_db),
        format!("Ka/(Kb+Ka*Kr) = {g:.3}: back-EMF, not the resolver (Ka*Kr = 2 % of Kb), sets it"),
    );
    let em = r
        .natural_frequencies
        .iter()
        .find(|(f, _)| *f > 1.0)
        .copied()
        .unwrap_or((0.0, 0.0));
    row(
        "rate loop -3 dB bandwidth",
        "about 38 Hz (Fig. 7); 28 Hz measured (Fig. 8)",
        opt(rl.bandwidth_hz, 1, "Hz"),
        format!(
            "set by the electro-mechanical pole pair at {:.1} Hz, zeta {:.2}",
            em.0, em.1
        ),
    );
    row(
        "rate loop phase at -3 dB",
        "-62 deg (Fig. 7); 57 deg measured",
        opt(rl.phase_at_bandwidth_deg, 1, "deg"),
        "past a zeta 0.2 resonance the phase is beyond -90 deg; -62 deg does not follow".into(),
    );
    row(
        "rate loop resonance (1-100 Hz)",
        "slight, about 11.5 Hz",
        format!(
            "{} ({} rel. DC)",
            opt(rl.resonance_hz, 2, "Hz"),
            opt(rl.resonance_rel_dc_db, 2, "dB")
        ),
        "eq. 24 with Tables 2-3 has no 11.5 Hz mode: poles at 26, 208, 660 Hz".into(),
    );
    for v in &r.rate_loop_variants {
        row(
            &format!("rate loop, {}", v.name),
            if v.name.contains("inertia") {
                "resonance removed (Fig. 7 solid)"
            } else {
                "-"
            },
            format!(
                "bw {}, peak {} at {}",
                opt(v.figures.bandwidth_hz, 1, "Hz"),
                opt(v.figures.resonance_rel_dc_db, 2, "dB"),
                opt(v.figures.resonance_hz, 1, "Hz")
            ),
            "sensitivity study of Sec. V.B".into(),
        );
    }
    let pl = &r.position_loop;
    let kp = params.loops.position_gain_per_s;
    row(
        "position loop DC gain",
        "1 (0 dB)",
        format!("{:.4} dB", pl.dc_gain_db),
        "type-1 loop: the jack integrates speed".into(),
    );
    row(
        "position loop -3 dB bandwidth",
        "about 0.5 Hz",
        opt(pl.bandwidth_hz, 3, "Hz"),
        format!(
            "Kp*g = {:.2} 1/s -> {:.2} Hz; 0.5 Hz needs Kp = {}",
            kp * g,
            kp * g / (2.0 * PI),
            r.fitted
                .as_ref()
                .map(|f| format!("{:.2} 1/s", f.position_gain_per_s))
                .unwrap_or("?".into())
        ),
    );
    row(
        "position loop gain margin",
        "not given",
        opt(pl.gain_margin_db, 1, "dB"),
        format!(
            "at {}; {} phase crossings, aliased modes at {} Hz",
            opt(pl.phase_crossover_hz, 2, "Hz"),
            pl.crossings.phase_crossovers.len(),
            pl.aliased_modes_hz
                .iter()
                .map(|f| format!("{f:.2}"))
                .collect::<Vec<_>>()
                .join(", ")
        ),
    );
    row(
        "position loop phase margin",
        "not given",
        opt(pl.phase_margin_deg, 1, "deg"),
        format!(
            "at {}; {} gain crossing(s) in 0-25 Hz",
            opt(pl.gain_crossover_hz, 3, "Hz"),
            pl.crossings.gain_crossovers.len()
        ),
    );
    row(
        "position loop resonance",
        "slight, about 11.5 Hz",
        format!(
            "{} ({} rel. DC)",
            opt(pl.resonance_hz, 2, "Hz"),
            opt(pl.resonance_rel_dc_db, 1, "dB")
        ),
        format!(
            "no 11.5 Hz mode; this bump is the 208 Hz torsional mode aliased to {:.2} Hz by the 50 Hz sampler",
            pl.aliased_modes_hz.first().copied().unwrap_or(f64::NAN)
        ),
    );
    for s in &pl.steps {
        let label = format!(
            "step {} m{}",
            s.size_m,
            if s.limited { ", limited" } else { "" }
        );
        let article = if !s.limited && (s.size_m - 0.0001).abs() < 1e-12 {
            "settling about 2 s (Fig. 11)"
        } else if s.limited {
            "settling slightly under 2 s (measured)"
        } else {
            "settling slightly under 2 s (measured, Sec. V.C)"
        };
        let vmax = params.positioner.linear_speed_m_per_s;
        let note = if s.limited && s.size_m / vmax > 1.0 {
            format!(
                "{} m at {vmax} m/s alone takes {:.2} s",
                s.size_m,
                s.size_m / vmax
            )
        } else if s.limited && kp * s.size_m > vmax {
            format!(
                "speed limit binds while Kp*e > {vmax} m/s, i.e. e > {:.3} mm",
                1000.0 * vmax / kp
            )
        } else if s.peak_motor_speed_rpm > params.motor.max_operating_speed_rpm {
            format!(
                "linear model, no limits: {:.0} r/min and {:.0} V exceed the motor's {} r/min",
                s.peak_motor_speed_rpm, s.peak_armature_v, params.motor.max_operating_speed_rpm
            )
        } else {
            let t = params.loops.position_sample_s;
            let s = -(1.0 - kp * g * t).ln() / t;
            format!(
                "sampled first order: pole ln(1-Kp*g*T)/T = -{s:.2}/s, 4/{s:.2} = {:.2} s",
                4.0 / s
            )
        };
        row(
            &label,
            article,
            format!(
                "settle {}, OS {:.2} %, rise {}, peak {:.0} r/min",
                opt(s.settling_s, 3, "s"),
                s.overshoot_pct,
                opt(s.rise_time_s, 3, "s"),
                s.peak_motor_speed_rpm
            ),
            note,
        );
    }
    let peak_254 = pl
        .steps
        .iter()
        .find(|s| (s.size_m - 0.000254).abs() < 1e-12 && !s.limited)
        .map(|s| s.peak_motor_speed_rpm);
    let tach_rpm = 1.3 / params.amplifier.resolver_volts_v * params.amplifier.resolver_speed_rpm;
    row(
        "peak motor speed, 0.000254 m step",
        "tach 1.3 V (Fig. 9b) = 585 r/min at 8 V/3600 r/min",
        opt(peak_254, 0, "r/min"),
        format!(
            "Kp*r*Ng*Nj*g = {:.0} r/min at the first sample; {tach_rpm:.0} r/min does not follow",
            crate::params::rad_per_s_to_rpm(kp * 0.000254 * params.motor_rad_per_m() * g)
        ),
    );
    if let Some(f) = &r.fitted {
        let s = f
            .figures
            .steps
            .iter()
            .find(|s| (s.size_m - 0.0001).abs() < 1e-12 && !s.limited);
        row(
            &format!("fitted set '{}' (not the default)", f.name),
            "bandwidth 0.5 Hz, settling 2 s",
            format!(
                "Kp {:.3} 1/s: bw {}, 0.0001 m settles in {}",
                f.position_gain_per_s,
                opt(f.figures.bandwidth_hz, 3, "Hz"),
                opt(s.and_then(|s| s.settling_s), 2, "s")
            ),
            "one Kp cannot give both 0.5 Hz and 2 s for a first-order loop (2 s needs 0.32 Hz)"
                .into(),
        );
    }
    rows
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::Axis;

    #[test]
    fn rate_loop_figures_of_the_article_model() {
        let p = Params::article();
        let f = rate_loop_figures(&rate_loop(&p, Axis::Z, RateLoopOptions::default()));
        assert!((f.dc_gain_db + 0.91).abs() < 0.01, "{f:?}");
        let res = f.resonance_hz.unwrap();
        assert!((20.0..30.0).contains(&res), "{f:?}");
        assert!(f.resonance_rel_dc_db.unwrap() > 3.0, "{f:?}");
        let bw = f.bandwidth_hz.unwrap();
        assert!(bw > res, "{f:?}");
        assert!(f.phase_at_bandwidth_deg.unwrap() < -90.0, "{f:?}");
    }

    /// The discrete position loop: a sampled integrator with gain K = Kp·g has its phase
    /// crossover at Nyquist with GM = 2/(K·T) and PM ≈ 90° − ωc·T/2 at ωc ≈ K; the aliased
    /// 208 Hz torsional mode shows at 8.04 Hz and adds no crossing.
    #[test]
    fn position_loop_figures_of_the_article_model() {
        let p = Params::article();
        let pl = PositionLoop::article(&p);
        let f = position_loop_figures(&p, &pl);
        let k = 10.0 * dc_gain_rad_per_s_per_v(&p);
        assert!(f.dc_gain_db.abs() < 1e-6, "{}", f.dc_gain_db);
        let gm = f.gain_margin_db.unwrap();
        // The rate loop's roll-off lowers |L| at Nyquist below the pure integrator's K·T/2,
        // so the sampled-integrator margin 2/(K·T) = 20.9 dB is a lower bound.
        let ideal = 20.0 * (2.0 / (k * 0.02)).log10();
        assert!(gm > ideal && gm < ideal + 6.0, "{gm} vs {ideal}");
        assert!((f.phase_crossover_hz.unwrap() - 25.0).abs() < 1e-9);
        let wc = 2.0 * PI * f.gain_crossover_hz.unwrap();
        assert!((wc - k).abs() < 0.05 * k, "{wc} vs {k}");
        let pm = f.phase_margin_deg.unwrap();
        assert!((pm - (90.0 - (wc * 0.01).to_degrees())).abs() < 2.0, "{pm}");
        assert_eq!(f.crossings.gain_crossovers.len(), 1);
        let bw = f.bandwidth_hz.unwrap();
        assert!((1.3..1.9).contains(&bw), "{bw}");
        assert!(
            f.aliased_modes_hz.iter().any(|a| (a - 8.03).abs() < 0.05),
            "{:?}",
            f.aliased_modes_hz
        );
        assert!(f.spectral_radius < 1.0);
        assert_eq!(f.steps.len(), 8);
    }

    #[test]
    fn fitted_gain_hits_the_target_bandwidth() {
        let p = Params::article();
        let kp = fit_position_gain(&p, 0.5).unwrap();
        let mut q = p.clone();
        q.loops.position_gain_per_s = kp;
        let f = position_loop_figures(&q, &PositionLoop::article(&q));
        assert!((f.bandwidth_hz.unwrap() - 0.5).abs() < 1e-3, "{f:?}");
        assert!(kp < 10.0);
    }

    #[test]
    fn comparison_table_has_every_article_quantity() {
        let p = Params::article();
        let (r, series) = paper(&p);
        let rows = comparison(&p, &r);
        for q in [
            "rate loop DC gain",
            "rate loop -3 dB bandwidth",
            "position loop gain margin",
            "step 0.00254 m, limited",
        ] {
            assert!(rows.iter().any(|row| row.quantity.starts_with(q)), "{q}");
        }
        assert_eq!(series.steps.len(), 8);
        assert_eq!(series.rate_bode.len(), 5);
        // La -> 0 removes the electro-mechanical resonance
        let la0 = r
            .rate_loop_variants
            .iter()
            .find(|v| v.name == "La -> 0")
            .unwrap();
        assert!(la0.figures.resonance_hz.is_none(), "{la0:?}");
    }
}
