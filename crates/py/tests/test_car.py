"""The car's brake control from Python: the scenario's car unit, fed
readings by hand; and every Rust input field has a Python counterpart."""

import inspect
import math

import pytest

import antislip


from conftest import SCENARIOS


def _metro():
    return antislip.Scenario.from_file(SCENARIOS / "metro-4-low-adhesion-kalman.toml")


@pytest.mark.parametrize(
    "kind, method",
    [
        ("unit", antislip.AntiSlipUnit.update),
        ("controller", antislip.Controller.update),
        ("car", antislip.CarUnit.update),
    ],
)
def test_every_rust_input_field_has_a_python_counterpart(kind, method):
    rust = set(antislip.input_fields(kind))
    python = set(inspect.signature(method).parameters) - {"self", "oracle"}
    assert rust, kind
    assert rust <= python, f"{kind}: no Python argument for {sorted(rust - python)}"


def test_input_fields_refuses_an_unknown_kind():
    with pytest.raises(antislip.ConfigError, match="no input called"):
        antislip.input_fields("wheel")


def test_the_car_unit_runs_the_scenarios_brake_control():
    car = antislip.CarUnit(_metro())
    assert car.axle_count == 4
    assert car.period_s == pytest.approx(1e-3)
    v, r = 20.0, 0.43
    out = None
    for k in range(300):
        t = k * 1e-3
        out = car.update(
            time_s=t,
            wheel_speeds_rad_s=[v / r] * 4,
            acceleration_m_s2=0.0,
            demand={"deceleration": 1.2},
        )
    # Rolling axles: the Kalman estimate settles on v; the demand of the
    # 62 t car at 1.2 m/s² shared by its four equal axles (the preset's
    # J = 240 kg·m², r̂ = 0.43 m) is T = (M·a − f(v̂))/4·r̂ + J·a/r̂, with the
    # OSRD running resistance scaled to 62 t; the units pass it on.
    assert out["speed_m_s"] == pytest.approx(v, abs=0.05)
    assert out["speed_bound_m_s"] >= out["speed_m_s"]
    assert len(out["torque_commands_n_m"]) == 4
    s = out["speed_m_s"]
    f = (3003.0 + 129.2 * s + 8.59 * s * s) * 62_000.0 / 390_000.0
    expected = 0.25 * (62_000.0 * 1.2 - f) * r + 240.0 * 1.2 / r
    for demand, command in zip(out["demand_torques_n_m"], out["torque_commands_n_m"]):
        assert demand == pytest.approx(expected, rel=1e-9)
        assert 0.0 <= command <= demand + 1e-9
    assert out["follows"] == [None] * 4
    assert out["health"]["tacho_faults"] == 0
    assert len(out["units"]) == 4 and "torque_n_m" in out["units"][0]


def test_a_dropped_tacho_follows_its_partner():
    car = antislip.CarUnit(_metro())
    v, r = 20.0, 0.43
    followed = False
    for k in range(3000):
        speeds = [v / r] * 4
        if k >= 500:
            speeds[1] = 0.0  # axle 2's tacho drops out
        out = car.update(time_s=k * 1e-3, wheel_speeds_rad_s=speeds, acceleration_m_s2=0.0, demand="maximum")
        if out["follows"][1] is not None:
            followed = True
            assert out["follows"][1] == 1  # axle 1, its bogie partner (1-based)
            assert out["torque_commands_n_m"][1] == out["torque_commands_n_m"][0]
    assert followed


def test_bad_car_inputs_are_refused_clearly():
    car = antislip.CarUnit(_metro())
    with pytest.raises(antislip.ConfigError, match="at most 8"):
        car.update(time_s=0.0, wheel_speeds_rad_s=[1.0] * 9)
    with pytest.raises(antislip.ConfigError, match="demand"):
        car.update(time_s=0.0, wheel_speeds_rad_s=[1.0] * 4, demand=3.0)
    with pytest.raises(antislip.ConfigError, match="demand"):
        car.update(time_s=0.0, wheel_speeds_rad_s=[1.0] * 4, demand={"brake": 1.0})
    # Garbage readings: still finite commands within the limits.
    out = car.update(time_s=0.0, wheel_speeds_rad_s=[math.nan, math.inf, -5.0, 1e300], demand="maximum")
    assert all(math.isfinite(c) and 0.0 <= c <= 17_000.0 for c in out["torque_commands_n_m"])
