//! The TOML robot file (to be written: parsing, validation, export of the default).

use super::*;

/// An error in a robot file.
#[derive(Debug, thiserror::Error)]
#[error("robot file: {0}")]
pub struct RobotFileError(pub String);

impl Robot {
    /// The embedded default robot: the Sandia two-link arm of DESIGN.md section 3.
    pub fn sandia() -> Robot {
        let bracket = |name: &str, mass_per_length: f64| Segment {
            kind: SegmentKind::Bracket,
            name: name.into(),
            length: 0.04,
            ei: 1.0e4,
            mass_per_length,
            elements: 1,
        };
        let link = |name: &str, length: f64, h: f64, t: f64| Segment {
            kind: SegmentKind::Link,
            name: name.into(),
            length,
            ei: 70e9 * h * t * t * t / 12.0,
            mass_per_length: 1.96,
            elements: 3,
        };
        Robot {
            name: "Sandia two-link flexible arm".into(),
            segments: vec![
                bracket("hub bracket", 5.0),
                link("link 1", 0.489, 0.0762, 0.00476),
                bracket("elbow inboard bracket", 7.5),
                bracket("elbow outboard bracket", 5.0),
                link("link 2", 0.463, 0.152, 0.00159),
            ],
            elbow: 3,
            point_masses: vec![
                PointMass {
                    at: Place::ElbowInboard,
                    mass: 1.0,
                },
                PointMass {
                    at: Place::Tip,
                    mass: 0.1,
                },
            ],
            rotary_inertias: vec![
                RotaryInertia {
                    at: Place::Hub,
                    inertia: 0.01,
                },
                RotaryInertia {
                    at: Place::ElbowInboard,
                    inertia: 0.001,
                },
                RotaryInertia {
                    at: Place::ElbowOutboard,
                    inertia: 0.0005,
                },
            ],
            damping: 0.0,
            motors: [
                Motor {
                    torque_max: 7.0,
                    rotor_inertia: 0.003,
                    friction: 0.05,
                },
                Motor {
                    torque_max: 2.25,
                    rotor_inertia: 0.0005,
                    friction: 0.02,
                },
            ],
            servos: [Servo { kp: 30.0, kd: 3.0 }, Servo { kp: 4.0, kd: 0.3 }],
            sensors: Sensors {
                sample_rate_hz: 1000.0,
                encoder_counts_per_rev: 4096,
                tach_bits: 12,
                tach_range: 10.0,
                tach_noise_std: 0.002,
                tach_filter_hz: 100.0,
            },
            truth: TruthModel {
                elements_per_link: 8,
                damping: 0.002,
                substeps: 4,
            },
            maneuver: Maneuver {
                start: [0.8, -0.5],
                end: [0.8, 0.5],
                elbow: ElbowBranch::Positive,
            },
        }
    }
}

impl Robot {
    /// Parse and validate a robot file; `origin` names the file in messages.
    pub fn from_toml_str(_text: &str, origin: &str) -> Result<Robot, RobotFileError> {
        Err(RobotFileError(format!(
            "{origin}: robot files are not implemented yet"
        )))
    }
}
