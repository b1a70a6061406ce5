"""Sweeps on Dask distributed: a real LocalCluster with worker processes
that talk TCP on localhost, as a cluster's workers would (only the
addresses differ). The 200-run sweep of tests/data/sweep-small.toml gives
the thread pool's rows bit for bit, and still every row exactly once when a
worker process is killed in the middle of it (Dask runs its batches again
elsewhere)."""

from __future__ import annotations

import logging
import os
import signal
import threading
import time
from typing import Iterator

import pytest

import antislip

from conftest import DATA
from sweeps import assert_tables_identical
from test_scenario import same

distributed = pytest.importorskip("distributed")
pa = pytest.importorskip("pyarrow")

SMALL = DATA / "sweep-small.toml"


def local_cluster() -> "distributed.LocalCluster":
    """Two single-threaded worker processes (each under a nanny that
    restarts it if it dies), over TCP on 127.0.0.1; the dashboard on any free port."""
    return distributed.LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        protocol="tcp",
        host="127.0.0.1",
        dashboard_address=":0",  # any free port (the scheduler serves HTTP anyway)
        silence_logs=logging.CRITICAL,
    )


@pytest.fixture(scope="module")
def client() -> "Iterator[distributed.Client]":
    with local_cluster() as cluster, distributed.Client(cluster) as client:
        yield client


@pytest.fixture(scope="module")
def reference() -> "pa.Table":
    """The sweep on this process's thread pool."""
    return antislip.Sweep.from_file(SMALL).to_arrow()


def test_the_workers_are_other_processes_over_tcp(client: "distributed.Client") -> None:
    pids = client.run(os.getpid)
    assert len(pids) == 2 and os.getpid() not in pids.values() and len(set(pids.values())) == 2
    assert all(address.startswith("tcp://127.0.0.1:") for address in pids)


def test_a_dask_cluster_gives_the_thread_pools_rows(client: "distributed.Client", reference: "pa.Table") -> None:
    sweep = antislip.Sweep.from_file(SMALL)
    assert_tables_identical(sweep.to_arrow(client.get_executor(), batch_size=10), reference)
    # The default batching, and the pandas frame.
    df = sweep.run(client.get_executor())
    assert df["index"].tolist() == list(range(200))
    assert_tables_identical(pa.Table.from_pandas(df, preserve_index=False, schema=reference.schema), reference)


def test_the_sweep_function_takes_a_dask_executor(client: "distributed.Client") -> None:
    base = antislip.Scenario.from_file(DATA / "short.toml").with_changes({"simulation.duration_s": 0.2})
    variants = antislip.grid({"seed": [1, 2, 3], "controller.kind": ["smc", "stsmc"]})
    here = antislip.sweep(base, variants)
    there = antislip.sweep(base, variants, executor=client.get_executor())
    assert all(same(a.metrics, b.metrics) for a, b in zip(here, there))
    with pytest.raises(antislip.ParameterError, match="executor"):
        antislip.sweep(base, variants, executor=client.get_executor(), pool="process")


def test_a_worker_killed_mid_sweep_still_gives_every_row_once(reference: "pa.Table") -> None:
    """SIGKILL one worker process while it runs batches: the nanny starts a
    new one, the scheduler gives the lost batches to a live worker, and
    the table is the thread pool's, row for row."""
    sweep = antislip.Sweep.from_file(SMALL)
    with local_cluster() as cluster, distributed.Client(cluster) as client:
        pids = client.run(os.getpid)
        started = threading.Event()
        killed: dict = {}
        result: dict = {}

        def progress(done: int, total: int) -> None:
            if done >= 20:
                started.set()

        def work() -> None:
            try:
                result["table"] = sweep.to_arrow(client.get_executor(), batch_size=5, progress=progress)
            except BaseException as e:  # re-raised below, in the test's thread
                result["error"] = e

        runner = threading.Thread(target=work)
        runner.start()
        assert started.wait(120), "no batch finished"
        deadline = time.monotonic() + 30
        while not killed and time.monotonic() < deadline:
            for address, tasks in client.processing().items():
                if tasks and address in pids:
                    killed.update(address=address, pid=pids[address], tasks=list(tasks))
                    os.kill(pids[address], signal.SIGKILL)
                    break
            time.sleep(0.01)
        runner.join(300)
        assert not runner.is_alive()
        if "error" in result:
            raise result["error"]
        assert killed["tasks"], killed
        with pytest.raises(ProcessLookupError):
            os.kill(killed["pid"], 0)
        # The scheduler saw that worker go (the nanny's new one has another address).
        assert killed["address"] not in client.scheduler_info()["workers"]
        table = result["table"]
        assert table.column("index").to_pylist() == list(range(200))
        assert_tables_identical(table, reference)

