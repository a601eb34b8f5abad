//! Every reasonable maneuver from a cold start with the default settings, judged in
//! continuous time: each must end `converged`, and an independent replay of its optimal
//! torque law (Eq. 2) on the design model, at half the planner's replay step, must agree
//! with the reported figures and meet the acceptance test (final tip error ≤ 0.5 mm,
//! residual motion over 2 s ≤ 0.5 mm, path RMS ≤ 1.05 × 1 mm), within the replays' error.
//!
//! Release only (each is a full solve, 4–28 s; the eight take about 75 s on two cores):
//! `cargo test --release --test maneuvers -- --nocapture` prints each one's figures.

mod common;

use common::replay::independent_replay;
use flexslew::plan::{optimize, OptimizeSettings};
use flexslew::robot::{Place, PointMass};
use flexslew::Robot;

/// The default arm on the line from `a` to `b`.
fn line(a: [f64; 2], b: [f64; 2]) -> Robot {
    let mut robot = Robot::sandia();
    robot.maneuver.start = a;
    robot.maneuver.end = b;
    robot
}

/// The default maneuver with a tip payload of `kg`.
fn payload(kg: f64) -> Robot {
    let mut robot = Robot::sandia();
    robot.point_masses.retain(|p| p.at != Place::Tip);
    robot.point_masses.push(PointMass {
        at: Place::Tip,
        mass: kg,
    });
    robot
}

/// `rigid_bound_below`: whether the rigid arm's bound must lie below t_f. It need not on a
/// line not much longer than the path tolerance: the tip may then leave the line (1 mm RMS
/// on a 20 mm line) and the flexible arm beats the rigid arm held to it.
fn check(name: &str, robot: &Robot, rigid_bound_below: bool) {
    let settings = OptimizeSettings::default();
    let r = optimize(robot, &settings, &mut |_| rqp::Action::Continue).expect("optimize runs");
    let v = settings.verify;
    eprintln!(
        "{name}: {} t_f {:.4} s (rigid {:.4} s), replay at {:.4} ms: tip {:.3} mm, residual {:.3} mm, path RMS {:.4} mm; levels {:?}; {:.1} s",
        r.status,
        r.t_f,
        r.rigid_bound_t_f,
        r.replay_step_s * 1e3,
        r.replay_final_tip_error_m * 1e3,
        r.replay_residual_vibration_m * 1e3,
        r.replay_path_rms_m * 1e3,
        r.levels.iter().map(|l| (l.steps, l.cutoff_hz, l.t_f)).collect::<Vec<_>>(),
        r.solve_seconds
    );
    assert!(r.status.converged(), "{name}: {}", r.status);
    assert!(
        r.replay_failures.is_empty(),
        "{name}: {:?}",
        r.replay_failures
    );
    if rigid_bound_below {
        assert!(
            r.t_f >= r.rigid_bound_t_f,
            "{name}: t_f {} s below the rigid bound {} s",
            r.t_f,
            r.rigid_bound_t_f
        );
    }
    // The planner's replay against an independent one at half its step: they agree to
    // within the replay's error estimate (and the sampling of the window, 1 step).
    let [tip, resid, rms] = independent_replay(
        robot,
        &OptimizeSettings::default(),
        &r,
        2.0,
        0.5 * r.replay_step_s,
    );
    let slack = 3.0 * r.replay_error_estimate_m + 2e-5;
    assert!(
        (resid - r.replay_residual_vibration_m).abs() <= slack,
        "{name}: residual {resid} m independent vs {} m reported",
        r.replay_residual_vibration_m
    );
    assert!(
        (rms - r.replay_path_rms_m).abs() <= 0.01 * r.replay_path_rms_m + slack,
        "{name}: path RMS {rms} m independent vs {} m reported",
        r.replay_path_rms_m
    );
    assert!(tip.is_finite());
    // The acceptance test on the independent figures (the final tip error from the
    // planner's replay, which ends a step at t_f).
    assert!(
        r.replay_final_tip_error_m <= v.tip_tolerance,
        "{name}: final tip error {} m",
        r.replay_final_tip_error_m
    );
    assert!(
        resid <= v.residual_tolerance + slack,
        "{name}: residual motion {resid} m over the window"
    );
    assert!(
        rms <= v.path_factor * 1e-3 + slack,
        "{name}: path RMS {rms} m"
    );
}

#[test]
#[cfg_attr(debug_assertions, ignore)]
fn default_line() {
    check("default line", &Robot::sandia(), true);
}

#[test]
#[cfg_attr(debug_assertions, ignore)]
fn reverse_line() {
    check("reverse", &line([0.8, 0.5], [0.8, -0.5]), true);
}

#[test]
#[cfg_attr(debug_assertions, ignore)]
fn diagonal_line() {
    check("diagonal", &line([0.9, -0.3], [0.5, 0.4]), true);
}

#[test]
#[cfg_attr(debug_assertions, ignore)]
fn short_line_200_mm() {
    check("0.2 m line", &line([0.8, -0.1], [0.8, 0.1]), true);
}

#[test]
#[cfg_attr(debug_assertions, ignore)]
fn short_line_20_mm() {
    check("20 mm line", &line([0.8, -0.01], [0.8, 0.01]), false);
}

#[test]
#[cfg_attr(debug_assertions, ignore)]
fn long_line_near_the_workspace_edge() {
    // Ends 1.051 m from the hub (the arm reaches 1.072 m).
    check("edge line", &line([0.95, -0.45], [0.95, 0.45]), true);
}

#[test]
#[cfg_attr(debug_assertions, ignore)]
fn tip_payload_half_kg() {
    check("0.5 kg payload", &payload(0.5), true);
}

#[test]
#[cfg_attr(debug_assertions, ignore)]
fn tip_payload_one_kg() {
    check("1.0 kg payload", &payload(1.0), true);
}
