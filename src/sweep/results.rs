//! `results.csv`: one row per finished case, appended as whole lines (each row one
//! `write` of a complete line, then a flush), so the file is never half a row; a re-run
//! drops an incomplete last line left by a crash and skips the cases already in the file.

use std::collections::BTreeMap;
use std::io::{Read, Seek, Write};
use std::path::Path;

/// The columns of the optimizer's and the testbed's figures, after the case's parameters.
pub const RESULT_COLUMNS: [&str; 11] = [
    "status",
    "reason",
    "t_f",
    "rigid_bound_t_f",
    "t_f_over_rigid",
    "replay_residual_vibration_m",
    "residual_vibration_m",
    "path_rms_m",
    "final_tip_error_m",
    "iterations",
    "solve_seconds",
];

/// The testbed columns of each strategy S: `S_<metric>`.
pub const TESTBED_METRICS: [&str; 4] = [
    "max_tip_deviation_m",
    "rms_tip_deviation_m",
    "final_tip_error_m",
    "residual_vibration_m",
];

/// Why the results file cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum ResultsError {
    #[error("{path}: {message}")]
    Invalid { path: String, message: String },
    #[error("{path}: {error}")]
    Io { path: String, error: std::io::Error },
}

fn io(path: &Path) -> impl Fn(std::io::Error) -> ResultsError + '_ {
    move |error| ResultsError::Io {
        path: path.display().to_string(),
        error,
    }
}

/// One CSV line (with its newline) of `cells`, quoted where needed.
pub fn csv_line(cells: &[String]) -> String {
    let mut w = csv::WriterBuilder::new().from_writer(Vec::new());
    // Writing to memory cannot fail; a failure would only drop the row's quoting.
    let _ = w.write_record(cells);
    let bytes = w.into_inner().unwrap_or_default();
    String::from_utf8_lossy(&bytes).into_owned()
}

/// An open results file: the header checked, finished rows read, appends whole lines.
pub struct ResultsFile {
    file: std::fs::File,
    path: std::path::PathBuf,
    /// Finished rows by case index (the CSV records).
    pub rows: BTreeMap<usize, Vec<String>>,
}

impl ResultsFile {
    /// Open (or create) `path` with this header; an incomplete last line is cut off.
    pub fn open(path: &Path, header: &[String]) -> Result<ResultsFile, ResultsError> {
        let mut file = std::fs::OpenOptions::new()
            .read(true)
            .append(true)
            .create(true)
            .open(path)
            .map_err(io(path))?;
        let mut bytes = Vec::new();
        file.read_to_end(&mut bytes).map_err(io(path))?;
        let keep = bytes.iter().rposition(|b| *b == b'\n').map_or(0, |i| i + 1);
        if keep < bytes.len() {
            file.set_len(keep as u64).map_err(io(path))?;
            file.seek(std::io::SeekFrom::End(0)).map_err(io(path))?;
            bytes.truncate(keep);
        }
        let header_line = csv_line(header);
        let rows = if bytes.is_empty() {
            file.write_all(header_line.as_bytes()).map_err(io(path))?;
            file.flush().map_err(io(path))?;
            BTreeMap::new()
        } else {
            read_rows(&bytes, header, path)?
        };
        Ok(ResultsFile {
            file,
            path: path.to_path_buf(),
            rows,
        })
    }

    /// Append one row as a whole line and flush it.
    pub fn append(&mut self, cells: &[String]) -> Result<(), ResultsError> {
        let line = csv_line(cells);
        self.file
            .write_all(line.as_bytes())
            .map_err(io(&self.path))?;
        self.file.flush().map_err(io(&self.path))?;
        self.file.sync_data().map_err(io(&self.path))
    }
}

/// The rows of a results file with this header, by case index (the first column).
pub fn read_rows(
    bytes: &[u8],
    header: &[String],
    path: &Path,
) -> Result<BTreeMap<usize, Vec<String>>, ResultsError> {
    let bad = |message: String| ResultsError::Invalid {
        path: path.display().to_string(),
        message,
    };
    let mut r = csv::ReaderBuilder::new()
        .has_headers(true)
        .from_reader(bytes);
    let found: Vec<String> = r
        .headers()
        .map_err(|e| bad(e.to_string()))?
        .iter()
        .map(str::to_string)
        .collect();
    if found != header {
        return Err(bad(format!(
            "its columns ({}) are not this sweep's ({}): the folder holds another sweep's results; use another --out",
            found.join(","),
            header.join(",")
        )));
    }
    let mut rows = BTreeMap::new();
    for (i, rec) in r.records().enumerate() {
        let rec = rec.map_err(|e| bad(format!("row {}: {e}", i + 2)))?;
        let cells: Vec<String> = rec.iter().map(str::to_string).collect();
        let case = cells[0].parse::<usize>().map_err(|_| {
            bad(format!(
                "row {}: case `{}` is not an index",
                i + 2,
                cells[0]
            ))
        })?;
        rows.entry(case).or_insert(cells);
    }
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_incomplete_last_line_is_dropped_and_rows_are_kept() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("results.csv");
        let header: Vec<String> = ["case", "status", "reason"].map(String::from).to_vec();
        {
            let mut f = ResultsFile::open(&path, &header).unwrap();
            f.append(&[
                "0".into(),
                "converged".into(),
                "a, \"quoted\" reason".into(),
            ])
            .unwrap();
        }
        let mut text = std::fs::read_to_string(&path).unwrap();
        text.push_str("1,conv");
        std::fs::write(&path, &text).unwrap();
        let mut f = ResultsFile::open(&path, &header).unwrap();
        assert_eq!(f.rows.len(), 1);
        assert_eq!(f.rows[&0][2], "a, \"quoted\" reason");
        f.append(&["1".into(), "failed".into(), "x".into()])
            .unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert_eq!(text.lines().count(), 3, "{text}");
        assert!(text.ends_with("1,failed,x\n"), "{text}");
        let other: Vec<String> = ["case", "status"].map(String::from).to_vec();
        assert!(ResultsFile::open(&path, &other).is_err());
    }
}
