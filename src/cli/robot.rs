//! `flexslew robot export-default | check FILE [--json]`: the robot file format.
//!
//! `check --json` prints one object: `ok`, `file`, `name`, `segments`, `links`, `brackets`,
//! `elbow` (index of the first outboard segment, as `Robot::elbow`), `elements`, `nodes`
//! (1 + Σ elements + 1), `elbow_nodes` ([j, j+1]), `length`, `inboard_length`,
//! `outboard_length` (m), `total_mass` (kg, segments and point masses), `torque_max`
//! ([hub, elbow], N·m), `planning_torque` (τ_max × planning_fraction, N·m), `motors` (each
//! `torque_max`, `rotor_inertia`, `friction`, `planning_fraction`), `truth` (the `[truth]`
//! fields), `maneuver`, `dynamic_check` (`frequencies_hz`,
//! `design_steps`, `testbed_periods`: see `flexslew::robot::sanity`). On an invalid file,
//! or one that fails the dynamic check, it prints `{"ok": false, "error": "..."}` and exits
//! non-zero.

use super::common::{load_robot, print_json};
use flexslew::robot::file::DEFAULT_ROBOT_TOML;
use serde_json::json;
use std::path::PathBuf;

#[derive(clap::Subcommand)]
pub enum Command {
    /// Print the embedded default robot's file (commented: the documentation by example).
    ExportDefault,
    /// Validate a robot file and summarize it.
    Check {
        /// The robot file (TOML).
        file: PathBuf,
        /// Print one JSON object on stdout.
        #[arg(long)]
        json: bool,
    },
}

pub fn run(c: Command) -> anyhow::Result<()> {
    match c {
        Command::ExportDefault => {
            print!("{DEFAULT_ROBOT_TOML}");
            Ok(())
        }
        Command::Check { file, json } => check(&file, json),
    }
}

fn check(file: &std::path::Path, json: bool) -> anyhow::Result<()> {
    let checked = load_robot(Some(file)).and_then(|r| {
        let d = r
            .dynamic_check()
            .map_err(|e| anyhow::anyhow!("{}: {e}", file.display()))?;
        Ok((r, d))
    });
    let (robot, dynamic) = match checked {
        Ok(r) => r,
        Err(e) => {
            if json {
                print_json(&json!({ "ok": false, "error": format!("{e:#}") }))?;
            }
            return Err(e);
        }
    };
    let s = robot.summary();
    let motor = |j: usize| {
        let m = &robot.motors[j];
        json!({
            "torque_max": m.torque_max,
            "rotor_inertia": m.rotor_inertia,
            "friction": m.friction,
            "planning_fraction": m.planning_fraction,
        })
    };
    let tr = &robot.truth;
    let truth = json!({
        "elements_per_link": tr.elements_per_link,
        "damping": tr.damping,
        "substeps": tr.substeps,
        "coulomb_friction": tr.coulomb_friction,
        "static_friction": tr.static_friction,
        "amplifier_saturation": tr.amplifier_saturation,
        "link_ei_factor": tr.link_ei_factor,
        "tip_mass_factor": tr.tip_mass_factor,
    });
    if json {
        let m = &robot.maneuver;
        return print_json(&json!({
            "ok": true,
            "file": file.display().to_string(),
            "name": s.name,
            "segments": s.segments,
            "links": s.links,
            "brackets": s.brackets,
            "elbow": robot.elbow,
            "elements": s.elements,
            "nodes": s.nodes,
            "elbow_nodes": s.elbow_nodes,
            "length": s.length,
            "inboard_length": s.inboard_length,
            "outboard_length": s.outboard_length,
            "total_mass": s.total_mass,
            "torque_max": s.torque_max,
            "planning_torque": s.planning_torque,
            "motors": [motor(0), motor(1)],
            "truth": truth,
            "maneuver": {
                "start": m.start,
                "end": m.end,
                "elbow": branch(m.elbow),
            },
            "dynamic_check": dynamic,
        }));
    }
    let names: Vec<&str> = robot.segments.iter().map(|x| x.name.as_str()).collect();
    println!("{}: OK, {}", file.display(), s.name);
    println!(
        "  segments      {} ({} links, {} brackets): {} | elbow | {}",
        s.segments,
        s.links,
        s.brackets,
        names[..robot.elbow].join(", "),
        names[robot.elbow..].join(", ")
    );
    println!(
        "  nodes         {} ({} elements; elbow nodes {} and {})",
        s.nodes, s.elements, s.elbow_nodes[0], s.elbow_nodes[1]
    );
    println!(
        "  length        {:.4} m (hub to elbow {:.4} m, elbow to tip {:.4} m)",
        s.length, s.inboard_length, s.outboard_length
    );
    println!("  total mass    {:.4} kg", s.total_mass);
    println!(
        "  torque limits hub {} N·m, elbow {} N·m",
        s.torque_max[0], s.torque_max[1]
    );
    println!(
        "  planning at   hub {} N·m, elbow {} N·m (torque_max × planning_fraction)",
        s.planning_torque[0], s.planning_torque[1]
    );
    println!(
        "  truth model   friction Coulomb {:?} / static {:?} N·m; EI × {:?}; tip mass × {}; \
         amplifiers {}",
        tr.coulomb_friction,
        tr.static_friction,
        tr.link_ei_factor,
        tr.tip_mass_factor,
        if tr.amplifier_saturation {
            "saturate at ±torque_max"
        } else {
            "without limit (diagnostic)"
        }
    );
    let m = &robot.maneuver;
    println!(
        "  maneuver      tip ({}, {}) m to ({}, {}) m, elbow {}",
        m.start[0],
        m.start[1],
        m.end[0],
        m.end[1],
        branch(m.elbow)
    );
    let f: Vec<String> = dynamic
        .frequencies_hz
        .iter()
        .map(|f| format!("{f:.2}"))
        .collect();
    println!(
        "  dynamic check modes {} Hz (hub, elbow free); {} steps under ±τ_max; {} testbed periods",
        f.join(", "),
        dynamic.design_steps,
        dynamic.testbed_periods
    );
    Ok(())
}

fn branch(b: flexslew::robot::ElbowBranch) -> &'static str {
    match b {
        flexslew::robot::ElbowBranch::Positive => "positive",
        flexslew::robot::ElbowBranch::Negative => "negative",
    }
}
