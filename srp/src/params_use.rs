//! Which `--params` entries a command does not read, so that an edit of one is reported
//! instead of silently changing nothing.
//!
//! Table entries the article prints but no equation uses are read by no command, and the HIL
//! commands ignore the figures only the analysis compares with: a changed value of any of
//! these is listed on stderr and in the summary's `provenance.params_not_used`. The loop
//! constants the firmware holds as its own settings (Kp, the 20 ms sample) are refused for the
//! HIL commands instead ([`refuse_controller_owned`]): they belong in a `--settings` file.

use plant_sim::Params;
use serde_json::{json, Value};

/// Who reads the parameters.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Reader {
    /// The hardware-in-the-loop commands (`track`, `scenarios`, …).
    Hil,
    /// The analysis commands (`paper`, `step`).
    Analysis,
}

/// Entries of `article.toml` no computation reads (kept because the article prints them).
pub const NEVER_READ: [&str; 17] = [
    "positioner.subreflector_diameter_m",
    "positioner.torus_diameter_m",
    "positioner.inertia_xy_kg_m2",
    "positioner.gravity_load_z_jacks_n",
    "positioner.gravity_load_y_jacks_n",
    "positioner.gravity_load_x_jack_n",
    "positioner.beam_stiffness_n_per_m",
    "positioner.rotation_speed_max_deg_per_s",
    "positioner.rotation_acceleration_min_deg_per_s2",
    "motor.continuous_power_kw",
    "motor.max_speed_rpm",
    "motor.continuous_torque_n_m",
    "motor.peak_torque_n_m",
    "motor.peak_torque_alt_n_m",
    "motor.motor_constant_n_m_per_sqrt_w",
    "drivetrain.universal_joint_stiffness_n_m_per_rad",
    "loops.rate_sample_s",
];

/// Entries the HIL commands do not read, with the reason.
pub const NOT_READ_BY_HIL: [(&str, &str); 1] = [(
    "motor.max_operating_speed_rpm",
    "only `srp paper` compares the peak motor speed with it",
)];

/// Entries of `article.toml` that in the loop belong to the controller: for the HIL
/// commands they are settings of the firmware, so an edit of one here is refused, naming
/// the key of the settings file that holds it.
pub const CONTROLLER_OWNED: [(&str, &str); 2] = [
    (
        "loops.position_gain_per_s",
        "position_loop.position_gain_per_s",
    ),
    ("loops.position_sample_s", "position_loop.scan_period_us"),
];

/// `Err` naming the first controller-owned entry of `given` that differs from the article's.
pub fn refuse_controller_owned(given: &Params) -> Result<(), String> {
    let article = Params::article().entries();
    for ((key, value), (_, a)) in given.entries().into_iter().zip(article) {
        if let Some((_, setting)) = CONTROLLER_OWNED.iter().find(|(k, _)| *k == key) {
            if value != a {
                return Err(format!(
                    "{key} = {value} (article {a}) is a setting of the controller in the loop, \
                     not of the plant: set `{setting}` in a --settings file instead \
                     (`srp settings` prints one to start from)"
                ));
            }
        }
    }
    Ok(())
}

/// Entries the analysis commands do not read, with the reason.
pub const NOT_READ_BY_ANALYSIS: [(&str, &str); 6] = [
    (
        "positioner.ice_load_n",
        "only the HIL plant adds it (assembly load.include_ice)",
    ),
    (
        "positioner.gravity_load_n",
        "only the HIL plant loads the jacks with it",
    ),
    (
        "positioner.inertia_z_kg_m2",
        "only the HIL rotation axis uses it",
    ),
    (
        "positioner.linear_accuracy_m",
        "only the HIL checks compare with it",
    ),
    (
        "positioner.rotation_accuracy_deg",
        "only the HIL checks compare with it",
    ),
    (
        "motor.static_friction_n_m",
        "only the HIL plant's friction model uses it",
    ),
];

/// The entries of `given` that differ from the article's and that `reader` does not read,
/// as JSON objects `{key, value, article, reason}`.
pub fn not_used(given: &Params, reader: Reader) -> Vec<Value> {
    let article = Params::article().entries();
    let own: &[(&str, &str)] = match reader {
        Reader::Hil => &NOT_READ_BY_HIL,
        Reader::Analysis => &NOT_READ_BY_ANALYSIS,
    };
    given
        .entries()
        .into_iter()
        .zip(article)
        .filter(|((_, v), (_, a))| v != a)
        .filter_map(|((key, value), (_, a))| {
            let reason = if NEVER_READ.contains(&key.as_str()) {
                Some("no equation of the model uses it (the article prints it)")
            } else {
                own.iter().find(|(k, _)| *k == key).map(|(_, r)| *r)
            }?;
            Some(json!({"key": key, "value": value, "article": a, "reason": reason}))
        })
        .collect()
}

/// One stderr line per entry of [`not_used`].
pub fn warnings(command: &str, entries: &[Value]) -> String {
    entries
        .iter()
        .map(|e| {
            format!(
                "srp {command}: note: --params {} = {} (article {}) is not used by this command: {}\n",
                e["key"].as_str().unwrap_or(""),
                e["value"],
                e["article"],
                e["reason"].as_str().unwrap_or("")
            )
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_edit_of_a_controller_owned_entry_is_refused_naming_the_setting() {
        assert_eq!(refuse_controller_owned(&Params::article()), Ok(()));
        let text = plant_sim::params::ARTICLE_TOML
            .replace("position_gain_per_s = 10.0", "position_gain_per_s = 5.0");
        let why = refuse_controller_owned(&Params::from_toml_str(&text).unwrap()).unwrap_err();
        assert!(why.contains("loops.position_gain_per_s = 5"), "{why}");
        assert!(why.contains("`position_loop.position_gain_per_s`"), "{why}");
        let text = plant_sim::params::ARTICLE_TOML
            .replace("position_sample_s = 0.02", "position_sample_s = 0.01");
        let why = refuse_controller_owned(&Params::from_toml_str(&text).unwrap()).unwrap_err();
        assert!(why.contains("`position_loop.scan_period_us`"), "{why}");
    }

    #[test]
    fn a_changed_unread_entry_is_reported_and_an_unchanged_one_is_not() {
        let text = plant_sim::params::ARTICLE_TOML.replace(
            "max_operating_speed_rpm = 3600.0",
            "max_operating_speed_rpm = 3000.0",
        );
        let p = Params::from_toml_str(&text).unwrap();
        let n = not_used(&p, Reader::Hil);
        assert_eq!(n.len(), 1);
        assert_eq!(n[0]["key"], "motor.max_operating_speed_rpm");
        assert!(not_used(&p, Reader::Analysis).is_empty());
        assert!(not_used(&Params::article(), Reader::Hil).is_empty());
        let entries = Params::article().entries();
        let keys: Vec<&str> = entries.iter().map(|e| e.0.as_str()).collect();
        for k in NEVER_READ
            .iter()
            .chain(NOT_READ_BY_HIL.iter().map(|e| &e.0))
            .chain(NOT_READ_BY_ANALYSIS.iter().map(|e| &e.0))
        {
            assert!(keys.contains(k), "{k} is not a parameter");
        }
    }
}
