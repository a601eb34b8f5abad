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
    /// Also make this folder the README's recorded run: write docs/recorded-run.json beside
    /// the given README (its `summary.json` and the optimizer's figures), regenerate the
    /// README's results block from it and copy the README's figures into docs/figures/.
    #[arg(long, value_name = "README")]
    pub readme: Option<PathBuf>,
}

/// The figures the README shows, copied into docs/figures/.
const README_FIGURES: [&str; 3] = [
    "fig07_tip_deviation",
    "fig03_hub_torque",
    "fig06_elbow_angle",
];

/// `--readme`: the recorded-run file, the README's block and its figures from `from`.
fn update_readme(
    from: &std::path::Path,
    readme: &std::path::Path,
    figures: &std::path::Path,
) -> anyhow::Result<()> {
    use flexslew::report::readme;
    let text = std::fs::read_to_string(readme)
        .with_context(|| format!("--readme {}: cannot read it", readme.display()))?;
    let rec = readme::recorded_run(from).map_err(anyhow::Error::msg)?;
    let new = readme::splice(&text, &readme::results_markdown(&rec))
        .map_err(|e| anyhow::anyhow!("--readme {}: {e}", readme.display()))?;
    let docs = readme
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(std::path::Path::new("."))
        .join("docs");
    std::fs::create_dir_all(docs.join("figures"))
        .with_context(|| format!("cannot create {}", docs.display()))?;
    let rec_path = docs.join("recorded-run.json");
    let mut rec_text = serde_json::to_string_pretty(&rec)?;
    rec_text.push('\n');
    flexslew::io::write_atomic(&rec_path, rec_text.as_bytes())
        .with_context(|| format!("cannot write {}", rec_path.display()))?;
    for name in README_FIGURES {
        let src = figures.join(format!("{name}.png"));
        let dst = docs.join("figures").join(format!("{name}.png"));
        std::fs::copy(&src, &dst)
            .with_context(|| format!("cannot copy {} to {}", src.display(), dst.display()))?;
    }
    flexslew::io::write_atomic(readme, new.as_bytes())
        .with_context(|| format!("cannot write {}", readme.display()))?;
    Ok(())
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
    if let Some(readme) = &args.readme {
        let figures = args.out.as_ref().unwrap_or(&args.from).join("figures");
        update_readme(&args.from, readme, &figures)?;
    }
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
