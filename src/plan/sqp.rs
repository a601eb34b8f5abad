//! SQP on Eq. (3) from the continuation's feasible point, with the Hessian of the
//! Lagrangian by differences of the exact gradients.
//!
//! Each iteration:
//! 1. the multipliers y of the rows A (the path row, active at minimum-time solutions unless
//!    its multiplier is negative with a large slack, the terminal rows, and unit rows for
//!    knots held on their bound) by least squares on ∇t_f = Aᵀ y, and the optimality
//!    residual ‖∇t_f − Aᵀ y‖∞;
//! 2. the Hessian of the Lagrangian ∇²L = −∇(Aᵀ y) by forward differences of the exact
//!    row Jacobians, one sensitivity pass per decision variable, split across threads;
//! 3. the Newton step of the equality QP in null-space form: a minimum-norm step onto the
//!    linearized rows (using up the path row's slack), then the reduced Newton step with
//!    the reduced Hessian's eigenvalues made positive (|λ|, floored) plus a
//!    Levenberg–Marquardt shift ν λ_max, the step capped per variable;
//! 4. restoration of the rows at the new t_f by steps in the knots (Gauss–Newton on the
//!    tracking while the path row is violated, then minimum-norm onto the terminal rows;
//!    value-only simulations with the iteration's Jacobians, refreshed when they stall);
//!    the step is accepted when the restored point is feasible and t_f did not grow, else
//!    ν grows and the step is tried again.
//!
//! Every iterate is feasible, so stopping early still gives a usable trajectory. The test
//! of convergence: the reduced Hessian positive definite and the undamped Newton step's
//! predicted gain in t_f below [`SqpSettings::gain_tolerance`] (or the optimality residual
//! below [`SqpSettings::optimality_tolerance`]); it stops as stalled when t_f fell by less
//! than the gain tolerance over [`SqpSettings::stall_iterations`] iterations.

use super::controls::ALPHA_BOUND;
use super::homotopy::min_norm_step;
use super::problem::{PathTolerance, SlewProblem};
use super::sim::SimError;
use nalgebra::{DMatrix, DVector, SymmetricEigen};
use rayon::prelude::*;
use std::time::Instant;

/// Settings of [`sqp`] (part of [`super::OptimizeSettings`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SqpSettings {
    /// Iterations allowed. Default 150.
    pub max_iterations: usize,
    /// Converged at a feasible point when ‖∇t_f − Aᵀ y‖∞ (the rows scaled to unit gradient
    /// at the start) and the path row's complementarity y_g·g are below this. Default 1e-6.
    pub optimality_tolerance: f64,
    /// Or when the reduced Hessian is positive definite and the undamped Newton step would
    /// lower t_f by less than this fraction of t_f (the local quadratic model's estimate of
    /// the gain left). Default 2e-5 (18 µs on a 0.9 s slew).
    pub gain_tolerance: f64,
    /// Iterations over which t_f must fall by the gain tolerance, else the SQP stops as
    /// stalled. Default 20.
    pub stall_iterations: usize,
    /// Difference step of the Hessian: rad for knots, relative for t_f. Default 1e-6.
    pub hessian_step: f64,
    /// Largest change of a knot per step, rad. Default 0.3.
    pub max_knot_step: f64,
    /// Largest relative change of t_f per step. Default 0.02.
    pub max_time_step: f64,
}

impl Default for SqpSettings {
    fn default() -> Self {
        SqpSettings {
            max_iterations: 150,
            optimality_tolerance: 1e-6,
            gain_tolerance: 2e-5,
            stall_iterations: 20,
            hessian_step: 1e-6,
            max_knot_step: 0.3,
            max_time_step: 0.02,
        }
    }
}

/// One accepted iteration of [`sqp`].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct SqpIteration {
    pub iteration: usize,
    pub t_f: f64,
    /// Path row g (≥ 0 feasible, scaled as in [`super::problem`]).
    pub path_row: f64,
    /// Largest unscaled terminal row.
    pub row_violation: f64,
    /// Multiplier of the path row (0 while it is not active).
    pub multiplier: f64,
    /// Optimality residual at the iteration's start point (see
    /// [`SqpSettings::optimality_tolerance`]).
    pub optimality: f64,
    /// The t_f decrease the undamped Newton step predicted there, s.
    pub predicted_gain: f64,
    /// Infinity norm of the step taken and the damping ν it was computed with.
    pub step: f64,
    pub damping: f64,
}

/// How [`sqp`] ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SqpStatus {
    /// The optimality test passed at a feasible point.
    Converged,
    /// The iteration limit was reached.
    IterationLimit,
    /// t_f fell by less than [`SqpSettings::gain_tolerance`] · t_f over the last
    /// [`SqpSettings::stall_iterations`] iterations.
    Stalled,
    /// No damped Newton step could be restored to a feasible point with a smaller t_f.
    StepFailed,
    /// A simulation next to the current point failed (for the Hessian); the current point
    /// is kept.
    EvaluationFailed,
}

/// What [`sqp`] ended with.
#[derive(Debug, Clone)]
pub struct SqpOutcome {
    /// The last accepted point (feasible if `feasible`).
    pub x: Vec<f64>,
    pub status: SqpStatus,
    pub iterations: usize,
    pub feasible: bool,
    /// Optimality residual at `x`.
    pub optimality: f64,
    /// The t_f decrease the last undamped Newton step predicted, s.
    pub predicted_gain: f64,
    /// Sensitivity passes for the Hessian, and their wall time, s.
    pub hessian_passes: usize,
    pub hessian_seconds: f64,
}

impl SqpOutcome {
    pub fn converged(&self) -> bool {
        self.status == SqpStatus::Converged
    }
}

struct Full {
    /// Whether `jr` and `jc` were computed.
    with_jacobian: bool,
    /// R_k with ‖R‖² = ∫ d² dt / ε_ref, and ∂R/∂x (all columns).
    r: DVector<f64>,
    jr: DMatrix<f64>,
    /// Path row g = a t_f + b − ‖R‖².
    g: f64,
    /// Scaled terminal rows and their Jacobian (all columns).
    c: DVector<f64>,
    jc: DMatrix<f64>,
    raw_violation: f64,
}

fn evaluate_full(
    problem: &mut SlewProblem,
    x: &[f64],
    row_scale: &[f64],
    buf: &mut rqp::Evaluation,
    with_jacobian: bool,
) -> Result<Full, SimError> {
    problem.sim.run(x, with_jacobian)?;
    problem.fill_pass(x, buf);
    let pass = problem.sim.pass();
    let n = problem.sim.steps;
    let p = x.len();
    let t_f = x[0];
    let eps_ref = match problem.path {
        PathTolerance::Rms(r) => r * r,
        PathTolerance::Integral(e) => e,
    };
    let mut r = DVector::zeros(n + 1);
    let mut jr = DMatrix::zeros(n + 1, p);
    for k in 0..=n {
        let w = if k == 0 || k == n { 0.5 } else { 1.0 };
        let a = (w / n as f64 / eps_ref).sqrt(); // R_k = a √t_f d_k
        let st = t_f.sqrt();
        r[k] = a * st * pass.path_d[k];
        for j in 0..p {
            jr[(k, j)] = a * st * pass.path_jac[(k, j)];
        }
        jr[(k, 0)] += a * pass.path_d[k] / (2.0 * st);
    }
    let nc = buf.c.len();
    let mut c = DVector::zeros(nc);
    let mut jc = DMatrix::zeros(nc, p);
    for i in 0..nc {
        c[i] = buf.c[i] / row_scale[i];
        for j in 0..p {
            jc[(i, j)] = buf.jac_c[(i, j)] / row_scale[i];
        }
    }
    Ok(Full {
        with_jacobian,
        r,
        jr,
        g: buf.g[0],
        c,
        jc,
        raw_violation: buf.c.iter().fold(0.0, |m: f64, v| m.max(v.abs())),
    })
}

/// Restore feasibility at fixed t_f by steps in the knots: while the path row is violated,
/// Gauss–Newton steps on the tracking under the linearized terminal rows
/// ([`tracking_step`]); once it is met, minimum-norm steps onto the terminal rows that keep
/// it ([`projection_step`]); line search on the ℓ1 violation. The steps use the Jacobians
/// `frozen` (`None`: computed at x) with value-only simulations, refreshed when a step fails
/// or contracts the violation by less than 4; the result may carry no Jacobians.
fn restore_full(
    problem: &mut SlewProblem,
    x: &mut [f64],
    row_scale: &[f64],
    buf: &mut rqp::Evaluation,
    tol: f64,
    max_it: usize,
    frozen: Option<(&DMatrix<f64>, &DMatrix<f64>)>,
) -> Result<Full, SimError> {
    let p = x.len();
    let mut e = evaluate_full(problem, x, row_scale, buf, frozen.is_none())?;
    let (mut jr, mut jc) = match frozen {
        Some((r, c)) => (r.clone(), c.clone()),
        None => (e.jr.clone(), e.jc.clone()),
    };
    let mut fresh = frozen.is_none();
    let viol = |e: &Full| e.c.lp_norm(1) + (-e.g).max(0.0);
    let mut it = 0;
    while it < max_it && !(e.raw_violation <= 0.1 * tol && e.g >= 0.0) {
        it += 1;
        let knot_step = |jr: &DMatrix<f64>, jc: &DMatrix<f64>| {
            if e.g < 0.0 {
                tracking_step(jr, &e.r, jc, &e.c)
            } else {
                projection_step(jr, &e.r, jc, &e.c, tol)
            }
        };
        let mut step = knot_step(&jr, &jc);
        // Knots on their bound that the step pushes outward stay where they are.
        let out: Vec<usize> = (1..p)
            .filter(|&j| at_bound(x[j]) && x[j] * step[j - 1] > 0.0)
            .collect();
        if !out.is_empty() {
            let (mut jr0, mut jc0) = (jr.clone(), jc.clone());
            for &j in &out {
                jr0.column_mut(j).fill(0.0);
                jc0.column_mut(j).fill(0.0);
            }
            step = knot_step(&jr0, &jc0);
        }
        let big = step.amax();
        if big > 0.3 {
            step *= 0.3 / big;
        }
        let v0 = viol(&e);
        let mut t = 1.0;
        let mut accepted = None;
        for _ in 0..8 {
            let mut xt = x.to_vec();
            for j in 1..p {
                xt[j] = (x[j] + t * step[j - 1]).clamp(-ALPHA_BOUND, ALPHA_BOUND);
            }
            if let Ok(et) = evaluate_full(problem, &xt, row_scale, buf, false) {
                if viol(&et) < (1.0 - 1e-4 * t) * v0 {
                    accepted = Some((xt, et));
                    break;
                }
            }
            t *= 0.5;
        }
        match accepted {
            Some((xt, et)) => {
                x.copy_from_slice(&xt);
                if viol(&et) > 0.25 * v0 {
                    // Slow contraction: the Jacobians are too far off; refresh them here.
                    e = evaluate_full(problem, x, row_scale, buf, true)?;
                    jr = e.jr.clone();
                    jc = e.jc.clone();
                    fresh = true;
                } else {
                    e = et;
                    fresh = false;
                }
            }
            None if !fresh => {
                e = evaluate_full(problem, x, row_scale, buf, true)?;
                jr = e.jr.clone();
                jc = e.jc.clone();
                fresh = true;
            }
            None => break,
        }
    }
    Ok(e)
}

/// Whether a knot sits on its bound ±[`ALPHA_BOUND`].
fn at_bound(alpha: f64) -> bool {
    alpha.abs() >= ALPHA_BOUND * (1.0 - 1e-12)
}

/// `a` with a unit row for each knot in `pinned` (held fixed by the step), `b` with zeros.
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

/// A Gauss–Newton step in the knots on the tracking, min ‖R + J_R s‖² subject to the
/// linearized terminal rows C s = −c: the path row's restoration when it is violated.
fn tracking_step(
    jr: &DMatrix<f64>,
    r: &DVector<f64>,
    jc: &DMatrix<f64>,
    c: &DVector<f64>,
) -> DVector<f64> {
    let m = jr.ncols() - 1;
    let nc = c.len();
    let jrk = jr.columns(1, m);
    let h = jrk.transpose() * jrk;
    let dmax = (0..m).map(|j| h[(j, j)]).fold(0.0, f64::max).max(1e-300);
    let mut kkt = DMatrix::zeros(m + nc, m + nc);
    let mut rhs = DVector::zeros(m + nc);
    kkt.view_mut((0, 0), (m, m)).copy_from(&h);
    for j in 0..m {
        kkt[(j, j)] += 1e-6 * dmax;
    }
    rhs.rows_mut(0, m).copy_from(&(-(jrk.transpose() * r)));
    for i in 0..nc {
        for j in 0..m {
            kkt[(m + i, j)] = jc[(i, j + 1)];
            kkt[(j, m + i)] = jc[(i, j + 1)];
        }
        kkt[(m + i, m + i)] = -1e-14;
        rhs[m + i] = -c[i];
    }
    match kkt.lu().solve(&rhs) {
        Some(sol) => sol.rows(0, m).into_owned(),
        None => DVector::zeros(m),
    }
}

/// The minimum-norm step in the knots onto the linearized terminal rows that keeps the
/// (met) path row from falling to first order.
fn projection_step(
    jr: &DMatrix<f64>,
    r: &DVector<f64>,
    jc: &DMatrix<f64>,
    c: &DVector<f64>,
    tol: f64,
) -> DVector<f64> {
    let m = jr.ncols() - 1;
    let nr = c.len() + 1;
    let mut a = DMatrix::zeros(nr, m);
    let mut b = DVector::zeros(nr);
    for i in 0..c.len() {
        for j in 0..m {
            a[(i, j)] = jc[(i, j + 1)];
        }
        b[i] = c[i];
    }
    let gg = -2.0 * jr.transpose() * r;
    for j in 0..m {
        a[(nr - 1, j)] = gg[j + 1];
    }
    // Aim slightly inside, so the next point stays feasible despite curvature.
    b[nr - 1] = -1e-3 * tol;
    min_norm_step(&a, &b)
}

/// The active rows A (the path row when `with_path`, then the terminal rows) and their
/// values.
fn active_rows(e: &Full, rms_mode: bool, with_path: bool) -> (DMatrix<f64>, DVector<f64>) {
    let p = e.jc.ncols();
    let nc = e.c.len();
    let off = usize::from(with_path);
    let mut a = DMatrix::zeros(off + nc, p);
    let mut b = DVector::zeros(off + nc);
    if with_path {
        let mut gg = -2.0 * e.jr.transpose() * &e.r;
        if rms_mode {
            gg[0] += 1.0;
        }
        a.set_row(0, &gg.transpose());
        b[0] = e.g;
    }
    for i in 0..nc {
        a.set_row(off + i, &e.jc.row(i));
        b[off + i] = e.c[i];
    }
    (a, b)
}

/// Least-squares multipliers of ∇t_f = e_0 ≈ Aᵀ y.
fn multipliers(a: &DMatrix<f64>) -> DVector<f64> {
    let mut m = a * a.transpose();
    let tr = m.trace().max(1e-300);
    for i in 0..m.nrows() {
        m[(i, i)] += 1e-14 * tr;
    }
    let rhs = a.column(0).into_owned();
    match m.cholesky() {
        Some(ch) => ch.solve(&rhs),
        None => DVector::zeros(a.nrows()),
    }
}

/// The quadratic model of one iteration: the row values, the factored QP, the path row's
/// multiplier and whether the path row is in the model.
struct Model {
    b: DVector<f64>,
    qp: NullSpaceQp,
    mu: f64,
    with_path: bool,
}

/// The rows of one iteration's model: the path row (active at minimum-time solutions and
/// kept, its slack used by the step, unless its multiplier is negative with a slack over
/// 5 % of t_f, as when other rows decide t_f), the terminal rows, and unit rows for the knots
/// on their bound while their multiplier says the bound is binding.
struct Rows {
    /// Path and terminal rows, and their least-squares multipliers.
    a: DMatrix<f64>,
    y: DVector<f64>,
    /// The same with the bound rows appended, and the row values.
    ap: DMatrix<f64>,
    bp: DVector<f64>,
    /// The path row's multiplier (0 when it is not in the model).
    mu: f64,
    with_path: bool,
    /// ‖∇t_f − Aᵀ y‖∞, the path row's complementarity and sign.
    optimality: f64,
}

fn model_rows(e: &Full, x: &[f64], rms_mode: bool) -> Rows {
    let (mut a, mut b) = active_rows(e, rms_mode, true);
    let with_path = !(multipliers(&a)[0] < 0.0 && e.g > 0.05 * x[0]);
    if !with_path {
        (a, b) = active_rows(e, rms_mode, false);
    }
    let rows = a.nrows();
    let mut pinned: Vec<usize> = (1..x.len()).filter(|&j| at_bound(x[j])).collect();
    let (mut ap, mut bp) = with_pinned(&a, &b, &pinned);
    let mut yp = multipliers(&ap);
    let keep: Vec<usize> = pinned
        .iter()
        .enumerate()
        .filter(|&(k, &j)| yp[rows + k] * x[j] <= 0.0)
        .map(|(_, &j)| j)
        .collect();
    if keep.len() < pinned.len() {
        pinned = keep;
        (ap, bp) = with_pinned(&a, &b, &pinned);
        yp = multipliers(&ap);
    }
    let y = yp.rows(0, rows).into_owned();
    let mu = if with_path { y[0] } else { 0.0 };
    let mut lg = -(ap.transpose() * &yp);
    lg[0] += 1.0;
    let optimality = lg.amax().max(mu.abs() * e.g.max(0.0)).max(-mu);
    Rows {
        a,
        y,
        ap,
        bp,
        mu,
        with_path,
        optimality,
    }
}

/// Hessian columns by index.
type Columns = Vec<(usize, DVector<f64>)>;

/// A problem copy per thread for the Hessian's difference passes.
struct Worker {
    problem: SlewProblem,
    buf: rqp::Evaluation,
}

/// ∇²L at x, symmetrized: column j is −(A(x + h e_j)ᵀ y − A(x)ᵀ y)/h.
#[allow(clippy::too_many_arguments)]
fn hessian(
    workers: &mut [Worker],
    x: &[f64],
    a: &DMatrix<f64>,
    y: &DVector<f64>,
    rms_mode: bool,
    with_path: bool,
    row_scale: &[f64],
    h: f64,
) -> Result<DMatrix<f64>, SimError> {
    let p = x.len();
    let base = a.transpose() * y;
    let n = workers.len();
    let parts: Vec<Result<Columns, SimError>> = workers
        .par_iter_mut()
        .enumerate()
        .map(|(t, w)| {
            let mut out = Vec::new();
            for j in (t..p).step_by(n) {
                let step = if j == 0 { h * x[0] } else { h };
                let mut xj = x.to_vec();
                xj[j] += step;
                let e = evaluate_full(&mut w.problem, &xj, row_scale, &mut w.buf, true)?;
                let (aj, _) = active_rows(&e, rms_mode, with_path);
                out.push((j, (&base - aj.transpose() * y) / step));
            }
            Ok(out)
        })
        .collect();
    let mut hm = DMatrix::zeros(p, p);
    for part in parts {
        for (j, col) in part? {
            hm.set_column(j, &col);
        }
    }
    Ok((&hm + hm.transpose()) * 0.5)
}

/// The equality QP of one iteration, min t_f step + ½ sᵀ H s s.t. A s = −b, in null-space
/// form (see the module documentation), factored once for all the damped steps tried from
/// the same point: the SVD of A and the eigendecomposition of the reduced Hessian ZᵀHZ.
struct NullSpaceQp {
    hess: DMatrix<f64>,
    /// The range of Aᵀ: left vectors, singular values and right vectors of A kept.
    u: DMatrix<f64>,
    sv: Vec<f64>,
    vt: DMatrix<f64>,
    /// Orthonormal basis of the null space of A, and ZᵀHZ = Q Λ Qᵀ.
    z: DMatrix<f64>,
    q: DMatrix<f64>,
    lambda: DVector<f64>,
    /// The smallest eigenvalue of the reduced Hessian (∞ without a null space).
    min_eig: f64,
}

impl NullSpaceQp {
    fn new(a: &DMatrix<f64>, hess: DMatrix<f64>) -> NullSpaceQp {
        let p = a.ncols();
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
        // Orthonormal basis Z of the null space: the projector's unit eigenvectors.
        let proj = DMatrix::identity(p, p) - vt.transpose() * &vt;
        let pe = SymmetricEigen::new(proj);
        let cols: Vec<usize> = (0..p).filter(|&i| pe.eigenvalues[i] > 0.5).collect();
        let z = DMatrix::from_fn(p, cols.len(), |i, k| pe.eigenvectors[(i, cols[k])]);
        let hz = z.transpose() * &hess * &z;
        let he = SymmetricEigen::new((&hz + hz.transpose()) * 0.5);
        let min_eig = if cols.is_empty() {
            f64::INFINITY
        } else {
            he.eigenvalues.min()
        };
        NullSpaceQp {
            hess,
            u,
            sv,
            vt,
            z,
            q: he.eigenvectors,
            lambda: he.eigenvalues,
            min_eig,
        }
    }

    /// The step for row values b, uncapped. With `damping` ν, the reduced Hessian's
    /// eigenvalues are max(|λ|, 1e-8 λ_max) + ν λ_max (Levenberg–Marquardt in the null
    /// space).
    fn step(&self, b: &DVector<f64>, damping: f64) -> DVector<f64> {
        let mut s = DVector::zeros(self.vt.ncols());
        for k in 0..self.sv.len() {
            s -= self.vt.row(k).transpose() * (self.u.column(k).dot(b) / self.sv[k]);
        }
        if self.z.ncols() == 0 {
            return s;
        }
        let mut grad = &self.hess * &s;
        grad[0] += 1.0;
        let lmax = self.lambda.amax().max(1e-300);
        let mut w = self.q.transpose() * (self.z.transpose() * grad);
        for i in 0..w.len() {
            w[i] /= self.lambda[i].abs().max(1e-8 * lmax) + damping * lmax;
        }
        s - &self.z * (&self.q * w)
    }
}

/// Row scales: the largest gradient entry of each terminal row at x (1 for a zero row).
fn row_scales(
    problem: &mut SlewProblem,
    x: &[f64],
    buf: &mut rqp::Evaluation,
) -> Result<Vec<f64>, SimError> {
    problem.sim.run(x, true)?;
    problem.fill_pass(x, buf);
    let p = x.len();
    Ok((0..buf.c.len())
        .map(|i| {
            let g = (0..p).map(|j| buf.jac_c[(i, j)].abs()).fold(0.0, f64::max);
            if g > 0.0 {
                g
            } else {
                1.0
            }
        })
        .collect())
}

/// x0 restored to feasibility at its t_f by the SQP's restoration, if that succeeds.
pub fn restored(
    problem: &mut SlewProblem,
    x0: &[f64],
    tol: f64,
) -> Result<Option<Vec<f64>>, SimError> {
    let mut buf = rqp::Evaluation::new(rqp::Problem::dims(problem));
    let row_scale = row_scales(problem, x0, &mut buf)?;
    let mut x = x0.to_vec();
    let e = restore_full(problem, &mut x, &row_scale, &mut buf, tol, 20, None)?;
    Ok((e.raw_violation <= tol && e.g >= -tol).then_some(x))
}

/// SQP on Eq. (3) from x0 (feasible, or nearly: it is restored first). `report` sees
/// every accepted iteration.
pub fn sqp(
    problem: &mut SlewProblem,
    x0: &[f64],
    settings: &SqpSettings,
    tol: f64,
    report: &mut dyn FnMut(&SqpIteration),
) -> Result<SqpOutcome, SimError> {
    let dims = rqp::Problem::dims(problem);
    let mut buf = rqp::Evaluation::new(dims);
    let p = dims.n;
    let mut x = x0.to_vec();
    let row_scale = row_scales(problem, &x, &mut buf)?;
    let threads = rayon::current_num_threads().clamp(1, p);
    let passes_before = problem.sim.counts().simulations;
    let mut workers: Vec<Worker> = (0..threads)
        .map(|_| Worker {
            problem: problem.clone(),
            buf: rqp::Evaluation::new(dims),
        })
        .collect();
    let (t_lo, t_hi) = problem.t_bounds;
    let rms_mode = matches!(problem.path, PathTolerance::Rms(_));
    let mut e = restore_full(problem, &mut x, &row_scale, &mut buf, tol, 10, None)?;
    if !e.with_jacobian {
        e = evaluate_full(problem, &x, &row_scale, &mut buf, true)?;
    }
    let mut damping = 1e-4;
    let mut iterations = 0;
    let mut hessian_seconds = 0.0;
    let mut status = SqpStatus::IterationLimit;
    let mut optimality = f64::INFINITY;
    let mut predicted_gain = f64::INFINITY;
    // t_f at the start of every iteration.
    let mut history = Vec::new();
    // The quadratic model at the current point (kept while damped steps are tried).
    let mut model: Option<Model> = None;
    loop {
        let m = match model.take() {
            Some(m) => m,
            None => {
                if iterations >= settings.max_iterations {
                    break;
                }
                history.push(x[0]);
                let k = settings.stall_iterations;
                if k > 0
                    && history.len() > k
                    && history[history.len() - 1 - k] - x[0] < settings.gain_tolerance * x[0]
                {
                    status = SqpStatus::Stalled;
                    break;
                }
                iterations += 1;
                let Rows {
                    a,
                    y,
                    ap,
                    bp,
                    mu,
                    with_path,
                    optimality: opt,
                } = model_rows(&e, &x, rms_mode);
                optimality = opt;
                let feasible = e.raw_violation <= tol && e.g >= -tol;
                if feasible && optimality <= settings.optimality_tolerance {
                    status = SqpStatus::Converged;
                    break;
                }
                let t0 = Instant::now();
                let hess = hessian(
                    &mut workers,
                    &x,
                    &a,
                    &y,
                    rms_mode,
                    with_path,
                    &row_scale,
                    settings.hessian_step,
                );
                hessian_seconds += t0.elapsed().as_secs_f64();
                let Ok(hess) = hess else {
                    // A simulation failed next to x: stop here, x is the best point.
                    status = SqpStatus::EvaluationFailed;
                    break;
                };
                // Converged when the undamped Newton step, on a positive definite reduced
                // Hessian, would gain less than the tolerance.
                let qp = NullSpaceQp::new(&ap, hess);
                predicted_gain = -qp.step(&bp, 0.0)[0];
                if feasible && qp.min_eig > 0.0 && predicted_gain <= settings.gain_tolerance * x[0]
                {
                    status = SqpStatus::Converged;
                    break;
                }
                Model {
                    b: bp,
                    qp,
                    mu,
                    with_path,
                }
            }
        };
        // The path row's slack is used up by the step in proportion 1/(1 + ν): heavily
        // damped steps stay near the current point instead of heading for the boundary.
        // Terminal rows met to the restoration's target are left to it (their tiny
        // residuals would otherwise steer t_f through the minimum-norm step).
        let mut b = m.b.clone();
        let off = usize::from(m.with_path);
        if m.with_path && b[0] > 0.0 {
            b[0] /= 1.0 + damping;
        }
        if e.raw_violation <= 0.1 * tol {
            b.rows_mut(off, b.len() - off).fill(0.0);
        }
        let mut step = m.qp.step(&b, damping);
        // Heavy damping shrinks the null-space part only: beyond ν = 16 the whole step
        // (its range part, onto the linearized rows, too) shrinks with it.
        let mut scale: f64 = (16.0 / damping).min(1.0);
        for j in 0..p {
            let cap = if j == 0 {
                settings.max_time_step * x[0]
            } else {
                settings.max_knot_step
            };
            if step[j].abs() > cap {
                scale = scale.min(cap / step[j].abs());
            }
        }
        step *= scale;
        let mut xt = x.clone();
        xt[0] = (x[0] + step[0]).clamp(t_lo, t_hi);
        for j in 1..p {
            xt[j] = (x[j] + step[j]).clamp(-ALPHA_BOUND, ALPHA_BOUND);
        }
        let trial = restore_full(
            problem,
            &mut xt,
            &row_scale,
            &mut buf,
            tol,
            12,
            Some((&e.jr, &e.jc)),
        );
        let accepted = match trial {
            Ok(et) if et.raw_violation <= tol && et.g >= -tol && xt[0] <= x[0] => {
                if et.with_jacobian {
                    Some(et)
                } else {
                    evaluate_full(problem, &xt, &row_scale, &mut buf, true).ok()
                }
            }
            _ => None,
        };
        let Some(et) = accepted else {
            damping = (4.0 * damping).max(1e-8);
            if step.amax() < 1e-12 {
                status = SqpStatus::StepFailed;
                break;
            }
            model = Some(m);
            continue;
        };
        report(&SqpIteration {
            iteration: iterations,
            t_f: xt[0],
            path_row: et.g,
            row_violation: et.raw_violation,
            multiplier: m.mu,
            optimality,
            predicted_gain,
            step: step.amax(),
            damping,
        });
        if step.amax() < 0.5 * settings.max_knot_step {
            damping /= 3.0;
        }
        x = xt;
        e = et;
    }
    let hessian_passes = workers
        .iter()
        .map(|w| w.problem.sim.counts().simulations - passes_before)
        .sum();
    Ok(SqpOutcome {
        feasible: e.raw_violation <= tol && e.g >= -tol,
        x,
        status,
        iterations,
        optimality,
        predicted_gain,
        hessian_passes,
        hessian_seconds,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The KKT solution of min e₀ᵀs + ½ sᵀHs s.t. A s = −b, by one dense solve.
    fn kkt(a: &DMatrix<f64>, b: &DVector<f64>, h: &DMatrix<f64>) -> DVector<f64> {
        let (m, p) = a.shape();
        let mut k = DMatrix::zeros(p + m, p + m);
        k.view_mut((0, 0), (p, p)).copy_from(h);
        k.view_mut((p, 0), (m, p)).copy_from(a);
        k.view_mut((0, p), (p, m)).copy_from(&a.transpose());
        let mut rhs = DVector::zeros(p + m);
        rhs[0] = -1.0;
        rhs.rows_mut(p, m).copy_from(&(-b));
        k.lu().solve(&rhs).unwrap().rows(0, p).into_owned()
    }

    fn problem() -> (DMatrix<f64>, DVector<f64>, DMatrix<f64>) {
        // 5 variables, 2 rows; H positive definite on the null space of A.
        let a =
            DMatrix::from_row_slice(2, 5, &[1.0, 0.5, -0.3, 0.2, 0.0, 0.0, 1.0, 0.4, -0.7, 0.9]);
        let b = DVector::from_row_slice(&[0.02, -0.01]);
        let l = DMatrix::from_fn(5, 5, |i, j| ((i * 5 + j) as f64 * 0.37).sin());
        let h = &l * l.transpose() + DMatrix::identity(5, 5) * 0.5;
        (a, b, h)
    }

    #[test]
    fn undamped_newton_step_is_the_equality_qp_solution() {
        let (a, b, h) = problem();
        let qp = NullSpaceQp::new(&a, h.clone());
        let s = qp.step(&b, 0.0);
        let exact = kkt(&a, &b, &h);
        assert!((&s - &exact).amax() < 1e-12, "{s} vs {exact}");
        assert!(qp.min_eig > 0.0);
        // The linearized rows hold.
        assert!((&a * &s + &b).amax() < 1e-14);
    }

    #[test]
    fn negative_curvature_is_flipped_and_damping_shortens_the_step() {
        let (a, b, h) = problem();
        let qp = NullSpaceQp::new(&a, h.clone());
        let flipped = NullSpaceQp::new(&a, -&h);
        let s0 = qp.step(&b, 0.0);
        assert!(flipped.min_eig < 0.0);
        // |λ| of −H's reduced Hessian is H's: the same null-space step.
        let s_flip = flipped.step(&DVector::zeros(2), 0.0);
        let s_ref = qp.step(&DVector::zeros(2), 0.0);
        assert!((&s_flip - &s_ref).amax() < 1e-12);
        let s1 = qp.step(&b, 10.0);
        assert!(s1.norm() < s0.norm());
        // Damped or not, the step decreases t_f along the null space.
        assert!(s_ref[0] < 0.0);
    }

    #[test]
    fn tracking_step_is_the_constrained_least_squares_solution() {
        // Columns: t_f (ignored), then 4 knots. min ‖r + J s‖² s.t. C s = −c.
        let jr = DMatrix::from_fn(7, 5, |i, j| ((i + 2 * j) as f64 * 0.61).cos());
        let r = DVector::from_fn(7, |i, _| (i as f64 * 0.3).sin() * 0.1);
        let jc = DMatrix::from_fn(2, 5, |i, j| ((3 * i + j) as f64 * 0.47).sin());
        let c = DVector::from_row_slice(&[0.01, -0.02]);
        let s = tracking_step(&jr, &r, &jc, &c);
        let jk = jr.columns(1, 4).into_owned();
        let ck = jc.columns(1, 4).into_owned();
        // Exact: KKT of the least squares problem, with the step's ridge of 1e-6 of the
        // largest diagonal entry of JᵀJ (which keeps a rank-deficient J solvable).
        let jtj = jk.transpose() * &jk;
        let ridge = 1e-6 * (0..4).map(|j| jtj[(j, j)]).fold(0.0, f64::max);
        let mut k = DMatrix::zeros(6, 6);
        k.view_mut((0, 0), (4, 4))
            .copy_from(&(jtj + DMatrix::identity(4, 4) * ridge));
        k.view_mut((4, 0), (2, 4)).copy_from(&ck);
        k.view_mut((0, 4), (4, 2)).copy_from(&ck.transpose());
        let mut rhs = DVector::zeros(6);
        rhs.rows_mut(0, 4).copy_from(&(-(jk.transpose() * &r)));
        rhs.rows_mut(4, 2).copy_from(&(-&c));
        let exact = k.lu().solve(&rhs).unwrap().rows(0, 4).into_owned();
        assert!((&s - &exact).amax() < 1e-12, "{s} vs {exact}");
        assert!((&ck * &s + &c).amax() < 1e-12);
    }

    #[test]
    fn minimum_norm_step_solves_dependent_rows_in_least_squares() {
        // Two equal rows with consistent values, and a third independent one.
        let a = DMatrix::from_row_slice(
            3,
            4,
            &[1.0, 2.0, 0.0, 1.0, 1.0, 2.0, 0.0, 1.0, 0.0, 1.0, 1.0, 0.0],
        );
        let b = DVector::from_row_slice(&[0.3, 0.3, -0.2]);
        let s = min_norm_step(&a, &b);
        assert!((&a * &s + &b).amax() < 1e-12);
        // Minimum norm: s lies in the row space (orthogonal to the null space).
        let null = DVector::from_row_slice(&[2.0, -1.0, 1.0, 0.0]);
        assert!((&a * &null).amax() < 1e-15);
        assert!(s.dot(&null).abs() < 1e-12);
    }
}
