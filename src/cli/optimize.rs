//! `flexslew optimize`: the minimum-time straight-line trajectory (Eq. 2, 3) of the robot's
//! maneuver. Writes `trajectory.csv` (1 kHz), `optimize.json` (summary) and `decision.json`
//! (t_f and the α knots) into `--out`; prints the summary with `--json`. `--warm-start`
//! starts from an earlier `decision.json` instead of the continuation. The exit status is
//! non-zero when the result violates a constraint; a feasible result that did not pass the
//! optimality test is written, reported as NOT converged (`"converged": false`), and exits 0.

use super::common::{load_robot, print_json};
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
    /// Knots per joint, ends included (default 21).
    #[arg(long)]
    pub knots: Option<usize>,
    /// Newmark steps over [0, t_f] (default 200).
    #[arg(long)]
    pub steps: Option<usize>,
    /// Rest condition at t_f: modal (default), joints (the paper's Eq. 3) or exact.
    #[arg(long)]
    pub rest: Option<RestCondition>,
    /// Modal rest: flexible modes below this frequency are brought to rest, Hz (default 25).
    #[arg(long)]
    pub cutoff_hz: Option<f64>,
    /// Modal rest without the joint-rate rows q̇_1 = q̇_2 = 0 (DESIGN.md section 4 as
    /// written; the joints may then still turn at t_f).
    #[arg(long)]
    pub no_joint_rates: bool,
    /// SQP iterations allowed (default 150).
    #[arg(long)]
    pub sqp_iterations: Option<usize>,
    /// Path tolerance as the RMS tip distance from the line, mm (default 1).
    #[arg(long)]
    pub path_rms_mm: Option<f64>,
    /// Interpolation of α between knots: linear (default) or cubic.
    #[arg(long, value_parser = parse_interpolation)]
    pub interpolation: Option<Interpolation>,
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
    /// Print the solver's iteration table on stderr.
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

fn parse_interpolation(s: &str) -> Result<Interpolation, String> {
    match s {
        "linear" => Ok(Interpolation::Linear),
        "cubic" => Ok(Interpolation::Cubic),
        _ => Err(format!("`{s}`: expected linear or cubic")),
    }
}

/// The settings from the defaults and the flags.
pub fn settings(args: &Args) -> OptimizeSettings {
    let mut s = OptimizeSettings::default();
    if let Some(k) = args.knots {
        s.knots = k;
    }
    if let Some(n) = args.steps {
        s.steps = n;
    }
    if let Some(r) = args.rest {
        s.rest = r;
    }
    if let Some(f) = args.cutoff_hz {
        s.cutoff_hz = f;
    }
    if let Some(n) = args.sqp_iterations {
        s.sqp.max_iterations = n;
    }
    if args.no_joint_rates {
        s.modal_joint_rates = false;
    }
    if let Some(mm) = args.path_rms_mm {
        s.path = PathTolerance::Rms(mm * 1e-3);
    }
    if let Some(i) = args.interpolation {
        s.interpolation = i;
    }
    s
}

pub fn run(args: Args) -> anyhow::Result<()> {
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
    let mut progress = |p: &Progress| {
        if args.verbose {
            if last_phase != Some((p.guess, p.phase)) {
                last_phase = Some((p.guess, p.phase));
                match p.phase {
                    Phase::Search => eprintln!(
                        "initial guess {}: continuation in t_f (fixed-t_f least squares)\n{:>12} {:>14} {:>12} {:>6} {:>9}",
                        p.guess + 1,
                        "t_f [s]",
                        "path RMS [m]",
                        "rows",
                        "iter",
                        "feasible"
                    ),
                    Phase::Newton => eprintln!(
                        "Newton method on Eq. (3), Hessian by differences of exact gradients\n{:>5} {:>12} {:>10} {:>10} {:>10} {:>9} {:>7} {:>6}",
                        "iter", "t_f [s]", "violation", "optimality", "gain [s]", "step", "damping", "evals"
                    ),
                    Phase::Bfgs => eprintln!("quasi-Newton method on Eq. (3) from the Newton method's point"),
                }
            }
            if let Some(s) = p.solve {
                eprintln!(
                    "{:>12.6} {:>14.4e} {:>12.2e} {:>6} {:>9}",
                    s.t_f,
                    s.path_rms_m,
                    s.row_violation,
                    s.iterations,
                    if s.feasible && s.h <= 0.0 {
                        "yes"
                    } else {
                        "no"
                    }
                );
            }
            match (p.phase, p.info) {
                (Phase::Newton, Some(it)) => eprintln!(
                    "{:>5} {:>12.7} {:>10.2e} {:>10.2e} {:>10.2e} {:>9.2e} {:>7.1e} {:>6}",
                    it.iteration,
                    it.x[0],
                    it.violation,
                    it.stationarity,
                    it.predicted_decrease,
                    it.step_norm,
                    it.damping,
                    it.evaluations
                ),
                (Phase::Bfgs, Some(info)) => {
                    rqp::Observer::iteration(&mut table, info);
                }
                _ => {}
            }
        } else if let Some(b) = &bar {
            b.set_message(format!(
                "{}: t_f {:.5} s, violation {:.1e}",
                match p.phase {
                    Phase::Search => "continuation",
                    Phase::Newton => "Newton",
                    Phase::Bfgs => "quasi-Newton",
                },
                p.t_f,
                p.violation
            ));
            b.tick();
        }
        rqp::Action::Continue
    };
    let result = match &warm {
        Some(x0) => optimize_from(&robot, &settings, x0, &mut progress)?,
        None => optimize(&robot, &settings, &mut progress)?,
    };
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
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
    }
    if args.json {
        print_json(&summary)?;
    } else {
        eprintln!(
            "{}: t_f = {:.4} s (rigid-arm bound {:.4} s), rest {}, {} iterations, {:.2} s",
            if result.status.converged() {
                "converged"
            } else {
                "NOT converged"
            },
            result.t_f,
            result.rigid_bound_t_f,
            result.rest.name(),
            result.iterations,
            result.solve_seconds
        );
        eprintln!("status: {}", result.status);
        eprintln!(
            "final tip error {:.2e} m, joint rates [{:.1e}, {:.1e}] rad/s, path RMS {:.3} mm (max {:.3} mm), residual vibration {:.3} mm",
            result.final_tip_error_m,
            result.final_joint_rates[0],
            result.final_joint_rates[1],
            result.path_rms_m * 1e3,
            result.path_max_m * 1e3,
            result.residual_vibration_m * 1e3
        );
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
