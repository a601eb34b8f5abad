//! The QP subproblem of one SQP iteration, in the scaled problem:
//!
//! ```text
//!     min_d  grad f^T d + 1/2 d^T B d
//!     s.t.   c + J_c d = 0,   g + J_g d >= 0,   max(l - x, -D) <= d <= min(u - x, D)
//! ```
//!
//! (`D` the per-variable step limits), and its elastic form for inconsistent
//! linearizations (Fletcher's Sl1QP / SNOPT's elastic mode), always feasible:
//!
//! ```text
//!     min  grad f^T d + 1/2 d^T B d + rho (sum v + sum w + sum t) + delta/2 |(v, w, t)|^2
//!     s.t. c + J_c d = v - w,   g + J_g d + t >= 0,   v, w, t >= 0,   box on d
//! ```
//!
//! `delta` (1e-4 times the largest diagonal of `B`) makes the Hessian positive definite
//! as the dual active-set method requires; it changes the multipliers by `delta * v`.

use crate::problem::Evaluation;
use crate::qp::{Constraint, QpData, QpError, QpSolution, QpSolver};
use nalgebra::DMatrix;

/// Reusable buffers for the QP subproblems.
pub(crate) struct Subproblem {
    pub qp: QpSolver,
    pub lower_d: Vec<f64>,
    pub upper_d: Vec<f64>,
    b_eq: Vec<f64>,
    b_in: Vec<f64>,
    /// Active set of the last normal QP (warm start).
    pub warm: Vec<Constraint>,
}

impl Subproblem {
    pub fn new(n: usize, qp_max_iterations: usize) -> Self {
        let mut qp = QpSolver::new();
        qp.max_iterations = qp_max_iterations;
        Self {
            qp,
            lower_d: vec![0.0; n],
            upper_d: vec![0.0; n],
            b_eq: Vec::new(),
            b_in: Vec::new(),
            warm: Vec::new(),
        }
    }

    /// Box on the step at `x`.
    pub fn set_box(&mut self, x: &[f64], lower: &[f64], upper: &[f64], max_step: &[f64]) {
        for j in 0..x.len() {
            self.lower_d[j] = (lower[j] - x[j]).max(-max_step[j]).min(0.0);
            self.upper_d[j] = (upper[j] - x[j]).min(max_step[j]).max(0.0);
        }
    }

    /// The normal QP with constraint constants `c0`, `g0` (the values at `x`, or shifted
    /// ones for a second-order correction); derivatives from `e`.
    pub fn solve(
        &mut self,
        b: &DMatrix<f64>,
        e: &Evaluation,
        c0: &[f64],
        g0: &[f64],
    ) -> Result<QpSolution, QpError> {
        self.b_eq.clear();
        self.b_eq.extend(c0.iter().map(|v| -v));
        self.b_in.clear();
        self.b_in.extend(g0.iter().map(|v| -v));
        let data = QpData {
            h: b,
            q: &e.grad_f,
            a_eq: &e.jac_c,
            b_eq: &self.b_eq,
            a_in: &e.jac_g,
            b_in: &self.b_in,
            lower: &self.lower_d,
            upper: &self.upper_d,
        };
        let sol = self.qp.solve(&data, &self.warm)?;
        self.warm.clone_from(&sol.active);
        Ok(sol)
    }

    /// The elastic QP with weight `rho`; the returned solution is cut back to `d` and the
    /// multipliers of the original rows and bounds.
    pub fn solve_elastic(
        &mut self,
        b: &DMatrix<f64>,
        e: &Evaluation,
        rho: f64,
    ) -> Result<QpSolution, QpError> {
        let n = e.grad_f.len();
        let me = e.c.len();
        let mi = e.g.len();
        let ne = n + 2 * me + mi;
        let bmax = b.diagonal().iter().fold(0.0f64, |a, v| a.max(*v));
        let delta = 1e-4 * bmax.max(1e-8);
        let mut h = DMatrix::zeros(ne, ne);
        h.view_mut((0, 0), (n, n)).copy_from(b);
        for k in n..ne {
            h[(k, k)] = delta;
        }
        let mut q = vec![rho; ne];
        q[..n].copy_from_slice(&e.grad_f);
        let mut a_eq = DMatrix::zeros(me, ne);
        a_eq.view_mut((0, 0), (me, n)).copy_from(&e.jac_c);
        for i in 0..me {
            a_eq[(i, n + i)] = -1.0;
            a_eq[(i, n + me + i)] = 1.0;
        }
        let mut a_in = DMatrix::zeros(mi, ne);
        a_in.view_mut((0, 0), (mi, n)).copy_from(&e.jac_g);
        for i in 0..mi {
            a_in[(i, n + 2 * me + i)] = 1.0;
        }
        let b_eq: Vec<f64> = e.c.iter().map(|v| -v).collect();
        let b_in: Vec<f64> = e.g.iter().map(|v| -v).collect();
        let mut lower = vec![0.0; ne];
        let mut upper = vec![f64::INFINITY; ne];
        lower[..n].copy_from_slice(&self.lower_d);
        upper[..n].copy_from_slice(&self.upper_d);
        let data = QpData {
            h: &h,
            q: &q,
            a_eq: &a_eq,
            b_eq: &b_eq,
            a_in: &a_in,
            b_in: &b_in,
            lower: &lower,
            upper: &upper,
        };
        let warm: Vec<Constraint> = self
            .warm
            .iter()
            .copied()
            .filter(|c| !matches!(c, Constraint::Eq(_)))
            .collect();
        let mut sol = self.qp.solve(&data, &warm)?;
        sol.x.truncate(n);
        sol.z.truncate(n);
        sol.active.retain(|c| match c {
            Constraint::Lower(j) | Constraint::Upper(j) => *j < n,
            _ => true,
        });
        Ok(sol)
    }
}
