//! A robot file with some of its values replaced: the parameters of one sweep case (and
//! of `Robot.with_overrides` in Python).
//!
//! Every override is set in the robot file's TOML, which is then read again by
//! [`Robot::from_toml_str`]: a value is checked by the same rules as in a file, and a field
//! that the robot file does not know is refused with the reader's message (so a new robot
//! field needs no code here).

use crate::robot::RobotFileError;
use crate::Robot;

/// Where an override goes.
#[derive(Debug, Clone, PartialEq)]
pub enum Target {
    /// A dotted path into the robot file, e.g. `maneuver.start`, `motor.hub.torque_max`,
    /// `servo.elbow.kp` (tables on the way are created).
    Path(String),
    /// The point mass at the tip, kg (set, added, or removed when 0).
    TipMass,
}

impl Target {
    /// `tip_mass` or a dotted path.
    pub fn parse(key: &str) -> Target {
        match key {
            "tip_mass" => Target::TipMass,
            k => Target::Path(k.to_string()),
        }
    }
}

/// Why an override could not be applied.
#[derive(Debug, thiserror::Error)]
pub enum OverrideError {
    #[error("override `{key}`: {reason}")]
    Key { key: String, reason: String },
    #[error("{0}")]
    Robot(#[from] RobotFileError),
}

/// `base` (robot file text) with `overrides` set, read back as a validated robot; `origin`
/// names the base in messages.
pub fn apply(
    base: &toml::Table,
    origin: &str,
    overrides: &[(Target, toml::Value)],
) -> Result<Robot, OverrideError> {
    let mut table = base.clone();
    for (target, value) in overrides {
        match target {
            Target::Path(path) => set_path(&mut table, path, value.clone())?,
            Target::TipMass => set_tip_mass(&mut table, value)?,
        }
    }
    let text = toml::to_string(&table).map_err(|e| OverrideError::Key {
        key: "(robot file)".into(),
        reason: e.to_string(),
    })?;
    Ok(Robot::from_toml_str(
        &text,
        &format!("{origin} (with overrides)"),
    )?)
}

/// The robot file text as a TOML table (a syntax error is the robot reader's).
pub fn parse_base(text: &str, origin: &str) -> Result<toml::Table, OverrideError> {
    // The reader's checks first, for its messages (line and field).
    Robot::from_toml_str(text, origin)?;
    text.parse::<toml::Table>().map_err(|e| OverrideError::Key {
        key: "(robot file)".into(),
        reason: e.to_string(),
    })
}

fn set_path(table: &mut toml::Table, path: &str, value: toml::Value) -> Result<(), OverrideError> {
    let bad = |reason: String| OverrideError::Key {
        key: path.to_string(),
        reason,
    };
    let parts: Vec<&str> = path.split('.').collect();
    if parts.iter().any(|p| p.is_empty()) {
        return Err(bad(
            "expected a dotted path such as motor.hub.torque_max".into()
        ));
    }
    let (last, inner) = parts.split_last().expect("split of a non-empty path");
    let mut t = table;
    for p in inner {
        let entry = t
            .entry(p.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        t = entry
            .as_table_mut()
            .ok_or_else(|| bad(format!("`{p}` is not a table in the robot file")))?;
    }
    t.insert(last.to_string(), value);
    Ok(())
}

fn set_tip_mass(table: &mut toml::Table, value: &toml::Value) -> Result<(), OverrideError> {
    let mass = value
        .as_float()
        .or_else(|| value.as_integer().map(|i| i as f64))
        .filter(|m| m.is_finite() && *m >= 0.0)
        .ok_or_else(|| OverrideError::Key {
            key: "tip_mass".into(),
            reason: format!("{value}: expected a mass in kg, ≥ 0 (0: no tip mass)"),
        })?;
    let list = table
        .entry("point_mass")
        .or_insert_with(|| toml::Value::Array(Vec::new()));
    let Some(list) = list.as_array_mut() else {
        return Err(OverrideError::Key {
            key: "tip_mass".into(),
            reason: "`point_mass` in the robot file is not an array of tables".into(),
        });
    };
    let at_tip = |v: &toml::Value| v.get("at").and_then(|a| a.as_str()) == Some("tip");
    list.retain(|v| !at_tip(v));
    if mass > 0.0 {
        let mut t = toml::Table::new();
        t.insert("at".into(), "tip".into());
        t.insert("mass".into(), mass.into());
        list.push(toml::Value::Table(t));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::file::DEFAULT_ROBOT_TOML;

    #[test]
    fn overrides_reach_the_robot_and_unknown_fields_are_refused() {
        let base = parse_base(DEFAULT_ROBOT_TOML, "arm.toml").unwrap();
        let r = apply(
            &base,
            "arm.toml",
            &[
                (Target::parse("motor.hub.torque_max"), 5.5.into()),
                (Target::parse("tip_mass"), 0.25.into()),
                (
                    Target::parse("maneuver.start"),
                    toml::Value::Array(vec![0.7.into(), (-0.4).into()]),
                ),
            ],
        )
        .unwrap();
        assert_eq!(r.motors[0].torque_max, 5.5);
        assert_eq!(r.maneuver.start, [0.7, -0.4]);
        let tip: Vec<f64> = r
            .point_masses
            .iter()
            .filter(|p| p.at == crate::robot::Place::Tip)
            .map(|p| p.mass)
            .collect();
        assert_eq!(tip, vec![0.25]);
        let none = apply(&base, "arm.toml", &[(Target::TipMass, 0.0.into())]).unwrap();
        assert!(none
            .point_masses
            .iter()
            .all(|p| p.at != crate::robot::Place::Tip));
        let e = apply(
            &base,
            "arm.toml",
            &[(Target::parse("motor.hub.no_such_field"), 1.0.into())],
        )
        .unwrap_err();
        assert!(e.to_string().contains("no_such_field"), "{e}");
        let e = apply(
            &base,
            "arm.toml",
            &[(Target::parse("motor.hub.torque_max"), (-1.0).into())],
        )
        .unwrap_err();
        assert!(e.to_string().contains("motor.hub.torque_max"), "{e}");
    }
}
