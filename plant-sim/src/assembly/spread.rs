//! Spread between the six jacks (realistic profile): each draws its own friction, efficiency,
//! amplifier gain and transducer scale and offset from the tolerances of `[realistic.spread]`.
//!
//! Every value is drawn uniformly within ± its tolerance: production and setting tolerances are
//! stated as limits, and a uniform draw is the least assuming distribution inside limits. The
//! draws come from their own seeded stream ([`super::streams`]), so the same seed gives the same
//! six jacks on every platform, and another seed another six.

use rand::Rng;
use rand_pcg::Pcg64Mcg;
use serde::{Deserialize, Serialize};

use super::JACKS;

/// `[realistic.spread]`: the tolerances (relative unless the key has a unit).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpreadParams {
    /// Every friction of a jack (worm μ, drag, the motor's T_f) scales by 1 ± this.
    pub friction_tolerance: f64,
    /// The ball screw's and gearbox's losses (1 − η) scale by 1 ± this.
    pub efficiency_tolerance: f64,
    /// The amplifier gain Ka scales by 1 ± this.
    pub amplifier_gain_tolerance: f64,
    /// The transducer's gradient error: reading = offset + (1 + scale)·travel, |scale| ≤ this.
    pub transducer_scale_tolerance: f64,
    /// The transducer's zero error \[m\], |offset| ≤ this.
    pub transducer_offset_tolerance_m: f64,
}

impl SpreadParams {
    /// Checks every tolerance (finite, ≥ 0, relative ones below 1); the error names the key.
    pub fn validate(&self) -> Result<(), (String, String)> {
        for (k, v, max) in [
            ("friction_tolerance", self.friction_tolerance, 0.9),
            ("efficiency_tolerance", self.efficiency_tolerance, 0.9),
            (
                "amplifier_gain_tolerance",
                self.amplifier_gain_tolerance,
                0.9,
            ),
            (
                "transducer_scale_tolerance",
                self.transducer_scale_tolerance,
                0.1,
            ),
            (
                "transducer_offset_tolerance_m",
                self.transducer_offset_tolerance_m,
                0.01,
            ),
        ] {
            if !(v.is_finite() && (0.0..=max).contains(&v)) {
                return Err((
                    format!("realistic.spread.{k}"),
                    format!("{v} not in 0..={max}"),
                ));
            }
        }
        Ok(())
    }
}

/// One jack's draw.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JackSpread {
    /// Factor on every friction of the jack.
    pub friction_factor: f64,
    /// Factor on the ball screw's and gearbox's losses.
    pub efficiency_factor: f64,
    /// Factor on the amplifier gain.
    pub amplifier_gain_factor: f64,
    /// Transducer gradient error (reading = offset + (1 + scale)·travel).
    pub transducer_scale: f64,
    /// Transducer zero error \[m\].
    pub transducer_offset_m: f64,
}

impl JackSpread {
    /// The nominal jack.
    pub const NOMINAL: JackSpread = JackSpread {
        friction_factor: 1.0,
        efficiency_factor: 1.0,
        amplifier_gain_factor: 1.0,
        transducer_scale: 0.0,
        transducer_offset_m: 0.0,
    };

    /// Draws one jack from `p` with `rng`.
    pub fn draw(p: &SpreadParams, rng: &mut Pcg64Mcg) -> Self {
        let mut within = |tol: f64| {
            let u: f64 = rng.random_range(-1.0..=1.0);
            u * tol
        };
        Self {
            friction_factor: 1.0 + within(p.friction_tolerance),
            efficiency_factor: 1.0 + within(p.efficiency_tolerance),
            amplifier_gain_factor: 1.0 + within(p.amplifier_gain_tolerance),
            transducer_scale: within(p.transducer_scale_tolerance),
            transducer_offset_m: within(p.transducer_offset_tolerance_m),
        }
    }

    /// The six jacks, in channel order, from `rng`.
    pub fn draw_all(p: &SpreadParams, rng: &mut Pcg64Mcg) -> [JackSpread; JACKS] {
        core::array::from_fn(|_| Self::draw(p, rng))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn params() -> SpreadParams {
        SpreadParams {
            friction_tolerance: 0.15,
            efficiency_tolerance: 0.3,
            amplifier_gain_tolerance: 0.05,
            transducer_scale_tolerance: 5e-4,
            transducer_offset_tolerance_m: 20e-6,
        }
    }

    #[test]
    fn draws_stay_within_tolerance_and_differ_per_jack_and_seed() {
        let p = params();
        let mut rng = Pcg64Mcg::seed_from_u64(3);
        let a = JackSpread::draw_all(&p, &mut rng);
        for j in &a {
            assert!((j.friction_factor - 1.0).abs() <= 0.15);
            assert!((j.amplifier_gain_factor - 1.0).abs() <= 0.05);
            assert!(j.transducer_scale.abs() <= 5e-4);
            assert!(j.transducer_offset_m.abs() <= 20e-6);
        }
        assert_ne!(a[0], a[1], "the jacks differ");
        let again = JackSpread::draw_all(&p, &mut Pcg64Mcg::seed_from_u64(3));
        assert_eq!(a, again, "the same seed gives the same jacks");
        let other = JackSpread::draw_all(&p, &mut Pcg64Mcg::seed_from_u64(4));
        assert_ne!(a, other, "another seed another spread");
    }

    #[test]
    fn zero_tolerance_is_the_nominal_jack() {
        let p = SpreadParams {
            friction_tolerance: 0.0,
            efficiency_tolerance: 0.0,
            amplifier_gain_tolerance: 0.0,
            transducer_scale_tolerance: 0.0,
            transducer_offset_tolerance_m: 0.0,
        };
        let j = JackSpread::draw(&p, &mut Pcg64Mcg::seed_from_u64(9));
        assert_eq!(j.friction_factor, 1.0);
        assert_eq!(j.transducer_offset_m.abs(), 0.0);
        assert!(p.validate().is_ok());
        assert!(params().validate().is_ok());
    }
}
