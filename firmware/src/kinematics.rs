//! Subreflector pose ⇄ the six jack lengths (x; y1, y2; z1, z2, z3).
//!
//! Small-angle rigid-body model (tilts of a few mrad at most: the travel of Table 1 over a
//! 1.02 m lever), each jack measuring the displacement of its attachment point along its own
//! axis:
//! - `x` acts along x through the centre: `x_jack = x`.
//! - `y1`, `y2` act along y at x = ±b (`b` = [`Geometry::y_jack_half_baseline_m`]):
//!   `y1 = y + θz·b`, `y2 = y − θz·b` (θz: twist about z).
//! - `z1..z3` act along z on the torus circle of radius `R` at azimuths φ = 90°, 210°, 330°:
//!   `z_k = z + θx·R·sin φ_k − θy·R·cos φ_k`.
//!
//! The inverse (what the PLC reports as "overall x, y, z") follows exactly because the three z
//! azimuths are symmetric (Σ sin φ = Σ cos φ = 0): `z = (z1+z2+z3)/3`,
//! `θx·R = (2·z1 − z2 − z3)/3`, `θy·R = (z2 − z3)/√3`, `y = (y1+y2)/2`, `θz·b = (y1 − y2)/2`.
//! All fixed point (`I8F24`), saturating.

use crate::settings::Geometry;
use crate::units::{Metres, PerMetre, Radians, Ratio};

/// 1/3 in `I8F24` (error 2⁻²⁵ relative to exact).
const ONE_THIRD: Ratio = Ratio::lit("0.333333343");
/// 1/2.
const HALF: Ratio = Ratio::lit("0.5");
/// √3/2 (for the z2/z3 lever of a θy tilt).
const HALF_SQRT3: Ratio = Ratio::lit("0.866025404");
/// 1/√3.
const INV_SQRT3: Ratio = Ratio::lit("0.577350269");

/// Jack lengths in channel order x, y1, y2, z1, z2, z3 \[m].
pub type JackPositions = [Metres; crate::image::JACKS];

/// A subreflector pose. Commands set the translations; the tilts and twist of a command are
/// held at zero, and the measured ones are what skew looks like in pose terms.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Pose {
    /// Lateral x \[m].
    pub x_m: Metres,
    /// Lateral y \[m].
    pub y_m: Metres,
    /// Axial z \[m].
    pub z_m: Metres,
    /// Tilt about x \[rad].
    pub tilt_x_rad: Radians,
    /// Tilt about y \[rad].
    pub tilt_y_rad: Radians,
    /// Twist about z \[rad] (of the jack frame, not the feed rotation).
    pub twist_z_rad: Radians,
}

/// The geometry with the reciprocals the inverse needs, computed once.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Kinematics {
    radius_m: Metres,
    half_baseline_m: Metres,
    inv_radius_per_m: PerMetre,
    inv_half_baseline_per_m: PerMetre,
}

impl Kinematics {
    /// Prepare the geometry; `None` if a length is zero or too small for its reciprocal.
    pub fn new(g: &Geometry) -> Option<Self> {
        Some(Self {
            radius_m: g.torus_radius_m,
            half_baseline_m: g.y_jack_half_baseline_m,
            inv_radius_per_m: g.torus_radius_m.checked_recip()?,
            inv_half_baseline_per_m: g.y_jack_half_baseline_m.checked_recip()?,
        })
    }

    /// Pose → jack lengths.
    pub fn jacks_from_pose(&self, p: &Pose) -> JackPositions {
        let twist_m = p.twist_z_rad * self.half_baseline_m;
        let tx_m = p.tilt_x_rad * self.radius_m;
        let ty_m = p.tilt_y_rad * self.radius_m;
        let half_tx = tx_m * HALF;
        let ty_lever = ty_m * HALF_SQRT3;
        [
            p.x_m,
            p.y_m + twist_m,
            p.y_m - twist_m,
            p.z_m + tx_m,
            p.z_m - half_tx + ty_lever,
            p.z_m - half_tx - ty_lever,
        ]
    }

    /// Jack lengths → pose (the overall x, y, z and the tilts the jacks make).
    pub fn pose_from_jacks(&self, j: &JackPositions) -> Pose {
        let [x, y1, y2, z1, z2, z3] = *j;
        // Mean as z1 + mean deviation: exact when the three agree.
        let z_dev = ((z2 - z1) + (z3 - z1)) * ONE_THIRD;
        let tx_m = (z1 + z1 - z2 - z3) * ONE_THIRD;
        let ty_m = (z2 - z3) * INV_SQRT3;
        let twist_m = (y1 - y2) * HALF;
        Pose {
            x_m: x,
            y_m: (y1 + y2) * HALF,
            z_m: z1 + z_dev,
            tilt_x_rad: tx_m * self.inv_radius_per_m,
            tilt_y_rad: ty_m * self.inv_radius_per_m,
            twist_z_rad: twist_m * self.inv_half_baseline_per_m,
        }
    }
}

/// Skew of the y pair (y1 − y2) \[m].
pub fn y_skew_m(j: &JackPositions) -> Metres {
    let [_, y1, y2, _, _, _] = *j;
    y1 - y2
}

/// Skew of the z triple (largest − smallest) \[m].
pub fn z_skew_m(j: &JackPositions) -> Metres {
    let [_, _, _, z1, z2, z3] = *j;
    z1.max(z2).max(z3) - z1.min(z2).min(z3)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::settings::Settings;

    fn kin() -> Kinematics {
        Kinematics::new(&Settings::default().geometry).unwrap()
    }

    fn m(v: f64) -> Metres {
        Metres::from_f64(v)
    }

    #[test]
    fn test_translation_only_moves_all_jacks_of_an_axis_equally() {
        let p = Pose {
            x_m: m(0.05),
            y_m: m(-0.1),
            z_m: m(0.08),
            ..Pose::default()
        };
        let j = kin().jacks_from_pose(&p);
        assert_eq!(j, [m(0.05), m(-0.1), m(-0.1), m(0.08), m(0.08), m(0.08)]);
        assert_eq!(y_skew_m(&j), Metres::ZERO);
        assert_eq!(z_skew_m(&j), Metres::ZERO);
        assert_eq!(kin().pose_from_jacks(&j), p);
    }

    #[test]
    fn test_tilts_match_f64_rigid_body_and_round_trip() {
        let r = 1.02;
        let p = Pose {
            x_m: m(0.01),
            y_m: m(0.02),
            z_m: m(-0.03),
            tilt_x_rad: Radians::from_f64(0.002),
            tilt_y_rad: Radians::from_f64(-0.0015),
            twist_z_rad: Radians::from_f64(0.001),
        };
        let j = kin().jacks_from_pose(&p);
        let phi = [90.0f64, 210.0, 330.0];
        for (k, ph) in phi.iter().enumerate() {
            let ph = ph.to_radians();
            let want = -0.03 + 0.002 * r * ph.sin() + 0.0015 * r * ph.cos();
            let got = j[3 + k].to_f64();
            assert!((got - want).abs() < 2e-7, "z{}: {got} vs {want}", k + 1);
        }
        assert!((j[1].to_f64() - (0.02 + 0.001 * r)).abs() < 2e-7);
        let back = kin().pose_from_jacks(&j);
        for (name, a, b) in [
            ("x", back.x_m.to_f64(), p.x_m.to_f64()),
            ("y", back.y_m.to_f64(), p.y_m.to_f64()),
            ("z", back.z_m.to_f64(), p.z_m.to_f64()),
            ("tilt x", back.tilt_x_rad.to_f64(), p.tilt_x_rad.to_f64()),
            ("tilt y", back.tilt_y_rad.to_f64(), p.tilt_y_rad.to_f64()),
            ("twist z", back.twist_z_rad.to_f64(), p.twist_z_rad.to_f64()),
        ] {
            assert!((a - b).abs() < 5e-7, "{name}: {a} vs {b}");
        }
    }

    #[test]
    fn test_skew_of_uneven_jacks() {
        let j = [m(0.0), m(0.003), m(0.001), m(0.01), m(0.012), m(0.009)];
        assert_eq!(y_skew_m(&j), m(0.003) - m(0.001));
        assert_eq!(z_skew_m(&j), m(0.012) - m(0.009));
    }
}
