//! `flexslew simulate`: integrate Eq. (1) under joint torques from a CSV file.

use super::common::{load_robot, print_json};
use anyhow::Context;
use flexslew::dynamics::{simulate, NewmarkSettings, State, TorqueTable};
use flexslew::fem::{inverse_kinematics, FeModel};
use flexslew::io::{fmt_num, Quantity, MAX_DURATION_S, MAX_SAMPLES};
use serde_json::json;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// Robot file (TOML); default: the embedded Sandia arm.
    #[arg(long)]
    pub robot: Option<PathBuf>,
    /// Torque CSV with columns t,tau1,tau2 (s, N·m), each row held until the next; a
    /// trajectory file from `optimize` works as it is.
    #[arg(long)]
    pub torques: PathBuf,
    /// Simulated time, s (default: the torque table's last time; at most 3600).
    #[arg(long, allow_negative_numbers = true)]
    pub duration: Option<f64>,
    /// Newmark time step, s.
    #[arg(long, default_value_t = 1e-3, allow_negative_numbers = true)]
    pub dt: f64,
    /// Initial joint angles q1,q2 in degrees (default: the maneuver's start, at rest).
    #[arg(
        long,
        value_delimiter = ',',
        num_args = 2,
        allow_negative_numbers = true
    )]
    pub q0_deg: Option<Vec<f64>>,
    /// Write the histories to DIR/simulation.csv.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    super::common::check_out_dir(args.out.as_deref(), "--out")?;
    let robot = load_robot(args.robot.as_deref())?;
    let table = TorqueTable::read_csv(&args.torques)?;
    let duration = match args.duration {
        Some(d) => {
            anyhow::ensure!(
                d.is_finite() && d > 0.0 && d <= MAX_DURATION_S,
                "--duration {}: accepted more than 0 and at most {} s",
                fmt_num(d),
                fmt_num(MAX_DURATION_S)
            );
            d
        }
        None => {
            let end = table.end();
            anyhow::ensure!(
                end > 0.0,
                "{}: the table ends at t = {} s ({} row{}), so it sets no duration; \
                 give --duration SECONDS or rows up to the end of the motion",
                args.torques.display(),
                fmt_num(end),
                table.t.len(),
                if table.t.len() == 1 { "" } else { "s" }
            );
            end
        }
    };
    anyhow::ensure!(
        args.dt.is_finite() && args.dt > 0.0 && args.dt <= duration,
        "--dt {}: accepted more than 0 and at most the duration, {} s",
        fmt_num(args.dt),
        fmt_num(duration)
    );
    let steps = duration / args.dt;
    anyhow::ensure!(
        steps <= MAX_SAMPLES as f64,
        "--duration / --dt = {} / {} = {} steps: accepted at most {MAX_SAMPLES} steps",
        fmt_num(duration),
        fmt_num(args.dt),
        fmt_num(steps.ceil())
    );
    let q0 = match &args.q0_deg {
        Some(q) => {
            anyhow::ensure!(
                q.iter().all(|v| v.is_finite()),
                "--q0-deg: two finite angles in degrees, e.g. -58.5,56.8"
            );
            [q[0].to_radians(), q[1].to_radians()]
        }
        None => inverse_kinematics(&robot, robot.maneuver.start, robot.maneuver.elbow)
            .context("the maneuver's start point is outside the arm's workspace; give --q0-deg")?,
    };
    let model = FeModel::new(&robot);
    let settings = NewmarkSettings::default();
    let torque = |t: f64| table.at(t);
    let start = State::at_rest(0.0, model.undeformed(q0));
    let h = simulate(&model, &start, &torque, args.dt, duration, settings)?;
    let rows: Vec<[f64; 13]> = (0..h.len())
        .map(|k| {
            [
                h.t[k],
                h.tau1[k],
                h.tau2[k],
                h.q1[k],
                h.q2[k],
                h.q1dot[k],
                h.q2dot[k],
                h.q1ddot[k],
                h.q2ddot[k],
                h.tip_x[k],
                h.tip_y[k],
                h.energy[k],
                h.work[k],
            ]
        })
        .collect();
    let mut columns = flexslew::trajectory::COLUMNS.to_vec();
    columns.extend([("energy", Quantity::Energy), ("work", Quantity::Energy)]);
    flexslew::io::check_rows("simulation", &columns, rows.iter().map(|r| &r[..]))
        .with_context(|| format!("simulating {}", args.torques.display()))?;
    if let Some(dir) = &args.out {
        // Ctrl-C waits for the file to be complete (no temporary file left).
        super::common::catch_interrupts();
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
        let path = dir.join("simulation.csv");
        flexslew::io::write_numeric_csv(&path, &columns, rows.iter().map(|r| &r[..]))
            .with_context(|| format!("cannot write {}", path.display()))?;
        super::common::check_interrupted(&format!("{} was completed first", path.display()))?;
    }
    if args.json {
        return print_json(&json!({
            "t": h.t, "q1": h.q1, "q2": h.q2, "q1dot": h.q1dot, "q2dot": h.q2dot,
            "tip_x": h.tip_x, "tip_y": h.tip_y, "energy": h.energy, "work": h.work,
            "newton_iterations": h.newton_iterations,
        }));
    }
    let k = h.len() - 1;
    println!(
        "simulated {:.3} s in {} steps of {} s ({} Newton iterations)",
        duration, k, args.dt, h.newton_iterations
    );
    println!(
        "{:>10} {:>10} {:>10} {:>9} {:>9} {:>10}",
        "t s", "q1 deg", "q2 deg", "tip x m", "tip y m", "energy J"
    );
    let rows = 10.min(k);
    for i in 0..=rows {
        let j = i * k / rows.max(1);
        println!(
            "{:>10.4} {:>10.3} {:>10.3} {:>9.4} {:>9.4} {:>10.4}",
            h.t[j],
            h.q1[j].to_degrees(),
            h.q2[j].to_degrees(),
            h.tip_x[j],
            h.tip_y[j],
            h.energy[j]
        );
    }
    Ok(())
}
