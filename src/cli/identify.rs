//! `flexslew identify`: fit Eq. (7) to a servo log (a testbed log or a real arm's CSV).

use anyhow::Context;
use flexslew::identify::{identify, Fit, IdentifySettings, LogColumns, ServoLog, PAPER_HUB_TF};
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// Robot file (TOML); default: the embedded Sandia arm (not needed by the fit).
    #[arg(long)]
    pub robot: Option<PathBuf>,
    /// Servo log, CSV with a header row, SI units (s, rad), uniform time steps.
    #[arg(long)]
    pub log: PathBuf,
    /// Joint: 1 (hub) or 2 (elbow); picks the default columns qJc and qJ_enc.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u8).range(1..=2))]
    pub joint: u8,
    /// Fitting window T0,T1 in seconds (default: the whole log).
    #[arg(long, value_parser = parse_window, allow_hyphen_values = true)]
    pub window: Option<(f64, f64)>,
    /// Name of the time column (default `t`).
    #[arg(long)]
    pub time_col: Option<String>,
    /// Name of the command column (default `qJc`).
    #[arg(long)]
    pub command_col: Option<String>,
    /// Name of the measured-angle column (default `qJ_enc`).
    #[arg(long)]
    pub measured_col: Option<String>,
    /// Print one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
}

/// `T0,T1` → (T0, T1).
pub fn parse_window(s: &str) -> Result<(f64, f64), String> {
    let v = super::precompensate::parse_numbers(s, 2, "T0,T1")?;
    if v[0] >= v[1] {
        return Err(format!("`{s}`: expected T0 < T1"));
    }
    Ok((v[0], v[1]))
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let mut cols = LogColumns::for_joint(args.joint);
    if let Some(c) = args.time_col {
        cols.time = c;
    }
    if let Some(c) = args.command_col {
        cols.command = c;
    }
    if let Some(c) = args.measured_col {
        cols.measured = c;
    }
    let log = ServoLog::read_csv(&args.log, &cols)?;
    let settings = IdentifySettings {
        window: args.window,
        ..Default::default()
    };
    let fit = identify(&log, &settings).with_context(|| {
        format!(
            "identifying joint {} from {}",
            args.joint,
            args.log.display()
        )
    })?;
    if args.json {
        let mut v = fit.to_json();
        v["log"] = args.log.display().to_string().into();
        v["joint"] = args.joint.into();
        v["columns"] = serde_json::json!({"time": cols.time, "command": cols.command, "measured": cols.measured});
        super::common::print_json(&v)?;
    } else {
        print_table(&fit, args.joint, &args.log.display().to_string());
    }
    Ok(())
}

fn print_table(fit: &Fit, joint: u8, log: &str) {
    let p = PAPER_HUB_TF;
    println!("Joint {joint} operator θ_m/θ_c = K(s + n0)/(s² + d1 s + d0), fitted to {log}");
    println!(
        "window {:.4}–{:.4} s, {} samples, {} iterations, {} simulations, {:?}",
        fit.window.0, fit.window.1, fit.samples, fit.iterations, fit.evaluations, fit.status
    );
    println!(
        "{:<10} {:>14} {:>12} {:>14}",
        "", "identified", "rel. std", "paper Table 2"
    );
    let sd = fit.relative_std.map(|v| v.map(|x| format!("{x:.2e}")));
    for (i, (name, a, b)) in [
        ("K", fit.tf.k, p.k),
        ("n0", fit.tf.n0, p.n0),
        ("d1", fit.tf.d1, p.d1),
        ("d0", fit.tf.d0, p.d0),
    ]
    .into_iter()
    .enumerate()
    {
        let s = sd.as_ref().map_or("-", |v| v[i].as_str());
        println!("{name:<10} {a:>14.6} {s:>12} {b:>14.4}");
    }
    let fmt_pole = |c: &nalgebra::Complex<f64>| {
        if c.im == 0.0 {
            format!("{:.4}", c.re)
        } else {
            format!("{:.4}{:+.4}i", c.re, c.im)
        }
    };
    let pp = p.poles();
    println!(
        "{:<10} {:>34} {:>34}",
        "poles",
        format!("{}, {}", fmt_pole(&fit.poles[0]), fmt_pole(&fit.poles[1])),
        format!("{}, {}", fmt_pole(&pp[0]), fmt_pole(&pp[1]))
    );
    println!("{:<10} {:>14.4} {:>27.4}", "zero", fit.zero, p.zero());
    println!(
        "{:<10} {:>14.6} {:>27.6}",
        "DC gain",
        fit.dc_gain,
        p.dc_gain()
    );
    println!(
        "fit: RMS error {:.3e} rad, normalized RMS error {:.3e}, R² {:.9}",
        fit.rms_error, fit.nrmse, fit.r2
    );
    if let Some(c) = fit.correlation {
        println!("correlations (K, n0, d1, d0):");
        for row in c {
            println!(
                "  {:>8.4} {:>8.4} {:>8.4} {:>8.4}",
                row[0], row[1], row[2], row[3]
            );
        }
    } else {
        println!(
            "correlations: the Gauss–Newton Hessian is singular (parameters not identifiable)"
        );
    }
}
