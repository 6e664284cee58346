//! The rate loop of Fig. 5: servo amplifier, motor and drive train, resolver feedback.
//!
//! The amplifier is a DC gain Ka = 0.45 V/V (Table 4; Sec. IV.A: "modeled as a DC gain") from
//! its input, command minus resolver feedback \[V\], to the armature voltage:
//! `Va = Ka·(u − Kr·ωm)` with Kr = 8 V per 3600 r/min = 0.02122 V s/rad. The command `u` is,
//! as in Fig. 5 and 6, a motor-rate command in rad/s fed in "as volts" (Fig. 6 feeds
//! Kp·e·Ng·Nj straight in). Options, both off in the article's analysis:
//! - [`AmplifierModel::FirstOrderLag`]: the 30 Hz bandwidth of Table 4 as a first-order lag on Va
//!   (one extra state, appended last);
//! - `zero_inductance`: La → 0 (the article's sensitivity variant), the current then follows
//!   Ia = (Va − Kb·ωm)/Ra algebraically and the Ia state is removed.
//!
//! A consequence of the article's numbers worth knowing: the resolver term Ka·Kr = 0.0095 V s/rad
//! is 2 % of the back-EMF constant Kb = 0.49, so the loop's DC gain is set by back-EMF,
//! Ka/(Kb + Ka·Kr + Ra·Dm/Kt) = 0.900 rad/s per V (−0.91 dB), not by the resolver scale.

use nalgebra::DMatrix;

use crate::lti::Lti;
use crate::model::{state, JackModel};
use crate::params::{Axis, Params};

/// How the servo amplifier is modelled.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum AmplifierModel {
    /// A pure DC gain (the article's model).
    #[default]
    DcGain,
    /// The DC gain followed by a first-order lag at the Table 4 bandwidth (30 Hz).
    FirstOrderLag,
}

/// Options of the rate-loop model; `Default` is the article's model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct RateLoopOptions {
    /// Amplifier model.
    pub amplifier: AmplifierModel,
    /// La → 0: remove the current state (sensitivity variant of Sec. V.B).
    pub zero_inductance: bool,
}

/// Input indices of the rate-loop system.
pub mod input {
    /// Rate command u [V, i.e. rad/s "as volts"] at the amplifier's summing junction.
    pub const COMMAND_V: usize = 0;
    /// External load force on the moving mass \[N\] (extension, see [`crate::model`]).
    pub const F_LOAD: usize = 1;
}

/// Output indices of the rate-loop system: those of eq. 25b, then the armature voltage.
pub mod output {
    /// Subreflector travel xo \[m\].
    pub const X_O: usize = 0;
    /// Subreflector speed ωo [m/s].
    pub const OMEGA_O: usize = 1;
    /// Motor speed ωm [rad/s] (what Fig. 7 plots, as resolver volts).
    pub const OMEGA_M: usize = 2;
    /// Armature current Ia \[A\].
    pub const I_A: usize = 3;
    /// Armature voltage Va \[V\].
    pub const V_A: usize = 4;
}

/// The closed rate loop as an LTI system with inputs `[u, F_load]` ([`input`]) and outputs
/// `[xo, ωo, ωm, Ia, Va]` ([`output`]). States: the six mechanical states of eq. 23a, then Ia
/// (absent with `zero_inductance`), then the amplifier lag state (with `FirstOrderLag`).
pub fn rate_loop(params: &Params, axis: Axis, opts: RateLoopOptions) -> Lti {
    let jack = JackModel::new(params, axis);
    let ka = params.amplifier.gain_v_per_v;
    let kr = params.resolver_v_per_rad_per_s();
    let kb = params.motor.back_emf_v_s_per_rad;
    let ra = params.motor.resistance_ohm;
    let la = params.motor.inductance_h;
    let kt_over_je = jack.a[(state::OMEGA_M, state::I_A)];

    let has_ia = !opts.zero_inductance;
    let has_lag = opts.amplifier == AmplifierModel::FirstOrderLag;
    let n = 6 + usize::from(has_ia) + usize::from(has_lag);
    let ia_idx = 6;
    let lag_idx = 6 + usize::from(has_ia);

    let mut a = DMatrix::<f64>::zeros(n, n);
    let mut b = DMatrix::<f64>::zeros(n, 2);
    for i in 0..6 {
        for j in 0..6 {
            a[(i, j)] = jack.a[(i, j)];
        }
        b[(i, input::F_LOAD)] = jack.b_force[i];
    }

    // Armature voltage as a linear form in the states and the command.
    let mut va_x = vec![0.0; n];
    let mut va_u = 0.0;
    if has_lag {
        va_x[lag_idx] = 1.0;
        let wa = 2.0 * std::f64::consts::PI * params.amplifier.bandwidth_hz;
        a[(lag_idx, lag_idx)] = -wa;
        a[(lag_idx, state::OMEGA_M)] = -wa * ka * kr;
        b[(lag_idx, input::COMMAND_V)] = wa * ka;
    } else {
        va_x[state::OMEGA_M] = -ka * kr;
        va_u = ka;
    }

    // Armature current: a state (eq. 20), or algebraic when La → 0.
    let mut ia_x = vec![0.0; n];
    let mut ia_u = 0.0;
    if has_ia {
        ia_x[ia_idx] = 1.0;
        for (j, v) in va_x.iter().enumerate() {
            a[(ia_idx, j)] += v / la;
        }
        a[(ia_idx, state::OMEGA_M)] += -kb / la;
        a[(ia_idx, ia_idx)] += -ra / la;
        b[(ia_idx, input::COMMAND_V)] = va_u / la;
        a[(state::OMEGA_M, ia_idx)] = kt_over_je;
    } else {
        for (j, v) in va_x.iter().enumerate() {
            ia_x[j] = v / ra;
        }
        ia_x[state::OMEGA_M] -= kb / ra;
        ia_u = va_u / ra;
        for (j, v) in ia_x.iter().enumerate() {
            a[(state::OMEGA_M, j)] += kt_over_je * v;
        }
        b[(state::OMEGA_M, input::COMMAND_V)] = kt_over_je * ia_u;
    }

    let mut c = DMatrix::<f64>::zeros(5, n);
    let mut d = DMatrix::<f64>::zeros(5, 2);
    c[(output::X_O, state::X_O)] = 1.0;
    c[(output::OMEGA_O, state::OMEGA_O)] = 1.0;
    c[(output::OMEGA_M, state::OMEGA_M)] = 1.0;
    for j in 0..n {
        c[(output::I_A, j)] = ia_x[j];
        c[(output::V_A, j)] = va_x[j];
    }
    d[(output::I_A, input::COMMAND_V)] = ia_u;
    d[(output::V_A, input::COMMAND_V)] = va_u;
    Lti { a, b, c, d }
}

/// The DC gain of the rate loop from command \[V\] to motor speed [rad/s], in closed form:
/// `Ka / (Kb + Ka·Kr + Ra·Dm/Kt)` (steady rotation: the springs carry no torque, so the motor
/// current only covers viscous damping).
pub fn dc_gain_rad_per_s_per_v(params: &Params) -> f64 {
    let ka = params.amplifier.gain_v_per_v;
    let kr = params.resolver_v_per_rad_per_s();
    let m = &params.motor;
    ka / (m.back_emf_v_s_per_rad
        + ka * kr
        + m.resistance_ohm * m.viscous_damping_n_m_s_per_rad / m.torque_constant_n_m_per_a)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dc(sys: &Lti) -> f64 {
        // The loop has a free rigid-body pole (A singular), so take the response at 1 µrad/s.
        sys.freq_response(output::OMEGA_M, input::COMMAND_V, 1e-6)
            .norm()
    }

    #[test]
    fn dc_gain_matches_closed_form_in_every_variant() {
        let p = Params::article();
        let g = dc_gain_rad_per_s_per_v(&p);
        assert!((g - 0.9004).abs() < 1e-3, "{g}");
        assert!((20.0 * g.log10() + 0.91).abs() < 0.01);
        for amplifier in [AmplifierModel::DcGain, AmplifierModel::FirstOrderLag] {
            for zero_inductance in [false, true] {
                let sys = rate_loop(
                    &p,
                    Axis::Z,
                    RateLoopOptions {
                        amplifier,
                        zero_inductance,
                    },
                );
                assert!(
                    (dc(&sys) - g).abs() < 1e-6 * g,
                    "{amplifier:?} {zero_inductance}"
                );
            }
        }
    }

    #[test]
    fn closed_loop_is_stable_and_sizes_are_right() {
        let p = Params::article();
        let sys = rate_loop(&p, Axis::Z, RateLoopOptions::default());
        assert_eq!(sys.states(), 7);
        for l in sys.eigenvalues() {
            assert!(l.re <= 1e-6, "{l}");
        }
        let lag = rate_loop(
            &p,
            Axis::Z,
            RateLoopOptions {
                amplifier: AmplifierModel::FirstOrderLag,
                zero_inductance: false,
            },
        );
        assert_eq!(lag.states(), 8);
        let r = rate_loop(
            &p,
            Axis::Z,
            RateLoopOptions {
                amplifier: AmplifierModel::DcGain,
                zero_inductance: true,
            },
        );
        assert_eq!(r.states(), 6);
    }

    /// Steady armature voltage at 1 V command: Va = Ka(1 − Kr·ω) with ω the DC gain.
    #[test]
    fn armature_voltage_output() {
        let p = Params::article();
        let sys = rate_loop(&p, Axis::Z, RateLoopOptions::default());
        let va = sys.freq_response(output::V_A, input::COMMAND_V, 1e-6).re;
        let w = dc_gain_rad_per_s_per_v(&p);
        let expect = 0.45 * (1.0 - p.resolver_v_per_rad_per_s() * w);
        assert!((va - expect).abs() < 1e-6, "{va} vs {expect}");
    }
}
