//! Files in and out: reading text files with a bounded size, CSV tables of timed rows
//! (header by name, CRLF or LF, optional UTF-8 BOM, extra and reordered columns), atomic
//! writes (temporary file in the same folder, then rename), the one check every numeric
//! output passes before it is written, and compact numbers for messages.

use std::io::Write;
use std::path::Path;

/// The largest input file read, bytes.
pub const MAX_INPUT_BYTES: u64 = 1 << 30;
/// The longest time span accepted anywhere (a time in a file, a duration from a flag), s.
pub const MAX_DURATION_S: f64 = 3600.0;
/// The most samples or steps of any time grid built from a flag or a file (a testbed run's
/// control periods, a simulation's steps, a command file's rows), so that no input makes
/// the program allocate without bound.
pub const MAX_SAMPLES: usize = 1_000_000;

/// A file that could not be read or written: its path, what was tried and the system's
/// reason (said once).
#[derive(Debug, thiserror::Error)]
#[error("cannot {action} {path}: {error}")]
pub struct FileError {
    /// "read", "write", "list", …
    pub action: &'static str,
    pub path: String,
    pub error: std::io::Error,
}

impl FileError {
    pub fn new(action: &'static str, path: &Path, error: std::io::Error) -> FileError {
        FileError {
            action,
            path: path.display().to_string(),
            error,
        }
    }
}

/// The text of a file of at most [`MAX_INPUT_BYTES`].
pub fn read_text(path: &Path) -> Result<String, FileError> {
    let err = |e| FileError::new("read", path, e);
    let len = std::fs::metadata(path).map_err(err)?.len();
    if len > MAX_INPUT_BYTES {
        return Err(err(std::io::Error::other(format!(
            "{} bytes; at most {MAX_INPUT_BYTES} bytes are read",
            len
        ))));
    }
    std::fs::read_to_string(path).map_err(err)
}

/// A number for a message: plain from 1e-4 to below 1e6, else `1.234e300`; at most 6
/// significant digits, no float noise.
pub fn fmt_num(x: f64) -> String {
    if !x.is_finite() {
        return format!("{x}");
    }
    let a = x.abs();
    if a != 0.0 && !(1e-4..1e6).contains(&a) {
        let s = format!("{x:.3e}");
        // 1.500e3 → 1.5e3
        match s.split_once('e') {
            Some((m, e)) if m.contains('.') => {
                format!("{}e{e}", m.trim_end_matches('0').trim_end_matches('.'))
            }
            _ => s,
        }
    } else {
        format!("{}", format!("{x:.5e}").parse::<f64>().unwrap_or(x))
    }
}

/// Text from the user for a message, cut to 40 characters.
pub fn fmt_text(s: &str) -> String {
    if s.chars().count() <= 40 {
        s.to_string()
    } else {
        format!("{}…", s.chars().take(39).collect::<String>())
    }
}

/// A value outside what is accepted: the field or flag, the value, the accepted range.
/// Shown as `--flag VALUE: accepted …` for a flag, `field = VALUE: accepted …` otherwise.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{field}{} {value}: accepted {accepted}", if field.starts_with("--") { "" } else { " =" })]
pub struct OutOfRange {
    pub field: String,
    pub value: String,
    pub accepted: String,
}

impl OutOfRange {
    pub fn new(field: impl Into<String>, value: f64, accepted: impl Into<String>) -> OutOfRange {
        OutOfRange {
            field: field.into(),
            value: fmt_num(value),
            accepted: accepted.into(),
        }
    }
}

/// `x` in [lo, hi] and finite, else the error naming `field` and the range (`unit` after
/// the numbers).
pub fn check_range(field: &str, x: f64, lo: f64, hi: f64, unit: &str) -> Result<f64, OutOfRange> {
    if x.is_finite() && (lo..=hi).contains(&x) {
        Ok(x)
    } else {
        Err(OutOfRange::new(
            field,
            x,
            format!("{} to {} {unit}", fmt_num(lo), fmt_num(hi))
                .trim_end()
                .to_string(),
        ))
    }
}

/// The number of samples of a grid covering `span` seconds at `rate` per second, checked
/// against [`MAX_SAMPLES`] before anything is allocated; `what` says where `span` and
/// `rate` came from.
pub fn grid_samples(what: &str, span: f64, rate: f64) -> Result<usize, OutOfRange> {
    let n = (span * rate).ceil();
    if n.is_finite() && n >= 0.0 && n <= MAX_SAMPLES as f64 {
        Ok(n as usize)
    } else {
        Err(OutOfRange {
            field: format!("{what} (samples)"),
            value: fmt_num(n),
            accepted: format!("at most {MAX_SAMPLES} samples"),
        })
    }
}

/// What a column holds, and the magnitudes accepted for it (in inputs and outputs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quantity {
    /// s, from 0 to [`MAX_DURATION_S`].
    Time,
    /// rad.
    Angle,
    /// rad/s.
    Rate,
    /// rad/s².
    Acceleration,
    /// N·m.
    Torque,
    /// m.
    Length,
    /// J.
    Energy,
}

impl Quantity {
    /// The largest magnitude accepted and the unit.
    pub fn limit(self) -> (f64, &'static str) {
        match self {
            Quantity::Time => (MAX_DURATION_S, "s"),
            Quantity::Angle => (1e3, "rad"),
            Quantity::Rate => (1e5, "rad/s"),
            Quantity::Acceleration => (1e8, "rad/s²"),
            Quantity::Torque => (1e6, "N·m"),
            Quantity::Length => (1e3, "m"),
            Quantity::Energy => (1e9, "J"),
        }
    }

    /// Why `x` is not accepted, or `None`.
    pub fn reject(self, x: f64) -> Option<String> {
        let (max, unit) = self.limit();
        if !x.is_finite() {
            Some(format!("{x} is not finite (NaN or inf)"))
        } else if self == Quantity::Time && !(0.0..=max).contains(&x) {
            Some(format!(
                "time {} s is outside 0 to {} s (times count from the start of the motion)",
                fmt_num(x),
                fmt_num(max)
            ))
        } else if x.abs() > max {
            Some(format!(
                "{} {unit} is beyond the accepted ±{} {unit}",
                fmt_num(x),
                fmt_num(max)
            ))
        } else {
            None
        }
    }
}

/// A numeric output that must not be written: where it is and what is wrong.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{what}: row {row}, column `{column}`: {problem}")]
pub struct BadOutput {
    /// The output (and the stage that made it).
    pub what: String,
    /// 1-based data row.
    pub row: usize,
    pub column: String,
    pub problem: String,
}

impl From<BadOutput> for std::io::Error {
    fn from(e: BadOutput) -> Self {
        std::io::Error::new(std::io::ErrorKind::InvalidData, e)
    }
}

/// The check every numeric output passes before it is written: each value finite and
/// within its column's [`Quantity::limit`]. `rows` yields one slice per row, in the order
/// of `columns`.
pub fn check_rows<'a>(
    what: &str,
    columns: &[(&str, Quantity)],
    rows: impl IntoIterator<Item = &'a [f64]>,
) -> Result<(), BadOutput> {
    for (i, row) in rows.into_iter().enumerate() {
        for (&x, &(name, q)) in row.iter().zip(columns) {
            if let Some(problem) = q.reject(x) {
                return Err(BadOutput {
                    what: what.into(),
                    row: i + 1,
                    column: name.into(),
                    problem,
                });
            }
        }
    }
    Ok(())
}

/// The check of [`check_rows`] for named single values (figures of a JSON result): each
/// finite (the JSON writer would turn NaN into `null` without a word).
pub fn check_named(what: &str, values: &[(&str, f64)]) -> Result<(), BadOutput> {
    match values.iter().find(|(_, x)| !x.is_finite()) {
        Some((name, x)) => Err(BadOutput {
            what: what.into(),
            row: 1,
            column: (*name).into(),
            problem: format!("{x} is not finite (NaN or inf)"),
        }),
        None => Ok(()),
    }
}

/// CSV text of numeric rows under a header, checked by [`check_rows`] first.
pub fn numeric_csv<'a>(
    what: &str,
    columns: &[(&str, Quantity)],
    rows: impl IntoIterator<Item = &'a [f64]> + Clone,
) -> Result<String, BadOutput> {
    use std::fmt::Write as _;
    check_rows(what, columns, rows.clone())?;
    let mut out = columns.iter().map(|c| c.0).collect::<Vec<_>>().join(",");
    out.push('\n');
    for row in rows {
        for (k, x) in row.iter().enumerate() {
            if k > 0 {
                out.push(',');
            }
            let _ = write!(out, "{x:?}");
        }
        out.push('\n');
    }
    Ok(out)
}

/// [`numeric_csv`] written atomically to `path`.
pub fn write_numeric_csv<'a>(
    path: &Path,
    columns: &[(&str, Quantity)],
    rows: impl IntoIterator<Item = &'a [f64]> + Clone,
) -> std::io::Result<()> {
    let text = numeric_csv(&path.display().to_string(), columns, rows)?;
    write_atomic(path, text.as_bytes())
}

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
/// `nodes_<name>.csv`), after the check of every output ([`check_rows`]). Frames are
/// assumed to have the first frame's node count.
pub fn node_frames_csv(times: &[f64], positions: &[Vec<[f64; 2]>]) -> Result<String, BadOutput> {
    use std::fmt::Write as _;
    check_rows("node positions", &[("t", Quantity::Time)], times.chunks(1))?;
    for (i, frame) in positions.iter().enumerate() {
        let flat: Vec<f64> = frame.iter().flatten().copied().collect();
        check_rows(
            "node positions",
            &[("x, y", Quantity::Length); 1],
            flat.chunks(1),
        )
        .map_err(|e| BadOutput { row: i + 1, ..e })?;
    }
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
    Ok(out)
}

/// A rejected row of a CSV file: where, and what is wrong.
#[derive(Debug, Clone, PartialEq)]
pub struct RowError {
    /// 1-based line of the file.
    pub line: u64,
    pub message: String,
    /// The file could not be read as the expected columns of numbers at all (as opposed to
    /// numbers out of order or out of range).
    pub parse: bool,
}

/// CSV text without a leading UTF-8 byte-order mark.
pub fn strip_bom(text: &str) -> &str {
    text.strip_prefix('\u{feff}').unwrap_or(text)
}

/// Why a header lacks `column`: the header's fields, and a note when the file seems to be
/// separated by something other than commas.
pub fn missing_column(header: &csv::StringRecord, column: &str) -> String {
    let fields: Vec<&str> = header.iter().collect();
    let mut m = format!(
        "no column `{column}`; the header has: {}",
        fmt_text(&fields.join(","))
    );
    if fields.len() == 1 {
        if let Some(sep) = [';', '\t', ' ', '|']
            .iter()
            .find(|c| fields[0].contains(**c))
        {
            let shown = match sep {
                '\t' => "a tab".to_string(),
                ' ' => "spaces".to_string(),
                c => format!("`{c}`"),
            };
            m.push_str(&format!(
                " (the fields seem separated by {shown}; columns must be separated by commas)"
            ));
        }
    }
    m
}

/// A CSV reader of `text` (BOM stripped, fields trimmed, CRLF or LF).
pub fn csv_reader(text: &str) -> csv::Reader<&[u8]> {
    csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_reader(strip_bom(text).as_bytes())
}

/// 1-based line numbers of byte offsets, counted forward (offsets must not decrease).
struct LineCounter<'a> {
    bytes: &'a [u8],
    at: usize,
    line: u64,
}

impl<'a> LineCounter<'a> {
    fn new(text: &'a str) -> Self {
        LineCounter {
            bytes: text.as_bytes(),
            at: 0,
            line: 1,
        }
    }

    /// The line of the record starting at `byte` (the reader's offset can be that of line
    /// breaks before the record: after CRLF, or blank lines).
    fn line_at(&mut self, byte: u64) -> u64 {
        let mut end = (byte as usize).min(self.bytes.len());
        while matches!(self.bytes.get(end), Some(b'\r' | b'\n')) {
            end += 1;
        }
        if end > self.at {
            self.line += self.bytes[self.at..end]
                .iter()
                .filter(|&&b| b == b'\n')
                .count() as u64;
            self.at = end;
        }
        self.line
    }
}

/// Rows of `T` from CSV text whose header names the columns (other columns are ignored,
/// any order), every value finite and within its [`Quantity::limit`], the times (the
/// first column of `columns`) from 0 s and strictly increasing. `columns` names the
/// fields of `T` that `values` returns, in that order. Each file type wraps the
/// [`RowError`] in its own error with its path.
pub fn read_timed_rows<T: serde::de::DeserializeOwned, const N: usize>(
    text: &str,
    columns: &[(&str, Quantity); N],
    values: impl Fn(&T) -> [f64; N],
) -> Result<Vec<T>, RowError> {
    let mut r = csv_reader(text);
    let header = r
        .headers()
        .map_err(|e| RowError {
            line: 1,
            message: e.to_string(),
            parse: true,
        })?
        .clone();
    let mut index = [0usize; N];
    for (k, (name, _)) in columns.iter().enumerate() {
        index[k] = header
            .iter()
            .position(|h| h == *name)
            .ok_or_else(|| RowError {
                line: 1,
                message: missing_column(&header, name),
                parse: true,
            })?;
    }
    let mut rows: Vec<T> = Vec::new();
    let mut lines = LineCounter::new(strip_bom(text));
    let mut prev_t = f64::NEG_INFINITY;
    let mut rec = csv::StringRecord::new();
    loop {
        let more = r.read_record(&mut rec).map_err(|e| RowError {
            line: e
                .position()
                .map_or(rows.len() as u64 + 2, |p| lines.line_at(p.byte())),
            message: match e.kind() {
                csv::ErrorKind::UnequalLengths {
                    len, expected_len, ..
                } => {
                    format!("{len} fields, the header has {expected_len}")
                }
                _ => e.to_string(),
            },
            parse: true,
        })?;
        if !more {
            break;
        }
        let line = rec
            .position()
            .map_or(rows.len() as u64 + 2, |p| lines.line_at(p.byte()));
        let row = rec.deserialize::<T>(Some(&header)).map_err(|e| {
            let field = match e.kind() {
                csv::ErrorKind::Deserialize { err, .. } => err.field(),
                _ => None,
            };
            let message = match field {
                Some(f) => {
                    let f = f as usize;
                    format!(
                        "column {} (`{}`): `{}` is not a number",
                        f + 1,
                        header.get(f).unwrap_or("?"),
                        fmt_text(rec.get(f).unwrap_or(""))
                    )
                }
                None => e.to_string(),
            };
            RowError {
                line,
                message,
                parse: true,
            }
        })?;
        let v = values(&row);
        for k in 0..N {
            if let Some(problem) = columns[k].1.reject(v[k]) {
                return Err(RowError {
                    line,
                    message: format!("column {} (`{}`): {problem}", index[k] + 1, columns[k].0),
                    parse: false,
                });
            }
        }
        if v[0] <= prev_t {
            return Err(RowError {
                line,
                message: format!(
                    "time {} s is not after the previous row's {} s (times must increase)",
                    fmt_num(v[0]),
                    fmt_num(prev_t)
                ),
                parse: false,
            });
        }
        prev_t = v[0];
        rows.push(row);
        if rows.len() > MAX_SAMPLES {
            return Err(RowError {
                line,
                message: format!("more than {MAX_SAMPLES} rows"),
                parse: false,
            });
        }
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

    #[derive(serde::Deserialize, Debug, PartialEq)]
    struct Row {
        t: f64,
        a: f64,
    }

    const COLS: [(&str, Quantity); 2] = [("t", Quantity::Time), ("a", Quantity::Angle)];

    fn read(text: &str) -> Result<Vec<Row>, RowError> {
        read_timed_rows(text, &COLS, |r: &Row| [r.t, r.a])
    }

    #[test]
    fn valid_variants_read_alike() {
        let want = vec![Row { t: 0.0, a: 1.5 }, Row { t: 0.5, a: -2.0 }];
        for text in [
            "t,a\n0,1.5\n0.5,-2\n",
            "t,a\r\n0,1.5\r\n0.5,-2\r\n",
            "\u{feff}t,a\n0,1.5\n0.5,-2\n",
            "a,t\n1.5,0\n-2,0.5\n",
            "x,t,y,a\nfoo,0,1,1.5\nbar,0.5,2,-2\n",
            "t , a\n 0 , 1.5\n\n0.5,-2",
        ] {
            assert_eq!(read(text).unwrap(), want, "{text:?}");
        }
    }

    #[test]
    fn bad_rows_name_line_column_and_value() {
        for (text, line, want) in [
            (
                "t,a\n0,1\n1,zero\n",
                3,
                "column 2 (`a`): `zero` is not a number",
            ),
            ("x,t,a\nq,0,1\nq,1,2,3\n", 3, "4 fields, the header has 3"),
            ("t,a\r\n0,1\r\n0,2\r\n", 3, "not after the previous"),
            ("t,a\r\n0,1\r\n\r\n1,x\r\n", 4, "`x` is not a number"),
            ("\u{feff}t,a\n0,1\n1,x\n", 3, "`x` is not a number"),
            ("t,a\n-1,1\n", 2, "time -1 s is outside 0 to 3600 s"),
            (
                "t,a\n0,1e300\n",
                2,
                "column 2 (`a`): 1e300 rad is beyond the accepted ±1000 rad",
            ),
            ("t,a\n0,NaN\n", 2, "not finite"),
            ("t;a\n0;1\n", 1, "separated by `;`"),
            ("t\ta\n0\t1\n", 1, "separated by a tab"),
            ("t,b\n0,1\n", 1, "no column `a`; the header has: t,b"),
        ] {
            let e = read(text).unwrap_err();
            assert_eq!(e.line, line, "{text:?}: {e:?}");
            assert!(e.message.contains(want), "{text:?}: {}", e.message);
        }
    }

    #[test]
    fn numbers_in_messages_are_compact() {
        assert_eq!(fmt_num(1e300), "1e300");
        assert_eq!(fmt_num(-1.23456789e-9), "-1.235e-9");
        assert_eq!(fmt_num(0.1 + 0.2), "0.3");
        assert_eq!(fmt_num(2.0), "2");
        assert_eq!(fmt_num(1e6), "1e6");
        assert_eq!(fmt_text(&"9".repeat(300)).chars().count(), 40);
        let e = check_range("--settle", 1e300, 0.0, 60.0, "s").unwrap_err();
        assert_eq!(e.to_string(), "--settle 1e300: accepted 0 to 60 s");
        let e = check_range("settle_time", -1.0, 0.0, 60.0, "s").unwrap_err();
        assert_eq!(e.to_string(), "settle_time = -1: accepted 0 to 60 s");
    }

    #[test]
    fn sizes_are_bounded_before_allocation() {
        assert_eq!(grid_samples("x", 2.0, 1000.0).unwrap(), 2000);
        let e = grid_samples("run", 1e6, 1000.0).unwrap_err();
        assert!(e.to_string().contains("at most 1000000 samples"), "{e}");
        assert!(grid_samples("run", f64::INFINITY, 1.0).is_err());
    }

    #[test]
    fn outputs_are_checked_before_writing() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("o.csv");
        let rows = [[0.0, 1.0], [0.001, f64::NEG_INFINITY]];
        let e = write_numeric_csv(&p, &COLS, rows.iter().map(|r| &r[..])).unwrap_err();
        assert_eq!(e.kind(), std::io::ErrorKind::InvalidData);
        assert!(
            e.to_string()
                .contains("row 2, column `a`: -inf is not finite"),
            "{e}"
        );
        assert!(!p.exists(), "nothing written");
        let e = node_frames_csv(&[0.0], &[vec![[0.0, 1.0], [f64::NAN, 0.0]]]).unwrap_err();
        assert!(e.to_string().contains("NaN"), "{e}");
    }

    #[test]
    fn file_errors_say_the_reason_once() {
        let e = read_text(Path::new("/nonexistent/x.csv")).unwrap_err();
        let s = e.to_string();
        assert!(s.starts_with("cannot read /nonexistent/x.csv: "), "{s}");
        assert_eq!(s.matches("os error").count(), 1, "{s}");
        assert!(std::error::Error::source(&e).is_none());
    }
}
