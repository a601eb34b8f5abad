//! Failure modes: infeasible problems, failing and non-finite evaluations, bad input.
#![allow(clippy::needless_range_loop)]

mod common;

use rqp::{Dims, EvalError, Evaluation, Problem, Request, Settings, SolveError, Status};

/// `g0 = 1 - x0^2 - x1^2 >= 0` (inside the unit disc) and `g1 = x0 + x1 - 3 >= 0`: no
/// common point; the L1 violation has its local minimum on the circle at 45 degrees.
struct DiscAndHalfPlane;

impl Problem for DiscAndHalfPlane {
    fn dims(&self) -> Dims {
        Dims {
            n: 2,
            n_eq: 0,
            n_ineq: 2,
        }
    }
    fn evaluate(&mut self, x: &[f64], _: Request, e: &mut Evaluation) -> Result<(), EvalError> {
        e.f = x[0] * x[0] + 0.5 * x[1] * x[1];
        e.grad_f.copy_from_slice(&[2.0 * x[0], x[1]]);
        e.g[0] = 1.0 - x[0] * x[0] - x[1] * x[1];
        e.g[1] = x[0] + x[1] - 3.0;
        e.jac_g[(0, 0)] = -2.0 * x[0];
        e.jac_g[(0, 1)] = -2.0 * x[1];
        e.jac_g[(1, 0)] = 1.0;
        e.jac_g[(1, 1)] = 1.0;
        Ok(())
    }
}

/// `c = x0^2 + x1^2 + 1 = 0` has no solution; `|c|` is least at the origin.
struct SumOfSquaresPlusOne;

impl Problem for SumOfSquaresPlusOne {
    fn dims(&self) -> Dims {
        Dims {
            n: 2,
            n_eq: 1,
            n_ineq: 0,
        }
    }
    fn evaluate(&mut self, x: &[f64], _: Request, e: &mut Evaluation) -> Result<(), EvalError> {
        e.f = x[0] + x[1];
        e.grad_f.copy_from_slice(&[1.0, 1.0]);
        e.c[0] = x[0] * x[0] + x[1] * x[1] + 1.0;
        e.jac_c[(0, 0)] = 2.0 * x[0];
        e.jac_c[(0, 1)] = 2.0 * x[1];
        Ok(())
    }
}

fn all_finite(sol: &rqp::Solution) -> bool {
    let f = |v: &[f64]| v.iter().all(|x| x.is_finite());
    sol.f.is_finite()
        && f(&sol.x)
        && f(&sol.c)
        && f(&sol.g)
        && f(&sol.lambda)
        && f(&sol.mu)
        && f(&sol.z)
        && sol.constraint_violation.is_finite()
        && sol.kkt.stationarity.is_finite()
        && sol.kkt.complementarity.is_finite()
}

#[test]
fn inconsistent_inequalities_are_locally_infeasible() {
    let sol = rqp::solve(&mut DiscAndHalfPlane, &[0.5, 0.2], &Settings::default()).unwrap();
    assert_eq!(sol.status, Status::LocallyInfeasible, "{sol:?}");
    assert!(all_finite(&sol));
    // Least L1 violation: on the circle at 45 degrees, theta = 3 - sqrt(2).
    let r = (sol.x[0].powi(2) + sol.x[1].powi(2)).sqrt();
    assert!(
        (r - 1.0).abs() < 1e-3 && (sol.x[0] - sol.x[1]).abs() < 1e-3,
        "x = {:?}",
        sol.x
    );
    assert!((sol.constraint_violation - (3.0 - 2f64.sqrt())).abs() < 1e-3);
    let v = sol.violations(1e-6);
    assert_eq!(v.len(), 1);
    assert_eq!((v[0].kind, v[0].index), ("g", 1));
}

#[test]
fn unsatisfiable_equality_is_locally_infeasible() {
    let sol = rqp::solve(&mut SumOfSquaresPlusOne, &[1.0, -0.5], &Settings::default()).unwrap();
    assert_eq!(sol.status, Status::LocallyInfeasible, "{sol:?}");
    assert!(all_finite(&sol));
    assert!(sol.x.iter().all(|v| v.abs() < 1e-3), "x = {:?}", sol.x);
    assert!((sol.constraint_violation - 1.0).abs() < 1e-6);
}

/// HS71 whose evaluations fail on chosen `Values` calls (numbered from 1), with an error
/// or with a NaN, like a simulation that does not converge.
struct Flaky {
    inner: common::Hs,
    calls: usize,
    fail: fn(usize) -> bool,
    nan: bool,
}

impl Problem for Flaky {
    fn dims(&self) -> Dims {
        self.inner.dims
    }
    fn bounds(&self, l: &mut [f64], u: &mut [f64]) {
        self.inner.bounds(l, u);
    }
    fn evaluate(&mut self, x: &[f64], r: Request, e: &mut Evaluation) -> Result<(), EvalError> {
        if r == Request::Values {
            self.calls += 1;
            if (self.fail)(self.calls) {
                if self.nan {
                    self.inner.evaluate(x, r, e)?;
                    e.c[0] = f64::NAN;
                    return Ok(());
                }
                return Err(format!("simulation diverged at call {}", self.calls).into());
            }
        }
        self.inner.evaluate(x, r, e)
    }
}

#[test]
fn failed_evaluations_mid_run_are_survived() {
    for nan in [false, true] {
        let mut p = Flaky {
            inner: common::hs71(),
            calls: 0,
            fail: |k| (3..=5).contains(&k),
            nan,
        };
        let x0 = p.inner.x0.clone();
        let sol = rqp::solve(&mut p, &x0, &Settings::default()).unwrap();
        assert_eq!(sol.status, Status::Converged, "nan {nan}: {sol:?}");
        assert!((sol.f - 17.0140173).abs() < 1e-6 * 17.0);
        assert_eq!(sol.counts.failures, 3);
        assert!(all_finite(&sol));
    }
}

#[test]
fn evaluations_that_keep_failing_end_with_evaluation_failure_and_a_finite_best_point() {
    for nan in [false, true] {
        let mut p = Flaky {
            inner: common::hs71(),
            calls: 0,
            fail: |k| k >= 4,
            nan,
        };
        let x0 = p.inner.x0.clone();
        let sol = rqp::solve(&mut p, &x0, &Settings::default()).unwrap();
        match &sol.status {
            Status::EvaluationFailure(msg) => {
                if !nan {
                    assert!(msg.contains("simulation diverged"), "{msg}");
                } else {
                    assert!(msg.contains("non-finite") && msg.contains("c[0]"), "{msg}");
                }
            }
            s => panic!("nan {nan}: expected EvaluationFailure, got {s:?}"),
        }
        assert!(all_finite(&sol), "{sol:?}");
        assert!(sol.iterations >= 1, "the successful early iterations count");
    }
}

#[test]
fn failure_at_the_start_is_an_error() {
    let mut p = Flaky {
        inner: common::hs71(),
        calls: 0,
        fail: |k| k == 1,
        nan: false,
    };
    let r = rqp::solve(&mut p, &[1.0, 5.0, 5.0, 1.0], &Settings::default());
    assert!(
        matches!(r, Err(SolveError::StartEvaluation(ref m)) if m.contains("diverged")),
        "{r:?}"
    );
}

#[test]
fn inconsistent_bounds_are_rejected_before_any_evaluation() {
    let mut p = Flaky {
        inner: common::hs71(),
        calls: 0,
        fail: |_| false,
        nan: false,
    };
    p.inner.lower[2] = 6.0; // above the upper bound 5
    let r = rqp::solve(&mut p, &[1.0, 5.0, 5.0, 1.0], &Settings::default());
    assert_eq!(
        r.unwrap_err(),
        SolveError::InconsistentBounds {
            index: 2,
            lower: 6.0,
            upper: 5.0
        }
    );
    assert_eq!(p.calls, 0);
    p.inner.lower[2] = f64::NAN;
    let r = rqp::solve(&mut p, &[1.0, 5.0, 5.0, 1.0], &Settings::default());
    assert!(matches!(
        r,
        Err(SolveError::InconsistentBounds { index: 2, .. })
    ));
    let msg = SolveError::InconsistentBounds {
        index: 2,
        lower: 6.0,
        upper: 5.0,
    }
    .to_string();
    assert!(msg.contains("variable 2") && msg.contains("lower 6") && msg.contains("upper 5"));
}

#[test]
fn bad_start_and_settings_are_rejected() {
    let mut p = common::hs71();
    let r = rqp::solve(&mut p, &[1.0, 2.0], &Settings::default());
    assert_eq!(
        r.unwrap_err(),
        SolveError::Dimension {
            what: "x0",
            expected: 4,
            got: 2
        }
    );
    let r = rqp::solve(&mut p, &[1.0, f64::NAN, 1.0, 1.0], &Settings::default());
    assert!(matches!(
        r,
        Err(SolveError::NonFiniteStart { index: 1, .. })
    ));
    let s = Settings {
        tol_feasibility: -1.0,
        ..Settings::default()
    };
    let r = rqp::solve(&mut p, &[1.0; 4], &s);
    assert!(matches!(
        r,
        Err(SolveError::InvalidSetting {
            field: "tol_feasibility",
            ..
        })
    ));
    let s = Settings {
        armijo: 1.0,
        ..Settings::default()
    };
    let e = rqp::solve(&mut p, &[1.0; 4], &s).unwrap_err();
    assert!(
        e.to_string().contains("armijo") && e.to_string().contains("(0, 1)"),
        "{e}"
    );
}

#[test]
fn iteration_limit_is_reported_with_the_best_point() {
    let mut p = common::hs100();
    let x0 = p.x0.clone();
    let s = Settings {
        max_iterations: 3,
        ..Settings::default()
    };
    let sol = rqp::solve(&mut p, &x0, &s).unwrap();
    assert_eq!(sol.status, Status::IterationLimit);
    assert_eq!(sol.iterations, 3);
    assert!(all_finite(&sol));
    // HS100's start is feasible, so the best point is feasible and no worse than it.
    assert!(
        sol.constraint_violation <= 1e-8 && sol.f <= 1183.0 + 1e-9,
        "{sol:?}"
    );
}

/// `min x^2` with a gradient of the wrong sign: no step can decrease the merit function.
struct WrongGradient;

impl Problem for WrongGradient {
    fn dims(&self) -> Dims {
        Dims {
            n: 1,
            n_eq: 0,
            n_ineq: 0,
        }
    }
    fn evaluate(&mut self, x: &[f64], _: Request, e: &mut Evaluation) -> Result<(), EvalError> {
        e.f = x[0] * x[0];
        e.grad_f[0] = -2.0 * x[0];
        Ok(())
    }
}

#[test]
fn a_search_direction_that_never_descends_ends_stalled() {
    let sol = rqp::solve(&mut WrongGradient, &[1.0], &Settings::default()).unwrap();
    assert_eq!(sol.status, Status::Stalled, "{sol:?}");
    assert_eq!(
        sol.counts.hessian_resets, 1,
        "the fallback reset was tried first"
    );
    assert_eq!(sol.x, vec![1.0]);
    assert!(all_finite(&sol));
}
