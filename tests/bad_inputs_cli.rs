//! Bad inputs to the stages' commands: each is a clear error (non-zero exit, the flag or
//! field, the value and what is accepted), never an abort, a crash or a file of garbage;
//! and the valid variants of a CSV file (CRLF, a BOM, extra and reordered columns) read
//! alike.

mod cli_support;

use cli_support::flexslew;
use flexslew::testbed::reference::straight_line_quintic;
use flexslew::Robot;
use std::path::{Path, PathBuf};
use std::process::Output;

/// A 0.5 s straight-line trajectory of the default arm at 1 kHz, written to `dir`.
fn trajectory(dir: &Path) -> PathBuf {
    let p = dir.join("trajectory.csv");
    straight_line_quintic(&Robot::sandia(), 0.5, 1000.0)
        .unwrap()
        .write_csv(&p)
        .unwrap();
    p
}

/// The run failed cleanly (exit 1 or 2, no panic) and its message contains every `want`.
fn fails_with(out: &Output, want: &[&str]) -> String {
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    let code = out.status.code();
    assert!(
        code == Some(1) || code == Some(2),
        "exit {code:?}, stderr: {err}"
    );
    assert!(!err.contains("panicked"), "{err}");
    for w in want {
        assert!(err.contains(w), "want `{w}` in: {err}");
    }
    err
}

fn run(args: &[&str], paths: &[(&str, &Path)]) -> Output {
    let mut v: Vec<String> = args.iter().map(|s| s.to_string()).collect();
    for (flag, p) in paths {
        v.push(flag.to_string());
        v.push(p.display().to_string());
    }
    let refs: Vec<&str> = v.iter().map(String::as_str).collect();
    flexslew(&refs)
}

#[test]
fn sizes_from_flags_are_bounded_before_allocation() {
    let dir = tempfile::tempdir().unwrap();
    let tr = trajectory(dir.path());
    for settle in ["1e6", "1e4", "-1"] {
        let o = run(&["testbed", "--settle", settle], &[("--trajectory", &tr)]);
        fails_with(&o, &["--settle", "accepted 0 to 60 s"]);
    }
    let o = run(
        &["precompensate", "--servo-model", "--smoothing-s", "1e6"],
        &[("--trajectory", &tr), ("--out", &dir.path().join("c.csv"))],
    );
    fails_with(&o, &["--smoothing-s 1e6", "accepted 0 to 1 s"]);
    assert!(!dir.path().join("c.csv").exists());
    // A 300-digit number is echoed compactly.
    let huge = format!("1{}", "0".repeat(300));
    let o = run(&["testbed", "--settle", &huge], &[("--trajectory", &tr)]);
    let err = fails_with(&o, &["--settle 1e300"]);
    assert!(err.len() < 200, "{err}");
}

#[test]
fn negative_numbers_are_values_with_a_range_error() {
    let dir = tempfile::tempdir().unwrap();
    let tr = trajectory(dir.path());
    let o = run(&["testbed", "--seed", "-1"], &[("--trajectory", &tr)]);
    let err = fails_with(&o, &["--seed", "an integer from 0 to"]);
    assert!(!err.contains("unexpected argument"), "{err}");
    let o = run(
        &["precompensate", "--servo-model", "--smoothing-s", "-0.5"],
        &[("--trajectory", &tr)],
    );
    fails_with(&o, &["--smoothing-s -0.5", "accepted 0 to 1 s"]);
    for f in ["-50", "0", "0.4", "inf"] {
        let o = run(
            &["precompensate", "--servo-model", "--band-hz", f],
            &[("--trajectory", &tr)],
        );
        fails_with(
            &o,
            &[
                "--band-hz",
                "accepted a finite rest cutoff of at least 0.483 Hz",
            ],
        );
    }
}

#[test]
fn precompensation_never_writes_garbage() {
    let dir = tempfile::tempdir().unwrap();
    let tr = trajectory(dir.path());
    let out = dir.path().join("commands.csv");
    let o = run(
        &["precompensate", "--hub-tf", "1e300,1e300,1,1"],
        &[("--trajectory", &tr), ("--out", &out)],
    );
    fails_with(&o, &["--hub-tf", "K = 1e300", "accepted |K| ≤ 1e6"]);
    assert!(!out.exists());

    // One absurd torque in the trajectory: the file's line, column and value.
    let text = std::fs::read_to_string(&tr).unwrap();
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let mut f: Vec<String> = lines[201].split(',').map(str::to_string).collect();
    f[1] = "1e300".into();
    lines[201] = f.join(",");
    let bad = dir.path().join("bad.csv");
    std::fs::write(&bad, lines.join("\n")).unwrap();
    let o = run(
        &["precompensate", "--servo-model"],
        &[("--trajectory", &bad), ("--out", &out)],
    );
    fails_with(
        &o,
        &["line 202", "column 2 (`tau1`)", "1e300 N·m", "±1e6 N·m"],
    );
    assert!(!out.exists());

    for (v, want) in [
        ("0.006,0,0.25", "Omega = 0"),
        ("-1,-1,-1", "K2 = -1"),
        ("0.006,-5,0.25", "Omega = -5"),
    ] {
        let o = run(
            &[
                "precompensate",
                "--hub-tf",
                "2,10,2,20",
                "--elbow-versine",
                v,
            ],
            &[("--trajectory", &tr), ("--out", &out)],
        );
        fails_with(&o, &["--elbow-versine", want, "accepted"]);
    }
    let o = run(
        &["precompensate"],
        &[("--trajectory", &tr), ("--out", &out)],
    );
    fails_with(&o, &["--hub-tf", "--servo-model"]);
    assert!(!out.exists());
}

#[test]
fn strategy_c_needs_commands_covering_the_trajectory() {
    let dir = tempfile::tempdir().unwrap();
    let tr = trajectory(dir.path());
    let full = dir.path().join("full.csv");
    let o = run(
        &["precompensate", "--servo-model"],
        &[("--trajectory", &tr), ("--out", &full)],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(&full).unwrap();
    let short: Vec<&str> = text.lines().take(50).collect();
    let short_path = dir.path().join("short.csv");
    std::fs::write(&short_path, short.join("\n")).unwrap();
    let o = run(
        &["testbed", "--strategy", "C", "--settle", "0"],
        &[("--trajectory", &tr), ("--commands", &short_path)],
    );
    fails_with(
        &o,
        &["commands = 0–0.048 s", "covering the trajectory's 0–0.5 s"],
    );
}

#[test]
fn torque_tables_say_what_is_wrong() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("tau.csv");
    let case = |text: &str, args: &[&str], want: &[&str]| {
        std::fs::write(&p, text).unwrap();
        let mut a = vec!["simulate", "--torques", p.to_str().unwrap()];
        a.extend_from_slice(args);
        fails_with(&flexslew(&a), want)
    };
    case(
        "t,tau1,tau2\n-1,0,0\n0.1,0,0\n",
        &[],
        &["line 2", "time -1 s", "0 to 3600 s"],
    );
    let err = case(
        "t,tau1,tau2\n0,0.1,0\n",
        &[],
        &["ends at t = 0 s (1 row)", "--duration"],
    );
    assert!(!err.contains("--duration 0"), "{err}");
    case(
        "t;tau1;tau2\n0;0;0\n0.1;0;0\n",
        &[],
        &["no column `t`", "separated by `;`"],
    );
    case(
        "t,tau1,tau2\n0,0,0\n0.1,zero,0\n",
        &[],
        &["line 3", "column 2 (`tau1`)", "`zero` is not a number"],
    );
    case(
        "t,tau1,tau2\n0,0,0\n0.1,0,0\n",
        &["--duration", "1e9"],
        &["--duration 1e9"],
    );
    case(
        "t,tau1,tau2\n0,0,0\n0.1,0,0\n",
        &["--dt", "1e-9"],
        &["steps: accepted at most 1000000"],
    );
    let o = flexslew(&["simulate", "--torques", "/nonexistent/tau.csv"]);
    let err = fails_with(&o, &["cannot read /nonexistent/tau.csv: No such file"]);
    assert_eq!(err.matches("os error").count(), 1, "{err}");
}

#[test]
fn valid_csv_variants_give_the_same_run() {
    let dir = tempfile::tempdir().unwrap();
    let plain = "t,tau1,tau2\n0,0.5,-0.2\n0.1,-0.5,0.2\n0.2,0,0\n";
    let variants = [
        plain.replace('\n', "\r\n"),
        format!("\u{feff}{plain}"),
        "note,tau2,t,extra,tau1\na,-0.2,0,1,0.5\nb,0.2,0.1,2,-0.5\nc,0,0.2,3,0\n".to_string(),
    ];
    let out_of = |text: &str| {
        let p = dir.path().join("tau.csv");
        std::fs::write(&p, text).unwrap();
        let o = flexslew(&["simulate", "--torques", p.to_str().unwrap(), "--json"]);
        cli_support::json(&o)
    };
    let want = out_of(plain);
    assert_eq!(want["t"].as_array().unwrap().len(), 201);
    for v in &variants {
        assert_eq!(out_of(v), want, "{v:?}");
    }
}

#[test]
fn identify_window_must_lie_inside_the_log() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("log.csv");
    let mut text = String::from("t,q1c,q1_enc\n");
    for i in 0..=2000 {
        let t = i as f64 * 1e-3;
        text.push_str(&format!(
            "{t},{},{}\n",
            (3.0 * t).sin(),
            0.9 * (3.0 * t - 0.2).sin()
        ));
    }
    std::fs::write(&p, text).unwrap();
    let o = flexslew(&[
        "identify",
        "--log",
        p.to_str().unwrap(),
        "--window",
        "2.5,10",
    ]);
    fails_with(
        &o,
        &[
            "window [2.5, 10] s",
            "not inside the log's time span [0, 2] s",
        ],
    );
}

#[test]
fn report_of_a_folder_without_a_run_fails() {
    let dir = tempfile::tempdir().unwrap();
    let o = flexslew(&["report", "--from", dir.path().to_str().unwrap()]);
    fails_with(&o, &["holds none of the files of a run", "trajectory.csv"]);
    assert!(!dir.path().join("report.html").exists());
}

#[test]
fn robot_check_runs_what_the_stages_run() {
    let dir = tempfile::tempdir().unwrap();
    let text = flexslew::robot::file::DEFAULT_ROBOT_TOML;
    let write = |name: &str, from: &str, to: &str| {
        assert!(text.contains(from), "{from}");
        let p = dir.path().join(name);
        std::fs::write(&p, text.replacen(from, to, 1)).unwrap();
        p
    };
    // Link 2 0.3 mm thick: each number is in range, but the arm cannot be integrated under
    // its motors' torques; `check` says so instead of the optimizer failing later.
    let thin = write("thin.toml", "thickness = 0.00159", "thickness = 0.0003");
    let o = flexslew(&["robot", "check", thin.to_str().unwrap()]);
    fails_with(
        &o,
        &["dynamic check", "design model under the torque limits"],
    );
    let o = flexslew(&["robot", "check", "--json", thin.to_str().unwrap()]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["ok"], false);
    // kp = 0 fails the servo-model inverse, so `check` refuses it.
    let kp0 = write("kp0.toml", "kp = 300.0", "kp = 0.0");
    let o = flexslew(&["robot", "check", kp0.to_str().unwrap()]);
    fails_with(&o, &["servo.hub.kp: got 0", "> 0"]);
    // A 1e12 kg payload is refused by its plausibility bound.
    let heavy = write(
        "heavy.toml",
        "mass = 0.1               # assumed: tip payload",
        "mass = 1e12",
    );
    let o = flexslew(&["robot", "check", heavy.to_str().unwrap()]);
    fails_with(&o, &["point_mass[1].mass: got 1e12", "at most 10000 kg"]);
    // The default passes, with what the check saw.
    let ok = write("ok.toml", "", "");
    let o = flexslew(&["robot", "check", "--json", ok.to_str().unwrap()]);
    let v = cli_support::json(&o);
    assert_eq!(v["dynamic_check"]["design_steps"], 80);
    assert!(v["dynamic_check"]["frequencies_hz"][0].as_f64().unwrap() > 3.69);
}

#[test]
fn flags_speak_in_their_names_and_units() {
    for (args, want) in [
        (
            &["modes", "--count", "-1"][..],
            &["--count", "an integer of at least 1"][..],
        ),
        (
            &["modes", "--elbow-deg", "1e300"],
            &["--elbow-deg 1e300", "-360 to 360 degrees"],
        ),
        (
            &["optimize", "--path-rms-mm", "0"],
            &["--path-rms-mm 0", "1000 mm"],
        ),
        (
            &["simulate", "--torques", "x.csv", "--duration", "-1"],
            &["x.csv"],
        ),
    ] {
        let err = fails_with(&flexslew(args), want);
        assert!(!err.contains("Rms("), "{err}");
    }
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("summary.json"), "{}").unwrap();
    let o = flexslew(&[
        "report",
        "--from",
        dir.path().to_str().unwrap(),
        "--deformation-factor",
        "-1",
    ]);
    fails_with(&o, &["--deformation-factor -1", "accepted more than 0"]);
}
