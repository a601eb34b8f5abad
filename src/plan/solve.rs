//! [`optimize`]: the minimum-time slew from a cold start.
//!
//! 1. Inverse kinematics of the undeformed arm at A and B (an end point outside the
//!    workspace is an error before anything else);
//! 2. the rigid-arm time-optimal solution along AB under the torque limits: the rigid bound
//!    on t_f (too long a bound means the limits are too small: an error);
//! 3. initial guess: the rigid solution under a fraction of the limits, α = asin(τ/τ_max)
//!    sampled at the knots, t_f its duration;
//! 4. continuation in t_f ([`super::homotopy`]): t_f raised from the guess until the best
//!    tracking (a constrained Gauss–Newton least squares at fixed t_f) meets the path
//!    tolerance; if none does, the next initial guess is tried;
//! 5. the Newton method of [`rqp`] ([`rqp::Method::Newton`]) on Eq. (3) from that feasible
//!    point, every iterate kept feasible (settings [`super::SqpSettings`]);
//! 6. if it did not converge, the quasi-Newton method of [`rqp`] from its point (its point
//!    is taken only if it is feasible and no slower);
//! 7. the result: the optimum's constraint values, its 1 kHz trajectory and the residual
//!    vibration after t_f ([`super::output`]).

use super::controls::{Controls, ALPHA_BOUND};
use super::homotopy::{search, InnerSolve, SearchOutcome};
use super::output;
use super::problem::SlewProblem;
use super::rest::{RestCondition, RestRows};
use super::result::{HistoryEntry, OptimizeResult, WorkCounts};
use super::rigid::RigidArm;
use super::sim::{Defect, Simulator};
use super::topp::{time_optimal, time_optimal_first_order, RigidOptimum};
use super::{OptimizeSettings, PlanError, PlanStatus};
use crate::fem::FeModel;
use crate::Robot;
use nalgebra::DMatrix;
use std::time::Instant;

/// Which part of the solve a progress report comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// The continuation in t_f (one report per fixed-t_f solve).
    Search,
    /// The Newton method on Eq. (3) (one report per accepted iteration).
    Newton,
    /// The quasi-Newton method on Eq. (3) from the Newton method's point (one report per
    /// iteration).
    Bfgs,
}

/// What the progress callback sees.
pub struct Progress<'a> {
    /// Initial guess number, from 0.
    pub guess: usize,
    pub phase: Phase,
    /// Current t_f, s.
    pub t_f: f64,
    /// Search: RMS path deviation of the fixed-t_f optimum, m (NaN in the solver phases).
    pub path_rms_m: f64,
    /// Search: largest scaled terminal row; solver phases: the solver's violation.
    pub violation: f64,
    /// Search: the fixed-t_f solve.
    pub solve: Option<&'a InnerSolve>,
    /// Newton and quasi-Newton phases: the solver's iteration record.
    pub info: Option<&'a rqp::IterationInfo<'a>>,
}

/// Everything set up before the first solve.
pub(crate) struct Setup {
    pub problem: SlewProblem,
    pub rigid: RigidOptimum,
}

pub(crate) fn set_up(robot: &Robot, settings: &OptimizeSettings) -> Result<Setup, PlanError> {
    set_up_with(robot, settings, None)
}

/// [`set_up`] with the transcription's [`Defect`] corrections.
fn set_up_with(
    robot: &Robot,
    settings: &OptimizeSettings,
    defect: Option<&Defect>,
) -> Result<Setup, PlanError> {
    settings.validate()?;
    let arm = RigidArm::new(robot);
    let man = robot.maneuver;
    let mut q = [[0.0; 2]; 2];
    for (k, (which, p)) in [("end", man.end), ("start", man.start)].iter().enumerate() {
        q[k] = arm
            .inverse_kinematics(*p, man.elbow)
            .ok_or(PlanError::Unreachable {
                which,
                x: p[0],
                y: p[1],
                r: p[0].hypot(p[1]),
                inner: (arm.l1 - arm.l2).abs(),
                outer: arm.l1 + arm.l2,
            })?;
    }
    let (q_end, q_start) = (q[0], q[1]);
    // Eq. (2) at the planning limits τ_max × planning_fraction (the rest is the servos'
    // headroom); the rigid bound below is the one at these limits.
    let tau_max = [
        robot.motors[0].planning_torque(),
        robot.motors[1].planning_torque(),
    ];
    let rigid = time_optimal(
        &arm,
        tau_max,
        man.start,
        man.end,
        man.elbow,
        settings.rigid_grid,
    )?;
    if rigid.t_f.is_nan() || rigid.t_f > settings.max_final_time {
        return Err(PlanError::TorqueLimits {
            tau_max,
            rigid_bound: rigid.t_f,
            max_final_time: settings.max_final_time,
        });
    }
    let model = FeModel::new(robot);
    let theta0 = model.undeformed(q_start);
    let theta_end = model.undeformed(q_end);
    let mut rest = RestRows::new(&model, settings.rest, &theta_end, settings.cutoff_hz)?;
    if settings.rest == RestCondition::Modal && settings.modal_joint_rates {
        rest.add_joint_rates(model.elbow_node);
    }
    let controls = Controls::new(settings.knots, settings.interpolation, tau_max);
    let mut sim = Simulator::new(
        model,
        controls,
        settings.steps,
        settings.newmark,
        theta0,
        man.start,
        man.end,
    );
    sim.defect = defect.cloned();
    let problem = SlewProblem {
        sim,
        rest,
        target: man.end,
        path: settings.path,
        t_bounds: (
            0.25 * rigid.t_f,
            (4.0 * rigid.t_f).min(2.0 * settings.max_final_time),
        ),
        t_step: settings.t_step.max(0.02 * rigid.t_f),
        t_step_fraction: f64::INFINITY,
        knot_step: settings.knot_step,
        failures: 0,
        workers: Vec::new(),
        batch_seconds: 0.0,
        batch_passes: 0,
        spare_counts: Default::default(),
        is_spare: false,
    };
    Ok(Setup { problem, rigid })
}

/// The initial guess from the rigid-arm solution under `fraction` of the torque limits.
pub(crate) fn initial_guess(
    robot: &Robot,
    settings: &OptimizeSettings,
    controls: &Controls,
    fraction: f64,
) -> Result<Vec<f64>, PlanError> {
    let arm = RigidArm::new(robot);
    let man = robot.maneuver;
    let tm = controls.torque_max;
    let limits = [tm[0] * fraction, tm[1] * fraction];
    let rigid = time_optimal_first_order(
        &arm,
        limits,
        man.start,
        man.end,
        man.elbow,
        settings.rigid_grid,
    )?;
    let k = controls.knots();
    let mut x = vec![0.0; 1 + 2 * (k - 2)];
    x[0] = rigid.t_f;
    for joint in 0..2 {
        for j in 1..k - 1 {
            let t = rigid.t_f * j as f64 / (k - 1) as f64;
            let tau = rigid.torque_at(t)[joint];
            x[1 + joint * (k - 2) + (j - 1)] = (tau / tm[joint]).clamp(-1.0, 1.0).asin();
        }
    }
    Ok(x)
}

/// Solve the minimum-time problem (Eq. 2, 3, `docs/minimum-time.md`) for `robot`'s maneuver.
///
/// `progress` is called after every fixed-t_f solve of the continuation, every accepted SQP
/// iteration and every RQP iteration (return [`rqp::Action::Stop`] to stop the RQP phase).
pub fn optimize(
    robot: &Robot,
    settings: &OptimizeSettings,
    progress: &mut dyn FnMut(&Progress) -> rqp::Action,
) -> Result<OptimizeResult, PlanError> {
    super::refine::refine(robot, settings, None, progress)
}

/// [`optimize`] from the decision vector `x0` (t_f, then the free knots of both joints, as
/// [`OptimizeResult::x`]), e.g. an earlier optimum solved again under other settings: the
/// SQP starts from `x0` restored to feasibility at its t_f (or at t_f raised by up to
/// 3.2 %, in steps), or, when that fails (a
/// stricter rest condition, say), from the continuation in t_f that starts at `x0`, and if
/// that finds no feasible point either, from the cold start's continuation.
pub fn optimize_from(
    robot: &Robot,
    settings: &OptimizeSettings,
    x0: &[f64],
    progress: &mut dyn FnMut(&Progress) -> rqp::Action,
) -> Result<OptimizeResult, PlanError> {
    super::refine::refine(robot, settings, Some(x0), progress)
}

/// One solve from a cold start or from `warm`. `hessian`: in, the Hessian of the
/// Lagrangian of an earlier solve of a nearby problem (the last level's, same decision
/// vector), which the Newton method then starts from and holds
/// ([`super::SqpSettings::hessian_refresh`]); out,
/// the Newton method's last Hessian (`None` if it formed none). `spent`: the work of a
/// warm start that `warm_only` refuses is added to it (a result carries its own).
#[allow(clippy::too_many_arguments)]
pub(crate) fn solve(
    robot: &Robot,
    settings: &OptimizeSettings,
    warm: Option<&[f64]>,
    defect: Option<&Defect>,
    warm_only: bool,
    hessian: &mut Option<DMatrix<f64>>,
    spent: &mut WorkCounts,
    progress: &mut dyn FnMut(&Progress) -> rqp::Action,
) -> Result<OptimizeResult, PlanError> {
    let start = Instant::now();
    let Setup { mut problem, rigid } = set_up_with(robot, settings, defect)?;
    let mut iterations = 0;
    let mut stopped = false;
    let mut all_solves = Vec::new();
    // A warm start restored at its t_f; else the continuation from it, else the cold
    // start's (a warm start under a stricter rest condition, say).
    let restored_start = match warm {
        Some(x0) => {
            check_start(&problem, x0)?;
            restore_warm(settings, &mut problem, x0)
        }
        None => None,
    };
    let (x_start, used_guess, search_bracket) = match restored_start {
        Some(x) => (x, 0, [f64::NAN, f64::NAN]),
        None if warm_only => {
            spent.add(&work_counts(&problem, 0, 0, start.elapsed().as_secs_f64()));
            return Err(PlanError::WarmStart(
                "not restored to feasibility at its final time".into(),
            ));
        }
        None => {
            let from_warm = match warm {
                Some(x0) => match continuation(
                    robot,
                    settings,
                    &mut problem,
                    &mut all_solves,
                    Some(x0),
                    progress,
                ) {
                    Ok(found) => Some(found),
                    Err(PlanError::NoFeasiblePoint { .. }) => None,
                    Err(e) => return Err(e),
                },
                None => None,
            };
            let (outcome, guess) = match from_warm {
                Some(found) => found,
                None => continuation(
                    robot,
                    settings,
                    &mut problem,
                    &mut all_solves,
                    None,
                    progress,
                )?,
            };
            iterations += outcome.iterations;
            stopped = outcome.stopped;
            let x = outcome.x.clone().unwrap_or(outcome.last.clone());
            (x, guess, [outcome.t_lo, outcome.t_hi])
        }
    };
    let result = finish(
        settings,
        problem,
        hessian,
        rigid.t_f,
        x_start,
        used_guess,
        search_bracket,
        all_solves,
        iterations,
        stopped,
        start,
        progress,
    )?;
    Ok(result)
}

/// The work `problem` has done in a solve of `solve_seconds` (its solver's time is what
/// the simulations, sensitivities and Hessian passes leave).
fn work_counts(
    problem: &SlewProblem,
    solver_iterations: usize,
    qp_solves: usize,
    solve_seconds: f64,
) -> WorkCounts {
    let counts = problem.sim.counts();
    let spare = problem.spare_counts.lock().map(|c| *c).unwrap_or_default();
    let (simulation_seconds, sensitivity_seconds) = (
        counts.simulation_time.as_secs_f64(),
        counts.sensitivity_time.as_secs_f64(),
    );
    WorkCounts {
        speculative_simulations: spare.simulations,
        speculative_seconds: (spare.simulation_time + spare.sensitivity_time).as_secs_f64(),
        simulations: counts.simulations,
        sensitivity_passes: counts.sensitivity_passes,
        newton_iterations: counts.newton_iterations,
        solver_iterations,
        qp_solves,
        failed_evaluations: problem.failures,
        simulation_seconds,
        sensitivity_seconds,
        hessian_passes: problem.batch_passes,
        hessian_seconds: problem.batch_seconds,
        solver_seconds: (solve_seconds
            - simulation_seconds
            - sensitivity_seconds
            - problem.batch_seconds)
            .max(0.0),
    }
}

/// A progress report as a history entry (`last`: the entry before it).
pub(crate) fn history_entry(p: &Progress, last: Option<&HistoryEntry>) -> HistoryEntry {
    let phase = match p.phase {
        Phase::Search => "continuation",
        Phase::Newton => "newton",
        Phase::Bfgs => "quasi_newton",
    };
    match p.info {
        Some(info) => HistoryEntry {
            iteration: info.iteration,
            phase,
            t_f: info.x[0],
            violation: info.violation,
            optimality: info.stationarity,
            step: info.step_norm,
            gain: info.predicted_decrease,
        },
        None => HistoryEntry {
            iteration: match last {
                Some(l) if l.phase == phase => l.iteration + 1,
                _ => 1,
            },
            phase,
            t_f: p.t_f,
            violation: p.violation,
            optimality: f64::NAN,
            step: f64::NAN,
            gain: f64::NAN,
        },
    }
}

/// A warm start must have the layout's length, finite entries, t_f and the knots inside
/// their bounds.
fn check_start(problem: &SlewProblem, x0: &[f64]) -> Result<(), PlanError> {
    let expected = problem.sim.layout.len();
    let (t_lo, t_hi) = problem.t_bounds;
    let reason = if x0.len() != expected {
        format!(
            "{} entries, expected {expected} (t_f and {} free knots per joint)",
            x0.len(),
            problem.sim.layout.free
        )
    } else if let Some(i) = x0.iter().position(|v| !v.is_finite()) {
        format!("entry {i} is {}", x0[i])
    } else if !(t_lo..=t_hi).contains(&x0[0]) {
        format!("t_f = {} s is outside [{t_lo:.4}, {t_hi:.4}] s", x0[0])
    } else if let Some(i) = (1..x0.len()).find(|&i| x0[i].abs() > ALPHA_BOUND) {
        format!("knot entry {i} = {} rad is outside ±π", x0[i])
    } else {
        return Ok(());
    };
    Err(PlanError::WarmStart(reason))
}

/// Restoration steps a warm start may take at its t_f (a finer transcription's start, on
/// the default line, needs 23–34).
const WARM_RESTORATION: usize = 40;

/// Relative raises of t_f tried, in turn, when a warm start cannot be restored at its own
/// t_f (a finer transcription's path row may need a little more time than the coarse
/// optimum's: on the default line the 200-step optimum is restored at 400 steps with
/// +0.1 %, where the continuation took +3 %; with a 0.5 kg payload the 400-step optimum
/// is restored at 800 steps only at +3.2 %, which saves the continuation's fixed-t_f
/// solves). The two smallest, tried two at a time with the unraised start at no extra
/// wall time, start the default line's 800-step level at +0.025 % instead of +0.1 %
/// (17 Newton iterations there instead of 26).
const WARM_RAISES: [f64; 8] = [2.5e-4, 5e-4, 1e-3, 2e-3, 4e-3, 8e-3, 1.6e-2, 3.2e-2];

/// Iterations over which t_f must fall by the gain tolerance while the Hessian is held;
/// then the Newton method goes on with fresh Hessians (`rqp::NewtonSettings::
/// held_stall_iterations`; on the reverse line and the 0.5 kg payload the held Hessian
/// makes no headway for good once it stalls).
const HELD_STALL_ITERATIONS: usize = 8;

/// Initial Levenberg–Marquardt shift of the Newton method with a held Hessian (the cold
/// start's 1e-4 costs the first iteration of a finer level about five rejected steps).
const WARM_DAMPING: f64 = 0.3;

/// `x0` restored to feasibility at its t_f or, failing that, at t_f raised by each of
/// [`WARM_RAISES`] in turn (within the bounds); `None` if none is feasible.
fn restore_warm(
    settings: &OptimizeSettings,
    problem: &mut SlewProblem,
    x0: &[f64],
) -> Option<Vec<f64>> {
    let mut rs = newton_settings(settings);
    rs.newton.restoration_iterations = WARM_RESTORATION;
    let t_hi = problem.t_bounds.1;
    let starts: Vec<Vec<f64>> = std::iter::once(0.0)
        .chain(WARM_RAISES)
        .map(|raise| {
            let mut x = x0.to_vec();
            x[0] = x0[0] * (1.0 + raise);
            x
        })
        .take_while(|x| x[0] <= t_hi)
        .collect();
    let restored = |p: &mut SlewProblem, x: &[f64]| {
        rqp::restore(p, x, &rs)
            .ok()
            .filter(|r| r.feasible)
            .map(|r| r.x)
    };
    // Two raises at a time, the second on a copy of the problem on another thread; the
    // first feasible in order is taken.
    let mut spare = (rayon::current_num_threads() > 1).then(|| problem.spare());
    let mut found = None;
    for pair in starts.chunks(2) {
        let (a, b) = match (spare.as_mut(), pair) {
            (Some(sp), [x1, x2]) => std::thread::scope(|scope| {
                let second = scope.spawn(|| restored(sp, x2));
                let first = restored(problem, x1);
                (first, second.join().expect("warm restoration"))
            }),
            (_, [x1, rest @ ..]) => {
                let first = restored(problem, x1);
                let second = match (&first, rest.first()) {
                    (None, Some(x2)) => restored(problem, x2),
                    _ => None,
                };
                (first, second)
            }
            (_, []) => (None, None),
        };
        found = a.or(b);
        if found.is_some() {
            break;
        }
    }
    found
}

/// Fixed-t_f solves the continuation from a warm start may take (t_f up by about 25 %).
const WARM_SOLVES: usize = 8;

/// The continuation from each initial guess in turn (the rigid-arm guesses, or `start`)
/// until one reaches a feasible point; the outcome and the guess's number.
fn continuation(
    robot: &Robot,
    settings: &OptimizeSettings,
    problem: &mut SlewProblem,
    all_solves: &mut Vec<InnerSolve>,
    start: Option<&[f64]>,
    progress: &mut dyn FnMut(&Progress) -> rqp::Action,
) -> Result<(SearchOutcome, usize), PlanError> {
    let mut iterations = 0;
    let guesses = match start {
        Some(x) => vec![x.to_vec()],
        None => settings
            .guess_torque_fractions
            .iter()
            .map(|&f| initial_guess(robot, settings, &problem.sim.controls, f))
            .collect::<Result<_, _>>()?,
    };
    for (guess, x0) in guesses.into_iter().enumerate() {
        let mut report = |s: &InnerSolve| {
            progress(&Progress {
                guess,
                phase: Phase::Search,
                t_f: s.t_f,
                path_rms_m: s.path_rms_m,
                violation: s.row_violation,
                solve: Some(s),
                info: None,
            })
        };
        let mut search_settings = settings.search;
        if start.is_some() {
            // From a warm start, a few steps up in t_f; beyond them the cold start is tried.
            search_settings.max_solves = search_settings.max_solves.min(WARM_SOLVES);
        }
        let mut out = search(problem, &x0, &search_settings, true, &mut report)?;
        iterations += out.iterations;
        all_solves.extend(out.solves.iter().copied());
        if out.x.is_some() || out.stopped {
            out.iterations = iterations;
            return Ok((out, guess));
        }
    }
    Err(PlanError::NoFeasiblePoint {
        t_max: problem.t_bounds.1,
        best_rms_m: all_solves
            .iter()
            .filter(|s| s.feasible)
            .map(|s| s.path_rms_m)
            .fold(f64::INFINITY, f64::min),
        row_violation: all_solves
            .iter()
            .map(|s| s.row_violation)
            .fold(f64::INFINITY, f64::min),
    })
}

/// The Newton method's settings: [`super::SqpSettings`] on [`rqp::Settings`].
pub(crate) fn newton_settings(settings: &OptimizeSettings) -> rqp::Settings {
    let q = &settings.sqp;
    rqp::Settings {
        method: rqp::Method::Newton,
        max_iterations: q.max_iterations.max(1),
        max_evaluations: usize::MAX,
        tol_stationarity: q.optimality_tolerance.max(f64::MIN_POSITIVE),
        tol_feasibility: settings.feasibility_tolerance,
        newton: rqp::NewtonSettings {
            hessian: rqp::HessianSource::Differences,
            hessian_step: q.hessian_step,
            gain_tolerance: q.gain_tolerance,
            stall_iterations: q.stall_iterations,
            initial_damping: q.initial_damping,
            // The path row stays in the model (minimum-time optima have it active) unless
            // its multiplier is negative with a large slack, as when other rows decide t_f.
            active_slack: f64::INFINITY,
            inactive_slack: q.inactive_slack,
            restoration_max_step: settings.search.max_knot_step,
            restoration_iterations: q.restoration_iterations,
            ..rqp::NewtonSettings::default()
        },
        ..settings.solver.clone()
    }
}

/// The progress callback as an observer of a solver phase.
fn observer<'a>(
    progress: &'a mut dyn FnMut(&Progress) -> rqp::Action,
    guess: usize,
    phase: Phase,
) -> impl FnMut(&rqp::IterationInfo) -> rqp::Action + 'a {
    move |info: &rqp::IterationInfo| {
        progress(&Progress {
            guess,
            phase,
            t_f: info.x[0],
            path_rms_m: f64::NAN,
            violation: info.violation,
            solve: None,
            info: Some(info),
        })
    }
}

/// The solver's status in words.
fn describe(method: &str, status: &Option<rqp::Status>, iterations: usize) -> String {
    match status {
        Some(s) => format!("{method} {s:?} after {iterations} iterations"),
        None => format!("{method} skipped"),
    }
}

/// The Newton method (and, if it did not converge, the quasi-Newton method) from
/// `x_start`, then the result.
#[allow(clippy::too_many_arguments)]
fn finish(
    settings: &OptimizeSettings,
    mut problem: SlewProblem,
    hessian: &mut Option<DMatrix<f64>>,
    rigid_bound_t_f: f64,
    x_start: Vec<f64>,
    used_guess: usize,
    search_bracket: [f64; 2],
    all_solves: Vec<InnerSolve>,
    mut iterations: usize,
    mut stopped: bool,
    start: Instant,
    progress: &mut dyn FnMut(&Progress) -> rqp::Action,
) -> Result<OptimizeResult, PlanError> {
    let tol = settings.feasibility_tolerance;
    // The Newton method from the continuation's feasible point, with its step limits.
    let (t_step, knot_step) = (problem.t_step, problem.knot_step);
    problem.t_step = f64::INFINITY;
    problem.t_step_fraction = settings.sqp.max_time_step;
    problem.knot_step = settings.sqp.max_knot_step;
    let (mut newton_status, mut newton_iterations, mut newton_converged) = (None, 0, false);
    // A stall taken as convergence (SqpSettings::acceptable_gain): the relative gain.
    let mut accepted: Option<f64> = None;
    let mut x_search = x_start.clone();
    if !stopped {
        let mut obs = observer(&mut *progress, used_guess, Phase::Newton);
        let mut ns = newton_settings(settings);
        let n = x_start.len();
        // A held Hessian (SqpSettings::hessian_refresh), the first one the last level's
        // when given; one that makes no headway is let go sooner than a stall would end
        // the solve, and the Newton method goes on with fresh Hessians.
        ns.newton.refresh = settings.sqp.hessian_refresh;
        if matches!(ns.newton.refresh, rqp::HessianRefresh::Held { .. }) {
            ns.newton.held_stall_iterations = HELD_STALL_ITERATIONS;
            if let Some(h) = hessian.take().filter(|h| h.shape() == (n, n)) {
                ns.newton.initial_hessian = Some(h);
                ns.newton.initial_damping = WARM_DAMPING;
            }
        }
        // The gain the last accepted step's undamped Newton step predicted, s.
        let mut last_gain = f64::NAN;
        let mut watch = |info: &rqp::IterationInfo| {
            if info.iteration > 0 {
                last_gain = info.predicted_decrease;
            }
            obs(info)
        };
        // A simulation that fails at the start point itself leaves the point as it is.
        if let Ok(sol) = rqp::solve_with_observer(&mut problem, &x_start, &ns, &mut watch) {
            *hessian = sol.hessian.clone();
            newton_iterations = sol.iterations;
            stopped = sol.status == rqp::Status::UserStop;
            if sol.constraint_violation <= tol && sol.x[0] <= x_start[0] {
                x_search = sol.x.clone();
                newton_converged = sol.converged();
                // A stall within the acceptable gain is convergence.
                let gain = last_gain / x_search[0];
                if sol.status == rqp::Status::Stalled && gain <= settings.sqp.acceptable_gain {
                    newton_converged = true;
                    accepted = Some(gain);
                }
            }
            newton_status = Some(sol.status);
        }
    }
    problem.t_step = t_step;
    problem.t_step_fraction = f64::INFINITY;
    problem.knot_step = knot_step;
    iterations += newton_iterations;
    // The quasi-Newton method from the Newton method's point, when that did not converge.
    problem.path = settings.path;
    let mut solver = settings.solver.clone();
    solver.method = rqp::Method::Bfgs;
    solver.max_iterations = settings.rqp_iterations.max(1);
    let mut rqp_status = None;
    let mut rqp_iterations = 0;
    let mut qp_solves = 0;
    let mut x_final = x_search.clone();
    let mut rqp_converged = false;
    if settings.rqp_iterations > 0 && !newton_converged && !stopped {
        let mut obs = observer(&mut *progress, used_guess, Phase::Bfgs);
        if let Ok(sol) = rqp::solve_with_observer(&mut problem, &x_search, &solver, &mut obs) {
            rqp_iterations = sol.iterations;
            qp_solves = sol.counts.qp_solves;
            stopped = sol.status == rqp::Status::UserStop;
            let feasible = row_check(&mut problem, &sol.x, tol)?.0;
            if feasible && sol.x[0] <= x_search[0] + settings.search.t_tolerance {
                x_final = sol.x.clone();
                rqp_converged = sol.converged();
            }
            rqp_status = Some(sol.status);
        }
    }
    iterations += rqp_iterations;
    let (feasible, values) = row_check(&mut problem, &x_final, tol)?;
    let reason = format!(
        "{}{}; {}{}",
        describe("Newton", &newton_status, newton_iterations),
        match accepted {
            Some(g) => format!(
                " (accepted: the last step predicted {g:.1e} × t_f, within {:.0e})",
                settings.sqp.acceptable_gain
            ),
            None => String::new(),
        },
        describe("quasi-Newton", &rqp_status, rqp_iterations),
        if stopped {
            "; stopped by the progress callback"
        } else {
            ""
        }
    );
    let status = if !feasible {
        PlanStatus::Infeasible { reason }
    } else if rqp_converged || newton_converged {
        PlanStatus::Converged { reason }
    } else {
        PlanStatus::Feasible { reason }
    };
    let solve_seconds = start.elapsed().as_secs_f64();
    let work = work_counts(&problem, iterations, qp_solves, solve_seconds);
    let names = problem.row_names();
    let tol = settings.feasibility_tolerance;
    let n_eq = problem.n_eq();
    let mut violations = Vec::new();
    let mut constraints = Vec::new();
    for (i, v) in values.iter().enumerate() {
        constraints.push((names[i].clone(), *v));
        let bad = if i < n_eq { v.abs() > tol } else { *v < -tol };
        if bad {
            violations.push(format!(
                "{}: {v:.3e} ({})",
                names[i],
                if i < n_eq {
                    "should be 0"
                } else {
                    "should be ≥ 0"
                }
            ));
        }
    }
    output::finish(
        settings,
        &mut problem,
        &x_final,
        output::Meta {
            status,
            newton_status,
            newton_iterations,
            rigid_bound_t_f,
            iterations,
            solve_seconds,
            work,
            constraints,
            violations,
            search: all_solves,
            search_bracket,
            rqp_status,
            rqp_iterations,
            stopped,
        },
    )
}

/// Constraint values at x (equalities, then the path row) and whether all are met.
fn row_check(
    problem: &mut SlewProblem,
    x: &[f64],
    tol: f64,
) -> Result<(bool, Vec<f64>), PlanError> {
    problem.sim.run(x, true)?;
    let mut e = rqp::Evaluation::new(rqp::Problem::dims(problem));
    problem.fill_pass(x, &mut e);
    let ok = e.c.iter().all(|v| v.abs() <= tol) && e.g.iter().all(|v| *v >= -tol);
    let mut values = e.c.clone();
    values.extend_from_slice(&e.g);
    Ok((ok, values))
}
