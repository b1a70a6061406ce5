"""Provenance of a committed result file (docs/data/*.json): the command
that made it, the software's version and commit, and a digest of its
inputs, so a reader can tell what the numbers are of and a check can tell
when the inputs have changed since. Used by the slow generators
(monte-carlo-results.py, suite-comparison.py). Standard library only.
"""

import datetime
import hashlib
import json
import re
import resource
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def git(*args):
    try:
        return subprocess.run(["git", *args], cwd=ROOT, check=True, capture_output=True,
                              text=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return None


def inputs(main_file):
    """The input file and every `../scenarios/*.toml` it names, sorted, as
    paths relative to the repository."""
    main_file = ROOT / main_file
    names = {main_file}
    for ref in re.findall(r"\"(\.\./scenarios/[\w.-]+\.toml)\"", main_file.read_text()):
        names.add((main_file.parent / ref).resolve())
    return sorted(str(p.relative_to(ROOT)) for p in names)


def digest(files):
    """sha256 over each file's path and bytes."""
    h = hashlib.sha256()
    for name in files:
        h.update(name.encode() + b"\0" + (ROOT / name).read_bytes() + b"\0")
    return h.hexdigest()


def record(cli, command, main_file, seconds, processor_seconds=None):
    """The provenance block of a result file: `seconds` of wall time and
    `processor_seconds` of the child processes' processor time (user +
    system), which says what the run costs when the machine was shared."""
    files = inputs(main_file)
    version = subprocess.run([cli, "--version"], check=True, capture_output=True,
                             text=True).stdout.strip()
    return {
        "command": command,
        "software": version,
        "commit": git("rev-parse", "HEAD"),
        # Changes to the code or the inputs not in that commit (the docs
        # being edited meanwhile do not count).
        "uncommitted_changes": bool(git("status", "--porcelain", "--untracked-files=no", "--",
                                        "crates", "Cargo.toml", "Cargo.lock", *files)),
        "inputs": files,
        "inputs_sha256": digest(files),
        "wall_time_s": None if seconds is None else round(seconds, 1),
        "processor_time_s": None if processor_seconds is None else round(processor_seconds, 1),
        "made_utc": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
    }


def stale(provenance):
    """Warnings when the inputs recorded in `provenance` changed since."""
    files = provenance["inputs"]
    missing = [f for f in files if not (ROOT / f).exists()]
    if missing:
        return [f"its inputs {', '.join(missing)} no longer exist: regenerate it"]
    if digest(files) != provenance["inputs_sha256"]:
        return [f"its inputs ({', '.join(files)}) changed since it was made "
                f"(commit {provenance['commit'][:10]}): regenerate it with "
                "`python3 scripts/generated.py --write --slow`"]
    return []


def write(path, data):
    path = ROOT / path
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(data, indent=1, ensure_ascii=False) + "\n", encoding="utf-8")
    tmp.replace(path)


def read(path):
    return json.loads((ROOT / path).read_text(encoding="utf-8"))


def sentence(provenance):
    """One line saying where the numbers come from."""
    dirty = " with uncommitted changes" if provenance.get("uncommitted_changes") else ""
    return (f"`{provenance['command']}` ({provenance['software']}, commit "
            f"{(provenance['commit'] or 'unknown')[:10]}{dirty}, {provenance['made_utc'][:10]}"
            + (f"; {provenance['wall_time_s']:.0f} s of wall time" if provenance.get("wall_time_s")
               is not None else "")
            + (f", {provenance['processor_time_s']:.0f} s of processor time"
               if provenance.get("processor_time_s") is not None else "")
            + ")")


def children_processor_seconds():
    """User + system processor time of this process's finished children, s."""
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime
