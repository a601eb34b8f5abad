//! Solver overhead at the size of the minimum-time slew problem: 40 variables (all
//! bounded), 6 equality and 4 inequality constraints, with evaluations that cost next to
//! nothing, so the time is the solver's own (QP, BFGS update, line-search bookkeeping).
//!
//! `qp_subproblem/*` times one QP of that size (cold and warm-started);
//! `solve_40x10` times a whole solve; its iteration count is printed once, and the
//! per-iteration figure in the README is the solve time divided by it.
#![allow(clippy::needless_range_loop)]

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::DMatrix;
use rqp::qp::{QpData, QpSolver};
use rqp::{Dims, EvalError, Evaluation, Problem, Request, Settings};
use std::hint::black_box;

const N: usize = 40;
const ME: usize = 6;
const MI: usize = 4;

/// Deterministic pseudo-random numbers in [-1, 1].
fn table(len: usize, seed: u64) -> Vec<f64> {
    let mut s = seed;
    (0..len)
        .map(|_| {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        })
        .collect()
}

/// min sum (x_j - a_j)^2 + 0.1 sum x_j^4
/// s.t. A x + 0.1 sin(x) terms = b (6 rows), r_i - sum w_ij x_j^2 >= 0 (4 rows), |x_j| <= 2.
struct Bench {
    a: Vec<f64>,
    am: DMatrix<f64>,
    b: Vec<f64>,
    w: DMatrix<f64>,
}

impl Bench {
    fn new() -> Self {
        let t = table(N + ME * N + ME + MI * N, 7);
        let a = t[..N].iter().map(|v| 1.5 * v).collect();
        let am = DMatrix::from_row_slice(ME, N, &t[N..N + ME * N]);
        let b = t[N + ME * N..N + ME * N + ME].to_vec();
        let w = DMatrix::from_row_slice(MI, N, &t[N + ME * N + ME..]).map(|v| v.abs());
        Self { a, am, b, w }
    }
}

impl Problem for Bench {
    fn dims(&self) -> Dims {
        Dims {
            n: N,
            n_eq: ME,
            n_ineq: MI,
        }
    }
    fn bounds(&self, l: &mut [f64], u: &mut [f64]) {
        l.fill(-2.0);
        u.fill(2.0);
    }
    fn evaluate(&mut self, x: &[f64], r: Request, e: &mut Evaluation) -> Result<(), EvalError> {
        if r == Request::Gradients {
            return Ok(());
        }
        e.f = 0.0;
        for j in 0..N {
            e.f += (x[j] - self.a[j]).powi(2) + 0.1 * x[j].powi(4);
            e.grad_f[j] = 2.0 * (x[j] - self.a[j]) + 0.4 * x[j].powi(3);
        }
        for i in 0..ME {
            let mut v = -self.b[i];
            for j in 0..N {
                v += self.am[(i, j)] * x[j];
                e.jac_c[(i, j)] = self.am[(i, j)];
            }
            v += 0.1 * x[i].sin();
            e.jac_c[(i, i)] += 0.1 * x[i].cos();
            e.c[i] = v;
        }
        for i in 0..MI {
            let mut v = 3.0;
            for j in 0..N {
                v -= self.w[(i, j)] * x[j] * x[j];
                e.jac_g[(i, j)] = -2.0 * self.w[(i, j)] * x[j];
            }
            e.g[i] = v;
        }
        e.gradients_filled = true;
        Ok(())
    }
}

fn benches(c: &mut Criterion) {
    let settings = Settings::default();
    let x0 = vec![0.0; N];
    let sol = rqp::solve(&mut Bench::new(), &x0, &settings).expect("valid problem");
    eprintln!(
        "solve_40x10: status {:?}, {} iterations, {} evaluations, {} QP active-set changes",
        sol.status, sol.iterations, sol.counts.values, sol.counts.qp_iterations
    );
    c.bench_function("solve_40x10", |bch| {
        bch.iter(|| rqp::solve(&mut Bench::new(), black_box(&x0), &settings).expect("valid"))
    });

    // One QP subproblem of the same size at the start point.
    let mut p = Bench::new();
    let mut e = Evaluation::new(p.dims());
    p.evaluate(&x0, Request::Values, &mut e)
        .expect("cheap evaluation");
    let h = DMatrix::identity(N, N) * 2.0
        + DMatrix::from_fn(N, N, |i, j| 0.01 / (1.0 + (i as f64 - j as f64).abs()));
    let b_eq: Vec<f64> = e.c.iter().map(|v| -v).collect();
    let b_in: Vec<f64> = e.g.iter().map(|v| -v).collect();
    let lower = vec![-2.0; N];
    let upper = vec![2.0; N];
    let data = QpData {
        h: &h,
        q: &e.grad_f,
        a_eq: &e.jac_c,
        b_eq: &b_eq,
        a_in: &e.jac_g,
        b_in: &b_in,
        lower: &lower,
        upper: &upper,
    };
    let mut qp = QpSolver::new();
    let cold = qp.solve(&data, &[]).expect("feasible QP");
    c.bench_function("qp_subproblem/cold", |bch| {
        bch.iter(|| qp.solve(black_box(&data), &[]).expect("feasible"))
    });
    c.bench_function("qp_subproblem/warm", |bch| {
        bch.iter(|| qp.solve(black_box(&data), &cold.active).expect("feasible"))
    });
}

criterion_group!(iteration, benches);
criterion_main!(iteration);
