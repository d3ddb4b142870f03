"""Anti-lock braking: per-wheel hold / dump / apply pressure modulation by slip.

An industry-style ABS (the three-valve-state logic of a hydraulic modulator,
as in Bosch's wheel-slip-threshold ABS) run at control rate on each wheel's
longitudinal slip ratio ``s`` (``Measurement.slip_ratio``, negative when
braking; we use the brake slip ``b = -s``):

========  =====================================  ===============================
phase     entered when                           pressure command
========  =====================================  ===============================
apply     ``b < slip_low``                       raise toward the demand (rate-limited
                                                 after the first dump, see below)
hold      ``slip_low <= b <= slip_high``         keep the pressure the wheel has now
dump      ``b > slip_high``                      release (command 0)
========  =====================================  ===============================

with hysteresis: a wheel in ``dump`` stays there until ``b`` falls below
``slip_release`` (``slip_low <= slip_release <= slip_high``), so that it does
not chatter at the upper threshold.

The brake actuator is a first-order lag (``brake_tau``, SPEC §3), so the
pressure a wheel "has now" is not measured: the ABS runs the same lag on its
own commands (exact discretisation) to estimate it. ``hold`` commands that
estimate; ``apply`` commands ``p_est + apply_rate * brake_tau`` (which makes
the lagged pressure rise at about ``apply_rate``), never above the demand. The
first apply of a brake application is not rate-limited (a panic stop fills
the brake as fast as the hydraulics allow); every re-apply after a dump is,
as a real modulator's stepped re-apply is.

Below ``v_min`` (slip is ill-defined near standstill; real units switch off at
a few km/h) and whenever the demand is zero the ABS passes the demand through
and resets that wheel.

Defaults: the band ``[slip_low, slip_high] = [0.08, 0.20]`` brackets the peak
of a typical dry-road Magic Formula longitudinal curve (0.1-0.15);
``slip_release = 0.12``; ``apply_rate = 60 MPa/s``; ``v_min = 2 m/s``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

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
    """

    slip_low: float = 0.08
    slip_high: float = 0.20
    slip_release: float = 0.12
    apply_rate: float = 60.0e6
    v_min: float = 2.0

    def __post_init__(self) -> None:
        for name in ("slip_low", "slip_high", "slip_release", "apply_rate", "v_min"):
            v = getattr(self, name)
            if (
                isinstance(v, bool)
                or not isinstance(v, int | float)
                or not math.isfinite(v)
                or v < 0
            ):
                raise AbsError(f"ABS: {name} must be a finite number >= 0, got {v!r}")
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
        if not (math.isfinite(control_dt) and control_dt > 0):
            raise AbsError(f"ABS: control_dt must be positive, got {control_dt}")
        if not (math.isfinite(brake_tau) and brake_tau >= 0):
            raise AbsError(f"ABS: brake_tau must be >= 0, got {brake_tau}")
        self.settings = settings or AbsSettings()
        self.control_dt = float(control_dt)
        self.brake_tau = float(brake_tau)
        self._a = math.exp(-control_dt / brake_tau) if brake_tau > 0 else 0.0
        self._step_up = self.settings.apply_rate * max(brake_tau, control_dt)
        self.n = n
        self.reset()

    def reset(self) -> None:
        """Forget every wheel's state (start of a run)."""
        n = self.n
        self._phase = [APPLY] * n
        self._p_est = [0.0] * n
        self._active = [False] * n
        self._dumped = [False] * n  # a dump happened in this brake application
        self._last_cmd = [0.0] * n

    @property
    def phase(self) -> np.ndarray:
        return np.array(self._phase)

    @property
    def pressure_estimate(self) -> np.ndarray:
        return np.array(self._p_est)

    @property
    def active(self) -> np.ndarray:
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
        st = self.settings
        a, step_up = self._a, self._step_up
        lo, hi, rel = st.slip_low, st.slip_high, st.slip_release
        fast = vx >= st.v_min
        out = np.empty(self.n)
        # plain Python over the wheels: a handful of float operations each, cheaper than numpy here
        for i, (dem, s) in enumerate(
            zip(
                np.asarray(demand, float).tolist(),
                np.asarray(slip_ratio, float).tolist(),
                strict=True,
            )
        ):
            last = self._last_cmd[i]
            p = last + (self._p_est[i] - last) * a  # the lagged pressure the last command gives
            self._p_est[i] = p
            if dem <= 0.0 or not fast:  # off: pass the demand through, forget this wheel
                cmd = max(dem, 0.0)
                self._phase[i], self._dumped[i], self._active[i] = APPLY, False, False
            else:
                b = -s
                if b > hi or (self._phase[i] == DUMP and b >= rel):
                    ph = DUMP
                elif b < lo:
                    ph = APPLY
                else:
                    ph = HOLD
                dumped = self._dumped[i] or ph == DUMP
                if ph == DUMP:
                    cmd = 0.0
                elif ph == HOLD:
                    cmd = min(p, dem)
                elif dumped:
                    cmd = min(p + step_up, dem)
                else:
                    cmd = dem
                self._phase[i], self._dumped[i] = ph, dumped
                self._active[i] = dumped or ph != APPLY
            self._last_cmd[i] = cmd
            out[i] = cmd
        return out
