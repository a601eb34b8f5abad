//! The result of [`super::optimize`] and its JSON summaries.

use super::homotopy::InnerSolve;
use super::rest::RestCondition;
use super::verify::ModeRing;
use super::PlanStatus;
use crate::trajectory::Trajectory;

#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct WorkCounts {
    /// Simulations of the N Newmark steps (each with sensitivities during the solve).
    pub simulations: usize,
    pub sensitivity_passes: usize,
    pub newton_iterations: usize,
    pub solver_iterations: usize,
    pub qp_solves: usize,
    pub failed_evaluations: usize,
    /// Simulations with sensitivities for the Newton method's Hessian (on all threads).
    pub hessian_passes: usize,
    /// Simulations for the speculative trial steps on the second thread, and their time
    /// (beside the main thread's), s.
    pub speculative_simulations: usize,
    pub speculative_seconds: f64,
    /// Wall time in the Newmark steps and in the sensitivity recursion (outside the
    /// Hessian), in the Hessian's parallel passes, and the rest (solvers, set-up, waits
    /// for a speculative trial), s.
    pub simulation_seconds: f64,
    pub sensitivity_seconds: f64,
    pub hessian_seconds: f64,
    pub solver_seconds: f64,
}

/// One transcription solved by [`super::optimize`]: its step count and cutoff, and what
/// its optimum did in the replay.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Level {
    pub steps: usize,
    pub cutoff_hz: f64,
    pub t_f: f64,
    pub status: String,
    pub iterations: usize,
    /// Wall time of this level's solve, s.
    pub solve_seconds: f64,
    pub replay_final_tip_error_m: f64,
    pub replay_residual_vibration_m: f64,
    pub replay_path_rms_m: f64,
    /// The transcription carried the defect corrections of the level before.
    pub corrected: bool,
    /// This level's work (the result's `work` is the sum over the levels and the warm
    /// starts of levels that could not be started).
    pub work: WorkCounts,
}

impl WorkCounts {
    /// Add another solve's counts.
    pub fn add(&mut self, o: &WorkCounts) {
        self.simulations += o.simulations;
        self.sensitivity_passes += o.sensitivity_passes;
        self.newton_iterations += o.newton_iterations;
        self.solver_iterations += o.solver_iterations;
        self.qp_solves += o.qp_solves;
        self.failed_evaluations += o.failed_evaluations;
        self.hessian_passes += o.hessian_passes;
        self.speculative_simulations += o.speculative_simulations;
        self.speculative_seconds += o.speculative_seconds;
        self.simulation_seconds += o.simulation_seconds;
        self.sensitivity_seconds += o.sensitivity_seconds;
        self.hessian_seconds += o.hessian_seconds;
        self.solver_seconds += o.solver_seconds;
    }
}

/// Numbers describing the optimum's shape (to set beside the paper's Figs. 3–6).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Shape {
    /// Fraction of [0, t_f] with |τ_1| ≥ 0.99 τ_1,max.
    pub hub_saturation_fraction: f64,
    /// Times at which τ_1 changes sign, s.
    pub hub_switch_times: Vec<f64>,
    /// Fraction of [0, t_f] with |τ_2| ≥ 0.1 τ_2,max.
    pub elbow_active_fraction: f64,
    /// Times at which τ_2 changes sign, s.
    pub elbow_switch_times: Vec<f64>,
    /// Range of q_2 over the maneuver, degrees.
    pub q2_min_deg: f64,
    pub q2_max_deg: f64,
    /// R² of a versine fit q_2 ≈ q_2(0) + c (1 − cos 2πt/t_f) over [0, t_f].
    pub q2_versine_r2: f64,
}

/// One iteration of the solve, for the convergence figure (`optimize.json`'s `history`).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct HistoryEntry {
    /// The iteration's number in its phase: the continuation's fixed-t_f solves from 1,
    /// the solvers' iterations from 0 (their starting point).
    pub iteration: usize,
    /// "continuation", "newton" or "quasi_newton".
    pub phase: &'static str,
    /// Final time of the iterate, s.
    pub t_f: f64,
    /// Constraint violation: the continuation's largest scaled terminal row, the solvers'
    /// `max(|c_i|, max(0, -g_i))`.
    pub violation: f64,
    /// The solvers' scaled stationarity residual (NaN, `null` in JSON, for the
    /// continuation and a solver's iteration 0).
    pub optimality: f64,
    /// Infinity norm of the solver's step (NaN for the continuation).
    pub step: f64,
    /// The Newton method: the decrease of t_f its undamped step predicted, s (its
    /// convergence test; NaN otherwise).
    pub gain: f64,
}

/// The result of [`super::optimize`].
#[derive(Debug, Clone)]
pub struct OptimizeResult {
    /// How the solve ended: converged, feasible (the trajectory is usable: e.g. the solve
    /// stopped at its iteration limit while still improving t_f) or infeasible, and why.
    pub status: PlanStatus,
    /// The Newton method's status and its iterations (accepted steps).
    pub newton_status: Option<rqp::Status>,
    pub newton_iterations: usize,
    pub rest: RestCondition,
    /// Final time, s.
    pub t_f: f64,
    /// Rigid-arm time-optimal bound along the line, s.
    pub rigid_bound_t_f: f64,
    /// Decision vector (t_f, free α knots of joint 1, of joint 2).
    pub x: Vec<f64>,
    /// Full knot vectors of α_1, α_2 (ends included), rad.
    pub knots: [Vec<f64>; 2],
    /// Iterations over all phases: Gauss–Newton iterations of the continuation, SQP and RQP
    /// iterations.
    pub iterations: usize,
    pub solve_seconds: f64,
    /// The work over all levels, and over warm starts that failed.
    pub work: WorkCounts,
    /// Distance of the tip from B at t_f, m.
    pub final_tip_error_m: f64,
    pub final_joint_rates: [f64; 2],
    pub final_joint_accels: [f64; 2],
    /// RMS and max perpendicular tip distance from the line over [0, t_f], m.
    pub path_rms_m: f64,
    pub path_max_m: f64,
    /// Max tip distance from B over the vibration window after t_f, zero torque, m.
    pub residual_vibration_m: f64,
    /// The same figures from the replay in continuous time ([`super::verify`]): the
    /// torques of Eq. (2) on the design model at a converged step, zero torque after t_f.
    pub replay_final_tip_error_m: f64,
    pub replay_residual_vibration_m: f64,
    pub replay_path_rms_m: f64,
    pub replay_path_max_m: f64,
    pub replay_final_joint_rates: [f64; 2],
    /// The replay's step, s, its estimated error (tip history, m) and the integration
    /// steps its step rule took.
    pub replay_step_s: f64,
    pub replay_error_estimate_m: f64,
    pub replay_steps: usize,
    /// The rows of the replay's acceptance test that fail (empty: the replay holds).
    pub replay_failures: Vec<String>,
    /// The replay's state at t_f projected on the design modes at B (rigid modes first).
    pub replay_modes: Vec<ModeRing>,
    /// The transcriptions solved in turn (steps, rest modes), the last one reported.
    pub levels: Vec<Level>,
    /// The progress callback stopped the solve.
    pub stopped: bool,
    /// Every constraint row at the optimum: name and value (equalities: residual;
    /// the path row: g ≥ 0 scaled as in [`super::problem`]).
    pub constraints: Vec<(String, f64)>,
    /// Human-readable list of violated rows at the solver tolerance.
    pub violations: Vec<String>,
    /// Frequencies of the flexible modes the modal rest condition constrains, Hz.
    pub constrained_modes_hz: Vec<f64>,
    /// The continuation's fixed-t_f solves, in order.
    pub search: Vec<InnerSolve>,
    /// The continuation's final bracket on t_f, s.
    pub search_bracket: [f64; 2],
    /// The quasi-Newton solve from the Newton method's point (only when that did not
    /// converge): status (`None`: not run) and iterations.
    pub rqp_status: Option<rqp::Status>,
    pub rqp_iterations: usize,
    pub shape: Shape,
    /// Every iteration of every phase, in order (continuation, Newton, quasi-Newton).
    pub history: Vec<HistoryEntry>,
    /// The optimal motion at the output rate (re-simulated; zero torque after t_f up to the
    /// next sample).
    pub trajectory: Trajectory,
}

impl OptimizeResult {
    /// The JSON summary of `flexslew optimize --json` (and `optimize.json`).
    pub fn summary_json(&self) -> serde_json::Value {
        serde_json::json!({
            "converged": self.status.converged(),
            "feasible": self.status.feasible(),
            "status": self.status.name(),
            "reason": self.status.reason(),
            "newton_status": status_name(&self.newton_status),
            "newton_iterations": self.newton_iterations,
            "rest": self.rest.name(),
            "t_f": self.t_f,
            "rigid_bound_t_f": self.rigid_bound_t_f,
            "iterations": self.iterations,
            "solve_seconds": self.solve_seconds,
            "final_tip_error_m": self.final_tip_error_m,
            "final_joint_rates": self.final_joint_rates,
            "final_joint_accels": self.final_joint_accels,
            "path_rms_m": self.path_rms_m,
            "path_max_m": self.path_max_m,
            "residual_vibration_m": self.residual_vibration_m,
            "replay_final_tip_error_m": self.replay_final_tip_error_m,
            "replay_residual_vibration_m": self.replay_residual_vibration_m,
            "replay_path_rms_m": self.replay_path_rms_m,
            "replay_path_max_m": self.replay_path_max_m,
            "replay_final_joint_rates": self.replay_final_joint_rates,
            "replay_step_s": self.replay_step_s,
            "replay_error_estimate_m": self.replay_error_estimate_m,
            "replay_steps": self.replay_steps,
            "replay_holds": self.replay_failures.is_empty(),
            "replay_failures": self.replay_failures,
            "replay_modes": self.replay_modes,
            "levels": self.levels,
            "steps": self.levels.last().map(|l| l.steps),
            "constrained_modes_hz": self.constrained_modes_hz,
            "constraints": self.constraints.iter().map(|(n, v)| serde_json::json!({"name": n, "value": v})).collect::<Vec<_>>(),
            "violations": self.violations,
            "shape": self.shape,
            "work": self.work,
            "search": self.search,
            "search_bracket_s": self.search_bracket,
            "rqp_status": status_name(&self.rqp_status),
            "rqp_iterations": self.rqp_iterations,
            "history": self.history,
        })
    }

    /// The decision vector as JSON: t_f, the full knot vectors, and x.
    pub fn decision_json(&self) -> serde_json::Value {
        serde_json::json!({
            "t_f": self.t_f,
            "knots_hub": self.knots[0],
            "knots_elbow": self.knots[1],
            "x": self.x,
        })
    }
}

/// A solver status as a word (`"skipped"` when the solver did not run).
fn status_name(s: &Option<rqp::Status>) -> String {
    match s {
        None => "skipped".into(),
        Some(rqp::Status::EvaluationFailure(msg)) => format!("EvaluationFailure: {msg}"),
        Some(s) => format!("{s:?}"),
    }
}
