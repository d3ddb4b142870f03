"""Benchmark: wall time of an uncontrolled fishhook against bare ``mj_step``.

Usage::

    python -m bench.perf [--repeats 5] [--speed-kmh 80] [--numpy] [--profile]

Runs the fixed-timing 221-deg fishhook (10.6 s of simulated time) on the
plant ``--repeats`` times and reports the medians of: the wall time of the
run (loop, tyres, trace), its real-time factor, the wall time of bare
``mj_step`` on the same compiled model for the same number of steps (no
tyre forces: the car just coasts), and their ratio. ``--numpy`` uses the
NumPy tyre path instead of the compiled one; ``--profile`` prints a cProfile
of one run.
"""

from __future__ import annotations

import argparse
import statistics
import sys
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


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m bench.perf", description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--speed-kmh", type=float, default=80.0)
    ap.add_argument("--params", default="paper")
    ap.add_argument("--numpy", action="store_true", help="use the NumPy tyre path")
    ap.add_argument("--profile", action="store_true", help="print a cProfile of one run")
    a = ap.parse_args(argv)
    try:
        if a.repeats < 1:
            raise ConfigError(f"--repeats must be at least 1, got {a.repeats}")
        r = measure(a.repeats, a.speed_kmh, native=not a.numpy, params=a.params)
    except (ConfigError, ParamError) as exc:
        print(f"bench.perf: error: {exc}", file=sys.stderr)
        return 2
    for k, v in r.items():
        print(f"{k:18s} {v:.4g}" if isinstance(v, float) else f"{k:18s} {v}")
    if a.profile:
        import cProfile
        import pstats

        plant = Plant(load_vehicle(a.params), speed_kmh=a.speed_kmh, native=not a.numpy)
        prof = cProfile.Profile()
        prof.runcall(simulate, plant, _fishhook())
        pstats.Stats(prof).sort_stats("tottime").print_stats(12)
    return 0


if __name__ == "__main__":
    from bench.cli import run_main

    run_main(main)
