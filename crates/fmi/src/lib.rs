//! FMI 2.0 co-simulation FMUs of antislip (issue 22): the **controller**
//! part (the car's brake control, [`antislip_car::CarUnit`], fed what the
//! car's sensors read) and the **car** part (the simulated car without its
//! brake control, [`antislip_sim::CarPlant`]: vehicle, rail, sensors with
//! their faults, actuation, the log's metrics).
//!
//! One shared library serves both parts: `antislip fmu` writes it into the
//! FMU as `binaries/linux64/<modelIdentifier>.so` beside
//! `resources/scenario.toml` (the bundled scenario) and
//! `resources/antislip-fmu.toml` ([`FmuConfig`]: the part, the GUID, the
//! scenario's `--set` overrides). This module describes the variables
//! ([`variables`]) and writes `modelDescription.xml`
//! ([`model_description`]); `ffi` implements the fmi2 C functions. See
//! `docs/fmi.md` for importing them.
#![deny(unsafe_code)]

mod ffi;
mod instance;

use std::fmt::Write as _;

use serde::{Deserialize, Serialize};

/// Which half of the loop an FMU is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Part {
    /// The car's brake control: sensor readings in, torque commands out.
    Controller,
    /// The simulated car: torque commands in, sensor readings and truth out.
    Car,
}

impl Part {
    /// The FMU's modelIdentifier (the shared library's file stem).
    pub fn model_identifier(self) -> &'static str {
        match self {
            Part::Controller => "antislip_controller",
            Part::Car => "antislip_car",
        }
    }

    /// `"controller"` or `"car"`.
    pub fn name(self) -> &'static str {
        match self {
            Part::Controller => "controller",
            Part::Car => "car",
        }
    }
}

/// `resources/antislip-fmu.toml`: what the shared library reads at
/// `fmi2Instantiate`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FmuConfig {
    /// The part this FMU is.
    pub part: Part,
    /// The GUID of its modelDescription.xml (checked at instantiation).
    pub guid: String,
    /// The scenario's overrides (dotted key, TOML value), applied to
    /// `resources/scenario.toml` in order, as `antislip run --set` does.
    #[serde(default)]
    pub overrides: Vec<(String, String)>,
}

/// The name of [`FmuConfig`]'s file in `resources/`.
pub const CONFIG_FILE: &str = "antislip-fmu.toml";
/// The name of the bundled scenario in `resources/`.
pub const SCENARIO_FILE: &str = "scenario.toml";

/// An FMI 2.0 base type.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Type {
    /// fmi2Real (f64).
    Real,
    /// fmi2Integer (i32).
    Integer,
    /// fmi2Boolean (C int, 0 or 1).
    Boolean,
    /// fmi2String (UTF-8).
    String,
}

/// An FMI 2.0 causality.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Causality {
    /// Set by the importer before initialisation (`fixed`).
    Parameter,
    /// Set by the importer at communication points.
    Input,
    /// Read by the importer.
    Output,
}

/// What a variable means inside the FMU (per axle: the axle, 0 = leading).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[allow(missing_docs)] // each documented by its `description`
pub enum Signal {
    // Sensor side: the car's outputs, the controller's inputs.
    WheelSpeed(usize),
    Accelerometer,
    AccelerometerValid,
    GroundSpeed,
    GroundSpeedValid,
    VehicleSpeed,
    VehicleSpeedValid,
    DemandKind,
    DemandValue,
    CurveResistance,
    AppliedTorque(usize),
    AppliedTorqueValid(usize),
    // Command side: the controller's outputs, the car's inputs.
    TorqueCommand(usize),
    DemandTorque(usize),
    SpeedEstimate,
    SpeedBound,
    SpeedBoundValid,
    Reference(usize),
    Fallback(usize),
    EstimationPeriod(usize),
    Optimum(usize),
    PeakMu(usize),
    Parameter(usize, usize),
    RlsRan(usize),
    Rejected(usize),
    TachoFaults,
    FallbackBits,
    FailsafeBits,
    CutOutBits,
    SpeedHealth,
    // The car's parameters and truth.
    ReportsSpeed,
    ReportsReference,
    ReportsFallback,
    ReportsEstimate,
    InitialSpeed,
    Seed,
    ResultsPath,
    TrueSpeed,
    Position,
    TrueWheelSpeed(usize),
    TrueSlip(usize),
    TrueAppliedTorque(usize),
    CylinderPressure(usize),
    Stopped,
}

/// One ScalarVariable of a modelDescription.
#[derive(Debug, Clone, PartialEq)]
pub struct Variable {
    /// Its name (structured: `name[i]` for axle i, 1-based).
    pub name: String,
    /// Its valueReference (unique over the FMU).
    pub value_reference: u32,
    /// Its type.
    pub kind: Type,
    /// Its causality.
    pub causality: Causality,
    /// Its unit (declared in UnitDefinitions), if it has one.
    pub unit: Option<&'static str>,
    /// Its description.
    pub description: String,
    /// Its start value as written in the XML (inputs and parameters).
    pub start: Option<String>,
    /// What it means.
    pub signal: Signal,
}

/// The units the variables use, with their SI base-unit exponents
/// (kg, m, s, rad).
const UNITS: [(&str, [i32; 4]); 8] = [
    ("rad/s", [0, 0, -1, 1]),
    ("m/s", [0, 1, -1, 0]),
    ("m/s2", [0, 1, -2, 0]),
    ("m", [0, 1, 0, 0]),
    ("N", [1, 1, -2, 0]),
    ("N.m", [1, 2, -2, 0]),
    ("Pa", [1, -1, -2, 0]),
    ("s/m", [0, -1, 1, 0]),
];

struct Table {
    vars: Vec<Variable>,
}

impl Table {
    #[allow(clippy::too_many_arguments)]
    fn add(
        &mut self,
        name: &str,
        kind: Type,
        causality: Causality,
        unit: Option<&'static str>,
        description: &str,
        start: Option<&str>,
        signal: Signal,
    ) {
        let value_reference = self.vars.len() as u32;
        self.vars.push(Variable {
            name: name.to_owned(),
            value_reference,
            kind,
            causality,
            unit,
            description: description.to_owned(),
            start: start.map(str::to_owned),
            signal,
        });
    }

    #[allow(clippy::too_many_arguments)]
    fn per_axle(
        &mut self,
        n: usize,
        name: &str,
        kind: Type,
        causality: Causality,
        unit: Option<&'static str>,
        description: &str,
        signal: fn(usize) -> Signal,
    ) {
        for i in 0..n {
            let start = (causality == Causality::Input).then(|| start_of(kind));
            self.add(
                &format!("{name}[{}]", i + 1),
                kind,
                causality,
                unit,
                &format!("{description} (axle {}, 1 = leading)", i + 1),
                start,
                signal(i),
            );
        }
    }
}

fn start_of(kind: Type) -> &'static str {
    match kind {
        Type::Real | Type::Integer => "0",
        Type::Boolean => "false",
        Type::String => "",
    }
}

/// The sensor side (`causality`: output of the car, input of the
/// controller).
fn sensor_side(t: &mut Table, n: usize, c: Causality) {
    use Causality::Input;
    let s = |k: Type| (c == Input).then(|| start_of(k));
    t.per_axle(
        n,
        "wheel_speed_rad_s",
        Type::Real,
        c,
        Some("rad/s"),
        "Tacho reading: the wheelset's angular speed, with the scenario's faults and noise",
        Signal::WheelSpeed,
    );
    t.add(
        "accelerometer_m_s2",
        Type::Real,
        c,
        Some("m/s2"),
        "Longitudinal accelerometer, positive forwards (read when accelerometer_valid)",
        s(Type::Real),
        Signal::Accelerometer,
    );
    t.add(
        "accelerometer_valid",
        Type::Boolean,
        c,
        None,
        "An accelerometer is fitted and reads",
        s(Type::Boolean),
        Signal::AccelerometerValid,
    );
    t.add(
        "ground_speed_m_s",
        Type::Real,
        c,
        Some("m/s"),
        "Ground-speed sensor (radar, GNSS; read when ground_speed_valid)",
        s(Type::Real),
        Signal::GroundSpeed,
    );
    t.add(
        "ground_speed_valid",
        Type::Boolean,
        c,
        None,
        "A ground-speed sensor is fitted and reads",
        s(Type::Boolean),
        Signal::GroundSpeedValid,
    );
    t.add(
        "vehicle_speed_m_s",
        Type::Real,
        c,
        Some("m/s"),
        "Measured vehicle speed, read only by a car without a reference-speed estimator",
        s(Type::Real),
        Signal::VehicleSpeed,
    );
    t.add(
        "vehicle_speed_valid",
        Type::Boolean,
        c,
        None,
        "vehicle_speed_m_s reads",
        s(Type::Boolean),
        Signal::VehicleSpeedValid,
    );
    t.add("demand_kind", Type::Integer, c, None,
        "Brake demand: 0 released, 1 maximum, 2 axle torque [N.m], 3 car force [N], 4 deceleration [m/s2] (demand_value)", s(Type::Integer), Signal::DemandKind);
    t.add(
        "demand_value",
        Type::Real,
        c,
        None,
        "The demand's value, in the unit its demand_kind names",
        s(Type::Real),
        Signal::DemandValue,
    );
    t.add(
        "curve_resistance_n",
        Type::Real,
        c,
        Some("N"),
        "Curve resistance W the brake control is told (a line map)",
        s(Type::Real),
        Signal::CurveResistance,
    );
    t.per_axle(
        n,
        "applied_torque_n_m",
        Type::Real,
        c,
        Some("N.m"),
        "Measured brake torque (read when applied_torque_valid)",
        Signal::AppliedTorque,
    );
    t.per_axle(
        n,
        "applied_torque_valid",
        Type::Boolean,
        c,
        None,
        "The brake torque is measured (from the cylinder pressure)",
        Signal::AppliedTorqueValid,
    );
}

/// The command side (`causality`: output of the controller, input of the
/// car).
fn command_side(t: &mut Table, n: usize, c: Causality) {
    use Causality::Input;
    let s = |k: Type| (c == Input).then(|| start_of(k));
    t.per_axle(
        n,
        "torque_command_n_m",
        Type::Real,
        c,
        Some("N.m"),
        "Brake torque command, in [0, T_max]",
        Signal::TorqueCommand,
    );
    t.per_axle(
        n,
        "demand_torque_n_m",
        Type::Real,
        c,
        Some("N.m"),
        "What the demand asks of the axle (the distributor follows it)",
        Signal::DemandTorque,
    );
    t.add(
        "speed_estimate_m_s",
        Type::Real,
        c,
        Some("m/s"),
        "Vehicle speed the units were given (the reference-speed estimate)",
        s(Type::Real),
        Signal::SpeedEstimate,
    );
    t.add(
        "speed_bound_m_s",
        Type::Real,
        c,
        Some("m/s"),
        "Upper bound of the vehicle speed (read when speed_bound_valid)",
        s(Type::Real),
        Signal::SpeedBound,
    );
    t.add(
        "speed_bound_valid",
        Type::Boolean,
        c,
        None,
        "The car has a reference-speed estimator giving a bound",
        s(Type::Boolean),
        Signal::SpeedBoundValid,
    );
    t.per_axle(
        n,
        "reference_slip_m_s",
        Type::Real,
        c,
        Some("m/s"),
        "Slip-velocity reference the law tracked (after its low-speed limit)",
        Signal::Reference,
    );
    t.per_axle(
        n,
        "fallback",
        Type::Boolean,
        c,
        None,
        "The controller fell back to a safe torque this period",
        Signal::Fallback,
    );
    t.per_axle(
        n,
        "estimation_period",
        Type::Boolean,
        c,
        None,
        "This period was an estimation period",
        Signal::EstimationPeriod,
    );
    t.per_axle(
        n,
        "optimum_slip_m_s",
        Type::Real,
        c,
        Some("m/s"),
        "Estimated optimal slip velocity",
        Signal::Optimum,
    );
    t.per_axle(
        n,
        "peak_mu",
        Type::Real,
        c,
        None,
        "Estimated peak adhesion coefficient [-]",
        Signal::PeakMu,
    );
    let names = [
        ("c1", None),
        ("c2", None),
        ("a_s_per_m", Some("s/m")),
        ("b_s_per_m", Some("s/m")),
    ];
    for (k, (name, unit)) in names.into_iter().enumerate() {
        for i in 0..n {
            t.add(
                &format!("{name}[{}]", i + 1),
                Type::Real,
                c,
                unit,
                &format!(
                    "Estimated double-exponential curve parameter {name} (eq. (4); axle {})",
                    i + 1
                ),
                s(Type::Real),
                Signal::Parameter(i, k),
            );
        }
    }
    t.per_axle(
        n,
        "rls_ran",
        Type::Boolean,
        c,
        None,
        "The estimator's RLS ran this period (rejected_samples is new)",
        Signal::RlsRan,
    );
    t.per_axle(
        n,
        "rejected_samples",
        Type::Integer,
        c,
        None,
        "Estimator samples rejected so far",
        Signal::Rejected,
    );
    t.add(
        "tacho_faults",
        Type::Integer,
        c,
        None,
        "Bit i: axle i's tacho is found faulty",
        s(Type::Integer),
        Signal::TachoFaults,
    );
    if c == Causality::Output {
        t.add(
            "fallback_bits",
            Type::Integer,
            c,
            None,
            "Bit i: axle i's controller fell back",
            None,
            Signal::FallbackBits,
        );
        t.add(
            "failsafe_bits",
            Type::Integer,
            c,
            None,
            "Bit i: axle i's supervisor is in fail-safe",
            None,
            Signal::FailsafeBits,
        );
        t.add(
            "cut_out_bits",
            Type::Integer,
            c,
            None,
            "Bit i: axle i's anti-slip control is cut out (low speed)",
            None,
            Signal::CutOutBits,
        );
        t.add(
            "speed_health",
            Type::Integer,
            c,
            None,
            "The reference-speed estimator's health bits",
            None,
            Signal::SpeedHealth,
        );
    }
}

/// Every variable of `part` for a car of `n` axles, in modelDescription
/// order (valueReference = position).
pub fn variables(part: Part, n: usize) -> Vec<Variable> {
    let mut t = Table { vars: Vec::new() };
    match part {
        Part::Controller => {
            sensor_side(&mut t, n, Causality::Input);
            command_side(&mut t, n, Causality::Output);
        }
        Part::Car => {
            use Causality::{Output, Parameter};
            for (name, signal, what) in [
                ("reports_speed", Signal::ReportsSpeed, "speed_estimate_m_s"),
                (
                    "reports_reference",
                    Signal::ReportsReference,
                    "reference_slip_m_s[i]",
                ),
                ("reports_fallback", Signal::ReportsFallback, "fallback[i]"),
                (
                    "reports_estimate",
                    Signal::ReportsEstimate,
                    "estimation_period, optimum_slip_m_s, peak_mu, c1..b_s_per_m, rls_ran, rejected_samples",
                ),
            ] {
                t.add(name, Type::Boolean, Parameter, None,
                    &format!("The connected controller reports {what}: the metrics that need it are computed (false: absent)"),
                    Some("false"), signal);
            }
            t.add(
                "initial_speed_m_s",
                Type::Real,
                Parameter,
                Some("m/s"),
                "Initial vehicle speed (the scenario's initial.speed_m_s)",
                Some("-1"),
                Signal::InitialSpeed,
            );
            t.add(
                "seed",
                Type::Integer,
                Parameter,
                None,
                "Seed of every random stream (-1: the scenario's)",
                Some("-1"),
                Signal::Seed,
            );
            t.add("results_path", Type::String, Parameter, None,
                "File the run's result (metrics, warnings, absent metrics) is written to as JSON when the run ends (empty: none)",
                Some(""), Signal::ResultsPath);
            command_side(&mut t, n, Causality::Input);
            sensor_side(&mut t, n, Output);
            t.add(
                "true_speed_m_s",
                Type::Real,
                Output,
                Some("m/s"),
                "True vehicle speed (truth, for plotting)",
                None,
                Signal::TrueSpeed,
            );
            t.add(
                "position_m",
                Type::Real,
                Output,
                Some("m"),
                "True position of the leading axle",
                None,
                Signal::Position,
            );
            t.per_axle(
                n,
                "true_wheel_speed_rad_s",
                Type::Real,
                Output,
                Some("rad/s"),
                "True wheelset angular speed",
                Signal::TrueWheelSpeed,
            );
            t.per_axle(
                n,
                "true_slip_m_s",
                Type::Real,
                Output,
                Some("m/s"),
                "True slip velocity v - r*omega",
                Signal::TrueSlip,
            );
            t.per_axle(
                n,
                "true_applied_torque_n_m",
                Type::Real,
                Output,
                Some("N.m"),
                "Brake torque on the wheelset (after the actuation)",
                Signal::TrueAppliedTorque,
            );
            t.per_axle(
                n,
                "cylinder_pressure_pa",
                Type::Real,
                Output,
                Some("Pa"),
                "Brake-cylinder gauge pressure (0 with ideal actuation)",
                Signal::CylinderPressure,
            );
            t.add(
                "stopped",
                Type::Boolean,
                Output,
                None,
                "The run has ended (standstill or the time limit): further steps change nothing",
                None,
                Signal::Stopped,
            );
        }
    }
    t.vars
}

/// A GUID for `part` of the scenario `text` with `overrides`: the same
/// inputs give the same GUID (64-bit FNV-1a, twice, as 32 hex digits).
pub fn guid(part: Part, text: &str, overrides: &[(String, String)]) -> String {
    let mut key = format!("{}\n{text}", part.name());
    for (k, v) in overrides {
        let _ = write!(key, "\n{k}={v}");
    }
    let fnv = |seed: u64| {
        key.bytes().fold(seed, |h, b| {
            (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
        })
    };
    let (a, b) = (fnv(0xcbf2_9ce4_8422_2325), fnv(0x6c62_272e_07bb_0142));
    format!(
        "{{{:08x}-{:04x}-{:04x}-{:04x}-{:012x}}}",
        a >> 32,
        (a >> 16) & 0xffff,
        a & 0xffff,
        b >> 48,
        b & 0xffff_ffff_ffff
    )
}

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// modelDescription.xml of `part` (FMI 2.0, co-simulation) for the
/// scenario `name` of `n` axles, its control period `period_s` \[s\] and
/// plant step `dt_s` \[s\] (the default experiment's step: one control
/// period's divisor, 1 ms where it divides), with `guid`.
pub fn model_description(
    part: Part,
    name: &str,
    n: usize,
    period_s: f64,
    dt_s: f64,
    duration_s: f64,
    guid: &str,
) -> String {
    let vars = variables(part, n);
    let mut x = String::new();
    let what = match part {
        Part::Controller => "the car's brake control (wheel-slide protection)",
        Part::Car => "the simulated car without its brake control",
    };
    let step = default_step(period_s, dt_s);
    let _ = writeln!(x, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
    let _ = writeln!(
        x,
        r#"<fmiModelDescription fmiVersion="2.0" modelName="{}" guid="{}" description="{}" generationTool="antislip {}" variableNamingConvention="structured" numberOfEventIndicators="0">"#,
        xml_escape(&format!("{name} ({})", part.name())),
        xml_escape(guid),
        xml_escape(&format!(
            "antislip {what}: scenario {name}, {n} axles, control period {period_s} s, plant step {dt_s} s; fixed communication step dividing the control period"
        )),
        env!("CARGO_PKG_VERSION"),
    );
    let _ = writeln!(
        x,
        r#"  <CoSimulation modelIdentifier="{}" needsExecutionTool="false" canHandleVariableCommunicationStepSize="false" canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="false" canSerializeFMUstate="false" providesDirectionalDerivative="false"/>"#,
        part.model_identifier()
    );
    let _ = writeln!(x, "  <UnitDefinitions>");
    for (unit, [kg, m, s, rad]) in UNITS {
        let mut base = String::new();
        for (k, e) in [("kg", kg), ("m", m), ("s", s), ("rad", rad)] {
            if e != 0 {
                let _ = write!(base, r#" {k}="{e}""#);
            }
        }
        let _ = writeln!(
            x,
            r#"    <Unit name="{}"><BaseUnit{base}/></Unit>"#,
            xml_escape(unit)
        );
    }
    let _ = writeln!(x, "  </UnitDefinitions>");
    let _ = writeln!(
        x,
        r#"  <DefaultExperiment startTime="0" stopTime="{duration_s}" stepSize="{step}"/>"#
    );
    let _ = writeln!(x, "  <ModelVariables>");
    for v in &vars {
        let (causality, variability, initial) = match v.causality {
            Causality::Parameter => ("parameter", "fixed", r#" initial="exact""#),
            Causality::Input => ("input", "discrete", ""),
            Causality::Output => ("output", "discrete", ""),
        };
        let _ = writeln!(
            x,
            r#"    <ScalarVariable name="{}" valueReference="{}" description="{}" causality="{causality}" variability="{variability}"{initial}>"#,
            xml_escape(&v.name),
            v.value_reference,
            xml_escape(&v.description)
        );
        let element = match v.kind {
            Type::Real => "Real",
            Type::Integer => "Integer",
            Type::Boolean => "Boolean",
            Type::String => "String",
        };
        let mut attrs = String::new();
        if let Some(start) = &v.start {
            let _ = write!(attrs, r#" start="{}""#, xml_escape(start));
        }
        if let Some(unit) = v.unit {
            let _ = write!(attrs, r#" unit="{}""#, xml_escape(unit));
        }
        let _ = writeln!(x, "      <{element}{attrs}/>");
        let _ = writeln!(x, "    </ScalarVariable>");
    }
    let _ = writeln!(x, "  </ModelVariables>");
    let _ = writeln!(x, "  <ModelStructure>");
    let outputs: Vec<usize> = vars
        .iter()
        .enumerate()
        .filter(|(_, v)| v.causality == Causality::Output)
        .map(|(i, _)| i + 1)
        .collect();
    let _ = writeln!(x, "    <Outputs>");
    for i in &outputs {
        let _ = writeln!(x, r#"      <Unknown index="{i}"/>"#);
    }
    let _ = writeln!(x, "    </Outputs>");
    let _ = writeln!(x, "    <InitialUnknowns>");
    for i in &outputs {
        let _ = writeln!(x, r#"      <Unknown index="{i}"/>"#);
    }
    let _ = writeln!(x, "    </InitialUnknowns>");
    let _ = writeln!(x, "  </ModelStructure>");
    let _ = writeln!(x, "</fmiModelDescription>");
    x
}

/// The default experiment's communication step \[s\]: 1 ms when it is a
/// whole multiple of `dt_s` and divides `period_s`, else `dt_s`.
pub fn default_step(period_s: f64, dt_s: f64) -> f64 {
    let whole = |a: f64, b: f64| {
        let k = (a / b).round();
        k >= 1.0 && (a - k * b).abs() <= 1e-9 * a.abs().max(1e-12)
    };
    if whole(1e-3, dt_s) && whole(period_s, 1e-3) {
        1e-3
    } else {
        dt_s
    }
}

#[cfg(test)]
mod tests;
