"""antislip's FMI 2.0 co-simulation FMUs (`antislip fmu`) through FMPy, an
importer no one here wrote: its validation accepts both, a Python master
stepping the controller and the car at 1 ms reproduces `antislip run` of the
same scenario metric for metric (bit for bit), and the controller alone,
fed a recorded trace through `fmpy.simulate_fmu`'s input table, gives the
car unit's outputs.

Run by ./test.sh (its FMI step) against the dev build: ANTISLIP_BIN (default
target/debug/antislip), with the FMUs' library named by ANTISLIP_FMI_LIBRARY
(./test.sh: the cdylib its `cargo test` left in target/debug/deps) or, when
unset, libantislip_fmi.so beside ANTISLIP_BIN (`cargo build -p antislip-fmi`).
"""

import json
import os
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu

ROOT = Path(__file__).resolve().parents[2]
BIN = Path(os.environ.get("ANTISLIP_BIN", ROOT / "target" / "debug" / "antislip"))
# The one shipped scenario whose brake control needs no oracle (the others
# measure adhesion on the plant's truth, `estimator.measurement.side =
# "ideal"`, which an FMU split refuses): a single wheelset, 6 s, h = 16 ms.
SCENARIO = ROOT / "scenarios" / "noisy-sensors-16ms.toml"
STEP = 1e-3


def antislip(*args: str) -> str:
    done = subprocess.run([str(BIN), *args], capture_output=True, text=True, cwd=ROOT)
    assert done.returncode == 0, done.stderr
    return done.stdout


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    out = tmp_path_factory.mktemp("fmu")
    paths = {}
    for part in ("controller", "car"):
        paths[part] = out / f"{part}.fmu"
        antislip("fmu", str(SCENARIO), "--part", part, "-o", str(paths[part]))
    return paths


@pytest.fixture(scope="module")
def reference():
    return json.loads(antislip("run", str(SCENARIO), "--json", "--no-log"))


def test_fmpy_validates_both(fmus):
    for part, path in fmus.items():
        problems = validate_fmu(str(path))
        assert problems == [], f"{part}: {problems}"
        md = read_model_description(str(path))
        assert md.fmiVersion == "2.0"
        assert md.coSimulation.modelIdentifier == f"antislip_{part}"
        assert md.defaultExperiment.stepSize == str(STEP) or float(md.defaultExperiment.stepSize) == STEP


class Slave:
    """One FMU instance with its variables by name."""

    def __init__(self, path: Path, name: str):
        self.md = read_model_description(str(path))
        self.dir = extract(str(path))
        self.fmu = FMU2Slave(
            guid=self.md.guid,
            unzipDirectory=self.dir,
            modelIdentifier=self.md.coSimulation.modelIdentifier,
            instanceName=name,
        )
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.fmu.instantiate()

    def names(self, causality: str, type_: str) -> list:
        return [v.name for v in self.md.modelVariables if v.causality == causality and v.type == type_]

    def vr(self, names) -> list:
        return [self.vars[n].valueReference for n in names]


def connect(ctrl: Slave, car: Slave):
    """The controller's outputs that are the car's inputs, by type, and the
    car's outputs that are the controller's inputs (the same names)."""
    links = []
    for src, dst in ((car, ctrl), (ctrl, car)):
        for type_ in ("Real", "Integer", "Boolean"):
            names = [n for n in src.names("output", type_) if n in dst.vars and dst.vars[n].causality == "input"]
            links.append((src, dst, type_, names, src.vr(names), dst.vr(names)))
    return links[:3], links[3:]


def exchange(links):
    for src, dst, type_, _, svr, dvr in links:
        if not svr:
            continue
        get = getattr(src.fmu, f"get{type_}")
        set_ = getattr(dst.fmu, f"set{type_}")
        set_(dvr, get(svr))


def master(fmus, results: Path, record=None):
    """Steps the controller then the car at 1 ms (Gauss-Seidel: the car's
    sensors at t to the controller, its commands at t to the car) until the
    car's run ends. Returns the wall time [s] and the number of steps."""
    ctrl = Slave(fmus["controller"], "controller")
    car = Slave(fmus["car"], "car")
    to_ctrl, to_car = connect(ctrl, car)
    for s in (ctrl, car):
        s.fmu.setupExperiment(startTime=0.0)
        s.fmu.enterInitializationMode()
    # antislip's controller reports everything the car's metrics need.
    car.fmu.setBoolean(car.vr(["reports_speed", "reports_reference", "reports_fallback", "reports_estimate"]), [True] * 4)
    car.fmu.setString(car.vr(["results_path"]), [str(results)])
    for s in (ctrl, car):
        s.fmu.exitInitializationMode()
    stopped = car.vr(["stopped"])
    started = time.perf_counter()
    k = 0
    while not car.fmu.getBoolean(stopped)[0]:
        t = k * STEP
        exchange(to_ctrl)
        ctrl.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=STEP)
        if record is not None:
            record(k, t, ctrl, to_ctrl)
        exchange(to_car)
        car.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=STEP)
        k += 1
        assert k < 10_000_000
    wall = time.perf_counter() - started
    for s in (ctrl, car):
        s.fmu.terminate()
        s.fmu.freeInstance()
    return wall, k


def test_master_reproduces_antislip_run(fmus, reference, tmp_path):
    results = tmp_path / "result.json"
    wall, steps = master(fmus, results)
    got = json.loads(results.read_text())
    print(f"\nFMU master: {steps} steps of {STEP} s in {wall:.2f} s wall time")
    assert got["absent_metrics"] == []
    assert got["stop_reason"].replace("-", " ") == reference["stop_reason"].replace("-", " ")
    assert got["final_time_s"] == reference["final_time_s"]
    # Every metric, bit for bit (JSON floats round-trip exactly).
    assert got["metrics"] == reference["metrics"]


def test_controller_alone_through_simulate_fmu(fmus, tmp_path):
    """Record the controller's inputs and outputs in the lock-step run, then
    replay the inputs through FMPy's simulate_fmu input table."""
    period = 0.016
    per_period = round(period / STEP)
    inputs, outputs = [], []

    def record(k, t, ctrl, to_ctrl):
        if k % per_period:
            return
        row = {}
        for _, dst, type_, names, _, dvr in to_ctrl:
            if names:
                row.update(zip(names, getattr(dst.fmu, f"get{type_}")(dvr)))
        inputs.append((k, row))
        names = ctrl.names("output", "Real")
        outputs.append((k, dict(zip(names, ctrl.fmu.getReal(ctrl.vr(names))))))

    master(fmus, tmp_path / "r.json", record)
    ctrl_md = read_model_description(str(fmus["controller"]))
    in_vars = [v for v in ctrl_md.modelVariables if v.causality == "input"]
    dtype = [("time", np.float64)] + [
        (v.name, {"Real": np.float64, "Integer": np.int32, "Boolean": np.bool_}[v.type]) for v in in_vars
    ]
    # A row half a step before each period start: FMPy holds discrete
    # inputs from the last row at or before its time, so the controller
    # sees exactly the recorded values at the period's doStep.
    rows = []
    for k, row in inputs:
        t = 0.0 if k == 0 else (k - 0.5) * STEP
        rows.append(tuple([t] + [row[v.name] for v in in_vars]))
    table = np.array(rows, dtype=dtype)
    n_periods = len(outputs) - 1  # the last period's reply came after the car stopped
    stop = outputs[n_periods - 1][0] * STEP + 2 * STEP
    names = list(outputs[0][1])
    result = simulate_fmu(
        str(fmus["controller"]),
        fmi_type="CoSimulation",
        step_size=STEP,
        output_interval=STEP,
        stop_time=stop,
        input=table,
        output=names,
    )
    compared = 0
    for k, expected in outputs[:n_periods]:
        # The output after the doStep at t_k, sampled at t_k + STEP.
        i = int(np.argmin(np.abs(result["time"] - (k + 1) * STEP)))
        for name in names:
            assert result[name][i] == expected[name], (k, name, result[name][i], expected[name])
            compared += 1
    assert n_periods > 300 and compared > 300 * len(names)


def test_an_oracle_scenario_is_refused_naming_the_key(tmp_path):
    """paper-straight measures adhesion on the plant's truth: no FMU split."""
    out = tmp_path / "x.fmu"
    done = subprocess.run(
        [str(BIN), "fmu", str(ROOT / "scenarios" / "paper-straight.toml"), "--part", "car", "-o", str(out)],
        capture_output=True, text=True, cwd=ROOT,
    )
    assert done.returncode == 2, done.stderr
    assert "estimator.measurement.side" in done.stderr and "outside controller" in done.stderr
    assert not out.exists()
    # With the wheel-side measurement it exports.
    antislip("fmu", str(ROOT / "scenarios" / "paper-straight.toml"), "--part", "car", "-o", str(out),
             "--set", 'estimator.measurement.side="wheel"')
    assert validate_fmu(str(out)) == []
