#!/usr/bin/env python3
"""Prints the README's "Results" tables: paper scenario A under the four
control laws, with the estimated optimum as the reference and with the true
optimum (SPEC §6's ideal reference, and the ideal-knowledge loop that also
feeds forward the true curve), and scenario A run to standstill.

    cargo build --release -p antislip-cli
    python3 scripts/paper-results.py [path/to/antislip]

Standard library only; every number comes from `antislip run --json`.
"""

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SCENARIO = ROOT / "scenarios" / "paper-straight.toml"
LAWS = [
    ("STSMC, implicit", "stsmc", "implicit"),
    ("SMC, implicit", "smc", "implicit"),
    ("SMC, explicit", "smc", "explicit"),
    ("STSMC, explicit (paper gains)", "stsmc", "explicit"),
]


def run(cli, kind, discretisation, *extra):
    args = [
        cli, "run", str(SCENARIO), "--json", "--no-log",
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


def main():
    cli = sys.argv[1] if len(sys.argv) > 1 else str(ROOT / "target" / "release" / "antislip")
    estimated, ideal, stops = [], [], []
    for name, kind, disc in LAWS:
        m = run(cli, kind, disc)
        settle = ", ".join(f"{c['settle_time_s']:.3f}" for c in m["convergence"])
        estimated.append((name, [
            (m["tracking_rms_error_to_reference_m_s"], f"{m['tracking_rms_error_to_reference_m_s']:.4f}"),
            (m["tracking_rms_error_to_optimum_m_s"], f"{m['tracking_rms_error_to_optimum_m_s']:.4f}"),
            (m["rms_error_to_optimum_m_s"], f"{m['rms_error_to_optimum_m_s']:.4f}"),
            (m["torque_total_variation_per_s"], f"{m['torque_total_variation_per_s']:,.0f}"),
            (m["torque_increment_sign_changes"], f"{m['torque_increment_sign_changes']:,}"),
            (0, settle),
        ]))
        fits = ", ".join(f"{f['surface']} {f['mean_squared_error']:.1e}" for f in m["fit_error"])
        print(f"{name}: tracking starts at {m['tracking_start_s']:.3f} s; fit error {fits}", file=sys.stderr)
        t = run(cli, kind, disc, 'reference.source="true-optimum"')
        k = run(cli, kind, disc, 'reference.source="true-optimum"',
                'reference.adhesion_feedforward="true-curve"')
        ideal.append((name, [
            (t["rms_error_to_optimum_m_s"], f"{t['rms_error_to_optimum_m_s']:.5f}"),
            (t["tracking_rms_error_to_optimum_m_s"], f"{t['tracking_rms_error_to_optimum_m_s']:.5f}"),
            (t["torque_total_variation_per_s"], f"{t['torque_total_variation_per_s']:,.0f}"),
            (k["tracking_rms_error_to_optimum_m_s"], f"{k['tracking_rms_error_to_optimum_m_s']:.5f}"),
        ]))
        s = run(cli, kind, disc, "simulation.duration_s=120")
        stops.append((name, stop_cells(s)))
    s = run(cli, "rule-based", "implicit", "simulation.duration_s=120")
    stops.append(("rule-based WSP", stop_cells(s)))
    print(table(
        ["controller", "RMS v_s − v_s,ref, tracking [m/s]", "RMS v_s − v_s*, tracking [m/s]",
         "RMS v_s − v_s*, whole run [m/s]", "torque total variation [N·m/s]",
         "sign changes of ΔT", "estimate within 5 % after change [s]"],
        estimated, bold_columns=[0, 3]))
    print()
    print(table(
        ["controller", "RMS v_s − v_s*, whole run [m/s]", "RMS v_s − v_s*, tracking [m/s]",
         "torque total variation [N·m/s]", "ideal knowledge: RMS v_s − v_s*, tracking [m/s]"],
        ideal, bold_columns=[0, 1, 2, 3]))
    print()
    print(table(
        ["controller", "stopping distance [m]", "extension against the ideal stop",
         "adhesion utilisation", "wheel lock above the cut-out [s]", "wheel lock in total [s]"],
        stops, bold_columns=[0]))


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
