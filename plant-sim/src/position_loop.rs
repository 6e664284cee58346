//! The sampled position loop of Fig. 6 and its step responses.
//!
//! Every `T` = 0.02 s the loop samples the transducer (unity feedback, xo \[m\]), forms the error
//! `e = r − xo` \[m\], multiplies by Kp = 10 1/s to a linear speed demand [m/s], optionally limits
//! its magnitude (0.00127 m/s) and its change per sample (0.025 m/s² · T), and turns it into the
//! motor-rate command `u = demand · Ng · Nj` [rad/s "as volts"], held until the next sample
//! (zero-order hold) and applied to the rate loop of [`crate::rate_loop`]. By default the new
//! command acts at the sample instant (no computation delay, as the article's Simulink model);
//! [`PositionLoopOptions::one_sample_delay`] applies it one sample later.

use nalgebra::{SMatrix, SVector};

use crate::lti::{DiscreteLti, Lti};
use crate::params::{rad_per_s_to_rpm, Axis, Params};
use crate::rate_loop::{input, output, rate_loop, RateLoopOptions};

/// Largest number of rate-loop states a simulation supports (7, or 8 with the amplifier lag).
const N: usize = 8;

/// Limits on the linear speed demand (the article's Table 1 values by [`DemandLimits::article`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DemandLimits {
    /// Largest speed demand magnitude [m/s].
    pub speed_m_per_s: f64,
    /// Largest change of the demand per second [m/s²].
    pub accel_m_per_s2: f64,
}

impl DemandLimits {
    /// Table 1: 0.00127 m/s and 0.025 m/s².
    pub fn article(params: &Params) -> DemandLimits {
        DemandLimits {
            speed_m_per_s: params.positioner.linear_speed_m_per_s,
            accel_m_per_s2: params.positioner.axis_acceleration_m_per_s2,
        }
    }
}

/// Options of the position loop; `Default` is the article's loop.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PositionLoopOptions {
    /// The rate-loop model.
    pub rate: RateLoopOptions,
    /// Apply each new command one sample late (a computation delay); the article has none.
    pub one_sample_delay: bool,
    /// Speed and acceleration limits on the demand; the article's analysis has none.
    pub limits: Option<DemandLimits>,
}

/// Why a simulation could not run.
#[derive(Debug, Clone, PartialEq)]
pub enum SimError {
    /// The output grid must be positive and divide the loop sample time.
    BadGrid {
        /// Requested grid \[s\].
        grid_s: f64,
        /// Loop sample time \[s\].
        sample_s: f64,
    },
    /// Duration must be positive and finite.
    BadDuration(f64),
    /// The step size must be finite and non-zero.
    BadSize(f64),
    /// The rate-loop model has more states than the fixed-size simulation supports.
    TooManyStates(usize),
}

impl std::fmt::Display for SimError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SimError::BadGrid { grid_s, sample_s } => write!(
                f,
                "output grid {grid_s} s must be positive and divide the loop sample {sample_s} s"
            ),
            SimError::BadDuration(d) => write!(f, "duration {d} s must be positive and finite"),
            SimError::BadSize(s) => write!(f, "step size {s} m must be finite and non-zero"),
            SimError::TooManyStates(n) => write!(f, "rate loop with {n} states is not supported"),
        }
    }
}

impl std::error::Error for SimError {}

/// A simulated step response on a uniform grid.
#[derive(Debug, Clone, PartialEq)]
pub struct StepResponse {
    /// Step size r \[m\].
    pub size_m: f64,
    /// Sample instants \[s\], from 0.
    pub t_s: Vec<f64>,
    /// Subreflector travel xo \[m\].
    pub x_m: Vec<f64>,
    /// Motor speed ωm [rad/s].
    pub omega_m_rad_per_s: Vec<f64>,
    /// Armature voltage Va \[V\].
    pub va_v: Vec<f64>,
    /// Armature current Ia \[A\].
    pub ia_a: Vec<f64>,
    /// Linear speed demand after the limits [m/s].
    pub demand_m_per_s: Vec<f64>,
}

/// Step metrics in the article's terms.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct StepMetrics {
    /// Step size \[m\].
    pub size_m: f64,
    /// With the speed and acceleration limits.
    pub limited: bool,
    /// 2 % settling time \[s\]: the first grid instant after which |xo − r| ≤ 0.02·|r| for good
    /// (None if it does not settle within the run).
    pub settling_s: Option<f64>,
    /// Overshoot above r [% of r] (0 if none).
    pub overshoot_pct: f64,
    /// 10 %-90 % rise time \[s\], interpolated between grid points.
    pub rise_time_s: Option<f64>,
    /// Peak |ωm| [r/min].
    pub peak_motor_speed_rpm: f64,
    /// Peak |Va| \[V\] (the linear model does not limit it).
    pub peak_armature_v: f64,
    /// Peak |Ia| \[A\].
    pub peak_current_a: f64,
    /// |xo − r| at the end of the run \[m\].
    pub final_error_m: f64,
}

/// The article's position loop for one jack.
#[derive(Debug, Clone)]
pub struct PositionLoop {
    params: Params,
    axis: Axis,
    opts: PositionLoopOptions,
    rate: Lti,
}

impl PositionLoop {
    /// The loop for a jack of `axis`.
    pub fn new(params: &Params, axis: Axis, opts: PositionLoopOptions) -> PositionLoop {
        PositionLoop {
            params: params.clone(),
            axis,
            opts,
            rate: rate_loop(params, axis, opts.rate),
        }
    }

    /// The article's loop (Kp = 10, T = 0.02 s, no limits, no delay) for the analysis axis.
    pub fn article(params: &Params) -> PositionLoop {
        PositionLoop::new(
            params,
            params.hil.analysis_axis,
            PositionLoopOptions::default(),
        )
    }

    /// The continuous rate loop inside.
    pub fn rate_loop(&self) -> &Lti {
        &self.rate
    }

    /// The options.
    pub fn options(&self) -> PositionLoopOptions {
        self.opts
    }

    /// The parameters.
    pub fn params(&self) -> &Params {
        &self.params
    }

    /// The axis.
    pub fn axis(&self) -> Axis {
        self.axis
    }

    /// Loop gain from position error \[m\] to rate command: Kp·Ng·Nj [rad/s per m].
    pub fn loop_gain(&self) -> f64 {
        self.params.loops.position_gain_per_s * self.params.motor_rad_per_m()
    }

    /// Sample time T \[s\].
    pub fn sample_s(&self) -> f64 {
        self.params.loops.position_sample_s
    }

    /// The rate loop from command to xo, discretized with ZOH at T.
    pub fn plant_discrete(&self) -> DiscreteLti {
        self.rate.discretize(self.sample_s())
    }

    /// Loop transfer `L(e^{jωT}) = Kp·Ng·Nj·G(z)` (times `z⁻¹` with the delay option) at `f_hz`.
    pub fn loop_response(&self, plant: &DiscreteLti, f_hz: f64) -> crate::lti::C64 {
        let w = 2.0 * std::f64::consts::PI * f_hz;
        let g = plant.freq_response(output::X_O, input::COMMAND_V, w) * self.loop_gain();
        if self.opts.one_sample_delay {
            g * crate::lti::C64::new(0.0, -w * plant.dt_s).exp()
        } else {
            g
        }
    }

    /// Closed-loop response xo/r at `f_hz`: `L/(1 + L)` (unity feedback).
    pub fn closed_loop_response(&self, plant: &DiscreteLti, f_hz: f64) -> crate::lti::C64 {
        let l = self.loop_response(plant, f_hz);
        l / (l + 1.0)
    }

    /// The closed loop's transition matrix poles' largest modulus (below 1: stable).
    pub fn closed_loop_spectral_radius(&self) -> f64 {
        let d = self.plant_discrete();
        let n = d.phi.nrows();
        let k = self.loop_gain();
        let cx = d.c.row(output::X_O).into_owned();
        let g = d.gamma.column(input::COMMAND_V).into_owned();
        if self.opts.one_sample_delay {
            // augment with the held command: x+ = Φx + Γu_old, u_old+ = −K·C·x
            let mut m = nalgebra::DMatrix::<f64>::zeros(n + 1, n + 1);
            m.view_mut((0, 0), (n, n)).copy_from(&d.phi);
            m.view_mut((0, n), (n, 1)).copy_from(&g);
            for j in 0..n {
                m[(n, j)] = -k * cx[j];
            }
            m.complex_eigenvalues()
                .iter()
                .map(|l| l.norm())
                .fold(0.0, f64::max)
        } else {
            let m = &d.phi - &g * cx * k;
            m.complex_eigenvalues()
                .iter()
                .map(|l| l.norm())
                .fold(0.0, f64::max)
        }
    }

    /// Simulate a step of `size_m` from rest for `duration_s`, recording every `grid_s`
    /// (which must divide T). The plant runs on the exact ZOH discretization at `grid_s`, so
    /// the sample-instant values do not depend on the grid.
    pub fn step_response(
        &self,
        size_m: f64,
        duration_s: f64,
        grid_s: f64,
    ) -> Result<StepResponse, SimError> {
        if !(size_m.is_finite() && size_m != 0.0) {
            return Err(SimError::BadSize(size_m));
        }
        if !(duration_s.is_finite() && duration_s > 0.0) {
            return Err(SimError::BadDuration(duration_s));
        }
        let sample_s = self.sample_s();
        let sub = (sample_s / grid_s).round();
        if !(grid_s.is_finite()
            && grid_s > 0.0
            && sub >= 1.0
            && (sub * grid_s - sample_s).abs() <= 1e-9 * sample_s)
        {
            return Err(SimError::BadGrid { grid_s, sample_s });
        }
        let sub = sub as usize;
        let n = self.rate.states();
        if n > N {
            return Err(SimError::TooManyStates(n));
        }
        let d = self.rate.discretize(grid_s);
        let mut phi = SMatrix::<f64, N, N>::zeros();
        let mut gam = SVector::<f64, N>::zeros();
        let mut c = SMatrix::<f64, 4, N>::zeros();
        let mut dcol = [0.0f64; 4];
        let rows = [output::X_O, output::OMEGA_M, output::V_A, output::I_A];
        for i in 0..n {
            for j in 0..n {
                phi[(i, j)] = d.phi[(i, j)];
            }
            gam[i] = d.gamma[(i, input::COMMAND_V)];
            for (r, row) in rows.iter().enumerate() {
                c[(r, i)] = d.c[(*row, i)];
            }
        }
        for (r, row) in rows.iter().enumerate() {
            dcol[r] = d.d[(*row, input::COMMAND_V)];
        }

        let steps = (duration_s / grid_s).round() as usize;
        let mut out = StepResponse {
            size_m,
            t_s: Vec::with_capacity(steps + 1),
            x_m: Vec::with_capacity(steps + 1),
            omega_m_rad_per_s: Vec::with_capacity(steps + 1),
            va_v: Vec::with_capacity(steps + 1),
            ia_a: Vec::with_capacity(steps + 1),
            demand_m_per_s: Vec::with_capacity(steps + 1),
        };
        let kp = self.params.loops.position_gain_per_s;
        let rad_per_m = self.params.motor_rad_per_m();
        let limits = self.opts.limits;
        let mut x = SVector::<f64, N>::zeros();
        let mut demand = 0.0;
        let mut u = 0.0;
        let mut pending = 0.0;
        for k in 0..=steps {
            if k % sub == 0 {
                let y = x[4];
                let mut v = kp * (size_m - y);
                if let Some(l) = limits {
                    let dv = l.accel_m_per_s2 * sample_s;
                    v = v.clamp(demand - dv, demand + dv);
                    v = v.clamp(-l.speed_m_per_s, l.speed_m_per_s);
                }
                demand = v;
                if self.opts.one_sample_delay {
                    u = pending;
                    pending = v * rad_per_m;
                } else {
                    u = v * rad_per_m;
                }
            }
            let y = c * x;
            out.t_s.push(k as f64 * grid_s);
            out.x_m.push(y[0] + dcol[0] * u);
            out.omega_m_rad_per_s.push(y[1] + dcol[1] * u);
            out.va_v.push(y[2] + dcol[2] * u);
            out.ia_a.push(y[3] + dcol[3] * u);
            out.demand_m_per_s.push(demand);
            x = phi * x + gam * u;
        }
        Ok(out)
    }
}

impl StepResponse {
    /// The step metrics of this response.
    pub fn metrics(&self, limited: bool) -> StepMetrics {
        let r = self.size_m;
        let band = 0.02 * r.abs();
        let mut settling_s = Some(0.0);
        for (i, x) in self.x_m.iter().enumerate() {
            if (x - r).abs() > band {
                settling_s = self.t_s.get(i + 1).copied();
            }
        }
        let peak = self
            .x_m
            .iter()
            .map(|x| x / r)
            .fold(f64::NEG_INFINITY, f64::max);
        let overshoot_pct = ((peak - 1.0) * 100.0).max(0.0);
        let cross = |level: f64| -> Option<f64> {
            for i in 1..self.x_m.len() {
                let (a, b) = (self.x_m[i - 1] / r, self.x_m[i] / r);
                if a < level && b >= level {
                    let frac = (level - a) / (b - a);
                    return Some(self.t_s[i - 1] + frac * (self.t_s[i] - self.t_s[i - 1]));
                }
            }
            None
        };
        let rise_time_s = match (cross(0.1), cross(0.9)) {
            (Some(a), Some(b)) => Some(b - a),
            _ => None,
        };
        let absmax = |v: &[f64]| v.iter().map(|x| x.abs()).fold(0.0, f64::max);
        StepMetrics {
            size_m: r,
            limited,
            settling_s,
            overshoot_pct,
            rise_time_s,
            peak_motor_speed_rpm: rad_per_s_to_rpm(absmax(&self.omega_m_rad_per_s)),
            peak_armature_v: absmax(&self.va_v),
            peak_current_a: absmax(&self.ia_a),
            final_error_m: self.x_m.last().map(|x| (x - r).abs()).unwrap_or(f64::NAN),
        }
    }

    /// The samples at the loop's sample instants (every `every`-th grid point).
    pub fn decimate(&self, every: usize) -> Vec<(f64, f64)> {
        self.t_s
            .iter()
            .zip(&self.x_m)
            .step_by(every.max(1))
            .map(|(t, x)| (*t, *x))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rate_loop::dc_gain_rad_per_s_per_v;

    #[test]
    fn step_settles_to_the_command_without_offset() {
        let p = Params::article();
        let pl = PositionLoop::article(&p);
        let r = pl.step_response(0.0001, 4.0, 1e-3).unwrap();
        assert_eq!(r.t_s.len(), 4001);
        let m = r.metrics(false);
        // The drive train's nearly undamped 208/660 Hz modes, rung by the step, are left
        // ringing at about 1e-4 of the step (they alias to 8.0 and 9.8 Hz at 50 Hz sampling).
        assert!(m.final_error_m < 2e-4 * 0.0001, "{m:?}");
        assert!(m.overshoot_pct < 0.1, "{m:?}");
        assert!(pl.closed_loop_spectral_radius() < 1.0);
    }

    /// The rate loop is fast against the position loop, so the sampled loop is nearly the
    /// first-order one of an integrator with gain Kp·g (g = rate-loop DC gain) under ZOH: pole
    /// z = 1 − Kp·g·T, i.e. s = ln(1 − Kp·g·T)/T, and a 10-90 % rise time of ln 9/|s|.
    #[test]
    fn rise_time_follows_the_loop_gain() {
        let p = Params::article();
        let r = PositionLoop::article(&p)
            .step_response(0.0001, 4.0, 1e-3)
            .unwrap();
        let m = r.metrics(false);
        let k = 10.0 * dc_gain_rad_per_s_per_v(&p);
        let s = (1.0 - k * 0.02).ln() / 0.02;
        let expect = 9f64.ln() / s.abs();
        let got = m.rise_time_s.unwrap();
        assert!((got - expect).abs() < 0.05 * expect, "{got} vs {expect}");
    }

    #[test]
    fn grid_does_not_change_the_sample_values() {
        let p = Params::article();
        let pl = PositionLoop::article(&p);
        let a = pl.step_response(0.000254, 2.0, 0.02).unwrap();
        let b = pl.step_response(0.000254, 2.0, 0.001).unwrap();
        for (i, x) in a.x_m.iter().enumerate() {
            let y = b.x_m[i * 20];
            assert!((x - y).abs() < 1e-12 * 0.000254 + 1e-18, "{i}: {x} {y}");
        }
        assert!(pl.step_response(0.0001, 1.0, 0.003).is_err());
        assert!(pl.step_response(0.0, 1.0, 0.001).is_err());
    }

    #[test]
    fn limits_cap_the_speed_demand_and_its_change() {
        let p = Params::article();
        let opts = PositionLoopOptions {
            limits: Some(DemandLimits::article(&p)),
            ..Default::default()
        };
        let pl = PositionLoop::new(&p, Axis::Z, opts);
        let r = pl.step_response(0.00254, 4.0, 0.02).unwrap();
        let mut prev = 0.0;
        for d in &r.demand_m_per_s {
            assert!(d.abs() <= 0.00127 + 1e-15);
            assert!((d - prev).abs() <= 0.025 * 0.02 + 1e-15);
            prev = *d;
        }
        // 2.54 mm at no more than 1.27 mm/s takes over 2 s
        let m = r.metrics(true);
        assert!(m.settling_s.unwrap() > 2.0, "{m:?}");
        assert!(
            m.peak_motor_speed_rpm
                < 0.00127 * p.motor_rad_per_m() * 60.0 / (2.0 * std::f64::consts::PI)
        );
    }

    #[test]
    fn one_sample_delay_slows_and_rings_more() {
        let p = Params::article();
        let d = PositionLoop::new(
            &p,
            Axis::Z,
            PositionLoopOptions {
                one_sample_delay: true,
                ..Default::default()
            },
        );
        let n = PositionLoop::article(&p);
        let md = d.step_response(0.0001, 4.0, 1e-3).unwrap().metrics(false);
        let mn = n.step_response(0.0001, 4.0, 1e-3).unwrap().metrics(false);
        assert!(md.overshoot_pct > mn.overshoot_pct, "{md:?} {mn:?}");
        assert!(d.closed_loop_spectral_radius() < 1.0);
    }
}
