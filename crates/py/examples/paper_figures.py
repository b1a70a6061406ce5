# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # The paper's Figures 5–9 from the antislip Python package
#
# Paper scenario A: straight track, dry rail for 0–2 s, wet for 2–4 s,
# snow/ice from 4 s (Table 1 curves), emergency braking from 20 m/s, so the
# controller tracks the estimated optimal slip all the way. We run it twice,
# with the classic sliding-mode controller (SMC, explicit, as the paper's
# (29)–(31) analyse it) and with the super-twisting controller (STSMC, the
# scenario's implicit discretisation), on two threads at once.
#
# Open it as a notebook (`jupytext --to notebook paper_figures.py`, or any
# editor that reads percent cells), or run it as a script:
#
#     python crates/py/examples/paper_figures.py --output figures/
#
# Units: slip velocity in m/s, torque in N·m, time in s.
#
# Streams: `result["plant"]` and the other per-axle streams hold arrays of
# shape (samples, axles), column i for axle i + 1; the paper's scenario has
# one wheelset, so the figures take column 0. Every stream has its time
# stamps in `time_s`.

# %%
from __future__ import annotations

import argparse
import pathlib
import sys
import tempfile

import matplotlib

if "ipykernel" not in sys.modules:
    matplotlib.use("Agg")  # a script writes PNG files, nothing is shown

import matplotlib.pyplot as plt
import numpy as np

import antislip

parser = argparse.ArgumentParser(description=__doc__)
parser.add_argument("--scenario", type=pathlib.Path, default=None, help="scenario file (default: the paper's scenario A)")
parser.add_argument("--output", type=pathlib.Path, default=None, help="where to write the PNG files (default: a temporary folder)")
args, _ = parser.parse_known_args()

here = pathlib.Path(__file__).resolve().parent if "__file__" in globals() else pathlib.Path.cwd()
scenario_path = args.scenario or here.parents[2] / "scenarios" / "paper-straight.toml"
output = args.output or pathlib.Path(tempfile.mkdtemp(prefix="antislip-figures-"))
output.mkdir(parents=True, exist_ok=True)

# %% [markdown]
# ## The runs
#
# `Scenario.with_changes` takes dotted keys, as the CLI's `--set`;
# `antislip.sweep` maps a function over the variants on a thread pool (runs
# release the GIL, so both proceed in parallel).

# %%
base = antislip.Scenario.from_file(scenario_path)
variants = {
    "SMC": {"controller.kind": "smc", "controller.discretisation": "explicit"},
    "STSMC": {"controller.kind": "stsmc"},
}
results = dict(zip(variants, antislip.sweep(base, variants.values(), func=lambda s: s.run())))
for name, result in results.items():
    m = result.metrics
    print(
        f"{name:6s} rms(v_s - v_ref) = {m['rms_error_to_reference_m_s']:.4f} m/s, "
        f"torque total variation = {m['torque_total_variation_per_s']:.0f} N·m/s, "
        f"adhesion utilisation = {m['adhesion_utilisation']:.3f}"
    )
for warning in base.warnings:
    print("warning:", warning)

stsmc, smc = results["STSMC"], results["SMC"]
AXLE = 0  # the paper's single wheelset: the only column of the per-axle streams
surfaces = base.get("track.surface")
changes = [s["start_s"] for s in surfaces[1:] if s.get("start_s") is not None]


def true_curve(surface: dict) -> antislip.DoubleExponential | None:
    if surface.get("preset"):
        return antislip.DoubleExponential.preset(surface["preset"])
    if surface.get("double_exponential"):
        p = surface["double_exponential"]
        return antislip.DoubleExponential(p["c1"], p["c2"], p["a_s_per_m"], p["b_s_per_m"])
    return None  # a Polach surface: no closed-form curve to draw


def save(fig: plt.Figure, name: str) -> None:
    path = output / name
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
    print("wrote", path)


# %% [markdown]
# ## Figure 5: true and estimated adhesion curves
#
# The estimate at the end of each surface segment (the last estimator update
# before the next change), against the true Table 1 curve.

# %%
est = {k: (v if k == "time_s" else v[:, AXLE]) for k, v in stsmc["estimator"].items()}
segment_of_estimate = np.searchsorted(np.array(changes), est["time_s"], side="right")
v = np.linspace(0.0, 8.0, 400)
fig, ax = plt.subplots(figsize=(7, 4.5))
for i, (surface, colour) in enumerate(zip(surfaces, ["tab:red", "tab:green", "tab:blue"])):
    label = surface.get("preset") or f"segment {i}"
    truth = true_curve(surface)
    if truth is not None:
        ax.plot(v, truth.mu(v), color=colour, label=f"{label} (true)")
    rows = np.flatnonzero(segment_of_estimate == i)
    if rows.size:
        k = rows[-1]
        estimate = antislip.DoubleExponential(est["c1"][k], est["c2"][k], est["a"][k], est["b"][k])
        ax.plot(v, estimate.mu(v), color=colour, linestyle=":", label=f"{label} (estimated, t = {est['time_s'][k]:.2f} s)")
ax.set_xlabel("slip velocity $v_s$ [m/s]")
ax.set_ylabel("adhesion coefficient $\\mu$ [–]")
ax.set_title("Figure 5: adhesion curves, true and estimated (STSMC run)")
ax.legend(fontsize=8)
ax.grid(alpha=0.3)
save(fig, "figure5_adhesion_curves.png")

# %% [markdown]
# ## Figure 6: estimated and true optimal slip velocity

# %%
fig, ax = plt.subplots(figsize=(7, 3.5))
ax.plot(est["time_s"], est["optimal_slip_m_s"], color="tab:blue", label="estimated $\\hat v_s^*$")
ax.plot(est["time_s"], est["true_optimal_slip_m_s"], color="tab:red", linestyle="--", label="true $v_s^*$")
for t in changes:
    ax.axvline(t, color="grey", linewidth=0.5)
ax.set_xlabel("time [s]")
ax.set_ylabel("optimal slip velocity [m/s]")
ax.set_title("Figure 6: optimal slip velocity under changing rail conditions")
ax.legend()
ax.grid(alpha=0.3)
save(fig, "figure6_optimal_slip.png")

# %% [markdown]
# ## Figure 7: slip-velocity tracking, with enlarged views
#
# (b)–(d) zoom on each surface's steady state, where explicit SMC chatters.

# %%
fig = plt.figure(figsize=(9, 6.5))
grid = fig.add_gridspec(2, 3, height_ratios=[1.4, 1])
ax = fig.add_subplot(grid[0, :])
ctl = stsmc["controller"]
ax.plot(ctl["time_s"], ctl["reference_m_s"][:, AXLE], "k:", label="reference $v_{s,ref}$")
ax.plot(smc["plant"]["time_s"], smc["plant"]["slip_m_s"][:, AXLE], color="tab:blue", linewidth=0.8, label="SMC")
ax.plot(stsmc["plant"]["time_s"], stsmc["plant"]["slip_m_s"][:, AXLE], color="tab:green", linewidth=0.8, label="STSMC")
ax.set_ylabel("slip velocity [m/s]")
ax.set_ylim(0.0, 2.5 * float(np.max(stsmc["plant"]["true_optimal_slip_m_s"][:, AXLE])))
ax.set_title("Figure 7: (a) slip velocity tracking")
ax.legend(fontsize=8)
ax.grid(alpha=0.3)
edges = [0.0, *changes, stsmc.final_time_s]
for j in range(3):
    lo, hi = edges[min(j, len(edges) - 2)], edges[min(j + 1, len(edges) - 1)]
    window = (hi - 0.25, hi - 0.05)
    inset = fig.add_subplot(grid[1, j])
    for result, colour in ((smc, "tab:blue"), (stsmc, "tab:green")):
        t = result["plant"]["time_s"]
        keep = (t >= window[0]) & (t <= window[1])
        inset.plot(t[keep], result["plant"]["slip_m_s"][keep, AXLE], color=colour, linewidth=0.8)
    t = ctl["time_s"]
    keep = (t >= window[0]) & (t <= window[1])
    inset.plot(t[keep], ctl["reference_m_s"][keep, AXLE], "k:")
    inset.set_title(f"({'bcd'[j]}) {window[0]:.2f}–{window[1]:.2f} s", fontsize=9)
    inset.tick_params(labelsize=7)
    inset.grid(alpha=0.3)
fig.supxlabel("time [s]")
save(fig, "figure7_slip_tracking.png")

# %% [markdown]
# ## Figure 8: brake torque

# %%
fig, ax = plt.subplots(figsize=(7, 3.5))
ax.plot(smc["plant"]["time_s"], smc["plant"]["applied_torque_n_m"][:, AXLE], color="tab:blue", linewidth=0.6, label="SMC")
ax.plot(stsmc["plant"]["time_s"], stsmc["plant"]["applied_torque_n_m"][:, AXLE], color="tab:red", linewidth=0.8, label="STSMC")
ax.set_xlabel("time [s]")
ax.set_ylabel("brake torque $T_b$ [N·m]")
ax.set_title("Figure 8: control torque")
ax.legend()
ax.grid(alpha=0.3)
save(fig, "figure8_torque.png")

# %% [markdown]
# ## Figure 9: tracking error $v_s - v_{s,ref}$

# %%
fig, ax = plt.subplots(figsize=(7, 3.5))
for result, name, colour in ((smc, "SMC", "tab:blue"), (stsmc, "STSMC", "tab:red")):
    error = result["plant"]["slip_m_s"][:, AXLE] - result["controller"]["reference_m_s"][:, AXLE]
    ax.plot(result["plant"]["time_s"], error, color=colour, linewidth=0.7, label=name)
ax.set_xlabel("time [s]")
ax.set_ylabel("$v_s - v_{s,ref}$ [m/s]")
ax.set_title("Figure 9: control error")
ax.legend()
ax.grid(alpha=0.3)
save(fig, "figure9_error.png")

# %% [markdown]
# ## The numbers behind the figures
#
# `to_pandas()` gives each stream as a DataFrame indexed by `time_s`, when
# pandas is installed; a per-axle stream has (field, axle) columns, the
# axles numbered 1..n as in the log's topics (`/axle1/controller`).

# %%
try:
    frames = stsmc.to_pandas()
    controller = frames["controller"].xs(AXLE + 1, axis=1, level="axle")
    print(controller[["reference_m_s", "command_torque_n_m"]].describe())
except ImportError as e:
    print(e)
