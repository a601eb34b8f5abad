//! `flexslew optimize`: the minimum-time straight-line trajectory (Eq. 2, 3) of the robot's
//! maneuver. Writes `trajectory.csv` (1 kHz), `optimize.json` (summary) and `decision.json`
//! (t_f and the α knots) into `--out`; prints the summary with `--json`. `--warm-start`
//! starts from an earlier `decision.json` instead of the continuation. The exit status is
//! non-zero when the result violates a constraint; a feasible result that did not pass the
//! optimality test is written, reported as NOT converged (`"converged": false`), and exits 0.

use super::common::{load_robot, print_json};
use super::optimize_summary as summary;
use anyhow::Context;
use flexslew::plan::{
    optimize, optimize_from, Interpolation, OptimizeSettings, PathTolerance, Phase, Progress,
    RestCondition,
};
use std::io::IsTerminal;
use std::path::Path;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// Robot file (TOML); default: the embedded Sandia arm.
    #[arg(long)]
    pub robot: Option<PathBuf>,
    /// Knots per joint, ends included.
    #[arg(long, default_value_t = OptimizeSettings::default().knots)]
    pub knots: usize,
    /// Newmark steps over [0, t_f] of the first level (when not given, raised to 10 per
    /// knot interval if that is more; given, used as it is) [default: 200].
    #[arg(long)]
    pub steps: Option<usize>,
    /// Rest condition at t_f: modal, joints (the paper's Eq. 3) or exact.
    #[arg(long, default_value = OptimizeSettings::default().rest.name())]
    pub rest: RestCondition,
    /// Modal rest: flexible modes below this frequency are brought to rest, Hz [default:
    /// 25, raised to the modes the replay shows ringing]. Given, it is kept as it is.
    #[arg(long)]
    pub cutoff_hz: Option<f64>,
    /// Modal rest without the joint-rate rows q̇_1 = q̇_2 = 0 (the modal rows alone;
    /// the joints may then still turn at t_f).
    #[arg(long)]
    pub no_joint_rates: bool,
    /// Solves at most: the first, then re-solves while the replay in continuous time does
    /// not hold (1: judge the first optimum only).
    #[arg(long, default_value_t = OptimizeSettings::default().refine.max_levels)]
    pub max_levels: usize,
    /// SQP iterations allowed.
    #[arg(long, default_value_t = OptimizeSettings::default().sqp.max_iterations)]
    pub sqp_iterations: usize,
    /// Path tolerance as the RMS tip distance from the line, mm.
    #[arg(long, help = path_rms_help())]
    pub path_rms_mm: Option<f64>,
    /// Interpolation of α between knots: linear or cubic.
    #[arg(long, value_parser = parse_interpolation,
          default_value = interpolation_name(OptimizeSettings::default().interpolation))]
    pub interpolation: Interpolation,
    /// Start from this decision.json (an earlier result's decision vector `x`, same knot
    /// count) instead of the continuation from the rigid-arm guess.
    #[arg(long)]
    pub warm_start: Option<PathBuf>,
    /// Output folder for trajectory.csv, optimize.json and decision.json.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print the summary as one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
    /// Print the solvers' iteration tables (with a legend of their columns) on stderr.
    #[arg(short, long)]
    pub verbose: bool,
}

/// The decision vector `x` of a decision.json.
fn read_decision(path: &Path) -> anyhow::Result<Vec<f64>> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read warm start {}", path.display()))?;
    let value: serde_json::Value = serde_json::from_str(&text)
        .with_context(|| format!("warm start {}: not valid JSON", path.display()))?;
    let x = value.get("x").and_then(|x| x.as_array()).with_context(|| {
        format!(
            "warm start {}: no array `x` (the decision vector of a decision.json)",
            path.display()
        )
    })?;
    let x: Vec<f64> = x
        .iter()
        .enumerate()
        .map(|(i, v)| {
            v.as_f64().with_context(|| {
                format!(
                    "warm start {}: x[{i}] = {v} is not a number",
                    path.display()
                )
            })
        })
        .collect::<anyhow::Result<_>>()?;
    // The file's t_f is the final time x[0]: a positive, finite time that agrees with it
    // (the bounds on t_f are checked against the robot's maneuver by the solve).
    if let Some(t) = value.get("t_f") {
        let t_f = t.as_f64().filter(|v| v.is_finite() && *v > 0.0);
        let Some(t_f) = t_f else {
            anyhow::bail!(
                "warm start {}: t_f = {t} is not a positive, finite time in s",
                path.display()
            );
        };
        if let Some(&x0) = x.first() {
            anyhow::ensure!(
                (t_f - x0).abs() <= 1e-9 * t_f,
                "warm start {}: t_f = {t_f} s disagrees with x[0] = {x0} s (x[0] is the final time)",
                path.display()
            );
        }
    }
    Ok(x)
}

/// `--path-rms-mm`'s help, with the default tolerance.
fn path_rms_help() -> String {
    let default = match OptimizeSettings::default().path {
        PathTolerance::Rms(m) => format!("{} mm", m * 1e3),
        PathTolerance::Integral(e) => format!("the integral of the squared distance, {e} m²·s"),
    };
    format!("Path tolerance as the RMS tip distance from the line, mm [default: {default}]")
}

fn interpolation_name(i: Interpolation) -> &'static str {
    match i {
        Interpolation::Linear => "linear",
        Interpolation::Cubic => "cubic",
    }
}

fn parse_interpolation(s: &str) -> Result<Interpolation, String> {
    match s {
        "linear" => Ok(Interpolation::Linear),
        "cubic" => Ok(Interpolation::Cubic),
        _ => Err(format!("`{s}`: expected linear or cubic")),
    }
}

/// The settings from the defaults and the flags.
pub fn settings(args: &Args) -> OptimizeSettings {
    let mut s = OptimizeSettings {
        knots: args.knots,
        rest: args.rest,
        interpolation: args.interpolation,
        ..OptimizeSettings::default()
    };
    s.sqp.max_iterations = args.sqp_iterations;
    s.refine.max_levels = args.max_levels;
    if let Some(hz) = args.cutoff_hz {
        s.fix_cutoff(hz);
    }
    if let Some(n) = args.steps {
        s.fix_steps(n);
    }
    if args.no_joint_rates {
        s.modal_joint_rates = false;
    }
    if let Some(mm) = args.path_rms_mm {
        s.path = PathTolerance::Rms(mm * 1e-3);
    }
    s
}

pub fn run(args: Args) -> anyhow::Result<()> {
    if let Some(mm) = args.path_rms_mm {
        anyhow::ensure!(
            mm.is_finite() && mm > 0.0 && mm <= 1e3,
            "--path-rms-mm {}: accepted more than 0 and at most 1000 mm",
            flexslew::io::fmt_num(mm)
        );
    }
    super::common::check_out_dir(args.out.as_deref(), "--out")?;
    let robot = load_robot(args.robot.as_deref())?;
    let settings = settings(&args);
    let warm = args.warm_start.as_deref().map(read_decision).transpose()?;
    let bar = (!args.verbose && std::io::stderr().is_terminal()).then(|| {
        let b = indicatif::ProgressBar::new_spinner();
        b.set_style(
            indicatif::ProgressStyle::with_template("{spinner} {elapsed} {msg}")
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_spinner()),
        );
        b
    });
    let mut table = rqp::TablePrinter::stderr();
    let mut last_phase = None;
    let mut solves = 0;
    let mut progress = |p: &Progress| {
        if args.verbose {
            if last_phase != Some((p.guess, p.phase)) {
                last_phase = Some((p.guess, p.phase));
                solves = 0;
                match p.phase {
                    Phase::Search => {
                        eprintln!("{}", summary::search_header(p.guess));
                        if p.guess == 0 {
                            eprintln!("{}", summary::SEARCH_LEGEND);
                        }
                    }
                    Phase::Newton => eprintln!("{}", summary::newton_header()),
                    Phase::Bfgs => {
                        eprintln!("quasi-Newton method on Eq. (3) from the Newton method's point")
                    }
                }
            }
            if let Some(s) = p.solve {
                solves += 1;
                eprintln!("{}", summary::search_row(solves, s));
            }
            match (p.phase, p.info) {
                (Phase::Newton, Some(it)) => eprintln!("{}", summary::newton_row(it)),
                (Phase::Bfgs, Some(info)) => {
                    rqp::Observer::iteration(&mut table, info);
                }
                _ => {}
            }
        } else if let Some(b) = &bar {
            let (what, k, limit) = match p.phase {
                Phase::Search => {
                    solves += 1;
                    ("continuation solve", solves, settings.search.max_solves)
                }
                Phase::Newton => (
                    "Newton iteration",
                    p.info.map_or(0, |i| i.iteration),
                    settings.sqp.max_iterations,
                ),
                Phase::Bfgs => (
                    "quasi-Newton iteration",
                    p.info.map_or(0, |i| i.iteration),
                    settings.rqp_iterations,
                ),
            };
            b.set_message(format!(
                "{what} {k}/{limit}, t_f {:.5} s, violation {:.1e}",
                p.t_f, p.violation
            ));
            b.tick();
        }
        // Ctrl-C: stop the solve at its next iteration (see `check_interrupted` below).
        match super::common::interrupted() {
            Some(_) => rqp::Action::Stop,
            None => rqp::Action::Continue,
        }
    };
    super::common::catch_interrupts();
    let result = match &warm {
        Some(x0) => optimize_from(&robot, &settings, x0, &mut progress)?,
        None => optimize(&robot, &settings, &mut progress)?,
    };
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    super::common::check_interrupted("the optimization was stopped; nothing was written")?;
    let summary = result.summary_json();
    if let Some(dir) = &args.out {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("cannot create output folder {}", dir.display()))?;
        let path = dir.join("trajectory.csv");
        result
            .trajectory
            .write_csv(&path)
            .with_context(|| format!("cannot write {}", path.display()))?;
        for (name, value) in [
            ("optimize.json", &summary),
            ("decision.json", &result.decision_json()),
        ] {
            let path = dir.join(name);
            let text = serde_json::to_string_pretty(value)?;
            flexslew::io::write_atomic(&path, text.as_bytes())
                .with_context(|| format!("cannot write {}", path.display()))?;
        }
        super::common::check_interrupted(&format!(
            "the files in {} were completed first",
            dir.display()
        ))?;
    }
    if args.json {
        print_json(&summary)?;
    } else {
        println!("{}", summary::final_block(&result, &settings));
    }
    if !result.status.feasible() {
        anyhow::bail!(
            "the optimizer found no feasible point ({}); best point t_f = {:.4} s, violated constraints: {}",
            result.status,
            result.t_f,
            if result.violations.is_empty() {
                "none at the solver tolerance".to_string()
            } else {
                result.violations.join("; ")
            }
        );
    }
    Ok(())
}
