//! Property tests over the command line: random flags and values for each subcommand, on
//! small valid inputs with cheap options, run as the real binary under a memory and CPU
//! limit. Every run ends with success and finite outputs, or with a usage error (exit 2)
//! or an error (exit 1) and a message on stderr; never a panic (exit 101), an abort (134),
//! a signal, or an exhausted limit.
//!
//! Deterministic: fixed seeds and case counts (`PROPTEST_CASES` runs more locally).

#![cfg(unix)]

use flexslew::testbed::reference::straight_line_quintic;
use flexslew::Robot;
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};
use std::os::unix::process::{CommandExt, ExitStatusExt};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

fn config(cases: u32) -> Config {
    let cases = std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|c| c.parse().ok())
        .unwrap_or(cases);
    Config {
        cases,
        rng_seed: RngSeed::Fixed(0xc11_f022),
        failure_persistence: None,
        // Each shrinking step is a process: a failure is reported after a few.
        max_shrink_iters: 16,
        ..Config::default()
    }
}

/// Inputs shared by all cases: a short trajectory, commands, a testbed log, a robot file,
/// a decision file, a report folder.
struct Inputs {
    _dir: tempfile::TempDir,
    root: PathBuf,
}

fn inputs() -> &'static Inputs {
    static INPUTS: OnceLock<Inputs> = OnceLock::new();
    INPUTS.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        let root = dir.path().to_path_buf();
        let robot = Robot::sandia();
        let tr = straight_line_quintic(&robot, 0.3, 1000.0).unwrap();
        tr.write_csv(&root.join("traj.csv")).unwrap();
        let mut cmd = String::from("t,q1c,q1cdot,q2c,q2cdot\n");
        for s in &tr.samples {
            cmd.push_str(&format!(
                "{},{},{},{},{}\n",
                s.t, s.q1, s.q1dot, s.q2, s.q2dot
            ));
        }
        std::fs::write(root.join("cmd.csv"), cmd).unwrap();
        std::fs::write(root.join("robot.toml"), robot.to_toml_string()).unwrap();
        std::fs::write(root.join("decision.json"), r#"{"x": [0.9, 0.1, -1]}"#).unwrap();
        std::fs::create_dir(root.join("empty")).unwrap();
        let o = limited(&[
            "testbed",
            "--trajectory",
            root.join("traj.csv").to_str().unwrap(),
            "--settle",
            "0.2",
            "--out",
            root.join("logs").to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        Inputs { _dir: dir, root }
    })
}

fn path(name: &str) -> String {
    inputs().root.join(name).display().to_string()
}

/// The binary under a 4 GiB address-space and 10 s CPU limit: an allocation above the first
/// aborts, a run past the second is killed (SIGXCPU); both are failures here.
fn limited(args: &[&str]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_flexslew"));
    c.args(args);
    unsafe {
        c.pre_exec(|| {
            let limit = |resource, value: libc::rlim_t| {
                let r = libc::rlimit {
                    rlim_cur: value,
                    rlim_max: value,
                };
                libc::setrlimit(resource, &r);
            };
            limit(libc::RLIMIT_AS, 4 << 30);
            limit(libc::RLIMIT_CPU, 10);
            Ok(())
        });
    }
    c.output().expect("the binary runs")
}

/// Numbers that break programs, and a few ordinary ones.
fn number() -> impl Strategy<Value = String> {
    prop_oneof![
        Just("0"),
        Just("-0"),
        Just("-1"),
        Just("1e-12"),
        Just("0.001"),
        Just("0.05"),
        Just("0.3"),
        Just("1"),
        Just("3"),
        Just("25"),
        Just("1e3"),
        Just("1e9"),
        Just("1e300"),
        Just("-1e300"),
        Just("nan"),
        Just("inf"),
        Just("-inf"),
        Just("abc"),
        Just(""),
        Just("18446744073709551616"),
    ]
    .prop_map(str::to_owned)
}

fn numbers(n: usize) -> impl Strategy<Value = String> {
    proptest::collection::vec(number(), n..=n).prop_map(|v| v.join(","))
}

fn one_of(choices: &'static [&'static str]) -> impl Strategy<Value = String> {
    proptest::sample::select(choices).prop_map(str::to_owned)
}

/// Input files (valid and not) by name; resolved to paths in [`arguments`].
fn file() -> impl Strategy<Value = String> {
    one_of(&[
        "@traj.csv",
        "@cmd.csv",
        "@robot.toml",
        "@logs/testbed_B.csv",
        "@decision.json",
        "@missing.csv",
        "@empty",
    ])
}

/// Flags with their value strategy (`None`: a switch).
type Flag = (&'static str, Option<BoxedStrategy<String>>);

fn flags(command: &str) -> Vec<Flag> {
    let num = || Some(number().boxed());
    let n = |k| Some(numbers(k).boxed());
    let f = || Some(file().boxed());
    let out = || Some(one_of(&["@@out", "@traj.csv", "@empty"]).boxed());
    match command {
        "simulate" => vec![
            ("--duration", num()),
            ("--dt", num()),
            ("--q0-deg", n(2)),
            ("--robot", f()),
            ("--torques", f()),
            ("--out", out()),
            ("--json", None),
        ],
        "testbed" => vec![
            ("--strategy", Some(one_of(&["a", "B", "c", "x"]).boxed())),
            ("--commands", f()),
            ("--trajectory", f()),
            ("--seed", num()),
            ("--settle", num()),
            ("--robot", f()),
            ("--no-noise", None),
            ("--out", out()),
            ("--json", None),
        ],
        "identify" => vec![
            ("--joint", num()),
            (
                "--window",
                Some(
                    one_of(&[
                        "0,0.5",
                        "0.1,0.45",
                        "-1,1",
                        "0,0",
                        "0.3,0.1",
                        "nan,1",
                        "0,inf",
                        "a,b",
                        "1",
                        "0.2,0.2,0.3",
                        "-1e300,1e300",
                        "-1e300,0.05",
                        "0,0.05",
                        "0,0.02",
                    ])
                    .boxed(),
                ),
            ),
            ("--log", f()),
            ("--time-col", Some(one_of(&["t", "q1c", "x", ""]).boxed())),
            ("--command-col", Some(one_of(&["q2c", "t", "x"]).boxed())),
            (
                "--measured-col",
                Some(one_of(&["q2_enc", "q1_true", "q1c", "x"]).boxed()),
            ),
            ("--json", None),
        ],
        "precompensate" => vec![
            ("--hub-tf", n(4)),
            ("--servo-model", None),
            ("--smoothing-s", num()),
            ("--band-hz", num()),
            ("--elbow-tf", n(4)),
            ("--elbow-versine", n(3)),
            ("--elbow-threshold", num()),
            ("--trajectory", f()),
            ("--robot", f()),
            (
                "--out",
                Some(one_of(&["@@out/c.csv", "@empty", "@@out"]).boxed()),
            ),
            ("--json", None),
        ],
        "modes" => vec![
            ("--elbow-deg", num()),
            ("--hub", Some(one_of(&["clamped", "free", "x"]).boxed())),
            ("--elbow", Some(one_of(&["locked", "free", "x"]).boxed())),
            ("--count", num()),
            ("--robot", f()),
            ("--json", None),
        ],
        "report" => vec![
            (
                "--from",
                Some(one_of(&["@empty", "@logs", "@traj.csv"]).boxed()),
            ),
            ("--out", out()),
            ("--deformation-factor", num()),
            ("--robot", f()),
            ("--json", None),
        ],
        "optimize" => vec![
            (
                "--rest",
                Some(one_of(&["modal", "joints", "exact", "x"]).boxed()),
            ),
            ("--cutoff-hz", num()),
            ("--path-rms-mm", num()),
            (
                "--interpolation",
                Some(one_of(&["linear", "cubic", "x"]).boxed()),
            ),
            ("--warm-start", f()),
            ("--robot", f()),
            ("--out", out()),
            ("--json", None),
        ],
        _ => unreachable!(),
    }
}

/// Required inputs and cheap settings, each used unless the case gives the flag itself.
fn base(command: &str) -> Vec<(&'static str, &'static str)> {
    match command {
        "simulate" => vec![("--torques", "@traj.csv"), ("--duration", "0.05")],
        "testbed" => vec![("--trajectory", "@traj.csv"), ("--settle", "0.05")],
        "identify" => vec![("--log", "@logs/testbed_B.csv")],
        "precompensate" => vec![
            ("--trajectory", "@traj.csv"),
            ("--out", "@@out/commands.csv"),
        ],
        "report" => vec![("--from", "@empty"), ("--no-png", "")],
        "optimize" => vec![
            ("--knots", "5"),
            ("--steps", "20"),
            ("--sqp-iterations", "2"),
        ],
        _ => vec![],
    }
}

/// A case: the subcommand and its random flags as (flag, value) pairs.
fn case(command: &'static str, max_flags: usize) -> impl Strategy<Value = Vec<String>> {
    let fl = flags(command);
    let picks: Vec<BoxedStrategy<(String, Option<String>)>> = fl
        .into_iter()
        .map(|(name, value)| match value {
            Some(v) => v.prop_map(move |v| (name.to_owned(), Some(v))).boxed(),
            None => Just((name.to_owned(), None)).boxed(),
        })
        .collect();
    proptest::collection::vec(proptest::strategy::Union::new(picks), 0..=max_flags).prop_map(
        move |chosen| {
            let mut args = vec![command.to_owned()];
            for (name, value) in base(command) {
                if !chosen.iter().any(|(n, _)| n == name) {
                    args.push(name.to_owned());
                    if !value.is_empty() {
                        args.push(value.to_owned());
                    }
                }
            }
            for (name, value) in chosen {
                args.push(name);
                args.extend(value);
            }
            args
        },
    )
}

/// `@name`: an input file; `@@name`: a path in this case's own folder.
fn arguments(args: &[String], own: &Path) -> Vec<String> {
    args.iter()
        .map(|a| {
            if let Some(rest) = a.strip_prefix("@@") {
                own.join(rest).display().to_string()
            } else if let Some(rest) = a.strip_prefix('@') {
                path(rest)
            } else {
                a.clone()
            }
        })
        .collect()
}

/// Every file under `dir`, recursively.
fn files(dir: &Path) -> Vec<PathBuf> {
    let mut v = Vec::new();
    if let Ok(entries) = std::fs::read_dir(dir) {
        for e in entries.flatten() {
            let p = e.path();
            if p.is_dir() {
                v.extend(files(&p));
            } else {
                v.push(p);
            }
        }
    }
    v
}

fn non_finite_token(text: &str) -> bool {
    text.split(|c: char| !(c.is_ascii_alphanumeric() || c == '-' || c == '.'))
        .any(|w| matches!(w, "NaN" | "nan" | "inf" | "-inf" | "Infinity" | "-Infinity"))
}

fn run_case(args: &[String]) -> Result<(), TestCaseError> {
    let own = tempfile::tempdir().unwrap();
    let args = arguments(args, own.path());
    let refs: Vec<&str> = args.iter().map(String::as_str).collect();
    let o = limited(&refs);
    let stderr = String::from_utf8_lossy(&o.stderr);
    let shown = format!("flexslew {}", args.join(" "));
    prop_assert!(
        o.status.signal().is_none(),
        "{shown}: killed by signal {:?}; stderr: {stderr}",
        o.status.signal()
    );
    let code = o.status.code().unwrap_or(-1);
    prop_assert!(
        matches!(code, 0..=2),
        "{shown}: exit {code} (a panic or an abort); stderr: {stderr}"
    );
    prop_assert!(!stderr.contains("panicked"), "{shown}: {stderr}");
    if code == 0 {
        let stdout = String::from_utf8_lossy(&o.stdout);
        if args.iter().any(|a| a == "--json") {
            let v: Result<serde_json::Value, _> = serde_json::from_str(&stdout);
            prop_assert!(v.is_ok(), "{shown}: --json printed {stdout}");
        }
        prop_assert!(!non_finite_token(&stdout), "{shown}: {stdout}");
        for f in files(own.path()) {
            let text = String::from_utf8_lossy(&std::fs::read(&f).unwrap()).into_owned();
            prop_assert!(
                !non_finite_token(&text),
                "{shown}: {} holds a non-finite value",
                f.display()
            );
        }
    } else {
        prop_assert!(
            stderr.trim_start().starts_with("error") || code == 2 && stderr.contains("Usage"),
            "{shown}: exit {code} without an error message: {stderr}"
        );
    }
    Ok(())
}

macro_rules! cli_fuzz {
    ($name:ident, $command:literal, $cases:expr, $max_flags:expr) => {
        proptest! {
            #![proptest_config(config($cases))]
            #[test]
            fn $name(args in case($command, $max_flags)) {
                run_case(&args)?;
            }
        }
    };
}

cli_fuzz!(simulate_flags, "simulate", 24, 3);
cli_fuzz!(testbed_flags, "testbed", 24, 3);
cli_fuzz!(identify_flags, "identify", 24, 3);
cli_fuzz!(precompensate_flags, "precompensate", 24, 3);
cli_fuzz!(modes_flags, "modes", 16, 3);
cli_fuzz!(report_flags, "report", 12, 3);
cli_fuzz!(optimize_flags, "optimize", 3, 2);

/// Found by `identify_flags`: a log whose measured angle is the command itself (perfect
/// tracking) kept the fit running for minutes (the matrix exponential of coefficients
/// drifting to infinity); now a clear error within the CPU limit.
#[test]
fn identify_of_a_log_that_tracks_exactly() {
    let args = [
        "identify".to_owned(),
        "--log".to_owned(),
        "@logs/testbed_B.csv".to_owned(),
        "--measured-col".to_owned(),
        "q1c".to_owned(),
    ];
    run_case(&args).unwrap();
}

/// Found by `identify_flags`: a window of a few samples (here 51, at the start of the move)
/// kept the fit running for minutes; a window outside the log is refused.
#[test]
fn identify_on_a_window_of_a_few_samples() {
    for window in ["0,0.05", "-1e300,0.05"] {
        let args = [
            "identify".to_owned(),
            "--log".to_owned(),
            "@logs/testbed_B.csv".to_owned(),
            "--window".to_owned(),
            window.to_owned(),
        ];
        run_case(&args).unwrap();
    }
}

/// A robot file above the input size bound is refused by its size, before it is read (a
/// sparse file, so the test writes nothing), the reason said once.
#[test]
fn a_robot_file_above_the_size_bound_is_refused_unread() {
    let dir = tempfile::tempdir().unwrap();
    let big = dir.path().join("big.toml");
    let f = std::fs::File::create(&big).unwrap();
    f.set_len(flexslew::io::MAX_INPUT_BYTES + 1).unwrap();
    let o = limited(&["modes", "--robot", big.to_str().unwrap()]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("cannot read robot file") && stderr.contains("at most"),
        "{stderr}"
    );
    assert_eq!(stderr.matches("bytes are read").count(), 1, "{stderr}");
}
