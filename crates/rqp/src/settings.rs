//! Solver settings. Every default is stated once, in the field's doc comment, and set
//! once, in `impl Default for Settings`.
//!
//! Tolerances apply to the *scaled* problem (see [`Settings::auto_scale`]); with scaling
//! off (or when no scaling was needed) they apply to the user's problem as written.

/// The method of a solve.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Method {
    /// QP subproblems with a damped (Powell) BFGS approximation of the Hessian of the
    /// Lagrangian, an L1-merit line search, elastic mode (the default). Needs first
    /// derivatives only; iterates may be infeasible.
    #[default]
    Bfgs,
    /// Newton steps on the Hessian of the Lagrangian ([`HessianSource`]) through feasible
    /// iterates: the active rows' equality QP in null-space form with a
    /// Levenberg–Marquardt shift, then feasibility restoration ([`NewtonSettings`]).
    Newton,
}

/// Where the Newton method takes the Hessian of the Lagrangian from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum HessianSource {
    /// [`crate::Problem::hessian`] if the problem provides it, else
    /// [`crate::Problem::hessian_product`], else differences of the exact gradients (the
    /// default).
    #[default]
    Auto,
    /// [`crate::Problem::hessian`] only (a problem without it ends with
    /// [`crate::Status::EvaluationFailure`]).
    Exact,
    /// `n` products [`crate::Problem::hessian_product`] with the unit vectors.
    Products,
    /// Forward differences of the exact gradients, `n` evaluations per iteration
    /// through [`crate::Problem::evaluate_batch`] (counted in
    /// [`crate::Counts::hessian_evaluations`]).
    Differences,
}

/// When the Newton method takes a new Hessian of the Lagrangian from its
/// [`HessianSource`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum HessianRefresh {
    /// At every iteration (the default): Newton's method.
    #[default]
    EveryIteration,
    /// Held: the Hessian in use (the first one [`NewtonSettings::initial_hessian`], when
    /// given) is carried to the next iteration with a symmetric rank-one (SR1) update by
    /// the accepted step and the change of the Lagrangian's gradient (a quasi-Newton method
    /// seeded with a true Hessian), and taken afresh from the source once it has been
    /// carried `max_age` iterations. A rejected step grows the damping as with a fresh
    /// Hessian (the Hessian is not refreshed: on the minimum-time problem rejections come
    /// from the restoration, not from the model). For a problem solved again from a nearby
    /// optimum (a finer transcription, say), whose Hessian hardly differs, it saves the `n`
    /// evaluations of a difference Hessian on most iterations.
    Held {
        /// Iterations a Hessian is carried at most before it is taken afresh.
        max_age: usize,
    },
}

/// Settings of the Newton method ([`Method::Newton`]). Its convergence test uses
/// [`Settings::tol_stationarity`] (on the active rows' least-squares multipliers, relative
/// to `max(1, ||grad f||_inf)`) and [`Settings::tol_feasibility`] (the problem's own units).
#[derive(Debug, Clone, PartialEq)]
pub struct NewtonSettings {
    /// Where the Hessian comes from. Default [`HessianSource::Auto`].
    pub hessian: HessianSource,
    /// Difference step of the Hessian, `h_j = hessian_step * max(1, |x_j|)`. Default 1e-6.
    pub hessian_step: f64,
    /// Also converged when the reduced Hessian is positive definite and the undamped
    /// Newton step would lower `f` by less than this fraction of `|f|` (0: never). While
    /// the Hessian in use is still the seed ([`NewtonSettings::initial_hessian`], SR1
    /// updates included), such a gain is confirmed by a fresh Hessian first: a seed from
    /// elsewhere can predict almost no gain far from a stationary point. Default 0.
    pub gain_tolerance: f64,
    /// Stop as stalled when `f` fell by less than `gain_tolerance * |f|` over this many
    /// iterations (0: never). Default 20.
    pub stall_iterations: usize,
    /// With [`HessianRefresh::Held`]: a held Hessian under which `f` falls by less than
    /// `gain_tolerance * |f|` over this many iterations (at most `stall_iterations`) is let
    /// go at a feasible point, and the method goes on from there as Newton's method (a fresh
    /// Hessian at every iteration, the damping back at `initial_damping`, the stall window
    /// `stall_iterations` afresh) instead of stopping as stalled; near an optimum the SR1
    /// updates can drift from the Lagrangian's curvature so far that no step is
    /// restorable. 0: a held Hessian's stall ends the solve. Default 0.
    pub held_stall_iterations: usize,
    /// Initial Levenberg–Marquardt shift `nu` (relative to the largest eigenvalue of the
    /// reduced Hessian). It grows by 4 after a rejected step and falls by 3 after a step
    /// smaller than half the largest step limit (a rejected step at 0 starts it at 1e-8).
    /// Default 0: pure Newton steps first.
    pub initial_damping: f64,
    /// Inequalities with a slack `g_i` up to this plus [`Settings::tol_feasibility`] (the
    /// problem's units) are in the model, their slack used up by the step. Default 0 (the
    /// active ones only).
    pub active_slack: f64,
    /// An inequality in the model leaves it when its least-squares multiplier is negative
    /// and its slack exceeds this fraction of `|f|` (less the feasibility tolerance).
    /// Default 0 (whenever its multiplier is negative).
    pub inactive_slack: f64,
    /// Largest entry of a restoration step. Default 0.3.
    pub restoration_max_step: f64,
    /// Restoration steps allowed per restoration. Default 12.
    pub restoration_iterations: usize,
    /// When the problem can be copied ([`crate::Problem::fork`]), try the step a rejection
    /// would try next (at 4 ν) on a second thread while the current one is restored; the
    /// first accepted in the serial order is taken, so the iterates are those of trying
    /// them one after the other. Default true.
    pub speculative_trials: bool,
    /// When the Hessian is taken afresh. Default [`HessianRefresh::EveryIteration`].
    pub refresh: HessianRefresh,
    /// The Hessian of the Lagrangian of the first iteration (`n × n`, finite; symmetrized),
    /// e.g. [`crate::Solution::hessian`] of an earlier solve of a nearby problem, instead of
    /// one from the source. Default `None`.
    pub initial_hessian: Option<nalgebra::DMatrix<f64>>,
}

impl Default for NewtonSettings {
    fn default() -> Self {
        Self {
            hessian: HessianSource::Auto,
            hessian_step: 1e-6,
            gain_tolerance: 0.0,
            stall_iterations: 20,
            held_stall_iterations: 0,
            initial_damping: 0.0,
            active_slack: 0.0,
            inactive_slack: 0.0,
            restoration_max_step: 0.3,
            restoration_iterations: 12,
            speculative_trials: true,
            refresh: HessianRefresh::EveryIteration,
            initial_hessian: None,
        }
    }
}

impl NewtonSettings {
    /// The restoration of the Newton method: all rows, at most
    /// [`NewtonSettings::restoration_iterations`] steps of at most
    /// [`NewtonSettings::restoration_max_step`], the other fields at their defaults.
    pub fn restoration(&self) -> RestoreSettings {
        RestoreSettings {
            max_steps: self.restoration_iterations,
            max_step: self.restoration_max_step,
            ..RestoreSettings::default()
        }
    }
}

/// Which rows a restoration meets.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum RestoreRows {
    /// The equalities and the inequalities (the default).
    #[default]
    All,
    /// The equalities alone; the inequalities are left as they come (e.g. a least-squares
    /// row that the caller minimizes itself).
    Equalities,
}

/// Settings of one feasibility restoration ([`crate::Restoration`], and the Newton
/// method's through [`NewtonSettings::restoration`]). Feasible means: every equality
/// within [`Settings::tol_feasibility`] (the problem's units) and, with
/// [`RestoreRows::All`], every inequality at least `-tol_feasibility`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RestoreSettings {
    /// The rows to meet. Default [`RestoreRows::All`].
    pub rows: RestoreRows,
    /// Steps allowed. Default 12.
    pub max_steps: usize,
    /// Largest entry of a step (it is scaled down to this). Default 0.3.
    pub max_step: f64,
    /// Restoration ends when every equality is within `target * tol_feasibility` (and,
    /// with [`RestoreRows::All`], every inequality is `>= 0`): a margin below the
    /// feasibility tolerance, so that the next point stays feasible. Default 0.1.
    pub target: f64,
    /// The Jacobians are evaluated afresh after an accepted step that lowered the
    /// violation by less than the factor `1 / refresh` (and after a failed line search):
    /// 0 refreshes them after every step (Newton's method), 1 only after a failed line
    /// search (a chord method on value-only evaluations). Default 0.25.
    pub refresh: f64,
}

impl Default for RestoreSettings {
    fn default() -> Self {
        Self {
            rows: RestoreRows::All,
            max_steps: 12,
            max_step: 0.3,
            target: 0.1,
            refresh: 0.25,
        }
    }
}

impl RestoreSettings {
    /// Check every field; the error names the field, its value and what is accepted.
    pub fn validate(&self) -> Result<(), crate::SolveError> {
        let bad = |field: &'static str, value: f64, expected: &'static str| {
            Err(crate::SolveError::InvalidSetting {
                field,
                value,
                expected,
            })
        };
        if self.max_steps == 0 {
            return bad("restore.max_steps", 0.0, "an integer >= 1");
        }
        if !(self.max_step.is_finite() && self.max_step > 0.0) {
            return bad("restore.max_step", self.max_step, "a finite number > 0");
        }
        if !(self.target.is_finite() && self.target > 0.0 && self.target <= 1.0) {
            return bad("restore.target", self.target, "a number in (0, 1]");
        }
        if !(0.0..=1.0).contains(&self.refresh) {
            return bad("restore.refresh", self.refresh, "a number in [0, 1]");
        }
        Ok(())
    }
}

/// Settings of an RQP solve.
#[derive(Debug, Clone, PartialEq)]
pub struct Settings {
    /// The method. Default [`Method::Bfgs`].
    pub method: Method,
    /// Settings of [`Method::Newton`]. Default [`NewtonSettings::default`].
    pub newton: NewtonSettings,
    /// Maximum number of SQP iterations (QP subproblems solved at distinct iterates).
    /// Default 200.
    pub max_iterations: usize,
    /// Maximum number of `Values` evaluations (including line-search trials and failures).
    /// Default 2000.
    pub max_evaluations: usize,
    /// Stationarity tolerance: converged when
    /// `||grad f - J_c^T lambda - J_g^T mu - z||_inf <= tol_stationarity * max(1, ||grad f||_inf)`
    /// (scaled quantities, QP multipliers). Default 1e-8.
    pub tol_stationarity: f64,
    /// Feasibility tolerance: converged when `max(|c_i|, max(0, -g_i)) <= tol_feasibility`
    /// (scaled constraints). Default 1e-8.
    pub tol_feasibility: f64,
    /// Complementarity tolerance: converged when `max(mu_i * g_i, |z_j| * distance of x_j
    /// to its active bound) <= tol_complementarity` (scaled). Default 1e-8.
    pub tol_complementarity: f64,
    /// Scale the objective and each constraint at the starting point so that no gradient
    /// has an infinity norm above [`Settings::max_scaled_gradient`] (IPOPT's
    /// gradient-based scaling). Scale factors are at most 1. Default true.
    pub auto_scale: bool,
    /// Largest gradient infinity norm after automatic scaling. Default 100.
    pub max_scaled_gradient: f64,
    /// Armijo constant of the merit-function line search: a step `alpha` is accepted when
    /// `phi(x + alpha d) <= phi(x) + armijo * alpha * Dphi(x; d)`. Default 1e-4.
    pub armijo: f64,
    /// Smallest backtracking factor per line-search trial (the quadratic-interpolation
    /// step is clipped to `[min_backtrack, 0.5]` times the current step). Default 0.1.
    pub min_backtrack: f64,
    /// Backtracking factor after a failed (error or non-finite) evaluation. Default 0.25.
    pub failure_backtrack: f64,
    /// Smallest step length `alpha` tried before the line search gives up (the Hessian
    /// approximation is then reset once; a second failure ends with `Stalled`). Default 1e-10.
    pub min_step: f64,
    /// Powell damping threshold of the BFGS update: `y` is damped towards `B s` when
    /// `s^T y < bfgs_damping * s^T B s`. Default 0.2.
    pub bfgs_damping: f64,
    /// Smallest penalty weight of the merit function
    /// `phi = f + sum_i nu_i |c_i| + sum_i nu_i max(0, -g_i)`. Each weight follows its
    /// multiplier by Powell's rule `nu_i <- max(m |lambda_i|, (nu_i + m |lambda_i|) / 2)`
    /// (`m` = [`Settings::penalty_margin`]) and never drops below this. Default 0.01.
    pub min_penalty: f64,
    /// Factor `m` on the multipliers in the penalty update. Default 1.0.
    pub penalty_margin: f64,
    /// Initial weight of the elastic variables when the linearized constraints are
    /// inconsistent (elastic mode). Default 100.
    pub elastic_weight: f64,
    /// Largest elastic weight; elastic mode multiplies the weight by 10 up to this value
    /// before it declares the problem locally infeasible. Default 1e8.
    pub max_elastic_weight: f64,
    /// A QP whose multipliers exceed this (scaled problem) is taken as a sign of nearly
    /// inconsistent linearized constraints and re-solved in elastic mode; a feasible end
    /// with multipliers beyond it is [`crate::Status::UnboundedMultipliers`]. Default 1e6.
    pub elastic_multiplier_limit: f64,
    /// Try a second-order correction (one more QP with shifted constraint values) when the
    /// full step is rejected by the merit function (avoids the Maratos effect). Default true.
    pub second_order_correction: bool,
    /// Stop with `Stalled` after this many consecutive iterations whose steps change
    /// neither `x` (relative 1e-14) nor the merit function (relative 1e-14). Default 5.
    pub stall_iterations: usize,
    /// Maximum number of active-set changes in one QP subproblem. Default 1000.
    pub qp_max_iterations: usize,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            method: Method::Bfgs,
            newton: NewtonSettings::default(),
            max_iterations: 200,
            max_evaluations: 2000,
            tol_stationarity: 1e-8,
            tol_feasibility: 1e-8,
            tol_complementarity: 1e-8,
            auto_scale: true,
            max_scaled_gradient: 100.0,
            armijo: 1e-4,
            min_backtrack: 0.1,
            failure_backtrack: 0.25,
            min_step: 1e-10,
            bfgs_damping: 0.2,
            min_penalty: 0.01,
            penalty_margin: 1.0,
            elastic_weight: 100.0,
            max_elastic_weight: 1e8,
            elastic_multiplier_limit: 1e6,
            second_order_correction: true,
            stall_iterations: 5,
            qp_max_iterations: 1000,
        }
    }
}

impl Settings {
    /// Check every field; the error names the field, its value and what is accepted.
    pub fn validate(&self) -> Result<(), crate::SolveError> {
        let bad = |field: &'static str, value: f64, expected: &'static str| {
            Err(crate::SolveError::InvalidSetting {
                field,
                value,
                expected,
            })
        };
        let pos = [
            ("tol_stationarity", self.tol_stationarity),
            ("tol_feasibility", self.tol_feasibility),
            ("tol_complementarity", self.tol_complementarity),
            ("max_scaled_gradient", self.max_scaled_gradient),
            ("min_step", self.min_step),
            ("min_penalty", self.min_penalty),
            ("elastic_weight", self.elastic_weight),
            ("elastic_multiplier_limit", self.elastic_multiplier_limit),
            ("newton.hessian_step", self.newton.hessian_step),
            (
                "newton.restoration_max_step",
                self.newton.restoration_max_step,
            ),
        ];
        for (field, v) in pos {
            if !(v.is_finite() && v > 0.0) {
                return bad(field, v, "a finite number > 0");
            }
        }
        let unit = [
            ("armijo", self.armijo),
            ("min_backtrack", self.min_backtrack),
            ("failure_backtrack", self.failure_backtrack),
            ("bfgs_damping", self.bfgs_damping),
        ];
        for (field, v) in unit {
            if !(v > 0.0 && v < 1.0) {
                return bad(field, v, "a number in (0, 1)");
            }
        }
        if !(self.penalty_margin >= 1.0 && self.penalty_margin.is_finite()) {
            return bad(
                "penalty_margin",
                self.penalty_margin,
                "a finite number >= 1",
            );
        }
        if !(self.max_elastic_weight >= self.elastic_weight && self.max_elastic_weight.is_finite())
        {
            return bad(
                "max_elastic_weight",
                self.max_elastic_weight,
                "a finite number >= elastic_weight",
            );
        }
        for (field, v) in [
            ("newton.gain_tolerance", self.newton.gain_tolerance),
            ("newton.initial_damping", self.newton.initial_damping),
            ("newton.inactive_slack", self.newton.inactive_slack),
            (
                "newton.active_slack",
                self.newton.active_slack.min(f64::MAX),
            ),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return bad(field, v, "a finite number >= 0");
            }
        }
        if let Some(h) = &self.newton.initial_hessian {
            if let Some(v) = h.iter().find(|v| !v.is_finite()) {
                return bad("newton.initial_hessian", *v, "finite entries");
            }
        }
        if let HessianRefresh::Held { max_age: 0 } = self.newton.refresh {
            return bad("newton.refresh.max_age", 0.0, "an integer >= 1");
        }
        for (field, v) in [
            (
                "newton.restoration_iterations",
                self.newton.restoration_iterations,
            ),
            ("max_iterations", self.max_iterations),
            ("max_evaluations", self.max_evaluations),
            ("stall_iterations", self.stall_iterations),
            ("qp_max_iterations", self.qp_max_iterations),
        ] {
            if v == 0 {
                return bad(field, 0.0, "an integer >= 1");
            }
        }
        Ok(())
    }
}
