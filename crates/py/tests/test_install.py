"""The wheel installs into a fresh virtual environment and works there, as
scripts/test-python.sh builds it (ANTISLIP_WHEEL names the wheel)."""

from __future__ import annotations

import os
import pathlib
import re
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


def test_the_extras_are_declared_and_the_core_does_not_import_them() -> None:
    """`pip install "antislip[dask]"` brings dask[distributed], pyarrow and
    pandas; a plain `import antislip` imports none of them."""
    wheel = os.environ.get("ANTISLIP_WHEEL")
    if not wheel:
        pytest.skip("ANTISLIP_WHEEL is not set (scripts/test-python.sh sets it to the wheel it built)")
    import email.parser
    import zipfile

    with zipfile.ZipFile(wheel) as z:
        name = next(n for n in z.namelist() if n.endswith(".dist-info/METADATA"))
        metadata = email.parser.Parser().parsestr(z.read(name).decode())
    extras = set(metadata.get_all("Provides-Extra") or [])
    assert {"dask", "parquet"} <= extras, extras
    requires = metadata.get_all("Requires-Dist") or []

    def needs(extra: str) -> set:
        marker = re.compile(r"extra\s*==\s*['\"]" + extra + r"['\"]")
        return {re.split(r"[<>=; ]", r, maxsplit=1)[0] for r in requires if marker.search(r)}

    assert {"dask[distributed]", "pyarrow", "pandas"} <= needs("dask"), requires
    assert {"pyarrow", "pandas"} <= needs("parquet"), requires
    core = [r for r in requires if "extra ==" not in r]
    assert [r.split(">")[0] for r in core] == ["numpy"], core
    check = (
        "import sys, antislip; "
        "print(sorted(m for m in ('dask', 'distributed', 'pyarrow', 'pandas', 'polars') if m in sys.modules))"
    )
    done = subprocess.run([sys.executable, "-c", check], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "[]", done.stdout
