//! Wind on the subreflector (realistic profile): a mean wind plus seeded gusts.
//!
//! The gust u along the mean wind is a first-order Gauss-Markov process, the Dryden form of the
//! longitudinal turbulence spectrum, `S_u(f) = 4 σ_u² (L/V) / (1 + (2π f L/V)²)` (one-sided),
//! with `σ_u = I·V` (turbulence intensity I) and integral length scale L. It is stepped exactly
//! at any step h: `u ← a·u + σ_u·√(1 − a²)·n` with `a = exp(−h·V/L)` and n a standard normal
//! deviate from the seeded wind stream, so the variance is σ_u² at every step size.
//!
//! The force is drag along the wind, `F = ½ ρ C_d A (V + u)|V + u|`, on the subreflector's disc
//! area A = π D²/4 (Table 1: D = 8 m), at the centre of pressure ([`super::geometry`]). The wind
//! blows horizontally at `direction_deg` from the antenna's pointing azimuth towards +x; in the
//! positioner's frame at elevation el that is `(sin β, −cos β·sin el, cos β·cos el)`.

use rand::Rng;
use rand_distr::StandardNormal;
use rand_pcg::Pcg64Mcg;
use serde::{Deserialize, Serialize};

/// `[realistic.wind]`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WindParams {
    /// Mean wind speed at the subreflector [m/s] (0 = calm).
    pub mean_speed_m_per_s: f64,
    /// Horizontal direction the wind blows towards, from the antenna's azimuth towards +x \[deg\].
    pub direction_deg: f64,
    /// Turbulence intensity σ_u / V.
    pub turbulence_intensity: f64,
    /// Integral length scale of the longitudinal gusts L \[m\].
    pub length_scale_m: f64,
    /// Air density ρ [kg/m³].
    pub air_density_kg_per_m3: f64,
    /// Drag coefficient of the subreflector C_d.
    pub drag_coefficient: f64,
}

impl WindParams {
    /// Checks every number; the error names the key.
    pub fn validate(&self) -> Result<(), (String, String)> {
        let key = |k: &str| format!("realistic.wind.{k}");
        for (k, v, positive) in [
            ("mean_speed_m_per_s", self.mean_speed_m_per_s, false),
            ("turbulence_intensity", self.turbulence_intensity, false),
            ("length_scale_m", self.length_scale_m, true),
            ("air_density_kg_per_m3", self.air_density_kg_per_m3, true),
            ("drag_coefficient", self.drag_coefficient, false),
        ] {
            let ok = v.is_finite() && if positive { v > 0.0 } else { v >= 0.0 };
            if !ok {
                return Err((key(k), format!("{v} out of range")));
            }
        }
        if !self.direction_deg.is_finite() {
            return Err((key("direction_deg"), "not finite".into()));
        }
        if self.mean_speed_m_per_s > 60.0 {
            return Err((key("mean_speed_m_per_s"), "above 60 m/s".into()));
        }
        Ok(())
    }
}

/// The wind's state: the gust.
#[derive(Clone, Debug)]
pub struct Wind {
    params: WindParams,
    area_m2: f64,
    gust_m_per_s: f64,
    rng: Pcg64Mcg,
}

impl Wind {
    /// Wind on a subreflector of diameter `diameter_m`, gusts from `rng`; the gust starts from
    /// a draw of its stationary distribution.
    pub fn new(params: WindParams, diameter_m: f64, mut rng: Pcg64Mcg) -> Self {
        let n: f64 = rng.sample(StandardNormal);
        let sigma = params.turbulence_intensity * params.mean_speed_m_per_s;
        Self {
            params,
            area_m2: std::f64::consts::PI * diameter_m * diameter_m / 4.0,
            gust_m_per_s: sigma * n,
            rng,
        }
    }

    /// Advances the gust by `dt_s`.
    pub fn step(&mut self, dt_s: f64) {
        let v = self.params.mean_speed_m_per_s;
        if v <= 0.0 {
            return;
        }
        let sigma = self.params.turbulence_intensity * v;
        let a = (-dt_s * v / self.params.length_scale_m).exp();
        let n: f64 = self.rng.sample(StandardNormal);
        self.gust_m_per_s = a * self.gust_m_per_s + sigma * (1.0 - a * a).sqrt() * n;
    }

    /// The gust now [m/s].
    pub fn gust_m_per_s(&self) -> f64 {
        self.gust_m_per_s
    }

    /// Wind speed now, mean plus gust [m/s].
    pub fn speed_m_per_s(&self) -> f64 {
        self.params.mean_speed_m_per_s + self.gust_m_per_s
    }

    /// Drag on the subreflector now, along the wind \[N\].
    pub fn drag_n(&self) -> f64 {
        let p = &self.params;
        let s = self.speed_m_per_s();
        0.5 * p.air_density_kg_per_m3 * p.drag_coefficient * self.area_m2 * s * s.abs()
    }

    /// The drag as a force vector in the positioner's frame at `elevation_deg` \[N\] (x, y, z).
    pub fn force_n(&self, elevation_deg: f64) -> [f64; 3] {
        let d = self.drag_n();
        let (sb, cb) = self.params.direction_deg.to_radians().sin_cos();
        let (se, ce) = elevation_deg.to_radians().sin_cos();
        [d * sb, -d * cb * se, d * cb * ce]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn params() -> WindParams {
        WindParams {
            mean_speed_m_per_s: 8.0,
            direction_deg: 45.0,
            turbulence_intensity: 0.15,
            length_scale_m: 100.0,
            air_density_kg_per_m3: 1.11,
            drag_coefficient: 1.17,
        }
    }

    #[test]
    fn gusts_have_their_sigma_and_time_scale() {
        let p = params();
        let mut w = Wind::new(p, 8.0, Pcg64Mcg::seed_from_u64(5));
        let dt = 0.02;
        let n = 500_000; // 10,000 s: 800 correlation times
        let mut xs = Vec::with_capacity(n);
        for _ in 0..n {
            w.step(dt);
            xs.push(w.gust_m_per_s());
        }
        let mean = xs.iter().sum::<f64>() / n as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
        let sigma = 0.15 * 8.0;
        assert!(
            (var.sqrt() - sigma).abs() < 0.05 * sigma,
            "{} vs {sigma}",
            var.sqrt()
        );
        // correlation over one time constant L/V = 12.5 s is e^-1
        let lag = (12.5 / dt) as usize;
        let c = xs
            .iter()
            .zip(&xs[lag..])
            .map(|(a, b)| (a - mean) * (b - mean))
            .sum::<f64>()
            / (xs.len() - lag) as f64
            / var;
        assert!((c - (-1.0f64).exp()).abs() < 0.06, "{c}");
    }

    #[test]
    fn drag_is_the_disc_formula_and_points_along_the_wind() {
        let mut p = params();
        p.turbulence_intensity = 0.0;
        let w = Wind::new(p, 8.0, Pcg64Mcg::seed_from_u64(1));
        let area = std::f64::consts::PI * 16.0;
        let expect = 0.5 * 1.11 * 1.17 * area * 64.0;
        assert!((w.drag_n() - expect).abs() < 1e-9, "{}", w.drag_n());
        let f = w.force_n(90.0);
        // at zenith the horizontal wind has no z component; 45° splits it between x and -y
        assert!(
            f[2].abs() < 1e-9 && (f[0] + f[1]).abs() < 1e-9 && f[0] > 0.0,
            "{f:?}"
        );
        let norm = (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt();
        assert!((norm - expect).abs() < 1e-9);
    }
}
