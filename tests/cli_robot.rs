//! `flexslew robot export-default` and `flexslew robot check FILE [--json]`, run as a user
//! would: the built binary, its stdout, stderr and exit status.

mod cli_support;

use cli_support::flexslew;
use flexslew::Robot;
use std::process::Output;

fn stdout(o: &Output) -> String {
    String::from_utf8(o.stdout.clone()).expect("UTF-8 on stdout")
}

fn stderr(o: &Output) -> String {
    String::from_utf8(o.stderr.clone()).expect("UTF-8 on stderr")
}

fn export_default() -> String {
    let o = flexslew(&["robot", "export-default"]);
    assert!(o.status.success(), "{}", stderr(&o));
    stdout(&o)
}

#[test]
fn export_default_parses_back_to_sandia() {
    let text = export_default();
    assert!(
        text.contains("# paper, Table 1"),
        "the file says where values come from"
    );
    assert!(
        text.contains("# assumed"),
        "the file says which values are assumed"
    );
    assert!(text.contains("0.762 m; read as 0.0762 m"));
    assert_eq!(
        Robot::from_toml_str(&text, "exported").unwrap(),
        Robot::sandia()
    );
}

#[test]
fn check_the_exported_default() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("sandia.toml");
    std::fs::write(&path, export_default()).unwrap();
    let p = path.to_str().unwrap();

    let o = flexslew(&["robot", "check", p]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    for says in [
        "OK",
        "nodes         11",
        "1.0720 m",
        "3.6659 kg",
        "hub 7 N·m",
        "elbow 2.25 N·m",
        "planning at   hub",
        "Coulomb [0.15, 0.02] / static [0.2, 0.03] N·m",
    ] {
        assert!(out.contains(says), "`{out}` does not say `{says}`");
    }

    let o = flexslew(&["robot", "check", p, "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    assert_eq!(out.trim().lines().count(), 1, "one JSON object: {out}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["ok"], true);
    assert_eq!(v["segments"], 5);
    assert_eq!(v["nodes"], 11);
    assert_eq!(v["elbow"], 3);
    assert_eq!(v["elbow_nodes"], serde_json::json!([5, 6]));
    assert!((v["length"].as_f64().unwrap() - 1.072).abs() < 1e-12);
    assert!((v["total_mass"].as_f64().unwrap() - 3.66592).abs() < 1e-12);
    assert_eq!(v["torque_max"], serde_json::json!([7.0, 2.25]));
    let planning = v["planning_torque"].as_array().unwrap();
    assert!((planning[0].as_f64().unwrap() - 0.9 * 7.0).abs() < 1e-12);
    assert!((planning[1].as_f64().unwrap() - 0.9 * 2.25).abs() < 1e-12);
    assert_eq!(v["motors"][1]["planning_fraction"], 0.9);
    let truth = &v["truth"];
    assert_eq!(truth["coulomb_friction"], serde_json::json!([0.15, 0.02]));
    assert_eq!(truth["static_friction"], serde_json::json!([0.2, 0.03]));
    assert_eq!(truth["link_ei_factor"], serde_json::json!([0.97, 1.04]));
    assert_eq!(truth["tip_mass_factor"], 1.1);
    assert_eq!(truth["amplifier_saturation"], true);
}

#[test]
fn check_refuses_a_bad_file_with_its_line_and_field() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.toml");
    let text = export_default().replacen("torque_max = 2.25", "torque_max = -2.25", 1);
    let line = 1 + text[..text.find("torque_max = -2.25").unwrap()]
        .matches('\n')
        .count();
    std::fs::write(&path, &text).unwrap();
    let p = path.to_str().unwrap();

    let o = flexslew(&["robot", "check", p]);
    assert!(!o.status.success());
    let err = stderr(&o);
    let expected = format!("bad.toml:{line}: motor.elbow.torque_max: got -2.25; accepted");
    assert!(
        err.contains(&expected),
        "`{err}` does not contain `{expected}`"
    );
    assert!(!err.contains("panicked"), "{err}");

    let o = flexslew(&["robot", "check", p, "--json"]);
    assert!(!o.status.success());
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v["ok"], false);
    assert!(v["error"].as_str().unwrap().contains(&expected), "{v}");
}

#[test]
fn check_a_missing_file_and_a_garbage_file() {
    let o = flexslew(&["robot", "check", "no-such-robot.toml"]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("cannot read robot file no-such-robot.toml"),
        "{}",
        stderr(&o)
    );

    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("garbage.toml");
    std::fs::write(&path, "[[chain]\nkind = ").unwrap();
    let o = flexslew(&["robot", "check", path.to_str().unwrap()]);
    assert!(!o.status.success());
    let err = stderr(&o);
    assert!(err.contains("garbage.toml:1:"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
}
