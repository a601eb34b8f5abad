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

/// Strategy B with ideal sensors at 1, 2, 4, 8 sub-steps against 32: the tip history's
/// error falls as h² (second-order Newmark, accelerations re-solved at each torque change),
/// so each halving divides it by about 4; asserted > 3.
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
    let errors: Vec<f64> = [1, 2, 4, 8].iter().map(|&n| err(&run(n))).collect();
    println!("sub-step tip errors vs 32 sub-steps (1, 2, 4, 8): {errors:?}");
    for w in errors.windows(2) {
        assert!(w[0] / w[1] > 3.0, "{errors:?}");
    }
    assert!(errors[2] < 1e-4, "default 4 sub-steps: {} m", errors[2]);
}

/// Work of the motor torques = ΔT + ΔU + dissipated (η bending damping and B_m friction),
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
    assert!(worst < 1e-3 * scale, "{worst} J of {scale} J");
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
    // e^(−ζ ω_n t) with ζ ω_n = (B_m + K_D)/(2J) ≈ 1.1 /s for the hub, leaves about 20% of
    // the overshoot (whose peak comes some 0.5 s after t_f) at the end of the 2 s of
    // settling (measured: 23%); asserted below 30%.
    let end_dist = (end.tip_x - bx).hypot(end.tip_y - by);
    println!(
        "strategy B: tip {:.1} mm from B at the end of settling",
        1e3 * end_dist
    );
    assert!(
        end_dist < 0.3 * b.metrics.residual_vibration_m,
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
