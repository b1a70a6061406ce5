"""The Python README's examples run: every ```python block of
crates/py/README.md, in order, in one namespace, from the repository root
(where its paths are relative to), except a block right after an
``<!-- not run: REASON -->`` comment. A block that raises fails with its
line number in the README; the values the README states are asserted
where it states them."""

from __future__ import annotations

import pathlib
import re
from typing import Any, Dict, List, Tuple

import pytest

HERE = pathlib.Path(__file__).resolve().parent
README = HERE.parent / "README.md"
REPO = HERE.parents[2]
FENCE = re.compile(r"^```(\w*)\s*$")
NOT_RUN = re.compile(r"^<!-- not run: .+ -->$")


def blocks(text: str) -> List[Tuple[int, str, bool]]:
    """(first line number, code, runs?) of every ```python block."""
    found = []
    lines = text.splitlines()
    i = 0
    while i < len(lines):
        m = FENCE.match(lines[i])
        if m and m.group(1):
            start = i + 1
            j = start
            while j < len(lines) and not lines[j].startswith("```"):
                j += 1
            if m.group(1) == "python":
                previous = next((lines[k] for k in range(i - 1, -1, -1) if lines[k].strip()), "")
                found.append((start + 1, "\n".join(lines[start:j]), not NOT_RUN.match(previous)))
            i = j + 1
        else:
            i += 1
    return found


def test_the_block_finder_sees_skips_and_language_tags() -> None:
    text = "\n".join([
        "```sh", "echo no", "```",
        "```python", "a = 1", "```",
        "<!-- not run: a cluster -->", "", "```python", "b = 2", "```",
        "```python", "c = 3", "```",
    ])
    assert blocks(text) == [(5, "a = 1", True), (10, "b = 2", False), (13, "c = 3", True)]


def test_the_readme_examples_run(monkeypatch: pytest.MonkeyPatch) -> None:
    found = blocks(README.read_text(encoding="utf-8"))
    runs = [b for b in found if b[2]]
    # The README's examples, not a README that lost its code blocks.
    assert len(runs) >= 6, f"only {len(runs)} runnable python blocks in {README}"
    monkeypatch.chdir(REPO)
    monkeypatch.setenv("MPLBACKEND", "Agg")
    namespace: Dict[str, Any] = {"__name__": "readme"}
    for line, code, run in found:
        if not run:
            continue
        try:
            exec(compile(code, f"{README}:{line}", "exec"), namespace)
        except Exception as error:  # noqa: BLE001 - reported with its place
            pytest.fail(f"the README's python block at line {line} raised {error!r}")
    # What the README says these give.
    assert namespace["scenario"].get("controller.stsmc.k1_sqrt_m_per_s") == 2000.0
    assert abs(namespace["slip"] - 1.2099) < 1e-4 and abs(namespace["mu"] - 0.2862) < 1e-4
    assert len(namespace["results"]) == len(namespace["variants"]) == 8
