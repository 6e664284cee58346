//! Structural deformation: where the best focus is at each elevation (ILLUSTRATIVE).
//!
//! Gravity bends the main reflector and the quadripod as the antenna tilts, so the point where
//! the subreflector focuses best moves laterally (y) and axially (z). The article says the SRC
//! computes it "by equations that represent the theoretical position" but prints none, so this
//! module uses the classic rigging-angle form of a structure that is perfect at its rigging
//! elevation `el0` and deforms linearly with the gravity components (`sin el`, `cos el`):
//!
//! ```text
//! y(el) = y0 + a_y·(sin el − sin el0) + b_y·(cos el − cos el0)
//! z(el) = z0 + a_z·(sin el − sin el0) + b_z·(cos el − cos el0)
//! ```
//!
//! The coefficients live in `plant-sim/params/assembly.toml` and are illustrative (centimetre
//! scale, as for a 70-m dish); validation checks that the curve stays inside the Table 1 travel
//! over 0°..90° with a margin. The default offset table the SRC downloads is sampled from it
//! ([`BestFocus::sample_table`]).

use serde::{Deserialize, Serialize};

/// One axis's coefficients: `v(el) = v0 + a·(sin el − sin el0) + b·(cos el − cos el0)`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FocusCurve {
    /// Best focus at the rigging elevation \[m\].
    pub at_rigging_m: f64,
    /// Coefficient of `sin el − sin el0` \[m\].
    pub sin_coeff_m: f64,
    /// Coefficient of `cos el − cos el0` \[m\].
    pub cos_coeff_m: f64,
}

impl FocusCurve {
    /// The curve that is zero everywhere.
    pub const ZERO: FocusCurve = FocusCurve {
        at_rigging_m: 0.0,
        sin_coeff_m: 0.0,
        cos_coeff_m: 0.0,
    };

    fn at(&self, el0_rad: f64, el_rad: f64) -> f64 {
        let (s, c) = el_rad.sin_cos();
        let (s0, c0) = el0_rad.sin_cos();
        self.at_rigging_m + self.sin_coeff_m * (s - s0) + self.cos_coeff_m * (c - c0)
    }

    fn rate(&self, el_rad: f64) -> f64 {
        let (s, c) = el_rad.sin_cos();
        self.sin_coeff_m * c - self.cos_coeff_m * s
    }

    /// Smallest and largest value over `[el_lo, el_hi]` [rad]: the curve is a sinusoid, so the
    /// extremes are at the ends or where its derivative vanishes.
    fn extremes(&self, el0_rad: f64, el_lo: f64, el_hi: f64) -> (f64, f64) {
        let mut lo = self.at(el0_rad, el_lo).min(self.at(el0_rad, el_hi));
        let mut hi = self.at(el0_rad, el_lo).max(self.at(el0_rad, el_hi));
        // a·cos el − b·sin el = 0  ⇔  el = atan2(a, b) + kπ
        let base = self.sin_coeff_m.atan2(self.cos_coeff_m);
        for k in -2..=2 {
            let el = base + f64::from(k) * std::f64::consts::PI;
            if (el_lo..=el_hi).contains(&el) {
                let v = self.at(el0_rad, el);
                lo = lo.min(v);
                hi = hi.max(v);
            }
        }
        (lo, hi)
    }
}

/// The best-focus position of the subreflector as a function of elevation.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BestFocus {
    /// Elevation at which the structure was rigged (no deformation) \[deg\].
    pub rigging_elevation_deg: f64,
    /// Lateral (y) curve.
    pub y: FocusCurve,
    /// Axial (z) curve.
    pub z: FocusCurve,
}

/// One row of an offset table: best focus at one elevation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OffsetPoint {
    /// Elevation \[deg\].
    pub elevation_deg: f64,
    /// Best-focus y \[m\].
    pub y_m: f64,
    /// Best-focus z \[m\].
    pub z_m: f64,
}

/// Why a deformation model or table request was refused.
#[derive(Clone, Debug, PartialEq)]
pub enum DeformationError {
    /// The curve of `axis` leaves the travel (with margin) over 0°..90°: its extremes \[m\].
    OutsideTravel {
        /// "y" or "z".
        axis: &'static str,
        /// Smallest value over 0..90° \[m\].
        min_m: f64,
        /// Largest value over 0..90° \[m\].
        max_m: f64,
    },
    /// A coefficient is not finite (its key).
    NotFinite(&'static str),
    /// A table request with fewer than 2 points or a bad elevation range.
    BadTable,
}

impl std::fmt::Display for DeformationError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            DeformationError::OutsideTravel { axis, min_m, max_m } => write!(
                f,
                "deformation.{axis}: best focus spans {min_m:.5}..{max_m:.5} m over 0-90 deg, \
                 outside the travel"
            ),
            DeformationError::NotFinite(key) => write!(f, "deformation.{key}: not finite"),
            DeformationError::BadTable => {
                write!(
                    f,
                    "offset table: need at least 2 points over a rising elevation range"
                )
            }
        }
    }
}

impl std::error::Error for DeformationError {}

impl BestFocus {
    /// Best-focus `(y, z)` \[m\] at `elevation_deg`.
    pub fn at(&self, elevation_deg: f64) -> (f64, f64) {
        let el0 = self.rigging_elevation_deg.to_radians();
        let el = elevation_deg.to_radians();
        (self.y.at(el0, el), self.z.at(el0, el))
    }

    /// Rate of change of best focus `(dy/del, dz/del)` [m per degree].
    pub fn rate_m_per_deg(&self, elevation_deg: f64) -> (f64, f64) {
        let el = elevation_deg.to_radians();
        let k = 1.0_f64.to_radians();
        (self.y.rate(el) * k, self.z.rate(el) * k)
    }

    /// Extremes `((y_min, y_max), (z_min, z_max))` \[m\] over elevations 0°..90°.
    pub fn extremes_m(&self) -> ((f64, f64), (f64, f64)) {
        let el0 = self.rigging_elevation_deg.to_radians();
        let hi = std::f64::consts::FRAC_PI_2;
        (self.y.extremes(el0, 0.0, hi), self.z.extremes(el0, 0.0, hi))
    }

    /// Checks that every coefficient is finite and the curves stay inside `y_travel_m` and
    /// `z_travel_m` (each `(min, max)`) shrunk by `margin_m` on both sides, over 0°..90°.
    pub fn validate(
        &self,
        y_travel_m: (f64, f64),
        z_travel_m: (f64, f64),
        margin_m: f64,
    ) -> Result<(), DeformationError> {
        let finite = [
            ("rigging_elevation_deg", self.rigging_elevation_deg),
            ("y.at_rigging_m", self.y.at_rigging_m),
            ("y.sin_coeff_m", self.y.sin_coeff_m),
            ("y.cos_coeff_m", self.y.cos_coeff_m),
            ("z.at_rigging_m", self.z.at_rigging_m),
            ("z.sin_coeff_m", self.z.sin_coeff_m),
            ("z.cos_coeff_m", self.z.cos_coeff_m),
        ];
        if let Some((key, _)) = finite.iter().find(|(_, v)| !v.is_finite()) {
            return Err(DeformationError::NotFinite(key));
        }
        let ((ylo, yhi), (zlo, zhi)) = self.extremes_m();
        if ylo < y_travel_m.0 + margin_m || yhi > y_travel_m.1 - margin_m {
            return Err(DeformationError::OutsideTravel {
                axis: "y",
                min_m: ylo,
                max_m: yhi,
            });
        }
        if zlo < z_travel_m.0 + margin_m || zhi > z_travel_m.1 - margin_m {
            return Err(DeformationError::OutsideTravel {
                axis: "z",
                min_m: zlo,
                max_m: zhi,
            });
        }
        Ok(())
    }

    /// Samples the curve into an offset table: `points` rows evenly spaced from `from_deg` to
    /// `to_deg` inclusive (the SRC downloads such a table to the PLC).
    pub fn sample_table(
        &self,
        from_deg: f64,
        to_deg: f64,
        points: usize,
    ) -> Result<Vec<OffsetPoint>, DeformationError> {
        if points < 2 || !from_deg.is_finite() || !to_deg.is_finite() || to_deg <= from_deg {
            return Err(DeformationError::BadTable);
        }
        let last = (points - 1) as f64;
        Ok((0..points)
            .map(|i| {
                let elevation_deg = from_deg + (to_deg - from_deg) * (i as f64) / last;
                let (y_m, z_m) = self.at(elevation_deg);
                OffsetPoint {
                    elevation_deg,
                    y_m,
                    z_m,
                }
            })
            .collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn model() -> BestFocus {
        BestFocus {
            rigging_elevation_deg: 45.0,
            y: FocusCurve {
                at_rigging_m: 0.0,
                sin_coeff_m: -0.010,
                cos_coeff_m: 0.050,
            },
            z: FocusCurve {
                at_rigging_m: 0.0,
                sin_coeff_m: 0.020,
                cos_coeff_m: -0.015,
            },
        }
    }

    #[test]
    fn zero_deformation_at_rigging_elevation() {
        let (y, z) = model().at(45.0);
        assert!(y.abs() < 1e-15 && z.abs() < 1e-15);
    }

    #[test]
    fn extremes_match_dense_sampling() {
        let m = model();
        let table = m.sample_table(0.0, 90.0, 90_001).unwrap_or_default();
        let ylo = table.iter().map(|p| p.y_m).fold(f64::INFINITY, f64::min);
        let yhi = table
            .iter()
            .map(|p| p.y_m)
            .fold(f64::NEG_INFINITY, f64::max);
        let ((eylo, eyhi), _) = m.extremes_m();
        assert!((ylo - eylo).abs() < 1e-9 && (yhi - eyhi).abs() < 1e-9);
        // a curve with an interior extremum
        let bump = BestFocus {
            rigging_elevation_deg: 0.0,
            y: FocusCurve {
                at_rigging_m: 0.0,
                sin_coeff_m: 0.01,
                cos_coeff_m: 0.01,
            },
            z: m.z,
        };
        let ((_, hi), _) = bump.extremes_m();
        // max of 0.01(sin+cos) − 0.01 at 45° = 0.01(√2 − 1)
        assert!((hi - 0.01 * (2f64.sqrt() - 1.0)).abs() < 1e-12);
    }

    #[test]
    fn outside_travel_is_refused() {
        let mut m = model();
        assert!(m
            .validate((-0.1778, 0.127), (-0.1143, 0.10668), 0.01)
            .is_ok());
        m.z.sin_coeff_m = 0.5;
        assert!(matches!(
            m.validate((-0.1778, 0.127), (-0.1143, 0.10668), 0.01),
            Err(DeformationError::OutsideTravel { axis: "z", .. })
        ));
        m.z.sin_coeff_m = f64::NAN;
        assert_eq!(
            m.validate((-0.1778, 0.127), (-0.1143, 0.10668), 0.01),
            Err(DeformationError::NotFinite("z.sin_coeff_m"))
        );
    }

    #[test]
    fn smooth_rate_matches_finite_difference() {
        let m = model();
        for el in [5.0, 30.0, 60.0, 85.0] {
            let h = 1e-4;
            let (y1, z1) = m.at(el - h);
            let (y2, z2) = m.at(el + h);
            let (dy, dz) = m.rate_m_per_deg(el);
            assert!(((y2 - y1) / (2.0 * h) - dy).abs() < 1e-9);
            assert!(((z2 - z1) / (2.0 * h) - dz).abs() < 1e-9);
        }
    }

    #[test]
    fn table_rows_are_the_curve() {
        let m = model();
        let t = m.sample_table(10.0, 90.0, 5).unwrap_or_default();
        assert_eq!(t.len(), 5);
        assert_eq!(t.get(1).map(|p| p.elevation_deg), Some(30.0));
        assert!(t.iter().all(|p| (p.y_m, p.z_m) == m.at(p.elevation_deg)));
        assert_eq!(
            m.sample_table(10.0, 10.0, 5),
            Err(DeformationError::BadTable)
        );
    }
}
