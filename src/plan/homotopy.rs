//! The robust start of the minimum-time problem: a feasible point of Eq. (3) from the
//! rigid-arm guess.
//!
//! 1. [`min_path`]: at a fixed t_f, the best tracking the arm can do, the equality-
//!    constrained least squares problem
//!
//!    ```text
//!        min over α knots of ∫ d² dt   s.t.  r_tip(t_f) = B, rest rows = 0,
//!    ```
//!
//!    solved by Gauss–Newton with Levenberg–Marquardt damping on the residuals
//!    √(w_k dt) d_k (the trapezoid weights of the path integral), the terminal rows kept by
//!    the solver's restoration of the equalities ([`rqp::Restoration`]: minimum-norm
//!    steps in the knots). The residual Jacobian is the per-step ∂d_k/∂p of the forward
//!    sensitivities.
//! 2. [`search`]: from the rigid-arm guess, t_f is raised in steps until the path tolerance
//!    can be met (h(t_f) = min ∫ d² dt / ε − 1 ≤ 0): a feasible point of Eq. (3). (With
//!    `first_feasible == false` it also brackets the smallest such t_f by regula falsi.)
//!
//! The Newton method of [`rqp`] descends from that point to a KKT point of Eq. (3).

use super::controls::ALPHA_BOUND;
use super::problem::{PathTolerance, SlewProblem};
use super::sim::SimError;
use nalgebra::{DMatrix, DVector};
use std::sync::atomic::{AtomicBool, Ordering};

/// Settings of the continuation (part of [`super::OptimizeSettings`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SearchSettings {
    /// Relative change of t_f per bracketing step. Default 0.03.
    pub bracket_step: f64,
    /// The search stops when the bracket on t_f is narrower than this, s. Default 1e-5.
    pub t_tolerance: f64,
    /// Gauss–Newton iterations allowed per fixed-t_f solve. Default 100.
    pub max_inner_iterations: usize,
    /// Fixed-t_f solves allowed in all. Default 40.
    pub max_solves: usize,
    /// Terminal rows count as met below this (unscaled, as
    /// [`super::OptimizeSettings::feasibility_tolerance`]). Default 1e-8.
    pub row_tolerance: f64,
    /// Largest change of a knot per Gauss–Newton step, rad. Default 0.3.
    pub max_knot_step: f64,
}

impl Default for SearchSettings {
    fn default() -> Self {
        SearchSettings {
            bracket_step: 0.03,
            t_tolerance: 1e-5,
            max_inner_iterations: 100,
            max_solves: 40,
            row_tolerance: 1e-8,
            max_knot_step: 0.3,
        }
    }
}

/// One fixed-t_f solve.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct InnerSolve {
    pub t_f: f64,
    /// h(t_f) = ∫ d² dt / ε − 1 at the minimizer (≤ 0: the path tolerance can be met).
    pub h: f64,
    /// RMS path deviation at the minimizer, m.
    pub path_rms_m: f64,
    /// Largest terminal row (unscaled).
    pub row_violation: f64,
    pub iterations: usize,
    /// The terminal rows are met.
    pub feasible: bool,
}

/// What the continuation found.
#[derive(Debug, Clone)]
pub struct SearchOutcome {
    /// Decision vector at the smallest feasible t_f found (None if none was feasible).
    pub x: Option<Vec<f64>>,
    /// The bracket [t_lo, t_hi] (t_lo: largest t_f found infeasible; NaN if none).
    pub t_lo: f64,
    pub t_hi: f64,
    pub solves: Vec<InnerSolve>,
    pub iterations: usize,
    /// The bracket closed to the tolerance.
    pub converged: bool,
    /// The report callback asked to stop.
    pub stopped: bool,
    /// The last fixed-t_f solve's point.
    pub last: Vec<f64>,
}

/// A point of the fixed-t_f least squares, from the problem's evaluation.
struct Eval {
    /// The problem's evaluation (values and residuals; derivatives when `with_jacobian`).
    raw: rqp::Evaluation,
    with_jacobian: bool,
    /// Path residuals and their Jacobian (free knots only; zero without derivatives).
    r: DVector<f64>,
    jr: DMatrix<f64>,
    /// Terminal rows (scaled) and their Jacobian (free knots only).
    c: DVector<f64>,
    jc: DMatrix<f64>,
    phi_f: f64,
    /// Mean square path distance ∫ d² dt / t_f, m².
    ms: f64,
    /// Largest unscaled terminal row.
    raw_violation: f64,
}

impl Eval {
    /// The least squares' view of `raw` at x: the problem's path residuals
    /// R_k = √(w_k t_f / (N ε_ref)) d_k (see [`SlewProblem`]), ‖R‖² = ∫ d² dt / ε_ref; at a
    /// fixed t_f they are the residuals √(w_k Δt) d_k up to a constant factor.
    fn new(
        problem: &SlewProblem,
        x: &[f64],
        raw: rqp::Evaluation,
        with_jacobian: bool,
        row_scale: &[f64],
    ) -> Eval {
        let m = x.len() - 1;
        let nc = raw.c.len();
        let r = DVector::from_column_slice(&raw.residuals);
        let jr = DMatrix::from_fn(r.len(), m, |k, j| raw.jac_residuals[(k, j + 1)]);
        let c = DVector::from_fn(nc, |i, _| raw.c[i] / row_scale[i]);
        let jc = DMatrix::from_fn(nc, m, |i, j| raw.jac_c[(i, j + 1)] / row_scale[i]);
        let eps_ref = match problem.path {
            PathTolerance::Rms(r) => r * r,
            PathTolerance::Integral(e) => e,
        };
        let r2 = r.norm_squared();
        let raw_violation = raw.c.iter().fold(0.0, |m: f64, v| m.max(v.abs()));
        Eval {
            raw,
            with_jacobian,
            r,
            jr,
            c,
            jc,
            phi_f: 0.5 * r2,
            ms: r2 * eps_ref / x[0],
            raw_violation,
        }
    }
}

/// The evaluation at x with derivatives (one simulation with sensitivities).
fn evaluate(
    problem: &mut SlewProblem,
    x: &[f64],
    row_scale: &[f64],
) -> Result<Eval, rqp::EvalError> {
    let dims = rqp::Problem::dims(problem);
    let mut raw = rqp::Evaluation::with_residuals(dims, problem.sim.steps + 1);
    raw.gradients_wanted = true;
    rqp::Problem::evaluate(problem, x, rqp::Request::Values, &mut raw)?;
    if !raw.gradients_filled {
        rqp::Problem::evaluate(problem, x, rqp::Request::Gradients, &mut raw)?;
    }
    Ok(Eval::new(problem, x, raw, true, row_scale))
}

/// Minimize the path integral at the fixed t_f = `x[0]` over the knots, from x (updated in
/// place).
///
/// With `chord`, the restorations after each step are chord iterations from the step's
/// starting Jacobian (value-only simulations, a quarter of the cost each); without it,
/// Newton iterations with fresh Jacobians. An error: the simulation failed at the start.
pub fn min_path(
    problem: &mut SlewProblem,
    x: &mut [f64],
    settings: &SearchSettings,
    chord: bool,
) -> Result<InnerSolve, String> {
    // The restoration of the terminal rows, its row scales the gradient norms in the knots
    // at the start (fixed during the solve).
    let start = evaluate(problem, x, &vec![1.0; problem.n_eq()]).map_err(|e| e.to_string())?;
    let solver = rqp::Settings {
        tol_feasibility: settings.row_tolerance,
        ..rqp::Settings::default()
    };
    let rest = rqp::Restoration::new(problem, &start.raw, &solver).map_err(|e| e.to_string())?;
    let tol = settings.row_tolerance;
    let cap = settings.max_knot_step;
    let mut iterations = 0;
    let (mut e, steps) = restore(problem, &rest, x, cap, 12, None, None)?;
    iterations += steps;
    e = with_jacobian(problem, x, rest.row_scale(), e)?;
    let mut lambda = 1e-2;
    // A copy of the problem restores the step a rejection would try next (at 4 λ) at the
    // same time, on a second thread; the iterates are those of trying them in turn.
    let mut spare = (rayon::current_num_threads() > 1).then(|| problem.spare());
    let cancel = AtomicBool::new(false);
    let mut inner = 0;
    while inner < settings.max_inner_iterations {
        inner += 1;
        iterations += 1;
        let Some((step, xt)) = damped_step(&e, x, lambda, cap) else {
            break;
        };
        let frozen = chord.then_some(&e.raw);
        let accepted = |trial: &Result<Eval, String>| match trial {
            Ok(et) => et.phi_f < e.phi_f && et.raw_violation <= tol.max(e.raw_violation),
            Err(_) => false,
        };
        // The trial from (step, xt): its restoration, restored point, steps and step.
        let attempt =
            |p: &mut SlewProblem, (step, mut xt): (DVector<f64>, Vec<f64>), c| match restore(
                p, &rest, &mut xt, cap, 4, frozen, c,
            ) {
                Ok((et, its)) => (Ok(et), xt, its, step),
                Err(err) => (Err(err), xt, 0, step),
            };
        let next = spare
            .is_some()
            .then(|| damped_step(&e, x, 4.0 * lambda, cap))
            .flatten();
        let (first, second) = match (spare.as_mut(), next) {
            (Some(sp), Some(trial2)) => {
                cancel.store(false, Ordering::Relaxed);
                let (a, b) = std::thread::scope(|scope| {
                    let spec = scope.spawn(|| attempt(sp, trial2, Some(&cancel)));
                    let a = attempt(problem, (step, xt), None);
                    if accepted(&a.0) {
                        cancel.store(true, Ordering::Relaxed);
                    }
                    (a, spec.join().expect("speculative restoration"))
                });
                (a, Some(b))
            }
            _ => (attempt(problem, (step, xt), None), None),
        };
        iterations += first.2;
        let taken = if accepted(&first.0) {
            Some(first)
        } else {
            lambda *= 4.0;
            match second {
                Some(second) if lambda <= 1e6 && inner < settings.max_inner_iterations => {
                    inner += 1;
                    iterations += 1 + second.2;
                    if accepted(&second.0) {
                        Some(second)
                    } else {
                        lambda *= 4.0;
                        None
                    }
                }
                _ => None,
            }
        };
        match taken {
            Some((Ok(et), xt, _, step)) => {
                let decrease = (e.phi_f - et.phi_f) / e.phi_f.max(1e-300);
                x.copy_from_slice(&xt);
                e = with_jacobian(problem, x, rest.row_scale(), et)?;
                lambda = (lambda / 3.0).max(1e-6);
                if decrease < 1e-9 || step.amax() < 1e-10 {
                    break;
                }
            }
            _ => {
                if lambda > 1e6 {
                    break;
                }
            }
        }
    }
    let viol = e.raw_violation;
    let eps_over_t = problem.path.epsilon(x[0]) / x[0];
    Ok(InnerSolve {
        t_f: x[0],
        h: e.ms / eps_over_t - 1.0,
        path_rms_m: e.ms.sqrt(),
        row_violation: viol,
        iterations,
        feasible: viol <= settings.row_tolerance,
    })
}

/// The Levenberg–Marquardt step of the fixed-t_f least squares at damping λ from the
/// point `e` at x (the steps in the knots, at most `cap` each), and the trial point.
fn damped_step(e: &Eval, x: &[f64], lambda: f64, cap: f64) -> Option<(DVector<f64>, Vec<f64>)> {
    let m = x.len() - 1;
    let nc = e.c.len();
    let jtj = e.jr.transpose() * &e.jr;
    let grad = e.jr.transpose() * &e.r;
    let dmax = (0..m).map(|j| jtj[(j, j)]).fold(0.0, f64::max).max(1e-300);
    let mut kkt = DMatrix::zeros(m + nc, m + nc);
    let mut rhs = DVector::zeros(m + nc);
    for i in 0..m {
        for j in 0..m {
            kkt[(i, j)] = jtj[(i, j)];
        }
        kkt[(i, i)] += lambda * (jtj[(i, i)] + 1e-3 * dmax);
        rhs[i] = -grad[i];
    }
    for i in 0..nc {
        for j in 0..m {
            kkt[(m + i, j)] = e.jc[(i, j)];
            kkt[(j, m + i)] = e.jc[(i, j)];
        }
        kkt[(m + i, m + i)] = -1e-14;
        rhs[m + i] = -e.c[i];
    }
    let sol = kkt.lu().solve(&rhs)?;
    let mut step = sol.rows(0, m).into_owned();
    let big = step.amax();
    if big > cap {
        step *= cap / big;
    }
    let mut xt = x.to_vec();
    for j in 0..m {
        xt[j + 1] = (x[j + 1] + step[j]).clamp(-ALPHA_BOUND, ALPHA_BOUND);
    }
    Some((step, xt))
}

/// Drive the terminal rows to zero from x (updated in place) at its t_f by the solver's
/// restoration ([`rqp::Restoration`]) of the equalities alone: minimum-norm steps in the
/// knots with a line search on the scaled ‖c‖₁, at most `max_steps` of them, each with a
/// fresh Jacobian (Newton); or, given the evaluation `frozen` of a nearby point, chord
/// steps with its Jacobian and value-only simulations, refreshed only when a step fails.
/// Once `cancel` is set (by another thread), it stops at its next evaluation. The result
/// (with the steps taken) may carry no Jacobians (see [`with_jacobian`]).
fn restore(
    problem: &mut SlewProblem,
    rest: &rqp::Restoration,
    x: &mut [f64],
    cap: f64,
    max_steps: usize,
    frozen: Option<&rqp::Evaluation>,
    cancel: Option<&AtomicBool>,
) -> Result<(Eval, usize), String> {
    let opts = rqp::RestoreSettings {
        rows: rqp::RestoreRows::Equalities,
        max_steps,
        max_step: cap,
        // Met to the row tolerance itself.
        target: 1.0,
        refresh: if frozen.is_some() { 1.0 } else { 0.0 },
    };
    let r = rest
        .restore_cancellable(problem, x, frozen, &opts, cancel)
        .map_err(|e| e.to_string())?;
    x.copy_from_slice(&r.x);
    let e = Eval::new(problem, x, r.evaluation, r.derivatives, rest.row_scale());
    Ok((e, r.steps))
}

/// `e` at x with its Jacobians (one sensitivity pass if it has none).
fn with_jacobian(
    problem: &mut SlewProblem,
    x: &[f64],
    row_scale: &[f64],
    e: Eval,
) -> Result<Eval, String> {
    if e.with_jacobian {
        Ok(e)
    } else {
        evaluate(problem, x, row_scale).map_err(|e| e.to_string())
    }
}

/// A fixed-t_f solve that met the terminal rows but not the path (h > 0) is tried again
/// with Newton restorations only when h is below this (the path integral within twice its
/// tolerance): on the edge and 0.2 m lines the six retries from h ≥ 2.4 ended at h ≥ 4.6,
/// 0.5–1.2 s each; of the three from h < 1, two met the path (0.60 → −0.51,
/// 0.004 → −0.44).
const RETRY_BELOW_H: f64 = 1.0;

/// Bracket and close on the smallest t_f with h(t_f) ≤ 0, from the guess x0 (`x0[0]` = its
/// t_f). `report` sees every fixed-t_f solve ([`rqp::Action::Stop`] ends the search
/// there).
/// With `first_feasible`, stop at the first feasible t_f (going up from the guess when the
/// guess is infeasible).
pub fn search(
    problem: &mut SlewProblem,
    x0: &[f64],
    settings: &SearchSettings,
    first_feasible: bool,
    report: &mut dyn FnMut(&InnerSolve) -> rqp::Action,
) -> Result<SearchOutcome, SimError> {
    let mut stopped = false;
    let (t_min, t_max) = problem.t_bounds;
    let mut solves = Vec::new();
    let mut iterations = 0;
    let mut x_work = x0.to_vec();
    let mut best: Option<Vec<f64>> = None; // feasible at t_hi
    let (mut t_lo, mut t_hi) = (f64::NAN, f64::NAN);
    let (mut h_lo, mut h_hi) = (f64::NAN, f64::NAN);
    let mut side = 0i32; // Illinois: which end was kept last
    let mut t = x0[0].clamp(t_min, t_max);
    for _ in 0..settings.max_solves {
        // Warm start from the best feasible solution, time-scaled: the rigid arm retraces
        // the same path in time c·t_f under torques τ/c², so α ← asin(sin α / c²).
        if let Some(b) = &best {
            x_work.copy_from_slice(b);
        }
        let c2 = (t / x_work[0]).powi(2);
        for a in x_work.iter_mut().skip(1) {
            if a.abs() <= std::f64::consts::FRAC_PI_2 {
                *a = (a.sin() / c2).clamp(-1.0, 1.0).asin();
            }
        }
        x_work[0] = t;
        let x_start = x_work.clone();
        let mut out = min_path(problem, &mut x_work, settings, true);
        let retry = match &out {
            Ok(o) => !o.feasible || (o.h > 0.0 && o.h < RETRY_BELOW_H),
            Err(_) => true,
        };
        if retry {
            // The cheap chord restorations can stall where Newton's do not: retry.
            x_work.copy_from_slice(&x_start);
            out = min_path(problem, &mut x_work, settings, false);
        }
        let out = match out {
            Ok(o) => o,
            Err(_) => InnerSolve {
                t_f: t,
                h: f64::INFINITY,
                path_rms_m: f64::NAN,
                row_violation: f64::INFINITY,
                iterations: 0,
                feasible: false,
            },
        };
        iterations += out.iterations;
        stopped = report(&out) == rqp::Action::Stop;
        solves.push(out);
        let ok = out.feasible && out.h <= 0.0;
        let h = if out.feasible { out.h } else { f64::INFINITY };
        if ok {
            if t_hi.is_nan() || t < t_hi {
                t_hi = t;
                h_hi = h;
                best = Some(x_work.clone());
                if side == 1 {
                    h_lo *= 0.5;
                }
                side = 1;
            }
        } else if t_lo.is_nan() || t > t_lo {
            t_lo = t;
            h_lo = h;
            if side == -1 {
                h_hi *= 0.5;
            }
            side = -1;
        }
        let bracketed = t_lo.is_finite() && t_hi.is_finite();
        if stopped
            || (first_feasible && best.is_some())
            || (bracketed && t_hi - t_lo <= settings.t_tolerance)
        {
            break;
        }
        t = if bracketed {
            let t_new = if h_lo.is_finite() && h_hi.is_finite() && h_lo > h_hi {
                t_hi - h_hi * (t_hi - t_lo) / (h_hi - h_lo)
            } else {
                0.5 * (t_lo + t_hi)
            };
            // Stay strictly inside, away from the ends.
            let margin = 0.05 * (t_hi - t_lo);
            t_new.clamp(t_lo + margin, t_hi - margin)
        } else if t_hi.is_finite() {
            (t_hi * (1.0 - settings.bracket_step)).max(t_min)
        } else {
            (t_lo * (1.0 + settings.bracket_step)).min(t_max)
        };
        if (t <= t_min && t_hi.is_finite() && t_hi <= t_min)
            || (t >= t_max && !t_hi.is_finite() && t_lo >= t_max)
        {
            break;
        }
    }
    let converged = t_lo.is_finite() && t_hi.is_finite() && t_hi - t_lo <= settings.t_tolerance;
    if let Some(b) = &mut best {
        b[0] = t_hi;
    }
    Ok(SearchOutcome {
        x: best,
        t_lo,
        t_hi,
        solves,
        iterations,
        converged,
        stopped,
        last: x_work,
    })
}

/// The path tolerance expressed as an RMS at t_f, m.
pub fn rms_of(path: PathTolerance, t_f: f64) -> f64 {
    (path.epsilon(t_f) / t_f).sqrt()
}
