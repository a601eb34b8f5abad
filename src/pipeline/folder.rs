//! The output folder, written as a whole: [`super::run_pipeline`] writes into a staging
//! folder beside the output folder (`.<name>.flexslew-run-<pid>-<random>.tmp`) and renames it
//! into place only when every file is written. A run that fails or is stopped removes its
//! staging folder and leaves an existing output folder as it was; a successful run replaces
//! the previous output folder as a whole (the old one is removed), so a folder never mixes
//! two runs.
//!
//! An existing output folder is replaced only if it holds nothing but files flexslew writes
//! (a previous run's folder, or the files of the stage subcommands); any other entry is an
//! error before the run starts, so a mistyped `--out` never deletes someone's files.

use super::PipelineError;
use std::ffi::OsStr;
use std::path::{Path, PathBuf};

/// A staging folder for an output folder; removed on drop unless committed (the
/// `TempDir`'s own drop).
#[derive(Debug)]
pub(super) struct Staging {
    /// The staging folder (`None` once committed).
    dir: Option<tempfile::TempDir>,
    out: PathBuf,
}

fn folder_error(path: &Path, message: impl Into<String>) -> PipelineError {
    PipelineError::OutputFolder {
        path: path.display().to_string(),
        message: message.into(),
    }
}

/// Names of the files flexslew writes into an output folder (the run's, the report's and
/// the stage subcommands'); an existing folder holding anything else is not replaced.
fn is_flexslew_file(name: &str) -> bool {
    let ext = |e: &str| name.ends_with(e);
    name.starts_with(".flexslew-") && ext(".tmp")
        || super::outputs::FILES.contains(&name)
        || matches!(
            name,
            "report.html" | "decision.json" | "simulation.csv" | "commands.csv"
        )
        || name.starts_with("testbed_") && (ext(".csv") || ext(".json"))
        || name.starts_with("nodes_") && ext(".csv")
        || name.starts_with("commands_") && ext(".csv")
}

/// The first entry of `dir` (recursing into `figures/`) that flexslew does not write.
fn foreign_entry(dir: &Path) -> Result<Option<PathBuf>, PipelineError> {
    let entries = std::fs::read_dir(dir).map_err(|e| folder_error(dir, e.to_string()))?;
    for entry in entries {
        let entry = entry.map_err(|e| folder_error(dir, e.to_string()))?;
        let name = entry.file_name();
        let name = name.to_string_lossy();
        let kind = entry
            .file_type()
            .map_err(|e| folder_error(&entry.path(), e.to_string()))?;
        let ours = if kind.is_dir() {
            name == "figures" && figures_only(&entry.path())?
        } else {
            kind.is_file() && is_flexslew_file(&name)
        };
        if !ours {
            return Ok(Some(entry.path()));
        }
    }
    Ok(None)
}

/// `figures/` holds only the report's PNG and SVG files.
fn figures_only(dir: &Path) -> Result<bool, PipelineError> {
    let entries = std::fs::read_dir(dir).map_err(|e| folder_error(dir, e.to_string()))?;
    for entry in entries {
        let entry = entry.map_err(|e| folder_error(dir, e.to_string()))?;
        let name = entry.file_name();
        let name = name.to_string_lossy();
        let file = entry.file_type().is_ok_and(|t| t.is_file());
        let known = name.ends_with(".png")
            || name.ends_with(".svg")
            || name.starts_with(".flexslew-") && name.ends_with(".tmp");
        if !(file && known) {
            return Ok(false);
        }
    }
    Ok(true)
}

/// Whether process `pid` has ended (known on systems with `/proc`; elsewhere: never).
fn process_ended(pid: u32) -> bool {
    Path::new("/proc/self").exists() && !Path::new(&format!("/proc/{pid}")).exists()
}

impl Staging {
    /// Check `out` and create its staging folder. `out` must name a folder (not `.`, `..` or
    /// `/`), be absent or a folder of flexslew's files, and its parent must be writable.
    pub(super) fn new(out: &Path) -> Result<Staging, PipelineError> {
        // A symbolic link to a folder: the folder it points to is replaced.
        let out = if out.is_symlink() {
            std::fs::canonicalize(out).map_err(|e| folder_error(out, e.to_string()))?
        } else {
            out.to_path_buf()
        };
        let name =
            match out.file_name() {
                Some(n) => n,
                None => return Err(folder_error(
                    &out,
                    "name the output folder itself (it is replaced as a whole), e.g. flexslew-out",
                )),
            };
        match std::fs::symlink_metadata(&out) {
            Ok(m) if !m.is_dir() => {
                return Err(folder_error(
                    &out,
                    "exists and is not a folder; give a folder for the run's files",
                ))
            }
            Ok(_) => {
                if let Some(foreign) = foreign_entry(&out)? {
                    return Err(folder_error(
                        &out,
                        format!(
                            "holds {}, which flexslew does not write; a run replaces its output folder as a whole, so give a new or empty folder, or an earlier run's",
                            foreign.display()
                        ),
                    ));
                }
            }
            Err(_) => {
                // Absent: it is created where no ancestor is a file.
                if let Some(file) = out.ancestors().skip(1).find(|a| a.is_file()) {
                    return Err(folder_error(
                        &out,
                        format!(
                            "{} is a file, so the folder cannot be created",
                            file.display()
                        ),
                    ));
                }
            }
        }
        let parent = match out.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        std::fs::create_dir_all(&parent).map_err(|e| {
            folder_error(
                &parent,
                format!("cannot create the output's parent folder: {e}"),
            )
        })?;
        let dir = tempfile::Builder::new()
            .prefix(&staging_prefix(name, "run"))
            .suffix(".tmp")
            .tempdir_in(&parent)
            .map_err(|e| {
                folder_error(
                    &parent,
                    format!("cannot create the staging folder beside the output folder (is the folder writable?): {e}"),
                )
            })?;
        Ok(Staging {
            dir: Some(dir),
            out,
        })
    }

    /// The staging folder, where the run writes.
    pub(super) fn path(&self) -> &Path {
        self.dir.as_ref().map_or(&self.out, |d| d.path())
    }

    /// The output folder.
    pub(super) fn out(&self) -> &Path {
        &self.out
    }

    /// Rename the staging folder into place, replacing (and removing) an earlier output
    /// folder; then remove staging folders of this output left by runs that were killed.
    pub(super) fn commit(&mut self) -> Result<(), PipelineError> {
        let Some(dir) = self.dir.take() else {
            return Ok(());
        };
        let staged = dir.keep();
        let out = &self.out;
        let name = out.file_name().unwrap_or(OsStr::new("out"));
        let parent = staged.parent().unwrap_or(Path::new(".")).to_path_buf();
        // The earlier folder moves aside under the staging folder's name with `old` for
        // `run`, the staging folder takes its place, then the earlier one is removed.
        let old = if out.exists() {
            let staged_name = staged.file_name().unwrap_or_default().to_string_lossy();
            let old = parent.join(staged_name.replacen(".flexslew-run-", ".flexslew-old-", 1));
            if let Err(e) = std::fs::rename(out, &old) {
                let _ = std::fs::remove_dir_all(&staged);
                return Err(folder_error(
                    out,
                    format!("cannot move the earlier output folder aside: {e}"),
                ));
            }
            Some(old)
        } else {
            None
        };
        if let Err(e) = std::fs::rename(&staged, out) {
            if let Some(old) = &old {
                let _ = std::fs::rename(old, out);
            }
            let _ = std::fs::remove_dir_all(&staged);
            return Err(folder_error(
                out,
                format!("cannot rename the staging folder into place: {e}"),
            ));
        }
        if let Some(old) = old {
            let _ = std::fs::remove_dir_all(old);
        }
        remove_stale(&parent, name);
        Ok(())
    }
}

/// `.<name>.flexslew-<kind>-<pid>-`: the prefix of staging (`run`) and replaced (`old`)
/// folders of output folder `name`.
fn staging_prefix(name: &OsStr, kind: &str) -> String {
    format!(
        ".{}.flexslew-{kind}-{}-",
        name.to_string_lossy(),
        std::process::id()
    )
}

/// Remove `.<name>.flexslew-{run,old}-<pid>-*.tmp` folders in `parent` whose process has
/// ended (a run killed before it could clean up).
fn remove_stale(parent: &Path, name: &OsStr) {
    let Ok(entries) = std::fs::read_dir(parent) else {
        return;
    };
    let own = std::process::id();
    for entry in entries.flatten() {
        let file_name = entry.file_name();
        let file_name = file_name.to_string_lossy();
        let Some(rest) = file_name
            .strip_prefix(&format!(".{}.flexslew-", name.to_string_lossy()))
            .and_then(|r| r.strip_prefix("run-").or_else(|| r.strip_prefix("old-")))
        else {
            continue;
        };
        let pid = rest.split('-').next().and_then(|p| p.parse::<u32>().ok());
        if let Some(pid) = pid {
            if pid != own && file_name.ends_with(".tmp") && process_ended(pid) {
                let _ = std::fs::remove_dir_all(entry.path());
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn commit_replaces_an_earlier_folder_as_a_whole() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("out");
        std::fs::create_dir(&out).unwrap();
        std::fs::write(out.join("summary.json"), "old").unwrap();
        std::fs::write(out.join("report.html"), "old").unwrap();
        let mut s = Staging::new(&out).unwrap();
        std::fs::write(s.path().join("trajectory.csv"), "new").unwrap();
        // Before the commit the earlier folder is untouched.
        assert_eq!(
            std::fs::read_to_string(out.join("summary.json")).unwrap(),
            "old"
        );
        s.commit().unwrap();
        let names: Vec<_> = std::fs::read_dir(&out)
            .unwrap()
            .map(|e| e.unwrap().file_name().into_string().unwrap())
            .collect();
        assert_eq!(names, ["trajectory.csv"]);
        assert_eq!(
            std::fs::read_dir(dir.path()).unwrap().count(),
            1,
            "only out/"
        );
    }

    #[test]
    fn a_dropped_staging_folder_is_removed_and_the_output_kept() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("out");
        std::fs::create_dir(&out).unwrap();
        std::fs::write(out.join("summary.json"), "old").unwrap();
        let s = Staging::new(&out).unwrap();
        std::fs::write(s.path().join("trajectory.csv"), "new").unwrap();
        drop(s);
        assert_eq!(
            std::fs::read_dir(dir.path()).unwrap().count(),
            1,
            "only out/"
        );
        assert_eq!(std::fs::read_dir(&out).unwrap().count(), 1);
    }

    #[test]
    fn foreign_folders_files_and_dots_are_refused() {
        let dir = tempfile::tempdir().unwrap();
        let mine = dir.path().join("mine");
        std::fs::create_dir(&mine).unwrap();
        std::fs::write(mine.join("thesis.tex"), "x").unwrap();
        let e = Staging::new(&mine).unwrap_err().to_string();
        assert!(e.contains("thesis.tex"), "{e}");
        let file = dir.path().join("file");
        std::fs::write(&file, "x").unwrap();
        let e = Staging::new(&file).unwrap_err().to_string();
        assert!(e.contains("not a folder"), "{e}");
        for p in [".", "..", "/"] {
            assert!(Staging::new(Path::new(p)).is_err(), "{p}");
        }
        // Nothing was created for the refused ones.
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 2);
    }

    #[test]
    fn stale_staging_folders_of_ended_processes_are_removed() {
        if !Path::new("/proc/self").exists() {
            return;
        }
        let dir = tempfile::tempdir().unwrap();
        // No process has a pid this large (above Linux's maximum, 2^22).
        let stale = dir.path().join(".out.flexslew-run-99999999-abc.tmp");
        std::fs::create_dir(&stale).unwrap();
        let mut s = Staging::new(&dir.path().join("out")).unwrap();
        s.commit().unwrap();
        assert!(!stale.exists());
        assert!(dir.path().join("out").is_dir());
    }
}
