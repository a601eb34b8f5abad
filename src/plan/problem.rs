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
use super::sim::{Pass, Simulator};
use nalgebra::DMatrix;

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
    /// Largest change of a knot per iteration, rad.
    pub knot_step: f64,
    /// Evaluations that failed (simulation errors).
    pub failures: usize,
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

    /// Fill values (and, with `grad`, Jacobians) from a pass at x.
    fn fill(&self, x: &[f64], pass: &Pass, out: &mut rqp::Evaluation, grad: bool) {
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

    fn evaluate(
        &mut self,
        x: &[f64],
        _request: rqp::Request,
        out: &mut rqp::Evaluation,
    ) -> Result<(), rqp::EvalError> {
        // Values and gradients come from the same pass; a Gradients request (only if the
        // solver ignores `gradients_filled`) recomputes both.
        match self.sim.run(x, true) {
            Ok(_) => {}
            Err(e) => {
                self.failures += 1;
                return Err(Box::new(e));
            }
        }
        self.fill(x, self.sim.pass(), out, true);
        Ok(())
    }
}
