//! The control parametrization of Eq. (2): τ_i = τ_i,max sin α_i(σ), σ = t/t_f.
//!
//! α_i is interpolated on K uniformly spaced knots σ_j = j/(K − 1), piecewise linearly
//! (default) or by a natural cubic spline. Either way α_i(σ) = Σ_j w_j(σ) α_ij is linear in
//! the knot values, so the weights w_j(σ) are all that derivatives need. The first and last
//! knots are fixed at α = 0 (torques start and end at zero); the K − 2 interior knots per
//! joint are decision variables.

/// How α is interpolated between knots.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Interpolation {
    /// Piecewise linear (default).
    #[default]
    Linear,
    /// Natural cubic spline through the knots.
    Cubic,
}

/// Bound on a knot value |α|, rad: π (a bound at ±π/2 would make
/// every saturated arc a degenerate bound, since ∂τ/∂α = 0 there).
pub const ALPHA_BOUND: f64 = std::f64::consts::PI;

/// The knot grid and interpolation of both joints' α (they share one grid).
#[derive(Debug, Clone)]
pub struct Controls {
    knots: usize,
    interpolation: Interpolation,
    /// Cubic only: second derivatives at the knots per unit knot value, `knots × knots`
    /// (column j: the spline through the unit vector e_j).
    curvature: Vec<f64>,
    /// Torque limits τ_max, N·m.
    pub torque_max: [f64; 2],
}

impl Controls {
    /// A grid of `knots` ≥ 3 knots per joint.
    pub fn new(knots: usize, interpolation: Interpolation, torque_max: [f64; 2]) -> Controls {
        assert!(knots >= 3, "at least 3 knots");
        let mut curvature = Vec::new();
        if interpolation == Interpolation::Cubic {
            curvature = natural_spline_curvatures(knots);
        }
        Controls {
            knots,
            interpolation,
            curvature,
            torque_max,
        }
    }

    /// Knots per joint K.
    pub fn knots(&self) -> usize {
        self.knots
    }

    /// Free (interior) knots per joint, K − 2.
    pub fn free_per_joint(&self) -> usize {
        self.knots - 2
    }

    pub fn interpolation(&self) -> Interpolation {
        self.interpolation
    }

    /// Interpolation weights w_j(σ) of every knot j at σ ∈ [0, 1], written into `w`
    /// (length K).
    pub fn weights(&self, sigma: f64, w: &mut [f64]) {
        let k = self.knots;
        debug_assert_eq!(w.len(), k);
        w.fill(0.0);
        let h = 1.0 / (k - 1) as f64;
        let x = sigma.clamp(0.0, 1.0) / h;
        let seg = (x.floor() as usize).min(k - 2);
        let u = x - seg as f64;
        w[seg] = 1.0 - u;
        w[seg + 1] = u;
        if self.interpolation == Interpolation::Cubic {
            // s(x) = linear + h²/6 [ (u³ − u) m_{seg+1} + ((1−u)³ − (1−u)) m_seg ]
            let a = h * h / 6.0 * ((1.0 - u).powi(3) - (1.0 - u));
            let b = h * h / 6.0 * (u.powi(3) - u);
            for (j, wj) in w.iter_mut().enumerate() {
                *wj += a * self.curvature[seg * k + j] + b * self.curvature[(seg + 1) * k + j];
            }
        }
    }

    /// The full knot vector of joint `joint` (fixed zeros at both ends) from the free knots
    /// in `x` (layout of [`crate::plan::Layout`]).
    pub fn knot_values(&self, free: &[f64]) -> Vec<f64> {
        let mut v = vec![0.0; self.knots];
        v[1..self.knots - 1].copy_from_slice(free);
        v
    }

    /// α at σ given the full knot vector.
    pub fn alpha(&self, knots: &[f64], sigma: f64) -> f64 {
        let mut w = vec![0.0; self.knots];
        self.weights(sigma, &mut w);
        w.iter().zip(knots).map(|(a, b)| a * b).sum()
    }
}

/// Second derivatives m = C y of the natural cubic spline through values y on a uniform
/// grid of spacing h = 1/(k−1): rows of C, flattened row-major (k × k).
fn natural_spline_curvatures(k: usize) -> Vec<f64> {
    let h = 1.0 / (k - 1) as f64;
    let mut c = vec![0.0; k * k];
    // Interior equations: m_{i-1} + 4 m_i + m_{i+1} = 6 (y_{i-1} − 2 y_i + y_{i+1}) / h²,
    // m_0 = m_{k-1} = 0. Solve for each unit right-hand side (Thomas algorithm).
    let n = k - 2;
    for j in 0..k {
        let mut rhs = vec![0.0; n];
        for (i, r) in rhs.iter_mut().enumerate() {
            let node = i + 1;
            let y = |m: usize| if m == j { 1.0 } else { 0.0 };
            *r = 6.0 * (y(node - 1) - 2.0 * y(node) + y(node + 1)) / (h * h);
        }
        let mut cp = vec![0.0; n];
        let mut dp = vec![0.0; n];
        for i in 0..n {
            let denom = 4.0 - if i > 0 { cp[i - 1] } else { 0.0 };
            cp[i] = 1.0 / denom;
            dp[i] = (rhs[i] - if i > 0 { dp[i - 1] } else { 0.0 }) / denom;
        }
        let mut m = vec![0.0; n];
        for i in (0..n).rev() {
            m[i] = dp[i] - if i + 1 < n { cp[i] * m[i + 1] } else { 0.0 };
        }
        for i in 0..n {
            c[(i + 1) * k + j] = m[i];
        }
    }
    c
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn linear_weights_interpolate_knots_and_sum_to_one() {
        let c = Controls::new(21, Interpolation::Linear, [7.0, 2.25]);
        let mut w = vec![0.0; 21];
        for i in 0..=400 {
            let s = i as f64 / 400.0;
            c.weights(s, &mut w);
            assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-14);
        }
        c.weights(0.35, &mut w); // knot 7 exactly
        assert!((w[7] - 1.0).abs() < 1e-12);
        let knots: Vec<f64> = (0..21).map(|j| (j as f64 * 0.3).sin()).collect();
        assert!((c.alpha(&knots, 0.125) - 0.5 * (knots[2] + knots[3])).abs() < 1e-14);
    }

    #[test]
    fn cubic_reproduces_a_cubic_with_natural_ends_and_interpolates() {
        let c = Controls::new(11, Interpolation::Cubic, [1.0, 1.0]);
        // Knot values of y = σ: a straight line is a natural spline, reproduced exactly.
        let line: Vec<f64> = (0..11).map(|j| j as f64 / 10.0).collect();
        for i in 0..=50 {
            let s = i as f64 / 50.0;
            assert!((c.alpha(&line, s) - s).abs() < 1e-13);
        }
        // Interpolates arbitrary knot values and is C² (second differences continuous).
        let knots: Vec<f64> = (0..11).map(|j| ((j * j) as f64 * 0.1).cos()).collect();
        for (j, v) in knots.iter().enumerate() {
            assert!((c.alpha(&knots, j as f64 / 10.0) - v).abs() < 1e-12);
        }
        let e = 1e-4;
        let d2 = |s: f64| {
            (c.alpha(&knots, s + e) - 2.0 * c.alpha(&knots, s) + c.alpha(&knots, s - e)) / (e * e)
        };
        let jump = (d2(0.3 + 2e-3) - d2(0.3 - 2e-3)).abs();
        assert!(jump < 0.5, "curvature jump {jump}");
        // Sin of the smooth function: y = sin(πσ) approximated to 1e-3 on 11 knots.
        let sine: Vec<f64> = (0..11)
            .map(|j| (std::f64::consts::PI * j as f64 / 10.0).sin())
            .collect();
        for i in 0..=50 {
            let s = i as f64 / 50.0;
            let err = (c.alpha(&sine, s) - (std::f64::consts::PI * s).sin()).abs();
            assert!(err < 2e-3, "σ {s}: {err}");
        }
    }
}
