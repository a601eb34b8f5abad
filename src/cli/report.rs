//! `flexslew report`: figures and a self-contained `report.html` from an output folder.

use super::common::{load_robot, print_json};
use anyhow::Context;
use flexslew::report::{summary_table, write_report, Loaded, ReportSettings, RunData};
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// Output folder to read (as written by `flexslew run`).
    #[arg(long, default_value = "flexslew-out")]
    pub from: PathBuf,
    /// Where to write report.html and figures/ (default: the --from folder).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Robot file (TOML) of the run, for the robot table; default: DIR/robot.toml if
    /// present, else the embedded Sandia arm.
    #[arg(long)]
    pub robot: Option<PathBuf>,
    /// Skip the PNG files (SVG only).
    #[arg(long)]
    pub no_png: bool,
    /// Initial bending magnification of the animation.
    #[arg(long, default_value_t = ReportSettings::default().deformation_factor, allow_negative_numbers = true)]
    pub deformation_factor: f64,
    /// Print one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let flag = if args.out.is_some() {
        "--out"
    } else {
        "--from"
    };
    super::common::check_out_dir(Some(args.out.as_ref().unwrap_or(&args.from)), flag)?;
    anyhow::ensure!(
        args.from.is_dir(),
        "--from {}: not a folder (expected an output folder of `flexslew run`)",
        args.from.display()
    );
    anyhow::ensure!(
        args.deformation_factor.is_finite()
            && args.deformation_factor > 0.0
            && args.deformation_factor <= 1e6,
        "--deformation-factor {}: accepted more than 0 and at most 1e6",
        flexslew::io::fmt_num(args.deformation_factor)
    );
    let in_folder = args.from.join("robot.toml");
    let robot_path = args
        .robot
        .clone()
        .or_else(|| in_folder.is_file().then_some(in_folder));
    let robot = match &robot_path {
        Some(p) => Some(load_robot(Some(p))?),
        None => None,
    };
    let settings = ReportSettings {
        out_dir: args.out.clone(),
        png: !args.no_png,
        deformation_factor: args.deformation_factor,
        robot,
        command_line: Some(super::common::command_line()),
        ..ReportSettings::default()
    };
    let outcome = write_report(&args.from, &settings)
        .with_context(|| format!("writing the report of {}", args.from.display()))?;
    let data = RunData::load(&args.from)?;
    let summary = match &data.summary {
        Loaded::Ok(s) => s.clone(),
        _ => Default::default(),
    };
    if args.json {
        print_json(&serde_json::json!({
            "html": outcome.html,
            "figures": outcome.figures,
            "animations": outcome.animations,
            "notes": outcome.notes,
            "summary": summary,
        }))?;
    } else {
        print!("{}", summary_table(&summary));
        let drawn = outcome.figures.iter().filter(|f| f.note.is_none()).count();
        println!();
        println!(
            "report: {} ({drawn} of {} figures, {} animations)",
            outcome.html.display(),
            outcome.figures.len(),
            outcome.animations.len()
        );
        for n in &outcome.notes {
            println!("  note: {n}");
        }
    }
    Ok(())
}
