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
    /// Set by the solver before a `Values` request: `true` when it will ask for the
    /// derivatives at this point in any case (a problem whose derivatives come in the same
    /// pass should then fill them), `false` for a trial point that may well be rejected
    /// (a problem whose values alone are much cheaper may then compute values only).
    /// [`Evaluation::new`] sets it to `true`.
    pub gradients_wanted: bool,
    /// Least-squares residuals `R(x)` of the problem's [`Problem::least_squares`] row,
    /// filled with the values (empty when the problem has none).
    pub residuals: Vec<f64>,
    /// Their Jacobian `dR_k/dx_j`, filled with the derivatives (`residuals.len() x n`).
    pub jac_residuals: DMatrix<f64>,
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
            gradients_wanted: true,
            residuals: Vec::new(),
            jac_residuals: DMatrix::zeros(0, d.n),
        }
    }

    /// A zeroed buffer with room for `residuals` least-squares residuals.
    pub fn with_residuals(d: Dims, residuals: usize) -> Self {
        let mut e = Self::new(d);
        e.residuals = vec![0.0; residuals];
        e.jac_residuals = DMatrix::zeros(residuals, d.n);
        e
    }

    /// Whether the buffer still has the shapes of `d` (the problem did not resize it).
    pub(crate) fn has_dims(&self, d: Dims) -> bool {
        self.c.len() == d.n_eq
            && self.g.len() == d.n_ineq
            && self.grad_f.len() == d.n
            && self.jac_c.shape() == (d.n_eq, d.n)
            && self.jac_g.shape() == (d.n_ineq, d.n)
            && self.jac_residuals.shape() == (self.residuals.len(), d.n)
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
        if let Some(i) = self.residuals.iter().position(|v| !v.is_finite()) {
            return Some(format!("residuals[{i}] = {}", self.residuals[i]));
        }
        None
    }

    /// Name of the first non-finite derivative, if any.
    pub(crate) fn non_finite_gradients(&self) -> Option<String> {
        if let Some(j) = self.grad_f.iter().position(|v| !v.is_finite()) {
            return Some(format!("grad_f[{j}] = {}", self.grad_f[j]));
        }
        for (name, m) in [
            ("jac_c", &self.jac_c),
            ("jac_g", &self.jac_g),
            ("jac_residuals", &self.jac_residuals),
        ] {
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

    /// Step limits at the point `x`, for limits that depend on it (e.g. relative to a final
    /// time). Default: [`Problem::step_limits`].
    fn step_limits_at(&self, x: &[f64], max_step: &mut [f64]) {
        let _ = x;
        self.step_limits(max_step);
    }

    /// Evaluate at `x` (always within the bounds) what `request` asks; see [`Request`].
    fn evaluate(
        &mut self,
        x: &[f64],
        request: Request,
        out: &mut Evaluation,
    ) -> Result<(), EvalError>;

    /// The exact Hessian of the Lagrangian `L = f - lambda^T c - mu^T g` at `x` (the point
    /// of the last successful evaluation) into `out` (`n x n`, symmetric). Return
    /// `Ok(false)` when the problem does not provide it (the default); the Newton method
    /// then asks [`Problem::hessian_product`], and failing that differences the exact
    /// gradients ([`Problem::evaluate_batch`]).
    fn hessian(
        &mut self,
        x: &[f64],
        lambda: &[f64],
        mu: &[f64],
        out: &mut DMatrix<f64>,
    ) -> Result<bool, EvalError> {
        let _ = (x, lambda, mu, out);
        Ok(false)
    }

    /// The product of the Hessian of the Lagrangian (as [`Problem::hessian`]) with `v`, into
    /// `out`. Return `Ok(false)` when not provided (the default).
    fn hessian_product(
        &mut self,
        x: &[f64],
        lambda: &[f64],
        mu: &[f64],
        v: &[f64],
        out: &mut [f64],
    ) -> Result<bool, EvalError> {
        let _ = (x, lambda, mu, v, out);
        Ok(false)
    }

    /// Values and derivatives at several points, independent of each other (the
    /// differences of the Newton method's Hessian). The default evaluates them one after
    /// the other with [`Problem::evaluate`]; a problem whose evaluations can run side by
    /// side (e.g. on copies of a simulator, one per thread) may override it. Each buffer
    /// comes sized by the solver; one result per point.
    fn evaluate_batch(
        &mut self,
        points: &[Vec<f64>],
        out: &mut [Evaluation],
    ) -> Vec<Result<(), EvalError>> {
        points
            .iter()
            .zip(out.iter_mut())
            .map(|(x, e)| {
                e.gradients_filled = false;
                e.gradients_wanted = true;
                self.evaluate(x, Request::Values, e)?;
                if !e.gradients_filled {
                    self.evaluate(x, Request::Gradients, e)?;
                }
                Ok(())
            })
            .collect()
    }

    /// A copy of the problem that evaluates independently of this one (its own
    /// workspace), for the Newton method's speculative trial steps on a second thread
    /// ([`crate::NewtonSettings::speculative_trials`]). Default `None`: trial steps one
    /// after the other. The solver may go on from a point the copy evaluated, so a problem
    /// that forks must compute [`Problem::hessian`] and [`Problem::hessian_product`] from
    /// their `x` alone, not from its last evaluation.
    fn fork(&self) -> Option<Box<dyn Problem + Send>> {
        None
    }

    /// The least-squares extension of one inequality row, for the Gauss–Newton
    /// restoration of the Newton method: `Some(ls)` when row `ls.row` of `g` has the form
    /// `g = a(x) - ||R(x)||^2` with residuals `R` (`ls.residuals` of them, filled into
    /// [`Evaluation::residuals`] and [`Evaluation::jac_residuals`]) and `a` depending on
    /// the variables held in restoration ([`Problem::restoration_fixed`]) only. While that
    /// row is violated, restoration minimizes `||R||^2`. Default `None`.
    fn least_squares(&self) -> Option<LeastSquares> {
        None
    }

    /// Mark the variables that feasibility restoration keeps where they are (e.g. a final
    /// time, so that restoration does not trade the objective for feasibility). Pre-filled
    /// with `false`. With none marked (the default), restoration steps keep the linearized
    /// objective unchanged (`grad f^T d = 0`) instead.
    fn restoration_fixed(&self, fixed: &mut [bool]) {
        let _ = fixed;
    }
}

/// Which inequality row has least-squares residuals; see [`Problem::least_squares`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LeastSquares {
    /// Index of the row in `g`.
    pub row: usize,
    /// Number of residuals.
    pub residuals: usize,
}
