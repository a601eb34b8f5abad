//! The Newton method ([`rqp::Method::Newton`]) on the Hock–Schittkowski problems of
//! `common/` (W. Hock, K. Schittkowski, 1981), with the Hessian of the Lagrangian exact
//! where it is transcribed and by differences of the exact gradients, plus a degenerate
//! problem of the book (HS13) and badly scaled versions of two others.

#![allow(clippy::needless_range_loop)]

mod common;

use common::{suite, Hs};
use nalgebra::DMatrix;
use rqp::{
    Dims, EvalError, Evaluation, HessianSource, Method, NewtonSettings, Problem, Request, Settings,
    Status,
};

fn newton(hessian: HessianSource) -> Settings {
    Settings {
        method: Method::Newton,
        newton: NewtonSettings {
            hessian,
            ..NewtonSettings::default()
        },
        ..Settings::default()
    }
}

fn run(p: &mut Hs, s: &Settings) -> rqp::Solution {
    let x0 = p.x0.clone();
    rqp::solve(p, &x0, s).unwrap()
}

/// Iterations (accepted steps) each problem takes at most, exact Hessian where there is
/// one (else differences) and differences throughout; `None`: does not converge.
const ITERATIONS: [(&str, Option<usize>, Option<usize>); 13] = [
    ("HS6", Some(8), Some(8)),
    ("HS7", Some(11), Some(11)),
    ("HS14", Some(1), Some(1)),
    ("HS26", Some(22), Some(22)),
    ("HS28", Some(1), Some(1)),
    ("HS35", Some(2), Some(2)),
    ("HS39", Some(10), Some(10)),
    ("HS43", Some(19), Some(19)),
    ("HS48", Some(1), Some(1)),
    ("HS71", None, None),
    ("HS76", Some(7), Some(7)),
    ("HS77", Some(11), Some(11)),
    ("HS100", Some(15), Some(15)),
];

#[test]
fn suite_converges_to_published_optima_in_the_stated_iterations() {
    for (k, src) in [HessianSource::Auto, HessianSource::Differences]
        .into_iter()
        .enumerate()
    {
        for mut p in suite() {
            let sol = run(&mut p, &newton(src));
            let row = ITERATIONS.iter().find(|r| r.0 == p.name).unwrap();
            let limit = if k == 0 { row.1 } else { row.2 };
            let Some(limit) = limit else {
                // Stated as not converging: it must say so, at a feasible point.
                assert_ne!(sol.status, Status::Converged, "{src:?} {}", p.name);
                assert!(sol.constraint_violation <= 1e-8, "{src:?} {}", p.name);
                continue;
            };
            assert_eq!(sol.status, Status::Converged, "{src:?} {}: {sol:?}", p.name);
            assert!(
                sol.iterations <= limit,
                "{src:?} {}: {} iterations, stated {limit}",
                p.name,
                sol.iterations
            );
            let ferr = (sol.f - p.f_star).abs();
            assert!(ferr <= 1e-6 * p.f_star.abs().max(1.0), "{src:?} {}", p.name);
            let xtol = if p.name == "HS26" { 1e-2 } else { 1e-5 };
            for (a, b) in sol.x.iter().zip(&p.x_star) {
                assert!((a - b).abs() <= xtol, "{src:?} {}: x {:?}", p.name, sol.x);
            }
            assert!(sol.constraint_violation <= 1e-8, "{src:?} {}", p.name);
        }
    }
}

#[test]
fn quadratic_problems_with_exact_hessians_converge_in_one_or_two_iterations() {
    for name in ["HS28", "HS35", "HS48"] {
        let mut p = suite().into_iter().find(|p| p.name == name).unwrap();
        let sol = run(&mut p, &newton(HessianSource::Exact));
        assert_eq!(sol.status, Status::Converged, "{name}");
        assert!(sol.iterations <= 2, "{name}: {}", sol.iterations);
        // One Hessian call per model, no difference evaluations.
        assert!(sol.counts.hessian_evaluations <= 3, "{name}");
    }
}

#[test]
fn an_exact_hessian_that_is_not_provided_is_a_status() {
    let mut p = common::hs7();
    let sol = run(&mut p, &newton(HessianSource::Exact));
    assert!(
        matches!(&sol.status, Status::EvaluationFailure(m) if m.contains("no exact Hessian")),
        "{:?}",
        sol.status
    );
}

/// HS13: min (x0 − 2)² + x1² s.t. (1 − x0)³ − x1 ≥ 0, x ≥ 0. At the solution (1, 0) the
/// active gradients are dependent (a cusp): no KKT point with finite multipliers.
struct Hs13;

impl Problem for Hs13 {
    fn dims(&self) -> Dims {
        Dims {
            n: 2,
            n_eq: 0,
            n_ineq: 1,
        }
    }
    fn bounds(&self, l: &mut [f64], _u: &mut [f64]) {
        l.fill(0.0);
    }
    fn evaluate(&mut self, x: &[f64], _: Request, e: &mut Evaluation) -> Result<(), EvalError> {
        e.f = (x[0] - 2.0).powi(2) + x[1] * x[1];
        e.grad_f[0] = 2.0 * (x[0] - 2.0);
        e.grad_f[1] = 2.0 * x[1];
        e.g[0] = (1.0 - x[0]).powi(3) - x[1];
        e.jac_g[(0, 0)] = -3.0 * (1.0 - x[0]).powi(2);
        e.jac_g[(0, 1)] = -1.0;
        e.gradients_filled = true;
        Ok(())
    }
}

#[test]
fn degenerate_hs13_ends_feasible_and_says_why() {
    for method in [Method::Newton, Method::Bfgs] {
        let s = Settings {
            method,
            max_iterations: 100,
            ..Settings::default()
        };
        let sol = rqp::solve(&mut Hs13, &[-2.0, -2.0], &s).unwrap();
        assert!(sol.constraint_violation <= 1e-8, "{method:?}: {sol:?}");
        assert_ne!(sol.status, Status::LocallyInfeasible, "{method:?}");
        assert_ne!(sol.status, Status::Converged, "{method:?}: {sol:?}");
        assert!((sol.x[0] - 1.0).abs() < 0.05, "{method:?}: {:?}", sol.x);
    }
}

/// HS6 with its constraint multiplied by `scale` and its objective by `fscale`.
struct Scaled {
    inner: Hs,
    scale: f64,
    fscale: f64,
}

impl Problem for Scaled {
    fn dims(&self) -> Dims {
        self.inner.dims
    }
    fn bounds(&self, l: &mut [f64], u: &mut [f64]) {
        self.inner.bounds(l, u);
    }
    fn evaluate(&mut self, x: &[f64], r: Request, e: &mut Evaluation) -> Result<(), EvalError> {
        self.inner.evaluate(x, r, e)?;
        e.f *= self.fscale;
        for v in e.grad_f.iter_mut() {
            *v *= self.fscale;
        }
        for v in e.c.iter_mut().chain(e.g.iter_mut()) {
            *v *= self.scale;
        }
        e.jac_c *= self.scale;
        e.jac_g *= self.scale;
        Ok(())
    }
    fn hessian(
        &mut self,
        _x: &[f64],
        _l: &[f64],
        _m: &[f64],
        _out: &mut DMatrix<f64>,
    ) -> Result<bool, EvalError> {
        Ok(false)
    }
}

#[test]
fn badly_scaled_problems_converge_and_are_never_called_infeasible_when_feasible() {
    for (name, scale, fscale) in [("HS6", 1e-6, 1e4), ("HS14", 1e5, 1e-3), ("HS48", 1e6, 1.0)] {
        let inner = suite().into_iter().find(|p| p.name == name).unwrap();
        let x0 = inner.x0.clone();
        let x_star = inner.x_star.clone();
        let mut p = Scaled {
            inner,
            scale,
            fscale,
        };
        for method in [Method::Newton, Method::Bfgs] {
            let s = Settings {
                method,
                ..Settings::default()
            };
            let sol = rqp::solve(&mut p, &x0, &s).unwrap();
            if sol.constraint_violation <= s.tol_feasibility {
                assert_ne!(sol.status, Status::LocallyInfeasible, "{name} {method:?}");
            }
            // HS14 with its inequality 1e5 times its objective's scale: the Newton method
            // ends feasible at the optimum but its least-squares multipliers do not meet
            // the stationarity tolerance (a known limit, stated here).
            if method == Method::Newton && name == "HS14" {
                assert_eq!(sol.status, Status::Stalled, "{name}: {sol:?}");
                assert!(sol.constraint_violation <= 1e-8);
            } else if method == Method::Newton {
                assert_eq!(sol.status, Status::Converged, "{name}: {sol:?}");
                for (a, b) in sol.x.iter().zip(&x_star) {
                    assert!((a - b).abs() < 1e-4, "{name}: {:?}", sol.x);
                }
            }
        }
    }
}

#[test]
fn iteration_and_evaluation_limits_are_different_statuses() {
    for method in [Method::Newton, Method::Bfgs] {
        let mut p = common::hs77();
        let x0 = p.x0.clone();
        let it = Settings {
            method,
            max_iterations: 2,
            ..Settings::default()
        };
        assert_eq!(
            rqp::solve(&mut p, &x0, &it).unwrap().status,
            Status::IterationLimit
        );
        let ev = Settings {
            method,
            max_evaluations: 3,
            ..Settings::default()
        };
        assert_eq!(
            rqp::solve(&mut p, &x0, &ev).unwrap().status,
            Status::EvaluationLimit
        );
    }
}

#[test]
fn observer_stop_ends_the_newton_method_with_its_point() {
    let mut p = common::hs77();
    let x0 = p.x0.clone();
    let mut seen = 0;
    let mut stop = |i: &rqp::IterationInfo| {
        seen = i.iteration;
        if i.iteration == 2 {
            rqp::Action::Stop
        } else {
            rqp::Action::Continue
        }
    };
    let sol =
        rqp::solve_with_observer(&mut p, &x0, &newton(HessianSource::Auto), &mut stop).unwrap();
    assert_eq!(sol.status, Status::UserStop);
    assert_eq!((seen, sol.iterations), (2, 2));
    assert!(sol.constraint_violation <= 1e-8);
}

/// An HS problem that offers its Hessian only as products.
struct Products(Hs);

impl Problem for Products {
    fn dims(&self) -> Dims {
        self.0.dims
    }
    fn bounds(&self, l: &mut [f64], u: &mut [f64]) {
        self.0.bounds(l, u);
    }
    fn evaluate(&mut self, x: &[f64], r: Request, e: &mut Evaluation) -> Result<(), EvalError> {
        self.0.evaluate(x, r, e)
    }
    fn hessian_product(
        &mut self,
        x: &[f64],
        lambda: &[f64],
        mu: &[f64],
        v: &[f64],
        out: &mut [f64],
    ) -> Result<bool, EvalError> {
        let n = v.len();
        let mut h = DMatrix::zeros(n, n);
        (self.0.hess.unwrap())(x, lambda, mu, &mut h);
        let hv = h * nalgebra::DVector::from_column_slice(v);
        out.copy_from_slice(hv.as_slice());
        Ok(true)
    }
}

#[test]
fn hessian_products_give_the_exact_hessians_iterations() {
    for name in ["HS14", "HS43", "HS48", "HS76"] {
        let hs = suite().into_iter().find(|p| p.name == name).unwrap();
        let x0 = hs.x0.clone();
        let mut exact = suite().into_iter().find(|p| p.name == name).unwrap();
        let e = rqp::solve(&mut exact, &x0, &newton(HessianSource::Exact)).unwrap();
        let mut p = Products(hs);
        let s = rqp::solve(&mut p, &x0, &newton(HessianSource::Products)).unwrap();
        assert_eq!(s.status, Status::Converged, "{name}");
        assert_eq!(s.iterations, e.iterations, "{name}");
        // n products per model.
        assert!(s.counts.hessian_evaluations >= p.0.dims.n, "{name}");
        for (a, b) in s.x.iter().zip(&e.x) {
            assert!((a - b).abs() < 1e-9, "{name}");
        }
    }
}
