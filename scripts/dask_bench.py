"""Throughput of the parameter study on a local Dask cluster of 1 worker against 2.

The same draws run through ``--scheduler``'s code path (``monte_carlo(scheduler=...)``) on a
cluster of one single-threaded worker process, then of two; the ratio of the two rates is
what the second worker brings (2 on an idle machine of 2 cores or more, less when other work
shares the cores). Every worker has imported the project and designed the controllers before
the clock starts (a sweep's steady state); the two runs' numbers must be the same bit for
bit. Bare ``mj_step`` in C is measured beside it, with the machine's load average.

    .venv/bin/python scripts/dask_bench.py [--draws 8] [--controllers lqr,lqg] [--json]
"""

import argparse
import json
import os
import time

import distributed

from bbmujoco.analysis.parameter_study import monte_carlo, run_draw
from bbmujoco.analysis.uncertainty import Uncertainty
from bbmujoco.bench import bare_rate
from bbmujoco.machine.params import BallBeamParams


def _timed(names: list[str], p: BallBeamParams, draws: int, workers: int) -> tuple[float, list]:
    """Draws per second on a local cluster of ``workers`` processes, and the draws' results."""
    with distributed.LocalCluster(
        n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=":0"
    ) as cluster, distributed.Client(cluster) as client:
        client.run(run_draw, names, p, Uncertainty(), 1, 0)  # warm: imports, designs
        start = time.perf_counter()
        mc = monte_carlo(names, p, draws, seed=0, scheduler=cluster.scheduler_address)
        elapsed = time.perf_counter() - start
    return draws / elapsed, mc.results


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--draws", type=int, default=8)
    parser.add_argument("--controllers", default="lqr,lqg")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    names = args.controllers.split(",")
    p = BallBeamParams()
    load_before = os.getloadavg()[0]
    one, results_one = _timed(names, p, args.draws, 1)
    two, results_two = _timed(names, p, args.draws, 2)
    load_after = os.getloadavg()[0]
    if repr(results_one) != repr(results_two):  # repr: every float exactly, NaN included
        raise SystemExit("dask_bench: 1 and 2 workers gave different numbers")
    mj_step = bare_rate(p, 20_000, rounds=5)
    out = {
        "draws": args.draws,
        "controllers": names,
        "draws_per_s_1_worker": one,
        "draws_per_s_2_workers": two,
        "ratio_2_over_1": two / one,
        "mj_step_per_s": mj_step,
        "cores": os.cpu_count(),
        "load_average_1min": [load_before, load_after],
    }
    if args.json:
        print(json.dumps(out))
        return
    print(f"{'1 worker':<12} {one:8.3f} draws/s")
    print(f"{'2 workers':<12} {two:8.3f} draws/s")
    print(f"{'ratio':<12} {two / one:8.2f}x   ({args.draws} draws of {', '.join(names)})")
    print(f"{'mj_step':<12} {mj_step:8.4g} steps/s (bare, in C, same run)")
    print(f"machine: {os.cpu_count()} cores, 1-min load {load_before:.1f} -> {load_after:.1f}")


if __name__ == "__main__":
    main()
