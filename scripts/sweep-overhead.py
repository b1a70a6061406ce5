#!/usr/bin/env python3
"""Measures what a sweep costs on this machine, side by side: runs per
second on one core, on a thread pool, and on a Dask LocalCluster of worker
processes over TCP (the same number of workers), and the fixed cost of one
task (one batch) on each. docs/sweeps-on-a-cluster.md quotes its output.

    .venv/bin/python scripts/sweep-overhead.py [SWEEP.toml] [--workers 2] [--repeats 3]

The three ways alternate within each repeat (thread pool, cluster, thread
pool, ...), so a load change on the machine touches them alike; medians
are reported. Needs the `dask` extra (dask[distributed], pyarrow).

- one core: every run of the sweep in one thread, one run per batch
  (the work itself: seconds per run, t_run);
- thread pool / LocalCluster, whole sweep: wall time of `Sweep.to_arrow`
  with the default batching; overhead = wall / (runs · t_run / workers) - 1;
- per-task cost: the same sweep cut to runs of 1 ms of simulated time
  (almost no work), one run per batch: wall · workers / tasks is what
  one task costs the executor beyond its runs.
"""

from __future__ import annotations

import argparse
import logging
import os
import pathlib
import pickle
import statistics
import sys
import time
import tomllib

import antislip

ROOT = pathlib.Path(__file__).resolve().parent.parent


def timed(f) -> float:  # type: ignore[no-untyped-def]
    start = time.perf_counter()
    f()
    return time.perf_counter() - start


def cpu_seconds() -> float:
    """CPU time (user + system) of this process and every process it
    started (the LocalCluster's nannies and workers), so far."""
    import psutil

    total = 0.0
    for p in [psutil.Process(), *psutil.Process().children(recursive=True)]:
        try:
            t = p.cpu_times()
            total += t.user + t.system
        except psutil.NoSuchProcess:
            pass
    return total


def cpu_of(f) -> float:  # type: ignore[no-untyped-def]
    """The CPU time that calling f costs this process tree: on a loaded
    machine, what a run costs in core-seconds, whatever share of the cores
    it got."""
    start = cpu_seconds()
    f()
    return cpu_seconds() - start


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("sweep", nargs="?", type=pathlib.Path, default=ROOT / "crates/py/tests/data/sweep-small.toml")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--batch-size", type=int, default=None, help="runs per task (default: Sweep.run's choice)")
    parser.add_argument("--saturation", default=None,
                        help="distributed.scheduler.worker-saturation for the LocalCluster "
                             "(Dask's default 1.1 holds tasks on the scheduler; 'inf' sends them all to the workers)")
    args = parser.parse_args()

    import concurrent.futures

    import distributed

    sweep = antislip.Sweep.from_file(args.sweep)
    n = len(sweep)
    # The same sweep with (almost) no work per run: the per-task cost.
    document = tomllib.loads(args.sweep.read_text())
    changes = document.setdefault("set", {})
    if isinstance(changes.get("simulation"), dict):
        changes["simulation"]["duration_s"] = 0.001
    else:
        changes["simulation.duration_s"] = 0.001
    tiny = antislip.Sweep.from_dict(document, str(args.sweep), base_dir=args.sweep.parent)
    batch = args.batch_size
    print(f"sweep {args.sweep} ({n} runs), {args.workers} workers, {os.cpu_count()} CPUs, "
          f"load {os.getloadavg()[0]:.2f}", file=sys.stderr)
    load_before = os.getloadavg()[0]

    serial, threads, dask, tiny_threads, tiny_dask = [], [], [], [], []
    cpu_threads, cpu_dask = [], []
    if args.saturation is not None:
        import dask as dask_config

        dask_config.config.set({"distributed.scheduler.worker-saturation": float(args.saturation)})
    with distributed.LocalCluster(
        n_workers=args.workers, threads_per_worker=1, processes=True, protocol="tcp", host="127.0.0.1",
        dashboard_address=":0", silence_logs=logging.CRITICAL,
    ) as cluster, distributed.Client(cluster) as client:
        executor = client.get_executor()
        with concurrent.futures.ThreadPoolExecutor(max_workers=args.workers) as pool:
            # Warm up both (imports on the workers, first runs).
            sweep.to_arrow(pool, indices=range(min(n, 8)))
            sweep.to_arrow(executor, indices=range(min(n, 8)))
            for r in range(args.repeats):
                serial.append(timed(lambda: [b.run() for b in sweep.batches(batch_size=1)]) / n)
                threads.append(timed(lambda: sweep.to_arrow(pool, batch_size=batch)))
                dask.append(timed(lambda: sweep.to_arrow(executor, batch_size=batch)))
                cpu_threads.append(cpu_of(lambda: sweep.to_arrow(pool, batch_size=batch)))
                cpu_dask.append(cpu_of(lambda: sweep.to_arrow(executor, batch_size=batch)))
                tiny_threads.append(timed(lambda: tiny.to_arrow(pool, batch_size=1)))
                tiny_dask.append(timed(lambda: tiny.to_arrow(executor, batch_size=1)))
                print(f"repeat {r + 1}: t_run {serial[-1] * 1e3:.2f} ms, threads {threads[-1]:.2f} s, "
                      f"dask {dask[-1]:.2f} s", file=sys.stderr)
        tiny_serial = timed(lambda: [b.run() for b in tiny.batches(batch_size=1)]) / n

    # What sending a run to another process costs, in CPU time of the
    # thread that does it (less sensitive to the machine's load than wall
    # time): the client builds and pickles each variant, the worker reads
    # it back (parse and validate its scenario).
    batches_all = sweep.batches(batch_size=n)
    start = time.thread_time()
    blobs = [pickle.dumps(b) for b in batches_all]
    dumps = (time.thread_time() - start) / n
    start = time.thread_time()
    loaded = [pickle.loads(b) for b in blobs]
    loads = (time.thread_time() - start) / n
    start = time.thread_time()
    for b in loaded:
        b.run()
    run_shipped = (time.thread_time() - start) / n
    start = time.thread_time()
    for b in batches_all:
        b.run()
    run_here = (time.thread_time() - start) / n
    t_run = statistics.median(serial)
    ideal = n * t_run / args.workers
    th, dk = statistics.median(threads), statistics.median(dask)
    per_task_threads = statistics.median(tiny_threads) * args.workers / n - tiny_serial
    per_task_dask = statistics.median(tiny_dask) * args.workers / n - tiny_serial
    batches = len(sweep.batches(batch_size=batch, workers=args.workers))
    saturation = "Dask's default" if args.saturation is None else args.saturation
    print(f"| what | {args.workers} workers, worker-saturation {saturation}, medians of {args.repeats} "
          f"(load {load_before:.1f} -> {os.getloadavg()[0]:.1f}) |")
    print("|---|---|")
    print(f"| one run, one core (t_run) | {t_run * 1e3:.1f} ms ({1 / t_run:.1f} runs/s per core) |")
    print(f"| whole sweep, ideal ({n} · t_run / {args.workers}) | {ideal:.2f} s |")
    print(f"| thread pool, {batches} batches | {th:.2f} s ({n / th:.1f} runs/s, {100 * (th / ideal - 1):+.1f} % against ideal) |")
    print(f"| Dask LocalCluster, {batches} batches | {dk:.2f} s ({n / dk:.1f} runs/s, {100 * (dk / ideal - 1):+.1f} % against ideal) |")
    ratios = sorted(d / t for d, t in zip(dask, threads))
    print(f"| Dask against thread pool, per repeat | median {100 * (statistics.median(ratios) - 1):+.1f} % "
          f"(from {100 * (ratios[0] - 1):+.1f} to {100 * (ratios[-1] - 1):+.1f} %) |")
    ct, cd = statistics.median(cpu_threads), statistics.median(cpu_dask)
    cpu_ratios = sorted(d / t for d, t in zip(cpu_dask, cpu_threads))
    print(f"| CPU time of the whole sweep (all processes): thread pool / Dask | {ct:.2f} / {cd:.2f} core-s "
          f"({1e3 * ct / n:.1f} / {1e3 * cd / n:.1f} ms per run) |")
    print(f"| Dask against thread pool in CPU time, per repeat | median {100 * (statistics.median(cpu_ratios) - 1):+.1f} % "
          f"(from {100 * (cpu_ratios[0] - 1):+.1f} to {100 * (cpu_ratios[-1] - 1):+.1f} %) |")
    print(f"| cost of one task beyond its runs: thread pool | {per_task_threads * 1e3:.2f} ms |")
    print(f"| cost of one task beyond its runs: Dask LocalCluster | {per_task_dask * 1e3:.2f} ms |")
    print(f"| CPU per run, here: build the variant and run it | {run_here * 1e3:.2f} ms |")
    print(f"| CPU per run, shipped: client builds and pickles it / worker unpickles it / worker runs it | "
          f"{dumps * 1e3:.2f} / {loads * 1e3:.2f} / {run_shipped * 1e3:.2f} ms ({len(blobs[0]) / n:.0f} bytes per run) |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
