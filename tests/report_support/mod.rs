//! A synthetic but realistic output folder for the report tests: a smooth rest-to-rest
//! straight-line motion of the default arm (exact inverse kinematics along a quintic path),
//! three testbed logs with the layout's columns, strategy C's commands, nodes files,
//! summary.json and modes.json.
#![allow(dead_code)]

use flexslew::commands::{CommandSample, JointCommands};
use flexslew::report::write_nodes_csv;
use flexslew::trajectory::{Trajectory, TrajectorySample};
use std::f64::consts::PI;
use std::path::Path;

pub const TF: f64 = 0.885;
pub const L1: f64 = 0.569;
pub const L2: f64 = 0.503;
pub const A: [f64; 2] = [0.8, -0.5];
pub const B: [f64; 2] = [0.8, 0.5];
/// Maximum perpendicular deviations written for strategies A, B, C, m.
pub const DEV: [f64; 3] = [0.12, 0.13, 0.02];

/// Elbow-up inverse kinematics of the undeformed arm.
pub fn ik(x: f64, y: f64) -> (f64, f64) {
    let c2 = ((x * x + y * y - L1 * L1 - L2 * L2) / (2.0 * L1 * L2)).clamp(-1.0, 1.0);
    let q2 = c2.acos();
    let q1 = y.atan2(x) - (L2 * q2.sin()).atan2(L1 + L2 * q2.cos());
    (q1, q2)
}

fn quintic(tau: f64) -> f64 {
    let t = tau.clamp(0.0, 1.0);
    t * t * t * (10.0 - 15.0 * t + 6.0 * t * t)
}

fn deriv(v: &[f64], dt: f64) -> Vec<f64> {
    let n = v.len();
    (0..n)
        .map(|i| {
            if i == 0 {
                (v[1] - v[0]) / dt
            } else if i == n - 1 {
                (v[n - 1] - v[n - 2]) / dt
            } else {
                (v[i + 1] - v[i - 1]) / (2.0 * dt)
            }
        })
        .collect()
}

pub fn trajectory() -> Trajectory {
    let dt = 1e-3;
    let n = (TF / dt).round() as usize + 1;
    let t: Vec<f64> = (0..n).map(|i| i as f64 * dt).collect();
    let tip: Vec<[f64; 2]> = t
        .iter()
        .map(|&t| {
            let tau = t / TF;
            let d = 0.001 * (2.0 * PI * tau).sin() * (PI * tau).sin();
            [A[0] + d, A[1] + (B[1] - A[1]) * quintic(tau)]
        })
        .collect();
    let q: Vec<(f64, f64)> = tip.iter().map(|p| ik(p[0], p[1])).collect();
    let q1: Vec<f64> = q.iter().map(|v| v.0).collect();
    let q2: Vec<f64> = q.iter().map(|v| v.1).collect();
    let (q1d, q2d) = (deriv(&q1, dt), deriv(&q2, dt));
    let (q1dd, q2dd) = (deriv(&q1d, dt), deriv(&q2d, dt));
    let samples = (0..n)
        .map(|i| {
            let tau = t[i] / TF;
            TrajectorySample {
                t: t[i],
                tau1: 7.0 * (1.2 * (4.0 * (2.0 * PI * tau).sin()).tanh()).sin().min(1.0),
                tau2: 0.8 * (-((t[i] - 0.2) / 0.05).powi(2)).exp()
                    - 0.6 * (-((t[i] - 0.72) / 0.04).powi(2)).exp(),
                q1: q1[i],
                q2: q2[i],
                q1dot: q1d[i],
                q2dot: q2d[i],
                q1ddot: q1dd[i],
                q2ddot: q2dd[i],
                tip_x: tip[i][0],
                tip_y: tip[i][1],
            }
        })
        .collect();
    Trajectory { samples }
}

/// Nodal positions of the 11-node default arm for joint angles q with link tip
/// deflections w1, w2 (m), the elbow as two collocated nodes 5 and 6.
pub fn arm_nodes(q1: f64, q2: f64, w1: f64, w2: f64) -> Vec<[f64; 2]> {
    let s1 = [0.0, 0.04, 0.203, 0.366, 0.529, 0.569];
    let s2 = [0.0, 0.04, 0.194, 0.349, 0.503];
    let (c1, n1) = ([q1.cos(), q1.sin()], [-q1.sin(), q1.cos()]);
    let mut out: Vec<[f64; 2]> = s1
        .iter()
        .map(|&s| {
            let w = w1 * (s / L1).powi(2);
            [s * c1[0] + w * n1[0], s * c1[1] + w * n1[1]]
        })
        .collect();
    let e = out[5];
    let a = q1 + q2 + 2.0 * w1 / L1;
    let (c2, n2) = ([a.cos(), a.sin()], [-a.sin(), a.cos()]);
    for &s in &s2 {
        let w = w2 * (s / L2).powi(2);
        out.push([e[0] + s * c2[0] + w * n2[0], e[1] + s * c2[1] + w * n2[1]]);
    }
    out
}

fn quantize(q: f64) -> f64 {
    let c = 2.0 * PI / 4096.0;
    (q / c).round() * c
}

/// Write the whole folder.
pub fn write_folder(dir: &Path) {
    let tr = trajectory();
    tr.write_csv(&dir.join("trajectory.csv")).unwrap();
    let last = *tr.samples.last().unwrap();
    let at = |t: f64| -> TrajectorySample {
        let i = ((t / 1e-3).round() as usize).min(tr.samples.len() - 1);
        tr.samples[i]
    };
    // Strategy C's commands: a small lead on the hub, a versine bump on the elbow.
    let cmd = JointCommands {
        samples: tr
            .samples
            .iter()
            .map(|s| {
                let bump = if (0.62..=0.80).contains(&s.t) {
                    0.006 * (1.0 - (5.0 * (s.t - 0.62) / 0.18 * PI).cos())
                } else {
                    0.0
                };
                CommandSample {
                    t: s.t,
                    q1c: s.q1 + 0.02 * s.q1dot,
                    q1cdot: s.q1dot + 0.02 * s.q1ddot,
                    q2c: s.q2 * (1.0 + bump),
                    q2cdot: s.q2dot,
                }
            })
            .collect(),
    };
    cmd.write_csv(&dir.join("commands_C.csv")).unwrap();
    let head = "t,q1c,q1cdot,q2c,q2cdot,q1_enc,q2_enc,q1dot_tach,q2dot_tach,tau1,tau2,q1_true,q2_true,tip_x,tip_y\n";
    let mut c_nodes_t = Vec::new();
    let mut c_nodes = Vec::new();
    for (k, name) in ["A", "B", "C"].iter().enumerate() {
        let (dev, resid, jerr): (f64, f64, f64) = [
            (DEV[0], 0.03, 3.0),
            (DEV[1], 0.004, 2.0),
            (DEV[2], 0.0015, 0.6),
        ][k];
        let mut text = String::from(head);
        let n = ((TF + 2.0) / 1e-3).round() as usize + 1;
        for i in 0..n {
            let t = i as f64 * 1e-3;
            let s = at(t);
            let tau = (t / TF).min(1.0);
            let (dx, dy, e) = if t <= TF {
                let d = dev * (PI * tau).sin() * (2.0 * PI * tau).sin() / 0.7698;
                (d, 0.0, jerr.to_radians() * (PI * tau).sin().powi(2))
            } else {
                let a = resid * (-1.2 * (t - TF)).exp();
                let w = 2.0 * PI * 1.9 * (t - TF);
                (
                    a * w.sin(),
                    0.3 * a * w.cos(),
                    0.2 * jerr.to_radians() * (-3.0 * (t - TF)).exp(),
                )
            };
            let (mut tx, mut ty) = if t <= TF {
                (s.tip_x, s.tip_y)
            } else {
                (last.tip_x, last.tip_y)
            };
            tx += dx;
            ty += dy;
            let (q1t, q2t) = (s.q1 + e, s.q2 - 0.5 * e);
            let (q1c, q2c) = if k == 2 {
                (
                    cmd.samples[i.min(cmd.samples.len() - 1)].q1c,
                    cmd.samples[i.min(cmd.samples.len() - 1)].q2c,
                )
            } else {
                (s.q1, s.q2)
            };
            let (q1dot, q2dot) = if t <= TF {
                (s.q1dot, s.q2dot)
            } else {
                (0.0, 0.0)
            };
            text.push_str(&format!(
                "{t},{q1c},{q1dot},{q2c},{q2dot},{},{},{q1dot},{q2dot},{},{},{q1t},{q2t},{tx},{ty}\n",
                quantize(q1t),
                quantize(q2t),
                if t <= TF { s.tau1 } else { 0.1 * e },
                if t <= TF { s.tau2 } else { 0.0 },
            ));
            if k == 2 && i % 10 == 0 {
                let w1 = 0.006 * if t <= TF { s.tau1 / 7.0 } else { 0.0 }
                    + 0.002 * (-(t - TF).max(0.0)).exp() * (12.0 * t).sin();
                let w2 = 0.008 * (2.0 * PI * tau).sin()
                    + if t > TF {
                        0.003 * (-(t - TF)).exp() * (11.0 * t).cos()
                    } else {
                        0.0
                    };
                c_nodes_t.push(t);
                c_nodes.push(arm_nodes(q1t, q2t, w1, w2));
            }
        }
        std::fs::write(dir.join(format!("testbed_{name}.csv")), text).unwrap();
    }
    let (mut ot, mut on) = (Vec::new(), Vec::new());
    for s in tr.samples.iter().step_by(10) {
        let tau = s.t / TF;
        ot.push(s.t);
        on.push(arm_nodes(
            s.q1,
            s.q2,
            0.006 * s.tau1 / 7.0,
            0.008 * (2.0 * PI * tau).sin(),
        ));
    }
    write_nodes_csv(&dir.join("nodes_optimal.csv"), &ot, &on).unwrap();
    write_nodes_csv(&dir.join("nodes_C.csv"), &c_nodes_t, &c_nodes).unwrap();
    let node_s = [
        0.0, 0.04, 0.203, 0.366, 0.529, 0.569, 0.569, 0.609, 0.763, 0.918, 1.072,
    ];
    let shapes: Vec<Vec<f64>> = (1..=4)
        .map(|k| {
            node_s
                .iter()
                .map(|s| (k as f64 * PI * s / 1.072 / 2.0).sin() * (1.0 - 0.3 * k as f64 * s))
                .collect()
        })
        .collect();
    let modes = serde_json::json!({
        "frequencies_hz": [1.85, 5.1, 21.7, 48.2],
        "shapes": shapes,
        "node_s": node_s,
        "robot": "Sandia two-link flexible arm", "elbow_deg": 0.0,
        "hub": "clamped", "elbow": "locked", "nodes": 11
    });
    std::fs::write(dir.join("modes.json"), modes.to_string()).unwrap();
    let m = |d: f64, r: f64, j: [f64; 2], sat: [f64; 2]| {
        serde_json::json!({"max_tip_deviation_m": d, "rms_tip_deviation_m": d / 2.2,
            "final_tip_error_m": d / 40.0, "residual_vibration_m": r,
            "max_joint_error_deg": j, "saturation_s": sat})
    };
    let summary = serde_json::json!({
        "t_f": TF,
        "rigid_bound_t_f": 0.8702,
        "strategies": {
            "A": m(DEV[0], 0.03, [3.0, 1.5], [0.71, 0.0]),
            "B": m(DEV[1], 0.004, [2.0, 1.0], [0.12, 0.03]),
            "C": m(DEV[2], 0.0015, [0.6, 0.3], [0.10, 0.02]),
        },
        "hub_tf": {"K": 1.0, "n0": 1800.0, "d1": 90.0, "d0": 1800.0},
        "elbow": {"window_s": [0.62, 0.80], "K2": 0.006, "Omega": 5.0, "t0": 0.62},
    });
    std::fs::write(dir.join("summary.json"), summary.to_string()).unwrap();
    // An iteration history: the continuation raising t_f, then the Newton method lowering
    // it to TF with the violation and the stationarity falling.
    let mut history: Vec<serde_json::Value> = (1..=6)
        .map(|k| {
            serde_json::json!({"iteration": k, "phase": "continuation",
            "t_f": 0.80 + 0.02 * k as f64, "violation": 10f64.powi(-k), "optimality": null,
            "step": null})
        })
        .collect();
    history.extend((0..=10).map(|k| {
        serde_json::json!({"iteration": k, "phase": "newton",
            "t_f": TF + 0.035 * 0.7f64.powi(k), "violation": 1e-9 * 0.5f64.powi(k),
            "optimality": if k == 0 { serde_json::Value::Null } else { (1e-1 * 0.3f64.powi(k)).into() },
            "step": 0.01 * 0.7f64.powi(k), "gain": 0.02 * 0.5f64.powi(k)})
    }));
    let opt = serde_json::json!({"status": "Solved", "t_f": TF, "iterations": 42,
        "counts": {"simulations": 130, "qp_solves": 42}, "history": history});
    std::fs::write(dir.join("optimize.json"), opt.to_string()).unwrap();
}

/// The folder of [`write_folder`] plus what `flexslew run` adds: both routes to strategy C
/// (their commands and logs; the servo-model route reported as C), the fit quality of the
/// hub operator, an elbow search that reached its evaluation limit, the robot file and the
/// testbed nodes of A and B.
pub fn write_full_folder(dir: &Path) {
    write_folder(dir);
    let copy = |from: &str, to: &str| {
        std::fs::copy(dir.join(from), dir.join(to)).unwrap();
    };
    copy("commands_C.csv", "commands_C_servo_model.csv");
    copy("testbed_C.csv", "testbed_C_servo_model.csv");
    // The identified route: a larger hub lead, and a log that strays 7 cm from the line.
    let tr = trajectory();
    let cmd = JointCommands {
        samples: tr
            .samples
            .iter()
            .map(|s| CommandSample {
                t: s.t,
                q1c: s.q1 + 0.08 * s.q1dot,
                q1cdot: s.q1dot + 0.08 * s.q1ddot,
                q2c: s.q2 + 0.03 * s.q2dot,
                q2cdot: s.q2dot,
            })
            .collect(),
    };
    cmd.write_csv(&dir.join("commands_C_identified.csv"))
        .unwrap();
    let b = std::fs::read_to_string(dir.join("testbed_B.csv")).unwrap();
    std::fs::write(dir.join("testbed_C_identified.csv"), b).unwrap();
    copy("nodes_C.csv", "nodes_A.csv");
    copy("nodes_C.csv", "nodes_B.csv");
    std::fs::write(
        dir.join("robot.toml"),
        flexslew::Robot::sandia().to_toml_string(),
    )
    .unwrap();
    let mut s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    let c = s["strategies"]["C"].clone();
    s["strategies"]["C_servo_model"] = c.clone();
    let mut id = c;
    id["max_tip_deviation_m"] = 0.073.into();
    id["max_joint_error_deg"] = serde_json::json!([13.6, 9.1]);
    s["strategies"]["C_identified"] = id;
    s["strategies"]["C"]["max_joint_error_deg"] = serde_json::json!([0.72, 1.12]);
    s["strategies"]["C_servo_model"]["max_joint_error_deg"] = serde_json::json!([0.72, 1.12]);
    s["C_method"] = "servo_model".into();
    s["hub_tf"] = serde_json::json!({"K": 1.0, "n0": 1800.0, "d1": 90.0, "d0": 1800.0,
        "r2": 0.9993, "nrmse": 0.0027, "window_s": [0.0, TF]});
    s["elbow"]["search"] = serde_json::json!({"evaluations": 60, "start_error_deg": 18.9,
        "best_error_deg": 9.1, "status": "MaxEvaluations"});
    s["elbow"]["method"] = "versine".into();
    std::fs::write(dir.join("summary.json"), s.to_string()).unwrap();
}
