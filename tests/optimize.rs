//! The minimum-time straight-line problem (Eq. 2, 3) end to end: the default problem from
//! a cold start, replay through `simulate`, the three rest conditions with their residual
//! vibration, another line, and the infeasible requests.

use flexslew::dynamics::{simulate, Newmark};
use flexslew::plan::output::torque_law;
use flexslew::plan::{
    optimize, optimize_from, Controls, OptimizeResult, OptimizeSettings, PlanError, RestCondition,
    SqpSettings,
};
use flexslew::trajectory::Trajectory;
use flexslew::Robot;
use nalgebra::DVector;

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
    // Planned at the full torque limits (the robot file's default plans at 90 % of them, for
    // the servos' headroom): the problem whose optimum is known, 0.8872 s.
    let mut robot = Robot::sandia();
    for m in &mut robot.motors {
        m.planning_fraction = 1.0;
    }
    let settings = OptimizeSettings::default();
    let r = solve(&robot, &settings);
    assert_feasible(&r, "modal");
    // The default arm's rigid-arm bound is about 0.87 s; the flexible optimum lies above
    // it, near 0.89 s; the SQP must end at a KKT point by its test.
    assert!(
        (r.rigid_bound_t_f - 0.866).abs() < 0.005,
        "{}",
        r.rigid_bound_t_f
    );
    assert!(r.t_f > r.rigid_bound_t_f && r.t_f < 0.89, "t_f {} s", r.t_f);
    assert!(r.status.converged(), "{}", r.status);
    // The optimum through rqp's Newton method: where the planner's own SQP had it.
    assert!((r.t_f - 0.8872).abs() <= 1e-4, "t_f {} s", r.t_f);
    assert!(
        matches!(r.newton_status, Some(rqp::Status::Converged)),
        "{:?}",
        r.newton_status
    );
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

    // Warm start from the optimum: the SQP's test passes at once, t_f unchanged.
    let again = optimize_from(&robot, &settings, &r.x, &mut |_| rqp::Action::Continue).unwrap();
    assert!(again.status.converged(), "{}", again.status);
    assert!(
        (again.t_f - r.t_f).abs() < 1e-6,
        "{} vs {}",
        again.t_f,
        r.t_f
    );
    assert!(again.search.is_empty());
    assert!(
        again.work.hessian_passes <= 2 * r.x.len(),
        "{} Hessian passes",
        again.work.hessian_passes
    );
    // A warm start that cannot be restored at its t_f (5 % below the optimum) goes through
    // the continuation from it and still ends feasible, near the same optimum.
    let mut short = r.x.clone();
    short[0] *= 0.95;
    let from_short =
        optimize_from(&robot, &settings, &short, &mut |_| rqp::Action::Continue).unwrap();
    assert_feasible(&from_short, "warm start below the optimum");
    assert!(!from_short.search.is_empty());
    assert!(
        from_short.t_f > r.rigid_bound_t_f && from_short.t_f < 0.90,
        "{}",
        from_short.t_f
    );

    // Replay 1: the optimal torque law through `simulate` at the optimizer's step gives
    // back the optimizer's end state (the same Newmark code path).
    let model = flexslew::fem::FeModel::new(&robot);
    let q0 = flexslew::fem::inverse_kinematics(&robot, robot.maneuver.start, robot.maneuver.elbow)
        .unwrap();
    let mut nm = Newmark::new(&model, settings.newmark);
    let initial = nm
        .start(
            &model,
            0.0,
            model.undeformed(q0),
            DVector::zeros(model.n),
            [0.0, 0.0],
        )
        .unwrap();
    let controls = Controls::new(settings.knots, settings.interpolation, [7.0, 2.25]);
    let law = torque_law(&controls, &r.knots, r.t_f);
    let dt = r.t_f / settings.steps as f64;
    let h = simulate(&model, &initial, &law, dt, r.t_f, settings.newmark).unwrap();
    let n = h.t.len() - 1;
    let b = robot.maneuver.end;
    let err = (h.tip_x[n] - b[0]).hypot(h.tip_y[n] - b[1]);
    assert!(
        (err - r.final_tip_error_m).abs() < 1e-9,
        "replayed tip error {err} vs {}",
        r.final_tip_error_m
    );

    // Replay 2: the 1 kHz trajectory file, read back and its torques replayed (held per
    // sample) through `simulate` at 1 ms, reproduces its own tip path.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("trajectory.csv");
    r.trajectory.write_csv(&path).unwrap();
    let traj = Trajectory::read_csv(&path).unwrap();
    assert_eq!(traj.samples.len(), r.trajectory.samples.len());
    let samples = traj.samples.clone();
    let held = move |t: f64| {
        let i = ((t * 1000.0).round() as usize).min(samples.len() - 1);
        [samples[i].tau1, samples[i].tau2]
    };
    let h1 = simulate(
        &model,
        &initial,
        &held,
        1e-3,
        traj.duration(),
        settings.newmark,
    )
    .unwrap();
    let mut worst: f64 = 0.0;
    for (i, s) in traj.samples.iter().enumerate() {
        worst = worst.max((h1.tip_x[i] - s.tip_x).hypot(h1.tip_y[i] - s.tip_y));
    }
    assert!(worst < 1e-9, "1 kHz replay differs by {worst} m");
    // The 1 kHz re-simulation differs from the optimizer's 200 steps only by the
    // integrator's discretization error.
    assert!(
        r.replay_final_tip_error_m < 2e-3,
        "1 kHz end error {} m",
        r.replay_final_tip_error_m
    );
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
