//! The truth model and whole testbed runs: the reference trajectory's kinematics, sub-step
//! convergence, energy bookkeeping, determinism, strategies A and B, bad input.
#![allow(clippy::needless_range_loop)] // per-joint loops over two arrays read better indexed

use flexslew::commands::JointCommands;
use flexslew::fem::FeModel;
use flexslew::testbed::reference::straight_line_quintic;
use flexslew::testbed::{run_testbed, Strategy, TestbedError, TestbedRun, TestbedSettings};
use flexslew::trajectory::Trajectory;
use flexslew::Robot;

/// The test maneuver: the default line A → B on a quintic over 1.2 s at 1 kHz (over 0.9 s the
/// quintic would need 11.6 N·m at the hub, beyond its 7 N·m; over 1.2 s it needs 6.6 N·m).
const DURATION: f64 = 1.2;

fn reference(robot: &Robot) -> Trajectory {
    straight_line_quintic(robot, DURATION, 1000.0).unwrap()
}

fn quiet() -> TestbedSettings {
    TestbedSettings {
        noise: false,
        quantization: false,
        ..TestbedSettings::default()
    }
}

#[test]
fn reference_trajectory_is_consistent() {
    let robot = Robot::sandia();
    let tr = reference(&robot);
    let model = FeModel::new(&robot);
    let (a, b) = (robot.maneuver.start, robot.maneuver.end);
    let first = tr.samples[0];
    let last = *tr.samples.last().unwrap();
    assert!((first.q1.to_degrees() + 58.5099).abs() < 1e-4);
    assert!((first.q2.to_degrees() - 56.8243).abs() < 1e-4);
    for s in &tr.samples {
        // The design model's tip of the undeformed arm lies where the path puts it, on AB.
        let tip = model.tip(&model.undeformed([s.q1, s.q2]));
        assert!((tip[0] - s.tip_x).abs() < 1e-12 && (tip[1] - s.tip_y).abs() < 1e-12);
        assert!((s.tip_x - a[0]).abs() < 1e-12, "x {}", s.tip_x);
    }
    assert!((last.tip_y - b[1]).abs() < 1e-12 && (first.tip_y - a[1]).abs() < 1e-12);
    // Rates and accelerations against central differences of the angles (h = 1 ms; the
    // difference error h²/6·q⃛ is below 1e-4 of the rates' scale).
    let h = 1e-3;
    for w in tr.samples.windows(3) {
        let fd_rate = [
            (w[2].q1 - w[0].q1) / (2.0 * h),
            (w[2].q2 - w[0].q2) / (2.0 * h),
        ];
        let fd_acc = [
            (w[2].q1 - 2.0 * w[1].q1 + w[0].q1) / (h * h),
            (w[2].q2 - 2.0 * w[1].q2 + w[0].q2) / (h * h),
        ];
        assert!((fd_rate[0] - w[1].q1dot).abs() < 1e-4 && (fd_rate[1] - w[1].q2dot).abs() < 1e-4);
        assert!((fd_acc[0] - w[1].q1ddot).abs() < 1e-3 && (fd_acc[1] - w[1].q2ddot).abs() < 1e-3);
    }
    assert!(first.q1dot == 0.0 && last.q1dot.abs() < 1e-12 && first.tau1.abs() < 1e-9);
    let peak = |f: fn(&flexslew::trajectory::TrajectorySample) -> f64| {
        tr.samples.iter().map(|s| f(s).abs()).fold(0.0, f64::max)
    };
    println!(
        "reference: peak torques {:.3} N·m, {:.3} N·m",
        peak(|s| s.tau1),
        peak(|s| s.tau2)
    );
}

/// Strategy B with ideal sensors at 1, 2, 4, 8 sub-steps against 32, on the truth model
/// without friction or parameter error: the tip history's error falls as h² (second-order
/// Newmark, accelerations re-solved at each torque change), so each halving divides it by
/// about 4; asserted > 3. (Joint friction's stick and slip start and end on sub-step
/// boundaries, an O(h) error: see `friction_substeps_converge`.)
#[test]
fn substeps_converge() {
    let base = Robot::sandia();
    let tr = reference(&base);
    let settings = TestbedSettings {
        settle_time: 0.2,
        ..quiet()
    };
    let run = |substeps: usize| {
        let mut robot = base.clone();
        robot.truth = flexslew::robot::TruthModel {
            substeps,
            ..flexslew::robot::TruthModel::ideal()
        };
        run_testbed(&robot, &tr, Strategy::B, &settings).unwrap()
    };
    let fine = run(32);
    let err = |r: &TestbedRun| {
        r.log
            .rows
            .iter()
            .zip(&fine.log.rows)
            .map(|(a, b)| (a.tip_x - b.tip_x).hypot(a.tip_y - b.tip_y))
            .fold(0.0, f64::max)
    };
    let errors: Vec<f64> = [1, 2, 4, 8].iter().map(|&n| err(&run(n))).collect();
    println!("sub-step tip errors vs 32 sub-steps (1, 2, 4, 8): {errors:?}");
    for w in errors.windows(2) {
        assert!(w[0] / w[1] > 3.0, "{errors:?}");
    }
    assert!(errors[2] < 1e-4, "default 4 sub-steps: {} m", errors[2]);
}

/// Work of the motor torques = ΔT + ΔU + dissipated (η bending damping, B_m friction and
/// the joints' Coulomb and static friction),
/// all along a strategy-B run without sensor noise, within 0.1% of the largest energy in
/// play (max over the run of T + U and of the dissipated energy).
#[test]
fn energy_bookkeeping_closes() {
    let robot = Robot::sandia();
    let tr = reference(&robot);
    let settings = TestbedSettings {
        noise: false,
        settle_time: 1.0,
        ..TestbedSettings::default()
    };
    let run = run_testbed(&robot, &tr, Strategy::B, &settings).unwrap();
    let e0 = run.energy[0];
    let scale = run
        .energy
        .iter()
        .map(|e| (e.kinetic + e.strain).max(e.bending_dissipated + e.friction_dissipated))
        .fold(0.0, f64::max);
    let worst = run
        .energy
        .iter()
        .map(|e| e.imbalance(&e0).abs())
        .fold(0.0, f64::max);
    let last = run.energy.last().unwrap();
    println!(
        "energy: scale {scale:.4} J, worst imbalance {worst:.3e} J ({:.4}%); at the end work {:.4} J, \
         bending {:.4} J, friction {:.4} J, T + U {:.2e} J",
        100.0 * worst / scale,
        last.motor_work[0] + last.motor_work[1],
        last.bending_dissipated,
        last.friction_dissipated,
        last.kinetic + last.strain
    );
    assert!(last.bending_dissipated > 0.0 && last.friction_dissipated > 0.0);
    assert!(
        last.coulomb_dissipated > 0.0,
        "the default truth's joint friction dissipates"
    );
    assert!(worst < 1e-3 * scale, "{worst} J of {scale} J");
}

/// The same with the default truth model (joint friction on): the tip history still
/// converges with the sub-steps, at first order at worst (stick–slip events fall on
/// sub-step boundaries), and the default 4 sub-steps are within 0.1 mm of 32.
#[test]
fn friction_substeps_converge() {
    let base = Robot::sandia();
    let tr = reference(&base);
    let settings = TestbedSettings {
        settle_time: 0.2,
        ..quiet()
    };
    let run = |substeps: usize| {
        let mut robot = base.clone();
        robot.truth.substeps = substeps;
        run_testbed(&robot, &tr, Strategy::B, &settings).unwrap()
    };
    let fine = run(32);
    let err = |r: &TestbedRun| {
        r.log
            .rows
            .iter()
            .zip(&fine.log.rows)
            .map(|(a, b)| (a.tip_x - b.tip_x).hypot(a.tip_y - b.tip_y))
            .fold(0.0, f64::max)
    };
    let errors: Vec<f64> = [1, 4, 16].iter().map(|&n| err(&run(n))).collect();
    println!("with friction, tip errors vs 32 sub-steps (1, 4, 16): {errors:?}");
    for w in errors.windows(2) {
        assert!(w[0] / w[1] > 2.0, "{errors:?}");
    }
    assert!(errors[1] < 1e-4, "default 4 sub-steps: {} m", errors[1]);
}

#[test]
fn runs_are_deterministic_for_a_seed() {
    let robot = Robot::sandia();
    let tr = reference(&robot);
    let settings = |seed| TestbedSettings {
        seed,
        settle_time: 0.1,
        ..TestbedSettings::default()
    };
    let a = run_testbed(&robot, &tr, Strategy::B, &settings(9)).unwrap();
    let b = run_testbed(&robot, &tr, Strategy::B, &settings(9)).unwrap();
    let c = run_testbed(&robot, &tr, Strategy::B, &settings(10)).unwrap();
    assert_eq!(a.log, b.log);
    assert_ne!(a.log, c.log);
    // The logged encoder angles are the home angle plus whole counts.
    let count = 2.0 * std::f64::consts::PI / 4096.0;
    let home = [a.log.rows[0].q1_enc, a.log.rows[0].q2_enc];
    for r in &a.log.rows {
        for (j, q) in [r.q1_enc, r.q2_enc].into_iter().enumerate() {
            let k = (q - home[j]) / count;
            assert!((k - k.round()).abs() < 1e-6, "{k}");
            assert!((q - [r.q1_true, r.q2_true][j]).abs() <= 0.5 * count + 1e-12);
        }
    }
}

/// Strategies A and B on the quintic test trajectory (not an optimal one): the numbers are
/// reported, not tuned. Physical checks: the servos of B hold the arm near B after the
/// settling time, the open loop of A has nothing to bring it back, and commands equal to
/// q*, q̇* passed as strategy C reproduce B exactly.
#[test]
fn strategies_a_and_b_on_the_test_trajectory() {
    let robot = Robot::sandia();
    let tr = reference(&robot);
    let settings = TestbedSettings::default();
    let a = run_testbed(&robot, &tr, Strategy::A, &settings).unwrap();
    let b = run_testbed(&robot, &tr, Strategy::B, &settings).unwrap();
    let c = run_testbed(
        &robot,
        &tr,
        Strategy::C(JointCommands::from_trajectory(&tr)),
        &settings,
    )
    .unwrap();
    for r in [&a, &b] {
        println!("strategy {}: {:?}; {:?}", r.strategy, r.metrics, r.stats);
    }
    assert_eq!(b.log, c.log);
    assert_eq!(c.strategy, "C");
    let rows = b.log.rows.len();
    assert_eq!(rows, 3201);
    let end = b.log.rows[rows - 1];
    let (bx, by) = (robot.maneuver.end[0], robot.maneuver.end[1]);
    // Servos holding q*(t_f) pull the tip back toward B: the servo loop's slowest decay,
    // e^(−ζ ω_n t) with ζ ω_n = (B_m + K_D)/(2J) ≈ 10 /s for the hub with the default
    // gains, has died out by the end of the 2 s of settling; what is left is the friction
    // dead band and the links' lightly damped ringing (measured: 2.0 mm, 2% of the largest
    // distance from B after t_f); asserted below 10%.
    let end_dist = (end.tip_x - bx).hypot(end.tip_y - by);
    println!(
        "strategy B: tip {:.1} mm from B at the end of settling",
        1e3 * end_dist
    );
    assert!(
        end_dist < 0.1 * b.metrics.residual_vibration_m,
        "{end_dist} m"
    );
    for r in [&a, &b] {
        let m = r.metrics;
        assert!(m.max_tip_deviation_m >= m.rms_tip_deviation_m && m.rms_tip_deviation_m > 0.0);
        assert!(m.residual_vibration_m >= m.final_tip_error_m - 1e-9);
    }
}

#[test]
fn bad_input_is_named() {
    let robot = Robot::sandia();
    let mut tr = reference(&robot);
    let e = run_testbed(
        &robot,
        &tr,
        Strategy::B,
        &TestbedSettings {
            settle_time: -1.0,
            ..TestbedSettings::default()
        },
    )
    .unwrap_err();
    assert!(e.to_string().contains("settle_time"), "{e}");
    let e = run_testbed(
        &robot,
        &tr,
        Strategy::C(JointCommands::default()),
        &TestbedSettings::default(),
    )
    .unwrap_err();
    assert!(e.to_string().contains("commands"), "{e}");
    let mut r2 = robot.clone();
    r2.truth.substeps = 0;
    let e = run_testbed(&r2, &tr, Strategy::B, &TestbedSettings::default()).unwrap_err();
    assert!(e.to_string().contains("truth.substeps"), "{e}");
    let mut r3 = robot.clone();
    r3.sensors.tach_filter_hz = 1000.0;
    let e = run_testbed(&r3, &tr, Strategy::B, &TestbedSettings::default()).unwrap_err();
    assert!(
        matches!(e, TestbedError::Invalid { .. }) && e.to_string().contains("tach_filter_hz"),
        "{e}"
    );
    tr.samples[5].q1 = f64::NAN;
    let e = run_testbed(&robot, &tr, Strategy::B, &TestbedSettings::default()).unwrap_err();
    assert!(e.to_string().contains("sample 5"), "{e}");
    tr.samples.truncate(1);
    let e = run_testbed(&robot, &tr, Strategy::B, &TestbedSettings::default()).unwrap_err();
    assert!(e.to_string().contains("at least 2"), "{e}");
}

// ---------------------------------------------------------------------------------------
// The truth model's imperfections: joint friction, parameter error, amplifier saturation.
// ---------------------------------------------------------------------------------------

use flexslew::dynamics::{modes, ElbowJoint, HubBoundary, NewmarkSettings};
use flexslew::robot::TruthModel;
use flexslew::testbed::{Plant, TruthPlant, STICK_RATE_TOL};

/// The default arm with only the truth model's joint friction (Coulomb and static), no
/// viscous motor friction (so that friction torques are the friction law's alone).
fn friction_only() -> Robot {
    let mut r = Robot::sandia();
    r.truth = TruthModel {
        coulomb_friction: [0.15, 0.02],
        static_friction: [0.20, 0.03],
        ..TruthModel::ideal()
    };
    r.motors[0].friction = 0.0;
    r.motors[1].friction = 0.0;
    r
}

/// The angular momentum of the whole arm about the hub axis, p = Σ_m ∂T/∂θ̇_m =
/// Σ_mn M_mn cos(θ_m − θ_n) θ̇_n: a rigid rotation of every nodal angle leaves T and U
/// unchanged, so only the hub's external torques change it, ṗ = τ_1 + τ_f1 (the elbow's
/// torques, strain and bending damping are internal).
fn hub_momentum(p: &TruthPlant) -> f64 {
    let (m, s) = (&p.model().mass, p.state());
    let n = p.model().n;
    let mut sum = 0.0;
    for a in 0..n {
        for b in 0..n {
            sum += m[(a, b)] * (s.theta[a] - s.theta[b]).cos() * s.rate[b];
        }
    }
    sum
}

fn plant(robot: &Robot) -> TruthPlant {
    let q0 = [-1.0212, 0.9918];
    TruthPlant::new(robot, q0, 0.0, NewmarkSettings::default()).unwrap()
}

/// A joint at rest stays at rest while the torque on it is below its static friction, with
/// no creep beyond [`STICK_RATE_TOL`] × time, and the other joint holds the reaction; above
/// breakaway it moves, and the hub's angular momentum grows at exactly τ_1 − F_c1.
#[test]
fn static_friction_holds_a_joint_below_breakaway() {
    let robot = friction_only();
    let (fs, fc) = (robot.truth.static_friction, robot.truth.coulomb_friction);
    let periods = 300;
    let duration = periods as f64 * 1e-3;
    let creep = STICK_RATE_TOL * duration;
    for tau in [
        [0.9 * fs[0], 0.0],
        [0.0, 0.9 * fs[1]],
        [-0.9 * fs[0], 0.9 * fs[1]],
    ] {
        let mut p = plant(&robot);
        let q0 = p.joint_angles();
        for _ in 0..periods {
            p.advance(tau, 1e-3).unwrap();
        }
        let q = p.joint_angles();
        let moved = [(q[0] - q0[0]).abs(), (q[1] - q0[1]).abs()];
        println!(
            "torque {tau:?} N·m: joints moved {moved:?} rad; {:?}",
            p.stats()
        );
        assert!(moved[0] <= creep && moved[1] <= creep, "{moved:?}");
        assert!(
            p.state().rate.amax() < 1e-6,
            "nodal rates {}",
            p.state().rate.amax()
        );
        assert!(p.stats().stuck_substeps == [4 * periods; 2]);
        assert_eq!(p.stats().friction_unresolved, 0);
    }
    // Above the hub's breakaway level it moves. The link's bending moment on the hub
    // swings as the arm winds up, so the hub slides, stops, sticks and slides again; by the
    // hub's angular momentum law ṗ = τ_1 + τ_f1, a period the hub slides through changes p
    // by (τ_1 − F_c) T (it slides forward), and one it sticks through keeps the hub angle
    // with a holding torque |τ_f1| ≤ F_s, so |Δp/T − τ_1| ≤ F_s (periods in which it comes
    // to rest are neither). The elbow, whose load is far below its static level, stays
    // locked.
    let tau1 = 1.1 * fs[0];
    let dt = 1e-3;
    let mut p = plant(&robot);
    let q0 = p.joint_angles();
    let (mut sliding, mut sticking) = (0, 0);
    let mut worst: f64 = 0.0;
    for _ in 0..periods {
        let (p0, stuck0, qa) = (
            hub_momentum(&p),
            p.stats().stuck_substeps[0],
            p.joint_angles(),
        );
        let at_rest = p.joint_rates()[0].abs() <= STICK_RATE_TOL;
        p.advance([tau1, 0.0], dt).unwrap();
        let (dp, q) = (hub_momentum(&p) - p0, p.joint_angles());
        match p.stats().stuck_substeps[0] - stuck0 {
            4 if !at_rest => {}
            0 => {
                sliding += 1;
                assert!(q[0] > qa[0], "the hub slides forward");
                worst = worst.max((dp - (tau1 - fc[0]) * dt).abs() / ((tau1 - fc[0]) * dt));
            }
            4 => {
                sticking += 1;
                assert!((q[0] - qa[0]).abs() <= STICK_RATE_TOL * dt);
                assert!(
                    (dp / dt - tau1).abs() <= fs[0] * (1.0 + 1e-6),
                    "{}",
                    dp / dt
                );
            }
            _ => {}
        }
    }
    let q = p.joint_angles();
    println!(
        "hub at 1.1 F_s: moved {:.3e} rad; {sliding} periods sliding (momentum law within \
         {worst:.2e}), {sticking} stuck; {:?}",
        q[0] - q0[0],
        p.stats()
    );
    assert!(q[0] - q0[0] > 1e-3, "{}", q[0] - q0[0]);
    assert!(
        sliding > 30 && sticking > 10,
        "{sliding} sliding, {sticking} stuck"
    );
    assert!(
        worst < 1e-4,
        "angular momentum off by {worst} of (τ − F_c) T"
    );
    assert!(
        (q[1] - q0[1]).abs() <= creep,
        "elbow moved {}",
        q[1] - q0[1]
    );
    assert_eq!(p.stats().friction_unresolved, 0);
    // Above the elbow's breakaway level: it moves (the hub holds the reaction).
    let mut p = plant(&robot);
    for _ in 0..periods {
        p.advance([0.0, 1.1 * fs[1]], 1e-3).unwrap();
    }
    let q = p.joint_angles();
    assert!(q[1] - q0[1] > 1e-3, "elbow moved {}", q[1] - q0[1]);
    assert!((q[0] - q0[0]).abs() <= creep, "hub moved {}", q[0] - q0[0]);
    // With friction switched off the same small hub torque turns the arm.
    let mut free = Robot::sandia();
    free.truth = TruthModel::ideal();
    let mut p = plant(&free);
    for _ in 0..periods {
        p.advance([0.9 * fs[0], 0.0], 1e-3).unwrap();
    }
    assert!(p.joint_angles()[0] - q0[0] > 1e-3);
}

/// Work in = ΔT + ΔU + dissipated, with the joints' Coulomb and static friction
/// dissipating, on torques that reverse (so the joints stop, stick and break away again):
/// the imbalance is within 0.1 % of the energy in play, and the friction's dissipation is
/// F_c times the distance slid, within 2 % (sub-steps that end in a stick may hold with up
/// to F_s).
#[test]
fn friction_dissipation_closes_the_energy_balance() {
    let robot = friction_only();
    let fc = robot.truth.coulomb_friction;
    let mut p = plant(&robot);
    let e0 = p.energy().unwrap();
    let (mut scale, mut worst) = (0.0f64, 0.0f64);
    let mut slid = [0.0; 2];
    let mut q_prev = p.joint_angles();
    for k in 0..1500 {
        let t = k as f64 * 1e-3;
        let w = 2.0 * std::f64::consts::PI * 1.5;
        let tau = [1.5 * (w * t).sin(), 0.12 * (1.3 * w * t).cos()];
        for _ in 0..4 {
            // The millisecond in four calls, to measure the distance slid every 0.25 ms.
            p.advance(tau, 0.25e-3).unwrap();
            let q = p.joint_angles();
            for j in 0..2 {
                slid[j] += (q[j] - q_prev[j]).abs();
            }
            q_prev = q;
        }
        let e = p.energy().unwrap();
        scale = scale.max(e.kinetic + e.strain).max(e.coulomb_dissipated);
        worst = worst.max(e.imbalance(&e0).abs());
    }
    let e = p.energy().unwrap();
    let expected = fc[0] * slid[0] + fc[1] * slid[1];
    println!(
        "friction: dissipated {:.5} J, F_c × distance slid {expected:.5} J; worst imbalance \
         {worst:.3e} J of {scale:.4} J; {:?}",
        e.coulomb_dissipated,
        p.stats()
    );
    assert!(p.stats().stuck_substeps[0] > 0 && p.stats().stuck_substeps[1] > 0);
    assert!(p.stats().stuck_substeps[0] < p.stats().substeps / 2);
    assert_eq!(p.stats().friction_unresolved, 0);
    assert!(worst < 1e-3 * scale, "{worst} J of {scale} J");
    assert!(
        (e.coulomb_dissipated - expected).abs() < 0.02 * expected,
        "{} J vs {expected} J",
        e.coulomb_dissipated
    );
    assert!(p.state().rate.iter().all(|v| v.is_finite()));
}

/// A uniform cantilever (link 1's section, 0.489 m) cut at mid-length by a locked "elbow",
/// 8 elements on each side (16 elements: the first two modes within 0.2 % and 1 % of the
/// continuous beam's), no point masses, rotors or motor inertia.
fn cantilever() -> Robot {
    let mut r = Robot::sandia();
    let half = flexslew::robot::Segment {
        kind: flexslew::robot::SegmentKind::Link,
        name: "half".into(),
        length: 0.489 / 2.0,
        ei: r.segments[1].ei,
        mass_per_length: 1.96,
        elements: 8,
    };
    r.segments = vec![half.clone(), half];
    r.elbow = 1;
    r.point_masses.clear();
    r.rotary_inertias.clear();
    r.motors[0].rotor_inertia = 0.0;
    r.motors[1].rotor_inertia = 0.0;
    r.truth = TruthModel::ideal();
    r
}

fn clamped_locked(robot: &Robot) -> Vec<f64> {
    let m = TruthPlant::model_of(robot);
    modes(&m, 0.0, HubBoundary::Clamped, ElbowJoint::Locked)
        .unwrap()
        .frequencies_hz
}

/// The truth model's EI error: on a uniform cantilever with both links' EI × f the
/// frequencies are the Euler–Bernoulli ones × √f (ω = (βL)² √(EI/ρAL⁴)); on the default arm
/// with different factors inboard and outboard the shift of ω² is the first-order
/// (Rayleigh) one, Σ_e (f_e − 1) k_e (φ_b − φ_a)² over the design modes φ (mass-normalized),
/// to second order in the factors' error.
#[test]
fn ei_error_shifts_the_frequencies() {
    let (l, ei, rho_a): (f64, f64, f64) = (0.489, Robot::sandia().segments[1].ei, 1.96);
    let exact = |beta_l: f64| {
        beta_l * beta_l * (ei / (rho_a * l.powi(4))).sqrt() / (2.0 * std::f64::consts::PI)
    };
    let design = cantilever();
    let f = 0.97;
    let mut truth = design.clone();
    truth.truth.link_ei_factor = [f, f];
    let (fd, ft) = (clamped_locked(&design), clamped_locked(&truth));
    for (k, beta_l) in [(0, 1.875_104_068_7), (1, 4.694_091_132_9)] {
        let closed = exact(beta_l) * f64::sqrt(f);
        println!(
            "cantilever mode {}: truth {:.4} Hz, design {:.4} Hz, Euler–Bernoulli × √0.97 {closed:.4} Hz",
            k + 1,
            ft[k],
            fd[k]
        );
        assert!(((ft[k] / fd[k]) - f.sqrt()).abs() < 1e-9);
        assert!((ft[k] - closed).abs() < [2e-3, 1e-2][k] * closed);
    }

    // The default arm, truth mesh and rotors, EI factors 0.97 inboard and 1.04 outboard.
    let mut base = Robot::sandia();
    base.truth = TruthModel::ideal();
    let mut truth = base.clone();
    truth.truth.link_ei_factor = [0.97, 1.04];
    let model = TruthPlant::model_of(&base);
    let factors = truth.truth.link_ei_factor;
    // Each element's segment: a flexible link or not, inboard (0) or outboard (1).
    let tr = TruthPlant::truth_robot(&base);
    let kinds: Vec<(bool, usize)> = tr
        .segments
        .iter()
        .enumerate()
        .flat_map(|(i, s)| {
            let link = s.kind == flexslew::robot::SegmentKind::Link;
            std::iter::repeat_n((link, usize::from(i >= tr.elbow)), s.elements)
        })
        .collect();
    assert_eq!(kinds.len(), model.elements.len());
    for elbow in [ElbowJoint::Locked, ElbowJoint::Free] {
        let d = modes(&model, 0.5, HubBoundary::Clamped, elbow).unwrap();
        let t = modes(
            &TruthPlant::model_of(&truth),
            0.5,
            HubBoundary::Clamped,
            elbow,
        )
        .unwrap();
        let first = d.eigenvalues.iter().position(|&w2| w2 > 1.0).unwrap();
        for k in first..first + 3 {
            let phi = d.shapes.column(k);
            let mut shift = 0.0;
            for (el, &(link, side)) in model.elements.iter().zip(&kinds) {
                if link {
                    let dphi = phi[el.b] - phi[el.a];
                    shift += (factors[side] - 1.0) * el.ei / el.length * dphi * dphi;
                }
            }
            let (w2d, w2t) = (d.eigenvalues[k], t.eigenvalues[k]);
            let predicted = w2d + shift;
            println!(
                "default arm, elbow {elbow:?}, mode {k}: design {:.3} Hz, truth {:.3} Hz, \
                 Rayleigh {:.3} Hz",
                w2d.sqrt() / std::f64::consts::TAU,
                w2t.sqrt() / std::f64::consts::TAU,
                predicted.sqrt() / std::f64::consts::TAU
            );
            assert!((w2t - w2d).abs() > 0.005 * w2d, "no shift in mode {k}");
            assert!(
                (w2t - predicted).abs() < 0.1 * (w2t - w2d).abs() + 1e-3 * w2d,
                "mode {k}: ω² {w2t} against first order {predicted}"
            );
        }
    }
}

/// The truth model's tip mass error: its inertia about the hub, straight arm turning
/// rigidly, exceeds the design model's by the rotors and (factor − 1) × m_tip × L².
#[test]
fn tip_mass_error_is_in_the_truth_model() {
    let robot = Robot::sandia();
    let hub_inertia = |m: &FeModel| {
        let th = m.undeformed([0.3, 0.0]);
        2.0 * m.kinetic_energy(&th, &nalgebra::DVector::from_element(m.n, 1.0))
    };
    let design = hub_inertia(&FeModel::new(&robot));
    let truth = hub_inertia(&TruthPlant::model_of(&robot));
    let rotors = robot.motors[0].rotor_inertia + robot.motors[1].rotor_inertia;
    let extra = (robot.truth.tip_mass_factor - 1.0) * 0.1 * robot.length().powi(2);
    assert!((robot.truth.tip_mass_factor - 1.1).abs() < 1e-15);
    assert!(
        (truth - design - rotors - extra).abs() < 1e-12,
        "{truth} vs {design} + {rotors} + {extra}"
    );
}

/// The amplifiers clip at ±τ_max, the open-loop torques of strategy A as well as the
/// servos': on the quintic over 0.9 s (it needs about 11.6 N·m at the hub, beyond 7 N·m) the
/// logged hub torque is τ* clipped at ±7 N·m, and the saturation time is the time |τ*|
/// exceeds 7 N·m. With the truth's saturation switched off (a diagnostic) the log holds τ*
/// itself and the same saturation time is reported.
#[test]
fn amplifiers_saturate_at_the_torque_limit() {
    let mut robot = Robot::sandia();
    let tr = straight_line_quintic(&robot, 0.9, 1000.0).unwrap();
    let settings = TestbedSettings {
        settle_time: 0.1,
        ..quiet()
    };
    let limit = robot.motors[0].torque_max;
    let over = tr.samples[..tr.samples.len() - 1]
        .iter()
        .filter(|s| s.tau1.abs() > limit)
        .count() as f64
        * 1e-3;
    let peak = tr.samples.iter().map(|s| s.tau1.abs()).fold(0.0, f64::max);
    assert!(peak > 11.0 && over > 0.1, "peak {peak} N·m, {over} s over");
    let a = run_testbed(&robot, &tr, Strategy::A, &settings).unwrap();
    for (row, s) in a.log.rows.iter().zip(&tr.samples) {
        assert!((row.tau1 - s.tau1.clamp(-limit, limit)).abs() < 1e-12);
    }
    assert!(
        (a.metrics.saturation_s[0] - over).abs() < 1e-9,
        "{:?}",
        a.metrics
    );
    let b = run_testbed(&robot, &tr, Strategy::B, &settings).unwrap();
    let b_peak = b.log.rows.iter().map(|r| r.tau1.abs()).fold(0.0, f64::max);
    assert!(b_peak == limit && b.metrics.saturation_s[0] > 0.0);
    robot.truth.amplifier_saturation = false;
    let ideal = run_testbed(&robot, &tr, Strategy::A, &settings).unwrap();
    let logged = ideal
        .log
        .rows
        .iter()
        .map(|r| r.tau1.abs())
        .fold(0.0, f64::max);
    assert!((logged - peak).abs() < 1e-12, "{logged} vs {peak}");
    assert_eq!(ideal.metrics.saturation_s, a.metrics.saturation_s);
    println!(
        "quintic over 0.9 s: peak τ1 {peak:.2} N·m, {over:.3} s beyond 7 N·m; A's maximum \
         tip deviation {:.1} mm clipped, {:.1} mm without the limit",
        1e3 * a.metrics.max_tip_deviation_m,
        1e3 * ideal.metrics.max_tip_deviation_m
    );
}

/// The optimizer plans at τ_max × planning_fraction (Eq. 2), the testbed saturates at the
/// full τ_max: the optimal torques stay within the planning limits, so open loop never
/// saturates, and the rigid-arm bound is the one at the planning limits. For a rigid arm
/// torque limits scaled by c scale the minimum time by 1/√c (time scaling of
/// τ = M(q) q̈ + c(q, q̇)), so the bound at the default fraction 0.9 is the one at 1 over
/// √0.9.
#[test]
fn the_optimizer_plans_at_the_planning_fraction() {
    use flexslew::plan::{time_optimal, RigidArm};
    let robot = Robot::sandia();
    let fraction = robot.motors.map(|m| m.planning_fraction);
    assert_eq!(fraction, [0.9, 0.9]);
    let man = robot.maneuver;
    let settings = flexslew::plan::OptimizeSettings::default();
    let bound = |c: f64| {
        let tau = robot.motors.map(|m| c * m.torque_max);
        let arm = RigidArm::new(&robot);
        time_optimal(
            &arm,
            tau,
            man.start,
            man.end,
            man.elbow,
            settings.rigid_grid,
        )
        .unwrap()
        .t_f
    };
    let (full, planned) = (bound(1.0), bound(0.9));
    assert!(
        (planned * 0.9f64.sqrt() / full - 1.0).abs() < 1e-6,
        "{planned} vs {full}"
    );
    let r = flexslew::plan::optimize(&robot, &settings, &mut |_| rqp::Action::Continue).unwrap();
    assert!(r.status.feasible(), "{:?}", r.status);
    assert_eq!(r.rigid_bound_t_f, planned);
    let planning = robot.motors.map(|m| m.planning_torque());
    let peak = |f: fn(&flexslew::trajectory::TrajectorySample) -> f64| {
        r.trajectory
            .samples
            .iter()
            .map(|s| f(s).abs())
            .fold(0.0, f64::max)
    };
    let peaks = [peak(|s| s.tau1), peak(|s| s.tau2)];
    println!(
        "planned at {planning:?} N·m: t_f {:.4} s (rigid bound {planned:.4} s, {full:.4} s at \
         the full limits); peak torques {peaks:?} N·m",
        r.t_f
    );
    for j in 0..2 {
        assert!(peaks[j] <= planning[j] * (1.0 + 1e-9), "{peaks:?}");
        assert!(
            peaks[j] > 0.99 * planning[j],
            "a minimum-time plan uses its limit"
        );
    }
    let a = run_testbed(&robot, &r.trajectory, Strategy::A, &quiet()).unwrap();
    assert_eq!(a.metrics.saturation_s, [0.0, 0.0]);
}
