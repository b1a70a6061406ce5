"""Shared fixtures of the antislip Python tests."""

from __future__ import annotations

import os
import pathlib
from typing import Any, Dict, Mapping, Optional

import numpy as np
import pytest
from hypothesis import HealthCheck, settings

import antislip

HERE = pathlib.Path(__file__).resolve().parent
DATA = HERE / "data"
REPO = HERE.parents[2]
SCENARIOS = REPO / "scenarios"

settings.register_profile(
    "antislip", max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)
settings.load_profile("antislip")


@pytest.fixture(scope="session")
def short_path() -> pathlib.Path:
    """A two-second, two-surface scenario file."""
    return DATA / "short.toml"


@pytest.fixture(scope="session")
def short(short_path: pathlib.Path) -> antislip.Scenario:
    return antislip.Scenario.from_file(short_path)


@pytest.fixture(scope="session")
def short_result(short: antislip.Scenario) -> antislip.RunResult:
    return short.run()


def antislip_bin() -> Optional[str]:
    """The CLI binary named by ANTISLIP_BIN, if it is set and exists."""
    path = os.environ.get("ANTISLIP_BIN")
    if not path:
        return None
    if not (os.path.isfile(path) and os.access(path, os.X_OK)):
        raise RuntimeError(f"ANTISLIP_BIN={path} is not an executable file")
    return path


@pytest.fixture(scope="session")
def cli() -> str:
    path = antislip_bin()
    if path is None:
        pytest.skip("ANTISLIP_BIN is not set: the CLI comparison needs the antislip binary")
    return path


def shipped_scenarios() -> list:
    """The scenario files shipped in the repository (none when the package
    is tested outside the repository)."""
    return sorted(SCENARIOS.glob("*.toml")) if SCENARIOS.is_dir() else []


def assert_same_streams(
    got: Mapping[str, Mapping[str, "np.ndarray[Any, Any]"]],
    want: Mapping[str, Mapping[str, "np.ndarray[Any, Any]"]],
) -> None:
    """The same streams in the same order, each with the same fields in the
    same order, shapes and dtypes, and the same bits (any NaN equals any
    NaN: JSON's null carries no payload)."""
    assert list(got) == list(want)
    for stream, columns in want.items():
        assert list(got[stream]) == list(columns), stream
        for field, values in columns.items():
            other = got[stream][field]
            where = f"{stream}.{field}"
            assert other.shape == values.shape, (where, other.shape, values.shape)
            assert other.dtype == values.dtype, (where, other.dtype, values.dtype)
            if values.dtype == np.float64:
                nan = np.isnan(values)
                np.testing.assert_array_equal(np.isnan(other), nan, err_msg=where)
                np.testing.assert_array_equal(
                    other[~nan].view(np.uint64), values[~nan].view(np.uint64), err_msg=where
                )
            else:
                np.testing.assert_array_equal(other, values, err_msg=where)


def streams_dict(streams: Mapping[str, Mapping[str, Any]]) -> Dict[str, Dict[str, Any]]:
    """A plain copy of streams (for editing in tests)."""
    return {name: dict(columns) for name, columns in streams.items()}
