//! The rigid two-link arm with the same mass distribution as the flexible one, and the
//! inverse kinematics of the undeformed arm.
//!
//! With the links rigid, Eq. (1) reduces to the two-link equations of motion
//!
//! ```text
//!     M(q) q̈ + c(q, q̇) = τ,
//!     M11 = I1 + I2 + m2 l1² + 2 l1 h2 cos q2,   M12 = I2 + l1 h2 cos q2,   M22 = I2,
//!     c   = l1 h2 sin q2 · [ −(2 q̇1 q̇2 + q̇2²),  q̇1² ],
//! ```
//!
//! where l1 is the hub-to-elbow length, I1 the inertia of everything inboard of the elbow
//! about the hub, and m2, h2, I2 the mass, first moment and inertia about the elbow of
//! everything outboard. A point mass exactly at the elbow is counted with its link by
//! [`Place`]; rotary inertias turn with the link their node belongs to. Distributed mass
//! is integrated exactly over each segment (ρA constant per segment).

use crate::robot::{ElbowBranch, Place, Robot};

/// Rigid two-link arm parameters (SI units).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RigidArm {
    /// Hub-to-elbow length l1, m.
    pub l1: f64,
    /// Elbow-to-tip length l2, m.
    pub l2: f64,
    /// Inertia of the inboard link about the hub, kg·m².
    pub i1: f64,
    /// Inertia of the outboard link about the elbow, kg·m².
    pub i2: f64,
    /// Mass of the outboard link, kg.
    pub m2: f64,
    /// First moment of the outboard link about the elbow, kg·m.
    pub h2: f64,
}

impl RigidArm {
    /// The rigid counterpart of `robot` (its links made infinitely stiff).
    pub fn new(robot: &Robot) -> RigidArm {
        let l1 = robot.inboard_length();
        let l2 = robot.outboard_length();
        let (mut i1, mut i2, mut m2, mut h2) = (0.0, 0.0, 0.0, 0.0);
        let mut s0 = 0.0;
        for (k, seg) in robot.segments.iter().enumerate() {
            let s1 = s0 + seg.length;
            let rho = seg.mass_per_length;
            if k < robot.elbow {
                i1 += rho * (s1 * s1 * s1 - s0 * s0 * s0) / 3.0;
            } else {
                let (a, b) = (s0 - l1, s1 - l1);
                m2 += rho * (b - a);
                h2 += rho * (b * b - a * a) / 2.0;
                i2 += rho * (b * b * b - a * a * a) / 3.0;
            }
            s0 = s1;
        }
        let outboard = |at: Place| -> Option<f64> {
            match at {
                Place::Hub | Place::ElbowInboard => None,
                Place::ElbowOutboard => Some(0.0),
                Place::Tip => Some(l2),
                Place::ArcLength(s) if s <= l1 => None,
                Place::ArcLength(s) => Some(s - l1),
            }
        };
        let inboard_radius = |at: Place| -> f64 {
            match at {
                Place::Hub => 0.0,
                Place::ArcLength(s) => s,
                _ => l1,
            }
        };
        for p in &robot.point_masses {
            match outboard(p.at) {
                Some(r) => {
                    m2 += p.mass;
                    h2 += p.mass * r;
                    i2 += p.mass * r * r;
                }
                None => {
                    let r = inboard_radius(p.at);
                    i1 += p.mass * r * r;
                }
            }
        }
        for j in &robot.rotary_inertias {
            match outboard(j.at) {
                Some(_) => i2 += j.inertia,
                None => i1 += j.inertia,
            }
        }
        RigidArm {
            l1,
            l2,
            i1,
            i2,
            m2,
            h2,
        }
    }

    /// Mass matrix M(q) (depends on q2 only).
    pub fn mass(&self, q2: f64) -> [[f64; 2]; 2] {
        let b = self.l1 * self.h2 * q2.cos();
        let m12 = self.i2 + b;
        [
            [
                self.i1 + self.i2 + self.m2 * self.l1 * self.l1 + 2.0 * b,
                m12,
            ],
            [m12, self.i2],
        ]
    }

    /// Velocity-dependent torques c(q, q̇).
    pub fn coriolis(&self, q2: f64, qd: [f64; 2]) -> [f64; 2] {
        let b = self.l1 * self.h2 * q2.sin();
        [
            -b * (2.0 * qd[0] * qd[1] + qd[1] * qd[1]),
            b * qd[0] * qd[0],
        ]
    }

    /// Joint torques τ = M(q) q̈ + c(q, q̇).
    pub fn torques(&self, q: [f64; 2], qd: [f64; 2], qdd: [f64; 2]) -> [f64; 2] {
        let m = self.mass(q[1]);
        let c = self.coriolis(q[1], qd);
        [
            m[0][0] * qdd[0] + m[0][1] * qdd[1] + c[0],
            m[1][0] * qdd[0] + m[1][1] * qdd[1] + c[1],
        ]
    }

    /// Tip position of the undeformed arm at joint angles q.
    pub fn tip(&self, q: [f64; 2]) -> [f64; 2] {
        let q12 = q[0] + q[1];
        [
            self.l1 * q[0].cos() + self.l2 * q12.cos(),
            self.l1 * q[0].sin() + self.l2 * q12.sin(),
        ]
    }

    /// Tip Jacobian ∂tip/∂q.
    pub fn jacobian(&self, q: [f64; 2]) -> [[f64; 2]; 2] {
        let q12 = q[0] + q[1];
        let (s1, c1, s12, c12) = (q[0].sin(), q[0].cos(), q12.sin(), q12.cos());
        [
            [-self.l1 * s1 - self.l2 * s12, -self.l2 * s12],
            [self.l1 * c1 + self.l2 * c12, self.l2 * c12],
        ]
    }

    /// The velocity-product part of the tip acceleration, ẍ = J q̈ + h(q, q̇).
    pub fn tip_accel_bias(&self, q: [f64; 2], qd: [f64; 2]) -> [f64; 2] {
        let q12 = q[0] + q[1];
        let w1 = qd[0] * qd[0];
        let w12 = (qd[0] + qd[1]) * (qd[0] + qd[1]);
        [
            -self.l1 * q[0].cos() * w1 - self.l2 * q12.cos() * w12,
            -self.l1 * q[0].sin() * w1 - self.l2 * q12.sin() * w12,
        ]
    }

    /// Inverse kinematics of the undeformed arm: the joint angles putting the tip at `tip`
    /// on the given elbow branch, or `None` outside the workspace
    /// |l1 − l2| ≤ |tip| ≤ l1 + l2.
    pub fn inverse_kinematics(&self, tip: [f64; 2], branch: ElbowBranch) -> Option<[f64; 2]> {
        crate::fem::two_link_inverse_kinematics(self.l1, self.l2, tip, branch)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sandia_inertia_and_start_configuration() {
        let robot = Robot::sandia();
        let arm = RigidArm::new(&robot);
        // The default arm's inertia about the hub, straight: 1.364 kg·m².
        let m = arm.mass(0.0);
        assert!((m[0][0] - 1.364).abs() < 1e-3, "hub inertia {}", m[0][0]);
        assert!((arm.l1 - 0.569).abs() < 1e-12 && (arm.l2 - 0.503).abs() < 1e-12);
        let q = arm
            .inverse_kinematics([0.8, -0.5], ElbowBranch::Positive)
            .unwrap();
        assert!((q[0].to_degrees() + 58.5099).abs() < 1e-4, "{:?}", q);
        assert!((q[1].to_degrees() - 56.8243).abs() < 1e-4, "{:?}", q);
        let tip = arm.tip(q);
        assert!((tip[0] - 0.8).abs() < 1e-12 && (tip[1] + 0.5).abs() < 1e-12);
        let qn = arm
            .inverse_kinematics([0.3, 0.7], ElbowBranch::Negative)
            .unwrap();
        assert!(qn[1] < 0.0);
        let t = arm.tip(qn);
        assert!((t[0] - 0.3).abs() < 1e-12 && (t[1] - 0.7).abs() < 1e-12);
        assert!(arm
            .inverse_kinematics([1.2, 0.0], ElbowBranch::Positive)
            .is_none());
        assert!(arm
            .inverse_kinematics([0.01, 0.0], ElbowBranch::Positive)
            .is_none());
    }

    #[test]
    fn equations_of_motion_conserve_energy() {
        // Free motion (τ = 0) of the rigid arm conserves T = ½ q̇ᵀ M q̇: RK4 check.
        let arm = RigidArm::new(&Robot::sandia());
        let f = |y: [f64; 4]| -> [f64; 4] {
            let m = arm.mass(y[1]);
            let c = arm.coriolis(y[1], [y[2], y[3]]);
            let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
            let a0 = (m[1][1] * -c[0] - m[0][1] * -c[1]) / det;
            let a1 = (-m[1][0] * -c[0] + m[0][0] * -c[1]) / det;
            [y[2], y[3], a0, a1]
        };
        let energy = |y: [f64; 4]| {
            let m = arm.mass(y[1]);
            0.5 * (m[0][0] * y[2] * y[2] + 2.0 * m[0][1] * y[2] * y[3] + m[1][1] * y[3] * y[3])
        };
        let mut y = [0.0, 1.0, 2.0, -3.0];
        let e0 = energy(y);
        let h = 1e-4;
        for _ in 0..10000 {
            let k1 = f(y);
            let y2 = std::array::from_fn(|i| y[i] + 0.5 * h * k1[i]);
            let k2 = f(y2);
            let y3 = std::array::from_fn(|i| y[i] + 0.5 * h * k2[i]);
            let k3 = f(y3);
            let y4 = std::array::from_fn(|i| y[i] + h * k3[i]);
            let k4 = f(y4);
            y = std::array::from_fn(|i| {
                y[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
            });
        }
        assert!(
            ((energy(y) - e0) / e0).abs() < 1e-9,
            "{} vs {}",
            energy(y),
            e0
        );
    }
}
