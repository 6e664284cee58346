//! The assembly's own parameters: `plant-sim/params/assembly.toml`, and the plant profile.
//!
//! These are the numbers the article does not give (deformation curve, switch positions,
//! transducer resolution, the rotation axis' gear, backlash, friction and disturbance, the
//! simulation sub-steps; for the realistic plant the drivetrain losses, brakes, spread,
//! geometry, compliance, wind, sensors and survey under `[realistic]`; the antenna optics).
//! Every one is illustrative and documented with its reason in the file.
//! The file is built in (`include_str!`), so everything runs with no arguments; a user edits a
//! copy and loads it with [`AssemblyParams::from_file`]. Every key is required and unknown keys
//! are refused (a misspelt key cannot fall back to a default); a bad value names its key.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::brake::BrakeParams;
use super::deformation::BestFocus;
use super::drivetrain::DrivetrainParams;
use super::geometry::GeometryParams;
use super::limits::LimitMargins;
use super::spread::SpreadParams;
use super::statics::ComplianceParams;
use super::survey::SurveyParams;
use super::transducer::{SensorParams, TransducerSpec};
use super::wind::WindParams;
use crate::optics::OpticsParams;
use crate::params::Params;

/// Which plant a run simulates.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum PlantProfile {
    /// The article's model exactly: identical lossless jacks (Table 2's motor friction only),
    /// per-axis parallel jacks sharing the weight, no compliance, wind or sensor noise, the
    /// table equal to the truth. Every `[realistic]` table is ignored.
    #[default]
    Ideal,
    /// Everything `[realistic]` adds: drivetrain losses, brakes as devices, spread between the
    /// jacks, exact strut geometry and statics, compliance, wind, sensor noise, a surveyed
    /// table that differs from the truth.
    Realistic,
}

impl PlantProfile {
    /// Both profiles.
    pub const ALL: [PlantProfile; 2] = [PlantProfile::Ideal, PlantProfile::Realistic];

    /// Its name on the command line and in summaries.
    pub fn name(self) -> &'static str {
        match self {
            PlantProfile::Ideal => "ideal",
            PlantProfile::Realistic => "realistic",
        }
    }
}

impl std::fmt::Display for PlantProfile {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for PlantProfile {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        Self::ALL
            .into_iter()
            .find(|p| p.name() == s)
            .ok_or_else(|| format!("unknown plant {s:?} (ideal, realistic)"))
    }
}

/// The text of the built-in assembly parameter file.
pub const ASSEMBLY_TOML: &str = include_str!("../../params/assembly.toml");

/// Simulation sub-steps and the noise seed.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimulationParams {
    /// Jack drive sub-step \[s\].
    pub jack_substep_s: f64,
    /// Rotation axis sub-step \[s\].
    pub rotation_substep_s: f64,
    /// Seed of the transducer noise generator.
    pub seed: u64,
}

/// Loads, power chain and drive limits.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LoadParams {
    /// Add Table 1's ice load to the weight.
    pub include_ice: bool,
    /// The e-stop disables every amplifier and sets every brake in hardware.
    pub estop_cuts_power: bool,
    /// Apply Table 2's motor static friction to every motor.
    pub motor_friction: bool,
    /// Amplifier current limit \[A\].
    pub current_limit_a: f64,
}

/// Switch and stop distances beyond the soft limits.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LimitsParams {
    /// For every jack \[m\].
    pub jack: LimitMargins,
    /// For the rotation axis \[deg\].
    pub rotation: LimitMargins,
}

/// Transducer specifications.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TransducersParams {
    /// Every jack's linear transducer \[m\].
    pub jack: TransducerSpec,
    /// The rotation encoder \[deg\].
    pub encoder: TransducerSpec,
}

/// The rotation axis: ring gear, two pinion drives, friction and disturbance.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RotationParams {
    /// Soft travel, negative end \[deg\].
    pub soft_min_deg: f64,
    /// Soft travel, positive end \[deg\].
    pub soft_max_deg: f64,
    /// Motor radians per ring radian.
    pub gear_ratio: f64,
    /// Total free play of each pinion, at the ring \[deg\].
    pub backlash_deg: f64,
    /// Tooth-mesh stiffness of each pinion, at the ring [N m/rad].
    pub mesh_stiffness_n_m_per_rad: f64,
    /// Mesh damping as a fraction of critical.
    pub mesh_damping_ratio: f64,
    /// Ring Coulomb friction [N m].
    pub coulomb_friction_n_m: f64,
    /// Ring viscous friction [N m s/rad].
    pub viscous_friction_n_m_s_per_rad: f64,
    /// Constant disturbance torque [N m].
    pub disturbance_constant_n_m: f64,
    /// Amplitude of the sinusoidal disturbance torque [N m].
    pub disturbance_amplitude_n_m: f64,
    /// Period of the sinusoidal disturbance \[s\].
    pub disturbance_period_s: f64,
    /// Half-width of the home switch window \[deg\].
    pub home_window_deg: f64,
}

/// `[realistic.sensors]`: the transducers of the realistic plant.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorsParams {
    /// Every jack's linear transducer \[m\].
    pub jack: SensorParams,
    /// The rotation encoder \[deg\].
    pub encoder: SensorParams,
}

/// `[realistic]`: what the realistic plant adds; the ideal one ignores all of it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RealisticParams {
    /// Worm, ball screw and gearbox losses.
    pub drivetrain: DrivetrainParams,
    /// The motor brakes.
    pub brakes: BrakeParams,
    /// Tolerances between the jacks.
    pub spread: SpreadParams,
    /// Attachment points and centres of gravity and pressure.
    pub geometry: GeometryParams,
    /// What sits in series with each jack.
    pub compliance: ComplianceParams,
    /// Wind on the subreflector.
    pub wind: WindParams,
    /// Transducer noise, resolution and drift.
    pub sensors: SensorsParams,
    /// The survey error of the table.
    pub survey: SurveyParams,
}

impl RealisticParams {
    fn validate(&self) -> Result<(), AssemblyParamsError> {
        let named = |r: Result<(), (String, String)>| r.map_err(|(key, reason)| err(&key, reason));
        named(self.drivetrain.validate())?;
        named(self.brakes.validate())?;
        named(self.spread.validate())?;
        named(self.geometry.validate())?;
        named(self.compliance.validate())?;
        named(self.wind.validate())?;
        named(self.sensors.jack.validate("realistic.sensors.jack"))?;
        named(self.sensors.encoder.validate("realistic.sensors.encoder"))?;
        named(self.survey.validate())
    }
}

/// Everything in `assembly.toml`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AssemblyParams {
    /// Sub-steps and seed.
    pub simulation: SimulationParams,
    /// Loads and drive limits.
    pub load: LoadParams,
    /// Best focus versus elevation.
    pub deformation: BestFocus,
    /// Switch and stop positions.
    pub limits: LimitsParams,
    /// Transducers.
    pub transducers: TransducersParams,
    /// Rotation axis.
    pub rotation: RotationParams,
    /// The antenna's optics (for the gain loss, both profiles).
    pub optics: OpticsParams,
    /// The realistic plant.
    pub realistic: RealisticParams,
}

/// Why an assembly parameter file was refused: the key (or file) and the reason.
#[derive(Clone, Debug, PartialEq)]
pub struct AssemblyParamsError {
    /// The offending key (dotted path) or the file.
    pub key: String,
    /// What is wrong with it.
    pub reason: String,
}

impl std::fmt::Display for AssemblyParamsError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.key, self.reason)
    }
}

impl std::error::Error for AssemblyParamsError {}

fn err(key: &str, reason: impl Into<String>) -> AssemblyParamsError {
    AssemblyParamsError {
        key: key.to_string(),
        reason: reason.into(),
    }
}

impl AssemblyParams {
    /// The built-in set (`assembly.toml` as shipped).
    pub fn builtin() -> Self {
        // The shipped file is fixed at compile time and checked by `builtin_file_is_valid`.
        Self::from_toml_str(ASSEMBLY_TOML, &Params::article())
            .expect("the built-in assembly.toml is valid")
    }

    /// Parses and validates `text` against the article parameters `article` (whose travel
    /// limits bound the deformation curve).
    pub fn from_toml_str(text: &str, article: &Params) -> Result<Self, AssemblyParamsError> {
        let params: AssemblyParams = toml::from_str(text).map_err(|e| {
            let reason = e.message().to_string();
            // The line of the span's start (the caller names the file), and that line's text.
            let line = e
                .span()
                .and_then(|s| text.get(..s.start))
                .map(|before| before.matches('\n').count() + 1);
            match line {
                Some(n) => {
                    let snippet = text.lines().nth(n - 1).unwrap_or("").trim();
                    err(&format!("line {n}"), format!("{reason} (`{snippet}`)"))
                }
                None => err("assembly file", reason),
            }
        })?;
        params.validate(article)?;
        Ok(params)
    }

    /// Reads, parses and validates a file.
    pub fn from_file(
        path: impl AsRef<Path>,
        article: &Params,
    ) -> Result<Self, AssemblyParamsError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path)
            .map_err(|e| err(&path.display().to_string(), e.to_string()))?;
        Self::from_toml_str(&text, article)
    }

    /// Checks every value; the error names the first bad key.
    pub fn validate(&self, article: &Params) -> Result<(), AssemblyParamsError> {
        let positive = |key: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(err(key, format!("{v} must be finite and > 0")))
            }
        };
        let non_negative = |key: &str, v: f64| {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                Err(err(key, format!("{v} must be finite and >= 0")))
            }
        };
        let s = &self.simulation;
        positive("simulation.jack_substep_s", s.jack_substep_s)?;
        positive("simulation.rotation_substep_s", s.rotation_substep_s)?;
        if s.jack_substep_s > 0.02 || s.rotation_substep_s > 0.005 {
            return Err(err(
                "simulation",
                "sub-steps above 20 ms (jacks) or 5 ms (rotation) miss the non-linearities",
            ));
        }
        positive("load.current_limit_a", self.load.current_limit_a)?;
        let pos = &article.positioner;
        self.deformation
            .validate(
                (pos.y_travel_min_m, pos.y_travel_max_m),
                (pos.z_travel_min_m, pos.z_travel_max_m),
                0.0,
            )
            .map_err(|e| err("deformation", e.to_string()))?;
        for (key, m) in [
            ("limits.jack", &self.limits.jack),
            ("limits.rotation", &self.limits.rotation),
        ] {
            positive(&format!("{key}.pre_limit"), m.pre_limit)?;
            positive(&format!("{key}.final_limit"), m.final_limit)?;
            positive(&format!("{key}.end_stop"), m.end_stop)?;
            if !(m.pre_limit < m.final_limit && m.final_limit < m.end_stop) {
                return Err(err(key, "need pre_limit < final_limit < end_stop"));
            }
        }
        self.transducers
            .jack
            .validate("transducers.jack")
            .map_err(|r| err("transducers.jack", r))?;
        self.transducers
            .encoder
            .validate("transducers.encoder")
            .map_err(|r| err("transducers.encoder", r))?;
        let r = &self.rotation;
        if !(r.soft_min_deg.is_finite()
            && r.soft_max_deg.is_finite()
            && r.soft_min_deg < r.soft_max_deg)
        {
            return Err(err(
                "rotation.soft_min_deg",
                "must be finite and below soft_max_deg",
            ));
        }
        positive("rotation.gear_ratio", r.gear_ratio)?;
        non_negative("rotation.backlash_deg", r.backlash_deg)?;
        positive(
            "rotation.mesh_stiffness_n_m_per_rad",
            r.mesh_stiffness_n_m_per_rad,
        )?;
        non_negative("rotation.mesh_damping_ratio", r.mesh_damping_ratio)?;
        non_negative("rotation.coulomb_friction_n_m", r.coulomb_friction_n_m)?;
        non_negative(
            "rotation.viscous_friction_n_m_s_per_rad",
            r.viscous_friction_n_m_s_per_rad,
        )?;
        if !r.disturbance_constant_n_m.is_finite() {
            return Err(err("rotation.disturbance_constant_n_m", "must be finite"));
        }
        non_negative(
            "rotation.disturbance_amplitude_n_m",
            r.disturbance_amplitude_n_m,
        )?;
        positive("rotation.disturbance_period_s", r.disturbance_period_s)?;
        positive("rotation.home_window_deg", r.home_window_deg)?;
        self.optics
            .validate()
            .map_err(|(key, reason)| err(&key, reason))?;
        self.realistic.validate()
    }

    /// The file text of these parameters (TOML).
    pub fn to_toml_string(&self) -> Result<String, AssemblyParamsError> {
        toml::to_string(self).map_err(|e| err("assembly.toml", e.to_string()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builtin_file_is_valid() {
        let p = AssemblyParams::from_toml_str(ASSEMBLY_TOML, &Params::article());
        assert!(p.is_ok(), "{p:?}");
    }

    #[test]
    fn round_trips_through_toml() {
        let p = AssemblyParams::builtin();
        let text = p.to_toml_string().unwrap_or_default();
        assert_eq!(
            AssemblyParams::from_toml_str(&text, &Params::article()),
            Ok(p)
        );
    }

    #[test]
    fn bad_values_name_their_key() {
        let article = Params::article();
        let bad = ASSEMBLY_TOML.replace("gear_ratio = 4000.0", "gear_ratio = -1.0");
        let e = AssemblyParams::from_toml_str(&bad, &article).err();
        assert_eq!(e.map(|e| e.key), Some("rotation.gear_ratio".to_string()));
        let bad = ASSEMBLY_TOML.replace("cos_coeff_m = 0.050", "cos_coeff_m = 0.5");
        let e = AssemblyParams::from_toml_str(&bad, &article).err();
        assert_eq!(e.map(|e| e.key), Some("deformation".to_string()));
        let bad = ASSEMBLY_TOML.replace("home_window_deg", "home_windo_deg");
        let e = AssemblyParams::from_toml_str(&bad, &article).err();
        let line = bad
            .lines()
            .position(|l| l.starts_with("home_windo_deg"))
            .map(|i| format!("line {}", i + 1));
        assert_eq!(e.as_ref().map(|e| e.key.clone()), line);
        assert!(e.is_some_and(|e| e.reason.contains("`home_windo_deg = ")));
        let bad = ASSEMBLY_TOML.replace("pre_limit = 0.003", "pre_limit = 0.007");
        let e = AssemblyParams::from_toml_str(&bad, &article).err();
        assert_eq!(e.map(|e| e.key), Some("limits.jack".to_string()));
        let bad = ASSEMBLY_TOML.replace("gearbox_efficiency = 0.94", "gearbox_efficiency = 1.5");
        let e = AssemblyParams::from_toml_str(&bad, &article).err();
        assert_eq!(
            e.map(|e| e.key),
            Some("realistic.drivetrain.gearbox_efficiency".to_string())
        );
        let bad = ASSEMBLY_TOML.replace("mean_speed_m_per_s = 8.0", "mean_speed_m_per_s = -8.0");
        let e = AssemblyParams::from_toml_str(&bad, &article).err();
        assert_eq!(
            e.map(|e| e.key),
            Some("realistic.wind.mean_speed_m_per_s".to_string())
        );
    }

    #[test]
    fn profiles_parse_by_name_and_name_the_choices_when_wrong() {
        for p in PlantProfile::ALL {
            assert_eq!(p.name().parse::<PlantProfile>(), Ok(p));
        }
        let e = "real".parse::<PlantProfile>().err().unwrap_or_default();
        assert!(e.contains("ideal") && e.contains("realistic"), "{e}");
        assert_eq!(PlantProfile::default(), PlantProfile::Ideal);
    }
}
