"""Reading the tables ``antislip sweep`` writes (Parquet, CSV), with a
warning when a table is partial."""

from __future__ import annotations

import importlib
import os
import pathlib
import warnings
from typing import Any, Dict, Optional, Tuple, Union

__all__ = ["PartialTableWarning", "read_table", "table_metadata"]

#: The metadata key that says whether a table is complete (``"true"``) or
#: holds only some of its sweep's runs (``"false"``: a checkpoint, or the
#: rows of an interrupted or failed-fast sweep). The CLI writes it.
COMPLETE_KEY = "antislip.complete"
#: The metadata key that holds the run count of the whole sweep.
RUNS_KEY = "antislip.runs"
#: How a partial CSV table starts (its first line, a comment).
PARTIAL_CSV_PREFIX = "# partial:"


class PartialTableWarning(UserWarning):
    """A table that holds only some of its sweep's runs: a checkpoint, or
    the rows of an interrupted or ``--fail-fast`` sweep. ``rows`` is how
    many it holds, ``runs`` the sweep's run count (``None`` when the table
    does not say), ``path`` the file."""

    def __init__(self, message: str, *, path: str, rows: int, runs: Optional[int]) -> None:
        super().__init__(message)
        self.path = path
        self.rows = rows
        self.runs = runs


def _arrow_parquet() -> Any:
    try:
        return importlib.import_module("pyarrow.parquet")
    except ImportError:
        raise ImportError(
            'Sweep tables need pyarrow, which antislip does not require: pip install "antislip[parquet]" '
            "(or pip install pyarrow pandas)"
        ) from None


def _kind(path: pathlib.Path) -> str:
    suffix = path.suffix.lower()
    if suffix in (".parquet", ".pq"):
        return "parquet"
    if suffix == ".csv":
        return "csv"
    from antislip.errors import ParameterError

    raise ParameterError(
        f"{path}: a sweep table is a .parquet or a .csv file, not {suffix or 'a file without an extension'}",
        parameter="path",
        range=".parquet, .csv",
    )


def table_metadata(path: Union[str, "os.PathLike[str]"]) -> Dict[str, str]:
    """The ``antislip.*`` metadata of a sweep table written by the CLI
    (``antislip.sweep``, ``antislip.version``, ``antislip.base``,
    ``antislip.digest``, ``antislip.runs``, ``antislip.complete``), as
    text. A Parquet file keeps them in its key-value metadata; a CSV file
    keeps none but its partial note, given as ``antislip.complete =
    "false"`` (and ``antislip.runs``) when it has one."""
    target = pathlib.Path(path)
    if _kind(target) == "parquet":
        # The file's key-value metadata, where the CLI writes them (pyarrow
        # writes a table's schema metadata there too).
        raw = _arrow_parquet().read_metadata(target).metadata or {}
        return {
            k.decode("utf-8", "replace"): v.decode("utf-8", "replace")
            for k, v in raw.items()
            if k.startswith(b"antislip.")
        }
    note = _csv_note(target)
    if note is None:
        return {}
    meta = {COMPLETE_KEY: "false"}
    if note[1] is not None:
        meta[RUNS_KEY] = str(note[1])
    return meta


def _csv_note(path: pathlib.Path) -> Optional[Tuple[Optional[int], Optional[int]]]:
    """(rows, runs) of a partial CSV's first line ``# partial: R of N runs
    …``, or ``None`` for a complete one."""
    with open(path, "rb") as f:
        first = f.readline().decode("utf-8", "replace")
    if not first.startswith(PARTIAL_CSV_PREFIX):
        return None
    words = first[len(PARTIAL_CSV_PREFIX) :].split()
    rows = runs = None
    if len(words) >= 3 and words[1] == "of":
        rows = int(words[0]) if words[0].isdigit() else None
        runs = int(words[2]) if words[2].isdigit() else None
    return rows, runs


def _warn_partial(path: pathlib.Path, rows: int, runs: Optional[int]) -> None:
    of = f"{rows} of {runs}" if runs is not None else f"{rows} of ? (the table does not say how many)"
    warnings.warn(
        PartialTableWarning(
            f"{path} is a partial table: {of} runs (a checkpoint, or an interrupted sweep): "
            "finish it with antislip sweep --resume",
            path=str(path),
            rows=rows,
            runs=runs,
        ),
        stacklevel=3,
    )


def read_table(path: Union[str, "os.PathLike[str]"], *, frame: str = "pandas") -> Any:
    """Reads a sweep table the CLI wrote (``antislip sweep -o X.parquet``
    or ``--csv X.csv``): a pandas DataFrame (``frame="polars"``: a polars
    DataFrame, ``"arrow"``: a ``pyarrow.Table``), one row per run, with the
    table's ``antislip.*`` metadata in ``DataFrame.attrs["antislip"]``
    (pandas) — see :func:`table_metadata`.

    A partial table (its metadata says ``antislip.complete = false``, or a
    CSV that starts with ``# partial: R of N runs``) is read, with a
    :class:`PartialTableWarning` saying how many of the sweep's runs it
    holds; ``warnings.simplefilter("error", PartialTableWarning)`` makes
    it an error. A table without completeness metadata (written by
    :meth:`Sweep.to_parquet`, or by another tool) is taken as it is.
    """
    if frame not in ("pandas", "polars", "arrow"):
        from antislip.errors import ParameterError

        raise ParameterError(
            f'frame must be "pandas", "polars" or "arrow", not {frame!r}',
            parameter="frame",
            range='"pandas", "polars", "arrow"',
        )
    target = pathlib.Path(path)
    kind = _kind(target)
    meta = table_metadata(target)
    if kind == "parquet":
        table = _arrow_parquet().read_table(target)
    else:
        csv = importlib.import_module("pyarrow.csv")
        skip = 1 if COMPLETE_KEY in meta else 0
        table = csv.read_csv(target, read_options=csv.ReadOptions(skip_rows=skip))
    if meta.get(COMPLETE_KEY) == "false":
        runs_text = meta.get(RUNS_KEY, "")
        runs = int(runs_text) if runs_text.isdigit() else None
        _warn_partial(target, table.num_rows, runs)
    if frame == "arrow":
        return table
    if frame == "polars":
        return importlib.import_module("polars").from_arrow(table)
    df = table.to_pandas()
    df.attrs["antislip"] = meta
    return df
