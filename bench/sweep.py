"""Rollover speed and rollover threshold sweeps (paper Fig. 9 and 10), run through an Executor.

``python -m bench.sweep speed --ctrl none,h2,proposed`` finds, per
controller, the lowest entry speed at which the vehicle rolls over (coarse
scan, then bisection to 0.5 km/h). ``python -m bench.sweep threshold
--speeds 75:100:5 --cg-range 0.5:0.8`` finds, per controller and speed, the
lowest CG height that rolls over (to 5 mm). Runs go through any
``concurrent.futures.Executor`` (:mod:`bench.executors`); finished runs are
checkpointed in ``--out`` as they arrive (:mod:`bench.checkpoint`) so a sweep
started again resumes where it stopped.

The search logic is pure: :func:`bench.drive.drive` takes searches (generators from
:func:`bench.search.lattice_search`), a ``run_fn: RunConfig -> RunResult``
and an Executor, and returns what each search found. The real ``run_fn`` is
``bench.runner.run``; tests pass a deterministic fake.
"""

from __future__ import annotations

import argparse
import functools
import importlib
import json
import sys
import time
from collections.abc import Iterable
from pathlib import Path

from bench.checkpoint import ResultStore, plain
from bench.cli import OneLineParser, add_run_options, run_config_from_args
from bench.config import ConfigError, RunConfig
from bench.drive import RunFn, Search, call_run, drive, one_line, outcome_of  # noqa: F401 - API
from bench.search import Lattice, SearchOutcome, lattice_search

DEFAULT_RUN_FN = "bench.runner:run"
CRITERIA = ("rolled_over", "tip_up")
"""Metrics a sweep may search on: rollover (onset of unstable roll) or NHTSA tip-up."""


def speed_searches(
    base: RunConfig,
    controllers: Iterable[str],
    lattice: Lattice,
    *,
    criterion: str = "rolled_over",
    probes: int = 1,
    hints: dict[str, float] | None = None,
    tolerance: float | None = None,
) -> list[Search]:
    """One rollover-speed search per controller, over ``base.speed_kmh`` on ``lattice`` (km/h)."""
    out = []
    for ctrl in controllers:
        cfg = base.replace(controller=ctrl)
        hint = (hints or {}).get(ctrl)
        gen = lattice_search(lattice, probes=probes, hint=hint, tolerance=tolerance)
        out.append(
            Search(
                name=(ctrl,),
                gen=gen,
                config_at=functools.partial(_at, cfg, "speed_kmh", lattice),
                criterion=criterion,
                estimate=lattice.estimate_runs(probes) if hint is None else 6,
            )
        )
    return out


def threshold_searches(
    base: RunConfig,
    controllers: Iterable[str],
    speeds_kmh: Iterable[float],
    lattice: Lattice,
    *,
    criterion: str = "rolled_over",
    probes: int = 1,
    hints: dict[tuple[str, float], float] | None = None,
    tolerance: float | None = None,
) -> list[Search]:
    """One CG-height search per (controller, speed), over ``cg_height_m`` on ``lattice`` (m)."""
    out = []
    for ctrl in controllers:
        for v in speeds_kmh:
            cfg = base.replace(controller=ctrl, speed_kmh=float(v))
            hint = (hints or {}).get((ctrl, float(v)))
            out.append(
                Search(
                    name=(ctrl, float(v)),
                    gen=lattice_search(lattice, probes=probes, hint=hint, tolerance=tolerance),
                    config_at=functools.partial(_at, cfg, "cg_height_m", lattice),
                    criterion=criterion,
                    estimate=lattice.estimate_runs(probes) if hint is None else 6,
                )
            )
    return out


def _at(cfg: RunConfig, name: str, lattice: Lattice, k: int) -> RunConfig:
    return cfg.replace(**{name: lattice.value(k)})


def outcome_dict(o: SearchOutcome, unit: str) -> dict:
    """A search outcome as JSON data, value fields named with their unit (e.g. ``_kmh``)."""
    return {
        "status": o.status,
        "bracket_" + unit: list(o.bracket),
        "resolution_" + unit: o.resolution,
        "transitions_" + unit: [list(t) for t in o.transitions],
        "points": [[v, out] for v, out in o.points],
        "failed_" + unit: o.failed,
        "runs": o.runs,
    }


def speed_summary(outcomes: dict[tuple, SearchOutcome]) -> dict:
    """``{controller: {"rollover_speed_kmh": ..., "runs": ..., ...}}`` (the ``--json`` output)."""
    return {
        name[0]: {"rollover_speed_kmh": o.value, **outcome_dict(o, "kmh")}
        for name, o in outcomes.items()
    }


def threshold_summary(outcomes: dict[tuple, SearchOutcome]) -> dict:
    """``{controller: {"points": [{"speed_kmh", "threshold_cg_height_m", ...}], "runs": n}}``."""
    out: dict[str, dict] = {}
    for (ctrl, v), o in outcomes.items():
        d = out.setdefault(ctrl, {"points": [], "runs": 0})
        d["points"].append(
            {"speed_kmh": v, "threshold_cg_height_m": o.value, **outcome_dict(o, "m")}
        )
        d["runs"] += o.runs
    return out


def load_run_fn(spec: str) -> RunFn:
    """``"module:function"`` -> the function (a one-line ConfigError if it cannot be found)."""
    mod, _, name = spec.partition(":")
    if not mod or not name:
        raise ConfigError(f"run function must be 'module:function', got {spec!r}")
    try:
        fn = getattr(importlib.import_module(mod), name)
    except ImportError as e:
        raise ConfigError(f"cannot import run function module {mod!r}: {e}") from None
    except AttributeError:
        raise ConfigError(f"module {mod!r} has no function {name!r}") from None
    return fn


# ---------------------------------------------------------------- CLI


def parse_range(
    text: str, what: str, *, need_step: bool = False
) -> tuple[float, float, float | None]:
    """``"lo:hi"`` or ``"lo:hi:step"`` -> floats (ConfigError naming ``what`` if malformed)."""
    parts = text.split(":")
    try:
        nums = [float(p) for p in parts]
    except ValueError:
        nums = []
    if len(nums) not in ((3,) if need_step else (2, 3)) or not all(n == n for n in nums):
        form = "lo:hi:step" if need_step else "lo:hi or lo:hi:step"
        raise ConfigError(f"{what} must be {form} (numbers), got {text!r}")
    lo, hi = nums[0], nums[1]
    step = nums[2] if len(nums) == 3 else None
    if hi < lo or (hi == lo and not need_step) or (step is not None and step <= 0):
        raise ConfigError(f"{what} {text!r} is empty: need lo < hi and step > 0")
    return lo, hi, step


def _speeds(text: str) -> list[float]:
    lo, hi, step = parse_range(text, "--speeds", need_step=True)
    n = int((hi - lo) / step + 1e-6)
    return [round(lo + i * step, 9) for i in range(n + 1)]


def _check_names(controllers: list[str], scenario: str) -> None:
    """Refuse unknown controller / scenario names, listing the valid ones (if registries exist)."""
    checks = [
        ("controllers.runtime", controllers, "controller"),
        ("scenarios", [scenario], "scenario"),
    ]
    for mod, names, what in checks:
        try:
            reg = importlib.import_module(mod).REGISTRY
        except (ImportError, AttributeError):
            continue
        for n in names:
            if n not in reg:
                raise ConfigError(f"unknown {what} {n!r}; valid: {', '.join(sorted(reg))}")


def build_parser() -> argparse.ArgumentParser:
    p = OneLineParser(
        prog="python -m bench.sweep",
        description="Rollover speed (lowest entry speed that rolls over) and rollover threshold "
        "(lowest CG height that rolls over, per speed) sweeps, paper Fig. 9 and 10.",
    )
    sub = p.add_subparsers(dest="kind", required=True, metavar="speed|threshold")
    sp = sub.add_parser("speed", help="rollover speed per controller")
    _add_common(sp, cg_height=True)
    sp.add_argument(
        "--speed", default="30:160", help="searched entry speeds lo:hi, km/h (default 30:160)"
    )
    sp.add_argument("--step", type=float, default=10.0, help="coarse-scan step, km/h (default 10)")
    sp.add_argument(
        "--resolution", type=float, default=0.5, help="final bracket, km/h (default 0.5)"
    )

    th = sub.add_parser("threshold", help="lowest rolling CG height per speed")
    _add_common(th, cg_height=False)
    th.add_argument(
        "--speeds", default="75:100:5", help="entry speeds lo:hi:step, km/h (default 75:100:5)"
    )
    th.add_argument(
        "--cg-range", default="0.5:0.8", help="searched CG heights lo:hi, m (default 0.5:0.8)"
    )
    th.add_argument(
        "--cg-step", type=float, default=0.05, help="coarse-scan step, m (default 0.05)"
    )
    th.add_argument(
        "--cg-resolution", type=float, default=0.005, help="final bracket, m (default 0.005)"
    )
    return p


def _add_common(p: argparse.ArgumentParser, *, cg_height: bool) -> None:
    """The options both sweeps take: run settings (as bench.run, less the swept ones), execution."""
    g = p.add_argument_group("run settings (as bench.run)")
    g.add_argument(
        "--scenario",
        default=RunConfig.scenario,
        help=f"manoeuvre name (default {RunConfig.scenario})",
    )
    g.add_argument(
        "--ctrl",
        default="none,h2,proposed",
        help="controllers, comma-separated (default none,h2,proposed)",
    )
    add_run_options(g, speed=False, cg_height=cg_height)
    g.add_argument(
        "--criterion",
        choices=CRITERIA,
        default="rolled_over",
        help="metric that counts as rolling over",
    )
    e = p.add_argument_group("execution")
    e.add_argument(
        "--jobs", type=int, default=None, help="worker processes (default: CPUs available)"
    )
    e.add_argument(
        "--scheduler", default=None, help="Dask scheduler address tcp://host:port, or 'local-dask'"
    )
    e.add_argument(
        "--out", default=None, help="sweep directory: checkpoint, resume, results (JSON, CSV)"
    )
    e.add_argument("--retry-failed", action="store_true", help="on resume, run failed runs again")
    e.add_argument("--probes", type=int, default=1, help="runs per refinement round (1: bisection)")
    e.add_argument(
        "--no-speculate", action="store_true",
        help="never run a search's next probe ahead on an idle worker",
    )  # fmt: skip
    e.add_argument("--json", action="store_true", help="print the result as JSON on stdout")
    e.add_argument("--no-progress", action="store_true", help="no progress bar")
    e.add_argument("--run-fn", default=DEFAULT_RUN_FN, help=argparse.SUPPRESS)


def run_sweep(args: argparse.Namespace) -> dict:
    """Run the sweep the parsed CLI arguments describe; returns the JSON summary."""
    from bench.executors import describe, make_executor, worker_count

    controllers = [c.strip() for c in args.ctrl.split(",") if c.strip()]
    if not controllers:
        raise ConfigError("--ctrl needs at least one controller name")
    if args.probes < 1:
        raise ConfigError(f"--probes must be >= 1, got {args.probes}")
    _check_names(controllers, args.scenario)
    run_fn = load_run_fn(args.run_fn)
    base = run_config_from_args(args)
    if args.amplitude_deg == "auto":
        from bench.runner import auto_amplitude_deg

        base = base.replace(amplitude_deg=float(auto_amplitude_deg(base)))
    if args.kind == "speed":
        lo, hi, step = parse_range(args.speed, "--speed")
        lattice = Lattice(lo, hi, step or args.step, args.resolution)
        searches = speed_searches(
            base, controllers, lattice, criterion=args.criterion, probes=args.probes
        )
    else:
        speeds = _speeds(args.speeds)
        lo, hi, step = parse_range(args.cg_range, "--cg-range")
        lattice = Lattice(lo, hi, step or args.cg_step, args.cg_resolution)
        searches = threshold_searches(
            base, controllers, speeds, lattice, criterion=args.criterion, probes=args.probes
        )
    store = ResultStore(args.out, retry_failed=args.retry_failed)
    if store.stale:
        print(f"bench.sweep: {store.stale} runs in {args.out} were made by other code: "
              "running them again", file=sys.stderr)  # fmt: skip
    t0 = time.perf_counter()
    with make_executor(args.jobs, args.scheduler) as ex:
        outcomes = drive(
            searches,
            run_fn,
            ex,
            store,
            progress=False if args.no_progress else None,
            desc=args.kind,
            workers=None if args.no_speculate else worker_count(ex),
        )
    wall = time.perf_counter() - t0
    summary = speed_summary(outcomes) if args.kind == "speed" else threshold_summary(outcomes)
    if args.out is not None:
        record = {
            "kind": args.kind,
            "base_config": base.as_dict(),
            "controllers": controllers,
            "lattice": {
                "lo": lattice.lo,
                "hi": lattice.hi,
                "step": lattice.step,
                "resolution": lattice.resolution,
            },
            "speeds_kmh": None if args.kind == "speed" else _speeds(args.speeds),
            "criterion": args.criterion,
            "probes": args.probes,
            "executor": describe(args.jobs, args.scheduler),
            "run_fn": args.run_fn,
            "wall_time_s": wall,
            "runs_executed": len(store) - store.reloaded,
            "runs_reloaded": store.reloaded,
            "result": summary,
        }
        path = Path(args.out) / "sweep.json"
        path.write_text(json.dumps(plain(record), indent=2) + "\n", encoding="utf-8")
    summary_meta = {"wall_time_s": wall, "runs_executed": len(store) - store.reloaded}
    return {"summary": summary, "meta": summary_meta}


def _print_table(kind: str, summary: dict, meta: dict) -> None:
    if kind == "speed":
        print(f"{'controller':<12} {'rollover speed':>16} {'status':<14} {'runs':>5}")
        for ctrl, d in summary.items():
            v = d["rollover_speed_kmh"]
            vs = "—" if v is None else f"{v:.1f} km/h"
            print(f"{ctrl:<12} {vs:>16} {d['status']:<14} {d['runs']:>5}")
            if d["status"] == "non_monotonic":
                print(f"{'':<12} outcome changes between: {d['transitions_kmh']}")
    else:
        print(
            f"{'controller':<12} {'speed km/h':>10} {'threshold CG m':>15} {'status':<14} {'runs':>5}"
        )
        for ctrl, d in summary.items():
            for pt in d["points"]:
                v = pt["threshold_cg_height_m"]
                vs = "—" if v is None else f"{v:.3f}"
                print(
                    f"{ctrl:<12} {pt['speed_kmh']:>10.1f} {vs:>15} {pt['status']:<14} {pt['runs']:>5}"
                )
    print(f"{meta['runs_executed']} runs executed in {meta['wall_time_s']:.1f} s")


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        out = run_sweep(args)
    except ConfigError as e:
        print(f"bench.sweep: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        where = f" with --out {args.out}" if args.out else " (use --out DIR to checkpoint)"
        print(
            f"bench.sweep: interrupted; run the same command again{where} to resume",
            file=sys.stderr,
        )
        return 130
    if args.json:
        print(json.dumps(plain(out["summary"]), indent=2))
    else:
        _print_table(args.kind, out["summary"], out["meta"])
    return 0


if __name__ == "__main__":
    from bench.cli import run_main

    run_main(main)
