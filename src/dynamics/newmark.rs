//! Newmark-β integration of Eq. (1) (Newmark, 1959) with Newton's method on the nodal
//! accelerations.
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
    /// Re-factor the step Jacobian at the converged point of every step (for exact
    /// sensitivities). Default false.
    pub refactor_at_solution: bool,
    /// Keep the Jacobian's factors across iterations and steps (same dt) while Newton
    /// contracts the residual at least 200-fold per iteration; re-evaluate otherwise. The
    /// Jacobian is always the exact one of some recent iterate. Default true.
    pub reuse_jacobian: bool,
}

impl Default for NewmarkSettings {
    fn default() -> Self {
        NewmarkSettings {
            gamma: 0.5,
            beta: 0.25,
            tolerance: 1e-10,
            max_iterations: 25,
            refactor_at_solution: false,
            reuse_jacobian: true,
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

impl State {
    /// At rest at time `t` with nodal angles `theta`: zero rates and accelerations (the
    /// accelerations are a placeholder: [`Newmark::start`] and [`super::simulate()`] solve
    /// Eq. (1) for the consistent ones).
    pub fn at_rest(t: f64, theta: DVector<f64>) -> State {
        let n = theta.len();
        State {
            t,
            theta,
            rate: DVector::zeros(n),
            accel: DVector::zeros(n),
        }
    }
}

/// What one step cost.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepStats {
    /// Newton iterations (linear solves).
    pub iterations: usize,
    /// Jacobian evaluations and factorizations.
    pub factorizations: usize,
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
    /// The time step the current factors were made for (NaN: none).
    factor_dt: f64,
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
            factor_dt: f64::NAN,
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
        self.factor_dt = f64::NAN;
        Ok(State {
            t: t0,
            theta,
            rate,
            accel,
        })
    }

    /// Advance `state` by `dt` under the torques `tau` acting at the end of the step.
    ///
    /// Newton's method with the exact Jacobian. With `reuse_jacobian`, the factors of an
    /// earlier iterate (or step, at the same dt) are kept while they contract the residual at
    /// at least 200-fold per iteration, and re-evaluated at the current iterate otherwise.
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
            reuse_jacobian,
        } = self.settings;
        self.steps += 1;
        let t_new = state.t + dt;
        let n = model.n;
        if !(dt > 0.0 && dt.is_finite() && tau.iter().all(|v| v.is_finite())) {
            return Err(DynamicsError::NonFinite {
                step: self.steps,
                t: t_new,
            });
        }
        if state.theta.len() != n || state.rate.len() != n || state.accel.len() != n {
            return Err(DynamicsError::BadState {
                expected: n,
                got: state
                    .theta
                    .len()
                    .max(state.rate.len())
                    .max(state.accel.len()),
            });
        }
        // Predictors: the parts of θ_{k+1}, θ̇_{k+1} known before θ̈_{k+1}; Newton starts from
        // θ̈_{k+1} = θ̈_k.
        {
            let (th, v, a) = (
                state.theta.as_slice(),
                state.rate.as_slice(),
                state.accel.as_slice(),
            );
            let (pt, pv) = (
                self.pred_theta.as_mut_slice(),
                self.pred_rate.as_mut_slice(),
            );
            for i in 0..n {
                pt[i] = th[i] + dt * v[i] + dt * dt * (0.5 - beta) * a[i];
                pv[i] = v[i] + dt * (1.0 - gamma) * a[i];
            }
        }
        let (wv, wt) = (gamma * dt, beta * dt * dt);
        let mut stale = !(reuse_jacobian && self.factor_dt == dt);
        let mut factorizations = 0;
        let (mut last, mut prev_norm) = (f64::INFINITY, f64::INFINITY);
        for it in 0..=max_iterations {
            let (mut th_max, mut v_max, mut a_max) = (0.0f64, 0.0f64, 0.0f64);
            {
                let (th, v, a) = (
                    state.theta.as_mut_slice(),
                    state.rate.as_mut_slice(),
                    state.accel.as_slice(),
                );
                let (pt, pv) = (self.pred_theta.as_slice(), self.pred_rate.as_slice());
                for i in 0..n {
                    th[i] = pt[i] + wt * a[i];
                    v[i] = pv[i] + wv * a[i];
                    // Plain comparisons: a NaN is caught through the residual below.
                    if th[i].abs() > th_max {
                        th_max = th[i].abs();
                    }
                    if v[i].abs() > v_max {
                        v_max = v[i].abs();
                    }
                    if a[i].abs() > a_max {
                        a_max = a[i].abs();
                    }
                }
            }
            self.trig.set(&state.theta);
            let scale = model.residual(&self.trig, &state.rate, &state.accel, tau, &mut self.r);
            // ‖r‖∞, and Σ|r_i| to catch a NaN (which a maximum would skip).
            let (mut norm, mut sum) = (0.0f64, 0.0f64);
            for r in self.r.as_slice() {
                sum += r.abs();
                if r.abs() > norm {
                    norm = r.abs();
                }
            }
            if !sum.is_finite() || !scale.is_finite() {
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
                * (self.k_max * (1.0 + th_max) + self.m_max * (a_max + v_max * v_max));
            if norm <= tolerance * scale + floor {
                if refactor_at_solution && (factorizations == 0 || it > 0) {
                    self.factor(model, state, wv, wt, dt)?;
                    factorizations += 1;
                }
                state.t = t_new;
                return Ok(StepStats {
                    iterations: it,
                    factorizations,
                    residual: last,
                });
            }
            if it == max_iterations {
                break;
            }
            if stale || norm > 0.005 * prev_norm {
                self.factor(model, state, wv, wt, dt)?;
                factorizations += 1;
                stale = false;
            }
            prev_norm = norm;
            self.lu.solve_in_place(&mut self.r);
            for (a, r) in state.accel.as_mut_slice().iter_mut().zip(self.r.as_slice()) {
                *a -= r;
            }
        }
        Err(DynamicsError::NewmarkNotConverged {
            step: self.steps,
            t: t_new,
            residual: last,
            iterations: max_iterations,
        })
    }

    /// Evaluate and factor the step Jacobian at the current iterate.
    fn factor(
        &mut self,
        model: &FeModel,
        state: &State,
        wv: f64,
        wt: f64,
        dt: f64,
    ) -> Result<(), DynamicsError> {
        model.jacobian(
            &self.trig,
            &state.rate,
            &state.accel,
            [1.0, wv, wt],
            &mut self.jac,
        );
        if !self.lu.factor(&self.jac) {
            self.factor_dt = f64::NAN;
            return Err(DynamicsError::SingularJacobian {
                step: self.steps,
                t: state.t + dt,
            });
        }
        self.factor_dt = dt;
        Ok(())
    }

    /// LU factors of the step Jacobian ∂r/∂θ̈ + γ dt ∂r/∂θ̇ + β dt² ∂r/∂θ: at the converged
    /// point of the last step when `refactor_at_solution` is set, else of a recent iterate.
    pub fn jacobian_lu(&self) -> &DenseLu {
        &self.lu
    }

    /// Cosines and sines of the angles of the last residual evaluation: after a successful
    /// [`Newmark::step`], of the returned state's angles θ_{k+1}.
    pub fn trig(&self) -> &Trig {
        &self.trig
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Robot;

    /// After a step, the integrator's trigonometry is that of the returned angles (the
    /// histories are recorded from it), to the 2-ulp accuracy of the sine kernel.
    #[test]
    fn trig_after_a_step_is_that_of_the_new_angles() {
        let model = FeModel::new(&Robot::sandia());
        let mut nm = Newmark::new(&model, NewmarkSettings::default());
        let mut s = nm
            .start(
                &model,
                0.0,
                model.undeformed([-1.0, 1.0]),
                DVector::from_element(model.n, 2.0),
                [7.0, -2.25],
            )
            .unwrap();
        for _ in 0..20 {
            nm.step(&model, &mut s, 1e-3, [7.0, -2.25]).unwrap();
        }
        let want = Trig::of(&s.theta);
        for i in 0..model.n {
            let (sn, cs) = s.theta[i].sin_cos();
            assert!((nm.trig().sin[i] - sn).abs() <= 2.5e-16, "sin at node {i}");
            assert!((nm.trig().cos[i] - cs).abs() <= 2.5e-16, "cos at node {i}");
            assert_eq!(nm.trig().sin[i], want.sin[i]);
        }
    }
}
