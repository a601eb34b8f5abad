//! Hock–Schittkowski problems from their standard starting points: each must converge
//! (status `Converged`) to the published optimal objective within 1e-6 (relative to
//! `max(1, |f*|)`), and to the published solution point within 1e-5 (published digits
//! are 7; HS26, whose solution is degenerate (quartic objective), within 1e-2).

#![allow(clippy::needless_range_loop)]

mod common;

use common::{suite, Hs};
use rqp::{Evaluation, Problem, Request, Settings, Status};

#[test]
fn hand_derived_gradients_match_central_differences() {
    for mut p in suite() {
        let d = p.dims;
        // A point away from the start and the solution.
        let x: Vec<f64> =
            p.x0.iter()
                .enumerate()
                .map(|(j, v)| v + 0.1 + 0.05 * j as f64)
                .collect();
        let mut e = Evaluation::new(d);
        p.evaluate(&x, Request::Values, &mut e).unwrap();
        let mut ep = Evaluation::new(d);
        let mut em = Evaluation::new(d);
        for j in 0..d.n {
            let h = 1e-6 * x[j].abs().max(1.0);
            let mut xp = x.clone();
            xp[j] += h;
            let mut xm = x.clone();
            xm[j] -= h;
            p.evaluate(&xp, Request::Values, &mut ep).unwrap();
            p.evaluate(&xm, Request::Values, &mut em).unwrap();
            let fd = |a: f64, b: f64| (a - b) / (2.0 * h);
            let tol = |v: f64| 1e-6 * (1.0 + v.abs());
            let g = fd(ep.f, em.f);
            assert!(
                (g - e.grad_f[j]).abs() <= tol(g),
                "{} df/dx{j}: {} vs fd {g}",
                p.name,
                e.grad_f[j]
            );
            for i in 0..d.n_eq {
                let g = fd(ep.c[i], em.c[i]);
                assert!(
                    (g - e.jac_c[(i, j)]).abs() <= tol(g),
                    "{} dc{i}/dx{j}",
                    p.name
                );
            }
            for i in 0..d.n_ineq {
                let g = fd(ep.g[i], em.g[i]);
                assert!(
                    (g - e.jac_g[(i, j)]).abs() <= tol(g),
                    "{} dg{i}/dx{j}",
                    p.name
                );
            }
        }
    }
}

fn check(p: &mut Hs, settings: &Settings) -> rqp::Solution {
    let x0 = p.x0.clone();
    let sol = rqp::solve(p, &x0, settings).unwrap();
    assert_eq!(sol.status, Status::Converged, "{}: {sol:?}", p.name);
    let ferr = (sol.f - p.f_star).abs();
    assert!(
        ferr <= 1e-6 * p.f_star.abs().max(1.0),
        "{}: f = {} vs published {} (error {ferr:e})",
        p.name,
        sol.f,
        p.f_star
    );
    let xtol = if p.name == "HS26" { 1e-2 } else { 1e-5 };
    for (j, (a, b)) in sol.x.iter().zip(&p.x_star).enumerate() {
        assert!(
            (a - b).abs() <= xtol,
            "{}: x[{j}] = {a} vs published {b}",
            p.name
        );
    }
    for (j, xj) in sol.x.iter().enumerate() {
        assert!(
            *xj >= p.lower[j] && *xj <= p.upper[j],
            "{}: bound {j} violated",
            p.name
        );
    }
    assert!(
        sol.constraint_violation <= 1e-7,
        "{}: violation {}",
        p.name,
        sol.constraint_violation
    );
    assert!(
        sol.mu.iter().all(|m| *m >= 0.0),
        "{}: negative inequality multiplier",
        p.name
    );
    sol
}

#[test]
fn suite_converges_to_published_optima() {
    let settings = Settings::default();
    eprintln!(
        "| problem | n | eq | ineq | iterations | values | gradients | QP changes | f | f* |"
    );
    eprintln!("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |");
    for mut p in suite() {
        let sol = check(&mut p, &settings);
        let d = p.dims;
        eprintln!(
            "| {} | {} | {} | {} | {} | {} | {} | {} | {:.10} | {} |",
            p.name,
            d.n,
            d.n_eq,
            d.n_ineq,
            sol.iterations,
            sol.counts.values,
            sol.counts.gradients,
            sol.counts.qp_iterations,
            sol.f,
            p.f_star
        );
        assert!(
            sol.iterations <= 60,
            "{}: {} iterations",
            p.name,
            sol.iterations
        );
    }
}

#[test]
fn gradients_filled_with_values_spare_the_gradient_calls() {
    for mut p in suite() {
        p.fill_gradients_with_values = true;
        let sol = check(&mut p, &Settings::default());
        assert_eq!(sol.counts.gradients, 0, "{}", p.name);
    }
}

#[test]
fn suite_converges_without_scaling_or_correction() {
    let settings = Settings {
        auto_scale: false,
        second_order_correction: false,
        ..Settings::default()
    };
    for mut p in suite() {
        check(&mut p, &settings);
    }
}
