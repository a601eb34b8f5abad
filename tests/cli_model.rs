//! End-to-end behaviour of `flexslew modes` and `flexslew simulate`.

mod cli_support;

use cli_support::{flexslew, json};

#[test]
fn modes_of_the_default_arm() {
    let v = json(&flexslew(&["modes", "--json"]));
    let f: Vec<f64> = serde_json::from_value(v["frequencies_hz"].clone()).unwrap();
    assert!(
        (f[0] - 1.85).abs() < 0.05 && (f[1] - 5.1).abs() < 0.15,
        "{f:?}"
    );
    let v = json(&flexslew(&[
        "modes", "--elbow", "free", "--count", "3", "--json",
    ]));
    let f: Vec<f64> = serde_json::from_value(v["frequencies_hz"].clone()).unwrap();
    assert_eq!(f.len(), 3);
    assert!(
        f[0] < 1e-3 && (f[1] - 3.7).abs() < 0.1 && (f[2] - 12.0).abs() < 0.4,
        "{f:?}"
    );
    let text = flexslew(&["modes"]);
    assert!(String::from_utf8_lossy(&text.stdout).contains("frequency Hz"));
    let bad = flexslew(&["modes", "--hub", "sideways"]);
    assert!(!bad.status.success());
}

#[test]
fn simulate_writes_histories_and_rejects_bad_tables() {
    let dir = tempfile::tempdir().unwrap();
    let torques = dir.path().join("tau.csv");
    std::fs::write(&torques, "t,tau1,tau2\n0,2,0\n0.1,-2,0\n0.2,0,0\n").unwrap();
    let t = torques.to_str().unwrap();
    let out = dir.path().join("out");
    let v = json(&flexslew(&[
        "simulate",
        "--torques",
        t,
        "--duration",
        "0.3",
        "--json",
        "--out",
        out.to_str().unwrap(),
    ]));
    let n = v["t"].as_array().unwrap().len();
    assert_eq!(n, 301);
    for key in ["q1", "q2", "tip_x", "tip_y", "energy"] {
        assert_eq!(v[key].as_array().unwrap().len(), n, "{key}");
    }
    // Starts at rest at the maneuver's start point A = (0.8, −0.5).
    assert!((v["tip_x"][0].as_f64().unwrap() - 0.8).abs() < 1e-9);
    assert!((v["tip_y"][0].as_f64().unwrap() + 0.5).abs() < 1e-9);
    // Energy = work (undamped design model), within 1e-3 of the largest energy reached.
    let (e, w) = (
        v["energy"][n - 1].as_f64().unwrap(),
        v["work"][n - 1].as_f64().unwrap(),
    );
    let e_max = v["energy"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .fold(0.0, f64::max);
    assert!(
        (e - w).abs() < 1e-3 * e_max,
        "energy {e} vs work {w}, largest energy {e_max}"
    );
    let csv = std::fs::read_to_string(out.join("simulation.csv")).unwrap();
    assert!(csv.starts_with("t,tau1,tau2,q1,q2,"));
    assert_eq!(csv.lines().count(), 302);

    std::fs::write(&torques, "t,tau1,tau2\n0,2,0\n0.1,oops,0\n").unwrap();
    let bad = flexslew(&["simulate", "--torques", t]);
    assert!(!bad.status.success());
    let msg = String::from_utf8_lossy(&bad.stderr);
    assert!(msg.contains("line 3"), "{msg}");
    std::fs::write(&torques, "t,tau1,tau2\n0,2,0\n").unwrap();
    let bad = flexslew(&["simulate", "--torques", t, "--dt", "-1", "--duration", "1"]);
    assert!(!bad.status.success() && String::from_utf8_lossy(&bad.stderr).contains("--dt"));
    let bad = flexslew(&[
        "simulate",
        "--torques",
        dir.path().join("missing.csv").to_str().unwrap(),
    ]);
    assert!(!bad.status.success() && String::from_utf8_lossy(&bad.stderr).contains("missing.csv"));
}
