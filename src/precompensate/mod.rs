//! Precompensated joint commands (`docs/identification.md`): the inverse of Eq. (7) for the hub,
//! Eq. (9) or the windowed inverse of Eq. (7) for the elbow.
//!
//! [`precompensate`] turns a 1 kHz [`Trajectory`] (q_1, q̇_1, q̈_1, q_2, q̇_2, q̈_2, τ_2) into
//! [`JointCommands`] (θ_c, θ̇_c per joint) on the same time grid:
//! - hub, [`HubMethod::Inverse`]: θ_c = G⁻¹θ_d ([`hub::inverse`]), exact θ̇_c;
//! - elbow, in the active window found from τ_2 only ([`elbow`]): [`ElbowMethod::Versine`]
//!   (Eq. 9) or [`ElbowMethod::WindowInverse`], blended at the window edges; θ_c = θ_d
//!   elsewhere.
//!
//! After the trajectory ends (θ_d held at rest), the hub inverse's filter is still settling
//! (its error decays as e^{−n_0 t}); a tail of commands follows the end until θ_c is within
//! `tail_tolerance` of the motion of its final value θ_d,end/G(0), at most `tail_max_s`.
//! Holding the last command instead would leave the joint at G(0)·θ_c(t_f) ≠ θ_d(t_f).
//!
//! The order of the paper: precompensate the hub first, re-run the testbed, then fit the
//! elbow ([`search::search_versine`] over a closure that runs the testbed) on data in
//! which the hub commands are already precompensated.
//!
//! ```
//! use flexslew::identify::TransferFunction;
//! use flexslew::precompensate::{precompensate, ElbowMethod, HubMethod, PrecompSettings, PAPER_VERSINE};
//! use flexslew::trajectory::{Trajectory, TrajectorySample};
//! let samples = (0..=900).map(|i| {
//!     let t = i as f64 * 1e-3;
//!     let tau2 = if (0.6..0.8).contains(&t) { 1.0 } else { 0.0 };
//!     TrajectorySample { t, tau1: 0.0, tau2, q1: 0.1 * t * t, q2: 1.0, q1dot: 0.2 * t,
//!                        q2dot: 0.0, q1ddot: 0.2, q2ddot: 0.0, tip_x: 0.8, tip_y: 0.0 }
//! }).collect();
//! let hub = TransferFunction { k: 2.19, n0: 10.0, d1: 2.23, d0: 21.9 };
//! let p = precompensate(&Trajectory { samples }, &HubMethod::Inverse(hub),
//!                       &ElbowMethod::Versine(PAPER_VERSINE), &PrecompSettings::default()).unwrap();
//! assert_eq!(p.elbow_window, Some((0.6, 0.799)));
//! assert!(p.tail_s > 0.0); // the hub inverse's filter settles after the end
//! ```

pub mod elbow;
pub mod hub;
pub mod learn;
pub mod search;
pub mod servo_model;

pub use elbow::{active_window, blend, Versine, PAPER_VERSINE};
pub use learn::{learning_step, LearnSettings, Learner};
pub use search::{search_versine, SearchResult, SearchStatus, VersineSearch};
pub use servo_model::ServoModel;

use crate::commands::{CommandSample, JointCommands};
use crate::identify::{LoadOperator, TfError, TransferFunction};
use crate::io::fmt_num;
use crate::trajectory::Trajectory;

/// Accepted deviation of a trajectory time step from the first step, relative.
pub const UNIFORM_TIME_TOLERANCE: f64 = 1e-6;

/// The hub command.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum HubMethod {
    /// θ_c = q_1*, θ̇_c = q̇_1* (strategy B).
    Optimal,
    /// θ_c = G⁻¹ q_1* with the identified hub operator.
    Inverse(TransferFunction),
    /// θ_c = G⁻¹ q_1* + (g/K) τ_1*/(s + n_0): the inverse of an operator identified with
    /// the planned torque as a second input ([`crate::identify::load`]).
    InverseWithLoad(LoadOperator),
    /// The inverse of the known servo loop with the optimal torque τ_1* as its load
    /// ([`servo_model`]).
    ServoModel(ServoModel),
}

/// The elbow command.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ElbowMethod {
    /// θ_c = q_2*, θ̇_c = q̇_2* everywhere.
    Optimal,
    /// Eq. (9) inside the active window.
    Versine(Versine),
    /// The inverse of an Eq. (7) operator identified on the elbow, inside the active window.
    WindowInverse(TransferFunction),
    /// The inverse of an operator identified on the elbow with the planned torque τ_2* as
    /// a second input ([`crate::identify::load`]), inside the active window.
    WindowInverseWithLoad(LoadOperator),
    /// The inverse of the known servo loop with the optimal torque τ_2* as its load
    /// ([`servo_model`]), over the whole trajectory (no window).
    ServoModel(ServoModel),
}

/// Settings of [`precompensate`]; defaults documented per field.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PrecompSettings {
    /// Elbow active where |τ_2| ≥ `elbow_threshold` · τ_2,max. Default 0.1.
    pub elbow_threshold: f64,
    /// τ_2,max, N·m. Default `None`: the largest |τ_2| of the trajectory (pass the elbow
    /// motor's peak torque, `Robot::motors[1].torque_max`, to use the paper's Eq. 2 limit).
    pub tau2_max: Option<f64>,
    /// Width of each blending ramp outside the window edges, s. Default 0.05.
    pub blend_s: f64,
    /// The tail ends when the hub command is within this fraction of the hub's motion
    /// (peak-to-peak of q_1) of its final value. Default 1e-6.
    pub tail_tolerance: f64,
    /// Longest tail, s, from 0 to [`MAX_TAIL_S`]. Default 2.0.
    pub tail_max_s: f64,
    /// Standard deviation of a zero-phase Gaussian smoothing of the desired histories
    /// before they are inverted, s (0: none; at most [`MAX_SMOOTHING_S`]). The design model's
    /// joint histories carry the ringing of the flexible modes above the plan's rest cutoff
    /// (tens to hundreds of hertz), which a servo of a few hertz cannot follow and an inverse
    /// operator amplifies into large commands. Default 0: the exact inverse of the given
    /// histories (`flexslew run` uses the band rule, [`band_smoothing_s`] of the optimum's
    /// rest cutoff; see `pipeline`).
    pub smoothing_s: f64,
}

impl Default for PrecompSettings {
    fn default() -> Self {
        PrecompSettings {
            elbow_threshold: 0.1,
            tau2_max: None,
            blend_s: 0.05,
            tail_tolerance: 1e-6,
            tail_max_s: 2.0,
            smoothing_s: 0.0,
        }
    }
}

impl PrecompSettings {
    /// The defaults with τ_2,max the elbow motor's peak torque (the paper's Eq. 2 limit),
    /// as `flexslew run` and `flexslew precompensate` use them.
    pub fn for_robot(robot: &crate::Robot) -> Self {
        PrecompSettings {
            tau2_max: Some(robot.motors[1].torque_max),
            ..PrecompSettings::default()
        }
    }
}

/// The commands and what was decided on the way.
#[derive(Debug, Clone, PartialEq)]
pub struct Precompensated {
    pub commands: JointCommands,
    /// The elbow's active window, s (`None`: no sample above the threshold, or the elbow
    /// method is [`ElbowMethod::Optimal`] and no threshold was needed).
    pub elbow_window: Option<(f64, f64)>,
    /// The τ_2,max used for the window, N·m.
    pub tau2_max: f64,
    /// Length of the tail after the trajectory's end, s.
    pub tail_s: f64,
    /// Samples from the trajectory (the rest are the tail).
    pub trajectory_samples: usize,
}

/// What cannot be precompensated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PrecompError {
    #[error("{which} operator: {error}")]
    Tf { which: &'static str, error: TfError },
    #[error("trajectory row {row} (line {line}): time step {} s differs from the first step {} s; a uniform grid is needed", fmt_num(*dt), fmt_num(*h))]
    NonUniform {
        row: usize,
        line: usize,
        dt: f64,
        h: f64,
    },
    #[error("{which} servo model: {field} = {} is not accepted ({expected})", fmt_num(*value))]
    Servo {
        which: &'static str,
        field: &'static str,
        value: f64,
        expected: &'static str,
    },
    #[error("trajectory has {0} samples; at least 2 are needed")]
    TooShort(usize),
    /// A setting, parameter or size out of its accepted range.
    #[error("{0}")]
    Range(crate::io::OutOfRange),
    /// A command that is not finite or out of range: the stage that made it and its
    /// inputs, then the value.
    #[error("{stage}: {error}")]
    Output {
        stage: String,
        error: crate::io::BadOutput,
    },
}

impl From<crate::io::OutOfRange> for PrecompError {
    fn from(e: crate::io::OutOfRange) -> Self {
        PrecompError::Range(e)
    }
}

/// The widest Gaussian smoothing accepted, s.
pub const MAX_SMOOTHING_S: f64 = 1.0;
/// The longest tail accepted, s.
pub const MAX_TAIL_S: f64 = 60.0;

/// Precompensated commands for `tr` (see the module doc).
pub fn precompensate(
    tr: &Trajectory,
    hub: &HubMethod,
    elbow_method: &ElbowMethod,
    s: &PrecompSettings,
) -> Result<Precompensated, PrecompError> {
    s.validate()?;
    let n = tr.samples.len();
    if n < 2 {
        return Err(PrecompError::TooShort(n));
    }
    let h = tr.samples[1].t - tr.samples[0].t;
    for (i, w) in tr.samples.windows(2).enumerate() {
        let dt = w[1].t - w[0].t;
        if (dt - h).abs() > UNIFORM_TIME_TOLERANCE * h {
            return Err(PrecompError::NonUniform {
                row: i + 1,
                line: i + 3,
                dt,
                h,
            });
        }
    }
    let col = |f: fn(&crate::trajectory::TrajectorySample) -> f64| -> Vec<f64> {
        tr.samples.iter().map(f).collect()
    };
    let (mut t, mut q1, mut q1d, mut q1dd, mut tau1) = (
        col(|s| s.t),
        col(|s| s.q1),
        col(|s| s.q1dot),
        col(|s| s.q1ddot),
        col(|s| s.tau1),
    );
    let (mut q2, mut q2d, mut q2dd, mut tau2) = (
        col(|s| s.q2),
        col(|s| s.q2dot),
        col(|s| s.q2ddot),
        col(|s| s.tau2),
    );
    let tau2_max = s
        .tau2_max
        .unwrap_or_else(|| tau2.iter().fold(0.0, |m: f64, v| m.max(v.abs())));
    let hub_err = |error| PrecompError::Tf {
        which: "hub",
        error,
    };
    if let ElbowMethod::Versine(v) = elbow_method {
        v.validate()?;
    }
    // Every size before anything is allocated: the tail and the smoothing kernel.
    crate::io::grid_samples(
        "precompensation tail, tail_max_s / time step",
        s.tail_max_s,
        1.0 / h,
    )?;
    crate::io::grid_samples(
        "smoothing kernel, 6 smoothing_s / time step",
        6.0 * s.smoothing_s,
        1.0 / h,
    )?;
    for (which, m) in [
        ("hub", hub_servo_model(hub)),
        ("elbow", elbow_servo_model(elbow_method)),
    ] {
        if let Some(Err((field, value, expected))) = m.map(|m| m.validate()) {
            return Err(PrecompError::Servo {
                which,
                field,
                value,
                expected,
            });
        }
    }
    // The tail: θ_d held at its final value, at rest, until every filter has settled.
    let tol = |q: &[f64]| {
        let (mn, mx) = q
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                (a.min(v), b.max(v))
            });
        s.tail_tolerance * (mx - mn).max(f64::MIN_POSITIVE)
    };
    let mut needed: f64 = 0.0;
    if let Some((tf, load)) = hub_operator(hub) {
        let (qc, _) = hub::inverse(&tf, h, &q1, &q1d, &q1dd).map_err(hub_err)?;
        let extra = match load {
            Some(op) => hub::load_term(&op, h, &tau1).map_err(hub_err)?.0[n - 1],
            None => 0.0,
        };
        let end = q1[n - 1] / tf.dc_gain();
        needed = needed.max(hub::settling_time(&tf, qc[n - 1] + extra - end, tol(&q1)));
    }
    if let Some(m) = hub_servo_model(hub) {
        let (e, _) = m.command_offset(h, &hub_motor_torque(&m, &tau1, &q1d, &q1dd));
        needed = needed.max(m.settling_time(e[n - 1], tol(&q1)));
    }
    if let Some(m) = elbow_servo_model(elbow_method) {
        let u = elbow_motor_torque(&m, &tau2, &q2d, &q1dd, &q2dd);
        let (e, _) = m.command_offset(h, &u);
        needed = needed.max(m.settling_time(e[n - 1], tol(&q2)));
    }
    let extra = (needed.min(s.tail_max_s) / h).ceil() as usize;
    let tail_s = extra as f64 * h;
    let t_end = t[n - 1];
    for j in 1..=extra {
        t.push(t_end + j as f64 * h);
        q1.push(q1[n - 1]);
        q2.push(q2[n - 1]);
        for v in [
            &mut q1d, &mut q1dd, &mut q2d, &mut q2dd, &mut tau1, &mut tau2,
        ] {
            v.push(0.0);
        }
    }
    if s.smoothing_s > 0.0 {
        // Before the first sample the arm is at rest: q held, rates and accelerations zero
        // (a trajectory's first q̈ sample is a one-sided difference of the rising rates,
        // and holding it would be an acceleration the arm never had).
        for v in [&mut q1, &mut q2] {
            smooth(v, h, s.smoothing_s);
        }
        for v in [&mut q1d, &mut q1dd, &mut q2d, &mut q2dd] {
            smooth_from(v, h, s.smoothing_s, 0.0);
        }
    }
    let with_offset = |q: &[f64], qd: &[f64], (e, ed): (Vec<f64>, Vec<f64>)| {
        (
            q.iter().zip(&e).map(|(a, b)| a + b).collect::<Vec<_>>(),
            qd.iter().zip(&ed).map(|(a, b)| a + b).collect::<Vec<_>>(),
        )
    };
    let (q1c, q1cd) = match hub {
        HubMethod::Optimal => (q1.clone(), q1d.clone()),
        HubMethod::Inverse(tf) => hub::inverse(tf, h, &q1, &q1d, &q1dd).map_err(hub_err)?,
        HubMethod::InverseWithLoad(op) => {
            let (c, cd) = hub::inverse(&op.tf, h, &q1, &q1d, &q1dd).map_err(hub_err)?;
            with_offset(&c, &cd, hub::load_term(op, h, &tau1).map_err(hub_err)?)
        }
        HubMethod::ServoModel(m) => with_offset(
            &q1,
            &q1d,
            m.command_offset(h, &hub_motor_torque(m, &tau1, &q1d, &q1dd)),
        ),
    };
    let window = match elbow_method {
        ElbowMethod::Optimal | ElbowMethod::ServoModel(_) => None,
        _ => active_window(&t[..n], &tau2[..n], s.elbow_threshold, tau2_max),
    };
    let (mut q2c, mut q2cd) = match elbow_method {
        ElbowMethod::ServoModel(m) => with_offset(
            &q2,
            &q2d,
            m.command_offset(h, &elbow_motor_torque(m, &tau2, &q2d, &q1dd, &q2dd)),
        ),
        _ => (q2.clone(), q2d.clone()),
    };
    if let Some(win) = window {
        let elbow_err = |error| PrecompError::Tf {
            which: "elbow",
            error,
        };
        let inverse = match elbow_method {
            ElbowMethod::WindowInverse(tf) => {
                Some(hub::inverse(tf, h, &q2, &q2d, &q2dd).map_err(elbow_err)?)
            }
            ElbowMethod::WindowInverseWithLoad(op) => {
                let (c, cd) = hub::inverse(&op.tf, h, &q2, &q2d, &q2dd).map_err(elbow_err)?;
                Some(with_offset(
                    &c,
                    &cd,
                    hub::load_term(op, h, &tau2).map_err(elbow_err)?,
                ))
            }
            _ => None,
        };
        for i in 0..t.len() {
            let (b, bd) = blend(t[i], win, s.blend_s);
            if b == 0.0 && bd == 0.0 {
                continue;
            }
            match (elbow_method, &inverse) {
                (ElbowMethod::Versine(v), _) => {
                    let (g, gd) = v.gain(t[i]);
                    q2c[i] = q2[i] * (1.0 + b * g);
                    q2cd[i] = q2d[i] * (1.0 + b * g) + q2[i] * (bd * g + b * gd);
                }
                (_, Some((c, cd))) => {
                    q2c[i] = q2[i] + b * (c[i] - q2[i]);
                    q2cd[i] = q2d[i] + bd * (c[i] - q2[i]) + b * (cd[i] - q2d[i]);
                }
                _ => {}
            }
        }
    }
    let samples: Vec<CommandSample> = (0..t.len())
        .map(|i| CommandSample {
            t: t[i],
            q1c: q1c[i],
            q1cdot: q1cd[i],
            q2c: q2c[i],
            q2cdot: q2cd[i],
        })
        .collect();
    let rows: Vec<[f64; 5]> = samples.iter().map(CommandSample::values).collect();
    let columns = &crate::commands::COLUMNS;
    for (stage, cols) in [
        (describe_hub(hub), [1, 2]),
        (describe_elbow(elbow_method), [3, 4]),
    ] {
        for c in cols {
            crate::io::check_rows("commands", &columns[c..=c], rows.iter().map(|r| &r[c..=c]))
                .map_err(|error| PrecompError::Output {
                    stage: format!("{stage} on this trajectory"),
                    error,
                })?;
        }
    }
    Ok(Precompensated {
        commands: JointCommands { samples },
        elbow_window: window,
        tau2_max,
        tail_s,
        trajectory_samples: n,
    })
}

/// The hub stage and its parameters, for messages.
fn describe_hub(hub: &HubMethod) -> String {
    match hub {
        HubMethod::Optimal => "hub command q1* (no precompensation)".into(),
        HubMethod::Inverse(tf) => format!("hub inverse of Eq. (7) with {}", describe_tf(tf)),
        HubMethod::InverseWithLoad(op) => format!(
            "hub inverse of Eq. (7) with the planned torque as a load, {}, g = {}",
            describe_tf(&op.tf),
            fmt_num(op.g)
        ),
        HubMethod::ServoModel(m) => format!("hub servo-model inverse with {}", describe_servo(m)),
    }
}

/// The elbow stage and its parameters, for messages.
fn describe_elbow(elbow: &ElbowMethod) -> String {
    use crate::io::fmt_num as f;
    match elbow {
        ElbowMethod::Optimal => "elbow command q2* (no precompensation)".into(),
        ElbowMethod::Versine(v) => format!(
            "elbow versine of Eq. (9) with K2 = {}, Omega = {} rad/s, t0 = {} s",
            f(v.k2),
            f(v.omega),
            f(v.t0)
        ),
        ElbowMethod::WindowInverse(tf) => {
            format!("elbow windowed inverse of Eq. (7) with {}", describe_tf(tf))
        }
        ElbowMethod::WindowInverseWithLoad(op) => format!(
            "elbow windowed inverse of Eq. (7) with the planned torque as a load, {}, g = {}",
            describe_tf(&op.tf),
            f(op.g)
        ),
        ElbowMethod::ServoModel(m) => {
            format!("elbow servo-model inverse with {}", describe_servo(m))
        }
    }
}

fn describe_tf(tf: &TransferFunction) -> String {
    use crate::io::fmt_num as f;
    format!(
        "K = {}, n0 = {}, d1 = {}, d0 = {}",
        f(tf.k),
        f(tf.n0),
        f(tf.d1),
        f(tf.d0)
    )
}

fn describe_servo(m: &ServoModel) -> String {
    use crate::io::fmt_num as f;
    format!(
        "K_p = {} N·m/rad, K_D = {} N·m·s/rad, J_m = {} kg·m², B_m = {} N·m·s/rad",
        f(m.kp),
        f(m.kd),
        f(m.rotor_inertia),
        f(m.friction)
    )
}

/// The hub's identified operator and its load part, if the hub is inverted.
fn hub_operator(hub: &HubMethod) -> Option<(TransferFunction, Option<LoadOperator>)> {
    match hub {
        HubMethod::Inverse(tf) => Some((*tf, None)),
        HubMethod::InverseWithLoad(op) => Some((op.tf, Some(*op))),
        _ => None,
    }
}

fn hub_servo_model(hub: &HubMethod) -> Option<ServoModel> {
    match hub {
        HubMethod::ServoModel(m) => Some(*m),
        _ => None,
    }
}

fn elbow_servo_model(elbow: &ElbowMethod) -> Option<ServoModel> {
    match elbow {
        ElbowMethod::ServoModel(m) => Some(*m),
        _ => None,
    }
}

/// The hub motor's torque: the rotor turns with q_1.
fn hub_motor_torque(m: &ServoModel, tau: &[f64], qd: &[f64], qdd: &[f64]) -> Vec<f64> {
    (0..tau.len())
        .map(|i| m.motor_torque(tau[i], qdd[i], qd[i]))
        .collect()
}

/// The elbow motor's torque: its rotor turns with the outboard link, q̈_1 + q̈_2.
fn elbow_motor_torque(
    m: &ServoModel,
    tau: &[f64],
    q2d: &[f64],
    q1dd: &[f64],
    q2dd: &[f64],
) -> Vec<f64> {
    (0..tau.len())
        .map(|i| m.motor_torque(tau[i], q1dd[i] + q2dd[i], q2d[i]))
        .collect()
}

/// Gain of the band rule's low-pass at the band edge: content above the edge is handed on
/// at most 1 % of its amplitude (−40 dB).
pub const BAND_EDGE_GAIN: f64 = 0.01;

/// The standard deviation of the zero-phase Gaussian low-pass whose gain at `cutoff_hz` is
/// [`BAND_EDGE_GAIN`]: the kernel e^(−t²/2σ²) has the gain G(f) = e^(−2π²σ²f²), so
/// σ = √(ln(1/ε) / 2) / (π f_c) = 1.517 / (π f_c) for ε = 0.01. Above f_c the gain falls
/// further (G(k f_c) = ε^(k²)); its −3 dB point is at √(ln 2 / (2 ln(1/ε))) f_c = 0.274 f_c.
///
/// ```
/// use flexslew::precompensate::{band_smoothing_s, gaussian_gain, BAND_EDGE_GAIN};
/// let s = band_smoothing_s(50.0).unwrap();
/// assert!((s - 9.660e-3).abs() < 1e-6);
/// assert!((gaussian_gain(s, 50.0) - BAND_EDGE_GAIN).abs() < 1e-12);
/// assert!(band_smoothing_s(0.0).is_err());
/// ```
pub fn band_smoothing_s(cutoff_hz: f64) -> Result<f64, crate::io::OutOfRange> {
    let k = (0.5 * (1.0 / BAND_EDGE_GAIN).ln()).sqrt() / std::f64::consts::PI;
    if !(cutoff_hz.is_finite() && cutoff_hz >= k / MAX_SMOOTHING_S) {
        return Err(crate::io::OutOfRange::new(
            "cutoff_hz",
            cutoff_hz,
            "a finite rest cutoff of at least 0.483 Hz (a low-pass of at most 1 s)",
        ));
    }
    Ok(k / cutoff_hz)
}

/// The operator rule's bound on the identified inverse after its low-pass: no frequency is
/// amplified more than twice the inverse's static gain (measured on five maneuvers against
/// 1, 1.5 and 3: `docs/identification.md`, "The band of the desired histories").
pub const OPERATOR_GAIN_LIMIT: f64 = 2.0;

/// The standard deviation of the narrowest zero-phase Gaussian low-pass after which the
/// inverse of `tf` amplifies no frequency more than `gain_limit` (κ) times its static
/// gain: the smallest σ with |G⁻¹(jω)| e^(−σ²ω²/2) ≤ κ |G⁻¹(0)| for every ω, that is
/// σ = max over ω of √(2 ln(|G⁻¹(jω)| / (κ |G⁻¹(0)|))) / ω where the ratio exceeds 1
/// (0 where it never does; ω on a grid of 400 points per decade from 0.01 to 10⁵ rad/s), at
/// most [`MAX_SMOOTHING_S`]. Above the servo band G⁻¹ grows as ω/K, so for a second-order
/// operator σ ≈ n_0 / (κ √e d_0): 27.1 ms for the hub operator identified on the default
/// line (n_0 = 5.82 rad/s, d_0 = 63.4 rad²/s²; the approximation gives 27.8 ms).
///
/// ```
/// use flexslew::identify::TransferFunction;
/// use flexslew::precompensate::operator_smoothing_s;
/// // |G⁻¹(jω)| = √(1 + ω²)/100: the bound holds where −ln σ − (1 − σ²)/2 = ln κ.
/// let tf = TransferFunction { k: 100.0, n0: 1.0, d1: 2.0, d0: 1.0 };
/// let s = operator_smoothing_s(&tf, 2.0);
/// assert!((-s.ln() - 0.5 * (1.0 - s * s) - 2f64.ln()).abs() < 1e-5);
/// ```
pub fn operator_smoothing_s(tf: &TransferFunction, gain_limit: f64) -> f64 {
    let inverse_gain = |w: f64| (tf.d0 - w * w).hypot(tf.d1 * w) / (tf.k.abs() * tf.n0.hypot(w));
    let limit = gain_limit * inverse_gain(0.0);
    let mut sigma = 0.0f64;
    for i in 0..=2800 {
        let w = 10f64.powf(-2.0 + i as f64 / 400.0);
        let ratio = inverse_gain(w) / limit;
        if ratio > 1.0 {
            sigma = sigma.max((2.0 * ratio.ln()).sqrt() / w);
        }
    }
    sigma.min(MAX_SMOOTHING_S)
}

/// Gain at `f` Hz of the zero-phase Gaussian smoothing of standard deviation `sigma` s
/// (that of [`PrecompSettings::smoothing_s`], on a grid fine against σ): e^(−2π²σ²f²).
pub fn gaussian_gain(sigma: f64, f: f64) -> f64 {
    (-2.0 * (std::f64::consts::PI * sigma * f).powi(2)).exp()
}

/// Zero-phase Gaussian smoothing of a history sampled every `h` (standard deviation `sigma`,
/// s), the first and last values held beyond the ends. The same kernel applied to q, q̇, q̈
/// keeps them each other's derivatives (away from the ends, where the arm is at rest; for
/// the rates [`precompensate`] uses zero before the start).
pub(crate) fn smooth(v: &mut [f64], h: f64, sigma: f64) {
    let first = v.first().copied().unwrap_or(0.0);
    smooth_from(v, h, sigma, first);
}

/// [`smooth`] with `before` the value beyond the first sample (the last value is held
/// beyond the last).
fn smooth_from(v: &mut [f64], h: f64, sigma: f64, before: f64) {
    let half = (3.0 * sigma / h).ceil() as isize;
    let w: Vec<f64> = (-half..=half)
        .map(|k| (-0.5 * (k as f64 * h / sigma).powi(2)).exp())
        .collect();
    let total: f64 = w.iter().sum();
    let src = v.to_vec();
    let n = src.len() as isize;
    for (i, out) in v.iter_mut().enumerate() {
        let mut acc = 0.0;
        for (j, wk) in w.iter().enumerate() {
            let k = i as isize + j as isize - half;
            acc += wk
                * if k < 0 {
                    before
                } else {
                    src[k.min(n - 1) as usize]
                };
        }
        *out = acc / total;
    }
}

impl PrecompSettings {
    /// Check every field before any work (called by [`precompensate`]); the error names the
    /// field, its value and the accepted range.
    pub fn validate(&self) -> Result<(), crate::io::OutOfRange> {
        use crate::io::{check_range, OutOfRange};
        if !(self.elbow_threshold > 0.0 && self.elbow_threshold <= 1.0) {
            return Err(OutOfRange::new(
                "elbow_threshold",
                self.elbow_threshold,
                "0 < threshold ≤ 1, a fraction of τ2,max",
            ));
        }
        if let Some(m) = self.tau2_max {
            if !(m.is_finite() && m > 0.0) {
                return Err(OutOfRange::new("tau2_max", m, "a finite torque > 0 N·m"));
            }
        }
        if !(self.blend_s.is_finite() && self.blend_s > 0.0) {
            return Err(OutOfRange::new(
                "blend_s",
                self.blend_s,
                "a finite ramp width > 0 s",
            ));
        }
        if !(self.tail_tolerance.is_finite() && self.tail_tolerance > 0.0) {
            return Err(OutOfRange::new(
                "tail_tolerance",
                self.tail_tolerance,
                "a finite fraction > 0",
            ));
        }
        check_range("smoothing_s", self.smoothing_s, 0.0, MAX_SMOOTHING_S, "s")?;
        check_range("tail_max_s", self.tail_max_s, 0.0, MAX_TAIL_S, "s")?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::trajectory::TrajectorySample;

    fn still(n: usize) -> Trajectory {
        let samples = (0..n)
            .map(|i| TrajectorySample {
                t: i as f64 * 1e-3,
                tau1: 0.0,
                tau2: 0.0,
                q1: 0.1,
                q2: 1.0,
                q1dot: 0.0,
                q2dot: 0.0,
                q1ddot: 0.0,
                q2ddot: 0.0,
                tip_x: 0.8,
                tip_y: 0.0,
            })
            .collect();
        Trajectory { samples }
    }

    #[test]
    fn absurd_commands_are_an_error_naming_the_stage() {
        let mut tr = still(200);
        tr.samples[100].tau1 = 1e6;
        let m = ServoModel {
            kp: 30.0,
            kd: 3.0,
            rotor_inertia: 0.003,
            friction: 0.05,
        };
        let e = precompensate(
            &tr,
            &HubMethod::ServoModel(m),
            &ElbowMethod::Optimal,
            &PrecompSettings::default(),
        )
        .unwrap_err();
        let s = e.to_string();
        assert!(matches!(e, PrecompError::Output { .. }), "{s}");
        // 1e6 N·m over a period: e jumps by about 1e6 · 1 ms / K_D = 333 rad within a
        // period, a rate beyond the accepted 1e5 rad/s.
        assert!(
            s.contains("hub servo-model inverse with K_p = 30") && s.contains("`q1cdot`"),
            "{s}"
        );
        assert!(s.contains("beyond the accepted ±100000 rad/s"), "{s}");
    }

    #[test]
    fn sizes_are_bounded_before_allocation() {
        let tr = still(3);
        let tf = TransferFunction {
            k: 1.0,
            n0: 10.0,
            d1: 2.0,
            d0: 10.0,
        };
        let s = PrecompSettings {
            smoothing_s: 1e6,
            ..Default::default()
        };
        let e = precompensate(&tr, &HubMethod::Inverse(tf), &ElbowMethod::Optimal, &s);
        assert!(e.unwrap_err().to_string().contains("smoothing_s = 1e6"));
        // A 1 ns grid: the 2 s tail would be 2e9 samples.
        let mut fine = still(3);
        for (i, x) in fine.samples.iter_mut().enumerate() {
            x.t = i as f64 * 1e-9;
        }
        let e = precompensate(
            &fine,
            &HubMethod::Inverse(tf),
            &ElbowMethod::Optimal,
            &PrecompSettings::default(),
        )
        .unwrap_err();
        assert!(e.to_string().contains("at most 1000000 samples"), "{e}");
    }

    /// Amplitude of `smooth` applied to a unit sine of `f` Hz sampled at 1 kHz, measured in
    /// the middle of a 2 s record (away from the held ends).
    fn smoothed_amplitude(f: f64, sigma: f64) -> f64 {
        let h = 1e-3;
        let mut v: Vec<f64> = (0..2000)
            .map(|i| (2.0 * std::f64::consts::PI * f * i as f64 * h).sin())
            .collect();
        smooth(&mut v, h, sigma);
        v[700..1300].iter().fold(0.0, |m: f64, x| m.max(x.abs()))
    }

    #[test]
    fn the_band_rule_passes_one_percent_at_the_cutoff() {
        // The closed form e^(−2π²σ²f²) against the kernel as sampled: at the cutoff the
        // rule's gain is ε = 1 % to within the kernel's truncation at ±3σ and the sampling
        // (a 1 ms grid against σ = 9.66 ms); below the band the motion passes.
        for fc in [25.0, 50.0, 126.9] {
            let s = band_smoothing_s(fc).unwrap();
            assert!((gaussian_gain(s, fc) - BAND_EDGE_GAIN).abs() < 1e-12);
            let g = smoothed_amplitude(fc, s);
            assert!((g - BAND_EDGE_GAIN).abs() < 2e-3, "fc {fc}: gain {g}");
            // Above the cutoff less still: ε^(k²) at k f_c (k = 1.21: the first mode above a
            // 50 Hz cutoff, 60.5 Hz, at 1.2e-3), within the truncation's 2e-3.
            let up = smoothed_amplitude(1.21 * fc, s);
            assert!(
                up < BAND_EDGE_GAIN.powf(1.21 * 1.21) + 2e-3,
                "fc {fc}: {up}"
            );
            // A component at f_c / 10 keeps e^(−ln(1/ε)/100) = 95.5 % of its amplitude.
            let low = smoothed_amplitude(0.1 * fc, s);
            let expected = gaussian_gain(s, 0.1 * fc);
            assert!((expected - 0.955).abs() < 1e-3, "{expected}");
            assert!(
                (low - expected).abs() < 2e-3,
                "fc {fc}: {low} vs {expected}"
            );
        }
        for bad in [0.0, -1.0, 0.4, f64::NAN, f64::INFINITY] {
            let e = band_smoothing_s(bad).unwrap_err().to_string();
            assert!(e.contains("cutoff_hz"), "{e}");
        }
    }

    #[test]
    fn the_rates_are_at_rest_before_the_start() {
        // q̇ = a t from rest at t = 0 (q̈ = a from the first sample on): with zero before
        // the start the low-passed q̈ is the derivative of the low-passed q̇ (the kernel
        // commutes with d/dt) to within the sampling (the step of q̈ lies somewhere in the
        // first period: up to a h / (σ √(2π)) = 0.04 a here); holding the first q̈ before
        // the start instead adds about a/2 at t = 0.
        let (h, a, sigma) = (1e-3, 40.0, 0.01);
        let mut qd: Vec<f64> = (0..200).map(|i| a * i as f64 * h).collect();
        smooth_from(&mut qd, h, sigma, 0.0);
        let mismatch = |qdd: &[f64]| {
            (1..60)
                .map(|i| (qdd[i] - (qd[i + 1] - qd[i - 1]) / (2.0 * h)).abs())
                .fold(0.0, f64::max)
        };
        let mut rest = vec![a; 200];
        smooth_from(&mut rest, h, sigma, 0.0);
        let mut held = vec![a; 200];
        smooth(&mut held, h, sigma);
        assert!(mismatch(&rest) < 0.05 * a, "{}", mismatch(&rest));
        assert!(mismatch(&held) > 0.3 * a, "{}", mismatch(&held));
    }

    #[test]
    fn versines_need_a_frequency() {
        let tr = still(10);
        for v in [
            Versine {
                k2: 0.006,
                omega: 0.0,
                t0: 0.25,
            },
            Versine {
                k2: -1.0,
                omega: -1.0,
                t0: -1.0,
            },
        ] {
            let e = precompensate(
                &tr,
                &HubMethod::Optimal,
                &ElbowMethod::Versine(v),
                &PrecompSettings::default(),
            )
            .unwrap_err();
            assert!(matches!(e, PrecompError::Range(_)), "{e}");
        }
    }
}
