//! The identified joint operator of Eq. (7), θ̃_m/θ_c = K(s + n₀)/(s² + d₁s + d₀), simulated
//! exactly under a zero-order hold on the command (Eq. 8's filtered command of Fig. 8),
//! from the steady state at θ_c(0).

use nalgebra::{Matrix2, Vector2};

/// θ̃_m at the times `t` for the held command `u` (same length). `None` if the operator has
/// no steady state (d₀ = 0) or the inputs are unusable.
pub(crate) fn filtered_command(
    k: f64,
    n0: f64,
    d1: f64,
    d0: f64,
    t: &[f64],
    u: &[f64],
) -> Option<Vec<f64>> {
    if t.len() != u.len()
        || t.is_empty()
        || d0 == 0.0
        || ![k, n0, d1, d0].iter().all(|v| v.is_finite())
    {
        return None;
    }
    // Controllable canonical form: x₁' = x₂, x₂' = −d₀x₁ − d₁x₂ + u, y = K(n₀x₁ + x₂).
    let a = Matrix2::new(0.0, 1.0, -d0, -d1);
    let b = Vector2::new(0.0, 1.0);
    let a_inv = a.try_inverse()?;
    let out = |x: &Vector2<f64>| k * (n0 * x[0] + x[1]);
    let mut x = Vector2::new(u[0] / d0, 0.0);
    let mut y = Vec::with_capacity(t.len());
    y.push(out(&x));
    let mut cached: Option<(f64, Matrix2<f64>, Vector2<f64>)> = None;
    for i in 1..t.len() {
        let dt = t[i] - t[i - 1];
        let (ad, bd) = match cached {
            Some((h, ad, bd)) if (h - dt).abs() <= 1e-12 * dt.abs().max(1e-9) => (ad, bd),
            _ => {
                let ad = (a * dt).exp();
                let bd = a_inv * (ad - Matrix2::identity()) * b;
                cached = Some((dt, ad, bd));
                (ad, bd)
            }
        };
        x = ad * x + bd * u[i - 1];
        let v = out(&x);
        if !v.is_finite() {
            return None;
        }
        y.push(v);
    }
    Some(y)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn step_response_matches_closed_form() {
        // Paper's Table 2 operator; poles p₁,p₂ real. Step of 1 from rest at 0.
        let (k, n0, d1, d0) = (1.7211, 2583.3, 2081.5, 4476.8);
        let dt = 1e-3;
        let t: Vec<f64> = (0..6001).map(|i| i as f64 * dt).collect();
        let mut u = vec![1.0; t.len()];
        u[0] = 0.0;
        let y = filtered_command(k, n0, d1, d0, &t, &u).unwrap();
        // Closed form of the step applied at t = dt (held from sample 1 on).
        let disc = (d1 * d1 - 4.0 * d0).sqrt();
        let (p1, p2) = ((-d1 + disc) / 2.0, (-d1 - disc) / 2.0);
        let step = |tau: f64| {
            if tau <= 0.0 {
                return 0.0;
            }
            let r1 = k * (p1 + n0) / (p1 * (p1 - p2));
            let r2 = k * (p2 + n0) / (p2 * (p2 - p1));
            k * n0 / d0 + r1 * (p1 * tau).exp() + r2 * (p2 * tau).exp()
        };
        for i in [0, 2, 10, 100, 500, 2000, 6000] {
            assert!(
                (y[i] - step(t[i] - dt)).abs() < 1e-9,
                "i {i}: {} vs {}",
                y[i],
                step(t[i] - dt)
            );
        }
        assert!((y[6000] - k * n0 / d0).abs() < 1e-4);
        assert!(filtered_command(k, n0, d1, 0.0, &t, &u).is_none());
    }
}
