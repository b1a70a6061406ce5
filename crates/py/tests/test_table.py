"""antislip.read_table: the CLI's sweep tables read back, with a
PartialTableWarning on a partial one (issue 26 item 6).

The tables here are written by Python with the metadata keys and the CSV
note the CLI writes (crates/cli/src/results.rs: ``antislip.complete``,
``antislip.runs``; a partial CSV starts ``# partial: R of N runs of FILE``);
crates/cli/tests/python/test_partial_table.py reads tables the CLI itself
wrote.
"""

from __future__ import annotations

import pathlib
import warnings

import pytest

import antislip

pa = pytest.importorskip("pyarrow")
pq = pytest.importorskip("pyarrow.parquet")
pd = pytest.importorskip("pandas")


def _table(rows: int) -> "pa.Table":
    return pa.table(
        {
            "index": pa.array(range(rows), pa.int64()),
            "status": pa.array(["ok"] * rows, pa.string()),
            "stopping_distance_m": pa.array([100.0 + i for i in range(rows)], pa.float64()),
        }
    )


def _parquet(path: pathlib.Path, rows: int, meta: dict) -> pathlib.Path:
    table = _table(rows)
    pq.write_table(table.replace_schema_metadata(meta), path)
    return path


def test_a_partial_parquet_table_warns_with_its_counts(tmp_path: pathlib.Path) -> None:
    path = _parquet(tmp_path / "t.parquet", 7, {"antislip.complete": "false", "antislip.runs": "168"})
    with pytest.warns(antislip.PartialTableWarning, match=r"7 of 168 runs") as caught:
        df = antislip.read_table(path)
    w = caught[0].message
    assert isinstance(w, antislip.PartialTableWarning)
    assert (w.rows, w.runs, w.path) == (7, 168, str(path))
    assert str(path) in str(w) and "--resume" in str(w)
    # Read all the same: every row, the metadata kept.
    assert len(df) == 7
    assert list(df["stopping_distance_m"]) == [100.0 + i for i in range(7)]
    assert df.attrs["antislip"] == {"antislip.complete": "false", "antislip.runs": "168"}
    # The warning points at the caller, not at antislip's own module.
    assert pathlib.Path(caught[0].filename).name == "test_table.py"


def test_a_complete_table_and_one_without_metadata_do_not_warn(tmp_path: pathlib.Path) -> None:
    complete = _parquet(tmp_path / "c.parquet", 5, {"antislip.complete": "true", "antislip.runs": "5"})
    bare = _parquet(tmp_path / "b.parquet", 5, {})
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for path in (complete, bare):
            assert len(antislip.read_table(path)) == 5
    assert antislip.table_metadata(bare) == {}


def test_the_warning_can_be_made_an_error(tmp_path: pathlib.Path) -> None:
    path = _parquet(tmp_path / "t.parquet", 2, {"antislip.complete": "false", "antislip.runs": "9"})
    with warnings.catch_warnings():
        warnings.simplefilter("error", antislip.PartialTableWarning)
        with pytest.raises(antislip.PartialTableWarning, match="2 of 9"):
            antislip.read_table(path)


def test_a_partial_table_without_a_run_count_still_warns(tmp_path: pathlib.Path) -> None:
    path = _parquet(tmp_path / "t.parquet", 3, {"antislip.complete": "false"})
    with pytest.warns(antislip.PartialTableWarning, match=r"3 of \?") as caught:
        antislip.read_table(path)
    assert caught[0].message.runs is None


def test_a_partial_csv_warns_and_its_note_is_not_a_row(tmp_path: pathlib.Path) -> None:
    path = tmp_path / "t.csv"
    body = "index,status,stopping_distance_m\n0,ok,100.5\n1,ok,\n"
    path.write_text(
        "# partial: 2 of 168 runs of sweeps/x.toml (interrupted or stopped): finish it with antislip sweep --resume\n"
        + body
    )
    with pytest.warns(antislip.PartialTableWarning, match="2 of 168 runs") as caught:
        df = antislip.read_table(path)
    assert (caught[0].message.rows, caught[0].message.runs) == (2, 168)
    assert list(df.columns) == ["index", "status", "stopping_distance_m"]
    assert list(df["index"]) == [0, 1]
    assert df["stopping_distance_m"][0] == 100.5 and pd.isna(df["stopping_distance_m"][1])
    # The same rows as the complete file without the note, which does not warn.
    whole = tmp_path / "whole.csv"
    whole.write_text(body)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        pd.testing.assert_frame_equal(antislip.read_table(whole), df, check_like=False)


@pytest.mark.parametrize("frame", ["arrow", "polars"])
def test_every_frame_warns(tmp_path: pathlib.Path, frame: str) -> None:
    if frame == "polars":
        pytest.importorskip("polars")
    path = _parquet(tmp_path / "t.parquet", 4, {"antislip.complete": "false", "antislip.runs": "8"})
    with pytest.warns(antislip.PartialTableWarning, match="4 of 8"):
        table = antislip.read_table(path, frame=frame)
    assert len(table) == 4


def test_bad_arguments_are_refused(tmp_path: pathlib.Path) -> None:
    path = _parquet(tmp_path / "t.parquet", 1, {})
    with pytest.raises(antislip.ParameterError, match="frame"):
        antislip.read_table(path, frame="excel")
    other = tmp_path / "t.xlsx"
    other.write_bytes(b"")
    with pytest.raises(antislip.ParameterError, match=r"\.parquet or a \.csv"):
        antislip.read_table(other)


def test_a_python_written_sweep_table_reads_back_without_a_warning(tmp_path: pathlib.Path) -> None:
    sweep = antislip.Sweep.from_file(pathlib.Path(__file__).parent / "data" / "sweep-small.toml")
    path = tmp_path / "py.parquet"
    written = sweep.to_parquet(path, indices=range(3))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        df = antislip.read_table(path)
    pd.testing.assert_frame_equal(df, written.to_pandas())
