//! `flexslew precompensate` on a synthetic trajectory file, with the built binary.

use flexslew::commands::JointCommands;
use flexslew::identify::TransferFunction;
use flexslew::precompensate::{precompensate, ElbowMethod, HubMethod, PrecompSettings, Versine};
use flexslew::trajectory::{Trajectory, TrajectorySample};
use std::path::Path;
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_flexslew"))
}

/// A 1 kHz rest-to-rest trajectory with an elbow torque pulse on [0.6, 0.8] s (peak 1.5
/// N·m, against the default elbow motor's 2.25 N·m).
fn trajectory() -> Trajectory {
    let samples = (0..=900)
        .map(|i| {
            let t = i as f64 * 1e-3;
            let s = t / 0.9;
            let p = s * s * s * (10.0 - 15.0 * s + 6.0 * s * s);
            let dp = 30.0 * s * s * (1.0 - s) * (1.0 - s) / 0.9;
            let ddp = 60.0 * s * (1.0 - s) * (1.0 - 2.0 * s) / 0.81;
            let x = ((t - 0.6) / 0.2).clamp(0.0, 1.0);
            TrajectorySample {
                t,
                tau1: 0.0,
                tau2: 1.5 * (std::f64::consts::PI * x).sin().powi(2),
                q1: -1.0212 + 1.3712 * p,
                q2: 0.9918 + 0.3 * p,
                q1dot: 1.3712 * dp,
                q2dot: 0.3 * dp,
                q1ddot: 1.3712 * ddp,
                q2ddot: 0.3 * ddp,
                tip_x: 0.8,
                tip_y: 0.0,
            }
        })
        .collect();
    Trajectory { samples }
}

/// `flexslew precompensate ARGS --json` on `trajectory`, writing `out`: its JSON (the run
/// must succeed).
fn precompensate_json(args: &[&str], trajectory: &Path, out: &Path) -> serde_json::Value {
    let run = bin()
        .arg("precompensate")
        .args(args)
        .arg("--json")
        .arg("--trajectory")
        .arg(trajectory)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    serde_json::from_slice(&run.stdout).unwrap()
}

#[test]
fn writes_the_library_commands() {
    let dir = tempfile::tempdir().unwrap();
    let tp = dir.path().join("trajectory.csv");
    let tr = trajectory();
    tr.write_csv(&tp).unwrap();
    let out_path = dir.path().join("commands_C.csv");
    let v = precompensate_json(
        &[
            "--hub-tf",
            "2.19,10,2.23,21.9",
            "--elbow-versine",
            "0.006,5.0,0.25",
        ],
        &tp,
        &out_path,
    );
    let written = JointCommands::read_csv(&out_path).unwrap();
    let hub = TransferFunction {
        k: 2.19,
        n0: 10.0,
        d1: 2.23,
        d0: 21.9,
    };
    let s = PrecompSettings {
        tau2_max: Some(2.25),
        ..Default::default()
    };
    let lib = precompensate(
        &tr,
        &HubMethod::Inverse(hub),
        &ElbowMethod::Versine(Versine {
            k2: 0.006,
            omega: 5.0,
            t0: 0.25,
        }),
        &s,
    )
    .unwrap();
    assert_eq!(written.samples.len(), lib.commands.samples.len());
    for (a, b) in written.samples.iter().zip(&lib.commands.samples) {
        // CSV round trip of f64 is exact (shortest representation).
        assert_eq!(a, b);
    }
    assert_eq!(
        v["samples"].as_u64(),
        Some(lib.commands.samples.len() as u64)
    );
    let w = v["elbow_window_s"].as_array().unwrap();
    let (a, b) = lib.elbow_window.unwrap();
    assert_eq!((w[0].as_f64().unwrap(), w[1].as_f64().unwrap()), (a, b));
    assert_eq!(v["tau2_max"].as_f64(), Some(2.25));
}

#[test]
fn the_operator_rule_sets_the_low_pass_from_the_hub_operator() {
    let dir = tempfile::tempdir().unwrap();
    let tp = dir.path().join("trajectory.csv");
    trajectory().write_csv(&tp).unwrap();
    let v = precompensate_json(
        &["--hub-tf", "10.87,5.816,9.427,63.41", "--operator-rule"],
        &tp,
        &dir.path().join("c.csv"),
    );
    let hub = TransferFunction {
        k: 10.87,
        n0: 5.816,
        d1: 9.427,
        d0: 63.41,
    };
    let want = flexslew::precompensate::operator_smoothing_s(&hub, 2.0);
    assert_eq!(v["smoothing_s"].as_f64(), Some(want));
    // The default line's operator identified on B: 27.1 ms.
    assert!((want - 0.0271).abs() < 2e-4, "σ {want}");
}

#[test]
fn bad_options_fail_clearly() {
    let dir = tempfile::tempdir().unwrap();
    let tp = dir.path().join("trajectory.csv");
    trajectory().write_csv(&tp).unwrap();
    for (args, needle) in [
        (vec!["--hub-tf", "1,2,3"], "expected 4 finite numbers"),
        (vec!["--hub-tf", "1,-2,3,4"], "n0 must be > 0"),
        (
            vec!["--hub-tf", "1,2,3,4", "--elbow-threshold", "1.5"],
            "--elbow-threshold 1.5",
        ),
        (vec!["--operator-rule"], "--hub-tf"),
        (
            vec!["--operator-rule", "--servo-model"],
            "cannot be used with",
        ),
        (
            vec![
                "--hub-tf",
                "1,2,3,4",
                "--operator-rule",
                "--smoothing-s",
                "0.01",
            ],
            "cannot be used with",
        ),
        (
            vec![
                "--hub-tf",
                "1,2,3,4",
                "--elbow-tf",
                "1,2,3,4",
                "--elbow-versine",
                "0.006,5,0.25",
            ],
            "cannot be used with",
        ),
    ] {
        let out = bin()
            .args(["precompensate", "--trajectory"])
            .arg(&tp)
            .args(&args)
            .arg("--out")
            .arg(dir.path().join("c.csv"))
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            !out.status.success() && err.contains(needle),
            "{args:?}: {err}"
        );
    }
    assert!(
        !dir.path().join("c.csv").exists(),
        "no file is written on failure"
    );
}
