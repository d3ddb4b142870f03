"""The bench's performance benchmark (not a timed test: these machines are shared).

Usage::

    python -m bench.perf [--only plant,closed,log] [--repeats 5] [--json]
                         [--speed-kmh 80] [--numpy] [--profile]

Every number is a ratio or a median measured in this one run:

- ``plant``: the fixed-timing 221-deg fishhook (10.6 s simulated) without
  control, against bare ``mj_step`` of the same compiled model for the same
  number of steps (no tyre forces: the car just coasts): wall time, real-time
  factor, ratio. ``--numpy`` uses the NumPy tyre path instead of the
  compiled one; ``--profile`` prints a cProfile of one run.
- ``closed``: the 10 s fishhook with none, h2 and proposed
  (:func:`bench.perf_closed.closed_loop_benchmark`): ratio to the
  uncontrolled run, cost of one control call.
- ``log``: :func:`bench.runner.run` of the proposed fishhook with and without
  its MCAP log, interleaved: the logging overhead and the file size.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile
import time

import mujoco

from bench.config import ConfigError
from bench.loop import simulate
from bench.plant import Plant
from models.params import ParamError, load_vehicle


def _fishhook():
    from scenarios.fishhook import Fishhook

    return Fishhook(amplitude_deg=221.0)


def measure(
    repeats: int = 5, speed_kmh: float = 80.0, native: bool = True, params: str = "paper"
) -> dict:
    """Median timings of the uncontrolled fishhook and of bare stepping (s, and ratios)."""
    vehicle = load_vehicle(params)
    scenario = _fishhook()
    runs, bares, builds = [], [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        plant = Plant(vehicle, speed_kmh=speed_kmh, native=native)
        builds.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        trace = simulate(plant, scenario)
        runs.append(time.perf_counter() - t0)
        n = int(round(trace.t[-1] / plant.physics_dt))
        m = plant.model
        d = mujoco.MjData(m)
        mujoco.mj_forward(m, d)
        step = mujoco.mj_step
        t0 = time.perf_counter()
        for _ in range(n):
            step(m, d)
        bares.append(time.perf_counter() - t0)
    run, bare = statistics.median(runs), statistics.median(bares)
    sim_t = float(trace.t[-1])
    return {
        "native": plant.native,
        "simulated_s": sim_t,
        "physics_steps": n,
        "build_s": statistics.median(builds),
        "run_s": run,
        "real_time_factor": sim_t / run,
        "bare_mj_step_s": bare,
        "ratio_to_bare": run / bare,
        "us_per_step": run / n * 1e6,
        "bare_us_per_step": bare / n * 1e6,
    }


def log_overhead(repeats: int = 5, controller: str = "proposed") -> dict:
    """Median wall time of a full ``bench.runner.run`` with and without its MCAP log.

    The runs alternate (no log, log, no log, ...) so that a load change on a
    shared machine hits both alike; one warm-up run of each comes first.
    """
    from bench.config import RunConfig
    from bench.runner import run

    cfg = RunConfig(scenario="fishhook", controller=controller)
    plain, logged = [], []
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(repeats + 1):
            t0 = time.perf_counter()
            run(cfg)
            t1 = time.perf_counter()
            r = run(cfg, log=os.path.join(tmp, f"run{i}.mcap"))
            t2 = time.perf_counter()
            if i:  # the first pair warms the caches
                plain.append(t1 - t0)
                logged.append(t2 - t1)
        size = os.path.getsize(r.log)
    a, b = statistics.median(plain), statistics.median(logged)
    return {
        "controller": controller,
        "run_s": a,
        "run_logged_s": b,
        "log_overhead": b / a - 1.0,
        "log_size_mb": size / 1e6,
    }


SECTIONS = ("plant", "closed", "log")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m bench.perf", description=__doc__.split("\n")[0])
    ap.add_argument(
        "--only",
        default=",".join(SECTIONS),
        help=f"sections to run, comma-separated (default all: {','.join(SECTIONS)})",
    )
    ap.add_argument("--repeats", type=int, default=5, help="timed runs per case (medians)")
    ap.add_argument(
        "--speed-kmh", type=float, default=80.0, help="entry speed of the plant section, km/h"
    )
    ap.add_argument("--params", default="paper", help="vehicle parameter set (plant section)")
    ap.add_argument("--numpy", action="store_true", help="use the NumPy tyre path (plant section)")
    ap.add_argument("--profile", action="store_true", help="print a cProfile of one plant run")
    ap.add_argument("--json", action="store_true", help="print the numbers as one JSON object")
    a = ap.parse_args(argv)
    only = [w.strip() for w in a.only.split(",") if w.strip()]
    try:
        bad = [w for w in only if w not in SECTIONS]
        if bad or not only:
            raise ConfigError(
                f"unknown section(s) {', '.join(bad) or '(none)'} (choose from: {', '.join(SECTIONS)})"
            )
        if a.repeats < 1:
            raise ConfigError(f"--repeats must be at least 1, got {a.repeats}")
        out: dict = {}
        if "plant" in only:
            out["plant"] = measure(a.repeats, a.speed_kmh, native=not a.numpy, params=a.params)
        if "closed" in only:
            from bench.perf_closed import closed_loop_benchmark

            out["closed"] = closed_loop_benchmark(repeats=a.repeats)
        if "log" in only:
            out["log"] = log_overhead(a.repeats)
    except (ConfigError, ParamError) as exc:
        print(f"bench.perf: error: {exc}", file=sys.stderr)
        return 2
    if a.json:
        print(json.dumps(out, indent=2))
    else:
        _print(out)
    if a.profile:
        import cProfile
        import pstats

        plant = Plant(load_vehicle(a.params), speed_kmh=a.speed_kmh, native=not a.numpy)
        prof = cProfile.Profile()
        prof.runcall(simulate, plant, _fishhook())
        pstats.Stats(prof).sort_stats("tottime").print_stats(12)
    return 0


def _print(out: dict) -> None:
    if "plant" in out:
        print("plant: uncontrolled 221-deg fishhook against bare mj_step (medians)")
        for k, v in out["plant"].items():
            print(f"  {k:18s} {v:.4g}" if isinstance(v, float) else f"  {k:18s} {v}")
    if "closed" in out:
        c = out["closed"]
        print(
            f"closed loop: 10 s fishhook, {c['control_hz']:g} Hz control; bare mj_step for "
            f"the same {c['physics_steps']} steps {c['bare_mj_step_s'] * 1e3:.1f} ms"
        )
        print(
            f"  {'controller':12s} {'median ms':>9s} {'x real time':>11s} "
            f"{'/ none':>7s} {'call us':>8s}"
        )
        for name, r in c["runs"].items():
            print(
                f"  {name:12s} {r['wall_median_s'] * 1e3:9.1f} "
                f"{c['duration_s'] / r['wall_median_s']:11.1f} "
                f"{r['ratio_to_none_median']:7.3f} {r['callback_us']:8.1f}"
            )
    if "log" in out:
        g = out["log"]
        print(
            f"log: {g['controller']} fishhook, run {g['run_s'] * 1e3:.1f} ms, with MCAP log "
            f"{g['run_logged_s'] * 1e3:.1f} ms: overhead {100 * g['log_overhead']:+.1f} %, "
            f"file {g['log_size_mb']:.2f} MB (medians)"
        )


if __name__ == "__main__":
    from bench.cli import run_main

    run_main(main)
