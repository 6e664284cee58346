//! Position transducers: the linear transducers of the jacks and the rotation encoder.
//!
//! A transducer reports `offset + (1 + scale)·position + drift` plus optional white Gaussian
//! noise, rounded to its resolution (the MK292 data converter's step; illustrative,
//! `assembly.toml` `[transducers]`, and `[realistic.sensors]` for the realistic plant, whose
//! jacks also draw their own scale and offset, [`super::spread`]). The drift is an optional
//! random walk, `σ_d·√t` after a time t.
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

/// `[realistic.sensors.*]`: one kind of transducer in the realistic plant (replaces the
/// resolution and noise of `[transducers]`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorParams {
    /// Reporting step (> 0).
    pub resolution: f64,
    /// Standard deviation of the white noise.
    pub noise_sigma: f64,
    /// Random-walk drift per √s (0 = none).
    pub drift_sigma_per_sqrt_s: f64,
}

impl SensorParams {
    /// The transducer spec with this resolution and noise, keeping `base`'s fault value.
    pub fn spec(&self, base: &TransducerSpec) -> TransducerSpec {
        TransducerSpec {
            resolution: self.resolution,
            noise_sigma: self.noise_sigma,
            out_of_range_value: base.out_of_range_value,
        }
    }

    /// Checks the numbers; `key` names the section in the error.
    pub fn validate(&self, key: &str) -> Result<(), (String, String)> {
        let spec = TransducerSpec {
            resolution: self.resolution,
            noise_sigma: self.noise_sigma,
            out_of_range_value: 0.0,
        };
        spec.validate(key).map_err(|r| (key.to_string(), r))?;
        if !(self.drift_sigma_per_sqrt_s.is_finite() && self.drift_sigma_per_sqrt_s >= 0.0) {
            return Err((
                format!("{key}.drift_sigma_per_sqrt_s"),
                "must be finite and >= 0".into(),
            ));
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
    scale: f64,
    offset: f64,
    drift: f64,
    drift_sigma_per_sqrt_s: f64,
}

impl Transducer {
    /// A healthy, perfectly calibrated transducer without drift.
    pub fn new(spec: TransducerSpec) -> Self {
        Self {
            spec,
            frozen: None,
            scale: 0.0,
            offset: 0.0,
            drift: 0.0,
            drift_sigma_per_sqrt_s: 0.0,
        }
    }

    /// This transducer with a gradient error `scale` and a zero error `offset` (reading =
    /// offset + (1 + scale)·position) and a random-walk drift of `drift_sigma_per_sqrt_s`.
    pub fn calibrated(mut self, scale: f64, offset: f64, drift_sigma_per_sqrt_s: f64) -> Self {
        self.scale = scale;
        self.offset = offset;
        self.drift_sigma_per_sqrt_s = drift_sigma_per_sqrt_s;
        self
    }

    /// The position whose noise-free reading is `reading` (the inverse of the calibration).
    pub fn position_for(&self, reading: f64) -> f64 {
        (reading - self.offset - self.drift) / (1.0 + self.scale)
    }

    /// The reading of `true_value` without noise and quantisation: `offset + (1 + scale)·x +
    /// drift`.
    pub fn noise_free(&self, true_value: f64) -> f64 {
        self.offset + (1.0 + self.scale) * true_value + self.drift
    }

    /// Advances the drift by `dt_s` (draws one deviate from `rng` when drift is on).
    pub fn advance_drift(&mut self, dt_s: f64, rng: &mut Pcg64Mcg) {
        if self.drift_sigma_per_sqrt_s > 0.0 {
            let n: f64 = rng.sample(StandardNormal);
            self.drift += self.drift_sigma_per_sqrt_s * dt_s.sqrt() * n;
        }
    }

    /// The drift now.
    pub fn drift(&self) -> f64 {
        self.drift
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
        let measured = self.noise_free(true_value);
        let healthy = ((measured + noise) / self.spec.resolution).round() * self.spec.resolution;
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
    fn calibration_errors_and_drift_shift_the_reading() {
        let mut rng = Pcg64Mcg::seed_from_u64(3);
        let mut t = Transducer::new(spec(0.0)).calibrated(1e-3, 20e-6, 0.0);
        let r = t.sample(0.030, TransducerFaults::default(), &mut rng);
        assert_eq!(r, Some(((20e-6 + 1.001 * 0.030) / 1e-6_f64).round() * 1e-6));
        assert!((t.position_for(20e-6 + 1.001 * 0.030) - 0.030).abs() < 1e-15);
        // drift: a random walk, σ_d·√t after t
        let mut spread = Vec::new();
        for seed in 0..400 {
            let mut rng = Pcg64Mcg::seed_from_u64(seed);
            let mut d = Transducer::new(spec(0.0)).calibrated(0.0, 0.0, 1e-8);
            for _ in 0..100 {
                d.advance_drift(1.0, &mut rng);
            }
            spread.push(d.drift());
        }
        let sd = (spread.iter().map(|x| x * x).sum::<f64>() / 400.0).sqrt();
        assert!((sd - 1e-7).abs() < 0.15e-7, "{sd}");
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
