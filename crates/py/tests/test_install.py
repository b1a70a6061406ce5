"""The wheel installs into a fresh virtual environment and works there, as
scripts/test-python.sh builds it (ANTISLIP_WHEEL names the wheel)."""

from __future__ import annotations

import os
import pathlib
import subprocess
import sys
import venv

import pytest

SMOKE = """
import antislip, numpy
scenario = antislip.Scenario.from_toml('''
[simulation]
duration_s = 0.2
[[track.surface]]
start_s = 0.0
preset = "wet"
''')
result = scenario.run()
assert result["plant"]["time_s"].shape == (201,), result["plant"]["time_s"].shape
assert result["plant"]["slip_m_s"].shape == (201, 1), result["plant"]["slip_m_s"].shape
assert antislip.DoubleExponential.preset("dry").mu(numpy.zeros(3)).tolist() == [0.0, 0.0, 0.0]
import importlib.resources
assert (importlib.resources.files("antislip") / "py.typed").is_file()
assert (importlib.resources.files("antislip") / "_native.pyi").is_file()
print("ok", antislip.__version__)
"""


def test_the_wheel_installs_into_a_fresh_virtual_environment(tmp_path: pathlib.Path) -> None:
    wheel = os.environ.get("ANTISLIP_WHEEL")
    if not wheel:
        pytest.skip("ANTISLIP_WHEEL is not set (scripts/test-python.sh sets it to the wheel it built)")
    assert pathlib.Path(wheel).is_file(), wheel
    env_dir = tmp_path / "venv"
    venv.EnvBuilder(with_pip=True, clear=True).create(env_dir)
    python = env_dir / ("Scripts" if sys.platform == "win32" else "bin") / "python"
    install = subprocess.run(
        [str(python), "-m", "pip", "install", "--quiet", "--disable-pip-version-check", wheel],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert install.returncode == 0, install.stderr
    smoke = subprocess.run([str(python), "-c", SMOKE], capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert smoke.returncode == 0, smoke.stderr
    assert smoke.stdout.startswith("ok ")
