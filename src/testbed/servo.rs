//! The digital joint servos (Eq. 5) and the sampled control loop around any plant.
//!
//! Every control period T (1 ms at the paper's 1000 Hz) the loop samples the sensors
//! ([`super::sensors`]), evaluates the PD law of Eq. (5),
//! K_i i_a = K_p (θ_c − θ_m) + K_D (θ̇_c − θ̇_m), with θ_m the encoder angle and θ̇_m the
//! filtered tachometer rate, clips it at ±τ_max (the amplifier's limit, counted), and holds
//! the torque constant over the period (zero-order hold) while the plant moves. The current
//! amplifier is ideal: the motor torque K_i i_a is the commanded one. Commands θ_c, θ̇_c come
//! from a [`JointCommands`] history, interpolated linearly between its samples (before the
//! first sample: the first angle, after the last: the last angle, both with zero rate).
//! Under open-loop drive (strategy A) the torque is the trajectory's τ*, interpolated the
//! same way, and zero outside its time span; it is clipped at ±τ_max like the servos'
//! (`robot.truth.amplifier_saturation = false` removes the clip as a diagnostic, still
//! counting the periods the demand exceeds τ_max).
//!
//! The plant is a trait ([`Plant`]), so the same loop runs the truth model of the arm and,
//! in tests, a rigid load whose closed-loop response is Eq. (6).

use super::log::{NodeLog, ServoLog, ServoLogRow};
use super::sensors::{Encoder, LowPass, NoiseSource, Tachometer};
use super::{TestbedError, TestbedSettings};
use crate::commands::JointCommands;
use crate::trajectory::Trajectory;
use crate::Robot;

/// Energy bookkeeping of a plant at one instant, J: the stored energies at that instant and
/// the work and dissipation accumulated since the start of the run.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct EnergySample {
    /// Time, s.
    pub t: f64,
    /// Work done by the motor torques since the start, ∫ τ·q̇ dt, per joint.
    pub motor_work: [f64; 2],
    /// Kinetic energy T (links, payloads, rotors).
    pub kinetic: f64,
    /// Strain energy U.
    pub strain: f64,
    /// Energy dissipated by the links' bending damping η since the start.
    pub bending_dissipated: f64,
    /// Energy dissipated by the motors' viscous friction B_m since the start.
    pub friction_dissipated: f64,
    /// Energy dissipated by the joints' Coulomb and static friction since the start
    /// (the work of the friction torques, −∫ τ_f·q̇ dt).
    pub coulomb_dissipated: f64,
}

impl EnergySample {
    /// Work in minus (energy stored + dissipated) relative to the start state `initial`.
    pub fn imbalance(&self, initial: &EnergySample) -> f64 {
        self.motor_work[0] + self.motor_work[1]
            - (self.kinetic - initial.kinetic)
            - (self.strain - initial.strain)
            - self.bending_dissipated
            - self.friction_dissipated
            - self.coulomb_dissipated
    }
}

/// What the servo loop drives: joint angles and rates to sample, a tip to log, and a step
/// under a torque held constant for `dt`.
pub trait Plant {
    /// True joint angles q1, q2, rad.
    fn joint_angles(&self) -> [f64; 2];
    /// True joint rates, rad/s.
    fn joint_rates(&self) -> [f64; 2];
    /// True tip position, m.
    fn tip(&self) -> [f64; 2];
    /// Move on by `dt` under the joint torques `tau` (N·m), held constant.
    fn advance(&mut self, tau: [f64; 2], dt: f64) -> Result<(), TestbedError>;
    /// Energy bookkeeping, if the plant keeps one.
    fn energy(&self) -> Option<EnergySample> {
        None
    }
    /// Positions of the arm's nodes, m, if the plant has them (for the animation).
    fn node_positions(&self) -> Option<Vec<[f64; 2]>> {
        None
    }
}

/// What the joint motors are given.
#[derive(Debug, Clone, Copy)]
pub enum Drive<'a> {
    /// Open loop: the trajectory's torques τ* as current commands (strategy A), zero outside
    /// its time span. The log's command columns then hold the trajectory's q*, q̇*.
    Torque(&'a Trajectory),
    /// PD servos (Eq. 5) following these commands (strategies B and C).
    Servo(&'a JointCommands),
}

/// A forward-only cursor for linear interpolation on increasing sample times.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Cursor {
    i: usize,
}

/// Where `t` falls among samples: before the first, inside interval (i, i+1) at weight w
/// of sample i+1, or after the last.
pub(crate) enum Located {
    Before,
    Inside(usize, f64),
    After,
}

impl Cursor {
    /// Locate `t` among `n ≥ 2` increasing times `time(0..n)`; cheap for increasing `t`.
    pub(crate) fn locate(&mut self, n: usize, time: impl Fn(usize) -> f64, t: f64) -> Located {
        if n == 0 || t < time(0) {
            return Located::Before;
        }
        if t > time(n - 1) {
            return Located::After;
        }
        if n == 1 {
            return Located::Inside(0, 0.0);
        }
        if self.i >= n - 1 || time(self.i) > t {
            self.i = 0;
        }
        while self.i + 2 < n && time(self.i + 1) <= t {
            self.i += 1;
        }
        let (t0, t1) = (time(self.i), time(self.i + 1));
        Located::Inside(self.i, ((t - t0) / (t1 - t0)).clamp(0.0, 1.0))
    }
}

/// θ_c, θ̇_c of both joints at time `t`: `[q1c, q1cdot, q2c, q2cdot]`.
pub(crate) fn command_at(c: &JointCommands, cur: &mut Cursor, t: f64) -> [f64; 4] {
    let s = &c.samples;
    match cur.locate(s.len(), |i| s[i].t, t) {
        Located::Before => [s[0].q1c, 0.0, s[0].q2c, 0.0],
        Located::After => {
            let l = s[s.len() - 1];
            [l.q1c, 0.0, l.q2c, 0.0]
        }
        Located::Inside(i, w) => {
            let (a, b) = (s[i], s[(i + 1).min(s.len() - 1)]);
            let l = |x: f64, y: f64| x + w * (y - x);
            [
                l(a.q1c, b.q1c),
                l(a.q1cdot, b.q1cdot),
                l(a.q2c, b.q2c),
                l(a.q2cdot, b.q2cdot),
            ]
        }
    }
}

/// A trajectory at time `t`: `([q1, q1dot, q2, q2dot], [tau1, tau2])`; outside its span the
/// end angles with zero rates and zero torque.
pub(crate) fn trajectory_at(tr: &Trajectory, cur: &mut Cursor, t: f64) -> ([f64; 4], [f64; 2]) {
    let s = &tr.samples;
    match cur.locate(s.len(), |i| s[i].t, t) {
        Located::Before => ([s[0].q1, 0.0, s[0].q2, 0.0], [0.0; 2]),
        Located::After => {
            let l = s[s.len() - 1];
            ([l.q1, 0.0, l.q2, 0.0], [0.0; 2])
        }
        Located::Inside(i, w) => {
            let (a, b) = (s[i], s[(i + 1).min(s.len() - 1)]);
            let l = |x: f64, y: f64| x + w * (y - x);
            (
                [
                    l(a.q1, b.q1),
                    l(a.q1dot, b.q1dot),
                    l(a.q2, b.q2),
                    l(a.q2dot, b.q2dot),
                ],
                [l(a.tau1, b.tau1), l(a.tau2, b.tau2)],
            )
        }
    }
}

/// What a servo-loop run produced.
#[derive(Debug, Clone)]
pub struct LoopOutput {
    /// One row per control period, at t0 + k T, k = 0 … periods.
    pub log: ServoLog,
    /// The plant's energy bookkeeping at the same instants (empty if it keeps none).
    pub energy: Vec<EnergySample>,
    /// Node positions every `settings.node_log_every` periods (empty if off or unavailable).
    pub nodes: NodeLog,
    /// Control periods in which the commanded torque exceeded ±τ_max (and was clipped, unless
    /// the truth model's amplifiers do not saturate).
    pub saturated_periods: [usize; 2],
    /// The control period T, s.
    pub dt: f64,
}

/// The sensors of both joints, built from the robot's sensor description and the settings.
struct SensorSet {
    encoders: [Encoder; 2],
    tachs: [Tachometer; 2],
    noise: NoiseSource,
}

impl SensorSet {
    fn new(
        robot: &Robot,
        settings: &TestbedSettings,
        home: [f64; 2],
        rate0: [f64; 2],
        dt: f64,
    ) -> Result<SensorSet, TestbedError> {
        let s = &robot.sensors;
        let counts = if settings.quantization {
            s.encoder_counts_per_rev
        } else {
            0
        };
        let bits = if settings.quantization {
            s.tach_bits
        } else {
            0
        };
        let noise = if settings.noise {
            s.tach_noise_std
        } else {
            0.0
        };
        let mut tachs = [Tachometer::new(bits, s.tach_range, noise, None); 2];
        if settings.tach_filter {
            for (tach, &y0) in tachs.iter_mut().zip(&rate0) {
                let f = LowPass::new(s.tach_filter_hz, dt, y0).ok_or_else(|| {
                    TestbedError::Invalid {
                        field: "sensors.tach_filter_hz".into(),
                        value: s.tach_filter_hz.to_string(),
                        expected: format!(
                            "0 < T·2π·f_c < 2 for the Euler low-pass to be stable \
                             (below {:.1} Hz at {} Hz sampling)",
                            1.0 / (std::f64::consts::PI * dt),
                            1.0 / dt
                        ),
                    }
                })?;
                *tach = Tachometer::new(bits, s.tach_range, noise, Some(f));
            }
        }
        Ok(SensorSet {
            encoders: [Encoder::new(counts, home[0]), Encoder::new(counts, home[1])],
            tachs,
            noise: NoiseSource::new(settings.seed),
        })
    }
}

/// Run the sampled control loop for `periods` control periods from time `t0`, starting
/// from the plant's present state (the encoders are homed there).
pub fn run_servo_loop<P: Plant>(
    plant: &mut P,
    robot: &Robot,
    drive: Drive<'_>,
    t0: f64,
    periods: usize,
    settings: &TestbedSettings,
) -> Result<LoopOutput, TestbedError> {
    robot.sensors.validate()?;
    let rate_hz = robot.sensors.sample_rate_hz;
    let dt = 1.0 / rate_hz;
    let mut sensors = SensorSet::new(
        robot,
        settings,
        plant.joint_angles(),
        plant.joint_rates(),
        dt,
    )?;
    let limits = [robot.motors[0].torque_max, robot.motors[1].torque_max];
    let clip = robot.truth.amplifier_saturation;
    let gains = robot.servos;
    let mut log = ServoLog {
        rows: Vec::with_capacity(periods + 1),
    };
    let mut energy = Vec::with_capacity(if plant.energy().is_some() {
        periods + 1
    } else {
        0
    });
    let mut nodes = NodeLog::default();
    let mut saturated = [0usize; 2];
    let mut cursor = Cursor::default();
    for k in 0..=periods {
        let t = t0 + k as f64 * dt;
        let q = plant.joint_angles();
        let qd = plant.joint_rates();
        let enc = [
            sensors.encoders[0].read(q[0]),
            sensors.encoders[1].read(q[1]),
        ];
        let tach = [
            sensors.tachs[0].sample(qd[0], &mut sensors.noise),
            sensors.tachs[1].sample(qd[1], &mut sensors.noise),
        ];
        let (cmd, demand) = match drive {
            Drive::Torque(tr) => trajectory_at(tr, &mut cursor, t),
            Drive::Servo(c) => {
                let c = command_at(c, &mut cursor, t);
                let pd = |j: usize| {
                    gains[j].kp * (c[2 * j] - enc[j]) + gains[j].kd * (c[2 * j + 1] - tach[j])
                };
                (c, [pd(0), pd(1)])
            }
        };
        let mut tau = [0.0; 2];
        for j in 0..2 {
            tau[j] = if clip {
                demand[j].clamp(-limits[j], limits[j])
            } else {
                demand[j]
            };
            if k < periods && demand[j].abs() > limits[j] {
                saturated[j] += 1;
            }
        }
        let tip = plant.tip();
        log.rows.push(ServoLogRow {
            t,
            q1c: cmd[0],
            q1cdot: cmd[1],
            q2c: cmd[2],
            q2cdot: cmd[3],
            q1_enc: enc[0],
            q2_enc: enc[1],
            q1dot_tach: tach[0],
            q2dot_tach: tach[1],
            tau1: tau[0],
            tau2: tau[1],
            q1_true: q[0],
            q2_true: q[1],
            tip_x: tip[0],
            tip_y: tip[1],
        });
        let every = settings.node_log_every;
        if every > 0 && k % every == 0 {
            if let Some(p) = plant.node_positions() {
                nodes.t.push(t);
                nodes.positions.push(p);
            }
        }
        if let Some(mut e) = plant.energy() {
            e.t = t;
            energy.push(e);
        }
        if k < periods {
            plant.advance(tau, dt)?;
        }
    }
    Ok(LoopOutput {
        log,
        energy,
        nodes,
        saturated_periods: saturated,
        dt,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::commands::CommandSample;
    use crate::robot::Servo;

    /// A free inertia, no friction: the plant of the derivative loop at high frequency.
    struct Inertia {
        j: f64,
        q: [f64; 2],
        qd: [f64; 2],
    }

    impl Plant for Inertia {
        fn joint_angles(&self) -> [f64; 2] {
            self.q
        }
        fn joint_rates(&self) -> [f64; 2] {
            self.qd
        }
        fn tip(&self) -> [f64; 2] {
            [0.0; 2]
        }
        fn advance(&mut self, tau: [f64; 2], dt: f64) -> Result<(), TestbedError> {
            for ((q, qd), t) in self.q.iter_mut().zip(&mut self.qd).zip(tau) {
                *q += *qd * dt + 0.5 * t / self.j * dt * dt;
                *qd += t / self.j * dt;
            }
            Ok(())
        }
    }

    /// The sampled rate loop on an inertia J (held torque, Euler tachometer filter with
    /// a = T·2π f_c) is stable exactly for K_D T / J < 4/a − 2 (Jury's test on its 2 × 2
    /// recursion: det = 1 − a, 1 + trace + det = 4 − 2a − a K_D T / J): the limit that the
    /// 1 kHz rate puts on the derivative gains (docs/testbed.md, "Choosing the servo gains").
    #[test]
    fn derivative_gain_limit_of_the_sampled_loop() {
        let mut robot = Robot::sandia();
        let (t, j) = (1.0 / robot.sensors.sample_rate_hz, 0.0131);
        let a = t * 2.0 * std::f64::consts::PI * robot.sensors.tach_filter_hz;
        let limit = j * (4.0 / a - 2.0) / t;
        assert!((limit - 57.2).abs() < 0.1, "{limit}");
        let settings = TestbedSettings {
            noise: false,
            quantization: false,
            ..TestbedSettings::default()
        };
        let hold = JointCommands {
            samples: vec![CommandSample {
                t: 0.0,
                q1c: 0.0,
                q1cdot: 0.0,
                q2c: 0.0,
                q2cdot: 0.0,
            }],
        };
        let hub_max = robot.motors[0].torque_max;
        let mut final_torque = |factor: f64| {
            let kd = factor * limit;
            robot.servos = [Servo { kp: 1e-9, kd }, Servo { kp: 1e-9, kd }];
            let mut plant = Inertia {
                j,
                q: [0.0; 2],
                qd: [1e-3; 2],
            };
            let out = run_servo_loop(&mut plant, &robot, Drive::Servo(&hold), 0.0, 400, &settings)
                .unwrap();
            let last = &out.log.rows[300..];
            last.iter().map(|r| r.tau1.abs()).fold(0.0, f64::max)
        };
        // 0.9 of the limit: complex poles of modulus √(1 − a), the torque dies out; 1.1: a
        // real pole beyond −1, the torque alternates sign every period up to the clip.
        assert!(final_torque(0.9) < 1e-9, "{}", final_torque(0.9));
        assert_eq!(final_torque(1.1), hub_max);
    }

    #[test]
    fn command_interpolation_and_hold() {
        let c = JointCommands {
            samples: vec![
                CommandSample {
                    t: 0.0,
                    q1c: 0.0,
                    q1cdot: 1.0,
                    q2c: 1.0,
                    q2cdot: 0.0,
                },
                CommandSample {
                    t: 1.0,
                    q1c: 1.0,
                    q1cdot: 1.0,
                    q2c: 3.0,
                    q2cdot: 2.0,
                },
            ],
        };
        let mut cur = Cursor::default();
        assert_eq!(command_at(&c, &mut cur, -1.0), [0.0, 0.0, 1.0, 0.0]);
        assert_eq!(command_at(&c, &mut cur, 0.25), [0.25, 1.0, 1.5, 0.5]);
        assert_eq!(command_at(&c, &mut cur, 1.0), [1.0, 1.0, 3.0, 2.0]);
        assert_eq!(command_at(&c, &mut cur, 2.0), [1.0, 0.0, 3.0, 0.0]);
        // The cursor also works backwards in time.
        assert_eq!(command_at(&c, &mut cur, 0.5), [0.5, 1.0, 2.0, 1.0]);
    }
}
