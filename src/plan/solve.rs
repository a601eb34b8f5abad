//! [`optimize`]: the minimum-time slew from a cold start.
//!
//! 1. Inverse kinematics of the undeformed arm at A and B (an end point outside the
//!    workspace is an error before anything else);
//! 2. the rigid-arm time-optimal solution along AB under the torque limits: the rigid bound
//!    on t_f (too long a bound means the limits are too small: an error);
//! 3. initial guess: the rigid solution under a fraction of the limits, α = asin(τ/τ_max)
//!    sampled at the knots, t_f its duration;
//! 4. continuation: RQP solves with the path tolerance loosened, then tightened to the
//!    target, each from the previous optimum; if the last stage does not converge, the next
//!    initial guess is tried;
//! 5. the result: the optimum's constraint values, its 1 kHz trajectory and the residual
//!    vibration after t_f ([`super::output`]).

use super::controls::Controls;
use super::output;
use super::problem::SlewProblem;
use super::rest::{RestCondition, RestRows};
use super::rigid::RigidArm;
use super::sim::Simulator;
use super::topp::{time_optimal, RigidOptimum};
use super::{OptimizeSettings, PlanError};
use crate::fem::FeModel;
use crate::trajectory::Trajectory;
use crate::Robot;
use std::time::Instant;

/// What the progress callback sees at each solver iteration.
pub struct Progress<'a> {
    /// Initial guess number (from 0) and continuation stage number (from 0).
    pub guess: usize,
    pub stage: usize,
    /// Stages per guess.
    pub stages: usize,
    /// Path tolerance of this stage, as RMS m (or ε, m²·s, for a fixed integral).
    pub path_tolerance: f64,
    pub info: &'a rqp::IterationInfo<'a>,
}

/// One continuation stage.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct StageSummary {
    pub guess: usize,
    pub stage: usize,
    /// Path tolerance of this stage (RMS m, or ε m²·s).
    pub path_tolerance: f64,
    pub status: String,
    pub t_f: f64,
    pub iterations: usize,
    pub constraint_violation: f64,
}

/// Work done by a solve.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct WorkCounts {
    /// Simulations of the N Newmark steps (each with sensitivities during the solve).
    pub simulations: usize,
    pub sensitivity_passes: usize,
    pub newton_iterations: usize,
    pub solver_iterations: usize,
    pub qp_solves: usize,
    pub failed_evaluations: usize,
    /// Wall time in the Newmark steps, in the sensitivity recursion, and the rest (solver,
    /// set-up), s.
    pub simulation_seconds: f64,
    pub sensitivity_seconds: f64,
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
    /// The solver converged and the point satisfies every constraint.
    pub converged: bool,
    /// The solver's status of the last stage.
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
    /// Solver iterations over all stages and guesses.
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
    pub stages: Vec<StageSummary>,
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
    if !(rigid.t_f <= settings.max_final_time) {
        return Err(PlanError::TorqueLimits {
            tau_max,
            rigid_bound: rigid.t_f,
            max_final_time: settings.max_final_time,
        });
    }
    let model = FeModel::new(robot);
    let theta0 = model.undeformed(q_start);
    let theta_end = model.undeformed(q_end);
    let rest = RestRows::new(&model, settings.rest, &theta_end, settings.cutoff_hz)?;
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
    let rigid = time_optimal(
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

/// Whether solution `a` beats `b`: converged first, then shorter t_f, else less violation.
fn better(a: &rqp::Solution, b: &rqp::Solution) -> bool {
    match (a.converged(), b.converged()) {
        (true, false) => true,
        (false, true) => false,
        (true, true) => a.x[0] < b.x[0],
        (false, false) => a.constraint_violation < b.constraint_violation,
    }
}

/// Solve the minimum-time problem of DESIGN.md section 4 for `robot`'s maneuver.
///
/// `progress` is called at every solver iteration (return [`rqp::Action::Stop`] to stop).
pub fn optimize(
    robot: &Robot,
    settings: &OptimizeSettings,
    progress: &mut dyn FnMut(&Progress) -> rqp::Action,
) -> Result<OptimizeResult, PlanError> {
    let start = Instant::now();
    let Setup {
        mut problem, rigid, ..
    } = set_up(robot, settings)?;
    let mut stages = Vec::new();
    let mut iterations = 0;
    let mut qp_solves = 0;
    let mut best: Option<(bool, rqp::Solution)> = None;
    let n_stages = settings.continuation.len();
    for (guess, &fraction) in settings.guess_torque_fractions.iter().enumerate() {
        let mut x = initial_guess(robot, settings, &problem.sim.controls, fraction)?;
        let mut last: Option<rqp::Solution> = None;
        for (stage, &factor) in settings.continuation.iter().enumerate() {
            let path = settings.path.relaxed(factor);
            problem.path = path;
            let tol = match path {
                super::PathTolerance::Rms(r) => r,
                super::PathTolerance::Integral(e) => e,
            };
            let mut obs = |info: &rqp::IterationInfo| {
                progress(&Progress {
                    guess,
                    stage,
                    stages: n_stages,
                    path_tolerance: tol,
                    info,
                })
            };
            let sol = match rqp::solve_with_observer(&mut problem, &x, &settings.solver, &mut obs) {
                Ok(s) => s,
                Err(rqp::SolveError::StartEvaluation(msg))
                    if guess + 1 < settings.guess_torque_fractions.len() =>
                {
                    stages.push(StageSummary {
                        guess,
                        stage,
                        path_tolerance: tol,
                        status: format!("start evaluation failed: {msg}"),
                        t_f: x[0],
                        iterations: 0,
                        constraint_violation: f64::INFINITY,
                    });
                    last = None;
                    break;
                }
                Err(e) => return Err(e.into()),
            };
            iterations += sol.iterations;
            qp_solves += sol.counts.qp_solves;
            stages.push(StageSummary {
                guess,
                stage,
                path_tolerance: tol,
                status: format!("{:?}", sol.status),
                t_f: sol.x[0],
                iterations: sol.iterations,
                constraint_violation: sol.constraint_violation,
            });
            x.copy_from_slice(&sol.x);
            let stop = matches!(sol.status, rqp::Status::UserStop);
            last = Some(sol);
            if stop {
                break;
            }
        }
        if let Some(sol) = last {
            let ok = sol.converged();
            let better = best.as_ref().is_none_or(|(_, b)| better(&sol, b));
            let stop = matches!(sol.status, rqp::Status::UserStop);
            if better {
                best = Some((ok, sol));
            }
            if ok || stop {
                break;
            }
        }
    }
    let (converged, sol) = best.ok_or(PlanError::Setting {
        field: "guess_torque_fractions",
        value: format!("{:?}", settings.guess_torque_fractions),
        expected: "an initial guess whose simulation succeeds",
    })?;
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
        solver_seconds: (solve_seconds
            - counts.simulation_time.as_secs_f64()
            - counts.sensitivity_time.as_secs_f64())
        .max(0.0),
    };
    let tol = settings.solver.tol_feasibility;
    let names = problem.row_names();
    let violations = sol
        .violations(tol)
        .iter()
        .map(|v| {
            let idx = if v.kind == "c" {
                v.index
            } else {
                problem.n_eq() + v.index
            };
            format!(
                "{}: {:.3e} ({})",
                names.get(idx).map(String::as_str).unwrap_or("?"),
                v.value,
                if v.kind == "c" {
                    "should be 0"
                } else {
                    "should be ≥ 0"
                }
            )
        })
        .collect();
    let mut constraints: Vec<(String, f64)> = Vec::new();
    for (i, v) in sol.c.iter().enumerate() {
        constraints.push((names[i].clone(), *v));
    }
    constraints.push((names[problem.n_eq()].clone(), sol.g[0]));
    output::finish(
        robot,
        settings,
        &mut problem,
        &sol,
        output::Meta {
            converged,
            rigid_bound_t_f: rigid.t_f,
            iterations,
            solve_seconds,
            work,
            constraints,
            violations,
            stages,
        },
    )
}
