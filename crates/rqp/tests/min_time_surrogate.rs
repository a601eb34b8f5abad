//! A problem shaped like flexslew's minimum-time slew (Eq. 2, 3 of the paper) but with a
//! known answer: two rigid double-integrator axes, `q_i'' = a sin(alpha_i(t / t_f))`
//! (torque limits by construction, Eq. 2), `alpha_i` piecewise linear on 21 knots.
//! x = (t_f, 21 knots of alpha_1, 21 of alpha_2): 43 variables, all bounded.
//! Constraints: q_1(t_f) = 1, q_2(t_f) = 0.5, both rates and both end accelerations
//! (alpha at the last knot) zero: 6 equalities; straight-line tracking
//! `eps - int_0^t_f (q_2 - q_1 / 2)^2 dt >= 0`: 1 inequality.
//! Rest-to-rest minimum time with |q''| <= a over distance D is 2 sqrt(D / a) = 2 s
//! (bang-bang); piecewise-linear alpha must spend part of a knot interval switching, so the
//! optimum is a little above 2 s.
#![allow(clippy::needless_range_loop)]

use rqp::{Dims, EvalError, Evaluation, Problem, Request, Settings, Status};
use std::f64::consts::FRAC_PI_2;

const K: usize = 21; // knots per axis
const N: usize = 1 + 2 * K;
const STEPS: usize = 400;
const ACCEL: f64 = 1.0;
const EPS: f64 = 1e-6;

struct Slew {
    /// Step limit on the knots (rad per iteration; `t_f` is limited to 0.5 s).
    knot_step: f64,
    /// Evaluations fail (as a diverging simulation would) for `t_f` below this.
    fail_below: f64,
    /// Every `fail_every`-th evaluation fails as well (0: never).
    fail_every: usize,
    calls: usize,
    simulations: usize,
    /// Distance of axis 1 (axis 2 moves half as far, on the line q_2 = q_1 / 2).
    distance: f64,
}

/// Values and exact gradients (forward sensitivities of the integration) in one pass.
impl Problem for Slew {
    fn dims(&self) -> Dims {
        Dims {
            n: N,
            n_eq: 6,
            n_ineq: 1,
        }
    }
    fn bounds(&self, l: &mut [f64], u: &mut [f64]) {
        l[0] = 0.5;
        u[0] = 10.0;
        for j in 1..N {
            l[j] = -FRAC_PI_2;
            u[j] = FRAC_PI_2;
        }
    }
    fn step_limits(&self, m: &mut [f64]) {
        m[0] = 0.5; // t_f moves at most 0.5 s per iteration
        for j in 1..N {
            m[j] = self.knot_step;
        }
    }
    fn evaluate(&mut self, x: &[f64], r: Request, e: &mut Evaluation) -> Result<(), EvalError> {
        if r == Request::Gradients {
            return Err("gradients come with the values".into());
        }
        let tf = x[0];
        self.calls += 1;
        if self.fail_every > 0 && self.calls % self.fail_every == 0 {
            return Err(format!("Newton iteration did not converge (call {})", self.calls).into());
        }
        if tf < self.fail_below {
            return Err(format!("simulation diverged at t_f = {tf}").into());
        }
        self.simulations += 1;
        // States q, v per axis and their gradients with respect to x.
        let mut q = [0.0; 2];
        let mut v = [0.0; 2];
        let mut dq = [[0.0; N]; 2];
        let mut dv = [[0.0; N]; 2];
        let mut track = 0.0;
        let mut dtrack = [0.0; N];
        let h = 1.0 / STEPS as f64;
        for k in 0..STEPS {
            let sigma = (k as f64 + 0.5) * h;
            let pos = sigma * (K - 1) as f64;
            let j = (pos.floor() as usize).min(K - 2);
            let w = pos - j as f64;
            for ax in 0..2 {
                let off = 1 + ax * K;
                let alpha = (1.0 - w) * x[off + j] + w * x[off + j + 1];
                let (s, c) = alpha.sin_cos();
                let v_old = v[ax];
                let dv_old = dv[ax];
                // v' = t_f a sin(alpha) in sigma time; q' = t_f v (trapezoid).
                v[ax] += h * tf * ACCEL * s;
                dv[ax][0] += h * ACCEL * s;
                dv[ax][off + j] += h * tf * ACCEL * c * (1.0 - w);
                dv[ax][off + j + 1] += h * tf * ACCEL * c * w;
                q[ax] += h * tf * 0.5 * (v_old + v[ax]);
                for m in 0..N {
                    dq[ax][m] += h * tf * 0.5 * (dv_old[m] + dv[ax][m]);
                }
                dq[ax][0] += h * 0.5 * (v_old + v[ax]);
            }
            // Tracking integral t_f * int (q2 - q1/2)^2 dsigma (rectangle rule at step end).
            let d = q[1] - 0.5 * q[0];
            track += h * tf * d * d;
            for m in 0..N {
                dtrack[m] += h * tf * 2.0 * d * (dq[1][m] - 0.5 * dq[0][m]);
            }
            dtrack[0] += h * d * d;
        }
        e.f = tf;
        e.grad_f.fill(0.0);
        e.grad_f[0] = 1.0;
        e.jac_c.fill(0.0);
        let targets = [self.distance, 0.5 * self.distance];
        for ax in 0..2 {
            e.c[2 * ax] = q[ax] - targets[ax];
            e.c[2 * ax + 1] = v[ax];
            for m in 0..N {
                e.jac_c[(2 * ax, m)] = dq[ax][m];
                e.jac_c[(2 * ax + 1, m)] = dv[ax][m];
            }
            e.c[4 + ax] = x[ax * K + K]; // alpha at the last knot of axis ax
            e.jac_c[(4 + ax, ax * K + K)] = 1.0;
        }
        e.g[0] = EPS - track;
        for m in 0..N {
            e.jac_g[(0, m)] = -dtrack[m];
        }
        e.gradients_filled = true;
        Ok(())
    }
}

fn start() -> Vec<f64> {
    let mut x = vec![0.0; N];
    x[0] = 3.0;
    for k in 0..K {
        let sign = if k < K / 2 { 1.0 } else { -1.0 };
        x[1 + k] = 0.3 * sign;
        x[1 + K + k] = 0.15 * sign;
    }
    x
}

fn check(sol: &rqp::Solution) {
    assert_eq!(sol.status, Status::Converged, "{sol:?}");
    let tf = sol.x[0];
    assert!(
        (2.0..2.06).contains(&tf),
        "t_f = {tf}, expected a little above 2 s"
    );
    assert!(
        sol.constraint_violation <= 1e-8,
        "violation {}",
        sol.constraint_violation
    );
    assert!(sol.iterations <= 80, "{} iterations", sol.iterations);
}

#[test]
fn min_time_surrogate_converges_near_the_bang_bang_time() {
    let mut p = Slew {
        knot_step: f64::INFINITY,
        fail_below: 0.0,
        fail_every: 0,
        calls: 0,
        simulations: 0,
        distance: 1.0,
    };
    let sol = rqp::solve(&mut p, &start(), &Settings::default()).unwrap();
    check(&sol);
    assert_eq!(sol.counts.gradients, 0);
    assert_eq!(p.simulations, sol.counts.values);
    eprintln!(
        "surrogate: t_f = {:.6}, {} iterations, {} simulations",
        sol.x[0], sol.iterations, sol.counts.values
    );
}

#[test]
fn min_time_surrogate_survives_sporadic_simulation_failures() {
    // Below 1.2 s and on every 5th call the "simulation" fails: the line search backs off.
    let mut p = Slew {
        knot_step: f64::INFINITY,
        fail_below: 1.2,
        fail_every: 5,
        calls: 0,
        simulations: 0,
        distance: 1.0,
    };
    let sol = rqp::solve(&mut p, &start(), &Settings::default()).unwrap();
    check(&sol);
    assert!(
        sol.counts.failures >= 10,
        "{} failures",
        sol.counts.failures
    );
    eprintln!(
        "surrogate with failures: t_f = {:.6}, {} iterations, {} evaluations ({} failed)",
        sol.x[0], sol.iterations, sol.counts.values, sol.counts.failures
    );
}

#[test]
fn min_time_surrogate_converges_from_six_starts_with_knot_step_limits() {
    // Without step limits on the knots the start (1, 0, 0) gets trapped in elastic mode
    // (the knots saturate at +-pi/2, where their columns of the Jacobian vanish); a limit
    // of 0.5 rad per iteration keeps the linearization honest.
    let mut t_ref = None;
    for (tf, a1, a2) in [
        (1.0, 0.0, 0.0),
        (1.5, 0.3, 0.15),
        (5.0, 0.0, 0.0),
        (2.0, 1.0, 1.0),
        (3.0, 0.1, -0.1),
        (8.0, 1.5, 0.5),
    ] {
        let mut x = vec![tf; N];
        for k in 0..K {
            let sign = if k < K / 2 { 1.0 } else { -1.0 };
            x[1 + k] = a1 * sign;
            x[1 + K + k] = a2 * sign;
        }
        let mut p = Slew {
            knot_step: 0.5,
            fail_below: 0.0,
            fail_every: 0,
            calls: 0,
            simulations: 0,
            distance: 1.0,
        };
        let sol = rqp::solve(&mut p, &x, &Settings::default()).unwrap();
        assert_eq!(sol.status, Status::Converged, "start ({tf}, {a1}, {a2})");
        assert!(
            sol.iterations <= 150,
            "start ({tf}, {a1}, {a2}): {} iterations",
            sol.iterations
        );
        let t = *t_ref.get_or_insert(sol.x[0]);
        assert!(
            (sol.x[0] - t).abs() <= 1e-6,
            "start ({tf}, {a1}, {a2}): t_f {} vs {t}",
            sol.x[0]
        );
        eprintln!(
            "start ({tf}, {a1}, {a2}): t_f {:.6}, {} iterations, {} simulations",
            sol.x[0], sol.iterations, sol.counts.values
        );
    }
}

#[test]
fn continuation_step_from_the_previous_solution_is_quick() {
    let slew = |distance| Slew {
        knot_step: 0.5,
        fail_below: 0.0,
        fail_every: 0,
        calls: 0,
        simulations: 0,
        distance,
    };
    let s = Settings::default();
    let first = rqp::solve(&mut slew(1.0), &start(), &s).unwrap();
    assert_eq!(first.status, Status::Converged);
    // Next continuation step: 10 % farther, from the previous solution.
    let next = rqp::solve(&mut slew(1.1), &first.x, &s).unwrap();
    assert_eq!(next.status, Status::Converged);
    // Bang-bang scaling: t_f grows with sqrt(distance).
    let ratio = next.x[0] / first.x[0];
    assert!((ratio - 1.1f64.sqrt()).abs() < 1e-2, "t_f ratio {ratio}");
    assert!(next.iterations <= 10, "{} iterations", next.iterations);
    eprintln!(
        "continuation step: t_f {:.6} -> {:.6}, {} iterations, {} simulations",
        first.x[0], next.x[0], next.iterations, next.counts.values
    );
}
