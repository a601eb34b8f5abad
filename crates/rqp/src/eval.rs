//! Evaluation bookkeeping: calls into the user problem, counts them, rejects non-finite
//! output, and keeps a scaled copy (objective and constraint rows multiplied by the
//! scale factors chosen at the starting point).

use crate::problem::{Dims, Evaluation, Problem, Request};
use crate::result::Counts;
use std::sync::atomic::{AtomicBool, Ordering};

/// Scale factors of the objective and of each constraint row (all in (0, 1]).
#[derive(Debug, Clone)]
pub(crate) struct Scaling {
    pub f: f64,
    pub c: Vec<f64>,
    pub g: Vec<f64>,
}

impl Scaling {
    pub fn identity(d: Dims) -> Self {
        Self {
            f: 1.0,
            c: vec![1.0; d.n_eq],
            g: vec![1.0; d.n_ineq],
        }
    }

    /// Gradient-based scaling: each gradient's infinity norm at most `max_grad`.
    pub fn from_gradients(e: &Evaluation, max_grad: f64) -> Self {
        let factor = |norm: f64| {
            if norm > max_grad {
                max_grad / norm
            } else {
                1.0
            }
        };
        let fnorm = e.grad_f.iter().fold(0.0f64, |a, b| a.max(b.abs()));
        let row_norm = |m: &nalgebra::DMatrix<f64>, i: usize| {
            m.row(i).iter().fold(0.0f64, |a, b| a.max(b.abs()))
        };
        Self {
            f: factor(fnorm),
            c: (0..e.c.len())
                .map(|i| factor(row_norm(&e.jac_c, i)))
                .collect(),
            g: (0..e.g.len())
                .map(|i| factor(row_norm(&e.jac_g, i)))
                .collect(),
        }
    }

    /// Write the scaled values of `raw` into `out`.
    pub fn values(&self, raw: &Evaluation, out: &mut Evaluation) {
        out.f = self.f * raw.f;
        for (o, (v, s)) in out.c.iter_mut().zip(raw.c.iter().zip(&self.c)) {
            *o = v * s;
        }
        for (o, (v, s)) in out.g.iter_mut().zip(raw.g.iter().zip(&self.g)) {
            *o = v * s;
        }
    }

    /// Write the scaled derivatives of `raw` into `out`.
    pub fn gradients(&self, raw: &Evaluation, out: &mut Evaluation) {
        for (o, v) in out.grad_f.iter_mut().zip(&raw.grad_f) {
            *o = v * self.f;
        }
        out.jac_c.copy_from(&raw.jac_c);
        for (i, s) in self.c.iter().enumerate() {
            out.jac_c.row_mut(i).scale_mut(*s);
        }
        out.jac_g.copy_from(&raw.jac_g);
        for (i, s) in self.g.iter().enumerate() {
            out.jac_g.row_mut(i).scale_mut(*s);
        }
    }
}

/// Calls into the problem and counts.
pub(crate) struct Evaluator<'p, P: Problem + ?Sized> {
    pub problem: &'p mut P,
    pub dims: Dims,
    pub counts: Counts,
    /// When set (by another thread), every further evaluation fails at once, uncounted.
    pub cancel: Option<&'p AtomicBool>,
}

impl<P: Problem + ?Sized> Evaluator<'_, P> {
    /// Values at `x` into `out`; an error message on failure.
    pub fn values(&mut self, x: &[f64], out: &mut Evaluation) -> Result<(), String> {
        self.cancelled()?;
        self.counts.values += 1;
        out.gradients_filled = false;
        let r = self.problem.evaluate(x, Request::Values, out);
        let r = r
            .map_err(|e| e.to_string())
            .and_then(|()| self.check(out, false));
        let r = r.and_then(|()| {
            if out.gradients_filled {
                self.check(out, true)
            } else {
                Ok(())
            }
        });
        if r.is_err() {
            self.counts.failures += 1;
            out.gradients_filled = false;
        }
        r
    }

    /// Derivatives at `x` (the point of the last successful `values` call) into `out`.
    pub fn gradients(&mut self, x: &[f64], out: &mut Evaluation) -> Result<(), String> {
        if out.gradients_filled {
            return Ok(());
        }
        self.cancelled()?;
        self.counts.gradients += 1;
        let r = self.problem.evaluate(x, Request::Gradients, out);
        let r = r
            .map_err(|e| e.to_string())
            .and_then(|()| self.check(out, true));
        match r {
            Ok(()) => {
                out.gradients_filled = true;
                Ok(())
            }
            Err(e) => {
                self.counts.failures += 1;
                Err(e)
            }
        }
    }

    fn cancelled(&self) -> Result<(), String> {
        match self.cancel {
            Some(c) if c.load(Ordering::Relaxed) => Err("cancelled".into()),
            _ => Ok(()),
        }
    }

    /// Check a buffer filled with values and derivatives outside `values`/`gradients`
    /// (a batch).
    pub fn check_full(&self, out: &Evaluation) -> Result<(), String> {
        self.check(out, false).and_then(|()| self.check(out, true))
    }

    fn check(&self, out: &Evaluation, gradients: bool) -> Result<(), String> {
        if !out.has_dims(self.dims) {
            return Err("the problem changed the size of the evaluation buffer".into());
        }
        let bad = if gradients {
            out.non_finite_gradients()
        } else {
            out.non_finite_values()
        };
        match bad {
            Some(what) => Err(format!("non-finite output: {what}")),
            None => Ok(()),
        }
    }
}
