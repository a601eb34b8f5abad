//! `flexslew.optimize`: the minimum-time trajectory, its settings as keyword arguments
//! (None: the library's default, see `optimize_defaults()`), and its result.

use crate::convert::{action, float_array, input_error, interruptible, json_to_py};
use crate::robot::Robot;
use crate::series::Trajectory;
use flexslew::plan::{Interpolation, OptimizeSettings, PathTolerance, RestCondition};
use numpy::{PyArray1, PyArray2, PyReadonlyArray1};
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// The result of `optimize`: typed arrays and the summary (the CLI's `optimize --json`
/// object, as a dict in `summary`; every summary field is also an attribute, e.g.
/// `result.t_f`, `result.path_rms_m`, so fields added by the library appear here too).
#[pyclass(module = "flexslew", frozen, name = "OptimizeResult")]
pub struct OptimizeResult {
    pub inner: flexslew::plan::OptimizeResult,
    summary: Py<PyDict>,
}

#[pymethods]
impl OptimizeResult {
    /// The summary as a dict (the CLI's `flexslew optimize --json` object).
    #[getter]
    fn summary(&self, py: Python<'_>) -> Py<PyDict> {
        self.summary.clone_ref(py)
    }

    /// The summary as JSON text.
    fn to_json(&self) -> String {
        self.inner.summary_json().to_string()
    }

    /// The decision vector (t_f, free α knots of the hub, of the elbow).
    #[getter]
    fn x<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.inner.x)
    }

    /// Full knot vectors of α (ends included), rows hub and elbow, rad: shape (2, knots).
    #[getter]
    fn knots<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        PyArray2::from_vec2(py, &self.inner.knots).map_err(input_error)
    }

    /// The decision as in `decision.json` (t_f, knots_hub, knots_elbow, x).
    #[getter]
    fn decision(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        json_to_py(py, &self.inner.decision_json())
    }

    /// The optimal motion at the output rate.
    #[getter]
    fn trajectory(&self) -> Trajectory {
        Trajectory {
            inner: self.inner.trajectory.clone(),
        }
    }

    /// Every constraint row at the optimum as {name: value}.
    #[getter]
    fn constraints<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (n, v) in &self.inner.constraints {
            d.set_item(n, v)?;
        }
        Ok(d)
    }

    fn __getitem__<'py>(&self, py: Python<'py>, key: &str) -> PyResult<Bound<'py, PyAny>> {
        self.summary.bind(py).as_any().get_item(key)
    }

    fn __getattr__<'py>(&self, py: Python<'py>, key: &str) -> PyResult<Bound<'py, PyAny>> {
        match self.summary.bind(py).get_item(key)? {
            Some(v) => Ok(v),
            None => Err(pyo3::exceptions::PyAttributeError::new_err(format!(
                "OptimizeResult has no attribute or summary field `{key}`"
            ))),
        }
    }

    fn __dir__(&self, py: Python<'_>) -> PyResult<Vec<String>> {
        let mut names: Vec<String> = [
            "summary",
            "to_json",
            "x",
            "knots",
            "decision",
            "trajectory",
            "constraints",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        for k in self.summary.bind(py).keys() {
            names.push(k.extract()?);
        }
        Ok(names)
    }

    fn __repr__(&self) -> String {
        format!(
            "OptimizeResult({}, t_f={} s, rigid bound {} s)",
            self.inner.status.name(),
            self.inner.t_f,
            self.inner.rigid_bound_t_f
        )
    }
}

/// The settings from the defaults and the keyword arguments.
#[allow(clippy::too_many_arguments)]
pub fn settings(
    knots: Option<usize>,
    steps: Option<usize>,
    rest: Option<&str>,
    cutoff_hz: Option<f64>,
    modal_joint_rates: Option<bool>,
    path_rms: Option<f64>,
    interpolation: Option<&str>,
    sqp_iterations: Option<usize>,
    rqp_iterations: Option<usize>,
    feasibility_tolerance: Option<f64>,
    guess_torque_fractions: Option<Vec<f64>>,
    rigid_grid: Option<usize>,
    max_final_time: Option<f64>,
    vibration_window: Option<f64>,
    output_rate_hz: Option<f64>,
) -> PyResult<OptimizeSettings> {
    let mut s = OptimizeSettings::default();
    if let Some(v) = knots {
        s.knots = v;
    }
    if let Some(v) = steps {
        s.fix_steps(v);
    }
    if let Some(v) = rest {
        s.rest = v
            .parse::<RestCondition>()
            .map_err(|e| crate::InputError::new_err(format!("rest = {v:?}: {e}")))?;
    }
    if let Some(v) = cutoff_hz {
        s.fix_cutoff(v);
    }
    if let Some(v) = modal_joint_rates {
        s.modal_joint_rates = v;
    }
    if let Some(v) = path_rms {
        s.path = PathTolerance::Rms(v);
    }
    if let Some(v) = interpolation {
        s.interpolation = match v {
            "linear" => Interpolation::Linear,
            "cubic" => Interpolation::Cubic,
            _ => {
                return Err(crate::InputError::new_err(format!(
                    "interpolation = {v:?}: expected \"linear\" or \"cubic\""
                )))
            }
        };
    }
    if let Some(v) = sqp_iterations {
        s.sqp.max_iterations = v;
    }
    if let Some(v) = rqp_iterations {
        s.rqp_iterations = v;
    }
    if let Some(v) = feasibility_tolerance {
        s.feasibility_tolerance = v;
    }
    if let Some(v) = guess_torque_fractions {
        s.guess_torque_fractions = v;
    }
    if let Some(v) = rigid_grid {
        s.rigid_grid = v;
    }
    if let Some(v) = max_final_time {
        s.max_final_time = v;
    }
    if let Some(v) = vibration_window {
        s.vibration_window = v;
    }
    if let Some(v) = output_rate_hz {
        s.output_rate_hz = v;
    }
    s.validate()
        .map_err(|e| crate::InputError::new_err(e.to_string()))?;
    Ok(s)
}

/// The library's default settings of `optimize`, by keyword.
#[pyfunction]
pub fn optimize_defaults(py: Python<'_>) -> PyResult<Py<PyAny>> {
    let s = OptimizeSettings::default();
    let path_rms = match s.path {
        PathTolerance::Rms(v) => serde_json::json!(v),
        PathTolerance::Integral(_) => serde_json::Value::Null,
    };
    json_to_py(
        py,
        &serde_json::json!({
            "knots": s.knots,
            "steps": s.steps,
            "rest": s.rest.name(),
            "cutoff_hz": s.cutoff_hz,
            "modal_joint_rates": s.modal_joint_rates,
            "path_rms": path_rms,
            "interpolation": match s.interpolation { Interpolation::Linear => "linear", Interpolation::Cubic => "cubic" },
            "sqp_iterations": s.sqp.max_iterations,
            "rqp_iterations": s.rqp_iterations,
            "feasibility_tolerance": s.feasibility_tolerance,
            "guess_torque_fractions": s.guess_torque_fractions,
            "rigid_grid": s.rigid_grid,
            "max_final_time": s.max_final_time,
            "vibration_window": s.vibration_window,
            "output_rate_hz": s.output_rate_hz,
        }),
    )
}

/// Solve the minimum-time problem for the robot's maneuver (the library's `optimize`; with
/// `warm_start`, an earlier result's decision vector `x`, its `optimize_from`).
///
/// Runs without the GIL; Ctrl-C stops it at the solver's next iteration and raises
/// KeyboardInterrupt. Raises PlanError when the problem cannot be set up or has no
/// feasible point (the library's message), InputError for a bad setting. A solve that ran
/// is returned whatever its status (`result.status`: converged, feasible or infeasible).
#[pyfunction]
#[pyo3(signature = (robot=None, *, knots=None, steps=None, rest=None, cutoff_hz=None,
    modal_joint_rates=None, path_rms=None, interpolation=None, sqp_iterations=None,
    rqp_iterations=None, feasibility_tolerance=None, guess_torque_fractions=None,
    rigid_grid=None, max_final_time=None, vibration_window=None, output_rate_hz=None,
    warm_start=None))]
#[allow(clippy::too_many_arguments)]
pub fn optimize(
    py: Python<'_>,
    robot: Option<&Robot>,
    knots: Option<usize>,
    steps: Option<usize>,
    rest: Option<&str>,
    cutoff_hz: Option<f64>,
    modal_joint_rates: Option<bool>,
    path_rms: Option<f64>,
    interpolation: Option<&str>,
    sqp_iterations: Option<usize>,
    rqp_iterations: Option<usize>,
    feasibility_tolerance: Option<f64>,
    guess_torque_fractions: Option<Vec<f64>>,
    rigid_grid: Option<usize>,
    max_final_time: Option<f64>,
    vibration_window: Option<f64>,
    output_rate_hz: Option<f64>,
    warm_start: Option<&Bound<'_, PyAny>>,
) -> PyResult<OptimizeResult> {
    let s = settings(
        knots,
        steps,
        rest,
        cutoff_hz,
        modal_joint_rates,
        path_rms,
        interpolation,
        sqp_iterations,
        rqp_iterations,
        feasibility_tolerance,
        guess_torque_fractions,
        rigid_grid,
        max_final_time,
        vibration_window,
        output_rate_hz,
    )?;
    let robot = robot.map_or_else(flexslew::Robot::sandia, |r| r.inner.clone());
    let warm: Option<Vec<f64>> = match warm_start {
        Some(w) => {
            let a: PyReadonlyArray1<'_, f64> = float_array(w, "warm_start")?.extract()?;
            Some(a.as_array().to_vec())
        }
        None => None,
    };
    let result = interruptible(py, |stop| {
        let mut progress = |_: &flexslew::plan::Progress| action(stop);
        match &warm {
            Some(x0) => flexslew::plan::optimize_from(&robot, &s, x0, &mut progress),
            None => flexslew::plan::optimize(&robot, &s, &mut progress),
        }
    })?;
    let inner = result.map_err(|e| crate::PlanError::new_err(e.to_string()))?;
    let summary = json_to_py(py, &inner.summary_json())?
        .into_bound(py)
        .cast_into::<PyDict>()?
        .unbind();
    Ok(OptimizeResult { inner, summary })
}
