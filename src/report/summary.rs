//! The terminal summary: strategies (Fig. 7's figures), the hub operator (Table 2) and the
//! elbow operator (Table 3), ours beside the paper's, in at most 80 columns.

use super::data::{HubTf, Summary};

/// The paper's Table 2 (hub operator of Eq. 7 identified on its hardware).
pub const PAPER_HUB_TF: HubTf = HubTf {
    k: 1.7211,
    n0: 2583.3,
    d1: 2081.5,
    d0: 4476.8,
};

/// The paper's Table 3 (elbow operator of Eq. 9): K₂, Ω (rad/s), t₀ (s).
pub(crate) const PAPER_ELBOW: [f64; 3] = [0.006, 5.0, 0.25];

/// The paper's active elbow window, s.
pub(crate) const PAPER_ELBOW_WINDOW: [f64; 2] = [0.8, 1.0];

/// The paper's maximum tip deviations per strategy.
pub(crate) fn paper_deviation(s: &str) -> &'static str {
    match s {
        "A" => "> 11 cm",
        "B" => "13 cm",
        "C" => "< 2.5 cm",
        _ => "",
    }
}

fn num(v: Option<f64>, scale: f64, decimals: usize) -> String {
    match v {
        Some(x) if x.is_finite() => format!("{:.*}", decimals, x * scale),
        _ => "-".into(),
    }
}

/// The summary as plain text, every line at most 80 characters.
pub fn summary_table(s: &Summary) -> String {
    let mut out = String::new();
    let mut line = |l: String| {
        out.push_str(l.trim_end());
        out.push('\n');
    };
    let tf = match (s.t_f, s.rigid_bound_t_f) {
        (Some(t), Some(r)) if r > 0.0 => format!(
            "optimal t_f {t:.4} s; rigid-arm bound {r:.4} s ({:+.1} %)",
            100.0 * (t / r - 1.0)
        ),
        (Some(t), _) => format!("optimal t_f {t:.4} s; rigid-arm bound unknown"),
        _ => "optimal t_f unknown (no t_f in summary.json)".into(),
    };
    line(tf);
    line(String::new());
    line(format!(
        "{:<8}{:>8}{:>8}{:>8}{:>8}{:>14}{:>13}{:>10}",
        "", "max dev", "rms dev", "final", "after", "joint err deg", "torque sat s", "paper"
    ));
    line(format!(
        "{:<8}{:>8}{:>8}{:>8}{:>8}{:>7}{:>7}{:>6}{:>7}{:>10}",
        "", "cm", "cm", "mm", "mm", "hub", "elbow", "hub", "elbow", "max dev"
    ));
    // C once per route when the summary has both (the reported one starred), else C.
    let method = s.extra.get("C_method").and_then(|v| v.as_str());
    let routes = [
        ("C_servo_model", "C srv", "servo_model"),
        ("C_identified", "C id.", "identified"),
    ];
    let both = routes
        .iter()
        .all(|(key, _, _)| s.strategies.contains_key(*key));
    let mut rows: Vec<(&str, String, &str)> = vec![("A", "A".into(), "A"), ("B", "B".into(), "B")];
    if both {
        for (key, label, m) in routes {
            let star = if method == Some(m) { "*" } else { "" };
            rows.push((key, format!("{label}{star}"), "C"));
        }
    } else {
        rows.push(("C", "C".into(), "C"));
    }
    for (name, label, paper) in rows {
        let Some(m) = s.strategies.get(name) else {
            line(format!(
                "{label:<8}{:>8}{:>54}",
                "-",
                paper_deviation(paper)
            ));
            continue;
        };
        let j = |i: usize| m.max_joint_error_deg.map(|v| v[i]);
        let sat = |i: usize| m.saturation_s.map(|v| v[i]);
        line(format!(
            "{:<8}{:>8}{:>8}{:>8}{:>8}{:>7}{:>7}{:>6}{:>7}{:>10}",
            label,
            num(m.max_tip_deviation_m, 100.0, 2),
            num(m.rms_tip_deviation_m, 100.0, 2),
            num(m.final_tip_error_m, 1000.0, 2),
            num(m.residual_vibration_m, 1000.0, 2),
            num(j(0), 1.0, 2),
            num(j(1), 1.0, 2),
            num(sat(0), 1.0, 2),
            num(sat(1), 1.0, 2),
            paper_deviation(paper),
        ));
    }
    line("max/rms dev: tip from the line on [0, t_f]; final: tip to B at t_f; after:".into());
    line("largest tip distance from B after t_f (drift and vibration); joint errors".into());
    line("on [0, t_f]. A open-loop torques; B PD servos on q*; C precompensated.".into());
    if both {
        line("C srv: servo-model inverse; C id.: identified operators only (the".into());
        line("paper's Eq. 7-9 step, or repeated runs corrected by their inverse:".into());
        line(format!(
            "C_identified_route in summary.json); * is the one reported as C.{}",
            if method.is_none() {
                " (not recorded)"
            } else {
                ""
            }
        ));
    }
    line("Paper: C joints within 1.0 deg (its hardware; the paper's C is C id.).".into());
    line(String::new());
    line(format!(
        "{:<26}{:>10}{:>12}{:>12}{:>12}",
        "hub operator (Table 2)", "K", "n0", "d1", "d0"
    ));
    let hub = |label: &str, h: Option<HubTf>| {
        format!(
            "{:<26}{:>10}{:>12}{:>12}{:>12}",
            label,
            num(h.map(|h| h.k), 1.0, 4),
            num(h.map(|h| h.n0), 1.0, 1),
            num(h.map(|h| h.d1), 1.0, 1),
            num(h.map(|h| h.d0), 1.0, 1)
        )
    };
    line(hub("  ours", s.hub_tf));
    line(hub("  paper (its hardware)", Some(PAPER_HUB_TF)));
    line(String::new());
    line(format!(
        "{:<26}{:>10}{:>12}{:>12}{:>14}",
        "elbow operator (Table 3)", "K2", "Omega rad/s", "t0 s", "window s"
    ));
    let e = s.elbow.clone().unwrap_or_default();
    let window = |w: Option<[f64; 2]>| match w {
        Some([a, b]) => format!("{a:.2}-{b:.2}"),
        None => "-".into(),
    };
    line(format!(
        "{:<26}{:>10}{:>12}{:>12}{:>14}",
        "  ours",
        num(e.k2, 1.0, 4),
        num(e.omega, 1.0, 2),
        num(e.t0, 1.0, 3),
        window(e.window_s)
    ));
    line(format!(
        "{:<26}{:>10}{:>12}{:>12}{:>14}",
        "  paper",
        num(Some(PAPER_ELBOW[0]), 1.0, 4),
        num(Some(PAPER_ELBOW[1]), 1.0, 2),
        num(Some(PAPER_ELBOW[2]), 1.0, 3),
        window(Some(PAPER_ELBOW_WINDOW))
    ));
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::data::StrategyMetrics;

    #[test]
    fn fits_in_80_columns_with_and_without_data() {
        let mut s = Summary {
            t_f: Some(0.885),
            rigid_bound_t_f: Some(0.87),
            hub_tf: Some(HubTf {
                k: 1.02,
                n0: 31.4,
                d1: 12.3,
                d0: 40.1,
            }),
            ..Summary::default()
        };
        s.strategies.insert(
            "A".into(),
            StrategyMetrics {
                max_tip_deviation_m: Some(0.1234),
                rms_tip_deviation_m: Some(0.05),
                final_tip_error_m: Some(0.0031),
                residual_vibration_m: Some(123.4567),
                max_joint_error_deg: Some([12.345, 123.45]),
                saturation_s: Some([0.712, 10.0]),
            },
        );
        for text in [summary_table(&s), summary_table(&Summary::default())] {
            for l in text.lines() {
                assert!(l.chars().count() <= 80, "{} chars: {l}", l.chars().count());
            }
        }
        let text = summary_table(&s);
        assert!(
            text.contains("12.34") && text.contains("(+1.7 %)"),
            "{text}"
        );
        assert!(text.contains("1.7211") && text.contains("2583.3"), "{text}");
        assert!(summary_table(&Summary::default()).contains("t_f unknown"));
        // Both routes to C: each listed once with the paper's column, the reported one starred.
        let a = s.strategies["A"].clone();
        s.strategies.insert("C_servo_model".into(), a.clone());
        s.strategies.insert("C_identified".into(), a);
        s.extra.insert("C_method".into(), "identified".into());
        let text = summary_table(&s);
        let row = |label: &str| text.lines().filter(|l| l.starts_with(label)).count();
        assert_eq!(
            (row("C srv "), row("C id.*"), row("C  ")),
            (1, 1, 0),
            "{text}"
        );
        assert_eq!(text.matches("< 2.5 cm").count(), 2, "{text}");
        for l in text.lines() {
            assert!(l.chars().count() <= 80, "{l}");
        }
    }
}
