//! `flexslew identify` on synthetic log files, with the built binary.

use flexslew::identify::TransferFunction;
use std::path::Path;
use std::process::Command;

const HUB: TransferFunction = TransferFunction {
    k: 2.19,
    n0: 10.0,
    d1: 2.23,
    d0: 21.9,
};
const ELBOW: TransferFunction = TransferFunction {
    k: 1.1,
    n0: 13.0,
    d1: 6.0,
    d0: 14.0,
};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_flexslew"))
}

/// A testbed-format log (all 15 columns) whose encoder columns are the two operators'
/// exact responses to quintic slews; `header` may rename columns.
fn write_log(path: &Path, header: &str, corrupt_line: Option<usize>) {
    let n = 1201;
    let h = 1e-3;
    let slew = |a: f64, b: f64, t: f64| {
        let s = (t / 0.9).min(1.0);
        a + (b - a) * s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)
    };
    let u1: Vec<f64> = (0..n).map(|i| slew(-1.0212, 0.35, i as f64 * h)).collect();
    let u2: Vec<f64> = (0..n).map(|i| slew(0.9918, 1.3, i as f64 * h)).collect();
    let y1 = HUB.simulate(h, &u1).unwrap();
    let y2 = ELBOW.simulate(h, &u2).unwrap();
    let mut text = format!("{header}\n");
    for i in 0..n {
        let y1s = if corrupt_line == Some(i + 2) {
            "NaN".to_string()
        } else {
            y1[i].to_string()
        };
        text.push_str(&format!(
            "{},{},0,{},0,{},{},0,0,0,0,{},{},0.8,0\n",
            i as f64 * h,
            u1[i],
            u2[i],
            y1s,
            y2[i],
            y1[i],
            y2[i]
        ));
    }
    std::fs::write(path, text).unwrap();
}

const HEADER: &str =
    "t,q1c,q1cdot,q2c,q2cdot,q1_enc,q2_enc,q1dot_tach,q2dot_tach,tau1,tau2,q1_true,q2_true,tip_x,tip_y";

fn json_of(out: &std::process::Output) -> serde_json::Value {
    assert!(
        out.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("one JSON object on stdout")
}

fn assert_tf(v: &serde_json::Value, truth: TransferFunction) {
    for (name, want) in [
        ("K", truth.k),
        ("n0", truth.n0),
        ("d1", truth.d1),
        ("d0", truth.d0),
    ] {
        let got = v["tf"][name].as_f64().unwrap();
        assert!(
            ((got - want) / want).abs() < 1e-4,
            "{name}: {got} vs {want}"
        );
    }
}

#[test]
fn identifies_both_joints_of_a_testbed_log() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("log.csv");
    write_log(&p, HEADER, None);
    let v = json_of(
        &bin()
            .args(["identify", "--log"])
            .arg(&p)
            .arg("--json")
            .output()
            .unwrap(),
    );
    assert_tf(&v, HUB);
    assert!(v["r2"].as_f64().unwrap() > 0.999999);
    assert_eq!(v["paper_table2"]["n0"].as_f64(), Some(2583.3));
    let v = json_of(
        &bin()
            .args([
                "identify", "--joint", "2", "--window", "0.1,1.1", "--json", "--log",
            ])
            .arg(&p)
            .output()
            .unwrap(),
    );
    assert_tf(&v, ELBOW);
    assert_eq!(v["samples"].as_u64(), Some(1001));
    // The human-readable table names the paper's values.
    let out = bin().args(["identify", "--log"]).arg(&p).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success() && text.contains("paper Table 2") && text.contains("2583.3"),
        "{text}"
    );
}

#[test]
fn renamed_columns_of_a_real_log() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("arm.csv");
    let header = HEADER
        .replace("t,q1c", "time_s,cmd1")
        .replace("q1_enc", "enc1");
    write_log(&p, &header, None);
    let v = json_of(
        &bin()
            .args([
                "identify",
                "--time-col",
                "time_s",
                "--command-col",
                "cmd1",
                "--measured-col",
                "enc1",
                "--json",
                "--log",
            ])
            .arg(&p)
            .output()
            .unwrap(),
    );
    assert_tf(&v, HUB);
    // Without the flags the default column is missing: a clear error, non-zero exit.
    let out = bin().args(["identify", "--log"]).arg(&p).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && err.contains("no column `t`") && err.contains("time_s"),
        "{err}"
    );
}

#[test]
fn bad_logs_and_options_fail_clearly() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("nan.csv");
    write_log(&p, HEADER, Some(40));
    let out = bin().args(["identify", "--log"]).arg(&p).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && err.contains("line 40") && err.contains("q1_enc"),
        "{err}"
    );
    let good = dir.path().join("log.csv");
    write_log(&good, HEADER, None);
    for (args, needle) in [
        (vec!["--window", "0.9,0.2"], "T0 < T1"),
        (vec!["--window", "5,6"], "not inside the log"),
        (vec!["--window", "0.5,6"], "not inside the log"),
        (vec!["--joint", "3"], "3"),
    ] {
        let out = bin()
            .args(["identify", "--log"])
            .arg(&good)
            .args(&args)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            !out.status.success() && err.contains(needle),
            "{args:?}: {err}"
        );
    }
}
