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
    // Issue requirements measured on the default arm with the default servos (2.5 Hz,
    // ζ 0.7; docs/testbed.md, "Choosing the servo gains") and the band rule's low-pass of
    // the desired histories before the servo-model inverse (docs/identification.md):
    // A 2.19 cm, B 8.51 cm, the best C 0.34 cm with joints 0.32° / 0.70°. Asserted: C within 1.0 cm and both joints within
    // the paper's 1.0°, A at least 3× C, B above 2× C.
    let dev = |s: &str| v["strategies"][s]["max_tip_deviation_m"].as_f64().unwrap();
    assert!(dev("C") < 0.010, "C {}", dev("C"));
    assert!(dev("A") >= 3.0 * dev("C"), "A {} C {}", dev("A"), dev("C"));
    assert!(dev("C") < 0.5 * dev("B"), "C {} B {}", dev("C"), dev("B"));
    let joints = |s: &str, j: usize| {
        v["strategies"][s]["max_joint_error_deg"][j]
            .as_f64()
            .unwrap()
    };
    assert!(
        joints("C", 0) < 1.0 && joints("C", 1) < 1.0,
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
    // Each fit's status and quality; a fit that is not ok is not inverted, and says so.
    let statuses = [
        "ok",
        "degenerate",
        "ill_conditioned",
        "poor_fit",
        "not_converged",
    ];
    let hub_status = v["hub_tf"]["status"].as_str().unwrap();
    assert!(statuses.contains(&hub_status), "{hub_status}");
    assert!(v["hub_tf"]["r2"].as_f64().unwrap().is_finite());
    assert_eq!(
        v["hub_tf"]["std_error"].as_array().map(|a| a.len()),
        Some(4)
    );
    let used = v["hub_inverse"]["used"].as_bool().unwrap();
    assert_eq!(used, hub_status == "ok");
    let notes: Vec<&str> = v["notes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|n| n.as_str().unwrap())
        .collect();
    if !used {
        assert!(
            notes
                .iter()
                .any(|n| n.contains("hub operator not inverted")),
            "{notes:?}"
        );
        assert!(!v["hub_tf"]["status_reason"].as_str().unwrap().is_empty());
    }
    if let Some(e) = v["elbow"]["identified_tf"].as_object() {
        assert!(statuses.contains(&e["status"].as_str().unwrap()));
    }
    // C by the identified operators: the better of the paper's step and the learning route
    // (the inverse of the operators identified on B applied to each run's low-passed error,
    // γ 0.5, σ 0.05 s, 10 runs), measured on the default line with the default truth model,
    // planning at 90 % of the torque limits and the default servos: learning, 0.73 cm,
    // joints 0.41° / 0.57° (B 8.51 cm; the paper's step 1.63 cm with the operator rule's
    // 27.1 ms low-pass, 2.30 cm with a hand-set 30 ms, 8.7 cm with the band rule's 9.7 ms:
    // its hub inverse amplifies what the low-pass leaves between the servo band and the
    // cutoff). Asserted: the paper's
    // 2.5 cm and 1.0°, with a margin on the tip.
    let ci = &v["strategies"]["C_identified"];
    let ci_dev = ci["max_tip_deviation_m"].as_f64().unwrap();
    let ci_j = |j: usize| ci["max_joint_error_deg"][j].as_f64().unwrap();
    assert!(
        ci_dev < 0.012 && ci_dev < 0.3 * dev("B"),
        "C identified {ci_dev}"
    );
    assert!(ci_j(0) < 1.0 && ci_j(1) < 1.0, "{ci}");
    assert_eq!(v["C_identified_route"], "learning");
    let routes = &v["C_identified_routes"];
    let paper = routes["paper_step"]["max_tip_deviation_m"]
        .as_f64()
        .unwrap();
    assert!(
        ci_dev < 0.5 * paper,
        "learning {ci_dev}, paper's step {paper}"
    );
    let runs = routes["learning"]["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 11, "B and 10 learning runs");
    assert_eq!(runs[0]["max_tip_deviation_m"].as_f64(), Some(dev("B")));
    assert_eq!(routes["learning"]["learners"]["hub"], "inverse");
    let iters = v["hub_iterations"].as_array().unwrap();
    assert!(
        !iters.is_empty() && iters[0]["fit"]["status"] == "ok",
        "{iters:?}"
    );
    // Every metric's window, and why C is C.
    let w = &v["metric_windows_s"];
    assert_eq!(w["max_tip_deviation_m"][0].as_f64(), Some(0.0));
    assert_eq!(w["max_tip_deviation_m"][1].as_f64(), Some(t_f));
    assert_eq!(w["max_joint_error_deg"][1].as_f64(), Some(t_f));
    assert!(w["residual_vibration_m"][1].as_f64().unwrap() > t_f);
    assert!(v["C_reason"]
        .as_str()
        .unwrap()
        .starts_with("best of the two"));
    // The Eq. (9) search: its status as a name, t0 inside the maneuver, the objective named.
    let search = &v["elbow"]["search"];
    let st = search["status"].as_str().unwrap();
    assert!(
        ["converged", "max_evaluations", "flat"].contains(&st),
        "{st}"
    );
    let t0 = v["elbow"]["t0"].as_f64().unwrap();
    assert!((0.0..=t_f).contains(&t0), "t0 {t0} outside [0, {t_f}]");
    assert!(search["objective"].as_str().unwrap().contains("RMS"));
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
    // The desired histories' band is the reported level's rest cutoff. The servo-model
    // inverse's low-pass is the band rule's: gain 1 % at the cutoff, σ = √(ln 100 / 2) / (π f_c).
    let opt: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("optimize.json")).unwrap()).unwrap();
    let levels = opt["levels"].as_array().unwrap();
    let cutoff = levels.last().unwrap()["cutoff_hz"].as_f64().unwrap();
    let d = &v["desired_histories"];
    assert_eq!(d["band_hz"].as_f64(), Some(cutoff));
    let sigma = (0.5 * 100f64.ln()).sqrt() / (std::f64::consts::PI * cutoff);
    let s = d["smoothing_s"]["servo_model"].as_f64().unwrap();
    assert!(
        (s - sigma).abs() < 1e-12 * sigma,
        "servo model: {s} vs {sigma}"
    );
    assert_eq!(d["rules"]["servo_model"], "band");
    // Before the identified operators, the operator rule on the hub operator identified on
    // B: after the low-pass its inverse amplifies no frequency more than twice its static
    // gain, and reaches twice somewhere (checked here on a grid of its own).
    assert_eq!(v["hub_inverse"]["used"], true);
    assert_eq!(d["rules"]["identified"], "operator");
    let tf = &d["operator_tf"];
    let [k, n0, d1, d0] = ["K", "n0", "d1", "d0"].map(|c| tf[c].as_f64().unwrap());
    let s = d["smoothing_s"]["identified"].as_f64().unwrap();
    let inverse =
        |w: f64| ((d0 - w * w).powi(2) + (d1 * w).powi(2)).sqrt() / (k * (n0 * n0 + w * w).sqrt());
    let peak = (0..20000)
        .map(|i| {
            let w = 0.1 * 1.0005f64.powi(i);
            inverse(w) * (-0.5 * (s * w).powi(2)).exp() / inverse(0.0)
        })
        .fold(0.0, f64::max);
    assert!(
        (peak - 2.0).abs() < 1e-4,
        "σ {s}: peak gain {peak} of the inverse after the low-pass"
    );
    assert!((0.01..0.1).contains(&s), "σ {s}");
    let commands = std::fs::read_to_string(out.join("commands_C.csv")).unwrap();
    assert!(commands.starts_with("t,q1c,q1cdot,q2c,q2cdot\n"));
}
