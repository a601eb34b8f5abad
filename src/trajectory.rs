//! A joint-space and tip trajectory sampled on a uniform time grid (`docs/file-formats.md`):
//! the optimizer's output and the input of the testbed, precompensation and report.
//!
//! CSV columns, SI units: `t, tau1, tau2, q1, q2, q1dot, q2dot, q1ddot, q2ddot, tip_x, tip_y`.

use crate::io::Quantity;
use std::path::Path;

/// One sample of a trajectory.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TrajectorySample {
    /// Time, s.
    pub t: f64,
    /// Hub torque, N·m.
    pub tau1: f64,
    /// Elbow torque, N·m.
    pub tau2: f64,
    /// Hub angle q1, rad.
    pub q1: f64,
    /// Elbow angle q2, rad.
    pub q2: f64,
    pub q1dot: f64,
    pub q2dot: f64,
    pub q1ddot: f64,
    pub q2ddot: f64,
    /// Tip position, m.
    pub tip_x: f64,
    pub tip_y: f64,
}

/// The columns of a trajectory file, in file order, and what they hold.
pub const COLUMNS: [(&str, Quantity); 11] = [
    ("t", Quantity::Time),
    ("tau1", Quantity::Torque),
    ("tau2", Quantity::Torque),
    ("q1", Quantity::Angle),
    ("q2", Quantity::Angle),
    ("q1dot", Quantity::Rate),
    ("q2dot", Quantity::Rate),
    ("q1ddot", Quantity::Acceleration),
    ("q2ddot", Quantity::Acceleration),
    ("tip_x", Quantity::Length),
    ("tip_y", Quantity::Length),
];

impl TrajectorySample {
    /// The values in the order of [`COLUMNS`].
    pub fn values(&self) -> [f64; 11] {
        let s = self;
        [
            s.t, s.tau1, s.tau2, s.q1, s.q2, s.q1dot, s.q2dot, s.q1ddot, s.q2ddot, s.tip_x, s.tip_y,
        ]
    }
}

/// A trajectory: samples in increasing time (the optimizer writes them at 1 kHz).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Trajectory {
    pub samples: Vec<TrajectorySample>,
}

/// Errors reading a trajectory file.
#[derive(Debug, thiserror::Error)]
pub enum TrajectoryError {
    #[error(transparent)]
    File(#[from] crate::io::FileError),
    #[error("{path}, line {line}: {message} (expected columns t,tau1,tau2,q1,q2,q1dot,q2dot,q1ddot,q2ddot,tip_x,tip_y, numbers in SI units)")]
    Parse {
        path: String,
        line: u64,
        message: String,
    },
    #[error("{path}, line {line}: {message}")]
    Invalid {
        path: String,
        line: u64,
        message: String,
    },
}

impl Trajectory {
    /// Final time, s (0 for an empty trajectory).
    pub fn duration(&self) -> f64 {
        self.samples.last().map_or(0.0, |s| s.t)
    }

    /// Write the trajectory as CSV with a header row, atomically, after the check of every
    /// output ([`crate::io::check_rows`]: finite values in range).
    pub fn write_csv(&self, path: &Path) -> std::io::Result<()> {
        let rows: Vec<[f64; 11]> = self.samples.iter().map(TrajectorySample::values).collect();
        crate::io::write_numeric_csv(path, &COLUMNS, rows.iter().map(|r| &r[..]))
    }

    /// Read a trajectory CSV; checks finite values and strictly increasing time.
    pub fn read_csv(path: &Path) -> Result<Trajectory, TrajectoryError> {
        let text = crate::io::read_text(path)?;
        Self::from_csv_str(&text, &path.display().to_string())
    }

    /// Parse trajectory CSV text; `origin` names the source in messages.
    pub fn from_csv_str(text: &str, origin: &str) -> Result<Trajectory, TrajectoryError> {
        let samples = crate::io::read_timed_rows(text, &COLUMNS, TrajectorySample::values)
            .map_err(|e| match e.parse {
                true => TrajectoryError::Parse {
                    path: origin.into(),
                    line: e.line,
                    message: e.message,
                },
                false => TrajectoryError::Invalid {
                    path: origin.into(),
                    line: e.line,
                    message: e.message,
                },
            })?;
        if samples.len() < 2 {
            return Err(TrajectoryError::Invalid {
                path: origin.into(),
                line: 1,
                message: format!("{} data rows; at least 2 are needed", samples.len()),
            });
        }
        Ok(Trajectory { samples })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(t: f64) -> TrajectorySample {
        TrajectorySample {
            t,
            tau1: 1.0,
            tau2: -0.5,
            q1: t,
            q2: 0.3,
            q1dot: 1.0,
            q2dot: 0.0,
            q1ddot: 0.0,
            q2ddot: 0.0,
            tip_x: 0.8,
            tip_y: t - 0.5,
        }
    }

    #[test]
    fn csv_round_trip() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("traj.csv");
        let tr = Trajectory {
            samples: (0..5).map(|i| sample(i as f64 * 1e-3)).collect(),
        };
        tr.write_csv(&p).unwrap();
        let text = std::fs::read_to_string(&p).unwrap();
        assert!(text.starts_with("t,tau1,tau2,q1,q2,q1dot,q2dot,q1ddot,q2ddot,tip_x,tip_y\n"));
        assert_eq!(Trajectory::read_csv(&p).unwrap(), tr);
    }

    #[test]
    fn bad_rows_are_named() {
        let head = "t,tau1,tau2,q1,q2,q1dot,q2dot,q1ddot,q2ddot,tip_x,tip_y\n";
        let e = Trajectory::from_csv_str(
            &format!("{head}0,0,0,0,0,0,0,0,0,0,0\n0,0,0,0,0,0,0,0,0,0,0\n"),
            "x",
        )
        .unwrap_err();
        assert!(e.to_string().contains("line 3"), "{e}");
        let e = Trajectory::from_csv_str(
            &format!("{head}0,0,0,0,0,0,0,0,0,0,0\n1,NaN,0,0,0,0,0,0,0,0,0\n"),
            "x",
        )
        .unwrap_err();
        assert!(e.to_string().contains("NaN"), "{e}");
        let e = Trajectory::from_csv_str(&format!("{head}0,0,0,zero,0,0,0,0,0,0,0\n"), "x")
            .unwrap_err();
        assert!(e.to_string().contains("line 2"), "{e}");
    }
}
