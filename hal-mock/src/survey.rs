//! The offset table the SRC downloads: a focus survey of the plant.
//!
//! A real table comes from surveying the antenna: at each elevation the subreflector is moved
//! (through the controller) until the focus is best, and the controller's command there is
//! written down. The survey is thus made in the controller's coordinates, so everything
//! repeatable is in the table: the struts' sag under gravity (compliance), the transducers'
//! scale and offset, the small-angle kinematics along the surveyed path. What is not in it: wind,
//! ice, drift, noise, dynamics, and the survey's own measurement error, which the plant holds
//! ([`plant_sim::assembly::Assembly::survey_error_m`]).
//!
//! For the ideal plant the table is the best-focus curve sampled (the survey's answer when the
//! transducers read the pose exactly, as before). For the realistic plant, at each table
//! elevation the command (y, z) is found for which the plant, at rest under survey conditions
//! (calm, no ice) with its transducers reading what the firmware commands for it (its own
//! kinematics with the settings in force: each axis' command plus the struts' lean, the same
//! for every jack of an axis with zero tilts), holds the subreflector at the true best focus;
//! then the survey error is added.

use firmware::kinematics::{Kinematics, Pose};
use firmware::settings::Settings;
use firmware::table::TablePoint;
use firmware::units::Metres;
use plant_sim::assembly::{Assembly, PlantProfile, JACKS};

/// Table elevations: 0°, 1°, …, 90°.
pub const TABLE_POINTS: usize = 91;
/// The survey's search stops when the command moves by less than this [m] (the firmware's map
/// is quantised to 2⁻²⁴ m ≈ 0.06 µm).
const CONVERGED_M: f64 = 1e-8;
/// At most this many corrections per elevation (the plant's map is the identity to 10⁻³, so
/// three or four do).
const MAX_ROUNDS: usize = 30;

/// One surveyed point [m]: the command that focuses, before the survey's error is added.
fn focusing_command_m(
    plant: &Assembly,
    kin: &Kinematics,
    elevation_deg: f64,
    rotation_deg: f64,
) -> (f64, f64) {
    let (y_best, z_best) = plant.best_focus().at(elevation_deg);
    let (mut y, mut z) = (y_best, z_best);
    for _ in 0..MAX_ROUNDS {
        let jacks = kin.jacks_from_pose(&Pose {
            y_m: Metres::from_f64(y),
            z_m: Metres::from_f64(z),
            ..Pose::default()
        });
        let readings: [f64; JACKS] = jacks.map(Metres::to_f64);
        let (_, y_at, z_at) = plant.surveyed_pose_m(&readings, elevation_deg, rotation_deg);
        let (dy, dz) = (y_best - y_at, z_best - z_at);
        y += dy;
        z += dz;
        if dy.abs().max(dz.abs()) < CONVERGED_M {
            break;
        }
    }
    (y, z)
}

/// The table `(elevation, y, z)` [deg, m, m] the SRC downloads for `plant` driven by a
/// controller with `settings`, its ring where it is now.
pub fn survey_m(plant: &Assembly, settings: &Settings) -> Vec<(f64, f64, f64)> {
    match plant.profile() {
        PlantProfile::Ideal => plant
            .offset_table(0.0, 90.0, TABLE_POINTS)
            .unwrap_or_default()
            .iter()
            .map(|p| (p.elevation_deg, p.y_m, p.z_m))
            .collect(),
        PlantProfile::Realistic => {
            let rotation_deg = plant.rotation().angle_deg();
            // Settings the controller refuses never reach a survey; the small-angle map then.
            let kin = Kinematics::new(&settings.geometry)
                .or_else(|| Kinematics::new(&Settings::default().geometry));
            let Some(kin) = kin else { return Vec::new() };
            (0..TABLE_POINTS)
                .map(|i| {
                    let el = i as f64;
                    let (y, z) = focusing_command_m(plant, &kin, el, rotation_deg);
                    let (ey, ez) = plant.survey_error_m(el);
                    (el, y + ey, z + ez)
                })
                .collect()
        }
    }
}

/// The survey in wire units.
pub fn table(plant: &Assembly, settings: &Settings) -> Vec<TablePoint> {
    let nm = |m: f64| (m * 1e9).round() as i32;
    survey_m(plant, settings)
        .iter()
        .map(|&(el, y, z)| TablePoint {
            elevation_udeg: (el * 1e6).round() as i32,
            y_nm: nm(y),
            z_nm: nm(z),
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use plant_sim::assembly::{AssemblyInputs, AssemblyParams};
    use plant_sim::Params;

    fn plant(profile: PlantProfile, edit: impl FnOnce(&mut AssemblyParams)) -> Assembly {
        let mut p = AssemblyParams::builtin();
        edit(&mut p);
        Assembly::with_profile(&Params::article(), &p, profile).unwrap_or_else(|e| panic!("{e}"))
    }

    #[test]
    fn ideal_survey_is_the_focus_curve() {
        let a = plant(PlantProfile::Ideal, |_| {});
        for (el, y, z) in survey_m(&a, &Settings::default()) {
            assert_eq!((y, z), a.best_focus().at(el));
        }
    }

    #[test]
    fn a_table_without_survey_error_focuses_the_realistic_plant() {
        // with the survey's error off, the plant at rest at the table's command (survey
        // conditions) is at the true focus: compliance, transducer errors and kinematics are
        // in the table
        let a = plant(PlantProfile::Realistic, |p| {
            p.realistic.survey.sigma_y_m = 0.0;
            p.realistic.survey.sigma_z_m = 0.0;
        });
        // both with the small-angle map and with the struts' lean, each in the table
        let lean =
            crate::settings_file::for_plant(&AssemblyParams::builtin(), PlantProfile::Realistic);
        for settings in [Settings::default(), lean] {
            let kin = Kinematics::new(&settings.geometry).unwrap();
            let mut differs: f64 = 0.0;
            for (el, y, z) in survey_m(&a, &settings).into_iter().step_by(15) {
                let readings = kin
                    .jacks_from_pose(&Pose {
                        y_m: Metres::from_f64(y),
                        z_m: Metres::from_f64(z),
                        ..Pose::default()
                    })
                    .map(Metres::to_f64);
                let (_, ya, za) = a.surveyed_pose_m(&readings, el, 0.0);
                let (yb, zb) = a.best_focus().at(el);
                // within the firmware map's quantisation (2⁻²⁴ m ≈ 0.06 µm) and a little
                assert!((ya - yb).abs() < 2e-7 && (za - zb).abs() < 2e-7, "el {el}");
                differs = differs.max((y - yb).abs()).max((z - zb).abs());
            }
            // and the table is not the focus curve: it has absorbed ~0.1-0.5 mm
            assert!(differs > 50e-6, "{differs}");
        }
    }

    #[test]
    fn the_survey_error_is_in_the_table() {
        let with = plant(PlantProfile::Realistic, |_| {});
        let without = plant(PlantProfile::Realistic, |p| {
            p.realistic.survey.sigma_y_m = 0.0;
            p.realistic.survey.sigma_z_m = 0.0;
        });
        for ((el, y1, z1), (_, y0, z0)) in survey_m(&with, &Settings::default())
            .into_iter()
            .zip(survey_m(&without, &Settings::default()))
        {
            let (ey, ez) = with.survey_error_m(el);
            assert!((y1 - y0 - ey).abs() < 1e-9 && (z1 - z0 - ez).abs() < 1e-9);
        }
        let _ = AssemblyInputs::default();
    }
}
