//! The robot file as written: every value with its place in the text (`toml::Spanned`),
//! every field optional, so that [`super::validate`] can name what is missing or wrong
//! and on which line. Unknown fields are refused here.

use serde::de::{self, Deserializer, Visitor};
use serde::Deserialize;
use toml::Spanned;

pub type S<T> = Option<Spanned<T>>;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawRobot {
    pub name: S<String>,
    pub design_damping: S<f64>,
    pub chain: S<Vec<Spanned<RawEntry>>>,
    pub point_mass: S<Vec<Spanned<RawPointMass>>>,
    pub rotary_inertia: S<Vec<Spanned<RawRotaryInertia>>>,
    pub motor: S<RawJoints<RawMotor>>,
    pub servo: S<RawJoints<RawServo>>,
    pub sensors: S<RawSensors>,
    pub truth: S<RawTruth>,
    pub maneuver: S<RawManeuver>,
}

/// One entry of `[[chain]]`: a segment or the elbow joint.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawEntry {
    pub kind: S<String>,
    pub name: S<String>,
    pub length: S<f64>,
    pub ei: S<f64>,
    pub youngs_modulus: S<f64>,
    pub height: S<f64>,
    pub thickness: S<f64>,
    pub mass_per_length: S<f64>,
    pub elements: S<i64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawPointMass {
    pub at: S<RawPlace>,
    pub mass: S<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawRotaryInertia {
    pub at: S<RawPlace>,
    pub inertia: S<f64>,
}

/// `[motor.hub]` and `[motor.elbow]`, likewise for `[servo.*]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawJoints<T> {
    pub hub: S<T>,
    pub elbow: S<T>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawMotor {
    pub torque_max: S<f64>,
    pub rotor_inertia: S<f64>,
    pub friction: S<f64>,
    pub planning_fraction: S<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawServo {
    pub kp: S<f64>,
    pub kd: S<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawSensors {
    pub sample_rate_hz: S<f64>,
    pub encoder_counts_per_rev: S<i64>,
    pub tach_bits: S<i64>,
    pub tach_range: S<f64>,
    pub tach_noise_std: S<f64>,
    pub tach_filter_hz: S<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawTruth {
    pub elements_per_link: S<i64>,
    pub damping: S<f64>,
    pub substeps: S<i64>,
    pub coulomb_friction: S<Vec<f64>>,
    pub static_friction: S<Vec<f64>>,
    pub amplifier_saturation: S<bool>,
    pub link_ei_factor: S<Vec<f64>>,
    pub tip_mass_factor: S<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawManeuver {
    pub start: S<Vec<f64>>,
    pub end: S<Vec<f64>>,
    pub elbow: S<String>,
}

/// `at = "tip"` or `at = 0.3`.
#[derive(Debug)]
pub enum RawPlace {
    Named(String),
    ArcLength(f64),
}

impl<'de> Deserialize<'de> for RawPlace {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct PlaceVisitor;
        impl Visitor<'_> for PlaceVisitor {
            type Value = RawPlace;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str(
                    "\"hub\", \"elbow_inboard\", \"elbow_outboard\", \"tip\" \
                     or an arc length in m",
                )
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<RawPlace, E> {
                Ok(RawPlace::Named(v.to_owned()))
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> Result<RawPlace, E> {
                Ok(RawPlace::ArcLength(v))
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<RawPlace, E> {
                Ok(RawPlace::ArcLength(v as f64))
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<RawPlace, E> {
                Ok(RawPlace::ArcLength(v as f64))
            }
        }
        d.deserialize_any(PlaceVisitor)
    }
}
