#!/usr/bin/env python3
"""Compares every strategy family on the programme's low-adhesion case.

Runs `antislip run --json --no-log` on scenarios/metro-4-low-adhesion-kalman.toml
(ideal continuous actuation) and scenarios/metro-4-low-adhesion-pneumatic.toml
(WSP valves and brake cylinders), each with every law of the controller crate
set by `--set controller.kind=…` (the paper's STSMC, the rule-based WSP with
its simple and its full industry phases, perturbation and sliding-mode
extremum seeking, the disturbance-observer law, no WSP), and prints one
Markdown table: stopping-distance extension, adhesion utilisation, lock time
above the cut-out, torque variation, valve switchings, vented air.

    cargo build --release -p antislip-cli
    python3 scripts/strategy-comparison.py [--bin path/to/antislip] [--seed N]

One seed of the scenario's noise per row; `antislip suite … --compare` covers
the paper's laws over seeds and the whole programme. Standard library only;
every number comes from the CLI.
"""

import argparse
import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = {
    "ideal": ROOT / "scenarios" / "metro-4-low-adhesion-kalman.toml",
    "pneumatic": ROOT / "scenarios" / "metro-4-low-adhesion-pneumatic.toml",
}
# (label, --set overrides)
LAWS = [
    ("stsmc (paper)", ['controller.kind="stsmc"']),
    ("rule-based (simple)", ['controller.kind="rule-based"']),
    ("rule-based (full phases)", ['controller.kind="rule-based"', 'controller.rule_based.phases="full"']),
    ("perturbation-es", ['controller.kind="perturbation-es"']),
    ("sliding-mode-es", ['controller.kind="sliding-mode-es"']),
    ("disturbance-observer", ['controller.kind="disturbance-observer"']),
    ("none", ['controller.kind="none"']),
]


def run(binary, scenario, sets, seed):
    command = [binary, "run", str(scenario), "--json", "--no-log"]
    for s in sets:
        command += ["--set", s]
    if seed is not None:
        command += ["--seed", str(seed)]
    out = subprocess.run(command, check=True, cwd=ROOT, capture_output=True, text=True)
    return json.loads(out.stdout)


def find(summary, key):
    """The first value of `key` anywhere in the JSON summary."""
    if isinstance(summary, dict):
        if key in summary:
            return summary[key]
        for value in summary.values():
            found = find(value, key)
            if found is not None:
                return found
    elif isinstance(summary, list):
        for value in summary:
            found = find(value, key)
            if found is not None:
                return found
    return None


def number(x, fmt):
    return "–" if x is None else format(x, fmt)


def table(binary, seed=None):
    """The comparison as Markdown, its runs two at a time (the machine's
    cores)."""
    from concurrent.futures import ThreadPoolExecutor

    jobs = [(label, actuation, scenario, sets)
            for label, sets in LAWS for actuation, scenario in SCENARIOS.items()]
    with ThreadPoolExecutor(max_workers=2) as pool:
        results = list(pool.map(lambda j: run(binary, j[2], j[3], seed), jobs))
    lines = [
        "| law | actuation | extension | utilisation | lock above cut-out [s] "
        "| torque variation [kN·m/s] | valve switchings | vented air [NL] |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for (label, actuation, _, _), m in zip(jobs, results):
        ext = find(m, "stopping_distance_extension")
        tv = find(m, "torque_total_variation_per_s")
        lines.append(
            f"| {label} | {actuation} "
            f"| {number(None if ext is None else 100 * ext, '.1f')} % "
            f"| {number(find(m, 'adhesion_utilisation'), '.3f')} "
            f"| {number(find(m, 'wheel_lock_time_above_cut_out_s'), '.2f')} "
            f"| {number(None if tv is None else tv / 1000, '.0f')} "
            f"| {number(find(m, 'valve_switchings'), 'd')} "
            f"| {number(find(m, 'vented_air_normal_litres'), '.0f')} |"
        )
    return "\n".join(lines) + "\n"


def sections(binary):
    """For scripts/generated.py: the one table, as section `strategies`."""
    return {"strategies": table(binary)}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--bin", default=str(ROOT / "target" / "release" / "antislip"))
    parser.add_argument("--seed", type=int, default=None, help="override the scenarios' seed")
    args = parser.parse_args()
    sys.stdout.write(table(args.bin, args.seed))


if __name__ == "__main__":
    sys.exit(main())
