//! Loads by statics and the compliance in series with each jack (realistic profile).
//!
//! The six struts are a statically determinate mount, so their axial forces follow from
//! equilibrium alone: with the Jacobian `J` of [`super::geometry`] (row i: `[u_i, r_i × u_i]`)
//! the strut forces `f` (positive in compression, pushing the platform away from the base)
//! balance the external wrench `w` about the reference point, `Jᵀ·f + w = 0`. The wrench is the
//! weight (106 kN, plus Table 1's 24.9 kN ice if asked) at the centre of gravity, which turns
//! with the rotation axis, and the wind force at the centre of pressure. So the loads differ per
//! jack and change sign with elevation (the centre of gravity lies below the jack plane: at the
//! horizon the weight's moment loads z1 against z2 and z3), and they always sum to the load.
//!
//! Each jack's load on its drive is `−f_i` along its travel (compression pushes it shorter).
//!
//! # Compliance
//! In series with each jack sit two universal joints and the structure; under its force the
//! strut shortens by `f_i / k`, where the transducer, parallel to the jackscrew, cannot see it.
//! `k` comes from Table 3's K_uj and Table 1's beam stiffness as `[realistic.compliance]`
//! reads them. The compliance is quasi-static: with 3,500 kg on 86 MN/m its mode is at 25 Hz,
//! above the 1.6 Hz position loop and the loads' own bandwidth (wind gusts, elevation).
//!
//! The inertial forces of the subreflector are left to the drives' own moving mass: at Table 1's
//! 0.025 m/s² the 10,600 kg need 265 N (Table 1's "1 jack in x: 265 N, 2 in y: 131 N, 3 in z:
//! 88 N" are exactly that force shared out), 0.25 % of the weight.

use nalgebra::{Matrix6, Vector3, Vector6};
use serde::{Deserialize, Serialize};

use super::geometry::{StrutPose, Struts};
use super::JACKS;

/// `[realistic.compliance]`: what sits in series with each jack.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ComplianceParams {
    /// Axial stiffness of one universal joint [N/m].
    pub universal_joint_stiffness_n_per_m: f64,
    /// Universal joints per jack.
    pub universal_joints_per_jack: f64,
    /// Axial stiffness of the structure behind one jack [N/m].
    pub structure_stiffness_n_per_m: f64,
}

impl ComplianceParams {
    /// Checks every number; the error names the key.
    pub fn validate(&self) -> Result<(), (String, String)> {
        for (k, v) in [
            (
                "universal_joint_stiffness_n_per_m",
                self.universal_joint_stiffness_n_per_m,
            ),
            ("universal_joints_per_jack", self.universal_joints_per_jack),
            (
                "structure_stiffness_n_per_m",
                self.structure_stiffness_n_per_m,
            ),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err((
                    format!("realistic.compliance.{k}"),
                    format!("{v} must be > 0"),
                ));
            }
        }
        Ok(())
    }

    /// Compliance of one strut [m/N]: the joints and the structure in series.
    pub fn m_per_n(&self) -> f64 {
        self.universal_joints_per_jack / self.universal_joint_stiffness_n_per_m
            + 1.0 / self.structure_stiffness_n_per_m
    }
}

/// The external loads on the platform, in the positioner's frame \[N\].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ExternalLoads {
    /// Weight (and ice) as a force vector.
    pub weight_n: Vector3<f64>,
    /// Where it acts, platform frame, before the rotation axis turns it \[m\].
    pub centre_of_gravity_m: Vector3<f64>,
    /// Wind force.
    pub wind_n: Vector3<f64>,
    /// Where it acts, platform frame \[m\].
    pub centre_of_pressure_m: Vector3<f64>,
    /// Angle of the rotation axis \[rad\] (turns the centre of gravity about z).
    pub ring_rad: f64,
}

impl ExternalLoads {
    /// The wrench `[F, M]` about the reference point at `pose`.
    pub fn wrench(&self, pose: &StrutPose) -> Vector6<f64> {
        let (s, c) = self.ring_rad.sin_cos();
        let g = self.centre_of_gravity_m;
        let cg = Vector3::new(c * g[0] - s * g[1], s * g[0] + c * g[1], g[2]);
        let arm_g = Struts::lever_m(pose, &cg);
        let arm_w = Struts::lever_m(pose, &self.centre_of_pressure_m);
        let f = self.weight_n + self.wind_n;
        let m = arm_g.cross(&self.weight_n) + arm_w.cross(&self.wind_n);
        Vector6::new(f[0], f[1], f[2], m[0], m[1], m[2])
    }
}

/// The strut forces \[N\] (positive in compression) that balance `wrench`, given the inverse of
/// the Jacobian at (or next to) the pose: `f = −J⁻ᵀ·w`.
pub fn strut_forces_n(j_inv: &Matrix6<f64>, wrench: &Vector6<f64>) -> [f64; JACKS] {
    let f = -j_inv.tr_mul(wrench);
    core::array::from_fn(|i| f[i])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::assembly::gravity;
    use crate::assembly::AssemblyParams;

    fn setup() -> (Struts, ExternalLoads) {
        let p = AssemblyParams::builtin();
        let g = &p.realistic.geometry;
        let v = |a: [f64; 3]| Vector3::new(a[0], a[1], a[2]);
        (
            Struts::new(g),
            ExternalLoads {
                weight_n: Vector3::zeros(),
                centre_of_gravity_m: v(g.centre_of_gravity_m),
                wind_n: Vector3::zeros(),
                centre_of_pressure_m: v(g.centre_of_pressure_m),
                ring_rad: 0.0,
            },
        )
    }

    #[test]
    fn statics_sum_to_the_load_at_0_45_and_90_degrees() {
        let (s, mut loads) = setup();
        let w = 106_000.0;
        let pose = StrutPose::translated(0.002, -0.03, 0.015);
        let j = s.jacobian(&pose);
        let j_inv = j.try_inverse().unwrap_or_else(Matrix6::identity);
        let mut z_at = Vec::new();
        for el in [0.0, 45.0, 90.0] {
            let g = gravity::components(w, el);
            loads.weight_n = Vector3::new(g.x_n, g.y_n, g.z_n);
            let wrench = loads.wrench(&pose);
            let f = strut_forces_n(&j_inv, &wrench);
            // the struts' forces on the platform plus the load: zero force and zero moment
            let on_platform = j.transpose() * Vector6::from_fn(|i, _| f[i]);
            let residual = (on_platform + wrench).amax();
            assert!(residual < 1e-6, "el {el}: {residual} N");
            // the force vectors of the six struts add up to minus the weight
            let mut sum = Vector3::zeros();
            for (i, fi) in f.iter().enumerate() {
                sum += Vector3::new(j[(i, 0)], j[(i, 1)], j[(i, 2)]) * *fi;
            }
            assert!((sum + loads.weight_n).norm() < 1e-6, "el {el}: {sum}");
            assert!((sum.norm() - w).abs() < 1e-6);
            z_at.push((f[3], f[4], f[5]));
        }
        // loads differ per jack and change sign with elevation: at the horizon the weight's
        // moment about x (centre of gravity below the jack plane) pushes z1 and pulls z2, z3
        let (z1_0, z2_0, z3_0) = z_at[0];
        assert!(z1_0 > 0.0 && z2_0 < 0.0 && z3_0 < 0.0, "at 0 deg: {z_at:?}");
        let (z1_90, z2_90, z3_90) = z_at[2];
        assert!(
            z1_90 > 0.0 && z2_90 > 0.0 && z3_90 > 0.0,
            "all carry it at zenith"
        );
        assert!(
            (z2_90 - z3_90).abs() > 1000.0,
            "the lateral centre of gravity splits z2, z3 at zenith: {z_at:?}"
        );
    }

    #[test]
    fn the_x_jack_takes_a_side_wind() {
        let (s, mut loads) = setup();
        let j_inv = s
            .jacobian(&StrutPose::NOMINAL)
            .try_inverse()
            .unwrap_or_else(Matrix6::identity);
        loads.wind_n = Vector3::new(2000.0, 0.0, 0.0);
        let f = strut_forces_n(&j_inv, &loads.wrench(&StrutPose::NOMINAL));
        assert!((f[0] + 2000.0).abs() < 1e-6, "x strut pulls: {f:?}");
        // its moment about y (centre of pressure below the jack plane) goes into z2, z3
        assert!((f[4] - f[5]).abs() > 100.0);
    }

    #[test]
    fn compliance_is_the_joints_and_the_structure_in_series() {
        let c = ComplianceParams {
            universal_joint_stiffness_n_per_m: 400e6,
            universal_joints_per_jack: 2.0,
            structure_stiffness_n_per_m: 150e6,
        };
        let k = 1.0 / c.m_per_n();
        assert!((k - 1.0 / (2.0 / 400e6 + 1.0 / 150e6)).abs() < 1.0);
        assert!((k - 85.7e6).abs() < 0.1e6, "{k}");
    }
}
