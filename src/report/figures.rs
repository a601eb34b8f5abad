//! The report's figures, after the paper's Figs. 3–12, built from what an output folder
//! holds. A figure whose inputs are missing becomes a note saying which file is needed.

use super::data::{
    perpendicular_deviation, route_label, RunData, TestbedLog, C_ROUTES, STRATEGIES,
};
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
        "B" => palette::BLUE,
        "C_identified" => palette::PURPLE,
        _ => palette::GREEN,
    }
}

/// The legend label of a strategy or of a route to C, naming C's method.
pub(crate) fn strategy_label(d: &RunData, s: &str) -> String {
    match s {
        "A" => "A: optimal torques, open loop".into(),
        "B" => "B: PD servos, optimal q*".into(),
        "C" => match d.c_route() {
            Some(r) => format!("C: PD servos, {}", route_label(r)),
            None => "C: PD servos, precompensated (method not recorded)".into(),
        },
        r if C_ROUTES.contains(&r) => format!("C by the {}", route_label(r)),
        other => format!("strategy {other}"),
    }
}

/// The route to C that is not the one reported as C (drawn beside it), if known.
fn other_route(d: &RunData) -> Option<&'static str> {
    let c = d.c_route()?;
    C_ROUTES.iter().copied().find(|r| *r != c)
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

/// A time window [a, b] of `summary.json` at `path`, if present and ordered.
fn fit_window(d: &RunData, path: &[&str]) -> Option<(f64, f64)> {
    let w = d.summary_at(path)?.as_array()?;
    let (a, b) = (w.first()?.as_f64()?, w.get(1)?.as_f64()?);
    (a.is_finite() && b.is_finite() && b > a).then_some((a, b))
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
    let dev = |log: &TestbedLog| {
        log_pts(log, |x| {
            100.0 * perpendicular_deviation(a, b, [x.tip_x, x.tip_y])
        })
    };
    for s in STRATEGIES {
        if let Some(log) = d.log(s) {
            let line = Series::line(&strategy_label(d, s), strategy_color(s), dev(log));
            p.series.push(if s == "C" { line.width(3) } else { line });
        }
    }
    let other = other_route(d).and_then(|r| Some((r, d.route_log(r)?)));
    if let Some((r, log)) = other {
        p.series.push(
            Series::line(
                &format!("{} (not reported as C)", strategy_label(d, r)),
                strategy_color(r),
                dev(log),
            )
            .dashed(),
        );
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
         direction of travel) on the virtual testbed, during the maneuver [0, t_f] and after it \
         (the servos hold the final command; strategy A has zero torque). The maximum tip \
         deviations of the strategies table are over [0, t_f] only. The paper measured A > 11 cm, \
         B 13 cm, C < 2.5 cm."
            .to_string();
    if let Some((r, _)) = other {
        caption.push_str(&format!(
            " Dashed: strategy C by the {} (testbed_{r}.csv), the route not reported as C.",
            route_label(r)
        ));
    }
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
                &strategy_label(d, s),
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
    let window = fit_window(d, &["hub_tf", "window_s"]);
    if let Some((w0, w1)) = window {
        p.bands.push(Band {
            x0: w0,
            x1: w1,
            label: format!("fit window {w0:.3}–{w1:.3} s"),
            color: palette::SKY,
        });
    }
    let mut panels = vec![p];
    let caption = match (tf, model) {
        (Some(h), Some(y)) => {
            panels[0].series.push(
                Series::line(
                    "model output, Eq. (8)",
                    palette::RED,
                    t.iter().copied().zip(y.iter().map(|v| DEG * v)).collect(),
                )
                .dashed(),
            );
            let mut e = Panel::new("time t, s", "encoder − model, deg");
            e.x_range = maneuver_window(d, log);
            // The residual inside the fit window only (outside it the model is not fitted).
            let resid: Vec<(f64, f64)> = log
                .samples
                .iter()
                .zip(&y)
                .map(|(s, m)| (s.t, DEG * (s.q1_enc - m)))
                .filter(|(t, _)| window.is_none_or(|(a, b)| *t >= a && *t <= b))
                .collect();
            let mut scale = String::new();
            if let Some((w0, w1)) = window {
                let inside = resid.iter().filter(|(t, _)| *t >= w0 && *t <= w1);
                let peak = inside.fold(0.0f64, |m, (_, v)| m.max(v.abs()));
                if peak > 0.0 && peak.is_finite() {
                    e.y_range = Some((-1.15 * peak, 1.15 * peak));
                    scale = " The residual is drawn inside the fit window only.".into();
                }
                e.bands.push(Band {
                    x0: w0,
                    x1: w1,
                    label: "fit window".into(),
                    color: palette::SKY,
                });
            }
            e.series
                .push(Series::line("encoder − model", palette::BLACK, resid));
            panels.push(e);
            format!(
                "Strategy B's hub command, the encoder angle, and the command filtered by the \
                 identified operator K(s + n₀)/(s² + d₁s + d₀) with K = {:.4}, n₀ = {:.1}, \
                 d₁ = {:.1}, d₀ = {:.1}, fitted on {} (shaded); lower panel: the fit residual.{scale}",
                h.k,
                h.n0,
                h.d1,
                h.d0,
                window.map_or("the window recorded in summary.json".into(), |(a, b)| format!(
                    "{a:.3}–{b:.3} s"
                )),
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
    // Both routes' commands when the folder has them, else strategy C's commands alone.
    let mut routes: Vec<(String, &crate::commands::JointCommands, RGBColor)> = C_ROUTES
        .iter()
        .filter_map(|r| {
            let c = d.route_commands.get(*r)?.get()?;
            Some((
                format!("θ_c by the {}", route_label(r)),
                c,
                strategy_color(r),
            ))
        })
        .collect();
    if routes.is_empty() {
        match d.commands_c.get() {
            Some(c) => routes.push((
                format!(
                    "θ_c of strategy C ({})",
                    d.c_route().map_or("method not recorded", route_label)
                ),
                c,
                palette::GREEN,
            )),
            None => {
                return missing(
                    name,
                    title,
                    format!(
                    "{}; it is written by the precompensation stage (`flexslew precompensate`).",
                    d.commands_c.problem("commands_C.csv").unwrap_or_default()
                ),
                )
            }
        }
    }
    let q = |s: &TrajectorySample| if joint == 0 { s.q1 } else { s.q2 };
    let qc = |c: &crate::commands::CommandSample| if joint == 0 { c.q1c } else { c.q2c };
    let mut p = optimal_joint_panel(tr, joint);
    let mut diff = Panel::new("time t, s", "θ_c − q*, deg");
    for (label, cmd, color) in &routes {
        p.series.push(
            Series::line(
                label,
                *color,
                cmd.samples.iter().map(|c| (c.t, DEG * qc(c))).collect(),
            )
            .dashed(),
        );
        diff.series.push(Series::line(
            label,
            *color,
            cmd.samples
                .iter()
                .map(|c| (c.t, DEG * (qc(c) - interp(tr, c.t, q))))
                .collect(),
        ));
    }
    let band = if joint == 1 { elbow_band(d) } else { None };
    if let Some(b) = band {
        p.bands.push(b.clone());
        diff.bands.push(b);
    }
    let elbow_method = d
        .summary_at(&["elbow", "method"])
        .and_then(|v| v.as_str())
        .map(|m| match m {
            "versine" => "Eq. (9), θ_c = θ_d[1 + K₂(1 − cos Ω(t − t₀))], inside the elbow's active window".to_string(),
            "window_inverse" => "the inverse of an Eq. (7) operator identified on the elbow, inside its active window".to_string(),
            other => format!("the method “{other}”"),
        });
    let identified = if joint == 0 {
        "the identified operators' route applies the inverse of the hub operator identified on \
         strategy B's log (Eq. 7, Table 2) to q₁*"
            .to_string()
    } else {
        format!(
            "the identified operators' route precompensates the elbow by {}",
            elbow_method.unwrap_or_else(|| "the elbow method recorded in summary.json".into())
        )
    };
    let mut caption = format!(
        "{} command beside the optimal history. Two routes to strategy C: {identified}; the \
         servo-model inverse inverts the known servo loop (Eq. 4, 5: the robot's K_p, K_D, rotor \
         inertia J_m and friction B_m) so that the PD law delivers the optimal torques.",
        if joint == 0 { "Hub" } else { "Elbow" }
    );
    let drawn: Vec<&str> = C_ROUTES
        .iter()
        .copied()
        .filter(|r| d.route_commands.get(*r).and_then(|l| l.get()).is_some())
        .collect();
    match (drawn.len(), d.c_route()) {
        (2, Some(c)) => caption.push_str(&format!(
            " Both are drawn (commands_C_identified.csv, commands_C_servo_model.csv); strategy C \
             is the {}.",
            route_label(c)
        )),
        (2, None) => caption.push_str(" Both are drawn."),
        _ => caption.push_str(" Only commands_C.csv is in the folder: its route is drawn."),
    }
    fig(name, title, caption, vec![p, diff], vec![3, 2], TALL)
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
    let c_label = strategy_label(d, "C");
    p.series.push(
        Series::line(
            &format!("encoder, {c_label}"),
            palette::GREEN,
            log_pts(log, |s| DEG * enc(s)),
        )
        .dashed(),
    );
    let other = other_route(d).and_then(|r| Some((r, d.route_log(r)?)));
    if let Some((r, olog)) = other {
        p.series.push(
            Series::line(
                &format!("encoder, {} (not reported)", strategy_label(d, r)),
                strategy_color(r),
                log_pts(olog, |s| DEG * enc(s)),
            )
            .dashed()
            .width(1),
        );
    }
    let tf = tr.duration();
    p.x_range = maneuver_window(d, log);
    let mut e = Panel::new("time t, s", "encoder − q*, deg");
    e.x_range = p.x_range;
    e.series.push(Series::line(
        &format!("tracking error, {c_label}"),
        palette::GREEN,
        log.samples
            .iter()
            .map(|s| (s.t, DEG * (enc(s) - interp(tr, s.t, q))))
            .collect(),
    ));
    e.hlines = vec![
        Mark::new(1.0, Some("paper: within ±1.0°"), palette::BLACK),
        Mark::new(-1.0, None, palette::BLACK),
    ];
    // The largest error on [0, t_f], flagged when beyond the paper's 1.0°.
    let worst = e.series[0]
        .points
        .iter()
        .filter(|(t, _)| *t <= tf + 1e-9)
        .fold(
            (0.0, 0.0f64),
            |m, &(t, v)| if v.abs() > m.1.abs() { (t, v) } else { m },
        );
    if worst.1.abs() > 1.0 {
        e.vlines.push(Mark::new(
            worst.0,
            Some(&format!(
                "max |error| on [0, t_f]: {:.2}° at {:.3} s, beyond 1.0°",
                worst.1.abs(),
                worst.0
            )),
            palette::RED,
        ));
    }
    let (lo, hi) = e.series[0]
        .points
        .iter()
        .filter(|(t, _)| e.x_range.is_none_or(|(a, b)| *t >= a && *t <= b))
        .fold((-1.2f64, 1.2f64), |(l, h), (_, v)| (l.min(*v), h.max(*v)));
    // Room above the curve for the legend.
    e.y_range = Some((lo - 0.08 * (hi - lo), hi + 0.6 * (hi - lo)));
    e.vlines.push(Mark::new(
        tf,
        Some(&format!("t_f = {tf:.3} s")),
        palette::GRAY,
    ));
    let mut caption = format!(
        "Encoder angle under strategy C ({}) beside the optimal joint history (after t_f the \
         optimal history is held at its final value). The paper's claim, joints within 1.0°, and \
         the strategies table's maximum joint error are over [0, t_f].",
        d.c_route().map_or("method not recorded", route_label)
    );
    if let Some((r, _)) = other {
        caption.push_str(&format!(
            " Thin dashed: the encoder under the route not reported as C, the {} \
             (testbed_{r}.csv); the lower panel shows C's error only.",
            route_label(r)
        ));
    }
    fig(name, title, caption, vec![p, e], vec![3, 2], TALL)
}

fn fig_modes(d: &RunData, robot: &Robot) -> Made {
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
    let colors = [palette::BLUE, palette::RED, palette::GREEN, palette::PURPLE];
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
    let nyquist = 0.5 * robot.sensors.sample_rate_hz;
    let shown: Vec<usize> = (0..shapes.len())
        .filter(|&k| m.frequencies_hz.get(k).is_none_or(|f| *f < nyquist))
        .take(4)
        .collect();
    for (c, &k) in shown.iter().enumerate() {
        let shape = &shapes[k];
        let with_s = m.node_s.len() == shape.len();
        let pts = mode_curve(shape, with_s.then_some(m.node_s.as_slice()));
        let peak = pts.iter().fold(0.0f64, |a, v| a.max(v.1.abs()));
        if peak == 0.0 || !peak.is_finite() {
            continue;
        }
        let sign = if pts.last().map_or(1.0, |v| v.1) < 0.0 {
            -1.0
        } else {
            1.0
        };
        let pts: Vec<(f64, f64)> = pts.iter().map(|(x, w)| (*x, sign * w / peak)).collect();
        let f = m.frequencies_hz.get(k).map_or(String::new(), |f| {
            if f.abs() < RIGID_HZ {
                ", rigid-body rotation".to_string()
            } else {
                format!(", {f:.2} Hz")
            }
        });
        let series = Series::line(&format!("mode {}{f}", k + 1), colors[c], pts);
        p.series
            .push(if c % 2 == 1 { series.dashed() } else { series });
    }
    if p.series.is_empty() {
        return missing(name, title, "modes.json holds no usable mode shape.".into());
    }
    p.hlines.push(Mark::new(0.0, None, palette::GRAY));
    // Room above the curves for the legend.
    p.y_range = Some((-1.1, 1.1 + 0.16 * p.series.len() as f64));
    let cond = m
        .condition
        .clone()
        .unwrap_or_else(|| "as written in modes.json".into());
    let above = m.frequencies_hz.iter().filter(|f| **f >= nyquist).count();
    let mut caption = format!(
        "Mode shapes of the linearized model ({cond}): transverse displacement of the \
         straight arm from the nodal slope shapes, drawn inside each element as the model's \
         quadratic position (the tangent interpolated linearly along the element), each scaled \
         to unit peak."
    );
    if above > 0 {
        caption.push_str(&format!(
            " Not drawn: {above} mode(s) at or above the servos' Nyquist frequency \
             ({nyquist:.0} Hz), listed separately in the modes table."
        ));
    }
    fig(name, title, caption, vec![p], vec![], WIDE)
}

/// Frequencies below this, Hz, are rigid-body motions (a free joint's rotation).
pub(crate) const RIGID_HZ: f64 = 0.01;

/// The transverse displacement of the straight arm for nodal slope amplitudes `phi` at arc
/// lengths `s` (node index when `None`): inside an element of length l the slope is linear,
/// w(ξ) = w_a + (ξ − ξ²/2l) φ_a + (ξ²/2l) φ_b (the position is quadratic); two nodes at the
/// same arc length (the elbow) join without an element.
pub(crate) fn mode_curve(phi: &[f64], s: Option<&[f64]>) -> Vec<(f64, f64)> {
    const SUB: usize = 8;
    let at = |i: usize| s.map_or(i as f64, |s| s[i]);
    let mut out = Vec::with_capacity(phi.len() * SUB);
    let mut w = 0.0;
    if !phi.is_empty() {
        out.push((at(0), 0.0));
    }
    for i in 1..phi.len() {
        let l = at(i) - at(i - 1);
        if l <= 0.0 {
            continue;
        }
        for k in 1..=SUB {
            let xi = l * k as f64 / SUB as f64;
            let c = xi * xi / (2.0 * l);
            out.push((at(i - 1) + xi, w + (xi - c) * phi[i - 1] + c * phi[i]));
        }
        w += 0.5 * l * (phi[i - 1] + phi[i]);
    }
    out
}

fn fig_residual(d: &RunData, line: ([f64; 2], [f64; 2])) -> Made {
    let (name, title) = ("residual_vibration", "Residual motion after t_f");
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
                    .push(Series::line(&strategy_label(d, s), strategy_color(s), pts));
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
        "Distance of the tip from the end point B after t_f (the strategies table's \
         “residual motion after t_f” is its maximum over the logged window). B and C: the servos \
         hold the final command, so what remains is vibration about B. A: zero torque after t_f, \
         so any joint rate left at t_f carries the arm away from B — a drift, not a vibration."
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
        fig_modes(d, robot),
        fig_residual(d, line),
        fig_convergence(d),
    ]
}

/// The optimizer's history from `optimize.json`: (index, phase, t_f, violation, optimality,
/// predicted gain / t_f).
type HistoryRow = (f64, String, f64, f64, f64, f64);

fn history(d: &RunData) -> Option<Vec<HistoryRow>> {
    let h = d.optimize.get()?.get("history")?.as_array()?;
    let num =
        |e: &serde_json::Value, k: &str| e.get(k).and_then(|v| v.as_f64()).unwrap_or(f64::NAN);
    let rows: Vec<HistoryRow> = h
        .iter()
        .enumerate()
        .map(|(i, e)| {
            let phase = e.get("phase").and_then(|p| p.as_str()).unwrap_or("?");
            let tf = num(e, "t_f");
            (
                i as f64,
                phase.to_string(),
                tf,
                num(e, "violation"),
                num(e, "optimality"),
                num(e, "gain") / tf,
            )
        })
        .collect();
    (!rows.is_empty()).then_some(rows)
}

fn phase_name(p: &str) -> &str {
    match p {
        "continuation" => "continuation (fixed-t_f solves)",
        "newton" => "Newton method",
        "quasi_newton" => "quasi-Newton method",
        other => other,
    }
}

fn phase_color(p: &str) -> RGBColor {
    match p {
        "continuation" => palette::GRAY,
        "newton" => palette::BLUE,
        _ => palette::RED,
    }
}

/// log₁₀ of a positive value (values at or below 1e-16 drawn at −16).
fn log10(v: f64) -> Option<f64> {
    v.is_finite().then(|| v.max(1e-16).log10())
}

/// The optimizer's convergence: t_f, the constraint violation and the optimality measure
/// against the iteration, each phase in its colour.
fn fig_convergence(d: &RunData) -> Made {
    let (name, title) = (
        "convergence",
        "Optimizer convergence: t_f, violation, optimality",
    );
    let Some(rows) = history(d) else {
        return missing(
            name,
            title,
            "optimize.json has no iteration history (`history`, written by flexslew 0.1 runs \
             from this version on)."
                .into(),
        );
    };
    let mut top = Panel::new("iteration (all phases, in order)", "final time t_f, s");
    let mut bottom = Panel::new("iteration (all phases, in order)", "log₁₀ of the measure");
    let mut phases: Vec<&str> = Vec::new();
    for r in &rows {
        if !phases.contains(&r.1.as_str()) {
            phases.push(&r.1);
        }
    }
    for p in &phases {
        let of = |f: &dyn Fn(&HistoryRow) -> Option<f64>| -> Vec<(f64, f64)> {
            rows.iter()
                .filter(|r| r.1 == *p)
                .filter_map(|r| f(r).map(|y| (r.0, y)))
                .collect()
        };
        let mut tf = of(&|r| r.2.is_finite().then_some(r.2));
        if let [(x, y)] = tf[..] {
            // One point (a continuation of one solve): a short segment, to be seen.
            tf = vec![(x - 0.5, y), (x + 0.5, y)];
        }
        if !tf.is_empty() {
            top.series
                .push(Series::line(phase_name(p), phase_color(p), tf));
        }
        let viol = of(&|r| log10(r.3));
        if !viol.is_empty() {
            bottom.series.push(Series::line(
                &format!("violation, {}", phase_name(p)),
                phase_color(p),
                viol,
            ));
        }
        let opt = of(&|r| log10(r.4));
        if !opt.is_empty() {
            bottom.series.push(
                Series::line(
                    &format!("optimality, {}", phase_name(p)),
                    phase_color(p),
                    opt,
                )
                .dashed(),
            );
        }
        let gain = of(&|r| log10(r.5));
        if !gain.is_empty() {
            bottom.series.push(
                Series::line(
                    &format!("predicted gain / t_f, {}", phase_name(p)),
                    palette::GREEN,
                    gain,
                )
                .dashed()
                .width(1),
            );
        }
    }
    if let Some(rb) = d.summary.get().and_then(|s| s.rigid_bound_t_f) {
        top.hlines
            .push(Mark::new(rb, Some("rigid-arm bound"), palette::BLACK));
    }
    // Room above the curves for the legend.
    let ys = bottom
        .series
        .iter()
        .flat_map(|s| s.points.iter().map(|p| p.1));
    let (lo, hi) = ys.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), y| {
        (a.min(y), b.max(y))
    });
    if lo.is_finite() && hi.is_finite() {
        bottom.y_range = Some((
            lo.floor() - 0.5,
            hi.ceil() + 0.6 * (hi.ceil() - lo.floor() + 1.0),
        ));
    }
    let newton_at = rows.iter().find(|r| r.1 != "continuation").map(|r| r.0);
    for p in [&mut top, &mut bottom] {
        if let Some(x) = newton_at {
            p.vlines.push(Mark::new(x, None, palette::GRAY));
        }
    }
    let solves = rows.iter().filter(|r| r.1 == "continuation").count();
    fig(
        name,
        title,
        format!(
            "Every iteration of the optimizer in order (optimize.json, `history`): {solves} \
             fixed-t_f solves of the continuation, which raise t_f until the path tolerance \
             and the rest rows can be met, then the Newton method's iterations (0 is its start), \
             which lower t_f with every iterate feasible. Bottom: log₁₀ of the constraint \
             violation (solid; the continuation's is its largest terminal row) and of the scaled \
             stationarity (dashed), and the Newton method's predicted decrease of t_f relative \
             to t_f (green; it converges when this falls below its gain tolerance with the \
             reduced Hessian positive definite, or when the stationarity meets its tolerance). \
             {} rows in all.",
            rows.len()
        ),
        vec![top, bottom],
        vec![],
        TALL,
    )
}
