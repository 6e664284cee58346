//! ADC words to positions: the transducer scalings of [`crate::image`] in fixed point.
//!
//! A jack channel has an LSB of 0.1 µm: `Metres` bits = `raw · 2²⁴ / 10⁷ = raw · 1.6777216`,
//! evaluated as `(raw · 1 801 439 851 + 2²⁹) >> 30` (the factor is `1.6777216 · 2³⁰` rounded;
//! relative error 3·10⁻¹⁰, so the result is the correctly rounded value for every 24-bit word).
//! The rotation channel has an LSB of 0.0001 deg: `Degrees` bits = `raw · 2¹⁶ / 10⁴ =
//! raw · 6.5536`, as `(raw · 1 759 218 604 + 2²⁷) >> 28`. One widening multiply and a shift each:
//! no division in the scan.

use crate::image::ADC_FAULT_CODE;
use crate::units::{Degrees, Metres};

const JACK_Q30: i64 = 1_801_439_851;
const ROTATION_Q28: i64 = 1_759_218_604;

/// A jack transducer word [0.1 µm] as metres; `None` for the fault code.
pub fn jack_position_m(raw: i32) -> Option<Metres> {
    if raw == ADC_FAULT_CODE {
        return None;
    }
    let bits = (i64::from(raw) * JACK_Q30 + (1 << 29)) >> 30;
    i32::try_from(bits).ok().map(Metres::from_bits)
}

/// The rotation encoder word [0.0001 deg] as degrees; `None` for the fault code.
pub fn rotation_angle_deg(raw: i32) -> Option<Degrees> {
    if raw == ADC_FAULT_CODE {
        return None;
    }
    let bits = (i64::from(raw) * ROTATION_Q28 + (1 << 27)) >> 28;
    i32::try_from(bits).ok().map(Degrees::from_bits)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn test_adc_scaling_matches_documented_lsb() {
        for raw in [-8_388_607, -1_143_000, -1, 0, 1, 254, 1_066_800, 8_388_607] {
            let m: f64 = jack_position_m(raw).unwrap().to_num();
            assert!(
                (m - f64::from(raw) * 1e-7).abs() <= 0.5 / 16_777_216.0,
                "{raw}"
            );
            let d: f64 = rotation_angle_deg(raw).unwrap().to_num();
            assert!((d - f64::from(raw) * 1e-4).abs() <= 0.5 / 65_536.0, "{raw}");
        }
        assert_eq!(jack_position_m(ADC_FAULT_CODE), None);
        assert_eq!(rotation_angle_deg(ADC_FAULT_CODE), None);
    }
}
