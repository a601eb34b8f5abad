//! The other stages: `modes`, `simulate`, `testbed`, `identify`, `precompensate`, `run`.
//! Each runs without the GIL; `run` can be stopped with Ctrl-C (KeyboardInterrupt).

use crate::convert::{
    action, float_array, input_error, interruptible, json_to_py, path_or_text, stage_error,
};
use crate::robot::Robot;
use crate::series::{Commands, Trajectory};
use numpy::{PyArray1, PyArray2, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;

fn robot_or_default(robot: Option<&Robot>) -> flexslew::Robot {
    robot.map_or_else(flexslew::Robot::sandia, |r| r.inner.clone())
}

fn array1<'py>(py: Python<'py>, v: &[f64]) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_slice(py, v)
}

/// Linearized natural frequencies and mode shapes about the undeformed arm at elbow angle
/// `elbow_angle` (rad). `hub`: "clamped" or "free"; `elbow`: "locked" or "free".
/// Returns {"frequencies_hz": (count,), "shapes": (nodes, count) nodal angles,
/// "node_s": (nodes,) arc lengths, m}.
#[pyfunction]
#[pyo3(signature = (robot=None, *, elbow_angle=0.0, hub="clamped", elbow="locked", count=6))]
pub fn modes<'py>(
    py: Python<'py>,
    robot: Option<&Robot>,
    elbow_angle: f64,
    hub: &str,
    elbow: &str,
    count: usize,
) -> PyResult<Bound<'py, PyDict>> {
    use flexslew::dynamics::{ElbowJoint, HubBoundary};
    let hub = match hub {
        "clamped" => HubBoundary::Clamped,
        "free" => HubBoundary::Free,
        _ => {
            return Err(input_error(format!(
                "hub = {hub:?}: expected \"clamped\" or \"free\""
            )))
        }
    };
    let elbow = match elbow {
        "locked" => ElbowJoint::Locked,
        "free" => ElbowJoint::Free,
        _ => {
            return Err(input_error(format!(
                "elbow = {elbow:?}: expected \"locked\" or \"free\""
            )))
        }
    };
    if count == 0 {
        return Err(input_error("count = 0: expected at least 1 mode"));
    }
    let robot = robot_or_default(robot);
    let (m, node_s) = py
        .detach(|| {
            let model = flexslew::fem::FeModel::new(&robot);
            flexslew::dynamics::modes(&model, elbow_angle, hub, elbow)
                .map(|m| (m, model.node_s.clone()))
        })
        .map_err(input_error)?;
    let count = count.min(m.frequencies_hz.len());
    let shapes: Vec<Vec<f64>> = (0..m.shapes.nrows())
        .map(|r| (0..count).map(|c| m.shapes[(r, c)]).collect())
        .collect();
    let d = PyDict::new(py);
    d.set_item("frequencies_hz", array1(py, &m.frequencies_hz[..count]))?;
    d.set_item(
        "shapes",
        PyArray2::from_vec2(py, &shapes).map_err(input_error)?,
    )?;
    d.set_item("node_s", array1(py, &node_s))?;
    Ok(d)
}

/// Integrate Eq. (1) from rest under joint torques: `torques` an (n, 3) array of
/// t, tau1, tau2 (s, N·m; linear between rows, held after the last). `duration` (s,
/// default: the table's end), step `dt` (s), initial joint angles `q0` (rad; default: the
/// maneuver's start). Returns a dict of 1-d arrays t, tau1, tau2, q1, q2, q1dot, q2dot,
/// q1ddot, q2ddot, tip_x, tip_y, energy, work, and newton_iterations.
#[pyfunction]
#[pyo3(signature = (robot, torques, *, duration=None, dt=1e-3, q0=None))]
pub fn simulate<'py>(
    py: Python<'py>,
    robot: Option<&Robot>,
    torques: &Bound<'py, PyAny>,
    duration: Option<f64>,
    dt: f64,
    q0: Option<(f64, f64)>,
) -> PyResult<Bound<'py, PyDict>> {
    use flexslew::dynamics::{NewmarkSettings, State, TorqueTable};
    let torques: PyReadonlyArray2<'_, f64> = float_array(torques, "torques")?.extract()?;
    let v = torques.as_array();
    if v.ncols() != 3 {
        return Err(input_error(format!(
            "torques: an array of shape (n, 3) with columns t, tau1, tau2 expected, got ({}, {})",
            v.nrows(),
            v.ncols()
        )));
    }
    let mut text = String::from("t,tau1,tau2\n");
    for r in v.rows() {
        text.push_str(&format!("{:?},{:?},{:?}\n", r[0], r[1], r[2]));
    }
    let table = TorqueTable::from_csv_str(&text, "torques array").map_err(input_error)?;
    let duration = duration.unwrap_or_else(|| table.end());
    let max = flexslew::io::MAX_DURATION_S;
    if !(duration.is_finite() && duration > 0.0 && duration <= max) {
        return Err(input_error(format!(
            "duration = {duration}: accepted more than 0 and at most {max} s (the table's end when not given)"
        )));
    }
    if !(dt.is_finite() && dt > 0.0 && dt <= duration) {
        return Err(input_error(format!(
            "dt = {dt}: accepted more than 0 and at most the duration, {duration} s"
        )));
    }
    if duration / dt > flexslew::io::MAX_SAMPLES as f64 {
        return Err(input_error(format!(
            "duration / dt = {}: accepted at most {} steps",
            (duration / dt).ceil(),
            flexslew::io::MAX_SAMPLES
        )));
    }
    let robot = robot_or_default(robot);
    let q0 = match q0 {
        Some((a, b)) => [a, b],
        None => {
            flexslew::fem::inverse_kinematics(&robot, robot.maneuver.start, robot.maneuver.elbow)
                .ok_or_else(|| {
                    input_error(
                        "the maneuver's start point is outside the arm's workspace; give q0",
                    )
                })?
        }
    };
    let h = py
        .detach(|| {
            let model = flexslew::fem::FeModel::new(&robot);
            let start = State::at_rest(0.0, model.undeformed(q0));
            let torque = |t: f64| table.at(t);
            flexslew::dynamics::simulate(
                &model,
                &start,
                &torque,
                dt,
                duration,
                NewmarkSettings::default(),
            )
        })
        .map_err(stage_error)?;
    let d = PyDict::new(py);
    for (name, col) in [
        ("t", &h.t),
        ("tau1", &h.tau1),
        ("tau2", &h.tau2),
        ("q1", &h.q1),
        ("q2", &h.q2),
        ("q1dot", &h.q1dot),
        ("q2dot", &h.q2dot),
        ("q1ddot", &h.q1ddot),
        ("q2ddot", &h.q2ddot),
        ("tip_x", &h.tip_x),
        ("tip_y", &h.tip_y),
        ("energy", &h.energy),
        ("work", &h.work),
    ] {
        d.set_item(name, array1(py, col))?;
    }
    d.set_item("newton_iterations", h.newton_iterations)?;
    Ok(d)
}

/// A run on the virtual testbed: the metrics (the CLI's `testbed --json` object) and the
/// 1 kHz servo log.
#[pyclass(module = "flexslew", frozen, name = "TestbedRun")]
pub struct TestbedRun {
    pub inner: flexslew::testbed::TestbedRun,
}

#[pymethods]
impl TestbedRun {
    /// Column names of `log`.
    #[classattr]
    #[allow(non_snake_case)]
    fn LOG_COLUMNS() -> Vec<&'static str> {
        flexslew::testbed::log::COLUMNS
            .iter()
            .map(|c| c.0)
            .collect()
    }

    /// "A", "B" or "C".
    #[getter]
    fn strategy(&self) -> &'static str {
        self.inner.strategy
    }

    /// The trajectory's final time, s.
    #[getter]
    fn t_f(&self) -> f64 {
        self.inner.t_f
    }

    /// The figures of merit as a dict (the CLI's `flexslew testbed --json`).
    #[getter]
    fn metrics(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        json_to_py(py, &self.inner.metrics_json())
    }

    /// The servo log as an (n, 15) array, columns `LOG_COLUMNS`.
    #[getter]
    fn log<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let rows: Vec<Vec<f64>> = self
            .inner
            .log
            .rows
            .iter()
            .map(|r| r.values().to_vec())
            .collect();
        PyArray2::from_vec2(py, &rows).map_err(input_error)
    }

    /// One log column by name (e.g. `run["tip_x"]`).
    fn __getitem__<'py>(&self, py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let cols = flexslew::testbed::log::COLUMNS;
        let j = cols.iter().position(|c| c.0 == name).ok_or_else(|| {
            pyo3::exceptions::PyKeyError::new_err(format!(
                "{name}: the columns are {}",
                flexslew::testbed::log::column_names()
            ))
        })?;
        let v: Vec<f64> = self.inner.log.rows.iter().map(|r| r.values()[j]).collect();
        Ok(PyArray1::from_vec(py, v))
    }

    /// Write the servo log CSV (the input of `identify`).
    fn write_csv(&self, path: std::path::PathBuf) -> PyResult<()> {
        self.inner
            .log
            .write_csv(&path)
            .map_err(|e| input_error(format!("cannot write {}: {e}", path.display())))
    }

    fn __repr__(&self) -> String {
        format!(
            "TestbedRun(strategy {}, t_f={} s, {} log rows)",
            self.inner.strategy,
            self.inner.t_f,
            self.inner.log.rows.len()
        )
    }
}

/// Run `trajectory` on the virtual testbed with strategy "A" (open-loop torques), "B" (PD
/// servos on the trajectory) or "C" (PD servos on `commands`). Settings as in the library
/// (None: its default): `settle_time` s, `seed`, `noise`, `quantization`, `tach_filter`.
#[pyfunction]
#[pyo3(signature = (robot, trajectory, strategy="B", commands=None, *, settle_time=None,
    seed=None, noise=None, quantization=None, tach_filter=None))]
#[allow(clippy::too_many_arguments)]
pub fn testbed(
    py: Python<'_>,
    robot: Option<&Robot>,
    trajectory: &Trajectory,
    strategy: &str,
    commands: Option<&Commands>,
    settle_time: Option<f64>,
    seed: Option<u64>,
    noise: Option<bool>,
    quantization: Option<bool>,
    tach_filter: Option<bool>,
) -> PyResult<TestbedRun> {
    use flexslew::testbed::{run_testbed, Strategy, TestbedSettings};
    let strategy = match (strategy.to_ascii_uppercase().as_str(), commands) {
        ("A", None) => Strategy::A,
        ("B", None) => Strategy::B,
        ("C", Some(c)) => Strategy::C(c.inner.clone()),
        ("C", None) => {
            return Err(input_error(
                "strategy \"C\" needs commands (flexslew.Commands)",
            ))
        }
        ("A" | "B", Some(_)) => {
            return Err(input_error(format!(
                "commands are only used by strategy \"C\" (got {strategy:?})"
            )))
        }
        _ => {
            return Err(input_error(format!(
                "strategy = {strategy:?}: expected \"A\", \"B\" or \"C\""
            )))
        }
    };
    let mut s = TestbedSettings::default();
    if let Some(v) = settle_time {
        s.settle_time = v;
    }
    if let Some(v) = seed {
        s.seed = v;
    }
    if let Some(v) = noise {
        s.noise = v;
    }
    if let Some(v) = quantization {
        s.quantization = v;
    }
    if let Some(v) = tach_filter {
        s.tach_filter = v;
    }
    s.validate().map_err(input_error)?;
    let robot = robot_or_default(robot);
    let tr = &trajectory.inner;
    py.detach(|| run_testbed(&robot, tr, strategy, &s))
        .map(|inner| TestbedRun { inner })
        .map_err(stage_error)
}

/// Fit the servo operator of Eq. (7), θ_m/θ_c = K(s + n0)/(s² + d1 s + d0), to a log: a
/// TestbedRun, a servo log CSV (path or text), or a tuple of 1-d arrays (t, command,
/// measured). `joint` 1 (hub) or 2 (elbow) picks a testbed log's columns; `window`
/// (t0, t1) s limits the fit. Returns the CLI's `identify --json` object as a dict, plus
/// "simulated": the fitted operator's response.
#[pyfunction]
#[pyo3(signature = (log, *, joint=1, window=None))]
pub fn identify<'py>(
    py: Python<'py>,
    log: &Bound<'py, PyAny>,
    joint: u8,
    window: Option<(f64, f64)>,
) -> PyResult<Bound<'py, PyDict>> {
    use flexslew::identify::{IdentifySettings, LogColumns, ServoLog};
    if !(1..=2).contains(&joint) {
        return Err(input_error(format!(
            "joint = {joint}: expected 1 (hub) or 2 (elbow)"
        )));
    }
    let cols = LogColumns::for_joint(joint);
    let servo_log = if let Ok(run) = log.cast::<TestbedRun>() {
        let bytes = run.get().inner.log.to_csv_bytes().map_err(stage_error)?;
        let text = String::from_utf8_lossy(&bytes).into_owned();
        ServoLog::from_csv_str(&text, "testbed run", &cols).map_err(input_error)?
    } else if let Ok((t, c, m)) = log.extract::<(Vec<f64>, Vec<f64>, Vec<f64>)>() {
        ServoLog::new(t, c, m, "log arrays").map_err(input_error)?
    } else {
        let (text, origin) = path_or_text(log, "servo log")?;
        ServoLog::from_csv_str(&text, &origin, &cols).map_err(input_error)?
    };
    let settings = IdentifySettings {
        window,
        ..Default::default()
    };
    settings.validate().map_err(input_error)?;
    let fit = py
        .detach(|| flexslew::identify::identify(&servo_log, &settings))
        .map_err(stage_error)?;
    let d = json_to_py(py, &fit.to_json())?
        .into_bound(py)
        .cast_into::<PyDict>()?;
    d.set_item("simulated", array1(py, &fit.simulated))?;
    d.set_item("joint", joint)?;
    Ok(d)
}

fn tf(v: (f64, f64, f64, f64), what: &str) -> PyResult<flexslew::identify::TransferFunction> {
    let tf = flexslew::identify::TransferFunction {
        k: v.0,
        n0: v.1,
        d1: v.2,
        d0: v.3,
    };
    tf.validate()
        .map_err(|e| input_error(format!("{what}: {e}")))?;
    if tf.n0 <= 0.0 {
        return Err(input_error(format!(
            "{what}: n0 = {} must be > 0 (a zero in the left half plane) to invert",
            tf.n0
        )));
    }
    Ok(tf)
}

/// The servo commands for `trajectory`: the hub through the inverse of `hub_tf` (K, n0,
/// d1, d0 of Eq. 7) or, with `servo_model=True`, both joints through the inverse of the
/// robot's servo loops; the elbow through `elbow_tf` (inverse in its active window),
/// `elbow_versine` (K2, Omega, t0 of Eq. 9) or left optimal. `smoothing_s` and
/// `elbow_threshold` as in the library (None: its default). Returns {"commands": Commands,
/// "elbow_window_s", "tail_s", "trajectory_samples", "tau2_max"}.
#[pyfunction]
#[pyo3(signature = (robot, trajectory, *, hub_tf=None, servo_model=false, elbow_tf=None,
    elbow_versine=None, smoothing_s=None, elbow_threshold=None))]
#[allow(clippy::too_many_arguments)]
pub fn precompensate<'py>(
    py: Python<'py>,
    robot: Option<&Robot>,
    trajectory: &Trajectory,
    hub_tf: Option<(f64, f64, f64, f64)>,
    servo_model: bool,
    elbow_tf: Option<(f64, f64, f64, f64)>,
    elbow_versine: Option<(f64, f64, f64)>,
    smoothing_s: Option<f64>,
    elbow_threshold: Option<f64>,
) -> PyResult<Bound<'py, PyDict>> {
    use flexslew::precompensate::{ElbowMethod, HubMethod, PrecompSettings, ServoModel, Versine};
    let robot = robot_or_default(robot);
    if servo_model && (hub_tf.is_some() || elbow_tf.is_some() || elbow_versine.is_some()) {
        return Err(input_error(
            "servo_model=True inverts both servo loops: give no hub_tf, elbow_tf or elbow_versine",
        ));
    }
    if elbow_tf.is_some() && elbow_versine.is_some() {
        return Err(input_error("give elbow_tf or elbow_versine, not both"));
    }
    let hub = match (servo_model, hub_tf) {
        (true, _) => HubMethod::ServoModel(ServoModel::of(&robot, 0)),
        (false, Some(v)) => HubMethod::Inverse(tf(v, "hub_tf")?),
        (false, None) => {
            return Err(input_error(
                "the hub needs an operator: hub_tf=(K, n0, d1, d0) (Eq. 7, e.g. from identify) or servo_model=True",
            ))
        }
    };
    let elbow = match (servo_model, elbow_tf, elbow_versine) {
        (true, _, _) => ElbowMethod::ServoModel(ServoModel::of(&robot, 1)),
        (false, Some(v), _) => ElbowMethod::WindowInverse(tf(v, "elbow_tf")?),
        (false, None, Some((k2, omega, t0))) => {
            let v = Versine { k2, omega, t0 };
            v.validate().map_err(input_error)?;
            ElbowMethod::Versine(v)
        }
        (false, None, None) => ElbowMethod::Optimal,
    };
    let mut settings = PrecompSettings::for_robot(&robot);
    if let Some(v) = smoothing_s {
        settings.smoothing_s = v;
    }
    if let Some(v) = elbow_threshold {
        settings.elbow_threshold = v;
    }
    settings.validate().map_err(input_error)?;
    let tr = &trajectory.inner;
    let p = py
        .detach(|| flexslew::precompensate::precompensate(tr, &hub, &elbow, &settings))
        .map_err(stage_error)?;
    let d = PyDict::new(py);
    d.set_item("elbow_window_s", p.elbow_window)?;
    d.set_item("tail_s", p.tail_s)?;
    d.set_item("trajectory_samples", p.trajectory_samples)?;
    d.set_item("tau2_max", p.tau2_max)?;
    d.set_item("commands", Commands { inner: p.commands })?;
    Ok(d)
}

/// The whole pipeline (optimize, testbed A and B, identify, precompensate, testbed C) into
/// the folder `out` (written as a whole at the end); returns the summary (`summary.json`)
/// as a dict. `report`: also the HTML report and figures (needs a build with plotting;
/// this package's is without, so False). `keep_going`: run the later stages on an
/// infeasible optimum. Ctrl-C stops it at the next step (KeyboardInterrupt, nothing
/// written).
#[pyfunction]
#[pyo3(signature = (robot, out, *, keep_going=false))]
pub fn run(
    py: Python<'_>,
    robot: Option<&Robot>,
    out: std::path::PathBuf,
    keep_going: bool,
) -> PyResult<Py<PyAny>> {
    use flexslew::pipeline::{run_pipeline, summary_json, PipelineSettings};
    let robot = robot_or_default(robot);
    let settings = PipelineSettings {
        report: false,
        continue_infeasible: keep_going,
        ..PipelineSettings::default()
    };
    let result = interruptible(py, |stop| {
        run_pipeline(&robot, &settings, &out, &mut |_| action(stop))
    })?;
    let r = result.map_err(stage_error)?;
    json_to_py(py, &summary_json(&r))
}
