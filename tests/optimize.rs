//! The minimum-time straight-line problem (Eq. 2, 3) end to end: the default problem from
//! a cold start, replay through `simulate`, the three rest conditions with their residual
//! vibration, another line, and the infeasible requests.

mod common;

use common::replay::torque_law_history;
use flexslew::plan::{
    optimize, optimize_from, OptimizeResult, OptimizeSettings, PlanError, RefineSettings,
    RestCondition, SqpSettings,
};
use flexslew::trajectory::Trajectory;
use flexslew::Robot;

fn solve(robot: &Robot, settings: &OptimizeSettings) -> OptimizeResult {
    optimize(robot, settings, &mut |_| rqp::Action::Continue).expect("optimize runs")
}

/// Constraints of the formulation met at the optimum.
fn assert_feasible(r: &OptimizeResult, what: &str) {
    assert!(
        r.final_tip_error_m < 1e-4,
        "{what}: final tip error {} m",
        r.final_tip_error_m
    );
    assert!(
        r.path_rms_m <= 1e-3 * (1.0 + 1e-6),
        "{what}: path RMS {} m",
        r.path_rms_m
    );
    assert!(r.violations.is_empty(), "{what}: {:?}", r.violations);
}

#[test]
fn default_problem_from_cold_start_and_replay() {
    // The default robot, planned at 90 % of the torque limits (the servos' headroom).
    let robot = Robot::sandia();
    let settings = OptimizeSettings::default();
    let r = solve(&robot, &settings);
    assert_feasible(&r, "modal");
    // The default arm's rigid-arm bound at the full limits is about 0.866 s, at 90 % of
    // them 0.866/√0.9 s; the flexible optimum lies above it, near 0.94 s; the Newton method
    // must end at a KKT point by its test.
    assert!(
        (r.rigid_bound_t_f - 0.866 / 0.9f64.sqrt()).abs() < 0.005,
        "{}",
        r.rigid_bound_t_f
    );
    assert!(r.t_f > r.rigid_bound_t_f && r.t_f < 0.96, "t_f {} s", r.t_f);
    assert!(r.status.converged(), "{}", r.status);
    // The first level, the plain 200-step transcription, ends where rqp's Newton method
    // has it (0.9393 s; at the full limits 0.8872 s); its optimum does not hold in
    // continuous time, and the finer levels after it pay for the accuracy in t_f.
    let first = &r.levels[0];
    assert!(
        (first.t_f - 0.9393).abs() <= 1e-4,
        "first level t_f {} s",
        first.t_f
    );
    assert!(!first.corrected && first.replay_residual_vibration_m > 5e-4);
    let last = r.levels.last().unwrap();
    assert!(r.levels.len() >= 2 && last.steps >= 400 && !last.corrected);
    // The 200-step optimum's replay misses the path margin (0.05 mm) some 15-fold: the
    // next level has 4 times the steps, and it holds.
    assert_eq!(
        r.levels.iter().map(|l| l.steps).collect::<Vec<_>>(),
        [200, 800]
    );
    assert!(
        matches!(r.newton_status, Some(rqp::Status::Converged)),
        "{:?}",
        r.newton_status
    );
    // The replay holds.
    assert!(r.replay_failures.is_empty(), "{:?}", r.replay_failures);
    assert!(r.replay_final_tip_error_m <= 5e-4 && r.replay_residual_vibration_m <= 5e-4);
    assert!(r.replay_path_rms_m <= 1.05e-3, "{}", r.replay_path_rms_m);
    assert!(r.replay_error_estimate_m <= 5e-5 && r.replay_step_s <= 1.25e-4);
    // Issue requirement: the joints at rest at t_f.
    assert!(
        r.final_joint_rates.iter().all(|v| v.abs() < 1e-3),
        "final joint rates {:?}",
        r.final_joint_rates
    );
    assert!(
        r.residual_vibration_m < 1e-3,
        "residual vibration {} m",
        r.residual_vibration_m
    );
    // Torques within the limits by construction (Eq. 2) and zero at both ends.
    for s in &r.trajectory.samples {
        assert!(s.tau1.abs() <= 7.0 + 1e-12 && s.tau2.abs() <= 2.25 + 1e-12);
    }
    assert!(r.trajectory.samples[0].tau1.abs() < 1e-12);

    // Warm start from the optimum in its own transcription and rest rows: the Newton
    // method's test passes at once, t_f unchanged, and the replay holds again.
    let at_last = OptimizeSettings {
        steps: last.steps,
        cutoff_hz: last.cutoff_hz,
        ..OptimizeSettings::default()
    };
    let again = optimize_from(&robot, &at_last, &r.x, &mut |_| rqp::Action::Continue).unwrap();
    assert!(again.status.converged(), "{}", again.status);
    assert!(
        (again.t_f - r.t_f).abs() < 1e-6,
        "{} vs {}",
        again.t_f,
        r.t_f
    );
    assert!(again.search.is_empty() && again.levels.len() == 1);
    assert!(
        again.work.hessian_passes <= 2 * r.x.len(),
        "{} Hessian passes",
        again.work.hessian_passes
    );
    let first_level = OptimizeSettings {
        refine: RefineSettings {
            max_levels: 1,
            ..RefineSettings::default()
        },
        ..OptimizeSettings::default()
    };
    // A warm start that cannot be restored at its t_f (5 % below the optimum) goes through
    // the continuation from it and still ends feasible, near the same optimum.
    let mut short = r.x.clone();
    short[0] *= 0.95;
    let from_short =
        optimize_from(&robot, &first_level, &short, &mut |_| rqp::Action::Continue).unwrap();
    assert_feasible(&from_short, "warm start below the optimum");
    assert!(!from_short.search.is_empty());
    assert!(
        from_short.t_f > r.rigid_bound_t_f && from_short.t_f < 0.96,
        "{}",
        from_short.t_f
    );

    // The trajectory file is the executed motion: read back, its tip path is that of the
    // torque law re-simulated independently (`simulate`, uniform steps of half the
    // replay's), within the replay's error estimate.
    let h = 0.5 * r.replay_step_s;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("trajectory.csv");
    r.trajectory.write_csv(&path).unwrap();
    let traj = Trajectory::read_csv(&path).unwrap();
    assert_eq!(traj.samples.len(), r.trajectory.samples.len());
    let hist = torque_law_history(&robot, &settings, &r, traj.duration(), h);
    let per_ms = (1e-3 / h).round() as usize;
    let mut worst: f64 = 0.0;
    for (i, s) in traj.samples.iter().enumerate() {
        let k = i * per_ms;
        assert!((hist.t[k] - s.t).abs() < 1e-9);
        worst = worst.max((hist.tip_x[k] - s.tip_x).hypot(hist.tip_y[k] - s.tip_y));
    }
    assert!(
        worst <= 3.0 * r.replay_error_estimate_m + 1e-5,
        "trajectory vs independent replay: {worst} m (estimate {} m)",
        r.replay_error_estimate_m
    );
    // ... and it agrees with the summary at t_f: the first sample at or after t_f is within
    // one sample's motion of the replay's final state.
    let end = traj.samples.iter().find(|s| s.t >= r.t_f - 1e-12).unwrap();
    let b = robot.maneuver.end;
    let e = (end.tip_x - b[0]).hypot(end.tip_y - b[1]);
    assert!(e <= r.replay_residual_vibration_m + 1e-12, "{e}");
    for j in 0..2 {
        let q = [end.q1dot, end.q2dot][j];
        assert!(
            (q - r.replay_final_joint_rates[j]).abs() < 0.05,
            "joint {j}: {q} rad/s at {} s vs {} rad/s at t_f",
            end.t,
            r.replay_final_joint_rates[j]
        );
    }
}

#[test]
fn rest_conditions_and_their_residual_vibration() {
    let robot = Robot::sandia();
    // Both solves at once (one per core), with a shorter SQP phase: this test is about
    // the rest conditions' end states, not the last digits of t_f.
    let out: Vec<(RestCondition, OptimizeResult)> = std::thread::scope(|scope| {
        let handles: Vec<_> = [RestCondition::Joints, RestCondition::Exact]
            .into_iter()
            .map(|rest| {
                let robot = &robot;
                scope.spawn(move || {
                    let settings = OptimizeSettings {
                        rest,
                        sqp: SqpSettings {
                            max_iterations: 30,
                            ..SqpSettings::default()
                        },
                        rqp_iterations: 0,
                        refine: RefineSettings {
                            max_levels: 1,
                            ..RefineSettings::default()
                        },
                        ..OptimizeSettings::default()
                    };
                    (rest, solve(robot, &settings))
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    for (rest, r) in &out {
        assert_feasible(r, rest.name());
    }
    let joints = &out[0].1;
    let exact = &out[1].1;
    // The paper's point constraints hold at t_f ...
    assert!(joints.final_joint_rates.iter().all(|v| v.abs() < 1e-6));
    // ... and exact rest leaves no motion at all after t_f.
    assert!(
        exact.residual_vibration_m < 1e-4,
        "exact rest: residual vibration {} m",
        exact.residual_vibration_m
    );
    assert!(exact.final_joint_rates.iter().all(|v| v.abs() < 1e-6));
    // Reported, not assumed: the joint-rest solution keeps moving after t_f.
    assert!(joints.residual_vibration_m.is_finite() && joints.residual_vibration_m > 0.0);
}

#[test]
fn a_diagonal_line_converges() {
    let mut robot = Robot::sandia();
    robot.maneuver.start = [0.5, -0.5];
    robot.maneuver.end = [0.9, 0.3];
    let settings = OptimizeSettings {
        sqp: SqpSettings {
            max_iterations: 40,
            ..SqpSettings::default()
        },
        rqp_iterations: 0,
        refine: RefineSettings {
            max_levels: 1,
            ..RefineSettings::default()
        },
        ..OptimizeSettings::default()
    };
    let r = solve(&robot, &settings);
    assert_feasible(&r, "diagonal");
    assert!(
        r.t_f > r.rigid_bound_t_f,
        "{} vs {}",
        r.t_f,
        r.rigid_bound_t_f
    );
}

#[test]
fn a_stop_from_the_progress_callback_ends_the_continuation_with_its_point() {
    let mut reports = 0;
    let r = optimize(&Robot::sandia(), &OptimizeSettings::default(), &mut |_| {
        reports += 1;
        rqp::Action::Stop
    })
    .unwrap();
    // One fixed-t_f solve reported, then no solver phase.
    assert_eq!(reports, 1);
    assert!(r.status.reason().contains("stopped"), "{}", r.status);
    assert!(!r.status.converged());
    assert_eq!(
        (r.newton_status.clone(), r.rqp_status.clone()),
        (None, None)
    );
    assert!(r.t_f.is_finite() && r.x.iter().all(|v| v.is_finite()));
}

#[test]
fn unreachable_end_point_is_a_clear_error() {
    let mut robot = Robot::sandia();
    robot.maneuver.end = [1.2, 0.3];
    let e = optimize(&robot, &OptimizeSettings::default(), &mut |_| {
        rqp::Action::Continue
    })
    .unwrap_err();
    assert!(
        matches!(e, PlanError::Unreachable { which: "end", .. }),
        "{e}"
    );
    let msg = e.to_string();
    assert!(
        msg.contains("outside the workspace") && msg.contains("1.072"),
        "{msg}"
    );
}

#[test]
fn impossible_torque_limits_are_a_clear_error() {
    let mut robot = Robot::sandia();
    robot.motors[0].torque_max = 1e-4;
    robot.motors[1].torque_max = 1e-4;
    let e = optimize(&robot, &OptimizeSettings::default(), &mut |_| {
        rqp::Action::Continue
    })
    .unwrap_err();
    assert!(matches!(e, PlanError::TorqueLimits { .. }), "{e}");
    assert!(e.to_string().contains("too small"), "{e}");
}

#[test]
fn bad_settings_name_the_field() {
    let settings = OptimizeSettings {
        knots: 2,
        ..OptimizeSettings::default()
    };
    let e = optimize(&Robot::sandia(), &settings, &mut |_| rqp::Action::Continue).unwrap_err();
    assert!(e.to_string().contains("`knots` = 2"), "{e}");
    let settings = OptimizeSettings {
        sqp: SqpSettings {
            hessian_step: 0.0,
            ..SqpSettings::default()
        },
        ..OptimizeSettings::default()
    };
    let e = optimize(&Robot::sandia(), &settings, &mut |_| rqp::Action::Continue).unwrap_err();
    assert!(e.to_string().contains("`sqp.hessian_step` = 0"), "{e}");
    // A warm start of the wrong length, or with t_f out of bounds, is named as such.
    let settings = OptimizeSettings::default();
    let e = optimize_from(&Robot::sandia(), &settings, &[0.9, 0.1], &mut |_| {
        rqp::Action::Continue
    })
    .unwrap_err();
    assert!(matches!(e, PlanError::WarmStart(_)), "{e}");
    assert!(e.to_string().contains("2 entries, expected 39"), "{e}");
    let mut x = vec![0.0; 39];
    x[0] = 100.0;
    let e = optimize_from(&Robot::sandia(), &settings, &x, &mut |_| {
        rqp::Action::Continue
    })
    .unwrap_err();
    assert!(e.to_string().contains("outside"), "{e}");
}
