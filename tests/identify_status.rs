//! Identification on logs of a known servo-driven joint (Eq. 4, 5 with a continuous PD law):
//! J θ̈ + B θ̇ + f(θ̇) = sat(K_p(θ_c − θ) + K_D(θ̇_c − θ̇)). Without friction and saturation
//! its operator is exactly Eq. (7) with K = K_D/J, n_0 = K_p/K_D, d_1 = (B + K_D)/J,
//! d_0 = K_p/J, which is the truth the fits are held to; friction, saturation, encoder
//! quantization and noise are the imperfections of a real log. And the statuses: a log
//! whose operator has no zero the sampling can show is degenerate, the paper's
//! near-cancelling pair is ill-conditioned, a good log is ok.

use flexslew::identify::{
    identify, FitStatus, IdentifySettings, ServoLog, TransferFunction, PAPER_HUB_TF,
};

/// The joint: inertia, viscous friction, PD gains (the default hub's, with the arm's
/// inertia lumped), Coulomb friction and the torque limit.
#[derive(Clone, Copy)]
struct Joint {
    j: f64,
    b: f64,
    kp: f64,
    kd: f64,
    coulomb: f64,
    tau_max: f64,
}

const HUB: Joint = Joint {
    j: 0.6,
    b: 0.05,
    kp: 30.0,
    kd: 3.0,
    coulomb: 0.0,
    tau_max: f64::INFINITY,
};

impl Joint {
    fn operator(&self) -> TransferFunction {
        TransferFunction {
            k: self.kd / self.j,
            n0: self.kp / self.kd,
            d1: (self.b + self.kd) / self.j,
            d0: self.kp / self.j,
        }
    }
}

/// Command: two rest-to-rest quintic slews (1.37 rad in 0.9 s, back 0.5 rad in 0.6 s),
/// holds between; (θ_c, θ̇_c) at t.
fn command(t: f64) -> (f64, f64) {
    let quintic = |t: f64, t0: f64, tm: f64, a: f64| {
        let s = ((t - t0) / tm).clamp(0.0, 1.0);
        let ds = if (0.0..1.0).contains(&s) {
            1.0 / tm
        } else {
            0.0
        };
        (
            a * s * s * s * (10.0 - 15.0 * s + 6.0 * s * s),
            a * 30.0 * s * s * (1.0 - s) * (1.0 - s) * ds,
        )
    };
    let (a, da) = quintic(t, 0.0, 0.9, 1.37);
    let (b, db) = quintic(t, 1.8, 0.6, -0.5);
    (-1.0 + a + b, da + db)
}

/// A 1 kHz log over [0, 3] s: θ_c, the encoder angle (quantized to `counts` per rev if
/// given, plus white noise σ), and the torque; RK4 with 20 sub-steps per sample.
fn joint_log(p: Joint, counts: Option<f64>, noise: f64, seed: u64) -> (ServoLog, Vec<f64>) {
    let (h, sub) = (1e-3, 20);
    let n = 3001;
    let torque = |t: f64, x: [f64; 2]| {
        let (c, dc) = command(t);
        (p.kp * (c - x[0]) + p.kd * (dc - x[1])).clamp(-p.tau_max, p.tau_max)
    };
    let f = |t: f64, x: [f64; 2]| {
        let fr = p.coulomb * (x[1] / 1e-3).tanh();
        [x[1], (torque(t, x) - p.b * x[1] - fr) / p.j]
    };
    let mut x = [command(0.0).0, 0.0];
    let normals = normals(seed, n);
    let (mut ts, mut us, mut ys, mut taus) = (vec![], vec![], vec![], vec![]);
    for (i, e) in normals.iter().enumerate() {
        let t = i as f64 * h;
        ts.push(t);
        us.push(command(t).0);
        let mut y = x[0];
        if let Some(c) = counts {
            let q = 2.0 * std::f64::consts::PI / c;
            y = (y / q).round() * q;
        }
        ys.push(y + noise * e);
        taus.push(torque(t, x));
        let dt = h / sub as f64;
        for k in 0..sub {
            let s = t + k as f64 * dt;
            let add = |x: [f64; 2], d: [f64; 2], a: f64| [x[0] + a * d[0], x[1] + a * d[1]];
            let k1 = f(s, x);
            let k2 = f(s + 0.5 * dt, add(x, k1, 0.5 * dt));
            let k3 = f(s + 0.5 * dt, add(x, k2, 0.5 * dt));
            let k4 = f(s + dt, add(x, k3, dt));
            x = [
                x[0] + dt / 6.0 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0]),
                x[1] + dt / 6.0 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1]),
            ];
        }
    }
    (ServoLog::new(ts, us, ys, "joint").unwrap(), taus)
}

/// Seeded standard normal deviates (xorshift64* and Box–Muller).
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

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// Largest relative error of the four coefficients.
fn worst(got: &TransferFunction, truth: &TransferFunction) -> f64 {
    [
        rel(got.k, truth.k),
        rel(got.n0, truth.n0),
        rel(got.d1, truth.d1),
        rel(got.d0, truth.d0),
    ]
    .into_iter()
    .fold(0.0, f64::max)
}

/// Encoder quantization (4096 counts/rev, 1.5 mrad) and white noise σ = 0.5 mrad: the
/// coefficients within 2 % (the command is sampled with a zero-order hold while the PD law
/// sees it continuously, a bias of order h·ω), the DC gain within 0.2 %, status ok, and
/// standard errors and a condition number reported.
#[test]
fn a_servo_joint_with_quantization_and_noise_is_recovered_and_ok() {
    let truth = HUB.operator();
    let (log, _) = joint_log(HUB, Some(4096.0), 5e-4, 7);
    let fit = identify(&log, &IdentifySettings::default()).unwrap();
    let w = worst(&fit.tf, &truth);
    assert!(
        w < 0.02,
        "worst coefficient error {w}: {:?} vs {truth:?}",
        fit.tf
    );
    assert!(
        rel(fit.dc_gain, truth.dc_gain()) < 2e-3,
        "DC {}",
        fit.dc_gain
    );
    assert_eq!(fit.fit_status, FitStatus::Ok, "{}", fit.fit_status);
    assert!(fit.condition_number.is_finite() && fit.condition_number > 1.0);
    let se = fit.std_error.unwrap();
    assert!(se.iter().all(|v| v.is_finite() && *v > 0.0), "{se:?}");
    assert!(fit.r2 > 0.9999, "R² {}", fit.r2);
    let j = fit.to_json();
    assert_eq!(j["fit_status"]["status"], "ok");
    assert!(j["condition_number"].as_f64().unwrap() > 1.0);
    assert_eq!(j["std_error"].as_array().unwrap().len(), 4);
}

/// Coulomb friction 0.15 N·m (the default hub's): the linear fit still recovers the loop
/// within 10 % and stays ok; the friction shows as a small misfit, not a failure.
#[test]
fn coulomb_friction_biases_the_fit_boundedly() {
    let joint = Joint {
        coulomb: 0.15,
        ..HUB
    };
    let truth = joint.operator();
    let (log, _) = joint_log(joint, Some(4096.0), 0.0, 1);
    let fit = identify(&log, &IdentifySettings::default()).unwrap();
    let w = worst(&fit.tf, &truth);
    assert!(
        w < 0.10,
        "worst coefficient error {w}: {:?} vs {truth:?}",
        fit.tf
    );
    assert!(fit.r2 > 0.999, "R² {}", fit.r2);
    assert!(fit.fit_status.is_ok(), "{}", fit.fit_status);
}

/// Saturation episodes (torque limit 85 % of the peak the slews ask): fitting through them
/// biases the operator; leaving the saturated samples (and 0.2 s after each episode) out of
/// the integral brings it back within 10 %, closer than without.
#[test]
fn saturated_samples_are_left_out_of_the_fit() {
    let (_, free) = joint_log(HUB, None, 0.0, 1);
    let peak = free.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let joint = Joint {
        tau_max: 0.85 * peak,
        ..HUB
    };
    let truth = joint.operator();
    let (mut log, tau) = joint_log(joint, Some(4096.0), 0.0, 1);
    let all = identify(&log, &IdentifySettings::default()).unwrap();
    log.exclude_saturated(&tau, joint.tau_max * (1.0 - 1e-9), 0.2);
    let n = log.excluded_count();
    assert!(n > 100 && n < 2000, "{n} excluded");
    let fit = identify(&log, &IdentifySettings::default()).unwrap();
    assert_eq!(fit.excluded, n);
    assert_eq!(fit.samples + n, log.len());
    let (w_all, w) = (worst(&all.tf, &truth), worst(&fit.tf, &truth));
    eprintln!("saturation: {n} excluded; worst error with exclusion {w}, without {w_all}");
    assert!(w < 0.10 && w < w_all, "with exclusion {w}, without {w_all}");
}

/// An operator without a zero the 1 kHz sampling can show (n_0 = 10⁵ rad/s, beyond the
/// Nyquist rate π/h = 3142 rad/s): n_0 ends on its bound and the fit is degenerate, named.
#[test]
fn a_zero_beyond_the_sampling_is_degenerate() {
    let truth = TransferFunction {
        k: 50.0 / 1e5,
        n0: 1e5,
        d1: 5.0,
        d0: 50.0,
    };
    let t: Vec<f64> = (0..2001).map(|i| i as f64 * 1e-3).collect();
    let u: Vec<f64> = t.iter().map(|&t| command(t).0).collect();
    let y = truth.simulate(1e-3, &u).unwrap();
    let fit = identify(
        &ServoLog::new(t, u, y, "no zero").unwrap(),
        &IdentifySettings::default(),
    )
    .unwrap();
    assert!(
        matches!(fit.fit_status, FitStatus::Degenerate(_)),
        "{}",
        fit.fit_status
    );
    assert!(fit.fit_status.reason().contains("n0"), "{}", fit.fit_status);
    let (lo, hi) = fit.bounds[1];
    assert!(fit.tf.n0 <= hi * (1.0 + 1e-9) && fit.tf.n0 >= lo);
    // The DC gain, which the data do hold, is still right.
    assert!(rel(fit.dc_gain, 1.0) < 1e-3, "{}", fit.dc_gain);
    assert_eq!(fit.to_json()["fit_status"]["status"], "degenerate");
}

/// The paper's near-cancelling pair (pole −2079, zero −2583) on a noisy log: the fit is
/// reported ill-conditioned or degenerate, never ok, with the reason; the default
/// threshold says ill-conditioned above a condition number of 1e4.
#[test]
fn the_papers_near_cancelling_pair_is_not_ok() {
    let t: Vec<f64> = (0..2001).map(|i| i as f64 * 1e-3).collect();
    let u: Vec<f64> = t.iter().map(|&t| command(t).0).collect();
    let mut y = PAPER_HUB_TF.simulate(1e-3, &u).unwrap();
    for (v, e) in y.iter_mut().zip(normals(3, 2001)) {
        *v += 5e-4 * e;
    }
    let fit = identify(
        &ServoLog::new(t, u, y, "paper").unwrap(),
        &IdentifySettings::default(),
    )
    .unwrap();
    assert!(!fit.fit_status.is_ok(), "{}", fit.fit_status);
    assert!(!fit.fit_status.reason().is_empty());
    assert!(fit.condition_number > 1e4, "{}", fit.condition_number);
}

/// The correlation matrix is symmetric with a unit diagonal.
#[test]
fn the_correlation_matrix_is_symmetric() {
    let (log, _) = joint_log(HUB, None, 1e-4, 2);
    let fit = identify(&log, &IdentifySettings::default()).unwrap();
    let c = fit.correlation.unwrap();
    for (i, row) in c.iter().enumerate() {
        assert_eq!(row[i], 1.0);
        for (j, v) in row.iter().enumerate() {
            assert_eq!(*v, c[j][i]);
            assert!(v.abs() <= 1.0 + 1e-12);
        }
    }
}

/// A bad threshold is refused with its name.
#[test]
fn bad_thresholds_are_named() {
    let (log, _) = joint_log(HUB, None, 0.0, 1);
    for (field, s) in [
        (
            "max_condition",
            IdentifySettings {
                max_condition: 0.5,
                ..Default::default()
            },
        ),
        (
            "max_relative_std",
            IdentifySettings {
                max_relative_std: f64::NAN,
                ..Default::default()
            },
        ),
        (
            "min_r2",
            IdentifySettings {
                min_r2: 2.0,
                ..Default::default()
            },
        ),
    ] {
        let e = identify(&log, &s).unwrap_err().to_string();
        assert!(e.contains(field), "{field}: {e}");
    }
}
