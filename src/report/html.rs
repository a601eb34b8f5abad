//! `report.html`: one self-contained page (inline SVG figures, inline script and style, no
//! network) with the robot, the maneuver, the tables beside the paper's, the figures and
//! the arm animations.

use super::data::{Loaded, RunData, STRATEGIES};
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

fn scalar_rows(
    prefix: &str,
    v: &serde_json::Value,
    rows: &mut Vec<(String, String)>,
    depth: usize,
) {
    match v {
        serde_json::Value::Object(map) if depth < 2 => {
            for (k, x) in map {
                let key = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                scalar_rows(&key, x, rows, depth + 1);
            }
        }
        serde_json::Value::Number(n) => rows.push((prefix.into(), n.to_string())),
        serde_json::Value::String(s) => rows.push((prefix.into(), s.clone())),
        serde_json::Value::Bool(b) => rows.push((prefix.into(), b.to_string())),
        serde_json::Value::Array(a) if a.len() <= 4 && a.iter().all(|x| x.is_number()) => {
            let parts: Vec<String> = a.iter().map(|x| x.to_string()).collect();
            rows.push((prefix.into(), format!("[{}]", parts.join(", "))));
        }
        _ => {}
    }
}

fn optimal_section(o: &mut String, d: &RunData, notes: &mut Vec<String>) {
    let _ = writeln!(o, "<section id=\"optimal\"><h2>Optimal trajectory</h2>");
    let s = d.summary.get();
    let tf = d.t_f();
    let rb = s.and_then(|s| s.rigid_bound_t_f);
    let _ = writeln!(
        o,
        "<table><tr><th class=l></th><th>ours</th><th class=l>note</th></tr>\
         <tr><td class=l>minimum time t_f, s</td><td>{}</td><td class=l>default problem: reference ≈ 0.89 s (0.885 s without the joint-rate rows)</td></tr>\
         <tr><td class=l>rigid-arm time-optimal bound, s</td><td>{}</td><td class=l>≈ 0.87 s for the default arm and line</td></tr>\
         <tr><td class=l>t_f above the rigid bound</td><td>{}</td><td class=l></td></tr></table>",
        fmt(tf, 1.0, 4),
        fmt(rb, 1.0, 4),
        match (tf, rb) {
            (Some(t), Some(r)) if r > 0.0 => format!("{:+.2} %", 100.0 * (t / r - 1.0)),
            _ => "—".into(),
        }
    );
    match &d.optimize {
        Loaded::Ok(v) => {
            let mut rows = Vec::new();
            scalar_rows("", v, &mut rows, 0);
            if !rows.is_empty() {
                let _ = writeln!(
                    o,
                    "<details><summary>Optimizer summary (optimize.json)</summary><table>"
                );
                for (k, v) in rows.iter().take(60) {
                    let _ = writeln!(
                        o,
                        "<tr><td class=l>{}</td><td class=l>{}</td></tr>",
                        esc(k),
                        esc(v)
                    );
                }
                let _ = writeln!(o, "</table></details>");
            }
        }
        other => {
            if let Some(p) = other.problem("optimize.json") {
                notes.push(p);
            }
        }
    }
    let _ = writeln!(o, "</section>");
}

fn strategies_section(o: &mut String, d: &RunData) {
    let _ = writeln!(
        o,
        "<section id=\"strategies\"><h2>Straight-line tracking: strategies A, B, C</h2>"
    );
    let _ = writeln!(
        o,
        "<p class=small>A: the optimal torques as current commands (open loop). B: PD servos \
         commanded with q*, q̇*. C: PD servos with precompensated commands. Paper columns in \
         amber: measured on the Sandia hardware.</p>"
    );
    let _ = writeln!(
        o,
        "<table><tr><th class=l>strategy</th><th>max tip deviation, cm</th><th>paper</th>\
         <th>RMS deviation, cm</th><th>tip error at t_f, mm</th><th>residual vibration, mm</th>\
         <th>max joint error hub / elbow, deg</th><th>paper</th><th>torque saturation hub / elbow, s</th></tr>"
    );
    let summary = d.summary.get();
    for s in STRATEGIES {
        let m = summary
            .and_then(|x| x.strategies.get(s))
            .cloned()
            .unwrap_or_default();
        let pair = |v: Option<[f64; 2]>, dec: usize| match v {
            Some([a, b]) => format!("{} / {}", fmt(Some(a), 1.0, dec), fmt(Some(b), 1.0, dec)),
            None => "—".into(),
        };
        let _ = writeln!(
            o,
            "<tr><td class=l>{s}</td><td>{}</td><td class=paper>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td class=paper>{}</td><td>{}</td></tr>",
            fmt(m.max_tip_deviation_m, 100.0, 2),
            paper_deviation(s),
            fmt(m.rms_tip_deviation_m, 100.0, 2),
            fmt(m.final_tip_error_m, 1000.0, 2),
            fmt(m.residual_vibration_m, 1000.0, 2),
            pair(m.max_joint_error_deg, 2),
            if s == "C" { "within 1.0°" } else { "—" },
            pair(m.saturation_s, 3),
        );
    }
    let _ = writeln!(o, "</table>");
    if summary.is_none() {
        let _ = writeln!(
            o,
            "<p class=note>{}</p>",
            esc(&d.summary.problem("summary.json").unwrap_or_default())
        );
    }
    let _ = writeln!(o, "</section>");
}

fn operators_section(o: &mut String, d: &RunData) {
    let s = d.summary.get();
    let hub = s.and_then(|s| s.hub_tf);
    let _ = writeln!(
        o,
        "<section id=\"tables\"><h2>Identified operators (Tables 2 and 3)</h2>"
    );
    let _ = writeln!(
        o,
        "<p class=small>Hub, Eq. (7): θ_m/θ_c = K(s + n₀)/(s² + d₁s + d₀), fitted to strategy B's \
         encoder log. The paper's values are for its hardware; ours are for the virtual testbed.</p>\
         <table><tr><th class=l>Table 2</th><th>K</th><th>n₀</th><th>d₁</th><th>d₀</th></tr>\
         <tr><td class=l>ours</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>\
         <tr><td class='l paper'>paper</td><td class=paper>{}</td><td class=paper>{}</td><td class=paper>{}</td><td class=paper>{}</td></tr></table>",
        fmt(hub.map(|h| h.k), 1.0, 4),
        fmt(hub.map(|h| h.n0), 1.0, 1),
        fmt(hub.map(|h| h.d1), 1.0, 1),
        fmt(hub.map(|h| h.d0), 1.0, 1),
        PAPER_HUB_TF.k,
        PAPER_HUB_TF.n0,
        PAPER_HUB_TF.d1,
        PAPER_HUB_TF.d0
    );
    let e = s.and_then(|s| s.elbow.clone()).unwrap_or_default();
    // As printed in the paper's Table 3.
    let paper = [
        PAPER_ELBOW[0].to_string(),
        format!("{:.1}", PAPER_ELBOW[1]),
        PAPER_ELBOW[2].to_string(),
    ];
    let w = |w: Option<[f64; 2]>| w.map_or("—".into(), |[a, b]| format!("{a:.3}–{b:.3}"));
    let _ = writeln!(
        o,
        "<p class=small>Elbow, Eq. (9): θ_c = θ_d[1 + K₂(1 − cos Ω(t − t₀))] inside the elbow's \
         active window, θ_c = θ_d outside it.</p>\
         <table><tr><th class=l>Table 3</th><th>K₂</th><th>Ω, rad/s</th><th>t₀, s</th><th>window, s</th></tr>\
         <tr><td class=l>ours</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>\
         <tr><td class='l paper'>paper</td><td class=paper>{}</td><td class=paper>{}</td><td class=paper>{}</td><td class=paper>{}</td></tr></table>",
        fmt(e.k2, 1.0, 4),
        fmt(e.omega, 1.0, 3),
        fmt(e.t0, 1.0, 3),
        w(e.window_s),
        paper[0],
        paper[1],
        paper[2],
        w(Some(PAPER_ELBOW_WINDOW))
    );
    let _ = writeln!(o, "</section>");
}

fn modes_section(o: &mut String, d: &RunData) {
    let _ = writeln!(o, "<section id=\"modes\"><h2>Modes</h2>");
    match d.modes.get() {
        Some(m) if !m.frequencies_hz.is_empty() => {
            if let Some(c) = &m.describe() {
                let _ = writeln!(o, "<p class=small>{}</p>", esc(c));
            }
            let _ = writeln!(o, "<table><tr><th>mode</th><th>frequency, Hz</th></tr>");
            for (i, f) in m.frequencies_hz.iter().take(12).enumerate() {
                let _ = writeln!(
                    o,
                    "<tr><td>{}</td><td>{}</td></tr>",
                    i + 1,
                    fmt(Some(*f), 1.0, 3)
                );
            }
            let _ = writeln!(
                o,
                "</table><p class=small>Default arm, for comparison: clamped hub and locked elbow \
                 ≈ 1.85 and 5.1 Hz; clamped hub, free elbow ≈ 3.7 and 12 Hz.</p>"
            );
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
        "{{\"id\":\"{id}\",\"label\":\"{}\",\"factor\":{},",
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

fn anim_label(name: &str) -> String {
    match name {
        "optimal" => "Optimal trajectory (design model)".into(),
        "A" | "B" | "C" => format!("Strategy {name} on the testbed"),
        other => format!("Run “{other}”"),
    }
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
         (dashed) and the tip trace (orange). Add <code>#t=0.4</code> to the address to open at \
         a given time.</p>"
    );
    let mut names = Vec::new();
    let mut payload = Vec::new();
    let _ = writeln!(o, "<div class=anims>");
    for (name, l) in &d.nodes {
        match l {
            Loaded::Ok(f) => {
                let id = format!("a{}", names.len());
                let label = anim_label(name);
                let _ = writeln!(
                    o,
                    "<div class=anim id=\"anim-{id}\" data-name=\"{}\"><h3>{}</h3>\
                     <svg class=arm id=\"arm-{}\" xmlns=\"http://www.w3.org/2000/svg\" role=img aria-label=\"{}\"></svg>\
                     <div class=controls><button class=play type=button>▶ Play</button>\
                     <input class=slider type=range min=0 max=0 step=1 value=0 aria-label=\"time\">\
                     <span class=tlabel>t = 0 s</span>\
                     <label>bending <select class=factor>\
                     <option value=1>×1 (true)</option><option value=5>×5</option><option value=10>×10</option>\
                     <option value=20>×20</option><option value=50>×50</option></select></label></div></div>",
                    esc(name),
                    esc(&label),
                    esc(name),
                    esc(&label)
                );
                payload.push(anim_json(&id, &label, f, line, d.t_f(), factor));
                names.push(name.clone());
            }
            other => {
                if let Some(p) = other.problem(&format!("nodes_{name}.csv")) {
                    notes.push(p);
                }
            }
        }
    }
    let _ = writeln!(o, "</div>");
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
    optimal_section(&mut body, d, &mut notes);
    let (animations, payload) =
        animation_section(&mut body, d, robot, settings.deformation_factor, &mut notes);
    strategies_section(&mut body, d);
    operators_section(&mut body, d);
    modes_section(&mut body, d);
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
        "<nav><a href=\"#robot\">Robot</a><a href=\"#optimal\">Optimal t_f</a><a href=\"#animation\">Animation</a>\
         <a href=\"#strategies\">Strategies</a><a href=\"#tables\">Tables 2, 3</a><a href=\"#modes\">Modes</a>\
         <a href=\"#figures\">Figures</a></nav><main>"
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
    }
}
