"""read_mcap on logs in the CLI's format (JSON messages, jsonschema
schemas, log time = simulated time in ns; the car's streams on /vehicle,
/track, /speed, the per-axle ones on /axle{i}/plant, …), written here with
the mcap package's writer from a run's streams."""

from __future__ import annotations

import json
import math
import pathlib
from typing import Any, Dict, Iterable, List, Mapping, Optional, Tuple

import numpy as np
import pytest
from numpy.testing import assert_array_equal

import antislip

from conftest import assert_same_streams

mcap_writer = pytest.importorskip("mcap.writer")

Columns = Mapping[str, "np.ndarray[Any, Any]"]


def json_value(v: Any) -> Any:
    v = v.item() if hasattr(v, "item") else v
    return None if isinstance(v, float) and math.isnan(v) else v


def topics(streams: Mapping[str, Columns]) -> Iterable[Tuple[str, str, List[float], List[Dict[str, Any]]]]:
    """(stream, topic, times, records) as the CLI lays a run out: one topic
    per car stream, one per axle and per-axle stream (/axle1/... first)."""
    for name, columns in streams.items():
        fields = [k for k in columns if k != "time_s"]
        times = list(columns["time_s"])
        if name in antislip.AXLE_STREAMS:
            axles = columns[fields[0]].shape[1]
            for a in range(axles):
                records = [{k: json_value(columns[k][i, a]) for k in fields} for i in range(len(times))]
                yield name, f"/axle{a + 1}/{name}", times, records
        else:
            records = [{k: json_value(columns[k][i]) for k in fields} for i in range(len(times))]
            yield name, f"/{name}", times, records


def write_log(
    path: pathlib.Path,
    layout: Iterable[Tuple[str, str, List[float], List[Dict[str, Any]]]],
    encoding: str = "json",
    metadata: Optional[Dict[str, str]] = None,
) -> None:
    with open(path, "wb") as f:
        writer = mcap_writer.Writer(f)
        writer.start(profile="", library="antislip-tests")
        schemas: Dict[str, int] = {}
        for name, topic, times, records in layout:
            if name not in schemas:
                properties = {
                    k: {"type": "boolean" if isinstance(v, bool) else "number"} for k, v in (records or [{}])[0].items()
                }
                schema = {"type": "object", "properties": properties}
                schemas[name] = writer.register_schema(
                    name=f"antislip.{name}", encoding="jsonschema", data=json.dumps(schema).encode()
                )
            channel = writer.register_channel(topic=topic, message_encoding=encoding, schema_id=schemas[name])
            for t, record in zip(times, records):
                stamp = round(t * 1e9)
                writer.add_message(channel, log_time=stamp, data=json.dumps(record).encode(), publish_time=stamp)
        writer.add_metadata("scenario", metadata or {"text": "seed = 1"})
        writer.finish()


@pytest.fixture(scope="module")
def metro_result() -> antislip.RunResult:
    from conftest import DATA

    return antislip.Scenario.from_file(DATA / "metro.toml").with_changes({"simulation.duration_s": 0.4}).run()


def test_read_mcap_round_trips_a_one_axle_run(short_result: antislip.RunResult, tmp_path: pathlib.Path) -> None:
    path = tmp_path / "run.mcap"
    write_log(path, topics(short_result.streams))
    log = antislip.read_mcap(path)
    assert_same_streams(log, short_result.streams)
    assert log["plant"]["slip_m_s"].shape == (len(log["plant"]["time_s"]), 1)
    assert log["plant"]["wheel_locked"].dtype == np.bool_
    assert log["track"]["segment"].dtype == np.uint32  # the run's dtype, not just "an integer"
    assert antislip.read_mcap_metadata(path) == {"scenario": {"text": "seed = 1"}}


def test_read_mcap_round_trips_a_four_axle_run(metro_result: antislip.RunResult, tmp_path: pathlib.Path) -> None:
    path = tmp_path / "metro.mcap"
    # Topics registered in a scrambled order: the streams still come back
    # in STREAMS order, the axles by their numbers.
    layout = sorted(topics(metro_result.streams), key=lambda x: x[1], reverse=True)
    assert layout[0][1] == "/vehicle" and layout[-1][1] == "/axle1/controller"
    write_log(path, layout)
    log = antislip.read_mcap(path)
    assert list(log) == antislip.STREAMS
    assert_same_streams(log, metro_result.streams)
    assert log["plant"]["position_m"].shape[1] == 4


def test_null_is_nan(tmp_path: pathlib.Path) -> None:
    path = tmp_path / "nan.mcap"
    records: List[Dict[str, Any]] = [{"x": 1.5}, {"x": None}, {"x": 2}]
    write_log(path, [("other", "/other", [0.0, 1e-6, 2e-6], records)])
    log = antislip.read_mcap(path)
    x = log["other"]["x"]
    assert x.dtype == np.float64 and x[0] == 1.5 and math.isnan(x[1]) and x[2] == 2.0
    assert_array_equal(log["other"]["time_s"], [0.0, 1e-6, 2e-6])


def test_a_null_in_a_float_field_of_an_axle_is_nan(metro_result: antislip.RunResult, tmp_path: pathlib.Path) -> None:
    streams = {"plant": dict(metro_result["plant"])}
    mu = streams["plant"]["mu"].copy()
    mu[3, 2] = np.nan
    streams["plant"]["mu"] = mu
    path = tmp_path / "nan.mcap"
    write_log(path, topics(streams))
    got = antislip.read_mcap(path)["plant"]["mu"]
    assert math.isnan(got[3, 2]) and np.isnan(got).sum() == 1
    assert_array_equal(got[~np.isnan(got)], mu[~np.isnan(mu)])


def test_a_log_of_the_old_single_wheelset_topics_reads_as_one_axle(short_result: antislip.RunResult, tmp_path: pathlib.Path) -> None:
    path = tmp_path / "old.mcap"
    layout = [
        (name, topic.replace("/axle1", ""), times, records)
        for name, topic, times, records in topics(short_result.streams)
        if name != "vehicle"
    ]
    assert {topic for _, topic, _, _ in layout} == {"/track", "/plant", "/sensors", "/estimator", "/controller"}
    write_log(path, layout)
    log = antislip.read_mcap(path)
    assert list(log) == ["track", "plant", "sensors", "estimator", "controller"]
    assert log["plant"]["slip_m_s"].shape == short_result["plant"]["slip_m_s"].shape
    assert_array_equal(log["plant"]["slip_m_s"], short_result["plant"]["slip_m_s"])


def test_a_car_with_an_axle_missing_is_refused(metro_result: antislip.RunResult, tmp_path: pathlib.Path) -> None:
    path = tmp_path / "gap.mcap"
    layout = [x for x in topics({"plant": metro_result["plant"]}) if x[1] != "/axle3/plant"]
    write_log(path, layout)
    with pytest.raises(antislip.LogError, match=r"/axle4/plant but no /axle3/plant"):
        antislip.read_mcap(path)


def test_axles_at_different_times_are_refused(metro_result: antislip.RunResult, tmp_path: pathlib.Path) -> None:
    path = tmp_path / "times.mcap"
    layout = list(topics({"sensors": metro_result["sensors"]}))
    name, topic, times, records = layout[1]
    layout[1] = (name, topic, times[:-1], records[:-1])
    write_log(path, layout)
    with pytest.raises(antislip.LogError, match=r"/axle2/sensors has \d+ messages at other times than /axle1/sensors"):
        antislip.read_mcap(path)


def test_both_the_old_and_the_new_topic_of_a_stream_are_refused(short_result: antislip.RunResult, tmp_path: pathlib.Path) -> None:
    path = tmp_path / "both.mcap"
    layout = list(topics({"sensors": short_result["sensors"]}))
    name, topic, times, records = layout[0]
    write_log(path, [*layout, (name, "/sensors", times, records)])
    with pytest.raises(antislip.LogError, match="both /axle1/sensors and /sensors"):
        antislip.read_mcap(path)


def test_a_log_that_is_not_json_is_refused(short_result: antislip.RunResult, tmp_path: pathlib.Path) -> None:
    path = tmp_path / "cbor.mcap"
    write_log(path, topics({"track": short_result["track"]}), encoding="cbor")
    with pytest.raises(antislip.LogError, match="not JSON"):
        antislip.read_mcap(path)


def test_a_file_that_is_not_mcap_is_refused(tmp_path: pathlib.Path) -> None:
    path = tmp_path / "text.mcap"
    path.write_text("not a log")
    with pytest.raises(antislip.LogError, match="not a readable MCAP log"):
        antislip.read_mcap(path)
    with pytest.raises(FileNotFoundError):
        antislip.read_mcap(tmp_path / "missing.mcap")
