//! The servo log: one row per control period, in the columns a real arm's controller logs
//! (one layout for every servo log): `t, q1c, q1cdot, q2c, q2cdot, q1_enc, q2_enc, q1dot_tach,
//! q2dot_tach, tau1, tau2, q1_true, q2_true, tip_x, tip_y` — commands θ_c, θ̇_c, encoder
//! angles after quantization, filtered tachometer rates, motor torques K_i i_a after
//! saturation, the true joint angles and the true tip position. SI units.

use crate::io::Quantity;
use std::path::Path;

/// The columns, in file order, and what they hold.
pub const COLUMNS: [(&str, Quantity); 15] = [
    ("t", Quantity::Time),
    ("q1c", Quantity::Angle),
    ("q1cdot", Quantity::Rate),
    ("q2c", Quantity::Angle),
    ("q2cdot", Quantity::Rate),
    ("q1_enc", Quantity::Angle),
    ("q2_enc", Quantity::Angle),
    ("q1dot_tach", Quantity::Rate),
    ("q2dot_tach", Quantity::Rate),
    ("tau1", Quantity::Torque),
    ("tau2", Quantity::Torque),
    ("q1_true", Quantity::Angle),
    ("q2_true", Quantity::Angle),
    ("tip_x", Quantity::Length),
    ("tip_y", Quantity::Length),
];

/// The column names, comma-separated.
pub fn column_names() -> String {
    COLUMNS.map(|c| c.0).join(",")
}

/// One logged control period (values at its start; the torque is the one held over it).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ServoLogRow {
    pub t: f64,
    pub q1c: f64,
    pub q1cdot: f64,
    pub q2c: f64,
    pub q2cdot: f64,
    pub q1_enc: f64,
    pub q2_enc: f64,
    pub q1dot_tach: f64,
    pub q2dot_tach: f64,
    pub tau1: f64,
    pub tau2: f64,
    pub q1_true: f64,
    pub q2_true: f64,
    pub tip_x: f64,
    pub tip_y: f64,
}

impl ServoLogRow {
    /// The values in the order of [`COLUMNS`].
    pub fn values(&self) -> [f64; 15] {
        let r = self;
        [
            r.t,
            r.q1c,
            r.q1cdot,
            r.q2c,
            r.q2cdot,
            r.q1_enc,
            r.q2_enc,
            r.q1dot_tach,
            r.q2dot_tach,
            r.tau1,
            r.tau2,
            r.q1_true,
            r.q2_true,
            r.tip_x,
            r.tip_y,
        ]
    }
}

/// A servo log in increasing time.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ServoLog {
    pub rows: Vec<ServoLogRow>,
}

/// Errors reading a servo log.
#[derive(Debug, thiserror::Error)]
pub enum ServoLogError {
    #[error(transparent)]
    File(#[from] crate::io::FileError),
    #[error(
        "{path}, line {line}: {message} (expected the columns {})",
        column_names()
    )]
    Invalid {
        path: String,
        line: u64,
        message: String,
    },
}

impl ServoLog {
    /// The CSV text (header row, then one row per period), after the check of every
    /// output ([`crate::io::check_rows`]: finite values in range).
    pub fn to_csv_bytes(&self) -> std::io::Result<Vec<u8>> {
        let rows: Vec<[f64; 15]> = self.rows.iter().map(ServoLogRow::values).collect();
        let text = crate::io::numeric_csv("servo log", &COLUMNS, rows.iter().map(|r| &r[..]))?;
        Ok(text.into_bytes())
    }

    /// Write as CSV, atomically (temporary file, then rename).
    pub fn write_csv(&self, path: &Path) -> std::io::Result<()> {
        crate::io::write_atomic(path, &self.to_csv_bytes()?)
    }

    /// Read a log written by [`ServoLog::write_csv`]; checks finite values and increasing time.
    pub fn read_csv(path: &Path) -> Result<ServoLog, ServoLogError> {
        let text = crate::io::read_text(path)?;
        Self::from_csv_str(&text, &path.display().to_string())
    }

    /// Parse log CSV text; `origin` names the source in messages.
    pub fn from_csv_str(text: &str, origin: &str) -> Result<ServoLog, ServoLogError> {
        let rows =
            crate::io::read_timed_rows(text, &COLUMNS, ServoLogRow::values).map_err(|e| {
                ServoLogError::Invalid {
                    path: origin.into(),
                    line: e.line,
                    message: e.message,
                }
            })?;
        Ok(ServoLog { rows })
    }
}

/// Node positions of the arm for the animation, one row every few control periods:
/// CSV columns `t, x0, y0, x1, y1, …` (m).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct NodeLog {
    /// Times, s.
    pub t: Vec<f64>,
    /// Positions of every node at each time, m.
    pub positions: Vec<Vec<[f64; 2]>>,
}

impl NodeLog {
    /// Write as CSV (`t,x0,y0,x1,y1,...`), atomically.
    pub fn write_csv(&self, path: &Path) -> std::io::Result<()> {
        let text = crate::io::node_frames_csv(&self.t, &self.positions)?;
        crate::io::write_atomic(path, text.as_bytes())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_with_header() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("log.csv");
        let row = |t: f64| ServoLogRow {
            t,
            q1c: 1.0,
            q1cdot: 2.0,
            q2c: 3.0,
            q2cdot: 4.0,
            q1_enc: 5.0,
            q2_enc: 6.0,
            q1dot_tach: 7.0,
            q2dot_tach: 8.0,
            tau1: 9.0,
            tau2: 10.0,
            q1_true: 11.0,
            q2_true: 12.0,
            tip_x: 13.0,
            tip_y: -0.1 * t,
        };
        let log = ServoLog {
            rows: vec![row(0.0), row(0.001)],
        };
        log.write_csv(&p).unwrap();
        let text = std::fs::read_to_string(&p).unwrap();
        assert!(text.starts_with(&(column_names() + "\n")), "{text}");
        assert_eq!(ServoLog::read_csv(&p).unwrap(), log);
        let bad = text.replace("0.001,", "0,");
        let e = ServoLog::from_csv_str(&bad, "log").unwrap_err();
        assert!(e.to_string().contains("line 3"), "{e}");
    }
}
