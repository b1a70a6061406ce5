#!/usr/bin/env python3
"""Keeps every generated table in the Markdown equal to what its script
prints now.

A generated table sits between two markers, the first naming its script
and section:

    <!-- begin generated: scripts/paper-results.py --section standstill -->
    | … the table … |
    <!-- end generated -->

    python3 scripts/generated.py --check            fail on any region that differs
    python3 scripts/generated.py --write            rewrite the regions
    python3 scripts/generated.py --write --slow     re-run the slow generators first

Two kinds of generator:

- fast ones (`paper-results.py`, `vehicle-results.py`: single runs of the
  shipped scenarios) are re-run by --check and --write with the binary of
  --bin, $ANTISLIP_BIN or target/release/antislip (./test.sh passes the
  debug CLI that cargo test built: its numbers are bit-identical to a
  release build's);
- slow ones (`monte-carlo-results.py`: the issue-15 4200-run sweep;
  `suite-comparison.py`: every law of the controller crate on the type-test
  programme, ideal and through valves, and over the 14 000-run
  Monte-Carlo sweep `sweeps/monte-carlo-laws.toml`) are
  rendered from their committed result file (docs/data/*.json, which
  records the command, the software version and commit and a digest of the
  inputs). --check compares the regions with what the script renders from
  that file and warns when the inputs' digest no longer matches; --slow
  re-runs them (minutes to tens of minutes) and rewrites the file.

After other changes move numbers, ONE command regenerates everything:

    cargo build --release -p antislip-cli && python3 scripts/generated.py --write --slow

Standard library only.
"""

import argparse
import difflib
import importlib.util
import os
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
MARKER = re.compile(
    r"<!-- begin generated: (?P<script>scripts/[\w.-]+\.py) --section (?P<section>[\w-]+) -->\n"
    r"(?P<body>.*?)"
    r"<!-- end generated -->",
    re.S,
)
BEGIN = re.compile(r"<!-- begin generated:")


def load(script):
    """The generator module `scripts/NAME.py`."""
    path = ROOT / script
    if not path.exists():
        raise SystemExit(f"{script}: no such generator")
    spec = importlib.util.spec_from_file_location(path.stem.replace("-", "_"), path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def documents():
    """Every Markdown file of the repository (tracked or new, not ignored;
    without git: every one outside target/ and .venv/)."""
    try:
        out = subprocess.run(
            ["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard", "*.md", "**/*.md"],
            cwd=ROOT, check=True, capture_output=True, text=True,
        ).stdout
        files = sorted({ROOT / p for p in out.split("\0") if p and (ROOT / p).exists()})
        if files:
            return files
    except (OSError, subprocess.CalledProcessError):
        pass
    skip = {"target", ".venv", ".git", "node_modules"}
    return sorted(p for p in ROOT.rglob("*.md") if not skip.intersection(p.relative_to(ROOT).parts))


def regions(text, path):
    found = list(MARKER.finditer(text))
    if len(found) != len(BEGIN.findall(text)):
        raise SystemExit(
            f"{path.relative_to(ROOT)}: a `<!-- begin generated: scripts/X.py --section Y -->` "
            "marker without its `<!-- end generated -->`, or with a malformed name"
        )
    return found


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    mode = parser.add_mutually_exclusive_group(required=True)
    mode.add_argument("--check", action="store_true", help="fail when a region differs")
    mode.add_argument("--write", action="store_true", help="rewrite the regions")
    parser.add_argument("--slow", action="store_true",
                        help="with --write: re-run the slow generators and rewrite their data files")
    parser.add_argument("--bin", default=os.environ.get("ANTISLIP_BIN")
                        or str(ROOT / "target" / "release" / "antislip"),
                        help="the antislip binary [default: $ANTISLIP_BIN or target/release/antislip]")
    parser.add_argument("--only", action="append", metavar="scripts/X.py",
                        help="only the regions of this generator (repeatable)")
    args = parser.parse_args()
    if args.slow and not args.write:
        parser.error("--slow goes with --write")

    docs = {p: p.read_text(encoding="utf-8") for p in documents()}
    wanted = {}
    for path, text in docs.items():
        for m in regions(text, path):
            wanted.setdefault(m["script"], set()).add(m["section"])
    if not wanted:
        raise SystemExit("generated.py: no generated region in any Markdown file")

    if args.only:
        unknown = set(args.only) - set(wanted)
        if unknown:
            raise SystemExit(f"--only {', '.join(sorted(unknown))}: no region names it; "
                             f"the generators: {', '.join(sorted(wanted))}")
        wanted = {k: v for k, v in wanted.items() if k in args.only}
    tables = {}
    for script in sorted(wanted):
        module = load(script)
        if hasattr(module, "render"):
            if args.slow:
                print(f"generated.py: running {script} (slow) with {args.bin}", file=sys.stderr)
                module.regenerate(args.bin)
            for warning in module.stale_inputs():
                print(f"warning: {script}: {warning}", file=sys.stderr)
            made = module.render()
        else:
            print(f"generated.py: running {script} with {args.bin}", file=sys.stderr)
            made = module.sections(args.bin)
        missing = wanted[script] - set(made)
        if missing:
            raise SystemExit(f"{script} has no section {', '.join(sorted(missing))}; it has {', '.join(made)}")
        tables[script] = made

    stale = 0
    for path, text in docs.items():
        def replace(m):
            nonlocal stale
            if m["script"] not in tables:
                return m.group(0)
            new = tables[m["script"]][m["section"]].rstrip("\n") + "\n"
            if m["body"] != new:
                stale += 1
                where = f"{path.relative_to(ROOT)}: {m['script']} --section {m['section']}"
                if args.check:
                    diff = difflib.unified_diff(
                        m["body"].splitlines(), new.splitlines(),
                        f"{where} (in the file)", f"{where} (printed now)", lineterm="", n=0)
                    print("\n".join(diff), file=sys.stderr)
                else:
                    print(f"generated.py: {where}: rewritten", file=sys.stderr)
            return m.group(0)[: m.start("body") - m.start()] + new + "<!-- end generated -->"
        new_text = MARKER.sub(replace, text)
        if args.write and new_text != text:
            path.write_text(new_text, encoding="utf-8")

    count = sum(1 for t in docs.values() for m in MARKER.finditer(t) if m["script"] in tables)
    if args.check and stale:
        print(f"\ngenerated.py: {stale} of {count} generated table(s) differ from what their scripts "
              "print now: run `python3 scripts/generated.py --write` (and commit)", file=sys.stderr)
        return 1
    if args.write:
        print(f"generated.py: {count} generated table(s), {stale} rewritten")
    else:
        print(f"generated.py: all {count} generated table(s) are what their scripts print now")
    return 0


if __name__ == "__main__":
    sys.exit(main())
