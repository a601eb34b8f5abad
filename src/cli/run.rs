//! `flexslew run`: the whole pipeline on a robot and its maneuver, into an output folder.
//!
//! The folder is written as a whole: into a staging folder beside it, renamed into place
//! when every file is written. A failed or interrupted run (Ctrl-C: exit status 130) leaves
//! an existing folder as it was; a successful one replaces it (the old one is removed).

use super::common::{catch_interrupts, interrupted, load_robot, print_json, Interrupted};
use anyhow::Context;
use flexslew::pipeline::{
    run_pipeline, summary_json, Event, PipelineError, PipelineSettings, Stage, Step,
};
use flexslew::plan::Phase;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// Robot file (TOML); default: the embedded Sandia arm.
    #[arg(long)]
    pub robot: Option<PathBuf>,
    /// Output folder. An existing one is replaced as a whole when the run succeeds (it
    /// must hold only files flexslew writes); a failed or interrupted run leaves it as it was.
    #[arg(long, default_value = "flexslew-out")]
    pub out: PathBuf,
    /// Skip the HTML report and figures (a build without the `plot` feature always does).
    #[arg(long)]
    pub no_report: bool,
    /// Go on with the optimizer's best point if it violates a constraint (the exit status is
    /// still non-zero). A feasible, not converged optimum always goes on.
    #[arg(long)]
    pub keep_going: bool,
    /// Print one JSON object (the summary) on stdout.
    #[arg(long)]
    pub json: bool,
}

/// A progress label for an iteration inside a stage.
pub fn step_label(step: &Step) -> String {
    match *step {
        Step::Optimizer {
            phase,
            k,
            limit,
            t_f,
            violation,
        } => format!(
            "{} {k}/{limit}, t_f {t_f:.5} s, violation {violation:.1e}",
            match phase {
                Phase::Search => "continuation solve",
                Phase::Newton => "Newton iteration",
                Phase::Bfgs => "quasi-Newton iteration",
            }
        ),
        Step::ElbowSearch {
            k,
            limit,
            error_deg,
            best_deg,
        } => {
            format!("evaluation {k}/{limit}, elbow objective {error_deg:.3}° (best {best_deg:.3}°)")
        }
    }
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let robot = load_robot(args.robot.as_deref())?;
    let settings = PipelineSettings {
        report: !args.no_report && cfg!(feature = "plot"),
        continue_infeasible: args.keep_going,
        command_line: Some(super::common::command_line()),
        ..PipelineSettings::default()
    };
    // Progress on stderr; indicatif draws nothing when stderr is not a terminal.
    let bar = indicatif::ProgressBar::new_spinner();
    bar.set_style(
        indicatif::ProgressStyle::with_template("{spinner} {elapsed:>4} {msg}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_spinner()),
    );
    let mut current = "";
    catch_interrupts();
    let result = run_pipeline(&robot, &settings, &args.out, &mut |e| {
        match e {
            Event::Started(s) => {
                current = s.label();
                bar.set_message(current.to_string());
                bar.tick();
            }
            Event::Tick(Stage::ElbowVersine, n) => {
                bar.set_message(format!("{current}: evaluation {n} running"))
            }
            Event::Tick(_, n) => bar.set_message(format!("{current}: step {n}")),
            Event::Step(_, step) => bar.set_message(format!("{current}: {}", step_label(&step))),
            Event::Finished(s, secs) => bar.println(format!("  {:<44} {:>7.2} s", s.label(), secs)),
        }
        match interrupted() {
            Some(_) => rqp::Action::Stop,
            None => rqp::Action::Continue,
        }
    });
    bar.finish_and_clear();
    let kept = || match args.out.exists() {
        true => format!("{} was left as it was", args.out.display()),
        false => format!(
            "nothing was written ({} does not exist)",
            args.out.display()
        ),
    };
    let result = match result {
        Err(PipelineError::Stopped { stage }) => {
            return Err(Interrupted {
                signal: interrupted().unwrap_or(libc::SIGINT),
                outcome: format!("stopped during {}; {}", stage.label(), kept()),
            }
            .into())
        }
        Err(e @ PipelineError::OutputFolder { .. }) => return Err(e.into()),
        r => r.with_context(|| format!("the pipeline stopped; {}", kept()))?,
    };
    let summary = summary_json(&result);
    if args.json {
        print_json(&summary)?;
    } else {
        let parsed: flexslew::report::Summary =
            serde_json::from_value(summary).context("summary")?;
        print!("{}", flexslew::report::summary_table(&parsed));
        print!(
            "files in {} ({:.1} s in all)",
            args.out.display(),
            result.total_seconds
        );
        match settings.report {
            true => println!("; open {}/report.html", args.out.display()),
            false => println!(),
        }
    }
    anyhow::ensure!(
        result.optimum.status.feasible(),
        "the minimum-time problem has no feasible point ({}); every later stage ran on its best point (t_f = {:.4} s)",
        result.optimum.status,
        result.optimum.t_f
    );
    Ok(())
}
