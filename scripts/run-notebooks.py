#!/usr/bin/env python3
"""Executes the example notebooks top to bottom with nbclient, on the
installed `antislip` package, as scripts/test-python.sh does; exits non-zero
when a cell raises (and prints that cell and its error).

    .venv/bin/python scripts/run-notebooks.py crates/py/examples/*.ipynb

Each notebook runs in its own folder (so relative paths work as in
Jupyter), in a fresh kernel of this interpreter, with the inline matplotlib
backend. The notebooks are committed without outputs: one that has some
fails here (clear them with `jupyter nbconvert --clear-output --inplace`,
or nbformat), so the repository holds no stale numbers or images.

Needs nbclient, nbformat and ipykernel (scripts/test-python.sh installs
them from crates/py/requirements-test.txt).
"""

from __future__ import annotations

import argparse
import os
import pathlib
import sys
import time

import nbformat
from nbclient import NotebookClient
from nbclient.exceptions import CellExecutionError


def outputs_left(nb: nbformat.NotebookNode) -> list:
    """The indices of the code cells that carry outputs or execution counts."""
    return [
        i
        for i, cell in enumerate(nb.cells)
        if cell.cell_type == "code" and (cell.get("outputs") or cell.get("execution_count") is not None)
    ]


def main() -> int:
    parser = argparse.ArgumentParser(description="Execute notebooks; fail on the first cell that raises.")
    parser.add_argument("notebooks", nargs="+", type=pathlib.Path)
    parser.add_argument("--timeout", type=int, default=900, help="seconds one cell may take (default 900)")
    parser.add_argument("--keep-outputs", type=pathlib.Path, default=None,
                        help="write each executed notebook into this folder (for looking at its plots)")
    args = parser.parse_args()
    # The kernel inherits the environment: an Agg backend set for the test
    # scripts would turn the notebooks' inline figures into warnings.
    os.environ.pop("MPLBACKEND", None)
    failed = 0
    for path in args.notebooks:
        nb = nbformat.read(path, as_version=4)
        nbformat.validate(nb)
        stale = outputs_left(nb)
        if stale:
            print(f"{path}: cells {stale} hold outputs; commit the notebook without them", file=sys.stderr)
            failed += 1
            continue
        client = NotebookClient(
            nb,
            kernel_name="python3",
            timeout=args.timeout,
            resources={"metadata": {"path": str(path.resolve().parent)}},
        )
        start = time.perf_counter()
        try:
            client.execute()
        except CellExecutionError as e:
            print(f"{path}: a cell failed\n{e}", file=sys.stderr)
            failed += 1
            continue
        images = sum(
            1
            for cell in nb.cells
            if cell.cell_type == "code"
            for out in cell.outputs
            if "image/png" in out.get("data", {})
        )
        print(f"{path}: {len(nb.cells)} cells ran in {time.perf_counter() - start:.1f} s, {images} figures")
        if args.keep_outputs is not None:
            args.keep_outputs.mkdir(parents=True, exist_ok=True)
            nbformat.write(nb, args.keep_outputs / path.name)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
