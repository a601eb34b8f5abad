//! Known-answer checks of the FE model: the default robot's numbers, Euler–Bernoulli
//! cantilever frequencies, rigid-rotation invariance and the exact Jacobian.

use super::residual::Trig;
use super::*;
use crate::dynamics::{modes, ElbowJoint, HubBoundary};
use crate::robot::{Segment, SegmentKind};
use nalgebra::DVector;

fn sandia() -> FeModel {
    FeModel::new(&Robot::sandia())
}

/// A uniform cantilever of link 1's properties cut into `elements` equal elements (the
/// "elbow" splits it after the first element and is locked in the modal analysis).
pub(crate) fn uniform_link(elements: usize) -> Robot {
    let mut r = Robot::sandia();
    let (l, ei, rho_a) = (0.489, r.segments[1].ei, 1.96);
    let seg = |n: usize| Segment {
        kind: SegmentKind::Link,
        name: "beam".into(),
        length: l * n as f64 / elements as f64,
        ei,
        mass_per_length: rho_a,
        elements: n,
    };
    r.segments = vec![seg(1), seg(elements - 1)];
    r.elbow = 1;
    r.point_masses.clear();
    r.rotary_inertias.clear();
    r
}

#[test]
fn default_robot_geometry_and_inertia() {
    let m = sandia();
    assert_eq!(m.n, 11);
    assert_eq!(m.elbow_node, 5);
    assert!((m.node_s[10] - 1.072).abs() < 1e-12);
    // Straight arm turning rigidly at 1 rad/s: 2T = Σ M_mn = inertia about the hub.
    let inertia: f64 = m.mass.iter().sum();
    assert!((inertia - 1.364).abs() < 5e-4, "hub inertia {inertia}");
    // Tip of the undeformed arm at q = (−58.5°, 56.8°) is within 0.2 mm of A = (0.8, −0.5).
    let tip = m.tip(&m.undeformed([-58.5f64.to_radians(), 56.8f64.to_radians()]));
    assert!((tip[0] - 0.8).hypot(tip[1] + 0.5) < 2e-4, "{tip:?}");
    // The exact inverse kinematics puts it on A to round-off.
    let q = inverse_kinematics(
        &Robot::sandia(),
        [0.8, -0.5],
        crate::robot::ElbowBranch::Positive,
    )
    .unwrap();
    assert!(
        (q[0].to_degrees() + 58.5099).abs() < 1e-3 && (q[1].to_degrees() - 56.8243).abs() < 1e-3,
        "{q:?}"
    );
    let tip = m.tip(&m.undeformed(q));
    assert!((tip[0] - 0.8).hypot(tip[1] + 0.5) < 1e-12);
    assert!(inverse_kinematics(
        &Robot::sandia(),
        [1.2, 0.0],
        crate::robot::ElbowBranch::Positive
    )
    .is_none());
}

#[test]
fn default_robot_frequencies() {
    let m = sandia();
    let locked = modes(&m, 0.0, HubBoundary::Clamped, ElbowJoint::Locked)
        .unwrap()
        .frequencies_hz;
    let free = modes(&m, 0.0, HubBoundary::Clamped, ElbowJoint::Free)
        .unwrap()
        .frequencies_hz;
    // The default arm: about 1.85 and 5.1 Hz locked; about 3.7 and 12 Hz with a free elbow
    // (whose first mode is the 0 Hz elbow rotation).
    assert!(
        (locked[0] - 1.85).abs() < 0.05 && (locked[1] - 5.1).abs() < 0.15,
        "{locked:?}"
    );
    assert!(free[0].abs() < 1e-3, "{free:?}");
    assert!(
        (free[1] - 3.7).abs() < 0.1 && (free[2] - 12.0).abs() < 0.4,
        "{free:?}"
    );
}

#[test]
fn cantilever_converges_to_euler_bernoulli() {
    let r = uniform_link(3);
    let (l, ei, rho_a): (f64, f64, f64) = (0.489, r.segments[0].ei, 1.96);
    let exact = |beta_l: f64| {
        beta_l * beta_l * (ei / (rho_a * l.powi(4))).sqrt() / (2.0 * std::f64::consts::PI)
    };
    let (f1, f2) = (exact(1.875_104_068_7), exact(4.694_091_132_9));
    let mut prev = f64::INFINITY;
    let mut errors = vec![];
    for elements in [3, 5, 10, 20] {
        let m = FeModel::new(&uniform_link(elements));
        let f = modes(&m, 0.0, HubBoundary::Clamped, ElbowJoint::Locked)
            .unwrap()
            .frequencies_hz;
        let (e1, e2) = ((f[0] - f1).abs() / f1, (f[1] - f2).abs() / f2);
        assert!(e1 < prev, "error must fall with refinement");
        prev = e1;
        errors.push((elements, e1, e2));
    }
    // 3 elements: about 2 %; 20 elements: under 0.1 %; second mode converges too.
    assert!(errors[0].1 < 0.03 && errors[0].1 > 0.005, "{errors:?}");
    assert!(errors[3].1 < 1e-3, "{errors:?}");
    assert!(errors[3].2 < 5e-3, "{errors:?}");
    // Rate ~ 1/elements²: from 10 to 20 elements the error falls by 3–5×.
    let ratio = errors[2].1 / errors[3].1;
    assert!((3.0..5.0).contains(&ratio), "{errors:?}");
}

#[test]
fn rigid_rotation_has_no_strain_force() {
    let m = sandia();
    let theta = m.undeformed([0.3, 0.7]).add_scalar(1.234);
    let zero = DVector::zeros(m.n);
    let mut r = DVector::zeros(m.n);
    m.residual(&Trig::of(&theta), &zero, &zero, [0.0, 0.0], &mut r);
    assert!(r.amax() < 1e-12, "{r}");
    // A bent arm does produce one, and it is the gradient of U (∂U/∂θ = elastic row).
    let bent = DVector::from_fn(m.n, |i, _| 0.3 + 0.05 * (i as f64).sin());
    m.residual(&Trig::of(&bent), &zero, &zero, [0.0, 0.0], &mut r);
    for i in 0..m.n {
        let h = 1e-6;
        let (mut p, mut q) = (bent.clone(), bent.clone());
        p[i] += h;
        q[i] -= h;
        let du = (m.strain_energy(&p) - m.strain_energy(&q)) / (2.0 * h);
        assert!(
            (du - r[i]).abs() < 1e-6 * (1.0 + du.abs()),
            "node {i}: {du} vs {}",
            r[i]
        );
    }
}

#[test]
fn jacobians_match_finite_differences() {
    let mut robot = Robot::sandia();
    robot.damping = 0.01;
    let mut m = FeModel::new(&robot);
    m.joint_friction = [0.05, 0.02];
    let n = m.n;
    let theta = DVector::from_fn(n, |i, _| 0.2 + 0.1 * (1.3 * i as f64).sin());
    let rate = DVector::from_fn(n, |i, _| 1.0 + 0.5 * (0.7 * i as f64).cos());
    let accel = DVector::from_fn(n, |i, _| 3.0 * (0.4 * i as f64).sin());
    let tau = [1.5, -0.4];
    let (mut dt, mut dv, mut da) = (
        DMatrix::zeros(n, n),
        DMatrix::zeros(n, n),
        DMatrix::zeros(n, n),
    );
    m.residual_jacobians(&Trig::of(&theta), &rate, &accel, &mut dt, &mut dv, &mut da);
    let res = |th: &DVector<f64>, v: &DVector<f64>, a: &DVector<f64>| {
        let mut r = DVector::zeros(n);
        m.residual(&Trig::of(th), v, a, tau, &mut r);
        r
    };
    let h = 1e-6;
    for k in 0..n {
        let e = DVector::from_fn(n, |i, _| if i == k { h } else { 0.0 });
        let fd_t =
            (res(&(&theta + &e), &rate, &accel) - res(&(&theta - &e), &rate, &accel)) / (2.0 * h);
        let fd_v =
            (res(&theta, &(&rate + &e), &accel) - res(&theta, &(&rate - &e), &accel)) / (2.0 * h);
        let fd_a =
            (res(&theta, &rate, &(&accel + &e)) - res(&theta, &rate, &(&accel - &e))) / (2.0 * h);
        for (fd, an, name) in [(fd_t, &dt, "θ"), (fd_v, &dv, "θ̇"), (fd_a, &da, "θ̈")] {
            let err = (fd - an.column(k)).amax();
            assert!(
                err < 1e-5 * (1.0 + an.amax()),
                "∂r/∂{name} column {k}: error {err}"
            );
        }
    }
    // Newmark's combination is the weighted sum.
    let mut j = DMatrix::zeros(n, n);
    m.jacobian(&Trig::of(&theta), &rate, &accel, [1.0, 0.01, 2e-5], &mut j);
    assert!((j - (&da + &dv * 0.01 + &dt * 2e-5)).amax() < 1e-10);
}
