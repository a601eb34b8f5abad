//! Property tests over the parsers: robot files mutated line by line from the default file
//! (`flexslew robot export-default`), and every CSV reader fed random bytes and random rows.
//! A parser never panics; it accepts only finite values with increasing times, or refuses
//! with a message that names the file. A robot it accepts builds its model, its modes and
//! a few integration steps without a panic, and with finite results where they succeed.
//!
//! Deterministic: fixed seeds and case counts (CI runs the same cases every time; set
//! `PROPTEST_CASES` to run more locally).

use flexslew::commands::JointCommands;
use flexslew::dynamics::{
    modes, simulate, ElbowJoint, HubBoundary, Newmark, NewmarkSettings, TorqueTable,
};
use flexslew::fem::{inverse_kinematics, FeModel};
use flexslew::identify::{LogColumns, ServoLog};
use flexslew::report::{NodeFrames, TestbedLog};
use flexslew::robot::file::DEFAULT_ROBOT_TOML;
use flexslew::trajectory::Trajectory;
use flexslew::Robot;
use nalgebra::DVector;
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};

/// `cases` cases from a fixed seed (overridden by `PROPTEST_CASES` if set).
fn config(cases: u32) -> Config {
    let cases = std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|c| c.parse().ok())
        .unwrap_or(cases);
    Config {
        cases,
        rng_seed: RngSeed::Fixed(0x5eed_f1e5),
        failure_persistence: None,
        ..Config::default()
    }
}

/// Values that break parsers and models: non-finite, extreme, zero, negative, wrong types.
fn odd_value() -> impl Strategy<Value = String> {
    prop_oneof![
        Just("nan".to_owned()),
        Just("inf".to_owned()),
        Just("-inf".to_owned()),
        Just("0".to_owned()),
        Just("0.0".to_owned()),
        Just("-0.0".to_owned()),
        Just("-1".to_owned()),
        Just("-1e-300".to_owned()),
        Just("1e-300".to_owned()),
        Just("1e308".to_owned()),
        Just("1e12".to_owned()),
        Just("4294967296".to_owned()),
        Just("9223372036854775807".to_owned()),
        Just("-9223372036854775808".to_owned()),
        Just("\"x\"".to_owned()),
        Just("true".to_owned()),
        Just("[]".to_owned()),
        Just("[1.0, 2.0]".to_owned()),
        Just("{}".to_owned()),
        Just("".to_owned()),
        any::<f64>().prop_map(|x| format!("{x:e}")),
        (-1000i64..1000).prop_map(|x| x.to_string()),
        (0.0f64..2.0).prop_map(|x| format!("{x}")),
    ]
}

/// A line-level edit of a TOML text.
#[derive(Debug, Clone)]
enum LineEdit {
    Delete(usize),
    Duplicate(usize),
    /// Replace the value of a `key = value` line.
    Value(usize, String),
    /// Move a line to another place.
    Move(usize, usize),
    /// Cut the text at a byte fraction.
    Truncate(f64),
}

fn line_edit() -> impl Strategy<Value = LineEdit> {
    let n = DEFAULT_ROBOT_TOML.lines().count();
    prop_oneof![
        1 => (0..n).prop_map(LineEdit::Delete),
        1 => (0..n).prop_map(LineEdit::Duplicate),
        4 => ((0..n), odd_value()).prop_map(|(i, v)| LineEdit::Value(i, v)),
        1 => ((0..n), (0..n)).prop_map(|(i, j)| LineEdit::Move(i, j)),
        1 => (0.0f64..1.0).prop_map(LineEdit::Truncate),
    ]
}

fn apply(edits: &[LineEdit]) -> String {
    let mut lines: Vec<String> = DEFAULT_ROBOT_TOML.lines().map(str::to_owned).collect();
    let mut truncate = None;
    for e in edits {
        let n = lines.len();
        if n == 0 {
            break;
        }
        match e {
            LineEdit::Delete(i) => {
                lines.remove(i % n);
            }
            LineEdit::Duplicate(i) => {
                let l = lines[i % n].clone();
                lines.insert(i % n, l);
            }
            LineEdit::Value(i, v) => {
                let l = &mut lines[i % n];
                if let Some((key, _)) = l.split_once(" = ") {
                    *l = format!("{key} = {v}");
                }
            }
            LineEdit::Move(i, j) => {
                let l = lines.remove(i % n);
                lines.insert(j % n, l);
            }
            LineEdit::Truncate(f) => truncate = Some(*f),
        }
    }
    let mut text = lines.join("\n");
    if let Some(f) = truncate {
        let mut at = (f * text.len() as f64) as usize;
        while !text.is_char_boundary(at) {
            at -= 1;
        }
        text.truncate(at);
    }
    text
}

/// Parse; on success build the model, the modes and a few Newmark steps from the
/// maneuver's start under constant torques.
fn robot_round(text: &str) -> Result<(), String> {
    let robot = match Robot::from_toml_str(text, "fuzz.toml") {
        Ok(r) => r,
        Err(e) => {
            let msg = e.to_string();
            assert!(msg.contains("fuzz.toml"), "the error names the file: {msg}");
            return Ok(());
        }
    };
    // `validate` may still refuse what the parser took (e.g. a maneuver the arm cannot
    // reach, which every stage then refuses too); it must not panic.
    let _ = robot.validate();
    let model = FeModel::new(&robot);
    let Some(q0) = inverse_kinematics(&robot, robot.maneuver.start, robot.maneuver.elbow) else {
        return Ok(());
    };
    if let Ok(m) = modes(&model, q0[1], HubBoundary::Clamped, ElbowJoint::Free) {
        for f in &m.frequencies_hz {
            if !f.is_finite() || *f < 0.0 {
                return Err(format!("mode frequency {f} Hz"));
            }
        }
    }
    let settings = NewmarkSettings::default();
    let tau = [0.1 * robot.motors[0].torque_max, 0.0];
    let mut nm = Newmark::new(&model, settings);
    let Ok(s0) = nm.start(
        &model,
        0.0,
        model.undeformed(q0),
        DVector::zeros(model.n),
        tau,
    ) else {
        return Ok(());
    };
    if let Ok(h) = simulate(&model, &s0, &|_| tau, 1e-3, 0.01, settings) {
        let finite = h.tip_x.iter().chain(&h.tip_y).all(|v| v.is_finite());
        if !finite {
            return Err("a simulation that succeeded has a non-finite tip".into());
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(config(1000))]

    #[test]
    fn robot_file_line_mutations_parse_or_refuse_and_run(
        edits in proptest::collection::vec(line_edit(), 1..5)
    ) {
        let text = apply(&edits);
        robot_round(&text).map_err(|e| TestCaseError::fail(format!("{e}\n{text}")))?;
    }
}

/// One CSV reader: its valid header and a parse that returns the rows as numbers (time
/// first) or the error's message.
struct Reader {
    name: &'static str,
    header: &'static [&'static str],
    parse: fn(&str) -> Result<Vec<Vec<f64>>, String>,
}

const ORIGIN: &str = "fuzz.csv";

fn torque(text: &str) -> Result<Vec<Vec<f64>>, String> {
    let t = TorqueTable::from_csv_str(text, ORIGIN).map_err(|e| e.to_string())?;
    // The table's lookups on the accepted table.
    let end = t.end();
    for x in [t.t[0] - 1.0, t.t[0], 0.5 * (t.t[0] + end), end, end + 1.0] {
        assert!(t.at(x).iter().all(|v| v.is_finite()));
    }
    Ok(t.t
        .iter()
        .zip(&t.tau)
        .map(|(t, u)| vec![*t, u[0], u[1]])
        .collect())
}

fn trajectory(text: &str) -> Result<Vec<Vec<f64>>, String> {
    let tr = Trajectory::from_csv_str(text, ORIGIN).map_err(|e| e.to_string())?;
    Ok(tr
        .samples
        .iter()
        .map(|s| {
            vec![
                s.t, s.tau1, s.tau2, s.q1, s.q2, s.q1dot, s.q2dot, s.q1ddot, s.q2ddot, s.tip_x,
                s.tip_y,
            ]
        })
        .collect())
}

fn commands(text: &str) -> Result<Vec<Vec<f64>>, String> {
    let c = JointCommands::from_csv_str(text, ORIGIN).map_err(|e| e.to_string())?;
    Ok(c.samples
        .iter()
        .map(|s| vec![s.t, s.q1c, s.q1cdot, s.q2c, s.q2cdot])
        .collect())
}

fn testbed_log(text: &str) -> Result<Vec<Vec<f64>>, String> {
    let log = flexslew::testbed::ServoLog::from_csv_str(text, ORIGIN).map_err(|e| e.to_string())?;
    Ok(log.rows.iter().map(|r| r.values().to_vec()).collect())
}

fn identify_log(text: &str) -> Result<Vec<Vec<f64>>, String> {
    let log = ServoLog::from_csv_str(text, ORIGIN, &LogColumns::for_joint(1))
        .map_err(|e| e.to_string())?;
    Ok((0..log.t.len())
        .map(|k| vec![log.t[k], log.command[k], log.measured[k]])
        .collect())
}

fn report_log(text: &str) -> Result<Vec<Vec<f64>>, String> {
    TestbedLog::from_csv_str(text, ORIGIN).map_err(|e| e.to_string())?;
    // Its rows are the testbed's; the values are checked by `testbed_log`.
    testbed_log(text).or(Ok(Vec::new()))
}

fn node_frames(text: &str) -> Result<Vec<Vec<f64>>, String> {
    let f = NodeFrames::from_csv_str(text, ORIGIN).map_err(|e| e.to_string())?;
    Ok(f.times
        .iter()
        .zip(&f.positions)
        .map(|(t, p)| {
            let mut row = vec![*t];
            row.extend(p.iter().flatten());
            row
        })
        .collect())
}

const TRAJECTORY: &[&str] = &[
    "t", "tau1", "tau2", "q1", "q2", "q1dot", "q2dot", "q1ddot", "q2ddot", "tip_x", "tip_y",
];
const LOG: &[&str] = &[
    "t",
    "q1c",
    "q1cdot",
    "q2c",
    "q2cdot",
    "q1_enc",
    "q2_enc",
    "q1dot_tach",
    "q2dot_tach",
    "tau1",
    "tau2",
    "q1_true",
    "q2_true",
    "tip_x",
    "tip_y",
];

const READERS: &[Reader] = &[
    Reader {
        name: "torque table",
        header: &["t", "tau1", "tau2"],
        parse: torque,
    },
    Reader {
        name: "trajectory",
        header: TRAJECTORY,
        parse: trajectory,
    },
    Reader {
        name: "commands",
        header: &["t", "q1c", "q1cdot", "q2c", "q2cdot"],
        parse: commands,
    },
    Reader {
        name: "testbed log",
        header: LOG,
        parse: testbed_log,
    },
    Reader {
        name: "identify log",
        header: &["t", "q1c", "q1_enc"],
        parse: identify_log,
    },
    Reader {
        name: "report testbed log",
        header: LOG,
        parse: report_log,
    },
    Reader {
        name: "node frames",
        header: &["t", "x0", "y0", "x1", "y1"],
        parse: node_frames,
    },
];

/// The reader's verdict on `text`: accepted rows are finite with increasing times, and a
/// refusal names the file.
fn check(reader: &Reader, text: &str) -> Result<(), TestCaseError> {
    let verdict = std::panic::catch_unwind(|| (reader.parse)(text));
    let verdict = verdict
        .map_err(|_| TestCaseError::fail(format!("{} reader panicked on {text:?}", reader.name)))?;
    match verdict {
        Ok(rows) => {
            let mut prev = f64::NEG_INFINITY;
            for row in &rows {
                prop_assert!(
                    row.iter().all(|v| v.is_finite()),
                    "{}: accepted a non-finite value in {row:?} of {text:?}",
                    reader.name
                );
                prop_assert!(
                    row[0] > prev,
                    "{}: times not increasing in {text:?}",
                    reader.name
                );
                prev = row[0];
            }
        }
        Err(message) => prop_assert!(
            message.contains(ORIGIN),
            "{}: the message does not name the file: {message}",
            reader.name
        ),
    }
    Ok(())
}

/// A cell: mostly a plausible number, sometimes an odd token.
fn cell() -> impl Strategy<Value = String> {
    prop_oneof![
        6 => (-10.0f64..10.0).prop_map(|x| format!("{x}")),
        1 => odd_value(),
        1 => "[ -~]{0,6}",
    ]
}

/// CSV text with the reader's columns (shuffled, perhaps with an extra one or one missing),
/// rows of cells with times mostly increasing, CRLF or LF, perhaps a BOM, perhaps cut.
fn rows_text(header: &'static [&'static str]) -> impl Strategy<Value = String> {
    let cols = Just(header.to_vec()).prop_shuffle();
    (
        cols,
        any::<bool>(),
        0..3u8,
        proptest::collection::vec(proptest::collection::vec(cell(), 0..18), 0..12),
        prop_oneof![1 => Just(";"), 8 => Just(",")],
        any::<bool>(),
        any::<bool>(),
        proptest::option::of(0.0f64..1.0),
    )
        .prop_map(|(mut cols, extra, drop, rows, sep, crlf, bom, cut)| {
            if extra {
                cols.insert(cols.len() / 2, "extra");
            }
            if drop == 1 && cols.len() > 1 {
                cols.pop();
            }
            let nl = if crlf { "\r\n" } else { "\n" };
            let mut text = String::new();
            if bom {
                text.push('\u{feff}');
            }
            text.push_str(&cols.join(sep));
            for (k, mut row) in rows.into_iter().enumerate() {
                text.push_str(nl);
                // The time column counts up unless the row's own cell is kept (1 in 4).
                if let Some(i) = cols.iter().position(|c| *c == "t") {
                    if k % 4 != 3 && i < row.len() {
                        row[i] = format!("{}", k as f64 * 1e-3);
                    }
                }
                text.push_str(&row.join(sep));
            }
            if let Some(f) = cut {
                let mut at = (f * text.len() as f64) as usize;
                while !text.is_char_boundary(at) {
                    at -= 1;
                }
                text.truncate(at);
            }
            text
        })
}

proptest! {
    #![proptest_config(config(400))]

    #[test]
    fn csv_readers_refuse_random_bytes_cleanly(bytes in proptest::collection::vec(any::<u8>(), 0..300)) {
        // The files are read as UTF-8 text; invalid sequences become U+FFFD as in a lossy read.
        let text = String::from_utf8_lossy(&bytes);
        for reader in READERS {
            check(reader, &text)?;
        }
    }

    #[test]
    fn csv_readers_take_random_rows_cleanly(
        text in (0..READERS.len()).prop_flat_map(|i| rows_text(READERS[i].header)),
    ) {
        // The text is built for one reader; every reader judges it.
        for reader in READERS {
            check(reader, &text)?;
        }
    }
}

/// Valid variants keep working: a BOM, CRLF, extra and reordered columns.
#[test]
fn valid_variants_are_read() {
    let cases = [
        "t,tau1,tau2\n0,1,2\n0.5,3,4\n",
        "\u{feff}t,tau1,tau2\r\n0,1,2\r\n0.5,3,4\r\n",
        "tau2,extra,t,tau1\n2,x,0,1\n4,y,0.5,3\n",
    ];
    for text in cases {
        let rows = torque(text).unwrap_or_else(|e| panic!("{text:?}: {e}"));
        assert_eq!(rows, [vec![0.0, 1.0, 2.0], vec![0.5, 3.0, 4.0]], "{text:?}");
    }
}
