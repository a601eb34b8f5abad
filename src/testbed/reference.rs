//! A smooth rest-to-rest straight-line trajectory, for tests, benchmarks and demonstrations
//! before (or beside) an optimal one: the tip moves from A to B along the line on the quintic
//! s(σ) = 10σ³ − 15σ⁴ + 6σ⁵, σ = t/t_f (zero velocity and acceleration at both ends); the
//! joint angles are the exact inverse kinematics of the undeformed arm (inboard length L1
//! hub to elbow, outboard L2 elbow to tip), rates and accelerations follow analytically
//! (q̇ = J⁻¹ ṙ, q̈ = J⁻¹ (r̈ − J̇ q̇)), and the torques are the rigid-arm inverse dynamics of
//! the design model of Eq. (1): with every node turning with its link, θ = U q, the joint
//! torques are τ = Uᵀ r(θ, U q̇, U q̈, 0) (UᵀB = I for the torque matrix B of Eq. (1)).

use super::TestbedError;
use crate::fem::residual::Trig;
use crate::fem::FeModel;
use crate::trajectory::{Trajectory, TrajectorySample};
use crate::Robot;
use nalgebra::DVector;

/// The straight-line quintic trajectory of the robot's maneuver over `duration` s, sampled
/// at `rate_hz` (the last sample exactly at `duration`).
pub fn straight_line_quintic(
    robot: &Robot,
    duration: f64,
    rate_hz: f64,
) -> Result<Trajectory, TestbedError> {
    let bad = |field: &str, value: f64, expected: &str| TestbedError::Invalid {
        field: field.into(),
        value: value.to_string(),
        expected: expected.into(),
    };
    if !(duration.is_finite() && duration > 0.0) {
        return Err(bad("duration", duration, "a positive time in s"));
    }
    if !(rate_hz.is_finite() && rate_hz * duration >= 1.0) {
        return Err(bad("rate_hz", rate_hz, "at least one sample per duration"));
    }
    let (l1, l2) = (robot.inboard_length(), robot.outboard_length());
    let m = &robot.maneuver;
    let (a, b) = (m.start, m.end);
    let model = FeModel::new(robot);
    let n = model.n;
    let j = model.elbow_node;
    let steps = (duration * rate_hz).round() as usize;
    let mut samples = Vec::with_capacity(steps + 1);
    let mut r = DVector::zeros(n);
    let mut rate = DVector::zeros(n);
    let mut accel = DVector::zeros(n);
    for k in 0..=steps {
        let t = duration * k as f64 / steps as f64;
        let s = t / duration;
        let pos = s * s * s * (10.0 + s * (-15.0 + 6.0 * s));
        let vel = 30.0 * s * s * (1.0 - s) * (1.0 - s) / duration;
        let acc = 60.0 * s * (1.0 - s) * (1.0 - 2.0 * s) / (duration * duration);
        let d = [b[0] - a[0], b[1] - a[1]];
        let p = [a[0] + pos * d[0], a[1] + pos * d[1]];
        let q = crate::fem::two_link_inverse_kinematics(l1, l2, p, m.elbow).ok_or_else(|| {
            bad(
                "maneuver",
                p[0].hypot(p[1]),
                &format!("tip radii between {} and {} m", (l1 - l2).abs(), l1 + l2),
            )
        })?;
        let (s1, c1) = q[0].sin_cos();
        let (s12, c12) = (q[0] + q[1]).sin_cos();
        let jac = [
            [-l1 * s1 - l2 * s12, -l2 * s12],
            [l1 * c1 + l2 * c12, l2 * c12],
        ];
        let det = jac[0][0] * jac[1][1] - jac[0][1] * jac[1][0];
        if det.abs() < 1e-9 {
            return Err(bad(
                "maneuver elbow angle",
                q[1],
                "a path that avoids q2 = 0 (singular)",
            ));
        }
        let solve = |v: [f64; 2]| {
            [
                (jac[1][1] * v[0] - jac[0][1] * v[1]) / det,
                (-jac[1][0] * v[0] + jac[0][0] * v[1]) / det,
            ]
        };
        let qd = solve([vel * d[0], vel * d[1]]);
        let w12 = qd[0] + qd[1];
        let jdot_qd = [
            -l1 * c1 * qd[0] * qd[0] - l2 * c12 * w12 * w12,
            -l1 * s1 * qd[0] * qd[0] - l2 * s12 * w12 * w12,
        ];
        let qdd = solve([acc * d[0] - jdot_qd[0], acc * d[1] - jdot_qd[1]]);
        let theta = model.undeformed(q);
        for i in 0..n {
            let outboard = i > j;
            rate[i] = qd[0] + if outboard { qd[1] } else { 0.0 };
            accel[i] = qdd[0] + if outboard { qdd[1] } else { 0.0 };
        }
        model.residual(&Trig::of(&theta), &rate, &accel, [0.0, 0.0], &mut r);
        let tau1 = r.sum();
        let tau2 = r.rows(j + 1, n - j - 1).sum();
        samples.push(TrajectorySample {
            t,
            tau1,
            tau2,
            q1: q[0],
            q2: q[1],
            q1dot: qd[0],
            q2dot: qd[1],
            q1ddot: qdd[0],
            q2ddot: qdd[1],
            tip_x: p[0],
            tip_y: p[1],
        });
    }
    Ok(Trajectory { samples })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ik_matches_design_start_angles() {
        let r = Robot::sandia();
        let q = crate::fem::two_link_inverse_kinematics(
            r.inboard_length(),
            r.outboard_length(),
            r.maneuver.start,
            r.maneuver.elbow,
        )
        .unwrap();
        assert!((q[0].to_degrees() + 58.5099).abs() < 1e-4, "{q:?}");
        assert!((q[1].to_degrees() - 56.8243).abs() < 1e-4, "{q:?}");
    }
}
