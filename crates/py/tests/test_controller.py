"""The controllers on their own, as the controller crate's tests describe
them: the torque law, limits, implicit laws reaching s = 0 on the surrogate,
outputs always finite and in range, fallbacks, gain checks."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

import antislip

J, R, M = 240.0, 0.5, 8000.0


def inputs(**overrides: float) -> dict:
    base = dict(
        slip_velocity=0.5,
        reference=1.2,
        adhesion_force=20000.0,
        vehicle_speed=20.0,
        wheel_speed=39.0,
        demand_torque=math.inf,
        resistance_force=500.0,
        reference_rate=0.0,
    )
    base.update(overrides)
    return base


class Surrogate:
    """ṡ = (r/J)·T − Φ with a known constant Φ, integrated exactly between
    updates (the crate's surrogate): F̂_a = 3 MN keeps the torque positive."""

    def __init__(self, s0: float, disturbance: float = 0.0, h: float = 1e-3) -> None:
        self.s = s0
        self.adhesion_force = 3.0e6
        self.resistance_force = 500.0
        phi_hat = (self.adhesion_force + self.resistance_force) / M + self.adhesion_force * R * R / J
        self.phi = phi_hat + disturbance
        self.h = h

    def run(self, controller: antislip.Controller, n: int) -> list:
        out = []
        for _ in range(n):
            d = controller.update(
                slip_velocity=self.s,
                reference=0.0,
                adhesion_force=self.adhesion_force,
                resistance_force=self.resistance_force,
                demand_torque=1e9,
                vehicle_speed=20.0,
                wheel_speed=40.0,
            )
            out.append((self.s, d))
            self.s += self.h * (R / J * d["torque"] - self.phi)
        return out


def surrogate_controller(kind: str, discretisation: str = "implicit") -> antislip.Controller:
    return antislip.Controller(kind, discretisation=discretisation, torque_max_n_m=1e9, failsafe_release_time_s=math.inf)


@pytest.mark.parametrize("kind", ["smc", "stsmc"])
@pytest.mark.parametrize("s0", [0.5, -0.8, 1e-3])
def test_implicit_laws_reach_zero_in_finite_steps_and_hold_constant_torque(kind: str, s0: float) -> None:
    run = Surrogate(s0).run(surrogate_controller(kind), 3000)
    reach = next(i for i, (s, _) in enumerate(run) if abs(s) < 1e-12)
    assert reach < 40
    tail = run[-1000:]
    assert all(abs(s) < 1e-12 for s, _ in tail)
    t0 = tail[0][1]["torque"]
    assert all(abs(d["torque"] - t0) <= 1e-9 * t0 for _, d in tail)


def test_explicit_super_twisting_chatters_with_the_documented_amplitude() -> None:
    run = Surrogate(0.5).run(surrogate_controller("stsmc", "explicit"), 3000)
    tail = [s for s, _ in run[-500:]]
    changes = sum(1 for a, b in zip(tail, tail[1:]) if a * b < 0)
    assert changes > 400
    amplitude = max(abs(s) for s in tail)
    assert amplitude == pytest.approx((1e-3 * 2000 / 2) ** 2, rel=0.05)  # (h·k1/2)² = 1 m/s


def test_torque_law_is_j_over_r_times_phi_hat_plus_u() -> None:
    c = antislip.Controller("smc", discretisation="explicit", torque_max_n_m=1e9)
    d = c.update(**inputs(slip_velocity=1.0, reference=1.2))
    s = 1.0 - 1.2
    u = -36 * s - 12 * math.copysign(1, s)
    phi = (20000 + 500) / M + 20000 * R * R / J
    assert d["sliding_variable"] == pytest.approx(s)
    assert d["disturbance_estimate"] == pytest.approx(phi)
    assert d["controller_torque"] == pytest.approx(J / R * (phi + u))
    assert d["torque"] == d["commanded_torque"]


def test_demand_and_saturation_limits_are_reported() -> None:
    c = antislip.Controller("stsmc")
    capped = c.update(**inputs(demand_torque=1000.0))
    assert capped["torque"] <= 1000.0 and capped["limit"] == "demand"
    c.reset()
    high = c.update(**inputs(slip_velocity=0.0, reference=5.0, adhesion_force=1e6))
    assert high["torque"] == c.config["torque_max_n_m"] and high["limit"] == "upper"
    passthrough = antislip.Controller("none").update(**inputs(demand_torque=4321.0))
    assert passthrough["torque"] == 4321.0


@pytest.mark.parametrize("kind", antislip.Controller.kinds())
@given(
    values=st.lists(
        st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.floats(-1e6, 1e6)),
        min_size=8,
        max_size=8,
    )
)
def test_outputs_are_finite_and_in_range_whatever_the_inputs(kind: str, values: list) -> None:
    c = antislip.Controller(kind)
    t_max = c.config["torque_max_n_m"]
    names = list(inputs())
    for _ in range(3):
        d = c.update(**dict(zip(names, values)))
        assert math.isfinite(d["torque"]) and 0.0 <= d["torque"] <= t_max
        demand = values[names.index("demand_torque")]
        if not math.isnan(demand) and demand >= 0:
            assert d["torque"] <= demand


def test_a_nan_input_falls_back_and_names_the_cause() -> None:
    c = antislip.Controller("stsmc")
    d = c.update(**inputs(slip_velocity=math.nan))
    assert d["fallback"] and d["fallback_cause"] == "slip-velocity"
    assert math.isfinite(d["torque"])
    ok = c.update(**inputs())
    assert not ok["fallback"] and ok["fallback_cause"] is None


def test_rule_based_reports_its_state() -> None:
    c = antislip.Controller("rule-based")
    d = c.update(**inputs(slip_velocity=0.0, demand_torque=5000.0))
    assert d["rule_state"] in {"apply", "hold", "release"}


def test_gain_checks_and_tuning() -> None:
    assert antislip.condition_48(2000.0, 0.0) == pytest.approx(500.5, abs=0.01)
    assert antislip.condition_48(2.0, 1.0) is None
    warnings = antislip.gain_warnings()
    assert any("(48)" in w for w in warnings)
    assert antislip.gain_warnings({"stsmc": {"k1_sqrt_m_per_s": 100.0, "k2_m_s3": 1000.0}}) == []
    t = antislip.tune_stsmc(100.0, 1e-3)
    assert t["levant"]["k1_sqrt_m_per_s"] == 15.0 and t["levant"]["k2_m_s3"] == pytest.approx(110.0)
    assert not t["levant_meets_condition_48"]
    assert t["condition_48"]["k2_m_s3"] > antislip.condition_48(t["condition_48"]["k1_sqrt_m_per_s"], 100.0)
    with pytest.raises(antislip.ParameterError):
        antislip.tune_stsmc(-1.0, 1e-3)


def test_controller_configuration_errors() -> None:
    with pytest.raises(antislip.ConfigError) as info:
        antislip.Controller("pid")
    assert "unknown variant" in str(info.value)
    with pytest.raises(antislip.ConfigError) as info:
        antislip.Controller(stsmc={"k3": 1.0})
    assert info.value.path == "stsmc.k3"
    with pytest.raises(antislip.ParameterError) as bad:
        antislip.Controller("smc", period_s=-1e-3)
    assert bad.value.parameter == "period_s" and bad.value.value == -1e-3
    with pytest.raises(antislip.ConfigError):
        antislip.gain_warnings({"kind": 3})
    with pytest.raises(TypeError):
        antislip.Controller().update(slip_velocity=0.5)  # type: ignore[call-arg]


def test_configuration_round_trips_through_the_config_dict() -> None:
    c = antislip.Controller("smc", smc={"gamma1_per_s": 40.0}, discretisation="explicit")
    config = c.config
    assert config["kind"] == "smc" and config["smc"]["gamma1_per_s"] == 40.0 and config["smc"]["gamma2_m_s2"] == 12.0
    again = antislip.Controller(**config)
    assert again.config == config
    assert again.kind == "smc"
