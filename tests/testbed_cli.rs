//! `flexslew testbed` end to end: files, the documented JSON object, clear errors.

use flexslew::testbed::reference::straight_line_quintic;
use flexslew::Robot;
use std::process::Command;

fn flexslew() -> Command {
    Command::new(env!("CARGO_BIN_EXE_flexslew"))
}

#[test]
fn testbed_cli_writes_log_and_prints_json() {
    let dir = tempfile::tempdir().unwrap();
    let traj = dir.path().join("trajectory.csv");
    straight_line_quintic(&Robot::sandia(), 1.2, 1000.0)
        .unwrap()
        .write_csv(&traj)
        .unwrap();
    let out = dir.path().join("out");
    let o = flexslew()
        .args([
            "testbed",
            "--strategy",
            "A",
            "--settle",
            "0.2",
            "--seed",
            "3",
            "--json",
        ])
        .arg("--trajectory")
        .arg(&traj)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["strategy"], "A");
    for k in [
        "max_tip_deviation_m",
        "rms_tip_deviation_m",
        "final_tip_error_m",
        "residual_vibration_m",
    ] {
        assert!(v[k].as_f64().unwrap() > 0.0, "{k}: {v}");
    }
    assert_eq!(v["max_joint_error_deg"].as_array().unwrap().len(), 2);
    assert_eq!(v["saturation_s"].as_array().unwrap().len(), 2);
    let log = std::fs::read_to_string(out.join("testbed_A.csv")).unwrap();
    assert!(log.starts_with(
        "t,q1c,q1cdot,q2c,q2cdot,q1_enc,q2_enc,q1dot_tach,q2dot_tach,tau1,tau2,q1_true,q2_true,tip_x,tip_y\n"
    ));
    // 1.2 s + 0.2 s at 1 kHz: 1401 rows and the header.
    assert_eq!(log.lines().count(), 1402);
    let nodes = std::fs::read_to_string(out.join("nodes_A.csv")).unwrap();
    assert!(nodes.starts_with("t,x0,y0,x1,y1,"));
    assert_eq!(nodes.lines().count(), 142);
    let saved: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("testbed_A.json")).unwrap())
            .unwrap();
    assert_eq!(saved, v);
}

#[test]
fn testbed_cli_errors_are_clear() {
    let dir = tempfile::tempdir().unwrap();
    let traj = dir.path().join("t.csv");
    std::fs::write(
        &traj,
        "t,tau1,tau2,q1,q2,q1dot,q2dot,q1ddot,q2ddot,tip_x,tip_y\n0,0,0,0,1,0,0,0,0,0.8,0\n0.001,0,0,x,1,0,0,0,0,0.8,0\n",
    )
    .unwrap();
    let o = flexslew()
        .args(["testbed", "--strategy", "C", "--trajectory"])
        .arg(&traj)
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("line 3"), "{err}");
    std::fs::write(
        &traj,
        "t,tau1,tau2,q1,q2,q1dot,q2dot,q1ddot,q2ddot,tip_x,tip_y\n0,0,0,0,1,0,0,0,0,0.8,0\n0.001,0,0,0,1,0,0,0,0,0.8,0\n",
    )
    .unwrap();
    let o = flexslew()
        .args(["testbed", "--strategy", "C", "--trajectory"])
        .arg(&traj)
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("--commands"), "{err}");
}

/// `--robot` with the exported default robot file gives exactly the embedded robot's run.
#[test]
fn testbed_cli_robot_file_matches_default() {
    let dir = tempfile::tempdir().unwrap();
    let traj = dir.path().join("trajectory.csv");
    straight_line_quintic(&Robot::sandia(), 1.2, 1000.0)
        .unwrap()
        .write_csv(&traj)
        .unwrap();
    let robot = dir.path().join("robot.toml");
    let o = flexslew()
        .args(["robot", "export-default"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    std::fs::write(&robot, &o.stdout).unwrap();
    let run = |with_robot: bool| {
        let mut c = flexslew();
        c.args(["testbed", "--settle", "0.1", "--json", "--trajectory"])
            .arg(&traj);
        if with_robot {
            c.arg("--robot").arg(&robot);
        }
        let o = c.output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        serde_json::from_slice::<serde_json::Value>(&o.stdout).unwrap()
    };
    let (a, b) = (run(false), run(true));
    assert_eq!(a["strategy"], "B");
    assert_eq!(a, b);
}

/// The strategy-B log is what `flexslew identify` reads by default (columns `t`, `q1c`,
/// `q1_enc`): the hub fit of Eq. (7) on it succeeds and explains the encoder angle well.
#[test]
fn testbed_log_feeds_identify() {
    let dir = tempfile::tempdir().unwrap();
    let traj = dir.path().join("trajectory.csv");
    straight_line_quintic(&Robot::sandia(), 1.2, 1000.0)
        .unwrap()
        .write_csv(&traj)
        .unwrap();
    let o = flexslew()
        .args([
            "testbed",
            "--strategy",
            "B",
            "--settle",
            "0.5",
            "--trajectory",
        ])
        .arg(&traj)
        .arg("--out")
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = flexslew()
        .args(["identify", "--joint", "1", "--json", "--log"])
        .arg(dir.path().join("testbed_B.csv"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let r2 = v["r2"].as_f64().unwrap();
    println!("hub fit on the testbed log: R² {r2}, tf {}", v["tf"]);
    assert!(r2 > 0.9, "{v}");
}
