//! Scenario files (TOML): a raw serde layer (`deny_unknown_fields`), then a
//! validated [`Scenario`]. Every error names the file, line, column and
//! field path, and what to change.

use std::fmt;
use std::path::Path;

use antislip_adhesion::{
    DoubleExponential, DoubleExponentialParams, Polach, PolachParams, Preset, SlidingFloor,
};
use antislip_controller::ControllerConfig;
use antislip_estimator::EstimatorConfig;
use serde::{Deserialize, Serialize};

use crate::plant::{RunningResistance, WheelsetParams};
use crate::sensors::{ActuatorConfig, SensorConfig};
use crate::track::{CurveSegment, Start, SurfaceModel, SurfaceSegment, Track, Transition};

/// A scenario file that cannot be used, with where and what to change.
#[derive(Debug, Clone, PartialEq)]
pub struct ScenarioError {
    /// The file name (or `<string>`).
    pub file: String,
    /// 1-based line and column, when the problem has a place in the file.
    pub location: Option<(usize, usize)>,
    /// The field path (`controller.period_s`, `track.surface[1].preset`).
    pub path: String,
    /// What is wrong and what to change.
    pub message: String,
}

impl fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file)?;
        if let Some((line, column)) = self.location {
            write!(f, ":{line}:{column}")?;
        }
        if !self.path.is_empty() {
            write!(f, ": field `{}`", self.path)?;
        }
        write!(f, ": {}", self.message)
    }
}

impl std::error::Error for ScenarioError {}

// ---------------------------------------------------------------- raw layer

/// The scenario file as written. Field names carry their units.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawScenario {
    /// Short name of the scenario (used in logs and tables).
    #[serde(default)]
    pub name: String,
    /// What the scenario demonstrates.
    #[serde(default)]
    pub description: String,
    /// Seed of every random stream (sensor noise, DE).
    #[serde(default)]
    pub seed: u64,
    /// Periods and stop conditions.
    #[serde(default)]
    pub simulation: SimulationSettings,
    /// The state at t = 0.
    #[serde(default)]
    pub initial: InitialState,
    /// Mechanical parameters of the wheelset.
    #[serde(default)]
    pub wheelset: WheelsetParams,
    /// Running resistance (Davis form).
    #[serde(default)]
    pub resistance: RunningResistance,
    /// The braking demand.
    #[serde(default)]
    pub demand: DemandSettings,
    /// Surfaces and curves.
    #[serde(default)]
    pub track: RawTrack,
    /// Speed sensors.
    #[serde(default)]
    pub sensors: SensorConfig,
    /// Brake actuator.
    #[serde(default)]
    pub actuator: ActuatorConfig,
    /// The online estimator: measurement (SPEC §4), RLS and optimum searcher.
    #[serde(default)]
    pub estimator: EstimatorConfig<f64>,
    /// The reference shaper between the estimator and the controller.
    #[serde(default)]
    pub reference: ReferenceSettings,
    /// The brake controller.
    #[serde(default)]
    pub controller: ControllerConfig<f64>,
}

/// Where the slip reference comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ReferenceSource {
    /// The online estimator's optimum (the paper's strategy). The default.
    #[default]
    Estimator,
    /// The plant's true optimum (an oracle): isolates the controller from
    /// the estimator, as SPEC §6's prototype with an ideal reference did.
    TrueOptimum,
}

/// Which adhesion curve the controller's feedforward F̂_a = μ(v_s)·m·g is
/// read from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum AdhesionFeedforward {
    /// The estimator's curve (the paper's strategy). The default.
    #[default]
    EstimatedCurve,
    /// The plant's true curve (an oracle). With `source = "true-optimum"`
    /// this is the ideal-knowledge loop of SPEC §6's prototype: only the
    /// control law differs from a perfect one, so estimator error and
    /// control-law error can be told apart.
    TrueCurve,
}

/// How the estimated optimum becomes the controller's reference.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ReferenceSettings {
    /// Where the reference comes from: `"estimator"` (default) or
    /// `"true-optimum"`.
    pub source: ReferenceSource,
    /// Where the feedforward's adhesion force comes from:
    /// `"estimated-curve"` (default) or `"true-curve"`.
    pub adhesion_feedforward: AdhesionFeedforward,
    /// Largest rate of change of the slip reference [m/s²]; 0 = none (the
    /// reference jumps to each new estimate). The rate passes to the
    /// controller's feedforward as v̇_s,ref. Default 5 m/s²: a one-period
    /// outlier of the estimate moves the reference by at most 5·0.016 =
    /// 0.08 m/s, while a real change of the optimum (about 1 m/s between
    /// surfaces) is followed within 0.2 s, well inside the paper's 0.5 s.
    pub rate_limit_m_s2: f64,
    /// Time constant of the first-order low-pass after the rate limit [s];
    /// 0 = none.
    pub time_constant_s: f64,
}

impl Default for ReferenceSettings {
    fn default() -> Self {
        Self {
            source: ReferenceSource::Estimator,
            adhesion_feedforward: AdhesionFeedforward::EstimatedCurve,
            rate_limit_m_s2: 5.0,
            time_constant_s: 0.05,
        }
    }
}

/// Periods and stop conditions.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimulationSettings {
    /// RK4 plant step dt [s] (1e-4).
    pub dt_s: f64,
    /// Time limit [s] (6).
    pub duration_s: f64,
    /// The run ends when v falls to this speed [m/s] (0.1).
    pub stop_speed_m_s: f64,
}

impl Default for SimulationSettings {
    fn default() -> Self {
        Self {
            dt_s: 1e-4,
            duration_s: 6.0,
            stop_speed_m_s: 0.1,
        }
    }
}

/// The state at t = 0.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct InitialState {
    /// v(0) [m/s] (20 m/s = 72 km/h).
    pub speed_m_s: f64,
    /// v_s(0) = v(0) − r·ω(0) [m/s] (0: rolling).
    pub slip_m_s: f64,
    /// x(0) [m] (0).
    pub position_m: f64,
}

impl Default for InitialState {
    fn default() -> Self {
        Self {
            speed_m_s: 20.0,
            slip_m_s: 0.0,
            position_m: 0.0,
        }
    }
}

/// The braking demand: what the driver or the ATO asks for.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, tag = "kind", rename_all = "kebab-case")]
pub enum DemandSettings {
    /// Emergency: the controller's torque limit is the demand, so the
    /// anti-slip controller tracks the optimum. The default.
    #[default]
    Maximum,
    /// A deceleration [m/s²], converted with the nominal model:
    /// T = (m·a − f − W)·r + J·a/r.
    Deceleration {
        /// Demanded deceleration [m/s²], > 0.
        deceleration_m_s2: f64,
    },
    /// A constant brake torque [N·m].
    Torque {
        /// Demanded torque [N·m], ≥ 0.
        torque_n_m: f64,
    },
}

/// Surfaces and curves as written.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawTrack {
    /// Rail-surface segments; the first must start at 0 s or 0 m.
    #[serde(default)]
    pub surface: Vec<RawSurface>,
    /// Curves.
    #[serde(default)]
    pub curve: Vec<RawCurve>,
}

/// One surface segment as written: a start (`start_s` or `start_m`) and one
/// model (`preset`, `double_exponential`, `polach` or `polach_mu0`).
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawSurface {
    /// Start time [s].
    pub start_s: Option<f64>,
    /// Start position [m].
    pub start_m: Option<f64>,
    /// A double-exponential preset: dry, wet, ice, dry-moving, wet-moving, ice-moving.
    pub preset: Option<String>,
    /// Explicit double-exponential parameters.
    pub double_exponential: Option<DoubleExponentialParams>,
    /// A Polach set by name ("dry", "wet") or explicit parameters.
    pub polach: Option<RawPolach>,
    /// A Polach set from one zero-slip friction coefficient (Open Rails mapping).
    pub polach_mu0: Option<f64>,
    /// Smooth transition from the previous surface: time constant [s]
    /// (for time-started segments) or length constant [m] (position-started).
    pub transition: Option<f64>,
    /// A sliding floor for a double-exponential surface (`preset` or
    /// `double_exponential`): A = μ(∞)/μ* in [0, 1), so a locked wheel keeps
    /// the fraction A of the peak adhesion instead of none (Polach's
    /// A = 0.4 is the usual value). Absent: the paper's curve, which falls
    /// to 0. Polach surfaces have their own A.
    pub sliding_floor: Option<f64>,
}

/// A Polach set: by name or explicit.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(untagged)]
pub enum RawPolach {
    /// "dry" or "wet" (Polach 2005).
    Named(String),
    /// Explicit parameters.
    Params(PolachParams),
}

/// One curve as written.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawCurve {
    /// Entry time [s].
    pub start_s: Option<f64>,
    /// Entry position [m].
    pub start_m: Option<f64>,
    /// R [m], > 0.
    pub radius_m: f64,
    /// l_r [m], > 0.
    pub length_m: f64,
}

// ---------------------------------------------------------- validated layer

/// How the braking demand is given, validated.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Demand {
    /// Emergency: the torque limit.
    Maximum,
    /// A deceleration [m/s²].
    Deceleration(f64),
    /// A torque [N·m].
    Torque(f64),
}

/// A validated scenario, ready to run.
#[derive(Debug, Clone)]
pub struct Scenario {
    /// The raw settings, as parsed (after overrides).
    pub raw: RawScenario,
    /// The validated track.
    pub track: Track,
    /// The demand.
    pub demand: Demand,
    /// The TOML text the scenario came from (stored in logs).
    pub source: String,
    /// The file it came from.
    pub file: String,
}

impl Scenario {
    /// Reads and validates the scenario file at `path`.
    ///
    /// # Errors
    /// [`ScenarioError`] naming the file, the place and the field.
    pub fn from_file(path: impl AsRef<Path>) -> Result<Self, ScenarioError> {
        Self::from_file_with_overrides(path, &[])
    }

    /// Reads the file at `path`, applies `key=value` overrides (a dotted key
    /// path and a TOML value, or a bare string), and validates.
    ///
    /// # Errors
    /// [`ScenarioError`] naming the file, the place and the field.
    pub fn from_file_with_overrides(
        path: impl AsRef<Path>,
        overrides: &[(String, String)],
    ) -> Result<Self, ScenarioError> {
        let path = path.as_ref();
        let file = path.display().to_string();
        let bytes = std::fs::read(path).map_err(|e| ScenarioError {
            file: file.clone(),
            location: None,
            path: String::new(),
            message: format!("cannot read the file: {e}"),
        })?;
        let text = String::from_utf8(bytes).map_err(|e| ScenarioError {
            file: file.clone(),
            location: None,
            path: String::new(),
            message: format!(
                "not a text file (invalid UTF-8 at byte {}): a scenario is a TOML file",
                e.utf8_error().valid_up_to()
            ),
        })?;
        Self::from_toml_with_overrides(&text, &file, overrides)
    }

    /// Parses and validates scenario text; `file` names it in errors.
    ///
    /// # Errors
    /// [`ScenarioError`] naming the file, the place and the field.
    pub fn from_toml(text: &str, file: &str) -> Result<Self, ScenarioError> {
        Self::from_toml_with_overrides(text, file, &[])
    }

    /// Parses `text`, applies `overrides`, validates.
    ///
    /// # Errors
    /// [`ScenarioError`] naming the file, the place and the field.
    pub fn from_toml_with_overrides(
        text: &str,
        file: &str,
        overrides: &[(String, String)],
    ) -> Result<Self, ScenarioError> {
        let source = if overrides.is_empty() {
            text.to_owned()
        } else {
            apply_overrides(text, file, overrides)?
        };
        let mut raw = parse_raw(&source, file)?;
        fill_nominal_models(&mut raw, &source);
        Self::from_raw(raw, source, file)
    }

    /// Validates an already-parsed raw scenario (for example one built from
    /// Python); `source` is stored in logs.
    ///
    /// # Errors
    /// [`ScenarioError`] naming the field and what to change.
    pub fn from_raw(raw: RawScenario, source: String, file: &str) -> Result<Self, ScenarioError> {
        let fail = |path: &str, message: String| {
            let location = locate(&source, path);
            ScenarioError {
                file: file.to_owned(),
                location,
                path: path.to_owned(),
                message,
            }
        };
        validate_numbers(&raw).map_err(|(p, m)| fail(&p, m))?;
        let track = build_track(&raw).map_err(|(p, m)| fail(&p, m))?;
        let demand = match raw.demand {
            DemandSettings::Maximum => Demand::Maximum,
            DemandSettings::Deceleration { deceleration_m_s2 } => {
                Demand::Deceleration(deceleration_m_s2)
            }
            DemandSettings::Torque { torque_n_m } => Demand::Torque(torque_n_m),
        };
        // The estimator and controller validate their own configs.
        check(
            (raw.estimator.measurement.period - raw.estimator.period).abs() <= 1e-12,
            "estimator.measurement.period",
            || format!(
                "the measurement period {} s differs from the estimation period {} s: leave it out (it follows estimator.period) or make them equal",
                raw.estimator.measurement.period, raw.estimator.period
            ),
        )
        .map_err(|(p, m)| fail(&p, m))?;
        antislip_estimator::OnlineEstimator::new(raw.estimator)
            .map_err(|e| fail("estimator", e.to_string()))?;
        antislip_controller::Controller::new(raw.controller)
            .map_err(|e| fail("controller", e.to_string()))?;
        Ok(Self {
            raw,
            track,
            demand,
            source,
            file: file.to_owned(),
        })
    }
}

/// The nominal models of the controller and the measurement default to the
/// plant's own parameters (and the measurement period to the estimation
/// period) unless the file sets them: set them explicitly to study a model
/// mismatch.
fn fill_nominal_models(raw: &mut RawScenario, source: &str) {
    let doc: toml::Table = toml::from_str(source).unwrap_or_default();
    let given = |table: &str, key: &str| {
        let mut t = &doc;
        for part in table.split('.') {
            match t.get(part).and_then(toml::Value::as_table) {
                Some(next) => t = next,
                None => return false,
            }
        }
        t.contains_key(key)
    };
    let w = raw.wheelset;
    let plant = &mut raw.controller.plant;
    if !given("controller.plant", "mass") {
        plant.mass = w.mass_kg;
    }
    if !given("controller.plant", "inertia") {
        plant.inertia = w.inertia_kg_m2;
    }
    if !given("controller.plant", "radius") {
        plant.radius = w.radius_m;
    }
    let period = raw.estimator.period;
    let m = &mut raw.estimator.measurement;
    if !given("estimator.measurement", "mass") {
        m.mass = w.mass_kg;
    }
    if !given("estimator.measurement", "inertia") {
        m.inertia = w.inertia_kg_m2;
    }
    if !given("estimator.measurement", "radius") {
        m.radius = w.radius_m;
    }
    if !given("estimator.measurement", "gravity") {
        m.gravity = w.gravity_m_s2;
    }
    if !given("estimator.measurement", "period") {
        m.period = period;
    }
}

impl Scenario {
    /// Δ of (47): a bound on |(ḟ + Ẇ)/m| [m/s³]. ḟ = (μ1 + 2·μ2·v)·v̇ with
    /// v ≤ v(0) and |v̇| ≤ g (μ ≤ 1); W changes stepwise at curve entries,
    /// which no bound on a derivative covers, so Ẇ is left out.
    pub fn disturbance_rate_bound(&self) -> f64 {
        let r = &self.raw.resistance;
        let w = &self.raw.wheelset;
        let v0 = self.raw.initial.speed_m_s;
        (r.linear_n_per_m_s + 2.0 * r.quadratic_n_per_m2_s2 * v0) * w.gravity_m_s2 / w.mass_kg
    }

    /// Warnings for a user to read: the controller's gain checks (condition
    /// (48), discrete-time chattering), with Δ from
    /// [`Scenario::disturbance_rate_bound`].
    pub fn warnings(&self) -> Vec<String> {
        antislip_controller::check_gains(&self.raw.controller, self.disturbance_rate_bound())
            .iter()
            .map(ToString::to_string)
            .collect()
    }
}

fn parse_raw(text: &str, file: &str) -> Result<RawScenario, ScenarioError> {
    let error = |location, path: String, message: String| ScenarioError {
        file: file.to_owned(),
        location,
        path,
        message,
    };
    if text.trim().is_empty() {
        return Err(error(
            None,
            String::new(),
            "the file is empty: a scenario needs at least one [[track.surface]]".into(),
        ));
    }
    let de = toml::Deserializer::parse(text).map_err(|e| {
        let mut message = clean(e.message());
        // toml names the place of a repeated key, not the key: add it.
        if let (true, Some(span)) = (message == "duplicate key", e.span()) {
            let key: String = text[span.start..]
                .chars()
                .take_while(|c| !c.is_whitespace() && !matches!(c, '=' | '.' | ']'))
                .collect();
            if !key.is_empty() {
                message = format!("duplicate key `{key}`");
            }
        }
        error(
            e.span().map(|s| line_column(text, s.start)),
            String::new(),
            message,
        )
    })?;
    check_tables(text, file)?;
    serde_path_to_error::deserialize::<_, RawScenario>(de).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner();
        let location = inner
            .span()
            .map(|s| line_column(text, s.start))
            .or_else(|| locate(text, &path));
        error(
            location,
            if path == "." { String::new() } else { path },
            clean(inner.message()),
        )
    })
}

/// Every key that is a table in the scenario format must be a table in the
/// file. serde fills a struct from a sequence too (its fields in order), so
/// without this `simulation = [1e-4, 2.0]` would be read as dt_s = 1e-4,
/// duration_s = 2 without a word. The format's tables are those of the
/// default scenario, serialised.
fn check_tables(text: &str, file: &str) -> Result<(), ScenarioError> {
    fn walk(
        template: &toml::Table,
        doc: &toml::Table,
        prefix: &str,
    ) -> Option<(String, &'static str)> {
        for (key, expected) in template {
            let (Some(expected), Some(found)) = (expected.as_table(), doc.get(key)) else {
                continue;
            };
            let path = if prefix.is_empty() {
                key.clone()
            } else {
                format!("{prefix}.{key}")
            };
            match found.as_table() {
                Some(found) => {
                    if let Some(bad) = walk(expected, found, &path) {
                        return Some(bad);
                    }
                }
                None => return Some((path, found.type_str())),
            }
        }
        None
    }
    let (Ok(template), Ok(doc)) = (
        toml::Table::try_from(RawScenario::default()),
        toml::from_str::<toml::Table>(text),
    ) else {
        return Ok(()); // serde reports what is wrong with the file
    };
    match walk(&template, &doc, "") {
        None => Ok(()),
        Some((path, found)) => Err(ScenarioError {
            file: file.to_owned(),
            location: locate(text, &path),
            message: format!(
                "`{path}` must be a table ([{path}] or {{ key = value, … }}), not {}",
                article(found)
            ),
            path,
        }),
    }
}

/// "an array", "a string", …
fn article(type_name: &str) -> String {
    let vowel = type_name.starts_with(['a', 'e', 'i', 'o', 'u']);
    format!("{} {type_name}", if vowel { "an" } else { "a" })
}

fn clean(message: &str) -> String {
    message.trim().replace('\n', " ")
}

/// 1-based (line, column) of byte `offset` in `text`.
fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, column)
}

/// Where the value of the dotted `path` (with `[i]` indices) stands in
/// `text`, found through toml's spanned document.
fn locate(text: &str, path: &str) -> Option<(usize, usize)> {
    use toml::de::{DeTable, DeValue};
    let doc = DeTable::parse(text).ok()?;
    let mut table = doc.get_ref();
    let mut span = None;
    let mut value: Option<&DeValue<'_>> = None;
    for part in path.split('.') {
        let (key, index) = match part.split_once('[') {
            Some((k, rest)) => (k, rest.trim_end_matches(']').parse::<usize>().ok()),
            None => (part, None),
        };
        if let Some(v) = value {
            match v {
                DeValue::Table(t) => table = t,
                _ => break,
            }
        }
        let (k, v) = table.get_key_value(key)?;
        span = Some(k.span());
        let mut current = v.get_ref();
        if let (Some(i), DeValue::Array(items)) = (index, current) {
            let item = items.get(i)?;
            span = Some(item.span());
            current = item.get_ref();
        }
        value = Some(current);
    }
    span.map(|s| line_column(text, s.start))
}

fn apply_overrides(
    text: &str,
    file: &str,
    overrides: &[(String, String)],
) -> Result<String, ScenarioError> {
    let mut doc: toml::Table = toml::from_str(text).map_err(|e| ScenarioError {
        file: file.to_owned(),
        location: e.span().map(|s| line_column(text, s.start)),
        path: String::new(),
        message: clean(e.message()),
    })?;
    for (key, value) in overrides {
        let bad = |message: String| ScenarioError {
            file: file.to_owned(),
            location: None,
            path: key.clone(),
            message,
        };
        let parsed: toml::Value = toml::from_str::<toml::Table>(&format!("v = {value}"))
            .ok()
            .and_then(|mut t| t.remove("v"))
            .unwrap_or_else(|| toml::Value::String(value.clone()));
        let mut parts = key.split('.').peekable();
        let mut table = &mut doc;
        while let Some(part) = parts.next() {
            if part.is_empty() {
                return Err(bad(format!("--set {key}={value}: empty key segment")));
            }
            if parts.peek().is_none() {
                table.insert(part.to_owned(), parsed.clone());
                break;
            }
            let entry = table
                .entry(part.to_owned())
                .or_insert_with(|| toml::Value::Table(toml::Table::new()));
            table = entry
                .as_table_mut()
                .ok_or_else(|| bad(format!("--set {key}={value}: `{part}` is not a table")))?;
        }
    }
    toml::to_string(&doc).map_err(|e| ScenarioError {
        file: file.to_owned(),
        location: None,
        path: String::new(),
        message: format!("cannot apply the overrides: {e}"),
    })
}

type Invalid = (String, String);

fn check(ok: bool, path: &str, message: impl FnOnce() -> String) -> Result<(), Invalid> {
    if ok {
        Ok(())
    } else {
        Err((path.to_owned(), message()))
    }
}

fn positive(path: &str, value: f64) -> Result<(), Invalid> {
    check(value.is_finite() && value > 0.0, path, || {
        format!("{value} is out of range: it must be a finite number > 0")
    })
}

fn non_negative(path: &str, value: f64) -> Result<(), Invalid> {
    check(value.is_finite() && value >= 0.0, path, || {
        format!("{value} is out of range: it must be a finite number >= 0")
    })
}

/// Whether `period` is a whole multiple of `step` (to 1e-9 relative).
pub(crate) fn whole_multiple(period: f64, step: f64) -> Option<u64> {
    let n = (period / step).round();
    (n >= 1.0 && (period - n * step).abs() <= 1e-9 * period.max(step)).then_some(n as u64)
}

fn validate_numbers(raw: &RawScenario) -> Result<(), Invalid> {
    let s = &raw.simulation;
    positive("simulation.dt_s", s.dt_s)?;
    check(s.dt_s <= 0.01, "simulation.dt_s", || {
        format!(
            "{} s is too coarse for RK4 on this plant: use at most 0.01 s (default 1e-4)",
            s.dt_s
        )
    })?;
    positive("simulation.duration_s", s.duration_s)?;
    check(
        s.duration_s / s.dt_s <= 1e8,
        "simulation.duration_s",
        || "more than 1e8 plant steps: shorten the run or enlarge dt_s".into(),
    )?;
    non_negative("simulation.stop_speed_m_s", s.stop_speed_m_s)?;

    let h = raw.controller.period;
    check(h.is_finite() && h > 0.0, "controller.period", || {
        format!("{h} must be a finite period > 0 s")
    })?;
    check(
        whole_multiple(h, s.dt_s).is_some(),
        "controller.period",
        || {
            format!(
                "the control period {h} s is not a whole multiple of the plant step dt_s = {} s: make it n·dt_s",
                s.dt_s
            )
        },
    )?;
    let te = raw.estimator.period;
    check(te.is_finite() && te >= h, "estimator.period", || {
        format!(
            "the estimation period {te} s is shorter than the control period {h} s: make it at least {h} s"
        )
    })?;
    check(whole_multiple(te, h).is_some(), "estimator.period", || {
        format!("the estimation period {te} s is not a whole multiple of the control period {h} s")
    })?;

    let w = &raw.wheelset;
    positive("wheelset.mass_kg", w.mass_kg)?;
    positive("wheelset.inertia_kg_m2", w.inertia_kg_m2)?;
    positive("wheelset.radius_m", w.radius_m)?;
    positive("wheelset.gravity_m_s2", w.gravity_m_s2)?;
    positive("wheelset.train_length_m", w.train_length_m)?;
    let r = &raw.resistance;
    non_negative("resistance.constant_n", r.constant_n)?;
    non_negative("resistance.linear_n_per_m_s", r.linear_n_per_m_s)?;
    non_negative("resistance.quadratic_n_per_m2_s2", r.quadratic_n_per_m2_s2)?;

    let i = &raw.initial;
    positive("initial.speed_m_s", i.speed_m_s)?;
    check(i.speed_m_s <= 150.0, "initial.speed_m_s", || {
        format!(
            "{} m/s is out of range: a metro runs at most 150 m/s here",
            i.speed_m_s
        )
    })?;
    check(
        i.slip_m_s.is_finite() && i.slip_m_s >= 0.0 && i.slip_m_s <= i.speed_m_s,
        "initial.slip_m_s",
        || {
            format!(
                "{} m/s is out of range: it must be in [0, initial.speed_m_s]",
                i.slip_m_s
            )
        },
    )?;
    check(i.position_m.is_finite(), "initial.position_m", || {
        "must be finite".into()
    })?;
    check(i.speed_m_s > s.stop_speed_m_s, "initial.speed_m_s", || {
        "the initial speed must exceed simulation.stop_speed_m_s".into()
    })?;

    match raw.demand {
        DemandSettings::Maximum => {}
        DemandSettings::Deceleration { deceleration_m_s2 } => {
            positive("demand.deceleration_m_s2", deceleration_m_s2)?;
            check(
                deceleration_m_s2 <= 20.0,
                "demand.deceleration_m_s2",
                || format!("{deceleration_m_s2} m/s² is out of range: (0, 20]"),
            )?;
        }
        DemandSettings::Torque { torque_n_m } => non_negative("demand.torque_n_m", torque_n_m)?,
    }

    let se = &raw.sensors;
    non_negative("sensors.speed_noise_m_s", se.speed_noise_m_s)?;
    non_negative(
        "sensors.wheel_speed_noise_rad_s",
        se.wheel_speed_noise_rad_s,
    )?;
    non_negative("sensors.timer_resolution_s", se.timer_resolution_s)?;
    positive("sensors.tacho_window_s", se.tacho_window_s)?;
    non_negative("sensors.delay_s", se.delay_s)?;
    check(se.delay_s <= 1.0, "sensors.delay_s", || {
        format!("{} s is out of range: [0, 1]", se.delay_s)
    })?;
    check(
        se.pulses_per_revolution <= 100_000,
        "sensors.pulses_per_revolution",
        || "out of range: [0, 100000]".into(),
    )?;
    non_negative("reference.rate_limit_m_s2", raw.reference.rate_limit_m_s2)?;
    non_negative("reference.time_constant_s", raw.reference.time_constant_s)?;
    non_negative("actuator.time_constant_s", raw.actuator.time_constant_s)?;
    non_negative(
        "actuator.rate_limit_n_m_per_s",
        raw.actuator.rate_limit_n_m_per_s,
    )?;
    non_negative("sensors.ideal_mu_noise", se.ideal_mu_noise)?;
    non_negative("sensors.ideal_slip_noise_m_s", se.ideal_slip_noise_m_s)?;
    Ok(())
}

fn start_of(path: &str, start_s: Option<f64>, start_m: Option<f64>) -> Result<Start, Invalid> {
    match (start_s, start_m) {
        (Some(t), None) => non_negative(&format!("{path}.start_s"), t).map(|()| Start::Time(t)),
        (None, Some(x)) => check(x.is_finite(), &format!("{path}.start_m"), || {
            "must be finite".into()
        })
        .map(|()| Start::Position(x)),
        (Some(_), Some(_)) => Err((
            path.to_owned(),
            "give either start_s or start_m, not both".into(),
        )),
        (None, None) => Err((
            path.to_owned(),
            "give a start: start_s (time, s) or start_m (position, m)".into(),
        )),
    }
}

fn surface_model(path: &str, s: &RawSurface) -> Result<(SurfaceModel, String), Invalid> {
    let given = [
        s.preset.is_some(),
        s.double_exponential.is_some(),
        s.polach.is_some(),
        s.polach_mu0.is_some(),
    ]
    .into_iter()
    .filter(|&g| g)
    .count();
    if given != 1 {
        return Err((
            path.to_owned(),
            "give exactly one of preset, double_exponential, polach, polach_mu0".into(),
        ));
    }
    if let Some(name) = &s.preset {
        let preset = Preset::from_name(name).ok_or_else(|| {
            let names: Vec<_> = Preset::ALL.iter().map(|p| p.name()).collect();
            (
                format!("{path}.preset"),
                format!("unknown preset `{name}`: use one of {}", names.join(", ")),
            )
        })?;
        return floored(path, s.sliding_floor, preset.curve(), name.clone());
    }
    if let Some(p) = s.double_exponential {
        let curve = DoubleExponential::from_params(p)
            .map_err(|e| (format!("{path}.double_exponential"), e.to_string()))?;
        return floored(path, s.sliding_floor, curve, "custom".into());
    }
    if s.sliding_floor.is_some() {
        return Err((
            format!("{path}.sliding_floor"),
            "a Polach surface has its own sliding floor (its A, polach.ratio_infinite); sliding_floor applies to preset and double_exponential surfaces".into(),
        ));
    }
    let (params, name, field) = match (&s.polach, s.polach_mu0) {
        (Some(RawPolach::Named(n)), _) => {
            let p = match n.as_str() {
                "dry" => PolachParams::DRY,
                "wet" => PolachParams::WET,
                _ => {
                    return Err((
                        format!("{path}.polach"),
                        format!("unknown Polach set `{n}`: use dry or wet"),
                    ));
                }
            };
            (p, format!("polach-{n}"), "polach")
        }
        (Some(RawPolach::Params(p)), _) => (*p, "polach-custom".into(), "polach"),
        (None, Some(mu0)) => (
            PolachParams::from_mu0(mu0),
            format!("polach-mu0-{mu0}"),
            "polach_mu0",
        ),
        (None, None) => unreachable!("counted above"),
    };
    let model = Polach::new(params).map_err(|e| (format!("{path}.{field}"), e.to_string()))?;
    Ok((SurfaceModel::Polach(model), name))
}

/// A double-exponential surface, with a sliding floor when `ratio` is given.
fn floored(
    path: &str,
    ratio: Option<f64>,
    curve: DoubleExponential<f64>,
    name: String,
) -> Result<(SurfaceModel, String), Invalid> {
    match ratio {
        None => Ok((SurfaceModel::DoubleExponential(curve), name)),
        Some(a) => {
            let model = SlidingFloor::new(curve, a)
                .map_err(|e| (format!("{path}.sliding_floor"), e.to_string()))?;
            Ok((
                SurfaceModel::SlidingFloor(model),
                format!("{name}-floor-{a}"),
            ))
        }
    }
}

fn build_track(raw: &RawScenario) -> Result<Track, Invalid> {
    if raw.track.surface.is_empty() {
        return Err((
            "track.surface".into(),
            "the track needs at least one [[track.surface]]".into(),
        ));
    }
    let mut surfaces = Vec::new();
    for (i, s) in raw.track.surface.iter().enumerate() {
        let path = format!("track.surface[{i}]");
        let start = start_of(&path, s.start_s, s.start_m)?;
        if i == 0 {
            let at_zero = match start {
                Start::Time(t) => t == 0.0,
                Start::Position(x) => x <= raw.initial.position_m,
            };
            check(at_zero, &path, || {
                "the first surface must start at start_s = 0 (or at or before the initial position)"
                    .into()
            })?;
        }
        if let Some(prev) = surfaces.last().map(|p: &SurfaceSegment| p.start) {
            let ordered = match (prev, start) {
                (Start::Time(a), Start::Time(b)) | (Start::Position(a), Start::Position(b)) => {
                    b > a
                }
                _ => false,
            };
            check(ordered, &path, || {
                "segments overlap or are out of order: each surface must start strictly after the previous one, in the same unit (all start_s or all start_m after the first)".into()
            })
            .or_else(|e| if i == 1 && matches!(prev, Start::Time(t) if t == 0.0) { Ok(()) } else { Err(e) })?;
        }
        let (model, name) = surface_model(&path, s)?;
        let transition = match s.transition {
            Some(tau) => {
                positive(&format!("{path}.transition"), tau)?;
                Some(Transition { constant: tau })
            }
            None => None,
        };
        surfaces.push(SurfaceSegment {
            start,
            model,
            name,
            transition,
        });
    }
    let mut curves: Vec<CurveSegment> = Vec::new();
    for (i, c) in raw.track.curve.iter().enumerate() {
        let path = format!("track.curve[{i}]");
        let start = start_of(&path, c.start_s, c.start_m)?;
        check(
            c.radius_m.is_finite() && c.radius_m > 0.0,
            &format!("{path}.radius_m"),
            || {
                format!(
                    "{} m is out of range: a curve radius must be > 0 (metro minimum radii are about 120–200 m)",
                    c.radius_m
                )
            },
        )?;
        positive(&format!("{path}.length_m"), c.length_m)?;
        if let Some(prev) = curves.last() {
            let ok = match (prev.start, start) {
                (Start::Position(a), Start::Position(b)) => b >= a + prev.length_m,
                (Start::Time(a), Start::Time(b)) => b > a,
                _ => true,
            };
            check(ok, &path, || {
                "curves overlap: start each curve after the previous one ends".into()
            })?;
        }
        curves.push(CurveSegment {
            start,
            radius_m: c.radius_m,
            length_m: c.length_m,
        });
    }
    Ok(Track { surfaces, curves })
}
