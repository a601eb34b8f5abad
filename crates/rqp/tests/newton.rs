//! The Newton method ([`rqp::Method::Newton`]) on the Hock–Schittkowski problems of
//! `common/`, with the Hessian of the Lagrangian exact, by products and by differences of
//! the exact gradients.

#![allow(clippy::needless_range_loop)]

mod common;

use common::{suite, Hs};
use rqp::{HessianSource, Method, NewtonSettings, Settings, Status};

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

#[test]
fn explore() {
    for src in [HessianSource::Auto, HessianSource::Differences] {
        for mut p in suite() {
            let sol = run(&mut p, &newton(src));
            let xerr = sol.x.iter().zip(&p.x_star).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
            eprintln!("{src:?} {} {:?} it {} f {} f* {} xerr {:.1e} viol {:.1e} evals {} hess {}", p.name, sol.status, sol.iterations, sol.f, p.f_star, xerr, sol.constraint_violation, sol.counts.values, sol.counts.hessian_evaluations);
        }
    }
}

#[test]
fn explore76() {
    let mut p = common::suite().into_iter().find(|p| p.name == std::env::var("HS").unwrap()).unwrap();
    let x0 = p.x0.clone();
    let mut obs = |i: &rqp::IterationInfo| { eprintln!("it {} f {} viol {:.1e} opt {:.1e} step {:.1e} nu {:.1e} gain {:.1e} x {:?}", i.iteration, i.f, i.violation, i.stationarity, i.step_norm, i.damping, i.predicted_decrease, i.x); rqp::Action::Continue };
    let sol = rqp::solve_with_observer(&mut p, &x0, &newton(HessianSource::Auto), &mut obs).unwrap();
    eprintln!("{sol:?}");
}
