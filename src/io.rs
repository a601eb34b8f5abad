//! File output helpers: atomic writes (temporary file in the same folder, then rename).

use std::io::Write;
use std::path::Path;

/// Write `bytes` to `path` atomically: a temporary file beside it, then a rename, so a
/// reader never sees a half-written file.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let mut builder = tempfile::Builder::new();
    builder.prefix(".flexslew-").suffix(".tmp");
    // Output files are ordinary documents (rw-r--r--), not the temporary file's private 0600.
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        builder.permissions(std::fs::Permissions::from_mode(0o644));
    }
    let mut tmp = builder.tempfile_in(dir)?;
    tmp.write_all(bytes)?;
    tmp.as_file().sync_all()?;
    tmp.persist(path).map_err(|e| e.error)?;
    Ok(())
}

/// Node positions as CSV text, `t,x0,y0,x1,y1,...`, one row per frame (the animation's
/// `nodes_<name>.csv`). Frames are assumed to have the first frame's node count.
pub fn node_frames_csv(times: &[f64], positions: &[Vec<[f64; 2]>]) -> String {
    use std::fmt::Write as _;
    let nodes = positions.first().map_or(0, Vec::len);
    let mut out = String::from("t");
    for n in 0..nodes {
        let _ = write!(out, ",x{n},y{n}");
    }
    out.push('\n');
    for (t, frame) in times.iter().zip(positions) {
        let _ = write!(out, "{t}");
        for [x, y] in frame {
            let _ = write!(out, ",{x},{y}");
        }
        out.push('\n');
    }
    out
}

/// A rejected row of a CSV file: where, and what is wrong.
#[derive(Debug, Clone, PartialEq)]
pub struct RowError {
    /// 1-based line of the file.
    pub line: u64,
    pub message: String,
    /// The row could not be read as numbers at all (as opposed to numbers out of order or
    /// not finite).
    pub parse: bool,
}

/// Rows of `T` from CSV text whose header names the columns (other columns are ignored),
/// every value finite and the times strictly increasing. `values` lists a row's numbers,
/// its time first. Each file type wraps the [`RowError`] in its own error with its path.
pub fn read_timed_rows<T: serde::de::DeserializeOwned, const N: usize>(
    text: &str,
    values: impl Fn(&T) -> [f64; N],
) -> Result<Vec<T>, RowError> {
    let mut r = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_reader(text.as_bytes());
    let mut rows: Vec<T> = Vec::new();
    let mut prev_t = f64::NEG_INFINITY;
    for rec in r.deserialize::<T>() {
        let line = rows.len() as u64 + 2;
        let row = rec.map_err(|e| RowError {
            line: e.position().map_or(line, |p| p.line()),
            message: e.to_string(),
            parse: true,
        })?;
        let v = values(&row);
        if v.iter().any(|x| !x.is_finite()) {
            return Err(RowError {
                line,
                message: "non-finite value (NaN or inf)".into(),
                parse: false,
            });
        }
        if v[0] <= prev_t {
            return Err(RowError {
                line,
                message: format!(
                    "time {} s is not after the previous row's {} s (times must increase)",
                    v[0], prev_t
                ),
                parse: false,
            });
        }
        prev_t = v[0];
        rows.push(row);
    }
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn atomic_write_replaces_whole_file() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.csv");
        write_atomic(&p, b"first,longer\n").unwrap();
        write_atomic(&p, b"x\n").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"x\n");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let mode = std::fs::metadata(&p).unwrap().permissions().mode() & 0o777;
            assert_eq!(mode & 0o044, 0o044, "readable by others: {mode:o}");
        }
    }
}
