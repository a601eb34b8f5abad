//! Finite-difference derivatives for problems that only supply values.
//!
//! [`FiniteDifference`] wraps a [`ValueProblem`] and implements [`Problem`]: on a
//! `Gradients` request it perturbs one variable at a time (forward: `n` extra evaluations,
//! error O(h); central: `2n`, error O(h^2)), always staying inside the bounds (a
//! difference that would cross a bound is taken on the other side).

use crate::problem::{Dims, EvalError, Evaluation, Problem, Request};

/// A problem that supplies values only: `f(x)`, `c(x) = 0`, `g(x) >= 0`.
pub trait ValueProblem {
    /// Problem sizes.
    fn dims(&self) -> Dims;
    /// Variable bounds, as [`Problem::bounds`].
    fn bounds(&self, lower: &mut [f64], upper: &mut [f64]) {
        let _ = (lower, upper);
    }
    /// Per-variable step limits, as [`Problem::step_limits`].
    fn step_limits(&self, max_step: &mut [f64]) {
        let _ = max_step;
    }
    /// Fill `f(x)`, `c(x)` and `g(x)`.
    fn values(
        &mut self,
        x: &[f64],
        f: &mut f64,
        c: &mut [f64],
        g: &mut [f64],
    ) -> Result<(), EvalError>;
}

/// Difference scheme.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scheme {
    /// `(v(x + h e_j) - v(x)) / h`, default relative step 1.5e-8.
    Forward,
    /// `(v(x + h e_j) - v(x - h e_j)) / 2h`, default relative step 6e-6.
    Central,
}

/// Wraps a [`ValueProblem`] into a [`Problem`] with finite-difference derivatives.
#[derive(Debug, Clone)]
pub struct FiniteDifference<P> {
    /// The wrapped problem.
    pub problem: P,
    /// Difference scheme.
    pub scheme: Scheme,
    /// Step `h_j = relative_step * max(1, |x_j|)`.
    pub relative_step: f64,
    lower: Vec<f64>,
    upper: Vec<f64>,
    xp: Vec<f64>,
    cp: Vec<f64>,
    gp: Vec<f64>,
    cm: Vec<f64>,
    gm: Vec<f64>,
}

impl<P: ValueProblem> FiniteDifference<P> {
    /// Wrap `problem` with the given scheme and its default relative step
    /// (1.5e-8 forward, 6e-6 central).
    pub fn new(problem: P, scheme: Scheme) -> Self {
        let d = problem.dims();
        let mut lower = vec![f64::NEG_INFINITY; d.n];
        let mut upper = vec![f64::INFINITY; d.n];
        problem.bounds(&mut lower, &mut upper);
        let relative_step = match scheme {
            Scheme::Forward => 1.5e-8,
            Scheme::Central => 6e-6,
        };
        Self {
            problem,
            scheme,
            relative_step,
            lower,
            upper,
            xp: vec![0.0; d.n],
            cp: vec![0.0; d.n_eq],
            gp: vec![0.0; d.n_ineq],
            cm: vec![0.0; d.n_eq],
            gm: vec![0.0; d.n_ineq],
        }
    }
}

impl<P: ValueProblem> Problem for FiniteDifference<P> {
    fn dims(&self) -> Dims {
        self.problem.dims()
    }

    fn bounds(&self, lower: &mut [f64], upper: &mut [f64]) {
        self.problem.bounds(lower, upper);
    }

    fn step_limits(&self, max_step: &mut [f64]) {
        self.problem.step_limits(max_step);
    }

    fn evaluate(
        &mut self,
        x: &[f64],
        request: Request,
        out: &mut Evaluation,
    ) -> Result<(), EvalError> {
        if request == Request::Values {
            return self.problem.values(x, &mut out.f, &mut out.c, &mut out.g);
        }
        // `out` holds the values at x (see Request::Gradients).
        self.xp.copy_from_slice(x);
        for j in 0..x.len() {
            let h = self.relative_step * x[j].abs().max(1.0);
            let room_up = self.upper[j] - x[j];
            let room_down = x[j] - self.lower[j];
            let central = self.scheme == Scheme::Central && room_up >= h && room_down >= h;
            if central {
                let mut fp = 0.0;
                let mut fm = 0.0;
                self.xp[j] = x[j] + h;
                self.problem
                    .values(&self.xp, &mut fp, &mut self.cp, &mut self.gp)?;
                self.xp[j] = x[j] - h;
                self.problem
                    .values(&self.xp, &mut fm, &mut self.cm, &mut self.gm)?;
                self.xp[j] = x[j];
                let inv = 0.5 / h;
                out.grad_f[j] = (fp - fm) * inv;
                for i in 0..self.cp.len() {
                    out.jac_c[(i, j)] = (self.cp[i] - self.cm[i]) * inv;
                }
                for i in 0..self.gp.len() {
                    out.jac_g[(i, j)] = (self.gp[i] - self.gm[i]) * inv;
                }
            } else {
                // One-sided, towards the side with room.
                let step = if room_up >= h || room_up >= room_down {
                    h.min(room_up)
                } else {
                    -h.min(room_down)
                };
                if step == 0.0 {
                    return Err(format!(
                        "variable {j} has no room for a difference step (fixed bounds)"
                    )
                    .into());
                }
                let mut fp = 0.0;
                self.xp[j] = x[j] + step;
                self.problem
                    .values(&self.xp, &mut fp, &mut self.cp, &mut self.gp)?;
                self.xp[j] = x[j];
                let inv = 1.0 / step;
                out.grad_f[j] = (fp - out.f) * inv;
                for i in 0..self.cp.len() {
                    out.jac_c[(i, j)] = (self.cp[i] - out.c[i]) * inv;
                }
                for i in 0..self.gp.len() {
                    out.jac_g[(i, j)] = (self.gp[i] - out.g[i]) * inv;
                }
            }
        }
        Ok(())
    }
}
