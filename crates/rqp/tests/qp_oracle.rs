//! The Goldfarb–Idnani QP against Clarabel (interior point) as an independent oracle,
//! on seeded random strictly convex QPs with equalities, inequalities and bounds.

#![allow(clippy::needless_range_loop)]

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus, SupportedConeT,
    ZeroConeT,
};
use nalgebra::{DMatrix, DVector};
use rqp::qp::{QpData, QpError, QpSolver};

/// xorshift64*: deterministic test data without a dependency.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let v = self.0.wrapping_mul(0x2545_F491_4F6C_DD1D);
        (v >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }
}

struct Qp {
    h: DMatrix<f64>,
    q: Vec<f64>,
    a_eq: DMatrix<f64>,
    b_eq: Vec<f64>,
    a_in: DMatrix<f64>,
    b_in: Vec<f64>,
    lower: Vec<f64>,
    upper: Vec<f64>,
}

fn random_qp(rng: &mut Rng, n: usize, me: usize, mi: usize) -> Qp {
    let m = DMatrix::from_fn(n, n, |_, _| rng.next());
    let h = &m * m.transpose() + DMatrix::identity(n, n) * 0.1;
    let q: Vec<f64> = (0..n).map(|_| 10.0 * rng.next()).collect();
    let xf = DVector::from_fn(n, |_, _| rng.next());
    let a_eq = DMatrix::from_fn(me, n, |_, _| rng.next());
    let b_eq = (&a_eq * &xf).as_slice().to_vec();
    let a_in = DMatrix::from_fn(mi, n, |_, _| rng.next());
    let b_in: Vec<f64> = (&a_in * &xf)
        .iter()
        .map(|v| v - 0.5 * (rng.next() + 1.0))
        .collect();
    let lower: Vec<f64> = (0..n)
        .map(|j| {
            if j % 3 == 0 {
                f64::NEG_INFINITY
            } else {
                xf[j] - 0.3 * (rng.next() + 1.0)
            }
        })
        .collect();
    let upper: Vec<f64> = (0..n)
        .map(|j| {
            if j % 4 == 1 {
                f64::INFINITY
            } else {
                xf[j] + 0.3 * (rng.next() + 1.0)
            }
        })
        .collect();
    Qp {
        h,
        q,
        a_eq,
        b_eq,
        a_in,
        b_in,
        lower,
        upper,
    }
}

fn data(p: &Qp) -> QpData<'_> {
    QpData {
        h: &p.h,
        q: &p.q,
        a_eq: &p.a_eq,
        b_eq: &p.b_eq,
        a_in: &p.a_in,
        b_in: &p.b_in,
        lower: &p.lower,
        upper: &p.upper,
    }
}

/// Clarabel's solution (x, objective) and status.
fn clarabel(p: &Qp) -> (SolverStatus, Vec<f64>, f64) {
    let n = p.q.len();
    let upper_h: Vec<Vec<f64>> = (0..n)
        .map(|i| {
            (0..n)
                .map(|j| if j >= i { p.h[(i, j)] } else { 0.0 })
                .collect()
        })
        .collect();
    let pm = CscMatrix::from(upper_h.iter().map(|r| r.iter()));
    let mut rows: Vec<Vec<f64>> = Vec::new();
    let mut b = Vec::new();
    for i in 0..p.b_eq.len() {
        rows.push(p.a_eq.row(i).iter().copied().collect());
        b.push(p.b_eq[i]);
    }
    let mut n_nonneg = 0;
    for i in 0..p.b_in.len() {
        rows.push(p.a_in.row(i).iter().map(|v| -v).collect());
        b.push(-p.b_in[i]);
        n_nonneg += 1;
    }
    for j in 0..n {
        let mut e = vec![0.0; n];
        if p.lower[j].is_finite() {
            e[j] = -1.0;
            rows.push(e.clone());
            b.push(-p.lower[j]);
            n_nonneg += 1;
        }
        if p.upper[j].is_finite() {
            e[j] = 1.0;
            rows.push(e);
            b.push(p.upper[j]);
            n_nonneg += 1;
        }
    }
    let a = CscMatrix::from(rows.iter().map(|r| r.iter()));
    let cones: Vec<SupportedConeT<f64>> = vec![ZeroConeT(p.b_eq.len()), NonnegativeConeT(n_nonneg)];
    let settings = DefaultSettings {
        verbose: false,
        tol_gap_abs: 1e-11,
        tol_gap_rel: 1e-11,
        tol_feas: 1e-11,
        ..DefaultSettings::default()
    };
    let mut s = DefaultSolver::new(&pm, &p.q, &a, &b, &cones, settings).unwrap();
    s.solve();
    (s.solution.status, s.solution.x.clone(), s.solution.obj_val)
}

#[test]
fn goldfarb_idnani_matches_clarabel_on_random_qps() {
    let mut rng = Rng(0x9E37_79B9_7F4A_7C15);
    let mut solver = QpSolver::new();
    let mut checked = 0;
    for case in 0..60 {
        let n = 2 + case % 39;
        let me = (case / 3) % (n / 2 + 1).min(6);
        let mi = (case * 7) % 16;
        let p = random_qp(&mut rng, n, me, mi);
        let (status, xc, fc) = clarabel(&p);
        assert_eq!(status, SolverStatus::Solved, "case {case}: oracle failed");
        let sol = solver
            .solve(&data(&p), &[])
            .expect("feasible by construction");
        let scale = 1.0 + fc.abs();
        assert!(
            (sol.objective - fc).abs() <= 1e-7 * scale,
            "case {case} (n {n}, me {me}, mi {mi}): objective {} vs clarabel {fc}",
            sol.objective
        );
        let dx = sol
            .x
            .iter()
            .zip(&xc)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(dx <= 1e-6, "case {case}: |x - x_clarabel|_inf = {dx:e}");
        // Exact KKT with our multipliers: H x + q = A_eq^T lambda + A_in^T mu + z.
        let x = DVector::from_column_slice(&sol.x);
        let mut res = &p.h * &x + DVector::from_column_slice(&p.q);
        res -= p.a_eq.transpose() * DVector::from_column_slice(&sol.lambda);
        res -= p.a_in.transpose() * DVector::from_column_slice(&sol.mu);
        res -= DVector::from_column_slice(&sol.z);
        let gscale = 1.0 + p.q.iter().fold(0.0f64, |a, b| a.max(b.abs()));
        assert!(
            res.amax() <= 1e-9 * gscale,
            "case {case}: stationarity {:e}",
            res.amax()
        );
        // Primal feasibility and complementarity.
        let ax = &p.a_in * &x;
        for i in 0..mi {
            assert!(ax[i] - p.b_in[i] >= -1e-9, "case {case}: ineq {i} violated");
            assert!(sol.mu[i] >= 0.0 && (sol.mu[i] * (ax[i] - p.b_in[i])).abs() <= 1e-8);
        }
        let ex = &p.a_eq * &x;
        for i in 0..me {
            assert!(
                (ex[i] - p.b_eq[i]).abs() <= 1e-9,
                "case {case}: eq {i} violated"
            );
        }
        for j in 0..n {
            assert!(sol.x[j] >= p.lower[j] - 1e-12 && sol.x[j] <= p.upper[j] + 1e-12);
        }
        checked += 1;
    }
    assert_eq!(checked, 60);
}

#[test]
fn warm_start_gives_the_same_solution_in_fewer_changes() {
    let mut rng = Rng(42);
    let p = random_qp(&mut rng, 30, 4, 12);
    let mut solver = QpSolver::new();
    let cold = solver.solve(&data(&p), &[]).unwrap();
    let warm = solver.solve(&data(&p), &cold.active).unwrap();
    let dx = cold
        .x
        .iter()
        .zip(&warm.x)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(dx <= 1e-10, "warm and cold solutions differ by {dx:e}");
    assert!(
        warm.iterations <= cold.iterations,
        "{} > {}",
        warm.iterations,
        cold.iterations
    );
}

#[test]
fn infeasible_qp_is_reported() {
    // x0 + x1 >= 2 and x0, x1 <= 0.5: inconsistent.
    let p = Qp {
        h: DMatrix::identity(2, 2),
        q: vec![0.0, 0.0],
        a_eq: DMatrix::zeros(0, 2),
        b_eq: vec![],
        a_in: DMatrix::from_row_slice(1, 2, &[1.0, 1.0]),
        b_in: vec![2.0],
        lower: vec![f64::NEG_INFINITY; 2],
        upper: vec![0.5, 0.5],
    };
    let r = QpSolver::new().solve(&data(&p), &[]);
    assert!(matches!(r, Err(QpError::Infeasible(_))), "{r:?}");
    // Inconsistent equalities.
    let p = Qp {
        a_eq: DMatrix::from_row_slice(2, 2, &[1.0, 1.0, 2.0, 2.0]),
        b_eq: vec![1.0, 3.0],
        a_in: DMatrix::zeros(0, 2),
        b_in: vec![],
        upper: vec![f64::INFINITY; 2],
        ..p
    };
    let r = QpSolver::new().solve(&data(&p), &[]);
    assert!(matches!(r, Err(QpError::Infeasible(_))), "{r:?}");
}

#[test]
fn indefinite_hessian_is_rejected() {
    let p = Qp {
        h: DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, -1.0]),
        q: vec![0.0, 0.0],
        a_eq: DMatrix::zeros(0, 2),
        b_eq: vec![],
        a_in: DMatrix::zeros(0, 2),
        b_in: vec![],
        lower: vec![f64::NEG_INFINITY; 2],
        upper: vec![f64::INFINITY; 2],
    };
    assert_eq!(
        QpSolver::new().solve(&data(&p), &[]),
        Err(QpError::NotPositiveDefinite)
    );
}
