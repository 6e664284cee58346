//! Physical quantities in fixed point: one newtype per unit, with only the arithmetic that
//! makes physical sense.
//!
//! Every quantity the controller computes with is a newtype over a `fixed` number with a
//! private field, so a length cannot be added to a speed, a speed cannot be used as a gain, and
//! every conversion goes through a named function: wire integers ([`wire`]: nm, µdeg, ADC and
//! DAC words), raw bits (`from_bits`/`to_bits`), floats for host-side models and tests
//! (`from_f64`/`to_f64`). The formats are chosen so that the full travel and speed ranges of
//! Table 1 fit with margin and the resolution is far below the 0.05 mm / 0.0022 deg accuracy:
//!
//! | type | format | range | resolution |
//! |---|---|---|---|
//! | [`Metres`] | `I8F24` | ±128 m | 2⁻²⁴ m ≈ 0.0596 µm |
//! | [`MetresPerSecond`] | `I8F24` | ±128 m/s | 2⁻²⁴ m/s ≈ 0.0596 µm/s |
//! | [`MetresPerSecondSquared`] | `I8F24` | ±128 m/s² | 2⁻²⁴ m/s² |
//! | [`Radians`] | `I8F24` | ±128 rad | 2⁻²⁴ rad ≈ 0.0596 µrad |
//! | [`PerSecond`] | `I8F24` | ±128 1/s | 2⁻²⁴ 1/s (loop gains) |
//! | [`PerMetre`] | `I8F24` | ±128 1/m | 2⁻²⁴ 1/m (reciprocal lever arms) |
//! | [`Ratio`] | `I8F24` | ±128 | 2⁻²⁴ (dimensionless factors) |
//! | [`Degrees`] | `I16F16` | ±32768 deg | 2⁻¹⁶ deg ≈ 15.3 µdeg |
//! | [`DegreesPerSecond`] | `I16F16` | ±32768 deg/s | 2⁻¹⁶ deg/s ≈ 15.3 µdeg/s |
//! | [`DegreesPerSecondSquared`] | `I16F16` | ±32768 deg/s² | 2⁻¹⁶ deg/s² |
//! | [`DegreesSquaredPerSecondSquared`] | `I16F16` | ±32768 deg²/s² | 2⁻¹⁶ deg²/s² (speed²: v² = 2·a·d) |
//! | [`SecondsPerDegree`] | `I16F16` | ±32768 s/deg | 2⁻¹⁶ s/deg (reciprocal speeds) |
//! | [`CountsPerMetrePerSecond`] | `u32` | 0 … 2³² − 1 | 1 DAC count per m/s (jack drives) |
//! | [`CountsPerDegreePerSecond`] | `I16F16` | 0 … 32768 | 2⁻¹⁶ DAC count per deg/s (rotation drives) |
//! | [`ScanPeriod`] | `u32` µs and `T·2³²` in a `u32` | 1 µs … 1 s (exclusive) | 1 µs; 2⁻³² s |
//!
//! # The arithmetic rule
//!
//! **Every operation saturates or is checked; none panics, none wraps.** `+`, `−` and unary
//! `−` on a quantity of one unit, `×` by another unit where the product is a unit of this
//! table, `× i32` (a pure number) and [`abs`](Metres::abs) saturate at the format's range;
//! `÷ i32` truncates toward zero and saturates (`÷ 0` gives the largest value of the
//! dividend's sign, `0 ÷ 0` gives 0); the `checked_*` functions (used where settings are turned
//! into constants) return `None` instead. Products are truncated toward −∞ (the `fixed` crate's
//! rule), except where a function says otherwise. A product of mixed formats is computed
//! exactly in 64 bits and truncated once into the result's format.
//!
//! The two roundings of a scan-period product are both kept, by name, because the recorded
//! replay vectors depend on each ([`ScanPeriod`]): per-scan products (`v·T` in the scan, and the
//! rotation's acceleration step) go through the Q32 period and truncate; the jack's
//! acceleration step is rounded to nearest from the exact µs count when the settings are turned
//! into gains.

pub(crate) mod divide;
mod period;
mod products;
pub mod wire;

pub use period::ScanPeriod;
pub use wire::{CountsPerDegreePerSecond, CountsPerMetrePerSecond, ResolverScale};

use fixed::types::{I16F16, I8F24};

/// `v` saturated to the `i32` range. Written on the halves: `v` fits when its high word is the
/// sign extension of its low one, else the bound of `v`'s sign is `MAX ^ (hi >> 31)` (a
/// compare and a conditional `eor` on the target; the scan saturates a few dozen products,
/// and this form instead of `try_from` cut the self-test's mean scan by ~300 instructions).
#[inline(always)]
pub(crate) fn saturate_i32(v: i64) -> i32 {
    let (hi, lo) = ((v >> 32) as i32, v as i32);
    if hi == lo >> 31 {
        lo
    } else {
        i32::MAX ^ (hi >> 31)
    }
}

/// Defines a quantity: the newtype, its constants and conversions, and the arithmetic within
/// its own unit (see the module docs for the rule).
macro_rules! quantity {
    ($(#[$doc:meta])* $name:ident($fixed:ty), $unit:literal) => {
        $(#[$doc])*
        #[derive(Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Hash)]
        pub struct $name($fixed);

        impl $name {
            /// Zero.
            pub const ZERO: Self = Self(<$fixed>::ZERO);
            /// The most positive value.
            pub const MAX: Self = Self(<$fixed>::MAX);
            /// The most negative value.
            pub const MIN: Self = Self(<$fixed>::MIN);
            /// The resolution (one LSB).
            pub const DELTA: Self = Self(<$fixed>::DELTA);

            /// A decimal literal in this unit, e.g. `const { Metres::lit("0.0762") }`: evaluated
            /// at compile time in a const context, where a literal that does not fit fails the
            /// build.
            pub const fn lit(src: &str) -> Self {
                Self(<$fixed>::lit(src))
            }

            /// From the raw bits of the format (see the module table).
            pub const fn from_bits(bits: i32) -> Self {
                Self(<$fixed>::from_bits(bits))
            }

            /// The raw bits of the format (see the module table).
            pub const fn to_bits(self) -> i32 {
                self.0.to_bits()
            }

            /// From a float (host-side models and tests): nearest, saturating at the range;
            /// NaN is zero.
            pub fn from_f64(v: f64) -> Self {
                if v.is_nan() {
                    Self::ZERO
                } else {
                    Self(<$fixed>::saturating_from_num(v))
                }
            }

            /// As a float (exact).
            pub fn to_f64(self) -> f64 {
                self.0.to_num()
            }

            /// The absolute value, saturating (`|MIN|` is `MAX`): a negative `x` becomes
            /// `0 − x` saturated (a conditional `qsub` on the M4).
            pub const fn abs(self) -> Self {
                let x = self.0.to_bits();
                Self::from_bits(if x < 0 { 0i32.saturating_sub(x) } else { x })
            }

            /// `self − rhs`, or `None` if it does not fit.
            pub const fn checked_sub(self, rhs: Self) -> Option<Self> {
                match self.0.checked_sub(rhs.0) {
                    Some(v) => Some(Self(v)),
                    None => None,
                }
            }

            /// `self · n`, or `None` if it does not fit.
            pub const fn checked_mul_int(self, n: i32) -> Option<Self> {
                match self.0.checked_mul_int(n) {
                    Some(v) => Some(Self(v)),
                    None => None,
                }
            }
        }

        impl core::fmt::Display for $name {
            /// The value in decimal and the unit, e.g. `0.05 m`.
            fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
                core::fmt::Display::fmt(&self.0, f)?;
                f.write_str($unit)
            }
        }

        impl core::ops::Add for $name {
            type Output = Self;
            fn add(self, rhs: Self) -> Self {
                Self(self.0.saturating_add(rhs.0))
            }
        }

        impl core::ops::Sub for $name {
            type Output = Self;
            fn sub(self, rhs: Self) -> Self {
                Self(self.0.saturating_sub(rhs.0))
            }
        }

        impl core::ops::Neg for $name {
            type Output = Self;
            fn neg(self) -> Self {
                Self(self.0.saturating_neg())
            }
        }

        impl core::ops::Mul<i32> for $name {
            type Output = Self;
            fn mul(self, n: i32) -> Self {
                Self(self.0.saturating_mul_int(n))
            }
        }

        impl core::ops::Div<i32> for $name {
            type Output = Self;
            fn div(self, n: i32) -> Self {
                let bits = self.0.to_bits();
                Self::from_bits(match bits.checked_div(n) {
                    Some(q) => q,
                    // n = 0 (or MIN ÷ −1): the largest value of the quotient's sign.
                    None if n == 0 && bits < 0 => i32::MIN,
                    None if n == 0 && bits == 0 => 0,
                    None => i32::MAX,
                })
            }
        }
    };
}

quantity! {
    /// A length or position in metres (`I8F24`: ±128 m, 2⁻²⁴ m ≈ 0.0596 µm).
    Metres(I8F24), " m"
}
quantity! {
    /// A linear speed in metres per second (`I8F24`: ±128 m/s, 2⁻²⁴ m/s).
    MetresPerSecond(I8F24), " m/s"
}
quantity! {
    /// A linear acceleration in metres per second squared (`I8F24`: ±128 m/s², 2⁻²⁴ m/s²).
    MetresPerSecondSquared(I8F24), " m/s²"
}
quantity! {
    /// A small angle (tilt, twist) in radians (`I8F24`: ±128 rad, 2⁻²⁴ rad ≈ 0.0596 µrad).
    Radians(I8F24), " rad"
}
quantity! {
    /// A loop gain or rate in 1/s (`I8F24`: ±128 1/s, 2⁻²⁴ 1/s).
    PerSecond(I8F24), " 1/s"
}
quantity! {
    /// A reciprocal length in 1/m (`I8F24`: ±128 1/m, 2⁻²⁴ 1/m): a lever arm's inverse.
    PerMetre(I8F24), " 1/m"
}
quantity! {
    /// A dimensionless factor (`I8F24`: ±128, 2⁻²⁴).
    Ratio(I8F24), ""
}
quantity! {
    /// An angle in degrees (`I16F16`: ±32768 deg, 2⁻¹⁶ deg ≈ 15.3 µdeg).
    Degrees(I16F16), " deg"
}
quantity! {
    /// An angular rate in degrees per second (`I16F16`: ±32768 deg/s, 2⁻¹⁶ deg/s).
    DegreesPerSecond(I16F16), " deg/s"
}
quantity! {
    /// An angular acceleration in degrees per second squared (`I16F16`: ±32768 deg/s², 2⁻¹⁶).
    DegreesPerSecondSquared(I16F16), " deg/s²"
}
quantity! {
    /// The square of an angular rate, deg²/s² (`I16F16`: ±32768, 2⁻¹⁶): the braking curve
    /// `v² = 2·a·d` of the rotation profile.
    DegreesSquaredPerSecondSquared(I16F16), " deg²/s²"
}
quantity! {
    /// The reciprocal of an angular rate, s/deg (`I16F16`: ±32768 s/deg, 2⁻¹⁶ s/deg).
    SecondsPerDegree(I16F16), " s/deg"
}

impl Ratio {
    /// One.
    pub const ONE: Self = Self(I8F24::ONE);
}

impl Degrees {
    /// A full turn, 360°.
    pub const FULL_TURN: Self = Self::lit("360");
    /// Half a turn, 180°.
    pub const HALF_TURN: Self = Self::lit("180");
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn test_saturate_i32_is_try_from_or_the_bound_of_the_sign() {
        let edges = [
            i64::MIN,
            i64::MIN + 1,
            -(1 << 32),
            i64::from(i32::MIN) - 1,
            i64::from(i32::MIN),
            -1,
            0,
            1,
            i64::from(i32::MAX),
            i64::from(i32::MAX) + 1,
            (1 << 32) - 1,
            1 << 32,
            i64::MAX,
        ];
        for v in edges {
            let want = i32::try_from(v).unwrap_or(if v < 0 { i32::MIN } else { i32::MAX });
            assert_eq!(saturate_i32(v), want, "{v}");
        }
    }

    #[test]
    fn test_same_unit_arithmetic_saturates() {
        assert_eq!(Metres::MAX + Metres::DELTA, Metres::MAX);
        assert_eq!(Metres::MIN - Metres::DELTA, Metres::MIN);
        assert_eq!(-Metres::MIN, Metres::MAX);
        assert_eq!(Metres::MIN.abs(), Metres::MAX);
        assert_eq!(Degrees::MAX * 2, Degrees::MAX);
        assert_eq!(Degrees::MIN * 2, Degrees::MIN);
        assert_eq!(
            Metres::lit("0.5") - Metres::lit("0.75"),
            Metres::lit("-0.25")
        );
        assert_eq!(Metres::MAX.checked_sub(-Metres::DELTA), None);
        assert_eq!(DegreesPerSecond::MAX.checked_mul_int(2), None);
    }

    #[test]
    fn test_integer_division_truncates_toward_zero_and_never_panics() {
        let v = MetresPerSecond::from_bits(-7);
        assert_eq!(v / 2, MetresPerSecond::from_bits(-3));
        assert_eq!(
            MetresPerSecond::from_bits(7) / 2,
            MetresPerSecond::from_bits(3)
        );
        assert_eq!(v / 0, MetresPerSecond::MIN);
        assert_eq!(MetresPerSecond::from_bits(7) / 0, MetresPerSecond::MAX);
        assert_eq!(MetresPerSecond::ZERO / 0, MetresPerSecond::ZERO);
        assert_eq!(MetresPerSecond::MIN / -1, MetresPerSecond::MAX);
    }

    #[test]
    fn test_float_conversions_round_and_saturate() {
        assert_eq!(Metres::from_f64(0.5), Metres::lit("0.5"));
        assert_eq!(Metres::from_f64(1e9), Metres::MAX);
        assert_eq!(Metres::from_f64(-1e9), Metres::MIN);
        assert_eq!(Metres::from_f64(f64::NAN), Metres::ZERO);
        assert_eq!(Degrees::lit("-120").to_f64(), -120.0);
        assert_eq!(Degrees::FULL_TURN.to_bits(), 360 << 16);
        extern crate std;
        assert_eq!(std::format!("{}", Metres::lit("0.5")), "0.5 m");
        assert_eq!(std::format!("{}", DegreesPerSecond::lit("-4")), "-4 deg/s");
    }
}
