//! The text of `flexslew optimize`: the `-v` iteration tables' headers and legends, and
//! the final block on stdout (problem size, evaluation counts, objective, constraint
//! violation, optimality, status and time, as a nonlinear-programming solver ends).

use flexslew::plan::{OptimizeResult, OptimizeSettings};
use std::fmt::Write;

/// The continuation's table header and its legend.
pub fn search_header(guess: usize) -> String {
    format!(
        "initial guess {}: continuation in t_f (fixed-t_f least squares)\n\
         {:>5} {:>12} {:>14} {:>12} {:>6} {:>9}\n\
         {:>5} {:>12} {:>14} {:>12} {:>6} {:>9}",
        guess + 1,
        "solve",
        "t_f",
        "path RMS",
        "terminal",
        "GN",
        "feasible",
        "",
        "[s]",
        "[m]",
        "rows",
        "iter",
        ""
    )
}

/// Legend of the continuation's columns.
pub const SEARCH_LEGEND: &str = "\
  solve: fixed-t_f solve of the continuation; path RMS: RMS tip distance from the line
  terminal rows: largest rest-condition row; GN iter: Gauss-Newton iterations
  feasible: the rows and the path tolerance are met";

/// One continuation row.
pub fn search_row(k: usize, s: &flexslew::plan::InnerSolve) -> String {
    format!(
        "{:>5} {:>12.6} {:>14.4e} {:>12.2e} {:>6} {:>9}",
        k,
        s.t_f,
        s.path_rms_m,
        s.row_violation,
        s.iterations,
        if s.feasible && s.h <= 0.0 {
            "yes"
        } else {
            "no"
        }
    )
}

/// The Newton method's table header and its legend.
pub fn newton_header() -> String {
    format!(
        "Newton method on Eq. (3), Hessian by differences of exact gradients\n\
         {:>5} {:>12} {:>10} {:>10} {:>10} {:>9} {:>8} {:>6}\n\
         {:>5} {:>12} {:>10} {:>10} {:>10} {:>9} {:>8} {:>6}\n{}",
        "iter",
        "t_f",
        "violation",
        "optimal.",
        "gain",
        "step",
        "damping",
        "evals",
        "",
        "[s]",
        "",
        "",
        "[s]",
        "",
        "",
        "",
        NEWTON_LEGEND
    )
}

const NEWTON_LEGEND: &str = "\
  iter: accepted step (0: the start); violation: largest constraint violation
  optimal.: scaled stationarity; gain: decrease of t_f the undamped step predicted
  step: infinity norm of the step; damping: Levenberg-Marquardt shift
  evals: evaluations of the problem so far";

/// One Newton row (NaN shown as "-").
pub fn newton_row(it: &rqp::IterationInfo) -> String {
    let e = |v: f64, w: usize, p: usize| match v.is_finite() {
        true => format!("{v:>w$.p$e}"),
        false => format!("{:>w$}", "-"),
    };
    format!(
        "{:>5} {:>12.7} {} {} {} {} {} {:>6}",
        it.iteration,
        it.x[0],
        e(it.violation, 10, 2),
        e(it.stationarity, 10, 2),
        e(it.predicted_decrease, 10, 2),
        e(it.step_norm, 9, 2),
        e(it.damping, 8, 1),
        it.evaluations
    )
}

fn sci(v: f64) -> String {
    match v.is_finite() {
        true => format!("{v:.2e}"),
        false => "-".into(),
    }
}

/// Largest violation of the rows at the optimum: equalities |c|, the path row max(0, −g)
/// (the last row).
pub fn final_violation(r: &OptimizeResult) -> f64 {
    let n = r.constraints.len();
    r.constraints
        .iter()
        .enumerate()
        .map(|(i, (_, v))| if i + 1 < n { v.abs() } else { (-v).max(0.0) })
        .fold(0.0, f64::max)
}

/// The last stationarity a solver measured (the quasi-Newton method's if it ran) and the
/// Newton method's last predicted gain, s.
pub fn final_optimality(r: &OptimizeResult) -> (f64, f64) {
    let last = |f: fn(&flexslew::plan::HistoryEntry) -> f64| {
        r.history
            .iter()
            .rev()
            .map(f)
            .find(|v| v.is_finite())
            .unwrap_or(f64::NAN)
    };
    (last(|h| h.optimality), last(|h| h.gain))
}

/// The final block.
pub fn final_block(r: &OptimizeResult, s: &OptimizeSettings) -> String {
    let mut o = String::new();
    let n = r.x.len();
    let rows = r.constraints.len();
    let solves = r
        .history
        .iter()
        .filter(|h| h.phase == "continuation")
        .count();
    let gn = r
        .iterations
        .saturating_sub(r.newton_iterations + r.rqp_iterations);
    let w = &r.work;
    let _ = writeln!(o, "problem");
    let _ = writeln!(
        o,
        "  variables              {n:>8}  (t_f and {} free knots per joint, {} interpolation)",
        (n - 1) / 2,
        match s.interpolation {
            flexslew::plan::Interpolation::Linear => "linear",
            flexslew::plan::Interpolation::Cubic => "cubic",
        }
    );
    let _ = writeln!(
        o,
        "  equality rows          {:>8}  (tip at B and rest at t_f: {})",
        rows.saturating_sub(1),
        r.rest.name()
    );
    let _ = writeln!(
        o,
        "  inequality rows        {:>8}  (path tolerance)",
        rows.min(1)
    );
    let _ = writeln!(o, "  Newmark steps          {:>8}", s.steps);
    let _ = writeln!(o, "iterations and evaluations");
    let _ = writeln!(
        o,
        "  continuation           {solves:>8}  fixed-t_f solves, {gn} Gauss-Newton iterations"
    );
    let _ = writeln!(
        o,
        "  Newton                 {:>8}  iterations (limit {})",
        r.newton_iterations, s.sqp.max_iterations
    );
    let _ = writeln!(
        o,
        "  quasi-Newton           {:>8}  iterations{}",
        r.rqp_iterations,
        if r.rqp_status.is_none() {
            " (not run: the Newton method converged or was stopped)"
        } else {
            ""
        }
    );
    let _ = writeln!(
        o,
        "  simulations            {:>8}  ({} sensitivity passes, {} for the Hessian)",
        w.simulations, w.sensitivity_passes, w.hessian_passes
    );
    let _ = writeln!(o, "  failed evaluations     {:>8}", w.failed_evaluations);
    let _ = writeln!(o, "result");
    let _ = writeln!(
        o,
        "  objective t_f          {:>8.4} s  (rigid-arm bound {:.4} s, {:+.1} %)",
        r.t_f,
        r.rigid_bound_t_f,
        100.0 * (r.t_f / r.rigid_bound_t_f - 1.0)
    );
    let _ = writeln!(
        o,
        "  constraint violation   {:>8}  (tolerance {:.0e})",
        sci(final_violation(r)),
        s.feasibility_tolerance
    );
    let (stationarity, gain) = final_optimality(r);
    let _ = writeln!(
        o,
        "  optimality             {:>8}  (scaled stationarity; test {:.0e})",
        sci(stationarity),
        s.sqp.optimality_tolerance
    );
    let _ = writeln!(
        o,
        "  predicted gain         {:>8}  s  (Newton step's decrease of t_f; test {:.1e} s)",
        sci(gain),
        s.sqp.gain_tolerance * r.t_f
    );
    let _ = writeln!(
        o,
        "  tip error at t_f       {:>8}  m; joint rates [{:.1e}, {:.1e}] rad/s",
        sci(r.final_tip_error_m),
        r.final_joint_rates[0],
        r.final_joint_rates[1]
    );
    let _ = writeln!(
        o,
        "  joint accelerations    [{:.1}, {:.1}] rad/s² at t_f ({})",
        r.final_joint_accels[0],
        r.final_joint_accels[1],
        match r.rest.name() {
            "joints" => "the paper's Eq. (3) holds them to zero",
            "exact" => "held to zero with every mode",
            _ => "free under the modal rest; the paper's Eq. (3) (--rest joints) zeroes them",
        }
    );
    let _ = writeln!(
        o,
        "  path on [0, t_f]       {:>8.3} mm RMS, {:.3} mm max from the line",
        r.path_rms_m * 1e3,
        r.path_max_m * 1e3
    );
    let _ = writeln!(
        o,
        "  tip after t_f          {:>8.3} mm largest distance from B (zero torque)",
        r.residual_vibration_m * 1e3
    );
    let _ = writeln!(
        o,
        "  replay                 {:>8.4} ms step (error estimate {:.3} mm), {} levels, last {} steps",
        r.replay_step_s * 1e3,
        r.replay_error_estimate_m * 1e3,
        r.levels.len(),
        r.levels.last().map_or(s.steps, |l| l.steps)
    );
    let _ = writeln!(
        o,
        "  replay at t_f          {:>8.3} mm tip error; joint rates [{:.1e}, {:.1e}] rad/s",
        r.replay_final_tip_error_m * 1e3,
        r.replay_final_joint_rates[0],
        r.replay_final_joint_rates[1]
    );
    let _ = writeln!(
        o,
        "  replay path / after    {:>8.3} mm RMS, {:.3} mm max; {:.3} mm from B after t_f; {}",
        r.replay_path_rms_m * 1e3,
        r.replay_path_max_m * 1e3,
        r.replay_residual_vibration_m * 1e3,
        if r.replay_failures.is_empty() {
            "holds".to_string()
        } else {
            format!("fails: {}", r.replay_failures.join("; "))
        }
    );
    let _ = writeln!(
        o,
        "  time                   {:>8.2} s  (simulation {:.2} s, sensitivities {:.2} s, Hessian {:.2} s, rest {:.2} s)",
        r.solve_seconds, w.simulation_seconds, w.sensitivity_seconds, w.hessian_seconds, w.solver_seconds
    );
    let _ = writeln!(o, "  status                 {}", r.status.name());
    let _ = writeln!(o, "  reason                 {}", r.status.reason());
    let _ = write!(
        o,
        "{}: t_f = {:.4} s",
        if r.status.converged() {
            "EXIT: optimal solution found"
        } else if r.status.feasible() {
            "EXIT: feasible, NOT converged"
        } else {
            "EXIT: infeasible"
        },
        r.t_f
    );
    o
}
