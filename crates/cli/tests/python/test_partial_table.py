"""antislip.read_table on tables the CLI wrote (issue 26 item 6): a
``--fail-fast`` sweep that stops at its first failed row leaves a partial
Parquet table and a partial CSV; reading either warns with the row and run
counts, a finished sweep's table does not warn.

Runs the built binary (ANTISLIP_BIN; skipped when it is unset) on the
Python tests' small sweep (crates/py/tests/data/sweep-small.toml: 200 runs,
about one in six a failed row).
"""

from __future__ import annotations

import os
import pathlib
import subprocess
import warnings

import pytest

antislip = pytest.importorskip("antislip")
pytest.importorskip("pyarrow")

REPO = pathlib.Path(__file__).resolve().parents[4]
SMALL = REPO / "crates" / "py" / "tests" / "data" / "sweep-small.toml"
BIN = os.environ.get("ANTISLIP_BIN")
pytestmark = pytest.mark.skipif(not BIN, reason="ANTISLIP_BIN is not set")


def _sweep(*args: str) -> subprocess.CompletedProcess:
    assert BIN is not None
    return subprocess.run([BIN, "sweep", str(SMALL), *args], capture_output=True, text=True, timeout=600)


def test_a_cli_partial_table_warns_in_python(tmp_path: pathlib.Path) -> None:
    out, csv = tmp_path / "t.parquet", tmp_path / "t.csv"
    done = _sweep("-o", str(out), "--csv", str(csv), "--fail-fast", "--jobs", "1")
    assert done.returncode == 1, done.stderr
    for path in (out, csv):
        with pytest.warns(antislip.PartialTableWarning) as caught:
            df = antislip.read_table(path)
        w = caught[0].message
        assert w.runs == 200, str(w)
        assert 0 < w.rows < 200 and w.rows == len(df), str(w)
    assert antislip.table_metadata(out)["antislip.complete"] == "false"


def test_a_finished_cli_table_does_not_warn(tmp_path: pathlib.Path) -> None:
    out = tmp_path / "t.parquet"
    done = _sweep("-o", str(out), "--replications", "1")
    assert done.returncode == 0, done.stderr
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        df = antislip.read_table(out)
    assert len(df) == 4
    assert antislip.table_metadata(out)["antislip.complete"] == "true"
