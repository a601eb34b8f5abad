//! Design studies over many maneuvers: `flexslew sweep` (documentation: `docs/sweep.md`).
//!
//! A spec ([`spec`]) names a base robot file and the axes to vary; every case is one
//! [`crate::plan::optimize`] (and optionally testbed runs of its optimum) on the base robot
//! with the case's values set ([`overrides`]). Cases run in parallel, each on one thread;
//! each finished case is one whole line of `results.csv` ([`results`]), so an interrupted
//! sweep resumes where it stopped; a case that fails is a row with its status and reason.
//! `--shard i/N` runs the cases with index ≡ i (mod N), and [`merge()`] joins the shards.
//! folders.
//!
//! - [`spec`]: the spec file and its cases;
//! - [`overrides`]: a robot file with a case's values set;
//! - [`results`]: the results file, appended whole lines at a time;
//! - [`case`]: one case's row;
//! - [`mod@merge`]: the shards' folders into one;
//! - `figure` (feature `plot`): t_f / rigid bound over the workspace.

pub mod case;
#[cfg(feature = "plot")]
pub mod figure;
pub mod merge;
pub mod overrides;
pub mod results;
pub mod spec;

pub use case::CaseRow;
pub use merge::{merge, MergeSummary};
pub use spec::{Case, Spec, SpecError};

use overrides::OverrideError;
use results::{ResultsError, ResultsFile};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Mutex;

/// Settings of [`run_sweep`].
#[derive(Debug, Clone, PartialEq)]
pub struct SweepSettings {
    /// Run only the cases with index ≡ `shard.0` (mod `shard.1`). Default (0, 1): all.
    pub shard: (usize, usize),
    /// Cases run at once, each on one thread. Default: the machine's cores.
    pub jobs: usize,
    /// Draw `sweep_map.png` at the end (feature `plot`). Default true.
    pub figure: bool,
}

impl Default for SweepSettings {
    fn default() -> Self {
        SweepSettings {
            shard: (0, 1),
            jobs: std::thread::available_parallelism().map_or(1, |n| n.get()),
            figure: true,
        }
    }
}

/// Why a sweep could not run (one case's failure is a row, not an error).
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    #[error("{0}")]
    Spec(#[from] SpecError),
    #[error("base robot: {0}")]
    Robot(#[from] OverrideError),
    #[error("{0}")]
    Results(#[from] ResultsError),
    #[error("{what} {path}: {error}")]
    Io {
        what: &'static str,
        path: String,
        error: std::io::Error,
    },
    #[error("{0}")]
    Invalid(String),
    #[error("figure: {0}")]
    Figure(String),
}

/// What the progress callback is told.
pub enum Event<'a> {
    /// Before the first case: cases in the spec, in this shard, already in results.csv,
    /// and to run now.
    Started {
        total: usize,
        in_shard: usize,
        skipped: usize,
        pending: usize,
    },
    /// A case finished (its row is written); `done` of `pending` so far.
    Finished {
        row: &'a CaseRow,
        done: usize,
        pending: usize,
    },
}

/// The outcome of [`run_sweep`].
#[derive(Debug, Clone, PartialEq)]
pub struct SweepSummary {
    pub total: usize,
    pub in_shard: usize,
    /// Cases found finished in results.csv and skipped.
    pub skipped: usize,
    /// Cases run now and written.
    pub ran: usize,
    /// Of those, cases whose status is not converged or feasible.
    pub failed: usize,
    /// Stopped by the `stop` callback before every case ran.
    pub stopped: bool,
    pub results: PathBuf,
    /// The figure, when drawn.
    pub figure: Option<PathBuf>,
}

/// The base robot file of a spec: its text and name in messages.
pub fn base_robot(spec: &Spec) -> Result<(toml::Table, String), SweepError> {
    let (text, origin) = match &spec.robot {
        None => (
            crate::robot::file::DEFAULT_ROBOT_TOML.to_string(),
            crate::robot::file::DEFAULT_ORIGIN.to_string(),
        ),
        Some(p) => (
            crate::io::read_text(p).map_err(|e| SweepError::Io {
                what: "cannot read robot file",
                path: p.display().to_string(),
                error: e.error,
            })?,
            p.display().to_string(),
        ),
    };
    Ok((overrides::parse_base(&text, &origin)?, origin))
}

/// The header of `results.csv` for a spec.
pub fn header(spec: &Spec) -> Vec<String> {
    let mut h: Vec<String> = ["case", "start_x", "start_y", "end_x", "end_y"]
        .map(String::from)
        .to_vec();
    h.extend(spec.scalar_names().into_iter().map(String::from));
    h.push("rest".into());
    h.extend(results::RESULT_COLUMNS.map(String::from));
    for s in &spec.testbed {
        h.extend(results::TESTBED_METRICS.map(|m| format!("{s}_{m}")));
    }
    h
}

/// Run the spec's cases (this shard's, those not yet in `out/results.csv`) into `out`.
///
/// Everything that can be checked is checked before the first case: the spec (parsed
/// already), the base robot, the settings, the output folder (a folder of another spec's
/// results is refused). `on_event` is called from the worker threads; `stop` is polled
/// before each case and by the running cases' solvers (a stopped case is not written, so a
/// re-run does it again).
pub fn run_sweep(
    spec: &Spec,
    out: &Path,
    settings: &SweepSettings,
    on_event: &(dyn Fn(Event) + Sync),
    stop: &(dyn Fn() -> bool + Sync),
) -> Result<SweepSummary, SweepError> {
    let (shard, shards) = settings.shard;
    if shards == 0 || shard >= shards {
        return Err(SweepError::Invalid(format!(
            "shard {shard}/{shards}: expected i/N with 0 ≤ i < N"
        )));
    }
    if settings.jobs == 0 {
        return Err(SweepError::Invalid("jobs = 0: expected at least 1".into()));
    }
    let (base, origin) = base_robot(spec)?;
    std::fs::create_dir_all(out).map_err(|error| SweepError::Io {
        what: "cannot create output folder",
        path: out.display().to_string(),
        error,
    })?;
    let spec_copy = out.join("spec.toml");
    match std::fs::read_to_string(&spec_copy) {
        Ok(old) if old != spec.text => {
            return Err(SweepError::Invalid(format!(
            "{} holds the results of another spec ({} differs from this one); use another --out",
            out.display(),
            spec_copy.display()
        )))
        }
        Ok(_) => {}
        Err(_) => crate::io::write_atomic(&spec_copy, spec.text.as_bytes()).map_err(|error| {
            SweepError::Io {
                what: "cannot write",
                path: spec_copy.display().to_string(),
                error,
            }
        })?,
    }
    let path = out.join("results.csv");
    let header = header(spec);
    let file = ResultsFile::open(&path, &header)?;
    let total = spec.case_count();
    let in_shard: Vec<usize> = (0..total).filter(|i| i % shards == shard).collect();
    let pending: Vec<usize> = in_shard
        .iter()
        .copied()
        .filter(|i| !file.rows.contains_key(i))
        .collect();
    let skipped = in_shard.len() - pending.len();
    on_event(Event::Started {
        total,
        in_shard: in_shard.len(),
        skipped,
        pending: pending.len(),
    });
    let file = Mutex::new(file);
    let write_error: Mutex<Option<ResultsError>> = Mutex::new(None);
    let halted = AtomicBool::new(false);
    let done = AtomicUsize::new(0);
    let failed = AtomicUsize::new(0);
    let stopped = || halted.load(Ordering::Relaxed) || stop();
    // `jobs` workers take the next pending case in turn; each runs its cases in a rayon
    // pool of one thread of its own (the optimizer's parallel Hessian passes included), so
    // exactly `jobs` cases run at once, each on one core.
    let next = AtomicUsize::new(0);
    let work = || {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().ok();
        loop {
            let k = next.fetch_add(1, Ordering::Relaxed);
            if k >= pending.len() || stopped() {
                return;
            }
            let case = spec.case(pending[k]);
            let run = || case::run_case(spec, &base, &origin, case, &stopped);
            let Some(row) = (match &pool {
                Some(p) => p.install(run),
                None => run(),
            }) else {
                return;
            };
            let mut f = file.lock().unwrap_or_else(|p| p.into_inner());
            if let Err(e) = f.append(&row.cells) {
                halted.store(true, Ordering::Relaxed);
                write_error
                    .lock()
                    .unwrap_or_else(|p| p.into_inner())
                    .get_or_insert(e);
                return;
            }
            if !row.ok() {
                failed.fetch_add(1, Ordering::Relaxed);
            }
            let n = done.fetch_add(1, Ordering::Relaxed) + 1;
            drop(f);
            on_event(Event::Finished {
                row: &row,
                done: n,
                pending: pending.len(),
            });
        }
    };
    std::thread::scope(|s| {
        for _ in 0..settings.jobs.min(pending.len().max(1)) {
            s.spawn(work);
        }
    });
    if let Some(e) = write_error.into_inner().unwrap_or_else(|p| p.into_inner()) {
        return Err(e.into());
    }
    let ran = done.into_inner();
    let figure = if settings.figure {
        draw_figure(out, &header, Some(spec))?
    } else {
        None
    };
    Ok(SweepSummary {
        total,
        in_shard: in_shard.len(),
        skipped,
        ran,
        failed: failed.into_inner(),
        stopped: ran < pending.len(),
        results: path,
        figure,
    })
}

/// `out/sweep_map.png` from `out/results.csv` (None without the `plot` feature). The
/// workspace's circles come from the spec's base robot when it can be read.
pub fn draw_figure(
    out: &Path,
    header: &[String],
    spec: Option<&Spec>,
) -> Result<Option<PathBuf>, SweepError> {
    #[cfg(feature = "plot")]
    {
        let path = out.join("results.csv");
        let bytes = std::fs::read(&path).map_err(|error| SweepError::Io {
            what: "cannot read",
            path: path.display().to_string(),
            error,
        })?;
        let rows = results::read_rows(&bytes, header, &path)?;
        let reach = spec.and_then(|s| base_robot(s).ok()).and_then(|(t, o)| {
            let r = overrides::apply(&t, &o, &[]).ok()?;
            let arm = crate::plan::RigidArm::new(&r);
            Some(((arm.l1 - arm.l2).abs(), arm.l1 + arm.l2))
        });
        let png = out.join("sweep_map.png");
        figure::write_map(header, &rows, reach, &png).map_err(SweepError::Figure)?;
        Ok(Some(png))
    }
    #[cfg(not(feature = "plot"))]
    {
        let _ = (out, header, spec);
        Ok(None)
    }
}
