//! The six-jack subreflector positioner and its rotation axis: everything physical around the
//! article's single-jack drive model.
//!
//! [`Assembly`] carries the subreflector on six jack drives (x; y1, y2; z1, z2, z3), each the
//! article's closed rate-loop drive ([`crate::drive::Drive`]) with the load of its share of the
//! 106 kN weight along its axis at the current elevation ([`gravity`]), and the physical
//! non-linearities the article leaves out (motor static friction, current limit, end stops;
//! [`jack`]). It adds the rotation axis with its two anti-backlash drives ([`rotation`]), the
//! structural deformation that moves the best focus with elevation ([`deformation`]), the
//! position transducers ([`transducer`]), the limit switches and hard stops ([`limits`]), and
//! the physical faults ([`faults`]). The numbers the article does not give are in
//! `plant-sim/params/assembly.toml` ([`config`]), every one marked illustrative.
//!
//! # One step
//! The cabinet sets the [`AssemblyInputs`] (8 DAC commands, enables, brake releases, the true
//! elevation), then calls [`Assembly::step`], which advances ALL physics by `dt` (normally the
//! 20 ms scan) under the active faults ([`Assembly::set_fault`]). It then reads [`Assembly::sample_sensors`]
//! (transducers, switches, drive-ready, e-stop, home) for the next scan.
//!
//! # Channel numbering
//! As in `firmware::image`: jacks `x, y1, y2, z1, z2, z3` = 0..6; sensor channel 6 is the
//! rotation encoder; drives 6 and 7 are rotation A and B; limit axis 6 is the rotation axis.
//!
//! # DAC scaling
//! A DAC volt is `dac_rad_per_s_per_v` = 47.12 rad/s of rate-loop input (article.toml `[hil]`,
//! the resolver scale). With the article's rate-loop DC gain of 0.90, a jack at Table 1's full
//! linear speed 0.00127 m/s (340.5 rad/s at the motor) needs 8.0 V, and the rotation axis at
//! 4 deg/s about 6.6 V: both inside ±10 V.

pub mod config;
pub mod deformation;
pub mod faults;
pub mod gravity;
pub mod jack;
pub mod limits;
pub mod motor;
pub mod rotation;
pub mod transducer;

use rand::SeedableRng;
use rand_pcg::Pcg64Mcg;

pub use config::{AssemblyParams, AssemblyParamsError, ASSEMBLY_TOML};
pub use deformation::{BestFocus, OffsetPoint};
pub use faults::{Fault, FaultError, FaultSet};
pub use jack::{Jack, JackInput, StepKind};
pub use limits::{AxisLimits, LimitSwitch, LimitSwitches};
pub use rotation::{RotationAxis, RotationDriveInput};

use crate::drive::DriveError;
use crate::params::{Axis, Params};
use gravity::JACK_AXIS;
use motor::MotorConsts;
use transducer::{Transducer, TransducerFaults};

/// Number of jacks.
pub const JACKS: usize = 6;
/// Number of drives: six jacks, rotation A, rotation B.
pub const DRIVES: usize = 8;
/// Drive index of rotation drive A.
pub const ROTATION_A: usize = 6;
/// Drive index of rotation drive B.
pub const ROTATION_B: usize = 7;
/// Number of axes with limit switches: six jacks and the rotation axis (6).
pub const LIMIT_AXES: usize = 7;
/// Limit axis and sensor channel of the rotation axis.
pub const ROTATION_AXIS: usize = 6;
/// Number of sensor channels: six transducers and the rotation encoder (6).
pub const SENSOR_CHANNELS: usize = 7;

/// What the cabinet applies to the plant for one step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AssemblyInputs {
    /// DAC commands [V]: six jacks, rotation A, rotation B (clamped to ±10 V).
    pub command_v: [f64; DRIVES],
    /// Drive enables (bit i = drive i enabled).
    pub enables: u8,
    /// Brake releases (bit i = brake of drive i released; clear = brake set).
    pub brakes_released: u8,
    /// True antenna elevation [deg] (0..=90).
    pub elevation_deg: f64,
}

impl Default for AssemblyInputs {
    /// Everything off: zero commands, drives disabled, brakes set, elevation 45 deg.
    fn default() -> Self {
        Self {
            command_v: [0.0; DRIVES],
            enables: 0,
            brakes_released: 0,
            elevation_deg: 45.0,
        }
    }
}

/// What the cabinet reads back from the field.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SensorSample {
    /// Jack transducer readings [m] (`None` = no valid reading).
    pub jack_m: [Option<f64>; JACKS],
    /// Rotation encoder reading [deg] (`None` = no valid reading).
    pub rotation_deg: Option<f64>,
    /// Limit switches per axis as their wires read (tripped, or an open wire).
    pub limits: [LimitSwitches; LIMIT_AXES],
    /// Drive ready per drive (bit i set = ready).
    pub drive_ready: u8,
    /// E-stop loop closed.
    pub estop_ok: bool,
    /// Rotation home switch actuated.
    pub rotation_home: bool,
}

/// The subreflector's pose from its jacks, in the convention of [`gravity`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    /// x [m]: the x jack.
    pub x_m: f64,
    /// y [m]: mean of y1 and y2.
    pub y_m: f64,
    /// z [m]: mean of z1, z2, z3.
    pub z_m: f64,
    /// y1 − y2 [m] (skew of the y pair).
    pub y_skew_m: f64,
    /// Largest minus smallest z jack [m] (tilt of the torus).
    pub z_skew_m: f64,
    /// Rotation about z [deg].
    pub rotation_deg: f64,
}

/// Why an assembly could not be built or an input was refused. Nothing changes when one is
/// returned.
#[derive(Clone, Debug, PartialEq)]
pub enum AssemblyError {
    /// The parameters are invalid.
    Params(AssemblyParamsError),
    /// A drive could not be discretized.
    Drive(DriveError),
    /// A fault was refused.
    Fault(FaultError),
    /// An input is not finite or out of range: its name.
    BadInput(&'static str),
    /// A channel number out of range.
    BadChannel(usize),
}

impl std::fmt::Display for AssemblyError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            AssemblyError::Params(e) => write!(f, "assembly parameters: {e}"),
            AssemblyError::Drive(e) => write!(f, "assembly drive: {e}"),
            AssemblyError::Fault(e) => write!(f, "assembly fault: {e}"),
            AssemblyError::BadInput(name) => {
                write!(f, "assembly input {name}: not finite or out of range")
            }
            AssemblyError::BadChannel(c) => write!(f, "assembly channel {c} does not exist"),
        }
    }
}

impl std::error::Error for AssemblyError {}

impl From<DriveError> for AssemblyError {
    fn from(e: DriveError) -> Self {
        AssemblyError::Drive(e)
    }
}

impl From<FaultError> for AssemblyError {
    fn from(e: FaultError) -> Self {
        AssemblyError::Fault(e)
    }
}

/// The six jacks, the rotation axis, sensors, switches and faults, advanced together.
#[derive(Clone, Debug)]
pub struct Assembly {
    article: Params,
    params: AssemblyParams,
    jacks: Vec<Jack>,
    rotation: RotationAxis,
    transducers: Vec<Transducer>,
    rng: Pcg64Mcg,
    faults: FaultSet,
    inputs: AssemblyInputs,
    time_s: f64,
    weight_n: f64,
    loads_n: [f64; JACKS],
    beyond_final: [bool; LIMIT_AXES],
    kind_counts: StepKindCounts,
}

/// How many jack steps took each treatment ([`StepKind`]) since the assembly was built: the
/// share of fine steps is what the plant's speed depends on.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct StepKindCounts {
    /// Shaft held (brake or static friction).
    pub held: u64,
    /// One exact ZOH step.
    pub exact: u64,
    /// Refined in fine sub-steps.
    pub fine: u64,
    /// Motor alone (broken coupling).
    pub broken: u64,
}

impl Assembly {
    /// An assembly of the article's drives with the given assembly parameters, every jack at
    /// rest at travel 0 under the load of the default elevation, rotation at 0 deg.
    pub fn new(article: &Params, params: &AssemblyParams) -> Result<Self, AssemblyError> {
        params.validate(article).map_err(AssemblyError::Params)?;
        let motor = MotorConsts::new(article, params);
        let pos = &article.positioner;
        let jacks: Vec<Jack> = JACK_AXIS
            .iter()
            .map(|&axis| {
                let (lo, hi) = match axis {
                    Axis::X => (pos.x_travel_min_m, pos.x_travel_max_m),
                    Axis::Y => (pos.y_travel_min_m, pos.y_travel_max_m),
                    Axis::Z => (pos.z_travel_min_m, pos.z_travel_max_m),
                };
                let limits = AxisLimits::beyond_soft(lo, hi, &params.limits.jack);
                Jack::new(
                    article,
                    axis,
                    motor,
                    limits,
                    params.simulation.jack_substep_s,
                )
            })
            .collect();
        for (i, j) in jacks.iter().enumerate() {
            j.limits().validate(&format!("jack {i}")).map_err(|e| {
                AssemblyError::Params(AssemblyParamsError {
                    key: "limits.jack".into(),
                    reason: e.to_string(),
                })
            })?;
        }
        let rot_limits = AxisLimits::beyond_soft(
            params.rotation.soft_min_deg,
            params.rotation.soft_max_deg,
            &params.limits.rotation,
        );
        let rotation = RotationAxis::new(
            &params.rotation,
            motor,
            pos.inertia_z_kg_m2,
            rot_limits,
            params.simulation.rotation_substep_s,
        );
        let mut transducers: Vec<Transducer> = (0..JACKS)
            .map(|_| Transducer::new(params.transducers.jack))
            .collect();
        transducers.push(Transducer::new(params.transducers.encoder));
        let weight_n = pos.gravity_load_n
            + if params.load.include_ice {
                pos.ice_load_n
            } else {
                0.0
            };
        let inputs = AssemblyInputs::default();
        let mut a = Self {
            article: article.clone(),
            params: params.clone(),
            jacks,
            rotation,
            transducers,
            rng: Pcg64Mcg::seed_from_u64(params.simulation.seed),
            faults: FaultSet::none(),
            inputs,
            time_s: 0.0,
            weight_n,
            loads_n: gravity::jack_loads_n(weight_n, inputs.elevation_deg),
            beyond_final: [false; LIMIT_AXES],
            kind_counts: StepKindCounts::default(),
        };
        a.place_jacks_m([0.0; JACKS]);
        Ok(a)
    }

    /// The article's drives with the built-in `assembly.toml`.
    pub fn builtin() -> Result<Self, AssemblyError> {
        Self::new(&Params::article(), &AssemblyParams::builtin())
    }

    /// The article parameters in use.
    pub fn article(&self) -> &Params {
        &self.article
    }

    /// The assembly parameters in use.
    pub fn params(&self) -> &AssemblyParams {
        &self.params
    }

    /// Sets the inputs for the following steps. Non-finite commands or an elevation outside
    /// 0..=90 deg are refused (nothing changes).
    pub fn set_inputs(&mut self, inputs: AssemblyInputs) -> Result<(), AssemblyError> {
        if inputs.command_v.iter().any(|v| !v.is_finite()) {
            return Err(AssemblyError::BadInput("command_v"));
        }
        if !(inputs.elevation_deg.is_finite() && (0.0..=90.0).contains(&inputs.elevation_deg)) {
            return Err(AssemblyError::BadInput("elevation_deg"));
        }
        self.inputs = inputs;
        self.loads_n = gravity::jack_loads_n(self.weight_n, inputs.elevation_deg);
        Ok(())
    }

    /// The inputs in force.
    pub fn inputs(&self) -> &AssemblyInputs {
        &self.inputs
    }

    /// Switches a fault on or off now.
    pub fn set_fault(&mut self, fault: Fault, active: bool) -> Result<(), AssemblyError> {
        self.faults.set(fault, active).map_err(AssemblyError::Fault)
    }

    /// The faults active now.
    pub fn faults(&self) -> &FaultSet {
        &self.faults
    }

    /// Simulation time [s].
    pub fn time_s(&self) -> f64 {
        self.time_s
    }

    /// Places every jack at rest at the given travels [m] under the current load, with its
    /// drive train at equilibrium (initial conditions).
    pub fn place_jacks_m(&mut self, travel_m: [f64; JACKS]) {
        for ((j, x), f) in self.jacks.iter_mut().zip(travel_m).zip(self.loads_n) {
            j.set_at_rest(x, f);
        }
    }

    /// Places the y and z jacks at the best focus of the current elevation and x at 0.
    pub fn place_at_best_focus(&mut self) {
        let (y, z) = self.best_focus_m();
        self.place_jacks_m([0.0, y, y, z, z, z]);
    }

    /// Places the rotation axis at rest at `angle_deg`.
    pub fn place_rotation_deg(&mut self, angle_deg: f64) {
        self.rotation.set_at_rest(angle_deg);
    }

    fn powered(&self, drive: usize) -> bool {
        let cut = self.faults.estop && self.params.load.estop_cuts_power;
        let enabled = self.inputs.enables & (1 << drive) != 0;
        let faulted = self.faults.drive_fault.get(drive).copied().unwrap_or(true);
        enabled && !faulted && !cut
    }

    fn brake_set(&self, drive: usize) -> bool {
        let cut = self.faults.estop && self.params.load.estop_cuts_power;
        self.inputs.brakes_released & (1 << drive) == 0 || cut
    }

    /// Advances all physics by `dt_s` (> 0, finite; normally the 20 ms scan) under the faults
    /// active now.
    pub fn step(&mut self, dt_s: f64) -> Result<(), AssemblyError> {
        if !(dt_s.is_finite() && dt_s > 0.0) {
            return Err(AssemblyError::BadInput("dt_s"));
        }
        for i in 0..JACKS {
            let input = JackInput {
                command_v: self.inputs.command_v.get(i).copied().unwrap_or(0.0),
                powered: self.powered(i),
                brake_set: self.brake_set(i),
                load_n: self.loads_n.get(i).copied().unwrap_or(0.0),
                jam: self.faults.jam.get(i).copied().unwrap_or(false),
                broken_coupling: self.faults.broken_coupling.get(i).copied().unwrap_or(false),
            };
            if let Some(j) = self.jacks.get_mut(i) {
                let c = &mut self.kind_counts;
                match j.step(dt_s, &input)? {
                    StepKind::Held => c.held += 1,
                    StepKind::Exact => c.exact += 1,
                    StepKind::Fine => c.fine += 1,
                    StepKind::Broken => c.broken += 1,
                }
            }
        }
        let rot = |a: &Self, d: usize| RotationDriveInput {
            command_v: a.inputs.command_v.get(d).copied().unwrap_or(0.0),
            powered: a.powered(d),
            brake_set: a.brake_set(d),
        };
        let rot_inputs = [rot(self, ROTATION_A), rot(self, ROTATION_B)];
        self.rotation.step(self.time_s, dt_s, &rot_inputs);
        self.time_s += dt_s;
        for (seen, (j, _)) in self.beyond_final.iter_mut().zip(self.jacks.iter().zip(0..)) {
            *seen |= j.limits().beyond_final(j.position_m());
        }
        if let Some(seen) = self.beyond_final.get_mut(ROTATION_AXIS) {
            *seen |= self
                .rotation
                .limits()
                .beyond_final(self.rotation.angle_deg());
        }
        Ok(())
    }

    /// Reads the transducers, switches and status signals as the cabinet's inputs see them now
    /// (draws transducer noise, so call it once per scan).
    pub fn sample_sensors(&mut self) -> SensorSample {
        let f = &self.faults;
        let tf = |c: usize| TransducerFaults {
            stuck: f.transducer_stuck.get(c).copied().unwrap_or(false),
            out_of_range: f.transducer_out_of_range.get(c).copied().unwrap_or(false),
            dead: f.transducer_dead.get(c).copied().unwrap_or(false),
        };
        let mut jack_m = [None; JACKS];
        let mut limits = [LimitSwitches::NONE; LIMIT_AXES];
        for (c, (j, t)) in self
            .jacks
            .iter()
            .zip(self.transducers.iter_mut())
            .enumerate()
        {
            if let Some(slot) = jack_m.get_mut(c) {
                *slot = t.sample(j.position_m(), tf(c), &mut self.rng);
            }
            if let Some(l) = limits.get_mut(c) {
                *l = j.limits().tripped(j.position_m());
            }
        }
        let angle = self.rotation.angle_deg();
        let rotation_deg = self
            .transducers
            .get_mut(ROTATION_AXIS)
            .and_then(|t| t.sample(angle, tf(ROTATION_AXIS), &mut self.rng));
        if let Some(l) = limits.get_mut(ROTATION_AXIS) {
            *l = self.rotation.limits().tripped(angle);
        }
        for ((l, open), broken) in limits
            .iter_mut()
            .zip(f.limit_failed_open)
            .zip(f.limit_wire_broken)
        {
            *l = l.as_read(open, broken);
        }
        let cut = f.estop && self.params.load.estop_cuts_power;
        let drive_ready = f
            .drive_fault
            .iter()
            .enumerate()
            .filter(|(_, faulted)| !**faulted && !cut)
            .fold(0u8, |bits, (i, _)| bits | (1 << i));
        SensorSample {
            jack_m,
            rotation_deg,
            limits,
            drive_ready,
            estop_ok: !f.estop,
            rotation_home: angle.abs() <= self.params.rotation.home_window_deg,
        }
    }

    /// True travel of every jack [m].
    pub fn jack_positions_m(&self) -> [f64; JACKS] {
        let mut x = [0.0; JACKS];
        for (x, j) in x.iter_mut().zip(&self.jacks) {
            *x = j.position_m();
        }
        x
    }

    /// True travel speed of every jack [m/s].
    pub fn jack_speeds_m_per_s(&self) -> [f64; JACKS] {
        let mut v = [0.0; JACKS];
        for (v, j) in v.iter_mut().zip(&self.jacks) {
            *v = j.speed_m_per_s();
        }
        v
    }

    /// One jack.
    pub fn jack(&self, i: usize) -> Option<&Jack> {
        self.jacks.get(i)
    }

    /// Axial gravity load on every jack at the current elevation [N].
    pub fn jack_loads_n(&self) -> [f64; JACKS] {
        self.loads_n
    }

    /// Armature current of every drive [A] (six jacks, rotation A, B).
    pub fn motor_currents_a(&self) -> [f64; DRIVES] {
        let mut i = [0.0; DRIVES];
        for (i, j) in i.iter_mut().zip(&self.jacks) {
            *i = j.current_a();
        }
        for (k, d) in [ROTATION_A, ROTATION_B].into_iter().enumerate() {
            if let (Some(slot), Some(m)) = (i.get_mut(d), self.rotation.drive(k)) {
                *slot = m.current_a;
            }
        }
        i
    }

    /// Motor speed of every drive [rad/s] (six jacks, rotation A, B).
    pub fn motor_speeds_rad_per_s(&self) -> [f64; DRIVES] {
        let mut w = [0.0; DRIVES];
        for (w, j) in w.iter_mut().zip(&self.jacks) {
            *w = j.motor_speed_rad_per_s();
        }
        for (k, d) in [ROTATION_A, ROTATION_B].into_iter().enumerate() {
            if let (Some(slot), Some(m)) = (w.get_mut(d), self.rotation.drive(k)) {
                *slot = m.speed_rad_per_s;
            }
        }
        w
    }

    /// The rotation axis.
    pub fn rotation(&self) -> &RotationAxis {
        &self.rotation
    }

    /// The pose from the true jack travels and ring angle.
    pub fn pose(&self) -> Pose {
        let [x, y1, y2, z1, z2, z3] = self.jack_positions_m();
        let zmax = z1.max(z2).max(z3);
        let zmin = z1.min(z2).min(z3);
        Pose {
            x_m: x,
            y_m: 0.5 * (y1 + y2),
            z_m: (z1 + z2 + z3) / 3.0,
            y_skew_m: y1 - y2,
            z_skew_m: zmax - zmin,
            rotation_deg: self.rotation.angle_deg(),
        }
    }

    /// The deformation model.
    pub fn best_focus(&self) -> &BestFocus {
        &self.params.deformation
    }

    /// True best focus `(y, z)` [m] at the current elevation.
    pub fn best_focus_m(&self) -> (f64, f64) {
        self.params.deformation.at(self.inputs.elevation_deg)
    }

    /// Focus error `(pose.y − best y, pose.z − best z)` [m] at the current elevation.
    pub fn focus_error_m(&self) -> (f64, f64) {
        let p = self.pose();
        let (y, z) = self.best_focus_m();
        (p.y_m - y, p.z_m - z)
    }

    /// The default offset table: the deformation model sampled at `points` elevations from
    /// `from_deg` to `to_deg` inclusive.
    pub fn offset_table(
        &self,
        from_deg: f64,
        to_deg: f64,
        points: usize,
    ) -> Result<Vec<OffsetPoint>, AssemblyError> {
        self.params
            .deformation
            .sample_table(from_deg, to_deg, points)
            .map_err(|_| AssemblyError::BadInput("offset table range"))
    }

    /// Switch and stop positions of a limit axis (jacks in m, rotation in deg).
    pub fn axis_limits(&self, axis: usize) -> Option<&AxisLimits> {
        if axis == ROTATION_AXIS {
            Some(self.rotation.limits())
        } else {
            self.jacks.get(axis).map(|j| j.limits())
        }
    }

    /// How many jack steps took each treatment so far.
    pub fn step_kind_counts(&self) -> StepKindCounts {
        self.kind_counts
    }

    /// Per limit axis: has it ever been past a final limit (checked after every step)?
    pub fn final_limit_violations(&self) -> [bool; LIMIT_AXES] {
        self.beyond_final
    }
}

#[cfg(test)]
mod tests;
