//! The servo-gain study of docs/testbed.md ("Choosing the servo gains"): one optimum per
//! maneuver, then the whole testbed pipeline (A, B, identification, C by the identified
//! operators, C by the servo-model inverse) for each candidate set of PD gains.
//!
//!     cargo run --release --example servo_gains -- MANEUVER CANDIDATE...
//!
//! MANEUVER is `default`, `reverse`, `diagonal`, `short` (the 0.2 m line), `payload`
//! (0.5 kg at the tip) or a robot file (`*.toml`). A CANDIDATE is `F:Z` (both joints
//! designed by the rule below for a loop natural frequency of F Hz and damping ratio Z),
//! `F1:Z1/F2:Z2` (hub / elbow), or
//! `kp1,kd1,kp2,kd2` (gains as given, N·m/rad and N·m·s/rad). One JSON object per candidate
//! is printed on stdout. With `SERVO_GAINS_QUICK=1` only A, B and C by the servo-model
//! inverse are run (three testbed runs per candidate, no identification).
//!
//! The rule (Eq. 6 with the joint's rigid inertia J): K_p = J ω², K_D = 2 ζ ω J − B_m, with
//! J the largest rigid inertia the joint sees on the maneuver (hub: M_11(q_2) + J_m1 over the
//! optimal q_2 history; elbow: M_22 + J_m2), so that the loop is at least as fast and as
//! damped as designed everywhere on the maneuver.

mod common;

use flexslew::pipeline::PipelineSettings;
use flexslew::plan::OptimizeSettings;
use flexslew::robot::Servo;
use flexslew::Robot;
use serde_json::json;
use std::f64::consts::PI;

/// PD gains of the rule for inertia `j`, natural frequency `f` Hz, damping ratio `z`.
fn rule(j: f64, b_m: f64, f: f64, z: f64) -> Servo {
    let w = 2.0 * PI * f;
    Servo {
        kp: j * w * w,
        kd: (2.0 * z * w * j - b_m).max(1e-6),
    }
}

fn parse_fz(s: &str) -> (f64, f64) {
    let (f, z) = s.split_once(':').expect("F:Z");
    (f.parse().expect("F"), z.parse().expect("Z"))
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let name = args.first().map_or("default", |s| s.as_str());
    let robot = common::maneuver(name);
    let settings = OptimizeSettings::default();
    let optimum = common::optimum(name, &robot);
    let (j1_least, j1, j2) = common::joint_inertias(&robot, &optimum);
    let bm = [robot.motors[0].friction, robot.motors[1].friction];
    let j = [j1, j2];
    eprintln!(
        "{name}: hub rigid inertia {:.4}..{:.4} kg·m² (with J_m), elbow {:.4} kg·m²",
        j1_least, j[0], j[1]
    );
    // Sensor noise in the PD torque (Eq. 5): encoder quantization Δ/√12, tachometer noise
    // and A/D step δ/√12 through the Euler low-pass (variance gain a / (2 − a)).
    let s = &robot.sensors;
    let dt = 1.0 / s.sample_rate_hz;
    let enc = 2.0 * PI / s.encoder_counts_per_rev as f64 / 12f64.sqrt();
    let step = s.tach_range / 2f64.powi(s.tach_bits as i32 - 1);
    let a = dt * 2.0 * PI * s.tach_filter_hz;
    let tach = (s.tach_noise_std.powi(2) + step * step / 12.0).sqrt() * (a / (2.0 - a)).sqrt();
    for cand in &args[1..] {
        let mut r = robot.clone();
        let label = cand.clone();
        // A trailing "+nosat": the same gains with the amplifier limit off (a diagnostic).
        let cand = match cand.strip_suffix("+nosat") {
            Some(c) => {
                r.truth.amplifier_saturation = false;
                c
            }
            None => cand.as_str(),
        };
        if cand.contains(',') {
            let v: Vec<f64> = cand.split(',').map(|x| x.parse().expect("gain")).collect();
            r.servos = [Servo { kp: v[0], kd: v[1] }, Servo { kp: v[2], kd: v[3] }];
        } else {
            let (h, e) = cand.split_once('/').unwrap_or((cand, cand));
            let (fh, zh) = parse_fz(h);
            let (fe, ze) = parse_fz(e);
            r.servos = [rule(j[0], bm[0], fh, zh), rule(j[1], bm[1], fe, ze)];
        }
        let g = r.servos;
        let ps = PipelineSettings {
            report: false,
            continue_infeasible: true,
            optimum: Some(optimum.clone()),
            ..PipelineSettings::default()
        };
        if std::env::var("SERVO_GAINS_QUICK").is_ok_and(|v| v == "1") {
            let band = flexslew::pipeline::desired_band_hz(&optimum, &settings);
            let sigma = flexslew::precompensate::band_smoothing_s(band).expect("band");
            quick(&r, &optimum.trajectory, name, &label, optimum.t_f, sigma);
            continue;
        }
        let t1 = std::time::Instant::now();
        let res = match common::pipeline(&r, &ps, &format!("servo-gains-{name}")) {
            Ok(x) => x,
            Err(e) => {
                println!(
                    "{}",
                    json!({"maneuver": name, "candidate": label, "error": e})
                );
                continue;
            }
        };
        // Natural frequency and damping ratio of Eq. (6) at the extremes of J.
        let loop_at = |jj: f64, k: usize| {
            let w = (g[k].kp / jj).sqrt();
            [w / (2.0 * PI), (g[k].kd + bm[k]) / (2.0 * w * jj)]
        };
        let noise = |k: usize| {
            ((g[k].kp * enc).powi(2) + (g[k].kd * tach).powi(2)).sqrt() / r.motors[k].torque_max
        };
        let m = |t: &flexslew::testbed::TestbedRun| {
            let x = t.metrics;
            json!({
                "max_cm": 100.0 * x.max_tip_deviation_m,
                "rms_cm": 100.0 * x.rms_tip_deviation_m,
                "residual_mm": 1000.0 * x.residual_vibration_m,
                "joints_deg": x.max_joint_error_deg,
                "saturation_s": x.saturation_s,
            })
        };
        // Measured torque noise: RMS of the period-to-period torque change / √2 over the
        // whole run (white noise of σ gives σ; the planned torque's own change is small).
        let jitter = |t: &flexslew::testbed::TestbedRun, k: usize| {
            let tau: Vec<f64> = t
                .log
                .rows
                .iter()
                .map(|x| if k == 0 { x.tau1 } else { x.tau2 })
                .collect();
            let n = tau.len().max(2) - 1;
            let ss: f64 = tau.windows(2).map(|w| (w[1] - w[0]).powi(2)).sum();
            (ss / n as f64 / 2.0).sqrt() / r.motors[k].torque_max
        };
        let line = json!({
            "torque_jitter_fraction_B": [jitter(&res.b, 0), jitter(&res.b, 1)],
            "torque_jitter_fraction_C_servo_model": [jitter(&res.c_servo_model, 0), jitter(&res.c_servo_model, 1)],
            "maneuver": name,
            "candidate": label,
            "t_f": optimum.t_f,
            "gains": [[g[0].kp, g[0].kd], [g[1].kp, g[1].kd]],
            "hub_loop_hz_zeta": [loop_at(j[0], 0), loop_at(j1_least, 0)],
            "elbow_loop_hz_zeta": loop_at(j[1], 1),
            "torque_noise_fraction": [noise(0), noise(1)],
            "A": m(&res.a),
            "B": m(&res.b),
            "C_identified": m(&res.c_identified),
            "C_servo_model": m(&res.c_servo_model),
            "hub_fit": {"status": res.hub_fit.fit_status.to_string(), "r2": res.hub_fit.r2,
                "poles": [res.hub_fit.poles[0].re, res.hub_fit.poles[0].im, res.hub_fit.poles[1].re, res.hub_fit.poles[1].im],
                "zero": res.hub_fit.zero, "dc_gain": res.hub_fit.dc_gain,
                "iterations": res.hub_iterations.len(),
                "tf": [res.hub_fit.tf.k, res.hub_fit.tf.n0, res.hub_fit.tf.d1, res.hub_fit.tf.d0],
                "changes": res.hub_iterations.iter().map(|h| h.change).collect::<Vec<_>>(),
                "prior_max_cm": res.hub_iterations.iter().map(|h| 100.0 * h.prior_run.max_tip_deviation_m).collect::<Vec<_>>()},
            "hub_only": m(&res.hub_only),
            "elbow_fit": res.elbow_fit.as_ref().map(|f| json!({"status": f.fit_status.to_string(), "r2": f.r2})),
            "elbow_choice": res.elbow_candidates[res.elbow_choice].method,
            "versine": {"status": format!("{:?}", res.versine.status), "evaluations": res.versine.evaluations},
            "notes": res.notes,
            "seconds": t1.elapsed().as_secs_f64(),
        });
        println!("{line}");
    }
}

/// A, B and C by the servo-model inverse only.
fn quick(
    r: &Robot,
    tr: &flexslew::trajectory::Trajectory,
    name: &str,
    label: &str,
    t_f: f64,
    sigma: f64,
) {
    use flexslew::precompensate::{precompensate, ElbowMethod, HubMethod, PrecompSettings};
    use flexslew::testbed::{run_testbed, Strategy, TestbedSettings};
    let ts = TestbedSettings::default();
    let cmd = precompensate(
        tr,
        &HubMethod::ServoModel(flexslew::precompensate::ServoModel::of(r, 0)),
        &ElbowMethod::ServoModel(flexslew::precompensate::ServoModel::of(r, 1)),
        &PrecompSettings {
            smoothing_s: sigma,
            ..PrecompSettings::for_robot(r)
        },
    )
    .expect("servo-model commands");
    let m = |s: Strategy| {
        let x = run_testbed(r, tr, s, &ts).expect("testbed").metrics;
        json!({
            "max_cm": 100.0 * x.max_tip_deviation_m,
            "rms_cm": 100.0 * x.rms_tip_deviation_m,
            "residual_mm": 1000.0 * x.residual_vibration_m,
            "joints_deg": x.max_joint_error_deg,
            "saturation_s": x.saturation_s,
        })
    };
    let g = r.servos;
    println!(
        "{}",
        json!({
            "maneuver": name, "candidate": label, "t_f": t_f,
            "gains": [[g[0].kp, g[0].kd], [g[1].kp, g[1].kd]],
            "A": m(Strategy::A), "B": m(Strategy::B),
            "C_servo_model": m(Strategy::C(cmd.commands)),
        })
    );
}
