//! `report.html`: one self-contained page (inline SVG figures, inline script and style, no
//! network) with the robot, the maneuver, the tables beside the paper's, the figures and
//! the arm animations.

use super::data::{route_label, Loaded, RunData, C_ROUTES, STRATEGIES};
use super::nodes::NodeFrames;
use super::summary::{paper_deviation, PAPER_ELBOW, PAPER_ELBOW_WINDOW, PAPER_HUB_TF};
use super::ReportSettings;
use crate::robot::{ElbowBranch, SegmentKind};
use crate::Robot;
use std::fmt::Write;

const SCRIPT: &str = include_str!("anim.js");

/// A figure as the page shows it.
pub(crate) enum Rendered {
    Figure {
        name: String,
        title: String,
        caption: String,
        svg: String,
    },
    Missing {
        name: String,
        title: String,
        note: String,
    },
}

/// The page and what it holds.
pub(crate) struct Page {
    pub html: String,
    pub animations: Vec<String>,
    pub notes: Vec<String>,
}

pub(crate) fn esc(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            '\'' => o.push_str("&#39;"),
            _ => o.push(c),
        }
    }
    o
}

fn fmt(v: Option<f64>, scale: f64, decimals: usize) -> String {
    match v {
        Some(x) if x.is_finite() => format!("{:.*}", decimals, x * scale),
        _ => "—".into(),
    }
}

/// A number with about four significant digits, without trailing zeros past the point.
fn sig(v: f64) -> String {
    let a = v.abs();
    if a > 0.0 && a < 1e-3 {
        return format!("{v:.2e}");
    }
    let d = if a >= 1000.0 {
        0
    } else if a >= 10.0 {
        2
    } else if a >= 1.0 {
        3
    } else {
        4
    };
    format!("{v:.d$}")
}

/// A compact JSON number (enough digits for 10 µm at arm scale).
fn jnum(x: f64) -> String {
    let s = format!("{x:.6}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" || s.is_empty() {
        "0".into()
    } else {
        s.into()
    }
}

const CSS: &str = r#"
body{font-family:"Liberation Sans",Arial,Helvetica,sans-serif;margin:0;color:#1d1d22;background:#f4f5f8;line-height:1.45}
header{background:#1f2a44;color:#fff;padding:22px 36px}
header h1{margin:0 0 4px;font-size:26px}
header p{margin:0;opacity:.85}
nav{background:#fff;border-bottom:1px solid #dde;padding:8px 36px;position:sticky;top:0;z-index:5;font-size:14px}
nav a{margin-right:14px;color:#1f4b99;text-decoration:none}
main{max-width:1100px;margin:0 auto;padding:10px 24px 60px}
section{background:#fff;border:1px solid #e0e2ea;border-radius:8px;padding:16px 22px;margin:18px 0}
h2{margin:4px 0 12px;font-size:21px;color:#1f2a44}
table{border-collapse:collapse;margin:8px 0 12px;font-size:14px}
th,td{border-bottom:1px solid #e4e6ee;padding:5px 10px;text-align:right}
th{background:#f0f2f7;font-weight:600}
td.l,th.l{text-align:left}
td.paper{color:#7a3b00;background:#fff8ef;white-space:nowrap}
section{scroll-margin-top:48px}
.notes{background:#fff6e5;border:1px solid #f0c36d;border-radius:6px;padding:8px 16px}
figure{margin:18px 0;padding:0}
figure .svgwrap svg{width:100%;height:auto;max-width:1000px;display:block;margin:0 auto}
figcaption{font-size:14px;color:#444;margin-top:6px}
figure.missing{border:2px dashed #d39b3a;background:#fffaf0;border-radius:8px;padding:10px 16px}
figure.missing h3{margin:2px 0 6px;font-size:16px}
.note{color:#8a4b00}
.anims{display:flex;flex-wrap:wrap;gap:18px}
.anim{flex:1 1 440px;max-width:660px}
.anim svg.arm{width:100%;height:auto;border:1px solid #dde;border-radius:6px;background:#fbfbfd}
.controls{display:flex;gap:10px;align-items:center;margin:6px 0;font-size:14px}
.controls input.slider{flex:1}
.controls button{min-width:86px}
.small{font-size:13px;color:#555}
.scroll{overflow-x:auto;max-width:100%}
table.strategies th,table.table2fit th,table.compare th{white-space:normal;vertical-align:bottom}
table.strategies,table.table2fit{font-size:13px}
table.strategies th,table.strategies td{padding:4px 6px}
tr.windows th{font-weight:400;font-style:italic;background:#f7f8fb}
td.mark{white-space:nowrap;font-weight:600}
table.compare td.paper,table.compare td{white-space:normal}
table.compare td.mark{white-space:nowrap}
table.compare td:first-child{min-width:9em}
td.met{color:#006b4e;background:#e8f6f0}
td.missed{color:#9a3a00;background:#fdeee4}
td.differs{color:#5a4a00;background:#f8f3dc}
td.alike{color:#1f4b99;background:#eaf1fb}
span.miss{color:#9a3a00;font-weight:600}
tr.failed td{color:#777;background:#f7f1ea}
tr.failed td.status{color:#9a3a00;font-weight:600}
span.notresult{font-style:italic}
.animgroup{margin:10px 0}
.animgroup .controls{position:sticky;top:38px;background:#fff;z-index:3;padding:4px 0}
code.hash{word-break:break-all}
nav{overflow-x:auto;white-space:nowrap}
"#;

fn robot_section(o: &mut String, robot: &Robot, given: bool) {
    let _ = writeln!(o, "<section id=\"robot\"><h2>Robot and maneuver</h2>");
    if !given {
        let _ = writeln!(
            o,
            "<p class=\"note\">No robot was given to the report; the table shows the embedded \
             default (the Sandia two-link arm). Pass the run's robot file with <code>--robot</code>.</p>"
        );
    }
    let _ = writeln!(
        o,
        "<p><b>{}</b>: {} segments, length {:.3} m (hub to elbow {:.3} m, elbow to tip {:.3} m).</p>",
        esc(&robot.name),
        robot.segments.len(),
        robot.length(),
        robot.inboard_length(),
        robot.outboard_length()
    );
    let _ = writeln!(
        o,
        "<table><tr><th class=l>segment</th><th class=l>kind</th><th>length, m</th>\
         <th>EI, N·m²</th><th>ρA, kg/m</th><th>elements</th></tr>"
    );
    for (i, s) in robot.segments.iter().enumerate() {
        let kind = match s.kind {
            SegmentKind::Link => "link",
            SegmentKind::Bracket => "bracket",
        };
        if i == robot.elbow {
            let _ = writeln!(
                o,
                "<tr><td class=l colspan=6><i>elbow joint (q₂)</i></td></tr>"
            );
        }
        let _ = writeln!(
            o,
            "<tr><td class=l>{}</td><td class=l>{kind}</td><td>{:.3}</td><td>{}</td><td>{:.3}</td><td>{}</td></tr>",
            esc(&s.name),
            s.length,
            sig(s.ei),
            s.mass_per_length,
            s.elements
        );
    }
    let _ = writeln!(o, "</table>");
    let _ = writeln!(
        o,
        "<table><tr><th class=l>joint</th><th>torque limit, N·m</th><th>rotor J_m, kg·m²</th>\
         <th>friction B_m, N·m·s</th><th>K_p, N·m/rad</th><th>K_D, N·m·s/rad</th></tr>"
    );
    for (j, name) in ["hub", "elbow"].iter().enumerate() {
        let (m, s) = (&robot.motors[j], &robot.servos[j]);
        let _ = writeln!(
            o,
            "<tr><td class=l>{name}</td><td>{:.2}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            m.torque_max, m.rotor_inertia, m.friction, s.kp, s.kd
        );
    }
    let _ = writeln!(o, "</table>");
    let m = &robot.maneuver;
    let branch = match m.elbow {
        ElbowBranch::Positive => "q₂ &gt; 0",
        ElbowBranch::Negative => "q₂ &lt; 0",
    };
    let _ = writeln!(
        o,
        "<p>Maneuver: rest to rest, the tip on the straight line from A = ({:.3}, {:.3}) m to \
         B = ({:.3}, {:.3}) m, elbow branch {branch}; control at {} Hz, encoders {} counts/rev.</p></section>",
        m.start[0], m.start[1], m.end[0], m.end[1], robot.sensors.sample_rate_hz, robot.sensors.encoder_counts_per_rev
    );
}

fn optimal_section(o: &mut String, d: &RunData, notes: &mut Vec<String>) {
    let _ = writeln!(o, "<section id=\"optimal\"><h2>Optimal trajectory</h2>");
    let s = d.summary.get();
    let tf = d.t_f();
    let rb = s.and_then(|s| s.rigid_bound_t_f);
    let mut rows: Vec<(String, String)> = vec![
        ("minimum time t_f, s".into(), fmt(tf, 1.0, 4)),
        ("rigid-arm time-optimal bound, s".into(), fmt(rb, 1.0, 4)),
        (
            "t_f above the rigid bound".into(),
            match (tf, rb) {
                (Some(t), Some(r)) if r > 0.0 => format!("{:+.2} %", 100.0 * (t / r - 1.0)),
                _ => "—".into(),
            },
        ),
    ];
    match &d.optimize {
        Loaded::Ok(v) => {
            let num = |k: &str| v.get(k).and_then(|x| x.as_f64());
            let flag = |k: &str| v.get(k).and_then(|x| x.as_bool());
            if let Some((st, reason)) = status_of(v, "status") {
                rows.push((
                    "status".into(),
                    match reason {
                        Some(r) => format!("{st} — {r}"),
                        None => st,
                    },
                ));
            }
            if let Some(c) = flag("converged") {
                rows.push((
                    "converged (every row met, optimality test passed)".into(),
                    if c { "yes" } else { "no" }.into(),
                ));
            }
            if let Some(f) = flag("feasible") {
                rows.push((
                    "feasible (every row met at the tolerance)".into(),
                    if f { "yes" } else { "no" }.into(),
                ));
            }
            if let Some(n) = num("iterations") {
                let cont: Option<f64> = v
                    .get("search")
                    .and_then(|x| x.as_array())
                    .map(|a| a.iter().filter_map(|x| x.get("iterations")?.as_f64()).sum());
                let rqp = num("rqp_iterations").unwrap_or(0.0);
                let split = match cont {
                    Some(c) if n - c - rqp >= 0.0 => format!(
                        " = {c:.0} Gauss–Newton iterations in the continuation's fixed-t_f solves + {:.0} \
                         Newton iterations + {rqp:.0} quasi-Newton iterations",
                        n - c - rqp
                    ),
                    _ => String::new(),
                };
                rows.push(("iterations, all phases".into(), format!("{n:.0}{split}")));
            }
            if let Some(search) = v.get("search").and_then(|x| x.as_array()) {
                let its: Vec<String> = search
                    .iter()
                    .filter_map(|x| x.get("iterations")?.as_u64().map(|n| n.to_string()))
                    .collect();
                rows.push((
                    "continuation: fixed-t_f solves (iterations each)".into(),
                    format!("{} ({})", search.len(), its.join(", ")),
                ));
            }
            if let Some((st, reason)) = status_of(v, "newton_status") {
                let n = num("newton_iterations")
                    .map_or(String::new(), |n| format!(", {n:.0} iterations"));
                rows.push((
                    "Newton method on Eq. (3)".into(),
                    format!(
                        "{st}{}{n}",
                        reason.map_or(String::new(), |r| format!(" — {r}"))
                    ),
                ));
            }
            if let Some((st, reason)) = status_of(v, "rqp_status") {
                let n =
                    num("rqp_iterations").map_or(String::new(), |n| format!(", {n:.0} iterations"));
                let text = match (st.as_str(), reason) {
                    ("skipped", None) => {
                        "not run (it runs only when the Newton method did not converge)".into()
                    }
                    (_, r) => format!("{st}{}{n}", r.map_or(String::new(), |r| format!(" — {r}"))),
                };
                rows.push(("quasi-Newton method (second solver)".into(), text));
            }
            if let Some(c) = v.get("constraints").and_then(|x| x.as_array()) {
                let worst = c
                    .iter()
                    .filter(|r| {
                        !r.get("name")
                            .and_then(|n| n.as_str())
                            .is_some_and(|n| n.contains("path"))
                    })
                    .filter_map(|r| r.get("value")?.as_f64())
                    .fold(0.0f64, |m, x| m.max(x.abs()));
                let viol = v
                    .get("violations")
                    .and_then(|x| x.as_array())
                    .map_or(0, |a| a.len());
                rows.push((
                    "constraint rows (largest equality residual; rows violated)".into(),
                    format!("{} ({worst:.1e}; {viol})", c.len()),
                ));
            }
            if let Some(rest) = v.get("rest").and_then(|x| x.as_str()) {
                let words = match rest {
                    "modal" => "modal: rigid-body mode rates and the low flexible modes at rest",
                    "joints" => "joints: the paper's Eq. (3), q̇ = 0 and q̈ = 0 at t_f",
                    "exact" => "exact: every nodal rate and element deformation zero",
                    other => other,
                };
                rows.push(("rest condition at t_f".into(), words.into()));
                if rest != "joints" {
                    let acc = v
                        .get("final_joint_accels")
                        .and_then(|x| x.as_array())
                        .map(|a| {
                            a.iter()
                                .filter_map(|x| x.as_f64())
                                .map(|x| format!("{x:.1}"))
                                .collect::<Vec<_>>()
                                .join(" / ")
                        });
                    rows.push((
                        "the paper's Eq. (3) joint conditions".into(),
                        format!(
                            "not imposed (this rest is not Eq. 3); joint accelerations at t_f, hub / elbow: {} rad/s²",
                            acc.unwrap_or_else(|| "—".into())
                        ),
                    ));
                }
            }
            if let Some(m) = v.get("constrained_modes_hz").and_then(|x| x.as_array()) {
                let f: Vec<String> = m
                    .iter()
                    .filter_map(|x| x.as_f64())
                    .map(|x| format!("{x:.2}"))
                    .collect();
                if !f.is_empty() {
                    rows.push(("flexible modes held at rest, Hz".into(), f.join(", ")));
                }
            }
            for (k, label, scale, unit) in [
                (
                    "path_max_m",
                    "design model: max distance from the line on [0, t_f]",
                    1000.0,
                    "mm",
                ),
                (
                    "path_rms_m",
                    "design model: RMS distance from the line on [0, t_f]",
                    1000.0,
                    "mm",
                ),
                (
                    "final_tip_error_m",
                    "design model: tip distance from B at t_f",
                    1000.0,
                    "mm",
                ),
                (
                    "residual_vibration_m",
                    "design model: residual motion after t_f (max distance from B)",
                    1000.0,
                    "mm",
                ),
                ("solve_seconds", "solve time", 1.0, "s"),
            ] {
                if let Some(x) = num(k) {
                    rows.push((format!("{label}, {unit}"), sig(x * scale)));
                }
            }
        }
        other => {
            if let Some(p) = other.problem("optimize.json") {
                notes.push(p);
            }
        }
    }
    let _ = writeln!(
        o,
        "<table class=optimizer><tr><th class=l>optimizer</th><th class=l>this run</th></tr>"
    );
    for (k, v) in &rows {
        let _ = writeln!(
            o,
            "<tr><td class=l>{}</td><td class=l>{}</td></tr>",
            esc(k),
            esc(v)
        );
    }
    let has_history = d
        .optimize
        .get()
        .and_then(|v| v.get("history"))
        .and_then(|h| h.as_array())
        .is_some_and(|h| !h.is_empty());
    let _ = writeln!(
        o,
        "</table><p class=small>Source: summary.json (t_f, rigid bound) and optimize.json. {}</p>",
        if has_history {
            "Every iteration (t_f, constraint violation, optimality) is in optimize.json's \
             <code>history</code> and plotted in <a href=\"#convergence\">the convergence figure</a>."
        } else {
            "This optimize.json has no iteration history, so no convergence plot is drawn."
        }
    );
    if let Some(c) = d
        .optimize
        .get()
        .and_then(|v| v.get("constraints"))
        .and_then(|x| x.as_array())
    {
        let _ = writeln!(
            o,
            "<details><summary>Constraint rows at the solution (optimize.json)</summary><table>\
             <tr><th class=l>row</th><th>value</th></tr>"
        );
        for r in c {
            let name = r.get("name").and_then(|x| x.as_str()).unwrap_or("?");
            let val = r.get("value").and_then(|x| x.as_f64());
            let _ = writeln!(
                o,
                "<tr><td class=l>{}</td><td>{}</td></tr>",
                esc(name),
                val.map_or("—".into(), |x| format!("{x:.2e}"))
            );
        }
        let _ = writeln!(o, "</table></details>");
    }
    let _ = writeln!(o, "</section>");
}

fn strategies_section(o: &mut String, d: &RunData) {
    let _ = writeln!(
        o,
        "<section id=\"strategies\"><h2>Straight-line tracking: strategies A, B, C</h2>"
    );
    let c_route = d.c_route();
    let _ = writeln!(
        o,
        "<p class=small>A: the optimal torques as current commands (open loop). B: PD servos \
         commanded with q*, q̇*. C: PD servos with precompensated commands, by one of two routes: \
         the <b>identified operators</b> only (the paper's route: Eq. 7 identified on B's log and \
         inverted for the hub, Eq. 9 or a windowed Eq. 7 inverse for the elbow; or the \
         learning route, repeated runs whose commands are corrected by those operators' inverse \
         applied to the measured error, whichever tracks better) or the \
         <b>servo-model inverse</b> (the known servo loop, Eq. 4–5, inverted so that it delivers \
         the optimal torques). The run keeps the route with the smaller maximum tip deviation as \
         C{}. Windows: maximum and RMS tip deviation and maximum joint error over the maneuver \
         [0, t_f]; tip error at t_f; residual motion is the largest tip distance from B over \
         [t_f, end of the log] (for A a drift, see the figure); saturation over the whole run. \
         Paper column in amber: measured on the Sandia hardware; the paper's C tracked both \
         joints within 1.0° (✗: a C joint beyond it). Source: summary.json \
         (strategies), computed from testbed_&lt;S&gt;.csv.</p>",
        match c_route {
            Some(r) => format!(": here the <b>{}</b>", route_label(r)),
            None => " (summary.json does not say which)".into(),
        }
    );
    let _ = writeln!(
        o,
        "<div class=scroll><table class=strategies><tr><th class=l>strategy</th>\
         <th>max tip deviation, cm</th><th class=paper>paper</th>\
         <th>RMS tip deviation, cm</th><th>tip error, mm</th>\
         <th>residual motion, mm</th>\
         <th>max joint error hub / elbow, deg</th>\
         <th>torque saturation hub / elbow, s</th></tr>\
         <tr class=windows><th class=l>window</th><th>[0, t_f]</th><th class=paper>[0, t_f]</th>\
         <th>[0, t_f]</th><th>at t_f</th><th>after t_f</th><th>[0, t_f]</th><th>whole run</th></tr>"
    );
    let summary = d.summary.get();
    let mut rows: Vec<(String, String)> = STRATEGIES
        .iter()
        .map(|s| (s.to_string(), super::figures::strategy_label(d, s)))
        .collect();
    for r in C_ROUTES {
        if summary.is_some_and(|x| x.strategies.contains_key(r)) && Some(r) != c_route {
            rows.push((
                r.to_string(),
                format!("C by the {} (not reported as C)", route_label(r)),
            ));
        }
    }
    if summary.is_some_and(|x| x.strategies.contains_key("hub_only")) {
        rows.push((
            "hub_only".into(),
            "hub precompensated only (intermediate step)".into(),
        ));
    }
    for (key, label) in &rows {
        let m = summary
            .and_then(|x| x.strategies.get(key))
            .cloned()
            .unwrap_or_default();
        let pair = |v: Option<[f64; 2]>, dec: usize, flag: bool| match v {
            Some([a, b]) => {
                let one = |x: f64| {
                    let t = fmt(Some(x), 1.0, dec);
                    if flag && x > 1.0 {
                        format!("<span class=miss title=\"beyond the paper's 1.0°\">{t}✗</span>")
                    } else {
                        t
                    }
                };
                format!("{} / {}", one(a), one(b))
            }
            None => "—".into(),
        };
        let is_c = key == "C" || C_ROUTES.contains(&key.as_str());
        let paper_key = if is_c { "C" } else { key.as_str() };
        let _ = writeln!(
            o,
            "<tr data-strategy=\"{}\"><td class=l>{}</td><td>{}</td><td class=paper>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            esc(key),
            esc(label),
            fmt(m.max_tip_deviation_m, 100.0, 2),
            paper_deviation(paper_key),
            fmt(m.rms_tip_deviation_m, 100.0, 2),
            fmt(m.final_tip_error_m, 1000.0, 2),
            fmt(m.residual_vibration_m, 1000.0, 2),
            pair(m.max_joint_error_deg, 2, is_c),
            pair(m.saturation_s, 3, false),
        );
    }
    let _ = writeln!(o, "</table></div>");
    if summary.is_none() {
        let _ = writeln!(
            o,
            "<p class=note>{}</p>",
            esc(&d.summary.problem("summary.json").unwrap_or_default())
        );
    }
    let _ = writeln!(o, "</section>");
}

/// A status field read defensively: a string, or an object with `status` (or `kind`) and
/// `reason`; a sibling `<key>_reason` or `reason` beside it also counts.
pub(crate) fn status_of(parent: &serde_json::Value, key: &str) -> Option<(String, Option<String>)> {
    let v = parent.get(key)?;
    let (status, mut reason) = match v {
        serde_json::Value::String(s) => (s.clone(), None),
        serde_json::Value::Object(m) => (
            m.get("status")
                .or_else(|| m.get("kind"))
                .and_then(|x| x.as_str())?
                .to_string(),
            m.get("reason").and_then(|x| x.as_str()).map(str::to_string),
        ),
        _ => return None,
    };
    if reason.is_none() {
        reason = parent
            .get(format!("{key}_reason"))
            .or_else(|| (key == "status").then(|| parent.get("reason")).flatten())
            .and_then(|x| x.as_str())
            .map(str::to_string);
    }
    Some((status, reason))
}

/// Poles, zero and DC gain of K(s + n₀)/(s² + d₁s + d₀), in words.
fn structure(k: f64, n0: f64, d1: f64, d0: f64) -> (String, String, String) {
    let disc = d1 * d1 - 4.0 * d0;
    let poles = if disc < 0.0 {
        let (re, im) = (-0.5 * d1, 0.5 * (-disc).sqrt());
        format!(
            "{} ± {}j (ω_n {}, ζ {:.3})",
            sig(re),
            sig(im),
            sig(d0.sqrt()),
            d1 / (2.0 * d0.sqrt())
        )
    } else {
        let r = disc.sqrt();
        format!("{}, {} (real)", sig(0.5 * (-d1 + r)), sig(0.5 * (-d1 - r)))
    };
    let dc = if d0 != 0.0 {
        format!("{:.4}", k * n0 / d0)
    } else {
        "∞".into()
    };
    (poles, sig(-n0), dc)
}

/// One operator's rows: coefficients into `coef`, structure and fit quality into `fit`.
fn tf_row(coef: &mut String, fit: &mut String, label: &str, class: &str, tf: &serde_json::Value) {
    // The paper's coefficients as it prints them; ours to about four significant digits.
    let c = |v: f64| {
        if class == "paper" {
            v.to_string()
        } else {
            sig(v)
        }
    };
    let g = |k: &str| tf.get(k).and_then(|v| v.as_f64());
    let (Some(k), Some(n0), Some(d1), Some(d0)) = (g("K"), g("n0"), g("d1"), g("d0")) else {
        let _ = writeln!(
            coef,
            "<tr><td class=l>{}</td><td colspan=4>—</td></tr>",
            esc(label)
        );
        return;
    };
    let (poles, zero, dc) = structure(k, n0, d1, d0);
    let window = tf
        .get("window_s")
        .and_then(|w| Some((w.get(0)?.as_f64()?, w.get(1)?.as_f64()?)))
        .map_or("—".into(), |(a, b)| format!("{a:.3}–{b:.3}"));
    let status = status_of(tf, "status").map_or_else(
        || g("iterations").map_or("—".into(), |n| format!("{n:.0} iterations")),
        |(s, r)| match r {
            Some(r) => format!("{s}: {r}"),
            None => s,
        },
    );
    let _ = writeln!(
        coef,
        "<tr class=\"{class}\"><td class=l>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
        esc(label),
        c(k),
        c(n0),
        c(d1),
        c(d0),
    );
    let _ = writeln!(
        fit,
        "<tr class=\"{class}\"><td class=l>{}</td><td class=l>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td class=l>{}</td></tr>",
        esc(label),
        esc(&poles),
        esc(&zero),
        dc,
        fmt(g("r2"), 1.0, 4),
        fmt(g("nrmse"), 1.0, 4),
        window,
        esc(&status)
    );
}

fn operators_section(o: &mut String, d: &RunData) {
    let s = d.summary.get();
    let _ = writeln!(
        o,
        "<section id=\"tables\"><h2>Identified operators (Tables 2 and 3)</h2>"
    );
    let _ = writeln!(
        o,
        "<p class=small>Eq. (7): θ_m/θ_c = K(s + n₀)/(s² + d₁s + d₀). The hub's is fitted to \
         strategy B's encoder log over the fit window. Raw coefficients of two fits can differ \
         widely while the operators agree (or the reverse), so the structure is compared too: \
         poles, zero, DC gain K n₀/d₀, and the fit quality (R², NRMSE: RMS error over the \
         measured range). The paper's values are for its hardware (its structure computed here \
         from its coefficients; it gives no fit quality); ours are for the virtual testbed. \
         Source: summary.json (hub_tf, elbow.identified_tf).</p>"
    );
    let (mut coef, mut fit) = (String::new(), String::new());
    match d.summary_at(&["hub_tf"]) {
        Some(v) => tf_row(&mut coef, &mut fit, "hub, ours", "ours", v),
        None => {
            let _ = writeln!(
                coef,
                "<tr><td class=l>hub, ours</td><td colspan=4>— (no hub_tf in summary.json)</td></tr>"
            );
        }
    }
    let paper = serde_json::json!({
        "K": PAPER_HUB_TF.k, "n0": PAPER_HUB_TF.n0, "d1": PAPER_HUB_TF.d1, "d0": PAPER_HUB_TF.d0
    });
    tf_row(&mut coef, &mut fit, "hub, paper", "paper", &paper);
    if let Some(v) = d
        .summary_at(&["elbow", "identified_tf"])
        .filter(|v| v.is_object())
    {
        tf_row(&mut coef, &mut fit, "elbow, ours (windowed fit)", "ours", v);
    }
    let _ = writeln!(
        o,
        "<div class=scroll><table class=table2><tr><th class=l>Table 2</th><th>K</th><th>n₀</th>\
         <th>d₁</th><th>d₀</th></tr>{coef}</table></div>\
         <div class=scroll><table class=table2fit><tr><th class=l>structure, fit</th>\
         <th class=l>poles, rad/s</th><th>zero, rad/s</th><th>DC gain</th><th>R²</th><th>NRMSE</th>\
         <th>fit window, s</th><th class=l>status</th></tr>{fit}</table></div>"
    );
    if let Some(h) = s.and_then(|s| s.hub_tf) {
        let ours_complex = h.d1 * h.d1 < 4.0 * h.d0;
        let paper_complex = PAPER_HUB_TF.d1 * PAPER_HUB_TF.d1 < 4.0 * PAPER_HUB_TF.d0;
        let _ = writeln!(
            o,
            "<p class=small>Structure: ours has {} poles, the paper's {} poles; DC gains {:.3} (ours) \
             and {:.3} (paper).</p>",
            if ours_complex { "a complex pair of" } else { "two real" },
            if paper_complex { "a complex pair of" } else { "two real" },
            h.k * h.n0 / h.d0,
            PAPER_HUB_TF.k * PAPER_HUB_TF.n0 / PAPER_HUB_TF.d0
        );
    }
    let e = s.and_then(|s| s.elbow.clone()).unwrap_or_default();
    // As printed in the paper's Table 3.
    let paper = [
        PAPER_ELBOW[0].to_string(),
        format!("{:.1}", PAPER_ELBOW[1]),
        PAPER_ELBOW[2].to_string(),
    ];
    let w = |w: Option<[f64; 2]>| w.map_or("—".into(), |[a, b]| format!("{a:.3}–{b:.3}"));
    let search = d.summary_at(&["elbow", "search"]);
    let status = search.and_then(|v| status_of(v, "status"));
    let converged = status
        .as_ref()
        .is_some_and(|(s, _)| s == "Converged" || s == "converged");
    let evals = search
        .and_then(|v| v.get("evaluations")?.as_u64())
        .map_or(String::new(), |n| format!(" after {n} evaluations"));
    let best = search
        .and_then(|v| v.get("best_error_deg")?.as_f64())
        .map_or(String::new(), |x| format!("; best max elbow error {x:.2}°"));
    let start = search
        .and_then(|v| {
            v.get("start_objective_deg")
                .or_else(|| v.get("start_error_deg"))?
                .as_f64()
        })
        .map_or(String::new(), |x| {
            format!(" (objective at the start {x:.2}°)")
        });
    let status_text = match &status {
        None => "— (no search status in summary.json)".to_string(),
        Some((st, reason)) => {
            let why = match (st.as_str(), reason) {
                (_, Some(r)) => format!(": {r}"),
                ("MaxEvaluations" | "max_evaluations", None) => {
                    ": the evaluation limit was reached".into()
                }
                ("Flat" | "flat", None) => ": the error did not change across the simplex".into(),
                _ => String::new(),
            };
            format!("{st}{why}{evals}{best}{start}")
        }
    };
    let (class, values) = if converged || status.is_none() {
        (
            "ours",
            [fmt(e.k2, 1.0, 4), fmt(e.omega, 1.0, 3), fmt(e.t0, 1.0, 3)],
        )
    } else {
        let p = |v: String| {
            format!("<span class=notresult title=\"the search's last best point, not a converged result\">({v})</span>")
        };
        (
            "failed",
            [
                p(fmt(e.k2, 1.0, 4)),
                p(fmt(e.omega, 1.0, 3)),
                p(fmt(e.t0, 1.0, 3)),
            ],
        )
    };
    let method = d
        .summary_at(&["elbow", "method"])
        .and_then(|v| v.as_str())
        .map(|m| match m {
            "versine" => "Eq. (9)".to_string(),
            "window_inverse" => "the windowed Eq. (7) inverse (not Eq. 9)".to_string(),
            other => other.to_string(),
        });
    let _ = writeln!(
        o,
        "<p class=small>Elbow, Eq. (9): θ_c = θ_d[1 + K₂(1 − cos Ω(t − t₀))] inside the elbow's \
         active window, θ_c = θ_d outside it; K₂, Ω, t₀ by a bounded search that minimizes the \
         maximum elbow error on [0, t_f] on short testbed runs. Source: summary.json (elbow).</p>\
         <div class=scroll><table class=table3><tr><th class=l>Table 3</th><th>K₂</th><th>Ω, rad/s</th><th>t₀, s</th><th>window, s</th><th class=l>search status</th></tr>\
         <tr class={class}><td class=l>ours</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td class='l status'>{}</td></tr>\
         <tr><td class='l paper'>paper</td><td class=paper>{}</td><td class=paper>{}</td><td class=paper>{}</td><td class=paper>{}</td><td class='l paper'>—</td></tr></table></div>",
        values[0],
        values[1],
        values[2],
        w(e.window_s),
        esc(&status_text),
        paper[0],
        paper[1],
        paper[2],
        w(Some(PAPER_ELBOW_WINDOW))
    );
    if !converged && status.is_some() {
        let _ = writeln!(
            o,
            "<p class=\"note failed-note\">The Eq. (9) search did not converge ({}): the values in \
             parentheses are its best point when it stopped, not an identified result.</p>",
            esc(&status.as_ref().map_or(String::new(), |s| s.0.clone()))
        );
    }
    if let Some(c) = d
        .summary_at(&["elbow", "candidates"])
        .and_then(|v| v.as_array())
    {
        let _ =
            writeln!(
            o,
            "<p class=small>Elbow candidates of the identified route (short runs, [0, t_f]); the \
             route uses {}.</p><table><tr><th class=l>method</th><th>max elbow error, deg</th>\
             <th>max tip deviation, cm</th></tr>",
            esc(method.as_deref().unwrap_or("the one recorded in summary.json"))
        );
        for x in c {
            let name = x.get("method").and_then(|v| v.as_str()).unwrap_or("?");
            let _ = writeln!(
                o,
                "<tr><td class=l>{}</td><td>{}</td><td>{}</td></tr>",
                esc(name),
                fmt(
                    x.get("max_elbow_error_deg").and_then(|v| v.as_f64()),
                    1.0,
                    2
                ),
                fmt(
                    x.get("max_tip_deviation_m").and_then(|v| v.as_f64()),
                    100.0,
                    2
                )
            );
        }
        let _ = writeln!(o, "</table>");
    }
    let _ = writeln!(o, "</section>");
}

fn modes_section(o: &mut String, d: &RunData, robot: &Robot) {
    let _ = writeln!(o, "<section id=\"modes\"><h2>Modes</h2>");
    match d.modes.get() {
        Some(m) if !m.frequencies_hz.is_empty() => {
            if let Some(c) = &m.describe() {
                let _ = writeln!(o, "<p class=small>{} (source: modes.json).</p>", esc(c));
            }
            let nyquist = 0.5 * robot.sensors.sample_rate_hz;
            let _ = writeln!(
                o,
                "<table class=modes><tr><th>mode</th><th>frequency, Hz</th><th class=l>kind</th></tr>"
            );
            let mut high = Vec::new();
            for (i, f) in m.frequencies_hz.iter().enumerate() {
                if *f >= nyquist {
                    high.push(format!("mode {} at {}", i + 1, fmt(Some(*f), 1.0, 1)));
                    continue;
                }
                let kind = if f.abs() < super::figures::RIGID_HZ {
                    "rigid-body rotation (a free joint), not a vibration"
                } else {
                    "flexible"
                };
                let _ = writeln!(
                    o,
                    "<tr><td>{}</td><td>{}</td><td class=l>{kind}</td></tr>",
                    i + 1,
                    fmt(Some(*f), 1.0, 3)
                );
            }
            let _ = writeln!(o, "</table>");
            if !high.is_empty() {
                let _ = writeln!(
                    o,
                    "<p class=small>Above the servos' Nyquist frequency ({nyquist:.0} Hz at {:.0} Hz \
                     sampling), not modes of interest for the maneuver (the stiff brackets' and \
                     the mesh's): {} Hz.</p>",
                    robot.sensors.sample_rate_hz,
                    esc(&high.join(", "))
                );
            }
        }
        _ => {
            let p = d
                .modes
                .problem("modes.json")
                .unwrap_or_else(|| "modes.json lists no frequency".into());
            let _ = writeln!(o, "<p class=note>Not available: {}.</p>", esc(&p));
        }
    }
    let _ = writeln!(o, "</section>");
}

/// The animation payload for one nodes file (frames thinned to at most 1500).
fn anim_json(
    id: &str,
    group: &str,
    label: &str,
    f: &NodeFrames,
    line: ([f64; 2], [f64; 2]),
    tf: Option<f64>,
    factor: f64,
) -> String {
    let step = f.times.len().div_ceil(1500).max(1);
    let idx: Vec<usize> = (0..f.times.len()).step_by(step).collect();
    let mut s = String::new();
    let _ = write!(
        s,
        "{{\"id\":\"{id}\",\"group\":\"{group}\",\"label\":\"{}\",\"factor\":{},",
        esc(label),
        jnum(factor)
    );
    let _ = write!(
        s,
        "\"parts\":{},\"elbow\":{},\"tf\":{},",
        serde_json::to_string(&f.link_ranges()).unwrap_or_else(|_| "[]".into()),
        match f.link_ranges().as_slice() {
            [first, _, ..] => first[1].to_string(),
            _ => "null".into(),
        },
        tf.map_or("null".into(), jnum)
    );
    let _ = write!(
        s,
        "\"line\":[[{},{}],[{},{}]],\"t\":[",
        jnum(line.0[0]),
        jnum(line.0[1]),
        jnum(line.1[0]),
        jnum(line.1[1])
    );
    let ts: Vec<String> = idx.iter().map(|&k| jnum(f.times[k])).collect();
    s.push_str(&ts.join(","));
    s.push_str("],\"frames\":[");
    let frames: Vec<String> = idx
        .iter()
        .map(|&k| {
            let v: Vec<String> = f.positions[k]
                .iter()
                .flat_map(|p| [jnum(p[0]), jnum(p[1])])
                .collect();
            format!("[{}]", v.join(","))
        })
        .collect();
    s.push_str(&frames.join(","));
    s.push_str("]}");
    s
}

fn anim_label(d: &RunData, name: &str) -> String {
    match name {
        "optimal" => "Optimal trajectory (design model)".into(),
        "A" | "B" | "C" => format!(
            "Strategy {} on the testbed",
            super::figures::strategy_label(d, name)
        ),
        other => format!("Run “{other}”"),
    }
}

fn controls_html(group: &str, label: &str) -> String {
    format!(
        "<div class=controls id=\"controls-{group}\" data-group=\"{group}\" aria-label=\"{}\">\
         <button class=play type=button>▶ Play</button>\
         <input class=slider type=range min=0 max=0 step=1 value=0 aria-label=\"time\">\
         <span class=tlabel>t = 0 s</span>\
         <label>bending <select class=factor>\
         <option value=1>×1 (true)</option><option value=5>×5</option><option value=10>×10</option>\
         <option value=20>×20</option><option value=50>×50</option></select></label></div>",
        esc(label)
    )
}

fn animation_section(
    o: &mut String,
    d: &RunData,
    robot: &Robot,
    factor: f64,
    notes: &mut Vec<String>,
) -> (Vec<String>, String) {
    let m = &robot.maneuver;
    let line = d.line((m.start, m.end));
    let _ = writeln!(o, "<section id=\"animation\"><h2>Animation of the arm</h2>");
    let _ = writeln!(
        o,
        "<p class=small>Links drawn through the nodal positions (blue), bending magnified by the \
         selected factor about each link's chord (the true shape in grey), the straight line A–B \
         (dashed) and the tip trace (vermillion). The testbed runs share one time slider and one \
         scale, so the arms can be compared at the same instant. Add <code>#t=0.4</code> to the \
         address to open at a given time.</p>"
    );
    let mut names = Vec::new();
    let mut payload = Vec::new();
    let mut blocks: Vec<(&str, Vec<String>)> = vec![("optimal", vec![]), ("testbed", vec![])];
    for (name, l) in &d.nodes {
        match l {
            Loaded::Ok(f) => {
                let id = format!("a{}", names.len());
                let label = anim_label(d, name);
                let group = if name == "optimal" {
                    "optimal"
                } else {
                    "testbed"
                };
                let html = format!(
                    "<div class=anim id=\"anim-{id}\" data-name=\"{}\" data-group=\"{group}\"><h3>{}</h3>\
                     <svg class=arm id=\"arm-{}\" xmlns=\"http://www.w3.org/2000/svg\" role=img aria-label=\"{}\"></svg></div>",
                    esc(name),
                    esc(&label),
                    esc(name),
                    esc(&label)
                );
                if let Some((_, v)) = blocks.iter_mut().find(|(g, _)| *g == group) {
                    v.push(html);
                }
                payload.push(anim_json(&id, group, &label, f, line, d.t_f(), factor));
                names.push(name.clone());
            }
            other => {
                if let Some(p) = other.problem(&format!("nodes_{name}.csv")) {
                    notes.push(p);
                }
            }
        }
    }
    for (group, items) in &blocks {
        if items.is_empty() {
            continue;
        }
        let label = if *group == "optimal" {
            "controls of the optimal trajectory's animation"
        } else {
            "controls shared by the testbed animations"
        };
        // The optimal trajectory's single animation carries its own heading.
        let head = if *group == "optimal" {
            String::new()
        } else {
            format!(
                "<h3 class=grouphead>The testbed runs ({} animations, one time slider, one scale)</h3>",
                items.len()
            )
        };
        let _ = writeln!(
            o,
            "<div class=animgroup id=\"group-{group}\">{head}{}<div class=anims>{}</div></div>",
            controls_html(group, label),
            items.join("")
        );
    }
    for want in ["optimal", "C"] {
        if !names.iter().any(|n| n == want) && !d.nodes.iter().any(|(n, _)| n == want) {
            let _ = writeln!(
                o,
                "<p class=note>No animation of {}: nodes_{want}.csv is not in the folder (written by `flexslew run`).</p>",
                if want == "optimal" { "the optimal trajectory" } else { "strategy C" }
            );
        }
    }
    let _ = writeln!(o, "</section>");
    (
        names,
        format!("[{}]", payload.join(",")).replace("</", "<\\/"),
    )
}

/// Build the page.
pub(crate) fn page(
    d: &RunData,
    robot: &Robot,
    settings: &ReportSettings,
    figs: &[Rendered],
) -> Page {
    let mut notes: Vec<String> = Vec::new();
    for (file, p) in [
        ("trajectory.csv", d.trajectory.problem("trajectory.csv")),
        ("commands_C.csv", d.commands_c.problem("commands_C.csv")),
        ("summary.json", d.summary.problem("summary.json")),
        ("modes.json", d.modes.problem("modes.json")),
    ] {
        let _ = file;
        notes.extend(p);
    }
    for (s, l) in &d.testbed {
        notes.extend(l.problem(&format!("testbed_{s}.csv")));
    }
    let mut body = String::new();
    robot_section(&mut body, robot, settings.robot.is_some());
    super::compare::section(&mut body, d, robot);
    optimal_section(&mut body, d, &mut notes);
    let (animations, payload) =
        animation_section(&mut body, d, robot, settings.deformation_factor, &mut notes);
    strategies_section(&mut body, d);
    operators_section(&mut body, d);
    modes_section(&mut body, d, robot);
    let _ = writeln!(body, "<section id=\"figures\"><h2>Figures</h2>");
    for f in figs {
        match f {
            Rendered::Figure {
                name,
                title,
                caption,
                svg,
            } => {
                let _ = writeln!(
                    body,
                    "<figure id=\"{}\" class=plot data-title=\"{}\"><div class=svgwrap>{svg}</div><figcaption>{}</figcaption></figure>",
                    esc(name),
                    esc(title),
                    esc(caption)
                );
            }
            Rendered::Missing { name, title, note } => {
                let _ = writeln!(
                    body,
                    "<figure id=\"{}\" class=missing><h3>{}</h3><p class=note>Not available: {}</p></figure>",
                    esc(name),
                    esc(title),
                    esc(note)
                );
            }
        }
    }
    let _ = writeln!(body, "</section>");
    let fig_list: Vec<(String, String)> = figs
        .iter()
        .filter_map(|f| match f {
            Rendered::Figure { name, title, .. } => Some((name.clone(), title.clone())),
            Rendered::Missing { .. } => None,
        })
        .collect();
    super::files::section(&mut body, d, settings, &fig_list);
    let folder = d
        .dir
        .file_name()
        .map_or_else(|| ".".to_string(), |n| n.to_string_lossy().into_owned());
    let mut o = String::new();
    let _ = writeln!(
        o,
        "<!DOCTYPE html><html lang=en><head><meta charset=utf-8>\
         <meta name=viewport content=\"width=device-width, initial-scale=1\">\
         <title>flexslew report — {}</title><style>{CSS}</style></head><body>",
        esc(&robot.name)
    );
    let _ = writeln!(
        o,
        "<header><h1>Minimum-time straight-line slew — {}</h1><p>flexslew report of the output \
         folder <code>{}</code>: the paper's figures and tables (Parker, Eisler, Feddema) beside this run's.</p></header>",
        esc(&robot.name),
        esc(&folder)
    );
    let _ = writeln!(
        o,
        "<nav><a href=\"#robot\">Robot</a><a href=\"#comparison\">Comparison</a><a href=\"#optimal\">Optimal t_f</a>\
         <a href=\"#animation\">Animation</a><a href=\"#strategies\">Strategies</a><a href=\"#tables\">Tables 2, 3</a>\
         <a href=\"#modes\">Modes</a><a href=\"#figures\">Figures</a><a href=\"#files\">Files</a></nav><main>"
    );
    if !notes.is_empty() {
        let _ = writeln!(
            o,
            "<section class=notes id=\"notes\"><b>Missing or unreadable inputs</b><ul>"
        );
        for n in &notes {
            let _ = writeln!(o, "<li>{}</li>", esc(n));
        }
        let _ = writeln!(o, "</ul></section>");
    }
    o.push_str(&body);
    let _ = writeln!(
        o,
        "</main><script type=\"application/json\" id=\"anim-data\">{payload}</script><script>{SCRIPT}</script></body></html>"
    );
    Page {
        html: o,
        animations,
        notes,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn escaping_and_numbers() {
        assert_eq!(
            esc("<a href=\"x\">&'"),
            "&lt;a href=&quot;x&quot;&gt;&amp;&#39;"
        );
        assert_eq!(jnum(0.5), "0.5");
        assert_eq!(jnum(-0.0000001), "0");
        assert_eq!(jnum(2.0), "2");
        assert_eq!(jnum(-1.2345678), "-1.234568");
        assert_eq!(sig(0.00000165), "1.65e-6");
        assert_eq!(sig(2583.3), "2583");
    }

    #[test]
    fn status_fields_read_defensively() {
        let v = serde_json::json!({"status": "MaxEvaluations"});
        assert_eq!(
            status_of(&v, "status"),
            Some(("MaxEvaluations".into(), None))
        );
        let v = serde_json::json!({"status": {"status": "Stalled", "reason": "no progress"}});
        assert_eq!(
            status_of(&v, "status"),
            Some(("Stalled".into(), Some("no progress".into())))
        );
        let v =
            serde_json::json!({"rqp_status": "Skipped", "rqp_status_reason": "the SQP converged"});
        assert_eq!(
            status_of(&v, "rqp_status"),
            Some(("Skipped".into(), Some("the SQP converged".into())))
        );
        assert_eq!(status_of(&v, "status"), None);
        assert_eq!(status_of(&serde_json::json!({"status": 3}), "status"), None);
    }

    #[test]
    fn operator_structure() {
        // s² + 3s + 2 = (s + 1)(s + 2); DC gain K n₀/d₀.
        let (poles, zero, dc) = structure(2.0, 4.0, 3.0, 2.0);
        assert!(poles.contains("-1.000, -2.000 (real)"), "{poles}");
        assert_eq!((zero.as_str(), dc.as_str()), ("-4.000", "4.0000"));
        // s² + 2s + 5: -1 ± 2j, ω_n = √5, ζ = 1/√5.
        let (poles, _, _) = structure(1.0, 1.0, 2.0, 5.0);
        assert!(
            poles.contains("-1.000 ± 2.000j") && poles.contains("ζ 0.447"),
            "{poles}"
        );
    }
}
