//! An independent replay of an optimum for the tests: its torque law (Eq. 2, at the planning
//! torque limits) simulated by `dynamics::simulate` from rest at A at uniform steps,
//! apart from the planner's own replay.

use flexslew::dynamics::{simulate, History, Newmark};
use flexslew::plan::output::torque_law;
use flexslew::plan::{Controls, OptimizeResult, OptimizeSettings};
use flexslew::Robot;
use nalgebra::DVector;

/// The design model's history under the result's torque law over [0, `duration`] at `h`.
pub fn torque_law_history(
    robot: &Robot,
    settings: &OptimizeSettings,
    r: &OptimizeResult,
    duration: f64,
    h: f64,
) -> History {
    let model = flexslew::fem::FeModel::new(robot);
    let man = robot.maneuver;
    let q0 = flexslew::fem::inverse_kinematics(robot, man.start, man.elbow).unwrap();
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
    let tau = [
        robot.motors[0].planning_torque(),
        robot.motors[1].planning_torque(),
    ];
    let controls = Controls::new(settings.knots, settings.interpolation, tau);
    let law = torque_law(&controls, &r.knots, r.t_f);
    simulate(&model, &initial, &law, h, duration, settings.newmark).unwrap()
}

/// Final tip error, residual motion (largest distance from B over `window` after t_f) and
/// path RMS over [0, t_f] of [`torque_law_history`] at step `h`.
#[allow(dead_code)] // not every test binary that includes this module uses it
pub fn independent_replay(
    robot: &Robot,
    settings: &OptimizeSettings,
    r: &OptimizeResult,
    window: f64,
    h: f64,
) -> [f64; 3] {
    let hist = torque_law_history(robot, settings, r, r.t_f + window, h);
    let man = robot.maneuver;
    let (a, b) = (man.start, man.end);
    let len = (b[0] - a[0]).hypot(b[1] - a[1]);
    let nrm = [-(b[1] - a[1]) / len, (b[0] - a[0]) / len];
    let (mut tip_err, mut resid, mut sum) = (f64::NAN, 0.0_f64, 0.0);
    for i in 0..hist.t.len() {
        let p = [hist.tip_x[i], hist.tip_y[i]];
        if hist.t[i] <= r.t_f {
            let d = nrm[0] * (p[0] - a[0]) + nrm[1] * (p[1] - a[1]);
            sum += d * d * h;
        } else {
            let e = (p[0] - b[0]).hypot(p[1] - b[1]);
            if tip_err.is_nan() {
                tip_err = e;
            }
            resid = resid.max(e);
        }
    }
    [tip_err, resid, (sum / r.t_f).sqrt()]
}
