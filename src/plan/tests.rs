//! Gradients of the transcription against central finite differences.

use super::solve::{initial_guess, set_up};
use super::{OptimizeSettings, RestCondition};
use crate::Robot;
use rqp::Problem;

fn check_gradients(rest: RestCondition, interpolation: super::Interpolation, corrected: bool) {
    let robot = Robot::sandia();
    let mut settings = OptimizeSettings {
        rest,
        interpolation,
        steps: 120,
        ..OptimizeSettings::default()
    };
    // Newton converged to round-off, so that differences of h = 1e-6 are clean.
    settings.newmark.tolerance = 1e-15;
    let mut setup = set_up(&robot, &settings).unwrap();
    let p = &mut setup.problem;
    let mut x = initial_guess(&robot, &settings, &p.sim.controls, 0.9).unwrap();
    // Move off the rigid guess (deterministic pseudo-random perturbation).
    for (i, v) in x.iter_mut().enumerate().skip(1) {
        *v += 0.2 * ((i as f64) * 1.7).sin();
    }
    x[0] *= 1.03;
    if corrected {
        // Corrections measured at a nearby point: constant shifts, so the gradients stay
        // the transcription's (the path row's through the shifted distances).
        let mut xc = x.clone();
        xc[3] += 0.05;
        p.sim.defect = Some(p.sim.defect_at(&xc, 3).unwrap());
    }
    let d = p.dims();
    let mut e = rqp::Evaluation::new(d);
    p.evaluate(&x, rqp::Request::Values, &mut e).unwrap();
    assert!(e.gradients_filled);
    let rows = d.n_eq + d.n_ineq;
    let analytic = |e: &rqp::Evaluation, r: usize, j: usize| {
        if r < d.n_eq {
            e.jac_c[(r, j)]
        } else {
            e.jac_g[(r - d.n_eq, j)]
        }
    };
    let value = |e: &rqp::Evaluation, r: usize| if r < d.n_eq { e.c[r] } else { e.g[r - d.n_eq] };
    let mut fd = nalgebra::DMatrix::zeros(rows, d.n);
    let mut ep = rqp::Evaluation::new(d);
    let mut em = rqp::Evaluation::new(d);
    for j in 0..d.n {
        let h = 1e-6 * x[j].abs().max(1.0);
        let mut xp = x.clone();
        xp[j] += h;
        let mut xm = x.clone();
        xm[j] -= h;
        p.evaluate(&xp, rqp::Request::Values, &mut ep).unwrap();
        p.evaluate(&xm, rqp::Request::Values, &mut em).unwrap();
        for r in 0..rows {
            fd[(r, j)] = (value(&ep, r) - value(&em, r)) / (2.0 * h);
        }
    }
    let names = p.row_names();
    for r in 0..rows {
        let norm = (0..d.n).map(|j| fd[(r, j)].abs()).fold(0.0, f64::max);
        assert!(norm > 0.0, "row {} has a zero gradient", names[r]);
        for j in 0..d.n {
            let err = (analytic(&e, r, j) - fd[(r, j)]).abs() / norm;
            assert!(
                err < 1e-5,
                "{rest:?} row {} column {j}: analytic {} vs finite difference {} (relative {err:.2e})",
                names[r],
                analytic(&e, r, j),
                fd[(r, j)]
            );
        }
    }
}

#[test]
fn gradients_match_central_differences_modal() {
    check_gradients(RestCondition::Modal, super::Interpolation::Linear, false);
}

#[test]
fn gradients_match_central_differences_modal_corrected() {
    check_gradients(RestCondition::Modal, super::Interpolation::Linear, true);
}

/// The corrections of a defect measured at x make the transcription's rows at x those of
/// the fine simulation (`fine_per_step` steps per step), within round-off.
#[test]
fn defect_makes_the_rows_those_of_the_fine_simulation() {
    let robot = Robot::sandia();
    let settings = OptimizeSettings {
        steps: 100,
        ..OptimizeSettings::default()
    };
    let setup = set_up(&robot, &settings).unwrap();
    let mut sim = setup.problem.sim.clone();
    let x = initial_guess(&robot, &settings, &sim.controls, 0.9).unwrap();
    let plain = sim.run(&x, false).unwrap().clone();
    let defect = sim.defect_at(&x, 4).unwrap();
    let mut fine = super::Simulator::new(
        sim.model.clone(),
        sim.controls.clone(),
        400,
        sim.newmark_settings,
        sim.theta0.clone(),
        robot.maneuver.start,
        robot.maneuver.end,
    );
    let f = fine.run(&x, false).unwrap().clone();
    sim.defect = Some(defect);
    let c = sim.run(&x, false).unwrap().clone();
    let diff = (&c.theta - &f.theta).amax().max((&c.rate - &f.rate).amax());
    let coarse = (&plain.theta - &f.theta)
        .amax()
        .max((&plain.rate - &f.rate).amax());
    assert!(
        diff < 1e-12 && coarse > 1e-6,
        "corrected {diff}, plain {coarse}"
    );
    assert!(
        (c.path_integral - f.path_integral).abs() < 1e-10 * f.path_integral.max(1e-12),
        "{} vs {}",
        c.path_integral,
        f.path_integral
    );
    for k in 0..=100 {
        assert!((c.path_d[k] - f.path_d[4 * k]).abs() < 1e-13);
    }
}

#[test]
fn gradients_match_central_differences_joints_cubic() {
    check_gradients(RestCondition::Joints, super::Interpolation::Cubic, false);
}

/// A simulation that fails (a Newmark step that does not converge, on a very flexible
/// elbow link) leaves the simulator whole: the next run gives the same answer as a fresh
/// simulator, and the optimizer ends with a clean error or a result, never a panic.
#[test]
fn failed_simulation_leaves_the_simulator_usable() {
    let mut robot = Robot::sandia();
    let link2 = robot
        .segments
        .iter_mut()
        .find(|s| s.name == "link 2")
        .unwrap();
    let ratio: f64 = 0.3 / 1.59; // 0.3 mm instead of 1/16 in thick
    link2.ei *= ratio.powi(3);
    link2.mass_per_length *= ratio;
    let settings = OptimizeSettings::default();
    let setup = set_up(&robot, &settings).unwrap();
    let x0 = initial_guess(&robot, &settings, &setup.problem.sim.controls, 0.9).unwrap();
    let mut sim = setup.problem.sim.clone();
    let fresh = setup.problem.sim.clone();
    // Candidates: the guess at shorter and shorter final times, knots pushed to saturation.
    let mut failed = None;
    for k in 0..40 {
        let mut x = x0.clone();
        x[0] *= 0.97f64.powi(k);
        for v in x.iter_mut().skip(1) {
            *v = (*v * (1.0 + 0.1 * k as f64)).clamp(-3.1, 3.1);
        }
        if sim.run(&x, true).is_err() {
            failed = Some(x);
            break;
        }
    }
    let bad = failed.expect("some candidate makes a Newmark step fail");
    // The same failure again (before the fix: a panic on an emptied work vector).
    assert!(sim.run(&bad, true).is_err());
    let a = sim.run(&x0, true).map(|p| p.path_integral).ok();
    let b = fresh.clone().run(&x0, true).map(|p| p.path_integral).ok();
    assert_eq!(a, b);
}

/// The speculative trial steps on the second thread (the continuation's and the Newton
/// method's) leave the iterates those of one thread: the same fixed-t_f least squares and
/// the same Newton solve, bit for bit, with the second thread's simulations counted.
#[test]
fn speculative_trials_leave_the_iterates_of_one_thread() {
    let robot = Robot::sandia();
    let settings = OptimizeSettings {
        steps: 60,
        ..OptimizeSettings::default()
    };
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut setup = set_up(&robot, &settings).unwrap();
            let p = &mut setup.problem;
            let mut x = initial_guess(&robot, &settings, &p.sim.controls, 0.9).unwrap();
            x[0] *= 1.1;
            let inner = super::homotopy::min_path(p, &mut x, &settings.search, true).unwrap();
            let ns = rqp::Settings {
                max_iterations: 15,
                ..super::solve::newton_settings(&settings)
            };
            let sol = rqp::solve(p, &x, &ns).unwrap();
            let spare = *p.spare_counts.lock().unwrap();
            (inner, x, sol.x, sol.iterations, spare.simulations)
        })
    };
    let (inner1, x1, sol1, it1, spare1) = run(1);
    let (inner2, x2, sol2, it2, spare2) = run(2);
    assert_eq!(spare1, 0, "one thread made copies");
    assert!(spare2 > 0, "the second thread was not used");
    assert_eq!(inner1, inner2);
    assert_eq!(x1, x2, "the continuation's iterates differ");
    assert_eq!(it1, it2);
    assert!(it1 > 0);
    assert_eq!(sol1, sol2, "the Newton iterates differ");
}
