//! The campaign layer: measurements and robustness runs over the HIL, the tools a servo
//! engineer reaches for first once the loop closes.
//!
//! - [`analyser`] and [`sweep`]: a virtual frequency analyser (stepped sine by correlation,
//!   periodic chirp by FFT, with coherence) on a DAC → amplifier line or the SRC's position
//!   command, as the article measured Fig. 8;
//! - [`montecarlo`]: the default track pass many times over the realistic plant's seeded
//!   tolerances, in parallel (rayon), with percentiles, a verdict, and shards that merge;
//! - [`sensitivity`]: one-at-a-time variations of every physical parameter, what each changes
//!   in the linear analysis and in the default pass's focus error, ranked;
//!
//! Each returns [`crate::scenario::Outcome`]s, so the front end writes, plots and prints them
//! as it does every scenario.

pub mod analyser;
pub mod montecarlo;
pub mod sensitivity;
pub mod soak;
pub mod sweep;

/// `x` as a short decimal for names and labels: `45`, `0.5`, `28.3` (three significant
/// digits at most, trailing zeros dropped).
pub fn short_number(x: f64) -> String {
    if !x.is_finite() {
        return format!("{x}");
    }
    crate::report::three_significant(x)
}
