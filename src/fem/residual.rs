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
    pub cos: DVector<f64>,
    pub sin: DVector<f64>,
}

impl Trig {
    /// Cosines and sines of `theta`.
    pub fn of(theta: &DVector<f64>) -> Trig {
        let n = theta.len();
        let mut t = Trig {
            cos: DVector::zeros(n),
            sin: DVector::zeros(n),
        };
        t.set(theta);
        t
    }

    /// Recompute in place (no allocation), with [`sin_cos`].
    pub fn set(&mut self, theta: &DVector<f64>) {
        let (s, c) = (self.sin.as_mut_slice(), self.cos.as_mut_slice());
        for ((si, ci), th) in s.iter_mut().zip(c.iter_mut()).zip(theta.as_slice()) {
            (*si, *ci) = sin_cos(*th);
        }
    }
}

/// (sin x, cos x), within 2 ulp of the correctly rounded values: Cody–Waite reduction by π/2
/// and the minimax kernels of fdlibm on [−π/4, π/4]. About four times cheaper than the C
/// library's `sincos`; |x| ≥ 1e5 and non-finite x go to the library.
#[inline]
#[allow(clippy::excessive_precision)] // the constants as fdlibm publishes them
pub fn sin_cos(x: f64) -> (f64, f64) {
    // π/2 in three pieces of 33 bits (k·P1 and k·P2 are exact for |k| < 2^20) and the rest.
    const P1: f64 = 1.570_796_326_734_125_614_17;
    const P2: f64 = 6.077_100_506_303_965_976_60e-11;
    const P3: f64 = 2.022_266_248_795_950_631_54e-21;
    const S: [f64; 6] = [
        -1.666_666_666_666_663_243_48e-1,
        8.333_333_333_322_489_461_24e-3,
        -1.984_126_982_985_794_931_34e-4,
        2.755_731_370_707_006_767_89e-6,
        -2.505_076_025_340_686_341_95e-8,
        1.589_690_995_211_550_102_21e-10,
    ];
    const C: [f64; 6] = [
        4.166_666_666_666_660_190_37e-2,
        -1.388_888_888_887_410_957_49e-3,
        2.480_158_728_947_672_941_78e-5,
        -2.755_731_435_139_066_330_35e-7,
        2.087_572_321_298_174_827_90e-9,
        -1.135_964_755_778_819_482_65e-11,
    ];
    if x.is_nan() || x.abs() >= 1e5 {
        return x.sin_cos();
    }
    // Round to nearest by the 1.5·2^52 shift (no library call; |x·2/π| < 2^51 here).
    const SHIFT: f64 = 6_755_399_441_055_744.0;
    let k = (x * std::f64::consts::FRAC_2_PI + SHIFT) - SHIFT;
    let r = ((x - k * P1) - k * P2) - k * P3;
    let z = r * r;
    let sr = S[1] + z * (S[2] + z * (S[3] + z * (S[4] + z * S[5])));
    let sin = r + z * r * (S[0] + z * sr);
    let cr = z * (C[0] + z * (C[1] + z * (C[2] + z * (C[3] + z * (C[4] + z * C[5])))));
    let hz = 0.5 * z;
    let w = 1.0 - hz;
    let cos = w + (((1.0 - w) - hz) + z * cr);
    match (k as i64) & 3 {
        0 => (sin, cos),
        1 => (cos, -sin),
        2 => (-sin, -cos),
        _ => (-cos, sin),
    }
}

/// Largest model for which the dense kernels keep their scratch on the stack.
const STACK_NODES: usize = 64;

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
        // Inertial and centripetal terms: dense (every tangent moves everything outboard).
        // With cos(θ_m − θ_k) = c_m c_k + s_m s_k and sin(θ_m − θ_k) = s_m c_k − c_m s_k, row m is
        // c_m (M c∘θ̈)_m + s_m (M s∘θ̈)_m + s_m (M c∘θ̇²)_m − c_m (M s∘θ̇²)_m: four mat-vecs.
        let (s_acc, s_gyr) = match self.n {
            n if n <= 16 => self.dense_residual::<16>(trig, rate, accel, out),
            n if n <= 32 => self.dense_residual::<32>(trig, rate, accel, out),
            n if n <= STACK_NODES => self.dense_residual::<STACK_NODES>(trig, rate, accel, out),
            _ => self.dense_residual_large(trig, rate, accel, out),
        };
        let (mut s_el, mut s_damp) = (0.0f64, 0.0f64);
        let n = self.n;
        let (c, s) = (&trig.cos.as_slice()[..n], &trig.sin.as_slice()[..n]);
        let (v, out) = (&rate.as_slice()[..n], &mut out.as_mut_slice()[..n]);
        // Elastic and damping terms element by element: sin(θ_b − θ_a) = s_b c_a − c_b s_a.
        for e in &self.elements {
            let k = e.ei / e.length;
            let f = k * (s[e.b] * c[e.a] - c[e.b] * s[e.a]);
            let d = self.damping * k * (v[e.b] - v[e.a]);
            out[e.a] -= f + d;
            out[e.b] += f + d;
            s_el = s_el.max(f.abs());
            s_damp = s_damp.max(d.abs());
        }
        let j = self.elbow_node;
        let q2dot = v[j + 1] - v[j];
        let f1 = self.joint_friction[0] * v[0] - tau[0];
        let f2 = self.joint_friction[1] * q2dot - tau[1];
        out[0] += f1;
        out[j] -= f2;
        out[j + 1] += f2;
        let s_applied = f1.abs().max(f2.abs()).max(tau[0].abs()).max(tau[1].abs());
        s_acc + s_gyr + s_el + s_damp + s_applied
    }

    /// The dense inertial and centripetal part of the residual into `out` (n ≤ N), returning
    /// the largest magnitudes of the two; the four products are interleaved so that each
    /// mass entry is loaded once and the four sums run in SIMD lanes.
    fn dense_residual<const N: usize>(
        &self,
        trig: &Trig,
        rate: &DVector<f64>,
        accel: &DVector<f64>,
        out: &mut DVector<f64>,
    ) -> (f64, f64) {
        let n = self.n;
        let (c, s) = (&trig.cos.as_slice()[..n], &trig.sin.as_slice()[..n]);
        let (a, v) = (&accel.as_slice()[..n], &rate.as_slice()[..n]);
        let mut x = [[0.0f64; 4]; N];
        for k in 0..n {
            let v2 = v[k] * v[k];
            x[k] = [c[k] * a[k], s[k] * a[k], c[k] * v2, s[k] * v2];
        }
        let x = &x[..n];
        let out = &mut out.as_mut_slice()[..n];
        let (mut s_acc, mut s_gyr) = (0.0f64, 0.0f64);
        // M is symmetric: column m is row m.
        for (m, col) in self.mass.as_slice().chunks_exact(n).enumerate() {
            let (mut p0, mut p1, mut p2, mut p3) = (0.0, 0.0, 0.0, 0.0);
            for (&mk, xk) in col.iter().zip(x) {
                p0 += mk * xk[0];
                p1 += mk * xk[1];
                p2 += mk * xk[2];
                p3 += mk * xk[3];
            }
            let acc = c[m] * p0 + s[m] * p1;
            let gyr = s[m] * p2 - c[m] * p3;
            out[m] = acc + gyr;
            s_acc = s_acc.max(acc.abs());
            s_gyr = s_gyr.max(gyr.abs());
        }
        (s_acc, s_gyr)
    }

    /// The dense mass terms of the weighted Jacobian (n ≤ N), column by column, with the
    /// row sums of the θ-terms kept on the stack for the diagonal.
    fn dense_jacobian<const N: usize>(
        &self,
        c: &[f64],
        s: &[f64],
        a: &[f64],
        v: &[f64],
        [wa, wv, wt]: [f64; 3],
        out: &mut DMatrix<f64>,
    ) {
        let n = self.n;
        let mut diag = [0.0f64; N];
        let diag = &mut diag[..n];
        let (c, s) = (&c[..n], &s[..n]);
        for (k, (ocol, mcol)) in out
            .as_mut_slice()
            .chunks_exact_mut(n)
            .zip(self.mass.as_slice().chunks_exact(n))
            .enumerate()
        {
            let (ck, sk) = (c[k], s[k]);
            let (ta, tv, vv) = (wt * a[k], wt * v[k] * v[k], 2.0 * wv * v[k]);
            for m in 0..n {
                let mm = mcol[m];
                let cmk = c[m] * ck + s[m] * sk;
                let smk = s[m] * ck - c[m] * sk;
                let d_theta = mm * (smk * ta - cmk * tv);
                ocol[m] = mm * (wa * cmk + vv * smk) + d_theta;
                diag[m] -= d_theta;
            }
            // The k = m term: ∂/∂θ̈ only (its θ-term is minus the rest of the row).
            let mm = mcol[k];
            let d_theta = mm * -((ck * ck + sk * sk) * tv);
            diag[k] += d_theta;
            ocol[k] = wa * mm;
        }
        for (m, d) in diag.iter().enumerate() {
            out[(m, m)] += d;
        }
    }

    /// [`Self::dense_residual`] without stack scratch, for models beyond `STACK_NODES` nodes.
    fn dense_residual_large(
        &self,
        trig: &Trig,
        rate: &DVector<f64>,
        accel: &DVector<f64>,
        out: &mut DVector<f64>,
    ) -> (f64, f64) {
        let n = self.n;
        let (c, s) = (trig.cos.as_slice(), trig.sin.as_slice());
        let (a, v) = (accel.as_slice(), rate.as_slice());
        let (mut s_acc, mut s_gyr) = (0.0f64, 0.0f64);
        for (m, col) in self.mass.as_slice().chunks_exact(n).enumerate() {
            let mut p = [0.0f64; 4];
            for k in 0..n {
                let (mk, v2) = (col[k], v[k] * v[k]);
                let xk = [c[k] * a[k], s[k] * a[k], c[k] * v2, s[k] * v2];
                for (pj, xj) in p.iter_mut().zip(xk) {
                    *pj += mk * xj;
                }
            }
            let acc = c[m] * p[0] + s[m] * p[1];
            let gyr = s[m] * p[2] - c[m] * p[3];
            out[m] = acc + gyr;
            s_acc = s_acc.max(acc.abs());
            s_gyr = s_gyr.max(gyr.abs());
        }
        (s_acc, s_gyr)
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
        let n = self.n;
        assert_eq!(out.shape(), (n, n), "Jacobian storage must be n × n");
        let (c, s) = (&trig.cos.as_slice()[..n], &trig.sin.as_slice()[..n]);
        let (a, v) = (&accel.as_slice()[..n], &rate.as_slice()[..n]);
        let [wa, wv, wt] = weights;
        // Mass terms, dense: ∂/∂θ̈ = M_mk cos, ∂/∂θ̇ = 2 M_mk sin θ̇_k, ∂/∂θ_k (k ≠ m) =
        // M_mk (sin θ̈_k − cos θ̇_k²), with the diagonal minus the row's sum (angle differences
        // only).
        match n {
            n if n <= 16 => self.dense_jacobian::<16>(c, s, a, v, weights, out),
            n if n <= 32 => self.dense_jacobian::<32>(c, s, a, v, weights, out),
            _ => {
                for m in 0..n {
                    out[(m, m)] = 0.0;
                }
                for k in 0..n {
                    let mcol = self.mass.column(k);
                    for m in 0..n {
                        let mm = mcol[m];
                        if m == k {
                            out[(m, m)] += wa * mm;
                            continue;
                        }
                        let cmk = c[m] * c[k] + s[m] * s[k];
                        let smk = s[m] * c[k] - c[m] * s[k];
                        let d_theta = wt * mm * (smk * a[k] - cmk * v[k] * v[k]);
                        out[(m, k)] = wa * mm * cmk + wv * 2.0 * mm * smk * v[k] + d_theta;
                        out[(m, m)] -= d_theta;
                    }
                }
            }
        }
        // Elastic and damping terms, per element.
        for e in &self.elements {
            let k = e.ei / e.length;
            let kc = wt * k * (c[e.a] * c[e.b] + s[e.a] * s[e.b]) + wv * self.damping * k;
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

#[cfg(test)]
mod sin_cos_tests {
    use super::sin_cos;

    /// Against the C library over the range of angles a slewing arm sees and beyond, at
    /// quadrant boundaries and tiny arguments: within 2.5e-16 absolute (|values| ≤ 1, so
    /// about 2 ulp of 1), and exact signs of zero-crossings are not required.
    #[test]
    fn matches_the_library_within_two_ulp() {
        let mut worst: f64 = 0.0;
        let mut check = |x: f64| {
            let (s, c) = sin_cos(x);
            let (sr, cr) = x.sin_cos();
            worst = worst.max((s - sr).abs()).max((c - cr).abs());
        };
        for i in -200_000..=200_000 {
            check(i as f64 * 1.234_567e-4);
        }
        for k in -64..=64 {
            let q = k as f64 * std::f64::consts::FRAC_PI_4;
            for d in [-1e-9, -1e-15, 0.0, 1e-15, 1e-9] {
                check(q + d);
            }
        }
        for x in [1e-300, 1e-20, 1e-8, 3.0e4, 99_999.0, -77_777.7] {
            check(x);
        }
        assert!(worst <= 2.5e-16, "largest deviation {worst:e}");
        // Tiny arguments keep full relative accuracy in the sine.
        let (s, c) = sin_cos(1e-200);
        assert_eq!((s, c), (1e-200, 1.0));
        // Beyond the reduction's range, and non-finite input, go to the library.
        assert_eq!(sin_cos(1e6), 1e6f64.sin_cos());
        assert!(sin_cos(f64::NAN).0.is_nan());
    }
}
