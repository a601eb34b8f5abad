//! Observability: a per-iteration callback and a ready-made IPOPT/SNOPT-style table.
//!
//! The solver never prints. It calls [`Observer::iteration`] once per iteration; the
//! [`TablePrinter`] observer writes one row per call to any `std::io::Write` (e.g. stderr).

use std::io::Write;

/// What the observer wants after an iteration.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Action {
    /// Go on.
    Continue,
    /// Stop now with [`crate::Status::UserStop`] and the best point so far.
    Stop,
}

/// State after one SQP iteration (unscaled user units unless said otherwise).
#[derive(Debug, Clone)]
pub struct IterationInfo<'a> {
    /// Iteration number (0 is the starting point, before any step).
    pub iteration: usize,
    /// Current iterate.
    pub x: &'a [f64],
    /// Objective at `x`.
    pub f: f64,
    /// Constraint violation `max(|c_i|, max(0, -g_i))` at `x`.
    pub violation: f64,
    /// Scaled, relative stationarity residual measured at the previous iterate with the
    /// QP multipliers of the step just taken (NaN at iteration 0).
    pub stationarity: f64,
    /// Infinity norm of the step taken, `||x_k - x_{k-1}||_inf` (0 at iteration 0).
    pub step_norm: f64,
    /// Line-search step length `alpha` (0 at iteration 0).
    pub alpha: f64,
    /// Largest penalty weight of the merit function (scaled problem).
    pub penalty: f64,
    /// Whether the QP of this iteration was solved in elastic mode.
    pub elastic: bool,
    /// Active-set changes in this iteration's QP.
    pub qp_iterations: usize,
    /// Whether the step came from a second-order correction.
    pub second_order_correction: bool,
    /// Whether the BFGS update was damped (Powell) at this iteration.
    pub damped: bool,
    /// `Values` evaluations so far.
    pub evaluations: usize,
    /// Newton method: the Levenberg–Marquardt shift the step was computed with (NaN for
    /// the BFGS method).
    pub damping: f64,
    /// Newton method: the decrease of `f` the undamped Newton step predicted at the
    /// previous iterate (NaN for the BFGS method).
    pub predicted_decrease: f64,
}

/// Receives one [`IterationInfo`] per iteration.
pub trait Observer {
    /// Called after the starting point is evaluated (iteration 0) and after every step.
    fn iteration(&mut self, info: &IterationInfo<'_>) -> Action;
}

/// Any `FnMut(&IterationInfo) -> Action` closure is an observer.
impl<F: FnMut(&IterationInfo<'_>) -> Action> Observer for F {
    fn iteration(&mut self, info: &IterationInfo<'_>) -> Action {
        self(info)
    }
}

/// An observer that does nothing.
#[derive(Debug, Clone, Copy, Default)]
pub struct Silent;

impl Observer for Silent {
    fn iteration(&mut self, _info: &IterationInfo<'_>) -> Action {
        Action::Continue
    }
}

/// Writes an iteration table in the style of IPOPT/SNOPT:
///
/// ```text
///  iter         objective    violation  stationarity     step    alpha  penalty  qp  evals flags
///     0   1.000000000e+00    2.0e+00             -        -        -   1.0e+00   -      1
///     1   ...
/// ```
///
/// Flags: `e` elastic QP, `s` second-order correction, `d` damped BFGS update.
/// Write errors are ignored (a log must not stop a solve).
#[derive(Debug)]
pub struct TablePrinter<W: Write> {
    out: W,
    header_every: usize,
}

impl TablePrinter<std::io::Stderr> {
    /// A table on standard error, header every 20 rows.
    pub fn stderr() -> Self {
        Self::new(std::io::stderr())
    }
}

impl<W: Write> TablePrinter<W> {
    /// A table written to `out`, header every 20 rows.
    pub fn new(out: W) -> Self {
        Self {
            out,
            header_every: 20,
        }
    }

    /// The writer back (e.g. a `Vec<u8>` in tests).
    pub fn into_inner(self) -> W {
        self.out
    }
}

impl<W: Write> Observer for TablePrinter<W> {
    fn iteration(&mut self, i: &IterationInfo<'_>) -> Action {
        if i.iteration % self.header_every == 0 {
            let _ = writeln!(
                self.out,
                "{:>5} {:>17} {:>10} {:>12} {:>8} {:>8} {:>8} {:>3} {:>6} flags",
                "iter",
                "objective",
                "violation",
                "stationarity",
                "step",
                "alpha",
                "penalty",
                "qp",
                "evals"
            );
        }
        let opt = |v: f64| {
            if v.is_nan() {
                "-".to_string()
            } else {
                format!("{v:.1e}")
            }
        };
        let (step, alpha, qp) = if i.iteration == 0 {
            ("-".into(), "-".into(), "-".into())
        } else {
            (
                format!("{:.1e}", i.step_norm),
                format!("{:.1e}", i.alpha),
                i.qp_iterations.to_string(),
            )
        };
        let mut flags = String::new();
        if i.elastic {
            flags.push('e');
        }
        if i.second_order_correction {
            flags.push('s');
        }
        if i.damped {
            flags.push('d');
        }
        let _ = writeln!(
            self.out,
            "{:>5} {:>17.9e} {:>10.1e} {:>12} {:>8} {:>8} {:>8.1e} {:>3} {:>6} {}",
            i.iteration,
            i.f,
            i.violation,
            opt(i.stationarity),
            step,
            alpha,
            i.penalty,
            qp,
            i.evaluations,
            flags
        );
        Action::Continue
    }
}
