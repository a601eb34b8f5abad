//! The inverse of Eq. (7) for a joint whose actuator is active throughout (the hub).
//!
//! G⁻¹ = (s² + d_1 s + d_0)/(K(s + n_0)) is improper; written as
//! (1/K)[s + (d_1 − n_0) + c/(s + n_0)], c = d_0 − n_0(d_1 − n_0) (polynomial division),
//! it is evaluated with the exact θ̇_d, θ̈_d of the trajectory and one stable filter state
//! w = θ_d/(s + n_0), ẇ = −n_0 w + θ_d:
//!
//! θ_c = (θ̇_d + (d_1 − n_0) θ_d + c w)/K,   θ̇_c = (θ̈_d + (d_1 − n_0) θ̇_d + c (θ_d − n_0 w))/K.
//!
//! The filter is integrated exactly for θ_d taken as the cubic Hermite interpolant of
//! (θ_d, θ̇_d) between samples (5×5 augmented matrix exponential), from the steady state
//! w(0) = θ_d(0)/n_0, so a trajectory starting at rest gives θ_c(0) = θ_d(0)/G(0).

use crate::identify::tf::{check_step, hermite_chain, hermite_hold};
use crate::identify::{LoadOperator, TfError, TransferFunction};
use nalgebra::{SMatrix, Vector1};

/// θ_c and θ̇_c of G⁻¹θ_d on a uniform grid of step `h`, from `qd`, `qd_dot`, `qd_ddot`
/// (equal lengths). Needs n_0 > 0 (the zero in the left half plane) besides a valid `tf`.
pub fn inverse(
    tf: &TransferFunction,
    h: f64,
    qd: &[f64],
    qd_dot: &[f64],
    qd_ddot: &[f64],
) -> Result<(Vec<f64>, Vec<f64>), TfError> {
    tf.validate()?;
    check_step(h)?;
    if tf.n0 <= 0.0 {
        return Err(TfError::Invalid {
            field: "n0",
            value: tf.n0,
            expected: "n0 > 0: the zero must be in the left half plane for a stable inverse",
        });
    }
    if qd.len() != qd_dot.len() || qd.len() != qd_ddot.len() {
        return Err(TfError::Length(qd.len(), qd_dot.len().min(qd_ddot.len())));
    }
    let (n0, k) = (tf.n0, tf.k);
    let a = tf.d1 - n0;
    let c = tf.d0 - n0 * a;
    let (ad, bc) = hermite_hold(&SMatrix::<f64, 1, 1>::new(-n0), &Vector1::new(1.0), h);
    let ad = ad[(0, 0)];
    let n = qd.len();
    let mut qc = Vec::with_capacity(n);
    let mut qc_dot = Vec::with_capacity(n);
    let Some(&q0) = qd.first() else {
        return Ok((qc, qc_dot));
    };
    let mut w = q0 / n0;
    for i in 0..n {
        if i > 0 {
            let chain = hermite_chain(h, qd[i - 1], qd[i], qd_dot[i - 1], qd_dot[i]);
            w = ad * w + (bc * chain)[(0, 0)];
        }
        qc.push((qd_dot[i] + a * qd[i] + c * w) / k);
        qc_dot.push((qd_ddot[i] + a * qd_dot[i] + c * (qd[i] - n0 * w)) / k);
    }
    Ok((qc, qc_dot))
}

/// How long after the end of a trajectory held at rest the inverse's filter needs to bring
/// θ_c within `tol` (absolute, rad) of its final value θ_d,end/G(0): the filter error
/// decays as e^{−n_0 t}. `err0` is the command's distance from that value at the end.
pub fn settling_time(tf: &TransferFunction, err0: f64, tol: f64) -> f64 {
    if err0.abs() <= tol || tf.n0 <= 0.0 {
        0.0
    } else {
        (err0.abs() / tol).ln() / tf.n0
    }
}

/// The load part of the inverse of a [`LoadOperator`]: (g/K) τ/(s + n_0) and its exact
/// derivative (g/K)(τ − n_0 v), v = τ/(s + n_0) integrated exactly for τ linear between
/// samples, from its steady state v(0) = τ(0)/n_0. Added to G⁻¹θ_d it gives the command
/// under which θ_m = θ_d when the joint's load is τ.
pub fn load_term(op: &LoadOperator, h: f64, tau: &[f64]) -> Result<(Vec<f64>, Vec<f64>), TfError> {
    op.tf.validate()?;
    check_step(h)?;
    if !(op.g.is_finite() && op.g >= 0.0) {
        return Err(TfError::Invalid {
            field: "g",
            value: op.g,
            expected: "a finite load gain g ≥ 0",
        });
    }
    let (n0, gain) = (op.tf.n0, op.g / op.tf.k);
    let a = (-n0 * h).exp();
    // v_{k+1} = a v_k + b0 τ_k + b1 (τ_{k+1} − τ_k) for τ linear over the step.
    let b0 = -(-n0 * h).exp_m1() / n0;
    let b1 = (h - b0) / (n0 * h);
    let mut v = tau.first().map_or(0.0, |t| t / n0);
    let mut out = Vec::with_capacity(tau.len());
    let mut out_dot = Vec::with_capacity(tau.len());
    for i in 0..tau.len() {
        if i > 0 {
            v = a * v + b0 * tau[i - 1] + b1 * (tau[i] - tau[i - 1]);
        }
        out.push(gain * v);
        out_dot.push(gain * (tau[i] - n0 * v));
    }
    Ok((out, out_dot))
}
