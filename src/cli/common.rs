//! What every subcommand shares: loading the robot, printing JSON.

use anyhow::Context;
use flexslew::Robot;
use std::path::Path;

/// The robot from `--robot FILE`, or the embedded default.
pub fn load_robot(path: Option<&Path>) -> anyhow::Result<Robot> {
    match path {
        None => Ok(Robot::sandia()),
        Some(p) => {
            let text = std::fs::read_to_string(p)
                .with_context(|| format!("cannot read robot file {}", p.display()))?;
            Ok(Robot::from_toml_str(&text, &p.display().to_string())?)
        }
    }
}

/// Print one JSON object on stdout.
pub fn print_json(value: &serde_json::Value) -> anyhow::Result<()> {
    println!("{}", serde_json::to_string(value)?);
    Ok(())
}
