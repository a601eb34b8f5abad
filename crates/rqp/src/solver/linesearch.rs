//! Merit function and line search of the SQP iteration (see the parent module for the
//! merit function's definition): Powell's penalty weights, backtracking with
//! quadratic interpolation, the second-order correction, trial evaluations.

use super::{violation, Run};
use crate::eval::Evaluator;
use crate::Problem;
use nalgebra::DVector;

impl Run<'_> {
    pub(super) fn max_penalty(&self) -> f64 {
        self.nu_c
            .iter()
            .chain(&self.nu_g)
            .fold(0.0f64, |a, b| a.max(*b))
    }

    /// Powell's update of the penalty weights from the QP multipliers; in elastic mode
    /// every weight is at least the elastic weight.
    pub(super) fn update_penalties(&mut self, lambda: &[f64], mu: &[f64], elastic: bool) {
        let m = self.s.penalty_margin;
        let floor = if elastic {
            self.rho
        } else {
            self.s.min_penalty
        };
        for (nu, l) in self
            .nu_c
            .iter_mut()
            .zip(lambda)
            .chain(self.nu_g.iter_mut().zip(mu))
        {
            let t = m * l.abs();
            *nu = t.max(0.5 * (*nu + t)).max(floor);
        }
    }

    /// Weighted violation `sum nu_i |c_i| + sum nu_i max(0, -g_i)`.
    pub(super) fn weighted(&self, c: &[f64], g: &[f64]) -> f64 {
        let wc: f64 = c.iter().zip(&self.nu_c).map(|(v, w)| w * v.abs()).sum();
        let wg: f64 = g
            .iter()
            .zip(&self.nu_g)
            .map(|(v, w)| w * (-v).max(0.0))
            .sum();
        wc + wg
    }

    /// Weighted violation of the linearized constraints after the step `d`.
    pub(super) fn weighted_linearized_violation(&self, d: &DVector<f64>) -> f64 {
        let e = &self.cur.sc;
        let cl = &e.jac_c * d;
        let gl = &e.jac_g * d;
        let mut t = 0.0;
        for i in 0..e.c.len() {
            t += self.nu_c[i] * (e.c[i] + cl[i]).abs();
        }
        for i in 0..e.g.len() {
            t += self.nu_g[i] * (-(e.g[i] + gl[i])).max(0.0);
        }
        t
    }

    /// `||c + J_c d||_1 + ||min(0, g + J_g d)||_1` (scaled).
    pub(super) fn linearized_violation(&self, d: &DVector<f64>) -> f64 {
        let e = &self.cur.sc;
        let cl = &e.jac_c * d;
        let gl = &e.jac_g * d;
        let mut t = 0.0;
        for i in 0..e.c.len() {
            t += (e.c[i] + cl[i]).abs();
        }
        for i in 0..e.g.len() {
            t += (-(e.g[i] + gl[i])).max(0.0);
        }
        t
    }

    /// Backtracking on the merit function, with a second-order correction after a
    /// rejected full step. On success `self.trial` holds the accepted point with
    /// gradients; returns `(alpha, used_soc)`. On failure returns the last evaluation
    /// error, if the last trial failed.
    pub(super) fn line_search<P: Problem + ?Sized>(
        &mut self,
        ev: &mut Evaluator<'_, P>,
        d: &DVector<f64>,
        dphi: f64,
        phi0: f64,
    ) -> Result<(f64, bool), Option<String>> {
        let mut alpha = 1.0f64;
        let mut last_err: Option<String>;
        // Differences in phi at the level of its rounding error do not reject a step.
        let noise = 10.0 * f64::EPSILON * phi0.abs().max(1.0);
        let mut tried_soc =
            !self.s.second_order_correction || self.cur.sc.c.len() + self.cur.sc.g.len() == 0;
        loop {
            if ev.counts.values >= self.s.max_evaluations {
                return Err(None);
            }
            self.set_trial_x(d, alpha);
            match self.eval_trial(ev) {
                Ok(phi) => {
                    if phi <= phi0 + self.s.armijo * alpha * dphi + noise {
                        match self.trial_gradients(ev) {
                            Ok(()) => return Ok((alpha, false)),
                            Err(e) => {
                                last_err = Some(e);
                                alpha *= self.s.failure_backtrack;
                            }
                        }
                    } else {
                        last_err = None;
                        if !tried_soc && alpha == 1.0 {
                            tried_soc = true;
                            if let Some(r) = self.second_order_correction(ev, d, dphi, phi0) {
                                return Ok((1.0, r));
                            }
                            // The correction was rejected; it overwrote the full step's trial
                            // values, so the next cut is a fixed halving, not interpolated.
                            alpha *= 0.5;
                        } else {
                            let denom = 2.0 * (phi - phi0 - alpha * dphi);
                            let a_new = if denom > 0.0 {
                                -dphi * alpha * alpha / denom
                            } else {
                                0.5 * alpha
                            };
                            alpha = a_new.clamp(self.s.min_backtrack * alpha, 0.5 * alpha);
                        }
                    }
                }
                Err(e) => {
                    last_err = Some(e);
                    alpha *= self.s.failure_backtrack;
                }
            }
            if alpha < self.s.min_step {
                return Err(last_err);
            }
        }
    }

    /// Second-order correction: the QP again with constraint constants
    /// `c(x + d) - J_c d`, `g(x + d) - J_g d`; trial `x + p`. Returns `Some(true)` when
    /// accepted (then `self.trial` holds it with gradients).
    pub(super) fn second_order_correction<P: Problem + ?Sized>(
        &mut self,
        ev: &mut Evaluator<'_, P>,
        d: &DVector<f64>,
        dphi: f64,
        phi0: f64,
    ) -> Option<bool> {
        let jd_c = &self.cur.sc.jac_c * d;
        let jd_g = &self.cur.sc.jac_g * d;
        let c0: Vec<f64> = (0..jd_c.len())
            .map(|i| self.trial.sc.c[i] - jd_c[i])
            .collect();
        let g0: Vec<f64> = (0..jd_g.len())
            .map(|i| self.trial.sc.g[i] - jd_g[i])
            .collect();
        let warm = self.sub.warm.clone();
        ev.counts.qp_solves += 1;
        let r = self.sub.solve(&self.bfgs.b, &self.cur.sc, &c0, &g0);
        self.sub.warm = warm;
        let sol = r.ok()?;
        ev.counts.qp_iterations += sol.iterations;
        let p = DVector::from_column_slice(&sol.x);
        self.set_trial_x(&p, 1.0);
        let phi = self.eval_trial(ev).ok()?;
        let noise = 10.0 * f64::EPSILON * phi0.abs().max(1.0);
        if phi <= phi0 + self.s.armijo * dphi + noise && self.trial_gradients(ev).is_ok() {
            return Some(true);
        }
        None
    }

    /// `trial.x = clamp(x + alpha d, l, u)`.
    pub(super) fn set_trial_x(&mut self, d: &DVector<f64>, alpha: f64) {
        for j in 0..d.len() {
            self.trial.x[j] = (self.cur.x[j] + alpha * d[j]).clamp(self.lower[j], self.upper[j]);
        }
    }

    /// Evaluate the values at `trial.x`; returns the merit function.
    pub(super) fn eval_trial<P: Problem + ?Sized>(
        &mut self,
        ev: &mut Evaluator<'_, P>,
    ) -> Result<f64, String> {
        ev.values(&self.trial.x, &mut self.trial.raw)?;
        self.scaling.values(&self.trial.raw, &mut self.trial.sc);
        let (theta, _) = violation(&self.trial.sc.c, &self.trial.sc.g);
        let (_, viol) = violation(&self.trial.raw.c, &self.trial.raw.g);
        self.trial.theta = theta;
        self.trial.viol = viol;
        Ok(self.trial.sc.f + self.weighted(&self.trial.sc.c, &self.trial.sc.g))
    }

    pub(super) fn trial_gradients<P: Problem + ?Sized>(
        &mut self,
        ev: &mut Evaluator<'_, P>,
    ) -> Result<(), String> {
        ev.gradients(&self.trial.x, &mut self.trial.raw)?;
        self.scaling.gradients(&self.trial.raw, &mut self.trial.sc);
        Ok(())
    }
}
