//! The digital PD servo (Eq. 5) and the sensors against closed forms: with a rigid load the
//! sampled loop follows the continuous closed loop of Eq. (6); the Euler low-pass has the
//! corner its discrete transfer function predicts; quantizers step by exactly one count.
#![allow(clippy::needless_range_loop)] // per-joint loops over two arrays read better indexed

use flexslew::commands::{CommandSample, JointCommands};
use flexslew::testbed::sensors::{Encoder, LowPass, NoiseSource, Tachometer};
use flexslew::testbed::{run_servo_loop, Drive, Plant, TestbedError, TestbedSettings};
use flexslew::Robot;

/// A rigid load of inertia J (load + rotor) with viscous friction B on each joint, J θ̈ + B θ̇ = τ,
/// integrated exactly over each period under the held torque.
struct RigidLoad {
    j: [f64; 2],
    b: [f64; 2],
    q: [f64; 2],
    qd: [f64; 2],
}

impl Plant for RigidLoad {
    fn joint_angles(&self) -> [f64; 2] {
        self.q
    }
    fn joint_rates(&self) -> [f64; 2] {
        self.qd
    }
    fn tip(&self) -> [f64; 2] {
        [0.0; 2]
    }
    fn advance(&mut self, tau: [f64; 2], dt: f64) -> Result<(), TestbedError> {
        for i in 0..2 {
            let lam = self.b[i] / self.j[i];
            let v_inf = tau[i] / self.b[i];
            let e = (-lam * dt).exp();
            self.q[i] += v_inf * dt + (self.qd[i] - v_inf) * (1.0 - e) / lam;
            self.qd[i] = v_inf + (self.qd[i] - v_inf) * e;
        }
        Ok(())
    }
}

/// Solution of J θ̈ + c θ̇ + k θ = 0 (underdamped) with θ(0) = x0, θ̇(0) = v0.
fn homogeneous(j: f64, c: f64, k: f64, x0: f64, v0: f64, t: f64) -> f64 {
    let sigma = -c / (2.0 * j);
    let wd = (k / j - sigma * sigma).sqrt();
    assert!(wd.is_finite() && wd > 0.0, "test loads are underdamped");
    let b = (v0 - sigma * x0) / wd;
    (sigma * t).exp() * (x0 * (wd * t).cos() + b * (wd * t).sin())
}

const J: [f64; 2] = [1.377, 0.1];

/// Run the loop on the rigid loads at `rate_hz` with commands θ_c(t) = a_i + v_i t,
/// θ̇_c = v_i, and return the largest deviation from the Eq. (6) response per joint.
fn max_error_vs_eq6(rate_hz: f64, step: [f64; 2], ramp: [f64; 2], span: f64) -> [f64; 2] {
    let mut robot = Robot::sandia();
    robot.sensors.sample_rate_hz = rate_hz;
    for m in &mut robot.motors {
        m.torque_max = 1e9;
    }
    let settings = TestbedSettings {
        noise: false,
        quantization: false,
        tach_filter: false,
        ..TestbedSettings::default()
    };
    let n = (span * rate_hz).round() as usize;
    let dt = 1.0 / rate_hz;
    let commands = JointCommands {
        samples: (0..=n)
            .map(|k| {
                let t = k as f64 * dt;
                CommandSample {
                    t,
                    q1c: step[0] + ramp[0] * t,
                    q1cdot: ramp[0],
                    q2c: step[1] + ramp[1] * t,
                    q2cdot: ramp[1],
                }
            })
            .collect(),
    };
    let b = [robot.motors[0].friction, robot.motors[1].friction];
    let mut plant = RigidLoad {
        j: J,
        b,
        q: [0.0; 2],
        qd: [0.0; 2],
    };
    let out = run_servo_loop(
        &mut plant,
        &robot,
        Drive::Servo(&commands),
        0.0,
        n,
        &settings,
    )
    .unwrap();
    let mut err = [0.0f64; 2];
    for row in &out.log.rows {
        for i in 0..2 {
            let (kp, kd) = (robot.servos[i].kp, robot.servos[i].kd);
            // Particular solution a + v t − B v / K_p; homogeneous part from rest at 0.
            let c0 = step[i] - b[i] * ramp[i] / kp;
            let exact =
                c0 + ramp[i] * row.t + homogeneous(J[i], b[i] + kd, kp, -c0, -ramp[i], row.t);
            let q = if i == 0 { row.q1_true } else { row.q2_true };
            err[i] = err[i].max((q - exact).abs());
        }
    }
    err
}

/// Step: θ_c jumps to S at t = 0 with θ̇_c = 0 (the default hub and elbow gains,
/// loads J = 1.377 kg·m² (arm about the hub, clamp, rotor) and 0.1 kg·m²; both underdamped,
/// ζ ≈ 0.67 and 0.74, ω_n ≈ 14.8 and 16.4 rad/s). The 1 kHz zero-order hold acts as a
/// delay of about T/2 = 0.5 ms, so the expected deviation is about
/// (T/2)·max|θ̇| ≈ 0.5 ms · 6.5 S/s ≈ 0.3% of S for either joint: within the 1% asked, and
/// falling ten times at 10 kHz.
#[test]
fn step_response_follows_eq6() {
    let s = [0.5, -0.3];
    let e1 = max_error_vs_eq6(1000.0, s, [0.0; 2], 3.0);
    let e10 = max_error_vs_eq6(10_000.0, s, [0.0; 2], 3.0);
    for i in 0..2 {
        let rel = e1[i] / s[i].abs();
        println!(
            "joint {}: step error {:.4}% at 1 kHz, {:.5}% at 10 kHz",
            i + 1,
            100.0 * rel,
            100.0 * e10[i] / s[i].abs()
        );
        assert!(rel < 0.01, "joint {}: {rel}", i + 1);
        // First order in T: the deviation is the hold's, not a modelling error.
        assert!(
            e10[i] < e1[i] / 5.0,
            "joint {}: {} vs {}",
            i + 1,
            e10[i],
            e1[i]
        );
    }
}

/// Ramp: θ_c = v t, θ̇_c = v from rest. The error is measured against the dynamic part of
/// the response, max |θ_c − θ_exact| over the run (about 0.03 v s with the default gains),
/// a stricter scale than the ramp's amplitude; the hold's deviation is at most (T/2)·v,
/// 1.6% of it at the hub and 1.8% at the elbow (measured: 0.8% and 1.0%), and first order
/// in T.
#[test]
fn ramp_response_follows_eq6() {
    let v = [1.0, -2.0];
    let e1 = max_error_vs_eq6(1000.0, [0.0; 2], v, 3.0);
    let e10 = max_error_vs_eq6(10_000.0, [0.0; 2], v, 3.0);
    for i in 0..2 {
        let (kp, kd) = (Robot::sandia().servos[i].kp, Robot::sandia().servos[i].kd);
        let b = Robot::sandia().motors[i].friction;
        let c0 = -b * v[i] / kp;
        let lag = (0..=3000)
            .map(|k| {
                let t = k as f64 * 1e-3;
                (c0 + homogeneous(J[i], b + kd, kp, -c0, -v[i], t)).abs()
            })
            .fold(0.0, f64::max);
        let rel = e1[i] / lag;
        println!(
            "joint {}: ramp error {:.4}% of the peak lag {lag:.4} rad",
            i + 1,
            100.0 * rel
        );
        assert!(rel < 0.02, "joint {}: {rel}", i + 1);
        assert!(
            e10[i] < e1[i] / 5.0,
            "joint {}: {} vs {}",
            i + 1,
            e10[i],
            e1[i]
        );
    }
}

/// Steady-state gain of the Euler low-pass at `f` Hz, measured by a least-squares fit of a
/// sine and a cosine to its output after the transient.
fn measured_gain(f: f64, dt: f64) -> f64 {
    let filter = LowPass::new(100.0, dt, 0.0).unwrap();
    let mut tach = Tachometer::new(0, 10.0, 0.0, Some(filter));
    let mut noise = NoiseSource::new(0);
    let w = 2.0 * std::f64::consts::PI * f;
    // The transient decays as (1 − a)^k: 40/a samples take it below e^-40.
    let (skip, n) = ((40.0 / filter.gain()).ceil() as usize, 20_000);
    let (mut ss, mut sc, mut cc, mut ys, mut yc) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for k in 0..skip + n {
        let t = k as f64 * dt;
        let y = tach.sample((w * t).sin(), &mut noise);
        if k >= skip {
            let (s, c) = (w * t).sin_cos();
            ss += s * s;
            sc += s * c;
            cc += c * c;
            ys += y * s;
            yc += y * c;
        }
    }
    let det = ss * cc - sc * sc;
    let a = (ys * cc - yc * sc) / det;
    let b = (yc * ss - ys * sc) / det;
    a.hypot(b)
}

/// −3 dB point of the measured gain, by bisection.
fn measured_corner(dt: f64, lo: f64, hi: f64) -> f64 {
    let (mut lo, mut hi) = (lo, hi);
    for _ in 0..40 {
        let mid = 0.5 * (lo + hi);
        if measured_gain(mid, dt) > 0.5f64.sqrt() {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The nominal 100 Hz filter, run at 1 kHz, has its −3 dB point where its discrete transfer
/// function H(z) = a z/(z − (1 − a)), a = 2π·100·0.001 = 0.6283, puts it:
/// cos ωT = (1 + (1 − a)² − 2a²)/(2(1 − a)) = 0.46892, f = 172.32 Hz, i.e. the Euler
/// discretization moves the corner +72.3% above 100 Hz. The measurement agrees with that
/// to 0.01 Hz; at 100 kHz sampling (a = 0.0063) the corner is 100.3 Hz (the deviation
/// goes as f_c/√(1 − a) − f_c ≈ a f_c / 2).
#[test]
fn lowpass_corner_is_the_discrete_one() {
    let dt = 1e-3;
    let exact = LowPass::new(100.0, dt, 0.0).unwrap().corner_hz(dt).unwrap();
    assert!((exact - 172.32).abs() < 0.01, "exact corner {exact}");
    let measured = measured_corner(dt, 50.0, 400.0);
    println!("1 kHz: measured −3 dB {measured:.4} Hz, discrete TF {exact:.4} Hz (nominal 100 Hz, deviation {:+.1}%)", 100.0 * (exact / 100.0 - 1.0));
    assert!((measured - exact).abs() < 0.01, "{measured} vs {exact}");
    let dt = 1e-5;
    let exact = LowPass::new(100.0, dt, 0.0).unwrap().corner_hz(dt).unwrap();
    let measured = measured_corner(dt, 50.0, 200.0);
    println!("100 kHz: measured −3 dB {measured:.4} Hz, discrete TF {exact:.4} Hz");
    assert!((measured - exact).abs() < 0.01, "{measured} vs {exact}");
    assert!((measured - 100.0).abs() < 0.4, "{measured}");
}

/// The encoder's reading moves in steps of exactly one count (2π/4096 rad) as the angle
/// sweeps, stays within half a count of the true angle, and reads the home angle exactly.
#[test]
fn encoder_steps_one_count() {
    let home = -1.021_202_3;
    let enc = Encoder::new(4096, home);
    let step = 2.0 * std::f64::consts::PI / 4096.0;
    assert_eq!(enc.step(), step);
    assert_eq!(enc.read(home), home);
    let mut prev = enc.read(home - 0.05);
    let mut prev_count = enc.count(home - 0.05);
    let mut steps = 0;
    for k in 1..=20_000 {
        let q = home - 0.05 + k as f64 * 0.1 / 20_000.0;
        let r = enc.read(q);
        let c = enc.count(q);
        assert!((r - q).abs() <= 0.5 * step * (1.0 + 1e-9), "{q}: {r}");
        assert!(
            c == prev_count || c == prev_count + 1,
            "count jumped {prev_count} -> {c}"
        );
        if c != prev_count {
            assert!(
                ((r - prev) - step).abs() < 1e-14,
                "step {} vs {step}",
                r - prev
            );
            steps += 1;
        }
        prev = r;
        prev_count = c;
    }
    // 0.1 rad is 65.19 counts.
    assert!(steps == 65 || steps == 66, "{steps}");
}

/// The tachometer converter steps by exactly one LSB, 10/2048 rad/s, clipping at ±10 rad/s.
#[test]
fn tach_converter_steps_one_lsb() {
    let tach = Tachometer::new(12, 10.0, 0.0, None);
    let lsb = 10.0 / 2048.0;
    let mut prev = tach.convert(-12.0);
    assert_eq!(prev, -10.0);
    for k in 1..=100_000 {
        let u = -12.0 + 24.0 * k as f64 / 100_000.0;
        let v = tach.convert(u);
        let d = v - prev;
        assert!(d == 0.0 || (d - lsb).abs() < 1e-12, "{u}: step {d}");
        prev = v;
    }
    assert_eq!(prev, 2047.0 * lsb);
}

/// Noise is a function of the seed alone.
#[test]
fn noise_is_deterministic_for_a_seed() {
    let run = |seed: u64| {
        let mut robot = Robot::sandia();
        robot.sensors.tach_noise_std = 0.05;
        let settings = TestbedSettings {
            seed,
            ..TestbedSettings::default()
        };
        let commands = JointCommands {
            samples: vec![
                CommandSample {
                    t: 0.0,
                    q1c: 0.0,
                    q1cdot: 0.0,
                    q2c: 0.0,
                    q2cdot: 0.0,
                },
                CommandSample {
                    t: 1.0,
                    q1c: 0.5,
                    q1cdot: 0.0,
                    q2c: 0.2,
                    q2cdot: 0.0,
                },
            ],
        };
        let mut plant = RigidLoad {
            j: J,
            b: [0.05, 0.02],
            q: [0.0; 2],
            qd: [0.0; 2],
        };
        run_servo_loop(
            &mut plant,
            &robot,
            Drive::Servo(&commands),
            0.0,
            1000,
            &settings,
        )
        .unwrap()
        .log
    };
    let (a, b, c) = (run(5), run(5), run(6));
    assert_eq!(a, b);
    assert_ne!(a, c);
}

/// A large step drives the hub amplifier into its limit: the torque is clipped at exactly
/// ±τ_max, and the periods counted as saturated are those logged at the limit.
#[test]
fn saturation_is_clipped_and_counted() {
    let robot = Robot::sandia();
    let settings = TestbedSettings {
        noise: false,
        quantization: false,
        ..TestbedSettings::default()
    };
    let commands = JointCommands {
        samples: vec![
            CommandSample {
                t: 0.0,
                q1c: 0.1,
                q1cdot: 0.0,
                q2c: 0.0,
                q2cdot: 0.0,
            },
            CommandSample {
                t: 2.0,
                q1c: 0.1,
                q1cdot: 0.0,
                q2c: 0.0,
                q2cdot: 0.0,
            },
        ],
    };
    let mut plant = RigidLoad {
        j: J,
        b: [0.05, 0.02],
        q: [0.0; 2],
        qd: [0.0; 2],
    };
    let out = run_servo_loop(
        &mut plant,
        &robot,
        Drive::Servo(&commands),
        0.0,
        2000,
        &settings,
    )
    .unwrap();
    let limit = robot.motors[0].torque_max;
    let rows = &out.log.rows[..2000];
    assert!(rows.iter().all(|r| r.tau1.abs() <= limit));
    let at_limit = rows.iter().filter(|r| r.tau1.abs() == limit).count();
    // K_p · 0.1 rad = 30 N·m at first (the default K_p, 300 N·m/rad): saturated for a
    // while, not for the whole run.
    assert_eq!(rows[0].tau1, limit);
    assert!(at_limit > 10 && at_limit < 1500, "{at_limit}");
    assert_eq!(out.saturated_periods, [at_limit, 0]);
}
