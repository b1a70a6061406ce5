"""The anti-slip unit of one axle (``antislip.AntiSlipUnit``), for users who
drive their own loop: the simulator's run replayed through it bit for bit,
its schedule, its oracle, its errors, and outputs always finite, in range
and below the demand."""

from __future__ import annotations

import math
from typing import Any, List, Optional, Tuple

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import antislip

from conftest import SCENARIOS

M, J, R, G = 8000.0, 240.0, 0.5, 9.81
T_MAX = 17000.0
OPTIMUM = 1.2099


def ideal_unit(**changes: Any) -> antislip.AntiSlipUnit:
    estimator = {"measurement": {"side": "ideal"}}
    estimator.update(changes.pop("estimator", {}))
    return antislip.AntiSlipUnit(estimator=estimator, **changes)


class Recorded:
    """Answers the unit's ideal-sample question with the next recorded sample."""

    def __init__(self, slips: np.ndarray, mus: np.ndarray) -> None:
        self.samples = list(zip(slips.tolist(), mus.tolist()))
        self.asked = 0

    def ideal_sample(self) -> Tuple[float, float]:
        sample = self.samples[self.asked]
        self.asked += 1
        return sample


def test_the_simulators_run_replays_through_the_unit_bit_for_bit() -> None:
    # Paper scenario A: one axle, noise-free sensors, ideal measurement. The
    # simulator gave its unit the sensors' readings, the demand, the nominal
    # resistance (running at the measured speed, which is the true one here,
    # plus the curve's), and (on estimation periods) the ideal sample; the
    # same through this unit gives the same commands, to the last bit.
    result = antislip.Scenario.from_file(SCENARIOS / "paper-straight.toml").run(streams=True)
    vehicle = result.streams["vehicle"]
    # The per-axle streams are (samples, axles): the one axle is column 0.
    sensors = {k: v[:, 0] for k, v in result.streams["sensors"].items() if k != "time_s"}
    controller = {k: v[:, 0] for k, v in result.streams["controller"].items() if k != "time_s"}
    estimator = {k: v[:, 0] for k, v in result.streams["estimator"].items() if k != "time_s"}
    assert result.streams["sensors"]["wheel_speed_rad_s"].shape[1] == 1
    assert estimator["has_sample"].all()
    oracle = Recorded(estimator["sample_slip_m_s"], estimator["sample_mu"])
    unit = ideal_unit()
    n = len(result.streams["sensors"]["time_s"])
    assert np.array_equal(sensors["speed_m_s"], vehicle["speed_m_s"])
    torques = np.empty(n)
    for k in range(n):
        out = unit.update(
            wheel_speed_rad_s=float(sensors["wheel_speed_rad_s"][k]),
            vehicle_speed_m_s=float(sensors["speed_m_s"][k]),
            demand_torque_n_m=float(controller["demand_torque_n_m"][k]),
            resistance_force_n=float(vehicle["running_resistance_n"][k] + vehicle["curve_resistance_n"][k]),
            oracle=oracle,
        )
        torques[k] = out["torque_n_m"]
        assert out["slip_velocity_m_s"] == sensors["slip_m_s"][k]
    assert oracle.asked == len(result.streams["estimator"]["time_s"])
    assert torques.tobytes() == controller["command_torque_n_m"].tobytes()


def test_the_estimator_runs_on_the_first_period_and_every_nth() -> None:
    unit = ideal_unit(
        estimator={"period_s": 0.004, "measurement": {"side": "ideal", "period_s": 0.004}, "excitation_window_s": 0.1}
    )
    assert unit.estimation_every == 4

    class Counting:
        def __init__(self) -> None:
            self.calls: List[int] = []
            self.k = 0

        def ideal_sample(self) -> Tuple[float, float]:
            self.calls.append(self.k)
            return (0.5 + 0.01 * self.k, 0.2)

    oracle = Counting()
    for k in range(40):
        oracle.k = k
        out = unit.update(wheel_speed_rad_s=39.0, vehicle_speed_m_s=20.0, oracle=oracle)
        assert out["estimation"] == ("updated" if k % 4 == 0 else "skipped")
        assert (out["sample"] is not None) == (k % 4 == 0)
    assert oracle.calls == list(range(0, 40, 4))


def test_an_oracles_answers_replace_the_estimates_and_its_errors_are_raised() -> None:
    class Truth:
        def true_optimum(self) -> float:
            return 0.75

        def true_mu(self, slip: float) -> Optional[float]:
            return 0.1

    unit = antislip.AntiSlipUnit()
    out = unit.update(wheel_speed_rad_s=39.0, vehicle_speed_m_s=20.0, oracle=Truth())
    assert out["target_m_s"] == 0.75
    assert out["adhesion_force_n"] == 0.1 * M * G
    # The wheel-side measurement is still settling: no sample, no question.
    assert out["estimation"] == "no-sample"

    class Broken:
        def true_optimum(self) -> float:
            raise RuntimeError("no truth here")

    with pytest.raises(RuntimeError, match="no truth here"):
        unit.update(wheel_speed_rad_s=39.0, vehicle_speed_m_s=20.0, oracle=Broken())


def plant_loop(unit: antislip.AntiSlipUnit, oracle: bool, periods: int = 2000) -> List[float]:
    """Emergency braking from 20 m/s on wet rail, Euler at 0.1 ms."""
    wet = antislip.DoubleExponential.preset("wet")
    v, omega = 20.0, 40.0
    slips = []

    class Truth:
        def ideal_sample(self) -> Tuple[float, float]:
            s = v - R * omega
            return (s, wet.mu(s))

    for _ in range(periods):
        out = unit.update(wheel_speed_rad_s=omega, vehicle_speed_m_s=v, oracle=Truth() if oracle else None)
        for _ in range(10):
            force = wet.mu(v - R * omega) * M * G
            v -= 1e-4 * force / M
            omega = max(omega + 1e-4 * (force * R - out["torque_n_m"]) / J, 0.0)
        slips.append(v - R * omega)
    return slips


def test_the_unit_holds_the_optimum_without_locking() -> None:
    slips = plant_loop(ideal_unit(), oracle=True)
    assert max(slips) < OPTIMUM + 0.4
    assert all(abs(s - OPTIMUM) < 0.05 * OPTIMUM for s in slips[600:])
    # Without an oracle (wheel-side measurement), within 12 % after 1 s.
    slips = plant_loop(antislip.AntiSlipUnit(), oracle=False)
    assert max(slips) < OPTIMUM + 0.4
    assert all(abs(s - OPTIMUM) < 0.12 * OPTIMUM for s in slips[1000:])


def test_the_configuration_comes_from_keywords_with_defaults() -> None:
    unit = antislip.AntiSlipUnit(controller={"kind": "smc", "torque_max_n_m": 12000.0}, reference={"rate_limit_m_s2": 2.0})
    config = unit.config
    assert config["controller"]["kind"] == "smc"
    assert config["controller"]["torque_max_n_m"] == 12000.0
    assert config["reference"]["rate_limit_m_s2"] == 2.0
    assert config["reference"]["period_s"] == 0.001
    assert config["estimator"]["period_s"] == 0.016
    assert unit.estimation_every == 16
    assert antislip.AntiSlipUnit(**config).config == config
    assert "smc" in repr(unit)
    assert unit.parameters == pytest.approx([1.0, 1.0, 0.54, 1.2])


def test_bad_configurations_name_the_key() -> None:
    with pytest.raises(antislip.ParameterError) as e:
        antislip.AntiSlipUnit(controller={"period_s": -1.0})
    assert e.value.parameter == "controller.period_s"
    assert "controller.period_s" in str(e.value)
    with pytest.raises(antislip.ParameterError) as e:
        antislip.AntiSlipUnit(estimator={"period_s": 0.0155, "measurement": {"period_s": 0.0155}})
    assert e.value.parameter == "estimator.period_s"
    assert "whole multiple" in str(e.value)
    with pytest.raises(antislip.ConfigError, match="gain"):
        antislip.AntiSlipUnit(controller={"gain": 3.0})


def test_reset_gives_a_fresh_unit() -> None:
    a, b = antislip.AntiSlipUnit(), antislip.AntiSlipUnit()
    for k in range(50):
        a.update(wheel_speed_rad_s=39.0 - 0.01 * k, vehicle_speed_m_s=20.0)
    a.reset()
    for k in range(50):
        assert a.update(wheel_speed_rad_s=38.0, vehicle_speed_m_s=20.0) == b.update(
            wheel_speed_rad_s=38.0, vehicle_speed_m_s=20.0
        )


edge = st.one_of(
    st.floats(-50.0, 50.0),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, -0.0, math.inf, -math.inf, math.nan, 1e308]),
)


@given(st.lists(st.tuples(edge, edge, edge, st.one_of(st.none(), edge), edge), min_size=1, max_size=40))
def test_the_torque_is_finite_in_range_and_below_the_demand(periods: list) -> None:
    unit = antislip.AntiSlipUnit(estimator={"searcher": {"kind": "closed-form"}})
    last_demand = 0.0
    for wheel, speed, demand, applied, resistance in periods:
        out = unit.update(
            wheel_speed_rad_s=wheel,
            vehicle_speed_m_s=speed,
            demand_torque_n_m=demand,
            applied_torque_n_m=applied,
            resistance_force_n=resistance,
        )
        bound = last_demand if math.isnan(demand) else min(max(demand, 0.0), T_MAX)
        last_demand = bound
        torque = out["torque_n_m"]
        assert math.isfinite(torque) and 0.0 <= torque <= bound
