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
//!   window), R² = 1 − SSE/SST (SST about the window mean of θ_m).

use super::lm::{self, LmSettings, LmStatus, Residuals};
use super::log::{ServoLog, MIN_SAMPLES};
use super::tf::{TransferFunction, PAPER_HUB_TF};
use crate::io::{check_range, fmt_num, OutOfRange};
use nalgebra::{Complex, DMatrix, DVector, Matrix2, SVector, Vector2};

/// Settings of [`identify`]; defaults documented per field.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct IdentifySettings {
    /// Fitting window [T_0, T_1], s (inclusive). Default `None`: the whole log.
    pub window: Option<(f64, f64)>,
    /// A start given by hand. Default `None`: the automatic start.
    pub start: Option<TransferFunction>,
    /// The Levenberg–Marquardt settings ([`LmSettings::default`]).
    pub lm: LmSettings,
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
    /// Relative standard errors of (K, n_0, d_1, d_0), assuming white measurement noise.
    pub relative_std: Option<[f64; 4]>,
    /// The window used, s.
    pub window: (f64, f64),
    /// Samples in the window.
    pub samples: usize,
    pub iterations: usize,
    /// Simulations of Eq. (8) run (start and Jacobians included).
    pub evaluations: usize,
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
            "window_s": [self.window.0, self.window.1],
            "samples": self.samples,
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
    lo: usize,
    hi: usize,
    h: f64,
    sim: Vec<f64>,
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
        let w = self.h.sqrt();
        for (i, ri) in r.iter_mut().enumerate() {
            *ri = w * (self.sim[self.lo + i] - self.y[self.lo + i]);
        }
        true
    }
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
    let range = ptp(&y[lo..hi]);
    if range == 0.0 {
        return Err(IdentifyError::Constant("measured angle"));
    }
    if (lo..hi).all(|i| (y[i] - u[i]).abs() <= 1e-12 * range) {
        return Err(IdentifyError::NoDynamics);
    }
    let mut p = Problem {
        u,
        y,
        lo,
        hi,
        h: log.dt,
        sim: vec![0.0; log.len()],
    };
    let (start, start_kind, start_evals) = match s.start {
        Some(tf) => (tf, StartKind::Given, 0),
        None => automatic_start(&mut p).ok_or(IdentifyError::NoStart)?,
    };
    let res = lm::minimize(&mut p, to_logs(&start), &s.lm).ok_or(IdentifyError::NoStart)?;
    let tf = from_logs(&res.x);
    p.simulate(&tf);
    let m = hi - lo;
    let sse: f64 = (lo..hi).map(|i| (p.sim[i] - y[i]).powi(2)).sum();
    let mean = y[lo..hi].iter().sum::<f64>() / m as f64;
    let sst: f64 = y[lo..hi].iter().map(|v| (v - mean).powi(2)).sum();
    let rms_error = (sse / m as f64).sqrt();
    let (correlation, relative_std) = match res.jtj.try_inverse() {
        Some(c) if (0..4).all(|i| c[(i, i)] > 0.0) => {
            let mut corr = [[0.0; 4]; 4];
            for (i, row) in corr.iter_mut().enumerate() {
                for (j, v) in row.iter_mut().enumerate() {
                    *v = c[(i, j)] / (c[(i, i)] * c[(j, j)]).sqrt();
                }
            }
            let s2 = 2.0 * res.cost / (m.saturating_sub(4).max(1)) as f64;
            let rel = [0, 1, 2, 3].map(|i| (s2 * c[(i, i)]).sqrt());
            (Some(corr), Some(rel))
        }
        _ => (None, None),
    };
    crate::io::check_named(
        "result",
        &[
            ("K", tf.k),
            ("n0", tf.n0),
            ("d1", tf.d1),
            ("d0", tf.d0),
            ("rms_error", rms_error),
            ("R²", 1.0 - sse / sst),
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
        nrmse: rms_error / range,
        r2: 1.0 - sse / sst,
        correlation,
        relative_std,
        window: (log.t[lo], log.t[hi - 1]),
        samples: m,
        iterations: res.iterations,
        evaluations: res.evaluations + start_evals,
        status: res.status,
        simulated: p.sim,
    })
}

/// Sample range [lo, hi) of the window.
fn window_indices(log: &ServoLog, w: Option<(f64, f64)>) -> Result<(usize, usize), IdentifyError> {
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
        let v = Vector2::new(x1[i], x2[i]);
        n += v * v.transpose();
        rhs += v * p.y[i];
    }
    let c = n.lu().solve(&rhs)?;
    let (k, n0) = (c[1], c[0] / c[1]);
    let tf = TransferFunction { k, n0, d1, d0 };
    (k > 0.0 && n0 > 0.0 && tf.validate().is_ok()).then_some(tf)
}
