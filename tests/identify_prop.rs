//! Property tests over random stable, minimum-phase operators of Eq. (7): noise-free
//! recovery by the fit, and G(G⁻¹θ_d) = θ_d for the hub inverse.

use flexslew::identify::{identify, IdentifySettings, ServoLog, TransferFunction};
use flexslew::precompensate::{precompensate, ElbowMethod, HubMethod, PrecompSettings};
use flexslew::trajectory::{Trajectory, TrajectorySample};
use proptest::prelude::*;

fn quintic(t: f64, tm: f64) -> (f64, f64, f64) {
    let s = (t / tm).min(1.0);
    let p = s * s * s * (10.0 - 15.0 * s + 6.0 * s * s);
    let dp = 30.0 * s * s * (1.0 - s) * (1.0 - s) / tm;
    let ddp = 60.0 * s * (1.0 - s) * (1.0 - 2.0 * s) / (tm * tm);
    (p, dp, ddp)
}

/// (ω_n, ζ, n0, DC gain) → K(s + n0)/(s² + 2ζω_n s + ω_n²).
fn tf(wn: f64, zeta: f64, n0: f64, dc: f64) -> TransferFunction {
    let d0 = wn * wn;
    TransferFunction {
        k: dc * d0 / n0,
        n0,
        d1: 2.0 * zeta * wn,
        d0,
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    /// Servo-like operators (ω_n 1–50 rad/s, ζ 0.15–3, zero 1–100 rad/s, DC gain
    /// 0.8–1.2) are recovered to 1e-4 relative from a noise-free 1.2 s, 1 kHz slew.
    #[test]
    fn noise_free_recovery(wn in 1.0..50.0f64, zeta in 0.15..3.0f64, n0 in 1.0..100.0f64, dc in 0.8..1.2f64) {
        let truth = tf(wn, zeta, n0, dc);
        let t: Vec<f64> = (0..1201).map(|i| i as f64 * 1e-3).collect();
        let u: Vec<f64> = t.iter().map(|&t| -1.0 + 1.4 * quintic(t, 0.9).0).collect();
        let y = truth.simulate(1e-3, &u).unwrap();
        let fit = identify(&ServoLog::new(t, u, y, "prop").unwrap(), &IdentifySettings::default()).unwrap();
        for (a, b) in [(fit.tf.k, truth.k), (fit.tf.n0, truth.n0), (fit.tf.d1, truth.d1), (fit.tf.d0, truth.d0)] {
            prop_assert!(((a - b) / b).abs() < 1e-4, "{:?} fitted as {:?}", truth, fit.tf);
        }
    }

    /// The inverse followed by the forward operator (2-state, exact for the commands'
    /// cubic Hermite interpolant) returns θ_d to 1e-6 of the motion, poles and zero up to
    /// 3000 rad/s.
    #[test]
    fn forward_of_inverse(wn in 1.0..2000.0f64, zeta in 0.1..20.0f64, n0 in 0.5..3000.0f64, dc in 0.5..2.0f64) {
        let g = tf(wn, zeta, n0, dc);
        let samples = (0..=1000).map(|i| {
            let t = i as f64 * 1e-3;
            let (p, dp, ddp) = quintic(t, 0.885);
            TrajectorySample { t, tau1: 0.0, tau2: 0.0, q1: -1.0 + 1.4 * p, q2: 1.0, q1dot: 1.4 * dp,
                q2dot: 0.0, q1ddot: 1.4 * ddp, q2ddot: 0.0, tip_x: 0.8, tip_y: 0.0 }
        }).collect::<Vec<_>>();
        let tr = Trajectory { samples };
        let p = precompensate(&tr, &HubMethod::Inverse(g), &ElbowMethod::Optimal, &PrecompSettings::default()).unwrap();
        let c = &p.commands.samples;
        let qc: Vec<f64> = c.iter().map(|s| s.q1c).collect();
        let qcd: Vec<f64> = c.iter().map(|s| s.q1cdot).collect();
        let y = g.simulate_hermite(1e-3, &qc, &qcd).unwrap();
        let worst = y.iter().enumerate().map(|(i, yi)| {
            let want = tr.samples.get(i).map_or(0.4, |s| s.q1);
            (yi - want).abs()
        }).fold(0.0, f64::max);
        prop_assert!(worst < 1.4e-6, "{:?}: {:e}", g, worst);
    }
}
