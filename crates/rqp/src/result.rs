//! What a solve returns: the best point, its multipliers, residuals, counts and a status.

/// How a solve ended. In every case [`Solution::x`] is the best point found (the last
/// iterate when converged; otherwise the feasible point of lowest objective, or the point
/// of least constraint violation if none was feasible).
#[derive(Debug, Clone, PartialEq)]
pub enum Status {
    /// First-order KKT conditions hold within the tolerances of [`crate::Settings`].
    Converged,
    /// The iterates converged to a stationary point of the constraint violation that is
    /// not feasible in the problem's own units: the constraints cannot be met near here.
    LocallyInfeasible,
    /// [`crate::Settings::max_iterations`] was reached.
    IterationLimit,
    /// [`crate::Settings::max_evaluations`] was reached.
    EvaluationLimit,
    /// The point is feasible (in the problem's own units) but the multipliers grow without
    /// bound: the constraint gradients are (nearly) dependent at the solution, so no KKT
    /// point with finite multipliers exists near here (a degenerate problem).
    UnboundedMultipliers,
    /// Evaluations kept failing (error or non-finite value) and the line search could not
    /// back off to a point where they succeed. Carries the last error message.
    EvaluationFailure(String),
    /// No further progress: the line search failed even after a Hessian reset, or the
    /// iterates stopped moving without meeting the KKT tolerances.
    Stalled,
    /// The observer asked to stop.
    UserStop,
}

/// First-order optimality residuals, in the user's (unscaled) units.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct KktResidual {
    /// `||grad f - J_c^T lambda - J_g^T mu - z||_inf`.
    pub stationarity: f64,
    /// `max(|c_i|, max(0, -g_i))` (bounds always hold exactly).
    pub feasibility: f64,
    /// `max(|mu_i g_i|, |z_j| * distance of x_j to the bound z_j acts on)`.
    pub complementarity: f64,
}

/// Work counters.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Counts {
    /// `Request::Values` calls (successful or not).
    pub values: usize,
    /// `Request::Gradients` calls (not counting gradients filled during `Values`).
    pub gradients: usize,
    /// Evaluations that failed (error or non-finite output).
    pub failures: usize,
    /// QP subproblems solved.
    pub qp_solves: usize,
    /// Active-set changes summed over all QP subproblems.
    pub qp_iterations: usize,
    /// Times the Hessian approximation was reset.
    pub hessian_resets: usize,
    /// Iterations that used elastic mode.
    pub elastic_iterations: usize,
    /// Newton method: evaluations (values and derivatives) for difference Hessians, or
    /// Hessian calls.
    pub hessian_evaluations: usize,
    /// Newton method: restoration steps taken.
    pub restoration_steps: usize,
    /// Newton method: Hessians taken from the source (difference Hessians count once
    /// here and `n` times in `hessian_evaluations`).
    pub hessians: usize,
    /// Newton method: models built on a held Hessian ([`crate::HessianRefresh`], the
    /// initial one included).
    pub held_hessians: usize,
    /// Newton method: evaluations of speculative trial steps that were not needed
    /// ([`crate::NewtonSettings::speculative_trials`]; those that were are counted above,
    /// as the serial method would). Depends on the threads' timing.
    pub speculative_evaluations: usize,
}

impl Counts {
    /// Add the evaluations (values, gradients, failures) of `other`.
    pub(crate) fn add_evaluations(&mut self, other: &Counts) {
        self.values += other.values;
        self.gradients += other.gradients;
        self.failures += other.failures;
    }
}

/// The result of a solve.
#[derive(Debug, Clone, PartialEq)]
pub struct Solution {
    /// How the solve ended.
    pub status: Status,
    /// Best point found (see [`Status`]), within the bounds.
    pub x: Vec<f64>,
    /// Objective at `x`.
    pub f: f64,
    /// Equality constraint values `c(x)`.
    pub c: Vec<f64>,
    /// Inequality constraint values `g(x)` (feasible when `>= 0`).
    pub g: Vec<f64>,
    /// Multipliers of `c(x) = 0` (Lagrangian `f - lambda^T c - mu^T g - z^T x`), from the
    /// QP solved at `x`. After elastic iterations (e.g. `LocallyInfeasible`) they are the
    /// elastic QP's, bounded by the elastic weight, not estimates of true multipliers.
    pub lambda: Vec<f64>,
    /// Multipliers of `g(x) >= 0`, all `>= 0`.
    pub mu: Vec<f64>,
    /// Bound multipliers: `z_j > 0` on an active lower bound, `z_j < 0` on an active upper one.
    pub z: Vec<f64>,
    /// SQP iterations performed.
    pub iterations: usize,
    /// Evaluation and QP counters.
    pub counts: Counts,
    /// `max(|c_i|, max(0, -g_i))` at `x` (same as `kkt.feasibility`).
    pub constraint_violation: f64,
    /// KKT residuals at `x` with the returned multipliers.
    pub kkt: KktResidual,
    /// Newton method: the Hessian of the Lagrangian of the last iteration (of the problem
    /// as written: its own multipliers), to seed a
    /// later solve ([`crate::NewtonSettings::initial_hessian`]); `None` for the BFGS method
    /// or when no Hessian was formed.
    pub hessian: Option<nalgebra::DMatrix<f64>>,
}

/// One violated constraint, as listed by [`Solution::violations`].
#[derive(Debug, Clone, PartialEq)]
pub struct Violation {
    /// `"c"` (equality) or `"g"` (inequality).
    pub kind: &'static str,
    /// Row index.
    pub index: usize,
    /// The constraint value (`c_i`, or `g_i < 0`).
    pub value: f64,
}

impl Solution {
    /// Whether the status is [`Status::Converged`].
    pub fn converged(&self) -> bool {
        self.status == Status::Converged
    }

    /// Constraints violated by more than `tol`, largest first.
    pub fn violations(&self, tol: f64) -> Vec<Violation> {
        let mut v: Vec<Violation> =
            self.c
                .iter()
                .enumerate()
                .filter(|(_, c)| c.abs() > tol)
                .map(|(index, &value)| Violation {
                    kind: "c",
                    index,
                    value,
                })
                .chain(self.g.iter().enumerate().filter(|(_, g)| **g < -tol).map(
                    |(index, &value)| Violation {
                        kind: "g",
                        index,
                        value,
                    },
                ))
                .collect();
        v.sort_by(|a, b| b.value.abs().total_cmp(&a.value.abs()));
        v
    }
}
