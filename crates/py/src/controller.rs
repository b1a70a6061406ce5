//! The brake controllers (none, SMC, super-twisting, rule-based) and the
//! gain checks.

use antislip_controller::{
    BrakeController, Controller, ControllerConfig, ControllerInput, ControllerKind, check_gains,
    condition_48_bound, tune_super_twisting,
};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{from_py, from_toml_value, to_py, to_py_dict, to_toml_table};
use crate::error::{Result, guard};

/// The controller configuration from a `kind` and keyword arguments.
fn config(kind: Option<&str>, config: Option<&Bound<'_, PyDict>>) -> Result<ControllerConfig<f64>> {
    let Some(kind) = kind else {
        return from_py(config, "controller");
    };
    let mut table = match config {
        Some(d) => to_toml_table(d, "")?,
        None => toml::Table::new(),
    };
    table.insert("kind".into(), toml::Value::String(kind.into()));
    from_toml_value(toml::Value::Table(table), "controller")
}

/// A brake controller with its demand limit, saturation, anti-windup and
/// fail-safes (model §6). ``kind`` is ``"none"``, ``"smc"``, ``"stsmc"``
/// (super-twisting, the default) or ``"rule-based"``; the keyword arguments
/// are the fields of the ``[controller]`` table (``discretisation``
/// ``"implicit"`` or ``"explicit"``, ``period`` h [s], ``plant``
/// (``mass`` [kg], ``inertia`` [kg·m²], ``radius`` [m]), ``smc``
/// (``gamma1_per_s``, ``gamma2_m_s2``), ``stsmc`` (``k1_sqrt_m_per_s``,
/// ``k2_m_s3``), ``rule_based``, ``low_speed``, ``feedforward``,
/// ``torque_max_n_m``, …: the TOML keys, each quantity with its SI unit).
#[pyclass(module = "antislip", name = "Controller")]
pub(crate) struct PyController(Controller<f64>);

#[pymethods]
impl PyController {
    #[new]
    #[pyo3(signature = (kind = None, **config))]
    fn new(kind: Option<&str>, config: Option<&Bound<'_, PyDict>>) -> Result<Self> {
        let config = self::config(kind, config)?;
        Ok(Self(Controller::new(config)?))
    }

    /// The names of the control laws.
    #[staticmethod]
    fn kinds() -> Vec<&'static str> {
        ControllerKind::ALL.iter().map(|k| k.name()).collect()
    }

    /// One control period. Inputs (SI): the measured slip velocity v_s
    /// [m/s], the reference v_s,ref [m/s], the estimated adhesion force
    /// F̂_a [N], the measured vehicle speed [m/s] and wheel speed [rad/s],
    /// the demanded torque [N·m] (``inf``: maximum, track the optimum), the
    /// nominal resistance f + W [N] and the reference's rate [m/s²].
    ///
    /// Returns ``torque`` (the command T_cmd [N·m], always finite and in
    /// [0, T_max]) and the diagnostics: ``sliding_variable`` [m/s],
    /// ``desired_rate`` [m/s²], ``switching_term`` [m/s²],
    /// ``disturbance_estimate`` [m/s²], ``controller_torque``,
    /// ``demand_torque``, ``commanded_torque`` [N·m], ``limit``,
    /// ``fallback``, ``fallback_cause``, ``failsafe``, ``release_time``
    /// [s], ``wheel_deceleration`` [m/s²], ``rule_state``.
    #[pyo3(signature = (*, slip_velocity, reference, adhesion_force, vehicle_speed, wheel_speed, demand_torque = f64::INFINITY, resistance_force = 0.0, reference_rate = 0.0, vehicle_speed_bound = None))]
    #[allow(clippy::too_many_arguments)] // one per input of the control law, each named at the call site
    fn update<'py>(
        &mut self,
        py: Python<'py>,
        slip_velocity: f64,
        reference: f64,
        adhesion_force: f64,
        vehicle_speed: f64,
        wheel_speed: f64,
        demand_torque: f64,
        resistance_force: f64,
        reference_rate: f64,
        vehicle_speed_bound: Option<f64>,
    ) -> Result<Bound<'py, PyDict>> {
        let input = ControllerInput {
            slip_velocity,
            reference,
            reference_rate,
            adhesion_force,
            resistance_force,
            demand_torque,
            vehicle_speed,
            vehicle_speed_bound,
            wheel_speed,
        };
        let out = guard(|| Ok(BrakeController::update(&mut self.0, &input)))?;
        let dict = to_py_dict(py, &out.diagnostics)?;
        let result = PyDict::new(py);
        result.set_item("torque", out.torque)?;
        for (k, v) in dict.iter() {
            result.set_item(k, v)?;
        }
        Ok(result)
    }

    /// The control law (``"none"``, ``"smc"``, ``"stsmc"``, ``"rule-based"``).
    #[getter]
    fn kind(&self) -> &'static str {
        self.0.kind().name()
    }

    /// The configuration, defaults filled in.
    #[getter]
    fn config<'py>(&self, py: Python<'py>) -> Result<Bound<'py, PyDict>> {
        to_py_dict(py, self.0.config())
    }

    /// Clears the integrator, filters and latches.
    fn reset(&mut self) {
        self.0.reset();
    }

    fn __repr__(&self) -> String {
        format!("Controller({:?})", self.0.kind().name())
    }
}

/// The gain checks of model §6 as sentences: condition (48) with the
/// disturbance-rate bound Δ [m/s³], and the chattering of explicit
/// discretisations. ``config`` is a controller configuration dict (default:
/// the paper's). Warnings, never refusals.
#[pyfunction]
#[pyo3(signature = (config = None, disturbance_rate_bound = 0.0))]
pub(crate) fn gain_warnings(
    config: Option<&Bound<'_, PyDict>>,
    disturbance_rate_bound: f64,
) -> Result<Vec<String>> {
    let config: ControllerConfig<f64> = from_py(config, "controller")?;
    guard(|| {
        Ok(check_gains(&config, disturbance_rate_bound)
            .iter()
            .map(ToString::to_string)
            .collect())
    })
}

/// The lower bound on k2 of condition (48),
/// (k1³ + Δ²(4k1 − 8)) / (k1(4k1 − 8)), or ``None`` when k1 ≤ 2.
/// Δ [m/s³] bounds the disturbance's rate of change (47).
#[pyfunction]
pub(crate) fn condition_48(k1: f64, disturbance_rate_bound: f64) -> Option<f64> {
    condition_48_bound(k1, disturbance_rate_bound)
}

/// Super-twisting gains for a disturbance-rate bound L [m/s³] and control
/// period h [s]: Levant's choice and the one meeting (48) with a 10 %
/// margin, with the explicit chattering amplitude (h·k1/2)² [m/s] of each.
#[pyfunction]
pub(crate) fn tune_stsmc<'py>(
    py: Python<'py>,
    disturbance_rate_bound: f64,
    period: f64,
) -> Result<Bound<'py, PyDict>> {
    let t = guard(|| Ok(tune_super_twisting(disturbance_rate_bound, period)?))?;
    let d = PyDict::new(py);
    d.set_item("levant", to_py(py, &t.levant)?)?;
    d.set_item("levant_meets_condition_48", t.levant_meets_condition_48)?;
    d.set_item("condition_48", to_py(py, &t.condition_48)?)?;
    d.set_item("condition_48_bound", t.condition_48_bound)?;
    d.set_item("levant_explicit_chattering", t.levant_explicit_chattering)?;
    d.set_item(
        "condition_48_explicit_chattering",
        t.condition_48_explicit_chattering,
    )?;
    Ok(d)
}
