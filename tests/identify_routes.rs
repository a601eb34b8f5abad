//! Exploration harness (ignored): routes to the hub inverse on the default line.
use flexslew::commands::JointCommands;
use flexslew::identify::lm::{minimize, LmSettings, Residuals};
use flexslew::identify::{identify, IdentifySettings, ServoLog, TransferFunction};
use flexslew::precompensate::{precompensate, ElbowMethod, HubMethod, PrecompSettings};
use flexslew::testbed::{run_testbed, Strategy, TestbedRun, TestbedSettings};
use flexslew::trajectory::Trajectory;
use flexslew::Robot;
use nalgebra::SVector;

fn log_of(run: &TestbedRun, j: u8, upto: Option<f64>) -> ServoLog {
    let rows: Vec<_> = run
        .log
        .rows
        .iter()
        .filter(|r| upto.is_none_or(|u| r.t <= u + 1e-9))
        .collect();
    let t = rows.iter().map(|r| r.t).collect();
    let (c, m) = if j == 1 {
        (
            rows.iter().map(|r| r.q1c).collect(),
            rows.iter().map(|r| r.q1_enc).collect(),
        )
    } else {
        (
            rows.iter().map(|r| r.q2c).collect(),
            rows.iter().map(|r| r.q2_enc).collect(),
        )
    };
    ServoLog::new(t, c, m, "run").unwrap()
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

fn tfs(tf: &TransferFunction) -> String {
    let p = tf.poles();
    format!(
        "K {:.4} n0 {:.3} d1 {:.3} d0 {:.3} | poles {:.2}{:+.2}i {:.2} zero {:.2} dc {:.4}",
        tf.k,
        tf.n0,
        tf.d1,
        tf.d0,
        p[0].re,
        p[0].im,
        p[1].re,
        -tf.n0,
        tf.dc_gain()
    )
}

/// θ_m = [K(s+n0) θ_c − g τ]/(s² + d1 s + d0); x = ln(K, n0, d1, d0, g).
struct TwoInput<'a> {
    u: &'a [f64],
    tau: &'a [f64],
    y: &'a [f64],
    lo: usize,
    hi: usize,
    h: f64,
}
impl TwoInput<'_> {
    fn sim(&self, x: &SVector<f64, 5>, out: &mut [f64]) -> bool {
        let tf = TransferFunction {
            k: x[0].exp(),
            n0: x[1].exp(),
            d1: x[2].exp(),
            d0: x[3].exp(),
        };
        let g = x[4].exp();
        let Ok(d) = tf.discretize(self.h) else {
            return false;
        };
        let mut s = nalgebra::Vector2::new(self.u[0] / tf.d0, 0.0);
        let mut z = nalgebra::Vector2::new(self.tau[0] / tf.d0, 0.0);
        for k in 0..self.hi {
            out[k] = d.c.dot(&s) - g * z[0];
            s = d.ad * s + d.bd * self.u[k];
            z = d.ad * z + d.bd * self.tau[k];
        }
        out[..self.hi].iter().all(|v| v.is_finite())
    }
}
impl Residuals<5> for TwoInput<'_> {
    fn count(&self) -> usize {
        self.hi - self.lo
    }
    fn eval(&mut self, x: &SVector<f64, 5>, r: &mut [f64]) -> bool {
        let mut out = vec![0.0; self.hi];
        if !self.sim(x, &mut out) {
            return false;
        }
        for i in self.lo..self.hi {
            r[i - self.lo] = out[i] - self.y[i];
        }
        true
    }
}

fn torque_at(tr: &Trajectory, t: &[f64], j: u8) -> Vec<f64> {
    let h = tr.samples[1].t - tr.samples[0].t;
    t.iter()
        .map(|&t| {
            let i = (t / h).round() as usize;
            tr.samples
                .get(i)
                .map_or(0.0, |s| if j == 1 { s.tau1 } else { s.tau2 })
        })
        .collect()
}

fn fit_two(log: &ServoLog, tau: &[f64], start: &TransferFunction, hi: usize) -> ([f64; 5], f64) {
    let mut p = TwoInput {
        u: &log.command,
        tau,
        y: &log.measured,
        lo: 0,
        hi,
        h: log.dt,
    };
    let mut best: Option<(SVector<f64, 5>, f64)> = None;
    for g0 in [0.01f64, 0.1, 1.0, 10.0, 100.0, 1000.0] {
        let x0 = SVector::<f64, 5>::new(
            start.k.ln(),
            start.n0.ln(),
            start.d1.ln(),
            start.d0.ln(),
            (g0 * start.d0 / 30.0).ln(),
        );
        let s = LmSettings {
            max_iterations: 500,
            max_evaluations: 20000,
            ..LmSettings::default()
        };
        if let Some(r) = minimize(&mut p, x0, &s) {
            if best.as_ref().is_none_or(|b| r.cost < b.1) {
                best = Some((r.x, r.cost));
            }
        }
    }
    let (x, cost) = best.unwrap();
    (std::array::from_fn(|i| x[i].exp()), cost)
}

/// Add (g/K) τ/(s + n0) to the hub command (the torque input's inverse).
fn add_torque_term(cmd: &mut JointCommands, tr: &Trajectory, p: &[f64; 5], j: u8) {
    let (k, n0, g) = (p[0], p[1], p[4]);
    let t: Vec<f64> = cmd.samples.iter().map(|s| s.t).collect();
    let tau = torque_at(tr, &t, j);
    let h = t[1] - t[0];
    let a = (-n0 * h).exp();
    let mut v = 0.0;
    for (i, s) in cmd.samples.iter_mut().enumerate() {
        let (add, addd) = (g / k * v, g / k * (tau[i] - n0 * v));
        if j == 1 {
            s.q1c += add;
            s.q1cdot += addd;
        } else {
            s.q2c += add;
            s.q2cdot += addd;
        }
        let tn = tau.get(i + 1).copied().unwrap_or(0.0);
        // Exact for a piecewise-linear τ between samples.
        let b0 = (1.0 - a) / n0;
        let b1 = (h - b0) / (n0 * h);
        v = a * v + b0 * tau[i] + b1 * (tn - tau[i]);
    }
}

#[test]
#[ignore]
fn routes() {
    let robot = Robot::sandia();
    let path = std::env::var("FLEXSLEW_TRAJ").expect("FLEXSLEW_TRAJ");
    let tr = Trajectory::read_csv(std::path::Path::new(&path)).unwrap();
    let t_f = tr.duration();
    let ts = TestbedSettings {
        node_log_every: 0,
        ..TestbedSettings::default()
    };
    let precomp = PrecompSettings {
        smoothing_s: std::env::var("SMOOTH").map_or(0.03, |v| v.parse().unwrap()),
        ..PrecompSettings::for_robot(&robot)
    };
    let b = run_testbed(&robot, &tr, Strategy::B, &ts).unwrap();
    show("B", &b);
    let route = std::env::var("ROUTE").unwrap_or_default();
    let win_end: f64 = std::env::var("WIN").map_or(t_f, |v| v.parse().unwrap());
    let is = IdentifySettings {
        window: Some((0.0, win_end)),
        ..IdentifySettings::default()
    };
    let mut run = b.clone();
    let mut prev: Option<TransferFunction> = None;
    for it in 0..8 {
        let mut l = log_of(&run, 1, None);
        if let Ok(rec) = std::env::var("EXCL") {
            let tau: Vec<f64> = run.log.rows.iter().map(|r| r.tau1).collect();
            l.exclude_saturated(
                &tau,
                robot.motors[0].torque_max * (1.0 - 1e-9),
                rec.parse().unwrap(),
            );
        }
        let Ok(fit) = identify(&l, &is) else {
            println!("iter {it}: identification failed");
            break;
        };
        println!(
            "iter {it}: fit R2 {:.6} {} cond {:.3e} relstd {:?} excl {} {}",
            fit.r2,
            fit.fit_status,
            fit.condition_number,
            fit.relative_std.map(|r| r.map(|v| (v * 1e4).round() / 1e4)),
            fit.excluded,
            tfs(&fit.tf)
        );
        let tf = match (route.as_str(), prev) {
            ("damped", Some(p)) => TransferFunction {
                k: (p.k * fit.tf.k).sqrt(),
                n0: (p.n0 * fit.tf.n0).sqrt(),
                d1: (p.d1 * fit.tf.d1).sqrt(),
                d0: (p.d0 * fit.tf.d0).sqrt(),
            },
            _ => fit.tf,
        };
        let mut cmd = precompensate(
            &tr,
            &HubMethod::Inverse(tf),
            &ElbowMethod::Optimal,
            &precomp,
        )
        .unwrap()
        .commands;
        if route == "torque" {
            let log = log_of(&run, 1, None);
            let tau = torque_at(&tr, &log.t, 1);
            let hi = log.t.partition_point(|&t| t <= win_end + 1e-9);
            let (p, cost) = fit_two(&log, &tau, &fit.tf, hi);
            println!("  two-input fit {p:?} cost {cost:.3e}");
            cmd = precompensate(
                &tr,
                &HubMethod::Inverse(TransferFunction {
                    k: p[0],
                    n0: p[1],
                    d1: p[2],
                    d0: p[3],
                }),
                &ElbowMethod::Optimal,
                &precomp,
            )
            .unwrap()
            .commands;
            add_torque_term(&mut cmd, &tr, &p, 1);
        }
        run = run_testbed(&robot, &tr, Strategy::C(cmd), &ts).unwrap();
        if std::env::var("DUMP").is_ok() && it == 0 {
            let tq = torque_at(
                &tr,
                &run.log.rows.iter().map(|r| r.t).collect::<Vec<_>>(),
                1,
            );
            let qd = |t: f64| {
                tr.samples
                    .get((t / 1e-3).round() as usize)
                    .map_or(tr.samples.last().unwrap().q1, |s| s.q1)
            };
            for (i, r) in run.log.rows.iter().enumerate().step_by(25) {
                println!("t {:.3} q1* {:.4} q1c {:.4} q1c' {:.3} enc {:.4} tau1 {:.3} tau* {:.3} q2c {:.4} q2enc {:.4}", r.t, qd(r.t), r.q1c, r.q1cdot, r.q1_enc, r.tau1, tq[i], r.q2c, r.q2_enc);
            }
        }
        show(&format!("  hub-precompensated run {it}"), &run);
        prev = Some(tf);
    }
}
