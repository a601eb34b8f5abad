//! Joint torques from a table (CSV `t,tau1,tau2`), held constant from each row's time until
//! the next row's.

use crate::io::Quantity;
use std::path::Path;

/// Torque rows in increasing time; before the first row the first row holds, after the last
/// the last.
#[derive(Debug, Clone, PartialEq)]
pub struct TorqueTable {
    pub t: Vec<f64>,
    pub tau: Vec<[f64; 2]>,
}

/// An error reading a torque table.
#[derive(Debug, thiserror::Error)]
pub enum TorqueTableError {
    #[error(transparent)]
    File(#[from] crate::io::FileError),
    #[error("{path}, line {line}: {message}")]
    Invalid {
        path: String,
        line: u64,
        message: String,
    },
}

const COLUMNS: [(&str, Quantity); 3] = [
    ("t", Quantity::Time),
    ("tau1", Quantity::Torque),
    ("tau2", Quantity::Torque),
];

#[derive(serde::Deserialize)]
struct Row {
    t: f64,
    tau1: f64,
    tau2: f64,
}

impl TorqueTable {
    /// Read `t,tau1,tau2` CSV (a header row naming these columns; other columns are ignored,
    /// so a trajectory file is also a torque table).
    pub fn read_csv(path: &Path) -> Result<TorqueTable, TorqueTableError> {
        let text = crate::io::read_text(path)?;
        Self::from_csv_str(&text, &path.display().to_string())
    }

    /// Parse `t,tau1,tau2` CSV text; `origin` names the source in messages.
    pub fn from_csv_str(text: &str, origin: &str) -> Result<TorqueTable, TorqueTableError> {
        let err = |line: u64, message: String| TorqueTableError::Invalid {
            path: origin.into(),
            line,
            message,
        };
        let rows = crate::io::read_timed_rows(text, &COLUMNS, |r: &Row| [r.t, r.tau1, r.tau2])
            .map_err(|e| {
                let hint = if e.parse {
                    " (expected a header t,tau1,tau2 and numbers: s, N·m, N·m)"
                } else {
                    ""
                };
                err(e.line, format!("{}{hint}", e.message))
            })?;
        if rows.is_empty() {
            return Err(err(1, "no data rows".into()));
        }
        Ok(TorqueTable {
            t: rows.iter().map(|r| r.t).collect(),
            tau: rows.iter().map(|r| [r.tau1, r.tau2]).collect(),
        })
    }

    /// The held torque at time t: the row with the largest time ≤ t (the first row before it).
    pub fn at(&self, t: f64) -> [f64; 2] {
        let i = self.t.partition_point(|&ti| ti <= t);
        self.tau[i.saturating_sub(1)]
    }

    /// Time of the last row, s.
    pub fn end(&self) -> f64 {
        *self.t.last().expect("a table has rows")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn holds_each_row_until_the_next() {
        let t = TorqueTable::from_csv_str("t,tau1,tau2\n0,1,2\n0.5,3,4\n", "x").unwrap();
        assert_eq!(t.at(-1.0), [1.0, 2.0]);
        assert_eq!(t.at(0.0), [1.0, 2.0]);
        assert_eq!(t.at(0.4999), [1.0, 2.0]);
        assert_eq!(t.at(0.5), [3.0, 4.0]);
        assert_eq!(t.at(9.0), [3.0, 4.0]);
    }

    #[test]
    fn bad_tables_name_the_line() {
        for (text, want) in [
            ("t,tau1,tau2\n0,1,2\n0,1,2\n", "line 3"),
            ("t,tau1,tau2\n0,1,nan\n", "line 2"),
            ("t,tau1\n0,1\n", "tau2"),
            ("t,tau1,tau2\n0,x,2\n", "line 2"),
            ("t,tau1,tau2\n", "no data"),
        ] {
            let e = TorqueTable::from_csv_str(text, "f.csv")
                .unwrap_err()
                .to_string();
            assert!(e.contains(want), "{text:?}: {e}");
        }
    }
}
