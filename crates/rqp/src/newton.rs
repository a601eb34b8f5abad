//! The Newton method ([`crate::Method::Newton`]): Newton steps on the Hessian of the
//! Lagrangian through feasible iterates.
//!
//! Each iteration, at a feasible point:
//! 1. the active rows `A`: the equalities (each scaled by its largest gradient entry at the
//!    start), the inequalities with a slack up to [`NewtonSettings::active_slack`] (their
//!    slack used up by the step, unless the least-squares multiplier is negative and the
//!    slack exceeds [`NewtonSettings::inactive_slack`] `* |f|`), and unit rows for variables on a bound whose multiplier says the bound
//!    binds; the multipliers `y` by least squares on `grad f = A^T y`, and the optimality
//!    residual `||grad f - A^T y||_inf` (with the inequalities' complementarity and sign);
//! 2. the Hessian of the Lagrangian ([`crate::HessianSource`]): exact, by products, or by
//!    forward differences of the exact gradients (one batch of `n` evaluations, which the
//!    problem may run in parallel);
//! 3. the Newton step of the equality QP `min grad f^T s + 1/2 s^T H s, A s = -b` in
//!    null-space form: a minimum-norm step onto the linearized rows, then the reduced
//!    Newton step with the reduced Hessian's eigenvalues made positive (`|lambda|`,
//!    floored) plus a Levenberg–Marquardt shift `nu lambda_max`, the step scaled to the
//!    problem's step limits ([`crate::Problem::step_limits_at`]);
//! 4. restoration of feasibility ([`restore`]), with the iteration's Jacobians and
//!    value-only evaluations; the step is accepted when the restored point is feasible and
//!    `f` did not grow, else `nu` grows by 4 and the step is tried again.
//!
//! Converged when the optimality residual is below [`crate::Settings::tol_stationarity`],
//! or when the reduced Hessian is positive definite and the undamped Newton step would
//! lower `f` by less than [`NewtonSettings::gain_tolerance`] `* |f|` (a gain predicted by
//! a seeded Hessian is confirmed by a fresh one first).
//!
//! Restoration (feasibility at fixed objective): the variables the problem marks
//! ([`crate::Problem::restoration_fixed`]) stay where they are; with none marked, every
//! step keeps the linearized objective (`grad f^T d = 0`). While the least-squares row
//! ([`crate::Problem::least_squares`]) is violated, Gauss–Newton steps on its residuals
//! under the linearized equalities; otherwise minimum-norm steps onto the linearized
//! equalities and violated inequalities that also raise the least-squares row a little.
//! A line search on the L1 violation (equalities scaled, inequalities as written); the
//! Jacobians are those given (refreshed when a step fails or contracts the violation by
//! less than 4). The same restoration serves on its own ([`Restoration`], with
//! [`crate::RestoreSettings`]): the equalities alone if asked, Jacobians refreshed after
//! every step (Newton) or only after a failed line search (chord), its target and step
//! count chosen by the caller.

use crate::eval::Evaluator;
use crate::problem::Evaluation;
use crate::result::Counts;
use crate::settings::{
    HessianRefresh, HessianSource, NewtonSettings, RestoreRows, RestoreSettings,
};
use crate::solver::kkt;
use crate::{Action, IterationInfo, Observer, Problem, Settings, Solution, SolveError, Status};
use nalgebra::{DMatrix, DVector, SymmetricEigen};
use std::sync::atomic::{AtomicBool, Ordering};

/// A point with its evaluation.
struct Point {
    x: Vec<f64>,
    e: Evaluation,
    /// Whether `e` holds derivatives at `x`.
    with_jacobian: bool,
    /// Largest equality violation `|c_i|` (problem's units).
    eq_violation: f64,
}

impl Point {
    fn min_g(&self) -> f64 {
        self.e.g.iter().fold(f64::INFINITY, |m, v| m.min(*v))
    }

    fn violation(&self) -> f64 {
        self.eq_violation.max(-self.min_g()).max(0.0)
    }

    fn feasible(&self, tol: f64) -> bool {
        self.eq_violation <= tol && self.e.g.iter().all(|g| *g >= -tol)
    }
}

/// What [`restore`] ends with.
#[derive(Debug, Clone, PartialEq)]
pub struct Restored {
    /// The restored point (within the bounds, fixed variables unchanged).
    pub x: Vec<f64>,
    /// Whether it meets every constraint within [`Settings::tol_feasibility`].
    pub feasible: bool,
    /// Its constraint violation `max(|c_i|, max(0, -g_i))`.
    pub violation: f64,
    /// Restoration steps taken.
    pub steps: usize,
}

/// The Newton method's state that does not change during a solve.
pub(crate) struct Newton<'s> {
    s: &'s Settings,
    ns: &'s NewtonSettings,
    lower: Vec<f64>,
    upper: Vec<f64>,
    /// Equality row scales (largest gradient entry at the start, 1 for a zero row).
    row_scale: Vec<f64>,
    /// Variables restoration moves.
    free: Vec<usize>,
    /// Restoration keeps grad f^T d = 0 (no variable is fixed).
    keep_objective: bool,
    ls_row: Option<usize>,
    n_res: usize,
}

fn amax(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |a, b| a.max(b.abs()))
}

impl<'s> Newton<'s> {
    pub(crate) fn new<P: Problem + ?Sized>(
        problem: &P,
        s: &'s Settings,
        lower: Vec<f64>,
        upper: Vec<f64>,
        start: &Evaluation,
    ) -> Self {
        let all: Vec<usize> = (0..lower.len()).collect();
        let row_scale = row_scales(start, &all);
        Self::with_row_scale(problem, s, lower, upper, row_scale)
    }

    /// The method with the equality row scales given.
    pub(crate) fn with_row_scale<P: Problem + ?Sized>(
        problem: &P,
        s: &'s Settings,
        lower: Vec<f64>,
        upper: Vec<f64>,
        row_scale: Vec<f64>,
    ) -> Self {
        let n = lower.len();
        let free = free_variables(problem, n);
        let ls = problem.least_squares();
        Self {
            s,
            ns: &s.newton,
            keep_objective: free.len() == n,
            free,
            lower,
            upper,
            row_scale,
            ls_row: ls.map(|l| l.row),
            n_res: ls.map_or(0, |l| l.residuals),
        }
    }

    fn buffer(&self, d: crate::Dims) -> Evaluation {
        Evaluation::with_residuals(d, self.n_res)
    }

    /// Evaluate at x, with derivatives if `with_jacobian`.
    fn point<P: Problem + ?Sized>(
        &self,
        ev: &mut Evaluator<'_, P>,
        x: &[f64],
        with_jacobian: bool,
    ) -> Result<Point, String> {
        let mut e = self.buffer(ev.dims);
        e.gradients_wanted = with_jacobian;
        ev.values(x, &mut e)?;
        if with_jacobian {
            ev.gradients(x, &mut e)?;
        }
        let eq_violation = amax(&e.c);
        Ok(Point {
            x: x.to_vec(),
            e,
            with_jacobian,
            eq_violation,
        })
    }

    fn with_jacobian<P: Problem + ?Sized>(
        &self,
        ev: &mut Evaluator<'_, P>,
        p: Point,
    ) -> Result<Point, String> {
        if p.with_jacobian {
            Ok(p)
        } else {
            self.point(ev, &p.x, true)
        }
    }

    /// Scaled equality values.
    fn c_scaled(&self, p: &Point) -> DVector<f64> {
        DVector::from_fn(p.e.c.len(), |i, _| p.e.c[i] / self.row_scale[i])
    }

    /// Scaled equality Jacobian (all columns).
    fn jc_scaled(&self, e: &Evaluation) -> DMatrix<f64> {
        let mut j = e.jac_c.clone();
        for (i, s) in self.row_scale.iter().enumerate() {
            for col in 0..j.ncols() {
                j[(i, col)] /= s;
            }
        }
        j
    }

    /// The L1 violation restoration lowers (the equalities scaled; the inequalities as
    /// written, unless `rows` leaves them out).
    fn l1_violation(&self, p: &Point, rows: RestoreRows) -> f64 {
        let c: f64 = self.c_scaled(p).lp_norm(1);
        match rows {
            RestoreRows::All => c + p.e.g.iter().map(|g| (-g).max(0.0)).sum::<f64>(),
            RestoreRows::Equalities => c,
        }
    }

    fn at_lower(&self, j: usize, x: f64) -> bool {
        let l = self.lower[j];
        l.is_finite() && x <= l + 1e-12 * l.abs().max(1.0)
    }

    fn at_upper(&self, j: usize, x: f64) -> bool {
        let u = self.upper[j];
        u.is_finite() && x >= u - 1e-12 * u.abs().max(1.0)
    }

    /// Restore feasibility from `x` (see the module documentation) as `opts` says, with
    /// the Jacobians `frozen` (equalities scaled, inequalities, residuals; all columns) or,
    /// with `None`, those at x.
    #[allow(clippy::type_complexity)]
    fn restore<P: Problem + ?Sized>(
        &self,
        ev: &mut Evaluator<'_, P>,
        x: &mut [f64],
        opts: &RestoreSettings,
        frozen: Option<(&DMatrix<f64>, &DMatrix<f64>, &DMatrix<f64>)>,
        hold_objective: bool,
        steps: &mut usize,
    ) -> Result<Point, String> {
        let tol = self.s.tol_feasibility;
        let rows = opts.rows;
        let all_rows = rows == RestoreRows::All;
        let done =
            |p: &Point| p.eq_violation <= opts.target * tol && (!all_rows || p.min_g() >= 0.0);
        let mut e = self.point(ev, x, frozen.is_none())?;
        let jacobians = |p: &Point| {
            (
                self.jc_scaled(&p.e),
                p.e.jac_g.clone(),
                p.e.jac_residuals.clone(),
            )
        };
        let (mut jc, mut jg, mut jr) = match frozen {
            Some((c, g, r)) => (c.clone(), g.clone(), r.clone()),
            None => jacobians(&e),
        };
        let grad_f = DVector::from_column_slice(&e.e.grad_f);
        let mut fresh = frozen.is_none();
        let mut it = 0;
        while it < opts.max_steps && !done(&e) {
            it += 1;
            *steps += 1;
            let c = self.c_scaled(&e);
            let track = all_rows && self.ls_row.is_some_and(|r| e.e.g[r] < 0.0);
            let knot_step = |jc: &DMatrix<f64>, jg: &DMatrix<f64>, jr: &DMatrix<f64>| {
                let sub = |m: &DMatrix<f64>| {
                    DMatrix::from_fn(m.nrows(), self.free.len(), |i, k| m[(i, self.free[k])])
                };
                let (mut a, mut b) = (sub(jc), c.clone());
                if self.keep_objective && hold_objective {
                    let gf = DMatrix::from_fn(1, self.free.len(), |_, k| grad_f[self.free[k]]);
                    a = stack(&a, &gf);
                    b = b.push(0.0);
                }
                if track {
                    let r = DVector::from_column_slice(&e.e.residuals);
                    return tracking_step(&sub(jr), &r, &a, &b);
                }
                for (i, g) in e.e.g.iter().enumerate() {
                    if all_rows && (*g < 0.0 || Some(i) == self.ls_row) {
                        let row = if Some(i) == self.ls_row {
                            // g = a − ‖R‖² with a independent of the free variables:
                            // ∂g = −2 J_Rᵀ R (the residuals here, the Jacobian given).
                            let r = DVector::from_column_slice(&e.e.residuals);
                            let gg = sub(jr).transpose() * r * -2.0;
                            DMatrix::from_fn(1, self.free.len(), |_, k| gg[k])
                        } else {
                            DMatrix::from_fn(1, self.free.len(), |_, k| jg[(i, self.free[k])])
                        };
                        a = stack(&a, &row);
                        // Aim slightly inside, so the next point stays feasible despite
                        // curvature.
                        b = b.push(g.min(0.0) - 1e-3 * tol);
                    }
                }
                min_norm_step(&a, &b)
            };
            let mut step = knot_step(&jc, &jg, &jr);
            // Variables on their bound that the step pushes outward stay where they are.
            let out: Vec<usize> = (0..self.free.len())
                .filter(|&k| {
                    let j = self.free[k];
                    (self.at_upper(j, x[j]) && step[k] > 0.0)
                        || (self.at_lower(j, x[j]) && step[k] < 0.0)
                })
                .map(|k| self.free[k])
                .collect();
            if !out.is_empty() {
                let (mut jc0, mut jg0, mut jr0) = (jc.clone(), jg.clone(), jr.clone());
                for &j in &out {
                    jc0.column_mut(j).fill(0.0);
                    jg0.column_mut(j).fill(0.0);
                    jr0.column_mut(j).fill(0.0);
                }
                step = knot_step(&jc0, &jg0, &jr0);
            }
            let big = step.amax();
            if big > opts.max_step {
                step *= opts.max_step / big;
            }
            let v0 = self.l1_violation(&e, rows);
            let mut t = 1.0;
            let mut accepted = None;
            for _ in 0..8 {
                let mut xt = x.to_vec();
                for (k, &j) in self.free.iter().enumerate() {
                    xt[j] = (x[j] + t * step[k]).clamp(self.lower[j], self.upper[j]);
                }
                if let Ok(et) = self.point(ev, &xt, false) {
                    if self.l1_violation(&et, rows) < (1.0 - 1e-4 * t) * v0 {
                        accepted = Some((xt, et));
                        break;
                    }
                }
                t *= 0.5;
            }
            match accepted {
                Some((xt, et)) => {
                    x.copy_from_slice(&xt);
                    if self.l1_violation(&et, rows) >= opts.refresh * v0 {
                        // Slow contraction: the Jacobians are too far off; refresh them here.
                        e = self.point(ev, x, true)?;
                        (jc, jg, jr) = jacobians(&e);
                        fresh = true;
                    } else {
                        e = et;
                        fresh = false;
                    }
                }
                None if !fresh => {
                    e = self.point(ev, x, true)?;
                    (jc, jg, jr) = jacobians(&e);
                    fresh = true;
                }
                None => break,
            }
        }
        Ok(e)
    }
}

/// The variables restoration moves: those [`Problem::restoration_fixed`] leaves free.
pub(crate) fn free_variables<P: Problem + ?Sized>(problem: &P, n: usize) -> Vec<usize> {
    let mut fixed = vec![false; n];
    problem.restoration_fixed(&mut fixed);
    (0..n).filter(|&j| !fixed[j]).collect()
}

/// Equality row scales: the largest entry of each row of `e.jac_c` over `columns` (1 for a
/// row that is zero there).
pub(crate) fn row_scales(e: &Evaluation, columns: &[usize]) -> Vec<f64> {
    (0..e.c.len())
        .map(|i| {
            let g = columns
                .iter()
                .fold(0.0f64, |m, &j| m.max(e.jac_c[(i, j)].abs()));
            if g > 0.0 {
                g
            } else {
                1.0
            }
        })
        .collect()
}

/// `a` with the rows of `b` below.
fn stack(a: &DMatrix<f64>, b: &DMatrix<f64>) -> DMatrix<f64> {
    let mut m = DMatrix::zeros(a.nrows() + b.nrows(), a.ncols());
    m.rows_mut(0, a.nrows()).copy_from(a);
    m.rows_mut(a.nrows(), b.nrows()).copy_from(b);
    m
}

/// The minimum-norm solution s of A s = −b (rows of A nearly dependent are solved in the
/// least-squares sense: singular values below 1e-13 σ_max are dropped).
pub(crate) fn min_norm_step(a: &DMatrix<f64>, b: &DVector<f64>) -> DVector<f64> {
    if a.nrows() == 0 {
        return DVector::zeros(a.ncols());
    }
    let svd = a.clone().svd(true, true);
    let eps = 1e-13 * svd.singular_values.max();
    match svd.solve(b, eps) {
        Ok(s) => -s,
        Err(_) => DVector::zeros(a.ncols()),
    }
}

/// A Gauss–Newton step on the residuals, min ‖r + J s‖² subject to the linearized rows
/// C s = −c (a ridge of 1e-6 of the largest diagonal entry of JᵀJ keeps a rank-deficient J
/// solvable).
pub(crate) fn tracking_step(
    jr: &DMatrix<f64>,
    r: &DVector<f64>,
    jc: &DMatrix<f64>,
    c: &DVector<f64>,
) -> DVector<f64> {
    let m = jr.ncols();
    let nc = c.len();
    let h = jr.transpose() * jr;
    let dmax = (0..m).map(|j| h[(j, j)]).fold(0.0, f64::max).max(1e-300);
    let mut kkt = DMatrix::zeros(m + nc, m + nc);
    let mut rhs = DVector::zeros(m + nc);
    kkt.view_mut((0, 0), (m, m)).copy_from(&h);
    for j in 0..m {
        kkt[(j, j)] += 1e-6 * dmax;
    }
    rhs.rows_mut(0, m).copy_from(&(-(jr.transpose() * r)));
    for i in 0..nc {
        for j in 0..m {
            kkt[(m + i, j)] = jc[(i, j)];
            kkt[(j, m + i)] = jc[(i, j)];
        }
        kkt[(m + i, m + i)] = -1e-14;
        rhs[m + i] = -c[i];
    }
    match kkt.lu().solve(&rhs) {
        Some(sol) => sol.rows(0, m).into_owned(),
        None => DVector::zeros(m),
    }
}

/// Least-squares multipliers of `grad_f ≈ Aᵀ y`.
fn multipliers(a: &DMatrix<f64>, grad_f: &DVector<f64>) -> DVector<f64> {
    let mut m = a * a.transpose();
    let tr = m.trace().max(1e-300);
    for i in 0..m.nrows() {
        m[(i, i)] += 1e-14 * tr;
    }
    let rhs = a * grad_f;
    match m.cholesky() {
        Some(ch) => ch.solve(&rhs),
        None => DVector::zeros(a.nrows()),
    }
}

/// The active rows of one iteration: inequalities in the model, then the equalities
/// (scaled), then unit rows for the pinned variables.
struct Rows {
    /// Inequality rows in the model, by index.
    ineq: Vec<usize>,
    /// Rows without the pins, and their multipliers.
    a: DMatrix<f64>,
    y: DVector<f64>,
    /// With the pins, their values, multipliers, and the pinned variables.
    ap: DMatrix<f64>,
    bp: DVector<f64>,
    yp: DVector<f64>,
    pinned: Vec<usize>,
    optimality: f64,
}

impl Newton<'_> {
    fn active_rows(&self, p: &Point, ineq: &[usize]) -> (DMatrix<f64>, DVector<f64>) {
        let n = p.x.len();
        let nc = p.e.c.len();
        let off = ineq.len();
        let mut a = DMatrix::zeros(off + nc, n);
        let mut b = DVector::zeros(off + nc);
        for (k, &i) in ineq.iter().enumerate() {
            a.set_row(k, &p.e.jac_g.row(i));
            if Some(i) == self.ls_row {
                // The least-squares row's gradient in the free variables in its
                // Gauss–Newton form −2 J_Rᵀ R, as restoration uses it.
                let r = DVector::from_column_slice(&p.e.residuals);
                let gg = p.e.jac_residuals.tr_mul(&r) * -2.0;
                for &j in &self.free {
                    a[(k, j)] = gg[j];
                }
            }
            b[k] = p.e.g[i];
        }
        let jc = self.jc_scaled(&p.e);
        let c = self.c_scaled(p);
        for i in 0..nc {
            a.set_row(off + i, &jc.row(i));
            b[off + i] = c[i];
        }
        (a, b)
    }

    fn model_rows(&self, p: &Point) -> Rows {
        let grad_f = DVector::from_column_slice(&p.e.grad_f);
        let tol = self.s.tol_feasibility;
        let all: Vec<usize> = (0..p.e.g.len())
            .filter(|&i| p.e.g[i] <= self.ns.active_slack + tol)
            .collect();
        let (mut a, mut b) = self.active_rows(p, &all);
        let y_all = multipliers(&a, &grad_f);
        let slack = self.ns.inactive_slack * p.e.f.abs() - tol;
        let ineq: Vec<usize> = all
            .iter()
            .enumerate()
            .filter(|&(k, &i)| !(y_all[k] < 0.0 && p.e.g[i] > slack))
            .map(|(_, &i)| i)
            .collect();
        if ineq.len() < all.len() {
            (a, b) = self.active_rows(p, &ineq);
        }
        let rows = a.nrows();
        let n = p.x.len();
        let mut pinned: Vec<usize> = (0..n)
            .filter(|&j| self.at_lower(j, p.x[j]) || self.at_upper(j, p.x[j]))
            .collect();
        let (mut ap, mut bp) = with_pinned(&a, &b, &pinned);
        let mut yp = multipliers(&ap, &grad_f);
        // A bound binds when its multiplier pushes outward: z >= 0 at a lower bound,
        // z <= 0 at an upper one.
        let binds = |j: usize, z: f64| {
            if self.at_upper(j, p.x[j]) {
                z <= 0.0
            } else {
                z >= 0.0
            }
        };
        let keep: Vec<usize> = pinned
            .iter()
            .enumerate()
            .filter(|&(k, &j)| binds(j, yp[rows + k]))
            .map(|(_, &j)| j)
            .collect();
        if keep.len() < pinned.len() {
            pinned = keep;
            (ap, bp) = with_pinned(&a, &b, &pinned);
            yp = multipliers(&ap, &grad_f);
        }
        let y = yp.rows(0, rows).into_owned();
        let lg = &grad_f - ap.transpose() * &yp;
        let mut optimality = lg.amax() / amax(&p.e.grad_f).max(1.0);
        for (k, &i) in ineq.iter().enumerate() {
            let mu = y[k];
            optimality = optimality.max(mu.abs() * p.e.g[i].max(0.0)).max(-mu);
        }
        Rows {
            ineq,
            a,
            y,
            ap,
            bp,
            yp,
            pinned,
            optimality,
        }
    }

    /// The problem's multipliers (λ of c unscaled, μ of g, z of the bounds) of `rows`.
    fn problem_multipliers(&self, p: &Point, rows: &Rows) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let off = rows.ineq.len();
        let lambda = (0..p.e.c.len())
            .map(|i| rows.y[off + i] / self.row_scale[i])
            .collect();
        let mut mu = vec![0.0; p.e.g.len()];
        for (k, &i) in rows.ineq.iter().enumerate() {
            mu[i] = rows.y[k].max(0.0);
        }
        let mut z = vec![0.0; p.x.len()];
        for (k, &j) in rows.pinned.iter().enumerate() {
            z[j] = rows.yp[rows.a.nrows() + k];
        }
        (lambda, mu, z)
    }

    /// ∇²L at p for the multipliers of `rows`, symmetrized.
    fn hessian<P: Problem + ?Sized>(
        &self,
        ev: &mut Evaluator<'_, P>,
        p: &Point,
        rows: &Rows,
    ) -> Result<DMatrix<f64>, String> {
        let n = p.x.len();
        let (lambda, _, _) = self.problem_multipliers(p, rows);
        let mut mu_all = vec![0.0; p.e.g.len()];
        for (k, &i) in rows.ineq.iter().enumerate() {
            mu_all[i] = rows.y[k];
        }
        let source = self.ns.hessian;
        let mut hm = DMatrix::zeros(n, n);
        if matches!(source, HessianSource::Auto | HessianSource::Exact) {
            ev.counts.hessian_evaluations += 1;
            match ev.problem.hessian(&p.x, &lambda, &mu_all, &mut hm) {
                Ok(true) => return Ok((&hm + hm.transpose()) * 0.5),
                Ok(false) if source == HessianSource::Auto => {}
                Ok(false) => return Err("the problem provides no exact Hessian".into()),
                Err(e) => return Err(e.to_string()),
            }
        }
        if matches!(source, HessianSource::Auto | HessianSource::Products) {
            let mut v = vec![0.0; n];
            let mut col = vec![0.0; n];
            for j in 0..n {
                v.fill(0.0);
                v[j] = 1.0;
                ev.counts.hessian_evaluations += 1;
                match ev
                    .problem
                    .hessian_product(&p.x, &lambda, &mu_all, &v, &mut col)
                {
                    Ok(true) => hm.set_column(j, &DVector::from_column_slice(&col)),
                    Ok(false) if source == HessianSource::Auto && j == 0 => break,
                    Ok(false) => return Err("the problem provides no Hessian products".into()),
                    Err(e) => return Err(e.to_string()),
                }
                if j + 1 == n {
                    return Ok((&hm + hm.transpose()) * 0.5);
                }
            }
        }
        // Forward differences of ∇L = ∇f − Aᵀy (A: the rows in the model, y their
        // multipliers; the pins are linear).
        let base = rows.a.transpose() * &rows.y;
        let grad0 = DVector::from_column_slice(&p.e.grad_f);
        let steps: Vec<f64> = (0..n)
            .map(|j| self.ns.hessian_step * p.x[j].abs().max(1.0))
            .collect();
        let points: Vec<Vec<f64>> = (0..n)
            .map(|j| {
                let mut xj = p.x.clone();
                xj[j] += steps[j];
                xj
            })
            .collect();
        let mut outs: Vec<Evaluation> = (0..n).map(|_| self.buffer(ev.dims)).collect();
        ev.counts.hessian_evaluations += n;
        let results = ev.problem.evaluate_batch(&points, &mut outs);
        for (j, (r, e)) in results.into_iter().zip(&outs).enumerate() {
            r.map_err(|e| e.to_string())?;
            ev.check_full(e)?;
            let q = Point {
                x: points[j].clone(),
                e: e.clone(),
                with_jacobian: true,
                eq_violation: 0.0,
            };
            let (aj, _) = self.active_rows(&q, &rows.ineq);
            let df = DVector::from_column_slice(&e.grad_f) - &grad0;
            hm.set_column(j, &((df + (&base - aj.transpose() * &rows.y)) / steps[j]));
        }
        Ok((&hm + hm.transpose()) * 0.5)
    }
}

impl Newton<'_> {
    /// ∇L = ∇f − Aᵀy at p for the rows and multipliers of `rows` (the least-squares row in
    /// its Gauss–Newton form, as the difference Hessian takes it).
    fn lagrangian_gradient(&self, p: &Point, rows: &Rows) -> DVector<f64> {
        let (a, _) = self.active_rows(p, &rows.ineq);
        DVector::from_column_slice(&p.e.grad_f) - a.transpose() * &rows.y
    }

    /// The symmetric rank-one update of `h` by the step from `from` to `to` (both with
    /// derivatives) and the change of ∇L at the multipliers of `rows`: `h + r rᵀ / (rᵀ s)`,
    /// `r = Δ∇L − h s`, skipped when `|rᵀ s| < 1e-8 ‖r‖ ‖s‖` (Nocedal & Wright, Eq. 6.24
    /// and 6.26).
    fn sr1_update(&self, h: DMatrix<f64>, from: &Point, to: &Point, rows: &Rows) -> DMatrix<f64> {
        let s = DVector::from_column_slice(&to.x) - DVector::from_column_slice(&from.x);
        let y = self.lagrangian_gradient(to, rows) - self.lagrangian_gradient(from, rows);
        let r = y - &h * &s;
        let den = r.dot(&s);
        if den.abs() <= 1e-8 * r.norm() * s.norm() || !den.is_finite() {
            return h;
        }
        let mut h = h;
        h.ger(1.0 / den, &r, &r, 1.0);
        h
    }
}

/// `a` with a unit row for each variable in `pinned` (held fixed by the step), `b` with
/// zeros.
fn with_pinned(
    a: &DMatrix<f64>,
    b: &DVector<f64>,
    pinned: &[usize],
) -> (DMatrix<f64>, DVector<f64>) {
    let (m, p) = a.shape();
    let mut ap = DMatrix::zeros(m + pinned.len(), p);
    ap.rows_mut(0, m).copy_from(a);
    for (k, &j) in pinned.iter().enumerate() {
        ap[(m + k, j)] = 1.0;
    }
    let mut bp = DVector::zeros(m + pinned.len());
    bp.rows_mut(0, m).copy_from(b);
    (ap, bp)
}

/// The equality QP of one iteration, min gᵀs + ½ sᵀ H s s.t. A s = −b, in null-space form,
/// factored once for all the damped steps tried from the same point: the SVD of A and the
/// eigendecomposition of the reduced Hessian ZᵀHZ.
pub(crate) struct NullSpaceQp {
    hess: DMatrix<f64>,
    grad: DVector<f64>,
    /// The range of Aᵀ: left vectors, singular values and right vectors of A kept.
    u: DMatrix<f64>,
    sv: Vec<f64>,
    vt: DMatrix<f64>,
    /// Orthonormal basis of the null space of A, and ZᵀHZ = Q Λ Qᵀ.
    z: DMatrix<f64>,
    q: DMatrix<f64>,
    lambda: DVector<f64>,
    /// The smallest eigenvalue of the reduced Hessian (∞ without a null space).
    pub min_eig: f64,
}

impl NullSpaceQp {
    pub fn new(a: &DMatrix<f64>, hess: DMatrix<f64>, grad: DVector<f64>) -> NullSpaceQp {
        let p = a.ncols();
        let (u, sv, vt) = if a.nrows() == 0 {
            (DMatrix::zeros(0, 0), Vec::new(), DMatrix::zeros(0, p))
        } else {
            let svd = a.clone().svd(true, true);
            let smax = svd.singular_values.max();
            let kept: Vec<usize> = (0..svd.singular_values.len())
                .filter(|&k| svd.singular_values[k] > 1e-10 * smax)
                .collect();
            let (u_all, vt_all) = match (svd.u, svd.v_t) {
                (Some(u), Some(vt)) => (u, vt),
                _ => (DMatrix::zeros(a.nrows(), 0), DMatrix::zeros(0, p)),
            };
            let u = DMatrix::from_fn(a.nrows(), kept.len(), |i, k| u_all[(i, kept[k])]);
            let vt = DMatrix::from_fn(kept.len(), p, |k, j| vt_all[(kept[k], j)]);
            let sv = kept.iter().map(|&k| svd.singular_values[k]).collect();
            (u, sv, vt)
        };
        // Orthonormal basis Z of the null space: the projector's unit eigenvectors.
        let proj = DMatrix::identity(p, p) - vt.transpose() * &vt;
        let pe = SymmetricEigen::new(proj);
        let cols: Vec<usize> = (0..p).filter(|&i| pe.eigenvalues[i] > 0.5).collect();
        let z = DMatrix::from_fn(p, cols.len(), |i, k| pe.eigenvectors[(i, cols[k])]);
        let (q, lambda, min_eig) = if cols.is_empty() {
            (DMatrix::zeros(0, 0), DVector::zeros(0), f64::INFINITY)
        } else {
            let hz = z.transpose() * &hess * &z;
            let he = SymmetricEigen::new((&hz + hz.transpose()) * 0.5);
            let m = he.eigenvalues.min();
            (he.eigenvectors, he.eigenvalues, m)
        };
        NullSpaceQp {
            hess,
            grad,
            u,
            sv,
            vt,
            z,
            q,
            lambda,
            min_eig,
        }
    }

    /// The step for row values b, uncapped. With `damping` ν, the reduced Hessian's
    /// eigenvalues are max(|λ|, 1e-8 λ_max) + ν λ_max (Levenberg–Marquardt in the null
    /// space).
    pub fn step(&self, b: &DVector<f64>, damping: f64) -> DVector<f64> {
        let mut s = DVector::zeros(self.vt.ncols());
        for k in 0..self.sv.len() {
            s -= self.vt.row(k).transpose() * (self.u.column(k).dot(b) / self.sv[k]);
        }
        if self.z.ncols() == 0 {
            return s;
        }
        let mut grad = &self.hess * &s;
        grad += &self.grad;
        let lmax = self.lambda.amax().max(1e-300);
        let mut w = self.q.transpose() * (self.z.transpose() * grad);
        for i in 0..w.len() {
            w[i] /= self.lambda[i].abs().max(1e-8 * lmax) + damping * lmax;
        }
        s - &self.z * (&self.q * w)
    }
}

/// Restore `x0` (projected onto the bounds) to feasibility by the Newton method's
/// restoration (see [`crate::Method::Newton`]): the variables the problem marks fixed
/// stay, at most [`NewtonSettings::restoration_iterations`] steps.
pub fn restore<P: Problem + ?Sized>(
    problem: &mut P,
    x0: &[f64],
    settings: &Settings,
) -> Result<Restored, SolveError> {
    let start = crate::solver::prepare(problem, x0, settings)?;
    let crate::solver::Start {
        mut ev,
        lower,
        upper,
        x,
        raw,
    } = start;
    let nt = Newton::new(&*ev.problem, settings, lower, upper, &raw);
    let mut x = x;
    let mut steps = 0;
    let p = nt
        .restore(
            &mut ev,
            &mut x,
            &settings.newton.restoration(),
            None,
            false,
            &mut steps,
        )
        .map_err(SolveError::StartEvaluation)?;
    Ok(Restored {
        feasible: p.feasible(settings.tol_feasibility),
        violation: p.violation(),
        x,
        steps,
    })
}

/// Feasibility restoration on its own: the Newton method's restoration (see
/// [`crate::Method::Newton`]) from any point, as often as needed, with the equality row
/// scales fixed once from a reference evaluation. A continuation that restores many
/// trial points of one problem sets it up once and passes each trial the Jacobians of the
/// point it came from.
#[derive(Debug, Clone)]
pub struct Restoration {
    settings: Settings,
    lower: Vec<f64>,
    upper: Vec<f64>,
    row_scale: Vec<f64>,
}

/// What [`Restoration::restore`] ends with.
#[derive(Debug, Clone)]
pub struct RestoredPoint {
    /// The restored point (within the bounds, fixed variables unchanged).
    pub x: Vec<f64>,
    /// The problem's evaluation at `x` (values and residuals; derivatives too when
    /// `derivatives`).
    pub evaluation: Evaluation,
    /// Whether `evaluation` holds the derivatives at `x`.
    pub derivatives: bool,
    /// Whether `x` meets the rows of [`RestoreSettings::rows`] within
    /// [`Settings::tol_feasibility`].
    pub feasible: bool,
    /// Largest violation of those rows, `max(|c_i|, max(0, -g_i)))`.
    pub violation: f64,
    /// Restoration steps taken.
    pub steps: usize,
    /// Evaluations made.
    pub counts: crate::Counts,
}

impl Restoration {
    /// Set up for `problem` (its bounds and [`Problem::restoration_fixed`]) with
    /// `settings` (their [`Settings::tol_feasibility`]): each equality is scaled by its
    /// largest derivative in the variables restoration moves at `reference`, an
    /// evaluation with derivatives (e.g. at the first point to restore).
    pub fn new<P: Problem + ?Sized>(
        problem: &P,
        reference: &Evaluation,
        settings: &Settings,
    ) -> Result<Self, SolveError> {
        settings.validate()?;
        let d = problem.dims();
        let (lower, upper) = crate::solver::bounds(problem, d.n)?;
        if reference.jac_c.shape() != (d.n_eq, d.n) {
            return Err(SolveError::Dimension {
                what: "reference jac_c rows",
                expected: d.n_eq,
                got: reference.jac_c.nrows(),
            });
        }
        let free = free_variables(problem, d.n);
        Ok(Self {
            settings: settings.clone(),
            lower,
            upper,
            row_scale: row_scales(reference, &free),
        })
    }

    /// The equality row scales (the violation restoration lowers is `sum |c_i| / scale_i`
    /// plus the inequalities' violation).
    pub fn row_scale(&self) -> &[f64] {
        &self.row_scale
    }

    /// Restore from `x` (projected onto the bounds) as `opts` says. With `jacobians` (an
    /// evaluation with derivatives at a nearby point, e.g. the one a trial step started
    /// from), the steps take those on value-only evaluations until `opts.refresh` asks for
    /// fresh ones; with `None`, the derivatives at `x`. An evaluation that fails at `x` or
    /// where fresh derivatives are needed is an error; one that fails at a trial point of
    /// the line search shortens the step.
    pub fn restore<P: Problem + ?Sized>(
        &self,
        problem: &mut P,
        x: &[f64],
        jacobians: Option<&Evaluation>,
        opts: &RestoreSettings,
    ) -> Result<RestoredPoint, SolveError> {
        self.restore_cancellable(problem, x, jacobians, opts, None)
    }

    /// [`Restoration::restore`] that another thread may stop: once `cancel` is set, every
    /// further evaluation fails at once (an error at `x`, a shorter step in a line
    /// search), so the restoration ends at its next evaluation.
    pub fn restore_cancellable<P: Problem + ?Sized>(
        &self,
        problem: &mut P,
        x: &[f64],
        jacobians: Option<&Evaluation>,
        opts: &RestoreSettings,
        cancel: Option<&AtomicBool>,
    ) -> Result<RestoredPoint, SolveError> {
        opts.validate()?;
        let dims = problem.dims();
        if x.len() != dims.n {
            return Err(SolveError::Dimension {
                what: "x",
                expected: dims.n,
                got: x.len(),
            });
        }
        if let Some(index) = x.iter().position(|v| !v.is_finite()) {
            return Err(SolveError::NonFiniteStart {
                index,
                value: x[index],
            });
        }
        let nt = Newton::with_row_scale(
            &*problem,
            &self.settings,
            self.lower.clone(),
            self.upper.clone(),
            self.row_scale.clone(),
        );
        let frozen = jacobians.map(|e| (nt.jc_scaled(e), e.jac_g.clone(), e.jac_residuals.clone()));
        let mut ev = Evaluator {
            problem,
            dims,
            counts: Default::default(),
            cancel,
        };
        let mut x: Vec<f64> = (0..dims.n)
            .map(|j| x[j].clamp(self.lower[j], self.upper[j]))
            .collect();
        let mut steps = 0;
        let p = nt
            .restore(
                &mut ev,
                &mut x,
                opts,
                frozen.as_ref().map(|(c, g, r)| (c, g, r)),
                false,
                &mut steps,
            )
            .map_err(SolveError::StartEvaluation)?;
        let tol = self.settings.tol_feasibility;
        let (feasible, violation) = match opts.rows {
            RestoreRows::All => (p.feasible(tol), p.violation()),
            RestoreRows::Equalities => (p.eq_violation <= tol, p.eq_violation),
        };
        ev.counts.restoration_steps += steps;
        Ok(RestoredPoint {
            x,
            evaluation: p.e,
            derivatives: p.with_jacobian,
            feasible,
            violation,
            steps,
            counts: ev.counts,
        })
    }
}

impl Newton<'_> {
    /// The Newton iteration from x (restored first).
    pub(crate) fn iterate<P: Problem + ?Sized>(
        &self,
        ev: &mut Evaluator<'_, P>,
        x0: Vec<f64>,
        observer: &mut dyn Observer,
    ) -> Solution {
        let tol = self.s.tol_feasibility;
        let mut x = x0;
        let mut steps = 0;
        let mut iterations = 0;
        let start = self
            .restore(ev, &mut x, &self.ns.restoration(), None, false, &mut steps)
            .and_then(|p| self.with_jacobian(ev, p));
        let mut cur = match start {
            Ok(p) => p,
            Err(msg) => {
                // No point to iterate from: the start as it is.
                let p = self.point(ev, &x, true).ok();
                return self.finish(ev, p, None, Status::EvaluationFailure(msg), 0, steps);
            }
        };
        let mut i0 = info(0, &cur, f64::NAN, 0.0, f64::NAN, f64::NAN);
        i0.evaluations = ev.counts.values;
        if observer.iteration(&i0) == Action::Stop {
            let rows = self.model_rows(&cur);
            return self.finish(ev, Some(cur), Some(rows), Status::UserStop, 0, steps);
        }
        let mut damping = self.ns.initial_damping;
        let mut history = Vec::new();
        let mut optimality;
        let mut predicted_gain = f64::NAN;
        let mut model: Option<(Rows, NullSpaceQp)> = None;
        // The rows of the last model, for the multipliers at the end.
        let mut last_rows: Option<Rows> = None;
        // The Hessian carried to the next model (HessianRefresh), with its age in
        // iterations (that of the current model's in model_age); the last model's
        // Hessian, for the solution.
        let mut held: Option<(DMatrix<f64>, usize)> = self
            .ns
            .initial_hessian
            .as_ref()
            .map(|h| ((h + h.transpose()) * 0.5, 0));
        // Whether the held Hessian is still the seed (nothing in this solve has checked it).
        let mut seed_in_use = held.is_some();
        let mut model_age = 0;
        let mut last_hessian: Option<DMatrix<f64>> = None;
        // The refresh in use, and whether a held Hessian's stall still falls back to it
        // (NewtonSettings::held_stall_iterations).
        let mut refresh = self.ns.refresh;
        let mut fallback =
            matches!(refresh, HessianRefresh::Held { .. }) && self.ns.held_stall_iterations > 0;
        // A copy of the problem for speculative trial steps
        // (NewtonSettings::speculative_trials).
        let mut spare = if self.ns.speculative_trials {
            ev.problem.fork()
        } else {
            None
        };
        let status = loop {
            let (rows, qp) = match model.take() {
                Some(m) => m,
                None => {
                    let rows = self.model_rows(&cur);
                    optimality = rows.optimality;
                    let feasible = cur.feasible(tol);
                    if feasible && optimality <= self.s.tol_stationarity {
                        last_rows = Some(rows);
                        break Status::Converged;
                    }
                    if iterations >= self.s.max_iterations {
                        last_rows = Some(rows);
                        break Status::IterationLimit;
                    }
                    if ev.counts.values >= self.s.max_evaluations {
                        last_rows = Some(rows);
                        break Status::EvaluationLimit;
                    }
                    history.push(cur.e.f);
                    let k = if fallback {
                        self.ns.held_stall_iterations.min(self.ns.stall_iterations)
                    } else {
                        self.ns.stall_iterations
                    };
                    if k > 0
                        && history.len() > k
                        && history[history.len() - 1 - k] - cur.e.f
                            < self.ns.gain_tolerance * cur.e.f.abs()
                    {
                        if !(fallback && feasible) {
                            last_rows = Some(rows);
                            break Status::Stalled;
                        }
                        // The held Hessian is let go (NewtonSettings::held_stall_iterations).
                        fallback = false;
                        refresh = HessianRefresh::EveryIteration;
                        held = None;
                        damping = self.ns.initial_damping;
                        history.clear();
                        history.push(cur.e.f);
                    }
                    let reuse = match (held.take(), refresh) {
                        (Some((h, age)), HessianRefresh::Held { max_age }) if age < max_age => {
                            Some((h, age))
                        }
                        (Some((h, 0)), HessianRefresh::EveryIteration) => Some((h, 0)),
                        _ => None,
                    };
                    seed_in_use &= reuse.is_some();
                    let hess = match reuse {
                        Some((h, age)) => {
                            ev.counts.held_hessians += 1;
                            model_age = age;
                            h
                        }
                        None => match self.hessian(ev, &cur, &rows) {
                            Ok(h) => {
                                ev.counts.hessians += 1;
                                model_age = 0;
                                h
                            }
                            Err(msg) => {
                                last_rows = Some(rows);
                                break Status::EvaluationFailure(msg);
                            }
                        },
                    };
                    let grad = DVector::from_column_slice(&cur.e.grad_f);
                    let gain_met = |qp: &NullSpaceQp, gain: f64| {
                        feasible
                            && self.ns.gain_tolerance > 0.0
                            && qp.min_eig > 0.0
                            && gain <= self.ns.gain_tolerance * cur.e.f.abs()
                    };
                    let mut qp = NullSpaceQp::new(&rows.ap, hess, grad.clone());
                    predicted_gain = -grad.dot(&qp.step(&rows.bp, 0.0));
                    // The gain predicted by the seed (another problem's Hessian, or the
                    // caller's) is only a hint: convergence by it is confirmed with a
                    // fresh Hessian.
                    if seed_in_use && gain_met(&qp, predicted_gain) {
                        match self.hessian(ev, &cur, &rows) {
                            Ok(h) => {
                                ev.counts.hessians += 1;
                                model_age = 0;
                                seed_in_use = false;
                                qp = NullSpaceQp::new(&rows.ap, h, grad.clone());
                                predicted_gain = -grad.dot(&qp.step(&rows.bp, 0.0));
                            }
                            Err(msg) => {
                                last_rows = Some(rows);
                                break Status::EvaluationFailure(msg);
                            }
                        }
                    }
                    last_hessian = Some(qp.hess.clone());
                    if gain_met(&qp, predicted_gain) {
                        last_rows = Some(rows);
                        break Status::Converged;
                    }
                    (rows, qp)
                }
            };
            let frozen = (
                self.jc_scaled(&cur.e),
                cur.e.jac_g.clone(),
                cur.e.jac_residuals.clone(),
            );
            let (step, largest_cap) = self.damped_step(ev, &cur, &rows, &qp, damping);
            // With a spare copy of the problem, the step that a rejection would try next
            // (at 4 ν) is tried at the same time on a second thread; the iterates are those
            // of trying them one after the other.
            let (first, second) = match spare.as_mut() {
                None => (
                    self.try_step(ev, &cur, &rows, &frozen, &step, &mut steps),
                    None,
                ),
                Some(sp) => {
                    let d2 = (4.0 * damping).max(1e-8);
                    let (step2, _) = self.damped_step(ev, &cur, &rows, &qp, d2);
                    let cancel = AtomicBool::new(false);
                    let dims = ev.dims;
                    let (a, (b, counts2, steps2)) = std::thread::scope(|scope| {
                        let this = &*self;
                        let (cur, rows, frozen, step2, cancel) =
                            (&cur, &rows, &frozen, &step2, &cancel);
                        let spec = scope.spawn(move || {
                            let mut ev2 = Evaluator {
                                problem: &mut **sp,
                                dims,
                                counts: Counts::default(),
                                cancel: Some(cancel),
                            };
                            let mut s2 = 0;
                            let b = this.try_step(&mut ev2, cur, rows, frozen, step2, &mut s2);
                            (b, ev2.counts, s2)
                        });
                        let a = self.try_step(ev, cur, rows, frozen, &step, &mut steps);
                        if a.is_some() {
                            cancel.store(true, Ordering::Relaxed);
                        }
                        (a, spec.join().expect("the speculative trial step panicked"))
                    });
                    if a.is_none() {
                        // Used: the work of the serial method's next trial.
                        ev.counts.add_evaluations(&counts2);
                        steps += steps2;
                    } else {
                        // Cancelled: how far it got depends on the threads' timing.
                        ev.counts.speculative_evaluations += counts2.values + counts2.gradients;
                    }
                    (a, Some((step2, b)))
                }
            };
            // The trials in serial order: each rejection raises ν by 4; a rejected step too
            // small to move x ends the solve as stalled.
            let mut taken = None;
            let mut stalled = false;
            for (st, pt) in std::iter::once((step, first)).chain(second) {
                if let Some(pt) = pt {
                    taken = Some((pt, st));
                    break;
                }
                damping = (4.0 * damping).max(1e-8);
                if st.amax() < 1e-12 {
                    stalled = true;
                    break;
                }
            }
            if stalled {
                last_rows = Some(rows);
                break Status::Stalled;
            }
            let Some((pt, step)) = taken else {
                model = Some((rows, qp));
                continue;
            };
            iterations += 1;
            let step_norm = step.amax();
            let mut it = info(
                iterations,
                &pt,
                rows.optimality,
                step_norm,
                damping,
                predicted_gain,
            );
            it.evaluations = ev.counts.values;
            let stop = observer.iteration(&it) == Action::Stop;
            if largest_cap == 0.0 || step_norm < 0.5 * largest_cap {
                damping /= 3.0;
            }
            if let HessianRefresh::Held { .. } = refresh {
                let h = self.sr1_update(qp.hess, &cur, &pt, &rows);
                last_hessian = Some(h.clone());
                held = Some((h, model_age + 1));
            }
            cur = pt;
            if stop {
                break Status::UserStop;
            }
        };
        // Multipliers at the final point: those of its model, else computed there.
        let rows = match last_rows {
            Some(rows) if status != Status::UserStop => rows,
            _ => self.model_rows(&cur),
        };
        // A feasible end whose multipliers exceed the elastic limit: degenerate rows.
        let degenerate = !matches!(status, Status::Converged | Status::UserStop)
            && cur.feasible(tol)
            && amax(rows.y.as_slice()) > self.s.elastic_multiplier_limit;
        let status = if degenerate {
            Status::UnboundedMultipliers
        } else {
            status
        };
        let mut sol = self.finish(ev, Some(cur), Some(rows), status, iterations, steps);
        sol.hessian = last_hessian;
        sol
    }

    /// The model's step at damping ν from `cur`, scaled to the step limits, and the
    /// largest finite limit.
    fn damped_step<P: Problem + ?Sized>(
        &self,
        ev: &Evaluator<'_, P>,
        cur: &Point,
        rows: &Rows,
        qp: &NullSpaceQp,
        damping: f64,
    ) -> (DVector<f64>, f64) {
        let n = cur.x.len();
        // The inequalities' slack is used up by the step in proportion 1/(1 + ν):
        // heavily damped steps stay near the current point instead of heading for the
        // boundary. Equalities met to the restoration's target are left to it (their
        // tiny residuals would otherwise steer the minimum-norm step).
        let mut b = rows.bp.clone();
        let off = rows.ineq.len();
        for v in b.rows_mut(0, off).iter_mut() {
            if *v > 0.0 {
                *v /= 1.0 + damping;
            }
        }
        if cur.eq_violation <= 0.1 * self.s.tol_feasibility {
            b.rows_mut(off, cur.e.c.len()).fill(0.0);
        }
        let mut step = qp.step(&b, damping);
        // Heavy damping shrinks the null-space part only: beyond ν = 16 the whole step
        // (its range part, onto the linearized rows, too) shrinks with it.
        let mut scale: f64 = (16.0 / damping).min(1.0);
        let mut caps = vec![f64::INFINITY; n];
        ev.problem.step_limits_at(&cur.x, &mut caps);
        let largest_cap = caps
            .iter()
            .filter(|c| c.is_finite())
            .fold(0.0f64, |m, c| m.max(*c));
        for j in 0..n {
            if step[j].abs() > caps[j] {
                scale = scale.min(caps[j] / step[j].abs());
            }
        }
        step *= scale;
        (step, largest_cap)
    }

    /// The point `cur + step` (within the bounds), restored with the Jacobians `frozen`
    /// of `cur`, with its derivatives: `Some` when it is accepted (feasible, `f` not
    /// raised beyond what restoration may add).
    fn try_step<P: Problem + ?Sized>(
        &self,
        ev: &mut Evaluator<'_, P>,
        cur: &Point,
        rows: &Rows,
        frozen: &(DMatrix<f64>, DMatrix<f64>, DMatrix<f64>),
        step: &DVector<f64>,
        steps: &mut usize,
    ) -> Option<Point> {
        let tol = self.s.tol_feasibility;
        let mut xt = cur.x.clone();
        for j in 0..xt.len() {
            xt[j] = (cur.x[j] + step[j]).clamp(self.lower[j], self.upper[j]);
        }
        let trial = self.restore(
            ev,
            &mut xt,
            &self.ns.restoration(),
            Some((&frozen.0, &frozen.1, &frozen.2)),
            true,
            steps,
        );
        // Restoration at fixed linearized objective may raise f to second order: by up
        // to the multipliers times the feasibility tolerance it is allowed.
        let allowance = if self.keep_objective {
            amax(rows.y.as_slice()) * tol
        } else {
            0.0
        };
        match trial {
            Ok(pt) if pt.feasible(tol) && (pt.e.f <= cur.e.f + allowance || !cur.feasible(tol)) => {
                self.with_jacobian(ev, pt).ok()
            }
            _ => None,
        }
    }

    fn finish<P: Problem + ?Sized>(
        &self,
        ev: &mut Evaluator<'_, P>,
        p: Option<Point>,
        rows: Option<Rows>,
        status: Status,
        iterations: usize,
        steps: usize,
    ) -> Solution {
        ev.counts.restoration_steps += steps;
        let n = self.lower.len();
        let Some(p) = p else {
            return Solution {
                status,
                x: vec![f64::NAN; n],
                f: f64::NAN,
                c: vec![f64::NAN; ev.dims.n_eq],
                g: vec![f64::NAN; ev.dims.n_ineq],
                lambda: vec![0.0; ev.dims.n_eq],
                mu: vec![0.0; ev.dims.n_ineq],
                z: vec![0.0; n],
                iterations,
                counts: ev.counts,
                constraint_violation: f64::INFINITY,
                kkt: Default::default(),
                hessian: None,
            };
        };
        let (lambda, mu, z) = match &rows {
            Some(r) => self.problem_multipliers(&p, r),
            None => (vec![0.0; p.e.c.len()], vec![0.0; p.e.g.len()], vec![0.0; n]),
        };
        let k = kkt(&p.x, &p.e, &lambda, &mu, &z, &self.lower, &self.upper);
        Solution {
            status,
            constraint_violation: p.violation(),
            x: p.x,
            f: p.e.f,
            c: p.e.c,
            g: p.e.g,
            lambda,
            mu,
            z,
            iterations,
            counts: ev.counts,
            kkt: k,
            hessian: None,
        }
    }
}

/// The observer's record of an iteration (its evaluation count filled by the caller).
fn info(
    iteration: usize,
    p: &Point,
    optimality: f64,
    step_norm: f64,
    damping: f64,
    predicted_decrease: f64,
) -> IterationInfo<'_> {
    IterationInfo {
        iteration,
        x: &p.x,
        f: p.e.f,
        violation: p.violation(),
        stationarity: optimality,
        step_norm,
        alpha: if iteration == 0 { 0.0 } else { 1.0 },
        penalty: f64::NAN,
        elastic: false,
        qp_iterations: 0,
        second_order_correction: false,
        damped: false,
        evaluations: 0,
        damping,
        predicted_decrease,
    }
}
