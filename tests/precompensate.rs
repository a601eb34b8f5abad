//! Precompensation: the hub inverse against the forward operator, the
//! elbow window, blending and Eq. (9).

use flexslew::identify::{TransferFunction, PAPER_HUB_TF};
use flexslew::precompensate::{
    precompensate, ElbowMethod, HubMethod, PrecompSettings, Versine, PAPER_VERSINE,
};
use flexslew::trajectory::{Trajectory, TrajectorySample};

const SERVO: TransferFunction = TransferFunction {
    k: 2.19,
    n0: 10.0,
    d1: 2.23,
    d0: 21.9,
};

/// C³ rest-to-rest polynomial s⁴(35 − 84s + 70s² − 20s³) from a to b over [0, tm]:
/// value, first and second time derivatives.
fn septic(a: f64, b: f64, tm: f64, t: f64) -> (f64, f64, f64) {
    let s = (t / tm).clamp(0.0, 1.0);
    let p = s.powi(4) * (35.0 - 84.0 * s + 70.0 * s * s - 20.0 * s.powi(3));
    let dp = 140.0 * s.powi(3) * (1.0 - s).powi(3);
    let ddp = 420.0 * s * s * (1.0 - s).powi(2) * (1.0 - 2.0 * s);
    let d = b - a;
    if t >= tm {
        return (b, 0.0, 0.0);
    }
    (a + d * p, d * dp / tm, d * ddp / (tm * tm))
}

/// A 1 kHz trajectory: hub slews −1.0212 → 0.35 rad over 0.885 s; the elbow rises and
/// returns (a C³ bump, 0.25 rad); τ_2 a sin² pulse on [0.6, 0.8] s; to t = 1.0 s.
fn trajectory() -> Trajectory {
    let samples = (0..=1000)
        .map(|i| {
            let t = i as f64 * 1e-3;
            let (q1, q1dot, q1ddot) = septic(-1.0212, 0.35, 0.885, t);
            let (p, dp, ddp) = if t < 0.44 {
                septic(0.0, 1.0, 0.44, t)
            } else {
                septic(1.0, 0.0, 0.445, t - 0.44)
            };
            let (q2, q2dot, q2ddot) = (0.9918 + 0.25 * p, 0.25 * dp, 0.25 * ddp);
            let x = ((t - 0.6) / 0.2).clamp(0.0, 1.0);
            let tau2 = 1.5 * (std::f64::consts::PI * x).sin().powi(2);
            TrajectorySample {
                t,
                tau1: 0.0,
                tau2,
                q1,
                q2,
                q1dot,
                q2dot,
                q1ddot,
                q2ddot,
                tip_x: 0.8,
                tip_y: 0.0,
            }
        })
        .collect();
    Trajectory { samples }
}

fn optimal_elbow() -> ElbowMethod {
    ElbowMethod::Optimal
}

/// G applied to G⁻¹θ_d returns θ_d to 1e-6 of the motion (1.37 rad), for the servo-like
/// operator and for the paper's fast pole/zero pair. G is applied with the 2-state
/// realization to the command's cubic Hermite interpolant of (θ_c, θ̇_c), an operator
/// independent of the 1-state inverse filter.
#[test]
fn forward_of_inverse_returns_the_desired_history() {
    let tr = trajectory();
    for tf in [SERVO, PAPER_HUB_TF] {
        let p = precompensate(
            &tr,
            &HubMethod::Inverse(tf),
            &optimal_elbow(),
            &PrecompSettings::default(),
        )
        .unwrap();
        let c = &p.commands.samples;
        let qc: Vec<f64> = c.iter().map(|s| s.q1c).collect();
        let qcd: Vec<f64> = c.iter().map(|s| s.q1cdot).collect();
        let y = tf.simulate_hermite(1e-3, &qc, &qcd).unwrap();
        let motion = 0.35 + 1.0212;
        let mut worst = 0.0_f64;
        for (i, yi) in y.iter().enumerate() {
            let want = if i < tr.samples.len() {
                tr.samples[i].q1
            } else {
                0.35
            };
            worst = worst.max((yi - want).abs());
        }
        assert!(
            worst < 1e-6 * motion,
            "{tf:?}: max |G G⁻¹θ_d − θ_d| = {worst:e} rad"
        );
        // The tail settles the command to θ_d,end / G(0).
        let last = c.last().unwrap();
        assert!(
            (last.q1c - 0.35 / tf.dc_gain()).abs() <= 1e-6 * motion * 1.01,
            "{}",
            last.q1c
        );
        // Steady-state start.
        assert!((c[0].q1c - (-1.0212) / tf.dc_gain()).abs() < 1e-12 && c[0].q1cdot.abs() < 1e-9);
    }
}

/// θ̇_c is the exact derivative of θ_c: fourth-order central differences agree within
/// their truncation error, h⁴/30 · max|θ_c⁽⁵⁾| (up to ~3e-5 rad/s for these ramps), except
/// where a stencil straddles a jump of θ_c⁽³⁾ (the ends of the C² blend ramps, the C³
/// trajectory's end at 0.885 s), where the difference is only O(h² · jump): the hub's
/// θ_c⁽³⁾ jumps by θ_d⁽⁴⁾/K ≈ 850 rad/s³ there, hence 5e-3.
#[test]
fn command_rates_are_the_derivatives_of_the_commands() {
    let tr = trajectory();
    let v = Versine {
        k2: 0.02,
        omega: 5.0,
        t0: 0.25,
    };
    for elbow in [ElbowMethod::Versine(v), ElbowMethod::WindowInverse(SERVO)] {
        let s = PrecompSettings::default();
        let p = precompensate(&tr, &HubMethod::Inverse(SERVO), &elbow, &s).unwrap();
        let (ta, tb) = p.elbow_window.unwrap();
        let knots = [ta - s.blend_s, ta, tb, tb + s.blend_s, 0.44, 0.885];
        let c = &p.commands.samples;
        let fd = |f: &dyn Fn(usize) -> f64, i: usize| {
            (-f(i + 2) + 8.0 * f(i + 1) - 8.0 * f(i - 1) + f(i - 2)) / 12e-3
        };
        let (mut smooth, mut at_knots) = (0.0_f64, 0.0_f64);
        for i in 2..c.len() - 2 {
            let e1 = (fd(&|j| c[j].q1c, i) - c[i].q1cdot).abs();
            let e2 = (fd(&|j| c[j].q2c, i) - c[i].q2cdot).abs();
            if knots.iter().any(|k| (c[i].t - k).abs() < 2.5e-3) {
                at_knots = at_knots.max(e1.max(e2));
            } else {
                smooth = smooth.max(e1.max(e2));
            }
        }
        assert!(smooth < 5e-5, "{elbow:?}: rate mismatch {smooth:e} rad/s");
        assert!(
            at_knots < 5e-3,
            "{elbow:?}: rate mismatch at knots {at_knots:e} rad/s"
        );
    }
}

/// The window from the sin² pulse: |τ_2| ≥ 0.1 max where sin(πx) ≥ √0.1.
#[test]
fn elbow_window_and_versine_follow_the_definitions() {
    let tr = trajectory();
    let s = PrecompSettings::default();
    let p = precompensate(
        &tr,
        &HubMethod::Optimal,
        &ElbowMethod::Versine(PAPER_VERSINE),
        &s,
    )
    .unwrap();
    let x = (0.1_f64).sqrt().asin() / std::f64::consts::PI;
    let (ta, tb) = p.elbow_window.unwrap();
    assert!(
        (ta - (0.6 + 0.2 * x)).abs() <= 1e-3 && (tb - (0.8 - 0.2 * x)).abs() <= 1e-3,
        "{ta} {tb}"
    );
    for (c, d) in p.commands.samples.iter().zip(&tr.samples) {
        let t = d.t;
        assert_eq!(c.q1c, d.q1);
        if t < ta - s.blend_s || t > tb + s.blend_s {
            assert_eq!((c.q2c, c.q2cdot), (d.q2, d.q2dot), "t = {t}");
        } else if t >= ta && t <= tb {
            let g = 0.006 * (1.0 - (5.0 * (t - 0.25)).cos());
            assert!((c.q2c - d.q2 * (1.0 + g)).abs() < 1e-15, "t = {t}");
        }
    }
    // No step: consecutive commands differ by no more than the rate allows.
    let c = &p.commands.samples;
    let jump = c
        .windows(2)
        .map(|w| (w[1].q2c - w[0].q2c).abs())
        .fold(0.0, f64::max);
    let rate = c.iter().map(|s| s.q2cdot.abs()).fold(0.0, f64::max);
    assert!(jump <= 1.01 * rate * 1e-3, "jump {jump} vs rate {rate}");
    // A higher threshold narrows the window; no torque above it: no window.
    let s2 = PrecompSettings {
        elbow_threshold: 0.9,
        ..s
    };
    let (a2, b2) = precompensate(
        &tr,
        &HubMethod::Optimal,
        &ElbowMethod::Versine(PAPER_VERSINE),
        &s2,
    )
    .unwrap()
    .elbow_window
    .unwrap();
    assert!(a2 > ta && b2 < tb);
    let s3 = PrecompSettings {
        tau2_max: Some(100.0),
        ..s
    };
    let p3 = precompensate(
        &tr,
        &HubMethod::Optimal,
        &ElbowMethod::Versine(PAPER_VERSINE),
        &s3,
    )
    .unwrap();
    assert!(p3.elbow_window.is_none());
    assert!(p3
        .commands
        .samples
        .iter()
        .zip(&tr.samples)
        .all(|(c, d)| c.q2c == d.q2));
}

#[test]
fn bad_inputs_are_errors() {
    let mut tr = trajectory();
    let e = precompensate(
        &tr,
        &HubMethod::Inverse(TransferFunction { n0: -3.0, ..SERVO }),
        &optimal_elbow(),
        &PrecompSettings::default(),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("hub") && e.contains("n0 = -3"), "{e}");
    let e = precompensate(
        &tr,
        &HubMethod::Optimal,
        &optimal_elbow(),
        &PrecompSettings {
            blend_s: 0.0,
            ..Default::default()
        },
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("blend_s"), "{e}");
    tr.samples[500].t += 3e-4;
    let e = precompensate(
        &tr,
        &HubMethod::Optimal,
        &optimal_elbow(),
        &PrecompSettings::default(),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("row 500") && e.contains("uniform"), "{e}");
}

/// The Eq. (9) search kept inside the maneuver: t_0's bounds become [0, t_f] intersected
/// with the given ones, the start clamped into them; every trial t_0 lies in [0, t_f], and
/// an objective with its minimum after t_f ends on the bound t_f, which the result shows.
#[test]
fn the_versine_search_keeps_t0_inside_the_maneuver() {
    use flexslew::precompensate::{search_versine, VersineSearch};
    let t_f = 0.887;
    let s = VersineSearch::default().within_maneuver(t_f);
    assert_eq!((s.lower[2], s.upper[2]), (0.0, t_f));
    assert!((0.0..=t_f).contains(&s.start.t0));
    let late = VersineSearch {
        start: flexslew::precompensate::Versine {
            t0: 1.5,
            ..flexslew::precompensate::PAPER_VERSINE
        },
        ..VersineSearch::default()
    }
    .within_maneuver(t_f);
    assert_eq!(late.start.t0, t_f);
    let mut seen = Vec::new();
    let r = search_versine(
        |k, w, t0| {
            seen.push(t0);
            Ok::<_, flexslew::io::OutOfRange>(
                ((k - 0.01) / 0.01).powi(2) + ((w - 6.0) / 2.0).powi(2) + (t0 - 1.6).powi(2),
            )
        },
        &s,
    )
    .unwrap();
    assert!(seen.iter().all(|t| (0.0..=t_f).contains(t)), "{seen:?}");
    assert!((r.best.t0 - t_f).abs() < 1e-9, "{:?}", r.best);
    // A maneuver length that is not a time leaves the settings as they were.
    assert_eq!(
        VersineSearch::default().within_maneuver(f64::NAN),
        VersineSearch::default()
    );
}
