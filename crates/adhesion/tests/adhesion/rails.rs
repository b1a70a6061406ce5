//! The calibrated rails against the numbers their sources give (as cited
//! in the reviews named in `MeasuredRail`'s documentation).

use antislip_adhesion::{AdhesionCurve, MeasuredRail, Polach, Preset};

fn kmh(v: f64) -> f64 {
    v / 3.6
}

fn model(rail: MeasuredRail) -> Polach<f64> {
    rail.model().expect("every calibrated set is valid")
}

fn peak_at(rail: MeasuredRail, speed_m_s: f64) -> f64 {
    model(rail).at_speed(speed_m_s).peak().mu
}

#[test]
fn every_rail_peaks_at_its_cited_value_at_its_fitting_speed() {
    for rail in MeasuredRail::ALL {
        let (target, speed) = rail.target();
        let peak = peak_at(rail, speed);
        assert!(
            (peak - target).abs() < 0.01 * target,
            "{rail}: peak {peak:.4} at {:.0} km/h, cited {target}",
            speed * 3.6
        );
    }
}

#[test]
fn every_peak_falls_with_speed_and_stays_near_its_level() {
    for rail in MeasuredRail::ALL {
        let peaks: Vec<f64> = [10.0, 20.0, 50.0, 80.0, 100.0]
            .iter()
            .map(|&v| peak_at(rail, kmh(v)))
            .collect();
        assert!(peaks.windows(2).all(|w| w[1] < w[0]), "{rail}: {peaks:?}");
        let (target, _) = rail.target();
        if !matches!(rail, MeasuredRail::Wet | MeasuredRail::Damp) {
            // a few per cent between 10 and 100 km/h
            assert!(
                peaks[0] < 1.12 * target && peaks[4] > 0.9 * target,
                "{rail}: {peaks:?}"
            );
        }
    }
}

#[test]
fn wet_falls_from_0_20_to_the_roller_rig_range_at_100_kmh() {
    let low = peak_at(MeasuredRail::Wet, kmh(20.0));
    let high = peak_at(MeasuredRail::Wet, kmh(100.0));
    assert!((low - 0.20).abs() < 0.002, "{low}");
    // Zhang et al. 2002: 0.10–0.16 at 100 km/h
    assert!((0.10..=0.16).contains(&high), "{high}");
    assert!(high < 0.7 * low, "falls by 30 % or more: {low} -> {high}");
}

#[test]
fn damp_peaks_near_wet_and_collapses_to_0_06_at_high_creep() {
    let v = kmh(20.0);
    let damp = model(MeasuredRail::Damp).at_speed(v);
    let wet = peak_at(MeasuredRail::Wet, v);
    assert!(
        (damp.peak().mu - wet).abs() < 0.05 * wet,
        "{} vs {wet}",
        damp.peak().mu
    );
    for creep in [0.6, 0.75, 0.9] {
        let mu = damp.mu(creep * v);
        assert!((mu - 0.06).abs() < 0.004, "{creep}: {mu}");
    }
    // and wet keeps far more at the same creep (no collapse)
    let wet_curve = model(MeasuredRail::Wet).at_speed(v);
    assert!(wet_curve.mu(0.75 * v) > 1.5 * damp.mu(0.75 * v));
}

#[test]
fn the_uk_classes_stay_inside_their_bands_from_10_to_100_kmh() {
    for (rail, lo, hi) in [
        (MeasuredRail::UkMediumLow, 0.10, 0.15),
        (MeasuredRail::UkLow, 0.05, 0.10),
        (MeasuredRail::UkExceptionallyLow, 0.02, 0.05),
        (MeasuredRail::LeavesWet, 0.03, 0.04),
    ] {
        for v in [10.0, 30.0, 50.0, 80.0, 100.0] {
            let p = peak_at(rail, kmh(v));
            assert!((lo..=hi).contains(&p), "{rail} at {v} km/h: {p}");
        }
    }
}

#[test]
fn names_round_trip_and_do_not_clash_with_the_paper_presets() {
    for rail in MeasuredRail::ALL {
        assert_eq!(MeasuredRail::from_name(rail.name()), Some(rail));
        assert!(Preset::from_name(rail.name()).is_none());
        // a sliding floor: a locked wheel keeps μ0·A
        let c = model(rail).at_speed(kmh(50.0));
        let p = rail.params();
        assert!(
            (c.mu(1e6) - p.mu0 * p.ratio_infinite).abs() < 1e-3 * p.mu0,
            "{rail}"
        );
        assert_eq!(c.mu(-0.3), -c.mu(0.3));
    }
    assert!(MeasuredRail::from_name("dry").is_none());
    // the paper's Table 1 presets are untouched
    assert_eq!(Preset::Dry.params().to_array(), [1.0, 1.0, 0.54, 1.2]);
    assert_eq!(Preset::Wet.params().to_array(), [0.29, 0.29, 0.54, 1.2]);
    assert_eq!(Preset::Ice.params().to_array(), [0.1, 0.1, 0.54, 1.2]);
}

#[test]
fn f32_follows_f64() {
    for rail in MeasuredRail::ALL {
        let c64 = model(rail).at_speed(kmh(50.0));
        let c32 = rail
            .model::<f32>()
            .expect("valid")
            .at_speed((50.0 / 3.6) as f32);
        for i in 1..100 {
            let v = f64::from(i) * 0.05;
            assert!(
                (f64::from(c32.mu(v as f32)) - c64.mu(v)).abs() < 1e-5,
                "{rail} {v}"
            );
        }
    }
}
