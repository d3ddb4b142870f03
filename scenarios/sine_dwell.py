"""FMVSS 126 sine with dwell: a 0.7 Hz sine with a 500 ms dwell at its second peak.

With first-steer sign s, amplitude A, frequency f (period T = 1/f) and the
steer starting at t0 = ``lead_in_s`` (tau = t - t0)::

    tau in [0, 3T/4]               s A sin(2 pi f tau)       (first lobe, then to -s A)
    tau in [3T/4, 3T/4 + dwell]    -s A                      (dwell at the second peak)
    tau in [3T/4 + dwell, T + dwell]  s A sin(2 pi f (tau - dwell))   (last quarter back to 0)
    after                          0

At 0.7 Hz the steer ends 1/0.7 + 0.5 = 1.929 s after it starts.

Default amplitude: 221 deg = 6.5 x 34 deg (SPEC §5's handwheel angle at 0.3 g
for the paper's vehicle); FMVSS 126 runs a series from 1.5 x up to 6.5 x that
angle (or 270 deg if larger), so this is the top of the series for this vehicle.
``tail_s = 2`` s of straight running follows, covering FMVSS 126's yaw-rate
ratios at 1.0 s and 1.75 s after the end of the steer.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from scenarios.base import OpenLoopProgram, check_number, direction_sign


@dataclass(frozen=True)
class SineWithDwell:
    """FMVSS 126 sine with dwell.

    Attributes
    ----------
    amplitude_deg : float
        Handwheel amplitude, deg (221 = 6.5 x 34).
    direction : str
        ``"left"`` (first lobe positive) or ``"right"``.
    frequency_hz : float
        Sine frequency, Hz (0.7).
    dwell_s : float
        Dwell at the second peak, s (0.5).
    lead_in_s : float
        Straight running before the steer, s (0.5).
    tail_s : float
        Straight running after the steer, s (2).
    duration_s : float or None
        Run length, s; None: lead-in + steer + tail.
    """

    name: ClassVar[str] = "sine-dwell"

    amplitude_deg: float = 221.0
    direction: str = "left"
    frequency_hz: float = 0.7
    dwell_s: float = 0.5
    lead_in_s: float = 0.5
    tail_s: float = 2.0
    duration_s: float | None = None

    def __post_init__(self) -> None:
        check_number("amplitude_deg", self.amplitude_deg, nonnegative=True)
        direction_sign(self.direction)
        check_number("frequency_hz", self.frequency_hz, positive=True)
        check_number("dwell_s", self.dwell_s, nonnegative=True)
        check_number("lead_in_s", self.lead_in_s, nonnegative=True)
        check_number("tail_s", self.tail_s, nonnegative=True)
        check_number("duration_s", self.duration_s, positive=True, optional=True)

    @property
    def steer_end_s(self) -> float:
        """Time the steer is complete (back at zero), s."""
        return self.lead_in_s + 1.0 / self.frequency_hz + self.dwell_s

    @property
    def duration(self) -> float:
        """Run length, s."""
        return self.duration_s if self.duration_s is not None else self.steer_end_s + self.tail_s

    def handwheel_deg(self, t: float | np.ndarray):
        """Handwheel angle at time(s) ``t`` (s), deg."""
        tau = np.asarray(t, dtype=float) - self.lead_in_s
        period = 1.0 / self.frequency_hz
        a = direction_sign(self.direction) * self.amplitude_deg
        w = 2 * math.pi * self.frequency_hz
        t_peak2 = 0.75 * period
        shifted = np.where(tau > t_peak2, tau - np.minimum(tau - t_peak2, self.dwell_s), tau)
        out = np.where((shifted >= 0) & (shifted <= period), a * np.sin(w * shifted), 0.0)
        return float(out) if out.ndim == 0 else out

    def handwheel(self, t: float | np.ndarray):
        """Handwheel angle at time(s) ``t`` (s), rad (vectorised)."""
        out = self.handwheel_deg(t)
        return np.deg2rad(out) if np.ndim(out) else math.radians(out)

    def steer_program(self) -> OpenLoopProgram:
        """A fresh ``prog(t, meas) -> handwheel rad`` (open loop)."""
        return OpenLoopProgram(self.handwheel)
