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
//! Parameter error against the design model: the flexible links' EI scaled by
//! `robot.truth.link_ei_factor` (inboard and outboard of the elbow) and the point masses at
//! the tip by `robot.truth.tip_mass_factor`.
//!
//! Joint Coulomb friction with a static (breakaway) level (`robot.truth.coulomb_friction`,
//! `static_friction`), by an event-resolving time-stepping of the set-valued friction law:
//! over each sub-step the friction torque τ_f is constant, like the motor torque, and
//! chosen so that at the sub-step's end either the joint is at rest and |τ_f| ≤ F_s (stick:
//! τ_f is whatever holds it) or τ_f = −F_c sign(q̇) (slip). The end rates are affine in τ_f,
//! q̇_end = q̇_free + W τ_f, with W (2 × 2) the sub-step's response to a joint torque,
//! evaluated from the step's linearization once per control period; a projected
//! Gauss–Seidel pass solves the law on that model, and the sub-step is integrated again with
//! the new τ_f until the law holds at the end (at most [`FRICTION_ATTEMPTS`] times; a
//! stuck joint's end rate within [`STICK_RATE_TOL`]). No regularization: a joint at rest
//! stays at rest, without creep, while the torque needed to hold it is below F_s, and breaks
//! away when it is above. Energy: the friction torque does work −τ_f·Δq per sub-step,
//! booked as `coulomb_dissipated` (≥ 0 while the joint slips, 0 while it sticks).
//!
//! Energy bookkeeping, consistent with the trapezoid (Newmark) rule: per sub-step of length
//! h, motor work τ·Δq (τ constant over the period), dissipation h·(η v̄ᵀK v̄ + Σ B_i q̄̇_i²)
//! with v̄ the mean of the sub-step's end rates, and −τ_f·Δq by joint friction. For a linear system average acceleration
//! makes work = ΔT + ΔU + dissipation hold exactly; here to O(h²).

use super::servo::{EnergySample, Plant};
use super::TestbedError;
use crate::dynamics::lu::DenseLu;
use crate::dynamics::{Newmark, NewmarkSettings, State};
use crate::fem::residual::Trig;
use crate::fem::FeModel;
use crate::robot::{Place, RotaryInertia, SegmentKind};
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
    /// Sub-steps integrated again to resolve joint friction's stick or slip.
    pub friction_resteps: usize,
    /// Sub-steps that ended with the hub, the elbow stuck by static friction.
    pub stuck_substeps: [usize; 2],
    /// Sub-steps whose friction law still did not hold after [`FRICTION_ATTEMPTS`]
    /// integrations (kept as integrated; expected 0).
    pub friction_unresolved: usize,
}

/// The most integrations of one sub-step to resolve joint friction's stick or slip.
pub const FRICTION_ATTEMPTS: usize = 8;

/// Control periods a sub-step response W of the joint friction is used for at most.
const W_REFRESH_PERIODS: usize = 10;

/// A stuck joint's rate at the end of a sub-step may be at most this, rad/s (a residual
/// the next sub-step's holding torque removes; 1e-7 rad/s over a 3 s run is 3e-7 rad,
/// far below an encoder count).
pub const STICK_RATE_TOL: f64 = 1e-7;

/// Joint friction (Coulomb with a static level) and its workspace.
struct JointFriction {
    coulomb: [f64; 2],
    stiction: [f64; 2],
    /// The friction torques of the last sub-step, N·m.
    torque: [f64; 2],
    /// Sub-step response of the joint rates to joint torques, (rad/s)/(N·m).
    w: [[f64; 2]; 2],
    /// The step length `w` was evaluated for (NaN: none).
    w_dt: f64,
    /// Control periods since `w` was evaluated.
    w_age: usize,
    /// A sub-step of the last period needed more than two integrations: `w` is refreshed.
    w_stale: bool,
    /// The state at the start of the sub-step (to integrate it again).
    saved: State,
    saved_tau: [f64; 2],
    jac_s: DMatrix<f64>,
    jac_p: DMatrix<f64>,
    lu_s: DenseLu,
    cols: DMatrix<f64>,
    cols_s: DMatrix<f64>,
    tmp: DVector<f64>,
}

impl JointFriction {
    /// τ_f for the end rates q̇_free + W τ_f by projected Gauss–Seidel on the 2 × 2 law, and
    /// which joints it holds.
    fn solve(&self, v_free: [f64; 2]) -> ([f64; 2], [bool; 2]) {
        let w = &self.w;
        let mut tf = [0.0; 2];
        let mut stuck = [false; 2];
        for _ in 0..50 {
            let old = tf;
            for j in 0..2 {
                if self.stiction[j] == 0.0 || w[j][j].is_nan() || w[j][j] <= 0.0 {
                    continue;
                }
                let k = 1 - j;
                let u = v_free[j] + w[j][k] * tf[k];
                let hold = -u / w[j][j];
                if hold.abs() <= self.stiction[j] {
                    tf[j] = hold;
                    stuck[j] = true;
                } else {
                    tf[j] = -self.coulomb[j] * u.signum();
                    stuck[j] = false;
                }
            }
            if (0..2).all(|j| (tf[j] - old[j]).abs() <= 1e-12 * self.stiction[j]) {
                break;
            }
        }
        (tf, stuck)
    }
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
    /// Coulomb and static joint friction (None: none).
    friction: Option<Box<JointFriction>>,
}

impl TruthPlant {
    /// The truth model's robot: re-meshed, with the rotors as rotary inertias, the truth
    /// damping and the parameter error (links' EI × `truth.link_ei_factor`, tip point masses
    /// × `truth.tip_mass_factor`); the joint friction is set on the [`FeModel`] (viscous,
    /// see [`TruthPlant::model_of`]) and by the plant (Coulomb and static).
    pub fn truth_robot(robot: &Robot) -> Robot {
        let mut r = robot.remeshed(robot.truth.elements_per_link);
        let tr = &robot.truth;
        for (i, s) in r.segments.iter_mut().enumerate() {
            if s.kind == SegmentKind::Link {
                s.ei *= tr.link_ei_factor[usize::from(i >= robot.elbow)];
            }
        }
        let length = robot.length();
        let at_tip = |p: &Place| match *p {
            Place::Tip => true,
            Place::ArcLength(s) => (s - length).abs() <= 1e-12 * length,
            _ => false,
        };
        for p in &mut r.point_masses {
            if at_tip(&p.at) {
                p.mass *= tr.tip_mass_factor;
            }
        }
        r.point_masses.retain(|p| p.mass > 0.0);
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
            friction: robot.truth.has_joint_friction().then(|| {
                Box::new(JointFriction {
                    coulomb: robot.truth.coulomb_friction,
                    stiction: robot.truth.static_friction,
                    torque: [0.0; 2],
                    w: [[0.0; 2]; 2],
                    w_dt: f64::NAN,
                    w_age: 0,
                    w_stale: true,
                    saved: state.clone(),
                    saved_tau: [0.0; 2],
                    jac_s: DMatrix::zeros(n, n),
                    jac_p: DMatrix::zeros(n, n),
                    lu_s: DenseLu::new(n),
                    cols: DMatrix::zeros(n, 2),
                    cols_s: DMatrix::zeros(n, 2),
                    tmp: DVector::zeros(n),
                })
            }),
            state,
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
                self.mass_factored = factor_mass(
                    &self.model,
                    &self.trig,
                    s,
                    &mut self.mass,
                    &mut self.lu,
                    &mut self.stats,
                );
                if !self.mass_factored {
                    return Err(TestbedError::Dynamics {
                        t: s.t,
                        error: crate::dynamics::DynamicsError::SingularMass,
                    });
                }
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

    /// Note the joint angles and nodal rates at the start of a sub-step (for the ledger).
    fn begin_substep(&mut self) -> [f64; 2] {
        self.rate_old.copy_from(&self.state.rate);
        self.model.joint_angles(&self.state.theta)
    }

    /// One Newmark sub-step of length `h` under the total joint torques `tau` (motor plus
    /// friction), the accelerations first re-solved if `tau` changed.
    fn integrate(&mut self, tau: [f64; 2], h: f64) -> Result<(), TestbedError> {
        if tau != self.tau {
            self.set_torque(tau)?;
        }
        let t = self.state.t;
        let st = self
            .newmark
            .step(&self.model, &mut self.state, h, tau)
            .map_err(|error| TestbedError::Dynamics { t, error })?;
        self.stats.substeps += 1;
        self.stats.newton_iterations += st.iterations;
        self.stats.factorizations += st.factorizations;
        Ok(())
    }

    /// Book a finished sub-step: motor work, bending and viscous dissipation, and the work
    /// of the friction torques `friction`.
    fn book(&mut self, q_old: [f64; 2], motor: [f64; 2], friction: [f64; 2], h: f64) {
        let q_new = self.model.joint_angles(&self.state.theta);
        self.rate_mean.copy_from(&self.state.rate);
        self.rate_mean += &self.rate_old;
        self.rate_mean *= 0.5;
        let e = &mut self.ledger;
        for j in 0..2 {
            let dq = q_new[j] - q_old[j];
            e.motor_work[j] += motor[j] * dq;
            e.coulomb_dissipated -= friction[j] * dq;
        }
        let total = self.model.dissipated_power(&self.rate_mean);
        let qm = self.model.joint_rates(&self.rate_mean);
        let [b1, b2] = self.model.joint_friction;
        let viscous = b1 * qm[0] * qm[0] + b2 * qm[1] * qm[1];
        e.friction_dissipated += h * viscous;
        e.bending_dissipated += h * (total - viscous);
    }

    fn singular(&self) -> TestbedError {
        TestbedError::Dynamics {
            t: self.state.t,
            error: crate::dynamics::DynamicsError::SingularMass,
        }
    }

    /// The sub-step's response W of the joint rates at its end to joint torques held over
    /// it, at the present state: with A₀ = M̃⁻¹B (the start accelerations' change) and
    /// A₁ = S⁻¹(B − P A₀) (the end accelerations', S the step Jacobian
    /// ∂r/∂θ̈ + γh ∂r/∂θ̇ + βh² ∂r/∂θ, P = (1−γ)h ∂r/∂θ̇ + (½−β)h² ∂r/∂θ the predictor's
    /// dependence on the start accelerations), W = Bᵀ((1−γ)h A₀ + γh A₁); B maps the joint
    /// torques to nodal moments. Also refreshes the factors of M̃ at the present angles.
    fn friction_response(&mut self, f: &mut JointFriction, h: f64) -> Result<(), TestbedError> {
        let (g, b) = (self.newmark.settings.gamma, self.newmark.settings.beta);
        let s = &self.state;
        self.trig.set(&s.theta);
        let m = &self.model;
        self.mass_factored = factor_mass(
            m,
            &self.trig,
            s,
            &mut self.mass,
            &mut self.lu,
            &mut self.stats,
        );
        if !self.mass_factored {
            return Err(self.singular());
        }
        m.jacobian(
            &self.trig,
            &s.rate,
            &s.accel,
            [1.0, g * h, b * h * h],
            &mut f.jac_s,
        );
        if !f.lu_s.factor(&f.jac_s) {
            return Err(self.singular());
        }
        let p = [0.0, (1.0 - g) * h, (0.5 - b) * h * h];
        m.jacobian(&self.trig, &s.rate, &s.accel, p, &mut f.jac_p);
        let j = m.elbow_node;
        f.cols.fill(0.0);
        f.cols[(0, 0)] = 1.0;
        f.cols[(j, 1)] = -1.0;
        f.cols[(j + 1, 1)] = 1.0;
        f.cols_s.copy_from(&f.cols);
        self.lu.solve_columns_in_place(&mut f.cols);
        f.cols_s.gemm(-1.0, &f.jac_p, &f.cols, 1.0);
        f.lu_s.solve_columns_in_place(&mut f.cols_s);
        for k in 0..2 {
            for i in 0..m.n {
                f.tmp[i] = (1.0 - g) * h * f.cols[(i, k)] + g * h * f.cols_s[(i, k)];
            }
            let dq = m.joint_rates(&f.tmp);
            f.w[0][k] = dq[0];
            f.w[1][k] = dq[1];
        }
        f.w_dt = h;
        f.w_age = 0;
        f.w_stale = false;
        Ok(())
    }

    /// The sub-steps of one control period under the motor torques `tau` with Coulomb and
    /// static joint friction (module docs).
    fn advance_with_friction(
        &mut self,
        f: &mut JointFriction,
        tau: [f64; 2],
        h: f64,
    ) -> Result<(), TestbedError> {
        // W only predicts the friction torque that makes the law hold (each sub-step is
        // checked against the law after its integration), so it is kept while it predicts
        // well: refreshed every few periods and after a sub-step that needed a third try.
        if f.w_stale || f.w_dt != h || f.w_age >= W_REFRESH_PERIODS {
            self.friction_response(f, h)?;
        }
        f.w_age += 1;
        for _ in 0..self.substeps {
            let q_old = self.begin_substep();
            f.saved.t = self.state.t;
            f.saved.theta.copy_from(&self.state.theta);
            f.saved.rate.copy_from(&self.state.rate);
            f.saved.accel.copy_from(&self.state.accel);
            f.saved_tau = self.tau;
            let mut tf = f.torque;
            let mut stuck = [false; 2];
            let mut resolved = false;
            let mut attempts = 0;
            for attempt in 0..FRICTION_ATTEMPTS {
                attempts += 1;
                if attempt > 0 {
                    self.state.t = f.saved.t;
                    self.state.theta.copy_from(&f.saved.theta);
                    self.state.rate.copy_from(&f.saved.rate);
                    self.state.accel.copy_from(&f.saved.accel);
                    self.tau = f.saved_tau;
                    self.stats.friction_resteps += 1;
                }
                self.integrate([tau[0] + tf[0], tau[1] + tf[1]], h)?;
                let v = self.model.joint_rates(&self.state.rate);
                let w = &f.w;
                let v_free = [
                    v[0] - w[0][0] * tf[0] - w[0][1] * tf[1],
                    v[1] - w[1][0] * tf[0] - w[1][1] * tf[1],
                ];
                let (next, held) = f.solve(v_free);
                stuck = held;
                let holds = |j: usize| {
                    if held[j] {
                        v[j].abs() <= STICK_RATE_TOL
                    } else {
                        next[j] == tf[j] && tf[j] * v[j] <= 0.0
                    }
                };
                if holds(0) && holds(1) {
                    resolved = true;
                    break;
                }
                if attempt + 1 < FRICTION_ATTEMPTS {
                    tf = next; // integrated on the next attempt
                }
            }
            if attempts > 2 {
                f.w_stale = true;
            }
            if !resolved {
                self.stats.friction_unresolved += 1;
            }
            for (count, &held) in self.stats.stuck_substeps.iter_mut().zip(&stuck) {
                *count += usize::from(held);
            }
            f.torque = tf;
            self.book(q_old, tau, tf, h);
        }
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
        let h = dt / self.substeps as f64;
        let Some(mut friction) = self.friction.take() else {
            for _ in 0..self.substeps {
                let q_old = self.begin_substep();
                self.integrate(tau, h)?;
                self.book(q_old, tau, [0.0; 2], h);
            }
            self.refresh_energy_terms();
            return Ok(());
        };
        let result = self.advance_with_friction(&mut friction, tau, h);
        self.friction = Some(friction);
        self.refresh_energy_terms();
        result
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

/// M̃ = ∂r/∂θ̈ at the state's angles (`trig` set to them) into `mass`, factored into `lu`
/// and counted; false when M̃ is singular.
fn factor_mass(
    model: &FeModel,
    trig: &Trig,
    state: &State,
    mass: &mut DMatrix<f64>,
    lu: &mut DenseLu,
    stats: &mut TruthStats,
) -> bool {
    model.jacobian(trig, &state.rate, &state.accel, [1.0, 0.0, 0.0], mass);
    let factored = lu.factor(mass);
    if factored {
        stats.mass_factorizations += 1;
    }
    factored
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Turning the straight arm rigidly at 1 rad/s stores ½ I_hub; the truth model's I_hub
    /// exceeds the design model's by the two rotors, J_m1 + J_m2 (the elbow rotor turns with
    /// the outboard link), and the re-meshing changes nothing else (exact element inertias).
    #[test]
    fn rotors_and_friction_are_in_the_truth_model() {
        // Without the truth's tip-mass error (tested on its own in tests/testbed_truth.rs).
        let mut robot = Robot::sandia();
        robot.truth.tip_mass_factor = 1.0;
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
