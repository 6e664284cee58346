//! Linear time-invariant systems: continuous `ẋ = Ax + Bu, y = Cx + Du` and their exact
//! zero-order-hold discretization, with frequency responses and eigenvalues.
//!
//! Dynamic-size matrices (nalgebra `DMatrix`) are used here, for analysis and for building the
//! fixed-size hot-path systems of [`crate::drive`]; nalgebra's matrix exponential (Padé with
//! scaling and squaring) does the discretization.

use nalgebra::{Complex, DMatrix, DVector};

/// Complex number type used by the frequency responses.
pub type C64 = Complex<f64>;

/// A continuous-time LTI system.
#[derive(Debug, Clone, PartialEq)]
pub struct Lti {
    /// State matrix (n×n).
    pub a: DMatrix<f64>,
    /// Input matrix (n×m).
    pub b: DMatrix<f64>,
    /// Output matrix (p×n).
    pub c: DMatrix<f64>,
    /// Feed-through (p×m).
    pub d: DMatrix<f64>,
}

/// A discrete-time LTI system `x[k+1] = Φx[k] + Γu[k], y = Cx + Du` with sample time `dt_s`.
#[derive(Debug, Clone, PartialEq)]
pub struct DiscreteLti {
    /// Transition matrix Φ = e^{A·dt}.
    pub phi: DMatrix<f64>,
    /// Input matrix Γ = ∫₀^dt e^{Aτ} dτ · B.
    pub gamma: DMatrix<f64>,
    /// Output matrix.
    pub c: DMatrix<f64>,
    /// Feed-through.
    pub d: DMatrix<f64>,
    /// Sample time \[s\].
    pub dt_s: f64,
}

/// Exact ZOH discretization of (A, B) over `dt_s`: the exponential of the augmented matrix
/// `[[A, B], [0, 0]]·dt` holds Φ in its top-left block and Γ in its top-right block.
///
/// The augmented matrix is first balanced by a diagonal similarity of powers of two (as
/// LAPACK's `gebal`): the article's states span twelve decades (xo in metres, θm in radians,
/// A entries from 1 to 10⁷), and without balancing the exponential loses about six digits.
pub fn zoh(a: &DMatrix<f64>, b: &DMatrix<f64>, dt_s: f64) -> (DMatrix<f64>, DMatrix<f64>) {
    let n = a.nrows();
    let m = b.ncols();
    let mut aug = DMatrix::<f64>::zeros(n + m, n + m);
    aug.view_mut((0, 0), (n, n)).copy_from(&(a * dt_s));
    aug.view_mut((0, n), (n, m)).copy_from(&(b * dt_s));
    let scale = balance(&mut aug);
    let mut e = aug.exp();
    // undo the similarity: exp(D⁻¹MD) = D⁻¹ exp(M) D
    for i in 0..n + m {
        for j in 0..n + m {
            e[(i, j)] *= scale[i] / scale[j];
        }
    }
    (
        e.view((0, 0), (n, n)).into_owned(),
        e.view((0, n), (n, m)).into_owned(),
    )
}

/// Balance `mat` in place by `D⁻¹·mat·D` with `D = diag(scale)` of powers of two, so that each
/// row and column have similar norms (Parlett-Reinsch). Returns the diagonal `scale`.
pub fn balance(mat: &mut DMatrix<f64>) -> Vec<f64> {
    let n = mat.nrows();
    let mut scale = vec![1.0; n];
    let radix = 2.0f64;
    loop {
        let mut converged = true;
        for i in 0..n {
            let mut c = 0.0;
            let mut r = 0.0;
            for j in 0..n {
                if j != i {
                    c += mat[(j, i)].abs();
                    r += mat[(i, j)].abs();
                }
            }
            if c == 0.0 || r == 0.0 {
                continue;
            }
            let s = c + r;
            let mut f = 1.0;
            let mut cc = c;
            while cc < r / radix {
                cc *= radix * radix;
                f *= radix;
            }
            while cc >= r * radix {
                cc /= radix * radix;
                f /= radix;
            }
            if (c * f + r / f) < 0.95 * s {
                converged = false;
                scale[i] *= f;
                for j in 0..n {
                    mat[(i, j)] /= f;
                    mat[(j, i)] *= f;
                }
            }
        }
        if converged {
            return scale;
        }
    }
}

impl Lti {
    /// Number of states.
    pub fn states(&self) -> usize {
        self.a.nrows()
    }

    /// Exact zero-order-hold discretization at `dt_s`.
    pub fn discretize(&self, dt_s: f64) -> DiscreteLti {
        let (phi, gamma) = zoh(&self.a, &self.b, dt_s);
        DiscreteLti {
            phi,
            gamma,
            c: self.c.clone(),
            d: self.d.clone(),
            dt_s,
        }
    }

    /// Frequency response from input `input` to output `output` at `omega_rad_per_s`:
    /// `C (jωI − A)⁻¹ B + D`.
    pub fn freq_response(&self, output: usize, input: usize, omega_rad_per_s: f64) -> C64 {
        let s = C64::new(0.0, omega_rad_per_s);
        resolvent_response(&self.a, &self.b, &self.c, &self.d, s, output, input)
    }

    /// Eigenvalues of A (complex, unordered).
    pub fn eigenvalues(&self) -> Vec<C64> {
        self.a.complex_eigenvalues().iter().copied().collect()
    }

    /// DC gain from `input` to `output`, `D − C A⁻¹ B` (None when A is singular).
    pub fn dc_gain(&self, output: usize, input: usize) -> Option<f64> {
        let x = self
            .a
            .clone()
            .lu()
            .solve(&self.b.column(input).into_owned())?;
        let cx = (self.c.row(output) * x)[(0, 0)];
        Some(self.d[(output, input)] - cx)
    }

    /// Time derivative ẋ for state `x` and input `u`.
    pub fn derivative(&self, x: &DVector<f64>, u: &DVector<f64>) -> DVector<f64> {
        &self.a * x + &self.b * u
    }
}

impl DiscreteLti {
    /// Frequency response at `omega_rad_per_s`, evaluated on the unit circle:
    /// `C (zI − Φ)⁻¹ Γ + D` with `z = e^{jωT}`.
    pub fn freq_response(&self, output: usize, input: usize, omega_rad_per_s: f64) -> C64 {
        let z = C64::new(0.0, omega_rad_per_s * self.dt_s).exp();
        resolvent_response(&self.phi, &self.gamma, &self.c, &self.d, z, output, input)
    }

    /// Eigenvalues of Φ (the discrete poles).
    pub fn eigenvalues(&self) -> Vec<C64> {
        self.phi.complex_eigenvalues().iter().copied().collect()
    }

    /// Largest pole modulus (below 1 means asymptotically stable).
    pub fn spectral_radius(&self) -> f64 {
        self.eigenvalues()
            .iter()
            .map(|l| l.norm())
            .fold(0.0, f64::max)
    }

    /// One step from state `x` with input `u`.
    pub fn step(&self, x: &DVector<f64>, u: &DVector<f64>) -> DVector<f64> {
        &self.phi * x + &self.gamma * u
    }
}

/// `C (pI − M)⁻¹ N + D` for one input column and one output row, at the complex point `p`.
fn resolvent_response(
    m: &DMatrix<f64>,
    n: &DMatrix<f64>,
    c: &DMatrix<f64>,
    d: &DMatrix<f64>,
    p: C64,
    output: usize,
    input: usize,
) -> C64 {
    let size = m.nrows();
    let mut lhs = DMatrix::<C64>::from_fn(size, size, |i, j| C64::new(-m[(i, j)], 0.0));
    for i in 0..size {
        lhs[(i, i)] += p;
    }
    let rhs = DVector::<C64>::from_fn(size, |i, _| C64::new(n[(i, input)], 0.0));
    match lhs.lu().solve(&rhs) {
        Some(x) => {
            let mut acc = C64::new(d[(output, input)], 0.0);
            for (j, xj) in x.iter().enumerate() {
                acc += *xj * c[(output, j)];
            }
            acc
        }
        // p is an eigenvalue: the response is unbounded there.
        None => C64::new(f64::INFINITY, 0.0),
    }
}

/// Classical fourth-order Runge-Kutta over `steps` steps of `h_s` with a constant input: the
/// independent integrator the ZOH discretization is checked against.
pub fn rk4(sys: &Lti, x0: &DVector<f64>, u: &DVector<f64>, h_s: f64, steps: usize) -> DVector<f64> {
    let mut x = x0.clone();
    for _ in 0..steps {
        let k1 = sys.derivative(&x, u);
        let k2 = sys.derivative(&(&x + &k1 * (h_s / 2.0)), u);
        let k3 = sys.derivative(&(&x + &k2 * (h_s / 2.0)), u);
        let k4 = sys.derivative(&(&x + &k3 * h_s), u);
        x += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h_s / 6.0);
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zoh_of_first_order_lag_is_exact() {
        // ẋ = -a x + b u: Φ = e^{-a T}, Γ = b (1 - e^{-aT}) / a
        let (a, b, t) = (3.0, 2.0, 0.1);
        let (phi, gamma) = zoh(
            &DMatrix::from_element(1, 1, -a),
            &DMatrix::from_element(1, 1, b),
            t,
        );
        assert!((phi[(0, 0)] - (-a * t).exp()).abs() < 1e-15);
        assert!((gamma[(0, 0)] - b * (1.0 - (-a * t).exp()) / a).abs() < 1e-15);
    }

    #[test]
    fn zoh_of_double_integrator() {
        let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 0.0, 0.0]);
        let b = DMatrix::from_row_slice(2, 1, &[0.0, 1.0]);
        let (phi, gamma) = zoh(&a, &b, 0.5);
        assert!((phi[(0, 1)] - 0.5).abs() < 1e-15);
        assert!((gamma[(0, 0)] - 0.125).abs() < 1e-15);
        assert!((gamma[(1, 0)] - 0.5).abs() < 1e-15);
    }

    #[test]
    fn freq_response_of_first_order_lag() {
        let sys = Lti {
            a: DMatrix::from_element(1, 1, -2.0),
            b: DMatrix::from_element(1, 1, 2.0),
            c: DMatrix::from_element(1, 1, 1.0),
            d: DMatrix::zeros(1, 1),
        };
        let h = sys.freq_response(0, 0, 2.0);
        assert!((h.norm() - 1.0 / 2f64.sqrt()).abs() < 1e-14);
        assert!((h.arg().to_degrees() + 45.0).abs() < 1e-12);
        assert!((sys.dc_gain(0, 0).unwrap() - 1.0).abs() < 1e-15);
    }
}
