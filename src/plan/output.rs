//! The optimum's figures and files: constraint values at t_f, the residual vibration after
//! t_f, the 1 kHz trajectory and the JSON summary.
//!
//! The trajectory is the executed motion: the replay in continuous time of [`super::verify`]
//! (the torque law of Eq. (2), τ_i(t) = τ_i,max sin α_i(t/t_f), zero after t_f, on the
//! design model at a converged step) sampled at the output rate, up to the first sample at
//! or after t_f. The constraint figures of the summary are those of the optimized
//! transcription (N steps over [0, t_f]), and `residual_vibration_m` is its continuation
//! with zero torque at the same step; the replay's figures are reported beside them
//! (`replay_*`), and they decide whether the optimum holds.

use super::controls::Controls;
use super::homotopy::InnerSolve;
use super::problem::SlewProblem;
use super::result::{OptimizeResult, Shape, WorkCounts};
use super::verify::{mode_rings, ReplayCase};
use super::OptimizeSettings;
use super::PlanStatus;
use crate::dynamics::{History, Newmark, State};
use crate::trajectory::{Trajectory, TrajectorySample};

pub(crate) struct Meta {
    pub status: PlanStatus,
    pub newton_status: Option<rqp::Status>,
    pub newton_iterations: usize,
    pub rigid_bound_t_f: f64,
    pub iterations: usize,
    pub solve_seconds: f64,
    pub work: WorkCounts,
    pub constraints: Vec<(String, f64)>,
    pub violations: Vec<String>,
    pub search: Vec<InnerSolve>,
    pub search_bracket: [f64; 2],
    pub rqp_status: Option<rqp::Status>,
    pub rqp_iterations: usize,
    pub stopped: bool,
}

/// The torque law of Eq. (2) for full knot vectors `knots` and final time `t_f`:
/// τ_i(t) = τ_i,max sin α_i(t/t_f) on [0, t_f], zero outside.
pub fn torque_law<'a>(
    controls: &'a Controls,
    knots: &[Vec<f64>; 2],
    t_f: f64,
) -> impl Fn(f64) -> [f64; 2] + 'a {
    let knots = knots.clone();
    move |t: f64| {
        if !(0.0..=t_f).contains(&t) {
            return [0.0, 0.0];
        }
        let s = t / t_f;
        let tm = controls.torque_max;
        [
            tm[0] * controls.alpha(&knots[0], s).sin(),
            tm[1] * controls.alpha(&knots[1], s).sin(),
        ]
    }
}

/// Full knot vectors (fixed zeros at the ends) from a decision vector.
pub fn knots_of(controls: &Controls, x: &[f64]) -> [Vec<f64>; 2] {
    let f = controls.free_per_joint();
    [
        controls.knot_values(&x[1..1 + f]),
        controls.knot_values(&x[1 + f..1 + 2 * f]),
    ]
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// Max distance of the tip from `target` while the arm moves freely (zero torque) from
/// `state` for `window` seconds at step `dt`.
pub fn residual_vibration(
    problem: &SlewProblem,
    settings: &OptimizeSettings,
    state: &State,
    dt: f64,
    window: f64,
) -> Result<f64, crate::dynamics::DynamicsError> {
    let model = &problem.sim.model;
    let mut nm = Newmark::new(model, settings.newmark);
    let mut st = nm.start(
        model,
        state.t,
        state.theta.clone(),
        state.rate.clone(),
        [0.0, 0.0],
    )?;
    let steps = (window / dt).ceil() as usize;
    let mut worst = dist(model.tip(&st.theta), problem.target);
    for _ in 0..steps {
        nm.step(model, &mut st, dt, [0.0, 0.0])?;
        worst = worst.max(dist(model.tip(&st.theta), problem.target));
    }
    Ok(worst)
}

fn switch_times(t: &[f64], v: &[f64], threshold: f64) -> Vec<f64> {
    let mut out = Vec::new();
    let mut last: Option<(f64, f64)> = None; // (t, v) of the last sample above threshold
    for (&ti, &vi) in t.iter().zip(v) {
        if vi.abs() < threshold {
            continue;
        }
        if let Some((tl, vl)) = last {
            if vl.signum() != vi.signum() {
                // zero crossing between the two, linearly
                out.push(tl + (ti - tl) * vl.abs() / (vl.abs() + vi.abs()));
            }
        }
        last = Some((ti, vi));
    }
    out
}

fn shape(traj: &Trajectory, t_f: f64, tau_max: [f64; 2]) -> Shape {
    let s: Vec<&TrajectorySample> = traj.samples.iter().filter(|s| s.t <= t_f).collect();
    let n = s.len().max(1) as f64;
    let t: Vec<f64> = s.iter().map(|x| x.t).collect();
    let tau1: Vec<f64> = s.iter().map(|x| x.tau1).collect();
    let tau2: Vec<f64> = s.iter().map(|x| x.tau2).collect();
    let q2: Vec<f64> = s.iter().map(|x| x.q2).collect();
    let sat = tau1.iter().filter(|v| v.abs() >= 0.99 * tau_max[0]).count() as f64 / n;
    let act = tau2.iter().filter(|v| v.abs() >= 0.1 * tau_max[1]).count() as f64 / n;
    let q20 = q2.first().copied().unwrap_or(0.0);
    // Least squares c for q2 − q20 ≈ c (1 − cos 2πt/t_f), and R².
    let basis: Vec<f64> = t
        .iter()
        .map(|&ti| 1.0 - (2.0 * std::f64::consts::PI * ti / t_f).cos())
        .collect();
    let y: Vec<f64> = q2.iter().map(|v| v - q20).collect();
    let bb: f64 = basis.iter().map(|b| b * b).sum();
    let by: f64 = basis.iter().zip(&y).map(|(b, y)| b * y).sum();
    let c = if bb > 0.0 { by / bb } else { 0.0 };
    let mean = q2.iter().sum::<f64>() / n;
    let ss_tot: f64 = q2.iter().map(|v| (v - mean).powi(2)).sum();
    let ss_res: f64 = basis.iter().zip(&y).map(|(b, y)| (y - c * b).powi(2)).sum();
    Shape {
        hub_saturation_fraction: sat,
        hub_switch_times: switch_times(&t, &tau1, 0.05 * tau_max[0]),
        elbow_active_fraction: act,
        elbow_switch_times: switch_times(&t, &tau2, 0.05 * tau_max[1]),
        q2_min_deg: q2
            .iter()
            .cloned()
            .fold(f64::INFINITY, f64::min)
            .to_degrees(),
        q2_max_deg: q2
            .iter()
            .cloned()
            .fold(f64::NEG_INFINITY, f64::max)
            .to_degrees(),
        q2_versine_r2: if ss_tot > 0.0 {
            1.0 - ss_res / ss_tot
        } else {
            1.0
        },
    }
}

/// The trajectory from a simulated history and the torque law.
pub fn trajectory_from_history(h: &History, law: &dyn Fn(f64) -> [f64; 2]) -> Trajectory {
    let [q1ddot, q2ddot] = h.joint_accels_smoothed();
    let samples = (0..h.t.len())
        .map(|i| {
            let tau = law(h.t[i]);
            TrajectorySample {
                t: h.t[i],
                tau1: tau[0],
                tau2: tau[1],
                q1: h.q1[i],
                q2: h.q2[i],
                q1dot: h.q1dot[i],
                q2dot: h.q2dot[i],
                q1ddot: q1ddot[i],
                q2ddot: q2ddot[i],
                tip_x: h.tip_x[i],
                tip_y: h.tip_y[i],
            }
        })
        .collect();
    Trajectory { samples }
}

pub(crate) fn finish(
    settings: &OptimizeSettings,
    problem: &mut SlewProblem,
    x: &[f64],
    meta: Meta,
) -> Result<OptimizeResult, super::PlanError> {
    let x = x.to_vec();
    let t_f = x[0];
    let pass = problem.sim.run(&x, false)?.clone();
    let model = &problem.sim.model;
    let tip = model.tip(&pass.theta);
    let final_state = State {
        t: t_f,
        theta: pass.theta.clone(),
        rate: pass.rate.clone(),
        accel: pass.accel.clone(),
    };
    let dt = t_f / settings.steps as f64;
    let vib = residual_vibration(
        problem,
        settings,
        &final_state,
        dt,
        settings.vibration_window,
    )
    .map_err(super::SimError::from)?;
    // The replay in continuous time: the verification, and the executed motion at the
    // output rate.
    let controls = &problem.sim.controls;
    let knots = knots_of(controls, &x);
    let h_out = 1.0 / settings.output_rate_hz;
    let model = &problem.sim.model;
    let case = ReplayCase {
        model,
        controls,
        knots: &knots,
        t_f,
        theta0: &problem.sim.theta0,
        a: problem.sim.line_start(),
        b: problem.target,
        window: settings.vibration_window,
        rate_hz: settings.output_rate_hz,
        newmark: settings.newmark,
    };
    let replay = case
        .converged(&settings.verify)
        .map_err(super::SimError::from)?;
    let replay_failures = replay.failures(&settings.verify, settings.path.rms(t_f));
    let replay_modes = mode_rings(
        model,
        &problem.rest.theta_end,
        &replay.final_state,
        settings.vibration_window,
    )?;
    let duration = (t_f / h_out - 1e-9).ceil() * h_out;
    let mut traj = Trajectory {
        samples: replay.samples.clone(),
    };
    traj.samples.retain(|s| s.t <= duration + 1e-9);
    let failed = |reason: String| PlanStatus::Feasible {
        reason: format!(
            "the replay at a {:.4} ms step does not hold: {}; {reason}",
            replay.step_s * 1e3,
            replay_failures.join("; ")
        ),
    };
    let status = match meta.status {
        PlanStatus::Converged { reason } | PlanStatus::Feasible { reason }
            if !replay_failures.is_empty() =>
        {
            failed(reason)
        }
        s => s,
    };
    let tau_max = controls.torque_max;
    let shape = shape(&traj, t_f, tau_max);
    let qr = model.joint_rates(&pass.rate);
    let qa = model.joint_rates(&pass.accel);
    Ok(OptimizeResult {
        status,
        newton_status: meta.newton_status,
        newton_iterations: meta.newton_iterations,
        rest: problem.rest.condition,
        t_f,
        rigid_bound_t_f: meta.rigid_bound_t_f,
        knots,
        iterations: meta.iterations,
        solve_seconds: meta.solve_seconds,
        work: meta.work,
        final_tip_error_m: dist(tip, problem.target),
        final_joint_rates: qr,
        final_joint_accels: qa,
        path_rms_m: (pass.path_integral / t_f).sqrt(),
        path_max_m: pass.path_max,
        residual_vibration_m: vib,
        replay_final_tip_error_m: replay.final_tip_error_m,
        replay_residual_vibration_m: replay.residual_vibration_m,
        replay_path_rms_m: replay.path_rms_m,
        replay_path_max_m: replay.path_max_m,
        replay_final_joint_rates: replay.final_joint_rates,
        replay_step_s: replay.step_s,
        replay_error_estimate_m: replay.error_estimate_m,
        replay_steps: replay.steps_taken,
        replay_failures,
        replay_modes,
        levels: Vec::new(),
        stopped: meta.stopped,
        constraints: meta.constraints,
        violations: meta.violations,
        constrained_modes_hz: problem.rest.constrained_hz.clone(),
        search: meta.search,
        search_bracket: meta.search_bracket,
        rqp_status: meta.rqp_status,
        rqp_iterations: meta.rqp_iterations,
        shape,
        history: Vec::new(),
        trajectory: traj,
        x,
    })
}
