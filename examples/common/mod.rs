//! What the examples share: the maneuvers they study and the optimum they start from.

use flexslew::pipeline::{run_pipeline, PipelineResult, PipelineSettings};
use flexslew::plan::rigid::RigidArm;
use flexslew::plan::{optimize, OptimizeResult, OptimizeSettings};
use flexslew::robot::{Place, PointMass};
use flexslew::Robot;

/// The default arm on a named maneuver: `default`, `reverse`, `diagonal` (0.9, −0.3) →
/// (0.5, 0.4), `short` (the 0.2 m line), `payload` (0.5 kg at the tip), or a robot file
/// (`*.toml`).
pub fn maneuver(name: &str) -> Robot {
    if name.ends_with(".toml") {
        let text = std::fs::read_to_string(name).expect("robot file");
        return Robot::from_toml_str(&text, name).expect("robot file");
    }
    let mut r = Robot::sandia();
    let (a, b) = match name {
        "default" => return r,
        "reverse" => ([0.8, 0.5], [0.8, -0.5]),
        "diagonal" => ([0.9, -0.3], [0.5, 0.4]),
        "short" => ([0.8, -0.1], [0.8, 0.1]),
        "payload" => {
            r.point_masses.retain(|p| p.at != Place::Tip);
            r.point_masses.push(PointMass {
                at: Place::Tip,
                mass: 0.5,
            });
            return r;
        }
        other => panic!(
            "unknown maneuver {other}: default, reverse, diagonal, short, payload or FILE.toml"
        ),
    };
    r.maneuver.start = a;
    r.maneuver.end = b;
    r
}

/// The joints' rigid inertias seen by their motors along the optimum, rotor inertias
/// included, kg·m²: the hub's least and largest (it depends on q2), and the elbow's.
pub fn joint_inertias(robot: &Robot, optimum: &OptimizeResult) -> (f64, f64, f64) {
    let rigid = RigidArm::new(robot);
    let (lo, hi) = optimum
        .trajectory
        .samples
        .iter()
        .map(|s| rigid.mass(s.q2)[0][0])
        .fold((f64::INFINITY, 0.0_f64), |(a, b), m| (a.min(m), b.max(m)));
    let jm = [robot.motors[0].rotor_inertia, robot.motors[1].rotor_inertia];
    (lo + jm[0], hi + jm[0], rigid.mass(0.0)[1][1] + jm[1])
}

/// The maneuver's optimum under the default settings, its t_f, status and solve time on
/// stderr.
pub fn optimum(name: &str, robot: &Robot) -> OptimizeResult {
    let settings = OptimizeSettings::default();
    let t0 = std::time::Instant::now();
    let r = optimize(robot, &settings, &mut |_| rqp::Action::Continue).expect("optimize");
    eprintln!(
        "{name}: t_f {:.4} s ({}), {:.1} s",
        r.t_f,
        r.status,
        t0.elapsed().as_secs_f64()
    );
    r
}

/// The pipeline on `robot` into a temporary folder (`tag` in its name), which is removed
/// again; the result, or the error in words.
pub fn pipeline(
    robot: &Robot,
    settings: &PipelineSettings,
    tag: &str,
) -> Result<PipelineResult, String> {
    let out = std::env::temp_dir().join(format!("{tag}-{}", std::process::id()));
    let res = run_pipeline(robot, settings, &out, &mut |_| rqp::Action::Continue);
    let _ = std::fs::remove_dir_all(&out);
    res.map_err(|e| e.to_string())
}
