"""``rsc``: a production-style roll-stability control baseline (ESC + roll stability).

What production systems do, from their public descriptions:

- Bosch ESP with roll-over mitigation (Liebemann, Meder, Schuh & Nenninger,
  "Safety and performance enhancement: the Bosch Electronic Stability Control
  (ESP)", ESV 2005, paper 05-0471; van Zanten, "Bosch ESP systems: 5 years of
  experience", SAE 2000-01-1633): a yaw-rate controller tracks a reference
  yaw rate from the steering angle and speed (the single-track model's steady
  state, bounded by what the road's friction allows) by braking single wheels:
  the outer front wheel against oversteer, the inner rear wheel against
  understeer; before the lateral acceleration becomes critical for rollover,
  the outer front wheel is braked hard to cut the lateral force.
- Ford / Volvo Roll Stability Control (Lu, Messih & Salib, "Roll rate based
  stability control - the Roll Stability Control system", ESV 2007, paper
  07-136; first on the 2003 Volvo XC90): a roll-rate sensor added to the ESC
  cluster; the roll angle is estimated from roll rate, lateral acceleration
  and the ESC signals; when the roll condition is critical the brakes of the
  outside wheels are applied (front first) to reduce the cornering forces and
  thereby the roll moment, and released as the vehicle returns to level.
- A rollover-risk test on the roll angle and roll rate together: a threshold
  line on the (roll angle, roll rate) map (Toyota, EP 1486382 A2, 2004); the
  load-transfer ratio as the rollover index with a prediction horizon (Chen &
  Peng, "Differential-braking-based rollover prevention for sport utility
  vehicles with human-in-the-loop evaluations", VSD 36:4-5, 2001).

This module combines them, with no active suspension:

1. **ESC yaw control.** Reference ``r_ref``: the paper's reference model
   (Eq. 6-7, :class:`controllers.runtime.ReferenceYaw`) bounded by
   ``mu g / vx`` (the road's mu: a production ESC estimates it; the bench
   gives it). Error ``e = r_ref - r``; outside a dead band ``|e| > e_db`` the
   corrective moment ``M = k_esc (|e| - e_db) sign(e)`` is made by braking
   one wheel: on the side that gives ``M`` (M > 0: a left wheel), the front
   wheel if ``M`` opposes the yaw rate (oversteer), else the rear (understeer),
   with ``P = |M| r_t / (K_B t / 2)``.
2. **Roll stability.** Risk index: the LTR (:class:`controllers.ltr.LtrModel`)
   predicted ``t_p`` ahead along the roll rate, ``I = LTR(a_y, phi + t_p
   phi_dot)``. Stage 1 when ``|I| >= i_on``: the outer front wheel (the side
   the load goes to) at full pressure; stage 2 when ``|I| >= i_full``: both
   outer wheels at full pressure (the ABS keeps each at its slip peak).
   Hysteresis: stage 2 ends below ``i_on``, stage 1 below ``i_off``.
   Release rule: the RSC pressure then falls at ``p_max / release_s``, not at
   once (no roll rebound), while the index stays below ``i_off``. While the
   RSC is braking, ESC requests on the inner wheels are dropped (braking the
   inner wheels asks for more yaw and lateral force).

The thresholds are set once, from one rule each (:meth:`RscSettings.from_rule`),
not tuned on any test:

- ``e_db`` = the design weights' allowable yaw-rate error (Table 2, eta of
  e_r: 0.08 rad/s); ``k_esc`` = allowable yaw moment / allowable error
  (Table 2: 5 000 N m / 0.08 rad/s = 62.5 kN m per rad/s), Bryson's ratio;
- the index is normalised to wheel lift (``|LTR| = 1``), which for the rigid
  vehicle is the lateral acceleration ``SSF g`` (static stability factor
  ``SSF = t / (2 h_cg)``): ``i_on = 0.7``, ``i_full = 0.85``, ``i_off = 0.5``
  (act at 70 % of lift-off, both outer wheels at 85 %, release under 50 %);
- ``t_p`` = twice the brake lag (``2 brake_tau``: the time for the brake to
  reach 86 % of a step), the same horizon Chen & Peng's time-to-rollover
  needs to be useful;
- ``release_s`` = 0.3 s, ``p_max`` = the plant's pressure limit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from controllers.interface import WheelCommands
from controllers.ltr import LtrModel

__all__ = ["RollStabilityControl", "RscSettings"]


@dataclass(frozen=True)
class RscSettings:
    """Thresholds of :class:`RollStabilityControl` (module docstring; SI units).

    Attributes
    ----------
    yaw_deadband : float
        ESC dead band e_db on |r_ref - r|, rad/s.
    yaw_gain : float
        k_esc, N m per rad/s beyond the dead band.
    index_on, index_full, index_off : float
        Risk-index thresholds (|LTR| = 1 is wheel lift): stage 1, stage 2, release.
    predict_s : float
        Lead t_p of the roll angle along the roll rate in the index, s.
    release_s : float
        Time for the RSC pressure to fall from p_max to 0 after release, s.
    road_mu : float
        Friction of the reference yaw-rate bound, 1.
    """

    yaw_deadband: float
    yaw_gain: float
    index_on: float = 0.7
    index_full: float = 0.85
    index_off: float = 0.5
    predict_s: float = 0.12
    release_s: float = 0.3
    road_mu: float = 1.1

    def __post_init__(self) -> None:
        from controllers.runtime import ControllerError

        for k in ("yaw_deadband", "yaw_gain", "predict_s", "release_s", "road_mu"):
            v = getattr(self, k)
            if not (isinstance(v, int | float) and math.isfinite(v) and v >= 0):
                raise ControllerError(f"rsc: {k} must be a finite number >= 0, got {v!r}")
        if not 0 < self.index_off < self.index_on <= self.index_full:
            raise ControllerError(
                "rsc: need 0 < index_off < index_on <= index_full, got "
                f"{self.index_off}, {self.index_on}, {self.index_full}"
            )

    @classmethod
    def from_rule(cls, vehicle, weights, road_mu: float = 1.1) -> RscSettings:
        """The thresholds by the rules of the module docstring."""
        return cls(
            yaw_deadband=float(weights.yaw_rate_error),
            yaw_gain=float(weights.yaw_moment) / float(weights.yaw_rate_error),
            predict_s=2.0 * float(vehicle.brake_tau),
            road_mu=float(road_mu),
        )


class _Synced:
    """A state attribute of :class:`RollStabilityControl` (read-only; stored as ``_<name>``).

    While the compiled step runs (:mod:`controllers.compiled_rsc`), the state lives in C:
    reading the attribute first copies it back (``_native.pull()``).
    """

    def __set_name__(self, owner, name: str) -> None:
        self.name, self.slot = name, "_" + name

    def __get__(self, obj, owner=None):
        if obj is None:
            return self
        if obj._native is not None:
            obj._native.pull()
        return getattr(obj, self.slot)

    def __set__(self, obj, value) -> None:
        raise AttributeError(f"rsc: {self.name} is the controller's state (read-only)")


class RollStabilityControl:
    """ESC yaw control with roll stability control on top (module docstring).

    Parameters
    ----------
    vehicle : models.params.VehicleParams
        Geometry, brake gain, pressure limit, reference model.
    control_dt : float
        Control step, s.
    settings : RscSettings
        Thresholds (:meth:`RscSettings.from_rule`).
    pressure_max : float, optional
        Full pressure, Pa (default the vehicle's limit).

    Calling it with a Measurement returns :class:`controllers.interface.WheelCommands`
    (per-wheel brake pressures; no suspension force). Attributes after a call:
    ``index`` (the risk index), ``stage`` (0, 1, 2), ``outer`` (+1: right side
    outer, -1: left), ``activations`` (stage 0 -> 1 transitions since the reset).

    This is the reference implementation. When the bench runs it compiled
    (:mod:`controllers.compiled_rsc`: the whole control step, with the ABS, as one C
    call, bit-identical), its state lives in C and is copied back when read.
    """

    name = "rsc"
    K = None
    design = None
    index = _Synced()
    stage = _Synced()
    outer = _Synced()
    activations = _Synced()
    _native = None  # the compiled step running this controller (controllers.compiled_rsc)

    def __init__(self, vehicle, control_dt: float, settings: RscSettings, pressure_max=None):
        from controllers.runtime import ReferenceYaw

        self.settings = settings
        self.vehicle = vehicle
        self.control_dt = float(control_dt)
        self.reference = ReferenceYaw(vehicle, control_dt, limit_mu=settings.road_mu)
        self.ltr = LtrModel.for_vehicle(vehicle)
        self.p_max = float(vehicle.brake_pressure_max if pressure_max is None else pressure_max)
        # pressure per N m of yaw moment from one wheel (lever t/2), Pa / (N m)
        self._kp = vehicle.wheel_radius / (vehicle.brake_gain * 0.5 * vehicle.track)
        self._drop = self.p_max * self.control_dt / max(settings.release_s, 1e-9)
        self._zero = np.zeros(4)
        # the hot path's constants as plain floats (one call ~ a few microseconds)
        self._c_ay, self._c_phi = float(self.ltr.c_ay), float(self.ltr.c_phi)
        self._t_p = float(settings.predict_s)
        self._on, self._full, self._off = (
            float(settings.index_on),
            float(settings.index_full),
            float(settings.index_off),
        )
        self._e_db, self._k_esc = float(settings.yaw_deadband), float(settings.yaw_gain)
        self.reset()

    def reset(self) -> None:
        self.reference.reset()
        self._stage = 0
        self._outer = 0
        self._index = 0.0
        self._p_rsc = (0.0, 0.0)  # outer front, outer rear
        self._activations = 0
        self._active_steps = 0
        if self._native is not None:
            self._native.push(self)

    def metrics(self) -> dict:
        """``rsc_activations`` (stage 0 -> 1 transitions), ``rsc_active_s`` (time braking)."""
        if self._native is not None:
            self._native.pull()
        return {
            "rsc_activations": float(self._activations),
            "rsc_active_s": self._active_steps * self.control_dt,
        }

    def __call__(self, meas) -> WheelCommands:
        p, rd = self.brake_demands(meas)
        return WheelCommands(np.array(p), self._zero, rd)

    def brake_demands(self, meas) -> tuple[list[float], float]:
        """``(p, r_d)``: this step's brake-pressure demands (fl, fr, rl, rr; a list of
        four floats, Pa) and the reference yaw rate (rad/s); no suspension force.

        What :meth:`__call__` returns as WheelCommands, without the arrays: the control
        callback (:class:`controllers.runtime.ClosedLoop`) takes this path.
        """
        rd = self.reference.step(meas.vx, meas.steer)
        yaw_rate = meas.yaw_rate
        # --- roll stability: risk index with the roll rate's lead (LtrModel, inlined)
        phi = meas.roll + self._t_p * meas.roll_rate
        idx = -(self._c_ay * meas.ay + self._c_phi * phi)
        self._index = idx
        a = abs(idx)
        side = 1 if idx < 0 else -1  # LTR < 0: the right side carries more: right is outer
        stage, outer = self._stage, self._outer
        if a >= self._on and (stage == 0 or side != outer):
            if stage == 0:
                self._activations += 1
            stage, outer = 1, side
        if stage >= 1 and side == outer:
            if a >= self._full:
                stage = 2
            elif stage == 2 and a < self._on:
                stage = 1
        if stage == 1 and (a < self._off or side != outer):
            stage = 0
        self._stage, self._outer = stage, outer
        pf, pr = self._p_rsc
        drop, p_max = self._drop, self.p_max
        # max(x, 0.0) and min(x, y) as conditionals (the builtins' tie rules; cheaper calls)
        if stage >= 1:
            pf, x = p_max, pr - drop
            pr = p_max if stage == 2 else (0.0 if 0.0 > x else x)
        else:
            x, y = pf - drop, pr - drop
            pf, pr = (0.0 if 0.0 > x else x), (0.0 if 0.0 > y else y)
        self._p_rsc = (pf, pr)
        p = [0.0, 0.0, 0.0, 0.0]  # fl, fr, rl, rr
        braking = pf > 0.0 or pr > 0.0
        if braking:
            self._active_steps += 1
            if outer > 0:
                p[1], p[3] = pf, pr
            else:
                p[0], p[2] = pf, pr
        # --- ESC yaw control: one wheel, outside the dead band
        if rd == rd:  # not NaN
            e = rd - yaw_rate
            ex = abs(e) - self._e_db
            if ex > 0.0 and meas.vx > 1.0:
                m = self._k_esc * ex * (1.0 if e > 0 else -1.0)
                left = m > 0  # a positive moment brakes a left wheel
                front = m * yaw_rate < 0.0  # opposes the yaw: oversteer -> front
                i = (0 if left else 1) if front else (2 if left else 3)
                wheel_side = -1 if left else 1  # -1 left, +1 right
                # no inner-wheel braking under RSC
                if not ((stage >= 1 or braking) and wheel_side != outer):
                    q = self._kp * abs(m)
                    q = p_max if p_max < q else q  # min(q, p_max)
                    if q > p[i]:  # max(p[i], q)
                        p[i] = q
        return p, rd


def make_rsc(vehicle, weights, control_dt: float, *, road_mu: float | None = None, **_: object):
    """Registry factory of ``rsc``: thresholds by :meth:`RscSettings.from_rule` at the run's mu."""
    mu = 1.1 if road_mu is None else float(road_mu)
    return RollStabilityControl(vehicle, control_dt, RscSettings.from_rule(vehicle, weights, mu))
