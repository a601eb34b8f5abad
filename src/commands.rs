//! Joint servo commands on a uniform time grid: what a real controller loads, and what the
//! testbed's PD servos (Eq. 5) follow. CSV columns, SI units: `t, q1c, q1cdot, q2c, q2cdot`.

use crate::io::Quantity;
use std::path::Path;

/// One command sample: commanded joint angles θ_c (rad) and rates θ̇_c (rad/s).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CommandSample {
    pub t: f64,
    pub q1c: f64,
    pub q1cdot: f64,
    pub q2c: f64,
    pub q2cdot: f64,
}

/// The columns of a command file, in file order, and what they hold.
pub const COLUMNS: [(&str, Quantity); 5] = [
    ("t", Quantity::Time),
    ("q1c", Quantity::Angle),
    ("q1cdot", Quantity::Rate),
    ("q2c", Quantity::Angle),
    ("q2cdot", Quantity::Rate),
];

impl CommandSample {
    /// The values in the order of [`COLUMNS`].
    pub fn values(&self) -> [f64; 5] {
        [self.t, self.q1c, self.q1cdot, self.q2c, self.q2cdot]
    }
}

/// Joint commands in increasing time (1 kHz from the precompensator).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct JointCommands {
    pub samples: Vec<CommandSample>,
}

/// Errors reading a command file.
#[derive(Debug, thiserror::Error)]
pub enum CommandsError {
    #[error(transparent)]
    File(#[from] crate::io::FileError),
    #[error(
        "{path}, line {line}: {message} (expected columns t,q1c,q1cdot,q2c,q2cdot in SI units)"
    )]
    Invalid {
        path: String,
        line: u64,
        message: String,
    },
}

impl JointCommands {
    /// The commands that follow a trajectory exactly (strategy B: θ_c = q*, θ̇_c = q̇*).
    pub fn from_trajectory(tr: &crate::trajectory::Trajectory) -> JointCommands {
        let samples = tr
            .samples
            .iter()
            .map(|s| CommandSample {
                t: s.t,
                q1c: s.q1,
                q1cdot: s.q1dot,
                q2c: s.q2,
                q2cdot: s.q2dot,
            })
            .collect();
        JointCommands { samples }
    }

    /// Write as CSV with a header row, atomically, after the check of every output
    /// ([`crate::io::check_rows`]: finite values in range).
    pub fn write_csv(&self, path: &Path) -> std::io::Result<()> {
        let rows: Vec<[f64; 5]> = self.samples.iter().map(CommandSample::values).collect();
        crate::io::write_numeric_csv(path, &COLUMNS, rows.iter().map(|r| &r[..]))
    }

    /// Read a command CSV; checks finite values and strictly increasing time.
    pub fn read_csv(path: &Path) -> Result<JointCommands, CommandsError> {
        let text = crate::io::read_text(path)?;
        Self::from_csv_str(&text, &path.display().to_string())
    }

    /// Parse command CSV text; `origin` names the source in messages.
    pub fn from_csv_str(text: &str, origin: &str) -> Result<JointCommands, CommandsError> {
        let err = |line: u64, message: String| CommandsError::Invalid {
            path: origin.into(),
            line,
            message,
        };
        let samples = crate::io::read_timed_rows(text, &COLUMNS, CommandSample::values)
            .map_err(|e| err(e.line, e.message))?;
        if samples.len() < 2 {
            return Err(err(
                1,
                format!("{} data rows; at least 2 are needed", samples.len()),
            ));
        }
        Ok(JointCommands { samples })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_round_trip_and_errors() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("c.csv");
        let c = JointCommands {
            samples: (0..4)
                .map(|i| CommandSample {
                    t: i as f64 * 1e-3,
                    q1c: 0.1 * i as f64,
                    q1cdot: 100.0,
                    q2c: 1.0,
                    q2cdot: 0.0,
                })
                .collect(),
        };
        c.write_csv(&p).unwrap();
        assert!(std::fs::read_to_string(&p)
            .unwrap()
            .starts_with("t,q1c,q1cdot,q2c,q2cdot\n"));
        assert_eq!(JointCommands::read_csv(&p).unwrap(), c);
        let e = JointCommands::from_csv_str("t,q1c,q1cdot,q2c,q2cdot\n0,0,0,0,0\n0,1,0,0,0\n", "c")
            .unwrap_err();
        assert!(e.to_string().contains("line 3"), "{e}");
    }
}
