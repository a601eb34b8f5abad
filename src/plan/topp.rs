//! Time-optimal path parametrization of the rigid two-link arm along the straight line AB
//! under the torque limits |τ_i| ≤ τ_i,max (Bobrow-style, in the reachability-analysis
//! form): the rigid-arm lower bound on t_f, and the optimizer's initial guess.
//!
//! The tip runs along p(s) = A + s (B − A), s ∈ [0, 1]. With q(s) from inverse kinematics,
//! q̇ = q′ ṡ and q̈ = q′ s̈ + q″ ṡ², the rigid equations of motion become
//! τ = a(s) s̈ + b(s) u with u = ṡ², a = M q′, b = M q″ + c(q, q′). On a grid s_0 … s_m,
//! s̈ is constant on each interval, u_{i+1} = u_i + 2 Δs_i s̈_i, and the torque limits hold
//! at the interval's midpoint, |a s̈_i + b (u_i + u_{i+1})/2| ≤ τ_max with a and b averaged
//! over its ends: a second-order rule that treats the line and its reverse alike. The
//! largest controllable u_i is found backwards from u_m = 0 (a two-variable LP per
//! interval), and the time-optimal profile is the greedy maximal-acceleration pass forwards
//! inside those sets. The time is t = Σ 2 Δs_i / (√u_i + √u_{i+1}), exact for constant s̈.
//! Near the ends u grows from zero like the distance to the end, so √u is not smooth in s
//! there and uniform intervals converge only at order 3/2; the grid is uniform in σ with
//! s = σ² (3 − 2σ) instead, in which √u is smooth.

use super::rigid::RigidArm;
use crate::robot::ElbowBranch;

/// The rigid-arm time-optimal motion along the line, on its s grid.
#[derive(Debug, Clone)]
pub struct RigidOptimum {
    /// Minimum time, s.
    pub t_f: f64,
    /// Estimated error of `t_f`: its change from the grid of half as many intervals, s
    /// (infinite when that grid has no solution).
    pub t_f_error: f64,
    /// Time at each grid point, s.
    pub t: Vec<f64>,
    /// Path parameter at each grid point.
    pub s: Vec<f64>,
    /// Joint angles at each grid point, rad.
    pub q: Vec<[f64; 2]>,
    /// Joint torques on each interval (at its midpoint, held from grid point i to i + 1),
    /// N·m.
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

/// Joint-space samples of the path: q, q′ and q″ at each point of `grid`.
fn path_samples(
    arm: &RigidArm,
    a: [f64; 2],
    b: [f64; 2],
    branch: ElbowBranch,
    grid: &[f64],
) -> Result<Vec<PathSample>, ToppError> {
    let d = [b[0] - a[0], b[1] - a[1]];
    let mut out = Vec::with_capacity(grid.len());
    for &s in grid {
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

/// A constraint n · (u_i, s̈_i) ≤ r on one interval.
type Row = ([f64; 2], f64);

/// The torque limits on an interval as rows in (u_i, s̈_i), for the torque
/// τ = a s̈_i + b u_i. In u_i and u_{i+1} = u_i + 2 Δs s̈_i it reads
/// τ = w₁ u_{i+1} + w₀ u_i with w₁ = a / (2 Δs), w₀ = b − w₁. Where both weights have one
/// sign (the joint's inertia along the path nearly vanishes, |a − Δs b| < Δs |b|), a large
/// u_i would force a small u_{i+1}, and the greedy forward pass would dip below the
/// velocity limit there; with `hold_at_ends` the row is then held at both ends,
/// u_i, u_{i+1} ≤ τ_max / |b|, which implies it.
fn torque_rows(
    a: [f64; 2],
    b: [f64; 2],
    tau_max: [f64; 2],
    ds: f64,
    hold_at_ends: bool,
) -> [Row; 4] {
    let mut rows = [([0.0; 2], 0.0); 4];
    for j in 0..2 {
        let w1 = a[j] / (2.0 * ds);
        if hold_at_ends && w1 * (b[j] - w1) > 0.0 {
            let cap = tau_max[j] / b[j].abs();
            rows[2 * j] = ([1.0, 0.0], cap);
            rows[2 * j + 1] = ([1.0, 2.0 * ds], cap);
        } else {
            rows[2 * j] = ([b[j], a[j]], tau_max[j]);
            rows[2 * j + 1] = ([-b[j], -a[j]], tau_max[j]);
        }
    }
    rows
}

/// Largest u ≥ 0 with some s̈ that meets the torque `rows` and lo ≤ u + 2 Δs s̈ ≤ hi;
/// `None` if there is none. Vertex enumeration of a 2-D LP.
fn max_controllable(torque: &[Row; 4], ds2: f64, lo: f64, hi: f64) -> Option<f64> {
    let mut rows: [Row; 7] = [([0.0; 2], 0.0); 7];
    rows[..4].copy_from_slice(torque);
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

/// The rigid-arm time-optimal motion from rest at A to rest at B on `grid` intervals
/// (graded towards both ends), with the change of t_f from half as many intervals as its
/// error estimate.
pub fn time_optimal(
    arm: &RigidArm,
    tau_max: [f64; 2],
    start: [f64; 2],
    end: [f64; 2],
    branch: ElbowBranch,
    grid: usize,
) -> Result<RigidOptimum, ToppError> {
    with_estimate(arm, tau_max, start, end, branch, grid, Rule::Midpoint)
}

/// [`time_optimal`] by the first-order rule: the torque rows at each interval's left end,
/// on a uniform grid, so that t_f is off by O(1/grid), differently for a line and its
/// reverse. The optimizer's initial guess is built from this profile, the one its
/// continuation and SQP were tuned from.
pub fn time_optimal_first_order(
    arm: &RigidArm,
    tau_max: [f64; 2],
    start: [f64; 2],
    end: [f64; 2],
    branch: ElbowBranch,
    grid: usize,
) -> Result<RigidOptimum, ToppError> {
    with_estimate(arm, tau_max, start, end, branch, grid, Rule::LeftEnd)
}

/// Where the torque limits of an interval are imposed.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Rule {
    /// At its midpoint, on the grid s = σ² (3 − 2σ).
    Midpoint,
    /// At its left end, on a uniform grid.
    LeftEnd,
}

/// The profile on max(grid, 10) intervals, with t_f's change from half as many.
fn with_estimate(
    arm: &RigidArm,
    tau_max: [f64; 2],
    start: [f64; 2],
    end: [f64; 2],
    branch: ElbowBranch,
    grid: usize,
    rule: Rule,
) -> Result<RigidOptimum, ToppError> {
    let solve = |m: usize| {
        let s = match rule {
            Rule::Midpoint => graded_grid(m),
            Rule::LeftEnd => (0..=m).map(|i| i as f64 / m as f64).collect(),
        };
        let samples = path_samples(arm, start, end, branch, &s)?;
        on_grid(arm, tau_max, &s, &samples, rule)
    };
    let m = grid.max(10);
    let mut fine = solve(m)?;
    fine.t_f_error = solve(m / 2).map_or(f64::INFINITY, |half| (fine.t_f - half.t_f).abs());
    Ok(fine)
}

/// s_i = σ² (3 − 2σ) at σ = i/m: intervals shrink towards both ends (as 3/m² there),
/// where the path speed starts from and returns to zero.
fn graded_grid(m: usize) -> Vec<f64> {
    (0..=m)
        .map(|i| {
            let x = i as f64 / m as f64;
            x * x * (3.0 - 2.0 * x)
        })
        .collect()
}

/// a = M q′ and b = M q″ + c(q, q′) at one path sample: τ = a s̈ + b ṡ².
fn coefficients(arm: &RigidArm, &(q, qp, qpp): &PathSample) -> ([f64; 2], [f64; 2]) {
    let mm = arm.mass(q[1]);
    let c = arm.coriolis(q[1], qp);
    let a = [
        mm[0][0] * qp[0] + mm[0][1] * qp[1],
        mm[1][0] * qp[0] + mm[1][1] * qp[1],
    ];
    let b = [
        mm[0][0] * qpp[0] + mm[0][1] * qpp[1] + c[0],
        mm[1][0] * qpp[0] + mm[1][1] * qpp[1] + c[1],
    ];
    (a, b)
}

/// The time-optimal profile on the path samples at `grid` under `rule`.
fn on_grid(
    arm: &RigidArm,
    tau_max: [f64; 2],
    grid: &[f64],
    samples: &[PathSample],
    rule: Rule,
) -> Result<RigidOptimum, ToppError> {
    let m = samples.len() - 1;
    let ds: Vec<f64> = match rule {
        Rule::Midpoint => grid.windows(2).map(|w| w[1] - w[0]).collect(),
        Rule::LeftEnd => vec![1.0 / m as f64; m],
    };
    let nodes: Vec<_> = samples.iter().map(|x| coefficients(arm, x)).collect();
    // Per interval, the torque in (u_i, s̈_i): τ = a s̈_i + b u_i; at the midpoint
    // a = ā + Δs_i b̄ and b = b̄ with ā, b̄ the mean of the ends.
    let coeffs: Vec<([f64; 2], [f64; 2])> = (0..m)
        .map(|i| match rule {
            Rule::Midpoint => {
                let (a0, b0) = nodes[i];
                let (a1, b1) = nodes[i + 1];
                let a = [0.5 * (a0[0] + a1[0]), 0.5 * (a0[1] + a1[1])];
                let b = [0.5 * (b0[0] + b1[0]), 0.5 * (b0[1] + b1[1])];
                ([a[0] + ds[i] * b[0], a[1] + ds[i] * b[1]], b)
            }
            Rule::LeftEnd => nodes[i],
        })
        .collect();
    let rows: Vec<[Row; 4]> = (0..m)
        .map(|i| {
            let (a, b) = coeffs[i];
            torque_rows(a, b, tau_max, ds[i], rule == Rule::Midpoint)
        })
        .collect();
    // Backward: controllable upper bounds.
    let mut hi = vec![0.0; m + 1];
    for i in (0..m).rev() {
        hi[i] = max_controllable(&rows[i], 2.0 * ds[i], 0.0, hi[i + 1]).ok_or(
            ToppError::Infeasible {
                s: grid[i],
                tau_max,
            },
        )?;
    }
    // Forward: greedy maximal acceleration inside the controllable sets.
    let mut u = vec![0.0; m + 1];
    let mut tau = Vec::with_capacity(m);
    for i in 0..m {
        let (mut lo_acc, mut hi_acc) = (-u[i] / (2.0 * ds[i]), (hi[i + 1] - u[i]) / (2.0 * ds[i]));
        for (n, r) in rows[i] {
            if n[1].abs() > 1e-14 {
                let bound = (r - n[0] * u[i]) / n[1];
                if n[1] > 0.0 {
                    hi_acc = hi_acc.min(bound);
                } else {
                    lo_acc = lo_acc.max(bound);
                }
            }
        }
        if hi_acc < lo_acc - 1e-9 * (1.0 + lo_acc.abs()) {
            return Err(ToppError::Infeasible {
                s: grid[i],
                tau_max,
            });
        }
        let sdd = hi_acc.max(lo_acc);
        u[i + 1] = (u[i] + 2.0 * ds[i] * sdd).clamp(0.0, hi[i + 1]);
        let sdd = (u[i + 1] - u[i]) / (2.0 * ds[i]);
        let (a, b) = coeffs[i];
        tau.push([a[0] * sdd + b[0] * u[i], a[1] * sdd + b[1] * u[i]]);
    }
    let mut t = vec![0.0; m + 1];
    for i in 0..m {
        let v = u[i].sqrt() + u[i + 1].sqrt();
        if v <= 0.0 {
            return Err(ToppError::Infeasible {
                s: grid[i],
                tau_max,
            });
        }
        t[i + 1] = t[i] + 2.0 * ds[i] / v;
    }
    Ok(RigidOptimum {
        t_f: t[m],
        t_f_error: 0.0,
        t,
        s: grid.to_vec(),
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

    const TAU: [f64; 2] = [7.0, 2.25];
    const POS: ElbowBranch = ElbowBranch::Positive;

    /// Test lines: the default one, a diagonal, and a long line near the workspace edge
    /// (endpoints at 0.99 of full reach, 45° either side of the x axis).
    fn lines(arm: &RigidArm) -> [([f64; 2], [f64; 2]); 3] {
        let r = 0.99 * (arm.l1 + arm.l2) * std::f64::consts::FRAC_1_SQRT_2;
        [
            ([0.8, -0.5], [0.8, 0.5]),
            ([0.9, -0.3], [0.5, 0.4]),
            ([r, -r], [r, r]),
        ]
    }

    /// The time-optimal time by integrating the phase-plane equations in time (RK4, step
    /// h): maximal deceleration backwards from rest at B, then maximal acceleration
    /// forwards from rest at A until the two speeds agree. Independent of the grid and
    /// its LP; valid for one switch, so it panics if the accelerating curve reaches the
    /// velocity limit (no feasible s̈) before it meets the decelerating one.
    fn phase_plane(arm: &RigidArm, start: [f64; 2], end: [f64; 2], h: f64) -> f64 {
        // Range of feasible s̈ at (s, ṡ).
        let range = |s: f64, v: f64| -> (f64, f64) {
            let (a, b) = coefficients(arm, &path_samples(arm, start, end, POS, &[s]).unwrap()[0]);
            let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
            for j in 0..2 {
                let r = [
                    (TAU[j] - b[j] * v * v) / a[j],
                    (-TAU[j] - b[j] * v * v) / a[j],
                ];
                lo = lo.max(r[0].min(r[1]));
                hi = hi.min(r[0].max(r[1]));
            }
            (lo, hi)
        };
        // One RK4 step of (s, ṡ) under s̈ = f(s, ṡ), direction ±1 in s.
        let step = |y: [f64; 2], dir: f64, f: &dyn Fn(f64, f64) -> f64| -> [f64; 2] {
            let g = |y: [f64; 2]| [dir * y[1], f(y[0], y[1])];
            let k1 = g(y);
            let k2 = g([y[0] + 0.5 * h * k1[0], y[1] + 0.5 * h * k1[1]]);
            let k3 = g([y[0] + 0.5 * h * k2[0], y[1] + 0.5 * h * k2[1]]);
            let k4 = g([y[0] + h * k3[0], y[1] + h * k3[1]]);
            [
                y[0] + h / 6.0 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0]),
                y[1] + h / 6.0 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1]),
            ]
        };
        // Backwards in time from B (s decreasing, ṡ growing): (s, ṡ) at steps of h.
        let decel = |s: f64, v: f64| {
            let (lo, hi) = range(s, v);
            if lo <= hi {
                -lo
            } else {
                f64::NAN
            }
        };
        let mut back = vec![[1.0, 0.0]];
        while back.last().unwrap()[0] > 0.0 {
            let y = step(*back.last().unwrap(), -1.0, &decel);
            if y[1].is_nan() {
                break;
            }
            back.push(y);
        }
        // Speed of the decelerating curve at s (back is ordered by decreasing s); infinite
        // before its start, where it would lie above the velocity limit.
        let v_back = |s: f64| {
            let k = back.partition_point(|y| y[0] > s);
            if k == back.len() {
                return (f64::INFINITY, f64::NAN);
            }
            assert!(k > 0, "s = {s} past B");
            let (y0, y1) = (back[k - 1], back[k]);
            let f = (y0[0] - s) / (y0[0] - y1[0]);
            (y0[1] + f * (y1[1] - y0[1]), (k - 1) as f64 + f)
        };
        let accel = |s: f64, v: f64| {
            let (lo, hi) = range(s, v);
            assert!(lo <= hi + 1e-9, "velocity limit reached at s = {s}");
            hi
        };
        let (mut y, mut n) = ([0.0, 0.0], 0);
        loop {
            let next = step(y, 1.0, &accel);
            let (vb, _) = v_back(next[0]);
            if next[1] >= vb {
                // Meet inside this step: linear in the step fraction.
                let gap0 = v_back(y[0]).0 - y[1];
                assert!(
                    gap0.is_finite(),
                    "met at the start of the decelerating curve"
                );
                let f = gap0 / (gap0 + next[1] - vb);
                let s = y[0] + f * (next[0] - y[0]);
                return h * (n as f64 + f + v_back(s).1);
            }
            y = next;
            n += 1;
        }
    }

    #[test]
    fn a_line_and_its_reverse_take_the_same_time() {
        // The grid and the interval rows are mirror images of each other under s → 1 − s, so
        // the discrete problems are too: equal to round-off.
        let arm = RigidArm::new(&Robot::sandia());
        for (a, b) in lines(&arm) {
            let fwd = time_optimal(&arm, TAU, a, b, POS, 2000).unwrap();
            let rev = time_optimal(&arm, TAU, b, a, POS, 2000).unwrap();
            assert!(
                (fwd.t_f - rev.t_f).abs() < 1e-9,
                "{a:?} to {b:?}: {} and {}",
                fwd.t_f,
                rev.t_f
            );
        }
    }

    #[test]
    fn default_grid_converged_to_a_tenth_of_a_millisecond() {
        // Against 32 times as many intervals; the error estimate bounds the difference.
        let arm = RigidArm::new(&Robot::sandia());
        let mut cases = lines(&arm).to_vec();
        // A radial line out to 0.999 of full reach, the stiffest case for the grid.
        cases.push(([0.3, 0.0], [0.999 * (arm.l1 + arm.l2), 0.0]));
        for (a, b) in cases {
            let sol = time_optimal(&arm, TAU, a, b, POS, 2000).unwrap();
            let fine = time_optimal(&arm, TAU, a, b, POS, 64000).unwrap();
            let err = (sol.t_f - fine.t_f).abs();
            assert!(
                err < 1e-4,
                "{a:?} to {b:?}: {} against {}",
                sol.t_f,
                fine.t_f
            );
            assert!(
                sol.t_f_error < 1e-4 && err <= sol.t_f_error,
                "{err} {}",
                sol.t_f_error
            );
        }
    }

    #[test]
    fn first_order_rule_converges_to_the_same_time() {
        // Its error is first order: 16 times as many intervals for a tenth of a millisecond.
        let arm = RigidArm::new(&Robot::sandia());
        let (a, b) = lines(&arm)[0];
        let sol = time_optimal(&arm, TAU, a, b, POS, 2000).unwrap();
        let coarse = time_optimal_first_order(&arm, TAU, a, b, POS, 2000).unwrap();
        let fine = time_optimal_first_order(&arm, TAU, a, b, POS, 32000).unwrap();
        assert!(
            coarse.t_f < fine.t_f && fine.t_f < sol.t_f,
            "{} {}",
            coarse.t_f,
            fine.t_f
        );
        assert!((sol.t_f - coarse.t_f).abs() < 5e-4 && (sol.t_f - fine.t_f).abs() < 5e-5);
        assert!(coarse.t_f_error > (sol.t_f - coarse.t_f).abs());
    }

    #[test]
    fn massless_outboard_link_moves_bang_bang_in_the_hub_angle() {
        // With nothing outboard of the elbow, τ1 = I1 q̈1 and τ2 = 0: along a line on which
        // q1 is monotone (r and the polar angle both grow) the fastest motion is bang-bang in
        // q1, t = 2 √(|Δq1| I1 / τ1,max).
        let arm = RigidArm {
            i2: 0.0,
            m2: 0.0,
            h2: 0.0,
            ..RigidArm::new(&Robot::sandia())
        };
        let (a, b) = ([0.4, 0.1], [0.5, 0.8]);
        let sol = time_optimal(&arm, TAU, a, b, POS, 2000).unwrap();
        assert!(
            sol.q.windows(2).all(|w| w[1][0] > w[0][0]),
            "q1 not monotone"
        );
        let dq1 = sol.q.last().unwrap()[0] - sol.q[0][0];
        let exact = 2.0 * (dq1 * arm.i1 / TAU[0]).sqrt();
        assert!(
            (sol.t_f - exact).abs() < 1e-6,
            "{} against {exact}",
            sol.t_f
        );
    }

    #[test]
    fn phase_plane_integration_gives_the_same_time() {
        // Lines whose optimal profile switches once, off the velocity limit (the line near
        // the edge touches it where the hub's inertia along the path vanishes).
        let arm = RigidArm::new(&Robot::sandia());
        for (a, b) in [lines(&arm)[0], lines(&arm)[1], ([0.8, -0.1], [0.8, 0.1])] {
            let sol = time_optimal(&arm, TAU, a, b, POS, 2000).unwrap();
            for (p, q) in [(a, b), (b, a)] {
                let direct = phase_plane(&arm, p, q, 2e-5);
                assert!(
                    (sol.t_f - direct).abs() < 1e-6,
                    "{p:?} to {q:?}: {} against {direct}",
                    sol.t_f
                );
            }
        }
    }
}
