"""Slowly increasing steer on the plant: the handwheel angle at 0.3 g, and the
steering ratio that makes the paper's fishhook amplitude.

NHTSA's SIS (13.5 deg/s at 80 km/h, coasting) gives the handwheel angle at
0.3 g; the fixed-timing fishhook's amplitude is 6.5 x that angle (SPEC §5).
The paper's vehicle gives 221 deg, i.e. 34.0 deg at 0.3 g. The road-wheel
angle needed for 0.3 g is a property of the vehicle's handling, so the
handwheel angle scales with the steering ratio: :func:`calibrate_steering_ratio`
uses that to find the ratio that gives a target angle.

Usage::

    python -m bench.sis [--params paper] [--ratio R] [--calibrate]
"""

from __future__ import annotations

import argparse
import sys

from bench.config import ConfigError
from bench.loop import simulate
from bench.plant import Plant
from models.params import ParamError, VehicleParams, load_vehicle
from scenarios.base import ScenarioError
from scenarios.sis import SlowlyIncreasingSteer, handwheel_at_0p3g_deg

PAPER_AMPLITUDE_DEG = 221.0
"""The paper's fishhook amplitude (SPEC §5), deg."""
FISHHOOK_FACTOR = 6.5
"""Fishhook amplitude / SIS handwheel angle at 0.3 g (SPEC §5)."""


def sis_handwheel_deg(
    vehicle: VehicleParams,
    *,
    speed_kmh: float = 80.0,
    mu: float = 1.1,
    cg_height_m: float | None = None,
    direction: str = "left",
) -> float:
    """Handwheel angle at 0.3 g of the plant in NHTSA's SIS at ``speed_kmh``, deg.

    The ramp stops at 60 deg (enough for the fit window up to 0.375 g of a
    vehicle needing ~34 deg at 0.3 g, and short: 4.9 s of simulated time).
    """
    scenario = SlowlyIncreasingSteer(direction=direction, max_angle_deg=60.0)
    plant = Plant(vehicle, speed_kmh=speed_kmh, mu=mu, cg_height_m=cg_height_m)
    trace = simulate(plant, scenario)
    return handwheel_at_0p3g_deg(trace)


def calibrate_steering_ratio(
    vehicle: VehicleParams,
    *,
    target_deg: float = PAPER_AMPLITUDE_DEG / FISHHOOK_FACTOR,
    iterations: int = 2,
    **kwargs,
) -> tuple[float, float]:
    """Steering ratio whose SIS angle at 0.3 g is ``target_deg`` (fixed-point on the ratio).

    Returns
    -------
    ratio, handwheel_deg : float
        The ratio and the SIS angle the plant gives with it, deg.
    """
    ratio = vehicle.steering_ratio
    hw = sis_handwheel_deg(vehicle, **kwargs)
    for _ in range(iterations):
        ratio *= target_deg / hw
        hw = sis_handwheel_deg(vehicle.replace(steering_ratio=ratio), **kwargs)
    return ratio, hw


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m bench.sis", description=__doc__.split("\n")[0])
    ap.add_argument("--params", default="paper", help="vehicle parameter set")
    ap.add_argument("--ratio", type=float, default=None, help="steering ratio (default: the set's)")
    ap.add_argument("--cg-height-m", type=float, default=None)
    ap.add_argument("--calibrate", action="store_true", help="find the ratio for 221 deg")
    a = ap.parse_args(argv)
    try:
        v = load_vehicle(a.params)
        if a.ratio is not None:
            v = v.replace(steering_ratio=a.ratio)
        if a.calibrate:
            ratio, hw = calibrate_steering_ratio(v, cg_height_m=a.cg_height_m)
        else:
            ratio, hw = v.steering_ratio, sis_handwheel_deg(v, cg_height_m=a.cg_height_m)
    except (ConfigError, ParamError, ScenarioError) as exc:
        print(f"bench.sis: error: {exc}", file=sys.stderr)
        return 2
    print(f"steering_ratio          {ratio:.3f}")
    print(f"handwheel_at_0.3g_deg   {hw:.2f}")
    print(f"fishhook_amplitude_deg  {FISHHOOK_FACTOR * hw:.1f}")
    return 0


if __name__ == "__main__":
    from bench.cli import run_main

    run_main(main)
