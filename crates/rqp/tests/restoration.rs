//! `rqp::Restoration` against closed forms: Newton's and the chord method's iterations on
//! the unit circle, the rows it meets, the variables it keeps.

use rqp::{
    Dims, EvalError, Evaluation, Problem, Request, Restoration, RestoreRows, RestoreSettings,
    Settings, SolveError,
};

/// `c = x0² + x1² − 1 = 0`, `g = x1 − 0.5 ≥ 0`, `f = x2`; restoration keeps x2.
struct Circle;

impl Problem for Circle {
    fn dims(&self) -> Dims {
        Dims {
            n: 3,
            n_eq: 1,
            n_ineq: 1,
        }
    }

    fn evaluate(&mut self, x: &[f64], req: Request, e: &mut Evaluation) -> Result<(), EvalError> {
        match req {
            Request::Values => {
                e.f = x[2];
                e.c[0] = x[0] * x[0] + x[1] * x[1] - 1.0;
                e.g[0] = x[1] - 0.5;
            }
            Request::Gradients => {
                e.grad_f.copy_from_slice(&[0.0, 0.0, 1.0]);
                e.jac_c[(0, 0)] = 2.0 * x[0];
                e.jac_c[(0, 1)] = 2.0 * x[1];
                e.jac_c[(0, 2)] = 0.0;
                e.jac_g[(0, 0)] = 0.0;
                e.jac_g[(0, 1)] = 1.0;
                e.jac_g[(0, 2)] = 0.0;
            }
        }
        Ok(())
    }

    fn restoration_fixed(&self, fixed: &mut [bool]) {
        fixed[2] = true;
    }
}

fn evaluation_at(x: &[f64]) -> Evaluation {
    let mut e = Evaluation::new(Circle.dims());
    Circle.evaluate(x, Request::Values, &mut e).unwrap();
    Circle.evaluate(x, Request::Gradients, &mut e).unwrap();
    e
}

fn opts(rows: RestoreRows, refresh: f64) -> RestoreSettings {
    RestoreSettings {
        rows,
        max_steps: 60,
        max_step: 10.0,
        target: 1.0,
        refresh,
    }
}

/// Steps of the iteration `r <- next(r)` from `r` until `|r² − 1| <= tol`, and the last r.
fn iterate(mut r: f64, tol: f64, next: impl Fn(f64) -> f64) -> (usize, f64) {
    let mut steps = 0;
    while (r * r - 1.0).abs() > tol {
        r = next(r);
        steps += 1;
    }
    (steps, r)
}

#[test]
fn fresh_jacobians_give_newtons_method_on_the_radius() {
    // The minimum-norm step from (r, 0) is radial: r <- (r² + 1) / (2 r).
    let x0 = [2.0, 0.0, 3.0];
    let settings = Settings::default();
    let rest = Restoration::new(&Circle, &evaluation_at(&x0), &settings).unwrap();
    let out = rest
        .restore(&mut Circle, &x0, None, &opts(RestoreRows::Equalities, 0.0))
        .unwrap();
    let (steps, r) = iterate(2.0, settings.tol_feasibility, |r| (r * r + 1.0) / (2.0 * r));
    assert_eq!(steps, 5);
    assert_eq!(out.steps, steps);
    assert!((out.x[0] - r).abs() < 1e-14, "{:?} vs r = {r}", out.x);
    assert!(out.x[1].abs() < 1e-15);
    assert_eq!(out.x[2], 3.0, "the fixed variable moved");
    assert!(out.feasible && out.violation <= settings.tol_feasibility);
    // Derivatives at the start and after every step.
    assert_eq!(out.counts.gradients, steps + 1);
    assert!(out.derivatives);
}

#[test]
fn frozen_jacobians_give_the_chord_method() {
    // With the Jacobian of (2, 0) throughout: r <- r − (r² − 1) / 4, linear convergence
    // with ratio |1 − 2/4| at the root; no derivatives evaluated.
    let x0 = [2.0, 0.0, 3.0];
    let reference = evaluation_at(&x0);
    let settings = Settings::default();
    let rest = Restoration::new(&Circle, &reference, &settings).unwrap();
    let out = rest
        .restore(
            &mut Circle,
            &x0,
            Some(&reference),
            &opts(RestoreRows::Equalities, 1.0),
        )
        .unwrap();
    let (steps, r) = iterate(2.0, settings.tol_feasibility, |r| r - (r * r - 1.0) / 4.0);
    assert!(steps > 20, "linear convergence takes many steps ({steps})");
    assert_eq!(out.steps, steps);
    assert!((out.x[0] - r).abs() < 1e-13, "{:?} vs r = {r}", out.x);
    assert_eq!(out.counts.gradients, 0);
    assert!(!out.derivatives);
    assert!(out.feasible);
    // Refreshed when a step contracts the violation by less than 4: Newton's steps again.
    let refreshed = rest
        .restore(
            &mut Circle,
            &x0,
            Some(&reference),
            &opts(RestoreRows::Equalities, 0.25),
        )
        .unwrap();
    assert!(refreshed.feasible);
    assert!(refreshed.steps < steps / 2, "{} steps", refreshed.steps);
}

#[test]
fn equalities_only_leave_the_inequalities_as_they_come() {
    // From (0.1, −2) the radial steps end near (0.05, −1): on the circle, g = x1 − 0.5 < 0.
    let x0 = [0.1, -2.0, 3.0];
    let settings = Settings::default();
    let tol = settings.tol_feasibility;
    let rest = Restoration::new(&Circle, &evaluation_at(&x0), &settings).unwrap();
    let eq = rest
        .restore(&mut Circle, &x0, None, &opts(RestoreRows::Equalities, 0.0))
        .unwrap();
    let (c, g) = (eq.evaluation.c[0], eq.evaluation.g[0]);
    assert!(eq.feasible && c.abs() <= tol, "c = {c}");
    assert!(g < -1.0, "g = {g}");
    assert!((eq.x[0] / eq.x[1] - 0.1 / -2.0).abs() < 1e-12, "not radial");
    // All rows, from inside the circle below the line: on the circle with x1 ≥ 0.5.
    let x0 = [0.5, 0.2, 3.0];
    let rest = Restoration::new(&Circle, &evaluation_at(&x0), &settings).unwrap();
    let all = rest
        .restore(&mut Circle, &x0, None, &opts(RestoreRows::All, 0.0))
        .unwrap();
    let (c, g) = (all.evaluation.c[0], all.evaluation.g[0]);
    assert!(all.feasible, "{all:?}");
    assert!(c.abs() <= tol && g >= -tol, "c = {c}, g = {g}");
    assert_eq!(all.x[2], 3.0);
}

#[test]
fn bad_restoration_settings_are_named() {
    let x0 = [2.0, 0.0, 3.0];
    let rest = Restoration::new(&Circle, &evaluation_at(&x0), &Settings::default()).unwrap();
    let bad = RestoreSettings {
        target: 0.0,
        ..RestoreSettings::default()
    };
    match rest.restore(&mut Circle, &x0, None, &bad) {
        Err(SolveError::InvalidSetting { field, .. }) => assert_eq!(field, "restore.target"),
        other => panic!("{other:?}"),
    }
    match rest.restore(&mut Circle, &[1.0, 0.0], None, &RestoreSettings::default()) {
        Err(SolveError::Dimension { got: 2, .. }) => {}
        other => panic!("{other:?}"),
    }
}
