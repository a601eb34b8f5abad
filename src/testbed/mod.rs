//! The virtual testbed (`docs/testbed.md`): joint servos and sensors around a truth model
//! of the arm, standing in for the paper's hardware.
//!
//! - Actuators, Eq. (4): J_m θ̈_m + B_m θ̇_m = K_i i_a − τ_L. The amplifier is ideal (the
//!   current follows its command), so the motor torque is K_i i_a, clipped at ±τ_max
//!   (counted; open-loop torques too). The rotor inertia J_m turns with the joint (direct
//!   drive): in the truth model it is a rotary inertia on the hub node (hub motor) and on the
//!   outboard elbow node (elbow motor), and B_m is a viscous joint friction on the joint rate.
//! - Digital PD servo, Eq. (5), K_i i_a = K_p (θ_c − θ_m) + K_D (θ̇_c − θ̇_m), at the sensors'
//!   sample rate (1 kHz) with zero-order hold ([`servo`]); with a rigid load it gives the
//!   closed loop of Eq. (6), J θ̈ + (B_m + K_D) θ̇ + K_p θ = K_D θ̇_c + K_p θ_c − τ_L.
//! - Sensors ([`sensors`]): quantized encoders, tachometers through an A/D with seeded
//!   Gaussian noise and the 100 Hz Euler low-pass.
//! - Truth model ([`truth`]): the robot re-meshed finer, with link damping η and the motors,
//!   integrated by Newmark-β with sub-steps inside each control period, and the
//!   imperfections of a real arm (`robot.truth`): joint Coulomb friction with a static
//!   level (stick–slip resolved per sub-step), amplifier saturation, link EI and tip mass
//!   error against the design model.
//! - Strategies (the paper's Fig. 7): A, the optimal torques τ* as current commands (zero
//!   current after t_f); B, PD servos commanded with q*, q̇*; C, PD servos with any
//!   [`JointCommands`] (the precompensator's output).
//! - Metrics ([`metrics`]) and the 1 kHz log ([`log`]).
//!
//! ```no_run
//! use flexslew::testbed::{run_testbed, Strategy, TestbedSettings};
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let robot = flexslew::Robot::sandia();
//! let trajectory = flexslew::trajectory::Trajectory::read_csv("trajectory.csv".as_ref())?;
//! let run = run_testbed(&robot, &trajectory, Strategy::B, &TestbedSettings::default())?;
//! println!("max tip deviation {:.3} m", run.metrics.max_tip_deviation_m);
//! run.log.write_csv("testbed_B.csv".as_ref())?;
//! # Ok(()) }
//! ```

pub mod log;
pub mod metrics;
pub mod reference;
pub mod sensors;
pub mod servo;
pub mod truth;

pub use log::{NodeLog, ServoLog, ServoLogError, ServoLogRow};
pub use metrics::{compute_metrics, JointAngleSource, TestbedMetrics};
pub use servo::{run_servo_loop, Drive, EnergySample, LoopOutput, Plant};
pub use truth::{TruthPlant, TruthStats, FRICTION_ATTEMPTS, STICK_RATE_TOL};

use crate::commands::JointCommands;
use crate::dynamics::NewmarkSettings;
use crate::io::fmt_num;
use crate::trajectory::Trajectory;
use crate::Robot;

/// How the joints are driven (the paper's Fig. 7).
#[derive(Debug, Clone, PartialEq)]
pub enum Strategy {
    /// The trajectory's torques τ* as current commands, open loop; zero current after t_f.
    A,
    /// PD servos commanded with the trajectory's q*, q̇* (no precompensation).
    B,
    /// PD servos with these commands (e.g. precompensated ones).
    C(JointCommands),
}

impl Strategy {
    /// "A", "B" or "C".
    pub fn name(&self) -> &'static str {
        match self {
            Strategy::A => "A",
            Strategy::B => "B",
            Strategy::C(_) => "C",
        }
    }
}

/// The longest settling time accepted, s.
pub const MAX_SETTLE_S: f64 = 60.0;

/// Settings of a testbed run. Sensor, servo, motor and truth-model parameters come from the
/// [`Robot`]; these switch parts of the hardware model on and off.
#[derive(Debug, Clone, PartialEq)]
pub struct TestbedSettings {
    /// Time simulated after t_f, with the servos holding the final command (strategy A: zero
    /// current), s, from 0 to [`MAX_SETTLE_S`]. Default 2.0.
    pub settle_time: f64,
    /// Seed of the tachometer noise. Default 1.
    pub seed: u64,
    /// Tachometer noise (standard deviation `robot.sensors.tach_noise_std`). Default on.
    pub noise: bool,
    /// Encoder and tachometer A/D quantization. Default on.
    pub quantization: bool,
    /// The tachometers' Euler low-pass (off: the PD law sees the A/D output). Default on.
    pub tach_filter: bool,
    /// Joint angle used for the tracking error. Default: the encoder angle.
    pub joint_error_source: JointAngleSource,
    /// The truth model's Newmark–Newton settings. Default: [`NewmarkSettings::default`].
    pub newmark: NewmarkSettings,
    /// Record the arm's node positions every this many control periods (0: never).
    /// Default 10 (every 10 ms at 1 kHz), for the animation.
    pub node_log_every: usize,
}

impl Default for TestbedSettings {
    fn default() -> Self {
        TestbedSettings {
            settle_time: 2.0,
            seed: 1,
            noise: true,
            quantization: true,
            tach_filter: true,
            joint_error_source: JointAngleSource::Encoder,
            newmark: NewmarkSettings::default(),
            node_log_every: 10,
        }
    }
}

impl TestbedSettings {
    /// Check the settings before any work (called by [`run_testbed`]): the settle time
    /// within 0 to [`MAX_SETTLE_S`], Newmark's ½ ≤ γ ≤ 1 and γ/2 ≤ β ≤ ½ (unconditionally
    /// stable), a Newton tolerance from 1e-16 to 1e-2 and 1 to 1000 Newton iterations. The error names the field, its value and the range.
    pub fn validate(&self) -> Result<(), crate::io::OutOfRange> {
        use crate::io::{check_range, OutOfRange};
        check_range("settle_time", self.settle_time, 0.0, MAX_SETTLE_S, "s")?;
        let nm = &self.newmark;
        check_range("newmark.gamma", nm.gamma, 0.5, 1.0, "")?;
        check_range("newmark.beta", nm.beta, 0.5 * nm.gamma, 0.5, "")?;
        check_range("newmark.tolerance", nm.tolerance, 1e-16, 1e-2, "")?;
        if nm.max_iterations == 0 || nm.max_iterations > 1000 {
            return Err(OutOfRange::new(
                "newmark.max_iterations",
                nm.max_iterations as f64,
                "1 to 1000 Newton iterations",
            ));
        }
        Ok(())
    }
}

/// Errors of the testbed.
#[derive(Debug, thiserror::Error)]
pub enum TestbedError {
    /// A setting, robot field or input that cannot be used.
    #[error("{field} = {value}: expected {expected}")]
    Invalid {
        field: String,
        value: String,
        expected: String,
    },
    /// A result that is not finite or out of range (see [`crate::io::check_rows`]).
    #[error("the testbed's {0}")]
    Output(crate::io::BadOutput),
    /// The truth model's integration failed.
    #[error("truth model at t = {} s: {error}", fmt_num(*t))]
    Dynamics {
        t: f64,
        error: crate::dynamics::DynamicsError,
    },
}

impl From<crate::io::BadOutput> for TestbedError {
    fn from(e: crate::io::BadOutput) -> Self {
        TestbedError::Output(e)
    }
}

/// The result of a testbed run.
#[derive(Debug, Clone)]
pub struct TestbedRun {
    /// "A", "B" or "C".
    pub strategy: &'static str,
    /// Final time of the trajectory, s.
    pub t_f: f64,
    /// The 1 kHz log over [0, t_f + settle].
    pub log: ServoLog,
    /// The truth model's energy bookkeeping at the log's instants.
    pub energy: Vec<EnergySample>,
    /// Node positions every `settings.node_log_every` periods (`nodes_<name>.csv`).
    pub nodes: NodeLog,
    /// The figures of merit.
    pub metrics: TestbedMetrics,
    /// Work done by the truth model's integrator.
    pub stats: TruthStats,
}

impl TestbedRun {
    /// The run's result object: `{"strategy", "max_tip_deviation_m", "rms_tip_deviation_m",
    /// "final_tip_error_m", "residual_vibration_m", "max_joint_error_deg": [j1, j2],
    /// "saturation_s": [j1, j2]}` (the CLI's `--json`; without "strategy", an entry of
    /// `summary.json`'s "strategies").
    pub fn metrics_json(&self) -> serde_json::Value {
        let mut v = serde_json::to_value(self.metrics).unwrap_or_default();
        if let Some(m) = v.as_object_mut() {
            m.insert("strategy".into(), self.strategy.into());
        }
        v
    }
}

fn invalid(field: &str, value: impl ToString, expected: &str) -> TestbedError {
    TestbedError::Invalid {
        field: field.into(),
        value: value.to_string(),
        expected: expected.into(),
    }
}

impl From<crate::io::OutOfRange> for TestbedError {
    fn from(e: crate::io::OutOfRange) -> Self {
        TestbedError::Invalid {
            field: e.field,
            value: e.value,
            expected: e.accepted,
        }
    }
}

/// Check that commands cover the trajectory: from at most one control period `dt` after
/// its start to at least one period before its end (they are held after their last
/// sample, the first one before their first).
fn check_coverage(c: &JointCommands, tr: &Trajectory, dt: f64) -> Result<(), TestbedError> {
    let (t0, t_f) = (tr.samples[0].t, tr.duration());
    let (Some(first), Some(last)) = (c.samples.first(), c.samples.last()) else {
        return Err(invalid(
            "commands",
            "no samples",
            "at least one command sample",
        ));
    };
    if first.t > t0 + dt * (1.0 + 1e-9) || last.t < t_f - dt * (1.0 + 1e-9) {
        return Err(invalid(
            "commands",
            format!("{}–{} s", fmt_num(first.t), fmt_num(last.t)),
            &format!(
                "commands covering the trajectory's {}–{} s (first sample at most one control \
                 period, {} s, after its start; last at most one period before its end)",
                fmt_num(t0),
                fmt_num(t_f),
                fmt_num(dt)
            ),
        ));
    }
    Ok(())
}

/// Check that a trajectory can drive the testbed.
fn check_trajectory(tr: &Trajectory) -> Result<(), TestbedError> {
    if tr.samples.len() < 2 {
        return Err(invalid(
            "trajectory",
            format!("{} samples", tr.samples.len()),
            "at least 2 samples",
        ));
    }
    for (i, s) in tr.samples.iter().enumerate() {
        let v = [s.t, s.tau1, s.tau2, s.q1, s.q2, s.q1dot, s.q2dot];
        if v.iter().any(|x| !x.is_finite()) {
            return Err(invalid(
                &format!("trajectory sample {i}"),
                "NaN or inf",
                "finite values",
            ));
        }
    }
    for (i, w) in tr.samples.windows(2).enumerate() {
        if w[1].t <= w[0].t {
            return Err(invalid(
                &format!("trajectory sample {} time", i + 1),
                fmt_num(w[1].t),
                "times increasing strictly",
            ));
        }
    }
    Ok(())
}

/// Run a trajectory on the virtual testbed with a strategy.
///
/// The truth model starts at rest, undeformed, at the trajectory's first joint angles; the
/// run covers [t_0, t_f + settle] with t_0, t_f the trajectory's first and last times.
pub fn run_testbed(
    robot: &Robot,
    trajectory: &Trajectory,
    strategy: Strategy,
    settings: &TestbedSettings,
) -> Result<TestbedRun, TestbedError> {
    check_trajectory(trajectory)?;
    robot.sensors.validate()?;
    let rate = robot.sensors.sample_rate_hz;
    settings.validate()?;
    let dt = 1.0 / robot.sensors.sample_rate_hz;
    if let Strategy::C(c) = &strategy {
        check_coverage(c, trajectory, dt)?;
    }
    let t0 = trajectory.samples[0].t;
    let t_f = trajectory.duration();
    crate::io::grid_samples(
        "control periods of the run, (t_f − t_0 + settle_time) × sensors.sample_rate_hz",
        t_f - t0 + settings.settle_time,
        rate,
    )?;
    let periods = |span: f64| (span / dt - 1e-6).ceil().max(0.0) as usize;
    let total = periods(t_f - t0) + periods(settings.settle_time);
    let first = trajectory.samples[0];
    let mut plant = TruthPlant::new(robot, [first.q1, first.q2], t0, settings.newmark)?;
    let commands;
    let drive = match &strategy {
        Strategy::A => Drive::Torque(trajectory),
        Strategy::B => {
            commands = JointCommands::from_trajectory(trajectory);
            Drive::Servo(&commands)
        }
        Strategy::C(c) => Drive::Servo(c),
    };
    let out = run_servo_loop(&mut plant, robot, drive, t0, total, settings)?;
    let rows: Vec<[f64; 15]> = out.log.rows.iter().map(ServoLogRow::values).collect();
    crate::io::check_rows("servo log", &log::COLUMNS, rows.iter().map(|r| &r[..]))?;
    let metrics = compute_metrics(
        &out.log,
        trajectory,
        &robot.maneuver,
        t_f,
        out.saturated_periods,
        out.dt,
        settings.joint_error_source,
    );
    crate::io::check_named("testbed metrics", &metrics.values())?;
    Ok(TestbedRun {
        strategy: strategy.name(),
        t_f,
        log: out.log,
        energy: out.energy,
        nodes: out.nodes,
        metrics,
        stats: plant.stats(),
    })
}
