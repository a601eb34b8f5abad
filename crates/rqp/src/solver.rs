//! The SQP iteration: QP subproblem, L1-merit line search with second-order correction,
//! damped BFGS update, elastic mode, KKT test, best-point bookkeeping.
//!
//! Merit function (scaled problem): `phi(x) = f(x) + theta_nu(x)` with the weighted
//! violation `theta_nu(x) = sum_i nu_i |c_i(x)| + sum_i nu_i max(0, -g_i(x))` (Powell's
//! per-constraint weights, following the multipliers). Along a QP step `d` its
//! directional derivative is bounded by `Dphi = grad f^T d - (theta_nu(x) - theta_nu_lin(d))`,
//! with `theta_nu_lin` the weighted violation of the linearized constraints after the step
//! (0 unless the QP was elastic). A step length `alpha` is accepted when
//! `phi(x + alpha d) <= phi(x) + armijo * alpha * Dphi`.

use crate::bfgs::Bfgs;
use crate::eval::{Evaluator, Scaling};
use crate::newton::Newton;
use crate::problem::Evaluation;
use crate::qp::QpError;
use crate::settings::Method;
use crate::subproblem::Subproblem;
use crate::{
    Action, IterationInfo, KktResidual, Observer, Problem, Settings, Silent, Solution, SolveError,
    Status,
};
use nalgebra::DVector;

mod linesearch;

/// Solve `problem` from `x0` (projected onto the bounds) with no observer.
///
/// Returns `Err` only for bad input (inconsistent bounds, wrong lengths, invalid
/// settings) or a failed evaluation at the starting point; every numerical outcome is
/// a [`Status`] in the [`Solution`].
pub fn solve<P: Problem + ?Sized>(
    problem: &mut P,
    x0: &[f64],
    settings: &Settings,
) -> Result<Solution, SolveError> {
    solve_with_observer(problem, x0, settings, &mut Silent)
}

/// Solve `problem` from `x0` (projected onto the bounds), calling `observer` after the
/// starting point is evaluated and after every iteration.
pub fn solve_with_observer<P: Problem + ?Sized>(
    problem: &mut P,
    x0: &[f64],
    settings: &Settings,
    observer: &mut dyn Observer,
) -> Result<Solution, SolveError> {
    let Start {
        mut ev,
        lower,
        upper,
        x,
        raw,
    } = prepare(problem, x0, settings)?;
    if settings.method == Method::Newton {
        if let Some(h) = &settings.newton.initial_hessian {
            if h.shape() != (x.len(), x.len()) {
                return Err(SolveError::Dimension {
                    what: "newton.initial_hessian rows and columns",
                    expected: x.len(),
                    got: if h.nrows() == x.len() {
                        h.ncols()
                    } else {
                        h.nrows()
                    },
                });
            }
        }
        let newton = Newton::new(&*ev.problem, settings, lower, upper, &raw);
        return Ok(newton.iterate(&mut ev, x, observer));
    }
    let mut max_step = vec![f64::INFINITY; x.len()];
    ev.problem.step_limits(&mut max_step);
    let scaling = if settings.auto_scale {
        Scaling::from_gradients(&raw, settings.max_scaled_gradient)
    } else {
        Scaling::identity(ev.dims)
    };
    let mut run = Run::new(settings, scaling, lower, upper, max_step, x, raw);
    Ok(run.iterate(&mut ev, observer))
}

/// A checked start: the evaluator, the bounds, x0 projected onto them and its evaluation
/// (values and derivatives).
pub(crate) struct Start<'p, P: Problem + ?Sized> {
    pub ev: Evaluator<'p, P>,
    pub lower: Vec<f64>,
    pub upper: Vec<f64>,
    pub x: Vec<f64>,
    pub raw: Evaluation,
}

/// Check the settings, x0, the bounds and the step limits; evaluate at x0.
pub(crate) fn prepare<'p, P: Problem + ?Sized>(
    problem: &'p mut P,
    x0: &[f64],
    settings: &Settings,
) -> Result<Start<'p, P>, SolveError> {
    settings.validate()?;
    let dims = problem.dims();
    let n = dims.n;
    if x0.len() != n {
        return Err(SolveError::Dimension {
            what: "x0",
            expected: n,
            got: x0.len(),
        });
    }
    if let Some(index) = x0.iter().position(|v| !v.is_finite()) {
        return Err(SolveError::NonFiniteStart {
            index,
            value: x0[index],
        });
    }
    let (lower, upper) = bounds(problem, n)?;
    let mut max_step = vec![f64::INFINITY; n];
    problem.step_limits(&mut max_step);
    if let Some(index) = max_step.iter().position(|v| v.is_nan() || *v <= 0.0) {
        return Err(SolveError::InvalidStepLimit {
            index,
            value: max_step[index],
        });
    }
    let x: Vec<f64> = (0..n).map(|j| x0[j].clamp(lower[j], upper[j])).collect();
    let mut ev = Evaluator {
        problem,
        dims,
        counts: Default::default(),
        cancel: None,
    };
    let mut raw = match ev.problem.least_squares() {
        Some(ls) => Evaluation::with_residuals(dims, ls.residuals),
        None => Evaluation::new(dims),
    };
    ev.values(&x, &mut raw)
        .and_then(|()| ev.gradients(&x, &mut raw))
        .map_err(SolveError::StartEvaluation)?;
    Ok(Start {
        ev,
        lower,
        upper,
        x,
        raw,
    })
}

/// The problem's bounds, checked (no NaN, lower <= upper).
pub(crate) fn bounds<P: Problem + ?Sized>(
    problem: &P,
    n: usize,
) -> Result<(Vec<f64>, Vec<f64>), SolveError> {
    let mut lower = vec![f64::NEG_INFINITY; n];
    let mut upper = vec![f64::INFINITY; n];
    problem.bounds(&mut lower, &mut upper);
    if lower.len() != n || upper.len() != n {
        return Err(SolveError::Dimension {
            what: "bounds",
            expected: n,
            got: lower.len().min(upper.len()),
        });
    }
    for j in 0..n {
        let (l, u) = (lower[j], upper[j]);
        if l.is_nan() || u.is_nan() || l > u || l == f64::INFINITY || u == f64::NEG_INFINITY {
            return Err(SolveError::InconsistentBounds {
                index: j,
                lower: l,
                upper: u,
            });
        }
    }
    Ok((lower, upper))
}

/// A point with its (raw and scaled) evaluation.
#[derive(Clone)]
struct Point {
    x: Vec<f64>,
    raw: Evaluation,
    sc: Evaluation,
    theta: f64,
    viol: f64,
}

/// The best point so far and the multipliers of the QP solved there (scaled).
#[derive(Clone)]
struct Best {
    point: Point,
    lambda: Vec<f64>,
    mu: Vec<f64>,
    z: Vec<f64>,
}

struct Run<'s> {
    s: &'s Settings,
    scaling: Scaling,
    lower: Vec<f64>,
    upper: Vec<f64>,
    max_step: Vec<f64>,
    cur: Point,
    trial: Point,
    best: Best,
    bfgs: Bfgs,
    sub: Subproblem,
    /// Penalty weights of the equalities and inequalities.
    nu_c: Vec<f64>,
    nu_g: Vec<f64>,
    rho: f64,
    /// Whether the previous QP was elastic.
    was_elastic: bool,
    iterations: usize,
}

/// `||c||_1 + ||min(0, g)||_1` and `max(|c_i|, -g_i, 0)`.
fn violation(c: &[f64], g: &[f64]) -> (f64, f64) {
    let mut l1 = 0.0;
    let mut inf = 0.0f64;
    for v in c {
        l1 += v.abs();
        inf = inf.max(v.abs());
    }
    for v in g {
        if *v < 0.0 {
            l1 -= v;
            inf = inf.max(-v);
        }
    }
    (l1, inf)
}

fn amax(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |a, b| a.max(b.abs()))
}

impl<'s> Run<'s> {
    fn new(
        s: &'s Settings,
        scaling: Scaling,
        lower: Vec<f64>,
        upper: Vec<f64>,
        max_step: Vec<f64>,
        x: Vec<f64>,
        raw: Evaluation,
    ) -> Self {
        let dims = crate::Dims {
            n: x.len(),
            n_eq: raw.c.len(),
            n_ineq: raw.g.len(),
        };
        let mut sc = Evaluation::new(dims);
        scaling.values(&raw, &mut sc);
        scaling.gradients(&raw, &mut sc);
        let (theta, _) = violation(&sc.c, &sc.g);
        let (_, viol) = violation(&raw.c, &raw.g);
        let cur = Point {
            x,
            raw,
            sc,
            theta,
            viol,
        };
        let best = Best {
            point: cur.clone(),
            lambda: vec![0.0; dims.n_eq],
            mu: vec![0.0; dims.n_ineq],
            z: vec![0.0; dims.n],
        };
        Self {
            s,
            scaling,
            lower,
            upper,
            max_step,
            trial: cur.clone(),
            cur,
            best,
            bfgs: Bfgs::new(dims.n),
            sub: Subproblem::new(dims.n, s.qp_max_iterations),
            nu_c: vec![s.min_penalty; dims.n_eq],
            nu_g: vec![s.min_penalty; dims.n_ineq],
            rho: s.elastic_weight,
            was_elastic: false,
            iterations: 0,
        }
    }

    /// Whether `p` is better than the best point: feasible beats infeasible, then lower
    /// objective (feasible) or lower violation (infeasible).
    fn better(&self, p: &Point) -> bool {
        let tol = self.s.tol_feasibility;
        let b = &self.best.point;
        let (pf, bf) = (p.theta <= tol * 10.0, b.theta <= tol * 10.0);
        match (pf, bf) {
            (true, false) => true,
            (false, true) => false,
            (true, true) => p.sc.f < b.sc.f,
            (false, false) => p.theta < b.theta,
        }
    }

    fn iterate<P: Problem + ?Sized>(
        &mut self,
        ev: &mut Evaluator<'_, P>,
        observer: &mut dyn Observer,
    ) -> Solution {
        let info = IterationInfo {
            iteration: 0,
            x: &self.cur.x,
            f: self.cur.raw.f,
            violation: self.cur.viol,
            stationarity: f64::NAN,
            step_norm: 0.0,
            alpha: 0.0,
            penalty: self.max_penalty(),
            elastic: false,
            qp_iterations: 0,
            second_order_correction: false,
            damped: false,
            evaluations: ev.counts.values,
            damping: f64::NAN,
            predicted_decrease: f64::NAN,
        };
        if observer.iteration(&info) == Action::Stop {
            return self.finish(ev, Status::UserStop, None);
        }
        let mut stall = 0usize;
        let mut reset_done = false;
        loop {
            if self.iterations >= self.s.max_iterations {
                return self.finish(ev, Status::IterationLimit, None);
            }
            if ev.counts.values >= self.s.max_evaluations {
                return self.finish(ev, Status::EvaluationLimit, None);
            }
            // 1. QP subproblem at the current point.
            self.sub
                .set_box(&self.cur.x, &self.lower, &self.upper, &self.max_step);
            let (qp, elastic) = match self.subproblem(ev) {
                Ok(v) => v,
                Err(status) => return self.finish(ev, status, None),
            };
            let d = DVector::from_column_slice(&qp.x);
            if self.best.point.x == self.cur.x {
                self.best.lambda.clone_from(&qp.lambda);
                self.best.mu.clone_from(&qp.mu);
                self.best.z.clone_from(&qp.z);
            }
            // 2. KKT test at the current point with the QP multipliers.
            let kkt = self.kkt_scaled(&self.cur, &qp.lambda, &qp.mu, &qp.z);
            let gnorm = amax(&self.cur.sc.grad_f).max(1.0);
            let stationarity = kkt.stationarity / gnorm;
            if !elastic
                && stationarity <= self.s.tol_stationarity
                && kkt.feasibility <= self.s.tol_feasibility
                && kkt.complementarity <= self.s.tol_complementarity
            {
                let mults = (qp.lambda.clone(), qp.mu.clone(), qp.z.clone());
                return self.finish(ev, Status::Converged, Some(mults));
            }
            // 3. Linearized violation after the step and local infeasibility.
            let theta_lin = self.linearized_violation(&d);
            if elastic {
                ev.counts.elastic_iterations += 1;
                let pred = self.cur.theta - theta_lin;
                let dnorm = d.amax();
                let xnorm = amax(&self.cur.x).max(1.0);
                if self.rho >= self.s.max_elastic_weight
                    && (pred <= 1e-10 * self.cur.theta.max(1.0) || dnorm <= 1e-10 * xnorm)
                {
                    return self.finish(ev, Status::LocallyInfeasible, None);
                }
            }
            self.update_penalties(&qp.lambda, &qp.mu, elastic);
            // 4. Line search.
            let gd = self
                .cur
                .sc
                .grad_f
                .iter()
                .zip(d.iter())
                .map(|(a, b)| a * b)
                .sum::<f64>();
            let wlin = self.weighted_linearized_violation(&d);
            let w0 = self.weighted(&self.cur.sc.c, &self.cur.sc.g);
            let dphi = (gd - (w0 - wlin)).min(0.0);
            let phi0 = self.cur.sc.f + w0;
            let ls = self.line_search(ev, &d, dphi, phi0);
            let (alpha, soc) = match ls {
                Ok(v) => v,
                Err(last_failure) => {
                    if !reset_done {
                        // Fallback: restart the quasi-Newton matrix and retry.
                        self.bfgs.reset();
                        self.sub.warm.clear();
                        ev.counts.hessian_resets += 1;
                        reset_done = true;
                        continue;
                    }
                    let status = match last_failure {
                        Some(msg) => Status::EvaluationFailure(msg),
                        None if elastic => Status::LocallyInfeasible,
                        None => Status::Stalled,
                    };
                    return self.finish(ev, status, None);
                }
            };
            reset_done = false;
            // 5. BFGS update with y = grad L(x+, lambda) - grad L(x, lambda).
            let n = d.len();
            let s_vec = DVector::from_fn(n, |j, _| self.trial.x[j] - self.cur.x[j]);
            let mut y = DVector::from_fn(n, |j, _| self.trial.sc.grad_f[j] - self.cur.sc.grad_f[j]);
            let lam = DVector::from_column_slice(&qp.lambda);
            let mu = DVector::from_column_slice(&qp.mu);
            y.gemv_tr(-1.0, &self.trial.sc.jac_c, &lam, 1.0);
            y.gemv_tr(1.0, &self.cur.sc.jac_c, &lam, 1.0);
            y.gemv_tr(-1.0, &self.trial.sc.jac_g, &mu, 1.0);
            y.gemv_tr(1.0, &self.cur.sc.jac_g, &mu, 1.0);
            // Elastic-mode multipliers are bounded by the elastic weight, not estimates of
            // the true ones: an update with them would inflate B, so it is skipped.
            let damped =
                !elastic && self.bfgs.update(&s_vec, &y, self.s.bfgs_damping) == Some(true);
            // 6. Accept.
            let phi1 = self.trial.sc.f + self.weighted(&self.trial.sc.c, &self.trial.sc.g);
            let step_norm = s_vec.amax();
            std::mem::swap(&mut self.cur, &mut self.trial);
            self.iterations += 1;
            if self.better(&self.cur) {
                self.best.point = self.cur.clone();
            }
            let xnorm = amax(&self.cur.x).max(1.0);
            if step_norm <= 1e-14 * xnorm && (phi0 - phi1).abs() <= 1e-14 * phi0.abs().max(1.0) {
                stall += 1;
            } else {
                stall = 0;
            }
            let info = IterationInfo {
                iteration: self.iterations,
                x: &self.cur.x,
                f: self.cur.raw.f,
                violation: self.cur.viol,
                stationarity,
                step_norm,
                alpha,
                penalty: self.max_penalty(),
                elastic,
                qp_iterations: qp.iterations,
                second_order_correction: soc,
                damped,
                evaluations: ev.counts.values,
                damping: f64::NAN,
                predicted_decrease: f64::NAN,
            };
            if observer.iteration(&info) == Action::Stop {
                return self.finish(ev, Status::UserStop, None);
            }
            if stall >= self.s.stall_iterations {
                let status = if elastic {
                    Status::LocallyInfeasible
                } else {
                    Status::Stalled
                };
                return self.finish(ev, status, None);
            }
        }
    }

    /// Solve the QP (normal, else elastic with growing weight). Returns the solution and
    /// whether it is elastic.
    fn subproblem<P: Problem + ?Sized>(
        &mut self,
        ev: &mut Evaluator<'_, P>,
    ) -> Result<(crate::qp::QpSolution, bool), Status> {
        let mut resets = 0;
        loop {
            ev.counts.qp_solves += 1;
            let r = self
                .sub
                .solve(&self.bfgs.b, &self.cur.sc, &self.cur.sc.c, &self.cur.sc.g);
            match r {
                Ok(sol) => {
                    ev.counts.qp_iterations += sol.iterations;
                    if amax(&sol.lambda).max(amax(&sol.mu)) > self.s.elastic_multiplier_limit {
                        break;
                    }
                    if self.was_elastic {
                        // Out of elastic mode: the weights restart from the multipliers
                        // (the elastic weight says nothing about the true ones).
                        self.was_elastic = false;
                        self.nu_c.fill(0.0);
                        self.nu_g.fill(0.0);
                    }
                    self.rho = self.s.elastic_weight;
                    return Ok((sol, false));
                }
                Err(QpError::Infeasible(_)) => break,
                Err(_) if resets == 0 => {
                    self.bfgs.reset();
                    self.sub.warm.clear();
                    ev.counts.hessian_resets += 1;
                    resets += 1;
                }
                Err(_) => return Err(Status::Stalled),
            }
        }
        self.was_elastic = true;
        // Elastic mode with the steering rule (Byrd, Nocedal, Waltz 2008): raise the
        // weight until the step achieves a tenth of the largest reduction of the
        // linearized violation that any weight can achieve (the one at the largest weight).
        let sol = self.elastic_qp(ev, self.rho)?;
        let pred = self.cur.theta - self.linearized_violation(&DVector::from_column_slice(&sol.x));
        if pred >= 0.1 * self.cur.theta || self.rho >= self.s.max_elastic_weight {
            return Ok((sol, true));
        }
        let best = self.elastic_qp(ev, self.s.max_elastic_weight)?;
        let pred_best =
            self.cur.theta - self.linearized_violation(&DVector::from_column_slice(&best.x));
        if pred_best <= 1e-10 * self.cur.theta.max(1.0) {
            // No weight reduces the linearized violation: stationary for the violation.
            self.rho = self.s.max_elastic_weight;
            return Ok((best, true));
        }
        let mut sol = sol;
        let mut pred = pred;
        while pred < 0.1 * pred_best && self.rho < self.s.max_elastic_weight {
            self.rho = (self.rho * 10.0).min(self.s.max_elastic_weight);
            sol = self.elastic_qp(ev, self.rho)?;
            pred = self.cur.theta - self.linearized_violation(&DVector::from_column_slice(&sol.x));
        }
        Ok((sol, true))
    }

    fn elastic_qp<P: Problem + ?Sized>(
        &mut self,
        ev: &mut Evaluator<'_, P>,
        rho: f64,
    ) -> Result<crate::qp::QpSolution, Status> {
        ev.counts.qp_solves += 1;
        let sol = self
            .sub
            .solve_elastic(&self.bfgs.b, &self.cur.sc, rho)
            .map_err(|_| Status::Stalled)?;
        ev.counts.qp_iterations += sol.iterations;
        Ok(sol)
    }

    /// KKT residuals of the scaled problem at `p` with scaled multipliers.
    fn kkt_scaled(&self, p: &Point, lambda: &[f64], mu: &[f64], z: &[f64]) -> KktResidual {
        kkt(&p.x, &p.sc, lambda, mu, z, &self.lower, &self.upper)
    }

    /// Assemble the solution at the best point (or the current one when converged).
    fn finish<P: Problem + ?Sized>(
        &mut self,
        ev: &mut Evaluator<'_, P>,
        status: Status,
        mults: Option<(Vec<f64>, Vec<f64>, Vec<f64>)>,
    ) -> Solution {
        let (p, (lam_s, mu_s, z_s)) = match mults {
            Some(m) => (self.cur.clone(), m),
            None => {
                let b = self.best.clone();
                (b.point, (b.lambda, b.mu, b.z))
            }
        };
        // Infeasible means infeasible in the problem's own units: a point that meets the
        // constraints as written (where the scaled tolerance was not met) is not.
        let status = match status {
            Status::LocallyInfeasible if p.viol <= self.s.tol_feasibility => {
                if amax(&lam_s).max(amax(&mu_s)) > self.s.elastic_multiplier_limit
                    || self.rho >= self.s.max_elastic_weight
                {
                    Status::UnboundedMultipliers
                } else {
                    Status::Stalled
                }
            }
            s => s,
        };
        let sc = &self.scaling;
        let lambda: Vec<f64> = lam_s.iter().zip(&sc.c).map(|(l, s)| l * s / sc.f).collect();
        let mu: Vec<f64> = mu_s.iter().zip(&sc.g).map(|(l, s)| l * s / sc.f).collect();
        let z: Vec<f64> = z_s.iter().map(|v| v / sc.f).collect();
        let k = kkt(&p.x, &p.raw, &lambda, &mu, &z, &self.lower, &self.upper);
        Solution {
            status,
            x: p.x,
            f: p.raw.f,
            c: p.raw.c,
            g: p.raw.g,
            lambda,
            mu,
            z,
            iterations: self.iterations,
            counts: ev.counts,
            constraint_violation: p.viol,
            kkt: k,
            hessian: None,
        }
    }
}

/// KKT residuals of `e` at `x` with the given multipliers.
pub(crate) fn kkt(
    x: &[f64],
    e: &Evaluation,
    lambda: &[f64],
    mu: &[f64],
    z: &[f64],
    lower: &[f64],
    upper: &[f64],
) -> KktResidual {
    let mut r = DVector::from_column_slice(&e.grad_f);
    r.gemv_tr(-1.0, &e.jac_c, &DVector::from_column_slice(lambda), 1.0);
    r.gemv_tr(-1.0, &e.jac_g, &DVector::from_column_slice(mu), 1.0);
    for j in 0..r.len() {
        r[j] -= z[j];
    }
    let (_, feasibility) = violation(&e.c, &e.g);
    let mut comp = 0.0f64;
    for i in 0..mu.len() {
        comp = comp.max((mu[i] * e.g[i]).abs());
    }
    for j in 0..z.len() {
        let dist = if z[j] > 0.0 {
            x[j] - lower[j]
        } else if z[j] < 0.0 {
            upper[j] - x[j]
        } else {
            0.0
        };
        comp = comp.max((z[j] * dist).abs());
    }
    KktResidual {
        stationarity: r.amax(),
        feasibility,
        complementarity: comp,
    }
}
