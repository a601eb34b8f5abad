//! The fit of Eq. (8): (K, n_0, d_1, d_0) minimizing ∫(θ̃_m − θ_m)² dt over a window.
//!
//! - θ̃_m is Eq. (8) simulated exactly (zero-order hold, [`TransferFunction::simulate`])
//!   from the steady state at θ_c(0), always from the first sample of the log; the optional
//!   window [T_0, T_1] ("those portions of the trajectory where the actuator is active")
//!   only selects the samples whose error is integrated (rectangle rule, Δt Σ e²).
//! - Parametrization: x = (ln K, ln n_0, ln d_1, ln d_0). The logs make every column of the
//!   Jacobian relative (the paper's coefficients span 1.7 to 4477), keep K, n_0, d_1, d_0
//!   positive (a stable, minimum-phase operator with positive gain, which the hub
//!   inverse needs), and pass smoothly between real and complex poles, where a pole/zero
//!   parametrization would switch charts. The paper's near-cancelling pair (pole ≈ −2079,
//!   zero −2583) shows up as a correlation close to ±1 between ln n_0 and ln d_1, which
//!   is reported ([`Fit::correlation`]; correlations are the same for the logs and for
//!   the coefficients themselves, to first order).
//! - Solver: Levenberg–Marquardt ([`super::lm`]; why not the crate is said there).
//! - Automatic start, the best (lowest cost) of: an ARX linear least-squares fit on the
//!   sampled data (y_k = −a_1 y_{k−1} − a_2 y_{k−2} + b_1 u_{k−1} + b_2 u_{k−2}, its
//!   discrete poles mapped by s = ln z / Δt), and a coarse grid of denominators
//!   (ω_n, ζ); for each denominator the numerator is itself a linear least-squares
//!   problem, because θ̃_m = K n_0 x_1 + K x_2 is linear in (K n_0, K) for given states.
//! - Fit quality: RMS error, normalized RMS error (RMS error / peak-to-peak of θ_m in the
//!   window), R² = 1 − SSE/SST (SST about the window mean of θ_m), standard errors and the
//!   condition number of the Jacobian (in the logarithms) at the optimum.
//! - Well posed: the logarithms are bounded by a box set by the sampling ([`search_box`]:
//!   rates between a tenth of the log's slowest and the Nyquist rate π/Δt), trial points are
//!   projected into it, and the fit gets a [`FitStatus`]: a coefficient on the box, a
//!   singular Gauss–Newton matrix or a relative standard error above
//!   [`IdentifySettings::max_relative_std`] is degenerate; a condition number above
//!   [`IdentifySettings::max_condition`] ill-conditioned; R² below
//!   [`IdentifySettings::min_r2`] a poor fit. Only an ok fit should be inverted.
//! - Samples flagged in [`ServoLog::excluded`] (e.g. where the amplifier saturated,
//!   [`ServoLog::exclude_saturated`]) are left out of the integral, and out of the start's
//!   regressions.

use super::lm::{self, LmSettings, LmStatus, Residuals};
use super::log::{ServoLog, MIN_SAMPLES};
use super::tf::{TransferFunction, PAPER_HUB_TF};
use crate::io::{check_range, fmt_num, OutOfRange};
use nalgebra::{Complex, DMatrix, DVector, Matrix2, SVector, Vector2};

/// Settings of [`identify`]; defaults documented per field.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IdentifySettings {
    /// Fitting window [T_0, T_1], s (inclusive). Default `None`: the whole log.
    pub window: Option<(f64, f64)>,
    /// A start given by hand. Default `None`: the automatic start.
    pub start: Option<TransferFunction>,
    /// The Levenberg–Marquardt settings ([`LmSettings::default`]).
    pub lm: LmSettings,
    /// A fit with a coefficient whose relative standard error exceeds this is
    /// [`FitStatus::Degenerate`]. Default 1.0 (100 %).
    pub max_relative_std: f64,
    /// A fit whose Jacobian (in the logarithms of the coefficients) has a condition number
    /// above this is [`FitStatus::IllConditioned`]: some combination of the coefficients
    /// moves the fit's output less than 1/`max_condition` of what the best-determined
    /// one does. Default 1e4.
    pub max_condition: f64,
    /// A fit with R² below this is [`FitStatus::PoorFit`]. Default 0.99.
    pub min_r2: f64,
}

impl Default for IdentifySettings {
    fn default() -> Self {
        IdentifySettings {
            window: None,
            start: None,
            lm: LmSettings::default(),
            max_relative_std: 1.0,
            max_condition: 1e4,
            min_r2: 0.99,
        }
    }
}

impl IdentifySettings {
    /// Check the settings before any work (called by [`identify`]): a window of finite
    /// T_0 < T_1 (whether it lies in the log is checked against the log), a given start
    /// with K, n_0, d_1, d_0 finite and > 0, and the solver's budgets and tolerances in
    /// range. The error names the field, its value and the accepted range.
    pub fn validate(&self) -> Result<(), OutOfRange> {
        if let Some((t0, t1)) = self.window {
            for (field, v) in [("window.T0", t0), ("window.T1", t1)] {
                if !v.is_finite() {
                    return Err(OutOfRange::new(field, v, "a finite time, s"));
                }
            }
            if t0 >= t1 {
                return Err(OutOfRange::new(
                    "window.T1",
                    t1,
                    format!("T0 < T1 (T0 = {} s)", fmt_num(t0)),
                ));
            }
        }
        if let Some(tf) = self.start {
            for (field, v) in [
                ("start.K", tf.k),
                ("start.n0", tf.n0),
                ("start.d1", tf.d1),
                ("start.d0", tf.d0),
            ] {
                if !(v.is_finite() && v > 0.0) {
                    return Err(OutOfRange::new(field, v, "a finite coefficient > 0"));
                }
            }
        }
        let lm = &self.lm;
        let count = |field: &str, v: usize, hi: usize| {
            if (1..=hi).contains(&v) {
                Ok(())
            } else {
                Err(OutOfRange::new(field, v as f64, format!("1 to {hi}")))
            }
        };
        count("lm.max_iterations", lm.max_iterations, 100_000)?;
        count("lm.max_evaluations", lm.max_evaluations, 1_000_000)?;
        check_range("lm.xtol", lm.xtol, 0.0, 1.0, "")?;
        check_range("lm.ftol", lm.ftol, 0.0, 1.0, "")?;
        check_range("lm.fd_step", lm.fd_step, 1e-12, 1.0, "")?;
        check_range("lm.initial_lambda", lm.initial_lambda, 1e-12, 1e12, "")?;
        check_range("max_relative_std", self.max_relative_std, 1e-6, 1e6, "")?;
        check_range("max_condition", self.max_condition, 1.0, 1e16, "")?;
        check_range("min_r2", self.min_r2, -1e6, 1.0, "")?;
        Ok(())
    }
}

/// Where the Levenberg–Marquardt iteration started.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum StartKind {
    /// ARX linear least squares on the samples.
    Arx,
    /// The grid of denominators (the ARX start was invalid or worse).
    Grid,
    /// Given in [`IdentifySettings::start`].
    Given,
}

/// Whether an identified operator can be used (inverted) as it stands.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
#[serde(rename_all = "snake_case", tag = "status", content = "reason")]
pub enum FitStatus {
    /// Converged, every coefficient determined (relative standard errors within
    /// [`IdentifySettings::max_relative_std`], condition within
    /// [`IdentifySettings::max_condition`]) and R² ≥ [`IdentifySettings::min_r2`].
    Ok,
    /// A coefficient at a bound of the search box, or not determined by the data (a
    /// singular Gauss–Newton matrix, or a relative standard error above the limit); the
    /// reason names it.
    Degenerate(String),
    /// Every coefficient within its limits, but the Jacobian's condition number is above
    /// [`IdentifySettings::max_condition`]: a combination of coefficients is poorly
    /// determined (e.g. a near-cancelling pole and zero).
    IllConditioned(String),
    /// Determined, but the operator explains too little of the measured angle.
    PoorFit(String),
    /// The solver stopped at a budget (the best point is reported).
    NotConverged(String),
}

impl FitStatus {
    /// `ok`, `degenerate`, `ill_conditioned`, `poor_fit` or `not_converged`.
    pub fn name(&self) -> &'static str {
        match self {
            FitStatus::Ok => "ok",
            FitStatus::Degenerate(_) => "degenerate",
            FitStatus::IllConditioned(_) => "ill_conditioned",
            FitStatus::PoorFit(_) => "poor_fit",
            FitStatus::NotConverged(_) => "not_converged",
        }
    }

    /// The reason (empty for [`FitStatus::Ok`]).
    pub fn reason(&self) -> &str {
        match self {
            FitStatus::Ok => "",
            FitStatus::Degenerate(r)
            | FitStatus::IllConditioned(r)
            | FitStatus::PoorFit(r)
            | FitStatus::NotConverged(r) => r,
        }
    }

    /// Whether the operator may be inverted as it stands (only [`FitStatus::Ok`]).
    pub fn is_ok(&self) -> bool {
        *self == FitStatus::Ok
    }
}

impl std::fmt::Display for FitStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            FitStatus::Ok => write!(f, "ok"),
            other => write!(f, "{}: {}", other.name(), other.reason()),
        }
    }
}

/// An identified operator and how well it fits.
#[derive(Debug, Clone, PartialEq)]
pub struct Fit {
    /// The identified K, n_0, d_1, d_0.
    pub tf: TransferFunction,
    /// The automatic start.
    pub start: TransferFunction,
    pub start_kind: StartKind,
    pub poles: [Complex<f64>; 2],
    pub zero: f64,
    pub dc_gain: f64,
    /// RMS of θ̃_m − θ_m over the window, rad.
    pub rms_error: f64,
    /// RMS error / peak-to-peak of θ_m over the window.
    pub nrmse: f64,
    /// 1 − SSE/SST over the window.
    pub r2: f64,
    /// Correlation matrix of (K, n_0, d_1, d_0) from the Gauss–Newton Hessian at the
    /// optimum; `None` if that is singular (parameters not identifiable from the data).
    pub correlation: Option<[[f64; 4]; 4]>,
    /// Relative standard errors of (K, n_0, d_1, d_0), assuming white measurement noise
    /// (the residual variance times the inverse Gauss–Newton matrix at the optimum, in the
    /// logarithms of the coefficients, whose standard errors are the relative ones).
    pub relative_std: Option<[f64; 4]>,
    /// Standard errors of (K, n_0, d_1, d_0), in their units.
    pub std_error: Option<[f64; 4]>,
    /// Condition number of the Jacobian in the logarithms of the coefficients,
    /// √(λ_max/λ_min) of JᵀJ (∞ if singular).
    pub condition_number: f64,
    /// Whether the operator can be inverted as it stands, and if not why.
    pub fit_status: FitStatus,
    /// The search box of (K, n_0, d_1, d_0), from the sampling and the log's length (see
    /// the module documentation).
    pub bounds: [(f64, f64); 4],
    /// Samples of the window left out of the error integral ([`ServoLog::excluded`]).
    pub excluded: usize,
    /// The window used, s.
    pub window: (f64, f64),
    /// Samples in the window whose error is integrated (excluded ones not counted).
    pub samples: usize,
    pub iterations: usize,
    /// Simulations of Eq. (8) run (start and Jacobians included).
    pub evaluations: usize,
    /// Why the Levenberg–Marquardt iteration stopped.
    pub status: LmStatus,
    /// θ̃_m over the whole log (for plots such as the paper's Fig. 8).
    pub simulated: Vec<f64>,
}

/// Why identification could not be done.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IdentifyError {
    #[error("fitting window [{}, {}] s: {message}", fmt_num(*t0), fmt_num(*t1))]
    Window { t0: f64, t1: f64, message: String },
    #[error("{0} samples in the fitting window; at least {MIN_SAMPLES} are needed")]
    TooFew(usize),
    #[error("the {0} does not move in the fitting window (peak-to-peak 0): nothing to identify")]
    Constant(&'static str),
    #[error("the measured angle equals the command in the fitting window (exact tracking): the log carries no servo dynamics to identify")]
    NoDynamics,
    #[error("no automatic start found: neither the ARX fit nor any grid denominator gave a positive gain and a zero in the left half plane")]
    NoStart,
    /// A setting out of its range ([`IdentifySettings::validate`]).
    #[error("setting {0}")]
    Setting(OutOfRange),
    /// A fitted value that is not finite (see [`crate::io::check_named`]).
    #[error("the fit's {0}")]
    Output(crate::io::BadOutput),
}

impl Fit {
    /// The paper's hub values (Table 2), for the table beside ours.
    pub fn paper() -> TransferFunction {
        PAPER_HUB_TF
    }

    /// One JSON object: parameters, poles, zero, DC gain, quality, correlations, the
    /// paper's Table 2 and what the solver did.
    pub fn to_json(&self) -> serde_json::Value {
        let pole = |p: &Complex<f64>| serde_json::json!({"re": p.re, "im": p.im});
        serde_json::json!({
            "tf": self.tf,
            "start": self.start,
            "start_kind": self.start_kind,
            "poles": [pole(&self.poles[0]), pole(&self.poles[1])],
            "zero": self.zero,
            "dc_gain": self.dc_gain,
            "rms_error_rad": self.rms_error,
            "nrmse": self.nrmse,
            "r2": self.r2,
            "parameters": ["K", "n0", "d1", "d0"],
            "correlation": self.correlation,
            "relative_std": self.relative_std,
            "std_error": self.std_error,
            "condition_number": self.condition_number.is_finite().then_some(self.condition_number),
            "fit_status": self.fit_status,
            "bounds": self.bounds.iter().map(|b| [b.0, b.1]).collect::<Vec<_>>(),
            "window_s": [self.window.0, self.window.1],
            "samples": self.samples,
            "excluded_samples": self.excluded,
            "iterations": self.iterations,
            "evaluations": self.evaluations,
            "status": self.status,
            "paper_table2": PAPER_HUB_TF,
        })
    }
}

/// The residuals r_i = √Δt (θ̃_m − θ_m) on the window, in x = logs of the coefficients.
struct Problem<'a> {
    u: &'a [f64],
    y: &'a [f64],
    /// Per sample: excluded from the integral (empty: none).
    excluded: &'a [bool],
    lo: usize,
    hi: usize,
    h: f64,
    sim: Vec<f64>,
    /// The box in the logarithms of (K, n_0, d_1, d_0).
    lower: SVector<f64, 4>,
    upper: SVector<f64, 4>,
}

fn from_logs(x: &SVector<f64, 4>) -> TransferFunction {
    TransferFunction {
        k: x[0].exp(),
        n0: x[1].exp(),
        d1: x[2].exp(),
        d0: x[3].exp(),
    }
}

fn to_logs(tf: &TransferFunction) -> SVector<f64, 4> {
    SVector::<f64, 4>::new(tf.k.ln(), tf.n0.ln(), tf.d1.ln(), tf.d0.ln())
}

impl Problem<'_> {
    fn simulate(&mut self, tf: &TransferFunction) -> bool {
        let Ok(d) = tf.discretize(self.h) else {
            return false;
        };
        d.simulate_into(tf.d0, &self.u[..self.hi], &mut self.sim[..self.hi]);
        self.sim[..self.hi].iter().all(|v| v.is_finite())
    }
}

impl Residuals<4> for Problem<'_> {
    fn count(&self) -> usize {
        self.hi - self.lo
    }
    fn eval(&mut self, x: &SVector<f64, 4>, r: &mut [f64]) -> bool {
        if !self.simulate(&from_logs(x)) {
            return false;
        }
        output_error(self.h, self.lo, &self.sim, self.y, self.excluded, r);
        true
    }
    fn project(&self, x: &mut SVector<f64, 4>) {
        project_box(x, &self.lower, &self.upper);
    }
}

/// The output-error residuals √h (simulated − measured) of samples `lo..` into `r`, zero at
/// the excluded samples (shared by the fits of Eq. 7 and of the load operator).
pub(super) fn output_error(
    h: f64,
    lo: usize,
    sim: &[f64],
    y: &[f64],
    excluded: &[bool],
    r: &mut [f64],
) {
    let w = h.sqrt();
    for (i, ri) in r.iter_mut().enumerate() {
        let k = lo + i;
        *ri = if excluded.get(k).copied().unwrap_or(false) {
            0.0
        } else {
            w * (sim[k] - y[k])
        };
    }
}

/// `x` clamped into the box [`lower`, `upper`] (log coefficients).
pub(super) fn project_box<const N: usize>(
    x: &mut SVector<f64, N>,
    lower: &SVector<f64, N>,
    upper: &SVector<f64, N>,
) {
    for j in 0..N {
        x[j] = x[j].clamp(lower[j], upper[j]);
    }
}

/// Names of the coefficients, in the order of the parameter vector.
const NAMES: [&str; 4] = ["K", "n0", "d1", "d0"];

/// The search box of (K, n_0, d_1, d_0) for a sampling step `h` and a span `span` (s):
/// with ω_hi = π/h (the Nyquist rate) and ω_lo = 2π/(10 span) (a tenth of the slowest
/// rate the span shows), n_0 ∈ [ω_lo, ω_hi], d_1 ∈ [ω_lo/100, 2 ω_hi],
/// d_0 ∈ [ω_lo², ω_hi²], K ∈ [ω_lo/1000, 1000 ω_hi].
pub fn search_box(h: f64, span: f64) -> [(f64, f64); 4] {
    let hi = std::f64::consts::PI / h;
    let lo = (2.0 * std::f64::consts::PI / (10.0 * span.max(h))).min(hi / 10.0);
    [
        (lo / 1e3, 1e3 * hi),
        (lo, hi),
        (lo / 100.0, 2.0 * hi),
        (lo * lo, hi * hi),
    ]
}

/// Identify Eq. (7) from a log (see the module doc for the method).
pub fn identify(log: &ServoLog, s: &IdentifySettings) -> Result<Fit, IdentifyError> {
    s.validate().map_err(IdentifyError::Setting)?;
    let (lo, hi) = window_indices(log, s.window)?;
    let (u, y) = (&log.command[..], &log.measured[..]);
    let ptp = |v: &[f64]| {
        let (mn, mx) = v
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
                (a.min(x), b.max(x))
            });
        mx - mn
    };
    if ptp(&u[..hi]) == 0.0 {
        return Err(IdentifyError::Constant("command"));
    }
    let used: Vec<usize> = (lo..hi).filter(|&i| !log.is_excluded(i)).collect();
    if used.len() < MIN_SAMPLES {
        return Err(IdentifyError::TooFew(used.len()));
    }
    let yw: Vec<f64> = used.iter().map(|&i| y[i]).collect();
    let range = ptp(&yw);
    if range == 0.0 {
        return Err(IdentifyError::Constant("measured angle"));
    }
    if used.iter().all(|&i| (y[i] - u[i]).abs() <= 1e-12 * range) {
        return Err(IdentifyError::NoDynamics);
    }
    let bounds = search_box(log.dt, log.t[hi - 1] - log.t[0]);
    let mut p = Problem {
        u,
        y,
        excluded: &log.excluded,
        lo,
        hi,
        h: log.dt,
        sim: vec![0.0; log.len()],
        lower: SVector::<f64, 4>::from_fn(|j, _| bounds[j].0.ln()),
        upper: SVector::<f64, 4>::from_fn(|j, _| bounds[j].1.ln()),
    };
    let (start, start_kind, start_evals) = match s.start {
        Some(tf) => (tf, StartKind::Given, 0),
        None => automatic_start(&mut p).ok_or(IdentifyError::NoStart)?,
    };
    let mut x0 = to_logs(&start);
    p.project(&mut x0);
    let res = lm::minimize(&mut p, x0, &s.lm).ok_or(IdentifyError::NoStart)?;
    let tf = from_logs(&res.x);
    p.simulate(&tf);
    let m = used.len();
    let q = quality(&p.sim, y, &used);
    let rms_error = q.rms;
    // JᵀJ symmetrized (the inverse of a symmetric matrix by LU is symmetric only to
    // round-off).
    let jtj = 0.5 * (res.jtj + res.jtj.transpose());
    let (condition_number, correlation, relative_std) = covariance(&jtj, res.cost, m);
    let coefs = [tf.k, tf.n0, tf.d1, tf.d0];
    let std_error = relative_std.map(|r| std::array::from_fn(|i| r[i] * coefs[i]));
    let r2 = q.r2;
    let fit_status = classify(
        s,
        res.status,
        &res.x,
        &p.lower,
        &p.upper,
        &coefs,
        &NAMES,
        relative_std.as_ref(),
        condition_number,
        r2,
    );
    crate::io::check_named(
        "result",
        &[
            ("K", tf.k),
            ("n0", tf.n0),
            ("d1", tf.d1),
            ("d0", tf.d0),
            ("rms_error", rms_error),
            ("R²", r2),
        ],
    )
    .map_err(IdentifyError::Output)?;
    Ok(Fit {
        tf,
        start,
        start_kind,
        poles: tf.poles(),
        zero: tf.zero(),
        dc_gain: tf.dc_gain(),
        rms_error,
        nrmse: q.nrmse,
        r2,
        correlation,
        relative_std,
        std_error,
        condition_number,
        fit_status,
        bounds,
        excluded: (hi - lo) - m,
        window: (log.t[lo], log.t[hi - 1]),
        samples: m,
        iterations: res.iterations,
        evaluations: res.evaluations + start_evals,
        status: res.status,
        simulated: p.sim,
    })
}

/// The status of a fit (see [`FitStatus`]), the first that applies of: degenerate at a
/// bound, not converged, degenerate (singular, a relative standard error above the limit),
/// ill-conditioned, poor fit, ok.
#[allow(clippy::too_many_arguments)]
pub(super) fn classify<const N: usize>(
    s: &IdentifySettings,
    lm_status: LmStatus,
    x: &SVector<f64, N>,
    lower: &SVector<f64, N>,
    upper: &SVector<f64, N>,
    coefs: &[f64; N],
    names: &[&str; N],
    relative_std: Option<&[f64; N]>,
    condition: f64,
    r2: f64,
) -> FitStatus {
    // "At a bound": within 1e-6 of it in the logarithm (the box projects trial points,
    // so a coefficient pushed beyond sits on the bound itself).
    for j in 0..N {
        for (b, side) in [(lower[j], "lower"), (upper[j], "upper")] {
            if (x[j] - b).abs() <= 1e-6 {
                return FitStatus::Degenerate(format!(
                    "{} = {} at the {side} bound {} of the search box (the data do not hold it inside the range the sampling can show)",
                    names[j],
                    fmt_num(coefs[j]),
                    fmt_num(b.exp())
                ));
            }
        }
    }
    if !lm_status.converged() {
        return FitStatus::NotConverged(format!(
            "the solver stopped at its budget ({lm_status:?})"
        ));
    }
    let Some(rel) = relative_std else {
        return FitStatus::Degenerate(
            "the Gauss–Newton matrix is singular: the coefficients are not identifiable from the data".into(),
        );
    };
    if let Some(j) = (0..N).find(|&j| rel[j].is_nan() || rel[j] > s.max_relative_std) {
        return FitStatus::Degenerate(format!(
            "{} = {} has a relative standard error of {} % (above {} %)",
            names[j],
            fmt_num(coefs[j]),
            fmt_num(100.0 * rel[j]),
            fmt_num(100.0 * s.max_relative_std)
        ));
    }
    if condition.is_nan() || condition > s.max_condition {
        return FitStatus::IllConditioned(format!(
            "condition number {} of the Jacobian in log-coefficients (above {})",
            fmt_num(condition),
            fmt_num(s.max_condition)
        ));
    }
    if r2.is_nan() || r2 < s.min_r2 {
        return FitStatus::PoorFit(format!(
            "R² = {} (below {})",
            fmt_num(r2),
            fmt_num(s.min_r2)
        ));
    }
    FitStatus::Ok
}

/// The error figures of a simulated output against the measured one on the samples `used`.
pub(super) struct Quality {
    pub rms: f64,
    pub nrmse: f64,
    pub r2: f64,
}

/// SSE, RMS error, RMS error / peak-to-peak and R² = 1 − SSE/SST (SST about the mean) of
/// `sim` against `y` on the samples `used` (not empty).
pub(super) fn quality(sim: &[f64], y: &[f64], used: &[usize]) -> Quality {
    let m = used.len().max(1) as f64;
    let sse: f64 = used.iter().map(|&i| (sim[i] - y[i]).powi(2)).sum();
    let mean = used.iter().map(|&i| y[i]).sum::<f64>() / m;
    let sst: f64 = used.iter().map(|&i| (y[i] - mean).powi(2)).sum();
    let (mn, mx) = used
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &i| {
            (a.min(y[i]), b.max(y[i]))
        });
    let rms = (sse / m).sqrt();
    Quality {
        rms,
        nrmse: rms / (mx - mn),
        r2: 1.0 - sse / sst,
    }
}

/// From the (symmetric) Gauss–Newton matrix in the log-coefficients at the optimum, the
/// cost ½‖r‖² and the number of samples: the condition number of the Jacobian
/// (√(λ_max/λ_min) of JᵀJ, ∞ if singular), the correlation matrix and the relative standard
/// errors (residual variance times the inverse; `None` if singular).
#[allow(clippy::type_complexity)]
pub(super) fn covariance<const N: usize>(
    jtj: &nalgebra::SMatrix<f64, N, N>,
    cost: f64,
    samples: usize,
) -> (f64, Option<[[f64; N]; N]>, Option<[f64; N]>) {
    let jtj = DMatrix::<f64>::from_fn(N, N, |i, j| jtj[(i, j)]);
    let eig = jtj.clone().symmetric_eigenvalues();
    let (emin, emax) = eig
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(a, b), &e| (a.min(e), b.max(e)));
    let condition = if emin > 0.0 && emax > 0.0 {
        (emax / emin).sqrt()
    } else {
        f64::INFINITY
    };
    match jtj.try_inverse() {
        Some(c) if (0..N).all(|i| c[(i, i)] > 0.0) => {
            let c = 0.5 * (&c + c.transpose());
            let corr = std::array::from_fn(|i| {
                std::array::from_fn(|j| {
                    if i == j {
                        1.0
                    } else {
                        c[(i, j)] / (c[(i, i)] * c[(j, j)]).sqrt()
                    }
                })
            });
            let s2 = 2.0 * cost / (samples.saturating_sub(N).max(1)) as f64;
            let rel = std::array::from_fn(|i| (s2 * c[(i, i)]).sqrt());
            (condition, Some(corr), Some(rel))
        }
        _ => (condition, None, None),
    }
}

/// Sample range [lo, hi) of the window.
pub(super) fn window_indices(
    log: &ServoLog,
    w: Option<(f64, f64)>,
) -> Result<(usize, usize), IdentifyError> {
    let (lo, hi) = match w {
        None => (0, log.len()),
        Some((t0, t1)) => {
            let err = |message: String| IdentifyError::Window { t0, t1, message };
            let (first, last) = (log.t[0], log.t[log.len() - 1]);
            let eps = 1e-9 * log.dt;
            if t0 < first - eps || t1 > last + eps {
                return Err(err(format!(
                    "not inside the log's time span [{}, {}] s; accepted: {} ≤ T0 < T1 ≤ {} s",
                    fmt_num(first),
                    fmt_num(last),
                    fmt_num(first),
                    fmt_num(last)
                )));
            }
            let lo = log.t.partition_point(|&t| t < t0 - eps);
            let hi = log.t.partition_point(|&t| t <= t1 + eps);
            (lo, hi)
        }
    };
    if hi - lo < MIN_SAMPLES {
        return Err(IdentifyError::TooFew(hi - lo));
    }
    Ok((lo, hi))
}

/// The best start of the ARX candidate and the grid; with the number of simulations.
fn automatic_start(p: &mut Problem) -> Option<(TransferFunction, StartKind, usize)> {
    let n = p.hi;
    let mut x1 = vec![0.0; n];
    let mut x2 = vec![0.0; n];
    let mut r = vec![0.0; p.hi - p.lo];
    let mut evals = 0;
    let mut best: Option<(f64, TransferFunction, StartKind)> = None;
    let mut consider = |p: &mut Problem, d1: f64, d0: f64, kind: StartKind, evals: &mut usize| {
        let Some(tf) = numerator_fit(p, d1, d0, &mut x1, &mut x2) else {
            return;
        };
        *evals += 2;
        if !p.eval(&to_logs(&tf), &mut r) {
            return;
        }
        let cost: f64 = r.iter().map(|v| v * v).sum();
        if best.as_ref().is_none_or(|b| cost < b.0) {
            best = Some((cost, tf, kind));
        }
    };
    if let Some((d1, d0)) = arx_denominator(p) {
        consider(p, d1, d0, StartKind::Arx, &mut evals);
    }
    let wmax = 0.5 * std::f64::consts::PI / p.h;
    let wmin = (0.5_f64).min(wmax / 100.0);
    let steps = 16;
    for i in 0..steps {
        let wn = wmin * (wmax / wmin).powf(i as f64 / (steps - 1) as f64);
        for zeta in [0.1, 0.2, 0.4, 0.7, 1.0, 1.5, 3.0, 10.0, 30.0] {
            consider(p, 2.0 * zeta * wn, wn * wn, StartKind::Grid, &mut evals);
        }
    }
    best.map(|(_, tf, kind)| (tf, kind, evals))
}

/// Discrete ARX(2, 2) by linear least squares on the window; its poles mapped to s.
fn arx_denominator(p: &Problem) -> Option<(f64, f64)> {
    let (lo, hi) = (p.lo.max(2), p.hi);
    if hi < lo + 8 {
        return None;
    }
    let m = hi - lo;
    let mut a = DMatrix::<f64>::zeros(m, 4);
    let mut b = DVector::<f64>::zeros(m);
    for (row, k) in (lo..hi).enumerate() {
        if p.excluded.get(k).copied().unwrap_or(false) {
            continue; // a zero row
        }
        a[(row, 0)] = -p.y[k - 1];
        a[(row, 1)] = -p.y[k - 2];
        a[(row, 2)] = p.u[k - 1];
        a[(row, 3)] = p.u[k - 2];
        b[row] = p.y[k];
    }
    let theta = a.svd(true, true).solve(&b, 1e-12).ok()?;
    let (a1, a2) = (theta[0], theta[1]);
    // z² + a1 z + a2 = 0.
    let disc = a1 * a1 - 4.0 * a2;
    let (s1, s2) = if disc >= 0.0 {
        let z1 = 0.5 * (-a1 + disc.sqrt());
        let z2 = 0.5 * (-a1 - disc.sqrt());
        if !(z1 > 0.0 && z1 < 1.0 && z2 > 0.0 && z2 < 1.0) {
            return None;
        }
        (
            Complex::new(z1.ln() / p.h, 0.0),
            Complex::new(z2.ln() / p.h, 0.0),
        )
    } else {
        let z = Complex::new(-0.5 * a1, 0.5 * (-disc).sqrt());
        if z.norm() >= 1.0 {
            return None;
        }
        let s = z.ln() / p.h;
        (s, s.conj())
    };
    let d1 = -(s1 + s2).re;
    let d0 = (s1 * s2).re;
    (d1 > 0.0 && d0 > 0.0 && d1.is_finite() && d0.is_finite()).then_some((d1, d0))
}

/// For a denominator, the numerator (K n_0, K) by linear least squares on the states.
fn numerator_fit(
    p: &Problem,
    d1: f64,
    d0: f64,
    x1: &mut [f64],
    x2: &mut [f64],
) -> Option<TransferFunction> {
    let probe = TransferFunction {
        k: 1.0,
        n0: 1.0,
        d1,
        d0,
    };
    let d = probe.discretize(p.h).ok()?;
    d.states_into(d0, &p.u[..p.hi], x1, x2);
    let mut n = Matrix2::zeros();
    let mut rhs = Vector2::zeros();
    for i in p.lo..p.hi {
        if p.excluded.get(i).copied().unwrap_or(false) {
            continue;
        }
        let v = Vector2::new(x1[i], x2[i]);
        n += v * v.transpose();
        rhs += v * p.y[i];
    }
    let c = n.lu().solve(&rhs)?;
    let (k, n0) = (c[1], c[0] / c[1]);
    let tf = TransferFunction { k, n0, d1, d0 };
    (k > 0.0 && n0 > 0.0 && tf.validate().is_ok()).then_some(tf)
}
