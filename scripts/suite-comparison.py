#!/usr/bin/env python3
"""The strategy comparison of docs/results.md (issue 24): every law of the
controller crate on the type-test programme, with ideal actuation and
through WSP valves, and over the Monte-Carlo noise; rendered from the
committed result files docs/data/suite-comparison.json and
docs/data/monte-carlo-laws.json.

    python3 scripts/suite-comparison.py                       print the tables from the data files
    python3 scripts/suite-comparison.py --run [--seeds N] [--jobs N] [--bin B]
                                                              re-run both (about half an hour), rewrite the files

The comparison is two commands:

- `antislip suite suites/en15595-style.toml --compare --seeds 3`: the
  programme (5 tests) for every law x {ideal, pneumatic}
  (crates/cli/src/suite.rs, `strategies()`);
- `antislip sweep sweeps/monte-carlo-laws.toml`: every law x the seven
  surface sequences x 200 noisy seeds on the paper's single wheelset
  (14 000 runs), summarised by law and by law and surface.

Too slow for the test script, which only checks that the Markdown equals
what this renders from the data files (scripts/generated.py); ONE command
re-runs both and rewrites every table:

    cargo build --release -p antislip-cli
    python3 scripts/generated.py --write --slow --only scripts/suite-comparison.py

Sections: `table` (the CLI's own table: worst seed per test against the
programme's criteria), `strategies` (per law and actuation, over every run
of the programme), `monte-carlo` (per law over the sweep), `monte-carlo-tracks`
(per law and surface sequence), `provenance` (the commands, their wall
times). The data files keep the CLI's table cell by cell, each run's
metrics and the sweep's summaries, with their provenance. Standard library
only; every number comes from the CLI.
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import provenance  # noqa: E402

ROOT = provenance.ROOT
PROGRAMME = "suites/en15595-style.toml"
DATA = "docs/data/suite-comparison.json"
SWEEP = "sweeps/monte-carlo-laws.toml"
MC_DATA = "docs/data/monte-carlo-laws.json"
# The metrics kept per run of the programme (columns of its rows).
METRICS = [
    "stopping_distance_extension",
    "adhesion_utilisation",
    "wheel_lock_time_above_cut_out_s",
    "vented_air_normal_litres",
    "valve_switchings",
    "torque_total_variation_per_s",
    "max_slip_m_s",
]
MC_METRICS = "adhesion_utilisation,max_slip_m_s,wheel_lock_time_above_cut_out_s,torque_total_variation_per_s"
# The sweep's law cases, as the tables name them (the labels of `--compare`).
MC_LAWS = [
    ("stsmc-implicit", "STSMC, implicit (paper)"),
    ("stsmc-explicit", "STSMC, explicit (paper)"),
    ("smc-implicit", "SMC, implicit"),
    ("smc-explicit", "SMC, explicit"),
    ("rule-based", "rule-based WSP"),
    ("rule-based-full", "rule-based WSP, full phases"),
    ("perturbation-es", "perturbation ES"),
    ("sliding-mode-es", "sliding-mode ES"),
    ("disturbance-observer", "disturbance observer"),
    ("none", "no WSP"),
]
MC_TRACKS = ["paper", "drop", "polach", "metro", "ice", "dry-low-dry", "wet"]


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


def runs_of(compare_json):
    """Per strategy, each test's runs with the metrics of METRICS (None
    where a run has no value: no stop, a failed run), and which tests judge
    the utilisation (the programme skips it on sudden-change)."""
    out = []
    for s in compare_json:
        tests = []
        for t in s["tests"]:
            judged = {c["metric"] for c in t["criteria"]}
            tests.append({
                "name": t["name"],
                "judged": sorted(judged),
                "runs": [{
                    "seed": r["seed"],
                    "status": r["status"],
                    **{m: r["metrics"].get(m) for m in METRICS},
                } for r in t["rows"]],
            })
        out.append({"law": s["strategy"]["law"], "actuation": s["strategy"]["actuation"],
                    "set": s["strategy"]["set"], "wall_s": s["wall_s"], "tests": tests})
    return out


# The CLI's raw outputs, kept (git-ignored) until the next run: the
# programme's JSON is tens of MB, the sweep's table a few.
RAW = ROOT / "target" / "suite-comparison"


def run_compare(cli, seeds, jobs):
    RAW.mkdir(parents=True, exist_ok=True)
    table, raw = RAW / "table.md", RAW / "compare.json"
    command = [cli, "suite", PROGRAMME, "--compare", "--seeds", str(seeds), "--json",
               "--markdown", str(table)]
    if jobs:
        command += ["--jobs", str(jobs)]
    started, cpu = time.monotonic(), provenance.children_processor_seconds()
    with open(raw, "w", encoding="utf-8") as out:
        subprocess.run(command, check=True, cwd=ROOT, stdout=out)
    seconds = time.monotonic() - started
    write_compare(cli, seeds, seconds, provenance.children_processor_seconds() - cpu)
    return seconds


def write_compare(cli, seeds, seconds, processor_seconds=None):
    """The data file from the raw outputs of `run_compare`."""
    text = (RAW / "table.md").read_text(encoding="utf-8")
    out = json.loads((RAW / "compare.json").read_text(encoding="utf-8"))
    shown = f"antislip suite {PROGRAMME} --compare --seeds {seeds}"
    provenance.write(DATA, {
        "provenance": provenance.record(cli, shown, PROGRAMME, seconds, processor_seconds),
        "seeds": seeds,
        **parse(text),
        "strategies": runs_of(out),
    })


def run_sweep(cli, jobs, replications=None):
    RAW.mkdir(parents=True, exist_ok=True)
    parquet = RAW / "monte-carlo-laws.parquet"
    if parquet.exists():
        parquet.unlink()
    command = [cli, "sweep", SWEEP, "-o", str(parquet)]
    if replications:
        command += ["--replications", str(replications)]
    if jobs:
        command += ["--jobs", str(jobs)]
    started, cpu = time.monotonic(), provenance.children_processor_seconds()
    subprocess.run(command, check=True, cwd=ROOT, stdout=subprocess.DEVNULL)
    seconds = time.monotonic() - started
    write_sweep(cli, seconds, replications, provenance.children_processor_seconds() - cpu)
    return seconds


def write_sweep(cli, seconds, replications=None, processor_seconds=None):
    """The data file from the table of `run_sweep`."""
    parquet = RAW / "monte-carlo-laws.parquet"

    def summary(*by):
        args = [cli, "summarise", str(parquet), "--metrics", MC_METRICS, "--json"]
        for b in by:
            args += ["--by", b]
        return json.loads(subprocess.run(args, check=True, cwd=ROOT, capture_output=True,
                                         text=True).stdout)
    by_law, by_track = summary("law"), summary("law", "track")
    fewer = f" --replications {replications}" if replications else ""
    shown = (f"antislip sweep {SWEEP}{fewer} -o monte-carlo-laws.parquet && antislip summarise "
             f"monte-carlo-laws.parquet --metrics {MC_METRICS} --json --by law [--by track]")
    for g in by_law + by_track:  # the run indices of locked runs: not drawn, long
        g.pop("locked_indices", None)
    provenance.write(MC_DATA, {
        "provenance": provenance.record(cli, shown, SWEEP, seconds, processor_seconds),
        "by_law": by_law,
        "by_law_track": by_track,
    })
    return seconds


def regenerate(cli, seeds=3, jobs=None, replications=None):
    """Re-runs the programme for every strategy and the Monte-Carlo sweep
    (its file's 200 replications unless `replications`), rewriting both
    data files."""
    a = run_compare(cli, seeds, jobs)
    print(f"suite-comparison.py: the programme for every strategy: {a:.0f} s", file=sys.stderr)
    b = run_sweep(cli, jobs, replications)
    print(f"suite-comparison.py: the Monte-Carlo sweep: {b:.0f} s (together {a + b:.0f} s)",
          file=sys.stderr)


NOT_RUN = ("Not run yet with every law: `python3 scripts/generated.py --write --slow --only "
           "scripts/suite-comparison.py` writes it.")


def stale_inputs():
    out = provenance.stale(provenance.read(DATA)["provenance"])
    if (ROOT / MC_DATA).exists():
        out += provenance.stale(provenance.read(MC_DATA)["provenance"])
    return out


def fmt(x, spec, scale=1.0):
    return "–" if x is None else format(scale * x, spec)


def pct(x):
    return "–" if x is None else f"{100 * x:+.1f} %"


def strategies_table(data):
    lines = [
        "| law | actuation | criteria passed | extension, median / worst | utilisation, median / worst "
        "| runs locked above cut-out | lock above cut-out, max [s] | vented air, median / max [NL] "
        "| valve switchings, median / max | torque variation, median [kN·m/s] |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    passed = {(r[0], r[1]): r[2] for r in data["rows"]}
    for s in data["strategies"]:
        runs = [r for t in s["tests"] for r in t["runs"]]
        judged = [r for t in s["tests"] if "adhesion_utilisation" in t["judged"] for r in t["runs"]]

        def values(metric, rows=runs):
            return [r[metric] for r in rows if r[metric] is not None]

        ext = values("stopping_distance_extension")
        no_stop = sum(1 for r in runs if r["stopping_distance_extension"] is None)
        util = values("adhesion_utilisation", judged)
        lock = values("wheel_lock_time_above_cut_out_s")
        air = values("vented_air_normal_litres")
        sw = values("valve_switchings")
        tv = values("torque_total_variation_per_s")
        med = lambda v: statistics.median(v) if v else None  # noqa: E731
        worst_ext = "no stop" if no_stop else pct(max(ext) if ext else None)
        lines.append(
            f"| {s['law']} | {s['actuation']} | {passed.get((s['law'], s['actuation']), '–')} "
            f"| {pct(med(ext))} / {worst_ext} "
            f"| {fmt(med(util), '.3f')} / {fmt(min(util) if util else None, '.3f')} "
            f"| {sum(1 for x in lock if x > 0)}/{len(runs)} | {fmt(max(lock) if lock else None, '.2f')} "
            f"| {fmt(med(air), '.0f')} / {fmt(max(air) if air else None, '.0f')} "
            f"| {fmt(med(sw), '.0f')} / {fmt(max(sw) if sw else None, '.0f')} "
            f"| {fmt(med(tv), '.1f', 1e-3)} |")
    return "\n".join(lines)


def quantiles(group):
    return {q["metric"]: q for q in group["quantiles"]}


def mc_table(mc):
    groups = {dict(g["key"])["law"]: g for g in mc["by_law"]}
    if set(groups) != {law for law, _ in MC_LAWS}:
        raise SystemExit(f"{MC_DATA}: laws {sorted(groups)}, expected {[l for l, _ in MC_LAWS]}")
    lines = [
        "| law | runs | failed | locked above cut-out | utilisation p5 / median / p95 "
        "| lock above cut-out p95 / max [s] | largest slip, median / max [m/s] "
        "| torque variation, median [kN·m/s] |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for law, name in MC_LAWS:
        g = groups[law]
        q = quantiles(g)
        u, s, lk, tv = (q[m] for m in ("adhesion_utilisation", "max_slip_m_s",
                                       "wheel_lock_time_above_cut_out_s", "torque_total_variation_per_s"))
        lines.append(
            f"| {name} | {g['runs']} | {g['failed']} | {g['locked']} ({100 * g['locked'] / g['runs']:.1f} %) "
            f"| {u['p5']:.3f} / {u['median']:.3f} / {u['p95']:.3f} | {lk['p95']:.2f} / {lk['max']:.2f} "
            f"| {s['median']:.2f} / {s['max']:.2f} | {1e-3 * tv['median']:.1f} |")
    return "\n".join(lines)


def mc_tracks_table(mc):
    groups = {(dict(g["key"])["law"], dict(g["key"])["track"]): g for g in mc["by_law_track"]}
    lines = ["| law | " + " | ".join(MC_TRACKS) + " |", "|---|" + "---|" * len(MC_TRACKS)]
    for law, name in MC_LAWS:
        row = []
        for track in MC_TRACKS:
            g = groups[(law, track)]
            u = quantiles(g)["adhesion_utilisation"]
            locked = f" · **{g['locked']} locked**" if g["locked"] else ""
            row.append(f"{u['p5']:.3f} / {u['median']:.3f}{locked}")
        lines.append(f"| {name} | " + " | ".join(row) + " |")
    return "\n".join(lines)


def render():
    """Every section, by name, from the data files (a study whose data file
    predates it says so instead of a table)."""
    data = provenance.read(DATA)
    mc = provenance.read(MC_DATA) if (ROOT / MC_DATA).exists() else None
    header = data["header"]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(row) + " |" for row in data["rows"]]
    p = data["provenance"]
    out = {"table": "\n".join(lines + [""] + data["notes"])}
    if "strategies" in data:
        runs = sum(len(t["runs"]) for s in data["strategies"] for t in s["tests"])
        out["strategies"] = strategies_table(data)
        note = f" ({p['note']})" if p.get("note") else ""
        said = (f"The programme: {runs} runs ({len(data['strategies'])} strategies, {data['seeds']} "
                f"seed(s) per test); generated by {provenance.sentence(p)}{note}.")
    else:
        out["strategies"] = NOT_RUN
        said = "The programme: " + NOT_RUN
    if mc is not None:
        q = mc["provenance"]
        out["monte-carlo"] = mc_table(mc)
        out["monte-carlo-tracks"] = mc_tracks_table(mc)
        note = f" ({q['note']})" if q.get("note") else ""
        said += (f" The Monte Carlo: {sum(g['runs'] for g in mc['by_law'])} runs; generated by "
                 f"{provenance.sentence(q)}{note}.")
        if "strategies" in data and not (p.get("note") or q.get("note")):
            said += f" Together {(p['wall_time_s'] or 0) + (q['wall_time_s'] or 0):.0f} s."
    else:
        out["monte-carlo"] = out["monte-carlo-tracks"] = NOT_RUN
        said += " The Monte Carlo: " + NOT_RUN
    out["provenance"] = said
    return out


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--run", action="store_true", help="re-run the comparison and rewrite the data files")
    parser.add_argument("--seeds", type=int, default=3, help="seeds per test (default 3)")
    parser.add_argument("--replications", type=int,
                        help="noisy runs per law and surface in the Monte Carlo [default: the sweep file's 200]")
    parser.add_argument("--jobs", type=int, help="threads [default: every core]")
    parser.add_argument("--bin", default=os.environ.get("ANTISLIP_BIN")
                        or str(ROOT / "target" / "release" / "antislip"))
    args = parser.parse_args()
    if args.run:
        regenerate(args.bin, args.seeds, args.jobs, args.replications)
    for warning in stale_inputs():
        print(f"warning: {warning}", file=sys.stderr)
    print("\n\n".join(render().values()))


if __name__ == "__main__":
    main()
