#!/usr/bin/env python3
"""Checks every relative link in the repository's Markdown files.

    python3 scripts/check-links.py [FILE.md ...]

Fails (exit 1, one line per bad link: file, line, link, why) when a relative
link or image points at a file that does not exist in the repository, or at
a path outside it (`../shared/...` from a clone has no target), or when a
`#fragment` on a Markdown target names no heading of that file. Links with
a scheme (https:, mailto:) are not followed. Without arguments it checks
every tracked `*.md` file (`git ls-files`; every `*.md` under the root
outside target/ and .venv/ when git is not available). Standard library
only.
"""

import re
import subprocess
import sys
from pathlib import Path
from urllib.parse import unquote

ROOT = Path(__file__).resolve().parent.parent
SKIP_DIRS = {"target", ".venv", ".git", "node_modules"}

# [text](target "title") and ![alt](target); <target> allowed.
INLINE = re.compile(r"!?\[(?:[^\[\]]|\[[^\]]*\])*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
# [label]: target
REFERENCE = re.compile(r"^\s{0,3}\[[^\]]+\]:\s*<?(\S+?)>?(?:\s+.*)?$")
SCHEME = re.compile(r"^[a-zA-Z][a-zA-Z0-9+.-]*:(?!:)")
# rustdoc's intra-doc links in the crate READMEs (they are crate docs):
# `[`BrakeCylinder`](antislip_pneumatic::BrakeCylinder)`.
RUST_PATH = re.compile(r"^[A-Za-z_]\w*(::[A-Za-z_]\w*)+(\(\))?$")
FENCE = re.compile(r"^\s*(```|~~~)")


def markdown_files():
    try:
        out = subprocess.run(
            ["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard", "*.md", "**/*.md"],
            cwd=ROOT, check=True, capture_output=True, text=True,
        ).stdout
        files = sorted({ROOT / p for p in out.split("\0") if p})
        if files:
            return [f for f in files if f.exists()]
    except (OSError, subprocess.CalledProcessError):
        pass
    return sorted(
        p for p in ROOT.rglob("*.md") if not SKIP_DIRS.intersection(p.relative_to(ROOT).parts)
    )


def slug(heading):
    """GitHub's anchor for a heading: lower case, punctuation dropped,
    spaces to hyphens."""
    text = re.sub(r"`|\*\*|__", "", heading.strip()).lower()
    text = re.sub(r"[^\w\- ]", "", text)
    return text.replace(" ", "-")


def anchors(path, cache={}):
    if path not in cache:
        seen = {}
        found = set()
        in_fence = False
        for line in path.read_text(encoding="utf-8").splitlines():
            if FENCE.match(line):
                in_fence = not in_fence
                continue
            m = None if in_fence else re.match(r"^#{1,6}\s+(.*?)\s*#*\s*$", line)
            if m:
                base = slug(m.group(1))
                n = seen.get(base, 0)
                seen[base] = n + 1
                found.add(base if n == 0 else f"{base}-{n}")
            for a in re.findall(r"<a\s+(?:name|id)=\"([^\"]+)\"", line):
                found.add(a)
        cache[path] = found
    return cache[path]


def links(path):
    """(line number, target) of every link outside code."""
    in_fence = False
    previous_blank = True
    for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
        after_blank, previous_blank = previous_blank, not line.strip()
        if FENCE.match(line):
            in_fence = not in_fence
            continue
        if in_fence:
            continue
        text = re.sub(r"`[^`]*`", "", line)  # inline code is not a link
        for m in INLINE.finditer(text):
            yield number, m.group(1)
        # A reference definition cannot interrupt a paragraph.
        m = REFERENCE.match(text) if after_blank else None
        if m:
            yield number, m.group(1)


def check(path, root=ROOT):
    problems = []
    for number, target in links(path):
        if SCHEME.match(target) or target.startswith("//") or RUST_PATH.match(target):
            continue
        where = f"{path.relative_to(root)}:{number}: ({target})"
        file_part, _, fragment = target.partition("#")
        file_part = unquote(file_part.split("?", 1)[0])
        if file_part.startswith("/"):
            problems.append(f"{where}: an absolute path; use a path relative to {path.name}")
            continue
        resolved = (path.parent / file_part).resolve() if file_part else path
        try:
            resolved.relative_to(root)
        except ValueError:
            problems.append(f"{where}: leaves the repository ({resolved})")
            continue
        if not resolved.exists():
            problems.append(f"{where}: no such file in the repository ({resolved.relative_to(root)})")
            continue
        if fragment and resolved.suffix == ".md" and fragment not in anchors(resolved):
            problems.append(f"{where}: {resolved.relative_to(root)} has no heading #{fragment}")
    return problems


def self_test():
    """The checker on a small repository of known good and bad links: each
    bad one is reported, no good one is."""
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp).resolve() / "repo"
        (root / "docs").mkdir(parents=True)
        (root / "docs" / "fig.png").write_bytes(b"")
        (root / "docs" / "model.md").write_text("# Model\n\n## 7.1 Metrics (every run)\n\n## Notes\n\n## Notes\n")
        (root / "README.md").write_text("\n".join([
            "# Title",
            "[good](docs/model.md) ![img](docs/fig.png) [web](https://example.com/x.md)",
            "[anchor](docs/model.md#71-metrics-every-run) [second](docs/model.md#notes-1) [self](#title)",
            "`[code](nope.md)` [rust](antislip_sim::Scenario)",
            "```",
            "[fenced](nope.md)",
            "```",
            "[missing](docs/nope.md)",
            "[outside](../shared/SPEC.md)",
            "[bad anchor](docs/model.md#8-logs)",
            "",
            "[ref]: docs/gone.md",
        ]) + "\n")
        got = [p.split(": (", 1)[1].split(")", 1)[0] for p in check(root / "README.md", root)]
        want = ["docs/nope.md", "../shared/SPEC.md", "docs/model.md#8-logs", "docs/gone.md"]
        if got != want:
            print(f"check-links --self-test: reported {got}, expected {want}", file=sys.stderr)
            return 1
    print("check-links --self-test: the four bad links of the test repository reported, no good one")
    return 0


def main():
    if sys.argv[1:] == ["--self-test"]:
        return self_test()
    files = [Path(a).resolve() for a in sys.argv[1:]] or markdown_files()
    problems = []
    for path in files:
        problems += check(path)
    for p in problems:
        print(p, file=sys.stderr)
    if problems:
        print(f"check-links: {len(problems)} bad link(s) in {len(files)} Markdown file(s)", file=sys.stderr)
        return 1
    print(f"check-links: every relative link of {len(files)} Markdown file(s) resolves inside the repository")
    return 0


if __name__ == "__main__":
    sys.exit(main())
