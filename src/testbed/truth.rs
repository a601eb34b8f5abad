//! The truth model: the testbed's "hardware".
//!
//! The design model of Eq. (1) re-meshed finer (`robot.truth.elements_per_link` elements
//! per flexible link; brackets keep theirs), with bending damping η = `robot.truth.damping`,
//! and the motors of Eq. (4): the rotor inertia J_m as a rotary inertia on the hub node
//! (hub motor) and on the outboard elbow node (elbow motor, direct drive, turning with the
//! outboard link), and the viscous friction B_m as joint friction on q̇1, q̇2. Integrated by
//! Newmark-β (average acceleration) with `robot.truth.substeps` sub-steps per control period
//! under the torque held by the servos' zero-order hold.
//!
//! The torque changes at each period boundary. There the accelerations are re-solved from
//! Eq. (1) under the new torque (M̃ Δθ̈ = −r, M̃ = ∂r/∂θ̈), so each sub-step integrates a
//! smooth right-hand side and the sub-step error falls as h² (without it the trapezoid
//! rule would smear each torque step over a sub-step, an O(h) delay).
//!
//! η is applied by the FE model to every element, the stiff brackets included.
//!
//! Energy bookkeeping, consistent with the trapezoid (Newmark) rule: per sub-step of length
//! h, motor work τ·Δq (τ constant over the period), dissipation h·(η v̄ᵀK v̄ + Σ B_i q̄̇_i²)
//! with v̄ the mean of the sub-step's end rates. For a linear system average acceleration
//! makes work = ΔT + ΔU + dissipation hold exactly; here to O(h²).

use super::servo::{EnergySample, Plant};
use super::TestbedError;
use crate::dynamics::lu::DenseLu;
use crate::dynamics::{Newmark, NewmarkSettings, State};
use crate::fem::residual::Trig;
use crate::fem::FeModel;
use crate::robot::{Place, RotaryInertia};
use crate::Robot;
use nalgebra::{DMatrix, DVector};

/// Work done by the truth model's integrator.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct TruthStats {
    /// Newmark sub-steps taken.
    pub substeps: usize,
    /// Newton iterations over all sub-steps.
    pub newton_iterations: usize,
    /// Step-Jacobian factorizations over all sub-steps.
    pub factorizations: usize,
    /// Re-solutions of the accelerations at torque changes.
    pub torque_updates: usize,
    /// Factorizations of the mass matrix M̃ for them.
    pub mass_factorizations: usize,
    /// Nodes of the truth model.
    pub nodes: usize,
}

/// The truth model as a [`Plant`] for the servo loop.
pub struct TruthPlant {
    model: FeModel,
    newmark: Newmark,
    state: State,
    substeps: usize,
    /// The torque the state's accelerations satisfy Eq. (1) with.
    tau: [f64; 2],
    ledger: EnergySample,
    stats: TruthStats,
    // Workspace (no allocation while stepping).
    rate_old: DVector<f64>,
    rate_mean: DVector<f64>,
    rate_cos: DVector<f64>,
    rate_sin: DVector<f64>,
    resid: DVector<f64>,
    trig: Trig,
    mass: DMatrix<f64>,
    lu: DenseLu,
    mass_factored: bool,
    tolerance: f64,
}

impl TruthPlant {
    /// The truth model's robot: re-meshed, with the rotors as rotary inertias and the truth
    /// damping (the joint friction is set on the [`FeModel`], see [`TruthPlant::model_of`]).
    pub fn truth_robot(robot: &Robot) -> Robot {
        let mut r = robot.remeshed(robot.truth.elements_per_link);
        r.rotary_inertias.push(RotaryInertia {
            at: Place::Hub,
            inertia: robot.motors[0].rotor_inertia,
        });
        r.rotary_inertias.push(RotaryInertia {
            at: Place::ElbowOutboard,
            inertia: robot.motors[1].rotor_inertia,
        });
        r.damping = robot.truth.damping;
        r
    }

    /// The truth model's FE model (with joint friction B_m).
    pub fn model_of(robot: &Robot) -> FeModel {
        let mut model = FeModel::new(&Self::truth_robot(robot));
        model.damping = robot.truth.damping;
        model.joint_friction = [robot.motors[0].friction, robot.motors[1].friction];
        model
    }

    /// The truth model at rest, undeformed, at joint angles `q0`, at time `t0`, no torque.
    pub fn new(
        robot: &Robot,
        q0: [f64; 2],
        t0: f64,
        newmark: NewmarkSettings,
    ) -> Result<TruthPlant, TestbedError> {
        if robot.truth.substeps == 0 {
            return Err(TestbedError::Invalid {
                field: "truth.substeps".into(),
                value: "0".into(),
                expected: "at least 1 Newmark sub-step per control period".into(),
            });
        }
        let model = Self::model_of(robot);
        let n = model.n;
        let tolerance = newmark.tolerance;
        let mut newmark = Newmark::new(&model, newmark);
        let theta = model.undeformed(q0);
        let state = newmark
            .start(&model, t0, theta, DVector::zeros(n), [0.0; 2])
            .map_err(|error| TestbedError::Dynamics { t: t0, error })?;
        let mut plant = TruthPlant {
            newmark,
            state,
            substeps: robot.truth.substeps,
            tau: [0.0; 2],
            ledger: EnergySample::default(),
            stats: TruthStats {
                nodes: n,
                ..TruthStats::default()
            },
            rate_old: DVector::zeros(n),
            rate_mean: DVector::zeros(n),
            rate_cos: DVector::zeros(n),
            rate_sin: DVector::zeros(n),
            resid: DVector::zeros(n),
            trig: Trig::of(&DVector::zeros(n)),
            mass: DMatrix::zeros(n, n),
            lu: DenseLu::new(n),
            mass_factored: false,
            tolerance,
            model,
        };
        plant.refresh_energy_terms();
        Ok(plant)
    }

    /// The FE model being integrated.
    pub fn model(&self) -> &FeModel {
        &self.model
    }

    /// The present state (nodal angles, rates, accelerations).
    pub fn state(&self) -> &State {
        &self.state
    }

    /// Kinetic energy T = ½ Σ M_mn cos(θ_m − θ_n) θ̇_m θ̇_n of the present state, evaluated
    /// as ½ (uᵀM u + wᵀM w) with u_m = cos θ_m θ̇_m, w_m = sin θ_m θ̇_m (n sines and cosines
    /// instead of n² cosines).
    pub fn kinetic_energy(&self) -> f64 {
        let m = &self.model.mass;
        let n = self.model.n;
        let (u, w) = (&self.rate_cos, &self.rate_sin);
        let mut t = 0.0;
        for k in 0..n {
            let (mut su, mut sw) = (0.0, 0.0);
            for i in 0..n {
                su += m[(i, k)] * u[i];
                sw += m[(i, k)] * w[i];
            }
            t += u[k] * su + w[k] * sw;
        }
        0.5 * t
    }

    /// Refresh u, w of [`TruthPlant::kinetic_energy`] after the state moved.
    fn refresh_energy_terms(&mut self) {
        for i in 0..self.model.n {
            let (s, c) = self.state.theta[i].sin_cos();
            self.rate_cos[i] = c * self.state.rate[i];
            self.rate_sin[i] = s * self.state.rate[i];
        }
    }

    /// Work counters so far.
    pub fn stats(&self) -> TruthStats {
        self.stats
    }

    /// Re-solve the accelerations for a new torque: M̃ Δθ̈ = −r(θ, θ̇, θ̈, τ), M̃ = ∂r/∂θ̈
    /// (r is linear in θ̈). The factors of M̃ are kept across periods while they contract
    /// the residual at least 200-fold per solve (M̃ changes only with the configuration);
    /// otherwise M̃ is re-evaluated at the present angles, which makes the next solve exact.
    fn set_torque(&mut self, tau: [f64; 2]) -> Result<(), TestbedError> {
        let s = &mut self.state;
        self.trig.set(&s.theta);
        let mut prev = f64::INFINITY;
        let mut exact = false;
        for _ in 0..8 {
            let scale = self
                .model
                .residual(&self.trig, &s.rate, &s.accel, tau, &mut self.resid);
            let norm = self.resid.amax();
            if !norm.is_finite() {
                return Err(TestbedError::Dynamics {
                    t: s.t,
                    error: crate::dynamics::DynamicsError::NonFinite { step: 0, t: s.t },
                });
            }
            // After a solve with fresh factors only round-off is left.
            if norm <= self.tolerance * scale || exact {
                break;
            }
            if !self.mass_factored || norm > 0.005 * prev {
                self.model.jacobian(
                    &self.trig,
                    &s.rate,
                    &s.accel,
                    [1.0, 0.0, 0.0],
                    &mut self.mass,
                );
                self.mass_factored = self.lu.factor(&self.mass);
                if !self.mass_factored {
                    return Err(TestbedError::Dynamics {
                        t: s.t,
                        error: crate::dynamics::DynamicsError::SingularMass,
                    });
                }
                self.stats.mass_factorizations += 1;
                exact = true;
            }
            prev = norm;
            self.lu.solve_in_place(&mut self.resid);
            s.accel -= &self.resid;
        }
        self.tau = tau;
        self.stats.torque_updates += 1;
        Ok(())
    }
}

impl Plant for TruthPlant {
    fn joint_angles(&self) -> [f64; 2] {
        self.model.joint_angles(&self.state.theta)
    }

    fn joint_rates(&self) -> [f64; 2] {
        self.model.joint_rates(&self.state.rate)
    }

    fn tip(&self) -> [f64; 2] {
        self.model.tip(&self.state.theta)
    }

    fn advance(&mut self, tau: [f64; 2], dt: f64) -> Result<(), TestbedError> {
        if tau != self.tau {
            self.set_torque(tau)?;
        }
        let h = dt / self.substeps as f64;
        for _ in 0..self.substeps {
            let q_old = self.model.joint_angles(&self.state.theta);
            self.rate_old.copy_from(&self.state.rate);
            let t = self.state.t;
            let st = self
                .newmark
                .step(&self.model, &mut self.state, h, tau)
                .map_err(|error| TestbedError::Dynamics { t, error })?;
            self.stats.substeps += 1;
            self.stats.newton_iterations += st.iterations;
            self.stats.factorizations += st.factorizations;
            let q_new = self.model.joint_angles(&self.state.theta);
            self.rate_mean.copy_from(&self.state.rate);
            self.rate_mean += &self.rate_old;
            self.rate_mean *= 0.5;
            let e = &mut self.ledger;
            for j in 0..2 {
                e.motor_work[j] += tau[j] * (q_new[j] - q_old[j]);
            }
            let total = self.model.dissipated_power(&self.rate_mean);
            let qm = self.model.joint_rates(&self.rate_mean);
            let [b1, b2] = self.model.joint_friction;
            let friction = b1 * qm[0] * qm[0] + b2 * qm[1] * qm[1];
            e.friction_dissipated += h * friction;
            e.bending_dissipated += h * (total - friction);
        }
        self.refresh_energy_terms();
        Ok(())
    }

    fn node_positions(&self) -> Option<Vec<[f64; 2]>> {
        Some(self.model.node_positions(&self.state.theta))
    }

    fn energy(&self) -> Option<EnergySample> {
        let mut e = self.ledger;
        e.t = self.state.t;
        e.kinetic = self
            .model
            .kinetic_energy(&self.state.theta, &self.state.rate);
        e.strain = self.model.strain_energy(&self.state.theta);
        Some(e)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Turning the straight arm rigidly at 1 rad/s stores ½ I_hub; the truth model's I_hub
    /// exceeds the design model's by the two rotors, J_m1 + J_m2 (the elbow rotor turns with
    /// the outboard link), and the re-meshing changes nothing else (exact element inertias).
    #[test]
    fn rotors_and_friction_are_in_the_truth_model() {
        let robot = Robot::sandia();
        let design = FeModel::new(&robot);
        let truth = TruthPlant::model_of(&robot);
        let hub_inertia = |m: &FeModel| {
            let th = m.undeformed([0.3, 0.0]);
            2.0 * m.kinetic_energy(&th, &DVector::from_element(m.n, 1.0))
        };
        let rotors = robot.motors[0].rotor_inertia + robot.motors[1].rotor_inertia;
        let (i_d, i_t) = (hub_inertia(&design), hub_inertia(&truth));
        assert!((i_d - 1.364).abs() < 1e-3, "{i_d}");
        assert!((i_t - i_d - rotors).abs() < 1e-12, "{i_t} vs {i_d}");
        assert_eq!(truth.joint_friction, [0.05, 0.02]);
        assert_eq!(truth.damping, 0.002);
        assert_eq!(truth.n, design.n + 2 * (8 - 3));
    }

    #[test]
    fn fast_kinetic_energy_matches_the_model() {
        let robot = Robot::sandia();
        let mut p = TruthPlant::new(&robot, [-1.0, 1.0], 0.0, NewmarkSettings::default()).unwrap();
        for k in 0..20 {
            p.advance([2.0 * (k as f64).sin(), -0.5], 1e-3).unwrap();
        }
        let exact = p.model.kinetic_energy(&p.state.theta, &p.state.rate);
        assert!(exact > 1e-4);
        assert!(
            (p.kinetic_energy() - exact).abs() < 1e-12 * exact,
            "{exact}"
        );
    }
}
