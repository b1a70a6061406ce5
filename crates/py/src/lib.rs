//! Python bindings of antislip: the native module `antislip._native` of the
//! `antislip` Python package (built with maturin, see `pyproject.toml`).
//!
//! The only crate that knows pyo3. Thin wrappers over the core crates:
//! configs come in as keyword arguments through serde (so Python takes the
//! same field names as the TOML files), diagnostics go out as dicts, streams
//! as numpy arrays, and every error becomes one exception of the
//! `antislip.AntislipError` hierarchy (the `error` module).

mod adhesion;
mod car;
mod columns;
mod controller;
mod convert;
mod error;
mod estimator;
mod sim;
mod sweep;
mod unit;

use pyo3::prelude::*;

/// The native core of the `antislip` package; import `antislip` instead.
#[pymodule]
mod _native {
    #[pymodule_export]
    use crate::adhesion::{PyDoubleExponential, PyPeak, PyPolach, PyPolachCurve, presets};
    #[pymodule_export]
    use crate::car::{PyCarUnit, input_fields};
    #[pymodule_export]
    use crate::controller::{PyController, condition_48, gain_warnings, tune_stsmc};
    #[pymodule_export]
    use crate::estimator::{PyMeasurement, PyOnlineEstimator, PyRls, PySearcher, mutation_factor};
    #[pymodule_export]
    use crate::sim::{
        _panic_for_tests, _reference_run_json, _stream_dtypes, PyPlant, PyPlantState, PyRunResult,
        PyScenario, curve_resistance,
    };
    #[pymodule_export]
    use crate::sweep::{PySweep, PySweepBatch};
    #[pymodule_export]
    use crate::unit::PyAntiSlipUnit;

    use pyo3::prelude::*;

    #[pymodule_init]
    fn init(m: &Bound<'_, PyModule>) -> PyResult<()> {
        m.add("__version__", env!("CARGO_PKG_VERSION"))?;
        m.add("STREAMS", crate::sim::STREAMS.to_vec())?;
        m.add("AXLE_STREAMS", crate::sim::AXLE_STREAMS.to_vec())?;
        Ok(())
    }
}
