//! JSON values to Python objects, library errors to Python exceptions, and long calls run
//! without the GIL that Ctrl-C stops.

use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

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

/// Run `work` on a thread of its own without the GIL, while the calling thread (the main
/// thread, for Ctrl-C) waits and, every 50 ms, takes the GIL briefly to run Python's
/// signal handlers. When one raises (KeyboardInterrupt), the flag passed to `work` is set
/// (its progress callback answers `Stop`), and that exception is returned once `work` has
/// ended. A panic in `work` is carried on to PyO3 (a PanicException).
pub fn interruptible<T, F>(py: Python<'_>, work: F) -> PyResult<T>
where
    F: FnOnce(&AtomicBool) -> T + Send,
    T: Send,
{
    let stop = AtomicBool::new(false);
    let (joined, error) = py.detach(|| {
        let waiter = std::thread::current();
        std::thread::scope(|s| {
            let stop = &stop;
            let handle = s.spawn(move || {
                let v = work(stop);
                waiter.unpark();
                v
            });
            let mut error = None;
            while !handle.is_finished() {
                std::thread::park_timeout(Duration::from_millis(50));
                if error.is_none() && !handle.is_finished() {
                    if let Err(e) = Python::attach(|py| py.check_signals()) {
                        stop.store(true, Ordering::SeqCst);
                        error = Some(e);
                    }
                }
            }
            (handle.join(), error)
        })
    });
    let value = joined.unwrap_or_else(|panic| std::panic::resume_unwind(panic));
    match error {
        Some(e) => Err(e),
        None => Ok(value),
    }
}

/// The progress callbacks' answer from the flag of [`interruptible`].
pub fn action(stop: &AtomicBool) -> flexslew::rqp::Action {
    match stop.load(Ordering::SeqCst) {
        true => flexslew::rqp::Action::Stop,
        false => flexslew::rqp::Action::Continue,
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
