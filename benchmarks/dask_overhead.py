"""CPU time an idle Dask LocalCluster burns, at Dask's defaults and at graindrag's settings.

A sweep's runs are long Numba calls, so whatever Dask's servers do between them (event-loop
ticks, the workers' stack profiler, the nannies' memory polls, the system monitors) is taken
from the runs. This starts a LocalCluster shaped like the sweep's (``--workers``
single-threaded worker processes; the scheduler and nannies live in this process), lets it
sit idle for ``--seconds`` and reports the CPU seconds (user + system) of this process and of
each worker, once with Dask's defaults and once with
:data:`graindrag.study.sweep.LOCAL_CLUSTER_QUIET`.

    python benchmarks/dask_overhead.py [--workers 2] [--seconds 20] [--json]

``--json`` prints one line: for each setting, ``main_cpu_s``, ``workers_cpu_s`` and
``core_fraction`` (all their CPU time over the idle time: the share of one core spent).
"""

from __future__ import annotations

import argparse
import json
import os
import time
from typing import Any


def idle_cost(config: dict[str, Any], workers: int, seconds: float) -> dict[str, Any]:
    """CPU seconds of the client process and of each worker over ``seconds`` of idling."""
    import dask
    import psutil
    from distributed import Client, LocalCluster

    with dask.config.set(config):
        cluster = LocalCluster(
            n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=":0"
        )
        client = Client(cluster)
    try:
        time.sleep(2.0)  # let start-up finish
        procs = [psutil.Process()] + [psutil.Process(p) for p in client.run(os.getpid).values()]

        def cpu() -> list[float]:
            return [p.cpu_times().user + p.cpu_times().system for p in procs]

        before = cpu()
        time.sleep(seconds)
        used = [b - a for a, b in zip(before, cpu(), strict=True)]
    finally:
        client.close()
        cluster.close()
    return {
        "main_cpu_s": round(used[0], 3),
        "workers_cpu_s": [round(u, 3) for u in used[1:]],
        "core_fraction": round(sum(used) / seconds, 4),
    }


def main() -> None:
    from graindrag.study.sweep import LOCAL_CLUSTER_QUIET

    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--seconds", type=float, default=20.0)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    result = {
        "workers": args.workers,
        "seconds": args.seconds,
        "dask_defaults": idle_cost({}, args.workers, args.seconds),
        "graindrag": idle_cost(LOCAL_CLUSTER_QUIET, args.workers, args.seconds),
    }
    if args.json:
        print(json.dumps(result))
        return
    for name in ("dask_defaults", "graindrag"):
        r = result[name]
        print(
            f"{name:>14}: main {r['main_cpu_s']:.2f} s, workers {r['workers_cpu_s']} s over "
            f"{args.seconds:g} s idle: {100 * r['core_fraction']:.1f}% of one core"
        )


if __name__ == "__main__":
    main()
