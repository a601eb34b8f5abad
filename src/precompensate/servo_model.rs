//! The inverse of a joint's known servo loop (Eq. 4, 5) with the optimal torque as its load:
//! the command that makes the PD law deliver exactly the torque the trajectory needs.
//!
//! If the joint follows θ_d, the motor of Eq. (4) must produce
//! u = τ* + J_m θ̈_rotor + B_m θ̇_d, τ* the optimal joint torque (the design model's load,
//! which has neither rotor nor friction) and θ̈_rotor the rotor's absolute acceleration
//! (θ̈_d at the hub; q̈_1 + q̈_2 at the elbow, whose stator rides on the inboard link). The PD
//! law of Eq. (5) with θ_m = θ_d gives K_p e + K_D ė = u for e = θ_c − θ_d: a stable
//! first-order filter (pole −K_p/K_D) of u, started from rest (u(0) = 0 for a rest-to-rest
//! trajectory whose torques start at zero). Then θ_c = θ_d + e, θ̇_c = θ̇_d + ė.
//!
//! Sampled at period h with the torque held between samples, the law applied over
//! [t_k, t_k + h) should equal the mean of u there; the filter is driven by the midpoint
//! value (u_k + u_{k+1})/2, integrated exactly for a piecewise-linear input, and ė is exact.
//!
//! Unlike the paper's identified operator (Eq. 7, 8), this inverse uses what the servo
//! designer knows (gains, rotor inertia, friction) and the optimizer's torques; it does not
//! know the truth model's finer mesh or damping, which feedback then corrects.

use crate::robot::Robot;

/// A joint's servo and motor as the precompensator knows them.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ServoModel {
    /// K_p, N·m/rad.
    pub kp: f64,
    /// K_D, N·m·s/rad.
    pub kd: f64,
    /// J_m, kg·m².
    pub rotor_inertia: f64,
    /// B_m, N·m·s/rad.
    pub friction: f64,
}

impl ServoModel {
    /// Joint `j` (0: hub, 1: elbow) of `robot`.
    pub fn of(robot: &Robot, j: usize) -> ServoModel {
        ServoModel {
            kp: robot.servos[j].kp,
            kd: robot.servos[j].kd,
            rotor_inertia: robot.motors[j].rotor_inertia,
            friction: robot.motors[j].friction,
        }
    }

    /// Whether the loop can be inverted: K_p > 0, K_D > 0, J_m ≥ 0, B_m ≥ 0, all finite.
    pub fn validate(&self) -> Result<(), (&'static str, f64, &'static str)> {
        let pos = |v: f64| v.is_finite() && v > 0.0;
        let nonneg = |v: f64| v.is_finite() && v >= 0.0;
        if !pos(self.kp) {
            return Err(("kp", self.kp, "a finite gain > 0, N·m/rad"));
        }
        if !pos(self.kd) {
            return Err(("kd", self.kd, "a finite gain > 0, N·m·s/rad"));
        }
        if !nonneg(self.rotor_inertia) {
            return Err(("rotor_inertia", self.rotor_inertia, "a finite inertia ≥ 0"));
        }
        if !nonneg(self.friction) {
            return Err(("friction", self.friction, "a finite coefficient ≥ 0"));
        }
        Ok(())
    }

    /// Time constant of the command filter, K_D/K_p, s.
    pub fn time_constant(&self) -> f64 {
        self.kd / self.kp
    }

    /// The motor torque u = τ + J_m θ̈_rotor + B_m θ̇ the joint needs, N·m.
    pub fn motor_torque(&self, tau: f64, rotor_accel: f64, rate: f64) -> f64 {
        tau + self.rotor_inertia * rotor_accel + self.friction * rate
    }

    /// (e, ė) on a uniform grid of step `h` for the motor torques `u` (see the module doc):
    /// the command offsets θ_c − θ_d and their exact rates.
    pub fn command_offset(&self, h: f64, u: &[f64]) -> (Vec<f64>, Vec<f64>) {
        let n = u.len();
        let a = self.kp / self.kd;
        let phi = (-a * h).exp();
        // ∫ over one step of a unit ramp's response, normalized: 1 − (1 − φ)/(a h).
        let ramp = 1.0 - (1.0 - phi) / (a * h);
        let v = |k: usize| 0.5 * (u[k] + u[(k + 1).min(n - 1)]) / self.kp;
        let mut e = Vec::with_capacity(n);
        let mut ed = Vec::with_capacity(n);
        let mut ek = 0.0;
        for k in 0..n {
            if k > 0 {
                ek = phi * ek + (1.0 - phi) * v(k - 1) + ramp * (v(k) - v(k - 1));
            }
            e.push(ek);
            ed.push(a * (v(k) - ek));
        }
        (e, ed)
    }

    /// How long after the torque ends the offset needs to decay from `e_end` to `tol`, s.
    pub fn settling_time(&self, e_end: f64, tol: f64) -> f64 {
        if e_end.abs() <= tol {
            0.0
        } else {
            (e_end.abs() / tol).ln() * self.time_constant()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The discrete PD law of Eq. (5), sampled at t_k with θ_m = θ_d, reproduces the mean
    /// motor torque of each period, and e tends to u/K_p for a constant torque.
    #[test]
    fn pd_law_returns_the_motor_torque() {
        let m = ServoModel {
            kp: 30.0,
            kd: 3.0,
            rotor_inertia: 0.003,
            friction: 0.05,
        };
        let h = 1e-3;
        let u: Vec<f64> = (0..2000)
            .map(|k| {
                let t = k as f64 * h;
                7.0 * (std::f64::consts::PI * t / 0.8).sin().powi(3) * (t < 0.8) as u8 as f64
                    + 0.5 * (t >= 0.8) as u8 as f64
            })
            .collect();
        let (e, ed) = m.command_offset(h, &u);
        for k in 0..u.len() - 1 {
            let pd = m.kp * e[k] + m.kd * ed[k];
            let mean = 0.5 * (u[k] + u[k + 1]);
            assert!((pd - mean).abs() < 1e-12, "k {k}: {pd} vs {mean}");
        }
        // ė is the derivative of e: central differences agree to O(h²) of the signal (away
        // from the torque's step at 0.8 s).
        for k in (1..790).chain(810..1990) {
            let fd = (e[k + 1] - e[k - 1]) / (2.0 * h);
            assert!(
                (fd - ed[k]).abs() < 2e-3 * 7.0 / m.kp / m.time_constant(),
                "k {k}"
            );
        }
        // Constant torque 0.5 N·m for 1.2 s = 12 time constants: e → u/K_p.
        assert!((e[1999] - 0.5 / m.kp).abs() < 1e-5 * 0.5 / m.kp); // e^-12 = 6e-6
        assert!((m.settling_time(1e-2, 1e-2 * (-3.0f64).exp()) - 0.3).abs() < 1e-12);
        assert!(m.validate().is_ok());
        assert_eq!(ServoModel { kd: 0.0, ..m }.validate().unwrap_err().0, "kd");
    }

    /// A rigid joint (load inertia J_L, motor J_m, B_m of Eq. 4) under the sampled PD law of
    /// Eq. (5) with a zero-order hold follows a rest-to-rest motion of 1 rad in 0.8 s to
    /// within 1e-4 rad when commanded by the servo-model inverse with τ* = J_L θ̈_d; the same
    /// loop commanded with θ_d itself (strategy B) lags by more than 0.05 rad.
    #[test]
    fn inverse_makes_a_rigid_joint_follow_the_motion() {
        let (jl, h, tf) = (1.36, 1e-3, 0.8);
        let m = ServoModel {
            kp: 30.0,
            kd: 3.0,
            rotor_inertia: 0.003,
            friction: 0.05,
        };
        // Quintic rest-to-rest motion and its derivatives.
        let motion = |t: f64| {
            let s = (t / tf).clamp(0.0, 1.0);
            let q = s * s * s * (10.0 - 15.0 * s + 6.0 * s * s);
            let qd = 30.0 * s * s * (1.0 - s) * (1.0 - s) / tf;
            let qdd = 60.0 * s * (1.0 - s) * (1.0 - 2.0 * s) / (tf * tf);
            (q, qd, qdd)
        };
        let n = 1200;
        let des: Vec<_> = (0..n).map(|k| motion(k as f64 * h)).collect();
        let u: Vec<f64> = des
            .iter()
            .map(|&(_, qd, qdd)| m.motor_torque(jl * qdd, qdd, qd))
            .collect();
        let (e, ed) = m.command_offset(h, &u);
        let run = |cmd: &dyn Fn(usize) -> (f64, f64)| {
            // (J_L + J_m) θ̈ = τ − B_m θ̇, τ held over each period; RK4 with 20 sub-steps.
            let (mut th, mut om, mut worst) = (0.0f64, 0.0f64, 0.0f64);
            for (k, d) in des.iter().enumerate().take(n - 1) {
                worst = worst.max((th - d.0).abs());
                let (c, cd) = cmd(k);
                let tau = m.kp * (c - th) + m.kd * (cd - om);
                let f = |w: f64| (tau - m.friction * w) / (jl + m.rotor_inertia);
                let dt = h / 20.0;
                for _ in 0..20 {
                    let k1 = (om, f(om));
                    let k2 = (om + 0.5 * dt * k1.1, f(om + 0.5 * dt * k1.1));
                    let k3 = (om + 0.5 * dt * k2.1, f(om + 0.5 * dt * k2.1));
                    let k4 = (om + dt * k3.1, f(om + dt * k3.1));
                    th += dt / 6.0 * (k1.0 + 2.0 * k2.0 + 2.0 * k3.0 + k4.0);
                    om += dt / 6.0 * (k1.1 + 2.0 * k2.1 + 2.0 * k3.1 + k4.1);
                }
            }
            worst
        };
        let with_inverse = run(&|k| (des[k].0 + e[k], des[k].1 + ed[k]));
        let plain = run(&|k| (des[k].0, des[k].1));
        assert!(
            with_inverse < 1e-4,
            "servo-model inverse: {with_inverse} rad"
        );
        assert!(plain > 0.05, "plain PD: {plain} rad");
    }
}
