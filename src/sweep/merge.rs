//! `flexslew sweep merge`: the folders of a sweep's shards (the same spec) into one.

use super::results::{csv_line, read_rows};
use super::spec::Spec;
use super::SweepError;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The outcome of [`merge`].
#[derive(Debug, Clone, PartialEq)]
pub struct MergeSummary {
    /// Cases in the spec.
    pub total: usize,
    /// Rows written (one per case found).
    pub rows: usize,
    /// Cases found in more than one folder (the first folder's row is kept).
    pub duplicates: usize,
    /// Cases in no folder.
    pub missing: usize,
    pub results: PathBuf,
    pub figure: Option<PathBuf>,
}

fn read(path: &Path) -> Result<Vec<u8>, SweepError> {
    std::fs::read(path).map_err(|error| SweepError::Io {
        what: "cannot read",
        path: path.display().to_string(),
        error,
    })
}

/// Merge the `results.csv` of `dirs` (each with the same `spec.toml`) into `out`
/// (`results.csv` sorted by case, `spec.toml`, and the figure with the `plot` feature).
pub fn merge(dirs: &[PathBuf], out: &Path) -> Result<MergeSummary, SweepError> {
    let Some(first) = dirs.first() else {
        return Err(SweepError::Invalid(
            "merge: give the sweep folders to merge".into(),
        ));
    };
    let spec_text = String::from_utf8_lossy(&read(&first.join("spec.toml"))?).into_owned();
    let spec_path = first.join("spec.toml");
    let spec = Spec::parse(&spec_text, &spec_path.display().to_string(), first)?;
    let header = super::header(&spec);
    let mut rows: BTreeMap<usize, Vec<String>> = BTreeMap::new();
    let mut duplicates = 0;
    for dir in dirs {
        let text = String::from_utf8_lossy(&read(&dir.join("spec.toml"))?).into_owned();
        if text != spec_text {
            return Err(SweepError::Invalid(format!(
                "{} was made by another spec than {} (their spec.toml differ)",
                dir.display(),
                first.display()
            )));
        }
        let path = dir.join("results.csv");
        let bytes = read(&path)?;
        // A shard still running (or killed) may end in half a line: it is not a row.
        let keep = bytes.iter().rposition(|b| *b == b'\n').map_or(0, |i| i + 1);
        for (case, cells) in read_rows(&bytes[..keep], &header, &path)? {
            if case >= spec.case_count() {
                return Err(SweepError::Invalid(format!(
                    "{}: case {case} is not in the spec ({} cases)",
                    path.display(),
                    spec.case_count()
                )));
            }
            match rows.entry(case) {
                std::collections::btree_map::Entry::Occupied(_) => duplicates += 1,
                std::collections::btree_map::Entry::Vacant(v) => {
                    v.insert(cells);
                }
            }
        }
    }
    std::fs::create_dir_all(out).map_err(|error| SweepError::Io {
        what: "cannot create output folder",
        path: out.display().to_string(),
        error,
    })?;
    let mut text = csv_line(&header);
    for cells in rows.values() {
        text.push_str(&csv_line(cells));
    }
    let results = out.join("results.csv");
    for (path, bytes) in [
        (&results, text.as_bytes()),
        (&out.join("spec.toml"), spec_text.as_bytes()),
    ] {
        crate::io::write_atomic(path, bytes).map_err(|error| SweepError::Io {
            what: "cannot write",
            path: path.display().to_string(),
            error,
        })?;
    }
    let figure = super::draw_figure(out, &header, Some(&spec))?;
    Ok(MergeSummary {
        total: spec.case_count(),
        rows: rows.len(),
        duplicates,
        missing: spec.case_count() - rows.len(),
        results,
        figure,
    })
}
