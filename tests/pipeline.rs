//! End-to-end: `flexslew run` on the default robot writes every file of the output folder
//! and a summary with the paper's figures beside ours.

use std::process::Command;

#[test]
fn run_writes_the_whole_output_folder() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let o = Command::new(env!("CARGO_BIN_EXE_flexslew"))
        .args(["run", "--json", "--out", out.to_str().unwrap()])
        .output()
        .expect("the binary runs");
    assert!(
        o.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let v: serde_json::Value =
        serde_json::from_slice(&o.stdout).expect("one JSON object on stdout");
    let t_f = v["t_f"].as_f64().unwrap();
    let bound = v["rigid_bound_t_f"].as_f64().unwrap();
    assert!(
        t_f > bound && t_f < 1.2 * bound,
        "t_f {t_f}, rigid bound {bound}"
    );
    for s in ["A", "B", "C"] {
        for key in [
            "max_tip_deviation_m",
            "rms_tip_deviation_m",
            "final_tip_error_m",
            "residual_vibration_m",
        ] {
            let x = v["strategies"][s][key].as_f64().unwrap_or(f64::NAN);
            assert!(x.is_finite() && x >= 0.0, "{s}.{key} = {x}");
        }
        assert_eq!(
            v["strategies"][s]["max_joint_error_deg"]
                .as_array()
                .unwrap()
                .len(),
            2
        );
        assert_eq!(
            v["strategies"][s]["saturation_s"].as_array().unwrap().len(),
            2
        );
    }
    // Issue requirements measured on the default arm (README): C under the paper's 2.5 cm
    // and under half of B. The joints: hub within the paper's 1.0°, the elbow within 1.5°
    // (1.21° measured; the paper's 1.0° is not met, see the README).
    let dev = |s: &str| v["strategies"][s]["max_tip_deviation_m"].as_f64().unwrap();
    assert!(dev("C") < 0.025, "C {}", dev("C"));
    assert!(dev("C") < 0.5 * dev("B"), "C {} B {}", dev("C"), dev("B"));
    let joints = |s: &str, j: usize| {
        v["strategies"][s]["max_joint_error_deg"][j]
            .as_f64()
            .unwrap()
    };
    assert!(
        joints("C", 0) < 1.0 && joints("C", 1) < 1.5,
        "{}",
        v["strategies"]["C"]
    );
    let method = v["C_method"].as_str().unwrap();
    assert!(method == "identified" || method == "servo_model");
    let chosen = format!("C_{method}");
    assert_eq!(v["strategies"]["C"], v["strategies"][chosen.as_str()]);
    for key in ["K", "n0", "d1", "d0"] {
        assert!(
            v["hub_tf"][key].as_f64().unwrap().is_finite(),
            "hub_tf.{key}"
        );
    }
    for key in ["K2", "Omega", "t0"] {
        assert!(v["elbow"][key].as_f64().unwrap().is_finite(), "elbow.{key}");
    }
    assert_eq!(v["elbow"]["window_s"].as_array().unwrap().len(), 2);
    for f in [
        "summary.json",
        "trajectory.csv",
        "optimize.json",
        "modes.json",
        "testbed_A.csv",
        "testbed_B.csv",
        "testbed_C.csv",
        "commands_C.csv",
        "testbed_C_identified.csv",
        "testbed_C_servo_model.csv",
        "commands_C_identified.csv",
        "commands_C_servo_model.csv",
        "nodes_optimal.csv",
        "report.html",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["t_f"], v["t_f"]);
    let commands = std::fs::read_to_string(out.join("commands_C.csv")).unwrap();
    assert!(commands.starts_with("t,q1c,q1cdot,q2c,q2cdot\n"));
}
