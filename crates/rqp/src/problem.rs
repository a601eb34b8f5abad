//! The nonlinear program an RQP solve works on, and the buffer its evaluations fill.
//!
//! The problem is
//!
//! ```text
//!     minimize    f(x)
//!     subject to  c(x)  = 0        (n_eq equality constraints)
//!                 g(x) >= 0        (n_ineq inequality constraints, "greater or equal")
//!                 l <= x <= u      (bounds, entries may be -inf / +inf)
//! ```
//!
//! Inequalities are always `g(x) >= 0` in this crate. Bounds are kept exactly: the solver
//! never evaluates a point outside `[l, u]`, so a bound is also the way to keep an
//! evaluation out of a region where it would fail (e.g. a final time `t_f >= t_min > 0`).

use nalgebra::DMatrix;

/// Error returned by a user evaluation (e.g. a simulation that did not converge).
///
/// Any `std::error::Error + Send + Sync` converts into it with `?` or `.into()`;
/// a plain message works too: `Err("step 12 diverged".into())`.
pub type EvalError = Box<dyn std::error::Error + Send + Sync>;

/// Problem sizes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Dims {
    /// Number of variables `n`.
    pub n: usize,
    /// Number of equality constraints `c(x) = 0`.
    pub n_eq: usize,
    /// Number of inequality constraints `g(x) >= 0`.
    pub n_ineq: usize,
}

/// What the solver asks of one [`Problem::evaluate`] call.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Request {
    /// Fill `f`, `c`, `g` at `x`. The problem may fill the derivatives as well (when they come
    /// in the same pass) and then set [`Evaluation::gradients_filled`] to spare the later
    /// [`Request::Gradients`] call.
    Values,
    /// Fill `grad_f`, `jac_c`, `jac_g` at `x`. Only ever asked at the `x` of the immediately
    /// preceding, successful `Values` call; the buffer still holds those values (a problem
    /// that cached its last pass just copies the derivatives).
    Gradients,
}

/// Buffer for one evaluation, owned by the solver and sized from [`Dims`].
///
/// The problem writes into the fields; it must not change their lengths or shapes.
#[derive(Debug, Clone)]
pub struct Evaluation {
    /// Objective `f(x)`.
    pub f: f64,
    /// Equality constraint values `c(x)`, length `n_eq`.
    pub c: Vec<f64>,
    /// Inequality constraint values `g(x)` (feasible when `>= 0`), length `n_ineq`.
    pub g: Vec<f64>,
    /// Objective gradient, length `n`.
    pub grad_f: Vec<f64>,
    /// Equality Jacobian, `n_eq x n`: `jac_c[(i, j)] = dc_i/dx_j`.
    pub jac_c: DMatrix<f64>,
    /// Inequality Jacobian, `n_ineq x n`: `jac_g[(i, j)] = dg_i/dx_j`.
    pub jac_g: DMatrix<f64>,
    /// Set to `true` by the problem when it filled the derivatives during a `Values` request.
    /// The solver resets it to `false` before every `Values` request.
    pub gradients_filled: bool,
}

impl Evaluation {
    /// A zeroed buffer for the given sizes.
    pub fn new(d: Dims) -> Self {
        Self {
            f: 0.0,
            c: vec![0.0; d.n_eq],
            g: vec![0.0; d.n_ineq],
            grad_f: vec![0.0; d.n],
            jac_c: DMatrix::zeros(d.n_eq, d.n),
            jac_g: DMatrix::zeros(d.n_ineq, d.n),
            gradients_filled: false,
        }
    }

    /// Whether the buffer still has the shapes of `d` (the problem did not resize it).
    pub(crate) fn has_dims(&self, d: Dims) -> bool {
        self.c.len() == d.n_eq
            && self.g.len() == d.n_ineq
            && self.grad_f.len() == d.n
            && self.jac_c.shape() == (d.n_eq, d.n)
            && self.jac_g.shape() == (d.n_ineq, d.n)
    }

    /// Name of the first non-finite value, if any.
    pub(crate) fn non_finite_values(&self) -> Option<String> {
        if !self.f.is_finite() {
            return Some(format!("f = {}", self.f));
        }
        if let Some(i) = self.c.iter().position(|v| !v.is_finite()) {
            return Some(format!("c[{i}] = {}", self.c[i]));
        }
        if let Some(i) = self.g.iter().position(|v| !v.is_finite()) {
            return Some(format!("g[{i}] = {}", self.g[i]));
        }
        None
    }

    /// Name of the first non-finite derivative, if any.
    pub(crate) fn non_finite_gradients(&self) -> Option<String> {
        if let Some(j) = self.grad_f.iter().position(|v| !v.is_finite()) {
            return Some(format!("grad_f[{j}] = {}", self.grad_f[j]));
        }
        for (name, m) in [("jac_c", &self.jac_c), ("jac_g", &self.jac_g)] {
            for i in 0..m.nrows() {
                for j in 0..m.ncols() {
                    if !m[(i, j)].is_finite() {
                        return Some(format!("{name}[({i}, {j})] = {}", m[(i, j)]));
                    }
                }
            }
        }
        None
    }
}

/// A smooth nonlinear program: `min f(x)` s.t. `c(x) = 0`, `g(x) >= 0`, `l <= x <= u`.
///
/// Derivatives are supplied by the problem (see [`crate::FiniteDifference`] for a helper
/// that computes them from values). Evaluations may fail: the solver then backs off along
/// its step, and stops with [`crate::Status::EvaluationFailure`] if it cannot recover.
pub trait Problem {
    /// Problem sizes; must not change during a solve.
    fn dims(&self) -> Dims;

    /// Fill the variable bounds. Both slices come pre-filled with `-inf` / `+inf`
    /// (the default: no bounds). `lower[j] > upper[j]` is rejected before any evaluation.
    fn bounds(&self, lower: &mut [f64], upper: &mut [f64]) {
        let _ = (lower, upper);
    }

    /// Fill per-variable step limits `|x_new[j] - x[j]| <= max_step[j]` for one SQP
    /// iteration (a trust-region-like safeguard, e.g. on a final time). Pre-filled with
    /// `+inf` (the default: no limit).
    fn step_limits(&self, max_step: &mut [f64]) {
        let _ = max_step;
    }

    /// Evaluate at `x` (always within the bounds) what `request` asks; see [`Request`].
    fn evaluate(
        &mut self,
        x: &[f64],
        request: Request,
        out: &mut Evaluation,
    ) -> Result<(), EvalError>;
}
