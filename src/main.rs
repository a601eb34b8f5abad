//! The `flexslew` command line: one subcommand per pipeline stage, and `run` for all of them.

mod cli;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "flexslew",
    version,
    about = "Minimum-time straight-line slewing of flexible-link robot arms"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Linearized natural frequencies and mode shapes.
    Modes(cli::modes::Args),
    /// Integrate the FE model (Eq. 1) under joint torques from a CSV file.
    Simulate(cli::simulate::Args),
    /// Minimum-time straight-line trajectory (Eq. 2, 3) by RQP.
    Optimize(cli::optimize::Args),
    /// Run a trajectory on the virtual testbed (strategies A, B, C).
    Testbed(cli::testbed::Args),
    /// Identify a joint's input/output operator (Eq. 7, 8) from a servo log.
    Identify(cli::identify::Args),
    /// Precompensated joint commands (inverse of Eq. 7; Eq. 9).
    Precompensate(cli::precompensate::Args),
    /// Figures and an HTML report from an output folder.
    #[cfg(feature = "plot")]
    Report(cli::report::Args),
    /// The whole pipeline on the robot and its maneuver; writes a report folder.
    Run(cli::run::Args),
    /// Many cases of a spec in parallel into DIR/results.csv (resumable, shardable); `merge`
    /// joins the shards' folders.
    Sweep(cli::sweep::Args),
    /// Robot files: export the default, check a file.
    #[command(subcommand)]
    Robot(cli::robot::Command),
}

fn main() {
    // Output piped into `head` and closed early ends the program quietly, as for any Unix tool.
    #[cfg(unix)]
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Modes(a) => cli::modes::run(a),
        Command::Simulate(a) => cli::simulate::run(a),
        Command::Optimize(a) => cli::optimize::run(a),
        Command::Testbed(a) => cli::testbed::run(a),
        Command::Identify(a) => cli::identify::run(a),
        Command::Precompensate(a) => cli::precompensate::run(a),
        #[cfg(feature = "plot")]
        Command::Report(a) => cli::report::run(a),
        Command::Run(a) => cli::run::run(a),
        Command::Sweep(a) => cli::sweep::run(a),
        Command::Robot(c) => cli::robot::run(c),
    };
    if let Err(e) = result {
        if let Some(i) = e.downcast_ref::<cli::common::Interrupted>() {
            eprintln!("{i}");
            std::process::exit(128 + i.signal);
        }
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}
