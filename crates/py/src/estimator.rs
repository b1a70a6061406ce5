//! The estimator's components: the RLS of β, the adhesion measurement, the
//! optimum searchers and the online estimator that chains them. Each is
//! configured with the keyword arguments its TOML table takes, and each
//! `update` returns its diagnostics as a dict.

use antislip_estimator::{
    EstimatorConfig, Measurement, MeasurementConfig, MeasurementInput, OnlineEstimator,
    OptimumSearch, Rls, RlsConfig, Sample, Searcher, SearcherConfig, SearcherKind,
};
use numpy::ndarray::Array2;
use numpy::{AllowTypeChange, IntoPyArray, PyArray1, PyArray2, PyArrayLike1};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::adhesion::PyDoubleExponential;
use crate::columns::Columns;
use crate::convert::{from_py, from_toml_value, to_py_dict, to_toml_table};
use crate::error::{Error, Result, guard};

fn covariance<'py>(py: Python<'py>, p: [[f64; 4]; 4]) -> Bound<'py, PyArray2<f64>> {
    Array2::from_shape_fn((4, 4), |(i, j)| p[i][j]).into_pyarray(py)
}

/// Two equally long float arrays (the samples of a batch update).
fn pairs<'py>(
    a: &PyArrayLike1<'py, f64, AllowTypeChange>,
    b: &PyArrayLike1<'py, f64, AllowTypeChange>,
) -> Result<Vec<(f64, f64)>> {
    let (a, b) = (a.as_array(), b.as_array());
    if a.len() != b.len() {
        return Err(Error::Parameter {
            message: format!(
                "slip_velocity has {} samples but mu has {}: give one μ per slip",
                a.len(),
                b.len()
            ),
            parameter: Some("mu".into()),
            value: None,
            range: Some(format!("{} samples", a.len())),
        });
    }
    Ok(a.iter().copied().zip(b.iter().copied()).collect())
}

fn columns_to_py<'py>(py: Python<'py>, columns: Columns) -> Result<Bound<'py, PyDict>> {
    Ok(columns.into_py_without_t(py)?)
}

fn ser(e: crate::convert::SerError) -> Error {
    Error::Internal(format!("cannot convert diagnostics: {e}"))
}

/// Recursive least squares of β = [c1, c2, a, b] (model §5.1): the bank
/// (default), or the extended (Gauss–Newton) or linear form, with
/// projection, trace bound and sample gating. Keyword arguments: the fields
/// of the ``[estimator.rls]`` table (``variant`` ``"bank"``, ``"full"`` or
/// ``"linear"``; for every variant ``forgetting`` λ in (0, 1], ``initial``
/// a preset name or [c1, c2, a, b], ``trace_bound``, ``covariance_floor``,
/// ``slip_range_m_s`` [m/s], ``mu_range`` [–], ``max_prior_error`` [–],
/// ``projection``; for ``"full"`` and ``"linear"`` ``regularisation``
/// σ > 0 and ``one_sided_error``; for ``"bank"`` ``change_threshold``,
/// ``change_samples`` and ``bank``). A key of another variant is an
/// error.
#[pyclass(module = "antislip", name = "Rls")]
pub(crate) struct PyRls(Rls<f64>);

#[pymethods]
impl PyRls {
    #[new]
    #[pyo3(signature = (**config))]
    fn new(config: Option<&Bound<'_, PyDict>>) -> Result<Self> {
        let config: RlsConfig<f64> = from_py(config, "rls")?;
        Ok(Self(Rls::new(config)?))
    }

    /// Feeds one sample (slip velocity [m/s], measured μ [–]); returns the
    /// diagnostics: ``status``, ``prior_error``, ``gain_norm``,
    /// ``covariance_trace``, ``covariance_clipped``, ``projected``,
    /// ``accepted``, ``rejected``.
    fn update<'py>(
        &mut self,
        py: Python<'py>,
        slip_velocity: f64,
        mu: f64,
    ) -> Result<Bound<'py, PyDict>> {
        let d = guard(|| Ok(self.0.update(Sample::new(slip_velocity, mu))))?;
        to_py_dict(py, &d)
    }

    /// Feeds every sample of two equally long arrays in order (without the
    /// GIL); returns the diagnostics as a dict of arrays, plus ``c1``,
    /// ``c2``, ``a``, ``b`` after each update.
    fn update_many<'py>(
        &mut self,
        py: Python<'py>,
        slip_velocity: PyArrayLike1<'py, f64, AllowTypeChange>,
        mu: PyArrayLike1<'py, f64, AllowTypeChange>,
    ) -> Result<Bound<'py, PyDict>> {
        let samples = pairs(&slip_velocity, &mu)?;
        let rls = &mut self.0;
        let columns = py.detach(|| {
            guard(|| {
                let mut columns = Columns::new();
                for (i, &(v, m)) in samples.iter().enumerate() {
                    let d = rls.update(Sample::new(v, m));
                    let [c1, c2, a, b] = rls.parameters();
                    columns
                        .push(i as f64, &(d, Beta { c1, c2, a, b }))
                        .map_err(ser)?;
                }
                Ok(columns)
            })
        })?;
        columns_to_py(py, columns)
    }

    /// β̂ = [c1, c2, a, b] ([–], [–], [s/m], [s/m]), shape (4,).
    #[getter]
    fn parameters<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, self.0.parameters().to_vec())
    }

    /// The estimated curve μ(v_s; β̂).
    #[getter]
    fn curve(&self) -> PyDoubleExponential {
        PyDoubleExponential(self.0.curve())
    }

    /// The covariance P, shape (4, 4) (for the linear variant the a, b rows
    /// and columns are zero).
    #[getter]
    fn covariance<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        covariance(py, self.0.covariance())
    }

    /// tr P.
    #[getter]
    fn covariance_trace(&self) -> f64 {
        self.0.covariance_trace()
    }

    /// Samples accepted since construction (or the last reset).
    #[getter]
    fn accepted(&self) -> u32 {
        self.0.accepted()
    }

    /// Rejected samples per reason (``not_finite``, ``slip_out_of_range``,
    /// ``mu_out_of_range``, ``prior_error_too_large``, ``numerical``).
    #[getter]
    fn rejections<'py>(&self, py: Python<'py>) -> Result<Bound<'py, PyDict>> {
        to_py_dict(py, &self.0.rejections())
    }

    /// The configuration, every field filled with its value or default.
    #[getter]
    fn config<'py>(&self, py: Python<'py>) -> Result<Bound<'py, PyDict>> {
        to_py_dict(py, &self.0.config())
    }

    /// Back to β_0 and P_0 = I/σ, counts cleared.
    fn reset(&mut self) {
        self.0.reset();
    }

    /// P back to P_0 = I/σ, β kept.
    fn reset_covariance(&mut self) {
        self.0.reset_covariance();
    }

    fn __repr__(&self) -> String {
        format!("Rls(parameters={:?})", self.0.parameters())
    }
}

/// β flattened for the batch diagnostics.
#[derive(serde::Serialize)]
struct Beta {
    c1: f64,
    c2: f64,
    a: f64,
    b: f64,
}

/// The adhesion measurement (model §4): filtered derivatives of the measured
/// speeds turned into samples (v̂_s [m/s], μ̂ [–]). Keyword arguments: the
/// fields of ``[estimator.measurement]`` (``side`` ``"wheel"``, ``"body"``
/// or ``"ideal"``, ``cutoff_frequency_hz``, ``period_s``, ``mass_kg``,
/// ``inertia_kg_m2``, ``radius_m``, ``gravity_m_s2``,
/// ``average_over_period``). This object filters the readings it is given:
/// with ``average_over_period`` the caller (the unit) hands it each
/// estimation period's mean.
#[pyclass(module = "antislip", name = "Measurement")]
pub(crate) struct PyMeasurement(Measurement<f64>);

#[pymethods]
impl PyMeasurement {
    #[new]
    #[pyo3(signature = (**config))]
    fn new(config: Option<&Bound<'_, PyDict>>) -> Result<Self> {
        let config: MeasurementConfig<f64> = from_py(config, "measurement")?;
        Ok(Self(Measurement::new(config)?))
    }

    /// One sample instant: measured vehicle speed [m/s], wheel speed
    /// [rad/s], applied brake torque [N·m] and nominal resistance f + W [N].
    /// Returns ``(slip_velocity, mu)`` or ``None`` while the filter settles
    /// or when the inputs are not usable.
    #[pyo3(signature = (vehicle_speed, wheel_speed, brake_torque, resistance_force = 0.0))]
    fn update(
        &mut self,
        vehicle_speed: f64,
        wheel_speed: f64,
        brake_torque: f64,
        resistance_force: f64,
    ) -> Result<Option<(f64, f64)>> {
        let input = MeasurementInput {
            vehicle_speed,
            wheel_speed,
            brake_torque,
            resistance_force,
        };
        guard(|| Ok(self.0.update(&input).map(|s| (s.slip_velocity, s.mu))))
    }

    /// The ideal measurement: passes the true (slip velocity [m/s], μ [–])
    /// through, or ``None`` when they are not finite.
    fn ideal(&mut self, slip_velocity: f64, mu: f64) -> Result<Option<(f64, f64)>> {
        guard(|| {
            Ok(self
                .0
                .ideal(slip_velocity, mu)
                .map(|s| (s.slip_velocity, s.mu)))
        })
    }

    /// Samples the filter needs before the first output.
    #[getter]
    fn settling_samples(&self) -> u32 {
        self.0.settling_samples()
    }

    /// Inputs rejected so far.
    #[getter]
    fn rejected(&self) -> u32 {
        self.0.rejected()
    }

    /// The configuration.
    #[getter]
    fn config<'py>(&self, py: Python<'py>) -> Result<Bound<'py, PyDict>> {
        to_py_dict(py, &self.0.config())
    }

    /// Clears the filter history.
    fn reset(&mut self) {
        self.0.reset();
    }
}

/// An optimum searcher (model §5.2): maximises μ(v_s; β̂) over its bounds.
/// ``kind`` is ``"de"`` (differential evolution, the paper's; keywords
/// ``population``, ``generations``, ``crossover``, ``f0``,
/// ``bounds_m_s``, ``seed``, ``warm_start``, ``spread_tolerance_m_s``,
/// ``warm_spread_m_s``), ``"golden"`` or ``"brent"`` (``bounds_m_s``,
/// ``tolerance_m_s``, ``max_iterations``) or ``"closed-form"``
/// (``bounds_m_s``).
#[pyclass(module = "antislip", name = "Searcher")]
pub(crate) struct PySearcher(Searcher<f64>, SearcherConfig<f64>);

#[pymethods]
impl PySearcher {
    #[new]
    #[pyo3(signature = (kind = "de", **config))]
    fn new(kind: &str, config: Option<&Bound<'_, PyDict>>) -> Result<Self> {
        let mut table = match config {
            Some(d) => to_toml_table(d, "")?,
            None => toml::Table::new(),
        };
        table.insert("kind".into(), toml::Value::String(kind.into()));
        let config: SearcherConfig<f64> = from_toml_value(toml::Value::Table(table), "searcher")?;
        Ok(Self(Searcher::new(&config)?, config))
    }

    /// The names of the searchers.
    #[staticmethod]
    fn kinds() -> Vec<&'static str> {
        [
            SearcherKind::DifferentialEvolution,
            SearcherKind::GoldenSection,
            SearcherKind::Brent,
            SearcherKind::ClosedForm,
        ]
        .iter()
        .map(|k| k.name())
        .collect()
    }

    /// Which searcher this is (``"de"``, ``"golden"``, ``"brent"``, ``"closed-form"``).
    #[getter]
    fn kind(&self) -> &'static str {
        self.0.kind().name()
    }

    /// The configuration, defaults filled in.
    #[getter]
    fn config<'py>(&self, py: Python<'py>) -> Result<Bound<'py, PyDict>> {
        to_py_dict(py, &self.1)
    }

    /// Searches ``curve``; returns ``slip_velocity`` [m/s], ``mu`` [–],
    /// ``evaluations``, ``iterations``, ``converged`` and ``spread`` [m/s].
    fn search<'py>(
        &mut self,
        py: Python<'py>,
        curve: &PyDoubleExponential,
    ) -> Result<Bound<'py, PyDict>> {
        let curve = curve.0;
        let result = guard(|| Ok(self.0.search(&curve)))?;
        to_py_dict(py, &result)
    }

    /// DE's current population of slip velocities [m/s] (empty before the
    /// first search or for the other searchers).
    #[getter]
    fn population<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        match &self.0 {
            Searcher::DifferentialEvolution(de) => PyArray1::from_vec(py, de.population().to_vec()),
            _ => PyArray1::from_vec(py, Vec::new()),
        }
    }

    /// Forgets DE's population and re-seeds its generator (no-op otherwise).
    fn reset(&mut self) {
        if let Searcher::DifferentialEvolution(de) = &mut self.0 {
            de.reset();
        }
    }

    fn __repr__(&self) -> String {
        format!("Searcher({:?})", self.0.kind().name())
    }
}

/// The adaptive DE mutation factor (22), F(G) = F0·2^exp(1 − G_m/(G_m + 1 − G)),
/// at generation ``generation`` (1-based) of ``generations``.
#[pyfunction]
pub(crate) fn mutation_factor(f0: f64, generation: u32, generations: u32) -> f64 {
    antislip_estimator::mutation_factor(f0, generation, generations)
}

/// The online estimator: measurement → RLS → optimum search, once per
/// estimation period, with a health flag. Keyword arguments: the fields of
/// the ``[estimator]`` table (``period_s``, ``measurement``, ``rls``,
/// ``searcher`` as dicts, ``excitation_window_s``,
/// ``min_slip_spread_m_s``).
#[pyclass(module = "antislip", name = "OnlineEstimator")]
pub(crate) struct PyOnlineEstimator(OnlineEstimator<f64>);

#[pymethods]
impl PyOnlineEstimator {
    #[new]
    #[pyo3(signature = (**config))]
    fn new(config: Option<&Bound<'_, PyDict>>) -> Result<Self> {
        let config: EstimatorConfig<f64> = from_py(config, "estimator")?;
        Ok(Self(OnlineEstimator::new(config)?))
    }

    /// One period with a sample (slip velocity [m/s], μ [–]); returns the
    /// output: ``parameters``, ``optimal_slip`` [m/s], ``peak_mu`` [–],
    /// ``health``, ``rls`` (diagnostics) and ``search`` (result).
    fn update<'py>(
        &mut self,
        py: Python<'py>,
        slip_velocity: f64,
        mu: f64,
    ) -> Result<Bound<'py, PyDict>> {
        let out = guard(|| Ok(self.0.update(Sample::new(slip_velocity, mu))))?;
        to_py_dict(py, &out)
    }

    /// One period from measured signals: vehicle speed [m/s], wheel speed
    /// [rad/s], applied brake torque [N·m], nominal resistance f + W [N].
    #[pyo3(signature = (vehicle_speed, wheel_speed, brake_torque, resistance_force = 0.0))]
    fn update_measured<'py>(
        &mut self,
        py: Python<'py>,
        vehicle_speed: f64,
        wheel_speed: f64,
        brake_torque: f64,
        resistance_force: f64,
    ) -> Result<Bound<'py, PyDict>> {
        let input = MeasurementInput {
            vehicle_speed,
            wheel_speed,
            brake_torque,
            resistance_force,
        };
        let out = guard(|| Ok(self.0.update_measured(&input)))?;
        to_py_dict(py, &out)
    }

    /// Every sample of two equally long arrays, one period each; the
    /// outputs as a dict of arrays (nested keys joined with dots:
    /// ``rls.prior_error``, ``parameters[0]``, …). Runs without the GIL.
    fn update_many<'py>(
        &mut self,
        py: Python<'py>,
        slip_velocity: PyArrayLike1<'py, f64, AllowTypeChange>,
        mu: PyArrayLike1<'py, f64, AllowTypeChange>,
    ) -> Result<Bound<'py, PyDict>> {
        let samples = pairs(&slip_velocity, &mu)?;
        let estimator = &mut self.0;
        let columns = py.detach(|| {
            guard(|| {
                let mut columns = Columns::new();
                for (i, &(v, m)) in samples.iter().enumerate() {
                    let out = estimator.update(Sample::new(v, m));
                    columns.push(i as f64, &out).map_err(ser)?;
                }
                Ok(columns)
            })
        })?;
        columns_to_py(py, columns)
    }

    /// The last output (see :meth:`update`).
    #[getter]
    fn output<'py>(&self, py: Python<'py>) -> Result<Bound<'py, PyDict>> {
        to_py_dict(py, self.0.output())
    }

    /// β̂ = [c1, c2, a, b], shape (4,).
    #[getter]
    fn parameters<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, self.0.rls().parameters().to_vec())
    }

    /// The estimated curve.
    #[getter]
    fn curve(&self) -> PyDoubleExponential {
        PyDoubleExponential(self.0.rls().curve())
    }

    /// The RLS covariance P, shape (4, 4).
    #[getter]
    fn covariance<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        covariance(py, self.0.rls().covariance())
    }

    /// Which searcher runs each period.
    #[getter]
    fn searcher_kind(&self) -> &'static str {
        self.0.searcher().kind().name()
    }

    /// The configuration, defaults filled in.
    #[getter]
    fn config<'py>(&self, py: Python<'py>) -> Result<Bound<'py, PyDict>> {
        to_py_dict(py, &self.0.config())
    }

    /// Back to the initial state.
    fn reset(&mut self) {
        self.0.reset();
    }

    fn __repr__(&self) -> String {
        format!(
            "OnlineEstimator(searcher={:?}, parameters={:?})",
            self.0.searcher().kind().name(),
            self.0.rls().parameters()
        )
    }
}
