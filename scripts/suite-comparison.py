#!/usr/bin/env python3
"""Regenerates the README's strategy comparison on the type-test programme:
runs `antislip suite suites/en15595-style.toml --compare` (the paper's
STSMC implicit and explicit, SMC implicit and explicit, the rule-based WSP
and no WSP, each with ideal continuous actuation and with pneumatic valves)
and puts its Markdown table into README.md between the markers

    <!-- suite-comparison:begin -->  …  <!-- suite-comparison:end -->

    cargo build --release -p antislip-cli
    python3 scripts/suite-comparison.py [--seeds N] [--bin path/to/antislip] [--print]

--print writes the table to stdout and leaves README.md alone. Standard
library only; every number comes from the CLI.
"""

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PROGRAMME = ROOT / "suites" / "en15595-style.toml"
README = ROOT / "README.md"
BEGIN = "<!-- suite-comparison:begin -->"
END = "<!-- suite-comparison:end -->"


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=3, help="seeds per test (default 3)")
    parser.add_argument("--bin", default=str(ROOT / "target" / "release" / "antislip"))
    parser.add_argument("--print", action="store_true", help="print the table, do not edit README.md")
    args = parser.parse_args()

    with tempfile.TemporaryDirectory() as tmp:
        table = Path(tmp) / "table.md"
        command = [
            args.bin, "suite", str(PROGRAMME.relative_to(ROOT)), "--compare",
            "--seeds", str(args.seeds), "--markdown", str(table),
        ]
        subprocess.run(command, check=True, cwd=ROOT, stdout=subprocess.DEVNULL)
        text = table.read_text()
    if args.print:
        sys.stdout.write(text)
        return
    readme = README.read_text()
    if BEGIN not in readme or END not in readme:
        sys.exit(f"{README}: the markers {BEGIN} and {END} are missing")
    head, rest = readme.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    README.write_text(f"{head}{BEGIN}\n{text.rstrip()}\n{END}{tail}")
    print(f"{README.relative_to(ROOT)}: the comparison table is regenerated", file=sys.stderr)


if __name__ == "__main__":
    main()
