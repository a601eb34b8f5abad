//! The joint operator of Eq. (7), θ_m/θ_c = K(s + n_0)/(s² + d_1 s + d_0), and its exact
//! simulation, Eq. (8).
//!
//! Realization (controllable canonical form, two states):
//! ẋ = A x + B u, A = [[0, 1], [−d_0, −d_1]], B = (0, 1), y = C x, C = (K n_0, K).
//! Exact discretizations come from the matrix exponential of an augmented matrix:
//! zero-order hold (the PD servo of Eq. 5 holds its output between samples) uses
//! exp([[A, B], [0, 0]] h); a cubic Hermite input between samples (a smooth signal known
//! with its derivative) uses exp([[A, B e_1ᵀ], [0, N]] h), N the shift of the chain
//! (u, u̇, ü, u⃛). Simulations start from the steady state at the first input value,
//! x(0) = (u_0/d_0, 0).

use nalgebra::{Complex, DMatrix, Matrix2, SMatrix, Vector2};

/// θ_m/θ_c = K(s + n_0)/(s² + d_1 s + d_0) (Eq. 7). Fields in the paper's symbols.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TransferFunction {
    /// Gain K, 1/s.
    #[serde(rename = "K")]
    pub k: f64,
    /// Zero at −n_0, rad/s.
    pub n0: f64,
    /// Denominator coefficient d_1, rad/s.
    pub d1: f64,
    /// Denominator coefficient d_0, rad²/s².
    pub d0: f64,
}

/// The paper's identified hub operator (Table 2); for its hardware, shown beside ours.
pub const PAPER_HUB_TF: TransferFunction = TransferFunction {
    k: 1.7211,
    n0: 2583.3,
    d1: 2081.5,
    d0: 4476.8,
};

/// A transfer function that cannot be used as asked.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TfError {
    #[error("transfer function: {field} = {} is not accepted ({expected})", crate::io::fmt_num(*value))]
    Invalid {
        field: &'static str,
        value: f64,
        expected: &'static str,
    },
    #[error("time step {} s is not accepted (a finite step > 0)", crate::io::fmt_num(*.0))]
    Step(f64),
    #[error("input has {0} samples and its derivative {1}; they must match")]
    Length(usize, usize),
    /// The coefficients times the step are beyond what the matrix exponential takes.
    #[error("transfer function too fast for the time step: (d0 + d1 + 1) h = {} (accepted ≤ {}; the response would decay fully within one step)", crate::io::fmt_num(*.0), crate::io::fmt_num(MAX_STEP_NORM))]
    TooFast(f64),
}

/// Bound on the norm of the scaled generator of a discretization, (d_0 + d_1 + 1) h: beyond
/// it the matrix exponential's scaling estimate overflows (and its count of squarings with
/// it), and the operator is far faster than the sampling could show.
pub const MAX_STEP_NORM: f64 = 1e6;

/// Exact one-step map of the 2-state realization: x⁺ = A_d x + B_d u (zero-order hold).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Discrete {
    pub ad: Matrix2<f64>,
    pub bd: Vector2<f64>,
    /// Output row C = (K n_0, K).
    pub c: Vector2<f64>,
}

impl TransferFunction {
    /// Checks what every use needs: finite values, K ≠ 0, and a stable denominator
    /// (d_1 > 0, d_0 > 0), so that the steady state exists.
    pub fn validate(&self) -> Result<(), TfError> {
        let bad = |field, value, expected| {
            Err(TfError::Invalid {
                field,
                value,
                expected,
            })
        };
        for (field, value) in [
            ("K", self.k),
            ("n0", self.n0),
            ("d1", self.d1),
            ("d0", self.d0),
        ] {
            if !value.is_finite() {
                return bad(field, value, "a finite number");
            }
        }
        if self.k == 0.0 {
            return bad("K", self.k, "K ≠ 0");
        }
        if self.d1 <= 0.0 {
            return bad("d1", self.d1, "d1 > 0, a stable denominator");
        }
        if self.d0 <= 0.0 {
            return bad("d0", self.d0, "d0 > 0, a stable denominator");
        }
        Ok(())
    }

    /// The two poles, roots of s² + d_1 s + d_0 (real ones in increasing magnitude order:
    /// the slow pole first).
    pub fn poles(&self) -> [Complex<f64>; 2] {
        let half = 0.5 * self.d1;
        let disc = half * half - self.d0;
        if disc >= 0.0 {
            // Stable formula: the large root from the sum, the small one from the product.
            let big = -(half + half.signum() * disc.sqrt());
            let small = if big != 0.0 { self.d0 / big } else { 0.0 };
            let (a, b) = if small.abs() <= big.abs() {
                (small, big)
            } else {
                (big, small)
            };
            [Complex::new(a, 0.0), Complex::new(b, 0.0)]
        } else {
            let im = (-disc).sqrt();
            [Complex::new(-half, im), Complex::new(-half, -im)]
        }
    }

    /// The zero, −n_0.
    pub fn zero(&self) -> f64 {
        -self.n0
    }

    /// Steady-state gain G(0) = K n_0 / d_0.
    pub fn dc_gain(&self) -> f64 {
        self.k * self.n0 / self.d0
    }

    /// The bound [`MAX_STEP_NORM`] on the augmented generator of a step of `h`.
    fn check_scaled(&self, h: f64) -> Result<(), TfError> {
        let norm = (self.d0.abs() + self.d1.abs() + 1.0) * h;
        if norm <= MAX_STEP_NORM {
            Ok(())
        } else {
            Err(TfError::TooFast(norm))
        }
    }

    fn a_matrix(&self) -> Matrix2<f64> {
        Matrix2::new(0.0, 1.0, -self.d0, -self.d1)
    }

    /// Exact zero-order-hold discretization with step `h` (matrix exponential of the
    /// augmented 3×3 matrix).
    pub fn discretize(&self, h: f64) -> Result<Discrete, TfError> {
        self.validate()?;
        check_step(h)?;
        self.check_scaled(h)?;
        let (ad, bd) = zoh(&self.a_matrix(), h);
        Ok(Discrete {
            ad,
            bd,
            c: Vector2::new(self.k * self.n0, self.k),
        })
    }

    /// Eq. (8) on a uniform grid: the response to `u` held constant over each step of `h`,
    /// from the steady state at `u[0]`. `y[k]` is the output at the k-th sample time.
    pub fn simulate(&self, h: f64, u: &[f64]) -> Result<Vec<f64>, TfError> {
        let d = self.discretize(h)?;
        let mut y = vec![0.0; u.len()];
        d.simulate_into(self.d0, u, &mut y);
        Ok(y)
    }

    /// The response to a smooth input known at the samples with its derivative, `u(t)`
    /// taken as the cubic Hermite interpolant of (`u`, `udot`) on each step of `h`, exact
    /// for that input (6×6 augmented matrix exponential); from the steady state at `u[0]`.
    pub fn simulate_hermite(&self, h: f64, u: &[f64], udot: &[f64]) -> Result<Vec<f64>, TfError> {
        self.validate()?;
        check_step(h)?;
        self.check_scaled(h)?;
        if u.len() != udot.len() {
            return Err(TfError::Length(u.len(), udot.len()));
        }
        let (ad, bc) = hermite_hold(&self.a_matrix(), &Vector2::new(0.0, 1.0), h);
        let c = Vector2::new(self.k * self.n0, self.k);
        let mut y = Vec::with_capacity(u.len());
        let Some(&u0) = u.first() else {
            return Ok(y);
        };
        let mut x = Vector2::new(u0 / self.d0, 0.0);
        y.push(c.dot(&x));
        for k in 1..u.len() {
            let chain = hermite_chain(h, u[k - 1], u[k], udot[k - 1], udot[k]);
            x = ad * x + bc * chain;
            y.push(c.dot(&x));
        }
        Ok(y)
    }
}

impl Discrete {
    /// Simulate from the steady state at `u[0]` (`d0` the denominator's d_0) into `y`
    /// (same length as `u`); no allocation.
    pub fn simulate_into(&self, d0: f64, u: &[f64], y: &mut [f64]) {
        debug_assert_eq!(u.len(), y.len());
        let Some(&u0) = u.first() else { return };
        let mut x = Vector2::new(u0 / d0, 0.0);
        for (k, yk) in y.iter_mut().enumerate() {
            *yk = self.c.dot(&x);
            x = self.ad * x + self.bd * u[k];
        }
    }

    /// The two state histories (x_1, x_2) from the steady state at `u[0]`: the output is
    /// linear in them, y = K n_0 x_1 + K x_2, which the automatic start uses.
    pub fn states_into(&self, d0: f64, u: &[f64], x1: &mut [f64], x2: &mut [f64]) {
        let Some(&u0) = u.first() else { return };
        let mut x = Vector2::new(u0 / d0, 0.0);
        for k in 0..u.len() {
            x1[k] = x[0];
            x2[k] = x[1];
            x = self.ad * x + self.bd * u[k];
        }
    }
}

pub(crate) fn check_step(h: f64) -> Result<(), TfError> {
    if h.is_finite() && h > 0.0 {
        Ok(())
    } else {
        Err(TfError::Step(h))
    }
}

/// Exact zero-order hold of ẋ = A x + B u over `h`.
pub(crate) fn zoh(a: &Matrix2<f64>, h: f64) -> (Matrix2<f64>, Vector2<f64>) {
    let mut m = DMatrix::<f64>::zeros(3, 3);
    m.view_mut((0, 0), (2, 2)).copy_from(&(a * h));
    m[(1, 2)] = h;
    let e = m.exp();
    (
        e.fixed_view::<2, 2>(0, 0).into_owned(),
        e.fixed_view::<2, 1>(0, 2).into_owned(),
    )
}

/// Exact map for an input that is a cubic in time over the step: x⁺ = A_d x + B_c χ,
/// χ = (u, u̇, ü, u⃛) at the start of the step. Generic in the state size.
pub(crate) fn hermite_hold<const N: usize>(
    a: &SMatrix<f64, N, N>,
    b: &SMatrix<f64, N, 1>,
    h: f64,
) -> (SMatrix<f64, N, N>, SMatrix<f64, N, 4>) {
    let mut m = DMatrix::<f64>::zeros(N + 4, N + 4);
    m.view_mut((0, 0), (N, N)).copy_from(&(a * h));
    m.view_mut((0, N), (N, 1)).copy_from(&(b * h));
    for i in 0..3 {
        m[(N + i, N + i + 1)] = h;
    }
    let e = m.exp();
    (
        e.fixed_view::<N, N>(0, 0).into_owned(),
        e.fixed_view::<N, 4>(0, N).into_owned(),
    )
}

/// The chain (u, u̇, ü, u⃛) at the start of a step of the cubic Hermite interpolant of
/// (u_a, u̇_a) and (u_b, u̇_b) over `h`.
pub(crate) fn hermite_chain(h: f64, ua: f64, ub: f64, va: f64, vb: f64) -> SMatrix<f64, 4, 1> {
    let slope = (ub - ua) / h;
    let c2 = (3.0 * slope - 2.0 * va - vb) / h;
    let c3 = (-2.0 * slope + va + vb) / (h * h);
    SMatrix::<f64, 4, 1>::new(ua, va, 2.0 * c2, 6.0 * c3)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn poles_zero_dc_of_the_paper() {
        let tf = PAPER_HUB_TF;
        let p = tf.poles();
        // s² + 2081.5 s + 4476.8: product and sum of the roots.
        assert!((p[0].re * p[1].re - 4476.8).abs() < 1e-8);
        assert!((p[0].re + p[1].re + 2081.5).abs() < 1e-9);
        assert!(p[0].re > -2.2 && p[0].re < -2.1, "{p:?}");
        assert_eq!(tf.zero(), -2583.3);
        assert!((tf.dc_gain() - 1.7211 * 2583.3 / 4476.8).abs() < 1e-15);
        let c = TransferFunction {
            k: 2.0,
            n0: 10.0,
            d1: 2.0,
            d0: 26.0,
        };
        let p = c.poles();
        assert!((p[0].re + 1.0).abs() < 1e-15 && (p[0].im.abs() - 5.0).abs() < 1e-15);
    }

    /// ZOH against the closed-form step response of a first-order-like case:
    /// K(s+n0)/((s+a)(s+b)) step response y = G(0)[1 + ...] computed by partial fractions.
    #[test]
    fn zoh_step_response_matches_partial_fractions() {
        let (a, b, k, n0) = (2.0, 30.0, 3.0, 7.0);
        let tf = TransferFunction {
            k,
            n0,
            d1: a + b,
            d0: a * b,
        };
        let h = 1e-3;
        // Steady state at 0, u = 0 held over [0, h), then 1 from t = h on.
        let mut u = vec![1.0; 1500];
        u[0] = 0.0;
        let y = tf.simulate(h, &u).unwrap();
        assert_eq!(y[0], 0.0);
        for (i, &yk) in y.iter().enumerate().skip(1) {
            let t = (i - 1) as f64 * h;
            // y(t) = K[n0/(ab) + (n0-a)/(a(a-b)) e^{-at} + (n0-b)/(b(b-a)) e^{-bt}]
            let exact = k
                * (n0 / (a * b)
                    + (n0 - a) / (a * (a - b)) * (-a * t).exp()
                    + (n0 - b) / (b * (b - a)) * (-b * t).exp());
            assert!((yk - exact).abs() < 1e-12, "t={t}: {yk} vs {exact}");
        }
    }

    #[test]
    fn hermite_simulation_of_a_sine_matches_the_steady_state_harmonic() {
        let tf = TransferFunction {
            k: 2.19,
            n0: 10.0,
            d1: 2.23,
            d0: 21.9,
        };
        let (h, w) = (1e-3, 3.0);
        let n = 20001;
        let u: Vec<f64> = (0..n).map(|i| (w * i as f64 * h).sin()).collect();
        let ud: Vec<f64> = (0..n).map(|i| w * (w * i as f64 * h).cos()).collect();
        let y = tf.simulate_hermite(h, &u, &ud).unwrap();
        // After 20 s (transient decays as e^{-1.1 t}): y = |G(jw)| sin(wt + arg G(jw)).
        let g = Complex::new(tf.k * tf.n0, tf.k * w) / Complex::new(tf.d0 - w * w, tf.d1 * w);
        let t = (n - 1) as f64 * h;
        let exact = g.norm() * (w * t + g.arg()).sin();
        assert!((y[n - 1] - exact).abs() < 1e-8, "{} vs {exact}", y[n - 1]);
    }

    #[test]
    fn bad_values_are_named() {
        let mut tf = PAPER_HUB_TF;
        tf.d0 = -1.0;
        let e = tf.simulate(1e-3, &[0.0, 1.0]).unwrap_err();
        assert!(e.to_string().contains("d0 = -1"), "{e}");
        tf = PAPER_HUB_TF;
        tf.k = f64::NAN;
        assert!(tf.validate().unwrap_err().to_string().contains("K = NaN"));
        assert!(PAPER_HUB_TF.simulate(0.0, &[1.0]).is_err());
    }

    /// Coefficients whose product with the step overflows the matrix exponential's
    /// scaling (which would then square for ever) are refused before it is called.
    #[test]
    fn a_too_fast_operator_is_refused() {
        let tf = TransferFunction {
            k: 1.0,
            n0: 1.0,
            d1: 1e200,
            d0: 1e300,
        };
        let e = tf.simulate(1e-3, &[0.0, 1.0]).unwrap_err();
        assert!(matches!(e, TfError::TooFast(_)), "{e}");
        assert!(e.to_string().contains("too fast"), "{e}");
        let e = tf.simulate_hermite(1e-3, &[0.0], &[0.0]).unwrap_err();
        assert!(matches!(e, TfError::TooFast(_)), "{e}");
        // At the bound itself the discretization works and stays finite.
        let edge = TransferFunction {
            d1: 1e3,
            d0: MAX_STEP_NORM / 1e-3 - 1e3 - 1.0,
            ..tf
        };
        let y = edge.simulate(1e-3, &[0.0, 1.0, 1.0]).unwrap();
        assert!(y.iter().all(|v| v.is_finite()), "{y:?}");
    }
}
