//! Position transducers: the linear transducers of the jacks and the rotation encoder.
//!
//! A transducer reports the true position plus optional white Gaussian noise, rounded to its
//! resolution (the MK292 data converter's step; illustrative, `assembly.toml` `[transducers]`).
//! The further quantization to the ADC word (`firmware::image`) is the cabinet's job.
//! Faults change what it reports: stuck (the reading frozen at the fault's onset), out of range
//! (a fixed value far outside the travel), dead (no reading at all).
//!
//! Noise comes from a seeded PCG generator (`rand_pcg`, portable and reproducible across
//! platforms and versions, unlike `rand`'s `SmallRng`) through `rand_distr`'s standard normal:
//! the same seed gives the same run, bit for bit.

use rand::Rng;
use rand_distr::StandardNormal;
use rand_pcg::Pcg64Mcg;
use serde::{Deserialize, Serialize};

/// Noise, resolution and fault value of one kind of transducer, in its unit (m or deg).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TransducerSpec {
    /// Reporting step (> 0); readings are rounded to a multiple of it.
    pub resolution: f64,
    /// Standard deviation of the additive white noise (0 = none).
    pub noise_sigma: f64,
    /// What an out-of-range transducer reports (far outside the travel).
    pub out_of_range_value: f64,
}

impl TransducerSpec {
    /// Checks that the numbers are finite, the resolution positive and the noise non-negative;
    /// `key` names the section in the error.
    pub fn validate(&self, key: &str) -> Result<(), String> {
        if !(self.resolution.is_finite() && self.resolution > 0.0) {
            return Err(format!("{key}.resolution: must be finite and > 0"));
        }
        if !(self.noise_sigma.is_finite() && self.noise_sigma >= 0.0) {
            return Err(format!("{key}.noise_sigma: must be finite and >= 0"));
        }
        if !self.out_of_range_value.is_finite() {
            return Err(format!("{key}.out_of_range_value: must be finite"));
        }
        Ok(())
    }
}

/// What a transducer's fault flags are at one sample.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct TransducerFaults {
    /// Frozen at the onset value.
    pub stuck: bool,
    /// Out-of-range value.
    pub out_of_range: bool,
    /// No reading.
    pub dead: bool,
}

/// One transducer channel with its run state (the frozen value while stuck).
#[derive(Clone, Debug, PartialEq)]
pub struct Transducer {
    spec: TransducerSpec,
    frozen: Option<f64>,
}

impl Transducer {
    /// A healthy transducer.
    pub fn new(spec: TransducerSpec) -> Self {
        Self { spec, frozen: None }
    }

    /// Its specification.
    pub fn spec(&self) -> &TransducerSpec {
        &self.spec
    }

    /// The reading for `true_value` under `faults` (`None` = no valid reading). Draws one
    /// normal deviate from `rng` when noise is on (also while faulted, so a fault does not
    /// shift the noise sequence of the other channels).
    pub fn sample(
        &mut self,
        true_value: f64,
        faults: TransducerFaults,
        rng: &mut Pcg64Mcg,
    ) -> Option<f64> {
        let noise = if self.spec.noise_sigma > 0.0 {
            let n: f64 = rng.sample(StandardNormal);
            n * self.spec.noise_sigma
        } else {
            0.0
        };
        let healthy = ((true_value + noise) / self.spec.resolution).round() * self.spec.resolution;
        if !faults.stuck {
            self.frozen = None;
        }
        if faults.dead {
            return None;
        }
        if faults.out_of_range {
            return Some(self.spec.out_of_range_value);
        }
        if faults.stuck {
            return Some(*self.frozen.get_or_insert(healthy));
        }
        Some(healthy)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn spec(noise: f64) -> TransducerSpec {
        TransducerSpec {
            resolution: 1e-6,
            noise_sigma: noise,
            out_of_range_value: 0.6,
        }
    }

    #[test]
    fn quantizes_to_resolution() {
        let mut t = Transducer::new(spec(0.0));
        let mut rng = Pcg64Mcg::seed_from_u64(1);
        let r = t.sample(0.012_345_678, TransducerFaults::default(), &mut rng);
        assert_eq!(r, Some((12_345.678_f64).round() * 1e-6));
    }

    #[test]
    fn noise_has_its_sigma_and_is_reproducible() {
        let mut rng = Pcg64Mcg::seed_from_u64(7);
        let mut t = Transducer::new(spec(5e-6));
        let n = 20_000;
        let xs: Vec<f64> = (0..n)
            .filter_map(|_| t.sample(0.0, TransducerFaults::default(), &mut rng))
            .collect();
        let mean = xs.iter().sum::<f64>() / n as f64;
        let sd = (xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64).sqrt();
        assert!(mean.abs() < 1e-7, "mean {mean}");
        // quantization adds resolution²/12 to the variance
        let expect = (25e-12 + 1e-12 / 12.0_f64).sqrt();
        assert!((sd - expect).abs() < 0.03 * expect, "sd {sd} vs {expect}");
        let mut rng2 = Pcg64Mcg::seed_from_u64(7);
        let mut t2 = Transducer::new(spec(5e-6));
        let first = t2.sample(0.0, TransducerFaults::default(), &mut rng2);
        assert_eq!(first, xs.first().copied());
    }

    #[test]
    fn faults_change_the_reading() {
        let mut rng = Pcg64Mcg::seed_from_u64(3);
        let mut t = Transducer::new(spec(0.0));
        let stuck = TransducerFaults {
            stuck: true,
            ..Default::default()
        };
        assert_eq!(t.sample(0.010, stuck, &mut rng), Some(0.010));
        assert_eq!(t.sample(0.020, stuck, &mut rng), Some(0.010));
        assert_eq!(
            t.sample(0.020, TransducerFaults::default(), &mut rng),
            Some(0.020)
        );
        let oor = TransducerFaults {
            out_of_range: true,
            ..Default::default()
        };
        assert_eq!(t.sample(0.020, oor, &mut rng), Some(0.6));
        let dead = TransducerFaults {
            dead: true,
            ..Default::default()
        };
        assert_eq!(t.sample(0.020, dead, &mut rng), None);
    }
}
