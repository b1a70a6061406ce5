//! The one error type of the bindings and its one conversion to a Python
//! exception. The exception classes live in `antislip/errors.py` (they need
//! two bases, `AntislipError` and `ValueError`, which `create_exception!`
//! cannot give); this module looks them up when an error is raised.

use std::any::Any;
use std::panic::{AssertUnwindSafe, catch_unwind};

use antislip_numeric::ParameterError;
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// Everything the bindings can fail with.
#[derive(Debug)]
pub(crate) enum Error {
    /// A scenario that cannot be used (`antislip.ScenarioError`).
    Scenario(Box<ScenarioDetails>),
    /// A value outside its range (`antislip.ParameterError`).
    Parameter {
        message: String,
        parameter: Option<String>,
        value: Option<f64>,
        range: Option<String>,
    },
    /// A configuration that cannot be read: unknown key, wrong type
    /// (`antislip.ConfigError`).
    Config { message: String, path: String },
    /// A Rust panic: a bug in antislip (`antislip.InternalError`).
    Internal(String),
    /// An exception raised by Python code (re-raised as it is).
    Python(PyErr),
}

/// What `antislip.ScenarioError` carries.
#[derive(Debug)]
pub(crate) struct ScenarioDetails {
    /// The CLI's message: `file:line:col: field `path`: message`.
    pub display: String,
    pub file: String,
    pub line: Option<usize>,
    pub column: Option<usize>,
    pub path: String,
    pub message: String,
    /// The override (`with_changes({...})`) that holds the bad value.
    pub via: Option<String>,
}

pub(crate) type Result<T, E = Error> = std::result::Result<T, E>;

/// What a `__reduce__` returns: a callable and its arguments.
pub(crate) type Reduce<'py, A> = PyResult<(Bound<'py, PyAny>, A)>;

impl Error {
    pub(crate) fn config(path: impl Into<String>, message: impl Into<String>) -> Self {
        let path = path.into();
        let message = message.into();
        let message = if path.is_empty() {
            message
        } else {
            format!("field `{path}`: {message}")
        };
        Self::Config { message, path }
    }

    pub(crate) fn parameter(parameter: &str, value: f64, range: &str) -> Self {
        Self::Parameter {
            message: format!(
                "parameter `{parameter}` = {value} is out of range: it must be {range}"
            ),
            parameter: Some(parameter.to_owned()),
            value: Some(value),
            range: Some(range.to_owned()),
        }
    }

    fn into_pyerr(self, py: Python<'_>) -> PyErr {
        let kwargs = PyDict::new(py);
        let (class, message) = match self {
            Self::Python(e) => return e,
            Self::Scenario(details) => {
                let ScenarioDetails {
                    display,
                    file,
                    line,
                    column,
                    path,
                    message,
                    via,
                } = *details;
                let set = (|| -> PyResult<()> {
                    kwargs.set_item("file", file)?;
                    kwargs.set_item("line", line)?;
                    kwargs.set_item("column", column)?;
                    kwargs.set_item("path", path)?;
                    kwargs.set_item("detail", message)?;
                    kwargs.set_item("via", via)
                })();
                if let Err(e) = set {
                    return e;
                }
                ("ScenarioError", display)
            }
            Self::Parameter {
                message,
                parameter,
                value,
                range,
            } => {
                let set = (|| -> PyResult<()> {
                    kwargs.set_item("parameter", parameter)?;
                    kwargs.set_item("value", value)?;
                    kwargs.set_item("range", range)
                })();
                if let Err(e) = set {
                    return e;
                }
                ("ParameterError", message)
            }
            Self::Config { message, path } => {
                if let Err(e) = kwargs.set_item("path", path) {
                    return e;
                }
                ("ConfigError", message)
            }
            Self::Internal(message) => ("InternalError", message),
        };
        let raised = py
            .import("antislip.errors")
            .and_then(|m| m.getattr(class))
            .and_then(|cls| cls.call((message.clone(),), Some(&kwargs)));
        match raised {
            Ok(instance) => PyErr::from_value(instance),
            // The package is broken (the module is missing): still say what failed.
            Err(e) => PyRuntimeError::new_err(format!("{class}: {message} (and {e})")),
        }
    }
}

impl From<Error> for PyErr {
    fn from(error: Error) -> Self {
        Python::attach(|py| error.into_pyerr(py))
    }
}

impl From<PyErr> for Error {
    fn from(error: PyErr) -> Self {
        Self::Python(error)
    }
}

/// A range error of the core crates: the parameter, its value and the
/// valid range (or the relation that must hold), each naming what to change.
fn range(message: String, parameter: Option<&str>, value: Option<f64>, range: &str) -> Error {
    Error::Parameter {
        message,
        parameter: parameter.map(str::to_owned),
        value,
        range: Some(range.to_owned()),
    }
}

/// Every core crate's parameter error (the adhesion curves', the
/// controller's; the pneumatic and reference-speed crates' too): one type.
impl<const OWNER: u8> From<ParameterError<OWNER>> for Error {
    fn from(e: ParameterError<OWNER>) -> Self {
        use ParameterError as E;
        let message = e.to_string();
        match e {
            E::OutOfRange {
                parameter,
                value,
                range: r,
            } => range(message, Some(parameter), Some(value), r),
            E::NotFinite { parameter } => range(message, Some(parameter), None, "a finite number"),
            E::Relation { requirement, .. } => range(message, None, None, requirement),
            E::UnknownName {
                parameter,
                expected,
            } => Error::config(
                parameter,
                format!("unknown name: expected one of {expected}"),
            ),
        }
    }
}

impl From<antislip_estimator::ConfigError> for Error {
    fn from(e: antislip_estimator::ConfigError) -> Self {
        use antislip_estimator::ConfigError as E;
        let message = e.to_string();
        match e {
            E::Parameter(e) => Error::from(e),
            E::InitialEstimate(inner) => match Error::from(inner) {
                Error::Parameter {
                    parameter,
                    value,
                    range,
                    ..
                } => Error::Parameter {
                    message,
                    parameter: Some(format!(
                        "rls.initial{}",
                        parameter.map(|p| format!(".{p}")).unwrap_or_default()
                    )),
                    value,
                    range,
                },
                other => other,
            },
        }
    }
}

impl From<antislip_sim::ScenarioError> for Error {
    fn from(e: antislip_sim::ScenarioError) -> Self {
        Self::Scenario(Box::new(ScenarioDetails {
            display: e.to_string(),
            line: e.location.map(|(line, _)| line),
            column: e.location.map(|(_, column)| column),
            file: e.file,
            path: e.path,
            message: e.message,
            via: e.via,
        }))
    }
}

/// The text of a panic payload.
fn panic_message(payload: &(dyn Any + Send)) -> String {
    if let Some(s) = payload.downcast_ref::<&str>() {
        (*s).to_owned()
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s.clone()
    } else {
        "(no message)".to_owned()
    }
}

/// Runs `f`, turning a Rust panic into `antislip.InternalError` so that no
/// panic reaches Python as a crash (pyo3's own `PanicException` derives from
/// `BaseException`, which `except Exception` does not catch).
pub(crate) fn guard<T>(f: impl FnOnce() -> Result<T>) -> Result<T> {
    catch_unwind(AssertUnwindSafe(f)).unwrap_or_else(|payload| {
        Err(Error::Internal(format!(
            "internal error (a bug in antislip, please report it with the input that caused it): {}",
            panic_message(payload.as_ref())
        )))
    })
}
