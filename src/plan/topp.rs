//! Time-optimal path parametrization of the rigid two-link arm along the straight line AB
//! under the torque limits |τ_i| ≤ τ_i,max (Bobrow-style, in the reachability-analysis
//! form): the rigid-arm lower bound on t_f, and the optimizer's initial guess.
//!
//! The tip runs along p(s) = A + s (B − A), s ∈ [0, 1]. With q(s) from inverse kinematics,
//! q̇ = q′ ṡ and q̈ = q′ s̈ + q″ ṡ², the rigid equations of motion become
//! τ = a(s) s̈ + b(s) u with u = ṡ², a = M q′, b = M q″ + c(q, q′). On a grid s_0 … s_m
//! with u_{i+1} = u_i + 2 Δs s̈_i (s̈ constant per interval), the largest controllable u_i
//! is found backwards from u_m = 0 (a two-variable LP per grid point), and the time-optimal
//! profile is the greedy maximal-acceleration pass forwards inside those sets. The time is
//! t = Σ 2 Δs / (√u_i + √u_{i+1}); it converges at first order in Δs.

use super::rigid::RigidArm;
use crate::robot::ElbowBranch;

/// The rigid-arm time-optimal motion along the line, on its s grid.
#[derive(Debug, Clone)]
pub struct RigidOptimum {
    /// Minimum time, s.
    pub t_f: f64,
    /// Time at each grid point, s.
    pub t: Vec<f64>,
    /// Path parameter at each grid point.
    pub s: Vec<f64>,
    /// Joint angles at each grid point, rad.
    pub q: Vec<[f64; 2]>,
    /// Joint torques on each interval (held from grid point i to i + 1), N·m.
    pub tau: Vec<[f64; 2]>,
}

impl RigidOptimum {
    /// Torque at time t (piecewise constant on the grid intervals; zero outside [0, t_f]).
    pub fn torque_at(&self, t: f64) -> [f64; 2] {
        if !(0.0..self.t_f).contains(&t) {
            return [0.0, 0.0];
        }
        let i = self.t.partition_point(|&ti| ti <= t).saturating_sub(1);
        self.tau[i.min(self.tau.len() - 1)]
    }

    /// Fraction of [0, t_f] on which |τ_joint| ≥ (1 − 1e-6) τ_max.
    pub fn saturation_fraction(&self, joint: usize, tau_max: f64) -> f64 {
        let mut sat = 0.0;
        for i in 0..self.tau.len() {
            if self.tau[i][joint].abs() >= (1.0 - 1e-6) * tau_max {
                sat += self.t[i + 1] - self.t[i];
            }
        }
        sat / self.t_f
    }
}

/// Why the rigid-arm problem has no solution.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ToppError {
    #[error("path point s = {s:.4} at ({x:.4}, {y:.4}) m is outside the workspace of the undeformed arm (reach {inner:.4} m to {outer:.4} m from the hub)")]
    Unreachable {
        s: f64,
        x: f64,
        y: f64,
        inner: f64,
        outer: f64,
    },
    #[error(
        "the path passes through a kinematic singularity at s = {s:.4} (elbow straight or folded)"
    )]
    Singular { s: f64 },
    #[error(
        "no torque within the limits ({tau_max:?} N·m) keeps the arm on the path at s = {s:.4}"
    )]
    Infeasible { s: f64, tau_max: [f64; 2] },
}

/// q, q′ and q″ at one grid point.
type PathSample = ([f64; 2], [f64; 2], [f64; 2]);

/// Joint-space samples of the path: q, q′ and q″ at each grid point.
fn path_samples(
    arm: &RigidArm,
    a: [f64; 2],
    b: [f64; 2],
    branch: ElbowBranch,
    m: usize,
) -> Result<Vec<PathSample>, ToppError> {
    let d = [b[0] - a[0], b[1] - a[1]];
    let mut out = Vec::with_capacity(m + 1);
    for i in 0..=m {
        let s = i as f64 / m as f64;
        let p = [a[0] + s * d[0], a[1] + s * d[1]];
        let q = arm
            .inverse_kinematics(p, branch)
            .ok_or(ToppError::Unreachable {
                s,
                x: p[0],
                y: p[1],
                inner: (arm.l1 - arm.l2).abs(),
                outer: arm.l1 + arm.l2,
            })?;
        let j = arm.jacobian(q);
        let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
        if det.abs() < 1e-9 * arm.l1 * arm.l2 {
            return Err(ToppError::Singular { s });
        }
        let solve = |r: [f64; 2]| {
            [
                (j[1][1] * r[0] - j[0][1] * r[1]) / det,
                (-j[1][0] * r[0] + j[0][0] * r[1]) / det,
            ]
        };
        let qp = solve(d);
        let h = arm.tip_accel_bias(q, qp);
        let qpp = solve([-h[0], -h[1]]);
        out.push((q, qp, qpp));
    }
    Ok(out)
}

/// Largest u ≥ 0 with some s̈ such that |a s̈ + b u| ≤ τ_max and
/// lo ≤ u + 2 Δs s̈ ≤ hi; `None` if there is none. Vertex enumeration of a 2-D LP.
fn max_controllable(
    a: [f64; 2],
    b: [f64; 2],
    tau_max: [f64; 2],
    ds2: f64,
    lo: f64,
    hi: f64,
) -> Option<f64> {
    // Constraints as n·(u, s̈) ≤ r.
    let mut rows: [([f64; 2], f64); 7] = [([0.0; 2], 0.0); 7];
    for i in 0..2 {
        rows[2 * i] = ([b[i], a[i]], tau_max[i]);
        rows[2 * i + 1] = ([-b[i], -a[i]], tau_max[i]);
    }
    rows[4] = ([1.0, ds2], hi);
    rows[5] = ([-1.0, -ds2], -lo);
    rows[6] = ([-1.0, 0.0], 0.0);
    let feasible = |p: [f64; 2]| {
        rows.iter().all(|(n, r)| {
            n[0] * p[0] + n[1] * p[1] <= r + 1e-12 * (1.0 + r.abs() + n[0].abs() * p[0].abs())
        })
    };
    let mut best: Option<f64> = None;
    for i in 0..7 {
        for j in i + 1..7 {
            let (n1, r1) = rows[i];
            let (n2, r2) = rows[j];
            let det = n1[0] * n2[1] - n1[1] * n2[0];
            if det.abs() < 1e-300 {
                continue;
            }
            let p = [
                (r1 * n2[1] - n1[1] * r2) / det,
                (n1[0] * r2 - r1 * n2[0]) / det,
            ];
            if p[0].is_finite() && p[1].is_finite() && feasible(p) {
                best = Some(best.map_or(p[0], |v: f64| v.max(p[0])));
            }
        }
    }
    best
}

/// The rigid-arm time-optimal motion from rest at A to rest at B on `grid` intervals.
pub fn time_optimal(
    arm: &RigidArm,
    tau_max: [f64; 2],
    start: [f64; 2],
    end: [f64; 2],
    branch: ElbowBranch,
    grid: usize,
) -> Result<RigidOptimum, ToppError> {
    let m = grid.max(10);
    let samples = path_samples(arm, start, end, branch, m)?;
    let ds = 1.0 / m as f64;
    let coeff = |i: usize| -> ([f64; 2], [f64; 2]) {
        let (q, qp, qpp) = samples[i];
        let mm = arm.mass(q[1]);
        let a = [
            mm[0][0] * qp[0] + mm[0][1] * qp[1],
            mm[1][0] * qp[0] + mm[1][1] * qp[1],
        ];
        let c = arm.coriolis(q[1], qp);
        let b = [
            mm[0][0] * qpp[0] + mm[0][1] * qpp[1] + c[0],
            mm[1][0] * qpp[0] + mm[1][1] * qpp[1] + c[1],
        ];
        (a, b)
    };
    let coeffs: Vec<_> = (0..=m).map(coeff).collect();
    // Backward: controllable upper bounds.
    let mut hi = vec![0.0; m + 1];
    for i in (0..m).rev() {
        let (a, b) = coeffs[i];
        hi[i] = max_controllable(a, b, tau_max, 2.0 * ds, 0.0, hi[i + 1]).ok_or(
            ToppError::Infeasible {
                s: i as f64 * ds,
                tau_max,
            },
        )?;
    }
    // Forward: greedy maximal acceleration inside the controllable sets.
    let mut u = vec![0.0; m + 1];
    let mut tau = Vec::with_capacity(m);
    for i in 0..m {
        let (a, b) = coeffs[i];
        let (mut lo_acc, mut hi_acc) = (-u[i] / (2.0 * ds), (hi[i + 1] - u[i]) / (2.0 * ds));
        for j in 0..2 {
            let r1 = (tau_max[j] - b[j] * u[i]) / a[j];
            let r2 = (-tau_max[j] - b[j] * u[i]) / a[j];
            if a[j].abs() > 1e-14 {
                lo_acc = lo_acc.max(r1.min(r2));
                hi_acc = hi_acc.min(r1.max(r2));
            }
        }
        if hi_acc < lo_acc - 1e-9 * (1.0 + lo_acc.abs()) {
            return Err(ToppError::Infeasible {
                s: i as f64 * ds,
                tau_max,
            });
        }
        let sdd = hi_acc.max(lo_acc);
        u[i + 1] = (u[i] + 2.0 * ds * sdd).clamp(0.0, hi[i + 1]);
        let sdd = (u[i + 1] - u[i]) / (2.0 * ds);
        tau.push([a[0] * sdd + b[0] * u[i], a[1] * sdd + b[1] * u[i]]);
    }
    let mut t = vec![0.0; m + 1];
    for i in 0..m {
        let v = u[i].sqrt() + u[i + 1].sqrt();
        if v <= 0.0 {
            return Err(ToppError::Infeasible {
                s: i as f64 * ds,
                tau_max,
            });
        }
        t[i + 1] = t[i] + 2.0 * ds / v;
    }
    Ok(RigidOptimum {
        t_f: t[m],
        t,
        s: (0..=m).map(|i| i as f64 * ds).collect(),
        q: samples.iter().map(|x| x.0).collect(),
        tau,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Robot;

    #[test]
    fn time_scales_with_torque_and_matches_the_design_bound() {
        // τ → τ/2 leaves the path and stretches time by √2 (u scales with τ exactly).
        let robot = Robot::sandia();
        let arm = RigidArm::new(&robot);
        let b = ElbowBranch::Positive;
        let full = time_optimal(&arm, [7.0, 2.25], [0.8, -0.5], [0.8, 0.5], b, 2000).unwrap();
        let half = time_optimal(&arm, [3.5, 1.125], [0.8, -0.5], [0.8, 0.5], b, 2000).unwrap();
        assert!((half.t_f / full.t_f - 2f64.sqrt()).abs() < 1e-9);
        // The default arm's rigid-arm bound: about 0.87 s.
        assert!((full.t_f - 0.87).abs() < 0.01, "t_f {}", full.t_f);
        // Grid convergence: first order.
        let coarse = time_optimal(&arm, [7.0, 2.25], [0.8, -0.5], [0.8, 0.5], b, 1000).unwrap();
        assert!((coarse.t_f - full.t_f).abs() < 2e-3);
    }

    #[test]
    fn optimal_torques_replayed_follow_the_line() {
        // Integrate the rigid equations under the profile's torques (RK4) and check the tip
        // stays on the line and arrives at B at rest (independent of the LP construction).
        let robot = Robot::sandia();
        let arm = RigidArm::new(&robot);
        let sol = time_optimal(
            &arm,
            [7.0, 2.25],
            [0.8, -0.5],
            [0.8, 0.5],
            ElbowBranch::Positive,
            4000,
        )
        .unwrap();
        for (i, tau) in sol.tau.iter().enumerate() {
            for j in 0..2 {
                let lim = [7.0, 2.25][j];
                assert!(tau[j].abs() <= lim * (1.0 + 1e-9), "interval {i}: {tau:?}");
            }
        }
        let mut max_dev: f64 = 0.0;
        let (mut q, mut qd) = (sol.q[0], [0.0, 0.0]);
        let acc = |q: [f64; 2], qd: [f64; 2], tau: [f64; 2]| {
            let m = arm.mass(q[1]);
            let c = arm.coriolis(q[1], qd);
            let r = [tau[0] - c[0], tau[1] - c[1]];
            let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
            [
                (m[1][1] * r[0] - m[0][1] * r[1]) / det,
                (-m[1][0] * r[0] + m[0][0] * r[1]) / det,
            ]
        };
        for i in 0..sol.tau.len() {
            let h = sol.t[i + 1] - sol.t[i];
            let tau = sol.tau[i];
            let f = |q: [f64; 2], qd: [f64; 2]| (qd, acc(q, qd, tau));
            let add = |a: [f64; 2], b: [f64; 2], s: f64| [a[0] + s * b[0], a[1] + s * b[1]];
            let (k1q, k1v) = f(q, qd);
            let (k2q, k2v) = f(add(q, k1q, h / 2.0), add(qd, k1v, h / 2.0));
            let (k3q, k3v) = f(add(q, k2q, h / 2.0), add(qd, k2v, h / 2.0));
            let (k4q, k4v) = f(add(q, k3q, h), add(qd, k3v, h));
            for j in 0..2 {
                q[j] += h / 6.0 * (k1q[j] + 2.0 * k2q[j] + 2.0 * k3q[j] + k4q[j]);
                qd[j] += h / 6.0 * (k1v[j] + 2.0 * k2v[j] + 2.0 * k3v[j] + k4v[j]);
            }
            let tip = arm.tip(q);
            max_dev = max_dev.max((tip[0] - 0.8).abs());
        }
        let tip = arm.tip(q);
        assert!(max_dev < 5e-3, "max deviation {max_dev}");
        assert!((tip[1] - 0.5).abs() < 5e-3, "final tip {tip:?}");
        assert!(
            qd[0].abs() < 0.05 && qd[1].abs() < 0.05,
            "final rates {qd:?}"
        );
    }

    #[test]
    fn unreachable_and_tiny_torques() {
        let arm = RigidArm::new(&Robot::sandia());
        let e = time_optimal(
            &arm,
            [7.0, 2.25],
            [0.8, -0.5],
            [1.5, 0.5],
            ElbowBranch::Positive,
            100,
        )
        .unwrap_err();
        assert!(matches!(e, ToppError::Unreachable { .. }), "{e}");
        let slow = time_optimal(
            &arm,
            [7e-6, 2.25e-6],
            [0.8, -0.5],
            [0.8, 0.5],
            ElbowBranch::Positive,
            500,
        )
        .unwrap();
        assert!(slow.t_f > 500.0, "{}", slow.t_f);
    }
}
