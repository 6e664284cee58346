//! The RF consequence of a misplaced subreflector: gain loss from axial and lateral defocus.
//!
//! The 70-m's dual-shaped reflectors are replaced by their classical-Cassegrain equivalent
//! (`assembly.toml` `[optics]`, illustrative): a paraboloid of diameter D and focal length F, a
//! hyperboloidal subreflector of magnification M (P. W. Hannan, "Microwave antennas derived
//! from the Cassegrain telescope", IRE Trans. Antennas Propag. AP-9, 1961: a ray leaving the
//! main reflector at ψ from the axis towards the prime focus leaves the subreflector at θ with
//! `tan(θ/2) = tan(ψ/2)/M`), and a uniformly illuminated aperture (what shaping aims for).
//!
//! # Path error
//! A mirror moved by d changes the optical path of a ray reflected at it by `d·(k̂_in − k̂_out)`
//! (k̂ the unit propagation directions). For the subreflector, with the ray from aperture radius
//! ρ at azimuth φ, this gives
//! ```text
//! W(ρ, φ) = Δz·(cos ψ + cos θ) + Δ⊥·(sin θ − sin ψ)·cos(φ − φ⊥)
//! ```
//! for an axial move Δz and a lateral move Δ⊥ (in the direction φ⊥), with ψ(ρ) from
//! `ρ = 2F·tan(ψ/2)` and θ(ψ) as above.
//!
//! # Gain
//! The on-axis gain relative to the focused antenna is `|⟨e^{jkW}⟩|²` over the aperture
//! (k = 2π/λ); for the small errors here it is `exp(−k²·Var W)`, the form of J. Ruze, "Antenna
//! tolerance theory — a review", Proc. IEEE 54(4), 1966 (the Maréchal approximation; the test
//! checks it against the exact average). Over a uniform aperture the φ-average separates the
//! terms: `Var W = C_z·Δz² + C_⊥·Δ⊥²`, `C_z = Var(cos ψ + cos θ)`,
//! `C_⊥ = ⟨(sin θ − sin ψ)²⟩/2`. The lateral term keeps the tilt of the wavefront, i.e. the
//! beam squint: the loss is that of an antenna pointing by its blind pointing model, which does
//! not know where the subreflector is.

use serde::{Deserialize, Serialize};

/// Speed of light [m/s].
pub const C_M_PER_S: f64 = 299_792_458.0;
/// X-band downlink of the DSN \[Hz\].
pub const X_BAND_HZ: f64 = 8.4e9;
/// Ka-band downlink of the DSN \[Hz\].
pub const KA_BAND_HZ: f64 = 32.0e9;

/// `[optics]`: the classical-Cassegrain equivalent of the antenna (illustrative).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OpticsParams {
    /// Main reflector diameter D \[m\].
    pub main_diameter_m: f64,
    /// Main reflector focal length F \[m\].
    pub focal_length_m: f64,
    /// Subreflector magnification M.
    pub magnification: f64,
}

impl OpticsParams {
    /// Checks the numbers; the error names the key.
    pub fn validate(&self) -> Result<(), (String, String)> {
        for (k, v) in [
            ("main_diameter_m", self.main_diameter_m),
            ("focal_length_m", self.focal_length_m),
            ("magnification", self.magnification),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err((format!("optics.{k}"), format!("{v} must be > 0")));
            }
        }
        if self.magnification <= 1.0 {
            return Err(("optics.magnification".into(), "must be above 1".into()));
        }
        Ok(())
    }

    /// Edge angle of the main reflector ψ_e \[rad\].
    pub fn edge_angle_rad(&self) -> f64 {
        2.0 * (self.main_diameter_m / (4.0 * self.focal_length_m)).atan()
    }

    /// Edge angle at the feed θ_e \[rad\].
    pub fn feed_edge_angle_rad(&self) -> f64 {
        2.0 * ((0.5 * self.edge_angle_rad()).tan() / self.magnification).atan()
    }

    /// (ψ, θ) at the fractional aperture radius `t` = ρ/ρ_edge.
    fn angles(&self, t: f64) -> (f64, f64) {
        let half_psi = (t * self.main_diameter_m / (4.0 * self.focal_length_m)).atan();
        let half_theta = (half_psi.tan() / self.magnification).atan();
        (2.0 * half_psi, 2.0 * half_theta)
    }
}

/// The defocus gain model: the two variance coefficients of the path error.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DefocusGain {
    /// Var W per Δz² (axial).
    pub axial: f64,
    /// Var W per Δ⊥² (lateral).
    pub lateral: f64,
}

/// Quadrature points over the aperture (midpoint rule in ρ², i.e. equal areas).
const RINGS: usize = 2000;

impl DefocusGain {
    /// The coefficients of the antenna `p`, by quadrature over the uniform aperture.
    pub fn new(p: &OpticsParams) -> Self {
        let (mut sa, mut saa, mut sbb) = (0.0, 0.0, 0.0);
        for i in 0..RINGS {
            // equal-area rings: u = t² uniform on [0, 1]
            let u = (i as f64 + 0.5) / RINGS as f64;
            let (psi, theta) = p.angles(u.sqrt());
            let a = psi.cos() + theta.cos();
            let b = theta.sin() - psi.sin();
            sa += a;
            saa += a * a;
            sbb += b * b;
        }
        let n = RINGS as f64;
        let mean_a = sa / n;
        Self {
            axial: saa / n - mean_a * mean_a,
            lateral: 0.5 * sbb / n,
        }
    }

    /// Variance of the path error \[m²\] for an axial error `axial_m` and a lateral error of
    /// magnitude `lateral_m`.
    pub fn path_variance_m2(&self, axial_m: f64, lateral_m: f64) -> f64 {
        self.axial * axial_m * axial_m + self.lateral * lateral_m * lateral_m
    }

    /// Gain loss [dB, ≥ 0] at `frequency_hz`: `10·log10(e)·k²·Var W`.
    pub fn loss_db(&self, frequency_hz: f64, axial_m: f64, lateral_m: f64) -> f64 {
        let k = 2.0 * std::f64::consts::PI * frequency_hz / C_M_PER_S;
        10.0 * std::f64::consts::LOG10_E * k * k * self.path_variance_m2(axial_m, lateral_m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn optics() -> OpticsParams {
        crate::assembly::AssemblyParams::builtin().optics
    }

    /// `|⟨e^{jkW}⟩|²` over the uniform aperture by brute force (rings × azimuths).
    fn exact_gain(p: &OpticsParams, k: f64, dz: f64, dlat: f64) -> f64 {
        let (rings, spokes) = (600, 256);
        let (mut re, mut im) = (0.0, 0.0);
        for i in 0..rings {
            let u = (i as f64 + 0.5) / rings as f64;
            let (psi, theta) = p.angles(u.sqrt());
            for j in 0..spokes {
                let phi = 2.0 * std::f64::consts::PI * (j as f64 + 0.5) / spokes as f64;
                let w =
                    dz * (psi.cos() + theta.cos()) + dlat * (theta.sin() - psi.sin()) * phi.cos();
                re += (k * w).cos();
                im += (k * w).sin();
            }
        }
        let n = (rings * spokes) as f64;
        (re / n).powi(2) + (im / n).powi(2)
    }

    #[test]
    fn ruze_form_matches_the_exact_aperture_average() {
        let p = optics();
        assert!(p.validate().is_ok());
        let g = DefocusGain::new(&p);
        let k = 2.0 * std::f64::consts::PI * KA_BAND_HZ / C_M_PER_S;
        for (dz, dl) in [(0.5e-3, 0.0), (0.0, 1.0e-3), (0.3e-3, 0.6e-3)] {
            let exact_db = -10.0 * exact_gain(&p, k, dz, dl).log10();
            let model_db = g.loss_db(KA_BAND_HZ, dz, dl);
            assert!(
                (model_db - exact_db).abs() < 0.02 * exact_db,
                "{dz} {dl}: {model_db} dB vs exact {exact_db} dB"
            );
        }
    }

    #[test]
    fn loss_grows_with_the_square_of_error_and_frequency() {
        let g = DefocusGain::new(&optics());
        let one = g.loss_db(X_BAND_HZ, 1e-3, 0.0);
        assert!((g.loss_db(X_BAND_HZ, 2e-3, 0.0) / one - 4.0).abs() < 1e-9);
        let ka = g.loss_db(KA_BAND_HZ, 1e-3, 0.0);
        assert!((ka / one - (32.0f64 / 8.4).powi(2)).abs() < 1e-9);
        assert_eq!(g.loss_db(KA_BAND_HZ, 0.0, 0.0), 0.0);
        // the axial coefficient is the spread of cos ψ + cos θ: at most (2 − (cos ψe + cos θe))²/4
        let p = optics();
        let edge = p.edge_angle_rad().cos() + p.feed_edge_angle_rad().cos();
        assert!(g.axial > 0.0 && g.axial < (2.0 - edge).powi(2) / 4.0);
    }
}
