//! The article's parameters (Tables 1-4 and the loop constants of its text), loaded from TOML.
//!
//! The built-in set is the file `plant-sim/params/article.toml`, compiled in with
//! `include_str!`, so every program runs with no arguments; a user edits a copy of that file
//! and loads it with [`Params::from_file`]. Every key is required (unknown keys are refused, so a
//! misspelt key cannot silently fall back to a default) and every number must be finite and
//! non-negative (the travel minimums negative); the error names the offending key.
//!
//! TOML parsing uses the `toml` crate with `serde` derive: the standard, well-kept pair for
//! configuration files in Rust.

use std::f64::consts::PI;
use std::fmt;
use std::path::Path;

use serde::{Deserialize, Serialize};

/// The text of the built-in parameter file.
pub const ARTICLE_TOML: &str = include_str!("../params/article.toml");

/// One of the three translation axes; it fixes how many jacks share the moving mass.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Axis {
    /// One x jack.
    X,
    /// Two y jacks (y1, y2).
    Y,
    /// Three z jacks (z1, z2, z3).
    Z,
}

impl Axis {
    /// Number of jacks that carry the subreflector in this axis (Table 1: 1 x, 2 y, 3 z).
    pub fn jacks(self) -> u32 {
        match self {
            Axis::X => 1,
            Axis::Y => 2,
            Axis::Z => 3,
        }
    }

    /// Lower-case name ("x", "y", "z").
    pub fn name(self) -> &'static str {
        match self {
            Axis::X => "x",
            Axis::Y => "y",
            Axis::Z => "z",
        }
    }
}

/// Table 1: subreflector positioner parameters and specifications.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)] // each field is documented with its source in article.toml
pub struct Positioner {
    pub subreflector_diameter_m: f64,
    pub torus_diameter_m: f64,
    pub subreflector_mass_kg: f64,
    pub torus_mass_kg: f64,
    pub inertia_xy_kg_m2: f64,
    pub inertia_z_kg_m2: f64,
    pub jack_assembly_mass_kg: f64,
    pub gravity_load_n: f64,
    pub gravity_load_z_jacks_n: f64,
    pub gravity_load_y_jacks_n: f64,
    pub gravity_load_x_jack_n: f64,
    pub ice_load_n: f64,
    pub beam_stiffness_n_per_m: f64,
    pub axis_acceleration_m_per_s2: f64,
    pub linear_speed_m_per_s: f64,
    pub rotation_speed_max_deg_per_s: f64,
    pub rotation_acceleration_min_deg_per_s2: f64,
    pub linear_accuracy_m: f64,
    pub rotation_accuracy_deg: f64,
    pub x_travel_min_m: f64,
    pub x_travel_max_m: f64,
    pub y_travel_min_m: f64,
    pub y_travel_max_m: f64,
    pub z_travel_min_m: f64,
    pub z_travel_max_m: f64,
}

/// Table 2: motor parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)] // each field is documented with its source in article.toml
pub struct Motor {
    pub continuous_power_kw: f64,
    pub max_operating_speed_rpm: f64,
    pub max_speed_rpm: f64,
    pub continuous_torque_n_m: f64,
    pub peak_torque_n_m: f64,
    pub peak_torque_alt_n_m: f64,
    pub resistance_ohm: f64,
    pub inductance_h: f64,
    pub inertia_kg_m2: f64,
    pub static_friction_n_m: f64,
    pub viscous_damping_n_m_s_per_rad: f64,
    pub motor_constant_n_m_per_sqrt_w: f64,
    pub back_emf_v_s_per_rad: f64,
    pub torque_constant_n_m_per_a: f64,
}

/// Table 3: gearbox, coupling, jackscrew and universal joint.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)] // each field is documented with its source in article.toml
pub struct Drivetrain {
    pub gearbox_inertia_kg_m2: f64,
    pub coupling_inertia_kg_m2: f64,
    pub jackscrew_inertia_kg_m2: f64,
    pub gearbox_stiffness_n_m_per_rad: f64,
    pub coupling_stiffness_n_m_per_rad: f64,
    pub jackscrew_stiffness_n_m_per_rad: f64,
    pub universal_joint_stiffness_n_m_per_rad: f64,
    pub gear_ratio: f64,
    pub jackscrew_rev_per_m: f64,
}

/// Table 4: the servo amplifier, and the resolver scale of Sec. III.E.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)] // each field is documented with its source in article.toml
pub struct Amplifier {
    pub input_range_v: f64,
    pub resolver_volts_v: f64,
    pub resolver_speed_rpm: f64,
    pub gain_v_per_v: f64,
    pub bandwidth_hz: f64,
}

/// Loop constants from the article's text (Sec. V).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)] // each field is documented with its source in article.toml
pub struct Loops {
    pub position_gain_per_s: f64,
    pub position_sample_s: f64,
    pub rate_sample_s: f64,
}

/// This project's HIL conventions (not from the article).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Hil {
    /// Rate-loop input [rad/s "as volts"] per DAC volt: the resolver scale, 47.12 rad/s per V.
    pub dac_rad_per_s_per_v: f64,
    /// The axis whose jack the article's analysis is done for (the article: z).
    pub analysis_axis: Axis,
}

/// Every number of the article's Tables 1-4 and loop constants.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Params {
    /// Table 1.
    pub positioner: Positioner,
    /// Table 2.
    pub motor: Motor,
    /// Table 3.
    pub drivetrain: Drivetrain,
    /// Table 4.
    pub amplifier: Amplifier,
    /// Sec. V loop constants.
    pub loops: Loops,
    /// HIL conventions.
    pub hil: Hil,
}

/// Why a parameter set was refused.
#[derive(Debug, Clone, PartialEq)]
pub enum ParamsError {
    /// The file could not be read.
    Io {
        /// The path tried.
        path: String,
        /// The operating system's reason.
        reason: String,
    },
    /// Not valid TOML, a key missing or unknown, or a value of the wrong type (the message
    /// names the key and the line).
    Parse(String),
    /// A value that is non-finite, negative, zero where it must be positive, or out of order.
    Invalid {
        /// The full key, e.g. `motor.resistance_ohm`.
        key: String,
        /// The value found.
        value: f64,
        /// What is required.
        reason: &'static str,
    },
}

impl fmt::Display for ParamsError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ParamsError::Io { path, reason } => write!(f, "cannot read {path}: {reason}"),
            ParamsError::Parse(msg) => write!(f, "bad parameter file: {msg}"),
            ParamsError::Invalid { key, value, reason } => {
                write!(f, "parameter `{key}` = {value}: {reason}")
            }
        }
    }
}

impl std::error::Error for ParamsError {}

impl Params {
    /// The article's parameter set (the built-in `article.toml`).
    pub fn article() -> Params {
        match Self::from_toml_str(ARTICLE_TOML) {
            Ok(p) => p,
            // The built-in file is checked by a unit test; reaching this is a build defect.
            Err(e) => panic!("built-in article.toml is invalid: {e}"),
        }
    }

    /// Parse and validate a parameter file's text.
    pub fn from_toml_str(text: &str) -> Result<Params, ParamsError> {
        let p: Params = toml::from_str(text).map_err(|e| ParamsError::Parse(e.to_string()))?;
        p.validate()?;
        Ok(p)
    }

    /// Read, parse and validate a parameter file.
    pub fn from_file(path: impl AsRef<Path>) -> Result<Params, ParamsError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|e| ParamsError::Io {
            path: path.display().to_string(),
            reason: e.to_string(),
        })?;
        Self::from_toml_str(&text)
    }

    /// The set as TOML text (round-trips through [`Params::from_toml_str`]).
    pub fn to_toml_string(&self) -> String {
        toml::to_string(self).unwrap_or_default()
    }

    /// Check every number: finite and non-negative; divisors strictly positive; travel
    /// minimums negative and maximums positive. The first bad key in file order is named.
    pub fn validate(&self) -> Result<(), ParamsError> {
        for (key, value) in self.entries() {
            if !value.is_finite() {
                return Err(invalid(&key, value, "must be finite"));
            }
            let is_min = key.ends_with("_travel_min_m");
            if is_min {
                if value >= 0.0 {
                    return Err(invalid(&key, value, "a travel minimum must be negative"));
                }
            } else if value < 0.0 {
                return Err(invalid(&key, value, "must not be negative"));
            } else if value == 0.0 && POSITIVE_KEYS.contains(&key.as_str()) {
                return Err(invalid(&key, value, "must be positive"));
            }
        }
        Ok(())
    }

    /// Every numeric entry with its full dotted key (`motor.resistance_ohm`), in file order:
    /// serde walks the structure, so a new key needs no list of its own.
    pub fn entries(&self) -> Vec<(String, f64)> {
        // Serializing plain numbers and strings into a TOML table cannot fail.
        toml::Table::try_from(self).map_or_else(|_| Vec::new(), |table| collect_numbers(&table))
    }

    // ---- derived quantities of eq. 5, 8 and the moving mass --------------------------------

    /// Je = Jm + Jg [kg m²] (eq. 5).
    pub fn je_kg_m2(&self) -> f64 {
        self.motor.inertia_kg_m2 + self.drivetrain.gearbox_inertia_kg_m2
    }

    /// Ke = Kg·Kc/(Kg+Kc) [N m/rad] (eq. 5): gearbox and coupling springs in series.
    pub fn ke_n_m_per_rad(&self) -> f64 {
        let kg = self.drivetrain.gearbox_stiffness_n_m_per_rad;
        let kc = self.drivetrain.coupling_stiffness_n_m_per_rad;
        kg * kc / (kg + kc)
    }

    /// Nj [rad/m] (eq. 8): 2π·2667 rad/m, i.e. 0.375 mm of travel per jackscrew revolution.
    pub fn nj_rad_per_m(&self) -> f64 {
        2.0 * PI * self.drivetrain.jackscrew_rev_per_m
    }

    /// Motor radians per metre of jack travel, Ng·Nj [rad/m].
    pub fn motor_rad_per_m(&self) -> f64 {
        self.drivetrain.gear_ratio * self.nj_rad_per_m()
    }

    /// Moving mass Ms of one jack of `axis` \[kg\]: (subreflector + torus) / jacks of the axis,
    /// plus the 280 kg of spindle, motor, gearbox, clutch and universal joint.
    pub fn moving_mass_kg(&self, axis: Axis) -> f64 {
        let shared = self.positioner.subreflector_mass_kg + self.positioner.torus_mass_kg;
        shared / f64::from(axis.jacks()) + self.positioner.jack_assembly_mass_kg
    }

    /// Resolver feedback scale [V per rad/s]: 8 V per 3600 r/min = 0.02122 V s/rad.
    pub fn resolver_v_per_rad_per_s(&self) -> f64 {
        self.amplifier.resolver_volts_v / rpm_to_rad_per_s(self.amplifier.resolver_speed_rpm)
    }

    /// The article's parameters with motor and gearbox inertia multiplied by `factor`
    /// (the sensitivity study of Sec. V.B / Fig. 7 and 10 uses 2).
    pub fn with_inertia_scaled(&self, factor: f64) -> Params {
        let mut p = self.clone();
        p.motor.inertia_kg_m2 *= factor;
        p.drivetrain.gearbox_inertia_kg_m2 *= factor;
        p
    }
}

/// r/min to rad/s.
pub fn rpm_to_rad_per_s(rpm: f64) -> f64 {
    rpm * 2.0 * PI / 60.0
}

/// rad/s to r/min.
pub fn rad_per_s_to_rpm(rad_per_s: f64) -> f64 {
    rad_per_s * 60.0 / (2.0 * PI)
}

/// Quantities the model divides by, or multiplies the plant with: they must be positive.
const POSITIVE_KEYS: [&str; 16] = [
    "motor.inductance_h",
    "motor.resistance_ohm",
    "motor.inertia_kg_m2",
    "motor.torque_constant_n_m_per_a",
    "drivetrain.coupling_inertia_kg_m2",
    "drivetrain.gearbox_stiffness_n_m_per_rad",
    "drivetrain.coupling_stiffness_n_m_per_rad",
    "drivetrain.jackscrew_stiffness_n_m_per_rad",
    "drivetrain.gear_ratio",
    "drivetrain.jackscrew_rev_per_m",
    "amplifier.resolver_volts_v",
    "amplifier.resolver_speed_rpm",
    "amplifier.bandwidth_hz",
    "loops.position_sample_s",
    "loops.rate_sample_s",
    "hil.dac_rad_per_s_per_v",
];

/// Every leaf (non-table value) of `table` with its dotted key (`motor.resistance_ohm`), in
/// the table's (file) order: the one walk over a parameter file's keys.
pub fn toml_leaves(table: &toml::Table) -> Vec<(String, &toml::Value)> {
    fn walk<'a>(prefix: &str, table: &'a toml::Table, out: &mut Vec<(String, &'a toml::Value)>) {
        for (name, value) in table {
            let key = if prefix.is_empty() {
                name.clone()
            } else {
                format!("{prefix}.{name}")
            };
            match value {
                toml::Value::Table(t) => walk(&key, t, out),
                v => out.push((key, v)),
            }
        }
    }
    let mut out = Vec::new();
    walk("", table, &mut out);
    out
}

/// The numeric leaves of `table` ([`toml_leaves`]), integers as floats.
fn collect_numbers(table: &toml::Table) -> Vec<(String, f64)> {
    toml_leaves(table)
        .into_iter()
        .filter_map(|(key, v)| match v {
            toml::Value::Float(x) => Some((key, *x)),
            toml::Value::Integer(x) => Some((key, *x as f64)),
            _ => None,
        })
        .collect()
}

fn invalid(key: &str, value: f64, reason: &'static str) -> ParamsError {
    ParamsError::Invalid {
        key: key.to_string(),
        value,
        reason,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn article_file_loads_and_has_every_table_value() {
        let p = Params::article();
        assert_eq!(p.entries().len(), 57);
        assert_eq!(p.motor.resistance_ohm, 2.48);
        assert_eq!(p.motor.inductance_h, 0.038);
        assert_eq!(p.drivetrain.gear_ratio, 16.0);
        assert_eq!(p.amplifier.gain_v_per_v, 0.45);
        assert_eq!(p.hil.analysis_axis, Axis::Z);
    }

    #[test]
    fn derived_quantities() {
        let p = Params::article();
        assert!((p.je_kg_m2() - 0.0003429).abs() < 1e-12);
        // 137536·40447/177983 = 31255.34 N m/rad
        assert!(
            (p.ke_n_m_per_rad() - 31_255.34).abs() < 0.01,
            "{}",
            p.ke_n_m_per_rad()
        );
        assert!(
            (p.nj_rad_per_m() - 16_757.26).abs() < 0.01,
            "{}",
            p.nj_rad_per_m()
        );
        assert!((p.moving_mass_kg(Axis::Z) - (10_600.0 / 3.0 + 280.0)).abs() < 1e-9);
        assert!((p.moving_mass_kg(Axis::Y) - 5_580.0).abs() < 1e-9);
        assert!((p.moving_mass_kg(Axis::X) - 10_880.0).abs() < 1e-9);
        assert!((p.resolver_v_per_rad_per_s() - 8.0 / 376.991_118_430_775_2).abs() < 1e-12);
        // the DAC convention equals the resolver scale
        assert!((p.hil.dac_rad_per_s_per_v * p.resolver_v_per_rad_per_s() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn every_key_of_the_file_is_walked_in_file_order() {
        let keys: Vec<String> = Params::article()
            .entries()
            .into_iter()
            .map(|(k, _)| k)
            .collect();
        assert_eq!(
            keys.first().map(String::as_str),
            Some("positioner.subreflector_diameter_m")
        );
        assert_eq!(
            keys.last().map(String::as_str),
            Some("hil.dac_rad_per_s_per_v")
        );
        // every `key = number` line of the file appears, in the same order
        let mut section = String::new();
        let mut in_file = Vec::new();
        for line in ARTICLE_TOML.lines().map(str::trim) {
            if line.starts_with('#') {
                continue;
            }
            if let Some(s) = line.strip_prefix('[').and_then(|l| l.split(']').next()) {
                section = s.to_string();
            } else if let Some((k, v)) = line.split_once('=') {
                if v.trim()
                    .starts_with(|c: char| c.is_ascii_digit() || c == '-')
                {
                    in_file.push(format!("{section}.{}", k.trim()));
                }
            }
        }
        assert_eq!(keys, in_file);
        for key in POSITIVE_KEYS {
            assert!(keys.iter().any(|k| k == key), "{key} is not a key");
        }
    }

    #[test]
    fn round_trip_through_toml() {
        let p = Params::article();
        let q = Params::from_toml_str(&p.to_toml_string()).unwrap();
        assert_eq!(p, q);
    }

    #[test]
    fn missing_key_is_named() {
        let text = ARTICLE_TOML.replace("resistance_ohm = 2.48", "");
        let err = Params::from_toml_str(&text).unwrap_err();
        assert!(err.to_string().contains("resistance_ohm"), "{err}");
    }

    #[test]
    fn unknown_key_is_named() {
        let text = ARTICLE_TOML.replace("resistance_ohm = 2.48", "resistence_ohm = 2.48");
        let err = Params::from_toml_str(&text).unwrap_err();
        assert!(err.to_string().contains("resistence_ohm"), "{err}");
    }

    #[test]
    fn negative_and_non_finite_are_named() {
        let text = ARTICLE_TOML.replace("inductance_h = 0.038", "inductance_h = -0.038");
        match Params::from_toml_str(&text) {
            Err(ParamsError::Invalid { key, .. }) => assert_eq!(key, "motor.inductance_h"),
            other => panic!("{other:?}"),
        }
        let text = ARTICLE_TOML.replace("gear_ratio = 16.0", "gear_ratio = nan");
        match Params::from_toml_str(&text) {
            Err(ParamsError::Invalid { key, reason, .. }) => {
                assert_eq!(key, "drivetrain.gear_ratio");
                assert_eq!(reason, "must be finite");
            }
            other => panic!("{other:?}"),
        }
        let text = ARTICLE_TOML.replace("bandwidth_hz = 30.0", "bandwidth_hz = inf");
        assert!(matches!(
            Params::from_toml_str(&text),
            Err(ParamsError::Invalid { key, .. }) if key == "amplifier.bandwidth_hz"
        ));
        let text = ARTICLE_TOML.replace("x_travel_min_m = -0.0762", "x_travel_min_m = 0.0762");
        assert!(matches!(
            Params::from_toml_str(&text),
            Err(ParamsError::Invalid { key, .. }) if key == "positioner.x_travel_min_m"
        ));
        let text = ARTICLE_TOML.replace("resistance_ohm = 2.48", "resistance_ohm = 0.0");
        assert!(matches!(
            Params::from_toml_str(&text),
            Err(ParamsError::Invalid { key, .. }) if key == "motor.resistance_ohm"
        ));
    }

    #[test]
    fn from_file_reports_missing_file() {
        let err = Params::from_file("/nonexistent/params.toml").unwrap_err();
        assert!(matches!(err, ParamsError::Io { .. }));
    }
}
