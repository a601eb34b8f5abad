//! `flexslew sweep`: rows as cases finish, resume after an interrupted run (an incomplete
//! last line dropped, finished cases skipped), failed cases as rows, shards and their
//! merge, and spec errors before any work. Coarse settings keep each solve short.

use std::path::Path;
use std::process::{Command, Output};

const FAST: &str = "[optimize]\nsteps = 60\nknots = 9\npath_rms = 5e-3\nrest = \"joints\"\n";

fn flexslew(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_flexslew"))
        .args(args)
        .output()
        .expect("run flexslew")
}

fn ok(args: &[&str]) -> serde_json::Value {
    let o = flexslew(args);
    assert!(
        o.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    serde_json::from_slice(&o.stdout).expect("one JSON object on stdout")
}

/// Rows of a results.csv as maps column → cell.
fn rows(path: &Path) -> Vec<std::collections::HashMap<String, String>> {
    let mut r = csv::Reader::from_path(path).unwrap();
    let h: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
    r.records()
        .map(|rec| {
            h.iter()
                .cloned()
                .zip(rec.unwrap().iter().map(String::from))
                .collect()
        })
        .collect()
}

fn write_spec(dir: &Path, axes: &str) -> String {
    let p = dir.join("spec.toml");
    std::fs::write(&p, format!("{FAST}\n[axes]\n{axes}")).unwrap();
    p.display().to_string()
}

#[test]
fn rows_match_optimize_and_a_rerun_resumes() {
    let dir = tempfile::tempdir().unwrap();
    // Two lines on the arm, one whose start is out of reach (2 m from the hub).
    let spec = write_spec(
        dir.path(),
        "start = [[0.8, -0.5], [2.0, 0.0]]\nend_offset = [0.0, 1.0]\ntip_mass = [0.1]\n",
    );
    let out = dir.path().join("out");
    let o = out.display().to_string();
    let s = ok(&["sweep", "--spec", &spec, "--out", &o, "--json"]);
    assert_eq!(
        (s["total"].as_u64(), s["ran"].as_u64(), s["failed"].as_u64()),
        (Some(2), Some(2), Some(1))
    );
    let csv = out.join("results.csv");
    let r = rows(&csv);
    assert_eq!(r.len(), 2);
    let good = r.iter().find(|x| x["case"] == "0").unwrap();
    let bad = r.iter().find(|x| x["case"] == "1").unwrap();
    assert_eq!(bad["status"], "failed");
    assert!(
        bad["reason"].contains("maneuver.start"),
        "{}",
        bad["reason"]
    );
    assert!(bad["t_f"].is_empty());
    // The sweep's case is the plain optimize of the same robot and line (the default
    // maneuver with the default tip mass 0.1 kg), to the last digit.
    let single = ok(&[
        "optimize",
        "--steps",
        "60",
        "--knots",
        "9",
        "--path-rms-mm",
        "5",
        "--rest",
        "joints",
        "--json",
    ]);
    assert_eq!(good["status"], single["status"].as_str().unwrap());
    let t_f: f64 = good["t_f"].parse().unwrap();
    let rigid: f64 = good["rigid_bound_t_f"].parse().unwrap();
    assert_eq!(t_f, single["t_f"].as_f64().unwrap());
    assert_eq!(rigid, single["rigid_bound_t_f"].as_f64().unwrap());
    let ratio: f64 = good["t_f_over_rigid"].parse().unwrap();
    assert!((ratio - t_f / rigid).abs() < 1e-15);
    let replay: f64 = good["replay_residual_vibration_m"].parse().unwrap();
    assert_eq!(
        replay,
        single["replay_residual_vibration_m"].as_f64().unwrap()
    );

    // A crash mid-write leaves half a line: the re-run drops it and runs nothing.
    let mut text = std::fs::read_to_string(&csv).unwrap();
    let complete = text.clone();
    text.push_str("1,2.0,0.0,2.0,1.0,0.1,joi");
    std::fs::write(&csv, &text).unwrap();
    let s = ok(&["sweep", "--spec", &spec, "--out", &o, "--json"]);
    assert_eq!(
        (s["ran"].as_u64(), s["skipped"].as_u64()),
        (Some(0), Some(2))
    );
    assert_eq!(std::fs::read_to_string(&csv).unwrap(), complete);
    // A case missing from the file (here: its row removed) is run again, alone.
    let kept: Vec<&str> = complete.lines().filter(|l| !l.starts_with("1,")).collect();
    std::fs::write(&csv, kept.join("\n") + "\n").unwrap();
    let s = ok(&["sweep", "--spec", &spec, "--out", &o, "--json"]);
    assert_eq!(
        (s["ran"].as_u64(), s["skipped"].as_u64()),
        (Some(1), Some(1))
    );
    assert_eq!(rows(&csv).len(), 2);
    #[cfg(feature = "plot")]
    {
        let png = std::fs::read(out.join("sweep_map.png")).unwrap();
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    }
}

#[test]
fn shards_merge_into_the_whole_sweep() {
    let dir = tempfile::tempdir().unwrap();
    // One reachable line and three out of reach: fast cases, every status kind.
    let spec = write_spec(
        dir.path(),
        "start = [[0.8, -0.5], [1.5, 0.0], [1.6, 0.0], [1.7, 0.0]]\nend_offset = [0.0, 1.0]\n",
    );
    let shard = |i: usize| {
        let o = dir.path().join(format!("shard{i}")).display().to_string();
        let s = ok(&[
            "sweep",
            "--spec",
            &spec,
            "--out",
            &o,
            "--shard",
            &format!("{i}/2"),
            "--jobs",
            "1",
            "--json",
        ]);
        assert_eq!(
            (s["total"].as_u64(), s["in_shard"].as_u64()),
            (Some(4), Some(2))
        );
        o
    };
    let (a, b) = (shard(0), shard(1));
    let cases = |d: &str| -> Vec<String> {
        rows(&Path::new(d).join("results.csv"))
            .iter()
            .map(|r| r["case"].clone())
            .collect()
    };
    let mut ca = cases(&a);
    ca.sort();
    assert_eq!(ca, ["0", "2"]);
    let merged = dir.path().join("merged").display().to_string();
    let m = ok(&["sweep", "merge", "--out", &merged, &a, &b, "--json"]);
    assert_eq!(
        (
            m["rows"].as_u64(),
            m["missing"].as_u64(),
            m["duplicates"].as_u64()
        ),
        (Some(4), Some(0), Some(0))
    );
    assert_eq!(cases(&merged), ["0", "1", "2", "3"]);
    let r = rows(&Path::new(&merged).join("results.csv"));
    // The coarse settings' optimum is solved, its replay in continuous time does not hold
    // (60 steps and the joint rest rows): feasible.
    assert_eq!(r[0]["status"], "feasible");
    assert!(r[1..].iter().all(|x| x["status"] == "failed"));
    // A shard merged twice is counted once; a missing shard is reported.
    let m = ok(&["sweep", "merge", "--out", &merged, &a, &a, "--json"]);
    assert_eq!(
        (
            m["rows"].as_u64(),
            m["missing"].as_u64(),
            m["duplicates"].as_u64()
        ),
        (Some(2), Some(2), Some(2))
    );
}

#[test]
fn spec_errors_stop_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    for (axes, field) in [
        ("start = [[0.8, -0.5]]\nend = [[0.8, 0.5]]\nwrist = [1.0]\n", "axes.wrist"),
        ("start = [[0.8, -0.5]]\nend = [[0.8, 0.5]]\ntip_mass = []\n", "axes.tip_mass"),
        ("start = [[0.8, -0.5]]\nend = [[0.8, 0.5]]\ntorque_max_hub = { from = 5, to = 7, count = 0 }\n", "axes.torque_max_hub.count"),
        ("start = { x = [0.8] }\nend = [[0.8, 0.5]]\n", "axes.start"),
    ] {
        let spec = write_spec(dir.path(), axes);
        let out = dir.path().join("never");
        let o = flexslew(&["sweep", "--spec", &spec, "--out", &out.display().to_string()]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success());
        assert!(err.contains(field), "{field}: {err}");
        assert!(!out.exists(), "{field}: the output folder was made");
    }
    // A folder of another spec's results is refused.
    let spec = write_spec(
        dir.path(),
        "start = [[1.5, 0.0]]\nend_offset = [0.0, 1.0]\n",
    );
    let out = dir.path().join("out").display().to_string();
    ok(&["sweep", "--spec", &spec, "--out", &out, "--json"]);
    let spec = write_spec(
        dir.path(),
        "start = [[1.6, 0.0]]\nend_offset = [0.0, 1.0]\n",
    );
    let o = flexslew(&["sweep", "--spec", &spec, "--out", &out]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("another spec"));
    // A planning fraction reaches the robot file, whose reader names the field.
    let spec = write_spec(
        dir.path(),
        "start = [[0.8, -0.5]]\nend_offset = [0.0, 1.0]\nplanning_fraction_hub = [0.9]\n",
    );
    let out = dir.path().join("pf").display().to_string();
    let s = ok(&["sweep", "--spec", &spec, "--out", &out, "--json"]);
    let r = rows(&Path::new(&out).join("results.csv"));
    assert_eq!(s["ran"].as_u64(), Some(1));
    assert!(
        r[0]["reason"].contains("planning_fraction") || r[0]["status"] != "failed",
        "{:?}",
        r[0]
    );
}
