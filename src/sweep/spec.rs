//! The sweep spec (TOML): the base robot, the optimizer's settings, the axes to vary, and
//! the testbed strategies to run on each optimum. Every error is found before any work
//! and names the field and what is accepted.

use super::overrides::Target;
use crate::plan::{OptimizeSettings, PathTolerance, RestCondition};
use std::path::{Path, PathBuf};

/// A scalar axis: its name in the spec (and column in `results.csv`) and where it goes in
/// the robot file.
pub const SCALAR_AXES: [(&str, &str, &str); 9] = [
    ("tip_mass", "tip_mass", "kg"),
    ("torque_max_hub", "motor.hub.torque_max", "N·m"),
    ("torque_max_elbow", "motor.elbow.torque_max", "N·m"),
    ("planning_fraction_hub", "motor.hub.planning_fraction", ""),
    (
        "planning_fraction_elbow",
        "motor.elbow.planning_fraction",
        "",
    ),
    ("kp_hub", "servo.hub.kp", "N·m/rad"),
    ("kd_hub", "servo.hub.kd", "N·m·s/rad"),
    ("kp_elbow", "servo.elbow.kp", "N·m/rad"),
    ("kd_elbow", "servo.elbow.kd", "N·m·s/rad"),
];

/// The largest number of cases a spec may make.
pub const MAX_CASES: usize = 1_000_000;

/// An error in a sweep spec.
#[derive(Debug, thiserror::Error)]
#[error("sweep spec {origin}: {field}: {message}")]
pub struct SpecError {
    pub origin: String,
    /// The field, e.g. `axes.tip_mass` or `optimize.steps`.
    pub field: String,
    pub message: String,
}

/// A parsed spec.
#[derive(Debug, Clone)]
pub struct Spec {
    /// The spec's text (kept beside the results: a re-run must use the same spec).
    pub text: String,
    /// The base robot file (None: the embedded default), resolved against the spec's folder.
    pub robot: Option<PathBuf>,
    pub settings: OptimizeSettings,
    /// Testbed strategies run on each optimum ("A", "B").
    pub testbed: Vec<String>,
    /// Start points of the lines, m.
    pub starts: Vec<[f64; 2]>,
    /// End points, or the offset end − start (a grid of parallel lines).
    pub ends: Ends,
    /// Scalar axes in [`SCALAR_AXES`] order: (index into SCALAR_AXES, values).
    pub scalars: Vec<(usize, Vec<f64>)>,
    /// Rest conditions (default: the optimizer's).
    pub rests: Vec<RestCondition>,
}

/// How the end points are given.
#[derive(Debug, Clone)]
pub enum Ends {
    Points(Vec<[f64; 2]>),
    Offset([f64; 2]),
}

/// One case: a line, the scalar values and a rest condition.
#[derive(Debug, Clone, PartialEq)]
pub struct Case {
    /// Position in the spec's case order, from 0.
    pub index: usize,
    pub start: [f64; 2],
    pub end: [f64; 2],
    /// Values of the spec's scalar axes, in the order of [`Spec::scalars`].
    pub scalars: Vec<f64>,
    pub rest: RestCondition,
}

impl Spec {
    /// Read a spec file.
    pub fn read(path: &Path) -> Result<Spec, SpecError> {
        let origin = path.display().to_string();
        let text = crate::io::read_text(path).map_err(|e| SpecError {
            origin: origin.clone(),
            field: "(file)".into(),
            message: format!("cannot read: {}", e.error),
        })?;
        let dir = path.parent().unwrap_or(Path::new("."));
        Spec::parse(&text, &origin, dir)
    }

    /// Parse spec text; `dir` resolves a relative robot path.
    pub fn parse(text: &str, origin: &str, dir: &Path) -> Result<Spec, SpecError> {
        let err = |field: &str, message: String| SpecError {
            origin: origin.to_string(),
            field: field.to_string(),
            message,
        };
        let table: toml::Table = text
            .parse()
            .map_err(|e: toml::de::Error| err("(syntax)", e.to_string().trim().to_string()))?;
        let mut robot = None;
        let mut settings = OptimizeSettings::default();
        let mut testbed = Vec::new();
        let mut axes = None;
        for (key, value) in &table {
            match key.as_str() {
                "robot" => {
                    let p = value
                        .as_str()
                        .ok_or_else(|| err("robot", "expected a path (string)".into()))?;
                    robot = Some(dir.join(p));
                }
                "testbed" => {
                    let list = value.as_array().ok_or_else(|| {
                        err(
                            "testbed",
                            "expected a list of strategies, e.g. [\"B\"]".into(),
                        )
                    })?;
                    for v in list {
                        match v.as_str() {
                            Some(s @ ("A" | "B")) if !testbed.iter().any(|t| t == s) => {
                                testbed.push(s.to_string())
                            }
                            _ => {
                                return Err(err(
                                    "testbed",
                                    format!("{v}: expected \"A\" or \"B\", each once"),
                                ))
                            }
                        }
                    }
                }
                "optimize" => {
                    let t = value
                        .as_table()
                        .ok_or_else(|| err("optimize", "expected a table".into()))?;
                    optimize_settings(t, &mut settings, &err)?;
                }
                "axes" => {
                    axes = Some(
                        value
                            .as_table()
                            .ok_or_else(|| err("axes", "expected a table".into()))?,
                    )
                }
                k => {
                    return Err(err(
                        k,
                        "unknown key; accepted: robot, testbed, [optimize], [axes]".into(),
                    ))
                }
            }
        }
        settings
            .validate()
            .map_err(|e| err("optimize", e.to_string()))?;
        let axes = axes.ok_or_else(|| err("axes", "missing: the table of axes to vary".into()))?;
        let mut starts = None;
        let mut ends = None;
        let mut scalars = Vec::new();
        let mut rests = vec![settings.rest];
        for (key, value) in axes {
            let field = format!("axes.{key}");
            match key.as_str() {
                "start" => starts = Some(points(value, &field, &err)?),
                "end" => {
                    if ends.is_some() {
                        return Err(err(&field, "give `end` or `end_offset`, not both".into()));
                    }
                    ends = Some(Ends::Points(points(value, &field, &err)?));
                }
                "end_offset" => {
                    if ends.is_some() {
                        return Err(err(&field, "give `end` or `end_offset`, not both".into()));
                    }
                    ends = Some(Ends::Offset(point(value, &field, &err)?));
                }
                "rest" => {
                    let list = value.as_array().filter(|a| !a.is_empty()).ok_or_else(|| {
                        err(
                            &field,
                            "expected a non-empty list, e.g. [\"modal\", \"joints\"]".into(),
                        )
                    })?;
                    rests = list
                        .iter()
                        .map(|v| {
                            v.as_str()
                                .and_then(|s| s.parse::<RestCondition>().ok())
                                .ok_or_else(|| {
                                    err(
                                        &field,
                                        format!("{v}: expected \"modal\", \"joints\" or \"exact\""),
                                    )
                                })
                        })
                        .collect::<Result<_, _>>()?;
                }
                k => {
                    let i = SCALAR_AXES.iter().position(|a| a.0 == k).ok_or_else(|| {
                        let names: Vec<&str> = SCALAR_AXES.iter().map(|a| a.0).collect();
                        err(
                            &field,
                            format!(
                                "unknown axis; accepted: start, end, end_offset, rest, {}",
                                names.join(", ")
                            ),
                        )
                    })?;
                    scalars.push((i, values(value, &field, &err)?));
                }
            }
        }
        scalars.sort_by_key(|s| s.0);
        let starts =
            starts.ok_or_else(|| err("axes.start", "missing: the lines' start points".into()))?;
        let ends = ends.ok_or_else(|| {
            err(
                "axes.end",
                "missing: the lines' end points (`end`, or `end_offset` = [dx, dy])".into(),
            )
        })?;
        let spec = Spec {
            text: text.to_string(),
            robot,
            settings,
            testbed,
            starts,
            ends,
            scalars,
            rests,
        };
        let n = spec.case_count();
        if n > MAX_CASES {
            return Err(err(
                "axes",
                format!("{n} cases; accepted at most {MAX_CASES}"),
            ));
        }
        Ok(spec)
    }

    /// The number of cases: the product of the axes' lengths.
    pub fn case_count(&self) -> usize {
        let ends = match &self.ends {
            Ends::Points(p) => p.len(),
            Ends::Offset(_) => 1,
        };
        self.scalars
            .iter()
            .fold(self.starts.len().saturating_mul(ends), |n, s| {
                n.saturating_mul(s.1.len())
            })
            .saturating_mul(self.rests.len())
    }

    /// Case `index` (0 ≤ index < [`Spec::case_count`]); the last axis varies fastest, in the
    /// order start, end, the scalar axes, rest.
    pub fn case(&self, index: usize) -> Case {
        let mut k = index;
        let mut take = |len: usize| {
            let i = k % len;
            k /= len;
            i
        };
        let rest = self.rests[take(self.rests.len())];
        let mut scalars = vec![0.0; self.scalars.len()];
        for (j, (_, v)) in self.scalars.iter().enumerate().rev() {
            scalars[j] = v[take(v.len())];
        }
        let (start, end) = match &self.ends {
            Ends::Points(p) => {
                let e = p[take(p.len())];
                (self.starts[take(self.starts.len())], e)
            }
            Ends::Offset(d) => {
                let s = self.starts[take(self.starts.len())];
                (s, [s[0] + d[0], s[1] + d[1]])
            }
        };
        Case {
            index,
            start,
            end,
            scalars,
            rest,
        }
    }

    /// The robot-file overrides of a case.
    pub fn overrides(&self, case: &Case) -> Vec<(Target, toml::Value)> {
        let pt = |p: [f64; 2]| toml::Value::Array(vec![p[0].into(), p[1].into()]);
        let mut v = vec![
            (Target::parse("maneuver.start"), pt(case.start)),
            (Target::parse("maneuver.end"), pt(case.end)),
        ];
        for ((i, _), x) in self.scalars.iter().zip(&case.scalars) {
            v.push((Target::parse(SCALAR_AXES[*i].1), (*x).into()));
        }
        v
    }

    /// The names of the scalar axes varied, in column order.
    pub fn scalar_names(&self) -> Vec<&'static str> {
        self.scalars
            .iter()
            .map(|(i, _)| SCALAR_AXES[*i].0)
            .collect()
    }
}

type Err<'a> = dyn Fn(&str, String) -> SpecError + 'a;

fn number(v: &toml::Value) -> Option<f64> {
    v.as_float()
        .or_else(|| v.as_integer().map(|i| i as f64))
        .filter(|x| x.is_finite())
}

fn point(v: &toml::Value, field: &str, err: &Err) -> Result<[f64; 2], SpecError> {
    match v
        .as_array()
        .map(|a| a.iter().map(number).collect::<Option<Vec<f64>>>())
    {
        Some(Some(p)) if p.len() == 2 => Ok([p[0], p[1]]),
        _ => Err(err(field, format!("{v}: expected a point [x, y] in m"))),
    }
}

/// A list of values, or a range {from, to, count} (count ≥ 1 values, ends included).
fn values(v: &toml::Value, field: &str, err: &Err) -> Result<Vec<f64>, SpecError> {
    let accepted =
        "expected a non-empty list of numbers or a range { from = A, to = B, count = N } (N ≥ 1)";
    if let Some(a) = v.as_array() {
        let list: Option<Vec<f64>> = a.iter().map(number).collect();
        return match list {
            Some(l) if !l.is_empty() => Ok(l),
            Some(_) => Err(err(field, format!("empty list; {accepted}"))),
            None => Err(err(field, format!("{v}: {accepted}"))),
        };
    }
    let t = v
        .as_table()
        .ok_or_else(|| err(field, format!("{v}: {accepted}")))?;
    for k in t.keys() {
        if !["from", "to", "count"].contains(&k.as_str()) {
            return Err(err(
                &format!("{field}.{k}"),
                format!("unknown key; {accepted}"),
            ));
        }
    }
    let get = |k: &str| t.get(k).and_then(number);
    let (Some(from), Some(to)) = (get("from"), get("to")) else {
        return Err(err(
            field,
            format!("a range needs `from` and `to`; {accepted}"),
        ));
    };
    let count = t.get("count").and_then(|c| c.as_integer()).unwrap_or(-1);
    if count < 1 || count as usize > MAX_CASES {
        return Err(err(
            &format!("{field}.count"),
            format!(
                "{}: expected an integer from 1 to {MAX_CASES} (an empty range makes no case)",
                t.get("count").map_or("missing".into(), |c| c.to_string())
            ),
        ));
    }
    if count == 1 && from != to {
        return Err(err(field, format!("count = 1 with from ≠ to; {accepted}")));
    }
    let n = count as usize;
    Ok((0..n)
        .map(|i| match n {
            1 => from,
            _ => from + (to - from) * i as f64 / (n - 1) as f64,
        })
        .collect())
}

/// Points: a list of [x, y], or a grid { x = values, y = values } (every x with every y).
fn points(v: &toml::Value, field: &str, err: &Err) -> Result<Vec<[f64; 2]>, SpecError> {
    if let Some(a) = v.as_array() {
        if a.is_empty() {
            return Err(err(
                field,
                "empty list; expected points [[x, y], …] in m".into(),
            ));
        }
        return a.iter().map(|p| point(p, field, err)).collect();
    }
    let t = v.as_table().ok_or_else(|| {
        err(
            field,
            format!("{v}: expected a list of points [[x, y], …] or a grid {{ x = …, y = … }}"),
        )
    })?;
    for k in t.keys() {
        if k != "x" && k != "y" {
            return Err(err(
                &format!("{field}.{k}"),
                "unknown key; a grid has x and y".into(),
            ));
        }
    }
    let axis = |k: &str| match t.get(k) {
        Some(v) => values(v, &format!("{field}.{k}"), err),
        None => Err(err(
            field,
            format!("a grid needs `{k}` (a list or a range)"),
        )),
    };
    let (xs, ys) = (axis("x")?, axis("y")?);
    Ok(ys
        .iter()
        .flat_map(|y| xs.iter().map(move |x| [*x, *y]))
        .collect())
}

fn optimize_settings(
    t: &toml::Table,
    s: &mut OptimizeSettings,
    err: &Err,
) -> Result<(), SpecError> {
    for (k, v) in t {
        let field = format!("optimize.{k}");
        let int = || {
            v.as_integer()
                .filter(|i| *i >= 0)
                .map(|i| i as usize)
                .ok_or_else(|| err(&field, format!("{v}: expected a non-negative integer")))
        };
        let num = || number(v).ok_or_else(|| err(&field, format!("{v}: expected a number")));
        match k.as_str() {
            "knots" => s.knots = int()?,
            "steps" => s.fix_steps(int()?),
            "sqp_iterations" => s.sqp.max_iterations = int()?,
            "rqp_iterations" => s.rqp_iterations = int()?,
            "rigid_grid" => s.rigid_grid = int()?,
            "cutoff_hz" => s.fix_cutoff(num()?),
            "path_rms" => s.path = PathTolerance::Rms(num()?),
            "max_final_time" => s.max_final_time = num()?,
            "vibration_window" => s.vibration_window = num()?,
            "modal_joint_rates" => {
                s.modal_joint_rates = v
                    .as_bool()
                    .ok_or_else(|| err(&field, format!("{v}: expected true or false")))?
            }
            "rest" => {
                s.rest = v
                    .as_str()
                    .and_then(|r| r.parse().ok())
                    .ok_or_else(|| err(&field, format!("{v}: expected \"modal\", \"joints\" or \"exact\"")))?
            }
            _ => {
                return Err(err(
                    &field,
                    "unknown setting; accepted: knots, steps, sqp_iterations, rqp_iterations, rigid_grid, cutoff_hz, path_rms (m), max_final_time (s), vibration_window (s), modal_joint_rates, rest".into(),
                ))
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<Spec, SpecError> {
        Spec::parse(text, "spec.toml", Path::new("."))
    }

    #[test]
    fn cases_enumerate_the_product_of_the_axes() {
        let s = parse(
            "[axes]\nstart = { x = [0.7, 0.8], y = { from = -0.5, to = -0.3, count = 3 } }\nend_offset = [0.0, 0.6]\ntip_mass = [0.0, 0.2]\nrest = [\"modal\", \"joints\"]\n",
        )
        .unwrap();
        assert_eq!(s.case_count(), 6 * 2 * 2);
        let mut seen = std::collections::HashSet::new();
        for i in 0..s.case_count() {
            let c = s.case(i);
            assert!((c.end[1] - c.start[1] - 0.6).abs() < 1e-15);
            seen.insert(format!("{:?}", (c.start, c.scalars.clone(), c.rest)));
        }
        assert_eq!(seen.len(), 24, "every case distinct");
        assert_eq!(s.case(0).start, [0.7, -0.5]);
        assert!((s.case(23).start[1] + 0.3).abs() < 1e-15);
    }

    #[test]
    fn a_cutoff_or_step_count_given_is_kept_as_given() {
        let s = parse(
            "[optimize]\ncutoff_hz = 40\nsteps = 120\n[axes]\nstart = [[0.8, -0.5]]\nend = [[0.8, 0.5]]\n",
        )
        .unwrap();
        assert_eq!(s.settings.cutoff_hz, 40.0);
        assert!(!s.settings.refine.adaptive_rest);
        assert_eq!(s.settings.steps, 120);
        assert_eq!(s.settings.refine.min_steps_per_knot_interval, 0);
        let d = parse("[axes]\nstart = [[0.8, -0.5]]\nend = [[0.8, 0.5]]\n").unwrap();
        assert!(d.settings.refine.adaptive_rest);
    }

    #[test]
    fn bad_specs_name_the_field() {
        for (text, field) in [
            ("[axes]\nstart = [[0.8, -0.5]]\nend = [[0.8, 0.5]]\nwrist = [1]\n", "axes.wrist"),
            ("[axes]\nstart = [[0.8, -0.5]]\nend = [[0.8, 0.5]]\ntip_mass = []\n", "axes.tip_mass"),
            ("[axes]\nstart = [[0.8, -0.5]]\nend = [[0.8, 0.5]]\ntip_mass = { from = 0, to = 1, count = 0 }\n", "axes.tip_mass.count"),
            ("[axes]\nstart = [[0.8, -0.5]]\n", "axes.end"),
            ("[optimize]\nsteps = 2\n[axes]\nstart = [[0.8, -0.5]]\nend = [[0.8, 0.5]]\n", "optimize"),
            ("[optimize]\nstepz = 2\n[axes]\nstart = [[0.8, -0.5]]\nend = [[0.8, 0.5]]\n", "optimize.stepz"),
            ("[axes]\nstart = [[0.8]]\nend = [[0.8, 0.5]]\n", "axes.start"),
        ] {
            let e = parse(text).unwrap_err();
            assert_eq!(e.field, field, "{e}");
        }
    }
}
