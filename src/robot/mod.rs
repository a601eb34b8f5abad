//! The robot description: an ordered chain of segments from hub to tip, the elbow joint,
//! point masses and rotary inertias, motors, servos, sensors and the maneuver.
//!
//! All values are SI (metres, kilograms, seconds, radians, newton-metres). These are the
//! validated in-memory types; the TOML file format lives in [`mod@file`], and the embedded
//! default (the Sandia arm: the paper's Table 1 plus assumptions) in [`Robot::sandia`].

pub mod defaults;
mod export;
pub mod file;
mod raw;
pub mod sanity;
pub mod summary;
pub mod validate;

pub use file::RobotFileError;

/// What a segment is made of: a flexible link or a stiff mounting bracket.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SegmentKind {
    /// A flexible link; re-meshed finer in the testbed's truth model.
    Link,
    /// A stiff bracket (motor mount); kept at its element count in every model.
    Bracket,
}

/// One straight piece of the arm between the hub, the elbow and the tip.
#[derive(Debug, Clone, PartialEq)]
pub struct Segment {
    pub kind: SegmentKind,
    /// Human-readable name (used in messages).
    pub name: String,
    /// Length, m.
    pub length: f64,
    /// Bending stiffness EI, N·m².
    pub ei: f64,
    /// Mass per unit length ρA, kg/m.
    pub mass_per_length: f64,
    /// Number of beam elements.
    pub elements: usize,
}

/// A place on the arm where a point mass or a rotary inertia sits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Place {
    /// Node 0, at s = 0.
    Hub,
    /// The inboard elbow node j (turns with the inboard link).
    ElbowInboard,
    /// The outboard elbow node j+1 (turns with the outboard link).
    ElbowOutboard,
    /// The last node, at the tip.
    Tip,
    /// An arc length s from the hub, m. A rotary inertia here is lumped on the nearest node.
    ArcLength(f64),
}

/// A point mass, kg.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointMass {
    pub at: Place,
    pub mass: f64,
}

/// A rigid body turning with the arm's tangent at a node, kg·m².
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RotaryInertia {
    pub at: Place,
    pub inertia: f64,
}

/// A joint motor (Eq. 4): torque limit, rotor inertia J_m and viscous friction B_m.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Motor {
    /// Peak torque τ_max, N·m.
    pub torque_max: f64,
    /// Rotor inertia J_m, kg·m² (truth model only).
    pub rotor_inertia: f64,
    /// Viscous friction B_m, N·m·s/rad (truth model only).
    pub friction: f64,
    /// The share of τ_max the optimizer plans with, in (0, 1] (Eq. 2 with
    /// |τ_i| ≤ fraction × τ_max): the rest is the servos' headroom. The testbed's amplifiers
    /// saturate at the full τ_max.
    pub planning_fraction: f64,
}

impl Motor {
    /// The torque limit the optimizer plans with, τ_max × `planning_fraction`, N·m.
    pub fn planning_torque(&self) -> f64 {
        self.torque_max * self.planning_fraction
    }
}

/// PD servo gains of one joint (Eq. 5).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Servo {
    /// K_p, N·m/rad.
    pub kp: f64,
    /// K_D, N·m·s/rad.
    pub kd: f64,
}

/// The joint sensors and the control computer (encoders, tachometer A/D and low-pass).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sensors {
    /// Servo and logging rate, Hz (paper: 1000).
    pub sample_rate_hz: f64,
    /// Encoder counts per revolution (paper: 12-bit, 4096).
    pub encoder_counts_per_rev: u32,
    /// Tachometer A/D resolution, bits (paper: 12).
    pub tach_bits: u32,
    /// Tachometer A/D full range ±, rad/s.
    pub tach_range: f64,
    /// Standard deviation of the tachometer's Gaussian noise, rad/s (0 turns it off).
    pub tach_noise_std: f64,
    /// Corner of the tachometer's Euler low-pass, Hz (paper: 100).
    pub tach_filter_hz: f64,
}

impl Sensors {
    /// The rules every stage relies on (the robot file's reader applies them, the testbed
    /// checks them again for a `Sensors` built in code): 0 < `sample_rate_hz` ≤
    /// [`validate::MAX_SAMPLE_RATE_HZ`], 0 < `tach_filter_hz` < `sample_rate_hz`/π (the
    /// Euler low-pass is unstable above it), at least 2 encoder counts, `tach_bits` in
    /// [`validate::TACH_BITS`], 0 < `tach_range` ≤ 1e5 rad/s, 0 ≤ `tach_noise_std` ≤
    /// `tach_range`.
    pub fn validate(&self) -> Result<(), crate::io::OutOfRange> {
        use crate::io::{check_range, OutOfRange};
        let rate = check_range(
            "sensors.sample_rate_hz",
            self.sample_rate_hz,
            f64::MIN_POSITIVE,
            validate::MAX_SAMPLE_RATE_HZ,
            "Hz",
        )?;
        let corner = rate / std::f64::consts::PI;
        if !(self.tach_filter_hz > 0.0 && self.tach_filter_hz < corner) {
            return Err(OutOfRange::new(
                "sensors.tach_filter_hz",
                self.tach_filter_hz,
                format!(
                    "0 < corner < sample_rate_hz/π = {} Hz (the Euler low-pass is unstable \
                     above it)",
                    crate::io::fmt_num(corner)
                ),
            ));
        }
        if self.encoder_counts_per_rev < 2 {
            return Err(OutOfRange::new(
                "sensors.encoder_counts_per_rev",
                self.encoder_counts_per_rev as f64,
                "at least 2 counts",
            ));
        }
        if !validate::TACH_BITS.contains(&self.tach_bits) {
            return Err(OutOfRange::new(
                "sensors.tach_bits",
                self.tach_bits as f64,
                format!(
                    "{} to {} bits",
                    validate::TACH_BITS.start(),
                    validate::TACH_BITS.end()
                ),
            ));
        }
        let range = check_range(
            "sensors.tach_range",
            self.tach_range,
            f64::MIN_POSITIVE,
            validate::plausible_max("rad/s"),
            "rad/s",
        )?;
        check_range(
            "sensors.tach_noise_std",
            self.tach_noise_std,
            0.0,
            range,
            "rad/s (at most tach_range)",
        )?;
        Ok(())
    }
}

/// The testbed's "hardware": a finer, damped model of the same arm, with the imperfections
/// of a real one (joint friction, amplifier saturation, parameter error against the design
/// model). Each imperfection has a neutral value that switches it off.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TruthModel {
    /// Elements per flexible link in the truth model (brackets keep theirs).
    pub elements_per_link: usize,
    /// Bending damping η of the truth model, s.
    pub damping: f64,
    /// Newmark sub-steps per control period.
    pub substeps: usize,
    /// Coulomb (sliding) friction of the hub and elbow joints, N·m (0: none).
    pub coulomb_friction: [f64; 2],
    /// Static (breakaway) friction of the hub and elbow joints, N·m, at least the Coulomb
    /// level: a joint at rest stays at rest while the torque needed to hold it is at most
    /// this.
    pub static_friction: [f64; 2],
    /// The amplifiers saturate at ±τ_max (false: an amplifier without a limit, a diagnostic
    /// to measure what saturation costs; the saturation time is still counted).
    pub amplifier_saturation: bool,
    /// Bending stiffness EI of the truth model's flexible links over the design model's:
    /// [links inboard of the elbow, links outboard] (1: no error).
    pub link_ei_factor: [f64; 2],
    /// Point masses at the tip in the truth model over the design model's (1: no error).
    pub tip_mass_factor: f64,
}

impl TruthModel {
    /// Whether any joint has Coulomb or static friction.
    pub fn has_joint_friction(&self) -> bool {
        self.coulomb_friction
            .iter()
            .chain(&self.static_friction)
            .any(|&f| f > 0.0)
    }
}

/// Which inverse-kinematics branch the elbow takes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ElbowBranch {
    /// q2 > 0 (elbow bent counter-clockwise).
    Positive,
    /// q2 < 0.
    Negative,
}

/// The rest-to-rest straight-line maneuver, tip from `start` to `end`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Maneuver {
    /// Tip start point A, m.
    pub start: [f64; 2],
    /// Tip end point B, m.
    pub end: [f64; 2],
    pub elbow: ElbowBranch,
}

/// A validated robot: everything flexslew needs to know about an arm.
#[derive(Debug, Clone, PartialEq)]
pub struct Robot {
    pub name: String,
    /// Segments from hub to tip.
    pub segments: Vec<Segment>,
    /// The elbow joint sits between `segments[elbow - 1]` and `segments[elbow]`
    /// (0 < elbow < segments.len()).
    pub elbow: usize,
    pub point_masses: Vec<PointMass>,
    pub rotary_inertias: Vec<RotaryInertia>,
    /// Bending damping η of the design model, s (0: undamped, as in the paper).
    pub damping: f64,
    /// Hub (joint 1) and elbow (joint 2) motors.
    pub motors: [Motor; 2],
    /// Hub and elbow PD servos.
    pub servos: [Servo; 2],
    pub sensors: Sensors,
    pub truth: TruthModel,
    pub maneuver: Maneuver,
}

impl Robot {
    /// Total arm length, m.
    pub fn length(&self) -> f64 {
        self.segments.iter().map(|s| s.length).sum()
    }

    /// Length from hub to elbow, m.
    pub fn inboard_length(&self) -> f64 {
        self.segments[..self.elbow].iter().map(|s| s.length).sum()
    }

    /// Length from elbow to tip, m.
    pub fn outboard_length(&self) -> f64 {
        self.segments[self.elbow..].iter().map(|s| s.length).sum()
    }

    /// The same robot with every flexible link cut into `elements_per_link` elements
    /// (the testbed's truth model mesh); brackets keep their element counts.
    pub fn remeshed(&self, elements_per_link: usize) -> Robot {
        let mut r = self.clone();
        for s in &mut r.segments {
            if s.kind == SegmentKind::Link {
                s.elements = elements_per_link;
            }
        }
        r
    }
}
