"""The estimator's components on their own, as the estimator crate's tests
describe them: RLS recovery and rejection, every optimum searcher, the DE
mutation factor, the measurement and the online estimator."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from numpy.testing import assert_allclose, assert_array_equal

import antislip


def triangle(n: int, period: int, lo: float, hi: float) -> np.ndarray:
    """The crate tests' excitation: a triangle wave of `period` samples over [lo, hi]."""
    k = np.arange(n) % period
    half = period / 2
    phase = np.where(k < half, k / half, (period - k) / half)
    return lo + (hi - lo) * phase


def start_for(preset: str) -> str:
    return "wet-moving" if preset.startswith("dry") else "dry"


@pytest.mark.parametrize("preset", antislip.presets())
def test_full_rls_recovers_every_preset_from_the_rising_part(preset: str) -> None:
    truth = antislip.DoubleExponential.preset(preset)
    v_star = truth.peak().slip_velocity
    rls = antislip.Rls(variant="full", forgetting=0.95, trace_bound=1e6, initial=start_for(preset))
    v = triangle(5000, 32, 0.05, v_star)
    out = rls.update_many(v, truth.mu(v))
    assert (out["status"] == "accepted").all()
    assert_allclose(rls.parameters, truth.to_array(), rtol=1e-8)
    assert rls.curve.peak().slip_velocity == pytest.approx(v_star, rel=1e-9)
    # The batch diagnostics end where the object is.
    assert out["c1"][-1] == rls.parameters[0]
    assert out["accepted"][-1] == rls.accepted == 5000


@pytest.mark.parametrize("preset", ["dry", "wet", "ice"])
def test_linear_rls_recovers_table_1_exactly(preset: str) -> None:
    truth = antislip.DoubleExponential.preset(preset)
    rls = antislip.Rls(variant="linear", initial="ice" if preset == "dry" else "dry")
    v = triangle(500, 32, 0.05, 1.21)
    rls.update_many(v, truth.mu(v))
    beta = rls.parameters
    assert abs(beta[0] - truth.c1) < 1e-9 and abs(beta[1] - truth.c2) < 1e-9
    assert_array_equal(beta[2:], [0.54, 1.2])
    p = rls.covariance
    assert_array_equal(p[2], np.zeros(4))
    assert np.all(np.linalg.eigvalsh(p[:2, :2]) > 0)


@pytest.mark.parametrize("preset", antislip.presets())
def test_default_rls_finds_every_optimum_noise_free(preset: str) -> None:
    truth = antislip.DoubleExponential.preset(preset)
    v_star = truth.peak().slip_velocity
    rls = antislip.Rls()
    v = triangle(200, 32, 0.05, 2 * v_star)
    rls.update_many(v, truth.mu(v))
    assert rls.curve.peak().slip_velocity == pytest.approx(v_star, rel=0.01)


def test_update_and_update_many_agree() -> None:
    truth = antislip.DoubleExponential.preset("wet")
    v = triangle(200, 32, 0.05, 2.4)
    one, many = antislip.Rls(), antislip.Rls()
    singles = [one.update(float(x), float(truth.mu(x))) for x in v]
    batch = many.update_many(v, truth.mu(v))
    assert_array_equal(one.parameters, many.parameters)
    assert_array_equal(one.covariance, many.covariance)
    assert_array_equal([d["prior_error"] for d in singles], batch["prior_error"])
    assert [d["status"] for d in singles] == list(batch["status"])


def test_bad_samples_are_rejected_counted_and_harmless() -> None:
    rls = antislip.Rls()
    truth = antislip.DoubleExponential.preset("dry")
    for v in np.linspace(0.1, 2.0, 20):
        rls.update(float(v), float(truth.mu(v)))
    before, p_before = rls.parameters, rls.covariance
    bad = [(math.nan, 0.2), (1.0, math.inf), (-5.0, 0.1), (20.0, 0.1), (1.0, 5.0)]
    statuses = [rls.update(v, mu)["status"] for v, mu in bad]
    assert all(s != "accepted" for s in statuses)
    assert statuses[0] == {"rejected": "not-finite"}
    assert_array_equal(rls.parameters, before)
    assert_array_equal(rls.covariance, p_before)
    counts = rls.rejections
    assert sum(counts.values()) == len(bad)
    assert counts["not_finite"] == 2
    batch = antislip.Rls().update_many([math.nan], [0.1])
    assert batch["status"][0] == "rejected:not-finite"


@given(
    samples=st.lists(
        st.tuples(st.floats(0.0, 10.0), st.floats(-0.1, 1.0)), min_size=1, max_size=60
    )
)
def test_covariance_stays_symmetric_positive_definite_and_beta_physical(samples: list) -> None:
    rls = antislip.Rls(variant="full")
    v, mu = (np.array(x) for x in zip(*samples))
    rls.update_many(v, mu)
    p = rls.covariance
    assert_allclose(p, p.T, rtol=0, atol=1e-12 * max(1.0, np.abs(p).max()))
    assert np.all(np.linalg.eigvalsh(p) > 0)
    assert rls.covariance_trace <= rls.config["trace_bound"] * (1 + 1e-9)
    c1, c2, a, b = rls.parameters
    assert c1 > 0 and c2 > 0 and 0 < a < b and c2 * b > c1 * a  # projection keeps it physical
    antislip.DoubleExponential(c1, c2, a, b)


def test_reset_returns_to_the_initial_estimate() -> None:
    rls = antislip.Rls(initial="wet")
    initial, p0 = rls.parameters, rls.covariance
    rls.update_many(np.linspace(0.1, 3, 50), np.full(50, 0.2))
    assert not np.array_equal(rls.parameters, initial)
    rls.reset_covariance()
    assert_array_equal(rls.covariance, p0)
    rls.reset()
    assert_array_equal(rls.parameters, initial)
    assert rls.accepted == 0
    assert_array_equal(antislip.Rls(initial=[0.29, 0.29, 0.54, 1.2]).parameters, initial)


@pytest.mark.parametrize("kind", antislip.Searcher.kinds())
@pytest.mark.parametrize("preset", antislip.presets())
def test_every_searcher_finds_the_closed_form_peak(kind: str, preset: str) -> None:
    curve = antislip.DoubleExponential.preset(preset)
    searcher = antislip.Searcher(kind)
    assert searcher.kind == kind
    result = searcher.search(curve)
    peak = curve.peak()
    assert result["slip_velocity"] == pytest.approx(peak.slip_velocity, abs=1e-6)
    assert result["mu"] == pytest.approx(peak.mu, abs=1e-12)
    lo, hi = searcher.config["bounds_m_s"]
    assert lo <= result["slip_velocity"] <= hi
    assert result["evaluations"] >= 1


def test_searchers_cost_what_the_crate_documents() -> None:
    dry = antislip.DoubleExponential.preset("dry")
    cost = {k: antislip.Searcher(k).search(dry)["evaluations"] for k in antislip.Searcher.kinds()}
    assert cost["de"] == 50 + 50 * 300  # population + population × generations (Table 2)
    assert cost["closed-form"] == 1
    assert cost["brent"] < cost["golden"] < 100


def test_de_is_seeded_and_warm_starts() -> None:
    dry = antislip.DoubleExponential.preset("dry")
    a = antislip.Searcher("de", seed=7).search(dry)
    b = antislip.Searcher("de", seed=7).search(dry)
    c = antislip.Searcher("de", seed=8).search(dry)
    assert a == b
    assert a["slip_velocity"] != c["slip_velocity"]
    searcher = antislip.Searcher("de", warm_start=True, spread_tolerance_m_s=1e-6, seed=1)
    assert searcher.population.size == 0
    cold = searcher.search(dry)
    assert searcher.population.size == 50
    warm = searcher.search(antislip.DoubleExponential.preset("wet-moving"))
    assert warm["converged"] and warm["evaluations"] < cold["evaluations"] + 1
    assert warm["slip_velocity"] == pytest.approx(1.6132, abs=1e-3)
    searcher.reset()
    assert searcher.population.size == 0


def test_mutation_factor_falls_from_twice_f0_to_f0() -> None:
    assert antislip.mutation_factor(0.5, 1, 300) == pytest.approx(1.0)
    end = antislip.mutation_factor(0.5, 300, 300)
    assert end == pytest.approx(0.5 * 2 ** math.exp(1 - 300), rel=1e-12)
    values = [antislip.mutation_factor(0.5, g, 300) for g in range(1, 301)]
    assert all(x >= y for x, y in zip(values, values[1:]))


def test_searcher_configuration_errors() -> None:
    with pytest.raises(antislip.ConfigError, match="unknown variant"):
        antislip.Searcher("simplex")
    with pytest.raises(antislip.ConfigError) as info:
        antislip.Searcher("golden", population=10)
    assert "population" in str(info.value)
    with pytest.raises(antislip.ParameterError) as bad:
        antislip.Searcher("de", population=2)
    assert bad.value.parameter is not None and "population" in bad.value.parameter
    with pytest.raises(antislip.ParameterError):
        antislip.Searcher("brent", bounds_m_s=[5.0, 1.0])


def test_measurement_ideal_and_settling() -> None:
    m = antislip.Measurement(side="wheel")
    assert m.config["side"] == "wheel"
    outputs = [m.update(20.0, 40.0 - 0.01 * k, 5000.0) for k in range(m.settling_samples + 3)]
    assert outputs[0] is None
    assert outputs[-1] is not None
    slip, mu = outputs[-1]
    assert math.isfinite(slip) and math.isfinite(mu)
    assert m.ideal(1.0, 0.2) == (1.0, 0.2)
    assert m.ideal(math.nan, 0.2) is None
    m.reset()
    assert m.update(20.0, 40.0, 0.0) is None


def test_online_estimator_follows_a_surface_change() -> None:
    estimator = antislip.OnlineEstimator(searcher={"kind": "closed-form"}, rls={"forgetting": 0.95})
    assert estimator.searcher_kind == "closed-form"
    wet = antislip.DoubleExponential.preset("wet-moving")
    v = triangle(400, 32, 0.05, 2 * wet.peak().slip_velocity)
    out = estimator.update_many(v, wet.mu(v))
    assert out["optimal_slip"][-1] == pytest.approx(wet.peak().slip_velocity, rel=0.05)
    assert "rls.prior_error" in out and "parameters[3]" in out and "search.evaluations" in out
    assert estimator.output["optimal_slip"] == out["optimal_slip"][-1]
    one = estimator.update(1.0, float(wet.mu(1.0)))
    assert set(one) >= {"parameters", "optimal_slip", "peak_mu", "health", "rls", "search"}
    measured = estimator.update_measured(20.0, 39.0, 4000.0, resistance_force=800.0)
    assert "optimal_slip" in measured
    assert estimator.covariance.shape == (4, 4)
    estimator.reset()
    assert_array_equal(estimator.parameters, antislip.Rls().parameters)


def test_estimator_configuration_errors_name_the_field() -> None:
    with pytest.raises(antislip.ConfigError) as info:
        antislip.Rls(forgeting=0.9)
    assert info.value.path == "forgeting"
    with pytest.raises(antislip.ConfigError) as info:
        antislip.OnlineEstimator(rls={"forgetting": "high"})
    assert info.value.path == "rls.forgetting"
    with pytest.raises(antislip.ParameterError) as bad:
        antislip.Rls(forgetting=1.5)
    assert (bad.value.parameter, bad.value.value, bad.value.range) == ("rls.forgetting", 1.5, "in (0, 1]")
    with pytest.raises(antislip.ParameterError) as bad:
        antislip.Rls(initial=[1.0, 1.0, 1.2, 0.54])
    assert bad.value.range == "0 < a < b"
    with pytest.raises(antislip.ParameterError, match="samples"):
        antislip.Rls().update_many([1.0, 2.0], [0.1])
    with pytest.raises(antislip.ConfigError):
        antislip.Measurement(side="left")
