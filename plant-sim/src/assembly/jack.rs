//! One jack of the assembly: the article's drive ([`crate::drive::Drive`]) with the physical
//! non-linearities around it, stepped fast.
//!
//! # How a step is taken
//! The linear part (the article's 7-state model in its closed rate loop) is exact at any step
//! with the command held, so a whole step `dt` (the 20 ms scan) is normally ONE exact ZOH step.
//! The non-linear parts act between steps, and where one would make a whole step wrong the step
//! is redone in fine sub-steps (`simulation.jack_substep_s`) with a sampled amplifier:
//!
//! | situation | treatment |
//! |---|---|
//! | brake set (not released) | shaft held: drive train at static equilibrium under the load, current exact (stalled RL circuit, current-limited) |
//! | motor at rest and static friction holds it all step | same as braked (exact) |
//! | motor turning, same sign all step, current well inside the limit, command change small | one exact step; Coulomb friction `−T_f·sgn ω` enters as a constant torque, which is exact while the sign holds |
//! | break-away, stopping, a large command change, current near its limit, an end stop, a jam, an unpowered amplifier | fine sub-steps: friction stick/slip per sub-step, current limit, end-stop and jam constraints after every sub-step |
//! | broken coupling | the motor alone ([`super::motor`]), the jackscrew side held |
//!
//! So a jack in steady motion or at rest costs one 8×8 matrix-vector product per scan.
//!
//! # Modelling choices (illustrative where the article is silent)
//! - End stop: inelastic; the travel is clamped at the stop and its speed zeroed, the drive train
//!   then strains against it and the current rises to the amplifier's limit.
//! - Jam (seized jackscrew): the travel is frozen where the jam began; the motor side stalls
//!   against the jackscrew's stiffness.
//! - Broken coupling: the motor spins free; the jackscrew side is held where it was (the jack's
//!   worm-gear unit taken as self-locking). When the fault clears the coupling is re-made with
//!   the train unstrained.
//! - Unpowered amplifier with the brake released: the amplifier drives no current
//!   (`Va = Kb·ω`, the winding current decays with La/Ra); the motor coasts under the load.

use crate::drive::{Drive, DriveConstants, DriveError, DriveOptions};
use crate::model::state;
use crate::params::{Axis, Params};

use super::brake::{Brake, BrakeParams, BrakeSpan};
use super::drivetrain::{DirectionalFriction, Losses};
use super::limits::AxisLimits;
use super::motor::{current_decay, stick_slip_step, MotorConsts, MotorDrive, MotorState};

/// Commands and conditions of one jack for one step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct JackInput {
    /// DAC command \[V\] (clamped to ±full scale).
    pub command_v: f64,
    /// Amplifier powered, enabled and not faulted.
    pub powered: bool,
    /// Brake set (not released).
    pub brake_set: bool,
    /// Axial load on the moving mass [N, along +xo].
    pub load_n: f64,
    /// Jackscrew seized.
    pub jam: bool,
    /// Coupling broken.
    pub broken_coupling: bool,
}

/// Which treatment the last step took (for tests and the benchmark's accounting).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StepKind {
    /// Shaft held (brake or static friction): exact.
    Held,
    /// One exact ZOH step.
    Exact,
    /// Fine sub-steps.
    Fine,
    /// Motor alone (broken coupling).
    Broken,
}

/// Below this mean motor speed over a step [rad/s] a whole exact step is not trusted to keep
/// the direction of the Coulomb friction, and the step is refined. A slow creep under load
/// (0.07-0.19 rad/s for a z jack held only by its rate loop) stays above it.
const MIN_EXACT_SPEED_RAD_PER_S: f64 = 1e-3;

/// Largest end-of-step speed against the friction's direction accepted as ringing of the
/// undamped torsional modes rather than a stop [rad/s]. Accepting a real stop under it misplaces
/// the jack by at most 0.2 rad/s × 20 ms / (Ng·Nj) = 15 nm.
const RINGING_RAD_PER_S: f64 = 0.2;

/// Motor speed [rad/s] above which the shaft counts as turning for the friction direction.
const TURNING_RAD_PER_S: f64 = 0.01;

/// The motor-shaft friction of a refined step: with the brake released and engaged, and when
/// the brake is engaged within the step.
#[derive(Clone, Copy, Debug)]
struct FineFriction {
    released: DirectionalFriction,
    engaged: DirectionalFriction,
    brake: Option<BrakeSpan>,
}

#[derive(Clone, Debug)]
struct StepCache {
    dt_s: f64,
    coarse: Drive,
    fine: Drive,
    n_fine: usize,
    fine_h_s: f64,
    hold_decay: f64,
    motor_decay: f64,
}

/// One jack drive with its non-linearities.
#[derive(Clone, Debug)]
pub struct Jack {
    axis: Axis,
    params: Params,
    friction: bool,
    current_limit_a: f64,
    fine_target_s: f64,
    motor: MotorConsts,
    limits: AxisLimits,
    x: [f64; 7],
    /// Boxed so that taking it out for a step moves a pointer, not two drives.
    cache: Option<Box<StepCache>>,
    last_command_v: f64,
    jam_xo_m: Option<f64>,
    broken: Option<MotorState>,
    last_kind: StepKind,
    k: DriveConstants,
    /// Drivetrain losses (realistic profile; `None`: the ideal jack).
    losses: Option<Losses>,
    /// The holding brake as a device (realistic profile; `None`: the ideal brake).
    brake: Option<Brake>,
}

impl Jack {
    /// A jack of `axis` at rest at travel 0, with the article's parameters, the motor constants
    /// of the assembly (friction switch, current limit), its switch/stop positions and the fine
    /// sub-step target \[s\].
    pub fn new(
        params: &Params,
        axis: Axis,
        motor: MotorConsts,
        limits: AxisLimits,
        fine_substep_s: f64,
    ) -> Self {
        Self {
            axis,
            params: params.clone(),
            friction: motor.friction_n_m > 0.0,
            current_limit_a: motor.current_limit_a,
            fine_target_s: fine_substep_s,
            motor,
            limits,
            x: [0.0; 7],
            cache: None,
            last_command_v: 0.0,
            jam_xo_m: None,
            broken: None,
            last_kind: StepKind::Held,
            k: DriveConstants::new(params),
            losses: None,
            brake: None,
        }
    }

    /// This jack with the realistic drivetrain `losses` and a holding brake of `brake`
    /// (settled engaged). Its friction is then always on: the losses plus the motor's own
    /// friction of its [`MotorConsts`].
    pub fn with_realism(mut self, losses: Losses, brake: BrakeParams) -> Self {
        self.friction = true;
        self.losses = Some(losses);
        self.brake = Some(Brake::new(brake));
        self
    }

    /// Its drivetrain losses (`None` for the ideal jack).
    pub fn losses(&self) -> Option<&Losses> {
        self.losses.as_ref()
    }

    /// Its brake device (`None` for the ideal brake).
    pub fn brake(&self) -> Option<&Brake> {
        self.brake.as_ref()
    }

    /// Settles its brake engaged or released (initial conditions; no effect on the ideal one).
    pub fn settle_brake(&mut self, engaged: bool) {
        if let Some(b) = self.brake.as_mut() {
            b.settle(engaged);
        }
    }

    fn build_cache(&self, dt_s: f64) -> Result<StepCache, DriveError> {
        let n_fine = (dt_s / self.fine_target_s).ceil().max(1.0) as usize;
        let fine_h_s = dt_s / n_fine as f64;
        let coarse = Drive::new(
            &self.params,
            self.axis,
            dt_s,
            DriveOptions {
                static_friction: self.friction,
                ..DriveOptions::default()
            },
        )?;
        let fine = Drive::new(
            &self.params,
            self.axis,
            fine_h_s,
            DriveOptions {
                static_friction: self.friction,
                current_limit_a: Some(self.current_limit_a),
                ..DriveOptions::default()
            },
        )?;
        Ok(StepCache {
            dt_s,
            coarse,
            fine,
            n_fine,
            fine_h_s,
            hold_decay: (-dt_s * self.k.ra / self.k.la).exp(),
            motor_decay: current_decay(&self.motor, fine_h_s),
        })
    }

    /// Places the jack at rest at `xo_m` with the drive train at equilibrium under `load_n`.
    pub fn set_at_rest(&mut self, xo_m: f64, load_n: f64) {
        // Equilibrium of eq. 15/18 with the load: Nj·Kj·(θc − Nj·xo) = −F,
        // Ke·(θm/Ng − θc) = −F/Nj.
        let theta_c = self.k.nj * xo_m - load_n / (self.k.nj * self.k.kj);
        let theta_m = self.k.ng * (theta_c - load_n / (self.k.nj * self.k.ke));
        self.x = [theta_m, 0.0, theta_c, 0.0, xo_m, 0.0, 0.0];
        self.broken = None;
    }

    /// Holds the shaft at its angle: the rest of the train at static equilibrium under the load
    /// (or the travel frozen by a jam), speeds zero.
    fn hold_train(&mut self, load_n: f64) {
        let theta_m = self.x[state::THETA_M];
        let (theta_c, xo) = match self.jam_xo_m {
            Some(xj) => {
                // shaft and jackscrew both fixed: the coupling settles between the two springs
                let tc = (self.k.ke * theta_m / self.k.ng + self.k.kj * self.k.nj * xj)
                    / (self.k.ke + self.k.kj);
                (tc, xj)
            }
            None => {
                let tc = theta_m / self.k.ng + load_n / (self.k.nj * self.k.ke);
                (tc, (tc + load_n / (self.k.nj * self.k.kj)) / self.k.nj)
            }
        };
        self.x[state::OMEGA_M] = 0.0;
        self.x[state::THETA_C] = theta_c;
        self.x[state::OMEGA_C] = 0.0;
        self.x[state::X_O] = xo;
        self.x[state::OMEGA_O] = 0.0;
    }

    /// Current of the stalled winding after the step (exact first-order response).
    fn stalled_current(&self, c: &StepCache, rate_cmd: f64, powered: bool) -> f64 {
        if !powered {
            return 0.0;
        }
        let i_ss = self.k.ka * rate_cmd / self.k.ra;
        let i = i_ss + (self.x[state::I_A] - i_ss) * c.hold_decay;
        i.clamp(-self.current_limit_a, self.current_limit_a)
    }

    /// Advances `dt_s` with `input` held. `dt_s` must be finite and > 0.
    pub fn step(&mut self, dt_s: f64, input: &JackInput) -> Result<StepKind, DriveError> {
        // The discretized drives for this dt are built once and kept (taken out while in use).
        let mut c = match self.cache.take() {
            Some(c) if c.dt_s == dt_s => c,
            _ => Box::new(self.build_cache(dt_s)?),
        };
        let kind = self.step_with(&mut c, input);
        self.cache = Some(c);
        self.last_kind = kind;
        Ok(kind)
    }

    fn step_with(&mut self, c: &mut StepCache, input: &JackInput) -> StepKind {
        let v = input
            .command_v
            .clamp(-self.k.full_scale_v, self.k.full_scale_v);
        let rate_cmd = v * self.k.dac_rad_per_s_per_v;
        let dv = (v - self.last_command_v).abs();
        self.last_command_v = v;

        // jam and coupling state transitions
        match (input.jam, self.jam_xo_m) {
            (true, None) => self.jam_xo_m = Some(self.x[state::X_O]),
            (false, Some(_)) => self.jam_xo_m = None,
            _ => {}
        }
        if input.broken_coupling {
            return self.step_broken(c, v, input);
        }
        if self.broken.take().is_some() {
            // coupling re-made with the train unstrained at the jackscrew's position
            let xo = self.x[state::X_O];
            let i = self.x[state::I_A];
            self.set_at_rest(xo, input.load_n);
            self.x[state::I_A] = i;
        }

        let f = self.shaft_friction(input.load_n);
        let tau_load = input.load_n / (self.k.ng * self.k.nj);
        let dt_s = c.dt_s;
        let brake = self
            .brake
            .as_mut()
            .map(|b| (b.step(!input.brake_set, dt_s), b.holding_torque_n_m()));
        match brake {
            None if input.brake_set => {
                // the ideal brake: the shaft is held at once and without limit
                self.x[state::I_A] = self.stalled_current(c, rate_cmd, input.powered);
                self.hold_train(input.load_n);
                StepKind::Held
            }
            Some((span, holding)) if !span.released_throughout() => {
                let frictions = FineFriction {
                    released: f,
                    engaged: f.plus(holding),
                    brake: Some(span),
                };
                if span.engaged_throughout()
                    && self.holds(c, &frictions.engaged, rate_cmd, input.powered, tau_load)
                {
                    self.x[state::I_A] = self.stalled_current(c, rate_cmd, input.powered);
                    self.hold_train(input.load_n);
                    StepKind::Held
                } else {
                    // slipping, or the brake lets go or catches within the step
                    self.step_fine(c, rate_cmd, input, &frictions);
                    StepKind::Fine
                }
            }
            _ => self.step_released(c, rate_cmd, dv, input, &f, tau_load),
        }
    }

    /// A step with the brake released throughout.
    fn step_released(
        &mut self,
        c: &mut StepCache,
        rate_cmd: f64,
        dv: f64,
        input: &JackInput,
        f: &DirectionalFriction,
        tau_load: f64,
    ) -> StepKind {
        let frictions = FineFriction {
            released: *f,
            engaged: *f,
            brake: None,
        };
        if self.friction && self.holds(c, f, rate_cmd, input.powered, tau_load) {
            // static friction holds the shaft all step (the stalled current is monotonic)
            self.x[state::I_A] = self.stalled_current(c, rate_cmd, input.powered);
            self.hold_train(input.load_n);
            StepKind::Held
        } else if input.powered
            && self.jam_xo_m.is_none()
            && self.coarse_allowed(f, input.load_n, dv)
        {
            let saved = self.x;
            let dir = self.friction_direction(f, input.load_n).unwrap_or(0.0);
            let friction_n_m = if self.friction {
                -f.running_for(dir) * dir
            } else {
                0.0
            };
            c.coarse.set_state(self.x);
            c.coarse
                .step_with_motor_torque(rate_cmd, input.load_n, friction_n_m);
            let next = c.coarse.state();
            if self.coarse_accepted(c.dt_s, dir, &saved, &next) {
                self.x = next;
                StepKind::Exact
            } else {
                self.step_fine(c, rate_cmd, input, &frictions);
                StepKind::Fine
            }
        } else {
            self.step_fine(c, rate_cmd, input, &frictions);
            StepKind::Fine
        }
    }

    /// The friction on the motor shaft under the axial load `load_n`: Table 2's T_f (ideal,
    /// when on), or the drivetrain's losses plus the motor's own friction (realistic).
    fn shaft_friction(&self, load_n: f64) -> DirectionalFriction {
        match &self.losses {
            Some(l) => l
                .at_motor(load_n / (self.k.ng * self.k.nj))
                .plus(self.motor.friction_n_m),
            None if self.friction => DirectionalFriction::constant(self.k.tf),
            None => DirectionalFriction::NONE,
        }
    }

    /// Whether friction `f` holds the resting shaft all step: at rest, and the quasi-static
    /// torque `Kt·Ia + τ_load` below break-away at the start and at the end (the stalled
    /// current is monotonic).
    fn holds(
        &self,
        c: &StepCache,
        f: &DirectionalFriction,
        rate_cmd: f64,
        powered: bool,
        tau_load: f64,
    ) -> bool {
        let t0 = self.k.kt * self.x[state::I_A] + tau_load;
        let t1 = self.k.kt * self.stalled_current(c, rate_cmd, powered) + tau_load;
        self.x[state::OMEGA_M].abs() <= f.max_breakaway() * c.fine_h_s / self.k.je
            && t0.abs() <= f.breakaway_for(t0)
            && t1.abs() <= f.breakaway_for(t1)
    }

    /// The direction of motion a whole step's Coulomb friction opposes: the speed's sign when
    /// the shaft turns (faster than [`TURNING_RAD_PER_S`], below which the torsional ripple
    /// could fake it), else the sign of the quasi-static torque `Kt·Ia + F/(Ng·Nj)` when that
    /// exceeds break-away. `None`: static friction may hold the shaft.
    fn friction_direction(&self, f: &DirectionalFriction, load_n: f64) -> Option<f64> {
        let w0 = self.x[state::OMEGA_M];
        let torque = self.k.kt * self.x[state::I_A] + load_n / (self.k.ng * self.k.nj);
        if w0.abs() > TURNING_RAD_PER_S {
            Some(w0.signum())
        } else if torque.abs() > f.breakaway_for(torque) {
            Some(torque.signum())
        } else {
            None
        }
    }

    fn coarse_allowed(&self, f: &DirectionalFriction, load_n: f64, dv: f64) -> bool {
        let i_margin = 0.6 * self.current_limit_a;
        // a command change whose asymptotic current change is under a quarter of the limit
        let dv_max =
            0.25 * self.current_limit_a * self.k.ra / (self.k.ka * self.k.dac_rad_per_s_per_v);
        let xo = self.x[state::X_O];
        let near_stop = xo > self.limits.stop_max - 1e-3 || xo < self.limits.stop_min + 1e-3;
        (!self.friction || self.friction_direction(f, load_n).is_some())
            && self.x[state::I_A].abs() < i_margin
            && dv < dv_max
            && !near_stop
    }

    /// Whether a whole exact step is consistent with its constant friction torque: the mean
    /// shaft speed over the step runs the way the friction assumed, and the end speed does not
    /// run the other way by more than the torsional modes' ringing ([`RINGING_RAD_PER_S`]; the
    /// article's 208 and 660 Hz modes are undamped, so a slow creep carries their ripple).
    fn coarse_accepted(&self, dt_s: f64, dir: f64, before: &[f64; 7], after: &[f64; 7]) -> bool {
        let xo = after[state::X_O];
        let friction_ok = !self.friction || {
            let mean = (after[state::THETA_M] - before[state::THETA_M]) / dt_s;
            let w1 = after[state::OMEGA_M];
            mean * dir > MIN_EXACT_SPEED_RAD_PER_S
                && (w1 * dir > 0.0 || w1.abs() < RINGING_RAD_PER_S)
        };
        friction_ok
            && after[state::I_A].abs() < 0.6 * self.current_limit_a
            && xo < self.limits.stop_max
            && xo > self.limits.stop_min
    }

    fn step_fine(
        &mut self,
        c: &mut StepCache,
        rate_cmd: f64,
        input: &JackInput,
        frictions: &FineFriction,
    ) {
        let fine = &mut c.fine;
        fine.set_state(self.x);
        let zero_current_cmd = self.k.kb / self.k.ka + self.k.kr;
        for k in 0..c.n_fine {
            let u = if input.powered {
                rate_cmd
            } else {
                // an unpowered amplifier drives no current: Va = Kb·ω
                fine.omega_m_rad_per_s() * zero_current_cmd
            };
            if self.friction {
                let mid_s = (k as f64 + 0.5) * c.fine_h_s;
                let engaged = frictions.brake.is_some_and(|b| b.engaged_at(mid_s));
                let f = if engaged {
                    &frictions.engaged
                } else {
                    &frictions.released
                };
                fine.step_with_friction(u, input.load_n, f);
            } else {
                fine.step(u, input.load_n);
            }
            let mut s = fine.state();
            let mut clamped = false;
            if !input.powered {
                // open-circuit amplifier: no winding current
                s[state::I_A] = 0.0;
                clamped = true;
            }
            if let Some(xj) = self.jam_xo_m {
                s[state::X_O] = xj;
                s[state::OMEGA_O] = 0.0;
                clamped = true;
            } else if s[state::X_O] > self.limits.stop_max {
                s[state::X_O] = self.limits.stop_max;
                s[state::OMEGA_O] = s[state::OMEGA_O].min(0.0);
                clamped = true;
            } else if s[state::X_O] < self.limits.stop_min {
                s[state::X_O] = self.limits.stop_min;
                s[state::OMEGA_O] = s[state::OMEGA_O].max(0.0);
                clamped = true;
            }
            if clamped {
                fine.set_state(s);
            }
        }
        self.x = fine.state();
    }

    fn step_broken(&mut self, c: &StepCache, v: f64, input: &JackInput) -> StepKind {
        let mut m = self.broken.unwrap_or(MotorState {
            angle_rad: self.x[state::THETA_M],
            speed_rad_per_s: self.x[state::OMEGA_M],
            current_a: self.x[state::I_A],
        });
        let (brake_set, brake_holding_n_m) = match self.brake.as_mut() {
            Some(b) => {
                let span = b.step(!input.brake_set, c.dt_s);
                (span.engaged_at(0.5 * c.dt_s), b.holding_torque_n_m())
            }
            None => (input.brake_set, f64::INFINITY),
        };
        let drive = MotorDrive {
            command_v: v,
            powered: input.powered,
            brake_set,
            brake_holding_n_m,
            external_n_m: 0.0,
        };
        for _ in 0..c.n_fine {
            m.step(&self.motor, &drive, c.fine_h_s, c.motor_decay);
        }
        self.broken = Some(m);
        self.x[state::THETA_M] = m.angle_rad;
        self.x[state::OMEGA_M] = m.speed_rad_per_s;
        self.x[state::I_A] = m.current_a;
        self.x[state::OMEGA_C] = 0.0;
        match self.losses {
            // the decoupled jackscrew side against its own losses
            Some(l) if self.jam_xo_m.is_none() => self.step_decoupled_jackscrew(c, &l, input),
            // the ideal jack's worm gear is taken as self-locking: the travel is held
            _ => self.x[state::OMEGA_O] = 0.0,
        }
        StepKind::Broken
    }

    /// The jackscrew side alone (coupling broken): the moving mass of eq. 15,
    /// `Nj²·Jj + Ms`, under the load, the worm's and ball screw's friction (self-locking if the
    /// break-away back-driving efficiency is ≤ 0) and the viscous drag, against the end stops.
    fn step_decoupled_jackscrew(&mut self, c: &StepCache, losses: &Losses, input: &JackInput) {
        let nj = self.k.nj;
        let f = losses.at_jackscrew(input.load_n, nj);
        let damping = losses.viscous_at_jackscrew(nj);
        let mass = nj * nj * self.params.drivetrain.jackscrew_inertia_kg_m2
            + self.params.moving_mass_kg(self.axis);
        let inv_mass = 1.0 / mass;
        let (mut xo, mut vo) = (self.x[state::X_O], self.x[state::OMEGA_O]);
        for _ in 0..c.n_fine {
            vo = stick_slip_step(vo, input.load_n - damping * vo, &f, inv_mass, c.fine_h_s);
            xo += c.fine_h_s * vo;
            if xo > self.limits.stop_max || xo < self.limits.stop_min {
                xo = xo.clamp(self.limits.stop_min, self.limits.stop_max);
                vo = 0.0;
            }
        }
        self.x[state::X_O] = xo;
        self.x[state::OMEGA_O] = vo;
        self.x[state::THETA_C] = nj * xo;
    }

    /// Travel xo \[m\].
    pub fn position_m(&self) -> f64 {
        self.x[state::X_O]
    }

    /// Travel speed ωo [m/s].
    pub fn speed_m_per_s(&self) -> f64 {
        self.x[state::OMEGA_O]
    }

    /// Motor speed ωm [rad/s].
    pub fn motor_speed_rad_per_s(&self) -> f64 {
        self.x[state::OMEGA_M]
    }

    /// Armature current Ia \[A\].
    pub fn current_a(&self) -> f64 {
        self.x[state::I_A]
    }

    /// The seven states of eq. 23a.
    pub fn state(&self) -> [f64; 7] {
        self.x
    }

    /// Force of the jackscrew spring on the moving mass, Nj·Kj·(θc − Nj·xo) \[N\].
    pub fn spring_force_n(&self) -> f64 {
        self.k.nj * self.k.kj * (self.x[state::THETA_C] - self.k.nj * self.x[state::X_O])
    }

    /// The treatment the last step took.
    pub fn last_step_kind(&self) -> StepKind {
        self.last_kind
    }

    /// The jack's switch and stop positions \[m\].
    pub fn limits(&self) -> &AxisLimits {
        &self.limits
    }

    /// The axis the jack belongs to.
    pub fn axis(&self) -> Axis {
        self.axis
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::assembly::config::AssemblyParams;

    fn jack(axis: Axis, friction: bool) -> Jack {
        let p = Params::article();
        let mut a = AssemblyParams::builtin();
        a.load.motor_friction = friction;
        let m = MotorConsts::new(&p, &a);
        let l = AxisLimits::beyond_soft(-0.1143, 0.10668, &a.limits.jack);
        Jack::new(&p, axis, m, l, a.simulation.jack_substep_s)
    }

    fn run(j: &mut Jack, input: &JackInput, steps: usize) -> Vec<StepKind> {
        (0..steps)
            .filter_map(|_| j.step(0.02, input).ok())
            .collect()
    }

    fn moving(v: f64) -> JackInput {
        JackInput {
            command_v: v,
            powered: true,
            ..JackInput::default()
        }
    }

    #[test]
    fn without_friction_a_whole_step_is_the_article_drive() {
        let p = Params::article();
        let mut j = jack(Axis::Z, false);
        let mut d = Drive::article(&p, Axis::Z, 0.001).unwrap_or_else(|e| panic!("{e}"));
        let mut kinds = Vec::new();
        for k in 0..100 {
            // slow ramps; the 0.3 V drop at k = 50 is a small change, the start from 0 a large one
            let v = if k < 50 { 0.3 + 0.01 * k as f64 } else { 0.5 };
            let input = JackInput {
                load_n: -20_000.0,
                ..moving(v)
            };
            kinds.extend(j.step(0.02, &input).ok());
            for _ in 0..20 {
                d.step_dac(v, -20_000.0);
            }
        }
        // only the start from rest is refined (sampled amplifier, 0.5 ms), the rest is exact
        assert!(
            kinds.iter().filter(|k| **k == StepKind::Exact).count() >= 98,
            "{kinds:?}"
        );
        let err = (j.position_m() - d.xo_m()).abs();
        assert!(
            err < 1e-6 * d.xo_m().abs(),
            "{} vs {}: {err}",
            j.position_m(),
            d.xo_m()
        );
    }

    #[test]
    fn full_linear_speed_fits_ten_volts() {
        let p = Params::article();
        let mut j = jack(Axis::Y, true);
        // 8.1 V reaches Table 1's 0.00127 m/s against friction
        run(&mut j, &moving(8.1), 100);
        assert!(
            j.speed_m_per_s() > p.positioner.linear_speed_m_per_s,
            "{}",
            j.speed_m_per_s()
        );
        assert_eq!(j.last_step_kind(), StepKind::Exact);
    }

    #[test]
    fn friction_holds_at_rest_and_breaks_away() {
        let mut j = jack(Axis::Z, true);
        j.set_at_rest(0.0, -30_000.0);
        let rest = JackInput {
            load_n: -30_000.0,
            ..moving(0.0)
        };
        // 30 kN at the jack is 0.112 N m at the motor, above T_f = 0.1 N m: with no command the
        // rate loop only answers speed, so the motor creeps back at the speed where its current
        // makes up the difference, 0.012 N m·Ra/(Kt·(Kb + Ka·Kr)) = 0.069 rad/s on average (the
        // lightly damped torsional modes of eq. 24 ring on top of it), in exact steps
        run(&mut j, &rest, 25);
        let x0 = j.position_m();
        let kinds = run(&mut j, &rest, 50);
        let exact = kinds.iter().filter(|k| **k == StepKind::Exact).count();
        assert!(exact >= 45, "{kinds:?}");
        let creep = (j.position_m() - x0) / 1.0 * Params::article().motor_rad_per_m();
        assert!(creep < -0.035 && creep > -0.14, "mean creep {creep} rad/s");
        // below T_f (25 kN = 0.093 N m) friction holds it
        let light = JackInput {
            load_n: -25_000.0,
            ..moving(0.0)
        };
        let kinds = run(&mut j, &light, 10);
        assert_eq!(kinds.last(), Some(&StepKind::Held), "{kinds:?}");
        let x_held = j.position_m();
        run(&mut j, &light, 10);
        assert!((j.position_m() - x_held).abs() < 1e-12);
        let kinds = run(
            &mut j,
            &JackInput {
                load_n: -30_000.0,
                ..moving(2.0)
            },
            50,
        );
        assert!(j.speed_m_per_s() > 2.0e-4, "{}", j.speed_m_per_s());
        assert_eq!(kinds.last(), Some(&StepKind::Exact));
        // stop again: friction brings it to rest and holds it
        let kinds = run(&mut j, &light, 25);
        assert_eq!(kinds.last(), Some(&StepKind::Held), "{kinds:?}");
    }

    #[test]
    fn fine_sub_step_is_converged() {
        // a start/stop cycle with friction at the default fine step against one 10x finer
        let p = Params::article();
        let a = AssemblyParams::builtin();
        let m = MotorConsts::new(&p, &a);
        let l = AxisLimits::beyond_soft(-0.1143, 0.10668, &a.limits.jack);
        let h = a.simulation.jack_substep_s;
        let mut coarse = Jack::new(&p, Axis::Z, m, l, h);
        let mut fine = Jack::new(&p, Axis::Z, m, l, h / 10.0);
        for k in 0..150 {
            let v = match k {
                0..=9 => 0.0,
                10..=12 => 2.8 * (k - 9) as f64,
                13..=80 => 8.0,
                81..=83 => 8.0 - 2.8 * (k - 80) as f64,
                _ => 0.0,
            };
            let input = JackInput {
                load_n: -30_000.0,
                ..moving(v)
            };
            let _ = coarse.step(0.02, &input);
            let _ = fine.step(0.02, &input);
        }
        let travel = fine.position_m();
        let err = (coarse.position_m() - travel).abs();
        assert!(travel > 0.05e-3, "{travel}");
        assert!(err < 1e-3 * travel, "fine step error {err} m of {travel} m");
    }

    #[test]
    fn end_stop_holds_and_current_is_limited() {
        let mut j = jack(Axis::Z, true);
        j.set_at_rest(0.10668, -35_000.0);
        let push = JackInput {
            load_n: -35_000.0,
            ..moving(8.0)
        };
        let mut peak: f64 = 0.0;
        for _ in 0..700 {
            let _ = j.step(0.02, &push);
            peak = peak.max(j.current_a().abs());
            assert!(j.position_m() <= j.limits().stop_max + 1e-12);
        }
        assert!(
            (j.position_m() - j.limits().stop_max).abs() < 1e-6,
            "{}",
            j.position_m()
        );
        // the drive's limit is a band on Va (Kb·ω ± Ra·Imax): the current overshoots it by a
        // few per cent while the train rings against the stop
        assert!(peak <= 1.03 * 11.76 && peak > 11.0, "{peak}");
    }

    #[test]
    fn jam_freezes_travel_and_stalls_the_motor() {
        let mut j = jack(Axis::Y, true);
        run(&mut j, &moving(4.0), 50);
        let x0 = j.position_m();
        run(
            &mut j,
            &JackInput {
                jam: true,
                ..moving(4.0)
            },
            100,
        );
        assert!((j.position_m() - x0).abs() < 1e-12);
        assert!(
            j.motor_speed_rad_per_s().abs() < 1.0,
            "{}",
            j.motor_speed_rad_per_s()
        );
        assert!(j.current_a() > 11.0, "{}", j.current_a());
        run(&mut j, &moving(4.0), 50);
        assert!(
            j.position_m() > x0 + 1e-5,
            "moves again after the jam clears"
        );
    }

    #[test]
    fn broken_coupling_spins_the_motor_and_not_the_jack() {
        let mut j = jack(Axis::X, true);
        let x0 = j.position_m();
        run(
            &mut j,
            &JackInput {
                broken_coupling: true,
                ..moving(3.0)
            },
            50,
        );
        assert_eq!(j.position_m(), x0);
        assert!(
            j.motor_speed_rad_per_s() > 100.0,
            "{}",
            j.motor_speed_rad_per_s()
        );
        assert!(
            j.current_a().abs() < 0.5,
            "free motor draws little current: {}",
            j.current_a()
        );
        run(&mut j, &moving(3.0), 50);
        assert!(j.position_m() > x0 + 1e-5);
    }

    #[test]
    fn unpowered_jack_falls_under_gravity_unless_braked() {
        let load = -35_000.0;
        let mut j = jack(Axis::Z, true);
        j.set_at_rest(0.0, load);
        let off = JackInput {
            powered: false,
            load_n: load,
            ..JackInput::default()
        };
        run(
            &mut j,
            &JackInput {
                brake_set: true,
                ..off
            },
            50,
        );
        assert!(j.position_m().abs() < 1e-8, "{}", j.position_m());
        run(&mut j, &off, 50);
        assert!(j.position_m() < -1e-4, "back-driven: {}", j.position_m());
        assert_eq!(j.current_a(), 0.0);
    }

    // ---- the realistic drivetrain ------------------------------------------------------

    use crate::assembly::drivetrain::DrivetrainParams;

    /// A z jack of the realistic profile with drivetrain `d`, nominal spread, its viscous drag
    /// in its own parameters as the assembly builds it.
    fn realistic_jack(d: &DrivetrainParams) -> Jack {
        let mut p = Params::article();
        let a = AssemblyParams::builtin();
        let losses = Losses::new(d, 1.0, 1.0, p.drivetrain.gear_ratio);
        p.motor.viscous_damping_n_m_s_per_rad += losses.viscous_at_motor();
        let m = MotorConsts::new(&p, &a);
        let l = AxisLimits::beyond_soft(-0.1143, 0.10668, &a.limits.jack);
        Jack::new(&p, Axis::Z, m, l, a.simulation.jack_substep_s)
            .with_realism(losses, a.realistic.brakes)
    }

    fn builtin_drivetrain() -> DrivetrainParams {
        AssemblyParams::builtin().realistic.drivetrain
    }

    /// A two-start worm of 15° lead on a smoother mesh: back-drivable at rest and moving.
    fn back_drivable() -> DrivetrainParams {
        DrivetrainParams {
            worm_lead_angle_deg: 15.0,
            worm_friction_running: 0.05,
            worm_friction_breakaway: 0.07,
            ..builtin_drivetrain()
        }
    }

    /// Unpowered, brake coil on (released after its delay), under `load_n`.
    fn unpowered(load_n: f64, broken_coupling: bool) -> JackInput {
        JackInput {
            powered: false,
            brake_set: false,
            load_n,
            broken_coupling,
            ..JackInput::default()
        }
    }

    #[test]
    fn a_self_locking_jack_holds_full_load_unpowered_with_its_brake_released() {
        let d = builtin_drivetrain();
        let losses = Losses::new(&d, 1.0, 1.0, 16.0);
        assert!(
            losses.motor_side().1.self_locking(),
            "the built-in worm locks at rest"
        );
        assert!(!losses.motor_side().0.self_locking(), "but not once moving");
        // full load: weight and ice of Table 1 at zenith, a third on each z jack, and twice
        // that to show the lock does not depend on the size of the load
        let p = Params::article();
        let full = -(p.positioner.gravity_load_n + p.positioner.ice_load_n) / 3.0;
        for load in [full, 2.0 * full] {
            for broken in [false, true] {
                let mut j = realistic_jack(&d);
                j.set_at_rest(0.01, load);
                j.settle_brake(false);
                let x0 = j.position_m();
                run(&mut j, &unpowered(load, broken), 3000); // 60 s
                let moved = (j.position_m() - x0).abs();
                assert!(
                    moved < 1e-9,
                    "load {load} N, broken {broken}: moved {moved} m"
                );
            }
        }
    }

    #[test]
    fn a_back_drivable_jack_creeps_at_the_rate_its_numbers_give() {
        let d = back_drivable();
        let p = Params::article();
        let k = DriveConstants::new(&p);
        let losses = Losses::new(&d, 1.0, 1.0, k.ng);
        assert!(!losses.motor_side().1.self_locking());
        // coupled, unpowered, brake released: the shaft runs back at the speed where the
        // viscous drag takes what the load's torque leaves over the running friction
        let load = -100_000.0;
        let tau = load / (k.ng * k.nj);
        let f = losses.at_motor(tau).plus(k.tf);
        let damping = k.dm + losses.viscous_at_motor();
        let omega = -(tau.abs() - f.running_for(-1.0)) / damping;
        let expect = omega / (k.ng * k.nj);
        assert!(expect < -1e-5, "it does creep: {expect} m/s");
        let mut j = realistic_jack(&d);
        j.set_at_rest(0.05, load);
        j.settle_brake(false);
        run(&mut j, &unpowered(load, false), 1500); // 30 s: ten time constants
        let x0 = j.position_m();
        run(&mut j, &unpowered(load, false), 250);
        let rate = (j.position_m() - x0) / 5.0;
        assert!(
            (rate - expect).abs() < 0.01 * expect.abs(),
            "coupled: {rate} m/s vs {expect} m/s"
        );
        // the decoupled jackscrew side alone: worm and ball screw against the load, viscous
        // drag at the worm shaft, no motor friction (a smaller load: it runs much faster)
        let load = -20_000.0;
        let fj = losses.at_jackscrew(load, k.nj);
        let expect = -(load.abs() - fj.running_for(-1.0)) / losses.viscous_at_jackscrew(k.nj);
        let mut j = realistic_jack(&d);
        j.set_at_rest(0.05, load);
        run(&mut j, &unpowered(load, true), 500);
        let x0 = j.position_m();
        run(&mut j, &unpowered(load, true), 250);
        let rate = (j.position_m() - x0) / 5.0;
        assert!(
            (rate - expect).abs() < 0.01 * expect.abs(),
            "decoupled: {rate} m/s vs {expect} m/s"
        );
    }

    #[test]
    fn a_coupling_broken_while_moving_lets_the_built_in_worm_run_away_under_load() {
        // The built-in worm locks at rest (the test above, broken coupling included) but not
        // once sliding: a coupling that breaks while the jack moves with its load leaves the
        // jackscrew side driven by the load, at the rate where the worm shaft's viscous drag
        // takes what the load leaves over the running friction. No brake acts on it (the
        // motor's is on the far side of the coupling): the realistic fault-broken-coupling
        // scenario's jack keeps moving after the trip for this reason.
        let d = builtin_drivetrain();
        let p = Params::article();
        let k = DriveConstants::new(&p);
        let losses = Losses::new(&d, 1.0, 1.0, k.ng);
        // half a z jack's share of Table 1's weight and ice at zenith (the worm's no-load drag
        // alone is 6.7 kN at the travel, so a light load stops even a sliding jackscrew)
        let load = -50_000.0;
        let fj = losses.at_jackscrew(load, k.nj);
        let expect = -(load.abs() - fj.running_for(-1.0)) / losses.viscous_at_jackscrew(k.nj);
        assert!(expect < -1e-4, "it does run away: {expect} m/s");
        let mut j = realistic_jack(&d);
        j.set_at_rest(0.09, load);
        j.settle_brake(false);
        // driven down with the load at a tenth of full speed, then the coupling breaks
        let driven = JackInput {
            load_n: load,
            ..moving(-0.7)
        };
        run(&mut j, &driven, 100);
        assert!(j.speed_m_per_s() < -1e-5, "moving: {}", j.speed_m_per_s());
        let broken = JackInput {
            powered: false,
            brake_set: true,
            broken_coupling: true,
            ..driven
        };
        run(&mut j, &broken, 500); // 10 s: fifteen time constants of mass over drag
        let x0 = j.position_m();
        run(&mut j, &broken, 50);
        let rate = (j.position_m() - x0) / 1.0;
        assert!(
            (rate - expect).abs() < 0.01 * expect.abs(),
            "decoupled while moving: {rate} m/s vs {expect} m/s"
        );
        // broken at rest instead, the same jack holds
        let mut j = realistic_jack(&d);
        j.set_at_rest(0.09, load);
        let x0 = j.position_m();
        run(&mut j, &broken, 150);
        assert!((j.position_m() - x0).abs() < 1e-9, "at rest it locks");
    }

    #[test]
    fn break_away_is_above_running_friction() {
        // a torque between running and break-away friction: at rest it holds, moving it keeps
        // sliding. Powered with a zero rate command the rate loop would hold it anyway, so the
        // jack is unpowered and driven by its load alone.
        let d = back_drivable();
        let p = Params::article();
        let k = DriveConstants::new(&p);
        let losses = Losses::new(&d, 1.0, 1.0, k.ng);
        // the load whose torque lies midway between the running and the break-away friction
        // in the overhauling direction (both grow with the load: solve for it)
        let (run_e, brk_e) = losses.motor_side();
        let drag_run = d.no_load_torque_running_n_m / k.ng + k.tf;
        let drag_brk = d.no_load_torque_breakaway_n_m / k.ng + k.tf;
        // overhauling: |τ| ≥ (1 − η_b)|τ| + drag  ⇔  |τ| ≥ drag/η_b
        let tau_run = drag_run / run_e.back_driving;
        let tau_brk = drag_brk / brk_e.back_driving;
        assert!(tau_brk > 1.2 * tau_run, "{tau_run} {tau_brk}");
        let tau = 0.5 * (tau_run + tau_brk);
        let load = -tau * k.ng * k.nj;
        let mut j = realistic_jack(&d);
        j.set_at_rest(0.0, load);
        j.settle_brake(false);
        run(&mut j, &unpowered(load, false), 500);
        assert!(
            j.position_m().abs() < 1e-9,
            "held at rest: {}",
            j.position_m()
        );
        // set it moving (a larger load for a moment), then back: it keeps going
        run(&mut j, &unpowered(2.0 * load, false), 100);
        let v0 = j.speed_m_per_s();
        assert!(v0 < -1e-6, "{v0}");
        run(&mut j, &unpowered(load, false), 500);
        assert!(
            j.speed_m_per_s() < 0.1 * v0,
            "still sliding: {} m/s",
            j.speed_m_per_s()
        );
    }

    #[test]
    fn the_brake_lets_go_after_its_delay_and_slips_above_its_holding_torque() {
        let d = builtin_drivetrain();
        let mut j = realistic_jack(&d);
        j.set_at_rest(0.0, 0.0);
        let drive = JackInput {
            brake_set: false,
            ..moving(2.0)
        };
        // 2 V: the stalled current 0.45·2·47.12/2.48 = 17 A is limited to 11.76 A, 10 N m:
        // more than the 4.5 N m brake, so the motor turns even before the brake lets go
        let kinds = run(&mut j, &drive, 1);
        assert_eq!(kinds, vec![StepKind::Fine]);
        assert!(
            j.motor_speed_rad_per_s() > 1.0,
            "slips: {}",
            j.motor_speed_rad_per_s()
        );
        // a command the brake holds: 0.3 V, 2.6 N m stalled
        let mut j = realistic_jack(&d);
        j.set_at_rest(0.0, 0.0);
        let gentle = JackInput {
            brake_set: false,
            ..moving(0.3)
        };
        run(&mut j, &gentle, 2);
        assert_eq!(j.position_m(), 0.0, "held for the 50 ms release delay");
        run(&mut j, &gentle, 5);
        assert!(
            j.position_m() > 1e-7,
            "moves once released: {}",
            j.position_m()
        );
        assert!(j.brake().is_some_and(|b| !b.engaged()));
    }
}
