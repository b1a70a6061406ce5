//! The anti-slip unit of one axle (`antislip-wsp`), for a loop of your own.

use antislip_estimator::Sample;
use antislip_wsp::{AntiSlipUnit, ConfigError, EstimationStep, Oracle, UnitConfig, UnitInput};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{from_py, to_py_dict};
use crate::error::{Error, Result, guard};

impl From<ConfigError> for Error {
    /// The part's own error, its parameter given its key path in the unit's
    /// configuration (`estimator.…`, `controller.…`, `reference.…`), with
    /// the unit's message.
    fn from(e: ConfigError) -> Self {
        let message = e.to_string();
        let (prefix, inner) = match e {
            ConfigError::Estimator(inner) => ("estimator.", Error::from(inner)),
            ConfigError::Controller(inner) => ("controller.", Error::from(inner)),
            ConfigError::Reference(inner) => ("reference.", Error::from(inner)),
            ConfigError::FrontEnd(inner) => ("front_end.", Error::from(inner)),
            ConfigError::Relation {
                parameter,
                value,
                requirement,
                other,
                other_value,
            } => {
                return Error::Parameter {
                    message,
                    parameter: Some(parameter.to_owned()),
                    value: Some(value),
                    range: Some(format!("{requirement} `{other}` = {other_value}")),
                };
            }
        };
        match inner {
            Error::Parameter {
                parameter,
                value,
                range,
                ..
            } => Error::Parameter {
                message,
                parameter: parameter.map(|p| format!("{prefix}{p}")),
                value,
                range,
            },
            Error::Config { path, .. } => Error::Config {
                message,
                path: format!("{prefix}{path}"),
            },
            other => other,
        }
    }
}

/// A Python object answering what only a simulation knows: any of the
/// methods `ideal_sample()` → `(slip_velocity, mu)` or `None`,
/// `true_optimum()` → a slip velocity [m/s] or `None`, `true_mu(slip)` →
/// μ or `None`. A missing method answers `None`. The first exception a
/// method raises is kept and raised after the period.
struct PyOracle<'a, 'py> {
    object: &'a Bound<'py, PyAny>,
    error: Option<PyErr>,
}

impl<'py> PyOracle<'_, 'py> {
    /// Calls `method` (if the object has it) with `args` and extracts a
    /// `T` from a result that is not `None`; keeps the first error.
    fn ask<T>(
        &mut self,
        method: &str,
        args: impl pyo3::call::PyCallArgs<'py>,
        extract: impl FnOnce(&Bound<'py, PyAny>) -> PyResult<T>,
    ) -> Option<T> {
        if self.error.is_some() {
            return None;
        }
        let answer = (|| -> PyResult<Option<T>> {
            if !self.object.hasattr(method)? {
                return Ok(None);
            }
            let value = self.object.call_method1(method, args)?;
            if value.is_none() {
                return Ok(None);
            }
            extract(&value).map(Some)
        })();
        answer.unwrap_or_else(|e| {
            self.error = Some(e);
            None
        })
    }
}

impl Oracle<f64> for PyOracle<'_, '_> {
    fn ideal_sample(&mut self) -> Option<Sample<f64>> {
        self.ask("ideal_sample", (), |v| v.extract::<(f64, f64)>())
            .map(|(slip, mu)| Sample::new(slip, mu))
    }
    fn true_optimum(&mut self) -> Option<f64> {
        self.ask("true_optimum", (), |v| v.extract::<f64>())
    }
    fn true_mu(&mut self, slip_velocity: f64, _vehicle_speed: f64) -> Option<f64> {
        self.ask("true_mu", (slip_velocity,), |v| v.extract::<f64>())
    }
}

/// One axle's anti-slip unit (the paper's Figure 4 as one component):
/// adhesion measurement → RLS → optimum search → reference shaper →
/// controller → supervisor, updated once per control period h with the
/// estimator inside, every estimation period. The same Rust code the
/// simulator and the firmware run.
///
/// The keyword arguments are the unit's configuration tables:
/// ``estimator`` (as :class:`OnlineEstimator`: ``period``,
/// ``measurement``, ``rls``, ``searcher``, …), ``reference`` (the reference
/// shaper: ``period_s``, ``rate_limit_m_s2``, ``time_constant_s``) and
/// ``controller`` (as :class:`Controller`: ``kind``, ``period_s``,
/// ``plant``, …), each a dict of the TOML keys; what is left out keeps its
/// default (h = 1 ms, the estimator every 16 ms, the paper's axle).
#[pyclass(module = "antislip", name = "AntiSlipUnit")]
pub(crate) struct PyAntiSlipUnit(AntiSlipUnit<f64>);

#[pymethods]
impl PyAntiSlipUnit {
    #[new]
    #[pyo3(signature = (**config))]
    fn new(config: Option<&Bound<'_, PyDict>>) -> Result<Self> {
        let config: UnitConfig<f64> = from_py(config, "anti-slip unit")?;
        Ok(Self(AntiSlipUnit::new(config)?))
    }

    /// One control period with what a brake controller has (SI): the axle's
    /// measured wheel speed [rad/s], the vehicle speed [m/s] (measured or
    /// estimated), the demanded torque [N·m] (``inf``: maximum, track the
    /// optimum), the applied torque [N·m] if measured (``None``: the unit's
    /// previous command), the nominal resistance f + W [N], a speed
    /// [m/s] the vehicle is taken not to exceed (a reference-speed
    /// estimator's upper bound, on which the cut-out is decided; ``None``:
    /// the vehicle speed). ``oracle``: an object with any of
    /// ``ideal_sample()``, ``true_optimum()``, ``true_mu(slip)`` for what only a simulation knows (``None``: none).
    ///
    /// Returns a dict: ``torque_n_m`` (the command, always finite, in
    /// [0, T_max] and never above the demand), ``slip_velocity_m_s``,
    /// ``target_m_s``, ``reference_m_s``, ``reference_rate_m_s2``,
    /// ``adhesion_force_n``, ``optimum_m_s``, ``parameters`` (β̂),
    /// ``peak`` (``slip_velocity``, ``mu``), ``estimation`` (``"skipped"``,
    /// ``"no-sample"`` or ``"updated"``), ``sample`` and ``estimator`` (the
    /// sample the estimator ran on and its output, or ``None`` when it did
    /// not run), ``controller`` (its diagnostics) and ``health``.
    #[pyo3(signature = (*, wheel_speed_rad_s, vehicle_speed_m_s, demand_torque_n_m = f64::INFINITY, applied_torque_n_m = None, resistance_force_n = 0.0, vehicle_speed_bound_m_s = None, oracle = None))]
    #[allow(clippy::too_many_arguments)] // one per input of the unit, each named at the call site
    fn update<'py>(
        &mut self,
        py: Python<'py>,
        wheel_speed_rad_s: f64,
        vehicle_speed_m_s: f64,
        demand_torque_n_m: f64,
        applied_torque_n_m: Option<f64>,
        resistance_force_n: f64,
        vehicle_speed_bound_m_s: Option<f64>,
        oracle: Option<&Bound<'py, PyAny>>,
    ) -> Result<Bound<'py, PyDict>> {
        let input = UnitInput {
            wheel_speed_rad_s,
            vehicle_speed_m_s,
            vehicle_speed_bound_m_s,
            demand_torque_n_m,
            applied_torque_n_m,
            resistance_force_n,
        };
        let out = guard(|| match oracle {
            Some(object) => {
                let mut oracle = PyOracle {
                    object,
                    error: None,
                };
                let out = self.0.update_with(&input, &mut oracle);
                match oracle.error {
                    Some(e) => Err(Error::Python(e)),
                    None => Ok(out),
                }
            }
            None => Ok(self.0.update(&input)),
        })?;
        let dict = to_py_dict(py, &out)?;
        let (name, sample, estimator) = match &out.estimation {
            EstimationStep::Skipped => ("skipped", None, None),
            EstimationStep::NoSample => ("no-sample", None, None),
            EstimationStep::Updated { sample, output } => (
                "updated",
                Some(to_py_dict(py, sample)?),
                Some(to_py_dict(py, output)?),
            ),
        };
        dict.set_item("estimation", name)?;
        dict.set_item("sample", sample)?;
        dict.set_item("estimator", estimator)?;
        Ok(dict)
    }

    /// N: control periods per estimation period.
    #[getter]
    fn estimation_every(&self) -> u32 {
        self.0.estimation_every()
    }

    /// The configuration, defaults filled in.
    #[getter]
    fn config<'py>(&self, py: Python<'py>) -> Result<Bound<'py, PyDict>> {
        to_py_dict(py, self.0.config())
    }

    /// The estimated curve's parameters β̂ = [c1, c2, a, b] the feedforward
    /// reads now.
    #[getter]
    fn parameters(&self) -> [f64; 4] {
        self.0.curve().to_array()
    }

    /// The estimator's latest output (β̂, v̂_s*, μ̂*, health, RLS and search
    /// diagnostics).
    #[getter]
    fn estimate<'py>(&self, py: Python<'py>) -> Result<Bound<'py, PyDict>> {
        to_py_dict(py, self.0.estimate())
    }

    /// Forgets all state, as a new unit.
    fn reset(&mut self) {
        self.0.reset();
    }

    fn __repr__(&self) -> String {
        format!(
            "AntiSlipUnit(controller={:?}, estimation_every={})",
            self.0.config().controller.kind.name(),
            self.0.estimation_every()
        )
    }
}
