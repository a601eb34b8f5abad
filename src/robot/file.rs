//! The TOML robot file: parsing, validation, and the embedded default.
//!
//! The format is documented by example in the embedded default (`default.toml`, printed by
//! `flexslew robot export-default`): an ordered `[[chain]]` of segments (link or bracket)
//! from hub to tip with the elbow joint in its place, `[[point_mass]]` and
//! `[[rotary_inertia]]` at named places or arc lengths, `[motor.hub]`/`[motor.elbow]`
//! (torque limits of Eq. 2, J_m and B_m of Eq. 4), and the optional `[servo.*]` (Eq. 5),
//! `[sensors]`, `[truth]` and `[maneuver]` sections, whose defaults are in
//! [`super::defaults`].

use super::raw::RawRobot;
use super::validate::{robot_from_raw, Ctx};
use super::*;
use std::sync::OnceLock;

/// The embedded default robot file: the Sandia arm (paper values and assumptions), commented.
pub const DEFAULT_ROBOT_TOML: &str = include_str!("default.toml");

/// What the embedded default is called in messages.
pub const DEFAULT_ORIGIN: &str = "embedded default robot";

/// An error in a robot file: which file, which line, which field, and what is accepted.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub struct RobotFileError {
    /// The file, as named by the caller of [`Robot::from_toml_str`].
    pub origin: String,
    /// The line (1-based) of the offending value or table, when known.
    pub line: Option<usize>,
    /// The field as a path into the file (`chain[1].length`, `motor.hub.torque_max`);
    /// empty for a TOML syntax or type error, whose message quotes the line instead.
    pub field: String,
    /// What is wrong and what would be accepted.
    pub message: String,
}

impl std::fmt::Display for RobotFileError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", self.origin)?;
        if let Some(line) = self.line {
            write!(f, ":{line}")?;
        }
        if !self.field.is_empty() {
            write!(f, ": {}", self.field)?;
        }
        write!(f, ": {}", self.message)
    }
}

impl Robot {
    /// The embedded default robot: the Sandia two-link arm (Table 1 plus assumptions), parsed
    /// from [`DEFAULT_ROBOT_TOML`].
    ///
    /// ```
    /// let r = flexslew::Robot::sandia();
    /// assert_eq!(r.segments.len(), 5);
    /// assert!((r.length() - 1.072).abs() < 1e-12);
    /// ```
    pub fn sandia() -> Robot {
        static SANDIA: OnceLock<Robot> = OnceLock::new();
        SANDIA
            .get_or_init(|| {
                Robot::from_toml_str(DEFAULT_ROBOT_TOML, DEFAULT_ORIGIN)
                    .unwrap_or_else(|e| panic!("the embedded default robot file is invalid: {e}"))
            })
            .clone()
    }

    /// Parse and validate a robot file; `origin` names the file in messages.
    ///
    /// ```
    /// let text = flexslew::robot::file::DEFAULT_ROBOT_TOML.replace("length = 0.489", "length = -1");
    /// let e = flexslew::Robot::from_toml_str(&text, "arm.toml").unwrap_err();
    /// assert_eq!(e.field, "chain[1].length");
    /// ```
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Robot, RobotFileError> {
        let ctx = Ctx { text, origin };
        let raw: RawRobot = toml::from_str(text).map_err(|e| ctx.toml_error(&e))?;
        robot_from_raw(&raw, &ctx)
    }
}
