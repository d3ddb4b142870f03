"""One closed-loop run: ``run(RunConfig) -> RunResult``.

Builds the plant, the scenario and the controller callback
(:class:`controllers.runtime.ClosedLoop`: controller -> distributor -> ABS ->
Commands), runs :func:`bench.sim.loop.simulate` (streaming to a :class:`Sink` if one
is handed in: :func:`bench.logs.sink.run_logged` hands it an MCAP log), computes the
metrics and returns a :class:`bench.sim.config.RunResult`.

:func:`run` is a plain module-level function of a frozen config, so sweeps can
call it in a process pool. Errors: :class:`bench.sim.config.ConfigError` for a bad
setting (unknown name, value out of range, a control rate that does not divide
the physics rate, a broken CSV file), :class:`bench.sim.loop.SimulationError` for a
run that fails.

Besides :func:`bench.sim.metrics.metrics`, a run's metrics hold the controller's
effort and tracking (:func:`control_metrics`): peak and integrated ``|M_yaw|``,
``|M_roll|``, peak brake pressure and suspension force, the RMS yaw-rate error
``r_d - r`` and the speed lost.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import numpy as np

from bench.sim.config import ConfigError, RunConfig, RunResult
from bench.sim.jsonable import jsonable
from bench.sim.loop import LoopError, control_substeps, simulate
from bench.sim.metrics import events_of
from bench.sim.stop import stop_rule
from bench.sim.trace import Trace
from controllers.distributor import brake_yaw_moment

__all__ = [
    "ABS_ENABLED",
    "RunParts",
    "Sink",
    "SinkFactory",
    "build",
    "control_dt",
    "control_metrics",
    "events_of",
    "run",
    "run_with_trace",
]

ABS_ENABLED = True
"""The paper runs with ABS on (SPEC §3)."""


def _config_error(exc: Exception) -> ConfigError:
    msg = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
    return ConfigError(msg)


def _scenario(config: RunConfig, amplitude_deg: float | None = None):
    import scenarios

    opts: dict[str, object] = {"direction": config.direction, "duration_s": config.duration_s}
    amp = config.amplitude_deg if amplitude_deg is None else amplitude_deg
    if amp is not None:
        opts["amplitude_deg"] = amp
    if config.scenario_file is not None:
        opts["path"] = config.scenario_file
    try:
        return scenarios.make(config.scenario, **opts)
    except ValueError as e:
        raise _config_error(e) from None


def _plant(config: RunConfig, vehicle, scenario=None):
    """The plant of ``config``; a scenario may fix the entry speed (``entry_speed_kmh``: the
    tilt table parks the vehicle, whatever ``speed_kmh`` says) and ask for tyres that stick
    at rest (``table_friction``)."""
    from bench.plant.plant import Plant

    speed = getattr(scenario, "entry_speed_kmh", None)
    try:
        return Plant(
            vehicle,
            cg_height_m=config.cg_height_m,
            mu=config.mu,
            speed_kmh=config.speed_kmh if speed is None else speed,
            payload_kg=config.payload_kg,
            payload_height_m=config.payload_height_m,
            cornering_stiffness_scale=config.cornering_stiffness_scale,
            tyre=config.tyre,
            tyre_static_friction=getattr(scenario, "table_friction", None),
        )
    except ValueError as e:
        raise _config_error(e) from None


def control_dt(config: RunConfig, physics_dt: float) -> float:
    """The control period of ``config`` on a plant stepping at ``physics_dt``, s.

    :func:`bench.sim.loop.control_substeps` is the check; its error is reworded for the
    setting the user gave (``control_hz``).
    """
    try:
        n = control_substeps(1.0 / config.control_hz, physics_dt)
    except LoopError:
        raise ConfigError(
            f"control_hz = {config.control_hz:g} does not divide the physics rate "
            f"{1.0 / physics_dt:g} Hz (the control step must be a whole number of physics steps)"
        ) from None
    return n * physics_dt


@dataclass(frozen=True)
class RunParts:
    """The pieces of one run, as :func:`build` makes them.

    Attributes
    ----------
    vehicle, weights
        :class:`models.params.VehicleParams`, :class:`models.params.DesignWeights`.
    plant : bench.plant.plant.Plant
        The compiled plant at the entry speed.
    scenario : object
        The manoeuvre (``duration``, ``steer_program()``).
    controller : object
        The run-time controller (``controllers.runtime.make``).
    callback : controllers.runtime.ClosedLoop or None
        Controller -> distributor -> ABS per control step; None for ``none`` (no
        actuator is used, so the loop need not call anything).
    control_dt : float
        Control period, s.
    """

    vehicle: object
    weights: object
    plant: object
    scenario: object
    controller: object
    callback: object
    control_dt: float


def build(config: RunConfig) -> RunParts:
    """The pieces of a run (:class:`RunParts`); ConfigError for a bad setting.

    Every name is checked before the plant is compiled (the costly part).
    """
    from controllers.abs import ABS
    from controllers.compiled_rsc import compiled_loop
    from controllers.distributor import Distributor
    from controllers.runtime import ClosedLoop, lookup, make
    from models.params import load_vehicle, load_weights
    from models.sensors import load_sensors

    if not isinstance(config, RunConfig):
        raise ConfigError(f"run() needs a RunConfig, got {type(config).__name__}")
    from controllers.user import is_user_spec, parse

    user = is_user_spec(config.controller)
    try:
        vehicle = load_vehicle(config.params)
        weights = load_weights(config.weights)
        sensors = load_sensors(config.sensors)
        parse(config.controller) if user else lookup(config.controller)
    except ValueError as e:
        raise _config_error(e) from None
    scenario = _scenario(config)
    plant = _plant(config, vehicle, scenario)
    dt = control_dt(config, plant.physics_dt)
    options: dict = {"road_mu": config.mu}
    if user:
        options = {"expected_sha256": config.controller_sha256}
    try:
        controller = make(config.controller, vehicle, weights, dt, **options)
    except ValueError as e:
        raise _config_error(e) from None
    if config.controller == "none":
        callback = None
    else:
        distributor = Distributor.for_vehicle(vehicle, plant)
        abs_ = ABS(dt, vehicle.brake_tau) if ABS_ENABLED else None
        observer = None
        if not sensors.is_ideal(1.0 / dt):  # sensor model + estimator in the control callback
            from controllers.observer import Observer

            uses_state = getattr(controller, "uses_state", True)
            observer = Observer(
                sensors, vehicle, dt, config.seed, uses_state=uses_state, kernel=_kernel(plant)
            )
        callback = ClosedLoop(controller, distributor, abs_, observer)
        callback = compiled_loop(callback, _kernel(plant, "rsc"))  # rsc's step in C (or as is)
    return RunParts(vehicle, weights, plant, scenario, controller, callback, dt)


def _kernel(plant, which: str = "observer"):
    """A compiled step when the plant runs compiled, else None: ``bench.plant.native``'s
    ``observer_kernel()`` (the observer's step and the Kalman step) or ``rsc_kernel()``."""
    if not plant.native:
        return None
    from bench.plant.native import observer_kernel, rsc_kernel

    return {"observer": observer_kernel, "rsc": rsc_kernel}[which]()


def estimation_rms(trace, end_time_s: float | None = None) -> dict | None:
    """RMS of estimate minus truth per state over the run (``t <= end_time_s``), SI units.

    ``{"vx": m/s, "vy": m/s, "yaw_rate": rad/s, "roll_rate": rad/s, "roll": rad}``
    from the ``est_*`` trace columns (:data:`controllers.observer.SIGNALS`);
    a state the run did not estimate is None; None when nothing was estimated
    (ideal sensing, or no controller).
    """
    from controllers.observer import ESTIMATED

    t = trace["t"]
    keep = np.ones(len(t), bool) if end_time_s is None else t <= end_time_s
    out = {}
    for truth, est in ESTIMATED:
        if est not in trace or truth not in trace:
            out[truth] = None
            continue
        e = (trace[est] - trace[truth])[keep]
        e = e[np.isfinite(e)]
        out[truth] = float(np.sqrt(np.mean(e**2))) if len(e) else None
    return out if any(v is not None for v in out.values()) else None


def control_metrics(
    trace,
    end_time_s: float | None = None,
    track_m: float | None = None,
    lf_m: float | None = None,
    lr_m: float | None = None,
) -> dict:
    """Controller effort and tracking of a run, beside :func:`bench.sim.metrics.metrics`.

    Over the driven part of the run (``t <= end_time_s``, e.g. the rollover
    time; None: all of it):

    - ``yaw_moment_integral_knms``, ``roll_moment_integral_knms``: time
      integrals of ``|M_yaw|``, ``|M_roll|`` demanded, kN m s;
    - ``brake_yaw_moment_integral_knms``: time integral of the absolute yaw moment
      that the longitudinal tyre forces actually make about the CG, each along its
      wheel's heading (the front wheels steered by the ``steer`` column:
      :func:`controllers.distributor.brake_yaw_moment`), kN m s; None without the
      ``fx_*`` and ``steer`` columns or the geometry (``track_m``, ``lf_m``, ``lr_m``,
      m; default the trace's meta);
    - ``brake_pressure_integral_mpas``: time integral of the sum of the four
      actual (lagged, ABS-modulated) brake pressures, MPa s;
    - ``rms_yaw_rate_error_dps``: RMS of ``r_d - r``, deg/s (None without a reference);
    - ``speed_loss_kmh``: entry minus last speed of that part, km/h.
    """
    t = trace["t"]
    keep = np.ones(len(t), bool) if end_time_s is None else t <= end_time_s
    t = t[keep]
    dt = np.diff(t, prepend=t[0]) if len(t) else t

    def col(name):
        return trace[name][keep] if name in trace else np.full(len(t), np.nan)

    def integral(x):
        return float(np.nansum(np.abs(x) * dt)) / 1e3

    err = col("yaw_rate_ref") - col("yaw_rate")
    ok = np.isfinite(err)
    speed = col("speed") if "speed" in trace else col("vx")
    corners = ("fl", "fr", "rl", "rr")
    meta = trace.meta if hasattr(trace, "meta") else {}
    geom = {
        "track": meta.get("track_m") if track_m is None else track_m,
        "lf": meta.get("lf_m") if lf_m is None else lf_m,
        "lr": meta.get("lr_m") if lr_m is None else lr_m,
    }
    brake_mz = None
    have = all(f"fx_{c}" in trace for c in corners) and "steer" in trace
    if have and all(v is not None for v in geom.values()):
        fx = np.stack([col(f"fx_{c}") for c in corners], axis=1)
        geom = {k: float(v) for k, v in geom.items()}
        brake_mz = integral(brake_yaw_moment(fx, col("steer"), **geom))
    pressure = sum(col(f"brake_pressure_{c}") for c in corners)
    return {
        "yaw_moment_integral_knms": integral(col("yaw_moment_cmd")),
        "roll_moment_integral_knms": integral(col("roll_moment_cmd")),
        "brake_yaw_moment_integral_knms": brake_mz,
        "brake_pressure_integral_mpas": integral(pressure) / 1e3,
        "rms_yaw_rate_error_dps": (
            math.degrees(float(np.sqrt(np.mean(err[ok] ** 2)))) if ok.any() else None
        ),
        "speed_loss_kmh": float((speed[0] - speed[-1]) * 3.6) if len(speed) else None,
    }


def _meta(config: RunConfig, parts: RunParts, meta_extra: dict | None) -> dict:
    vehicle, weights, plant = parts.vehicle, parts.weights, parts.plant
    scenario, controller = parts.scenario, parts.controller
    meta = {
        "scenario": config.scenario,
        "controller": config.controller,
        "config": config.as_dict(),
        "scenario_params": jsonable(scenario),
        "vehicle": jsonable(vehicle),
        "weights": jsonable(weights),
        "tyre": jsonable(plant.tyre_set),
        "steering_ratio": float(plant.steering_ratio),
        "cg_height_m": float(plant.cg_height_m),
        "physics_dt": float(plant.physics_dt),
        "control_dt": float(parts.control_dt),
        "abs": ABS_ENABLED,
    }
    try:
        from models.sensors import load_sensors

        meta["sensor_set"] = jsonable(load_sensors(config.sensors))
    except ValueError as e:  # build() has loaded it already; a race with the file is recorded
        meta["sensor_set"] = f"unavailable: {e}"
    ident = controller_identity(config, controller)
    if ident is not None:
        meta["controller_identity"] = ident
    design = getattr(controller, "design", None)
    if design is not None:
        meta["gain"] = np.asarray(design.K).tolist()
        meta["gain_layout"] = "rows M_yaw, M_roll; cols vy, r, phi_dot, phi, r_d; u = -K x (SI)"
        meta["design"] = {
            k: jsonable(getattr(design, k))
            for k in ("name", "lmi_bound", "true_cost", "h2_cost", "solve_time_s", "speed_kmh")
            if hasattr(design, k)
        }
        try:
            from controllers.synthesis import cost_table

            meta["cost_table"] = jsonable(cost_table(vehicle, weights))
        except Exception as e:  # noqa: BLE001 - the log records why the table is missing
            meta["cost_table"] = f"unavailable: {type(e).__name__}: {e}"
    meta.update(jsonable(dict(meta_extra or {})))
    return meta


def controller_identity(config: RunConfig, controller=None) -> dict | None:
    """A user controller's identity (spec, source file, SHA-256), None for a built-in one."""
    from controllers.user import identity, is_user_spec

    if not is_user_spec(config.controller):
        return None
    sha = getattr(controller, "sha256", None) or config.controller_sha256
    try:
        ident = identity(config.controller)
    except ValueError:
        ident = {"controller": config.controller}
    if sha is not None:
        ident["sha256"] = sha
    return ident


def controller_metrics(controller) -> dict:
    """The controller's own numbers (``metrics()``: MPC solves, RSC activations, a user's ``ctrl_*``)."""
    from controllers.interface import ControllerFault

    fn = getattr(controller, "metrics", None)
    if not callable(fn):
        return {}
    try:
        return dict(fn())
    except ControllerFault as e:
        from bench.plant.plant import SimulationError

        raise SimulationError(str(e)) from None


class Sink(Protocol):
    """Where a run streams its rows and, at the end, its summary (e.g. an MCAP log)."""

    def write_row(self, names: list[str], units: dict, row: np.ndarray) -> None: ...

    def close(self, *, summary: dict, events: list[dict], attachments: dict) -> Path: ...

    def abort(self, reason: str) -> object: ...


SinkFactory = Callable[[dict], Sink]
"""``factory(meta) -> Sink``: opens a sink for a run given its metadata record
(:func:`bench.logs.sink.run_logged` passes one that opens an MCAP log)."""


def run(
    config: RunConfig,
    *,
    sink: SinkFactory | None = None,
    meta_extra: dict | None = None,
) -> RunResult:
    """Run one closed-loop simulation (:func:`run_with_trace` without the trace)."""
    return run_with_trace(config, sink=sink, meta_extra=meta_extra)[0]


def run_with_trace(
    config: RunConfig,
    *,
    sink: SinkFactory | None = None,
    meta_extra: dict | None = None,
) -> tuple[RunResult, Trace]:
    """Run one closed-loop simulation; return its result and its trace.

    Parameters
    ----------
    config : RunConfig
        What to run (scenario, controller, speed, CG height, mu, ...).
    sink : callable, optional
        ``sink(meta) -> Sink``: where to stream the run (None: nowhere). The run's rows
        go to ``Sink.write_row``; at the end ``Sink.close`` gets the summary, the events
        and the attachments (compiled MJCF, summary JSON), and its return value is the
        result's ``log``; a failed run calls ``Sink.abort``. An MCAP log is
        :func:`bench.logs.sink.run_logged`.
    meta_extra : dict, optional
        More JSON-able facts for the sink's metadata record.

    Returns
    -------
    RunResult
        Config, metrics (:func:`bench.sim.metrics.metrics` + :func:`control_metrics`),
        the log's path, the wall time.
    Trace
        The run's trace (:data:`bench.sim.trace.SIGNALS` columns at control rate).

    Raises
    ------
    ConfigError
        A bad setting.
    bench.plant.plant.SimulationError
        The simulation failed (MuJoCo warning, non-finite state, ...).
    """
    from bench.plant.plant import SimulationError
    from controllers.interface import ControllerFault

    t0 = time.perf_counter()
    parts = build(config)
    plant = parts.plant
    out = None if sink is None else sink(_meta(config, parts, meta_extra))

    try:
        try:
            trace = _simulate(config, parts, out)
        except ControllerFault as e:  # a controller's fault fails the run, with its message
            raise SimulationError(str(e)) from None
        m = _metrics(config, parts, trace)
    except BaseException as e:
        if out is not None:
            out.abort(f"{type(e).__name__}: {e}")
        raise
    path = None
    if out is not None:
        summary = jsonable(m)
        attachments = {
            "model.xml": plant.mjcf_xml(),
            "summary.json": json.dumps(summary, indent=2, allow_nan=True),
        }
        path = str(out.close(summary=summary, events=events_of(m), attachments=attachments))
    return RunResult(config, m, log=path, wall_time_s=time.perf_counter() - t0), trace


def _simulate(config: RunConfig, parts: RunParts, out) -> Trace:
    if parts.callback is not None:
        parts.callback.reset()
    return simulate(
        parts.plant,
        parts.scenario,
        callback=parts.callback,
        control_dt=parts.control_dt,
        duration=config.duration_s,
        sink=out,
        meta={
            "controller": config.controller,
            "abs": ABS_ENABLED and parts.callback is not None,
        },
        stop=stop_rule(parts) if config.stop_when_decided else None,  # bench.sim.stop
    )


def _metrics(config: RunConfig, parts: RunParts, trace: Trace) -> dict:
    from bench.sim.metrics import metrics as run_metrics

    plant, scenario, vehicle = parts.plant, parts.scenario, parts.vehicle
    m = dict(run_metrics(trace, cg_height_m=plant.cg_height_m, track_m=vehicle.track))
    m.update({k: trace.meta.get(k) for k in ("stop_reason", "stop_time_s")})  # early stop
    m.update(
        control_metrics(trace, m.get("rollover_time_s"), vehicle.track, vehicle.lf, vehicle.lr)
    )
    m.update(controller_metrics(parts.controller))
    m["estimation_rms"] = estimation_rms(trace, m.get("rollover_time_s"))
    # the values the run actually used where the config said "default"
    m["cg_height_m"] = float(plant.cg_height_m)
    m["steering_ratio"] = float(plant.steering_ratio)
    amp = getattr(scenario, "amplitude_deg", None)
    m["amplitude_deg"] = float(amp) if isinstance(amp, int | float) else None
    return m
