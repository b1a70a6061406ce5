//! A TOML table fills the configurations (feature `serde`); outputs
//! serialise for the logs.

use antislip_pneumatic::{
    BrakeCylinderConfig, ModulatorInput, ModulatorOutput, PressureSource, ValveModulator,
    ValveModulatorConfig, ValveState,
};

#[derive(Debug, serde::Deserialize, serde::Serialize)]
struct File {
    valves: ValveModulatorConfig<f64>,
}

#[test]
fn a_partial_table_keeps_the_defaults() {
    let file: File = toml::from_str(
        r#"
        [valves]
        band_n_m = 350.0
        failsafe_time_s = inf
        pressure_source = "model"
        [valves.cylinder]
        vent_time_constant_s = 0.08
        return_spring_pressure_pa = 30000.0
        "#,
    )
    .unwrap();
    let c = file.valves;
    let d = ValveModulatorConfig::<f64>::default();
    assert_eq!(c.band_n_m, 350.0);
    assert_eq!(c.failsafe_time_s, f64::INFINITY);
    assert_eq!(c.pressure_source, PressureSource::Model);
    assert_eq!(c.cylinder.vent_time_constant_s, 0.08);
    assert_eq!(c.cylinder.return_spring_pressure_pa, 30_000.0);
    assert_eq!(c.period_s, d.period_s);
    assert_eq!(c.minimum_dwell_s, d.minimum_dwell_s);
    assert_eq!(
        c.cylinder.fill_time_constant_s,
        d.cylinder.fill_time_constant_s
    );
    assert_eq!(c.cylinder.rigging_gain_n_m_per_pa, 0.05);
    assert!(c.validate().is_ok());
}

#[test]
fn unknown_keys_and_names_are_refused() {
    let err = toml::from_str::<File>("[valves]\nband = 3.0\n").unwrap_err();
    assert!(err.to_string().contains("band"), "{err}");
    let err = toml::from_str::<File>("[valves.cylinder]\nfill_time_constant = 0.3\n").unwrap_err();
    assert!(err.to_string().contains("fill_time_constant"), "{err}");
    assert!(toml::from_str::<File>("[valves]\npressure_source = \"guess\"\n").is_err());
    let ok: File = toml::from_str("[valves]\npressure_source = \"transducer\"\n").unwrap();
    assert_eq!(ok.valves.pressure_source, PressureSource::Transducer);
}

#[test]
fn configs_round_trip_and_outputs_serialise() {
    let c = ValveModulatorConfig::<f64> {
        pressure_source: PressureSource::Model,
        minimum_dwell_s: 0.02,
        ..Default::default()
    };
    let text = toml::to_string(&File { valves: c }).unwrap();
    assert!(text.contains("fill_time_constant_s"), "{text}");
    assert!(text.contains("rigging_gain_n_m_per_pa"), "{text}");
    assert!(text.contains("pressure_source = \"model\""), "{text}");
    let back: File = toml::from_str(&text).unwrap();
    assert_eq!(back.valves, c);

    let cyl = BrakeCylinderConfig::<f32>::default();
    let text = toml::to_string(&cyl).unwrap();
    let back: BrakeCylinderConfig<f32> = toml::from_str(&text).unwrap();
    assert_eq!(back, cyl);

    let mut m = ValveModulator::new(c).unwrap();
    let out: ModulatorOutput<f64> = m.update(&ModulatorInput {
        torque_command_n_m: 0.0,
        demand_pressure_pa: 380_000.0,
        cylinder_pressure_pa: 0.0,
    });
    assert_eq!(out.valve, ValveState::Vent);
    // (`fault = None` is left out: TOML has no null)
    let text = toml::to_string(&out).unwrap();
    assert!(text.contains("valve = \"vent\""), "{text}");
    assert!(text.contains("cause = \"full-release\""), "{text}");
    assert!(text.contains("vented_air_nl"), "{text}");
    let back: ModulatorOutput<f64> = toml::from_str(&text).unwrap();
    assert_eq!(back, out);
}
