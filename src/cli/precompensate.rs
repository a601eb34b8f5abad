//! `flexslew precompensate`: the 1 kHz command file (t, q1c, q1cdot, q2c, q2cdot) from a
//! trajectory, the identified hub operator and, for the elbow, Eq. (9) or an Eq. (7)
//! inverse applied in its active window; or, with `--servo-model`, the inverse of both
//! known servo loops carrying the trajectory's torques.

use anyhow::Context;
use flexslew::identify::TransferFunction;
use flexslew::io::{check_range, fmt_num, fmt_text, OutOfRange};
use flexslew::precompensate::{
    band_smoothing_s, operator_smoothing_s, precompensate, ElbowMethod, HubMethod, PrecompSettings,
    ServoModel, Versine, MAX_SMOOTHING_S, OPERATOR_GAIN_LIMIT,
};
use flexslew::trajectory::Trajectory;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// Robot file (TOML); default: the embedded Sandia arm (gives the elbow's τ2,max).
    #[arg(long)]
    pub robot: Option<PathBuf>,
    /// Optimal trajectory CSV (t,tau1,tau2,q1,q2,q1dot,q2dot,q1ddot,q2ddot,tip_x,tip_y).
    #[arg(long)]
    pub trajectory: PathBuf,
    /// Hub operator of Eq. (7): K,n0,d1,d0.
    #[arg(long, value_parser = parse_tf, allow_hyphen_values = true)]
    pub hub_tf: Option<TransferFunction>,
    /// Both joints by the inverse of their servo loops (the robot file's K_p, K_D, J_m,
    /// B_m) with the trajectory's torques as the load, instead of identified operators.
    #[arg(long, conflicts_with_all = ["hub_tf", "elbow_tf", "elbow_versine"])]
    pub servo_model: bool,
    /// Standard deviation of a Gaussian smoothing of the desired histories, s (0: none).
    #[arg(long, default_value_t = PrecompSettings::default().smoothing_s, help = smoothing_help(),
          allow_negative_numbers = true)]
    pub smoothing_s: f64,
    /// The same low-pass by the band rule of `flexslew run` at this rest cutoff, Hz (the
    /// optimum's last `levels[].cutoff_hz` in optimize.json): gain 1 % there,
    /// σ = 1.517 / (π F).
    #[arg(long, conflicts_with = "smoothing_s", allow_negative_numbers = true)]
    pub band_hz: Option<f64>,
    /// The same low-pass by the operator rule of `flexslew run`: the narrowest after which
    /// the inverse of --hub-tf amplifies no frequency more than twice its static gain.
    #[arg(long, requires = "hub_tf", conflicts_with_all = ["smoothing_s", "band_hz", "servo_model"])]
    pub operator_rule: bool,
    /// Elbow operator of Eq. (7), K,n0,d1,d0, inverted inside the elbow's active window.
    #[arg(long, value_parser = parse_tf, allow_hyphen_values = true, conflicts_with = "elbow_versine")]
    pub elbow_tf: Option<TransferFunction>,
    /// Eq. (9) inside the elbow's active window: K2,Omega,t0 (the paper: 0.006,5.0,0.25).
    #[arg(long, value_parser = parse_versine, allow_hyphen_values = true)]
    pub elbow_versine: Option<Versine>,
    /// Elbow active where |τ2| ≥ X · τ2,max (τ2,max the elbow motor's peak torque).
    #[arg(long, default_value_t = PrecompSettings::default().elbow_threshold, allow_negative_numbers = true)]
    pub elbow_threshold: f64,
    /// Output command CSV.
    #[arg(long, default_value = "commands.csv")]
    pub out: PathBuf,
    /// Print one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
}

/// `--smoothing-s`'s help, with what `flexslew run` uses.
fn smoothing_help() -> String {
    let p = flexslew::pipeline::PipelineSettings::default();
    let with = |v: Option<f64>, rule: &str| v.map_or(rule.to_string(), |s| format!("{s}"));
    format!(
        "Standard deviation of a Gaussian smoothing of the desired histories, s (0: none; `flexslew run` uses {} with identified operators, {} with --servo-model)",
        with(p.identified_smoothing_s, "the operator rule (--operator-rule)"),
        with(
            p.servo_model_smoothing_s,
            "the band rule (--band-hz at the optimum's rest cutoff)"
        )
    )
}

/// `n` comma-separated finite numbers.
pub fn parse_numbers(s: &str, n: usize, what: &str) -> Result<Vec<f64>, String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|x| x.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|e| format!("`{}`: {e}; expected {what}", fmt_text(s)))?;
    if v.len() != n || v.iter().any(|x| !x.is_finite()) {
        return Err(format!(
            "`{}`: expected {n} finite numbers {what}",
            fmt_text(s)
        ));
    }
    Ok(v)
}

/// `K,n0,d1,d0` → a valid transfer function with n0 > 0 (invertible).
pub fn parse_tf(s: &str) -> Result<TransferFunction, String> {
    let v = parse_numbers(s, 4, "K,n0,d1,d0")?;
    let tf = TransferFunction {
        k: v[0],
        n0: v[1],
        d1: v[2],
        d0: v[3],
    };
    let s = fmt_text(s);
    tf.validate().map_err(|e| format!("`{s}`: {e}"))?;
    if tf.n0 <= 0.0 {
        return Err(format!(
            "`{s}`: n0 must be > 0 (a zero in the left half plane) to invert"
        ));
    }
    for (name, x) in [("K", tf.k), ("n0", tf.n0), ("d1", tf.d1), ("d0", tf.d0)] {
        if x.abs() > MAX_TF_COEFFICIENT {
            return Err(format!(
                "`{s}`: {name} = {}; accepted |{name}| ≤ {}",
                fmt_num(x),
                fmt_num(MAX_TF_COEFFICIENT)
            ));
        }
    }
    Ok(tf)
}

/// The largest coefficient magnitude of an Eq. (7) operator accepted on the command line.
const MAX_TF_COEFFICIENT: f64 = 1e6;

/// `K2,Omega,t0` → Eq. (9)'s parameters.
pub fn parse_versine(s: &str) -> Result<Versine, String> {
    let v = parse_numbers(s, 3, "K2,Omega,t0")?;
    let v = Versine {
        k2: v[0],
        omega: v[1],
        t0: v[2],
    };
    v.validate().map_err(|e| e.to_string())?;
    Ok(v)
}

pub fn run(args: Args) -> anyhow::Result<()> {
    anyhow::ensure!(
        args.servo_model || args.hub_tf.is_some(),
        "the hub needs an operator: --hub-tf K,n0,d1,d0 (Eq. 7, e.g. from `flexslew identify`), \
         or --servo-model to invert the robot file's servo loops"
    );
    check_range("--smoothing-s", args.smoothing_s, 0.0, MAX_SMOOTHING_S, "s")?;
    let smoothing_s = match args.band_hz {
        Some(f) => band_smoothing_s(f).map_err(|e| OutOfRange {
            field: "--band-hz".into(),
            ..e
        })?,
        None => match args.hub_tf {
            // Checked by its parser.
            Some(tf) if args.operator_rule => operator_smoothing_s(&tf, OPERATOR_GAIN_LIMIT),
            _ => args.smoothing_s,
        },
    };
    if !(args.elbow_threshold > 0.0 && args.elbow_threshold <= 1.0) {
        anyhow::bail!(
            "--elbow-threshold {}: accepted 0 < X ≤ 1 (a fraction of the elbow's peak torque)",
            fmt_num(args.elbow_threshold)
        );
    }
    super::common::check_out_file(&args.out, "--out")?;
    let robot = super::common::load_robot(args.robot.as_deref())?;
    let tr = Trajectory::read_csv(&args.trajectory)?;
    let elbow = match (args.servo_model, args.elbow_tf, args.elbow_versine) {
        (true, _, _) => ElbowMethod::ServoModel(ServoModel::of(&robot, 1)),
        (false, Some(tf), _) => ElbowMethod::WindowInverse(tf),
        (false, None, Some(v)) => ElbowMethod::Versine(v),
        (false, None, None) => ElbowMethod::Optimal,
    };
    let hub = match args.hub_tf {
        Some(tf) if !args.servo_model => HubMethod::Inverse(tf),
        _ => HubMethod::ServoModel(ServoModel::of(&robot, 0)),
    };
    let settings = PrecompSettings {
        elbow_threshold: args.elbow_threshold,
        smoothing_s,
        ..PrecompSettings::for_robot(&robot)
    };
    let p = precompensate(&tr, &hub, &elbow, &settings)
        .with_context(|| format!("precompensating {}", args.trajectory.display()))?;
    // Ctrl-C waits for the file to be complete (no temporary file left).
    super::common::catch_interrupts();
    p.commands
        .write_csv(&args.out)
        .with_context(|| format!("cannot write {}", args.out.display()))?;
    super::common::check_interrupted(&format!("{} was completed first", args.out.display()))?;
    let elbow_json = match elbow {
        ElbowMethod::Optimal => serde_json::json!({"method": "optimal"}),
        ElbowMethod::Versine(v) => {
            serde_json::json!({"method": "versine", "K2": v.k2, "Omega": v.omega, "t0": v.t0})
        }
        ElbowMethod::WindowInverse(tf) => serde_json::json!({"method": "window_inverse", "tf": tf}),
        ElbowMethod::WindowInverseWithLoad(op) => {
            serde_json::json!({"method": "window_inverse_with_load", "tf": op.tf, "g": op.g})
        }
        ElbowMethod::ServoModel(m) => serde_json::json!({"method": "servo_model", "servo": m}),
    };
    if args.json {
        super::common::print_json(&serde_json::json!({
            "out": args.out.display().to_string(),
            "samples": p.commands.samples.len(),
            "trajectory_samples": p.trajectory_samples,
            "tail_s": p.tail_s,
            "hub": match hub {
                HubMethod::Inverse(tf) => serde_json::json!({"method": "inverse", "tf": tf}),
                HubMethod::InverseWithLoad(op) => {
                    serde_json::json!({"method": "inverse_with_load", "tf": op.tf, "g": op.g})
                }
                HubMethod::ServoModel(m) => serde_json::json!({"method": "servo_model", "servo": m}),
                HubMethod::Optimal => serde_json::json!({"method": "optimal"}),
            },
            "hub_tf": args.hub_tf,
            "smoothing_s": settings.smoothing_s,
            "elbow": elbow_json,
            "elbow_window_s": p.elbow_window.map(|(a, b)| [a, b]),
            "elbow_threshold": settings.elbow_threshold,
            "tau2_max": p.tau2_max,
        }))?;
    } else {
        println!(
            "wrote {} ({} samples: {} from the trajectory, then a {:.3} s tail while the inverse settles)",
            args.out.display(),
            p.commands.samples.len(),
            p.trajectory_samples,
            p.tail_s
        );
        match p.elbow_window {
            Some((a, b)) => println!(
                "elbow active window {a:.3}–{b:.3} s (|τ2| ≥ {} × {} N·m; the paper's: 0.8–1.0 s)",
                settings.elbow_threshold, p.tau2_max
            ),
            None if matches!(elbow, ElbowMethod::Optimal) => {
                println!("elbow: optimal command (no precompensation)")
            }
            None if matches!(elbow, ElbowMethod::ServoModel(_)) => {
                println!("both joints: inverse of the servo loops (robot file's gains and motors)")
            }
            None => println!(
                "elbow: no sample with |τ2| ≥ {} × {} N·m; elbow command left at the optimal one",
                settings.elbow_threshold, p.tau2_max
            ),
        }
    }
    Ok(())
}
