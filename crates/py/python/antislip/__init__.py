"""antislip: railway wheel-slide protection in Python.

The same Rust core as the ``antislip`` command-line tool: recursive least
squares estimates the wheel–rail adhesion curve, an optimum searcher (DE,
golden-section, Brent, closed form) finds its peak, and a super-twisting
sliding-mode controller makes the wheel's slip velocity track it.

Scenarios::

    import antislip
    scenario = antislip.Scenario.from_file("scenarios/paper-a.toml")
    result = scenario.with_changes({"seed": 7}).run()
    result.metrics["rms_error_to_optimum_m_s"]
    result["plant"]["slip_m_s"]          # numpy array (samples, axles): one row per control period
    result["plant"]["slip_m_s"][:, 0]    # the leading axle
    result["vehicle"]["speed_m_s"]       # the car's streams are 1-D

Sweeps (the CLI's sweep files, the same rows), on every core or a Dask cluster::

    sweep = antislip.Sweep.from_file("sweeps/monte-carlo-lock.toml")
    df = sweep.run()                                   # pandas DataFrame, one row per run
    df = sweep.run(executor=client.get_executor())     # dask.distributed
    df = antislip.read_table("runs.parquet")           # the CLI's table; warns if partial

Components, for a loop of your own::

    curve = antislip.DoubleExponential.preset("dry")
    curve.mu(numpy.linspace(0, 5, 100))  # vectorised
    rls = antislip.Rls(forgetting=0.98)
    rls.update(slip_velocity=1.0, mu=0.28)

The whole anti-slip unit of one axle, every control period (1 ms)::

    unit = antislip.AntiSlipUnit(controller={"kind": "stsmc"})
    out = unit.update(wheel_speed_rad_s=39.0, vehicle_speed_m_s=20.0)
    out["torque_n_m"]                    # the brake command [N·m]

Units are SI throughout: slip and speeds in m/s, wheel speed in rad/s,
torques in N·m, forces in N, times in s; μ is dimensionless.
"""

from antislip._mcap import read_mcap, read_mcap_metadata
from antislip._native import (
    AXLE_STREAMS,
    STREAMS,
    AntiSlipUnit,
    CarUnit,
    Controller,
    DoubleExponential,
    Measurement,
    OnlineEstimator,
    Peak,
    Plant,
    PlantState,
    Polach,
    PolachCurve,
    Rls,
    RunResult,
    Scenario,
    Searcher,
    __version__,
    condition_48,
    curve_resistance,
    gain_warnings,
    input_fields,
    mutation_factor,
    presets,
    tune_stsmc,
)
from antislip._sweep import Column, Sweep, Variant, grid, run_summary, sweep
from antislip._table import PartialTableWarning, read_table, table_metadata
from antislip.errors import (
    AntislipError,
    ConfigError,
    InternalError,
    LogError,
    ParameterError,
    ScenarioError,
)

__all__ = [
    "AXLE_STREAMS",
    "STREAMS",
    "AntiSlipUnit",
    "AntislipError",
    "CarUnit",
    "Column",
    "ConfigError",
    "Controller",
    "DoubleExponential",
    "InternalError",
    "LogError",
    "Measurement",
    "OnlineEstimator",
    "ParameterError",
    "PartialTableWarning",
    "Peak",
    "Plant",
    "PlantState",
    "Polach",
    "PolachCurve",
    "Rls",
    "RunResult",
    "Scenario",
    "ScenarioError",
    "Searcher",
    "Sweep",
    "Variant",
    "__version__",
    "condition_48",
    "curve_resistance",
    "gain_warnings",
    "input_fields",
    "grid",
    "mutation_factor",
    "presets",
    "read_mcap",
    "read_mcap_metadata",
    "read_table",
    "run_summary",
    "sweep",
    "table_metadata",
    "tune_stsmc",
]
