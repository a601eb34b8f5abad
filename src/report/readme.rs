//! The README's results from one recorded run.
//!
//! `docs/recorded-run.json` holds what `flexslew run` measured on the default arm (its
//! `summary.json` and the optimizer's figures from `optimize.json`); the README's results
//! block between [`BEGIN`] and [`END`] is generated from it by [`results_markdown`], so the
//! README cannot disagree with the file, and a test compares a fresh run with the file.
//! `flexslew report --from DIR --readme README.md` rewrites both from a run's folder.

use serde_json::{json, Value};
use std::fmt::Write;
use std::path::Path;

/// First line of the generated block.
pub const BEGIN: &str = "<!-- results: generated from docs/recorded-run.json by `flexslew report --from flexslew-out --readme README.md`; edit that run, not this block -->";
/// Line after the generated block.
pub const END: &str = "<!-- end of generated results -->";

/// The recorded-run file of the output folder `dir` (its `summary.json` and `optimize.json`).
pub fn recorded_run(dir: &Path) -> Result<Value, String> {
    let read = |name: &str| -> Result<Value, String> {
        let p = dir.join(name);
        let text =
            std::fs::read_to_string(&p).map_err(|e| format!("cannot read {}: {e}", p.display()))?;
        serde_json::from_str(&text).map_err(|e| format!("{}: not valid JSON: {e}", p.display()))
    };
    let summary = read("summary.json")?;
    let opt = read("optimize.json")?;
    let keep = [
        "status",
        "reason",
        "converged",
        "rest",
        "newton_status",
        "newton_iterations",
        "rqp_status",
        "iterations",
        "t_f",
        "solve_seconds",
        "final_tip_error_m",
        "final_joint_rates",
        "path_rms_m",
        "path_max_m",
        "residual_vibration_m",
        "replay_final_tip_error_m",
        "replay_residual_vibration_m",
        "replay_path_rms_m",
        "replay_step_s",
        "replay_failures",
        "steps",
        "shape",
        "levels",
    ];
    let mut o = serde_json::Map::new();
    for k in keep {
        if let Some(v) = opt.get(k) {
            o.insert(k.into(), v.clone());
        }
    }
    if let Some(w) = opt.get("work") {
        o.insert(
            "work".into(),
            json!({"simulations": w.get("simulations"), "hessian_passes": w.get("hessian_passes")}),
        );
    }
    if let Some(s) = opt.get("search").and_then(|s| s.as_array()) {
        o.insert("continuation_solves".into(), s.len().into());
    }
    Ok(json!({
        "what": "flexslew run on the default robot (the embedded Sandia arm), default settings",
        "flexslew_version": env!("CARGO_PKG_VERSION"),
        "summary": summary,
        "optimize": Value::Object(o),
    }))
}

fn at<'a>(v: &'a Value, path: &str) -> Option<&'a Value> {
    v.pointer(path)
}

fn f(v: &Value, path: &str) -> Option<f64> {
    at(v, path)?.as_f64()
}

/// `path`'s number × `scale` with `d` decimals, or "—".
fn n(v: &Value, path: &str, scale: f64, d: usize) -> String {
    match f(v, path) {
        Some(x) if x.is_finite() => format!("{:.*}", d, x * scale),
        _ => "n/a".into(),
    }
}

fn s<'a>(v: &'a Value, path: &str) -> &'a str {
    at(v, path).and_then(|x| x.as_str()).unwrap_or("n/a")
}

/// The README's results block (without the markers) from a recorded-run file.
pub fn results_markdown(rec: &Value) -> String {
    let mut o = String::new();
    let sm = "/summary";
    let op = "/optimize";
    let tf = f(rec, "/summary/t_f");
    let rb = f(rec, "/summary/rigid_bound_t_f");
    let above = match (tf, rb) {
        (Some(t), Some(r)) if r > 0.0 => format!("{:+.1} %", 100.0 * (t / r - 1.0)),
        _ => "n/a".into(),
    };
    let _ = writeln!(
        o,
        "Optimal t_f = **{} s** (rigid-arm time-optimal bound {} s, {above}); status {} ({}); \
         {} iterations over all levels (continuation, restoration and Newton; {} Newton \
         iterations in the last level); {} simulations ({} for the Hessian); the \
         minimum-time solve took {} s and the whole run {} s (wall time on a shared machine). \
         Path RMS {} mm (max {} mm) from the line on [0, t_f]; tip {} m from B at t_f; \
         largest tip distance from B after t_f with zero torque {} mm in the transcription; in the \
         replay at a {} ms step (the check of `converged`), tip {} mm from B at t_f, {} mm at \
         most after t_f, path RMS {} mm.",
        n(rec, "/summary/t_f", 1.0, 4),
        n(rec, "/summary/rigid_bound_t_f", 1.0, 4),
        s(rec, "/optimize/status"),
        s(rec, "/optimize/reason"),
        n(rec, "/optimize/iterations", 1.0, 0),
        n(rec, "/optimize/newton_iterations", 1.0, 0),
        n(rec, "/optimize/work/simulations", 1.0, 0),
        n(rec, "/optimize/work/hessian_passes", 1.0, 0),
        n(rec, "/optimize/solve_seconds", 1.0, 1),
        n(rec, "/summary/total_seconds", 1.0, 1),
        n(rec, "/optimize/path_rms_m", 1e3, 3),
        n(rec, "/optimize/path_max_m", 1e3, 3),
        match f(rec, "/optimize/final_tip_error_m") {
            Some(x) if x.is_finite() => format!("{x:.1e}"),
            _ => "n/a".into(),
        },
        n(rec, "/optimize/residual_vibration_m", 1e3, 3),
        n(rec, "/optimize/replay_step_s", 1e3, 4),
        n(rec, "/optimize/replay_final_tip_error_m", 1e3, 2),
        n(rec, "/optimize/replay_residual_vibration_m", 1e3, 2),
        n(rec, "/optimize/replay_path_rms_m", 1e3, 3),
    );
    let _ = writeln!(o);
    let _ = writeln!(
        o,
        "| strategy | max tip deviation on [0, t_f] | paper | RMS deviation | tip error at t_f | \
         largest tip distance from B after t_f | max joint error hub / elbow on [0, t_f] | \
         hub saturation |"
    );
    let _ = writeln!(o, "| --- | --- | --- | --- | --- | --- | --- | --- |");
    let c_method = s(rec, "/summary/C_method");
    let rows = [
        ("A", "A: optimal torques, open loop", "> 11 cm"),
        ("B", "B: PD servos on q*, q̇*", "13 cm"),
        (
            "C_servo_model",
            "C by the servo-model inverse",
            "< 2.5 cm (its C is the identified route)",
        ),
        (
            "C_identified",
            "C by the identified operators only (the paper's Eq. 7–9 step or the learning route)",
            "< 2.5 cm",
        ),
    ];
    for (key, label, paper) in rows {
        let p = format!("{sm}/strategies/{key}");
        let reported = match (key, c_method) {
            ("C_servo_model", "servo_model") | ("C_identified", "identified") => {
                " — **reported as C**"
            }
            _ => "",
        };
        let dev = n(rec, &format!("{p}/max_tip_deviation_m"), 100.0, 2);
        let dev = if reported.is_empty() {
            format!("{dev} cm")
        } else {
            format!("**{dev} cm**")
        };
        let _ = writeln!(
            o,
            "| {label}{reported} | {dev} | {paper} | {} cm | {} mm | {} mm | {}° / {}° | {} s |",
            n(rec, &format!("{p}/rms_tip_deviation_m"), 100.0, 2),
            n(rec, &format!("{p}/final_tip_error_m"), 1000.0, 1),
            n(rec, &format!("{p}/residual_vibration_m"), 1000.0, 0),
            n(rec, &format!("{p}/max_joint_error_deg/0"), 1.0, 2),
            n(rec, &format!("{p}/max_joint_error_deg/1"), 1.0, 2),
            n(rec, &format!("{p}/saturation_s/0"), 1.0, 2),
        );
    }
    if let Some(levels) = at(rec, "/optimize/levels").and_then(|l| l.as_array()) {
        let each: Vec<String> = levels
            .iter()
            .map(|l| {
                format!(
                    "{} steps, cutoff {} Hz: t_f {} s, {} (replay residual {} mm)",
                    n(l, "/steps", 1.0, 0),
                    n(l, "/cutoff_hz", 1.0, 1),
                    n(l, "/t_f", 1.0, 4),
                    s(l, "/status"),
                    n(l, "/replay_residual_vibration_m", 1e3, 2),
                )
            })
            .collect();
        let _ = writeln!(o);
        let _ = writeln!(
            o,
            "Transcription levels (each solved warm from the last while the replay did not \
             hold): {}.",
            each.join("; ")
        );
    }
    let _ = writeln!(o);
    let _ = writeln!(
        o,
        "The paper's C holds both joints within 1.0°: here by the servo-model route the hub \
         is within {}°, the elbow within {}°; by the identified operators only (route: {}) \
         within {}° and {}°.",
        n(
            rec,
            "/summary/strategies/C_servo_model/max_joint_error_deg/0",
            1.0,
            2
        ),
        n(
            rec,
            "/summary/strategies/C_servo_model/max_joint_error_deg/1",
            1.0,
            2
        ),
        s(rec, "/summary/C_identified_route"),
        n(
            rec,
            "/summary/strategies/C_identified/max_joint_error_deg/0",
            1.0,
            2
        ),
        n(
            rec,
            "/summary/strategies/C_identified/max_joint_error_deg/1",
            1.0,
            2
        ),
    );
    let _ = writeln!(o);
    let h = "/summary/hub_tf";
    let _ = writeln!(
        o,
        "| hub operator (Table 2) | K | n_0 | d_1 | d_0 | DC gain | fit |"
    );
    let _ = writeln!(o, "| --- | --- | --- | --- | --- | --- | --- |");
    let _ = writeln!(
        o,
        "| ours (strategy B's encoder log on [{}, {}] s) | {} | {} | {} | {} | {} | R² {}, NRMSE {} % |",
        n(rec, &format!("{h}/window_s/0"), 1.0, 3),
        n(rec, &format!("{h}/window_s/1"), 1.0, 3),
        n(rec, &format!("{h}/K"), 1.0, 4),
        n(rec, &format!("{h}/n0"), 1.0, 1),
        n(rec, &format!("{h}/d1"), 1.0, 1),
        n(rec, &format!("{h}/d0"), 1.0, 1),
        n(rec, &format!("{h}/dc_gain"), 1.0, 4),
        n(rec, &format!("{h}/r2"), 1.0, 5),
        n(rec, &format!("{h}/nrmse"), 100.0, 2),
    );
    let _ = writeln!(
        o,
        "| paper (its hardware) | 1.7211 | 2583.3 | 2081.5 | 4476.8 | 0.9932 | |"
    );
    let _ = writeln!(o);
    let e = "/summary/elbow";
    let _ = writeln!(
        o,
        "| elbow (Table 3) | K_2 | Ω, rad/s | t_0, s | active window | search |"
    );
    let _ = writeln!(o, "| --- | --- | --- | --- | --- | --- |");
    let _ = writeln!(
        o,
        "| ours | {} | {} | {} | {}–{} s | {} after {} testbed runs; objective (RMS plus max elbow error) {}° from {}° at the paper's values, max elbow error {}°; kept: {} |",
        n(rec, &format!("{e}/K2"), 1.0, 4),
        n(rec, &format!("{e}/Omega"), 1.0, 2),
        n(rec, &format!("{e}/t0"), 1.0, 3),
        n(rec, &format!("{e}/window_s/0"), 1.0, 3),
        n(rec, &format!("{e}/window_s/1"), 1.0, 3),
        s(rec, &format!("{e}/search/status")),
        n(rec, &format!("{e}/search/evaluations"), 1.0, 0),
        n(rec, &format!("{e}/search/best_objective_deg"), 1.0, 2),
        n(rec, &format!("{e}/search/start_objective_deg"), 1.0, 2),
        n(rec, &format!("{e}/search/best_error_deg"), 1.0, 2),
        s(rec, &format!("{e}/method")),
    );
    let _ = writeln!(o, "| paper | 0.006 | 5.0 | 0.25 | 0.8–1.0 s | |");
    let _ = writeln!(o);
    let sh = "/optimize/shape";
    let times = |p: &str| -> String {
        match at(rec, p).and_then(|x| x.as_array()) {
            Some(a) if !a.is_empty() => a
                .iter()
                .filter_map(|t| t.as_f64())
                .map(|t| format!("{t:.3} s"))
                .collect::<Vec<_>>()
                .join(", "),
            Some(_) => "none".into(),
            None => "n/a".into(),
        }
    };
    let _ = write!(
        o,
        "Shape beside the paper's Figs. 3–6: hub torque at its limit {} % of [0, t_f], sign \
         changes at {} (paper: bang–coast–bang); elbow torque above 10 % of its limit {} % of \
         the time, sign changes at {} (paper: near zero except 0.8–1.0 s); q_2 from {}° to {}° \
         (versine fit R² {}; paper: versine-like).",
        n(rec, &format!("{sh}/hub_saturation_fraction"), 100.0, 0),
        times(&format!("{sh}/hub_switch_times")),
        n(rec, &format!("{sh}/elbow_active_fraction"), 100.0, 0),
        times(&format!("{sh}/elbow_switch_times")),
        n(rec, &format!("{sh}/q2_min_deg"), 1.0, 1),
        n(rec, &format!("{sh}/q2_max_deg"), 1.0, 1),
        n(rec, &format!("{sh}/q2_versine_r2"), 1.0, 2),
    );
    let _ = op;
    o
}

/// `readme` with its results block replaced by `block` (the markers kept).
pub fn splice(readme: &str, block: &str) -> Result<String, String> {
    let b = readme
        .find(BEGIN)
        .ok_or_else(|| format!("no line `{BEGIN}` in the README"))?;
    let e = readme[b..]
        .find(END)
        .map(|i| b + i)
        .ok_or_else(|| format!("no line `{END}` after the results marker"))?;
    Ok(format!(
        "{}{BEGIN}\n{}\n{}",
        &readme[..b],
        block.trim_end(),
        &readme[e..]
    ))
}

/// The block between the markers of `readme`, if both are there.
pub fn block_of(readme: &str) -> Option<&str> {
    let b = readme.find(BEGIN)? + BEGIN.len();
    let e = b + readme[b..].find(END)?;
    Some(readme[b..e].trim())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn block_round_trip_and_missing_values() {
        let rec = json!({"summary": {"t_f": 0.9, "rigid_bound_t_f": 0.8,
            "strategies": {"A": {"max_tip_deviation_m": 0.0157}}, "C_method": "servo_model"},
            "optimize": {"iterations": 10, "newton_iterations": 4}});
        let md = results_markdown(&rec);
        assert!(
            md.contains("**0.9000 s**") && md.contains("+12.5 %"),
            "{md}"
        );
        assert!(
            md.contains("| 1.57 cm |") && md.contains("4 Newton iterations in the last level"),
            "{md}"
        );
        assert!(md.contains("— **reported as C**"), "{md}");
        let readme = format!("# x\n\n{BEGIN}\nold\n{END}\n\nrest\n");
        let new = splice(&readme, &md).unwrap();
        assert_eq!(block_of(&new), Some(md.trim()));
        assert!(new.ends_with(&format!("{END}\n\nrest\n")));
        assert!(splice("no markers", &md).is_err());
    }
}
