//! The residual of the paper's Eq. (1) and its exact derivatives.
//!
//! Row m of the residual, for nodal angles θ, rates θ̇, accelerations θ̈ and joint torques τ:
//!
//! r_m = Σ_n [ M_mn cos(θ_m − θ_n) θ̈_n + M_mn sin(θ_m − θ_n) θ̇_n² + K_mn sin(θ_n − θ_m) ]
//!       + η (K θ̇)_m + (joint friction)_m − (B τ)_m
//!
//! (γ_m·γ_n = cos(θ_m − θ_n), γ_m·β_n = sin(θ_n − θ_m)). Every term depends on angle
//! differences only, so a rigid rotation of the whole arm changes nothing, and each row of
//! ∂r/∂θ sums to zero.

use super::FeModel;
use nalgebra::{DMatrix, DVector};

/// Cosines and sines of the nodal angles, shared by the residual and its Jacobians.
#[derive(Debug, Clone)]
pub struct Trig {
    /// The angles themselves (element terms use sin(θ_b − θ_a) of the small difference).
    pub theta: DVector<f64>,
    pub cos: DVector<f64>,
    pub sin: DVector<f64>,
}

impl Trig {
    /// Cosines and sines of `theta`.
    pub fn of(theta: &DVector<f64>) -> Trig {
        let n = theta.len();
        let mut t = Trig {
            theta: DVector::zeros(n),
            cos: DVector::zeros(n),
            sin: DVector::zeros(n),
        };
        t.set(theta);
        t
    }

    /// Recompute in place (no allocation).
    pub fn set(&mut self, theta: &DVector<f64>) {
        self.theta.copy_from(theta);
        for (i, th) in theta.iter().enumerate() {
            let (s, c) = th.sin_cos();
            self.sin[i] = s;
            self.cos[i] = c;
        }
    }
}

impl FeModel {
    /// Residual r of Eq. (1) (including damping and joint friction) into `out`.
    ///
    /// Returns the scale of the equation, Σ over term groups of their largest magnitude
    /// (inertial, centripetal, elastic, dissipative, applied), against which convergence
    /// of a Newton iteration is judged.
    pub fn residual(
        &self,
        trig: &Trig,
        rate: &DVector<f64>,
        accel: &DVector<f64>,
        tau: [f64; 2],
        out: &mut DVector<f64>,
    ) -> f64 {
        let (c, s) = (&trig.cos, &trig.sin);
        let (mut s_acc, mut s_gyr, mut s_el, mut s_damp) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
        // Inertial and centripetal terms: dense (every tangent moves everything outboard).
        for m in 0..self.n {
            let (mut acc, mut gyr) = (0.0, 0.0);
            let col_m = self.mass.column(m);
            for k in 0..self.n {
                let cmk = c[m] * c[k] + s[m] * s[k];
                let smk = s[m] * c[k] - c[m] * s[k];
                acc += col_m[k] * cmk * accel[k];
                gyr += col_m[k] * smk * rate[k] * rate[k];
            }
            out[m] = acc + gyr;
            s_acc = s_acc.max(acc.abs());
            s_gyr = s_gyr.max(gyr.abs());
        }
        // Elastic and damping terms element by element, with sin(θ_b − θ_a) of the small
        // difference itself (accurate to round-off relative to the deformation).
        for e in &self.elements {
            let k = e.ei / e.length;
            let f = k * (trig.theta[e.b] - trig.theta[e.a]).sin();
            let d = self.damping * k * (rate[e.b] - rate[e.a]);
            out[e.a] -= f + d;
            out[e.b] += f + d;
            s_el = s_el.max(f.abs());
            s_damp = s_damp.max(d.abs());
        }
        let j = self.elbow_node;
        let q2dot = rate[j + 1] - rate[j];
        let f1 = self.joint_friction[0] * rate[0] - tau[0];
        let f2 = self.joint_friction[1] * q2dot - tau[1];
        out[0] += f1;
        out[j] -= f2;
        out[j + 1] += f2;
        let s_applied = f1.abs().max(f2.abs()).max(tau[0].abs()).max(tau[1].abs());
        s_acc + s_gyr + s_el + s_damp + s_applied
    }

    /// The weighted Jacobian w_a ∂r/∂θ̈ + w_v ∂r/∂θ̇ + w_θ ∂r/∂θ into `out` (n × n).
    ///
    /// Newmark's step Jacobian is `weights = [1, γ dt, β dt²]`.
    pub fn jacobian(
        &self,
        trig: &Trig,
        rate: &DVector<f64>,
        accel: &DVector<f64>,
        weights: [f64; 3],
        out: &mut DMatrix<f64>,
    ) {
        let (c, s) = (&trig.cos, &trig.sin);
        let [wa, wv, wt] = weights;
        // Mass terms, dense: ∂/∂θ̈ = M_mk cos, ∂/∂θ̇ = 2 M_mk sin θ̇_k, ∂/∂θ_k (k ≠ m) =
        // M_mk (sin θ̈_k − cos θ̇_k²), with the diagonal minus the row's sum (angle differences only).
        for k in 0..self.n {
            let mcol = self.mass.column(k);
            for m in 0..self.n {
                let cmk = c[m] * c[k] + s[m] * s[k];
                let smk = s[m] * c[k] - c[m] * s[k];
                let mm = mcol[m];
                let d_theta = if m == k {
                    0.0
                } else {
                    mm * (smk * accel[k] - cmk * rate[k] * rate[k])
                };
                out[(m, k)] = wa * mm * cmk + wv * 2.0 * mm * smk * rate[k] + wt * d_theta;
            }
        }
        if wt != 0.0 {
            for m in 0..self.n {
                let mut sum = 0.0;
                for k in 0..self.n {
                    if k != m {
                        let cmk = c[m] * c[k] + s[m] * s[k];
                        let smk = s[m] * c[k] - c[m] * s[k];
                        sum += self.mass[(k, m)] * (smk * accel[k] - cmk * rate[k] * rate[k]);
                    }
                }
                out[(m, m)] -= wt * sum;
            }
        }
        // Elastic and damping terms, per element.
        for e in &self.elements {
            let k = e.ei / e.length;
            let kc = wt * k * (trig.theta[e.b] - trig.theta[e.a]).cos() + wv * self.damping * k;
            out[(e.a, e.a)] += kc;
            out[(e.b, e.b)] += kc;
            out[(e.a, e.b)] -= kc;
            out[(e.b, e.a)] -= kc;
        }
        if wv != 0.0 {
            let j = self.elbow_node;
            let [b1, b2] = self.joint_friction;
            out[(0, 0)] += wv * b1;
            out[(j, j)] += wv * b2;
            out[(j + 1, j + 1)] += wv * b2;
            out[(j, j + 1)] -= wv * b2;
            out[(j + 1, j)] -= wv * b2;
        }
    }

    /// ∂r/∂θ, ∂r/∂θ̇, ∂r/∂θ̈ at a point, each into an n × n matrix.
    pub fn residual_jacobians(
        &self,
        trig: &Trig,
        rate: &DVector<f64>,
        accel: &DVector<f64>,
        d_theta: &mut DMatrix<f64>,
        d_rate: &mut DMatrix<f64>,
        d_accel: &mut DMatrix<f64>,
    ) {
        self.jacobian(trig, rate, accel, [0.0, 0.0, 1.0], d_theta);
        self.jacobian(trig, rate, accel, [0.0, 1.0, 0.0], d_rate);
        self.jacobian(trig, rate, accel, [1.0, 0.0, 0.0], d_accel);
    }
}
