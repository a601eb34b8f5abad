//! `flexslew.Robot`: a validated robot, from the embedded default or a robot file.

use crate::convert::{input_error, path_or_text};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

/// A validated robot: the arm, motors, servos, sensors, truth model and maneuver.
///
/// `Robot.default()` is the embedded Sandia arm; `Robot.from_toml(path_or_text)` reads a
/// robot file (errors: `RobotFileError` naming the file, line and field); `to_toml()`
/// writes it back. Immutable: `with_overrides({...})` makes a changed copy.
#[pyclass(module = "flexslew", frozen, name = "Robot")]
#[derive(Clone)]
pub struct Robot {
    pub inner: flexslew::Robot,
}

pub fn robot_file_error(py: Python<'_>, e: &flexslew::robot::RobotFileError) -> PyErr {
    let err = crate::RobotFileError::new_err(e.to_string());
    let v = err.value(py);
    let _ = v.setattr("origin", e.origin.clone());
    let _ = v.setattr("line", e.line);
    let _ = v.setattr("field", e.field.clone());
    let _ = v.setattr("reason", e.message.clone());
    err
}

#[pymethods]
impl Robot {
    /// The embedded default robot: the Sandia two-link flexible arm.
    #[staticmethod]
    fn default() -> Robot {
        Robot {
            inner: flexslew::Robot::sandia(),
        }
    }

    /// Read a robot file: a path (str or os.PathLike) or the TOML text itself (a str with a
    /// newline or `=`). Raises RobotFileError (file, line, field and what is accepted).
    #[staticmethod]
    fn from_toml(py: Python<'_>, source: &Bound<'_, PyAny>) -> PyResult<Robot> {
        let (text, origin) = path_or_text(source, "robot file")?;
        flexslew::Robot::from_toml_str(&text, &origin)
            .map(|inner| Robot { inner })
            .map_err(|e| robot_file_error(py, &e))
    }

    /// This robot as robot-file text (every section written out); `from_toml` reads it
    /// back to an equal robot.
    fn to_toml(&self) -> String {
        self.inner.to_toml_string()
    }

    /// A copy with robot-file values replaced, e.g. `{"maneuver.start": [0.7, -0.4],
    /// "motor.hub.torque_max": 5.0, "tip_mass": 0.2}`: dotted paths into the robot file
    /// (checked by the file's rules; an unknown field is refused) and `tip_mass`, kg.
    fn with_overrides(&self, py: Python<'_>, overrides: &Bound<'_, PyDict>) -> PyResult<Robot> {
        use flexslew::sweep::overrides::{apply, parse_base, Target};
        let base =
            parse_base(&self.inner.to_toml_string(), &self.inner.name).map_err(input_error)?;
        let json = py.import("json")?;
        let mut list = Vec::new();
        for (k, v) in overrides.iter() {
            let key: String = k.extract()?;
            let text: String = json.getattr("dumps")?.call1((v,))?.extract()?;
            let value: toml::Value = serde_json::from_str::<serde_json::Value>(&text)
                .map_err(input_error)
                .and_then(|j| json_to_toml(&key, &j))?;
            list.push((Target::parse(&key), value));
        }
        apply(&base, &self.inner.name, &list)
            .map(|inner| Robot { inner })
            .map_err(|e| match e {
                flexslew::sweep::overrides::OverrideError::Robot(r) => robot_file_error(py, &r),
                e => input_error(e),
            })
    }

    /// The robot's name.
    #[getter]
    fn name(&self) -> String {
        self.inner.name.clone()
    }

    /// Total arm length, m.
    #[getter]
    fn length(&self) -> f64 {
        self.inner.length()
    }

    /// The maneuver: {"start": (x, y), "end": (x, y), "elbow": "positive" | "negative"}, m.
    #[getter]
    fn maneuver<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let m = self.inner.maneuver;
        let d = PyDict::new(py);
        d.set_item("start", (m.start[0], m.start[1]))?;
        d.set_item("end", (m.end[0], m.end[1]))?;
        d.set_item(
            "elbow",
            match m.elbow {
                flexslew::robot::ElbowBranch::Positive => "positive",
                flexslew::robot::ElbowBranch::Negative => "negative",
            },
        )?;
        Ok(d)
    }

    /// Hub and elbow torque limits, N·m.
    #[getter]
    fn torque_max(&self) -> (f64, f64) {
        (
            self.inner.motors[0].torque_max,
            self.inner.motors[1].torque_max,
        )
    }

    /// Hub and elbow PD gains ((kp, kd), (kp, kd)), N·m/rad and N·m·s/rad.
    #[getter]
    fn servo_gains(&self) -> ((f64, f64), (f64, f64)) {
        let s = &self.inner.servos;
        ((s[0].kp, s[0].kd), (s[1].kp, s[1].kd))
    }

    fn __eq__(&self, other: &Robot) -> bool {
        self.inner == other.inner
    }

    fn __repr__(&self) -> String {
        let m = self.inner.maneuver;
        format!(
            "Robot({:?}, length={} m, maneuver ({}, {}) -> ({}, {}) m)",
            self.inner.name,
            self.inner.length(),
            m.start[0],
            m.start[1],
            m.end[0],
            m.end[1]
        )
    }

    /// Pickled as its robot file (for multiprocessing and Dask).
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        let cls = py.get_type::<Robot>();
        let f = cls.getattr("from_toml")?;
        PyTuple::new(
            py,
            [
                f.into_any(),
                PyTuple::new(py, [self.inner.to_toml_string()])?.into_any(),
            ],
        )
    }
}

/// A JSON value (from Python) as a TOML value; null is refused.
fn json_to_toml(key: &str, v: &serde_json::Value) -> PyResult<toml::Value> {
    use serde_json::Value as J;
    Ok(match v {
        J::Bool(b) => toml::Value::Boolean(*b),
        J::Number(n) => match n.as_i64() {
            Some(i) => toml::Value::Integer(i),
            None => toml::Value::Float(n.as_f64().unwrap_or(f64::NAN)),
        },
        J::String(s) => toml::Value::String(s.clone()),
        J::Array(a) => toml::Value::Array(
            a.iter()
                .map(|x| json_to_toml(key, x))
                .collect::<PyResult<_>>()?,
        ),
        J::Object(o) => toml::Value::Table(
            o.iter()
                .map(|(k, x)| Ok((k.clone(), json_to_toml(key, x)?)))
                .collect::<PyResult<_>>()?,
        ),
        J::Null => {
            return Err(crate::InputError::new_err(format!(
                "override `{key}`: None is not a robot-file value"
            )))
        }
    })
}
