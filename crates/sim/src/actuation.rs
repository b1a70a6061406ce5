//! The brake actuation between each axle's anti-slip unit and its brake
//! torque (model §11): the ideal continuous actuator (the default: the
//! command applied as given, or through `[actuator]`'s lag), or pneumatic
//! valves on brake cylinders (`[actuation] kind = "pneumatic"`), one valve
//! unit per axle or per bogie.
//!
//! The cylinder's equations, the modulator's band, dwell and watchdog all
//! live in `antislip-pneumatic`; this module only wires them: the unit's
//! command → [`ValveModulator`] → valve state → [`BrakeCylinder`] (stepped
//! exactly at every plant step) → brake torque.

use antislip_pneumatic::{
    BrakeCylinder, BrakeCylinderConfig, CylinderInput, HoldPreferringConfig, ModulatorInput,
    ModulatorKind, ModulatorOutput, PressureSource, ValveModulator, ValveModulatorConfig,
    ValveState, shared_valve_command,
};
use serde::{Deserialize, Serialize};

use crate::faults::Faults;
use crate::sensors::{Actuator, ActuatorConfig};
use crate::vehicle::{MAX_AXLES, Vehicle};

/// Which actuation turns the units' torque commands into brake torques.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ActuationKind {
    /// The ideal continuous actuator: the command is the torque (through
    /// `[actuator]`'s first-order lag and rate limit when they are set).
    /// The default; every scenario without `[actuation]` runs on it.
    #[default]
    Ideal,
    /// WSP valves (apply / hold / vent) on a brake cylinder per axle
    /// (model §11), driven by a valve modulator.
    Pneumatic,
}

/// How many axles one WSP valve unit serves.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ValvesPer {
    /// One valve unit per axle (the default).
    #[default]
    Axle,
    /// One valve unit per bogie (the axles' `bogie` field): it gets the
    /// smallest of its axles' commands ([`shared_valve_command`]: the axle
    /// that must release decides) and every cylinder behind it follows the
    /// same valve state.
    Bogie,
}

/// The `[actuation]` table as written. With `kind = "ideal"` (the default)
/// no other key may be given; with `kind = "pneumatic"` every key left out
/// takes the `antislip-pneumatic` default (which cites its source, or says
/// it is a choice), and [`crate::Scenario::settings`] shows them all.
///
/// ```toml
/// [actuation]
/// kind = "pneumatic"
/// valves_per = "axle"            # or "bogie"
/// band_n_m = 200.0               # hold band half-width b [N·m]
/// minimum_dwell_s = 0.01         # every valve state lasts at least this [s]
/// failsafe_time_s = 7.0          # the watchdog: no vent longer than this [s]
/// pressure_source = "transducer" # or "model"
/// modulator = "band"             # or "hold-preferring" (model §11.4)
///
/// [actuation.hold_preferring]    # read only with modulator = "hold-preferring"
/// command_filter_time_constant_s = 0.3   # τ_f [s]
/// release_step_n_m = 300.0       # Δ_v, the first vent step [N·m]
/// release_hold_s = 0.06          # t_h, hold after each vent step [s]
/// reapply_fraction = 0.5         # f, fast re-application [–]
/// reapply_rate_n_m_per_s = 50.0  # r_c, the creep's initial rate [N·m/s]
/// reapply_doubling_time_s = 2.0  # τ_d, the creep's rate doubles [s]
///
/// [actuation.cylinder]           # one axle's brake cylinder
/// fill_time_constant_s = 0.3333  # τ_a [s]
/// vent_time_constant_s = 0.1     # τ_v [s]
/// return_spring_pressure_pa = 40000.0  # p_0 [Pa]
/// rigging_gain_n_m_per_pa = 0.05 # K_b [N·m/Pa]
/// max_pressure_pa = 380000.0     # p_max [Pa]
/// volume_m3 = 0.0025             # V [m³], for the vented air
/// ```
///
/// The modulator's period is the control period (`controller.period_s`).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ActuationSettings {
    /// `"ideal"` (default) or `"pneumatic"`.
    pub kind: ActuationKind,
    /// `"axle"` (default) or `"bogie"`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub valves_per: Option<ValvesPer>,
    /// b [N·m]: half-width of the modulator's hold band, ≥ 0
    /// ([`ValveModulatorConfig::band_n_m`], default 200 N·m, a choice for
    /// h = 1 ms).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub band_n_m: Option<f64>,
    /// Minimum dwell of every valve state \[s\], ≥ 0 (default 10 ms, a
    /// choice).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub minimum_dwell_s: Option<f64>,
    /// The watchdog's fail-safe time \[s\]: no valve vents longer (default
    /// 7 s, Open Rails' dump-valve lockout; `inf` disables it).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub failsafe_time_s: Option<f64>,
    /// Where the modulator learns the cylinder pressure: `"transducer"`
    /// (default: a pressure transducer on each cylinder, here reading the
    /// true pressure) or `"model"` (its own cylinder model, open loop).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pressure_source: Option<PressureSource>,
    /// One axle's brake cylinder (a bogie valve serves the cylinders of
    /// all its axles: their volumes add up in the modulator's count).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cylinder: Option<BrakeCylinderConfig<f64>>,
    /// The valve modulator: `"band"` (the default, left out of the
    /// resolved settings so a scenario without the key reads as before) or
    /// `"hold-preferring"` (model §11.4).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub modulator: Option<ModulatorKind>,
    /// The hold-preferring modulator's parameters (only with
    /// `modulator = "hold-preferring"`; every key left out takes its
    /// default, [`HoldPreferringConfig::default`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub hold_preferring: Option<HoldPreferringConfig<f64>>,
}

impl ActuationSettings {
    /// Pneumatic valves with every default filled in.
    pub fn pneumatic() -> Self {
        let mut s = Self {
            kind: ActuationKind::Pneumatic,
            ..Self::default()
        };
        s.resolve_defaults();
        s
    }

    /// With `kind = "pneumatic"`, every key left out takes its default
    /// (from [`ValveModulatorConfig::default`]). Nothing changes for the
    /// ideal actuation.
    pub(crate) fn resolve_defaults(&mut self) {
        if self.kind != ActuationKind::Pneumatic {
            return;
        }
        let d = ValveModulatorConfig::<f64>::default();
        self.valves_per.get_or_insert_default();
        self.band_n_m.get_or_insert(d.band_n_m);
        self.minimum_dwell_s.get_or_insert(d.minimum_dwell_s);
        self.failsafe_time_s.get_or_insert(d.failsafe_time_s);
        self.pressure_source.get_or_insert(d.pressure_source);
        self.cylinder.get_or_insert(d.cylinder);
        if self.modulator == Some(ModulatorKind::HoldPreferring) {
            self.hold_preferring.get_or_insert(d.hold_preferring);
        }
    }

    /// The keys given that only pneumatic actuation reads.
    fn pneumatic_keys(&self) -> impl Iterator<Item = &'static str> {
        [
            ("valves_per", self.valves_per.is_some()),
            ("band_n_m", self.band_n_m.is_some()),
            ("minimum_dwell_s", self.minimum_dwell_s.is_some()),
            ("failsafe_time_s", self.failsafe_time_s.is_some()),
            ("pressure_source", self.pressure_source.is_some()),
            ("cylinder", self.cylinder.is_some()),
            ("modulator", self.modulator.is_some()),
            ("hold_preferring", self.hold_preferring.is_some()),
        ]
        .into_iter()
        .filter_map(|(key, given)| given.then_some(key))
    }

    /// Validates the table (defaults resolved) against the control period
    /// `period_s` \[s\], the ideal actuator's settings and the vehicle.
    ///
    /// # Errors
    /// The field path (from the scenario's root) and what to change.
    pub(crate) fn validate(
        &self,
        period_s: f64,
        actuator: &ActuatorConfig,
        vehicle: &Vehicle,
    ) -> Result<Actuation, (String, String)> {
        if self.kind == ActuationKind::Ideal {
            if let Some(key) = self.pneumatic_keys().next() {
                return Err((
                    format!("actuation.{key}"),
                    "only pneumatic actuation reads it, and actuation.kind is \"ideal\" (the default): set kind = \"pneumatic\" or remove the key".into(),
                ));
            }
            return Ok(Actuation::Ideal);
        }
        if *actuator != ActuatorConfig::default() {
            return Err((
                "actuator".into(),
                "[actuator] is the ideal actuation's lag; with actuation.kind = \"pneumatic\" the cylinder's time constants (actuation.cylinder.fill_time_constant_s, vent_time_constant_s) set it: remove [actuator]".into(),
            ));
        }
        let d = ValveModulatorConfig::<f64>::default();
        let kind = self.modulator.unwrap_or_default();
        if kind != ModulatorKind::HoldPreferring && self.hold_preferring.is_some() {
            return Err((
                "actuation.hold_preferring".into(),
                "only the hold-preferring modulator reads it: set actuation.modulator = \"hold-preferring\" or remove the table".into(),
            ));
        }
        let config = ValveModulatorConfig {
            kind,
            hold_preferring: self.hold_preferring.unwrap_or(d.hold_preferring),
            period_s,
            band_n_m: self.band_n_m.unwrap_or(d.band_n_m),
            minimum_dwell_s: self.minimum_dwell_s.unwrap_or(d.minimum_dwell_s),
            failsafe_time_s: self.failsafe_time_s.unwrap_or(d.failsafe_time_s),
            pressure_source: self.pressure_source.unwrap_or(d.pressure_source),
            cylinder: self.cylinder.unwrap_or(d.cylinder),
        };
        let pneumatic = PneumaticActuation {
            valves_per: self.valves_per.unwrap_or_default(),
            modulator: config,
        };
        // Every valve's own configuration (a bogie valve's volume is that
        // of all its cylinders) must be valid.
        for valve in pneumatic.valves(vehicle) {
            ValveModulator::new(pneumatic.valve_config(valve.len()))
                .map_err(|e| (config_path(&e), e.to_string()))?;
        }
        Ok(Actuation::Pneumatic(pneumatic))
    }
}

/// The scenario path of the pneumatic crate's parameter `parameter`
/// (`band_n_m`, `cylinder.volume_m3`; `period_s` is the control period).
fn parameter_path(parameter: &str) -> String {
    if parameter == "period_s" {
        "controller.period_s".into()
    } else {
        format!("actuation.{parameter}")
    }
}

/// The scenario path of a pneumatic configuration error: the parameter it
/// names, or the first one of the relation that failed.
fn config_path(e: &antislip_pneumatic::ConfigError) -> String {
    let first_of_relation = || match e {
        antislip_pneumatic::ConfigError::Relation { requirement, .. } => {
            requirement.split_whitespace().next().unwrap_or_default()
        }
        _ => "",
    };
    parameter_path(e.key().unwrap_or_else(first_of_relation))
}

/// The validated actuation of a scenario.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Actuation {
    /// The ideal continuous actuator (with `[actuator]`'s lag).
    Ideal,
    /// WSP valves on brake cylinders.
    Pneumatic(PneumaticActuation),
}

/// Pneumatic actuation, validated.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PneumaticActuation {
    /// One valve unit per axle or per bogie.
    pub valves_per: ValvesPer,
    /// One axle's valve modulator and cylinder (its period: the control
    /// period).
    pub modulator: ValveModulatorConfig<f64>,
}

impl PneumaticActuation {
    /// The axles (0-based) of each valve unit of `vehicle`, in order of
    /// their first axle: one each, or one group per bogie.
    pub fn valves(&self, vehicle: &Vehicle) -> Vec<Vec<usize>> {
        let axles = &vehicle.params.axles;
        match self.valves_per {
            ValvesPer::Axle => (0..axles.len()).map(|i| vec![i]).collect(),
            ValvesPer::Bogie => {
                let mut groups: Vec<(crate::vehicle::Bogie, Vec<usize>)> = Vec::new();
                for (i, axle) in axles.iter().enumerate() {
                    match groups.iter_mut().find(|(b, _)| *b == axle.bogie) {
                        Some((_, group)) => group.push(i),
                        None => groups.push((axle.bogie, vec![i])),
                    }
                }
                groups.into_iter().map(|(_, group)| group).collect()
            }
        }
    }

    /// The modulator configuration of a valve unit serving `axles` axles:
    /// one axle's, with the volume of all their cylinders (model §11's
    /// bogie valve; each axle's torque is K_b·max(p − p_0, 0) of the shared
    /// pressure).
    pub fn valve_config(&self, axles: usize) -> ValveModulatorConfig<f64> {
        let mut config = self.modulator;
        config.cylinder.volume_m3 *= axles as f64;
        config
    }
}

/// A valve state as logged: 0 apply, 1 hold, 2 vent.
pub(crate) fn valve_code(valve: ValveState) -> u8 {
    match valve {
        ValveState::Apply => 0,
        ValveState::Hold => 1,
        ValveState::Vent => 2,
    }
}

/// One valve unit at run time.
struct Valve {
    modulator: ValveModulator<f64>,
    /// Its axles, 0-based.
    axles: Vec<usize>,
    /// Its decision for the current control period.
    output: ModulatorOutput<f64>,
}

/// Valves and cylinders at run time.
struct Pneumatic {
    /// One axle's cylinder (p_c from the demand torque, the torque from p).
    cylinder: BrakeCylinderConfig<f64>,
    source: PressureSource,
    valves: Vec<Valve>,
    /// The valve unit of each axle.
    valve_of: Vec<usize>,
    /// Each axle's cylinder: the plant.
    cylinders: Vec<BrakeCylinder<f64>>,
    /// p_c \[Pa\] of each valve unit over the current control period.
    demand_pa: Vec<f64>,
    /// Air vented by each axle's cylinder so far \[NL\].
    vented_nl: Vec<f64>,
}

/// The actuation of a run: the one composition the run loop uses between
/// the units' commands and the plant's brake torques.
pub(crate) struct Brakes {
    /// The ideal actuators, one per axle (used with ideal actuation only).
    actuators: Vec<Actuator>,
    /// What reaches each axle's actuator or modulator [N·m]: the unit's
    /// command (0 under a stuck release command).
    commands: [f64; MAX_AXLES],
    pneumatic: Option<Pneumatic>,
}

/// One axle's actuation metrics.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct ValveTotals {
    pub switchings: u64,
    pub vented_air_nl: f64,
    pub watchdog_trips: u64,
}

impl Brakes {
    /// The actuation of `vehicle` under `actuation`, at rest (cylinders
    /// vented, valves apply).
    pub fn new(
        actuation: &Actuation,
        actuator: ActuatorConfig,
        vehicle: &Vehicle,
    ) -> Result<Self, antislip_pneumatic::ConfigError> {
        let n = vehicle.axles();
        let pneumatic = match actuation {
            Actuation::Ideal => None,
            Actuation::Pneumatic(p) => {
                let groups = p.valves(vehicle);
                let mut valve_of = vec![0; n];
                let mut valves = Vec::with_capacity(groups.len());
                for (v, axles) in groups.into_iter().enumerate() {
                    for &i in &axles {
                        valve_of[i] = v;
                    }
                    valves.push(Valve {
                        modulator: ValveModulator::new(p.valve_config(axles.len()))?,
                        axles,
                        output: ModulatorOutput::default(),
                    });
                }
                let cylinder = p.modulator.cylinder;
                Some(Pneumatic {
                    cylinder,
                    source: p.modulator.pressure_source,
                    demand_pa: vec![0.0; valves.len()],
                    valves,
                    valve_of,
                    cylinders: (0..n)
                        .map(|_| BrakeCylinder::new(cylinder))
                        .collect::<Result<_, _>>()?,
                    vented_nl: vec![0.0; n],
                })
            }
        };
        Ok(Self {
            actuators: (0..n).map(|_| Actuator::new(actuator, 0.0)).collect(),
            commands: [0.0; MAX_AXLES],
            pneumatic,
        })
    }

    /// T_b [N·m] of axle `i` as the brake control measures it, for its
    /// unit: `None` with ideal actuation (the unit holds its own command),
    /// else K_b·max(p − p_0, 0) of the transducer's reading (the true
    /// pressure) or of the modulator's model.
    pub fn measured_torque(&self, i: usize) -> Option<f64> {
        let p = self.pneumatic.as_ref()?;
        let pressure = match p.source {
            PressureSource::Transducer => p.cylinders[i].pressure_pa(),
            PressureSource::Model => p.valves[p.valve_of[i]].modulator.model_pressure_pa(),
        };
        Some(p.cylinder.torque(pressure))
    }

    /// One control period at `t` \[s\]: the units' torque commands and
    /// demands [N·m] of every axle (leading first) reach the actuators, or
    /// the valve modulators, which choose every valve's state for the
    /// period. A `stuck-release-command` fault replaces its axle's command
    /// with 0 (full release).
    pub fn control(&mut self, t: f64, commands: &[f64], demands: &[f64], faults: &Faults) {
        for (i, &command) in commands.iter().enumerate() {
            self.commands[i] = if faults.release_command_stuck(i, t) {
                0.0
            } else {
                command
            };
        }
        let Some(p) = &mut self.pneumatic else {
            return;
        };
        for (v, valve) in p.valves.iter_mut().enumerate() {
            let mut shared = [0.0; MAX_AXLES];
            let mut demand = f64::INFINITY;
            for (k, &i) in valve.axles.iter().enumerate() {
                shared[k] = self.commands[i];
                demand = demand.min(demands[i]);
            }
            // p_c of the smallest demand on the valve: no axle is braked
            // beyond its own demand (equal axles: their common demand).
            let demand_pa = p.cylinder.pressure_for_torque(demand);
            p.demand_pa[v] = demand_pa;
            valve.output = valve.modulator.update(&ModulatorInput {
                torque_command_n_m: shared_valve_command(&shared[..valve.axles.len()]),
                demand_pressure_pa: demand_pa,
                cylinder_pressure_pa: p.cylinders[valve.axles[0]].pressure_pa(),
            });
        }
    }

    /// Advances every actuator or cylinder by one plant step `dt` \[s\] and
    /// writes each axle's brake torque [N·m] over the step into `torques`.
    pub fn step(&mut self, dt: f64, torques: &mut [f64]) {
        match &mut self.pneumatic {
            None => {
                for (i, actuator) in self.actuators.iter_mut().enumerate() {
                    torques[i] = actuator.update(self.commands[i], dt);
                }
            }
            Some(p) => {
                for (i, cylinder) in p.cylinders.iter_mut().enumerate() {
                    let v = p.valve_of[i];
                    let out = cylinder.update(&CylinderInput {
                        valve: p.valves[v].output.valve,
                        demand_pressure_pa: p.demand_pa[v],
                        duration_s: dt,
                    });
                    p.vented_nl[i] += out.vented_air_nl;
                    torques[i] = out.torque_n_m;
                }
            }
        }
    }

    /// T_b [N·m] applied to axle `i` now.
    pub fn applied(&self, i: usize) -> f64 {
        match &self.pneumatic {
            None => self.actuators[i].applied(),
            Some(p) => p.cylinders[i].torque_n_m(),
        }
    }

    /// Axle `i`'s cylinder pressure now \[Pa\], its valve's state for the
    /// current period (logged code) and whether its watchdog locks it out;
    /// `(0, 0, false)` with ideal actuation.
    pub fn valve_sample(&self, i: usize) -> (f64, u8, bool) {
        match &self.pneumatic {
            None => (0.0, 0, false),
            Some(p) => {
                let out = &p.valves[p.valve_of[i]].output;
                (
                    p.cylinders[i].pressure_pa(),
                    valve_code(out.valve),
                    out.lockout,
                )
            }
        }
    }

    /// Axle `i`'s totals: its valve unit's switchings and watchdog trips,
    /// and the air its own cylinder vented; zero with ideal actuation.
    pub fn axle_totals(&self, i: usize) -> ValveTotals {
        let Some(p) = &self.pneumatic else {
            return ValveTotals::default();
        };
        let counters = p.valves[p.valve_of[i]].output.counters;
        ValveTotals {
            switchings: u64::from(counters.switchings),
            vented_air_nl: p.vented_nl[i],
            watchdog_trips: u64::from(counters.watchdog_trips),
        }
    }

    /// The car's totals: switchings and trips summed over the valve units
    /// (a bogie valve counted once), vented air over the cylinders.
    pub fn car_totals(&self) -> ValveTotals {
        let Some(p) = &self.pneumatic else {
            return ValveTotals::default();
        };
        ValveTotals {
            switchings: p
                .valves
                .iter()
                .map(|v| u64::from(v.output.counters.switchings))
                .sum(),
            vented_air_nl: p.vented_nl.iter().sum(),
            watchdog_trips: p
                .valves
                .iter()
                .map(|v| u64::from(v.output.counters.watchdog_trips))
                .sum(),
        }
    }
}
