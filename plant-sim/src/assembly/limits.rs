//! Limit switches and hard end stops along one axis.
//!
//! Outside each soft travel limit (Table 1 for the jacks; the rotation range for the rotation
//! axis) an axis carries, in this order: a pre-limit switch, a final-limit switch, and a hard end
//! stop. The distances beyond the soft limit are illustrative (`assembly.toml`, section
//! `[limits]`); what matters for the controller is the order
//! `soft < pre-limit < final limit < end stop`, which [`AxisLimits::validate`] enforces.
//!
//! A switch is tripped while the position is at or beyond it, and reads as the
//! `firmware::image::LIMIT_*` bits. Positions are in the axis's unit: metres for a jack,
//! degrees for the rotation axis.

use serde::{Deserialize, Serialize};

use super::faults::LimitSwitch;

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

    /// The switches tripped at `position` (`LIMIT_*` bits).
    pub fn switch_bits(&self, position: f64) -> u8 {
        let mut bits = 0;
        if position >= self.pre_max {
            bits |= LimitSwitch::PrePos.bit();
        }
        if position <= self.pre_min {
            bits |= LimitSwitch::PreNeg.bit();
        }
        if position >= self.final_max {
            bits |= LimitSwitch::FinalPos.bit();
        }
        if position <= self.final_min {
            bits |= LimitSwitch::FinalNeg.bit();
        }
        bits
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
        assert_eq!(l.switch_bits(0.0), 0);
        assert_eq!(l.switch_bits(0.108), 0);
        assert_eq!(l.switch_bits(0.1097), LimitSwitch::PrePos.bit());
        assert_eq!(
            l.switch_bits(0.1127),
            LimitSwitch::PrePos.bit() | LimitSwitch::FinalPos.bit()
        );
        assert_eq!(l.switch_bits(-0.1175), LimitSwitch::PreNeg.bit());
        assert_eq!(
            l.switch_bits(-0.121),
            LimitSwitch::PreNeg.bit() | LimitSwitch::FinalNeg.bit()
        );
        assert!(l.beyond_final(0.113) && !l.beyond_final(0.112));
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
