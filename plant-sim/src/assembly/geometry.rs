//! The six struts and the exact kinematics (realistic profile): jack lengths ⇄ 6-DOF pose.
//!
//! §III: each jack carries a universal joint at both ends, so each is a two-force member (a
//! strut) between a point on the torus (platform) and a point on the structure (base), and the
//! six form a statically determinate mount: x along x through the centre; y1, y2 along y at
//! x = ±b; z1..z3 along z on the torus circle at 90°, 210°, 330°, as the firmware's geometry
//! says (`assembly.toml` `[realistic.geometry]`, pin-to-pin lengths illustrative).
//!
//! A pose is the platform's displacement from the nominal (every jack at zero travel): a
//! translation `t` of its reference point (the torus centre) and a rotation `R`. A strut's
//! length is `ℓ_i = |R·p_i + t − b_i|`, exact (the inverse kinematics, closed form). The
//! forward kinematics (lengths → pose) solves `ℓ(pose) = ℓ*` by Newton's method, with the
//! Jacobian `J` whose row i is `[u_i, (R·p_i) × u_i]` (u_i the strut's unit vector, from base to
//! platform): the same matrix gives the statics ([`super::statics`]). Started from the last
//! pose, one or two steps converge to far below a nanometre.
//!
//! [`small_angle_pose`] is the firmware's map (x = the x jack, y = the mean of the y jacks,
//! z = the mean of the z jacks); against the exact pose it shows the error of that map, e.g.
//! y²/2L on z when the z struts lean under a lateral offset y.

use nalgebra::{Matrix6, Rotation3, UnitQuaternion, Vector3, Vector6};
use serde::{Deserialize, Serialize};

use super::JACKS;

/// `[realistic.geometry]`: attachment points and the centre of gravity, in the positioner's
/// frame at the nominal pose \[m\] (axes as in [`super::gravity`]; origin at the torus centre).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GeometryParams {
    /// Where each jack meets the torus, channel order x, y1, y2, z1, z2, z3.
    pub platform_points_m: [[f64; 3]; JACKS],
    /// Where each jack meets the structure, same order.
    pub base_points_m: [[f64; 3]; JACKS],
    /// Centre of gravity of subreflector and torus at rotation 0 (it turns with the rotation
    /// axis about z).
    pub centre_of_gravity_m: [f64; 3],
    /// Where the wind load acts (the subreflector's centre of pressure).
    pub centre_of_pressure_m: [f64; 3],
}

impl GeometryParams {
    /// Checks the points (finite, struts longer than 0.1 m, a mount that is not singular);
    /// the error names the key.
    pub fn validate(&self) -> Result<(), (String, String)> {
        let key = |k: &str| format!("realistic.geometry.{k}");
        let finite = |v: &[f64; 3]| v.iter().all(|x| x.is_finite());
        for (k, pts) in [
            ("platform_points_m", &self.platform_points_m),
            ("base_points_m", &self.base_points_m),
        ] {
            if !pts.iter().all(finite) {
                return Err((key(k), "not finite".into()));
            }
        }
        for (k, p) in [
            ("centre_of_gravity_m", &self.centre_of_gravity_m),
            ("centre_of_pressure_m", &self.centre_of_pressure_m),
        ] {
            if !finite(p) {
                return Err((key(k), "not finite".into()));
            }
        }
        let struts = Struts::new(self);
        if struts.nominal_lengths_m().iter().any(|l| *l < 0.1) {
            return Err((
                key("base_points_m"),
                "every strut must be longer than 0.1 m".into(),
            ));
        }
        if struts.jacobian(&StrutPose::NOMINAL).try_inverse().is_none()
            || struts.jacobian(&StrutPose::NOMINAL).determinant().abs() < 1e-9
        {
            return Err((
                key("base_points_m"),
                "the six struts do not hold all six degrees of freedom".into(),
            ));
        }
        Ok(())
    }
}

/// The platform's displacement from the nominal pose.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StrutPose {
    /// Translation of the reference point (torus centre) \[m\].
    pub translation_m: Vector3<f64>,
    /// Rotation about the reference point.
    pub rotation: UnitQuaternion<f64>,
}

impl StrutPose {
    /// Every jack at zero travel.
    pub const NOMINAL: StrutPose = StrutPose {
        translation_m: Vector3::new(0.0, 0.0, 0.0),
        rotation: UnitQuaternion::new_unchecked(nalgebra::Quaternion::new(1.0, 0.0, 0.0, 0.0)),
    };

    /// A pure translation.
    pub fn translated(x_m: f64, y_m: f64, z_m: f64) -> Self {
        Self {
            translation_m: Vector3::new(x_m, y_m, z_m),
            ..Self::NOMINAL
        }
    }

    /// Tilts about x, y and twist about z \[rad\] (the rotation vector; small).
    pub fn tilts_rad(&self) -> Vector3<f64> {
        self.rotation.scaled_axis()
    }

    /// This pose moved by the small displacement `d` = (δt, δω): translation plus a rotation
    /// by the rotation vector δω (applied after the current one, about the reference point).
    fn moved(&self, d: &Vector6<f64>) -> Self {
        let dt = Vector3::new(d[0], d[1], d[2]);
        let dw = Vector3::new(d[3], d[4], d[5]);
        Self {
            translation_m: self.translation_m + dt,
            rotation: UnitQuaternion::from_scaled_axis(dw) * self.rotation,
        }
    }
}

/// The six struts with their attachment points.
#[derive(Clone, Debug, PartialEq)]
pub struct Struts {
    platform: [Vector3<f64>; JACKS],
    base: [Vector3<f64>; JACKS],
    nominal_m: [f64; JACKS],
}

/// Below this strut-length residual \[m\] the forward kinematics is converged.
pub const FK_TOLERANCE_M: f64 = 1e-12;
/// Newton steps at most per solve (one or two are normal from the last pose).
const FK_MAX_STEPS: usize = 8;

impl Struts {
    /// The struts of `p`.
    pub fn new(p: &GeometryParams) -> Self {
        let v = |a: &[f64; 3]| Vector3::new(a[0], a[1], a[2]);
        let platform = p.platform_points_m.each_ref().map(v);
        let base = p.base_points_m.each_ref().map(v);
        let mut nominal_m = [0.0; JACKS];
        for ((n, pi), bi) in nominal_m.iter_mut().zip(&platform).zip(&base) {
            *n = (pi - bi).norm();
        }
        Self {
            platform,
            base,
            nominal_m,
        }
    }

    /// Pin-to-pin length of every strut at the nominal pose \[m\].
    pub fn nominal_lengths_m(&self) -> [f64; JACKS] {
        self.nominal_m
    }

    /// Strut lengths at `pose` \[m\] (inverse kinematics, exact).
    pub fn lengths_m(&self, pose: &StrutPose) -> [f64; JACKS] {
        let r = pose.rotation.to_rotation_matrix();
        let mut l = [0.0; JACKS];
        for ((l, p), b) in l.iter_mut().zip(&self.platform).zip(&self.base) {
            *l = (r * p + pose.translation_m - b).norm();
        }
        l
    }

    /// The extension of every strut beyond its nominal length at `pose` \[m\].
    pub fn extensions_m(&self, pose: &StrutPose) -> [f64; JACKS] {
        let mut e = self.lengths_m(pose);
        for (e, n) in e.iter_mut().zip(self.nominal_m) {
            *e -= n;
        }
        e
    }

    /// Where the platform point `p` (platform frame, e.g. the centre of gravity) is at `pose`,
    /// relative to the reference point \[m\].
    pub fn lever_m(pose: &StrutPose, p: &Vector3<f64>) -> Vector3<f64> {
        pose.rotation * p
    }

    /// The Jacobian at `pose`: row i is `[u_i, (R·p_i) × u_i]`, so that a small displacement
    /// (δt, δω) changes strut i by `J_i·(δt, δω)`, and strut forces f (positive pushing the
    /// platform away from the base) exert the wrench `Jᵀ·f` about the reference point.
    pub fn jacobian(&self, pose: &StrutPose) -> Matrix6<f64> {
        let r: Rotation3<f64> = pose.rotation.to_rotation_matrix();
        let mut j = Matrix6::zeros();
        for (i, (p, b)) in self.platform.iter().zip(&self.base).enumerate() {
            let arm = r * p;
            let d = arm + pose.translation_m - b;
            let u = d / d.norm();
            let m = arm.cross(&u);
            for k in 0..3 {
                j[(i, k)] = u[k];
                j[(i, k + 3)] = m[k];
            }
        }
        j
    }
}

/// The forward kinematics: the pose whose strut extensions are `extensions_m`, by Newton's
/// method from `start` with the inverse Jacobian `j_inv` (refreshed here when a step does not
/// contract well). Returns the pose and the number of Newton steps taken.
pub fn solve_pose(
    struts: &Struts,
    extensions_m: &[f64; JACKS],
    start: &StrutPose,
    j_inv: &mut Matrix6<f64>,
) -> (StrutPose, usize) {
    let mut pose = *start;
    let residual = |pose: &StrutPose| {
        let e = struts.extensions_m(pose);
        Vector6::from_fn(|i, _| e[i] - extensions_m[i])
    };
    let mut r = residual(&pose);
    let mut r_max = r.amax();
    let mut steps = 0;
    while r_max > FK_TOLERANCE_M && steps < FK_MAX_STEPS {
        // −(J⁻¹·r), not (−J⁻¹)·r: the same numbers (negation is exact) without negating the
        // whole matrix every step
        let next = pose.moved(&-(*j_inv * r));
        let r_next = residual(&next);
        let next_max = r_next.amax();
        steps += 1;
        if next_max > 0.1 * r_max && r_max > 1e-9 {
            // a stale Jacobian: refresh it where we are and step again
            if let Some(inv) = struts.jacobian(&pose).try_inverse() {
                *j_inv = inv;
            }
            continue;
        }
        pose = next;
        r = r_next;
        r_max = next_max;
    }
    (pose, steps)
}

/// The firmware's small-angle map of six jack travels to (x, y, z) \[m\]: the x jack, the mean
/// of the y jacks, the mean of the z jacks.
pub fn small_angle_pose(travel_m: &[f64; JACKS]) -> (f64, f64, f64) {
    let [x, y1, y2, z1, z2, z3] = *travel_m;
    (x, 0.5 * (y1 + y2), (z1 + z2 + z3) / 3.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The built-in geometry of assembly.toml.
    fn geometry() -> GeometryParams {
        crate::assembly::AssemblyParams::builtin()
            .realistic
            .geometry
            .clone()
    }

    #[test]
    fn nominal_pose_has_nominal_lengths_and_a_regular_jacobian() {
        let g = geometry();
        assert!(g.validate().is_ok());
        let s = Struts::new(&g);
        let e = s.extensions_m(&StrutPose::NOMINAL);
        assert!(e.iter().all(|e| e.abs() < 1e-15), "{e:?}");
        // at the nominal pose each jack acts along its own axis, as the firmware assumes
        let j = s.jacobian(&StrutPose::NOMINAL);
        for (i, axis) in [0usize, 1, 1, 2, 2, 2].iter().enumerate() {
            assert!((j[(i, *axis)] - 1.0).abs() < 1e-12, "jack {i}: {j}");
        }
    }

    #[test]
    fn forward_kinematics_inverts_the_inverse_exactly() {
        let s = Struts::new(&geometry());
        let target = StrutPose {
            translation_m: Vector3::new(0.004, -0.038, 0.017),
            rotation: UnitQuaternion::from_scaled_axis(Vector3::new(2e-4, -1e-4, 3e-4)),
        };
        let ext = s.extensions_m(&target);
        let mut j_inv = s
            .jacobian(&StrutPose::NOMINAL)
            .try_inverse()
            .unwrap_or_else(Matrix6::identity);
        let (pose, steps) = solve_pose(&s, &ext, &StrutPose::NOMINAL, &mut j_inv);
        assert!(steps <= FK_MAX_STEPS);
        let dt = (pose.translation_m - target.translation_m).amax();
        let dw = (pose.tilts_rad() - target.tilts_rad()).amax();
        assert!(dt < 1e-11 && dw < 1e-11, "{dt} {dw}");
        // from a pose next to it, one step does it
        let near = s.extensions_m(&StrutPose {
            translation_m: target.translation_m + Vector3::new(20e-6, 0.0, -10e-6),
            ..target
        });
        let mut j_inv = s
            .jacobian(&pose)
            .try_inverse()
            .unwrap_or_else(Matrix6::identity);
        let (_, steps) = solve_pose(&s, &near, &pose, &mut j_inv);
        assert!(steps <= 2, "{steps} steps");
    }

    #[test]
    fn a_lateral_offset_shortens_z_as_the_struts_lean() {
        // z jacks unchanged, y jacks out by 38 mm: the platform swings on the z struts and drops
        // by y²/2L (L = 1.5 m); the firmware's map says z = 0
        let g = geometry();
        let s = Struts::new(&g);
        let ext = [0.0, 0.038, 0.038, 0.0, 0.0, 0.0];
        let mut j_inv = s
            .jacobian(&StrutPose::NOMINAL)
            .try_inverse()
            .unwrap_or_else(Matrix6::identity);
        let (pose, _) = solve_pose(&s, &ext, &StrutPose::NOMINAL, &mut j_inv);
        let lz = s.nominal_lengths_m()[3];
        let expect = -(0.038f64.powi(2)) / (2.0 * lz);
        let z = pose.translation_m[2];
        assert!((z - expect).abs() < 0.02 * expect.abs(), "{z} vs {expect}");
        let (_, _, z_small) = small_angle_pose(&ext);
        assert_eq!(z_small, 0.0);
        assert!(
            (z - z_small).abs() > 4e-4,
            "the small-angle map is 0.48 mm off"
        );
    }
}
