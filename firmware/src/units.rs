//! Fixed-point quantities in physical units.
//!
//! Every quantity the controller computes with carries its unit in its type name. The formats
//! (from the `fixed` crate) are chosen so that the full travel and speed ranges of Table 1 fit
//! with margin and the resolution is far below the 0.05 mm / 0.0022 deg accuracy:
//!
//! | type | format | range | resolution |
//! |---|---|---|---|
//! | [`Metres`] | `I8F24` | ±128 m | 2⁻²⁴ m ≈ 0.0596 µm |
//! | [`MetresPerSecond`] | `I8F24` | ±128 m/s | 2⁻²⁴ m/s ≈ 0.0596 µm/s |
//! | [`Degrees`] | `I16F16` | ±32768 deg | 2⁻¹⁶ deg ≈ 15.3 µdeg |
//! | [`DegreesPerSecond`] | `I16F16` | ±32768 deg/s | 2⁻¹⁶ deg/s ≈ 15.3 µdeg/s |
//! | [`MetresPerSecondSquared`] | `I8F24` | ±128 m/s² | 2⁻²⁴ m/s² |
//! | [`DegreesPerSecondSquared`] | `I16F16` | ±32768 deg/s² | 2⁻¹⁶ deg/s² |
//! | [`Radians`] | `I8F24` | ±128 rad | 2⁻²⁴ rad ≈ 0.0596 µrad |
//! | [`PerSecond`] | `I8F24` | ±128 1/s | 2⁻²⁴ 1/s (loop gains) |
//! | [`Ratio`] | `I8F24` | ±128 | 2⁻²⁴ (dimensionless factors) |
//!
//! Arithmetic on them in the firmware uses saturating or checked operations, so an overflow can
//! neither panic nor wrap.

use fixed::types::{I16F16, I8F24};

/// A length or position in metres (`I8F24`: ±128 m, 2⁻²⁴ m ≈ 0.0596 µm).
pub type Metres = I8F24;
/// A linear speed in metres per second (`I8F24`: ±128 m/s, 2⁻²⁴ m/s).
pub type MetresPerSecond = I8F24;
/// An angle in degrees (`I16F16`: ±32768 deg, 2⁻¹⁶ deg ≈ 15.3 µdeg).
pub type Degrees = I16F16;
/// An angular rate in degrees per second (`I16F16`: ±32768 deg/s, 2⁻¹⁶ deg/s).
pub type DegreesPerSecond = I16F16;
/// A linear acceleration in metres per second squared (`I8F24`: ±128 m/s², 2⁻²⁴ m/s²).
pub type MetresPerSecondSquared = I8F24;
/// An angular acceleration in degrees per second squared (`I16F16`: ±32768 deg/s², 2⁻¹⁶).
pub type DegreesPerSecondSquared = I16F16;
/// A small angle (tilt, twist) in radians (`I8F24`: ±128 rad, 2⁻²⁴ rad ≈ 0.0596 µrad).
pub type Radians = I8F24;
/// A loop gain in 1/s (`I8F24`: ±128 1/s, 2⁻²⁴ 1/s).
pub type PerSecond = I8F24;
/// A dimensionless factor (`I8F24`: ±128, 2⁻²⁴).
pub type Ratio = I8F24;
