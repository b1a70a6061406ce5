//! The car's brake control (`antislip-car`) as a Python class, and the
//! field names of every per-period input the bindings take.

use antislip_car::{BrakeDemand, CarInput, CarUnit, MAX_AXLES};
use antislip_controller::ControllerInput;
use antislip_wsp::UnitInput;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::convert::{from_toml_value, to_py_dict};
use crate::error::{Error, Result, guard};
use crate::sim::PyScenario;

/// The fields of [`CarInput`], as `CarUnit.update` takes them. The
/// destructuring in [`car_input`] names every field, so a field added in
/// Rust fails to compile here until Python takes it.
const CAR_INPUT_FIELDS: [&str; 9] = [
    "time_s",
    "wheel_speeds_rad_s",
    "acceleration_m_s2",
    "ground_speed_m_s",
    "gradient",
    "vehicle_speed_m_s",
    "demand",
    "curve_resistance_n",
    "applied_torques_n_m",
];

/// The field names of the Rust input struct `kind` takes each period:
/// `"unit"` (`AntiSlipUnit.update`), `"controller"` (`Controller.update`)
/// or `"car"` (`CarUnit.update`). A test holds them against the Python
/// signatures, so no Rust input field is left without a Python
/// counterpart.
#[pyfunction]
pub(crate) fn input_fields(py: Python<'_>, kind: &str) -> Result<Vec<String>> {
    let keys = |dict: Bound<'_, PyDict>| -> Vec<String> {
        dict.keys().iter().map(|k| k.to_string()).collect()
    };
    Ok(match kind {
        "unit" => keys(to_py_dict(py, &UnitInput::<f64>::default())?),
        "controller" => keys(to_py_dict(py, &ControllerInput::<f64>::default())?),
        "car" => CAR_INPUT_FIELDS.iter().map(ToString::to_string).collect(),
        other => {
            return Err(Error::config(
                "kind",
                format!("no input called {other:?}: \"unit\", \"controller\" or \"car\""),
            ));
        }
    })
}

/// One slot per axle from an optional list of at most `MAX_AXLES` values.
fn per_axle<T: Copy>(values: Option<Vec<T>>, empty: T, name: &str) -> Result<[T; MAX_AXLES]> {
    let mut slots = [empty; MAX_AXLES];
    let values = values.unwrap_or_default();
    if values.len() > MAX_AXLES {
        return Err(Error::config(
            name,
            format!(
                "{} values, at most {MAX_AXLES} (one per axle)",
                values.len()
            ),
        ));
    }
    slots[..values.len()].copy_from_slice(&values);
    Ok(slots)
}

/// The demand from Python: `"released"`, `"maximum"`, or a one-key dict
/// `{"deceleration": a}`, `{"force": f}`, `{"axle-torque": t}` (SI).
fn demand(value: Option<&Bound<'_, PyAny>>) -> Result<BrakeDemand<f64>> {
    let Some(value) = value else {
        return Ok(BrakeDemand::Released);
    };
    let toml = if let Ok(name) = value.extract::<String>() {
        toml::Value::String(name)
    } else if let Ok(dict) = value.cast::<PyDict>() {
        toml::Value::Table(crate::convert::to_toml_table(dict, "demand")?)
    } else {
        return Err(Error::config(
            "demand",
            "\"released\", \"maximum\" or a dict such as {\"deceleration\": 1.2}",
        ));
    };
    from_toml_value(toml, "demand")
}

/// The car's brake control of a scenario: the car as its brake control
/// knows it (the scenario's `[nominal]`, else its vehicle), one anti-slip
/// unit per axle, the reference-speed estimator — exactly what
/// `antislip run` runs, fed here with sensor readings you choose.
#[pyclass(module = "antislip", name = "CarUnit")]
pub(crate) struct PyCarUnit(CarUnit<f64>);

#[pymethods]
impl PyCarUnit {
    #[new]
    fn new(scenario: &PyScenario) -> Result<Self> {
        Ok(Self(
            CarUnit::new(*scenario.0.car()).map_err(|e| Error::config("", e.to_string()))?,
        ))
    }

    /// One control period with what the car's WSP electronics has (SI; one
    /// list entry per axle, axle 1 first): ``time_s``,
    /// ``wheel_speeds_rad_s`` (the tachos; ``nan`` for no reading),
    /// ``acceleration_m_s2`` and ``ground_speed_m_s`` when fitted,
    /// ``gradient`` (tan θ) when known, ``vehicle_speed_m_s`` (only read
    /// without a reference-speed estimator), ``demand`` (``"released"``,
    /// ``"maximum"`` or e.g. ``{"deceleration": 1.2}``),
    /// ``curve_resistance_n`` the brake control is told, and
    /// ``applied_torques_n_m`` where measured (``None`` entries: the unit's
    /// last command).
    ///
    /// Returns a dict: ``torque_commands_n_m`` and ``demand_torques_n_m``
    /// (one per axle), ``speed_m_s``, ``speed_bound_m_s``,
    /// ``reference_speed`` (the estimator's output or ``None``),
    /// ``follows`` (the 1-based axle each axle follows, or ``None``),
    /// ``health`` and ``units`` (each unit's output, as
    /// ``AntiSlipUnit.update`` gives it).
    #[pyo3(signature = (*, time_s, wheel_speeds_rad_s, acceleration_m_s2 = None, ground_speed_m_s = None, gradient = None, vehicle_speed_m_s = None, demand = None, curve_resistance_n = 0.0, applied_torques_n_m = None))]
    #[allow(clippy::too_many_arguments)] // one per input of the car, each named at the call site
    fn update<'py>(
        &mut self,
        py: Python<'py>,
        time_s: f64,
        wheel_speeds_rad_s: Vec<f64>,
        acceleration_m_s2: Option<f64>,
        ground_speed_m_s: Option<f64>,
        gradient: Option<f64>,
        vehicle_speed_m_s: Option<f64>,
        demand: Option<&Bound<'py, PyAny>>,
        curve_resistance_n: f64,
        applied_torques_n_m: Option<Vec<Option<f64>>>,
    ) -> Result<Bound<'py, PyDict>> {
        let input = car_input(
            time_s,
            per_axle(Some(wheel_speeds_rad_s), f64::NAN, "wheel_speeds_rad_s")?,
            acceleration_m_s2,
            ground_speed_m_s,
            gradient,
            vehicle_speed_m_s,
            self::demand(demand)?,
            curve_resistance_n,
            per_axle(applied_torques_n_m, None, "applied_torques_n_m")?,
        );
        let out = guard(|| Ok(self.0.update(&input)))?;
        let n = self.0.config().axle_count;
        let result = PyDict::new(py);
        result.set_item("torque_commands_n_m", &out.torque_commands_n_m[..n])?;
        result.set_item("demand_torques_n_m", &out.demand_torques_n_m[..n])?;
        result.set_item("speed_m_s", out.speed_m_s)?;
        result.set_item("speed_bound_m_s", out.speed_bound_m_s)?;
        let speed = match &out.reference_speed {
            Some(s) => Some(to_py_dict(py, s)?),
            None => None,
        };
        result.set_item("reference_speed", speed)?;
        let follows: Vec<Option<u8>> = out.follows[..n].iter().map(|k| k.map(|k| k + 1)).collect();
        result.set_item("follows", follows)?;
        let h = out.health;
        let health = PyDict::new(py);
        health.set_item("tacho_faults", h.tacho_faults)?;
        health.set_item("frozen_tachos", h.frozen_tachos)?;
        health.set_item("released", h.released)?;
        health.set_item("fallback", h.fallback)?;
        health.set_item("failsafe", h.failsafe)?;
        health.set_item("cut_out", h.cut_out)?;
        health.set_item("speed", h.speed)?;
        result.set_item("health", health)?;
        let units = PyList::empty(py);
        for unit in &out.units[..n] {
            units.append(to_py_dict(py, unit)?)?;
        }
        result.set_item("units", units)?;
        Ok(result)
    }

    /// The number of axles.
    #[getter]
    fn axle_count(&self) -> usize {
        self.0.config().axle_count
    }

    /// h [s]: the control period, one call of ``update``.
    #[getter]
    fn period_s(&self) -> f64 {
        self.0.config().period_s()
    }

    /// Forgets all state, as a new car unit.
    fn reset(&mut self) {
        self.0.reset();
    }

    fn __repr__(&self) -> String {
        let c = self.0.config();
        format!(
            "CarUnit(axles={}, mass_kg={}, reference_speed={})",
            c.axle_count,
            c.mass_kg,
            c.reference_speed.is_some()
        )
    }
}

/// A [`CarInput`] from its fields, every one named (see
/// [`CAR_INPUT_FIELDS`]).
#[allow(clippy::too_many_arguments)] // one per field of the input
fn car_input(
    time_s: f64,
    wheel_speeds_rad_s: [f64; MAX_AXLES],
    acceleration_m_s2: Option<f64>,
    ground_speed_m_s: Option<f64>,
    gradient: Option<f64>,
    vehicle_speed_m_s: Option<f64>,
    demand: BrakeDemand<f64>,
    curve_resistance_n: f64,
    applied_torques_n_m: [Option<f64>; MAX_AXLES],
) -> CarInput<f64> {
    let input = CarInput {
        time_s,
        wheel_speeds_rad_s,
        acceleration_m_s2,
        ground_speed_m_s,
        gradient,
        vehicle_speed_m_s,
        demand,
        curve_resistance_n,
        applied_torques_n_m,
    };
    // Every field by name: a new field in Rust stops the build here.
    let CarInput {
        time_s: _,
        wheel_speeds_rad_s: _,
        acceleration_m_s2: _,
        ground_speed_m_s: _,
        gradient: _,
        vehicle_speed_m_s: _,
        demand: _,
        curve_resistance_n: _,
        applied_torques_n_m: _,
    } = input;
    input
}
