#!/usr/bin/env python3
"""The strategy comparison on the type-test programme in docs/results.md
(section "table"), rendered from the committed result file
docs/data/suite-comparison.json.

    python3 scripts/suite-comparison.py                       print the table from the data file
    python3 scripts/suite-comparison.py --run [--seeds N] [--jobs N] [--bin B]
                                                              re-run the comparison (tens of minutes), rewrite the file

The comparison is `antislip suite suites/en15595-style.toml --compare`
(the paper's STSMC implicit and explicit, SMC implicit and explicit, the
rule-based WSP and no WSP, each with ideal continuous actuation and with
pneumatic valves): too slow for the test script, which only checks that
the Markdown equals what this renders from the data file
(scripts/generated.py). The data file keeps the CLI's table cell by cell
with its provenance. Standard library only; every number comes from the CLI.
"""

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import provenance  # noqa: E402

ROOT = provenance.ROOT
PROGRAMME = "suites/en15595-style.toml"
DATA = "docs/data/suite-comparison.json"


def cells(line):
    return [c.strip() for c in line.strip().strip("|").split("|")]


def parse(markdown):
    """The CLI's Markdown: a table, then notes."""
    lines = markdown.strip("\n").splitlines()
    table = [l for l in lines if l.startswith("|")]
    notes = [l for l in lines if l.strip() and not l.startswith("|")]
    if len(table) < 3 or set(table[1].replace("|", "")) - set("-: "):
        raise SystemExit("suite-comparison.py: the CLI's Markdown has no table")
    return {"header": cells(table[0]), "rows": [cells(l) for l in table[2:]], "notes": notes}


def regenerate(cli, seeds=3, jobs=None):
    with tempfile.TemporaryDirectory() as tmp:
        table = Path(tmp) / "table.md"
        command = [cli, "suite", PROGRAMME, "--compare", "--seeds", str(seeds), "--markdown", str(table)]
        if jobs:
            command += ["--jobs", str(jobs)]
        started = time.monotonic()
        subprocess.run(command, check=True, cwd=ROOT, stdout=subprocess.DEVNULL)
        seconds = time.monotonic() - started
        text = table.read_text(encoding="utf-8")
    shown = " ".join(["antislip"] + command[1:-2])
    provenance.write(DATA, {
        "provenance": provenance.record(cli, shown, PROGRAMME, seconds),
        "seeds": seeds,
        **parse(text),
    })


def stale_inputs():
    return provenance.stale(provenance.read(DATA)["provenance"])


def render():
    data = provenance.read(DATA)
    header = data["header"]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(row) + " |" for row in data["rows"]]
    return {"table": "\n".join(lines + [""] + data["notes"])}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--run", action="store_true", help="re-run the comparison and rewrite the data file")
    parser.add_argument("--seeds", type=int, default=3, help="seeds per test (default 3)")
    parser.add_argument("--jobs", type=int, help="threads [default: every core]")
    parser.add_argument("--bin", default=os.environ.get("ANTISLIP_BIN")
                        or str(ROOT / "target" / "release" / "antislip"))
    args = parser.parse_args()
    if args.run:
        regenerate(args.bin, args.seeds, args.jobs)
    for warning in stale_inputs():
        print(f"warning: {warning}", file=sys.stderr)
    print(render()["table"])


if __name__ == "__main__":
    main()
