//! Robot files: the embedded default against the Sandia arm built in code, the defaults of the
//! optional sections, and a clear error (field, line, accepted range) for each class of
//! bad input, never a panic.

use flexslew::robot::file::DEFAULT_ROBOT_TOML;
use flexslew::robot::*;
use flexslew::Robot;
use proptest::prelude::*;

/// The Sandia arm built in code (paper values and assumptions), independently of the file.
fn sandia_in_code() -> Robot {
    let bracket = |name: &str, mass_per_length: f64| Segment {
        kind: SegmentKind::Bracket,
        name: name.into(),
        length: 0.04,
        ei: 1.0e4,
        mass_per_length,
        elements: 1,
    };
    let link = |name: &str, length: f64, ei: f64| Segment {
        kind: SegmentKind::Link,
        name: name.into(),
        length,
        ei,
        mass_per_length: 1.96,
        elements: 3,
    };
    Robot {
        name: "Sandia two-link flexible arm".into(),
        segments: vec![
            bracket("hub bracket", 5.0),
            link("link 1", 0.489, 47.94),
            bracket("elbow inboard bracket", 7.5),
            bracket("elbow outboard bracket", 5.0),
            link("link 2", 0.463, 3.564),
        ],
        elbow: 3,
        point_masses: vec![
            PointMass {
                at: Place::ElbowInboard,
                mass: 1.0,
            },
            PointMass {
                at: Place::Tip,
                mass: 0.1,
            },
        ],
        rotary_inertias: vec![
            RotaryInertia {
                at: Place::Hub,
                inertia: 0.01,
            },
            RotaryInertia {
                at: Place::ElbowInboard,
                inertia: 0.001,
            },
            RotaryInertia {
                at: Place::ElbowOutboard,
                inertia: 0.0005,
            },
        ],
        damping: 0.0,
        motors: [
            Motor {
                torque_max: 7.0,
                rotor_inertia: 0.003,
                friction: 0.05,
                planning_fraction: 0.9,
            },
            Motor {
                torque_max: 2.25,
                rotor_inertia: 0.0005,
                friction: 0.02,
                planning_fraction: 0.9,
            },
        ],
        servos: [
            Servo {
                kp: 300.0,
                kd: 27.0,
            },
            Servo { kp: 27.0, kd: 2.4 },
        ],
        sensors: Sensors {
            sample_rate_hz: 1000.0,
            encoder_counts_per_rev: 4096,
            tach_bits: 12,
            tach_range: 10.0,
            tach_noise_std: 0.002,
            tach_filter_hz: 100.0,
        },
        truth: TruthModel {
            elements_per_link: 8,
            damping: 0.002,
            substeps: 4,
            coulomb_friction: [0.15, 0.02],
            static_friction: [0.20, 0.03],
            amplifier_saturation: true,
            link_ei_factor: [0.97, 1.04],
            tip_mass_factor: 1.1,
        },
        maneuver: Maneuver {
            start: [0.8, -0.5],
            end: [0.8, 0.5],
            elbow: ElbowBranch::Positive,
        },
    }
}

#[test]
fn default_file_parses_to_sandia() {
    let parsed = Robot::from_toml_str(DEFAULT_ROBOT_TOML, "default.toml").unwrap();
    assert_eq!(parsed, Robot::sandia());
}

#[test]
fn sandia_matches_the_arm_built_in_code() {
    let r = Robot::sandia();
    let mut expected = sandia_in_code();
    // EI from E h t³ / 12 against 4 printed digits (47.94 and 3.564 N·m²).
    for (i, printed) in [(1, 47.94), (4, 3.564)] {
        let ei = r.segments[i].ei;
        assert!(
            ((ei - printed) / printed).abs() < 1.1e-4,
            "EI of {}: {ei} vs {printed}",
            r.segments[i].name
        );
        expected.segments[i].ei = ei;
    }
    assert_eq!(r, expected);
    assert!((r.length() - 1.072).abs() < 1e-12, "length {}", r.length());
    assert!((r.inboard_length() - 0.569).abs() < 1e-12);
    assert!((r.outboard_length() - 0.503).abs() < 1e-12);
    assert_eq!(r.elbow, 3);
    let s = r.summary();
    assert_eq!(s.nodes, 11);
    assert_eq!(s.elbow_nodes, [5, 6]);
    // 0.2 + 0.489·1.96 + 0.3 + 0.2 + 0.463·1.96 kg of segments, 1.1 kg of point masses.
    assert!(
        (s.total_mass - 3.66592).abs() < 1e-12,
        "mass {}",
        s.total_mass
    );
}

/// Every optional part left out of the file takes the value the default file states:
/// the defaults of `robot::defaults` agree with the commented default file.
#[test]
fn optional_sections_default_to_the_documented_values() {
    let mut text = String::new();
    let mut skipping = false;
    for line in DEFAULT_ROBOT_TOML.lines() {
        let t = line.trim_start();
        if t.starts_with('[') {
            skipping = ["[servo", "[sensors]", "[truth]", "[maneuver]"]
                .iter()
                .any(|p| t.starts_with(p));
        }
        let optional_key = [
            "design_damping",
            "rotor_inertia =",
            "friction =",
            "planning_fraction =",
        ]
        .iter()
        .any(|k| t.starts_with(k));
        if !skipping && !optional_key {
            text.push_str(line);
            text.push('\n');
        }
    }
    assert!(!text.contains("[sensors]") && !text.contains("rotor_inertia ="));
    let r = Robot::from_toml_str(&text, "minimal.toml").unwrap();
    assert_eq!(r, Robot::sandia());
    assert_eq!(r.sensors, Sensors::default());
    assert_eq!(r.truth, TruthModel::default());
    assert_eq!(r.maneuver, Maneuver::default());
}

#[test]
fn ei_given_directly_equals_plate_ei() {
    let ei = Robot::sandia().segments[1].ei;
    let text = DEFAULT_ROBOT_TOML.replacen(
        "youngs_modulus = 70e9    # paper, Table 1 (aluminium)\nheight = 0.0762",
        &format!("ei = {ei:?}\n#"),
        1,
    );
    assert_ne!(text, DEFAULT_ROBOT_TOML);
    let text = text.replacen("thickness = 0.00476", "#", 1);
    let r = Robot::from_toml_str(&text, "t.toml").unwrap();
    assert_eq!(r, Robot::sandia());
}

#[test]
fn arc_length_places_and_negative_branch() {
    let text = DEFAULT_ROBOT_TOML
        .replacen("at = \"tip\"", "at = 1.072", 1)
        .replacen("at = \"hub\"", "at = 0", 1)
        .replace("elbow = \"positive\"", "elbow = \"negative\"");
    let r = Robot::from_toml_str(&text, "t.toml").unwrap();
    assert_eq!(r.point_masses[1].at, Place::ArcLength(1.072));
    assert_eq!(r.rotary_inertias[0].at, Place::ArcLength(0.0));
    assert_eq!(r.maneuver.elbow, ElbowBranch::Negative);
}

/// Replace the first `from` in the default file by `to`; the 1-based line where it was.
fn mutate(from: &str, to: &str) -> (String, usize) {
    let pos = DEFAULT_ROBOT_TOML
        .find(from)
        .unwrap_or_else(|| panic!("`{from}` not in the default file"));
    let line = 1 + DEFAULT_ROBOT_TOML[..pos].matches('\n').count();
    (DEFAULT_ROBOT_TOML.replacen(from, to, 1), line)
}

/// The file must be refused with this field, on this line, saying this.
#[track_caller]
fn refused(text: &str, field: &str, line: Option<usize>, says: &[&str]) -> RobotFileError {
    let e = Robot::from_toml_str(text, "arm.toml").expect_err("accepted a bad file");
    let shown = e.to_string();
    assert_eq!(e.field, field, "field of: {shown}");
    if line.is_some() {
        assert_eq!(e.line, line, "line of: {shown}");
    }
    for s in says {
        assert!(shown.contains(s), "`{shown}` does not say `{s}`");
    }
    assert!(shown.starts_with("arm.toml:"), "{shown}");
    e
}

#[track_caller]
fn refused_mutation(from: &str, to: &str, field: &str, says: &[&str]) {
    let (text, line) = mutate(from, to);
    refused(&text, field, Some(line), says);
}

#[test]
fn non_positive_lengths_masses_stiffness() {
    let pos = ["accepted: a finite number > 0"];
    refused_mutation("length = 0.489", "length = -0.489", "chain[1].length", &pos);
    refused_mutation("length = 0.489", "length = 0", "chain[1].length", &pos);
    refused_mutation("length = 0.04", "length = 0.0", "chain[0].length", &pos);
    refused_mutation(
        "mass_per_length = 1.96",
        "mass_per_length = 0",
        "chain[1].mass_per_length",
        &pos,
    );
    refused_mutation(
        "mass_per_length = 5.0",
        "mass_per_length = -5.0",
        "chain[0].mass_per_length",
        &pos,
    );
    refused_mutation("ei = 1.0e4", "ei = -1.0e4", "chain[0].ei", &["N·m²", "> 0"]);
    refused_mutation("ei = 1.0e4", "ei = 0", "chain[0].ei", &pos);
    refused_mutation(
        "youngs_modulus = 70e9",
        "youngs_modulus = -70e9",
        "chain[1].youngs_modulus",
        &pos,
    );
    refused_mutation("height = 0.0762", "height = 0", "chain[1].height", &pos);
    refused_mutation(
        "thickness = 0.00159",
        "thickness = -1e-3",
        "chain[5].thickness",
        &pos,
    );
    refused_mutation("mass = 1.0", "mass = 0", "point_mass[0].mass", &pos);
    refused_mutation("mass = 0.1", "mass = -0.1", "point_mass[1].mass", &pos);
    refused_mutation(
        "inertia = 0.01",
        "inertia = 0",
        "rotary_inertia[0].inertia",
        &pos,
    );
    refused_mutation(
        "design_damping = 0.0",
        "design_damping = -1",
        "design_damping",
        &["≥ 0"],
    );
}

#[test]
fn nan_and_inf() {
    let pos = ["got NaN", "finite"];
    refused_mutation("length = 0.489", "length = nan", "chain[1].length", &pos);
    refused_mutation(
        "ei = 1.0e4",
        "ei = inf",
        "chain[0].ei",
        &["got inf", "finite"],
    );
    refused_mutation(
        "mass = 1.0",
        "mass = -inf",
        "point_mass[0].mass",
        &["finite"],
    );
    refused_mutation(
        "torque_max = 7.0",
        "torque_max = nan",
        "motor.hub.torque_max",
        &pos,
    );
    refused_mutation("kd = 2.4", "kd = inf", "servo.elbow.kd", &["finite"]);
    refused_mutation("damping = 0.002", "damping = nan", "truth.damping", &pos);
    refused_mutation(
        "tach_range = 10.0",
        "tach_range = inf",
        "sensors.tach_range",
        &["finite"],
    );
    // Magnitudes beyond any arm (which could overflow E h t³ / 12) are refused with the
    // plausibility bound.
    refused_mutation(
        "thickness = 0.00476",
        "thickness = 1e120",
        "chain[1].thickness",
        &["got 1e120", "at most 100 m"],
    );
}

#[test]
fn element_counts() {
    let range = ["accepted: an integer from 1 to 1000"];
    refused_mutation("elements = 3", "elements = 0", "chain[1].elements", &range);
    refused_mutation("elements = 3", "elements = -3", "chain[1].elements", &range);
    refused_mutation(
        "elements = 3",
        "elements = 1001",
        "chain[1].elements",
        &range,
    );
    // Each within the cap, but too many in all.
    let text = DEFAULT_ROBOT_TOML.replace("elements = 3 ", "elements = 600 ");
    refused(
        &text,
        "chain",
        None,
        &["1203 elements in all", "at most 1000"],
    );
    refused_mutation(
        "elements_per_link = 8",
        "elements_per_link = 0",
        "truth.elements_per_link",
        &range,
    );
    refused_mutation(
        "elements_per_link = 8",
        "elements_per_link = 500",
        "truth.elements_per_link",
        &["1003 elements", "at most 1000"],
    );
    refused_mutation("substeps = 4", "substeps = 0", "truth.substeps", &range);
    refused_mutation(
        "substeps = 4",
        "substeps = 100000",
        "truth.substeps",
        &range,
    );
}

const JOINT: &str = "[[chain]]\nkind = \"joint\"           # the elbow: nodes j (inboard) and j+1 (outboard), collocated\nname = \"elbow\"\n";

#[test]
fn the_elbow_joint() {
    assert!(DEFAULT_ROBOT_TOML.contains(JOINT));
    let need = "exactly one entry with kind = \"joint\"";
    let none = DEFAULT_ROBOT_TOML.replace(JOINT, "");
    refused(&none, "chain", None, &["no elbow joint", need]);

    let first_chain = DEFAULT_ROBOT_TOML.find("[[chain]]").unwrap();
    let at_hub = format!("{}{JOINT}\n{}", &none[..first_chain], &none[first_chain..]);
    refused(&at_hub, "chain[0].kind", None, &["at the hub", need]);

    let first_point_mass = none.find("[[point_mass]]").unwrap();
    let at_tip = format!(
        "{}{JOINT}\n{}",
        &none[..first_point_mass],
        &none[first_point_mass..]
    );
    refused(&at_tip, "chain[5].kind", None, &["at the tip", need]);

    let last = DEFAULT_ROBOT_TOML.find("[[point_mass]]").unwrap();
    let two = format!(
        "{}{JOINT}\n{}",
        &DEFAULT_ROBOT_TOML[..last],
        &DEFAULT_ROBOT_TOML[last..]
    );
    refused(&two, "chain[6].kind", None, &["a second joint", need]);

    let (text, line) = mutate("name = \"elbow\"\n", "name = \"elbow\"\nlength = 0.1\n");
    refused(
        &text,
        "chain[3].length",
        Some(line + 1),
        &["a joint has no length"],
    );
    refused_mutation(
        "kind = \"joint\"  ",
        "kind = \"hinge\"  ",
        "chain[3].kind",
        &["\"hinge\"", "\"link\", \"bracket\" or \"joint\""],
    );
}

#[test]
fn places_outside_the_arm() {
    let range = "0 ≤ s ≤ 1.072 m";
    refused_mutation(
        "at = \"tip\"",
        "at = 1.5",
        "point_mass[1].at",
        &["got 1.5 m", range],
    );
    refused_mutation(
        "at = \"hub\"",
        "at = -0.01",
        "rotary_inertia[0].at",
        &[range],
    );
    refused_mutation("at = \"hub\"", "at = nan", "rotary_inertia[0].at", &[range]);
    refused_mutation(
        "at = \"tip\"",
        "at = \"end\"",
        "point_mass[1].at",
        &["\"end\"", "\"elbow_inboard\""],
    );
}

#[test]
fn motors_and_servos() {
    refused_mutation(
        "torque_max = 7.0",
        "torque_max = 0",
        "motor.hub.torque_max",
        &["> 0", "N·m"],
    );
    refused_mutation(
        "torque_max = 2.25",
        "torque_max = -2.25",
        "motor.elbow.torque_max",
        &["> 0"],
    );
    refused_mutation(
        "rotor_inertia = 0.003",
        "rotor_inertia = -1",
        "motor.hub.rotor_inertia",
        &["≥ 0"],
    );
    refused_mutation(
        "friction = 0.02",
        "friction = -0.02",
        "motor.elbow.friction",
        &["≥ 0"],
    );
    refused_mutation(
        "kp = 300.0",
        "kp = -300.0",
        "servo.hub.kp",
        &["> 0", "N·m/rad"],
    );
    refused_mutation("kd = 27.0", "kd = -27.0", "servo.hub.kd", &["> 0"]);
    // Gains of zero are refused: the servo-model inverse (K_D/K_p is its time constant)
    // and the testbed's PD law need both.
    refused_mutation("kp = 27.0", "kp = 0.0", "servo.elbow.kp", &["got 0", "> 0"]);
    refused_mutation("kd = 27.0", "kd = 0", "servo.hub.kd", &["got 0", "> 0"]);
    // A payload of 1e12 kg, a motor of 1e9 N·m: beyond the plausibility bounds.
    refused_mutation(
        "mass = 0.1               # assumed: tip payload",
        "mass = 1e12",
        "point_mass[1].mass",
        &["got 1e12", "at most 10000 kg"],
    );
    refused_mutation(
        "torque_max = 2.25",
        "torque_max = 1e9",
        "motor.elbow.torque_max",
        &["got 1e9", "at most 100000 N·m"],
    );
}

#[test]
fn sensors_out_of_range() {
    refused_mutation(
        "encoder_counts_per_rev = 4096",
        "encoder_counts_per_rev = 1",
        "sensors.encoder_counts_per_rev",
        &["from 2 to"],
    );
    refused_mutation(
        "tach_bits = 12",
        "tach_bits = 0",
        "sensors.tach_bits",
        &["from 1 to 24"],
    );
    refused_mutation(
        "tach_bits = 12",
        "tach_bits = 25",
        "sensors.tach_bits",
        &["from 1 to 24"],
    );
    refused_mutation(
        "sample_rate_hz = 1000.0",
        "sample_rate_hz = 0",
        "sensors.sample_rate_hz",
        &["> 0"],
    );
    refused_mutation(
        "sample_rate_hz = 1000.0",
        "sample_rate_hz = 1e9",
        "sensors.sample_rate_hz",
        &["at most 1e6 Hz"],
    );
    refused_mutation(
        "tach_noise_std = 0.002",
        "tach_noise_std = -0.1",
        "sensors.tach_noise_std",
        &["≥ 0"],
    );
    refused_mutation(
        "tach_filter_hz = 100.0",
        "tach_filter_hz = 400",
        "sensors.tach_filter_hz",
        &["got 400", "sample_rate_hz/π = 318.31 Hz"],
    );
    refused_mutation(
        "tach_filter_hz = 100.0",
        "tach_filter_hz = 0",
        "sensors.tach_filter_hz",
        &["> 0"],
    );
}

#[test]
fn maneuver_points() {
    let two = "[x, y], two finite numbers";
    refused_mutation(
        "start = [0.8, -0.5]",
        "start = [0.8, nan]",
        "maneuver.start",
        &[two],
    );
    refused_mutation(
        "end = [0.8, 0.5]",
        "end = [inf, 0.5]",
        "maneuver.end",
        &[two],
    );
    refused_mutation(
        "end = [0.8, 0.5]",
        "end = [0.8, 0.5, 0.0]",
        "maneuver.end",
        &[two],
    );
    refused_mutation(
        "end = [0.8, 0.5]",
        "end = [2.0, 0.0]",
        "maneuver.end",
        &["2.0000 m from the hub", "between 0.0660 and 1.0720 m"],
    );
    refused_mutation(
        "end = [0.8, 0.5]",
        "end = [0.8, -0.5]",
        "maneuver.end",
        &["equals maneuver.start"],
    );
    refused_mutation(
        "elbow = \"positive\"  ",
        "elbow = \"up\"  ",
        "maneuver.elbow",
        &["\"negative\""],
    );
    let through_hub = DEFAULT_ROBOT_TOML
        .replacen("start = [0.8, -0.5]", "start = [-0.5, 0.01]", 1)
        .replacen("end = [0.8, 0.5]", "end = [0.5, 0.0]", 1);
    refused(
        &through_hub,
        "maneuver",
        None,
        &["passes 0.0050 m from the hub"],
    );
    let (only_start, _) = mutate("end = [0.8, 0.5]", "# end");
    refused(&only_start, "maneuver.end", None, &["missing"]);
}

#[test]
fn missing_fields_and_sections() {
    // A missing field is reported on its table's line.
    let (text, _) = mutate("mass_per_length = 1.96   # paper, Table 1\n", "");
    let e = refused(
        &text,
        "chain[1].mass_per_length",
        None,
        &["missing", "kg/m"],
    );
    let link1 = DEFAULT_ROBOT_TOML.find("name = \"link 1\"").unwrap();
    let header = DEFAULT_ROBOT_TOML[..link1].rfind("[[chain]]").unwrap();
    let header_line = 1 + DEFAULT_ROBOT_TOML[..header].matches('\n').count();
    let line = e.line.expect("a line for a missing field");
    assert!(
        (header_line..header_line + 10).contains(&line),
        "line {line}, table at {header_line}"
    );

    let (text, _) = mutate(
        "elements = 1             # paper: one element per bracket\n",
        "",
    );
    refused(
        &text,
        "chain[0].elements",
        None,
        &["missing", "from 1 to 1000"],
    );
    let (text, _) = mutate("kind = \"bracket\"\n", "");
    refused(&text, "chain[0].kind", None, &["missing"]);
    let (text, _) = mutate("torque_max = 2.25", "");
    refused(&text, "motor.elbow.torque_max", None, &["missing"]);
    let (text, _) = mutate("at = \"tip\"", "");
    refused(&text, "point_mass[1].at", None, &["missing"]);
    let (text, _) = mutate("inertia = 0.01", "");
    refused(&text, "rotary_inertia[0].inertia", None, &["missing"]);

    // Stiffness: neither, both, or an incomplete plate.
    let (text, _) = mutate("ei = 1.0e4", "");
    refused(
        &text,
        "chain[0].ei",
        None,
        &["missing", "youngs_modulus", "E h t³ / 12"],
    );
    refused_mutation(
        "ei = 1.0e4",
        "ei = 1.0e4\nheight = 0.1",
        "chain[0].ei",
        &["not both"],
    );
    let (text, _) = mutate("thickness = 0.00476", "");
    refused(&text, "chain[1].thickness", None, &["missing"]);

    // Whole sections.
    let no_motors = DEFAULT_ROBOT_TOML.replace("[motor.", "[unused.");
    let e = Robot::from_toml_str(&no_motors, "arm.toml").unwrap_err();
    assert!(e.message.contains("unknown field `unused`"), "{e}");
    let cut = DEFAULT_ROBOT_TOML.find("[motor.hub]").unwrap();
    let end = DEFAULT_ROBOT_TOML.find("# PD servo gains").unwrap();
    let no_motors = format!(
        "{}{}",
        &DEFAULT_ROBOT_TOML[..cut],
        &DEFAULT_ROBOT_TOML[end..]
    );
    refused(
        &no_motors,
        "motor",
        None,
        &["missing", "[motor.hub] and [motor.elbow]"],
    );
    let cut = DEFAULT_ROBOT_TOML.find("[motor.elbow]").unwrap();
    let no_elbow = format!(
        "{}{}",
        &DEFAULT_ROBOT_TOML[..cut],
        &DEFAULT_ROBOT_TOML[end..]
    );
    refused(&no_elbow, "motor.elbow", None, &["missing"]);
    refused("name = \"empty\"\n", "chain", None, &["missing"]);
}

#[test]
fn unknown_fields_syntax_and_types() {
    let (text, line) = mutate("length = 0.489", "lenght = 0.489");
    let e = refused(
        &text,
        "",
        Some(line),
        &["unknown field `lenght`", "expected one of", "`length`"],
    );
    assert!(e.to_string().contains("lenght = 0.489"), "{e}");
    let (text, line) = mutate("[truth]", "[truth]\nsub_steps = 3");
    refused(
        &text,
        "",
        Some(line + 1),
        &["unknown field `sub_steps`", "`substeps`"],
    );
    refused_mutation("[sensors]", "[sensor]", "", &["unknown field `sensor`"]);
    refused_mutation("length = 0.489", "length = \"long\"", "", &["invalid type"]);
    refused_mutation("elements = 3", "elements = 3.5", "", &["invalid type"]);
    refused_mutation("length = 0.489", "length = 0.489 0.5", "", &[]);
    let (text, line) = mutate("length = 0.489", "length = 0.489\nlength = 0.5");
    refused(&text, "", Some(line + 1), &["duplicate key"]);
    refused_mutation("name = \"link 1\"", "name = \"link 1", "", &[]);
}

fn mutations() -> impl Strategy<Value = String> {
    let base = DEFAULT_ROBOT_TOML.to_owned();
    let n = base.len();
    let edit = (0..n, 0..40usize, "[ -~\\n]{0,12}");
    proptest::collection::vec(edit, 1..6).prop_map(move |edits| {
        let mut text = base.clone();
        for (at, cut, insert) in edits {
            let mut at = at.min(text.len());
            while !text.is_char_boundary(at) {
                at -= 1;
            }
            let mut end = (at + cut).min(text.len());
            while !text.is_char_boundary(end) {
                end -= 1;
            }
            text.replace_range(at..end, &insert);
        }
        text
    })
}

/// Numbers swapped for extreme or odd ones, in every value position.
fn numeric_mutations() -> impl Strategy<Value = String> {
    let odd = prop_oneof![
        Just("nan".to_owned()),
        Just("-inf".to_owned()),
        Just("0".to_owned()),
        Just("-1".to_owned()),
        Just("1e308".to_owned()),
        Just("9223372036854775807".to_owned()),
        Just("\"x\"".to_owned()),
        Just("[]".to_owned()),
        Just("{}".to_owned()),
        any::<f64>().prop_map(|x| format!("{x:e}")),
        any::<i64>().prop_map(|x| x.to_string()),
    ];
    let lines: Vec<usize> = DEFAULT_ROBOT_TOML
        .lines()
        .enumerate()
        .filter(|(_, l)| l.contains(" = ") && !l.starts_with('#'))
        .map(|(i, _)| i)
        .collect();
    proptest::collection::vec((proptest::sample::select(lines), odd), 1..4).prop_map(|edits| {
        let mut lines: Vec<String> = DEFAULT_ROBOT_TOML.lines().map(str::to_owned).collect();
        for (i, value) in edits {
            let key = lines[i].split(" = ").next().unwrap().to_owned();
            lines[i] = format!("{key} = {value}");
        }
        lines.join("\n")
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(400))]

    #[test]
    fn mutated_files_never_panic(text in mutations()) {
        check_no_panic(&text);
    }

    #[test]
    fn odd_values_never_panic(text in numeric_mutations()) {
        check_no_panic(&text);
    }

    #[test]
    fn garbage_never_panics(text in "\\PC{0,200}") {
        check_no_panic(&text);
    }
}

/// Either a robot that passes the basic invariants, or an error that names a line or field.
fn check_no_panic(text: &str) {
    match Robot::from_toml_str(text, "fuzz.toml") {
        Ok(r) => {
            assert!(r.elbow > 0 && r.elbow < r.segments.len());
            assert!(r
                .segments
                .iter()
                .all(|s| s.length > 0.0 && s.ei.is_finite() && s.ei > 0.0));
            assert!(r.length().is_finite());
        }
        Err(e) => {
            assert!(!e.message.is_empty());
            assert!(e.line.is_some() || !e.field.is_empty(), "{e}");
        }
    }
}

#[test]
fn to_toml_string_reads_back_equal() {
    let sandia = Robot::sandia();
    let text = sandia.to_toml_string();
    assert_eq!(Robot::from_toml_str(&text, "t").unwrap(), sandia);
    assert!(sandia.validate().is_ok());

    let mut other = sandia.remeshed(7);
    other.name = "a \"quoted\" name\twith a tab".into();
    other.point_masses[1].at = Place::ArcLength(0.3);
    other.rotary_inertias[0].inertia = 1.0e-7;
    other.maneuver.elbow = ElbowBranch::Negative;
    other.segments[1].ei = 0.1 + 0.2;
    let back = Robot::from_toml_str(&other.to_toml_string(), "t").unwrap();
    assert_eq!(back, other);
}

#[test]
fn validate_refuses_bad_robots_built_in_code() {
    let mut r = Robot::sandia();
    r.segments[4].length = f64::NAN;
    let e = r.validate().unwrap_err();
    // chain[5]: the joint is an entry of the chain.
    assert_eq!((e.field.as_str(), e.line), ("chain[5].length", None), "{e}");

    let mut r = Robot::sandia();
    r.elbow = 0;
    assert!(r.validate().unwrap_err().message.contains("at the hub"));
    r.elbow = r.segments.len();
    assert!(r.validate().unwrap_err().message.contains("at the tip"));

    let mut r = Robot::sandia();
    r.motors[1].torque_max = 0.0;
    assert_eq!(r.validate().unwrap_err().field, "motor.elbow.torque_max");
}

/// Every number in the default file says where it comes from: the paper or an assumption.
#[test]
fn every_default_value_names_its_source() {
    let mut checked = 0;
    for (i, line) in DEFAULT_ROBOT_TOML.lines().enumerate() {
        let Some((_, value)) = line.split_once(" = ") else {
            continue;
        };
        let numeric = value.starts_with(|c: char| c.is_ascii_digit() || c == '-' || c == '[');
        if line.starts_with('#') || !numeric {
            continue;
        }
        let comment = line.split_once('#').map_or("", |(_, c)| c);
        assert!(
            comment.contains("paper") || comment.contains("assumed"),
            "line {}: `{line}` does not say whether it is from the paper or assumed",
            i + 1
        );
        checked += 1;
    }
    assert_eq!(checked, 57, "numeric lines in the default file");
}

/// The truth model's imperfections and the planning fraction: named errors with the
/// accepted range, and the values that switch each imperfection off.
#[test]
fn truth_imperfections_and_planning_fraction() {
    let fraction = ["accepted: a fraction in (0, 1]"];
    let from = "planning_fraction = 0.9 # assumed: 10 %";
    for bad in ["0.0", "-0.5", "1.5", "nan"] {
        refused_mutation(
            from,
            &format!("planning_fraction = {bad} #"),
            "motor.hub.planning_fraction",
            &fraction,
        );
    }
    let text = DEFAULT_ROBOT_TOML.replace("planning_fraction = 0.9", "planning_fraction = 1.0");
    let r = Robot::from_toml_str(&text, "t.toml").unwrap();
    assert_eq!(r.motors[1].planning_fraction, 1.0);
    assert_eq!(r.motors[0].planning_torque(), 7.0);
    assert!((Robot::sandia().motors[1].planning_torque() - 0.9 * 2.25).abs() < 1e-12);

    let cf = "coulomb_friction = [0.15, 0.02]";
    refused_mutation(
        cf,
        "coulomb_friction = [0.15]",
        "truth.coulomb_friction",
        &["got 1 values", "two numbers [hub, elbow]"],
    );
    refused_mutation(
        cf,
        "coulomb_friction = [-0.1, 0.02]",
        "truth.coulomb_friction[0]",
        &["got -0.1", "from 0 to 100000 N·m"],
    );
    refused_mutation(
        cf,
        "coulomb_friction = [0.15, nan]",
        "truth.coulomb_friction[1]",
        &["got NaN"],
    );
    refused_mutation(
        "static_friction = [0.20, 0.03]",
        "static_friction = [0.20, 0.01]",
        "truth.static_friction[1]",
        &["below the Coulomb friction 0.02 N·m of the elbow joint"],
    );
    refused_mutation(
        "link_ei_factor = [0.97, 1.04]",
        "link_ei_factor = [0.0, 1.04]",
        "truth.link_ei_factor[0]",
        &["from 0.1 to 10", "[inboard, outboard]"],
    );
    refused_mutation(
        "tip_mass_factor = 1.1",
        "tip_mass_factor = -1",
        "truth.tip_mass_factor",
        &["from 0 to 10"],
    );
    refused_mutation(
        "amplifier_saturation = true",
        "amplifier_saturation = 1",
        "",
        &["bool"],
    );
    // Every imperfection switched off by its neutral value gives the ideal truth model.
    let off = DEFAULT_ROBOT_TOML
        .replace(cf, "coulomb_friction = [0, 0]")
        .replace("static_friction = [0.20, 0.03]", "static_friction = [0, 0]")
        .replace("link_ei_factor = [0.97, 1.04]", "link_ei_factor = [1, 1]")
        .replace("tip_mass_factor = 1.1", "tip_mass_factor = 1");
    let r = Robot::from_toml_str(&off, "off.toml").unwrap();
    assert_eq!(r.truth, TruthModel::ideal());
    assert!(!r.truth.has_joint_friction() && Robot::sandia().truth.has_joint_friction());
    // And both survive the round trip through a written file.
    let mut odd = r.clone();
    odd.truth.amplifier_saturation = false;
    odd.motors[0].planning_fraction = 0.85;
    assert_eq!(
        Robot::from_toml_str(&odd.to_toml_string(), "w.toml").unwrap(),
        odd
    );
}
