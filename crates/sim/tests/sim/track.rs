//! Track: segments by time and position, transitions, curves.

use antislip_sim::Scenario;

fn scenario(track: &str) -> Scenario {
    let text = format!("[simulation]\nduration_s = 1.0\n[controller]\nkind = \"none\"\n{track}");
    Scenario::from_toml(&text, "track.toml").unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn segments_start_by_position_and_blend_with_their_length_constant() {
    let s = scenario(
        "[[track.surface]]\nstart_m = 0.0\npreset = \"dry\"\n[[track.surface]]\nstart_m = 10.0\npreset = \"wet\"\ntransition_m = 2.0\n",
    );
    let mut cursor = s.track().cursor();
    let weight = 8000.0 * 9.81;
    let before = s.track().state(&mut cursor, 0.0, 9.0, 136.0, weight);
    assert_eq!(before.segment, 0);
    assert_eq!(before.surface.previous, None);
    let after = s.track().state(&mut cursor, 0.1, 12.0, 136.0, weight);
    assert_eq!(after.segment, 1);
    // 2 m into a 2 m length constant: weight 1 − e^(−1).
    assert!((after.surface.weight - (1.0 - antislip_adhesion::Real::exp(-1.0_f64))).abs() < 1e-12);
    let dry = antislip_adhesion::Preset::Dry.curve::<f64>();
    let wet = antislip_adhesion::Preset::Wet.curve::<f64>();
    use antislip_adhesion::AdhesionCurve;
    let w = after.surface.weight;
    let expected = w * wet.mu(1.0) + (1.0 - w) * dry.mu(1.0);
    assert!((after.surface.mu(1.0, 10.0) - expected).abs() < 1e-15);
    // The blended peak lies between the two peaks.
    let peak = after.surface.peak(10.0);
    assert!(peak.mu < dry.peak().mu && peak.mu > wet.peak().mu);
}

#[test]
fn a_time_started_curve_acts_until_the_train_has_left_it() {
    let s = scenario(
        "[[track.surface]]\nstart_s = 0.0\npreset = \"dry\"\n[[track.curve]]\nstart_s = 0.5\nradius_m = 400.0\nlength_m = 100.0\n",
    );
    let mut cursor = s.track().cursor();
    let weight = 8000.0 * 9.81;
    assert_eq!(
        s.track()
            .state(&mut cursor, 0.4, 5.0, 136.0, weight)
            .curve_radius,
        None
    );
    // Entered at x = 10 m (where the train is at t = 0.5 s).
    let on = s.track().state(&mut cursor, 0.5, 10.0, 136.0, weight);
    assert_eq!(on.curve_radius, Some(400.0));
    // l_r = 100 m < l_t = 136 m: w = (600/400)·(100/136) N/kN.
    let expected = 600.0 / 400.0 * (100.0 / 136.0) * weight / 1000.0;
    assert!((on.curve_resistance - expected).abs() < 1e-12);
    // Still on it until x = 10 + 100 + 136.
    assert!(
        s.track()
            .state(&mut cursor, 1.0, 245.0, 136.0, weight)
            .curve_radius
            .is_some()
    );
    assert!(
        s.track()
            .state(&mut cursor, 1.1, 246.5, 136.0, weight)
            .curve_radius
            .is_none()
    );
}
