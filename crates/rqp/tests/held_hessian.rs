//! The Newton method with a held Hessian ([`rqp::HessianRefresh::Held`]) seeded from an
//! earlier solve ([`rqp::NewtonSettings::initial_hessian`], [`rqp::Solution::hessian`]):
//! a problem solved again after a small change (here: the Hock–Schittkowski problems with
//! a linear term added to the objective, whose Hessian it leaves as it is) from the first
//! optimum, as a finer transcription is solved from a coarser one's.

#![allow(clippy::needless_range_loop)]

mod common;

use common::{suite, Hs};
use nalgebra::DMatrix;
use rqp::{
    Dims, EvalError, Evaluation, HessianRefresh, HessianSource, Method, NewtonSettings, Problem,
    Request, Settings, SolveError, Status,
};

/// `hs` with ε Σ x_j added to its objective.
struct Tilted {
    hs: Hs,
    eps: f64,
}

impl Problem for Tilted {
    fn dims(&self) -> Dims {
        self.hs.dims()
    }
    fn bounds(&self, l: &mut [f64], u: &mut [f64]) {
        self.hs.bounds(l, u)
    }
    fn evaluate(&mut self, x: &[f64], r: Request, e: &mut Evaluation) -> Result<(), EvalError> {
        self.hs.evaluate(x, r, e)?;
        e.f += self.eps * x.iter().sum::<f64>();
        for g in e.grad_f.iter_mut() {
            *g += self.eps;
        }
        Ok(())
    }
}

fn differences(refresh: HessianRefresh, initial: Option<DMatrix<f64>>) -> Settings {
    Settings {
        method: Method::Newton,
        newton: NewtonSettings {
            hessian: HessianSource::Differences,
            refresh,
            initial_hessian: initial,
            ..NewtonSettings::default()
        },
        ..Settings::default()
    }
}

/// The problems of the suite the Newton method solves with difference Hessians (HS71 is
/// stated not to converge in `newton.rs`).
fn solvable() -> Vec<Hs> {
    suite().into_iter().filter(|p| p.name != "HS71").collect()
}

#[test]
fn a_seeded_held_hessian_resolves_a_nearby_problem_with_a_quarter_of_the_hessian_work() {
    let held = HessianRefresh::Held { max_age: 8 };
    let mut cold_total = 0;
    let mut held_total = 0;
    for p in solvable() {
        let name = p.name;
        let x0 = p.x0.clone();
        let mut first = p;
        let sol = rqp::solve(
            &mut first,
            &x0,
            &differences(HessianRefresh::EveryIteration, None),
        )
        .unwrap();
        assert_eq!(sol.status, Status::Converged, "{name}");
        let h = sol
            .hessian
            .clone()
            .expect("the Newton method returns its Hessian");
        let eps = 1e-3 * sol.f.abs().max(1.0);
        let mut tilted = Tilted { hs: first, eps };
        let cold = rqp::solve(
            &mut tilted,
            &sol.x,
            &differences(HessianRefresh::EveryIteration, None),
        )
        .unwrap();
        let seeded = rqp::solve(&mut tilted, &sol.x, &differences(held, Some(h))).unwrap();
        assert_eq!(cold.status, Status::Converged, "{name} cold");
        assert_eq!(seeded.status, Status::Converged, "{name} seeded");
        // The same optimum (the tilted problem's), to the tolerance the solver meets.
        assert!(
            (seeded.f - cold.f).abs() <= 1e-7 * cold.f.abs().max(1.0),
            "{name}"
        );
        for (a, b) in seeded.x.iter().zip(&cold.x) {
            assert!(
                (a - b).abs() <= 1e-4 * b.abs().max(1.0),
                "{name}: {a} vs {b}"
            );
        }
        // A held Hessian is a quasi-Newton method: as fast where the Hessian hardly changes
        // along the way, slower on the strongly nonlinear HS26 (12 against 8) and HS100
        // (18 against 7).
        let limit = if matches!(name, "HS26" | "HS100") {
            3 * cold.iterations
        } else {
            cold.iterations
        };
        assert!(
            seeded.iterations <= limit,
            "{name}: {} iterations seeded, {} cold",
            seeded.iterations,
            cold.iterations
        );
        // Held: a Hessian from differences at most every 8 iterations.
        assert!(
            seeded.counts.hessians <= seeded.iterations / 8 + 1,
            "{name}: {} Hessians in {} iterations",
            seeded.counts.hessians,
            seeded.iterations
        );
        cold_total += cold.counts.hessian_evaluations;
        held_total += seeded.counts.hessian_evaluations;
    }
    println!("difference evaluations: {held_total} seeded, {cold_total} cold");
    assert!(
        4 * held_total <= cold_total,
        "difference evaluations: {held_total} seeded, {cold_total} cold"
    );
}

#[test]
fn the_returned_hessian_is_the_lagrangians() {
    // HS28: min (x0 + x1)² + (x1 + x2)² s.t. x0 + 2 x1 + 3 x2 = 1: constant Hessian
    // [[2, 2, 0], [2, 4, 2], [0, 2, 2]] (the constraint is linear).
    let truth = DMatrix::from_row_slice(3, 3, &[2.0, 2.0, 0.0, 2.0, 4.0, 2.0, 0.0, 2.0, 2.0]);
    let mut p = suite().into_iter().find(|p| p.name == "HS28").unwrap();
    let x0 = p.x0.clone();
    let sol = rqp::solve(
        &mut p,
        &x0,
        &differences(HessianRefresh::EveryIteration, None),
    )
    .unwrap();
    let h = sol.hessian.unwrap();
    assert!((&h - &truth).amax() <= 1e-4, "{h}");
    // The BFGS method forms none.
    let bfgs = rqp::solve(&mut p, &x0, &Settings::default()).unwrap();
    assert!(bfgs.hessian.is_none());
}

#[test]
fn a_seed_from_a_wrong_matrix_is_corrected_by_the_updates_and_refreshes() {
    // The identity for HS28's Hessian: the SR1 updates and the refresh after 2
    // iterations still reach the optimum.
    let mut p = suite().into_iter().find(|p| p.name == "HS28").unwrap();
    let x0 = p.x0.clone();
    let s = differences(
        HessianRefresh::Held { max_age: 2 },
        Some(DMatrix::identity(3, 3)),
    );
    let sol = rqp::solve(&mut p, &x0, &s).unwrap();
    assert_eq!(sol.status, Status::Converged);
    assert!(sol.f.abs() <= 1e-8, "f = {}", sol.f);
    for (a, b) in sol.x.iter().zip(&p.x_star) {
        assert!((a - b).abs() <= 1e-5);
    }
}

#[test]
fn a_bad_seed_or_age_is_an_error_naming_it() {
    let mut p = suite().into_iter().find(|p| p.name == "HS28").unwrap();
    let x0 = p.x0.clone();
    let wrong = differences(
        HessianRefresh::EveryIteration,
        Some(DMatrix::identity(2, 2)),
    );
    match rqp::solve(&mut p, &x0, &wrong) {
        Err(SolveError::Dimension {
            what,
            expected,
            got,
        }) => {
            assert!(what.contains("initial_hessian"), "{what}");
            assert_eq!((expected, got), (3, 2));
        }
        other => panic!("{other:?}"),
    }
    let mut nan = DMatrix::identity(3, 3);
    nan[(1, 2)] = f64::NAN;
    let bad = differences(HessianRefresh::EveryIteration, Some(nan));
    let e = rqp::solve(&mut p, &x0, &bad).unwrap_err();
    assert!(e.to_string().contains("newton.initial_hessian"), "{e}");
    let age = differences(HessianRefresh::Held { max_age: 0 }, None);
    let e = rqp::solve(&mut p, &x0, &age).unwrap_err();
    assert!(e.to_string().contains("max_age"), "{e}");
}

/// Newton with a held Hessian seeded as `scale` times the identity (a far too stiff model:
/// its steps are tiny and its predicted gains with them), kept for 1000 iterations.
fn stiff_seed(p: &Hs, scale: f64, held_stall_iterations: usize) -> Settings {
    let n = p.x0.len();
    let mut s = differences(
        HessianRefresh::Held { max_age: 1000 },
        Some(DMatrix::identity(n, n) * scale),
    );
    s.newton.gain_tolerance = 1e-3;
    s.newton.stall_iterations = 10;
    s.newton.held_stall_iterations = held_stall_iterations;
    s
}

#[test]
fn a_held_hessian_gain_is_confirmed_by_a_fresh_one_before_converging() {
    // Under a seed of 1e6 I the predicted gain at the start is below the tolerance on 8
    // of these 11 problems; taken at its word it stopped them there as converged (HS6 at
    // f = 4.14 against 0). Confirmed by a fresh Hessian, each reaches its optimum within
    // the gain tolerance. HS100 stalls under the held Hessian instead (the next test).
    for p0 in solvable().into_iter().filter(|p| p.name != "HS100") {
        let mut p = suite().into_iter().find(|q| q.name == p0.name).unwrap();
        let x0 = p.x0.clone();
        let sol = rqp::solve(&mut p, &x0, &stiff_seed(&p0, 1e6, 0)).unwrap();
        assert_eq!(sol.status, Status::Converged, "{}", p0.name);
        assert!(
            (sol.f - p0.f_star).abs() <= 2e-3 * p0.f_star.abs().max(1.0),
            "{}: f {} against {}",
            p0.name,
            sol.f,
            p0.f_star
        );
    }
}

#[test]
fn a_held_hessian_that_stalls_is_let_go_with_held_stall_iterations() {
    // HS100 under a seed of 1e4 I: f falls by less than 1e-3 |f| over 10 iterations and
    // the solve stops as stalled; with `held_stall_iterations` 3 the held Hessian is let go
    // after 3 such iterations and Newton's method with fresh Hessians converges.
    let p0 = suite().into_iter().find(|p| p.name == "HS100").unwrap();
    let run = |k| {
        let mut p = suite().into_iter().find(|p| p.name == "HS100").unwrap();
        let x0 = p.x0.clone();
        rqp::solve(&mut p, &x0, &stiff_seed(&p0, 1e4, k)).unwrap()
    };
    let stalled = run(0);
    assert_eq!(stalled.status, Status::Stalled);
    let let_go = run(3);
    assert_eq!(let_go.status, Status::Converged);
    assert!(
        (let_go.f - p0.f_star).abs() <= 1e-3 * p0.f_star,
        "f {} against {}",
        let_go.f,
        p0.f_star
    );
    assert!(let_go.counts.hessians > stalled.counts.hessians);
}
