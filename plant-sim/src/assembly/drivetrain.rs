//! The jack's drivetrain losses (realistic profile): a worm stage with direction-dependent
//! efficiency, ball screw and gearbox efficiencies, load-independent drag, break-away above
//! running friction.
//!
//! §III.D gives the jackscrew unit as "a recirculating ball with a backlash-free nut inside a
//! worm-gear unit" (PFAFF HSE 100L-KU/BA) and Table 3 only its overall ratio, 0.375 mm of travel
//! per input revolution. `assembly.toml` `[realistic.drivetrain]` reads it, illustratively, as a
//! single-start worm of lead angle λ driving a ball screw; the gearbox (Alpha SPF, two stages)
//! and the ball screw lose a fixed fraction of the power they carry.
//!
//! # The worm stage
//! With the friction angle φ = atan μ (flat-thread form, the pressure angle neglected), the worm
//! transmits
//! - driving (worm turns the wheel): η_f = tan λ / tan(λ + φ);
//! - back-driving (the load turns the worm): η_b = tan(λ − φ) / tan λ, which is ≤ 0 when φ ≥ λ:
//!   the stage is **self-locking**, no load however large can turn it.
//!
//! Running friction uses the running μ, break-away the (larger) static μ, so a stage can be
//! self-locking at rest and back-drivable once moving (φ_static ≥ λ > φ_running).
//!
//! # Friction from efficiency
//! Through a chain of efficiency η the load torque τ_L (the axial load reflected to the shaft
//! the friction is referred to) costs, in steady motion,
//! - driving against the load: `(1/η_f − 1)·|τ_L|`,
//! - when the load drives (overhauling): `(1 − η_b)·|τ_L|`, which is ≥ |τ_L| exactly when
//!   η_b ≤ 0: then the friction alone holds the load, whatever else acts.
//!
//! Added to it: the load-independent drag of seals and bearings (running and break-away) and a
//! viscous term. Whether a jack holds, creeps or runs away thus follows from these numbers, for
//! a powered, an unpowered and a decoupled jack alike; nothing is chosen case by case.
//!
//! # Where the friction acts
//! With the coupling made, the losses are referred to the motor shaft through the gearbox and
//! added to the motor's own friction (Table 2, T_f): the drive train's torsional modes (208 and
//! 660 Hz, README) are far above the 50 Hz scan, so shaft and jackscrew move together on the
//! time scale that matters. With the coupling broken, the jackscrew side carries its own losses
//! (worm and ball screw, no gearbox) against the load force on the travel.

use serde::{Deserialize, Serialize};

/// `[realistic.drivetrain]`: the jackscrew unit's losses (illustrative, see `assembly.toml`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DrivetrainParams {
    /// Lead angle of the worm λ \[deg\].
    pub worm_lead_angle_deg: f64,
    /// Worm mesh friction coefficient while sliding.
    pub worm_friction_running: f64,
    /// Worm mesh friction coefficient at break-away (≥ running).
    pub worm_friction_breakaway: f64,
    /// Ball screw efficiency, rotation → thrust.
    pub ball_screw_efficiency: f64,
    /// Ball screw efficiency, thrust → rotation (back-driving).
    pub ball_screw_back_efficiency: f64,
    /// Gearbox efficiency, both ways.
    pub gearbox_efficiency: f64,
    /// Load-independent drag at the worm shaft while turning [N m].
    pub no_load_torque_running_n_m: f64,
    /// Load-independent drag at the worm shaft at break-away [N m] (≥ running).
    pub no_load_torque_breakaway_n_m: f64,
    /// Viscous drag at the worm shaft [N m s/rad].
    pub viscous_n_m_s_per_rad: f64,
}

impl DrivetrainParams {
    /// Checks every number; the error names the key.
    pub fn validate(&self) -> Result<(), (String, String)> {
        let key = |k: &str| format!("realistic.drivetrain.{k}");
        let lambda = self.worm_lead_angle_deg;
        if !(lambda.is_finite() && lambda > 0.0 && lambda < 45.0) {
            return Err((
                key("worm_lead_angle_deg"),
                format!("{lambda} must be in (0, 45)"),
            ));
        }
        for (k, v) in [
            ("worm_friction_running", self.worm_friction_running),
            ("worm_friction_breakaway", self.worm_friction_breakaway),
            (
                "no_load_torque_running_n_m",
                self.no_load_torque_running_n_m,
            ),
            (
                "no_load_torque_breakaway_n_m",
                self.no_load_torque_breakaway_n_m,
            ),
            ("viscous_n_m_s_per_rad", self.viscous_n_m_s_per_rad),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err((key(k), format!("{v} must be finite and >= 0")));
            }
        }
        if self.worm_friction_breakaway < self.worm_friction_running {
            return Err((
                key("worm_friction_breakaway"),
                "must not be below worm_friction_running".into(),
            ));
        }
        if self.no_load_torque_breakaway_n_m < self.no_load_torque_running_n_m {
            return Err((
                key("no_load_torque_breakaway_n_m"),
                "must not be below no_load_torque_running_n_m".into(),
            ));
        }
        // the worm must be able to drive at all: λ + φ < 90°
        let phi = self.worm_friction_breakaway.atan().to_degrees();
        if lambda + phi >= 89.0 {
            return Err((
                key("worm_friction_breakaway"),
                "lead angle plus friction angle must stay below 89 deg".into(),
            ));
        }
        for (k, v) in [
            ("ball_screw_efficiency", self.ball_screw_efficiency),
            (
                "ball_screw_back_efficiency",
                self.ball_screw_back_efficiency,
            ),
            ("gearbox_efficiency", self.gearbox_efficiency),
        ] {
            if !(v.is_finite() && v > 0.0 && v <= 1.0) {
                return Err((key(k), format!("{v} must be in (0, 1]")));
            }
        }
        Ok(())
    }
}

/// Efficiencies of a transmission in both directions of power flow.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Efficiency {
    /// Input drives the output (η_f, > 0).
    pub driving: f64,
    /// Output drives the input (η_b; ≤ 0: self-locking).
    pub back_driving: f64,
}

impl Efficiency {
    /// A worm of lead angle `lead_angle_rad` with friction coefficient `mu`.
    pub fn worm(lead_angle_rad: f64, mu: f64) -> Self {
        let phi = mu.atan();
        let t = lead_angle_rad.tan();
        Self {
            driving: t / (lead_angle_rad + phi).tan(),
            back_driving: (lead_angle_rad - phi).tan() / t,
        }
    }

    /// This stage followed by another of efficiencies `driving`, `back_driving` (both > 0).
    fn then(self, driving: f64, back_driving: f64) -> Self {
        Self {
            driving: self.driving * driving,
            back_driving: self.back_driving * back_driving,
        }
    }

    /// True when no load can back-drive it (η_b ≤ 0).
    pub fn self_locking(&self) -> bool {
        self.back_driving <= 0.0
    }

    /// Load-dependent friction coefficient for motion in direction `dir` (±1) under a load of
    /// sign `load_sign`: `1 − η_b` when the load pushes the way it moves, else `1/η_f − 1`.
    fn coefficient(&self, dir: f64, load: f64) -> f64 {
        if load * dir > 0.0 {
            1.0 - self.back_driving
        } else {
            1.0 / self.driving - 1.0
        }
    }
}

/// Coulomb friction by direction of motion: index 0 for motion in +, 1 for motion in −; the
/// running value while sliding, the break-away value that holds a body at rest.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DirectionalFriction {
    /// Friction while sliding [N m or N].
    pub running: [f64; 2],
    /// Largest friction at rest [N m or N].
    pub breakaway: [f64; 2],
}

impl DirectionalFriction {
    /// No friction.
    pub const NONE: DirectionalFriction = DirectionalFriction {
        running: [0.0; 2],
        breakaway: [0.0; 2],
    };

    /// The same friction `f` in every direction, running and at rest (Table 2's motor T_f).
    pub const fn constant(f: f64) -> Self {
        Self {
            running: [f; 2],
            breakaway: [f; 2],
        }
    }

    /// Index of a direction: 0 for + (and +0), 1 for − (and −0), as `f64::signum` splits.
    #[inline]
    pub fn index(dir: f64) -> usize {
        usize::from(dir.is_sign_negative())
    }

    /// Running friction for motion of sign `dir`.
    #[inline]
    pub fn running_for(&self, dir: f64) -> f64 {
        self.running[Self::index(dir)]
    }

    /// Break-away friction for a tendency of sign `dir`.
    #[inline]
    pub fn breakaway_for(&self, dir: f64) -> f64 {
        self.breakaway[Self::index(dir)]
    }

    /// Largest break-away value (the speed window of "at rest" is sized by it).
    pub fn max_breakaway(&self) -> f64 {
        self.breakaway[0].max(self.breakaway[1])
    }

    /// This friction plus `f` in every direction.
    pub fn plus(self, f: f64) -> Self {
        Self {
            running: self.running.map(|r| r + f),
            breakaway: self.breakaway.map(|b| b + f),
        }
    }
}

/// One jack's losses, with its spread applied.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Losses {
    /// Worm × ball screw × gearbox, running friction (referred to the motor).
    motor_running: Efficiency,
    /// The same at break-away.
    motor_breakaway: Efficiency,
    /// Worm × ball screw (the jackscrew side alone), running.
    jack_running: Efficiency,
    /// The same at break-away.
    jack_breakaway: Efficiency,
    /// Drag at the worm shaft [N m], running and break-away.
    drag_running_n_m: f64,
    drag_breakaway_n_m: f64,
    /// Viscous drag at the worm shaft [N m s/rad].
    viscous_n_m_s_per_rad: f64,
    /// Gear ratio between motor and worm shaft.
    ng: f64,
}

impl Losses {
    /// The losses of `p` with every friction scaled by `friction_factor` and the ball screw's
    /// and gearbox's losses (1 − η) by `efficiency_factor` (a jack's spread; 1, 1 = nominal).
    /// `ng` is the gear ratio motor : worm shaft.
    pub fn new(
        p: &DrivetrainParams,
        friction_factor: f64,
        efficiency_factor: f64,
        ng: f64,
    ) -> Self {
        let lambda = p.worm_lead_angle_deg.to_radians();
        let lossy = |eta: f64| (1.0 - (1.0 - eta) * efficiency_factor).clamp(1e-3, 1.0);
        let (screw_f, screw_b) = (
            lossy(p.ball_screw_efficiency),
            lossy(p.ball_screw_back_efficiency),
        );
        let gear = lossy(p.gearbox_efficiency);
        let worm_running = Efficiency::worm(lambda, p.worm_friction_running * friction_factor);
        let worm_breakaway = Efficiency::worm(lambda, p.worm_friction_breakaway * friction_factor);
        let jack_running = worm_running.then(screw_f, screw_b);
        let jack_breakaway = worm_breakaway.then(screw_f, screw_b);
        Self {
            motor_running: jack_running.then(gear, gear),
            motor_breakaway: jack_breakaway.then(gear, gear),
            jack_running,
            jack_breakaway,
            drag_running_n_m: p.no_load_torque_running_n_m * friction_factor,
            drag_breakaway_n_m: p.no_load_torque_breakaway_n_m * friction_factor,
            viscous_n_m_s_per_rad: p.viscous_n_m_s_per_rad * friction_factor,
            ng,
        }
    }

    /// Efficiencies of the whole chain referred to the motor: (running, break-away).
    pub fn motor_side(&self) -> (Efficiency, Efficiency) {
        (self.motor_running, self.motor_breakaway)
    }

    /// Efficiencies of the jackscrew side alone: (running, break-away).
    pub fn jack_side(&self) -> (Efficiency, Efficiency) {
        (self.jack_running, self.jack_breakaway)
    }

    /// The jack's friction at the motor shaft [N m] under the load torque `load_n_m` (the axial
    /// load reflected to the motor, F/(Ng·Nj), signed as the load pushes).
    pub fn at_motor(&self, load_n_m: f64) -> DirectionalFriction {
        let drag = |d: f64| d / self.ng;
        friction(
            self.motor_running,
            self.motor_breakaway,
            load_n_m,
            drag(self.drag_running_n_m),
            drag(self.drag_breakaway_n_m),
        )
    }

    /// The jackscrew side's friction on the travel \[N\] under the load force `load_n` (coupling
    /// broken: worm and ball screw only); `nj` is the jackscrew ratio [rad/m].
    pub fn at_jackscrew(&self, load_n: f64, nj: f64) -> DirectionalFriction {
        friction(
            self.jack_running,
            self.jack_breakaway,
            load_n,
            self.drag_running_n_m * nj,
            self.drag_breakaway_n_m * nj,
        )
    }

    /// Viscous drag referred to the motor shaft [N m s/rad] (÷ Ng²).
    pub fn viscous_at_motor(&self) -> f64 {
        self.viscous_n_m_s_per_rad / (self.ng * self.ng)
    }

    /// Viscous drag on the travel [N s/m] (× Nj²) for the decoupled jackscrew side.
    pub fn viscous_at_jackscrew(&self, nj: f64) -> f64 {
        self.viscous_n_m_s_per_rad * nj * nj
    }
}

fn friction(
    running: Efficiency,
    breakaway: Efficiency,
    load: f64,
    drag_running: f64,
    drag_breakaway: f64,
) -> DirectionalFriction {
    let m = load.abs();
    let by =
        |e: Efficiency, drag: f64| [1.0, -1.0].map(|dir: f64| e.coefficient(dir, load) * m + drag);
    DirectionalFriction {
        running: by(running, drag_running),
        breakaway: by(breakaway, drag_breakaway),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params() -> DrivetrainParams {
        DrivetrainParams {
            worm_lead_angle_deg: 5.5,
            worm_friction_running: 0.06,
            worm_friction_breakaway: 0.10,
            ball_screw_efficiency: 0.90,
            ball_screw_back_efficiency: 0.85,
            gearbox_efficiency: 0.94,
            no_load_torque_running_n_m: 0.4,
            no_load_torque_breakaway_n_m: 0.6,
            viscous_n_m_s_per_rad: 0.015,
        }
    }

    #[test]
    fn worm_efficiency_and_self_locking_follow_the_friction_angle() {
        let l = 5.5_f64.to_radians();
        // tan 5.5° / tan(5.5° + atan 0.06) = 0.09629 / 0.15721
        let e = Efficiency::worm(l, 0.06);
        assert!((e.driving - 0.6125).abs() < 1e-4, "{e:?}");
        assert!((e.back_driving - 0.3747).abs() < 1e-4, "{e:?}");
        assert!(!e.self_locking());
        // φ = atan 0.10 = 5.71° > λ: self-locking
        assert!(Efficiency::worm(l, 0.10).self_locking());
        // exactly at φ = λ the back-driving efficiency is zero
        assert!(Efficiency::worm(l, l.tan()).back_driving.abs() < 1e-12);
        // no friction: both ways lossless
        let free = Efficiency::worm(l, 0.0);
        assert!((free.driving - 1.0).abs() < 1e-12 && (free.back_driving - 1.0).abs() < 1e-12);
    }

    #[test]
    fn friction_depends_on_whether_the_load_drives() {
        let p = params();
        let losses = Losses::new(&p, 1.0, 1.0, 16.0);
        let (run, brk) = losses.motor_side();
        // a load pushing − (gravity on a z jack): motion − is overhauling, motion + lifts
        let tau = -0.132;
        let f = losses.at_motor(tau);
        let drag_run = 0.4 / 16.0;
        let drag_brk = 0.6 / 16.0;
        let lift = (1.0 / run.driving - 1.0) * 0.132 + drag_run;
        let lower = (1.0 - run.back_driving) * 0.132 + drag_run;
        assert!((f.running_for(1.0) - lift).abs() < 1e-12);
        assert!((f.running_for(-1.0) - lower).abs() < 1e-12);
        // break-away above running, both ways
        assert!(f.breakaway_for(1.0) > f.running_for(1.0));
        assert!(f.breakaway_for(-1.0) > f.running_for(-1.0));
        // the break-away chain is self-locking: at rest it holds more than the load itself
        assert!(brk.self_locking());
        assert!(f.breakaway_for(-1.0) - drag_brk >= 0.132);
        // running, it is not: moving, the load is held back by less than itself
        assert!(f.running_for(-1.0) - drag_run < 0.132);
        // without load only the drag is left, the same both ways
        let idle = losses.at_motor(0.0);
        assert_eq!(idle.running, [drag_run; 2]);
        assert_eq!(idle.breakaway, [drag_brk; 2]);
    }

    #[test]
    fn spread_scales_friction_and_losses() {
        let p = params();
        let nominal = Losses::new(&p, 1.0, 1.0, 16.0);
        let rough = Losses::new(&p, 1.15, 1.0, 16.0);
        assert!(rough.at_motor(-0.1).running_for(-1.0) > nominal.at_motor(-0.1).running_for(-1.0));
        let lossy = Losses::new(&p, 1.0, 2.0, 16.0);
        let (n, _) = nominal.jack_side();
        let (l, _) = lossy.jack_side();
        // twice the ball screw's loss: 0.8 instead of 0.9
        assert!((l.driving / n.driving - 0.8 / 0.9).abs() < 1e-12);
    }

    #[test]
    fn bad_values_name_their_key() {
        let mut p = params();
        assert!(p.validate().is_ok());
        p.worm_friction_breakaway = 0.05;
        assert_eq!(
            p.validate().err().map(|e| e.0),
            Some("realistic.drivetrain.worm_friction_breakaway".to_string())
        );
        let mut p = params();
        p.gearbox_efficiency = 1.2;
        assert_eq!(
            p.validate().err().map(|e| e.0),
            Some("realistic.drivetrain.gearbox_efficiency".to_string())
        );
    }
}
