//! Servo logs for identification: a time column, the joint command θ_c and the measured
//! joint angle θ_m, read from a CSV file with a header row (SI units: s, rad).
//!
//! The testbed's log has the columns
//! `t,q1c,q1cdot,q2c,q2cdot,q1_enc,q2_enc,q1dot_tach,q2dot_tach,tau1,tau2,q1_true,q2_true,tip_x,tip_y`;
//! for joint J the defaults are time `t`, command `qJc`, measured `qJ_enc`. A real arm's
//! log may name them otherwise ([`LogColumns`]); other columns are ignored. The samples must
//! be uniform in time (the exact discretization of Eq. 8 uses one step).

use crate::io::fmt_num;
use std::path::Path;

/// Fewest samples accepted (the fit has 4 parameters and its start a 4-term regression).
pub const MIN_SAMPLES: usize = 10;

/// Accepted deviation of any time step from the median step, relative to the median step.
pub const UNIFORM_TIME_TOLERANCE: f64 = 1e-3;

/// Names of the three columns read from a log.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LogColumns {
    pub time: String,
    pub command: String,
    pub measured: String,
}

impl LogColumns {
    /// The testbed's names for joint `joint` (1 hub, 2 elbow): `t`, `qJc`, `qJ_enc`.
    pub fn for_joint(joint: u8) -> LogColumns {
        LogColumns {
            time: "t".into(),
            command: format!("q{joint}c"),
            measured: format!("q{joint}_enc"),
        }
    }
}

impl Default for LogColumns {
    /// The hub's columns, [`LogColumns::for_joint`]`(1)`.
    fn default() -> Self {
        LogColumns::for_joint(1)
    }
}

/// A command and a measured angle on a uniform time base.
#[derive(Debug, Clone, PartialEq)]
pub struct ServoLog {
    /// Sample times, s (increasing, uniform).
    pub t: Vec<f64>,
    /// Command θ_c, rad.
    pub command: Vec<f64>,
    /// Measured θ_m, rad.
    pub measured: Vec<f64>,
    /// The time step (mean of the steps), s.
    pub dt: f64,
    /// Samples left out of the fit's error integral (empty: none), e.g. where the
    /// amplifier was saturated and Eq. (7) does not describe the joint
    /// ([`ServoLog::exclude_saturated`]). The simulation of Eq. (8) still runs through them.
    pub excluded: Vec<bool>,
}

/// A log that cannot be used, with the file, line and column.
#[derive(Debug, thiserror::Error)]
pub enum LogError {
    #[error(transparent)]
    File(#[from] crate::io::FileError),
    #[error("{path}: {message} (the {role} column)")]
    MissingColumn {
        path: String,
        role: &'static str,
        message: String,
    },
    #[error("{path}, line {line}: {message}")]
    Csv {
        path: String,
        line: u64,
        message: String,
    },
    #[error("{path}, line {line}, column `{column}`: `{value}` is not a number")]
    NotANumber {
        path: String,
        line: u64,
        column: String,
        value: String,
    },
    #[error("{path}, line {line}, column `{column}`: {value} is not finite (NaN or inf are not accepted)")]
    NonFinite {
        path: String,
        line: u64,
        column: String,
        value: f64,
    },
    #[error("{path}, line {line}: time {} s is not after the previous row's {} s (times must increase)", fmt_num(*t), fmt_num(*prev))]
    Unsorted {
        path: String,
        line: u64,
        t: f64,
        prev: f64,
    },
    #[error("{path}, line {line}: time step {} s differs from the median step {} s by more than {tol} relative (uniform sampling is needed)", fmt_num(*dt), fmt_num(*median))]
    NonUniform {
        path: String,
        line: u64,
        dt: f64,
        median: f64,
        tol: f64,
    },
    #[error("{path}: {n} samples; at least {min} are needed")]
    TooFew { path: String, n: usize, min: usize },
    #[error("{path}: columns have {t}, {command} and {measured} values; they must match")]
    Length {
        path: String,
        t: usize,
        command: usize,
        measured: usize,
    },
}

impl ServoLog {
    /// A log from vectors, with the same checks as a file (`origin` names it in errors;
    /// lines count data rows from 2, as in a CSV with a header).
    pub fn new(
        t: Vec<f64>,
        command: Vec<f64>,
        measured: Vec<f64>,
        origin: &str,
    ) -> Result<ServoLog, LogError> {
        let path = origin.to_string();
        if t.len() != command.len() || t.len() != measured.len() {
            return Err(LogError::Length {
                path,
                t: t.len(),
                command: command.len(),
                measured: measured.len(),
            });
        }
        for (name, col) in [("time", &t), ("command", &command), ("measured", &measured)] {
            if let Some(i) = col.iter().position(|v| !v.is_finite()) {
                return Err(LogError::NonFinite {
                    path,
                    line: i as u64 + 2,
                    column: name.into(),
                    value: col[i],
                });
            }
        }
        let dt = check_time(&t, &path)?;
        Ok(ServoLog {
            t,
            command,
            measured,
            dt,
            excluded: Vec::new(),
        })
    }

    /// Read a log CSV.
    pub fn read_csv(path: &Path, columns: &LogColumns) -> Result<ServoLog, LogError> {
        let text = crate::io::read_text(path)?;
        Self::from_csv_str(&text, &path.display().to_string(), columns)
    }

    /// Parse log CSV text; `origin` names the source in messages.
    pub fn from_csv_str(
        text: &str,
        origin: &str,
        columns: &LogColumns,
    ) -> Result<ServoLog, LogError> {
        let path = origin.to_string();
        let mut r = crate::io::csv_reader(text);
        let header = r
            .headers()
            .map_err(|e| LogError::Csv {
                path: path.clone(),
                line: 1,
                message: e.to_string(),
            })?
            .clone();
        let find = |name: &str, role: &'static str| {
            header
                .iter()
                .position(|h| h == name)
                .ok_or_else(|| LogError::MissingColumn {
                    path: path.clone(),
                    role,
                    message: crate::io::missing_column(&header, name),
                })
        };
        let idx = [
            find(&columns.time, "time")?,
            find(&columns.command, "command")?,
            find(&columns.measured, "measured")?,
        ];
        let names = [&columns.time, &columns.command, &columns.measured];
        let mut cols: [Vec<f64>; 3] = Default::default();
        for (row, rec) in r.records().enumerate() {
            let line = row as u64 + 2;
            if row >= crate::io::MAX_SAMPLES {
                return Err(LogError::Csv {
                    path: path.clone(),
                    line,
                    message: format!("more than {} rows", crate::io::MAX_SAMPLES),
                });
            }
            let rec = rec.map_err(|e| LogError::Csv {
                path: path.clone(),
                line: e.position().map_or(line, |p| p.line()),
                message: e.to_string(),
            })?;
            for k in 0..3 {
                let cell = rec.get(idx[k]).unwrap_or("");
                let v: f64 = cell.parse().map_err(|_| LogError::NotANumber {
                    path: path.clone(),
                    line,
                    column: names[k].clone(),
                    value: crate::io::fmt_text(cell),
                })?;
                if !v.is_finite() {
                    return Err(LogError::NonFinite {
                        path: path.clone(),
                        line,
                        column: names[k].clone(),
                        value: v,
                    });
                }
                cols[k].push(v);
            }
        }
        let [t, command, measured] = cols;
        let dt = check_time(&t, &path)?;
        Ok(ServoLog {
            t,
            command,
            measured,
            dt,
            excluded: Vec::new(),
        })
    }

    /// Leave out of the fit every sample where |`torque`| ≥ `torque_max` (the amplifier
    /// clipped the servo's torque), and the samples of the `recovery_s` seconds after each
    /// such episode (the joint is still settling from a motion that Eq. 7 did not drive).
    /// `torque` has one value per sample; a length mismatch leaves nothing excluded and is
    /// reported as the number of samples excluded being 0 (see [`ServoLog::excluded_count`]).
    pub fn exclude_saturated(&mut self, torque: &[f64], torque_max: f64, recovery_s: f64) {
        if torque.len() != self.len() || torque_max.is_nan() || torque_max <= 0.0 {
            self.excluded.clear();
            return;
        }
        let recovery = (recovery_s.max(0.0) / self.dt).round() as usize;
        let mut mask = vec![false; self.len()];
        let mut until = 0usize;
        for (i, &tau) in torque.iter().enumerate() {
            if tau.abs() >= torque_max {
                until = i + recovery + 1;
            }
            mask[i] = i < until;
        }
        self.excluded = mask;
    }

    /// Number of samples excluded from the fit.
    pub fn excluded_count(&self) -> usize {
        self.excluded.iter().filter(|&&e| e).count()
    }

    /// Whether sample `i` is excluded from the fit.
    pub fn is_excluded(&self, i: usize) -> bool {
        self.excluded.get(i).copied().unwrap_or(false)
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// Whether the log has no samples (never true for a checked log).
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }
}

/// Increasing, uniform, enough samples; returns the mean step.
fn check_time(t: &[f64], path: &str) -> Result<f64, LogError> {
    for i in 1..t.len() {
        if t[i] <= t[i - 1] {
            return Err(LogError::Unsorted {
                path: path.into(),
                line: i as u64 + 2,
                t: t[i],
                prev: t[i - 1],
            });
        }
    }
    if t.len() < MIN_SAMPLES {
        return Err(LogError::TooFew {
            path: path.into(),
            n: t.len(),
            min: MIN_SAMPLES,
        });
    }
    // Steps are compared with the median step, so the message names the odd row.
    let mut steps: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    steps.sort_by(f64::total_cmp);
    let median = steps[steps.len() / 2];
    for i in 1..t.len() {
        let dt = t[i] - t[i - 1];
        if (dt - median).abs() > UNIFORM_TIME_TOLERANCE * median {
            return Err(LogError::NonUniform {
                path: path.into(),
                line: i as u64 + 2,
                dt,
                median,
                tol: UNIFORM_TIME_TOLERANCE,
            });
        }
    }
    Ok((t[t.len() - 1] - t[0]) / (t.len() - 1) as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    const HEAD: &str =
        "t,q1c,q1cdot,q2c,q2cdot,q1_enc,q2_enc,q1dot_tach,q2dot_tach,tau1,tau2,q1_true,q2_true,tip_x,tip_y\n";

    fn rows(n: usize, f: impl Fn(usize) -> String) -> String {
        let mut s = HEAD.to_string();
        for i in 0..n {
            s.push_str(&f(i));
            s.push('\n');
        }
        s
    }

    fn good(i: usize) -> String {
        let t = i as f64 * 1e-3;
        format!("{t},{},0,0.5,0,{},0.5,0,0,0,0,0,0,0.8,0", 0.1 * t, 0.09 * t)
    }

    #[test]
    fn reads_the_testbed_columns_of_either_joint() {
        let text = rows(12, good);
        let log = ServoLog::from_csv_str(&text, "log.csv", &LogColumns::for_joint(1)).unwrap();
        assert_eq!(log.len(), 12);
        assert!((log.dt - 1e-3).abs() < 1e-15);
        assert!((log.command[11] - 0.1 * 0.011).abs() < 1e-15);
        assert!((log.measured[11] - 0.09 * 0.011).abs() < 1e-15);
        let log2 = ServoLog::from_csv_str(&text, "log.csv", &LogColumns::for_joint(2)).unwrap();
        assert_eq!(log2.command[3], 0.5);
    }

    #[test]
    fn bad_logs_are_named() {
        let cols = LogColumns::default();
        let msg = |text: &str, c: &LogColumns| {
            ServoLog::from_csv_str(text, "log.csv", c)
                .unwrap_err()
                .to_string()
        };
        let mut c = cols.clone();
        c.measured = "theta".into();
        let e = msg(&rows(12, good), &c);
        assert!(
            e.contains("no column `theta`") && e.contains("q1_enc"),
            "{e}"
        );
        let nan_row = |i: usize| {
            if i == 5 {
                "0.005,0.0005,0,0.5,0,NaN,0.5,0,0,0,0,0,0,0.8,0".to_string()
            } else {
                good(i)
            }
        };
        let e = msg(&rows(12, nan_row), &cols);
        assert!(
            e.contains("line 7") && e.contains("q1_enc") && e.contains("NaN"),
            "{e}"
        );
        let e = msg(&rows(12, |i| if i == 4 { good(3) } else { good(i) }), &cols);
        assert!(e.contains("line 6") && e.contains("not after"), "{e}");
        let e = msg(
            &rows(12, |i| if i == 11 { good(13) } else { good(i) }),
            &cols,
        );
        assert!(e.contains("line 13") && e.contains("uniform"), "{e}");
        let e = msg(&rows(5, good), &cols);
        assert!(e.contains("5 samples") && e.contains("at least 10"), "{e}");
        let text_row = |i: usize| {
            if i == 2 {
                "0.002,abc,0,0.5,0,0,0.5,0,0,0,0,0,0,0.8,0".to_string()
            } else {
                good(i)
            }
        };
        let e = msg(&rows(12, text_row), &cols);
        assert!(e.contains("line 4") && e.contains("`abc`"), "{e}");
    }
}
