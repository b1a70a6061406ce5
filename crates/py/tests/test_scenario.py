"""Scenarios from files, strings and dicts; changing fields; runs; streams
as numpy arrays; the same results as the CLI (bit for bit)."""

from __future__ import annotations

import json
import math
import pathlib
import pickle
import subprocess
import sys
from typing import Any, Optional

import numpy as np
import pytest
from numpy.testing import assert_array_equal

import antislip

from conftest import SCENARIOS, assert_same_streams, shipped_scenarios


def same(a: Any, b: Any) -> bool:
    """Equality of JSON-shaped values where NaN equals NaN and JSON's null
    (what serde_json writes for NaN and for None) equals NaN or None."""
    if a is None or b is None:
        return (a is None or (isinstance(a, float) and math.isnan(a))) and (
            b is None or (isinstance(b, float) and math.isnan(b))
        )
    if isinstance(a, float) and isinstance(b, (int, float)) and not isinstance(b, bool):
        return (math.isnan(a) and math.isnan(b)) or a == b
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))
    return bool(a == b) and type(a) is type(b)


def bits(x: float) -> str:
    return x.hex() if isinstance(x, float) else repr(x)


def test_loads_from_a_file_a_string_and_a_dict(short_path: pathlib.Path, short: antislip.Scenario) -> None:
    assert short.name == "py-short" and short.seed == 11 and short.file == str(short_path)
    text = short_path.read_text()
    from_string = antislip.Scenario.from_toml(text)
    assert from_string.file == "<string>" and from_string.toml == text
    from_dict = antislip.Scenario.from_dict(short.to_dict())
    assert from_dict.file == "<dict>"
    assert from_dict.to_dict() == short.to_dict()
    hand_written = antislip.Scenario.from_dict(
        {"name": "tiny", "simulation": {"duration_s": 0.5}, "track": {"surface": [{"start_s": 0, "preset": "wet"}]}}
    )
    assert hand_written.get("simulation.duration_s") == 0.5
    assert hand_written.get("track.surface[0].preset") == "wet"
    assert hand_written.get("controller.plant.mass_kg") == 8000.0  # nominal model follows the wheelset


def test_to_dict_has_every_setting_with_defaults(short: antislip.Scenario) -> None:
    d = short.to_dict()
    assert set(d) >= {"name", "seed", "simulation", "initial", "wheelset", "demand", "track", "estimator", "controller"}
    assert d["simulation"]["dt_s"] == 1e-4
    assert d["demand"] == {"kind": "maximum", "start_s": 0.0}
    assert d["track"]["surface"][1]["start_m"] is None


def test_with_changes_is_the_cli_set(short: antislip.Scenario) -> None:
    changed = short.with_changes(
        {"controller.kind": "smc", "seed": 3, "track.surface[1].preset": "ice", "wheelset.mass_kg": 9000.0}
    )
    assert short.get("controller.kind") == "stsmc"  # the original is unchanged
    assert changed.get("controller.kind") == "smc" and changed.seed == 3
    assert changed.get("track.surface[1].preset") == "ice"
    assert changed.get("controller.plant.mass_kg") == 9000.0  # follows, as with --set
    reset = changed.with_changes({"seed": None})
    assert reset.seed == 0
    appended = short.with_changes({"track.surface[2]": {"start_s": 1.8, "preset": "ice"}})
    assert len(appended.get("track.surface")) == 3
    removed = appended.with_changes({"track.surface[2]": None})
    assert len(removed.get("track.surface")) == 2
    typed = short.with_changes({"sensors.speed_noise_m_s": np.float64(0.01), "estimator.searcher": {"kind": "brent"}})
    assert typed.get("estimator.searcher")["kind"] == "brent"


def test_streams_are_numpy_arrays_one_value_per_period(short_result: antislip.RunResult) -> None:
    r = short_result
    assert r.stop_reason == "time-limit" and r.final_time_s == pytest.approx(2.0)
    # No [speed_estimator]: every stream but "speed", in STREAMS order.
    assert list(r.streams) == [s for s in antislip.STREAMS if s != "speed"]
    assert antislip.AXLE_STREAMS == ["plant", "sensors", "estimator", "controller"]
    plant = r["plant"]
    n = len(plant["time_s"])
    assert n == round(2.0 / 1e-3) + 1
    for name in ("vehicle", "track"):
        assert all(v.shape == (n,) for v in r[name].values()), name
    for name in ("plant", "sensors", "controller"):
        # One axle: (samples, 1), the time stamps 1-D.
        assert r[name]["time_s"].shape == (n,)
        assert all(v.shape == (n, 1) for k, v in r[name].items() if k != "time_s"), name
        assert_array_equal(r[name]["time_s"], plant["time_s"])
    # The times of the log's nanosecond grid: k·1 ms exactly as ns / 1e9.
    assert_array_equal(plant["time_s"], np.arange(n) * 1_000_000 / 1e9)
    est = r["estimator"]
    assert est["c1"].shape == (len(est["time_s"]), 1)
    assert est["time_s"][1] - est["time_s"][0] == pytest.approx(0.016)
    assert plant["speed_m_s"].dtype == np.float64
    assert plant["wheel_locked"].dtype == np.bool_
    assert r["controller"]["limit"].dtype == np.uint8
    assert r["track"]["segment"].dtype == np.uint32
    assert_array_equal(np.unique(r["track"]["segment"]), [0, 1])
    assert r["track"]["curve_radius_m"][-1] == 800.0
    # v_s = v − rω, field by field; the car's speed is every axle's.
    assert np.allclose(plant["slip_m_s"], plant["speed_m_s"] - 0.5 * plant["wheel_speed_rad_s"], atol=1e-12)
    assert_array_equal(plant["speed_m_s"][:, 0], r["vehicle"]["speed_m_s"])
    assert_array_equal(plant["surface_segment"][:, 0], r["track"]["segment"])
    assert "plant" in r and "bogus" not in r and "speed" not in r


def test_the_speed_stream_of_a_scenario_without_an_estimator(short: antislip.Scenario, short_result: antislip.RunResult) -> None:
    with pytest.raises(KeyError, match=r"speed_estimator"):
        short_result["speed"]
    assert short.run(streams=["speed", "track"]).streams.keys() == {"track"}
    # The units got the measured speed: the vehicle stream says which.
    v = short_result["vehicle"]
    assert_array_equal(v["speed_error_m_s"], v["speed_estimate_m_s"] - v["speed_m_s"])
    assert_array_equal(short_result["sensors"]["speed_m_s"][:, 0], v["speed_estimate_m_s"])


def test_runs_are_deterministic_and_metrics_do_not_depend_on_recording(short: antislip.Scenario) -> None:
    a, b = short.run(streams=None), short.run(streams=["controller"])
    assert set(a.streams) == set(antislip.STREAMS) - {"speed"}
    c = short.run(streams=False)
    assert same(a.metrics, b.metrics) and same(a.metrics, c.metrics)
    assert_array_equal(a["controller"]["command_torque_n_m"], b["controller"]["command_torque_n_m"])
    assert set(b.streams) == {"controller"} and c.streams == {}
    with pytest.raises(KeyError, match="not recorded"):
        b["plant"]
    other_seed = short.with_changes({"seed": 12, "sensors.speed_noise_m_s": 0.01}).run(streams=False)
    assert not same(other_seed.metrics, a.metrics)


def test_metrics_equal_an_independent_rust_run_bit_for_bit(short_path: pathlib.Path, short_result: antislip.RunResult) -> None:
    """The CLI's path (Scenario::from_file, no recorder, serde_json) against
    the Python path (from_file, column recorder, conversion to dicts)."""
    reference = json.loads(antislip._native._reference_run_json(short_path))
    assert reference["stop_reason"] == short_result.stop_reason
    assert same(reference["metrics"], short_result.metrics)
    assert reference["warnings"] == short_result.warnings
    for key, value in reference["metrics"].items():
        if isinstance(value, float):
            assert bits(value) == bits(short_result.metrics[key]), key


def test_to_dict_and_pickle(short_result: antislip.RunResult, short: antislip.Scenario) -> None:
    summary = short_result.to_dict()
    assert set(summary) == {"stop_reason", "metrics", "warnings", "final_time_s"}
    again = pickle.loads(pickle.dumps(short_result))
    assert same(again.metrics, short_result.metrics)
    assert_array_equal(again["plant"]["slip_m_s"], short_result["plant"]["slip_m_s"])
    scenario = pickle.loads(pickle.dumps(short))
    assert scenario.toml == short.toml and scenario.file == short.file
    assert repr(short).startswith("Scenario(") and "plant" in repr(short_result)


def test_to_pandas_when_pandas_is_installed(short_result: antislip.RunResult) -> None:
    pd = pytest.importorskip("pandas")
    frames = short_result.to_pandas()
    assert set(frames) == set(short_result.streams)
    plant = short_result.to_pandas("plant")
    assert isinstance(plant, pd.DataFrame) and plant.index.name == "time_s"
    assert_array_equal(plant.index.to_numpy(), short_result["plant"]["time_s"])
    # Per-axle: (field, axle) columns, axle 1 for one wheelset.
    assert plant.columns.names == ["field", "axle"]
    assert list(plant["speed_m_s"].columns) == [1]
    assert_array_equal(plant[("speed_m_s", 1)].to_numpy(), short_result["plant"]["speed_m_s"][:, 0])
    # Car streams: one column per field.
    track = frames["track"]
    assert track.columns.nlevels == 1 and list(track.columns) == [k for k in short_result["track"] if k != "time_s"]
    assert track["segment"].dtype == np.uint32


def test_to_pandas_without_pandas_says_how_to_get_it(short_result: antislip.RunResult, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "pandas", None)  # makes `import pandas` fail
    with pytest.raises(ImportError, match="pip install pandas"):
        short_result.to_pandas()


def test_warnings_are_the_gain_checks(short: antislip.Scenario, short_result: antislip.RunResult) -> None:
    assert short.warnings == short_result.warnings
    assert any("(48)" in w for w in short.warnings)
    assert short.acknowledged_warnings == []


def test_a_shipped_scenario_acknowledges_the_papers_gains() -> None:
    scenario = antislip.Scenario.from_file(SCENARIOS / "paper-straight.toml")
    assert scenario.warnings == []
    [acknowledged] = scenario.acknowledged_warnings
    assert "k2 = 1.5 violates condition (48)" in acknowledged
    assert "Δ = 0.01189 m/s³" in acknowledged and "exceed 500.5 " in acknowledged


def brake_start_s(path: pathlib.Path) -> float:
    """When the scenario applies the brake [s] (a car may coast first)."""
    return float(antislip.Scenario.from_file(path).get("demand.start_s"))


@pytest.mark.parametrize("path", shipped_scenarios(), ids=lambda p: p.name)
def test_every_shipped_scenario_loads_and_runs_a_little(path: pathlib.Path) -> None:
    duration = brake_start_s(path) + 0.3
    scenario = antislip.Scenario.from_file(path).with_changes({"simulation.duration_s": duration})
    result = scenario.run(streams=["plant", "vehicle"])
    samples = len(result["plant"]["time_s"])
    axles = len(result.metrics["axles"])
    assert samples > 0 and axles >= 1
    assert result["plant"]["speed_m_s"].shape == (samples, axles)
    assert np.isfinite(result["plant"]["speed_m_s"]).all()
    assert_array_equal(result["plant"]["speed_m_s"], np.repeat(result["vehicle"]["speed_m_s"][:, None], axles, axis=1))


# ------------------------------------------------------------------ the CLI


def cli_json(cli: str, path: pathlib.Path, tmp: pathlib.Path, *sets: str) -> Any:
    args = [cli, "run", str(path), "--json", "--output", str(tmp / "run.mcap")]
    for s in sets:
        args += ["--set", s]
    done = subprocess.run(args, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout)


CLI_CASES = [
    ("short.toml", ()),
    ("short.toml", ("seed=4", "sensors.speed_noise_m_s=0.02", "controller.kind=smc")),
    ("short.toml", ("estimator.searcher.kind=brent", "controller.discretisation=explicit")),
]


@pytest.mark.parametrize(("name", "sets"), CLI_CASES)
def test_python_gives_the_cli_metrics_bit_for_bit(
    cli: str, name: str, sets: tuple, tmp_path: pathlib.Path
) -> None:
    from conftest import DATA

    path = DATA / name
    out = cli_json(cli, path, tmp_path, *sets)
    changes = {}
    for s in sets:
        key, value = s.split("=", 1)
        changes[key] = json.loads(value) if value[:1].isdigit() else value
    result = antislip.Scenario.from_file(path).with_changes(changes).run(streams=False)
    # Both name the stop reason by its serde name ("time-limit").
    assert out["stop_reason"] == result.stop_reason
    assert out["final_time_s"] == result.final_time_s
    assert same(out["metrics"], result.metrics), (out["metrics"], result.metrics)
    for key, value in out["metrics"].items():
        if isinstance(value, float):
            assert bits(value) == bits(result.metrics[key]), key


@pytest.mark.parametrize("path", shipped_scenarios()[:3], ids=lambda p: p.name)
def test_shipped_scenarios_match_the_cli(cli: str, path: pathlib.Path, tmp_path: pathlib.Path) -> None:
    duration = brake_start_s(path) + 1.5
    out = cli_json(cli, path, tmp_path, f"simulation.duration_s={duration!r}")
    result = antislip.Scenario.from_file(path).with_changes({"simulation.duration_s": duration}).run(streams=False)
    assert same(out["metrics"], result.metrics)


# (file, simulated duration [s] or None for the file's, axles, /speed)
LOG_CASES = [
    ("data/short.toml", None, 1, False),
    ("data/metro.toml", None, 4, True),
    # The shipped single wheelset (the paper's scenario A, whole) and the
    # shipped four-axle car with its Kalman speed (5 s coasting, 2 s braking).
    ("scenarios/paper-straight.toml", None, 1, False),
    ("scenarios/metro-4-low-adhesion-kalman.toml", 7.0, 4, True),
]


@pytest.mark.parametrize(("name", "duration", "axles", "speed"), LOG_CASES, ids=[c[0] for c in LOG_CASES])
def test_read_mcap_gives_the_streams_of_the_run_bit_for_bit(
    cli: str, name: str, duration: Optional[float], axles: int, speed: bool, tmp_path: pathlib.Path
) -> None:
    """The CLI's log read back is the run's structure: the same streams,
    fields, shapes, dtypes and bits, for one axle and for the four-axle car
    with a Kalman speed estimator. This is what proves the CLI's topics
    (/vehicle, /track, /speed, /axle{i}/...) and Python's streams agree."""
    from conftest import HERE

    path = HERE / name if name.startswith("data/") else SCENARIOS / pathlib.Path(name).name
    if not path.is_file():
        pytest.skip(f"{path} is not here (the package tested outside the repository)")
    sets = () if duration is None else (f"simulation.duration_s={duration!r}",)
    out = cli_json(cli, path, tmp_path, *sets)
    scenario = antislip.Scenario.from_file(path)
    if duration is not None:
        scenario = scenario.with_changes({"simulation.duration_s": duration})
    result = scenario.run()
    log = antislip.read_mcap(tmp_path / "run.mcap")
    assert_same_streams(log, result.streams)
    # The shape the case names, so a log and a run that both lost an axle
    # (or /speed) do not pass.
    samples = len(log["plant"]["time_s"])
    assert samples > 1000
    for stream in antislip.AXLE_STREAMS:
        assert all(v.shape[1:] == (axles,) for k, v in log[stream].items() if k != "time_s"), stream
    assert ("speed" in log) == speed
    assert len(log["vehicle"]["time_s"]) == samples
    meta = antislip.read_mcap_metadata(tmp_path / "run.mcap")
    assert same(json.loads(meta["summary"]["metrics"]), result.metrics)
    assert same(out["metrics"], result.metrics)
    if duration is None:
        assert path.read_text() in "".join(meta["scenario"].values())
