//! The report: the paper's figures (Figs. 3–12: optimal torques τ*(t) of Eq. 2 and angles
//! q*(t), Fig. 7's straight-line tracking of strategies A, B, C, the identified hub operator
//! of Eq. 7/8, the precompensated commands of the inverse operator and Eq. 9, and joint
//! tracking), mode shapes, the residual motion after t_f, the paper's Tables 2 and 3 beside
//! ours, a comparison with the paper's results and claims, the folder's files with their
//! columns and units, and animations of the arm, written as PNG and SVG figures and one
//! self-contained `report.html` (no network, no server, no external scripts). Strategy C
//! is reached by two routes, the identified operators (Eq. 7–9) and the servo-model
//! inverse; the page names the route wherever C appears.
//!
//! The report reads an output folder (layout of `flexslew run`) and renders whatever is
//! there: a missing or unreadable file replaces the figures that need it with a note.
//!
//! What it writes (into the output folder, or `ReportSettings::out_dir`):
//! - `figures/<name>.png` and `.svg` for `fig03_hub_torque`, `fig04_elbow_torque`,
//!   `fig05_hub_angle`, `fig06_elbow_angle`, `fig07_tip_deviation`, `fig07b_tip_paths`,
//!   `fig08_hub_identification`, `fig09_hub_precompensated`, `fig10_elbow_precompensated`,
//!   `fig11_hub_tracking_C`, `fig12_elbow_tracking_C`, `modes`, `residual_vibration`
//!   (the residual motion after t_f);
//! - `report.html`, whose arm animations (from `nodes_<name>.csv`) open at a given time
//!   with the address fragment `#t=SECONDS` (and bending factor `&f=FACTOR`) and expose
//!   the drawn state as `data-t`, `data-frame`, `data-tip-x`, `data-tip-y` on each
//!   `<svg class="arm">`; the testbed runs share one time slider (`#controls-testbed`,
//!   whose `data-t` is the shown time) and one scale.
//!
//! The figures for a README come from a real run:
//! `flexslew run --out flexslew-out` (or `flexslew report --from flexslew-out` to redraw),
//! then copy `flexslew-out/figures/{fig07_tip_deviation,fig03_hub_torque,fig11_hub_tracking_C}.png`.
//!
//! Without the `plot` feature, [`RunData`], [`summary_table`] and the node frames are
//! built, not the figures and the page ([`write_report`]).
//!
//! ```no_run
//! use flexslew::report::{write_report, ReportSettings};
//! let outcome = write_report("flexslew-out".as_ref(), &ReportSettings::default()).unwrap();
//! println!("{}", outcome.html.display());
//! ```

#[cfg(feature = "plot")]
mod compare;
mod data;
#[cfg(feature = "plot")]
mod figures;
#[cfg(feature = "plot")]
mod files;
#[cfg(feature = "plot")]
pub(crate) mod font;
#[cfg(feature = "plot")]
mod html;
mod nodes;
#[cfg(feature = "plot")]
pub(crate) mod plot;
pub mod readme;
mod summary;

pub use data::{
    perpendicular_deviation, route_label, ElbowOp, HubTf, Loaded, LogSample, Modes, RunData,
    StrategyMetrics, Summary, TestbedLog, C_ROUTES, RUN_FILES, STRATEGIES,
};
pub use nodes::{write_nodes_csv, NodeFrames};
pub use summary::{summary_table, PAPER_HUB_TF};

#[cfg(feature = "plot")]
use std::path::Path;
use std::path::PathBuf;

/// Errors of the report. Missing or malformed input files are not errors (they become
/// notes in the report); these are failures to read the folder or write the output.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    #[error(transparent)]
    File(#[from] crate::io::FileError),
    #[error("{path}, line {line}: {message}")]
    Invalid {
        path: String,
        line: usize,
        message: String,
    },
    #[error("{dir} holds none of the files of a run ({files}): nothing to report (write them with `flexslew run --out {dir}`)", files = RUN_FILES.join(", "))]
    NoRun { dir: String },
    #[error("figure {figure}: {message}")]
    Plot { figure: String, message: String },
}

/// How the report is written.
#[derive(Debug, Clone, PartialEq)]
pub struct ReportSettings {
    /// Output folder for `report.html` and `figures/`; `None` (the default): the input folder.
    pub out_dir: Option<PathBuf>,
    /// Write `figures/*.png` (default true).
    pub png: bool,
    /// PNG pixels per figure unit (default 2: 2000×1120 for a 1000×560 figure, sharp on
    /// high-density screens and in a README); 1 to 4.
    pub png_scale: u32,
    /// Write `figures/*.svg` (default true). The HTML inlines SVG either way.
    pub svg: bool,
    /// Initial factor by which the animation magnifies link bending (default 10; the page
    /// has a selector, and labels the factor).
    pub deformation_factor: f64,
    /// The robot the run used, for the robot table; `None` (the default): the embedded
    /// Sandia arm, and the page says so.
    pub robot: Option<crate::Robot>,
    /// The command line that produced the folder or the report, shown under provenance;
    /// `None` (the default): "not recorded".
    pub command_line: Option<String>,
}

impl Default for ReportSettings {
    fn default() -> Self {
        ReportSettings {
            out_dir: None,
            png: true,
            png_scale: 2,
            svg: true,
            deformation_factor: 10.0,
            robot: None,
            command_line: None,
        }
    }
}

/// One figure of the report as written.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct FigureOutcome {
    /// File stem, e.g. `fig03_hub_torque`.
    pub name: String,
    pub title: String,
    pub png: Option<PathBuf>,
    pub svg: Option<PathBuf>,
    /// Why the figure is missing (`None` if it was drawn).
    pub note: Option<String>,
}

/// What [`write_report`] wrote.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ReportOutcome {
    pub html: PathBuf,
    pub figures: Vec<FigureOutcome>,
    /// Animations on the page (names of the `nodes_<name>.csv` files used).
    pub animations: Vec<String>,
    /// Notes about missing or unreadable inputs.
    pub notes: Vec<String>,
}

#[cfg(feature = "plot")]
fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> ReportError + '_ {
    move |e| crate::io::FileError::new("write", path, e).into()
}

/// Read the output folder `dir` and write `report.html` and `figures/` (into
/// `settings.out_dir`, default `dir`).
#[cfg(feature = "plot")]
pub fn write_report(dir: &Path, settings: &ReportSettings) -> Result<ReportOutcome, ReportError> {
    let data = RunData::load(dir)?;
    if data.is_empty() {
        return Err(ReportError::NoRun {
            dir: dir.display().to_string(),
        });
    }
    let out = settings
        .out_dir
        .clone()
        .unwrap_or_else(|| dir.to_path_buf());
    let fig_dir = out.join("figures");
    std::fs::create_dir_all(&fig_dir).map_err(io_err(&fig_dir))?;
    let default_robot;
    let robot = match &settings.robot {
        Some(r) => r,
        None => {
            default_robot = crate::Robot::sandia();
            &default_robot
        }
    };
    let made = figures::all(&data, robot);
    let mut outcomes = Vec::new();
    let mut rendered = Vec::new();
    for m in &made {
        match m {
            figures::Made::Fig(f) => {
                let plot_err = |message: String| ReportError::Plot {
                    figure: f.name.clone(),
                    message,
                };
                let svg = plot::render_svg(f).map_err(plot_err)?;
                let svg_path = settings
                    .svg
                    .then(|| fig_dir.join(format!("{}.svg", f.name)));
                if let Some(p) = &svg_path {
                    crate::io::write_atomic(p, svg.as_bytes()).map_err(io_err(p))?;
                }
                let png_path = settings
                    .png
                    .then(|| fig_dir.join(format!("{}.png", f.name)));
                if let Some(p) = &png_path {
                    plot::render_png(f, p, settings.png_scale).map_err(plot_err)?;
                }
                outcomes.push(FigureOutcome {
                    name: f.name.clone(),
                    title: f.title.clone(),
                    png: png_path,
                    svg: svg_path,
                    note: None,
                });
                rendered.push(html::Rendered::Figure {
                    name: f.name.clone(),
                    title: f.title.clone(),
                    caption: f.caption.clone(),
                    svg,
                });
            }
            figures::Made::Missing { name, title, note } => {
                outcomes.push(FigureOutcome {
                    name: name.clone(),
                    title: title.clone(),
                    png: None,
                    svg: None,
                    note: Some(note.clone()),
                });
                rendered.push(html::Rendered::Missing {
                    name: name.clone(),
                    title: title.clone(),
                    note: note.clone(),
                });
            }
        }
    }
    let page = html::page(&data, robot, settings, &rendered);
    let html_path = out.join("report.html");
    crate::io::write_atomic(&html_path, page.html.as_bytes()).map_err(io_err(&html_path))?;
    Ok(ReportOutcome {
        html: html_path,
        figures: outcomes,
        animations: page.animations,
        notes: page.notes,
    })
}
