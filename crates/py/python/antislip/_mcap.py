"""Reading the CLI's MCAP logs into numpy arrays (needs the ``mcap`` package)."""

from __future__ import annotations

import functools
import json
import os
import re
from typing import Any, Dict, List, Optional, Tuple, Union

import numpy as np
import numpy.typing as npt

from antislip import _native
from antislip.errors import LogError

__all__ = ["read_mcap", "read_mcap_metadata"]

_PathLike = Union[str, "os.PathLike[str]"]
_Array = npt.NDArray[Any]

# /axle{i}/{stream}, i = 1..n.
_AXLE_TOPIC = re.compile(r"/axle([1-9][0-9]*)/([^/]+)")


def _make_reader() -> Any:
    try:
        from mcap.reader import make_reader
    except ImportError as e:  # pragma: no cover - exercised only without mcap
        raise ImportError(
            "antislip.read_mcap needs the mcap package, which antislip does not "
            "require: pip install mcap"
        ) from e
    return make_reader


@functools.lru_cache(maxsize=None)
def _known_dtypes() -> Dict[str, Dict[str, str]]:
    """Each stream's fields and dtypes, from the simulator's sample types."""
    return _native._stream_dtypes()


def _inferred_dtype(schema: Dict[str, Any], field: str, values: List[Any]) -> Any:
    """The dtype of a field the simulator does not know (another tool's
    channel, a log of another version), from the schema and the values."""
    kind = schema.get("properties", {}).get(field, {}).get("type")
    if isinstance(kind, list):
        kind = next((k for k in kind if k != "null"), None)
    if kind == "boolean":
        return np.bool_
    if kind == "string":
        return np.str_
    present = [v for v in values if v is not None]
    if kind is None and present and all(isinstance(v, bool) for v in present):
        return np.bool_
    if kind is None and present and all(isinstance(v, str) for v in present):
        return np.str_
    # "number" or "integer": JSON keeps integers apart from floats (the
    # writer prints every float with a point or an exponent), so integer
    # fields (counters, indices, enum codes) come back as integers.
    if kind in (None, "number", "integer") and present and all(
        isinstance(v, int) and not isinstance(v, bool) for v in present
    ):
        return np.int64
    return np.float64


def _column(values: List[Any], dtype: Any) -> _Array:
    """The values as an array of ``dtype``; JSON's null (what the writer
    prints for NaN) is NaN, in a float array."""
    if np.dtype(dtype) == np.float64 or any(v is None for v in values):
        return np.array([np.nan if v is None else v for v in values], dtype=np.float64)
    return np.array(values, dtype=dtype)


def _columns(
    name: str, axles: List[List[Dict[str, Any]]], schema: Dict[str, Any], per_axle: bool
) -> Dict[str, _Array]:
    """The fields of one stream: 1-D for a car stream (one list of records),
    (samples, axles) for a per-axle stream (one list per axle)."""
    known = _known_dtypes().get(name, {})
    fields: List[str] = [f for f in known if any(f in r for records in axles for r in records)]
    for records in axles:
        for record in records:
            for key in record:
                if key not in fields:
                    fields.append(key)
    out: Dict[str, _Array] = {}
    for field in fields:
        values = [[record.get(field) for record in records] for records in axles]
        dtype = known.get(field) or _inferred_dtype(schema, field, [v for vs in values for v in vs])
        try:
            columns = [_column(vs, dtype) for vs in values]
        except (TypeError, ValueError, OverflowError) as e:
            raise LogError(f"stream {name}: field {field!r} does not hold {np.dtype(dtype).name} values: {e}") from e
        if per_axle:
            samples = len(columns[0]) if columns else 0
            out[field] = np.stack(columns, axis=1) if columns else np.empty((samples, 0))
        else:
            out[field] = columns[0]
    return out


def _topic(topic: str) -> Tuple[str, Optional[int]]:
    """The stream name of a topic and its axle (0-based; None for a car stream)."""
    axle = _AXLE_TOPIC.fullmatch(topic)
    if axle is not None:
        return axle.group(2), int(axle.group(1)) - 1
    name = topic.lstrip("/")
    if name in _native.AXLE_STREAMS:
        # A log written before the per-axle topics: one wheelset, /plant.
        return name, 0
    return name, None


def read_mcap(path: _PathLike) -> Dict[str, Dict[str, _Array]]:
    """The streams of an antislip MCAP log as numpy arrays, in the shape
    :meth:`Scenario.run` gives them (:attr:`RunResult.streams`).

    Returns ``{stream: {"time_s": times [s], field: array, ...}}``:

    - the car's streams ``"vehicle"``, ``"track"`` and ``"speed"`` (topics
      ``/vehicle``, ``/track``, ``/speed``; the last only in a log of a
      scenario with a reference-speed estimator), each field 1-D;
    - the per-axle streams ``"plant"``, ``"sensors"``, ``"estimator"`` and
      ``"controller"`` (topics ``/axle1/plant`` … ``/axle{n}/plant``), each
      field of shape (samples, axles), column i from ``/axle{i+1}/...``;

    in the order of :data:`antislip.STREAMS`, then any other topic of the
    log (named without its leading ``/``). ``time_s`` is the log time in
    whole nanoseconds divided by 1e9: the same float as the run's
    ``time_s``. Fields have the dtypes of the run's columns (from the
    simulator's sample types); JSON's ``null``, which the writer prints for
    NaN, is read back as NaN. A log written before the per-axle topics
    (``/plant``, …) reads as one axle.

    Raises :class:`antislip.LogError` when the file is not a readable MCAP
    log with JSON messages, or when its per-axle topics do not form a car
    (an axle missing, axles at different times), and
    :class:`FileNotFoundError` when it is missing.
    """
    make_reader = _make_reader()
    # (stream, axle or None) → records and log times [ns]
    rows: Dict[Tuple[str, Optional[int]], List[Dict[str, Any]]] = {}
    times: Dict[Tuple[str, Optional[int]], List[int]] = {}
    topics: Dict[Tuple[str, Optional[int]], str] = {}
    schemas: Dict[str, Dict[str, Any]] = {}
    with open(path, "rb") as f:
        try:
            reader = make_reader(f)
            for schema, channel, message in reader.iter_messages(log_time_order=True):
                if channel.message_encoding != "json":
                    raise LogError(
                        f"{os.fspath(path)}: channel {channel.topic} is encoded as "
                        f"{channel.message_encoding!r}, not JSON: not an antislip log"
                    )
                key = _topic(channel.topic)
                if topics.setdefault(key, channel.topic) != channel.topic:
                    raise LogError(
                        f"{os.fspath(path)}: both {topics[key]} and {channel.topic} hold "
                        f"the {key[0]} stream of axle {(key[1] or 0) + 1}"
                    )
                if key[0] not in schemas:
                    schemas[key[0]] = json.loads(schema.data) if schema is not None and schema.data else {}
                rows.setdefault(key, []).append(json.loads(message.data))
                times.setdefault(key, []).append(message.log_time)
        except LogError:
            raise
        except Exception as e:  # the mcap package raises several kinds
            raise LogError(f"{os.fspath(path)}: not a readable MCAP log: {e}") from e

    names: List[str] = [s for s in _native.STREAMS if any(k[0] == s for k in rows)]
    for other, _ in rows:
        if other not in names:
            names.append(other)
    streams: Dict[str, Dict[str, _Array]] = {}
    for name in names:
        car = (name, None) in rows
        axles = sorted(k[1] for k in rows if k[0] == name and k[1] is not None)
        if car and axles:
            raise LogError(
                f"{os.fspath(path)}: the {name} stream is both a car topic (/{name}) and a per-axle topic"
            )
        if car:
            keys: List[Tuple[str, Optional[int]]] = [(name, None)]
        else:
            if axles != list(range(len(axles))):
                missing = next(i for i in range(len(axles) + 1) if i not in axles)
                raise LogError(
                    f"{os.fspath(path)}: the log has {topics[(name, axles[-1])]} but no "
                    f"/axle{missing + 1}/{name}: the axles of a car are numbered 1..n"
                )
            keys = [(name, a) for a in axles]
        stamps = times[keys[0]]
        for key in keys[1:]:
            if times[key] != stamps:
                raise LogError(
                    f"{os.fspath(path)}: {topics[key]} has {len(times[key])} messages at other times "
                    f"than {topics[keys[0]]} ({len(stamps)}): the axles of a car are sampled together"
                )
        columns: Dict[str, _Array] = {"time_s": np.array(stamps, dtype=np.float64) / 1e9}
        columns.update(_columns(name, [rows[k] for k in keys], schemas.get(name, {}), per_axle=not car))
        streams[name] = columns
    return streams


def read_mcap_metadata(path: _PathLike) -> Dict[str, Dict[str, str]]:
    """The metadata records of an MCAP log (``{name: {key: value}}``): for an
    antislip log, the scenario text, the version and the summary metrics."""
    make_reader = _make_reader()
    out: Dict[str, Dict[str, str]] = {}
    with open(path, "rb") as f:
        try:
            for record in make_reader(f).iter_metadata():
                out[record.name] = dict(record.metadata)
        except Exception as e:
            raise LogError(f"{os.fspath(path)}: not a readable MCAP log: {e}") from e
    return out
