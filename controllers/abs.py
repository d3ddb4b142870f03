"""Anti-lock braking: per-wheel hold / dump / apply pressure modulation by slip.

An industry-style ABS (the three-state logic of a hydraulic modulator's
inlet/outlet valves, with slip thresholds and a wheel-slip-rate look-ahead in
the manner of the wheel-deceleration thresholds of production ABS) run at
control rate on each wheel's longitudinal slip ratio ``s``
(``Measurement.slip_ratio``, negative when braking). With the brake slip
``b = -s`` and its look-ahead ``bx = b + predict_s * db/dt`` (``db/dt`` by the
difference of the last two control samples):

========  ==========================================  =========================
phase     entered when                                pressure command
========  ==========================================  =========================
dump      ``b > slip_high`` or ``bx > slip_high``     release (command 0)
hold      otherwise, unless both are below slip_low   keep the pressure the
                                                      wheel has now
apply     ``b < slip_low`` and ``bx < slip_low``      raise toward the demand
========  ==========================================  =========================

with hysteresis: a dumping wheel goes on dumping until both ``b`` and ``bx``
have fallen below ``slip_release`` (then it holds), so it neither chatters at
the upper threshold nor dumps all the way down while it is already spinning
back up.

The brake actuator is a first-order lag (``brake_tau``, SPEC §3), so the
pressure a wheel "has now" is not measured: the ABS runs the same lag on its
own commands (exact discretisation) to estimate it. ``hold`` commands that
estimate (which stops the lagged pressure where it is); ``apply`` commands
``p_est + apply_rate * brake_tau`` (the lagged pressure then rises at about
``apply_rate``), never above the demand. The first apply of a brake
application is not rate-limited (it fills the brake as fast as the actuator
allows); every re-apply after a dump is, like a modulator's stepped re-apply.
The look-ahead is what lets a 100 Hz ABS work through a 60 ms actuator lag:
without it a lightly loaded rear wheel is locked before the first dump takes
effect.

Below ``v_min`` (slip is ill-defined near standstill; production units switch
off at a few km/h) and whenever the demand is zero the ABS passes the demand
through and resets that wheel.

Defaults, tuned on the bench's plant (straight-line full-pressure stop from
80 km/h on mu 1.1, ``tests/closed_loop_test.py``): the band
``[slip_low, slip_high] = [0.10, 0.25]`` brackets the peak of the plant's
Magic Formula longitudinal curve (``bench.plant.tyre``: peak near b = 0.2, 0.91 of
the peak when locked); ``slip_release = 0.15``; ``apply_rate = 30 MPa/s``;
``predict_s = 0.03 s``; ``v_min = 2 m/s``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from models.validate import finite_in_range

__all__ = ["ABS", "AbsSettings", "AbsError", "APPLY", "HOLD", "DUMP"]

APPLY, HOLD, DUMP = 0, 1, 2
"""Phase codes of a wheel (``ABS.phase``)."""


class AbsError(ValueError):
    """An ABS setting is out of range (a usage error)."""


@dataclass(frozen=True)
class AbsSettings:
    """Thresholds and rates of the ABS (slip ratios as brake slip ``b = -s`` >= 0).

    Attributes
    ----------
    slip_low : float
        Below it: apply, 1.
    slip_high : float
        Above it: dump, 1.
    slip_release : float
        A dumping wheel re-enters hold below it, 1.
    apply_rate : float
        Re-apply pressure rate after a dump, Pa/s.
    v_min : float
        ABS inactive below this vehicle speed, m/s.
    predict_s : float
        Look-ahead of the slip prediction ``b + predict_s * db/dt``, s.
    """

    slip_low: float = 0.10
    slip_high: float = 0.25
    slip_release: float = 0.15
    apply_rate: float = 30.0e6
    v_min: float = 2.0
    predict_s: float = 0.03

    def __post_init__(self) -> None:
        for name in (
            "slip_low",
            "slip_high",
            "slip_release",
            "apply_rate",
            "v_min",
            "predict_s",
        ):
            finite_in_range(f"ABS: {name}", getattr(self, name), 0.0, error=AbsError)
        if not self.slip_low <= self.slip_release <= self.slip_high < 1.0:
            raise AbsError(
                "ABS: need slip_low <= slip_release <= slip_high < 1, got "
                f"{self.slip_low}, {self.slip_release}, {self.slip_high}"
            )


class ABS:
    """Per-wheel slip-threshold pressure modulation at control rate.

    Parameters
    ----------
    control_dt : float
        Control step, s.
    brake_tau : float
        Brake actuator lag of the plant, s (to estimate the pressure).
    settings : AbsSettings, optional
        Thresholds and rates.
    n : int
        Number of wheels (4).

    Attributes
    ----------
    phase : numpy.ndarray
        (n,) int: :data:`APPLY`, :data:`HOLD` or :data:`DUMP` per wheel.
    pressure_estimate : numpy.ndarray
        (n,) estimated actual brake pressure, Pa.
    active : numpy.ndarray
        (n,) bool: the ABS modulated this wheel at the last step.
    """

    def __init__(
        self,
        control_dt: float,
        brake_tau: float,
        settings: AbsSettings | None = None,
        n: int = 4,
    ) -> None:
        finite_in_range("ABS: control_dt", control_dt, 0.0, lo_open=True, error=AbsError)
        finite_in_range("ABS: brake_tau", brake_tau, 0.0, error=AbsError)
        self.settings = settings or AbsSettings()
        self.control_dt = float(control_dt)
        self.brake_tau = float(brake_tau)
        self._a = math.exp(-control_dt / brake_tau) if brake_tau > 0 else 0.0
        self._step_up = self.settings.apply_rate * max(brake_tau, control_dt)
        st = self.settings
        # the constants of modulate's hot path, in one tuple
        self._consts = (
            self._a,
            self._step_up,
            st.slip_low,
            st.slip_high,
            st.slip_release,
            st.predict_s,
            1.0 / self.control_dt,
            st.v_min,
        )
        self.n = n
        self.reset()

    _native = None  # the compiled step running this ABS (controllers.compiled_rsc)

    def reset(self) -> None:
        """Forget every wheel's state (start of a run)."""
        n = self.n
        self._phase = [APPLY] * n
        self._p_est = [0.0] * n
        self._active = [False] * n
        self._dumped = [False] * n  # a dump happened in this brake application
        self._last_cmd = [0.0] * n
        self._b_prev = [math.nan] * n
        # idle: every wheel off and reset, every last command +-0 (a step with no demand
        # then only decays the estimates, p_est * a: counted in _pending, applied when read)
        self._idle = True
        self._pending = 0
        if self._native is not None:  # the compiled step keeps the state: reset it there
            self._native.push(self)

    def _catch_up(self) -> None:
        """Apply the ``_pending`` idle decays to the estimates, one multiplication at a time.

        With a last command of +-0 the lag step ``last + (p - last) a`` is ``p a`` for
        every ``p >= 0``, bit for bit; so the estimates are what the steps would have made.
        """
        k, a, p_est = self._pending, self._a, self._p_est
        self._pending = 0
        for i in range(self.n):
            p = p_est[i]
            for _ in range(k):
                p = p * a
            p_est[i] = p

    # While the compiled step runs (controllers.compiled_rsc) the state lives in C:
    # reading it copies it back first.

    @property
    def phase(self) -> np.ndarray:
        if self._native is not None:
            self._native.pull()
        return np.array(self._phase)

    @property
    def pressure_estimate(self) -> np.ndarray:
        if self._native is not None:
            self._native.pull()
        if self._pending:
            self._catch_up()
        return np.array(self._p_est)

    @property
    def active(self) -> np.ndarray:
        if self._native is not None:
            self._native.pull()
        return np.array(self._active)

    def __call__(self, demand: np.ndarray, slip_ratio: np.ndarray, vx: float) -> np.ndarray:
        """Modulated pressure commands (n,) Pa, each in ``[0, demand]``.

        Parameters
        ----------
        demand : numpy.ndarray
            (n,) brake pressure demands of the distributor, Pa (>= 0).
        slip_ratio : numpy.ndarray
            (n,) longitudinal slip ratios, 1 (negative when braking).
        vx : float
            Vehicle speed, m/s.
        """
        return np.array(
            self.modulate(
                np.asarray(demand, float).tolist(), np.asarray(slip_ratio, float).tolist(), vx
            )
        )

    def modulate(self, demand: list[float], slip_ratio: list[float], vx: float) -> list[float]:
        """:meth:`__call__` on plain lists of n floats (Pa, 1), returning a list (Pa).

        The control callback's hot path (:class:`controllers.runtime.ClosedLoop`):
        plain Python over the wheels, a handful of float operations each, cheaper
        than numpy at n = 4; no array is built.
        """
        if self._idle and not any(demand):  # every demand +-0: off, as the last step
            self._pending += 1
            self._last_cmd[:] = demand  # max(d, 0.0) is d for d = +-0
            return list(demand)
        if self._pending:
            self._catch_up()
        a, step_up, lo, hi, rel, tp, inv_dt, v_min = self._consts
        fast = vx >= v_min
        idle = True
        nan = math.nan
        phase, p_est, active = self._phase, self._p_est, self._active
        dumped, last_cmd, b_prev = self._dumped, self._last_cmd, self._b_prev
        apply_, hold, dump = APPLY, HOLD, DUMP  # locals: as cheap as the literals
        # "x if c else y" is min / max with their tie rules
        # (max(d, 0.0) is d unless 0.0 > d; min(p, d) is p unless d < p)
        for i in range(self.n):
            dem = demand[i]
            last = last_cmd[i]
            p = last + (p_est[i] - last) * a  # the lagged pressure the last command gives
            p_est[i] = p
            if dem <= 0.0 or not fast:  # off: pass the demand through, forget this wheel
                last_cmd[i] = 0.0 if dem < 0.0 else dem
                phase[i] = apply_
                dumped[i] = active[i] = False
                b_prev[i] = nan
                if idle and last_cmd[i]:  # a negative demand's 0.0 is +-0; NaN is not
                    idle = False
                continue
            idle = False
            b = -slip_ratio[i]
            bp = b_prev[i]
            rate = 0.0 if bp != bp else (b - bp) * inv_dt  # NaN check: first sample
            b_prev[i] = b
            bx = b + tp * rate  # slip predicted one actuator lag ahead
            if phase[i] == dump:
                ph = dump if (b >= rel and bx >= rel) else hold
            elif b > hi or bx > hi:
                ph = dump
            elif bx < lo and b < lo:
                ph = apply_
            else:
                ph = hold
            if ph == dump:
                cmd = 0.0
                dumped[i] = active[i] = True
            else:
                if ph == hold:
                    cmd = dem if dem < p else p
                elif not dumped[i]:
                    cmd = dem
                else:  # re-apply after a dump: rate-limited
                    cmd = p + step_up
                    if dem < cmd:
                        cmd = dem
                active[i] = dumped[i] or ph != apply_
            phase[i] = ph
            last_cmd[i] = cmd
        self._idle = idle
        return last_cmd[:]
