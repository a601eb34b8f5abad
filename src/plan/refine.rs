//! The refinement of [`super::optimize`]: while the optimum's replay in continuous time
//! ([`super::verify`]) does not hold, the problem is solved again, warm, with a finer
//! transcription or more modes at rest, by the rule of [`super::RefineSettings`].

use super::rest::RestCondition;
use super::result::{Level, OptimizeResult, WorkCounts};
use super::sim::Defect;
use super::solve::{history_entry, set_up, solve, Progress};
use super::verify::{mode_rings, ModeRing};
use super::{OptimizeSettings, PlanError, PlanStatus};
use crate::dynamics::State;
use crate::Robot;
use std::time::Instant;

/// The solve, then the re-solves of [`super::RefineSettings`] while the replay does not
/// hold; the last result, with every level's record and the work of all of them.
pub(crate) fn refine(
    robot: &Robot,
    settings: &OptimizeSettings,
    warm: Option<&[f64]>,
    progress: &mut dyn FnMut(&Progress) -> rqp::Action,
) -> Result<OptimizeResult, PlanError> {
    let start = Instant::now();
    // Every report, over all levels, is also kept as the result's history.
    let mut history = Vec::new();
    let mut record = |p: &Progress| {
        history.push(history_entry(p, history.last()));
        progress(p)
    };
    let mut r = refine_levels(robot, settings, warm, &mut record)?;
    r.history = history;
    r.solve_seconds = start.elapsed().as_secs_f64();
    Ok(r)
}

/// The levels of [`refine`].
fn refine_levels(
    robot: &Robot,
    settings: &OptimizeSettings,
    warm: Option<&[f64]>,
    progress: &mut dyn FnMut(&Progress) -> rqp::Action,
) -> Result<OptimizeResult, PlanError> {
    let start = Instant::now();
    let mut s = first_level(robot, settings)?;
    let mut levels = Vec::new();
    let mut work = WorkCounts::default();
    let mut iterations = 0;
    let mut defect: Option<Defect> = None;
    // The Newton method's last Hessian, carried to the next level (same decision vector).
    let mut hessian = None;
    // Set when a 4-fold warm start has failed: later levels double the steps only.
    let mut quadruple_failed = false;
    let mut r = solve(
        robot,
        &s,
        warm,
        defect.as_ref(),
        false,
        &mut hessian,
        &mut work,
        progress,
    )?;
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
            work: r.work,
        });
        if r.replay_failures.is_empty()
            || !r.status.feasible()
            || r.stopped
            || levels.len() >= settings.refine.max_levels
        {
            break;
        }
        let Some((next, correct)) = next_level(robot, &s, &r, !quadruple_failed)? else {
            break;
        };
        // A level with the same rest rows must start from the last optimum restored at
        // its t_f (a correction too large for that ends the refinement); new rest rows may
        // take the continuation from it.
        let warm_only = correct && next.cutoff_hz == s.cutoff_hz;
        let quadrupled = !correct && next.steps == 4 * s.steps;
        let last_steps = s.steps;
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
        // Four times the steps only from the last optimum restored (with new rest rows the
        // continuation at 4 times the steps costs more than a level at twice them: on the
        // 0.2 m line 34 s and 0.4329 s against 21 s and 0.4236 s); else twice the steps.
        // Once one has failed, the optimum is too sensitive to the steps for the next to
        // hold either (0.5 kg payload: 200 → 800 and 400 → 1600 both failed, 1.9 and 4.7 s).
        let mut outcome = None;
        if quadrupled {
            let warm = Some(r.x.as_slice());
            match solve(
                robot,
                &s,
                warm,
                None,
                true,
                &mut hessian,
                &mut work,
                progress,
            ) {
                Err(PlanError::WarmStart(_)) => {
                    s.steps = 2 * last_steps;
                    quadruple_failed = true;
                }
                other => outcome = Some(other),
            }
        }
        let outcome = match outcome {
            Some(o) => o,
            None => solve(
                robot,
                &s,
                Some(&r.x),
                defect.as_ref(),
                warm_only,
                &mut hessian,
                &mut work,
                progress,
            ),
        };
        let failure = match outcome {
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

/// The first level's settings: at least
/// [`super::RefineSettings::min_steps_per_knot_interval`] steps per knot interval, the
/// cutoff of [`prior_cutoff`].
fn first_level(robot: &Robot, settings: &OptimizeSettings) -> Result<OptimizeSettings, PlanError> {
    let mut s = settings.clone();
    s.steps = s
        .steps
        .max(s.refine.min_steps_per_knot_interval * s.knots.saturating_sub(1));
    s.cutoff_hz = prior_cutoff(robot, &s)?;
    Ok(s)
}

/// The first level's cutoff: `s.cutoff_hz`, raised by the a priori rule of
/// [`super::RefineSettings::prior_rest_hz_per_knot_rate`] (modal rest with adaptive rest
/// only).
fn prior_cutoff(robot: &Robot, s: &OptimizeSettings) -> Result<f64, PlanError> {
    let q = &s.refine;
    if s.rest != RestCondition::Modal || !q.adaptive_rest || q.prior_rest_hz_per_knot_rate == 0.0 {
        return Ok(s.cutoff_hz);
    }
    let setup = set_up(robot, s)?;
    let limit = q.prior_rest_hz_per_knot_rate * (s.knots - 1) as f64 / setup.rigid.t_f;
    let hz = &setup.problem.rest.frequencies_hz;
    let flexible = &hz[2.min(hz.len())..];
    Ok(match flexible.iter().rposition(|&f| f <= limit) {
        Some(i) if flexible[i] >= s.cutoff_hz => {
            let above = flexible.get(i + 1).map_or(2.0 * flexible[i], |f| *f);
            0.5 * (flexible[i] + above)
        }
        _ => s.cutoff_hz,
    })
}

/// The settings of the next level by the rule of [`super::RefineSettings`], and whether its
/// transcription is corrected by the [`Defect`] at the optimum (`None`: no rule applies).
/// `quadruple`: four times the steps may be chosen.
fn next_level(
    robot: &Robot,
    s: &OptimizeSettings,
    r: &OptimizeResult,
    quadruple: bool,
) -> Result<Option<(OptimizeSettings, bool)>, PlanError> {
    let q = &s.refine;
    let mut next = s.clone();
    let modes = &r.replay_modes;
    let ringing = |m: &ModeRing| m.tip_amplitude_m > q.ring_threshold_m;
    // The rows the transcription promised and the replay breaks: the final tip, the path,
    // and the modes already at rest (the rigid modes included).
    let broken = Broken {
        tip: r.replay_final_tip_error_m > s.verify.tip_tolerance,
        path: r.replay_failures.iter().any(|f| f.starts_with("path")),
        modes: modes
            .iter()
            .enumerate()
            .filter(|(i, m)| (*i < 2 || m.hz < s.cutoff_hz) && ringing(m))
            .map(|(i, _)| i)
            .collect(),
    };
    let mut changed = false;
    if broken.any() && !q.defect_correction && 2 * s.steps <= q.max_steps {
        // A finer transcription only where the transcription's own error estimate, the
        // same torques on twice the steps, reproduces the broken rows; a failure that the
        // finer grid does not see is not the grid's.
        if finer_grid_explains(robot, s, r, &broken)? {
            next.steps = step_factor(s, r, &broken, quadruple) * s.steps;
            changed = true;
        }
    }
    // In the same level, the modes that ring above the cutoff join the rest rows.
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
        return Ok(Some((next, true)));
    }
    Ok(changed.then_some((next, false)))
}

/// How many times the steps of the next level: 2, or 4 where the trapezoidal rule's error,
/// falling as 1/m² with m times the steps, must fall more than 4-fold for the worst broken
/// row to hold (its error, the replay's value less the transcription's, against the margin
/// its acceptance test leaves: the final tip error against 0.5 mm, the path RMS against
/// 1.05 × the tolerance, a mode's tip motion against the ring threshold), within
/// [`super::RefineSettings::max_steps`] and when `quadruple` (false once a 4-fold warm
/// start has failed in this solve). On the default line the 200-step optimum's path
/// RMS is 1.774 mm in the replay (0.774 mm of error against a margin of 0.05 mm): 4-fold
/// steps, 200 → 800, where doubling needed two levels.
fn step_factor(
    s: &OptimizeSettings,
    r: &OptimizeResult,
    broken: &Broken,
    quadruple: bool,
) -> usize {
    let v = &s.verify;
    let ratio = |replay: f64, own: f64, limit: f64| (replay - own) / (limit - own).max(1e-12);
    let path_limit = v.path_factor * r.path_rms_m.max(s.path.rms(r.t_f));
    let mut worst = 0.0f64;
    if broken.tip {
        worst = worst.max(ratio(
            r.replay_final_tip_error_m,
            r.final_tip_error_m,
            v.tip_tolerance,
        ));
    }
    if broken.path {
        worst = worst.max(ratio(r.replay_path_rms_m, r.path_rms_m, path_limit));
    }
    for &i in &broken.modes {
        let ring = r.replay_modes[i].tip_amplitude_m;
        worst = worst.max(ratio(ring, 0.0, s.refine.ring_threshold_m));
    }
    if quadruple && worst > 4.0 && 4 * s.steps <= s.refine.max_steps {
        4
    } else {
        2
    }
}

/// The rows a replay breaks that the transcription had met.
struct Broken {
    tip: bool,
    path: bool,
    /// Indices into [`OptimizeResult::replay_modes`] of the modes at rest that ring.
    modes: Vec<usize>,
}

impl Broken {
    fn any(&self) -> bool {
        self.tip || self.path || !self.modes.is_empty()
    }
}

/// Whether the transcription with twice the steps, run at the optimum `r.x`, brings some
/// broken row at least [`super::RefineSettings::explained_share`] of the way from the
/// transcription's value to the replay's: the final tip error, the path RMS, or a mode's
/// tip motion (projected as in [`super::verify::mode_rings`]; the transcription met that
/// mode's rest rows, so its own value is taken as zero).
fn finer_grid_explains(
    robot: &Robot,
    s: &OptimizeSettings,
    r: &OptimizeResult,
    broken: &Broken,
) -> Result<bool, PlanError> {
    let mut fine = s.clone();
    fine.steps = 2 * s.steps;
    let mut setup = set_up(robot, &fine)?;
    let problem = &mut setup.problem;
    let pass = problem.sim.run(&r.x, false)?;
    let state = State {
        t: r.t_f,
        theta: pass.theta.clone(),
        rate: pass.rate.clone(),
        accel: pass.accel.clone(),
    };
    let path_rms = (pass.path_integral / r.t_f).sqrt();
    let model = &problem.sim.model;
    let tip = model.tip(&state.theta);
    let target = problem.target;
    let tip_error = (tip[0] - target[0]).hypot(tip[1] - target[1]);
    let rings = mode_rings(model, &problem.rest.theta_end, &state, s.vibration_window)?;
    let share = s.refine.explained_share;
    // The finer grid closes at least `share` of the gap to the replay (a finer grid that
    // moves the row as far the other way, as the stiff brackets' modes make it on a short
    // slew, does not).
    let explains = |fine: f64, own: f64, replay: f64| {
        (fine - replay).abs() <= (1.0 - share) * (own - replay).abs()
    };
    Ok(
        (broken.tip && explains(tip_error, r.final_tip_error_m, r.replay_final_tip_error_m))
            || (broken.path && explains(path_rms, r.path_rms_m, r.replay_path_rms_m))
            || broken.modes.iter().any(|&i| {
                rings.get(i).is_some_and(|m| {
                    explains(m.tip_amplitude_m, 0.0, r.replay_modes[i].tip_amplitude_m)
                })
            }),
    )
}

#[cfg(test)]
mod tests {
    use super::first_level;
    use crate::plan::OptimizeSettings;
    use crate::Robot;

    fn line(a: [f64; 2], b: [f64; 2]) -> Robot {
        let mut robot = Robot::sandia();
        robot.maneuver.start = a;
        robot.maneuver.end = b;
        robot
    }

    /// The a priori rest: on the default line (rigid bound 0.913 s, knot rate 21.9 Hz) the
    /// 25 Hz cutoff stands; on the 20 mm line (0.1297 s, 154 Hz) it moves midway between
    /// the 92.9 Hz mode and the 160.9 Hz one; a given cutoff (adaptive rest off) stays.
    #[test]
    fn the_first_level_rests_the_modes_below_the_knot_rate() {
        let s = OptimizeSettings::default();
        let default = first_level(&Robot::sandia(), &s).unwrap();
        assert_eq!(default.cutoff_hz, 25.0);
        assert_eq!(default.steps, 200);
        let short = first_level(&line([0.8, -0.01], [0.8, 0.01]), &s).unwrap();
        assert!(
            (short.cutoff_hz - 0.5 * (92.9 + 160.9)).abs() < 0.5,
            "{}",
            short.cutoff_hz
        );
        let mut fixed = s.clone();
        fixed.refine.adaptive_rest = false;
        let kept = first_level(&line([0.8, -0.01], [0.8, 0.01]), &fixed).unwrap();
        assert_eq!(kept.cutoff_hz, 25.0);
    }

    /// 41 knots: 400 steps (10 per knot interval); 11 knots keep the 200 given; with the
    /// rule off the steps are as given.
    #[test]
    fn the_first_level_has_ten_steps_per_knot_interval() {
        let robot = Robot::sandia();
        let mut s = OptimizeSettings {
            knots: 41,
            ..OptimizeSettings::default()
        };
        assert_eq!(first_level(&robot, &s).unwrap().steps, 400);
        s.knots = 11;
        assert_eq!(first_level(&robot, &s).unwrap().steps, 200);
        s.knots = 41;
        s.refine.min_steps_per_knot_interval = 0;
        assert_eq!(first_level(&robot, &s).unwrap().steps, 200);
    }
}
