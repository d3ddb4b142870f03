"""The NumPy reference of the plant's per-step tyre, stop and tipping computation.

:func:`numpy_tyre_step` is what ``bench/plant/native.c`` does line by line (the
compiled fast path); ``tests/native_test.py`` checks that both give the same
trace. Called after every ``mj_step`` with the state of its forward pass.
"""

from __future__ import annotations

import math

import numpy as np

from bench.plant.geometry import stop_force, tip_margin
from bench.plant.tyre import slips

SIN_MAX_TILT = math.sin(math.radians(60.0))
"""Tyre forces are off once a wheel plane is tilted more than 60 deg from upright."""

BRAKE_OFF_PA = 1.0
"""A brake whose lagged pressure is at or below this, Pa, is released: no torque.

The brake is the spin joint's friction loss ``K_B P``; the first-order lag's exponential
tail never reaches zero after a release, which left a friction-loss constraint row on the
wheel for the rest of the run (a torque down to 1e-50 N m). A caliper's seal pulls the
piston and pads back ("rollback") as the pressure falls, long before 1 Pa; 1 Pa (1e-5 bar,
2.5e-4 N m with the paper's K_B) is a floor far below any torque that matters, not a
calibrated push-out pressure. Above it the torque is ``K_B P`` exactly (Eq. 15).
"""


def numpy_tyre_step(p) -> None:
    """Tyre forces, stop forces and tip margins of plant ``p`` from its last forward pass.

    Applies the tyre forces (``xfrc_applied`` at each tyre's contact point), the
    wheel-spin linearisation and brake friction, and the bump/rebound stop
    torques (``qfrc_applied`` on the swing-arm hinges) for the next step, and
    keeps the per-wheel outputs on the plant (``_fz`` ... ``_lift``, ``_stop``)
    and the two tip margins (``_margin``: left, right).
    """
    m, d = p.model, p.data
    xpos = d.xpos[p._wheel_b]
    R = d.xmat[p._carrier_b]
    cvel = d.cvel[p._wheel_b]
    fz = d.sensordata[p._touch]
    rel = xpos - d.subtree_com[p._chassis]
    w = cvel[:, :3]
    vxw = cvel[:, 3] + w[:, 1] * rel[:, 2] - w[:, 2] * rel[:, 1]
    vyw = cvel[:, 4] + w[:, 2] * rel[:, 0] - w[:, 0] * rel[:, 2]
    # forces act at, and slip is taken at, the lowest point of the tyre ellipsoid
    # (semi-axes r, half width, r in the carrier frame)
    a2, b2 = p._r * p._r, p._half_width * p._half_width
    du0, du1, du2 = a2 * R[:, 6], b2 * R[:, 7], a2 * R[:, 8]
    sq = np.sqrt(R[:, 6] * du0 + R[:, 7] * du1 + R[:, 8] * du2)
    offx = -(R[:, 0] * du0 + R[:, 1] * du1 + R[:, 2] * du2) / sq
    offy = -(R[:, 3] * du0 + R[:, 4] * du1 + R[:, 5] * du2) / sq
    hx, hy = R[:, 0], R[:, 3]
    inv = 1.0 / np.sqrt(hx * hx + hy * hy)
    hx = hx * inv
    hy = hy * inv
    omega = w[:, 0] * R[:, 1] + w[:, 1] * R[:, 4] + w[:, 2] * R[:, 7]
    # slip velocity of the contact point: the carrier's (non-spinning) motion carried
    # from the wheel centre to it (a cambering wheel rolls about its contact point)
    wcx = w[:, 0] - omega * R[:, 1]
    wcy = w[:, 1] - omega * R[:, 4]
    wcz = w[:, 2] - omega * R[:, 7]
    vxw = vxw - wcy * sq - wcz * offy
    vyw = vyw + wcz * offx + wcx * sq
    vx = vxw * hx + vyw * hy
    vy = vyw * hx - vxw * hy
    kappa, alpha = slips(vx, vy, omega * p._r, p._vmin)
    # no tyre force once the wheel plane is more than 60 deg from upright (on its side)
    fz = np.maximum(fz, 0.0)
    fx, fy, slope = p.tyres.forces(
        np.where(np.abs(R[:, 7]) < SIN_MAX_TILT, fz, 0.0), kappa, alpha, p.mu
    )
    f = p._xfrc
    f[:, 0] = fx * hx - fy * hy
    f[:, 1] = fx * hy + fy * hx
    f[:, 3] = sq * f[:, 1]
    f[:, 4] = -sq * f[:, 0]
    f[:, 5] = offx * f[:, 1] - offy * f[:, 0]
    d.xfrc_applied[p._wheel_b] = f
    # wheel spin: tyre torque linearised implicitly (damping D, compensated explicitly)
    damp = sq * p._r * slope / np.maximum(np.abs(vx), p._vmin)
    m.dof_damping[p._spin_dof] = damp
    d.qfrc_applied[p._spin_dof] = damp * d.qvel[p._spin_dof]
    pb = d.act[p._brake_actadr]
    m.dof_frictionloss[p._spin_dof] = np.where(pb > BRAKE_OFF_PA, p._kb * pb, 0.0)
    p._lift = np.maximum(xpos[:, 2] - sq, 0.0)
    # progressive bump / rebound stops (force at the wheel, torque F L on the hinge)
    p._stop = stop_force(d.qpos[p._susp_qpos] * p._arm, p.bump_stop, p.rebound_stop)
    d.qfrc_applied[p._susp_dof] = -p._arm * p._stop
    cp = xpos + np.stack([offx, offy, -sq], axis=1)
    com, g = d.subtree_com[p._chassis], m.opt.gravity
    p._margin = np.array(
        [
            tip_margin(cp[0], cp[2], cp[1], cp[3], com, g),
            tip_margin(cp[1], cp[3], cp[0], cp[2], com, g),
        ]
    )
    p._fz, p._fx, p._fy, p._kappa, p._alpha = fz, fx, fy, kappa, alpha
