//! The Python extension `flexslew._flexslew` (PyO3): the library's stages as functions and
//! classes, numpy arrays in and out, the library's errors as Python exceptions. The Python
//! package `flexslew` (python/flexslew) re-exports everything here with its type stubs.

mod convert;
mod plan;
mod robot;
mod series;
mod stages;

use pyo3::prelude::*;

pyo3::create_exception!(
    flexslew,
    FlexslewError,
    pyo3::exceptions::PyException,
    "Any error of flexslew; the message is the library's."
);
pyo3::create_exception!(
    flexslew,
    RobotFileError,
    FlexslewError,
    "A robot file that cannot be read or is invalid: attributes `origin`, `line` (1-based, \
     or None), `field` (e.g. `chain[1].length`, empty for a TOML syntax error) and `reason`."
);
pyo3::create_exception!(
    flexslew,
    InputError,
    FlexslewError,
    "A setting, argument or input file the library does not accept (the message names it \
     and what is accepted)."
);
pyo3::create_exception!(
    flexslew,
    PlanError,
    FlexslewError,
    "The minimum-time problem could not be set up or solved (e.g. a point outside the \
     workspace, torque limits too small, no feasible final time)."
);
pyo3::create_exception!(
    flexslew,
    StageError,
    FlexslewError,
    "A testbed, identification, precompensation or pipeline run that failed."
);

#[pymodule]
fn _flexslew(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("FlexslewError", py.get_type::<FlexslewError>())?;
    m.add("RobotFileError", py.get_type::<RobotFileError>())?;
    m.add("InputError", py.get_type::<InputError>())?;
    m.add("PlanError", py.get_type::<PlanError>())?;
    m.add("StageError", py.get_type::<StageError>())?;
    m.add_class::<robot::Robot>()?;
    m.add_class::<series::Trajectory>()?;
    m.add_class::<series::Commands>()?;
    m.add_class::<plan::OptimizeResult>()?;
    m.add_class::<stages::TestbedRun>()?;
    m.add_function(wrap_pyfunction!(plan::optimize, m)?)?;
    m.add_function(wrap_pyfunction!(plan::optimize_defaults, m)?)?;
    m.add_function(wrap_pyfunction!(stages::modes, m)?)?;
    m.add_function(wrap_pyfunction!(stages::simulate, m)?)?;
    m.add_function(wrap_pyfunction!(stages::testbed, m)?)?;
    m.add_function(wrap_pyfunction!(stages::identify, m)?)?;
    m.add_function(wrap_pyfunction!(stages::precompensate, m)?)?;
    m.add_function(wrap_pyfunction!(stages::run, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
