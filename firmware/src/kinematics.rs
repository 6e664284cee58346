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
//!
//! **Strut lean.** Each jack is a strut of pin-to-pin length `L` between two universal joints
//! (§III), pushing along + its axis. Moving the subreflector by `d⊥` across a strut makes it
//! lean, and its length for an along-axis displacement `d∥` is
//! `√((L + d∥)² + d⊥²) − L = d∥ + d⊥²/(2(L + d∥)) + O(d⊥⁴/L³)`: for the 36 mm lateral offsets
//! of a default table and 1.5 m struts that is 0.43 mm, far beyond Table 1's 0.05 mm. The map
//! adds to every jack of an axis (from the translation; the commanded tilts are zero) the lean
//! `q/2 − q²/(8L')` with `q = d⊥²/L'`, `1/L' = 1/(L + d∥) ≈ (1 − u + u²)/L`, `u = d∥/L`; the
//! inverse removes it in two fixed-point iterations. Against the exact strut length (f64, the
//! tests) the error is below 0.02 µm within ±40 mm on every axis and below 6 µm at the corners
//! of Table 1's travel, plus the 2⁻²⁴ m rounding. A length of 0 turns the lean off: the
//! article's plain small-angle map.
//!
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
    /// `1/L` of the x, y and z struts (0: no lean).
    inv_strut_per_m: [PerMetre; 3],
}

impl Kinematics {
    /// Prepare the geometry; `None` if a length is zero or too small for its reciprocal (a
    /// strut length of zero is no lean).
    pub fn new(g: &Geometry) -> Option<Self> {
        let [sx, sy, sz] = g.strut_lengths_m;
        let inv = |l: Metres| {
            if l == Metres::ZERO {
                Some(PerMetre::ZERO)
            } else {
                l.checked_recip()
            }
        };
        Some(Self {
            radius_m: g.torus_radius_m,
            half_baseline_m: g.y_jack_half_baseline_m,
            inv_radius_per_m: g.torus_radius_m.checked_recip()?,
            inv_half_baseline_per_m: g.y_jack_half_baseline_m.checked_recip()?,
            inv_strut_per_m: [inv(sx)?, inv(sy)?, inv(sz)?],
        })
    }

    /// True when a strut length is set (else the map is the article's, and costs nothing
    /// more).
    fn has_struts(&self) -> bool {
        self.inv_strut_per_m != [PerMetre::ZERO; 3]
    }

    /// The extra length of the x, y and z struts at translation `(x, y, z)` \[m].
    fn leans_m(&self, x: Metres, y: Metres, z: Metres) -> [Metres; 3] {
        if !self.has_struts() {
            return [Metres::ZERO; 3];
        }
        let [ix, iy, iz] = self.inv_strut_per_m;
        [
            lean_m(ix, x, y, z),
            lean_m(iy, y, x, z),
            lean_m(iz, z, x, y),
        ]
    }

    /// Pose → jack lengths. (Not inlined: auto calls it twice a scan, for the targets and
    /// for their feed-forward, and one copy saves flash.)
    #[inline(never)]
    pub fn jacks_from_pose(&self, p: &Pose) -> JackPositions {
        let [lx, ly, lz] = self.leans_m(p.x_m, p.y_m, p.z_m);
        let (y_m, z_m) = (p.y_m + ly, p.z_m + lz);
        let twist_m = p.twist_z_rad * self.half_baseline_m;
        let tx_m = p.tilt_x_rad * self.radius_m;
        let ty_m = p.tilt_y_rad * self.radius_m;
        let half_tx = tx_m * HALF;
        let ty_lever = ty_m * HALF_SQRT3;
        [
            p.x_m + lx,
            y_m + twist_m,
            y_m - twist_m,
            z_m + tx_m,
            z_m - half_tx + ty_lever,
            z_m - half_tx - ty_lever,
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
        // The axes' mean lengths less their leans, each lean taken at the newest estimate
        // (Gauss-Seidel): three sweeps leave < 1 µm anywhere in Table 1's travel.
        let (x0, y0, z0) = (x, (y1 + y2) * HALF, z1 + z_dev);
        let (mut px, mut py, mut pz) = (x0, y0, z0);
        let [ix, iy, iz] = self.inv_strut_per_m;
        let sweeps = if self.has_struts() { 3 } else { 0 };
        for _ in 0..sweeps {
            px = x0 - lean_m(ix, px, py, pz);
            py = y0 - lean_m(iy, py, px, pz);
            pz = z0 - lean_m(iz, pz, px, py);
        }
        Pose {
            x_m: px,
            y_m: py,
            z_m: pz,
            tilt_x_rad: tx_m * self.inv_radius_per_m,
            tilt_y_rad: ty_m * self.inv_radius_per_m,
            twist_z_rad: twist_m * self.inv_half_baseline_per_m,
        }
    }
}

/// The lean of a strut with `1/L` = `inv` moved `along` its axis and `a`, `b` across it
/// \[m] (module docs; zero for `inv` = 0). One copy for its nine uses a scan, in `i64` on the
/// `Q8.24` bits: the `fixed` crate's saturating products cost 0.7 KB of flash here, and with
/// the displacements clamped to ±1 m (beyond Table 1's travel, where a target is clamped
/// anyway) and `1/L` ≤ 1/0.3 m (validation) no product leaves ±2⁵³. Truncated to 2⁻²⁴ at
/// each step, as the `fixed` products are.
#[inline(never)]
fn lean_m(inv: PerMetre, along: Metres, a: Metres, b: Metres) -> Metres {
    const ONE_Q24: i64 = 1 << 24;
    let q24 = |m: Metres| i64::from(m.to_bits().clamp(-(1 << 24), 1 << 24));
    let (along_q24, a_q24, b_q24) = (q24(along), q24(a), q24(b));
    let inv_q24 = i64::from(inv.to_bits());
    // u = d∥/L; 1/L' = (1 − u + u²)/L
    let u_q24 = (along_q24 * inv_q24) >> 24;
    let k_q24 = (inv_q24 * (ONE_Q24 - u_q24 + ((u_q24 * u_q24) >> 24))) >> 24;
    // q = d⊥²/L' [m]; lean = q·(1/2 − q/(8L'))
    let q_q24 = (((a_q24 * a_q24 + b_q24 * b_q24) >> 24) * k_q24) >> 24;
    let qk_q24 = (q_q24 * k_q24) >> 24;
    let lean_q24 = (q_q24 * ((ONE_Q24 >> 1) - (qk_q24 >> 3))) >> 24;
    Metres::from_bits(i32::try_from(lean_q24).unwrap_or(i32::MAX))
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

    /// The geometry of the realistic plant: 1.5 m x and z struts, 1.8 m y struts.
    fn strut_kin() -> Kinematics {
        let mut g = Settings::default().geometry;
        g.strut_lengths_m = [m(1.5), m(1.8), m(1.5)];
        Kinematics::new(&g).unwrap()
    }

    /// Exact strut extension: `√((L + d∥)² + d⊥²) − L`.
    fn exact(l: f64, along: f64, a: f64, b: f64) -> f64 {
        ((l + along).powi(2) + a * a + b * b).sqrt() - l
    }

    #[test]
    fn test_strut_lean_matches_the_exact_length_and_round_trips() {
        let k = strut_kin();
        let mut worst = 0.0f64;
        for (x, y, z) in [
            (0.0, 0.036, 0.016),
            (0.04, -0.04, 0.04),
            (-0.0762, 0.127, -0.1143),
            (0.0762, -0.1778, 0.1067),
            (0.0, 0.0, 0.0),
        ] {
            let p = Pose {
                x_m: m(x),
                y_m: m(y),
                z_m: m(z),
                ..Pose::default()
            };
            let j = k.jacks_from_pose(&p);
            let want = [
                exact(1.5, x, y, z),
                exact(1.8, y, x, z),
                exact(1.8, y, x, z),
                exact(1.5, z, x, y),
                exact(1.5, z, x, y),
                exact(1.5, z, x, y),
            ];
            for (i, (got, w)) in j.iter().zip(want).enumerate() {
                let err = (got.to_f64() - w).abs();
                worst = worst.max(err);
                // the module's bounds, plus a few LSB of rounding
                let bound = if x.abs().max(y.abs()).max(z.abs()) <= 0.04 {
                    0.25e-6
                } else {
                    6e-6
                };
                assert!(err < bound, "jack {i} at ({x}, {y}, {z}): {got} vs {w}");
            }
            let back = k.pose_from_jacks(&j);
            for (name, a, b) in [("x", back.x_m, x), ("y", back.y_m, y), ("z", back.z_m, z)] {
                assert!((a.to_f64() - b).abs() < 1e-6, "{name}: {a} vs {b}");
            }
            assert_eq!(
                y_skew_m(&j),
                Metres::ZERO,
                "a translation leans both y jacks alike"
            );
            assert_eq!(z_skew_m(&j), Metres::ZERO);
        }
        extern crate std;
        std::println!("strut lean vs exact: worst {:.3} µm", worst * 1e6);
        // The lean itself is not small: 0.43 mm on z for the default table's 36 mm of y.
        let j = k.jacks_from_pose(&Pose {
            y_m: m(0.036),
            ..Pose::default()
        });
        assert!((j[3].to_f64() - 0.000432).abs() < 1e-6, "{}", j[3]);
    }

    #[test]
    fn test_a_strut_length_of_zero_is_the_small_angle_map() {
        let p = Pose {
            x_m: m(0.03),
            y_m: m(0.036),
            z_m: m(-0.02),
            ..Pose::default()
        };
        let j = kin().jacks_from_pose(&p);
        assert_eq!(
            j,
            [m(0.03), m(0.036), m(0.036), m(-0.02), m(-0.02), m(-0.02)]
        );
    }

    #[test]
    fn test_skew_of_uneven_jacks() {
        let j = [m(0.0), m(0.003), m(0.001), m(0.01), m(0.012), m(0.009)];
        assert_eq!(y_skew_m(&j), m(0.003) - m(0.001));
        assert_eq!(z_skew_m(&j), m(0.012) - m(0.009));
    }
}
