"""Benchmark of controlled runs: ``python -m bench.perf_closed``.

For each controller (default none, h2, proposed): the wall time of a 10 s
fixed-timing fishhook at 80 km/h (median of ``repeats`` runs of
:func:`bench.sim.loop.simulate`, plant and controller built outside the timing),
its real-time factor, its ratio to the uncontrolled run, and the cost of one
control-rate callback (controller -> distributor -> ABS -> Commands) timed on
the measurements of a real run. Bare MuJoCo stepping of the same model
(``mujoco.mj_step``, same number of physics steps) gives the floor.

``python -m bench.perf`` runs this beside the plant and logging benchmarks;
:func:`closed_loop_benchmark` is the entry point.
"""

from __future__ import annotations

import os
import statistics
import time

from bench.sim.config import RunConfig

__all__ = ["bare_step_time", "callback_cost", "closed_loop_benchmark"]


def _timed_run(config: RunConfig, replay: list | None = None, record: list | None = None):
    """``(wall s, trace, plant, controller, CPU s)`` of one run, plant and controller built
    outside the timing; CPU: the process's CPU time (``time.process_time``) over the same run,
    which a shared machine's load disturbs less than the wall time.

    ``record``: a list that receives every Commands the callback returns (not timed runs);
    ``replay``: run with a callback that returns these recorded Commands in turn (the
    physics of the same trajectory without the controller).
    """
    from bench.sim.loop import simulate
    from bench.sim.runner import build

    parts = build(config)
    callback = parts.callback
    if replay is not None:
        it = iter(replay)
        callback = None if callback is None else (lambda meas: next(it))  # noqa: E731
    elif record is not None and callback is not None:
        inner = callback

        def callback(meas):
            c = inner(meas)
            record.append(c)
            return c

    c0, t0 = time.process_time(), time.perf_counter()
    trace = simulate(
        parts.plant,
        parts.scenario,
        callback=callback,
        control_dt=parts.control_dt,
        duration=config.duration_s,
    )
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    return wall, trace, parts.plant, parts.controller, cpu


def bare_step_time(plant, steps: int) -> float:
    """Wall time of ``steps`` bare ``mujoco.mj_step`` calls on the plant's model, s."""
    import mujoco

    model = getattr(plant, "model", None)
    data = getattr(plant, "data", None)
    if model is None or data is None:
        return float("nan")
    d = mujoco.MjData(model)
    d.qpos[:] = data.qpos
    d.qvel[:] = data.qvel
    t0 = time.perf_counter()
    for _ in range(steps):
        mujoco.mj_step(model, d)
    return time.perf_counter() - t0


def callback_cost(config: RunConfig, trace, calls: int = 2000) -> float:
    """Mean wall time of one control callback on measurements taken from ``trace``, s."""
    import numpy as np

    from bench.sim.runner import build
    from controllers.interface import Measurement

    callback = build(config).callback
    if callback is None:
        return 0.0
    n = len(trace)
    idx = np.linspace(0, n - 1, min(n, 200)).astype(int)

    def corners(name):
        return np.stack([trace[f"{name}_{c}"] for c in ("fl", "fr", "rl", "rr")], axis=1)

    ws, sr, fz = corners("wheel_speed"), corners("slip_ratio"), corners("normal_load")
    ms = [
        Measurement(
            float(trace["t"][i]),
            float(trace["vx"][i]),
            float(trace["vy"][i]),
            float(trace["yaw_rate"][i]),
            float(trace["roll"][i]),
            float(trace["roll_rate"][i]),
            float(trace["ay"][i]),
            float(trace["steer"][i]),
            ws[i].copy(),
            sr[i].copy(),
            fz[i].copy(),
        )
        for i in idx
    ]
    k = len(ms)
    t0 = time.perf_counter()
    for j in range(calls):
        callback(ms[j % k])
    return (time.perf_counter() - t0) / calls


DEFAULT_CONTROLLERS = ("none", "h2", "proposed", "rsc", "mpc")
"""The controllers of the closed-loop benchmark by default."""


def _config(c: str, duration_s: float, control_hz: float) -> RunConfig:
    from controllers.user import identity, is_user_spec

    sha = identity(c)["sha256"] if is_user_spec(c) else None
    return RunConfig(
        scenario="fishhook",
        controller=c,
        duration_s=duration_s,
        control_hz=control_hz,
        controller_sha256=sha,
    )


def _load_average() -> float:
    """The 1-minute load average of the machine (NaN where the OS does not give it)."""
    try:
        return os.getloadavg()[0]
    except (AttributeError, OSError):
        return float("nan")


def _solve_stats(times: list[float]) -> dict | None:
    import numpy as np

    if not times:
        return None
    t = np.asarray(times)
    return {
        "solves": len(t),
        "median_ms": float(np.median(t)) * 1e3,
        "p99_ms": float(np.percentile(t, 99)) * 1e3,
        "max_ms": float(t.max()) * 1e3,
    }


def closed_loop_benchmark(
    controllers: tuple[str, ...] = DEFAULT_CONTROLLERS,
    repeats: int = 5,
    duration_s: float = 10.0,
    control_hz: float = 100.0,
) -> dict:
    """Wall time, real-time factor and callback cost of the 10 s fishhook per controller.

    The controllers' runs are interleaved (none, h2, proposed, none, ...) so that
    a load change on a shared machine hits them alike; the best (minimum) of
    the repeats estimates the intrinsic cost, the median is reported beside it.

    Returns
    -------
    dict
        ``{"duration_s", "control_hz", "bare_mj_step_s", "physics_steps", "runs": {ctrl: {...}}}``
        with per controller ``wall_s`` (best), ``wall_median_s``, ``wall_runs_s``,
        ``real_time_factor`` (of the best), ``ratio_to_none`` (best / best of none),
        ``ratio_to_bare_step``, ``callback_us`` (one control call) and ``rolled_over``;
        ``paired_ratio_to_none_median``: the median over the repeats of the run's wall time
        over none's in the same repeat (run seconds apart, so a load change lasting a pair
        cancels);
        ``cpu_median_s`` and ``cpu_ratio_to_none_median``: the same runs' CPU time
        (``time.process_time``, less disturbed by a shared machine's load than the wall);
        ``replay_median_s``: the same run with the controller's recorded commands
        replayed (the physics of its trajectory without the controller), and
        ``controller_cost``: (run - replay) / none's run, medians, the controller's own
        share; ``solve`` for a controller that keeps ``solve_times`` (the MPC): solves,
        median / p99 / max ms per control step, beside ``bare_step_per_control_ms``
        (bare ``mj_step`` for one control period, measured in the same run);
        ``load_average``: the machine's 1-minute load at the start and the end.
    """
    from bench.sim.metrics import metrics

    out: dict = {"duration_s": duration_s, "control_hz": control_hz, "runs": {}}
    load0 = _load_average()
    cfgs = {c: _config(c, duration_s, control_hz) for c in controllers}
    walls: dict[str, list[float]] = {c: [] for c in controllers}
    cpus: dict[str, list[float]] = {c: [] for c in controllers}
    replays: dict[str, list[float]] = {c: [] for c in controllers}
    recorded: dict[str, list] = {c: [] for c in controllers}
    last: dict[str, tuple] = {}
    for c in controllers:
        _timed_run(cfgs[c], record=recorded[c])  # warm-up (design cache, imports), commands
    for _ in range(repeats):
        for c in controllers:
            w, trace, plant, ctrl, cpu = _timed_run(cfgs[c])
            walls[c].append(w)
            cpus[c].append(cpu)
            last[c] = (trace, plant, ctrl)
            if c != "none":
                replays[c].append(_timed_run(cfgs[c], replay=recorded[c])[0])
    trace0, plant0, _ = last[controllers[0]]
    steps = round(float(trace0["t"][-1] - trace0["t"][0]) / plant0.physics_dt)
    bare = min(bare_step_time(plant0, steps) for _ in range(repeats))
    out["bare_mj_step_s"] = bare
    out["load_average"] = [load0, _load_average()]  # 1-min load at the start and the end
    out["physics_steps"] = steps
    n_sub = round(1.0 / control_hz / plant0.physics_dt)
    out["bare_step_per_control_ms"] = bare / steps * n_sub * 1e3 if steps else float("nan")
    for c in controllers:
        trace, plant, ctrl = last[c]
        wall = min(walls[c])
        out["runs"][c] = {
            "wall_s": wall,
            "wall_median_s": statistics.median(walls[c]),
            "wall_runs_s": walls[c],
            "cpu_median_s": statistics.median(cpus[c]),
            "real_time_factor": float(trace["t"][-1]) / wall,
            "ratio_to_bare_step": wall / bare if bare else float("nan"),
            "callback_us": callback_cost(cfgs[c], trace) * 1e6,
            "replay_median_s": statistics.median(replays[c]) if replays[c] else None,
            "solve": _solve_stats(getattr(ctrl, "solve_times", None) or []),
            "rolled_over": bool(
                metrics(trace, cg_height_m=plant.cg_height_m, track_m=plant.vehicle.track)[
                    "rolled_over"
                ]
            ),
        }
    base = out["runs"].get("none", {}).get("wall_s")
    base_median = out["runs"].get("none", {}).get("wall_median_s")
    base_cpu = out["runs"].get("none", {}).get("cpu_median_s")
    none_runs = out["runs"].get("none", {}).get("wall_runs_s")
    for r in out["runs"].values():
        r["ratio_to_none"] = r["wall_s"] / base if base else float("nan")
        r["ratio_to_none_median"] = (
            r["wall_median_s"] / base_median if base_median else float("nan")
        )
        r["cpu_ratio_to_none_median"] = r["cpu_median_s"] / base_cpu if base_cpu else float("nan")
        # each repeat's run against none's run of the same repeat (seconds apart): a load
        # change that lasts a pair hits both of its runs
        pairs = zip(r["wall_runs_s"], none_runs, strict=True) if none_runs else ()
        ratios = [w / b for w, b in pairs if b > 0]
        r["paired_ratio_to_none_median"] = statistics.median(ratios) if ratios else float("nan")
        rep = r.get("replay_median_s")
        r["controller_cost"] = (
            (r["wall_median_s"] - rep) / base_median if rep is not None and base_median else 0.0
        )
    return out
