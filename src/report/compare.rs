//! The "Comparison with the paper" section: each of the paper's results and claims beside
//! this run's, with the window of each metric and a mark (met, missed, differs), all
//! computed from the run's files.

use super::data::{route_label, RunData, C_ROUTES};
use super::html::esc;
use super::summary::{PAPER_ELBOW_WINDOW, PAPER_HUB_TF};
use crate::Robot;
use std::fmt::Write;

/// How a result compares with the paper's.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Mark {
    /// The paper's claim holds here.
    Met,
    /// The paper's claim does not hold here.
    Missed,
    /// Not a pass/fail claim; ours differs in kind or size.
    Differs,
    /// Not a pass/fail claim; ours is of the same kind.
    Alike,
    /// The run's files do not tell.
    Unknown,
}

impl Mark {
    fn html(self) -> &'static str {
        match self {
            Mark::Met => "<td class='mark met' data-mark=met>✓ met</td>",
            Mark::Missed => "<td class='mark missed' data-mark=missed>✗ missed</td>",
            Mark::Differs => "<td class='mark differs' data-mark=differs>≠ differs</td>",
            Mark::Alike => "<td class='mark alike' data-mark=alike>≈ alike</td>",
            Mark::Unknown => "<td class='mark' data-mark=unknown>— no data</td>",
        }
    }
}

fn cm(v: f64) -> String {
    format!("{:.2} cm", 100.0 * v)
}

/// Fractions of [0, t_f] with |τ| at its limit (within 1 %) and with |τ| below 10 % of it,
/// and the number of sign changes of τ among the samples beyond 10 %.
pub(crate) fn torque_shape(tau: &[(f64, f64)], limit: f64, t_f: f64) -> Option<(f64, f64, usize)> {
    let inside: Vec<f64> = tau
        .iter()
        .filter(|(t, _)| *t <= t_f + 1e-9)
        .map(|(_, v)| *v)
        .collect();
    if inside.len() < 3 || limit <= 0.0 {
        return None;
    }
    let n = inside.len() as f64;
    let at_limit = inside.iter().filter(|v| v.abs() >= 0.99 * limit).count() as f64 / n;
    let small = inside.iter().filter(|v| v.abs() <= 0.1 * limit).count() as f64 / n;
    let signs: Vec<f64> = inside
        .iter()
        .filter(|v| v.abs() > 0.1 * limit)
        .map(|v| v.signum())
        .collect();
    let switches = signs.windows(2).filter(|w| w[0] != w[1]).count();
    Some((at_limit, small, switches))
}

/// The kind of a hub torque history from [`torque_shape`]: a coast of at least 10 % of
/// t_f between saturated arcs makes it bang–coast–bang; saturated for at least half of
/// t_f without such a coast, bang–bang.
pub(crate) fn hub_kind(at_limit: f64, small: f64) -> &'static str {
    if small >= 0.1 && at_limit >= 0.2 {
        "bang–coast–bang"
    } else if at_limit >= 0.5 {
        "bang–bang"
    } else {
        "neither bang–bang nor bang–coast–bang"
    }
}

struct Row {
    what: String,
    paper: String,
    ours: String,
    window: String,
    mark: Mark,
}

fn row(what: &str, paper: &str, ours: String, window: &str, mark: Mark) -> Row {
    Row {
        what: what.into(),
        paper: paper.into(),
        ours,
        window: window.into(),
        mark,
    }
}

/// The comparison section.
pub(crate) fn section(o: &mut String, d: &RunData, robot: &Robot) {
    let _ = writeln!(
        o,
        "<section id=\"comparison\"><h2>Comparison with the paper</h2>\
         <p class=small>Each of the paper's results (measured on the Sandia hardware) beside this \
         run's (the virtual testbed), with the time window of each metric. ✓/✗: a claim of the \
         paper that holds or not here; ≈/≠: a shape or size of the same or of a different kind \
         (≈ when t_f is within 20 % of the paper's, A over 11 cm, B within 25 % of 13 cm, the \
         hub torque coasts below 10 % of its limit for at least 10 % of t_f between saturated \
         arcs, the elbow torque stays below 10 % of its limit for at least half of t_f, a \
         versine fits q₂* with R² ≥ 0.9, the hub operator's DC gain is within 5 % of the \
         paper's). t_f is this run's optimal final time.</p>"
    );
    let mut rows = Vec::new();
    let tf = d.t_f();
    let summary = d.summary.get();
    // t_f: the paper's elbow window 0.8–1.0 s ends at its t_f.
    let paper_tf = PAPER_ELBOW_WINDOW[1];
    rows.push(row(
        "minimum time t_f",
        &format!(
            "about {paper_tf:.1} s (implied by its elbow window {:.1}–{:.1} s, which ends the motion)",
            PAPER_ELBOW_WINDOW[0], PAPER_ELBOW_WINDOW[1]
        ),
        tf.map_or("—".into(), |t| {
            format!("{t:.3} s ({:+.0} % of {paper_tf:.1} s)", 100.0 * (t / paper_tf - 1.0))
        }),
        "—",
        match tf {
            Some(t) if (t / paper_tf - 1.0).abs() <= 0.2 => Mark::Alike,
            Some(_) => Mark::Differs,
            None => Mark::Unknown,
        },
    ));
    // Shapes of the optimal histories.
    let tr = d.trajectory.get();
    let shape = |joint: usize| {
        let tr = tr?;
        let t_f = tf?;
        let pts: Vec<(f64, f64)> = tr
            .samples
            .iter()
            .map(|s| (s.t, if joint == 0 { s.tau1 } else { s.tau2 }))
            .collect();
        torque_shape(&pts, robot.motors[joint].torque_max, t_f)
    };
    match shape(0) {
        Some((sat, small, sw)) => {
            let kind = hub_kind(sat, small);
            rows.push(row(
                "hub torque τ₁* (Fig. 3)",
                "bang–coast–bang",
                format!(
                    "{kind}: at the limit {:.0} % of t_f, below 10 % of it {:.0} %, {sw} sign change(s)",
                    100.0 * sat,
                    100.0 * small
                ),
                "[0, t_f]",
                if kind == "bang–coast–bang" {
                    Mark::Alike
                } else {
                    Mark::Differs
                },
            ));
        }
        None => rows.push(row(
            "hub torque τ₁* (Fig. 3)",
            "bang–coast–bang",
            "—".into(),
            "[0, t_f]",
            Mark::Unknown,
        )),
    }
    match shape(1) {
        Some((_, small, _)) => rows.push(row(
            "elbow torque τ₂* (Fig. 4)",
            "near zero for most of the trajectory",
            format!(
                "below 10 % of the elbow limit ({:.2} N·m) for {:.0} % of t_f",
                robot.motors[1].torque_max,
                100.0 * small
            ),
            "[0, t_f]",
            if small >= 0.5 {
                Mark::Alike
            } else {
                Mark::Differs
            },
        )),
        None => rows.push(row(
            "elbow torque τ₂* (Fig. 4)",
            "near zero for most of the trajectory",
            "—".into(),
            "[0, t_f]",
            Mark::Unknown,
        )),
    }
    let r2 = d
        .optimize
        .get()
        .and_then(|v| v.get("shape")?.get("q2_versine_r2")?.as_f64());
    rows.push(row(
        "elbow angle q₂* (Fig. 6)",
        "similar to a versine 1 − cos Ωt",
        r2.map_or("— (no shape in optimize.json)".into(), |r| {
            format!("R² of a versine fit q₂(0) + c(1 − cos 2πt/t_f): {r:.3}")
        }),
        "[0, t_f]",
        match r2 {
            Some(r) if r >= 0.9 => Mark::Alike,
            Some(_) => Mark::Differs,
            None => Mark::Unknown,
        },
    ));
    // Tip deviations.
    let metric = |s: &str| summary.and_then(|x| x.strategies.get(s)).cloned();
    let dev = |s: &str| metric(s).and_then(|m| m.max_tip_deviation_m);
    let c_route = d.c_route();
    let c_name = |s: &str| -> String {
        match s {
            "C" => format!("C ({})", c_route.map_or("method not recorded", route_label)),
            r if C_ROUTES.contains(&r) => format!("C by the {}", route_label(r)),
            other => other.to_string(),
        }
    };
    rows.push(row(
        "max tip deviation, A (open-loop torques)",
        "over 11 cm",
        dev("A").map_or("—".into(), cm),
        "[0, t_f]",
        match dev("A") {
            Some(v) if v > 0.11 => Mark::Alike,
            Some(_) => Mark::Differs,
            None => Mark::Unknown,
        },
    ));
    rows.push(row(
        "max tip deviation, B (PD servos on q*)",
        "13 cm",
        dev("B").map_or("—".into(), cm),
        "[0, t_f]",
        match dev("B") {
            Some(v) if (v / 0.13 - 1.0).abs() <= 0.25 => Mark::Alike,
            Some(_) => Mark::Differs,
            None => Mark::Unknown,
        },
    ));
    let mut c_keys = vec!["C".to_string()];
    for r in C_ROUTES {
        if metric(r).is_some() && Some(r) != c_route {
            c_keys.push(r.to_string());
        }
    }
    for k in &c_keys {
        let what = format!("max tip deviation, {}", c_name(k));
        rows.push(row(
            &what,
            "less than 2.5 cm",
            dev(k).map_or("—".into(), cm),
            "[0, t_f]",
            match dev(k) {
                Some(v) if v < 0.025 => Mark::Met,
                Some(_) => Mark::Missed,
                None => Mark::Unknown,
            },
        ));
    }
    let (a, b, c) = (dev("A"), dev("B"), dev("C"));
    rows.push(row(
        "C tracks the line better than A and B",
        "yes (Fig. 7)",
        match (a, b, c) {
            (Some(a), Some(b), Some(c)) => format!("C {} vs A {}, B {}", cm(c), cm(a), cm(b)),
            _ => "—".into(),
        },
        "[0, t_f]",
        match (a, b, c) {
            (Some(a), Some(b), Some(c)) if c < a && c < b => Mark::Met,
            (Some(_), Some(_), Some(_)) => Mark::Missed,
            _ => Mark::Unknown,
        },
    ));
    for k in &c_keys {
        let j = metric(k).and_then(|m| m.max_joint_error_deg);
        for (i, joint) in ["hub", "elbow"].iter().enumerate() {
            let what = format!("{joint} joint tracking, {} (Figs. 11, 12)", c_name(k));
            rows.push(row(
                &what,
                "within 1.0°",
                j.map_or("—".into(), |v| format!("max |encoder − q*| {:.2}°", v[i])),
                "[0, t_f]",
                match j {
                    Some(v) if v[i] <= 1.0 => Mark::Met,
                    Some(_) => Mark::Missed,
                    None => Mark::Unknown,
                },
            ));
        }
    }
    let dc = |k: f64, n0: f64, d0: f64| k * n0 / d0;
    let ours_dc = summary.and_then(|s| s.hub_tf).map(|h| dc(h.k, h.n0, h.d0));
    rows.push(row(
        "hub operator DC gain, Eq. (7) (Table 2)",
        &format!(
            "K n₀/d₀ = {:.3}",
            dc(PAPER_HUB_TF.k, PAPER_HUB_TF.n0, PAPER_HUB_TF.d0)
        ),
        ours_dc.map_or("—".into(), |g| format!("{g:.3}")),
        "fit window (Table 2)",
        match ours_dc {
            Some(g)
                if (g / dc(PAPER_HUB_TF.k, PAPER_HUB_TF.n0, PAPER_HUB_TF.d0) - 1.0).abs()
                    <= 0.05 =>
            {
                Mark::Alike
            }
            Some(_) => Mark::Differs,
            None => Mark::Unknown,
        },
    ));
    let _ = writeln!(
        o,
        "<div class=scroll><table class=compare><tr><th class=l>result</th><th class='l paper'>paper</th>\
         <th class=l>this run</th><th class=l>window</th><th class=l>mark</th></tr>"
    );
    for r in &rows {
        let _ = writeln!(
            o,
            "<tr><td class=l>{}</td><td class='l paper'>{}</td><td class=l>{}</td><td class=l>{}</td>{}</tr>",
            esc(&r.what),
            esc(&r.paper),
            esc(&r.ours),
            esc(&r.window),
            r.mark.html()
        );
    }
    let _ = writeln!(o, "</table></div>");
    why_a(o, d, robot, a);
    let _ = writeln!(o, "</section>");
}

/// Why strategy A fares differently here than on the paper's hardware, from the robot
/// the run used.
fn why_a(o: &mut String, d: &RunData, robot: &Robot, a: Option<f64>) {
    let Some(a) = a else { return };
    let better = a < 0.11;
    let t = &robot.truth;
    let _ = writeln!(
        o,
        "<p><b>Strategy A {} here than on the paper's hardware</b> ({} against over 11 cm). \
         The paper attributes A's error to the actuator dynamics of Eq. (4), which its \
         optimization leaves out. The testbed's truth model is the optimizer's arm model with \
         the same stiffness, masses and lengths (no parameter error), re-meshed to {} elements \
         per link, with bending damping η = {} s and the motors' rotor inertia J_m ({} / {} \
         kg·m²) and viscous friction B_m ({} / {} N·m·s, hub / elbow) added; it has no Coulomb \
         friction, no backlash and an ideal current amplifier. Open-loop torques therefore meet \
         nearly the plant they were computed for; what remains of A's error comes from J_m, B_m, \
         the finer mesh, the damping and the servo rate's zero-order hold of the torques.{}</p>",
        if better {
            "is far better"
        } else {
            "is no better"
        },
        cm(a),
        t.elements_per_link,
        t.damping,
        robot.motors[0].rotor_inertia,
        robot.motors[1].rotor_inertia,
        robot.motors[0].friction,
        robot.motors[1].friction,
        if d.route_log("C_identified").is_some() {
            " The identified route to C fits Eq. (7)–(9) to this plant's logs, as the paper did \
             to its hardware's."
        } else {
            ""
        }
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn torque_kinds() {
        // Saturated, coasting at zero, saturated the other way.
        let bcb: Vec<(f64, f64)> = (0..=100)
            .map(|i| {
                let t = i as f64 / 100.0;
                (
                    t,
                    if t < 0.35 {
                        7.0
                    } else if t < 0.65 {
                        0.0
                    } else {
                        -7.0
                    },
                )
            })
            .collect();
        let (sat, small, sw) = torque_shape(&bcb, 7.0, 1.0).unwrap();
        assert!((sat - 0.7).abs() < 0.02 && (small - 0.3).abs() < 0.02 && sw == 1);
        assert_eq!(hub_kind(sat, small), "bang–coast–bang");
        let bb: Vec<(f64, f64)> = (0..=100)
            .map(|i| (i as f64 / 100.0, if i < 50 { 7.0 } else { -7.0 }))
            .collect();
        let (sat, small, sw) = torque_shape(&bb, 7.0, 1.0).unwrap();
        assert_eq!((sat, small, sw), (1.0, 0.0, 1));
        assert_eq!(hub_kind(sat, small), "bang–bang");
        // Samples after t_f do not count.
        let (sat, _, _) = torque_shape(&bb, 7.0, 0.3).unwrap();
        assert_eq!(sat, 1.0);
    }
}
