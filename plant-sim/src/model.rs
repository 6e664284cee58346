//! The article's continuous single-jack model, eq. 17-25.
//!
//! States (eq. 23a): `[θm, ωm, θc, ωc, xo, ωo, Ia]` — motor angle \[rad\] and speed [rad/s],
//! coupling angle \[rad\] and speed [rad/s], subreflector travel \[m\] and speed [m/s], armature
//! current \[A\]. Input: armature voltage Va \[V\] (eq. 25a). Outputs in the order of the C matrix
//! of eq. 25b: `[xo, ωo, ωm, Ia]`. (Eq. 23b lists them as `[ωm, xo, ωo, Ia]`; the C matrix
//! printed in eq. 25b is taken as the definition.)
//!
//! Constants: Je = Jm + Jg, Ke = KgKc/(Kg+Kc), Dm = the motor's viscous damping (Table 2, F_i),
//! Nj = 2π·2667 rad/m, Ms = (6300 + 4300 kg)/jacks of the axis + 280 kg.
//!
//! **Extension (not in the article):** a second input, an external force F_load \[N\] on the
//! moving mass, acting along +xo. Eq. 15 becomes `(Nj²Jj + Ms)ẍo + Nj²Kj·xo − NjKj·θc = F_load`,
//! so B gains a column `1/(Nj²Jj + Ms)` on the ωo row. With F_load = 0 this is exactly the
//! article's model. (Dividing eq. 14 by 1/Nj shows the force enters with the same 1/(Nj²Jj+Ms)
//! as the spring terms of eq. 19.)

use nalgebra::{DMatrix, SMatrix, SVector};

use crate::lti::Lti;
use crate::params::{Axis, Params};

/// Number of states of the article's model.
pub const STATES: usize = 7;
/// Number of outputs of eq. 25b.
pub const OUTPUTS: usize = 4;

/// State indices (eq. 23a).
pub mod state {
    /// Motor angle θm \[rad\].
    pub const THETA_M: usize = 0;
    /// Motor speed ωm [rad/s].
    pub const OMEGA_M: usize = 1;
    /// Coupling angle θc \[rad\].
    pub const THETA_C: usize = 2;
    /// Coupling speed ωc [rad/s].
    pub const OMEGA_C: usize = 3;
    /// Subreflector travel xo \[m\].
    pub const X_O: usize = 4;
    /// Subreflector speed ωo [m/s] (the article's name for ẋo).
    pub const OMEGA_O: usize = 5;
    /// Armature current Ia \[A\].
    pub const I_A: usize = 6;
}

/// Output indices (rows of C, eq. 25b).
pub mod output {
    /// Subreflector travel xo \[m\].
    pub const X_O: usize = 0;
    /// Subreflector speed ωo [m/s].
    pub const OMEGA_O: usize = 1;
    /// Motor speed ωm [rad/s].
    pub const OMEGA_M: usize = 2;
    /// Armature current Ia \[A\].
    pub const I_A: usize = 3;
}

/// Input indices of [`JackModel::lti`].
pub mod input {
    /// Armature voltage Va \[V\] (the article's only input).
    pub const V_A: usize = 0;
    /// External force on the moving mass F_load \[N\] (extension).
    pub const F_LOAD: usize = 1;
}

/// The linear single-jack model of eq. 24-25 for one axis.
#[derive(Debug, Clone, PartialEq)]
pub struct JackModel {
    /// State matrix A of eq. 24.
    pub a: SMatrix<f64, STATES, STATES>,
    /// Input column of the armature voltage, B of eq. 25a.
    pub b_voltage: SVector<f64, STATES>,
    /// Input column of the external load force (extension; zero except the ωo row).
    pub b_force: SVector<f64, STATES>,
    /// Output matrix C of eq. 25b.
    pub c: SMatrix<f64, OUTPUTS, STATES>,
    /// The axis whose jack this is.
    pub axis: Axis,
    /// Moving mass Ms \[kg\].
    pub moving_mass_kg: f64,
    /// Translational inertia of eq. 15, Nj²Jj + Ms \[kg\].
    pub effective_mass_kg: f64,
    params: Params,
}

impl JackModel {
    /// Build A, B, C of eq. 24-25 from `params` for a jack of `axis`.
    ///
    /// Does not validate `params` (tests build physically degenerate variants, e.g. no damping);
    /// parameters loaded through [`Params::from_toml_str`] are already validated.
    pub fn new(params: &Params, axis: Axis) -> JackModel {
        use state::*;
        let je = params.je_kg_m2();
        let ke = params.ke_n_m_per_rad();
        let ng = params.drivetrain.gear_ratio;
        let nj = params.nj_rad_per_m();
        let jc = params.drivetrain.coupling_inertia_kg_m2;
        let jj = params.drivetrain.jackscrew_inertia_kg_m2;
        let kj = params.drivetrain.jackscrew_stiffness_n_m_per_rad;
        let dm = params.motor.viscous_damping_n_m_s_per_rad;
        let kt = params.motor.torque_constant_n_m_per_a;
        let kb = params.motor.back_emf_v_s_per_rad;
        let ra = params.motor.resistance_ohm;
        let la = params.motor.inductance_h;
        let ms = params.moving_mass_kg(axis);
        let m_eff = nj * nj * jj + ms;

        let mut a = SMatrix::<f64, STATES, STATES>::zeros();
        // eq. 17
        a[(THETA_M, OMEGA_M)] = 1.0;
        a[(OMEGA_M, THETA_M)] = -ke / (ng * ng * je);
        a[(OMEGA_M, OMEGA_M)] = -dm / je;
        a[(OMEGA_M, THETA_C)] = ke / (ng * je);
        a[(OMEGA_M, I_A)] = kt / je;
        // eq. 18
        a[(THETA_C, OMEGA_C)] = 1.0;
        a[(OMEGA_C, THETA_M)] = ke / (ng * jc);
        a[(OMEGA_C, THETA_C)] = -(ke + kj) / jc;
        a[(OMEGA_C, X_O)] = nj * kj / jc;
        // eq. 19
        a[(X_O, OMEGA_O)] = 1.0;
        a[(OMEGA_O, THETA_C)] = nj * kj / m_eff;
        a[(OMEGA_O, X_O)] = -nj * nj * kj / m_eff;
        // eq. 20
        a[(I_A, OMEGA_M)] = -kb / la;
        a[(I_A, I_A)] = -ra / la;

        let mut b_voltage = SVector::<f64, STATES>::zeros();
        b_voltage[I_A] = 1.0 / la;
        let mut b_force = SVector::<f64, STATES>::zeros();
        b_force[OMEGA_O] = 1.0 / m_eff;

        let mut c = SMatrix::<f64, OUTPUTS, STATES>::zeros();
        c[(output::X_O, X_O)] = 1.0;
        c[(output::OMEGA_O, OMEGA_O)] = 1.0;
        c[(output::OMEGA_M, OMEGA_M)] = 1.0;
        c[(output::I_A, I_A)] = 1.0;

        JackModel {
            a,
            b_voltage,
            b_force,
            c,
            axis,
            moving_mass_kg: ms,
            effective_mass_kg: m_eff,
            params: params.clone(),
        }
    }

    /// The parameters the model was built from.
    pub fn params(&self) -> &Params {
        &self.params
    }

    /// The model as a dynamic-size LTI system with inputs `[Va, F_load]` ([`input`]) and the
    /// outputs of eq. 25b.
    pub fn lti(&self) -> Lti {
        let mut b = DMatrix::<f64>::zeros(STATES, 2);
        b.set_column(input::V_A, &self.b_voltage);
        b.set_column(input::F_LOAD, &self.b_force);
        Lti {
            a: DMatrix::from_iterator(STATES, STATES, self.a.iter().copied()),
            b,
            c: DMatrix::from_iterator(OUTPUTS, STATES, self.c.iter().copied()),
            d: DMatrix::zeros(OUTPUTS, 2),
        }
    }

    /// Stored energy \[J\]: kinetic ½Je·ωm² + ½Jc·ωc² + ½(Nj²Jj+Ms)·ωo², elastic
    /// ½Ke(θm/Ng − θc)² + ½Kj(θc − Nj·xo)², and magnetic ½La·Ia² weighted by Kt/Kb.
    ///
    /// The weight is needed because Table 2 gives Kt = 0.85 N m/A rms but Kb = 0.49 V rms s/rad
    /// (ratio ≈ √3, a phase-versus-line convention): the article's equations exchange Kt·Ia·ωm
    /// watts with the shaft but Kb·ωm·Ia with the winding. With Dm = Ra = 0 and Va = F_load = 0
    /// this weighted sum is exactly conserved by eq. 17-20, which is what the energy test checks.
    pub fn energy_j(&self, x: &SVector<f64, STATES>) -> f64 {
        use state::*;
        let p = &self.params;
        let ng = p.drivetrain.gear_ratio;
        let nj = p.nj_rad_per_m();
        let kinetic = 0.5 * p.je_kg_m2() * x[OMEGA_M].powi(2)
            + 0.5 * p.drivetrain.coupling_inertia_kg_m2 * x[OMEGA_C].powi(2)
            + 0.5 * self.effective_mass_kg * x[OMEGA_O].powi(2);
        let elastic = 0.5 * p.ke_n_m_per_rad() * (x[THETA_M] / ng - x[THETA_C]).powi(2)
            + 0.5
                * p.drivetrain.jackscrew_stiffness_n_m_per_rad
                * (x[THETA_C] - nj * x[X_O]).powi(2);
        let weight = p.motor.torque_constant_n_m_per_a / p.motor.back_emf_v_s_per_rad;
        let magnetic = weight * 0.5 * p.motor.inductance_h * x[I_A].powi(2);
        kinetic + elastic + magnetic
    }
}

#[cfg(test)]
mod tests {
    use super::state::*;
    use super::*;
    use crate::lti::rk4;
    use nalgebra::DVector;

    fn rel(a: f64, b: f64) -> f64 {
        (a - b).abs() / b.abs().max(1e-300)
    }

    /// Every entry of A, B, C against eq. 17-20 and 25, written out with the table numbers
    /// (not through the code's own formulas), so a wrong term, unit or index fails.
    #[test]
    fn a_matrix_term_by_term() {
        let p = Params::article();
        let m = JackModel::new(&p, Axis::Z);
        let je = 0.0001729 + 0.00017;
        let ke = 137_536.0 * 40_447.0 / (137_536.0 + 40_447.0);
        let ng = 16.0;
        let nj = 2.0 * std::f64::consts::PI * 2667.0;
        let (jc, jj, kj) = (0.0046, 0.01, 37_000.0);
        let ms = (6300.0 + 4300.0) / 3.0 + 280.0;
        let meff = nj * nj * jj + ms;
        let (la, ra, kb, kt, dm) = (0.038, 2.48, 0.49, 0.85, 8.5e-5);
        let mut expect = [[0.0f64; 7]; 7];
        expect[0][1] = 1.0;
        expect[1] = [
            -ke / (ng * ng * je),
            -dm / je,
            ke / (ng * je),
            0.0,
            0.0,
            0.0,
            kt / je,
        ];
        expect[2][3] = 1.0;
        expect[3] = [
            ke / (ng * jc),
            0.0,
            -(ke + kj) / jc,
            0.0,
            nj * kj / jc,
            0.0,
            0.0,
        ];
        expect[4][5] = 1.0;
        expect[5] = [
            0.0,
            0.0,
            nj * kj / meff,
            0.0,
            -nj * nj * kj / meff,
            0.0,
            0.0,
        ];
        expect[6] = [0.0, -kb / la, 0.0, 0.0, 0.0, 0.0, -ra / la];
        for (i, row) in expect.iter().enumerate() {
            for (j, e) in row.iter().enumerate() {
                let got = m.a[(i, j)];
                if *e == 0.0 {
                    assert_eq!(got, 0.0, "A[{i}][{j}]");
                } else {
                    assert!(
                        rel(got, *e) < 1e-14,
                        "A[{i}][{j}] = {got}, eq. 24 gives {e}"
                    );
                }
            }
        }
        // a few magnitudes by hand, so a unit slip (rev vs rad, mH vs H) shows
        assert!((m.a[(1, 0)] + 356_063.0).abs() < 10.0, "{}", m.a[(1, 0)]);
        assert!((m.a[(6, 6)] + 65.263).abs() < 1e-3);
        assert!(
            (m.effective_mass_kg - 2_811_859.0).abs() < 50.0,
            "{}",
            m.effective_mass_kg
        );
        for i in 0..7 {
            let bv = if i == 6 { 1.0 / la } else { 0.0 };
            let bf = if i == 5 { 1.0 / meff } else { 0.0 };
            for (got, want) in [(m.b_voltage[i], bv), (m.b_force[i], bf)] {
                if want == 0.0 {
                    assert_eq!(got, 0.0, "B row {i}");
                } else {
                    assert!(rel(got, want) < 1e-14, "B row {i}: {got} vs {want}");
                }
            }
        }
        // C of eq. 25b: rows pick xo, ωo, ωm, Ia
        let picks = [4usize, 5, 1, 6];
        for (r, col) in picks.iter().enumerate() {
            for j in 0..7 {
                assert_eq!(
                    m.c[(r, j)],
                    if j == *col { 1.0 } else { 0.0 },
                    "C[{r}][{j}]"
                );
            }
        }
    }

    #[test]
    fn moving_mass_follows_the_axis() {
        let p = Params::article();
        let z = JackModel::new(&p, Axis::Z);
        let x = JackModel::new(&p, Axis::X);
        assert!(rel(z.moving_mass_kg, 3_813.333_333) < 1e-9);
        assert!(rel(x.moving_mass_kg, 10_880.0) < 1e-12);
        assert!(x.a[(5, 4)].abs() < z.a[(5, 4)].abs());
    }

    /// With Dm = Ra = 0 and no input, the stored energy is constant along an exact trajectory.
    #[test]
    fn undamped_model_conserves_energy() {
        let mut p = Params::article();
        p.motor.viscous_damping_n_m_s_per_rad = 0.0;
        p.motor.resistance_ohm = 0.0;
        let m = JackModel::new(&p, Axis::Z);
        let sys = m.lti();
        let x0 = SVector::<f64, 7>::from_column_slice(&[0.3, 50.0, 0.01, -2.0, 1e-6, 1e-4, 1.5]);
        let e0 = m.energy_j(&x0);
        let d = sys.discretize(1e-3);
        let mut x = DVector::from_column_slice(x0.as_slice());
        let u = DVector::zeros(2);
        let mut worst: f64 = 0.0;
        for _ in 0..500 {
            x = d.step(&x, &u);
            let e = m.energy_j(&SVector::from_column_slice(x.as_slice()));
            worst = worst.max(rel(e, e0));
        }
        assert!(worst < 1e-10, "energy drift {worst}");
        // ... and with the article's damping it strictly falls
        let damped = JackModel::new(&Params::article(), Axis::Z);
        let dd = damped.lti().discretize(1e-3);
        let x1 = dd.step(&DVector::from_column_slice(x0.as_slice()), &u);
        assert!(damped.energy_j(&SVector::from_column_slice(x1.as_slice())) < damped.energy_j(&x0));
    }

    /// Natural frequencies of the article's z jack, listed and pinned: the electro-mechanical
    /// mode of motor inertia against back-EMF and winding, the three torsional modes, and the
    /// rigid-body pole at 0 (the jack is free to travel).
    #[test]
    fn eigenvalues_and_natural_frequencies() {
        let m = JackModel::new(&Params::article(), Axis::Z);
        let mut eig = m.lti().eigenvalues();
        eig.sort_by(|a, b| a.norm().total_cmp(&b.norm()));
        let listing: Vec<String> = eig
            .iter()
            .map(|l| {
                format!(
                    "{:>12.4} {:+12.4}j  fn = {:8.3} Hz  zeta = {:.5}",
                    l.re,
                    l.im,
                    l.norm() / (2.0 * std::f64::consts::PI),
                    if l.norm() > 0.0 {
                        -l.re / l.norm()
                    } else {
                        0.0
                    }
                )
            })
            .collect();
        println!("open-loop eigenvalues, z jack:\n{}", listing.join("\n"));
        assert!(eig[0].norm() < 1e-6, "rigid-body pole {}", eig[0]);
        let hz: Vec<f64> = eig
            .iter()
            .map(|l| l.norm() / (2.0 * std::f64::consts::PI))
            .collect();
        // One rigid-body pole; the electro-mechanical pair (motor inertia against back-EMF and
        // the winding, 26.3 Hz, zeta 0.197); two torsional pairs of the gearbox/coupling and
        // jackscrew springs, 208.0 Hz and 659.8 Hz, damped only through the motor (zeta < 1e-4).
        let expect_hz = [0.0, 26.3186, 26.3186, 208.032, 208.032, 659.778, 659.778];
        for (f, e) in hz.iter().zip(expect_hz) {
            assert!((f - e).abs() < 1e-3 * e.max(1.0), "{hz:?}");
        }
        let zeta = |l: &crate::lti::C64| -l.re / l.norm();
        assert!((zeta(&eig[1]) - 0.19745).abs() < 1e-4);
        assert!(
            zeta(&eig[3]) < 1e-4 && zeta(&eig[3]) > 1e-5,
            "{}",
            zeta(&eig[3])
        );
        assert!(zeta(&eig[5]) < 1e-5);
        for l in &eig {
            assert!(l.re <= 1e-9, "unstable open-loop pole {l}");
        }
    }

    /// ZOH discretization against an independent RK4 integration at a tiny step.
    #[test]
    fn zoh_agrees_with_rk4() {
        let m = JackModel::new(&Params::article(), Axis::Z);
        let sys = m.lti();
        let x0 = DVector::from_column_slice(&[0.0, 10.0, 0.0, 0.5, 0.0, 1e-4, 0.2]);
        let u = DVector::from_column_slice(&[20.0, 500.0]);
        let dt = 0.002;
        let d = sys.discretize(dt);
        let zoh = d.step(&x0, &u);
        let rk = rk4(&sys, &x0, &u, dt / 4000.0, 4000);
        for i in 0..7 {
            let scale = zoh[i].abs().max(1e-12);
            assert!(
                (zoh[i] - rk[i]).abs() / scale < 1e-9,
                "state {i}: zoh {} rk4 {}",
                zoh[i],
                rk[i]
            );
        }
    }

    /// The load-force extension: a steady force F compresses the chain by F/(Nj²·Kj) at the
    /// jackscrew with the motor held, and with F = 0 the model is the article's.
    #[test]
    fn load_force_column_has_the_right_scale() {
        let p = Params::article();
        let m = JackModel::new(&p, Axis::Z);
        let nj = p.nj_rad_per_m();
        // Hold θm = θc = 0 and look at the acceleration a force gives the moving mass.
        let f = 1000.0;
        let accel = m.b_force[OMEGA_O] * f;
        assert!(rel(accel, f / (nj * nj * 0.01 + m.moving_mass_kg)) < 1e-14);
        // Static balance of eq. 15 with the force: Nj²Kj xo = NjKj θc + F.
        let xo = f / (nj * nj * 37_000.0);
        let mut x = SVector::<f64, 7>::zeros();
        x[X_O] = xo;
        let xdot = m.a * x + m.b_force * f;
        assert!(
            xdot[OMEGA_O].abs() < 1e-12 * accel.abs(),
            "{}",
            xdot[OMEGA_O]
        );
    }
}
