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
    /// Robot files: export the default, check a file.
    #[command(subcommand)]
    Robot(cli::robot::Command),
}

fn main() {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Modes(a) => cli::modes::run(a),
        Command::Simulate(a) => cli::simulate::run(a),
        Command::Robot(c) => cli::robot::run(c),
    };
    if let Err(e) = result {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}
