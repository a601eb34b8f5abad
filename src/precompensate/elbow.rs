//! The elbow: precompensation only where its actuator is active (Eq. 9 and the windowed
//! inverse of Eq. 7).
//!
//! - Active window: the span from the first to the last sample where the optimal elbow
//!   torque satisfies |τ_2| ≥ threshold · τ_2,max (the paper read 0.8–1.0 s off its Fig. 4).
//! - Blend b(t): 1 inside the window, 0 outside it beyond a ramp of width `blend_s` on each
//!   side, the ramps being the quintic smoothstep 10x³ − 15x⁴ + 6x⁵ (b, ḃ, b̈ continuous),
//!   so neither θ_c nor θ̇_c steps.
//! - Eq. (9), printed θ_c = K_2(1 − cos Ω[t − t_0]) θ_d, read as a versine-shaped gain on
//!   the desired history: θ_c = θ_d [1 + b K_2 (1 − cos Ω(t − t_0))]; with b = 0 outside,
//!   θ_c = θ_d there. θ̇_c is its exact derivative.
//! - The alternative: θ_c = θ_d + b (G_2⁻¹θ_d − θ_d), G_2 an Eq. (7) operator identified on
//!   the elbow, G_2⁻¹θ_d from [`super::hub::inverse`] run over the whole trajectory.

/// Eq. (9)'s parameters (Table 3 of the paper: K_2 0.006, Ω 5.0 rad/s, t_0 0.25 s).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Versine {
    #[serde(rename = "K2")]
    pub k2: f64,
    /// Ω, rad/s.
    #[serde(rename = "Omega")]
    pub omega: f64,
    /// t_0, s.
    pub t0: f64,
}

/// The paper's elbow values (Table 3).
pub const PAPER_VERSINE: Versine = Versine {
    k2: 0.006,
    omega: 5.0,
    t0: 0.25,
};

/// The largest |K_2| accepted: the gain 1 + K_2 (1 − cos) stays between 0 and 2.
pub const MAX_K2: f64 = 0.5;
/// The highest Ω accepted, rad/s.
pub const MAX_OMEGA: f64 = 1e4;

impl Versine {
    /// Whether the parameters make an Eq. (9) command: |K_2| ≤ [`MAX_K2`],
    /// 0 < Ω ≤ [`MAX_OMEGA`] rad/s (a versine needs a frequency), |t_0| ≤ the longest
    /// duration accepted ([`crate::io::MAX_DURATION_S`]).
    pub fn validate(&self) -> Result<(), crate::io::OutOfRange> {
        use crate::io::check_range;
        check_range("versine K2", self.k2, -MAX_K2, MAX_K2, "")?;
        if self.omega <= 0.0 {
            return Err(crate::io::OutOfRange::new(
                "versine Omega",
                self.omega,
                format!("0 < Omega ≤ {MAX_OMEGA} rad/s (a versine needs a frequency)"),
            ));
        }
        check_range("versine Omega", self.omega, 0.0, MAX_OMEGA, "rad/s")?;
        let t = crate::io::MAX_DURATION_S;
        check_range("versine t0", self.t0, -t, t, "s")?;
        Ok(())
    }

    /// (v, v̇) of v(t) = K_2 (1 − cos Ω(t − t_0)).
    pub fn gain(&self, t: f64) -> (f64, f64) {
        let phase = self.omega * (t - self.t0);
        (
            self.k2 * (1.0 - phase.cos()),
            self.k2 * self.omega * phase.sin(),
        )
    }
}

/// The active window [t_a, t_b] of the elbow: first and last sample with
/// |τ_2| ≥ `threshold` · `tau2_max`; `None` if there is none.
pub fn active_window(t: &[f64], tau2: &[f64], threshold: f64, tau2_max: f64) -> Option<(f64, f64)> {
    let level = threshold * tau2_max;
    if level.is_nan() || level <= 0.0 {
        return None;
    }
    let first = tau2.iter().position(|v| v.abs() >= level)?;
    let last = tau2.iter().rposition(|v| v.abs() >= level)?;
    Some((t[first], t[last]))
}

/// (b, ḃ) of the blend at `t` for `window` and ramp width `blend_s` > 0.
pub fn blend(t: f64, window: (f64, f64), blend_s: f64) -> (f64, f64) {
    let (ta, tb) = window;
    let ramp = |x: f64| {
        let x = x.clamp(0.0, 1.0);
        (
            x * x * x * (10.0 - 15.0 * x + 6.0 * x * x),
            30.0 * x * x * (1.0 - x) * (1.0 - x),
        )
    };
    if t < ta {
        let (s, ds) = ramp((t - (ta - blend_s)) / blend_s);
        (s, ds / blend_s)
    } else if t > tb {
        let (s, ds) = ramp(((tb + blend_s) - t) / blend_s);
        (s, -ds / blend_s)
    } else {
        (1.0, 0.0)
    }
}
