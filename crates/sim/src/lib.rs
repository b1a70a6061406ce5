#![forbid(unsafe_code)]
#![doc = include_str!("../README.md")]

mod actuation;
mod cleaning;
mod document;
mod faults;
mod ideal;
mod metrics;
mod oracle;
mod plant;
mod record;
mod run;
mod scenario;
mod sensors;
mod track;
mod vehicle;

pub use actuation::{Actuation, ActuationKind, ActuationSettings, PneumaticActuation, ValvesPer};
pub use cleaning::{CleaningConfig, RailCleaning};
pub use document::{KeyPath, KeySegment, Locator, Override, line_column};
pub use faults::{DropoutMode, Fault, Faults};
pub use ideal::ideal_stopping_distance;
pub use metrics::{AxleMetrics, Convergence, FitError, Metrics, SPEED_ERROR_BAND_M_S};
pub use plant::{Forces, Plant, PlantInput, PlantState};
pub use record::{
    AxleLog, AxleStream, ControllerSample, EstimatorSample, MemoryRecorder, NullRecorder,
    OracleAnswers, PlantSample, Recorder, SensorSample, SpeedSample, Stream, TrackSample,
    UnitPeriod, VehicleSample,
};
pub use run::{
    AxleReport, CarPlant, EstimateReport, OutsideReply, PlantError, Reply, RunResult, StopReason,
    UNIT_THREADS_VAR, run, run_with_progress, unit_config,
};
pub use scenario::{
    AdhesionFeedforward, Demand, DemandSettings, InitialState, RawCurve, RawPolach, RawScenario,
    RawSurface, RawTrack, Scenario, ScenarioError, SimulationSettings,
};
pub use sensors::{Actuator, ActuatorConfig, Measured, SensorConfig, Sensors};
pub use track::{
    CURVE_RESISTANCE_COEFFICIENT, CurveSegment, Start, Surface, SurfaceModel, SurfaceSegment,
    Track, TrackState, Transition, curve_resistance,
};
pub use vehicle::{
    AxleContact, AxleForces, AxleParams, Bogie, Grade, MAX_AXLES, RunningResistance, Vehicle,
    VehicleError, VehicleForces, VehicleInput, VehicleParams, VehiclePreset, VehicleState,
    WheelsetParams,
};
