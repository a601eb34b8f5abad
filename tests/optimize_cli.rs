//! End-to-end behaviour of `flexslew optimize`: the summary (keys in docs/file-formats.md),
//! the files, a warm start from its own decision file, and bad warm starts.

mod cli_support;

use cli_support::{flexslew, json};

#[test]
fn optimize_writes_its_summary_files_and_restarts_from_them() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    let v = json(&flexslew(&["optimize", "--json", "--out", out]));
    for key in [
        "converged",
        "rest",
        "t_f",
        "rigid_bound_t_f",
        "iterations",
        "solve_seconds",
        "final_tip_error_m",
        "final_joint_rates",
        "final_joint_accels",
        "path_rms_m",
        "path_max_m",
        "residual_vibration_m",
    ] {
        assert!(v.get(key).is_some(), "summary lacks `{key}`: {v}");
    }
    assert_eq!(v["converged"], true, "{}", v["status"]);
    assert_eq!(v["rest"], "modal");
    let t_f = v["t_f"].as_f64().unwrap();
    // The default robot plans at 90 % of the torque limits: rigid bound 0.866 s / √0.9.
    let rigid = v["rigid_bound_t_f"].as_f64().unwrap();
    assert!(
        (rigid - 0.866 / 0.9f64.sqrt()).abs() < 0.005,
        "rigid bound {rigid}"
    );
    assert!(t_f > rigid && t_f < 0.99, "t_f {t_f}");
    // The files: the 1 kHz trajectory with its documented header, the summary, the decision.
    let csv = std::fs::read_to_string(dir.path().join("trajectory.csv")).unwrap();
    assert_eq!(
        csv.lines().next().unwrap(),
        "t,tau1,tau2,q1,q2,q1dot,q2dot,q1ddot,q2ddot,tip_x,tip_y"
    );
    let rows = csv.lines().count() - 1;
    assert!(
        rows as f64 >= t_f * 1000.0,
        "{rows} rows for t_f = {t_f} s at 1 kHz"
    );
    let saved: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("optimize.json")).unwrap())
            .unwrap();
    assert_eq!(saved["t_f"], v["t_f"]);
    // The iteration history: the continuation's solves, then each level's Newton iterations
    // from its start (0) to its last accepted step; the last level's last t_f is the
    // result's.
    let h = saved["history"]
        .as_array()
        .expect("optimize.json has a history");
    let phase = |e: &serde_json::Value| e["phase"].as_str().unwrap().to_string();
    let all_newton: Vec<&serde_json::Value> = h.iter().filter(|e| phase(e) == "newton").collect();
    let starts: Vec<usize> = (0..all_newton.len())
        .filter(|&i| all_newton[i]["iteration"].as_u64() == Some(0))
        .collect();
    assert_eq!(
        starts.len(),
        saved["levels"].as_array().unwrap().len(),
        "one Newton start per level"
    );
    let newton = &all_newton[*starts.last().unwrap()..];
    assert_eq!(
        newton.len() as u64,
        saved["newton_iterations"].as_u64().unwrap() + 1,
        "one entry per Newton iteration and its start"
    );
    let first_newton = h.iter().position(|e| phase(e) == "newton").unwrap();
    assert!(h[..first_newton].iter().all(|e| phase(e) == "continuation"));
    let last = newton.last().unwrap();
    assert!((last["t_f"].as_f64().unwrap() - t_f).abs() < 1e-12);
    assert!(last["violation"].as_f64().unwrap() <= 1e-7);
    // Every accepted Newton step of a level lowers t_f.
    let ends: Vec<usize> = starts[1..]
        .iter()
        .copied()
        .chain([all_newton.len()])
        .collect();
    for w in starts
        .iter()
        .zip(&ends)
        .flat_map(|(&a, &b)| all_newton[a..b].windows(2))
    {
        assert!(
            w[1]["t_f"].as_f64() < w[0]["t_f"].as_f64(),
            "{} {}",
            w[0],
            w[1]
        );
    }
    // Warm start from the decision file in the last level's transcription and rest rows:
    // converged again, same t_f, no continuation.
    let decision = dir.path().join("decision.json");
    let last_level = saved["levels"].as_array().unwrap().last().unwrap();
    let steps = last_level["steps"].as_u64().unwrap().to_string();
    let cutoff = last_level["cutoff_hz"].as_f64().unwrap().to_string();
    let w = json(&flexslew(&[
        "optimize",
        "--json",
        "--warm-start",
        decision.to_str().unwrap(),
        "--steps",
        &steps,
        "--cutoff-hz",
        &cutoff,
    ]));
    assert_eq!(w["converged"], true, "{}", w["status"]);
    assert!((w["t_f"].as_f64().unwrap() - t_f).abs() < 1e-6);
    assert_eq!(w["search"].as_array().map(|a| a.len()), Some(0));
    // Without --json the result goes to stdout (the final block), the tables to stderr.
    let o = flexslew(&[
        "optimize",
        "-v",
        "--warm-start",
        decision.to_str().unwrap(),
        "--steps",
        &steps,
        "--cutoff-hz",
        &cutoff,
    ]);
    assert!(o.status.success());
    let (stdout, stderr) = (
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr),
    );
    for s in [
        "variables",
        "equality rows",
        "simulations",
        "constraint violation",
        "optimality",
        "status                 converged",
        "EXIT: optimal solution found",
    ] {
        assert!(stdout.contains(s), "stdout lacks {s}: {stdout}");
    }
    assert!(
        stdout.contains(&format!("objective t_f            {t_f:.4} s")),
        "{stdout}"
    );
    assert!(
        stderr.contains("iter: accepted step") && !stderr.contains("EXIT"),
        "{stderr}"
    );
}

#[test]
fn bad_warm_starts_are_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let far = format!("{{\"t_f\": 100.0, \"x\": [100.0{}]}}", ", 0.0".repeat(38));
    let cases = [
        ("missing.json", None, "cannot read warm start"),
        ("notjson.json", Some("t_f = 1"), "not valid JSON"),
        ("nox.json", Some("{\"t_f\": 0.9}"), "no array `x`"),
        (
            "short.json",
            Some("{\"x\": [0.9, 0.1]}"),
            "2 entries, expected 39",
        ),
        (
            "text.json",
            Some("{\"x\": [0.9, \"a\"]}"),
            "x[1] = \"a\" is not a number",
        ),
        (
            "negative_tf.json",
            Some("{\"t_f\": -1, \"x\": [0.9, 0.1]}"),
            "t_f = -1 is not a positive, finite time in s",
        ),
        (
            "text_tf.json",
            Some("{\"t_f\": \"fast\", \"x\": [0.9, 0.1]}"),
            "t_f = \"fast\" is not a positive, finite time in s",
        ),
        (
            "disagreeing_tf.json",
            Some("{\"t_f\": 0.8, \"x\": [0.9, 0.1]}"),
            "t_f = 0.8 s disagrees with x[0] = 0.9 s",
        ),
        (
            "out_of_bounds_tf.json",
            Some(far.as_str()),
            "t_f = 100 s is outside",
        ),
    ];
    for (name, text, expected) in &cases {
        let (name, expected) = (*name, *expected);
        let path = dir.path().join(name);
        if let Some(t) = text {
            std::fs::write(&path, t).unwrap();
        }
        let out = flexslew(&["optimize", "--warm-start", path.to_str().unwrap()]);
        assert!(!out.status.success(), "{name}: exit status 0");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(expected), "{name}: {err}");
        assert!(!err.contains("panicked"), "{name}: {err}");
    }
}
