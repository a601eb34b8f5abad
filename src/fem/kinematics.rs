//! Inverse kinematics of the undeformed arm: the joint angles that put the tip at a point.

use crate::robot::{ElbowBranch, Robot};

/// Joint angles q = (q1, q2), rad, of the undeformed arm whose tip is at `tip`, on the given
/// elbow branch; `None` when the point is outside the annulus the arm can reach.
pub fn inverse_kinematics(robot: &Robot, tip: [f64; 2], branch: ElbowBranch) -> Option<[f64; 2]> {
    two_link_inverse_kinematics(robot.inboard_length(), robot.outboard_length(), tip, branch)
}

/// Joint angles of a two-link arm with link lengths `l1`, `l2` (hub to elbow, elbow to tip)
/// whose tip is at `tip`, on the given elbow branch; `None` outside |l1 − l2| ≤ |tip| ≤ l1 + l2.
pub fn two_link_inverse_kinematics(
    l1: f64,
    l2: f64,
    tip: [f64; 2],
    branch: ElbowBranch,
) -> Option<[f64; 2]> {
    let r2 = tip[0] * tip[0] + tip[1] * tip[1];
    let c2 = (r2 - l1 * l1 - l2 * l2) / (2.0 * l1 * l2);
    if !c2.is_finite() || !(-1.0..=1.0).contains(&c2) {
        return None;
    }
    let s2 = (1.0 - c2 * c2).sqrt()
        * if branch == ElbowBranch::Positive {
            1.0
        } else {
            -1.0
        };
    let q2 = s2.atan2(c2);
    let q1 = tip[1].atan2(tip[0]) - (l2 * s2).atan2(l1 + l2 * c2);
    Some([q1, q2])
}
