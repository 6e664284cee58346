//! How far the downloaded table is from the truth (realistic profile): the survey error.
//!
//! The offset table is a survey of the best focus, made in the controller's own coordinates
//! under calm, ice-free conditions (hal-mock's `survey` does it against this plant), so it has
//! absorbed everything repeatable: the sag of the compliance under gravity, the transducers'
//! scale and offset, the small-angle kinematics along the surveyed path. What it has not
//! absorbed is its own measurement error: per axis a smooth curve of the rigging form of
//! [`super::deformation`] (a focus model is fitted, not a list of independent points) with a
//! seeded shape and an RMS over 0°..90° of exactly `sigma_*_m` (`[realistic.survey]`).

use rand::Rng;
use rand_distr::StandardNormal;
use rand_pcg::Pcg64Mcg;
use serde::{Deserialize, Serialize};

use super::deformation::{BestFocus, FocusCurve};

/// `[realistic.survey]`: the size of the survey's error.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SurveyParams {
    /// RMS over 0°..90° of the lateral (y) error \[m\].
    pub sigma_y_m: f64,
    /// RMS over 0°..90° of the axial (z) error \[m\].
    pub sigma_z_m: f64,
}

impl SurveyParams {
    /// Checks the numbers; the error names the key.
    pub fn validate(&self) -> Result<(), (String, String)> {
        for (k, v) in [("sigma_y_m", self.sigma_y_m), ("sigma_z_m", self.sigma_z_m)] {
            if !(v.is_finite() && (0.0..=0.01).contains(&v)) {
                return Err((
                    format!("realistic.survey.{k}"),
                    format!("{v} not in 0..=0.01"),
                ));
            }
        }
        Ok(())
    }
}

/// The survey's error `(y, z)` as a function of elevation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurveyError {
    curves: BestFocus,
}

/// Elevations [deg] over which the RMS is taken: 0, 1, .., 90.
const RMS_POINTS: usize = 91;

impl SurveyError {
    /// No error (the ideal profile: the table is the truth).
    pub const NONE: SurveyError = SurveyError {
        curves: BestFocus {
            rigging_elevation_deg: 45.0,
            y: FocusCurve::ZERO,
            z: FocusCurve::ZERO,
        },
    };

    /// A seeded error of the sizes in `p`, shaped like a focus curve rigged at
    /// `rigging_elevation_deg`.
    pub fn draw(p: &SurveyParams, rigging_elevation_deg: f64, rng: &mut Pcg64Mcg) -> Self {
        let mut curve = |sigma: f64| {
            let mut n = || -> f64 { rng.sample(StandardNormal) };
            let raw = FocusCurve {
                at_rigging_m: n(),
                sin_coeff_m: n(),
                cos_coeff_m: n(),
            };
            let rms = rms_of(&raw, rigging_elevation_deg);
            let k = if rms > 0.0 { sigma / rms } else { 0.0 };
            FocusCurve {
                at_rigging_m: raw.at_rigging_m * k,
                sin_coeff_m: raw.sin_coeff_m * k,
                cos_coeff_m: raw.cos_coeff_m * k,
            }
        };
        let y = curve(p.sigma_y_m);
        let z = curve(p.sigma_z_m);
        Self {
            curves: BestFocus {
                rigging_elevation_deg,
                y,
                z,
            },
        }
    }

    /// The error `(y, z)` \[m\] at `elevation_deg`: table focus minus true focus.
    pub fn at(&self, elevation_deg: f64) -> (f64, f64) {
        self.curves.at(elevation_deg)
    }

    /// Its RMS `(y, z)` \[m\] over 0°..90° (1° steps).
    pub fn rms_m(&self) -> (f64, f64) {
        let el0 = self.curves.rigging_elevation_deg;
        (rms_of(&self.curves.y, el0), rms_of(&self.curves.z, el0))
    }
}

fn rms_of(c: &FocusCurve, el0_deg: f64) -> f64 {
    let f = BestFocus {
        rigging_elevation_deg: el0_deg,
        y: *c,
        z: FocusCurve::ZERO,
    };
    let sum: f64 = (0..RMS_POINTS).map(|i| f.at(i as f64).0.powi(2)).sum();
    (sum / RMS_POINTS as f64).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn error_has_its_size_and_a_seeded_shape() {
        let p = SurveyParams {
            sigma_y_m: 100e-6,
            sigma_z_m: 50e-6,
        };
        let a = SurveyError::draw(&p, 45.0, &mut Pcg64Mcg::seed_from_u64(1));
        let (ry, rz) = a.rms_m();
        assert!((ry - 100e-6).abs() < 1e-12 && (rz - 50e-6).abs() < 1e-12);
        let b = SurveyError::draw(&p, 45.0, &mut Pcg64Mcg::seed_from_u64(1));
        assert_eq!(a, b);
        let c = SurveyError::draw(&p, 45.0, &mut Pcg64Mcg::seed_from_u64(2));
        assert_ne!(a.at(30.0), c.at(30.0));
        assert_eq!(SurveyError::NONE.at(30.0), (0.0, 0.0));
    }
}
