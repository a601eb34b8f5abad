//! The output folder of `flexslew run` is never half-written: an interrupted run leaves the
//! earlier folder as it was and no temporaries behind, a successful one replaces it as a
//! whole; every subcommand checks its output location before the work.

mod cli_support;

use cli_support::flexslew;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Names in `dir`, sorted.
fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    v.sort();
    v
}

/// An earlier run's folder: `summary.json` and `report.html` that say "old".
fn old_folder(dir: &Path) -> std::path::PathBuf {
    let out = dir.join("out");
    std::fs::create_dir(&out).unwrap();
    std::fs::write(out.join("summary.json"), "old").unwrap();
    std::fs::write(out.join("report.html"), "old").unwrap();
    out
}

#[cfg(unix)]
#[test]
fn ctrl_c_midway_exits_130_and_leaves_the_earlier_folder_as_it_was() {
    let dir = tempfile::tempdir().unwrap();
    let out = old_folder(dir.path());
    let child = Command::new(env!("CARGO_BIN_EXE_flexslew"))
        .args(["run", "--out", out.to_str().unwrap()])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // The staging folder appears when the run has started; then let it work a while.
    let start = Instant::now();
    while names(dir.path()).len() < 2 {
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "no staging folder"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_millis(1500));
    let staged = names(dir.path());
    assert!(
        staged.iter().any(|n| n.starts_with(".out.flexslew-run-")),
        "{staged:?}"
    );
    assert_eq!(unsafe { libc::kill(child.id() as i32, libc::SIGINT) }, 0);
    let o = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(130), "stderr: {stderr}");
    assert!(
        stderr.contains("interrupted") && stderr.contains("left as it was"),
        "{stderr}"
    );
    assert!(!stderr.contains("panicked"), "{stderr}");
    // No staging folder, no temporary, the earlier files untouched and nothing new.
    assert_eq!(names(dir.path()), ["out"]);
    assert_eq!(names(&out), ["report.html", "summary.json"]);
    for f in ["report.html", "summary.json"] {
        assert_eq!(std::fs::read_to_string(out.join(f)).unwrap(), "old");
    }
}

#[test]
fn a_successful_run_replaces_the_earlier_folder_as_a_whole() {
    let dir = tempfile::tempdir().unwrap();
    let out = old_folder(dir.path());
    // A temporary left inside by an older, killed writer, and the staging folder of a run
    // whose process no longer exists (no pid is this large).
    std::fs::write(out.join(".flexslew-abc123.tmp"), "x").unwrap();
    let stale = dir.path().join(".out.flexslew-run-99999999-xyz.tmp");
    std::fs::create_dir(&stale).unwrap();
    std::fs::write(stale.join("trajectory.csv"), "x").unwrap();
    let o = flexslew(&[
        "run",
        "--no-report",
        "--json",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let files = names(&out);
    // The old report is gone with the old folder (the new run wrote none): no mix.
    assert!(!files.contains(&"report.html".to_string()), "{files:?}");
    assert!(files.iter().all(|f| !f.ends_with(".tmp")), "{files:?}");
    assert!(files.contains(&"trajectory.csv".to_string()), "{files:?}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert!(summary["t_f"].as_f64().is_some_and(|t| t > 0.5 && t < 1.5));
    if Path::new("/proc/self").exists() {
        assert_eq!(names(dir.path()), ["out"]);
    }
}

#[test]
fn run_out_naming_a_file_or_a_foreign_folder_fails_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("results");
    std::fs::write(&file, "keep me").unwrap();
    let o = flexslew(&["run", "--out", file.to_str().unwrap()]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("results") && stderr.contains("not a folder"),
        "{stderr}"
    );
    assert!(!stderr.contains("pipeline stopped"), "{stderr}");
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "keep me");

    let mine = dir.path().join("mine");
    std::fs::create_dir(&mine).unwrap();
    std::fs::write(mine.join("thesis.tex"), "keep me").unwrap();
    let o = flexslew(&["run", "--out", mine.to_str().unwrap()]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("thesis.tex"), "{stderr}");
    assert_eq!(names(&mine), ["thesis.tex"]);
    assert_eq!(names(dir.path()), ["mine", "results"]);
}

#[test]
fn every_subcommand_checks_its_output_location_before_reading_its_inputs() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("a_file");
    std::fs::write(&file, "x").unwrap();
    let f = file.to_str().unwrap();
    let below = file.join("sub");
    let below = below.to_str().unwrap();
    // The inputs do not exist: an error about them would mean the output was checked late.
    let missing = dir.path().join("missing.csv");
    let m = missing.to_str().unwrap();
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["optimize", "--out", f], "not a folder"),
        (vec!["optimize", "--out", below], "is a file"),
        (
            vec!["testbed", "--trajectory", m, "--out", f],
            "not a folder",
        ),
        (vec!["simulate", "--torques", m, "--out", f], "not a folder"),
        (
            vec![
                "precompensate",
                "--trajectory",
                m,
                "--servo-model",
                "--out",
                below,
            ],
            "not a folder",
        ),
        (
            vec![
                "precompensate",
                "--trajectory",
                m,
                "--servo-model",
                "--out",
                dir.path().to_str().unwrap(),
            ],
            "is a folder",
        ),
        (vec!["report", "--from", m, "--out", f], "not a folder"),
        (vec!["run", "--out", below], "is a file"),
    ];
    for (args, expected) in cases {
        let o = flexslew(&args);
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {stderr}");
        assert!(
            stderr.contains("--out") || args[0] == "run",
            "{args:?}: {stderr}"
        );
        assert!(stderr.contains(expected), "{args:?}: {stderr}");
        assert!(!stderr.contains("missing.csv"), "{args:?}: {stderr}");
    }
    assert_eq!(names(dir.path()), ["a_file"]);
}

#[cfg(unix)]
#[test]
fn an_unwritable_output_parent_is_reported_before_the_work() {
    use std::os::unix::fs::PermissionsExt;
    let dir = tempfile::tempdir().unwrap();
    let locked = dir.path().join("locked");
    std::fs::create_dir(&locked).unwrap();
    std::fs::set_permissions(&locked, std::fs::Permissions::from_mode(0o555)).unwrap();
    // Root writes anywhere: then there is nothing to test.
    if tempfile::tempfile_in(&locked).is_ok() {
        return;
    }
    let out = locked.join("out");
    let o = flexslew(&["optimize", "--out", out.to_str().unwrap()]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("cannot write in"), "{stderr}");
    let o = flexslew(&["run", "--out", out.to_str().unwrap()]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("staging folder"), "{stderr}");
}

/// Ctrl-C during `optimize --out`: the solve stops at its next iteration, exit 130 with a
/// message, nothing written (no folder, no temporary).
#[cfg(unix)]
#[test]
fn ctrl_c_during_optimize_exits_130_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o");
    let child = Command::new(env!("CARGO_BIN_EXE_flexslew"))
        .args(["optimize", "--out", out.to_str().unwrap()])
        .current_dir(dir.path())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(1500));
    assert_eq!(unsafe { libc::kill(child.id() as i32, libc::SIGINT) }, 0);
    let start = Instant::now();
    let o = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(130), "stderr: {stderr}");
    assert!(
        start.elapsed() < Duration::from_secs(30),
        "{:?}",
        start.elapsed()
    );
    assert!(
        stderr.contains("interrupted") && stderr.contains("nothing was written"),
        "{stderr}"
    );
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert_eq!(names(dir.path()), Vec::<String>::new());
}
