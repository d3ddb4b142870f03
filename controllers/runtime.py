"""Run-time controllers: the upper level the loop calls at control rate.

Each controller maps a :class:`controllers.interface.Measurement` to the
upper-level demands ``(M_yaw, M_roll, r_d)`` (N m, N m, rad/s). The
state-feedback law is the paper's (Yim & Park 2011, Eq. 13): ``u = -K x`` with

    x = [vy, r, phi_dot, phi, r_d]

``vy, r, phi_dot, phi`` read from the plant, ``r_d`` from the reference model
(Eq. 6-7, SPEC §1) ``tau r_d' = -r_d + K_r(vx) delta_f`` run inside the
controller at control rate with the *current* ``vx`` (the gain ``K_r`` of
Eq. 6 changes as the vehicle slows; the state-feedback gain ``K`` does not:
it is the design at the weights' design speed, 80 km/h, as in the paper).

Discretisation of the reference model: exact for an input
``v(t) = K_r(vx(t)) delta_f(t)`` that is linear between control instants
(first-order hold; the fishhook's steer ramps are exactly that), so with
``a = exp(-h / tau)`` and ``c1 = 1 - tau (1 - a) / h``::

    r_d[k] = a r_d[k-1] + (1 - a - c1) v[k-1] + c1 v[k]

It starts at its steady state ``r_d[0] = v[0]``.

Controllers by name in :data:`REGISTRY` (:func:`make` builds one):

- ``none``: no control, zero moments, ``r_d`` NaN;
- ``h2``: nominal H2 (LMI, Eq. 13);
- ``proposed``: SCSW-H2 from the LMI (Eq. 32), the paper's controller;
- ``scsw-exact``: the structured SCSW optimum (true cost minimised over K);
- ``h2-sof``, ``scsw-sof``: static output feedback ``u = -F y`` on the
  measured outputs ``y = [r, a_y, phi_dot, r_d]`` only (``controllers.sof``;
  :class:`OutputFeedback`), nominal H2 and SCSW cost;
- ``rsc``: a production-style ESC + roll-stability-control baseline
  (:mod:`controllers.rsc`: single-wheel yaw control, outer-wheel braking on
  a load-transfer index; per-wheel commands, no active suspension);
- ``mpc``: a linear MPC on the design model with the actuator lags, |LTR| <= 0.9
  as a soft constraint, OSQP every control step (:mod:`controllers.mpc`);
- a user's ``MODULE:NAME`` or ``FILE.py:NAME`` (:mod:`controllers.user`);
- ``h2-rlim``, ``proposed-rlim``, ``scsw-exact-rlim``: the same gains with the
  reference yaw rate bounded by ``mu g / vx`` (mu of the road; not in the
  paper). The paper's Eq. 6-7 ask at the fishhook's 221 deg for ~1 rad/s,
  about 2 g at 80 km/h; tracking it, the yaw-rate-error feedback brakes the
  inner wheels in the countersteer and pushes the vehicle toward rollover
  (README, "Closed loop").

Gains come from :func:`controllers.synthesis.design` and its on-disk cache.

Control rate: 100 Hz (``RunConfig.control_hz``), kept after measuring.
The closed loop of the H2 gain with the 60 / 80 ms actuator lags has its
fastest poles near 28 rad/s (4.5 Hz); on the linear design model with the
lags and a zero-order-hold controller, the fishhook's peak roll, a_y and
M_roll at 100 Hz are within 0.02 % and the peak M_yaw within 0.6 % of the
continuous-time controller (50 Hz: 1.2 %, 25 Hz: 3.3 %). The ABS, which runs
at the same rate, is the tighter constraint: on the plant's full-pressure
stop from 80 km/h it stops in 24.7 m at 100 Hz and 24.9 m at 200 Hz but
26.1 m (no better than locked wheels) at 50 Hz. A control call costs ~7 us,
against ~100 us for the ten 1 ms physics steps between calls.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from controllers.interface import Commands, commands
from models.params import G
from models.validate import finite_in_range

__all__ = ["REGISTRY", "lookup", "ClosedLoop", "ControllerError", "ControllerInfo", "NoControl",
           "ReferenceYaw", "StateFeedback", "make", "names"]  # fmt: skip


class ControllerError(ValueError):
    """Unknown controller name or bad controller setting (a usage error)."""


class ReferenceYaw:
    """Reference yaw-rate model of Eq. 7, discretised exactly (first-order hold).

    Parameters
    ----------
    vehicle : models.params.VehicleParams
        Gives ``tau`` and the ``K_r`` of Eq. 6.
    control_dt : float
        Step h, s.
    limit_mu : float or None
        If given, bound ``|r_d| <= limit_mu * g / vx`` (the yaw rate a road of
        friction ``limit_mu`` can sustain at speed vx; common ESC practice, *not*
        in the paper, whose Eq. 6-7 ask for up to ~2 g at the fishhook's 221 deg).
        None (default): the paper's unbounded reference.
    """

    def __init__(self, vehicle, control_dt: float, limit_mu: float | None = None) -> None:
        from models.linear import reference_yaw_gain

        finite_in_range("control_dt", control_dt, 0.0, lo_open=True, error=ControllerError)
        finite_in_range(
            "yaw reference limit_mu",
            limit_mu,
            0.0,
            lo_open=True,
            optional=True,
            error=ControllerError,
        )
        self.limit = None if limit_mu is None else float(limit_mu) * G
        self.vehicle = vehicle
        self.control_dt = float(control_dt)
        self.tau = float(vehicle.tau)
        self._gain = reference_yaw_gain
        # K_r of Eq. 6 as reference_yaw_gain computes it, its vx-free parts precomputed
        # (the same operations in the same order: the same floats)
        v = vehicle
        L = v.lf + v.lr
        self._kr_num = v.Cf * v.Cr * L  # times vx
        self._kr_den0 = v.Cf * v.Cr * L**2
        self._kr_m = v.m
        self._kr_us = v.lr * v.Cr - v.lf * v.Cf  # times m vx^2
        h, tau = self.control_dt, self.tau
        if tau > 0:
            a = math.exp(-h / tau)
            c1 = 1.0 - tau * (1.0 - a) / h
        else:  # no lag: r_d follows K_r delta_f
            a, c1 = 0.0, 1.0
        self._a, self._c0, self._c1 = a, 1.0 - a - c1, c1
        self.reset()

    def reset(self) -> None:
        self.value = math.nan
        self._v_prev = math.nan

    def gain(self, vx: float) -> float:
        """K_r (1/s) at speed vx (m/s); 0 at standstill."""
        if vx <= 0.1:
            return 0.0
        den = self._kr_den0 + self._kr_m * vx**2 * self._kr_us
        if not den > 0:  # past the critical speed: reference_yaw_gain's error
            return float(self._gain(self.vehicle, vx))
        return float(self._kr_num * vx / den)

    def step(self, vx: float, steer: float) -> float:
        """Advance to this control instant with speed vx (m/s) and road-wheel angle steer (rad); r_d rad/s."""
        v = self.gain(vx) * steer
        if math.isnan(self._v_prev):
            r = v
        else:
            r = self._a * self.value + self._c0 * self._v_prev + self._c1 * v
        if self.limit is not None:  # min(max(r, -cap), cap), cap = limit / max(vx, 1), inlined
            cap = self.limit / (1.0 if 1.0 > vx else vx)
            r = -cap if -cap > r else r
            r = cap if cap < r else r
        self.value, self._v_prev = r, v
        return r


class NoControl:
    """The uncontrolled vehicle: zero moments, no reference (``r_d`` NaN)."""

    name = "none"
    K = None
    design = None
    uses_state = False

    def reset(self) -> None:
        pass

    def __call__(self, meas) -> tuple[float, float, float]:
        return 0.0, 0.0, math.nan


class StateFeedback:
    """Full-state feedback ``u = -K x``, ``x = [vy, r, phi_dot, phi, r_d]`` (Eq. 13).

    Parameters
    ----------
    K : array_like
        (2, 5) gain, rows M_yaw, M_roll, columns as ``x``, SI units.
    vehicle : models.params.VehicleParams
        For the reference model.
    control_dt : float
        Control step, s.
    name : str
        Registry name, for the trace and the log.
    design : object, optional
        The :class:`controllers.synthesis.Design` the gain came from (kept for the log).
    yaw_ref_mu : float or None
        Friction bound of the reference yaw rate (:class:`ReferenceYaw`); None: the paper's.
    """

    def __init__(
        self,
        K,
        vehicle,
        control_dt: float,
        *,
        name: str = "state-feedback",
        design=None,
        yaw_ref_mu: float | None = None,
    ):
        K = np.asarray(K, float)
        if K.shape != (2, 5) or not np.all(np.isfinite(K)):
            raise ControllerError(
                f"controller '{name}': K must be a finite 2x5 array, got shape {K.shape}"
            )
        self.K = K
        self.name = name
        self.design = design
        self.uses_state = True
        self.reference = ReferenceYaw(vehicle, control_dt, limit_mu=yaw_ref_mu)
        # plain floats: a call is a handful of multiply-adds, no numpy in the hot path
        self._k = tuple(tuple(float(v) for v in row) for row in K)

    def reset(self) -> None:
        self.reference.reset()

    def __call__(self, meas) -> tuple[float, float, float]:
        """``(M_yaw N m, M_roll N m, r_d rad/s)`` for this measurement."""
        rd = self.reference.step(meas.vx, meas.steer)
        x0, x1, x2, x3 = meas.vy, meas.yaw_rate, meas.roll_rate, meas.roll
        (a0, a1, a2, a3, a4), (b0, b1, b2, b3, b4) = self._k
        m_yaw = -(a0 * x0 + a1 * x1 + a2 * x2 + a3 * x3 + a4 * rd)
        m_roll = -(b0 * x0 + b1 * x1 + b2 * x2 + b3 * x3 + b4 * rd)
        return m_yaw, m_roll, rd


class ClosedLoop:
    """The control-rate callback of a run: controller -> distributor -> ABS -> Commands.

    Parameters
    ----------
    controller : NoControl or StateFeedback
        Upper level, ``controller(meas) -> (M_yaw, M_roll, r_d)``.
    distributor : controllers.distributor.Distributor
        Lower level, Eq. 14-16 with the plant's limits.
    abs_ : controllers.abs.ABS or None
        Per-wheel slip control of the brake pressures (None: off).
    observer : controllers.observer.Observer or None
        Sensor model and estimator (non-ideal sensing): the controller and the
        ABS see its output instead of the plant's true measurement. None: ideal.

    Calling it with a :class:`controllers.interface.Measurement` returns the
    :class:`controllers.interface.Commands` for this control step. A
    controller returns either ``(M_yaw, M_roll, r_d)`` (distributor, then
    ABS) or :class:`controllers.interface.WheelCommands` (ABS only; the
    trace's ``M_yaw``, ``M_roll`` are then the moments of those demands in
    the design geometry, Eq. 14-16 read backwards). A controller of brake pressures
    only may also have ``brake_demands(meas) -> (list of 4 floats Pa, r_d)``, the same commands
    without the arrays, the path taken (``rsc``; run compiled: :mod:`controllers.compiled_rsc`).
    """

    def __init__(self, controller, distributor, abs_=None, observer=None) -> None:
        self.controller = controller
        self.distributor = distributor
        self.abs = abs_
        self.observer = observer
        d = distributor
        # moments of per-wheel demands in the design geometry (Eq. 14-16 read backwards):
        # brake Pa -> N m, suspension N -> N m; constants of the hot path, computed once
        self._kb = d.brake_gain / d.wheel_radius * 0.5 * d.track
        self._half_track = 0.5 * d.track
        # a controller of brake pressures only (rsc) may hand over plain lists: no arrays
        # built and taken apart again on the way to the ABS
        self._brake_demands = getattr(controller, "brake_demands", None)
        self._no_force = np.zeros(4)  # shared by every step's Commands: read-only
        self._no_force.flags.writeable = False

    def reset(self) -> None:
        self.controller.reset()
        if self.abs is not None:
            self.abs.reset()
        if self.observer is not None:
            self.observer.reset()

    @property
    def signals(self) -> list[tuple[str, str, str]]:
        """Extra trace columns this callback fills (the sensing's; none when ideal)."""
        from controllers.observer import SIGNALS

        return SIGNALS if self.observer is not None else []

    def values(self) -> list[float]:
        """This step's values of :attr:`signals`."""
        return self.observer.values() if self.observer is not None else []

    def __call__(self, meas) -> Commands:
        obs = self.observer
        if obs is not None:
            meas = obs(meas)
        if self._brake_demands is not None:  # brake pressures as a list of 4 floats (rsc)
            return self.brake_step(meas)
        abs_ = self.abs
        out = self.controller(meas)
        if type(out) is tuple:  # (M_yaw, M_roll, r_d): through the distributor
            m_yaw, m_roll, rd = out
            pressure, force = self.distributor(m_yaw, m_roll)
            if abs_ is not None:
                pressure = abs_(pressure, meas.slip_ratio, meas.vx)
        else:  # WheelCommands: per-wheel, ABS only; the trace gets their moments
            # plain floats over the four wheels (no numpy scalars, one array at the end)
            force, rd = out.suspension_force, out.yaw_rate_ref
            p = np.asarray(out.brake_pressure, float).tolist()
            f0, f1, f2, f3 = np.asarray(force, float).tolist()
            m_yaw = self._kb * (p[0] + p[2] - p[1] - p[3])
            m_roll = self._half_track * (f0 + f2 - f1 - f3)
            if abs_ is not None:
                p = abs_.modulate(p, np.asarray(meas.slip_ratio, float).tolist(), meas.vx)
            pressure = np.array(p)
        if obs is not None:
            obs.commanded(pressure, force)
        return commands(pressure, force, float(m_yaw), float(m_roll), rd)

    def brake_step(self, meas) -> Commands:
        """The step of a controller with ``brake_demands`` on the measurement it sees (after
        the observer): the demands' yaw moment, the ABS, the Commands; no suspension force."""
        p, rd = self._brake_demands(meas)
        m_yaw = self._kb * (p[0] + p[2] - p[1] - p[3])
        if self.abs is not None:
            sr = meas.slip_ratio
            sr = sr.tolist() if type(sr) is np.ndarray else np.asarray(sr, float).tolist()
            p = self.abs.modulate(p, sr, meas.vx)
        pressure, force = np.array(p), self._no_force
        if self.observer is not None:
            self.observer.commanded(pressure, force)
        # m_roll: the moment of zero suspension forces, 0.5 t (0 + 0 - 0 - 0)
        return commands(pressure, force, m_yaw, 0.0, rd)


@dataclass(frozen=True)
class ControllerInfo:
    """A registry entry: what the controller is, and how to build it."""

    name: str
    description: str
    factory: Callable[..., object]


ROAD_MU_DEFAULT = 1.1
"""Friction of the reference bound when a ``-rlim`` controller is built without ``road_mu`` (the paper's road)."""


def _designed(design_name: str, label: str, bounded: bool = False):
    def factory(
        vehicle,
        weights,
        control_dt: float,
        *,
        speed_kmh=None,
        use_cache: bool = True,
        yaw_ref_mu: float | None = None,
        road_mu: float | None = None,
    ):
        from controllers.synthesis import design

        if bounded and yaw_ref_mu is None:
            yaw_ref_mu = ROAD_MU_DEFAULT if road_mu is None else road_mu
        d = design(design_name, vehicle, weights, speed_kmh=speed_kmh, use_cache=use_cache)
        if d.F is not None:
            from controllers.output_feedback import OutputFeedback
            from controllers.sof import accel_rows
            from models.linear import design_model

            direct = accel_rows(design_model(vehicle, d.speed_kmh / 3.6, weights=weights))[1]
            return OutputFeedback(
                d.F,
                d.outputs,
                direct,
                vehicle,
                control_dt,
                name=label,
                design=d,
                yaw_ref_mu=yaw_ref_mu,
            )
        return StateFeedback(d.K, vehicle, control_dt, name=label, design=d, yaw_ref_mu=yaw_ref_mu)

    return factory


def _none(vehicle, weights, control_dt: float, **_: object) -> NoControl:
    return NoControl()


def _rsc(vehicle, weights, control_dt: float, **options: object):
    from controllers.rsc import make_rsc

    return make_rsc(vehicle, weights, control_dt, **options)


def _mpc(vehicle, weights, control_dt: float, **options: object):
    from controllers.mpc import make_mpc

    return make_mpc(vehicle, weights, control_dt, **options)


REGISTRY: dict[str, ControllerInfo] = {
    info.name: info
    for info in (
        ControllerInfo("none", "no control (zero yaw and roll moments)", _none),
        ControllerInfo("h2", "nominal H2 state feedback, LMI (Eq. 13)", _designed("h2", "h2")),
        ControllerInfo(
            "proposed",
            "SCSW-H2 state feedback, block-diagonal LMI (Eq. 32): the paper's controller",
            _designed("proposed", "proposed"),
        ),
        ControllerInfo(
            "scsw-exact",
            "SCSW-H2 structured optimum (true cost minimised over K, from the LMI gain)",
            _designed("scsw-exact", "scsw-exact"),
        ),
        *(
            ControllerInfo(
                f"{n}-rlim",
                f"{n} with the reference yaw rate bounded by mu g / vx (not in the paper)",
                _designed(n, f"{n}-rlim", bounded=True),
            )
            for n in ("h2", "proposed", "scsw-exact")
        ),
        ControllerInfo(
            "h2-sof",
            "static output feedback on yaw rate, a_y, roll rate, r_d: nominal H2 cost",
            _designed("h2-sof", "h2-sof"),
        ),
        ControllerInfo(
            "scsw-sof",
            "static output feedback on yaw rate, a_y, roll rate, r_d: SCSW cost (no estimator)",
            _designed("scsw-sof", "scsw-sof"),
        ),
        ControllerInfo(
            "rsc",
            "production-style ESC yaw control + roll stability control (outer-wheel braking "
            "on a load-transfer index; no active suspension)",
            _rsc,
        ),
        ControllerInfo(
            "mpc",
            "linear MPC on the 3-DOF model with actuator lags: tracks the friction-bounded "
            "r_d, |LTR| <= 0.9 (soft), actuator limits (OSQP, every step)",
            _mpc,
        ),
    )
}
"""Controller name -> :class:`ControllerInfo`."""


def names() -> list[str]:
    """The controller names, registry order."""
    return list(REGISTRY)


def lookup(name: str) -> ControllerInfo:
    """The registry entry of controller ``name``; ControllerError listing the names if unknown."""
    try:
        return REGISTRY[name]
    except (KeyError, TypeError):
        raise ControllerError(
            f"unknown controller {name!r} (choose from: {', '.join(REGISTRY)}, "
            "or MODULE:NAME / FILE.py:NAME for your own)"
        ) from None


def make(name: str, vehicle, weights, control_dt: float, **options: object):
    """Build the run-time controller ``name`` (see :data:`REGISTRY`).

    Parameters
    ----------
    name : str
        Controller name.
    vehicle, weights
        :class:`models.params.VehicleParams`, :class:`models.params.DesignWeights`.
    control_dt : float
        Control step, s.
    **options
        ``speed_kmh`` (design speed; None: the weights'), ``use_cache``,
        ``yaw_ref_mu`` (friction bound of r_d; None: the paper's unbounded reference),
        ``road_mu`` (the run's road friction: the bound of the ``-rlim`` variants),
        ``expected_sha256`` (a user controller's source hash: refuse another).
        ``name`` may be a user's ``MODULE:NAME`` or ``FILE.py:NAME``
        (:mod:`controllers.user`, protocol in :mod:`controllers.interface`).

    Returns
    -------
    NoControl or StateFeedback
        Callable ``ctrl(meas) -> (M_yaw, M_roll, r_d)`` with ``reset()``.
    """
    from controllers.user import is_user_spec

    if is_user_spec(name):
        from controllers.user import build as build_user

        sha = options.get("expected_sha256")
        return build_user(name, vehicle, control_dt, expected_sha256=sha)  # type: ignore[arg-type]
    options.pop("expected_sha256", None)
    return lookup(name).factory(vehicle, weights, control_dt, **options)
