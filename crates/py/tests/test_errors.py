"""Every exception path: one base class, the CLI's scenario messages, the
ranges named, no panic reaching Python as a crash, exceptions that pickle."""

from __future__ import annotations

import pathlib
import pickle
import subprocess
from typing import Any, Optional

import pytest

import antislip
from antislip import errors

GOOD = """
seed = 1
[simulation]
duration_s = 0.2
[[track.surface]]
start_s = 0.0
preset = "dry"
"""


def scenario_error(text: str, tmp_path: pathlib.Path, name: str = "bad.toml") -> antislip.ScenarioError:
    path = tmp_path / name
    path.write_text(text)
    with pytest.raises(antislip.ScenarioError) as info:
        antislip.Scenario.from_file(path)
    error = info.value
    assert isinstance(error, ValueError) and isinstance(error, antislip.AntislipError)
    assert error.file == str(path)
    assert str(error).startswith(str(path))
    return error


BAD_FILES = [
    # (text, path, line or None, words the message must contain)
    ("seed = \n", "", 1, []),
    (GOOD + "[controller]\nkp = 1.0\n", "controller.kp", 9, ["unknown field"]),
    ('seed = "one"\n' + GOOD.replace("seed = 1\n", ""), "seed", 1, []),
    (GOOD.replace("duration_s = 0.2", "duration_s = -1.0"), "simulation.duration_s", 4, ["> 0"]),
    (GOOD.replace('"dry"', '"gravel"'), "track.surface[0].preset", None, ["unknown preset", "dry"]),
    (GOOD + "[controller]\nperiod_s = 0.00015\n", "controller.period_s", 9, ["multiple"]),
    (GOOD + "[estimator.rls]\nforgetting = 2.0\n", "estimator.rls.forgetting", 9, ["rls.forgetting", "(0, 1]"]),
    ("", "", None, ["empty"]),
    ("[simulation]\nduration_s = 1.0\n", "track.surface", None, ["at least one"]),
]


@pytest.mark.parametrize(("text", "path", "line", "words"), BAD_FILES)
def test_bad_scenario_files_carry_file_line_and_field(
    text: str, path: str, line: Optional[int], words: list, tmp_path: pathlib.Path
) -> None:
    error = scenario_error(text, tmp_path)
    assert error.path == path
    if line is not None:
        assert error.line == line and error.column is not None and error.column >= 1
        assert str(error).startswith(f"{error.file}:{line}:{error.column}")
    if path:
        assert f"field `{path}`" in str(error)
    for word in words:
        assert word in str(error)
    assert error.detail and error.detail in str(error)


def test_unreadable_files(tmp_path: pathlib.Path) -> None:
    with pytest.raises(antislip.ScenarioError, match="cannot read the file") as info:
        antislip.Scenario.from_file(tmp_path / "missing.toml")
    assert info.value.line is None
    binary = tmp_path / "binary.toml"
    binary.write_bytes(b"seed = 1\n\xff\xfe")
    with pytest.raises(antislip.ScenarioError, match="UTF-8"):
        antislip.Scenario.from_file(binary)


def test_string_and_dict_errors() -> None:
    with pytest.raises(antislip.ScenarioError) as info:
        antislip.Scenario.from_toml("seed = [", file="inline")
    assert info.value.file == "inline" and info.value.line == 1
    with pytest.raises(antislip.ScenarioError) as info:
        antislip.Scenario.from_dict({"simulation": {"dt_s": 0.5}, "track": {"surface": [{"start_s": 0, "preset": "dry"}]}})
    error = info.value
    assert error.file == "<dict>" and error.path == "simulation.dt_s" and error.line is None
    assert str(error) == f"<dict>: field `simulation.dt_s`: {error.detail}"
    for bad, path in [({1: 2}, ""), ({"seed": object()}, "seed"), ({"track": {"surface": [None]}}, "track.surface[0]"), ({"seed": 2**70}, "seed")]:
        with pytest.raises(antislip.ConfigError) as cfg:
            antislip.Scenario.from_dict(bad)  # type: ignore[arg-type]
        assert cfg.value.path == path


def test_bad_changes(short: antislip.Scenario) -> None:
    cases = [
        ({"track.surface[7].preset": "ice"}, "out of range"),
        ({"seed.value": 1}, "not a table"),
        ({"track.surface[x]": 1}, "index"),
        ({"controller..kind": "smc"}, "empty"),
    ]
    for changes, words in cases:
        with pytest.raises(antislip.ScenarioError, match=words) as info:
            short.with_changes(changes)
        assert info.value.file == short.file
    with pytest.raises(antislip.ScenarioError) as info:
        short.with_changes({"controller.kind": "pid"})
    assert info.value.path == "controller.kind"
    # The error names the change, not a line of the file that does not hold it.
    assert info.value.line is None and info.value.via == "with_changes({'controller.kind': 'pid'})"
    assert str(info.value).startswith(f"{short.file}: with_changes({{'controller.kind': 'pid'}}): field `controller.kind`")
    with pytest.raises(antislip.ConfigError):
        short.with_changes({3: 1})  # type: ignore[dict-item]
    with pytest.raises(KeyError):
        short.get("controller.nope")
    with pytest.raises(KeyError):
        short.get("track.surface[9]")


def test_stream_selection_errors(short: antislip.Scenario) -> None:
    with pytest.raises(antislip.ParameterError, match="unknown stream `bogus`") as info:
        short.run(streams=["bogus"])
    assert info.value.parameter == "streams"
    with pytest.raises(antislip.ParameterError, match="list"):
        short.run(streams="plant")
    result = short.run(streams=["track"])
    with pytest.raises(KeyError, match="unknown stream"):
        result["bogus"]


def test_sweep_pool_must_be_named() -> None:
    with pytest.raises(antislip.ParameterError, match="thread"):
        antislip.sweep(antislip.Scenario.from_toml(GOOD), [{}], pool="fibres")


def test_a_rust_panic_is_an_internal_error_not_a_crash() -> None:
    with pytest.raises(antislip.InternalError, match="boom") as info:
        antislip._native._panic_for_tests("boom")
    assert isinstance(info.value, RuntimeError) and isinstance(info.value, Exception)
    assert "bug in antislip" in str(info.value)
    # The interpreter and the module are fine afterwards.
    assert antislip.DoubleExponential.preset("dry").peak().mu > 0


ALL = [
    errors.ScenarioError("f:1:2: field `x`: bad", file="f", line=1, column=2, path="x", detail="bad"),
    errors.ParameterError("p", parameter="c1", value=0.0, range="> 0"),
    errors.ConfigError("c", path="rls.forgetting"),
    errors.LogError("l"),
    errors.InternalError("i"),
]


@pytest.mark.parametrize("error", ALL, ids=lambda e: type(e).__name__)
def test_exceptions_pickle_with_their_attributes(error: Exception) -> None:
    again = pickle.loads(pickle.dumps(error))
    assert type(again) is type(error) and str(again) == str(error)
    assert again.__dict__ == error.__dict__
    assert isinstance(again, antislip.AntislipError)


def test_the_hierarchy() -> None:
    for cls in (antislip.ScenarioError, antislip.ConfigError, antislip.ParameterError, antislip.LogError):
        assert issubclass(cls, antislip.AntislipError) and issubclass(cls, ValueError)
    assert issubclass(antislip.InternalError, RuntimeError)
    assert antislip.ScenarioError.__module__ == "antislip.errors"


def test_read_mcap_errors(tmp_path: pathlib.Path) -> None:
    pytest.importorskip("mcap")
    not_a_log = tmp_path / "notes.mcap"
    not_a_log.write_text("hello")
    with pytest.raises(antislip.LogError, match="not a readable MCAP log"):
        antislip.read_mcap(not_a_log)
    with pytest.raises(antislip.LogError):
        antislip.read_mcap_metadata(not_a_log)
    with pytest.raises(FileNotFoundError):
        antislip.read_mcap(tmp_path / "missing.mcap")


def test_the_cli_prints_the_same_scenario_message(cli: str, tmp_path: pathlib.Path) -> None:
    for n, (text, *_rest) in enumerate(BAD_FILES):
        error = scenario_error(text, tmp_path, name=f"bad{n}.toml")
        done = subprocess.run([cli, "check", error.file or ""], capture_output=True, text=True, timeout=60)
        assert done.returncode != 0
        assert str(error) in done.stderr, (str(error), done.stderr)
