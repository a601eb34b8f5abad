//! The truth model: the testbed's "hardware" (DESIGN.md section 5).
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
    /// Re-solutions of the accelerations at torque changes.
    pub torque_updates: usize,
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
    resid: DVector<f64>,
    trig: Trig,
    mass: DMatrix<f64>,
    lu: DenseLu,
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
    pub fn new(robot: &Robot, q0: [f64; 2], t0: f64) -> Result<TruthPlant, TestbedError> {
        if robot.truth.substeps == 0 {
            return Err(TestbedError::Invalid {
                field: "truth.substeps".into(),
                value: "0".into(),
                expected: "at least 1 Newmark sub-step per control period".into(),
            });
        }
        let model = Self::model_of(robot);
        let n = model.n;
        let mut newmark = Newmark::new(&model, NewmarkSettings::default());
        let theta = model.undeformed(q0);
        let state = newmark
            .start(&model, t0, theta, DVector::zeros(n), [0.0; 2])
            .map_err(|source| TestbedError::Dynamics { t: t0, source })?;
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
            resid: DVector::zeros(n),
            trig: Trig::of(&DVector::zeros(n)),
            mass: DMatrix::zeros(n, n),
            lu: DenseLu::new(n),
            model,
        };
        plant.ledger.kinetic = plant
            .model
            .kinetic_energy(&plant.state.theta, &plant.state.rate);
        plant.ledger.strain = plant.model.strain_energy(&plant.state.theta);
        plant.ledger.t = t0;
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

    /// Work counters so far.
    pub fn stats(&self) -> TruthStats {
        self.stats
    }

    /// Re-solve the accelerations for a new torque: M̃ Δθ̈ = −r(θ, θ̇, θ̈, τ), M̃ = ∂r/∂θ̈.
    fn set_torque(&mut self, tau: [f64; 2]) -> Result<(), TestbedError> {
        let s = &mut self.state;
        self.trig.set(&s.theta);
        self.model
            .residual(&self.trig, &s.rate, &s.accel, tau, &mut self.resid);
        self.model.jacobian(
            &self.trig,
            &s.rate,
            &s.accel,
            [1.0, 0.0, 0.0],
            &mut self.mass,
        );
        if !self.lu.factor(&self.mass) {
            return Err(TestbedError::Dynamics {
                t: s.t,
                source: crate::dynamics::DynamicsError::SingularMass,
            });
        }
        self.lu.solve_in_place(&mut self.resid);
        s.accel -= &self.resid;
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
                .map_err(|source| TestbedError::Dynamics { t, source })?;
            self.stats.substeps += 1;
            self.stats.newton_iterations += st.iterations;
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
        Ok(())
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
