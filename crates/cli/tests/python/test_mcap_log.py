"""The antislip MCAP log read by the PyPI `mcap` package.

Runs the built binary (path in the ANTISLIP_BIN environment variable; the
tests are skipped when it is unset) to write a log of a shipped scenario,
then checks it with `mcap.reader.make_reader`: the topics (`/vehicle`,
`/track`, `/speed` with a reference-speed estimator, and
`/axle{i}/{plant,sensors,estimator,controller}` for each axle), the message
counts (one per control period, the estimators one per estimation period),
non-decreasing log times, the metadata records, and every message valid
against its channel's JSON schema (compiled by `fastjsonschema`, which is
checked to agree with `jsonschema`, the reference validator, on the first
message of every schema and on broken variants of it). The shipped scenarios
include the paper's single wheelset (`paper-straight`) and the four-axle
metro car (`metro-4-low-adhesion-*`, run for its first 8 s here).

Needs: pytest, mcap (which brings zstandard and lz4), jsonschema, fastjsonschema.
"""

from __future__ import annotations

import concurrent.futures
import functools
import json
import os
import subprocess
from pathlib import Path

import pytest

mcap_reader = pytest.importorskip("mcap.reader")
jsonschema = pytest.importorskip("jsonschema")
fastjsonschema = pytest.importorskip("fastjsonschema")

REPO = Path(__file__).resolve().parents[4]
SCENARIOS = REPO / "scenarios"
FIXTURE = Path(__file__).resolve().parents[1] / "fixtures" / "small.toml"
AXLE_STREAMS = ("plant", "sensors", "estimator", "controller")
SCHEMAS = {
    "vehicle": "antislip.VehicleSample",
    "track": "antislip.TrackSample",
    "speed": "antislip.SpeedSample",
    "plant": "antislip.PlantSample",
    "sensors": "antislip.SensorSample",
    "estimator": "antislip.EstimatorSample",
    "controller": "antislip.ControllerSample",
}

# The shipped scenarios whose shape the tests know: (axles, whether the
# scenario has a reference-speed estimator, so a /speed topic).
KNOWN_SHAPES = {
    "paper-straight": (1, False),
    "metro-4-low-adhesion-kalman": (4, True),
    "metro-4-low-adhesion-fastest-axle": (4, True),
    "metro-4-tacho-dropout-kalman": (4, True),
    "metro-4-dry-low-dry-kalman": (4, True),
    "metro-4-cleaning-kalman": (4, True),
    "metro-4-downhill-3pct-kalman": (4, True),
}
# Car scenarios are cut to their first 8 s (5 s coasting, 3 s braking): a
# whole 4-axle stop is ~670 000 messages, too many to validate one by one in
# Python (the Rust tests run it whole).
CAR_RUN = ("--set", "simulation.duration_s=8")


def topics(axles: int, speed: bool) -> set[str]:
    """The topics of a run of `axles` axles (with `/speed` if `speed`)."""
    names = {"/vehicle", "/track"} | {
        f"/axle{i}/{stream}" for i in range(1, axles + 1) for stream in AXLE_STREAMS
    }
    return names | {"/speed"} if speed else names


def is_car(scenario: Path) -> bool:
    """Whether the scenario describes a vehicle of its own (`[vehicle]`)."""
    return any(line.strip() == "[vehicle]" for line in scenario.read_text().splitlines())


def shape(scenario: Path, summary: dict) -> tuple[int, bool]:
    """The axles (one metrics entry each in the run's summary) and whether
    the scenario has a `[speed_estimator]`; checked against KNOWN_SHAPES."""
    text = scenario.read_text().splitlines()
    found = (len(summary["metrics"]["axles"]), any(line.strip() == "[speed_estimator]" for line in text))
    assert KNOWN_SHAPES.get(scenario.stem, found) == found, scenario.stem
    return found


BIN = os.environ.get("ANTISLIP_BIN")
pytestmark = pytest.mark.skipif(not BIN, reason="ANTISLIP_BIN is not set")


def scenario_files() -> list[Path]:
    files = sorted(SCENARIOS.glob("*.toml"))
    return files or [FIXTURE]


def write_log(scenario: Path, out: Path, *extra: str) -> dict:
    """Runs `antislip run SCENARIO -o OUT --json` and returns the summary."""
    assert BIN is not None
    result = subprocess.run(
        [BIN, "run", str(scenario), "-o", str(out), "--json", *extra],
        capture_output=True,
        text=True,
        check=False,
        timeout=300,
    )
    assert result.returncode == 0, result.stderr
    assert "panicked" not in result.stderr
    return json.loads(result.stdout)


@functools.lru_cache(maxsize=None)
def read_log(path: Path):
    """Schemas, channels, messages and metadata through make_reader (once per file)."""
    with path.open("rb") as f:
        reader = mcap_reader.make_reader(f)
        summary = reader.get_summary()
        assert summary is not None, "the log has no summary section"
        messages = [
            (schema, channel, message)
            for schema, channel, message in reader.iter_messages(log_time_order=False)
        ]
    with path.open("rb") as f:
        metadata = {m.name: dict(m.metadata) for m in mcap_reader.make_reader(f).iter_metadata()}
    return summary, messages, metadata


def run_args(scenario: Path) -> tuple[str, ...]:
    return CAR_RUN if is_car(scenario) else ()


@pytest.fixture(scope="module")
def logs(tmp_path_factory) -> dict[str, tuple[Path, dict, Path]]:
    out = tmp_path_factory.mktemp("logs")

    def one(scenario: Path) -> tuple[str, tuple[Path, dict, Path]]:
        log = out / f"{scenario.stem}.mcap"
        return scenario.stem, (log, write_log(scenario, log, *run_args(scenario)), scenario)

    # The runs are processes of their own: as many at once as there are cores.
    with concurrent.futures.ThreadPoolExecutor(max_workers=os.cpu_count() or 1) as pool:
        return dict(pool.map(one, scenario_files()))


def test_topics_schemas_and_encodings(logs):
    assert set(KNOWN_SHAPES) <= set(logs), "a scenario the tests know is gone"
    for name, (log, result, scenario) in logs.items():
        summary, _, _ = read_log(log)
        names = {c.topic for c in summary.channels.values()}
        assert names == topics(*shape(scenario, result)), name
        for channel in summary.channels.values():
            assert channel.message_encoding == "json"
            schema = summary.schemas[channel.schema_id]
            assert schema.encoding == "jsonschema"
            assert schema.name == SCHEMAS[channel.topic.rsplit("/", 1)[-1]], channel.topic
            jsonschema.Draft202012Validator.check_schema(json.loads(schema.data))
        # One schema per sample type, shared by every axle's channel.
        assert len(summary.schemas) == len(SCHEMAS) - (0 if shape(scenario, result)[1] else 1)


def test_counts_and_monotonic_times(logs):
    for name, (log, result, scenario) in logs.items():
        summary, messages, _ = read_log(log)
        counts: dict[str, int] = {}
        times: dict[str, list[int]] = {}
        last = -1
        sequences: dict[str, int] = {}
        for _, channel, message in messages:
            assert message.log_time >= last, f"{name}: time goes back on {channel.topic}"
            assert message.publish_time == message.log_time
            last = message.log_time
            expected = sequences.get(channel.topic, 0)
            assert message.sequence == expected
            sequences[channel.topic] = expected + 1
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            times.setdefault(channel.topic, []).append(message.log_time)
        assert set(counts) == topics(*shape(scenario, result))
        # One message per control period on every control-period topic, at
        # the same times; the estimators of all axles every estimation
        # period (a whole number of control periods), at the same times.
        control = times["/vehicle"]
        period = control[1] - control[0]
        assert all(b - a == period for a, b in zip(control, control[1:]))
        for topic, t in times.items():
            if topic.endswith("/estimator"):
                assert t == times["/axle1/estimator"], f"{name}: {topic}"
            else:
                assert t == control, f"{name}: {topic} is not one per control period"
        estimator = times["/axle1/estimator"]
        assert estimator[0] == control[0]
        every = estimator[1] - estimator[0]
        assert every % period == 0
        assert all(b - a == every for a, b in zip(estimator, estimator[1:]))
        assert len(estimator) == -(-len(control) // (every // period))
        stats = summary.statistics
        assert stats.message_count == len(messages)
        assert stats.message_end_time == last
        by_id = {c.id: c.topic for c in summary.channels.values()}
        assert {by_id[i]: n for i, n in stats.channel_message_counts.items()} == counts
        # The log ends at the run's final simulated time (within one period).
        assert last <= round(result["final_time_s"] * 1e9) + 1_000_000


def test_every_message_is_valid_against_its_schema(logs):
    for name, (log, _, _) in logs.items():
        summary, messages, _ = read_log(log)
        validators = {
            schema_id: fastjsonschema.compile(json.loads(schema.data))
            for schema_id, schema in summary.schemas.items()
        }
        for schema, channel, message in messages:
            try:
                validators[schema.id](json.loads(message.data))
            except fastjsonschema.JsonSchemaException as e:
                pytest.fail(f"{name} {channel.topic} at {message.log_time}: {e.message}")


def broken_variants(document: dict) -> list[dict]:
    """Each a copy of `document` with one defect: a field of the wrong
    type, a field missing, a field too many."""
    key = next(iter(document))
    wrong_type = dict(document, **{key: "not a number" if not isinstance(document[key], str) else 1.5})
    missing = {k: v for k, v in document.items() if k != key}
    extra = dict(document, unexpected_field=1.0)
    return [wrong_type, missing, extra]


def test_the_compiled_schemas_agree_with_the_reference_validator(logs):
    checked = 0
    for name, (log, _, _) in logs.items():
        summary, messages, _ = read_log(log)
        first = {}
        for schema, _, message in messages:
            first.setdefault(schema.id, json.loads(message.data))
        for schema_id, schema in summary.schemas.items():
            definition = json.loads(schema.data)
            fast = fastjsonschema.compile(definition)
            reference = jsonschema.Draft202012Validator(definition)
            for document, valid in [(first[schema_id], True)] + [(d, False) for d in broken_variants(first[schema_id])]:
                assert reference.is_valid(document) is valid, (name, schema.name, document)
                try:
                    fast(document)
                    fast_valid = True
                except fastjsonschema.JsonSchemaException:
                    fast_valid = False
                assert fast_valid is valid, (name, schema.name, document)
                checked += 1
    assert checked >= 4 * 7, checked


def test_metadata(logs):
    for name, (log, result, _) in logs.items():
        _, _, metadata = read_log(log)
        assert set(metadata) >= {"antislip", "scenario", "summary"}
        assert metadata["antislip"]["version"]
        scenario = metadata["scenario"]
        assert scenario["name"] == result["scenario"]
        assert int(scenario["seed"]) == result["seed"]
        assert scenario["controller"] == result["controller"]
        source = Path(scenario["file"]).read_text()
        overrides = json.loads(scenario["overrides"])
        if overrides:
            # A car's first 8 s: the text after the override.
            assert overrides == [CAR_RUN[1]], name
            assert "duration_s = 8" in scenario["toml"], name
        else:
            assert scenario["toml"] == source
        summary = metadata["summary"]
        assert json.loads(summary["metrics"]) == result["metrics"]
        assert json.loads(summary["warnings"]) == result["warnings"]
        assert summary["stop_reason"] == result["stop_reason"]


def test_four_axles_have_their_own_samples(logs):
    """The metro car (its first 8 s): 1 ms control periods, estimators every
    16 ms, on every axle; each axle at its own offset (0, 2.5, 15, 17.5 m)
    and the normal loads sharing the weight M g; v̂ on /speed is the speed
    given to the units."""
    log, _, _ = logs["metro-4-low-adhesion-kalman"]
    _, messages, _ = read_log(log)
    columns: dict[str, list[dict]] = {}
    for _, channel, message in messages:
        columns.setdefault(channel.topic, []).append(json.loads(message.data))
    assert len(columns["/vehicle"]) == 8001
    assert len(columns["/speed"]) == 8001
    for i in range(1, 5):
        for stream in ("plant", "sensors", "controller"):
            assert len(columns[f"/axle{i}/{stream}"]) == 8001
        assert len(columns[f"/axle{i}/estimator"]) == 501  # ⌈8001 / 16⌉
    for k, lead in enumerate(columns["/axle1/plant"]):
        for axle, offset in ((2, 2.5), (3, 15.0), (4, 17.5)):
            x = columns[f"/axle{axle}/plant"][k]["position_m"]
            assert lead["position_m"] - x == pytest.approx(offset, abs=1e-9)
        total = sum(columns[f"/axle{i}/plant"][k]["normal_load_n"] for i in range(1, 5))
        assert total == pytest.approx(62_000 * 9.81, rel=1e-6)
    v_hat = [m["speed_m_s"] for m in columns["/speed"]]
    assert [m["speed_estimate_m_s"] for m in columns["/vehicle"]] == v_hat
    for i in range(1, 5):
        assert [m["speed_m_s"] for m in columns[f"/axle{i}/sensors"]] == v_hat


@pytest.mark.parametrize("name", ["paper-straight", "metro-4-low-adhesion-kalman"])
def test_same_seed_same_bytes(tmp_path, name):
    scenario = SCENARIOS / f"{name}.toml"
    short = ("--set", "simulation.duration_s=6") if is_car(scenario) else ()
    a, b = tmp_path / "a.mcap", tmp_path / "b.mcap"
    write_log(scenario, a, "--seed", "5", *short)
    write_log(scenario, b, "--seed", "5", *short)
    assert a.read_bytes() == b.read_bytes()
