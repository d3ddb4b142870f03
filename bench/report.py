"""``python -m bench.report OUT_DIR``: the paper's figures and tables from this bench's own runs.

Writes into OUT_DIR

- ``fig06_sensitivity_sv.png``, ``fig07_bode.png``: linear analysis of the
  designed gains (:mod:`controllers.analysis`);
- ``fig09_thresholds.png``, ``fig10_rollover_speeds.png``: the rollover
  threshold and rollover speed sweeps (:mod:`bench.sweep`, checkpointed in
  ``OUT_DIR/sweeps/``: a second report reuses every finished run);
- ``fig11_responses.png``, ``fig12_moments.png``, ``fig13_actuators.png``,
  ``fig14_paths.png``: time histories of the controllers on the 221-deg
  fishhook at 80 km/h (MCAP logs in ``OUT_DIR/logs/``);
- ``fig15_cg_sensitivity.png``: trajectory sensitivity to CG height, by a
  central difference of nonlinear runs at h +- dh;
- ``report.md``: the "paper vs this bench" table (SPEC §5), the sweep
  details, the SCSW cost table, timings; ``report.json``: the same numbers.

Every run goes through the same Executor as the sweeps (``--jobs``,
``--scheduler``). A part whose inputs are missing (e.g. the linear analysis
module) is reported as unavailable with the reason, never drawn from made-up
data.
"""

from __future__ import annotations

import argparse
import functools
import json
import math
import sys
import time
from concurrent.futures import Executor
from pathlib import Path

from bench import figures
from bench.checkpoint import ResultStore, config_key, plain
from bench.cli import OneLineParser, add_run_options, run_config_from_args
from bench.config import ConfigError, RunConfig, RunResult
from bench.search import Lattice
from bench.sweep import (
    DEFAULT_RUN_FN,
    call_run,
    drive,
    load_run_fn,
    parse_range,
    speed_searches,
    speed_summary,
    threshold_searches,
    threshold_summary,
)

PAPER = {
    "rollover_speed_kmh": {"none": 57.0},
    "speed_gain_pct": {"h2": 53.0, "proposed": 119.0},
    "cg_gain_pct": {"h2": 25.0, "proposed": 38.0},
}
"""The paper's §4 numbers (SPEC §5 table): CarSim SmallSUV, fishhook 221 deg, mu 1.1."""


def run_logged(config: RunConfig, *, log: str, run_fn_spec: str = DEFAULT_RUN_FN) -> RunResult:
    """Run ``config`` with an MCAP log at ``log`` (module level: picklable for any Executor)."""
    return load_run_fn(run_fn_spec)(config, log=log)


def _read(path: str):
    """The logged trace, with the run's summary (rollover and tip-up times...) in its meta."""
    from bench.mcaplog import read_trace
    from bench.trace import Trace

    trace, info = read_trace(path)
    summary = info.get("summary") or {}
    return Trace(trace.columns, trace.units, {**trace.meta, **summary})


def logged_runs(
    configs: dict[str, RunConfig],
    logs_dir: Path,
    executor: Executor,
    run_fn_spec: str = DEFAULT_RUN_FN,
) -> tuple[dict, dict]:
    """Run each config with a log (reusing a readable log from before); traces and results by name.

    Returns
    -------
    (traces, errors) : dict, dict
        ``name -> Trace`` for runs that produced a log, ``name -> error`` for runs that failed.
    """
    logs_dir.mkdir(parents=True, exist_ok=True)
    futures, traces, errors = {}, {}, {}
    for name, cfg in configs.items():
        path = logs_dir / f"{cfg.controller}-{cfg.speed_kmh:g}kmh-{config_key(cfg)}.mcap"
        if path.exists():
            try:
                traces[name] = _read(str(path))
                continue
            except Exception:  # noqa: BLE001 - an unreadable old log is simply run again
                path.unlink()
        fn = functools.partial(run_logged, log=str(path), run_fn_spec=run_fn_spec)
        futures[name] = executor.submit(call_run, fn, cfg)
    for name, fut in futures.items():
        try:
            res = fut.result()
        except Exception as e:  # noqa: BLE001 - a dead worker pool: recorded, the report goes on
            errors[name] = f"{type(e).__name__}: {e}"
            continue
        if res.error is not None or res.log is None:
            errors[name] = res.error or "no log written"
        else:
            traces[name] = _read(res.log)
    return traces, errors


def git_commit() -> str | None:
    """Short hash of the checkout's HEAD (None outside a git checkout)."""
    import subprocess

    try:
        r = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                           cwd=Path(__file__).parent, timeout=10)  # fmt: skip
    except (OSError, subprocess.SubprocessError):
        return None
    return r.stdout.strip() or None


def with_reference(trace, vehicle_set: str):
    """The trace with ``yaw_rate_ref`` filled from the reference model (Eq. 6-7) where it is NaN.

    An uncontrolled run has no reference yaw rate; Fig. 11(c) shows its yaw-rate
    error against the same reference model the controllers track, run here on
    the trace's own speed and road-wheel angle.
    """
    import numpy as np

    from bench.trace import Trace
    from controllers.runtime import ReferenceYaw
    from models.params import load_vehicle

    if len(trace) < 2 or not np.all(np.isnan(trace["yaw_rate_ref"])):
        return trace
    ref = ReferenceYaw(load_vehicle(vehicle_set), float(trace.t[1] - trace.t[0]))
    r_d = np.array([ref.step(vx, d) for vx, d in zip(trace["vx"], trace["steer"], strict=True)])
    cols = dict(trace.columns)
    cols["yaw_rate_ref"] = r_d
    return Trace(cols, dict(trace.units), dict(trace.meta))


def _pct(new: float | None, old: float | None) -> float | None:
    if new is None or old is None or old == 0:
        return None
    return 100.0 * (new / old - 1.0)


def paper_table(speeds: dict | None, thresholds: dict | None) -> list[dict]:
    """Rows of the SPEC §5 table, paper beside this bench.

    The CG-height gain is the largest ``h_ctrl / h_none - 1`` over the swept
    speeds. A controller that never rolled over in the searched range gives a
    lower bound (``*_is_bound`` True): its speed is above the range's top,
    its CG threshold above the highest CG height run.
    """

    def top(d: dict) -> float | None:
        """Highest value run that stayed up (a lower bound when nothing rolled)."""
        ups = [v for v, o in d.get("points", []) if o is False]
        return max(ups) if ups else None

    rows = []
    base = None if not speeds or "none" not in speeds else speeds["none"]["rollover_speed_kmh"]
    for c in ("none", "h2", "proposed"):
        bench_v = None if not speeds or c not in speeds else speeds[c]["rollover_speed_kmh"]
        row = {"controller": c, "paper_speed_kmh": PAPER["rollover_speed_kmh"].get(c),
               "paper_speed_gain_pct": PAPER["speed_gain_pct"].get(c),
               "bench_speed_kmh": bench_v,
               "bench_speed_gain_pct": None if c == "none" else _pct(bench_v, base),
               "paper_cg_gain_pct": PAPER["cg_gain_pct"].get(c), "bench_cg_gain_pct": None,
               "bench_cg_gain_at_kmh": None, "bench_speed_is_bound": False,
               "bench_cg_gain_is_bound": False}  # fmt: skip
        if bench_v is None and speeds and c in speeds and speeds[c]["status"] == "never":
            bench_v = top(speeds[c])
            row.update(bench_speed_kmh=bench_v, bench_speed_is_bound=True,
                       bench_speed_gain_pct=None if c == "none" else _pct(bench_v, base))  # fmt: skip
        if thresholds and c != "none" and c in thresholds and "none" in thresholds:
            ref = {p["speed_kmh"]: p["threshold_cg_height_m"] for p in thresholds["none"]["points"]}
            gains = []
            for p in thresholds[c]["points"]:
                h, bound = p["threshold_cg_height_m"], False
                if h is None and p["status"] == "never":
                    h, bound = top(p), True
                g = _pct(h, ref.get(p["speed_kmh"]))
                if g is not None:
                    gains.append((g, p["speed_kmh"], bound))
            if gains:
                g, v, bound = max(gains)
                row.update(
                    bench_cg_gain_pct=g, bench_cg_gain_at_kmh=v, bench_cg_gain_is_bound=bound
                )
        rows.append(row)
    return rows


def _f(v, fmt="{:.1f}", none="—"):
    return none if v is None or (isinstance(v, float) and not math.isfinite(v)) else fmt.format(v)


def markdown(doc: dict) -> str:
    """The report page from the collected numbers."""
    L = ["# Rollover test bench vs Yim & Park (2011)", ""]
    L += [f"Generated {doc['utc']} (commit {doc.get('commit') or '?'}); "
          f"base run: `{json.dumps(doc['base_config'])}`.", ""]  # fmt: skip
    L += ["## Paper vs this bench (SPEC §5)", ""]
    L += ["| quantity | No control | Nominal H2 | Proposed (SCSW-H2) |", "|---|---|---|---|"]
    rows = {r["controller"]: r for r in doc["paper_table"]}

    def speed_cell(c, who):
        r = rows[c]
        if who == "paper":
            return f"{_f(r['paper_speed_kmh'], '{:.0f}')} km/h" if c == "none" else \
                f"+{_f(r['paper_speed_gain_pct'], '{:.0f}')} %"  # fmt: skip
        if r["bench_speed_kmh"] is None:
            return "—"
        gt = "> " if r["bench_speed_is_bound"] else ""
        v = f"{gt}{_f(r['bench_speed_kmh'])} km/h"
        return v if c == "none" else f"{v} ({gt}{_f(r['bench_speed_gain_pct'], '{:+.0f}')} %)"

    L.append("| rollover speed, paper | " + " | ".join(speed_cell(c, "paper") for c in rows) + " |")
    L.append(
        "| rollover speed, this bench | " + " | ".join(speed_cell(c, "bench") for c in rows) + " |"
    )
    cg = [
        ("—" if c == "none" else f"+{_f(rows[c]['paper_cg_gain_pct'], '{:.0f}')} %") for c in rows
    ]
    L.append("| rollover CG height at equal speed (max gain), paper | " + " | ".join(cg) + " |")
    cgb = ["—" if c == "none" or rows[c]["bench_cg_gain_pct"] is None else
           (f"{'> ' if rows[c]['bench_cg_gain_is_bound'] else ''}"
            f"{_f(rows[c]['bench_cg_gain_pct'], '{:+.0f}')} % "
            f"(at {_f(rows[c]['bench_cg_gain_at_kmh'], '{:g}')} km/h)") for c in rows]  # fmt: skip
    L.append(
        "| rollover CG height at equal speed (max gain), this bench | " + " | ".join(cgb) + " |"
    )
    L += ["", "Rollover: onset of unstable roll (`bench.metrics`). Speeds to "
          f"{doc['speed_sweep'].get('resolution_kmh', '?')} km/h; CG heights to "
          f"{doc['threshold_sweep'].get('resolution_m', '?')} m. '>': no rollover anywhere in the "
          "searched range, so the number is a lower bound (the highest value run).", ""]  # fmt: skip

    sp = doc["speed_sweep"].get("result")
    if sp:
        L += ["## Rollover speeds (Fig. 10)", "", "| controller | speed km/h | status | bracket | runs |",
              "|---|---|---|---|---|"]  # fmt: skip
        for c, d in sp.items():
            L.append(f"| {c} | {_f(d['rollover_speed_kmh'])} | {d['status']} | "
                     f"{d['bracket_kmh']} | {d['runs']} |")  # fmt: skip
        L.append("")
    th = doc["threshold_sweep"].get("result")
    if th:
        speeds = [p["speed_kmh"] for p in next(iter(th.values()))["points"]]
        L += ["## Rollover thresholds: lowest rolling CG height, m (Fig. 9)", "",
              "| controller | " + " | ".join(f"{v:g} km/h" for v in speeds) + " |",
              "|---|" + "---|" * len(speeds)]  # fmt: skip
        for c, d in th.items():
            cells = [_f(p["threshold_cg_height_m"], "{:.3f}", "none in range")
                     if p["status"] in ("found", "never") else f"{_f(p['threshold_cg_height_m'], '{:.3f}')} "
                     f"({p['status']})" for p in d["points"]]  # fmt: skip
            L.append(f"| {c} | " + " | ".join(cells) + " |")
        L += ["", f"Searched CG range {doc['threshold_sweep'].get('range_m')} m.", ""]
    sens = doc.get("cg_sensitivity_peak")
    if sens:
        L += [f"## Trajectory sensitivity to CG height (Fig. 15), about "
              f"{_f(doc.get('cg_sensitivity_about_m'), '{:.3f}')} m", "",
              "Peak of the central difference over the run, per m of CG height.", "",
              "| controller | roll, rad/m | a_y, m/s² per m | yaw-rate error, rad/s per m |",
              "|---|---|---|---|"]  # fmt: skip
        for c, d in sens.items():
            L.append(f"| {c} | {d['roll']:.3g} | {d['ay']:.3g} | {d['yaw_rate_error']:.3g} |")
        L.append("")
    L += ["## SCSW cost table", ""]
    ct = doc.get("cost_table")
    L += ["`lmi_bound`: the LMI's trace(W) (an upper bound); `true_cost`: the SCSW cost J(K) of "
          "Eq. 26 on the augmented closed loop (Lyapunov equation); `h2_cost`: the nominal H2 "
          "cost (Eq. 12) of the same gain. The block-diagonal LMI relaxation can leave the "
          "proposed gain with a true SCSW cost above nominal H2's: read `true_cost`, not the "
          "bound (SPEC §4).", ""]  # fmt: skip
    if isinstance(ct, list) and ct:
        keys = list(ct[0])
        L += ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
        for r in ct:
            L.append("| " + " | ".join(_f(r[k], "{:.4g}") if isinstance(r[k], float) else str(r[k])
                                       for k in keys) + " |")  # fmt: skip
    else:
        L.append(f"unavailable: {ct}")
    L += ["", "## Figures", ""]
    for name, what in doc["figures"].items():
        L.append(
            f"![{what}]({name})" if not what.startswith("unavailable") else f"- {name}: {what}"
        )
    L += ["", "## Cost of the runs", ""]
    for k, v in doc["timing"].items():
        L.append(f"- {k}: {v}")
    errs = doc.get("errors") or {}
    if errs:
        L += ["", "## Failed runs", ""] + [f"- {k}: {v}" for k, v in errs.items()]
    return "\n".join(L) + "\n"


def linear_data(ctrls, vehicle_set: str, weight_set: str, freq_hz=None):
    """Fig. 6-7 data: input sensitivity per designed controller; steer responses incl. open loop."""
    from controllers.analysis import input_sensitivity, steer_response
    from controllers.design import design
    from models.linear import design_model
    from models.params import load_vehicle, load_weights

    vehicle, weights = load_vehicle(vehicle_set), load_weights(weight_set)
    sens, steer = {}, {}
    for c in ctrls:
        if c == "none":
            continue
        d = design(c, vehicle, weights)
        model = design_model(vehicle, d.speed_kmh / 3.6, weights=weights)
        sens[c] = input_sensitivity(model, d.K, freq_hz)
        steer[c] = steer_response(model, d.K, freq_hz)
        if "none" not in steer:
            steer["none"] = steer_response(model, None, freq_hz)
    steer = {"none": steer.pop("none"), **steer} if "none" in steer else steer
    return sens, steer


def _linear(out: Path, figs: dict, ctrls, vehicle_set: str, weight_set: str) -> None:
    names = ("fig06_sensitivity_sv.png", "fig07_bode.png")
    try:
        sens, steer = linear_data(ctrls, vehicle_set, weight_set)
        if not sens:
            raise ConfigError("no designed controller among --ctrl")
        figures.fig_linear(sens, steer, out / names[0], out / names[1])
    except Exception as e:  # noqa: BLE001 - recorded in the report, never a silent figure
        for n in names:
            figs[n] = f"unavailable: {type(e).__name__}: {e}"
        return
    figs[names[0]] = "Fig. 6 sensitivity function at the plant input, per input"
    figs[names[1]] = "Fig. 7 Bode magnitudes from delta_f to a_y and e_r"


def _cost_table(vehicle_set: str, weight_set: str):
    try:
        from controllers.design import cost_table
        from models.params import load_vehicle, load_weights

        return plain(cost_table(load_vehicle(vehicle_set), load_weights(weight_set)))
    except Exception as e:  # noqa: BLE001 - the report says why the table is missing
        return f"{type(e).__name__}: {e}"


def build_parser() -> OneLineParser:
    p = OneLineParser(
        prog="python -m bench.report",
        description="Draw the paper's Fig. 6-7 and 9-15 from this bench's own runs and write "
        "report.md (paper vs this bench, SCSW cost table) into OUT_DIR.",
    )
    p.add_argument(
        "out", metavar="OUT_DIR", help="where figures, report.md and the run checkpoints go"
    )
    p.add_argument(
        "--ctrl", default="none,h2,proposed", help="controllers (default none,h2,proposed)"
    )
    add_run_options(p, fields=("params", "weights", "mu"))
    p.add_argument("--speed", default="30:160", help="rollover-speed search range lo:hi, km/h")
    p.add_argument("--step", type=float, default=10.0, help="speed coarse-scan step, km/h")
    p.add_argument("--resolution", type=float, default=0.5, help="speed resolution, km/h")
    p.add_argument("--speeds", default="75:100:5", help="threshold speeds lo:hi:step, km/h")
    p.add_argument("--cg-range", default="0.5:0.8", help="threshold CG range lo:hi, m")
    p.add_argument("--cg-step", type=float, default=0.05, help="CG coarse-scan step, m")
    p.add_argument("--cg-resolution", type=float, default=0.005, help="CG resolution, m")
    p.add_argument("--sweep-duration-s", type=float, default=None,
                   help="run length of the sweep runs, s (default: the scenario's)")  # fmt: skip
    p.add_argument(
        "--history-speed-kmh", type=float, default=80.0, help="speed of Fig. 11-15, km/h"
    )
    p.add_argument("--history-duration-s", type=float, default=None, help="length of Fig. 11-15, s")
    p.add_argument("--dh-m", type=float, default=0.01, help="CG step for Fig. 15, m (default 0.01)")
    p.add_argument("--sens-cg-m", type=float, default=0.60,
                   help="CG height about which Fig. 15 differentiates, m (default 0.60: at the "
                   "calibrated 0.65 m nominal H2 sits on its rollover threshold, so h + dh "
                   "rolls over and the difference measures the rollover, not a sensitivity)")  # fmt: skip
    p.add_argument("--no-sweeps", action="store_true", help="skip Fig. 9 and 10 (the costly part)")
    p.add_argument("--jobs", type=int, default=None, help="worker processes (default: CPUs)")
    p.add_argument(
        "--scheduler", default=None, help="Dask scheduler tcp://host:port or 'local-dask'"
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--run-fn", default=DEFAULT_RUN_FN, help=argparse.SUPPRESS)
    return p


def make_report(args) -> dict:
    """Run everything the report needs and write it; returns the report's numbers."""
    from bench.executors import describe, make_executor, worker_count
    from bench.sweep import _speeds

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    ctrls = [c.strip() for c in args.ctrl.split(",") if c.strip()]
    if not ctrls:
        raise ConfigError("--ctrl needs at least one controller")
    if not (math.isfinite(args.dh_m) and 0 < args.dh_m <= 0.1):
        raise ConfigError(f"--dh-m must be in (0, 0.1] m, got {args.dh_m}")
    base = run_config_from_args(args)
    run_fn = load_run_fn(args.run_fn)
    sweep_base = base.replace(duration_s=args.sweep_duration_s)
    lo, hi, st = parse_range(args.speed, "--speed")
    sl = Lattice(lo, hi, st or args.step, args.resolution)
    clo, chi, cst = parse_range(args.cg_range, "--cg-range")
    cl = Lattice(clo, chi, cst or args.cg_step, args.cg_resolution)
    speeds = _speeds(args.speeds)
    hist = base.replace(speed_kmh=args.history_speed_kmh, duration_s=args.history_duration_s)
    figs: dict[str, str] = {}
    doc: dict = {"utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()), "commit": git_commit(),
                 "base_config": plain(base.as_dict()), "errors": {}, "timing": {}}  # fmt: skip
    progress = False if args.no_progress else None
    with make_executor(args.jobs, args.scheduler) as ex:
        doc["timing"]["executor"] = describe(args.jobs, args.scheduler)
        # --- time histories (Fig. 11-14) and CG sensitivity (Fig. 15)
        t0 = time.perf_counter()
        traces, errs = logged_runs({c: hist.replace(controller=c) for c in ctrls}, out / "logs", ex,
                                   args.run_fn)  # fmt: skip
        doc["errors"].update({f"history {k}": v for k, v in errs.items()})
        sens_cfgs = {}
        for c, tr in traces.items():
            if c == "none":
                continue
            h0 = (
                args.sens_cg_m
                if args.sens_cg_m is not None
                else float(tr.meta.get("cg_height_m", float("nan")))
            )
            if not math.isfinite(h0):
                doc["errors"][f"sensitivity {c}"] = "trace has no cg_height_m"
                continue
            for sgn, tag in ((-1, "lo"), (1, "hi")):
                h = round(h0 + sgn * args.dh_m, 6)
                sens_cfgs[f"{c}:{tag}"] = hist.replace(controller=c, cg_height_m=h)
        sens_tr, errs = logged_runs(sens_cfgs, out / "logs", ex, args.run_fn)
        doc["errors"].update({f"sensitivity {k}": v for k, v in errs.items()})
        doc["timing"]["time-history runs (s)"] = round(time.perf_counter() - t0, 1)
        if traces:
            ordered = {c: with_reference(traces[c], args.params) for c in ctrls if c in traces}
            for name, fn, what in (
                ("fig11_responses.png", figures.fig_responses, "Fig. 11 responses"),
                ("fig12_moments.png", figures.fig_moments, "Fig. 12 control inputs"),
                ("fig13_actuators.png", figures.fig_actuators, "Fig. 13 actuator inputs"),
                ("fig14_paths.png", figures.fig_paths, "Fig. 14 trajectories"),
            ):
                fn(ordered, out / name)
                figs[name] = what
        sens = {
            c: figures.cg_sensitivity(sens_tr[f"{c}:lo"], sens_tr[f"{c}:hi"], args.dh_m)
            for c in ctrls
            if f"{c}:lo" in sens_tr and f"{c}:hi" in sens_tr
        }
        if sens:
            figures.fig_sensitivity(sens, out / "fig15_cg_sensitivity.png", args.dh_m, h0)
            figs["fig15_cg_sensitivity.png"] = "Fig. 15 trajectory sensitivity to CG height"
            doc["cg_sensitivity_about_m"] = h0
            doc["cg_sensitivity_peak"] = {
                c: {k: float(max(abs(v).max(), 0.0)) for k, v in s.items() if k != "t"}
                for c, s in sens.items()
            }
        # --- sweeps (Fig. 9, 10)
        doc["speed_sweep"] = {"resolution_kmh": sl.resolution, "range_kmh": [sl.lo, sl.hi]}
        doc["threshold_sweep"] = {"resolution_m": cl.resolution, "range_m": [cl.lo, cl.hi]}
        if not args.no_sweeps:
            for kind, searches in (
                ("speed", speed_searches(sweep_base, ctrls, sl)),
                ("threshold", threshold_searches(sweep_base, ctrls, speeds, cl)),
            ):
                store = ResultStore(out / "sweeps" / kind)
                t0 = time.perf_counter()
                res = drive(searches, run_fn, ex, store, progress=progress, desc=kind,
                            workers=worker_count(ex))  # fmt: skip
                wall = time.perf_counter() - t0
                key = "speed_sweep" if kind == "speed" else "threshold_sweep"
                doc[key]["result"] = (
                    speed_summary(res) if kind == "speed" else threshold_summary(res)
                )
                executed = len(store) - store.reloaded
                doc["timing"][f"{kind} sweep"] = (
                    f"{wall:.1f} s wall, {executed} runs executed, {store.reloaded} reused"
                )
            figures.fig_speeds(doc["speed_sweep"]["result"], out / "fig10_rollover_speeds.png")
            figs["fig10_rollover_speeds.png"] = "Fig. 10 rollover speeds"
            figures.fig_thresholds(doc["threshold_sweep"]["result"], out / "fig09_thresholds.png",
                                   (cl.lo, cl.hi))  # fmt: skip
            figs["fig09_thresholds.png"] = "Fig. 9 rollover thresholds"
    doc["paper_table"] = paper_table(doc["speed_sweep"].get("result"),
                                     doc["threshold_sweep"].get("result"))  # fmt: skip
    _linear(out, figs, ctrls, args.params, args.weights)
    doc["cost_table"] = _cost_table(args.params, args.weights)
    doc["figures"] = dict(sorted(figs.items()))
    (out / "report.json").write_text(json.dumps(plain(doc), indent=2) + "\n", encoding="utf-8")
    (out / "report.md").write_text(markdown(doc), encoding="utf-8")
    return doc


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        doc = make_report(args)
    except ConfigError as e:
        print(f"bench.report: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("bench.report: interrupted; run it again to reuse the finished runs", file=sys.stderr)
        return 130
    print(f"report written to {Path(args.out) / 'report.md'} "
          f"({len([f for f in doc['figures'].values() if not f.startswith('unavailable')])} figures)")  # fmt: skip
    for k, v in doc["errors"].items():
        print(f"  failed: {k}: {v}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    from bench.cli import run_main

    run_main(main)
