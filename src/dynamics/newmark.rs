//! Newmark-β integration of Eq. (1) (Newmark, 1959) with Newton's method on the nodal
//! accelerations (DESIGN.md section 2).
//!
//! With γ = ½, β = ¼ (average acceleration), a step of length dt from (θ_k, θ̇_k, θ̈_k) sets
//! θ_{k+1} = θ_k + dt θ̇_k + dt²(½ − β) θ̈_k + β dt² θ̈_{k+1},
//! θ̇_{k+1} = θ̇_k + dt(1 − γ) θ̈_k + γ dt θ̈_{k+1},
//! and solves r(θ_{k+1}, θ̇_{k+1}, θ̈_{k+1}) = 0 for θ̈_{k+1} by Newton's method with the exact
//! Jacobian ∂r/∂θ̈ + γ dt ∂r/∂θ̇ + β dt² ∂r/∂θ. A step that does not converge is an error.

use super::lu::DenseLu;
use super::DynamicsError;
use crate::fem::residual::Trig;
use crate::fem::FeModel;
use nalgebra::{DMatrix, DVector};

/// Settings of the Newmark–Newton integrator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NewmarkSettings {
    /// Newmark γ. Default ½ (no numerical damping).
    pub gamma: f64,
    /// Newmark β. Default ¼ (average acceleration: unconditionally stable, energy-conserving
    /// for linear systems).
    pub beta: f64,
    /// Newton converges when ‖r‖∞ ≤ tolerance × (scale of the equation's terms) + a round-off
    /// floor (16 ε times the largest element stiffness and inertial magnitudes). Default 1e-10:
    /// far below any physical effect.
    pub tolerance: f64,
    /// Newton iterations allowed per step before the step fails. Default 25.
    pub max_iterations: usize,
    /// Re-factor the step Jacobian at the converged point (for exact sensitivities). Default
    /// false: the factors are those of the last Newton iterate.
    pub refactor_at_solution: bool,
}

impl Default for NewmarkSettings {
    fn default() -> Self {
        NewmarkSettings {
            gamma: 0.5,
            beta: 0.25,
            tolerance: 1e-10,
            max_iterations: 25,
            refactor_at_solution: false,
        }
    }
}

/// The dynamic state at one instant.
#[derive(Debug, Clone, PartialEq)]
pub struct State {
    /// Time, s.
    pub t: f64,
    /// Nodal angles θ, rad.
    pub theta: DVector<f64>,
    /// Nodal rates θ̇, rad/s.
    pub rate: DVector<f64>,
    /// Nodal accelerations θ̈, rad/s².
    pub accel: DVector<f64>,
}

/// What one step cost.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepStats {
    /// Newton iterations (Jacobian factorizations).
    pub iterations: usize,
    /// Final ‖r‖∞ relative to the equation's scale.
    pub residual: f64,
}

/// The integrator: settings and all the workspace a step needs (a step allocates nothing).
#[derive(Debug, Clone)]
pub struct Newmark {
    pub settings: NewmarkSettings,
    trig: Trig,
    r: DVector<f64>,
    pred_theta: DVector<f64>,
    pred_rate: DVector<f64>,
    jac: DMatrix<f64>,
    lu: DenseLu,
    steps: usize,
    /// Largest element stiffness EI/l and mass entry, for the round-off floor of the residual.
    k_max: f64,
    m_max: f64,
}

impl Newmark {
    /// Workspace for `model`.
    pub fn new(model: &FeModel, settings: NewmarkSettings) -> Newmark {
        let n = model.n;
        Newmark {
            settings,
            trig: Trig::of(&DVector::zeros(n)),
            r: DVector::zeros(n),
            pred_theta: DVector::zeros(n),
            pred_rate: DVector::zeros(n),
            jac: DMatrix::zeros(n, n),
            lu: DenseLu::new(n),
            steps: 0,
            k_max: model
                .elements
                .iter()
                .map(|e| e.ei / e.length)
                .fold(0.0, f64::max),
            m_max: model.mass.amax() * n as f64,
        }
    }

    /// The state at t0 with the given angles and rates; accelerations solved from Eq. (1)
    /// under the torques `tau` (Eq. (1) is linear in θ̈).
    pub fn start(
        &mut self,
        model: &FeModel,
        t0: f64,
        theta: DVector<f64>,
        rate: DVector<f64>,
        tau: [f64; 2],
    ) -> Result<State, DynamicsError> {
        let n = model.n;
        if theta.len() != n || rate.len() != n {
            return Err(DynamicsError::BadState {
                expected: n,
                got: theta.len().max(rate.len()),
            });
        }
        if theta.iter().chain(rate.iter()).any(|v| !v.is_finite())
            || !tau.iter().all(|v| v.is_finite())
        {
            return Err(DynamicsError::NonFinite { step: 0, t: t0 });
        }
        self.trig.set(&theta);
        let mut accel = DVector::zeros(n);
        model.residual(&self.trig, &rate, &accel, tau, &mut self.r);
        model.jacobian(&self.trig, &rate, &accel, [1.0, 0.0, 0.0], &mut self.jac);
        if !self.lu.factor(&self.jac) {
            return Err(DynamicsError::SingularMass);
        }
        self.lu.solve_in_place(&mut self.r);
        accel -= &self.r;
        self.steps = 0;
        Ok(State {
            t: t0,
            theta,
            rate,
            accel,
        })
    }

    /// Advance `state` by `dt` under the torques `tau` acting at the end of the step.
    pub fn step(
        &mut self,
        model: &FeModel,
        state: &mut State,
        dt: f64,
        tau: [f64; 2],
    ) -> Result<StepStats, DynamicsError> {
        let NewmarkSettings {
            gamma,
            beta,
            tolerance,
            max_iterations,
            refactor_at_solution,
        } = self.settings;
        self.steps += 1;
        let t_new = state.t + dt;
        if !(dt > 0.0 && dt.is_finite() && tau.iter().all(|v| v.is_finite())) {
            return Err(DynamicsError::NonFinite {
                step: self.steps,
                t: t_new,
            });
        }
        // Predictors: the parts of θ_{k+1}, θ̇_{k+1} known before θ̈_{k+1}.
        for i in 0..model.n {
            self.pred_theta[i] =
                state.theta[i] + dt * state.rate[i] + dt * dt * (0.5 - beta) * state.accel[i];
            self.pred_rate[i] = state.rate[i] + dt * (1.0 - gamma) * state.accel[i];
        }
        let (wv, wt) = (gamma * dt, beta * dt * dt);
        let mut last = f64::INFINITY;
        for it in 0..=max_iterations {
            for i in 0..model.n {
                state.theta[i] = self.pred_theta[i] + wt * state.accel[i];
                state.rate[i] = self.pred_rate[i] + wv * state.accel[i];
            }
            self.trig.set(&state.theta);
            let scale = model.residual(&self.trig, &state.rate, &state.accel, tau, &mut self.r);
            let norm = self.r.amax();
            if !norm.is_finite() {
                return Err(DynamicsError::NonFinite {
                    step: self.steps,
                    t: t_new,
                });
            }
            last = norm / scale.max(f64::MIN_POSITIVE);
            // Round-off floor: angle differences carry eps·|θ| absolute error, which stiff
            // elements multiply by EI/l; the dense inertial sums carry eps·n·M·|θ̈|.
            let floor = 16.0
                * f64::EPSILON
                * (self.k_max * (1.0 + state.theta.amax())
                    + self.m_max * (state.accel.amax() + state.rate.amax().powi(2)));
            let converged = norm <= tolerance * scale + floor;
            if converged && it > 0 && !refactor_at_solution {
                state.t = t_new;
                return Ok(StepStats {
                    iterations: it,
                    residual: last,
                });
            }
            model.jacobian(
                &self.trig,
                &state.rate,
                &state.accel,
                [1.0, wv, wt],
                &mut self.jac,
            );
            if !self.lu.factor(&self.jac) {
                return Err(DynamicsError::SingularJacobian {
                    step: self.steps,
                    t: t_new,
                });
            }
            if converged {
                state.t = t_new;
                return Ok(StepStats {
                    iterations: it.max(1),
                    residual: last,
                });
            }
            if it == max_iterations {
                break;
            }
            self.lu.solve_in_place(&mut self.r);
            state.accel -= &self.r;
        }
        Err(DynamicsError::NewmarkNotConverged {
            step: self.steps,
            t: t_new,
            residual: last,
            iterations: max_iterations,
        })
    }

    /// LU factors of the step Jacobian ∂r/∂θ̈ + γ dt ∂r/∂θ̇ + β dt² ∂r/∂θ of the last step
    /// (at the converged point when `refactor_at_solution` is set).
    pub fn jacobian_lu(&self) -> &DenseLu {
        &self.lu
    }
}
