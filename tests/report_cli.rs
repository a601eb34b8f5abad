//! `flexslew report` from the command line: the summary table, `--json`, `--out`, and a
//! clear error for a folder that is not there.
#![cfg(all(feature = "plot", feature = "cli"))]

mod report_support;

use std::process::Command;

fn flexslew() -> Command {
    Command::new(env!("CARGO_BIN_EXE_flexslew"))
}

#[test]
fn report_command_prints_table_and_json() {
    let dir = tempfile::tempdir().unwrap();
    report_support::write_folder(dir.path());
    let out = flexslew()
        .args(["report", "--no-png", "--from"])
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.contains("optimal t_f 0.8850 s") && text.contains("14 of 14 figures, 2 animations"),
        "{text}"
    );
    assert!(
        text.lines()
            .all(|l| l.chars().count() <= 80 || l.starts_with("report: ")),
        "{text}"
    );
    assert!(dir.path().join("report.html").is_file());
    assert!(dir.path().join("figures/fig07_tip_deviation.svg").is_file());
    assert!(!dir.path().join("figures/fig07_tip_deviation.png").exists());

    let other = tempfile::tempdir().unwrap();
    let out = flexslew()
        .args(["report", "--json", "--from"])
        .arg(dir.path())
        .arg("--out")
        .arg(other.path())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8(out.stdout).unwrap();
    assert_eq!(
        stdout.trim().lines().count(),
        1,
        "one JSON object: {stdout}"
    );
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(v["figures"].as_array().unwrap().len(), 14);
    assert_eq!(v["summary"]["t_f"], 0.885);
    assert!(other.path().join("figures/fig03_hub_torque.png").is_file());
    assert!(other.path().join("report.html").is_file());
}

#[test]
fn report_command_names_a_missing_folder() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("no-such-run");
    let out = flexslew()
        .args(["report", "--from"])
        .arg(&missing)
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("no-such-run") && err.contains("not a folder"),
        "{err}"
    );
    let out = flexslew()
        .args(["report", "--deformation-factor=-1", "--from"])
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(String::from_utf8_lossy(&out.stderr).contains("--deformation-factor -1"));
}
