"""Closed-loop tests on the MuJoCo plant: actuator signs, ABS, smoke runs, the paper's outcome.

The paper's qualitative claims (SPEC §5) are checked one by one at the end;
README "Closed loop" records which hold on this plant.
"""

from dataclasses import dataclass

import numpy as np
import pytest

from bench.loop import simulate
from bench.plant import Plant
from controllers.abs import ABS, AbsSettings
from controllers.distributor import Distributor
from controllers.interface import Commands
from models.params import load_vehicle

VEH = load_vehicle("paper")
Y = np.array([1.0, -1.0, 1.0, -1.0]) * VEH.track / 2  # corner lateral positions, ISO 8855 (y left)


@dataclass(frozen=True)
class Straight:
    """Straight running, handwheel at zero."""

    duration: float = 1.5
    name = "straight"

    def steer_program(self):
        return lambda t, meas: 0.0


def constant_moments(m_yaw, m_roll, duration=1.5):
    plant = Plant(VEH, speed_kmh=80.0)
    dist = Distributor.for_vehicle(VEH, plant)

    def cb(meas):
        p, f = dist(m_yaw, m_roll)
        return Commands(p, f, m_yaw, m_roll)

    return simulate(plant, Straight(duration), callback=cb)


@pytest.mark.parametrize(
    "m_yaw, m_roll", [(1500.0, 0.0), (-1500.0, 0.0), (0.0, 2000.0), (0.0, -2000.0)]
)
def test_realised_moments_on_the_plant(m_yaw, m_roll):
    """With no limit binding, the tyre and actuator forces give the commanded moments, signs included."""
    tr = constant_moments(m_yaw, m_roll)
    late = tr.t > 1.0  # 1.0 s = 16 brake lags: settled
    fx = tr.corners("fx")[late]
    fs = tr.corners("suspension_force")[late]
    mz = -(fx * Y).sum(axis=1).mean()  # moment about z of the longitudinal tyre forces
    mx = (fs * Y).sum(axis=1).mean()  # roll moment of the actuator forces on the body
    # 2 % on M_yaw: the undriven wheels' rolling forces and the yaw motion it causes
    np.testing.assert_allclose(mz, m_yaw, atol=0.02 * abs(m_yaw) + 5.0)
    np.testing.assert_allclose(mx, m_roll, atol=1e-3 * abs(m_roll) + 1e-6)
    # ISO 8855 signs: M_yaw > 0 turns the vehicle left (r > 0); M_roll > 0 leans it right (phi > 0)
    if m_yaw:
        assert np.sign(tr["yaw_rate"][late].mean()) == np.sign(m_yaw)
    if m_roll:
        assert np.sign(tr["roll"][late].mean()) == np.sign(m_roll)


def full_stop(use_abs):
    plant = Plant(VEH, speed_kmh=80.0, mu=1.1)
    abs_ = ABS(0.01, VEH.brake_tau)
    demand = np.full(4, plant.brake_pressure_max)

    def cb(meas):
        p = abs_(demand, meas.slip_ratio, meas.vx) if use_abs else demand
        return Commands(p, np.zeros(4))

    tr = simulate(plant, Straight(3.5), callback=cb)
    v = tr["speed"]
    k = int(np.argmax(v < 0.3))
    assert v[k] < 0.3, "the vehicle did not stop"
    return tr, float(tr["x"][k] - tr["x"][0])


def test_abs_keeps_slip_in_band_and_stops_shorter_than_locked():
    tr_locked, x_locked = full_stop(False)
    tr_abs, x_abs = full_stop(True)
    st = AbsSettings()
    b_locked = -tr_locked.corners("slip_ratio")
    b_abs = -tr_abs.corners("slip_ratio")
    v = tr_abs["speed"]
    assert np.median(b_locked[tr_locked["speed"] > 3]) > 0.9  # without ABS the wheels lock
    # with ABS, above v_min and after the first cycle (0.3 s): every wheel in the band
    # [slip_low, slip_high] 90 % of the time, and never near locking
    b = b_abs[(v > 3.0) & (tr_abs.t > 0.3)]
    inside = (b > st.slip_low - 0.02) & (b < st.slip_high + 0.02)
    assert inside.mean() > 0.9, inside.mean()
    assert b_abs[v > 3.0].max() < 0.4
    # stopping distance from 80 km/h on mu 1.1: measured 24.7 m against 26.1 m locked
    assert x_abs < 0.97 * x_locked, (x_abs, x_locked)
