"""``python -m bench.perf``: one benchmark for the plant, the closed loop and the MCAP log (:mod:`bench.benchmarks`).

Medians of interleaved runs measured in one go, reported as ratios (this machine is shared and noisy).
"""

from __future__ import annotations

import json
import sys

from bench.benchmarks.perf import SECTIONS, log_overhead, measure, profile_plant
from bench.cli.options import OneLineParser, flag_names
from bench.sim.config import ConfigError, RunConfig
from models.params import ParamError


def main(argv: list[str] | None = None) -> int:
    ap = OneLineParser(
        prog="python -m bench.perf",
        description="Plant, closed-loop and MCAP-log benchmark: medians of interleaved runs, as ratios.",
    )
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
    ap.add_argument("--tyre", default=None, help="tyre set (plant section; default realistic)")
    ap.add_argument("--numpy", action="store_true", help="use the NumPy tyre path (plant section)")
    ap.add_argument("--profile", action="store_true", help="print a cProfile of one plant run")
    ap.add_argument(
        "--ctrl",
        default=None,
        metavar="NAME[,NAME...]",
        help="controllers of the closed section (default none,h2,proposed,rsc,mpc); built-in "
        "names or your own MODULE:NAME / FILE.py:NAME",
    )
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
            out["plant"] = measure(
                a.repeats, a.speed_kmh, native=not a.numpy, params=a.params, tyre=a.tyre
            )
        if "closed" in only:
            from bench.benchmarks.closed_loop import DEFAULT_CONTROLLERS, closed_loop_benchmark
            from bench.cli.options import controller_configs, controller_names

            ctrls = DEFAULT_CONTROLLERS
            if a.ctrl is not None:
                ctrls = tuple(controller_names(a.ctrl))
                if "none" not in ctrls:
                    ctrls = ("none", *ctrls)  # the reference of every ratio
                controller_configs(list(ctrls), RunConfig(scenario="fishhook"))
            out["closed"] = closed_loop_benchmark(ctrls, repeats=a.repeats)
        if "log" in only:
            out["log"] = log_overhead(a.repeats)
        if "sensing" in only:
            from bench.benchmarks.sensing import sensing_overhead

            out["sensing"] = sensing_overhead(a.repeats)
    except (ConfigError, ParamError) as exc:
        print(f"bench.perf: error: {flag_names(str(exc), ['speed_kmh'])}", file=sys.stderr)
        return 2
    if a.json:
        print(json.dumps(out, indent=2))
    else:
        _print(out)
    if a.profile:
        profile_plant(a.params, a.speed_kmh, native=not a.numpy)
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
            f"the same {c['physics_steps']} steps {c['bare_mj_step_s'] * 1e3:.1f} ms; load "
            f"average {c['load_average'][0]:.1f} -> {c['load_average'][1]:.1f}"
        )
        print(
            f"  {'controller':12s} {'median ms':>9s} {'x real time':>11s} "
            f"{'/ none':>7s} {'paired':>7s} {'CPU / none':>10s} {'call us':>8s} {'replay ms':>9s} "
            f"{'ctrl share':>10s}"
        )
        for name, r in c["runs"].items():
            rep = r.get("replay_median_s")
            print(
                f"  {name:12s} {r['wall_median_s'] * 1e3:9.1f} "
                f"{c['duration_s'] / r['wall_median_s']:11.1f} "
                f"{r['ratio_to_none_median']:7.3f} {r['paired_ratio_to_none_median']:7.3f} "
                f"{r['cpu_ratio_to_none_median']:10.3f} "
                f"{r['callback_us']:8.1f} "
                f"{'-' if rep is None else format(rep * 1e3, '9.1f'):>9s} "
                f"{100 * r.get('controller_cost', 0.0):+9.1f}%"
            )
        print(
            "  / none: wall-time medians; paired: median of each repeat's run / none's run;\n"
            "  CPU / none: CPU-time (process_time) medians of the same runs; replay: the run's own\n"
            "  commands replayed without the controller (its physics); ctrl share: (run - replay)"
            " / none"
        )
        for name, r in c["runs"].items():
            sv = r.get("solve")
            if sv:
                print(
                    f"  {name} solve time per control step: median {sv['median_ms']:.3f} ms, "
                    f"p99 {sv['p99_ms']:.3f} ms, max {sv['max_ms']:.3f} ms ({sv['solves']} "
                    f"solves); bare mj_step for one control period "
                    f"{c['bare_step_per_control_ms']:.3f} ms; control period "
                    f"{1e3 / c['control_hz']:.1f} ms"
                )
    if "log" in out:
        g = out["log"]
        print(
            f"log: {g['controller']} fishhook, run {g['run_s'] * 1e3:.1f} ms, with MCAP log "
            f"{g['run_logged_s'] * 1e3:.1f} ms: overhead {100 * g['log_overhead']:+.1f} %, "
            f"file {g['log_size_mb']:.2f} MB (medians)"
        )
    if "sensing" in out:
        g = out["sensing"]
        print(
            f"sensing: {g['controller']} fishhook, ideal {g['ideal_s'] * 1e3:.1f} ms; with the "
            f"{g['sensors']} sensor model + estimator beside it (same trajectory) "
            f"{g['shadow_s'] * 1e3:.1f} ms = x{g['shadow_ratio']:.3f} "
            f"({g['sensing_us_per_step']:.0f} us a control step); the {g['sensors']} run itself "
            f"{g['sensed_s'] * 1e3:.1f} ms = x{g['sensed_ratio']:.3f} (medians); in CPU time "
            f"x{g['shadow_cpu_ratio']:.3f} ({g['sensing_cpu_us_per_step']:.0f} us a step) and "
            f"x{g['sensed_cpu_ratio']:.3f}"
        )


if __name__ == "__main__":
    from bench.cli.exits import run_main

    run_main(main)
