//! Identification of Eq. (7) from synthetic logs made by a known transfer function.

use flexslew::identify::{identify, IdentifySettings, ServoLog, TransferFunction, PAPER_HUB_TF};

/// A rest-to-rest quintic slew from `a` to `b` over [0, tm], then a hold, at 1 kHz to 1.2 s.
fn slew(a: f64, b: f64, tm: f64) -> (Vec<f64>, Vec<f64>) {
    let n = 1201;
    let t: Vec<f64> = (0..n).map(|i| i as f64 * 1e-3).collect();
    let u = t
        .iter()
        .map(|&t| {
            let s = (t / tm).min(1.0);
            a + (b - a) * s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)
        })
        .collect();
    (t, u)
}

/// Seeded standard normal deviates (xorshift64* and Box–Muller), no extra dependency.
fn normals(seed: u64, n: usize) -> Vec<f64> {
    let mut x = seed.max(1);
    let mut uniform = move || {
        x ^= x >> 12;
        x ^= x << 25;
        x ^= x >> 27;
        ((x.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    };
    (0..n)
        .map(|_| {
            let (u1, u2) = (uniform(), uniform());
            (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
        })
        .collect()
}

/// A servo operator like the default hub's PD loop: K_D/J (s + K_p/K_D)/(s² + ...);
/// complex poles.
const SERVO: TransferFunction = TransferFunction {
    k: 2.19,
    n0: 10.0,
    d1: 2.23,
    d0: 21.9,
};

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

fn assert_recovers(truth: TransferFunction, got: TransferFunction, tol: f64) {
    for (name, a, b) in [
        ("K", got.k, truth.k),
        ("n0", got.n0, truth.n0),
        ("d1", got.d1, truth.d1),
        ("d0", got.d0, truth.d0),
    ] {
        assert!(
            rel(a, b) < tol,
            "{name}: {a} vs {b} (tolerance {tol} relative)"
        );
    }
}

fn synthetic(truth: &TransferFunction, noise: Option<(u64, f64)>) -> ServoLog {
    let (t, u) = slew(-1.0212, 0.35, 0.9);
    let mut y = truth.simulate(1e-3, &u).unwrap();
    if let Some((seed, sigma)) = noise {
        for (yi, e) in y.iter_mut().zip(normals(seed, u.len())) {
            *yi += sigma * e;
        }
    }
    ServoLog::new(t, u, y, "synthetic").unwrap()
}

#[test]
fn recovers_a_servo_operator_from_noise_free_data() {
    let log = synthetic(&SERVO, None);
    let fit = identify(&log, &IdentifySettings::default()).unwrap();
    assert_recovers(SERVO, fit.tf, 1e-4);
    assert!(fit.r2 > 1.0 - 1e-12, "R² {}", fit.r2);
    assert!(fit.nrmse < 1e-8, "nrmse {}", fit.nrmse);
}

#[test]
fn recovers_the_papers_ill_conditioned_operator() {
    // Pole at −2079 against a zero at −2583: n0 and d1 strongly correlated.
    let log = synthetic(&PAPER_HUB_TF, None);
    let fit = identify(&log, &IdentifySettings::default()).unwrap();
    assert_recovers(PAPER_HUB_TF, fit.tf, 1e-4);
    let c = fit.correlation.expect("correlations");
    assert!(c[1][2].abs() > 0.9, "corr(n0, d1) = {}", c[1][2]);
}

#[test]
fn converges_from_a_far_start_and_inside_a_window() {
    let log = synthetic(&SERVO, None);
    let s = IdentifySettings {
        window: Some((0.2, 1.0)),
        start: Some(PAPER_HUB_TF),
        ..Default::default()
    };
    let fit = identify(&log, &s).unwrap();
    assert_recovers(SERVO, fit.tf, 1e-4);
    assert_eq!(fit.samples, 801);
    assert!((fit.window.0 - 0.2).abs() < 1e-12 && (fit.window.1 - 1.0).abs() < 1e-12);
}

/// White noise σ = 1 mrad (about one encoder count of 4096/rev) on a 1.37 rad slew.
/// Bound: every coefficient within 4 of its reported standard errors and within 1 %
/// (measured: at most 0.26 %, standard errors 0.04–0.12 %), the DC gain within 0.1 %,
/// and the RMS error within 5 % of σ (the fit absorbs noise only through 4 parameters).
#[test]
fn degrades_gracefully_with_noise() {
    let sigma = 1e-3;
    for seed in [1, 2, 3] {
        let log = synthetic(&SERVO, Some((seed, sigma)));
        let fit = identify(&log, &IdentifySettings::default()).unwrap();
        let sd = fit.relative_std.unwrap();
        for (i, (a, b)) in [
            (fit.tf.k, SERVO.k),
            (fit.tf.n0, SERVO.n0),
            (fit.tf.d1, SERVO.d1),
            (fit.tf.d0, SERVO.d0),
        ]
        .into_iter()
        .enumerate()
        {
            let e = rel(a, b);
            assert!(
                e < 4.0 * sd[i] && e < 0.01,
                "seed {seed}, parameter {i}: {e} vs σ {}",
                sd[i]
            );
        }
        assert!(rel(fit.dc_gain, SERVO.dc_gain()) < 1e-3, "{}", fit.dc_gain);
        assert!(rel(fit.rms_error, sigma) < 0.05, "rms {}", fit.rms_error);
    }
}

#[test]
fn bad_requests_are_errors() {
    let log = synthetic(&SERVO, None);
    let w = |a, b| IdentifySettings {
        window: Some((a, b)),
        ..Default::default()
    };
    let e = identify(&log, &w(0.5, 0.505)).unwrap_err().to_string();
    assert!(e.contains("6 samples") && e.contains("at least 10"), "{e}");
    let e = identify(&log, &w(2.0, 3.0)).unwrap_err().to_string();
    assert!(e.contains("not inside the log"), "{e}");
    // A window reaching past the log's end is not clipped to it.
    let e = identify(&log, &w(0.5, 3.0)).unwrap_err().to_string();
    assert!(
        e.contains("not inside the log") && e.contains("T1 ≤ 1.2 s"),
        "{e}"
    );
    let e = identify(&log, &w(0.8, 0.2)).unwrap_err().to_string();
    assert!(e.contains("T0 < T1"), "{e}");
    let flat = ServoLog::new(
        log.t.clone(),
        vec![0.3; log.len()],
        log.measured.clone(),
        "x",
    )
    .unwrap();
    let e = identify(&flat, &IdentifySettings::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("command does not move"), "{e}");
}

/// The paper's operator seen through a 4096-count encoder (quantization, ~0.44 mrad RMS):
/// the fast pole/zero pair (−2079, −2583) has no visible effect on a 0.9 s slew, so n0, d1
/// and d0 are not identifiable (reported: relative standard errors above 50 %, corr(n0, d1)
/// near 1), while what the data do determine, the DC gain and the slow pole (−2.153), is
/// recovered to 0.1 % and 2 %.
#[test]
fn reports_what_quantized_data_cannot_identify() {
    let (t, u) = slew(-1.0212, 0.35, 0.9);
    let q = 2.0 * std::f64::consts::PI / 4096.0;
    let y: Vec<f64> = PAPER_HUB_TF
        .simulate(1e-3, &u)
        .unwrap()
        .iter()
        .map(|v| (v / q).round() * q)
        .collect();
    let fit = identify(
        &ServoLog::new(t, u, y, "quantized").unwrap(),
        &IdentifySettings::default(),
    )
    .unwrap();
    assert!(
        rel(fit.dc_gain, PAPER_HUB_TF.dc_gain()) < 1e-3,
        "DC gain {}",
        fit.dc_gain
    );
    let slow = |tf: &TransferFunction| {
        tf.poles()
            .iter()
            .map(|p| p.re)
            .fold(f64::NEG_INFINITY, f64::max)
    };
    let (s_fit, s_true) = (
        fit.poles
            .iter()
            .map(|p| p.re)
            .fold(f64::NEG_INFINITY, f64::max),
        slow(&PAPER_HUB_TF),
    );
    assert!(rel(s_fit, s_true) < 0.02, "slow pole {s_fit} vs {s_true}");
    let sd = fit.relative_std.unwrap();
    assert!(
        sd[1] > 0.5 && sd[2] > 0.5 && sd[3] > 0.5,
        "relative std {sd:?}"
    );
    assert!(fit.r2 > 0.99999, "R² {}", fit.r2);
}

/// A log whose measured angle is the command itself has no dynamics: a named error, not a
/// fit that drifts towards infinite coefficients.
#[test]
fn exact_tracking_is_reported_as_no_dynamics() {
    let (t, u) = slew(-1.0212, 0.35, 0.9);
    let log = ServoLog::new(t, u.clone(), u, "tracking").unwrap();
    let e = identify(&log, &IdentifySettings::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("no servo dynamics"), "{e}");
}

/// Near-exact tracking (measured = command plus a 1e-7 rad ripple) pushes the fit towards
/// coefficients too fast for the sampling; the fit still ends within its budgets, with a
/// degenerate status (a coefficient on the search box), an operator close to the identity
/// in DC gain, and finite numbers.
#[test]
fn near_exact_tracking_ends_within_the_budgets() {
    let (t, u) = slew(-1.0212, 0.35, 0.9);
    let y: Vec<f64> = t
        .iter()
        .zip(&u)
        .map(|(t, u)| u + 1e-7 * (40.0 * t).sin())
        .collect();
    let log = ServoLog::new(t, u, y, "ripple").unwrap();
    let s = IdentifySettings::default();
    let fit = identify(&log, &s).unwrap();
    assert!(
        fit.evaluations <= s.lm.max_evaluations + 400,
        "{}",
        fit.evaluations
    );
    assert!(fit.iterations <= s.lm.max_iterations);
    assert!((fit.dc_gain - 1.0).abs() < 1e-3, "DC gain {}", fit.dc_gain);
    // The search box stops the coefficients at the sampling's limits (measured RMS error
    // 1.5e-6 rad): the fit is reported degenerate, not ok.
    assert!(fit.rms_error < 5e-6, "{}", fit.rms_error);
    assert!(
        matches!(fit.fit_status, flexslew::identify::FitStatus::Degenerate(_)),
        "{}",
        fit.fit_status
    );
}

/// A window of a few samples at the start of the slew (command barely moving) ends with a
/// status or an error, within the budgets.
#[test]
fn a_window_of_a_few_samples_ends() {
    let log = synthetic(&SERVO, Some((3, 1e-4)));
    for (a, b) in [(0.0, 0.05), (0.0, 0.02), (0.4, 0.45)] {
        let s = IdentifySettings {
            window: Some((a, b)),
            ..Default::default()
        };
        if let Ok(fit) = identify(&log, &s) {
            assert!(
                fit.evaluations <= s.lm.max_evaluations + 400,
                "{}",
                fit.evaluations
            );
            assert!(fit.rms_error.is_finite() && fit.r2.is_finite());
        }
    }
}
