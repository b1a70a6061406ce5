"""A four-axle car (tests/data/metro.toml: the metro-4 geometry, axles 0,
2.5, 15 and 17.5 m behind the leading one, a Kalman reference-speed
estimator, dry rail turning wet 12 m down the track): the per-axle streams
as (samples, 4) arrays in axle order, the speed stream, the per-axle
metrics against the streams, changes of one axle."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

import antislip

from conftest import DATA

OFFSETS = [0.0, 2.5, 15.0, 17.5]
WET_AT_M = 12.0
RADIUS = 0.43
PERIOD = 1e-3


@pytest.fixture(scope="module")
def metro() -> antislip.Scenario:
    return antislip.Scenario.from_file(DATA / "metro.toml")


@pytest.fixture(scope="module")
def run(metro: antislip.Scenario) -> antislip.RunResult:
    return metro.run()


def test_the_scenario_is_the_car_the_tests_assume(metro: antislip.Scenario) -> None:
    assert [a["offset_m"] for a in metro.get("vehicle.axles")] == OFFSETS
    assert metro.get("vehicle.wheel_radius_m") == RADIUS
    assert metro.get("speed_estimator.kind") == "kalman"
    assert metro.get("controller.period_s") == PERIOD
    assert metro.get("track.surface[1].start_m") == WET_AT_M


def test_per_axle_streams_have_shape_samples_by_axles(run: antislip.RunResult) -> None:
    assert list(run.streams) == antislip.STREAMS  # "speed" too: the scenario has an estimator
    n = len(run["vehicle"]["time_s"])
    assert n == round(2.0 / PERIOD) + 1
    for name in ("vehicle", "track", "speed"):
        for field, values in run[name].items():
            assert values.shape == (n,), (name, field)
    for name in ("plant", "sensors", "controller"):
        assert_array_equal(run[name]["time_s"], run["vehicle"]["time_s"])
        for field, values in run[name].items():
            assert values.shape == ((n,) if field == "time_s" else (n, 4)), (name, field)
    est = run["estimator"]
    m = len(est["time_s"])
    assert 0 < m < n and est["optimal_slip_m_s"].shape == (m, 4)
    # Every estimation period is a control period.
    assert np.isin(est["time_s"], run["vehicle"]["time_s"]).all()
    assert run["plant"]["wheel_locked"].dtype == np.bool_ and run["controller"]["limit"].dtype == np.uint8


def test_columns_are_the_axles_in_order(run: antislip.RunResult) -> None:
    plant, vehicle = run["plant"], run["vehicle"]
    # Column i sits offset_i behind the leading axle (bit for bit: x − d_i).
    for i, offset in enumerate(OFFSETS):
        assert_array_equal(plant["position_m"][:, i], vehicle["position_m"] - offset)
        assert_array_equal(plant["speed_m_s"][:, i], vehicle["speed_m_s"])
    # The wet rail starts at 12 m: it reaches the axles one after the other,
    # each when its own position passes 12 m.
    wet = plant["surface_segment"] == 1
    assert wet[-1].all(), "the run must carry every axle onto the wet rail"
    first = wet.argmax(axis=0)
    assert list(first) == sorted(first) and len(set(first)) == 4
    for i, k in enumerate(first):
        assert plant["position_m"][k, i] >= WET_AT_M > plant["position_m"][k - 1, i]
    # The track stream follows the leading axle.
    assert_array_equal(run["track"]["segment"], plant["surface_segment"][:, 0])
    # The adhesion forces of the axles add up to the car's.
    assert_allclose(plant["adhesion_force_n"].sum(axis=1), vehicle["adhesion_force_n"], rtol=1e-12)
    # Load transfer: braking loads the front bogie (axles 1, 2) and unloads
    # the rear one, equally within each bogie.
    braking = vehicle["acceleration_m_s2"] < -0.5
    load = plant["normal_load_n"][braking]
    assert braking.sum() > 100
    assert (load[:, 0] > load[:, 2]).all()
    assert_allclose(load[:, 0], load[:, 1], rtol=1e-12)
    assert_allclose(load[:, 2], load[:, 3], rtol=1e-12)
    assert_allclose(load.sum(axis=1), 62000.0 * 9.81, rtol=1e-12)


def test_the_speed_stream_is_what_the_units_were_given(run: antislip.RunResult) -> None:
    speed, vehicle, sensors = run["speed"], run["vehicle"], run["sensors"]
    assert speed["speed_m_s"].dtype == np.float64 and speed["axles_used"].dtype == np.uint8
    assert_array_equal(speed["speed_m_s"], vehicle["speed_estimate_m_s"])
    for i in range(4):
        assert_array_equal(sensors["speed_m_s"][:, i], speed["speed_m_s"])
    assert_array_equal(vehicle["speed_error_m_s"], speed["speed_m_s"] - vehicle["speed_m_s"])
    assert (speed["variance_m2_s2"] > 0).all() and np.isfinite(speed["variance_m2_s2"]).all()
    assert (speed["axles_used"] < 16).all() and (speed["axles_sliding"] < 16).all()
    assert (speed["axles_used"] & speed["axles_sliding"] == 0).all()  # a sliding axle is left out
    assert (speed["accelerometer_m_s2"] != 0).any()  # the car has one
    # The unit's slip is v̂ − r̂·ω̃ on every axle.
    assert_allclose(
        sensors["slip_m_s"], speed["speed_m_s"][:, None] - RADIUS * sensors["wheel_speed_rad_s"], atol=1e-12
    )


def test_metrics_pool_the_axles_of_the_streams(run: antislip.RunResult) -> None:
    m, plant, vehicle = run.metrics, run["plant"], run["vehicle"]
    axles = m["axles"]
    assert isinstance(axles, list) and len(axles) == 4
    duration = m["duration_s"]
    for i, a in enumerate(axles):
        assert a["max_slip_m_s"] == max(0.0, float(plant["slip_m_s"][:, i].max()))
        assert a["adhesion_utilisation"] == pytest.approx(
            plant["mu"][:, i].sum() / plant["true_peak_mu"][:, i].sum(), rel=1e-12
        )
        error = plant["slip_m_s"][:, i] - plant["true_optimal_slip_m_s"][:, i]
        assert a["rms_error_to_optimum_m_s"] == pytest.approx(math.sqrt(np.mean(error**2)), rel=1e-12)
        variation = np.abs(np.diff(plant["applied_torque_n_m"][:, i])).sum()
        assert a["torque_total_variation_per_s"] == pytest.approx(variation / duration, rel=1e-12)
        assert a["wheel_lock_time_s"] == pytest.approx(plant["wheel_locked"][:, i].sum() * PERIOD, abs=1e-12)
        assert a["controller_fallbacks"] == int(run["controller"]["fallback"][:, i].sum())
    # The car's metrics pool them (over every axle's samples).
    assert m["max_slip_m_s"] == max(a["max_slip_m_s"] for a in axles)
    assert m["adhesion_utilisation"] == pytest.approx(plant["mu"].sum() / plant["true_peak_mu"].sum(), rel=1e-12)
    error = plant["slip_m_s"] - plant["true_optimal_slip_m_s"]
    assert m["rms_error_to_optimum_m_s"] == pytest.approx(math.sqrt(np.mean(error**2)), rel=1e-12)
    assert m["wheel_lock_time_s"] == pytest.approx(plant["wheel_locked"].any(axis=1).sum() * PERIOD, abs=1e-12)
    # The speed-estimate metrics of model §10 from the vehicle stream.
    e = vehicle["speed_error_m_s"]
    assert m["speed_estimate_rms_error_m_s"] == pytest.approx(math.sqrt(np.mean(e**2)), rel=1e-12)
    assert m["speed_estimate_max_error_m_s"] == float(np.abs(e).max())
    assert m["speed_estimate_off_by_1kmh_s"] == pytest.approx((np.abs(e) > 1 / 3.6).sum() * PERIOD, abs=1e-9)  # 1 km/h


def test_without_an_estimator_there_is_no_speed_stream(metro: antislip.Scenario) -> None:
    ideal = metro.with_changes({"speed_estimator": None, "simulation.duration_s": 0.2}).run()
    assert "speed" not in ideal and list(ideal.streams) == [s for s in antislip.STREAMS if s != "speed"]
    with pytest.raises(KeyError, match=r"\[speed_estimator\]"):
        ideal["speed"]
    assert ideal.metrics["speed_estimate_rms_error_m_s"] == 0.0
    assert_array_equal(ideal["vehicle"]["speed_estimate_m_s"], ideal["vehicle"]["speed_m_s"])
    assert ideal["plant"]["slip_m_s"].shape[1] == 4


def test_stream_selection_takes_the_new_names(metro: antislip.Scenario) -> None:
    short = metro.with_changes({"simulation.duration_s": 0.1})
    r = short.run(streams=["speed", "estimator", "vehicle"])
    assert list(r.streams) == ["vehicle", "speed", "estimator"]
    assert r["estimator"]["c1"].shape[1] == 4
    with pytest.raises(KeyError, match="not recorded"):
        r["plant"]
    with pytest.raises(antislip.ParameterError, match="vehicle, track, speed, plant"):
        short.run(streams=["axle1/plant"])


def test_with_changes_on_one_axle(metro: antislip.Scenario, run: antislip.RunResult) -> None:
    worn = metro.with_changes({"vehicle.axles[2].radius_error": 0.01})
    assert [a["radius_error"] for a in worn.get("vehicle.axles")] == [0.0, 0.0, 0.01, 0.0]
    assert metro.get("vehicle.axles[2].radius_error") == 0.0  # the original is unchanged
    r = worn.run(streams=["plant", "sensors"])
    plant = r["plant"]
    rolling = plant["wheel_speed_rad_s"] > 1.0
    # The true radius r_i = r̂·(1 + δ_i): v − v_s = r_i·ω on each axle.
    radius = (plant["speed_m_s"] - plant["slip_m_s"])[rolling[:, 2], 2] / plant["wheel_speed_rad_s"][rolling[:, 2], 2]
    assert_allclose(radius, RADIUS * 1.01, rtol=1e-9)
    for i in (0, 1, 3):
        r_i = (plant["speed_m_s"] - plant["slip_m_s"])[rolling[:, i], i] / plant["wheel_speed_rad_s"][rolling[:, i], i]
        assert_allclose(r_i, RADIUS, rtol=1e-9)
    # The brake control still uses r̂ on every axle.
    sensors = r["sensors"]
    assert_allclose(
        sensors["slip_m_s"], sensors["speed_m_s"] - RADIUS * sensors["wheel_speed_rad_s"], atol=1e-12
    )
    # Only that axle's wheel turns differently from the run without the error.
    assert not np.array_equal(plant["wheel_speed_rad_s"][:, 2], run["plant"]["wheel_speed_rad_s"][:, 2])


def test_to_pandas_has_field_and_axle_columns(run: antislip.RunResult) -> None:
    pd = pytest.importorskip("pandas")
    plant = run.to_pandas("plant")
    assert plant.index.name == "time_s" and plant.columns.names == ["field", "axle"]
    fields = [k for k in run["plant"] if k != "time_s"]
    assert list(plant.columns) == [(f, a) for f in fields for a in (1, 2, 3, 4)]
    assert list(plant["slip_m_s"].columns) == [1, 2, 3, 4]
    for a in range(4):
        assert_array_equal(plant[("slip_m_s", a + 1)].to_numpy(), run["plant"]["slip_m_s"][:, a])
    third = plant.xs(3, axis=1, level="axle")
    assert list(third.columns) == fields
    assert_array_equal(third["position_m"].to_numpy(), run["plant"]["position_m"][:, 2])
    assert third["wheel_locked"].dtype == np.bool_
    speed = run.to_pandas("speed")
    assert isinstance(speed, pd.DataFrame) and speed.columns.nlevels == 1
    assert_array_equal(speed["speed_m_s"].to_numpy(), run["speed"]["speed_m_s"])


def test_pickle_keeps_the_shapes(run: antislip.RunResult) -> None:
    import pickle

    again = pickle.loads(pickle.dumps(run))
    assert list(again.streams) == list(run.streams)
    assert again["estimator"]["peak_mu"].shape == run["estimator"]["peak_mu"].shape
    assert_array_equal(again["plant"]["mu"], run["plant"]["mu"])
    assert again.metrics["axles"] == run.metrics["axles"]
