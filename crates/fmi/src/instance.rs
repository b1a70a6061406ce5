//! One FMU instance, in safe Rust: its variables, its mode and the run
//! (the controller's car unit or the car's plant). `ffi` turns its
//! `Result`s into fmi2 status codes and log messages.
#![forbid(unsafe_code)]

use std::collections::HashMap;

use antislip_car::{BrakeDemand, CarInput, CarUnit, MAX_AXLES};
use antislip_sim::{
    AxleReport, CarPlant, EstimateReport, NullRecorder, OutsideReply, Override, Reply, RunResult,
    Scenario,
};

use crate::{Causality, FmuConfig, Part, SCENARIO_FILE, Signal, Type, Variable, variables};

/// The instance's place in the FMI 2.0 co-simulation state machine.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Mode {
    Instantiated,
    Initialization,
    Stepping,
    Terminated,
    Error,
}

/// An error for the importer's log.
pub(crate) type Fallible<T = ()> = Result<T, String>;

pub(crate) struct Instance {
    pub(crate) part: Part,
    pub(crate) mode: Mode,
    vars: Vec<Variable>,
    index: HashMap<Signal, usize>,
    reals: Vec<f64>,
    ints: Vec<i32>,
    bools: Vec<bool>,
    strings: Vec<String>,
    text: String,
    config: FmuConfig,
    run: Option<Run>,
    /// The communication step fixed by the first `fmi2DoStep` \[s\].
    step_size: Option<f64>,
    /// Communication points passed.
    steps: u64,
}

enum Run {
    Controller {
        scenario: Box<Scenario>,
        car: Box<CarUnit<f64>>,
    },
    Car {
        plant: Option<Box<CarPlant<'static>>>,
        /// The plant step at which the last control period was actuated.
        actuated_at: Option<u64>,
        result: Option<Box<RunResult>>,
    },
}

fn whole(a: f64, b: f64) -> Option<u64> {
    let k = (a / b).round();
    (k >= 1.0 && (a - k * b).abs() <= 1e-9 * a.abs()).then_some(k as u64)
}

impl Instance {
    /// An instance of `config`'s part for the bundled scenario `text`.
    pub(crate) fn new(config: FmuConfig, text: String) -> Fallible<Self> {
        let scenario = build(&text, &config.overrides, &[])?;
        let n = scenario.vehicle().axles();
        let vars = variables(config.part, n);
        let len = vars.len();
        let mut me = Self {
            part: config.part,
            mode: Mode::Instantiated,
            index: vars
                .iter()
                .enumerate()
                .map(|(i, v)| (v.signal, i))
                .collect(),
            vars,
            reals: vec![0.0; len],
            ints: vec![0; len],
            bools: vec![false; len],
            strings: vec![String::new(); len],
            text,
            config,
            run: None,
            step_size: None,
            steps: 0,
        };
        for i in 0..len {
            if let Some(start) = me.vars[i].start.clone() {
                match me.vars[i].kind {
                    Type::Real => me.reals[i] = start.parse().unwrap_or(0.0),
                    Type::Integer => me.ints[i] = start.parse().unwrap_or(0),
                    Type::Boolean => me.bools[i] = start == "true",
                    Type::String => me.strings[i] = start,
                }
            }
        }
        Ok(me)
    }

    /// Back to the state after instantiation (fmi2Reset).
    pub(crate) fn reset(&mut self) -> Fallible {
        *self = Self::new(self.config.clone(), std::mem::take(&mut self.text))?;
        Ok(())
    }

    fn var(&self, vr: u32, kind: Type) -> Fallible<usize> {
        let i = vr as usize;
        match self.vars.get(i) {
            Some(v) if v.kind == kind => Ok(i),
            Some(v) => Err(format!(
                "valueReference {vr} is {} of type {:?}, not {kind:?}",
                v.name, v.kind
            )),
            None => Err(format!(
                "valueReference {vr} does not exist (0..{})",
                self.vars.len()
            )),
        }
    }

    fn settable(&self, i: usize) -> Fallible {
        let v = &self.vars[i];
        match v.causality {
            Causality::Input => Ok(()),
            Causality::Parameter
                if matches!(self.mode, Mode::Instantiated | Mode::Initialization) =>
            {
                Ok(())
            }
            Causality::Parameter => Err(format!(
                "{} is a fixed parameter: set it before fmi2ExitInitializationMode",
                v.name
            )),
            Causality::Output => Err(format!("{} is an output: it cannot be set", v.name)),
        }
    }

    pub(crate) fn get_real(&self, vr: u32) -> Fallible<f64> {
        Ok(self.reals[self.var(vr, Type::Real)?])
    }
    pub(crate) fn get_integer(&self, vr: u32) -> Fallible<i32> {
        Ok(self.ints[self.var(vr, Type::Integer)?])
    }
    pub(crate) fn get_boolean(&self, vr: u32) -> Fallible<bool> {
        Ok(self.bools[self.var(vr, Type::Boolean)?])
    }
    pub(crate) fn get_string(&self, vr: u32) -> Fallible<&str> {
        Ok(&self.strings[self.var(vr, Type::String)?])
    }
    pub(crate) fn set_real(&mut self, vr: u32, value: f64) -> Fallible {
        let i = self.var(vr, Type::Real)?;
        self.settable(i)?;
        self.reals[i] = value;
        Ok(())
    }
    pub(crate) fn set_integer(&mut self, vr: u32, value: i32) -> Fallible {
        let i = self.var(vr, Type::Integer)?;
        self.settable(i)?;
        self.ints[i] = value;
        Ok(())
    }
    pub(crate) fn set_boolean(&mut self, vr: u32, value: bool) -> Fallible {
        let i = self.var(vr, Type::Boolean)?;
        self.settable(i)?;
        self.bools[i] = value;
        Ok(())
    }
    pub(crate) fn set_string(&mut self, vr: u32, value: String) -> Fallible {
        let i = self.var(vr, Type::String)?;
        self.settable(i)?;
        self.strings[i] = value;
        Ok(())
    }

    fn real(&self, s: Signal) -> f64 {
        self.index.get(&s).map_or(0.0, |&i| self.reals[i])
    }
    fn int(&self, s: Signal) -> i32 {
        self.index.get(&s).map_or(0, |&i| self.ints[i])
    }
    fn flag(&self, s: Signal) -> bool {
        self.index.get(&s).is_some_and(|&i| self.bools[i])
    }
    fn put_real(&mut self, s: Signal, v: f64) {
        if let Some(&i) = self.index.get(&s) {
            self.reals[i] = v;
        }
    }
    fn put_int(&mut self, s: Signal, v: i32) {
        if let Some(&i) = self.index.get(&s) {
            self.ints[i] = v;
        }
    }
    fn put_flag(&mut self, s: Signal, v: bool) {
        if let Some(&i) = self.index.get(&s) {
            self.bools[i] = v;
        }
    }

    /// fmi2ExitInitializationMode: the parameters are applied, the run is
    /// built; the car reads its sensors for t = 0.
    pub(crate) fn start(&mut self) -> Fallible {
        let mut extra = Vec::new();
        if self.part == Part::Car {
            let v = self.real(Signal::InitialSpeed);
            if v >= 0.0 {
                extra.push(("initial.speed_m_s".to_owned(), format!("{v:?}")));
            } else if v != -1.0 {
                return Err(format!(
                    "initial_speed_m_s = {v}: must be >= 0 m/s, or -1 for the scenario's"
                ));
            }
            let seed = self.int(Signal::Seed);
            if seed >= 0 {
                extra.push(("seed".to_owned(), seed.to_string()));
            } else if seed != -1 {
                return Err(format!(
                    "seed = {seed}: must be >= 0, or -1 for the scenario's"
                ));
            }
        }
        let scenario = build(&self.text, &self.config.overrides, &extra)?;
        self.run = Some(match self.part {
            Part::Controller => Run::Controller {
                car: new_car(*scenario.car())?,
                scenario: Box::new(scenario),
            },
            Part::Car => {
                // The plant borrows its scenario for the instance's life:
                // leaked (a few kB per instantiation, until the process
                // ends) rather than a self-referential instance.
                let scenario: &'static Scenario = Box::leak(Box::new(scenario));
                let plant = CarPlant::outside(scenario).map_err(|e| e.to_string())?;
                Run::Car {
                    plant: Some(Box::new(plant)),
                    actuated_at: None,
                    result: None,
                }
            }
        });
        if self.part == Part::Car {
            self.publish_car(true);
        }
        Ok(())
    }

    /// fmi2DoStep from `t` \[s\] over `h` \[s\].
    pub(crate) fn do_step(&mut self, _t: f64, h: f64) -> Fallible {
        let (period, dt) = match &self.run {
            Some(Run::Controller { scenario, .. }) => {
                let s = scenario.settings();
                (s.controller.period, s.simulation.dt_s)
            }
            Some(Run::Car { plant, .. }) => match plant {
                Some(p) => (p.period_s(), p.dt_s()),
                None => return Ok(()), // the run ended: nothing changes
            },
            None => return Err("fmi2DoStep before fmi2ExitInitializationMode".into()),
        };
        match self.step_size {
            Some(size) if (size - h).abs() > 1e-12 * size => {
                return Err(format!(
                    "communication step {h} s: this FMU takes a fixed step, {size} s (the first fmi2DoStep's)"
                ));
            }
            Some(_) => {}
            None => {
                if whole(period, h).is_none() || whole(h, dt).is_none() {
                    return Err(format!(
                        "communication step {h} s: must divide the control period {period} s and be a whole multiple of the plant step {dt} s"
                    ));
                }
                self.step_size = Some(h);
            }
        }
        let per_period = whole(period, h).unwrap_or(1);
        let plant_steps = whole(h, dt).unwrap_or(1);
        let k = self.steps;
        self.steps += 1;
        match self.part {
            Part::Controller => {
                if k.is_multiple_of(per_period) {
                    // The plant's clock at this period: its step count · dt.
                    let time = (k * plant_steps) as f64 * dt;
                    self.control(time)?;
                }
                Ok(())
            }
            Part::Car => self.car_step(plant_steps),
        }
    }

    /// The controller's update at `time` \[s\] on its inputs.
    fn control(&mut self, time: f64) -> Fallible {
        let Some(Run::Controller { scenario, .. }) = &self.run else {
            return Err("no controller".into());
        };
        let n = scenario.vehicle().axles();
        let mut input = CarInput::<f64> {
            time_s: time,
            ..Default::default()
        };
        for i in 0..n {
            input.wheel_speeds_rad_s[i] = self.real(Signal::WheelSpeed(i));
            input.applied_torques_n_m[i] = self
                .flag(Signal::AppliedTorqueValid(i))
                .then(|| self.real(Signal::AppliedTorque(i)));
        }
        let opt = |valid: Signal, value: Signal| self.flag(valid).then(|| self.real(value));
        input.acceleration_m_s2 = opt(Signal::AccelerometerValid, Signal::Accelerometer);
        input.ground_speed_m_s = opt(Signal::GroundSpeedValid, Signal::GroundSpeed);
        input.vehicle_speed_m_s = opt(Signal::VehicleSpeedValid, Signal::VehicleSpeed);
        input.curve_resistance_n = self.real(Signal::CurveResistance);
        let value = self.real(Signal::DemandValue);
        input.demand = match self.int(Signal::DemandKind) {
            0 => BrakeDemand::Released,
            1 => BrakeDemand::Maximum,
            2 => BrakeDemand::AxleTorque(value),
            3 => BrakeDemand::Force(value),
            4 => BrakeDemand::Deceleration(value),
            k => {
                return Err(format!(
                    "demand_kind = {k}: must be 0 to 4 (see its description)"
                ));
            }
        };
        let Some(Run::Controller { car, .. }) = &mut self.run else {
            return Err("no controller".into());
        };
        let out = car.update(&input);
        let reply = OutsideReply::from_car_output(&out);
        for i in 0..n {
            self.put_real(Signal::TorqueCommand(i), reply.torque_commands_n_m[i]);
            self.put_real(Signal::DemandTorque(i), reply.demand_torques_n_m[i]);
            let a = reply.axles[i];
            self.put_real(Signal::Reference(i), a.reference_m_s.unwrap_or(0.0));
            self.put_flag(Signal::Fallback(i), a.fallback.unwrap_or(false));
            let e = a.estimate.unwrap_or_default();
            self.put_flag(Signal::EstimationPeriod(i), e.estimation_period);
            self.put_real(Signal::Optimum(i), e.optimum_m_s);
            self.put_real(Signal::PeakMu(i), e.peak_mu);
            for (k, p) in e.parameters.into_iter().enumerate() {
                self.put_real(Signal::Parameter(i, k), p);
            }
            self.put_flag(Signal::RlsRan(i), e.rejected_samples.is_some());
            if let Some(r) = e.rejected_samples {
                self.put_int(Signal::Rejected(i), i32::try_from(r).unwrap_or(i32::MAX));
            }
        }
        self.put_real(Signal::SpeedEstimate, out.speed_m_s);
        self.put_real(Signal::SpeedBound, out.speed_bound_m_s.unwrap_or(0.0));
        self.put_flag(Signal::SpeedBoundValid, out.speed_bound_m_s.is_some());
        let h = out.health;
        self.put_int(Signal::TachoFaults, i32::from(h.tacho_faults));
        self.put_int(Signal::FallbackBits, i32::from(h.fallback));
        self.put_int(Signal::FailsafeBits, i32::from(h.failsafe));
        self.put_int(Signal::CutOutBits, i32::from(h.cut_out));
        self.put_int(Signal::SpeedHealth, i32::from(h.speed));
        Ok(())
    }

    /// The reply the car's inputs give (what its parameters say the
    /// controller reports).
    fn reply(&self, n: usize) -> Fallible<OutsideReply> {
        let mut r = OutsideReply::commands([0.0; MAX_AXLES], [0.0; MAX_AXLES]);
        let (speed, reference, fallback, estimate) = (
            self.flag(Signal::ReportsSpeed),
            self.flag(Signal::ReportsReference),
            self.flag(Signal::ReportsFallback),
            self.flag(Signal::ReportsEstimate),
        );
        if speed {
            r.speed_m_s = Some(self.real(Signal::SpeedEstimate));
            r.speed_bound_m_s = self
                .flag(Signal::SpeedBoundValid)
                .then(|| self.real(Signal::SpeedBound));
        }
        for i in 0..n {
            r.torque_commands_n_m[i] = self.real(Signal::TorqueCommand(i));
            r.demand_torques_n_m[i] = self.real(Signal::DemandTorque(i));
            let mut a = AxleReport::default();
            if reference {
                a.reference_m_s = Some(self.real(Signal::Reference(i)));
            }
            if fallback {
                a.fallback = Some(self.flag(Signal::Fallback(i)));
            }
            if estimate {
                let rejected = self.int(Signal::Rejected(i));
                let rejected = u64::try_from(rejected).map_err(|_| {
                    format!("rejected_samples[{}] = {rejected}: must be >= 0", i + 1)
                })?;
                a.estimate = Some(EstimateReport {
                    estimation_period: self.flag(Signal::EstimationPeriod(i)),
                    optimum_m_s: self.real(Signal::Optimum(i)),
                    peak_mu: self.real(Signal::PeakMu(i)),
                    parameters: [0, 1, 2, 3].map(|k| self.real(Signal::Parameter(i, k))),
                    rejected_samples: self.flag(Signal::RlsRan(i)).then_some(rejected),
                });
            }
            r.axles[i] = a;
        }
        Ok(r)
    }

    /// The car over one communication step of `plant_steps` plant steps:
    /// the control period starting now takes the inputs, then the plant
    /// steps; at the next period's start the sensors are read.
    fn car_step(&mut self, plant_steps: u64) -> Fallible {
        let n = match &self.run {
            Some(Run::Car { plant: Some(p), .. }) => p.axles(),
            _ => return Ok(()),
        };
        let reply = self.reply(n)?;
        let Some(Run::Car {
            plant: slot,
            actuated_at,
            result,
        }) = &mut self.run
        else {
            return Ok(());
        };
        let Some(plant) = slot.as_mut() else {
            return Ok(());
        };
        for _ in 0..plant_steps {
            if plant.at_control_period() && *actuated_at != Some(plant.steps()) {
                let _ = plant.sense();
                plant
                    .actuate(Reply::Outside(&reply), &mut NullRecorder)
                    .map_err(|e| e.to_string())?;
                *actuated_at = Some(plant.steps());
                if plant.stopped().is_some() {
                    break;
                }
            }
            plant.step().map_err(|e| e.to_string())?;
        }
        let ended = plant.stopped().is_some();
        if ended {
            if let Some(plant) = slot.take() {
                *result = Some(Box::new(plant.finish()));
            }
            self.publish_car(false);
            return self.write_result();
        }
        self.publish_car(true);
        Ok(())
    }

    /// The car's outputs now (with the sensors read when a control period
    /// starts and `sense`).
    fn publish_car(&mut self, sense: bool) {
        let Some(Run::Car {
            plant: Some(plant), ..
        }) = &mut self.run
        else {
            self.put_flag(Signal::Stopped, true);
            return;
        };
        let n = plant.axles();
        let input = (sense && plant.at_control_period()).then(|| plant.sense());
        let truth = *plant.truth();
        let mut per_axle = [(0.0, 0.0, 0.0, 0.0); MAX_AXLES];
        for (i, a) in per_axle.iter_mut().enumerate().take(n) {
            *a = (
                truth.wheel_speeds[i],
                plant.true_slip_m_s(i),
                plant.applied_torque_n_m(i),
                plant.cylinder_pressure_pa(i),
            );
        }
        let stopped = plant.stopped().is_some();
        if let Some(input) = input {
            for i in 0..n {
                self.put_real(Signal::WheelSpeed(i), input.wheel_speeds_rad_s[i]);
                let t = input.applied_torques_n_m[i];
                self.put_flag(Signal::AppliedTorqueValid(i), t.is_some());
                self.put_real(Signal::AppliedTorque(i), t.unwrap_or(0.0));
            }
            let mut opt = |valid, value, v: Option<f64>| {
                self.put_flag(valid, v.is_some());
                self.put_real(value, v.unwrap_or(0.0));
            };
            opt(
                Signal::AccelerometerValid,
                Signal::Accelerometer,
                input.acceleration_m_s2,
            );
            opt(
                Signal::GroundSpeedValid,
                Signal::GroundSpeed,
                input.ground_speed_m_s,
            );
            opt(
                Signal::VehicleSpeedValid,
                Signal::VehicleSpeed,
                input.vehicle_speed_m_s,
            );
            self.put_real(Signal::CurveResistance, input.curve_resistance_n);
            let (kind, value) = match input.demand {
                BrakeDemand::Released => (0, 0.0),
                BrakeDemand::Maximum => (1, 0.0),
                BrakeDemand::AxleTorque(v) => (2, v),
                BrakeDemand::Force(v) => (3, v),
                BrakeDemand::Deceleration(v) => (4, v),
                // A demand this FMU version cannot encode: the controller
                // FMU refuses -1 with an error naming demand_kind.
                _ => (-1, 0.0),
            };
            self.put_int(Signal::DemandKind, kind);
            self.put_real(Signal::DemandValue, value);
        }
        self.put_real(Signal::TrueSpeed, truth.speed);
        self.put_real(Signal::Position, truth.position);
        for (i, (w, s, t, p)) in per_axle.into_iter().enumerate().take(n) {
            self.put_real(Signal::TrueWheelSpeed(i), w);
            self.put_real(Signal::TrueSlip(i), s);
            self.put_real(Signal::TrueAppliedTorque(i), t);
            self.put_real(Signal::CylinderPressure(i), p);
        }
        self.put_flag(Signal::Stopped, stopped);
    }

    /// The run's result as JSON into `results_path` (when set).
    fn write_result(&mut self) -> Fallible {
        let Some(Run::Car {
            result: Some(result),
            ..
        }) = &self.run
        else {
            return Ok(());
        };
        let path = self
            .index
            .get(&Signal::ResultsPath)
            .map(|&i| self.strings[i].clone())
            .unwrap_or_default();
        if path.is_empty() {
            return Ok(());
        }
        let json = serde_json::to_string_pretty(result)
            .map_err(|e| format!("cannot encode the result: {e}"))?;
        std::fs::write(&path, json + "\n").map_err(|e| format!("{path}: {e}"))
    }

    /// fmi2Terminate: a car whose run did not end yet ends it here (its
    /// result at the last control period actuated).
    pub(crate) fn terminate(&mut self) -> Fallible {
        if let Some(Run::Car { plant, result, .. }) = &mut self.run
            && let Some(p) = plant.take()
        {
            *result = Some(Box::new(p.finish()));
            return self.write_result();
        }
        Ok(())
    }
}

/// The car unit of `config`, built on a thread of its own with a stack
/// that holds it (≈ 0.3 MB per axle slot, more than an importer's thread
/// may have) and handed back boxed.
fn new_car(config: antislip_car::CarConfig<f64>) -> Fallible<Box<CarUnit<f64>>> {
    std::thread::Builder::new()
        .name("antislip-fmu-init".into())
        .stack_size(64 << 20)
        .spawn(move || CarUnit::new(config).map(Box::new))
        .map_err(|e| format!("cannot start a thread to build the car unit: {e}"))?
        .join()
        .map_err(|_| "building the car unit failed (a panic, caught)".to_owned())?
        .map_err(|e| format!("the scenario's brake control: {e}"))
}

/// The scenario `text` with `overrides` then `extra`.
fn build(
    text: &str,
    overrides: &[(String, String)],
    extra: &[(String, String)],
) -> Fallible<Scenario> {
    let all = overrides
        .iter()
        .chain(extra)
        .map(|(k, v)| Override::from_key_value(k, v, format!("{k}={v}")))
        .collect::<Result<Vec<_>, _>>()?;
    Scenario::from_toml_with_overrides(text, &format!("resources/{SCENARIO_FILE}"), &all)
        .map_err(|e| e.to_string())
}
