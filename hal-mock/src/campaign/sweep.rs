//! `sweep`: a virtual frequency analyser on the hardware-in-the-loop, measuring the loops as
//! the article's §V did with an HP 3562A.
//!
//! The SRDC runs as in operation (table downloaded, auto mode, the antenna held at one
//! elevation), and the analyser is wired in where the article's was:
//!
//! - **rate loop**: its output replaces the SRDC's command on one DAC → amplifier line (the
//!   connector removed, the analyser in its place); its input is that drive's resolver
//!   feedback. The plant is stepped in sub-steps (0.1 ms above 5 Hz, 1 ms below) with the
//!   analyser's signal held over each ([`crate::hil::PlantStepper`]); the SRDC keeps scanning
//!   every 20 ms, its enables and brakes still in force, its command on that line unheard;
//!   the swept drive's brake is held released by the cabinet's manual brake release, as for
//!   any commissioning measurement on a held jack (the SRDC would set it: the jack is at rest).
//!   Volts over volts: with the resolver scale equal to the DAC scale (article.toml `\[hil\]`)
//!   this is the article's rate loop ωm/u exactly.
//! - **position loop**: the SRC's position command of the target's axis is the input, at
//!   50 Hz, and the mean of that axis' transducer readings the output: the closed loop of
//!   Fig. 6 and 10, through the firmware's fixed point, deadband and limits.
//!
//! The excitation is a stepped sine (correlation) or a periodic logarithmic chirp (FFT); see
//! [`super::analyser`]. Frequencies are rounded so that a period is a whole number of
//! sub-steps, so blocks of whole periods leave no leakage. The result is an [`Outcome`]: the
//! checks against the model's Bode (`srp paper`'s), the figures (bandwidth, resonance and their
//! difference from the model), the response as a series and a Bode plot that overlays the
//! measurement, the model and the article's stated Fig. 8 (or Fig. 10) figures.

use std::cell::RefCell;
use std::rc::Rc;
use std::time::Instant;

use firmware::protocol::Mode;
use plant_sim::analysis::{position_loop_figures, rate_loop_figures};
use plant_sim::assembly::{Assembly, AssemblyError, AssemblyInputs, ROTATION_A};
use plant_sim::lti::C64;
use plant_sim::position_loop::{PositionLoop, PositionLoopOptions};
use plant_sim::rate_loop::{input, output, rate_loop, RateLoopOptions};
use plant_sim::Axis;

use super::analyser::{
    correlate, fall_through, fft_estimate, peak, phase_near_deg, Block, Estimate, Excitation,
    Sampling,
};
use crate::hil::{table_from_plant, Hil, HilConfig, SCAN_PERIOD_US};
use crate::report::{Check, TimeSeries, DRIVE_NAMES};
use crate::scenario::outcome::{Line, LineStyle, Marker, Panel, PlotSpec};
use crate::scenario::record::Recorder;
use crate::scenario::{Options, Outcome, Progress, ScenarioError};

/// The article's Fig. 8 as its text states it (§V.B): "the gain of the rate loop is about
/// −7 dB with a bandwidth of 28 Hz and phase of about 57 deg" (45° elevation).
pub const FIG8_GAIN_DB: f64 = -7.0;
/// Fig. 8's bandwidth \[Hz\].
pub const FIG8_BANDWIDTH_HZ: f64 = 28.0;
/// Fig. 8's phase \[deg\] as printed (no sign given).
pub const FIG8_PHASE_DEG: f64 = 57.0;
/// Fig. 10's stated position-loop bandwidth \[Hz\] (§V.C: "approximately 0.5 Hz").
pub const FIG10_BANDWIDTH_HZ: f64 = 0.5;

/// Scan period \[s\].
const SCAN_S: f64 = SCAN_PERIOD_US as f64 * 1e-6;

/// Which loop is measured.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LoopKind {
    /// DAC line → resolver (Fig. 8).
    Rate,
    /// SRC position command → transducers (Fig. 10).
    Position,
}

impl LoopKind {
    /// Its name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            LoopKind::Rate => "rate",
            LoopKind::Position => "position",
        }
    }
}

/// What the analyser is connected to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Target {
    /// One jack, by channel (0..6: x, y1, y2, z1, z2, z3).
    Jack(usize),
    /// The rotation axis (its drive A).
    Rotation,
}

impl Target {
    /// Every target's name, as [`Target::parse`] reads it.
    pub const NAMES: [&'static str; 7] = ["x", "y1", "y2", "z1", "z2", "z3", "rotation"];

    /// The target called `name` (a jack's name or `rotation`).
    pub fn parse(name: &str) -> Option<Target> {
        match name {
            "rotation" => Some(Target::Rotation),
            _ => DRIVE_NAMES[..6]
                .iter()
                .position(|n| *n == name)
                .map(Target::Jack),
        }
    }

    /// Its name.
    pub fn name(self) -> &'static str {
        match self {
            Target::Jack(j) => DRIVE_NAMES.get(j).copied().unwrap_or("?"),
            Target::Rotation => "rotation",
        }
    }

    /// The DAC line (drive) it is measured on.
    pub fn drive(self) -> usize {
        match self {
            Target::Jack(j) => j,
            Target::Rotation => ROTATION_A,
        }
    }

    /// The jack's axis (`None` for the rotation).
    pub fn axis(self) -> Option<Axis> {
        match self {
            Target::Jack(0) => Some(Axis::X),
            Target::Jack(1 | 2) => Some(Axis::Y),
            Target::Jack(_) => Some(Axis::Z),
            Target::Rotation => None,
        }
    }
}

/// How the response is estimated.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// Stepped sine, one frequency at a time, by correlation.
    Correlation,
    /// Periodic logarithmic chirp, by FFT.
    Fft,
}

impl Method {
    /// Its name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Method::Correlation => "correlation",
            Method::Fft => "fft",
        }
    }
}

/// How the analyser's signal meets the DAC line of the rate loop.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Injection {
    /// The article's way: the DAC connector removed, the analyser's output in its place. The
    /// SRDC's command no longer reaches the drive, so its following-error and stuck-reading
    /// detectors would trip within a second (they do: `FOLLOWING_ERR` at 2 s); for the
    /// measurement their windows are opened to the longest the settings allow (65,535 scans,
    /// 21.8 min), as a commissioning set-up must.
    Replace,
    /// Summed into the SRDC's command (the position loop stays closed, no setting changed);
    /// the analyser's input channel is the amplifier's input, command and signal together.
    Add,
}

impl Injection {
    /// Its name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Injection::Replace => "replace",
            Injection::Add => "add",
        }
    }
}

/// One measurement's set-up.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepConfig {
    /// The loop.
    pub loop_kind: LoopKind,
    /// The drive or axis.
    pub target: Target,
    /// Estimator and excitation.
    pub method: Method,
    /// How the rate loop's signal meets the DAC line.
    pub injection: Injection,
    /// Excitation peak-to-peak: volts on the DAC line (rate) or metres of command (position).
    pub amplitude_pp: f64,
    /// Lowest frequency \[Hz\].
    pub f_min_hz: f64,
    /// Highest frequency \[Hz\].
    pub f_max_hz: f64,
    /// Stepped-sine frequencies per decade.
    pub points_per_decade: u32,
    /// Antenna elevation held during the measurement \[deg\].
    pub elevation_deg: f64,
    /// Averages: blocks per frequency (stepped sine) or chirp periods (FFT), at least 2.
    pub averages: u32,
    /// Chirp period \[s\].
    pub chirp_period_s: f64,
    /// The band where the measurement is compared with the model \[Hz\].
    pub band_hz: (f64, f64),
    /// Points below this coherence are not compared.
    pub min_coherence: f64,
    /// Largest gain difference from the model accepted \[dB\].
    pub tolerance_db: f64,
    /// Largest phase difference from the model accepted \[deg\].
    pub tolerance_deg: f64,
}

impl SweepConfig {
    /// The article's rate-loop measurement: 0.5 V peak to peak on z1's line, 0.1-100 Hz, 10
    /// points per decade, 45° elevation, compared over 1-50 Hz within 0.5 dB and 3°.
    pub fn article_rate(elevation_deg: f64) -> Self {
        Self {
            loop_kind: LoopKind::Rate,
            target: Target::Jack(3),
            method: Method::Correlation,
            injection: Injection::Replace,
            amplitude_pp: 0.5,
            f_min_hz: 0.1,
            f_max_hz: 100.0,
            points_per_decade: 10,
            elevation_deg,
            averages: 4,
            chirp_period_s: 40.0,
            band_hz: (1.0, 50.0),
            min_coherence: 0.95,
            tolerance_db: 0.5,
            tolerance_deg: 3.0,
        }
    }

    /// The position loop of the same jack's axis: 0.2 mm peak to peak of command (the
    /// linear range: 25× the deadband's 8 µm start, and at 2 Hz still below Table 1's
    /// 1.27 mm/s), 0.1-10 Hz, compared over 0.1-2 Hz.
    pub fn article_position(elevation_deg: f64) -> Self {
        Self {
            loop_kind: LoopKind::Position,
            amplitude_pp: 2e-4,
            f_max_hz: 10.0,
            band_hz: (0.1, 2.0),
            ..Self::article_rate(elevation_deg)
        }
    }

    /// The run's name: `rate-z1-el45`.
    pub fn name(&self) -> String {
        format!(
            "{}-{}-el{}",
            self.loop_kind.name(),
            self.target.name(),
            super::short_number(self.elevation_deg)
        )
    }

    /// Refuse a set-up that cannot be measured (naming the option), before anything runs.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        let bad = |k: &'static str, why: String| Err(ScenarioError::BadOption(k, why));
        if self.loop_kind == LoopKind::Position && self.target == Target::Rotation {
            return bad(
                "target",
                "the rotation axis follows a trapezoid profile to a feed, not a linear \
                 position loop; measure its rate loop (--loop rate)"
                    .into(),
            );
        }
        let nyquist = match self.loop_kind {
            LoopKind::Rate => 500.0,
            LoopKind::Position => 0.5 / SCAN_S,
        };
        if !(self.f_min_hz > 0.0 && self.f_min_hz < self.f_max_hz && self.f_max_hz < nyquist) {
            return bad(
                "f-max",
                format!(
                    "need 0 < f-min {} < f-max {} < {nyquist} Hz (the {} loop's sampling)",
                    self.f_min_hz,
                    self.f_max_hz,
                    self.loop_kind.name()
                ),
            );
        }
        if self.averages < 2 {
            return bad("averages", "a coherence needs at least 2 averages".into());
        }
        if self.method == Method::Fft && self.chirp_period_s * self.f_min_hz < 2.0 {
            return bad(
                "chirp-period",
                format!(
                    "{} s holds fewer than 2 periods of f-min {} Hz; make it at least {} s",
                    self.chirp_period_s,
                    self.f_min_hz,
                    2.0 / self.f_min_hz
                ),
            );
        }
        Ok(())
    }
}

/// One measured point, with the model beside it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Point {
    /// The estimate.
    pub estimate: Estimate,
    /// Gain \[dB\].
    pub gain_db: f64,
    /// Phase \[deg\] (on the model's branch when there is a model).
    pub phase_deg: f64,
    /// The model's gain there \[dB\] (`NAN`: no model).
    pub model_gain_db: f64,
    /// The model's phase there \[deg\].
    pub model_phase_deg: f64,
}

/// The analyser on a DAC line: what it holds there and what it has recorded.
struct LineAnalyser {
    channel: usize,
    injection: Injection,
    resolver_v_per_rad_per_s: f64,
    excitation: Option<Excitation>,
    h_s: f64,
    /// Sub-steps since the excitation started.
    k: u64,
    rec: Recording,
}

/// Blocks being filled: `skip` samples dropped first (settling), then blocks of `len`.
#[derive(Default)]
struct Recording {
    skip: usize,
    len: usize,
    wanted: usize,
    blocks: Vec<Block>,
    current: Block,
}

impl Recording {
    fn start(skip: usize, len: usize, wanted: usize) -> Self {
        Self {
            skip,
            len,
            wanted,
            blocks: Vec::with_capacity(wanted),
            current: Block::default(),
        }
    }

    fn done(&self) -> bool {
        self.blocks.len() >= self.wanted
    }

    fn push(&mut self, t_s: f64, x: f64, y: f64) {
        if self.done() || self.len == 0 {
            return;
        }
        if self.skip > 0 {
            self.skip -= 1;
            return;
        }
        if self.current.x.is_empty() {
            self.current.t0_s = t_s;
            self.current.x.reserve(self.len);
            self.current.y.reserve(self.len);
        }
        self.current.x.push(x);
        self.current.y.push(y);
        if self.current.x.len() == self.len {
            self.blocks.push(std::mem::take(&mut self.current));
        }
    }
}

impl LineAnalyser {
    /// Advance the plant by `dt_s` in sub-steps of `h_s`, the analyser's signal on its line.
    fn step(&mut self, plant: &mut Assembly, dt_s: f64) -> Result<(), AssemblyError> {
        let base = *plant.inputs();
        let n = (dt_s / self.h_s + 1e-9).floor() as u64;
        for _ in 0..n {
            let t = self.k as f64 * self.h_s;
            let signal = self.excitation.map_or(0.0, |e| e.held(t, self.h_s));
            let mut inputs = base;
            // the manual brake release of the swept drive (module docs)
            if let Some(bit) = 1u8.checked_shl(self.channel as u32) {
                inputs.brakes_released |= bit;
            }
            let mut v = signal;
            if let Some(c) = inputs.command_v.get_mut(self.channel) {
                if self.injection == Injection::Add {
                    v += *c;
                }
                *c = v;
            }
            plant.set_inputs(inputs)?;
            plant.step(self.h_s)?;
            let w = plant.motor_speeds_rad_per_s();
            let y = w.get(self.channel).copied().unwrap_or(0.0) * self.resolver_v_per_rad_per_s;
            self.rec.push(t, v, y);
            self.k += 1;
        }
        let rest = dt_s - n as f64 * self.h_s;
        if rest > 1e-9 {
            // A scan longer than the period (an overrun) ends in one short step.
            plant.step(rest)?;
        }
        plant.set_inputs(base)
    }
}

/// The frequencies of a stepped sine: `points_per_decade` log-spaced targets from `f_min` to
/// `f_max`, each moved to `1/(M·h)` for a whole number `M` of sub-steps `h` per period.
pub fn stepped_frequencies(cfg: &SweepConfig) -> Vec<(f64, f64)> {
    let decades = (cfg.f_max_hz / cfg.f_min_hz).log10();
    let n = (decades * f64::from(cfg.points_per_decade))
        .round()
        .max(1.0) as usize;
    let mut out: Vec<(f64, f64)> = Vec::new();
    for i in 0..=n {
        let f = cfg.f_min_hz * (cfg.f_max_hz / cfg.f_min_hz).powf(i as f64 / n as f64);
        let h = sub_step_s(cfg.loop_kind, f);
        let m = (1.0 / (f * h)).round().max(2.0);
        let fa = 1.0 / (m * h);
        if out.last().is_none_or(|(p, _)| (fa - p).abs() > 1e-9 * fa) {
            out.push((fa, h));
        }
    }
    out
}

/// The analyser's sub-step at `f_hz`: 1 ms up to 5 Hz and 0.1 ms above for the rate loop
/// (at least 100 per period up to 100 Hz; both divide the 20 ms scan), the scan itself for
/// the position loop.
fn sub_step_s(kind: LoopKind, f_hz: f64) -> f64 {
    match kind {
        LoopKind::Position => SCAN_S,
        LoopKind::Rate if f_hz <= 5.0 => 1e-3,
        LoopKind::Rate => 1e-4,
    }
}

/// The model's response for the set-up (`None` for the rotation: plant-sim has no linear
/// model of it), in the analyser's units (V/V at the resolver, m/m for the position loop).
fn model_response(opts: &Options, cfg: &SweepConfig) -> Option<Box<dyn Fn(f64) -> C64>> {
    let axis = cfg.target.axis()?;
    let p = &opts.article;
    match cfg.loop_kind {
        LoopKind::Rate => {
            let sys = rate_loop(p, axis, RateLoopOptions::default());
            // Resolver volts per DAC volt = Kr · (rad/s of input per DAC volt) · ωm/u.
            let k = p.resolver_v_per_rad_per_s() * p.hil.dac_rad_per_s_per_v;
            Some(Box::new(move |f| {
                sys.freq_response(
                    output::OMEGA_M,
                    input::COMMAND_V,
                    2.0 * std::f64::consts::PI * f,
                ) * k
            }))
        }
        LoopKind::Position => {
            let pl = PositionLoop::new(p, axis, PositionLoopOptions::default());
            let plant = pl.plant_discrete();
            Some(Box::new(move |f| pl.closed_loop_response(&plant, f)))
        }
    }
}

/// The model's bandwidth and resonance for the set-up \[Hz\].
fn model_figures(opts: &Options, cfg: &SweepConfig) -> (Option<f64>, Option<f64>) {
    let Some(axis) = cfg.target.axis() else {
        return (None, None);
    };
    match cfg.loop_kind {
        LoopKind::Rate => {
            let f = rate_loop_figures(&rate_loop(&opts.article, axis, RateLoopOptions::default()));
            (f.bandwidth_hz, f.resonance_hz)
        }
        LoopKind::Position => {
            let pl = PositionLoop::new(&opts.article, axis, PositionLoopOptions::default());
            let f = position_loop_figures(&opts.article, &pl);
            (f.bandwidth_hz, f.resonance_hz)
        }
    }
}

/// The HIL set up for a measurement: auto mode at the elevation, settled.
fn prepared_hil(opts: &Options, elevation_deg: f64) -> Result<(Hil, Option<f64>), ScenarioError> {
    let mut plant = opts.plant()?;
    plant
        .set_inputs(AssemblyInputs {
            elevation_deg,
            ..Default::default()
        })
        .map_err(ScenarioError::Plant)?;
    plant.place_at_best_focus();
    plant.place_rotation_deg(opts.settings.rotation.feeds_deg[0].to_f64());
    let table = table_from_plant(&plant, &opts.settings);
    let config = HilConfig {
        src_link: opts.src_link,
        asc_link: opts.asc_link,
        seed: opts.seed,
        ..HilConfig::tracking(opts.settings, Some(table), 1)
    };
    let mut hil = Hil::new(plant, config, Box::new(move |_| elevation_deg))?;
    let mut auto_at = None;
    while hil.time_s() < 30.0 {
        hil.step()?;
        if hil.controller.mode() == Mode::Auto {
            auto_at = Some(hil.time_s());
            break;
        }
    }
    // Two seconds in auto: every jack at its target before the analyser is connected.
    let until = hil.time_s() + 2.0;
    hil.run_until(until, |_| {})?;
    Ok((hil, auto_at))
}

/// Measure one loop at one elevation.
pub fn sweep(
    opts: &Options,
    cfg: &SweepConfig,
    progress: Progress<'_>,
) -> Result<Outcome, ScenarioError> {
    cfg.validate()?;
    let wall = Instant::now();
    let mut opts = opts.clone();
    let replaced = cfg.loop_kind == LoopKind::Rate && cfg.injection == Injection::Replace;
    if replaced {
        let t = &mut opts.settings.tolerances;
        t.following_window_scans = u16::MAX;
        t.stuck_scans = u16::MAX;
    }
    let opts = &opts;
    let (mut hil, auto_at) = prepared_hil(opts, cfg.elevation_deg)?;
    let t_start = hil.time_s();
    let mut rec = Recorder::new(50);
    let estimates = match cfg.loop_kind {
        LoopKind::Rate => rate_sweep(&mut hil, opts, cfg, &mut rec, progress)?,
        LoopKind::Position => position_sweep(&mut hil, cfg, &mut rec, progress)?,
    };
    let model = model_response(opts, cfg);
    let points = with_model(&estimates, model.as_deref());
    let (model_bw, model_res) = model_figures(opts, cfg);
    let sim_s = hil.time_s() - t_start;
    Ok(outcome(
        cfg,
        &points,
        model_bw,
        model_res,
        auto_at,
        &rec,
        (hil.time_s(), sim_s, wall.elapsed().as_secs_f64()),
    ))
}

fn rate_sweep(
    hil: &mut Hil,
    opts: &Options,
    cfg: &SweepConfig,
    rec: &mut Recorder,
    progress: Progress<'_>,
) -> Result<Vec<Estimate>, ScenarioError> {
    let half = 0.5 * cfg.amplitude_pp;
    let line = Rc::new(RefCell::new(LineAnalyser {
        channel: cfg.target.drive(),
        injection: cfg.injection,
        resolver_v_per_rad_per_s: opts.article.resolver_v_per_rad_per_s(),
        excitation: None,
        h_s: 1e-3,
        k: 0,
        rec: Recording::default(),
    }));
    let stepper = Rc::clone(&line);
    hil.set_plant_stepper(Box::new(move |plant, dt| {
        stepper.borrow_mut().step(plant, dt)
    }));
    let blocks = cfg.averages as usize;
    let mut out = Vec::new();
    match cfg.method {
        Method::Correlation => {
            let freqs = stepped_frequencies(cfg);
            for (i, &(f, h)) in freqs.iter().enumerate() {
                let per = (1.0 / (f * h)).round() as usize;
                let len = per * (0.2 * f).ceil().max(1.0) as usize;
                let skip = per * (0.3 * f).ceil().max(2.0) as usize;
                {
                    let mut l = line.borrow_mut();
                    l.excitation = Some(Excitation::Sine {
                        f_hz: f,
                        amplitude: half,
                    });
                    l.h_s = h;
                    l.k = 0;
                    l.rec = Recording::start(skip, len, blocks);
                }
                while !line.borrow().rec.done() {
                    hil.step()?;
                    rec.record(hil, true);
                }
                let l = line.borrow();
                out.push(correlate(&l.rec.blocks, f, h, Sampling::Held));
                progress((i + 1) as f64 / freqs.len() as f64);
            }
        }
        Method::Fft => {
            let h = 5e-4;
            let n = (cfg.chirp_period_s / h).round() as usize;
            {
                let mut l = line.borrow_mut();
                l.excitation = Some(Excitation::Chirp {
                    f0_hz: cfg.f_min_hz,
                    f1_hz: cfg.f_max_hz,
                    period_s: n as f64 * h,
                    amplitude: half,
                });
                l.h_s = h;
                l.k = 0;
                l.rec = Recording::start(n, n, blocks);
            }
            let total = (blocks + 1) as f64 * n as f64 * h;
            let t0 = hil.time_s();
            while !line.borrow().rec.done() {
                hil.step()?;
                rec.record(hil, true);
                progress(((hil.time_s() - t0) / total).min(1.0));
            }
            let l = line.borrow();
            out = fft_estimate(
                &l.rec.blocks,
                h,
                (cfg.f_min_hz, cfg.f_max_hz),
                Sampling::Held,
            );
        }
    }
    line.borrow_mut().excitation = None;
    Ok(out)
}

fn position_sweep(
    hil: &mut Hil,
    cfg: &SweepConfig,
    rec: &mut Recorder,
    progress: Progress<'_>,
) -> Result<Vec<Estimate>, ScenarioError> {
    let axis = cfg.target.axis().unwrap_or(Axis::Z);
    let jacks: &[usize] = match axis {
        Axis::X => &[0],
        Axis::Y => &[1, 2],
        Axis::Z => &[3, 4, 5],
    };
    let base = hil.src.command();
    let half = 0.5 * cfg.amplitude_pp;
    let blocks = cfg.averages as usize;
    let mut run = |hil: &mut Hil, exc: Excitation, skip: usize, len: usize| {
        let mut r = Recording::start(skip, len, blocks);
        let mut k = 0u64;
        while !r.done() {
            let t = k as f64 * SCAN_S;
            let x = exc.held(t, SCAN_S);
            let nm = (x * 1e9).round() as i32;
            let mut c = base;
            match axis {
                Axis::X => c.x_nm = base.x_nm.saturating_add(nm),
                Axis::Y => c.y_nm = base.y_nm.saturating_add(nm),
                Axis::Z => c.z_nm = base.z_nm.saturating_add(nm),
            }
            hil.src.set_command(c);
            hil.step()?;
            rec.record(hil, true);
            let h = hil.harness.borrow();
            let sum: f64 = jacks
                .iter()
                .map(|&j| match h.adc_inputs.get(j) {
                    Some(crate::harness::AnalogInput::Value(v)) => *v,
                    _ => f64::NAN,
                })
                .sum();
            r.push(t, f64::from(nm) * 1e-9, sum / jacks.len() as f64);
            k += 1;
        }
        Ok::<_, ScenarioError>(r.blocks)
    };
    let mut out = Vec::new();
    match cfg.method {
        Method::Correlation => {
            let freqs = stepped_frequencies(cfg);
            for (i, &(f, h)) in freqs.iter().enumerate() {
                let per = (1.0 / (f * h)).round() as usize;
                let len = per * (0.4 * f).ceil().max(1.0) as usize;
                let skip = per * (1.0 * f).ceil().max(2.0) as usize;
                let exc = Excitation::Sine {
                    f_hz: f,
                    amplitude: half,
                };
                let b = run(hil, exc, skip, len)?;
                out.push(correlate(&b, f, h, Sampling::Discrete));
                progress((i + 1) as f64 / freqs.len() as f64);
            }
        }
        Method::Fft => {
            let n = (cfg.chirp_period_s / SCAN_S).round() as usize;
            let exc = Excitation::Chirp {
                f0_hz: cfg.f_min_hz,
                f1_hz: cfg.f_max_hz,
                period_s: n as f64 * SCAN_S,
                amplitude: half,
            };
            let b = run(hil, exc, n, n)?;
            out = fft_estimate(&b, SCAN_S, (cfg.f_min_hz, cfg.f_max_hz), Sampling::Discrete);
            progress(1.0);
        }
    }
    hil.src.set_command(base);
    Ok(out)
}

/// The estimates with the model beside them, phases on the model's branch (or unwrapped
/// along the measurement when there is no model).
pub fn with_model(estimates: &[Estimate], model: Option<&dyn Fn(f64) -> C64>) -> Vec<Point> {
    let mut prev_model = 0.0;
    let mut prev = 0.0;
    estimates
        .iter()
        .map(|e| {
            let (mg, mp) = match model {
                Some(m) => {
                    let h = m(e.f_hz);
                    let p = phase_near_deg(h, prev_model);
                    prev_model = p;
                    (20.0 * h.norm().log10(), p)
                }
                None => (f64::NAN, f64::NAN),
            };
            let phase = phase_near_deg(e.h, if mp.is_finite() { mp } else { prev });
            prev = phase;
            Point {
                estimate: *e,
                gain_db: e.gain_db(),
                phase_deg: phase,
                model_gain_db: mg,
                model_phase_deg: mp,
            }
        })
        .collect()
}

/// The response's figures over the comparison band (`None` where nothing is compared).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Comparison {
    /// Points in the band with enough coherence.
    pub compared: usize,
    /// Points in the band.
    pub in_band: usize,
    /// Largest |measured − model| gain \[dB\].
    pub max_gain_diff_db: Option<f64>,
    /// Largest |measured − model| phase \[deg\].
    pub max_phase_diff_deg: Option<f64>,
    /// Smallest coherence in the band.
    pub min_coherence: Option<f64>,
}

/// Compare `points` with their model over `band` where the coherence is at least `min_coh`.
pub fn compare(points: &[Point], band: (f64, f64), min_coh: f64) -> Comparison {
    let in_band: Vec<&Point> = points
        .iter()
        .filter(|p| p.estimate.f_hz >= band.0 * (1.0 - 1e-9) && p.estimate.f_hz <= band.1)
        .collect();
    let good: Vec<&&Point> = in_band
        .iter()
        .filter(|p| p.estimate.coherence >= min_coh && p.model_gain_db.is_finite())
        .collect();
    let max = |f: &dyn Fn(&Point) -> f64| good.iter().map(|p| f(p).abs()).reduce(f64::max);
    Comparison {
        compared: good.len(),
        in_band: in_band.len(),
        max_gain_diff_db: max(&|p| p.gain_db - p.model_gain_db),
        max_phase_diff_deg: max(&|p| p.phase_deg - p.model_phase_deg),
        min_coherence: in_band
            .iter()
            .map(|p| p.estimate.coherence)
            .reduce(f64::min),
    }
}

fn outcome(
    cfg: &SweepConfig,
    points: &[Point],
    model_bw: Option<f64>,
    model_res: Option<f64>,
    auto_at: Option<f64>,
    rec: &Recorder,
    (t_end, sim_s, wall_s): (f64, f64, f64),
) -> Outcome {
    let cmp = compare(points, cfg.band_hz, cfg.min_coherence);
    let coherent: Vec<(f64, f64)> = points
        .iter()
        .filter(|p| p.estimate.coherence >= cfg.min_coherence)
        .map(|p| (p.estimate.f_hz, p.gain_db))
        .collect();
    let bw = fall_through(&coherent, -3.0);
    let low_gain = coherent.first().map(|p| p.1);
    let bw_rel = low_gain.and_then(|g| fall_through(&coherent, g - 3.0));
    let (res_lo, res_hi) = match cfg.loop_kind {
        LoopKind::Rate => (1.0, 100.0),
        LoopKind::Position => (1.0, 25.0),
    };
    let res = peak(&coherent, res_lo, res_hi);
    // The model's peak found the same way on the same frequencies: a peak interpolated from
    // 10 points a decade is about 1 Hz low near 25 Hz, and the difference should be the
    // plant's, not the grid's.
    let model_on_grid: Vec<(f64, f64)> = points
        .iter()
        .filter(|p| p.estimate.coherence >= cfg.min_coherence && p.model_gain_db.is_finite())
        .map(|p| (p.estimate.f_hz, p.model_gain_db))
        .collect();
    let model_res_grid = peak(&model_on_grid, res_lo, res_hi).map(|r| r.0);
    let diff = |a: Option<f64>, b: Option<f64>| a.zip(b).map(|(a, b)| a - b);
    let band = format!(
        "{}-{} Hz",
        super::short_number(cfg.band_hz.0),
        super::short_number(cfg.band_hz.1)
    );
    let trips = rec
        .interlocks
        .iter()
        .filter(|e| e.event == "latched")
        .count();
    let first = rec
        .interlocks
        .first()
        .map(|e| format!("first: {} {} at {:.2} s", e.name, e.event, e.t_s))
        .unwrap_or_default();
    let worst_gain = |f: &dyn Fn(&Point) -> f64| {
        points
            .iter()
            .filter(|p| {
                p.estimate.coherence >= cfg.min_coherence
                    && p.estimate.f_hz >= cfg.band_hz.0 * (1.0 - 1e-9)
                    && p.estimate.f_hz <= cfg.band_hz.1
                    && p.model_gain_db.is_finite()
            })
            .max_by(|a, b| f(a).abs().total_cmp(&f(b).abs()))
            .map(|p| format!("largest at {} Hz", super::short_number(p.estimate.f_hz)))
            .unwrap_or_else(|| "no coherent point with a model in the band".into())
    };
    let mut checks = vec![
        Check::holds(
            "auto mode reached before the measurement",
            auto_at.is_some(),
        ),
        Check::at_most(
            "interlock events during the measurement",
            rec.interlocks.len() as f64,
            0.0,
        )
        .why(first),
        Check::at_least(
            format!("coherence over {band}, min"),
            cmp.min_coherence.unwrap_or(0.0),
            cfg.min_coherence,
        )
        .why(format!(
            "{} of {} points in the band at or above {}",
            cmp.compared, cmp.in_band, cfg.min_coherence
        )),
    ];
    if cfg.target.axis().is_some() {
        checks.push(
            Check::at_most(
                format!("gain difference from the model over {band}, max [dB]"),
                cmp.max_gain_diff_db.unwrap_or(f64::INFINITY),
                cfg.tolerance_db,
            )
            .why(worst_gain(&|p| p.gain_db - p.model_gain_db)),
        );
        checks.push(
            Check::at_most(
                format!("phase difference from the model over {band}, max [deg]"),
                cmp.max_phase_diff_deg.unwrap_or(f64::INFINITY),
                cfg.tolerance_deg,
            )
            .why(worst_gain(&|p| p.phase_deg - p.model_phase_deg)),
        );
    }
    let (amp_key, amp) = match cfg.loop_kind {
        LoopKind::Rate => ("amplitude_vpp", cfg.amplitude_pp),
        LoopKind::Position => ("amplitude_pp_m", cfg.amplitude_pp),
    };
    // The article's stated figures, for the reader to hold the measurement against.
    let article = match cfg.loop_kind {
        LoopKind::Rate => format!(
            "Fig. 8 (measured, 45°): {FIG8_GAIN_DB} dB, {FIG8_BANDWIDTH_HZ} Hz, {FIG8_PHASE_DEG}°"
        ),
        LoopKind::Position => format!("Fig. 10 (simulated): 0 dB, {FIG10_BANDWIDTH_HZ} Hz"),
    };
    let mut o = Outcome::new(cfg.name(), checks)
        .timed(t_end, wall_s)
        .figure("loop", cfg.loop_kind.name())
        .figure("target", cfg.target.name())
        .figure("elevation_deg", cfg.elevation_deg)
        .figure("method", cfg.method.name())
        .figure(
            "injection",
            match cfg.loop_kind {
                LoopKind::Rate => cfg.injection.name(),
                LoopKind::Position => "src-command",
            },
        )
        .figure(amp_key, amp)
        .figure("points", points.len() as u64)
        .figure("measured_s", sim_s)
        .figure("low_frequency_gain_db", low_gain)
        .figure("bandwidth_hz", bw)
        .figure("bandwidth_rel_low_hz", bw_rel)
        .figure("model_bandwidth_hz", model_bw)
        .figure("bandwidth_diff_hz", diff(bw, model_bw))
        .figure("resonance_hz", res.map(|r| r.0))
        .figure("resonance_gain_db", res.map(|r| r.1))
        .figure("model_resonance_hz", model_res)
        .figure("model_resonance_on_grid_hz", model_res_grid)
        .figure("resonance_diff_hz", diff(res.map(|r| r.0), model_res_grid))
        .figure("band_hz", vec![cfg.band_hz.0, cfg.band_hz.1])
        .figure("points_compared", cmp.compared as u64)
        .figure("max_gain_diff_db", cmp.max_gain_diff_db)
        .figure("max_phase_diff_deg", cmp.max_phase_diff_deg)
        .figure("min_coherence", cmp.min_coherence)
        .figure("interlock_trips", trips as u64)
        .figure("article", article);
    o.interlocks = rec.interlocks.clone();
    let mut s = TimeSeries::new(&[
        "f_hz",
        "gain_db",
        "phase_deg",
        "coherence",
        "fundamental_fraction",
        "model_gain_db",
        "model_phase_deg",
    ]);
    for p in points {
        s.push(vec![
            p.estimate.f_hz,
            p.gain_db,
            p.phase_deg,
            p.estimate.coherence,
            p.estimate.fundamental_fraction,
            p.model_gain_db,
            p.model_phase_deg,
        ]);
    }
    o.plots = vec![bode_plot(cfg, points, bw, model_bw)];
    o.series.push(("response".into(), s));
    o
}

fn bode_plot(
    cfg: &SweepConfig,
    points: &[Point],
    bw: Option<f64>,
    model_bw: Option<f64>,
) -> PlotSpec {
    let pick = |f: &dyn Fn(&Point) -> f64| -> Vec<(f64, f64)> {
        points.iter().map(|p| (p.estimate.f_hz, f(p))).collect()
    };
    let coherent = |f: &dyn Fn(&Point) -> f64| -> Vec<(f64, f64)> {
        points
            .iter()
            .map(|p| {
                let v = if p.estimate.coherence >= cfg.min_coherence {
                    f(p)
                } else {
                    f64::NAN
                };
                (p.estimate.f_hz, v)
            })
            .collect()
    };
    let what = match cfg.loop_kind {
        LoopKind::Rate => format!(
            "Rate loop of {} at {}° elevation: {} V p-p on its DAC line to its resolver",
            cfg.target.name(),
            super::short_number(cfg.elevation_deg),
            super::short_number(cfg.amplitude_pp)
        ),
        LoopKind::Position => format!(
            "Position loop of the {} axis at {}° elevation: {} mm p-p of SRC command to the transducers",
            cfg.target.axis().map_or("?", Axis::name),
            super::short_number(cfg.elevation_deg),
            super::short_number(cfg.amplitude_pp * 1e3)
        ),
    };
    let has_model = points.iter().any(|p| p.model_gain_db.is_finite());
    let mut mag_lines = vec![Line::new(
        format!("measured ({})", cfg.method.name()),
        coherent(&|p| p.gain_db),
    )];
    let mut phase_lines = vec![Line::new("measured", coherent(&|p| p.phase_deg))];
    if has_model {
        mag_lines.push(
            Line::new("model (srp paper)", pick(&|p| p.model_gain_db)).styled(LineStyle::Dashed),
        );
        phase_lines
            .push(Line::new("model", pick(&|p| p.model_phase_deg)).styled(LineStyle::Dashed));
    }
    let mut mag = Panel::lines("gain [dB]", mag_lines);
    let mut phase = Panel::lines("phase [deg]", phase_lines);
    let mut markers = Vec::new();
    match cfg.loop_kind {
        LoopKind::Rate => {
            mag = mag
                .limit(FIG8_GAIN_DB, "Fig. 8: about −7 dB")
                .limit(-3.0, "−3 dB");
            phase = phase.limit(-FIG8_PHASE_DEG, "Fig. 8: 57° (sign not printed)");
            markers.push(Marker {
                x: FIG8_BANDWIDTH_HZ,
                label: "Fig. 8: 28 Hz".into(),
            });
        }
        LoopKind::Position => {
            mag = mag.limit(-3.0, "−3 dB");
            markers.push(Marker {
                x: FIG10_BANDWIDTH_HZ,
                label: "Fig. 10: 0.5 Hz".into(),
            });
        }
    }
    if let Some(b) = bw {
        markers.push(Marker {
            x: b,
            label: format!("measured {} Hz", super::short_number(b)),
        });
    }
    if let Some(b) = model_bw {
        markers.push(Marker {
            x: b,
            label: format!("model {} Hz", super::short_number(b)),
        });
    }
    let mut coh = Panel::lines(
        "coherence",
        vec![Line::new("γ²", pick(&|p| p.estimate.coherence))],
    )
    .limit(cfg.min_coherence, "");
    coh.weight = 1;
    coh.y_range = Some((0.0, 1.05));
    for p in [&mut mag, &mut phase, &mut coh] {
        p.log_x = true;
    }
    PlotSpec {
        file: "bode".into(),
        title: what,
        x_label: "frequency [Hz]".into(),
        panels: vec![mag, phase, coh],
        markers,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frequencies_are_whole_periods_of_the_sub_step() {
        let cfg = SweepConfig::article_rate(45.0);
        let f = stepped_frequencies(&cfg);
        assert_eq!(f.len(), 31);
        for (fa, h) in &f {
            let m = 1.0 / (fa * h);
            assert!((m - m.round()).abs() < 1e-6, "{fa} {h}");
            assert!(m >= 100.0 - 1e-9, "{fa}: {m} sub-steps per period");
            assert!((0.02 / h - (0.02 / h).round()).abs() < 1e-9);
        }
        assert!((f[0].0 - 0.1).abs() < 1e-9 && (f[30].0 - 100.0).abs() < 1e-9);
        let p = stepped_frequencies(&SweepConfig::article_position(45.0));
        assert!(p.iter().all(|(fa, h)| *h == SCAN_S && *fa <= 20.0));
        assert_eq!(Target::parse("z1"), Some(Target::Jack(3)));
        assert_eq!(
            Target::parse("rotation").map(Target::drive),
            Some(ROTATION_A)
        );
        assert_eq!(Target::parse("w"), None);
        assert_eq!(cfg.name(), "rate-z1-el45");
    }

    /// The rows of the `response` series: (f, gain, phase, coherence, model gain, model phase).
    fn rows(o: &Outcome) -> Vec<[f64; 6]> {
        let s = &o
            .series
            .iter()
            .find(|(n, _)| n == "response")
            .expect("response")
            .1;
        s.rows
            .iter()
            .map(|r| [r[0], r[1], r[2], r[3], r[5], r[6]])
            .collect()
    }

    /// A short rate-loop sweep of z1 at 45° (1-50 Hz, 5 points a decade, to keep the test
    /// short) and its `response` rows.
    fn short_rate_sweep(opts: &Options) -> (SweepConfig, Outcome, Vec<[f64; 6]>) {
        let cfg = SweepConfig {
            f_min_hz: 1.0,
            f_max_hz: 50.0,
            points_per_decade: 5,
            averages: 3,
            ..SweepConfig::article_rate(45.0)
        };
        let o = sweep(opts, &cfg, &mut |_| {}).unwrap();
        let r = rows(&o);
        (cfg, o, r)
    }

    /// Issue 12's acceptance: the ideal plant, measured through the firmware's cabinet with
    /// the analyser on z1's DAC line, is the model's rate-loop Bode within 0.5 dB and 3° over
    /// 1-50 Hz where the coherence exceeds 0.95. The model (§IV, eq. 25) has no Coulomb term,
    /// so Table 2's motor friction, which the ideal plant applies by default, is off here (the
    /// next test measures what it does).
    #[test]
    fn ideal_rate_loop_matches_the_model_within_half_a_db_and_3_deg() {
        let mut opts = Options::default();
        opts.assembly.load.motor_friction = false;
        let (cfg, o, rows) = short_rate_sweep(&opts);
        let coherent: Vec<_> = rows.iter().filter(|r| r[3] > 0.95).collect();
        assert!(
            coherent.len() >= 8,
            "{} coherent of {}",
            coherent.len(),
            rows.len()
        );
        for r in &coherent {
            assert!(
                (r[1] - r[4]).abs() <= 0.5,
                "{} Hz: {} dB vs model {}",
                r[0],
                r[1],
                r[4]
            );
            assert!(
                (r[2] - r[5]).abs() <= 3.0,
                "{} Hz: {}° vs model {}",
                r[0],
                r[2],
                r[5]
            );
        }
        assert!(o.checks.iter().all(|c| c.passed), "{:?}", o.checks);
        // The check is not vacuous: the same measurement against a model 1 dB and 5° off fails.
        let points: Vec<Point> = rows
            .iter()
            .map(|r| Point {
                estimate: Estimate {
                    f_hz: r[0],
                    h: C64::from_polar(10f64.powf(r[1] / 20.0), r[2].to_radians()),
                    coherence: r[3],
                    fundamental_fraction: 1.0,
                },
                gain_db: r[1],
                phase_deg: r[2],
                model_gain_db: r[4] + 1.0,
                model_phase_deg: r[5] - 5.0,
            })
            .collect();
        let c = compare(&points, cfg.band_hz, cfg.min_coherence);
        assert!(c.max_gain_diff_db.unwrap() > 0.5 && c.max_phase_diff_deg.unwrap() > 3.0);
    }

    /// Table 2's 0.1 N m of Coulomb friction against a 0.5 V p-p excitation: the fundamental
    /// comes back about 0.6 dB low below 5 Hz (a describing-function loss the linear model
    /// cannot show), with the coherence still 1 (friction repeats period after period) and
    /// the harmonics it makes visible in the fundamental fraction.
    #[test]
    fn table2_friction_lowers_the_measured_gain() {
        let (_, o, rows) = short_rate_sweep(&Options::default());
        let low: Vec<_> = rows.iter().filter(|r| r[0] < 5.0).collect();
        assert!(!low.is_empty());
        for r in &low {
            let d = r[1] - r[4];
            assert!((-0.8..-0.4).contains(&d), "{} Hz: {d} dB", r[0]);
            assert!(r[3] > 0.999, "{}", r[3]);
        }
        assert!(o.checks.iter().any(|c| !c.passed));
        let s = &o.series[0].1;
        assert!(s.rows.iter().any(|r| r[4] < 0.995));
    }

    /// The closed position loop through the firmware (SRC command in, transducers out) has the
    /// model's bandwidth within 1 % with the deadband judged raw; at 0.2 mm p-p the firmware's
    /// 8 µm deadband start costs 0.04 dB at 0.1 Hz (the slow reversal spends a while inside
    /// it), 5× the amplitude a third of that (0.015 dB). The default filter and start
    /// persistence (issue 14 item 3) restart a jack a few scans later after each reversal; with
    /// the 8 µm start that costs no bandwidth (1.625 against 1.616 Hz raw). With the former
    /// 20 µm start the loss was 0.3 dB, and filter and persistence cost 9 % (1.48 Hz).
    #[test]
    fn ideal_position_loop_has_the_model_bandwidth_and_a_deadband_loss() {
        let mut opts = Options::default();
        opts.assembly.load.motor_friction = false;
        let filtered = opts.settings.deadband;
        opts.settings.deadband.filter_shift = 0;
        opts.settings.deadband.start_scans = 1;
        let cfg = SweepConfig {
            f_min_hz: 0.1,
            f_max_hz: 5.0,
            points_per_decade: 10,
            averages: 2,
            ..SweepConfig::article_position(45.0)
        };
        let o = sweep(&opts, &cfg, &mut |_| {}).unwrap();
        let f = |k: &str| o.figures[k].as_f64().unwrap();
        let (bw, model) = (f("bandwidth_hz"), f("model_bandwidth_hz"));
        assert!((bw / model - 1.0).abs() < 0.01, "{bw} vs {model}");
        let small = f("low_frequency_gain_db");
        assert!((-0.2..-0.01).contains(&small), "{small}");
        let big = SweepConfig {
            amplitude_pp: 1e-3,
            f_max_hz: 0.3,
            ..cfg
        };
        let o = sweep(&opts, &big, &mut |_| {}).unwrap();
        let g = o.figures["low_frequency_gain_db"].as_f64().unwrap();
        assert!(g > -0.03 && g > small, "{g} vs {small}");
        opts.settings.deadband = filtered;
        let o = sweep(&opts, &cfg, &mut |_| {}).unwrap();
        let bw_filtered = o.figures["bandwidth_hz"].as_f64().unwrap();
        assert!(
            (bw_filtered / bw - 1.0).abs() < 0.03,
            "{bw_filtered} vs {bw} raw"
        );
    }
}
