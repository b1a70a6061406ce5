#!/usr/bin/env python3
"""Prints the paper-scenario tables of docs/results.md: paper scenario A
under the four control laws, with the estimated optimum as the reference
("estimated") and with the true optimum (model §6's ideal reference, and the
ideal-knowledge loop that also feeds forward the true curve: "ideal"),
scenario A run to standstill ("standstill"), and the icy-rail stop without
anti-slip, with the rule-based WSP and with the paper's STSMC ("ice-stop").

    cargo build --release -p antislip-cli
    python3 scripts/paper-results.py [path/to/antislip] [--section NAME]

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
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SCENARIO = ROOT / "scenarios" / "paper-straight.toml"
ICE = ROOT / "scenarios" / "no-anti-slip-ice.toml"
ICE_LAWS = [("no anti-slip", "none"), ("rule-based WSP", "rule-based"), ("STSMC, implicit", "stsmc")]
LAWS = [
    ("STSMC, implicit", "stsmc", "implicit"),
    ("SMC, implicit", "smc", "implicit"),
    ("SMC, explicit", "smc", "explicit"),
    ("STSMC, explicit (paper gains)", "stsmc", "explicit"),
]


def run(cli, kind, discretisation, *extra, scenario=SCENARIO):
    args = [
        cli, "run", str(scenario), "--json", "--no-log",
        "--set", f"controller.kind={kind}",
        "--set", f"controller.discretisation={discretisation}",
    ]
    for setting in extra:
        args += ["--set", setting]
    out = subprocess.run(args, check=True, capture_output=True, text=True)
    return json.loads(out.stdout)["metrics"]


def best(values, lower=True):
    """The index of the best value (lowest by default)."""
    key = min if lower else max
    return values.index(key(values))


def table(header, rows, bold_columns):
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    columns = list(zip(*[r[1] for r in rows]))
    winners = {c: best([v for v, _ in columns[c]]) for c in bold_columns}
    for i, (name, cells) in enumerate(rows):
        shown = []
        for c, (_, text) in enumerate(cells):
            shown.append(f"**{text}**" if winners.get(c) == i else text)
        lines.append("| " + " | ".join([name] + shown) + " |")
    return "\n".join(lines)


def default_cli():
    return os.environ.get("ANTISLIP_BIN") or str(ROOT / "target" / "release" / "antislip")


FIRST_RUN_METRICS = [
    "rms_error_to_optimum_m_s", "tracking_rms_error_to_optimum_m_s",
    "tracking_rms_error_to_reference_m_s", "tracking_start_s",
    "convergence[0].settle_time_s", "convergence[1].settle_time_s",
    "torque_total_variation_per_s", "adhesion_utilisation", "wheel_lock_time_s",
    "max_slip_m_s", "distance_m", "final_speed_m_s",
]


def first_run(cli):
    """The README's first command as a user sees it: `antislip run
    scenarios/paper-straight.toml -o paper-straight.mcap` (stderr and
    stdout), the metrics shortened to the ones the README explains."""
    with tempfile.TemporaryDirectory() as tmp:
        log = str(Path(tmp) / "paper-straight.mcap")
        out = subprocess.run(
            [cli, "run", "scenarios/paper-straight.toml", "-o", log],
            check=True, capture_output=True, text=True, cwd=ROOT,
        )
    lines = (out.stderr + out.stdout).replace(log, "paper-straight.mcap").splitlines()
    top = lines.index(next(l for l in lines if l.startswith("metric ")))
    bottom = next((i for i in range(top, len(lines)) if not lines[i].strip()), len(lines))
    metrics = [l for l in lines[top + 2:bottom] if l.split(" ", 1)[0] in FIRST_RUN_METRICS]
    hidden = bottom - top - 2 - len(metrics)
    shown = lines[:top + 2] + metrics + [f"… ({hidden} more lines of metrics)"] + lines[bottom:]
    return "```text\n$ antislip run scenarios/paper-straight.toml -o paper-straight.mcap\n" + \
        "\n".join(shown).rstrip() + "\n```"


def sections(cli):
    """Every table, by section name, as Markdown. The runs go in parallel,
    one per core (each is its own process)."""
    jobs = {}
    with concurrent.futures.ThreadPoolExecutor(os.cpu_count() or 1) as pool:
        def submit(key, *args, **kwargs):
            jobs[key] = pool.submit(run, cli, *args, **kwargs)

        first = pool.submit(first_run, cli)
        for name, kind, disc in LAWS:
            submit((name, "estimated"), kind, disc)
            submit((name, "true-optimum"), kind, disc, 'reference.source="true-optimum"')
            submit((name, "true-curve"), kind, disc, 'reference.source="true-optimum"',
                   'reference.adhesion_feedforward="true-curve"')
            submit((name, "standstill"), kind, disc, "simulation.duration_s=120")
        submit(("rule-based WSP", "standstill"), "rule-based", "implicit", "simulation.duration_s=120")
        for name, kind in ICE_LAWS:
            submit((name, "ice"), kind, "implicit", "simulation.duration_s=200", scenario=ICE)
    got = {key: job.result() for key, job in jobs.items()}
    estimated, ideal, stops = [], [], []
    for name, _, _ in LAWS:
        m = got[(name, "estimated")]
        settle = ", ".join(f"{c['settle_time_s']:.3f}" for c in m["convergence"])
        estimated.append((name, [
            (m["tracking_rms_error_to_reference_m_s"], f"{m['tracking_rms_error_to_reference_m_s']:.4f}"),
            (m["tracking_rms_error_to_optimum_m_s"], f"{m['tracking_rms_error_to_optimum_m_s']:.4f}"),
            (m["rms_error_to_optimum_m_s"], f"{m['rms_error_to_optimum_m_s']:.4f}"),
            (m["torque_total_variation_per_s"], f"{m['torque_total_variation_per_s']:,.0f}"),
            (m["torque_increment_sign_changes"], f"{m['torque_increment_sign_changes']:,}"),
            (0, settle),
        ]))
        t, k = got[(name, "true-optimum")], got[(name, "true-curve")]
        ideal.append((name, [
            (t["rms_error_to_optimum_m_s"], f"{t['rms_error_to_optimum_m_s']:.5f}"),
            (t["tracking_rms_error_to_optimum_m_s"], f"{t['tracking_rms_error_to_optimum_m_s']:.5f}"),
            (t["torque_total_variation_per_s"], f"{t['torque_total_variation_per_s']:,.0f}"),
            (k["tracking_rms_error_to_optimum_m_s"], f"{k['tracking_rms_error_to_optimum_m_s']:.5f}"),
        ]))
        stops.append((name, stop_cells(got[(name, "standstill")])))
    stops.append(("rule-based WSP", stop_cells(got[("rule-based WSP", "standstill")])))
    ice = [(name, stop_cells(got[(name, "ice")])) for name, _ in ICE_LAWS]
    return {
        "first-run": first.result(),
        "estimated": table(
            ["controller", "RMS v_s − v_s,ref, tracking [m/s]", "RMS v_s − v_s*, tracking [m/s]",
             "RMS v_s − v_s*, whole run [m/s]", "torque total variation [N·m/s]",
             "sign changes of ΔT", "estimate within 5 % after change [s]"],
            estimated, bold_columns=[0, 3]),
        "ideal": table(
            ["controller", "RMS v_s − v_s*, whole run [m/s]", "RMS v_s − v_s*, tracking [m/s]",
             "torque total variation [N·m/s]", "ideal knowledge: RMS v_s − v_s*, tracking [m/s]"],
            ideal, bold_columns=[0, 1, 2, 3]),
        "standstill": table(
            ["controller", "stopping distance [m]", "extension against the ideal stop",
             "adhesion utilisation", "wheel lock above the cut-out [s]", "wheel lock in total [s]"],
            stops, bold_columns=[0]),
        "ice-stop": table(
            ["controller", "stopping distance [m]", "extension against the ideal stop",
             "adhesion utilisation", "wheel lock above the cut-out [s]", "wheel lock in total [s]"],
            ice, bold_columns=[0]),
    }


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("cli", nargs="?", default=default_cli(), help="the antislip binary")
    parser.add_argument("--section", help="print only this table")
    args = parser.parse_args()
    tables = sections(args.cli)
    if args.section:
        if args.section not in tables:
            sys.exit(f"no section {args.section!r}; the sections: {', '.join(tables)}")
        print(tables[args.section])
        return
    print("\n\n".join(tables.values()))


def stop_cells(m):
    """The cells of the run-to-standstill table."""
    if m["stopping_distance_m"] is None:
        return [(float("inf"), "no stop"), (float("inf"), "–"), (0, "–"), (0, "–"), (0, "–")]
    return [
        (m["stopping_distance_m"], f"{m['stopping_distance_m']:.1f} (ideal {m['ideal_stopping_distance_m']:.2f})"),
        (m["stopping_distance_extension"], f"{100 * m['stopping_distance_extension']:.2f} %"),
        (m["adhesion_utilisation"], f"{m['adhesion_utilisation']:.3f}"),
        (m["wheel_lock_time_above_cut_out_s"], f"{m['wheel_lock_time_above_cut_out_s']:.3f}"),
        (m["wheel_lock_time_s"], f"{m['wheel_lock_time_s']:.2f}"),
    ]


if __name__ == "__main__":
    main()
