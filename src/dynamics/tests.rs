//! Known-answer checks of the integrator: energy conservation, the rigid two-link limit,
//! and clear failures.

use super::*;
use crate::fem::FeModel;
use crate::robot::{Place, Robot};
use nalgebra::DVector;

fn free_motion(model: &FeModel, rate: DVector<f64>, dt: f64, duration: f64) -> History {
    let theta = model.undeformed([-1.0, 1.0]);
    let mut nm = Newmark::new(model, NewmarkSettings::default());
    let s = nm.start(model, 0.0, theta, rate, [0.0, 0.0]).unwrap();
    simulate(
        model,
        &s,
        &|_| [0.0, 0.0],
        dt,
        duration,
        NewmarkSettings::default(),
    )
    .unwrap()
}

fn drift(h: &History) -> f64 {
    let e0 = h.energy[0];
    h.energy.iter().map(|e| (e - e0).abs()).fold(0.0, f64::max) / e0
}

#[test]
fn energy_is_conserved_without_damping_or_torque() {
    let model = FeModel::new(&Robot::sandia());
    // Initial rates: a rigid rotation plus the two lowest flexible modes (free hub and elbow).
    let md = modes(&model, 1.0, HubBoundary::Free, ElbowJoint::Free).unwrap();
    let low = md.shapes.column(2) / md.shapes.column(2).amax()
        + md.shapes.column(3) / md.shapes.column(3).amax();
    let rates =
        |rotation: f64, vibration: f64| DVector::from_element(model.n, rotation) + &low * vibration;
    // Small motion: 0.05 rad/s rotation, 0.02 rad/s modal rates (measured: 2.3e-8).
    let d_small = drift(&free_motion(&model, rates(0.05, 0.02), 1e-3, 2.0));
    assert!(d_small < 1e-6, "small-motion drift {d_small:e}");
    // Large motion: 3 rad/s whirl with 2 rad/s modal rates (measured: 1.5e-5 at 1 ms,
    // 6.8e-7 at 0.25 ms): the drift falls about as dt².
    let d1 = drift(&free_motion(&model, rates(3.0, 2.0), 1e-3, 2.0));
    let d2 = drift(&free_motion(&model, rates(3.0, 2.0), 2.5e-4, 2.0));
    assert!(d1 < 1e-4, "large-motion drift {d1:e}");
    assert!(
        d2 < d1 / 10.0,
        "drift must fall about as dt²: {d1:e} → {d2:e}"
    );
}

/// The rigid two-link arm with the robot's mass distribution: inboard body (everything up
/// to the elbow, stator included) turning with q1, outboard body with q1 + q2.
struct RigidArm {
    i1: f64,
    m2: f64,
    s2: f64,
    i2: f64,
    l1: f64,
}

impl RigidArm {
    fn of(robot: &Robot) -> RigidArm {
        let l1 = robot.inboard_length();
        let (mut i1, mut m2, mut s2, mut i2) = (0.0, 0.0, 0.0, 0.0);
        let mut s = 0.0;
        for (k, seg) in robot.segments.iter().enumerate() {
            let (a, b) = (s, s + seg.length);
            let rho = seg.mass_per_length;
            if k < robot.elbow {
                i1 += rho * (b.powi(3) - a.powi(3)) / 3.0;
            } else {
                let (a2, b2) = (a - l1, b - l1);
                m2 += rho * (b2 - a2);
                s2 += rho * (b2 * b2 - a2 * a2) / 2.0;
                i2 += rho * (b2.powi(3) - a2.powi(3)) / 3.0;
            }
            s = b;
        }
        let l = robot.length();
        for pm in &robot.point_masses {
            match pm.at {
                Place::Tip => {
                    m2 += pm.mass;
                    s2 += pm.mass * (l - l1);
                    i2 += pm.mass * (l - l1).powi(2);
                }
                Place::ElbowInboard | Place::ElbowOutboard => i1 += pm.mass * l1 * l1,
                other => panic!("test robot has no point mass at {other:?}"),
            }
        }
        for ri in &robot.rotary_inertias {
            match ri.at {
                Place::Hub | Place::ElbowInboard => i1 += ri.inertia,
                _ => i2 += ri.inertia,
            }
        }
        RigidArm { i1, m2, s2, i2, l1 }
    }

    /// Joint accelerations of the classic two-link equations under torques τ.
    fn accel(&self, q: [f64; 2], qd: [f64; 2], tau: [f64; 2]) -> [f64; 2] {
        let (c, s) = (q[1].cos(), q[1].sin());
        let m11 = self.i1 + self.m2 * self.l1 * self.l1 + self.i2 + 2.0 * self.l1 * self.s2 * c;
        let m12 = self.i2 + self.l1 * self.s2 * c;
        let m22 = self.i2;
        let h = self.l1 * self.s2 * s;
        let b1 = tau[0] + h * (2.0 * qd[0] * qd[1] + qd[1] * qd[1]);
        let b2 = tau[1] - h * qd[0] * qd[0];
        let det = m11 * m22 - m12 * m12;
        [(m22 * b1 - m12 * b2) / det, (m11 * b2 - m12 * b1) / det]
    }
}

#[test]
fn stiff_links_match_the_rigid_two_link_arm() {
    let mut robot = Robot::sandia();
    for s in &mut robot.segments {
        s.ei *= 1e4;
    }
    let model = FeModel::new(&robot);
    let rigid = RigidArm::of(&robot);
    // Smooth torques that start at zero, so the (now > 100 Hz) flexible modes stay quiet.
    let torque = |t: f64| {
        let w = (std::f64::consts::PI * t / 0.6).sin().powi(2);
        [5.0 * w * (1.0 - 2.0 * t), 1.5 * w]
    };
    let q0 = [-1.0, 1.0];
    let mut nm = Newmark::new(&model, NewmarkSettings::default());
    let s0 = nm
        .start(
            &model,
            0.0,
            model.undeformed(q0),
            DVector::zeros(model.n),
            torque(0.0),
        )
        .unwrap();
    let h = simulate(&model, &s0, &torque, 2e-4, 0.6, NewmarkSettings::default()).unwrap();
    // Rigid reference: RK4 at the same step.
    let (mut q, mut qd, dt) = (q0, [0.0, 0.0], 2e-4);
    let f = |t: f64, q: [f64; 2], qd: [f64; 2]| rigid.accel(q, qd, torque(t));
    let mut max_err: f64 = 0.0;
    let mut max_q: f64 = 0.0;
    for k in 0..h.t.len() - 1 {
        let t = k as f64 * dt;
        let add = |a: [f64; 2], b: [f64; 2], s: f64| [a[0] + s * b[0], a[1] + s * b[1]];
        let k1v = f(t, q, qd);
        let k1q = qd;
        let k2v = f(t + dt / 2.0, add(q, k1q, dt / 2.0), add(qd, k1v, dt / 2.0));
        let k2q = add(qd, k1v, dt / 2.0);
        let k3v = f(t + dt / 2.0, add(q, k2q, dt / 2.0), add(qd, k2v, dt / 2.0));
        let k3q = add(qd, k2v, dt / 2.0);
        let k4v = f(t + dt, add(q, k3q, dt), add(qd, k3v, dt));
        let k4q = add(qd, k3v, dt);
        for i in 0..2 {
            q[i] += dt / 6.0 * (k1q[i] + 2.0 * k2q[i] + 2.0 * k3q[i] + k4q[i]);
            qd[i] += dt / 6.0 * (k1v[i] + 2.0 * k2v[i] + 2.0 * k3v[i] + k4v[i]);
        }
        let fe = [h.q1[k + 1], h.q2[k + 1]];
        max_err = max_err.max((fe[0] - q[0]).abs()).max((fe[1] - q[1]).abs());
        max_q = max_q.max((q[0] - q0[0]).abs()).max((q[1] - q0[1]).abs());
    }
    // The motion is of order a radian; the stiff model follows the rigid one to 1e-4 of it.
    assert!(max_q > 0.3, "the test motion is too small: {max_q}");
    assert!(
        max_err < 1e-4 * max_q,
        "max joint-angle difference {max_err:e} rad over a motion of {max_q} rad"
    );
}

#[test]
fn work_balances_energy_change() {
    let mut robot = Robot::sandia();
    robot.damping = 0.002;
    let mut model = FeModel::new(&robot);
    model.joint_friction = [0.05, 0.02];
    let torque = |t: f64| if t < 0.3 { [4.0, -1.0] } else { [-4.0, 1.0] };
    let mut nm = Newmark::new(&model, NewmarkSettings::default());
    let s0 = nm
        .start(
            &model,
            0.0,
            model.undeformed([-1.0, 1.0]),
            DVector::zeros(model.n),
            [0.0, 0.0],
        )
        .unwrap();
    let h = simulate(&model, &s0, &torque, 1e-3, 0.6, NewmarkSettings::default()).unwrap();
    let k = h.len() - 1;
    let balance = h.energy[k] - h.energy[0] + h.dissipated[k] - h.work[k];
    assert!(h.dissipated[k] > 0.0);
    assert!(
        balance.abs() < 1e-3 * h.work.iter().fold(0.0f64, |a, w| a.max(w.abs())),
        "balance {balance:e}, work {}",
        h.work[k]
    );
}

#[test]
fn a_step_that_cannot_converge_is_an_error() {
    let model = FeModel::new(&Robot::sandia());
    let settings = NewmarkSettings {
        max_iterations: 1,
        tolerance: 1e-16,
        ..Default::default()
    };
    let mut nm = Newmark::new(&model, settings);
    let mut s = nm
        .start(
            &model,
            0.0,
            model.undeformed([0.0, 1.0]),
            DVector::from_element(model.n, 30.0),
            [7.0, 2.0],
        )
        .unwrap();
    let e = (0..50)
        .find_map(|_| nm.step(&model, &mut s, 0.05, [7.0, 2.0]).err())
        .expect("must fail");
    assert!(
        matches!(e, DynamicsError::NewmarkNotConverged { iterations: 1, .. }),
        "{e}"
    );
    assert!(e.to_string().contains("did not converge"));
    let e = simulate(
        &model,
        &s,
        &|_| [f64::NAN, 0.0],
        1e-3,
        0.01,
        NewmarkSettings::default(),
    )
    .unwrap_err();
    assert!(matches!(e, DynamicsError::NonFinite { .. }), "{e}");
    assert!(simulate(
        &model,
        &s,
        &|_| [0.0, 0.0],
        -1.0,
        0.01,
        NewmarkSettings::default()
    )
    .is_err());
}
