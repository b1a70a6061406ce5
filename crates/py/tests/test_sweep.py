"""antislip.Sweep: the simulator's sweep engine from Python (model §12).

The sweep of tests/data/sweep-small.toml: 2 laws × 2 first surfaces × 50
replications = 200 runs of 0.25 s, with a uniform and a normal draw per
replication (the normal one is negative about one time in six: failed rows).
"""

from __future__ import annotations

import concurrent.futures
import math
import multiprocessing
import pathlib
import pickle
import shutil
import subprocess

import numpy as np
import pytest

import antislip

from conftest import DATA
from sweeps import assert_tables_identical

pa = pytest.importorskip("pyarrow")
pd = pytest.importorskip("pandas")
pq = pytest.importorskip("pyarrow.parquet")

SMALL = DATA / "sweep-small.toml"
KIND, SURFACE = "controller.kind", "track.surface[0].preset"
SPEED_NOISE, WHEEL_NOISE = "sensors.speed_noise_m_s", "sensors.wheel_speed_noise_rad_s"


@pytest.fixture(scope="module")
def small() -> antislip.Sweep:
    return antislip.Sweep.from_file(SMALL)


@pytest.fixture(scope="module")
def table(small: antislip.Sweep) -> "pa.Table":
    """The whole sweep on the default thread pool: the reference table."""
    return small.to_arrow()


def test_the_sweep_numbers_its_runs_as_the_file_says(small: antislip.Sweep) -> None:
    assert (len(small), small.grid_len, small.replications, small.seed) == (200, 4, 50, 2024)
    names = [c.name for c in small.columns]
    # Run columns, the grid's axes in key order, the random variables in
    # key order, then the run's outcome and the metrics.
    assert names[:10] == [
        "index", "replication", KIND, SURFACE, SPEED_NOISE, WHEEL_NOISE,
        "seed", "status", "stop_reason", "final_time_s",
    ]
    roles = {c.name: c.role for c in small.columns}
    assert roles[KIND] == roles[WHEEL_NOISE] == "parameter" and roles["adhesion_utilisation"] == "metric"
    types = {c.name: c.type for c in small.columns}
    assert types[KIND] == "text" and types[SPEED_NOISE] == "float" and types["torque_increment_sign_changes"] == "int"
    # index = replication · grid + point, the last axis fastest.
    kinds, surfaces = ["stsmc", "smc"], ["dry-moving", "wet-moving"]
    for index in (0, 1, 2, 3, 6, 199):
        v = small.variant(index)
        r, point = divmod(index, 4)
        assert (v.index, v.replication) == (index, r)
        assert v.values[KIND] == kinds[point // 2] and v.values[SURFACE] == surfaces[point % 2]


def test_a_row_is_its_scenario_run_alone(small: antislip.Sweep, table: "pa.Table") -> None:
    """The row's metrics are the metrics of its scenario run on its own, bit
    for bit, and the scenario holds the row's values."""
    rows = table.to_pylist()
    ok = [r for r in rows if r["status"] == "ok"]
    for row in ok[:3] + ok[-2:]:
        scenario = small.scenario(row["index"])
        assert scenario.get(KIND) == row[KIND] and scenario.get(WHEEL_NOISE) == row[WHEEL_NOISE]
        assert scenario.seed == row["seed"]
        result = scenario.run(streams=False)
        assert result.stop_reason == row["stop_reason"]
        assert result.final_time_s == row["final_time_s"]
        for name in ("adhesion_utilisation", "rms_error_to_optimum_m_s", "max_slip_m_s", "distance_m"):
            assert np.float64(result.metrics[name]).tobytes() == np.float64(row[name]).tobytes(), name
        assert result.metrics["torque_increment_sign_changes"] == row["torque_increment_sign_changes"]


def test_draws_come_from_the_seed_and_the_index(small: antislip.Sweep, table: "pa.Table") -> None:
    # The same rows whether they run alone, in another order or another batch size.
    alone = small.to_arrow(indices=[150, 7, 3], batch_size=1)
    assert_tables_identical(alone, table.take(pa.array([3, 7, 150])))
    assert_tables_identical(antislip.Sweep.from_file(SMALL).to_arrow(batch_size=200), table)
    speed = np.asarray(table.column(SPEED_NOISE))
    wheel = np.asarray(table.column(WHEEL_NOISE))
    seeds = np.asarray(table.column("seed"))
    # Common random numbers: the 4 grid points of a replication share its
    # draws and its seed; replications differ.
    for values in (speed, wheel, seeds):
        per_replication = values.reshape(50, 4)
        assert (per_replication == per_replication[:, :1]).all()
        assert np.unique(per_replication[:, 0]).size == 50
    # The distributions the file asks for (the draws are fixed by the seed:
    # these bounds are 4 standard errors wide, not a coin toss).
    u, n = speed[::4], wheel[::4]
    assert u.min() >= 0.0 and u.max() < 0.02 and abs(u.mean() - 0.01) < 4 * 0.02 / math.sqrt(12 * 50)
    assert abs(n.mean() - 0.01) < 4 * 0.01 / math.sqrt(50) and 0.006 < n.std() < 0.014
    # Another seed, other draws.
    text = SMALL.read_text().replace("seed = 2024", "seed = 2025")
    other = antislip.Sweep.from_toml(text, "other.toml", base_dir=DATA)
    assert other.variant(0).values[SPEED_NOISE] != small.variant(0).values[SPEED_NOISE]
    assert other.variant(0).seed != small.variant(0).seed


def test_a_bad_draw_is_a_failed_row_not_a_crash(small: antislip.Sweep, table: "pa.Table") -> None:
    rows = table.to_pylist()
    bad = [r for r in rows if r[WHEEL_NOISE] < 0]
    good = [r for r in rows if r[WHEEL_NOISE] >= 0]
    assert bad and good
    assert all(r["status"] == "ok" for r in good)
    for r in bad:
        assert "wheel_speed_noise_rad_s" in r["status"]
        assert r["stop_reason"] is None and r["final_time_s"] is None and r["adhesion_utilisation"] is None
    assert small.variant(bad[0]["index"]).scenario is None
    with pytest.raises(antislip.ScenarioError, match="wheel_speed_noise_rad_s"):
        small.scenario(bad[0]["index"])


def test_a_bad_axis_value_refuses_before_anything_runs(tmp_path: pathlib.Path) -> None:
    text = SMALL.read_text().replace('["stsmc", "smc"]', '["stsmc", "pid"]')
    path = tmp_path / "bad.toml"
    path.write_text(text)
    shutil.copy(DATA / "short.toml", tmp_path / "short.toml")
    with pytest.raises(antislip.ScenarioError) as caught:
        antislip.Sweep.from_file(path)
    e = caught.value
    line = next(i for i, l in enumerate(text.splitlines(), 1) if '"pid"' in l)
    assert e.file == str(path) and e.line == line, (str(e), e.file, e.line)
    assert "controller.kind" in e.path and "pid" in str(e)
    with pytest.raises(antislip.ScenarioError, match="controller.kind"):
        antislip.Sweep.from_dict(
            {"base": "short.toml", "axes": {"controller.kind": ["stsmc", "pid"]}}, base_dir=DATA
        )
    with pytest.raises(antislip.ScenarioError, match="low"):
        antislip.Sweep.from_dict(
            {"base": "short.toml", "random": {"seed": {"distribution": "uniform", "low": 2.0, "high": 1.0}}},
            base_dir=DATA,
        )
    with pytest.raises(antislip.ScenarioError, match="out of range"):
        antislip.Sweep.from_file(SMALL).variant(200)


def test_frames_have_the_tables_columns_and_types(small: antislip.Sweep, table: "pa.Table", tmp_path: pathlib.Path) -> None:
    df = small.run(indices=range(40))
    part = table.slice(0, 40)
    assert list(df.columns) == part.schema.names
    pd.testing.assert_frame_equal(df, part.to_pandas(), check_exact=True)
    assert df["index"].dtype == np.int64 and df["adhesion_utilisation"].dtype == np.float64
    path = tmp_path / "rows.parquet"
    written = small.to_parquet(path, indices=range(40))
    assert_tables_identical(pq.read_table(path), written)
    assert pq.read_metadata(path).metadata[b"antislip.sweep"] == SMALL.read_bytes()
    assert_tables_identical(written, part)
    pd.testing.assert_frame_equal(pd.read_parquet(path), df, check_exact=True)
    assert not list(tmp_path.glob(".*tmp"))
    polars = pytest.importorskip("polars")
    pl = small.run(indices=range(40), frame="polars")
    assert pl.columns == part.schema.names and pl.height == 40
    assert pl.schema["index"] == polars.Int64 and pl.schema[KIND] == polars.String
    assert pl["adhesion_utilisation"].to_list() == part.column("adhesion_utilisation").to_pylist()
    with pytest.raises(antislip.ParameterError, match="frame"):
        small.run(frame="csv")
    with pytest.raises(antislip.ParameterError, match="batch_size"):
        small.run(batch_size=0)


def test_thread_and_process_pools_give_the_same_rows(small: antislip.Sweep, table: "pa.Table") -> None:
    with concurrent.futures.ThreadPoolExecutor(max_workers=3) as pool:
        assert_tables_identical(small.to_arrow(pool, batch_size=7), table)
    spawn = multiprocessing.get_context("spawn")
    with concurrent.futures.ProcessPoolExecutor(max_workers=2, mp_context=spawn) as pool:
        assert_tables_identical(small.to_arrow(pool, batch_size=25), table)
    seen: list = []
    small.to_arrow(batch_size=50, progress=lambda done, total: seen.append((done, total)))
    assert [d for d, _ in seen] == [50, 100, 150, 200] and {t for _, t in seen} == {200}


class LosingExecutor(concurrent.futures.ThreadPoolExecutor):
    """A thread pool that loses tasks as a cluster does: the first ``lose``
    submissions of each batch listed in ``batches`` (by their first index)
    end in ``error`` instead of running; every submission is counted."""

    def __init__(self, batches: set, lose: int, error: BaseException) -> None:
        super().__init__(max_workers=2)
        self.batches, self.lose, self.error = batches, lose, error
        self.submitted: dict = {}

    def submit(self, fn, /, *args, **kwargs):  # type: ignore[no-untyped-def]
        first = args[0].native.indices[0]
        self.submitted[first] = self.submitted.get(first, 0) + 1
        if first in self.batches and self.submitted[first] <= self.lose:
            lost: concurrent.futures.Future = concurrent.futures.Future()
            lost.set_exception(self.error)
            return lost
        return super().submit(fn, *args, **kwargs)


def test_a_batch_the_executor_loses_is_submitted_again(small: antislip.Sweep, table: "pa.Table") -> None:
    """Batches whose task ends in the executor's error (here the ValueError
    that dask.distributed's adapter raised on a killed worker, and a
    cancelled task) run again, up to ``retries`` times, and the table is
    the reference's row for row; one lost more often raises that error."""
    for error in (ValueError("not enough values to unpack (expected 3, got 2)"), concurrent.futures.CancelledError()):
        with LosingExecutor({0, 100}, 2, error) as pool:
            assert_tables_identical(small.to_arrow(pool, batch_size=25), table)
        assert pool.submitted == {i: 3 if i in (0, 100) else 1 for i in range(0, 200, 25)}
    with LosingExecutor({50}, 3, OSError("connection lost")) as pool, pytest.raises(OSError, match="connection lost"):
        small.to_arrow(pool, batch_size=25)
    assert pool.submitted[50] == 3
    with LosingExecutor({50}, 1, OSError("connection lost")) as pool, pytest.raises(OSError):
        small.run(pool, batch_size=25, retries=0)
    # antislip's own errors are not the executor's: raised at once.
    with LosingExecutor({0}, 1, antislip.InternalError("a run's error")) as pool, pytest.raises(antislip.InternalError):
        small.to_arrow(pool, batch_size=25)
    assert pool.submitted[0] == 1
    for bad in (-1, 1.5, True):
        with pytest.raises(antislip.ParameterError, match=r"retries must be an integer >= 0"):
            small.to_arrow(retries=bad)


def test_a_pickled_batch_needs_neither_the_sweep_file_nor_its_base(tmp_path: pathlib.Path, table: "pa.Table") -> None:
    """What a cluster worker gets: the variants themselves."""
    shutil.copy(SMALL, tmp_path / "sweep.toml")
    shutil.copy(DATA / "short.toml", tmp_path / "short.toml")
    sweep = antislip.Sweep.from_file(tmp_path / "sweep.toml")
    indices = list(range(0, 200, 9))
    batch = sweep.batches(indices=indices, batch_size=len(indices))[0]
    here = batch.run()
    data = pickle.dumps(batch)
    for f in tmp_path.iterdir():
        f.unlink()
    there = pickle.loads(data)
    assert there.indices == indices
    again = there.run()
    assert sorted(here[0]) == sorted(again[0]) and sorted(here[1]) == sorted(again[1])
    for name, values in here[0].items():
        if isinstance(values, list):
            assert values == again[0][name], name
        else:
            assert values.dtype == again[0][name].dtype and values.tobytes() == again[0][name].tobytes(), name
    for name, mask in here[1].items():
        assert np.array_equal(mask, again[1][name])
    assert here[0]["index"].tolist() == indices
    assert np.asarray(table.column("distance_m").fill_null(0.0))[indices].tobytes() == np.where(
        here[1].get("distance_m", np.zeros(len(indices), bool)), 0.0, here[0]["distance_m"]
    ).tobytes()


def test_the_cli_and_python_give_the_same_rows(cli: str, small: antislip.Sweep, table: "pa.Table", tmp_path: pathlib.Path) -> None:
    out = tmp_path / "cli.parquet"
    done = subprocess.run([cli, "sweep", str(SMALL), "-o", str(out)], capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    from_cli = pq.read_table(out)
    assert_tables_identical(from_cli, table)
    # The same file metadata: the sweep's text and the version (the CLI's --resume reads them).
    ours = tmp_path / "python.parquet"
    small.to_parquet(ours)

    def ours_only(path: pathlib.Path) -> dict:
        meta = pq.read_metadata(path).metadata or {}
        return {k.decode(): v.decode() for k, v in meta.items() if k.startswith(b"antislip.")}

    shared = {"antislip.sweep": SMALL.read_text(), "antislip.version": antislip.__version__}
    cli_meta = ours_only(out)
    assert {k: cli_meta.get(k) for k in shared} == shared
    # The CLI's table also says it is complete and of how many runs, and
    # holds what it was made from (the resolved base and the digest its
    # --resume checks, issue 26).
    assert cli_meta["antislip.complete"] == "true"
    assert cli_meta["antislip.runs"] == str(len(small))
    assert cli_meta["antislip.digest"] and "py-short" in cli_meta["antislip.base"]
    assert ours_only(ours) == shared
    # The CLI reads the file Python writes (it resumes it: nothing left to run).
    resumed = subprocess.run([cli, "sweep", str(SMALL), "-o", str(ours), "--resume"], capture_output=True, text=True, timeout=600)
    assert resumed.returncode == 0, resumed.stderr
    assert_tables_identical(pq.read_table(ours), table)
    pd.testing.assert_frame_equal(pd.read_parquet(out), small.run(), check_exact=True)
