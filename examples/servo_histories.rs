//! The study of docs/identification.md ("The band of the desired histories"): what the
//! desired joint histories of an optimum contain, and what the pipeline's strategy C makes
//! of them with and without a low-pass before they are inverted.
//!
//!     cargo run --release --example servo_histories -- MANEUVER [SIGMA...]
//!
//! MANEUVER is `default`, `reverse`, `diagonal`, `short` (the 0.2 m line), `payload` (0.5 kg
//! at the tip) or a robot file (`*.toml`). The optimum is solved once. Printed on stdout, one JSON object each:
//! - the content of the desired histories q, q̇, q̈ of both joints (as the servos are given
//!   them: the trajectory, then held at its end) above the plan's rest cutoff and above the
//!   servo loops' natural frequency, during the slew, with and without the rule's low-pass;
//!   the joint rates at t_f; and the design model's free motion after t_f (zero torque);
//! - for each SIGMA (a standard deviation in s for both routes, `ID/SRV` for the identified
//!   operators and the servo-model inverse apart, `hand` for the earlier hand-set
//!   0.03/0.005, or `rule`: the pipeline's defaults, the operator rule before the
//!   identified operators and the band rule before the servo-model inverse), the pipeline
//!   with that smoothing: the maximum tip deviation and joint errors of C by the
//!   servo-model inverse and by the identified operators (and of the paper's single-inverse
//!   step, which the smoothing changes; the learning route does not use it).

mod common;
#[path = "../tests/common/replay.rs"]
#[allow(dead_code)]
mod replay;

use flexslew::pipeline::desired_band_hz;
use flexslew::pipeline::PipelineSettings;
use flexslew::plan::{OptimizeResult, OptimizeSettings};
use flexslew::precompensate::band_smoothing_s;
use flexslew::Robot;
use serde_json::json;
use std::f64::consts::PI;

/// The part of `x` (sampled every `h`) above `f0` Hz: the history extended by `pad` samples
/// of `before` before it and of its last value after it, mirrored (so that the periodic
/// extension is continuous), and the DFT bins above `f0` kept.
fn above(x: &[f64], h: f64, f0: f64, pad: usize, before: f64) -> Vec<f64> {
    let n0 = x.len();
    let mut y: Vec<f64> = std::iter::repeat_n(before, pad)
        .chain(x.iter().copied())
        .chain(std::iter::repeat_n(x[n0 - 1], pad))
        .collect();
    let m = y.len();
    let mirrored: Vec<f64> = y.iter().rev().copied().collect();
    y.extend(mirrored);
    let n = y.len();
    let (cos, sin): (Vec<f64>, Vec<f64>) = (0..n)
        .map(|k| {
            let a = 2.0 * PI * k as f64 / n as f64;
            (a.cos(), a.sin())
        })
        .unzip();
    let df = 1.0 / (n as f64 * h);
    let kmin = (f0 / df).ceil() as usize;
    let mut spec = vec![(0.0, 0.0); n];
    for (k, s) in spec
        .iter_mut()
        .enumerate()
        .take(n / 2 + 1)
        .skip(kmin.max(1))
    {
        let (mut re, mut im) = (0.0, 0.0);
        for (j, v) in y.iter().enumerate() {
            let i = (k * j) % n;
            re += v * cos[i];
            im -= v * sin[i];
        }
        *s = (re, im);
    }
    (pad..m - pad)
        .map(|j| {
            let mut acc = 0.0;
            for (k, &(re, im)) in spec.iter().enumerate().take(n / 2 + 1).skip(kmin.max(1)) {
                let i = (k * j) % n;
                let w = if 2 * k == n { 1.0 } else { 2.0 };
                acc += w * (re * cos[i] - im * sin[i]);
            }
            acc / n as f64
        })
        .collect()
}

fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |m: f64, x| m.max(x.abs()))
}

fn rms(v: &[f64]) -> f64 {
    (v.iter().map(|x| x * x).sum::<f64>() / v.len().max(1) as f64).sqrt()
}

/// Zero-phase Gaussian smoothing (standard deviation `sigma`), `before` beyond the first
/// sample and the last value held beyond the last: the pipeline's.
fn gauss(v: &[f64], h: f64, sigma: f64, before: f64) -> Vec<f64> {
    if sigma <= 0.0 {
        return v.to_vec();
    }
    let half = (3.0 * sigma / h).ceil() as isize;
    let w: Vec<f64> = (-half..=half)
        .map(|k| (-0.5 * (k as f64 * h / sigma).powi(2)).exp())
        .collect();
    let total: f64 = w.iter().sum();
    let n = v.len() as isize;
    (0..n)
        .map(|i| {
            w.iter()
                .enumerate()
                .map(|(j, wk)| {
                    let k = i + j as isize - half;
                    wk * if k < 0 {
                        before
                    } else {
                        v[k.min(n - 1) as usize]
                    }
                })
                .sum::<f64>()
                / total
        })
        .collect()
}

/// The six desired histories as the servos are given them: the trajectory on [0, t_f],
/// then `tail` samples held at the end (q at its last value, rates zero).
fn desired(tr: &flexslew::trajectory::Trajectory, tail: usize) -> [Vec<f64>; 6] {
    let s = &tr.samples;
    let pick = |f: fn(&flexslew::trajectory::TrajectorySample) -> f64, hold: bool| {
        let mut v: Vec<f64> = s.iter().map(f).collect();
        let end = if hold { v[v.len() - 1] } else { 0.0 };
        v.extend(std::iter::repeat_n(end, tail));
        v
    };
    [
        pick(|x| x.q1, true),
        pick(|x| x.q2, true),
        pick(|x| x.q1dot, false),
        pick(|x| x.q2dot, false),
        pick(|x| x.q1ddot, false),
        pick(|x| x.q2ddot, false),
    ]
}

const NAMES: [&str; 6] = ["q1", "q2", "q1dot", "q2dot", "q1ddot", "q2ddot"];

/// Content of each history above `f_band` and above `f_servo` on [0, t_f] (first `n`
/// samples): max and RMS.
fn content(h6: &[Vec<f64>; 6], h: f64, n: usize, f_band: f64, f_servo: f64) -> serde_json::Value {
    let mut out = serde_json::Map::new();
    for (k, v) in h6.iter().enumerate() {
        // At rest before the start: q held, rates zero.
        let before = if k < 2 { v[0] } else { 0.0 };
        let hb = above(v, h, f_band, 500, before);
        let hs = above(v, h, f_servo, 500, before);
        out.insert(
            NAMES[k].into(),
            json!({
                "max": max_abs(&v[..n]),
                "above_band_max": max_abs(&hb[..n]), "above_band_rms": rms(&hb[..n]),
                "above_servo_max": max_abs(&hs[..n]), "above_servo_rms": rms(&hs[..n]),
            }),
        );
    }
    out.into()
}

/// The design model's free motion after t_f: the torque law of Eq. (2) from rest at A,
/// zero torque after t_f, over [0, t_f + 2 s] at 0.125 ms, sampled every 1 ms.
fn free_motion(
    robot: &Robot,
    settings: &OptimizeSettings,
    r: &OptimizeResult,
    f_band: f64,
) -> serde_json::Value {
    let h = 1.25e-4;
    let hist = replay::torque_law_history(robot, settings, r, r.t_f + 2.0, h);
    let every = 8;
    let after: Vec<usize> = (0..hist.t.len())
        .filter(|&i| hist.t[i] > r.t_f && i % every == 0)
        .collect();
    let pick = |v: &[f64]| after.iter().map(|&i| v[i]).collect::<Vec<f64>>();
    let (q1d, q2d) = (pick(&hist.q1dot), pick(&hist.q2dot));
    let (q1, q2) = (pick(&hist.q1), pick(&hist.q2));
    let hb = |v: &[f64]| max_abs(&above(v, h * every as f64, f_band, 0, v[0]));
    // The dominant frequency of each joint's rate after t_f (peak of its DFT magnitude).
    let peak = |v: &[f64]| {
        let n = v.len();
        let dt = h * every as f64;
        (1..n / 2)
            .map(|k| {
                let (mut re, mut im) = (0.0, 0.0);
                for (j, x) in v.iter().enumerate() {
                    let a = 2.0 * PI * (k * j % n) as f64 / n as f64;
                    re += x * a.cos();
                    im -= x * a.sin();
                }
                (k as f64 / (n as f64 * dt), re.hypot(im))
            })
            .fold((0.0, 0.0), |b, x| if x.1 > b.1 { x } else { b })
            .0
    };
    let spread = |v: &[f64]| {
        let (a, b) = v
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
                (a.min(x), b.max(x))
            });
        b - a
    };
    let i_f = hist.t.iter().position(|&t| t >= r.t_f).unwrap_or(0);
    json!({
        "rates_at_t_f": [hist.q1dot[i_f], hist.q2dot[i_f]],
        "q_peak_to_peak_rad": [spread(&q1), spread(&q2)],
        "qdot_max": [max_abs(&q1d), max_abs(&q2d)],
        "qdot_above_band_max": [hb(&q1d), hb(&q2d)],
        "qdot_peak_hz": [peak(&q1d), peak(&q2d)],
    })
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let name = args.first().map_or("default", |s| s.as_str());
    let robot = common::maneuver(name);
    let settings = OptimizeSettings::default();
    let opt = common::optimum(name, &robot);
    let f_band = desired_band_hz(&opt, &settings);
    let sigma_rule = band_smoothing_s(f_band).expect("band");
    // The servo loops' natural frequency on the joint's largest rigid inertia (Eq. 6).
    let (_, j1, j2) = common::joint_inertias(&robot, &opt);
    let f_servo = [
        (robot.servos[0].kp / j1).sqrt() / (2.0 * PI),
        (robot.servos[1].kp / j2).sqrt() / (2.0 * PI),
    ];
    let h = opt.trajectory.samples[1].t - opt.trajectory.samples[0].t;
    let n = opt.trajectory.samples.len();
    let raw = desired(&opt.trajectory, 500);
    let filtered: [Vec<f64>; 6] = std::array::from_fn(|k| {
        let before = if k < 2 { raw[k][0] } else { 0.0 };
        gauss(&raw[k], h, sigma_rule, before)
    });
    let f_s = f_servo[0].min(f_servo[1]);
    // Joint rates at t_f: the trajectory's samples around t_f, linearly interpolated.
    let at_tf = |v: &[f64]| {
        let s = &opt.trajectory.samples;
        let i = s
            .iter()
            .position(|x| x.t >= opt.t_f)
            .unwrap_or(n - 1)
            .max(1);
        let w = (opt.t_f - s[i - 1].t) / (s[i].t - s[i - 1].t);
        v[i - 1] + w * (v[i] - v[i - 1])
    };
    println!(
        "{}",
        json!({
            "maneuver": name,
            "t_f": opt.t_f,
            "status": opt.status.name(),
            "cutoffs_hz": opt.levels.iter().map(|l| l.cutoff_hz).collect::<Vec<_>>(),
            "constrained_modes_hz": opt.constrained_modes_hz,
            "band_hz": f_band,
            "servo_hz": f_servo,
            "sigma_rule_s": sigma_rule,
            "summary_final_joint_rates": opt.final_joint_rates,
            "replay_final_joint_rates": opt.replay_final_joint_rates,
            "trajectory_rates_at_t_f": [at_tf(&raw[2]), at_tf(&raw[3])],
            "filtered_rates_at_t_f": [at_tf(&filtered[2]), at_tf(&filtered[3])],
            "slew": content(&raw, h, n, f_band, f_s),
            "slew_filtered": content(&filtered, h, n, f_band, f_s),
            "after_t_f": free_motion(&robot, &settings, &opt, f_band),
        })
    );
    for label in &args[1..] {
        let num = |x: &str| Some(x.parse::<f64>().expect("SIGMA"));
        let (sid, ssrv) = match label.as_str() {
            "rule" => (None, None),
            "hand" => (Some(0.03), Some(0.005)),
            x => match x.split_once('/') {
                Some((a, b)) => (num(a), num(b)),
                None => (num(x), num(x)),
            },
        };
        let ps = PipelineSettings {
            report: false,
            continue_infeasible: true,
            optimum: Some(opt.clone()),
            identified_smoothing_s: sid,
            servo_model_smoothing_s: ssrv,
            ..PipelineSettings::default()
        };
        let res = match common::pipeline(&robot, &ps, &format!("servo-histories-{name}")) {
            Ok(x) => x,
            Err(e) => {
                println!("{}", json!({"maneuver": name, "sigma": label, "error": e}));
                continue;
            }
        };
        let m = |x: &flexslew::testbed::TestbedMetrics| {
            json!({
                "max_cm": 100.0 * x.max_tip_deviation_m,
                "rms_cm": 100.0 * x.rms_tip_deviation_m,
                "final_mm": 1000.0 * x.final_tip_error_m,
                "joints_deg": x.max_joint_error_deg,
                "saturation_s": x.saturation_s,
            })
        };
        println!(
            "{}",
            json!({
                "maneuver": name,
                "sigma": label,
                "sigma_s": res.smoothing_s,
                "C_servo_model": m(&res.c_servo_model.metrics),
                "C_identified": m(&res.c_identified.metrics),
                "C_identified_route": res.identified_route,
                "C_paper_step": m(&res.c_paper_step),
                "hub_only": m(&res.hub_only.metrics),
                "B": m(&res.b.metrics),
            })
        );
    }
}
