//! `flexslew.Trajectory` and `flexslew.Commands`: the sampled histories passed between the
//! stages, as numpy arrays (columns in SI units, as in their CSV files).

use crate::convert::{float_array, input_error, path_or_text};
use numpy::{PyArray1, PyArray2, PyReadonlyArray2};
use pyo3::prelude::*;

fn to_2d<'py, const N: usize>(
    py: Python<'py>,
    rows: impl Iterator<Item = [f64; N]>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let rows: Vec<Vec<f64>> = rows.map(|r| r.to_vec()).collect();
    if rows.is_empty() {
        return Ok(PyArray2::zeros(py, [0, N], false));
    }
    PyArray2::from_vec2(py, &rows).map_err(input_error)
}

/// CSV text (header `columns`) of an (n, len(columns)) array, for the library's readers
/// and their checks (shortest round-trip digits: the values are kept exactly).
fn array_csv(a: &PyReadonlyArray2<'_, f64>, columns: &[&str], what: &str) -> PyResult<String> {
    let v = a.as_array();
    if v.ncols() != columns.len() {
        return Err(crate::InputError::new_err(format!(
            "{what}: an array of shape (n, {}) with columns {} expected, got shape ({}, {})",
            columns.len(),
            columns.join(", "),
            v.nrows(),
            v.ncols()
        )));
    }
    let mut s = columns.join(",");
    s.push('\n');
    for row in v.rows() {
        let cells: Vec<String> = row.iter().map(|x| format!("{x:?}")).collect();
        s.push_str(&cells.join(","));
        s.push('\n');
    }
    Ok(s)
}

/// A trajectory on a uniform time grid: columns t, tau1, tau2, q1, q2, q1dot, q2dot,
/// q1ddot, q2ddot, tip_x, tip_y (s, N·m, rad, rad/s, rad/s², m).
#[pyclass(module = "flexslew", frozen, name = "Trajectory")]
#[derive(Clone)]
pub struct Trajectory {
    pub inner: flexslew::trajectory::Trajectory,
}

#[pymethods]
impl Trajectory {
    /// Column names of `array`.
    #[classattr]
    const COLUMNS: [&'static str; 11] = [
        "t", "tau1", "tau2", "q1", "q2", "q1dot", "q2dot", "q1ddot", "q2ddot", "tip_x", "tip_y",
    ];

    /// Read a trajectory CSV (a path, or the CSV text itself).
    #[staticmethod]
    fn from_csv(source: &Bound<'_, PyAny>) -> PyResult<Trajectory> {
        let (text, origin) = path_or_text(source, "trajectory")?;
        flexslew::trajectory::Trajectory::from_csv_str(&text, &origin)
            .map(|inner| Trajectory { inner })
            .map_err(input_error)
    }

    /// From an (n, 11) array with the columns of `COLUMNS` (checked as a file is).
    #[staticmethod]
    fn from_array(array: &Bound<'_, PyAny>) -> PyResult<Trajectory> {
        let array: PyReadonlyArray2<'_, f64> = float_array(array, "trajectory")?.extract()?;
        let text = array_csv(&array, &Self::COLUMNS, "trajectory")?;
        flexslew::trajectory::Trajectory::from_csv_str(&text, "trajectory array")
            .map(|inner| Trajectory { inner })
            .map_err(input_error)
    }

    /// Write the trajectory CSV.
    fn write_csv(&self, path: std::path::PathBuf) -> PyResult<()> {
        self.inner.write_csv(&path).map_err(|e| {
            crate::InputError::new_err(format!("cannot write {}: {e}", path.display()))
        })
    }

    /// The samples as an (n, 11) array, columns `COLUMNS`.
    #[getter]
    fn array<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        to_2d(py, self.inner.samples.iter().map(|s| s.values()))
    }

    /// Duration (last sample's time), s.
    #[getter]
    fn duration(&self) -> f64 {
        self.inner.duration()
    }

    /// One column by name (e.g. `tr["tau1"]`), as a 1-d array.
    fn __getitem__<'py>(&self, py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let j = Self::COLUMNS
            .iter()
            .position(|c| *c == name)
            .ok_or_else(|| {
                pyo3::exceptions::PyKeyError::new_err(format!(
                    "{name}: the columns are {}",
                    Self::COLUMNS.join(", ")
                ))
            })?;
        let v: Vec<f64> = self.inner.samples.iter().map(|s| s.values()[j]).collect();
        Ok(PyArray1::from_vec(py, v))
    }

    fn __len__(&self) -> usize {
        self.inner.samples.len()
    }

    fn __repr__(&self) -> String {
        format!(
            "Trajectory({} samples, {} s)",
            self.inner.samples.len(),
            self.inner.duration()
        )
    }
}

/// Joint commands of the servos: columns t, q1c, q1cdot, q2c, q2cdot (s, rad, rad/s).
#[pyclass(module = "flexslew", frozen, name = "Commands")]
#[derive(Clone)]
pub struct Commands {
    pub inner: flexslew::commands::JointCommands,
}

#[pymethods]
impl Commands {
    /// Column names of `array`.
    #[classattr]
    const COLUMNS: [&'static str; 5] = ["t", "q1c", "q1cdot", "q2c", "q2cdot"];

    /// Read a command CSV (a path, or the CSV text itself).
    #[staticmethod]
    fn from_csv(source: &Bound<'_, PyAny>) -> PyResult<Commands> {
        let (text, origin) = path_or_text(source, "commands")?;
        flexslew::commands::JointCommands::from_csv_str(&text, &origin)
            .map(|inner| Commands { inner })
            .map_err(input_error)
    }

    /// From an (n, 5) array with the columns of `COLUMNS`.
    #[staticmethod]
    fn from_array(array: &Bound<'_, PyAny>) -> PyResult<Commands> {
        let array: PyReadonlyArray2<'_, f64> = float_array(array, "commands")?.extract()?;
        let text = array_csv(&array, &Self::COLUMNS, "commands")?;
        flexslew::commands::JointCommands::from_csv_str(&text, "commands array")
            .map(|inner| Commands { inner })
            .map_err(input_error)
    }

    /// Write the command CSV.
    fn write_csv(&self, path: std::path::PathBuf) -> PyResult<()> {
        self.inner.write_csv(&path).map_err(|e| {
            crate::InputError::new_err(format!("cannot write {}: {e}", path.display()))
        })
    }

    /// The samples as an (n, 5) array, columns `COLUMNS`.
    #[getter]
    fn array<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        to_2d(py, self.inner.samples.iter().map(|s| s.values()))
    }

    fn __len__(&self) -> usize {
        self.inner.samples.len()
    }

    fn __repr__(&self) -> String {
        format!("Commands({} samples)", self.inner.samples.len())
    }
}
