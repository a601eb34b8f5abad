//! The report's figures, after the paper's Figs. 3–12, built from what an output folder
//! holds. A figure whose inputs are missing becomes a note saying which file is needed.

use super::data::{perpendicular_deviation, RunData, TestbedLog, STRATEGIES};
use super::plot::{palette, Band, Figure, Mark, Panel, Series};
use crate::trajectory::{Trajectory, TrajectorySample};
use crate::Robot;
use plotters::prelude::{RGBColor, SeriesLabelPosition};

const DEG: f64 = 180.0 / std::f64::consts::PI;
const WIDE: (u32, u32) = (1000, 560);
const TALL: (u32, u32) = (1000, 760);

/// A figure, or the note that replaces it.
#[derive(Debug, Clone)]
pub(crate) enum Made {
    Fig(Box<Figure>),
    Missing {
        name: String,
        title: String,
        note: String,
    },
}

fn missing(name: &str, title: &str, note: String) -> Made {
    Made::Missing {
        name: name.into(),
        title: title.into(),
        note,
    }
}

fn strategy_color(s: &str) -> RGBColor {
    match s {
        "A" => palette::RED,
        "B" => palette::ORANGE,
        _ => palette::BLUE,
    }
}

fn strategy_label(s: &str) -> String {
    match s {
        "A" => "A: optimal torques, open loop".into(),
        "B" => "B: PD servos, optimal q*".into(),
        "C" => "C: PD servos, precompensated".into(),
        other => format!("strategy {other}"),
    }
}

fn traj(tr: &Trajectory, f: impl Fn(&TrajectorySample) -> f64) -> Vec<(f64, f64)> {
    tr.samples.iter().map(|s| (s.t, f(s))).collect()
}

fn log_pts(log: &TestbedLog, f: impl Fn(&super::data::LogSample) -> f64) -> Vec<(f64, f64)> {
    log.samples.iter().map(|s| (s.t, f(s))).collect()
}

/// Linear interpolation of a trajectory quantity at time t (held outside its range).
fn interp(tr: &Trajectory, t: f64, f: impl Fn(&TrajectorySample) -> f64) -> f64 {
    let s = &tr.samples;
    let i = s.partition_point(|x| x.t <= t);
    if i == 0 {
        return f(&s[0]);
    }
    if i >= s.len() {
        return f(&s[s.len() - 1]);
    }
    let (a, b) = (&s[i - 1], &s[i]);
    let w = (t - a.t) / (b.t - a.t);
    f(a) + w * (f(b) - f(a))
}

fn need_traj<'a>(d: &'a RunData, name: &str, title: &str) -> Result<&'a Trajectory, Made> {
    d.trajectory.get().ok_or_else(|| {
        missing(
            name,
            title,
            format!(
                "{}; it is written by the optimizer (`flexslew optimize`).",
                d.trajectory.problem("trajectory.csv").unwrap_or_default()
            ),
        )
    })
}

fn need_log<'a>(d: &'a RunData, s: &str, name: &str, title: &str) -> Result<&'a TestbedLog, Made> {
    d.log(s).ok_or_else(|| {
        let file = format!("testbed_{s}.csv");
        let why = d
            .testbed
            .get(s)
            .and_then(|l| l.problem(&file))
            .unwrap_or(file);
        missing(
            name,
            title,
            format!("{why}; it is written by the testbed stage (`flexslew testbed`)."),
        )
    })
}

/// The time axis of the servo figures: the maneuver and one second after it.
fn maneuver_window(d: &RunData, log: &TestbedLog) -> Option<(f64, f64)> {
    let tf = d.t_f()?;
    let end = log.samples.last()?.t;
    (end > tf + 1.0).then_some((log.samples[0].t.min(0.0), tf + 1.0))
}

fn torque_limit_marks(limit: f64) -> Vec<Mark> {
    let label = format!("motor limit ±{limit:.2} N·m");
    vec![
        Mark::new(limit, Some(&label), palette::GRAY),
        Mark::new(-limit, None, palette::GRAY),
    ]
}

fn elbow_band(d: &RunData) -> Option<Band> {
    let w = d.summary.get()?.elbow.as_ref()?.window_s?;
    (w[0].is_finite() && w[1].is_finite() && w[1] > w[0]).then(|| Band {
        x0: w[0],
        x1: w[1],
        label: format!("elbow active window {:.2}–{:.2} s", w[0], w[1]),
        color: palette::GREEN,
    })
}

fn fig(
    name: &str,
    title: &str,
    caption: String,
    panels: Vec<Panel>,
    heights: Vec<u32>,
    size: (u32, u32),
) -> Made {
    Made::Fig(Box::new(Figure {
        name: name.into(),
        title: title.into(),
        caption,
        panels,
        heights,
        size,
    }))
}

fn fig_torque(d: &RunData, robot: &Robot, joint: usize) -> Made {
    let (name, title) = if joint == 0 {
        (
            "fig03_hub_torque",
            "Fig. 3 — Hub optimal torque history τ₁*(t)",
        )
    } else {
        (
            "fig04_elbow_torque",
            "Fig. 4 — Elbow optimal torque history τ₂*(t)",
        )
    };
    let tr = match need_traj(d, name, title) {
        Ok(t) => t,
        Err(m) => return m,
    };
    let mut p = Panel::new(
        "time t, s",
        if joint == 0 {
            "hub torque τ₁, N·m"
        } else {
            "elbow torque τ₂, N·m"
        },
    );
    let pts = traj(tr, |s| if joint == 0 { s.tau1 } else { s.tau2 });
    p.series.push(Series::line(
        if joint == 0 {
            "τ₁* (optimizer)"
        } else {
            "τ₂* (optimizer)"
        },
        if joint == 0 {
            palette::BLUE
        } else {
            palette::PURPLE
        },
        pts,
    ));
    p.hlines = torque_limit_marks(robot.motors[joint].torque_max);
    let mut caption =
        "Optimal torque from the minimum-time solution (Eq. 2: τ = τ_max sin α).".to_string();
    if joint == 1 {
        match elbow_band(d) {
            Some(b) => {
                caption
                    .push_str(" Shaded: the window in which the elbow is precompensated (Eq. 9).");
                p.bands.push(b);
            }
            None => caption.push_str(" (No elbow window in summary.json: none shaded.)"),
        }
    }
    fig(name, title, caption, vec![p], vec![], WIDE)
}

fn fig_angle(d: &RunData, joint: usize) -> Made {
    let (name, title) = if joint == 0 {
        (
            "fig05_hub_angle",
            "Fig. 5 — Hub optimal angle history q₁*(t)",
        )
    } else {
        (
            "fig06_elbow_angle",
            "Fig. 6 — Elbow optimal angle history q₂*(t)",
        )
    };
    let tr = match need_traj(d, name, title) {
        Ok(t) => t,
        Err(m) => return m,
    };
    let mut p = Panel::new(
        "time t, s",
        if joint == 0 {
            "hub angle q₁, deg"
        } else {
            "elbow angle q₂, deg"
        },
    );
    p.legend = if joint == 0 {
        SeriesLabelPosition::LowerRight
    } else {
        SeriesLabelPosition::UpperRight
    };
    p.series.push(Series::line(
        if joint == 0 {
            "q₁* (optimizer)"
        } else {
            "q₂* (optimizer)"
        },
        if joint == 0 {
            palette::BLUE
        } else {
            palette::PURPLE
        },
        traj(tr, |s| DEG * if joint == 0 { s.q1 } else { s.q2 }),
    ));
    if joint == 1 {
        if let Some(b) = elbow_band(d) {
            p.bands.push(b);
        }
    }
    fig(
        name,
        title,
        "Optimal joint angle (degrees; the files hold radians).".into(),
        vec![p],
        vec![],
        WIDE,
    )
}

fn fig_deviation(d: &RunData, line: ([f64; 2], [f64; 2])) -> Made {
    let (name, title) = (
        "fig07_tip_deviation",
        "Fig. 7 — Straight-line tracking: tip deviation from the line",
    );
    let (a, b) = line;
    let mut p = Panel::new("time t, s", "perpendicular tip deviation d, cm");
    for s in STRATEGIES {
        if let Some(log) = d.log(s) {
            p.series.push(Series::line(
                &strategy_label(s),
                strategy_color(s),
                log_pts(log, |x| {
                    100.0 * perpendicular_deviation(a, b, [x.tip_x, x.tip_y])
                }),
            ));
        }
    }
    if p.series.is_empty() {
        return missing(
            name,
            title,
            "No testbed log (testbed_A.csv, testbed_B.csv, testbed_C.csv) is in the folder; \
             they are written by the testbed stage."
                .into(),
        );
    }
    if let Some(tr) = d.trajectory.get() {
        p.series.push(
            Series::line(
                "design model (optimizer)",
                palette::BLACK,
                traj(tr, |x| {
                    100.0 * perpendicular_deviation(a, b, [x.tip_x, x.tip_y])
                }),
            )
            .dashed()
            .width(1),
        );
    }
    p.hlines = vec![
        Mark::new(2.5, Some("paper, strategy C: |d| < 2.5 cm"), palette::GREEN),
        Mark::new(-2.5, None, palette::GREEN),
    ];
    if let Some(tf) = d.t_f() {
        p.vlines.push(Mark::new(
            tf,
            Some(&format!("t_f = {tf:.3} s")),
            palette::GRAY,
        ));
    }
    p.legend = SeriesLabelPosition::UpperRight;
    let missing_logs: Vec<&str> = STRATEGIES
        .iter()
        .copied()
        .filter(|s| d.log(s).is_none())
        .collect();
    let mut caption =
        "Signed distance of the tip from the straight line A→B (positive: left of the \
                       direction of travel) on the virtual testbed; the paper measured A > 11 cm, \
                       B 13 cm, C < 2.5 cm."
            .to_string();
    if !missing_logs.is_empty() {
        caption.push_str(&format!(
            " Not shown (no log): {}.",
            missing_logs.join(", ")
        ));
    }
    fig(name, title, caption, vec![p], vec![], WIDE)
}

fn fig_paths(d: &RunData, line: ([f64; 2], [f64; 2])) -> Made {
    let (name, title) = ("fig07b_tip_paths", "Fig. 7b — Tip paths in the plane");
    let (a, b) = line;
    let mut p = Panel::new("tip x, m", "tip y, m");
    for s in STRATEGIES {
        if let Some(log) = d.log(s) {
            p.series.push(Series::line(
                &strategy_label(s),
                strategy_color(s),
                log.samples.iter().map(|x| (x.tip_x, x.tip_y)).collect(),
            ));
        }
    }
    if let Some(tr) = d.trajectory.get() {
        p.series.push(
            Series::line(
                "design model (optimizer)",
                palette::BLACK,
                tr.samples.iter().map(|x| (x.tip_x, x.tip_y)).collect(),
            )
            .width(1),
        );
    }
    if p.series.is_empty() {
        return missing(
            name,
            title,
            "Neither trajectory.csv nor any testbed log is in the folder.".into(),
        );
    }
    p.series
        .push(Series::line("line A→B", palette::GRAY, vec![(a[0], a[1]), (b[0], b[1])]).dashed());
    // Keep the line's end points in view and give the narrow direction some room.
    let xs = p.series.iter().flat_map(|s| s.points.iter().map(|q| q.0));
    let (lo, hi) = xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), x| {
        (l.min(x), h.max(x))
    });
    let w = (hi - lo).max(0.05);
    p.x_range = Some((lo - 0.25 * w, hi + 0.25 * w));
    p.legend = SeriesLabelPosition::UpperLeft;
    fig(
        name,
        title,
        "Tip paths in the x–y plane with the commanded straight line (the axes are not to the \
         same scale, so the deviations show)."
            .into(),
        vec![p],
        vec![],
        (1000, 800),
    )
}

fn fig_identification(d: &RunData) -> Made {
    let (name, title) = (
        "fig08_hub_identification",
        "Fig. 8 — Hub input/output operator: command, encoder, model",
    );
    let log = match need_log(d, "B", name, title) {
        Ok(l) => l,
        Err(m) => return m,
    };
    let t: Vec<f64> = log.samples.iter().map(|s| s.t).collect();
    let u: Vec<f64> = log.samples.iter().map(|s| s.q1c).collect();
    let mut p = Panel::new("time t, s", "hub angle, deg");
    p.legend = SeriesLabelPosition::LowerRight;
    p.series.push(
        Series::line(
            "command θ_c (strategy B)",
            palette::GRAY,
            log_pts(log, |s| DEG * s.q1c),
        )
        .width(2),
    );
    p.series.push(Series::line(
        "encoder θ_m",
        palette::BLUE,
        log_pts(log, |s| DEG * s.q1_enc),
    ));
    let tf = d.summary.get().and_then(|s| s.hub_tf);
    let model = tf.and_then(|h| {
        let op = crate::identify::TransferFunction {
            k: h.k,
            n0: h.n0,
            d1: h.d1,
            d0: h.d0,
        };
        op.simulate(t.get(1)? - t[0], &u).ok()
    });
    p.x_range = maneuver_window(d, log);
    let mut panels = vec![p];
    let caption = match (tf, model) {
        (Some(h), Some(y)) => {
            panels[0].series.push(
                Series::line(
                    "model output, Eq. (8)",
                    palette::ORANGE,
                    t.iter().copied().zip(y.iter().map(|v| DEG * v)).collect(),
                )
                .dashed(),
            );
            let mut e = Panel::new("time t, s", "encoder − model, deg");
            e.x_range = maneuver_window(d, log);
            e.series.push(Series::line(
                "encoder − model",
                palette::RED,
                log.samples
                    .iter()
                    .zip(&y)
                    .map(|(s, m)| (s.t, DEG * (s.q1_enc - m)))
                    .collect(),
            ));
            panels.push(e);
            format!(
                "Strategy B's hub command, the encoder angle, and the command filtered by the \
                 identified operator K(s + n₀)/(s² + d₁s + d₀) with K = {:.4}, n₀ = {:.1}, \
                 d₁ = {:.1}, d₀ = {:.1} (lower panel: the fit residual).",
                h.k, h.n0, h.d1, h.d0
            )
        }
        _ => "Strategy B's hub command and encoder angle. The identified model is not shown: \
              summary.json has no usable hub_tf."
            .into(),
    };
    let heights = if panels.len() == 2 {
        vec![3, 2]
    } else {
        vec![]
    };
    let size = if panels.len() == 2 { TALL } else { WIDE };
    fig(name, title, caption, panels, heights, size)
}

fn fig_precompensated(d: &RunData, joint: usize) -> Made {
    let (name, title) = if joint == 0 {
        (
            "fig09_hub_precompensated",
            "Fig. 9 — Hub precompensated command beside the optimal history",
        )
    } else {
        (
            "fig10_elbow_precompensated",
            "Fig. 10 — Elbow precompensated command beside the optimal history",
        )
    };
    let tr = match need_traj(d, name, title) {
        Ok(t) => t,
        Err(m) => return m,
    };
    let Some(cmd) = d.commands_c.get() else {
        return missing(
            name,
            title,
            format!(
                "{}; it is written by the precompensation stage (`flexslew precompensate`).",
                d.commands_c.problem("commands_C.csv").unwrap_or_default()
            ),
        );
    };
    let q = |s: &TrajectorySample| if joint == 0 { s.q1 } else { s.q2 };
    let mut p = optimal_joint_panel(tr, joint);
    p.series.push(
        Series::line(
            "precompensated command θ_c",
            if joint == 0 {
                palette::BLUE
            } else {
                palette::PURPLE
            },
            cmd.samples
                .iter()
                .map(|c| (c.t, DEG * if joint == 0 { c.q1c } else { c.q2c }))
                .collect(),
        )
        .dashed(),
    );
    let mut diff = Panel::new("time t, s", "θ_c − q*, deg");
    diff.series.push(Series::line(
        "command − optimal",
        palette::RED,
        cmd.samples
            .iter()
            .map(|c| {
                (
                    c.t,
                    DEG * ((if joint == 0 { c.q1c } else { c.q2c }) - interp(tr, c.t, q)),
                )
            })
            .collect(),
    ));
    let band = if joint == 1 { elbow_band(d) } else { None };
    if let Some(b) = band {
        p.bands.push(b.clone());
        diff.bands.push(b);
    }
    let caption = if joint == 0 {
        "Hub command from the inverse of the identified operator (Eq. 7) applied to q₁*, beside q₁*."
    } else {
        "Elbow command, precompensated by Eq. (9) inside the elbow's active window only, beside q₂*."
    };
    fig(name, title, caption.into(), vec![p, diff], vec![3, 2], TALL)
}

/// A joint-angle panel (degrees) with the optimal history q*_joint drawn in black.
fn optimal_joint_panel(tr: &Trajectory, joint: usize) -> Panel {
    let (label, legend, series) = if joint == 0 {
        (
            "hub angle, deg",
            SeriesLabelPosition::LowerRight,
            "optimal q₁*",
        )
    } else {
        (
            "elbow angle, deg",
            SeriesLabelPosition::UpperRight,
            "optimal q₂*",
        )
    };
    let mut p = Panel::new("time t, s", label);
    p.legend = legend;
    let q = |s: &TrajectorySample| if joint == 0 { s.q1 } else { s.q2 };
    p.series.push(Series::line(
        series,
        palette::BLACK,
        traj(tr, |s| DEG * q(s)),
    ));
    p
}

fn fig_tracking(d: &RunData, joint: usize) -> Made {
    let (name, title) = if joint == 0 {
        (
            "fig11_hub_tracking_C",
            "Fig. 11 — Hub: optimal history vs encoder data (strategy C)",
        )
    } else {
        (
            "fig12_elbow_tracking_C",
            "Fig. 12 — Elbow: optimal history vs encoder data (strategy C)",
        )
    };
    let tr = match need_traj(d, name, title) {
        Ok(t) => t,
        Err(m) => return m,
    };
    let log = match need_log(d, "C", name, title) {
        Ok(l) => l,
        Err(m) => return m,
    };
    let q = |s: &TrajectorySample| if joint == 0 { s.q1 } else { s.q2 };
    let enc = |s: &super::data::LogSample| if joint == 0 { s.q1_enc } else { s.q2_enc };
    let mut p = optimal_joint_panel(tr, joint);
    p.series.push(
        Series::line(
            "encoder (strategy C)",
            palette::BLUE,
            log_pts(log, |s| DEG * enc(s)),
        )
        .dashed(),
    );
    let tf = tr.duration();
    p.x_range = maneuver_window(d, log);
    let mut e = Panel::new("time t, s", "encoder − q*, deg");
    e.x_range = p.x_range;
    e.series.push(Series::line(
        "tracking error",
        palette::RED,
        log.samples
            .iter()
            .map(|s| (s.t, DEG * (enc(s) - interp(tr, s.t, q))))
            .collect(),
    ));
    e.hlines = vec![
        Mark::new(1.0, Some("paper: within ±1.0°"), palette::GREEN),
        Mark::new(-1.0, None, palette::GREEN),
    ];
    e.vlines.push(Mark::new(
        tf,
        Some(&format!("t_f = {tf:.3} s")),
        palette::GRAY,
    ));
    fig(
        name,
        title,
        "Encoder angle under strategy C beside the optimal joint history (after t_f the optimal \
         history is held at its final value)."
            .into(),
        vec![p, e],
        vec![3, 2],
        TALL,
    )
}

fn fig_modes(d: &RunData) -> Made {
    let (name, title) = ("modes", "Mode shapes of the first modes");
    let Some(m) = d.modes.get() else {
        return missing(
            name,
            title,
            format!(
                "{}; it is written by `flexslew modes`.",
                d.modes.problem("modes.json").unwrap_or_default()
            ),
        );
    };
    let colors = [
        palette::BLUE,
        palette::ORANGE,
        palette::GREEN,
        palette::PURPLE,
    ];
    // Shapes are one vector per mode; a node-major table (one row per node) is transposed.
    let node_major = !m.shapes.is_empty()
        && m.shapes.len() == m.node_s.len()
        && m.shapes.len() != m.frequencies_hz.len()
        && m.shapes.iter().all(|r| r.len() == m.frequencies_hz.len());
    let shapes: Vec<Vec<f64>> = if node_major {
        (0..m.frequencies_hz.len())
            .map(|k| m.shapes.iter().map(|r| r[k]).collect())
            .collect()
    } else {
        m.shapes.clone()
    };
    let mut p = Panel::new(
        if m.node_s.is_empty() {
            "node index"
        } else {
            "arc length s from the hub, m"
        },
        "transverse displacement (max |w| = 1)",
    );
    p.legend = SeriesLabelPosition::LowerLeft;
    for (k, shape) in shapes.iter().take(4).enumerate() {
        // The shapes are nodal tangent angles; the straight arm's transverse displacement
        // follows from r_b = r_a + (l/2)(β_a + β_b): w_b = w_a + (l/2)(φ_a + φ_b).
        let with_s = m.node_s.len() == shape.len();
        let mut w = vec![0.0; shape.len()];
        for i in 1..shape.len() {
            let ds = if with_s {
                m.node_s[i] - m.node_s[i - 1]
            } else {
                1.0
            };
            w[i] = w[i - 1] + 0.5 * ds * (shape[i - 1] + shape[i]);
        }
        let peak = w.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        if peak == 0.0 || !peak.is_finite() {
            continue;
        }
        let sign = if w.last().copied().unwrap_or(1.0) < 0.0 {
            -1.0
        } else {
            1.0
        };
        let pts: Vec<(f64, f64)> = w
            .iter()
            .enumerate()
            .map(|(i, v)| (if with_s { m.node_s[i] } else { i as f64 }, sign * v / peak))
            .collect();
        let f = m
            .frequencies_hz
            .get(k)
            .map_or(String::new(), |f| format!(", {f:.2} Hz"));
        p.series
            .push(Series::line(&format!("mode {}{f}", k + 1), colors[k], pts));
    }
    if p.series.is_empty() {
        return missing(name, title, "modes.json holds no usable mode shape.".into());
    }
    p.hlines.push(Mark::new(0.0, None, palette::GRAY));
    let cond = m
        .condition
        .clone()
        .unwrap_or_else(|| "as written in modes.json".into());
    fig(
        name,
        title,
        format!(
            "Mode shapes of the linearized model ({cond}): transverse displacement of the \
             straight arm integrated from the nodal slope shapes, each scaled to unit peak."
        ),
        vec![p],
        vec![],
        WIDE,
    )
}

fn fig_residual(d: &RunData, line: ([f64; 2], [f64; 2])) -> Made {
    let (name, title) = ("residual_vibration", "Residual vibration after t_f");
    let Some(tf) = d.t_f() else {
        return missing(
            name,
            title,
            "The optimal t_f is unknown (no summary.json t_f, no trajectory.csv).".into(),
        );
    };
    let b = line.1;
    let mut p = Panel::new(
        "time after the maneuver t − t_f, s",
        "tip distance from B, mm",
    );
    for s in STRATEGIES {
        if let Some(log) = d.log(s) {
            let pts: Vec<(f64, f64)> = log
                .samples
                .iter()
                .filter(|x| x.t >= tf)
                .map(|x| (x.t - tf, 1000.0 * (x.tip_x - b[0]).hypot(x.tip_y - b[1])))
                .collect();
            if pts.len() >= 2 {
                p.series
                    .push(Series::line(&strategy_label(s), strategy_color(s), pts));
            }
        }
    }
    if p.series.is_empty() {
        return missing(
            name,
            title,
            "No testbed log extends past t_f (testbed_A/B/C.csv are written by the testbed stage)."
                .into(),
        );
    }
    fig(
        name,
        title,
        "Distance of the tip from the end point B after t_f, servos holding the final command \
         (strategy A: zero torque)."
            .into(),
        vec![p],
        vec![],
        WIDE,
    )
}

/// Every figure of the report, in the order shown.
pub(crate) fn all(d: &RunData, robot: &Robot) -> Vec<Made> {
    let m = &robot.maneuver;
    let line = d.line((m.start, m.end));
    vec![
        fig_torque(d, robot, 0),
        fig_torque(d, robot, 1),
        fig_angle(d, 0),
        fig_angle(d, 1),
        fig_deviation(d, line),
        fig_paths(d, line),
        fig_identification(d),
        fig_precompensated(d, 0),
        fig_precompensated(d, 1),
        fig_tracking(d, 0),
        fig_tracking(d, 1),
        fig_modes(d),
        fig_residual(d, line),
    ]
}
