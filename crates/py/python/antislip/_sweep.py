"""Mapping a function over scenario variants on a thread or process pool."""

from __future__ import annotations

import concurrent.futures
import dataclasses
import importlib
import itertools
import multiprocessing
import os
import pathlib
import uuid
from typing import Any, Callable, Dict, Iterable, List, Mapping, NamedTuple, Optional, Tuple, TypeVar, Union

from antislip._native import RunResult, Scenario, __version__, _Sweep, _SweepBatch

__all__ = ["Column", "Sweep", "Variant", "grid", "run_summary", "sweep"]

T = TypeVar("T")


def run_summary(scenario: Scenario) -> RunResult:
    """Runs ``scenario`` without recording streams (metrics, warnings and
    stop reason only): the default function of :func:`sweep`."""
    return scenario.run(streams=False)


def grid(axes: Mapping[str, Iterable[Any]]) -> List[Dict[str, Any]]:
    """Every combination of the values of ``axes`` (dotted key → values), as
    change dicts for :meth:`Scenario.with_changes` or :func:`sweep`::

        grid({"seed": [1, 2], "controller.kind": ["smc", "stsmc"]})
        # [{"seed": 1, "controller.kind": "smc"}, {"seed": 1, ...}, ...]
    """
    keys = list(axes)
    values = [list(axes[k]) for k in keys]
    return [dict(zip(keys, combo)) for combo in itertools.product(*values)]


def sweep(
    base: Scenario,
    variants: Iterable[Union[Mapping[str, Any], Scenario]],
    func: Optional[Callable[[Scenario], T]] = None,
    *,
    pool: str = "thread",
    max_workers: Optional[int] = None,
    executor: Optional[concurrent.futures.Executor] = None,
) -> List[Any]:
    """Maps ``func`` over variants of ``base``, in parallel, in order.

    Each variant is a dict of changes (dotted keys, as for
    :meth:`Scenario.with_changes`, applied to ``base`` here, so a bad change
    raises before anything runs) or a :class:`Scenario` used as it is.
    ``func`` takes the scenario and returns anything; the default,
    :func:`run_summary`, runs it without streams.

    ``pool="thread"`` (the default) runs on a thread pool: runs release the
    GIL, so they proceed in parallel with no copying. ``pool="process"``
    uses worker processes (started with ``spawn``), for a ``func`` that
    spends its time in Python; ``func`` must then be picklable (a function
    defined at module level). ``max_workers`` defaults to the CPU count.

    ``executor`` runs the calls on an executor of yours instead, any
    :class:`concurrent.futures.Executor` (a pool you keep, or a Dask
    cluster's ``client.get_executor()``); it is used, not shut down, and
    ``pool`` and ``max_workers`` must then stay unset. Each variant is one
    task: for many short runs on a cluster, :class:`antislip.Sweep` batches
    them. Exceptions raised by ``func`` propagate (the first, in variant
    order).
    """
    scenarios = [v if isinstance(v, Scenario) else base.with_changes(dict(v)) for v in variants]
    fn: Callable[[Scenario], Any] = run_summary if func is None else func
    if executor is not None:
        if pool != "thread" or max_workers is not None:
            from antislip.errors import ParameterError

            raise ParameterError(
                "give either executor or pool/max_workers, not both: the executor decides where the runs go",
                parameter="executor",
            )
        return list(executor.map(fn, scenarios))
    owned: concurrent.futures.Executor
    if pool == "thread":
        owned = concurrent.futures.ThreadPoolExecutor(max_workers=max_workers)
    elif pool == "process":
        owned = concurrent.futures.ProcessPoolExecutor(
            max_workers=max_workers, mp_context=multiprocessing.get_context("spawn")
        )
    else:
        from antislip.errors import ParameterError

        raise ParameterError(
            f"pool must be \"thread\" or \"process\", not {pool!r}",
            parameter="pool",
            range='"thread" or "process"',
        )
    with owned:
        return list(owned.map(fn, scenarios))


# ------------------------------------------------------------------ Sweep


class Column(NamedTuple):
    """One column of a sweep's table: its ``name``, its ``type`` (``"int"``,
    ``"float"``, ``"bool"``, ``"text"``), its ``role`` (``"run"``: index,
    replication, seed, status, stop reason, final time; ``"parameter"``: a
    value the sweep sets; ``"metric"``) and whether it may hold nulls."""

    name: str
    type: str
    role: str
    nullable: bool


@dataclasses.dataclass(frozen=True)
class Variant:
    """One run of a sweep before it runs: its ``index``, ``replication``,
    the ``values`` the sweep sets (column → value), the scenario ``seed``,
    and the ``scenario`` to run — or ``None``, with ``error`` saying why
    these values make no valid scenario (the run is then a failed row)."""

    index: int
    replication: int
    values: Dict[str, Any]
    seed: int
    scenario: Optional[Scenario]
    error: Optional[str]


#: Runs per batch at most, when :meth:`Sweep.run` chooses: a batch lost with
#: its worker costs at most this many runs again, and progress moves at
#: least this often.
MAX_BATCH = 64

#: Batches per worker that :meth:`Sweep.run` aims at, so that workers that
#: finish early take more work (load balance) while each batch stays long
#: against the executor's per-task cost.
BATCHES_PER_WORKER = 4

#: Times a batch is submitted again when its task ends in an error that is
#: not antislip's (the executor's: a lost worker, a cancelled task, a
#: scheduler's own failure): :meth:`Sweep.run`'s default ``retries``. A run
#: is a function of the sweep and its index, so a batch run again gives the
#: same rows, bit for bit.
RETRIES = 2


class _Batch:
    """A native batch with the token Dask names its task by: the same sweep
    object and the same indices are the same task (runs are
    deterministic), without pickling the batch to hash it."""

    __slots__ = ("native", "token")

    def __init__(self, native: _SweepBatch, token: str) -> None:
        self.native = native
        self.token = token

    def __dask_tokenize__(self) -> Tuple[str, str, Tuple[int, ...]]:
        return ("antislip.SweepBatch", self.token, tuple(self.native.indices))

    def __reduce__(self) -> Tuple[Any, Tuple[_SweepBatch, str]]:
        return (_Batch, (self.native, self.token))


def _run(batch: _Batch) -> Tuple[Dict[str, Any], Dict[str, Any]]:
    """Runs one batch: the task every executor receives (a module-level
    function, so worker processes find it by name)."""
    return batch.native.run()


def _workers(executor: concurrent.futures.Executor) -> int:
    """How many tasks ``executor`` runs at once, as far as it tells."""
    client = getattr(executor, "_client", None)  # dask.distributed's ClientExecutor
    if client is not None:
        try:
            return max(1, int(sum(client.nthreads().values())))
        except Exception:  # a client that cannot answer: fall back
            pass
    workers = getattr(executor, "_max_workers", None)
    if isinstance(workers, int) and workers > 0:
        return workers
    return os.cpu_count() or 1


def _arrow() -> Any:
    try:
        pyarrow = importlib.import_module("pyarrow")
    except ImportError:
        raise ImportError(
            'Sweep tables need pyarrow, which antislip does not require: pip install "antislip[parquet]" '
            '(or "antislip[dask]" for clusters), or pip install pyarrow pandas'
        ) from None
    return pyarrow


class Sweep:
    """A sweep (model §12): a base scenario, axes whose product is a grid,
    random variables drawn from the sweep's seed and each run's index, and
    replications; one row per run, the same rows as ``antislip sweep``.

    Read it with :meth:`from_file`, :meth:`from_toml` or :meth:`from_dict`
    (the simulator validates it whole, every grid point's scenario
    included, before anything runs: a bad axis value raises
    :class:`ScenarioError` naming the file, the line and the key). Run it
    with :meth:`run` (a pandas or polars DataFrame), :meth:`to_arrow` or
    :meth:`to_parquet`, on this machine's cores or on any
    :class:`concurrent.futures.Executor` — a process pool, or a Dask
    cluster's ``client.get_executor()``::

        sweep = antislip.Sweep.from_file("sweeps/monte-carlo-lock.toml")
        df = sweep.run()                                  # every core here
        df = sweep.run(executor=client.get_executor())   # a Dask cluster
        df.groupby("law")["adhesion_utilisation"].describe()

    Runs go out in batches (lists of indices run in Rust without the GIL),
    so an executor's cost per task is paid once per batch. Rows are put in
    place by their index: a batch that a cluster runs twice (its worker
    died and Dask retried it) still gives each row once.
    """

    def __init__(self, native: _Sweep, text: Optional[str] = None) -> None:
        self._native = native
        self._text = text
        self._token = uuid.uuid4().hex

    # -- reading

    @staticmethod
    def from_file(path: Union[str, "os.PathLike[str]"]) -> "Sweep":
        """Reads and validates the sweep file at ``path`` (its ``base`` is
        relative to the file's folder)."""
        native = _Sweep.from_file(path)
        # Kept for the table's metadata, as the CLI keeps it (its --resume reads it back).
        return Sweep(native, pathlib.Path(path).read_text(encoding="utf-8"))

    @staticmethod
    def from_toml(
        text: str, file: str = "<string>", base_dir: Union[str, "os.PathLike[str]", None] = None
    ) -> "Sweep":
        """Parses and validates sweep TOML text; ``file`` names it in
        errors, ``base_dir`` (default: the current folder) is where a
        ``base`` path is relative to."""
        return Sweep(_Sweep.from_toml(text, file, base_dir), text)

    @staticmethod
    def from_dict(
        data: Mapping[str, Any], file: str = "<dict>", base_dir: Union[str, "os.PathLike[str]", None] = None
    ) -> "Sweep":
        """Validates a dict shaped as a sweep file (``{"base": "...",
        "axes": {"controller.kind": [...]}, "random": {...}, ...}``; a
        ``base`` may be a scenario dict, as ``Scenario.from_dict`` takes)."""
        return Sweep(_Sweep.from_dict(dict(data), file, base_dir))

    # -- what it is

    def __len__(self) -> int:
        return len(self._native)

    def __repr__(self) -> str:
        return repr(self._native)

    @property
    def file(self) -> str:
        """The sweep file (or ``"<string>"``, ``"<dict>"``)."""
        return self._native.file

    @property
    def name(self) -> str:
        return self._native.name

    @property
    def description(self) -> str:
        return self._native.description

    @property
    def seed(self) -> int:
        """The sweep's seed: with the run's index, it fixes every draw."""
        return self._native.seed

    @property
    def replications(self) -> int:
        """Runs per grid point."""
        return self._native.replications

    @property
    def grid_len(self) -> int:
        """Grid points (the product of the axes' lengths)."""
        return self._native.grid_len

    @property
    def base(self) -> Scenario:
        """The base scenario, the sweep's ``[set]`` applied."""
        return self._native.base

    @property
    def columns(self) -> List[Column]:
        """The table's columns, in order, typed."""
        return [Column(*c) for c in self._native.columns]

    def variant(self, index: int) -> Variant:
        """The run at ``index`` before it runs: its values, seed and scenario."""
        return Variant(*self._native.variant(index))

    def scenario(self, index: int) -> Scenario:
        """The scenario of the run at ``index``, to run it alone with its
        streams (``sweep.scenario(17).run()``): its metrics are the row's,
        bit for bit. Raises :class:`ScenarioError` when these values make no
        valid scenario (the row's ``status`` says the same)."""
        v = self.variant(index)
        if v.scenario is None:
            from antislip.errors import ScenarioError

            raise ScenarioError(
                f"{self.file}: run {index}: {v.error}", file=self.file, path="index", detail=v.error or ""
            )
        return v.scenario

    # -- running

    def batches(self, batch_size: Optional[int] = None, indices: Optional[Iterable[int]] = None,
                workers: int = 1) -> List[_SweepBatch]:
        """The runs at ``indices`` (default: all) in batches of
        ``batch_size`` (default: about :data:`BATCHES_PER_WORKER` per
        worker, at most :data:`MAX_BATCH` runs), each a picklable object
        whose ``run()`` returns its rows as columns: for a scheduler of your
        own."""
        chosen = list(range(len(self))) if indices is None else sorted({int(i) for i in indices})
        if batch_size is None:
            batch_size = min(MAX_BATCH, max(1, -(-len(chosen) // (BATCHES_PER_WORKER * max(1, workers)))))
        elif not (isinstance(batch_size, int) and batch_size >= 1):
            from antislip.errors import ParameterError

            raise ParameterError(
                f"batch_size must be an integer >= 1, not {batch_size!r}", parameter="batch_size", range=">= 1"
            )
        return [self._native.batch(chosen[i : i + batch_size]) for i in range(0, len(chosen), batch_size)]

    def to_arrow(
        self,
        executor: Optional[concurrent.futures.Executor] = None,
        *,
        batch_size: Optional[int] = None,
        indices: Optional[Iterable[int]] = None,
        progress: Optional[Callable[[int, int], None]] = None,
        retries: int = RETRIES,
    ) -> Any:
        """Runs the sweep (or the runs at ``indices``) and returns its rows
        as a ``pyarrow.Table`` with the CLI's Parquet schema, in index order
        (its metadata holds ``antislip.version`` and, for a sweep read from
        a file or text, ``antislip.sweep``: the text, as the CLI writes it).
        See :meth:`run` for ``executor``, ``batch_size``, ``progress`` and
        ``retries``."""
        pa = _arrow()
        if not (isinstance(retries, int) and not isinstance(retries, bool) and retries >= 0):
            from antislip.errors import ParameterError

            raise ParameterError(
                f"retries must be an integer >= 0, not {retries!r}", parameter="retries", range=">= 0"
            )
        pool: concurrent.futures.Executor = (
            concurrent.futures.ThreadPoolExecutor(max_workers=os.cpu_count() or 1) if executor is None else executor
        )
        futures: Dict[concurrent.futures.Future[Any], int] = {}
        try:
            batches = self.batches(batch_size, indices, workers=_workers(pool))
            total = sum(len(b) for b in batches)
            for j, b in enumerate(batches):
                futures[pool.submit(_run, _Batch(b, self._token))] = j
            parts: Dict[int, Tuple[Dict[str, Any], Dict[str, Any]]] = {}
            failures: Dict[int, int] = {}
            pending = set(futures)
            done = 0
            while pending:
                finished, pending = concurrent.futures.wait(pending, return_when=concurrent.futures.FIRST_COMPLETED)
                for future in finished:
                    j = futures[future]
                    outcome = self._outcome(future, j, failures, retries)
                    if outcome is None:  # the executor lost it: submitted again
                        again = pool.submit(_run, _Batch(batches[j], self._token))
                        futures[again] = j
                        pending.add(again)
                        continue
                    values, nulls = outcome
                    if [int(i) for i in values["index"]] != batches[j].indices:
                        from antislip.errors import InternalError

                        raise InternalError(f"batch {j} came back with rows other than the ones it was sent with")
                    if j not in parts:  # an executor that gives a batch twice: its rows are in already
                        parts[j] = (values, nulls)
                        done += len(batches[j])
                        if progress is not None:
                            progress(done, total)
        except BaseException:
            for f in futures:
                f.cancel()
            raise
        finally:
            if executor is None:
                pool.shutdown(wait=True, cancel_futures=True)
        return self._table(pa, [parts[j] for j in range(len(batches))], indices)

    @staticmethod
    def _outcome(
        future: concurrent.futures.Future[Any], j: int, failures: Dict[int, int], retries: int
    ) -> Optional[Tuple[Dict[str, Any], Dict[str, Any]]]:
        """Batch ``j``'s columns, or ``None`` when its task ended in an error
        of the executor's and may be submitted again (at most ``retries``
        times). antislip's own errors, and the executor's last one, are
        raised."""
        from antislip.errors import AntislipError

        try:
            columns: Tuple[Dict[str, Any], Dict[str, Any]] = future.result()
            return columns
        except AntislipError:
            raise
        except Exception:
            # Not a run's error (a variant that fails is a row, not an
            # exception): the executor lost the task, e.g. dask.distributed's
            # concurrent.futures adapter on a worker killed under it.
            failures[j] = failures.get(j, 0) + 1
            if failures[j] > retries:
                raise
            return None

    def _table(self, pa: Any, parts: List[Tuple[Dict[str, Any], Dict[str, Any]]],
               indices: Optional[Iterable[int]]) -> Any:
        """One Arrow table from the batches' columns, checked: every index
        asked for is there exactly once."""
        import numpy as np

        types = {"int": pa.int64(), "float": pa.float64(), "bool": pa.bool_(), "text": pa.string()}
        columns = self.columns
        arrays = []
        for c in columns:
            if c.type == "text":
                values: Any = [v for part in parts for v in part[0][c.name]]
            else:
                values = np.concatenate([part[0][c.name] for part in parts]) if parts else np.zeros(0)
            if any(c.name in part[1] for part in parts):
                mask = np.concatenate(
                    [part[1].get(c.name, np.zeros(len(part[0]["index"]), dtype=bool)) for part in parts]
                )
            else:
                mask = None
            if c.type == "text":
                arrays.append(pa.array(values, type=types[c.type]))
            else:
                arrays.append(pa.array(values, type=types[c.type], mask=mask))
        schema = pa.schema([pa.field(c.name, types[c.type], nullable=c.nullable) for c in columns])
        metadata = {"antislip.version": __version__}
        if self._text is not None:
            metadata["antislip.sweep"] = self._text
        table = pa.Table.from_arrays(arrays, schema=schema.with_metadata(metadata))
        got = table.column("index").to_numpy()
        wanted = np.arange(len(self)) if indices is None else np.array(sorted({int(i) for i in indices}), dtype=np.int64)
        order = np.argsort(got, kind="stable")
        if not np.array_equal(got[order], wanted):
            from antislip.errors import InternalError

            raise InternalError(
                f"the batches gave rows {got.tolist()[:20]}..., not each of the {len(wanted)} asked for exactly once"
            )
        return table.take(pa.array(order))

    def run(
        self,
        executor: Optional[concurrent.futures.Executor] = None,
        *,
        batch_size: Optional[int] = None,
        indices: Optional[Iterable[int]] = None,
        frame: str = "pandas",
        progress: Optional[Callable[[int, int], None]] = None,
        retries: int = RETRIES,
    ) -> Any:
        """Runs every variant and returns one row per run, in index order:
        a pandas DataFrame (``frame="polars"``: a polars DataFrame,
        ``"arrow"``: a ``pyarrow.Table``) with exactly the columns and
        types of ``antislip sweep``'s Parquet file, read back
        (``pandas.read_parquet`` gives the same frame).

        ``executor``: any :class:`concurrent.futures.Executor` — ``None``
        (a thread pool on every core: runs release the GIL), a
        ``ProcessPoolExecutor``, or ``client.get_executor()`` of a
        ``dask.distributed`` client. ``batch_size``: runs per task (default:
        about four tasks per worker, at most :data:`MAX_BATCH` runs).
        ``indices``: only these runs (each row is the same as in the whole
        sweep: its values come from the seed and its index). ``progress``
        is called with (rows done, rows in all) as batches finish.
        ``retries``: how often a batch whose task the executor lost (an
        exception that is not antislip's: a worker gone, a task cancelled
        under it) is submitted again before that exception is raised
        (default :data:`RETRIES`); a batch run again gives the same rows.

        A variant that fails (its draws make an invalid scenario, or the run
        panics) is a row whose ``status`` holds the error; metrics are then
        null.
        """
        if frame not in ("pandas", "polars", "arrow"):
            from antislip.errors import ParameterError

            raise ParameterError(
                f'frame must be "pandas", "polars" or "arrow", not {frame!r}',
                parameter="frame",
                range='"pandas", "polars", "arrow"',
            )
        table = self.to_arrow(executor, batch_size=batch_size, indices=indices, progress=progress, retries=retries)
        if frame == "arrow":
            return table
        if frame == "polars":
            return importlib.import_module("polars").from_arrow(table)
        return table.to_pandas()

    def to_parquet(
        self,
        path: Union[str, "os.PathLike[str]"],
        executor: Optional[concurrent.futures.Executor] = None,
        *,
        batch_size: Optional[int] = None,
        indices: Optional[Iterable[int]] = None,
        progress: Optional[Callable[[int, int], None]] = None,
        retries: int = RETRIES,
    ) -> Any:
        """Runs the sweep (as :meth:`run`) and writes its rows to the
        Parquet file ``path`` with the CLI's schema, atomically (a temporary
        file renamed: a failed sweep never leaves a half-written table).
        Returns the ``pyarrow.Table``."""
        _arrow()
        pq = importlib.import_module("pyarrow.parquet")
        table = self.to_arrow(executor, batch_size=batch_size, indices=indices, progress=progress, retries=retries)
        target = pathlib.Path(path)
        tmp = target.with_name(f".{target.name}.{os.getpid()}.tmp")
        try:
            pq.write_table(table, tmp)
            os.replace(tmp, target)
        finally:
            if tmp.exists():
                tmp.unlink()
        return table
