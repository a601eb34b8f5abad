//! JSON values to Python objects, library errors to Python exceptions, and Ctrl-C polling
//! from inside long calls that run without the GIL.

use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use std::time::{Duration, Instant};

/// A JSON value as Python objects (dict, list, float, int, str, bool, None).
pub fn json_to_py(py: Python<'_>, v: &serde_json::Value) -> PyResult<Py<PyAny>> {
    use serde_json::Value;
    Ok(match v {
        Value::Null => py.None(),
        Value::Bool(b) => b.into_pyobject(py)?.to_owned().into_any().unbind(),
        Value::Number(n) => match (n.as_i64(), n.as_u64()) {
            (Some(i), _) => i.into_pyobject(py)?.into_any().unbind(),
            (None, Some(u)) => u.into_pyobject(py)?.into_any().unbind(),
            _ => n
                .as_f64()
                .unwrap_or(f64::NAN)
                .into_pyobject(py)?
                .into_any()
                .unbind(),
        },
        Value::String(s) => s.into_pyobject(py)?.into_any().unbind(),
        Value::Array(a) => {
            let list = PyList::empty(py);
            for x in a {
                list.append(json_to_py(py, x)?)?;
            }
            list.into_any().unbind()
        }
        Value::Object(o) => {
            let d = PyDict::new(py);
            for (k, x) in o {
                d.set_item(k, json_to_py(py, x)?)?;
            }
            d.into_any().unbind()
        }
    })
}

/// A library error as `InputError` with its message.
pub fn input_error(e: impl std::fmt::Display) -> PyErr {
    crate::InputError::new_err(e.to_string())
}

/// A library error as `StageError` with its message.
pub fn stage_error(e: impl std::fmt::Display) -> PyErr {
    crate::StageError::new_err(e.to_string())
}

/// Polls Python's signal handlers (Ctrl-C) from a progress callback that runs without the
/// GIL: the GIL is taken for the check only, at most every `every`; once a handler raised,
/// the flag stays set and every later poll says stop.
pub struct Interrupt {
    pub error: Option<PyErr>,
    last: Instant,
    every: Duration,
}

impl Interrupt {
    pub fn new() -> Interrupt {
        Interrupt {
            error: None,
            last: Instant::now(),
            every: Duration::from_millis(50),
        }
    }

    /// `Stop` once Ctrl-C (or any signal handler raising) was seen.
    pub fn poll(&mut self) -> flexslew::rqp::Action {
        if self.error.is_none() && self.last.elapsed() >= self.every {
            self.last = Instant::now();
            if let Err(e) = Python::attach(|py| py.check_signals()) {
                self.error = Some(e);
            }
        }
        match self.error {
            Some(_) => flexslew::rqp::Action::Stop,
            None => flexslew::rqp::Action::Continue,
        }
    }

    /// The signal handler's exception (KeyboardInterrupt), if one was raised.
    pub fn check(self) -> PyResult<()> {
        match self.error {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }
}

/// A path or text argument: `os.PathLike` or a `str` naming a file is read; other `str`
/// (one with a newline or `=`) is the text itself. Returns (text, origin for messages).
pub fn path_or_text(arg: &Bound<'_, PyAny>, what: &str) -> PyResult<(String, String)> {
    let py = arg.py();
    let os = py.import("os")?;
    let is_pathlike = arg.is_instance(&os.getattr("PathLike")?)?;
    let s: Option<String> = if is_pathlike {
        None
    } else {
        Some(arg.extract::<String>().map_err(|_| {
            crate::InputError::new_err(format!(
                "{what}: expected a path (str or os.PathLike) or the text itself, got {}",
                arg.get_type()
                    .name()
                    .map(|n| n.to_string())
                    .unwrap_or_default()
            ))
        })?)
    };
    match s {
        Some(text) if text.contains('\n') || text.contains('=') => Ok((text, "<string>".into())),
        _ => {
            let path: std::path::PathBuf = os.getattr("fspath")?.call1((arg,))?.extract()?;
            let text = py.detach(|| flexslew::io::read_text(&path)).map_err(|e| {
                crate::InputError::new_err(format!(
                    "cannot read {what} {}: {}",
                    path.display(),
                    e.error
                ))
            })?;
            Ok((text, path.display().to_string()))
        }
    }
}

/// Any array-like (ndarray, list of lists, ...) as a C-contiguous float64 numpy array.
pub fn float_array<'py>(obj: &Bound<'py, PyAny>, what: &str) -> PyResult<Bound<'py, PyAny>> {
    let np = obj.py().import("numpy")?;
    np.call_method1("ascontiguousarray", (obj, "float64"))
        .map_err(|e| crate::InputError::new_err(format!("{what}: not an array of numbers ({e})")))
}
