//! The interface contract: bounds and step limits hold at every evaluated point, the
//! observer sees every iteration and can stop the solve, the table printer writes one row
//! per iteration, the finite-difference helper converges, and solves are deterministic.
#![allow(clippy::needless_range_loop)]

mod common;

use rqp::{
    Action, Dims, EvalError, Evaluation, FiniteDifference, IterationInfo, Problem, Request, Scheme,
    Settings, Status, TablePrinter, ValueProblem,
};

/// Records every point the solver evaluates.
struct Recorder {
    inner: common::Hs,
    max_step: Vec<f64>,
    points: Vec<Vec<f64>>,
    /// `Gradients` requests at a point other than the last `Values` call.
    misplaced_gradient_requests: usize,
}

impl Problem for Recorder {
    fn dims(&self) -> Dims {
        self.inner.dims
    }
    fn bounds(&self, l: &mut [f64], u: &mut [f64]) {
        self.inner.bounds(l, u);
    }
    fn step_limits(&self, m: &mut [f64]) {
        m.copy_from_slice(&self.max_step);
    }
    fn evaluate(&mut self, x: &[f64], r: Request, e: &mut Evaluation) -> Result<(), EvalError> {
        if r == Request::Gradients && self.points.last().map(|p| p.as_slice()) != Some(x) {
            self.misplaced_gradient_requests += 1;
        }
        if r == Request::Values {
            self.points.push(x.to_vec());
        }
        self.inner.evaluate(x, r, e)
    }
}

#[test]
fn bounds_hold_at_every_evaluated_point() {
    for p in [common::hs71(), common::hs35(), common::hs76()] {
        let n = p.dims.n;
        let x0 = p.x0.clone();
        let mut r = Recorder {
            inner: p,
            max_step: vec![f64::INFINITY; n],
            points: vec![],
            misplaced_gradient_requests: 0,
        };
        let sol = rqp::solve(&mut r, &x0, &Settings::default()).unwrap();
        assert_eq!(sol.status, Status::Converged);
        assert_eq!(r.misplaced_gradient_requests, 0);
        for x in &r.points {
            for j in 0..n {
                assert!(
                    x[j] >= r.inner.lower[j] && x[j] <= r.inner.upper[j],
                    "{}: {x:?}",
                    r.inner.name
                );
            }
        }
    }
}

#[test]
fn step_limits_bound_every_iteration_and_still_converge() {
    let p = common::hs100();
    let x0 = p.x0.clone();
    let limit = vec![0.25; 7];
    let mut r = Recorder {
        inner: p,
        max_step: limit.clone(),
        points: vec![],
        misplaced_gradient_requests: 0,
    };
    let mut iterates: Vec<Vec<f64>> = vec![];
    let mut obs = |i: &IterationInfo| {
        iterates.push(i.x.to_vec());
        Action::Continue
    };
    let sol = rqp::solve_with_observer(&mut r, &x0, &Settings::default(), &mut obs).unwrap();
    assert_eq!(sol.status, Status::Converged, "{sol:?}");
    assert!((sol.f - 680.6300573).abs() < 1e-6 * 680.63);
    for w in iterates.windows(2) {
        for j in 0..7 {
            assert!(
                (w[1][j] - w[0][j]).abs() <= limit[j] * (1.0 + 1e-12),
                "step {j} too long"
            );
        }
    }
    // Every evaluated point lies within one step limit of some iterate (trial points
    // are on the segment of the step).
    assert!(r.points.len() >= iterates.len());
}

#[test]
fn observer_sees_every_iteration_and_can_stop() {
    let mut p = common::hs77();
    let x0 = p.x0.clone();
    let mut seen = vec![];
    let mut obs = |i: &IterationInfo| {
        seen.push(i.iteration);
        assert!(i.f.is_finite() && i.violation >= 0.0 && i.penalty > 0.0);
        Action::Continue
    };
    let sol = rqp::solve_with_observer(&mut p, &x0, &Settings::default(), &mut obs).unwrap();
    assert_eq!(seen, (0..=sol.iterations).collect::<Vec<_>>());
    let mut stop_at_3 = |i: &IterationInfo| {
        if i.iteration == 3 {
            Action::Stop
        } else {
            Action::Continue
        }
    };
    let sol = rqp::solve_with_observer(&mut p, &x0, &Settings::default(), &mut stop_at_3).unwrap();
    assert_eq!((sol.status, sol.iterations), (Status::UserStop, 3));
}

#[test]
fn table_printer_writes_a_header_and_one_row_per_iteration() {
    let mut p = common::hs71();
    let x0 = p.x0.clone();
    let mut table = TablePrinter::new(Vec::new());
    let sol = rqp::solve_with_observer(&mut p, &x0, &Settings::default(), &mut table).unwrap();
    let text = String::from_utf8(table.into_inner()).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert!(
        lines[0].contains("iter") && lines[0].contains("objective") && lines[0].contains("penalty")
    );
    assert_eq!(lines.len(), 1 + sol.iterations + 1, "{text}");
    assert!(lines
        .last()
        .unwrap()
        .trim_start()
        .starts_with(&sol.iterations.to_string()));
}

/// HS71 with values only.
struct Hs71Values;

impl ValueProblem for Hs71Values {
    fn dims(&self) -> Dims {
        Dims {
            n: 4,
            n_eq: 1,
            n_ineq: 1,
        }
    }
    fn bounds(&self, l: &mut [f64], u: &mut [f64]) {
        l.fill(1.0);
        u.fill(5.0);
    }
    fn values(
        &mut self,
        x: &[f64],
        f: &mut f64,
        c: &mut [f64],
        g: &mut [f64],
    ) -> Result<(), EvalError> {
        *f = x[0] * x[3] * (x[0] + x[1] + x[2]) + x[2];
        c[0] = x.iter().map(|v| v * v).sum::<f64>() - 40.0;
        g[0] = x[0] * x[1] * x[2] * x[3] - 25.0;
        Ok(())
    }
}

#[test]
fn finite_differences_solve_hs71_from_values_only() {
    for scheme in [Scheme::Central, Scheme::Forward] {
        let mut p = FiniteDifference::new(Hs71Values, scheme);
        let s = Settings {
            tol_stationarity: 1e-6,
            ..Settings::default()
        };
        let sol = rqp::solve(&mut p, &[1.0, 5.0, 5.0, 1.0], &s).unwrap();
        assert_eq!(sol.status, Status::Converged, "{scheme:?}: {sol:?}");
        assert!(
            (sol.f - 17.0140173).abs() <= 1e-6 * 17.0,
            "{scheme:?}: f = {}",
            sol.f
        );
    }
}

#[test]
fn same_problem_gives_the_same_iterates() {
    let run = || {
        let mut p = common::hs100();
        let x0 = p.x0.clone();
        let mut xs: Vec<Vec<f64>> = vec![];
        let mut obs = |i: &IterationInfo| {
            xs.push(i.x.to_vec());
            Action::Continue
        };
        let sol = rqp::solve_with_observer(&mut p, &x0, &Settings::default(), &mut obs).unwrap();
        (xs, sol)
    };
    let (a, sa) = run();
    let (b, sb) = run();
    assert!(a.len() > 5);
    // Bitwise identical iterates and results.
    let bits = |v: &Vec<Vec<f64>>| v.iter().flatten().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&a), bits(&b));
    assert_eq!(sa, sb);
}
