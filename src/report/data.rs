//! Reading an output folder (the files of the layout: trajectory, testbed logs, commands,
//! nodes, `summary.json`, `modes.json`, `optimize.json`). Every file is optional: a
//! missing or unreadable one becomes a note in the report, never a failure.

use super::nodes::NodeFrames;
use super::ReportError;
use crate::commands::JointCommands;
use crate::trajectory::Trajectory;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// One row of a testbed / servo log (1 kHz; SI units, angles in rad): the testbed's row.
pub use crate::testbed::ServoLogRow as LogSample;

/// A testbed log, `testbed_<strategy>.csv`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TestbedLog {
    pub samples: Vec<LogSample>,
}

impl TestbedLog {
    /// Parse log CSV text with the testbed's reader (columns by name, finite values,
    /// increasing time), at least 2 rows.
    pub fn from_csv_str(text: &str, origin: &str) -> Result<TestbedLog, ReportError> {
        let log = crate::testbed::ServoLog::from_csv_str(text, origin).map_err(|e| match e {
            crate::testbed::ServoLogError::Invalid { line, message, .. } => ReportError::Invalid {
                path: origin.into(),
                line: line as usize,
                message: format!(
                    "{message} (expected columns t,q1c,q1cdot,q2c,q2cdot,q1_enc,q2_enc,\
                     q1dot_tach,q2dot_tach,tau1,tau2,q1_true,q2_true,tip_x,tip_y)"
                ),
            },
            crate::testbed::ServoLogError::File(e) => ReportError::File(e),
        })?;
        if log.rows.len() < 2 {
            return Err(ReportError::Invalid {
                path: origin.into(),
                line: 1,
                message: format!("{} data rows; at least 2", log.rows.len()),
            });
        }
        Ok(TestbedLog { samples: log.rows })
    }
}

/// Per-strategy figures of `summary.json` (all optional).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct StrategyMetrics {
    pub max_tip_deviation_m: Option<f64>,
    pub rms_tip_deviation_m: Option<f64>,
    pub final_tip_error_m: Option<f64>,
    pub residual_vibration_m: Option<f64>,
    pub max_joint_error_deg: Option<[f64; 2]>,
    pub saturation_s: Option<[f64; 2]>,
}

/// The identified hub operator of Eq. (7): K (s + n0) / (s² + d1 s + d0).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HubTf {
    #[serde(rename = "K")]
    pub k: f64,
    pub n0: f64,
    pub d1: f64,
    pub d0: f64,
}

/// The elbow's precompensation (Eq. 9) and its active window.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct ElbowOp {
    pub window_s: Option<[f64; 2]>,
    #[serde(rename = "K2")]
    pub k2: Option<f64>,
    #[serde(rename = "Omega")]
    pub omega: Option<f64>,
    pub t0: Option<f64>,
}

/// `summary.json` of an output folder (fields beyond these are kept in `extra`).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct Summary {
    pub t_f: Option<f64>,
    pub rigid_bound_t_f: Option<f64>,
    pub strategies: BTreeMap<String, StrategyMetrics>,
    pub hub_tf: Option<HubTf>,
    pub elbow: Option<ElbowOp>,
    #[serde(flatten)]
    pub extra: BTreeMap<String, serde_json::Value>,
}

/// `modes.json`: natural frequencies and nodal mode shapes.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct Modes {
    pub frequencies_hz: Vec<f64>,
    pub shapes: Vec<Vec<f64>>,
    pub node_s: Vec<f64>,
    /// Boundary conditions in words, if the writer gives them.
    pub condition: Option<String>,
    /// Hub boundary as `flexslew modes --json` writes it ("clamped" or "free").
    pub hub: Option<String>,
    /// Elbow joint as `flexslew modes --json` writes it ("locked" or "free").
    pub elbow: Option<String>,
    /// Elbow angle of the undeformed configuration, degrees.
    pub elbow_deg: Option<f64>,
}

impl Modes {
    /// The boundary conditions in words ("hub clamped, elbow locked at 0.0°"), if known.
    pub fn describe(&self) -> Option<String> {
        if let Some(c) = &self.condition {
            return Some(c.clone());
        }
        let mut parts = Vec::new();
        if let Some(h) = &self.hub {
            parts.push(format!("hub {h}"));
        }
        if let Some(e) = &self.elbow {
            parts.push(format!("elbow {e}"));
        }
        if let Some(a) = self.elbow_deg {
            parts.push(format!("elbow angle {a:.1}°"));
        }
        (!parts.is_empty()).then(|| parts.join(", "))
    }
}

/// What became of one input file.
#[derive(Debug, Clone, PartialEq)]
pub enum Loaded<T> {
    /// Not in the folder.
    Absent,
    /// Present but unreadable: the reason.
    Bad(String),
    Ok(T),
}

impl<T> Loaded<T> {
    pub fn get(&self) -> Option<&T> {
        match self {
            Loaded::Ok(v) => Some(v),
            _ => None,
        }
    }

    /// A sentence for the report when the file is not usable (`None` when it is).
    pub fn problem(&self, file: &str) -> Option<String> {
        match self {
            Loaded::Ok(_) => None,
            Loaded::Absent => Some(format!("{file} is not in the folder")),
            Loaded::Bad(why) => Some(format!("{file} could not be read: {why}")),
        }
    }
}

/// Everything the report found in an output folder.
#[derive(Debug, Clone)]
pub struct RunData {
    pub dir: PathBuf,
    pub trajectory: Loaded<Trajectory>,
    /// Keyed by strategy letter "A", "B", "C".
    pub testbed: BTreeMap<String, Loaded<TestbedLog>>,
    pub commands_c: Loaded<JointCommands>,
    /// The commands of both routes to strategy C, keyed by route ("C_identified",
    /// "C_servo_model"): `commands_<route>.csv`.
    pub route_commands: BTreeMap<String, Loaded<JointCommands>>,
    /// The testbed logs of both routes to C, keyed "C_identified", "C_servo_model":
    /// `testbed_<route>.csv`.
    pub route_logs: BTreeMap<String, Loaded<TestbedLog>>,
    /// `nodes_<name>.csv` files, `optimal` first, then A, B, C, then others by name.
    pub nodes: Vec<(String, Loaded<NodeFrames>)>,
    pub summary: Loaded<Summary>,
    /// `summary.json` as JSON, for the fields the report reads defensively (fit quality,
    /// search status, method names).
    pub summary_json: Option<serde_json::Value>,
    pub modes: Loaded<Modes>,
    pub optimize: Loaded<serde_json::Value>,
    /// The text of `robot.toml` (the robot that was run), if present.
    pub robot_toml: Option<String>,
    /// Every file of the folder (not of its subfolders) with its size in bytes, by name.
    pub files: Vec<(String, u64)>,
}

/// The two routes to strategy C, as keyed in `summary.json` and the file names.
pub const C_ROUTES: [&str; 2] = ["C_identified", "C_servo_model"];

/// Which method a route key names, in words.
pub fn route_label(route: &str) -> &'static str {
    match route {
        "C_identified" => "identified operators (Eq. 7–9)",
        "C_servo_model" => "servo-model inverse",
        _ => "unknown method",
    }
}

/// The files of a run folder the report reads (`nodes_*.csv` stands for every name).
pub const RUN_FILES: [&str; 9] = [
    "trajectory.csv",
    "testbed_A.csv",
    "testbed_B.csv",
    "testbed_C.csv",
    "commands_C.csv",
    "nodes_*.csv",
    "summary.json",
    "modes.json",
    "optimize.json",
];

/// The strategies of Fig. 7.
pub const STRATEGIES: [&str; 3] = ["A", "B", "C"];

fn load<T>(path: &Path, parse: impl FnOnce(&str, &str) -> Result<T, String>) -> Loaded<T> {
    match crate::io::read_text(path) {
        Err(e) if e.error.kind() == std::io::ErrorKind::NotFound => Loaded::Absent,
        Err(e) => Loaded::Bad(e.error.to_string()),
        Ok(text) => match parse(&text, &path.display().to_string()) {
            Ok(v) => Loaded::Ok(v),
            Err(e) => Loaded::Bad(e),
        },
    }
}

fn json<T: serde::de::DeserializeOwned>(text: &str) -> Result<T, String> {
    serde_json::from_str(text).map_err(|e| e.to_string())
}

fn file_name_only(msg: String, path: &Path) -> String {
    // Messages name the file, not the folder it sits in.
    let full = path.display().to_string();
    let name = path
        .file_name()
        .map_or(full.clone(), |n| n.to_string_lossy().into_owned());
    msg.replace(&full, &name)
}

fn order(name: &str) -> (usize, String) {
    let rank = match name {
        "optimal" => 0,
        "A" => 1,
        "B" => 2,
        "C" => 3,
        _ => 4,
    };
    (rank, name.to_string())
}

impl RunData {
    /// Read whatever the folder holds. Fails only if `dir` is not a readable folder.
    pub fn load(dir: &Path) -> Result<RunData, ReportError> {
        let entries =
            std::fs::read_dir(dir).map_err(|e| crate::io::FileError::new("list", dir, e))?;
        let f = |name: &str| dir.join(name);
        let trajectory = load(&f("trajectory.csv"), |t, o| {
            Trajectory::from_csv_str(t, o)
                .map_err(|e| file_name_only(e.to_string(), &f("trajectory.csv")))
        });
        let testbed = STRATEGIES
            .iter()
            .map(|s| {
                let p = f(&format!("testbed_{s}.csv"));
                let l = load(&p, |t, o| {
                    TestbedLog::from_csv_str(t, o).map_err(|e| file_name_only(e.to_string(), &p))
                });
                (s.to_string(), l)
            })
            .collect();
        let pc = f("commands_C.csv");
        let commands_c = load(&pc, |t, o| {
            JointCommands::from_csv_str(t, o).map_err(|e| file_name_only(e.to_string(), &pc))
        });
        let mut files: Vec<(String, u64)> = entries
            .filter_map(|e| e.ok())
            .filter_map(|e| {
                let meta = std::fs::metadata(e.path()).ok().filter(|m| m.is_file())?;
                Some((e.file_name().to_string_lossy().into_owned(), meta.len()))
            })
            .collect();
        files.sort();
        let route_commands = C_ROUTES
            .iter()
            .map(|r| {
                let p = f(&format!("commands_{r}.csv"));
                let l = load(&p, |t, o| {
                    JointCommands::from_csv_str(t, o).map_err(|e| file_name_only(e.to_string(), &p))
                });
                (r.to_string(), l)
            })
            .collect();
        let route_logs = C_ROUTES
            .iter()
            .map(|r| {
                let p = f(&format!("testbed_{r}.csv"));
                let l = load(&p, |t, o| {
                    TestbedLog::from_csv_str(t, o).map_err(|e| file_name_only(e.to_string(), &p))
                });
                (r.to_string(), l)
            })
            .collect();
        let mut names: Vec<String> = files
            .iter()
            .filter_map(|(n, _)| {
                n.strip_prefix("nodes_")
                    .and_then(|r| r.strip_suffix(".csv"))
                    .filter(|r| !r.is_empty())
                    .map(str::to_string)
            })
            .collect();
        names.sort_by_key(|n| order(n));
        let nodes = names
            .into_iter()
            .map(|n| {
                let p = f(&format!("nodes_{n}.csv"));
                let l = load(&p, |t, o| {
                    NodeFrames::from_csv_str(t, o).map_err(|e| file_name_only(e.to_string(), &p))
                });
                (n, l)
            })
            .collect();
        let summary_json = std::fs::read_to_string(f("summary.json"))
            .ok()
            .and_then(|t| serde_json::from_str(&t).ok());
        Ok(RunData {
            dir: dir.to_path_buf(),
            trajectory,
            testbed,
            commands_c,
            route_commands,
            route_logs,
            nodes,
            summary: load(&f("summary.json"), |t, _| json(t)),
            summary_json,
            modes: load(&f("modes.json"), |t, _| json(t)),
            optimize: load(&f("optimize.json"), |t, _| json(t)),
            robot_toml: std::fs::read_to_string(f("robot.toml")).ok(),
            files,
        })
    }

    /// Whether the folder holds none of the [`RUN_FILES`] (readable or not).
    pub fn is_empty(&self) -> bool {
        fn absent<T>(l: &Loaded<T>) -> bool {
            matches!(l, Loaded::Absent)
        }
        absent(&self.trajectory)
            && self.testbed.values().all(absent)
            && absent(&self.commands_c)
            && self.nodes.is_empty()
            && absent(&self.summary)
            && absent(&self.modes)
            && absent(&self.optimize)
    }

    /// The testbed log of a strategy, if it was read.
    pub fn log(&self, strategy: &str) -> Option<&TestbedLog> {
        self.testbed.get(strategy).and_then(Loaded::get)
    }

    /// The log of a route to C ("C_identified", "C_servo_model").
    pub fn route_log(&self, route: &str) -> Option<&TestbedLog> {
        self.route_logs.get(route).and_then(Loaded::get)
    }

    /// A value of `summary.json` by path (`["elbow", "search", "status"]`), if present.
    pub fn summary_at(&self, path: &[&str]) -> Option<&serde_json::Value> {
        path.iter()
            .try_fold(self.summary_json.as_ref()?, |v, k| v.get(*k))
    }

    /// The route reported as C ("C_identified" or "C_servo_model"), from `C_method`.
    pub fn c_route(&self) -> Option<&'static str> {
        match self.summary_at(&["C_method"])?.as_str()? {
            "servo_model" => Some("C_servo_model"),
            "identified" => Some("C_identified"),
            _ => None,
        }
    }

    /// Optimal final time: `summary.json`'s `t_f`, else the trajectory's duration.
    pub fn t_f(&self) -> Option<f64> {
        self.summary
            .get()
            .and_then(|s| s.t_f)
            .or_else(|| self.trajectory.get().map(Trajectory::duration))
    }

    /// The straight line A→B of the maneuver: the optimal trajectory's first and last tip
    /// positions, else `fallback` (the robot's maneuver).
    pub fn line(&self, fallback: ([f64; 2], [f64; 2])) -> ([f64; 2], [f64; 2]) {
        match self.trajectory.get() {
            Some(tr) => {
                let (a, b) = (&tr.samples[0], &tr.samples[tr.samples.len() - 1]);
                ([a.tip_x, a.tip_y], [b.tip_x, b.tip_y])
            }
            None => fallback,
        }
    }
}

/// Signed perpendicular distance of `p` from the line through `a` and `b`, m
/// (positive to the left of a→b).
pub fn perpendicular_deviation(a: [f64; 2], b: [f64; 2], p: [f64; 2]) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let len = dx.hypot(dy);
    if len == 0.0 {
        return (p[0] - a[0]).hypot(p[1] - a[1]);
    }
    (dx * (p[1] - a[1]) - dy * (p[0] - a[0])) / len
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn deviation_from_a_vertical_line() {
        let (a, b) = ([0.8, -0.5], [0.8, 0.5]);
        assert!((perpendicular_deviation(a, b, [0.75, 0.1]) - 0.05).abs() < 1e-12);
        assert!((perpendicular_deviation(a, b, [0.9, 0.3]) + 0.1).abs() < 1e-12);
    }

    #[test]
    fn partial_summary_parses() {
        let s: Summary = serde_json::from_str(
            r#"{"t_f": 0.9, "strategies": {"C": {"max_tip_deviation_m": 0.02}},
                "hub_tf": {"K": 1.0, "n0": 2.0, "d1": 3.0, "d0": 4.0}, "note": "x"}"#,
        )
        .unwrap();
        assert_eq!(s.t_f, Some(0.9));
        assert_eq!(s.strategies["C"].max_tip_deviation_m, Some(0.02));
        assert_eq!(s.hub_tf.unwrap().d0, 4.0);
        assert!(s.extra.contains_key("note"));
    }

    #[test]
    fn log_errors_name_line_and_columns() {
        let head = "t,q1c,q1cdot,q2c,q2cdot,q1_enc,q2_enc,q1dot_tach,q2dot_tach,tau1,tau2,q1_true,q2_true,tip_x,tip_y\n";
        let row = "0,0,0,0,0,0,0,0,0,0,0,0,0,0,0\n";
        let e = TestbedLog::from_csv_str(&format!("{head}{row}{row}"), "l").unwrap_err();
        assert!(e.to_string().contains("line 3"), "{e}");
        let e = TestbedLog::from_csv_str("t,q1c\n0,0\n", "l").unwrap_err();
        assert!(e.to_string().contains("expected columns"), "{e}");
    }
}
