//! One jack with its closed rate loop, discretized for fast stepping: the unit the HIL cabinet
//! and the six-jack assembly are built from.
//!
//! [`Drive::step`] advances one sub-step of `dt_s` with the rate command held (zero-order hold)
//! and an external load force on the moving mass. The default ([`DriveOptions::default`]) is the
//! article's linear model: the closed loop of [`crate::rate_loop`] discretized exactly, so any
//! sub-step gives the same trajectory at the sample instants. Fixed-size nalgebra matrices keep
//! a step to one 8×8 and one 8×3 matrix-vector product.
//!
//! Nonlinear effects, all off by default and none part of the article's analysis:
//! - **static friction** (Table 2, Tf = 0.1 N m) on the motor shaft: Coulomb friction while the
//!   motor turns, sticking while the rest of the shaft torque is below Tf (a Karnopp-style
//!   model evaluated once per sub-step, so choose a sub-step well below the 2.3 ms mechanical
//!   time constant, e.g. 0.1 ms);
//! - **voltage limit** and **current limit** of the amplifier: the amplifier is then evaluated
//!   explicitly once per sub-step from the state at its start (a sampled amplifier) and drives
//!   the open-loop plant of eq. 24 through its armature-voltage input. The current limit holds
//!   Va inside `Kb·ωm ± Ra·Imax`, the band in which the winding current settles within ±Imax.

use nalgebra::{DMatrix, SMatrix, SVector};

use crate::assembly::drivetrain::DirectionalFriction;
use crate::lti::zoh;
use crate::model::{state, JackModel};
use crate::params::{Axis, Params};
use crate::rate_loop::{rate_loop, AmplifierModel, RateLoopOptions};

/// Size of the drive's state vector: the 7 states of eq. 23a and the amplifier lag state
/// (unused and held at 0 without the lag).
pub const DRIVE_STATES: usize = 8;
/// Index of the amplifier lag state (its output voltage \[V\]).
pub const AMP_STATE: usize = 7;

/// The constants of one jack drive that a step computes with outside its matrices (the sampled
/// amplifier, friction, spring forces, equilibria), derived once from [`Params`]: the one place
/// the [`Drive`], the assembly's jack and the bare motor take them from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriveConstants {
    /// Amplifier DC gain Ka [V/V] (Table 4).
    pub ka: f64,
    /// Resolver feedback scale Kr [V per rad/s] (8 V per 3600 r/min).
    pub kr: f64,
    /// Back-EMF constant Kb [V s/rad] (Table 2).
    pub kb: f64,
    /// Armature resistance Ra \[Ω\] (Table 2).
    pub ra: f64,
    /// Armature inductance La \[H\] (Table 2).
    pub la: f64,
    /// Torque constant Kt [N m/A] (Table 2).
    pub kt: f64,
    /// Motor viscous damping Dm [N m s/rad] (Table 2).
    pub dm: f64,
    /// Motor static friction Tf [N m] (Table 2).
    pub tf: f64,
    /// Je = Jm + Jg [kg m²] (eq. 5).
    pub je: f64,
    /// Gearbox and coupling stiffness in series Ke [N m/rad] (eq. 5).
    pub ke: f64,
    /// Jackscrew stiffness Kj [N m/rad] (Table 3).
    pub kj: f64,
    /// Gear ratio Ng (Table 3).
    pub ng: f64,
    /// Jackscrew ratio Nj [rad/m] (eq. 8).
    pub nj: f64,
    /// Rate-loop input per DAC volt [rad/s per V] (article.toml `[hil]`).
    pub dac_rad_per_s_per_v: f64,
    /// DAC full scale \[V\]: commands are clamped to ±this (Table 4's ±10 V input).
    pub full_scale_v: f64,
}

impl DriveConstants {
    /// The constants of the article's parameter set `p`.
    pub fn new(p: &Params) -> Self {
        Self {
            ka: p.amplifier.gain_v_per_v,
            kr: p.resolver_v_per_rad_per_s(),
            kb: p.motor.back_emf_v_s_per_rad,
            ra: p.motor.resistance_ohm,
            la: p.motor.inductance_h,
            kt: p.motor.torque_constant_n_m_per_a,
            dm: p.motor.viscous_damping_n_m_s_per_rad,
            tf: p.motor.static_friction_n_m,
            je: p.je_kg_m2(),
            ke: p.ke_n_m_per_rad(),
            kj: p.drivetrain.jackscrew_stiffness_n_m_per_rad,
            ng: p.drivetrain.gear_ratio,
            nj: p.nj_rad_per_m(),
            dac_rad_per_s_per_v: p.hil.dac_rad_per_s_per_v,
            full_scale_v: p.amplifier.input_range_v,
        }
    }
}

/// Options of a [`Drive`]; `Default` is the article's linear model.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DriveOptions {
    /// Amplifier as a DC gain (article) or with its 30 Hz lag.
    pub amplifier: AmplifierModel,
    /// Motor static friction (Table 2 Tf) on the motor shaft.
    pub static_friction: bool,
    /// Armature voltage limit ±V \[V\] (e.g. the bus voltage).
    pub voltage_limit_v: Option<f64>,
    /// Armature current limit ±A \[A\] (e.g. peak torque / Kt).
    pub current_limit_a: Option<f64>,
}

/// Why a drive could not be built.
#[derive(Debug, Clone, PartialEq)]
pub enum DriveError {
    /// The sub-step must be finite and positive.
    BadStep(f64),
    /// A limit must be finite and positive.
    BadLimit(&'static str, f64),
}

impl std::fmt::Display for DriveError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            DriveError::BadStep(dt) => write!(f, "drive sub-step {dt} s must be finite and > 0"),
            DriveError::BadLimit(name, v) => write!(f, "drive {name} {v} must be finite and > 0"),
        }
    }
}

impl std::error::Error for DriveError {}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Mode {
    /// Closed loop discretized exactly; input 0 is the rate command.
    Exact,
    /// Open-loop plant; input 0 is the armature voltage computed by the sampled amplifier.
    Sampled,
}

/// One jack with its rate loop, stepped at a fixed sub-step.
#[derive(Debug, Clone)]
pub struct Drive {
    phi: SMatrix<f64, DRIVE_STATES, DRIVE_STATES>,
    gamma: SMatrix<f64, DRIVE_STATES, 3>,
    x: SVector<f64, DRIVE_STATES>,
    dt_s: f64,
    mode: Mode,
    opts: DriveOptions,
    last_command_v: f64,
    last_va_v: f64,
    k: DriveConstants,
    ke_over_ng: f64,
    lag_alpha: f64,
}

impl Drive {
    /// A drive of `axis` with the article's parameters `params`, stepped every `dt_s`.
    pub fn new(
        params: &Params,
        axis: Axis,
        dt_s: f64,
        opts: DriveOptions,
    ) -> Result<Drive, DriveError> {
        if !(dt_s.is_finite() && dt_s > 0.0) {
            return Err(DriveError::BadStep(dt_s));
        }
        for (name, lim) in [
            ("voltage limit", opts.voltage_limit_v),
            ("current limit", opts.current_limit_a),
        ] {
            if let Some(v) = lim {
                if !(v.is_finite() && v > 0.0) {
                    return Err(DriveError::BadLimit(name, v));
                }
            }
        }
        let jack = JackModel::new(params, axis);
        let k = DriveConstants::new(params);
        let mode = if opts.voltage_limit_v.is_some() || opts.current_limit_a.is_some() {
            Mode::Sampled
        } else {
            Mode::Exact
        };
        // Continuous (A, B) with inputs [u or Va, F_load, T_motor], padded to 8 states.
        let mut a = DMatrix::<f64>::zeros(DRIVE_STATES, DRIVE_STATES);
        let mut b = DMatrix::<f64>::zeros(DRIVE_STATES, 3);
        match mode {
            Mode::Exact => {
                let sys = rate_loop(
                    params,
                    axis,
                    RateLoopOptions {
                        amplifier: opts.amplifier,
                        zero_inductance: false,
                    },
                );
                let n = sys.states();
                a.view_mut((0, 0), (n, n)).copy_from(&sys.a);
                b.view_mut((0, 0), (n, 2)).copy_from(&sys.b);
            }
            Mode::Sampled => {
                let sys = jack.lti();
                a.view_mut((0, 0), (7, 7)).copy_from(&sys.a);
                b.view_mut((0, 0), (7, 2)).copy_from(&sys.b);
            }
        }
        b[(state::OMEGA_M, 2)] = 1.0 / k.je;
        let (phi_d, gamma_d) = zoh(&a, &b, dt_s);
        let wa = 2.0 * std::f64::consts::PI * params.amplifier.bandwidth_hz;
        Ok(Drive {
            phi: SMatrix::from_iterator(phi_d.iter().copied()),
            gamma: SMatrix::from_iterator(gamma_d.iter().copied()),
            x: SVector::zeros(),
            dt_s,
            mode,
            opts,
            last_command_v: 0.0,
            last_va_v: 0.0,
            ke_over_ng: k.ke / k.ng,
            lag_alpha: 1.0 - (-wa * dt_s).exp(),
            k,
        })
    }

    /// The article's linear drive (no options) of `axis`.
    pub fn article(params: &Params, axis: Axis, dt_s: f64) -> Result<Drive, DriveError> {
        Drive::new(params, axis, dt_s, DriveOptions::default())
    }

    /// `x ← Φ·x + Γ·u`, the products written out: nalgebra's generic product, by value, copied
    /// the 7×7 Φ every sub-step (with the product, 14 % of a realistic pass's instructions
    /// under callgrind). The sums run in its order (column by column), so the results are the
    /// same to the bit.
    #[inline]
    fn advance(&mut self, u: &SVector<f64, 3>) {
        let x = self.x;
        self.x = SVector::from_fn(|i, _| {
            let mut s = self.phi[(i, 0)] * x[0];
            for j in 1..DRIVE_STATES {
                s += self.phi[(i, j)] * x[j];
            }
            let mut g = self.gamma[(i, 0)] * u[0];
            for j in 1..3 {
                g += self.gamma[(i, j)] * u[j];
            }
            s + g
        });
    }

    /// Advance one sub-step with the rate command `command_v` [V at the amplifier input, i.e.
    /// rad/s "as volts"] and the external force `load_force_n` [N, along +xo] held constant.
    /// Inputs must be finite.
    #[inline]
    pub fn step(&mut self, command_v: f64, load_force_n: f64) {
        if !self.opts.static_friction {
            self.last_command_v = command_v;
            let u0 = match self.mode {
                Mode::Exact => command_v,
                Mode::Sampled => self.sampled_amplifier(command_v),
            };
            let u = SVector::<f64, 3>::new(u0, load_force_n, 0.0);
            self.advance(&u);
            return;
        }
        let tf = DirectionalFriction::constant(self.k.tf);
        self.step_with_friction(command_v, load_force_n, &tf);
    }

    /// Advance one sub-step like [`Drive::step`] with the motor-shaft friction `friction`
    /// (Coulomb by direction, break-away holding a shaft at rest) in place of Table 2's T_f: a
    /// Karnopp-style model evaluated once per sub-step, so choose a sub-step well below the
    /// 2.3 ms mechanical time constant.
    #[inline]
    pub fn step_with_friction(
        &mut self,
        command_v: f64,
        load_force_n: f64,
        friction: &DirectionalFriction,
    ) {
        self.last_command_v = command_v;
        let u0 = match self.mode {
            Mode::Exact => command_v,
            Mode::Sampled => self.sampled_amplifier(command_v),
        };
        let w0 = self.x[state::OMEGA_M];
        let shaft = self.k.kt * self.x[state::I_A]
            - self.ke_over_ng * (self.x[state::THETA_M] / self.k.ng - self.x[state::THETA_C])
            - self.k.dm * w0;
        // The speed change friction alone could cause in one sub-step: below it, the shaft
        // counts as at rest.
        let window = friction.max_breakaway() * self.dt_s / self.k.je;
        let stuck = w0.abs() <= window && shaft.abs() <= friction.breakaway_for(shaft);
        let f = if stuck {
            self.x[state::OMEGA_M] = 0.0;
            -shaft
        } else if w0.abs() > window {
            -friction.running_for(w0) * w0.signum()
        } else {
            -friction.running_for(shaft) * shaft.signum()
        };
        let u = SVector::<f64, 3>::new(u0, load_force_n, f);
        self.advance(&u);
        // Friction cannot reverse the motion within a step: a sign change means it stopped.
        let w1 = self.x[state::OMEGA_M];
        if !stuck && w0 != 0.0 && w1.signum() != w0.signum() {
            self.x[state::OMEGA_M] = 0.0;
        }
    }

    /// Advance one sub-step like [`Drive::step`] with, in addition, a torque `motor_torque_n_m`
    /// [N m] on the motor shaft held constant over the sub-step (e.g. friction computed by the
    /// caller, as the six-jack assembly does). Meant for a drive built without
    /// `static_friction`, whose own friction model it bypasses.
    #[inline]
    pub fn step_with_motor_torque(
        &mut self,
        command_v: f64,
        load_force_n: f64,
        motor_torque_n_m: f64,
    ) {
        self.last_command_v = command_v;
        let u0 = match self.mode {
            Mode::Exact => command_v,
            Mode::Sampled => self.sampled_amplifier(command_v),
        };
        let u = SVector::<f64, 3>::new(u0, load_force_n, motor_torque_n_m);
        self.advance(&u);
    }

    /// Advance one sub-step with a cabinet DAC voltage: `dac_v · dac_rad_per_s_per_v` is the
    /// rate command (the HIL convention in `article.toml`).
    #[inline]
    pub fn step_dac(&mut self, dac_v: f64, load_force_n: f64) {
        self.step(dac_v * self.k.dac_rad_per_s_per_v, load_force_n);
    }

    fn sampled_amplifier(&mut self, command_v: f64) -> f64 {
        let w = self.x[state::OMEGA_M];
        let target = self.k.ka * (command_v - self.k.kr * w);
        let mut va = if self.opts.amplifier == AmplifierModel::FirstOrderLag {
            let v = self.x[AMP_STATE] + self.lag_alpha * (target - self.x[AMP_STATE]);
            self.x[AMP_STATE] = v;
            v
        } else {
            target
        };
        if let Some(vmax) = self.opts.voltage_limit_v {
            va = va.clamp(-vmax, vmax);
        }
        if let Some(imax) = self.opts.current_limit_a {
            let emf = self.k.kb * w;
            va = va.clamp(emf - self.k.ra * imax, emf + self.k.ra * imax);
        }
        self.last_va_v = va;
        va
    }

    /// The sub-step \[s\].
    pub fn dt_s(&self) -> f64 {
        self.dt_s
    }

    /// The constants the drive computes with.
    pub fn constants(&self) -> &DriveConstants {
        &self.k
    }

    /// The options the drive was built with.
    pub fn options(&self) -> DriveOptions {
        self.opts
    }

    /// Subreflector travel xo of this jack \[m\].
    pub fn xo_m(&self) -> f64 {
        self.x[state::X_O]
    }

    /// Subreflector speed ωo [m/s].
    pub fn omega_o_m_per_s(&self) -> f64 {
        self.x[state::OMEGA_O]
    }

    /// Motor speed ωm [rad/s].
    pub fn omega_m_rad_per_s(&self) -> f64 {
        self.x[state::OMEGA_M]
    }

    /// Motor angle θm \[rad\].
    pub fn theta_m_rad(&self) -> f64 {
        self.x[state::THETA_M]
    }

    /// Armature current Ia \[A\].
    pub fn ia_a(&self) -> f64 {
        self.x[state::I_A]
    }

    /// Resolver feedback voltage Kr·ωm \[V\].
    pub fn resolver_v(&self) -> f64 {
        self.k.kr * self.x[state::OMEGA_M]
    }

    /// Armature voltage applied over the last sub-step \[V\] (at its start, for the exact modes).
    pub fn armature_voltage_v(&self) -> f64 {
        match (self.mode, self.opts.amplifier) {
            (Mode::Sampled, _) => self.last_va_v,
            (Mode::Exact, AmplifierModel::FirstOrderLag) => self.x[AMP_STATE],
            (Mode::Exact, AmplifierModel::DcGain) => {
                self.k.ka * (self.last_command_v - self.k.kr * self.x[state::OMEGA_M])
            }
        }
    }

    /// Force of the jackscrew spring on the travel coordinate, Nj·Kj·(θc − Nj·xo) \[N\]
    /// (what the drive train pushes the moving mass with; see eq. 15).
    pub fn spring_force_n(&self) -> f64 {
        self.k.nj * self.k.kj * (self.x[state::THETA_C] - self.k.nj * self.x[state::X_O])
    }

    /// The seven states of eq. 23a `[θm, ωm, θc, ωc, xo, ωo, Ia]`.
    pub fn state(&self) -> [f64; 7] {
        let mut s = [0.0; 7];
        s.copy_from_slice(&self.x.as_slice()[..7]);
        s
    }

    /// Overwrite the seven states of eq. 23a (the amplifier lag state is set to 0); e.g. to start
    /// a jack at a travel `xo` with the drive train unstrained: `[Ng·Nj·xo, 0, Nj·xo, 0, xo, 0, 0]`.
    pub fn set_state(&mut self, s: [f64; 7]) {
        for (i, v) in s.iter().enumerate() {
            self.x[i] = *v;
        }
        self.x[AMP_STATE] = 0.0;
    }

    /// Place the jack at rest at travel `xo_m` with the drive train unstrained.
    pub fn set_at_rest(&mut self, xo_m: f64) {
        let nj = self.k.nj;
        self.set_state([self.k.ng * nj * xo_m, 0.0, nj * xo_m, 0.0, xo_m, 0.0, 0.0]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rate_loop::dc_gain_rad_per_s_per_v;

    #[test]
    fn rejects_bad_step_and_limits() {
        let p = Params::article();
        assert!(Drive::article(&p, Axis::Z, 0.0).is_err());
        assert!(Drive::article(&p, Axis::Z, f64::NAN).is_err());
        let o = DriveOptions {
            voltage_limit_v: Some(-1.0),
            ..Default::default()
        };
        assert!(Drive::new(&p, Axis::Z, 1e-3, o).is_err());
    }

    #[test]
    fn steady_speed_is_the_rate_loop_dc_gain() {
        let p = Params::article();
        let mut d = Drive::article(&p, Axis::Z, 1e-3).unwrap();
        // A smooth (raised-cosine) ramp, so the nearly undamped 208 Hz mode is not rung up.
        for k in 0..1000 {
            let s = (f64::from(k) / 500.0).min(1.0);
            d.step(100.0 * 0.5 * (1.0 - (std::f64::consts::PI * s).cos()), 0.0);
        }
        let g = dc_gain_rad_per_s_per_v(&p);
        assert!((d.omega_m_rad_per_s() - 100.0 * g).abs() < 1e-6 * 100.0 * g);
        // travel speed follows through Ng·Nj
        let v = d.omega_o_m_per_s() * p.motor_rad_per_m();
        assert!((v - 100.0 * g).abs() < 1e-6 * 100.0 * g, "{v}");
    }

    #[test]
    fn sub_step_does_not_change_the_exact_trajectory() {
        let p = Params::article();
        let mut coarse = Drive::article(&p, Axis::Z, 2e-3).unwrap();
        let mut fine = Drive::article(&p, Axis::Z, 1e-4).unwrap();
        for k in 0..100 {
            let u = if k < 50 { 50.0 } else { -20.0 };
            coarse.step(u, 200.0);
            for _ in 0..20 {
                fine.step(u, 200.0);
            }
        }
        for (a, b) in coarse.state().iter().zip(fine.state()) {
            assert!((a - b).abs() <= 1e-9 * a.abs().max(1e-9), "{a} {b}");
        }
    }

    #[test]
    fn sampled_amplifier_without_active_limits_matches_exact() {
        let p = Params::article();
        let mut exact = Drive::article(&p, Axis::Z, 1e-5).unwrap();
        let o = DriveOptions {
            voltage_limit_v: Some(1e6),
            ..Default::default()
        };
        let mut sampled = Drive::new(&p, Axis::Z, 1e-5, o).unwrap();
        for _ in 0..20_000 {
            exact.step(30.0, 0.0);
            sampled.step(30.0, 0.0);
        }
        let rel = (exact.xo_m() - sampled.xo_m()).abs() / exact.xo_m().abs();
        assert!(rel < 1e-3, "{rel}");
    }

    #[test]
    fn voltage_and_current_limits_bind() {
        let p = Params::article();
        let o = DriveOptions {
            voltage_limit_v: Some(100.0),
            ..Default::default()
        };
        let mut d = Drive::new(&p, Axis::Z, 1e-4, o).unwrap();
        for _ in 0..10_000 {
            d.step(1000.0, 0.0);
        }
        // Va pinned at 100 V: speed (100 − Ra·Ia)/Kb with tiny Ia
        assert!((d.armature_voltage_v() - 100.0).abs() < 1e-9);
        assert!(
            (d.omega_m_rad_per_s() - 100.0 / 0.49).abs() < 1.0,
            "{}",
            d.omega_m_rad_per_s()
        );
        let o = DriveOptions {
            current_limit_a: Some(5.0),
            ..Default::default()
        };
        let mut d = Drive::new(&p, Axis::Z, 1e-4, o).unwrap();
        let mut peak: f64 = 0.0;
        for _ in 0..2000 {
            d.step(1000.0, 0.0);
            peak = peak.max(d.ia_a().abs());
        }
        assert!(peak <= 5.0 + 1e-6, "{peak}");
        assert!(peak > 4.8, "{peak}");
    }

    #[test]
    fn static_friction_holds_a_small_command_and_yields_to_a_large_one() {
        let p = Params::article();
        let o = DriveOptions {
            static_friction: true,
            ..Default::default()
        };
        // Stall torque at command u with ωm = 0: Kt·Ka·u/Ra. Below Tf = 0.1 N m: u < 0.648 V.
        let mut d = Drive::new(&p, Axis::Z, 1e-4, o).unwrap();
        for _ in 0..5000 {
            d.step(0.5, 0.0);
        }
        assert!(
            d.omega_m_rad_per_s().abs() < 1e-6,
            "{}",
            d.omega_m_rad_per_s()
        );
        assert!(d.xo_m().abs() < 1e-10, "{}", d.xo_m());
        let mut d = Drive::new(&p, Axis::Z, 1e-4, o).unwrap();
        let mut mean = 0.0;
        for k in 0..10_000 {
            let s = (f64::from(k) / 5000.0).min(1.0);
            d.step(50.0 * 0.5 * (1.0 - (std::f64::consts::PI * s).cos()), 0.0);
            if k >= 8000 {
                mean += d.omega_m_rad_per_s() / 2000.0;
            }
        }
        // Coulomb friction lowers the steady speed by Tf/(Kt·(Kb+Ka·Kr)/Ra + Dm) = 0.584 rad/s
        let free = 50.0 * dc_gain_rad_per_s_per_v(&p);
        let expect = 0.1 / (0.85 * (0.49 + 0.45 * p.resolver_v_per_rad_per_s()) / 2.48 + 8.5e-5);
        let drop = free - mean;
        assert!((drop - expect).abs() < 0.01 * expect, "{drop} vs {expect}");
    }

    #[test]
    fn load_force_deflects_the_train() {
        let p = Params::article();
        let mut d = Drive::article(&p, Axis::Z, 1e-4).unwrap();
        for k in 0..20_000 {
            let s = (f64::from(k) / 10_000.0).min(1.0);
            d.step(
                0.0,
                -1000.0 * 0.5 * (1.0 - (std::f64::consts::PI * s).cos()),
            );
        }
        // The motor is not held (back-EMF damping only), so the jack creeps back; the
        // spring force settles to balance the load.
        assert!(
            (d.spring_force_n() - 1000.0).abs() < 1.0,
            "{}",
            d.spring_force_n()
        );
        assert!(d.omega_o_m_per_s() < 0.0);
    }

    #[test]
    fn set_at_rest_is_an_equilibrium() {
        let p = Params::article();
        let mut d = Drive::article(&p, Axis::Y, 1e-3).unwrap();
        d.set_at_rest(0.05);
        for _ in 0..100 {
            d.step(0.0, 0.0);
        }
        assert!((d.xo_m() - 0.05).abs() < 1e-15);
        assert!(d.spring_force_n().abs() < 1e-3, "{}", d.spring_force_n());
    }
}
