"""``python -m bench.scale``: what the rollover-speed sweep costs, and how it scales with workers.

Runs the same sweep (rollover speed of each controller, the CLI's defaults)
once per worker count in ``--workers`` (default ``1,2``), each time from an
empty checkpoint, and prints wall time, runs, runs per second per worker and
the speed-up against the first worker count. The sweep's sequence of runs
does not depend on the worker count (:func:`bench.sweep.drive`), so every
measurement does the same work.

Measure on an otherwise idle machine: other processes on the same cores
show up directly as lost speed-up. The ``busy`` column separates the two
causes: it is the share of worker time spent inside runs (the sweep's own
scheduling efficiency); a speed-up below ``workers x busy`` comes from each
run getting slower (``mean run s``), i.e. from CPU contention.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time

from bench.config import ConfigError, RunConfig
from bench.search import Lattice
from bench.sweep import (
    DEFAULT_RUN_FN,
    OneLineParser,
    drive,
    load_run_fn,
    parse_range,
    speed_searches,
)


def measure(
    controllers, lattice, workers, run_fn, scheduler=None, probes=1, speculate=True
) -> list[dict]:
    """One sweep per worker count; rows of wall time, runs, throughput, speed-up."""
    from bench.checkpoint import ResultStore
    from bench.executors import make_executor

    rows = []
    for n in workers:
        with tempfile.TemporaryDirectory() as tmp, make_executor(n, scheduler) as ex:
            # warm the workers (imports, compiled fast path) outside the timed part
            list(ex.map(_noop, range(n)))
            store = ResultStore(tmp)
            c0 = os.times()
            t0 = time.perf_counter()
            out = drive(
                speed_searches(RunConfig(), controllers, lattice, probes=probes),
                run_fn, ex, store, progress=False, workers=n if speculate else None,
            )  # fmt: skip
            wall = time.perf_counter() - t0
            c1 = os.times()
        runs = len(store)
        run_time = sum(r.wall_time_s for r in store.results.values())
        rows.append({
            "workers": n,
            "wall_s": round(wall, 2),
            "runs": runs,
            "runs_asked": sum(o.runs for o in out.values()),
            "runs_per_s_per_worker": round(runs / wall / n, 3),
            "mean_run_s": round(run_time / runs, 3),
            # share of worker time spent inside runs: 1.0 means the sweep kept every worker busy
            "busy": round(run_time / (n * wall), 3),
            "children_cpu_s": round((c1.children_user + c1.children_system)
                                    - (c0.children_user + c0.children_system), 2),
            "rollover_speed_kmh": {k[0]: o.value for k, o in out.items()},
        })  # fmt: skip
    for r in rows:
        r["speedup"] = round(rows[0]["wall_s"] / r["wall_s"], 2)
    return rows


def _noop(i: int) -> int:
    import bench.runner  # noqa: F401 - import cost paid before timing

    return i


def main(argv: list[str] | None = None) -> int:
    p = OneLineParser(prog="python -m bench.scale", description=__doc__.splitlines()[0])
    p.add_argument(
        "--ctrl", default="none,h2,proposed", help="controllers (default none,h2,proposed)"
    )
    p.add_argument("--speed", default="30:160", help="search range lo:hi, km/h")
    p.add_argument("--step", type=float, default=10.0, help="coarse step, km/h")
    p.add_argument("--resolution", type=float, default=0.5, help="resolution, km/h")
    p.add_argument("--workers", default="1,2", help="worker counts to compare (default 1,2)")
    p.add_argument("--scheduler", default=None, help="Dask scheduler (default: process pool)")
    p.add_argument("--probes", type=int, default=1, help="runs per refinement round (1: bisection)")
    p.add_argument("--no-speculate", action="store_true", help="no look-ahead runs on idle workers")
    p.add_argument("--json", action="store_true", help="print JSON rows")
    p.add_argument("--run-fn", default=DEFAULT_RUN_FN, help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    try:
        workers = [int(w) for w in args.workers.split(",")]
        lo, hi, st = parse_range(args.speed, "--speed")
        lattice = Lattice(lo, hi, st or args.step, args.resolution)
        ctrls = [c for c in args.ctrl.split(",") if c]
        rows = measure(
            ctrls, lattice, workers, load_run_fn(args.run_fn), args.scheduler, args.probes,
            not args.no_speculate,
        )  # fmt: skip
    except (ConfigError, ValueError) as e:
        print(f"bench.scale: error: {e}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(rows, indent=2))
        return 0
    print(
        f"{'workers':>7} {'wall s':>8} {'runs':>5} {'runs/s/worker':>14} {'mean run s':>11} {'busy':>6} {'speed-up':>9}"
    )
    for r in rows:
        print(f"{r['workers']:>7} {r['wall_s']:>8.2f} {r['runs']:>5} {r['runs_per_s_per_worker']:>14.3f} "
              f"{r['mean_run_s']:>11.3f} {r['busy']:>6.2f} {r['speedup']:>8.2f}x")  # fmt: skip
    print("rollover speeds:", rows[0]["rollover_speed_kmh"])
    return 0


if __name__ == "__main__":
    from bench.cli import run_main

    run_main(main)
