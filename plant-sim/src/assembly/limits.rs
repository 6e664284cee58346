//! Limit switches and hard end stops along one axis.
//!
//! Outside each soft travel limit (Table 1 for the jacks; the rotation range for the rotation
//! axis) an axis carries, in this order: a pre-limit switch, a final-limit switch, and a hard end
//! stop. The distances beyond the soft limit are illustrative (`assembly.toml`, section
//! `[limits]`); what matters for the controller is the order
//! `soft < pre-limit < final limit < end stop`, which [`AxisLimits::validate`] enforces.
//!
//! A switch is tripped while the position is at or beyond it ([`LimitSwitches`]); how the four
//! switches are wired to the controller's inputs is the cabinet's business (`hal_mock::wiring`).
//! Positions are in the axis's unit: metres for a jack, degrees for the rotation axis.

use serde::{Deserialize, Serialize};

/// Which switch of an axis (the four limit switches each axis carries).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LimitSwitch {
    /// Pre-limit in the positive direction.
    PrePos,
    /// Pre-limit in the negative direction.
    PreNeg,
    /// Final limit in the positive direction.
    FinalPos,
    /// Final limit in the negative direction.
    FinalNeg,
}

impl LimitSwitch {
    /// The four switches of an axis.
    pub const ALL: [LimitSwitch; 4] = [
        LimitSwitch::PrePos,
        LimitSwitch::PreNeg,
        LimitSwitch::FinalPos,
        LimitSwitch::FinalNeg,
    ];

    const fn index(self) -> usize {
        match self {
            LimitSwitch::PrePos => 0,
            LimitSwitch::PreNeg => 1,
            LimitSwitch::FinalPos => 2,
            LimitSwitch::FinalNeg => 3,
        }
    }
}

/// A set of an axis's switches: which are tripped (or, for a fault, which are affected).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LimitSwitches {
    on: [bool; 4],
}

impl LimitSwitches {
    /// No switch.
    pub const NONE: LimitSwitches = LimitSwitches { on: [false; 4] };

    /// Whether `switch` is in the set.
    pub const fn contains(self, switch: LimitSwitch) -> bool {
        self.on[switch.index()]
    }

    /// Puts `switch` in the set (`on`) or takes it out.
    pub fn set(&mut self, switch: LimitSwitch, on: bool) {
        if let Some(s) = self.on.get_mut(switch.index()) {
            *s = on;
        }
    }

    /// This set with `switch` added.
    pub fn with(mut self, switch: LimitSwitch) -> Self {
        self.set(switch, true);
        self
    }

    /// What the wires read: the switches of `self` that have not failed open, and every switch
    /// whose wire is broken.
    pub fn as_read(self, failed_open: LimitSwitches, wire_broken: LimitSwitches) -> Self {
        let mut read = Self::NONE;
        for s in LimitSwitch::ALL {
            let tripped = self.contains(s) && !failed_open.contains(s);
            read.set(s, tripped || wire_broken.contains(s));
        }
        read
    }

    /// True when no switch is in the set.
    pub fn is_empty(self) -> bool {
        self == Self::NONE
    }
}

/// Distances beyond the soft limit, in the axis's unit (m or deg).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LimitMargins {
    /// Soft limit to pre-limit switch.
    pub pre_limit: f64,
    /// Soft limit to final-limit switch.
    pub final_limit: f64,
    /// Soft limit to the hard end stop.
    pub end_stop: f64,
}

/// The switch and stop positions of one axis, in the axis's unit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AxisLimits {
    /// Soft limit, negative end (the controller's).
    pub soft_min: f64,
    /// Soft limit, positive end.
    pub soft_max: f64,
    /// Pre-limit switch, negative end.
    pub pre_min: f64,
    /// Pre-limit switch, positive end.
    pub pre_max: f64,
    /// Final-limit switch, negative end.
    pub final_min: f64,
    /// Final-limit switch, positive end.
    pub final_max: f64,
    /// Hard end stop, negative end.
    pub stop_min: f64,
    /// Hard end stop, positive end.
    pub stop_max: f64,
}

/// Why a set of limits was refused: the axis name and what is wrong.
#[derive(Clone, Debug, PartialEq)]
pub struct LimitsError(pub String);

impl std::fmt::Display for LimitsError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "limits: {}", self.0)
    }
}

impl std::error::Error for LimitsError {}

impl AxisLimits {
    /// Limits placed `margins` beyond the soft limits `soft_min..soft_max`.
    pub fn beyond_soft(soft_min: f64, soft_max: f64, margins: &LimitMargins) -> Self {
        Self {
            soft_min,
            soft_max,
            pre_min: soft_min - margins.pre_limit,
            pre_max: soft_max + margins.pre_limit,
            final_min: soft_min - margins.final_limit,
            final_max: soft_max + margins.final_limit,
            stop_min: soft_min - margins.end_stop,
            stop_max: soft_max + margins.end_stop,
        }
    }

    /// Checks `stop_min < final_min < pre_min < soft_min < soft_max < pre_max < final_max <
    /// stop_max`, all finite; `axis` names the axis in the error.
    pub fn validate(&self, axis: &str) -> Result<(), LimitsError> {
        let order = [
            ("stop_min", self.stop_min),
            ("final_min", self.final_min),
            ("pre_min", self.pre_min),
            ("soft_min", self.soft_min),
            ("soft_max", self.soft_max),
            ("pre_max", self.pre_max),
            ("final_max", self.final_max),
            ("stop_max", self.stop_max),
        ];
        if let Some((key, _)) = order.iter().find(|(_, v)| !v.is_finite()) {
            return Err(LimitsError(format!("{axis}.{key} is not finite")));
        }
        for pair in order.windows(2) {
            if let [(ka, a), (kb, b)] = pair {
                if a >= b {
                    return Err(LimitsError(format!(
                        "{axis}: {ka} ({a}) must be below {kb} ({b})"
                    )));
                }
            }
        }
        Ok(())
    }

    /// The switches tripped at `position`.
    pub fn tripped(&self, position: f64) -> LimitSwitches {
        let mut s = LimitSwitches::NONE;
        s.set(LimitSwitch::PrePos, position >= self.pre_max);
        s.set(LimitSwitch::PreNeg, position <= self.pre_min);
        s.set(LimitSwitch::FinalPos, position >= self.final_max);
        s.set(LimitSwitch::FinalNeg, position <= self.final_min);
        s
    }

    /// True when `position` is past either final limit.
    pub fn beyond_final(&self, position: f64) -> bool {
        position > self.final_max || position < self.final_min
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn z() -> AxisLimits {
        let m = LimitMargins {
            pre_limit: 0.003,
            final_limit: 0.006,
            end_stop: 0.010,
        };
        AxisLimits::beyond_soft(-0.1143, 0.10668, &m)
    }

    #[test]
    fn switches_trip_in_order() {
        let l = z();
        assert!(l.validate("z").is_ok());
        let none = LimitSwitches::NONE;
        assert_eq!(l.tripped(0.0), none);
        assert_eq!(l.tripped(0.108), none);
        assert_eq!(l.tripped(0.1097), none.with(LimitSwitch::PrePos));
        assert_eq!(
            l.tripped(0.1127),
            none.with(LimitSwitch::PrePos).with(LimitSwitch::FinalPos)
        );
        assert_eq!(l.tripped(-0.1175), none.with(LimitSwitch::PreNeg));
        assert_eq!(
            l.tripped(-0.121),
            none.with(LimitSwitch::PreNeg).with(LimitSwitch::FinalNeg)
        );
        assert!(l.beyond_final(0.113) && !l.beyond_final(0.112));
    }

    #[test]
    fn failed_and_broken_switches_change_what_is_read() {
        let none = LimitSwitches::NONE;
        let tripped = none.with(LimitSwitch::PrePos).with(LimitSwitch::FinalPos);
        let failed = none.with(LimitSwitch::FinalPos);
        let broken = none.with(LimitSwitch::PreNeg);
        assert_eq!(
            tripped.as_read(failed, broken),
            none.with(LimitSwitch::PrePos).with(LimitSwitch::PreNeg)
        );
        assert!(none.as_read(none, none).is_empty());
    }

    #[test]
    fn disordered_limits_are_refused() {
        let m = LimitMargins {
            pre_limit: 0.006,
            final_limit: 0.003,
            end_stop: 0.010,
        };
        let e = AxisLimits::beyond_soft(-0.1, 0.1, &m).validate("y1");
        assert!(matches!(e, Err(LimitsError(s)) if s.contains("final_min")));
    }
}
