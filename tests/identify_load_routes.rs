//! Two routes to C by the identified operators, measured on the default arm and line
//! (ignored: tens of testbed runs each; `FLEXSLEW_TRAJ=trajectory.csv cargo test --release
//! --test identify_load_routes -- --ignored --nocapture`, `FLEXSLEW_STIFF=1` for the stiffer
//! servo gains hub K_p 120 K_D 12, elbow K_p 16 K_D 1.2): `load_routes`, operators with the
//! planned torque as a second input, inverted and iterated; `learning_routes`, the
//! pipeline's learning iteration with its knobs. Printed, not asserted: the figures are the
//! record in `docs/identification.md`.
use flexslew::identify::{identify, identify_with_load, IdentifySettings, LoadFit, ServoLog};
use flexslew::precompensate::{precompensate, ElbowMethod, HubMethod, PrecompSettings};
use flexslew::testbed::{run_testbed, Strategy, TestbedRun, TestbedSettings};
use flexslew::trajectory::Trajectory;
use flexslew::Robot;

fn log_of(robot: &Robot, run: &TestbedRun, j: u8) -> ServoLog {
    let rows = &run.log.rows;
    let t = rows.iter().map(|r| r.t).collect();
    let (c, m, tau): (Vec<f64>, Vec<f64>, Vec<f64>) = if j == 1 {
        (
            rows.iter().map(|r| r.q1c).collect(),
            rows.iter().map(|r| r.q1_enc).collect(),
            rows.iter().map(|r| r.tau1).collect(),
        )
    } else {
        (
            rows.iter().map(|r| r.q2c).collect(),
            rows.iter().map(|r| r.q2_enc).collect(),
            rows.iter().map(|r| r.tau2).collect(),
        )
    };
    let mut l = ServoLog::new(t, c, m, "run").unwrap();
    let tmax = robot.motors[usize::from(j - 1)].torque_max;
    l.exclude_saturated(&tau, tmax * (1.0 - 1e-9), 0.05);
    l
}

fn planned(tr: &Trajectory, t: &[f64], j: u8) -> Vec<f64> {
    let h = tr.samples[1].t - tr.samples[0].t;
    t.iter()
        .map(|&t| {
            tr.samples.get((t / h).round() as usize).map_or(0.0, |s| {
                if j == 1 {
                    s.tau1
                } else {
                    s.tau2
                }
            })
        })
        .collect()
}

fn show(label: &str, run: &TestbedRun) {
    let m = run.metrics;
    println!(
        "{label}: tip {:.2} cm, joints {:.2}/{:.2} deg, sat {:.3}/{:.3} s",
        100.0 * m.max_tip_deviation_m,
        m.max_joint_error_deg[0],
        m.max_joint_error_deg[1],
        m.saturation_s[0],
        m.saturation_s[1]
    );
}

fn report(label: &str, f: &LoadFit) {
    let tf = &f.operator.tf;
    let p = tf.poles();
    println!(
        "  {label}: {} | R² {:.6} cond {:.3e} | K {:.4} n0 {:.3} d1 {:.3} d0 {:.3} g {:.4} | poles {:.2}{:+.2}i {:.2}{:+.2}i zero {:.2} dc {:.4} | rel std {:?}",
        f.fit_status,
        f.r2,
        f.condition_number,
        tf.k,
        tf.n0,
        tf.d1,
        tf.d0,
        f.operator.g,
        p[0].re,
        p[0].im,
        p[1].re,
        p[1].im,
        -tf.n0,
        tf.dc_gain(),
        f.relative_std.map(|r| r.map(|v| (v * 1e4).round() / 1e4))
    );
}

#[test]
#[ignore]
fn load_routes() {
    let mut robot = Robot::sandia();
    if std::env::var("FLEXSLEW_STIFF").is_ok() {
        robot.servos[0].kp = 120.0;
        robot.servos[0].kd = 12.0;
        robot.servos[1].kp = 16.0;
        robot.servos[1].kd = 1.2;
    }
    let tr = match std::env::var("FLEXSLEW_TRAJ") {
        Ok(p) => Trajectory::read_csv(std::path::Path::new(&p)).unwrap(),
        Err(_) => {
            flexslew::plan::optimize(
                &robot,
                &flexslew::plan::OptimizeSettings::default(),
                &mut |_| flexslew::rqp::Action::Continue,
            )
            .unwrap()
            .trajectory
        }
    };
    let smoothing: f64 = std::env::var("FLEXSLEW_SMOOTH")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(0.005);
    let precomp = PrecompSettings {
        smoothing_s: smoothing,
        ..PrecompSettings::for_robot(&robot)
    };
    let ts = TestbedSettings {
        node_log_every: 0,
        ..TestbedSettings::default()
    };
    let run = |hub: &HubMethod, elbow: &ElbowMethod| {
        let cmd = precompensate(&tr, hub, elbow, &precomp).unwrap();
        run_testbed(&robot, &tr, Strategy::C(cmd.commands), &ts).unwrap()
    };
    let window = precompensate(
        &tr,
        &HubMethod::Optimal,
        &ElbowMethod::Versine(flexslew::precompensate::PAPER_VERSINE),
        &precomp,
    )
    .unwrap()
    .elbow_window;
    println!(
        "t_f {:.4} s, elbow window {window:?}, smoothing {smoothing}",
        tr.duration()
    );
    let b = run_testbed(&robot, &tr, Strategy::B, &ts).unwrap();
    show("B", &b);
    let fit_on = |r: &TestbedRun, j: u8| {
        let log = log_of(&robot, r, j);
        let tau = planned(&tr, &log.t, j);
        let s = IdentifySettings {
            window: if j == 2 { window } else { None },
            ..IdentifySettings::default()
        };
        (identify_with_load(&log, &tau, &s), identify(&log, &s))
    };
    // Route L1: the hub alone, iterated; elbow on q2*.
    let mut last = b.clone();
    let mut hub = HubMethod::Optimal;
    for it in 0..5 {
        let (lf, _) = fit_on(&last, 1);
        let Ok(lf) = lf else {
            println!("  hub fit failed: {lf:?}");
            break;
        };
        report(&format!("hub, iteration {it}"), &lf);
        hub = HubMethod::InverseWithLoad(lf.operator);
        last = run(&hub, &ElbowMethod::Optimal);
        show("  hub precompensated, elbow q2*", &last);
    }
    // Route L2: both joints, iterated (the elbow in its active window).
    let mut last = b.clone();
    let mut elbow = ElbowMethod::Optimal;
    let mut hub2 = HubMethod::Optimal;
    for it in 0..6 {
        let (h, hs) = fit_on(&last, 1);
        let (e, es) = fit_on(&last, 2);
        match &h {
            Ok(f) => {
                report(&format!("L2 hub, iteration {it}"), f);
                hub2 = HubMethod::InverseWithLoad(f.operator);
            }
            Err(e) => println!("  hub: {e}"),
        }
        if let Ok(f) = &hs {
            println!("  (single-input hub: {} R² {:.5})", f.fit_status, f.r2);
        }
        match &e {
            Ok(f) => {
                report(&format!("L2 elbow, iteration {it}"), f);
                elbow = ElbowMethod::WindowInverseWithLoad(f.operator);
            }
            Err(e) => println!("  elbow: {e}"),
        }
        if let Ok(f) = &es {
            println!("  (single-input elbow: {} R² {:.5})", f.fit_status, f.r2);
        }
        last = run(&hub2, &elbow);
        show(&format!("  C, iteration {it}"), &last);
    }
    let _ = hub;
}

/// The learning route by hand (the pipeline's `learning`, with its knobs): from B, each
/// run's encoder error low-passed and corrected by the inverse of the hub operator fitted on
/// B (unit operator on the elbow unless its fit is ok). `FLEXSLEW_SIGMA` (default 0.05 s),
/// `FLEXSLEW_GAIN` (0.5), `FLEXSLEW_ITERS` (10); `FLEXSLEW_REFIT=1` re-identifies on every
/// run, `FLEXSLEW_DELTA=1` identifies on the change between the last two runs (each keeps
/// the last ok operator).
#[test]
#[ignore]
fn learning_routes() {
    use flexslew::precompensate::learn::{extend, learning_step, LearnSettings, Learner};
    let mut robot = Robot::sandia();
    if std::env::var("FLEXSLEW_STIFF").is_ok() {
        robot.servos[0].kp = 120.0;
        robot.servos[0].kd = 12.0;
        robot.servos[1].kp = 16.0;
        robot.servos[1].kd = 1.2;
    }
    let tr = Trajectory::read_csv(std::path::Path::new(
        &std::env::var("FLEXSLEW_TRAJ").unwrap(),
    ))
    .unwrap();
    let env = |k: &str, d: f64| {
        std::env::var(k)
            .ok()
            .and_then(|s| s.parse().ok())
            .unwrap_or(d)
    };
    let ls = LearnSettings {
        smoothing_s: env("FLEXSLEW_SIGMA", 0.05),
        gain: env("FLEXSLEW_GAIN", 0.5),
        iterations: env("FLEXSLEW_ITERS", 10.0) as usize,
        ..LearnSettings::default()
    };
    let (refit, delta) = (
        std::env::var("FLEXSLEW_REFIT").is_ok(),
        std::env::var("FLEXSLEW_DELTA").is_ok(),
    );
    let ts = TestbedSettings {
        node_log_every: 0,
        settle_time: ls.extend_s,
        ..TestbedSettings::default()
    };
    let precomp = PrecompSettings::for_robot(&robot);
    let window = precompensate(
        &tr,
        &HubMethod::Optimal,
        &ElbowMethod::Versine(flexslew::precompensate::PAPER_VERSINE),
        &precomp,
    )
    .unwrap()
    .elbow_window;
    let mut cmd = extend(
        &flexslew::commands::JointCommands::from_trajectory(&tr),
        ls.extend_s,
    );
    let mut run = run_testbed(&robot, &tr, Strategy::C(cmd.clone()), &ts).unwrap();
    show("B", &run);
    let mut learners = [Learner::None, Learner::Unit];
    let mut prev: Option<TestbedRun> = None;
    for it in 1..=ls.iterations {
        for j in [1u8, 2] {
            if it > 1 && !refit && !delta {
                continue;
            }
            let mut log = log_of(&robot, &run, j);
            if let (true, Some(p)) = (delta, &prev) {
                let pl = log_of(&robot, p, j);
                let n = log.len().min(pl.len());
                let du = (0..n).map(|i| log.command[i] - pl.command[i]).collect();
                let dy = (0..n).map(|i| log.measured[i] - pl.measured[i]).collect();
                let ex = (0..n)
                    .map(|i| log.is_excluded(i) || pl.is_excluded(i))
                    .collect();
                log = ServoLog::new(log.t[..n].to_vec(), du, dy, "change").unwrap();
                log.excluded = ex;
            }
            let s = IdentifySettings {
                window: if j == 2 { window } else { None },
                ..IdentifySettings::default()
            };
            match identify(&log, &s) {
                Ok(f) if f.fit_status.is_ok() => {
                    learners[usize::from(j - 1)] = Learner::Inverse(f.tf);
                    println!(
                        "  joint {j}: ok R² {:.5} K {:.3} n0 {:.3} d1 {:.3} d0 {:.3}",
                        f.r2, f.tf.k, f.tf.n0, f.tf.d1, f.tf.d0
                    );
                }
                Ok(f) => println!("  joint {j}: {} (previous kept)", f.fit_status),
                Err(e) => println!("  joint {j}: {e} (previous kept)"),
            }
        }
        let n = cmd.samples.len();
        let last = *tr.samples.last().unwrap();
        let e: Vec<Vec<f64>> = (0..2)
            .map(|j| {
                (0..n)
                    .map(|i| {
                        let s = tr.samples.get(i).copied().unwrap_or(last);
                        let r = &run.log.rows[i];
                        if j == 0 {
                            s.q1 - r.q1_enc
                        } else {
                            s.q2 - r.q2_enc
                        }
                    })
                    .collect()
            })
            .collect();
        learning_step(&mut cmd, [&e[0], &e[1]], learners, window, &ls).unwrap();
        prev = Some(run);
        run = run_testbed(&robot, &tr, Strategy::C(cmd.clone()), &ts).unwrap();
        show(&format!("C, run {it}"), &run);
    }
}
