"""Helpers of the sweep tests: bit-for-bit comparison of sweep tables."""

from __future__ import annotations

from typing import Any

import numpy as np


def float_bits(column: Any) -> "tuple[np.ndarray, np.ndarray]":
    """(null mask, the 64 bits of every value, nulls as 0) of a float64
    Arrow column: equal bits mean equal floats, NaN payloads included."""
    import pyarrow as pa
    import pyarrow.compute as pc

    column = column.combine_chunks() if isinstance(column, pa.ChunkedArray) else column
    nulls = np.asarray(pc.is_null(column))
    values = np.asarray(column.fill_null(0.0), dtype=np.float64)
    return nulls, values.view(np.uint64)


def assert_tables_identical(a: Any, b: Any) -> None:
    """Two sweep tables hold the same columns, with the same types and
    nullability, and the same cells bit for bit (floats compared by their
    bits, so 0.1 + 0.2 against 0.3 fails and NaN equals only NaN)."""
    import pyarrow as pa

    assert a.schema.names == b.schema.names
    for fa, fb in zip(a.schema, b.schema):
        assert (fa.name, fa.type, fa.nullable) == (fb.name, fb.type, fb.nullable), (fa, fb)
    assert a.num_rows == b.num_rows
    for name in a.schema.names:
        ca, cb = a.column(name), b.column(name)
        if ca.type == pa.float64():
            na, va = float_bits(ca)
            nb, vb = float_bits(cb)
            assert np.array_equal(na, nb), f"column {name}: nulls differ"
            differ = np.flatnonzero(va != vb)
            assert differ.size == 0, f"column {name}: rows {differ[:10].tolist()} differ"
        else:
            assert ca.to_pylist() == cb.to_pylist(), f"column {name} differs"
