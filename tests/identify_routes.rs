//! Routes to "C by the identified operators" on the default arm and line, measured (ignored:
//! about 300 testbed runs; `cargo test --release --test identify_routes -- --ignored
//! --nocapture`). Each route identifies the hub operator its own way, inverts it if the fit
//! is ok (q_1* otherwise), then the elbow is set by the pipeline's Eq. (9) search (RMS plus
//! maximum elbow error, t_0 inside the maneuver) and strategy C is run. Printed, not
//! asserted: the figures are the record in `docs/identification.md`.
use flexslew::commands::JointCommands;
use flexslew::identify::lm::{minimize, LmSettings, Residuals};
use flexslew::identify::{identify, IdentifySettings, ServoLog, TransferFunction};
use flexslew::precompensate::{
    precompensate, search_versine, ElbowMethod, HubMethod, PrecompSettings, Versine, VersineSearch,
};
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
    excluded: &'a [bool],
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
        for (k, o) in out[..self.hi].iter_mut().enumerate() {
            *o = d.c.dot(&s) - g * z[0];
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
            r[i - self.lo] = if self.excluded.get(i).copied().unwrap_or(false) {
                0.0
            } else {
                out[i] - self.y[i]
            };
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
        excluded: &log.excluded,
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

/// Everything a route needs.
struct Bench {
    robot: Robot,
    tr: Trajectory,
    ts: TestbedSettings,
    precomp: PrecompSettings,
    t_f: f64,
}

impl Bench {
    fn run(&self, cmd: JointCommands, settle: bool) -> TestbedRun {
        let ts = if settle {
            self.ts.clone()
        } else {
            TestbedSettings {
                settle_time: 0.0,
                ..self.ts.clone()
            }
        };
        run_testbed(&self.robot, &self.tr, Strategy::C(cmd), &ts).unwrap()
    }

    /// The hub log of a run for a fit: saturated samples (and 50 ms after) left out.
    fn hub_log(&self, run: &TestbedRun) -> ServoLog {
        let mut l = log_of(run, 1, None);
        let tau: Vec<f64> = run.log.rows.iter().map(|r| r.tau1).collect();
        l.exclude_saturated(&tau, self.robot.motors[0].torque_max * (1.0 - 1e-9), 0.05);
        l
    }

    fn hub_commands(&self, hub: &HubMethod, elbow: &ElbowMethod) -> JointCommands {
        precompensate(&self.tr, hub, elbow, &self.precomp)
            .unwrap()
            .commands
    }

    /// The elbow step of the pipeline on top of `hub` (plus an optional extra hub term),
    /// then C over [0, t_f + settle].
    fn c_with(&self, hub: &HubMethod, extra: &dyn Fn(&mut JointCommands)) -> (TestbedRun, usize) {
        let vs = VersineSearch::default().within_maneuver(self.t_f);
        let mut evals = 0;
        let r = search_versine(
            |k2, omega, t0| {
                evals += 1;
                let mut cmd =
                    self.hub_commands(hub, &ElbowMethod::Versine(Versine { k2, omega, t0 }));
                extra(&mut cmd);
                let (max, rms) =
                    flexslew::pipeline::elbow_error_deg(&self.run(cmd, false), &self.tr);
                Ok::<_, flexslew::io::OutOfRange>(max + rms)
            },
            &vs,
        )
        .unwrap();
        let mut cmd = self.hub_commands(hub, &ElbowMethod::Versine(r.best));
        extra(&mut cmd);
        (self.run(cmd, true), evals + 1)
    }
}

fn hub_of(fit: &flexslew::identify::Fit) -> HubMethod {
    if fit.fit_status.is_ok() {
        HubMethod::Inverse(fit.tf)
    } else {
        HubMethod::Optimal
    }
}

#[test]
#[ignore]
fn routes() {
    let robot = Robot::sandia();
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
    let t_f = tr.duration();
    let bench = Bench {
        precomp: PrecompSettings {
            smoothing_s: 0.03,
            ..PrecompSettings::for_robot(&robot)
        },
        ts: TestbedSettings {
            node_log_every: 0,
            ..TestbedSettings::default()
        },
        robot,
        tr,
        t_f,
    };
    let b = run_testbed(&bench.robot, &bench.tr, Strategy::B, &bench.ts).unwrap();
    show("B", &b);
    let on = |w: f64| IdentifySettings {
        window: Some((0.0, w)),
        ..IdentifySettings::default()
    };
    let end = b.log.rows.last().unwrap().t;
    let report = |label: &str, fit: &flexslew::identify::Fit| {
        println!(
            "{label}: {} | R² {:.6}, cond {:.3e}, {} excluded | {}",
            fit.fit_status,
            fit.r2,
            fit.condition_number,
            fit.excluded,
            tfs(&fit.tf)
        );
    };
    let mut runs = 0;

    // 1. The pipeline's rule: B's log over [0, t_f], saturated samples left out.
    let fit = identify(&bench.hub_log(&b), &on(t_f)).unwrap();
    report("route 1, [0, t_f] without saturation", &fit);
    let (c, n) = bench.c_with(&hub_of(&fit), &|_| {});
    runs += n;
    show("  C", &c);

    // 2. The paper's single step as before: every sample of [0, t_f], inverted whatever
    //    its status (for the record).
    let fit = identify(&log_of(&b, 1, None), &on(t_f)).unwrap();
    report("route 2, [0, t_f] all samples", &fit);
    let (c, n) = bench.c_with(&HubMethod::Inverse(fit.tf), &|_| {});
    runs += n;
    show("  C (inverted regardless)", &c);

    // 3. A window matching how the inverse is used: the whole log (the commands run on
    //    through the tail and the settling), saturated samples left out.
    let fit = identify(&bench.hub_log(&b), &on(end)).unwrap();
    report("route 3, whole log without saturation", &fit);
    let (c, n) = bench.c_with(&hub_of(&fit), &|_| {});
    runs += n;
    show("  C", &c);

    // 4. The paper's step iterated: identify on the hub-precompensated run, invert again,
    //    until the operator stops changing (1 %) or its fit is not ok; windows as route 3.
    let mut run = b.clone();
    let mut prev: Option<TransferFunction> = None;
    let mut hub = HubMethod::Optimal;
    for it in 0..6 {
        let Ok(fit) = identify(&bench.hub_log(&run), &on(end)) else {
            println!("route 4, iteration {it}: identification failed");
            break;
        };
        report(&format!("route 4, iteration {it}"), &fit);
        if !fit.fit_status.is_ok() {
            break;
        }
        let change = prev.map_or(f64::INFINITY, |p| {
            [
                (p.k, fit.tf.k),
                (p.n0, fit.tf.n0),
                (p.d1, fit.tf.d1),
                (p.d0, fit.tf.d0),
            ]
            .iter()
            .map(|(a, b)| (a - b).abs() / b)
            .fold(0.0, f64::max)
        });
        hub = HubMethod::Inverse(fit.tf);
        run = bench.run(bench.hub_commands(&hub, &ElbowMethod::Optimal), true);
        runs += 1;
        show("  hub-precompensated run", &run);
        prev = Some(fit.tf);
        if change < 0.01 {
            break;
        }
    }
    let (c, n) = bench.c_with(&hub, &|_| {});
    runs += n;
    show("  C with the last ok operator", &c);

    // 5. The planned torque as a second, measured input:
    //    θ_m = [K(s + n0) θ_c − g τ*]/(s² + d1 s + d0), inverted as G⁻¹q* + (g/K) τ*/(s + n0).
    let log = bench.hub_log(&b);
    let tau = torque_at(&bench.tr, &log.t, 1);
    let start = identify(&log, &on(end)).unwrap().tf;
    let (p, cost) = fit_two(&log, &tau, &start, log.len());
    println!("route 5, two inputs (K, n0, d1, d0, g) = {p:?}, cost {cost:.3e}");
    let hub5 = HubMethod::Inverse(TransferFunction {
        k: p[0],
        n0: p[1],
        d1: p[2],
        d0: p[3],
    });
    let tr = bench.tr.clone();
    let (c, n) = bench.c_with(&hub5, &|cmd| add_torque_term(cmd, &tr, &p, 1));
    runs += n;
    show("  C", &c);
    println!("testbed runs: {runs}");
}
