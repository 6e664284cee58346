//! The motor holding brake as a device (realistic profile).
//!
//! Spring-applied, electrically released: the firmware's brake output energises the coil
//! (bit set = released). The brake follows its coil only after a delay (release: the armature
//! must be pulled in; engage: the field must decay), and an engaged brake holds the motor shaft
//! only up to its holding torque; above it, it slips, taking the holding torque as friction.
//! The e-stop chain and the watchdog relay de-energise the coil like a cleared output.
//!
//! In the `ideal` profile there is no brake device: a set brake holds the shaft at once and
//! without limit, as before.

use serde::{Deserialize, Serialize};

/// `[realistic.brakes]`: one brake per motor (six jacks, two rotation drives).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BrakeParams {
    /// Torque the engaged brake holds before it slips [N m].
    pub holding_torque_n_m: f64,
    /// Coil energised → brake free \[s\].
    pub release_delay_s: f64,
    /// Coil de-energised → brake holding \[s\].
    pub engage_delay_s: f64,
}

impl BrakeParams {
    /// Checks every number; the error names the key.
    pub fn validate(&self) -> Result<(), (String, String)> {
        for (k, v, positive) in [
            ("holding_torque_n_m", self.holding_torque_n_m, true),
            ("release_delay_s", self.release_delay_s, false),
            ("engage_delay_s", self.engage_delay_s, false),
        ] {
            let ok = v.is_finite() && if positive { v > 0.0 } else { v >= 0.0 };
            if !ok {
                return Err((format!("realistic.brakes.{k}"), format!("{v} out of range")));
            }
        }
        Ok(())
    }
}

/// What a brake does over one step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BrakeSpan {
    /// Engaged at the start of the step.
    pub engaged_at_start: bool,
    /// The brake changes state this long after the start of the step \[s\] (`None`: not in
    /// this step).
    pub switches_after_s: Option<f64>,
}

impl BrakeSpan {
    /// Engaged at every instant of the step.
    pub fn engaged_throughout(&self) -> bool {
        self.engaged_at_start && self.switches_after_s.is_none()
    }

    /// Released at every instant of the step.
    pub fn released_throughout(&self) -> bool {
        !self.engaged_at_start && self.switches_after_s.is_none()
    }

    /// Engaged at time `t_s` into the step.
    pub fn engaged_at(&self, t_s: f64) -> bool {
        match self.switches_after_s {
            Some(s) if t_s >= s => !self.engaged_at_start,
            _ => self.engaged_at_start,
        }
    }
}

/// One brake with its delay state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Brake {
    params: BrakeParams,
    engaged: bool,
    /// Time left until the brake reaches the state its coil asks for [s].
    pending_s: Option<f64>,
    /// The coil's last command: released.
    coil_released: bool,
}

impl Brake {
    /// An engaged brake with its coil off (power-up).
    pub fn new(params: BrakeParams) -> Self {
        Self {
            params,
            engaged: true,
            pending_s: None,
            coil_released: false,
        }
    }

    /// Engaged now.
    pub fn engaged(&self) -> bool {
        self.engaged
    }

    /// Its holding torque [N m].
    pub fn holding_torque_n_m(&self) -> f64 {
        self.params.holding_torque_n_m
    }

    /// Sets the brake to a settled state (`engaged` or released) with its coil agreeing.
    pub fn settle(&mut self, engaged: bool) {
        self.engaged = engaged;
        self.coil_released = !engaged;
        self.pending_s = None;
    }

    /// Advances `dt_s` with the coil `release` command held; returns what the brake does over
    /// the step. A command that reverses before the brake has followed restarts the delay.
    pub fn step(&mut self, release: bool, dt_s: f64) -> BrakeSpan {
        if release != self.coil_released {
            self.coil_released = release;
            let wanted_engaged = !release;
            self.pending_s = if wanted_engaged == self.engaged {
                None
            } else if release {
                Some(self.params.release_delay_s)
            } else {
                Some(self.params.engage_delay_s)
            };
        }
        let engaged_at_start = self.engaged;
        match self.pending_s {
            Some(left) if left < dt_s => {
                self.engaged = !self.engaged;
                self.pending_s = None;
                BrakeSpan {
                    engaged_at_start,
                    switches_after_s: Some(left),
                }
            }
            Some(left) => {
                self.pending_s = Some(left - dt_s);
                BrakeSpan {
                    engaged_at_start,
                    switches_after_s: None,
                }
            }
            None => BrakeSpan {
                engaged_at_start,
                switches_after_s: None,
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn brake() -> Brake {
        Brake::new(BrakeParams {
            holding_torque_n_m: 4.5,
            release_delay_s: 0.05,
            engage_delay_s: 0.025,
        })
    }

    #[test]
    fn release_and_engage_follow_their_delays() {
        let mut b = brake();
        // released at t = 0: free only after 50 ms, i.e. 10 ms into the third 20 ms step
        assert!(b.step(true, 0.02).engaged_throughout());
        assert!(b.step(true, 0.02).engaged_throughout());
        let s = b.step(true, 0.02);
        assert!(s.engaged_at_start);
        let at = s.switches_after_s.unwrap_or(f64::NAN);
        assert!((at - 0.01).abs() < 1e-12, "{at}");
        assert!(s.engaged_at(0.005) && !s.engaged_at(0.015));
        assert!(b.step(true, 0.02).released_throughout());
        // set: holding 25 ms later, 5 ms into the second step
        assert!(b.step(false, 0.02).released_throughout());
        let s = b.step(false, 0.02);
        assert!((s.switches_after_s.unwrap_or(f64::NAN) - 0.005).abs() < 1e-12);
        assert!(b.engaged());
    }

    #[test]
    fn a_command_reversed_in_time_changes_nothing() {
        let mut b = brake();
        assert!(b.step(true, 0.02).engaged_throughout());
        // set again before the 50 ms are up: the brake never let go
        assert!(b.step(false, 0.02).engaged_throughout());
        assert!(b.step(false, 0.1).engaged_throughout());
        assert!(b.engaged());
    }
}
