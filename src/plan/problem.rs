//! The nonlinear program of Eq. (3) on the transcription of [`super::sim`]:
//!
//! ```text
//!     minimize   t_f
//!     subject to r_tip(t_f) − B = 0                       (2 rows)
//!                rest rows at t_f = 0                      (see [`super::rest`])
//!                ε − ∫ d² dt ≥ 0                           (path, scaled)
//!                t_min ≤ t_f ≤ t_max,  |α| ≤ π
//! ```
//!
//! The path row is scaled to seconds, g = t_f − ∫ d² dt / d_rms² for an RMS tolerance
//! (ε = d_rms² t_f), or to a fraction, g = 1 − ∫ d² dt / ε, for a fixed ε. Values and exact
//! gradients come from one simulation with sensitivities.

use super::controls::ALPHA_BOUND;
use super::rest::RestRows;
use super::sim::{Pass, SimCounts, Simulator};
use nalgebra::DMatrix;
use std::sync::{Arc, Mutex};

/// The path-tracking tolerance.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PathTolerance {
    /// RMS perpendicular tip distance over the maneuver, m: ε = d_rms² t_f.
    Rms(f64),
    /// A fixed bound on ∫ d² dt, m²·s.
    Integral(f64),
}

impl PathTolerance {
    /// ε at final time t_f, m²·s.
    pub fn epsilon(self, t_f: f64) -> f64 {
        match self {
            PathTolerance::Rms(r) => r * r * t_f,
            PathTolerance::Integral(e) => e,
        }
    }

    /// The tolerance as an RMS distance from the line over [0, t_f], m.
    pub fn rms(self, t_f: f64) -> f64 {
        match self {
            PathTolerance::Rms(r) => r,
            PathTolerance::Integral(e) => (e / t_f).sqrt(),
        }
    }

    /// The same tolerance loosened by `factor` in RMS terms (ε by factor²).
    pub fn relaxed(self, factor: f64) -> PathTolerance {
        match self {
            PathTolerance::Rms(r) => PathTolerance::Rms(r * factor),
            PathTolerance::Integral(e) => PathTolerance::Integral(e * factor * factor),
        }
    }
}

/// The minimum-time slew as an [`rqp::Problem`].
#[derive(Clone)]
pub struct SlewProblem {
    pub sim: Simulator,
    pub rest: RestRows,
    /// Tip end point B, m.
    pub target: [f64; 2],
    pub path: PathTolerance,
    /// Bounds on t_f, s.
    pub t_bounds: (f64, f64),
    /// Largest change of t_f per iteration, s.
    pub t_step: f64,
    /// Largest change of t_f per iteration as a fraction of t_f (∞: none).
    pub t_step_fraction: f64,
    /// Largest change of a knot per iteration, rad.
    pub knot_step: f64,
    /// Evaluations that failed (simulation errors).
    pub failures: usize,
    /// Simulator copies for [`rqp::Problem::evaluate_batch`], one per thread.
    pub workers: Vec<Simulator>,
    /// Wall time in [`rqp::Problem::evaluate_batch`], s, and its simulations.
    pub batch_seconds: f64,
    pub batch_passes: usize,
    /// The simulations of the copies made by [`SlewProblem::spare`] (for speculative
    /// trial steps on another thread), added when each copy is dropped.
    pub spare_counts: Arc<Mutex<SimCounts>>,
    /// This is such a copy.
    pub(super) is_spare: bool,
}

impl SlewProblem {
    /// Number of equality rows (2 tip + rest).
    pub fn n_eq(&self) -> usize {
        2 + self.rest.len()
    }

    /// Names of the equality rows, then the inequality row.
    pub fn row_names(&self) -> Vec<String> {
        let mut v = vec!["final tip x".to_string(), "final tip y".to_string()];
        v.extend(self.rest.names.iter().cloned());
        v.push("path tracking".into());
        v
    }

    /// Fill values and Jacobians at x from the simulator's last pass (which must be at x,
    /// with sensitivities).
    pub fn fill_pass(&self, x: &[f64], out: &mut rqp::Evaluation) {
        self.fill(x, self.sim.pass(), out, true);
    }

    /// ε of the path row's residuals: the path row is g = t_f − ‖R‖² (RMS tolerance) or
    /// 1 − ‖R‖² (fixed ε), R_k = √(w_k t_f / (N ε_ref)) d_k with the trapezoid weights w_k,
    /// ε_ref = d_rms² or ε.
    fn eps_ref(&self) -> f64 {
        match self.path {
            PathTolerance::Rms(r) => r * r,
            PathTolerance::Integral(e) => e,
        }
    }

    /// A copy for speculative evaluations on another thread: its counts from zero, no
    /// Hessian workers; when it is dropped, its simulations are added to
    /// [`SlewProblem::spare_counts`] (shared with this problem).
    pub fn spare(&self) -> SlewProblem {
        let mut p = self.clone();
        p.workers.clear();
        p.sim.reset_counts();
        p.failures = 0;
        p.is_spare = true;
        p
    }

    /// Fill values (and, with `grad`, Jacobians) from a pass at x.
    fn fill(&self, x: &[f64], pass: &Pass, out: &mut rqp::Evaluation, grad: bool) {
        self.fill_rows(x, pass, out, grad);
        if out.residuals.is_empty() {
            return;
        }
        let n = pass.path_d.len() - 1;
        let eps_ref = self.eps_ref();
        let st = x[0].sqrt();
        for k in 0..=n {
            let w = if k == 0 || k == n { 0.5 } else { 1.0 };
            let a = (w / n as f64 / eps_ref).sqrt();
            out.residuals[k] = a * st * pass.path_d[k];
            if grad {
                for j in 0..x.len() {
                    out.jac_residuals[(k, j)] = a * st * pass.path_jac[(k, j)];
                }
                out.jac_residuals[(k, 0)] += a * pass.path_d[k] / (2.0 * st);
            }
        }
    }

    /// Fill the objective and the rows (and, with `grad`, their Jacobians).
    fn fill_rows(&self, x: &[f64], pass: &Pass, out: &mut rqp::Evaluation, grad: bool) {
        let model = &self.sim.model;
        let c = &model.tip_coeff;
        let th = &pass.theta;
        let mut tip = [0.0; 2];
        for i in 0..th.len() {
            tip[0] += c[i] * th[i].cos();
            tip[1] += c[i] * th[i].sin();
        }
        out.f = x[0];
        out.c[0] = tip[0] - self.target[0];
        out.c[1] = tip[1] - self.target[1];
        let rv = self.rest.values(th, &pass.rate, &pass.accel);
        out.c[2..].copy_from_slice(rv.as_slice());
        let (g, dg0, scale) = match self.path {
            PathTolerance::Rms(r) => (x[0] - pass.path_integral / (r * r), 1.0, 1.0 / (r * r)),
            PathTolerance::Integral(e) => (1.0 - pass.path_integral / e, 0.0, 1.0 / e),
        };
        out.g[0] = g;
        if !grad {
            return;
        }
        out.grad_f.fill(0.0);
        out.grad_f[0] = 1.0;
        let p = x.len();
        for col in 0..p {
            let (mut gx, mut gy) = (0.0, 0.0);
            for i in 0..th.len() {
                let s = pass.s_theta[(i, col)];
                gx -= c[i] * th[i].sin() * s;
                gy += c[i] * th[i].cos() * s;
            }
            out.jac_c[(0, col)] = gx;
            out.jac_c[(1, col)] = gy;
        }
        let jr: DMatrix<f64> = self
            .rest
            .jacobian(&pass.s_theta, &pass.s_rate, &pass.s_accel);
        for r in 0..jr.nrows() {
            for col in 0..p {
                out.jac_c[(2 + r, col)] = jr[(r, col)];
            }
        }
        for col in 0..p {
            out.jac_g[(0, col)] = -scale * pass.path_grad[col];
        }
        out.jac_g[(0, 0)] += dg0;
        out.gradients_filled = true;
    }
}

impl rqp::Problem for SlewProblem {
    fn dims(&self) -> rqp::Dims {
        rqp::Dims {
            n: self.sim.layout.len(),
            n_eq: self.n_eq(),
            n_ineq: 1,
        }
    }

    fn bounds(&self, lower: &mut [f64], upper: &mut [f64]) {
        lower[0] = self.t_bounds.0;
        upper[0] = self.t_bounds.1;
        for j in 1..lower.len() {
            lower[j] = -ALPHA_BOUND;
            upper[j] = ALPHA_BOUND;
        }
    }

    fn step_limits(&self, max_step: &mut [f64]) {
        max_step[0] = self.t_step;
        for m in max_step.iter_mut().skip(1) {
            *m = self.knot_step;
        }
    }

    fn step_limits_at(&self, x: &[f64], max_step: &mut [f64]) {
        self.step_limits(max_step);
        max_step[0] = max_step[0].min(self.t_step_fraction * x[0]);
    }

    fn evaluate(
        &mut self,
        x: &[f64],
        request: rqp::Request,
        out: &mut rqp::Evaluation,
    ) -> Result<(), rqp::EvalError> {
        // Values and gradients come from the same pass with sensitivities when the solver
        // wants both; a trial point gets a value-only pass (a quarter of the cost), and a
        // later Gradients request a pass with sensitivities.
        let grad = request == rqp::Request::Gradients || out.gradients_wanted;
        if let Err(e) = self.sim.run(x, grad) {
            self.failures += 1;
            return Err(Box::new(e));
        }
        self.fill(x, self.sim.pass(), out, grad);
        Ok(())
    }

    fn evaluate_batch(
        &mut self,
        points: &[Vec<f64>],
        out: &mut [rqp::Evaluation],
    ) -> Vec<Result<(), rqp::EvalError>> {
        use rayon::prelude::*;
        let start = std::time::Instant::now();
        let threads = rayon::current_num_threads().clamp(1, points.len().max(1));
        while self.workers.len() < threads {
            self.workers.push(self.sim.clone());
        }
        let chunk = points.len().div_ceil(threads).max(1);
        let mut workers = std::mem::take(&mut self.workers);
        let this = &*self;
        let results: Vec<Result<(), rqp::EvalError>> = workers
            .par_iter_mut()
            .zip(points.par_chunks(chunk).zip(out.par_chunks_mut(chunk)))
            .flat_map_iter(|(sim, (xs, outs))| {
                xs.iter()
                    .zip(outs.iter_mut())
                    .map(|(x, e)| match sim.run(x, true) {
                        Ok(pass) => {
                            this.fill(x, pass, e, true);
                            e.gradients_filled = true;
                            Ok(())
                        }
                        Err(err) => Err(Box::new(err) as rqp::EvalError),
                    })
                    .collect::<Vec<_>>()
            })
            .collect();
        self.workers = workers;
        self.failures += results.iter().filter(|r| r.is_err()).count();
        self.batch_seconds += start.elapsed().as_secs_f64();
        self.batch_passes += points.len();
        results
    }

    fn fork(&self) -> Option<Box<dyn rqp::Problem + Send>> {
        // On one thread (a sweep's case) the trial steps stay one after the other.
        (rayon::current_num_threads() > 1)
            .then(|| Box::new(self.spare()) as Box<dyn rqp::Problem + Send>)
    }

    fn least_squares(&self) -> Option<rqp::LeastSquares> {
        Some(rqp::LeastSquares {
            row: 0,
            residuals: self.sim.steps + 1,
        })
    }

    fn restoration_fixed(&self, fixed: &mut [bool]) {
        // Restoration at the step's t_f: the knots alone restore the rows.
        fixed[0] = true;
    }
}

impl Drop for SlewProblem {
    fn drop(&mut self) {
        if self.is_spare {
            if let Ok(mut c) = self.spare_counts.lock() {
                c.add(&self.sim.counts());
            }
        }
    }
}
