"""J-turn: one quick steer to a fixed angle, then held.

NHTSA's J-turn (rollover research, 2001-2002) steers at 1000 deg/s to
8 x the SIS handwheel angle at 0.3 g and holds. The default amplitude here is
8 x 34 deg = 272 deg, 34 deg being SPEC §5's handwheel angle at 0.3 g for the
paper's vehicle; give ``amplitude_deg`` for another vehicle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from scenarios.base import OpenLoopProgram, check_number, direction_sign, piecewise_linear


@dataclass(frozen=True)
class JTurn:
    """Ramp to ``amplitude_deg`` at ``rate_dps`` after a straight lead-in, hold to the end.

    Attributes
    ----------
    amplitude_deg : float
        Held handwheel angle, deg (272 = 8 x 34).
    direction : str
        ``"left"`` (positive) or ``"right"``.
    rate_dps : float
        Steer rate, deg/s (1000).
    lead_in_s : float
        Straight running before the steer, s (0.5).
    hold_s : float
        Time at the held angle before the run ends, s (4).
    duration_s : float or None
        Run length, s; None: lead-in + ramp + hold.
    """

    name: ClassVar[str] = "jturn"

    amplitude_deg: float = 272.0
    direction: str = "left"
    rate_dps: float = 1000.0
    lead_in_s: float = 0.5
    hold_s: float = 4.0
    duration_s: float | None = None

    def __post_init__(self) -> None:
        check_number("amplitude_deg", self.amplitude_deg, nonnegative=True)
        direction_sign(self.direction)
        check_number("rate_dps", self.rate_dps, positive=True)
        check_number("lead_in_s", self.lead_in_s, nonnegative=True)
        check_number("hold_s", self.hold_s, nonnegative=True)
        check_number("duration_s", self.duration_s, positive=True, optional=True)

    @property
    def ramp_end_s(self) -> float:
        """Time the handwheel reaches the amplitude, s."""
        return self.lead_in_s + self.amplitude_deg / self.rate_dps

    @property
    def duration(self) -> float:
        """Run length, s."""
        return self.duration_s if self.duration_s is not None else self.ramp_end_s + self.hold_s

    def handwheel_deg(self, t: float | np.ndarray):
        """Handwheel angle at time(s) ``t`` (s), deg."""
        s = direction_sign(self.direction)
        times = (0.0, self.lead_in_s, self.ramp_end_s)
        return piecewise_linear(t, times, (0.0, 0.0, s * self.amplitude_deg))

    def handwheel(self, t: float | np.ndarray):
        """Handwheel angle at time(s) ``t`` (s), rad (vectorised)."""
        out = self.handwheel_deg(t)
        return np.deg2rad(out) if np.ndim(out) else math.radians(out)

    def steer_program(self) -> OpenLoopProgram:
        """A fresh ``prog(t, meas) -> handwheel rad`` (open loop)."""
        return OpenLoopProgram(self.handwheel)
