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
use super::result::{Level, OptimizeResult, WorkCounts};
use super::rigid::RigidArm;
use super::sim::{Defect, Simulator};
use super::topp::{time_optimal, time_optimal_first_order, RigidOptimum};
use super::verify::ModeRing;
use super::{OptimizeSettings, PlanError, PlanStatus};
use crate::fem::FeModel;
use crate::Robot;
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
    refine(robot, settings, None, progress)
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
    refine(robot, settings, Some(x0), progress)
}

/// The solve, then the re-solves of [`super::RefineSettings`] while the replay does not
/// hold; the last result, with every level's record and the work of all of them.
fn refine(
    robot: &Robot,
    settings: &OptimizeSettings,
    warm: Option<&[f64]>,
    progress: &mut dyn FnMut(&Progress) -> rqp::Action,
) -> Result<OptimizeResult, PlanError> {
    let start = Instant::now();
    let mut s = settings.clone();
    let mut levels = Vec::new();
    let mut work = WorkCounts::default();
    let mut iterations = 0;
    let mut defect: Option<Defect> = None;
    let mut r = solve(robot, &s, warm, defect.as_ref(), false, progress)?;
    loop {
        work.add(&r.work);
        iterations += r.iterations;
        levels.push(Level {
            steps: s.steps,
            cutoff_hz: s.cutoff_hz,
            t_f: r.t_f,
            status: r.status.name().into(),
            iterations: r.iterations,
            solve_seconds: r.solve_seconds,
            replay_final_tip_error_m: r.replay_final_tip_error_m,
            replay_residual_vibration_m: r.replay_residual_vibration_m,
            replay_path_rms_m: r.replay_path_rms_m,
            corrected: defect.is_some(),
        });
        if r.replay_failures.is_empty()
            || !r.status.feasible()
            || r.stopped
            || levels.len() >= settings.refine.max_levels
        {
            break;
        }
        let Some((next, correct)) = next_level(&s, &r) else {
            break;
        };
        // A level with the same rest rows must start from the last optimum restored at
        // its t_f (a correction too large for that ends the refinement); new rest rows may
        // take the continuation from it.
        let warm_only = correct && next.cutoff_hz == s.cutoff_hz;
        s = next;
        if correct {
            // The corrections at the optimum, for the next level's transcription.
            let setup = set_up(robot, &s)?;
            let per_step = (r.t_f / (s.steps as f64 * r.replay_step_s)).ceil() as usize;
            match setup.problem.sim.defect_at(&r.x, per_step) {
                Ok(d) => defect = Some(d),
                Err(_) => break,
            }
        } else {
            defect = None;
        }
        let failure = match solve(robot, &s, Some(&r.x), defect.as_ref(), warm_only, progress) {
            Ok(next) if next.status.feasible() => {
                r = next;
                None
            }
            Ok(next) => {
                work.add(&next.work);
                Some(next.status.to_string())
            }
            Err(e) => Some(e.to_string()),
        };
        match failure {
            None => {}
            Some(e) => {
                // The last level's result stands, with why the next one did not hold.
                let why = format!(
                    "refinement stopped: the level with {} steps, cutoff {:.1} Hz{} failed: {e}",
                    s.steps,
                    s.cutoff_hz,
                    if defect.is_some() { ", corrected" } else { "" }
                );
                r.status = match r.status {
                    PlanStatus::Converged { reason } => PlanStatus::Feasible {
                        reason: format!("{reason}; {why}"),
                    },
                    PlanStatus::Feasible { reason } => PlanStatus::Feasible {
                        reason: format!("{reason}; {why}"),
                    },
                    PlanStatus::Infeasible { reason } => PlanStatus::Infeasible {
                        reason: format!("{reason}; {why}"),
                    },
                };
                break;
            }
        }
    }
    r.levels = levels;
    r.work = work;
    r.iterations = iterations;
    r.solve_seconds = start.elapsed().as_secs_f64();
    Ok(r)
}

/// The settings of the next level by the rule of [`super::RefineSettings`], and whether its
/// transcription is corrected by the [`Defect`] at the optimum (`None`: no rule applies).
fn next_level(s: &OptimizeSettings, r: &OptimizeResult) -> Option<(OptimizeSettings, bool)> {
    let q = &s.refine;
    let mut next = s.clone();
    let modes = &r.replay_modes;
    let ringing = |m: &ModeRing| m.tip_amplitude_m > q.ring_threshold_m;
    // The transcription's error shows in the rows it should have met: the final tip, the
    // path, and the modes already at rest (the rigid modes included).
    let transcription = r.replay_final_tip_error_m > s.verify.tip_tolerance
        || r.replay_failures.iter().any(|f| f.starts_with("path"))
        || modes
            .iter()
            .take_while(|m| m.hz < s.cutoff_hz)
            .any(|m| ringing(m));
    if transcription && !q.defect_correction && 2 * s.steps <= q.max_steps {
        // A finer transcription first: on a coarse grid the modes above the cutoff may
        // ring only in the transcription's error.
        next.steps = 2 * s.steps;
        return Some((next, false));
    }
    let mut changed = false;
    if s.rest == RestCondition::Modal && q.adaptive_rest {
        let limit = q.max_rest_hz_per_knot_rate * (s.knots - 1) as f64 / r.t_f;
        let flexible = &modes[2.min(modes.len())..];
        if let Some(i) = flexible
            .iter()
            .rposition(|m| m.hz >= s.cutoff_hz && m.hz <= limit && ringing(m))
        {
            let f = flexible[i].hz;
            let above = flexible.get(i + 1).map_or(2.0 * f, |m| m.hz);
            next.cutoff_hz = 0.5 * (f + above);
            changed = true;
        }
    }
    if q.defect_correction {
        return Some((next, true));
    }
    changed.then_some((next, false))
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
