//! Verification in continuous time: the optimum's torques (Eq. 2, evaluated at every step
//! of the replay, not on the transcription's grid) run on the design model (Eq. 1) from
//! rest at A over [0, t_f + window], zero torque after t_f, at a step fine enough that the
//! replay itself has converged, and the promises of Eq. (3) are judged there.
//!
//! The step rule: replay at [`VerifySettings::initial_step`] and at half that step; while
//! the tip histories of the two differ by more than 3 × [`VerifySettings::error_tolerance`]
//! (the average-acceleration rule is second order, so the finer replay's error is about a
//! third of the difference), halve again, down to [`VerifySettings::min_step`]. The finer
//! replay is the one reported, with its error estimate (difference / 3).
//!
//! The replay steps [0, t_f] with t_f / ⌈t_f / h⌉ (so that a step ends at t_f), then the
//! window with h. It is sampled at the output rate by cubic Hermite interpolation of the
//! nodal angles between steps (rates and accelerations consistent with the rule's linear
//! acceleration within a step): those samples are the executed motion handed to the
//! servos ([`super::output`]).

use super::controls::Controls;
use super::rest::{linearized, orthonormal_modes};
use crate::dynamics::{DynamicsError, Newmark, NewmarkSettings, State};
use crate::fem::FeModel;
use crate::trajectory::TrajectorySample;
use nalgebra::DVector;

/// Settings of the replay and of its acceptance test (part of
/// [`super::OptimizeSettings`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VerifySettings {
    /// First (coarsest) replay step, s. Default 2.5e-4 (the first comparison is 0.25 ms
    /// against 0.125 ms).
    pub initial_step: f64,
    /// Smallest replay step, s. Default 3.125e-5.
    pub min_step: f64,
    /// Estimated error of the reported replay's tip history allowed, m. Default 5e-5.
    pub error_tolerance: f64,
    /// The replay holds when its final tip error is at most this, m. Default 5e-4.
    pub tip_tolerance: f64,
    /// ... its maximum tip distance from B over the window after t_f at most this, m.
    /// Default 5e-4.
    pub residual_tolerance: f64,
    /// ... and its path RMS at most this factor times the path tolerance (for a fixed ε:
    /// ∫ d² dt ≤ factor² ε). Default 1.05.
    pub path_factor: f64,
}

impl Default for VerifySettings {
    fn default() -> Self {
        VerifySettings {
            initial_step: 2.5e-4,
            min_step: 3.125e-5,
            error_tolerance: 5e-5,
            tip_tolerance: 5e-4,
            residual_tolerance: 5e-4,
            path_factor: 1.05,
        }
    }
}

/// What the replay shows.
#[derive(Debug, Clone)]
pub struct Replay {
    /// Step of the reported replay, s.
    pub step_s: f64,
    /// Estimated error of its tip history (max over the samples of the difference from the
    /// replay at twice the step, divided by 3), m.
    pub error_estimate_m: f64,
    /// Integration steps taken by all the replays of the step rule.
    pub steps_taken: usize,
    /// Distance of the tip from B at t_f, m.
    pub final_tip_error_m: f64,
    /// Maximum distance of the tip from B over [t_f, t_f + window], m.
    pub residual_vibration_m: f64,
    /// RMS and maximum perpendicular distance of the tip from AB over [0, t_f], m.
    pub path_rms_m: f64,
    pub path_max_m: f64,
    /// ∫ d² dt over [0, t_f] (trapezoid on the replay's steps), m²·s.
    pub path_integral: f64,
    /// Joint rates at t_f, rad/s.
    pub final_joint_rates: [f64; 2],
    /// The state at t_f.
    pub final_state: State,
    /// The motion at the output rate over [0, t_f + window] (q̈ from central differences
    /// of the sampled rates, as [`crate::dynamics::History::joint_accels_smoothed`]).
    pub samples: Vec<TrajectorySample>,
}

/// The maneuver a replay runs: model, start state, torque law, line and target.
pub struct ReplayCase<'a> {
    pub model: &'a FeModel,
    pub controls: &'a Controls,
    /// Full knot vectors of α_1, α_2.
    pub knots: &'a [Vec<f64>; 2],
    pub t_f: f64,
    /// Initial nodal angles (at rest).
    pub theta0: &'a DVector<f64>,
    /// Line start A and end B (the target).
    pub a: [f64; 2],
    pub b: [f64; 2],
    /// Window after t_f, s.
    pub window: f64,
    /// Output sample rate, Hz.
    pub rate_hz: f64,
    pub newmark: NewmarkSettings,
}

impl ReplayCase<'_> {
    fn torque(&self, t: f64) -> [f64; 2] {
        if !(0.0..=self.t_f).contains(&t) {
            return [0.0, 0.0];
        }
        let s = t / self.t_f;
        let tm = self.controls.torque_max;
        [
            tm[0] * self.controls.alpha(&self.knots[0], s).sin(),
            tm[1] * self.controls.alpha(&self.knots[1], s).sin(),
        ]
    }

    /// One replay at step `h`.
    pub fn run(&self, h: f64) -> Result<Replay, DynamicsError> {
        let model = self.model;
        let n = model.n;
        let mut nm = Newmark::new(model, self.newmark);
        let mut st = nm.start(
            model,
            0.0,
            self.theta0.clone(),
            DVector::zeros(n),
            self.torque(0.0),
        )?;
        let len = ((self.b[0] - self.a[0]).powi(2) + (self.b[1] - self.a[1]).powi(2))
            .sqrt()
            .max(1e-300);
        let nrm = [
            -(self.b[1] - self.a[1]) / len,
            (self.b[0] - self.a[0]) / len,
        ];
        let dist_line = |p: [f64; 2]| nrm[0] * (p[0] - self.a[0]) + nrm[1] * (p[1] - self.a[1]);
        let dist_b = |p: [f64; 2]| (p[0] - self.b[0]).hypot(p[1] - self.b[1]);
        let m1 = (self.t_f / h).ceil().max(1.0) as usize;
        let h1 = self.t_f / m1 as f64;
        let m2 = (self.window / h).ceil() as usize;
        let t_end = self.t_f + m2 as f64 * h;
        let dt_out = 1.0 / self.rate_hz;
        let n_out = (t_end / dt_out + 1e-9).floor() as usize + 1;
        let mut samples = Vec::with_capacity(n_out);
        let mut theta_i = DVector::zeros(n);
        let mut rate_i = DVector::zeros(n);
        let mut accel_i = DVector::zeros(n);
        let mut prev = st.clone();
        let sample = |prev: &State,
                      st: &State,
                      samples: &mut Vec<TrajectorySample>,
                      theta_i: &mut DVector<f64>,
                      rate_i: &mut DVector<f64>,
                      accel_i: &mut DVector<f64>| {
            let hh = st.t - prev.t;
            while samples.len() < n_out {
                let ts = samples.len() as f64 * dt_out;
                if ts > st.t + 1e-12 {
                    break;
                }
                let s = if hh > 0.0 {
                    ((ts - prev.t) / hh).clamp(0.0, 1.0)
                } else {
                    1.0
                };
                // Cubic Hermite in θ; θ̈ linear within the step, θ̇ its integral.
                let (s2, s3) = (s * s, s * s * s);
                let (h00, h10, h01, h11) = (
                    2.0 * s3 - 3.0 * s2 + 1.0,
                    s3 - 2.0 * s2 + s,
                    -2.0 * s3 + 3.0 * s2,
                    s3 - s2,
                );
                for i in 0..n {
                    theta_i[i] = h00 * prev.theta[i]
                        + h10 * hh * prev.rate[i]
                        + h01 * st.theta[i]
                        + h11 * hh * st.rate[i];
                    accel_i[i] = (1.0 - s) * prev.accel[i] + s * st.accel[i];
                    rate_i[i] = prev.rate[i]
                        + hh * (s * prev.accel[i] + 0.5 * s2 * (st.accel[i] - prev.accel[i]));
                }
                let q = model.joint_angles(theta_i);
                let qd = model.joint_rates(rate_i);
                let qa = model.joint_rates(accel_i);
                let tip = model.tip(theta_i);
                let tau = self.torque(ts);
                samples.push(TrajectorySample {
                    t: ts,
                    tau1: tau[0],
                    tau2: tau[1],
                    q1: q[0],
                    q2: q[1],
                    q1dot: qd[0],
                    q2dot: qd[1],
                    q1ddot: qa[0],
                    q2ddot: qa[1],
                    tip_x: tip[0],
                    tip_y: tip[1],
                });
            }
        };
        sample(
            &prev,
            &st,
            &mut samples,
            &mut theta_i,
            &mut rate_i,
            &mut accel_i,
        );
        let d0 = dist_line(model.tip(&st.theta));
        let mut sum = 0.5 * d0 * d0;
        let mut path_max = d0.abs();
        for k in 0..m1 {
            copy_state(&mut prev, &st);
            let tau = self.torque(if k + 1 == m1 {
                self.t_f
            } else {
                (k + 1) as f64 * h1
            });
            nm.step(model, &mut st, h1, tau)?;
            if k + 1 == m1 {
                st.t = self.t_f;
            }
            let d = dist_line(model.tip(&st.theta));
            sum += if k + 1 == m1 { 0.5 } else { 1.0 } * d * d;
            path_max = path_max.max(d.abs());
            sample(
                &prev,
                &st,
                &mut samples,
                &mut theta_i,
                &mut rate_i,
                &mut accel_i,
            );
        }
        let final_state = st.clone();
        let final_tip_error_m = dist_b(model.tip(&st.theta));
        let mut residual = final_tip_error_m;
        for _ in 0..m2 {
            copy_state(&mut prev, &st);
            nm.step(model, &mut st, h, [0.0, 0.0])?;
            residual = residual.max(dist_b(model.tip(&st.theta)));
            sample(
                &prev,
                &st,
                &mut samples,
                &mut theta_i,
                &mut rate_i,
                &mut accel_i,
            );
        }
        // q̈ at the samples: central differences of the sampled rates.
        let ns = samples.len();
        if ns >= 2 {
            let rates: Vec<[f64; 3]> = samples.iter().map(|s| [s.t, s.q1dot, s.q2dot]).collect();
            for (k, s) in samples.iter_mut().enumerate() {
                let (a, b) = (k.saturating_sub(1), (k + 1).min(ns - 1));
                let dt = rates[b][0] - rates[a][0];
                s.q1ddot = (rates[b][1] - rates[a][1]) / dt;
                s.q2ddot = (rates[b][2] - rates[a][2]) / dt;
            }
        }
        let path_integral = h1 * sum;
        Ok(Replay {
            step_s: h,
            error_estimate_m: f64::NAN,
            steps_taken: m1 + m2,
            final_tip_error_m,
            residual_vibration_m: residual,
            path_rms_m: (path_integral / self.t_f).sqrt(),
            path_max_m: path_max,
            path_integral,
            final_joint_rates: model.joint_rates(&final_state.rate),
            final_state,
            samples,
        })
    }

    /// The replay by the step rule of the module documentation.
    pub fn converged(&self, settings: &VerifySettings) -> Result<Replay, DynamicsError> {
        let mut h = settings.initial_step;
        let mut coarse = self.run(h)?;
        let mut steps = coarse.steps_taken;
        loop {
            h *= 0.5;
            let mut fine = self.run(h)?;
            steps += fine.steps_taken;
            let diff = coarse
                .samples
                .iter()
                .zip(&fine.samples)
                .map(|(a, b)| (a.tip_x - b.tip_x).hypot(a.tip_y - b.tip_y))
                .fold(0.0, f64::max)
                .max((coarse.final_tip_error_m - fine.final_tip_error_m).abs());
            fine.error_estimate_m = diff / 3.0;
            fine.steps_taken = steps;
            if fine.error_estimate_m <= settings.error_tolerance
                || h * 0.5 < settings.min_step * (1.0 - 1e-9)
            {
                return Ok(fine);
            }
            coarse = fine;
        }
    }
}

impl Replay {
    /// The rows of the acceptance test that fail, in words (empty: the replay holds).
    /// `path_rms_tolerance`: the path tolerance as an RMS over [0, t_f], m.
    pub fn failures(&self, settings: &VerifySettings, path_rms_tolerance: f64) -> Vec<String> {
        let mut out = Vec::new();
        let mm = |v: f64| v * 1e3;
        // NaN fails too.
        let over = |v: f64, limit: f64| v.is_nan() || v > limit;
        if over(self.final_tip_error_m, settings.tip_tolerance) {
            out.push(format!(
                "final tip error {:.3} mm > {:.3} mm by {:.3} mm",
                mm(self.final_tip_error_m),
                mm(settings.tip_tolerance),
                mm(self.final_tip_error_m - settings.tip_tolerance)
            ));
        }
        if over(self.residual_vibration_m, settings.residual_tolerance) {
            out.push(format!(
                "residual vibration {:.3} mm > {:.3} mm by {:.3} mm",
                mm(self.residual_vibration_m),
                mm(settings.residual_tolerance),
                mm(self.residual_vibration_m - settings.residual_tolerance)
            ));
        }
        let limit = settings.path_factor * path_rms_tolerance;
        if over(self.path_rms_m, limit) {
            out.push(format!(
                "path RMS {:.4} mm > {:.4} mm by {:.4} mm",
                mm(self.path_rms_m),
                mm(limit),
                mm(self.path_rms_m - limit)
            ));
        }
        out
    }
}

/// One mode of the linearized arm at B (hub and elbow free) and how much it rings after
/// t_f in a replay.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ModeRing {
    /// Natural frequency, Hz (0 for the two rigid-body modes).
    pub hz: f64,
    /// Amplitude of the tip motion it carries after t_f, m: √(a² + (ȧ/ω)²) |∂r_tip/∂θ φ|
    /// for a flexible mode (modal coordinate a = φᵀ M (θ − θ_B), ȧ = φᵀ M θ̇); for a rigid
    /// mode the tip distance it travels in the window at its rate, |ȧ| window |∂r_tip/∂θ φ|.
    pub tip_amplitude_m: f64,
}

/// The state at t_f projected on the design modes at B: every mode (rigid ones first)
/// with the tip motion it carries.
pub fn mode_rings(
    model: &FeModel,
    theta_end: &DVector<f64>,
    state: &State,
    window: f64,
) -> Result<Vec<ModeRing>, super::rest::RestError> {
    let (m, k) = linearized(model, theta_end);
    let (hz, phi) = orthonormal_modes(&m, &k)?;
    let dtheta = &state.theta - theta_end;
    let md = &m * &dtheta;
    let mv = &m * &state.rate;
    // ∂r_tip/∂θ at θ_B.
    let n = model.n;
    let (mut jx, mut jy) = (DVector::zeros(n), DVector::zeros(n));
    for i in 0..n {
        let (s, c) = theta_end[i].sin_cos();
        jx[i] = -model.tip_coeff[i] * s;
        jy[i] = model.tip_coeff[i] * c;
    }
    let mut out = Vec::with_capacity(n);
    for (i, &f) in hz.iter().enumerate() {
        let col = phi.column(i);
        let a = col.dot(&md);
        let ad = col.dot(&mv);
        let gain = col.dot(&jx).hypot(col.dot(&jy));
        let amp = if i < 2 {
            ad.abs() * window
        } else {
            let w = 2.0 * std::f64::consts::PI * f;
            a.hypot(ad / w)
        };
        out.push(ModeRing {
            hz: if i < 2 { 0.0 } else { f },
            tip_amplitude_m: amp * gain,
        });
    }
    Ok(out)
}

/// `dst` ← `src` without allocating.
fn copy_state(dst: &mut State, src: &State) {
    dst.t = src.t;
    dst.theta.copy_from(&src.theta);
    dst.rate.copy_from(&src.rate);
    dst.accel.copy_from(&src.accel);
}
