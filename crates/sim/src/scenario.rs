//! Scenario files (TOML): a raw serde layer (`deny_unknown_fields`), then a
//! validated [`Scenario`]. Every error names the file, line, column and
//! field path, and what to change.

use std::fmt;
use std::path::Path;

use antislip_adhesion::{
    DoubleExponential, DoubleExponentialParams, MeasuredRail, Polach, PolachParams, Preset,
    SlidingFloor,
};
use antislip_car::{AxleNominal, BrakeDemand, CarConfig};
use antislip_controller::{ControllerConfig, GainWarning, ReferenceShaperConfig};
use antislip_estimator::EstimatorConfig;
use antislip_numeric::ParameterError;
use antislip_wsp::UnitConfig;
use serde::{Deserialize, Serialize};

use crate::actuation::{Actuation, ActuationSettings};
use crate::cleaning::CleaningConfig;
use crate::document::{self, KeyPath, Locator, Override};
use crate::faults::{Fault, Faults};
use crate::sensors::{ActuatorConfig, SensorConfig};
use crate::track::{
    CurveSegment, GradientSegment, Start, SurfaceModel, SurfaceSegment, Track, Transition,
};
use crate::vehicle::{Bogie, RunningResistance, Vehicle, VehicleParams, WheelsetParams};
use antislip_reference_speed::ReferenceSpeedConfig;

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
    /// The override that holds the offending value (`--set
    /// wheelset.mass_kg=-1`), when an override does: the error then has no
    /// place in the file.
    pub via: Option<String>,
}

impl fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file)?;
        if let Some((line, column)) = self.location {
            write!(f, ":{line}:{column}")?;
        }
        if let Some(via) = &self.via {
            write!(f, ": {via}")?;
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
    /// The ideal brake actuator's lag and rate limit (ideal actuation
    /// only).
    #[serde(default)]
    pub actuator: ActuatorConfig,
    /// How the units' torque commands become brake torques (model §11): the
    /// ideal continuous actuator (default) or pneumatic valves on brake
    /// cylinders, per axle or per bogie.
    #[serde(default)]
    pub actuation: ActuationSettings,
    /// The online estimator: measurement (model §4), RLS and optimum searcher.
    #[serde(default)]
    pub estimator: EstimatorConfig<f64>,
    /// The reference shaper between the estimator and the controller.
    #[serde(default)]
    pub reference: ReferenceSettings,
    /// The brake controller.
    #[serde(default)]
    pub controller: ControllerConfig<f64>,
    /// The measurement front end of every axle's unit (model §13): the
    /// observer of ω the unit reads instead of the raw tacho; off unless
    /// `enabled = true`.
    #[serde(default)]
    pub front_end: antislip_wsp::FrontEndConfig<f64>,
    /// The car unit's per-axle wheel-diameter calibration (model §13); off
    /// unless `enabled = true`.
    #[serde(default)]
    pub diameter_calibration: antislip_car::DiameterCalibrationConfig<f64>,
    /// The vehicle (model §9): several axles on one body. Without it the
    /// vehicle is the paper's single wheelset of `[wheelset]`.
    #[serde(default)]
    pub vehicle: Option<VehicleParams>,
    /// The reference-speed estimator (model §10) that gives every axle's
    /// anti-slip unit the vehicle speed. Without it the units get the
    /// measured vehicle speed of `[sensors]` (the paper's assumption:
    /// "ideal"; `kind = "ideal"` says so explicitly).
    #[serde(default)]
    pub speed_estimator: Option<ReferenceSpeedConfig<f64>>,
    /// The adhesion recovery along the car (model §9); off by default.
    #[serde(default)]
    pub cleaning: CleaningConfig,
    /// Sensor faults, each with its start time (model §10).
    #[serde(default)]
    pub faults: Vec<Fault>,
    /// The car as its brake control knows it, where that differs from the
    /// simulated car (a model mismatch, stated): every key left out
    /// follows `[vehicle]` (or `[wheelset]`).
    #[serde(default)]
    pub nominal: NominalSettings,
    /// Gain-check warnings this scenario runs knowingly, by code (one of
    /// `antislip_controller::GainWarning::CODES`, e.g. `"condition-48"` for
    /// the paper's own super-twisting gains): not printed as warnings,
    /// listed by `antislip check` as acknowledged.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub acknowledged_warnings: Vec<String>,
}

/// The `[nominal]` table: the brake control's model of the car where it
/// differs from the simulated one. The car unit (its demand sharing, its
/// axle speeds r̂·ω̃, its recovery release, its reference-speed
/// estimator's g) and every axle's controller and measurement model use
/// these; the plant keeps `[vehicle]`'s truth. `controller.plant.*` and
/// `estimator.measurement.*`, when given, still set one part of a unit's
/// model alone.
///
/// ```toml
/// [nominal]
/// mass_kg = 62000.0          # the car's mass the brake control assumes [kg]
/// wheel_radius_m = 0.43      # r̂ [m]
/// axle_inertia_kg_m2 = 120.0 # every axle's J [kg·m²]
/// gravity_m_s2 = 9.81        # g [m/s²]
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NominalSettings {
    /// M̂ [kg] > 0: the car's nominal mass (default: the vehicle's).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mass_kg: Option<f64>,
    /// r̂ [m] > 0: the nominal wheel radius (default: the vehicle's).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub wheel_radius_m: Option<f64>,
    /// Ĵ [kg·m²] > 0: every axle's nominal inertia (default: each axle's).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub axle_inertia_kg_m2: Option<f64>,
    /// ĝ [m/s²] > 0 (default: the vehicle's).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gravity_m_s2: Option<f64>,
}

/// Where the slip reference comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ReferenceSource {
    /// The online estimator's optimum (the paper's strategy). The default.
    #[default]
    Estimator,
    /// The plant's true optimum (an oracle): isolates the controller from
    /// the estimator, as model §6's prototype with an ideal reference did.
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
    /// this is the ideal-knowledge loop of model §6's prototype: only the
    /// control law differs from a perfect one, so estimator error and
    /// control-law error can be told apart.
    TrueCurve,
}

/// How the estimated optimum becomes the controller's reference: the
/// simulation's two oracle switches, and the controller's own
/// [`ReferenceShaperConfig`] (its rate limit and low-pass, their defaults
/// and their checks are the controller crate's). The shaper runs at the
/// control period: its `period` is `controller.period_s`, set when the
/// car's brake control is built, and not a key of `[reference]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(from = "ReferenceTable", into = "ReferenceTable")]
pub struct ReferenceSettings {
    /// Where the reference comes from: `"estimator"` (default) or
    /// `"true-optimum"`.
    pub source: ReferenceSource,
    /// Where the feedforward's adhesion force comes from:
    /// `"estimated-curve"` (default) or `"true-curve"`.
    pub adhesion_feedforward: AdhesionFeedforward,
    /// The rate limit (`rate_limit_m_s2`, m/s²) and the low-pass
    /// (`time_constant_s`, s) between the estimate and the controller; its
    /// `period` is not read (see the type's docs).
    pub shaper: ReferenceShaperConfig<f64>,
}

impl Default for ReferenceSettings {
    fn default() -> Self {
        Self {
            source: ReferenceSource::Estimator,
            adhesion_feedforward: AdhesionFeedforward::EstimatedCurve,
            shaper: ReferenceShaperConfig::default(),
        }
    }
}

/// `[reference]` as written: the shaper's keys beside the oracle switches,
/// in one table (a `#[serde(flatten)]` would lose the key path and line of
/// a wrongly typed value, and the list of expected keys of an unknown one).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
struct ReferenceTable {
    source: ReferenceSource,
    adhesion_feedforward: AdhesionFeedforward,
    /// [`ReferenceShaperConfig::rate_limit`] \[m/s²\].
    rate_limit_m_s2: f64,
    /// [`ReferenceShaperConfig::time_constant`] \[s\].
    time_constant_s: f64,
}

impl Default for ReferenceTable {
    fn default() -> Self {
        ReferenceSettings::default().into()
    }
}

impl From<ReferenceTable> for ReferenceSettings {
    fn from(t: ReferenceTable) -> Self {
        Self {
            source: t.source,
            adhesion_feedforward: t.adhesion_feedforward,
            shaper: ReferenceShaperConfig {
                rate_limit: t.rate_limit_m_s2,
                time_constant: t.time_constant_s,
                ..ReferenceShaperConfig::default()
            },
        }
    }
}

impl From<ReferenceSettings> for ReferenceTable {
    fn from(s: ReferenceSettings) -> Self {
        Self {
            source: s.source,
            adhesion_feedforward: s.adhesion_feedforward,
            rate_limit_m_s2: s.shaper.rate_limit,
            time_constant_s: s.shaper.time_constant,
        }
    }
}

/// Periods and stop conditions.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimulationSettings {
    /// RK4 plant step dt \[s\] (1e-4).
    pub dt_s: f64,
    /// Time limit \[s\] (6).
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
    /// x(0) \[m\] (0).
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

/// The braking demand: what the driver or the ATO asks for, and when.
/// Before `start_s` the brake is released (the car coasts).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, tag = "kind", rename_all = "kebab-case")]
pub enum DemandSettings {
    /// Emergency: the controller's torque limit is the demand, so the
    /// anti-slip controller tracks the optimum. The default.
    Maximum {
        /// When the brake is applied \[s\] (0).
        #[serde(default)]
        start_s: f64,
    },
    /// A deceleration [m/s²], converted with the nominal model:
    /// T = (m·a − f − W)·r + J·a/r.
    Deceleration {
        /// Demanded deceleration [m/s²], > 0.
        deceleration_m_s2: f64,
        /// When the brake is applied \[s\] (0).
        #[serde(default)]
        start_s: f64,
    },
    /// A constant brake torque on every axle [N·m].
    Torque {
        /// Demanded torque [N·m], ≥ 0.
        torque_n_m: f64,
        /// When the brake is applied \[s\] (0).
        #[serde(default)]
        start_s: f64,
    },
    /// A brake force of the whole vehicle at the rails \[N\], shared among
    /// the axles by their static loads.
    Force {
        /// Demanded force \[N\], ≥ 0.
        force_n: f64,
        /// When the brake is applied \[s\] (0).
        #[serde(default)]
        start_s: f64,
    },
}

impl Default for DemandSettings {
    fn default() -> Self {
        Self::Maximum { start_s: 0.0 }
    }
}

impl DemandSettings {
    /// When the brake is applied \[s\].
    pub fn start_s(&self) -> f64 {
        match *self {
            Self::Maximum { start_s }
            | Self::Deceleration { start_s, .. }
            | Self::Torque { start_s, .. }
            | Self::Force { start_s, .. } => start_s,
        }
    }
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
    /// Gradients by position; level before the first.
    #[serde(default)]
    pub gradient: Vec<RawGradient>,
}

/// One stretch of constant gradient as written.
#[derive(Debug, Clone, Copy, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawGradient {
    /// Where it begins [m].
    pub start_m: f64,
    /// Rise over run (tan θ) [–], positive uphill: a 3 % downhill is −0.03.
    pub grade: f64,
}

/// One surface segment as written: a start (`start_s` or `start_m`) and one
/// model (`preset`, `double_exponential`, `polach` or `polach_mu0`).
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawSurface {
    /// Start time \[s\].
    pub start_s: Option<f64>,
    /// Start position \[m\].
    pub start_m: Option<f64>,
    /// A double-exponential preset: dry, wet, ice, dry-moving, wet-moving, ice-moving.
    pub preset: Option<String>,
    /// Explicit double-exponential parameters.
    pub double_exponential: Option<DoubleExponentialParams>,
    /// A Polach set by name ("dry", "wet", or a calibrated rail such as
    /// "measured-wet", "uk-low": `antislip_adhesion::MeasuredRail`) or
    /// explicit parameters.
    pub polach: Option<RawPolach>,
    /// A Polach set from one zero-slip friction coefficient (Open Rails mapping).
    pub polach_mu0: Option<f64>,
    /// Smooth transition from the previous surface, for a time-started
    /// segment: time constant τ \[s\] of the blend 1 − e^(−Δt/τ).
    pub transition_s: Option<f64>,
    /// Smooth transition from the previous surface, for a position-started
    /// segment: length constant \[m\] of the blend 1 − e^(−Δx/λ).
    pub transition_m: Option<f64>,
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
    /// Entry time \[s\].
    pub start_s: Option<f64>,
    /// Entry position \[m\].
    pub start_m: Option<f64>,
    /// R \[m\], > 0.
    pub radius_m: f64,
    /// l_r \[m\], > 0.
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
    /// A torque on every axle [N·m].
    Torque(f64),
    /// A force of the vehicle \[N\].
    Force(f64),
}

/// Where a scenario's document came from.
#[derive(Debug, Clone)]
enum Origin {
    /// TOML text (a file or a string): errors point at its lines.
    Text(String),
    /// A document built in code (Python's `from_dict`): errors name the
    /// field only.
    Document(toml::Table),
}

/// A validated scenario, ready to run: parsed once, defaults resolved (the
/// nominal models follow the wheelset unless set), every component's
/// configuration validated and kept. Build it with [`Scenario::from_file`],
/// [`Scenario::from_toml`] or [`Scenario::from_document`]; change it with
/// [`Scenario::with_overrides`], which validates again.
#[derive(Debug, Clone)]
pub struct Scenario {
    pub(crate) settings: RawScenario,
    pub(crate) track: Track,
    pub(crate) demand: Demand,
    pub(crate) vehicle: Vehicle,
    pub(crate) faults: Faults,
    pub(crate) actuation: Actuation,
    /// The car's brake control, as it knows the car (its nominal model).
    pub(crate) car: antislip_car::CarConfig<f64>,
    document: toml::Table,
    origin: Origin,
    overrides: Vec<Override>,
    file: String,
}

/// What a document's errors are reported against: the file's text (for
/// lines) and the overrides (an error in an override names it).
struct Place<'a> {
    file: &'a str,
    text: Option<&'a str>,
    overrides: &'a [Override],
}

impl Place<'_> {
    /// An error at the dotted `path`: named by the override that holds the
    /// value when one does, else located in the text.
    fn at(&self, path: &str, message: String) -> ScenarioError {
        let parsed: Option<KeyPath> = path.parse().ok();
        let via = parsed.as_ref().and_then(|p| {
            self.overrides
                .iter()
                .rev()
                .find(|o| p.starts_with(&o.key) || o.key.starts_with(p))
        });
        ScenarioError {
            file: self.file.to_owned(),
            location: match via {
                Some(_) => None,
                None => self
                    .text
                    .zip(parsed.as_ref())
                    .and_then(|(t, p)| Locator::new(t).locate(p)),
            },
            path: path.to_owned(),
            message,
            via: via.map(|o| o.label.clone()),
        }
    }

    /// An error with no field.
    fn whole(&self, location: Option<(usize, usize)>, message: String) -> ScenarioError {
        ScenarioError {
            file: self.file.to_owned(),
            location,
            path: String::new(),
            message,
            via: None,
        }
    }
}

impl Scenario {
    /// Reads and validates the scenario file at `path`.
    ///
    /// # Errors
    /// [`ScenarioError`] naming the file, the place and the field.
    pub fn from_file(path: impl AsRef<Path>) -> Result<Self, ScenarioError> {
        Self::from_file_with_overrides(path, &[])
    }

    /// Reads the file at `path`, applies `overrides` (the CLI's `--set`),
    /// and validates.
    ///
    /// # Errors
    /// [`ScenarioError`] naming the file, the place (or the override) and
    /// the field.
    pub fn from_file_with_overrides(
        path: impl AsRef<Path>,
        overrides: &[Override],
    ) -> Result<Self, ScenarioError> {
        let path = path.as_ref();
        let file = path.display().to_string();
        let whole = |message| ScenarioError {
            file: file.clone(),
            location: None,
            path: String::new(),
            message,
            via: None,
        };
        let bytes = std::fs::read(path).map_err(|e| whole(format!("cannot read the file: {e}")))?;
        let text = String::from_utf8(bytes).map_err(|e| {
            whole(format!(
                "not a text file (invalid UTF-8 at byte {}): a scenario is a TOML file",
                e.utf8_error().valid_up_to()
            ))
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
    /// [`ScenarioError`] naming the file, the place (or the override) and
    /// the field.
    pub fn from_toml_with_overrides(
        text: &str,
        file: &str,
        overrides: &[Override],
    ) -> Result<Self, ScenarioError> {
        Self::build(Origin::Text(text.to_owned()), file, overrides.to_vec())
    }

    /// Validates a document shaped as a scenario file (tables for tables,
    /// arrays of tables for `track.surface` and `track.curve`), for example
    /// one built from a Python dict; `file` names it in errors, which name
    /// the field (there are no lines).
    ///
    /// # Errors
    /// [`ScenarioError`] naming the field.
    pub fn from_document(document: toml::Table, file: &str) -> Result<Self, ScenarioError> {
        Self::build(Origin::Document(document), file, Vec::new())
    }

    /// This scenario with `overrides` applied after its own, validated
    /// again. Errors in the file keep pointing at its lines; errors in an
    /// override name the override.
    ///
    /// # Errors
    /// [`ScenarioError`] naming the override (or the place) and the field.
    pub fn with_overrides(&self, overrides: &[Override]) -> Result<Self, ScenarioError> {
        let mut all = self.overrides.clone();
        all.extend_from_slice(overrides);
        Self::build(self.origin.clone(), &self.file, all)
    }

    fn build(origin: Origin, file: &str, overrides: Vec<Override>) -> Result<Self, ScenarioError> {
        let text = match &origin {
            Origin::Text(t) => Some(t.as_str()),
            Origin::Document(_) => None,
        };
        let place = Place {
            file,
            text,
            overrides: &overrides,
        };
        let mut document = match &origin {
            Origin::Text(t) => parse_text(t, &place)?,
            Origin::Document(d) => d.clone(),
        };
        for o in &overrides {
            document::set(&mut document, &o.key, o.value.clone()).map_err(|message| {
                place.at(&o.key.to_string(), format!("cannot apply it: {message}"))
            })?;
        }
        if let Some((path, new)) = document::find_renamed(&document) {
            return Err(place.at(
                &path,
                format!(
                    "this key is now `{new}` (every key that carries a quantity names its SI unit); rename it"
                ),
            ));
        }
        check_tables(&document, &place)?;
        let mut settings = deserialize(&document, &place)?;
        let nominal = resolve_defaults(&mut settings, &document);
        let (track, demand, vehicle, faults) = validate(&settings, &place)?;
        let actuation = settings
            .actuation
            .validate(settings.controller.period, &settings.actuator, &vehicle)
            .map_err(|(p, m)| place.at(&p, m))?;
        let car = car_config(&settings, &vehicle, nominal);
        // Built once to validate it (boxed: ≈ 0.3 MB).
        let unit = antislip_car::CarUnit::new(car).map(Box::new);
        unit.map_err(|e| place.at(car_path(&e), e.to_string()))?;
        Ok(Self {
            settings,
            track,
            demand,
            vehicle,
            faults,
            actuation,
            car,
            document,
            origin,
            overrides,
            file: file.to_owned(),
        })
    }

    /// The car's brake control as this scenario configures it: the car as
    /// the brake control knows it (`[nominal]`, else the vehicle), one
    /// anti-slip unit per axle, the reference-speed estimator. What
    /// `antislip run` runs the car unit with, and what an embedder would.
    pub fn car(&self) -> &antislip_car::CarConfig<f64> {
        &self.car
    }

    /// Every setting as validated, defaults filled in and the nominal models
    /// resolved (shaped as the file: what Python's `to_dict` shows).
    pub fn settings(&self) -> &RawScenario {
        &self.settings
    }

    /// The scenario as a TOML document with every default filled in (what
    /// `antislip check --resolved` prints): a scenario file that gives the
    /// same settings, the same car and the same run. The keys that follow
    /// other settings where the file leaves them out (the nominal models
    /// follow each axle, the running resistance the mass, `[wheelset]`
    /// is not read beside `[vehicle]`) are left out again, so that they
    /// keep following; the document's last lines name them.
    ///
    /// # Errors
    /// When a setting cannot be written as TOML (none of the validated
    /// ones: a message, not a panic, should one be added that cannot).
    pub fn resolved_toml(&self) -> Result<String, String> {
        let mut table = toml::Table::try_from(&self.settings).map_err(|e| e.to_string())?;
        let given = |path: &str| {
            path.parse::<KeyPath>()
                .ok()
                .is_some_and(|p| document::get(&self.document, &p).is_some())
        };
        let mut following = Vec::new();
        let mut leave_out = |table: &mut toml::Table, path: &str, why: &str| {
            let mut keys = path.split('.').collect::<Vec<_>>();
            let last = keys.pop().unwrap_or_default();
            let mut here = Some(table);
            for key in keys {
                here = here
                    .and_then(|t| t.get_mut(key))
                    .and_then(toml::Value::as_table_mut);
            }
            if here.and_then(|t| t.remove(last)).is_some() {
                following.push(format!("{path}: {why}"));
            }
        };
        let vehicle = self.settings.vehicle.is_some();
        if vehicle {
            leave_out(&mut table, "wheelset", "not read beside [vehicle]");
        }
        if vehicle && !given("resistance") {
            leave_out(
                &mut table,
                "resistance",
                "the OSRD share of the mass (the vehicle's, the nominal one's)",
            );
        }
        let follower = if vehicle {
            "each axle of [vehicle]"
        } else {
            "[wheelset]"
        };
        for key in [
            "controller.plant.mass_kg",
            "controller.plant.inertia_kg_m2",
            "controller.plant.radius_m",
            "estimator.measurement.mass_kg",
            "estimator.measurement.inertia_kg_m2",
            "estimator.measurement.radius_m",
            "estimator.measurement.gravity_m_s2",
        ] {
            if !given(key) {
                leave_out(&mut table, key, follower);
            }
        }
        let mut text = toml::to_string(&table).map_err(|e| e.to_string())?;
        if !following.is_empty() {
            text.push_str("\n# Left out, following other settings as in the file:\n");
            for line in following {
                text.push_str(&format!("#   {line}\n"));
            }
        }
        Ok(text)
    }

    /// The scenario's name.
    pub fn name(&self) -> &str {
        &self.settings.name
    }

    /// What the scenario demonstrates.
    pub fn description(&self) -> &str {
        &self.settings.description
    }

    /// The seed of every random stream.
    pub fn seed(&self) -> u64 {
        self.settings.seed
    }

    /// The file (or `<string>`, `<dict>`) the scenario came from.
    pub fn file(&self) -> &str {
        &self.file
    }

    /// The overrides applied to the file, in order.
    pub fn overrides(&self) -> &[Override] {
        &self.overrides
    }

    /// The validated track.
    pub fn track(&self) -> &Track {
        &self.track
    }

    /// The validated demand.
    pub fn demand(&self) -> Demand {
        self.demand
    }

    /// The validated vehicle (the single wheelset when the scenario has no
    /// `[vehicle]`).
    pub fn vehicle(&self) -> &Vehicle {
        &self.vehicle
    }

    /// The sensor faults.
    pub fn faults(&self) -> &Faults {
        &self.faults
    }

    /// The validated actuation (ideal, or pneumatic valves with their
    /// modulator and cylinder, the modulator's period the control period).
    pub fn actuation(&self) -> &Actuation {
        &self.actuation
    }

    /// The controller's configuration, nominal model resolved.
    pub fn controller(&self) -> &ControllerConfig<f64> {
        &self.settings.controller
    }

    /// The estimator's configuration, measurement model resolved.
    pub fn estimator(&self) -> &EstimatorConfig<f64> {
        &self.settings.estimator
    }

    /// The scenario as TOML text, what logs store and what re-creates it
    /// (`Scenario::from_toml(scenario.toml_text(), …)` gives the same
    /// scenario): the file's own text when nothing was overridden, else the
    /// document with the overrides applied.
    pub fn toml_text(&self) -> String {
        match (&self.origin, self.overrides.is_empty()) {
            (Origin::Text(t), true) => t.clone(),
            _ => toml::to_string(&self.document).unwrap_or_default(),
        }
    }

    /// The document with the overrides applied (shaped as the file; keys the
    /// file leaves out are absent).
    pub fn document(&self) -> &toml::Table {
        &self.document
    }

    /// Δ of (47): a bound on |(ḟ + Ẇ)/m| [m/s³]. ḟ = (μ1 + 2·μ2·v)·v̇ with
    /// v ≤ v(0) and |v̇| ≤ g (μ ≤ 1); W changes stepwise at curve entries,
    /// which no bound on a derivative covers, so Ẇ is left out.
    pub fn disturbance_rate_bound(&self) -> f64 {
        let r = &self.settings.resistance;
        let w = &self.settings.wheelset;
        let v0 = self.settings.initial.speed_m_s;
        (r.linear_n_per_m_s + 2.0 * r.quadratic_n_per_m2_s2 * v0) * w.gravity_m_s2 / w.mass_kg
    }

    /// Warnings for a user to read: the controller's gain checks (condition
    /// (48), discrete-time chattering), with Δ from
    /// [`Scenario::disturbance_rate_bound`].
    /// Acknowledged ones (`acknowledged_warnings`) are left out: see
    /// [`Scenario::acknowledged_warnings`].
    pub fn warnings(&self) -> Vec<String> {
        self.gain_warnings(false)
    }

    /// The gain-check warnings the scenario acknowledges and that do apply.
    pub fn acknowledged_warnings(&self) -> Vec<String> {
        self.gain_warnings(true)
    }

    fn gain_warnings(&self, acknowledged: bool) -> Vec<String> {
        let listed = &self.settings.acknowledged_warnings;
        antislip_controller::check_gains(&self.settings.controller, self.disturbance_rate_bound())
            .iter()
            .filter(|w| listed.iter().any(|c| c == w.code()) == acknowledged)
            .map(ToString::to_string)
            .collect()
    }
}

/// Which parts of the nominal axle model the document sets itself (the
/// rest follows each axle of the vehicle).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub(crate) struct NominalGiven {
    pub controller_mass: bool,
    pub controller_inertia: bool,
    pub controller_radius: bool,
    pub controller_gravity: bool,
    pub measurement_mass: bool,
    pub measurement_inertia: bool,
    pub measurement_radius: bool,
    pub measurement_gravity: bool,
    pub speed_estimator_gravity: bool,
    /// `[resistance]` is given (else it is the OSRD share of the mass: the
    /// vehicle's for the plant, the nominal one for the brake control).
    pub resistance: bool,
}

impl Scenario {
    /// What the demand asks for at time `t` [s]: nothing before it starts.
    pub(crate) fn brake_demand(&self, t: f64) -> BrakeDemand<f64> {
        if t < self.settings.demand.start_s() {
            return BrakeDemand::Released;
        }
        match self.demand {
            Demand::Maximum => BrakeDemand::Maximum,
            Demand::Torque(t) => BrakeDemand::AxleTorque(t),
            Demand::Force(force) => BrakeDemand::Force(force),
            Demand::Deceleration(a) => BrakeDemand::Deceleration(a),
        }
    }
}

/// The car's brake control for the settings `raw`, the vehicle `v` and the
/// nominal keys the document sets (`given`): the scenario's estimator,
/// reference-shaper and controller settings for every axle, the reference
/// shaper at the control period, and the nominal model of each axle (its
/// static share of the car's mass, its inertia, the nominal radius r̂, g)
/// wherever the scenario does not set the nominal model itself; the car's
/// nominal mass, g and running resistance, each axle's bogie and load
/// share, and the reference-speed estimator. `[nominal]` sets the car's
/// mass, r̂, the axles' inertia and g where it differs from the vehicle.
pub(crate) fn car_config(raw: &RawScenario, v: &Vehicle, given: NominalGiven) -> CarConfig<f64> {
    let n = v.axles();
    let nominal = raw.nominal;
    let mass = nominal.mass_kg.unwrap_or(v.mass());
    let gravity = nominal.gravity_m_s2.unwrap_or(v.params.gravity_m_s2);
    let radius = nominal.wheel_radius_m.unwrap_or(v.params.wheel_radius_m);
    // The running resistance as given, or (left out) the OSRD share of the
    // nominal mass, as the plant's is of the vehicle's.
    let resistance = match (given.resistance, nominal.mass_kg, &raw.vehicle) {
        (false, Some(mass), Some(_)) => antislip_car::RunningResistance::osrd_commuter_share(mass),
        _ => v.resistance,
    };
    let mut car = CarConfig::<f64>::uniform(
        n,
        mass,
        gravity,
        resistance,
        AxleNominal::default(),
        UnitConfig {
            estimator: raw.estimator,
            reference: ReferenceShaperConfig {
                period: raw.controller.period,
                ..raw.reference.shaper
            },
            controller: raw.controller,
            front_end: raw.front_end,
        },
    );
    car.reference_speed = raw.speed_estimator;
    if let Some(speed) = &mut car.reference_speed
        && !given.speed_estimator_gravity
    {
        speed.gravity_m_s2 = gravity;
    }
    car.diameter_calibration = raw.diameter_calibration;
    for i in 0..n {
        let inertia = nominal.axle_inertia_kg_m2.unwrap_or(v.inertia(i));
        car.axles[i] = AxleNominal {
            bogie: match v.params.axles[i].bogie {
                Bogie::Front => 0,
                Bogie::Rear => 1,
            },
            load_share: v.share(i),
            inertia_kg_m2: inertia,
            radius_m: radius,
        };
        let unit = &mut car.units[i];
        let axle_mass = mass * v.share(i);
        let controller = &mut unit.controller;
        if !given.controller_mass {
            controller.plant.mass = axle_mass;
        }
        if !given.controller_inertia {
            controller.plant.inertia = inertia;
        }
        if !given.controller_radius {
            controller.plant.radius = radius;
        }
        if !given.controller_gravity {
            controller.plant.gravity = gravity;
        }
        let m = &mut unit.estimator.measurement;
        if !given.measurement_mass {
            m.mass = axle_mass;
        }
        if !given.measurement_inertia {
            m.inertia = inertia;
        }
        if !given.measurement_radius {
            m.radius = radius;
        }
        if !given.measurement_gravity {
            m.gravity = gravity;
        }
    }
    car
}

/// Resolves the defaults that depend on other settings. The nominal models
/// of the controller and the measurement default to the plant's own
/// parameters (and the measurement period to the estimation period) unless
/// the document sets them: set them explicitly to study a model mismatch.
/// A vehicle's running resistance defaults to the OSRD commuter train scaled
/// to its mass; the reference-speed estimator's period and axle count follow
/// the controller and the vehicle.
fn resolve_defaults(raw: &mut RawScenario, document: &toml::Table) -> NominalGiven {
    let given = |path: &str| {
        path.parse::<KeyPath>()
            .ok()
            .is_some_and(|p| document::get(document, &p).is_some())
    };
    let nominal = NominalGiven {
        controller_mass: given("controller.plant.mass_kg"),
        controller_inertia: given("controller.plant.inertia_kg_m2"),
        controller_radius: given("controller.plant.radius_m"),
        controller_gravity: given("controller.plant.gravity_m_s2"),
        measurement_mass: given("estimator.measurement.mass_kg"),
        measurement_inertia: given("estimator.measurement.inertia_kg_m2"),
        measurement_radius: given("estimator.measurement.radius_m"),
        measurement_gravity: given("estimator.measurement.gravity_m_s2"),
        speed_estimator_gravity: given("speed_estimator.gravity_m_s2"),
        resistance: given("resistance"),
    };
    if let Some(vehicle) = &mut raw.vehicle
        && let Some(preset) = vehicle.preset
    {
        // The preset's values, changed by the keys the table sets.
        let mut params = preset.params();
        if given("vehicle.mass_kg") {
            params.mass_kg = vehicle.mass_kg;
        }
        if given("vehicle.wheel_radius_m") {
            params.wheel_radius_m = vehicle.wheel_radius_m;
        }
        if given("vehicle.gravity_m_s2") {
            params.gravity_m_s2 = vehicle.gravity_m_s2;
        }
        if given("vehicle.cog_height_m") {
            params.cog_height_m = vehicle.cog_height_m;
        }
        if given("vehicle.bogie_pivot_distance_m") {
            params.bogie_pivot_distance_m = vehicle.bogie_pivot_distance_m;
        }
        if given("vehicle.length_m") {
            params.length_m = vehicle.length_m;
        }
        if given("vehicle.axles") {
            params.axles = std::mem::take(&mut vehicle.axles);
        }
        *vehicle = params;
    }
    if let Some(vehicle) = &raw.vehicle {
        if !given("resistance") {
            raw.resistance = RunningResistance::osrd_commuter_share(vehicle.mass_kg);
        }
        if let Some(speed) = &mut raw.speed_estimator
            && !given("speed_estimator.axle_count")
        {
            speed.axle_count = vehicle.axles.len();
        }
    } else if let Some(speed) = &mut raw.speed_estimator
        && !given("speed_estimator.axle_count")
    {
        speed.axle_count = 1;
    }
    if let Some(speed) = &mut raw.speed_estimator
        && !given("speed_estimator.period_s")
    {
        speed.period_s = raw.controller.period;
    }
    raw.actuation.resolve_defaults();
    resolve_nominal_models(raw, &given);
    nominal
}

/// The single wheelset's nominal models (the vehicle's follow each axle at
/// run time, see `NominalGiven`).
fn resolve_nominal_models(raw: &mut RawScenario, given: &dyn Fn(&str) -> bool) {
    let w = raw.wheelset;
    let plant = &mut raw.controller.plant;
    if !given("controller.plant.mass_kg") {
        plant.mass = w.mass_kg;
    }
    if !given("controller.plant.inertia_kg_m2") {
        plant.inertia = w.inertia_kg_m2;
    }
    if !given("controller.plant.radius_m") {
        plant.radius = w.radius_m;
    }
    if !given("controller.plant.gravity_m_s2") {
        plant.gravity = w.gravity_m_s2;
    }
    let period = raw.estimator.period;
    let m = &mut raw.estimator.measurement;
    if !given("estimator.measurement.mass_kg") {
        m.mass = w.mass_kg;
    }
    if !given("estimator.measurement.inertia_kg_m2") {
        m.inertia = w.inertia_kg_m2;
    }
    if !given("estimator.measurement.radius_m") {
        m.radius = w.radius_m;
    }
    if !given("estimator.measurement.gravity_m_s2") {
        m.gravity = w.gravity_m_s2;
    }
    if !given("estimator.measurement.period_s") {
        m.period = period;
    }
}

/// The one parse of a scenario's text.
fn parse_text(text: &str, place: &Place<'_>) -> Result<toml::Table, ScenarioError> {
    if text.trim().is_empty() {
        return Err(place.whole(
            None,
            "the file is empty: a scenario needs at least one [[track.surface]]".into(),
        ));
    }
    toml::from_str::<toml::Table>(text).map_err(|e| {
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
        place.whole(
            e.span().map(|s| document::line_column(text, s.start)),
            message,
        )
    })
}

/// The document into the raw settings, with the field path of any error
/// (and, for an unknown key, the key itself).
/// `speed_estimator.kind = "ideal"` is the table left out: the units get the
/// measured vehicle speed (its other keys are then unused, so that one file
/// or sweep can switch between the estimators and the ideal speed).
fn deserialize(document: &toml::Table, place: &Place<'_>) -> Result<RawScenario, ScenarioError> {
    let mut document = document.clone();
    let ideal = document
        .get("speed_estimator")
        .and_then(|s| s.get("kind"))
        .and_then(toml::Value::as_str)
        == Some("ideal");
    if ideal {
        document.remove("speed_estimator");
    }
    serde_path_to_error::deserialize::<_, RawScenario>(toml::Value::Table(document)).map_err(|e| {
        let mut path = e.path().to_string();
        if path == "." {
            path.clear();
        }
        let message = clean(&e.into_inner().to_string());
        // An unknown key: point at it, not at its table.
        if let Some(key) = message
            .strip_prefix("unknown field `")
            .and_then(|rest| rest.split('`').next())
            .filter(|key| path.rsplit('.').next() != Some(key))
        {
            path = if path.is_empty() {
                key.to_owned()
            } else {
                format!("{path}.{key}")
            };
        }
        place.at(&path, message)
    })
}

/// Every key that is a table in the scenario format must be a table in the
/// document. serde fills a struct from a sequence too (its fields in
/// order), so without this `simulation = [1e-4, 2.0]` would be read as
/// dt_s = 1e-4, duration_s = 2 without a word. The format's tables are
/// those of the default scenario with pneumatic actuation, serialised.
fn check_tables(document: &toml::Table, place: &Place<'_>) -> Result<(), ScenarioError> {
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
    static TEMPLATE: std::sync::OnceLock<toml::Table> = std::sync::OnceLock::new();
    // Pneumatic actuation, so that its tables (`actuation.cylinder`) are
    // in the template.
    let template = TEMPLATE.get_or_init(|| {
        toml::Table::try_from(RawScenario {
            actuation: ActuationSettings::pneumatic(),
            ..RawScenario::default()
        })
        .unwrap_or_default()
    });
    match walk(template, document, "") {
        None => Ok(()),
        Some((path, found)) => {
            let message = format!(
                "`{path}` must be a table ([{path}] or {{ key = value, … }}), not {}",
                article(found)
            );
            Err(place.at(&path, message))
        }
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

/// The field path of an estimator configuration error (`estimator.…`).
fn estimator_path(e: &antislip_estimator::ConfigError) -> String {
    e.key()
        .map_or_else(|| "estimator".to_owned(), |key| format!("estimator.{key}"))
}

/// The field path of a core crate's parameter error under `section`
/// (`controller.smc.gamma1_per_s`), or the section itself for a relation.
fn section_path<const OWNER: u8>(section: &str, e: &ParameterError<OWNER>) -> String {
    e.key()
        .map_or_else(|| section.to_owned(), |key| format!("{section}.{key}"))
}

/// Checks every value and builds the track, the demand, the vehicle and
/// the faults.
fn validate(
    raw: &RawScenario,
    place: &Place<'_>,
) -> Result<(Track, Demand, Vehicle, Faults), ScenarioError> {
    let fail = |(p, m): Invalid| place.at(&p, m);
    validate_numbers(raw).map_err(fail)?;
    let track = build_track(raw).map_err(fail)?;
    let demand = match raw.demand {
        DemandSettings::Maximum { .. } => Demand::Maximum,
        DemandSettings::Deceleration {
            deceleration_m_s2, ..
        } => Demand::Deceleration(deceleration_m_s2),
        DemandSettings::Torque { torque_n_m, .. } => Demand::Torque(torque_n_m),
        DemandSettings::Force { force_n, .. } => Demand::Force(force_n),
    };
    for (i, code) in raw.acknowledged_warnings.iter().enumerate() {
        check(
            GainWarning::CODES.contains(&code.as_str()),
            &format!("acknowledged_warnings[{i}]"),
            || {
                format!(
                    "`{code}` is not a warning's code: one of {}",
                    GainWarning::CODES.map(|c| format!("\"{c}\"")).join(", ")
                )
            },
        )
        .map_err(fail)?;
    }
    // The estimator and controller validate their own configs.
    check(
        (raw.estimator.measurement.period - raw.estimator.period).abs() <= 1e-12,
        "estimator.measurement.period_s",
        || format!(
            "the measurement period {} s differs from the estimation period {} s: leave it out (it follows estimator.period_s) or make them equal",
            raw.estimator.measurement.period, raw.estimator.period
        ),
    )
    .map_err(fail)?;
    antislip_estimator::OnlineEstimator::new(raw.estimator)
        .map_err(|e| place.at(&estimator_path(&e), e.to_string()))?;
    antislip_controller::Controller::new(raw.controller)
        .map_err(|e| place.at(&section_path("controller", &e), e.to_string()))?;
    let vehicle = match &raw.vehicle {
        None => Vehicle::single_wheelset(&raw.wheelset, raw.resistance),
        Some(params) => {
            if place.text.is_some_and(|t| {
                Locator::new(t)
                    .locate(&KeyPath::root().key("wheelset"))
                    .is_some()
            }) {
                return Err(place.at(
                    "wheelset",
                    "give either [wheelset] (the paper's single wheelset) or [vehicle] (a car with axles), not both".into(),
                ));
            }
            Vehicle::new(params.clone(), raw.resistance)
                .map_err(|(p, m)| place.at(&format!("vehicle.{p}"), m))?
        }
    };
    for (i, fault) in raw.faults.iter().enumerate() {
        fault
            .validate(vehicle.axles())
            .map_err(|(p, m)| place.at(&format!("faults[{i}].{p}"), m))?;
    }
    if let Some(speed) = &raw.speed_estimator {
        check(
            speed.axle_count == vehicle.axles(),
            "speed_estimator.axle_count",
            || {
                format!(
                    "{} axles, but the vehicle has {}: leave it out (it follows the vehicle)",
                    speed.axle_count,
                    vehicle.axles()
                )
            },
        )
        .map_err(fail)?;
        antislip_reference_speed::ReferenceSpeed::new(*speed)
            .map_err(|e| place.at(&section_path("speed_estimator", &e), e.to_string()))?;
    }
    raw.cleaning
        .validate()
        .map_err(|(p, m)| place.at(&format!("cleaning.{p}"), m))?;
    Ok((track, demand, vehicle, Faults::new(raw.faults.clone())))
}

/// The field path of a car brake-control configuration error (the
/// sections the car's configuration is built from).
fn car_path(e: &antislip_car::CarConfigError) -> &'static str {
    use antislip_car::CarConfigError as E;
    match e {
        E::PeriodMismatch { what, .. } if what.starts_with("reference_speed") => {
            "speed_estimator.period_s"
        }
        E::OutOfRange {
            parameter: "reference_speed.gravity_m_s2",
            ..
        } => "speed_estimator.gravity_m_s2",
        E::ReferenceSpeed(_) => "speed_estimator",
        E::OutOfRange { parameter, .. } if parameter.starts_with("diameter_calibration.") => {
            parameter
        }
        E::Unit {
            error: antislip_wsp::ConfigError::FrontEnd(e),
            ..
        } => match e {
            antislip_controller::ConfigError::OutOfRange {
                parameter: "innovation_gate_rad_s",
                ..
            } => "front_end.innovation_gate_rad_s",
            antislip_controller::ConfigError::OutOfRange {
                parameter: "fast_time_constant_s",
                ..
            } => "front_end.fast_time_constant_s",
            _ => "front_end.time_constant_s",
        },
        E::Unit {
            error: antislip_wsp::ConfigError::Reference(e),
            ..
        } => match e.key() {
            Some("rate_limit_m_s2") => "reference.rate_limit_m_s2",
            Some("time_constant_s") => "reference.time_constant_s",
            _ => "controller.period_s",
        },
        E::Unit { .. } | E::PeriodMismatch { .. } => "controller",
        _ => "vehicle",
    }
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
    let n = &raw.nominal;
    for (path, value) in [
        ("nominal.mass_kg", n.mass_kg),
        ("nominal.wheel_radius_m", n.wheel_radius_m),
        ("nominal.axle_inertia_kg_m2", n.axle_inertia_kg_m2),
        ("nominal.gravity_m_s2", n.gravity_m_s2),
    ] {
        if let Some(value) = value {
            positive(path, value)?;
        }
    }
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
    check(h.is_finite() && h > 0.0, "controller.period_s", || {
        format!("{h} must be a finite period > 0 s")
    })?;
    check(
        whole_multiple(h, s.dt_s).is_some(),
        "controller.period_s",
        || {
            format!(
                "the control period {h} s is not a whole multiple of the plant step dt_s = {} s: make it n·dt_s",
                s.dt_s
            )
        },
    )?;
    let te = raw.estimator.period;
    check(te.is_finite() && te >= h, "estimator.period_s", || {
        format!(
            "the estimation period {te} s is shorter than the control period {h} s: make it at least {h} s"
        )
    })?;
    check(
        whole_multiple(te, h).is_some(),
        "estimator.period_s",
        || {
            format!(
                "the estimation period {te} s is not a whole multiple of the control period {h} s"
            )
        },
    )?;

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
        DemandSettings::Maximum { .. } => {}
        DemandSettings::Deceleration {
            deceleration_m_s2, ..
        } => {
            positive("demand.deceleration_m_s2", deceleration_m_s2)?;
            check(
                deceleration_m_s2 <= 20.0,
                "demand.deceleration_m_s2",
                || format!("{deceleration_m_s2} m/s² is out of range: (0, 20]"),
            )?;
        }
        DemandSettings::Torque { torque_n_m, .. } => {
            non_negative("demand.torque_n_m", torque_n_m)?;
        }
        DemandSettings::Force { force_n, .. } => non_negative("demand.force_n", force_n)?,
    }
    let start = raw.demand.start_s();
    check(
        start.is_finite() && start >= 0.0 && start < s.duration_s,
        "demand.start_s",
        || {
            format!(
                "{start} s is out of range: the brake must be applied in [0, simulation.duration_s)"
            )
        },
    )?;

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
                _ => match MeasuredRail::from_name(n) {
                    Some(rail) => rail.params(),
                    None => {
                        let names: Vec<_> = MeasuredRail::ALL.iter().map(|r| r.name()).collect();
                        return Err((
                            format!("{path}.polach"),
                            format!(
                                "unknown Polach set `{n}`: use dry, wet or a calibrated rail ({})",
                                names.join(", ")
                            ),
                        ));
                    }
                },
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
        let transition = match (start, s.transition_s, s.transition_m) {
            (_, None, None) => None,
            (Start::Time(_), Some(tau), None) => {
                positive(&format!("{path}.transition_s"), tau)?;
                Some(Transition { constant: tau })
            }
            (Start::Position(_), None, Some(length)) => {
                positive(&format!("{path}.transition_m"), length)?;
                Some(Transition { constant: length })
            }
            (Start::Time(_), _, Some(_)) => {
                return Err((
                    format!("{path}.transition_m"),
                    "a time-started surface (start_s) blends in over a time: write transition_s"
                        .into(),
                ));
            }
            (Start::Position(_), Some(_), _) => {
                return Err((
                    format!("{path}.transition_s"),
                    "a position-started surface (start_m) blends in over a length: write transition_m".into(),
                ));
            }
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
    let mut gradients: Vec<GradientSegment> = Vec::new();
    for (i, g) in raw.track.gradient.iter().enumerate() {
        let path = format!("track.gradient[{i}]");
        check(g.start_m.is_finite(), &format!("{path}.start_m"), || {
            "must be finite".into()
        })?;
        check(
            g.grade.is_finite() && g.grade.abs() <= 0.1,
            &format!("{path}.grade"),
            || {
                format!(
                    "{} is out of range: a gradient is rise over run in [-0.1, 0.1] (metros run at most about 0.04–0.06)",
                    g.grade
                )
            },
        )?;
        if let Some(prev) = gradients.last() {
            check(g.start_m > prev.start_m, &format!("{path}.start_m"), || {
                "gradients must start in order, each after the previous one".into()
            })?;
        }
        gradients.push(GradientSegment {
            start_m: g.start_m,
            grade: g.grade,
        });
    }
    Ok(Track {
        surfaces,
        curves,
        gradients,
    })
}
