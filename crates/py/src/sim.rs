//! Scenarios, runs and the plant.

use std::path::PathBuf;

use antislip_sim::{
    AxleStream, ControllerSample, EstimatorSample, KeyPath, KeySegment, Override, Plant,
    PlantInput, PlantSample, PlantState, Recorder, RunningResistance, Scenario, ScenarioError,
    SensorSample, SpeedSample, Stream, Surface, SurfaceModel, TrackSample, VehicleSample,
    WheelsetParams, run,
};
use antislip_sweep::RunColumn;
use pyo3::exceptions::PyKeyError;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyList, PyString, PyTuple};

use crate::adhesion::{PyDoubleExponential, PyPeak, PyPolach, preset};
use crate::columns::{Columns, StackError, stack_into_py};
use crate::convert::{SerError, from_py, to_py, to_py_dict, to_toml, to_toml_table};
use crate::error::{Error, Reduce, Result, guard};

/// The recorded streams, the simulator's list ([`Stream::ALL`]): the car's
/// (`vehicle`, `track`, `speed`) and the per-axle ones (`plant`, `sensors`,
/// `estimator`, `controller`, see [`AXLE_STREAMS`]). `RunResult.streams`
/// and `read_mcap` give them in this order.
pub(crate) const STREAMS: [&str; Stream::COUNT] = {
    let mut names = [""; Stream::COUNT];
    let mut i = 0;
    while i < Stream::COUNT {
        names[i] = Stream::ALL[i].name();
        i += 1;
    }
    names
};

/// The streams recorded once per axle ([`AxleStream::ALL`]): their value
/// columns have shape (samples, axles). In the MCAP log they are
/// `/axle{i}/{name}`, i = 1..n.
pub(crate) const AXLE_STREAMS: [&str; AxleStream::ALL.len()] = {
    let mut names = [""; AxleStream::ALL.len()];
    let mut i = 0;
    while i < names.len() {
        names[i] = AxleStream::ALL[i].name();
        i += 1;
    }
    names
};

/// Which streams to keep, by [`Stream::index`].
type Keep = [bool; Stream::COUNT];

/// A recorder that fills columns for the streams asked for: one set of
/// columns per car stream, one per axle and per-axle stream.
struct ColumnRecorder {
    keep: Keep,
    car: [Columns; Stream::CAR.len()],
    axles: [Vec<Columns>; AxleStream::ALL.len()],
    error: Option<SerError>,
}

impl ColumnRecorder {
    fn new(keep: Keep) -> Self {
        Self {
            keep,
            car: Default::default(),
            axles: Default::default(),
            error: None,
        }
    }

    fn keep(&mut self, result: std::result::Result<(), SerError>) {
        if let Err(e) = result
            && self.error.is_none()
        {
            self.error = Some(e);
        }
    }

    fn car<T: serde::Serialize>(&mut self, stream: Stream, t: f64, sample: &T) {
        if self.keep[stream.index()] {
            let result = self.car[stream.index()].push(t, sample);
            self.keep(result);
        }
    }

    fn axle<T: serde::Serialize>(&mut self, stream: AxleStream, t: f64, axle: usize, sample: &T) {
        if self.keep[Stream::Axle(stream).index()] {
            let columns = &mut self.axles[stream.index()];
            if columns.len() <= axle {
                columns.resize_with(axle + 1, Columns::new);
            }
            let result = columns[axle].push(t, sample);
            self.keep(result);
        }
    }

    /// The recorded streams as `{name: {"time_s": ..., field: array}}`; the
    /// `speed` stream only when the run had a reference-speed estimator.
    fn into_py(self, py: Python<'_>) -> Result<Bound<'_, PyDict>> {
        if let Some(e) = self.error {
            return Err(Error::Internal(format!("cannot record a stream: {e}")));
        }
        let streams = PyDict::new(py);
        for (stream, columns) in Stream::CAR.into_iter().zip(self.car) {
            let present = stream != Stream::Speed || !columns.is_empty();
            if self.keep[stream.index()] && present {
                streams.set_item(stream.name(), columns.into_py(py)?)?;
            }
        }
        for (stream, axles) in AxleStream::ALL.into_iter().zip(self.axles) {
            let name = stream.name();
            if self.keep[Stream::Axle(stream).index()] {
                let stacked = stack_into_py(py, axles).map_err(|e| match e {
                    StackError::Python(e) => Error::Python(e),
                    e @ StackError::Times { .. } => {
                        Error::Internal(format!("cannot stack the `{name}` stream: {e}"))
                    }
                })?;
                streams.set_item(name, stacked)?;
            }
        }
        Ok(streams)
    }
}

impl Recorder for ColumnRecorder {
    fn start(&mut self, axles: usize) {
        for (stream, columns) in AxleStream::ALL.into_iter().zip(&mut self.axles) {
            if self.keep[Stream::Axle(stream).index()] {
                columns.resize_with(axles, Columns::new);
            }
        }
    }
    fn vehicle(&mut self, t: f64, sample: &VehicleSample) {
        self.car(Stream::Vehicle, t, sample);
    }
    fn track(&mut self, t: f64, sample: &TrackSample) {
        self.car(Stream::Track, t, sample);
    }
    fn speed(&mut self, t: f64, sample: &SpeedSample) {
        self.car(Stream::Speed, t, sample);
    }
    fn plant(&mut self, t: f64, axle: usize, sample: &PlantSample) {
        self.axle(AxleStream::Plant, t, axle, sample);
    }
    fn sensors(&mut self, t: f64, axle: usize, sample: &SensorSample) {
        self.axle(AxleStream::Sensors, t, axle, sample);
    }
    fn estimator(&mut self, t: f64, axle: usize, sample: &EstimatorSample) {
        self.axle(AxleStream::Estimator, t, axle, sample);
    }
    fn controller(&mut self, t: f64, axle: usize, sample: &ControllerSample) {
        self.axle(AxleStream::Controller, t, axle, sample);
    }
}

/// Each stream's fields and their numpy dtype names (`{"plant":
/// {"speed_m_s": "float64", "wheel_locked": "bool", ...}, ...}`), derived
/// from the simulator's sample types as the run's columns are: `read_mcap`
/// types a log's JSON numbers with it, so a log read back has the run's
/// dtypes.
#[pyfunction]
pub(crate) fn _stream_dtypes(py: Python<'_>) -> Result<Bound<'_, PyDict>> {
    fn fields<T: serde::Serialize + Default>(py: Python<'_>) -> Result<Bound<'_, PyDict>> {
        let mut columns = Columns::new();
        columns
            .push(0.0, &T::default())
            .map_err(|e| Error::Internal(format!("cannot list a sample's fields: {e}")))?;
        let d = PyDict::new(py);
        for (name, dtype) in columns.dtypes() {
            d.set_item(name, dtype)?;
        }
        Ok(d)
    }
    let d = PyDict::new(py);
    for stream in Stream::ALL {
        let dtypes = match stream {
            Stream::Vehicle => fields::<VehicleSample>(py)?,
            Stream::Track => fields::<TrackSample>(py)?,
            Stream::Speed => fields::<SpeedSample>(py)?,
            Stream::Axle(AxleStream::Plant) => fields::<PlantSample>(py)?,
            Stream::Axle(AxleStream::Sensors) => fields::<SensorSample>(py)?,
            Stream::Axle(AxleStream::Estimator) => fields::<EstimatorSample>(py)?,
            Stream::Axle(AxleStream::Controller) => fields::<ControllerSample>(py)?,
        };
        d.set_item(stream.name(), dtypes)?;
    }
    Ok(d)
}

/// Which streams `streams` asks for: `None` (the default) or `True` (all),
/// `False` (none) or an iterable of names.
fn selection(streams: Option<&Bound<'_, PyAny>>) -> Result<Keep> {
    let Some(streams) = streams else {
        return Ok([true; Stream::COUNT]);
    };
    if let Ok(b) = streams.cast::<PyBool>() {
        return Ok([b.is_true(); Stream::COUNT]);
    }
    if streams.is_instance_of::<PyString>() {
        return Err(Error::Parameter {
            message: "streams must be True, False or a list of stream names, not one string: write [\"plant\"]".into(),
            parameter: Some("streams".into()),
            value: None,
            range: Some(STREAMS.join(", ")),
        });
    }
    let mut keep = [false; Stream::COUNT];
    for name in streams.try_iter()? {
        let name: String = name?.extract()?;
        let i = Stream::from_name(&name)
            .map(Stream::index)
            .ok_or_else(|| Error::Parameter {
                message: format!("unknown stream `{name}`: use any of {}", STREAMS.join(", ")),
                parameter: Some("streams".into()),
                value: None,
                range: Some(STREAMS.join(", ")),
            })?;
        keep[i] = true;
    }
    Ok(keep)
}

/// A validated scenario: plant, track, sensors, estimator and controller
/// settings, as in a scenario file. Build it with :meth:`from_file`,
/// :meth:`from_toml` or :meth:`from_dict`; change fields with
/// :meth:`with_changes`; run it with :meth:`run`.
///
/// Scenarios are immutable and picklable (their TOML text travels), so a
/// sweep can send them to worker processes.
#[pyclass(module = "antislip", name = "Scenario", frozen)]
pub(crate) struct PyScenario(pub(crate) Scenario);

impl PyScenario {
    fn from_text(text: &str, file: &str) -> Result<Self> {
        guard(|| Ok(Self(Scenario::from_toml(text, file)?)))
    }
}

#[pymethods]
impl PyScenario {
    /// Reads and validates the scenario file at ``path``.
    #[staticmethod]
    fn from_file(path: PathBuf) -> Result<Self> {
        guard(|| Ok(Self(Scenario::from_file(&path)?)))
    }

    /// Parses and validates scenario TOML text; ``file`` names it in errors.
    #[staticmethod]
    #[pyo3(signature = (text, file = "<string>"))]
    fn from_toml(text: &str, file: &str) -> Result<Self> {
        Self::from_text(text, file)
    }

    /// Builds the scenario from a dict shaped as the TOML file (nested
    /// dicts for tables, lists of dicts for ``track.surface`` and
    /// ``track.curve``; ``None`` values mean "the default"). Errors name the
    /// field (a dict has no lines).
    #[staticmethod]
    #[pyo3(signature = (data, file = "<dict>"))]
    fn from_dict(data: &Bound<'_, PyDict>, file: &str) -> Result<Self> {
        let table = to_toml_table(data, "")?;
        guard(|| Ok(Self(Scenario::from_document(table, file)?)))
    }

    /// A new scenario with fields changed: ``changes`` maps dotted keys
    /// (``"controller.period_s"``, ``"track.surface[1].preset"``) to values;
    /// ``None`` removes a key (back to its default). The same overrides as
    /// the CLI's ``--set`` (the simulator's one implementation): the nominal
    /// models follow the wheelset unless set themselves, and an error in a
    /// change names the change.
    fn with_changes(&self, changes: &Bound<'_, PyDict>) -> Result<Self> {
        let mut overrides = Vec::with_capacity(changes.len());
        for (key, value) in changes.iter() {
            let key_repr = key.repr()?.to_string();
            let key: String = key.extract().map_err(|_| {
                Error::config(
                    "",
                    "change keys must be strings such as \"controller.period_s\"",
                )
            })?;
            let label = format!("with_changes({{{}: {}}})", key_repr, value.repr()?);
            let value = if value.is_none() {
                None
            } else {
                Some(to_toml(&value, &key)?)
            };
            let path = key.parse::<KeyPath>().map_err(|message| {
                Error::from(ScenarioError {
                    file: self.0.file().to_owned(),
                    location: None,
                    path: key.clone(),
                    message,
                    via: Some(label.clone()),
                })
            })?;
            overrides.push(Override {
                key: path,
                value,
                label,
            });
        }
        guard(|| Ok(Self(self.0.with_overrides(&overrides)?)))
    }

    /// Every setting, defaults filled in, as a dict shaped as the TOML file.
    fn to_dict<'py>(&self, py: Python<'py>) -> Result<Bound<'py, PyDict>> {
        to_py_dict(py, self.0.settings())
    }

    /// The value at a dotted key (``"controller.stsmc.k1_sqrt_m_per_s"``,
    /// ``"track.surface[0].preset"``), defaults filled in.
    fn get<'py>(&self, py: Python<'py>, key: &str) -> Result<Bound<'py, PyAny>> {
        let path = key
            .parse::<KeyPath>()
            .map_err(|message| Error::config(key, message))?;
        let mut value = to_py(py, self.0.settings())?;
        for segment in path.segments() {
            let missing = || {
                Error::Python(PyKeyError::new_err(format!(
                    "the scenario has no field `{key}`"
                )))
            };
            value = match segment {
                KeySegment::Key(name) => value
                    .cast::<PyDict>()
                    .map_err(|_| missing())?
                    .get_item(name)?
                    .ok_or_else(missing)?,
                KeySegment::Index(i) => value
                    .cast::<PyList>()
                    .map_err(|_| missing())?
                    .get_item(*i)
                    .map_err(|_| missing())?,
            };
        }
        Ok(value)
    }

    /// The scenario's TOML text (what logs store).
    #[getter]
    fn toml(&self) -> String {
        self.0.toml_text()
    }

    /// The file it came from (or ``"<string>"``, ``"<dict>"``).
    #[getter]
    fn file(&self) -> &str {
        self.0.file()
    }

    /// Its short name.
    #[getter]
    fn name(&self) -> &str {
        self.0.name()
    }

    /// What it demonstrates.
    #[getter]
    fn description(&self) -> &str {
        self.0.description()
    }

    /// The seed of every random stream (sensor noise, DE).
    #[getter]
    fn seed(&self) -> u64 {
        self.0.seed()
    }

    /// Gain-check warnings (condition (48), explicit chattering), as the CLI prints them.
    #[getter]
    fn warnings(&self) -> Result<Vec<String>> {
        guard(|| Ok(self.0.warnings()))
    }

    /// The gain-check warnings that apply and that the scenario
    /// acknowledges (``acknowledged_warnings = ["condition-48"]``): left
    /// out of :attr:`warnings`.
    #[getter]
    fn acknowledged_warnings(&self) -> Result<Vec<String>> {
        guard(|| Ok(self.0.acknowledged_warnings()))
    }

    /// Runs the scenario to its end without holding the GIL (threads run
    /// scenarios in parallel). ``streams``: ``None`` (the default) or
    /// ``True`` records every stream, ``False`` none (metrics only, the
    /// fastest), or a list of some of :data:`STREAMS` (``"vehicle"``,
    /// ``"track"``, ``"speed"``, ``"plant"``, ``"sensors"``,
    /// ``"estimator"``, ``"controller"``). ``"speed"`` is there only for a
    /// scenario with a ``[speed_estimator]``.
    #[pyo3(signature = (streams = None))]
    fn run(&self, py: Python<'_>, streams: Option<&Bound<'_, PyAny>>) -> Result<PyRunResult> {
        let keep = selection(streams)?;
        let scenario = &self.0;
        let (result, recorder) = py.detach(|| {
            guard(|| {
                let mut recorder = ColumnRecorder::new(keep);
                let result = run(scenario, &mut recorder);
                Ok((result, recorder))
            })
        })?;
        let streams = recorder.into_py(py)?;
        Ok(PyRunResult {
            stop_reason: to_py(py, &result.stop_reason)?.extract()?,
            metrics: to_py_dict(py, &result.metrics)?.unbind(),
            warnings: result.warnings,
            final_time_s: result.final_time_s,
            streams: streams.unbind(),
        })
    }

    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> Reduce<'py, (String, String)> {
        let me = slf.get();
        Ok((
            slf.get_type().getattr("from_toml")?,
            (me.0.toml_text(), me.0.file().to_owned()),
        ))
    }

    fn __repr__(&self) -> String {
        format!(
            "Scenario(name={:?}, file={:?})",
            self.0.name(),
            self.0.file()
        )
    }
}

/// The outcome of :meth:`Scenario.run`.
///
/// ``streams`` maps each recorded stream to a dict of numpy arrays:
/// ``"time_s"`` (the simulated time [s] on the log's nanosecond grid,
/// shape (samples,)) and one array per field, named with its unit as in
/// the MCAP log (``speed_m_s``, ``applied_torque_n_m``, …). The car's
/// streams ``"vehicle"``, ``"track"`` and ``"speed"`` (only with a
/// ``[speed_estimator]``) have 1-D fields; the per-axle streams
/// ``"plant"``, ``"sensors"``, ``"estimator"`` and ``"controller"`` have
/// fields of shape (samples, axles), column i for axle i + 1 (the leading
/// axle first), also for one axle: (samples, 1).
/// ``result["plant"]`` is ``result.streams["plant"]``.
#[pyclass(module = "antislip", name = "RunResult", frozen)]
pub(crate) struct PyRunResult {
    stop_reason: String,
    metrics: Py<PyDict>,
    warnings: Vec<String>,
    final_time_s: f64,
    streams: Py<PyDict>,
}

#[pymethods]
impl PyRunResult {
    #[new]
    fn new(
        stop_reason: String,
        metrics: Bound<'_, PyDict>,
        warnings: Vec<String>,
        final_time_s: f64,
        streams: Bound<'_, PyDict>,
    ) -> Self {
        Self {
            stop_reason,
            metrics: metrics.unbind(),
            warnings,
            final_time_s,
            streams: streams.unbind(),
        }
    }

    /// Why the run ended: ``"standstill"`` or ``"time-limit"``.
    #[getter]
    fn stop_reason(&self) -> &str {
        &self.stop_reason
    }

    /// The metrics of model §7.1 (``rms_error_to_optimum_m_s``,
    /// ``stopping_distance_m``, ``torque_total_variation_per_s``, …), as
    /// ``antislip run --json`` prints them (NaN kept as NaN).
    #[getter]
    fn metrics<'py>(&self, py: Python<'py>) -> Bound<'py, PyDict> {
        self.metrics.bind(py).clone()
    }

    /// Gain-check and configuration warnings.
    #[getter]
    fn warnings(&self) -> Vec<String> {
        self.warnings.clone()
    }

    /// Simulated time at the end [s].
    #[getter]
    fn final_time_s(&self) -> f64 {
        self.final_time_s
    }

    /// Recorded streams: name → {field → numpy array}.
    #[getter]
    fn streams<'py>(&self, py: Python<'py>) -> Bound<'py, PyDict> {
        self.streams.bind(py).clone()
    }

    fn __getitem__<'py>(&self, py: Python<'py>, stream: &str) -> Result<Bound<'py, PyAny>> {
        self.stream(py, stream)
    }

    fn __contains__(&self, py: Python<'_>, stream: &str) -> PyResult<bool> {
        self.streams.bind(py).contains(stream)
    }

    /// ``{"stop_reason", "metrics", "warnings", "final_time_s"}``: the
    /// summary, shaped as the CLI's ``--json`` output.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        d.set_item(RunColumn::StopReason.name(), &self.stop_reason)?;
        d.set_item("metrics", self.metrics.bind(py))?;
        d.set_item("warnings", &self.warnings)?;
        d.set_item(RunColumn::FinalTime.name(), self.final_time_s)?;
        Ok(d)
    }

    /// The streams as pandas DataFrames indexed by ``time_s`` [s]: one
    /// DataFrame for ``stream``, or a dict of all. A car stream has one
    /// column per field; a per-axle stream has two column levels,
    /// ``("field", "axle")`` with the axles numbered 1..n as in the log's
    /// topics: ``frame["slip_m_s"]`` is a frame with one column per axle,
    /// ``frame[("slip_m_s", 2)]`` one series, ``frame.xs(2, axis=1,
    /// level="axle")`` the table of axle 2. Needs pandas (not a dependency
    /// of antislip).
    #[pyo3(signature = (stream = None))]
    fn to_pandas<'py>(&self, py: Python<'py>, stream: Option<&str>) -> Result<Bound<'py, PyAny>> {
        if py.import("pandas").is_err() {
            return Err(Error::Python(pyo3::exceptions::PyImportError::new_err(
                "RunResult.to_pandas() needs pandas, which antislip does not require: pip install pandas",
            )));
        }
        let to_frame = py.import("antislip._frames")?.getattr("stream_frame")?;
        let frame = |name: &str| -> Result<Bound<'py, PyAny>> {
            let columns = self.stream(py, name)?;
            Ok(to_frame.call1((columns,))?)
        };
        match stream {
            Some(name) => frame(name),
            None => {
                let d = PyDict::new(py);
                for (name, _) in self.streams.bind(py).iter() {
                    let name: String = name.extract()?;
                    d.set_item(&name, frame(&name)?)?;
                }
                Ok(d.into_any())
            }
        }
    }

    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> Reduce<'py, Bound<'py, PyTuple>> {
        let py = slf.py();
        let me = slf.get();
        let args = (
            me.stop_reason.clone(),
            me.metrics.bind(py).clone(),
            me.warnings.clone(),
            me.final_time_s,
            me.streams.bind(py).clone(),
        )
            .into_pyobject(py)?;
        Ok((slf.get_type().into_any(), args))
    }

    fn __repr__(&self, py: Python<'_>) -> String {
        let names: Vec<String> = self
            .streams
            .bind(py)
            .keys()
            .iter()
            .filter_map(|k| k.extract().ok())
            .collect();
        format!(
            "RunResult(stop_reason={:?}, final_time_s={:?}, streams={names:?})",
            self.stop_reason, self.final_time_s
        )
    }
}

impl PyRunResult {
    fn stream<'py>(&self, py: Python<'py>, stream: &str) -> Result<Bound<'py, PyAny>> {
        self.streams.bind(py).get_item(stream)?.ok_or_else(|| {
            let why = if stream == "speed" {
                "the stream `speed` is not in this result: either the scenario has no reference-speed estimator ([speed_estimator]; its units get the measured speed, which the `vehicle` stream holds as speed_estimate_m_s) or the run did not record it (run with streams=True or include \"speed\")".to_owned()
            } else if STREAMS.contains(&stream) {
                format!("the stream `{stream}` was not recorded: run with streams=True or include \"{stream}\"")
            } else {
                format!("unknown stream `{stream}`: use one of {}", STREAMS.join(", "))
            };
            Error::Python(PyKeyError::new_err(why))
        })
    }
}

/// Runs the scenario file at ``path`` as the CLI does (no recording) and
/// returns ``serde_json`` of the result: an independent path to the same
/// numbers, for the tests.
#[pyfunction]
pub(crate) fn _reference_run_json(py: Python<'_>, path: PathBuf) -> Result<String> {
    py.detach(|| {
        guard(|| {
            let scenario = Scenario::from_file(&path)?;
            let result = run(&scenario, &mut antislip_sim::NullRecorder);
            serde_json::to_string(&result).map_err(|e| Error::Internal(e.to_string()))
        })
    })
}

/// Raises the error a Rust panic becomes (``InternalError``), for the tests.
#[pyfunction]
pub(crate) fn _panic_for_tests(message: &str) -> Result<()> {
    guard(|| panic!("{message}"))
}

// ------------------------------------------------------------------ plant

/// The plant's state: position x [m], vehicle speed v [m/s], wheel angular
/// speed ω [rad/s].
#[pyclass(module = "antislip", name = "PlantState", frozen, eq, get_all)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct PyPlantState {
    /// x [m].
    position: f64,
    /// v [m/s].
    speed: f64,
    /// ω [rad/s].
    wheel_speed: f64,
}

impl From<PlantState> for PyPlantState {
    fn from(s: PlantState) -> Self {
        Self {
            position: s.position,
            speed: s.speed,
            wheel_speed: s.wheel_speed,
        }
    }
}

impl From<&PyPlantState> for PlantState {
    fn from(s: &PyPlantState) -> Self {
        Self {
            position: s.position,
            speed: s.speed,
            wheel_speed: s.wheel_speed,
        }
    }
}

#[pymethods]
impl PyPlantState {
    #[new]
    #[pyo3(signature = (position, speed, wheel_speed))]
    fn new(position: f64, speed: f64, wheel_speed: f64) -> Self {
        Self {
            position,
            speed,
            wheel_speed,
        }
    }

    /// v_s = v − r·ω [m/s] for wheel radius ``radius`` [m].
    fn slip_velocity(&self, radius: f64) -> f64 {
        PlantState::from(self).slip_velocity(radius)
    }

    fn __repr__(&self) -> String {
        format!(
            "PlantState(position={:?}, speed={:?}, wheel_speed={:?})",
            self.position, self.speed, self.wheel_speed
        )
    }

    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> Reduce<'py, (f64, f64, f64)> {
        let s = slf.get();
        Ok((
            slf.get_type().into_any(),
            (s.position, s.speed, s.wheel_speed),
        ))
    }
}

/// A rail surface from a Python object: a curve, a Polach model or a preset name.
fn surface(obj: &Bound<'_, PyAny>) -> Result<Surface> {
    let model = if let Ok(c) = obj.cast::<PyDoubleExponential>() {
        SurfaceModel::DoubleExponential(c.get().0)
    } else if let Ok(p) = obj.cast::<PyPolach>() {
        SurfaceModel::Polach(p.get().model)
    } else if let Ok(name) = obj.extract::<String>() {
        SurfaceModel::DoubleExponential(preset(&name)?.curve())
    } else {
        return Err(Error::Python(pyo3::exceptions::PyTypeError::new_err(
            "surface must be a DoubleExponential, a Polach model or a preset name",
        )));
    };
    Ok(Surface {
        previous: None,
        current: model,
        weight: 1.0,
    })
}

fn check_input(brake_torque: f64, curve_resistance: f64) -> Result<()> {
    if !(brake_torque.is_finite() && brake_torque >= 0.0) {
        return Err(Error::parameter(
            "brake_torque",
            brake_torque,
            "a finite torque ≥ 0 N·m",
        ));
    }
    if !(curve_resistance.is_finite() && curve_resistance >= 0.0) {
        return Err(Error::parameter(
            "curve_resistance",
            curve_resistance,
            "a finite force ≥ 0 N",
        ));
    }
    Ok(())
}

/// The wheelset braking model (model §2, sign-corrected):
/// ẋ = v, m·v̇ = −F_a − f − W, J·ω̇ = F_a·r − T_b, F_a = μ(v_s)·m·g, stepped
/// with RK4. ``wheelset``: ``mass_kg``, ``inertia_kg_m2``, ``radius_m``,
/// ``gravity_m_s2``, ``train_length_m``; ``resistance``: ``constant_n``,
/// ``linear_n_per_m_s``, ``quadratic_n_per_m2_s2`` (Davis form). Missing
/// keys take the scenario defaults (paper Table 3).
#[pyclass(module = "antislip", name = "Plant", frozen)]
pub(crate) struct PyPlant(Plant);

#[pymethods]
impl PyPlant {
    #[new]
    #[pyo3(signature = (wheelset = None, resistance = None))]
    fn new(
        wheelset: Option<&Bound<'_, PyDict>>,
        resistance: Option<&Bound<'_, PyDict>>,
    ) -> Result<Self> {
        let w: WheelsetParams = from_py(wheelset, "wheelset")?;
        let r: RunningResistance = from_py(resistance, "resistance")?;
        for (name, value) in [
            ("wheelset.mass_kg", w.mass_kg),
            ("wheelset.inertia_kg_m2", w.inertia_kg_m2),
            ("wheelset.radius_m", w.radius_m),
            ("wheelset.gravity_m_s2", w.gravity_m_s2),
            ("wheelset.train_length_m", w.train_length_m),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(Error::parameter(name, value, "a finite number > 0"));
            }
        }
        for (name, value) in [
            ("resistance.constant_n", r.constant_n),
            ("resistance.linear_n_per_m_s", r.linear_n_per_m_s),
            ("resistance.quadratic_n_per_m2_s2", r.quadratic_n_per_m2_s2),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(Error::parameter(name, value, "a finite number >= 0"));
            }
        }
        Ok(Self(Plant {
            wheelset: w,
            resistance: r,
        }))
    }

    /// The wheelset parameters.
    #[getter]
    fn wheelset<'py>(&self, py: Python<'py>) -> Result<Bound<'py, PyDict>> {
        to_py_dict(py, &self.0.wheelset)
    }

    /// The running-resistance coefficients.
    #[getter]
    fn resistance<'py>(&self, py: Python<'py>) -> Result<Bound<'py, PyDict>> {
        to_py_dict(py, &self.0.resistance)
    }

    /// The state rolling at ``speed`` [m/s] with slip ``slip`` [m/s] at ``position`` [m].
    #[pyo3(signature = (speed, slip = 0.0, position = 0.0))]
    fn initial_state(&self, speed: f64, slip: f64, position: f64) -> PyPlantState {
        PyPlantState {
            position,
            speed,
            wheel_speed: (speed - slip) / self.0.wheelset.radius_m,
        }
    }

    /// One RK4 step of ``dt`` [s] from ``state`` with brake torque
    /// ``brake_torque`` [N·m] held, on ``surface`` (a curve, a Polach model
    /// or a preset name), with curve resistance ``curve_resistance`` [N].
    #[pyo3(signature = (state, brake_torque, dt, surface, curve_resistance = 0.0))]
    fn step(
        &self,
        state: &PyPlantState,
        brake_torque: f64,
        dt: f64,
        surface: &Bound<'_, PyAny>,
        curve_resistance: f64,
    ) -> Result<PyPlantState> {
        check_input(brake_torque, curve_resistance)?;
        if !(dt.is_finite() && dt > 0.0) {
            return Err(Error::parameter("dt", dt, "a finite step > 0 s"));
        }
        let surface = self::surface(surface)?;
        let state = PlantState::from(state);
        guard(|| {
            let input = PlantInput {
                brake_torque,
                curve_resistance,
                surface: &surface,
            };
            Ok(self.0.step(&state, &input, dt).into())
        })
    }

    /// The derivative (ẋ [m/s], v̇ [m/s²], ω̇ [rad/s²]) at ``state``, as a PlantState.
    #[pyo3(signature = (state, brake_torque, surface, curve_resistance = 0.0))]
    fn derivative(
        &self,
        state: &PyPlantState,
        brake_torque: f64,
        surface: &Bound<'_, PyAny>,
        curve_resistance: f64,
    ) -> Result<PyPlantState> {
        check_input(brake_torque, curve_resistance)?;
        let surface = self::surface(surface)?;
        let state = PlantState::from(state);
        guard(|| {
            let mut dx = PlantState::default();
            let input = PlantInput {
                brake_torque,
                curve_resistance,
                surface: &surface,
            };
            self.0.derivative(&state, &input, &mut dx);
            Ok(dx.into())
        })
    }

    /// The forces at ``state``: ``mu`` [–], ``adhesion`` F_a [N],
    /// ``running_resistance`` f [N], ``curve_resistance`` W [N].
    #[pyo3(signature = (state, surface, curve_resistance = 0.0))]
    fn forces<'py>(
        &self,
        py: Python<'py>,
        state: &PyPlantState,
        surface: &Bound<'_, PyAny>,
        curve_resistance: f64,
    ) -> Result<Bound<'py, PyDict>> {
        check_input(0.0, curve_resistance)?;
        let surface = self::surface(surface)?;
        let state = PlantState::from(state);
        let f = guard(|| {
            Ok(self.0.forces(
                &state,
                &PlantInput {
                    brake_torque: 0.0,
                    curve_resistance,
                    surface: &surface,
                },
            ))
        })?;
        let d = PyDict::new(py);
        d.set_item("mu", f.mu)?;
        d.set_item("adhesion", f.adhesion)?;
        d.set_item("running_resistance", f.running_resistance)?;
        d.set_item("curve_resistance", f.curve_resistance)?;
        Ok(d)
    }

    /// The true peak of ``surface`` at ``state``'s speed.
    fn true_peak(&self, state: &PyPlantState, surface: &Bound<'_, PyAny>) -> Result<PyPeak> {
        let surface = self::surface(surface)?;
        let state = PlantState::from(state);
        guard(|| Ok(self.0.true_peak(&surface, &state).into()))
    }

    /// Running resistance f(v) [N] at vehicle speed ``speed`` [m/s].
    fn running_resistance(&self, speed: f64) -> f64 {
        self.0.resistance.force(speed)
    }

    fn __repr__(&self) -> String {
        let w = &self.0.wheelset;
        format!(
            "Plant(mass_kg={:?}, inertia_kg_m2={:?}, radius_m={:?})",
            w.mass_kg, w.inertia_kg_m2, w.radius_m
        )
    }
}

/// Curve resistance W [N] (model §2.2): w = 600/R per kN of weight when the
/// curve (length ``length_m``) is at least as long as the train
/// (``train_length_m``), w·l_r/l_t when it is shorter; W = w·weight/1000,
/// with ``weight_n`` = m·g [N] and ``radius_m`` R [m].
#[pyfunction]
pub(crate) fn curve_resistance(
    radius_m: f64,
    length_m: f64,
    train_length_m: f64,
    weight_n: f64,
) -> Result<f64> {
    for (name, value) in [
        ("radius_m", radius_m),
        ("length_m", length_m),
        ("train_length_m", train_length_m),
    ] {
        if !(value.is_finite() && value > 0.0) {
            return Err(Error::parameter(name, value, "a finite length > 0 m"));
        }
    }
    Ok(antislip_sim::curve_resistance(
        radius_m,
        length_m,
        train_length_m,
        weight_n,
    ))
}
