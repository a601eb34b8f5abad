//! Eq. (7) with the planned joint torque as a second, measured input:
//!
//! θ_m = [K (s + n_0) θ_c − g τ] / (s² + d_1 s + d_0),
//!
//! τ the joint torque of the plan (the torque the arm asks of the motor when it follows the
//! plan). A servo-driven joint turns a rotor against the arm: its motion answers both the
//! command and the arm's load, and the load changes with the motion. An operator from θ_c
//! alone absorbs that load into its coefficients, which then describe one run and not the
//! next (the paper: the method is "trajectory dependant"). With the load as an input, the
//! same structure as Eq. (7) (one denominator, the command's numerator) holds for every run
//! that follows the plan closely, since the arm's load is then the planned torque. The
//! inverse is θ_c = G⁻¹ θ_d + (g/K) τ/(s + n_0) ([`crate::precompensate`]).
//!
//! Fit: x = ln(K, n_0, d_1, d_0, g), as in [`super::fit`] (every coefficient positive, a
//! stable denominator and a left-half-plane zero by construction; the load's sign is the
//! physical one: a torque delivered to the arm holds the joint back), Levenberg–Marquardt
//! in a box, output error on the window minus the excluded samples, the same quality
//! figures and [`FitStatus`]. The start: for each denominator of the single-input fit and of
//! a grid, the numerator and the load gain (K n_0, K, g) by linear least squares.

use super::fit::{
    classify, output_error, project_box, quality, search_box, FitStatus, IdentifyError,
    IdentifySettings,
};
use super::lm::{self, LmStatus, Residuals};
use super::log::{ServoLog, MIN_SAMPLES};
use super::tf::TransferFunction;
use nalgebra::{Matrix3, SVector, Vector2, Vector3};

/// Eq. (7) with a load input: the command operator `tf` and the load gain `g`
/// (rad s⁻² per N·m; the inverse of the inertia the joint's servo turns, for a rigid rotor).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct LoadOperator {
    pub tf: TransferFunction,
    pub g: f64,
}

impl LoadOperator {
    /// θ_m for the command `u` and the load `tau` held over each step `h` (zero-order
    /// hold, exact), from the steady state at (u_0, τ_0).
    pub fn simulate(&self, h: f64, u: &[f64], tau: &[f64]) -> Result<Vec<f64>, super::TfError> {
        let mut y = vec![0.0; u.len()];
        let d = self.tf.discretize(h)?;
        simulate_into(&d, self.tf.d0, self.g, u, tau, &mut y);
        Ok(y)
    }
}

fn simulate_into(d: &super::Discrete, d0: f64, g: f64, u: &[f64], tau: &[f64], y: &mut [f64]) {
    let (Some(&u0), Some(&t0)) = (u.first(), tau.first()) else {
        return;
    };
    let mut x = Vector2::new(u0 / d0, 0.0);
    let mut z = Vector2::new(t0 / d0, 0.0);
    for k in 0..y.len() {
        y[k] = d.c.dot(&x) - g * z[0];
        x = d.ad * x + d.bd * u[k];
        z = d.ad * z + d.bd * tau[k];
    }
}

/// An identified [`LoadOperator`] and how well it fits.
#[derive(Debug, Clone, PartialEq)]
pub struct LoadFit {
    pub operator: LoadOperator,
    /// The start of the Levenberg–Marquardt iteration.
    pub start: LoadOperator,
    /// RMS of θ̃_m − θ_m over the window, rad.
    pub rms_error: f64,
    /// RMS error / peak-to-peak of θ_m over the window.
    pub nrmse: f64,
    /// 1 − SSE/SST over the window.
    pub r2: f64,
    /// Correlation matrix of (K, n_0, d_1, d_0, g); `None` if the Gauss–Newton matrix is
    /// singular.
    pub correlation: Option<[[f64; 5]; 5]>,
    /// Relative standard errors of (K, n_0, d_1, d_0, g), white measurement noise assumed.
    pub relative_std: Option<[f64; 5]>,
    /// Condition number of the Jacobian in the logarithms of the coefficients.
    pub condition_number: f64,
    pub fit_status: FitStatus,
    /// The search box of (K, n_0, d_1, d_0, g).
    pub bounds: [(f64, f64); 5],
    /// The window used, s, and the samples of it integrated and left out.
    pub window: (f64, f64),
    pub samples: usize,
    pub excluded: usize,
    pub iterations: usize,
    pub evaluations: usize,
    pub status: LmStatus,
    /// θ̃_m over the whole log.
    pub simulated: Vec<f64>,
}

impl LoadFit {
    /// One JSON object: coefficients, poles, zero, DC gain, quality and status.
    pub fn to_json(&self) -> serde_json::Value {
        let tf = &self.operator.tf;
        let p = tf.poles();
        serde_json::json!({
            "model": "theta_m = [K (s + n0) theta_c - g tau] / (s^2 + d1 s + d0), tau the planned joint torque",
            "tf": tf,
            "g": self.operator.g,
            "poles": [{"re": p[0].re, "im": p[0].im}, {"re": p[1].re, "im": p[1].im}],
            "zero": tf.zero(),
            "dc_gain": tf.dc_gain(),
            "rms_error_rad": self.rms_error,
            "nrmse": self.nrmse,
            "r2": self.r2,
            "parameters": ["K", "n0", "d1", "d0", "g"],
            "correlation": self.correlation,
            "relative_std": self.relative_std,
            "condition_number": self.condition_number.is_finite().then_some(self.condition_number),
            "fit_status": self.fit_status,
            "bounds": self.bounds.iter().map(|b| [b.0, b.1]).collect::<Vec<_>>(),
            "window_s": [self.window.0, self.window.1],
            "samples": self.samples,
            "excluded_samples": self.excluded,
            "iterations": self.iterations,
            "evaluations": self.evaluations,
            "status": self.status,
        })
    }
}

/// The names of the parameters, in the order of the parameter vector.
const NAMES: [&str; 5] = ["K", "n0", "d1", "d0", "g"];

/// The search box of (K, n_0, d_1, d_0, g): [`search_box`] for the first four; for g,
/// ω_lo²/10⁶ to 10³ ω_hi² per N·m (any inertia from 10⁶ times a slow loop's to a
/// thousandth of one at the Nyquist rate, for a stiffness of 1 N·m/rad).
pub fn load_search_box(h: f64, span: f64) -> [(f64, f64); 5] {
    let b = search_box(h, span);
    let (lo, hi) = (b[1].0, b[1].1);
    [b[0], b[1], b[2], b[3], (lo * lo / 1e6, 1e3 * hi * hi)]
}

struct Problem<'a> {
    u: &'a [f64],
    tau: &'a [f64],
    y: &'a [f64],
    excluded: &'a [bool],
    lo: usize,
    hi: usize,
    h: f64,
    sim: Vec<f64>,
    lower: SVector<f64, 5>,
    upper: SVector<f64, 5>,
}

fn from_logs(x: &SVector<f64, 5>) -> LoadOperator {
    LoadOperator {
        tf: TransferFunction {
            k: x[0].exp(),
            n0: x[1].exp(),
            d1: x[2].exp(),
            d0: x[3].exp(),
        },
        g: x[4].exp(),
    }
}

fn to_logs(op: &LoadOperator) -> SVector<f64, 5> {
    let tf = &op.tf;
    SVector::<f64, 5>::new(tf.k.ln(), tf.n0.ln(), tf.d1.ln(), tf.d0.ln(), op.g.ln())
}

impl Problem<'_> {
    fn simulate(&mut self, op: &LoadOperator) -> bool {
        let Ok(d) = op.tf.discretize(self.h) else {
            return false;
        };
        let hi = self.hi;
        simulate_into(
            &d,
            op.tf.d0,
            op.g,
            &self.u[..hi],
            &self.tau[..hi],
            &mut self.sim[..hi],
        );
        self.sim[..hi].iter().all(|v| v.is_finite())
    }
}

impl Residuals<5> for Problem<'_> {
    fn count(&self) -> usize {
        self.hi - self.lo
    }
    fn eval(&mut self, x: &SVector<f64, 5>, r: &mut [f64]) -> bool {
        if !self.simulate(&from_logs(x)) {
            return false;
        }
        output_error(self.h, self.lo, &self.sim, self.y, self.excluded, r);
        true
    }
    fn project(&self, x: &mut SVector<f64, 5>) {
        project_box(x, &self.lower, &self.upper);
    }
}

/// Identify a [`LoadOperator`] from a log and the load `tau` (one value per sample of the
/// log: the planned joint torque, 0 after the plan ends). The window and the excluded
/// samples are used as by [`super::identify`]; `s.start`, if given, is the command
/// operator's start.
pub fn identify_with_load(
    log: &ServoLog,
    tau: &[f64],
    s: &IdentifySettings,
) -> Result<LoadFit, IdentifyError> {
    s.validate().map_err(IdentifyError::Setting)?;
    if tau.len() != log.len() {
        return Err(IdentifyError::Window {
            t0: log.t[0],
            t1: log.t[log.len() - 1],
            message: format!(
                "the load has {} samples, the log {}; one load value per log sample is needed",
                tau.len(),
                log.len()
            ),
        });
    }
    if let Some(i) = tau.iter().position(|v| !v.is_finite()) {
        return Err(IdentifyError::Window {
            t0: log.t[0],
            t1: log.t[log.len() - 1],
            message: format!("load sample {i} is {}: a finite torque is needed", tau[i]),
        });
    }
    // The single-input fit first: its checks (window, a moving command, dynamics) and its
    // denominator as a start.
    let single = super::identify(log, s)?;
    let (lo, hi) = super::fit::window_indices(log, s.window)?;
    let used: Vec<usize> = (lo..hi).filter(|&i| !log.is_excluded(i)).collect();
    if used.len() < MIN_SAMPLES {
        return Err(IdentifyError::TooFew(used.len()));
    }
    let bounds = load_search_box(log.dt, log.t[hi - 1] - log.t[0]);
    let mut p = Problem {
        u: &log.command,
        tau,
        y: &log.measured,
        excluded: &log.excluded,
        lo,
        hi,
        h: log.dt,
        sim: vec![0.0; log.len()],
        lower: SVector::<f64, 5>::from_fn(|j, _| bounds[j].0.ln()),
        upper: SVector::<f64, 5>::from_fn(|j, _| bounds[j].1.ln()),
    };
    let (start, start_evals) = start(&mut p, &single.tf, bounds[4].0);
    let mut x0 = to_logs(&start);
    p.project(&mut x0);
    let res = lm::minimize(&mut p, x0, &s.lm).ok_or(IdentifyError::NoStart)?;
    let op = from_logs(&res.x);
    p.simulate(&op);
    let q = quality(&p.sim, log.measured.as_slice(), &used);
    let jtj = 0.5 * (res.jtj + res.jtj.transpose());
    let (condition_number, correlation, relative_std) =
        super::fit::covariance(&jtj, res.cost, used.len());
    let tf = &op.tf;
    let coefs = [tf.k, tf.n0, tf.d1, tf.d0, op.g];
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
        q.r2,
    );
    crate::io::check_named(
        "result",
        &[
            ("K", tf.k),
            ("n0", tf.n0),
            ("d1", tf.d1),
            ("d0", tf.d0),
            ("g", op.g),
            ("rms_error", q.rms),
            ("R²", q.r2),
        ],
    )
    .map_err(IdentifyError::Output)?;
    Ok(LoadFit {
        operator: op,
        start,
        rms_error: q.rms,
        nrmse: q.nrmse,
        r2: q.r2,
        correlation,
        relative_std,
        condition_number,
        fit_status,
        bounds,
        window: (log.t[lo], log.t[hi - 1]),
        samples: used.len(),
        excluded: (hi - lo) - used.len(),
        iterations: res.iterations,
        evaluations: res.evaluations + start_evals + single.evaluations,
        status: res.status,
        simulated: p.sim,
    })
}

/// The start: the lowest-cost (K n_0, K, g) by linear least squares over the single-input
/// fit's denominator and a grid of denominators; g kept at least ten times `g_min`.
fn start(p: &mut Problem, single: &TransferFunction, g_min: f64) -> (LoadOperator, usize) {
    let n = p.hi;
    let (mut x1, mut x2, mut z1) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    let mut scratch = vec![0.0; n];
    let mut r = vec![0.0; p.hi - p.lo];
    let mut evals = 0;
    let mut best = (
        f64::INFINITY,
        LoadOperator {
            tf: *single,
            g: 10.0 * g_min,
        },
    );
    let mut dens = vec![(single.d1, single.d0)];
    let wmax = 0.5 * std::f64::consts::PI / p.h;
    let wmin = (0.5_f64).min(wmax / 100.0);
    for i in 0..16 {
        let wn = wmin * (wmax / wmin).powf(i as f64 / 15.0);
        for zeta in [0.2, 0.7, 1.0, 3.0, 10.0, 30.0] {
            dens.push((2.0 * zeta * wn, wn * wn));
        }
    }
    for (d1, d0) in dens {
        let probe = TransferFunction {
            k: 1.0,
            n0: 1.0,
            d1,
            d0,
        };
        let Ok(d) = probe.discretize(p.h) else {
            continue;
        };
        d.states_into(d0, &p.u[..n], &mut x1, &mut x2);
        d.states_into(d0, &p.tau[..n], &mut z1, &mut scratch);
        let mut m = Matrix3::zeros();
        let mut rhs = Vector3::zeros();
        for i in p.lo..p.hi {
            if p.excluded.get(i).copied().unwrap_or(false) {
                continue;
            }
            let v = Vector3::new(x1[i], x2[i], -z1[i]);
            m += v * v.transpose();
            rhs += v * p.y[i];
        }
        let Some(c) = m.lu().solve(&rhs) else {
            continue;
        };
        let (k, n0) = (c[1], c[0] / c[1]);
        if !(k > 0.0 && n0 > 0.0) {
            continue;
        }
        let op = LoadOperator {
            tf: TransferFunction { k, n0, d1, d0 },
            g: c[2].max(10.0 * g_min),
        };
        if op.tf.validate().is_err() {
            continue;
        }
        evals += 3;
        let mut x = to_logs(&op);
        p.project(&mut x);
        if !p.eval(&x, &mut r) {
            continue;
        }
        let cost: f64 = r.iter().map(|v| v * v).sum();
        if cost < best.0 {
            best = (cost, from_logs(&x));
        }
    }
    (best.1, evals)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A known operator with a load: the command a ramp and hold, the load a torque pulse
    /// pair (the arm's reaction to an acceleration and a deceleration).
    fn case(tau_scale: f64) -> (ServoLog, Vec<f64>, LoadOperator) {
        let h = 1e-3;
        let truth = LoadOperator {
            tf: TransferFunction {
                k: 1000.0 / 3.0,
                n0: 10.0,
                d1: 1000.0 / 3.0 + 5.0,
                d0: 10000.0 / 3.0,
            },
            g: 1.0 / 3.0 * 1000.0 / 1000.0 * 100.0,
        };
        let n = 2500;
        let t: Vec<f64> = (0..n).map(|i| i as f64 * h).collect();
        let u: Vec<f64> = t.iter().map(|&t| (t / 0.9).min(1.0)).collect();
        let tau: Vec<f64> = t
            .iter()
            .map(|&t| {
                let bump = |c: f64| (-((t - c) / 0.08f64).powi(2)).exp();
                tau_scale * (bump(0.3) - bump(0.7))
            })
            .collect();
        let mut y = truth.simulate(h, &u, &tau).unwrap();
        // Encoder quantization (4096 counts/rev) and 0.5 mrad pseudo-random noise.
        let q = 2.0 * std::f64::consts::PI / 4096.0;
        let mut seed = 12345u64;
        for v in &mut y {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let r = ((seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 2.0 * 3f64.sqrt();
            *v = ((*v + 5e-4 * r) / q).round() * q;
        }
        (ServoLog::new(t, u, y, "synthetic").unwrap(), tau, truth)
    }

    #[test]
    fn a_known_operator_with_a_load_is_recovered_from_a_quantized_noisy_log() {
        let (log, tau, truth) = case(3.0);
        let fit = identify_with_load(&log, &tau, &IdentifySettings::default()).unwrap();
        let (a, b) = (&fit.operator, &truth);
        let pairs = [
            (a.tf.k, b.tf.k),
            (a.tf.n0, b.tf.n0),
            (a.tf.d1, b.tf.d1),
            (a.tf.d0, b.tf.d0),
            (a.g, b.g),
        ];
        for (i, (x, y)) in pairs.iter().enumerate() {
            assert!((x / y - 1.0).abs() < 0.05, "{}: {x} vs {y}", NAMES[i]);
        }
        assert!(fit.r2 > 0.999, "R² {}", fit.r2);
        // The load's part of the motion is what the single-input fit cannot explain.
        let single = crate::identify::identify(&log, &IdentifySettings::default()).unwrap();
        assert!(
            fit.rms_error < 0.5 * single.rms_error,
            "{} vs {}",
            fit.rms_error,
            single.rms_error
        );
    }

    #[test]
    fn a_log_without_a_load_leaves_g_undetermined_and_says_so() {
        let (log, tau, _) = case(0.0);
        let fit = identify_with_load(&log, &tau, &IdentifySettings::default());
        // τ = 0: nothing to identify g from; the start's linear least squares is singular
        // in g, and the fit ends with g on its lower bound or undetermined.
        let fit = fit.unwrap();
        assert!(!fit.fit_status.is_ok(), "{}", fit.fit_status);
        let bad = identify_with_load(&log, &tau[1..], &IdentifySettings::default());
        assert!(bad
            .unwrap_err()
            .to_string()
            .contains("one load value per log sample"));
    }
}
