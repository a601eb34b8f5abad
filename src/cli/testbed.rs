//! `flexslew testbed`: run a trajectory on the virtual testbed with strategy A, B or C.

use anyhow::Context;
use flexslew::commands::JointCommands;
use flexslew::testbed::{run_testbed, Strategy, TestbedSettings, MAX_SETTLE_S};
use flexslew::trajectory::Trajectory;
use std::path::PathBuf;

/// Which strategy drives the joints.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum StrategyArg {
    /// Optimal torques as current commands (open loop).
    A,
    /// PD servos commanded with the optimal q*, q̇*.
    B,
    /// PD servos with the commands of --commands (e.g. precompensated).
    C,
}

#[derive(clap::Args)]
pub struct Args {
    /// Trajectory CSV (t,tau1,tau2,q1,q2,q1dot,q2dot,q1ddot,q2ddot,tip_x,tip_y).
    #[arg(long)]
    pub trajectory: PathBuf,
    /// Strategy: A (open-loop torques), B (PD servos on q*), C (PD servos on --commands).
    #[arg(long, value_enum, default_value = "b", ignore_case = true)]
    pub strategy: StrategyArg,
    /// Command CSV for strategy C (t,q1c,q1cdot,q2c,q2cdot).
    #[arg(long)]
    pub commands: Option<PathBuf>,
    /// Robot file (TOML); default: the embedded Sandia arm.
    #[arg(long)]
    pub robot: Option<PathBuf>,
    /// Seed of the tachometer noise.
    #[arg(long, default_value_t = TestbedSettings::default().seed,
          value_parser = parse_seed, allow_hyphen_values = true)]
    pub seed: u64,
    /// Settling time simulated after t_f, s (at most 60).
    #[arg(long, default_value_t = TestbedSettings::default().settle_time,
          allow_negative_numbers = true)]
    pub settle: f64,
    /// Turn the tachometer noise off.
    #[arg(long)]
    pub no_noise: bool,
    /// Folder for the log `testbed_<S>.csv`, the metrics `testbed_<S>.json` and the node
    /// positions `nodes_<S>.csv` (S the strategy).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
}

/// A seed: an integer from 0 to 2⁶⁴ − 1.
fn parse_seed(s: &str) -> Result<u64, String> {
    s.trim()
        .parse()
        .map_err(|_| format!("accepted: an integer from 0 to {}", u64::MAX))
}

pub fn run(args: Args) -> anyhow::Result<()> {
    flexslew::io::check_range("--settle", args.settle, 0.0, MAX_SETTLE_S, "s")?;
    super::common::check_out_dir(args.out.as_deref(), "--out")?;
    let robot = super::common::load_robot(args.robot.as_deref())?;
    let trajectory = Trajectory::read_csv(&args.trajectory)?;
    let strategy = match (args.strategy, &args.commands) {
        (StrategyArg::A, None) => Strategy::A,
        (StrategyArg::B, None) => Strategy::B,
        (StrategyArg::C, Some(p)) => Strategy::C(JointCommands::read_csv(p)?),
        (StrategyArg::C, None) => {
            anyhow::bail!(
                "--strategy C needs --commands FILE (a command CSV t,q1c,q1cdot,q2c,q2cdot)"
            )
        }
        (s, Some(_)) => anyhow::bail!(
            "--commands is only used by --strategy C (got --strategy {s:?}); drop it or use C"
        ),
    };
    let mut settings = TestbedSettings {
        seed: args.seed,
        settle_time: args.settle,
        ..TestbedSettings::default()
    };
    if args.no_noise {
        settings.noise = false;
    }
    let run = run_testbed(&robot, &trajectory, strategy, &settings)
        .with_context(|| format!("testbed run of {}", args.trajectory.display()))?;
    let value = run.metrics_json();
    if let Some(dir) = &args.out {
        // Ctrl-C waits for the files to be complete (no temporary file left).
        super::common::catch_interrupts();
        std::fs::create_dir_all(dir)
            .with_context(|| format!("cannot create output folder {}", dir.display()))?;
        let log = dir.join(format!("testbed_{}.csv", run.strategy));
        run.log
            .write_csv(&log)
            .with_context(|| format!("cannot write {}", log.display()))?;
        let nodes = dir.join(format!("nodes_{}.csv", run.strategy));
        run.nodes
            .write_csv(&nodes)
            .with_context(|| format!("cannot write {}", nodes.display()))?;
        let js = dir.join(format!("testbed_{}.json", run.strategy));
        flexslew::io::write_atomic(&js, serde_json::to_string_pretty(&value)?.as_bytes())
            .with_context(|| format!("cannot write {}", js.display()))?;
        super::common::check_interrupted(&format!(
            "the files in {} were completed first",
            dir.display()
        ))?;
    }
    if args.json {
        return super::common::print_json(&value);
    }
    let m = &run.metrics;
    println!(
        "strategy {} on {} (t_f = {:.3} s)",
        run.strategy,
        args.trajectory.display(),
        run.t_f
    );
    println!(
        "  max tip deviation from the line  {:8.2} mm",
        1e3 * m.max_tip_deviation_m
    );
    println!(
        "  RMS tip deviation                {:8.2} mm",
        1e3 * m.rms_tip_deviation_m
    );
    println!(
        "  tip error at t_f                 {:8.2} mm",
        1e3 * m.final_tip_error_m
    );
    println!(
        "  residual vibration (settling)    {:8.2} mm",
        1e3 * m.residual_vibration_m
    );
    println!(
        "  max joint error (encoder)        {:8.3} deg, {:.3} deg",
        m.max_joint_error_deg[0], m.max_joint_error_deg[1]
    );
    println!(
        "  torque saturation                {:8.3} s, {:.3} s",
        m.saturation_s[0], m.saturation_s[1]
    );
    Ok(())
}
