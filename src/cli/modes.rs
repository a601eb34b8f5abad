//! `flexslew modes`: linearized natural frequencies and mode shapes.

use super::common::{load_robot, print_json};
use clap::ValueEnum;
use flexslew::dynamics::{modes, ElbowJoint, HubBoundary};
use flexslew::fem::FeModel;
use serde_json::json;

#[derive(Clone, Copy, ValueEnum)]
pub enum Hub {
    Clamped,
    Free,
}

#[derive(Clone, Copy, ValueEnum)]
pub enum Elbow {
    Locked,
    Free,
}

#[derive(clap::Args)]
pub struct Args {
    /// Robot file (TOML); default: the embedded Sandia arm.
    #[arg(long)]
    pub robot: Option<std::path::PathBuf>,
    /// Elbow angle of the undeformed configuration, degrees.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub elbow_deg: f64,
    /// Hub boundary condition.
    #[arg(long, value_enum, default_value_t = Hub::Clamped)]
    pub hub: Hub,
    /// Elbow joint condition.
    #[arg(long, value_enum, default_value_t = Elbow::Locked)]
    pub elbow: Elbow,
    /// Number of modes to report.
    #[arg(long, default_value_t = 6, value_parser = parse_count, allow_hyphen_values = true)]
    pub count: usize,
    /// Print one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
}

/// A number of modes: an integer of at least 1.
fn parse_count(s: &str) -> Result<usize, String> {
    match s.trim().parse::<i64>() {
        Ok(n) if n >= 1 => Ok(n as usize),
        _ => Err("accepted: an integer of at least 1".into()),
    }
}

pub fn run(args: Args) -> anyhow::Result<()> {
    flexslew::io::check_range("--elbow-deg", args.elbow_deg, -360.0, 360.0, "degrees")?;
    let robot = load_robot(args.robot.as_deref())?;
    let model = FeModel::new(&robot);
    let hub = match args.hub {
        Hub::Clamped => HubBoundary::Clamped,
        Hub::Free => HubBoundary::Free,
    };
    let elbow = match args.elbow {
        Elbow::Locked => ElbowJoint::Locked,
        Elbow::Free => ElbowJoint::Free,
    };
    let m = modes(&model, args.elbow_deg.to_radians(), hub, elbow)?;
    let count = args.count.min(m.frequencies_hz.len());
    if args.json {
        let shapes: Vec<Vec<f64>> = (0..count)
            .map(|c| m.shapes.column(c).iter().copied().collect())
            .collect();
        return print_json(&json!({
            "robot": robot.name,
            "elbow_deg": args.elbow_deg,
            "hub": if hub == HubBoundary::Clamped { "clamped" } else { "free" },
            "elbow": if elbow == ElbowJoint::Locked { "locked" } else { "free" },
            "nodes": model.n,
            "node_s": model.node_s,
            "frequencies_hz": &m.frequencies_hz[..count],
            "shapes": shapes,
        }));
    }
    println!(
        "{}: {} nodes, {:.3} m; hub {}, elbow {} at {:.1}°",
        robot.name,
        model.n,
        robot.length(),
        if hub == HubBoundary::Clamped {
            "clamped"
        } else {
            "free"
        },
        if elbow == ElbowJoint::Locked {
            "locked"
        } else {
            "free"
        },
        args.elbow_deg
    );
    println!("{:>5}  {:>12}  {:>12}", "mode", "frequency Hz", "tip angle");
    for c in 0..count {
        let kind = if m.frequencies_hz[c] < 1e-3 {
            "  (rigid)"
        } else {
            ""
        };
        println!(
            "{:>5}  {:>12.4}  {:>12.4}{kind}",
            c + 1,
            m.frequencies_hz[c],
            m.shapes[(model.n - 1, c)]
        );
    }
    Ok(())
}
