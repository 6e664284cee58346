//! A bare motor behind its rate-loop amplifier, for the drives that are not a jack's article
//! model: the two rotation drives, and a jack's motor once its coupling has broken.
//!
//! Same motor, amplifier and resolver as the article's jack drive (Tables 2 and 4): armature
//! `La·İ = Va − Ra·I − Kb·ω`, shaft `Je·ω̇ = Kt·I − Dm·ω − T_f·sgn ω + τ_ext` with
//! `Je = Jm + Jg` (the gearbox turns with the motor), and the amplifier as the article's DC gain
//! `Va = 0.45·(r − k_res·ω)` on the rate command `r` [rad/s "as volts", see `[hil]` in
//! article.toml], `r = v_dac · dac_rad_per_s_per_v`. The load `τ_ext` is what the shaft sees
//! from the outside (a pinion's mesh torque over the gear ratio, or nothing).
//!
//! Integration: per sub-step `h`, the current is advanced exactly for a frozen speed (first-order
//! decay with `La/Ra`), then clamped to the amplifier's current limit; the speed follows with
//! semi-implicit Euler, Coulomb friction never reversing the motion within a step (stick when the
//! driving torque is below `T_f`); the angle last. A set brake locks the shaft (ideal) or holds it
//! up to its holding torque and slips beyond (realistic, [`super::brake`]); an unpowered
//! amplifier (disabled, faulted, e-stop) carries no current.

use super::drivetrain::DirectionalFriction;
use crate::drive::DriveConstants;
use crate::params::Params;

use super::config::AssemblyParams;

/// Constants of one motor drive: the article's drive constants and the assembly's friction
/// switch and current limit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MotorConsts {
    /// Motor, amplifier and resolver constants (Tables 2 and 4).
    pub drive: DriveConstants,
    /// Coulomb (static) friction [N m], 0 = off.
    pub friction_n_m: f64,
    /// Amplifier current limit \[A\].
    pub current_limit_a: f64,
    /// 1 / Je [1/(kg m²)].
    pub inv_inertia: f64,
}

impl MotorConsts {
    /// The article's motor and amplifier with the assembly's friction switch and current limit.
    pub fn new(article: &Params, assembly: &AssemblyParams) -> Self {
        Self {
            drive: DriveConstants::new(article),
            friction_n_m: if assembly.load.motor_friction {
                article.motor.static_friction_n_m
            } else {
                0.0
            },
            current_limit_a: assembly.load.current_limit_a,
            inv_inertia: 1.0 / article.je_kg_m2(),
        }
    }

    /// Steady no-load speed [rad/s] for a DAC command \[V\], friction and damping aside:
    /// `ω = g·r / (Kb + g·k_res)`.
    pub fn no_load_speed_rad_per_s(&self, command_v: f64) -> f64 {
        let r = command_v * self.drive.dac_rad_per_s_per_v;
        self.drive.ka * r / (self.drive.kb + self.drive.ka * self.drive.kr)
    }
}

/// What drives a motor during one sub-step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MotorDrive {
    /// DAC command \[V\] (clamped to full scale).
    pub command_v: f64,
    /// Amplifier powered, enabled and not faulted.
    pub powered: bool,
    /// Brake engaged: the shaft is locked, or held up to `brake_holding_n_m`.
    pub brake_set: bool,
    /// Holding torque of an engaged brake [N m]; infinite: a lock (the ideal brake).
    pub brake_holding_n_m: f64,
    /// Torque on the shaft from outside [N m].
    pub external_n_m: f64,
}

/// State of one motor.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MotorState {
    /// Shaft angle \[rad\].
    pub angle_rad: f64,
    /// Shaft speed [rad/s].
    pub speed_rad_per_s: f64,
    /// Armature current \[A\].
    pub current_a: f64,
}

/// Per-step factor of the current's decay, `exp(−h·Ra/La)`.
pub fn current_decay(c: &MotorConsts, h_s: f64) -> f64 {
    (-h_s * c.drive.ra / c.drive.la).exp()
}

impl MotorState {
    /// Advances one sub-step of `h_s` seconds; `decay` is [`current_decay`] for `h_s`.
    pub fn step(&mut self, c: &MotorConsts, drive: &MotorDrive, h_s: f64, decay: f64) {
        let omega = self.speed_rad_per_s;
        if drive.powered {
            let v = drive
                .command_v
                .clamp(-c.drive.full_scale_v, c.drive.full_scale_v);
            let r = v * c.drive.dac_rad_per_s_per_v;
            let va = c.drive.ka * (r - c.drive.kr * omega);
            let i_ss = (va - c.drive.kb * omega) / c.drive.ra;
            let i = i_ss + (self.current_a - i_ss) * decay;
            self.current_a = i.clamp(-c.current_limit_a, c.current_limit_a);
        } else {
            self.current_a = 0.0;
        }
        if drive.brake_set && drive.brake_holding_n_m == f64::INFINITY {
            self.speed_rad_per_s = 0.0;
            return;
        }
        let brake_n_m = if drive.brake_set {
            drive.brake_holding_n_m
        } else {
            0.0
        };
        let drive_n_m = c.drive.kt * self.current_a - c.drive.dm * omega + drive.external_n_m;
        self.speed_rad_per_s = coulomb_step(
            omega,
            drive_n_m,
            c.friction_n_m + brake_n_m,
            c.inv_inertia,
            h_s,
        );
        self.angle_rad += h_s * self.speed_rad_per_s;
    }
}

/// New speed after `h_s` of a body of inverse inertia `inv_inertia` at speed `omega` under
/// `torque`, with Coulomb friction `friction` that opposes motion, holds a body at rest while
/// `|torque| ≤ friction`, and never reverses the motion within a step.
pub fn coulomb_step(omega: f64, torque: f64, friction: f64, inv_inertia: f64, h_s: f64) -> f64 {
    stick_slip_step(
        omega,
        torque,
        &DirectionalFriction::constant(friction),
        inv_inertia,
        h_s,
    )
}

/// [`coulomb_step`] with friction by direction: at rest the body breaks away only when
/// `|torque|` exceeds the break-away friction of the direction it pushes, and then slides
/// against the running friction of the direction it moves.
pub fn stick_slip_step(
    omega: f64,
    torque: f64,
    friction: &DirectionalFriction,
    inv_inertia: f64,
    h_s: f64,
) -> f64 {
    if friction.max_breakaway() <= 0.0 {
        return omega + h_s * torque * inv_inertia;
    }
    if omega == 0.0 {
        if torque.abs() <= friction.breakaway_for(torque) {
            return 0.0;
        }
        let f = friction.running_for(torque);
        return h_s * (torque - f.copysign(torque)) * inv_inertia;
    }
    let f = friction.running_for(omega);
    let next = omega + h_s * (torque - f.copysign(omega)) * inv_inertia;
    if next.signum() != omega.signum() {
        0.0
    } else {
        next
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn consts() -> MotorConsts {
        MotorConsts::new(&Params::article(), &AssemblyParams::builtin())
    }

    fn run(c: &MotorConsts, drive: &MotorDrive, seconds: f64) -> MotorState {
        let h = 1e-4;
        let decay = current_decay(c, h);
        let mut m = MotorState::default();
        for _ in 0..(seconds / h) as usize {
            m.step(c, drive, h, decay);
        }
        m
    }

    #[test]
    fn free_motor_reaches_the_rate_loop_speed() {
        let c = consts();
        let drive = MotorDrive {
            command_v: 5.0,
            powered: true,
            brake_set: false,
            brake_holding_n_m: f64::INFINITY,
            external_n_m: 0.0,
        };
        let m = run(&c, &drive, 1.0);
        // steady state with friction and damping: Kt·I = T_f + Dm·ω, I = (Va − Kb·ω)/Ra
        let r = 5.0 * c.drive.dac_rad_per_s_per_v;
        let g = c.drive.ka;
        let k = c.drive.kt / c.drive.ra;
        let omega = (k * g * r - c.friction_n_m) / (k * (c.drive.kb + g * c.drive.kr) + c.drive.dm);
        assert!(
            (m.speed_rad_per_s - omega).abs() < 1e-3 * omega,
            "{} vs {omega}",
            m.speed_rad_per_s
        );
        // about 0.9 rad/s per rad/s of command: the article's rate-loop DC gain of about -1 dB
        assert!((c.no_load_speed_rad_per_s(5.0) / r - 0.9).abs() < 0.01);
    }

    #[test]
    fn brake_and_power_and_friction() {
        let c = consts();
        let braked = MotorDrive {
            command_v: 5.0,
            powered: true,
            brake_set: true,
            brake_holding_n_m: f64::INFINITY,
            external_n_m: 0.0,
        };
        let m = run(&c, &braked, 0.2);
        assert_eq!(m.speed_rad_per_s, 0.0);
        assert_eq!(m.angle_rad, 0.0);
        // stalled against the brake the current settles at 0.45·r/Ra, within the limit
        assert!(m.current_a > 5.0 && m.current_a <= c.current_limit_a);
        let off = MotorDrive {
            command_v: 5.0,
            powered: false,
            brake_set: false,
            brake_holding_n_m: f64::INFINITY,
            external_n_m: 0.0,
        };
        let m = run(&c, &off, 0.2);
        assert_eq!((m.current_a, m.speed_rad_per_s), (0.0, 0.0));
        // an external torque below T_f does not move the shaft, one above does
        let weak = MotorDrive {
            command_v: 0.0,
            powered: false,
            brake_set: false,
            brake_holding_n_m: f64::INFINITY,
            external_n_m: 0.09,
        };
        assert_eq!(run(&c, &weak, 0.1).speed_rad_per_s, 0.0);
        let strong = MotorDrive {
            external_n_m: 0.11,
            ..weak
        };
        assert!(run(&c, &strong, 0.1).speed_rad_per_s > 0.0);
    }

    #[test]
    fn a_brake_with_a_holding_torque_slips_beyond_it() {
        let c = consts();
        let fighting = MotorDrive {
            command_v: 8.0,
            powered: true,
            brake_set: true,
            brake_holding_n_m: 4.5,
            external_n_m: 0.0,
        };
        // 8 V against the brake: the stalled current, 0.45·8·47.12/2.48 = 68 A, is limited to
        // 11.76 A, 10 N m > 4.5 N m + T_f: it slips
        assert!(run(&c, &fighting, 0.2).speed_rad_per_s > 1.0);
        let gentle = MotorDrive {
            command_v: 0.1,
            ..fighting
        };
        // 0.1 V: 0.86 A, 0.73 N m: held
        assert_eq!(run(&c, &gentle, 0.2).speed_rad_per_s, 0.0);
    }

    #[test]
    fn break_away_above_running_friction() {
        let f = DirectionalFriction {
            running: [1.0, 1.0],
            breakaway: [2.0, 2.0],
        };
        // at rest 1.5 does not break away; once moving 1.5 accelerates against 1.0
        assert_eq!(stick_slip_step(0.0, 1.5, &f, 1.0, 1.0), 0.0);
        assert_eq!(stick_slip_step(0.0, 2.5, &f, 1.0, 1.0), 1.5);
        assert_eq!(stick_slip_step(1.0, 1.5, &f, 1.0, 1.0), 1.5);
        // by direction: a lower break-away backwards
        let g = DirectionalFriction {
            running: [1.0, 0.2],
            breakaway: [2.0, 0.5],
        };
        assert_eq!(stick_slip_step(0.0, -1.0, &g, 1.0, 1.0), -0.8);
        assert_eq!(stick_slip_step(0.0, 1.0, &g, 1.0, 1.0), 0.0);
    }

    #[test]
    fn coulomb_step_never_reverses() {
        assert_eq!(coulomb_step(1.0, 0.0, 10.0, 1.0, 1.0), 0.0);
        assert_eq!(coulomb_step(0.0, 5.0, 10.0, 1.0, 1.0), 0.0);
        assert_eq!(coulomb_step(0.0, 15.0, 10.0, 1.0, 1.0), 5.0);
        assert_eq!(coulomb_step(-2.0, 0.0, 1.0, 1.0, 1.0), -1.0);
    }
}
