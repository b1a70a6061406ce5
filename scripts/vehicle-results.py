#!/usr/bin/env python3
"""Prints the four-axle tables of docs/results.md: the metro car's 80 km/h stop on low
adhesion (scenarios/metro-4-low-adhesion-kalman.toml) for the paper's STSMC,
the SMC and the rule-based WSP, each given the car's speed by the Kalman
reference-speed estimator, by the fastest-axle estimator, and ideally (the
true speed); then every shipped four-axle scenario (scenarios/metro-4-*.toml)
as it is. Sections "speeds" and "scenarios".

    cargo build --release -p antislip-cli
    python3 scripts/vehicle-results.py [path/to/antislip] [--section NAME]

The binary: the argument, else $ANTISLIP_BIN, else target/release/antislip.
`python3 scripts/generated.py --write` puts the tables into the Markdown
between their markers. Standard library only; every number comes from
`antislip run --json`.
"""

import argparse
import concurrent.futures
import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SCENARIO = ROOT / "scenarios" / "metro-4-low-adhesion-kalman.toml"
LAWS = [
    ("STSMC, implicit (paper)", ["controller.kind=\"stsmc\"", "controller.discretisation=\"implicit\""]),
    ("SMC, implicit", ["controller.kind=\"smc\"", "controller.discretisation=\"implicit\""]),
    ("rule-based WSP", ["controller.kind=\"rule-based\""]),
]
SPEEDS = [
    ("Kalman", "kalman"),
    ("fastest axle", "fastest-axle"),
    ("ideal", "ideal"),
]


def run(cli, settings, scenario=SCENARIO):
    args = [cli, "run", str(scenario), "--json", "--no-log"]
    for setting in settings:
        args += ["--set", setting]
    out = subprocess.run(args, check=True, capture_output=True, text=True)
    return json.loads(out.stdout)["metrics"]


def row(cells):
    return "| " + " | ".join(cells) + " |"


def sections(cli):
    """Every table, by section name, as Markdown."""
    header = [
        "law", "speed", "stop [m]", "extension", "utilisation",
        "lock above cut-out [s]", "max error of v̂ [m/s]", "torque TV [kN·m/s]",
    ]
    scenario_files = sorted((ROOT / "scenarios").glob("metro-4-*.toml"))
    # Every run at once, one per core (each is its own process).
    with concurrent.futures.ThreadPoolExecutor(os.cpu_count() or 1) as pool:
        by_speed = {
            (law, speed): pool.submit(run, cli, law_settings + [f"speed_estimator.kind=\"{kind}\""])
            for law, law_settings in LAWS for speed, kind in SPEEDS
        }
        by_file = {f: pool.submit(run, cli, [], f) for f in scenario_files}
    speeds = [row(header), "|" + "---|" * len(header)]
    for law, law_settings in LAWS:
        for speed, kind in SPEEDS:
            m = by_speed[(law, speed)].result()
            distance = m.get("stopping_distance_m")
            extension = m.get("stopping_distance_extension")
            speeds.append(row([
                law, speed,
                f"{distance:.1f}" if distance is not None else "no stop",
                f"{100 * extension:.2f} %" if extension is not None else "–",
                f"{m['adhesion_utilisation']:.3f}",
                f"{m['wheel_lock_time_above_cut_out_s']:.2f}",
                f"{m['speed_estimate_max_error_m_s']:.2f}",
                f"{m['torque_total_variation_per_s'] / 1000:.1f}",
            ]))
    header = [
        "scenario", "stop [m]", "ideal stop [m]", "extension", "utilisation",
        "lock above cut-out [s]", "max error of v̂ [m/s]",
    ]
    scenarios = [row(header), "|" + "---|" * len(header)]
    for scenario in scenario_files:
        m = by_file[scenario].result()
        distance = m.get("stopping_distance_m")
        ideal = m.get("ideal_stopping_distance_m")
        extension = m.get("stopping_distance_extension")
        scenarios.append(row([
            f"`{scenario.stem}`",
            f"{distance:.1f}" if distance is not None else f"no stop ({m['final_speed_m_s']:.2f} m/s)",
            f"{ideal:.1f}" if ideal is not None else "–",
            f"{100 * extension:.2f} %" if extension is not None else "–",
            f"{m['adhesion_utilisation']:.3f}",
            f"{m['wheel_lock_time_above_cut_out_s']:.2f}",
            f"{m['speed_estimate_max_error_m_s']:.2f}",
        ]))
    return {"speeds": "\n".join(speeds), "scenarios": "\n".join(scenarios)}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "cli", nargs="?",
        default=os.environ.get("ANTISLIP_BIN") or str(ROOT / "target" / "release" / "antislip"),
        help="the antislip binary",
    )
    parser.add_argument("--section", help="print only this table")
    args = parser.parse_args()
    tables = sections(args.cli)
    if args.section:
        if args.section not in tables:
            sys.exit(f"no section {args.section!r}; the sections: {', '.join(tables)}")
        print(tables[args.section])
        return
    print("\n\n".join(tables.values()))


if __name__ == "__main__":
    main()
