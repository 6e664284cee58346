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
//! Integration: semi-implicit Euler at `rotation_substep_s`; contact torques from the state at
//! the start of the sub-step, then speeds (friction never reversing motion within a step),
//! then angles.

use std::f64::consts::PI;

use super::config::RotationParams;
use super::limits::AxisLimits;
use super::motor::{coulomb_step, current_decay, MotorConsts, MotorDrive, MotorState};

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
