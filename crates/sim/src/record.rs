//! What a run reports each period, and the [`Recorder`] that receives it.
//! No file format lives here: the CLI writes MCAP through a recorder and
//! Python fills arrays through one.

use antislip_wsp::{UnitInput, UnitOutput};
use serde::Serialize;

pub use crate::oracle::OracleAnswers;

/// One axle's true state and forces, every control period.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct PlantSample {
    /// x_i \[m\]: the axle's position (the leading axle's minus its offset).
    pub position_m: f64,
    /// v [m/s]: the vehicle speed.
    pub speed_m_s: f64,
    /// ω [rad/s].
    pub wheel_speed_rad_s: f64,
    /// v_s = v − rω [m/s].
    pub slip_m_s: f64,
    /// η = v_s / v [–] (0 at standstill).
    pub slip_ratio: f64,
    /// μ(v_s) [–].
    pub mu: f64,
    /// F_a \[N\].
    pub adhesion_force_n: f64,
    /// N \[N\]: the axle's normal load (static share plus load transfer).
    pub normal_load_n: f64,
    /// Index of the surface segment under the axle.
    pub surface_segment: u32,
    /// Weight of the current surface during a transition, in [0, 1].
    pub transition_weight: f64,
    /// The cleaning effect's adhesion gain at the axle (1: none).
    pub cleaning_gain: f64,
    /// Applied brake torque T_b [N·m].
    pub applied_torque_n_m: f64,
    /// The true optimal slip v_s*,true [m/s].
    pub true_optimal_slip_m_s: f64,
    /// The true peak μ*,true [–].
    pub true_peak_mu: f64,
    /// Whether the wheel is locked (ω·r < 5 % of v).
    pub wheel_locked: bool,
    /// p \[Pa\]: the axle's brake-cylinder pressure (gauge) at this time
    /// (model §11); 0 with ideal actuation (no cylinder).
    pub cylinder_pressure_pa: f64,
}

/// The vehicle's true state and the forces on it, every control period.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct VehicleSample {
    /// x \[m\]: position of the leading axle.
    pub position_m: f64,
    /// v [m/s].
    pub speed_m_s: f64,
    /// v̇ [m/s²] over the last plant step.
    pub acceleration_m_s2: f64,
    /// Rise over run of the track under the car [–].
    pub grade: f64,
    /// Σ F_a,i \[N\]: the adhesion forces of all axles.
    pub adhesion_force_n: f64,
    /// f \[N\]: running resistance.
    pub running_resistance_n: f64,
    /// W \[N\]: curve resistance.
    pub curve_resistance_n: f64,
    /// M·g·sin θ \[N\]: the gradient's pull (negative downhill).
    pub gravity_force_n: f64,
    /// The speed the anti-slip units were given [m/s]: the reference-speed
    /// estimate, or the measured speed (ideal).
    pub speed_estimate_m_s: f64,
    /// v̂ − v [m/s].
    pub speed_error_m_s: f64,
}

/// The reference-speed estimator (model §10), every control period of a
/// scenario that has one.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct SpeedSample {
    /// v̂ [m/s].
    pub speed_m_s: f64,
    /// Var v̂ [m²/s²].
    pub variance_m2_s2: f64,
    /// The accelerometer bias estimate [m/s²] (Kalman filter; 0 otherwise).
    pub bias_m_s2: f64,
    /// Bit i set: axle i + 1 updated the estimate this period.
    pub axles_used: u8,
    /// Bit i set: axle i + 1 was taken as sliding and left out.
    pub axles_sliding: u8,
    /// Bit i set: axle i + 1's tacho was found faulty (low, frozen).
    pub tacho_faults: u8,
    /// The ground-speed reading updated the estimate.
    pub ground_speed_used: bool,
    /// The estimator's health flags (`antislip_reference_speed::Health` bits).
    pub health: u16,
    /// Every axle left out and no ground speed: dead reckoning.
    pub dead_reckoning: bool,
    /// The accelerometer reading [m/s²] (0 without one).
    pub accelerometer_m_s2: f64,
    /// The ground-speed reading [m/s] (0 without one or during a dropout).
    pub ground_speed_m_s: f64,
}

/// What one axle's anti-slip unit was given, every control period.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct SensorSample {
    /// v̂ [m/s]: the vehicle speed given to the unit (measured or
    /// estimated).
    pub speed_m_s: f64,
    /// ω̃ [rad/s]: the axle's tacho reading.
    pub wheel_speed_rad_s: f64,
    /// v̂_s = v̂ − r̂·ω̃ [m/s].
    pub slip_m_s: f64,
    /// The reference-speed estimator found this axle's tacho faulty.
    pub tacho_failed: bool,
    /// The axle (1-based) whose unit's command this axle follows because
    /// its own tacho failed (its bogie partner's, scaled by load); 0: its
    /// own unit's.
    pub follows_axle: u32,
}

/// One estimator period.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct EstimatorSample {
    /// Whether a measurement sample was available (the filter needs history).
    pub has_sample: bool,
    /// Sample slip v̂_s [m/s].
    pub sample_slip_m_s: f64,
    /// Sample adhesion μ̂ [–].
    pub sample_mu: f64,
    /// Estimated c1 [–].
    pub c1: f64,
    /// Estimated c2 [–].
    pub c2: f64,
    /// Estimated a [s/m].
    pub a: f64,
    /// Estimated b [s/m].
    pub b: f64,
    /// Estimated optimal slip v̂_s* [m/s].
    pub optimal_slip_m_s: f64,
    /// Estimated peak μ̂* [–].
    pub peak_mu: f64,
    /// True optimal slip [m/s].
    pub true_optimal_slip_m_s: f64,
    /// True peak μ* [–].
    pub true_peak_mu: f64,
    /// RLS prior error ξ [–].
    pub prior_error: f64,
    /// RLS gain norm ‖g‖ [–].
    pub gain_norm: f64,
    /// Trace of the RLS covariance P.
    pub covariance_trace: f64,
    /// Whether the RLS accepted the sample.
    pub accepted: bool,
    /// Samples rejected so far.
    pub rejected_total: u64,
    /// Searcher evaluations of μ this period.
    pub evaluations: u32,
    /// Health: the estimate can be trusted.
    pub healthy: bool,
}

/// One control period.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct ControllerSample {
    /// Sliding variable s = v̂_s − v_s,ref [m/s].
    pub s_m_s: f64,
    /// Desired ṡ (u) [m/s²].
    pub desired_s_dot_m_s2: f64,
    /// Super-twisting integral u_sw [m/s²].
    pub u_sw_m_s2: f64,
    /// Reference v_s,ref the law tracked [m/s], after the low-speed
    /// slip-ratio limit.
    pub reference_m_s: f64,
    /// Controller torque T_ctrl [N·m].
    pub control_torque_n_m: f64,
    /// Demanded torque T_demand [N·m].
    pub demand_torque_n_m: f64,
    /// Commanded torque T_cmd = min(T_demand, T_ctrl), saturated [N·m].
    pub command_torque_n_m: f64,
    /// Active limit: 0 none, 1 demand, 2 upper (T_max), 3 lower (0).
    pub limit: u8,
    /// A non-finite input forced the safe fallback.
    pub fallback: bool,
    /// The release fail-safe restored the demand.
    pub failsafe: bool,
    /// The low-speed slip-ratio limit cut the reference.
    pub reference_limited: bool,
    /// Below the cut-out speed: anti-slip control inhibited, the demand applies.
    pub cut_out: bool,
    /// The state of the axle's WSP valve unit over the coming control
    /// period, as its modulator chose it from this period's command
    /// (model §11): 0 apply, 1 hold, 2 vent. 0 (apply: no valves) with ideal
    /// actuation.
    pub valve: u8,
    /// The valve watchdog's lockout forces apply (after a vent as long as
    /// the fail-safe time, until the demand is released); false with ideal
    /// actuation.
    pub valve_lockout: bool,
}

/// The track under the train (its leading axle), every control period.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct TrackSample {
    /// Index of the surface segment under the leading axle.
    pub segment: u32,
    /// Weight of its current surface during a transition [0, 1].
    pub transition_weight: f64,
    /// Curve radius \[m\], 0 on straight track.
    pub curve_radius_m: f64,
    /// Curve resistance W \[N\].
    pub curve_resistance_n: f64,
}

/// One control period of the anti-slip unit, as the simulator drove it:
/// what the unit was given (its input and the oracle's answers) and what it
/// returned. Replaying `input` and `oracle` through an
/// [`antislip_wsp::AntiSlipUnit`] of the same configuration
/// ([`crate::unit_config`] of that axle) reproduces `output` bit for bit (the firmware's
/// input table is recorded so).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct UnitPeriod {
    /// What the unit was given.
    pub input: UnitInput<f64>,
    /// What the simulator's oracle answered.
    pub oracle: OracleAnswers,
    /// What the unit returned.
    pub output: UnitOutput<f64>,
}

/// A stream recorded once per axle, its samples carrying the axle's index:
/// `/axle{i}/{name}` in an MCAP log (i = 1..n), columns of shape
/// (samples, axles) in Python. The per-axle part of [`Stream::ALL`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum AxleStream {
    /// `plant`: [`PlantSample`], every control period ([`Recorder::plant`]).
    Plant,
    /// `sensors`: [`SensorSample`], every control period
    /// ([`Recorder::sensors`]).
    Sensors,
    /// `estimator`: [`EstimatorSample`], every estimation period
    /// ([`Recorder::estimator`]).
    Estimator,
    /// `controller`: [`ControllerSample`], every control period
    /// ([`Recorder::controller`]).
    Controller,
}

impl AxleStream {
    /// Every per-axle stream, in the order of [`Stream::ALL`].
    pub const ALL: [Self; 4] = [
        Self::Plant,
        Self::Sensors,
        Self::Estimator,
        Self::Controller,
    ];

    /// Its name (`plant` in `/axle1/plant`), as [`Stream::name`] gives it.
    pub const fn name(self) -> &'static str {
        Stream::Axle(self).name()
    }

    /// Its position in [`AxleStream::ALL`].
    pub const fn index(self) -> usize {
        self as usize
    }
}

/// A recorded stream: one of the car's, or one recorded per axle. The one
/// list of them (names as in MCAP logs, sweeps' `streams` and Python's
/// `antislip.STREAMS`); each is fed by the [`Recorder`] method of its name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Stream {
    /// `vehicle`: [`VehicleSample`], every control period.
    Vehicle,
    /// `track`: [`TrackSample`], every control period.
    Track,
    /// `speed`: [`SpeedSample`], every control period of a scenario with a
    /// reference-speed estimator (model §10); none otherwise.
    Speed,
    /// One of the per-axle streams.
    Axle(AxleStream),
}

impl Stream {
    /// The car's streams (recorded once per run), in the order of
    /// [`Stream::ALL`].
    pub const CAR: [Self; 3] = [Self::Vehicle, Self::Track, Self::Speed];

    /// How many streams there are.
    pub const COUNT: usize = Self::CAR.len() + AxleStream::ALL.len();

    /// Every stream, in this order: [`Stream::CAR`], then
    /// [`AxleStream::ALL`].
    pub const ALL: [Self; Self::COUNT] = {
        let mut all = [Self::Vehicle; Self::COUNT];
        let mut i = 0;
        while i < Self::CAR.len() {
            all[i] = Self::CAR[i];
            i += 1;
        }
        let mut j = 0;
        while j < AxleStream::ALL.len() {
            all[Self::CAR.len() + j] = Self::Axle(AxleStream::ALL[j]);
            j += 1;
        }
        all
    };

    /// Its name: `vehicle`, `track`, `speed`, `plant`, `sensors`,
    /// `estimator`, `controller`.
    pub const fn name(self) -> &'static str {
        match self {
            Self::Vehicle => "vehicle",
            Self::Track => "track",
            Self::Speed => "speed",
            Self::Axle(AxleStream::Plant) => "plant",
            Self::Axle(AxleStream::Sensors) => "sensors",
            Self::Axle(AxleStream::Estimator) => "estimator",
            Self::Axle(AxleStream::Controller) => "controller",
        }
    }

    /// The stream called `name` (the inverse of [`Stream::name`]).
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|s| s.name() == name)
    }

    /// Its position in [`Stream::ALL`].
    pub const fn index(self) -> usize {
        match self {
            Self::Vehicle => 0,
            Self::Track => 1,
            Self::Speed => 2,
            Self::Axle(a) => Self::CAR.len() + a.index(),
        }
    }

    /// The per-axle stream it is, if it is one.
    pub const fn axle(self) -> Option<AxleStream> {
        match self {
            Self::Axle(a) => Some(a),
            _ => None,
        }
    }
}

/// Receives every sample of a run. Every method defaults to doing nothing.
/// `t` is the simulated time \[s\]; `axle` counts from 0 (the leading axle).
pub trait Recorder {
    /// Before the first sample: the number of axles the run has.
    fn start(&mut self, axles: usize) {
        let _ = axles;
    }
    /// One axle's anti-slip unit, every control period (not logged by the
    /// CLI: the other streams carry what it computed).
    fn unit(&mut self, t: f64, axle: usize, period: &UnitPeriod) {
        let _ = (t, axle, period);
    }
    /// The vehicle, every control period.
    fn vehicle(&mut self, t: f64, sample: &VehicleSample) {
        let _ = (t, sample);
    }
    /// The reference-speed estimator, every control period (scenarios
    /// with one).
    fn speed(&mut self, t: f64, sample: &SpeedSample) {
        let _ = (t, sample);
    }
    /// One axle's plant, every control period.
    fn plant(&mut self, t: f64, axle: usize, sample: &PlantSample) {
        let _ = (t, axle, sample);
    }
    /// One axle's sensors, every control period.
    fn sensors(&mut self, t: f64, axle: usize, sample: &SensorSample) {
        let _ = (t, axle, sample);
    }
    /// One axle's estimator, every estimation period.
    fn estimator(&mut self, t: f64, axle: usize, sample: &EstimatorSample) {
        let _ = (t, axle, sample);
    }
    /// One axle's controller, every control period.
    fn controller(&mut self, t: f64, axle: usize, sample: &ControllerSample) {
        let _ = (t, axle, sample);
    }
    /// The track, every control period.
    fn track(&mut self, t: f64, sample: &TrackSample) {
        let _ = (t, sample);
    }
}

/// A recorder that keeps nothing.
#[derive(Debug, Clone, Copy, Default)]
pub struct NullRecorder;

impl Recorder for NullRecorder {}

/// One axle's samples, stamped with their times.
#[derive(Debug, Clone, Default)]
pub struct AxleLog {
    /// Plant samples.
    pub plant: Vec<(f64, PlantSample)>,
    /// Sensor samples.
    pub sensors: Vec<(f64, SensorSample)>,
    /// Estimator samples.
    pub estimator: Vec<(f64, EstimatorSample)>,
    /// Controller samples.
    pub controller: Vec<(f64, ControllerSample)>,
}

/// A recorder that keeps every sample in memory, stamped with its time.
#[derive(Debug, Clone, Default)]
pub struct MemoryRecorder {
    /// Vehicle samples.
    pub vehicle: Vec<(f64, VehicleSample)>,
    /// Reference-speed samples.
    pub speed: Vec<(f64, SpeedSample)>,
    /// Per axle, leading first.
    pub axles: Vec<AxleLog>,
    /// Track samples.
    pub track: Vec<(f64, TrackSample)>,
}

impl MemoryRecorder {
    fn axle(&mut self, axle: usize) -> &mut AxleLog {
        if self.axles.len() <= axle {
            self.axles.resize_with(axle + 1, AxleLog::default);
        }
        &mut self.axles[axle]
    }
}

impl Recorder for MemoryRecorder {
    fn start(&mut self, axles: usize) {
        self.axle(axles.saturating_sub(1));
    }
    fn vehicle(&mut self, t: f64, s: &VehicleSample) {
        self.vehicle.push((t, *s));
    }
    fn speed(&mut self, t: f64, s: &SpeedSample) {
        self.speed.push((t, *s));
    }
    fn plant(&mut self, t: f64, axle: usize, s: &PlantSample) {
        self.axle(axle).plant.push((t, *s));
    }
    fn sensors(&mut self, t: f64, axle: usize, s: &SensorSample) {
        self.axle(axle).sensors.push((t, *s));
    }
    fn estimator(&mut self, t: f64, axle: usize, s: &EstimatorSample) {
        self.axle(axle).estimator.push((t, *s));
    }
    fn controller(&mut self, t: f64, axle: usize, s: &ControllerSample) {
        self.axle(axle).controller.push((t, *s));
    }
    fn track(&mut self, t: f64, s: &TrackSample) {
        self.track.push((t, *s));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Which stream each [`Recorder`] method feeds, as a recorder sees it.
    #[derive(Default)]
    struct Seen(Vec<Stream>);

    impl Recorder for Seen {
        fn vehicle(&mut self, _: f64, _: &VehicleSample) {
            self.0.push(Stream::Vehicle);
        }
        fn track(&mut self, _: f64, _: &TrackSample) {
            self.0.push(Stream::Track);
        }
        fn speed(&mut self, _: f64, _: &SpeedSample) {
            self.0.push(Stream::Speed);
        }
        fn plant(&mut self, _: f64, _: usize, _: &PlantSample) {
            self.0.push(Stream::Axle(AxleStream::Plant));
        }
        fn sensors(&mut self, _: f64, _: usize, _: &SensorSample) {
            self.0.push(Stream::Axle(AxleStream::Sensors));
        }
        fn estimator(&mut self, _: f64, _: usize, _: &EstimatorSample) {
            self.0.push(Stream::Axle(AxleStream::Estimator));
        }
        fn controller(&mut self, _: f64, _: usize, _: &ControllerSample) {
            self.0.push(Stream::Axle(AxleStream::Controller));
        }
    }

    #[test]
    fn the_stream_list_is_indexed_named_and_split_consistently() {
        assert_eq!(Stream::ALL.len(), 7);
        for (i, s) in Stream::ALL.into_iter().enumerate() {
            assert_eq!(s.index(), i, "{s:?}");
            assert_eq!(Stream::from_name(s.name()), Some(s));
        }
        let names: Vec<&str> = Stream::ALL.iter().map(|s| s.name()).collect();
        assert_eq!(
            names,
            [
                "vehicle",
                "track",
                "speed",
                "plant",
                "sensors",
                "estimator",
                "controller"
            ]
        );
        // The car's streams first, then the per-axle ones, each once.
        let car: Vec<Stream> = Stream::ALL
            .into_iter()
            .filter(|s| s.axle().is_none())
            .collect();
        assert_eq!(car, Stream::CAR);
        let axle: Vec<AxleStream> = Stream::ALL.into_iter().filter_map(Stream::axle).collect();
        assert_eq!(axle, AxleStream::ALL);
        for a in AxleStream::ALL {
            assert_eq!(a.name(), Stream::Axle(a).name());
            assert_eq!(AxleStream::ALL[a.index()], a);
        }
        assert_eq!(Stream::from_name("Plant"), None);
        assert_eq!(Stream::from_name("unit"), None);
    }

    #[test]
    fn a_scenario_with_a_speed_estimator_feeds_every_stream_of_the_list() {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../scenarios/metro-4-low-adhesion-kalman.toml"
        );
        let short = ["simulation.duration_s=0.1", "demand.start_s=0"]
            .map(|o| crate::Override::from_cli(o).unwrap());
        let scenario = crate::Scenario::from_file(path)
            .unwrap()
            .with_overrides(&short)
            .unwrap();
        let mut seen = Seen::default();
        crate::run(&scenario, &mut seen);
        let mut fed = seen.0;
        fed.sort();
        fed.dedup();
        assert_eq!(fed, Stream::ALL);
    }
}
