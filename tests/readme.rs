//! The README tells the truth about one recorded run and its commands run as written.
//!
//! 1. The README's results block is exactly what `docs/recorded-run.json` generates (so
//!    every number in it is the recorded run's).
//! 2. Every ```sh block of the README runs, in order, in an empty folder (with a copy of the
//!    README, which the regeneration command rewrites), `cargo run --release --` standing
//!    for the binary under test; `cargo test` and `cargo bench` lines are not run (they
//!    would run this test again or take minutes). The first block's `flexslew run` writes
//!    `flexslew-out/`, whose `summary.json` is then compared with the recorded run within
//!    the tolerances below: the run is deterministic up to the parallel Hessian's summation
//!    order, so a difference beyond them means the code changed the results and the README
//!    must be regenerated (`cargo run --release -- report --from flexslew-out --readme README.md`).

use flexslew::report::readme::{block_of, results_markdown};
use serde_json::Value;
use std::path::Path;
use std::process::Command;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn recorded() -> Value {
    let text = std::fs::read_to_string(root().join("docs/recorded-run.json"))
        .expect("docs/recorded-run.json is committed");
    serde_json::from_str(&text).expect("recorded run is JSON")
}

fn readme() -> String {
    std::fs::read_to_string(root().join("README.md")).unwrap()
}

#[test]
fn readme_results_block_is_generated_from_the_recorded_run() {
    let text = readme();
    let block = block_of(&text).expect("README has the results markers");
    let expected = results_markdown(&recorded());
    assert_eq!(
        block,
        expected.trim(),
        "README's results block differs from docs/recorded-run.json; regenerate it with \
         `cargo run --release -- report --from flexslew-out --readme README.md`"
    );
    // The block states the headline numbers (a generator that printed nothing would pass
    // the comparison above).
    let rec = recorded();
    let tf = rec["summary"]["t_f"].as_f64().unwrap();
    assert!(block.contains(&format!("**{tf:.4} s**")), "{block}");
    let c = rec["summary"]["strategies"]["C_servo_model"]["max_tip_deviation_m"]
        .as_f64()
        .unwrap();
    assert!(block.contains(&format!("{:.2} cm", 100.0 * c)), "{block}");
    assert!(
        !block.contains("n/a"),
        "a value is missing from the recorded run: {block}"
    );
}

/// The ```sh blocks of a Markdown text, in order.
fn sh_blocks(md: &str) -> Vec<String> {
    let mut blocks = Vec::new();
    let mut cur: Option<String> = None;
    for line in md.lines() {
        match (&mut cur, line.trim_start()) {
            (None, l) if l.starts_with("```sh") => cur = Some(String::new()),
            (Some(_), l) if l.starts_with("```") => blocks.push(cur.take().unwrap()),
            (Some(b), l) => {
                b.push_str(l);
                b.push('\n');
            }
            _ => {}
        }
    }
    blocks
}

/// `what`'s number in both summaries within `rel` relative or `abs` absolute.
fn close(fresh: &Value, rec: &Value, path: &str, rel: f64, abs: f64, bad: &mut Vec<String>) {
    let (a, b) = (
        fresh.pointer(path).and_then(Value::as_f64),
        rec.pointer(path).and_then(Value::as_f64),
    );
    match (a, b) {
        (Some(a), Some(b)) if (a - b).abs() <= abs.max(rel * b.abs()) => {}
        _ => bad.push(format!(
            "{path}: fresh {a:?}, recorded {b:?} (±{rel} rel, ±{abs} abs)"
        )),
    }
}

#[test]
fn readme_commands_run_and_a_fresh_run_agrees_with_the_recorded_one() {
    let dir = tempfile::tempdir().unwrap();
    let bin = dir.path().join("bin");
    std::fs::create_dir(&bin).unwrap();
    let shim = bin.join("cargo");
    std::fs::write(
        &shim,
        "#!/bin/sh\n\
         if [ \"$1 $2 $3\" = \"run --release --\" ]; then shift 3; exec \"$FLEXSLEW_BIN\" \"$@\"; fi\n\
         case \"$1\" in test|bench) echo \"not run here: cargo $*\" >&2; exit 0;; esac\n\
         echo \"README test: unexpected cargo command: cargo $*\" >&2; exit 2\n",
    )
    .unwrap();
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(&shim, std::fs::Permissions::from_mode(0o755)).unwrap();
    }
    let work = dir.path().join("work");
    std::fs::create_dir(&work).unwrap();
    std::fs::write(work.join("README.md"), readme()).unwrap();
    let path = format!(
        "{}:{}",
        bin.display(),
        std::env::var("PATH").unwrap_or_default()
    );
    let blocks = sh_blocks(&readme());
    assert!(blocks.len() >= 5, "{} sh blocks", blocks.len());
    for (i, block) in blocks.iter().enumerate() {
        let out = Command::new("sh")
            .args(["-e", "-c", block])
            .current_dir(&work)
            .env("PATH", &path)
            .env("FLEXSLEW_BIN", env!("CARGO_BIN_EXE_flexslew"))
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "README sh block {} failed ({}):\n{block}\nstderr: {}",
            i + 1,
            out.status,
            String::from_utf8_lossy(&out.stderr)
        );
        if i == 0 {
            compare_with_recorded(&work.join("flexslew-out/summary.json"));
        }
    }
}

/// A fresh default run's summary against the recorded run.
fn compare_with_recorded(summary: &Path) {
    let fresh: Value = serde_json::from_str(
        &std::fs::read_to_string(summary)
            .expect("the README's run writes flexslew-out/summary.json"),
    )
    .unwrap();
    let rec = recorded();
    let rec = &rec["summary"];
    let mut bad = Vec::new();
    // t_f to 0.2 %; the rigid bound is a deterministic phase-plane integration.
    close(&fresh, rec, "/t_f", 2e-3, 0.0, &mut bad);
    close(&fresh, rec, "/rigid_bound_t_f", 1e-6, 0.0, &mut bad);
    // Testbed metrics: 5 % or 1 mm (deviations), 5 % or 0.05° (joint errors).
    for s in ["A", "B", "C", "C_identified", "C_servo_model"] {
        for k in [
            "max_tip_deviation_m",
            "rms_tip_deviation_m",
            "final_tip_error_m",
            "residual_vibration_m",
        ] {
            close(
                &fresh,
                rec,
                &format!("/strategies/{s}/{k}"),
                0.05,
                1e-3,
                &mut bad,
            );
        }
        for j in 0..2 {
            close(
                &fresh,
                rec,
                &format!("/strategies/{s}/max_joint_error_deg/{j}"),
                0.05,
                0.05,
                &mut bad,
            );
        }
    }
    // The identified hub operator to 2 %, the elbow's Eq. (9) parameters to 5 %.
    for k in ["K", "n0", "d1", "d0", "dc_gain"] {
        close(&fresh, rec, &format!("/hub_tf/{k}"), 0.02, 0.0, &mut bad);
    }
    for k in ["K2", "Omega", "t0"] {
        close(&fresh, rec, &format!("/elbow/{k}"), 0.05, 1e-3, &mut bad);
    }
    for k in ["/C_method", "/elbow/method", "/elbow/search/status"] {
        if fresh.pointer(k) != rec.pointer(k) {
            bad.push(format!(
                "{k}: fresh {:?}, recorded {:?}",
                fresh.pointer(k),
                rec.pointer(k)
            ));
        }
    }
    assert!(
        bad.is_empty(),
        "a fresh `flexslew run` differs from docs/recorded-run.json; if the change is meant, \
         regenerate with `cargo run --release -- report --from flexslew-out --readme README.md`:\n{}",
        bad.join("\n")
    );
}
