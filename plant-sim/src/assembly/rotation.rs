//! The rotation axis: a ring gear turned by two pinion drives, A and B (ILLUSTRATIVE).
//!
//! The article says only that rotation about z "consists of a dual-drive anti-backlash system"
//! and gives the ring's inertia (Table 1, 50,400 kg m²), its speed (0-4 deg/s) and accuracy
//! (0.0022 deg). Everything else here is illustrative and lives in `assembly.toml`
//! `[rotation]`:
//!
//! - each drive is the article's motor and amplifier ([`super::motor`]) turning a pinion
//!   through `gear_ratio` (motor rad per ring rad);
//! - each pinion meets the ring with a free play of `backlash_deg` (total, at the ring) and a
//!   tooth stiffness and damping while in contact; the contact torque on the ring is
//!   `k·(δ ∓ b/2) + c·δ̇` with `δ = θ_motor/N − θ_ring` beyond the half play, zero inside it, and
//!   never pulling (a tooth can only push);
//! - the ring turns against Coulomb friction (stick/slip), viscous friction and a disturbance
//!   torque `T0 + T1·sin(2π t / P)`;
//! - the encoder reads the ring's angle; limit switches and hard stops act on the ring angle.
//!
//! Without preload both pinions sit on the same flank, and when the disturbance reverses the
//! ring crosses the free play: the holding error is of the order of the backlash. With the two
//! drives biased against each other (A pushing +, B pushing −, the controller's anti-backlash
//! preload: a rate-command difference, which a stalled rate loop turns into torque), each
//! pinion stays on its own flank and the ring is held from both sides.
//!
//! # How much preload ([`preload_sizing`])
//! With both pinions in contact the two drives carry the ring's load `L` between them and the
//! bias only moves torque from one to the other: a rate loop is proportional (the amplifier's
//! `Va = Ka·(r − k_res·ω)`), so at the shared speed the bias `±b` volts adds `±ΔI = Ka·g·b/Ra`
//! to each armature current (`g` the DAC's rad/s per volt), whatever the speed, and the mesh
//! torques are `T_A,B = L/2 ± N·(Kt·ΔI − T_f)` (`T_f`: the motor's stiction, the worst case of
//! a stalled shaft; when both turn it is common and drops out). Both pinions stay on their own
//! flanks while `N·(Kt·ΔI − T_f) > |L|/2`. The largest `|L|` this plant puts on the ring is the
//! disturbance amplitude plus the ring's Coulomb friction, its viscous friction at Table 1's
//! 4 deg/s and its inertia (Table 1, 50,400 kg m²) at Table 1's 1 deg/s², all in the same
//! direction. The motors' own inertia, damping and friction are common to both drives and never
//! pass through the mesh. Nothing else acts about z here: the realistic profile's wind and
//! centre-of-gravity offset load the jacks only.
//!
//! Integration: semi-implicit Euler at `rotation_substep_s`; contact torques from the state at
//! the start of the sub-step, then speeds (friction never reversing motion within a step),
//! then angles.

use std::f64::consts::PI;

use super::config::{AssemblyParams, RotationParams};
use super::limits::AxisLimits;
use super::motor::{coulomb_step, current_decay, MotorConsts, MotorDrive, MotorState};
use crate::params::Params;

/// Margin of [`preload_sizing`] on the largest ring load: 1.5, for what the static sum leaves
/// out (the profile's corners excite the ~30 Hz motor-on-mesh mode, the position loop's P term
/// adds to the profile's acceleration while the ring lags, and amplifier gains scatter by ±5 %
/// between drives, `[realistic.spread]`).
pub const PRELOAD_MARGIN: f64 = 1.5;

/// The anti-backlash bias that keeps both pinions on opposite flanks, derived from the plant's
/// numbers ([module docs](self)).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PreloadSizing {
    /// Largest disturbance torque on the ring, `|T0| + T1` [N m] (`assembly.toml` `[rotation]`).
    pub disturbance_n_m: f64,
    /// Ring Coulomb friction [N m] (`assembly.toml`).
    pub coulomb_n_m: f64,
    /// Ring viscous friction at the top speed [N m].
    pub viscous_n_m: f64,
    /// Ring inertia (Table 1) times the profile's acceleration [N m].
    pub inertia_n_m: f64,
    /// The largest load on the two pinions together, the sum of the four [N m].
    pub load_n_m: f64,
    /// The margin on the load.
    pub margin: f64,
    /// Bias torque each motor must add over its share of the load: `margin·L/(2N) + T_f` [N m].
    pub motor_torque_n_m: f64,
    /// The bias current of each drive, `motor_torque / Kt` \[A\].
    pub current_a: f64,
    /// Stall current per volt of rate command, `Ka·g/Ra` [A/V].
    pub amps_per_volt: f64,
    /// The bias as a rate-command difference \[V\] (A gets `+`, B `−`).
    pub command_v: f64,
    /// The largest common (load-sharing) current of each drive: its half of `L` unmargined, its
    /// stiction, damping at top speed and inertia at the acceleration \[A\]. Quasi-statically a
    /// drive's |current| stays below `current_a + common_current_a` (the profile's corners and
    /// a brake's release go beyond it for a few scans), so its mean over a pass does too.
    pub common_current_a: f64,
}

/// Sizes the anti-backlash bias for a ring driven at up to `speed_deg_per_s` and
/// `accel_deg_per_s2` with `margin` on the load (the controller's limits: Table 1's 4 deg/s and
/// 1 deg/s², [`PRELOAD_MARGIN`]).
pub fn preload_sizing(
    article: &Params,
    assembly: &AssemblyParams,
    speed_deg_per_s: f64,
    accel_deg_per_s2: f64,
    margin: f64,
) -> PreloadSizing {
    let r = &assembly.rotation;
    let m = MotorConsts::new(article, assembly);
    let d = &m.drive;
    let (w, a) = (speed_deg_per_s.to_radians(), accel_deg_per_s2.to_radians());
    let disturbance_n_m = r.disturbance_constant_n_m.abs() + r.disturbance_amplitude_n_m.abs();
    let coulomb_n_m = r.coulomb_friction_n_m;
    let viscous_n_m = r.viscous_friction_n_m_s_per_rad * w;
    let inertia_n_m = article.positioner.inertia_z_kg_m2 * a;
    let load_n_m = disturbance_n_m + coulomb_n_m + viscous_n_m + inertia_n_m;
    let n = r.gear_ratio;
    let motor_torque_n_m = margin * load_n_m / (2.0 * n) + m.friction_n_m;
    let current_a = motor_torque_n_m / d.kt;
    let amps_per_volt = d.ka * d.dac_rad_per_s_per_v / d.ra;
    let common_n_m = load_n_m / (2.0 * n) + m.friction_n_m + d.dm * w * n + d.je * a * n;
    PreloadSizing {
        disturbance_n_m,
        coulomb_n_m,
        viscous_n_m,
        inertia_n_m,
        load_n_m,
        margin,
        motor_torque_n_m,
        current_a,
        amps_per_volt,
        command_v: current_a / amps_per_volt,
        common_current_a: common_n_m / d.kt,
    }
}

/// Inputs of one rotation drive for a step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RotationDriveInput {
    /// DAC command \[V\].
    pub command_v: f64,
    /// Amplifier powered (enabled, no fault, e-stop closed).
    pub powered: bool,
    /// Brake engaged.
    pub brake_set: bool,
    /// Holding torque of the engaged brake [N m]; infinite: a lock (the ideal brake).
    pub brake_holding_n_m: f64,
}

impl Default for RotationDriveInput {
    /// No command, unpowered, brake released (an engaged brake would be an ideal lock).
    fn default() -> Self {
        Self {
            command_v: 0.0,
            powered: false,
            brake_set: false,
            brake_holding_n_m: f64::INFINITY,
        }
    }
}

/// The ring, its two drives and their constants.
#[derive(Clone, Debug)]
pub struct RotationAxis {
    motor: MotorConsts,
    ratio: f64,
    half_play_rad: f64,
    mesh_k: f64,
    mesh_c: f64,
    ring_inertia: f64,
    inv_ring_inertia: f64,
    inv_ratio: f64,
    stop_lo_rad: f64,
    stop_hi_rad: f64,
    coulomb_n_m: f64,
    viscous: f64,
    dist_const: f64,
    dist_amp: f64,
    dist_omega: f64,
    h_s: f64,
    decay: f64,
    limits: AxisLimits,
    /// Drives A and B.
    drives: [MotorState; 2],
    /// Ring angle [rad] and speed [rad/s].
    ring_rad: f64,
    ring_rad_per_s: f64,
    /// Last contact torques on the ring [N m].
    mesh_n_m: [f64; 2],
    /// Last disturbance torque [N m].
    disturbance_n_m: f64,
}

impl RotationAxis {
    /// A rotation axis at rest at 0 deg, both pinions centred in their play.
    pub fn new(
        p: &RotationParams,
        motor: MotorConsts,
        ring_inertia_kg_m2: f64,
        limits: AxisLimits,
        substep_s: f64,
    ) -> Self {
        let motor_at_ring = motor.drive.je * p.gear_ratio * p.gear_ratio;
        let reduced = motor_at_ring * ring_inertia_kg_m2 / (motor_at_ring + ring_inertia_kg_m2);
        let mesh_c = 2.0 * p.mesh_damping_ratio * (p.mesh_stiffness_n_m_per_rad * reduced).sqrt();
        Self {
            motor,
            ratio: p.gear_ratio,
            half_play_rad: 0.5 * p.backlash_deg.to_radians(),
            mesh_k: p.mesh_stiffness_n_m_per_rad,
            mesh_c,
            ring_inertia: ring_inertia_kg_m2,
            inv_ring_inertia: 1.0 / ring_inertia_kg_m2,
            inv_ratio: 1.0 / p.gear_ratio,
            stop_lo_rad: limits.stop_min.to_radians(),
            stop_hi_rad: limits.stop_max.to_radians(),
            coulomb_n_m: p.coulomb_friction_n_m,
            viscous: p.viscous_friction_n_m_s_per_rad,
            dist_const: p.disturbance_constant_n_m,
            dist_amp: p.disturbance_amplitude_n_m,
            dist_omega: 2.0 * PI / p.disturbance_period_s,
            h_s: substep_s,
            decay: current_decay(&motor, substep_s),
            limits,
            drives: [MotorState::default(); 2],
            ring_rad: 0.0,
            ring_rad_per_s: 0.0,
            mesh_n_m: [0.0; 2],
            disturbance_n_m: 0.0,
        }
    }

    /// Places the ring at rest at `angle_deg` with both pinions centred in their play.
    pub fn set_at_rest(&mut self, angle_deg: f64) {
        self.ring_rad = angle_deg.to_radians();
        self.ring_rad_per_s = 0.0;
        for d in &mut self.drives {
            *d = MotorState {
                angle_rad: self.ring_rad * self.ratio,
                ..MotorState::default()
            };
        }
    }

    /// The sub-step \[s\].
    pub fn substep_s(&self) -> f64 {
        self.h_s
    }

    /// Contact torque of one pinion on the ring [N m] from the current state.
    fn contact_n_m(&self, d: &MotorState) -> f64 {
        let delta = d.angle_rad * self.inv_ratio - self.ring_rad;
        let rate = d.speed_rad_per_s * self.inv_ratio - self.ring_rad_per_s;
        let pen = if delta > self.half_play_rad {
            delta - self.half_play_rad
        } else if delta < -self.half_play_rad {
            delta + self.half_play_rad
        } else {
            return 0.0;
        };
        let t = self.mesh_k * pen + self.mesh_c * rate;
        // a tooth only pushes: the torque keeps the sign of the penetration
        if t * pen > 0.0 {
            t
        } else {
            0.0
        }
    }

    /// Advances one sub-step under the disturbance torque `dist` [N m].
    fn substep(&mut self, dist: f64, inputs: &[RotationDriveInput; 2]) {
        let mesh = [
            self.contact_n_m(&self.drives[0]),
            self.contact_n_m(&self.drives[1]),
        ];
        for ((d, input), m) in self.drives.iter_mut().zip(inputs).zip(mesh) {
            let drive = MotorDrive {
                command_v: input.command_v,
                powered: input.powered,
                brake_set: input.brake_set,
                brake_holding_n_m: input.brake_holding_n_m,
                external_n_m: -m * self.inv_ratio,
            };
            d.step(&self.motor, &drive, self.h_s, self.decay);
        }
        let torque = mesh[0] + mesh[1] + dist - self.viscous * self.ring_rad_per_s;
        self.ring_rad_per_s = coulomb_step(
            self.ring_rad_per_s,
            torque,
            self.coulomb_n_m,
            self.inv_ring_inertia,
            self.h_s,
        );
        self.ring_rad += self.h_s * self.ring_rad_per_s;
        // hard end stops: inelastic
        if self.ring_rad > self.stop_hi_rad {
            self.ring_rad = self.stop_hi_rad;
            self.ring_rad_per_s = self.ring_rad_per_s.min(0.0);
        } else if self.ring_rad < self.stop_lo_rad {
            self.ring_rad = self.stop_lo_rad;
            self.ring_rad_per_s = self.ring_rad_per_s.max(0.0);
        }
        self.mesh_n_m = mesh;
        self.disturbance_n_m = dist;
    }

    /// Advances `dt_s` from simulation time `t_s` in whole sub-steps (`dt_s` is rounded to a
    /// whole number of sub-steps, at least one). The disturbance is evaluated at mid-step and
    /// held: its period is hundreds of steps.
    pub fn step(&mut self, t_s: f64, dt_s: f64, inputs: &[RotationDriveInput; 2]) {
        let n = (dt_s / self.h_s).round().max(1.0) as usize;
        let dist = self.dist_const + self.dist_amp * (self.dist_omega * (t_s + 0.5 * dt_s)).sin();
        for _ in 0..n {
            self.substep(dist, inputs);
        }
    }

    /// Ring angle \[deg\].
    pub fn angle_deg(&self) -> f64 {
        self.ring_rad.to_degrees()
    }

    /// Ring speed [deg/s].
    pub fn speed_deg_per_s(&self) -> f64 {
        self.ring_rad_per_s.to_degrees()
    }

    /// Drive A (0) or B (1) motor state.
    pub fn drive(&self, i: usize) -> Option<&MotorState> {
        self.drives.get(i)
    }

    /// Contact torques of pinions A and B on the ring at the last sub-step [N m].
    pub fn mesh_torques_n_m(&self) -> [f64; 2] {
        self.mesh_n_m
    }

    /// Disturbance torque at the last sub-step [N m].
    pub fn disturbance_n_m(&self) -> f64 {
        self.disturbance_n_m
    }

    /// The axis's switch and stop positions \[deg\].
    pub fn limits(&self) -> &AxisLimits {
        &self.limits
    }

    /// Pinion position within its play, `θ_motor/N − θ_ring` \[deg\], for A (0) and B (1).
    pub fn pinion_offsets_deg(&self) -> [f64; 2] {
        let off = |d: &MotorState| (d.angle_rad / self.ratio - self.ring_rad).to_degrees();
        [off(&self.drives[0]), off(&self.drives[1])]
    }

    /// Stored energy \[J\]: kinetic energy of ring and motors plus mesh spring energy.
    pub fn energy_j(&self) -> f64 {
        let mut e = 0.5 * self.ring_inertia * self.ring_rad_per_s.powi(2);
        for d in &self.drives {
            e += 0.5 * self.motor.drive.je * d.speed_rad_per_s.powi(2);
            let delta = d.angle_rad / self.ratio - self.ring_rad;
            let pen = (delta.abs() - self.half_play_rad).max(0.0);
            e += 0.5 * self.mesh_k * pen * pen;
        }
        e
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::assembly::config::AssemblyParams;
    use crate::params::Params;

    fn axis(params: &AssemblyParams) -> RotationAxis {
        let article = Params::article();
        let motor = MotorConsts::new(&article, params);
        let limits = AxisLimits::beyond_soft(
            params.rotation.soft_min_deg,
            params.rotation.soft_max_deg,
            &params.limits.rotation,
        );
        RotationAxis::new(
            &params.rotation,
            motor,
            article.positioner.inertia_z_kg_m2,
            limits,
            params.simulation.rotation_substep_s,
        )
    }

    fn both(v: f64) -> [RotationDriveInput; 2] {
        let d = RotationDriveInput {
            command_v: v,
            powered: true,
            brake_set: false,
            brake_holding_n_m: f64::INFINITY,
        };
        [d, d]
    }

    #[test]
    fn four_deg_per_s_within_ten_volts() {
        let p = AssemblyParams::builtin();
        let mut r = axis(&p);
        // 7 V on both drives reaches over 4 deg/s within 10 s
        let mut t = 0.0;
        while t < 10.0 {
            r.step(t, 0.02, &both(7.0));
            t += 0.02;
        }
        assert!(r.speed_deg_per_s() > 4.0, "{} deg/s", r.speed_deg_per_s());
        let rpm = r.drive(0).map_or(0.0, |d| d.speed_rad_per_s) * 60.0 / (2.0 * PI);
        assert!(rpm < 3600.0, "motor {rpm} r/min");
    }

    /// A ring position loop of the kind the controller closes (P on the encoder, rate command
    /// to both drives) holding 0 deg against the disturbance, with and without a preload
    /// difference between the two drives; returns the peak-to-peak ring angle [deg] over the
    /// last disturbance period.
    fn holding_pp_deg(preload_v: f64) -> f64 {
        holding_pp_deg_with(preload_v, &AssemblyParams::builtin())
    }

    fn holding_pp_deg_with(preload_v: f64, p: &AssemblyParams) -> f64 {
        let mut r = axis(p);
        let kp = 10.0; // 1/s
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        let mut t = 0.0;
        let period = p.rotation.disturbance_period_s;
        while t < 3.0 * period {
            let err_rad = -r.angle_deg().to_radians();
            let v =
                kp * err_rad * p.rotation.gear_ratio / Params::article().hil.dac_rad_per_s_per_v;
            let mut inputs = both(v);
            inputs[0].command_v += preload_v;
            inputs[1].command_v -= preload_v;
            r.step(t, 0.02, &inputs);
            t += 0.02;
            if t > 2.0 * period {
                lo = lo.min(r.angle_deg());
                hi = hi.max(r.angle_deg());
            }
        }
        hi - lo
    }

    #[test]
    fn backlash_shows_without_preload_and_goes_with_it() {
        let backlash = AssemblyParams::builtin().rotation.backlash_deg;
        let off = holding_pp_deg(0.0);
        let on = holding_pp_deg(0.1);
        println!("holding error p-p: preload off {off:.5} deg, on {on:.5} deg");
        assert!(off > 0.8 * backlash, "preload off: {off} deg p-p");
        assert!(on < 0.3 * backlash, "preload on: {on} deg p-p");
    }

    /// The sized bias as the controller writes it and the plant's limits (Table 1).
    fn sizing(p: &AssemblyParams) -> PreloadSizing {
        let a = Params::article();
        preload_sizing(
            &a,
            p,
            a.positioner.rotation_speed_max_deg_per_s,
            a.positioner.rotation_acceleration_min_deg_per_s2,
            PRELOAD_MARGIN,
        )
    }

    #[test]
    fn preload_sizing_numbers() {
        let s = sizing(&AssemblyParams::builtin());
        // 1500 + 300 + 2000·0.0698 + 50,400·0.01745 N m
        assert!((s.load_n_m - 2819.27).abs() < 0.01, "{}", s.load_n_m);
        // 1.5·2819.27/8000 + 0.1 = 0.6286 N m, /0.85 = 0.7395 A, /8.5507 A/V = 0.0865 V
        assert!((s.current_a - 0.7395).abs() < 1e-4, "{}", s.current_a);
        assert!(
            (s.amps_per_volt - 8.5507).abs() < 1e-4,
            "{}",
            s.amps_per_volt
        );
        assert!((s.command_v - 0.08649).abs() < 1e-5, "{}", s.command_v);
    }

    /// What a feed change of `move_deg` does to the pinions: the controller's scheme
    /// (firmware `rotation.rs`: a trapezoid at Table 1's 4 deg/s and 1 deg/s², the rate demand
    /// its speed plus 5 1/s times the lag, clamped to 1.25 × 4 deg/s, drive A `+bias_v` and B
    /// `−bias_v`) at 50 Hz, then 10 s of holding, the plant checked at every sub-step.
    /// Returns the sub-steps with a pinion off its own flank (A not pushing +, or B not
    /// pushing −), the largest holding error after the move \[deg\] and the mean |current| of
    /// each drive \[A\].
    fn slew(bias_v: f64, move_deg: f64) -> (usize, f64, [f64; 2]) {
        let p = AssemblyParams::builtin();
        let article = Params::article();
        let mut r = axis(&p);
        let (v_max, acc) = (4.0, 1.0);
        let volts_per_deg_per_s =
            p.rotation.gear_ratio * 1f64.to_radians() / article.hil.dac_rad_per_s_per_v;
        let (mut pos, mut speed) = (0.0f64, 0.0f64);
        let (mut open, mut hold_max) = (0, 0.0f64);
        let mut amps = [0.0; 2];
        let mut n = 0.0;
        let h = r.substep_s();
        let per_scan = (0.02 / h).round() as usize;
        // 2 s at rest first: the pinions start centred in their play and the bias closes it.
        let start = 2.0;
        let end = start + move_deg / v_max + v_max / acc + 20.0;
        let mut t = 0.0;
        while t < end {
            // the profile: the largest speed that can still stop on the target
            let d = if t < start { 0.0 } else { move_deg - pos };
            let reach = (2.0 * acc * d.abs()).sqrt().min(v_max) * d.signum();
            speed = reach.clamp(speed - acc * 0.02, speed + acc * 0.02);
            pos += speed * 0.02;
            let cmd = (speed + 5.0 * (pos - r.angle_deg())).clamp(-1.25 * v_max, 1.25 * v_max);
            let mut inputs = both(cmd * volts_per_deg_per_s);
            inputs[0].command_v += bias_v;
            inputs[1].command_v -= bias_v;
            for _ in 0..per_scan {
                r.step(t, h, &inputs);
                t += h;
                let [a, b] = r.mesh_torques_n_m();
                if t > 1.0 && (a <= 0.0 || b >= 0.0) {
                    open += 1;
                }
                for (s, d) in amps.iter_mut().zip(&r.drives) {
                    *s += d.current_a.abs();
                }
                n += 1.0;
            }
            if t > end - 10.0 {
                hold_max = hold_max.max((r.angle_deg() - move_deg).abs());
            }
        }
        (open, hold_max, amps.map(|s| s / n))
    }

    #[test]
    fn sized_preload_keeps_the_backlash_closed_through_a_slew() {
        let s = sizing(&AssemblyParams::builtin());
        let (open, hold, amps) = slew(s.command_v, 60.0);
        println!(
            "sized {:.4} V: {open} open sub-steps, hold {hold:.5} deg, {amps:?} A",
            s.command_v
        );
        assert_eq!(open, 0, "a pinion left its flank");
        assert!(hold < 0.0022, "holding error {hold} deg");
        for i in amps {
            assert!(i <= s.current_a + s.common_current_a, "mean {i} A");
        }
        // The sizing is not idle: half of it without the margin opens the backlash.
        let (open, _, _) = slew(0.5 * s.command_v / s.margin, 60.0);
        assert!(open > 0, "half the unmargined bias still held");
    }

    #[test]
    fn sub_step_is_converged() {
        let p = AssemblyParams::builtin();
        let mut fine = p.clone();
        fine.simulation.rotation_substep_s /= 4.0;
        for preload in [0.0, 0.1] {
            let (a, b) = (
                holding_pp_deg_with(preload, &p),
                holding_pp_deg_with(preload, &fine),
            );
            assert!(
                (a - b).abs() < 0.01 * b,
                "preload {preload}: {a} vs {b} deg"
            );
        }
    }

    #[test]
    fn braked_pinions_hold_the_ring_within_the_play() {
        let p = AssemblyParams::builtin();
        let mut r = axis(&p);
        let braked = RotationDriveInput {
            command_v: 0.0,
            powered: false,
            brake_set: true,
            brake_holding_n_m: f64::INFINITY,
        };
        let mut t = 0.0;
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        while t < 20.0 {
            r.step(t, 0.02, &[braked, braked]);
            t += 0.02;
            lo = lo.min(r.angle_deg());
            hi = hi.max(r.angle_deg());
        }
        let b = p.rotation.backlash_deg;
        // the ring rattles across the play (plus the teeth's deflection) and no further
        assert!(hi - lo > 0.9 * b && hi - lo < 1.2 * b, "{lo} .. {hi}");
    }

    #[test]
    fn unforced_axis_loses_energy() {
        let mut p = AssemblyParams::builtin();
        p.rotation.disturbance_amplitude_n_m = 0.0;
        let mut r = axis(&p);
        r.ring_rad_per_s = 0.05;
        for d in &mut r.drives {
            d.speed_rad_per_s = 0.05 * p.rotation.gear_ratio;
        }
        let off = RotationDriveInput {
            command_v: 0.0,
            powered: false,
            brake_set: false,
            brake_holding_n_m: f64::INFINITY,
        };
        let mut e = r.energy_j();
        for k in 0..200 {
            r.step(k as f64 * 0.02, 0.02, &[off, off]);
            let e1 = r.energy_j();
            assert!(
                e1 <= e * (1.0 + 1e-9) + 1e-9,
                "energy rose {e} -> {e1} at step {k}"
            );
            e = e1;
        }
        assert!(r.speed_deg_per_s().abs() < 1e-9, "{}", r.speed_deg_per_s());
    }

    #[test]
    fn end_stop_holds() {
        let p = AssemblyParams::builtin();
        let mut r = axis(&p);
        r.set_at_rest(p.rotation.soft_max_deg);
        let mut t = 0.0;
        while t < 5.0 {
            r.step(t, 0.02, &both(5.0));
            t += 0.02;
        }
        assert!(
            r.angle_deg() <= r.limits().stop_max + 1e-9,
            "{}",
            r.angle_deg()
        );
        assert!(r.angle_deg() > r.limits().final_max);
    }
}
