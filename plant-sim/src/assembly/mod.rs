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

pub mod brake;
pub mod config;
pub mod deformation;
pub mod drivetrain;
pub mod faults;
pub mod geometry;
pub mod gravity;
pub mod jack;
pub mod limits;
pub mod motor;
pub mod mount;
pub mod rotation;
pub mod spread;
pub mod statics;
pub mod survey;
pub mod transducer;
pub mod wind;

use rand::SeedableRng;
use rand_pcg::Pcg64Mcg;

pub use config::{AssemblyParams, AssemblyParamsError, PlantProfile, ASSEMBLY_TOML};
pub use deformation::{BestFocus, OffsetPoint};
pub use faults::{Fault, FaultError, FaultSet};
pub use jack::{Jack, JackInput, StepKind};
pub use limits::{AxisLimits, LimitSwitch, LimitSwitches};
pub use rotation::{RotationAxis, RotationDriveInput};

use crate::drive::DriveError;
use crate::optics::DefocusGain;
use crate::params::{Axis, Params};
use brake::Brake;
use drivetrain::Losses;
use geometry::StrutPose;
use gravity::JACK_AXIS;
use motor::MotorConsts;
use mount::{Conditions, Mount};
use spread::JackSpread;
use survey::SurveyError;
use transducer::{Transducer, TransducerFaults};

/// The seeded random streams of one plant, one per purpose, so that adding draws to one
/// (say, noise) never shifts another (say, the spread between the jacks).
pub mod streams {
    use rand::SeedableRng;
    use rand_pcg::Pcg64Mcg;

    /// Spread between the jacks.
    pub const SPREAD: u64 = 1;
    /// Wind gusts.
    pub const WIND: u64 = 2;
    /// The survey's error.
    pub const SURVEY: u64 = 3;

    /// The stream `purpose` of `seed` (the transducer noise keeps the plain seed's stream).
    pub fn stream(seed: u64, purpose: u64) -> Pcg64Mcg {
        Pcg64Mcg::seed_from_u64(seed ^ purpose.wrapping_mul(0x9E37_79B9_7F4A_7C15))
    }
}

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
    /// DAC commands \[V\]: six jacks, rotation A, rotation B (clamped to ±10 V).
    pub command_v: [f64; DRIVES],
    /// Drive enables (bit i = drive i enabled).
    pub enables: u8,
    /// Brake releases (bit i = brake of drive i released; clear = brake set).
    pub brakes_released: u8,
    /// True antenna elevation \[deg\] (0..=90).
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
    /// Jack transducer readings \[m\] (`None` = no valid reading).
    pub jack_m: [Option<f64>; JACKS],
    /// Rotation encoder reading \[deg\] (`None` = no valid reading).
    pub rotation_deg: Option<f64>,
    /// Each jack motor's resolver speed output \[V\] (`Kr·ωm`, the rate loop's feedback; the
    /// cabinet's ADC reads it beside the transducers). Noise-free: its ripple is far below the
    /// transducer's noise in the controller's cross-check of the two.
    pub resolver_v: [f64; JACKS],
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
    /// x \[m\]: the x jack.
    pub x_m: f64,
    /// y \[m\]: mean of y1 and y2.
    pub y_m: f64,
    /// z \[m\]: mean of z1, z2, z3.
    pub z_m: f64,
    /// y1 − y2 \[m\] (skew of the y pair).
    pub y_skew_m: f64,
    /// Largest minus smallest z jack \[m\] (tilt of the torus).
    pub z_skew_m: f64,
    /// Rotation about z \[deg\].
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
    profile: PlantProfile,
    /// The struts, pose, loads and wind (realistic profile).
    mount: Option<Box<Mount>>,
    /// Brakes of rotation drives A and B as devices (realistic profile).
    rotation_brakes: Option<[Brake; 2]>,
    spreads: [JackSpread; JACKS],
    survey_error: SurveyError,
    gain: DefocusGain,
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
    /// The ideal assembly of the article's drives with the given assembly parameters, every
    /// jack at rest at travel 0 under the load of the default elevation, rotation at 0 deg.
    pub fn new(article: &Params, params: &AssemblyParams) -> Result<Self, AssemblyError> {
        Self::with_profile(article, params, PlantProfile::Ideal)
    }

    /// The assembly of `profile`: [`PlantProfile::Ideal`] is the article's model exactly and
    /// ignores `[realistic]`; [`PlantProfile::Realistic`] draws each jack's spread from the seed
    /// and adds everything `[realistic]` describes.
    pub fn with_profile(
        article: &Params,
        params: &AssemblyParams,
        profile: PlantProfile,
    ) -> Result<Self, AssemblyError> {
        params.validate(article).map_err(AssemblyError::Params)?;
        let realistic = profile == PlantProfile::Realistic;
        let r = &params.realistic;
        let seed = params.simulation.seed;
        let spreads = if realistic {
            JackSpread::draw_all(&r.spread, &mut streams::stream(seed, streams::SPREAD))
        } else {
            [JackSpread::NOMINAL; JACKS]
        };
        let motor = MotorConsts::new(article, params);
        let pos = &article.positioner;
        let jacks: Vec<Jack> = JACK_AXIS
            .iter()
            .zip(spreads)
            .map(|(&axis, spread)| {
                let (lo, hi) = match axis {
                    Axis::X => (pos.x_travel_min_m, pos.x_travel_max_m),
                    Axis::Y => (pos.y_travel_min_m, pos.y_travel_max_m),
                    Axis::Z => (pos.z_travel_min_m, pos.z_travel_max_m),
                };
                let limits = AxisLimits::beyond_soft(lo, hi, &params.limits.jack);
                let substep = params.simulation.jack_substep_s;
                if !realistic {
                    return Jack::new(article, axis, motor, limits, substep);
                }
                // this jack's own parameters: its amplifier gain, friction and viscous drag
                let mut own = article.clone();
                let ng = own.drivetrain.gear_ratio;
                let losses = Losses::new(
                    &r.drivetrain,
                    spread.friction_factor,
                    spread.efficiency_factor,
                    ng,
                );
                own.amplifier.gain_v_per_v *= spread.amplifier_gain_factor;
                own.motor.static_friction_n_m *= spread.friction_factor;
                own.motor.viscous_damping_n_m_s_per_rad += losses.viscous_at_motor();
                let own_motor = MotorConsts::new(&own, params);
                Jack::new(&own, axis, own_motor, limits, substep).with_realism(losses, r.brakes)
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
        let mut transducers: Vec<Transducer> = if realistic {
            let s = &r.sensors.jack;
            spreads
                .iter()
                .map(|j| {
                    Transducer::new(s.spec(&params.transducers.jack)).calibrated(
                        j.transducer_scale,
                        j.transducer_offset_m,
                        s.drift_sigma_per_sqrt_s,
                    )
                })
                .collect()
        } else {
            (0..JACKS)
                .map(|_| Transducer::new(params.transducers.jack))
                .collect()
        };
        transducers.push(if realistic {
            let e = &r.sensors.encoder;
            Transducer::new(e.spec(&params.transducers.encoder)).calibrated(
                0.0,
                0.0,
                e.drift_sigma_per_sqrt_s,
            )
        } else {
            Transducer::new(params.transducers.encoder)
        });
        let ice_n = if params.load.include_ice {
            pos.ice_load_n
        } else {
            0.0
        };
        let weight_n = pos.gravity_load_n + ice_n;
        let mount = realistic.then(|| {
            Box::new(Mount::new(
                params,
                pos.gravity_load_n,
                ice_n,
                pos.subreflector_diameter_m,
                streams::stream(seed, streams::WIND),
            ))
        });
        let survey_error = if realistic {
            SurveyError::draw(
                &r.survey,
                params.deformation.rigging_elevation_deg,
                &mut streams::stream(seed, streams::SURVEY),
            )
        } else {
            SurveyError::NONE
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
            profile,
            mount,
            rotation_brakes: realistic.then(|| [Brake::new(r.brakes); 2]),
            spreads,
            survey_error,
            gain: DefocusGain::new(&params.optics),
        };
        a.update_loads();
        a.place_jacks_m([0.0; JACKS]);
        Ok(a)
    }

    /// Recomputes the jacks' loads for the inputs in force: the weight shared per axis (ideal)
    /// or by statics at the current pose (realistic).
    fn update_loads(&mut self) {
        let el = self.inputs.elevation_deg;
        self.loads_n = match self.mount.as_mut() {
            Some(m) => m.update_forces(el, self.rotation.angle_deg().to_radians()),
            None => gravity::jack_loads_n(self.weight_n, el),
        };
    }

    /// The profile this plant simulates.
    pub fn profile(&self) -> PlantProfile {
        self.profile
    }

    /// Each jack's draw from the tolerances (all nominal for the ideal plant).
    pub fn spreads(&self) -> &[JackSpread; JACKS] {
        &self.spreads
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
        Self::check_inputs(&inputs)?;
        self.inputs = inputs;
        self.update_loads();
        Ok(())
    }

    fn check_inputs(inputs: &AssemblyInputs) -> Result<(), AssemblyError> {
        if inputs.command_v.iter().any(|v| !v.is_finite()) {
            return Err(AssemblyError::BadInput("command_v"));
        }
        if !(inputs.elevation_deg.is_finite() && (0.0..=90.0).contains(&inputs.elevation_deg)) {
            return Err(AssemblyError::BadInput("elevation_deg"));
        }
        Ok(())
    }

    /// [`Assembly::set_inputs`] then [`Assembly::step`], with the same result bit for bit, but
    /// faster for the realistic plant: its step solves the loads again under the new gust, so
    /// the loads are not first solved at the old one (a statics solve per scan saved).
    pub fn step_with_inputs(
        &mut self,
        inputs: AssemblyInputs,
        dt_s: f64,
    ) -> Result<(), AssemblyError> {
        if self.mount.is_some() {
            Self::check_inputs(&inputs)?;
            self.inputs = inputs;
        } else {
            self.set_inputs(inputs)?;
        }
        self.step(dt_s)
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

    /// Simulation time \[s\].
    pub fn time_s(&self) -> f64 {
        self.time_s
    }

    /// Places every jack at rest at the given travels \[m\] under the current load, with its
    /// drive train at equilibrium (initial conditions).
    pub fn place_jacks_m(&mut self, travel_m: [f64; JACKS]) {
        let el = self.inputs.elevation_deg;
        let ring = self.rotation.angle_deg().to_radians();
        if let Some(m) = self.mount.as_mut() {
            self.loads_n = m.place_travels(&travel_m, el, ring);
        }
        for ((j, x), f) in self.jacks.iter_mut().zip(travel_m).zip(self.loads_n) {
            j.set_at_rest(x, f);
        }
    }

    /// Places the subreflector at the best focus of the current elevation with x at 0: the y
    /// and z jacks at it (ideal), or the jacks where the exact geometry and the compliance
    /// under the static loads put the subreflector there (realistic).
    pub fn place_at_best_focus(&mut self) {
        let (y, z) = self.best_focus_m();
        let el = self.inputs.elevation_deg;
        let ring = self.rotation.angle_deg().to_radians();
        match self.mount.as_mut() {
            Some(m) => {
                let (travel, loads) = m.place(StrutPose::translated(0.0, y, z), el, ring);
                self.loads_n = loads;
                for ((j, x), f) in self.jacks.iter_mut().zip(travel).zip(loads) {
                    j.set_at_rest(x, f);
                }
            }
            None => self.place_jacks_m([0.0, y, y, z, z, z]),
        }
    }

    /// Places the rotation axis at rest at `angle_deg` (realistic: the jacks then settle under
    /// the centre of gravity's new place).
    pub fn place_rotation_deg(&mut self, angle_deg: f64) {
        self.rotation.set_at_rest(angle_deg);
        if self.mount.is_some() {
            self.place_jacks_m(self.jack_positions_m());
        }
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
        if let Some(m) = self.mount.as_mut() {
            // the gust of this step, and the loads by statics under it
            m.advance_wind(dt_s);
            self.update_loads();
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
        let coils_set = [self.brake_set(ROTATION_A), self.brake_set(ROTATION_B)];
        let brakes = match self.rotation_brakes.as_mut() {
            // the rotation sub-steps take the brake's state at the middle of the step
            Some(b) => core::array::from_fn(|k| {
                let span = b[k].step(!coils_set[k], dt_s);
                (span.engaged_at(0.5 * dt_s), b[k].holding_torque_n_m())
            }),
            None => coils_set.map(|set| (set, f64::INFINITY)),
        };
        let rot =
            |a: &Self, d: usize, (brake_set, brake_holding_n_m): (bool, f64)| RotationDriveInput {
                command_v: a.inputs.command_v.get(d).copied().unwrap_or(0.0),
                powered: a.powered(d),
                brake_set,
                brake_holding_n_m,
            };
        let rot_inputs = [
            rot(self, ROTATION_A, brakes[0]),
            rot(self, ROTATION_B, brakes[1]),
        ];
        self.rotation.step(self.time_s, dt_s, &rot_inputs);
        self.time_s += dt_s;
        if self.mount.is_some() {
            let travel = self.jack_positions_m();
            if let Some(m) = self.mount.as_mut() {
                m.update_pose(&travel);
            }
            for t in &mut self.transducers {
                t.advance_drift(dt_s, &mut self.rng);
            }
        }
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
        let kr = self.article.resolver_v_per_rad_per_s();
        let mut resolver_v = [0.0; JACKS];
        for (v, j) in resolver_v.iter_mut().zip(&self.jacks) {
            *v = kr * j.motor_speed_rad_per_s();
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
            resolver_v,
            limits,
            drive_ready,
            estop_ok: !f.estop,
            rotation_home: angle.abs() <= self.params.rotation.home_window_deg,
        }
    }

    /// True travel of every jack \[m\].
    pub fn jack_positions_m(&self) -> [f64; JACKS] {
        let mut x = [0.0; JACKS];
        for (x, j) in x.iter_mut().zip(&self.jacks) {
            *x = j.position_m();
        }
        x
    }

    /// What every jack's transducer reads without its noise and quantisation \[m\]: the true
    /// travel through the transducer's calibration (scale, offset, drift), the position the
    /// controller servos on.
    pub fn jack_readings_noise_free_m(&self) -> [f64; JACKS] {
        let mut r = self.jack_positions_m();
        for (r, t) in r.iter_mut().zip(&self.transducers) {
            *r = t.noise_free(*r);
        }
        r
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

    /// Axial gravity load on every jack at the current elevation \[N\].
    pub fn jack_loads_n(&self) -> [f64; JACKS] {
        self.loads_n
    }

    /// Armature current of every drive \[A\] (six jacks, rotation A, B).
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

    /// The pose: the true jack travels averaged per axis (ideal), or the exact pose of the
    /// struts (realistic); skews from the jacks, rotation from the ring.
    pub fn pose(&self) -> Pose {
        let travel = self.jack_positions_m();
        let [_, y1, y2, z1, z2, z3] = travel;
        let zmax = z1.max(z2).max(z3);
        let zmin = z1.min(z2).min(z3);
        let (x, y, z) = match self.mount.as_ref() {
            Some(m) => {
                let t = m.pose().translation_m;
                (t[0], t[1], t[2])
            }
            None => geometry::small_angle_pose(&travel),
        };
        Pose {
            x_m: x,
            y_m: y,
            z_m: z,
            y_skew_m: y1 - y2,
            z_skew_m: zmax - zmin,
            rotation_deg: self.rotation.angle_deg(),
        }
    }

    /// The struts' exact pose (realistic profile).
    pub fn strut_pose(&self) -> Option<&StrutPose> {
        self.mount.as_ref().map(|m| m.pose())
    }

    /// The struts and their loads, pose and wind (realistic profile).
    pub fn mount(&self) -> Option<&Mount> {
        self.mount.as_deref()
    }

    /// The error of the firmware's small-angle kinematics against the exact pose `(x, y, z)`
    /// \[m\] (what it makes of the struts' extensions now, minus where the subreflector is);
    /// zero for the ideal plant, whose pose is that map.
    pub fn kinematics_error_m(&self) -> (f64, f64, f64) {
        self.mount
            .as_ref()
            .map_or((0.0, 0.0, 0.0), |m| m.kinematics_error_m())
    }

    /// The survey's error `(y, z)` at `elevation_deg` \[m\]: where the table puts the focus
    /// minus the true focus (zero for the ideal plant).
    pub fn survey_error_m(&self, elevation_deg: f64) -> (f64, f64) {
        self.survey_error.at(elevation_deg)
    }

    /// Focus error against the surveyed focus `(y, z)` \[m\] at the current elevation: where the
    /// subreflector is minus where the table means it to be (true focus plus survey error).
    /// Equal to [`Assembly::focus_error_m`] for the ideal plant.
    pub fn focus_error_vs_table_m(&self) -> (f64, f64) {
        let (ey, ez) = self.focus_error_m();
        let (sy, sz) = self.survey_error_m(self.inputs.elevation_deg);
        (ey - sy, ez - sz)
    }

    /// Gain loss at `frequency_hz` \[dB\] from the subreflector's true misplacement now: axial
    /// z against the true focus, lateral x (against 0) and y ([`crate::optics`]).
    pub fn gain_loss_db(&self, frequency_hz: f64) -> f64 {
        let (ey, ez) = self.focus_error_m();
        let ex = self.pose().x_m;
        self.gain.loss_db(frequency_hz, ez, ex.hypot(ey))
    }

    /// The defocus model of the antenna.
    pub fn defocus_gain(&self) -> &DefocusGain {
        &self.gain
    }

    /// Where the subreflector `(x, y, z)` \[m\] rests when the transducers read `readings_m`
    /// at `elevation_deg` with the ring at `rotation_deg`, under survey conditions (calm, no
    /// ice): what a focus survey finds the controller's coordinates to mean. For the ideal
    /// plant the readings are the travels and the pose their small-angle map.
    pub fn surveyed_pose_m(
        &self,
        readings_m: &[f64; JACKS],
        elevation_deg: f64,
        rotation_deg: f64,
    ) -> (f64, f64, f64) {
        match self.mount.as_ref() {
            Some(m) => {
                let travel: [f64; JACKS] = core::array::from_fn(|i| {
                    self.transducers
                        .get(i)
                        .map_or(readings_m[i], |t| t.position_for(readings_m[i]))
                });
                let (pose, _) = m.static_pose(
                    &travel,
                    elevation_deg,
                    rotation_deg.to_radians(),
                    Conditions::SURVEY,
                );
                let t = pose.translation_m;
                (t[0], t[1], t[2])
            }
            None => geometry::small_angle_pose(readings_m),
        }
    }

    /// The deformation model.
    pub fn best_focus(&self) -> &BestFocus {
        &self.params.deformation
    }

    /// True best focus `(y, z)` \[m\] at the current elevation.
    pub fn best_focus_m(&self) -> (f64, f64) {
        self.params.deformation.at(self.inputs.elevation_deg)
    }

    /// Focus error `(pose.y − best y, pose.z − best z)` \[m\] at the current elevation.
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
mod realistic_tests;
#[cfg(test)]
mod tests;
