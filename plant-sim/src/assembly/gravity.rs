//! Gravity on the jacks as the antenna moves in elevation.
//!
//! # Geometry (the convention of this module, stated because the article gives none)
//! Axes are fixed to the subreflector positioner, as in the article's Fig. 1:
//! - **z** along the antenna's boresight (the subreflector axis), positive away from the main
//!   reflector, i.e. towards the sky;
//! - **y** in the elevation plane, perpendicular to z, positive towards the zenith when the
//!   antenna points at the horizon;
//! - **x** along the elevation axis, which is horizontal whatever the azimuth.
//!
//! At elevation `el` gravity in this frame is `−g·(0, cos el, sin el)`: the z jacks see the
//! weight times `sin el` (all of it at zenith), the y jacks `cos el` (all of it at the horizon),
//! and the x jack none at any elevation. Azimuth does not enter: it turns the whole antenna
//! about the vertical.
//!
//! Each axis's jacks are parallel to it and share its component equally (three z jacks on the
//! torus circle at 120°, two y jacks, one x jack), so the axial load on each jack is
//! `−W·sin el / 3` (z), `−W·cos el / 2` (y), `0` (x); the sum over the six jacks' axial loads
//! equals the weight's components, and their vector sum has magnitude `W`.
//!
//! # Numbers
//! `W` is Table 1's "mass of subreflector and torus gravity", 106 kN, plus (optionally) the
//! 24.9 kN ice load of Table 1. Two things in Table 1 do not follow from each other, and we say
//! so rather than hide it:
//! - 106 kN is not (6300 + 4300) kg × 9.80665 m/s² = 103.95 kN (2.0 % less); we use 106 kN as
//!   printed for the load and the masses as printed for the inertia.
//! - the rows "3 jacks in z: 88 N, 2 jacks in y: 131 N, 1 jack in x: 265 N" are ≈ 265 N per axis
//!   split over its jacks; 106 kN / 3 = 35.3 kN per z jack is 400 times more. They cannot be the
//!   weight's share and are not used here.
//!
//! The sign convention is that of the drive model's load input: a positive force pushes the
//! moving mass in the jack's positive direction.

use crate::assembly::JACKS;

/// Which translation axis each jack belongs to, in channel order `x, y1, y2, z1, z2, z3`.
pub const JACK_AXIS: [crate::params::Axis; JACKS] = {
    use crate::params::Axis::{X, Y, Z};
    [X, Y, Y, Z, Z, Z]
};

/// The gravity components along the positioner's axes at an elevation \[N\].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GravityComponents {
    /// Along x (the elevation axis): always 0.
    pub x_n: f64,
    /// Along y: `−W·cos el`.
    pub y_n: f64,
    /// Along z: `−W·sin el`.
    pub z_n: f64,
}

/// Gravity components on the subreflector of weight `weight_n` at `elevation_deg`.
pub fn components(weight_n: f64, elevation_deg: f64) -> GravityComponents {
    let (s, c) = elevation_deg.to_radians().sin_cos();
    GravityComponents {
        x_n: 0.0,
        y_n: -weight_n * c,
        z_n: -weight_n * s,
    }
}

/// Axial load on each jack \[N\], channel order, positive in the jack's positive direction.
pub fn jack_loads_n(weight_n: f64, elevation_deg: f64) -> [f64; JACKS] {
    let g = components(weight_n, elevation_deg);
    let mut loads = [0.0; JACKS];
    for (load, axis) in loads.iter_mut().zip(JACK_AXIS) {
        let share = f64::from(axis.jacks());
        *load = match axis {
            crate::params::Axis::X => g.x_n,
            crate::params::Axis::Y => g.y_n / share,
            crate::params::Axis::Z => g.z_n / share,
        };
    }
    loads
}

#[cfg(test)]
mod tests {
    use super::*;

    const W: f64 = 106_000.0;

    #[test]
    fn sum_of_axial_loads_equals_weight_components() {
        for el in [0.0, 10.0, 33.3, 45.0, 60.0, 88.0, 90.0] {
            let loads = jack_loads_n(W, el);
            let g = components(W, el);
            let y: f64 = loads[1..3].iter().sum();
            let z: f64 = loads[3..6].iter().sum();
            assert!((loads[0] - g.x_n).abs() < 1e-9);
            assert!((y - g.y_n).abs() < 1e-9, "el {el}: y {y} vs {}", g.y_n);
            assert!((z - g.z_n).abs() < 1e-9, "el {el}: z {z} vs {}", g.z_n);
            let magnitude = (loads[0].powi(2) + y.powi(2) + z.powi(2)).sqrt();
            assert!((magnitude - W).abs() < 1e-6, "el {el}: |F| {magnitude}");
        }
    }

    #[test]
    fn z_jacks_carry_the_weight_at_zenith_and_y_jacks_at_horizon() {
        let zenith = jack_loads_n(W, 90.0);
        let horizon = jack_loads_n(W, 0.0);
        assert!((zenith[3] + W / 3.0).abs() < 1e-6);
        assert!(zenith[1].abs() < 1e-6);
        assert!((horizon[1] + W / 2.0).abs() < 1e-6);
        assert!(horizon[4].abs() < 1e-6);
        assert_eq!(zenith[0], 0.0);
    }
}
