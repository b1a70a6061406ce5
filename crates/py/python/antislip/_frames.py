"""Streams as pandas DataFrames (``RunResult.to_pandas``; needs pandas)."""

from __future__ import annotations

import importlib
from typing import Any, Dict, List, Mapping, Tuple

import numpy as np

__all__ = ["stream_frame"]


def stream_frame(columns: Mapping[str, "np.ndarray[Any, Any]"]) -> Any:
    """One stream (``{"time_s": ..., field: array}``) as a DataFrame indexed
    by ``time_s`` [s].

    A car stream (1-D fields) has one column per field. A per-axle stream
    (fields of shape (samples, axles)) has two column levels, ``"field"``
    and ``"axle"``, the axles numbered 1..n as in the log's topics
    (``/axle1/plant``): ``frame["slip_m_s"]`` has one column per axle,
    ``frame[("slip_m_s", 1)]`` is the leading axle's series and
    ``frame.xs(1, axis=1, level="axle")`` its table.
    """
    # Imported by name: pandas is optional and ships no type information.
    pd: Any = importlib.import_module("pandas")

    index = pd.Index(np.asarray(columns["time_s"]), name="time_s")
    fields = [(name, np.asarray(values)) for name, values in columns.items() if name != "time_s"]
    if not any(values.ndim == 2 for _, values in fields):
        return pd.DataFrame({name: values for name, values in fields}, index=index)
    data: Dict[Tuple[str, int], "np.ndarray[Any, Any]"] = {}
    for name, values in fields:
        if values.ndim != 2:
            raise ValueError(f"field {name!r} has shape {values.shape}: a per-axle stream needs (samples, axles)")
        for axle in range(values.shape[1]):
            data[(name, axle + 1)] = values[:, axle]
    keys: List[Tuple[str, int]] = list(data)
    frame = pd.DataFrame(data, index=index)
    frame.columns = pd.MultiIndex.from_tuples(keys, names=["field", "axle"])
    return frame
