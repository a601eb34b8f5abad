//! The transcription of the minimum-time problem: N fixed Newmark steps of Eq. (1) over
//! [0, t_f] under the torques of Eq. (2), with forward sensitivities of the whole
//! Newmark–Newton recursion with respect to the decision vector p = (t_f, α knots).
//!
//! Newmark (γ, β), dt = t_f / N:
//!
//! ```text
//!     θ_{k+1} = θ_k + dt θ̇_k + dt² [(½ − β) θ̈_k + β θ̈_{k+1}]
//!     θ̇_{k+1} = θ̇_k + dt [(1 − γ) θ̈_k + γ θ̈_{k+1}]
//!     r(θ_{k+1}, θ̇_{k+1}, θ̈_{k+1}) = B τ(σ_{k+1}),   σ_{k+1} = (k + 1)/N.
//! ```
//!
//! Differentiating the converged step gives, for the n × P sensitivity matrices
//! S = ∂(·)/∂p, with the predictors P_θ, P_θ̇ (every term but the β dt² S_θ̈,{k+1} and
//! γ dt S_θ̈,{k+1} ones, plus the explicit dependence on dt for the t_f column),
//!
//! ```text
//!     (∂r/∂θ̈ + γ dt ∂r/∂θ̇ + β dt² ∂r/∂θ) S_θ̈,{k+1} = B ∂τ_{k+1}/∂p − ∂r/∂θ P_θ − ∂r/∂θ̇ P_θ̇,
//! ```
//!
//! solved for all P columns at once (one dense multi-right-hand-side LU solve per step).
//! Torques depend on σ only, so t_f enters through dt alone. The path integral
//! ∫ d² dt is the trapezoid rule over the steps, d = n̂ · (r_tip − A).

use super::controls::Controls;
use crate::dynamics::lu::DenseLu;
use crate::dynamics::{DynamicsError, Newmark, NewmarkSettings, State};
use crate::fem::residual::Trig;
use crate::fem::FeModel;
use nalgebra::{DMatrix, DVector};
use std::time::{Duration, Instant};

/// A simulation that failed.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    #[error(transparent)]
    Dynamics(#[from] DynamicsError),
    #[error("sensitivities: the Newmark step Jacobian is singular at step {step} (t = {t:.6} s)")]
    SingularJacobian { step: usize, t: f64 },
}

/// Where each decision variable sits in x: `x[0] = t_f`, then the K − 2 free knots of α_1,
/// then those of α_2.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Layout {
    /// Free knots per joint (K − 2).
    pub free: usize,
}

impl Layout {
    /// Number of decision variables, 1 + 2 (K − 2).
    pub fn len(&self) -> usize {
        1 + 2 * self.free
    }

    pub fn is_empty(&self) -> bool {
        false
    }

    /// Index in x of free knot `j` (1 ≤ j ≤ K − 2, knot numbering) of joint `joint`.
    pub fn knot(&self, joint: usize, j: usize) -> usize {
        1 + joint * self.free + (j - 1)
    }
}

/// The end state of one simulation and, when asked, its sensitivities.
#[derive(Debug, Clone)]
pub struct Pass {
    pub theta: DVector<f64>,
    pub rate: DVector<f64>,
    pub accel: DVector<f64>,
    /// ∂θ_N/∂p, n × P (zero when sensitivities were not asked).
    pub s_theta: DMatrix<f64>,
    pub s_rate: DMatrix<f64>,
    pub s_accel: DMatrix<f64>,
    /// ∫ d² dt over [0, t_f] (trapezoid), m²·s.
    pub path_integral: f64,
    /// ∂(∫ d² dt)/∂p.
    pub path_grad: DVector<f64>,
    /// max |d| over the steps, m.
    pub path_max: f64,
    /// d at each of the N + 1 step times, m.
    pub path_d: Vec<f64>,
    /// ∂d_k/∂p, (N + 1) × P (filled with sensitivities only).
    pub path_jac: DMatrix<f64>,
}

/// Corrections added to every pass (defect correction): at the point x_c where they were
/// measured, a simulation of the same torque law at a converged step (the replay's) minus
/// this transcription's. With them the rows of Eq. (3) are those of the converged
/// simulation at x_c and, to first order in x − x_c, near it; the sensitivities stay the
/// transcription's.
#[derive(Debug, Clone, PartialEq)]
pub struct Defect {
    /// End state: θ, θ̇, θ̈ at t_f.
    pub theta: DVector<f64>,
    pub rate: DVector<f64>,
    pub accel: DVector<f64>,
    /// Distance from the line at the N + 1 step times, m.
    pub path_d: Vec<f64>,
    /// ∫ d² dt of the converged simulation minus the trapezoid rule of its distances on
    /// the N + 1 step times, m²·s.
    pub path_quadrature: f64,
    /// Steps of the converged simulation over [0, t_f] (a multiple of N).
    pub fine_steps: usize,
}

/// Time spent and work done by the simulator.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SimCounts {
    /// Simulations of the N steps.
    pub simulations: usize,
    /// Of which with sensitivities.
    pub sensitivity_passes: usize,
    /// Newton iterations over all steps.
    pub newton_iterations: usize,
    /// Wall time in the Newmark steps.
    pub simulation_time: Duration,
    /// Wall time in the sensitivity recursion.
    pub sensitivity_time: Duration,
}

impl SimCounts {
    /// Add another simulator's counts.
    pub fn add(&mut self, o: &SimCounts) {
        self.simulations += o.simulations;
        self.sensitivity_passes += o.sensitivity_passes;
        self.newton_iterations += o.newton_iterations;
        self.simulation_time += o.simulation_time;
        self.sensitivity_time += o.sensitivity_time;
    }
}

/// The discretized dynamics of the problem with its workspace (no allocation per step).
#[derive(Clone)]
pub struct Simulator {
    pub model: FeModel,
    pub controls: Controls,
    pub layout: Layout,
    /// Newmark steps N over [0, t_f].
    pub steps: usize,
    pub newmark_settings: NewmarkSettings,
    /// Initial nodal angles (undeformed arm at the start configuration).
    pub theta0: DVector<f64>,
    /// Corrections added to every pass ([`Defect`]; `None`: the plain transcription).
    pub defect: Option<Defect>,
    /// Line start A, end B and unit normal n̂.
    line_a: [f64; 2],
    line_b: [f64; 2],
    line_n: [f64; 2],
    newmark: Newmark,
    /// Interpolation weights of every knot at every step, (N + 1) × K row-major.
    weights: Vec<f64>,
    counts: SimCounts,
    // Workspace.
    jt: DMatrix<f64>,
    jv: DMatrix<f64>,
    ja: DMatrix<f64>,
    jeff: DMatrix<f64>,
    jinv: DMatrix<f64>,
    lu: DenseLu,
    trig: Trig,
    rhs: DMatrix<f64>,
    prev_rate: DVector<f64>,
    prev_accel: DVector<f64>,
    dgrad: DVector<f64>,
    prow: DVector<f64>,
    dweights: DVector<f64>,
    pass: Pass,
}

impl Simulator {
    /// A simulator of `steps` Newmark steps from rest at `theta0`, the tip tracked against
    /// the line from `a` to `b`.
    pub fn new(
        model: FeModel,
        controls: Controls,
        steps: usize,
        newmark_settings: NewmarkSettings,
        theta0: DVector<f64>,
        a: [f64; 2],
        b: [f64; 2],
    ) -> Simulator {
        let n = model.n;
        let layout = Layout {
            free: controls.free_per_joint(),
        };
        let p = layout.len();
        let k = controls.knots();
        let mut weights = vec![0.0; (steps + 1) * k];
        for (i, w) in weights.chunks_mut(k).enumerate() {
            controls.weights(i as f64 / steps as f64, w);
        }
        let len = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2))
            .sqrt()
            .max(1e-300);
        let u = [(b[0] - a[0]) / len, (b[1] - a[1]) / len];
        let newmark = Newmark::new(&model, newmark_settings);
        let z = || DMatrix::zeros(n, n);
        let pass = Pass {
            theta: DVector::zeros(n),
            rate: DVector::zeros(n),
            accel: DVector::zeros(n),
            s_theta: DMatrix::zeros(n, p),
            s_rate: DMatrix::zeros(n, p),
            s_accel: DMatrix::zeros(n, p),
            path_integral: 0.0,
            path_grad: DVector::zeros(p),
            path_max: 0.0,
            path_d: vec![0.0; steps + 1],
            path_jac: DMatrix::zeros(steps + 1, p),
        };
        Simulator {
            controls,
            layout,
            steps,
            newmark_settings,
            theta0,
            defect: None,
            line_a: a,
            line_b: b,
            line_n: [-u[1], u[0]],
            newmark,
            weights,
            counts: SimCounts::default(),
            jt: z(),
            jv: z(),
            ja: z(),
            jeff: z(),
            jinv: z(),
            lu: DenseLu::new(n),
            trig: Trig::of(&DVector::zeros(n)),
            rhs: DMatrix::zeros(n, p),
            prev_rate: DVector::zeros(n),
            prev_accel: DVector::zeros(n),
            dgrad: DVector::zeros(n),
            prow: DVector::zeros(p),
            dweights: DVector::zeros(steps + 1),
            pass,
            model,
        }
    }

    /// The line's start A, m.
    pub fn line_start(&self) -> [f64; 2] {
        self.line_a
    }

    pub fn counts(&self) -> SimCounts {
        self.counts
    }

    /// Counts from zero.
    pub fn reset_counts(&mut self) {
        self.counts = SimCounts::default();
    }

    /// α of both joints at step `k` (σ = k/N) from the decision vector.
    fn alphas(&self, x: &[f64], k: usize) -> [f64; 2] {
        let kk = self.controls.knots();
        let w = &self.weights[k * kk..(k + 1) * kk];
        let mut a = [0.0; 2];
        for (joint, aj) in a.iter_mut().enumerate() {
            for j in 1..kk - 1 {
                *aj += w[j] * x[self.layout.knot(joint, j)];
            }
        }
        a
    }

    /// Joint torques at step k.
    pub fn torque_at_step(&self, x: &[f64], k: usize) -> [f64; 2] {
        let a = self.alphas(x, k);
        let tm = self.controls.torque_max;
        [tm[0] * a[0].sin(), tm[1] * a[1].sin()]
    }

    /// Perpendicular distance of the tip from the line and its gradient w.r.t. θ
    /// (written into `grad`).
    fn distance(
        tip_coeff: &DVector<f64>,
        line_n: [f64; 2],
        line_a: [f64; 2],
        theta: &DVector<f64>,
        grad: &mut DVector<f64>,
    ) -> f64 {
        let [nx, ny] = line_n;
        let mut tip = [0.0; 2];
        for i in 0..theta.len() {
            let (s, co) = theta[i].sin_cos();
            tip[0] += tip_coeff[i] * co;
            tip[1] += tip_coeff[i] * s;
            grad[i] = tip_coeff[i] * (-nx * s + ny * co);
        }
        nx * (tip[0] - line_a[0]) + ny * (tip[1] - line_a[1])
    }

    /// Simulate the N steps at decision vector x; with `sensitivities`, also propagate
    /// ∂/∂x. The result stays in the simulator ([`Simulator::pass`]).
    pub fn run(&mut self, x: &[f64], sensitivities: bool) -> Result<&Pass, SimError> {
        assert_eq!(x.len(), self.layout.len());
        let t_f = x[0];
        let n_steps = self.steps;
        let dt = t_f / n_steps as f64;
        let ddt = 1.0 / n_steps as f64; // ∂dt/∂t_f
        let (gamma, beta) = (self.newmark_settings.gamma, self.newmark_settings.beta);
        let tm = self.controls.torque_max;
        let kk = self.controls.knots();
        self.counts.simulations += 1;
        if sensitivities {
            self.counts.sensitivity_passes += 1;
        }
        let t0 = Instant::now();
        let zero_rate = DVector::zeros(self.model.n);
        let mut state: State = self.newmark.start(
            &self.model,
            0.0,
            self.theta0.clone(),
            zero_rate,
            self.torque_at_step(x, 0),
        )?;
        let mut sim_time = t0.elapsed();
        let mut sens_time = Duration::ZERO;
        self.pass.s_theta.fill(0.0);
        self.pass.s_rate.fill(0.0);
        self.pass.s_accel.fill(0.0);
        self.pass.path_grad.fill(0.0);
        // The distance gradient lives in `self.dgrad` throughout (a failed step leaves the
        // simulator whole for the next run).
        let d0 = Self::distance(
            &self.model.tip_coeff,
            self.line_n,
            self.line_a,
            &state.theta,
            &mut self.dgrad,
        );
        let mut sum_d2 = 0.5 * d0 * d0;
        self.pass.path_d[0] = d0;
        self.pass.path_jac.fill(0.0);
        let mut path_max = d0.abs();
        for k in 0..n_steps {
            let tau = self.torque_at_step(x, k + 1);
            let ts = Instant::now();
            if sensitivities {
                self.prev_rate.copy_from(&state.rate);
                self.prev_accel.copy_from(&state.accel);
            }
            let stats = self.newmark.step(&self.model, &mut state, dt, tau)?;
            self.counts.newton_iterations += stats.iterations;
            let tsens = Instant::now();
            sim_time += tsens - ts;
            let w_end = if k + 1 == n_steps { 0.5 } else { 1.0 };
            let d = Self::distance(
                &self.model.tip_coeff,
                self.line_n,
                self.line_a,
                &state.theta,
                &mut self.dgrad,
            );
            sum_d2 += w_end * d * d;
            path_max = path_max.max(d.abs());
            self.pass.path_d[k + 1] = d;
            if sensitivities {
                self.sensitivity_step(&state, dt, ddt, gamma, beta, tm, kk, x, k + 1)?;
                // ∂d/∂p = (∂d/∂θ)ᵀ S_θ;  ∂(Σ w d²)/∂p += 2 w d ∂d/∂p
                self.prow.gemv_tr(1.0, &self.pass.s_theta, &self.dgrad, 0.0);
                self.pass.path_grad.axpy(2.0 * w_end * d, &self.prow, 1.0);
                self.pass.path_jac.row_mut(k + 1).tr_copy_from(&self.prow);
                sens_time += tsens.elapsed();
            }
        }
        self.pass.path_grad *= dt;
        self.pass.path_grad[0] += ddt * sum_d2;
        self.pass.path_integral = dt * sum_d2;
        self.pass.path_max = path_max;
        self.pass.theta.copy_from(&state.theta);
        self.pass.rate.copy_from(&state.rate);
        self.pass.accel.copy_from(&state.accel);
        if let Some(df) = &self.defect {
            let pass = &mut self.pass;
            pass.theta += &df.theta;
            pass.rate += &df.rate;
            pass.accel += &df.accel;
            let (mut sum, mut max) = (0.0, 0.0_f64);
            for k in 0..=n_steps {
                let d = pass.path_d[k] + df.path_d[k];
                pass.path_d[k] = d;
                let w = if k == 0 || k == n_steps { 0.5 } else { 1.0 };
                sum += w * d * d;
                max = max.max(d.abs());
                self.dweights[k] = 2.0 * w * d * dt;
            }
            pass.path_integral = dt * sum + df.path_quadrature;
            pass.path_max = max;
            if sensitivities {
                pass.path_grad
                    .gemv_tr(1.0, &pass.path_jac, &self.dweights, 0.0);
                pass.path_grad[0] += ddt * sum;
            }
        }
        self.counts.simulation_time += sim_time;
        self.counts.sensitivity_time += sens_time;
        Ok(&self.pass)
    }

    /// The [`Defect`] at x: a simulation of `fine_per_step` steps per transcription step
    /// (the torque law of Eq. (2) at every fine step) minus this transcription without
    /// corrections.
    pub fn defect_at(&self, x: &[f64], fine_per_step: usize) -> Result<Defect, SimError> {
        let r = fine_per_step.max(1);
        let mut coarse = self.clone();
        coarse.defect = None;
        let pc = coarse.run(x, false)?.clone();
        let mut fine = Simulator::new(
            self.model.clone(),
            self.controls.clone(),
            self.steps * r,
            self.newmark_settings,
            self.theta0.clone(),
            self.line_a,
            self.line_b,
        );
        let pf = fine.run(x, false)?;
        let n = self.steps;
        let dt = x[0] / n as f64;
        let mut trap = 0.0;
        let mut path_d = vec![0.0; n + 1];
        for (k, d) in path_d.iter_mut().enumerate() {
            let df = pf.path_d[k * r];
            let w = if k == 0 || k == n { 0.5 } else { 1.0 };
            trap += w * df * df;
            *d = df - pc.path_d[k];
        }
        Ok(Defect {
            theta: &pf.theta - &pc.theta,
            rate: &pf.rate - &pc.rate,
            accel: &pf.accel - &pc.accel,
            path_d,
            path_quadrature: pf.path_integral - dt * trap,
            fine_steps: n * r,
        })
    }

    /// The last pass.
    pub fn pass(&self) -> &Pass {
        &self.pass
    }

    #[allow(clippy::too_many_arguments)]
    fn sensitivity_step(
        &mut self,
        state: &State,
        dt: f64,
        ddt: f64,
        gamma: f64,
        beta: f64,
        tm: [f64; 2],
        kk: usize,
        x: &[f64],
        k: usize,
    ) -> Result<(), SimError> {
        let n = self.model.n;
        self.trig.set(&state.theta);
        self.model.residual_jacobians(
            &self.trig,
            &state.rate,
            &state.accel,
            &mut self.jt,
            &mut self.jv,
            &mut self.ja,
        );
        self.jeff.copy_from(&self.ja);
        self.jeff.zip_apply(&self.jv, |e, v| *e += gamma * dt * v);
        self.jeff
            .zip_apply(&self.jt, |e, t| *e += beta * dt * dt * t);
        if !self.lu.factor(&self.jeff) {
            return Err(SimError::SingularJacobian {
                step: k,
                t: state.t,
            });
        }
        let pass = &mut self.pass;
        // Predictors, in place: S_θ ← S_θ + dt S_θ̇ + dt²(½ − β) S_θ̈, S_θ̇ ← S_θ̇ + dt(1 − γ) S_θ̈.
        let c_v = dt;
        let c_a = dt * dt * (0.5 - beta);
        pass.s_theta
            .zip_zip_apply(&pass.s_rate, &pass.s_accel, |s, v, a| {
                *s += c_v * v + c_a * a
            });
        let c_va = dt * (1.0 - gamma);
        pass.s_rate.zip_apply(&pass.s_accel, |v, a| *v += c_va * a);
        // Explicit dependence on dt (t_f column).
        for i in 0..n {
            let (v0, a0, a1) = (self.prev_rate[i], self.prev_accel[i], state.accel[i]);
            pass.s_theta[(i, 0)] += ddt * (v0 + 2.0 * dt * ((0.5 - beta) * a0 + beta * a1));
            pass.s_rate[(i, 0)] += ddt * ((1.0 - gamma) * a0 + gamma * a1);
        }
        // Right-hand side: B ∂τ/∂p − ∂r/∂θ P_θ − ∂r/∂θ̇ P_θ̇.
        self.rhs.gemm(-1.0, &self.jt, &pass.s_theta, 0.0);
        self.rhs.gemm(-1.0, &self.jv, &pass.s_rate, 1.0);
        let bmat = self.model.torque_matrix();
        let w = &self.weights[k * kk..(k + 1) * kk];
        let mut alpha = [0.0; 2];
        for (joint, a) in alpha.iter_mut().enumerate() {
            for j in 1..kk - 1 {
                *a += w[j] * x[self.layout.knot(joint, j)];
            }
        }
        for joint in 0..2 {
            let dtau = tm[joint] * alpha[joint].cos();
            for (j, &wj) in w.iter().enumerate().take(kk - 1).skip(1) {
                if wj == 0.0 {
                    continue;
                }
                let col = self.layout.knot(joint, j);
                let f = dtau * wj;
                for i in 0..n {
                    self.rhs[(i, col)] += bmat[(i, joint)] * f;
                }
            }
        }
        // S_θ̈ = J⁻¹ (right-hand side): with P ≫ n columns the product with the inverse
        // (n solves, then one matrix product) beats P substitutions.
        self.lu.inverse_into(&mut self.jinv);
        pass.s_accel.gemm(1.0, &self.jinv, &self.rhs, 0.0);
        let (cb, cg) = (beta * dt * dt, gamma * dt);
        pass.s_theta.zip_apply(&pass.s_accel, |s, a| *s += cb * a);
        pass.s_rate.zip_apply(&pass.s_accel, |s, a| *s += cg * a);
        Ok(())
    }
}
