//! Minimum-time straight-line trajectories (Eq. 2, 3; formulation: `docs/minimum-time.md`).
//!
//! Controls τ_i = τ_i,max sin α_i(σ) (Eq. 2), α_i on a knot grid in normalized time
//! σ = t/t_f; decision vector x = (t_f, free knots); N fixed Newmark steps of Eq. (1) over
//! [0, t_f]; minimize t_f subject to the final tip at B, rest at t_f (modal by default) and
//! ∫ d² dt ≤ ε (Eq. 3), solved by recursive (sequential) quadratic programming with exact
//! gradients from forward sensitivities. The start comes from the rigid-arm time-optimal
//! solution along the line; a continuation in t_f finds a feasible point ([`homotopy`]), the
//! Newton method of [`rqp`] (Hessian of the Lagrangian by differences of the exact
//! gradients, every iterate feasible) descends from it to a KKT point, and the quasi-Newton
//! method of [`rqp`] takes over when it does not converge. The planner only states the
//! problem ([`problem`]); every solver iteration is [`rqp`]'s.
//!
//! - [`controls`]: Eq. (2) on the knot grid;
//! - [`rigid`]: the rigid two-link arm and inverse kinematics of the undeformed arm;
//! - [`topp`]: the rigid-arm time-optimal bound along the line and the initial guess;
//! - [`sim`]: the transcription (Newmark steps) and its forward sensitivities;
//! - [`rest`]: the rest conditions at t_f;
//! - [`problem`]: Eq. (3) as an [`rqp::Problem`];
//! - [`homotopy`]: fixed-t_f least squares and the continuation in t_f;
//! - [`solve`]: [`optimize`], the driver, and its result;
//! - [`output`]: 1 kHz trajectory, residual vibration;
//! - [`result`]: the result and its JSON summary;
//! - [`verify`]: the replay in continuous time that judges every optimum.
//!
//! ```no_run
//! use flexslew::plan::{optimize, OptimizeSettings};
//! let robot = flexslew::Robot::sandia();
//! let result = optimize(&robot, &OptimizeSettings::default(), &mut |_| rqp::Action::Continue).unwrap();
//! println!("t_f = {:.4} s (rigid bound {:.4} s)", result.t_f, result.rigid_bound_t_f);
//! ```

pub mod controls;
pub mod homotopy;
pub mod output;
pub mod problem;
mod refine;
pub mod rest;
pub mod result;
pub mod rigid;
pub mod sim;
pub mod solve;
pub mod topp;
pub mod verify;

#[cfg(test)]
mod tests;

pub use crate::fem::inverse_kinematics;
pub use controls::{Controls, Interpolation};
pub use homotopy::{InnerSolve, SearchOutcome, SearchSettings};
pub use problem::{PathTolerance, SlewProblem};
pub use rest::{RestCondition, RestRows};
pub use result::{HistoryEntry, Level, OptimizeResult, Shape, WorkCounts};
pub use rigid::RigidArm;
pub use sim::{Defect, Layout, Pass, SimCounts, SimError, Simulator};
pub use solve::{optimize, optimize_from, Phase, Progress};
pub use topp::{time_optimal, RigidOptimum, ToppError};
pub use verify::{ModeRing, Replay, VerifySettings};

use crate::dynamics::NewmarkSettings;

/// Settings of the Newton phase ([`rqp::Method::Newton`] on Eq. (3), part of
/// [`OptimizeSettings`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SqpSettings {
    /// Iterations allowed. Default 150.
    pub max_iterations: usize,
    /// Converged at a feasible point when ‖∇t_f − Aᵀ y‖∞ (the rows scaled to unit gradient
    /// at the start) and the path row's complementarity y_g·g are below this. Default 1e-6.
    pub optimality_tolerance: f64,
    /// Or when the reduced Hessian is positive definite and the undamped Newton step would
    /// lower t_f by less than this fraction of t_f (the local quadratic model's estimate of
    /// the gain left). Default 5e-5.
    pub gain_tolerance: f64,
    /// Iterations over which t_f must fall by the gain tolerance, else the Newton method
    /// stops as stalled. Default 20.
    pub stall_iterations: usize,
    /// A stall (with fresh Hessians) at a feasible point whose last step's undamped Newton
    /// step predicted less than this fraction of t_f is convergence to an acceptable level,
    /// as the reason then says: t_f fell by less than the gain tolerance over the stall
    /// window while the local model still promised a little more (on the reverse line
    /// 2e-5 × t_f, on the line near the workspace edge 1.9e-4 × t_f, its steps realizing
    /// 1e-7 s each). Default 5e-4.
    pub acceptable_gain: f64,
    /// Difference step of the Hessian, relative to max(1, |x_j|). Default 1e-6.
    pub hessian_step: f64,
    /// Largest change of a knot per step, rad. Default 0.3.
    pub max_knot_step: f64,
    /// Largest relative change of t_f per step. Default 0.02.
    pub max_time_step: f64,
    /// Initial Levenberg–Marquardt shift of the reduced Hessian. Default 1e-4.
    pub initial_damping: f64,
    /// The path row leaves the model when its multiplier is negative and its slack exceeds
    /// this fraction of t_f. Default 0.05.
    pub inactive_slack: f64,
    /// Restoration steps per trial point. Default 12.
    pub restoration_iterations: usize,
    /// When the Hessian of the Lagrangian is taken afresh from differences. Default
    /// [`rqp::HessianRefresh::Held`] with `max_age` 8: carried with SR1 updates and taken
    /// afresh every 8 iterations (from a warm start the first one is the last level's); a
    /// held Hessian under which t_f falls by less than the gain tolerance over 8
    /// iterations is let go, and the Newton method goes on with a fresh one at every
    /// iteration. [`rqp::HessianRefresh::EveryIteration`]: Newton's method throughout.
    pub hessian_refresh: rqp::HessianRefresh,
}

impl Default for SqpSettings {
    fn default() -> Self {
        SqpSettings {
            max_iterations: 150,
            optimality_tolerance: 1e-6,
            gain_tolerance: 5e-5,
            stall_iterations: 20,
            acceptable_gain: 5e-4,
            hessian_step: 1e-6,
            max_knot_step: 0.3,
            max_time_step: 0.02,
            initial_damping: 1e-4,
            inactive_slack: 0.05,
            restoration_iterations: 12,
            hessian_refresh: rqp::HessianRefresh::Held { max_age: 8 },
        }
    }
}

/// What [`optimize`] does when an optimum's replay ([`verify`]) does not hold: it solves
/// again, warm-started from that optimum, with the transcription corrected and the rest
/// condition widened by the rule below (part of [`OptimizeSettings`]).
///
/// After each solve the replay's state at t_f is projected on the design modes at B
/// ([`verify::mode_rings`]). A row the transcription met is **broken** when the replay's
/// final tip error or path RMS fails, or a mode already at rest (rigid ones included)
/// carries more than `ring_threshold_m` of tip motion. A broken row is the
/// transcription's error only if the transcription's own error estimate says so: the same
/// torques on twice the steps bring that row at least `explained_share` of the way from
/// the transcription's value to the replay's. Then the step count is doubled, or
/// quadrupled when the worst broken row's error must fall more than 4-fold (the
/// trapezoidal rule's error falls as 1/m² with m times the steps), up to `max_steps` (on
/// the default line 200 → 800 steps, and the 800-step optimum holds). Otherwise (no broken row,
/// or one the finer grid does not see, such as the rigid-mode drift that ringing modes
/// above the cutoff drive after a short slew), a flexible mode above the cutoff whose tip
/// motion exceeds `ring_threshold_m` and whose frequency is at most
/// `max_rest_hz_per_knot_rate` × (K − 1) / t_f (so that the knot grid can still shape it)
/// joins the modal rest rows (the cutoff moves to midway between the highest such mode
/// and the next mode).
/// With `defect_correction`, the next transcription instead carries the difference
/// between a converged simulation (at the replay's step) and itself at the optimum
/// ([`sim::Defect`]), so that its rows there are those of the converged simulation; such
/// a level with the same rest rows starts from the last optimum restored at its t_f, or
/// not at all. The solve stops when the replay holds, after `max_levels` solves, when no
/// rule applies, or when a level fails (its predecessor's result is then reported, the
/// failure in its reason).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RefineSettings {
    /// Correct the transcription by the converged simulation's defect instead of doubling
    /// its steps. Default false (measured: with 200-step sensitivities the corrected path
    /// row cannot be met; `docs/minimum-time.md`).
    pub defect_correction: bool,
    /// Without defect correction: largest step count of the doubled transcription.
    /// Default 1600.
    pub max_steps: usize,
    /// Add ringing modes to the modal rest rows (off when the user sets the cutoff).
    /// Default true.
    pub adaptive_rest: bool,
    /// Tip motion after t_f above which a mode counts as ringing, m. Default 1e-4.
    pub ring_threshold_m: f64,
    /// Highest mode brought to rest, per knot rate (K − 1)/t_f. Default 2.
    pub max_rest_hz_per_knot_rate: f64,
    /// With `adaptive_rest`, the first level already brings to rest every flexible mode
    /// up to this many times the knot rate (K − 1)/t_rigid at the rigid bound t_rigid
    /// (the cutoff then moves to midway between the highest such mode and the next; it is
    /// never lowered). The torques of Eq. (2) vary on the knot spacing, so a mode slower
    /// than the knot rate is driven at full strength and rings unless it is at rest; the
    /// modes between this and `max_rest_hz_per_knot_rate` join only when the replay
    /// shows them ringing. Default 1 (measured on the 20 mm line: its 92.9 Hz mode then is
    /// at rest from the start and the first level holds, 0.1372 s in 4.3 s, where
    /// starting at 25 Hz took two levels and ended stalled at 0.1388 s).
    pub prior_rest_hz_per_knot_rate: f64,
    /// The first level has at least this many Newmark steps per knot interval,
    /// `steps ≥ this × (K − 1)` (0: `steps` as given). The optimizer shapes the torques on
    /// the knot spacing; with fewer steps per interval the transcription does not resolve
    /// them (at 41 knots and 200 steps, 4.9 per interval, the optimum's replay kept 34 mm
    /// of residual motion). Default 10 (the default 21 knots and 200 steps).
    pub min_steps_per_knot_interval: usize,
    /// Solves at most (the first included; 1: no re-solve). Default 3.
    pub max_levels: usize,
    /// The transcription's own error estimate must account for at least this share of a
    /// broken row before the steps are doubled (the same torques on twice the steps bring
    /// the row this far from the transcription's value towards the replay's). Default 0.5.
    pub explained_share: f64,
}

impl Default for RefineSettings {
    fn default() -> Self {
        RefineSettings {
            defect_correction: false,
            max_steps: 1600,
            adaptive_rest: true,
            ring_threshold_m: 1e-4,
            max_rest_hz_per_knot_rate: 2.0,
            prior_rest_hz_per_knot_rate: 1.0,
            min_steps_per_knot_interval: 10,
            max_levels: 3,
            explained_share: 0.5,
        }
    }
}

/// How [`optimize`] ended, with the solvers' statuses in words.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum PlanStatus {
    /// Every constraint is met, an optimality test passed, and the optimum's replay in
    /// continuous time holds ([`verify`]). An optimum whose replay fails is
    /// [`PlanStatus::Feasible`], its reason naming the failing rows and by how much.
    Converged { reason: String },
    /// Every constraint is met, no optimality test passed (the trajectory is usable: e.g.
    /// the solve stopped at its iteration limit while still improving t_f).
    Feasible { reason: String },
    /// A constraint is violated at the best point.
    Infeasible { reason: String },
}

impl PlanStatus {
    /// Feasible and an optimality test passed.
    pub fn converged(&self) -> bool {
        matches!(self, PlanStatus::Converged { .. })
    }

    /// Every constraint met at [`OptimizeSettings::feasibility_tolerance`].
    pub fn feasible(&self) -> bool {
        !matches!(self, PlanStatus::Infeasible { .. })
    }

    /// `"converged"`, `"feasible"` or `"infeasible"`.
    pub fn name(&self) -> &'static str {
        match self {
            PlanStatus::Converged { .. } => "converged",
            PlanStatus::Feasible { .. } => "feasible",
            PlanStatus::Infeasible { .. } => "infeasible",
        }
    }

    /// The solvers' statuses in words.
    pub fn reason(&self) -> &str {
        match self {
            PlanStatus::Converged { reason }
            | PlanStatus::Feasible { reason }
            | PlanStatus::Infeasible { reason } => reason,
        }
    }
}

impl std::fmt::Display for PlanStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} ({})", self.name(), self.reason())
    }
}

/// Settings of [`optimize`]; every default is here, once.
#[derive(Debug, Clone)]
pub struct OptimizeSettings {
    /// Knots per joint on σ ∈ [0, 1], including the two fixed at α = 0. Default 21.
    pub knots: usize,
    /// Interpolation of α between knots. Default piecewise linear.
    pub interpolation: Interpolation,
    /// Newmark steps over [0, t_f]. Default 200.
    pub steps: usize,
    /// Rest condition at t_f. Default modal.
    pub rest: RestCondition,
    /// Modal rest: flexible modes (hub and elbow free) below this frequency are brought to
    /// rest, Hz. Default 25.
    pub cutoff_hz: f64,
    /// Modal rest: also the paper's joint-rate rows q̇_1(t_f) = q̇_2(t_f) = 0 (Eq. 3), which
    /// stop the joints' share of the modes above the cutoff. Default true.
    pub modal_joint_rates: bool,
    /// Path tracking tolerance. Default RMS 1 mm, ε = (1e-3 m)² t_f.
    pub path: PathTolerance,
    /// The continuation in t_f ([`homotopy`]). Default [`SearchSettings::default`].
    pub search: SearchSettings,
    /// The Newton phase from the continuation's feasible point. Default
    /// [`SqpSettings::default`].
    pub sqp: SqpSettings,
    /// Quasi-Newton ([`rqp::Method::Bfgs`]) iterations allowed from the Newton phase's
    /// point when that did not converge, as a second attempt at the KKT conditions
    /// (0: never). Default 20.
    pub rqp_iterations: usize,
    /// A terminal row |c| (tip m, modal coordinates √(kg)·m and √(kg)·m/s, joint rad/s and
    /// rad/s², or nodal rad/s and rad) and the path row (s, or a fraction of ε) count as met
    /// within this. Default 1e-7.
    pub feasibility_tolerance: f64,
    /// The initial guesses tried in turn until one converges: the rigid-arm time-optimal
    /// solution under this fraction of the torque limits (below 1 keeps α off ±π/2, where
    /// ∂τ/∂α = 0). Default [0.9, 0.75].
    pub guess_torque_fractions: Vec<f64>,
    /// Intervals of the rigid-arm time-optimal path parametrization. Default 2000.
    pub rigid_grid: usize,
    /// The longest maneuver accepted, s: a rigid-arm bound above it means the torque
    /// limits are too small for the line. Default 20.
    pub max_final_time: f64,
    /// Largest change of t_f per solver iteration, s. Default 0.05.
    pub t_step: f64,
    /// Largest change of a knot α per solver iteration, rad (a trust-region-like limit that
    /// keeps quasi-Newton steps where the linearization holds). Default 0.1.
    pub knot_step: f64,
    /// Window after t_f, simulated with zero torque, for the residual vibration, s.
    /// Default 2.
    pub vibration_window: f64,
    /// Sample rate of the output trajectory, Hz. Default 1000.
    pub output_rate_hz: f64,
    /// Integrator settings of the design model. Default [`NewmarkSettings::default`] with
    /// the Newton tolerance tightened to 1e-14 (down to the round-off floor): the path row
    /// is scaled by 1/d_rms², so Newton's residual error would otherwise show as noise in
    /// the merit function and stall the line search.
    pub newmark: NewmarkSettings,
    /// Solver settings. Default [`rqp::Settings::default`].
    pub solver: rqp::Settings,
    /// The replay in continuous time and its acceptance test. Default
    /// [`VerifySettings::default`].
    pub verify: VerifySettings,
    /// Re-solves when the replay does not hold. Default [`RefineSettings::default`].
    pub refine: RefineSettings,
}

impl Default for OptimizeSettings {
    fn default() -> Self {
        OptimizeSettings {
            knots: 21,
            interpolation: Interpolation::Linear,
            steps: 200,
            rest: RestCondition::Modal,
            cutoff_hz: 25.0,
            modal_joint_rates: true,
            path: PathTolerance::Rms(1e-3),
            search: SearchSettings::default(),
            sqp: SqpSettings::default(),
            rqp_iterations: 20,
            feasibility_tolerance: 1e-7,
            guess_torque_fractions: vec![0.9, 0.75],
            rigid_grid: 2000,
            max_final_time: 20.0,
            t_step: 0.05,
            knot_step: 0.1,
            vibration_window: 2.0,
            output_rate_hz: 1000.0,
            newmark: NewmarkSettings {
                tolerance: 1e-14,
                ..NewmarkSettings::default()
            },
            solver: rqp::Settings::default(),
            verify: VerifySettings::default(),
            refine: RefineSettings::default(),
        }
    }
}

/// Why [`optimize`] could not run (a solve that ran but did not converge is an
/// [`OptimizeResult`] whose [`PlanStatus`] says so).
#[derive(Debug, thiserror::Error)]
pub enum PlanError {
    #[error("maneuver {which} point ({x}, {y}) m is outside the workspace of the undeformed arm: it is {r:.4} m from the hub, the arm reaches {inner:.4} m to {outer:.4} m")]
    Unreachable {
        which: &'static str,
        x: f64,
        y: f64,
        r: f64,
        inner: f64,
        outer: f64,
    },
    #[error("maneuver line: {0}")]
    Path(#[from] ToppError),
    #[error("torque limits ({tau_max:?} N·m) are too small for this maneuver: even the rigid arm needs {rigid_bound:.3} s, more than max_final_time = {max_final_time} s")]
    TorqueLimits {
        tau_max: [f64; 2],
        rigid_bound: f64,
        max_final_time: f64,
    },
    #[error("setting `{field}` = {value}: expected {expected}")]
    Setting {
        field: &'static str,
        value: String,
        expected: &'static str,
    },
    #[error("no final time up to {t_max:.3} s lets the arm reach B at rest within the path tolerance (best path RMS among points meeting the end conditions: {best_rms_m:.3e} m; smallest end-condition violation: {row_violation:.3e}); the torque limits may be too small or the tolerance too tight")]
    NoFeasiblePoint {
        t_max: f64,
        best_rms_m: f64,
        row_violation: f64,
    },
    #[error("warm start: {0}")]
    WarmStart(String),
    #[error("rest condition: {0}")]
    Rest(#[from] rest::RestError),
    #[error("simulation failed: {0}")]
    Simulation(#[from] SimError),
    #[error("solver: {0}")]
    Solver(#[from] rqp::SolveError),
}

impl OptimizeSettings {
    /// `steps` Newmark steps on the first level as given: not raised by
    /// [`RefineSettings::min_steps_per_knot_interval`] (what a user who names the step count
    /// asks for).
    pub fn fix_steps(&mut self, steps: usize) {
        self.steps = steps;
        self.refine.min_steps_per_knot_interval = 0;
    }

    /// Modes up to `hz` at rest on every level, as given: the rest rule of
    /// [`RefineSettings::adaptive_rest`] off (what a user who names the cutoff asks for).
    pub fn fix_cutoff(&mut self, hz: f64) {
        self.cutoff_hz = hz;
        self.refine.adaptive_rest = false;
    }

    /// Check every field; the first bad one is named in the error.
    pub fn validate(&self) -> Result<(), PlanError> {
        let bad = |field, value: String, expected| {
            Err(PlanError::Setting {
                field,
                value,
                expected,
            })
        };
        if self.knots < 3 || self.knots > 1000 {
            return bad("knots", self.knots.to_string(), "an integer from 3 to 1000");
        }
        if self.steps < 10 || self.steps > 100_000 {
            return bad(
                "steps",
                self.steps.to_string(),
                "an integer from 10 to 100000",
            );
        }
        if !(self.cutoff_hz.is_finite() && self.cutoff_hz > 0.0) {
            return bad(
                "cutoff_hz",
                self.cutoff_hz.to_string(),
                "a positive frequency in Hz",
            );
        }
        let tol = match self.path {
            PathTolerance::Rms(v) | PathTolerance::Integral(v) => v,
        };
        if !(tol.is_finite() && tol > 0.0) {
            return bad(
                "path",
                format!("{:?}", self.path),
                "a positive, finite tolerance",
            );
        }
        let s = &self.search;
        if !(s.bracket_step > 0.0 && s.bracket_step < 0.5) {
            return bad(
                "search.bracket_step",
                s.bracket_step.to_string(),
                "a fraction in (0, 0.5)",
            );
        }
        if !(s.t_tolerance > 0.0 && s.t_tolerance.is_finite()) {
            return bad(
                "search.t_tolerance",
                s.t_tolerance.to_string(),
                "a positive time in s",
            );
        }
        if !(self.feasibility_tolerance > 0.0 && self.feasibility_tolerance.is_finite()) {
            return bad(
                "feasibility_tolerance",
                self.feasibility_tolerance.to_string(),
                "a positive number",
            );
        }
        if self.guess_torque_fractions.is_empty()
            || self
                .guess_torque_fractions
                .iter()
                .any(|f| !(*f > 0.0 && *f <= 1.0))
        {
            return bad(
                "guess_torque_fractions",
                format!("{:?}", self.guess_torque_fractions),
                "a non-empty list of fractions in (0, 1]",
            );
        }
        if self.rigid_grid < 10 {
            return bad(
                "rigid_grid",
                self.rigid_grid.to_string(),
                "at least 10 intervals",
            );
        }
        for (field, v) in [
            ("max_final_time", self.max_final_time),
            ("t_step", self.t_step),
            ("knot_step", self.knot_step),
            ("vibration_window", self.vibration_window),
            ("output_rate_hz", self.output_rate_hz),
            ("sqp.hessian_step", self.sqp.hessian_step),
            ("sqp.max_knot_step", self.sqp.max_knot_step),
            ("sqp.max_time_step", self.sqp.max_time_step),
            ("sqp.initial_damping", self.sqp.initial_damping),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return bad(field, v.to_string(), "a positive, finite number");
            }
        }
        for (field, v) in [
            ("sqp.optimality_tolerance", self.sqp.optimality_tolerance),
            ("sqp.gain_tolerance", self.sqp.gain_tolerance),
            ("sqp.inactive_slack", self.sqp.inactive_slack),
            ("sqp.acceptable_gain", self.sqp.acceptable_gain),
            (
                "refine.prior_rest_hz_per_knot_rate",
                self.refine.prior_rest_hz_per_knot_rate,
            ),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return bad(field, v.to_string(), "a finite number ≥ 0");
            }
        }
        let v = &self.verify;
        if !(v.min_step > 0.0 && v.initial_step >= v.min_step && v.initial_step <= 1e-2) {
            return bad(
                "verify.initial_step",
                format!("{} (min_step {})", v.initial_step, v.min_step),
                "steps with 0 < min_step ≤ initial_step ≤ 0.01 s",
            );
        }
        for (field, x) in [
            ("verify.error_tolerance", v.error_tolerance),
            ("verify.tip_tolerance", v.tip_tolerance),
            ("verify.residual_tolerance", v.residual_tolerance),
            ("verify.path_factor", v.path_factor),
            ("refine.ring_threshold_m", self.refine.ring_threshold_m),
            (
                "refine.max_rest_hz_per_knot_rate",
                self.refine.max_rest_hz_per_knot_rate,
            ),
        ] {
            if !(x.is_finite() && x > 0.0) {
                return bad(field, x.to_string(), "a positive, finite number");
            }
        }
        let share = self.refine.explained_share;
        if !(share > 0.0 && share <= 1.0) {
            return bad(
                "refine.explained_share",
                share.to_string(),
                "a fraction in (0, 1]",
            );
        }
        if self.refine.max_levels == 0 {
            return bad("refine.max_levels", "0".into(), "an integer ≥ 1");
        }
        if self.sqp.restoration_iterations == 0 {
            return bad("sqp.restoration_iterations", "0".into(), "an integer ≥ 1");
        }
        Ok(())
    }
}
