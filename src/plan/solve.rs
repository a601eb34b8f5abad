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
//! 5. SQP on Eq. (3) from that feasible point ([`super::sqp`]), every iterate kept
//!    feasible;
//! 6. if the SQP did not converge, RQP on Eq. (3) from its point (its point is taken only
//!    if it is feasible and no slower);
//! 7. the result: the optimum's constraint values, its 1 kHz trajectory and the residual
//!    vibration after t_f ([`super::output`]).

use super::controls::{Controls, ALPHA_BOUND};
use super::homotopy::{search, InnerSolve, SearchOutcome};
use super::output;
use super::problem::SlewProblem;
use super::rest::{RestCondition, RestRows};
use super::rigid::RigidArm;
use super::sim::Simulator;
use super::sqp::{restored, sqp, SqpIteration, SqpOutcome, SqpStatus};
use super::topp::{time_optimal, time_optimal_first_order, RigidOptimum};
use super::{OptimizeSettings, PlanError};
use crate::fem::FeModel;
use crate::trajectory::Trajectory;
use crate::Robot;
use std::time::Instant;

/// Which part of the solve a progress report comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// The continuation in t_f (one report per fixed-t_f solve).
    Search,
    /// SQP on Eq. (3) with the Hessian by differences (one report per accepted iteration).
    Sqp,
    /// The RQP solve of Eq. (3) from the SQP's point (one report per iteration).
    Rqp,
}

/// What the progress callback sees.
pub struct Progress<'a> {
    /// Initial guess number, from 0.
    pub guess: usize,
    pub phase: Phase,
    /// Current t_f, s.
    pub t_f: f64,
    /// Search: RMS path deviation of the fixed-t_f optimum, m (NaN in the RQP phase).
    pub path_rms_m: f64,
    /// Search: largest scaled terminal row; RQP: the solver's violation.
    pub violation: f64,
    /// Search: the fixed-t_f solve.
    pub solve: Option<&'a InnerSolve>,
    /// SQP: its iteration.
    pub sqp: Option<&'a SqpIteration>,
    /// RQP: the solver's iteration record.
    pub info: Option<&'a rqp::IterationInfo<'a>>,
}

#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct WorkCounts {
    /// Simulations of the N Newmark steps (each with sensitivities during the solve).
    pub simulations: usize,
    pub sensitivity_passes: usize,
    pub newton_iterations: usize,
    pub solver_iterations: usize,
    pub qp_solves: usize,
    pub failed_evaluations: usize,
    /// Simulations with sensitivities for the SQP's Hessian (on all threads).
    pub hessian_passes: usize,
    /// Wall time in the Newmark steps and in the sensitivity recursion (outside the
    /// Hessian), in the Hessian's parallel passes, and the rest (solvers, set-up), s.
    pub simulation_seconds: f64,
    pub sensitivity_seconds: f64,
    pub hessian_seconds: f64,
    pub solver_seconds: f64,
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

/// The result of [`optimize`].
#[derive(Debug, Clone)]
pub struct OptimizeResult {
    /// Every constraint is met and an optimality test passed (the SQP's, see
    /// [`super::SqpSettings`], or the RQP solve's).
    pub converged: bool,
    /// Every constraint is met at [`super::OptimizeSettings::feasibility_tolerance`] (the
    /// trajectory is usable even when `converged` is false: the solve stopped at its
    /// iteration limit while still improving t_f).
    pub feasible: bool,
    /// How the solve ended (SQP and RQP status).
    pub status: String,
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
    /// The same figures from the 1 kHz re-simulation that produced the trajectory.
    pub replay_final_tip_error_m: f64,
    pub replay_residual_vibration_m: f64,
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
    /// The RQP solve from the SQP's point (only when the SQP did not converge): status and
    /// iterations.
    pub rqp_status: String,
    pub rqp_iterations: usize,
    pub shape: Shape,
    /// The optimal motion at the output rate (re-simulated; zero torque after t_f up to the
    /// next sample).
    pub trajectory: Trajectory,
}

/// Everything set up before the first solve.
pub(crate) struct Setup {
    pub problem: SlewProblem,
    pub rigid: RigidOptimum,
}

pub(crate) fn set_up(robot: &Robot, settings: &OptimizeSettings) -> Result<Setup, PlanError> {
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
    let tau_max = [robot.motors[0].torque_max, robot.motors[1].torque_max];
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
    let sim = Simulator::new(
        model,
        controls,
        settings.steps,
        settings.newmark,
        theta0,
        man.start,
        man.end,
    );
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
        knot_step: settings.knot_step,
        failures: 0,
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
    solve(robot, settings, None, progress)
}

/// [`optimize`] from the decision vector `x0` (t_f, then the free knots of both joints, as
/// [`OptimizeResult::x`]), e.g. an earlier optimum solved again under other settings: the
/// SQP starts from `x0` restored to feasibility at its t_f, or, when that fails (a
/// stricter rest condition, say), from the continuation in t_f that starts at `x0`, and if
/// that finds no feasible point either, from the cold start's continuation.
pub fn optimize_from(
    robot: &Robot,
    settings: &OptimizeSettings,
    x0: &[f64],
    progress: &mut dyn FnMut(&Progress) -> rqp::Action,
) -> Result<OptimizeResult, PlanError> {
    solve(robot, settings, Some(x0), progress)
}

fn solve(
    robot: &Robot,
    settings: &OptimizeSettings,
    warm: Option<&[f64]>,
    progress: &mut dyn FnMut(&Progress) -> rqp::Action,
) -> Result<OptimizeResult, PlanError> {
    let start = Instant::now();
    let Setup { mut problem, rigid } = set_up(robot, settings)?;
    let mut iterations = 0;
    let mut all_solves = Vec::new();
    // A warm start restored at its t_f; else the continuation from it, else the cold
    // start's (a warm start under a stricter rest condition, say).
    let restored_start = match warm {
        Some(x0) => {
            check_start(&problem, x0)?;
            restored(&mut problem, x0, settings.feasibility_tolerance)
                .ok()
                .flatten()
        }
        None => None,
    };
    let (x_start, used_guess, search_bracket) = match restored_start {
        Some(x) => (x, 0, [f64::NAN, f64::NAN]),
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
            let x = outcome.x.clone().unwrap_or_default();
            (x, guess, [outcome.t_lo, outcome.t_hi])
        }
    };
    finish(
        settings,
        problem,
        rigid.t_f,
        x_start,
        used_guess,
        search_bracket,
        all_solves,
        iterations,
        start,
        progress,
    )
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
                sqp: None,
                info: None,
            });
        };
        let mut search_settings = settings.search;
        if start.is_some() {
            // From a warm start, a few steps up in t_f; beyond them the cold start is tried.
            search_settings.max_solves = search_settings.max_solves.min(WARM_SOLVES);
        }
        let mut out = search(problem, &x0, &search_settings, true, &mut report)?;
        iterations += out.iterations;
        all_solves.extend(out.solves.iter().copied());
        if out.x.is_some() {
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

/// SQP (and, if it did not converge, RQP) from `x_start`, then the result.
#[allow(clippy::too_many_arguments)]
fn finish(
    settings: &OptimizeSettings,
    mut problem: SlewProblem,
    rigid_bound_t_f: f64,
    x_start: Vec<f64>,
    used_guess: usize,
    search_bracket: [f64; 2],
    all_solves: Vec<InnerSolve>,
    mut iterations: usize,
    start: Instant,
    progress: &mut dyn FnMut(&Progress) -> rqp::Action,
) -> Result<OptimizeResult, PlanError> {
    // SQP from the continuation's feasible point.
    let mut sqp_report = |it: &SqpIteration| {
        progress(&Progress {
            guess: used_guess,
            phase: Phase::Sqp,
            t_f: it.t_f,
            path_rms_m: f64::NAN,
            violation: it.row_violation.max(-it.path_row),
            solve: None,
            sqp: Some(it),
            info: None,
        });
    };
    let sqp = sqp(
        &mut problem,
        &x_start,
        &settings.sqp,
        settings.feasibility_tolerance,
        &mut sqp_report,
    )
    .unwrap_or_else(|_| SqpOutcome {
        // A simulation failed at the start point itself: keep it, the RQP may still move.
        x: x_start.clone(),
        status: SqpStatus::EvaluationFailed,
        iterations: 0,
        feasible: false,
        optimality: f64::NAN,
        predicted_gain: f64::NAN,
        hessian_passes: 0,
        hessian_seconds: 0.0,
    });
    iterations += sqp.iterations;
    let x_search = if sqp.feasible && sqp.x[0] <= x_start[0] {
        sqp.x.clone()
    } else {
        x_start.clone()
    };
    // RQP on Eq. (3) from the SQP's point, when the SQP did not converge.
    problem.path = settings.path;
    let mut solver = settings.solver.clone();
    solver.max_iterations = settings.rqp_iterations;
    let mut rqp_status = if sqp.converged() {
        "skipped (the SQP converged)"
    } else {
        "skipped"
    }
    .to_string();
    let mut rqp_iterations = 0;
    let mut qp_solves = 0;
    let mut x_final = x_search.clone();
    let mut rqp_converged = false;
    if settings.rqp_iterations > 0 && !sqp.converged() {
        let mut obs = |info: &rqp::IterationInfo| {
            progress(&Progress {
                guess: used_guess,
                phase: Phase::Rqp,
                t_f: info.f,
                path_rms_m: f64::NAN,
                violation: info.violation,
                solve: None,
                sqp: None,
                info: Some(info),
            })
        };
        match rqp::solve_with_observer(&mut problem, &x_search, &solver, &mut obs) {
            Ok(sol) => {
                rqp_status = format!("{:?}", sol.status);
                rqp_iterations = sol.iterations;
                qp_solves = sol.counts.qp_solves;
                let feasible = row_check(&mut problem, &sol.x, settings.feasibility_tolerance)?.0;
                if feasible && sol.x[0] <= x_search[0] + settings.search.t_tolerance {
                    x_final = sol.x.clone();
                    rqp_converged = sol.converged();
                }
            }
            Err(e) => rqp_status = format!("failed: {e}"),
        }
    }
    iterations += rqp_iterations;
    let (feasible, values) = row_check(&mut problem, &x_final, settings.feasibility_tolerance)?;
    let converged = feasible && (rqp_converged || sqp.converged());
    let status = format!(
        "SQP {:?} after {} iterations (optimality {:.1e}); RQP {rqp_status} after {rqp_iterations} iterations",
        sqp.status,
        sqp.iterations,
        sqp.optimality,
    );
    let solve_seconds = start.elapsed().as_secs_f64();
    let counts = problem.sim.counts();
    let work = WorkCounts {
        simulations: counts.simulations,
        sensitivity_passes: counts.sensitivity_passes,
        newton_iterations: counts.newton_iterations,
        solver_iterations: iterations,
        qp_solves,
        failed_evaluations: problem.failures,
        simulation_seconds: counts.simulation_time.as_secs_f64(),
        sensitivity_seconds: counts.sensitivity_time.as_secs_f64(),
        hessian_passes: sqp.hessian_passes,
        hessian_seconds: sqp.hessian_seconds,
        solver_seconds: (solve_seconds
            - counts.simulation_time.as_secs_f64()
            - counts.sensitivity_time.as_secs_f64()
            - sqp.hessian_seconds)
            .max(0.0),
    };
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
            converged,
            feasible,
            status,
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
