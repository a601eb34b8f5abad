//! Fixed-step simulation of Eq. (1) with recorded histories.

use super::{DynamicsError, Newmark, NewmarkSettings, State};
use crate::fem::residual::Trig;
use crate::fem::FeModel;
use nalgebra::DMatrix;

/// Histories recorded at every step (index 0 is the initial state).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct History {
    /// Time, s.
    pub t: Vec<f64>,
    /// Joint torques applied at each time, N·m.
    pub tau1: Vec<f64>,
    pub tau2: Vec<f64>,
    /// Joint angles, rad; rates, rad/s; accelerations, rad/s².
    pub q1: Vec<f64>,
    pub q2: Vec<f64>,
    pub q1dot: Vec<f64>,
    pub q2dot: Vec<f64>,
    pub q1ddot: Vec<f64>,
    pub q2ddot: Vec<f64>,
    /// Tip position, m.
    pub tip_x: Vec<f64>,
    pub tip_y: Vec<f64>,
    /// Total mechanical energy T + U, J.
    pub energy: Vec<f64>,
    /// Work done by the joint torques since the start (trapezoid rule), J.
    pub work: Vec<f64>,
    /// Energy dissipated by damping and joint friction since the start (trapezoid rule), J.
    pub dissipated: Vec<f64>,
    /// Nodal angles, one column per recorded time (n × len).
    pub theta: DMatrix<f64>,
    /// Newton iterations over all steps.
    pub newton_iterations: usize,
}

impl History {
    fn with_capacity(n: usize, len: usize) -> History {
        let v = || Vec::with_capacity(len);
        History {
            t: v(),
            tau1: v(),
            tau2: v(),
            q1: v(),
            q2: v(),
            q1dot: v(),
            q2dot: v(),
            q1ddot: v(),
            q2ddot: v(),
            tip_x: v(),
            tip_y: v(),
            energy: v(),
            work: v(),
            dissipated: v(),
            theta: DMatrix::zeros(n, len),
            newton_iterations: 0,
        }
    }

    /// Record state `s`, whose trigonometry is `trig`.
    fn record(
        &mut self,
        model: &FeModel,
        trig: &Trig,
        s: &State,
        tau: [f64; 2],
        work: f64,
        dissipated: f64,
    ) {
        let k = self.t.len();
        let q = model.joint_angles(&s.theta);
        let qd = model.joint_rates(&s.rate);
        let qdd = model.joint_rates(&s.accel);
        let tip = model.tip_trig(trig);
        self.t.push(s.t);
        self.tau1.push(tau[0]);
        self.tau2.push(tau[1]);
        self.q1.push(q[0]);
        self.q2.push(q[1]);
        self.q1dot.push(qd[0]);
        self.q2dot.push(qd[1]);
        self.q1ddot.push(qdd[0]);
        self.q2ddot.push(qdd[1]);
        self.tip_x.push(tip[0]);
        self.tip_y.push(tip[1]);
        self.energy
            .push(model.kinetic_energy_trig(trig, &s.rate) + model.strain_energy_trig(trig));
        self.work.push(work);
        self.dissipated.push(dissipated);
        self.theta.set_column(k, &s.theta);
    }

    /// Joint accelerations free of the stiff modes' step-to-step ringing, rad/s²: the
    /// central difference of the joint rates, (q̇_{k+1} − q̇_{k−1}) / (t_{k+1} − t_{k−1}), which
    /// for the average-acceleration rule is the weighted mean (θ̈_{k−1} + 2θ̈_k + θ̈_{k+1})/4 on
    /// a uniform grid (one-sided at the ends). Modes far above 1/dt (the stiff brackets') make
    /// the raw θ̈ alternate in sign from step to step; this mean cancels that.
    pub fn joint_accels_smoothed(&self) -> [Vec<f64>; 2] {
        let n = self.len();
        let mut out = [vec![0.0; n], vec![0.0; n]];
        if n < 2 {
            return [self.q1ddot.clone(), self.q2ddot.clone()];
        }
        for (j, qd) in [&self.q1dot, &self.q2dot].into_iter().enumerate() {
            for (k, o) in out[j].iter_mut().enumerate() {
                let (a, b) = (k.saturating_sub(1), (k + 1).min(n - 1));
                *o = (qd[b] - qd[a]) / (self.t[b] - self.t[a]);
            }
        }
        out
    }

    /// Number of recorded instants.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// True when nothing was recorded.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }
}

/// Integrate from `initial` for `duration` with steps of `dt` (the last step shortened to end
/// exactly at `duration`), under torques `torque(t)` evaluated at each step's end, recording
/// every step.
///
/// Work and dissipation are accumulated consistently with the average-acceleration rule
/// (ΔW = ½(τ_k + τ_{k+1})·(q_{k+1} − q_k); ΔD = dt·P_loss(½(θ̇_k + θ̇_{k+1}))), so that for an
/// undamped linear system T + U − W is conserved to round-off.
pub fn simulate(
    model: &FeModel,
    initial: &State,
    torque: &dyn Fn(f64) -> [f64; 2],
    dt: f64,
    duration: f64,
    settings: NewmarkSettings,
) -> Result<History, DynamicsError> {
    if !(dt > 0.0 && dt.is_finite()) {
        return Err(DynamicsError::Setting(format!(
            "time step {dt} s: must be a positive number"
        )));
    }
    if !(duration >= 0.0 && duration.is_finite()) {
        return Err(DynamicsError::Setting(format!(
            "duration {duration} s: must be a non-negative number"
        )));
    }
    let steps = (duration / dt - 1e-9).ceil().max(0.0) as usize;
    if steps > 50_000_000 {
        return Err(DynamicsError::Setting(format!(
            "{steps} steps of {dt} s over {duration} s: at most 5e7 steps"
        )));
    }
    let mut nm = Newmark::new(model, settings);
    let tau0 = torque(initial.t);
    let mut state = nm.start(
        model,
        initial.t,
        initial.theta.clone(),
        initial.rate.clone(),
        tau0,
    )?;
    let mut h = History::with_capacity(model.n, steps + 1);
    h.record(model, &Trig::of(&state.theta), &state, tau0, 0.0, 0.0);
    let mut prev_rate = state.rate.clone();
    let (mut work, mut dissipated, mut tau_prev) = (0.0, 0.0, tau0);
    let mut q_prev = model.joint_angles(&state.theta);
    let t_end = initial.t + duration;
    for k in 0..steps {
        let h_step = if k + 1 == steps { t_end - state.t } else { dt };
        let tau = torque(state.t + h_step);
        prev_rate.copy_from(&state.rate);
        let stats = nm.step(model, &mut state, h_step, tau)?;
        h.newton_iterations += stats.iterations;
        let q = model.joint_angles(&state.theta);
        work += 0.5
            * ((tau_prev[0] + tau[0]) * (q[0] - q_prev[0])
                + (tau_prev[1] + tau[1]) * (q[1] - q_prev[1]));
        prev_rate += &state.rate;
        prev_rate *= 0.5;
        dissipated += h_step * model.dissipated_power(&prev_rate);
        h.record(model, nm.trig(), &state, tau, work, dissipated);
        tau_prev = tau;
        q_prev = q;
    }
    Ok(h)
}
