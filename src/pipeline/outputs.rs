//! The output folder of [`super::run_pipeline`] (every file written atomically):
//! `robot.toml`, `modes.json`, `trajectory.csv`, `optimize.json`, `testbed_{A,B,C}.csv`, `testbed_hub.csv`,
//! `commands_C.csv`, the two C alternatives (`testbed_C_identified.csv`,
//! `testbed_C_servo_model.csv`, `commands_C_identified.csv`, `commands_C_servo_model.csv`),
//! `nodes_optimal.csv`, `nodes_{A,B,C}.csv` (truth model), `summary.json`.

use super::{PipelineError, PipelineResult, PipelineSettings};
use crate::dynamics::{simulate, Newmark, NewmarkSettings, TorqueTable};
use crate::fem::{inverse_kinematics, FeModel};
use crate::identify::Fit;
use crate::io::write_atomic;
use crate::testbed::TestbedRun;
use nalgebra::DVector;
use serde_json::{json, Value};
use std::path::{Path, PathBuf};

/// The files [`write_outputs`] writes (the report adds `report.html` and `figures/`).
pub(super) const FILES: [&str; 18] = [
    "robot.toml",
    "modes.json",
    "trajectory.csv",
    "optimize.json",
    "testbed_A.csv",
    "testbed_B.csv",
    "testbed_C.csv",
    "testbed_hub.csv",
    "testbed_C_identified.csv",
    "testbed_C_servo_model.csv",
    "nodes_A.csv",
    "nodes_B.csv",
    "nodes_C.csv",
    "nodes_optimal.csv",
    "commands_C.csv",
    "commands_C_identified.csv",
    "commands_C_servo_model.csv",
    "summary.json",
];

fn write(path: PathBuf, bytes: &[u8], files: &mut Vec<PathBuf>) -> Result<(), PipelineError> {
    write_atomic(&path, bytes).map_err(|error| PipelineError::Write {
        path: path.display().to_string(),
        error,
    })?;
    files.push(path);
    Ok(())
}

fn io_err(path: &Path) -> impl Fn(std::io::Error) -> PipelineError + '_ {
    move |error| PipelineError::Write {
        path: path.display().to_string(),
        error,
    }
}

/// Write every data file of the folder; returns the paths written.
pub(super) fn write_outputs(
    r: &PipelineResult,
    settings: &PipelineSettings,
    out: &Path,
) -> Result<Vec<PathBuf>, PipelineError> {
    std::fs::create_dir_all(out).map_err(io_err(out))?;
    let mut files = Vec::new();
    let model = FeModel::new(&r.robot);
    let shapes: Vec<Vec<f64>> = (0..r.modes.frequencies_hz.len().min(8))
        .map(|c| r.modes.shapes.column(c).iter().copied().collect())
        .collect();
    let modes = json!({
        "frequencies_hz": &r.modes.frequencies_hz[..shapes.len()],
        "shapes": shapes,
        "node_s": model.node_s,
        "condition": r.modes_condition,
    });
    write(out.join("modes.json"), &pretty(&modes), &mut files)?;
    write(
        out.join("robot.toml"),
        r.robot.to_toml_string().as_bytes(),
        &mut files,
    )?;

    let p = out.join("trajectory.csv");
    r.optimum.trajectory.write_csv(&p).map_err(io_err(&p))?;
    files.push(p);
    let mut opt = r.optimum.summary_json();
    opt["decision"] = r.optimum.decision_json();
    write(out.join("optimize.json"), &pretty(&opt), &mut files)?;

    for (name, run) in [
        ("A", &r.a),
        ("B", &r.b),
        ("C", r.c()),
        ("hub", &r.hub_only),
        ("C_identified", &r.c_identified),
        ("C_servo_model", &r.c_servo_model),
    ] {
        let p = out.join(format!("testbed_{name}.csv"));
        run.log.write_csv(&p).map_err(io_err(&p))?;
        files.push(p);
    }
    for (name, run) in [("A", &r.a), ("B", &r.b), ("C", r.c())] {
        let p = out.join(format!("nodes_{name}.csv"));
        run.nodes.write_csv(&p).map_err(io_err(&p))?;
        files.push(p);
    }
    for (name, cmd) in [
        ("C", r.commands_c()),
        ("C_identified", &r.commands_c_identified),
        ("C_servo_model", &r.commands_c_servo_model),
    ] {
        let p = out.join(format!("commands_{name}.csv"));
        cmd.write_csv(&p).map_err(io_err(&p))?;
        files.push(p);
    }

    // The optimal motion's node positions (design model, optimal torques) for the animation.
    let table = TorqueTable {
        t: r.optimum.trajectory.samples.iter().map(|s| s.t).collect(),
        tau: r
            .optimum
            .trajectory
            .samples
            .iter()
            .map(|s| [s.tau1, s.tau2])
            .collect(),
    };
    let q0 = inverse_kinematics(&r.robot, r.robot.maneuver.start, r.robot.maneuver.elbow)
        .ok_or(PipelineError::Unreachable)?;
    let ns = NewmarkSettings::default();
    let mut nm = Newmark::new(&model, ns);
    let s0 = nm.start(
        &model,
        0.0,
        model.undeformed(q0),
        DVector::zeros(model.n),
        table.at(0.0),
    )?;
    let h = simulate(&model, &s0, &|t| table.at(t), 1e-3, table.end(), ns)?;
    let every = ((settings.frame_interval / 1e-3).round() as usize).max(1);
    let (mut times, mut frames) = (Vec::new(), Vec::new());
    for k in (0..h.len()).step_by(every) {
        times.push(h.t[k]);
        frames.push(model.node_positions(&h.theta.column(k).into_owned()));
    }
    let p = out.join("nodes_optimal.csv");
    crate::report::write_nodes_csv(&p, &times, &frames)
        .map_err(|e| PipelineError::Report(e.to_string()))?;
    files.push(p);

    write_summary(r, out)?;
    files.push(out.join("summary.json"));
    Ok(files)
}

fn pretty(v: &Value) -> Vec<u8> {
    let mut s = serde_json::to_string_pretty(v).expect("JSON values serialize");
    s.push('\n');
    s.into_bytes()
}

fn fit_json(f: &Fit) -> Value {
    json!({
        "K": f.tf.k, "n0": f.tf.n0, "d1": f.tf.d1, "d0": f.tf.d0,
        "poles": f.poles.iter().map(|p| [p.re, p.im]).collect::<Vec<_>>(),
        "zero": f.zero,
        "dc_gain": f.dc_gain,
        "nrmse": f.nrmse,
        "r2": f.r2,
        "rms_error_rad": f.rms_error,
        "correlation": f.correlation,
        "relative_std": f.relative_std,
        "std_error": f.std_error,
        "condition_number": f.condition_number.is_finite().then_some(f.condition_number),
        "status": f.fit_status.name(),
        "status_reason": f.fit_status.reason(),
        "solver_status": f.status,
        "window_s": [f.window.0, f.window.1],
        "samples": f.samples,
        "excluded_samples": f.excluded,
        "iterations": f.iterations,
        "evaluations": f.evaluations,
    })
}

fn metrics_of(m: &crate::testbed::TestbedMetrics) -> Value {
    serde_json::to_value(m).expect("metrics serialize")
}

fn metrics(run: &TestbedRun) -> Value {
    serde_json::to_value(run.metrics).expect("metrics serialize")
}

/// The JSON summary of a pipeline run (`summary.json` and `flexslew run --json`).
pub fn summary_json(r: &PipelineResult) -> Value {
    let chosen = &r.elbow_candidates[r.elbow_choice];
    let v = r.versine.best;
    let t_f = r.optimum.t_f;
    let end = r.b.log.rows.last().map_or(t_f, |x| x.t);
    let box_ = r.versine_bounds;
    let at_bound: Vec<&str> = ["K2", "Omega", "t0"]
        .iter()
        .zip([v.k2, v.omega, v.t0])
        .enumerate()
        .filter(|(i, (_, x))| {
            let tol = 1e-9 * (box_.1[*i] - box_.0[*i]);
            (x - box_.0[*i]).abs() <= tol || (x - box_.1[*i]).abs() <= tol
        })
        .map(|(_, (n, _))| *n)
        .collect();
    json!({
        "robot": r.robot.name,
        "t_f": r.optimum.t_f,
        "rigid_bound_t_f": r.optimum.rigid_bound_t_f,
        "optimize": {
            "converged": r.optimum.status.converged(),
            "iterations": r.optimum.iterations,
            "solve_seconds": r.optimum.solve_seconds,
            "final_tip_error_m": r.optimum.final_tip_error_m,
            "path_rms_m": r.optimum.path_rms_m,
            "path_max_m": r.optimum.path_max_m,
            "residual_vibration_m": r.optimum.residual_vibration_m,
        },
        "strategies": {
            "A": metrics(&r.a), "B": metrics(&r.b), "C": metrics(r.c()),
            "hub_only": metrics(&r.hub_only),
            "C_identified": metrics(&r.c_identified),
            "C_servo_model": metrics(&r.c_servo_model),
        },
        "C_method": r.c_method.name(),
        "C_identified_route": r.identified_route,
        "C_identified_routes": {
            "paper_step": metrics_of(&r.c_paper_step),
            "learning": {
                "learners": { "hub": r.learning_learners[0], "elbow": r.learning_learners[1] },
                "update": "u <- u + gain * G^-1 F (q* - q_enc), F a Gaussian low-pass, G identified on B's run (elbow inside its active window)",
                "runs": r.learning_runs.iter().map(metrics_of).collect::<Vec<_>>(),
                "kept": "the run with the smallest max_tip_deviation_m on [0, t_f]",
            },
            "reported": "the route with the smaller maximum tip deviation on [0, t_f]",
        },
        "C_reason": r.c_reason,
        "metric_windows_s": {
            "max_tip_deviation_m": [0.0, t_f],
            "rms_tip_deviation_m": [0.0, t_f],
            "final_tip_error_m": [t_f, t_f],
            "residual_vibration_m": [t_f, end],
            "max_joint_error_deg": [0.0, t_f],
            "saturation_s": [0.0, end],
            "note": "each strategy's log runs to t_f plus the settling time; C's tail of commands after t_f is inside it",
        },
        "hub_inverse": {
            "used": r.hub_inverted,
            "fit_status": r.hub_fit.fit_status.name(),
            "command": if r.hub_inverted { "inverse of the identified hub operator (Eq. 7)" } else { "q1* (the identified operator was not inverted; see notes)" },
        },
        "desired_histories": {
            "band_hz": r.desired_band_hz,
            "edge_gain": crate::precompensate::BAND_EDGE_GAIN,
            "smoothing_s": { "identified": r.smoothing_s[0], "servo_model": r.smoothing_s[1] },
            "rules": { "identified": r.smoothing_rules[0], "servo_model": r.smoothing_rules[1] },
            "operator_gain_limit": crate::precompensate::OPERATOR_GAIN_LIMIT,
            "operator_tf": r.smoothing_operator,
            "note": "zero-phase Gaussian low-pass of q, q', q'' before each inverse, of standard deviation smoothing_s; the band rule's is the one whose gain at band_hz (the optimum's rest cutoff) is edge_gain, the operator rule's the narrowest after which the inverse of the hub operator identified on B amplifies no frequency more than operator_gain_limit times its static gain",
        },
        "notes": r.notes,
        "hub_iterations": r.hub_iterations.iter().map(|h| json!({
            "iteration": h.iteration,
            "fit": fit_json(&h.fit),
            "relative_change": h.change,
            "identified_on": metrics_of(&h.prior_run),
        })).collect::<Vec<_>>(),
        "paper": {
            "max_tip_deviation_m": { "A": "> 0.11", "B": 0.13, "C": "< 0.025" },
            "max_joint_error_deg": 1.0,
            "hub_tf": { "K": 1.7211, "n0": 2583.3, "d1": 2081.5, "d0": 4476.8 },
            "elbow": { "window_s": [0.8, 1.0], "K2": 0.006, "Omega": 5.0, "t0": 0.25 },
        },
        "hub_tf": fit_json(&r.hub_fit),
        "elbow": {
            "window_s": r.elbow_window.map(|(a, b)| [a, b]),
            "K2": v.k2, "Omega": v.omega, "t0": v.t0,
            "search": {
                "evaluations": r.versine.evaluations,
                "objective": "RMS plus maximum elbow encoder error on [0, t_f], degrees",
                "start_objective_deg": r.versine.start_value,
                "best_objective_deg": r.versine.value,
                "best_error_deg": r.elbow_candidates.iter().find(|c| c.method == "versine").map(|c| c.elbow_error_deg),
                "status": r.versine.status,
                "bounds": {
                    "lower": box_.0,
                    "upper": box_.1,
                },
                "at_bound": at_bound,
            },
            "identified_tf": r.elbow_fit.as_ref().map(fit_json),
            "candidates": r.elbow_candidates.iter().map(|c| json!({
                "method": c.method,
                "max_elbow_error_deg": c.elbow_error_deg,
                "rms_elbow_error_deg": c.elbow_rms_error_deg,
                "objective_deg": c.objective,
                "max_tip_deviation_m": c.max_tip_deviation_m,
            })).collect::<Vec<_>>(),
            "method": chosen.method,
        },
        "stage_seconds": r.stage_seconds.iter().map(|(s, t)| json!({"stage": s.label(), "seconds": t})).collect::<Vec<_>>(),
        "total_seconds": r.total_seconds,
    })
}

/// Write `summary.json`.
pub(super) fn write_summary(r: &PipelineResult, out: &Path) -> Result<(), PipelineError> {
    let p = out.join("summary.json");
    write_atomic(&p, &pretty(&summary_json(r))).map_err(io_err(&p))
}
